//! `bb check SCENARIO [--set PATH=VALUE]`: validate and print the resolved scenario.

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

/// Print what the scenario resolves to.
pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    let sc = super::apply_overrides(super::load_scenario(&a.scenario)?, &a.set)?;
    println!("scenario: {}", sc.name);
    println!("plant: {:?}", sc.rig.plant);
    println!("effects: {:?}", sc.rig.effects);
    if let Some(c) = &sc.controller_info {
        let ts = c
            .sample_time
            .map_or_else(|| "continuous-time".to_string(), |t| format!("Ts = {t} s"));
        if c.k.is_empty() {
            println!("controller: {} ({ts})", c.kind);
        } else {
            println!("controller: {} K = {:?}, {ts}", c.kind, c.k);
        }
        if let Some(law) = sc.controller.as_ref().and_then(|m| m.law()) {
            println!("law: {law:?}");
        }
        let poles: Vec<String> = c
            .closed_loop_poles_s
            .iter()
            .map(|p| format!("{:.4}{:+.4}j", p.re, p.im))
            .collect();
        if c.closed_loop_poles_s.iter().any(|p| !p.re.is_finite()) {
            println!("closed-loop poles (s-plane): not computable (the sampled loop matrix is not finite or its eigenvalues do not converge: check the plant's parameters and the sample time)");
        } else {
            println!("closed-loop poles (s-plane): {}", poles.join(", "));
        }
    }
    println!("sim: {:?}", sc.sim);
    println!("sensors: {:?}", sc.sensors);
    Ok(ExitCode::SUCCESS)
}
