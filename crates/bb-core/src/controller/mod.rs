//! Controllers (FORMATS.md section 4), one file per law: its design, its validation (from the
//! `[controller]` table) and what its paper measures on a run.
//!
//! | file | `kind` | paper |
//! | --- | --- | --- |
//! | [`state_feedback`] | `state_feedback` | He Zhen et al. 2007 eqs. 5, 10 (ZOH design, Ackermann) |
//! | [`lqr`] | `lqr` | discrete LQR (Riccati by doubling) |
//! | [`ida_pbc`] | `ida_pbc` | Gordillo et al. 2002 eqs. 2.7-2.10 |
//! | [`ii_oscillator`] | `ii_oscillator` | Gordillo et al. 2002 section 4 |
//! | [`pd`] | `pd_serial`, `pd_parallel` | Wen Yu 2009 eqs. 8, 9, 15, 19 |
//! | [`hauser_approx`] | `hauser_approx` | Hauser, Sastry and Kokotovic 1992 |
//!
//! Sampled controllers are evaluated exactly at `k Ts` on the measured outputs and held until
//! the next sample; the loop in [`crate::sim`] never lets a step straddle a sample. The
//! nonlinear laws ([`law`]) run continuously inside the right-hand side or sampled.

pub mod design;
pub mod hauser_approx;
pub mod ida_pbc;
pub mod ii_oscillator;
pub mod law;
pub mod lqr;
pub mod pd;
pub mod state_feedback;

pub use design::{c2d, closed_loop_poles_s, poly_from_roots};
pub use hauser_approx::{HauserApprox, HauserApproxSummary, HAUSER_MIN_COS};
pub use ida_pbc::{IdaPbc, IdaPbcSummary};
pub use ii_oscillator::{IiOscillator, IiOscillatorSummary, II_ASIN_LIMIT};
pub use law::{reference_samples, Law, LawDrive, LawSummary, RefSample};
pub use lqr::dlqr;
pub use pd::{Compensation, Pd, PdSummary};
pub use state_feedback::{ackermann, StateFeedback};

use crate::error::{check_positive, invalid, Error, Result};
use crate::integrate::State;
use crate::rig::Rig;
use crate::scenario::file::{ControllerSpec, PoleSpec};
use num_complex::Complex64;

/// Which torque is added to the state feedback.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Feedforward {
    /// u = -K (s - s_ref).
    None,
    /// Adds the input that holds the ball at x_ref (`-m g x_ref / b` for he2007).
    Gravity,
}

/// Where the velocity entries of the fed-back state come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VelocitySource {
    /// The true velocities of the simulated state.
    State,
    /// Velocities measured directly (tachometers), through the sensor scale of their position.
    Tachometer,
    /// First difference of the measured positions over one sample (zero at the first sample).
    FirstDifference,
}

/// Measured outputs at a sample instant, in the plant's state order. Position entries are
/// the sensor readings; velocity entries come from [`VelocitySource::Tachometer`] or truth.
#[derive(Debug, Clone, Copy)]
pub struct Measurement {
    /// Position readings and tachometer rates (state order).
    pub y: State,
    /// The true state (for `velocity_source = "state"`).
    pub truth: State,
}

/// A sampled-data controller with zero-order hold.
pub trait Controller {
    /// Sample time (s).
    fn period(&self) -> f64;
    /// Output at sample time `t` from measurement `y` and reference `r` (x set-point, m).
    fn update(&mut self, t: f64, y: &Measurement, r: f64) -> f64;
    /// Clear the memory.
    fn reset(&mut self);
}

/// A nonlinear law of [`crate::laws`], continuous or sampled.
#[derive(Debug, Clone, PartialEq)]
pub struct LawController {
    /// The law.
    pub law: Law,
    /// `None`: evaluated continuously inside the right-hand side (the papers' setting);
    /// `Some(Ts)`: evaluated at `k Ts` on the measured positions (true rates) and held.
    pub sample_time: Option<f64>,
}

/// The controllers a scenario can declare.
#[derive(Debug, Clone, PartialEq)]
pub enum ControllerModel {
    /// `state_feedback` and `lqr`.
    StateFeedback(StateFeedback),
    /// `ida_pbc`, `ii_oscillator`, `pd_serial`, `pd_parallel`, `hauser_approx`.
    Law(LawController),
}

impl ControllerModel {
    /// The law evaluated continuously, if this is a continuous-time controller.
    pub fn continuous_law(&self) -> Option<&Law> {
        match self {
            ControllerModel::Law(LawController {
                law,
                sample_time: None,
            }) => Some(law),
            _ => None,
        }
    }

    /// The nonlinear law, sampled or not.
    pub fn law(&self) -> Option<&Law> {
        match self {
            ControllerModel::Law(l) => Some(&l.law),
            ControllerModel::StateFeedback(_) => None,
        }
    }

    /// Output at a sample instant: `y` the measurement, `r` the reference samples (value and
    /// four derivatives). Continuous laws are evaluated on the true state.
    pub fn output(&mut self, t: f64, y: &Measurement, r: &RefSample) -> f64 {
        match self {
            ControllerModel::StateFeedback(c) => c.update(t, y, r[0]),
            ControllerModel::Law(l) => match l.sample_time {
                None => l.law.u(&y.truth, r),
                Some(_) => {
                    // Measured positions, true rates.
                    let mut s = y.truth;
                    s[0] = y.y[0];
                    s[2] = y.y[2];
                    l.law.u(&s, r)
                }
            },
        }
    }

    /// Clear the memory.
    pub fn reset(&mut self) {
        if let ControllerModel::StateFeedback(c) = self {
            c.reset();
        }
    }
}

/// What the controller design resolved to, for the run summary.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerInfo {
    /// `kind` of the controller.
    pub kind: String,
    /// Gain row.
    pub k: Vec<f64>,
    /// Closed-loop poles of the nominal linear sampled-data loop (s-plane, rad/s).
    pub closed_loop_poles_s: Vec<Complex64>,
    /// The design poles, when the gain was designed (rad/s).
    pub design_poles_s: Option<Vec<Complex64>>,
    /// Sample time (s); `None` for a continuous-time law.
    pub sample_time: Option<f64>,
}

/// Design the controller of a `[controller]` table for `rig` (errors name the field).
pub(crate) fn resolve_controller(
    c: &ControllerSpec,
    rig: &Rig,
) -> Result<(ControllerModel, ControllerInfo)> {
    match c {
        ControllerSpec::StateFeedback {
            k,
            poles,
            sample_time,
            feedforward,
            velocity_source,
        } => state_feedback::resolve(
            rig,
            k.as_deref(),
            poles.as_deref(),
            *sample_time,
            feedforward.as_deref(),
            velocity_source.as_deref(),
        ),
        ControllerSpec::Lqr {
            q,
            r,
            sample_time,
            feedforward,
            velocity_source,
        } => lqr::resolve(
            rig,
            q,
            *r,
            *sample_time,
            feedforward.as_deref(),
            velocity_source.as_deref(),
        ),
        ControllerSpec::IdaPbc {
            kp,
            kv,
            sample_time,
        } => ida_pbc::resolve(rig, *kp, *kv, *sample_time),
        ControllerSpec::IiOscillator {
            mu,
            ka,
            k1,
            k2,
            omega_c,
            sample_time,
        } => ii_oscillator::resolve(rig, [*mu, *ka, *k1, *k2], *omega_c, *sample_time),
        ControllerSpec::PdSerial(spec) => pd::resolve(rig, spec, true),
        ControllerSpec::PdParallel(spec) => pd::resolve(rig, spec, false),
        ControllerSpec::HauserApprox {
            gains,
            poles,
            sample_time,
        } => hauser_approx::resolve(rig, gains.as_deref(), poles.as_deref(), *sample_time),
    }
}

/// What the law's paper measures on a run of `sc` (see each law's summary).
pub fn law_summary(
    sc: &crate::scenario::Scenario,
    r: &crate::sim::SimResponse,
) -> Option<LawSummary> {
    let law = sc.controller.as_ref()?.law()?;
    Some(match law {
        Law::IdaPbc(c) => LawSummary::IdaPbc(c.summary(sc, r)?),
        Law::IiOscillator(c) => LawSummary::IiOscillator(c.summary(sc, r)),
        Law::Pd(c) => LawSummary::Pd(c.summary(sc, r)?),
        Law::HauserApprox(c) => LawSummary::HauserApprox(c.summary(sc, r)?),
    })
}

/// A state-feedback controller of gain `gain` at sample time `ts`, with its summary.
fn sampled(
    rig: &Rig,
    kind: &str,
    gain: Vec<f64>,
    design: Option<Vec<Complex64>>,
    ts: f64,
    ff: Option<&str>,
    vs: Option<&str>,
) -> Result<(ControllerModel, ControllerInfo)> {
    let (a, b) = rig.plant_linear_model();
    let (ad, bd) = c2d(&a, &b, ts);
    let (ff, ff_per_m) = parse_feedforward(ff, rig)?;
    let vs = parse_velocity_source(vs)?;
    let info = ControllerInfo {
        kind: kind.into(),
        k: gain.clone(),
        closed_loop_poles_s: closed_loop_poles_s(&ad, &bd, &gain, ts),
        design_poles_s: design,
        sample_time: Some(ts),
    };
    let sf = StateFeedback::new(
        gain,
        ts,
        ff,
        vs,
        ff_per_m,
        rig.plant.position_velocity_pairs().to_vec(),
    );
    Ok((ControllerModel::StateFeedback(sf), info))
}

/// A nonlinear law, continuous (`ts = None`) or sampled, with the poles of its closed loop's
/// Jacobian at `x0` (reference `r0`).
fn law_model(
    rig: &Rig,
    law: Law,
    ts: Option<f64>,
    design: Option<Vec<Complex64>>,
    x0: State,
    r0: f64,
) -> Result<(ControllerModel, ControllerInfo)> {
    let rs = [r0, 0.0, 0.0, 0.0, 0.0];
    let info = ControllerInfo {
        kind: law.kind().into(),
        k: Vec::new(),
        closed_loop_poles_s: law_poles(rig, &law, &x0, &rs),
        design_poles_s: design,
        sample_time: ts,
    };
    Ok((
        ControllerModel::Law(LawController {
            law,
            sample_time: ts,
        }),
        info,
    ))
}

fn parse_poles(path: &str, p: &[PoleSpec], n: usize) -> Result<Vec<Complex64>> {
    if p.len() != n {
        return Err(invalid(path, format!("has {} poles, expected {n}", p.len())).into());
    }
    let mut s = Vec::with_capacity(n);
    for (i, pole) in p.iter().enumerate() {
        let c = match *pole {
            PoleSpec::Real(re) => Complex64::new(re, 0.0),
            PoleSpec::Complex([re, im]) => Complex64::new(re, im),
        };
        if !(c.re.is_finite() && c.im.is_finite()) {
            return Err(invalid(format!("{path}.{i}"), format!("must be finite, got {c}")).into());
        }
        s.push(c);
    }
    Ok(s)
}

fn parse_feedforward(ff: Option<&str>, rig: &Rig) -> Result<(Feedforward, f64)> {
    let ff = match ff {
        None | Some("none") => Feedforward::None,
        Some("gravity") => Feedforward::Gravity,
        Some(o) => {
            return Err(invalid(
                "controller.feedforward",
                format!("must be \"none\" or \"gravity\", got \"{o}\""),
            )
            .into())
        }
    };
    let per_m = match (ff, rig.plant.gravity_feedforward(1.0)) {
        (Feedforward::Gravity, None) => {
            return Err(invalid(
                "controller.feedforward",
                format!(
                    "\"gravity\" has no linear feedforward for plant model \"{}\"",
                    rig.plant.family()
                ),
            )
            .into())
        }
        (Feedforward::Gravity, Some(v)) => v,
        (Feedforward::None, _) => 0.0,
    };
    Ok((ff, per_m))
}

fn parse_velocity_source(v: Option<&str>) -> Result<VelocitySource> {
    Ok(match v {
        None | Some("state") => VelocitySource::State,
        Some("tachometer") => VelocitySource::Tachometer,
        Some("first_difference") => VelocitySource::FirstDifference,
        Some(o) => {
            return Err(invalid(
                "controller.velocity_source",
                format!("must be \"state\", \"tachometer\" or \"first_difference\", got \"{o}\""),
            )
            .into())
        }
    })
}

fn require_plant<T>(kind: &str, plant: Option<T>, want: &str, rig: &Rig) -> Result<T> {
    plant.ok_or_else(|| {
        invalid(
            "controller.kind",
            format!(
                "\"{kind}\" is designed for plant model \"{want}\", not \"{}\"",
                rig.plant.family()
            ),
        )
        .into()
    })
}

/// The `hauser` plant a law of Gordillo's or Hauser's is designed for.
fn hauser_plant(kind: &str, rig: &Rig) -> Result<crate::plant::Hauser> {
    let h = match rig.plant {
        crate::plant::PlantModel::Hauser(h) => Some(h),
        _ => None,
    };
    require_plant(kind, h, "hauser", rig)
}

fn opt_sample_time(ts: Option<f64>) -> Result<Option<f64>> {
    ts.map(check_sample_time).transpose().map_err(Into::into)
}

/// `controller.sample_time`: positive and plausible for a ball-and-beam loop (1 us to 100 s).
pub(crate) fn check_sample_time(ts: f64) -> std::result::Result<f64, crate::error::ScenarioError> {
    check_positive("controller.sample_time", ts)?;
    crate::error::check_plausible(
        "controller.sample_time",
        ts,
        1e-6,
        100.0,
        "s",
        "sample time of a ball-and-beam controller",
    )
}

/// Eigenvalues of the Jacobian of the continuous closed loop at `x0` (central differences).
fn law_poles(rig: &Rig, law: &Law, x0: &State, r: &RefSample) -> Vec<Complex64> {
    let n = rig.plant.nx();
    let modes = rig.initial_modes(x0, law.u(x0, r));
    let f = |x: &State| rig.rhs(&modes, x, law.u(x, r));
    let mut j = nalgebra::DMatrix::zeros(n, n);
    for c in 0..n {
        let h = 1e-6 * x0[c].abs().max(1.0);
        let mut xp = *x0;
        let mut xm = *x0;
        xp[c] += h;
        xm[c] -= h;
        let d = (f(&xp) - f(&xm)) / (2.0 * h);
        for row in 0..n {
            j[(row, c)] = d[row];
        }
    }
    let mut p: Vec<Complex64> =
        design::eigenvalues(&j).unwrap_or_else(|| vec![Complex64::new(f64::NAN, f64::NAN); n]);
    p.sort_by(|a, b| b.re.total_cmp(&a.re).then(b.im.total_cmp(&a.im)));
    p
}
