//! `force_terms`: named physical terms outside the catalogue, the form in which the fit's
//! discovery stage ([`crate::fit::discover`]) writes what it found back into the model.
//!
//! Each key is the coefficient of one term, in SI units. A term on the ball is a force along
//! the track (N; per unit mass in `hauser`), on the beam a torque (N m), on the position
//! sensor a reading error (m). Omitted keys are 0: the term is absent.
//!
//! A track-slope reading of the ball terms: the ball's weight pushes it along the track with
//! `m g theta`, so a force `c x` is the pull of a track whose slope grows by `c / (m g)` rad
//! per metre of travel (a bowed track); `wave_sin` and `wave_cos` are a slope rippling with
//! the ball's position at `wavelength` (a wavy track).

use super::{EffectDef, Effects, FitContext, FitParam, Param, ParamRange, Values};
use crate::error::ScenarioError;
use crate::integrate::{Real, StateOf};
use crate::plant::PlantModel;

/// Velocity scale of the smoothed dry friction `tanh(xd / v)` (m/s).
pub const TANH_VELOCITY: f64 = 5e-3;
/// Largest magnitude of any coefficient (in its own unit): beyond it no term describes a
/// ball on a beam, and the integration would only grind.
pub const COEF_LIMIT: f64 = 1e6;

/// Where a term acts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dof {
    /// A force along the track (N).
    Ball,
    /// A torque on the beam (N m).
    Beam,
    /// An error of the position sensor's reading (m).
    Sensor,
}

/// What a term's basis function reads (numbers, or enclosures along a step).
#[derive(Debug, Clone, Copy)]
pub struct TermState<T = f64> {
    /// Ball position (m).
    pub x: T,
    /// Ball velocity (m/s).
    pub xd: T,
    /// The angle the ball sees (rad).
    pub theta: T,
    /// Beam angle (rad).
    pub alpha: T,
    /// Beam rate (rad/s).
    pub ad: T,
    /// `2 pi / wavelength` (rad/m; 0 without waviness).
    pub wavenumber: f64,
}

/// One term of the library.
#[derive(Debug, Clone, Copy)]
pub struct TermDef {
    /// Its key in `force_terms`.
    pub key: &'static str,
    /// Where it acts.
    pub dof: Dof,
    /// Unit of the coefficient.
    pub unit: &'static str,
    /// The term as a formula.
    pub formula: &'static str,
    /// What its coefficient is, in a few words (the schema's `doc`, in error messages).
    pub short: &'static str,
    /// What it is, physically.
    pub meaning: &'static str,
    /// The basis function (the coefficient multiplies it).
    pub basis: Basis,
}

/// The basis function of a term (the coefficient multiplies it), one per library term.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Basis {
    /// `const`.
    Const,
    /// `x`.
    X,
    /// `x2`.
    X2,
    /// `x3`.
    X3,
    /// `xd`.
    Xd,
    /// `xd_abs_xd`.
    XdAbsXd,
    /// `tanh_xd`.
    TanhXd,
    /// `wave_sin`.
    WaveSin,
    /// `wave_cos`.
    WaveCos,
    /// `theta3`.
    Theta3,
    /// `ad`.
    Ad,
    /// `x_ad2`.
    XAd2,
    /// `x_xd`.
    XXd,
    /// `beam_const`.
    BeamConst,
    /// `beam_alpha`.
    BeamAlpha,
    /// `beam_ad`.
    BeamAd,
    /// `beam_ad_abs_ad`.
    BeamAdAbsAd,
    /// `beam_x`.
    BeamX,
    /// `sensor_x2`.
    SensorX2,
    /// `sensor_x3`.
    SensorX3,
}

impl Basis {
    /// The basis function's value (a number, or an enclosure along a step).
    #[inline(always)]
    pub fn eval<T: Real>(self, s: &TermState<T>) -> T {
        match self {
            Basis::Const => T::cst(1.0),
            Basis::X => s.x,
            Basis::X2 => s.x * s.x,
            Basis::X3 => s.x * s.x * s.x,
            Basis::Xd => s.xd,
            Basis::XdAbsXd => s.xd * s.xd.abs(),
            Basis::TanhXd => (s.xd / TANH_VELOCITY).tanh(),
            Basis::WaveSin => (s.x * s.wavenumber).sin(),
            Basis::WaveCos => {
                if s.wavenumber > 0.0 {
                    (s.x * s.wavenumber).cos()
                } else {
                    T::cst(0.0)
                }
            }
            Basis::Theta3 => s.theta * s.theta * s.theta,
            Basis::Ad => s.ad,
            Basis::XAd2 => s.x * s.ad * s.ad,
            Basis::XXd => s.x * s.xd,
            Basis::BeamConst => T::cst(1.0),
            Basis::BeamAlpha => s.alpha,
            Basis::BeamAd => s.ad,
            Basis::BeamAdAbsAd => s.ad * s.ad.abs(),
            Basis::BeamX => s.x,
            Basis::SensorX2 => s.x * s.x,
            Basis::SensorX3 => s.x * s.x * s.x,
        }
    }
}

/// The library, in key order.
pub const TERMS: [TermDef; 20] = [
    TermDef { key: "const", dof: Dof::Ball, unit: "N", formula: "c", short: "constant force along the track", meaning: "a constant force along the track: a track tilted against the beam", basis: Basis::Const },
    TermDef { key: "x", dof: Dof::Ball, unit: "N/m", formula: "c x", short: "force per metre of ball position (bowed track)", meaning: "a force growing with the ball's position: a bowed track (its slope grows along it) or a spring-like pull", basis: Basis::X },
    TermDef { key: "x2", dof: Dof::Ball, unit: "N/m^2", formula: "c x^2", short: "force with the square of the position", meaning: "a force with the square of the position: a track whose slope grows towards both ends the same way (an S-shaped track)", basis: Basis::X2 },
    TermDef { key: "x3", dof: Dof::Ball, unit: "N/m^3", formula: "c x^3", short: "force with the cube of the position", meaning: "a force with the cube of the position: a track bent up or down at both ends", basis: Basis::X3 },
    TermDef { key: "xd", dof: Dof::Ball, unit: "N s/m", formula: "c xd", short: "linear drag on the ball", meaning: "a force proportional to the ball's velocity: linear drag (rolling resistance)", basis: Basis::Xd },
    TermDef { key: "xd_abs_xd", dof: Dof::Ball, unit: "N s^2/m^2", formula: "c xd |xd|", short: "quadratic drag on the ball", meaning: "a drag with the square of the ball's speed (air or rolling drag growing with speed)", basis: Basis::XdAbsXd },
    TermDef { key: "tanh_xd", dof: Dof::Ball, unit: "N", formula: "c tanh(xd / 5 mm/s)", short: "smoothed dry friction on the ball", meaning: "dry friction on the ball, smoothed", basis: Basis::TanhXd },
    TermDef { key: "wave_sin", dof: Dof::Ball, unit: "N", formula: "c sin(2 pi x / wavelength)", short: "wavy track, sine part", meaning: "a wavy track: a slope rippling with the position", basis: Basis::WaveSin },
    TermDef { key: "wave_cos", dof: Dof::Ball, unit: "N", formula: "c cos(2 pi x / wavelength)", short: "wavy track, cosine part", meaning: "a wavy track: a slope rippling with the position", basis: Basis::WaveCos },
    TermDef { key: "theta3", dof: Dof::Ball, unit: "N/rad^3", formula: "c theta^3", short: "slope force with the cube of the angle", meaning: "a slope force not proportional to the beam angle (a large-angle or cam-driven track)", basis: Basis::Theta3 },
    TermDef { key: "ad", dof: Dof::Ball, unit: "N s/rad", formula: "c ad", short: "ball force with the beam rate", meaning: "a force proportional to the beam's rate (the ball dragged along by the turning beam)", basis: Basis::Ad },
    TermDef { key: "x_ad2", dof: Dof::Ball, unit: "N s^2/(m rad^2)", formula: "c x ad^2", short: "centripetal force", meaning: "the centripetal pull on the ball as the beam turns", basis: Basis::XAd2 },
    TermDef { key: "x_xd", dof: Dof::Ball, unit: "N s/m^2", formula: "c x xd", short: "drag changing along the track", meaning: "a drag that changes along the track (a rough patch, a track narrowing to one side)", basis: Basis::XXd },
    TermDef { key: "beam_const", dof: Dof::Beam, unit: "N m", formula: "c", short: "constant torque on the beam", meaning: "a constant torque on the beam: an unbalanced beam or an offset in the drive", basis: Basis::BeamConst },
    TermDef { key: "beam_alpha", dof: Dof::Beam, unit: "N m/rad", formula: "c alpha", short: "torque per radian of beam angle", meaning: "a torque proportional to the beam angle: a spring on the beam (a cable, the drive's compliance)", basis: Basis::BeamAlpha },
    TermDef { key: "beam_ad", dof: Dof::Beam, unit: "N m s/rad", formula: "c ad", short: "linear damping of the beam", meaning: "a torque proportional to the beam's rate: damping of the drive", basis: Basis::BeamAd },
    TermDef { key: "beam_ad_abs_ad", dof: Dof::Beam, unit: "N m s^2/rad^2", formula: "c ad |ad|", short: "quadratic damping of the beam", meaning: "a damping with the square of the beam's rate", basis: Basis::BeamAdAbsAd },
    TermDef { key: "beam_x", dof: Dof::Beam, unit: "N m/m", formula: "c x", short: "beam torque per metre of ball position", meaning: "a torque proportional to the ball's position beyond its weight: a ball mass or pivot not as declared", basis: Basis::BeamX },
    TermDef { key: "sensor_x2", dof: Dof::Sensor, unit: "1/m", formula: "measured x += c x^2", short: "position-sensor error with x^2", meaning: "a position sensor that reads differently on the two sides", basis: Basis::SensorX2 },
    TermDef { key: "sensor_x3", dof: Dof::Sensor, unit: "1/m^2", formula: "measured x += c x^3", short: "position-sensor error with x^3", meaning: "a position sensor whose gain changes towards the ends of the track", basis: Basis::SensorX3 },
];

/// Number of terms.
pub const N_TERMS: usize = TERMS.len();

/// Index of the wave terms in [`TERMS`].
pub const WAVE: [usize; 2] = [7, 8];

/// The term named `key`.
pub fn term(key: &str) -> Option<(usize, &'static TermDef)> {
    TERMS.iter().enumerate().find(|(_, t)| t.key == key)
}

/// Resolved `force_terms`: a coefficient per library term (0: absent) and the wavelength.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceTerms {
    /// Coefficients in [`TERMS`] order.
    pub c: [f64; N_TERMS],
    /// `2 pi / wavelength` (rad/m), 0 without waviness.
    pub wavenumber: f64,
    /// Whether any beam term is set.
    pub any_beam: bool,
}

impl ForceTerms {
    #[inline]
    fn sum<T: Real>(&self, dof: Dof, s: &TermState<T>) -> T {
        let mut f = T::cst(0.0);
        for (t, c) in TERMS.iter().zip(&self.c) {
            if *c != 0.0 && t.dof == dof {
                f = f + t.basis.eval(s) * *c;
            }
        }
        f
    }

    /// Force on the ball (N).
    #[inline]
    pub fn ball_force<T: Real>(&self, x: &StateOf<T>, theta: T, alpha: T, ad: T) -> T {
        self.sum(
            Dof::Ball,
            &TermState {
                x: x[0],
                xd: x[1],
                theta,
                alpha,
                ad,
                wavenumber: self.wavenumber,
            },
        )
    }

    /// Torque on the beam (N m).
    #[inline]
    pub fn beam_torque<T: Real>(&self, x: &StateOf<T>) -> T {
        if !self.any_beam {
            return T::cst(0.0);
        }
        self.sum(
            Dof::Beam,
            &TermState {
                x: x[0],
                xd: x[1],
                theta: x[2],
                alpha: x[2],
                ad: x[3],
                wavenumber: self.wavenumber,
            },
        )
    }
}

/// `force_terms`.
pub struct ForceTermsDef;

/// The schema: the library's coefficients (keys, units and short docs of [`TERMS`]), then
/// `wavelength`.
const PARAMS: [Param; N_TERMS + 1] = params();

/// [`PARAMS`] from [`TERMS`].
const fn params() -> [Param; N_TERMS + 1] {
    const WAVELENGTH: Param = Param::optional(
        "wavelength",
        "m",
        "wavelength of the wavy track",
        ParamRange::NonNegative,
        0.0,
    );
    let mut out = [WAVELENGTH; N_TERMS + 1];
    let mut i = 0;
    while i < N_TERMS {
        let t = &TERMS[i];
        out[i] = Param::optional(t.key, t.unit, t.short, ParamRange::Finite, 0.0);
        i += 1;
    }
    out
}

impl EffectDef for ForceTermsDef {
    fn kind(&self) -> &'static str {
        "force_terms"
    }
    fn params(&self) -> &'static [Param] {
        &PARAMS
    }
    fn meaning(&self) -> &'static str {
        "named terms outside the catalogue: forces on the ball, torques on the beam, position-sensor errors (each key a coefficient, absent keys 0)"
    }
    fn check_with(&self, v: &Values, plant: &PlantModel) -> Result<(), (String, String)> {
        for t in &TERMS {
            let x = v.get(t.key);
            if x.abs() > COEF_LIMIT {
                return Err((
                    t.key.to_string(),
                    format!(
                        "{} {} is not plausible for a ball on a beam: beyond {COEF_LIMIT:e}",
                        crate::error::num(x),
                        t.unit
                    ),
                ));
            }
            if t.dof == Dof::Beam && x != 0.0 && matches!(plant, PlantModel::BeamAngle(_)) {
                return Err((
                    t.key.to_string(),
                    super::not_for(
                        "force_terms",
                        "beam_angle",
                        "the beam angle is the input: a torque on the beam has nothing to act on",
                    ),
                ));
            }
        }
        let waves = v.get("wave_sin") != 0.0 || v.get("wave_cos") != 0.0;
        let lambda = v.get("wavelength");
        if waves && !(1e-3..=1e3).contains(&lambda) {
            return Err((
                "wavelength".into(),
                format!(
                    "the wave terms need a wavelength of 1 mm to 1000 m, got {} m",
                    crate::error::num(lambda)
                ),
            ));
        }
        Ok(())
    }
    fn resolve(&self, v: &Values, e: &mut Effects) -> Result<(), ScenarioError> {
        let mut c = [0.0; N_TERMS];
        for (slot, t) in c.iter_mut().zip(&TERMS) {
            *slot = v.get(t.key);
        }
        let lambda = v.get("wavelength");
        let wavenumber = if (c[WAVE[0]] != 0.0 || c[WAVE[1]] != 0.0) && lambda > 0.0 {
            2.0 * std::f64::consts::PI / lambda
        } else {
            0.0
        };
        e.terms = Some(ForceTerms {
            c,
            wavenumber,
            any_beam: TERMS
                .iter()
                .zip(&c)
                .any(|(t, x)| t.dof == Dof::Beam && *x != 0.0),
        });
        e.sensor.ball_x2 = c[18];
        e.sensor.ball_x3 = c[19];
        Ok(())
    }
    fn fit_ranges(&self, _ctx: &FitContext) -> Option<Vec<FitParam>> {
        // Not a catalogue effect: the discovery stage proposes its terms and ranges.
        None
    }
    fn acts_through(&self) -> &'static str {
        "the terms found beyond the catalogue"
    }
}
