//! Adaptive Dormand-Prince 5(4) with FSAL, PI step control and Hairer's dense output.

use super::events::{find_event, Search, GRAZE_H_MIN};
use super::{
    check_finite, Dense, Guards, Integrator, OdeSystem, Segment, State, StepStats, StopReason,
    Workspace, NG_MAX,
};
use crate::error::IntegrationError;

/// Adaptive Dormand-Prince 5(4) (the method of `ode45`/`RK45`/`dopri5`).
///
/// Error per component is measured against `atol + rtol * max(|y0|, |y1|)` in the RMS norm
/// over the states in use; the step size follows Hairer's PI controller (beta = 0.04).
/// Events are located on the fourth-order continuous extension of each accepted step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dopri5 {
    /// Relative tolerance (`[sim] rtol`, default 1e-8).
    pub rtol: f64,
    /// Absolute tolerance (`[sim] atol`, default 1e-10).
    pub atol: f64,
    /// Largest step in s (`[sim] h_max`, default: no limit besides the sample time).
    pub h_max: f64,
    /// Smallest step in s before the solve fails (default 1e-14).
    pub h_min: f64,
}

impl Default for Dopri5 {
    fn default() -> Self {
        Dopri5 {
            rtol: 1e-8,
            atol: 1e-10,
            h_max: f64::INFINITY,
            h_min: 1e-14,
        }
    }
}

const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

impl Dopri5 {
    fn norm(&self, e: &State, y0: &State, y1: &State, n: usize) -> f64 {
        let mut s = 0.0;
        for i in 0..n {
            // A plain comparison: f64::max may become a libm call on the hot path.
            let (a, b) = (y0[i].abs(), y1[i].abs());
            let sc = self.atol + self.rtol * if a > b { a } else { b };
            let r = e[i] / sc;
            s += r * r;
        }
        (s / n.max(1) as f64).sqrt()
    }

    /// Hairer's starting step estimate (`hinit`).
    fn initial_step<S: OdeSystem>(
        &self,
        sys: &S,
        t: f64,
        x: &State,
        f0: &State,
        span: f64,
        stats: &mut StepStats,
    ) -> f64 {
        let n = sys.dim();
        // Norms scaled by the tolerance at the initial state, as in Hairer's hinit.
        let scaled = |v: &State| {
            let mut s = 0.0;
            for i in 0..n {
                let sc = self.atol + self.rtol * x[i].abs();
                s += (v[i] / sc).powi(2);
            }
            (s / n.max(1) as f64).sqrt()
        };
        let sc_d0 = scaled(x);
        let sc_d1 = scaled(f0);
        let mut h0 = if sc_d0 < 1e-5 || sc_d1 < 1e-5 {
            1e-6
        } else {
            0.01 * sc_d0 / sc_d1
        };
        h0 = h0.min(self.h_max).min(span);
        let x1 = x + f0 * h0;
        let f1 = sys.rhs(t + h0, &x1);
        stats.rhs_evals += 1;
        let d2 = scaled(&(f1 - f0)) / h0;
        let dm = sc_d1.max(d2);
        let h1 = if dm <= 1e-15 {
            (h0 * 1e-3).max(1e-6)
        } else {
            (0.01 / dm).powf(0.2)
        };
        (100.0 * h0).min(h1).min(self.h_max).min(span)
    }
}

impl Integrator for Dopri5 {
    fn advance<S: OdeSystem, O: FnMut(f64, f64, &Dense)>(
        &self,
        sys: &S,
        t0: f64,
        x0: State,
        t1: f64,
        ws: &mut Workspace,
        stats: &mut StepStats,
        observe: &mut O,
    ) -> Result<Segment, IntegrationError> {
        let n = sys.dim();
        let mut t = t0;
        let mut x = x0;
        if t1 <= t0 {
            return Ok(Segment {
                t: t1.max(t0),
                x,
                reason: StopReason::Reached,
            });
        }
        let mut k1 = sys.rhs(t, &x);
        stats.rhs_evals += 1;
        let mut ga: Guards = [0.0; NG_MAX];
        sys.guards(t, &x, &mut ga);
        let mut gb: Guards = [0.0; NG_MAX];
        let mut h = match ws.h {
            Some(h) if h.is_finite() && h > 0.0 => h,
            _ => self.initial_step(sys, t, &x, &k1, t1 - t0, stats),
        };
        h = h.min(self.h_max);
        // ln of the previous accepted error (Hairer's facold, at least 1e-4).
        let mut ln_err_old: f64 = 1e-4f64.ln();
        let mut rejected_last = false;
        // A step with a graze it could not resolve is redone in steps 8 times shorter,
        // over its own span: (end of the span, cap on the step).
        let mut refine: Option<(f64, f64)> = None;
        loop {
            if let Some((until, cap)) = refine {
                if t >= until {
                    refine = None;
                } else {
                    h = h.min(cap);
                }
            }
            let span = t1 - t;
            // Never step past t1; stretch a step that would leave a sliver behind.
            let last = h >= span * (1.0 - 1e-10) || span - h < 1e-12 * span.max(1e-300);
            let hs = if last { span } else { h };
            let k2 = sys.rhs(t + C2 * hs, &(x + k1 * (A21 * hs)));
            let k3 = sys.rhs(t + C3 * hs, &(x + (k1 * A31 + k2 * A32) * hs));
            let k4 = sys.rhs(t + C4 * hs, &(x + (k1 * A41 + k2 * A42 + k3 * A43) * hs));
            let k5 = sys.rhs(
                t + C5 * hs,
                &(x + (k1 * A51 + k2 * A52 + k3 * A53 + k4 * A54) * hs),
            );
            let k6 = sys.rhs(
                t + hs,
                &(x + (k1 * A61 + k2 * A62 + k3 * A63 + k4 * A64 + k5 * A65) * hs),
            );
            let y1 = x + (k1 * A71 + k3 * A73 + k4 * A74 + k5 * A75 + k6 * A76) * hs;
            let tn = if last { t1 } else { t + hs };
            let k7 = sys.rhs(tn, &y1);
            stats.rhs_evals += 6;
            let e = (k1 * E1 + k3 * E3 + k4 * E4 + k5 * E5 + k6 * E6 + k7 * E7) * hs;
            let err = self.norm(&e, &x, &y1, n);
            if !err.is_finite() {
                // A non-finite trial: shrink hard, fail if it persists.
                stats.rejected += 1;
                h = hs * 0.1;
                if h < self.h_min {
                    check_finite(tn, &y1, n)?;
                    return Err(IntegrationError::StepSizeTooSmall { t, h });
                }
                rejected_last = true;
                continue;
            }
            if err <= 1.0 {
                stats.steps += 1;
                stats.check_budget(tn, hs)?;
                check_finite(tn, &y1, n)?;
                let ydiff = y1 - x;
                let bspl = k1 * hs - ydiff;
                let r = [
                    x,
                    ydiff,
                    bspl,
                    ydiff - k7 * hs - bspl,
                    (k1 * D1 + k3 * D3 + k4 * D4 + k5 * D5 + k6 * D6 + k7 * D7) * hs,
                ];
                let dense = Dense::Dopri { t0: t, h: hs, r };
                // PI step-size proposal for the next step, and the ln of this step's error
                // for the one after: err^(0.2 - 0.75 beta) / err_old^beta with one ln and
                // one exp (two powf calls were 7 % of a run). Computed only where used: a
                // segment's last step cut short to the segment's end keeps its natural step
                // for the next segment.
                let pi = |ln_err_old: f64| {
                    let beta = 0.04;
                    let ln_err = err.max(1e-16).ln();
                    let mut fac = ((0.2 - beta * 0.75) * ln_err - beta * ln_err_old).exp();
                    fac = (fac / 0.9).clamp(1.0 / 10.0, 1.0 / 0.2);
                    let mut h_new = hs / fac;
                    if rejected_last {
                        h_new = h_new.min(hs);
                    }
                    (h_new.min(self.h_max), ln_err.max(1e-4f64.ln()))
                };
                match find_event(sys, &dense, t, tn, &y1, &ga, &mut gb, Some(&e)) {
                    Search::Event(ev) => {
                        observe(t, ev.t, &dense);
                        let h_new = pi(ln_err_old).0;
                        ws.h = Some(if last { h.max(h_new) } else { h_new });
                        return Ok(Segment {
                            t: ev.t,
                            x: ev.x,
                            reason: StopReason::Guard { index: ev.index },
                        });
                    }
                    // A guard's extremum within the step's error of zero: the dense output
                    // cannot tell a graze from a miss. Shorten the steps over this span
                    // until it can (the error falls as h^5), down to GRAZE_H_MIN.
                    Search::Unresolved if hs > GRAZE_H_MIN => {
                        stats.steps -= 1;
                        stats.rejected += 1;
                        ln_err_old = pi(ln_err_old).1;
                        let cap = hs / 8.0;
                        refine = Some((t + hs, refine.map_or(cap, |(_, c)| c.min(cap))));
                        h = cap;
                        rejected_last = true;
                        continue;
                    }
                    Search::Unresolved | Search::Nothing => {}
                }
                observe(t, tn, &dense);
                t = tn;
                x = y1;
                k1 = k7;
                ga = gb;
                if last {
                    // Keep the natural step for the next segment, not the truncated one.
                    ws.h = Some(if hs < h { h } else { pi(ln_err_old).0 });
                    return Ok(Segment {
                        t: t1,
                        x,
                        reason: StopReason::Reached,
                    });
                }
                (h, ln_err_old) = pi(ln_err_old);
                rejected_last = false;
            } else {
                stats.rejected += 1;
                let fac11 = err.powf(0.2 - 0.04 * 0.75);
                h = hs / (fac11 / 0.9).min(1.0 / 0.2);
                rejected_last = true;
                if h < self.h_min {
                    return Err(IntegrationError::StepSizeTooSmall { t, h });
                }
            }
        }
    }
}
