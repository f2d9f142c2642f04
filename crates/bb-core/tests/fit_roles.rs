//! The measured-data loop reads outputs by role (ball position, beam angle), not by name:
//! `hauser` logs measure `q1`/`q2`, `yu2009` logs `r`/`alpha`. Self-made closed-loop logs of
//! both families with a sensor effect or a backlash must give that effect back.

use bb_core::measured::MeasuredData;
use bb_core::scenario::Scenario;
use bb_core::sim::simulate;
use serde_json::Value;

const HAUSER: &str = r#"
[plant]
model = "hauser"
L = 1.0
g = 9.8
"#;

const HAUSER_LOOP: &str = r#"
[controller]
kind = "hauser_approx"
poles = [-1.0, -2.0, -3.0, -4.0]
sample_time = 0.02
[reference]
kind = "sine"
amplitude = 0.3
frequency_rad_s = 0.5
"#;

const YU: &str = r#"
[plant]
model = "yu2009"
equations = "full"
m = 0.06
M = 0.12
L = 0.6
d = 0.6
g = 9.8
k2 = 3.3333333333333335
J_eq = 0.01176
B_eq = 0.45823
"#;

const YU_LOOP: &str = r#"
[controller]
kind = "pd_parallel"
kpm = 5.8
kdm = 0.1
kpb = 2.2
kdb = 0.8
outer_sign = -1
compensation = "gravity"
sample_time = 0.02
[reference]
kind = "steps"
times = [0.0, 8.0, 16.0, 24.0, 32.0]
values = [0.3, 0.2, 0.35, 0.15, 0.3]
[initial]
state = [0.1, 0.0, 0.0, 0.0]
"#;

/// Simulate `plant` + `effect` in the closed loop `lp`, log it as a measured-data manifest
/// (outputs named as the family names them) and run the loop on `candidates`.
fn fit_self_made(
    label: &str,
    plant: &str,
    lp: &str,
    effect: &str,
    names: [&str; 2],
    input: &str,
    candidates: &[&str],
) -> Value {
    let sensors = "[sensors]\nx_noise_std = 1e-4\nalpha_noise_std = 5e-5\nseed = 3\n";
    let scenario = format!(
        "{plant}\n{effect}\n{lp}\n{sensors}[sim]\nt_end = 40.0\nrtol = 1e-10\natol = 1e-12\n"
    );
    let sc = Scenario::from_toml_str(&scenario, label, None)
        .unwrap_or_else(|e| panic!("{e}\n{scenario}"));
    let r = simulate(&sc).unwrap();
    let dir = std::env::temp_dir().join(format!("bbsim-roles-{label}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("log.csv"), r.measured_log_csv(input, &names)).unwrap();
    let list: Vec<String> = candidates.iter().map(|c| format!("\"{c}\"")).collect();
    let manifest = format!(
        "[data]\nfile = \"log.csv\"\ntime_column = \"t\"\nsample_time = 0.02\n[signals]\ninput = \"{input}\"\nreference = \"x_ref\"\noutputs = {{ {a} = \"{a}\", {b} = \"{b}\" }}\n{plant}\n{sensors}[fit]\nhorizon_s = 1.0\ncandidates = [{}]\n",
        list.join(", "),
        a = names[0],
        b = names[1],
    );
    std::fs::write(dir.join("log.toml"), manifest).unwrap();
    let data = MeasuredData::load(&dir.join("log.toml")).unwrap();
    let report = bb_core::fit::fit(&data, Default::default(), &mut ()).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    eprintln!(
        "{label}: {} (before {}, after {})",
        serde_json::to_string(&report["effects"]).unwrap(),
        report["before"],
        report["after"]
    );
    report
}

fn first_is(report: &Value, kind: &str, truth: &[(&str, f64, f64)]) {
    let e = &report["effects"][0];
    assert_eq!(e["kind"], kind, "tried: {}", report["tried"]);
    for (name, want, tol) in truth {
        let got = e["params"][*name].as_f64().unwrap();
        assert!((got - want).abs() <= *tol, "{name} = {got}, truth {want}");
    }
}

#[test]
fn test_ball_sensor_found_on_a_hauser_log() {
    let r = fit_self_made(
        "hauser_sensor",
        HAUSER,
        HAUSER_LOOP,
        "[[effect]]\nkind = \"ball_sensor\"\nscale = 1.08\noffset = 0.01\n",
        ["q1", "q2"],
        "u",
        &["ball_sensor", "viscous_ball", "angle_offset"],
    );
    first_is(
        &r,
        "ball_sensor",
        &[("scale", 1.08, 0.02), ("offset", 0.01, 0.0025)],
    );
}

#[test]
fn test_ball_sensor_found_on_a_yu2009_log() {
    let r = fit_self_made(
        "yu_sensor",
        YU,
        YU_LOOP,
        "[[effect]]\nkind = \"ball_sensor\"\nscale = 1.08\noffset = 0.01\n",
        ["r", "alpha"],
        "U",
        &["ball_sensor", "viscous_ball", "rolling_inertia"],
    );
    first_is(
        &r,
        "ball_sensor",
        &[("scale", 1.08, 0.02), ("offset", 0.01, 0.0025)],
    );
}

#[test]
fn test_backlash_found_on_a_hauser_log() {
    let r = fit_self_made(
        "hauser_backlash",
        HAUSER,
        HAUSER_LOOP,
        "[[effect]]\nkind = \"backlash\"\na1 = 0.01\n",
        ["q1", "q2"],
        "u",
        &["backlash", "ball_sensor", "viscous_ball", "angle_offset"],
    );
    first_is(&r, "backlash", &[("a1", 0.01, 0.0025)]);
}
