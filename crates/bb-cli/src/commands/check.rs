//! `bb check SCENARIO [--set PATH=VALUE]`: validate and print the resolved scenario (TOML,
//! the file's keys with defaults filled in; the controller's design as comments).

use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `bb check`.
#[derive(clap::Args)]
pub struct Args {
    /// Scenario file (TOML).
    pub scenario: PathBuf,
    /// Override a parameter by dotted path, as in `bb run` (repeatable).
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub set: Vec<String>,
}

/// Print what the scenario resolves to, as TOML in the file's keys.
pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    let sc = super::apply_overrides(super::load_scenario(&a.scenario)?, &a.set)?;
    print!("{}", sc.resolved_toml());
    Ok(ExitCode::SUCCESS)
}
