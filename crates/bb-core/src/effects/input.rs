//! The input path: controller output -> `input_delay` (exact: the held value switches at
//! `k Ts + delay`, a segment boundary of the loop) -> `saturation` -> `actuator_lag` (one
//! extra state) -> plant.

use super::{EffectDef, Effects, FitContext, FitParam, Param, ParamRange, Values};
use crate::error::ScenarioError;

/// Delay of an absent `input_delay` (s).
pub const NEUTRAL_DELAY: f64 = 0.0;

/// Input after the saturation.
#[inline]
pub fn saturate(e: &Effects, u: f64) -> f64 {
    match e.saturation {
        Some(l) => u.clamp(-l, l),
        None => u,
    }
}

/// The lag state at every sample of a log sampled every `ts` with inputs `u` held between
/// samples: the exact ZOH response of the lag to the delayed (by a whole number of samples,
/// the nearest) and saturated input, starting from 0. `None` without a lag.
pub fn lag_history(e: &Effects, u: &[f64], ts: f64) -> Option<Vec<f64>> {
    let tau = e.actuator_lag?;
    let n = u.len();
    let a = (-ts / tau).exp();
    let d = (e.input_delay / ts).round() as usize;
    let mut s = vec![0.0; n];
    for k in 1..n {
        let uk = if k > d { u[k - 1 - d] } else { u[0] };
        s[k] = a * s[k - 1] + (1.0 - a) * saturate(e, uk);
    }
    Some(s)
}

/// `input_delay`.
pub struct InputDelay;

impl EffectDef for InputDelay {
    fn kind(&self) -> &'static str {
        "input_delay"
    }
    fn params(&self) -> &'static [Param] {
        const P: &[Param] = &[Param::required(
            "delay",
            "s",
            "transport delay of the input",
            ParamRange::NonNegative,
        )];
        P
    }
    fn meaning(&self) -> &'static str {
        "the plant receives the logged input delayed by `delay` (not a multiple of the sample time in general)"
    }
    fn resolve(&self, v: &Values, e: &mut Effects) -> Result<(), ScenarioError> {
        e.input_delay = v.get("delay");
        Ok(())
    }
    fn fit_ranges(&self, ctx: &FitContext) -> Option<Vec<FitParam>> {
        let ts = ctx.ts;
        Some(vec![FitParam::new(
            "delay",
            0.0,
            5.0 * ts,
            0.1 * ts,
            vec![0.2 * ts, 0.5 * ts, ts, 1.5 * ts, 2.0 * ts, 3.0 * ts],
            NEUTRAL_DELAY,
        )])
    }
    fn acts_through(&self) -> &'static str {
        "the input lagged in time"
    }
}

/// `actuator_lag`.
pub struct ActuatorLag;

impl EffectDef for ActuatorLag {
    fn kind(&self) -> &'static str {
        "actuator_lag"
    }
    fn params(&self) -> &'static [Param] {
        const P: &[Param] = &[Param::required(
            "tau",
            "s",
            "time constant of the first-order lag",
            ParamRange::Positive,
        )];
        P
    }
    fn meaning(&self) -> &'static str {
        "first-order lag between the logged input and the applied one"
    }
    fn resolve(&self, v: &Values, e: &mut Effects) -> Result<(), ScenarioError> {
        e.actuator_lag = Some(v.get("tau"));
        Ok(())
    }
    fn fit_ranges(&self, ctx: &FitContext) -> Option<Vec<FitParam>> {
        let ts = ctx.ts;
        Some(vec![FitParam::new(
            "tau",
            1e-4,
            20.0 * ts,
            0.1 * ts,
            super::logspace(0.05 * ts, 5.0 * ts, 6),
            0.0,
        )])
    }
    fn acts_through(&self) -> &'static str {
        "the input filtered"
    }
}

/// `saturation`.
pub struct Saturation;

impl EffectDef for Saturation {
    fn kind(&self) -> &'static str {
        "saturation"
    }
    fn params(&self) -> &'static [Param] {
        const P: &[Param] = &[Param::required(
            "limit",
            "input units",
            "the applied input is clipped to [-limit, limit]",
            ParamRange::Positive,
        )];
        P
    }
    fn meaning(&self) -> &'static str {
        "the applied input is clipped to [-limit, limit]"
    }
    fn resolve(&self, v: &Values, e: &mut Effects) -> Result<(), ScenarioError> {
        e.saturation = Some(v.get("limit"));
        Ok(())
    }
    fn fit_ranges(&self, ctx: &FitContext) -> Option<Vec<FitParam>> {
        let umax = ctx.umax;
        Some(vec![FitParam::new(
            "limit",
            0.05 * umax,
            umax,
            0.05 * umax,
            vec![0.3 * umax, 0.5 * umax, 0.7 * umax, 0.85 * umax, 0.95 * umax],
            umax,
        )])
    }
    fn acts_through(&self) -> &'static str {
        "the clipped input"
    }
}
