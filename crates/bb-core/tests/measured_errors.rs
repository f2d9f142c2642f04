//! Every error case of FORMATS.md section 5: a clear message naming file, line or column.

use bb_core::measured::MeasuredData;
use bb_core::Error;
use std::path::{Path, PathBuf};

const MANIFEST: &str = r#"
[data]
file = "log.csv"
time_column = "t"
sample_time = 0.05
[signals]
input = "tau"
reference = "x_ref"
outputs = { x = "x", alpha = "alpha" }
[plant]
model = "he2007"
m = 0.27
r = 0.02
Ib = 4.32e-5
Iw = 0.1402
[fit]
horizon_s = 0.2
"#;

fn csv_rows(n: usize) -> String {
    let mut s = String::from("t,x_ref,tau,x,alpha\n");
    for k in 0..n {
        s.push_str(&format!(
            "{},0.1,0.01,{},{}\n",
            k as f64 * 0.05,
            1e-3 * k as f64,
            1e-4 * k as f64
        ));
    }
    s
}

struct Case {
    dir: PathBuf,
}

impl Case {
    fn new(tag: &str, manifest: &str, csv: &str) -> Case {
        let dir = std::env::temp_dir().join(format!("bbsim-measured-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("m.toml"), manifest).unwrap();
        std::fs::write(dir.join("log.csv"), csv).unwrap();
        Case { dir }
    }
    fn err(&self) -> String {
        match MeasuredData::load(&self.dir.join("m.toml")) {
            Ok(_) => panic!("expected an error"),
            Err(Error::Data(e)) => e.to_string(),
            Err(e) => panic!("not a data error: {e}"),
        }
    }
}

impl Drop for Case {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn loads(path: &Path) -> MeasuredData {
    MeasuredData::load(path).unwrap()
}

#[test]
fn test_valid_log_loads() {
    let c = Case::new("ok", MANIFEST, &csv_rows(20));
    let d = loads(&c.dir.join("m.toml"));
    assert_eq!(d.t.len(), 20);
    assert_eq!(d.outputs.len(), 2);
    assert!((d.ts - 0.05).abs() < 1e-12);
}

#[test]
fn test_missing_column() {
    let c = Case::new("col", MANIFEST, &csv_rows(20).replace("alpha", "beta"));
    let e = c.err();
    assert!(
        e.contains("log.csv:1") && e.contains("column \"alpha\"") && e.contains("missing column"),
        "{e}"
    );
}

#[test]
fn test_non_numeric_cell() {
    let csv = csv_rows(20).replacen("0.01,", "abc,", 3);
    let c = Case::new("num", MANIFEST, &csv);
    let e = c.err();
    assert!(
        e.contains("log.csv:2") && e.contains("column \"tau\"") && e.contains("\"abc\""),
        "{e}"
    );
}

#[test]
fn test_nan_and_inf_cells() {
    let mut rows: Vec<String> = csv_rows(20).lines().map(str::to_string).collect();
    rows[5] = "0.2,0.1,NaN,0.004,0.0004".into();
    let c = Case::new("nan", MANIFEST, &(rows.join("\n") + "\n"));
    let e = c.err();
    assert!(
        e.contains("log.csv:6") && e.contains("tau") && e.contains("finite"),
        "{e}"
    );
    rows[5] = "0.2,0.1,0.01,inf,0.0004".into();
    let c = Case::new("inf", MANIFEST, &(rows.join("\n") + "\n"));
    assert!(c.err().contains("column \"x\""));
}

#[test]
fn test_non_increasing_and_irregular_time() {
    let mut rows: Vec<String> = csv_rows(20).lines().map(str::to_string).collect();
    rows[6] = "0.2,0.1,0.01,0.005,0.0005".into(); // same time as the row before
    let c = Case::new("dup", MANIFEST, &(rows.join("\n") + "\n"));
    let e = c.err();
    assert!(
        e.contains("log.csv:7") && e.contains("does not increase"),
        "{e}"
    );
    // A gap: one sample missing.
    let rows: Vec<String> = csv_rows(21)
        .lines()
        .enumerate()
        .filter(|(i, _)| *i != 10)
        .map(|(_, l)| l.to_string())
        .collect();
    let c = Case::new("gap", MANIFEST, &(rows.join("\n") + "\n"));
    let e = c.err();
    assert!(
        e.contains("irregular time stamps") && e.contains("gap"),
        "{e}"
    );
    // 0.5 % jitter is accepted.
    let rows: Vec<String> = csv_rows(20)
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i == 5 {
                l.replacen("0.2,", "0.20025,", 1)
            } else {
                l.to_string()
            }
        })
        .collect();
    let c = Case::new("jitter", MANIFEST, &(rows.join("\n") + "\n"));
    loads(&c.dir.join("m.toml"));
}

#[test]
fn test_fewer_samples_than_two_horizons() {
    let c = Case::new("short", MANIFEST, &csv_rows(7));
    let e = c.err();
    assert!(e.contains("fewer than two horizons"), "{e}");
}

#[test]
fn test_unknown_kinds_and_keys() {
    let c = Case::new(
        "plant",
        &MANIFEST.replace("model = \"he2007\"", "model = \"segway\""),
        &csv_rows(20),
    );
    assert!(c.err().contains("segway"));
    let c = Case::new(
        "key",
        &MANIFEST.replace("m = 0.27", "m = 0.27\nmass = 1"),
        &csv_rows(20),
    );
    let e = c.err();
    assert!(e.contains("m.toml") && e.contains("mass"), "{e}");
    let c = Case::new(
        "eff",
        &format!("{MANIFEST}\n[[effect]]\nkind = \"glue\"\n"),
        &csv_rows(20),
    );
    assert!(c.err().contains("glue"));
    let c = Case::new(
        "ctl",
        &format!("{MANIFEST}\n[controller]\nkind = \"fuzzy\"\n"),
        &csv_rows(20),
    );
    assert!(c.err().contains("fuzzy"));
}

#[test]
fn test_non_positive_mass_length_sample_time_horizon() {
    for (from, to, needle) in [
        ("m = 0.27", "m = -0.27", "plant.m: must be > 0, got -0.27"),
        ("r = 0.02", "r = 0", "plant.r: must be > 0, got 0"),
        (
            "sample_time = 0.05",
            "sample_time = 0",
            "data.sample_time: must be > 0",
        ),
        (
            "horizon_s = 0.2",
            "horizon_s = -1",
            "fit.horizon_s: must be > 0",
        ),
    ] {
        let c = Case::new("range", &MANIFEST.replace(from, to), &csv_rows(20));
        let e = c.err();
        assert!(e.contains("m.toml") && e.contains(needle), "{e}");
    }
}

#[test]
fn test_unknown_output_state() {
    let c = Case::new(
        "out",
        &MANIFEST.replace("alpha = \"alpha\"", "theta = \"alpha\""),
        &csv_rows(20),
    );
    let e = c.err();
    assert!(e.contains("theta") && e.contains("not a state"), "{e}");
}
