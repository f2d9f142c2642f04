//! `bb reproduce [--out DIR]`: every reproducible number and figure of the papers.

use crate::output::write_all_or_nothing;
use anyhow::Context;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Arguments of `bb reproduce`.
#[derive(clap::Args)]
pub struct Args {
    /// Output folder: reproduce.json, REPORT.md and one plot per figure-like result.
    #[arg(long, default_value = "out/reproduce")]
    pub out: PathBuf,
    /// The independent reference values (default ../shared/reference/reference.json).
    #[arg(long)]
    pub reference: Option<PathBuf>,
    /// Folder of the shipped scenarios (default ./scenarios).
    #[arg(long)]
    pub scenarios: Option<PathBuf>,
}

fn first_existing(cands: &[PathBuf]) -> Option<PathBuf> {
    cands.iter().find(|p| p.exists()).cloned()
}

/// Run every item and write the outputs.
pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    let here = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let scen = a
        .scenarios
        .clone()
        .or_else(|| first_existing(&[PathBuf::from("scenarios"), here.join("scenarios")]))
        .ok_or_else(|| anyhow::anyhow!("scenarios folder not found: pass --scenarios"))?;
    let refp = a
        .reference
        .clone()
        .or_else(|| {
            first_existing(&[
                PathBuf::from("../shared/reference/reference.json"),
                here.join("../shared/reference/reference.json"),
            ])
        })
        .ok_or_else(|| anyhow::anyhow!("reference values not found: pass --reference"))?;
    let text = std::fs::read_to_string(&refp).map_err(|source| bb_core::Error::Io {
        path: refp.display().to_string(),
        source,
    })?;
    let reference: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", refp.display()))?;
    let start = std::time::Instant::now();
    let mut progress = |id: &str| eprintln!("[{:6.1} s] {id}", start.elapsed().as_secs_f64());
    let rep = crate::reproduce::reproduce(&scen, &reference, &mut progress)?;
    let mut files: Vec<(PathBuf, Vec<u8>)> = vec![
        (
            a.out.join("reproduce.json"),
            serde_json::to_string_pretty(&rep.rows)?.into_bytes(),
        ),
        (
            a.out.join("REPORT.md"),
            crate::reproduce::report_markdown(&rep).into_bytes(),
        ),
    ];
    for f in &rep.figures {
        files.push((
            a.out.join(format!("{}.svg", f.name)),
            crate::plot::trajectory_svg(&f.scenario, &f.run, &f.summary, &f.caption)?.into_bytes(),
        ));
    }
    for o in &rep.overlays {
        files.push((
            a.out.join(format!("{}.svg", o.name)),
            crate::plot::overlay_svg(o)?.into_bytes(),
        ));
    }
    for (n, d) in &rep.nyquist {
        files.push((
            a.out.join(format!("fig5_nyquist_{}.svg", n.to_lowercase())),
            crate::plot::nyquist_svg(
                &format!(
                    "He Zhen Fig. 5: describing function of the {} with {}, -G(jw) against -1/N(A)",
                    describe_band(&d.nonlinearity),
                    n.replace("Kd", "K_d")
                ),
                d,
            )?
            .into_bytes(),
        ));
    }
    write_all_or_nothing(&files)?;
    let matched = rep.rows.iter().filter(|r| r.status == "match").count();
    let differs = rep.rows.iter().filter(|r| r.status == "differs").count();
    for r in &rep.rows {
        println!("{:<70} {}", r.id, r.status);
    }
    for (id, why) in &rep.skipped {
        println!("{id:<70} not run: {why}");
    }
    println!(
        "{} rows: {matched} match, {differs} differ, {} not reproducible; {} items not run; written to {} in {:.1} s",
        rep.rows.len(),
        rep.rows.len() - matched - differs,
        rep.skipped.len(),
        a.out.display(),
        start.elapsed().as_secs_f64()
    );
    Ok(ExitCode::SUCCESS)
}

/// `backlash (a1 = 0.007 rad)` from a describing-function report's `nonlinearity`.
pub fn describe_band(nl: &serde_json::Value) -> String {
    let kind = nl["kind"].as_str().unwrap_or("band");
    let params: Vec<String> = nl
        .as_object()
        .map(|m| {
            m.iter()
                .filter_map(|(k, v)| v.as_f64().map(|v| format!("{k} = {v} rad")))
                .collect()
        })
        .unwrap_or_default();
    if params.is_empty() {
        kind.to_string()
    } else {
        format!("{kind} ({})", params.join(", "))
    }
}
