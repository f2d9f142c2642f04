//! Plant families (FORMATS.md section 1): the rigid-body equations without effects, one file
//! per family ([`he2007`], [`beam_angle`], [`hauser`], [`yu2009`]) with its parameters and
//! defaults, its scenario keys, its linear model and its drive terms.
//!
//! Sign conventions follow FORMATS.md section 1: in `he2007` and `beam_angle` a positive beam
//! angle accelerates the ball toward +x; `hauser` and `yu2009` keep their papers' coordinates,
//! where a positive beam angle accelerates the ball toward -x (`q1dd = -g sin q2 + ...`,
//! `k4 rdd = -g sin alpha + ...`).

pub mod beam_angle;
pub mod hauser;
pub mod he2007;
pub mod yu2009;

pub use beam_angle::{BeamAngle, BeamAngleSpec};
pub use hauser::{Hauser, HauserEquations, HauserSpec};
pub use he2007::{Equations, He2007, He2007Spec};
pub use yu2009::{Yu2009, Yu2009Spec, YuEquations};

use crate::effects::Effects;
use crate::error::{check_positive, Result};
use crate::integrate::{Real, StateOf};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

/// What a measured position is, whatever the family calls it: the ball's position (`x`,
/// `q1`, `r`) or the beam's angle (`alpha`, `q2`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Role {
    /// The ball's position along the beam (m).
    Ball,
    /// The beam's angle (rad).
    Beam,
}

/// `[plant]`: the family in `model` and its parameters (SI units).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "snake_case")]
pub enum PlantSpec {
    /// He Zhen et al. 2007 torque-driven beam.
    He2007(He2007Spec),
    /// Beam angle as the input.
    BeamAngle(BeamAngleSpec),
    /// Scaled Hauser model of Gordillo et al. 2002 eq. 2.1.
    Hauser(HauserSpec),
    /// Wen Yu 2009 rig with DC motor and lever arm.
    Yu2009(Yu2009Spec),
}

impl PlantSpec {
    /// The family's name as written in `[plant] model`.
    pub fn family(&self) -> &'static str {
        match self {
            PlantSpec::He2007(_) => "he2007",
            PlantSpec::BeamAngle(_) => "beam_angle",
            PlantSpec::Hauser(_) => "hauser",
            PlantSpec::Yu2009(_) => "yu2009",
        }
    }

    /// Validate the keys and fill the defaults.
    pub fn resolve(&self) -> Result<PlantModel> {
        let m = match self {
            PlantSpec::He2007(s) => s.resolve(),
            PlantSpec::BeamAngle(s) => s.resolve(),
            PlantSpec::Hauser(s) => s.resolve(),
            PlantSpec::Yu2009(s) => s.resolve(),
        }?;
        m.check_plausible()?;
        Ok(m)
    }
}

pub(crate) fn opt_pos(path: &str, v: Option<f64>, default: f64) -> Result<f64> {
    match v {
        Some(v) => Ok(check_positive(path, v)?),
        None => Ok(default),
    }
}

/// The plant families, dispatched by `match` (the scenario's `[plant] model`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlantModel {
    /// `he2007`.
    He2007(He2007),
    /// `beam_angle`.
    BeamAngle(BeamAngle),
    /// `hauser`.
    Hauser(Hauser),
    /// `yu2009`.
    Yu2009(Yu2009),
}

impl PlantModel {
    /// Number of mechanical states.
    #[inline]
    pub fn nx(&self) -> usize {
        match self {
            PlantModel::He2007(_) | PlantModel::Hauser(_) | PlantModel::Yu2009(_) => 4,
            PlantModel::BeamAngle(_) => 2,
        }
    }

    /// Names of the states, in order.
    pub fn state_names(&self) -> &'static [&'static str] {
        match self {
            PlantModel::He2007(_) => &["x", "xd", "alpha", "ad"],
            PlantModel::BeamAngle(_) => &["x", "xd"],
            PlantModel::Hauser(_) => &["q1", "q1d", "q2", "q2d"],
            PlantModel::Yu2009(_) => &["r", "rd", "alpha", "ad"],
        }
    }

    /// Name of the input.
    pub fn input_name(&self) -> &'static str {
        match self {
            PlantModel::He2007(_) => "tau",
            PlantModel::BeamAngle(_) | PlantModel::Hauser(_) => "u",
            PlantModel::Yu2009(_) => "U",
        }
    }

    /// Unit of the input, for labels: he2007's `tau` drives a torque `input_gain tau` (N m),
    /// beam_angle's input is the angle (rad), hauser's a scaled torque, yu2009's a voltage.
    pub fn input_unit(&self) -> String {
        match self {
            PlantModel::He2007(p) if p.b == 1.0 => "N m".into(),
            PlantModel::He2007(p) => format!("N m / {}", p.b),
            PlantModel::BeamAngle(_) => "rad".into(),
            PlantModel::Hauser(_) => "scaled torque".into(),
            PlantModel::Yu2009(_) => "V".into(),
        }
    }

    /// Family name as in the scenario file.
    pub fn family(&self) -> &'static str {
        match self {
            PlantModel::He2007(_) => "he2007",
            PlantModel::BeamAngle(_) => "beam_angle",
            PlantModel::Hauser(_) => "hauser",
            PlantModel::Yu2009(_) => "yu2009",
        }
    }

    /// Indices of (position, velocity) pairs: the measured positions and their rates.
    pub fn position_velocity_pairs(&self) -> &'static [(usize, usize)] {
        match self {
            PlantModel::He2007(_) | PlantModel::Hauser(_) | PlantModel::Yu2009(_) => {
                &[(0, 1), (2, 3)]
            }
            PlantModel::BeamAngle(_) => &[(0, 1)],
        }
    }

    /// Half-length of the beam (m); infinite when unbounded.
    #[inline]
    pub fn x_limit(&self) -> f64 {
        match self {
            PlantModel::He2007(p) => p.x_limit,
            PlantModel::BeamAngle(p) => p.x_limit,
            PlantModel::Hauser(p) => p.x_limit,
            PlantModel::Yu2009(p) => p.x_limit,
        }
    }

    /// Linear model at the origin, `xdot = A x + B u` (no effects), used for controller
    /// design and analysis. For `he2007` this is eqs. 3-4 whatever `equations` says; for
    /// `yu2009` the constant torque of the beam's weight (`L/2 M g`) is left out, since the
    /// origin is not an equilibrium of eq. 11 without it compensated.
    pub fn linear_model(&self, rolling_ratio: f64) -> (DMatrix<f64>, DMatrix<f64>) {
        match self {
            PlantModel::He2007(p) => p.linear_model(rolling_ratio),
            PlantModel::BeamAngle(p) => p.linear_model(rolling_ratio),
            PlantModel::Hauser(p) => p.linear_model(),
            PlantModel::Yu2009(p) => p.linear_model(rolling_ratio),
        }
    }

    /// Input that holds the ball at rest at `x_ref` on a level beam (the `gravity`
    /// feedforward): `-m g x_ref / b` for `he2007`; `None` where no torque is needed.
    pub fn gravity_feedforward(&self, x_ref: f64) -> Option<f64> {
        match self {
            PlantModel::He2007(p) => Some(-p.m * p.g * x_ref / p.b),
            PlantModel::Hauser(p) => Some(p.g * x_ref),
            // Affine in x_ref (the beam's own weight): the pd_* compensations handle it.
            PlantModel::BeamAngle(_) | PlantModel::Yu2009(_) => None,
        }
    }
}

impl PlantModel {
    /// The role of state `index` when it is a measured position.
    #[inline]
    pub fn role_of(&self, index: usize) -> Option<Role> {
        match (self, index) {
            (_, 0) => Some(Role::Ball),
            (PlantModel::BeamAngle(_), _) => None,
            (_, 2) => Some(Role::Beam),
            _ => None,
        }
    }

    /// Index of the position state of `role`; `None` for the beam of `beam_angle` (the beam
    /// angle is its input).
    #[inline]
    pub fn index_of(&self, role: Role) -> Option<usize> {
        match (self, role) {
            (_, Role::Ball) => Some(0),
            (PlantModel::BeamAngle(_), Role::Beam) => None,
            (_, Role::Beam) => Some(2),
        }
    }

    /// The state a run's outcome is judged on (settled or oscillating, limit cycles): the beam
    /// angle, or the ball's position when the beam angle is the input.
    pub fn judged_state(&self) -> usize {
        self.index_of(Role::Beam).unwrap_or(0)
    }

    /// Whether the plant has a beam equation (every family but `beam_angle`).
    #[inline]
    pub fn has_beam(&self) -> bool {
        !matches!(self, PlantModel::BeamAngle(_))
    }

    /// Beam inertia at the origin (kg m^2, or the scaled model's units) and torque per unit
    /// input; `None` when the beam angle is the input.
    pub fn beam_inertia_and_gain(&self) -> Option<(f64, f64)> {
        match self {
            PlantModel::He2007(p) => Some((p.j, p.b)),
            PlantModel::BeamAngle(_) => None,
            PlantModel::Hauser(p) => Some((p.l * p.l, 1.0)),
            PlantModel::Yu2009(p) => Some((p.k1, p.k2)),
        }
    }

    /// Ball: (effective mass, driving force without dry friction) at state `x` with the ball
    /// seeing `theta` and the beam turning at `ad`.
    #[inline(always)]
    pub fn ball_drive<T: Real>(&self, e: &Effects, x: &StateOf<T>, theta: T, ad: T) -> (f64, T) {
        match self {
            PlantModel::He2007(p) => p.ball_drive(e, x, theta, ad),
            PlantModel::BeamAngle(p) => p.ball_drive(e, x, theta),
            PlantModel::Hauser(p) => p.ball_drive(e, x, theta, ad),
            PlantModel::Yu2009(p) => p.ball_drive(e, x, theta, ad),
        }
    }

    /// Beam (not `beam_angle`): (inertia, driving torque without dry friction).
    #[inline(always)]
    pub fn beam_drive<T: Real>(&self, e: &Effects, x: &StateOf<T>, u_app: T) -> (T, T) {
        match self {
            PlantModel::He2007(p) => p.beam_drive(e, x, u_app),
            PlantModel::BeamAngle(_) => (T::cst(1.0), T::cst(0.0)),
            PlantModel::Hauser(p) => p.beam_drive(e, x, u_app),
            PlantModel::Yu2009(p) => p.beam_drive(e, x, u_app),
        }
    }

    /// The viscous effects' terms of the linear model.
    pub fn add_viscous(&self, e: &Effects, a: &mut DMatrix<f64>) {
        match self {
            PlantModel::He2007(p) => p.add_viscous(e, a),
            PlantModel::BeamAngle(p) => p.add_viscous(e, a),
            PlantModel::Hauser(p) => p.add_viscous(e, a),
            PlantModel::Yu2009(p) => p.add_viscous(e, a),
        }
    }

    /// The same plant without a beam end (the fit's windows: the log shows where the ball was).
    pub fn without_x_limit(mut self) -> PlantModel {
        match &mut self {
            PlantModel::He2007(p) => p.x_limit = f64::INFINITY,
            PlantModel::BeamAngle(p) => p.x_limit = f64::INFINITY,
            PlantModel::Hauser(p) => p.x_limit = f64::INFINITY,
            PlantModel::Yu2009(p) => p.x_limit = f64::INFINITY,
        }
        self
    }
}

impl PlantModel {
    /// The resolved plant as a `[plant]` table: every key the family accepts, defaults
    /// filled in (what `--set plant.KEY=...` addresses). A derived constant is given by its
    /// resolved value (yu2009's `k1 k3`, not `J_eq B_eq`); an unbounded `x_limit` is left out.
    pub fn resolved_spec(&self) -> PlantSpec {
        let lim = |x: f64| x.is_finite().then_some(x);
        match self {
            PlantModel::He2007(p) => PlantSpec::He2007(He2007Spec {
                equations: Some(
                    match p.equations {
                        Equations::Nonlinear => "nonlinear",
                        Equations::Linear => "linear",
                    }
                    .into(),
                ),
                m: p.m,
                r: p.r,
                ib: p.ib,
                iw: p.iw,
                g: Some(p.g),
                input_gain: Some(p.b),
                j: Some(p.j),
                x_limit: lim(p.x_limit),
            }),
            PlantModel::BeamAngle(p) => PlantSpec::BeamAngle(BeamAngleSpec {
                g: Some(p.g),
                inertia_ratio: Some(p.inertia_ratio),
                m: p.m,
                x_limit: lim(p.x_limit),
            }),
            PlantModel::Hauser(p) => PlantSpec::Hauser(HauserSpec {
                equations: Some(
                    match p.equations {
                        HauserEquations::Full => "full",
                        HauserEquations::Approximate => "approximate",
                    }
                    .into(),
                ),
                l: p.l,
                g: Some(p.g),
                x_limit: lim(p.x_limit),
            }),
            PlantModel::Yu2009(p) => PlantSpec::Yu2009(Yu2009Spec {
                equations: Some(
                    match p.equations {
                        YuEquations::Full => "full",
                        YuEquations::Simplified => "simplified",
                    }
                    .into(),
                ),
                m: p.m,
                mb: p.mb,
                l: p.l,
                d: p.d,
                g: Some(p.g),
                k1: Some(p.k1),
                k2: Some(p.k2),
                k3: Some(p.k3),
                k4: Some(p.k4),
                j_eq: None,
                b_eq: None,
                x_limit: lim(p.x_limit),
            }),
        }
    }
}

impl PlantModel {
    /// Every parameter within a physically plausible range: wide enough for any lab rig and
    /// for the papers' scaled models, narrow enough that the integration and the eigenvalue
    /// computations stay meaningful (a 1e20 kg ball or a 1 mm beam is a typo, not a rig).
    pub fn check_plausible(&self) -> Result<()> {
        use crate::error::check_plausible as c;
        let lim = |p: f64| -> Result<()> {
            if p.is_finite() {
                c(
                    "plant.x_limit",
                    p,
                    1e-3,
                    1e9,
                    "m",
                    "half length of a beam (a large value removes the end)",
                )?;
            }
            Ok(())
        };
        let g = |v: f64| c("plant.g", v, 0.01, 100.0, "m/s^2", "gravity");
        match self {
            PlantModel::He2007(p) => {
                c("plant.m", p.m, 1e-4, 100.0, "kg", "ball mass")?;
                c("plant.r", p.r, 1e-4, 1.0, "m", "ball radius")?;
                c("plant.Ib", p.ib, 1e-14, 1.0, "kg m^2", "ball inertia")?;
                c("plant.Iw", p.iw, 1e-8, 1e4, "kg m^2", "beam inertia")?;
                c("plant.J", p.j, 1e-8, 1e4, "kg m^2", "beam inertia")?;
                g(p.g)?;
                c(
                    "plant.input_gain",
                    p.b.abs(),
                    1e-6,
                    1e6,
                    "N m per input unit",
                    "input gain (in magnitude)",
                )?;
                lim(p.x_limit)?;
            }
            PlantModel::BeamAngle(p) => {
                g(p.g)?;
                c(
                    "plant.inertia_ratio",
                    p.inertia_ratio,
                    0.0,
                    10.0,
                    "",
                    "rolling-inertia ratio I / (m r^2)",
                )?;
                if let Some(m) = p.m {
                    c("plant.m", m, 1e-4, 100.0, "kg", "ball mass")?;
                }
                lim(p.x_limit)?;
            }
            PlantModel::Hauser(p) => {
                c("plant.L", p.l, 1e-2, 1e3, "m", "beam half length (scaled)")?;
                g(p.g)?;
                lim(p.x_limit)?;
            }
            PlantModel::Yu2009(p) => {
                c("plant.m", p.m, 1e-4, 100.0, "kg", "ball mass")?;
                c("plant.M", p.mb, 1e-4, 1e3, "kg", "beam mass")?;
                c("plant.L", p.l, 1e-3, 100.0, "m", "beam length")?;
                c("plant.d", p.d, 1e-4, 100.0, "m", "lever arm")?;
                g(p.g)?;
                for (k, v) in [("plant.k1", p.k1), ("plant.k2", p.k2), ("plant.k4", p.k4)] {
                    c(k, v.abs(), 1e-9, 1e9, "", "motor constant (in magnitude)")?;
                }
                c(
                    "plant.k3",
                    p.k3.abs(),
                    0.0,
                    1e9,
                    "",
                    "motor damping constant (in magnitude)",
                )?;
                lim(p.x_limit)?;
            }
        }
        Ok(())
    }
}
