//! `model = "he2007"`: the family's parameters (with their defaults), its scenario keys and
//! their validation, its linear model and its drive terms.

use super::PlantModel;
use crate::effects::Effects;
use crate::error::{check_finite, check_positive, invalid, Result};
use crate::integrate::{Real, StateOf};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

/// Which form of the He Zhen equations to integrate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Equations {
    /// Eqs. 1-2 with centripetal and Coriolis terms, `sin(theta)` and `cos(alpha)`.
    Nonlinear,
    /// Eqs. 3-4, the small-angle model the paper's gains were designed on.
    Linear,
}

/// Torque-driven beam of He Zhen et al. 2007 (`model = "he2007"`). State `[x, xd, alpha, ad]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct He2007 {
    /// Ball mass in kg (`m`, required).
    pub m: f64,
    /// Ball radius in m (`r`, required).
    pub r: f64,
    /// Ball moment of inertia in kg m^2 (`Ib`, required).
    pub ib: f64,
    /// Beam moment of inertia in kg m^2 (`Iw`, required).
    pub iw: f64,
    /// Gravity in m/s^2 (`g`, default 9.81).
    pub g: f64,
    /// Input gain b: torque = b * controller output (`input_gain`, default 1).
    pub b: f64,
    /// Beam-side inertia in kg m^2 (`J`, default `Iw + Ib`).
    pub j: f64,
    /// Equations to integrate (`equations`, default nonlinear).
    pub equations: Equations,
    /// Half-length of the beam in m: the run fails when |x| reaches it (`x_limit`, default
    /// 0.4, the +-0.4 m travel of the paper's BW500 rig).
    pub x_limit: f64,
}

/// `model = "he2007"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct He2007Spec {
    /// `"nonlinear"` (default) or `"linear"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub equations: Option<String>,
    /// Ball mass (kg).
    pub m: f64,
    /// Ball radius (m).
    pub r: f64,
    /// Ball moment of inertia (kg m^2).
    #[serde(rename = "Ib")]
    pub ib: f64,
    /// Beam moment of inertia (kg m^2).
    #[serde(rename = "Iw")]
    pub iw: f64,
    /// Gravity (m/s^2), default 9.81.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub g: Option<f64>,
    /// Input gain b (torque per controller unit), default 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub input_gain: Option<f64>,
    /// Beam-side inertia (kg m^2), default Iw + Ib.
    #[serde(rename = "J", default, skip_serializing_if = "Option::is_none")]
    pub j: Option<f64>,
    /// Half-length of the beam (m), default 0.4.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x_limit: Option<f64>,
}

impl He2007Spec {
    /// Validate the keys and fill the defaults.
    pub fn resolve(&self) -> Result<PlantModel> {
        let s = self;
        Ok({
            let m = check_positive("plant.m", s.m)?;
            let r = check_positive("plant.r", s.r)?;
            let ib = check_positive("plant.Ib", s.ib)?;
            let iw = check_positive("plant.Iw", s.iw)?;
            let g = super::opt_pos("plant.g", s.g, 9.81)?;
            let b = match s.input_gain {
                Some(b) => {
                    check_finite("plant.input_gain", b)?;
                    if b == 0.0 {
                        return Err(invalid("plant.input_gain", "must be non-zero, got 0").into());
                    }
                    b
                }
                None => 1.0,
            };
            let j = super::opt_pos("plant.J", s.j, iw + ib)?;
            let x_limit = super::opt_pos("plant.x_limit", s.x_limit, 0.4)?;
            let equations = match s.equations.as_deref() {
                None | Some("nonlinear") => Equations::Nonlinear,
                Some("linear") => Equations::Linear,
                Some(o) => {
                    return Err(invalid(
                        "plant.equations",
                        format!("must be \"nonlinear\" or \"linear\", got \"{o}\""),
                    )
                    .into())
                }
            };
            PlantModel::He2007(He2007 {
                m,
                r,
                ib,
                iw,
                g,
                b,
                j,
                equations,
                x_limit,
            })
        })
    }
}

impl He2007 {
    /// Effective ball mass `m + ratio Ib / r^2` (kg).
    #[inline(always)]
    pub fn ball_mass(&self, rolling_ratio: f64) -> f64 {
        self.m + rolling_ratio * self.ib / (self.r * self.r)
    }

    /// Ball: (effective mass, driving force without dry friction), eq. 1 or 3.
    #[inline(always)]
    pub fn ball_drive<T: Real>(&self, e: &Effects, x: &StateOf<T>, theta: T, ad: T) -> (f64, T) {
        let mb = self.ball_mass(e.rolling_inertia);
        let grav = match self.equations {
            Equations::Nonlinear => ball_gravity_nonlinear(self.m, self.g, x[0], ad, theta),
            Equations::Linear => theta * (self.m * self.g),
        };
        (mb, grav - x[1] * e.viscous_ball)
    }

    /// Beam: (inertia, driving torque without dry friction), eq. 2 or 4.
    #[inline(always)]
    pub fn beam_drive<T: Real>(&self, e: &Effects, x: &StateOf<T>, u_app: T) -> (T, T) {
        let visc = x[3] * e.viscous_beam;
        match self.equations {
            Equations::Nonlinear => beam_drive_nonlinear(self, x, u_app, visc),
            Equations::Linear => (
                T::cst(self.j),
                u_app * self.b + x[0] * (self.m * self.g) - visc,
            ),
        }
    }

    /// Eqs. 3-4 at the origin with the rolling-inertia ratio, `xdot = A x + B u`.
    pub fn linear_model(&self, rolling_ratio: f64) -> (DMatrix<f64>, DMatrix<f64>) {
        let mb = self.ball_mass(rolling_ratio);
        let mut a = DMatrix::zeros(4, 4);
        a[(0, 1)] = 1.0;
        a[(1, 2)] = self.m * self.g / mb;
        a[(2, 3)] = 1.0;
        a[(3, 0)] = self.m * self.g / self.j;
        let mut b = DMatrix::zeros(4, 1);
        b[(3, 0)] = self.b / self.j;
        (a, b)
    }

    /// The viscous effects' terms of the linear model.
    pub fn add_viscous(&self, e: &Effects, a: &mut DMatrix<f64>) {
        a[(1, 1)] -= e.viscous_ball / self.ball_mass(e.rolling_inertia);
        a[(3, 3)] -= e.viscous_beam / self.j;
    }
}

// The trigonometric terms of the nonlinear equations live in functions of their own: inlined,
// LLVM hoists the (pure) sin/cos calls above the `equations` branch, so the linear model paid
// for them too (a tenth of a run's time).
#[inline(never)]
fn ball_gravity_nonlinear<T: Real>(m: f64, g: f64, x: T, ad: T, theta: T) -> T {
    x * m * ad * ad + theta.sin() * (m * g)
}

#[inline(never)]
fn beam_drive_nonlinear<T: Real>(p: &He2007, x: &StateOf<T>, u_app: T, visc: T) -> (T, T) {
    (
        x[0] * p.m * x[0] + p.j,
        u_app * p.b - x[0] * (2.0 * p.m) * x[1] * x[3] + x[0] * (p.m * p.g) * x[2].cos() - visc,
    )
}
