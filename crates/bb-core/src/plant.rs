//! Plant families (FORMATS.md section 1): the rigid-body equations without effects.
//!
//! Sign convention of every family: **positive beam angle accelerates the ball toward +x**.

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

/// The plant families, dispatched by `match` (the scenario's `[plant] model`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlantModel {
    /// `he2007`.
    He2007(He2007),
    /// `beam_angle`.
    BeamAngle(BeamAngle),
}

impl PlantModel {
    /// Number of mechanical states.
    pub fn nx(&self) -> usize {
        match self {
            PlantModel::He2007(_) => 4,
            PlantModel::BeamAngle(_) => 2,
        }
    }

    /// Names of the states, in order.
    pub fn state_names(&self) -> &'static [&'static str] {
        match self {
            PlantModel::He2007(_) => &["x", "xd", "alpha", "ad"],
            PlantModel::BeamAngle(_) => &["x", "xd"],
        }
    }

    /// Name of the input.
    pub fn input_name(&self) -> &'static str {
        match self {
            PlantModel::He2007(_) => "tau",
            PlantModel::BeamAngle(_) => "u",
        }
    }

    /// Family name as in the scenario file.
    pub fn family(&self) -> &'static str {
        match self {
            PlantModel::He2007(_) => "he2007",
            PlantModel::BeamAngle(_) => "beam_angle",
        }
    }

    /// Indices of (position, velocity) pairs: the measured positions and their rates.
    pub fn position_velocity_pairs(&self) -> &'static [(usize, usize)] {
        match self {
            PlantModel::He2007(_) => &[(0, 1), (2, 3)],
            PlantModel::BeamAngle(_) => &[(0, 1)],
        }
    }

    /// Half-length of the beam (m); infinite when unbounded.
    pub fn x_limit(&self) -> f64 {
        match self {
            PlantModel::He2007(p) => p.x_limit,
            PlantModel::BeamAngle(p) => p.x_limit,
        }
    }

    /// Linear model at the origin, `xdot = A x + B u` (no effects), used for controller
    /// design and analysis. For `he2007` this is eqs. 3-4 whatever `equations` says.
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
        }
    }

    /// Input that holds the ball at rest at `x_ref` on a level beam (the `gravity`
    /// feedforward): `-m g x_ref / b` for `he2007`; `None` where no torque is needed.
    pub fn gravity_feedforward(&self, x_ref: f64) -> Option<f64> {
        match self {
            PlantModel::He2007(p) => Some(-p.m * p.g * x_ref / p.b),
            PlantModel::BeamAngle(_) => None,
        }
    }
}
