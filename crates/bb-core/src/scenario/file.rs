//! Raw serde types of the scenario file (FORMATS.md section 3). Keys are spelled exactly as
//! in FORMATS.md; every struct rejects unknown keys. Units and defaults are in the docs;
//! the defaults are filled and ranges checked by [`super::resolve`].

use serde::{Deserialize, Serialize};

pub use crate::effects::EffectSpec;
pub use crate::plant::{BeamAngleSpec, HauserSpec, He2007Spec, PlantSpec, Yu2009Spec};

/// A whole scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// `[plant]`.
    pub plant: PlantSpec,
    /// `[[effect]]`, zero or more.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub effect: Vec<EffectSpec>,
    /// `[controller]` (omit for an open-loop run with `[input]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controller: Option<ControllerSpec>,
    /// `[input]`: open-loop input signal with its `sample_time` (ZOH).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub input: Option<SignalSpec>,
    /// `[reference]`: the set-point of x (default: constant 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<SignalSpec>,
    /// `[initial]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial: Option<InitialSpec>,
    /// `[sim]`.
    pub sim: SimSpec,
    /// `[sensors]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensors: Option<SensorsSpec>,
    /// `[analysis]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub analysis: Option<AnalysisSpec>,
}

/// A list of numbers whose type error names the key and shows the expected form.
fn number_list<'de, D: serde::Deserializer<'de>>(
    d: D,
    name: &'static str,
    example: &'static str,
) -> Result<Option<Vec<f64>>, D::Error> {
    struct V(&'static str, &'static str);
    impl<'de> serde::de::Visitor<'de> for V {
        type Value = Vec<f64>;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            write!(
                f,
                "{}: a list of numbers, e.g. {} = {}",
                self.0, self.0, self.1
            )
        }
        fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut a: A) -> Result<Vec<f64>, A::Error> {
            let mut v = Vec::new();
            while let Some(x) = a.next_element::<f64>()? {
                v.push(x);
            }
            Ok(v)
        }
    }
    d.deserialize_any(V(name, example)).map(Some)
}

macro_rules! list_field {
    ($f:ident, $name:literal, $example:literal) => {
        fn $f<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<Vec<f64>>, D::Error> {
            number_list(d, $name, $example)
        }
    };
}
list_field!(list_k, "K", "[25.0418, 26.9373, 56.1205, 6.1019]");
list_field!(list_gains, "gains", "[24.0, 50.0, 35.0, 10.0]");
list_field!(list_state, "state", "[0.0, 0.0, 0.0, 0.0]");
list_field!(list_momenta, "momenta", "[6.0, 0.0, 0.5, 1.0]");

/// `[a, b]` read from a list of exactly two numbers (serde alone reads the first two of a
/// longer list and drops the rest).
pub(crate) fn exactly_two<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
    let v: Vec<f64> = Vec::deserialize(d)?;
    match v[..] {
        [a, b] => Ok([a, b]),
        _ => Err(serde::de::Error::custom(format!(
            "expected a list of exactly two numbers, got {} ({v:?})",
            v.len()
        ))),
    }
}

/// A pole: a real number or a `[re, im]` pair (rad/s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum PoleSpec {
    /// Real pole.
    Real(f64),
    /// Complex pole `[re, im]`.
    Complex([f64; 2]),
}

/// `[controller]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ControllerSpec {
    /// Discrete state feedback u = -K (s - s_ref).
    StateFeedback {
        /// Gain row, one entry per plant state.
        #[serde(
            rename = "K",
            default,
            skip_serializing_if = "Option::is_none",
            deserialize_with = "list_k"
        )]
        k: Option<Vec<f64>>,
        /// Continuous poles (rad/s), mapped by z = exp(s Ts).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        poles: Option<Vec<PoleSpec>>,
        /// Sample time (s).
        sample_time: f64,
        /// `"none"` (default) or `"gravity"`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        feedforward: Option<String>,
        /// `"state"` (default), `"tachometer"` or `"first_difference"`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        velocity_source: Option<String>,
    },
    /// Discrete LQR on the linear model.
    Lqr {
        /// State weight: the diagonal, or the full matrix as a list of rows.
        #[serde(rename = "Q")]
        q: MatrixSpec,
        /// Input weight.
        #[serde(rename = "R")]
        r: f64,
        /// Sample time (s).
        sample_time: f64,
        /// `"none"` (default) or `"gravity"`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        feedforward: Option<String>,
        /// `"state"` (default), `"tachometer"` or `"first_difference"`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        velocity_source: Option<String>,
    },
    /// IDA-PBC, Gordillo et al. eqs. 2.7-2.10.
    IdaPbc {
        /// Potential-shaping gain.
        kp: f64,
        /// Damping-injection gain.
        kv: f64,
        /// Sample time (s); omit for the continuous-time law.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        sample_time: Option<f64>,
    },
    /// I&I oscillator, Gordillo et al. section 4.
    IiOscillator {
        /// Squared amplitude of the orbit.
        mu: f64,
        /// Damping of the target oscillator.
        ka: f64,
        /// Gain on z1.
        k1: f64,
        /// Gain on z2.
        k2: f64,
        /// Frequency of the orbit (rad/s), default 1.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        omega_c: Option<f64>,
        /// Sample time (s); omit for the continuous-time law.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        sample_time: Option<f64>,
    },
    /// Wen Yu serial PD, eq. 8.
    PdSerial(PdSpec),
    /// Wen Yu parallel PD, eq. 9.
    PdParallel(PdSpec),
    /// Approximate input-output linearisation of Hauser et al. 1992.
    HauserApprox {
        /// Outer-loop gains [a0, a1, a2, a3] of s^4 + a3 s^3 + a2 s^2 + a1 s + a0.
        #[serde(
            default,
            skip_serializing_if = "Option::is_none",
            deserialize_with = "list_gains"
        )]
        gains: Option<Vec<f64>>,
        /// Or the four continuous poles of the outer loop (rad/s).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        poles: Option<Vec<PoleSpec>>,
        /// Sample time (s); omit for the continuous-time law.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        sample_time: Option<f64>,
    },
}

/// Keys of `pd_serial` and `pd_parallel`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PdSpec {
    /// Motor proportional gain.
    pub kpm: f64,
    /// Motor derivative gain.
    pub kdm: f64,
    /// Ball proportional gain.
    pub kpb: f64,
    /// Ball derivative gain.
    pub kdb: f64,
    /// `"none"` (default), `"gravity"` (eq. 19), `"full"` (eq. 15) or `"fixed"` (`pi_r r +
    /// pi_cos cos alpha`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compensation: Option<String>,
    /// V/m, with `compensation = "fixed"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pi_r: Option<f64>,
    /// V, with `compensation = "fixed"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pi_cos: Option<f64>,
    /// +1 (default): the ball loop as printed; -1: reversed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub outer_sign: Option<f64>,
    /// Sample time (s); omit for the continuous-time law.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sample_time: Option<f64>,
}

/// A square matrix: its diagonal, or its rows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum MatrixSpec {
    /// Diagonal entries.
    Diagonal(Vec<f64>),
    /// Rows.
    Rows(Vec<Vec<f64>>),
}

/// A signal (`[reference]` or `[input]`), tagged by `kind`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum SignalSpec {
    /// Constant.
    Constant {
        /// Value.
        value: f64,
        /// Sample time of an open-loop `[input]` (s).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        sample_time: Option<f64>,
    },
    /// Square wave starting with +amplitude.
    Square {
        /// Amplitude.
        amplitude: f64,
        /// Period (s).
        period: f64,
        /// Sample time of an open-loop `[input]` (s).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        sample_time: Option<f64>,
    },
    /// Steps: `values[i]` from `times[i]` on, 0 before.
    Steps {
        /// Switch times (s).
        times: Vec<f64>,
        /// Values.
        values: Vec<f64>,
        /// Sample time of an open-loop `[input]` (s).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        sample_time: Option<f64>,
    },
    /// Sine wave.
    Sine {
        /// Amplitude.
        amplitude: f64,
        /// rad/s.
        frequency_rad_s: f64,
        /// Sample time of an open-loop `[input]` (s).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        sample_time: Option<f64>,
    },
    /// CSV file with columns t and value, held between rows.
    File {
        /// Path, relative to the scenario file.
        path: String,
        /// Sample time of an open-loop `[input]` (s).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        sample_time: Option<f64>,
    },
}

/// `[initial]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialSpec {
    /// Initial state in the family's state order (default zeros).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "list_state"
    )]
    pub state: Option<Vec<f64>>,
    /// `hauser` only: `[q1, q2, p1, p2]` with the momenta `p1 = q1d`, `p2 = (L^2 + q1^2)
    /// q2d` (Gordillo et al. give their initial states this way).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "list_momenta"
    )]
    pub momenta: Option<Vec<f64>>,
}

/// `[sim]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimSpec {
    /// End time (s).
    pub t_end: f64,
    /// `"dopri5"` (default) or `"rk4"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub integrator: Option<String>,
    /// RK4 step (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt: Option<f64>,
    /// dopri5 relative tolerance (default 1e-8).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rtol: Option<f64>,
    /// dopri5 absolute tolerance (default 1e-10).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub atol: Option<f64>,
    /// dopri5 largest step (s), default unlimited.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub h_max: Option<f64>,
    /// Logging interval (s), default the controller's sample time.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub log_dt: Option<f64>,
    /// Events allowed within one sample before the run fails as chattering (default 1000).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_events_per_sample: Option<usize>,
    /// Integrator steps a run may take before it fails, naming the time reached (default
    /// 1e8: about half a minute of dopri5 on one core).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_steps: Option<u64>,
    /// Logged points and controller samples a run may hold in memory (default 1e7, about
    /// 1 GB of log); checked before the run starts.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_points: Option<u64>,
}

/// `[sensors]`: quantisation and noise of the measured outputs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorsSpec {
    /// Quantum of x (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x_quantum: Option<f64>,
    /// Quantum of alpha (rad).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha_quantum: Option<f64>,
    /// Standard deviation of x noise (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x_noise_std: Option<f64>,
    /// Standard deviation of alpha noise (rad).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha_noise_std: Option<f64>,
    /// Seed of the noise (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
}

/// `[analysis]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnalysisSpec {
    /// `limit_cycle = { signal = "alpha", window = [t0, t1] }`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limit_cycle: Option<LimitCycleSpec>,
}

/// What to measure as a limit cycle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitCycleSpec {
    /// State name (`alpha`, `x`, ...).
    pub signal: String,
    /// Time window `[t0, t1]` (s).
    #[serde(deserialize_with = "exactly_two")]
    pub window: [f64; 2],
}
