//! Subcommands.

pub mod check;
pub mod run;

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
