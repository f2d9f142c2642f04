//! Figures of `bb` (SVG, rasterised to PNG by `output::figure` when the file name asks):
//! a run, a fit or prediction (compare and residual analysis), the describing-function
//! Nyquist picture, a sweep map and overlays of several runs.
//!
//! Conventions: a title says what is shown; every axis carries its unit; legends sit in a
//! column right of the data; tick labels have the decimals their spacing needs (never
//! `-0.0`); measured data is black, a declared model red dashed, a fitted one blue.

use bb_core::analysis::Summary;
use bb_core::scenario::Scenario;
use bb_core::sim::SimResponse;
use plotters::coord::Shift;
use plotters::prelude::*;

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

/// Width of the legend column right of every panel (px).
const LEGEND_W: u32 = 230;

fn err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow::anyhow!(e.to_string())
}

fn range(vals: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = vals
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
            (l.min(v), h.max(v))
        });
    if !lo.is_finite() || !hi.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = if hi > lo {
        0.06 * (hi - lo)
    } else {
        1e-3_f64.max(1e-3 * hi.abs())
    };
    (lo - pad, hi + pad)
}

/// Keep at most about `2 * buckets` points of a curve: the minimum and the maximum of
/// each bucket, in time order, so peaks of a limit cycle survive the thinning. A NaN
/// (a break between prediction windows) is kept as a break.
fn decimate(t: &[f64], y: &[f64], xr: (f64, f64), buckets: usize) -> Vec<Vec<(f64, f64)>> {
    let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for (&a, &b) in t.iter().zip(y) {
        if !(a >= xr.0 && a <= xr.1) {
            continue;
        }
        if b.is_finite() {
            if let Some(r) = runs.last_mut() {
                r.push((a, b));
            }
        } else if runs.last().is_some_and(|r| !r.is_empty()) {
            runs.push(Vec::new());
        }
    }
    let total: usize = runs.iter().map(Vec::len).sum();
    if total <= 2 * buckets {
        return runs;
    }
    let per = total.div_ceil(buckets).max(1);
    runs.into_iter()
        .map(|pts| {
            let mut out = Vec::with_capacity(2 * pts.len() / per + 2);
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
        })
        .collect()
}

/// How a curve is drawn.
#[derive(Debug, Clone, Copy)]
pub struct Pen {
    color: RGBColor,
    width: u32,
    dashed: bool,
}

const fn pen(color: RGBColor) -> Pen {
    Pen {
        color,
        width: 1,
        dashed: false,
    }
}

/// Measured data, a declared model, a fitted model.
const MEASURED: Pen = Pen {
    color: BLACK,
    width: 2,
    dashed: false,
};
const DECLARED: Pen = Pen {
    color: RGBColor(214, 39, 40),
    width: 1,
    dashed: true,
};
const FITTED: Pen = Pen {
    color: RGBColor(31, 119, 180),
    width: 1,
    dashed: false,
};
const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

/// A tick label with the decimals a spacing of `span / 6` needs; never `-0`.
fn tick(span: f64) -> impl Fn(&f64) -> String {
    let step = (span.abs() / 6.0).max(1e-300);
    let sci = !(1e-4..1e5).contains(&step);
    let dec = (-step.log10().floor()).max(0.0) as usize;
    move |v: &f64| {
        let v = if v.abs() < step * 1e-6 { 0.0 } else { *v };
        if sci {
            format!("{v:.2e}")
        } else {
            format!("{v:.dec$}")
        }
    }
}

/// The unit of a state, an output or a signal by name.
pub fn unit_of(name: &str) -> &'static str {
    match name {
        "x" | "r" | "q1" | "x_ref" | "r_ref" | "q1_ref" => "m",
        "xd" | "rd" | "q1d" => "m/s",
        "alpha" | "q2" | "theta" => "rad",
        "ad" | "q2d" => "rad/s",
        "t" => "s",
        _ => "1",
    }
}

fn label(name: &str) -> String {
    format!("{name} [{}]", unit_of(name))
}

/// A curve: (label, t, y, pen).
type Curve<'a> = (&'a str, &'a [f64], &'a [f64], Pen);

/// A marker drawn on a panel: a text at data x, at the top of the panel, with an optional
/// vertical line.
struct Mark {
    x: f64,
    text: String,
    color: RGBColor,
    line: Option<f64>,
}

fn legend(area: &Area, entries: &[(String, Pen)], heading: Option<&str>) -> anyhow::Result<()> {
    let mut y = 34;
    if let Some(h) = heading {
        area.draw(&Text::new(
            h.to_string(),
            (10, y - 4),
            ("sans-serif", 13).into_font(),
        ))
        .map_err(err)?;
        y += 18;
    }
    for (text, p) in entries {
        let style = p.color.stroke_width(p.width.max(2));
        if p.dashed {
            for k in 0..3 {
                area.draw(&PathElement::new(
                    vec![(10 + 10 * k, y), (16 + 10 * k, y)],
                    style,
                ))
                .map_err(err)?;
            }
        } else {
            area.draw(&PathElement::new(vec![(10, y), (36, y)], style))
                .map_err(err)?;
        }
        area.draw(&Text::new(
            text.clone(),
            (42, y - 7),
            ("sans-serif", 13).into_font(),
        ))
        .map_err(err)?;
        y += 20;
    }
    Ok(())
}

/// One panel: the data left, the legend in its own column right.
#[allow(clippy::too_many_arguments)]
fn panel(
    area: &Area,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    curves: &[Curve],
    xr: (f64, f64),
    marks: &[Mark],
    legend_heading: Option<&str>,
) -> anyhow::Result<()> {
    let (w, _) = area.dim_in_pixel();
    // No legend column when no curve has a label.
    let has_legend = curves.iter().any(|c| !c.0.is_empty()) || legend_heading.is_some();
    let (left, right) = area.split_horizontally(if has_legend {
        w.saturating_sub(LEGEND_W)
    } else {
        w
    });
    let yr = range(curves.iter().flat_map(|(_, t, y, _)| {
        y.iter()
            .zip(t.iter())
            .filter(|(_, &ti)| ti >= xr.0 && ti <= xr.1)
            .map(|(v, _)| *v)
    }));
    let yr = if marks.is_empty() {
        yr
    } else {
        (yr.0, yr.1 + 0.08 * (yr.1 - yr.0))
    };
    let mut chart = ChartBuilder::on(&left)
        .caption(title, ("sans-serif", 16))
        .margin(8)
        .margin_right(24)
        .x_label_area_size(42)
        .y_label_area_size(78)
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
        .map_err(err)?;
    let (fx, fy) = (tick(xr.1 - xr.0), tick(yr.1 - yr.0));
    chart
        .configure_mesh()
        .x_desc(xlabel)
        .y_desc(ylabel)
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .light_line_style(TRANSPARENT)
        .draw()
        .map_err(err)?;
    for (_, t, y, p) in curves {
        let style = p.color.stroke_width(p.width);
        for run in decimate(t, y, xr, 1500) {
            if p.dashed {
                chart
                    .draw_series(DashedLineSeries::new(run, 6, 4, style))
                    .map_err(err)?;
            } else {
                chart
                    .draw_series(LineSeries::new(run, style))
                    .map_err(err)?;
            }
        }
    }
    for m in marks {
        if let Some(x0) = m.line {
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(x0, yr.0), (x0, yr.1)],
                    3,
                    3,
                    RGBColor(150, 150, 150).stroke_width(1),
                ))
                .map_err(err)?;
        }
        chart
            .draw_series(std::iter::once(Text::new(
                m.text.clone(),
                (m.x, yr.1 - 0.01 * (yr.1 - yr.0)),
                ("sans-serif", 15).into_font().color(&m.color),
            )))
            .map_err(err)?;
    }
    if !has_legend {
        return Ok(());
    }
    let entries: Vec<(String, Pen)> = curves
        .iter()
        .filter(|c| !c.0.is_empty())
        .map(|c| (c.0.to_string(), c.3))
        .collect();
    legend(&right, &entries, legend_heading)
}

/// Stems: a correlation over lags with its band.
fn stems(
    area: &Area,
    title: &str,
    ylabel: &str,
    lags: &[i64],
    r: &[f64],
    band: f64,
    skip_zero: bool,
) -> anyhow::Result<()> {
    let (w, _) = area.dim_in_pixel();
    let (left, right) = area.split_horizontally(w.saturating_sub(LEGEND_W));
    let lo = r.iter().copied().fold(-band, f64::min);
    let hi = r.iter().copied().fold(band, f64::max);
    let yr = (lo - 0.08 * (hi - lo), hi + 0.08 * (hi - lo));
    let xr = (
        *lags.first().unwrap_or(&-1) as f64 - 0.5,
        *lags.last().unwrap_or(&1) as f64 + 0.5,
    );
    let mut chart = ChartBuilder::on(&left)
        .caption(title, ("sans-serif", 16))
        .margin(8)
        .margin_right(24)
        .x_label_area_size(42)
        .y_label_area_size(78)
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
        .map_err(err)?;
    let fy = tick(yr.1 - yr.0);
    let fx = |v: &f64| format!("{}", v.round() as i64);
    chart
        .configure_mesh()
        .x_desc("lag [samples]")
        .y_desc(ylabel)
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .light_line_style(TRANSPARENT)
        .draw()
        .map_err(err)?;
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(xr.0, -band), (xr.1, band)],
            RGBColor(31, 119, 180).mix(0.15).filled(),
        )))
        .map_err(err)?;
    let mut outside = 0;
    for (&k, &v) in lags.iter().zip(r) {
        let out = v.abs() > band && !(skip_zero && k == 0);
        outside += usize::from(out);
        let c = if out { PALETTE[1] } else { PALETTE[0] };
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(k as f64, 0.0), (k as f64, v)],
                c.stroke_width(2),
            )))
            .map_err(err)?;
        chart
            .draw_series(std::iter::once(Circle::new((k as f64, v), 3, c.filled())))
            .map_err(err)?;
    }
    let n = lags.len() - usize::from(skip_zero);
    legend(
        &right,
        &[
            (
                format!("99 % band +-{band:.3}"),
                pen(RGBColor(160, 190, 220)),
            ),
            ("outside the band".into(), pen(PALETTE[1])),
        ],
        Some(&format!("{outside} of {n} lags outside")),
    )
}

fn xcorr(a: &[f64], b: &[f64], lags: &[i64]) -> Vec<f64> {
    let n = a.len().min(b.len());
    let mean = |v: &[f64]| v[..n].iter().sum::<f64>() / n.max(1) as f64;
    let (ma, mb) = (mean(a), mean(b));
    let a: Vec<f64> = a[..n].iter().map(|v| v - ma).collect();
    let b: Vec<f64> = b[..n].iter().map(|v| v - mb).collect();
    let den = (a.iter().map(|v| v * v).sum::<f64>() * b.iter().map(|v| v * v).sum::<f64>())
        .sqrt()
        .max(1e-300);
    // r(k) = sum a[t + k] b[t] for k >= 0, sum a[t] b[t + |k|] for k < 0.
    lags.iter()
        .map(|&k| {
            let m = k.unsigned_abs() as usize;
            if m >= n {
                return 0.0;
            }
            let s: f64 = if k >= 0 {
                (0..n - m).map(|t| a[t + m] * b[t]).sum()
            } else {
                (0..n - m).map(|t| a[t] * b[t + m]).sum()
            };
            s / den
        })
        .collect()
}

/// The title area of a figure: `title` over the rest, returned.
fn titled<'a>(root: &Area<'a>, title: &str) -> anyhow::Result<Area<'a>> {
    root.fill(&WHITE).map_err(err)?;
    root.titled(title, ("sans-serif", 20)).map_err(err)
}

/// A run: the ball position with its reference, the beam angle with the angle the ball sees
/// (with S / O over every half period of a square-wave reference: settled or oscillating),
/// the input, the controller's own signals (Hd and Vd of IDA-PBC, z of the I&I oscillator,
/// ...) and, when a limit cycle is measured, the cycle and its phase portrait.
pub fn trajectory_svg(
    sc: &Scenario,
    r: &SimResponse,
    s: &Summary,
    title: &str,
) -> anyhow::Result<String> {
    let mut buf = String::new();
    let has_lc = s.limit_cycle.is_some();
    let has_sig = !r.signal_names.is_empty();
    let n_panels = 3 + usize::from(has_lc) + usize::from(has_sig);
    let height = 40 + 300 * n_panels as u32;
    let names = &r.state_names;
    {
        let root = SVGBackend::with_string(&mut buf, (1200, height)).into_drawing_area();
        let body = titled(&root, title)?;
        let areas = body.split_evenly((n_panels, 1));
        let xr = (0.0, sc.sim.t_end);
        let pos = names.first().copied().unwrap_or("x");
        let ref_name = "reference".to_string();
        let mut ball: Vec<Curve> = vec![(pos, &r.time, &r.states[0], pen(PALETTE[0]))];
        if sc.controller.is_some() && r.reference.iter().any(|v| *v != 0.0) {
            ball.push((
                ref_name.as_str(),
                &r.time,
                &r.reference,
                Pen {
                    color: BLACK,
                    width: 1,
                    dashed: true,
                },
            ));
        }
        panel(
            &areas[0],
            "ball position",
            "t [s]",
            &label(pos),
            &ball,
            xr,
            &[],
            None,
        )?;
        // S / O over each half period of a square wave.
        let marks: Vec<Mark> = s
            .segments
            .iter()
            .map(|g| {
                let settled = g.outcome == "settled";
                Mark {
                    x: 0.5 * (g.t0 + g.t1),
                    text: if settled { "S".into() } else { "O".into() },
                    color: if settled { PALETTE[2] } else { PALETTE[1] },
                    line: (g.t0 > 0.0).then_some(g.t0),
                }
            })
            .collect();
        let seg_note = if marks.is_empty() {
            None
        } else {
            Some("S settled, O oscillating")
        };
        match names.get(2) {
            Some(angle) if names.len() >= 4 => {
                let mut ser: Vec<Curve> = vec![(angle, &r.time, &r.states[2], pen(PALETTE[2]))];
                if sc.rig.effects.band.is_some() || sc.rig.effects.angle_offset != 0.0 {
                    ser.push((
                        "theta (seen by the ball)",
                        &r.time,
                        &r.theta,
                        Pen {
                            color: PALETTE[3],
                            width: 1,
                            dashed: true,
                        },
                    ));
                }
                panel(
                    &areas[1],
                    "beam angle and the angle the ball sees",
                    "t [s]",
                    &label(angle),
                    &ser,
                    xr,
                    &marks,
                    seg_note,
                )
            }
            _ => panel(
                &areas[1],
                "angle the ball sees",
                "t [s]",
                "theta [rad]",
                &[("theta", &r.time, &r.theta, pen(PALETTE[3]))],
                xr,
                &marks,
                seg_note,
            ),
        }?;
        let held = sc
            .controller_info
            .as_ref()
            .is_none_or(|c| c.sample_time.is_some());
        let input = sc.rig.plant.input_name();
        panel(
            &areas[2],
            match (held, sc.rig.effects.input_delay > 0.0) {
                (true, true) => "controller output (held) and the input reaching the plant",
                (true, false) => "controller output (held)",
                (false, _) => "controller output (continuous-time law)",
            },
            "t [s]",
            &format!("{input} [{}]", sc.rig.plant.input_unit()),
            &[
                (
                    "controller output",
                    r.time.as_slice(),
                    r.inputs.as_slice(),
                    pen(BLACK),
                ),
                (
                    "applied (after the delay)",
                    r.time.as_slice(),
                    r.applied.as_slice(),
                    Pen {
                        color: PALETTE[4],
                        width: 1,
                        dashed: true,
                    },
                ),
            ][..if sc.rig.effects.input_delay > 0.0 {
                2
            } else {
                1
            }],
            xr,
            &[],
            None,
        )?;
        if has_sig {
            let ser: Vec<Curve> = r
                .signal_names
                .iter()
                .zip(&r.signals)
                .enumerate()
                .map(|(i, (n, v))| {
                    (
                        *n,
                        r.time.as_slice(),
                        v.as_slice(),
                        pen(PALETTE[i % PALETTE.len()]),
                    )
                })
                .collect();
            let kind = sc.controller_info.as_ref().map_or("", |c| c.kind.as_str());
            panel(
                &areas[3],
                &format!("{kind}: the law's own signals"),
                "t [s]",
                "value [law units]",
                &ser,
                xr,
                &[],
                None,
            )?;
        }
        let lc_area = 3 + usize::from(has_sig);
        if let (Some(lc), Some(opts)) = (&s.limit_cycle, &sc.limit_cycle) {
            let sig = &r.states[opts.index];
            // The rate of a position state is the next state (x -> xd, q1 -> q1d, ...).
            let rate_name = match names.iter().position(|n| *n == opts.signal) {
                Some(i) if i % 2 == 0 && i + 1 < names.len() => names[i + 1],
                _ => "",
            };
            let (w, _) = areas[lc_area].dim_in_pixel();
            let (a0, a1) = areas[lc_area].split_horizontally(w * 3 / 5);
            let t = match (lc.frequency_rad_s, lc.period_s, lc.detected) {
                (Some(fr), Some(p), true) => format!(
                    "limit cycle of {}: {fr:.4} rad/s, {p:.3} s, {:.5} {} p-p",
                    lc.signal,
                    lc.peak_to_peak,
                    unit_of(&lc.signal)
                ),
                _ => format!(
                    "{}: no sustained oscillation in [{}, {}] s ({:.5} {} p-p)",
                    lc.signal,
                    lc.window[0],
                    lc.window[1],
                    lc.peak_to_peak,
                    unit_of(&lc.signal)
                ),
            };
            panel(
                &a0,
                &t,
                "t [s]",
                &label(&lc.signal),
                &[("", &r.time, sig, pen(PALETTE[0]))],
                (lc.window[0], lc.window[1]),
                &[],
                None,
            )?;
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
                let mut chart = ChartBuilder::on(&a1)
                    .caption(
                        format!("phase portrait ({}, {rate_name})", lc.signal),
                        ("sans-serif", 16),
                    )
                    .margin(8)
                    .margin_right(24)
                    .x_label_area_size(42)
                    .y_label_area_size(78)
                    .build_cartesian_2d(xr2.0..xr2.1, yr2.0..yr2.1)
                    .map_err(err)?;
                let (fx, fy) = (tick(xr2.1 - xr2.0), tick(yr2.1 - yr2.0));
                chart
                    .configure_mesh()
                    .x_desc(label(&lc.signal))
                    .y_desc(label(rate_name))
                    .x_label_formatter(&fx)
                    .y_label_formatter(&fy)
                    .light_line_style(TRANSPARENT)
                    .draw()
                    .map_err(err)?;
                chart
                    .draw_series(LineSeries::new(pts, PALETTE[0].stroke_width(1)))
                    .map_err(err)?;
            }
        }
        root.present().map_err(err)?;
    }
    Ok(buf)
}

/// A fit or a prediction, as MATLAB's `compare` and `resid`: per output, the measured signal
/// with the declared and the fitted model's windowed predictions (fit % in the legend) and
/// their errors; then the fitted model's residual: autocorrelation and cross-correlation
/// with the input as stems over lags -25..25 with the 99 % band.
pub fn fit_svg(
    title: &str,
    report: &serde_json::Value,
    series: &bb_core::fit::FitSeries,
) -> anyhow::Result<String> {
    let mut buf = String::new();
    let no = series.outputs.len();
    // The discovery stage's residual force on the ball per window, when it ran.
    let rf = &report["discovery"]["residual_force"];
    let nums = |k: &str| -> Vec<f64> {
        rf[k]
            .as_array()
            .map(|a| a.iter().map(|v| v.as_f64().unwrap_or(f64::NAN)).collect())
            .unwrap_or_default()
    };
    let (rf_t, rf_f, rf_s) = (nums("t"), nums("ball_force"), nums("ball_force_std"));
    let has_rf = !rf_t.is_empty() && rf_t.len() == rf_f.len() && rf_f.len() == rf_s.len();
    let rows = 2 * no + 2 + usize::from(has_rf);
    {
        let root =
            SVGBackend::with_string(&mut buf, (1200, 40 + 300 * rows as u32)).into_drawing_area();
        let body = titled(&root, title)?;
        let areas = body.split_evenly((rows, 1));
        let xr = (
            series.t.first().copied().unwrap_or(0.0),
            series.t.last().copied().unwrap_or(1.0),
        );
        // NaN between windows: a restarted prediction is not joined to the previous one.
        let mut t = Vec::with_capacity(series.t.len() + series.t.len() / 4);
        for (i, &ti) in series.t.iter().enumerate() {
            if i > 0 && series.window[i] != series.window[i - 1] {
                t.push(ti);
            }
            t.push(ti);
        }
        let split = |v: &[f64]| -> Vec<f64> {
            let mut out = Vec::with_capacity(t.len());
            for (i, &x) in v.iter().enumerate() {
                if i > 0 && series.window[i] != series.window[i - 1] {
                    out.push(f64::NAN);
                }
                out.push(x);
            }
            out
        };
        for (o, (out, meas, pb, pa)) in series.outputs.iter().enumerate() {
            let fb = report["before"][out]["fit_percent"]
                .as_f64()
                .unwrap_or(f64::NAN);
            let fa = report["after"][out]["fit_percent"]
                .as_f64()
                .unwrap_or(f64::NAN);
            let (m, b, a) = (split(meas), split(pb), split(pa));
            let (lb, la) = (
                format!("declared model: {fb:.1} %"),
                format!("fitted model: {fa:.1} %"),
            );
            panel(
                &areas[2 * o],
                &format!("{out}: measured and the windowed predictions"),
                "t [s]",
                &label(out),
                &[
                    ("measured", &t, &m, MEASURED),
                    (lb.as_str(), &t, &b, DECLARED),
                    (la.as_str(), &t, &a, FITTED),
                ],
                xr,
                &[],
                Some("fit %"),
            )?;
            let rb: Vec<f64> = m.iter().zip(&b).map(|(y, p)| y - p).collect();
            let ra: Vec<f64> = m.iter().zip(&a).map(|(y, p)| y - p).collect();
            panel(
                &areas[2 * o + 1],
                &format!("{out}: prediction error"),
                "t [s]",
                &format!("error of {out} [{}]", unit_of(out)),
                &[
                    ("measured - declared", &t, &rb, DECLARED),
                    ("measured - fitted", &t, &ra, FITTED),
                ],
                xr,
                &[],
                None,
            )?;
        }
        if let Some((first, meas, _, pa)) = series.outputs.first() {
            let e: Vec<f64> = meas.iter().zip(pa).map(|(y, p)| y - p).collect();
            let lags: Vec<i64> = (-25..=25).collect();
            let band = 2.576 / (e.len().max(1) as f64).sqrt();
            stems(
                &areas[2 * no],
                &format!("autocorrelation of the residual of {first} (fitted model)"),
                "correlation [1]",
                &lags,
                &xcorr(&e, &e, &lags),
                band,
                true,
            )?;
            stems(
                &areas[2 * no + 1],
                &format!("cross-correlation of the residual of {first} with the input"),
                "correlation [1]",
                &lags,
                &xcorr(&e, &series.u, &lags),
                band,
                false,
            )?;
        }
        if has_rf {
            let mn: Vec<f64> = rf_f.iter().map(|f| f * 1e3).collect();
            let hi: Vec<f64> = rf_f
                .iter()
                .zip(&rf_s)
                .map(|(f, s)| (f + 2.0 * s) * 1e3)
                .collect();
            let lo: Vec<f64> = rf_f
                .iter()
                .zip(&rf_s)
                .map(|(f, s)| (f - 2.0 * s) * 1e3)
                .collect();
            let found = report["discovery"]["summary"].as_str().unwrap_or("");
            panel(
                &areas[2 * no + 2],
                &format!("residual force on the ball per window, +-2 s.e. (found: {found})"),
                "t [s]",
                "force [mN]",
                &[
                    ("residual force", &rf_t, &mn, FITTED),
                    ("+2 s.e.", &rf_t, &hi, DECLARED),
                    ("-2 s.e.", &rf_t, &lo, DECLARED),
                ],
                xr,
                &[],
                None,
            )?;
        }
        root.present().map_err(err)?;
    }
    Ok(buf)
}

fn nice(v: f64) -> f64 {
    if v <= 0.0 || !v.is_finite() {
        return v;
    }
    let e = v.log10().floor() - 1.0;
    (v / 10f64.powf(e)).round() * 10f64.powf(e)
}

/// Nyquist picture of the describing-function analysis: -G(jw) with arrows toward
/// increasing frequency and frequency marks, -1/N(A) with arrows toward increasing
/// amplitude and amplitude marks, and every predicted limit cycle.
pub fn nyquist_svg(
    title: &str,
    rep: &bb_core::describing_function::DfReport,
) -> anyhow::Result<String> {
    // Frame the plot on the intersections (or on the locus when there is none).
    let (cx, cy, span) = match rep.intersections.first() {
        Some(i) => {
            let n = rep
                .locus_amplitude
                .iter()
                .position(|a| *a >= i.amplitude)
                .unwrap_or(0);
            let p = rep.locus_minus_inv_n[n];
            (p[0], p[1], 2.5 * (p[0].hypot(p[1])).max(1e-3))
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
        let root = SVGBackend::with_string(&mut buf, (1100, 840)).into_drawing_area();
        let body = titled(&root, title)?;
        let (left, right) = body.split_horizontally(1100 - LEGEND_W - 60);
        let mut chart = ChartBuilder::on(&left)
            .margin(12)
            .margin_right(24)
            .x_label_area_size(42)
            .y_label_area_size(70)
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
            .map_err(err)?;
        let (fx, fy) = (tick(xr.1 - xr.0), tick(yr.1 - yr.0));
        chart
            .configure_mesh()
            .x_desc("real part [1]")
            .y_desc("imaginary part [1]")
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .light_line_style(TRANSPARENT)
            .draw()
            .map_err(err)?;
        let curves = [
            (
                &rep.nyquist_minus_g,
                &rep.nyquist_omega,
                PALETTE[0],
                "rad/s",
            ),
            (
                &rep.locus_minus_inv_n,
                &rep.locus_amplitude,
                PALETTE[1],
                "rad",
            ),
        ];
        for (pts, par, color, unit) in curves {
            let idx: Vec<usize> = (0..pts.len()).filter(|&i| inside(&pts[i])).collect();
            let curve: Vec<(f64, f64)> = idx.iter().map(|&i| (pts[i][0], pts[i][1])).collect();
            chart
                .draw_series(LineSeries::new(curve, color.stroke_width(2)))
                .map_err(err)?;
            // Arc length along the visible part: arrows and marks spread evenly on it.
            let mut cum = vec![0.0];
            for w in idx.windows(2) {
                let (a, b) = (pts[w[0]], pts[w[1]]);
                let d = if w[1] == w[0] + 1 {
                    (b[0] - a[0]).hypot(b[1] - a[1])
                } else {
                    0.0
                };
                cum.push(cum.last().copied().unwrap_or(0.0) + d);
            }
            let total = cum.last().copied().unwrap_or(0.0);
            if idx.len() < 3 || total <= 0.0 {
                continue;
            }
            let at = |f: f64| -> usize {
                let k = cum.partition_point(|c| *c < f * total);
                k.min(idx.len() - 2)
            };
            for f in [0.3, 0.7] {
                let k = at(f);
                let (a, b) = (pts[idx[k]], pts[idx[k + 1]]);
                let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
                let l = dx.hypot(dy).max(1e-300);
                let (ux, uy) = (dx / l * 0.03 * span, dy / l * 0.03 * span);
                let tip = (a[0] + ux, a[1] + uy);
                let base = (a[0] - ux, a[1] - uy);
                let (nx, ny) = (-uy * 0.6, ux * 0.6);
                chart
                    .draw_series(std::iter::once(Polygon::new(
                        vec![tip, (base.0 + nx, base.1 + ny), (base.0 - nx, base.1 - ny)],
                        color.filled(),
                    )))
                    .map_err(err)?;
            }
            for f in [0.12, 0.35, 0.6, 0.85] {
                let k = idx[at(f)];
                let v = nice(par[k]);
                // Place the mark at the rounded value.
                let j = (0..pts.len())
                    .min_by(|&a, &b| (par[a] - v).abs().total_cmp(&(par[b] - v).abs()))
                    .unwrap_or(k);
                let p = pts[j];
                if !inside(&p) {
                    continue;
                }
                chart
                    .draw_series(std::iter::once(Circle::new(
                        (p[0], p[1]),
                        4,
                        color.filled(),
                    )))
                    .map_err(err)?;
                let text = if unit == "rad" {
                    format!("A = {v} rad")
                } else {
                    format!("{v} rad/s")
                };
                chart
                    .draw_series(std::iter::once(Text::new(
                        text,
                        (p[0] + 0.015 * span, p[1] - 0.02 * span),
                        ("sans-serif", 13).into_font().color(&color),
                    )))
                    .map_err(err)?;
            }
        }
        let mut entries = vec![
            ("-G(jw): the sampled loop".to_string(), pen(PALETTE[0])),
            (
                "  (arrows: w increasing)".to_string(),
                Pen {
                    color: WHITE,
                    width: 0,
                    dashed: false,
                },
            ),
            ("-1/N(A): the band".to_string(), pen(PALETTE[1])),
            (
                "  (arrows: A increasing)".to_string(),
                Pen {
                    color: WHITE,
                    width: 0,
                    dashed: false,
                },
            ),
        ];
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
                    7,
                    BLACK.filled(),
                )))
                .map_err(err)?;
            entries.push((
                format!(
                    "cycle: {:.3} rad/s, A/a1 = {:.3}",
                    i.omega_rad_s, i.amplitude_ratio
                ),
                pen(BLACK),
            ));
            entries.push((
                format!(
                    "  A = {:.4} rad, {}",
                    i.amplitude,
                    if i.stable { "stable" } else { "unstable" }
                ),
                Pen {
                    color: WHITE,
                    width: 0,
                    dashed: false,
                },
            ));
        }
        legend(&right, &entries, None)?;
        root.present().map_err(err)?;
    }
    Ok(buf)
}

/// Map of a sweep: the first two parameters (with their units), coloured by the chosen half
/// period's outcome (or by limit-cycle detection when the reference is not a square wave).
pub fn sweep_map_svg(
    title: &str,
    params: &[(&str, &str)],
    pts: &[(f64, f64, Option<bool>, bool)],
    segment: usize,
) -> anyhow::Result<String> {
    let two = params.len() >= 2;
    let xr = range(pts.iter().map(|p| p.0));
    let yr = if two {
        range(pts.iter().map(|p| p.1))
    } else {
        (-0.5, 1.5)
    };
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (1100, 800)).into_drawing_area();
        let body = titled(&root, title)?;
        let (left, right) = body.split_horizontally(1100 - LEGEND_W);
        let square = pts.iter().any(|p| p.2.is_some());
        let mut chart = ChartBuilder::on(&left)
            .margin(12)
            .margin_right(24)
            .x_label_area_size(42)
            .y_label_area_size(80)
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
            .map_err(err)?;
        let (fx, fy) = (tick(xr.1 - xr.0), tick(yr.1 - yr.0));
        let xl = format!("{} [{}]", params[0].0, params[0].1);
        let yl = if two {
            format!("{} [{}]", params[1].0, params[1].1)
        } else {
            "outcome (1 = settled)".into()
        };
        chart
            .configure_mesh()
            .x_desc(xl)
            .y_desc(yl)
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .light_line_style(TRANSPARENT)
            .draw()
            .map_err(err)?;
        let classify = |p: &(f64, f64, Option<bool>, bool)| -> bool { p.2.unwrap_or(!p.3) };
        let mut entries = Vec::new();
        for (settled, color, lab) in [
            (
                true,
                PALETTE[2],
                if square {
                    format!("half period {segment} settled")
                } else {
                    "no limit cycle".into()
                },
            ),
            (
                false,
                PALETTE[1],
                if square {
                    format!("half period {segment} oscillating")
                } else {
                    "limit cycle".into()
                },
            ),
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
            entries.push((format!("{lab} ({})", sel.len()), pen(color)));
            chart
                .draw_series(sel.into_iter().map(|q| Circle::new(q, 3, color.filled())))
                .map_err(err)?;
        }
        legend(&right, &entries, None)?;
        root.present().map_err(err)?;
    }
    Ok(buf)
}

/// Several runs on shared axes, one panel per quantity, under the figure's caption.
pub fn overlay_svg(o: &crate::reproduce::Overlay) -> anyhow::Result<String> {
    let mut buf = String::new();
    let n = o.panels.len().max(1);
    {
        let root =
            SVGBackend::with_string(&mut buf, (1200, 40 + 380 * n as u32)).into_drawing_area();
        let body = titled(&root, &o.caption)?;
        let areas = body.split_evenly((n, 1));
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
                        pen(PALETTE[i % PALETTE.len()]),
                    )
                })
                .collect();
            panel(
                area,
                title,
                "t [s]",
                ylabel,
                &curves,
                (xr.0.max(0.0), xr.1),
                &[],
                None,
            )?;
        }
        root.present().map_err(err)?;
    }
    Ok(buf)
}
