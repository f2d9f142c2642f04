//! The effect catalogue (FORMATS.md section 2), one file per family:
//!
//! | file | effects | what it holds besides the schema, validation and fit ranges |
//! | --- | --- | --- |
//! | [`band`] | `backlash`, `backlash_deadzone` | the play operator (hybrid modes and guards, sampled form) |
//! | [`friction`] | `coulomb_ball`, `coulomb_beam` | stick-slip (one implementation for ball and beam) |
//! | [`smooth`] | `viscous_ball`, `viscous_beam`, `angle_offset`, `rolling_inertia` | |
//! | [`input`] | `input_delay`, `actuator_lag`, `saturation` | the input path, the lag's exact ZOH response |
//! | [`sensor`] | `ball_sensor`, `angle_sensor` | the sensor map by output role |
//!
//! [`EffectKind`] is the catalogue: the scenario's `kind`, the rig and the fit dispatch on it,
//! each through [`EffectKind::def`] to the effect's [`EffectDef`]. An effect outside the
//! catalogue implements [`EffectDef`] (a smooth force on the ball or torque on the beam) and is
//! [`register`]ed; it is then parsed, validated, simulated and tried by the fit like the
//! others ([`EffectKind::Custom`]).

pub mod band;
pub mod friction;
pub mod input;
pub mod sensor;
pub mod smooth;
pub mod terms;

pub use band::{deadzone, Band, BandGuard, BandMode, SampledPlay};
pub use friction::{Friction, FrictionChange, StickGuard};

use crate::error::{check_finite, check_nonnegative, check_positive, invalid, ScenarioError};
use crate::integrate::State;
use crate::plant::PlantModel;
use serde::{Deserialize, Serialize};
use std::sync::RwLock;

/// Range of a parameter, checked when a scenario or manifest is resolved.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParamRange {
    /// Finite and > 0.
    Positive,
    /// Finite and >= 0.
    NonNegative,
    /// Finite.
    Finite,
    /// Finite and not 0 (a sensor scale).
    NonZero,
}

/// One key of an effect's schema.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Param {
    /// Key in the `[[effect]]` table.
    pub name: &'static str,
    /// SI unit (or "" when dimensionless).
    pub unit: &'static str,
    /// What it is.
    pub doc: &'static str,
    /// Its valid range.
    pub range: ParamRange,
    /// The value when the key is omitted (`None`: the key is required).
    pub default: Option<f64>,
}

impl Param {
    /// A key that must be given.
    pub const fn required(
        name: &'static str,
        unit: &'static str,
        doc: &'static str,
        range: ParamRange,
    ) -> Param {
        Param {
            name,
            unit,
            doc,
            range,
            default: None,
        }
    }

    /// A key with a default.
    pub const fn optional(
        name: &'static str,
        unit: &'static str,
        doc: &'static str,
        range: ParamRange,
        default: f64,
    ) -> Param {
        Param {
            name,
            unit,
            doc,
            range,
            default: Some(default),
        }
    }

    /// Check `v` against the range; `path` names the field in the error.
    pub fn check(&self, path: &str, v: f64) -> Result<f64, ScenarioError> {
        // Plausible magnitudes by unit: no angle of a ball-and-beam effect reaches a quarter
        // turn, no rate 1000 rad/s, no time constant or delay 1000 s.
        let limit = match self.unit {
            "rad" => Some((std::f64::consts::FRAC_PI_2, "a quarter turn")),
            "rad/s" => Some((1e3, "1000 rad/s")),
            "s" => Some((1e3, "1000 s")),
            _ => None,
        };
        if let Some((lim, what)) = limit {
            if v.is_finite() && v.abs() > lim {
                return Err(invalid(
                    path,
                    format!(
                        "{} {} is not plausible for the {}: beyond {what}",
                        crate::error::num(v),
                        self.unit,
                        self.doc
                    ),
                ));
            }
        }
        match self.range {
            ParamRange::Positive => check_positive(path, v),
            ParamRange::NonNegative => check_nonnegative(path, v),
            ParamRange::Finite => check_finite(path, v),
            ParamRange::NonZero => {
                let v = check_finite(path, v)?;
                if v == 0.0 {
                    return Err(invalid(path, "must be non-zero, got 0"));
                }
                Ok(v)
            }
        }
    }
}

/// The values of one effect's keys, in schema order; omitted optional keys are absent
/// (they are not written back) and read as their default.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Values(pub Vec<(&'static str, f64)>);

impl Values {
    /// The value of `name`: given, else the schema's default, else NaN (a key the schema does
    /// not have; resolved values always have every key).
    pub fn get(&self, name: &str) -> f64 {
        self.0
            .iter()
            .find(|(k, _)| *k == name)
            .map(|(_, v)| *v)
            .unwrap_or(f64::NAN)
    }

    /// The given value of `name`, if any.
    pub fn given(&self, name: &str) -> Option<f64> {
        self.0.iter().find(|(k, _)| *k == name).map(|(_, v)| *v)
    }

    /// Set (or add) `name`.
    pub fn set(&mut self, name: &'static str, v: f64) {
        match self.0.iter_mut().find(|(k, _)| *k == name) {
            Some(slot) => slot.1 = v,
            None => self.0.push((name, v)),
        }
    }
}

/// What the fit knows of the rig when it sets an effect's search ranges.
#[derive(Debug, Clone, Copy)]
pub struct FitContext<'a> {
    /// The plant (with a unit ball mass for a `beam_angle` without one).
    pub plant: &'a PlantModel,
    /// Sample time of the log (s).
    pub ts: f64,
    /// Largest |input| in the log (input units, at least 1e-12).
    pub umax: f64,
    /// Quantum of the beam angle a band acts on, where that angle is measured (rad): the
    /// declared `alpha_quantum` for a family whose beam angle is a state and an output, 0
    /// otherwise (`beam_angle`, whose band acts on the commanded angle; no quantum declared).
    pub angle_quantum: f64,
}

impl FitContext<'_> {
    /// Ball mass (kg) and gravity (m/s^2): force effects scale with the weight m g. The
    /// scaled `hauser` model has a unit mass.
    pub fn ball_weight(&self) -> (f64, f64) {
        match self.plant {
            PlantModel::He2007(p) => (p.m, p.g),
            PlantModel::BeamAngle(p) => (p.m.unwrap_or(1.0), p.g),
            PlantModel::Hauser(p) => (1.0, p.g),
            PlantModel::Yu2009(p) => (p.m, p.g),
        }
    }
}

/// One free parameter of an effect in the fit.
#[derive(Debug, Clone)]
pub struct FitParam {
    /// Key in the effect (`c`, `a1`, ...).
    pub name: &'static str,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// Typical magnitude (finite-difference step, convergence test).
    pub scale: f64,
    /// Starting grid.
    pub grid: Vec<f64>,
    /// The value at which the effect does nothing.
    pub neutral: f64,
    /// A dense scan over which the parameter is searched, the others held, before its
    /// golden section (empty: none). For costs with plateaus and narrow minima, which a
    /// bracket from the coarse grid can miss.
    pub scan: Vec<f64>,
    /// The values the physical effect can have, and what they stand for (`None`: any value
    /// within the bounds). A fitted value outside them is reported as not plausible: the
    /// effect is then standing in for something the catalogue lacks.
    pub plausible: Option<(f64, f64, &'static str)>,
    /// The smallest departure from the neutral value that the log's measurements resolve (0:
    /// no limit). An effect is added only if a parameter's 95 % interval lies further from
    /// its neutral value than this: a band's widths within one count of the beam angle it
    /// acts on are no band the log can show (see [`FitContext::angle_quantum`]).
    pub resolution: f64,
}

impl FitParam {
    /// A parameter without a scan.
    pub fn new(
        name: &'static str,
        lo: f64,
        hi: f64,
        scale: f64,
        grid: Vec<f64>,
        neutral: f64,
    ) -> FitParam {
        FitParam {
            name,
            lo,
            hi,
            scale,
            grid,
            neutral,
            scan: Vec::new(),
            plausible: None,
            resolution: 0.0,
        }
    }

    /// The same parameter with a resolution (see [`FitParam::resolution`]).
    pub fn resolved_to(self, resolution: f64) -> FitParam {
        FitParam { resolution, ..self }
    }

    /// The same parameter with a plausible range (see [`FitParam::plausible`]).
    pub fn plausible(self, lo: f64, hi: f64, why: &'static str) -> FitParam {
        FitParam {
            plausible: Some((lo, hi, why)),
            ..self
        }
    }

    /// Whether the value `v` lies within the measurements' resolution of the neutral value
    /// (see [`FitParam::resolution`]): no interval about it then excludes the neutral value.
    pub fn unresolved(&self, v: f64) -> bool {
        (v - self.neutral).abs() <= self.resolution
    }

    /// Whether the 95 % interval `v +- half_width` lies further from the neutral value than
    /// the resolution.
    pub fn excludes_neutral(&self, v: f64, half_width: f64) -> bool {
        (v - self.neutral).abs() > half_width + self.resolution
    }

    /// Why `v` is not plausible for this parameter, if it is not.
    pub fn implausible(&self, v: f64) -> Option<String> {
        let (lo, hi, why) = self.plausible?;
        (!(lo..=hi).contains(&v)).then(|| {
            format!(
                "{} = {v:.4} is not plausible: {why} gives {} to {}",
                self.name,
                crate::error::num(lo),
                crate::error::num(hi)
            )
        })
    }

    /// Why `v`, at an end of the range searched that is not the neutral value, is no fitted
    /// value of the effect, if it is there (within 0.1 % of the range): the optimum lies
    /// beyond what the effect can be, so the effect is standing in for something else (a
    /// loop that lost the ball, an effect outside the catalogue).
    pub fn at_bound(&self, v: f64) -> Option<String> {
        let tol = 1e-3 * (self.hi - self.lo);
        let end = if (v - self.lo).abs() <= tol && self.lo != self.neutral {
            "lower"
        } else if (self.hi - v).abs() <= tol && self.hi != self.neutral {
            "upper"
        } else {
            return None;
        };
        Some(format!(
            "{} = {v:.4} is at the {end} end of the range searched ({} to {}): the data ask for more than the effect can give",
            self.name,
            crate::error::num(self.lo),
            crate::error::num(self.hi)
        ))
    }
}

/// `n` log-spaced values from `a` to `b`.
pub fn logspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| a * (b / a).powf(i as f64 / (n - 1) as f64))
        .collect()
}

/// An effect of the catalogue, or one registered from outside it: its schema, validation,
/// fit ranges and (for effects outside the catalogue) its dynamics.
pub trait EffectDef: Send + Sync + 'static {
    /// `kind` in the scenario.
    fn kind(&self) -> &'static str;
    /// The keys, in order, with units, ranges and defaults.
    fn params(&self) -> &'static [Param];
    /// One line of physics (FORMATS.md section 2's "meaning").
    fn meaning(&self) -> &'static str;
    /// `Err(reason)` when the effect has no meaning on this plant family.
    fn applies_to(&self, _plant: &PlantModel) -> Result<(), String> {
        Ok(())
    }
    /// Effects of the same group exclude each other in one rig (`"band"`: one band).
    fn exclusive_group(&self) -> Option<&'static str> {
        None
    }
    /// Checks of the values that need the plant or several keys at once (after each key's
    /// range): `Err((key, reason))`.
    fn check_with(&self, _v: &Values, _plant: &PlantModel) -> Result<(), (String, String)> {
        Ok(())
    }
    /// Put the validated values into the rig's effects. Effects outside the catalogue keep
    /// the default, which stores them for [`EffectDef::ball_force`] and
    /// [`EffectDef::beam_torque`].
    fn resolve(&self, v: &Values, e: &mut Effects) -> Result<(), ScenarioError>;
    /// The free parameters the fit searches on this rig, with bounds and a grid; `None`: the
    /// fit does not try the effect here.
    fn fit_ranges(&self, ctx: &FitContext) -> Option<Vec<FitParam>>;
    /// Keys the fit holds at fixed values (with the values).
    fn fit_held(&self) -> &'static [(&'static str, f64)] {
        &[]
    }
    /// The physical signal the effect acts through (for the fit report's evidence).
    fn acts_through(&self) -> &'static str;
    /// Force added to the ball's equation (N, or per unit mass in `hauser`), at state `x`
    /// with the effect's values `p` in schema order. Effects outside the catalogue only.
    fn ball_force(&self, _p: &[f64], _x: &State) -> f64 {
        0.0
    }
    /// Torque added to the beam's equation (N m). Effects outside the catalogue only.
    fn beam_torque(&self, _p: &[f64], _x: &State) -> f64 {
        0.0
    }
}

/// The catalogue. Each arm dispatches to its family's [`EffectDef`]; [`EffectKind::Custom`]
/// holds a registered effect from outside the catalogue.
#[derive(Clone, Copy)]
pub enum EffectKind {
    /// `viscous_ball` ([`smooth`]).
    ViscousBall,
    /// `coulomb_ball` ([`friction`]).
    CoulombBall,
    /// `angle_offset` ([`smooth`]).
    AngleOffset,
    /// `rolling_inertia` ([`smooth`]).
    RollingInertia,
    /// `backlash` ([`band`]).
    Backlash,
    /// `backlash_deadzone` ([`band`]).
    BacklashDeadzone,
    /// `input_delay` ([`input`]).
    InputDelay,
    /// `actuator_lag` ([`input`]).
    ActuatorLag,
    /// `saturation` ([`input`]).
    Saturation,
    /// `ball_sensor` ([`sensor`]).
    BallSensor,
    /// `viscous_beam` ([`smooth`]).
    ViscousBeam,
    /// `coulomb_beam` ([`friction`]).
    CoulombBeam,
    /// `angle_sensor` ([`sensor`]).
    AngleSensor,
    /// `force_terms` ([`terms`]): not in the catalogue the search tries; the fit's
    /// discovery stage writes the terms it finds with it.
    ForceTerms,
    /// An effect registered with [`register`].
    Custom(&'static dyn EffectDef),
}

/// Every catalogue kind, in the order the fit tries them.
pub const CATALOGUE: [EffectKind; 13] = [
    EffectKind::ViscousBall,
    EffectKind::CoulombBall,
    EffectKind::AngleOffset,
    EffectKind::RollingInertia,
    EffectKind::Backlash,
    EffectKind::BacklashDeadzone,
    EffectKind::InputDelay,
    EffectKind::ActuatorLag,
    EffectKind::Saturation,
    EffectKind::BallSensor,
    EffectKind::ViscousBeam,
    EffectKind::CoulombBeam,
    EffectKind::AngleSensor,
];

static REGISTRY: RwLock<Vec<&'static dyn EffectDef>> = RwLock::new(Vec::new());

/// Register an effect from outside the catalogue; from then on scenarios and manifests may
/// name its `kind`, and the fit tries it. Registering the same kind twice is a no-op.
pub fn register(def: &'static dyn EffectDef) -> Result<(), ScenarioError> {
    if CATALOGUE.iter().any(|k| k.name() == def.kind()) {
        return Err(invalid(
            "effect.kind",
            format!(
                "\"{}\" is a catalogue kind and cannot be registered again",
                def.kind()
            ),
        ));
    }
    let mut reg = REGISTRY.write().unwrap_or_else(|e| e.into_inner());
    if !reg.iter().any(|d| d.kind() == def.kind()) {
        reg.push(def);
    }
    Ok(())
}

impl EffectKind {
    /// The effect's definition.
    pub fn def(self) -> &'static dyn EffectDef {
        match self {
            EffectKind::ViscousBall => &smooth::ViscousBall,
            EffectKind::CoulombBall => &friction::CoulombBall,
            EffectKind::AngleOffset => &smooth::AngleOffset,
            EffectKind::RollingInertia => &smooth::RollingInertia,
            EffectKind::Backlash => &band::Backlash,
            EffectKind::BacklashDeadzone => &band::BacklashDeadzone,
            EffectKind::InputDelay => &input::InputDelay,
            EffectKind::ActuatorLag => &input::ActuatorLag,
            EffectKind::Saturation => &input::Saturation,
            EffectKind::BallSensor => &sensor::BallSensor,
            EffectKind::ViscousBeam => &smooth::ViscousBeam,
            EffectKind::CoulombBeam => &friction::CoulombBeam,
            EffectKind::AngleSensor => &sensor::AngleSensor,
            EffectKind::ForceTerms => &terms::ForceTermsDef,
            EffectKind::Custom(d) => d,
        }
    }

    /// `kind` in the scenario.
    pub fn name(self) -> &'static str {
        self.def().kind()
    }

    /// The kind named `name`: a catalogue kind or a registered one.
    pub fn from_name(name: &str) -> Option<EffectKind> {
        if let Some(k) = CATALOGUE.iter().find(|k| k.name() == name) {
            return Some(*k);
        }
        if name == EffectKind::ForceTerms.name() {
            return Some(EffectKind::ForceTerms);
        }
        let reg = REGISTRY.read().unwrap_or_else(|e| e.into_inner());
        reg.iter()
            .find(|d| d.kind() == name)
            .map(|d| EffectKind::Custom(*d))
    }

    /// The catalogue, then the registered kinds.
    pub fn all() -> Vec<EffectKind> {
        let mut v = CATALOGUE.to_vec();
        let reg = REGISTRY.read().unwrap_or_else(|e| e.into_inner());
        v.extend(reg.iter().map(|d| EffectKind::Custom(*d)));
        v
    }

    /// Whether this is one of the two bands.
    pub fn is_band(self) -> bool {
        self.def().exclusive_group() == Some("band")
    }
}

impl PartialEq for EffectKind {
    fn eq(&self, other: &Self) -> bool {
        self.name() == other.name()
    }
}

impl std::fmt::Debug for EffectKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// `[[effect]]`: a kind and its keys, as written in a scenario, a manifest or a fit report's
/// model. Parsing checks the keys against the kind's schema (unknown or missing keys, a
/// value that is not a number); the ranges are checked by [`resolve_effects`].
#[derive(Debug, Clone, PartialEq)]
pub struct EffectSpec {
    /// The kind.
    pub kind: EffectKind,
    /// The given keys, in schema order.
    pub values: Values,
}

impl EffectSpec {
    /// An effect with these keys (which must be the kind's).
    pub fn new(kind: EffectKind, values: &[(&'static str, f64)]) -> EffectSpec {
        EffectSpec {
            kind,
            values: Values(values.to_vec()),
        }
    }

    /// The value of `key` (the default when omitted).
    pub fn get(&self, key: &str) -> f64 {
        match self.values.given(key) {
            Some(v) => v,
            None => self
                .kind
                .def()
                .params()
                .iter()
                .find(|p| p.name == key)
                .and_then(|p| p.default)
                .unwrap_or(f64::NAN),
        }
    }

    /// The keys in schema order with defaults filled, each checked against its range
    /// (`path` is the effect's dotted path, e.g. `effect.2`).
    pub fn checked_values(&self, path: &str) -> Result<Values, ScenarioError> {
        let mut out = Values::default();
        for p in self.kind.def().params() {
            let v = match (self.values.given(p.name), p.default) {
                (Some(v), _) | (None, Some(v)) => v,
                (None, None) => {
                    return Err(invalid(format!("{path}.{}", p.name), "missing"));
                }
            };
            out.0
                .push((p.name, p.check(&format!("{path}.{}", p.name), v)?));
        }
        Ok(out)
    }
}

impl Serialize for EffectSpec {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(Some(1 + self.values.0.len()))?;
        m.serialize_entry("kind", self.kind.name())?;
        for (k, v) in &self.values.0 {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

/// A key's value as written: a number (NaN and infinities included, for the range checks
/// to name them), a string, or something else (described for the error).
enum Scalar {
    Num(f64),
    Str(String),
    Other(&'static str),
}

impl<'de> Deserialize<'de> for Scalar {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = Scalar;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number or a string")
            }
            fn visit_f64<E>(self, v: f64) -> Result<Scalar, E> {
                Ok(Scalar::Num(v))
            }
            fn visit_i64<E>(self, v: i64) -> Result<Scalar, E> {
                Ok(Scalar::Num(v as f64))
            }
            fn visit_u64<E>(self, v: u64) -> Result<Scalar, E> {
                Ok(Scalar::Num(v as f64))
            }
            fn visit_str<E>(self, v: &str) -> Result<Scalar, E> {
                Ok(Scalar::Str(v.to_string()))
            }
            fn visit_bool<E>(self, _: bool) -> Result<Scalar, E> {
                Ok(Scalar::Other("a boolean"))
            }
            fn visit_unit<E>(self) -> Result<Scalar, E> {
                Ok(Scalar::Other("null"))
            }
            fn visit_none<E>(self) -> Result<Scalar, E> {
                Ok(Scalar::Other("null"))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut a: A) -> Result<Scalar, A::Error> {
                while a.next_element::<serde::de::IgnoredAny>()?.is_some() {}
                Ok(Scalar::Other("an array"))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, mut a: A) -> Result<Scalar, A::Error> {
                while a
                    .next_entry::<serde::de::IgnoredAny, serde::de::IgnoredAny>()?
                    .is_some()
                {}
                Ok(Scalar::Other("a table"))
            }
        }
        d.deserialize_any(V)
    }
}

impl<'de> Deserialize<'de> for EffectSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error as _;
        let raw = std::collections::BTreeMap::<String, Scalar>::deserialize(d)?;
        let kind_name = match raw.get("kind") {
            Some(Scalar::Str(s)) => s.clone(),
            Some(Scalar::Num(v)) => {
                return Err(D::Error::custom(format!(
                    "effect `kind` must be a string, got {v}"
                )))
            }
            Some(Scalar::Other(what)) => {
                return Err(D::Error::custom(format!(
                    "effect `kind` must be a string, got {what}"
                )))
            }
            None => return Err(D::Error::custom("missing field `kind`")),
        };
        let Some(kind) = EffectKind::from_name(&kind_name) else {
            let names: Vec<String> = EffectKind::all()
                .iter()
                .chain([EffectKind::ForceTerms].iter())
                .map(|k| format!("`{}`", k.name()))
                .collect();
            return Err(D::Error::custom(format!(
                "unknown variant `{kind_name}`, expected one of {}",
                names.join(", ")
            )));
        };
        let params = kind.def().params();
        for key in raw.keys() {
            if key != "kind" && !params.iter().any(|p| p.name == key) {
                let expected: Vec<String> =
                    params.iter().map(|p| format!("`{}`", p.name)).collect();
                return Err(D::Error::custom(format!(
                    "unknown field `{key}` of effect `{kind_name}`, expected {}",
                    expected.join(", ")
                )));
            }
        }
        let mut values = Values::default();
        for p in params {
            match raw.get(p.name) {
                None if p.default.is_some() => {}
                None => {
                    return Err(D::Error::custom(format!(
                        "missing field `{}` of effect `{kind_name}`",
                        p.name
                    )))
                }
                Some(Scalar::Num(x)) => values.0.push((p.name, *x)),
                Some(Scalar::Str(v)) => {
                    return Err(D::Error::custom(format!(
                        "effect `{kind_name}`: `{}` must be a number, got \"{v}\"",
                        p.name
                    )))
                }
                Some(Scalar::Other(what)) => {
                    return Err(D::Error::custom(format!(
                        "effect `{kind_name}`: `{}` must be a number, got {what}",
                        p.name
                    )))
                }
            }
        }
        Ok(EffectSpec { kind, values })
    }
}

/// An effect from outside the catalogue in a rig: its definition and its values.
#[derive(Clone, Copy)]
pub struct CustomEffect {
    /// The definition.
    pub def: &'static dyn EffectDef,
    /// Values in schema order (the first `n`).
    pub p: [f64; CUSTOM_PARAMS_MAX],
    /// Number of values.
    pub n: usize,
}

/// Most keys an effect from outside the catalogue may have.
pub const CUSTOM_PARAMS_MAX: usize = 8;
/// Most effects from outside the catalogue in one rig.
pub const CUSTOM_MAX: usize = 4;

impl CustomEffect {
    /// The values.
    pub fn values(&self) -> &[f64] {
        &self.p[..self.n]
    }
}

impl PartialEq for CustomEffect {
    fn eq(&self, other: &Self) -> bool {
        self.def.kind() == other.def.kind() && self.values() == other.values()
    }
}

impl std::fmt::Debug for CustomEffect {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}{:?}", self.def.kind(), self.values())
    }
}

/// Resolved effects of a rig, the form the right-hand side reads. Absent effects hold their
/// neutral value.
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
    /// The sensor map (`ball_sensor`, `angle_sensor`).
    pub sensor: sensor::SensorMap,
    /// Effects from outside the catalogue (the first `n_custom`).
    pub custom: [Option<CustomEffect>; CUSTOM_MAX],
    /// Number of effects from outside the catalogue.
    pub n_custom: usize,
    /// `force_terms`: named terms found beyond the catalogue.
    pub terms: Option<terms::ForceTerms>,
}

impl Default for Effects {
    fn default() -> Self {
        Effects {
            viscous_ball: smooth::NEUTRAL_VISCOUS,
            coulomb_ball: None,
            viscous_beam: smooth::NEUTRAL_VISCOUS,
            coulomb_beam: None,
            angle_offset: smooth::NEUTRAL_OFFSET,
            rolling_inertia: smooth::NEUTRAL_ROLLING_RATIO,
            band: None,
            input_delay: input::NEUTRAL_DELAY,
            actuator_lag: None,
            saturation: None,
            sensor: sensor::SensorMap::default(),
            custom: [None; CUSTOM_MAX],
            n_custom: 0,
            terms: None,
        }
    }
}

impl Effects {
    /// The effects from outside the catalogue.
    #[inline]
    pub fn customs(&self) -> impl Iterator<Item = &CustomEffect> {
        self.custom[..self.n_custom].iter().flatten()
    }

    /// Store an effect from outside the catalogue.
    pub fn push_custom(
        &mut self,
        def: &'static dyn EffectDef,
        v: &Values,
    ) -> Result<(), ScenarioError> {
        if self.n_custom >= CUSTOM_MAX || v.0.len() > CUSTOM_PARAMS_MAX {
            return Err(invalid(
                "effect",
                format!(
                    "at most {CUSTOM_MAX} effects outside the catalogue with {CUSTOM_PARAMS_MAX} keys each (\"{}\")",
                    def.kind()
                ),
            ));
        }
        let mut p = [0.0; CUSTOM_PARAMS_MAX];
        for (slot, (_, x)) in p.iter_mut().zip(&v.0) {
            *slot = *x;
        }
        self.custom[self.n_custom] = Some(CustomEffect {
            def,
            p,
            n: v.0.len(),
        });
        self.n_custom += 1;
        Ok(())
    }
}

/// Resolve the `[[effect]]` list for a plant: ranges checked (errors name `effect.{i}.{key}`
/// and the value), one band and one of every other kind, each effect applicable to the
/// plant family.
pub fn resolve_effects(plant: &PlantModel, list: &[EffectSpec]) -> crate::Result<Effects> {
    let mut e = Effects::default();
    let mut seen: Vec<(&'static str, Option<&'static str>)> = Vec::new();
    for (i, spec) in list.iter().enumerate() {
        let def = spec.kind.def();
        let kind = def.kind();
        let group = def.exclusive_group();
        if seen
            .iter()
            .any(|(k, g)| *k == kind || (group.is_some() && *g == group))
        {
            return Err(invalid(
                format!("effect.{i}.kind"),
                format!("\"{kind}\" conflicts with an earlier effect of the same kind (one band and one of each other kind)"),
            )
            .into());
        }
        seen.push((kind, group));
        let values = spec.checked_values(&format!("effect.{i}"))?;
        if let Err((key, reason)) = def.check_with(&values, plant) {
            return Err(invalid(format!("effect.{i}.{key}"), reason).into());
        }
        def.resolve(&values, &mut e)?;
        if let Err(reason) = def.applies_to(plant) {
            return Err(invalid(format!("effect.{i}.kind"), reason).into());
        }
    }
    Ok(e)
}

/// The error text of an effect that does not apply to a plant family.
pub(crate) fn not_for(kind: &str, family: &str, why: &str) -> String {
    format!("\"{kind}\" does not apply to plant model \"{family}\" ({why})")
}

#[cfg(test)]
mod tests {
    use super::FitParam;

    #[test]
    fn a_value_at_an_end_of_the_range_is_flagged_unless_that_end_is_neutral() {
        let p = FitParam::new("tau", 0.0, 1.0, 0.01, vec![0.01], 0.0);
        let why = p.at_bound(1.0).expect("at the upper end");
        assert!(why.contains("tau = 1.0000 is at the upper end"), "{why}");
        assert!(p.at_bound(0.9995).is_some());
        assert!(p.at_bound(0.99).is_none());
        // The lower end is the neutral value: an effect fitted there does nothing.
        assert!(p.at_bound(0.0).is_none());
        let s = FitParam::new("scale", 0.5, 2.0, 0.01, vec![1.0], 1.0);
        assert!(s.at_bound(0.5).unwrap().contains("lower end"));
    }
}
