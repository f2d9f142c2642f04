//! `bb sweep SCENARIO --param PATH=LO:HI ... --samples N --out sweep.csv [--plot map.svg]`.

use anyhow::Context;
use bb_core::sweep::{sweep, threshold, Draw, Plan, SweepOptions, SweepParam, SweepRow};
use std::fmt::Write as _;
use std::io::Write as _;
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `bb sweep`.
#[derive(clap::Args)]
pub struct Args {
    /// Scenario file (TOML).
    pub scenario: PathBuf,
    /// A swept parameter: `PATH=LO:HI` (uniform), `PATH=MEAN~STD` (normal) or
    /// `PATH=V1,V2,...` (values; with --grid the product of all lists). Repeatable.
    #[arg(long = "param", value_name = "PATH=SPEC", required = true)]
    pub params: Vec<String>,
    /// Number of samples (random or Latin hypercube draws).
    #[arg(long)]
    pub samples: Option<usize>,
    /// Latin hypercube instead of independent draws.
    #[arg(long)]
    pub lhs: bool,
    /// The grid of every parameter's values (`PATH=LO:HI:N` gives N points).
    #[arg(long)]
    pub grid: bool,
    /// Seed of the per-sample random streams.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Result rows (CSV), streamed while the sweep runs.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Map of the first two parameters coloured by outcome (SVG).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Which half period decides the outcome in the map and the threshold (1-based; default:
    /// the second, the first step reversal).
    #[arg(long, default_value_t = 2)]
    pub segment: usize,
    /// Largest number of runs a sweep may make (a grid's product or --samples).
    #[arg(long, default_value_t = 100_000_000)]
    pub max_samples: u64,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

fn bad(msg: String) -> anyhow::Error {
    bb_core::Error::Scenario(bb_core::error::invalid("--param", msg)).into()
}

fn parse_param(s: &str, grid: bool, max_samples: u64) -> anyhow::Result<SweepParam> {
    let (path, spec) = s
        .split_once('=')
        .ok_or_else(|| bad(format!("expected PATH=SPEC, got \"{s}\"")))?;
    let num = |t: &str| -> anyhow::Result<f64> {
        t.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| bad(format!("{path}: \"{t}\" is not a finite number")))
    };
    let draw = if let Some((m, sd)) = spec.split_once('~') {
        let std = num(sd)?;
        if std <= 0.0 {
            return Err(bad(format!(
                "{path}: the standard deviation of MEAN~STD must be > 0, got {std}"
            )));
        }
        Draw::Normal { mean: num(m)?, std }
    } else if spec.contains(':') {
        let parts: Vec<&str> = spec.split(':').collect();
        if parts.len() > 3 {
            return Err(bad(format!(
                "{path}: \"{spec}\" has {} fields; use LO:HI, or LO:HI:N with --grid",
                parts.len()
            )));
        }
        let (lo, hi) = (num(parts[0])?, num(parts.get(1).copied().unwrap_or(""))?);
        if hi <= lo {
            return Err(bad(format!("{path}: range {lo}:{hi} is empty")));
        }
        match (parts.get(2), grid) {
            (Some(n), true) => {
                let n: usize = n
                    .trim()
                    .parse()
                    .map_err(|_| bad(format!("{path}: \"{n}\" is not a count")))?;
                if n < 2 {
                    return Err(bad(format!(
                        "{path}: a grid LO:HI:N needs N >= 2 points, got {n}"
                    )));
                }
                if n as u64 > max_samples {
                    return Err(bad(format!(
                        "{path}: {n} grid points, over the budget of {max_samples} runs (--max-samples raises it)"
                    )));
                }
                Draw::Values(
                    (0..n)
                        .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
                        .collect(),
                )
            }
            (None, false) => Draw::Uniform { lo, hi },
            _ => {
                return Err(bad(format!(
                    "{path}: use LO:HI for draws and LO:HI:N with --grid"
                )))
            }
        }
    } else {
        Draw::Values(spec.split(',').map(num).collect::<anyhow::Result<_>>()?)
    };
    Ok(SweepParam {
        path: path.trim().to_string(),
        draw,
    })
}

fn csv_header(params: &[SweepParam], nseg: usize) -> String {
    let mut s = String::from("sample");
    for p in params {
        let _ = write!(s, ",{}", p.path);
    }
    s.push_str(",lc_detected,lc_frequency_rad_s,lc_peak_to_peak");
    for k in 0..nseg {
        let _ = write!(s, ",segment_{}", k + 1);
    }
    s.push_str(",final_error,error\n");
    s
}

fn csv_row(r: &SweepRow, nseg: usize) -> String {
    let mut s = format!("{}", r.index);
    for v in &r.values {
        let _ = write!(s, ",{v}");
    }
    let _ = write!(
        s,
        ",{},{},{}",
        u8::from(r.lc_detected),
        r.lc_frequency_rad_s,
        r.lc_peak_to_peak
    );
    for k in 0..nseg {
        match r.segment_outcomes.get(k) {
            Some(o) => {
                let _ = write!(s, ",{o}");
            }
            None => s.push(','),
        }
    }
    let err = r.error.as_deref().unwrap_or("").replace(['"', '\n'], " ");
    let _ = writeln!(s, ",{},\"{}\"", r.final_error, err);
    s
}

/// Run the sweep.
pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    let outputs: Vec<(&str, &std::path::Path)> = [("--out", &a.out), ("--plot", &a.plot)]
        .into_iter()
        .filter_map(|(n, p)| p.as_deref().map(|p| (n, p)))
        .collect();
    crate::output::check_outputs(&[("scenario", &a.scenario)], &outputs)?;
    let sc = super::load_scenario(&a.scenario)?;
    let params: Vec<SweepParam> = a
        .params
        .iter()
        .map(|p| parse_param(p, a.grid, a.max_samples))
        .collect::<anyhow::Result<_>>()?;
    let plan = match (a.grid, a.samples, a.lhs) {
        (true, None, false) => Plan::Grid,
        (true, _, _) => return Err(bad("--grid takes no --samples or --lhs".into())),
        (false, Some(n), false) => Plan::Random { samples: n },
        (false, Some(n), true) => Plan::LatinHypercube { samples: n },
        (false, None, _) => return Err(bad("give --samples N (or --grid)".into())),
    };
    let nseg = sc
        .reference
        .half_period()
        .map_or(0, |h| (sc.sim.t_end / h + 1e-9).floor() as usize);
    if a.segment == 0 || (nseg > 0 && a.segment > nseg) {
        return Err(bb_core::Error::Scenario(bb_core::error::invalid(
            "--segment",
            format!(
                "must be a half period of the run, 1 to {nseg}, got {}",
                a.segment
            ),
        ))
        .into());
    }
    let total = bb_core::sweep::plan_size(&params, plan)?;
    if total as f64 > a.max_samples as f64 {
        let what = if a.grid { "the grid" } else { "--samples" };
        return Err(bb_core::Error::Scenario(bb_core::error::invalid(
            what,
            format!(
                "{total} runs, over the budget of {} (--max-samples raises it)",
                a.max_samples
            ),
        ))
        .into());
    }
    // Stream into a temporary file next to the output; it becomes the output only at the end.
    let mut tmp = match &a.out {
        Some(p) => {
            let mut t = crate::output::temp_next_to(p)?;
            t.write_all(csv_header(&params, nseg).as_bytes())?;
            Some(std::io::BufWriter::new(t))
        }
        None => None,
    };
    crate::interrupt::cancellable();
    let bar = if a.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(total as u64)
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} samples  {per_sec}  ETA {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    // Keep what the map and the threshold need: the first two values and the outcome.
    let mut kept: Vec<(f64, f64, Option<bool>, bool)> = Vec::new();
    let mut failed = 0usize;
    let start = std::time::Instant::now();
    let n = sweep(
        &sc,
        &params,
        plan,
        SweepOptions {
            seed: a.seed,
            threads: a.threads,
            chunk: 256,
            range: None,
            keep_trajectories: false,
        },
        |rows| {
            for r in rows {
                if let Some(w) = tmp.as_mut() {
                    w.write_all(csv_row(r, nseg).as_bytes())
                        .map_err(|e| bb_core::Error::Io {
                            path: "sweep output".into(),
                            source: e,
                        })?;
                }
                if r.error.is_some() {
                    failed += 1;
                }
                let seg = r
                    .segment_outcomes
                    .get(a.segment.saturating_sub(1))
                    .map(|o| *o == 1);
                kept.push((
                    r.values[0],
                    r.values.get(1).copied().unwrap_or(f64::NAN),
                    seg,
                    r.lc_detected,
                ));
            }
            Ok(())
        },
        |done, _| {
            bar.set_position(done as u64);
            if crate::interrupt::requested() {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        },
    )?;
    if crate::interrupt::requested() {
        // The streamed temporary file is dropped (removed) here; nothing is written.
        drop(tmp);
        bar.finish_and_clear();
        return Err(bb_core::Error::Interrupted.into());
    }
    bar.finish_and_clear();
    let secs = start.elapsed().as_secs_f64();
    eprintln!(
        "{n} samples in {secs:.2} s ({:.0} samples/s), {failed} failed",
        n as f64 / secs.max(1e-9)
    );
    // The switch of the chosen half period's outcome along the first parameter.
    let (vals, outs): (Vec<f64>, Vec<bool>) =
        kept.iter().filter_map(|k| k.2.map(|o| (k.0, o))).unzip();
    if !vals.is_empty() {
        let settled = outs.iter().filter(|o| **o).count();
        println!(
            "half period {}: {} settled, {} oscillating",
            a.segment,
            settled,
            outs.len() - settled
        );
        if settled > 0 && settled < outs.len() {
            if let Some((t, err, below)) = threshold(&vals, &outs) {
                println!(
                    "threshold in {}: {:.6} ({} below, {} above; {} of {} samples on the wrong side)",
                    params[0].path, t, if below { "settled" } else { "oscillating" }, if below { "oscillating" } else { "settled" }, err, outs.len()
                );
            }
        }
    } else {
        let det = kept.iter().filter(|k| k.3).count();
        println!("limit cycle detected in {det} of {} samples", kept.len());
    }
    // The map first: the CSV and the plot become outputs together, or neither does.
    let plot = match &a.plot {
        Some(p) => {
            let names: Vec<(&str, &str)> = params
                .iter()
                .map(|p| (p.path.as_str(), sc.unit_of(&p.path)))
                .collect();
            let title = format!("Sweep of {}: {} samples", sc.name, kept.len());
            let svg = crate::plot::sweep_map_svg(&title, &names, &kept, a.segment)?;
            let mut t = crate::output::temp_next_to(p)?;
            t.write_all(&crate::output::figure(p, svg)?)
                .with_context(|| format!("cannot write {}", p.display()))?;
            Some((t, p))
        }
        None => None,
    };
    if let (Some(w), Some(p)) = (tmp, &a.out) {
        let t = w
            .into_inner()
            .map_err(|e| anyhow::anyhow!("cannot write {}: {}", p.display(), e.error()))?;
        crate::output::persist(t, p)?;
    }
    if let Some((t, p)) = plot {
        crate::output::persist(t, p)?;
    }
    Ok(ExitCode::SUCCESS)
}
