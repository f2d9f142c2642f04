//! End-to-end tests of the `bb` binary: outputs, exit codes, no partial files.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bb() -> Command {
    Command::new(env!("CARGO_BIN_EXE_bb"))
}

/// Run `bb` with `args`: its exit code and stderr.
fn bb_stderr(args: &[&str]) -> (Option<i32>, String) {
    let out = bb().args(args).output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn scenario(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(name)
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn test_run_writes_csv_summary_and_plot() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, js, svg) = (
        dir.path().join("t.csv"),
        dir.path().join("s.json"),
        dir.path().join("p.svg"),
    );
    let out = bb()
        .arg("run")
        .arg(scenario("he2007_kd1_backlash.toml"))
        .args([
            "--out",
            csv.to_str().unwrap(),
            "--summary",
            js.to_str().unwrap(),
            "--plot",
            svg.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&js).unwrap()).unwrap();
    let w = s["limit_cycle"]["frequency_rad_s"].as_f64().unwrap();
    assert!((w - 0.975).abs() < 0.01 * 0.975, "{w}");
    assert_eq!(s["controller"]["K"].as_array().unwrap().len(), 4);
    assert!(s["stats"]["events"].as_u64().unwrap() > 10);
    let header = std::fs::read_to_string(&csv)
        .unwrap()
        .lines()
        .next()
        .unwrap()
        .to_string();
    assert_eq!(header, "t,x_ref,u,u_applied,x,xd,alpha,ad,theta,mode");
    let svg_text = std::fs::read_to_string(&svg).unwrap();
    assert!(svg_text.starts_with("<svg") && svg_text.contains("limit cycle of alpha"));
}

#[test]
fn test_square_wave_summary_has_outcomes_per_half_period() {
    let dir = tempfile::tempdir().unwrap();
    let js = dir.path().join("s.json");
    let out = bb()
        .arg("run")
        .arg(scenario("he2007_kd1_deadzone_square.toml"))
        .args([
            "--set",
            "effect.0.a2=0.0070",
            "--summary",
            js.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&js).unwrap()).unwrap();
    let seg = s["segments"].as_array().unwrap();
    assert_eq!(seg.len(), 4);
    assert_eq!(seg[1]["outcome"], "settled");
    assert_eq!(seg[1]["t0"], 20.0);
}

fn assert_fails(args: &[&str], dir: &Path, code: i32, needle: &str) {
    let out_file = dir.join("must_not_exist.csv");
    let sum_file = dir.join("must_not_exist.json");
    let out = bb()
        .args(args)
        .args([
            "--out",
            out_file.to_str().unwrap(),
            "--summary",
            sum_file.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "stderr: {stderr}");
    assert!(
        stderr.contains(needle),
        "stderr does not name `{needle}`: {stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(
        !out_file.exists() && !sum_file.exists(),
        "partial output left behind"
    );
    let leftovers: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.path().extension().is_none_or(|x| x != "toml"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
}

#[test]
fn test_bad_input_exit_code_2_and_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let good = std::fs::read_to_string(scenario("he2007_kd1_backlash.toml")).unwrap();
    let cases = [
        (
            "unknown.toml",
            good.replace("g = 9.8", "g = 9.8\ngravity = 9.8"),
            "gravity",
        ),
        (
            "negative.toml",
            good.replace("m = 0.27", "m = -0.27"),
            "plant.m: must be > 0, got -0.27",
        ),
        (
            "zero_ts.toml",
            good.replace("sample_time = 0.05", "sample_time = 0"),
            "controller.sample_time",
        ),
        (
            "nan.toml",
            good.replace("a1 = 0.007", "a1 = nan"),
            "effect.0.a1",
        ),
        ("syntax.toml", good.replace("[sim]", "[sim"), "line"),
    ];
    for (name, text, needle) in &cases {
        let p = write(dir.path(), name, text);
        assert_fails(&["run", p.to_str().unwrap()], dir.path(), 2, needle);
    }
    assert_fails(
        &["run", dir.path().join("missing.toml").to_str().unwrap()],
        dir.path(),
        2,
        "missing.toml",
    );
    let p = write(dir.path(), "ok.toml", &good);
    assert_fails(
        &["run", p.to_str().unwrap(), "--set", "plant.r=-1"],
        dir.path(),
        2,
        "plant.r",
    );
}

#[test]
fn test_ball_off_the_beam_exit_code_1_names_time() {
    let dir = tempfile::tempdir().unwrap();
    let good = std::fs::read_to_string(scenario("he2007_kd1_backlash.toml")).unwrap();
    let text = good.replace(
        "K = [25.0418, 26.9373, 56.1205, 6.1019]",
        "K = [-25.0, -26.9, 56.1, 6.1]",
    );
    let p = write(dir.path(), "off.toml", &text);
    assert_fails(
        &["run", p.to_str().unwrap()],
        dir.path(),
        1,
        "the ball left the beam at t = ",
    );
}

#[test]
fn test_check_prints_resolved_gain() {
    let out = bb()
        .arg("check")
        .arg(scenario("he2007_kd2_backlash.toml"))
        .output()
        .unwrap();
    assert!(out.status.success());
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(s.contains("37.5558"), "{s}");
}

#[test]
fn test_df_verify_table_and_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let (js, svg) = (dir.path().join("df.json"), dir.path().join("n.svg"));
    let out = bb()
        .arg("df")
        .arg(scenario("he2007_kd1_backlash.toml"))
        .args([
            "--verify",
            "--json",
            js.to_str().unwrap(),
            "--plot",
            svg.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(
        s.contains("describing function") && s.contains("simulation"),
        "{s}"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&js).unwrap()).unwrap();
    let w = v["intersections"][0]["omega_rad_s"].as_f64().unwrap();
    assert!((w - 1.192).abs() < 0.012, "{w}");
    assert!((v["verify"]["frequency_rad_s"].as_f64().unwrap() - 0.975).abs() < 0.01);
    assert!(std::fs::read_to_string(&svg).unwrap().contains("-1/N(A)"));
}

#[test]
fn test_df_without_band_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let good = std::fs::read_to_string(scenario("he2007_kd1_backlash.toml")).unwrap();
    let text = good.replace("[[effect]]\nkind = \"backlash\"\na1 = 0.007\n", "");
    let p = write(dir.path(), "noband.toml", &text);
    let out = bb().arg("df").arg(&p).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("effect") && stderr.contains("no backlash"),
        "{stderr}"
    );
}

#[test]
fn test_reproduce_rows_match_where_the_reference_matches() {
    let dir = tempfile::tempdir().unwrap();
    let out = bb()
        .arg("reproduce")
        .args(["--out", dir.path().to_str().unwrap()])
        .args(["--scenarios", scenario("").to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // A progress line per item.
    assert!(
        String::from_utf8_lossy(&out.stderr)
            .matches("he2007.")
            .count()
            >= 9
    );
    let rows: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("reproduce.json")).unwrap())
            .unwrap();
    let reference: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(
            PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                .join("../../../shared/reference/reference.json"),
        )
        .unwrap(),
    )
    .unwrap();
    let mut checked = 0;
    for r in rows.as_array().unwrap() {
        for k in [
            "id",
            "quantity",
            "paper",
            "ours",
            "unit",
            "tolerance",
            "status",
            "note",
        ] {
            assert!(r.get(k).is_some(), "row without {k}: {r}");
        }
        let id = r["id"].as_str().unwrap();
        let item = id.split('.').fold(&reference, |acc, k| &acc[k]);
        if item["match"] == serde_json::Value::Bool(true) {
            assert_eq!(r["status"], "match", "{id}: {r}");
            checked += 1;
        }
        if item["match"] == serde_json::Value::Bool(false) {
            assert_eq!(r["status"], "differs", "{id}: {r}");
        }
    }
    // The reference's match = true items: 2 gains, the K_d1 cycle, the DF, Hd(0) twice, the
    // bound, the two Fig. 6 runs, I&I on (4.27), Wen Yu's claims A-C.
    assert!(checked >= 13, "{checked}");
    let ids: Vec<&str> = rows
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["id"].as_str().unwrap())
        .collect();
    for fam in ["gordillo2002.", "wenyu."] {
        assert!(
            ids.iter().filter(|i| i.starts_with(fam)).count() >= 4,
            "{fam}: {ids:?}"
        );
    }
    assert!(!String::from_utf8_lossy(&out.stdout).contains("not run:"));
    for f in [
        "REPORT.md",
        "fig5_nyquist_kd1.svg",
        "fig6_kd1_limit_cycle.svg",
        "fig7_kd1_deadzone_square.svg",
        "fig8_kd2_deadzone_square.svg",
        "gordillo_fig5ab_idapbc_vertical_bar.svg",
        "gordillo_fig6a_idapbc_case1.svg",
        "gordillo_fig6b_idapbc_case2.svg",
        "gordillo_fig8_10_ii_oscillation.svg",
        "wenyu_pd_variants.svg",
    ] {
        assert!(dir.path().join(f).exists(), "{f} missing");
    }
}

#[test]
fn test_fit_validate_with_another_rig_is_refused_before_the_fit() {
    let shared = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    let dir = tempfile::tempdir().unwrap();
    let report = dir.path().join("report.json");
    let (code, stderr) = bb_stderr(&[
        "fit",
        shared.join("synthetic/null/fit.toml").to_str().unwrap(),
        "--validate",
        shared.join("daisy/fit.toml").to_str().unwrap(),
        "--out",
        report.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(2), "stderr: {stderr}");
    assert!(
        stderr.contains("plant.model")
            && stderr.contains("beam_angle")
            && stderr.contains("he2007"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(!report.exists(), "a report was written");
    // Refused before the search (which takes tens of seconds), not after it.
    assert!(!stderr.contains("tried"), "the fit ran: {stderr}");
}

/// Issue "Hostile input": outputs that would destroy an input or each other are refused
/// before anything runs, and nothing is written.
#[test]
fn test_outputs_that_are_inputs_or_each_other_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let good = std::fs::read_to_string(scenario("he2007_kd1_backlash.toml")).unwrap();
    let sc = write(dir.path(), "x.toml", &good);
    let sc_s = sc.to_str().unwrap();
    let (code, err) = bb_stderr(&["run", sc_s, "--out", sc_s]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("--out") && err.contains("scenario itself"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_to_string(&sc).unwrap(),
        good,
        "the scenario was overwritten"
    );
    let o = dir.path().join("o.csv");
    let (code, err) = bb_stderr(&[
        "run",
        sc_s,
        "--out",
        o.to_str().unwrap(),
        "--summary",
        o.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--out and --summary both name"), "{err}");
    let (code, err) = bb_stderr(&[
        "run",
        sc_s,
        "--out",
        o.to_str().unwrap(),
        "--summary",
        dir.path().to_str().unwrap(),
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--summary") && err.contains("folder"), "{err}");
    assert!(!o.exists(), "o.csv written although the command failed");
    // The same file by another spelling.
    let other = format!("{}/./x.toml", dir.path().display());
    let (code, err) = bb_stderr(&["run", sc_s, "--summary", &other]);
    assert_eq!(code, Some(2), "{err}");
    // bb fit: the report onto the manifest's own log.
    let shared =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/synthetic/null");
    let (code, err) = bb_stderr(&[
        "fit",
        shared.join("fit.toml").to_str().unwrap(),
        "--out",
        shared.join("fit.csv").to_str().unwrap(),
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("log itself"), "{err}");
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name())
        .collect();
    assert_eq!(leftovers.len(), 1, "{leftovers:?}");
}

/// A scenario's relative `reference.path` is the scenario folder's file, from any working
/// directory, with or without `--set`.
#[test]
fn test_reference_path_resolves_against_the_scenario_folder() {
    let dir = tempfile::tempdir().unwrap();
    let good = std::fs::read_to_string(scenario("he2007_kd1_backlash.toml")).unwrap();
    let start = good.find("[reference]").unwrap();
    let end = good[start + 1..]
        .find("\n[")
        .map_or(good.len(), |e| start + 2 + e);
    let text = format!(
        "{}[reference]\nkind = \"file\"\npath = \"ref.csv\"\n\n{}",
        &good[..start],
        &good[end..]
    );
    std::fs::write(dir.path().join("ref.csv"), "t,value\n0,0.1\n10,0.05\n").unwrap();
    let p = write(dir.path(), "fileref.toml", &text);
    let elsewhere = tempfile::tempdir().unwrap();
    // A decoy of the same name in the working directory must not be read.
    std::fs::write(elsewhere.path().join("ref.csv"), "t,value\n0,0.3\n").unwrap();
    for set in [None, Some("sim.log_dt=0.01")] {
        let mut cmd = bb();
        cmd.current_dir(elsewhere.path()).arg("run").arg(&p);
        if let Some(s) = set {
            cmd.args(["--set", s]);
        }
        let out = cmd.output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(0), "{set:?}: {stderr}\n{text}");
        let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let x = summary["final_state"][0].as_f64().unwrap();
        assert!(
            (x - 0.05).abs() < 0.03,
            "{set:?}: the ball went to {x}, not the folder's reference"
        );
    }
}

/// Typos and silently changed values are errors that name the field.
#[test]
fn test_typos_and_dropped_values_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let shared =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/synthetic/null");
    std::fs::copy(shared.join("fit.csv"), dir.path().join("fit.csv")).unwrap();
    let m = std::fs::read_to_string(shared.join("fit.toml"))
        .unwrap()
        .replace("[fit]", "[fit]\ncandidates = [\"viscous_bal\"]");
    let p = write(dir.path(), "fit.toml", &m);
    let (code, err) = bb_stderr(&["fit", p.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("fit.candidates[0]") && err.contains("viscous_bal"),
        "{err}"
    );

    let sweep = scenario("he2007_kd1_deadzone_square_sweep.toml");
    let sweep = sweep.to_str().unwrap();
    for (args, needle) in [
        (
            vec!["--param", "effect.0.a2=0.0065~-0.001", "--samples", "3"],
            "standard deviation",
        ),
        (
            vec![
                "--param",
                "effect.0.a2=0.006:0.007",
                "--samples",
                "3",
                "--segment",
                "0",
            ],
            "--segment",
        ),
        (
            vec!["--param", "effect.0.a2=0.006:0.007:1", "--grid"],
            "N >= 2",
        ),
        (
            vec!["--param", "effect.0.a2=0.006:0.007:3:9", "--grid"],
            "fields",
        ),
    ] {
        let out = bb()
            .args(["sweep", sweep, "--quiet"])
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    let out = bb()
        .args([
            "run",
            scenario("he2007_kd1_backlash.toml").to_str().unwrap(),
            "--set",
            "analysis.limit_cycle.window=[40.0, 120.0, 5.0]",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("window") && err.contains("exactly two"),
        "{err}"
    );
}

/// Sizes derived from input are checked before anything is allocated (exit 2 naming the
/// field, the size and the setting that raises the budget); a run over its step budget
/// ends with exit 1 naming the time reached.
#[test]
fn test_budgets_instead_of_aborts() {
    let sc = scenario("he2007_kd1_backlash.toml");
    let sc = sc.to_str().unwrap();
    for (set, field, setting) in [
        (
            "controller.sample_time=1e-308",
            "controller.sample_time",
            "the range is 1e-6 to 100 s",
        ),
        (
            "controller.sample_time=2e-6",
            "controller.sample_time",
            "sim.max_points",
        ),
        ("sim.log_dt=1e-300", "sim.log_dt", "sim.max_points"),
        ("sim.t_end=1e9", "sim.t_end", "sim.max_points"),
        ("sim.log_dt=1e-7", "sim.log_dt", "sim.max_points"),
        (
            "controller.sample_time=1e-9",
            "controller.sample_time",
            "not a plausible sample time",
        ),
        ("sim.h_max=1e-12", "sim.h_max", "sim.max_steps"),
        ("sim.rtol=1e-300", "sim.rtol", ">= 1e-14"),
    ] {
        for cmd in ["run", "check"] {
            let t0 = std::time::Instant::now();
            let (code, err) = bb_stderr(&[cmd, sc, "--set", set]);
            assert_eq!(code, Some(2), "{cmd} {set}: {err}");
            assert!(
                err.contains(field) && err.contains(setting),
                "{cmd} {set}: {err}"
            );
            assert!(!err.contains("panicked"), "{err}");
            assert!(
                t0.elapsed().as_secs_f64() < 10.0,
                "{cmd} {set}: not refused up front"
            );
        }
    }
    let (code, err) = bb_stderr(&["run", sc, "--set", "sim.max_steps=500"]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("step budget of 500")
            && err.contains("sim.max_steps")
            && err.contains("at t = "),
        "{err}"
    );
    // Sweeps: a count of runs over the budget is refused before a file is opened.
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("sw.csv");
    let sw = scenario("he2007_kd1_deadzone_square_sweep.toml");
    for args in [
        vec![
            "--param",
            "effect.0.a2=0.006:0.0072",
            "--samples",
            "100000000000",
        ],
        vec!["--param", "effect.0.a2=0.006:0.0072:100000000000", "--grid"],
        vec![
            "--param",
            "effect.0.a2=0.006:0.0072:100000",
            "--param",
            "effect.0.a1=0.0065:0.0075:100000",
            "--grid",
        ],
    ] {
        let out = bb()
            .args([
                "sweep",
                sw.to_str().unwrap(),
                "--quiet",
                "--out",
                csv.to_str().unwrap(),
            ])
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("--max-samples"), "{args:?}: {err}");
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            0,
            "a file was left"
        );
    }
    let sq = scenario("he2007_kd1_deadzone_square.toml");
    let (code, err) = bb_stderr(&[
        "check",
        sq.to_str().unwrap(),
        "--set",
        "reference.period=1e-300",
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("reference.period"), "{err}");
}

/// Absurd plant values or sample times once hung in the eigenvalues of the sampled loop
/// (nalgebra's Schur iteration has no cap): now `bb check` ends at once.
#[test]
fn test_absurd_plant_values_do_not_hang_the_pole_computation() {
    let sc = scenario("he2007_kd1_backlash.toml");
    for set in [
        "plant.g=1e9",
        "plant.m=1e20",
        "plant.m=1e-308",
        "plant.J=1e308",
        "controller.sample_time=1000",
    ] {
        let t0 = std::time::Instant::now();
        let out = bb()
            .args(["check", sc.to_str().unwrap(), "--set", set])
            .output()
            .unwrap();
        let all = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(
            matches!(out.status.code(), Some(0) | Some(2)),
            "{set}: {all}"
        );
        assert!(!all.contains("panicked"), "{set}: {all}");
        assert!(
            t0.elapsed().as_secs_f64() < 10.0,
            "{set}: took {:?}",
            t0.elapsed()
        );
    }
}

/// A model of another plant family is refused by `bb predict`; a log whose ball position
/// lies beyond the beam's end gets a warning naming the likely unit.
#[test]
fn test_predict_mismatches_are_named() {
    let shared = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    let dir = tempfile::tempdir().unwrap();
    let model = write(
        dir.path(),
        "model.json",
        r#"{"model": {"plant": {"model": "he2007", "equations": "linear", "m": 0.27, "r": 0.02,
            "Ib": 4.32e-5, "Iw": 0.1402, "g": 9.8, "J": 0.1402, "input_gain": 0.49}, "effect": []}}"#,
    );
    let (code, err) = bb_stderr(&[
        "predict",
        shared.join("daisy/fit.toml").to_str().unwrap(),
        "--model",
        model.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("model.plant.model") && err.contains("beam_angle"),
        "{err}"
    );
    // The null log with x written in mm.
    let text = std::fs::read_to_string(shared.join("synthetic/null/fit.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let xi = header.iter().position(|h| *h == "x").unwrap();
    let mut csv = header.join(",") + "\n";
    for l in lines {
        let mut f: Vec<String> = l.split(',').map(String::from).collect();
        f[xi] = (f[xi].parse::<f64>().unwrap() * 1000.0).to_string();
        csv += &(f.join(",") + "\n");
    }
    std::fs::write(dir.path().join("fit.csv"), csv).unwrap();
    std::fs::copy(
        shared.join("synthetic/null/fit.toml"),
        dir.path().join("fit.toml"),
    )
    .unwrap();
    let (code, err) = bb_stderr(&[
        "predict",
        dir.path().join("fit.toml").to_str().unwrap(),
        "--model",
        model.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.contains("warning: signals.outputs.x") && err.contains("in mm?"),
        "{err}"
    );
}

/// SIGTERM (as `timeout` sends) or Ctrl-C during a streamed sweep: exit 130, and neither
/// the output nor its temporary file is left behind.
#[cfg(unix)]
#[test]
fn test_sweep_stopped_by_a_signal_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("sw.csv");
    let sw = scenario("he2007_kd1_deadzone_square_sweep.toml");
    for signal in ["-TERM", "-INT"] {
        let child = bb()
            .args([
                "sweep",
                sw.to_str().unwrap(),
                "--param",
                "effect.0.a2=0.006:0.0072",
                "--samples",
                "1000000",
                "--quiet",
                "--out",
                csv.to_str().unwrap(),
            ])
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(1500));
        let killed = Command::new("kill")
            .args([signal, &child.id().to_string()])
            .status()
            .unwrap();
        assert!(killed.success());
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(130), "{signal}: {err}");
        let left: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .filter_map(|e| e.ok())
            .map(|e| e.file_name())
            .collect();
        assert!(left.is_empty(), "{signal}: left behind {left:?}");
    }
}

/// `bb check` prints the resolved scenario as TOML in the file's keys: it loads again to the
/// same scenario (a fixed point), names every default, and follows `--set`.
#[test]
fn test_check_prints_toml_that_loads_to_the_same_scenario() {
    let dir = tempfile::tempdir().unwrap();
    let entries = std::fs::read_dir(scenario("")).unwrap();
    let mut n = 0;
    for e in entries {
        let p = e.unwrap().path();
        if p.extension().and_then(|x| x.to_str()) != Some("toml") {
            continue;
        }
        let out = bb().arg("check").arg(&p).output().unwrap();
        assert!(
            out.status.success(),
            "{}: {}",
            p.display(),
            String::from_utf8_lossy(&out.stderr)
        );
        let first = String::from_utf8_lossy(&out.stdout).into_owned();
        assert!(
            !first.contains("{ m:") && !first.contains("Some("),
            "debug structs: {first}"
        );
        let copy = write(dir.path(), p.file_name().unwrap().to_str().unwrap(), &first);
        // Relative paths inside (reference.path) resolve against the scenario folder.
        for f in std::fs::read_dir(scenario("")).unwrap() {
            let f = f.unwrap().path();
            if f.extension().and_then(|x| x.to_str()) == Some("csv") {
                std::fs::copy(&f, dir.path().join(f.file_name().unwrap())).unwrap();
            }
        }
        let again = bb().arg("check").arg(&copy).output().unwrap();
        assert!(
            again.status.success(),
            "{}: {}",
            p.display(),
            String::from_utf8_lossy(&again.stderr)
        );
        assert_eq!(
            first,
            String::from_utf8_lossy(&again.stdout),
            "{}",
            p.display()
        );
        n += 1;
    }
    assert!(n >= 10);
    let out = bb()
        .args([
            "check",
            scenario("he2007_kd1_backlash.toml").to_str().unwrap(),
            "--set",
            "effect.0.a1=0.008",
        ])
        .output()
        .unwrap();
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(
        s.contains("a1 = 0.008") && s.contains("rtol = ") && s.contains("x_limit = 0.4"),
        "{s}"
    );
}

/// `--plot` writes a real PNG when the name ends in .png, SVG for .svg, and refuses other
/// extensions before running; with `--summary FILE` the summary is not printed.
#[test]
fn test_plots_png_or_svg_by_extension_and_summary_not_printed_twice() {
    let dir = tempfile::tempdir().unwrap();
    let sc = scenario("he2007_kd1_deadzone_square.toml");
    let (png, js) = (dir.path().join("run.png"), dir.path().join("s.json"));
    let out = bb()
        .args([
            "run",
            sc.to_str().unwrap(),
            "--set",
            "sim.t_end=40",
            "--plot",
            png.to_str().unwrap(),
            "--summary",
            js.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.stdout.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    assert!(bytes.len() > 20_000, "a blank image? {} bytes", bytes.len());
    let jpg = dir.path().join("run.jpg");
    let (code, err) = bb_stderr(&["run", sc.to_str().unwrap(), "--plot", jpg.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains(".svg or .png") && err.contains("run.jpg"),
        "{err}"
    );
    assert!(!jpg.exists());
    // The square-wave figure marks every half period S or O, as the summary says.
    let svg = dir.path().join("run.svg");
    let out = bb()
        .args([
            "run",
            sc.to_str().unwrap(),
            "--set",
            "sim.t_end=40",
            "--plot",
            svg.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let text = std::fs::read_to_string(&svg).unwrap();
    // The SVG holds each text on a line of its own.
    let marks: Vec<&str> = text
        .lines()
        .map(str::trim)
        .filter(|l| *l == "S" || *l == "O")
        .collect();
    let want: Vec<&str> = summary["segments"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| if s["outcome"] == "settled" { "S" } else { "O" })
        .collect();
    assert_eq!(marks, want);
    assert!(text.contains("x [m]") && text.contains("alpha [rad]"));
    let negative_zero = text
        .lines()
        .map(str::trim)
        .any(|l| l.starts_with("-0") && l.parse::<f64>() == Ok(0.0));
    assert!(!negative_zero, "a -0 tick label");
}

/// `bb predict --plot` draws the compare and residual figure: the three traces with their
/// fit % and the residual's correlations.
#[test]
fn test_predict_plot_is_the_compare_and_resid_figure() {
    let dir = tempfile::tempdir().unwrap();
    let data =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/synthetic/null");
    // A model: the manifest's declared plant with a small angle offset.
    let manifest: toml::Value =
        toml::from_str(&std::fs::read_to_string(data.join("fit.toml")).unwrap()).unwrap();
    let model = serde_json::json!({ "model": {
        "plant": serde_json::to_value(&manifest["plant"]).unwrap(),
        "effect": [{ "kind": "angle_offset", "alpha0": 0.001 }],
    }});
    let rep = write(dir.path(), "rep.json", &model.to_string());
    let svg = dir.path().join("pred.svg");
    let out = bb()
        .args([
            "predict",
            data.join("val.toml").to_str().unwrap(),
            "--model",
            rep.to_str().unwrap(),
            "--plot",
            svg.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let pred: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let text = std::fs::read_to_string(&svg).unwrap();
    let fb = pred["before"]["x"]["fit_percent"].as_f64().unwrap();
    assert!(
        text.contains(&format!("declared model: {fb:.1} %")),
        "fit % missing"
    );
    assert!(text.contains("measured") && text.contains("fitted model: "));
    assert!(
        text.contains("autocorrelation of the residual of x") && text.contains("cross-correlation")
    );
    assert!(text.contains("99 % band"));
}

/// The CLI under mutated scenarios (the mutations of the core's fuzz suite): exit codes in
/// {0, 1, 2}, no panic, and on failure no output left, temporary or final.
/// `BB_CLI_FUZZ_CASES` sets the count (default 300).
#[test]
fn test_fuzzed_scenarios_leave_no_output_on_failure() {
    use rand::{Rng, SeedableRng};
    let n: usize = std::env::var("BB_CLI_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(300);
    let mut bases: Vec<(String, toml::Value)> = std::fs::read_dir(scenario(""))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().and_then(|x| x.to_str()) == Some("toml"))
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                toml::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap(),
            )
        })
        .collect();
    bases.sort_by(|a, b| a.0.cmp(&b.0));
    let dir = tempfile::tempdir().unwrap();
    let (mut ok, mut failed) = (0, 0);
    for case in 0..n {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7 + case as u64);
        let (name, base) = &bases[case % bases.len()];
        let mut v = base.clone();
        let touched: Vec<String> = (0..rng.gen_range(1..=2))
            .map(|_| bb_core::test_models::fuzz::mutate(&mut rng, &mut v))
            .collect();
        // Each case small: budgets at most 2e5 (a mutated budget that is not a positive
        // integer is left for the validation to refuse).
        if let Some(toml::Value::Table(sim)) = v.get_mut("sim") {
            for k in ["max_steps", "max_points"] {
                match sim.get(k) {
                    None => {}
                    Some(toml::Value::Integer(n)) if *n > 0 => {}
                    Some(_) => continue,
                }
                let n = sim.get(k).and_then(|x| x.as_integer()).unwrap_or(200_000);
                sim.insert(k.into(), toml::Value::Integer(n.min(200_000)));
            }
        }
        let Ok(text) = toml::to_string(&v) else {
            continue;
        };
        let sc = write(dir.path(), "case.toml", &text);
        let outs = ["o.csv", "s.json", "p.png"].map(|f| dir.path().join(f));
        for o in &outs {
            let _ = std::fs::remove_file(o);
        }
        let out = bb()
            .arg("run")
            .arg(&sc)
            .args([
                "--out",
                outs[0].to_str().unwrap(),
                "--summary",
                outs[1].to_str().unwrap(),
                "--plot",
                outs[2].to_str().unwrap(),
            ])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        let code = out.status.code();
        assert!(
            matches!(code, Some(0..=2)),
            "case {case} ({name}, {touched:?}): exit {code:?}\n{err}"
        );
        assert!(
            !err.contains("panicked"),
            "case {case} ({name}, {touched:?}): {err}"
        );
        if code == Some(0) {
            ok += 1;
            assert!(
                outs.iter().all(|o| o.exists()),
                "case {case}: an output is missing"
            );
        } else {
            failed += 1;
            assert!(err.starts_with("error: "), "case {case}: {err}");
            for o in &outs {
                assert!(
                    !o.exists(),
                    "case {case} ({name}, {touched:?}) failed but left {}",
                    o.display()
                );
            }
        }
        let stray: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|f| !["case.toml", "o.csv", "s.json", "p.png"].contains(&f.as_str()))
            .collect();
        assert!(stray.is_empty(), "case {case}: left {stray:?}");
    }
    println!("{n} fuzzed `bb run` calls: {ok} ran, {failed} failed cleanly");
    assert!(ok > 0 && failed > 0);
}
