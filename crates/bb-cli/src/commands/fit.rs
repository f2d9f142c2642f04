//! `bb fit MANIFEST --out report.json [--plot report.svg] [--validate OTHER] [--discover]`: the
//! measured-data loop.

use crate::output::write_all_or_nothing;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `bb fit`.
#[derive(clap::Args)]
pub struct Args {
    /// Measured-data manifest (TOML, FORMATS.md section 5).
    pub manifest: PathBuf,
    /// Fit report (JSON, FORMATS.md section 7).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Prediction horizon in s (overrides `[fit] horizon_s` of the manifest).
    #[arg(long)]
    pub horizon: Option<f64>,
    /// Plots of the residual before and after, its autocorrelation, measured vs predicted (SVG).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// A second log of the same rig (its manifest): every step's model (declared, then after
    /// each added effect) is evaluated on it, in the report's `validation` section.
    #[arg(long, value_name = "OTHER_MANIFEST")]
    pub validate: Option<PathBuf>,
    /// Look beyond the catalogue for the terms that explain the residual (named forces on the
    /// ball and the beam, position-sensor errors), judged beside the catalogue's effects in
    /// every round. Without it the fit uses the catalogue alone.
    #[arg(long, conflicts_with = "no_discover")]
    pub discover: bool,
    /// After the catalogue, look beyond it only if a residual test still fails.
    #[arg(long, conflicts_with = "no_discover")]
    pub discover_after: bool,
    /// The catalogue alone (the default).
    #[arg(long)]
    pub no_discover: bool,
}

/// Run the loop; progress (the fit's lines, with a bar on a terminal) goes to stderr, the report to `--out` (and stdout without it).
pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    let data = bb_core::measured::MeasuredData::load_with_horizon(&a.manifest, a.horizon)?;
    let mut inputs: Vec<(&str, std::path::PathBuf)> = vec![
        ("manifest", a.manifest.clone()),
        ("manifest's log", data.csv_path()),
    ];
    // Loaded (and checked) before the fit, so a bad validation log fails at once; the fit's
    // horizon is used on it.
    let validate = match &a.validate {
        None => None,
        Some(p) => {
            let v = bb_core::measured::MeasuredData::load(p)?;
            inputs.push(("validation manifest", p.clone()));
            inputs.push(("validation log", v.csv_path()));
            Some(v)
        }
    };
    let inputs: Vec<(&str, &std::path::Path)> =
        inputs.iter().map(|(n, p)| (*n, p.as_path())).collect();
    let outputs: Vec<(&str, &std::path::Path)> = [("--out", &a.out), ("--plot", &a.plot)]
        .into_iter()
        .filter_map(|(n, p)| p.as_deref().map(|p| (n, p)))
        .collect();
    crate::output::check_outputs(&inputs, &outputs)?;
    let mut progress = crate::progress::FitProgress::new();
    crate::interrupt::cancellable();
    let outcome = bb_core::fit::fit_validated(
        &data,
        validate.as_ref(),
        bb_core::fit::SearchOptions {
            discover: if a.discover {
                bb_core::fit::discover::DiscoverMode::On
            } else if a.discover_after {
                bb_core::fit::discover::DiscoverMode::Auto
            } else {
                bb_core::fit::discover::DiscoverMode::Off
            },
            ..bb_core::fit::SearchOptions::default()
        },
        &mut progress,
    );
    progress.finish();
    let outcome = outcome?;
    // Through a JSON value: its keys sort, as FORMATS.md section 7's examples do.
    let report = serde_json::to_value(&outcome.report)?;
    let report = &report;
    let text = serde_json::to_string_pretty(report)?;
    let mut files = Vec::new();
    if let Some(p) = &a.out {
        files.push((p.clone(), text.clone().into_bytes()));
    }
    if let Some(p) = &a.plot {
        files.push((
            p.clone(),
            crate::output::figure(
                p,
                crate::plot::fit_svg(
                    &format!(
                        "Fit of {}: {} s window predictions, declared and fitted model ({})",
                        data.manifest.display(),
                        data.horizon_s,
                        fitted_effects(report)
                    ),
                    report,
                    &outcome.series,
                )?,
            )?,
        ));
    }
    write_all_or_nothing(&files)?;
    if a.out.is_none() {
        println!("{text}");
    }
    Ok(ExitCode::SUCCESS)
}

/// The fitted effects of a report, `viscous_ball c = 0.148` ..., or "no effect added".
pub fn fitted_effects(report: &serde_json::Value) -> String {
    let list: Vec<String> = report["effects"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|e| {
                    let params: Vec<String> = e["params"]
                        .as_object()
                        .map(|m| {
                            m.iter()
                                .filter_map(|(k, v)| v.as_f64().map(|v| format!("{k} = {v:.4}")))
                                .collect()
                        })
                        .unwrap_or_default();
                    format!(
                        "{} {}",
                        e["kind"].as_str().unwrap_or("?"),
                        params.join(", ")
                    )
                })
                .collect()
        })
        .unwrap_or_default();
    if list.is_empty() {
        "no effect added".into()
    } else {
        list.join("; ")
    }
}
