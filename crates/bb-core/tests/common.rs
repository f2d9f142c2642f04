//! Shared helpers of the integration tests.
#![allow(dead_code)]

use bb_core::scenario::Scenario;
use std::path::{Path, PathBuf};

/// Path of a shipped scenario.
pub fn scenario_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(name)
}

/// Load a shipped scenario.
pub fn load(name: &str) -> Scenario {
    Scenario::load(&scenario_path(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The He Zhen rig in the convention that reproduces the paper's gains, as TOML.
pub const HE_PLANT_LINEAR: &str = r#"
[plant]
model = "he2007"
equations = "linear"
m = 0.27
r = 0.02
Ib = 4.32e-5
Iw = 0.1402
g = 9.8
J = 0.1402
input_gain = 0.49
"#;

pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// The shared synthetic logs (`../shared/data/synthetic`).
pub fn shared_synthetic() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/synthetic")
}

/// A self-made log in `dir`: the engine in the closed loop of the shared null manifest (its
/// plant, controller, noise and quantisation) with `effect` added, a 0.1 m square wave of
/// period 20 s for `t_end` s. Returns the manifest (`log.toml`, with `log.csv`).
pub fn make_log(dir: &Path, effect: &str, seed: u64, t_end: f64) -> PathBuf {
    let manifest = std::fs::read_to_string(shared_synthetic().join("null/fit.toml")).unwrap();
    let table = |name: &str| -> String {
        let start = manifest.find(&format!("[{name}]")).unwrap();
        let rest = &manifest[start..];
        let end = rest[1..].find("\n[").map_or(rest.len(), |e| e + 1);
        rest[..end].to_string()
    };
    let scenario = format!(
        "{}\n{effect}\n{}\n{}\nseed = {seed}\n[reference]\nkind = \"square\"\namplitude = 0.1\nperiod = 20.0\n[sim]\nt_end = {t_end:?}\nrtol = 1e-10\natol = 1e-12\n",
        table("plant"),
        table("controller"),
        table("sensors").trim_end()
    );
    let sc = Scenario::from_toml_str(&scenario, "make_log", None)
        .unwrap_or_else(|e| panic!("{e}\n{scenario}"));
    let r = bb_core::sim::simulate(&sc).unwrap();
    std::fs::write(
        dir.join("log.csv"),
        r.measured_log_csv("tau", &["x", "alpha"]),
    )
    .unwrap();
    let m = manifest.replace("file = \"fit.csv\"", "file = \"log.csv\"");
    let p = dir.join("log.toml");
    std::fs::write(&p, m).unwrap();
    p
}

/// A fixed seed and `cases` cases in the suite, so that a run is the same on every machine;
/// `BB_PROPTEST_SEED=<u64>` and `BB_PROPTEST_CASES=<n>` run a longer study with another seed
/// (`BB_PROPTEST_SEED=random` draws one and prints it).
pub fn proptest_config(cases: u32) -> proptest::test_runner::Config {
    use proptest::test_runner::RngSeed;
    let seed = match std::env::var("BB_PROPTEST_SEED").as_deref() {
        Err(_) => 20261216,
        Ok("random") => std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos() as u64)
            .unwrap_or(1),
        Ok(v) => v
            .parse()
            .expect("BB_PROPTEST_SEED: an integer or \"random\""),
    };
    let cases = std::env::var("BB_PROPTEST_CASES")
        .map(|v| v.parse().expect("BB_PROPTEST_CASES: an integer"))
        .unwrap_or(cases);
    eprintln!("BB_PROPTEST_SEED={seed} BB_PROPTEST_CASES={cases}");
    proptest::test_runner::Config {
        cases,
        rng_seed: RngSeed::Fixed(seed),
        ..proptest::test_runner::Config::default()
    }
}

/// CPU seconds of this process (user + system), from /proc (0 where there is none).
pub fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let after = stat.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = after.split_whitespace().collect();
    let get = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (get(11) + get(12)) / 100.0
}
