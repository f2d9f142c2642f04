//! Beyond the catalogue: the `force_terms` effect (parsed, validated, simulated against the
//! catalogue effects it equals) and the fit's discovery stage on self-made logs with an effect
//! the catalogue lacks, and on a null log.

mod common;

use bb_core::fit::discover::DiscoverMode;
use bb_core::fit::{fit_with_series, SearchOptions};
use bb_core::measured::MeasuredData;
use bb_core::scenario::Scenario;
use bb_core::sim::{simulate, SimResponse};

fn open_loop(effects: &str, t_end: f64) -> Result<SimResponse, String> {
    let text = format!(
        "{}\n{effects}\n[input]\nkind = \"square\"\namplitude = 0.02\nperiod = 0.8\nsample_time = 0.05\n[initial]\nstate = [0.05, 0.05, 0.002, 0.0]\n[sim]\nt_end = {t_end}\nrtol = 1e-11\natol = 1e-13\nlog_dt = 0.01\n",
        common::HE_PLANT_LINEAR
    );
    let sc = Scenario::from_toml_str(&text, "terms", None).map_err(|e| e.to_string())?;
    simulate(&sc).map_err(|e| e.to_string())
}

fn max_diff(a: &SimResponse, b: &SimResponse) -> f64 {
    let mut d = 0.0f64;
    for name in ["x", "xd", "alpha", "ad"] {
        for (u, v) in a.state(name).unwrap().iter().zip(b.state(name).unwrap()) {
            d = d.max((u - v).abs());
        }
    }
    d
}

/// m g of the shared he2007 rig (N).
const MG: f64 = 0.27 * 9.8;

#[test]
fn test_force_terms_equal_the_catalogue_effects_they_restate() {
    // In the linear he2007 equations the ball's gravity force is m g theta, so a constant
    // force m g alpha0 is an angle offset alpha0; a force -c xd is viscous_ball c; a torque
    // -b ad is viscous_beam b.
    let pairs = [
        (
            "[[effect]]\nkind = \"angle_offset\"\nalpha0 = 0.004\n".to_string(),
            format!(
                "[[effect]]\nkind = \"force_terms\"\nconst = {}\n",
                MG * 0.004
            ),
        ),
        (
            "[[effect]]\nkind = \"viscous_ball\"\nc = 0.3\n".to_string(),
            "[[effect]]\nkind = \"force_terms\"\nxd = -0.3\n".to_string(),
        ),
        (
            "[[effect]]\nkind = \"viscous_beam\"\nb = 0.2\n".to_string(),
            "[[effect]]\nkind = \"force_terms\"\nbeam_ad = -0.2\n".to_string(),
        ),
    ];
    let none = open_loop("", 0.5).unwrap();
    for (cat, terms) in &pairs {
        let a = open_loop(cat, 0.5).unwrap();
        let b = open_loop(terms, 0.5).unwrap();
        assert!(
            max_diff(&a, &b) < 1e-9,
            "{cat} vs {terms}: {}",
            max_diff(&a, &b)
        );
        // And the effect does something.
        assert!(max_diff(&a, &none) > 1e-4, "{cat} changes nothing");
    }
}

#[test]
fn test_bowed_track_term_is_a_slope_growing_with_x() {
    // Beam held level (no input, alpha = ad = 0 initially and the beam torque m g x moves it
    // only slowly): with force c x and nothing else the ball obeys mb xdd = c x. Compared over
    // 0.2 s against the same run with the slope the term stands for put in by hand: the
    // difference between runs with and without the term is c x / mb to first order.
    let c = -0.5;
    let text = |eff: &str| {
        format!(
            "{}\n{eff}\n[input]\nkind = \"constant\"\nvalue = 0.0\nsample_time = 0.05\n[initial]\nstate = [0.1, 0.0, 0.0, 0.0]\n[sim]\nt_end = 0.01\nrtol = 1e-12\natol = 1e-14\nlog_dt = 0.001\n",
            common::HE_PLANT_LINEAR
        )
    };
    let run =
        |eff: &str| simulate(&Scenario::from_toml_str(&text(eff), "bow", None).unwrap()).unwrap();
    let with = run(&format!("[[effect]]\nkind = \"force_terms\"\nx = {c}\n"));
    let without = run("");
    // mb = m + Ib / r^2 of the shared plant.
    let mb = 0.27 + 4.32e-5 / (0.02 * 0.02);
    let t: f64 = 0.01;
    let dx = with.state("x").unwrap().last().unwrap() - without.state("x").unwrap().last().unwrap();
    let expect = 0.5 * c * 0.1 / mb * t * t;
    assert!(
        (dx - expect).abs() < 1e-3 * expect.abs(),
        "{dx} vs {expect}"
    );
}

#[test]
fn test_cubic_sensor_term_reads_and_inverts() {
    let text = format!(
        "{}\n[[effect]]\nkind = \"force_terms\"\nsensor_x3 = 3.0\n[input]\nkind = \"constant\"\nvalue = 0.0\nsample_time = 0.05\n[initial]\nstate = [0.1, 0.0, 0.0, 0.0]\n[sim]\nt_end = 0.05\n",
        common::HE_PLANT_LINEAR
    );
    let sc = Scenario::from_toml_str(&text, "sensor", None).unwrap();
    let r = simulate(&sc).unwrap();
    // x = 0.1 reads 0.1 + 3 * 0.001 = 0.103.
    assert!(
        (r.measured[0][0] - 0.103).abs() < 1e-12,
        "{}",
        r.measured[0][0]
    );
    let map = sc.rig.effects.sensor;
    for y in [-0.2, -0.05, 0.0, 0.03, 0.103, 0.25] {
        let x = map.unmeasure(bb_core::plant::Role::Ball, y);
        assert!(
            (map.measure(bb_core::plant::Role::Ball, x) - y).abs() < 1e-14,
            "{y}"
        );
    }
}

#[test]
fn test_force_terms_bad_values_name_the_field() {
    let cases = [
        ("x = 1e9", "effect.0.x"),
        ("wave_sin = 0.01", "effect.0.wavelength"),
        ("wave_sin = 0.01\nwavelength = 1e-6", "effect.0.wavelength"),
        ("x2 = nan", "effect.0.x2"),
        ("wavelength = -1.0", "effect.0.wavelength"),
        ("bow = 1.0", "bow"),
        ("x = \"big\"", "x"),
    ];
    for (keys, field) in cases {
        let err = open_loop(
            &format!("[[effect]]\nkind = \"force_terms\"\n{keys}\n"),
            0.1,
        )
        .expect_err(keys);
        assert!(err.contains(field), "{keys}: {err}");
    }
    // A torque on the beam of a family whose beam angle is the input.
    let text = "[plant]\nmodel = \"beam_angle\"\n[[effect]]\nkind = \"force_terms\"\nbeam_alpha = 0.1\n[input]\nkind = \"constant\"\nvalue = 0.0\nsample_time = 0.05\n[sim]\nt_end = 0.1\n";
    let err = Scenario::from_toml_str(text, "ba", None)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("effect.0.beam_alpha") && err.contains("beam_angle"),
        "{err}"
    );
    // A force term on the same family is fine.
    let ok = text.replace("beam_alpha", "x");
    Scenario::from_toml_str(&ok, "ba", None).unwrap();
}

fn fit_log(effect: &str, seed: u64, t_end: f64, mode: DiscoverMode) -> bb_core::fit::FitReport {
    let dir =
        std::env::temp_dir().join(format!("bbsim-discover-test-{}-{seed}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let manifest = common::make_log(&dir, effect, seed, t_end);
    let data = MeasuredData::load(&manifest).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let opts = SearchOptions {
        discover: mode,
        ..SearchOptions::default()
    };
    // BB_VERBOSE=1 prints the fit's progress lines.
    let verbose = std::env::var_os("BB_VERBOSE").is_some();
    let mut say = |line: &str| {
        if verbose {
            eprintln!("{line}");
        }
    };
    fit_with_series(&data, opts, &mut say).unwrap().report
}

#[test]
fn test_discovery_finds_a_bowed_track_and_names_it() {
    // A track sagging in the middle: slope -0.3 rad per metre of travel.
    let truth = -0.3 * 0.27 * 9.81;
    let r = fit_log(
        &format!("[[effect]]\nkind = \"force_terms\"\nx = {truth}\n"),
        501,
        60.0,
        DiscoverMode::On,
    );
    let d = r.discovery.as_ref().expect("discovery ran");
    assert!(d.accepted, "{d:#?}\n{:#?}", r.effects);
    let terms: Vec<&str> = d.found.iter().map(|t| t.term.as_str()).collect();
    assert_eq!(terms, ["x"], "{d:#?}");
    let got = d.found[0].value;
    assert!(
        (got - truth).abs() < 0.25 * truth.abs(),
        "x = {got}, truth {truth}"
    );
    assert!(d.summary.contains("rad per metre"), "{}", d.summary);
    // No catalogue effect is claimed beside it.
    let kinds: Vec<&str> = r.effects.iter().map(|e| e.kind.as_str()).collect();
    assert_eq!(kinds, ["force_terms"], "{:#?}", r.effects);
    // The model in scenario syntax carries the term.
    let model = serde_json::to_value(&r.model).unwrap();
    let eff = &model["effect"].as_array().unwrap()[0];
    assert_eq!(eff["kind"], "force_terms");
    assert!(eff["x"].as_f64().is_some(), "{eff}");
    // The residual force along the log is reported per window, with its uncertainty.
    assert!(!d.residual_force.t.is_empty());
    assert_eq!(
        d.residual_force.t.len(),
        d.residual_force.ball_force_std.len()
    );
}

#[test]
fn test_discovery_finds_nothing_on_a_null_log() {
    let r = fit_log("", 502, 60.0, DiscoverMode::On);
    let d = r.discovery.as_ref().expect("discovery ran");
    assert!(!d.accepted, "{d:#?}");
    assert!(r.effects.is_empty(), "{:#?}", r.effects);
}

#[test]
fn test_discovery_adds_a_second_group_of_terms_in_a_later_round() {
    // A bowed track (slope 0.1 rad per metre of travel) and quadratic air drag at once: one
    // group of terms per round, the second extending the first's effect.
    let (bow, drag) = (0.1 * 0.27 * 9.81, -2.0);
    let r = fit_log(
        &format!("[[effect]]\nkind = \"force_terms\"\nx = {bow}\nxd_abs_xd = {drag}\n"),
        503,
        60.0,
        DiscoverMode::On,
    );
    let d = r.discovery.as_ref().expect("discovery ran");
    assert!(d.accepted, "{d:#?}\n{:#?}", r.effects);
    let kinds: Vec<&str> = r.effects.iter().map(|e| e.kind.as_str()).collect();
    assert_eq!(kinds, ["force_terms"], "{:#?}", r.effects);
    let mut terms: Vec<(&str, f64)> = d.found.iter().map(|t| (t.term.as_str(), t.value)).collect();
    terms.sort_by(|a, b| a.0.cmp(b.0));
    assert_eq!(
        terms.iter().map(|t| t.0).collect::<Vec<_>>(),
        ["x", "xd_abs_xd"],
        "{d:#?}"
    );
    for ((_, got), want) in terms.iter().zip([bow, drag]) {
        assert!((got - want).abs() < 0.25 * want.abs(), "{terms:?}");
    }
    // The second group came in a round of its own, as an extension of the first.
    assert!(
        d.extensions
            .iter()
            .any(|e| e.contains("added to the terms")),
        "{:#?}",
        d.extensions
    );
}

#[test]
fn test_a_stand_in_is_compared_one_step_ahead_with_plausible_effects() {
    // Dry ball friction on a bowed track (slope 0.1 rad per metre of travel). Alone, the
    // catalogue's best fit is a rolling-inertia ratio far beyond any ball's (a stand-in for
    // both); dry friction fits at its true value with a smaller gain, since the bow is left
    // in its residual. Completed by the terms that residual proposes, dry friction wins.
    let (f, bow) = (0.02, 0.1 * 0.27 * 9.81);
    let r = fit_log(
        &format!(
            "[[effect]]\nkind = \"coulomb_ball\"\nf = {f}\n[[effect]]\nkind = \"force_terms\"\nx = {bow}\n"
        ),
        504,
        60.0,
        DiscoverMode::On,
    );
    let kinds: Vec<&str> = r.effects.iter().map(|e| e.kind.as_str()).collect();
    assert_eq!(kinds, ["coulomb_ball", "force_terms"], "{:#?}", r.effects);
    let got_f = r.effects[0].params["f"];
    assert!((got_f - f).abs() < 0.25 * f, "f = {got_f}");
    assert!(
        r.effects[0].evidence.contains("in place of"),
        "{}",
        r.effects[0].evidence
    );
    let d = r.discovery.as_ref().expect("discovery ran");
    let terms: Vec<(&str, f64)> = d.found.iter().map(|t| (t.term.as_str(), t.value)).collect();
    assert_eq!(terms.len(), 1, "{terms:?}");
    assert_eq!(terms[0].0, "x", "{terms:?}");
    assert!((terms[0].1 - bow).abs() < 0.25 * bow, "{terms:?}");
}

#[test]
fn test_terms_replace_a_stand_in_at_a_plausible_value() {
    // An actuator lag and a cubic position-sensor error. A linear sensor gain (ball_sensor,
    // a plausible value near 0.985) takes up part of the cubic error when found first;
    // beside it the cubic term gains little. Fitted in its place, the cubic term explains
    // the error and the gain is taken out.
    let (tau, c3) = (0.02, -1.5);
    let r = fit_log(
        &format!(
            "[[effect]]\nkind = \"actuator_lag\"\ntau = {tau}\n[[effect]]\nkind = \"force_terms\"\nsensor_x3 = {c3}\n"
        ),
        505,
        60.0,
        DiscoverMode::On,
    );
    let mut kinds: Vec<&str> = r.effects.iter().map(|e| e.kind.as_str()).collect();
    kinds.sort();
    assert_eq!(kinds, ["actuator_lag", "force_terms"], "{:#?}", r.effects);
    let lag = r.effects.iter().find(|e| e.kind == "actuator_lag").unwrap();
    assert!(
        (lag.params["tau"] - tau).abs() < 0.25 * tau,
        "{:?}",
        lag.params
    );
    let d = r.discovery.as_ref().expect("discovery ran");
    let terms: Vec<(&str, f64)> = d.found.iter().map(|t| (t.term.as_str(), t.value)).collect();
    assert_eq!(terms.len(), 1, "{terms:?}");
    assert_eq!(terms[0].0, "sensor_x3", "{terms:?}");
    assert!((terms[0].1 - c3).abs() < 0.25 * c3.abs(), "{terms:?}");
    // On this log the gain is found first (round 1, scale 0.985) and the lag second; in
    // round 3 the cubic term fitted in the gain's place wins, and the gain is reported as
    // replaced by it. (Without the fit in place the gain stayed, beside dry beam friction.)
    assert!(
        r.removed
            .iter()
            .any(|x| x.kind == "ball_sensor" && x.reason.contains("in its place")),
        "{:#?}",
        r.removed
    );
}

#[test]
fn test_dry_friction_goes_before_a_ripple_that_mimics_it() {
    // Dry ball friction on a wavy track (60 mm). Alone, a short ripple whose troughs hold
    // the ball as the friction does beats the friction; compared one step ahead (the
    // friction completed by the terms its residual proposes, against the ripple's terms
    // completed by the friction) the friction goes first, and the wave then found is the
    // track's.
    let (f, amp, wl) = (0.015, 0.03, 0.06);
    let r = fit_log(
        &format!(
            "[[effect]]\nkind = \"coulomb_ball\"\nf = {f}\n[[effect]]\nkind = \"force_terms\"\nwave_sin = {amp}\nwavelength = {wl}\n"
        ),
        506,
        120.0,
        DiscoverMode::On,
    );
    let kinds: Vec<&str> = r.effects.iter().map(|e| e.kind.as_str()).collect();
    assert_eq!(kinds, ["coulomb_ball", "force_terms"], "{:#?}", r.effects);
    let got_f = r.effects[0].params["f"];
    assert!((got_f - f).abs() < 0.25 * f, "f = {got_f}");
    let terms = &r.effects[1].params;
    assert!((terms["wavelength"] - wl).abs() < 0.1 * wl, "{terms:?}");
    let a = terms["wave_sin"].hypot(terms.get("wave_cos").copied().unwrap_or(0.0));
    assert!((a - amp).abs() < 0.25 * amp, "{terms:?}");
}
