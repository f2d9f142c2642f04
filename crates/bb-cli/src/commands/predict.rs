//! `bb predict MANIFEST --model report.json [--out pred.json]`.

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
}

/// Evaluate the declared and the fitted model on the log.
pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    let data = bb_core::measured::MeasuredData::load(&a.manifest)?;
    for w in &data.warnings {
        eprintln!("warning: {w}");
    }
    if let Some(out) = &a.out {
        crate::output::check_outputs(
            &[
                ("manifest", &a.manifest),
                ("manifest's log", &data.csv_path()),
                ("model", &a.model),
            ],
            &[("--out", out)],
        )?;
    }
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
    let pred = bb_core::fit::predict(&data, &model)?;
    let out = serde_json::to_string_pretty(&pred)?;
    if let Some(p) = &a.out {
        write_all_or_nothing(&[(p.clone(), out.clone().into_bytes())])?;
    }
    println!("{out}");
    Ok(ExitCode::SUCCESS)
}
