//! `model = "hauser"`: the family's parameters (with their defaults), its scenario keys and
//! their validation, its linear model and its drive terms.

use super::PlantModel;
use crate::effects::Effects;
use crate::error::{check_positive, invalid, Result};
use crate::integrate::{Real, StateOf};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

/// Which form of the Hauser / Gordillo model to integrate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HauserEquations {
    /// Gordillo eq. 2.1 with the centrifugal term `q1 q2d^2`.
    Full,
    /// The approximate model of Hauser et al. (Gordillo eq. 4.27): the centrifugal term of
    /// the ball equation is dropped.
    Approximate,
}

/// Scaled ball and beam of Hauser et al. 1992 in the form of Gordillo et al. 2002, eq. 2.1
/// (`model = "hauser"`). State `[q1, q1d, q2, q2d]`, input the scaled torque `u`:
///
/// ```text
/// q1dd = q1 q2d^2 - g sin q2                       (the q1 q2d^2 term only with Full)
/// (L^2 + q1^2) q2dd = u - 2 q1 q1d q2d - g q1 cos q2
/// ```
///
/// The model is scaled in time and torque so that the ball has unit mass: force effects
/// (`viscous_ball`, `coulomb_ball`) act per unit mass, torque effects in units of `u`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hauser {
    /// Length of the half-bar in m (`L`, required): the scaled beam inertia is `L^2`.
    pub l: f64,
    /// Gravity in m/s^2 (`g`, default 9.8; Gordillo section 4 uses g = 1).
    pub g: f64,
    /// Equations to integrate (`equations = "full"` (default) or `"approximate"`).
    pub equations: HauserEquations,
    /// The run fails when |q1| reaches it (`x_limit`, default unbounded: the papers' model
    /// has no bar end, "leaves the bar" is |q1| >= L).
    pub x_limit: f64,
}

/// `model = "hauser"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HauserSpec {
    /// `"full"` (default, eq. 2.1) or `"approximate"` (eq. 4.27, no centrifugal term).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub equations: Option<String>,
    /// Half-length of the bar (m).
    #[serde(rename = "L")]
    pub l: f64,
    /// Gravity (m/s^2), default 9.8.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub g: Option<f64>,
    /// |q1| at which the run stops (m), default unbounded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x_limit: Option<f64>,
}

impl HauserSpec {
    /// Validate the keys and fill the defaults.
    pub fn resolve(&self) -> Result<PlantModel> {
        let s = self;
        Ok({
            let equations = match s.equations.as_deref() {
                None | Some("full") => HauserEquations::Full,
                Some("approximate") => HauserEquations::Approximate,
                Some(o) => {
                    return Err(invalid(
                        "plant.equations",
                        format!("must be \"full\" or \"approximate\", got \"{o}\""),
                    )
                    .into())
                }
            };
            PlantModel::Hauser(Hauser {
                l: check_positive("plant.L", s.l)?,
                g: super::opt_pos("plant.g", s.g, 9.8)?,
                equations,
                x_limit: super::opt_pos("plant.x_limit", s.x_limit, f64::INFINITY)?,
            })
        })
    }
}

impl Hauser {
    /// Ball: (unit mass, driving force without dry friction).
    #[inline(never)]
    pub fn ball_drive<T: Real>(&self, e: &Effects, x: &StateOf<T>, theta: T, ad: T) -> (f64, T) {
        let cent = match self.equations {
            HauserEquations::Full => x[0] * ad * ad,
            HauserEquations::Approximate => T::cst(0.0),
        };
        (1.0, cent - theta.sin() * self.g - x[1] * e.viscous_ball)
    }

    /// Beam: (inertia L^2 + q1^2, driving torque without dry friction).
    #[inline(never)]
    pub fn beam_drive<T: Real>(&self, e: &Effects, x: &StateOf<T>, u_app: T) -> (T, T) {
        let visc = x[3] * e.viscous_beam;
        (
            x[0] * x[0] + self.l * self.l,
            u_app - x[0] * 2.0 * x[1] * x[3] - x[0] * self.g * x[2].cos() - visc,
        )
    }

    /// `xdot = A x + B u` at the origin.
    pub fn linear_model(&self) -> (DMatrix<f64>, DMatrix<f64>) {
        let mut a = DMatrix::zeros(4, 4);
        a[(0, 1)] = 1.0;
        a[(1, 2)] = -self.g;
        a[(2, 3)] = 1.0;
        a[(3, 0)] = -self.g / (self.l * self.l);
        let mut b = DMatrix::zeros(4, 1);
        b[(3, 0)] = 1.0 / (self.l * self.l);
        (a, b)
    }

    /// The viscous effects' terms of the linear model.
    pub fn add_viscous(&self, e: &Effects, a: &mut DMatrix<f64>) {
        a[(1, 1)] -= e.viscous_ball;
        a[(3, 3)] -= e.viscous_beam / (self.l * self.l);
    }
}
