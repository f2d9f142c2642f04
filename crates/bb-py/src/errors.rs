//! Errors: bb-core's error kinds as the exception classes of `bbcore._errors`, with structured attributes; panics caught.

use crate::*;

/// The error kinds of bb-core, raised as the classes of `bbcore._errors`.
pub(crate) struct PyBbError(bb_core::Error);

pub(crate) fn raise(py: Python<'_>, class: &str, msg: String) -> PyErr {
    match py.import("bbcore._errors").and_then(|m| m.getattr(class)) {
        Ok(cls) => match cls.downcast_into::<PyType>() {
            Ok(t) => PyErr::from_type(t, msg),
            Err(_) => PyValueError::new_err(msg),
        },
        Err(e) => e,
    }
}

/// The offending value named in a message (`... got 0.5`, `... got "x"`): a float when it
/// parses as one, else the text; `None` when the message names none.
fn value_in(message: &str) -> Option<String> {
    let i = message.rfind("got ")?;
    let v = message[i + 4..]
        .split([',', ';', ')'])
        .next()?
        .trim()
        .trim_matches('"');
    (!v.is_empty()).then(|| v.to_string())
}

/// Structured attributes of an error: `path` (field path or file), `line`, `column`, `t`
/// (time of an integration failure, s), `value` (the offending value where the message names
/// one), `message` (without the location).
fn attributes(e: &bb_core::Error) -> Vec<(&'static str, Attr)> {
    use bb_core::error::{DataError, IntegrationError, ScenarioError};
    let mut v: Vec<(&'static str, Attr)> = Vec::new();
    match e {
        bb_core::Error::Scenario(ScenarioError::Invalid { path, message }) => {
            v.push(("path", Attr::Str(path.clone())));
            v.push(("message", Attr::Str(message.clone())));
            v.push(("value", Attr::value(value_in(message))));
        }
        bb_core::Error::Scenario(ScenarioError::Parse {
            source_name,
            message,
        }) => {
            v.push(("path", Attr::Str(source_name.clone())));
            v.push(("message", Attr::Str(message.clone())));
        }
        bb_core::Error::Data(DataError::Invalid {
            file,
            line,
            column,
            message,
        }) => {
            v.push(("path", Attr::Str(file.clone())));
            v.push(("line", line.map_or(Attr::None, |l| Attr::Int(l as i64))));
            v.push(("column", column.clone().map_or(Attr::None, Attr::Str)));
            v.push(("message", Attr::Str(message.clone())));
            v.push(("value", Attr::value(value_in(message))));
        }
        bb_core::Error::Io { path, source } => {
            v.push(("path", Attr::Str(path.clone())));
            v.push(("message", Attr::Str(source.to_string())));
        }
        bb_core::Error::Integration(ie) => {
            let t = match ie {
                IntegrationError::StepSizeTooSmall { t, .. }
                | IntegrationError::StepBudget { t, .. }
                | IntegrationError::EventChattering { t, .. }
                | IntegrationError::NonFinite { t, .. }
                | IntegrationError::BallLeftBeam { t, .. }
                | IntegrationError::ControllerDomain { t, .. } => Some(*t),
                _ => None,
            };
            v.push(("t", t.map_or(Attr::None, Attr::Float)));
            if let IntegrationError::BallLeftBeam { x, .. } = ie {
                v.push(("value", Attr::Float(*x)));
            }
            if let IntegrationError::EventChattering { guard, .. } = ie {
                v.push(("path", Attr::Str(guard.clone())));
            }
        }
        _ => {}
    }
    v
}

/// An attribute value.
enum Attr {
    Str(String),
    Float(f64),
    Int(i64),
    None,
}

impl Attr {
    fn value(v: Option<String>) -> Attr {
        match v {
            Some(s) => match s.parse::<f64>() {
                Ok(x) => Attr::Float(x),
                Err(_) => Attr::Str(s),
            },
            None => Attr::None,
        }
    }
}

impl From<PyBbError> for PyErr {
    fn from(e: PyBbError) -> PyErr {
        let class = match &e.0 {
            bb_core::Error::Scenario(_) => "ScenarioError",
            bb_core::Error::Data(_) => "DataError",
            bb_core::Error::Integration(_) => "IntegrationError",
            bb_core::Error::Analysis(_) => "AnalysisError",
            bb_core::Error::Io { .. } => "DataError",
            bb_core::Error::Interrupted => {
                return pyo3::exceptions::PyKeyboardInterrupt::new_err("interrupted");
            }
            _ => "BbError",
        };
        Python::attach(|py| {
            let err = raise(py, class, e.0.to_string());
            let obj = err.value(py);
            for (name, a) in attributes(&e.0) {
                let r = match a {
                    Attr::Str(s) => obj.setattr(name, s),
                    Attr::Float(x) => obj.setattr(name, x),
                    Attr::Int(i) => obj.setattr(name, i),
                    Attr::None => obj.setattr(name, py.None()),
                };
                if let Err(set_err) = r {
                    return set_err;
                }
            }
            err
        })
    }
}

/// Run `f` without the GIL; a panic becomes a `BbError`.
pub(crate) fn run_detached<T: Send, F: FnOnce() -> bb_core::Result<T> + Send>(
    py: Python<'_>,
    f: F,
) -> PyResult<T> {
    let out = py.detach(|| catch_unwind(AssertUnwindSafe(f)));
    match out {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(PyBbError(e).into()),
        Err(p) => {
            let msg = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown panic".into());
            Err(raise(
                py,
                "BbError",
                format!("internal error (please report): {msg}"),
            ))
        }
    }
}
