//! Scenario files: every shipped file loads and round-trips; bad input gets a clear error.

mod common;
use bb_core::scenario::Scenario;
use bb_core::Error;

#[test]
fn test_every_shipped_scenario_loads_and_round_trips() {
    let dir = common::scenario_path("");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let sc = Scenario::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            let text = sc.to_toml();
            let again = Scenario::from_toml_str(&text, "roundtrip", path.parent()).unwrap();
            assert_eq!(sc.file, again.file, "{}", path.display());
            assert_eq!(sc.rig, again.rig);
            n += 1;
        }
    }
    assert!(n >= 4, "only {n} scenarios found in {}", dir.display());
}

fn base() -> String {
    format!(
        "{}\n[[effect]]\nkind = \"backlash\"\na1 = 0.007\n[controller]\nkind = \"state_feedback\"\nsample_time = 0.05\nK = [25.0418, 26.9373, 56.1205, 6.1019]\n[reference]\nkind = \"constant\"\nvalue = 0.1\n[sim]\nt_end = 2.0\n",
        common::HE_PLANT_LINEAR
    )
}

fn err_of(text: &str) -> String {
    match Scenario::from_toml_str(text, "bad.toml", None) {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(Error::Scenario(e)) => e.to_string(),
        Err(e) => panic!("wrong error kind: {e}"),
    }
}

#[test]
fn test_base_scenario_is_valid() {
    Scenario::from_toml_str(&base(), "ok", None).unwrap();
}

#[test]
fn test_unknown_key_is_named() {
    let e = err_of(&base().replace("m = 0.27", "m = 0.27\nmass = 0.3"));
    assert!(e.contains("mass") && e.contains("bad.toml"), "{e}");
    let e = err_of(&base().replace("a1 = 0.007", "a1 = 0.007\nwidth = 1"));
    assert!(e.contains("width"), "{e}");
    let e = err_of(&base().replace("t_end = 2.0", "t_end = 2.0\nstep = 1"));
    assert!(e.contains("step"), "{e}");
}

#[test]
fn test_unknown_kind_is_named() {
    let e = err_of(&base().replace("kind = \"backlash\"", "kind = \"magnetic\""));
    assert!(e.contains("magnetic"), "{e}");
    let e = err_of(&base().replace("model = \"he2007\"", "model = \"quanser\""));
    assert!(e.contains("quanser"), "{e}");
}

#[test]
fn test_negative_mass_names_field_and_value() {
    let e = err_of(&base().replace("m = 0.27", "m = -0.27"));
    assert_eq!(e, "plant.m: must be > 0, got -0.27");
}

#[test]
fn test_zero_sample_time() {
    let e = err_of(&base().replace("sample_time = 0.05", "sample_time = 0.0"));
    assert_eq!(e, "controller.sample_time: must be > 0, got 0");
}

#[test]
fn test_nan_is_rejected() {
    let e = err_of(&base().replace("a1 = 0.007", "a1 = nan"));
    assert!(e.starts_with("effect.0.a1: must be a finite number"), "{e}");
    let e = err_of(&base().replace("K = [25.0418,", "K = [inf,"));
    assert!(e.starts_with("controller.K.0"), "{e}");
}

#[test]
fn test_wrong_lengths_and_conflicts() {
    let e = err_of(&base().replace("K = [25.0418, 26.9373, 56.1205, 6.1019]", "K = [1.0, 2.0]"));
    assert!(e.starts_with("controller.K: has 2 entries"), "{e}");
    let e = err_of(&base().replace(
        "K = [25.0418, 26.9373, 56.1205, 6.1019]",
        "K = [1.0, 2.0, 3.0, 4.0]\npoles = [-1.0, -2.0, -3.0, -4.0]",
    ));
    assert!(e.contains("either K or poles"), "{e}");
    let e = err_of(&format!(
        "{}\n[[effect]]\nkind = \"backlash\"\na1 = 0.001\n",
        base()
    ));
    assert!(e.starts_with("effect.1.kind"), "{e}");
    let e = err_of(&base().replace("t_end = 2.0", "t_end = 2.0\nintegrator = \"rk4\""));
    assert!(e.starts_with("sim.dt: missing"), "{e}");
    let e = err_of(&format!(
        "{}\n[initial]\nstate = [0.5, 0.0, 0.0, 0.0]\n",
        base()
    ));
    assert!(
        e.starts_with("initial.state.0") && e.contains("beyond the end of the beam"),
        "{e}"
    );
}

#[test]
fn test_overrides_are_validated_like_files() {
    let sc = Scenario::from_toml_str(&base(), "ok", None).unwrap();
    let ok = sc
        .with_overrides(&[("effect.0.a1", toml::Value::Float(0.004))])
        .unwrap();
    assert_eq!(ok.rig.effects.band.unwrap().a1(), 0.004);
    let bad = sc
        .with_overrides(&[("plant.m", toml::Value::Float(-1.0))])
        .unwrap_err()
        .to_string();
    assert_eq!(bad, "plant.m: must be > 0, got -1");
    let bad = sc
        .with_overrides(&[("effect.3.a1", toml::Value::Float(0.1))])
        .unwrap_err()
        .to_string();
    assert!(
        bad.contains("effect.3") && bad.contains("out of range"),
        "{bad}"
    );
    let k = sc
        .with_overrides(&[("controller.K.0", toml::Value::Float(30.0))])
        .unwrap();
    assert_eq!(k.controller_info.unwrap().k[0], 30.0);
}

#[test]
fn test_ball_leaving_the_beam_is_a_simulation_error_with_time() {
    // Positive feedback on x: the ball runs off the end of the 0.4 m beam.
    let text = base()
        .replace(
            "K = [25.0418, 26.9373, 56.1205, 6.1019]",
            "K = [-25.0, -26.9, 56.1, 6.1]",
        )
        .replace("t_end = 2.0", "t_end = 30.0");
    let sc = Scenario::from_toml_str(&text, "off.toml", None).unwrap();
    match bb_core::sim::simulate(&sc) {
        Err(Error::Integration(e)) => {
            let m = e.to_string();
            assert!(m.starts_with("the ball left the beam at t = "), "{m}");
        }
        Err(e) => panic!("wrong error: {e}"),
        Ok(_) => panic!("the ball should have left the beam"),
    }
}
