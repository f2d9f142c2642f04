//! The measured-data loop on self-made logs with two and three undeclared effects at once
//! (issue "A fit you can trust", item 3): every injected kind must be found, nothing else,
//! each value within 25 % of the truth.
//!
//! Each log is the engine in the shared null manifest's closed loop (its plant, controller,
//! noise and quantisation), 2,400 samples, as the shared logs are. A second log of the same
//! rig (another noise seed) is the validation log of every step (`bb fit --validate`).
//!
//! A fit with three effects makes four rounds over the catalogue, minutes of CPU: these cases
//! are a study run outside CI,
//! `cargo test --release -p bb-core --test fit_combined -- --ignored --nocapture --test-threads 1`,
//! which prints one row of the table of the README per case (`BB_STUDY_OUT=DIR` also writes
//! each case's report there; `BB_STUDY_DISCOVER=on` runs the stage beyond the catalogue in
//! every round, as `bb fit --discover` does).

use bb_core::fit::discover::DiscoverMode;
use bb_core::fit::{fit_validated, SearchOptions};
use bb_core::measured::MeasuredData;
use serde_json::Value;
use std::path::PathBuf;
use std::time::Instant;

mod common;

/// One injected effect: its `[[effect]]` keys as TOML and its parameters' truth.
struct Injected {
    kind: &'static str,
    toml: &'static str,
    truth: &'static [(&'static str, f64)],
}

fn dir_for(label: &str, seed: u64) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "bbsim-combined-{label}-{seed}-{}",
        std::process::id()
    ));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The search's options: the defaults, with the stage beyond the catalogue as
/// `BB_STUDY_DISCOVER` says (`on`: every round, as `bb fit --discover`; `after`: after the
/// catalogue, as `--discover-after`; unset: off, the default); always on for the logs with
/// terms outside the catalogue.
fn study_options(effects: &[Injected]) -> SearchOptions {
    let mut opts = SearchOptions::default();
    // A log with terms outside the catalogue needs the stage in every round.
    if effects.iter().any(|e| e.kind == "force_terms") {
        opts.discover = DiscoverMode::On;
        return opts;
    }
    opts.discover = match std::env::var("BB_STUDY_DISCOVER").as_deref() {
        Ok("on") => DiscoverMode::On,
        Ok("after") => DiscoverMode::Auto,
        Ok("") | Err(_) => DiscoverMode::Off,
        Ok(o) => panic!("BB_STUDY_DISCOVER must be on or after, got {o:?}"),
    };
    opts
}

fn combined(effects: &[Injected], seed: u64) -> Value {
    let label: Vec<&str> = effects.iter().map(|e| e.kind).collect();
    let label = label.join("+");
    let toml: String = effects
        .iter()
        .map(|e| format!("[[effect]]\nkind = \"{}\"\n{}\n", e.kind, e.toml))
        .collect();
    let dir = dir_for(&label, seed);
    let vdir = dir_for(&format!("{label}-val"), seed + 1000);
    let manifest = common::make_log(&dir, &toml, seed, 120.0);
    let val = common::make_log(&vdir, &toml, seed + 1000, 120.0);
    let data = MeasuredData::load(&manifest).unwrap();
    let val = MeasuredData::load(&val).unwrap();
    // BB_VERBOSE=1 prints the fit's progress lines.
    let verbose = std::env::var_os("BB_VERBOSE").is_some();
    let mut say = |line: &str| {
        if verbose {
            eprintln!("{line}");
        }
    };
    let t0 = Instant::now();
    let cpu0 = common::cpu_seconds();
    let outcome = fit_validated(&data, Some(&val), study_options(effects), &mut say).unwrap();
    let wall = t0.elapsed().as_secs_f64();
    let cpu = common::cpu_seconds() - cpu0;
    let report = serde_json::to_value(&outcome.report).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&vdir);

    let found = report["effects"].as_array().unwrap();
    let mut cells = Vec::new();
    for f in found {
        let kind = f["kind"].as_str().unwrap();
        // The round it was added in: the last in which it was a candidate (of several
        // candidates of its kind there, such as terms beside and in place of an effect,
        // the one with the lowest BIC).
        let tried = report["tried"].as_array().unwrap();
        let of_kind = || tried.iter().filter(|t| t["kind"] == kind);
        let last = of_kind().map(|t| t["round"].as_u64().unwrap()).max();
        let cv = of_kind()
            .filter(|t| t["round"].as_u64() == last)
            .min_by(|a, b| {
                let d = |t: &&serde_json::Value| t["delta_bic"].as_f64().unwrap();
                d(a).total_cmp(&d(b))
            })
            .map_or(f64::NAN, |t| t["cv_delta"].as_f64().unwrap());
        let params: Vec<String> = f["params"]
            .as_object()
            .unwrap()
            .iter()
            .map(|(k, v)| {
                let truth = effects
                    .iter()
                    .find(|e| e.kind == kind)
                    .and_then(|e| e.truth.iter().find(|(n, _)| n == k));
                match truth {
                    Some((_, t)) => format!("{k} {:.4} ({t})", v.as_f64().unwrap()),
                    None => format!("{k} {:.4}", v.as_f64().unwrap()),
                }
            })
            .collect();
        cells.push(format!(
            "{kind} {} [dBIC {:.0}, CV {:.0}]",
            params.join(", "),
            f["delta_bic"].as_f64().unwrap(),
            cv
        ));
    }
    let steps = report["validation"]["steps"].as_array().unwrap();
    let val_rmse: Vec<String> = steps
        .iter()
        .map(|s| format!("{:.3}", s["metrics"]["x"]["rmse"].as_f64().unwrap() * 1e3))
        .collect();
    eprintln!(
        "| {} | {} | x fit % {:.2} -> {:.2} | validation x rmse (mm) by step {} | {wall:.0} s wall, {cpu:.0} s CPU |",
        label,
        cells.join("; "),
        report["before"]["x"]["fit_percent"].as_f64().unwrap(),
        report["after"]["x"]["fit_percent"].as_f64().unwrap(),
        val_rmse.join(" -> "),
    );
    for r in report["removed"].as_array().unwrap() {
        eprintln!(
            "    removed after round {}: {} {} (taking it out: dBIC {:+.1})",
            r["round"], r["kind"], r["params"], r["delta_bic"]
        );
    }
    if let Ok(d) = std::env::var("BB_STUDY_OUT") {
        let p = PathBuf::from(d).join(format!("{label}.json"));
        std::fs::write(&p, serde_json::to_string_pretty(&report).unwrap()).unwrap();
    }
    if let Some(r) = report["rejected"].as_array() {
        if let Some(best) = r.first() {
            eprintln!(
                "    best rejected in the last round: {} dBIC {:+.1} CV {:+.1} ({})",
                best["kind"], best["delta_bic"], best["cv_delta"], best["reason"]
            );
        }
    }
    check(&report, effects, &label);
    report
}

fn check(report: &Value, effects: &[Injected], label: &str) {
    let found = report["effects"].as_array().unwrap();
    let kinds: Vec<&str> = found.iter().map(|f| f["kind"].as_str().unwrap()).collect();
    for e in effects {
        let f = found
            .iter()
            .find(|f| f["kind"] == e.kind)
            .unwrap_or_else(|| panic!("{label}: {} not found (found {kinds:?})", e.kind));
        for (name, want) in e.truth {
            let got = f["params"][*name].as_f64().unwrap();
            assert!(
                ((got - want) / want).abs() < 0.25,
                "{label}: {} {name} = {got}, truth {want}",
                e.kind
            );
        }
    }
    assert_eq!(
        kinds.len(),
        effects.len(),
        "{label}: found {kinds:?}, injected {}",
        effects.len()
    );
}

#[test]
#[ignore = "a study: minutes of CPU per case (see the module's documentation)"]
fn combined_angle_offset_input_delay() {
    combined(
        &[
            Injected {
                kind: "angle_offset",
                toml: "alpha0 = -0.006",
                truth: &[("alpha0", -0.006)],
            },
            Injected {
                kind: "input_delay",
                toml: "delay = 0.02",
                truth: &[("delay", 0.02)],
            },
        ],
        101,
    );
}

#[test]
#[ignore = "a study: minutes of CPU per case (see the module's documentation)"]
fn combined_coulomb_beam_backlash() {
    combined(
        &[
            Injected {
                kind: "coulomb_beam",
                toml: "tc = 0.02",
                truth: &[("tc", 0.02)],
            },
            Injected {
                kind: "backlash",
                toml: "a1 = 0.003",
                truth: &[("a1", 0.003)],
            },
        ],
        102,
    );
}

#[test]
#[ignore = "a study: minutes of CPU per case (see the module's documentation)"]
fn combined_rolling_inertia_viscous_beam() {
    combined(
        &[
            Injected {
                kind: "rolling_inertia",
                toml: "ratio = 2.0",
                truth: &[("ratio", 2.0)],
            },
            Injected {
                kind: "viscous_beam",
                toml: "b = 0.1",
                truth: &[("b", 0.1)],
            },
        ],
        103,
    );
}

#[test]
#[ignore = "a study: minutes of CPU per case (see the module's documentation)"]
fn combined_viscous_ball_actuator_lag_ball_sensor() {
    combined(
        &[
            Injected {
                kind: "viscous_ball",
                toml: "c = 0.15",
                truth: &[("c", 0.15)],
            },
            Injected {
                kind: "actuator_lag",
                toml: "tau = 0.02",
                truth: &[("tau", 0.02)],
            },
            Injected {
                kind: "ball_sensor",
                toml: "offset = 0.005\nscale = 1.05",
                truth: &[("offset", 0.005), ("scale", 1.05)],
            },
        ],
        104,
    );
}

#[test]
#[ignore = "a study: minutes of CPU per case (see the module's documentation)"]
fn combined_backlash_deadzone_viscous_ball() {
    combined(
        &[
            Injected {
                kind: "backlash_deadzone",
                toml: "a1 = 0.006\na2 = 0.004\ndalpha = 1e-4\ndalphadot = 0.002",
                truth: &[("a1", 0.006), ("a2", 0.004)],
            },
            Injected {
                kind: "viscous_ball",
                toml: "c = 0.1",
                truth: &[("c", 0.1)],
            },
        ],
        105,
    );
}

#[test]
#[ignore = "a study: minutes of CPU per case (see the module's documentation)"]
fn combined_angle_offset_coulomb_ball_saturation() {
    combined(
        &[
            Injected {
                kind: "angle_offset",
                toml: "alpha0 = 0.008",
                truth: &[("alpha0", 0.008)],
            },
            Injected {
                kind: "coulomb_ball",
                toml: "f = 0.02",
                truth: &[("f", 0.02)],
            },
            Injected {
                kind: "saturation",
                toml: "limit = 0.7",
                truth: &[("limit", 0.7)],
            },
        ],
        106,
    );
}

// A catalogue effect and an effect outside it at once (issue "Beyond the catalogue"): the
// catalogue effect is found with its own physics, the other as terms, in their own rounds.

#[test]
#[ignore = "a study: minutes of CPU per case (see the module's documentation)"]
fn combined_coulomb_ball_bowed_track() {
    combined(
        &[
            Injected {
                kind: "coulomb_ball",
                toml: "f = 0.02",
                truth: &[("f", 0.02)],
            },
            Injected {
                kind: "force_terms",
                toml: "x = 0.2649",
                truth: &[("x", 0.2649)],
            },
        ],
        107,
    );
}

// Dry ball friction on a sagging track (restoring, x = -0.2649 N/m; session 22): round 1
// takes the friction at 0.029, and of round 2's groups of terms, fitted beside it held,
// x_ad2 won; refitted jointly, x wins by 6,046 and the friction goes back to its truth.

#[test]
#[ignore = "a study: minutes of CPU per case (see the module's documentation)"]
fn combined_coulomb_ball_sagging_track() {
    combined(
        &[
            Injected {
                kind: "coulomb_ball",
                toml: "f = 0.02",
                truth: &[("f", 0.02)],
            },
            Injected {
                kind: "force_terms",
                toml: "x = -0.2649",
                truth: &[("x", -0.2649)],
            },
        ],
        39,
    );
}

#[test]
#[ignore = "a study: minutes of CPU per case (see the module's documentation)"]
fn combined_viscous_ball_cubic_sensor() {
    combined(
        &[
            Injected {
                kind: "viscous_ball",
                toml: "c = 0.1",
                truth: &[("c", 0.1)],
            },
            Injected {
                kind: "force_terms",
                toml: "sensor_x3 = 2.0",
                truth: &[("sensor_x3", 2.0)],
            },
        ],
        108,
    );
}

#[test]
#[ignore = "a study: minutes of CPU per case (see the module's documentation)"]
fn combined_angle_offset_wavy_track() {
    combined(
        &[
            Injected {
                kind: "angle_offset",
                toml: "alpha0 = -0.006",
                truth: &[("alpha0", -0.006)],
            },
            Injected {
                kind: "force_terms",
                toml: "wave_sin = 0.0265\nwavelength = 0.05",
                truth: &[("wave_sin", 0.0265), ("wavelength", 0.05)],
            },
        ],
        109,
    );
}

// More catalogue effects beside effects outside it (session 13): other frictions, a band, a
// lag, at other magnitudes and signs, so that the one-step-ahead comparison of a stand-in is
// not judged on the one log that showed the need for it.

#[test]
#[ignore = "a study: minutes of CPU per case (see the module's documentation)"]
fn combined_coulomb_beam_sagging_track() {
    combined(
        &[
            Injected {
                kind: "coulomb_beam",
                toml: "tc = 0.015",
                truth: &[("tc", 0.015)],
            },
            Injected {
                kind: "force_terms",
                toml: "x = -0.5",
                truth: &[("x", -0.5)],
            },
        ],
        110,
    );
}

#[test]
#[ignore = "a study: minutes of CPU per case (see the module's documentation)"]
fn combined_backlash_quadratic_drag() {
    combined(
        &[
            Injected {
                kind: "backlash",
                toml: "a1 = 0.004",
                truth: &[("a1", 0.004)],
            },
            Injected {
                kind: "force_terms",
                toml: "xd_abs_xd = -1.5",
                truth: &[("xd_abs_xd", -1.5)],
            },
        ],
        111,
    );
}

#[test]
#[ignore = "a study: minutes of CPU per case (see the module's documentation)"]
fn combined_coulomb_ball_wavy_track() {
    combined(
        &[
            Injected {
                kind: "coulomb_ball",
                toml: "f = 0.015",
                truth: &[("f", 0.015)],
            },
            Injected {
                kind: "force_terms",
                toml: "wave_sin = 0.03\nwavelength = 0.06",
                truth: &[("wave_sin", 0.03), ("wavelength", 0.06)],
            },
        ],
        112,
    );
}

#[test]
#[ignore = "a study: minutes of CPU per case (see the module's documentation)"]
fn combined_actuator_lag_cubic_sensor() {
    combined(
        &[
            Injected {
                kind: "actuator_lag",
                toml: "tau = 0.02",
                truth: &[("tau", 0.02)],
            },
            Injected {
                kind: "force_terms",
                toml: "sensor_x3 = -1.5",
                truth: &[("sensor_x3", -1.5)],
            },
        ],
        113,
    );
}

/// The exchange step, in CI: dry ball friction, beam damping and an actuator lag. Before the
/// damping is in the model a pure input delay explains the lag's phase slightly better by
/// BIC and is added; once the damping is found, the lag (the delay's rival in its round) in
/// the delay's place lowers BIC, and the fit ends with the three injected effects. Without
/// the exchange it ended with the delay, the damping 25 % low and a spurious angle-sensor
/// gain.
#[test]
fn test_an_exchange_puts_the_lag_in_place_of_the_delay() {
    combined(
        &[
            Injected {
                kind: "coulomb_ball",
                toml: "f = 0.02",
                truth: &[("f", 0.02)],
            },
            Injected {
                kind: "viscous_beam",
                toml: "b = 0.1",
                truth: &[("b", 0.1)],
            },
            Injected {
                kind: "actuator_lag",
                toml: "tau = 0.03",
                truth: &[("tau", 0.03)],
            },
        ],
        114,
    );
}

/// No band within one count, in CI: dry friction on both the ball and the beam (the
/// `fit_speed` example's log, seed 310). A deadzone band of a1 7e-5 rad and a2 3.8e-4 rad,
/// within one count of the quantised beam angle (4.9e-4 rad), gained 11 of BIC in round 3
/// here with every window fit converged to 1e-5 of its cost (13 after its joint refit;
/// session 27's code scored it 3.9, and every other perturbation of the search tried in
/// session 28 added it): a lottery ticket on the knife edge of the margin. Such a band is
/// no band the log can show, and its intervals now exclude nothing
/// (`FitParam::resolution`). With every window at 1e-5 and the resolution at 0 the fit
/// ended with it; with the looser tolerance only where costs are compared (session 29) it
/// ends with the two frictions with the resolution at 0 too, so the test that fails without
/// the rule is fit_neutral's `test_a_band_within_one_count_of_its_beam_angle_excludes_no_neutral_value`,
/// and this one checks the whole fit on the log where the band tipped.
#[test]
fn test_no_band_within_one_count_beside_two_stick_slips() {
    combined(
        &[
            Injected {
                kind: "coulomb_ball",
                toml: "f = 0.015",
                truth: &[("f", 0.015)],
            },
            Injected {
                kind: "coulomb_beam",
                toml: "tc = 0.015",
                truth: &[("tc", 0.015)],
            },
        ],
        310,
    );
}

/// The end of the search, in CI: a play (a1 0.004 rad) and an undeclared 30 ms input delay
/// (seed 904, a band log of the README's session-29 measurements). The search adds the
/// delay and then the play; the joint fit that added the play had stopped at a1 = 0.003917
/// with a 95 % interval of [0.0039148, 0.0039196], the truth outside an interval 1e-5 wide,
/// and nothing refitted the whole model after it. Before the search ends the model is now
/// refitted jointly until it stops gaining: 25.5 lower in BIC, a1 0.003987 in
/// [0.003963, 0.004011], and the last round runs again against it (the report says so in
/// its warnings). Every injected value must lie inside its reported interval.
#[test]
fn test_the_model_is_refitted_jointly_before_the_search_ends() {
    let effects = [
        Injected {
            kind: "backlash",
            toml: "a1 = 0.004",
            truth: &[("a1", 0.004)],
        },
        Injected {
            kind: "input_delay",
            toml: "delay = 0.03",
            truth: &[("delay", 0.03)],
        },
    ];
    let report = combined(&effects, 904);
    for e in &effects {
        let f = report["effects"]
            .as_array()
            .unwrap()
            .iter()
            .find(|f| f["kind"] == e.kind)
            .unwrap();
        for (name, want) in e.truth {
            let ci = &f["ci95"][*name];
            let (lo, hi) = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
            assert!(
                lo <= *want && *want <= hi,
                "{} {name}: truth {want} outside the 95 % interval [{lo}, {hi}] (fitted {})",
                e.kind,
                f["params"][*name]
            );
        }
    }
}

/// One form of the band in place of the other, in CI: a deadzone wider than its play
/// (a1 0.003, a2 0.005 rad) and an undeclared 20 ms input delay. In round 1, without the
/// delay, the deadzone band ties with the plain play, but its edge is flat between the
/// angles the beam rests at (no local information: its interval is undetermined) and it
/// counts a band start for every window whose capture the beam track cannot settle, so
/// the play is added. Once the delay is in the model, the deadzone band is tried in the
/// play's place (the exchange step), its edge judged by its profile, and it takes the
/// play's place. Before, the fit ended with the play beside a spurious ball damping and a
/// rolling inertia of 0.95. The deadzone's edge is found by a fine scan at the ends of the
/// flat stretch of its cost: a line search settled anywhere on it (0.0071 for 0.005).
/// This is the log the failure was found and diagnosed on (seed 902). With seed 115 the
/// deadzone band's interval was determined in round 1 already and the fit was right
/// before the fix too.
#[test]
fn test_a_deadzone_band_takes_the_plays_place_once_the_delay_is_found() {
    combined(
        &[
            Injected {
                kind: "backlash_deadzone",
                toml: "a1 = 0.003\na2 = 0.005\ndalpha = 1e-4\ndalphadot = 0.002",
                truth: &[("a1", 0.003), ("a2", 0.005)],
            },
            Injected {
                kind: "input_delay",
                toml: "delay = 0.02",
                truth: &[("delay", 0.02)],
            },
        ],
        902,
    );
}

/// The newest effect's rivals in the exchange (session 22). Round 2 takes the band with a1
/// 0.00114 (without the ball's damping, the better play), round 3 a dry ball friction of
/// 0.003 for the damping (-1,922.6 against -981.6, the band held; a1 0.00145 after the
/// joint refit). Refitted jointly with the damping in the friction's place, the band's a1
/// moves to 0.00307 (beyond its interval, +- 0.00006) and BIC falls by 2,207.7, so the damping takes the friction's place right
/// after round 3. Before, the friction stayed until a spurious rolling inertia (1.11) was
/// added in round 4, and the exchange and backward step then put it right in five rounds
/// (97 s against 60 s). The log the rule was made on (seed 908).
#[test]
fn test_the_newest_effects_rival_takes_its_place_once_an_earlier_effect_moves() {
    let report = combined(
        &[
            Injected {
                kind: "backlash_deadzone",
                toml: "a1 = 0.003\na2 = 0.006\ndalpha = 1e-4\ndalphadot = 0.002",
                truth: &[("a1", 0.003), ("a2", 0.006)],
            },
            Injected {
                kind: "input_delay",
                toml: "delay = 0.03",
                truth: &[("delay", 0.03)],
            },
            Injected {
                kind: "viscous_ball",
                toml: "c = 0.1",
                truth: &[("c", 0.1)],
            },
        ],
        908,
    );
    // Only the friction was taken out (for the damping); no rolling inertia came and went.
    let removed: Vec<&str> = report["removed"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["kind"].as_str().unwrap())
        .collect();
    assert_eq!(removed, ["coulomb_ball"], "{:#}", report["removed"]);
    let reason = report["removed"][0]["reason"].as_str().unwrap();
    assert!(
        reason.contains("exchanged for viscous_ball") && reason.contains("a1 moved from"),
        "{reason}"
    );
}

// Combinations added in session 20 after the exchange step, to check it on logs it was not
// made on (study cases, outside CI).

#[test]
#[ignore = "a study: minutes of CPU per case (see the module's documentation)"]
fn combined_viscous_ball_input_delay_angle_sensor() {
    combined(
        &[
            Injected {
                kind: "viscous_ball",
                toml: "c = 0.12",
                truth: &[("c", 0.12)],
            },
            Injected {
                kind: "input_delay",
                toml: "delay = 0.025",
                truth: &[("delay", 0.025)],
            },
            Injected {
                kind: "angle_sensor",
                toml: "scale = 1.04",
                truth: &[("scale", 1.04)],
            },
        ],
        115,
    );
}

#[test]
#[ignore = "a study: minutes of CPU per case (see the module's documentation)"]
fn combined_rolling_inertia_coulomb_beam() {
    combined(
        &[
            Injected {
                kind: "rolling_inertia",
                toml: "ratio = 1.8",
                truth: &[("ratio", 1.8)],
            },
            Injected {
                kind: "coulomb_beam",
                toml: "tc = 0.015",
                truth: &[("tc", 0.015)],
            },
        ],
        116,
    );
}

#[test]
#[ignore = "a study: minutes of CPU per case (see the module's documentation)"]
fn combined_saturation_actuator_lag() {
    combined(
        &[
            Injected {
                kind: "saturation",
                toml: "limit = 0.6",
                truth: &[("limit", 0.6)],
            },
            Injected {
                kind: "actuator_lag",
                toml: "tau = 0.025",
                truth: &[("tau", 0.025)],
            },
        ],
        117,
    );
}

#[test]
#[ignore = "a study: minutes of CPU per case (see the module's documentation)"]
fn combined_ball_sensor_backlash() {
    combined(
        &[
            Injected {
                kind: "ball_sensor",
                toml: "offset = -0.004\nscale = 0.96",
                truth: &[("offset", -0.004), ("scale", 0.96)],
            },
            Injected {
                kind: "backlash",
                toml: "a1 = 0.005",
                truth: &[("a1", 0.005)],
            },
        ],
        118,
    );
}

#[test]
#[ignore = "a study: minutes of CPU per case (see the module's documentation)"]
fn combined_angle_offset_viscous_beam_coulomb_ball() {
    combined(
        &[
            Injected {
                kind: "angle_offset",
                toml: "alpha0 = 0.005",
                truth: &[("alpha0", 0.005)],
            },
            Injected {
                kind: "viscous_beam",
                toml: "b = 0.08",
                truth: &[("b", 0.08)],
            },
            Injected {
                kind: "coulomb_ball",
                toml: "f = 0.015",
                truth: &[("f", 0.015)],
            },
        ],
        119,
    );
}
