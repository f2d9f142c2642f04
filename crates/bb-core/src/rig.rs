//! The hybrid rig: a plant family plus the effects of the catalogue (FORMATS.md section 2).
//!
//! Memory effects are genuine hybrid modes. The backlash band, the deadzone region Omega of
//! He Zhen eqs. 6-9 and the two dry frictions each hold a discrete mode; every mode exposes
//! zero-crossing functions (guards) that end it, and [`Rig::on_guard`] gives the next mode
//! and the reset of the continuous state. The integrators locate the crossings on their
//! dense output, so there is no clamp applied after a step.
//!
//! Input path: controller output -> `input_delay` (exact: the held value switches at
//! `k Ts + delay`) -> `saturation` -> `actuator_lag` (one extra state) -> plant.

use crate::error::IntegrationError;
use crate::integrate::{Guards, OdeSystem, State, NG_MAX};
use crate::plant::{Equations, HauserEquations, PlantModel, YuEquations};
use nalgebra::DMatrix;

/// The band between the beam angle alpha and the angle theta the ball sees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Band {
    /// Play operator of half-width `a1` (rad).
    Backlash {
        /// Half-width of the play (rad).
        a1: f64,
    },
    /// He Zhen eqs. 6-9: backlash outside Omega = {|ad| < dalphadot, |alpha| < a2 + dalpha},
    /// deadzone of half-width `a2` inside.
    BacklashDeadzone {
        /// Half-width of the play (rad).
        a1: f64,
        /// Half-width of the deadzone (rad).
        a2: f64,
        /// Margin of Omega in alpha (rad).
        dalpha: f64,
        /// Bound of Omega in alpha rate (rad/s).
        dalphadot: f64,
    },
}

impl Band {
    /// Half-width of the play.
    pub fn a1(&self) -> f64 {
        match *self {
            Band::Backlash { a1 } | Band::BacklashDeadzone { a1, .. } => a1,
        }
    }
}

/// Deadzone of half-width `a2`.
#[inline]
pub fn deadzone(alpha: f64, a2: f64) -> f64 {
    if alpha > a2 {
        alpha - a2
    } else if alpha < -a2 {
        alpha + a2
    } else {
        0.0
    }
}

/// Resolved effects of a rig. Absent effects hold their neutral value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Effects {
    /// `viscous_ball.c` in N s/m (0 when absent).
    pub viscous_ball: f64,
    /// `coulomb_ball.f` in N.
    pub coulomb_ball: Option<f64>,
    /// `viscous_beam.b` in N m s (0 when absent).
    pub viscous_beam: f64,
    /// `coulomb_beam.tc` in N m.
    pub coulomb_beam: Option<f64>,
    /// `angle_offset.alpha0` in rad (0 when absent).
    pub angle_offset: f64,
    /// `rolling_inertia.ratio` (1 when absent).
    pub rolling_inertia: f64,
    /// `backlash` or `backlash_deadzone`.
    pub band: Option<Band>,
    /// `input_delay.delay` in s (0 when absent).
    pub input_delay: f64,
    /// `actuator_lag.tau` in s.
    pub actuator_lag: Option<f64>,
    /// `saturation.limit` in input units.
    pub saturation: Option<f64>,
    /// `ball_sensor.offset` in m (0 when absent).
    pub ball_sensor_offset: f64,
    /// `ball_sensor.scale` (1 when absent).
    pub ball_sensor_scale: f64,
    /// `angle_sensor.scale` (1 when absent).
    pub angle_sensor_scale: f64,
}

impl Default for Effects {
    fn default() -> Self {
        Effects {
            viscous_ball: 0.0,
            coulomb_ball: None,
            viscous_beam: 0.0,
            coulomb_beam: None,
            angle_offset: 0.0,
            rolling_inertia: 1.0,
            band: None,
            input_delay: 0.0,
            actuator_lag: None,
            saturation: None,
            ball_sensor_offset: 0.0,
            ball_sensor_scale: 1.0,
            angle_sensor_scale: 1.0,
        }
    }
}

/// Mode of the band.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BandMode {
    /// theta held at the memory value (inside the play).
    Hold,
    /// theta = alpha - a1 (alpha pushing the upper edge).
    ContactPlus,
    /// theta = alpha + a1 (alpha pushing the lower edge).
    ContactMinus,
    /// Inside Omega: theta = deadzone(alpha, a2).
    Omega,
}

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

impl Friction {
    fn sign(self) -> f64 {
        match self {
            Friction::SlipPlus => 1.0,
            Friction::SlipMinus => -1.0,
            Friction::Stuck | Friction::Absent => 0.0,
        }
    }
}

/// Discrete state of the rig.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Modes {
    /// Band mode.
    pub band: BandMode,
    /// Band memory: the held theta in `Hold` (rad).
    pub memory: f64,
    /// Beam dry-friction mode (`coulomb_beam`).
    pub beam: Friction,
    /// Ball dry-friction mode (`coulomb_ball`).
    pub ball: Friction,
}

impl Modes {
    /// Compact code: bits 0-1 band (0 hold, 1 contact+, 2 contact-, 3 Omega), bit 2 beam
    /// stuck, bit 3 ball stuck.
    pub fn code(&self) -> u8 {
        let b = match self.band {
            BandMode::Hold => 0,
            BandMode::ContactPlus => 1,
            BandMode::ContactMinus => 2,
            BandMode::Omega => 3,
        };
        b | (u8::from(self.beam == Friction::Stuck) << 2)
            | (u8::from(self.ball == Friction::Stuck) << 3)
    }
}

/// The zero-crossing functions a mode can expose.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GuardKind {
    /// Hold: alpha reaches memory + a1 rising.
    BandContactPlus,
    /// Hold: alpha reaches memory - a1 falling.
    BandContactMinus,
    /// Contact+: alpha rate falls through zero.
    BandReleasePlus,
    /// Contact-: alpha rate rises through zero.
    BandReleaseMinus,
    /// Outside Omega: max(|ad| - dalphadot, |alpha| - a2 - dalpha) falls through zero.
    OmegaEntry,
    /// Inside Omega: the same function rises through zero.
    OmegaExit,
    /// Inside Omega: alpha crosses +a2 (kink of the deadzone; no mode change).
    DeadzoneKinkUpper,
    /// Inside Omega: alpha crosses -a2.
    DeadzoneKinkLower,
    /// Beam sliding: rate crosses zero.
    BeamStop,
    /// Beam stuck: driving torque rises through +tc.
    BeamBreakPlus,
    /// Beam stuck: driving torque falls through -tc.
    BeamBreakMinus,
    /// Ball sliding: rate crosses zero.
    BallStop,
    /// Ball stuck: driving force rises through +f.
    BallBreakPlus,
    /// Ball stuck: driving force falls through -f.
    BallBreakMinus,
    /// |x| reaches the end of the beam (terminal).
    BeamEnd,
    /// The state leaves the domain of the controller's law (terminal; evaluated by the drive).
    ControllerDomain,
}

impl GuardKind {
    /// Name used in event records and error messages.
    pub fn name(self) -> &'static str {
        match self {
            GuardKind::BandContactPlus => "band.contact_plus",
            GuardKind::BandContactMinus => "band.contact_minus",
            GuardKind::BandReleasePlus => "band.release_plus",
            GuardKind::BandReleaseMinus => "band.release_minus",
            GuardKind::OmegaEntry => "band.omega_entry",
            GuardKind::OmegaExit => "band.omega_exit",
            GuardKind::DeadzoneKinkUpper => "band.deadzone_kink_upper",
            GuardKind::DeadzoneKinkLower => "band.deadzone_kink_lower",
            GuardKind::BeamStop => "coulomb_beam.stop",
            GuardKind::BeamBreakPlus => "coulomb_beam.break_plus",
            GuardKind::BeamBreakMinus => "coulomb_beam.break_minus",
            GuardKind::BallStop => "coulomb_ball.stop",
            GuardKind::BallBreakPlus => "coulomb_ball.break_plus",
            GuardKind::BallBreakMinus => "coulomb_ball.break_minus",
            GuardKind::BeamEnd => "plant.x_limit",
            GuardKind::ControllerDomain => "controller.domain",
        }
    }
}

/// A plant with its effects.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rig {
    /// The rigid-body plant.
    pub plant: PlantModel,
    /// The effects acting on it.
    pub effects: Effects,
}

/// Quantities shared by the right-hand side and the guards at one state.
struct Kinematics {
    /// Applied input at the plant (after saturation and lag).
    u_app: f64,
    /// Rate of the lag state (0 without lag).
    lag_rate: f64,
    alpha: f64,
    ad: f64,
}

impl Rig {
    /// Linear model at the origin with the smooth effects folded in (viscous frictions,
    /// rolling inertia, an actuator lag as an extra state), `xdot = A x + B u`, `y = C x + D u`
    /// with y the measured positions through the sensor scales. Memory effects (bands, dry
    /// friction), delays and saturation have no linear part and are left out.
    pub fn linearize(&self) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        let np = self.plant.nx();
        let n = self.nx();
        let (a0, b0) = self.plant.linear_model(self.effects.rolling_inertia);
        let mut a = DMatrix::zeros(n, n);
        a.view_mut((0, 0), (np, np)).copy_from(&a0);
        match self.plant {
            PlantModel::He2007(p) => {
                let mb = p.m + self.effects.rolling_inertia * p.ib / (p.r * p.r);
                a[(1, 1)] -= self.effects.viscous_ball / mb;
                a[(3, 3)] -= self.effects.viscous_beam / p.j;
            }
            PlantModel::BeamAngle(p) => {
                let m = p.m.unwrap_or(1.0);
                a[(1, 1)] -= self.effects.viscous_ball
                    / (m * (1.0 + self.effects.rolling_inertia * p.inertia_ratio));
            }
            PlantModel::Hauser(p) => {
                a[(1, 1)] -= self.effects.viscous_ball;
                a[(3, 3)] -= self.effects.viscous_beam / (p.l * p.l);
            }
            PlantModel::Yu2009(p) => {
                a[(1, 1)] -=
                    self.effects.viscous_ball / (p.m * p.k4_rolling(self.effects.rolling_inertia));
                a[(3, 3)] -= self.effects.viscous_beam / p.k1;
            }
        }
        let mut b = DMatrix::zeros(n, 1);
        match (self.effects.actuator_lag, self.lag_index()) {
            (Some(tau), Some(i)) => {
                // The plant is driven by the lag state; the lag by the input.
                for r in 0..np {
                    a[(r, i)] = b0[(r, 0)];
                }
                a[(i, i)] = -1.0 / tau;
                b[(i, 0)] = 1.0 / tau;
            }
            _ => b.view_mut((0, 0), (np, 1)).copy_from(&b0),
        }
        let pairs = self.plant.position_velocity_pairs();
        let mut c = DMatrix::zeros(pairs.len(), n);
        for (row, &(pi, _)) in pairs.iter().enumerate() {
            c[(row, pi)] = if row == 0 {
                self.effects.ball_sensor_scale
            } else {
                self.effects.angle_sensor_scale
            };
        }
        let d = DMatrix::zeros(pairs.len(), 1);
        (a, b, c, d)
    }

    /// Number of continuous states: the plant's plus the actuator-lag state.
    pub fn nx(&self) -> usize {
        self.plant.nx() + usize::from(self.effects.actuator_lag.is_some())
    }

    /// Index of the actuator-lag state, if any.
    pub fn lag_index(&self) -> Option<usize> {
        self.effects.actuator_lag.map(|_| self.plant.nx())
    }

    /// Names of all continuous states.
    pub fn state_names(&self) -> Vec<&'static str> {
        let mut v = self.plant.state_names().to_vec();
        if self.effects.actuator_lag.is_some() {
            v.push("u_lag");
        }
        v
    }

    #[inline]
    fn kinematics(&self, x: &State, u_in: f64) -> Kinematics {
        let u_sat = match self.effects.saturation {
            Some(l) => u_in.clamp(-l, l),
            None => u_in,
        };
        let (u_app, lag_rate) = match (self.effects.actuator_lag, self.lag_index()) {
            (Some(tau), Some(i)) => (x[i], (u_sat - x[i]) / tau),
            _ => (u_sat, 0.0),
        };
        let (alpha, ad) = match self.plant {
            PlantModel::He2007(_) | PlantModel::Hauser(_) | PlantModel::Yu2009(_) => (x[2], x[3]),
            PlantModel::BeamAngle(_) => (u_app, lag_rate),
        };
        Kinematics {
            u_app,
            lag_rate,
            alpha,
            ad,
        }
    }

    /// Band output for a beam angle (without the angle offset).
    #[inline]
    fn band_output(&self, m: &Modes, alpha: f64) -> f64 {
        match self.effects.band {
            None => alpha,
            Some(band) => {
                let a1 = band.a1();
                match m.band {
                    BandMode::Hold => m.memory,
                    BandMode::ContactPlus => alpha - a1,
                    BandMode::ContactMinus => alpha + a1,
                    BandMode::Omega => match band {
                        Band::BacklashDeadzone { a2, .. } => deadzone(alpha, a2),
                        Band::Backlash { .. } => alpha,
                    },
                }
            }
        }
    }

    /// The angle the ball sees (rad): band output plus `angle_offset`.
    pub fn theta(&self, m: &Modes, x: &State, u_in: f64) -> f64 {
        let k = self.kinematics(x, u_in);
        self.band_output(m, k.alpha) + self.effects.angle_offset
    }

    /// Signed distance to Omega's boundary: negative strictly inside.
    #[inline]
    fn omega_function(&self, alpha: f64, ad: f64) -> Option<f64> {
        match self.effects.band {
            Some(Band::BacklashDeadzone {
                a2,
                dalpha,
                dalphadot,
                ..
            }) => Some((ad.abs() - dalphadot).max(alpha.abs() - (a2 + dalpha))),
            _ => None,
        }
    }

    /// Ball: (effective mass, driving force without dry friction).
    #[inline]
    fn ball_drive(&self, x: &State, theta: f64, ad: f64) -> (f64, f64) {
        let e = &self.effects;
        match self.plant {
            PlantModel::He2007(p) => {
                let mb = p.m + e.rolling_inertia * p.ib / (p.r * p.r);
                let grav = match p.equations {
                    Equations::Nonlinear => ball_gravity_nonlinear(p.m, p.g, x[0], ad, theta),
                    Equations::Linear => p.m * p.g * theta,
                };
                (mb, grav - e.viscous_ball * x[1])
            }
            PlantModel::BeamAngle(p) => {
                let m = p.m.unwrap_or(1.0);
                let mb = m * (1.0 + e.rolling_inertia * p.inertia_ratio);
                (mb, m * p.g * theta.sin() - e.viscous_ball * x[1])
            }
            PlantModel::Hauser(p) => ball_drive_hauser(&p, x, theta, ad, e.viscous_ball),
            PlantModel::Yu2009(p) => ball_drive_yu(&p, x, theta, ad, e),
        }
    }

    /// Beam (not `beam_angle`): (inertia, driving torque without dry friction).
    #[inline]
    fn beam_drive(&self, x: &State, u_app: f64) -> (f64, f64) {
        let visc = self.effects.viscous_beam * x[3];
        match self.plant {
            PlantModel::He2007(p) => match p.equations {
                Equations::Nonlinear => beam_drive_nonlinear(&p, x, u_app, visc),
                Equations::Linear => (p.j, p.b * u_app + p.m * p.g * x[0] - visc),
            },
            PlantModel::BeamAngle(_) => (1.0, 0.0),
            PlantModel::Hauser(p) => beam_drive_hauser(&p, x, u_app, visc),
            PlantModel::Yu2009(p) => beam_drive_yu(&p, x, u_app, visc),
        }
    }

    /// Whether the plant has a beam equation (every family but `beam_angle`).
    #[inline]
    fn has_beam(&self) -> bool {
        !matches!(self.plant, PlantModel::BeamAngle(_))
    }

    /// Right-hand side in mode `m` with the held input `u_in` (after the delay).
    #[inline]
    pub fn rhs(&self, m: &Modes, x: &State, u_in: f64) -> State {
        let k = self.kinematics(x, u_in);
        let theta = self.band_output(m, k.alpha) + self.effects.angle_offset;
        let mut dx = State::zeros();
        // Ball.
        let (mb, fdrive) = self.ball_drive(x, theta, k.ad);
        dx[0] = x[1];
        dx[1] = match (self.effects.coulomb_ball, m.ball) {
            (Some(_), Friction::Stuck) => 0.0,
            (Some(f), s) => (fdrive - f * s.sign()) / mb,
            (None, _) => fdrive / mb,
        };
        if self.has_beam() {
            if let (Some(_), Friction::Stuck) = (self.effects.coulomb_ball, m.ball) {
                dx[0] = 0.0;
            }
            let (jb, tdrive) = self.beam_drive(x, k.u_app);
            dx[2] = x[3];
            dx[3] = match (self.effects.coulomb_beam, m.beam) {
                (Some(_), Friction::Stuck) => {
                    dx[2] = 0.0;
                    0.0
                }
                (Some(tc), s) => (tdrive - tc * s.sign()) / jb,
                (None, _) => tdrive / jb,
            };
        } else if let (Some(_), Friction::Stuck) = (self.effects.coulomb_ball, m.ball) {
            dx[0] = 0.0;
        }
        if let Some(i) = self.lag_index() {
            dx[i] = k.lag_rate;
        }
        dx
    }

    /// The guards of mode `m`, in a fixed order.
    pub fn guard_kinds(&self, m: &Modes) -> ([GuardKind; NG_MAX], usize) {
        let mut g = [GuardKind::BeamEnd; NG_MAX];
        let mut n = 0;
        let mut push = |k: GuardKind| {
            g[n] = k;
            n += 1;
        };
        if let Some(band) = self.effects.band {
            match m.band {
                BandMode::Hold => {
                    push(GuardKind::BandContactPlus);
                    push(GuardKind::BandContactMinus);
                }
                BandMode::ContactPlus => push(GuardKind::BandReleasePlus),
                BandMode::ContactMinus => push(GuardKind::BandReleaseMinus),
                BandMode::Omega => {
                    push(GuardKind::OmegaExit);
                    push(GuardKind::DeadzoneKinkUpper);
                    push(GuardKind::DeadzoneKinkLower);
                }
            }
            if matches!(band, Band::BacklashDeadzone { .. }) && m.band != BandMode::Omega {
                push(GuardKind::OmegaEntry);
            }
        }
        if self.effects.coulomb_beam.is_some() && self.has_beam() {
            match m.beam {
                Friction::Stuck => {
                    push(GuardKind::BeamBreakPlus);
                    push(GuardKind::BeamBreakMinus);
                }
                _ => push(GuardKind::BeamStop),
            }
        }
        if self.effects.coulomb_ball.is_some() {
            match m.ball {
                Friction::Stuck => {
                    push(GuardKind::BallBreakPlus);
                    push(GuardKind::BallBreakMinus);
                }
                _ => push(GuardKind::BallStop),
            }
        }
        if self.plant.x_limit().is_finite() {
            push(GuardKind::BeamEnd);
        }
        (g, n)
    }

    /// Direction of a guard in mode `m`.
    pub fn direction(&self, kind: GuardKind, m: &Modes) -> i8 {
        match kind {
            GuardKind::BandContactPlus => 1,
            GuardKind::BandContactMinus => -1,
            GuardKind::BandReleasePlus => -1,
            GuardKind::BandReleaseMinus => 1,
            GuardKind::OmegaEntry => -1,
            GuardKind::OmegaExit => 1,
            GuardKind::DeadzoneKinkUpper | GuardKind::DeadzoneKinkLower => 0,
            GuardKind::BeamStop => match m.beam {
                Friction::SlipPlus => -1,
                _ => 1,
            },
            GuardKind::BallStop => match m.ball {
                Friction::SlipPlus => -1,
                _ => 1,
            },
            GuardKind::BeamBreakPlus | GuardKind::BallBreakPlus => 1,
            GuardKind::BeamBreakMinus | GuardKind::BallBreakMinus => -1,
            GuardKind::BeamEnd | GuardKind::ControllerDomain => 1,
        }
    }

    /// Value of one guard, from the kinematics of the state (computed once per state and
    /// shared by all the guards of a mode).
    #[inline]
    fn guard_value_k(&self, kind: GuardKind, m: &Modes, x: &State, k: &Kinematics) -> f64 {
        let a1 = self.effects.band.map_or(0.0, |b| b.a1());
        match kind {
            GuardKind::BandContactPlus => k.alpha - m.memory - a1,
            GuardKind::BandContactMinus => k.alpha - m.memory + a1,
            GuardKind::BandReleasePlus | GuardKind::BandReleaseMinus => k.ad,
            GuardKind::OmegaEntry | GuardKind::OmegaExit => {
                self.omega_function(k.alpha, k.ad).unwrap_or(1.0)
            }
            GuardKind::DeadzoneKinkUpper | GuardKind::DeadzoneKinkLower => {
                let a2 = match self.effects.band {
                    Some(Band::BacklashDeadzone { a2, .. }) => a2,
                    _ => 0.0,
                };
                if kind == GuardKind::DeadzoneKinkUpper {
                    k.alpha - a2
                } else {
                    k.alpha + a2
                }
            }
            GuardKind::BeamStop => x[3],
            GuardKind::BeamBreakPlus | GuardKind::BeamBreakMinus => {
                let tc = self.effects.coulomb_beam.unwrap_or(0.0);
                let (_, t) = self.beam_drive(x, k.u_app);
                if kind == GuardKind::BeamBreakPlus {
                    t - tc
                } else {
                    t + tc
                }
            }
            GuardKind::BallStop => x[1],
            GuardKind::BallBreakPlus | GuardKind::BallBreakMinus => {
                let f = self.effects.coulomb_ball.unwrap_or(0.0);
                let theta = self.band_output(m, k.alpha) + self.effects.angle_offset;
                let (_, fd) = self.ball_drive(x, theta, k.ad);
                if kind == GuardKind::BallBreakPlus {
                    fd - f
                } else {
                    fd + f
                }
            }
            GuardKind::BeamEnd => x[0].abs() - self.plant.x_limit(),
            // Evaluated by the drive (ModeSystem::guards).
            GuardKind::ControllerDomain => -1.0,
        }
    }

    /// Modes at the start of a run: theta centred in the play, frictions sliding with the
    /// sign of the velocity (or stuck at rest), then [`Rig::refresh`].
    pub fn initial_modes(&self, x: &State, u_in: f64) -> Modes {
        let k = self.kinematics(x, u_in);
        let fric = |v: f64| {
            if v > 0.0 {
                Friction::SlipPlus
            } else if v < 0.0 {
                Friction::SlipMinus
            } else {
                Friction::Stuck
            }
        };
        let beam = match self.effects.coulomb_beam {
            Some(_) if self.has_beam() => fric(x[3]),
            _ => Friction::Absent,
        };
        let ball = match self.effects.coulomb_ball {
            Some(_) => fric(x[1]),
            None => Friction::Absent,
        };
        let m = Modes {
            band: BandMode::Hold,
            memory: k.alpha,
            beam,
            ball,
        };
        let mut x2 = *x;
        let mut m2 = m;
        let mut sink = |_: &'static str, _: Modes, _: Modes| {};
        self.refresh(&mut m2, &mut x2, u_in, &mut sink);
        m2
    }

    /// Apply the instantaneous transitions whose condition already holds at `(x, u_in)`:
    /// a stuck friction whose threshold is exceeded breaks away, the band follows a jump of
    /// its input, Omega is entered or left. Called at every sample instant (the input has
    /// changed) and after every event (theta may have jumped). `record(name, from, to)` is
    /// called for every transition.
    pub fn refresh<F: FnMut(&'static str, Modes, Modes)>(
        &self,
        m: &mut Modes,
        x: &mut State,
        u_in: f64,
        record: &mut F,
    ) {
        for _ in 0..8 {
            let before = *m;
            let mut name = "";
            let k = self.kinematics(x, u_in);
            // Band.
            if let Some(band) = self.effects.band {
                let a1 = band.a1();
                let inside = self.omega_function(k.alpha, k.ad).is_some_and(|g| g < 0.0);
                match m.band {
                    BandMode::Omega if !inside => {
                        if let Band::BacklashDeadzone { a2, .. } = band {
                            m.memory = deadzone(k.alpha, a2);
                        }
                        m.band = BandMode::Hold;
                        name = "band.omega_exit";
                    }
                    BandMode::Omega => {}
                    _ if inside => {
                        m.band = BandMode::Omega;
                        name = "band.omega_entry";
                    }
                    BandMode::Hold => {
                        if k.alpha > m.memory + a1 || (k.alpha == m.memory + a1 && k.ad > 0.0) {
                            m.memory = k.alpha - a1;
                            if k.ad > 0.0 {
                                m.band = BandMode::ContactPlus;
                            }
                            name = "band.contact_plus";
                        } else if k.alpha < m.memory - a1
                            || (k.alpha == m.memory - a1 && k.ad < 0.0)
                        {
                            m.memory = k.alpha + a1;
                            if k.ad < 0.0 {
                                m.band = BandMode::ContactMinus;
                            }
                            name = "band.contact_minus";
                        }
                    }
                    BandMode::ContactPlus if k.ad <= 0.0 => {
                        m.memory = k.alpha - a1;
                        m.band = BandMode::Hold;
                        name = "band.release_plus";
                    }
                    BandMode::ContactMinus if k.ad >= 0.0 => {
                        m.memory = k.alpha + a1;
                        m.band = BandMode::Hold;
                        name = "band.release_minus";
                    }
                    _ => {}
                }
            }
            // Beam friction.
            if let (Some(tc), true) = (self.effects.coulomb_beam, self.has_beam()) {
                let (_, t) = self.beam_drive(x, k.u_app);
                let next = friction_next(m.beam, x[3], t, tc);
                if next != m.beam {
                    m.beam = next;
                    name = if next == Friction::Stuck {
                        "coulomb_beam.stick"
                    } else {
                        "coulomb_beam.break"
                    };
                }
            }
            // Ball friction.
            if let Some(f) = self.effects.coulomb_ball {
                let theta = self.band_output(m, k.alpha) + self.effects.angle_offset;
                let (_, fd) = self.ball_drive(x, theta, k.ad);
                let next = friction_next(m.ball, x[1], fd, f);
                if next != m.ball {
                    m.ball = next;
                    name = if next == Friction::Stuck {
                        "coulomb_ball.stick"
                    } else {
                        "coulomb_ball.break"
                    };
                }
            }
            if *m == before {
                return;
            }
            record(name, before, *m);
        }
    }

    /// Transition at a located crossing of guard `kind`: the new mode and the state reset.
    /// The caller runs [`Rig::refresh`] afterwards for the consequences (theta jumped, ...).
    pub fn on_guard(
        &self,
        kind: GuardKind,
        t: f64,
        m: &mut Modes,
        x: &mut State,
        u_in: f64,
    ) -> Result<(), IntegrationError> {
        let k = self.kinematics(x, u_in);
        let a1 = self.effects.band.map_or(0.0, |b| b.a1());
        match kind {
            GuardKind::BandContactPlus => {
                m.band = BandMode::ContactPlus;
            }
            GuardKind::BandContactMinus => {
                m.band = BandMode::ContactMinus;
            }
            GuardKind::BandReleasePlus => {
                m.memory = k.alpha - a1;
                m.band = BandMode::Hold;
            }
            GuardKind::BandReleaseMinus => {
                m.memory = k.alpha + a1;
                m.band = BandMode::Hold;
            }
            GuardKind::OmegaEntry => {
                m.band = BandMode::Omega;
            }
            GuardKind::OmegaExit => {
                if let Some(Band::BacklashDeadzone { a2, .. }) = self.effects.band {
                    m.memory = deadzone(k.alpha, a2);
                }
                m.band = BandMode::Hold;
            }
            GuardKind::DeadzoneKinkUpper | GuardKind::DeadzoneKinkLower => {}
            GuardKind::BeamStop => {
                x[3] = 0.0;
                let tc = self.effects.coulomb_beam.unwrap_or(0.0);
                let (_, tq) = self.beam_drive(x, k.u_app);
                m.beam = if tq > tc {
                    Friction::SlipPlus
                } else if tq < -tc {
                    Friction::SlipMinus
                } else {
                    Friction::Stuck
                };
            }
            GuardKind::BeamBreakPlus => m.beam = Friction::SlipPlus,
            GuardKind::BeamBreakMinus => m.beam = Friction::SlipMinus,
            GuardKind::BallStop => {
                x[1] = 0.0;
                let f = self.effects.coulomb_ball.unwrap_or(0.0);
                let theta = self.band_output(m, k.alpha) + self.effects.angle_offset;
                let (_, fd) = self.ball_drive(x, theta, k.ad);
                m.ball = if fd > f {
                    Friction::SlipPlus
                } else if fd < -f {
                    Friction::SlipMinus
                } else {
                    Friction::Stuck
                };
            }
            GuardKind::BallBreakPlus => m.ball = Friction::SlipPlus,
            GuardKind::BallBreakMinus => m.ball = Friction::SlipMinus,
            // The loop turns a domain crossing into the law's own error before this point.
            GuardKind::ControllerDomain => {}
            GuardKind::BeamEnd => {
                return Err(IntegrationError::BallLeftBeam {
                    t,
                    x: x[0],
                    limit: self.plant.x_limit(),
                })
            }
        }
        Ok(())
    }
}

// The trigonometric terms of the nonlinear equations live in functions of their own: inlined,
// LLVM hoists the (pure) sin/cos calls above the `equations` branch, so the linear model paid
// for them too (a tenth of a run's time).
#[inline(never)]
fn ball_gravity_nonlinear(m: f64, g: f64, x: f64, ad: f64, theta: f64) -> f64 {
    m * x * ad * ad + m * g * theta.sin()
}

#[inline(never)]
fn beam_drive_nonlinear(p: &crate::plant::He2007, x: &State, u_app: f64, visc: f64) -> (f64, f64) {
    (
        p.m * x[0] * x[0] + p.j,
        p.b * u_app - 2.0 * p.m * x[0] * x[1] * x[3] + p.m * p.g * x[0] * x[2].cos() - visc,
    )
}

#[inline(never)]
fn ball_drive_hauser(
    p: &crate::plant::Hauser,
    x: &State,
    theta: f64,
    ad: f64,
    c: f64,
) -> (f64, f64) {
    let cent = match p.equations {
        HauserEquations::Full => x[0] * ad * ad,
        HauserEquations::Approximate => 0.0,
    };
    (1.0, cent - p.g * theta.sin() - c * x[1])
}

#[inline(never)]
fn ball_drive_yu(
    p: &crate::plant::Yu2009,
    x: &State,
    theta: f64,
    ad: f64,
    e: &Effects,
) -> (f64, f64) {
    (
        p.m * p.k4_rolling(e.rolling_inertia),
        p.m * (x[0] * ad * ad - p.g * theta.sin()) - e.viscous_ball * x[1],
    )
}

#[inline(never)]
fn beam_drive_hauser(p: &crate::plant::Hauser, x: &State, u_app: f64, visc: f64) -> (f64, f64) {
    (
        p.l * p.l + x[0] * x[0],
        u_app - 2.0 * x[0] * x[1] * x[3] - p.g * x[0] * x[2].cos() - visc,
    )
}

#[inline(never)]
fn beam_drive_yu(p: &crate::plant::Yu2009, x: &State, u_app: f64, visc: f64) -> (f64, f64) {
    match p.equations {
        YuEquations::Full => (
            p.m * x[0] * x[0] + p.k1,
            p.k2 * u_app
                - p.k3 * x[3]
                - 2.0 * p.m * x[0] * x[1] * x[3]
                - p.gravity_torque(x[0], x[2])
                - visc,
        ),
        YuEquations::Simplified => (p.k1, p.k2 * u_app - p.k3 * x[3] - visc),
    }
}

/// Friction mode consistent with velocity `v` and driving force `drive` (threshold `limit`).
/// At zero velocity a sliding mode that the force still sustains is kept (the break-away
/// event lands exactly on the threshold), otherwise the strict stick/slip test decides.
fn friction_next(mode: Friction, v: f64, drive: f64, limit: f64) -> Friction {
    if v > 0.0 {
        return if mode == Friction::Stuck {
            Friction::Stuck
        } else {
            Friction::SlipPlus
        };
    }
    if v < 0.0 {
        return if mode == Friction::Stuck {
            Friction::Stuck
        } else {
            Friction::SlipMinus
        };
    }
    match mode {
        Friction::SlipPlus if drive >= limit => Friction::SlipPlus,
        Friction::SlipMinus if drive <= -limit => Friction::SlipMinus,
        _ if drive > limit => Friction::SlipPlus,
        _ if drive < -limit => Friction::SlipMinus,
        _ => Friction::Stuck,
    }
}

/// What drives the plant inside one integration segment: a held input (`f64`, the
/// sampled-data loop) or a law evaluated on the state ([`crate::laws::LawDrive`]).
pub trait Drive {
    /// Input at `(t, x)`.
    fn u(&self, t: f64, x: &State) -> f64;
    /// Whether [`Drive::domain`] is a guard.
    fn has_domain(&self) -> bool {
        false
    }
    /// Domain guard of a law (rising through zero leaves the domain).
    fn domain(&self, _x: &State) -> f64 {
        -1.0
    }
}

impl Drive for f64 {
    #[inline(always)]
    fn u(&self, _t: f64, _x: &State) -> f64 {
        *self
    }
}

impl Drive for crate::laws::LawDrive<'_> {
    #[inline]
    fn u(&self, t: f64, x: &State) -> f64 {
        crate::laws::LawDrive::u(self, t, x)
    }
    fn has_domain(&self) -> bool {
        self.law.has_domain()
    }
    #[inline]
    fn domain(&self, x: &State) -> f64 {
        self.law.domain(x)
    }
}

/// The rig frozen in one mode with one drive: what the integrator sees.
pub struct ModeSystem<'a, D: Drive = f64> {
    rig: &'a Rig,
    modes: Modes,
    drive: D,
    kinds: [GuardKind; NG_MAX],
    dirs: [i8; NG_MAX],
    ng: usize,
    /// Guards of the rig (the law's domain guard, if any, comes after them).
    ng_rig: usize,
}

impl<'a> ModeSystem<'a, f64> {
    /// Freeze `rig` in `modes` with the held input `u_in`.
    pub fn new(rig: &'a Rig, modes: Modes, u_in: f64) -> Self {
        ModeSystem::with_drive(rig, modes, u_in)
    }
}

impl<'a, D: Drive> ModeSystem<'a, D> {
    /// Freeze `rig` in `modes` with `drive`.
    pub fn with_drive(rig: &'a Rig, modes: Modes, drive: D) -> Self {
        let (mut kinds, ng_rig) = rig.guard_kinds(&modes);
        let mut dirs = [0i8; NG_MAX];
        for i in 0..ng_rig {
            dirs[i] = rig.direction(kinds[i], &modes);
        }
        let mut ng = ng_rig;
        if drive.has_domain() {
            kinds[ng] = GuardKind::ControllerDomain;
            dirs[ng] = 1;
            ng += 1;
        }
        ModeSystem {
            rig,
            modes,
            drive,
            kinds,
            dirs,
            ng,
            ng_rig,
        }
    }

    /// Kind of guard `i`.
    pub fn kind(&self, i: usize) -> GuardKind {
        self.kinds[i]
    }
}

impl<D: Drive> OdeSystem for ModeSystem<'_, D> {
    fn dim(&self) -> usize {
        self.rig.nx()
    }
    #[inline]
    fn rhs(&self, t: f64, x: &State) -> State {
        self.rig.rhs(&self.modes, x, self.drive.u(t, x))
    }
    fn nguards(&self) -> usize {
        self.ng
    }
    #[inline]
    fn guards(&self, t: f64, x: &State, out: &mut Guards) {
        // The input (a whole law evaluation for a continuous controller) only when a rig
        // guard needs the kinematics.
        if self.ng_rig > 0 {
            let k = self.rig.kinematics(x, self.drive.u(t, x));
            for (o, kind) in out.iter_mut().zip(&self.kinds[..self.ng_rig]) {
                *o = self.rig.guard_value_k(*kind, &self.modes, x, &k);
            }
        }
        if self.ng > self.ng_rig {
            out[self.ng_rig] = self.drive.domain(x);
        }
    }
    fn direction(&self, i: usize) -> i8 {
        self.dirs[i]
    }
    fn guards_exclude_box(&self, lo: &State, hi: &State) -> bool {
        self.ng == self.ng_rig
            && self.kinds[..self.ng].iter().all(|&k| {
                self.rig
                    .guard_range(k, &self.modes, lo, hi)
                    .is_some_and(|(a, b)| a > 0.0 || b < 0.0)
            })
    }
}

/// Range of |v| for v in [lo, hi].
fn abs_range(lo: f64, hi: f64) -> (f64, f64) {
    if lo <= 0.0 && hi >= 0.0 {
        (0.0, (-lo).max(hi))
    } else {
        (lo.abs().min(hi.abs()), lo.abs().max(hi.abs()))
    }
}

impl Rig {
    /// Range of guard `kind` over the state box `[lo, hi]`, for the guards that are simple
    /// functions of the beam angle, the rates and the position (interval arithmetic); `None`
    /// where it is not computed (friction break-away torques, the beam-angle family).
    fn guard_range(
        &self,
        kind: GuardKind,
        m: &Modes,
        lo: &State,
        hi: &State,
    ) -> Option<(f64, f64)> {
        if matches!(self.plant, PlantModel::BeamAngle(_)) {
            return None;
        }
        let a1 = self.effects.band.map_or(0.0, |b| b.a1());
        let (al, ah, dl, dh) = (lo[2], hi[2], lo[3], hi[3]);
        Some(match kind {
            GuardKind::BandContactPlus => (al - m.memory - a1, ah - m.memory - a1),
            GuardKind::BandContactMinus => (al - m.memory + a1, ah - m.memory + a1),
            GuardKind::BandReleasePlus | GuardKind::BandReleaseMinus | GuardKind::BeamStop => {
                (dl, dh)
            }
            GuardKind::OmegaEntry | GuardKind::OmegaExit => match self.effects.band {
                Some(Band::BacklashDeadzone {
                    a2,
                    dalpha,
                    dalphadot,
                    ..
                }) => {
                    let (ra, rb) = abs_range(dl, dh);
                    let (sa, sb) = abs_range(al, ah);
                    let r = (ra - dalphadot, rb - dalphadot);
                    let s = (sa - (a2 + dalpha), sb - (a2 + dalpha));
                    (r.0.max(s.0), r.1.max(s.1))
                }
                _ => return None,
            },
            GuardKind::DeadzoneKinkUpper | GuardKind::DeadzoneKinkLower => {
                let a2 = match self.effects.band {
                    Some(Band::BacklashDeadzone { a2, .. }) => a2,
                    _ => return None,
                };
                if kind == GuardKind::DeadzoneKinkUpper {
                    (al - a2, ah - a2)
                } else {
                    (al + a2, ah + a2)
                }
            }
            GuardKind::BallStop => (lo[1], hi[1]),
            GuardKind::BeamEnd => {
                let (a, b) = abs_range(lo[0], hi[0]);
                (a - self.plant.x_limit(), b - self.plant.x_limit())
            }
            GuardKind::BeamBreakPlus
            | GuardKind::BeamBreakMinus
            | GuardKind::BallBreakPlus
            | GuardKind::BallBreakMinus
            | GuardKind::ControllerDomain => return None,
        })
    }
}
