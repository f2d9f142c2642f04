//! Smooth effects, with no memory: they change the plant's coefficients.
//!
//! - `viscous_ball` (`c`, N s/m): F_ball += -c xd;
//! - `viscous_beam` (`b`, N m s): T_beam += -b ad;
//! - `angle_offset` (`alpha0`, rad): the ball sees theta + alpha0;
//! - `rolling_inertia` (`ratio`): multiplies the ball's rotational inertia Ib / r^2 (for
//!   `beam_angle` its `inertia_ratio`, for `yu2009` the rotational part k4 - 1).
//!
//! The plant families read them in their drive terms ([`crate::plant`]).

use super::{not_for, EffectDef, Effects, FitContext, FitParam, Param, ParamRange, Values};
use crate::error::ScenarioError;
use crate::plant::PlantModel;

/// Viscous coefficient of an absent viscous effect.
pub const NEUTRAL_VISCOUS: f64 = 0.0;
/// Offset of an absent `angle_offset` (rad).
pub const NEUTRAL_OFFSET: f64 = 0.0;
/// Ratio of an absent `rolling_inertia`.
pub const NEUTRAL_ROLLING_RATIO: f64 = 1.0;

/// `viscous_ball`.
pub struct ViscousBall;

impl EffectDef for ViscousBall {
    fn kind(&self) -> &'static str {
        "viscous_ball"
    }
    fn params(&self) -> &'static [Param] {
        const P: &[Param] = &[Param::required(
            "c",
            "N s/m",
            "rolling resistance coefficient",
            ParamRange::NonNegative,
        )];
        P
    }
    fn meaning(&self) -> &'static str {
        "rolling resistance on the ball: F_ball += c xd"
    }
    fn applies_to(&self, plant: &PlantModel) -> Result<(), String> {
        super::friction::needs_ball_mass(self.kind(), plant)
    }
    fn resolve(&self, v: &Values, e: &mut Effects) -> Result<(), ScenarioError> {
        e.viscous_ball = v.get("c");
        Ok(())
    }
    fn fit_ranges(&self, ctx: &FitContext) -> Option<Vec<FitParam>> {
        let (m, _) = ctx.ball_weight();
        Some(vec![FitParam::new(
            "c",
            0.0,
            100.0 * m,
            0.1 * m,
            super::logspace(1e-3 * m, 10.0 * m, 7),
            0.0,
        )])
    }
    fn acts_through(&self) -> &'static str {
        "the ball velocity xd"
    }
}

/// `viscous_beam`.
pub struct ViscousBeam;

impl EffectDef for ViscousBeam {
    fn kind(&self) -> &'static str {
        "viscous_beam"
    }
    fn params(&self) -> &'static [Param] {
        const P: &[Param] = &[Param::required(
            "b",
            "N m s",
            "viscous coefficient of the beam drive",
            ParamRange::NonNegative,
        )];
        P
    }
    fn meaning(&self) -> &'static str {
        "T_beam += b ad"
    }
    fn applies_to(&self, plant: &PlantModel) -> Result<(), String> {
        super::friction::needs_beam(self.kind(), plant)
    }
    fn resolve(&self, v: &Values, e: &mut Effects) -> Result<(), ScenarioError> {
        e.viscous_beam = v.get("b");
        Ok(())
    }
    fn fit_ranges(&self, ctx: &FitContext) -> Option<Vec<FitParam>> {
        let j = super::friction::fit_beam_scales(ctx)?.0;
        Some(vec![FitParam::new(
            "b",
            0.0,
            100.0 * j,
            0.1 * j,
            super::logspace(1e-3 * j, 10.0 * j, 7),
            0.0,
        )])
    }
    fn acts_through(&self) -> &'static str {
        "the beam rate ad"
    }
}

/// `angle_offset`.
pub struct AngleOffset;

impl EffectDef for AngleOffset {
    fn kind(&self) -> &'static str {
        "angle_offset"
    }
    fn params(&self) -> &'static [Param] {
        const P: &[Param] = &[Param::required(
            "alpha0",
            "rad",
            "tilt of the track at sensor zero",
            ParamRange::Finite,
        )];
        P
    }
    fn meaning(&self) -> &'static str {
        "the ball sees theta + alpha0 (beam not level at sensor zero)"
    }
    fn resolve(&self, v: &Values, e: &mut Effects) -> Result<(), ScenarioError> {
        e.angle_offset = v.get("alpha0");
        Ok(())
    }
    fn fit_ranges(&self, _ctx: &FitContext) -> Option<Vec<FitParam>> {
        Some(vec![FitParam::new(
            "alpha0",
            -0.1,
            0.1,
            1e-3,
            vec![-0.02, -0.01, -0.005, -0.002, 0.002, 0.005, 0.01, 0.02],
            NEUTRAL_OFFSET,
        )])
    }
    fn acts_through(&self) -> &'static str {
        "a constant tilt of the track"
    }
}

/// `rolling_inertia`.
pub struct RollingInertia;

impl EffectDef for RollingInertia {
    fn kind(&self) -> &'static str {
        "rolling_inertia"
    }
    fn params(&self) -> &'static [Param] {
        const P: &[Param] = &[Param::required(
            "ratio",
            "",
            "multiplier of the ball's rotational inertia",
            ParamRange::Positive,
        )];
        P
    }
    fn meaning(&self) -> &'static str {
        "multiplies the ball's rotational inertia Ib/r^2 (a ball on rails rolls on a smaller radius)"
    }
    fn applies_to(&self, plant: &PlantModel) -> Result<(), String> {
        match plant {
            PlantModel::Hauser(_) => Err(not_for(
                self.kind(),
                "hauser",
                "the scaled model has the ball's inertia folded into its time scale",
            )),
            _ => Ok(()),
        }
    }
    fn resolve(&self, v: &Values, e: &mut Effects) -> Result<(), ScenarioError> {
        e.rolling_inertia = v.get("ratio");
        Ok(())
    }
    fn fit_ranges(&self, _ctx: &FitContext) -> Option<Vec<FitParam>> {
        Some(vec![FitParam::new(
            "ratio",
            0.01,
            20.0,
            1.0,
            vec![0.25, 0.5, 0.75, 1.5, 2.0, 3.0, 5.0],
            NEUTRAL_ROLLING_RATIO,
        )
        .plausible(
            0.5,
            5.0,
            "a ball rolling on a track or on rails (a solid ball on a flat track is 1, a hollow one 5/3, a solid one on rails 1.8 radii apart about 5)",
        )])
    }
    fn acts_through(&self) -> &'static str {
        "the ball acceleration per unit angle"
    }
}
