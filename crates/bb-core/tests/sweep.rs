//! Sweeps: determinism for any thread count, plans, and the a2 capture threshold.

mod common;
use bb_core::sweep::{sweep, threshold, Draw, Plan, SweepOptions, SweepParam, SweepRow};
use std::ops::ControlFlow;

fn collect(
    plan: Plan,
    params: &[SweepParam],
    threads: usize,
    chunk: usize,
    seed: u64,
) -> Vec<SweepRow> {
    let sc = common::load("he2007_kd1_deadzone_square.toml")
        .with_overrides(&[
            ("sim.t_end", toml::Value::Float(40.0)),
            ("sim.log_dt", toml::Value::Float(0.05)),
        ])
        .unwrap();
    let mut rows = Vec::new();
    sweep(
        &sc,
        params,
        plan,
        SweepOptions {
            seed,
            threads: Some(threads),
            chunk,
            range: None,
            keep_trajectories: false,
        },
        |r| {
            rows.extend_from_slice(r);
            Ok(())
        },
        |_, _| ControlFlow::Continue(()),
    )
    .unwrap();
    rows
}

fn a1a2() -> Vec<SweepParam> {
    vec![
        SweepParam {
            path: "effect.0.a2".into(),
            draw: Draw::Uniform {
                lo: 0.006,
                hi: 0.0072,
            },
        },
        SweepParam {
            path: "effect.0.a1".into(),
            draw: Draw::Uniform {
                lo: 0.0065,
                hi: 0.0075,
            },
        },
    ]
}

#[test]
fn test_sweep_identical_for_any_thread_count_and_chunking() {
    let a = collect(Plan::Random { samples: 24 }, &a1a2(), 1, 5, 7);
    let b = collect(Plan::Random { samples: 24 }, &a1a2(), 2, 24, 7);
    assert_eq!(a.len(), 24);
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.index, y.index);
        assert!(x
            .values
            .iter()
            .zip(&y.values)
            .all(|(p, q)| p.to_bits() == q.to_bits()));
        assert_eq!(x.segment_outcomes, y.segment_outcomes);
        assert_eq!(x.lc_peak_to_peak.to_bits(), y.lc_peak_to_peak.to_bits());
    }
    let c = collect(Plan::Random { samples: 24 }, &a1a2(), 2, 24, 8);
    assert_ne!(a[0].values, c[0].values, "another seed draws other values");
    for r in &a {
        assert!(
            (0.006..=0.0072).contains(&r.values[0]) && (0.0065..=0.0075).contains(&r.values[1])
        );
    }
}

#[test]
fn test_latin_hypercube_hits_every_stratum_once() {
    let rows = collect(Plan::LatinHypercube { samples: 10 }, &a1a2(), 2, 4, 3);
    for d in 0..2 {
        let (lo, hi) = if d == 0 {
            (0.006, 0.0072)
        } else {
            (0.0065, 0.0075)
        };
        let mut strata: Vec<usize> = rows
            .iter()
            .map(|r| ((r.values[d] - lo) / (hi - lo) * 10.0).floor() as usize)
            .collect();
        strata.sort();
        assert_eq!(strata, (0..10).collect::<Vec<_>>());
    }
}

#[test]
fn test_grid_plan_is_the_product() {
    let params = vec![
        SweepParam {
            path: "effect.0.a2".into(),
            draw: Draw::Values(vec![0.0063, 0.0070]),
        },
        SweepParam {
            path: "effect.0.a1".into(),
            draw: Draw::Values(vec![0.0068, 0.007, 0.0072]),
        },
    ];
    let rows = collect(Plan::Grid, &params, 2, 4, 0);
    assert_eq!(rows.len(), 6);
    assert_eq!(rows[0].values, vec![0.0063, 0.0068]);
    assert_eq!(rows[5].values, vec![0.0070, 0.0072]);
    // The second half period: oscillating at a2 = 0.0063, settled at 0.0070 (a1 = 0.007).
    assert_eq!(rows[1].segment_outcomes[1], 0);
    assert_eq!(rows[4].segment_outcomes[1], 1);
}

#[test]
fn test_a2_threshold_between_0063_and_0070() {
    let params = vec![SweepParam {
        path: "effect.0.a2".into(),
        draw: Draw::Uniform {
            lo: 0.006,
            hi: 0.0072,
        },
    }];
    let rows = collect(Plan::Random { samples: 120 }, &params, 2, 64, 1);
    let vals: Vec<f64> = rows.iter().map(|r| r.values[0]).collect();
    let outs: Vec<bool> = rows.iter().map(|r| r.segment_outcomes[1] == 1).collect();
    let (t, err, below_settled) = threshold(&vals, &outs).unwrap();
    assert!(!below_settled);
    assert_eq!(err, 0, "a clean switch");
    assert!(t > 0.0063 && t < 0.0070, "{t}");
    // The reference locates it near 0.00666; with every graze of Omega made it is 0.006643
    // (an rtol 1e-13, h_max 2e-5 run agrees: settled at 0.006644, oscillating at 0.006642).
    assert!((t - 0.00666).abs() < 5e-5, "{t}");
    assert!(t > 0.006630 && t < 0.006650, "{t}");
}

#[test]
fn test_bad_sweep_path_is_a_scenario_error() {
    let sc = common::load("he2007_kd1_deadzone_square.toml");
    let params = vec![SweepParam {
        path: "effect.3.a2".into(),
        draw: Draw::Uniform { lo: 0.0, hi: 1.0 },
    }];
    let r = sweep(
        &sc,
        &params,
        Plan::Random { samples: 2 },
        SweepOptions::default(),
        |_| Ok(()),
        |_, _| ControlFlow::Continue(()),
    );
    assert!(matches!(r, Err(bb_core::Error::Scenario(_))));
}

/// Over 1000 random (a1, a2) samples, the outcome of the capture decision at the default
/// tolerance (rtol 1e-8) agrees with a tight-tolerance reference (rtol 1e-12) on at least 999.
#[test]
fn test_sweep_outcomes_agree_with_tight_tolerance_reference() {
    let base = common::load("he2007_kd1_deadzone_square.toml")
        .with_overrides(&[
            ("sim.t_end", toml::Value::Float(40.0)),
            ("sim.log_dt", toml::Value::Float(0.05)),
        ])
        .unwrap();
    let params = a1a2();
    let run = |rtol: f64, atol: f64| {
        let sc = base
            .with_overrides(&[
                ("sim.rtol", toml::Value::Float(rtol)),
                ("sim.atol", toml::Value::Float(atol)),
            ])
            .unwrap();
        let mut rows = Vec::new();
        sweep(
            &sc,
            &params,
            Plan::Random { samples: 1000 },
            SweepOptions {
                seed: 5,
                ..SweepOptions::default()
            },
            |r| {
                rows.extend_from_slice(r);
                Ok(())
            },
            |_, _| ControlFlow::Continue(()),
        )
        .unwrap();
        rows
    };
    let fast = run(1e-8, 1e-10);
    let tight = run(1e-12, 1e-14);
    let agree = fast
        .iter()
        .zip(&tight)
        .filter(|(a, b)| a.segment_outcomes == b.segment_outcomes)
        .count();
    let captured = tight.iter().filter(|r| r.segment_outcomes[1] == 1).count();
    eprintln!(
        "agreement {agree} of 1000; second half period settled in {captured} of 1000 (tight)"
    );
    assert!(agree >= 999, "{agree}");
    assert!(
        captured > 50 && captured < 950,
        "both outcomes must occur: {captured}"
    );
}
