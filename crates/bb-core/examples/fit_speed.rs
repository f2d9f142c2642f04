//! Time of the measured-data loop against the whole catalogue, per 2,400-sample log (issue
//! "A fit you can trust", item 4): the five shared synthetic logs, self-made single logs
//! with stick-slip and lag, and the self-made double and triple logs of the combined study.
//!
//! `cargo run --release -p bb-core --example fit_speed [FILTER...]` fits every log whose
//! label contains one of the filters (all without one) and prints a Markdown row per log:
//! the kinds found, wall and CPU seconds, and the load average before and after (the
//! machine's `/proc/loadavg`), so that a time is never quoted without its load, and the
//! work (the report's `work`: millions of right-hand sides of the window simulations, the
//! same on every run and any thread count, which a change is measured by). With
//! `BB_VERBOSE=1` the fit's progress lines go to stderr, each with its elapsed seconds: the
//! time per candidate and round.

#[path = "../tests/common.rs"]
mod common;

use bb_core::fit::{fit_with_series, SearchOptions};
use bb_core::measured::MeasuredData;
use std::path::PathBuf;
use std::time::Instant;

/// Self-made logs: a label and the `[[effect]]` tables injected.
const SELF_MADE: &[(&str, &str)] = &[
    (
        "self-made coulomb_beam (stick-slip)",
        "[[effect]]\nkind = \"coulomb_beam\"\ntc = 0.02\n",
    ),
    (
        "self-made coulomb_ball (stick-slip)",
        "[[effect]]\nkind = \"coulomb_ball\"\nf = 0.02\n",
    ),
    (
        "self-made actuator_lag",
        "[[effect]]\nkind = \"actuator_lag\"\ntau = 0.02\n",
    ),
    (
        "self-made backlash_deadzone",
        "[[effect]]\nkind = \"backlash_deadzone\"\na1 = 0.006\na2 = 0.004\ndalpha = 1e-4\ndalphadot = 0.002\n",
    ),
    (
        "self-made angle_offset + input_delay",
        "[[effect]]\nkind = \"angle_offset\"\nalpha0 = -0.006\n[[effect]]\nkind = \"input_delay\"\ndelay = 0.02\n",
    ),
    (
        "self-made coulomb_beam + backlash",
        "[[effect]]\nkind = \"coulomb_beam\"\ntc = 0.02\n[[effect]]\nkind = \"backlash\"\na1 = 0.003\n",
    ),
    (
        "self-made rolling_inertia + viscous_beam",
        "[[effect]]\nkind = \"rolling_inertia\"\nratio = 2.0\n[[effect]]\nkind = \"viscous_beam\"\nb = 0.1\n",
    ),
    (
        "self-made backlash_deadzone + viscous_ball",
        "[[effect]]\nkind = \"backlash_deadzone\"\na1 = 0.006\na2 = 0.004\ndalpha = 1e-4\ndalphadot = 0.002\n[[effect]]\nkind = \"viscous_ball\"\nc = 0.1\n",
    ),
    (
        "self-made viscous_ball + actuator_lag + ball_sensor",
        "[[effect]]\nkind = \"viscous_ball\"\nc = 0.15\n[[effect]]\nkind = \"actuator_lag\"\ntau = 0.02\n[[effect]]\nkind = \"ball_sensor\"\noffset = 0.005\nscale = 1.05\n",
    ),
    (
        "self-made angle_offset + coulomb_ball + saturation",
        "[[effect]]\nkind = \"angle_offset\"\nalpha0 = 0.008\n[[effect]]\nkind = \"coulomb_ball\"\nf = 0.02\n[[effect]]\nkind = \"saturation\"\nlimit = 0.7\n",
    ),
    (
        "self-made coulomb_ball + coulomb_beam (two stick-slips)",
        "[[effect]]\nkind = \"coulomb_ball\"\nf = 0.015\n[[effect]]\nkind = \"coulomb_beam\"\ntc = 0.015\n",
    ),
    (
        "self-made coulomb_beam + backlash_deadzone + input_delay",
        "[[effect]]\nkind = \"coulomb_beam\"\ntc = 0.015\n[[effect]]\nkind = \"backlash_deadzone\"\na1 = 0.005\na2 = 0.003\ndalpha = 1e-4\ndalphadot = 0.002\n[[effect]]\nkind = \"input_delay\"\ndelay = 0.03\n",
    ),
    (
        "self-made coulomb_ball + viscous_beam + actuator_lag",
        "[[effect]]\nkind = \"coulomb_ball\"\nf = 0.02\n[[effect]]\nkind = \"viscous_beam\"\nb = 0.1\n[[effect]]\nkind = \"actuator_lag\"\ntau = 0.03\n",
    ),
];

fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|s| s.split_whitespace().next().map(str::to_string))
        .unwrap_or_else(|| "?".into())
}

fn run(label: &str, manifest: &std::path::Path) {
    let data = match MeasuredData::load(manifest) {
        Ok(d) => d,
        Err(e) => {
            println!("| {label} | could not be loaded: {e} | | | | | |");
            return;
        }
    };
    let load0 = load_average();
    let (t0, cpu0) = (Instant::now(), common::cpu_seconds());
    // BB_VERBOSE=1: the fit's progress on stderr, each line with its elapsed seconds.
    let verbose = std::env::var_os("BB_VERBOSE").is_some();
    let mut say = |line: &str| {
        if verbose {
            eprintln!("{:7.1} {line}", t0.elapsed().as_secs_f64());
        }
    };
    let outcome = fit_with_series(&data, SearchOptions::default(), &mut say);
    let (wall, cpu) = (t0.elapsed().as_secs_f64(), common::cpu_seconds() - cpu0);
    let work = match &outcome {
        Ok(o) => format!("{:.1}", o.report.work.rhs_evaluations as f64 * 1e-6),
        Err(_) => String::new(),
    };
    let found = match outcome {
        Ok(o) => {
            let kinds: Vec<String> = o
                .report
                .effects
                .iter()
                .map(|f| {
                    let params: Vec<String> = f
                        .params
                        .iter()
                        .map(|(k, x)| format!("{k} {x:.4}"))
                        .collect();
                    format!("{} ({})", f.kind, params.join(", "))
                })
                .collect();
            if kinds.is_empty() {
                "none".to_string()
            } else {
                kinds.join("; ")
            }
        }
        Err(e) => format!("error: {e}"),
    };
    println!(
        "| {label} | {} | {found} | {wall:.1} | {cpu:.1} | {work} | {load0} -> {} |",
        data.t.len(),
        load_average()
    );
}

fn main() {
    let filters: Vec<String> = std::env::args().skip(1).collect();
    let wanted = |label: &str| filters.is_empty() || filters.iter().any(|f| label.contains(f));
    println!("| log | samples | found | wall (s) | CPU (s) | work (M rhs) | load (1 min) |");
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    let shared = common::shared_synthetic();
    for name in [
        "null",
        "viscous_ball",
        "backlash",
        "angle_offset",
        "rolling_inertia",
    ] {
        let label = format!("shared {name}");
        if wanted(&label) {
            run(&label, &shared.join(name).join("fit.toml"));
        }
    }
    for (i, (label, toml)) in SELF_MADE.iter().enumerate() {
        if !wanted(label) {
            continue;
        }
        let dir: PathBuf =
            std::env::temp_dir().join(format!("bbsim-speed-{}-{i}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temporary folder");
        let manifest = common::make_log(&dir, toml, 300 + i as u64, 120.0);
        run(label, &manifest);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
