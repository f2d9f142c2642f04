//! Monte-Carlo and grid sweeps over scenario parameters (dotted paths such as `effect.0.a2`).
//!
//! Sample `i` draws its values from its own random stream (`ChaCha8Rng` seeded with `seed`,
//! stream `i`), and a Latin hypercube's strata come from one permutation per parameter drawn
//! from a reserved stream, so a sweep gives the same rows for any number of threads and any
//! chunking. Samples run in chunks (in parallel inside a chunk with the `parallel` feature);
//! after each chunk the rows go to the caller's sink in sample order and the progress hook is
//! told, so a sweep larger than memory streams to disk.

use crate::analysis::{half_period_outcomes, limit_cycle};
use crate::error::{invalid, Result};
use crate::scenario::Scenario;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::ops::ControlFlow;

/// How a parameter is drawn.
#[derive(Debug, Clone, PartialEq)]
pub enum Draw {
    /// Uniform on `[lo, hi]`.
    Uniform {
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
    },
    /// Normal.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation.
        std: f64,
    },
    /// Given values (a grid axis).
    Values(Vec<f64>),
}

/// One swept parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepParam {
    /// Dotted path in the scenario.
    pub path: String,
    /// Its distribution or values.
    pub draw: Draw,
}

/// Which samples to run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Plan {
    /// Independent random draws.
    Random {
        /// Number of samples.
        samples: usize,
    },
    /// Latin hypercube over uniform ranges (normal draws use their quantiles).
    LatinHypercube {
        /// Number of samples.
        samples: usize,
    },
    /// The product of every parameter's `Values`.
    Grid,
}

/// Options of a sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepOptions {
    /// Seed of the random streams.
    pub seed: u64,
    /// Worker threads (None: all cores).
    pub threads: Option<usize>,
    /// Samples per chunk between sink calls (default 256).
    pub chunk: usize,
    /// Run only the samples `[start, end)` of the plan (a distributed worker's share); the
    /// rows are the same as in the whole sweep.
    pub range: Option<(usize, usize)>,
    /// Keep each sample's logged states ([`SweepRow::trajectory`]); off by default, so a
    /// sweep holds only its metrics.
    pub keep_trajectories: bool,
}

impl Default for SweepOptions {
    fn default() -> Self {
        SweepOptions {
            seed: 0,
            threads: None,
            chunk: 256,
            range: None,
            keep_trajectories: false,
        }
    }
}

/// The logged states of one sample, kept when [`SweepOptions::keep_trajectories`] is set.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Log times (s).
    pub time: Vec<f64>,
    /// States at the log times, one vector per state.
    pub states: Vec<Vec<f64>>,
}

/// Metrics of one sample (the limit-cycle classifier of [`crate::analysis`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SweepRow {
    /// Sample index.
    pub index: usize,
    /// Parameter values, in parameter order.
    pub values: Vec<f64>,
    /// A sustained oscillation in the limit-cycle window.
    pub lc_detected: bool,
    /// Its frequency (rad/s), NaN when none.
    pub lc_frequency_rad_s: f64,
    /// Peak-to-peak of the signal in the window.
    pub lc_peak_to_peak: f64,
    /// Per half period of a square-wave reference: 1 settled, 0 oscillating.
    pub segment_outcomes: Vec<u8>,
    /// |x - x_ref| at the end of the run (m).
    pub final_error: f64,
    /// The error, when this sample's scenario failed (invalid value or failed run).
    pub error: Option<String>,
    /// The run's logged states, when asked for.
    pub trajectory: Option<Trajectory>,
}

/// Number of samples of a plan.
pub fn plan_size(params: &[SweepParam], plan: Plan) -> Result<usize> {
    match plan {
        Plan::Random { samples } | Plan::LatinHypercube { samples } => Ok(samples),
        Plan::Grid => {
            let mut n = 1usize;
            for p in params {
                match &p.draw {
                    Draw::Values(v) if !v.is_empty() => n = n.saturating_mul(v.len()),
                    _ => {
                        return Err(invalid(
                            format!("sweep.{}", p.path),
                            "a grid needs a list of values for every parameter",
                        )
                        .into())
                    }
                }
            }
            Ok(n)
        }
    }
}

/// Values of sample `i`.
pub fn sample_values(
    params: &[SweepParam],
    plan: Plan,
    seed: u64,
    i: usize,
    lhs_perm: &[Vec<usize>],
) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(i as u64);
    match plan {
        Plan::Grid => {
            let mut rem = i;
            let mut out = vec![0.0; params.len()];
            for (d, p) in params.iter().enumerate().rev() {
                if let Draw::Values(v) = &p.draw {
                    out[d] = v[rem % v.len()];
                    rem /= v.len();
                }
            }
            out
        }
        Plan::Random { .. } => params
            .iter()
            .map(|p| draw(&p.draw, &mut rng, None))
            .collect(),
        Plan::LatinHypercube { samples } => params
            .iter()
            .enumerate()
            .map(|(d, p)| {
                let stratum = lhs_perm[d][i];
                let u = (stratum as f64 + rng.gen::<f64>()) / samples as f64;
                draw(&p.draw, &mut rng, Some(u))
            })
            .collect(),
    }
}

fn draw(d: &Draw, rng: &mut ChaCha8Rng, u: Option<f64>) -> f64 {
    match d {
        Draw::Uniform { lo, hi } => lo + (hi - lo) * u.unwrap_or_else(|| rng.gen::<f64>()),
        Draw::Normal { mean, std } => match u {
            // Stratified draw: the normal quantile of the stratum position.
            Some(u) => mean + std * normal_quantile(u),
            None => Normal::new(*mean, *std).map_or(*mean, |n| n.sample(rng)),
        },
        Draw::Values(v) => v[rng.gen_range(0..v.len())],
    }
}

fn normal_quantile(u: f64) -> f64 {
    // Acklam's rational approximation (relative error < 1.2e-9).
    let a = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.383577518672690e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    let b = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    let c = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    let d = [
        7.784695709041462e-3,
        3.224671290700398e-1,
        2.445134137142996,
        3.754408661907416,
    ];
    let u = u.clamp(1e-300, 1.0 - 1e-16);
    if u < 0.02425 {
        let q = (-2.0 * u.ln()).sqrt();
        (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5])
            / ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1.0)
    } else if u > 1.0 - 0.02425 {
        -normal_quantile(1.0 - u)
    } else {
        let q = u - 0.5;
        let r = q * q;
        (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q
            / (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1.0)
    }
}

/// Run one sample.
pub fn run_sample(
    base: &Scenario,
    params: &[SweepParam],
    index: usize,
    values: Vec<f64>,
    keep_trajectory: bool,
) -> SweepRow {
    let overrides: Vec<(&str, toml::Value)> = params
        .iter()
        .zip(&values)
        .map(|(p, v)| (p.path.as_str(), toml::Value::Float(*v)))
        .collect();
    let mut row = SweepRow {
        index,
        values,
        lc_detected: false,
        lc_frequency_rad_s: f64::NAN,
        lc_peak_to_peak: f64::NAN,
        segment_outcomes: Vec::new(),
        final_error: f64::NAN,
        error: None,
        trajectory: None,
    };
    let sc = match base.with_overrides(&overrides) {
        Ok(s) => s,
        Err(e) => {
            row.error = Some(e.to_string());
            return row;
        }
    };
    let r = match crate::sim::simulate(&sc) {
        Ok(r) => r,
        Err(e) => {
            row.error = Some(e.to_string());
            return row;
        }
    };
    let (index_sig, window) = match &sc.limit_cycle {
        Some(lc) => (lc.index, lc.window),
        None => (
            sc.rig.plant.judged_state(),
            [0.5 * sc.sim.t_end, sc.sim.t_end],
        ),
    };
    let lc = limit_cycle("", &r.time, &r.states[index_sig], window);
    row.lc_detected = lc.detected;
    row.lc_frequency_rad_s = if lc.detected {
        lc.frequency_rad_s.unwrap_or(f64::NAN)
    } else {
        f64::NAN
    };
    row.lc_peak_to_peak = lc.peak_to_peak;
    if let Some(half) = sc.reference.half_period() {
        let y = r
            .states
            .get(sc.rig.plant.judged_state())
            .map_or(&[][..], |v| v.as_slice());
        row.segment_outcomes = half_period_outcomes(&r.time, y, half, sc.sim.t_end)
            .iter()
            .map(|s| u8::from(s.outcome == "settled"))
            .collect();
    }
    row.final_error = (r.final_state[0] - sc.reference.value(sc.sim.t_end)).abs();
    if keep_trajectory {
        row.trajectory = Some(Trajectory {
            time: r.time,
            states: r.states,
        });
    }
    row
}

/// Run a sweep. Rows reach `sink` chunk by chunk in sample order; `progress(done, total)`
/// may return `Break` to stop after the current chunk. Returns the number of samples run.
pub fn sweep<S, P>(
    base: &Scenario,
    params: &[SweepParam],
    plan: Plan,
    opts: SweepOptions,
    mut sink: S,
    mut progress: P,
) -> Result<usize>
where
    S: FnMut(&[SweepRow]) -> Result<()>,
    P: FnMut(usize, usize) -> ControlFlow<()>,
{
    for p in params {
        // Every path must exist and take a number: check once on the base scenario.
        let probe = match &p.draw {
            Draw::Uniform { lo, .. } => *lo,
            Draw::Normal { mean, .. } => *mean,
            Draw::Values(v) => *v
                .first()
                .ok_or_else(|| invalid(format!("sweep.{}", p.path), "empty list of values"))?,
        };
        base.with_overrides(&[(p.path.as_str(), toml::Value::Float(probe))])?;
    }
    let total = plan_size(params, plan)?;
    let lhs_perm: Vec<Vec<usize>> = match plan {
        Plan::LatinHypercube { samples } => params
            .iter()
            .enumerate()
            .map(|(d, _)| {
                let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
                rng.set_stream(u64::MAX - d as u64);
                let mut v: Vec<usize> = (0..samples).collect();
                v.shuffle(&mut rng);
                v
            })
            .collect(),
        _ => Vec::new(),
    };
    let chunk = opts.chunk.max(1);
    let run_chunk = |start: usize, end: usize| -> Vec<SweepRow> {
        let one = |i: usize| {
            run_sample(
                base,
                params,
                i,
                sample_values(params, plan, opts.seed, i, &lhs_perm),
                opts.keep_trajectories,
            )
        };
        #[cfg(feature = "parallel")]
        {
            use rayon::prelude::*;
            (start..end).into_par_iter().map(one).collect()
        }
        #[cfg(not(feature = "parallel"))]
        {
            (start..end).map(one).collect()
        }
    };
    #[cfg(feature = "parallel")]
    let pool = match opts.threads {
        Some(t) => Some(
            rayon::ThreadPoolBuilder::new()
                .num_threads(t.max(1))
                .build()
                .map_err(|e| invalid("sweep.threads", e.to_string()))?,
        ),
        None => None,
    };
    let (first, last) = opts
        .range
        .map_or((0, total), |(a, b)| (a.min(total), b.min(total)));
    let mut done = first;
    while done < last {
        let end = (done + chunk).min(last);
        #[cfg(feature = "parallel")]
        let rows = match &pool {
            Some(p) => p.install(|| run_chunk(done, end)),
            None => run_chunk(done, end),
        };
        #[cfg(not(feature = "parallel"))]
        let rows = run_chunk(done, end);
        sink(&rows)?;
        done = end;
        if progress(done - first, last - first).is_break() {
            break;
        }
    }
    Ok(done - first)
}

/// The value of a parameter at which a binary outcome switches, from sweep rows: the cut
/// that misclassifies the fewest samples when everything on one side has one outcome.
/// Returns `(threshold, misclassified, outcome below)`.
pub fn threshold(values: &[f64], outcome: &[bool]) -> Option<(f64, usize, bool)> {
    let mut idx: Vec<usize> = (0..values.len())
        .filter(|&i| values[i].is_finite())
        .collect();
    if idx.len() < 2 {
        return None;
    }
    idx.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let n = idx.len();
    let total_true = idx.iter().filter(|&&i| outcome[i]).count();
    let mut best: Option<(f64, usize, bool)> = None;
    let mut true_below = 0;
    for k in 1..n {
        if outcome[idx[k - 1]] {
            true_below += 1;
        }
        let false_below = k - true_below;
        let true_above = total_true - true_below;
        let false_above = (n - k) - true_above;
        // below = false, above = true; or the reverse
        let e1 = true_below + false_above;
        let e2 = false_below + true_above;
        let cut = 0.5 * (values[idx[k - 1]] + values[idx[k]]);
        for (err, below) in [(e1, false), (e2, true)] {
            if best.is_none_or(|b| err < b.1) {
                best = Some((cut, err, below));
            }
        }
    }
    best
}
