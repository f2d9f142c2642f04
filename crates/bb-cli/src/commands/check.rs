//! `bb check SCENARIO`: validate and print the resolved scenario.

use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `bb check`.
#[derive(clap::Args)]
pub struct Args {
    /// Scenario file (TOML).
    pub scenario: PathBuf,
}

/// Print what the scenario resolves to.
pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    let sc = super::load_scenario(&a.scenario)?;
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
        println!("closed-loop poles (s-plane): {}", poles.join(", "));
    }
    println!("sim: {:?}", sc.sim);
    println!("sensors: {:?}", sc.sensors);
    Ok(ExitCode::SUCCESS)
}
