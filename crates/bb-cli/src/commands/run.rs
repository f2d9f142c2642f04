//! `bb run SCENARIO [--out traj.csv] [--summary summary.json] [--plot traj.svg]`.

use crate::output::write_trajectory_csv;
use crate::plot::trajectory_svg;
use anyhow::Context;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `bb run`.
#[derive(clap::Args)]
pub struct Args {
    /// Scenario file (TOML).
    pub scenario: PathBuf,
    /// Trajectory CSV (t, x_ref, u, u_applied, states..., theta, mode).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The run as a measured log (CSV at the sample instants: t, x_ref, input, measured
    /// positions through the sensors), ready for a manifest (FORMATS.md section 5).
    #[arg(long)]
    pub log: Option<PathBuf>,
    /// Run summary JSON (FORMATS.md section 8); without it the summary is printed.
    #[arg(long)]
    pub summary: Option<PathBuf>,
    /// Plot of the run (.svg or .png).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Override a parameter by dotted path, e.g. `--set effect.0.a2=0.0063` (repeatable).
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub set: Vec<String>,
}

/// Run the scenario; outputs are written only once everything has been computed.
pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    let outputs: Vec<(&str, &std::path::Path)> = [
        ("--out", &a.out),
        ("--log", &a.log),
        ("--summary", &a.summary),
        ("--plot", &a.plot),
    ]
    .into_iter()
    .filter_map(|(n, p)| p.as_deref().map(|p| (n, p)))
    .collect();
    crate::output::check_outputs(&[("scenario", &a.scenario)], &outputs)?;
    let sc = super::apply_overrides(super::load_scenario(&a.scenario)?, &a.set)?;
    // A bar after the first second of a long run; Ctrl-C stops it at the next sample.
    let mut progress = crate::progress::RunProgress::new(sc.sim.t_end);
    crate::interrupt::cancellable();
    let res = bb_core::sim::simulate_with(&sc, &mut |t| progress.at(t));
    progress.finish();
    let res = res?;
    let summary = bb_core::analysis::summarize(&sc, &res);
    let summary_json = serde_json::to_string_pretty(&summary)?;
    let mut files: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    // The trajectory streams into a temporary file (no copy of it in memory).
    let mut streamed = Vec::new();
    if let Some(p) = &a.out {
        let tmp = crate::output::temp_next_to(p)?;
        let mut w = std::io::BufWriter::with_capacity(1 << 20, tmp);
        write_trajectory_csv(&mut w, &res)
            .with_context(|| format!("cannot write {}", p.display()))?;
        let tmp = w
            .into_inner()
            .map_err(|e| anyhow::anyhow!("cannot write {}: {}", p.display(), e.error()))?;
        streamed.push((tmp, p.clone()));
    }
    if let Some(p) = &a.log {
        let names: Vec<&str> = sc
            .rig
            .plant
            .position_velocity_pairs()
            .iter()
            .map(|(i, _)| sc.rig.plant.state_names()[*i])
            .collect();
        files.push((
            p.clone(),
            res.measured_log_csv(sc.rig.plant.input_name(), &names)
                .into_bytes(),
        ));
    }
    if let Some(p) = &a.summary {
        files.push((p.clone(), summary_json.clone().into_bytes()));
    }
    if let Some(p) = &a.plot {
        files.push((
            p.clone(),
            crate::output::figure(p, trajectory_svg(&sc, &res, &summary, &run_title(&sc))?)?,
        ));
    }
    crate::output::write_all_or_nothing_streamed(streamed, &files)?;
    // The summary goes to stdout unless it was written to a file.
    if a.summary.is_none() {
        println!("{summary_json}");
    }
    Ok(ExitCode::SUCCESS)
}

/// What a run shows, for its figure: the scenario, the plant, its effects, the controller.
pub fn run_title(sc: &bb_core::scenario::Scenario) -> String {
    let effects: Vec<&str> = sc.file.effect.iter().map(|e| e.kind.name()).collect();
    let ctrl = sc
        .controller_info
        .as_ref()
        .map_or_else(|| "open loop".to_string(), |c| c.kind.clone());
    format!(
        "Simulation of {}: {} plant{}, {ctrl}",
        sc.name,
        sc.rig.plant.family(),
        if effects.is_empty() {
            String::new()
        } else {
            format!(" with {}", effects.join(", "))
        }
    )
}
