//! SVG plots of a run: ball position with its reference, beam angle with the angle the ball
//! sees, the input, and (when a limit cycle is measured) its phase portrait.

use bb_core::analysis::Summary;
use bb_core::scenario::Scenario;
use bb_core::sim::SimResponse;
use plotters::prelude::*;

fn range(vals: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
        (l.min(v), h.max(v))
    });
    if !lo.is_finite() || !hi.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = if hi > lo {
        0.05 * (hi - lo)
    } else {
        1e-3_f64.max(1e-3 * hi.abs())
    };
    (lo - pad, hi + pad)
}

/// Keep at most about `2 * buckets` points of a curve: the minimum and the maximum of
/// each bucket, in time order, so peaks of a limit cycle survive the thinning.
fn decimate(t: &[f64], y: &[f64], xr: (f64, f64), buckets: usize) -> Vec<(f64, f64)> {
    let pts: Vec<(f64, f64)> = t
        .iter()
        .zip(y)
        .filter(|(&ti, _)| ti >= xr.0 && ti <= xr.1)
        .map(|(&a, &b)| (a, b))
        .collect();
    if pts.len() <= 2 * buckets {
        return pts;
    }
    let per = pts.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(2 * buckets + 2);
    for chunk in pts.chunks(per) {
        let (mut imin, mut imax) = (0, 0);
        for (i, p) in chunk.iter().enumerate() {
            if p.1 < chunk[imin].1 {
                imin = i;
            }
            if p.1 > chunk[imax].1 {
                imax = i;
            }
        }
        let (a, b) = if imin <= imax {
            (imin, imax)
        } else {
            (imax, imin)
        };
        out.push(chunk[a]);
        if b != a {
            out.push(chunk[b]);
        }
    }
    out
}

type Series<'a> = (&'a str, &'a [f64], RGBColor);

fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    ylabel: &str,
    t: &[f64],
    series: &[Series],
    xr: (f64, f64),
) -> Result<(), String> {
    panel_x(area, title, "t [s]", ylabel, t, series, xr)
}

fn panel_x<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    t: &[f64],
    series: &[Series],
    xr: (f64, f64),
) -> Result<(), String> {
    let curves: Vec<Curve> = series.iter().map(|(n, y, c)| (*n, t, *y, *c)).collect();
    panel_curves(area, title, xlabel, ylabel, &curves, xr)
}

/// A curve with its own time axis: (label, t, y, colour).
type Curve<'a> = (&'a str, &'a [f64], &'a [f64], RGBColor);

fn panel_curves<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    curves: &[Curve],
    xr: (f64, f64),
) -> Result<(), String> {
    let yr = range(curves.iter().flat_map(|(_, t, y, _)| {
        y.iter()
            .zip(t.iter())
            .filter(|(_, &ti)| ti >= xr.0 && ti <= xr.1)
            .map(|(v, _)| *v)
    }));
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 16))
        .margin(8)
        .x_label_area_size(30)
        .y_label_area_size(70)
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc(xlabel)
        .y_desc(ylabel)
        .draw()
        .map_err(|e| e.to_string())?;
    for (name, t, y, color) in curves {
        let c = *color;
        chart
            .draw_series(LineSeries::new(decimate(t, y, xr, 1500), c.stroke_width(1)))
            .map_err(|e| e.to_string())?
            .label(*name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(())
}

/// Plot a run as SVG text: the ball position with its reference, the beam angle with the
/// angle the ball sees, the input, the controller's own signals (Hd and Vd of IDA-PBC, z of
/// the I&I oscillator, ...) and, when a limit cycle is measured, its phase portrait.
pub fn trajectory_svg(sc: &Scenario, r: &SimResponse, s: &Summary) -> anyhow::Result<String> {
    let mut buf = String::new();
    let has_lc = s.limit_cycle.is_some();
    let has_sig = !r.signal_names.is_empty();
    let n_panels = 3 + usize::from(has_lc) + usize::from(has_sig);
    let height = 300 * n_panels as u32;
    let names = &r.state_names;
    {
        let root = SVGBackend::with_string(&mut buf, (1000, height)).into_drawing_area();
        root.fill(&WHITE)
            .map_err(|e| anyhow::anyhow!(e.to_string()))?;
        let areas = root.split_evenly((n_panels, 1));
        let xr = (0.0, sc.sim.t_end);
        let pos = names.first().copied().unwrap_or("x");
        let ref_name = format!("{pos}_ref");
        let mut ball: Vec<Series> = vec![(pos, &r.states[0], BLUE)];
        if sc.controller.is_some() && r.reference.iter().any(|v| *v != 0.0) {
            ball.push((ref_name.as_str(), &r.reference, RED));
        }
        panel(
            &areas[0],
            &format!("{}: ball position", sc.name),
            pos,
            &r.time,
            &ball,
            xr,
        )
        .map_err(anyhow::Error::msg)?;
        match names.get(2) {
            Some(angle) if names.len() >= 4 => {
                let mut ser: Vec<Series> = vec![(angle, &r.states[2], BLUE)];
                if sc.rig.effects.band.is_some() || sc.rig.effects.angle_offset != 0.0 {
                    ser.push(("theta", &r.theta, GREEN));
                }
                panel(
                    &areas[1],
                    "beam angle and the angle the ball sees",
                    "[rad]",
                    &r.time,
                    &ser,
                    xr,
                )
            }
            _ => panel(
                &areas[1],
                "angle the ball sees",
                "theta [rad]",
                &r.time,
                &[("theta", &r.theta, GREEN)],
                xr,
            ),
        }
        .map_err(anyhow::Error::msg)?;
        let held = sc
            .controller_info
            .as_ref()
            .is_none_or(|c| c.sample_time.is_some());
        panel(
            &areas[2],
            if held {
                "controller output (held)"
            } else {
                "controller output (continuous-time law)"
            },
            sc.rig.plant.input_name(),
            &r.time,
            &[(sc.rig.plant.input_name(), &r.inputs, BLACK)],
            xr,
        )
        .map_err(anyhow::Error::msg)?;
        if has_sig {
            let colors = [BLUE, RED, GREEN, MAGENTA];
            let ser: Vec<Series> = r
                .signal_names
                .iter()
                .zip(&r.signals)
                .enumerate()
                .map(|(i, (n, v))| (*n, v.as_slice(), colors[i % colors.len()]))
                .collect();
            let kind = sc.controller_info.as_ref().map_or("", |c| c.kind.as_str());
            panel(
                &areas[3],
                &format!("{kind}: the law's own signals"),
                "",
                &r.time,
                &ser,
                xr,
            )
            .map_err(anyhow::Error::msg)?;
        }
        let lc_area = 3 + usize::from(has_sig);
        if let (Some(lc), Some(opts)) = (&s.limit_cycle, &sc.limit_cycle) {
            let sig = &r.states[opts.index];
            // The rate of a position state is the next state (x -> xd, q1 -> q1d, ...).
            let rate_name = match names.iter().position(|n| *n == opts.signal) {
                Some(i) if i % 2 == 0 && i + 1 < names.len() => names[i + 1],
                _ => "",
            };
            let sub = areas[lc_area].split_evenly((1, 2));
            let title = match (lc.frequency_rad_s, lc.detected) {
                (Some(w), true) => format!(
                    "limit cycle of {}: {:.4} rad/s, p-p {:.5}",
                    lc.signal, w, lc.peak_to_peak
                ),
                _ => format!(
                    "{}: no sustained oscillation (p-p {:.5})",
                    lc.signal, lc.peak_to_peak
                ),
            };
            panel(
                &sub[0],
                &title,
                &lc.signal,
                &r.time,
                &[(lc.signal.as_str(), sig, BLUE)],
                (lc.window[0], lc.window[1]),
            )
            .map_err(anyhow::Error::msg)?;
            if let Some(rate) = r.state(rate_name) {
                let pts: Vec<(f64, f64)> = r
                    .time
                    .iter()
                    .zip(sig.iter().zip(rate))
                    .filter(|(&t, _)| t >= lc.window[0] && t <= lc.window[1])
                    .map(|(_, (&a, &b))| (a, b))
                    .collect();
                let stride = pts.len().div_ceil(4000).max(1);
                let pts: Vec<(f64, f64)> = pts.into_iter().step_by(stride).collect();
                let xr2 = range(pts.iter().map(|p| p.0));
                let yr2 = range(pts.iter().map(|p| p.1));
                let mut chart = ChartBuilder::on(&sub[1])
                    .caption(
                        format!("phase portrait ({}, {})", lc.signal, rate_name),
                        ("sans-serif", 16),
                    )
                    .margin(8)
                    .x_label_area_size(30)
                    .y_label_area_size(70)
                    .build_cartesian_2d(xr2.0..xr2.1, yr2.0..yr2.1)
                    .map_err(|e| anyhow::anyhow!(e.to_string()))?;
                chart
                    .configure_mesh()
                    .x_desc(lc.signal.as_str())
                    .y_desc(rate_name)
                    .draw()
                    .map_err(|e| anyhow::anyhow!(e.to_string()))?;
                chart
                    .draw_series(LineSeries::new(pts, BLUE.stroke_width(1)))
                    .map_err(|e| anyhow::anyhow!(e.to_string()))?;
            }
        }
        root.present().map_err(|e| anyhow::anyhow!(e.to_string()))?;
    }
    Ok(buf)
}

/// Plot a fit: per output, measured versus predicted (declared and fitted model) and the
/// residual before and after; and the residual autocorrelation with its 99 % bounds.
pub fn fit_svg(
    data: &bb_core::measured::MeasuredData,
    report: &serde_json::Value,
    series: &bb_core::fit::FitSeries,
) -> anyhow::Result<String> {
    let e = |e: String| anyhow::anyhow!(e);
    let mut buf = String::new();
    let no = series.outputs.len();
    {
        let root = SVGBackend::with_string(&mut buf, (1100, 330 * (2 * no + 1) as u32))
            .into_drawing_area();
        root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
        let areas = root.split_evenly((2 * no + 1, 1));
        let xr = (
            series.t.first().copied().unwrap_or(0.0),
            series.t.last().copied().unwrap_or(1.0),
        );
        let name = data.manifest.display().to_string();
        for (o, (out, meas, pb, pa)) in series.outputs.iter().enumerate() {
            let fb = report["before"][out]["fit_percent"]
                .as_f64()
                .unwrap_or(f64::NAN);
            let fa = report["after"][out]["fit_percent"]
                .as_f64()
                .unwrap_or(f64::NAN);
            panel(&areas[2 * o], &format!("{name}: {out}, measured and {}-s window predictions (fit {fb:.1} % -> {fa:.1} %)", data.horizon_s),
                  out, &series.t, &[("measured", meas, BLACK), ("declared model", pb, RED), ("fitted model", pa, BLUE)], xr)
                .map_err(e)?;
            let rb: Vec<f64> = meas.iter().zip(pb).map(|(y, p)| y - p).collect();
            let ra: Vec<f64> = meas.iter().zip(pa).map(|(y, p)| y - p).collect();
            panel(
                &areas[2 * o + 1],
                &format!("residual of {out}, before and after"),
                out,
                &series.t,
                &[("before", &rb, RED), ("after", &ra, BLUE)],
                xr,
            )
            .map_err(e)?;
        }
        // Autocorrelation of the first output's residual, before and after, with bounds.
        let first = series
            .outputs
            .first()
            .map(|o| o.0.clone())
            .unwrap_or_default();
        let get = |which: &str| -> Vec<f64> {
            report["residual_tests"][which][&first]["autocorrelation"]
                .as_array()
                .map(|a| a.iter().filter_map(|v| v.as_f64()).collect())
                .unwrap_or_default()
        };
        let (ab, aa) = (get("before"), get("after"));
        let bound = report["residual_tests"]["after"][&first]["bound_99"]
            .as_f64()
            .unwrap_or(0.0);
        let lags: Vec<f64> = (0..ab.len().max(aa.len())).map(|k| k as f64).collect();
        let bp = vec![bound; lags.len()];
        let bm = vec![-bound; lags.len()];
        panel_x(
            &areas[2 * no],
            &format!("autocorrelation of the {first} residual (99 % bounds)"),
            "lag [samples]",
            "r(k)",
            &lags,
            &[
                ("before", &ab, RED),
                ("after", &aa, BLUE),
                ("+bound", &bp, GREEN),
                ("-bound", &bm, GREEN),
            ],
            (0.0, lags.len().saturating_sub(1).max(1) as f64),
        )
        .map_err(e)?;
        root.present().map_err(|x| e(x.to_string()))?;
    }
    Ok(buf)
}

/// Nyquist plot of -G(jw) with the -1/N(A) locus and the intersections.
pub fn nyquist_svg(
    name: &str,
    rep: &bb_core::describing_function::DfReport,
) -> anyhow::Result<String> {
    let e = |x: String| anyhow::anyhow!(x);
    // Frame the plot on the intersections (or on the locus when there is none).
    let (cx, cy, span) = match rep.intersections.first() {
        Some(i) => {
            let n = rep
                .locus_amplitude
                .iter()
                .position(|a| *a >= i.amplitude)
                .unwrap_or(0);
            let p = rep.locus_minus_inv_n[n];
            (p[0], p[1], 3.0 * (p[0].hypot(p[1])).max(1e-3))
        }
        None => (0.0, 0.0, 10.0),
    };
    let xr = (cx - span, cx + span);
    let yr = (cy - span, cy + span);
    let inside = |p: &[f64; 2]| {
        p[0].is_finite()
            && p[1].is_finite()
            && p[0] >= xr.0
            && p[0] <= xr.1
            && p[1] >= yr.0
            && p[1] <= yr.1
    };
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (900, 800)).into_drawing_area();
        root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(format!("{name}: -G(jw) and -1/N(A)"), ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
            .map_err(|x| e(x.to_string()))?;
        chart
            .configure_mesh()
            .x_desc("Re")
            .y_desc("Im")
            .draw()
            .map_err(|x| e(x.to_string()))?;
        for (pts, color, label) in [
            (
                &rep.nyquist_minus_g,
                BLUE,
                "-G(jw), sampled-data fundamental",
            ),
            (&rep.locus_minus_inv_n, RED, "-1/N(A)"),
        ] {
            let curve: Vec<(f64, f64)> = pts
                .iter()
                .filter(|p| inside(p))
                .map(|p| (p[0], p[1]))
                .collect();
            chart
                .draw_series(LineSeries::new(curve, color.stroke_width(2)))
                .map_err(|x| e(x.to_string()))?
                .label(label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
        }
        for i in &rep.intersections {
            let k = rep
                .locus_amplitude
                .iter()
                .position(|a| *a >= i.amplitude)
                .unwrap_or(0);
            let p = rep.locus_minus_inv_n[k];
            chart
                .draw_series(std::iter::once(Circle::new(
                    (p[0], p[1]),
                    6,
                    BLACK.filled(),
                )))
                .map_err(|x| e(x.to_string()))?;
            chart
                .draw_series(std::iter::once(Text::new(
                    format!(
                        "w0 = {:.3} rad/s, A/a1 = {:.3} ({})",
                        i.omega_rad_s,
                        i.amplitude_ratio,
                        if i.stable { "stable" } else { "unstable" }
                    ),
                    (p[0] + 0.03 * span, p[1] + 0.05 * span),
                    ("sans-serif", 15),
                )))
                .map_err(|x| e(x.to_string()))?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|x| e(x.to_string()))?;
        root.present().map_err(|x| e(x.to_string()))?;
    }
    Ok(buf)
}

/// Map of a sweep: the first two parameters, coloured by the chosen half period's outcome
/// (or by limit-cycle detection when the reference is not a square wave).
pub fn sweep_map_svg(
    name: &str,
    params: &[&str],
    pts: &[(f64, f64, Option<bool>, bool)],
    segment: usize,
) -> anyhow::Result<String> {
    let e = |x: String| anyhow::anyhow!(x);
    let two = params.len() >= 2;
    let xr = range(pts.iter().map(|p| p.0));
    let yr = if two {
        range(pts.iter().map(|p| p.1))
    } else {
        (-0.5, 1.5)
    };
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (900, 800)).into_drawing_area();
        root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
        let what = if pts.iter().any(|p| p.2.is_some()) {
            format!("half period {segment}")
        } else {
            "limit cycle".into()
        };
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("{name}: outcome of {what} ({} samples)", pts.len()),
                ("sans-serif", 18),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(80)
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
            .map_err(|x| e(x.to_string()))?;
        chart
            .configure_mesh()
            .x_desc(params[0])
            .y_desc(if two {
                params[1]
            } else {
                "outcome (1 = settled)"
            })
            .draw()
            .map_err(|x| e(x.to_string()))?;
        let classify = |p: &(f64, f64, Option<bool>, bool)| -> bool { p.2.unwrap_or(!p.3) };
        for (settled, color, label) in [
            (true, BLUE, "settled / captured"),
            (false, RED, "oscillating"),
        ] {
            let sel: Vec<(f64, f64)> = pts
                .iter()
                .filter(|p| classify(p) == settled)
                .map(|p| {
                    (
                        p.0,
                        if two {
                            p.1
                        } else if settled {
                            1.0
                        } else {
                            0.0
                        },
                    )
                })
                .collect();
            chart
                .draw_series(sel.into_iter().map(|q| Circle::new(q, 2, color.filled())))
                .map_err(|x| e(x.to_string()))?
                .label(label)
                .legend(move |(x, y)| Circle::new((x + 10, y), 4, color.filled()));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|x| e(x.to_string()))?;
        root.present().map_err(|x| e(x.to_string()))?;
    }
    Ok(buf)
}

/// Several runs on shared axes, one panel per quantity.
pub fn overlay_svg(o: &crate::reproduce::Overlay) -> anyhow::Result<String> {
    let mut buf = String::new();
    let n = o.panels.len().max(1);
    {
        let root = SVGBackend::with_string(&mut buf, (1000, 380 * n as u32)).into_drawing_area();
        root.fill(&WHITE)
            .map_err(|e| anyhow::anyhow!(e.to_string()))?;
        let areas = root.split_evenly((n, 1));
        let colors = [BLUE, RED, GREEN, MAGENTA, BLACK, CYAN];
        for (area, (title, ylabel, curves)) in areas.iter().zip(&o.panels) {
            let xr = range(curves.iter().flat_map(|c| c.1.iter().copied()));
            let curves: Vec<Curve> = curves
                .iter()
                .enumerate()
                .map(|(i, (l, t, y))| {
                    (
                        l.as_str(),
                        t.as_slice(),
                        y.as_slice(),
                        colors[i % colors.len()],
                    )
                })
                .collect();
            panel_curves(area, title, "t [s]", ylabel, &curves, (xr.0.max(0.0), xr.1))
                .map_err(anyhow::Error::msg)?;
        }
        root.present().map_err(|e| anyhow::anyhow!(e.to_string()))?;
    }
    Ok(buf)
}
