//! One-step integrators with located, direction-aware events.
//!
//! The integrators only step and report *why* they stopped (the time bound or the first
//! located guard crossing); what an event means is decided by the caller, as in diffsol's
//! bouncing-ball example. One-step methods are used on purpose: every mode switch of the
//! hybrid plant is a jump of the right-hand side, and a one-step method has no history to
//! discard there.
//!
//! Event location, after every accepted step:
//! - a step whose dense output stays in a box where no guard can vanish has no crossing
//!   ([`OdeSystem::guards_exclude_box`]);
//! - a guard that is affine in the state, or the max of affine parts
//!   ([`OdeSystem::guard_affine`]: the band's edges and Omega, the friction stops, the
//!   beam's ends), is a polynomial in the step fraction along the dense output (a quartic
//!   for Dormand-Prince, a cubic for Hermite). Every root in the step is isolated exactly
//!   ([`poly`]), so a visit of any length is seen: a graze deeper than the integration error
//!   is always made. A guard on zero at the step start takes its side from its derivative;
//! - the other guards (the friction break-away forces of the nonlinear equations, a law's
//!   domain, the guards of the beam-angle plants) are searched by subdivision: on an
//!   interval of the step each is interpolated by a quartic at the Chebyshev-Lobatto nodes
//!   ([`poly::lobatto_quartic`]), which locates a crossing (bracketed and refined by the
//!   Illinois method to [`EVENT_TOL`] seconds where the quartic is monotone and the ends
//!   cross). Where the system encloses the guard ([`OdeSystem::guard_enclosure`], the rig
//!   under a held input, a law's domain), an interval has no root only when the rigorous enclosure of the
//!   guard on the dense output excludes zero ([`enclosure`]), and a crossing is the first
//!   only once the part before it is so proven free of roots; elsewhere the quartic's
//!   interpolation-error estimate decides. Any other interval is halved, down to 1e-12 s.
//!
//! When several guards cross in one step, the earliest crossing wins and the rest of the
//! step is discarded, so crossings are handled in time order.

mod dopri5;
pub mod enclosure;
mod events;
pub mod poly;
mod rk4;

pub use dopri5::Dopri5;
pub use enclosure::{Enclosure, Real, StateOf};
pub use events::{crossed, illinois};
pub use rk4::Rk4;

use crate::error::IntegrationError;
use nalgebra::SVector;

/// Largest number of continuous states of any plant with its effects.
pub const NX_MAX: usize = 6;
/// Largest number of guards a hybrid mode may expose at once.
pub const NG_MAX: usize = 10;
/// Absolute tolerance of event times (s).
pub const EVENT_TOL: f64 = 1e-12;

/// Continuous state: stack-allocated and `Copy`. Entries past [`OdeSystem::dim`] stay zero.
pub type State = SVector<f64, NX_MAX>;
/// Guard values of one mode.
pub type Guards = [f64; NG_MAX];

/// A continuous system with zero-crossing functions (guards), valid inside one hybrid mode.
pub trait OdeSystem {
    /// Number of states in use.
    fn dim(&self) -> usize;
    /// Time derivative of the state.
    fn rhs(&self, t: f64, x: &State) -> State;
    /// Number of guards in use.
    fn nguards(&self) -> usize {
        0
    }
    /// Guard values; guard `i` fires when it crosses zero in [`OdeSystem::direction`]`(i)`.
    fn guards(&self, _t: f64, _x: &State, _out: &mut Guards) {}
    /// +1: fires on a rise through zero, -1: on a fall, 0: on either.
    fn direction(&self, _i: usize) -> i8 {
        0
    }
    /// Whether no guard can be zero anywhere in the box `lo <= x <= hi` (componentwise).
    /// `false` (the default) when the system cannot tell; a `true` must be certain, since
    /// the event search then skips the interior of a step whose dense output stays in the box.
    fn guards_exclude_box(&self, _lo: &State, _hi: &State) -> bool {
        false
    }
    /// Guard `i` as the maximum of affine functions of the state, `max_j (w_j . x + c_j)`
    /// (one part for a plain affine guard): writes the `(w_j, c_j)` and returns their
    /// count; 0 (the default) when the guard is not of that form. Such a guard is a
    /// polynomial along a step's dense output, and its crossings are located exactly.
    fn guard_affine(&self, _i: usize, _parts: &mut [(State, f64); 4]) -> usize {
        0
    }
    /// A rigorous enclosure of guard `i` over an interval of a step on which the state lies
    /// in `x` (the dense output's enclosure, [`Dense::enclose`]), for a guard that is not
    /// affine; `None` (the default) when the system cannot bound it. With it, the event
    /// search proves an interval free of roots only by the enclosure.
    fn guard_enclosure(&self, _i: usize, _x: &StateOf<Enclosure>) -> Option<Enclosure> {
        None
    }
    /// Whether [`OdeSystem::guard_enclosure`] can bound guard `i` (so that the dense
    /// output's enclosure is worth building).
    fn encloses(&self, _i: usize) -> bool {
        false
    }
}

/// Dense output of one accepted step.
#[derive(Debug, Clone, Copy)]
pub enum Dense {
    /// Cubic Hermite interpolant from the end values and slopes (used with RK4).
    Hermite {
        /// Step start (s).
        t0: f64,
        /// Step length (s).
        h: f64,
        /// State at the start.
        y0: State,
        /// State at the end.
        y1: State,
        /// Derivative at the start.
        f0: State,
        /// Derivative at the end.
        f1: State,
    },
    /// Dormand-Prince continuous extension of order 4.
    Dopri {
        /// Step start (s).
        t0: f64,
        /// Step length (s).
        h: f64,
        /// The five coefficient vectors of Hairer's `contd5`.
        r: [State; 5],
    },
}

impl Dense {
    /// Componentwise bounds `(lo, hi)` of the dense output over the whole step, when cheap
    /// and rigorous. For Dormand-Prince, `y(s) = r0 + s r1 + s (1 - s) (r2 + s (r3 + (1 - s)
    /// r4))` with `s` in [0, 1]: the last term is at most `(|r2| + |r3| + |r4|) / 4` in size,
    /// and `r0 + s r1` lies between the step's end values.
    pub fn bounds(&self) -> Option<(State, State)> {
        match *self {
            Dense::Hermite { .. } => None,
            Dense::Dopri { ref r, .. } => {
                let y1 = r[0] + r[1];
                let dev = (r[2].abs() + r[3].abs() + r[4].abs()) * 0.25;
                Some((r[0].inf(&y1) - dev, r[0].sup(&y1) + dev))
            }
        }
    }

    /// The dense output on `[ta, tb]` (inside the step) as an enclosure of each state
    /// component in the time scaled to `[-1, 1]` ([`Enclosure`]): each component's
    /// polynomial re-centred on the interval (its Taylor coefficients there, so that the
    /// enclosure's width is the interpolant's own curvature, without the cancellation of the
    /// interpolant's basis functions), with the rounding of the power form and of the shift
    /// bounded; every value [`Dense::eval`] gives on the interval is inside. Entries past `n`
    /// are 0.
    pub fn enclose(&self, ta: f64, tb: f64, n: usize) -> StateOf<Enclosure> {
        let (t0, h, scale) = match *self {
            Dense::Hermite {
                t0,
                h,
                ref y0,
                ref y1,
                ref f0,
                ref f1,
            } => (t0, h, y0.abs() + y1.abs() + (f0.abs() + f1.abs()) * h.abs()),
            Dense::Dopri { t0, h, ref r } => (
                t0,
                h,
                r[0].abs() + r[1].abs() + r[2].abs() + r[3].abs() + r[4].abs(),
            ),
        };
        let (sa, sb) = ((ta - t0) / h, (tb - t0) / h);
        let m = 0.5 * sa + 0.5 * sb;
        // Widened by the rounding of the step fraction eval computes.
        let w = (0.5 * (sb - sa)).abs() * (1.0 + 4.0 * f64::EPSILON)
            + 4.0 * f64::EPSILON * m.abs().max(sa.abs()).max(sb.abs());
        let pc = self.power_coeffs();
        let mut out = StateOf::<Enclosure>::from_element(Enclosure::cst(0.0));
        let reach = m.abs() + w;
        for k in 0..n {
            // Taylor coefficients at m (repeated synthetic division), times w^j.
            let mut q = [pc[0][k], pc[1][k], pc[2][k], pc[3][k], pc[4][k]];
            let size: f64 = (0..5).map(|i| q[i].abs() * reach.powi(i as i32)).sum();
            for j in 0..4 {
                for i in (j..4).rev() {
                    q[i] += m * q[i + 1];
                }
            }
            let mut c = q;
            let mut wj = 1.0;
            for cj in c.iter_mut() {
                *cj *= wj;
                wj *= w;
            }
            // c0 + c1 e + c2 e^2 + c3 e^3 + c4 e^4 on e in [-1, 1]: the even powers in
            // [0, 1] are centred at half.
            let centre = c[0] + 0.5 * c[2] + 0.5 * c[4];
            let rest = 0.5 * c[2].abs() + c[3].abs() + 0.5 * c[4].abs();
            // Rounding: of the power form against eval's own formula, and of the shift.
            let round = 64.0 * f64::EPSILON * (size + scale[k]) + 1e-300;
            out[k] = Enclosure {
                c: centre,
                l: c[1],
                r: (rest + round) * (1.0 + 4.0 * f64::EPSILON),
            };
            if !(out[k].c.is_finite() && out[k].l.is_finite() && out[k].r.is_finite()) {
                out[k] = Enclosure::UNBOUNDED;
            }
        }
        out
    }

    /// State at time `t` inside the step.
    pub fn eval(&self, t: f64) -> State {
        match *self {
            Dense::Hermite {
                t0,
                h,
                y0,
                y1,
                f0,
                f1,
            } => {
                let s = (t - t0) / h;
                let s2 = s * s;
                let s3 = s2 * s;
                let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
                let h10 = s3 - 2.0 * s2 + s;
                let h01 = -2.0 * s3 + 3.0 * s2;
                let h11 = s3 - s2;
                y0 * h00 + f0 * (h10 * h) + y1 * h01 + f1 * (h11 * h)
            }
            Dense::Dopri { t0, h, ref r } => {
                let s = (t - t0) / h;
                let s1 = 1.0 - s;
                r[0] + (r[1] + (r[2] + (r[3] + r[4] * s1) * s) * s1) * s
            }
        }
    }
}

/// Counters of one solve.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct StepStats {
    /// Accepted steps.
    pub steps: u64,
    /// Rejected steps (adaptive methods).
    pub rejected: u64,
    /// Right-hand-side evaluations.
    pub rhs_evals: u64,
    /// Located events (mode switches and resets).
    pub events: u64,
    /// Step budget: the solve fails with [`IntegrationError::StepBudget`] once `steps`
    /// exceeds it (`None`: no budget). Not part of the run summary.
    #[serde(skip)]
    pub max_steps: Option<u64>,
}

impl StepStats {
    /// Counters starting at zero with a step budget.
    pub fn with_budget(max_steps: u64) -> StepStats {
        StepStats {
            max_steps: Some(max_steps),
            ..StepStats::default()
        }
    }

    /// Err once the accepted steps exceed the budget (`t`: time reached, `h`: last step).
    #[inline]
    pub fn check_budget(&self, t: f64, h: f64) -> Result<(), IntegrationError> {
        match self.max_steps {
            Some(max) if self.steps > max => Err(IntegrationError::StepBudget { t, h, max }),
            _ => Ok(()),
        }
    }
}

/// Why [`Integrator::advance`] returned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StopReason {
    /// The requested end time was reached.
    Reached,
    /// Guard `index` crossed zero at the returned time.
    Guard {
        /// Index of the guard.
        index: usize,
    },
}

/// Result of one call to [`Integrator::advance`].
#[derive(Debug, Clone, Copy)]
pub struct Segment {
    /// Time reached (s).
    pub t: f64,
    /// State at `t`.
    pub x: State,
    /// Why the integration stopped.
    pub reason: StopReason,
}

/// Memory an integrator carries from one call to the next (the adaptive step size).
#[derive(Debug, Clone, Copy, Default)]
pub struct Workspace {
    /// Step size proposed for the next step (s), if any.
    pub h: Option<f64>,
}

/// A one-step integrator with event location.
pub trait Integrator {
    /// Integrate `sys` from `(t0, x0)` towards `t1`, stopping early at the first located guard
    /// crossing. `observe(ta, tb, dense)` is called for every accepted step with the part
    /// `[ta, tb)` of the step that belongs to the solution (truncated at an event).
    fn advance<S: OdeSystem, O: FnMut(f64, f64, &Dense)>(
        &self,
        sys: &S,
        t0: f64,
        x0: State,
        t1: f64,
        ws: &mut Workspace,
        stats: &mut StepStats,
        observe: &mut O,
    ) -> Result<Segment, IntegrationError>;
}

/// The integrators a scenario can choose (`[sim] integrator`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum IntegratorModel {
    /// Fixed-step classical Runge-Kutta.
    Rk4(Rk4),
    /// Adaptive Dormand-Prince 5(4).
    Dopri5(Dopri5),
}

impl Integrator for IntegratorModel {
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
        match self {
            IntegratorModel::Rk4(i) => i.advance(sys, t0, x0, t1, ws, stats, observe),
            IntegratorModel::Dopri5(i) => i.advance(sys, t0, x0, t1, ws, stats, observe),
        }
    }
}

/// Check that the first `n` entries of a state are finite.
pub(crate) fn check_finite(t: f64, x: &State, n: usize) -> Result<(), IntegrationError> {
    if x.iter().take(n).all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(IntegrationError::NonFinite {
            t,
            state: x.iter().take(n).copied().collect(),
        })
    }
}
