//! Sensor effects: `ball_sensor` (measured ball position = scale x + offset) and
//! `angle_sensor` (measured beam angle = scale alpha). They act on the outputs by role
//! ([`Role`]), whatever the plant family calls its states (`x`, `q1`, `r`; `alpha`, `q2`).

use super::{EffectDef, Effects, FitContext, FitParam, Param, ParamRange, Values};
use crate::error::ScenarioError;
use crate::plant::{PlantModel, Role};

/// The map from the states to what the sensors read (before noise and quantisation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorMap {
    /// `ball_sensor.offset` (m), 0 when absent.
    pub ball_offset: f64,
    /// `ball_sensor.scale`, 1 when absent.
    pub ball_scale: f64,
    /// `angle_sensor.scale`, 1 when absent.
    pub angle_scale: f64,
    /// `force_terms.sensor_x2` (1/m): the ball sensor reads `+ c x^2` more (0 when absent).
    pub ball_x2: f64,
    /// `force_terms.sensor_x3` (1/m^2): the ball sensor reads `+ c x^3` more.
    pub ball_x3: f64,
}

impl Default for SensorMap {
    fn default() -> Self {
        SensorMap {
            ball_offset: 0.0,
            ball_scale: 1.0,
            angle_scale: 1.0,
            ball_x2: 0.0,
            ball_x3: 0.0,
        }
    }
}

impl SensorMap {
    /// (scale, offset) of the sensor of a role.
    #[inline]
    pub fn gain(&self, role: Role) -> (f64, f64) {
        match role {
            Role::Ball => (self.ball_scale, self.ball_offset),
            Role::Beam => (self.angle_scale, 0.0),
        }
    }

    /// What the sensor of `role` reads for the position `v`.
    #[inline]
    pub fn measure(&self, role: Role, v: f64) -> f64 {
        let (s, o) = self.gain(role);
        match role {
            Role::Ball if self.nonlinear() => {
                s * v + o + self.ball_x2 * v * v + self.ball_x3 * v * v * v
            }
            _ => s * v + o,
        }
    }

    /// Whether the ball sensor has a nonlinear error (`force_terms` sensor terms).
    #[inline]
    fn nonlinear(&self) -> bool {
        self.ball_x2 != 0.0 || self.ball_x3 != 0.0
    }

    /// The position behind a reading `y` of the sensor of `role`.
    #[inline]
    pub fn unmeasure(&self, role: Role, y: f64) -> f64 {
        let (s, o) = self.gain(role);
        let mut v = (y - o) / s;
        if role == Role::Ball && self.nonlinear() {
            // Newton on the polynomial from the linear reading (a few steps: the error terms
            // are small corrections); kept at the linear reading if it does not converge.
            let lin = v;
            for _ in 0..20 {
                let f = self.measure(role, v) - y;
                let d = s + 2.0 * self.ball_x2 * v + 3.0 * self.ball_x3 * v * v;
                if d == 0.0 || !d.is_finite() {
                    return lin;
                }
                let step = f / d;
                v -= step;
                if step.abs() <= 1e-15 * (1.0 + v.abs()) {
                    return v;
                }
            }
            if !v.is_finite() {
                return lin;
            }
        }
        v
    }
}

/// `ball_sensor`.
pub struct BallSensor;

impl EffectDef for BallSensor {
    fn kind(&self) -> &'static str {
        "ball_sensor"
    }
    fn params(&self) -> &'static [Param] {
        const P: &[Param] = &[
            Param::optional(
                "offset",
                "m",
                "zero offset of the position sensor",
                ParamRange::Finite,
                0.0,
            ),
            Param::optional(
                "scale",
                "",
                "gain of the position sensor",
                ParamRange::NonZero,
                1.0,
            ),
        ];
        P
    }
    fn meaning(&self) -> &'static str {
        "measured x = scale x + offset"
    }
    fn resolve(&self, v: &Values, e: &mut Effects) -> Result<(), ScenarioError> {
        e.sensor.ball_offset = v.get("offset");
        e.sensor.ball_scale = v.get("scale");
        Ok(())
    }
    fn fit_ranges(&self, _ctx: &FitContext) -> Option<Vec<FitParam>> {
        Some(vec![
            FitParam::new("offset", -0.1, 0.1, 1e-3, vec![-0.01, 0.0, 0.01], 0.0),
            FitParam::new("scale", 0.5, 2.0, 0.01, vec![0.9, 1.0, 1.1], 1.0).plausible(
                0.8,
                1.25,
                "a calibrated position sensor (a gain error of 20 % at most)",
            ),
        ])
    }
    fn acts_through(&self) -> &'static str {
        "the measured ball position"
    }
}

/// `angle_sensor`.
pub struct AngleSensor;

impl EffectDef for AngleSensor {
    fn kind(&self) -> &'static str {
        "angle_sensor"
    }
    fn params(&self) -> &'static [Param] {
        const P: &[Param] = &[Param::required(
            "scale",
            "",
            "gain of the angle sensor",
            ParamRange::NonZero,
        )];
        P
    }
    fn meaning(&self) -> &'static str {
        "measured alpha = scale alpha (an offset is `angle_offset`)"
    }
    fn applies_to(&self, plant: &PlantModel) -> Result<(), String> {
        super::friction::needs_beam(self.kind(), plant)
    }
    fn resolve(&self, v: &Values, e: &mut Effects) -> Result<(), ScenarioError> {
        e.sensor.angle_scale = v.get("scale");
        Ok(())
    }
    fn fit_ranges(&self, ctx: &FitContext) -> Option<Vec<FitParam>> {
        ctx.plant.beam_inertia_and_gain()?;
        Some(vec![FitParam::new(
            "scale",
            0.3,
            3.0,
            0.01,
            vec![0.8, 0.9, 1.1, 1.25],
            1.0,
        )
        .plausible(
            0.8,
            1.25,
            "a calibrated angle sensor (a gain error of 20 % at most)",
        )])
    }
    fn acts_through(&self) -> &'static str {
        "the measured beam angle"
    }
}
