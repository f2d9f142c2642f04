//! Linear models of a scenario at an operating point: the closed loop's equilibrium (Newton
//! on the rig's right-hand side with the controller's static output), the rig's Jacobians
//! there, and the closed loop (the sampled `Ad - Bd K` of a state feedback, the continuous
//! Jacobian of a law).
//!
//! Memory effects (the band, dry friction) have no linear part and are left out, as in
//! [`Rig::linearize`]: the band passes the beam angle through and nothing sticks. Delays are
//! left out too (a delay is not a finite-dimensional linear state).

use crate::controller::{ControllerModel, Measurement};
use crate::error::{AnalysisError, Error, Result};
use crate::integrate::State;
use crate::plant::Role;
use crate::rig::{Modes, Rig};
use crate::scenario::Scenario;
use nalgebra::DMatrix;

/// Where to linearise.
#[derive(Debug, Clone, PartialEq)]
pub enum At {
    /// The closed loop's equilibrium for a constant reference (`None`: the scenario's
    /// reference at t = 0); open loop, the equilibrium under the input at t = 0.
    Equilibrium(Option<f64>),
    /// A given state (all continuous states, in [`Rig::state_names`] order) and input.
    Point {
        /// State (SI units of each state).
        state: Vec<f64>,
        /// Input (the plant's input units).
        input: f64,
    },
}

/// An operating point.
#[derive(Debug, Clone, PartialEq)]
pub struct OperatingPoint {
    /// State, in [`Rig::state_names`] order.
    pub state: Vec<f64>,
    /// Input held there (plant input units).
    pub input: f64,
    /// Reference of the ball position (m), for an equilibrium.
    pub reference: Option<f64>,
    /// Largest |state derivative| left there (0 at an exact equilibrium).
    pub residual: f64,
}

/// The closed loop linearised at the operating point.
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedLoop {
    /// `x' = A x + B r` (continuous law) or `x[k+1] = A x[k] + B r[k]` (sampled feedback).
    pub a: DMatrix<f64>,
    /// Input matrix of the reference (m of ball position).
    pub b: DMatrix<f64>,
    /// Sample time (s) for a sampled loop, `None` for a continuous law.
    pub dt: Option<f64>,
    /// The controller's gain on the state at the operating point: `u = u0 - K (x - x0)`.
    pub k: Vec<f64>,
}

/// A linear model `x' = A x + B u`, `y = C x + D u` about an operating point.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearModel {
    /// State matrix.
    pub a: DMatrix<f64>,
    /// Input matrix.
    pub b: DMatrix<f64>,
    /// Output matrix (the measured positions, through the sensor scales).
    pub c: DMatrix<f64>,
    /// Feedthrough (zero).
    pub d: DMatrix<f64>,
    /// State names.
    pub state_names: Vec<String>,
    /// Input name (`u`, `U`, ...).
    pub input_name: String,
    /// Output names: `<position>_meas`.
    pub output_names: Vec<String>,
    /// The operating point.
    pub point: OperatingPoint,
    /// The closed loop, when the scenario has a controller.
    pub closed_loop: Option<ClosedLoop>,
}

/// The rig without its memory effects (band, dry friction).
pub fn smooth_rig(rig: &Rig) -> Rig {
    let mut r = *rig;
    r.effects.band = None;
    r.effects.coulomb_ball = None;
    r.effects.coulomb_beam = None;
    r
}

/// The modes of a rig without memory effects (there is only one).
fn free_modes(rig: &Rig) -> Modes {
    rig.initial_modes(&State::zeros(), 0.0)
}

fn to_state(v: &[f64]) -> State {
    let mut s = State::zeros();
    for (i, x) in v.iter().enumerate() {
        s[i] = *x;
    }
    s
}

fn step(x: f64) -> f64 {
    1e-3 * x.abs().max(1.0)
}

/// d f / d s at s = 0 by fourth-order central differences with step `h`: exact for
/// polynomials up to degree 4, and a truncation error of order h^4 (about 1e-12 here) against
/// a rounding error of eps |f| / h, so that a repeated closed-loop pole is not split by the
/// differencing.
fn diff<const N: usize>(f: impl Fn(f64) -> [f64; N], h: f64) -> [f64; N] {
    let (p1, m1, p2, m2) = (f(h), f(-h), f(2.0 * h), f(-2.0 * h));
    let mut d = [0.0; N];
    for i in 0..N {
        d[i] = (8.0 * (p1[i] - m1[i]) - (p2[i] - m2[i])) / (12.0 * h);
    }
    d
}

fn arr(s: &State) -> [f64; crate::integrate::NX_MAX] {
    let mut a = [0.0; crate::integrate::NX_MAX];
    a.copy_from_slice(s.as_slice());
    a
}

/// Jacobians `(A, B)` of the smooth rig's right-hand side at `(x, u)`.
fn jacobians(rig: &Rig, x: &State, u: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = rig.nx();
    let m = free_modes(rig);
    let mut a = DMatrix::zeros(n, n);
    for c in 0..n {
        let d = diff(
            |e| {
                let mut xe = *x;
                xe[c] += e;
                arr(&rig.rhs(&m, &xe, u))
            },
            step(x[c]),
        );
        for r in 0..n {
            a[(r, c)] = d[r];
        }
    }
    let d = diff(|e| arr(&rig.rhs(&m, x, u + e)), step(u));
    let b = DMatrix::from_fn(n, 1, |r, _| d[r]);
    (a, b)
}

/// The noise-free measurement of `x`, velocities as a tachometer through the sensor scale.
fn measurement(rig: &Rig, x: &State) -> Measurement {
    let mut y = *x;
    for &(p, v) in rig.plant.position_velocity_pairs() {
        let role = rig.plant.role_of(p).unwrap_or(Role::Ball);
        y[p] = rig.effects.sensor.measure(role, x[p]);
        y[v] = rig.effects.sensor.gain(role).0 * x[v];
    }
    Measurement { y, truth: *x }
}

/// The controller's output held at state `x` with a constant reference `r` (its velocity
/// estimate taken as exact: at an equilibrium the rates are zero either way).
fn static_output(sc: &Scenario, x: &State, r: f64) -> f64 {
    let rs = [r, 0.0, 0.0, 0.0, 0.0];
    match &sc.controller {
        Some(ControllerModel::StateFeedback(c)) => {
            let mut m = measurement(&sc.rig, x);
            // A state feedback on the exact rates (its first-difference estimate is zero at
            // the first sample whatever the state).
            for &(_, v) in sc.rig.plant.position_velocity_pairs() {
                m.truth[v] = x[v];
            }
            c.static_output(&m, r)
        }
        Some(ControllerModel::Law(l)) => match l.sample_time {
            None => l.law.u(x, &rs),
            Some(_) => {
                let m = measurement(&sc.rig, x);
                let mut s = *x;
                s[0] = m.y[0];
                s[2] = m.y[2];
                l.law.u(&s, &rs)
            }
        },
        None => sc.input.as_ref().map(|s| s.value(0.0)).unwrap_or(0.0),
    }
}

fn max_abs(v: &State, n: usize) -> f64 {
    (0..n).fold(0.0f64, |a, i| a.max(v[i].abs()))
}

fn not_found(what: &str, message: String) -> Error {
    Error::Analysis(AnalysisError::Singular {
        what: what.into(),
        message,
    })
}

/// The closed loop's equilibrium for the constant reference `r` (m): Newton's method with a
/// least-squares step (SVD) and backtracking, from the ball at rest at `r`.
pub fn equilibrium(sc: &Scenario, r: f64) -> Result<OperatingPoint> {
    equilibrium_with(&sc.rig, r, |x| static_output(sc, x, r))
}

/// The equilibrium of `rig` (its memory effects left out) under the static feedback `u(x)`
/// with the ball's set point `r` (m), from the ball at rest at `r`.
pub fn equilibrium_with(rig: &Rig, r: f64, u: impl Fn(&State) -> f64) -> Result<OperatingPoint> {
    let rig = smooth_rig(rig);
    let n = rig.nx();
    let m = free_modes(&rig);
    let f = |x: &State| rig.rhs(&m, x, u(x));
    let mut x = State::zeros();
    x[rig.plant.judged_state()] = r;
    if let Some(i) = rig.lag_index() {
        x[i] = u(&x);
    }
    let mut fx = f(&x);
    let mut res = max_abs(&fx, n);
    for _ in 0..100 {
        if res <= 1e-13 {
            break;
        }
        let mut j = DMatrix::zeros(n, n);
        for c in 0..n {
            let d = diff(
                |e| {
                    let mut xe = x;
                    xe[c] += e;
                    arr(&f(&xe))
                },
                step(x[c]),
            );
            for row in 0..n {
                j[(row, c)] = d[row];
            }
        }
        if j.iter().any(|v| !v.is_finite()) {
            break;
        }
        let rhs = DMatrix::from_fn(n, 1, |i, _| -fx[i]);
        // The SVD's iteration is capped (nalgebra's `svd` has no cap).
        let Some(svd) = j.try_svd(true, true, f64::EPSILON, 200) else {
            break;
        };
        let Ok(dx) = svd.solve(&rhs, 1e-12 * svd.singular_values.max().max(1e-300)) else {
            break;
        };
        let mut lambda = 1.0;
        let mut improved = false;
        for _ in 0..30 {
            let mut xt = x;
            for i in 0..n {
                xt[i] += lambda * dx[(i, 0)];
            }
            let ft = f(&xt);
            let rt = max_abs(&ft, n);
            if rt.is_finite() && rt < res {
                x = xt;
                fx = ft;
                res = rt;
                improved = true;
                break;
            }
            lambda *= 0.5;
        }
        if !improved {
            break;
        }
    }
    let scale = (0..n).fold(1.0f64, |a, i| a.max(x[i].abs()));
    if res.is_nan() || res > 1e-9 * scale || (0..n).any(|i| !x[i].is_finite()) {
        return Err(not_found(
            "equilibrium",
            format!(
                "no equilibrium of the closed loop found for the reference {r} m (Newton stopped at state {:?} with |dx/dt| = {res:e}); give the operating point explicitly",
                (0..n).map(|i| x[i]).collect::<Vec<_>>()
            ),
        ));
    }
    Ok(OperatingPoint {
        state: (0..n).map(|i| x[i]).collect(),
        input: u(&x),
        reference: Some(r),
        residual: res,
    })
}

/// The scenario's rig linearised at `at`, with its closed loop when it has a controller.
pub fn linearize(sc: &Scenario, at: &At) -> Result<LinearModel> {
    let rig = smooth_rig(&sc.rig);
    let n = rig.nx();
    let point = match at {
        At::Equilibrium(r) => equilibrium(sc, r.unwrap_or_else(|| sc.reference.value(0.0)))?,
        At::Point { state, input } => {
            if state.len() != n {
                return Err(crate::error::invalid(
                    "at.state",
                    format!(
                        "has {} values, the rig has {n} states ({})",
                        state.len(),
                        rig.state_names().join(", ")
                    ),
                )
                .into());
            }
            if let Some((i, v)) = state.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(crate::error::invalid(
                    format!("at.state[{i}]"),
                    format!("{v} is not a finite number"),
                )
                .into());
            }
            if !input.is_finite() {
                return Err(crate::error::invalid(
                    "at.input",
                    format!("{input} is not a finite number"),
                )
                .into());
            }
            let x = to_state(state);
            OperatingPoint {
                state: state.clone(),
                input: *input,
                reference: None,
                residual: max_abs(&rig.rhs(&free_modes(&rig), &x, *input), n),
            }
        }
    };
    let x0 = to_state(&point.state);
    let (a, b) = jacobians(&rig, &x0, point.input);
    let pairs = rig.plant.position_velocity_pairs();
    let names = rig.state_names();
    let mut c = DMatrix::zeros(pairs.len(), n);
    for (row, &(p, _)) in pairs.iter().enumerate() {
        let role = rig.plant.role_of(p).unwrap_or(Role::Ball);
        c[(row, p)] = rig.effects.sensor.gain(role).0;
    }
    let d = DMatrix::zeros(pairs.len(), 1);
    let closed_loop = match (&sc.controller, point.reference) {
        (Some(ctrl), Some(r)) => {
            // u = u0 - K (x - x0) + kr (r - r0), by central differences.
            let mut k = vec![0.0; n];
            for (i, ki) in k.iter_mut().enumerate() {
                let d = diff(
                    |e| {
                        let mut xe = x0;
                        xe[i] += e;
                        [static_output(sc, &xe, r)]
                    },
                    step(x0[i]),
                );
                *ki = -d[0];
            }
            let kr = diff(|e| [static_output(sc, &x0, r + e)], step(r))[0];
            let kmat = DMatrix::from_row_slice(1, n, &k);
            let sampled = match ctrl {
                ControllerModel::StateFeedback(_) => Some(sc.sample_time),
                ControllerModel::Law(l) => l.sample_time,
            };
            let (acl, bcl) = match sampled {
                Some(ts) => {
                    let (ad, bd) = crate::controller::c2d(&a, &b, ts);
                    (&ad - &bd * &kmat, &bd * kr)
                }
                None => (&a - &b * &kmat, &b * kr),
            };
            Some(ClosedLoop {
                a: acl,
                b: bcl,
                dt: sampled,
                k,
            })
        }
        _ => None,
    };
    Ok(LinearModel {
        a,
        b,
        c,
        d,
        state_names: names.iter().map(|s| s.to_string()).collect(),
        input_name: rig.plant.input_name().to_string(),
        output_names: pairs
            .iter()
            .map(|&(p, _)| format!("{}_meas", names[p]))
            .collect(),
        point,
        closed_loop,
    })
}
