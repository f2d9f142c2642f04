//! The measured-data loop on logs with undeclared effects.
//!
//! Two sources: the shared synthetic logs (truth in `truth.json`), and logs this suite makes
//! itself with the engine's simulator in the closed loop of the synthetic manifest (its
//! plant, controller, noise and quantisation), one or two magnitudes of every catalogue
//! effect. Each must yield the injected kind first with its parameters within 25 %; a log
//! without an undeclared effect must yield none.
//!
//! CI runs one magnitude of every effect (and two of `backlash_deadzone`); the second
//! magnitudes are `#[ignore]`d, a study run once outside CI:
//! `cargo test --release -p bb-core --test fit_effects -- --ignored`.

use bb_core::fit::{fit, SearchOptions};
use bb_core::measured::MeasuredData;
use serde_json::Value;
use std::path::{Path, PathBuf};

mod common;

fn shared() -> PathBuf {
    common::shared_synthetic()
}

fn run_fit(manifest: &Path) -> Value {
    let data =
        MeasuredData::load(manifest).unwrap_or_else(|e| panic!("{}: {e}", manifest.display()));
    fit(&data, SearchOptions::default(), &mut ()).unwrap()
}

fn check(report: &Value, kind: Option<&str>, truth: &[(&str, f64)], label: &str) {
    let effects = report["effects"].as_array().unwrap();
    let before = report["before"]["x"]["fit_percent"].as_f64().unwrap();
    let after = report["after"]["x"]["fit_percent"].as_f64().unwrap();
    eprintln!(
        "{label}: fit % of x {before:.2} -> {after:.2}; effects {}",
        serde_json::to_string(&report["effects"]).unwrap()
    );
    match kind {
        None => assert!(
            effects.is_empty(),
            "{label}: expected no effect, found {effects:?}"
        ),
        Some(k) => {
            assert!(
                !effects.is_empty(),
                "{label}: no effect found (tried: {})",
                report["tried"]
            );
            // The injected kind must come first, or be reported as confusable with the first
            // (explaining the residual equally well); then its own round-1 fit must be right.
            let first = &effects[0];
            let params = if first["kind"] == k {
                first["params"].clone()
            } else {
                let confusable: Vec<&str> = first["confusable_with"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .filter_map(|v| v.as_str())
                    .collect();
                assert!(
                    confusable.contains(&k),
                    "{label}: first effect {first} (report: {})",
                    report["effects"]
                );
                report["tried"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .find(|t| t["round"] == 1 && t["kind"] == k)
                    .unwrap()["params"]
                    .clone()
            };
            for (name, want) in truth {
                let got = params[*name].as_f64().unwrap();
                assert!(
                    ((got - want) / want).abs() < 0.25,
                    "{label}: {name} = {got}, truth {want}"
                );
            }
            assert!(after >= before, "{label}: fit got worse");
        }
    }
}

fn truth_of(dir: &Path) -> (Option<String>, Vec<(String, f64)>) {
    let t: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("truth.json")).unwrap()).unwrap();
    let eff = t["effects"].as_object().unwrap();
    match eff.iter().next() {
        None => (None, vec![]),
        Some((k, v)) => (
            Some(k.clone()),
            v.as_object()
                .unwrap()
                .iter()
                .map(|(n, x)| (n.clone(), x.as_f64().unwrap()))
                .collect(),
        ),
    }
}

fn shared_case(name: &str) {
    let dir = shared().join(name);
    let (kind, truth) = truth_of(&dir);
    let truth: Vec<(&str, f64)> = truth.iter().map(|(k, v)| (k.as_str(), *v)).collect();
    let data = MeasuredData::load(&dir.join("fit.toml")).unwrap();
    let val = MeasuredData::load(&dir.join("val.toml")).unwrap();
    let outcome =
        bb_core::fit::fit_validated(&data, Some(&val), SearchOptions::default(), &mut ()).unwrap();
    let report = serde_json::to_value(&outcome.report).unwrap();
    check(&report, kind.as_deref(), &truth, &format!("shared/{name}"));
    // The fitted model on the validation log of the same rig.
    let pred = bb_core::fit::predict(&val, &report).unwrap();
    // `--validate`: one step per added effect after the declared model; the first is the
    // declared model and the last the fitted one, as `bb predict` evaluates them.
    let steps = report["validation"]["steps"].as_array().unwrap();
    assert_eq!(steps.len(), 1 + report["effects"].as_array().unwrap().len());
    for (step, which) in [(&steps[0], "before"), (steps.last().unwrap(), "after")] {
        for out in ["x", "alpha"] {
            let (a, b) = (
                step["metrics"][out]["rmse"].as_f64().unwrap(),
                pred[which][out]["rmse"].as_f64().unwrap(),
            );
            assert!(
                ((a - b) / b).abs() < 1e-9,
                "shared/{name}: validation {} {out} rmse {a} against predict's {which} {b}",
                step["label"]
            );
        }
    }
    let (b, a) = (
        pred["before"]["x"]["fit_percent"].as_f64().unwrap(),
        pred["after"]["x"]["fit_percent"].as_f64().unwrap(),
    );
    eprintln!("shared/{name} validation: fit % of x {b:.2} -> {a:.2}");
    assert!(a >= b - 0.05, "validation fit got worse: {b} -> {a}");
}

#[test]
fn test_shared_null_log_yields_no_effect() {
    shared_case("null");
}
#[test]
fn test_shared_viscous_ball() {
    shared_case("viscous_ball");
}
#[test]
fn test_shared_backlash() {
    shared_case("backlash");
}
#[test]
fn test_shared_angle_offset() {
    shared_case("angle_offset");
}
#[test]
fn test_shared_rolling_inertia() {
    shared_case("rolling_inertia");
}

/// Simulate the synthetic manifest's closed loop with one injected effect and return the
/// path of a manifest for the log (which does not declare the effect).
fn make_log(dir: &Path, effect: &str, seed: u64) -> PathBuf {
    common::make_log(dir, effect, seed, 60.0)
}

fn self_made(effect_toml: &str, kind: &str, truth: &[(&str, f64)], seed: u64) {
    let dir = tempfile_dir(kind, seed);
    let manifest = make_log(&dir, effect_toml, seed);
    let report = run_fit(&manifest);
    check(
        &report,
        Some(kind),
        truth,
        &format!("self-made {kind} {truth:?}"),
    );
    let _ = std::fs::remove_dir_all(&dir);
}

fn tempfile_dir(kind: &str, seed: u64) -> PathBuf {
    let d = std::env::temp_dir().join(format!("bbsim-fit-{kind}-{seed}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

macro_rules! effect_test {
    ($name:ident, $kind:literal, $toml:literal, [$(($p:literal, $v:expr)),*], $seed:expr) => {
        #[test]
        fn $name() {
            self_made(concat!("[[effect]]\nkind = \"", $kind, "\"\n", $toml), $kind, &[$(($p, $v)),*], $seed);
        }
    };
    // A second magnitude of an effect: part of the study run outside CI
    // (`cargo test --release -p bb-core --test fit_effects -- --ignored`); CI runs one
    // magnitude of every effect.
    ($name:ident, $kind:literal, $toml:literal, [$(($p:literal, $v:expr)),*], $seed:expr, study) => {
        #[test]
        #[ignore = "second magnitude: a study outside CI (--ignored)"]
        fn $name() {
            self_made(concat!("[[effect]]\nkind = \"", $kind, "\"\n", $toml), $kind, &[$(($p, $v)),*], $seed);
        }
    };
}

effect_test!(
    test_self_made_viscous_ball_small,
    "viscous_ball",
    "c = 0.05\n",
    [("c", 0.05)],
    11
);
effect_test!(
    test_self_made_viscous_ball_large,
    "viscous_ball",
    "c = 0.3\n",
    [("c", 0.3)],
    12,
    study
);
effect_test!(
    test_self_made_coulomb_ball,
    "coulomb_ball",
    "f = 0.01\n",
    [("f", 0.01)],
    13
);
effect_test!(
    test_self_made_coulomb_ball_large,
    "coulomb_ball",
    "f = 0.03\n",
    [("f", 0.03)],
    14,
    study
);
effect_test!(
    test_self_made_viscous_beam,
    "viscous_beam",
    "b = 0.05\n",
    [("b", 0.05)],
    15
);
effect_test!(
    test_self_made_viscous_beam_large,
    "viscous_beam",
    "b = 0.2\n",
    [("b", 0.2)],
    16,
    study
);
effect_test!(
    test_self_made_coulomb_beam,
    "coulomb_beam",
    "tc = 0.02\n",
    [("tc", 0.02)],
    17
);
effect_test!(
    test_self_made_coulomb_beam_large,
    "coulomb_beam",
    "tc = 0.06\n",
    [("tc", 0.06)],
    18,
    study
);
effect_test!(
    test_self_made_angle_offset,
    "angle_offset",
    "alpha0 = 0.004\n",
    [("alpha0", 0.004)],
    19
);
effect_test!(
    test_self_made_angle_offset_negative,
    "angle_offset",
    "alpha0 = -0.012\n",
    [("alpha0", -0.012)],
    20,
    study
);
effect_test!(
    test_self_made_rolling_inertia,
    "rolling_inertia",
    "ratio = 1.8\n",
    [("ratio", 1.8)],
    21
);
effect_test!(
    test_self_made_rolling_inertia_small,
    "rolling_inertia",
    "ratio = 0.6\n",
    [("ratio", 0.6)],
    22,
    study
);
effect_test!(
    test_self_made_backlash,
    "backlash",
    "a1 = 0.002\n",
    [("a1", 0.002)],
    23
);
effect_test!(
    test_self_made_backlash_large,
    "backlash",
    "a1 = 0.006\n",
    [("a1", 0.006)],
    24,
    study
);
// The capture region of `backlash_deadzone` (|ad| < 2e-3 rad/s) lies below the rate
// resolution of this rig's angle sensor by differences (a quantum of 4.9e-4 rad over 0.05 s
// is 1e-2 rad/s): the band history is rebuilt along the model's beam track instead. Two
// magnitudes of the deadzone: captured at 6 %, 22 %, 40 % and 60 % of the samples.
effect_test!(
    test_self_made_backlash_deadzone,
    "backlash_deadzone",
    "a1 = 0.006\na2 = 0.004\ndalpha = 1e-4\ndalphadot = 0.002\n",
    [("a1", 0.006), ("a2", 0.004)],
    25
);
effect_test!(
    test_self_made_backlash_deadzone_wide,
    "backlash_deadzone",
    "a1 = 0.006\na2 = 0.0055\ndalpha = 1e-4\ndalphadot = 0.002\n",
    [("a1", 0.006), ("a2", 0.0055)],
    29,
    study
);
effect_test!(
    test_self_made_backlash_deadzone_small_play,
    "backlash_deadzone",
    "a1 = 0.003\na2 = 0.002\ndalpha = 1e-4\ndalphadot = 0.002\n",
    [("a1", 0.003), ("a2", 0.002)],
    31,
    study
);
effect_test!(
    test_self_made_backlash_deadzone_wider_than_play,
    "backlash_deadzone",
    "a1 = 0.003\na2 = 0.004\ndalpha = 1e-4\ndalphadot = 0.002\n",
    [("a1", 0.003), ("a2", 0.004)],
    32
);
effect_test!(
    test_self_made_input_delay,
    "input_delay",
    "delay = 0.012\n",
    [("delay", 0.012)],
    26
);
effect_test!(
    test_self_made_input_delay_large,
    "input_delay",
    "delay = 0.035\n",
    [("delay", 0.035)],
    27,
    study
);
effect_test!(
    test_self_made_actuator_lag,
    "actuator_lag",
    "tau = 0.01\n",
    [("tau", 0.01)],
    28
);
effect_test!(
    test_self_made_actuator_lag_large,
    "actuator_lag",
    "tau = 0.04\n",
    [("tau", 0.04)],
    29,
    study
);
effect_test!(
    test_self_made_saturation,
    "saturation",
    "limit = 0.65\n",
    [("limit", 0.65)],
    30
);
effect_test!(
    test_self_made_saturation_mild,
    "saturation",
    "limit = 0.8\n",
    [("limit", 0.8)],
    31,
    study
);
effect_test!(
    test_self_made_ball_sensor,
    "ball_sensor",
    "offset = 0.005\nscale = 1.08\n",
    [("offset", 0.005), ("scale", 1.08)],
    32
);
effect_test!(
    test_self_made_ball_sensor_negative,
    "ball_sensor",
    "offset = -0.01\nscale = 0.93\n",
    [("offset", -0.01), ("scale", 0.93)],
    33,
    study
);
effect_test!(
    test_self_made_angle_sensor,
    "angle_sensor",
    "scale = 1.1\n",
    [("scale", 1.1)],
    34
);
effect_test!(
    test_self_made_angle_sensor_small,
    "angle_sensor",
    "scale = 0.85\n",
    [("scale", 0.85)],
    35,
    study
);

#[test]
fn test_self_made_log_without_effect_yields_none() {
    let dir = tempfile_dir("none", 40);
    let manifest = make_log(&dir, "", 40);
    let report = run_fit(&manifest);
    check(&report, None, &[], "self-made, no effect");
}

/// `[fit] uncertain`: a plant parameter known only within bounds is fitted with the effects.
/// The shared viscous_ball log with the beam inertia declared 15 % too high.
#[test]
fn test_uncertain_plant_parameter_fitted_with_the_effect() {
    let dir = tempfile_dir("uncertain", 50);
    let src = shared().join("viscous_ball");
    std::fs::copy(src.join("fit.csv"), dir.join("fit.csv")).unwrap();
    let m = std::fs::read_to_string(src.join("fit.toml"))
        .unwrap()
        .replace(
            "input_gain = 0.4897639337839162",
            "input_gain = 0.4897639337839162\nJ = 0.1612",
        )
        .replace(
            "horizon_s = 1.0",
            "horizon_s = 1.0\nuncertain = { J = [0.1, 0.25] }",
        );
    std::fs::write(dir.join("fit.toml"), m).unwrap();
    let report = run_fit(&dir.join("fit.toml"));
    let j = report["plant_parameters"]["params"]["J"].as_f64().unwrap();
    let truth = 0.1402 + 4.32e-5;
    assert!((j / truth - 1.0).abs() < 0.01, "J = {j}");
    assert_eq!(report["model"]["plant"]["J"].as_f64().unwrap(), j);
    check(&report, Some("viscous_ball"), &[("c", 0.15)], "uncertain J");
    let _ = std::fs::remove_dir_all(&dir);
}
