//! Windowed prediction (FORMATS.md section 6), the error metric of the measured-data loop.
//!
//! The log is cut into consecutive windows of `horizon_s`. In each window the model starts
//! from a state fitted to the window's own data (the initial state is a free parameter of the
//! window: measured positions as the starting guess, velocities from a local quadratic fit,
//! and the backlash memory inside its band) and is simulated open loop with the logged input
//! under zero-order hold. The actuator-lag state at a window start is not free: it follows
//! exactly from the logged input before the window (exact ZOH discretisation of the lag).

use super::lm::{levenberg_marquardt, LmOptions};
use crate::integrate::{Dopri5, IntegratorModel, State, StepStats, Workspace};
use crate::measured::MeasuredData;
use crate::plant::PlantModel;
use crate::rig::{BandMode, Rig};
use crate::sim::{run_interval, IntervalState};
use nalgebra::{DMatrix, DVector};
use std::collections::VecDeque;

/// Residual put in place of a prediction that failed (non-finite state): large, finite, so
/// the optimiser backs away instead of stopping.
const FAILED: f64 = 1e3;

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
}

/// The band memory along the log when the band's input is observed: the measured beam angle
/// (he2007) or the commanded angle (beam_angle, through the lag when there is one). The play
/// operator (and Omega's deadzone, with the rate from a central difference) run over that
/// history gives the band state at every window start, so it is data, not a free parameter;
/// sensor noise far below the band width does not move the play.
fn band_memory_from_log(data: &MeasuredData, rig: &Rig, lag: Option<&[f64]>) -> Option<Vec<f64>> {
    use crate::rig::{deadzone, Band};
    let band = rig.effects.band?;
    let n = data.t.len();
    let alpha: Vec<f64> = match rig.plant {
        PlantModel::He2007(_) | PlantModel::Hauser(_) | PlantModel::Yu2009(_) => {
            let o = data.outputs.iter().find(|o| o.name == "alpha")?;
            o.values
                .iter()
                .map(|v| v / rig.effects.angle_sensor_scale)
                .collect()
        }
        PlantModel::BeamAngle(_) => match lag {
            Some(l) => l.to_vec(),
            None => {
                let d = (rig.effects.input_delay / data.ts).round() as usize;
                (0..n)
                    .map(|k| if k >= d { data.u[k - d] } else { data.u[0] })
                    .collect()
            }
        },
    };
    let a1 = band.a1();
    let mut m = alpha[0];
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let a = alpha[k];
        let rate = if k > 0 && k + 1 < n {
            (alpha[k + 1] - alpha[k - 1]) / (2.0 * data.ts)
        } else {
            0.0
        };
        match band {
            Band::BacklashDeadzone {
                a2,
                dalpha,
                dalphadot,
                ..
            } if rate.abs() < dalphadot && a.abs() < a2 + dalpha => {
                m = deadzone(a, a2);
            }
            _ => m = m.clamp(a - a1, a + a1),
        }
        out.push(m);
    }
    Some(out)
}

impl<'a> WindowModel<'a> {
    /// Model `rig` on `data` with windows of `horizon_s`.
    pub fn new(data: &'a MeasuredData, mut rig: Rig, horizon_s: f64) -> Self {
        match &mut rig.plant {
            PlantModel::He2007(p) => p.x_limit = f64::INFINITY,
            PlantModel::BeamAngle(p) => p.x_limit = f64::INFINITY,
            PlantModel::Hauser(p) => p.x_limit = f64::INFINITY,
            PlantModel::Yu2009(p) => p.x_limit = f64::INFINITY,
        }
        let per = data.window_len(horizon_s);
        let n = data.t.len();
        let starts: Vec<usize> = (0..)
            .map(|w| w * per)
            .take_while(|s| s + per <= n)
            .collect();
        // Adaptive steps: an actuator lag or a delay can make the window stiff for a fixed
        // step; rtol 1e-8 keeps the solver's noise far below any sensor's.
        let integ = IntegratorModel::Dopri5(Dopri5 {
            rtol: 1e-8,
            atol: 1e-11,
            h_max: data.ts,
            ..Dopri5::default()
        });
        let lag = rig.effects.actuator_lag.map(|tau| {
            // Exact ZOH response of the lag to the logged (delayed, saturated) input.
            let a = (-data.ts / tau).exp();
            let d = (rig.effects.input_delay / data.ts).round() as usize;
            let mut s = vec![0.0; n];
            for k in 1..n {
                let mut u = if k - 1 >= d {
                    data.u[k - 1 - d]
                } else {
                    data.u[0]
                };
                if let Some(l) = rig.effects.saturation {
                    u = u.clamp(-l, l);
                }
                s[k] = a * s[k - 1] + (1.0 - a) * u;
            }
            s
        });
        let memory = band_memory_from_log(data, &rig, lag.as_deref());
        WindowModel {
            data,
            rig,
            per,
            starts,
            integ,
            lag,
            memory,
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
        let e = &self.rig.effects;
        match self.data.outputs[o].name.as_str() {
            "x" => (y - e.ball_sensor_offset) / e.ball_sensor_scale,
            "alpha" => y / e.angle_sensor_scale,
            _ => y,
        }
    }

    fn state_to_measured(&self, o: usize, x: &State) -> f64 {
        let e = &self.rig.effects;
        let out = &self.data.outputs[o];
        let v = x[out.index];
        match out.name.as_str() {
            "x" => e.ball_sensor_scale * v + e.ball_sensor_offset,
            "alpha" => e.angle_sensor_scale * v,
            _ => v,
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
            let alpha0 = match rig.plant {
                PlantModel::He2007(_) | PlantModel::Hauser(_) | PlantModel::Yu2009(_) => x[2],
                PlantModel::BeamAngle(_) => match rig.lag_index() {
                    Some(i) => x[i],
                    None => u_in,
                },
            };
            match (start, band) {
                (BandStart::Deadzone, crate::rig::Band::BacklashDeadzone { a2, .. }) => {
                    // Captured (or just released) at the start: theta = dz(alpha); Omega
                    // proper if the fitted state lies inside it.
                    if modes.band != BandMode::Omega {
                        modes.band = BandMode::Hold;
                        modes.memory = crate::rig::deadzone(alpha0, a2);
                    }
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
        let no = self.data.outputs.len();
        let mut out = Vec::with_capacity(self.per * no);
        for i in 0..self.per {
            let k = k0 + i;
            for o in 0..no {
                out.push(self.state_to_measured(o, &x));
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
                return None;
            }
        }
        Some(out)
    }

    /// Weighted residuals `(y - yhat) / sigma` of window `k0`.
    pub fn residuals(&self, k0: usize, p: &[f64]) -> Vec<f64> {
        self.residuals_from(k0, p, BandStart::History)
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
    /// each. A full Levenberg-Marquardt solve (with a fresh Jacobian) is the fallback.
    pub fn fit_window(&self, k0: usize, warm: Option<&WindowFit>) -> WindowFit {
        if matches!(
            self.rig.effects.band,
            Some(crate::rig::Band::BacklashDeadzone { .. })
        ) {
            // Whether the ball starts captured is a discrete choice that the fitted initial
            // rate (against a threshold of 2e-3 rad/s) cannot settle: fit both, keep the better.
            let a = self.fit_window_from(k0, warm, BandStart::History);
            let b = self.fit_window_from(k0, warm, BandStart::Deadzone);
            let ca: f64 = a.r.iter().map(|v| v * v).sum();
            let cb: f64 = b.r.iter().map(|v| v * v).sum();
            return if cb < ca { b } else { a };
        }
        self.fit_window_from(k0, warm, BandStart::History)
    }

    fn fit_window_from(
        &self,
        k0: usize,
        warm: Option<&WindowFit>,
        start_mode: BandStart,
    ) -> WindowFit {
        let (p0, lo, hi, scale) = self.inner_start(k0);
        let n = p0.len();
        if let Some(WindowFit {
            p, jac: Some(j), ..
        }) = warm
        {
            if p.len() == n && j.ncols() == n && j.nrows() == self.n_resid() {
                if let Some(f) = self.frozen_gauss_newton(k0, p, j, &lo, &hi, start_mode) {
                    return f;
                }
            }
        }
        let start = match warm {
            Some(w) if w.p.len() == n => w.p.clone(),
            Some(w) if w.p.len() + 1 == n => {
                let mut q = w.p.clone();
                q.push(0.0);
                q
            }
            _ => p0,
        };
        let opts = LmOptions {
            max_iter: 30,
            ftol: 1e-9,
            xtol: 1e-9,
            fd_rel: 1e-6,
        };
        let res = levenberg_marquardt(
            |p| self.residuals_from(k0, p, start_mode),
            &start,
            &lo,
            &hi,
            &scale,
            opts,
        );
        WindowFit {
            p: res.p,
            r: res.r,
            jac: res.jacobian,
        }
    }

    fn frozen_gauss_newton(
        &self,
        k0: usize,
        p: &[f64],
        j: &DMatrix<f64>,
        lo: &[f64],
        hi: &[f64],
        start: BandStart,
    ) -> Option<WindowFit> {
        let n = p.len();
        let lu = (j.transpose() * j).lu();
        let mut p = p.to_vec();
        let mut r = self.residuals_from(k0, &p, start);
        let mut cost: f64 = r.iter().map(|v| v * v).sum();
        let done = |p: Vec<f64>, r: Vec<f64>| {
            Some(WindowFit {
                p,
                r,
                jac: Some(j.clone()),
            })
        };
        for _ in 0..10 {
            let g = j.transpose() * DVector::from_column_slice(&r);
            let step = lu.solve(&(-&g))?;
            // Decrease predicted by the linear model: converged when it is negligible.
            let predicted = -(g.dot(&step));
            if predicted <= 1e-8 * cost.max(1e-300) {
                return done(p, r);
            }
            let mut accepted = false;
            for frac in [1.0, 0.5, 0.25] {
                let q: Vec<f64> = (0..n)
                    .map(|i| (p[i] + frac * step[i]).clamp(lo[i], hi[i]))
                    .collect();
                let rq = self.residuals_from(k0, &q, start);
                let cq: f64 = rq.iter().map(|v| v * v).sum();
                if cq < cost {
                    let drop = (cost - cq) / cost.max(1e-300);
                    p = q;
                    r = rq;
                    cost = cq;
                    accepted = true;
                    if drop < 1e-8 {
                        return done(p, r);
                    }
                    break;
                }
            }
            if !accepted {
                // The frozen Jacobian no longer points downhill: fine if little was left to
                // gain, otherwise the full solver takes over.
                return if predicted <= 1e-5 * cost {
                    done(p, r)
                } else {
                    None
                };
            }
        }
        done(p, r)
    }
}

/// The band state at a window start.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BandStart {
    /// The play memory from the observed history (or fitted when unobserved).
    History,
    /// Captured by the deadzone: theta = dz(alpha) (`backlash_deadzone` only).
    Deadzone,
}

/// A window's fitted initial state, its residuals, and the Jacobian used.
#[derive(Debug, Clone)]
pub struct WindowFit {
    /// Initial-state parameters.
    pub p: Vec<f64>,
    /// Weighted residuals.
    pub r: Vec<f64>,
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
