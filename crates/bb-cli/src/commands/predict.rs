//! `bb predict MANIFEST --model report.json [--out pred.json] [--plot compare.png]`.

use crate::output::write_all_or_nothing;
use anyhow::Context;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `bb predict`.
#[derive(clap::Args)]
pub struct Args {
    /// Measured-data manifest of another log of the same rig.
    pub manifest: PathBuf,
    /// A fit report (its `model` section is evaluated).
    #[arg(long)]
    pub model: PathBuf,
    /// Where to write `{ horizon_s, before, after }` (JSON).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The compare and residual figure (.svg or .png): measured, declared and fitted
    /// model's predictions with their fit %, errors, the residual's autocorrelation and its
    /// cross-correlation with the input.
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

/// Evaluate the declared and the fitted model on the log.
pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    let data = bb_core::measured::MeasuredData::load(&a.manifest)?;
    for w in &data.warnings {
        eprintln!("warning: {w}");
    }
    let outputs: Vec<(&str, &std::path::Path)> = [("--out", &a.out), ("--plot", &a.plot)]
        .into_iter()
        .filter_map(|(n, p)| p.as_deref().map(|p| (n, p)))
        .collect();
    crate::output::check_outputs(
        &[
            ("manifest", &a.manifest),
            ("manifest's log", &data.csv_path()),
            ("model", &a.model),
        ],
        &outputs,
    )?;
    let text = std::fs::read_to_string(&a.model).map_err(|source| bb_core::Error::Io {
        path: a.model.display().to_string(),
        source,
    })?;
    let model: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| {
            bb_core::Error::Data(bb_core::error::DataError::Invalid {
                file: a.model.display().to_string(),
                line: Some(e.line()),
                column: None,
                message: e.to_string(),
            })
        })
        .context("reading the model")?;
    let t0 = std::time::Instant::now();
    if data.t.len() > 100_000 {
        eprintln!(
            "predicting {} samples ({} windows of {} s): the declared model, then the fitted one",
            data.t.len(),
            data.t.len() / data.window_len(data.horizon_s).max(1),
            data.horizon_s
        );
    }
    let bar = crate::progress::count_bar("windows");
    let pred = bb_core::fit::predict_with_progress(&data, &model, a.plot.is_some(), &|d, n| {
        if bar.length() != Some(n as u64) {
            bar.set_length(n as u64);
        }
        bar.set_position(d as u64);
    });
    bar.finish_and_clear();
    let (pred, series) = pred?;
    if data.t.len() > 100_000 {
        eprintln!("done in {:.1} s", t0.elapsed().as_secs_f64());
    }
    let out = serde_json::to_string_pretty(&pred)?;
    let mut files = Vec::new();
    if let Some(p) = &a.out {
        files.push((p.clone(), out.clone().into_bytes()));
    }
    if let Some(p) = &a.plot {
        // A fit report names its added effects; a bare model lists its whole effect list.
        let effects = if model.get("effects").is_some() {
            super::fit::fitted_effects(&model)
        } else {
            let m = model.get("model").unwrap_or(&model);
            let kinds: Vec<&str> = m["effect"]
                .as_array()
                .map(|a| a.iter().filter_map(|e| e["kind"].as_str()).collect())
                .unwrap_or_default();
            if kinds.is_empty() {
                "no effect".into()
            } else {
                kinds.join(", ")
            }
        };
        let title = format!(
            "Prediction on {}: {} s windows, the declared model and the model of {} ({})",
            a.manifest.display(),
            data.horizon_s,
            a.model.display(),
            effects
        );
        files.push((
            p.clone(),
            crate::output::figure(p, crate::plot::fit_svg(&title, &pred, &series)?)?,
        ));
    }
    write_all_or_nothing(&files)?;
    println!("{out}");
    Ok(ExitCode::SUCCESS)
}
