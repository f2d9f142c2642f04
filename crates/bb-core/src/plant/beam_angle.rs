//! `model = "beam_angle"`: the family's parameters (with their defaults), its scenario keys and
//! their validation, its linear model and its drive terms.

use super::PlantModel;
use crate::effects::Effects;
use crate::error::{check_nonnegative, check_positive, Result};
use crate::integrate::{Real, StateOf};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

/// Beam angle as the input (`model = "beam_angle"`). State `[x, xd]`, input the angle in rad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeamAngle {
    /// Gravity in m/s^2 (`g`, default 9.81).
    pub g: f64,
    /// Ib / (m r^2) (`inertia_ratio`, default 0.4, a solid ball on a flat track).
    pub inertia_ratio: f64,
    /// Ball mass in kg (`m`, optional; needed only by the force effects `viscous_ball` and
    /// `coulomb_ball`, whose parameters are forces).
    pub m: Option<f64>,
    /// Half-length of the track in m (`x_limit`, default: unbounded).
    pub x_limit: f64,
}

/// `model = "beam_angle"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BeamAngleSpec {
    /// Gravity (m/s^2), default 9.81.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub g: Option<f64>,
    /// Ib / (m r^2), default 0.4.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inertia_ratio: Option<f64>,
    /// Ball mass (kg): needed only by force effects.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub m: Option<f64>,
    /// Half-length of the track (m), default unbounded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x_limit: Option<f64>,
}

impl BeamAngleSpec {
    /// Validate the keys and fill the defaults.
    pub fn resolve(&self) -> Result<PlantModel> {
        let s = self;
        Ok({
            let g = super::opt_pos("plant.g", s.g, 9.81)?;
            let inertia_ratio = match s.inertia_ratio {
                Some(v) => check_nonnegative("plant.inertia_ratio", v)?,
                None => 0.4,
            };
            let m = match s.m {
                Some(v) => Some(check_positive("plant.m", v)?),
                None => None,
            };
            let x_limit = super::opt_pos("plant.x_limit", s.x_limit, f64::INFINITY)?;
            PlantModel::BeamAngle(BeamAngle {
                g,
                inertia_ratio,
                m,
                x_limit,
            })
        })
    }
}

impl BeamAngle {
    /// Ball: (effective mass, driving force without dry friction). Without a declared mass
    /// the ball has unit mass (force effects then need `m`, checked when they are resolved).
    #[inline(always)]
    pub fn ball_drive<T: Real>(&self, e: &Effects, x: &StateOf<T>, theta: T) -> (f64, T) {
        let m = self.m.unwrap_or(1.0);
        let mb = m * (1.0 + e.rolling_inertia * self.inertia_ratio);
        (mb, theta.sin() * (m * self.g) - x[1] * e.viscous_ball)
    }

    /// `xdot = A x + B alpha` at the origin with the rolling-inertia ratio.
    pub fn linear_model(&self, rolling_ratio: f64) -> (DMatrix<f64>, DMatrix<f64>) {
        let mut a = DMatrix::zeros(2, 2);
        a[(0, 1)] = 1.0;
        let mut b = DMatrix::zeros(2, 1);
        b[(1, 0)] = self.g / (1.0 + rolling_ratio * self.inertia_ratio);
        (a, b)
    }

    /// The viscous effects' terms of the linear model.
    pub fn add_viscous(&self, e: &Effects, a: &mut DMatrix<f64>) {
        let m = self.m.unwrap_or(1.0);
        a[(1, 1)] -= e.viscous_ball / (m * (1.0 + e.rolling_inertia * self.inertia_ratio));
    }
}
