//! Windowed prediction (FORMATS.md section 6), the error metric of the measured-data loop.
//!
//! The log is cut into consecutive windows of `horizon_s`. In each window the model starts
//! from a state fitted to the window's own data (the initial state is a free parameter of the
//! window: measured positions as the starting guess, velocities from a local quadratic fit)
//! and is simulated open loop with the logged input under zero-order hold. Effect states at
//! a window start follow from the log where they can: the actuator-lag state exactly from
//! the logged input before the window (exact ZOH discretisation of the lag), the band memory
//! from the band's rules run over the beam's history ([`BeamTrack`]); only a band whose input
//! is not observed gets a free memory.

use super::lm::{jacobian, levenberg_marquardt_from, Known, LmOptions};
use crate::effects::band::{deadzone, rate_reversed, Band, BandMode, SampledPlay};
use crate::integrate::{Dopri5, IntegratorModel, State, StepStats, Workspace};
use crate::measured::MeasuredData;
use crate::plant::Role;
use crate::rig::Rig;
use crate::sim::{run_interval, IntervalState};
use nalgebra::{DMatrix, DVector};
use std::collections::VecDeque;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// Residual put in place of a prediction that failed (non-finite state): large, finite, so
/// the optimiser backs away instead of stopping.
const FAILED: f64 = 1e3;

/// Relative finite-difference step of the window fits' Jacobians.
const WINDOW_FD_REL: f64 = 1e-6;

/// How closely a window fit converges: it stops when a step lowers the window's weighted
/// cost by less than a fraction of it (the Levenberg-Marquardt test, and the frozen
/// Gauss-Newton steps' for a step taken and for the decrease their linear model predicts).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum WindowTol {
    /// 1e-9 (LM) and 1e-8 (frozen steps): the default, and what a finite difference over a
    /// model's parameter needs. The search's Levenberg-Marquardt differences the windows'
    /// residuals at a relative step of 1e-4; a window stopped 1e-5 of its cost short of its
    /// minimum is off by about 3e-3 of its residuals, which swamps such a difference (at
    /// 1e-5, the joint refit of dry ball friction and a sagging track's slope stopped 600
    /// in BIC short of where it reaches at this tolerance).
    #[default]
    Tight,
    /// 1e-5: for the derivative-free steps of the search (grids, scans, Brent's line
    /// searches), which compare costs and never difference them. The cost is only as exact
    /// as its simulation: with the integrator's tolerance at a thousandth of an output's
    /// noise ([`window_rtol`]), the predicted samples are off by up to about 1e-3 of the
    /// noise, which moves a window's cost of n unit residuals by about 2e-3 sqrt(n), some
    /// 1e-4 of it for n = 40: gains far below that are not the model's. On a window whose
    /// cost has kinks (where a band's or a friction's mode changes move) the tight test
    /// crawls along them with a rising damping.
    Loose,
}

impl WindowTol {
    /// The Levenberg-Marquardt test (relative decrease of the cost).
    fn lm(self) -> f64 {
        match self {
            WindowTol::Tight => 1e-9,
            WindowTol::Loose => 1e-5,
        }
    }

    /// The frozen Gauss-Newton steps' test (a step taken, and the decrease predicted).
    fn frozen(self) -> f64 {
        match self {
            WindowTol::Tight => 1e-8,
            WindowTol::Loose => 1e-5,
        }
    }
}

/// Where frozen Gauss-Newton steps no longer descend, the fit stops if their linear model
/// predicted less than this fraction of the cost (otherwise the full solver takes over).
const FROZEN_GIVE_UP: f64 = 1e-5;

/// Prediction of the log by one model, window by window.
pub struct WindowModel<'a> {
    /// The data.
    pub data: &'a MeasuredData,
    /// The model (the beam end removed: the log shows where the ball was).
    pub rig: Rig,
    /// Samples per window.
    pub per: usize,
    /// First sample of every window.
    pub starts: Vec<usize>,
    integ: IntegratorModel,
    lag: Option<Vec<f64>>,
    /// Band memory at every sample, from the play operator run over the observed band input.
    memory: Option<Vec<f64>>,
    /// Other band histories the data cannot rule out: Omega's rate bound moved down and up
    /// by twice the track's rate uncertainty (captures the rate estimate cannot confirm,
    /// or cannot exclude). A window whose start memory differs in one of them is fitted
    /// from each, and keeps the best.
    memory_alt: Vec<Vec<f64>>,
    /// How long each window took the last time, shared by the window models of a search
    /// (see [`WindowTimes`]); `None`: the windows are handed out in their order.
    times: Option<Arc<WindowTimes>>,
    /// How closely each window fit converges.
    tol: WindowTol,
    /// Where its simulations are counted (`None`: nowhere).
    work: Option<Arc<WorkCount>>,
}

/// The simulation work of the window models that share it (a search's: see
/// [`super::Evaluator::work`]): how many window simulations were run and how many
/// right-hand sides they evaluated. The counts are the same on every run with the same
/// inputs, whatever the thread count and the machine's speed, so that a change meant to make
/// a fit cheaper is measured by them rather than by a wall time that drifts with the load.
#[derive(Debug, Default)]
pub struct WorkCount {
    sims: AtomicU64,
    rhs: AtomicU64,
}

impl WorkCount {
    /// Window simulations run (each from one initial state, to its end or until given up).
    pub fn simulations(&self) -> u64 {
        self.sims.load(Ordering::Relaxed)
    }

    /// Right-hand-side evaluations of those simulations.
    pub fn rhs_evaluations(&self) -> u64 {
        self.rhs.load(Ordering::Relaxed)
    }

    fn add(&self, stats: &StepStats) {
        self.sims.fetch_add(1, Ordering::Relaxed);
        self.rhs.fetch_add(stats.rhs_evals, Ordering::Relaxed);
    }
}

/// How long each window's last piece of work took (ns), shared by the window models of one
/// search. The cost of a window is much the same from one model to the next (its band
/// contacts, its stick-slip), and the longest ones, ten times the average, decide when a
/// map over the windows ends: [`WindowModel::map_windows_at`] hands the windows out longest
/// first, so that no core waits alone on a long window at the end (on a band log, 4.6 s of
/// a 60 s fit on 2 cores went that way). Only the order of the work depends on it: each
/// window's result is its own, and the results come back in window order.
#[derive(Debug)]
pub struct WindowTimes(Vec<AtomicU64>);

impl WindowTimes {
    /// For `n` windows, none timed yet.
    pub fn new(n: usize) -> Arc<WindowTimes> {
        Arc::new(WindowTimes((0..n).map(|_| AtomicU64::new(0)).collect()))
    }
}

/// The band memory along the log from the observed band input itself: the measured beam
/// angle (he2007, hauser, yu2009) or the commanded angle (beam_angle, through the lag when
/// there is one). The play operator (and Omega's deadzone, with the rate from a central
/// difference) run over that history gives the band state at every window start. For the
/// families whose beam angle is a state this is the fallback and the track's own starting
/// point; [`BeamTrack::band_memory`] replaces it.
fn band_memory_from_log(data: &MeasuredData, rig: &Rig, lag: Option<&[f64]>) -> Option<Vec<f64>> {
    let band = rig.effects.band?;
    let n = data.t.len();
    let alpha: Vec<f64> = match rig.plant.index_of(Role::Beam) {
        Some(_) => {
            let o = data.output(Role::Beam)?;
            o.values
                .iter()
                .map(|v| rig.effects.sensor.unmeasure(Role::Beam, *v))
                .collect()
        }
        None => match lag {
            Some(l) => l.to_vec(),
            None => {
                let d = (rig.effects.input_delay / data.ts).round() as usize;
                (0..n)
                    .map(|k| if k >= d { data.u[k - d] } else { data.u[0] })
                    .collect()
            }
        },
    };
    // The rate is a difference quotient of a quantised angle, whose sign flips with the
    // quantum: it is not evidence of a rest between samples.
    let mut play = SampledPlay::new(band, alpha[0]);
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let rate = if k > 0 && k + 1 < n {
            (alpha[k + 1] - alpha[k - 1]) / (2.0 * data.ts)
        } else {
            0.0
        };
        out.push(play.step(alpha[k], rate, false));
    }
    Some(out)
}

/// Relative tolerance of the window simulations: a thousandth of the smallest ratio of an
/// output's noise to its range, `1e-3 min(sigma / max(|y|, 10 sigma))`, within 1e-10 and
/// 1e-6. The solver's error over a window is then about 1e-3 of the noise at the largest
/// value the output takes; a tighter tolerance only costs steps (an actuator lag's
/// transient at every sample made them five times as many as without it at 1e-8). Noise-free
/// data (sigma at its floor, 1e-9) get 1e-10.
pub fn window_rtol(data: &MeasuredData) -> f64 {
    let ratio = data
        .outputs
        .iter()
        .map(|o| {
            let range = o.values.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            o.sigma / range.max(10.0 * o.sigma)
        })
        .fold(f64::INFINITY, f64::min);
    if ratio.is_finite() {
        (1e-3 * ratio).clamp(1e-10, 1e-6)
    } else {
        1e-8
    }
}

/// Sub-samples per sample interval at which the band's rules are applied along a track.
const TRACK_SUBSAMPLES: usize = 16;

/// The beam angle and its rate at every sample, as predicted by window fits of a model with
/// the plain play: a model-based smoother of the measured angle. The rate of the quantised
/// angle by differences is too coarse for Omega's rate bound (a quantum of 4.9e-4 rad over
/// 0.05 s is 1e-2 rad/s, against a bound of 2e-3 rad/s); the model, which knows the torque,
/// gives the rate to a few 1e-4 rad/s.
#[derive(Debug, Clone)]
pub struct BeamTrack {
    /// Beam angle (rad).
    pub alpha: Vec<f64>,
    /// Beam rate (rad/s).
    pub ad: Vec<f64>,
    /// Standard uncertainty of the rate (rad/s): from the disagreement of the two sets of
    /// windows at the samples both cover, `rms(ad_a - ad_b) / sqrt(2)`.
    pub ad_sigma: f64,
}

impl BeamTrack {
    /// The track of `rig`'s beam on `data`, when the rig has a band and the beam angle is a
    /// state (he2007, hauser, yu2009); `None` otherwise. The window fits can be
    /// warm-started from those of a track of a nearby rig (as returned here, with the track).
    pub fn of(
        data: &MeasuredData,
        rig: &Rig,
        horizon_s: f64,
        warm: Option<&[WindowFit]>,
        work: Option<&Arc<WorkCount>>,
    ) -> Option<(BeamTrack, Vec<WindowFit>)> {
        let band = rig.effects.band?;
        rig.plant.index_of(Role::Beam)?;
        let mut play = *rig;
        play.effects.band = Some(band.play());
        // The play's memory here comes from the measured angle: the track is what replaces it.
        let mut wm = WindowModel::with_track(data, play, horizon_s, None);
        wm.work = work.cloned();
        let n = data.t.len();
        let per = wm.per;
        // Two sets of windows, the second shifted by half a window: every sample is taken
        // from the window in which it lies nearest the middle, where a fitted trajectory is
        // most accurate (its rate at a window's edge is an extrapolation).
        let mut starts = wm.starts.clone();
        starts.extend(
            (0..)
                .map(|w| per / 2 + w * per)
                .take_while(|s| s + per <= n),
        );
        wm.starts = starts;
        let warm = warm.filter(|w| w.len() == wm.starts.len());
        let (per_window, fits): (Vec<Vec<State>>, Vec<WindowFit>) = wm
            .map_windows(|w, k0| {
                let f = wm.fit_window(k0, warm.map(|c| &c[w]));
                let states = wm
                    .states_from(k0, &f.p, BandStart::History)
                    .unwrap_or_default();
                (states, f)
            })
            .into_iter()
            .unzip();
        let measured = data.output(Role::Beam)?;
        // Samples no window covers (the tail, a failed window) keep the measured angle and
        // a rate by differences.
        let mut alpha: Vec<f64> = measured
            .values
            .iter()
            .map(|v| rig.effects.sensor.unmeasure(Role::Beam, *v))
            .collect();
        let mut ad: Vec<f64> = (0..n)
            .map(|k| {
                let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
                if b > a {
                    (alpha[b] - alpha[a]) / ((b - a) as f64 * data.ts)
                } else {
                    0.0
                }
            })
            .collect();
        let mid = (per as f64 - 1.0) / 2.0;
        let mut off_centre = vec![f64::INFINITY; n];
        let mut first: Vec<Option<f64>> = vec![None; n];
        let (mut sq, mut count) = (0.0, 0usize);
        for (w, &k0) in wm.starts.iter().enumerate() {
            for (i, x) in per_window[w].iter().enumerate() {
                match first[k0 + i] {
                    None => first[k0 + i] = Some(x[3]),
                    Some(v) => {
                        sq += (v - x[3]).powi(2);
                        count += 1;
                    }
                }
                let d = (i as f64 - mid).abs();
                if d < off_centre[k0 + i] {
                    off_centre[k0 + i] = d;
                    alpha[k0 + i] = x[2];
                    ad[k0 + i] = x[3];
                }
            }
        }
        let ad_sigma = if count > 0 {
            (sq / count as f64 / 2.0).sqrt()
        } else {
            0.0
        };
        Some((
            BeamTrack {
                alpha,
                ad,
                ad_sigma,
            },
            fits,
        ))
    }

    /// The band memory at every sample: He Zhen's rules (play of `a1` outside Omega, the
    /// deadzone inside, theta = dz(alpha) on leaving) applied along the track, between
    /// samples on the cubic Hermite interpolant of (alpha, ad).
    pub fn band_memory(&self, band: Band, ts: f64) -> Vec<f64> {
        self.band_memory_with(band, ts, 0.0)
    }

    /// [`BeamTrack::band_memory`] with Omega's rate bound moved by `shift` (rad/s).
    pub fn band_memory_with(&self, band: Band, ts: f64, shift: f64) -> Vec<f64> {
        let n = self.alpha.len();
        let mut out = Vec::with_capacity(n);
        let mut play = SampledPlay::new(band, self.alpha.first().copied().unwrap_or(0.0))
            .with_rate_shift(shift);
        let mut prev_ad = self.ad.first().copied().unwrap_or(0.0);
        for k in 0..n {
            if k > 0 {
                let (p0, p1) = (self.alpha[k - 1], self.alpha[k]);
                let (m0, m1) = (self.ad[k - 1] * ts, self.ad[k] * ts);
                for j in 1..=TRACK_SUBSAMPLES {
                    let s = j as f64 / TRACK_SUBSAMPLES as f64;
                    let (s2, s3) = (s * s, s * s * s);
                    let a = (2.0 * s3 - 3.0 * s2 + 1.0) * p0
                        + (s3 - 2.0 * s2 + s) * m0
                        + (-2.0 * s3 + 3.0 * s2) * p1
                        + (s3 - s2) * m1;
                    let v = ((6.0 * s2 - 6.0 * s) * p0
                        + (3.0 * s2 - 4.0 * s + 1.0) * m0
                        + (-6.0 * s2 + 6.0 * s) * p1
                        + (3.0 * s2 - 2.0 * s) * m1)
                        / ts;
                    // The rate is the interpolant's derivative: a sign change between two
                    // sub-samples is a rest.
                    play.step(a, v, rate_reversed(prev_ad, v));
                    prev_ad = v;
                }
            } else {
                play.step(self.alpha[0], self.ad[0], false);
            }
            out.push(play.theta());
        }
        out
    }
}

/// The band memories of a window model along a beam track: the history's (He Zhen's rules
/// along the track) and the alternatives the track's rate uncertainty cannot rule out
/// (Omega's rate bound moved down and up by twice it). They depend only on the track, the
/// band and the sample time, so a search that evaluates many models with one band and
/// track computes them once (each is a serial pass over the log at 16 sub-samples a sample:
/// 1.3 % of a band fit's CPU time before, on one core while the others waited).
#[derive(Debug, Clone, Default)]
pub struct BandMemories {
    /// The band memory at every sample; `None`: taken from the observed band input.
    memory: Option<Vec<f64>>,
    /// The alternative histories.
    alt: Vec<Vec<f64>>,
}

impl BandMemories {
    /// The memories of `band` along `track` (none without a band or a track of the log's
    /// length: the window model then takes them from the observed band input).
    pub fn of(data: &MeasuredData, band: Option<Band>, track: Option<&BeamTrack>) -> BandMemories {
        match (track, band) {
            (Some(t), Some(band)) if t.alpha.len() == data.t.len() => {
                let d = 2.0 * t.ad_sigma;
                let alt = if d > 0.0 && matches!(band, Band::BacklashDeadzone { .. }) {
                    vec![
                        t.band_memory_with(band, data.ts, -d),
                        t.band_memory_with(band, data.ts, d),
                    ]
                } else {
                    vec![]
                };
                BandMemories {
                    memory: Some(t.band_memory(band, data.ts)),
                    alt,
                }
            }
            _ => BandMemories::default(),
        }
    }
}

impl<'a> WindowModel<'a> {
    /// Model `rig` on `data` with windows of `horizon_s`.
    pub fn new(data: &'a MeasuredData, rig: Rig, horizon_s: f64) -> Self {
        Self::new_in(data, rig, horizon_s, None)
    }

    /// [`WindowModel::new`], its simulations (its beam track's too) counted in `work`.
    pub fn new_counted(
        data: &'a MeasuredData,
        rig: Rig,
        horizon_s: f64,
        work: &Arc<WorkCount>,
    ) -> Self {
        Self::new_in(data, rig, horizon_s, Some(work))
    }

    fn new_in(
        data: &'a MeasuredData,
        rig: Rig,
        horizon_s: f64,
        work: Option<&Arc<WorkCount>>,
    ) -> Self {
        let track = BeamTrack::of(data, &rig, horizon_s, None, work).map(|(t, _)| t);
        let mut wm = Self::with_track(data, rig, horizon_s, track.as_ref());
        wm.work = work.cloned();
        wm
    }

    /// [`WindowModel::new`] with the band memory rebuilt along a given beam track instead
    /// of computing one; `None` takes the memory from the observed band input itself.
    pub fn with_track(
        data: &'a MeasuredData,
        rig: Rig,
        horizon_s: f64,
        track: Option<&BeamTrack>,
    ) -> Self {
        let memories = BandMemories::of(data, rig.effects.band, track);
        Self::with_memories(data, rig, horizon_s, memories)
    }

    /// [`WindowModel::with_track`] with the band memories along the track already
    /// computed ([`BandMemories::of`] for this rig's band and the track).
    pub fn with_memories(
        data: &'a MeasuredData,
        mut rig: Rig,
        horizon_s: f64,
        memories: BandMemories,
    ) -> Self {
        rig.plant = rig.plant.without_x_limit();
        let per = data.window_len(horizon_s);
        let starts = data.window_starts(horizon_s);
        // Adaptive steps: an actuator lag or a delay can make the window stiff for a fixed
        // step. The tolerance follows from the data (see `window_rtol`): the solver's error
        // stays a thousandth of the quietest output's noise.
        let rtol = window_rtol(data);
        let integ = IntegratorModel::Dopri5(Dopri5 {
            rtol,
            atol: 1e-3 * rtol,
            h_max: data.ts,
            ..Dopri5::default()
        });
        let lag = crate::effects::input::lag_history(&rig.effects, &data.u, data.ts);
        let BandMemories { memory, alt } = memories;
        let memory = memory.or_else(|| band_memory_from_log(data, &rig, lag.as_deref()));
        WindowModel {
            data,
            rig,
            per,
            starts,
            integ,
            lag,
            memory,
            memory_alt: alt,
            times: None,
            tol: WindowTol::Tight,
            work: None,
        }
    }

    /// The same model, its simulations counted in `work`.
    pub fn counted(mut self, work: &Arc<WorkCount>) -> Self {
        self.work = Some(work.clone());
        self
    }

    /// The same model, its window fits converged to `tol`.
    pub fn with_tol(mut self, tol: WindowTol) -> Self {
        self.tol = tol;
        self
    }

    /// The same model, handing its windows out longest first by `times` (see
    /// [`WindowTimes`]); ignored unless it has one entry per window.
    pub fn timed(mut self, times: &Arc<WindowTimes>) -> Self {
        if times.0.len() == self.starts.len() {
            self.times = Some(times.clone());
        }
        self
    }

    /// `f(w, k0)` for every window `w` starting at sample `k0`, in window order; on rayon
    /// threads with the `parallel` feature (the results do not depend on the thread count).
    pub fn map_windows<T: Send>(&self, f: impl Fn(usize, usize) -> T + Sync + Send) -> Vec<T> {
        let all: Vec<usize> = (0..self.starts.len()).collect();
        self.map_windows_at(&all, f)
    }

    /// [`WindowModel::map_windows`] over the windows `ws` only, in their order.
    pub fn map_windows_at<T: Send>(
        &self,
        ws: &[usize],
        f: impl Fn(usize, usize) -> T + Sync + Send,
    ) -> Vec<T> {
        #[cfg(feature = "parallel")]
        {
            use rayon::prelude::*;
            let Some(times) = self.times.as_ref().filter(|_| ws.len() > 1) else {
                return ws.par_iter().map(|&w| f(w, self.starts[w])).collect();
            };
            // Longest first (ties, and windows never timed, in order), taken one at a time
            // by each thread.
            let mut order: Vec<usize> = (0..ws.len()).collect();
            order.sort_by_key(|&i| std::cmp::Reverse(times.0[ws[i]].load(Ordering::Relaxed)));
            let slots: Vec<Mutex<Option<T>>> = ws.iter().map(|_| Mutex::new(None)).collect();
            let next = AtomicUsize::new(0);
            let work = || loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(&i) = order.get(k) else {
                    break;
                };
                let w = ws[i];
                let t0 = std::time::Instant::now();
                let v = f(w, self.starts[w]);
                let ns = u64::try_from(t0.elapsed().as_nanos()).unwrap_or(u64::MAX);
                times.0[w].store(ns, Ordering::Relaxed);
                *slots[i].lock().expect("window slot") = Some(v);
            };
            rayon::scope(|s| {
                for _ in 1..rayon::current_num_threads().min(ws.len()) {
                    s.spawn(|_| work());
                }
                work();
            });
            slots
                .into_iter()
                .map(|m| {
                    m.into_inner()
                        .expect("window slot")
                        .expect("every window done")
                })
                .collect()
        }
        #[cfg(not(feature = "parallel"))]
        {
            ws.iter().map(|&w| f(w, self.starts[w])).collect()
        }
    }

    /// Whether windows can start from `start` in this model.
    pub fn has_start(&self, start: BandStart) -> bool {
        match start {
            BandStart::History => true,
            BandStart::Deadzone => {
                matches!(self.rig.effects.band, Some(Band::BacklashDeadzone { .. }))
            }
            BandStart::Alternative(i) => i < self.memory_alt.len(),
        }
    }

    /// Number of free initial-state parameters per window: the plant states, plus the band
    /// memory when the band's input is not observed.
    pub fn n_inner(&self) -> usize {
        self.rig.plant.nx() + usize::from(self.rig.effects.band.is_some() && self.memory.is_none())
    }

    /// Number of residuals per window.
    pub fn n_resid(&self) -> usize {
        self.per * self.data.outputs.len()
    }

    fn measured_to_state(&self, o: usize, y: f64) -> f64 {
        let out = &self.data.outputs[o];
        match out.role {
            Some(role) => self.rig.effects.sensor.unmeasure(role, y),
            None => y,
        }
    }

    fn state_to_measured(&self, o: usize, x: &State) -> f64 {
        let out = &self.data.outputs[o];
        let v = x[out.index];
        match out.role {
            Some(role) => self.rig.effects.sensor.measure(role, v),
            None => v,
        }
    }

    /// Starting guess, bounds and scales of a window's initial-state parameters.
    pub fn inner_start(&self, k0: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
        let nxp = self.rig.plant.nx();
        let mut p = vec![0.0; self.n_inner()];
        let mut scale = vec![0.0; self.n_inner()];
        let pairs = self.rig.plant.position_velocity_pairs();
        let m = self.per.min(5);
        for (o, out) in self.data.outputs.iter().enumerate() {
            let Some(&(_, vi)) = pairs.iter().find(|(pi, _)| *pi == out.index) else {
                continue;
            };
            let ys: Vec<f64> = (0..m)
                .map(|i| self.measured_to_state(o, out.values[k0 + i]))
                .collect();
            // Least-squares quadratic through the first samples: value and slope at the start.
            let (a0, a1) = quad_fit_start(&ys, self.data.ts);
            p[out.index] = a0;
            p[vi] = a1;
        }
        for (pi, vi) in pairs {
            let sy = self
                .data
                .outputs
                .iter()
                .find(|o| o.index == *pi)
                .map_or(1e-3, |o| (o.sigma * 10.0).max(1e-6));
            scale[*pi] = sy;
            scale[*vi] = sy / self.data.ts;
        }
        let mut lo = vec![f64::NEG_INFINITY; self.n_inner()];
        let mut hi = vec![f64::INFINITY; self.n_inner()];
        if let (Some(band), None) = (self.rig.effects.band, &self.memory) {
            let a1 = band.a1();
            p[nxp] = 0.0;
            lo[nxp] = -a1;
            hi[nxp] = a1;
            scale[nxp] = a1;
        }
        (p, lo, hi, scale)
    }

    /// Predicted measured outputs of window `k0` from initial parameters `p`, flattened as
    /// `[sample][output]`; `None` if the prediction failed.
    pub fn predict(&self, k0: usize, p: &[f64]) -> Option<Vec<f64>> {
        self.predict_from(k0, p, BandStart::History)
    }

    /// [`WindowModel::predict`] with an explicit choice of the band state at the start.
    pub fn predict_from(&self, k0: usize, p: &[f64], start: BandStart) -> Option<Vec<f64>> {
        let no = self.data.outputs.len();
        let mut out = Vec::with_capacity(self.per * no);
        self.simulate_window(k0, p, start, &mut |x| {
            for o in 0..no {
                out.push(self.state_to_measured(o, x));
            }
            true
        })?;
        Some(out)
    }

    /// The model state at every sample of window `k0` from initial parameters `p`.
    pub fn states_from(&self, k0: usize, p: &[f64], start: BandStart) -> Option<Vec<State>> {
        let mut out = Vec::with_capacity(self.per);
        self.simulate_window(k0, p, start, &mut |x| {
            out.push(*x);
            true
        })?;
        Some(out)
    }

    /// Simulate window `k0` from `p`, calling `at_sample` with the state at every sample;
    /// `Some(false)` when `at_sample` stopped it (by returning `false`), `None` when the
    /// prediction failed.
    fn simulate_window(
        &self,
        k0: usize,
        p: &[f64],
        start: BandStart,
        at_sample: &mut dyn FnMut(&State) -> bool,
    ) -> Option<bool> {
        let rig = &self.rig;
        let ts = self.data.ts;
        let nxp = rig.plant.nx();
        let mut x = State::zeros();
        for i in 0..nxp {
            x[i] = p[i];
        }
        if let (Some(i), Some(lag)) = (rig.lag_index(), &self.lag) {
            x[i] = lag[k0];
        }
        // Input reaching the plant at the window start, and the delayed switches pending.
        let delay = rig.effects.input_delay;
        let t0 = k0 as f64 * ts;
        let u_at = |j: isize| {
            if j < 0 {
                self.data.u[0]
            } else {
                self.data.u[j as usize]
            }
        };
        let back = (delay / ts).ceil() as isize + 1;
        let mut u_in = u_at(k0 as isize - back);
        let mut queue: VecDeque<(f64, f64)> = VecDeque::new();
        for j in (k0 as isize - back)..(k0 as isize) {
            let tsw = j as f64 * ts + delay;
            if tsw <= t0 + 1e-12 {
                u_in = u_at(j);
            } else {
                queue.push_back((tsw, u_at(j)));
            }
        }
        let mut modes = rig.initial_modes(&x, u_in);
        if let Some(band) = rig.effects.band {
            let alpha0 = rig.beam_angle(&x, u_in).0;
            match (start, band) {
                (BandStart::Deadzone, Band::BacklashDeadzone { a2, .. }) => {
                    // Captured (or just released) at the start: theta = dz(alpha); Omega
                    // proper if the fitted state lies inside it.
                    if modes.band != BandMode::Omega {
                        modes.band = BandMode::Hold;
                        modes.memory = deadzone(alpha0, a2);
                    }
                }
                (BandStart::Alternative(i), _) => {
                    modes.band = BandMode::Hold;
                    modes.memory = self.memory_alt[i][k0];
                }
                _ => {
                    modes.band = BandMode::Hold;
                    modes.memory = match &self.memory {
                        Some(m) => m[k0],
                        None => alpha0 + p[nxp].clamp(-band.a1(), band.a1()),
                    };
                }
            }
        }
        let mut ws = Workspace::default();
        let mut stats = StepStats::default();
        let count = |stats: &StepStats| {
            if let Some(w) = &self.work {
                w.add(stats);
            }
        };
        for i in 0..self.per {
            let k = k0 + i;
            if !at_sample(&x) {
                count(&stats);
                return Some(false);
            }
            if i + 1 == self.per {
                break;
            }
            let tk = k as f64 * ts;
            queue.push_back((tk + delay, self.data.u[k]));
            let r = run_interval(
                rig,
                &self.integ,
                IntervalState {
                    x: &mut x,
                    modes: &mut modes,
                    u_in: &mut u_in,
                    queue: &mut queue,
                    ws: &mut ws,
                    stats: &mut stats,
                },
                None,
                tk,
                tk + ts,
                10_000,
                &mut |_, _, _, _, _| {},
                &mut |_| {},
            );
            if r.is_err() || !x.iter().all(|v| v.is_finite()) {
                count(&stats);
                return None;
            }
        }
        count(&stats);
        Some(true)
    }

    /// Weighted residuals `(y - yhat) / sigma` of window `k0`.
    pub fn residuals(&self, k0: usize, p: &[f64]) -> Vec<f64> {
        self.residuals_from(k0, p, BandStart::History)
    }

    /// [`WindowModel::residuals_from`], given up (`None`) once the sum of their squares is
    /// known to be at least `bound`: a trial step of a window fit is kept only if it lowers
    /// the cost, so a trial that has spent that much by mid-window is rejected there. The
    /// sum runs in the order of `residuals_from`'s vector, whose sum of squares is at least
    /// any of its prefixes', so the decision is the one the whole vector gives. It is given
    /// up early only when a failed prediction (whose residuals are [`FAILED`]) would be
    /// rejected too: the window might fail after the point where it is given up.
    pub fn residuals_below(
        &self,
        k0: usize,
        p: &[f64],
        start: BandStart,
        bound: f64,
    ) -> Option<Vec<f64>> {
        let no = self.data.outputs.len();
        let n = self.per * no;
        let failed_cost: f64 = std::iter::repeat_n(FAILED * FAILED, n).sum();
        if !(failed_cost >= bound) {
            return Some(self.residuals_from(k0, p, start));
        }
        let mut r = Vec::with_capacity(n);
        let mut sum = 0.0;
        let mut i = 0;
        let done = self.simulate_window(k0, p, start, &mut |x| {
            for (o, out) in self.data.outputs.iter().enumerate() {
                let v = (out.values[k0 + i] - self.state_to_measured(o, x)) / out.sigma;
                r.push(v);
                sum += v * v;
            }
            i += 1;
            sum < bound
        });
        match done {
            Some(true) => Some(r),
            Some(false) => None,
            None => Some(vec![FAILED; n]),
        }
    }

    /// [`WindowModel::residuals`] with an explicit band start.
    pub fn residuals_from(&self, k0: usize, p: &[f64], start: BandStart) -> Vec<f64> {
        let no = self.data.outputs.len();
        match self.predict_from(k0, p, start) {
            Some(yhat) => {
                let mut r = Vec::with_capacity(yhat.len());
                for i in 0..self.per {
                    for (o, out) in self.data.outputs.iter().enumerate() {
                        r.push((out.values[k0 + i] - yhat[i * no + o]) / out.sigma);
                    }
                }
                r
            }
            None => vec![FAILED; self.per * no],
        }
    }

    /// Fit the initial state of window `k0`. With a warm start that carries a Jacobian of
    /// the right size (from an earlier fit of a nearby model), Gauss-Newton steps with that
    /// frozen Jacobian are tried first: the prediction is close to linear in the initial
    /// state over a window, so two or three of them converge at the cost of one simulation
    /// each. Where they stop short (no descent, or ten steps without converging), frozen
    /// steps with one fresh Jacobian, and then a full Levenberg-Marquardt solve, take over
    /// from the point reached: the fit is the same minimum whatever it was warm-started
    /// from (the `fit_windows` test).
    ///
    /// With several band starts, each is warm-started from the earlier fit made from the
    /// same start where the warm start holds one (see [`WindowFit::others`]): a captured
    /// and a free start differ in their initial states and Jacobians, and the better one's
    /// stood in for both before (on a saturation, friction and offset log, 42 % of the full
    /// solves of round 1's `backlash_deadzone` fit were such mismatched warm starts).
    pub fn fit_window(&self, k0: usize, warm: Option<&WindowFit>) -> WindowFit {
        let starts = self.other_band_starts(k0);
        // Each start from the warm fit's own fit from it, else from the warm fit.
        let warm_for =
            |st: BandStart| warm.map(|w| w.start_fit(st).unwrap_or((&w.p, w.jac.as_ref())));
        let mut best = self.fit_window_from(k0, warm_for(BandStart::History), BandStart::History);
        let from_history = best.cost();
        let mut others = Vec::with_capacity(starts.len());
        for st in starts {
            let mut f = self.fit_window_from(k0, warm_for(st), st);
            if f.cost() < best.cost() {
                std::mem::swap(&mut f, &mut best);
            }
            others.push(StartFit {
                start: f.start,
                p: f.p,
                jac: f.jac,
            });
        }
        best.history_cost = if others.is_empty() {
            f64::NAN
        } else {
            from_history
        };
        best.others = others;
        best
    }

    /// The best fit of window `k0` from the band's history (the start a held-out window
    /// is scored from) from the window's cold start and, with `warm` (a fit of the window
    /// by another model), from that fit's history start too; with its cost.
    pub fn history_refit(&self, k0: usize, warm: Option<&WindowFit>) -> (f64, WindowFit) {
        let from_warm = warm.and_then(|w| w.start_fit(BandStart::History));
        let scored = |f: WindowFit| (f.cost(), f);
        let cold = scored(self.fit_window_from(k0, None, BandStart::History));
        match from_warm {
            Some(w) => {
                let warm = scored(self.fit_window_from(k0, Some(w), BandStart::History));
                if warm.0 < cold.0 {
                    warm
                } else {
                    cold
                }
            }
            None => cold,
        }
    }

    /// The band starts window `k0` is also fitted from, besides the history's: a capture
    /// that the beam track can neither confirm nor exclude is a discrete choice, so the
    /// alternative histories whose memory differs at this start are fitted too, and the best
    /// fit is kept. Without a track (the band's input is the commanded angle), whether the
    /// ball starts captured is that choice. Each is a free parameter of the window (see
    /// [`WindowModel::n_choices`]).
    fn other_band_starts(&self, k0: usize) -> Vec<BandStart> {
        if !matches!(self.rig.effects.band, Some(Band::BacklashDeadzone { .. })) {
            return vec![];
        }
        let mut starts: Vec<BandStart> = if self.memory_alt.is_empty() {
            vec![BandStart::Deadzone]
        } else {
            vec![]
        };
        if let Some(m) = &self.memory {
            for (i, alt) in self.memory_alt.iter().enumerate() {
                if (alt[k0] - m[k0]).abs() > 1e-12
                    && !self.memory_alt[..i]
                        .iter()
                        .any(|o| (o[k0] - alt[k0]).abs() <= 1e-12)
                {
                    starts.push(BandStart::Alternative(i));
                }
            }
        }
        starts
    }

    /// Discrete choices made over all windows: the band starts fitted besides the history's
    /// (one free parameter each, counted by the BIC with the initial states).
    pub fn n_choices(&self) -> usize {
        self.starts
            .iter()
            .map(|&k0| self.other_band_starts(k0).len())
            .sum()
    }

    /// Fit the initial state of window `k0` from one band start.
    fn fit_window_from(
        &self,
        k0: usize,
        warm: Option<(&[f64], Option<&DMatrix<f64>>)>,
        start_mode: BandStart,
    ) -> WindowFit {
        let (p0, lo, hi, scale) = self.inner_start(k0);
        let n = p0.len();
        // Where the frozen steps stopped short: the fallback starts there, from what is
        // known at that point (its residuals, and the fresh Jacobian when the frozen steps
        // with it did not move): the solver would evaluate the same again.
        let mut stopped: Option<(Vec<f64>, Known)> = None;
        if let Some((p, Some(j))) = warm {
            if p.len() == n && j.ncols() == n && j.nrows() == self.n_resid() {
                match self.frozen_gauss_newton(k0, p, None, j, &lo, &hi, start_mode) {
                    Ok(f) => return f,
                    Err((q, r)) => {
                        // The warm Jacobian was another model's: one fresh Jacobian at the
                        // point reached, and frozen steps with it, before the full solver.
                        let fresh = jacobian(
                            &mut |x: &[f64]| self.residuals_from(k0, x, start_mode),
                            &q,
                            &r,
                            &hi,
                            &scale,
                            WINDOW_FD_REL,
                        );
                        match self.frozen_gauss_newton(
                            k0,
                            &q,
                            Some(r),
                            &fresh,
                            &lo,
                            &hi,
                            start_mode,
                        ) {
                            Ok(f) => return f,
                            Err((q2, r2)) => {
                                let unmoved =
                                    q2.iter().zip(&q).all(|(a, b)| a.to_bits() == b.to_bits());
                                let jac = unmoved.then_some(fresh);
                                stopped = Some((q2, Known { r: r2, jac }));
                            }
                        }
                    }
                }
            }
        }
        let (start, known) = match (stopped, warm) {
            (Some((q, k)), _) => (q, Some(k)),
            (None, Some((w, _))) if w.len() == n => (w.to_vec(), None),
            (None, Some((w, _))) if w.len() + 1 == n => {
                let mut q = w.to_vec();
                q.push(0.0);
                (q, None)
            }
            _ => (p0, None),
        };
        let opts = LmOptions {
            max_iter: 30,
            ftol: self.tol.lm(),
            xtol: 1e-9,
            fd_rel: WINDOW_FD_REL,
            final_jacobian: true,
        };
        let res = levenberg_marquardt_from(
            |p, bound| self.residuals_below(k0, p, start_mode, bound),
            &start,
            known,
            &lo,
            &hi,
            &scale,
            opts,
        );
        WindowFit {
            p: res.p,
            r: res.r,
            jac: res.jacobian,
            history_cost: f64::NAN,
            start: start_mode,
            others: Vec::new(),
        }
    }

    fn frozen_gauss_newton(
        &self,
        k0: usize,
        p: &[f64],
        r0: Option<Vec<f64>>,
        j: &DMatrix<f64>,
        lo: &[f64],
        hi: &[f64],
        start: BandStart,
    ) -> std::result::Result<WindowFit, (Vec<f64>, Vec<f64>)> {
        let n = p.len();
        let lu = (j.transpose() * j).lu();
        let mut p = p.to_vec();
        // The residuals at `p`, unless the caller has them already.
        let mut r = r0.unwrap_or_else(|| self.residuals_from(k0, &p, start));
        let mut cost: f64 = r.iter().map(|v| v * v).sum();
        let done = |p: Vec<f64>, r: Vec<f64>| {
            Ok(WindowFit {
                p,
                r,
                jac: Some(j.clone()),
                history_cost: f64::NAN,
                start,
                others: Vec::new(),
            })
        };
        for _ in 0..10 {
            let g = j.transpose() * DVector::from_column_slice(&r);
            let Some(step) = lu.solve(&(-&g)) else {
                return Err((p, r));
            };
            // Decrease predicted by the linear model: converged when it is negligible.
            let predicted = -(g.dot(&step));
            if predicted <= self.tol.frozen() * cost.max(1e-300) {
                return done(p, r);
            }
            let mut accepted = false;
            for frac in [1.0, 0.5, 0.25] {
                let q: Vec<f64> = (0..n)
                    .map(|i| (p[i] + frac * step[i]).clamp(lo[i], hi[i]))
                    .collect();
                // Rejected (at least `cost`) wherever it is given up.
                let Some(rq) = self.residuals_below(k0, &q, start, cost) else {
                    continue;
                };
                let cq: f64 = rq.iter().map(|v| v * v).sum();
                if cq < cost {
                    let drop = (cost - cq) / cost.max(1e-300);
                    p = q;
                    r = rq;
                    cost = cq;
                    accepted = true;
                    if drop < self.tol.frozen() {
                        return done(p, r);
                    }
                    break;
                }
            }
            if !accepted {
                // The frozen Jacobian no longer points downhill: fine if little was left to
                // gain, otherwise the full solver takes over.
                return if predicted <= FROZEN_GIVE_UP * cost {
                    done(p, r)
                } else {
                    Err((p, r))
                };
            }
        }
        // Ten steps and still descending: the frozen Jacobian converges linearly (it is
        // another model's, or the window's cost is far from quadratic), so this is not a
        // minimum. Taking it for one made the cost depend on the warm start: evaluated again
        // from its own windows a model's cost kept falling (40,718 -> 16,392 -> 11,066 on a
        // stick-slip log whose converged cost is 4,184), and a parameter fitted on that
        // cost came out wrong. The caller refreshes the Jacobian or runs the full solver.
        Err((p, r))
    }
}

/// The information `Jp^T Jp` that window `k0`, fitted at `fit`, holds on a model's
/// parameters, by variable projection. `J` is the window's residuals differentiated by each
/// parameter with the initial state held at its fit (`perturbed[c]`: the step of parameter
/// `c` and the model with it taken); `Jp` is what is left of `J` once its projection on the
/// span of the residuals' derivatives by the initial state is removed: what a change of the
/// parameters does that no change of the window's initial state can do. A parameter whose
/// effect is a change of the initial state (a position sensor's offset when the ball's
/// equation has no position in it) gets no information from the window, however well its
/// fit converged. A window whose band start one of the perturbed models lacks gives none.
pub fn projected_information(
    model: &WindowModel,
    k0: usize,
    fit: &WindowFit,
    perturbed: &[(f64, WindowModel)],
) -> DMatrix<f64> {
    let nf = perturbed.len();
    if perturbed.iter().any(|(_, m)| !m.has_start(fit.start)) || !model.has_start(fit.start) {
        return DMatrix::zeros(nf, nf);
    }
    let r0 = model.residuals_from(k0, &fit.p, fit.start);
    let (_, _, hi, scale) = model.inner_start(k0);
    let jx = jacobian(
        &mut |x: &[f64]| model.residuals_from(k0, x, fit.start),
        &fit.p,
        &r0,
        &hi,
        &scale,
        WINDOW_FD_REL,
    );
    let mut jt = DMatrix::zeros(r0.len(), nf);
    for (c, (h, m)) in perturbed.iter().enumerate() {
        let r1 = m.residuals_from(k0, &fit.p, fit.start);
        for i in 0..r0.len().min(r1.len()) {
            jt[(i, c)] = (r1[i] - r0[i]) / h;
        }
    }
    let jp = project_out(&jt, &jx);
    jp.transpose() * jp
}

/// `jt` less its projection on the column span of `jx` (the span from the SVD of `jx` with
/// its columns normalised; directions with a singular value below 1e-9 of the largest are
/// not in it).
pub fn project_out(jt: &DMatrix<f64>, jx: &DMatrix<f64>) -> DMatrix<f64> {
    if jx.ncols() == 0 || jx.nrows() == 0 {
        return jt.clone();
    }
    let mut a = jx.clone();
    for mut col in a.column_iter_mut() {
        let n = col.norm();
        if n > 0.0 {
            col /= n;
        }
    }
    let svd = a.svd(true, false);
    let Some(u) = svd.u else {
        return jt.clone();
    };
    let smax = svd.singular_values.max();
    let mut out = jt.clone();
    for (i, &sv) in svd.singular_values.iter().enumerate() {
        if sv > 1e-9 * smax {
            let ui = u.column(i);
            let coef = ui.transpose() * jt;
            out -= ui * coef;
        }
    }
    out
}

/// The band state at a window start.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BandStart {
    /// The play memory from the observed history (or fitted when unobserved).
    History,
    /// Captured by the deadzone: theta = dz(alpha) (`backlash_deadzone` only).
    Deadzone,
    /// The memory of one of the alternative band histories (`backlash_deadzone` only).
    Alternative(usize),
}

/// A window's fitted initial state, its residuals, and the Jacobian used.
#[derive(Debug, Clone)]
pub struct WindowFit {
    /// Initial-state parameters.
    pub p: Vec<f64>,
    /// Cost of the fit from the band's history alone, when the window also chose among
    /// other band starts (NaN: no choice was made, the cost is the fit's own). A held-out
    /// window of the cross-validation is scored at it: a choice made on the data it is
    /// scored on is a fitted parameter, not a prediction.
    pub history_cost: f64,
    /// Weighted residuals.
    pub r: Vec<f64>,
    /// Jacobian of the residuals with respect to `p`.
    pub jac: Option<DMatrix<f64>>,
    /// The band start the fit was made from (the best of those tried).
    pub start: BandStart,
    /// The fits from the other band starts tried, which a later fit of the same window
    /// warm-starts each start from.
    pub others: Vec<StartFit>,
}

impl WindowFit {
    /// Sum of the squared (weighted) residuals.
    pub fn cost(&self) -> f64 {
        self.r.iter().map(|v| v * v).sum()
    }

    /// The fit from band start `st` as a warm start (initial state, Jacobian): this fit's
    /// own when it was made from `st`, else the one kept in [`WindowFit::others`]; `None`
    /// when the window was not fitted from `st`.
    pub fn start_fit(&self, st: BandStart) -> Option<(&[f64], Option<&DMatrix<f64>>)> {
        if self.start == st {
            return Some((&self.p, self.jac.as_ref()));
        }
        self.others
            .iter()
            .find(|o| o.start == st)
            .map(|o| (o.p.as_slice(), o.jac.as_ref()))
    }
}

/// A window's fit from one band start, as a warm start: its initial state and Jacobian.
#[derive(Debug, Clone)]
pub struct StartFit {
    /// The band start.
    pub start: BandStart,
    /// Fitted initial state (as [`WindowFit::p`]).
    pub p: Vec<f64>,
    /// Jacobian of the residuals with respect to `p`.
    pub jac: Option<DMatrix<f64>>,
}

/// Value and slope at the first sample of the least-squares quadratic through `ys`.
fn quad_fit_start(ys: &[f64], ts: f64) -> (f64, f64) {
    let n = ys.len();
    if n < 3 {
        return (ys[0], if n == 2 { (ys[1] - ys[0]) / ts } else { 0.0 });
    }
    let mut ata = nalgebra::Matrix3::<f64>::zeros();
    let mut atb = nalgebra::Vector3::<f64>::zeros();
    for (i, &y) in ys.iter().enumerate() {
        let t = i as f64 * ts;
        let row = nalgebra::Vector3::new(1.0, t, t * t);
        ata += row * row.transpose();
        atb += row * y;
    }
    match ata.lu().solve(&atb) {
        Some(c) => (c[0], c[1]),
        None => (ys[0], 0.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_projection_removes_what_the_initial_state_can_do() {
        // Two initial-state columns; a parameter column that is their combination plus a
        // part orthogonal to both: only that part is left.
        let jx = DMatrix::from_row_slice(4, 2, &[1.0, 0.0, 1.0, 1.0, 1.0, 2.0, 1.0, 3.0]);
        let own = DVector::from_row_slice(&[1.0, -1.0, -1.0, 1.0]);
        assert!((jx.transpose() * &own).norm() < 1e-12);
        let jt = DMatrix::from_columns(&[&jx.column(0) * 3.0 - &jx.column(1) * 0.5 + &own]);
        let p = project_out(&jt, &jx);
        assert!((p.column(0) - &own).norm() < 1e-12, "{p}");
        // A pure shift of the initial state carries nothing.
        let shift = DMatrix::from_columns(&[jx.column(1) * 1e3]);
        assert!(project_out(&shift, &jx).norm() < 1e-9);
    }

    fn track(f: impl Fn(f64) -> (f64, f64), ts: f64, n: usize) -> BeamTrack {
        let (alpha, ad) = (0..n).map(|k| f(k as f64 * ts)).unzip();
        BeamTrack {
            alpha,
            ad,
            ad_sigma: 0.0,
        }
    }

    #[test]
    fn test_track_without_rest_in_the_band_gives_the_play() {
        // Turning points at |alpha| = 0.01, outside Omega's |alpha| < a2 + dalpha.
        let t = track(
            |t| (0.01 * (2.0 * t).sin(), 0.02 * (2.0 * t).cos()),
            0.05,
            400,
        );
        let bdz = Band::BacklashDeadzone {
            a1: 0.003,
            a2: 0.004,
            dalpha: 1e-4,
            dalphadot: 2e-3,
        };
        let with = t.band_memory(bdz, 0.05);
        let play = t.band_memory(Band::Backlash { a1: 0.003 }, 0.05);
        assert_eq!(with, play);
        // The play lags alpha by a1 on the way up and down.
        let k = 100; // t = 5 s: alpha falling
        assert!(
            (with[k] - (t.alpha[k] + 0.003)).abs() < 1e-12,
            "{}",
            with[k]
        );
    }

    #[test]
    fn test_track_turning_inside_the_band_restarts_the_memory_at_the_deadzone() {
        // alpha = 0.0028 - 0.003 (t - 1)^2: at rest at t = 1 inside Omega (|alpha| < a2 +
        // dalpha = 0.003); the rate bound 2e-3 rad/s is crossed again at t = 1 + 1/3, where
        // theta = dz(alpha, a2) restarts the play. The cubic Hermite interpolant is exact
        // for this quadratic.
        let t = track(
            |t| (0.0028 - 0.003 * (t - 1.0).powi(2), -0.006 * (t - 1.0)),
            0.05,
            61,
        );
        let bdz = Band::BacklashDeadzone {
            a1: 0.003,
            a2: 0.001,
            dalpha: 0.002,
            dalphadot: 2e-3,
        };
        let m = t.band_memory(bdz, 0.05);
        // First sub-sample (0.05 / 16 s apart) past the exit: t - 1 = 0.334375.
        let exit = 0.0028 - 0.003 * 0.334375f64.powi(2);
        assert!((m[30] - (exit - 0.001)).abs() < 1e-12, "memory {}", m[30]);
        // The plain play stays near its start, alpha(0) = -0.0002.
        let play = t.band_memory(Band::Backlash { a1: 0.003 }, 0.05);
        assert!((play[30] + 0.0002).abs() < 1e-9, "play {}", play[30]);
        // A rate bound moved to zero leaves only the instant of rest: captured at alpha = 0.0028.
        let strict = t.band_memory_with(bdz, 0.05, -2e-3);
        assert!((strict[30] - 0.0018).abs() < 1e-7, "strict {}", strict[30]);
    }
}
