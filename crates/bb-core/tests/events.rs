//! Event location against closed-form event times.

use bb_core::integrate::{
    Dense, Dopri5, Integrator, IntegratorModel, Rk4, State, StepStats, StopReason, Workspace,
};
use bb_core::test_models::{BouncingBall, Relay};

fn noop(_: f64, _: f64, _: &Dense) {}

fn bounce_times(integ: IntegratorModel, n: usize) -> Vec<f64> {
    let sys = BouncingBall { g: 9.81 };
    let e = 0.8;
    let mut x = State::zeros();
    x[0] = 1.0;
    let mut t = 0.0;
    let mut ws = Workspace::default();
    let mut stats = StepStats::default();
    let mut out = Vec::new();
    while out.len() < n {
        let seg = integ
            .advance(&sys, t, x, 100.0, &mut ws, &mut stats, &mut noop)
            .unwrap();
        assert!(matches!(seg.reason, StopReason::Guard { index: 0 }));
        t = seg.t;
        x = seg.x;
        out.push(t);
        // Reset: bounce with restitution e from exactly the ground.
        x[0] = 0.0;
        x[1] = -e * x[1];
    }
    out
}

#[test]
fn test_dopri5_bouncing_ball_impact_times() {
    let exact = BouncingBall { g: 9.81 }.impact_times(1.0, 0.8, 8);
    let got = bounce_times(
        IntegratorModel::Dopri5(Dopri5 {
            rtol: 1e-10,
            atol: 1e-12,
            ..Dopri5::default()
        }),
        8,
    );
    for (g, e) in got.iter().zip(&exact) {
        assert!((g - e).abs() < 1e-9, "impact at {g} vs exact {e}");
    }
}

#[test]
fn test_rk4_bouncing_ball_impact_times() {
    // A quadratic trajectory is integrated exactly by RK4 and by its Hermite interpolant.
    let exact = BouncingBall { g: 9.81 }.impact_times(1.0, 0.8, 8);
    let got = bounce_times(IntegratorModel::Rk4(Rk4 { dt: 0.01 }), 8);
    for (g, e) in got.iter().zip(&exact) {
        assert!((g - e).abs() < 1e-9, "impact at {g} vs exact {e}");
    }
}

#[test]
fn test_dopri5_relay_oscillator_period() {
    let mut relay = Relay {
        b: 1.0,
        h: 0.3,
        s: 1.0,
    };
    let half = relay.half_period();
    let d = Dopri5 {
        rtol: 1e-12,
        atol: 1e-14,
        ..Dopri5::default()
    };
    let mut x = State::zeros();
    x[0] = -0.3;
    let mut t = 0.0;
    let mut ws = Workspace::default();
    let mut stats = StepStats::default();
    let mut switches = Vec::new();
    for _ in 0..10 {
        let seg = d
            .advance(&relay, t, x, 1e3, &mut ws, &mut stats, &mut noop)
            .unwrap();
        assert!(matches!(seg.reason, StopReason::Guard { .. }));
        t = seg.t;
        x = seg.x;
        switches.push(t);
        relay.s = -relay.s;
    }
    for (k, tk) in switches.iter().enumerate() {
        let exact = (k + 1) as f64 * half;
        assert!((tk - exact).abs() < 1e-9, "switch {k}: {tk} vs {exact}");
    }
}

/// Two guards crossing within one step are reported in time order.
struct TwoThresholds;
impl bb_core::integrate::OdeSystem for TwoThresholds {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&self, _t: f64, _x: &State) -> State {
        let mut d = State::zeros();
        d[0] = 1.0;
        d
    }
    fn nguards(&self) -> usize {
        2
    }
    fn guards(&self, _t: f64, x: &State, out: &mut bb_core::integrate::Guards) {
        out[0] = x[0] - 0.7; // later
        out[1] = x[0] - 0.3; // earlier
    }
    fn direction(&self, _i: usize) -> i8 {
        1
    }
}

#[test]
fn test_several_crossings_in_one_step_in_time_order() {
    for integ in [
        IntegratorModel::Rk4(Rk4 { dt: 10.0 }),
        IntegratorModel::Dopri5(Dopri5::default()),
    ] {
        let mut ws = Workspace::default();
        let mut stats = StepStats::default();
        let seg = integ
            .advance(
                &TwoThresholds,
                0.0,
                State::zeros(),
                1.0,
                &mut ws,
                &mut stats,
                &mut noop,
            )
            .unwrap();
        assert_eq!(seg.reason, StopReason::Guard { index: 1 });
        assert!((seg.t - 0.3).abs() < 1e-12, "{}", seg.t);
        let seg2 = integ
            .advance(
                &TwoThresholds,
                seg.t,
                seg.x,
                1.0,
                &mut ws,
                &mut stats,
                &mut noop,
            )
            .unwrap();
        assert_eq!(seg2.reason, StopReason::Guard { index: 0 });
        assert!((seg2.t - 0.7).abs() < 1e-12, "{}", seg2.t);
    }
}

/// A guard that goes out and back inside one large step (grazing) is still found.
struct Grazing;
impl bb_core::integrate::OdeSystem for Grazing {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&self, t: f64, _x: &State) -> State {
        let mut d = State::zeros();
        d[0] = (t * std::f64::consts::PI).cos() * std::f64::consts::PI;
        d
    }
    fn nguards(&self) -> usize {
        1
    }
    fn guards(&self, _t: f64, x: &State, out: &mut bb_core::integrate::Guards) {
        out[0] = x[0] - 0.7; // x = sin(pi t) exceeds 0.7 for t in (0.247, 0.753)
    }
    fn direction(&self, _i: usize) -> i8 {
        1
    }
}

#[test]
fn test_grazing_crossing_inside_one_step_is_located() {
    let mut ws = Workspace::default();
    let seg = Rk4 { dt: 1.0 }
        .advance(
            &Grazing,
            0.0,
            State::zeros(),
            1.0,
            &mut ws,
            &mut StepStats::default(),
            &mut noop,
        )
        .unwrap();
    assert!(matches!(seg.reason, StopReason::Guard { index: 0 }));
    let exact = 0.7f64.asin() / std::f64::consts::PI;
    // Located on the step's cubic interpolant: close to, not exactly, the true time.
    assert!((seg.t - exact).abs() < 0.1, "{} vs {exact}", seg.t);
}

/// A guard that is not affine and rests on zero for the whole run (a beam-angle plant's
/// beam rate under a held input) has nothing to find: the search must not subdivide it
/// (a first version of the validated subdivision did, down to its budget, and made a DaISy
/// fit 30 times slower). A second guard, sin(3 t) - 0.999 (not affine either), grazes
/// its threshold for 0.03 s at t = pi / 6 and must still be found there.
#[test]
fn test_guard_resting_on_zero_is_not_subdivided() {
    use bb_core::integrate::{Guards, OdeSystem};
    use std::cell::Cell;
    struct Resting {
        calls: Cell<usize>,
    }
    impl OdeSystem for Resting {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&self, _t: f64, _x: &State) -> State {
            let mut d = State::zeros();
            d[0] = 1.0;
            d
        }
        fn nguards(&self) -> usize {
            2
        }
        fn guards(&self, _t: f64, x: &State, out: &mut Guards) {
            self.calls.set(self.calls.get() + 1);
            out[0] = 0.0;
            out[1] = (3.0 * x[0]).sin() - 0.999;
        }
        fn direction(&self, _i: usize) -> i8 {
            1
        }
    }
    let sys = Resting {
        calls: Cell::new(0),
    };
    let integ = IntegratorModel::Dopri5(Dopri5 {
        h_max: 0.05,
        ..Dopri5::default()
    });
    let (mut ws, mut stats) = (Workspace::default(), StepStats::default());
    let seg = integ
        .advance(
            &sys,
            0.0,
            State::zeros(),
            1.0,
            &mut ws,
            &mut stats,
            &mut noop,
        )
        .unwrap();
    assert!(
        matches!(seg.reason, StopReason::Guard { index: 1 }),
        "{:?}",
        seg.reason
    );
    // sin(3 t) = 0.999 first at t = asin(0.999) / 3.
    assert!((seg.t - 0.999f64.asin() / 3.0).abs() < 1e-9, "at {}", seg.t);
    let per_step = sys.calls.get() as f64 / stats.steps as f64;
    assert!(per_step < 40.0, "{per_step} guard evaluations per step");
}

/// A harmonic oscillator whose one guard, rising, is `x - c` (affine, located exactly) or
/// `x^3 - c` (not affine, searched by subdivision).
struct Osc {
    c: f64,
    cubic: bool,
    h: bb_core::test_models::Harmonic,
}

impl Osc {
    /// Whether `integ` makes the graze, within one period, of the oscillation
    /// `x = cos(w t - phase)` (peak 1) against the threshold `c` of `x` or `x^3`.
    fn grazed(integ: &IntegratorModel, w: f64, phase: f64, c: f64, cubic: bool) -> bool {
        let sys = Osc {
            c,
            cubic,
            h: bb_core::test_models::Harmonic { w },
        };
        let mut x = State::zeros();
        x[0] = phase.cos();
        x[1] = w * phase.sin();
        let (mut ws, mut stats) = (Workspace::default(), StepStats::default());
        let period = 2.0 * std::f64::consts::PI / w;
        let seg = integ
            .advance(&sys, 0.0, x, period, &mut ws, &mut stats, &mut noop)
            .unwrap();
        matches!(seg.reason, StopReason::Guard { index: 0 })
    }
}

impl bb_core::integrate::OdeSystem for Osc {
    fn dim(&self) -> usize {
        self.h.dim()
    }
    fn rhs(&self, t: f64, x: &State) -> State {
        self.h.rhs(t, x)
    }
    fn nguards(&self) -> usize {
        1
    }
    fn guards(&self, _t: f64, x: &State, out: &mut bb_core::integrate::Guards) {
        out[0] = if self.cubic {
            x[0] * x[0] * x[0] - self.c
        } else {
            x[0] - self.c
        };
    }
    fn direction(&self, _i: usize) -> i8 {
        1
    }
    fn guard_affine(&self, _i: usize, parts: &mut [(State, f64); 4]) -> usize {
        if self.cubic {
            return 0;
        }
        let mut w = State::zeros();
        w[0] = 1.0;
        parts[0] = (w, -self.c);
        1
    }
}

/// A guard that is not affine, x^3 - c on a harmonic oscillator of unit amplitude (its
/// maximum 1 at every turning point), with c = 1 - d: the graze is made whenever d is at
/// least the tolerance, for rtol 1e-3 to 1e-8, random frequencies and phases (600 runs).
/// Shallower grazes are within the step's error: the search shortens the step where the
/// quartic's extremum comes within the guard's error (from the step's error vector) of zero,
/// and counts them here only for the record.
#[test]
fn test_nonaffine_graze_deeper_than_the_tolerance_is_made() {
    for rtol in [1e-3, 1e-5, 1e-8] {
        let mut missed = [0usize; 3];
        for k in 0..200 {
            let depth = [10.0, 3.0, 1.0][k % 3] * rtol;
            let w = 1.0 + 5.0 * (0.37 * (k as f64).sin()).abs();
            let phase = 0.3 + (k as f64 * 0.77).sin().abs();
            let integ = IntegratorModel::Dopri5(Dopri5 {
                rtol,
                atol: 1e-2 * rtol,
                ..Dopri5::default()
            });
            if !Osc::grazed(&integ, w, phase, 1.0 - depth, true) {
                missed[k % 3] += 1;
            }
        }
        assert_eq!(missed, [0, 0, 0], "rtol {rtol:e}: missed at 10, 3, 1 rtol");
    }
}

/// RK4 takes no step-size decisions, but its steps can still be too long to tell a graze
/// from a miss: the cubic Hermite interpolant between two accurate nodes is off by about
/// (w h)^4 / 384 at a peak. Each step's error is estimated from the embedded third-order
/// solution (no extra evaluation), and a step whose guard extremum comes within it of zero
/// is redone in shorter steps. On a harmonic oscillator (whose RK4 nodes lose (w h)^6 / 144
/// of the amplitude a step), every graze deeper than twice that loss up to the peak, by 0.1
/// to 1 times the interpolant's error, is made, for affine and cubic guards, at w h from 0.1
/// to 0.6.
#[test]
fn test_rk4_graze_between_its_nodes_is_made() {
    let dt = 0.1;
    for cubic in [false, true] {
        let mut missed = [0usize; 3];
        for k in 0..300 {
            let f = [1.0, 0.3, 0.1][k % 3];
            let w = 1.0 + 5.0 * (0.37 * (k as f64).sin()).abs();
            let phase = 0.3 + (k as f64 * 0.77).sin().abs();
            let wh = w * dt;
            let interp = wh.powi(4) / 384.0;
            let lost = phase / wh * wh.powi(6) / 144.0;
            let depth = (2.0 * lost + f * interp) * if cubic { 3.0 } else { 1.0 };
            let integ = IntegratorModel::Rk4(Rk4 { dt });
            if !Osc::grazed(&integ, w, phase, 1.0 - depth, cubic) {
                missed[k % 3] += 1;
            }
        }
        assert_eq!(
            missed,
            [0, 0, 0],
            "cubic {cubic}: missed at 1, 0.3, 0.1 times the interpolant's error"
        );
    }
}
