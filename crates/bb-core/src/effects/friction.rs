//! Dry friction with sticking: `coulomb_ball` (`f`, N, on the ball) and `coulomb_beam` (`tc`,
//! N m, in the beam drive). One stick-slip law serves both: modes Stuck / Slip+ / Slip-,
//! sliding friction `-limit sign(v)`, a stop when the velocity crosses zero, break-away when
//! the driving force leaves `[-limit, limit]`. The rig supplies the velocity and the driving
//! force (without the dry friction) of its ball or beam.

use super::{not_for, EffectDef, Effects, FitContext, FitParam, Param, ParamRange, Values};
use crate::error::ScenarioError;
use crate::integrate::Real;
use crate::plant::PlantModel;

/// Mode of a dry friction.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Friction {
    /// Sliding with positive velocity (friction opposes: -f).
    SlipPlus,
    /// Sliding with negative velocity.
    SlipMinus,
    /// Stuck: velocity held at zero while the driving force is below the threshold.
    Stuck,
    /// The rig has no such friction.
    Absent,
}

/// What an instantaneous transition of a stick-slip did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrictionChange {
    /// The velocity crossed zero: set to zero, then stuck or sliding as the force says.
    Stop,
    /// Stuck at zero velocity.
    Stick,
    /// Broke away or slides the other way.
    Break,
}

impl FrictionChange {
    /// The event name among `[stop, stick, break]` names of one body.
    #[inline]
    pub fn name(self, names: [&'static str; 3]) -> &'static str {
        match self {
            FrictionChange::Stop => names[0],
            FrictionChange::Stick => names[1],
            FrictionChange::Break => names[2],
        }
    }
}

/// The zero-crossing functions of a stick-slip friction.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StickGuard {
    /// Sliding: the velocity crosses zero.
    Stop,
    /// Stuck: the driving force rises through +limit.
    BreakPlus,
    /// Stuck: the driving force falls through -limit.
    BreakMinus,
}

impl Friction {
    /// Sign of the sliding velocity (0 stuck or absent).
    #[inline]
    pub fn sign(self) -> f64 {
        match self {
            Friction::SlipPlus => 1.0,
            Friction::SlipMinus => -1.0,
            Friction::Stuck | Friction::Absent => 0.0,
        }
    }

    /// Mode at the start of a run: sliding with the sign of the velocity, stuck at rest.
    #[inline]
    pub fn initial(v: f64) -> Friction {
        if v > 0.0 {
            Friction::SlipPlus
        } else if v < 0.0 {
            Friction::SlipMinus
        } else {
            Friction::Stuck
        }
    }

    /// Mode after a stop (velocity set to zero) with driving force `drive`.
    #[inline]
    pub fn after_stop(drive: f64, limit: f64) -> Friction {
        if drive > limit {
            Friction::SlipPlus
        } else if drive < -limit {
            Friction::SlipMinus
        } else {
            Friction::Stuck
        }
    }

    /// Whether a sliding mode's velocity `v` has the opposite sign: the velocity passed
    /// through zero at a crossing that another guard located first (a band's release is the
    /// same zero of the beam rate). The velocity is continuous, so this is a stop, not a
    /// reversal: the caller sets the velocity to zero and decides with [`Friction::after_stop`].
    #[inline]
    pub fn crossed(self, v: f64) -> bool {
        match self {
            Friction::SlipPlus => v < 0.0,
            Friction::SlipMinus => v > 0.0,
            Friction::Stuck | Friction::Absent => false,
        }
    }

    /// The instantaneous transition of a stick-slip at velocity `v` with driving force
    /// `drive(v)` (a function of the velocity, which a stop sets to zero): the new mode, the
    /// new velocity and what happened. A crossed velocity (see [`Friction::crossed`]) is a
    /// stop; otherwise [`Friction::next`] decides.
    #[inline]
    pub fn refreshed(
        self,
        v: f64,
        drive: impl FnOnce(f64) -> f64,
        limit: f64,
    ) -> (Friction, f64, Option<FrictionChange>) {
        if self.crossed(v) {
            return (
                Friction::after_stop(drive(0.0), limit),
                0.0,
                Some(FrictionChange::Stop),
            );
        }
        let next = self.next(v, drive(v), limit);
        if next == self {
            (self, v, None)
        } else if next == Friction::Stuck {
            (next, v, Some(FrictionChange::Stick))
        } else {
            (next, v, Some(FrictionChange::Break))
        }
    }

    /// Mode consistent with velocity `v` and driving force `drive`. At zero velocity a
    /// sliding mode that the force still sustains is kept (the break-away event lands exactly
    /// on the threshold), otherwise the strict stick/slip test decides.
    #[inline]
    pub fn next(self, v: f64, drive: f64, limit: f64) -> Friction {
        if v > 0.0 {
            return if self == Friction::Stuck {
                Friction::Stuck
            } else {
                Friction::SlipPlus
            };
        }
        if v < 0.0 {
            return if self == Friction::Stuck {
                Friction::Stuck
            } else {
                Friction::SlipMinus
            };
        }
        match self {
            Friction::SlipPlus if drive >= limit => Friction::SlipPlus,
            Friction::SlipMinus if drive <= -limit => Friction::SlipMinus,
            _ if drive > limit => Friction::SlipPlus,
            _ if drive < -limit => Friction::SlipMinus,
            _ => Friction::Stuck,
        }
    }

    /// Acceleration of a body of inertia `inertia` under `drive` (without the friction).
    #[inline]
    pub fn acceleration(self, drive: f64, limit: f64, inertia: f64) -> f64 {
        match self {
            Friction::Stuck => 0.0,
            s => (drive - limit * s.sign()) / inertia,
        }
    }

    /// The guards of this mode.
    #[inline]
    pub fn guards(self, push: &mut impl FnMut(StickGuard)) {
        match self {
            Friction::Stuck => {
                push(StickGuard::BreakPlus);
                push(StickGuard::BreakMinus);
            }
            _ => push(StickGuard::Stop),
        }
    }

    /// Direction of guard `g` in this mode.
    #[inline]
    pub fn direction(self, g: StickGuard) -> i8 {
        match g {
            StickGuard::Stop => match self {
                Friction::SlipPlus => -1,
                _ => 1,
            },
            StickGuard::BreakPlus => 1,
            StickGuard::BreakMinus => -1,
        }
    }
}

impl StickGuard {
    /// Value of the guard from the velocity, or the driving force and the limit.
    #[inline]
    pub fn value<T: Real>(self, v: T, drive: impl FnOnce() -> T, limit: f64) -> T {
        match self {
            StickGuard::Stop => v,
            StickGuard::BreakPlus => drive() - limit,
            StickGuard::BreakMinus => drive() + limit,
        }
    }

    /// Suffix of the event name.
    pub fn suffix(self) -> &'static str {
        match self {
            StickGuard::Stop => "stop",
            StickGuard::BreakPlus => "break_plus",
            StickGuard::BreakMinus => "break_minus",
        }
    }
}

/// `Err` unless a force effect can act on `plant`: `beam_angle` needs the ball mass.
pub(crate) fn needs_ball_mass(kind: &str, plant: &PlantModel) -> Result<(), String> {
    match plant {
        PlantModel::BeamAngle(p) if p.m.is_none() => Err(format!(
            "\"{kind}\" is a force and needs the ball mass: set plant.m for model \"beam_angle\""
        )),
        _ => Ok(()),
    }
}

/// `Err` unless the plant has a beam equation.
pub(crate) fn needs_beam(kind: &str, plant: &PlantModel) -> Result<(), String> {
    match plant {
        PlantModel::BeamAngle(_) => Err(not_for(kind, "beam_angle", "the beam angle is the input")),
        _ => Ok(()),
    }
}

/// Beam inertia and largest drive torque of the log, for the beam effects' fit ranges;
/// `None` when the plant has no beam equation.
pub(crate) fn fit_beam_scales(ctx: &FitContext) -> Option<(f64, f64)> {
    let (j, gain) = ctx.plant.beam_inertia_and_gain()?;
    Some((j, (gain * ctx.umax).abs()))
}

/// `coulomb_ball`.
pub struct CoulombBall;

impl EffectDef for CoulombBall {
    fn kind(&self) -> &'static str {
        "coulomb_ball"
    }
    fn params(&self) -> &'static [Param] {
        const P: &[Param] = &[Param::required(
            "f",
            "N",
            "dry friction force on the ball",
            ParamRange::NonNegative,
        )];
        P
    }
    fn meaning(&self) -> &'static str {
        "dry friction on the ball: F_ball += f sign(xd), with sticking"
    }
    fn applies_to(&self, plant: &PlantModel) -> Result<(), String> {
        needs_ball_mass(self.kind(), plant)
    }
    fn resolve(&self, v: &Values, e: &mut Effects) -> Result<(), ScenarioError> {
        e.coulomb_ball = Some(v.get("f"));
        Ok(())
    }
    fn fit_ranges(&self, ctx: &FitContext) -> Option<Vec<FitParam>> {
        let (m, g) = ctx.ball_weight();
        Some(vec![FitParam::new(
            "f",
            0.0,
            m * g,
            1e-2 * m * g,
            super::logspace(1e-4 * m * g, 0.05 * m * g, 6),
            0.0,
        )])
    }
    fn acts_through(&self) -> &'static str {
        "the sign of the ball velocity"
    }
}

/// `coulomb_beam`.
pub struct CoulombBeam;

impl EffectDef for CoulombBeam {
    fn kind(&self) -> &'static str {
        "coulomb_beam"
    }
    fn params(&self) -> &'static [Param] {
        const P: &[Param] = &[Param::required(
            "tc",
            "N m",
            "dry friction torque of the beam drive",
            ParamRange::NonNegative,
        )];
        P
    }
    fn meaning(&self) -> &'static str {
        "dry friction in the beam drive, stick-slip: the beam sticks while the net torque is below tc"
    }
    fn applies_to(&self, plant: &PlantModel) -> Result<(), String> {
        needs_beam(self.kind(), plant)
    }
    fn resolve(&self, v: &Values, e: &mut Effects) -> Result<(), ScenarioError> {
        e.coulomb_beam = Some(v.get("tc"));
        Ok(())
    }
    fn fit_ranges(&self, ctx: &FitContext) -> Option<Vec<FitParam>> {
        let (_, tmax) = fit_beam_scales(ctx)?;
        Some(vec![FitParam::new(
            "tc",
            0.0,
            2.0 * tmax,
            1e-2 * tmax,
            super::logspace(1e-3 * tmax, 0.5 * tmax, 6),
            0.0,
        )])
    }
    fn acts_through(&self) -> &'static str {
        "the sign of the beam rate"
    }
}
