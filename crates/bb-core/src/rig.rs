//! The hybrid rig: a plant family plus the effects of the catalogue (FORMATS.md section 2),
//! composed. The physics of each effect lives in [`crate::effects`]; this module puts them
//! together: the input path, the angle the ball sees, the ball's and the beam's equations
//! with their stick-slip frictions, and the guards of the current modes in a fixed order.
//!
//! Memory effects are genuine hybrid modes. The band ([`crate::effects::band`]) and the two
//! dry frictions ([`crate::effects::friction`]) each hold a discrete mode; every mode exposes
//! zero-crossing functions (guards) that end it, and [`Rig::on_guard`] gives the next mode
//! and the reset of the continuous state. The integrators locate the crossings on their
//! dense output, so there is no clamp applied after a step.
//!
//! Input path: controller output -> `input_delay` (exact: the held value switches at
//! `k Ts + delay`) -> `saturation` -> `actuator_lag` (one extra state) -> plant.

use crate::error::IntegrationError;
use crate::integrate::{Enclosure, Guards, OdeSystem, Real, State, StateOf, NG_MAX};
use crate::plant::{PlantModel, Role};
use nalgebra::DMatrix;

use crate::effects::band::abs_range;
pub use crate::effects::{deadzone, Band, BandGuard, BandMode, Effects, Friction, StickGuard};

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
    /// A guard of the band.
    Band(BandGuard),
    /// A guard of the beam's dry friction (`coulomb_beam`).
    Beam(StickGuard),
    /// A guard of the ball's dry friction (`coulomb_ball`).
    Ball(StickGuard),
    /// |x| reaches the end of the beam (terminal).
    BeamEnd,
    /// The state leaves the domain of the controller's law (terminal; evaluated by the drive).
    ControllerDomain,
}

impl GuardKind {
    /// Name used in event records and error messages.
    pub fn name(self) -> &'static str {
        match self {
            GuardKind::Band(g) => g.name(),
            GuardKind::Beam(StickGuard::Stop) => "coulomb_beam.stop",
            GuardKind::Beam(StickGuard::BreakPlus) => "coulomb_beam.break_plus",
            GuardKind::Beam(StickGuard::BreakMinus) => "coulomb_beam.break_minus",
            GuardKind::Ball(StickGuard::Stop) => "coulomb_ball.stop",
            GuardKind::Ball(StickGuard::BreakPlus) => "coulomb_ball.break_plus",
            GuardKind::Ball(StickGuard::BreakMinus) => "coulomb_ball.break_minus",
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

/// Quantities shared by the right-hand side and the guards at one state (numbers, or
/// enclosures along a step).
struct Kinematics<T = f64> {
    /// Applied input at the plant (after saturation and lag).
    u_app: T,
    /// Rate of the lag state (0 without lag).
    lag_rate: T,
    alpha: T,
    ad: T,
}

impl Rig {
    /// The plant's own linear model at the origin, `xdot = A x + B u` (the rolling inertia of
    /// the ball folded into its mass; no other effect).
    pub fn plant_linear_model(&self) -> (DMatrix<f64>, DMatrix<f64>) {
        self.plant.linear_model(self.effects.rolling_inertia)
    }

    /// Linear model at the origin with the smooth effects folded in (viscous frictions,
    /// rolling inertia, an actuator lag as an extra state), `xdot = A x + B u`, `y = C x + D u`
    /// with y the measured positions through the sensor scales. Memory effects (bands, dry
    /// friction), delays and saturation have no linear part and are left out.
    pub fn linearize(&self) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        let np = self.plant.nx();
        let n = self.nx();
        let (a0, b0) = self.plant_linear_model();
        let mut a = DMatrix::zeros(n, n);
        a.view_mut((0, 0), (np, np)).copy_from(&a0);
        self.plant.add_viscous(&self.effects, &mut a);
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
            let role = self.plant.role_of(pi).unwrap_or(Role::Ball);
            c[(row, pi)] = self.effects.sensor.gain(role).0;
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
    fn kinematics<T: Real>(&self, x: &StateOf<T>, u_in: f64) -> Kinematics<T> {
        let u_sat = crate::effects::input::saturate(&self.effects, u_in);
        let (u_app, lag_rate) = match (self.effects.actuator_lag, self.lag_index()) {
            (Some(tau), Some(i)) => (x[i], (T::cst(u_sat) - x[i]) / tau),
            _ => (T::cst(u_sat), T::cst(0.0)),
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

    /// The beam angle the band sees at `(x, u_in)`: the beam state, or (`beam_angle`) the
    /// applied input; with its rate.
    pub fn beam_angle(&self, x: &State, u_in: f64) -> (f64, f64) {
        let k = self.kinematics(x, u_in);
        (k.alpha, k.ad)
    }

    /// Band output for a beam angle (without the angle offset).
    #[inline]
    fn band_output<T: Real>(&self, m: &Modes, alpha: T) -> T {
        match &self.effects.band {
            None => alpha,
            Some(band) => band.theta(m.band, m.memory, alpha),
        }
    }

    /// The angle the ball sees (rad): band output plus `angle_offset`.
    pub fn theta(&self, m: &Modes, x: &State, u_in: f64) -> f64 {
        let k = self.kinematics(x, u_in);
        self.band_output(m, k.alpha) + self.effects.angle_offset
    }

    /// Ball: (effective mass, driving force without dry friction), effects outside the
    /// catalogue included.
    #[inline(always)]
    fn ball_drive<T: Real>(&self, x: &StateOf<T>, theta: T, ad: T) -> (f64, T) {
        let (mb, mut f) = self.plant.ball_drive(&self.effects, x, theta, ad);
        if self.effects.n_custom > 0 {
            f = f + T::opaque(x, |x| self.custom_ball_force(x));
        }
        if let Some(t) = &self.effects.terms {
            let alpha = if self.plant.nx() >= 4 { x[2] } else { theta };
            f = f + t.ball_force(x, theta, alpha, ad);
        }
        (mb, f)
    }

    /// Beam: (inertia, driving torque without dry friction), effects outside the catalogue
    /// included.
    #[inline(always)]
    fn beam_drive<T: Real>(&self, x: &StateOf<T>, u_app: T) -> (T, T) {
        let (j, mut t) = self.plant.beam_drive(&self.effects, x, u_app);
        if self.effects.n_custom > 0 {
            t = t + T::opaque(x, |x| self.custom_beam_torque(x));
        }
        if let Some(terms) = &self.effects.terms {
            t = t + terms.beam_torque(x);
        }
        (j, t)
    }

    // Effects outside the catalogue, out of the inlined right-hand side.
    #[cold]
    #[inline(never)]
    fn custom_ball_force(&self, x: &State) -> f64 {
        self.effects
            .customs()
            .map(|c| c.def.ball_force(c.values(), x))
            .sum()
    }

    #[cold]
    #[inline(never)]
    fn custom_beam_torque(&self, x: &State) -> f64 {
        self.effects
            .customs()
            .map(|c| c.def.beam_torque(c.values(), x))
            .sum()
    }

    /// The ball's driving force at `(x, u_in)` in modes `m`.
    #[inline]
    fn ball_force_k<T: Real>(&self, m: &Modes, x: &StateOf<T>, k: &Kinematics<T>) -> T {
        let theta = self.band_output(m, k.alpha) + self.effects.angle_offset;
        self.ball_drive(x, theta, k.ad).1
    }

    /// Right-hand side in mode `m` with the held input `u_in` (after the delay).
    #[inline]
    pub fn rhs(&self, m: &Modes, x: &State, u_in: f64) -> State {
        let k = self.kinematics(x, u_in);
        let theta = self.band_output(m, k.alpha) + self.effects.angle_offset;
        let mut dx = State::zeros();
        // Ball.
        let (mb, fdrive) = self.ball_drive(x, theta, k.ad);
        let ball_stuck = self.effects.coulomb_ball.is_some() && m.ball == Friction::Stuck;
        dx[0] = if ball_stuck { 0.0 } else { x[1] };
        dx[1] = match self.effects.coulomb_ball {
            Some(f) => m.ball.acceleration(fdrive, f, mb),
            None => fdrive / mb,
        };
        if self.plant.has_beam() {
            let (jb, tdrive) = self.beam_drive(x, k.u_app);
            let beam_stuck = self.effects.coulomb_beam.is_some() && m.beam == Friction::Stuck;
            dx[2] = if beam_stuck { 0.0 } else { x[3] };
            dx[3] = match self.effects.coulomb_beam {
                Some(tc) => m.beam.acceleration(tdrive, tc, jb),
                None => tdrive / jb,
            };
        }
        if let Some(i) = self.lag_index() {
            dx[i] = k.lag_rate;
        }
        dx
    }

    /// The guards of mode `m`, in a fixed order: band, beam friction, ball friction, beam end.
    pub fn guard_kinds(&self, m: &Modes) -> ([GuardKind; NG_MAX], usize) {
        let mut g = [GuardKind::BeamEnd; NG_MAX];
        let mut n = 0;
        let mut push = |k: GuardKind| {
            g[n] = k;
            n += 1;
        };
        if let Some(band) = self.effects.band {
            band.guards(m.band, &mut |b| push(GuardKind::Band(b)));
        }
        if self.effects.coulomb_beam.is_some() && self.plant.has_beam() {
            m.beam.guards(&mut |s| push(GuardKind::Beam(s)));
        }
        if self.effects.coulomb_ball.is_some() {
            m.ball.guards(&mut |s| push(GuardKind::Ball(s)));
        }
        if self.plant.x_limit().is_finite() {
            push(GuardKind::BeamEnd);
        }
        (g, n)
    }

    /// Direction of a guard in mode `m`.
    pub fn direction(&self, kind: GuardKind, m: &Modes) -> i8 {
        match kind {
            GuardKind::Band(b) => b.direction(),
            GuardKind::Beam(s) => m.beam.direction(s),
            GuardKind::Ball(s) => m.ball.direction(s),
            GuardKind::BeamEnd | GuardKind::ControllerDomain => 1,
        }
    }

    /// Value of one guard, from the kinematics of the state (computed once per state and
    /// shared by all the guards of a mode).
    #[inline(always)]
    fn guard_value_k<T: Real>(
        &self,
        kind: GuardKind,
        m: &Modes,
        x: &StateOf<T>,
        k: &Kinematics<T>,
    ) -> T {
        match kind {
            GuardKind::Band(b) => match &self.effects.band {
                Some(band) => band.guard_value(b, m.memory, k.alpha, k.ad),
                None => T::cst(1.0),
            },
            GuardKind::Beam(s) => s.value(
                x[3],
                || self.beam_drive(x, k.u_app).1,
                self.effects.coulomb_beam.unwrap_or(0.0),
            ),
            GuardKind::Ball(s) => s.value(
                x[1],
                || self.ball_force_k(m, x, k),
                self.effects.coulomb_ball.unwrap_or(0.0),
            ),
            GuardKind::BeamEnd => x[0].abs() - self.plant.x_limit(),
            // Evaluated by the drive (ModeSystem::guards).
            GuardKind::ControllerDomain => T::cst(-1.0),
        }
    }

    /// A rigorous enclosure of guard `kind` in modes `m` with the held input `u_in` over an
    /// interval of a step on which the state lies in `x` (see
    /// [`OdeSystem::guard_enclosure`]): the guard's own code in enclosure arithmetic. `None`
    /// for a law's domain and where the enclosure is unbounded (an effect outside the
    /// library, a division by a range containing zero).
    pub fn guard_enclosure(
        &self,
        kind: GuardKind,
        m: &Modes,
        x: &StateOf<Enclosure>,
        u_in: f64,
    ) -> Option<Enclosure> {
        if kind == GuardKind::ControllerDomain {
            return None;
        }
        let k = self.kinematics(x, u_in);
        self.guard_value_k(kind, m, x, &k).bounded()
    }

    /// Modes at the start of a run: theta centred in the play, frictions sliding with the
    /// sign of the velocity (or stuck at rest), then [`Rig::refresh`].
    pub fn initial_modes(&self, x: &State, u_in: f64) -> Modes {
        let k = self.kinematics(x, u_in);
        let beam = match self.effects.coulomb_beam {
            Some(_) if self.plant.has_beam() => Friction::initial(x[3]),
            _ => Friction::Absent,
        };
        let ball = match self.effects.coulomb_ball {
            Some(_) => Friction::initial(x[1]),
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
            if let Some(band) = self.effects.band {
                if let Some(n) = band.settle(&mut m.band, &mut m.memory, k.alpha, k.ad) {
                    name = n;
                }
            }
            // A velocity through zero at another guard's crossing (the band's release is the
            // same zero of the beam rate) is a stop: see `Friction::refreshed`.
            if let (Some(tc), true) = (self.effects.coulomb_beam, self.plant.has_beam()) {
                let drive = |v: f64| {
                    let mut y = *x;
                    y[3] = v;
                    self.beam_drive(&y, k.u_app).1
                };
                let (mode, v, change) = m.beam.refreshed(x[3], drive, tc);
                m.beam = mode;
                x[3] = v;
                if let Some(c) = change {
                    name = c.name([
                        "coulomb_beam.stop",
                        "coulomb_beam.stick",
                        "coulomb_beam.break",
                    ]);
                }
            }
            if let Some(f) = self.effects.coulomb_ball {
                let drive = |v: f64| {
                    let mut y = *x;
                    y[1] = v;
                    self.ball_force_k(m, &y, &k)
                };
                let (mode, v, change) = m.ball.refreshed(x[1], drive, f);
                m.ball = mode;
                x[1] = v;
                if let Some(c) = change {
                    name = c.name([
                        "coulomb_ball.stop",
                        "coulomb_ball.stick",
                        "coulomb_ball.break",
                    ]);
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
        match kind {
            GuardKind::Band(b) => {
                if let Some(band) = self.effects.band {
                    band.on_guard(b, &mut m.band, &mut m.memory, k.alpha);
                }
            }
            GuardKind::Beam(StickGuard::Stop) => {
                x[3] = 0.0;
                let tq = self.beam_drive(x, k.u_app).1;
                m.beam = Friction::after_stop(tq, self.effects.coulomb_beam.unwrap_or(0.0));
            }
            GuardKind::Beam(StickGuard::BreakPlus) => m.beam = Friction::SlipPlus,
            GuardKind::Beam(StickGuard::BreakMinus) => m.beam = Friction::SlipMinus,
            GuardKind::Ball(StickGuard::Stop) => {
                x[1] = 0.0;
                let fd = self.ball_force_k(m, x, &k);
                m.ball = Friction::after_stop(fd, self.effects.coulomb_ball.unwrap_or(0.0));
            }
            GuardKind::Ball(StickGuard::BreakPlus) => m.ball = Friction::SlipPlus,
            GuardKind::Ball(StickGuard::BreakMinus) => m.ball = Friction::SlipMinus,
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

    /// Guard `kind` as `max_j (w_j . x + c_j)` over the state (see
    /// [`OdeSystem::guard_affine`]), for the plants whose beam angle and rate are the states
    /// 2 and 3: the band's guards, the friction stops and the beam's ends; the break-away
    /// torques and forces of the linear He Zhen equations under a held input. 0 for the
    /// others (the nonlinear break-away terms, a law's domain), which are sampled.
    fn guard_affine(
        &self,
        kind: GuardKind,
        m: &Modes,
        held: Option<f64>,
        parts: &mut [(State, f64); 4],
    ) -> usize {
        let unit = |k: usize, sign: f64| {
            let mut w = State::zeros();
            w[k] = sign;
            w
        };
        let mut one = |k: usize, c: f64| {
            parts[0] = (unit(k, 1.0), c);
            1
        };
        match kind {
            GuardKind::Band(b) => {
                let Some(band) = self.effects.band else {
                    return 0;
                };
                let a1 = band.a1();
                match b {
                    BandGuard::ContactPlus => one(2, -m.memory - a1),
                    BandGuard::ContactMinus => one(2, -m.memory + a1),
                    BandGuard::ReleasePlus | BandGuard::ReleaseMinus => one(3, 0.0),
                    BandGuard::KinkUpper => one(2, -band.a2()),
                    BandGuard::KinkLower => one(2, band.a2()),
                    BandGuard::OmegaEntry | BandGuard::OmegaExit => match band {
                        Band::BacklashDeadzone {
                            a2,
                            dalpha,
                            dalphadot,
                            ..
                        } => {
                            parts[0] = (unit(3, 1.0), -dalphadot);
                            parts[1] = (unit(3, -1.0), -dalphadot);
                            parts[2] = (unit(2, 1.0), -(a2 + dalpha));
                            parts[3] = (unit(2, -1.0), -(a2 + dalpha));
                            4
                        }
                        Band::Backlash { .. } => 0,
                    },
                }
            }
            GuardKind::Beam(StickGuard::Stop) => one(3, 0.0),
            GuardKind::Ball(StickGuard::Stop) => one(1, 0.0),
            GuardKind::BeamEnd => {
                let l = self.plant.x_limit();
                parts[0] = (unit(0, 1.0), -l);
                parts[1] = (unit(0, -1.0), -l);
                2
            }
            GuardKind::Beam(_) | GuardKind::Ball(_) => {
                // The break-away torques and forces are affine in the state when the
                // equations are (he2007 linear, no effect outside the catalogue), the input
                // is held and theta is affine in alpha (not Omega's deadzone): the part is
                // then read off the guard itself, at the zero state and the unit states.
                let linear = matches!(
                    self.plant,
                    PlantModel::He2007(p) if p.equations == crate::plant::he2007::Equations::Linear
                );
                let (Some(u), true) = (held, linear) else {
                    return 0;
                };
                if self.effects.n_custom > 0
                    || self.effects.terms.is_some()
                    || m.band == BandMode::Omega
                {
                    return 0;
                }
                let g = |x: &State| self.guard_value_k(kind, m, x, &self.kinematics(x, u));
                let c = g(&State::zeros());
                let mut w = State::zeros();
                for k in 0..self.nx() {
                    w[k] = g(&unit(k, 1.0)) - c;
                }
                parts[0] = (w, c);
                1
            }
            GuardKind::ControllerDomain => 0,
        }
    }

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
        if !self.plant.has_beam() {
            return None;
        }
        match kind {
            GuardKind::Band(b) => {
                self.effects
                    .band
                    .as_ref()?
                    .guard_range(b, m.memory, (lo[2], hi[2]), (lo[3], hi[3]))
            }
            GuardKind::Beam(StickGuard::Stop) => Some((lo[3], hi[3])),
            GuardKind::Ball(StickGuard::Stop) => Some((lo[1], hi[1])),
            GuardKind::BeamEnd => {
                let (a, b) = abs_range(lo[0], hi[0]);
                Some((a - self.plant.x_limit(), b - self.plant.x_limit()))
            }
            GuardKind::Beam(_) | GuardKind::Ball(_) | GuardKind::ControllerDomain => None,
        }
    }
}

/// What drives the plant inside one integration segment: a held input (`f64`, the
/// sampled-data loop) or a law evaluated on the state ([`crate::controller::LawDrive`]).
pub trait Drive {
    /// Input at `(t, x)`.
    fn u(&self, t: f64, x: &State) -> f64;
    /// The input when it is held (the same at every state), `None` for a law.
    fn held(&self) -> Option<f64> {
        None
    }
    /// Whether [`Drive::domain`] is a guard.
    fn has_domain(&self) -> bool {
        false
    }
    /// Domain guard of a law (rising through zero leaves the domain).
    fn domain(&self, _x: &State) -> f64 {
        -1.0
    }
    /// A rigorous enclosure of [`Drive::domain`] over a state enclosure (`None`: not
    /// bounded).
    fn domain_enclosure(&self, _x: &StateOf<Enclosure>) -> Option<Enclosure> {
        None
    }
}

impl Drive for f64 {
    #[inline(always)]
    fn u(&self, _t: f64, _x: &State) -> f64 {
        *self
    }
    fn held(&self) -> Option<f64> {
        Some(*self)
    }
}

impl Drive for crate::controller::LawDrive<'_> {
    #[inline]
    fn u(&self, t: f64, x: &State) -> f64 {
        crate::controller::LawDrive::u(self, t, x)
    }
    fn has_domain(&self) -> bool {
        self.law.has_domain()
    }
    #[inline]
    fn domain(&self, x: &State) -> f64 {
        self.law.domain(x)
    }
    fn domain_enclosure(&self, x: &StateOf<Enclosure>) -> Option<Enclosure> {
        self.law.domain(x).bounded()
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

impl<D: Drive> ModeSystem<'_, D> {
    /// The input with which rig guard `i` is enclosed: the held input; under a continuous
    /// law (whose input is not enclosed) 0 for the guards that do not read the input (on a
    /// plant with a beam, the ball's force, the band and the beam's end are functions of the
    /// state alone), `None` for the others (the beam's torque).
    fn enclosure_input(&self, i: usize) -> Option<f64> {
        if let Some(u) = self.drive.held() {
            return Some(u);
        }
        let state_only = matches!(
            self.kinds[i],
            GuardKind::Ball(_) | GuardKind::Band(_) | GuardKind::BeamEnd
        );
        (self.rig.plant.has_beam() && state_only).then_some(0.0)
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
    fn guard_affine(&self, i: usize, parts: &mut [(State, f64); 4]) -> usize {
        if i >= self.ng_rig || !self.rig.plant.has_beam() {
            return 0;
        }
        self.rig
            .guard_affine(self.kinds[i], &self.modes, self.drive.held(), parts)
    }
    fn guard_enclosure(&self, i: usize, x: &StateOf<Enclosure>) -> Option<Enclosure> {
        if i >= self.ng_rig {
            return self.drive.domain_enclosure(x);
        }
        self.rig
            .guard_enclosure(self.kinds[i], &self.modes, x, self.enclosure_input(i)?)
    }
    fn encloses(&self, i: usize) -> bool {
        if i >= self.ng_rig {
            // A law's domain guard (a function of the state alone).
            return self.drive.has_domain();
        }
        self.enclosure_input(i).is_some() && self.rig.effects.n_custom == 0
    }
    fn guards_exclude_box(&self, lo: &State, hi: &State) -> bool {
        if self.ng != self.ng_rig {
            return false;
        }
        // The simple guards by interval arithmetic on the box; the others by their
        // enclosures over it (every state component independent in its range, widened by
        // the box's own rounding).
        let mut boxed: Option<StateOf<Enclosure>> = None;
        (0..self.ng).all(|i| {
            if let Some((a, b)) = self.rig.guard_range(self.kinds[i], &self.modes, lo, hi) {
                return a > 0.0 || b < 0.0;
            }
            if !self.encloses(i) {
                return false;
            }
            let n = self.dim();
            let xs = boxed.get_or_insert_with(|| {
                StateOf::<Enclosure>::from_fn(|k, _| {
                    if k < n {
                        let d = 8.0 * f64::EPSILON * (lo[k].abs() + hi[k].abs()) + 1e-300;
                        Enclosure::hull(lo[k] - d, hi[k] + d)
                    } else {
                        Enclosure::cst(0.0)
                    }
                })
            });
            self.guard_enclosure(i, xs)
                .is_some_and(|g| g.excludes_zero())
        })
    }
}
