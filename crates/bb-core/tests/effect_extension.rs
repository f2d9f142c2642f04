//! Adding an effect is one definition: an effect defined here, in a test, outside the
//! catalogue (quadratic aerodynamic drag on the ball, F = -k xd |xd|), registered, then
//! parsed, validated, simulated and found by the fit without any other file knowing it.

use bb_core::effects::{
    register, EffectDef, EffectKind, Effects, FitContext, FitParam, Param, ParamRange, Values,
};
use bb_core::error::ScenarioError;
use bb_core::integrate::State;
use bb_core::measured::MeasuredData;
use bb_core::scenario::Scenario;
use bb_core::sim::simulate;

mod common;

/// Quadratic drag on the ball: F_ball += -k xd |xd| (k in N s^2/m^2).
struct QuadraticDrag;

impl EffectDef for QuadraticDrag {
    fn kind(&self) -> &'static str {
        "quadratic_drag"
    }
    fn params(&self) -> &'static [Param] {
        const P: &[Param] = &[Param::required(
            "k",
            "N s^2/m^2",
            "drag coefficient",
            ParamRange::NonNegative,
        )];
        P
    }
    fn meaning(&self) -> &'static str {
        "aerodynamic drag on the ball: F_ball += -k xd |xd|"
    }
    fn resolve(&self, v: &Values, e: &mut Effects) -> Result<(), ScenarioError> {
        e.push_custom(&QuadraticDrag, v)
    }
    fn fit_ranges(&self, ctx: &FitContext) -> Option<Vec<FitParam>> {
        let (m, _) = ctx.ball_weight();
        Some(vec![FitParam::new(
            "k",
            0.0,
            1e3 * m,
            m,
            bb_core::effects::logspace(0.1 * m, 100.0 * m, 7),
            0.0,
        )])
    }
    fn acts_through(&self) -> &'static str {
        "the square of the ball velocity"
    }
    fn ball_force(&self, p: &[f64], x: &State) -> f64 {
        -p[0] * x[1] * x[1].abs()
    }
}

fn registered() {
    register(&QuadraticDrag).unwrap();
}

const BEAM_ANGLE: &str = r#"
[plant]
model = "beam_angle"
g = 9.81
inertia_ratio = 0.4
m = 0.2
[input]
kind = "constant"
value = 0.0
sample_time = 0.01
[initial]
state = [0.0, 0.5]
[sim]
t_end = 2.0
rtol = 1e-11
atol = 1e-13
"#;

#[test]
fn test_custom_effect_is_simulated_with_its_force() {
    registered();
    let text = format!("{BEAM_ANGLE}\n[[effect]]\nkind = \"quadratic_drag\"\nk = 0.3\n");
    let sc = Scenario::from_toml_str(&text, "drag", None).unwrap();
    assert_eq!(sc.rig.effects.n_custom, 1);
    let r = simulate(&sc).unwrap();
    // Level track: mb v' = -k v |v|, so v(t) = v0 / (1 + k v0 t / mb), mb = 1.4 m.
    let mb = 0.2 * 1.4;
    let v = r.state("xd").unwrap();
    for (k, &t) in r.time.iter().enumerate() {
        let want = 0.5 / (1.0 + 0.3 * 0.5 * t / mb);
        assert!((v[k] - want).abs() < 1e-8, "t = {t}: {} vs {want}", v[k]);
    }
    // The scenario writes back with the effect (a fit report's model pastes into a scenario).
    let again = Scenario::from_toml_str(&sc.to_toml(), "again", None).unwrap();
    assert_eq!(again.rig, sc.rig);
}

#[test]
fn test_custom_effect_is_validated() {
    registered();
    let bad = format!("{BEAM_ANGLE}\n[[effect]]\nkind = \"quadratic_drag\"\nk = -1.0\n");
    let e = Scenario::from_toml_str(&bad, "drag", None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("effect.0.k") && e.contains("-1"), "{e}");
    let typo = format!("{BEAM_ANGLE}\n[[effect]]\nkind = \"quadratic_drag\"\nkk = 1.0\n");
    let e = Scenario::from_toml_str(&typo, "drag", None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("kk") && e.contains("`k`"), "{e}");
    let twice = format!(
        "{BEAM_ANGLE}\n[[effect]]\nkind = \"quadratic_drag\"\nk = 1.0\n[[effect]]\nkind = \"quadratic_drag\"\nk = 2.0\n"
    );
    let e = Scenario::from_toml_str(&twice, "drag", None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("effect.1.kind"), "{e}");
    // The catalogue's own kinds cannot be replaced.
    struct Impostor;
    impl EffectDef for Impostor {
        fn kind(&self) -> &'static str {
            "backlash"
        }
        fn params(&self) -> &'static [Param] {
            &[]
        }
        fn meaning(&self) -> &'static str {
            ""
        }
        fn resolve(&self, _v: &Values, _e: &mut Effects) -> Result<(), ScenarioError> {
            Ok(())
        }
        fn fit_ranges(&self, _ctx: &FitContext) -> Option<Vec<FitParam>> {
            None
        }
        fn acts_through(&self) -> &'static str {
            ""
        }
    }
    assert!(register(&Impostor).is_err());
    assert!(matches!(
        EffectKind::from_name("quadratic_drag"),
        Some(EffectKind::Custom(_))
    ));
}

#[test]
fn test_custom_effect_is_found_by_the_fit() {
    registered();
    let dir = std::env::temp_dir().join(format!("bbsim-custom-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let manifest = common::make_log(
        &dir,
        "[[effect]]\nkind = \"quadratic_drag\"\nk = 2.0\n",
        5,
        40.0,
    );
    let m = std::fs::read_to_string(&manifest).unwrap()
        + "candidates = [\"quadratic_drag\", \"viscous_ball\", \"rolling_inertia\"]\n";
    std::fs::write(&manifest, m).unwrap();
    let data = MeasuredData::load(&dir.join("log.toml")).unwrap();
    let report = bb_core::fit::fit(&data, Default::default(), &mut ()).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let effects = report["effects"].as_array().unwrap();
    eprintln!("{}", serde_json::to_string(&report["effects"]).unwrap());
    assert!(!effects.is_empty(), "tried: {}", report["tried"]);
    assert_eq!(effects[0]["kind"], "quadratic_drag", "{}", report["tried"]);
    let k = effects[0]["params"]["k"].as_f64().unwrap();
    assert!((k - 2.0).abs() < 0.25 * 2.0, "k = {k}");
    // The fitted model names the effect and pastes into a scenario.
    let model = &report["model"]["effect"];
    assert!(model
        .as_array()
        .unwrap()
        .iter()
        .any(|e| e["kind"] == "quadratic_drag"));
}
