//! `backlash` and `backlash_deadzone`: the band between the beam angle alpha and the angle
//! theta the ball sees (He Zhen et al. 2007, eqs. 6-9). One play operator, in two forms:
//!
//! - **hybrid** (the rig): modes Hold / Contact+ / Contact- / Omega, each with its
//!   zero-crossing guards ([`Band::guards`]), the reset at a located crossing
//!   ([`Band::on_guard`]) and the instantaneous transitions whose condition already holds
//!   ([`Band::settle`]);
//! - **sampled** ([`SampledPlay`]): the same rules applied to a sampled beam-angle history
//!   (the describing function's element, the fit's band memory along a log or a beam track).
//!
//! The rules, once: outside Omega = {|ad| < dalphadot, |alpha| < a2 + dalpha} theta follows
//! the play of half-width a1 (held inside the play, alpha -+ a1 while alpha pushes an edge);
//! inside Omega theta = dz(alpha, a2); on leaving Omega the play restarts from dz(alpha), kept
//! within a1 of alpha (clamped at once when the deadzone is wider than the play).

use super::{EffectDef, FitContext, FitParam, Param, ParamRange, Values};
use crate::error::ScenarioError;
use crate::integrate::Real;

/// The band of a rig.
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

/// The zero-crossing functions of the band's modes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BandGuard {
    /// Hold: alpha reaches memory + a1 rising.
    ContactPlus,
    /// Hold: alpha reaches memory - a1 falling.
    ContactMinus,
    /// Contact+: alpha rate falls through zero.
    ReleasePlus,
    /// Contact-: alpha rate rises through zero.
    ReleaseMinus,
    /// Outside Omega: max(|ad| - dalphadot, |alpha| - a2 - dalpha) falls through zero.
    OmegaEntry,
    /// Inside Omega: the same function rises through zero.
    OmegaExit,
    /// Inside Omega: alpha crosses +a2 (kink of the deadzone; no mode change).
    KinkUpper,
    /// Inside Omega: alpha crosses -a2.
    KinkLower,
}

impl BandGuard {
    /// Name in event records and error messages.
    #[inline]
    pub fn name(self) -> &'static str {
        match self {
            BandGuard::ContactPlus => "band.contact_plus",
            BandGuard::ContactMinus => "band.contact_minus",
            BandGuard::ReleasePlus => "band.release_plus",
            BandGuard::ReleaseMinus => "band.release_minus",
            BandGuard::OmegaEntry => "band.omega_entry",
            BandGuard::OmegaExit => "band.omega_exit",
            BandGuard::KinkUpper => "band.deadzone_kink_upper",
            BandGuard::KinkLower => "band.deadzone_kink_lower",
        }
    }

    /// Direction of the crossing that fires (+1 rising, -1 falling, 0 both).
    #[inline]
    pub fn direction(self) -> i8 {
        match self {
            BandGuard::ContactPlus | BandGuard::ReleaseMinus | BandGuard::OmegaExit => 1,
            BandGuard::ContactMinus | BandGuard::ReleasePlus | BandGuard::OmegaEntry => -1,
            BandGuard::KinkUpper | BandGuard::KinkLower => 0,
        }
    }
}

/// Range of |v| for v in [lo, hi].
#[inline]
pub fn abs_range(lo: f64, hi: f64) -> (f64, f64) {
    if lo <= 0.0 && hi >= 0.0 {
        (0.0, (-lo).max(hi))
    } else {
        (lo.abs().min(hi.abs()), lo.abs().max(hi.abs()))
    }
}

impl Band {
    /// Half-width of the play.
    #[inline]
    pub fn a1(&self) -> f64 {
        match *self {
            Band::Backlash { a1 } | Band::BacklashDeadzone { a1, .. } => a1,
        }
    }

    /// Half-width of the deadzone (0 for plain backlash).
    #[inline]
    pub fn a2(&self) -> f64 {
        match *self {
            Band::Backlash { .. } => 0.0,
            Band::BacklashDeadzone { a2, .. } => a2,
        }
    }

    /// The same band with a plain play of the same width.
    #[inline]
    pub fn play(&self) -> Band {
        Band::Backlash { a1: self.a1() }
    }

    /// Signed distance to Omega's boundary, `max(|ad| - dalphadot, |alpha| - a2 - dalpha)`:
    /// negative strictly inside; `None` for plain backlash (no Omega).
    #[inline]
    pub fn omega_distance<T: Real>(&self, alpha: T, ad: T) -> Option<T> {
        match *self {
            Band::BacklashDeadzone {
                a2,
                dalpha,
                dalphadot,
                ..
            } => Some((ad.abs() - dalphadot).max(alpha.abs() - (a2 + dalpha))),
            Band::Backlash { .. } => None,
        }
    }

    /// Whether (alpha, ad) lies strictly inside Omega.
    #[inline]
    pub fn in_omega(&self, alpha: f64, ad: f64) -> bool {
        self.omega_distance(alpha, ad).is_some_and(|g| g < 0.0)
    }

    /// theta in `mode` with `memory` (without `angle_offset`).
    #[inline]
    pub fn theta<T: Real>(&self, mode: BandMode, memory: f64, alpha: T) -> T {
        match mode {
            BandMode::Hold => T::cst(memory),
            BandMode::ContactPlus => alpha - self.a1(),
            BandMode::ContactMinus => alpha + self.a1(),
            BandMode::Omega => match *self {
                Band::BacklashDeadzone { a2, .. } => alpha.deadzone(a2),
                Band::Backlash { .. } => alpha,
            },
        }
    }

    /// The guards of `mode`, in a fixed order.
    #[inline]
    pub fn guards(&self, mode: BandMode, push: &mut impl FnMut(BandGuard)) {
        match mode {
            BandMode::Hold => {
                push(BandGuard::ContactPlus);
                push(BandGuard::ContactMinus);
            }
            BandMode::ContactPlus => push(BandGuard::ReleasePlus),
            BandMode::ContactMinus => push(BandGuard::ReleaseMinus),
            BandMode::Omega => {
                push(BandGuard::OmegaExit);
                push(BandGuard::KinkUpper);
                push(BandGuard::KinkLower);
            }
        }
        if matches!(self, Band::BacklashDeadzone { .. }) && mode != BandMode::Omega {
            push(BandGuard::OmegaEntry);
        }
    }

    /// Value of guard `g` at beam angle `alpha` and rate `ad`.
    #[inline]
    pub fn guard_value<T: Real>(&self, g: BandGuard, memory: f64, alpha: T, ad: T) -> T {
        let a1 = self.a1();
        match g {
            BandGuard::ContactPlus => alpha - memory - a1,
            BandGuard::ContactMinus => alpha - memory + a1,
            BandGuard::ReleasePlus | BandGuard::ReleaseMinus => ad,
            BandGuard::OmegaEntry | BandGuard::OmegaExit => {
                self.omega_distance(alpha, ad).unwrap_or(T::cst(1.0))
            }
            BandGuard::KinkUpper => alpha - self.a2(),
            BandGuard::KinkLower => alpha + self.a2(),
        }
    }

    /// Range of guard `g` for alpha in `[al, ah]` and ad in `[dl, dh]` (interval arithmetic).
    #[inline]
    pub fn guard_range(
        &self,
        g: BandGuard,
        memory: f64,
        (al, ah): (f64, f64),
        (dl, dh): (f64, f64),
    ) -> Option<(f64, f64)> {
        let a1 = self.a1();
        Some(match g {
            BandGuard::ContactPlus => (al - memory - a1, ah - memory - a1),
            BandGuard::ContactMinus => (al - memory + a1, ah - memory + a1),
            BandGuard::ReleasePlus | BandGuard::ReleaseMinus => (dl, dh),
            BandGuard::OmegaEntry | BandGuard::OmegaExit => match *self {
                Band::BacklashDeadzone {
                    a2,
                    dalpha,
                    dalphadot,
                    ..
                } => {
                    let (ra, rb) = abs_range(dl, dh);
                    let (sa, sb) = abs_range(al, ah);
                    let r = (ra - dalphadot, rb - dalphadot);
                    let s = (sa - (a2 + dalpha), sb - (a2 + dalpha));
                    (r.0.max(s.0), r.1.max(s.1))
                }
                Band::Backlash { .. } => return None,
            },
            BandGuard::KinkUpper | BandGuard::KinkLower => {
                let a2 = match *self {
                    Band::BacklashDeadzone { a2, .. } => a2,
                    Band::Backlash { .. } => return None,
                };
                if g == BandGuard::KinkUpper {
                    (al - a2, ah - a2)
                } else {
                    (al + a2, ah + a2)
                }
            }
        })
    }

    /// Transition at a located crossing of guard `g`.
    #[inline]
    pub fn on_guard(&self, g: BandGuard, mode: &mut BandMode, memory: &mut f64, alpha: f64) {
        let a1 = self.a1();
        match g {
            BandGuard::ContactPlus => *mode = BandMode::ContactPlus,
            BandGuard::ContactMinus => *mode = BandMode::ContactMinus,
            BandGuard::ReleasePlus => {
                *memory = alpha - a1;
                *mode = BandMode::Hold;
            }
            BandGuard::ReleaseMinus => {
                *memory = alpha + a1;
                *mode = BandMode::Hold;
            }
            BandGuard::OmegaEntry => *mode = BandMode::Omega,
            BandGuard::OmegaExit => {
                if let Band::BacklashDeadzone { a2, .. } = *self {
                    *memory = deadzone(alpha, a2);
                }
                *mode = BandMode::Hold;
            }
            BandGuard::KinkUpper | BandGuard::KinkLower => {}
        }
    }

    /// One instantaneous transition whose condition already holds at (alpha, ad): Omega
    /// entered or left, an edge reached, a contact released. Returns the event name, or
    /// `None` when the mode is consistent. Called repeatedly until it returns `None`.
    pub fn settle(
        &self,
        mode: &mut BandMode,
        memory: &mut f64,
        alpha: f64,
        ad: f64,
    ) -> Option<&'static str> {
        let a1 = self.a1();
        let inside = self.in_omega(alpha, ad);
        // On Omega's boundary (distance exactly zero) the mode stays what it is: an entry
        // located on the boundary is an entry, not an entry and an exit at one instant.
        let outside = self.omega_distance(alpha, ad).is_some_and(|g| g > 0.0);
        match *mode {
            BandMode::Omega if outside => {
                if let Band::BacklashDeadzone { a2, .. } = *self {
                    *memory = deadzone(alpha, a2);
                }
                *mode = BandMode::Hold;
                Some("band.omega_exit")
            }
            BandMode::Omega => None,
            _ if inside => {
                *mode = BandMode::Omega;
                Some("band.omega_entry")
            }
            BandMode::Hold => {
                if alpha > *memory + a1 || (alpha == *memory + a1 && ad > 0.0) {
                    *memory = alpha - a1;
                    if ad > 0.0 {
                        *mode = BandMode::ContactPlus;
                    }
                    Some("band.contact_plus")
                } else if alpha < *memory - a1 || (alpha == *memory - a1 && ad < 0.0) {
                    *memory = alpha + a1;
                    if ad < 0.0 {
                        *mode = BandMode::ContactMinus;
                    }
                    Some("band.contact_minus")
                } else {
                    None
                }
            }
            BandMode::ContactPlus if ad <= 0.0 => {
                *memory = alpha - a1;
                *mode = BandMode::Hold;
                Some("band.release_plus")
            }
            BandMode::ContactMinus if ad >= 0.0 => {
                *memory = alpha + a1;
                *mode = BandMode::Hold;
                Some("band.release_minus")
            }
            BandMode::ContactPlus | BandMode::ContactMinus => None,
        }
    }
}

/// The band's rules applied to a sampled beam-angle history: between two samples the play
/// holds unless alpha pushes an edge (the exact play for an input monotone between samples),
/// Omega's test is made at each sample, and leaving Omega restarts the play from dz(alpha).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampledPlay {
    band: Band,
    /// Omega's rate bound in use (rad/s): the band's own, or moved (alternative histories).
    dalphadot: f64,
    /// theta (rad).
    theta: f64,
    inside: bool,
}

impl SampledPlay {
    /// Start with theta = `theta0` outside Omega.
    pub fn new(band: Band, theta0: f64) -> Self {
        let dalphadot = match band {
            Band::BacklashDeadzone { dalphadot, .. } => dalphadot,
            Band::Backlash { .. } => f64::NEG_INFINITY,
        };
        SampledPlay {
            band,
            dalphadot,
            theta: theta0,
            inside: false,
        }
    }

    /// The same with Omega's rate bound moved by `shift` rad/s (not below 0).
    pub fn with_rate_shift(mut self, shift: f64) -> Self {
        if let Band::BacklashDeadzone { dalphadot, .. } = self.band {
            self.dalphadot = (dalphadot + shift).max(0.0);
        }
        self
    }

    /// Advance to the sample (alpha, ad) and return theta. `rested` says the rate passed
    /// through zero since the previous sample (a rest the samples straddle), which counts as
    /// slow for Omega's test: a sampler that knows its rate is a derivative (an exact sine,
    /// a Hermite interpolant) passes it; one whose rate is a difference quotient of a
    /// quantised angle, whose sign flips with the quantum, passes `false`.
    #[inline]
    pub fn step(&mut self, alpha: f64, ad: f64, rested: bool) -> f64 {
        let (a1, a2) = (self.band.a1(), self.band.a2());
        let now_inside = match self.band {
            Band::BacklashDeadzone { dalpha, .. } => {
                (ad.abs() < self.dalphadot || rested) && alpha.abs() < a2 + dalpha
            }
            Band::Backlash { .. } => false,
        };
        if now_inside {
            self.inside = true;
            self.theta = deadzone(alpha, a2);
        } else {
            if self.inside {
                self.theta = deadzone(alpha, a2);
                self.inside = false;
            }
            // max/min, not clamp: a NaN angle must not panic (it fails the run later).
            self.theta = self.theta.max(alpha - a1).min(alpha + a1);
        }
        self.theta
    }

    /// theta after the last step.
    pub fn theta(&self) -> f64 {
        self.theta
    }

    /// Whether the last step was inside Omega.
    pub fn inside(&self) -> bool {
        self.inside
    }
}

/// Whether a rate sign change between two samples (a rest they straddle).
#[inline]
pub fn rate_reversed(prev: f64, now: f64) -> bool {
    (now > 0.0) != (prev > 0.0)
}

// ---- the catalogue entries ----------------------------------------------------------------

/// Omega's margin in alpha held by the fit (rad): He Zhen et al. 2007, section 2.
pub const HE2007_DALPHA: f64 = 1e-4;
/// Omega's rate bound held by the fit (rad/s): He Zhen et al. 2007, section 2.
pub const HE2007_DALPHADOT: f64 = 2e-3;

fn logspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    super::logspace(a, b, n)
}

/// `backlash`: play of half-width a1 between alpha and theta.
pub struct Backlash;

impl EffectDef for Backlash {
    fn kind(&self) -> &'static str {
        "backlash"
    }
    fn params(&self) -> &'static [Param] {
        const P: &[Param] = &[Param::required(
            "a1",
            "rad",
            "half-width of the play",
            ParamRange::Positive,
        )];
        P
    }
    fn meaning(&self) -> &'static str {
        "play of half-width a1 between alpha and theta"
    }
    fn resolve(&self, v: &Values, e: &mut super::Effects) -> Result<(), ScenarioError> {
        e.band = Some(Band::Backlash { a1: v.get("a1") });
        Ok(())
    }
    fn exclusive_group(&self) -> Option<&'static str> {
        Some("band")
    }
    fn fit_ranges(&self, ctx: &FitContext) -> Option<Vec<FitParam>> {
        Some(vec![FitParam::new(
            "a1",
            1e-6,
            0.05,
            1e-3,
            logspace(2e-4, 0.02, 7),
            0.0,
        )
        .resolved_to(ctx.angle_quantum)])
    }
    fn acts_through(&self) -> &'static str {
        "reversals of the beam angle"
    }
}

/// `backlash_deadzone`: He Zhen eqs. 6-9.
pub struct BacklashDeadzone;

impl EffectDef for BacklashDeadzone {
    fn kind(&self) -> &'static str {
        "backlash_deadzone"
    }
    fn params(&self) -> &'static [Param] {
        const P: &[Param] = &[
            Param::required("a1", "rad", "half-width of the play", ParamRange::Positive),
            Param::required(
                "a2",
                "rad",
                "half-width of the deadzone",
                ParamRange::NonNegative,
            ),
            Param::required(
                "dalpha",
                "rad",
                "margin of Omega in alpha",
                ParamRange::NonNegative,
            ),
            Param::required(
                "dalphadot",
                "rad/s",
                "bound of Omega in the alpha rate",
                ParamRange::Positive,
            ),
        ];
        P
    }
    fn meaning(&self) -> &'static str {
        "He Zhen eqs. 6-9: backlash a1 outside Omega = {|ad| < dalphadot, |alpha| < a2 + dalpha}, a deadzone of half-width a2 inside"
    }
    fn resolve(&self, v: &Values, e: &mut super::Effects) -> Result<(), ScenarioError> {
        e.band = Some(Band::BacklashDeadzone {
            a1: v.get("a1"),
            a2: v.get("a2"),
            dalpha: v.get("dalpha"),
            dalphadot: v.get("dalphadot"),
        });
        Ok(())
    }
    fn exclusive_group(&self) -> Option<&'static str> {
        Some("band")
    }
    fn fit_ranges(&self, ctx: &FitContext) -> Option<Vec<FitParam>> {
        let q = ctx.angle_quantum;
        Some(vec![
            FitParam::new("a1", 1e-6, 0.05, 1e-3, logspace(5e-4, 0.02, 5), 0.0).resolved_to(q),
            // The deadzone acts only where the beam comes to rest inside it: the cost in a2
            // is flat between the resting angles, with narrow steps, so it is scanned.
            FitParam {
                scan: logspace(3e-4, 0.03, 28),
                ..FitParam::new("a2", 0.0, 0.05, 1e-3, vec![0.001, 0.003, 0.006], 0.0)
                    .resolved_to(q)
            },
        ])
    }
    fn fit_held(&self) -> &'static [(&'static str, f64)] {
        &[("dalpha", HE2007_DALPHA), ("dalphadot", HE2007_DALPHADOT)]
    }
    fn acts_through(&self) -> &'static str {
        "reversals of the beam angle, and capture near rest (dalpha = 1e-4 rad, dalphadot = 2e-3 rad/s held)"
    }
}
