//! The loop beyond the catalogue (issue "Beyond the catalogue"): self-made logs (the engine
//! in the shared null manifest's closed loop) with effects that are not in the catalogue, at
//! two magnitudes each, plus null logs; fitted against the whole catalogue and then with the
//! discovery stage on.
//!
//! `cargo run --release -p bb-core --example discover [FILTER...]` prints one Markdown row per
//! log: the catalogue effects the fit kept, the terms found against the truth, the fit % of x
//! after the catalogue and after the terms, the autocorrelation lags of x's residual outside
//! the 99 % bound before and after, and wall / CPU seconds with the load.
//! `--catalogue-only` fits with the discovery stage off instead (what the catalogue alone
//! claims on these logs).
//! `--keep DIR` keeps every log in `DIR/<label>/` (`log.toml`, `log.csv`) with its report
//! (`report.json`): the input of `bench/sindy_compare.py`.

#[path = "../tests/common.rs"]
mod common;

use bb_core::fit::discover::DiscoverMode;
use bb_core::fit::{fit_with_series, SearchOptions};
use bb_core::measured::MeasuredData;
use std::time::Instant;

/// Label, injected `[[effect]]` tables, and the truth as (term, value) in the fit's units.
type Case = (&'static str, &'static str, &'static [(&'static str, f64)]);

/// m g of the shared rig (N).
const MG: f64 = 0.27 * 9.81;

const CASES: &[Case] = &[
    ("null (seed 401)", "", &[]),
    ("null (seed 402)", "", &[]),
    (
        "bowed track 0.1 rad/m",
        "[[effect]]\nkind = \"force_terms\"\nx = 0.26487\n",
        &[("x", 0.1 * MG)],
    ),
    (
        "bowed track -0.3 rad/m (sagging)",
        "[[effect]]\nkind = \"force_terms\"\nx = -0.79461\n",
        &[("x", -0.3 * MG)],
    ),
    (
        "quadratic drag 0.5",
        "[[effect]]\nkind = \"force_terms\"\nxd_abs_xd = -0.5\n",
        &[("xd_abs_xd", -0.5)],
    ),
    (
        "quadratic drag 2",
        "[[effect]]\nkind = \"force_terms\"\nxd_abs_xd = -2.0\n",
        &[("xd_abs_xd", -2.0)],
    ),
    (
        "wavy track 5 mrad, 40 mm",
        "[[effect]]\nkind = \"force_terms\"\nwave_sin = 0.0132435\nwavelength = 0.04\n",
        &[("wave_sin", 0.005 * MG), ("wavelength", 0.04)],
    ),
    (
        "wavy track 15 mrad, 40 mm",
        "[[effect]]\nkind = \"force_terms\"\nwave_sin = 0.0397305\nwavelength = 0.04\n",
        &[("wave_sin", 0.015 * MG), ("wavelength", 0.04)],
    ),
    (
        "cubic sensor 1 mm at 0.1 m",
        "[[effect]]\nkind = \"force_terms\"\nsensor_x3 = 1.0\n",
        &[("sensor_x3", 1.0)],
    ),
    (
        "cubic sensor 3 mm at 0.1 m",
        "[[effect]]\nkind = \"force_terms\"\nsensor_x3 = 3.0\n",
        &[("sensor_x3", 3.0)],
    ),
];

fn load() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().next().unwrap_or("?").to_string())
        .unwrap_or_else(|_| "?".into())
}

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let catalogue_only = args.iter().any(|a| a == "--catalogue-only");
    args.retain(|a| a != "--catalogue-only");
    let keep = args.iter().position(|a| a == "--keep").map(|i| {
        let d = args.get(i + 1).cloned().expect("--keep DIR");
        args.drain(i..=i + 1);
        std::path::PathBuf::from(d)
    });
    println!("| log | catalogue kept | terms found (truth) | fit % x: catalogue / terms | acf lags out: catalogue / terms | wall / CPU s (load) |");
    println!("| --- | --- | --- | --- | --- | --- |");
    for (i, (label, effect, truth)) in CASES.iter().enumerate() {
        if !args.is_empty() && !args.iter().any(|f| label.contains(f.as_str())) {
            continue;
        }
        let name: String = label
            .chars()
            .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
            .collect();
        let dir = match &keep {
            Some(k) => k.join(&name),
            None => std::env::temp_dir().join(format!("bbsim-discover-{}-{i}", std::process::id())),
        };
        std::fs::create_dir_all(&dir).expect("log folder");
        let manifest = common::make_log(&dir, effect, 400 + i as u64 + 1, 120.0);
        let data = MeasuredData::load(&manifest).expect("log");
        let opts = SearchOptions {
            discover: if catalogue_only {
                DiscoverMode::Off
            } else {
                DiscoverMode::On
            },
            ..SearchOptions::default()
        };
        let load0 = load();
        if keep.is_none() {
            let _ = std::fs::remove_dir_all(&dir);
        }
        let (t0, c0) = (Instant::now(), common::cpu_seconds());
        // BB_VERBOSE=1 prints the fit's progress lines to stderr.
        let verbose = std::env::var_os("BB_VERBOSE").is_some();
        let mut say = |line: &str| {
            if verbose {
                eprintln!("{line}");
            }
        };
        let out = fit_with_series(&data, opts, &mut say).expect("fit");
        let (wall, cpu) = (t0.elapsed().as_secs_f64(), common::cpu_seconds() - c0);
        let r = &out.report;
        let kept: Vec<String> = r
            .effects
            .iter()
            .filter(|e| e.kind != "force_terms")
            .map(|e| {
                let p: Vec<String> = e
                    .params
                    .iter()
                    .map(|(k, v)| format!("{k} {v:.4}"))
                    .collect();
                format!("{} {}", e.kind, p.join(" "))
            })
            .collect();
        if catalogue_only {
            let kinds: Vec<String> = r
                .effects
                .iter()
                .map(|e| {
                    let p: Vec<String> = e
                        .params
                        .iter()
                        .map(|(k, v)| format!("{k} {v:.4}"))
                        .collect();
                    format!("{} {} (delta BIC {:.0})", e.kind, p.join(" "), e.delta_bic)
                })
                .collect();
            println!(
                "| {label} | catalogue only: {} | | fit % x {:.2} | | {wall:.1} / {cpu:.1} ({load0}-{}) |",
                if kinds.is_empty() { "none".into() } else { kinds.join(", ") },
                r.after.get("x").map_or(f64::NAN, |m| m.fit_percent),
                load()
            );
            continue;
        }
        let d = r.discovery.as_ref().expect("discovery ran");
        let truth_of = |t: &str| truth.iter().find(|(k, _)| *k == t).map(|(_, v)| *v);
        let mut found: Vec<String> = d
            .found
            .iter()
            .map(|f| match truth_of(&f.term) {
                Some(v) => format!("{} {:.4} ({:.4})", f.term, f.value, v),
                None => format!("{} {:.4} (0)", f.term, f.value),
            })
            .collect();
        if let Some(eff) = r.effects.iter().find(|e| e.kind == "force_terms") {
            if let Some(l) = eff.params.get("wavelength") {
                found.push(format!(
                    "wavelength {:.4} ({})",
                    l,
                    truth_of("wavelength").map_or("-".into(), |v| format!("{v:.4}"))
                ));
            }
        }
        let fx = |m: &std::collections::BTreeMap<String, bb_core::fit::OutputMetric>| {
            m.get("x").map_or(f64::NAN, |v| v.fit_percent)
        };
        let acf = |after: bool| {
            d.residual_tests.as_ref().map_or(0, |t| {
                let m = if after { &t.after } else { &t.before };
                m.get("x").map_or(0, |v| v.autocorrelation_outside)
            })
        };
        println!(
            "| {label} | {} | {} | {:.2} / {:.2} | {} / {} | {wall:.1} / {cpu:.1} ({load0}-{}) |",
            if kept.is_empty() {
                "none".into()
            } else {
                kept.join(", ")
            },
            if found.is_empty() {
                format!("none ({})", d.reason.clone().unwrap_or_default())
            } else {
                found.join(", ")
            },
            fx(&d.before),
            fx(&d.after),
            acf(false),
            acf(true),
            load()
        );
        if keep.is_some() {
            std::fs::write(
                dir.join("report.json"),
                serde_json::to_string_pretty(r).expect("json"),
            )
            .expect("write");
        }
    }
}
