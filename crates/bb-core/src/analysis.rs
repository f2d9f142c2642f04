//! Measurements on a run: the limit-cycle classifier and the per-half-period outcomes,
//! and the run summary of FORMATS.md section 8.

use crate::scenario::Scenario;
use crate::sim::SimResponse;
use serde::Serialize;

/// Limit cycle measured on a signal inside a time window.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LimitCycle {
    /// Signal name.
    pub signal: String,
    /// Window (s).
    pub window: [f64; 2],
    /// A sustained oscillation: at least two full periods, and the peak-to-peak of the
    /// second half of the window at least half that of the first half (not decaying).
    pub detected: bool,
    /// 2 pi / period (rad/s); null when fewer than two up-crossings.
    pub frequency_rad_s: Option<f64>,
    /// Mean interval between mean-level up-crossings (s).
    pub period_s: Option<f64>,
    /// max - min of the signal in the window.
    pub peak_to_peak: f64,
    /// Number of full periods between the first and last up-crossing.
    pub cycles: usize,
    /// Mean level used for the crossings.
    pub mean: f64,
}

fn window_slice<'a>(t: &'a [f64], y: &'a [f64], t0: f64, t1: f64) -> (&'a [f64], &'a [f64]) {
    let a = t.partition_point(|&ti| ti < t0 - 1e-12);
    let b = t.partition_point(|&ti| ti <= t1 + 1e-12);
    (&t[a..b], &y[a..b])
}

fn peak_to_peak(y: &[f64]) -> f64 {
    if y.is_empty() {
        return 0.0;
    }
    let (lo, hi) = y
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
            (l.min(v), h.max(v))
        });
    hi - lo
}

/// Detect a sustained oscillation of `y(t)` in `[t0, t1]`. Up-crossings of the mean level
/// are found with a Schmitt trigger of 5 % of the peak-to-peak (so noise does not create
/// spurious crossings), and each crossing time is interpolated linearly at the mean level.
pub fn limit_cycle(signal: &str, t: &[f64], y: &[f64], window: [f64; 2]) -> LimitCycle {
    let (tw, yw) = window_slice(t, y, window[0], window[1]);
    let pp = peak_to_peak(yw);
    let mean = if yw.is_empty() {
        0.0
    } else {
        yw.iter().sum::<f64>() / yw.len() as f64
    };
    let hyst = 0.05 * pp;
    let mut crossings = Vec::new();
    let mut armed = false;
    for i in 1..yw.len() {
        if yw[i - 1] < mean - hyst {
            armed = true;
        }
        if armed && yw[i - 1] < mean && yw[i] >= mean && pp > 0.0 {
            let f = (mean - yw[i - 1]) / (yw[i] - yw[i - 1]);
            crossings.push(tw[i - 1] + f * (tw[i] - tw[i - 1]));
            armed = false;
        }
    }
    let cycles = crossings.len().saturating_sub(1);
    let period = if cycles >= 1 {
        Some((crossings[cycles] - crossings[0]) / cycles as f64)
    } else {
        None
    };
    let half = 0.5 * (window[0] + window[1]);
    let (_, y1) = window_slice(t, y, window[0], half);
    let (_, y2) = window_slice(t, y, half, window[1]);
    let sustained = peak_to_peak(y2) >= 0.5 * peak_to_peak(y1) && pp > 0.0;
    LimitCycle {
        signal: signal.to_string(),
        window,
        detected: cycles >= 2 && sustained,
        frequency_rad_s: period.map(|p| 2.0 * std::f64::consts::PI / p),
        period_s: period,
        peak_to_peak: pp,
        cycles,
        mean,
    }
}

/// Outcome of one half period of a square-wave reference.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SegmentOutcome {
    /// Start of the half period (s).
    pub t0: f64,
    /// End of the half period (s).
    pub t1: f64,
    /// `settled` or `oscillating`.
    pub outcome: &'static str,
    /// Peak-to-peak of the signal over the last 3 s of the half period.
    pub peak_to_peak: f64,
}

/// Length of the tail of a half period that decides its outcome (s).
pub const SETTLE_WINDOW_S: f64 = 3.0;
/// Peak-to-peak below which a half period counts as settled (rad).
pub const SETTLE_THRESHOLD: f64 = 2e-3;

/// One outcome per complete half period of length `half` inside the log.
pub fn half_period_outcomes(t: &[f64], y: &[f64], half: f64, t_end: f64) -> Vec<SegmentOutcome> {
    // Whole half periods up to t_end (1e-9 s of slack for its rounding, less for a run
    // shorter than a second): counted once, so a tiny run with a tiny period ends.
    let slack = 1e-9_f64.min(1e-9 * t_end.abs());
    let n = ((t_end + slack) / half).floor();
    let n = if n.is_finite() && n > 0.0 {
        n as u64
    } else {
        0
    };
    let mut out = Vec::with_capacity(n.min(1 << 20) as usize);
    for h in 0..n {
        let t0 = h as f64 * half;
        let t1 = (h + 1) as f64 * half;
        let a = t.partition_point(|&ti| ti < t1 - SETTLE_WINDOW_S - 1e-12);
        let b = t.partition_point(|&ti| ti < t1 - 1e-12);
        let pp = peak_to_peak(&y[a..b]);
        out.push(SegmentOutcome {
            t0,
            t1,
            outcome: if pp < SETTLE_THRESHOLD {
                "settled"
            } else {
                "oscillating"
            },
            peak_to_peak: pp,
        });
    }
    out
}

/// Controller block of the summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControllerSummary {
    /// Controller kind.
    pub kind: String,
    /// Gain row.
    #[serde(rename = "K")]
    pub k: Vec<f64>,
    /// Closed-loop poles of the nominal sampled-data loop, `[re, im]` in rad/s.
    pub closed_loop_poles_s: Vec<[f64; 2]>,
    /// Design poles when the gain was designed, `[re, im]` in rad/s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub design_poles_s: Option<Vec<[f64; 2]>>,
    /// Sample time (s); absent for a continuous-time law.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sample_time: Option<f64>,
}

/// The run summary (FORMATS.md section 8).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// Resolved controller (absent for open-loop runs).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub controller: Option<ControllerSummary>,
    /// Integrator counters.
    pub stats: crate::integrate::StepStats,
    /// Limit cycle, when `[analysis] limit_cycle` is given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub limit_cycle: Option<LimitCycle>,
    /// One outcome per half period of a square-wave reference.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub segments: Vec<SegmentOutcome>,
    /// State at t_end.
    pub final_state: Vec<f64>,
    /// What a nonlinear law's paper measures on the run (see
    /// [`crate::controller::law_summary`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub law: Option<crate::controller::LawSummary>,
}

pub(crate) fn signal<'a>(r: &'a SimResponse, name: &str) -> &'a [f64] {
    r.signal(name).unwrap_or(&[])
}

/// First time |y| reaches `level` (linear interpolation between log samples).
pub(crate) fn first_reach(t: &[f64], y: &[f64], level: f64) -> Option<f64> {
    for k in 0..y.len() {
        if y[k].abs() >= level {
            if k == 0 {
                return Some(t[0]);
            }
            let (a, b) = (y[k - 1].abs(), y[k].abs());
            return Some(t[k - 1] + (level - a) / (b - a) * (t[k] - t[k - 1]));
        }
    }
    None
}

/// Step-response figures of `y` toward `target` from `y0`: overshoot (fraction of the step)
/// and the 2 % settling time.
pub(crate) fn step_metrics(
    t: &[f64],
    y: &[f64],
    y0: f64,
    target: f64,
) -> (Option<f64>, Option<f64>) {
    let step = target - y0;
    if step == 0.0 || y.is_empty() {
        return (None, None);
    }
    let peak = y
        .iter()
        .map(|v| (v - y0) / step)
        .fold(f64::NEG_INFINITY, f64::max);
    let last_out = y
        .iter()
        .rposition(|v| (v - target).abs() > 0.02 * step.abs());
    let settle = match last_out {
        None => Some(t[0]),
        Some(k) if k + 1 < t.len() => Some(t[k + 1]),
        Some(_) => None,
    };
    (Some(peak - 1.0), settle)
}

/// Summarise a run of `sc`.
pub fn summarize(sc: &Scenario, r: &SimResponse) -> Summary {
    let controller = sc.controller_info.as_ref().map(|c| ControllerSummary {
        kind: c.kind.clone(),
        k: c.k.clone(),
        closed_loop_poles_s: c.closed_loop_poles_s.iter().map(|p| [p.re, p.im]).collect(),
        design_poles_s: c
            .design_poles_s
            .as_ref()
            .map(|v| v.iter().map(|p| [p.re, p.im]).collect()),
        sample_time: c.sample_time,
    });
    let limit_cycle = sc
        .limit_cycle
        .as_ref()
        .map(|lc| limit_cycle(&lc.signal, &r.time, &r.states[lc.index], lc.window));
    // Outcomes are judged on the beam angle; on a plant without one, on the ball position.
    let segments = match sc.reference.half_period() {
        Some(half) => {
            let y = r
                .states
                .get(sc.rig.plant.judged_state())
                .map_or(&[][..], |v| v.as_slice());
            half_period_outcomes(&r.time, y, half, sc.sim.t_end)
        }
        None => Vec::new(),
    };
    Summary {
        scenario: sc.name.clone(),
        controller,
        stats: r.stats,
        limit_cycle,
        segments,
        final_state: r.final_state.clone(),
        law: crate::controller::law_summary(sc, r),
    }
}

pub use crate::controller::law_summary;
