//! Integrators against closed-form solutions.

use bb_core::integrate::{Dense, Dopri5, Integrator, Rk4, State, StepStats, Workspace};
use bb_core::test_models::{Decay, Harmonic};

fn noop(_: f64, _: f64, _: &Dense) {}

fn harmonic_error_rk4(dt: f64) -> f64 {
    let sys = Harmonic { w: 2.0 };
    let mut x0 = State::zeros();
    x0[0] = 1.0;
    let seg = Rk4 { dt }
        .advance(
            &sys,
            0.0,
            x0,
            5.0,
            &mut Workspace::default(),
            &mut StepStats::default(),
            &mut noop,
        )
        .unwrap();
    (seg.x[0] - (2.0f64 * 5.0).cos())
        .abs()
        .max((seg.x[1] + 2.0 * (2.0f64 * 5.0).sin()).abs())
}

#[test]
fn test_rk4_harmonic_fourth_order_convergence() {
    let e1 = harmonic_error_rk4(0.02);
    let e2 = harmonic_error_rk4(0.01);
    let e3 = harmonic_error_rk4(0.005);
    let r1 = e1 / e2;
    let r2 = e2 / e3;
    eprintln!("RK4 error ratios per halving: {r1:.2}, {r2:.2}");
    assert!(
        (14.0..18.5).contains(&r1),
        "error ratio {r1} ({e1:e} -> {e2:e})"
    );
    assert!(
        (14.0..18.5).contains(&r2),
        "error ratio {r2} ({e2:e} -> {e3:e})"
    );
}

#[test]
fn test_dopri5_harmonic_against_closed_form() {
    let sys = Harmonic { w: 3.0 };
    let mut x0 = State::zeros();
    x0[0] = 1.0;
    for (rtol, tol) in [(1e-6, 1e-4), (1e-9, 1e-7), (1e-12, 1e-10)] {
        let d = Dopri5 {
            rtol,
            atol: rtol * 1e-2,
            ..Dopri5::default()
        };
        let mut stats = StepStats::default();
        let mut max_dense_err: f64 = 0.0;
        let mut obs = |ta: f64, tb: f64, dense: &Dense| {
            for j in 0..4 {
                let t = ta + (tb - ta) * j as f64 / 4.0;
                max_dense_err = max_dense_err.max((dense.eval(t)[0] - (3.0 * t).cos()).abs());
            }
        };
        let seg = d
            .advance(
                &sys,
                0.0,
                x0,
                10.0,
                &mut Workspace::default(),
                &mut stats,
                &mut obs,
            )
            .unwrap();
        let err = (seg.x[0] - 30.0f64.cos()).abs();
        assert!(err < tol, "rtol {rtol}: end error {err:e}");
        assert!(
            max_dense_err < 10.0 * tol,
            "rtol {rtol}: dense error {max_dense_err:e}"
        );
        assert!(stats.steps > 0 && stats.rhs_evals >= 6 * stats.steps);
    }
}

#[test]
fn test_dopri5_decay_against_closed_form() {
    let sys = Decay { k: 0.7 };
    let mut x0 = State::zeros();
    x0[0] = 2.0;
    let d = Dopri5 {
        rtol: 1e-10,
        atol: 1e-14,
        ..Dopri5::default()
    };
    let seg = d
        .advance(
            &sys,
            0.0,
            x0,
            20.0,
            &mut Workspace::default(),
            &mut StepStats::default(),
            &mut noop,
        )
        .unwrap();
    let exact = 2.0 * (-0.7f64 * 20.0).exp();
    assert!(
        ((seg.x[0] - exact) / exact).abs() < 1e-8,
        "{} vs {exact}",
        seg.x[0]
    );
}

#[test]
fn test_dopri5_stops_exactly_at_t1_and_reuses_step() {
    let sys = Harmonic { w: 1.0 };
    let mut x0 = State::zeros();
    x0[0] = 1.0;
    let d = Dopri5::default();
    let mut ws = Workspace::default();
    let mut stats = StepStats::default();
    let mut t = 0.0;
    let mut x = x0;
    for k in 1..=100 {
        let t1 = k as f64 * 0.05;
        let seg = d
            .advance(&sys, t, x, t1, &mut ws, &mut stats, &mut noop)
            .unwrap();
        assert_eq!(seg.t, t1);
        t = seg.t;
        x = seg.x;
    }
    assert!((x[0] - 5.0f64.cos()).abs() < 1e-6);
    assert!(ws.h.is_some());
}
