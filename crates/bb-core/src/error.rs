//! Typed errors of the engine: one sub-enum per area, wrapped by [`Error`].
//!
//! Library code never panics on user input: every check of a scenario, a manifest or a log
//! returns one of these, with the field path (`plant.m`) or the time at which it happened.

/// Every error the engine can return.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The numerical solution could not be continued (simulation failure, exit code 1).
    #[error(transparent)]
    Integration(#[from] IntegrationError),
    /// The scenario (or a manifest) is malformed or out of range (input failure, exit code 2).
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A controller design or an analysis could not be carried out.
    #[error(transparent)]
    Analysis(#[from] AnalysisError),
    /// A measured log or its manifest is unusable (bad cell, gap, missing column...).
    #[error(transparent)]
    Data(#[from] DataError),
    /// The caller asked the computation to stop (Ctrl-C).
    #[error("interrupted")]
    Interrupted,
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file concerned.
        path: String,
        /// The underlying error.
        source: std::io::Error,
    },
}

/// Failures of the numerical solution.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum IntegrationError {
    /// The adaptive step size fell below its minimum.
    #[error("step size {h:e} s below the minimum at t = {t} s")]
    StepSizeTooSmall {
        /// Time (s).
        t: f64,
        /// Rejected step (s).
        h: f64,
    },
    /// The run's step budget (`sim.max_steps`) is spent.
    #[error(
        "the step budget of {max} steps is spent at t = {t} s (last step {h:e} s); \
         tighter tolerances, a smaller h_max or dt, or a stiff or chattering model need more: \
         sim.max_steps raises the budget"
    )]
    StepBudget {
        /// Time reached (s).
        t: f64,
        /// The last step (s).
        h: f64,
        /// The budget.
        max: u64,
    },
    /// Too many mode switches inside one controller sample: the hybrid model chatters.
    #[error(
        "more than {max} events within the sample ending at t = {t_sample_end} s \
         (event chattering; last guard `{guard}` at t = {t} s)"
    )]
    EventChattering {
        /// Time of the last event (s).
        t: f64,
        /// End of the sample interval (s).
        t_sample_end: f64,
        /// Name of the last guard that fired.
        guard: String,
        /// The limit (`sim.max_events_per_sample`).
        max: usize,
    },
    /// A state became NaN or infinite.
    #[error("non-finite state at t = {t} s (state {state:?})")]
    NonFinite {
        /// Time (s).
        t: f64,
        /// The offending state.
        state: Vec<f64>,
    },
    /// The ball reached the end of the beam.
    #[error("the ball left the beam at t = {t:.6} s (x = {x:.6} m, beam ends at +-{limit} m)")]
    BallLeftBeam {
        /// Time of the crossing (s).
        t: f64,
        /// Ball position (m).
        x: f64,
        /// `plant.x_limit` (m).
        limit: f64,
    },
    /// The state left the domain where the controller's law is defined (the arcsin of the
    /// I&I manifold, the decoupling term of the approximate linearisation).
    #[error("t = {t:.6} s: {controller}: {message}")]
    ControllerDomain {
        /// Time (s).
        t: f64,
        /// Controller kind.
        controller: String,
        /// What left its range, with the values.
        message: String,
    },
}

/// A scenario, manifest or log that cannot be used as given.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ScenarioError {
    /// A field has a value out of its range, or fields contradict each other.
    #[error("{path}: {message}")]
    Invalid {
        /// Dotted path of the field (`plant.m`, `effect.0.a1`).
        path: String,
        /// What is wrong, including the offending value.
        message: String,
    },
    /// The text is not valid TOML or does not follow the schema (unknown key, wrong type).
    #[error("{source_name}: {message}")]
    Parse {
        /// File name or `<string>`.
        source_name: String,
        /// The parser's message (it names the line, column and key).
        message: String,
    },
}

/// A measured-data log or manifest that cannot be used as given.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DataError {
    /// The problem is located in a file: `file:line, column name: message`.
    #[error("{file}{}{}: {message}", line.map(|l| format!(":{l}")).unwrap_or_default(), column.as_ref().map(|c| format!(", column \"{c}\"")).unwrap_or_default())]
    Invalid {
        /// The file (manifest or CSV log).
        file: String,
        /// 1-based line in the file, where it applies.
        line: Option<usize>,
        /// Column name, where it applies.
        column: Option<String>,
        /// What is wrong, with the offending value.
        message: String,
    },
}

/// Failures of a design or an analysis.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum AnalysisError {
    /// A matrix that must be invertible is singular (e.g. an uncontrollable pair in Ackermann).
    #[error("{what}: {message}")]
    Singular {
        /// What was being computed.
        what: String,
        /// Details.
        message: String,
    },
}

/// Result type of the engine.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Build a [`ScenarioError::Invalid`].
/// A number as a person reads it in a message: plain between 1e-4 and 1e6, else `1.2e-308`.
pub fn num(v: f64) -> String {
    if v == 0.0 || (1e-4..1e6).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// An invalid scenario value at `path` with `message`.
pub fn invalid(path: impl Into<String>, message: impl Into<String>) -> ScenarioError {
    ScenarioError::Invalid {
        path: path.into(),
        message: message.into(),
    }
}

/// Return a [`ScenarioError::Invalid`] unless `cond` holds.
#[macro_export]
macro_rules! ensure {
    ($cond:expr, $path:expr, $($fmt:tt)+) => {
        if !($cond) {
            return Err($crate::error::invalid($path, format!($($fmt)+)).into());
        }
    };
}

/// Check that a parameter is finite and strictly positive.
pub fn check_positive(path: &str, v: f64) -> Result<f64, ScenarioError> {
    if !v.is_finite() {
        return Err(invalid(path, format!("must be a finite number, got {v}")));
    }
    if v <= 0.0 {
        return Err(invalid(path, format!("must be > 0, got {v}")));
    }
    Ok(v)
}

/// Check that a parameter is finite and not negative.
pub fn check_nonnegative(path: &str, v: f64) -> Result<f64, ScenarioError> {
    if !v.is_finite() {
        return Err(invalid(path, format!("must be a finite number, got {v}")));
    }
    if v < 0.0 {
        return Err(invalid(path, format!("must be >= 0, got {v}")));
    }
    Ok(v)
}

/// Check a position sensor's noise std or quantum (`[sensors]`, m for the ball, rad for the
/// beam): finite, >= 0 and at most 1000. Larger values are no reading of a rig, and their
/// weights in a fit (1 / sigma) stop being representable (a std of 5e135 hung a window fit).
pub fn check_sensor_level(path: &str, v: f64) -> Result<f64, ScenarioError> {
    let v = check_nonnegative(path, v)?;
    if v > 1e3 {
        return Err(invalid(
            path,
            format!("{v} is not a plausible position sensor noise or quantum: the range is 0 to 1000 (m or rad)"),
        ));
    }
    Ok(v)
}

/// Check that a parameter is finite and physically plausible: within `[lo, hi]` (in
/// `unit`); the error states the range and what it is the range of.
pub fn check_plausible(
    path: &str,
    v: f64,
    lo: f64,
    hi: f64,
    unit: &str,
    what: &str,
) -> Result<f64, ScenarioError> {
    if !v.is_finite() {
        return Err(invalid(path, format!("must be a finite number, got {v}")));
    }
    if v < lo || v > hi {
        return Err(invalid(
            path,
            format!(
                "{} {unit} is not a plausible {what}: the range is {} to {} {unit}",
                num(v),
                num(lo),
                num(hi)
            ),
        ));
    }
    Ok(v)
}

/// Check that a parameter is finite.
pub fn check_finite(path: &str, v: f64) -> Result<f64, ScenarioError> {
    if !v.is_finite() {
        return Err(invalid(path, format!("must be a finite number, got {v}")));
    }
    Ok(v)
}
