//! Shared helpers of the integration tests.
#![allow(dead_code)]

use bb_core::scenario::Scenario;
use std::path::PathBuf;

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
