//! Describing functions: numerical first harmonic against the closed forms, and the He Zhen
//! Fig. 5 intersection.

mod common;
use bb_core::describing_function::{analyse, Element};

#[test]
fn test_backlash_df_matches_closed_form_and_reference() {
    let el = Element::Backlash { a1: 0.007 };
    // The reference's closed-form values (shared/reference/reference.json).
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/reference/reference.json");
    let reference: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let checks = reference["he2007"]["d_describing_function"]["details"]["backlash_DF_check"]
        ["values"]
        .as_array()
        .unwrap();
    assert!(checks.len() >= 4);
    for c in checks {
        let r = c["A_over_a1"].as_f64().unwrap();
        let n = el.df_exact(r * 0.007).unwrap();
        let (re, im) = (
            c["closed_form"]["re"].as_f64().unwrap(),
            c["closed_form"]["im"].as_f64().unwrap(),
        );
        assert!(
            (n.re - re).abs() < 1e-12 && (n.im - im).abs() < 1e-12,
            "A/a1 = {r}: {n} vs {re} {im}"
        );
    }
    for r in [1.1, 1.5, 2.0, 5.0] {
        let a = r * 0.007;
        let exact = el.df_exact(a).unwrap();
        let num = el.df_numeric(a, 1.0, 400_000);
        assert!(
            (exact - num).norm() < 1e-6,
            "A/a1 = {r}: exact {exact} numeric {num}"
        );
    }
}

#[test]
fn test_static_and_relay_dfs_match_closed_forms() {
    let cases = [
        Element::Deadzone { a2: 0.5 },
        Element::Saturation { limit: 0.5 },
        Element::RelayHysteresis { m: 1.0, h: 0.3 },
    ];
    for el in cases {
        for a in [0.6, 0.9, 1.5, 4.0] {
            let exact = el.df_exact(a).unwrap();
            let num = el.df_numeric(a, 1.0, 400_000);
            assert!(
                (exact - num).norm() < 1e-6,
                "{el:?} at A = {a}: exact {exact} numeric {num}"
            );
        }
    }
}

#[test]
fn test_backlash_deadzone_df_is_backlash_away_from_omega_and_rate_dependent_near_it() {
    let bd = Element::BacklashDeadzone {
        a1: 0.007,
        a2: 0.0065,
        dalpha: 1e-4,
        dalphadot: 0.002,
    };
    let b = Element::Backlash { a1: 0.007 };
    // Fast enough that |ad| exceeds dalphadot whenever |alpha| < a2 + dalpha: pure backlash.
    let a = 0.0093;
    assert!((bd.df_numeric(a, 1.2, 200_000) - b.df_exact(a).unwrap()).norm() < 1e-5);
    // Very slow: the input crawls through Omega and the deadzone takes over.
    let slow = bd.df_numeric(a, 0.1, 200_000);
    assert!((slow - b.df_exact(a).unwrap()).norm() > 1e-3, "{slow}");
    assert!(bd.frequency_dependent());
}

#[test]
fn test_kd1_intersection_matches_paper_fig5() {
    let sc = common::load("he2007_kd1_backlash.toml");
    let rep = analyse(&sc).unwrap();
    assert_eq!(rep.intersections.len(), 1, "{:?}", rep.intersections);
    let i = rep.intersections[0];
    // Paper: 1.19 rad/s, A/a1 = 1.32; reference: 1.1921, 1.3264.
    assert!((i.omega_rad_s / 1.192 - 1.0).abs() < 0.01, "{i:?}");
    assert!((i.amplitude_ratio / 1.326 - 1.0).abs() < 0.01, "{i:?}");
    assert!(
        (i.omega_rad_s - 1.1921).abs() < 2e-4 && (i.amplitude_ratio - 1.3264).abs() < 2e-4,
        "{i:?}"
    );
    assert!(i.stable, "Loeb: stable cycle");
    // The continuous approximations differ by less than 0.1 % (reference: 1.1912, 1.1923).
    let c = rep.approximations["continuous_half_delay"][0]["omega_rad_s"]
        .as_f64()
        .unwrap();
    assert!((c / i.omega_rad_s - 1.0).abs() < 2e-3, "{c}");
}

#[test]
fn test_kd2_intersection_predicts_a_cycle() {
    let sc = common::load("he2007_kd2_backlash.toml");
    let rep = analyse(&sc).unwrap();
    let i = rep
        .intersections
        .iter()
        .find(|i| i.stable)
        .expect("a stable predicted cycle");
    // Reference: 1.062 rad/s, A/a1 = 1.251.
    assert!((i.omega_rad_s / 1.062 - 1.0).abs() < 0.005, "{i:?}");
    assert!((i.amplitude_ratio / 1.251 - 1.0).abs() < 0.005, "{i:?}");
}

#[test]
fn test_loop_response_satisfies_harmonic_balance_at_the_intersection() {
    use bb_core::describing_function::{loop_response, LoopModel};
    let sc = common::load("he2007_kd1_backlash.toml");
    let i = analyse(&sc).unwrap().intersections[0];
    let info = sc.controller_info.as_ref().unwrap();
    let g = loop_response(
        &sc.rig,
        &info.k,
        info.sample_time.unwrap(),
        &[i.omega_rad_s],
        LoopModel::Sampled,
    )
    .unwrap()[0];
    let n = Element::Backlash { a1: 0.007 }
        .df_exact(i.amplitude)
        .unwrap();
    assert!((n * g - 1.0).norm() < 1e-9, "N G = {}", n * g);
    let gc = loop_response(
        &sc.rig,
        &info.k,
        info.sample_time.unwrap(),
        &[i.omega_rad_s],
        LoopModel::ContinuousHalfDelay,
    )
    .unwrap()[0];
    assert!(
        (gc - g).norm() / g.norm() < 0.01,
        "the Ts/2-delay approximation is close: {gc} vs {g}"
    );
}
