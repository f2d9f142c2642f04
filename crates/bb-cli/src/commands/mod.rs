//! Subcommands.

pub mod check;
pub mod df;
pub mod fit;
pub mod predict;
pub mod reproduce;
pub mod run;
pub mod sweep;

use bb_core::Error;

/// Exit code of an error: 2 for bad input (scenario, manifest, unreadable file), 1 for a
/// simulation or analysis failure.
pub fn exit_code(e: &anyhow::Error) -> u8 {
    match e.downcast_ref::<Error>() {
        Some(Error::Integration(_)) | Some(Error::Analysis(_)) => 1,
        Some(_) => 2,
        None => 2,
    }
}

/// Load a scenario file, with errors that keep their kind for the exit code.
pub fn load_scenario(path: &std::path::Path) -> anyhow::Result<bb_core::scenario::Scenario> {
    Ok(bb_core::scenario::Scenario::load(path)?)
}

/// Apply `--set PATH=VALUE` overrides (VALUE is read as a TOML value: number, string, list).
pub fn apply_overrides(
    sc: bb_core::scenario::Scenario,
    sets: &[String],
) -> anyhow::Result<bb_core::scenario::Scenario> {
    if sets.is_empty() {
        return Ok(sc);
    }
    let mut pairs = Vec::new();
    for s in sets {
        let (k, v) = s.split_once('=').ok_or_else(|| {
            bb_core::Error::Scenario(bb_core::error::invalid(
                "--set",
                format!("expected PATH=VALUE, got \"{s}\""),
            ))
        })?;
        let value = parse_value(v.trim());
        pairs.push((k.trim().to_string(), value));
    }
    let refs: Vec<(&str, toml::Value)> =
        pairs.iter().map(|(k, v)| (k.as_str(), v.clone())).collect();
    Ok(sc.with_overrides(&refs)?)
}

fn parse_value(v: &str) -> toml::Value {
    #[derive(serde::Deserialize)]
    struct W {
        v: toml::Value,
    }
    match toml::from_str::<W>(&format!("v = {v}")) {
        Ok(w) => w.v,
        Err(_) => toml::Value::String(v.to_string()),
    }
}
