//! Plant families (FORMATS.md section 1): the rigid-body equations without effects.
//!
//! Sign conventions follow FORMATS.md section 1: in `he2007` and `beam_angle` a positive beam
//! angle accelerates the ball toward +x; `hauser` and `yu2009` keep their papers' coordinates,
//! where a positive beam angle accelerates the ball toward -x (`q1dd = -g sin q2 + ...`,
//! `k4 rdd = -g sin alpha + ...`).

use nalgebra::DMatrix;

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
            PlantModel::He2007(p) => {
                let mb = p.m + rolling_ratio * p.ib / (p.r * p.r);
                let mut a = DMatrix::zeros(4, 4);
                a[(0, 1)] = 1.0;
                a[(1, 2)] = p.m * p.g / mb;
                a[(2, 3)] = 1.0;
                a[(3, 0)] = p.m * p.g / p.j;
                let mut b = DMatrix::zeros(4, 1);
                b[(3, 0)] = p.b / p.j;
                (a, b)
            }
            PlantModel::BeamAngle(p) => {
                let mut a = DMatrix::zeros(2, 2);
                a[(0, 1)] = 1.0;
                let mut b = DMatrix::zeros(2, 1);
                b[(1, 0)] = p.g / (1.0 + rolling_ratio * p.inertia_ratio);
                (a, b)
            }
            PlantModel::Hauser(p) => {
                let mut a = DMatrix::zeros(4, 4);
                a[(0, 1)] = 1.0;
                a[(1, 2)] = -p.g;
                a[(2, 3)] = 1.0;
                a[(3, 0)] = -p.g / (p.l * p.l);
                let mut b = DMatrix::zeros(4, 1);
                b[(3, 0)] = 1.0 / (p.l * p.l);
                (a, b)
            }
            PlantModel::Yu2009(p) => {
                let k4 = p.k4_rolling(rolling_ratio);
                let mut a = DMatrix::zeros(4, 4);
                a[(0, 1)] = 1.0;
                a[(1, 2)] = -p.g / k4;
                a[(2, 3)] = 1.0;
                a[(3, 3)] = -p.k3 / p.k1;
                if p.equations == YuEquations::Full {
                    a[(3, 0)] = -p.m * p.g / p.k1;
                }
                let mut b = DMatrix::zeros(4, 1);
                b[(3, 0)] = p.k2 / p.k1;
                (a, b)
            }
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

impl Yu2009 {
    /// `k4` with the ball's rotational part (`k4 - 1`, 2/5 for a solid ball) multiplied by
    /// the `rolling_inertia` ratio.
    pub fn k4_rolling(&self, ratio: f64) -> f64 {
        1.0 + ratio * (self.k4 - 1.0)
    }

    /// Gravity torque of ball and beam about the pivot, `(m g r + L/2 M g) cos alpha` (N m).
    pub fn gravity_torque(&self, r: f64, alpha: f64) -> f64 {
        (self.m * self.g * r + 0.5 * self.l * self.mb * self.g) * alpha.cos()
    }
}
