//! `model = "yu2009"`: the family's parameters (with their defaults), its scenario keys and
//! their validation, its linear model and its drive terms.

use super::PlantModel;
use crate::effects::Effects;
use crate::error::{check_nonnegative, check_positive, invalid, Result};
use crate::integrate::{Real, StateOf};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

/// Which form of the Wen Yu model to integrate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum YuEquations {
    /// Eq. 11: beam inertia `m r^2 + k1`, Coriolis torque, gravity torque of ball and beam.
    Full,
    /// Eq. 20: the motor equation alone drives the beam, `k1 add + k3 ad = k2 U`.
    Simplified,
}

/// Quanser-type rig with a DC motor and a lever arm, Wen Yu 2009 (`model = "yu2009"`), in the
/// paper's coordinates (r from the pivot A, a positive alpha rolls the ball toward -r).
/// State `[r, rd, alpha, ad]`, input the motor voltage `U` (V):
///
/// ```text
/// k4 rdd = r ad^2 - g sin alpha                                                   (4b)
/// (m r^2 + k1) add = k2 U - k3 ad - 2 m r rd ad - (m g r + L/2 M g) cos alpha     (11, full)
/// k1 add = k2 U - k3 ad                                                           (20, simplified)
/// ```
///
/// With the motor given as eq. 20, `J_eq thetadd + B_eq thetad = U` with `alpha L = theta d`
/// (eq. 7), the constants are `k1 = k2 J_eq L / d` and `k3 = k2 B_eq L / d`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Yu2009 {
    /// Ball mass in kg (`m`).
    pub m: f64,
    /// Beam mass in kg (`M`).
    pub mb: f64,
    /// Beam length in m (`L`).
    pub l: f64,
    /// Lever arm in m (`d`): alpha L = theta d.
    pub d: f64,
    /// Gravity in m/s^2 (`g`, default 9.8).
    pub g: f64,
    /// Beam-side inertia of the motor and beam, kg m^2 (`k1`, or from `J_eq`).
    pub k1: f64,
    /// Voltage-to-torque gain, N m / V (`k2`, default 1).
    pub k2: f64,
    /// Viscous and back-emf damping, N m s (`k3`, or from `B_eq`).
    pub k3: f64,
    /// Inertia factor of the rolling ball (`k4`, default 7/5).
    pub k4: f64,
    /// Equations (`equations = "full"` (default) or `"simplified"`).
    pub equations: YuEquations,
    /// The run fails when |r| reaches it (`x_limit`, default unbounded; the beam occupies
    /// 0 <= r <= L and leaving it is reported, not enforced).
    pub x_limit: f64,
}

/// `model = "yu2009"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Yu2009Spec {
    /// `"full"` (default, eq. 11) or `"simplified"` (eq. 20).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub equations: Option<String>,
    /// Ball mass (kg).
    pub m: f64,
    /// Beam mass (kg).
    #[serde(rename = "M")]
    pub mb: f64,
    /// Beam length (m).
    #[serde(rename = "L")]
    pub l: f64,
    /// Lever arm (m): alpha L = theta d.
    pub d: f64,
    /// Gravity (m/s^2), default 9.8.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub g: Option<f64>,
    /// Beam-side inertia k1 (kg m^2); or give `J_eq`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k1: Option<f64>,
    /// Voltage-to-torque gain k2 (N m/V), default 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k2: Option<f64>,
    /// Damping k3 (N m s); or give `B_eq`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k3: Option<f64>,
    /// Ball inertia factor k4, default 7/5.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k4: Option<f64>,
    /// Motor inertia of eq. 20 on the servo angle (V s^2/rad): k1 = k2 J_eq L / d.
    #[serde(rename = "J_eq", default, skip_serializing_if = "Option::is_none")]
    pub j_eq: Option<f64>,
    /// Motor damping of eq. 20 on the servo angle (V s/rad): k3 = k2 B_eq L / d.
    #[serde(rename = "B_eq", default, skip_serializing_if = "Option::is_none")]
    pub b_eq: Option<f64>,
    /// |r| at which the run stops (m), default unbounded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x_limit: Option<f64>,
}

impl Yu2009Spec {
    /// Validate the keys and fill the defaults.
    pub fn resolve(&self) -> Result<PlantModel> {
        let s = self;
        Ok({
            let equations = match s.equations.as_deref() {
                None | Some("full") => YuEquations::Full,
                Some("simplified") => YuEquations::Simplified,
                Some(o) => {
                    return Err(invalid(
                        "plant.equations",
                        format!("must be \"full\" or \"simplified\", got \"{o}\""),
                    )
                    .into())
                }
            };
            let l = check_positive("plant.L", s.l)?;
            let d = check_positive("plant.d", s.d)?;
            let k2 = super::opt_pos("plant.k2", s.k2, 1.0)?;
            let from_motor =
                |key: &str, k: Option<f64>, eq_key: &str, eq: Option<f64>| -> Result<f64> {
                    match (k, eq) {
                        (Some(_), Some(_)) => Err(invalid(
                            format!("plant.{eq_key}"),
                            format!("give either {key} or {eq_key}, not both"),
                        )
                        .into()),
                        (Some(k), None) => Ok(check_positive(&format!("plant.{key}"), k)?),
                        (None, Some(e)) => {
                            Ok(k2 * check_positive(&format!("plant.{eq_key}"), e)? * l / d)
                        }
                        (None, None) => Err(invalid(
                            format!("plant.{key}"),
                            format!("missing: give {key} (eq. 11) or {eq_key} (eq. 20)"),
                        )
                        .into()),
                    }
                };
            let k1 = from_motor("k1", s.k1, "J_eq", s.j_eq)?;
            let k3 = match (s.k3, s.b_eq) {
                (Some(k), None) => check_nonnegative("plant.k3", k)?,
                _ => from_motor("k3", s.k3, "B_eq", s.b_eq)?,
            };
            PlantModel::Yu2009(Yu2009 {
                m: check_positive("plant.m", s.m)?,
                mb: check_nonnegative("plant.M", s.mb)?,
                l,
                d,
                g: super::opt_pos("plant.g", s.g, 9.8)?,
                k1,
                k2,
                k3,
                k4: match s.k4 {
                    Some(k) => {
                        let k = check_positive("plant.k4", k)?;
                        if k < 1.0 {
                            return Err(invalid(
                                "plant.k4",
                                format!("must be >= 1 (1 + the ball's rotational inertia / m R^2), got {k}"),
                            )
                            .into());
                        }
                        k
                    }
                    None => 1.4,
                },
                equations,
                x_limit: super::opt_pos("plant.x_limit", s.x_limit, f64::INFINITY)?,
            })
        })
    }
}

impl Yu2009 {
    /// `k4` with the ball's rotational part (`k4 - 1`, 2/5 for a solid ball) multiplied by
    /// the `rolling_inertia` ratio.
    pub fn k4_rolling(&self, ratio: f64) -> f64 {
        1.0 + ratio * (self.k4 - 1.0)
    }

    /// Gravity torque of ball and beam about the pivot, `(m g r + L/2 M g) cos alpha` (N m).
    pub fn gravity_torque<T: Real>(&self, r: T, alpha: T) -> T {
        (r * (self.m * self.g) + 0.5 * self.l * self.mb * self.g) * alpha.cos()
    }
}
impl Yu2009 {
    /// Ball: (m k4 with the rolling ratio, driving force without dry friction), eq. 4b.
    #[inline(never)]
    pub fn ball_drive<T: Real>(&self, e: &Effects, x: &StateOf<T>, theta: T, ad: T) -> (f64, T) {
        (
            self.m * self.k4_rolling(e.rolling_inertia),
            (x[0] * ad * ad - theta.sin() * self.g) * self.m - x[1] * e.viscous_ball,
        )
    }

    /// Beam: (inertia, driving torque without dry friction), eq. 11 or 20.
    #[inline(never)]
    pub fn beam_drive<T: Real>(&self, e: &Effects, x: &StateOf<T>, u_app: T) -> (T, T) {
        let visc = x[3] * e.viscous_beam;
        match self.equations {
            YuEquations::Full => (
                x[0] * self.m * x[0] + self.k1,
                u_app * self.k2
                    - x[3] * self.k3
                    - x[0] * (2.0 * self.m) * x[1] * x[3]
                    - self.gravity_torque(x[0], x[2])
                    - visc,
            ),
            YuEquations::Simplified => (T::cst(self.k1), u_app * self.k2 - x[3] * self.k3 - visc),
        }
    }

    /// `xdot = A x + B U` at the origin (the constant torque of the beam's weight left out).
    pub fn linear_model(&self, rolling_ratio: f64) -> (DMatrix<f64>, DMatrix<f64>) {
        let k4 = self.k4_rolling(rolling_ratio);
        let mut a = DMatrix::zeros(4, 4);
        a[(0, 1)] = 1.0;
        a[(1, 2)] = -self.g / k4;
        a[(2, 3)] = 1.0;
        a[(3, 3)] = -self.k3 / self.k1;
        if self.equations == YuEquations::Full {
            a[(3, 0)] = -self.m * self.g / self.k1;
        }
        let mut b = DMatrix::zeros(4, 1);
        b[(3, 0)] = self.k2 / self.k1;
        (a, b)
    }

    /// The viscous effects' terms of the linear model.
    pub fn add_viscous(&self, e: &Effects, a: &mut DMatrix<f64>) {
        a[(1, 1)] -= e.viscous_ball / (self.m * self.k4_rolling(e.rolling_inertia));
        a[(3, 3)] -= e.viscous_beam / self.k1;
    }
}
