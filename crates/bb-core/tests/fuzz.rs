//! Fuzzing the entry points the CLI uses with mutated inputs (issue "Hostile input"): the
//! shipped scenarios and the shared manifests with their logs, each case mutated at one to
//! three places (a number scaled by 1e-300..1e300, zero, negative, NaN, infinite, the wrong
//! type, a key removed or misspelt, a list shortened or lengthened; a log's rows cut, cells
//! made non-numeric or non-finite, time stamps repeated). Every case goes through what the
//! command does: load, resolve, `bb check`'s resolved TOML (which must load again),
//! simulate and summarise, the describing function, the linearisation; a manifest through
//! the log's checks and the declared model's windowed prediction.
//!
//! Properties: no panic, no case longer than its budget (no hang), every failure an error
//! of a kind the CLI maps to exit 1 or 2. `BB_FUZZ_CASES` sets the number of scenario cases
//! (default 10,000, about a minute on 2 cores); the manifest cases are a tenth of it.
//! `BB_FUZZ_CASES=100000 cargo test --release --test fuzz -- --nocapture` is the long study
//! (or in slices: `BB_FUZZ_OFFSET`); `BB_FUZZ_SHOW=N` prints case N's scenario and every case
//! over 2 s, `BB_FUZZ_TRACE=1` every case as it starts (to find one that aborts).

use bb_core::error::Error;
use bb_core::test_models::fuzz::mutate;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use toml::Value;

/// Wall-clock budget of one case: a case over it is a hang.
const CASE_BUDGET: Duration = Duration::from_secs(60);

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn cases() -> usize {
    std::env::var("BB_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10_000)
}

thread_local! {
    /// Whether this thread is running a case (its panics are caught and counted).
    static IN_CASE: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// A panic hook that is quiet for the cases' caught panics and reports every other one
/// (an assertion of the tests themselves) as the default hook does. Installed once: the two
/// tests run in parallel and must not swap the process-wide hook under each other.
fn quiet_inside_cases() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let default = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !IN_CASE.with(|c| c.get()) {
                default(info);
            }
        }));
    });
}

/// Run one case with its panics caught (and not printed).
fn run_case<T>(f: impl FnOnce() -> T) -> std::thread::Result<T> {
    IN_CASE.with(|c| c.set(true));
    let r = catch_unwind(AssertUnwindSafe(f));
    IN_CASE.with(|c| c.set(false));
    r
}

/// `BB_FUZZ_OFFSET`: the first case's index (a long study runs in slices).
fn offset() -> usize {
    std::env::var("BB_FUZZ_OFFSET")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0)
}

#[derive(Default, Debug)]
struct Tally {
    ok: usize,
    exit1: usize,
    exit2: usize,
    panics: Vec<String>,
    slow: Vec<String>,
    slowest: Duration,
}

impl Tally {
    /// Count one case's outcome: ran, failed with exit 1 or 2, or panicked.
    fn record(&mut self, res: std::thread::Result<Result<(), Error>>, label: String, dt: Duration) {
        self.slowest = self.slowest.max(dt);
        if dt > CASE_BUDGET {
            self.slow.push(format!("{label}: {dt:?}"));
        }
        match res {
            Ok(Ok(())) => self.ok += 1,
            Ok(Err(e)) => match code(&e) {
                1 => self.exit1 += 1,
                _ => self.exit2 += 1,
            },
            Err(p) => {
                let msg = p
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                self.panics.push(format!("{label}: {msg}"));
            }
        }
    }
}

impl Tally {
    /// Print the counts and fail on any panic or case over its budget.
    fn report(&self, what: &str, elapsed: Duration) {
        println!(
            "{what} in {:.1} s: {} ran, {} exit 1, {} exit 2, {} panics, {} over {:?} (slowest {:?})",
            elapsed.as_secs_f64(),
            self.ok,
            self.exit1,
            self.exit2,
            self.panics.len(),
            self.slow.len(),
            CASE_BUDGET,
            self.slowest
        );
        assert!(
            self.panics.is_empty(),
            "{:#?}",
            &self.panics[..self.panics.len().min(5)]
        );
        assert!(self.slow.is_empty(), "{:?}", self.slow);
    }
}

fn code(e: &Error) -> u8 {
    // As `bb`'s `commands::exit_code`.
    match e {
        Error::Integration(_) | Error::Analysis(_) => 1,
        _ => 2,
    }
}

/// What `bb check`, `bb run` and (with `df`) `bb df` do with a scenario text.
fn run_scenario(text: &str, base: &Path, df: bool) -> Result<(), Error> {
    let sc = bb_core::scenario::Scenario::from_toml_str(text, "<fuzz>", Some(base))?;
    // `bb check`: the resolved scenario, which must load again.
    let again = sc.resolved_toml();
    if let Err(e) = bb_core::scenario::Scenario::from_toml_str(&again, "<resolved>", Some(base)) {
        panic!("the resolved TOML of a valid scenario does not load: {e}\n{again}");
    }
    let r = bb_core::sim::simulate(&sc)?;
    let _ = bb_core::analysis::summarize(&sc, &r);
    if df && sc.rig.effects.band.is_some() {
        // A deadzone's numerical describing function takes seconds: every 25th case.
        let _ = bb_core::describing_function::analyse(&sc);
    }
    let _ = bb_core::linear::linearize(&sc, &bb_core::linear::At::Equilibrium(None));
    Ok(())
}

fn scenario_bases() -> Vec<(String, Value)> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(root().join("scenarios")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().and_then(|x| x.to_str()) == Some("toml") {
            let v: Value = toml::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
            out.push((p.file_name().unwrap().to_string_lossy().into_owned(), v));
        }
    }
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out
}

/// Keep a case short and small: at most 2e5 steps and logged points. A case that mutates
/// the budgets themselves is validated with its own values first (`validate_budgets`), then
/// run within these.
fn with_case_budget(v: &mut Value) {
    if let Value::Table(t) = v {
        if let Some(Value::Table(sim)) = t.get_mut("sim") {
            for k in ["max_steps", "max_points"] {
                let small = match sim.get(k) {
                    Some(Value::Integer(n)) if (1..=200_000).contains(n) => *n,
                    Some(Value::Integer(n)) if *n > 200_000 => 200_000,
                    None => 200_000,
                    // Zero, negative, or the wrong type: left for the validation to refuse.
                    Some(_) => continue,
                };
                sim.insert(k.into(), Value::Integer(small));
            }
        }
    }
}

fn fuzz_scenarios(n: usize, threads: usize) -> Tally {
    let bases = scenario_bases();
    let base_dir = root().join("scenarios");
    let run_range = |lo: usize, hi: usize| -> Tally {
        let mut t = Tally::default();
        for case in lo + offset()..hi + offset() {
            let mut rng = ChaCha8Rng::seed_from_u64(0xB5 ^ (case as u64).wrapping_mul(0x9E37_79B9));
            let (name, base) = &bases[case % bases.len()];
            let mut v = base.clone();
            let k = rng.gen_range(1..=2);
            let touched: Vec<String> = (0..k).map(|_| mutate(&mut rng, &mut v)).collect();
            // The mutated budgets are validated as given (an absurd one must be refused)...
            if touched.iter().any(|p| p.starts_with("sim.max")) {
                if let Ok(text) = toml::to_string(&v) {
                    let r = run_case(|| {
                        bb_core::scenario::Scenario::from_toml_str(&text, "<fuzz>", Some(&base_dir))
                            .map(|_| ())
                    });
                    if r.is_err() {
                        t.record(
                            r,
                            format!("case {case} ({name}, {touched:?}), budgets"),
                            Duration::ZERO,
                        );
                        continue;
                    }
                }
            }
            // ... and the case runs within the fuzz's own.
            with_case_budget(&mut v);
            let Ok(text) = toml::to_string(&v) else {
                t.exit2 += 1;
                continue;
            };
            if std::env::var("BB_FUZZ_SHOW")
                .ok()
                .and_then(|s| s.parse::<usize>().ok())
                == Some(case)
            {
                eprintln!("case {case} ({name}, {touched:?}):\n{text}");
            }
            if std::env::var("BB_FUZZ_TRACE").is_ok() {
                eprintln!("case {case} starts ({name}, {touched:?})");
            }
            let t0 = Instant::now();
            let df = case % 25 == 0;
            let res = run_case(|| run_scenario(&text, &base_dir, df));
            let dt = t0.elapsed();
            if dt > Duration::from_secs(2) && std::env::var("BB_FUZZ_SHOW").is_ok() {
                eprintln!("slow case {case} ({name}, {touched:?}): {dt:?}");
            }
            t.record(res, format!("case {case} ({name}, {touched:?})"), dt);
        }
        t
    };
    let per = n.div_ceil(threads.max(1));
    let parts: Vec<Tally> = std::thread::scope(|s| {
        let hs: Vec<_> = (0..threads)
            .map(|i| {
                let f = &run_range;
                s.spawn(move || f((i * per).min(n), ((i + 1) * per).min(n)))
            })
            .collect();
        hs.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let mut all = Tally::default();
    for p in parts {
        all.ok += p.ok;
        all.exit1 += p.exit1;
        all.exit2 += p.exit2;
        all.panics.extend(p.panics);
        all.slow.extend(p.slow);
        all.slowest = all.slowest.max(p.slowest);
    }
    all
}

#[test]
fn fuzz_mutated_scenarios_never_panic_or_hang() {
    let n = cases();
    let t0 = Instant::now();
    quiet_inside_cases();
    let t = fuzz_scenarios(n, 2);
    t.report(&format!("{n} mutated scenarios"), t0.elapsed());
    // The mutations must exercise both sides.
    assert!(t.ok > n / 10 && t.exit2 > n / 10, "{t:?}");
}

/// A shared manifest with its log cut to 400 rows, as text and columns.
fn manifest_bases() -> Vec<(PathBuf, Value, Vec<String>, Vec<Vec<String>>)> {
    let data = root().join("../shared/data");
    let mut out = Vec::new();
    let mut dirs: Vec<PathBuf> = vec![data.join("daisy")];
    if let Ok(rd) = std::fs::read_dir(data.join("synthetic")) {
        let mut s: Vec<PathBuf> = rd.map(|e| e.unwrap().path()).collect();
        s.sort();
        dirs.extend(s);
    }
    for d in dirs {
        let m = d.join("fit.toml");
        let Ok(text) = std::fs::read_to_string(&m) else {
            continue;
        };
        let v: Value = toml::from_str(&text).unwrap();
        let file = v["data"]["file"].as_str().unwrap().to_string();
        let mut rdr = csv::Reader::from_path(d.join(file)).unwrap();
        let header: Vec<String> = rdr.headers().unwrap().iter().map(str::to_string).collect();
        let rows: Vec<Vec<String>> = rdr
            .records()
            .take(400)
            .map(|r| r.unwrap().iter().map(str::to_string).collect())
            .collect();
        out.push((m, v, header, rows));
    }
    out
}

fn mutate_log(
    rng: &mut ChaCha8Rng,
    header: &mut Vec<String>,
    rows: &mut Vec<Vec<String>>,
) -> String {
    match rng.gen_range(0..8) {
        0 => {
            let k = rng.gen_range(0..rows.len().max(1));
            rows.truncate(k);
            format!("rows cut to {k}")
        }
        1 if !rows.is_empty() => {
            let (i, j) = (rng.gen_range(0..rows.len()), rng.gen_range(0..header.len()));
            rows[i][j] = ["nan", "inf", "-inf", "abc", "", "1e999"][rng.gen_range(0..6)].into();
            format!("cell {i},{j} = {}", rows[i][j])
        }
        2 if rows.len() > 2 => {
            let i = rng.gen_range(1..rows.len());
            rows[i][0] = rows[i - 1][0].clone();
            format!("time stamp {i} repeated")
        }
        3 if rows.len() > 5 => {
            let i = rng.gen_range(1..rows.len() - 2);
            rows.drain(i..i + 2);
            format!("gap at row {i}")
        }
        4 => {
            let j = rng.gen_range(0..header.len());
            header[j] = format!("{}_", header[j]);
            format!("column {j} renamed")
        }
        5 if !rows.is_empty() => {
            let i = rng.gen_range(0..rows.len());
            rows[i].pop();
            format!("row {i} short")
        }
        6 => {
            rows.clear();
            "header only".into()
        }
        _ => {
            for r in rows.iter_mut() {
                if let Some(c) = r.last_mut() {
                    if let Ok(x) = c.parse::<f64>() {
                        *c = format!("{}", x * 1000.0);
                    }
                }
            }
            "last column times 1000".into()
        }
    }
}

#[test]
fn fuzz_mutated_manifests_and_logs_never_panic_or_hang() {
    let bases = manifest_bases();
    if bases.is_empty() {
        panic!(
            "the shared manifests are missing ({})",
            root().join("../shared/data").display()
        );
    }
    let n = (cases() / 10).max(50);
    let dir = std::env::temp_dir().join(format!("bb-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    quiet_inside_cases();
    let t0 = Instant::now();
    let mut t = Tally::default();
    let first = offset();
    for case in first..first + n {
        let mut rng = ChaCha8Rng::seed_from_u64(0x4D ^ (case as u64).wrapping_mul(0x9E37_79B9));
        let (m, base, h, r) = &bases[case % bases.len()];
        let (mut v, mut header, mut rows) = (base.clone(), h.clone(), r.clone());
        let what = if rng.gen() {
            mutate(&mut rng, &mut v)
        } else {
            mutate_log(&mut rng, &mut header, &mut rows)
        };
        // The log next to the manifest, named as the manifest says (if it still does).
        let csv_name = v
            .get("data")
            .and_then(|d| d.get("file"))
            .and_then(|f| f.as_str())
            .unwrap_or("log.csv")
            .replace(['/', '\\'], "_");
        let mut text = header.join(",") + "\n";
        for row in &rows {
            text.push_str(&row.join(","));
            text.push('\n');
        }
        let _ = std::fs::write(
            dir.join(if csv_name.is_empty() {
                "log.csv".into()
            } else {
                csv_name
            }),
            text,
        );
        let mtext = toml::to_string(&v).unwrap_or_default();
        let mpath = dir.join("fit.toml");
        if std::env::var("BB_FUZZ_TRACE").is_ok() {
            eprintln!("manifest case {case} starts ({}, {what})", m.display());
        }
        if std::env::var("BB_FUZZ_SHOW")
            .ok()
            .and_then(|s| s.parse::<usize>().ok())
            == Some(case)
        {
            eprintln!("manifest case {case}:\n{mtext}");
        }
        let t1 = Instant::now();
        let res = run_case(|| -> Result<(), Error> {
            let data = bb_core::measured::MeasuredData::from_manifest_text(&mtext, &mpath, None)?;
            let model = serde_json::json!({ "model": { "plant": serde_json::to_value(&data.file.plant).unwrap(), "effect": serde_json::to_value(&data.file.effect).unwrap() } });
            bb_core::fit::predict(&data, &model)?;
            Ok(())
        });
        let dt = t1.elapsed();
        t.record(res, format!("case {case} ({}, {what})", m.display()), dt);
    }
    let _ = std::fs::remove_dir_all(&dir);
    t.report(&format!("{n} mutated manifests and logs"), t0.elapsed());
    assert!(t.ok > 0 && t.exit2 > 0, "{t:?}");
}

/// Found by the 10^5 study (case 91316): a run of 1e-300 s with a square reference of
/// period 1e-300 s counted its half periods against an absolute slack of 1e-9 s, 2e291 of
/// them, until the allocation failed. It has two.
#[test]
fn test_tiny_run_with_a_tiny_period_has_its_two_half_periods() {
    let seg = bb_core::analysis::half_period_outcomes(&[0.0], &[0.0], 5e-301, 1e-300);
    assert_eq!(seg.len(), 2);
    let seg = bb_core::analysis::half_period_outcomes(&[0.0, 80.0], &[0.0, 0.0], 20.0, 80.0);
    assert_eq!(seg.len(), 4);
    let seg = bb_core::analysis::half_period_outcomes(&[0.0], &[0.0], 20.0, 80.0 - 5e-10);
    assert_eq!(seg.len(), 4, "1e-9 s of slack for a run's rounding");
}

/// Found by the 10^5 study (case 41386): a run of 1e-300 s logged every 5e-243 s pushed log
/// points up to t_end + 1e-9 s (an absolute slack), 2e233 of them, until the allocation
/// failed. The slack is now at most a thousandth of the log step: one point.
#[test]
fn test_tiny_run_with_a_tiny_log_step_logs_one_point() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios/gordillo2002_idapbc_edge.toml");
    let sc = bb_core::scenario::Scenario::load(&path)
        .unwrap()
        .with_overrides(&[
            ("sim.t_end", toml::Value::Float(1e-300)),
            ("sim.log_dt", toml::Value::Float(5e-243)),
        ])
        .unwrap();
    let r = bb_core::sim::simulate(&sc).unwrap();
    assert_eq!(r.time.len(), 1, "{:?}", &r.time[..r.time.len().min(3)]);
}

/// Found by the 10^5 study (manifest case 1827): `sensors.alpha_noise_std = 5e135` made a
/// window fit of the declared model run for minutes. A sensor's noise or quantum over
/// 1000 m or rad is refused, naming the field and the range.
#[test]
fn test_implausible_sensor_noise_is_refused() {
    let m = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/synthetic/null/fit.toml");
    let text = std::fs::read_to_string(&m).unwrap();
    let bad: String = text
        .lines()
        .map(|l| {
            if l.starts_with("alpha_noise_std") {
                "alpha_noise_std = 5e135".to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    assert!(bad.contains("5e135"));
    let err = bb_core::measured::MeasuredData::from_manifest_text(&bad, &m, None)
        .err()
        .expect("refused")
        .to_string();
    assert!(
        err.contains("sensors.alpha_noise_std") && err.contains("1000"),
        "{err}"
    );
}
