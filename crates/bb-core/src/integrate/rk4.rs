//! Fixed-step classical Runge-Kutta with events located on a cubic Hermite interpolant.

use super::events::{find_event, on_crossed_side, Search, GRAZE_H_MIN};
use super::{
    check_finite, Dense, Guards, Integrator, OdeSystem, Segment, State, StepStats, StopReason,
    Workspace, NG_MAX,
};
use crate::error::IntegrationError;

/// Classical fourth-order Runge-Kutta with a fixed step.
///
/// A guard crossing inside a step is located on the cubic Hermite interpolant of the step;
/// the state at the event is then recomputed by one RK4 step of the exact length from the
/// step start, so that the solution stays fourth-order accurate across mode switches (the
/// located state is kept where the recomputed one is not on the crossed side).
///
/// A step's local error is estimated by the embedded third-order solution of the same
/// stages and the derivative at the step's end (which the interpolant needs anyway),
/// `x + h (k1/6 + k2/3 + k3/3 + f1/6)`: the difference `h (k4 - f1) / 6` costs no evaluation
/// and overestimates the fourth-order error. A step in which a guard's extremum comes within
/// that error of zero before any crossing (a graze the step cannot tell from a miss) is
/// redone over its span in steps 8 times shorter, down to 1e-7 s, as dopri5 does; the
/// other steps stay on the `dt` grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rk4 {
    /// Step length in s (`[sim] dt`, no default).
    pub dt: f64,
}

/// One RK4 step from `(t, x)` with `k1 = f(t, x)`: the end state and the last stage `k4`.
#[inline]
fn rk4_step<S: OdeSystem>(sys: &S, t: f64, x: &State, k1: &State, h: f64) -> (State, State) {
    let k2 = sys.rhs(t + 0.5 * h, &(x + k1 * (0.5 * h)));
    let k3 = sys.rhs(t + 0.5 * h, &(x + k2 * (0.5 * h)));
    let k4 = sys.rhs(t + h, &(x + k3 * h));
    (x + (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0), k4)
}

impl Integrator for Rk4 {
    fn advance<S: OdeSystem, O: FnMut(f64, f64, &Dense)>(
        &self,
        sys: &S,
        t0: f64,
        x0: State,
        t1: f64,
        _ws: &mut Workspace,
        stats: &mut StepStats,
        observe: &mut O,
    ) -> Result<Segment, IntegrationError> {
        let n = sys.dim();
        let mut t = t0;
        let mut x = x0;
        let mut f0 = sys.rhs(t, &x);
        stats.rhs_evals += 1;
        let mut ga: Guards = [0.0; NG_MAX];
        sys.guards(t, &x, &mut ga);
        let mut gb: Guards = [0.0; NG_MAX];
        // A step with a graze it could not resolve is redone in steps 8 times shorter, over
        // its own span: (end of the span, cap on the step).
        let mut refine: Option<(f64, f64)> = None;
        while t < t1 {
            let mut h = self.dt;
            if let Some((until, cap)) = refine {
                if t >= until {
                    refine = None;
                } else {
                    h = cap.min(until - t);
                }
            }
            let last = t + h >= t1 - 1e-9 * self.dt;
            if last {
                h = t1 - t;
            }
            let (y1, k4) = rk4_step(sys, t, &x, &f0, h);
            let tn = if last { t1 } else { t + h };
            check_finite(tn, &y1, n)?;
            let f1 = sys.rhs(tn, &y1);
            stats.rhs_evals += 4;
            stats.steps += 1;
            stats.check_budget(tn, h)?;
            let dense = Dense::Hermite {
                t0: t,
                h,
                y0: x,
                y1,
                f0,
                f1,
            };
            let err = (k4 - f1) * (h / 6.0);
            let ev = match find_event(sys, &dense, t, tn, &y1, &ga, &mut gb, Some(&err)) {
                Search::Event(ev) => Some(ev),
                Search::Unresolved if h > GRAZE_H_MIN => {
                    let cap = h / 8.0;
                    // Back on the dt grid at the end of the outermost span.
                    refine = Some(refine.map_or((tn, cap), |(u, c)| (u.max(tn), c.min(cap))));
                    stats.steps -= 1;
                    stats.rejected += 1;
                    continue;
                }
                Search::Unresolved | Search::Nothing => None,
            };
            if let Some(ev) = ev {
                // Recompute the state at the event with an RK4 step of the exact length.
                let he = ev.t - t;
                let xe = if he > 0.0 {
                    rk4_step(sys, t, &x, &f0, he).0
                } else {
                    x
                };
                stats.rhs_evals += 3;
                // The event state must be on the crossed side of its guard (a release at a
                // rate still pushing into the edge would be undone at once): where the
                // recomputed state is not, the located (interpolated) one is.
                let from = ga[ev.index].signum();
                let xe = if on_crossed_side(sys, ev.index, ev.t, &xe, from) {
                    xe
                } else {
                    ev.x
                };
                observe(t, ev.t, &dense);
                return Ok(Segment {
                    t: ev.t,
                    x: xe,
                    reason: StopReason::Guard { index: ev.index },
                });
            }
            observe(t, tn, &dense);
            t = tn;
            x = y1;
            f0 = f1;
            ga = gb;
        }
        Ok(Segment {
            t: t1,
            x,
            reason: StopReason::Reached,
        })
    }
}
