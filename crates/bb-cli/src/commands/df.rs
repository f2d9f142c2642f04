//! `bb df SCENARIO [--json out.json] [--plot nyquist.svg] [--verify]`.

use crate::output::write_all_or_nothing;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `bb df`.
#[derive(clap::Args)]
pub struct Args {
    /// Scenario with a band effect and a state-feedback controller.
    pub scenario: PathBuf,
    /// Analysis as JSON (FORMATS.md section 10).
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Nyquist plot of -G with the -1/N locus and the intersections (SVG).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Also simulate the scenario and compare the predicted cycle with the simulated one.
    #[arg(long)]
    pub verify: bool,
    /// Override a parameter by dotted path (repeatable).
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub set: Vec<String>,
}

/// Run the analysis.
pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    let outputs: Vec<(&str, &std::path::Path)> = [("--json", &a.json), ("--plot", &a.plot)]
        .into_iter()
        .filter_map(|(n, p)| p.as_deref().map(|p| (n, p)))
        .collect();
    crate::output::check_outputs(&[("scenario", &a.scenario)], &outputs)?;
    let sc = super::apply_overrides(super::load_scenario(&a.scenario)?, &a.set)?;
    let rep = bb_core::describing_function::analyse(&sc)?;
    let mut out = serde_json::json!({
        "scenario": sc.name,
        "nonlinearity": rep.nonlinearity,
        "intersections": rep.intersections,
        "approximations": rep.approximations,
    });
    println!(
        "describing function of {} against the sampled-data loop of {}:",
        rep.nonlinearity["kind"].as_str().unwrap_or("?"),
        sc.name
    );
    for i in &rep.intersections {
        println!(
            "  intersection: w0 = {:.4} rad/s, A = {:.6} rad (A/a1 = {:.4}), period {:.3} s, p-p {:.5} rad, {} (Loeb index {:.3})",
            i.omega_rad_s, i.amplitude, i.amplitude_ratio, i.period_s, i.peak_to_peak,
            if i.stable { "stable" } else { "unstable" }, i.loeb_index
        );
    }
    if rep.intersections.is_empty() {
        println!("  no intersection: no limit cycle predicted");
    }
    if a.verify {
        let res = bb_core::sim::simulate(&sc)?;
        let window = sc
            .limit_cycle
            .as_ref()
            .map_or([0.5 * sc.sim.t_end, sc.sim.t_end], |l| l.window);
        let alpha = res.state("alpha").unwrap_or(&[]);
        let lc = bb_core::analysis::limit_cycle("alpha", &res.time, alpha, window);
        out["verify"] = serde_json::to_value(&lc)?;
        println!("\n  method              frequency (rad/s)   period (s)   peak-to-peak (rad)");
        for i in &rep.intersections {
            println!(
                "  describing function {:>17.4} {:>12.3} {:>20.5}",
                i.omega_rad_s, i.period_s, i.peak_to_peak
            );
        }
        match (lc.detected, lc.frequency_rad_s, lc.period_s) {
            (true, Some(w), Some(p)) => println!(
                "  simulation          {:>17.4} {:>12.3} {:>20.5}",
                w, p, lc.peak_to_peak
            ),
            _ => println!(
                "  simulation          no sustained oscillation in [{}, {}] s (p-p {:.5})",
                window[0], window[1], lc.peak_to_peak
            ),
        }
    }
    let mut files = Vec::new();
    if let Some(p) = &a.json {
        files.push((p.clone(), serde_json::to_string_pretty(&out)?.into_bytes()));
    }
    if let Some(p) = &a.plot {
        files.push((
            p.clone(),
            crate::output::figure(
                p,
                crate::plot::nyquist_svg(
                    &format!(
                        "Describing function of {}: the {}, -G(jw) against -1/N(A)",
                        sc.name,
                        super::reproduce::describe_band(&rep.nonlinearity)
                    ),
                    &rep,
                )?,
            )?,
        ));
    }
    write_all_or_nothing(&files)?;
    Ok(ExitCode::SUCCESS)
}
