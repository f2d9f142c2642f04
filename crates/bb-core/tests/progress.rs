//! Progress hooks of long computations: they see the work as it goes, can stop it, and
//! change none of its numbers.

mod common;

use bb_core::measured::MeasuredData;
use std::sync::Mutex;

#[test]
fn test_simulate_with_sees_every_sample_and_changes_nothing() {
    let sc = common::load("he2007_kd1_backlash.toml");
    let plain = bb_core::sim::simulate(&sc).unwrap();
    let mut seen = Vec::new();
    let hooked = bb_core::sim::simulate_with(&sc, &mut |t| {
        seen.push(t);
        true
    })
    .unwrap();
    assert_eq!(seen.len(), plain.sample_time.len());
    assert_eq!(seen, plain.sample_time);
    assert_eq!(hooked.time, plain.time);
    for (a, b) in hooked.states.iter().zip(&plain.states) {
        assert_eq!(a, b, "a progress hook changed the trajectory");
    }
    assert_eq!(hooked.final_state, plain.final_state);
}

#[test]
fn test_simulate_with_stops_when_asked() {
    let sc = common::load("he2007_kd1_backlash.toml");
    let ts = sc.sample_time;
    let mut calls = 0usize;
    let r = bb_core::sim::simulate_with(&sc, &mut |t| {
        calls += 1;
        t < 10.0 * ts - 1e-12
    });
    assert!(
        matches!(r, Err(bb_core::Error::Interrupted)),
        "expected Interrupted, got {:?}",
        r.map(|_| ())
    );
    assert_eq!(
        calls, 11,
        "the run stopped at the first sample the hook refused"
    );
}

#[test]
fn test_predict_with_progress_counts_both_models_windows() {
    let dir = common::shared_synthetic().join("viscous_ball");
    let data = MeasuredData::load(&dir.join("val.toml")).unwrap();
    let model = serde_json::json!({ "model": {
        "plant": serde_json::to_value(&data.file.plant).unwrap(),
        "effect": [{ "kind": "viscous_ball", "c": 0.1 }],
    }});
    let plain = bb_core::fit::predict(&data, &model).unwrap();
    let calls = Mutex::new(Vec::new());
    let (counted, _) = bb_core::fit::predict_with_progress(&data, &model, false, &|d, n| {
        calls.lock().unwrap().push((d, n));
    })
    .unwrap();
    assert_eq!(counted, plain, "progress changed the prediction");
    let mut calls = calls.into_inner().unwrap();
    let windows = data.window_starts(data.horizon_s).len();
    assert!(windows > 10);
    assert_eq!(calls.len(), 2 * windows);
    assert!(calls.iter().all(|&(_, n)| n == 2 * windows));
    calls.sort();
    let done: Vec<usize> = calls.iter().map(|c| c.0).collect();
    assert_eq!(done, (1..=2 * windows).collect::<Vec<_>>());
}
