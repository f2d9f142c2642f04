//! Raw scenario file -> validated [`Scenario`]: defaults filled, ranges checked, controllers
//! designed. Every error names the field path and the offending value.

use super::file::*;
pub use crate::controller::ControllerInfo;
use crate::controller::{resolve_controller, ControllerModel};
use crate::error::{check_finite, check_positive, check_sensor_level, invalid, Error, Result};
use crate::integrate::{Dopri5, IntegratorModel, Rk4, State, NX_MAX};
use crate::plant::PlantModel;
use crate::rig::Rig;
use crate::signal::Signal;
use std::path::{Path, PathBuf};

/// Integration and logging options (`[sim]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimOptions {
    /// End time (s).
    pub t_end: f64,
    /// The integrator with its settings.
    pub integrator: IntegratorModel,
    /// Logging interval (s).
    pub log_dt: f64,
    /// Chattering limit: events allowed within one sample.
    pub max_events_per_sample: usize,
    /// Step budget of a run (`sim.max_steps`).
    pub max_steps: u64,
}

/// Default of `sim.max_steps`.
pub const DEFAULT_MAX_STEPS: u64 = 100_000_000;
/// Largest `sim.max_points` accepted.
pub const MAX_MAX_POINTS: u64 = 100_000_000;
/// Default of `sim.max_points`.
pub const DEFAULT_MAX_POINTS: u64 = 10_000_000;

/// Quantisation and noise of the measured positions (`[sensors]`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sensors {
    /// Quantum of x (m), 0 for none.
    pub x_quantum: f64,
    /// Quantum of alpha (rad), 0 for none.
    pub alpha_quantum: f64,
    /// Noise standard deviation of x (m).
    pub x_noise_std: f64,
    /// Noise standard deviation of alpha (rad).
    pub alpha_noise_std: f64,
    /// Seed of the noise stream.
    pub seed: u64,
}

/// `[analysis] limit_cycle`.
#[derive(Debug, Clone, PartialEq)]
pub struct LimitCycleOptions {
    /// Signal name.
    pub signal: String,
    /// Index of the signal in the state.
    pub index: usize,
    /// Window (s).
    pub window: [f64; 2],
}

/// A validated scenario, ready to simulate.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// The file as parsed (for round trips and overrides).
    pub file: ScenarioFile,
    /// Name of the source (file name or `<string>`).
    pub name: String,
    /// The plant with its effects.
    pub rig: Rig,
    /// Closed-loop controller, if any.
    pub controller: Option<ControllerModel>,
    /// Resolved controller information.
    pub controller_info: Option<ControllerInfo>,
    /// Open-loop input signal, if any.
    pub input: Option<Signal>,
    /// Sample time of the loop (controller or open-loop input), s.
    pub sample_time: f64,
    /// Reference of x.
    pub reference: Signal,
    /// Initial state.
    pub initial: State,
    /// Integration options.
    pub sim: SimOptions,
    /// Sensor model.
    pub sensors: Sensors,
    /// Limit-cycle analysis, if requested.
    pub limit_cycle: Option<LimitCycleOptions>,
    /// Folder that relative paths inside the scenario (`reference.path`, `input.path`) are
    /// resolved against: the scenario file's folder (`None`: the working directory).
    pub base_dir: Option<PathBuf>,
}

/// Validate a `[plant]` table (see [`PlantSpec::resolve`]).
pub(crate) fn resolve_plant(p: &PlantSpec) -> Result<PlantModel> {
    p.resolve()
}

/// The catalogue `kind` of an effect.
pub fn effect_kind(e: &EffectSpec) -> &'static str {
    e.kind.name()
}

pub use crate::effects::resolve_effects;
use crate::plant::opt_pos;

fn signal_from_spec(
    spec: &SignalSpec,
    path: &str,
    base: Option<&Path>,
) -> Result<(Signal, Option<f64>)> {
    Ok(match spec {
        SignalSpec::Constant { value, sample_time } => (
            Signal::Constant(check_finite(&format!("{path}.value"), *value)?),
            *sample_time,
        ),
        SignalSpec::Square {
            amplitude,
            period,
            sample_time,
        } => (
            Signal::Square {
                amplitude: check_finite(&format!("{path}.amplitude"), *amplitude)?,
                period: check_positive(&format!("{path}.period"), *period)?,
            },
            *sample_time,
        ),
        SignalSpec::Steps {
            times,
            values,
            sample_time,
        } => {
            if times.len() != values.len() {
                return Err(invalid(
                    format!("{path}.values"),
                    format!("has {} entries but times has {}", values.len(), times.len()),
                )
                .into());
            }
            for (i, t) in times.iter().enumerate() {
                check_finite(&format!("{path}.times.{i}"), *t)?;
                if i > 0 && *t <= times[i - 1] {
                    return Err(invalid(
                        format!("{path}.times.{i}"),
                        format!("must be increasing, got {t} after {}", times[i - 1]),
                    )
                    .into());
                }
            }
            for (i, v) in values.iter().enumerate() {
                check_finite(&format!("{path}.values.{i}"), *v)?;
            }
            (
                Signal::Steps {
                    times: times.clone(),
                    values: values.clone(),
                },
                *sample_time,
            )
        }
        SignalSpec::Sine {
            amplitude,
            frequency_rad_s,
            sample_time,
        } => (
            Signal::Sine {
                amplitude: check_finite(&format!("{path}.amplitude"), *amplitude)?,
                frequency_rad_s: check_finite(
                    &format!("{path}.frequency_rad_s"),
                    *frequency_rad_s,
                )?,
            },
            *sample_time,
        ),
        SignalSpec::File {
            path: fpath,
            sample_time,
        } => {
            let full = match base {
                Some(b) => b.join(fpath),
                None => PathBuf::from(fpath),
            };
            let (t, v) = crate::data::read_two_columns(&full)?;
            (Signal::Table { t, v }, *sample_time)
        }
    })
}

impl Scenario {
    /// Parse and validate a scenario from TOML text. `name` is used in messages; relative
    /// paths inside the scenario are resolved against `base_dir`.
    pub fn from_toml_str(text: &str, name: &str, base_dir: Option<&Path>) -> Result<Scenario> {
        let file: ScenarioFile =
            toml::from_str(text).map_err(|e| crate::error::ScenarioError::Parse {
                source_name: name.to_string(),
                message: e.to_string().trim_end().to_string(),
            })?;
        Scenario::from_file(file, name, base_dir)
    }

    /// Load and validate a scenario file.
    pub fn load(path: &Path) -> Result<Scenario> {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.display().to_string(),
            source,
        })?;
        let name = path.file_name().map_or_else(
            || path.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        Scenario::from_toml_str(&text, &name, path.parent())
    }

    /// A copy with parameters replaced by dotted path (`effect.0.a2`, `plant.m`,
    /// `controller.K.0`), validated again exactly like a file, so an override can never
    /// bypass a range check. A missing key of a table is added; array indices must exist.
    pub fn with_overrides(&self, overrides: &[(&str, toml::Value)]) -> Result<Scenario> {
        let mut root =
            toml::Value::try_from(&self.file).map_err(|e| crate::error::ScenarioError::Parse {
                source_name: self.name.clone(),
                message: e.to_string(),
            })?;
        for (path, value) in overrides {
            set_path(&mut root, path, value.clone())?;
        }
        let file: ScenarioFile =
            root.try_into()
                .map_err(|e: toml::de::Error| crate::error::ScenarioError::Parse {
                    source_name: format!("{} (after overrides)", self.name),
                    message: e.to_string().trim_end().to_string(),
                })?;
        // Relative paths resolve against the scenario's folder, as when it was loaded.
        let mut sc = Scenario::from_file(file, &self.name, self.base_dir.as_deref())?;
        if sc.input.is_none() {
            sc.input = self.input.clone();
        }
        Ok(sc)
    }

    /// The scenario file as TOML text (round trip of [`Scenario::from_toml_str`]).
    pub fn to_toml(&self) -> String {
        toml::to_string(&self.file).unwrap_or_default()
    }

    /// The scenario as resolved, in the file's TOML keys (what `--set` and
    /// [`Scenario::with_overrides`] address): the plant's and every effect's keys with their
    /// defaults filled in, the integrator's settings, the log interval and the budgets; then,
    /// as comments, what the controller's design resolved to (gain, sample time, poles).
    /// Loading the text gives the same scenario.
    pub fn resolved_toml(&self) -> String {
        let mut f = self.file.clone();
        f.plant = self.rig.plant.resolved_spec();
        for (i, e) in f.effect.iter_mut().enumerate() {
            if let Ok(v) = e.checked_values(&format!("effect.{i}")) {
                e.values = v;
            }
        }
        let sim = &mut f.sim;
        match &self.sim.integrator {
            crate::integrate::IntegratorModel::Rk4(r) => {
                sim.integrator = Some("rk4".into());
                sim.dt = Some(r.dt);
            }
            crate::integrate::IntegratorModel::Dopri5(d) => {
                sim.integrator = Some("dopri5".into());
                sim.rtol = Some(d.rtol);
                sim.atol = Some(d.atol);
                sim.h_max = d.h_max.is_finite().then_some(d.h_max);
            }
        }
        sim.log_dt = Some(self.sim.log_dt);
        sim.max_events_per_sample = Some(self.sim.max_events_per_sample);
        sim.max_steps = Some(self.sim.max_steps);
        sim.max_points = Some(sim.max_points.unwrap_or(DEFAULT_MAX_POINTS));
        let mut out = String::from(
            "# The scenario as resolved: every key as --set addresses it, defaults filled in.\n",
        );
        out.push_str(&toml::to_string(&f).unwrap_or_default());
        if let Some(c) = &self.controller_info {
            out.push_str("\n# The controller as designed:\n");
            match c.sample_time {
                Some(t) => out.push_str(&format!("#   sample time {t} s\n")),
                None => out.push_str("#   continuous-time law\n"),
            }
            if !c.k.is_empty() {
                let k: Vec<String> = c.k.iter().map(|v| format!("{v}")).collect();
                out.push_str(&format!("#   K = [{}]\n", k.join(", ")));
            }
            if let Some(d) = &c.design_poles_s {
                let p: Vec<String> = d
                    .iter()
                    .map(|p| format!("{:.6}{:+.6}j", p.re, p.im))
                    .collect();
                out.push_str(&format!("#   design poles (s-plane) {}\n", p.join(", ")));
            }
            if c.closed_loop_poles_s.iter().any(|p| !p.re.is_finite()) {
                out.push_str("#   closed-loop poles (s-plane): not computable (the sampled loop matrix is not finite or its eigenvalues do not converge: check the plant's parameters and the sample time)\n");
            } else if !c.closed_loop_poles_s.is_empty() {
                let p: Vec<String> = c
                    .closed_loop_poles_s
                    .iter()
                    .map(|p| format!("{:.6}{:+.6}j", p.re, p.im))
                    .collect();
                out.push_str(&format!(
                    "#   closed-loop poles (s-plane) {}\n",
                    p.join(", ")
                ));
            }
        }
        out
    }

    /// The unit of a parameter addressed by dotted path (`effect.0.a2` -> `rad`, from the
    /// catalogue's schema), for labels; `"1"` for a dimensionless gain, `"?"` if unknown.
    pub fn unit_of(&self, path: &str) -> &'static str {
        let parts: Vec<&str> = path.split('.').collect();
        match parts.as_slice() {
            ["effect", i, key] => i
                .parse::<usize>()
                .ok()
                .and_then(|i| self.file.effect.get(i))
                .and_then(|e| e.kind.def().params().iter().find(|p| p.name == *key))
                .map_or("?", |p| p.unit),
            ["reference", "value" | "amplitude" | "offset"] => "m",
            ["reference", "period"] | ["controller", "sample_time"] => "s",
            ["sim", "t_end" | "dt" | "h_max" | "log_dt"] => "s",
            ["initial", "state", i] => i
                .parse::<usize>()
                .ok()
                .and_then(|i| self.rig.state_names().get(i).copied())
                .map_or("?", |n| match n {
                    "x" | "r" | "q1" => "m",
                    "xd" | "rd" | "q1d" => "m/s",
                    "alpha" | "q2" => "rad",
                    "ad" | "q2d" => "rad/s",
                    _ => "?",
                }),
            ["controller", "K", _] | ["controller", "kpm" | "kdm" | "kpb" | "kdb"] => "1",
            ["plant", "m" | "M" | "mb"] => "kg",
            ["plant", "g"] => "m/s^2",
            ["plant", "r" | "L" | "d" | "x_limit"] => "m",
            ["plant", "J" | "Ib" | "Iw" | "J_eq"] => "kg m^2",
            _ => "?",
        }
    }

    /// Validate a parsed file.
    pub fn from_file(file: ScenarioFile, name: &str, base_dir: Option<&Path>) -> Result<Scenario> {
        let plant = resolve_plant(&file.plant)?;
        let effects = resolve_effects(&plant, &file.effect)?;
        let rig = Rig { plant, effects };
        let nx_plant = plant.nx();

        // Controller or open-loop input.
        let (controller, controller_info, input, sample_time) = match (
            &file.controller,
            &file.input,
        ) {
            (Some(_), Some(_)) => {
                return Err(invalid(
                    "input",
                    "a scenario has either [controller] or [input], not both",
                )
                .into())
            }
            (None, None) => {
                return Err(invalid(
                    "controller",
                    "missing: give [controller] or an open-loop [input]",
                )
                .into())
            }
            (Some(c), None) => {
                let (ctrl, info) = resolve_controller(c, &rig)?;
                let ts = match info.sample_time {
                    Some(ts) => ts,
                    None => {
                        if rig.effects.input_delay > 0.0 {
                            return Err(invalid(
                                    "controller.sample_time",
                                    format!("missing: an input_delay ({} s) acts on a held input; give the {} law a sample_time", rig.effects.input_delay, info.kind),
                                )
                                .into());
                        }
                        match file.sim.log_dt {
                                Some(dt) => check_positive("sim.log_dt", dt)?,
                                None => {
                                    return Err(invalid(
                                        "sim.log_dt",
                                        format!("missing: the continuous-time {} law has no sample time to log at", info.kind),
                                    )
                                    .into())
                                }
                            }
                    }
                };
                (Some(ctrl), Some(info), None, ts)
            }
            (None, Some(spec)) => {
                let (sig, ts) = signal_from_spec(spec, "input", base_dir)?;
                let ts = match ts {
                    Some(ts) => check_positive("input.sample_time", ts)?,
                    None => {
                        return Err(invalid(
                            "input.sample_time",
                            "missing: the open-loop input is held over sample_time",
                        )
                        .into())
                    }
                };
                (None, None, Some(sig), ts)
            }
        };

        let reference = match &file.reference {
            None => Signal::Constant(0.0),
            Some(spec) => {
                let (sig, ts) = signal_from_spec(spec, "reference", base_dir)?;
                if ts.is_some() {
                    return Err(invalid(
                        "reference.sample_time",
                        "not allowed: the reference is read at the controller's sample instants",
                    )
                    .into());
                }
                sig
            }
        };

        if let Some(law) = controller.as_ref().and_then(|c| c.law()) {
            if matches!(
                law,
                crate::controller::Law::IdaPbc(_) | crate::controller::Law::IiOscillator(_)
            ) && reference != Signal::Constant(0.0)
            {
                return Err(invalid(
                    "reference",
                    format!("{} has no set-point (it regulates the origin or an orbit); remove [reference]", law.kind()),
                )
                .into());
            }
        }

        let mut initial = State::zeros();
        let init_state = match &file.initial {
            None => None,
            Some(InitialSpec {
                state: Some(_),
                momenta: Some(_),
            }) => {
                return Err(invalid(
                    "initial.momenta",
                    "give either initial.state or initial.momenta, not both",
                )
                .into())
            }
            Some(InitialSpec {
                state: Some(st), ..
            }) => Some(st.clone()),
            Some(InitialSpec {
                momenta: Some(mo), ..
            }) => {
                let PlantModel::Hauser(h) = plant else {
                    return Err(invalid(
                        "initial.momenta",
                        format!(
                            "only for plant model \"hauser\" (Gordillo's momenta), not \"{}\"",
                            plant.family()
                        ),
                    )
                    .into());
                };
                if mo.len() != 4 {
                    return Err(invalid(
                        "initial.momenta",
                        format!("has {} entries, expected 4: [q1, q2, p1, p2]", mo.len()),
                    )
                    .into());
                }
                for (i, v) in mo.iter().enumerate() {
                    check_finite(&format!("initial.momenta.{i}"), *v)?;
                }
                let d = h.l * h.l + mo[0] * mo[0];
                Some(vec![mo[0], mo[2], mo[1], mo[3] / d])
            }
            Some(InitialSpec {
                state: None,
                momenta: None,
            }) => None,
        };
        if let Some(state) = &init_state {
            let n = state.len();
            if n != nx_plant && n != rig.nx() {
                return Err(invalid(
                    "initial.state",
                    format!(
                        "has {n} entries, the plant has {nx_plant} states ({})",
                        plant.state_names().join(", ")
                    ),
                )
                .into());
            }
            for (i, v) in state.iter().enumerate() {
                initial[i] = check_finite(&format!("initial.state.{i}"), *v)?;
            }
            if initial[0].abs() >= plant.x_limit() {
                return Err(invalid(
                    "initial.state.0",
                    format!(
                        "x = {} is beyond the end of the beam (plant.x_limit = {})",
                        initial[0],
                        plant.x_limit()
                    ),
                )
                .into());
            }
        }
        debug_assert!(rig.nx() <= NX_MAX);

        let s = &file.sim;
        let t_end = check_positive("sim.t_end", s.t_end)?;
        let integrator = match s.integrator.as_deref() {
            None | Some("dopri5") => {
                if s.dt.is_some() {
                    return Err(invalid("sim.dt", "only used with integrator = \"rk4\"").into());
                }
                // Below about 1e-14 a relative tolerance asks for more than double
                // precision holds: the step size collapses and the run never ends.
                if let Some(r) = s.rtol.filter(|r| *r < 1e-14) {
                    return Err(invalid(
                        "sim.rtol",
                        format!("must be >= 1e-14 (double precision resolves about 1e-16 relative), got {r:e}"),
                    )
                    .into());
                }
                IntegratorModel::Dopri5(Dopri5 {
                    rtol: opt_pos("sim.rtol", s.rtol, 1e-8)?,
                    atol: opt_pos("sim.atol", s.atol, 1e-10)?,
                    h_max: opt_pos("sim.h_max", s.h_max, f64::INFINITY)?,
                    ..Dopri5::default()
                })
            }
            Some("rk4") => {
                let dt = match s.dt {
                    Some(dt) => check_positive("sim.dt", dt)?,
                    None => {
                        return Err(invalid(
                            "sim.dt",
                            "missing: integrator = \"rk4\" needs a step dt",
                        )
                        .into())
                    }
                };
                if s.rtol.is_some() || s.atol.is_some() || s.h_max.is_some() {
                    return Err(invalid(
                        "sim",
                        "rtol, atol and h_max are only used with integrator = \"dopri5\"",
                    )
                    .into());
                }
                IntegratorModel::Rk4(Rk4 { dt })
            }
            Some(o) => {
                return Err(invalid(
                    "sim.integrator",
                    format!("must be \"dopri5\" or \"rk4\", got \"{o}\""),
                )
                .into())
            }
        };
        let log_dt = opt_pos("sim.log_dt", s.log_dt, sample_time)?;
        let max_events_per_sample = match s.max_events_per_sample {
            Some(0) => {
                return Err(invalid("sim.max_events_per_sample", "must be >= 1, got 0").into())
            }
            Some(n) => n,
            None => 1000,
        };
        // Budgets, checked before anything is allocated or run.
        use crate::error::num;
        let sample_time_field = if file.input.is_some() {
            "input.sample_time"
        } else if controller_info
            .as_ref()
            .is_some_and(|i| i.sample_time.is_some())
        {
            "controller.sample_time"
        } else {
            "sim.log_dt"
        };
        let max_steps = match s.max_steps {
            Some(0) => return Err(invalid("sim.max_steps", "must be >= 1, got 0").into()),
            Some(n) => n,
            None => DEFAULT_MAX_STEPS,
        };
        let max_points = match s.max_points {
            Some(0) => return Err(invalid("sim.max_points", "must be >= 1, got 0").into()),
            // A logged point holds about 100 bytes: more than 1e8 of them is more memory than
            // a workstation has; the budget is not raised past it (log less often instead).
            Some(n) if n > MAX_MAX_POINTS => {
                return Err(invalid(
                    "sim.max_points",
                    format!("{n} is over the largest budget, {MAX_MAX_POINTS} points (about 10 GB of log): log less often (sim.log_dt) or run shorter"),
                )
                .into())
            }
            Some(n) => n,
            None => DEFAULT_MAX_POINTS,
        };
        // `what` over sim.t_end is `count` `unit`s: an error naming `field` over the budget.
        let within = |field: &str,
                      what: String,
                      count: f64,
                      unit: &str,
                      budget: u64,
                      setting: &str|
         -> Result<()> {
            if count.is_nan() || count > budget as f64 {
                return Err(invalid(
                    field,
                    format!(
                        "{what} over sim.t_end = {} s is {count:.3e} {unit}, over the budget of {budget} ({setting} raises it)",
                        num(t_end)
                    ),
                )
                .into());
            }
            Ok(())
        };
        within(
            if s.log_dt.is_some() {
                "sim.log_dt"
            } else {
                "sim.t_end"
            },
            format!("logging every {} s", num(log_dt)),
            t_end / log_dt + 1.0,
            "points",
            max_points,
            "sim.max_points",
        )?;
        within(
            sample_time_field,
            format!("a sample time of {} s", num(sample_time)),
            t_end / sample_time,
            "samples",
            max_points,
            "sim.max_points",
        )?;
        if let Some(h) = reference.half_period() {
            within(
                "reference.period",
                format!("a period of {} s", num(2.0 * h)),
                t_end / h,
                "half periods",
                max_points,
                "sim.max_points",
            )?;
        }
        match &integrator {
            IntegratorModel::Dopri5(Dopri5 { h_max, .. }) => within(
                "sim.h_max",
                format!("sim.h_max = {} s", num(*h_max)),
                t_end / h_max,
                "steps or more",
                max_steps,
                "sim.max_steps",
            )?,
            IntegratorModel::Rk4(Rk4 { dt }) => within(
                "sim.dt",
                format!("sim.dt = {} s", num(*dt)),
                t_end / dt,
                "steps",
                max_steps,
                "sim.max_steps",
            )?,
        }
        let sim = SimOptions {
            t_end,
            integrator,
            log_dt,
            max_events_per_sample,
            max_steps,
        };

        let sensors = match &file.sensors {
            None => Sensors::default(),
            Some(ss) => Sensors {
                x_quantum: check_sensor_level("sensors.x_quantum", ss.x_quantum.unwrap_or(0.0))?,
                alpha_quantum: check_sensor_level(
                    "sensors.alpha_quantum",
                    ss.alpha_quantum.unwrap_or(0.0),
                )?,
                x_noise_std: check_sensor_level(
                    "sensors.x_noise_std",
                    ss.x_noise_std.unwrap_or(0.0),
                )?,
                alpha_noise_std: check_sensor_level(
                    "sensors.alpha_noise_std",
                    ss.alpha_noise_std.unwrap_or(0.0),
                )?,
                seed: ss.seed.unwrap_or(0),
            },
        };

        let limit_cycle = match file.analysis.as_ref().and_then(|a| a.limit_cycle.as_ref()) {
            None => None,
            Some(lc) => {
                let names = rig.state_names();
                let index = names.iter().position(|n| *n == lc.signal).ok_or_else(|| {
                    invalid(
                        "analysis.limit_cycle.signal",
                        format!(
                            "\"{}\" is not a state of this plant (states: {})",
                            lc.signal,
                            names.join(", ")
                        ),
                    )
                })?;
                let [t0, t1] = lc.window;
                check_finite("analysis.limit_cycle.window.0", t0)?;
                check_finite("analysis.limit_cycle.window.1", t1)?;
                if !(t0 >= 0.0 && t0 < t1 && t1 <= t_end + 1e-9) {
                    return Err(invalid(
                        "analysis.limit_cycle.window",
                        format!(
                            "must satisfy 0 <= t0 < t1 <= sim.t_end = {t_end}, got [{t0}, {t1}]"
                        ),
                    )
                    .into());
                }
                Some(LimitCycleOptions {
                    signal: lc.signal.clone(),
                    index,
                    window: lc.window,
                })
            }
        };

        Ok(Scenario {
            file,
            name: name.to_string(),
            rig,
            controller,
            controller_info,
            input,
            sample_time,
            reference,
            initial,
            sim,
            sensors,
            limit_cycle,
            base_dir: base_dir.map(Path::to_path_buf),
        })
    }
}

/// Set `value` at dotted `path` inside a TOML value.
fn set_path(root: &mut toml::Value, path: &str, value: toml::Value) -> Result<()> {
    let parts: Vec<&str> = path.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(invalid(
            path,
            "not a dotted parameter path (e.g. effect.0.a2, plant.m)",
        )
        .into());
    }
    let mut cur = root;
    for (i, part) in parts.iter().enumerate() {
        let last = i + 1 == parts.len();
        let here = parts[..=i].join(".");
        cur = match cur {
            toml::Value::Table(t) => {
                if last {
                    t.insert((*part).to_string(), value);
                    return Ok(());
                }
                match t.get_mut(*part) {
                    Some(v) => v,
                    None => {
                        return Err(invalid(here, "no such table or key in the scenario").into())
                    }
                }
            }
            toml::Value::Array(a) => {
                let idx: usize = part.parse().map_err(|_| {
                    invalid(
                        here.clone(),
                        format!("\"{part}\" is not an index into a list"),
                    )
                })?;
                let len = a.len();
                let slot = a.get_mut(idx).ok_or_else(|| {
                    invalid(
                        here.clone(),
                        format!("index {idx} out of range (the list has {len} entries)"),
                    )
                })?;
                if last {
                    *slot = value;
                    return Ok(());
                }
                slot
            }
            _ => return Err(invalid(here, "is a value, not a table or list").into()),
        };
    }
    Ok(())
}
