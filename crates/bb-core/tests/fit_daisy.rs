//! The real rig's log (DaISy, 600 samples): the chosen model is not beaten in blocked
//! cross-validated cost by any single catalogue effect the loop tried, with 1 s and 2 s
//! windows. A held-out window is scored from the band's history: with the capture choice
//! fitted on the held-out window itself, `backlash_deadzone` alone looked better than the
//! chosen model at 1 s (cross-validated -408,409 against -359,695) while it lowers the BIC by
//! nothing once its 60 choices are counted.

mod common;

use bb_core::fit::SearchOptions;
use bb_core::measured::MeasuredData;

fn daisy(horizon: f64) -> serde_json::Value {
    let m = common::shared_synthetic().join("../daisy/fit.toml");
    let data = MeasuredData::load_with_horizon(&m, Some(horizon)).unwrap();
    let report = bb_core::fit::fit(&data, SearchOptions::default(), &mut ()).unwrap();
    serde_json::to_value(report).unwrap()
}

#[test]
fn test_daisy_choice_is_not_beaten_by_a_single_effect_in_cross_validation() {
    for horizon in [1.0, 2.0] {
        let r = daisy(horizon);
        let effects: Vec<&str> = r["effects"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e["kind"].as_str().unwrap())
            .collect();
        assert!(!effects.is_empty(), "{horizon} s: nothing chosen");
        assert!(
            r.get("removed")
                .and_then(|v| v.as_array())
                .is_none_or(|a| a.is_empty()),
            "{horizon} s: the backward step removed an effect; the sum below assumes none"
        );
        let tried = r["tried"].as_array().unwrap();
        // The chosen model's cross-validated cost against the declared one: its steps' sum.
        let chosen: f64 = effects
            .iter()
            .enumerate()
            .map(|(i, k)| {
                tried
                    .iter()
                    .find(|t| t["round"].as_u64() == Some(i as u64 + 1) && t["kind"] == *k)
                    .and_then(|t| t["cv_delta"].as_f64())
                    .unwrap()
            })
            .sum();
        let best_single = tried
            .iter()
            .filter(|t| t["round"].as_u64() == Some(1))
            .filter_map(|t| Some((t["kind"].as_str()?, t["cv_delta"].as_f64()?)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        eprintln!("{horizon} s: chosen {effects:?} cross-validated {chosen:.1}; best single {best_single:?}");
        // A chosen sensor gain or rolling inertia beyond what the physical effect can be is
        // reported as standing in for something else, in the evidence and the warnings.
        let warnings: Vec<&str> = r["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|w| w.as_str())
            .collect();
        for e in r["effects"].as_array().unwrap() {
            let kind = e["kind"].as_str().unwrap();
            let off = match kind {
                "ball_sensor" | "angle_sensor" => {
                    let s = e["params"]["scale"].as_f64().unwrap();
                    !(0.8..=1.25).contains(&s)
                }
                "rolling_inertia" => {
                    let s = e["params"]["ratio"].as_f64().unwrap();
                    !(0.5..=5.0).contains(&s)
                }
                _ => false,
            };
            let said = e["evidence"].as_str().unwrap().contains("is not plausible")
                && warnings
                    .iter()
                    .any(|w| w.starts_with(kind) && w.contains("catalogue lacks"));
            assert_eq!(
                off, said,
                "{horizon} s: {kind} {} warnings {warnings:?}",
                e["params"]
            );
            if said {
                eprintln!(
                    "{horizon} s: {}",
                    warnings.iter().find(|w| w.starts_with(kind)).unwrap()
                );
            }
        }
        // DaISy's plant is `beam_angle`: the ball's equation has no position in it, so a
        // position sensor's offset is a shift of every window's initial position and the
        // data say nothing about it (the weighted cost is the same for every offset from
        // -0.02 to 0 m). Its interval must show that, whatever the window fits converged
        // to; the scale beside it stays determined. The intervals of the outer solver's
        // Jacobian gave [-0.0089, -0.0043] m at 1 s for the chosen effect (round 1's fit,
        // [-3.1, 3.1] m, was wide by chance). Checked on every ball_sensor fit of the
        // report: each round's, and the chosen effect's when it is chosen.
        let fits: Vec<&serde_json::Value> = tried
            .iter()
            .filter(|t| t["kind"] == "ball_sensor")
            .chain(
                r["effects"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .filter(|e| e["kind"] == "ball_sensor"),
            )
            .collect();
        assert!(!fits.is_empty(), "{horizon} s: ball_sensor never fitted");
        for e in fits {
            let width = |k: &str| {
                let c = &e["ci95"][k];
                c[1].as_f64().unwrap() - c[0].as_f64().unwrap()
            };
            assert!(width("offset") > 0.1, "{horizon} s: {}", e["ci95"]);
            assert!(width("scale") < 0.2, "{horizon} s: {}", e["ci95"]);
        }
        assert!(
            chosen <= best_single.1,
            "{horizon} s: {effects:?} ({chosen}) is beaten by {best_single:?}"
        );
    }
}

/// A model with a position-periodic term (what the stage beyond the catalogue adds on DaISy
/// at 1 s) has window costs with several minima in the initial state: `bb predict`, which
/// fitted each window from its cold start only, gave 1.173 mm where the fit's own windows
/// gave 1.163 mm. Each window is now also fitted from the declared model's fit of it (the
/// search's own path starts there), and the prediction reproduces the fit.
#[test]
fn test_predict_reproduces_the_fit_of_a_model_with_a_wave_term() {
    let m = common::shared_synthetic().join("../daisy/fit.toml");
    let data = MeasuredData::load_with_horizon(&m, Some(1.0)).unwrap();
    let opts = SearchOptions {
        discover: bb_core::fit::discover::DiscoverMode::Auto,
        ..SearchOptions::default()
    };
    let report = serde_json::to_value(bb_core::fit::fit(&data, opts, &mut ()).unwrap()).unwrap();
    let kinds: Vec<&str> = report["effects"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|e| e["kind"].as_str())
        .collect();
    // The check needs a wave term in the model (the multimodal case).
    let wave = report["effects"]
        .as_array()
        .unwrap()
        .iter()
        .any(|e| e["kind"] == "force_terms" && e["params"].get("wavelength").is_some());
    assert!(wave, "no wave term chosen: {kinds:?}");
    let fit_rmse = report["after"]["x"]["rmse"].as_f64().unwrap();
    let pred = bb_core::fit::predict(&data, &report).unwrap();
    let pred_rmse = pred["after"]["x"]["rmse"].as_f64().unwrap();
    eprintln!("{kinds:?}: fit {fit_rmse:.6e}, predict {pred_rmse:.6e}");
    assert!(
        (pred_rmse - fit_rmse).abs() <= 1e-3 * fit_rmse,
        "predict {pred_rmse:e} against the fit's {fit_rmse:e}"
    );
}
