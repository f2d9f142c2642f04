//! Raw scenario file -> validated [`Scenario`]: defaults filled, ranges checked, controllers
//! designed. Every error names the field path and the offending value.

use super::file::*;
use crate::controller::{
    ackermann, c2d, closed_loop_poles_s, ControllerModel, Feedforward, StateFeedback,
    VelocitySource,
};
use crate::error::{check_finite, check_nonnegative, check_positive, invalid, Error, Result};
use crate::integrate::{Dopri5, IntegratorModel, Rk4, State, NX_MAX};
use crate::plant::{PlantModel, YuEquations};
use crate::rig::Rig;
use crate::signal::Signal;
use num_complex::Complex64;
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
}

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

/// What the controller design resolved to, for the run summary.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerInfo {
    /// `kind` of the controller.
    pub kind: String,
    /// Gain row.
    pub k: Vec<f64>,
    /// Closed-loop poles of the nominal linear sampled-data loop (s-plane, rad/s).
    pub closed_loop_poles_s: Vec<Complex64>,
    /// The design poles, when the gain was designed (rad/s).
    pub design_poles_s: Option<Vec<Complex64>>,
    /// Sample time (s); `None` for a continuous-time law.
    pub sample_time: Option<f64>,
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
        let mut sc = Scenario::from_file(file, &self.name, None)?;
        // Tables read from files stay as they were resolved (relative paths are not re-read).
        if sc.input.is_none() {
            sc.input = self.input.clone();
        }
        Ok(sc)
    }

    /// The scenario file as TOML text (round trip of [`Scenario::from_toml_str`]).
    pub fn to_toml(&self) -> String {
        toml::to_string(&self.file).unwrap_or_default()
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
                crate::laws::Law::IdaPbc(_) | crate::laws::Law::IiOscillator(_)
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
        let sim = SimOptions {
            t_end,
            integrator,
            log_dt,
            max_events_per_sample,
        };

        let sensors = match &file.sensors {
            None => Sensors::default(),
            Some(ss) => Sensors {
                x_quantum: check_nonnegative("sensors.x_quantum", ss.x_quantum.unwrap_or(0.0))?,
                alpha_quantum: check_nonnegative(
                    "sensors.alpha_quantum",
                    ss.alpha_quantum.unwrap_or(0.0),
                )?,
                x_noise_std: check_nonnegative(
                    "sensors.x_noise_std",
                    ss.x_noise_std.unwrap_or(0.0),
                )?,
                alpha_noise_std: check_nonnegative(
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
        })
    }
}

fn parse_poles(path: &str, p: &[PoleSpec], n: usize) -> Result<Vec<Complex64>> {
    if p.len() != n {
        return Err(invalid(path, format!("has {} poles, expected {n}", p.len())).into());
    }
    let mut s = Vec::with_capacity(n);
    for (i, pole) in p.iter().enumerate() {
        let c = match *pole {
            PoleSpec::Real(re) => Complex64::new(re, 0.0),
            PoleSpec::Complex([re, im]) => Complex64::new(re, im),
        };
        if !(c.re.is_finite() && c.im.is_finite()) {
            return Err(invalid(format!("{path}.{i}"), format!("must be finite, got {c}")).into());
        }
        s.push(c);
    }
    Ok(s)
}

fn parse_feedforward(ff: Option<&str>, rig: &Rig) -> Result<(Feedforward, f64)> {
    let ff = match ff {
        None | Some("none") => Feedforward::None,
        Some("gravity") => Feedforward::Gravity,
        Some(o) => {
            return Err(invalid(
                "controller.feedforward",
                format!("must be \"none\" or \"gravity\", got \"{o}\""),
            )
            .into())
        }
    };
    let per_m = match (ff, rig.plant.gravity_feedforward(1.0)) {
        (Feedforward::Gravity, None) => {
            return Err(invalid(
                "controller.feedforward",
                format!(
                    "\"gravity\" has no linear feedforward for plant model \"{}\"",
                    rig.plant.family()
                ),
            )
            .into())
        }
        (Feedforward::Gravity, Some(v)) => v,
        (Feedforward::None, _) => 0.0,
    };
    Ok((ff, per_m))
}

fn parse_velocity_source(v: Option<&str>) -> Result<VelocitySource> {
    Ok(match v {
        None | Some("state") => VelocitySource::State,
        Some("tachometer") => VelocitySource::Tachometer,
        Some("first_difference") => VelocitySource::FirstDifference,
        Some(o) => {
            return Err(invalid(
                "controller.velocity_source",
                format!("must be \"state\", \"tachometer\" or \"first_difference\", got \"{o}\""),
            )
            .into())
        }
    })
}

fn matrix(path: &str, m: &MatrixSpec, n: usize) -> Result<nalgebra::DMatrix<f64>> {
    let mut out = nalgebra::DMatrix::zeros(n, n);
    match m {
        MatrixSpec::Diagonal(d) => {
            if d.len() != n {
                return Err(invalid(
                    path,
                    format!("has {} diagonal entries, expected {n}", d.len()),
                )
                .into());
            }
            for (i, v) in d.iter().enumerate() {
                out[(i, i)] = check_nonnegative(&format!("{path}.{i}"), *v)?;
            }
        }
        MatrixSpec::Rows(rows) => {
            if rows.len() != n || rows.iter().any(|r| r.len() != n) {
                return Err(invalid(path, format!("must be {n} rows of {n} entries")).into());
            }
            for (i, r) in rows.iter().enumerate() {
                for (j, v) in r.iter().enumerate() {
                    out[(i, j)] = check_finite(&format!("{path}.{i}.{j}"), *v)?;
                }
            }
            if (&out - out.transpose()).norm() > 1e-12 * out.norm().max(1.0) {
                return Err(invalid(path, "must be symmetric").into());
            }
            if out
                .clone()
                .symmetric_eigenvalues()
                .iter()
                .any(|&e| e < -1e-12 * out.norm().max(1.0))
            {
                return Err(invalid(path, "must be positive semi-definite").into());
            }
        }
    }
    Ok(out)
}

fn require_plant<T>(kind: &str, plant: Option<T>, want: &str, rig: &Rig) -> Result<T> {
    plant.ok_or_else(|| {
        invalid(
            "controller.kind",
            format!(
                "\"{kind}\" is designed for plant model \"{want}\", not \"{}\"",
                rig.plant.family()
            ),
        )
        .into()
    })
}

fn opt_sample_time(ts: Option<f64>) -> Result<Option<f64>> {
    ts.map(|t| check_positive("controller.sample_time", t))
        .transpose()
        .map_err(Into::into)
}

/// Eigenvalues of the Jacobian of the continuous closed loop at `x0` (central differences).
fn law_poles(
    rig: &Rig,
    law: &crate::laws::Law,
    x0: &State,
    r: &crate::laws::RefSample,
) -> Vec<Complex64> {
    let n = rig.plant.nx();
    let modes = rig.initial_modes(x0, law.u(x0, r));
    let f = |x: &State| rig.rhs(&modes, x, law.u(x, r));
    let mut j = nalgebra::DMatrix::zeros(n, n);
    for c in 0..n {
        let h = 1e-6 * x0[c].abs().max(1.0);
        let mut xp = *x0;
        let mut xm = *x0;
        xp[c] += h;
        xm[c] -= h;
        let d = (f(&xp) - f(&xm)) / (2.0 * h);
        for row in 0..n {
            j[(row, c)] = d[row];
        }
    }
    let mut p: Vec<Complex64> = j.complex_eigenvalues().iter().copied().collect();
    p.sort_by(|a, b| b.re.total_cmp(&a.re).then(b.im.total_cmp(&a.im)));
    p
}

pub(crate) fn resolve_controller(
    c: &ControllerSpec,
    rig: &Rig,
) -> Result<(ControllerModel, ControllerInfo)> {
    use crate::controller::LawController;
    use crate::laws::{Compensation, HauserApprox, IdaPbc, IiOscillator, Law, Pd};
    let n = rig.plant.nx();
    let hauser = match rig.plant {
        PlantModel::Hauser(h) => Some(h),
        _ => None,
    };
    let yu = match rig.plant {
        PlantModel::Yu2009(y) => Some(y),
        _ => None,
    };
    let sampled = |kind: &str,
                   gain: Vec<f64>,
                   design: Option<Vec<Complex64>>,
                   ts: f64,
                   ff: Option<&str>,
                   vs: Option<&str>|
     -> Result<(ControllerModel, ControllerInfo)> {
        let (a, b) = rig.plant.linear_model(rig.effects.rolling_inertia);
        let (ad, bd) = c2d(&a, &b, ts);
        let (ff, ff_per_m) = parse_feedforward(ff, rig)?;
        let vs = parse_velocity_source(vs)?;
        let info = ControllerInfo {
            kind: kind.into(),
            k: gain.clone(),
            closed_loop_poles_s: closed_loop_poles_s(&ad, &bd, &gain, ts),
            design_poles_s: design,
            sample_time: Some(ts),
        };
        let sf = StateFeedback::new(
            gain,
            ts,
            ff,
            vs,
            ff_per_m,
            rig.plant.position_velocity_pairs().to_vec(),
        );
        Ok((ControllerModel::StateFeedback(sf), info))
    };
    let law_model =
        |law: Law, ts: Option<f64>, design: Option<Vec<Complex64>>, x0: State, r0: f64| {
            let rs = [r0, 0.0, 0.0, 0.0, 0.0];
            let info = ControllerInfo {
                kind: law.kind().into(),
                k: Vec::new(),
                closed_loop_poles_s: law_poles(rig, &law, &x0, &rs),
                design_poles_s: design,
                sample_time: ts,
            };
            Ok((
                ControllerModel::Law(LawController {
                    law,
                    sample_time: ts,
                }),
                info,
            ))
        };
    match c {
        ControllerSpec::StateFeedback {
            k,
            poles,
            sample_time,
            feedforward,
            velocity_source,
        } => {
            let ts = check_positive("controller.sample_time", *sample_time)?;
            let (a, b) = rig.plant.linear_model(rig.effects.rolling_inertia);
            let (ad, bd) = c2d(&a, &b, ts);
            let (gain, design_poles) = match (k, poles) {
                (Some(_), Some(_)) => {
                    return Err(
                        invalid("controller.poles", "give either K or poles, not both").into(),
                    )
                }
                (None, None) => {
                    return Err(invalid("controller.K", "missing: give K or poles").into())
                }
                (Some(k), None) => {
                    if k.len() != n {
                        return Err(invalid(
                            "controller.K",
                            format!(
                                "has {} entries, the plant has {n} states ({})",
                                k.len(),
                                rig.plant.state_names().join(", ")
                            ),
                        )
                        .into());
                    }
                    for (i, v) in k.iter().enumerate() {
                        check_finite(&format!("controller.K.{i}"), *v)?;
                    }
                    (k.clone(), None)
                }
                (None, Some(p)) => {
                    let s = parse_poles("controller.poles", p, n)?;
                    let z: Vec<Complex64> = s.iter().map(|si| (si * ts).exp()).collect();
                    let k = ackermann(&ad, &bd, &z).map_err(|e| match e {
                        Error::Analysis(a) => {
                            Error::Scenario(invalid("controller.poles", a.to_string()))
                        }
                        other => other,
                    })?;
                    (k, Some(s))
                }
            };
            sampled(
                "state_feedback",
                gain,
                design_poles,
                ts,
                feedforward.as_deref(),
                velocity_source.as_deref(),
            )
        }
        ControllerSpec::Lqr {
            q,
            r,
            sample_time,
            feedforward,
            velocity_source,
        } => {
            let ts = check_positive("controller.sample_time", *sample_time)?;
            let qm = matrix("controller.Q", q, n)?;
            let rm = nalgebra::DMatrix::from_element(1, 1, check_positive("controller.R", *r)?);
            let (a, b) = rig.plant.linear_model(rig.effects.rolling_inertia);
            let (ad, bd) = c2d(&a, &b, ts);
            let (gain, _) = crate::controller::dlqr(&ad, &bd, &qm, &rm).map_err(|e| match e {
                Error::Analysis(a) => Error::Scenario(invalid("controller.Q", a.to_string())),
                other => other,
            })?;
            sampled(
                "lqr",
                gain,
                None,
                ts,
                feedforward.as_deref(),
                velocity_source.as_deref(),
            )
        }
        ControllerSpec::IdaPbc {
            kp,
            kv,
            sample_time,
        } => {
            let h = require_plant("ida_pbc", hauser, "hauser", rig)?;
            let law = Law::IdaPbc(IdaPbc {
                kp: check_positive("controller.kp", *kp)?,
                kv: check_positive("controller.kv", *kv)?,
                l: h.l,
                g: h.g,
            });
            law_model(
                law,
                opt_sample_time(*sample_time)?,
                None,
                State::zeros(),
                0.0,
            )
        }
        ControllerSpec::IiOscillator {
            mu,
            ka,
            k1,
            k2,
            omega_c,
            sample_time,
        } => {
            let h = require_plant("ii_oscillator", hauser, "hauser", rig)?;
            let law = Law::IiOscillator(IiOscillator {
                mu: check_positive("controller.mu", *mu)?,
                ka: check_positive("controller.ka", *ka)?,
                k1: check_positive("controller.k1", *k1)?,
                k2: check_positive("controller.k2", *k2)?,
                omega_c: opt_pos("controller.omega_c", *omega_c, 1.0)?,
                l: h.l,
                g: h.g,
            });
            law_model(
                law,
                opt_sample_time(*sample_time)?,
                None,
                State::zeros(),
                0.0,
            )
        }
        ControllerSpec::PdSerial(spec) | ControllerSpec::PdParallel(spec) => {
            let serial = matches!(c, ControllerSpec::PdSerial(_));
            let kind = if serial { "pd_serial" } else { "pd_parallel" };
            let plant = require_plant(kind, yu, "yu2009", rig)?;
            let compensation = match (spec.compensation.as_deref(), spec.pi_r, spec.pi_cos) {
                (Some("fixed"), Some(pr), Some(pc)) => Compensation::Fixed {
                    pi_r: check_finite("controller.pi_r", pr)?,
                    pi_cos: check_finite("controller.pi_cos", pc)?,
                },
                (Some("fixed"), _, _) => {
                    return Err(invalid(
                        "controller.pi_r",
                        "compensation = \"fixed\" needs pi_r and pi_cos",
                    )
                    .into())
                }
                (_, Some(_), _) | (_, _, Some(_)) => {
                    return Err(invalid(
                        "controller.pi_r",
                        "pi_r and pi_cos are only used with compensation = \"fixed\"",
                    )
                    .into())
                }
                (None | Some("none"), ..) => Compensation::None,
                (Some("gravity"), ..) => Compensation::Gravity,
                (Some("full"), ..) => Compensation::Full,
                (Some(o), ..) => {
                    return Err(invalid(
                        "controller.compensation",
                        format!(
                            "must be \"none\", \"gravity\", \"full\" or \"fixed\", got \"{o}\""
                        ),
                    )
                    .into())
                }
            };
            let outer_sign = match spec.outer_sign {
                None => 1.0,
                Some(v) if v == 1.0 || v == -1.0 => v,
                Some(v) => {
                    return Err(invalid(
                        "controller.outer_sign",
                        format!("must be 1 or -1, got {v}"),
                    )
                    .into())
                }
            };
            let law = Law::Pd(Pd {
                serial,
                kpm: check_nonnegative("controller.kpm", spec.kpm)?,
                kdm: check_nonnegative("controller.kdm", spec.kdm)?,
                kpb: check_nonnegative("controller.kpb", spec.kpb)?,
                kdb: check_nonnegative("controller.kdb", spec.kdb)?,
                outer_sign,
                compensation,
                plant,
            });
            // Poles of the simplified model about the set-point; the full model's equilibrium
            // is offset by the uncompensated weight, so no poles are given for it.
            let ts = opt_sample_time(spec.sample_time)?;
            let r0 = 0.3;
            let mut x0 = State::zeros();
            x0[0] = r0;
            let (m, mut info) = law_model(law, ts, None, x0, r0)?;
            if plant.equations == YuEquations::Full {
                info.closed_loop_poles_s.clear();
            }
            Ok((m, info))
        }
        ControllerSpec::HauserApprox {
            gains,
            poles,
            sample_time,
        } => {
            let h = require_plant("hauser_approx", hauser, "hauser", rig)?;
            let (a, design) = match (gains, poles) {
                (Some(_), Some(_)) => {
                    return Err(
                        invalid("controller.poles", "give either gains or poles, not both").into(),
                    )
                }
                (None, None) => {
                    return Err(invalid(
                        "controller.gains",
                        "missing: give gains = [a0, a1, a2, a3] or four poles",
                    )
                    .into())
                }
                (Some(g), None) => {
                    if g.len() != 4 {
                        return Err(invalid(
                            "controller.gains",
                            format!("has {} entries, expected 4: [a0, a1, a2, a3]", g.len()),
                        )
                        .into());
                    }
                    let mut a = [0.0; 4];
                    for (i, v) in g.iter().enumerate() {
                        a[i] = check_positive(&format!("controller.gains.{i}"), *v)?;
                    }
                    (a, None)
                }
                (None, Some(p)) => {
                    let s = parse_poles("controller.poles", p, 4)?;
                    if let Some(i) = s.iter().position(|p| p.re >= 0.0) {
                        return Err(invalid(
                            format!("controller.poles.{i}"),
                            format!("must have a negative real part, got {}", s[i]),
                        )
                        .into());
                    }
                    let c = crate::controller::poly_from_roots(&s).map_err(|e| match e {
                        Error::Analysis(a) => {
                            Error::Scenario(invalid("controller.poles", a.to_string()))
                        }
                        other => other,
                    })?;
                    // c = [1, c1, c2, c3, c4]: s^4 + c1 s^3 + c2 s^2 + c3 s + c4.
                    ([c[4], c[3], c[2], c[1]], Some(s))
                }
            };
            let law = Law::HauserApprox(HauserApprox { a, l: h.l, g: h.g });
            law_model(
                law,
                opt_sample_time(*sample_time)?,
                design,
                State::zeros(),
                0.0,
            )
        }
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
