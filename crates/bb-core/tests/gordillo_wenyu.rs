//! Gordillo et al. 2002 (IDA-PBC, I&I) and Wen Yu 2009 (PD) against the papers' numbers and the
//! independent reference (`../shared/reference/REPORT.md` sections 2-3), plus Hauser's
//! approximate linearisation and the discrete LQR.

use bb_core::analysis::summarize;
use bb_core::controller::{c2d, dlqr};
use bb_core::controller::{IdaPbc, IiOscillator};
use bb_core::error::{Error, IntegrationError};
use bb_core::integrate::State;
use bb_core::scenario::Scenario;
use bb_core::sim::simulate;
use nalgebra::DMatrix;
use toml::Value;

mod common;
use common::{load, scenario_path, HE_PLANT_LINEAR};

fn scenario_text(name: &str) -> String {
    std::fs::read_to_string(scenario_path(name)).unwrap()
}

fn law_field(sc: &Scenario) -> serde_json::Value {
    let run = simulate(sc).unwrap();
    serde_json::to_value(summarize(sc, &run).law.unwrap()).unwrap()
}

fn set(sc: &Scenario, kv: &[(&str, Value)]) -> Scenario {
    sc.with_overrides(kv).unwrap()
}

#[test]
fn ida_pbc_hd0_and_bound_from_the_paper() {
    let c = IdaPbc {
        kp: 1.0,
        kv: 50.0,
        l: 10.0,
        g: 9.8,
    };
    for (file, paper) in [
        ("gordillo2002_idapbc_case1.toml", 0.1837),
        ("gordillo2002_idapbc_case2.toml", 0.0928),
    ] {
        let sc = load(file);
        let hd0 = c.hd(&sc.initial);
        println!("{file}: Hd(0) = {hd0:.6} (paper {paper})");
        assert!((hd0 - paper).abs() < 5e-5, "{file}: Hd(0) = {hd0}");
    }
    assert!((c.bound() - 0.1038).abs() < 5e-5, "bound {}", c.bound());
}

#[test]
fn ida_pbc_energy_identity_hd_dot_equals_minus_kv_dhd_dp2_squared() {
    // Along the closed loop (2.1) + (2.9) + (2.10), dHd/dt = -kv (dHd/dp2)^2 exactly: a check
    // of the implemented law against its own Lyapunov function at scattered states.
    let sc = load("gordillo2002_idapbc_case1.toml");
    let c = IdaPbc {
        kp: 1.0,
        kv: 50.0,
        l: 10.0,
        g: 9.8,
    };
    let rig = sc.rig;
    let modes = rig.initial_modes(&State::zeros(), 0.0);
    let mut worst: f64 = 0.0;
    for i in 0..20 {
        let f = i as f64;
        let mut x = State::zeros();
        x[0] = 3.0 * (0.7 * f).sin();
        x[1] = (1.3 * f).cos();
        x[2] = 0.5 * (2.1 * f + 0.4).sin();
        x[3] = 0.03 * (0.9 * f + 1.0).cos();
        let u = c.u(&x);
        let dx = rig.rhs(&modes, &x, u);
        let h = 1e-6;
        let hdot = (c.hd(&(x + h * dx)) - c.hd(&(x - h * dx))) / (2.0 * h);
        // dHd/dp2 at fixed (q1, q2, p1): p2 = D q2d, so perturb q2d by h / D.
        let d = 100.0 + x[0] * x[0];
        let mut xp = x;
        let mut xm = x;
        xp[3] += h / d;
        xm[3] -= h / d;
        let dhdp2 = (c.hd(&xp) - c.hd(&xm)) / (2.0 * h);
        let want = -50.0 * dhdp2 * dhdp2;
        // Normalised as in the reference: by |grad Hd| |f| (central differences in x).
        let mut grad: f64 = 0.0;
        for j in 0..4 {
            let mut xp = x;
            let mut xm = x;
            xp[j] += h;
            xm[j] -= h;
            grad += ((c.hd(&xp) - c.hd(&xm)) / (2.0 * h)).powi(2);
        }
        worst = worst.max((hdot - want).abs() / (grad.sqrt() * dx.norm()));
    }
    println!("largest relative violation of dHd/dt = -kv (dHd/dp2)^2: {worst:.2e}");
    assert!(worst < 1e-5, "{worst}");
}

#[test]
fn ida_pbc_case1_leaves_the_bar_case2_stays_and_hd_never_rises() {
    for (file, leaves) in [
        ("gordillo2002_idapbc_case1.toml", true),
        ("gordillo2002_idapbc_case2.toml", false),
    ] {
        let sc = load(file);
        let run = simulate(&sc).unwrap();
        let q1 = run.state("q1").unwrap();
        let qmax = q1.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let hd = run.signal("Hd").unwrap();
        let vd = run.signal("Vd").unwrap();
        assert_eq!(hd.len(), run.time.len());
        // Hd non-increasing at every logged sample, Vd <= Hd (Fig. 5-6).
        let tol = 1e-12;
        for k in 1..hd.len() {
            assert!(
                hd[k] <= hd[k - 1] + tol,
                "{file}: Hd rises at t = {}: {} -> {}",
                run.time[k],
                hd[k - 1],
                hd[k]
            );
            assert!(
                vd[k] <= hd[k] + tol,
                "{file}: Vd > Hd at t = {}",
                run.time[k]
            );
        }
        println!(
            "{file}: max |q1| = {qmax:.4}, Hd {:.5} -> {:.3e}",
            hd[0],
            hd[hd.len() - 1]
        );
        assert_eq!(qmax >= 10.0, leaves, "{file}: max |q1| = {qmax}");
        // Reference (SciPy DOP853): 10.2107 and 6.8249; both converge.
        let want = if leaves { 10.210684 } else { 6.824931 };
        assert!((qmax - want).abs() < 1e-4, "{file}: {qmax}");
        let last = run.final_state.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(last < 0.02, "{file}: not converged, {:?}", run.final_state);
        let law = serde_json::to_value(summarize(&sc, &run).law.unwrap()).unwrap();
        assert_eq!(law["leaves_bar"], leaves);
        assert_eq!(law["Hd0_below_bound"], !leaves);
        if leaves {
            let t = law["first_exit_time"].as_f64().unwrap();
            assert!((t - 2.38).abs() < 0.02, "first |q1| >= L at {t}");
        }
    }
}

#[test]
fn ida_pbc_sampled_law_is_close_to_the_continuous_one() {
    let sc = load("gordillo2002_idapbc_case2.toml");
    let cont = law_field(&sc);
    let sampled = law_field(&set(
        &sc,
        &[("controller.sample_time", Value::Float(0.001))],
    ));
    let (a, b) = (
        cont["max_abs_q1"].as_f64().unwrap(),
        sampled["max_abs_q1"].as_f64().unwrap(),
    );
    println!("max |q1|: continuous {a:.6}, sampled at 1 ms {b:.6}");
    assert!((a - b).abs() < 1e-2 && a != b);
}

#[test]
fn ii_oscillator_on_the_approximate_model_has_the_target_orbit() {
    let sc = load("gordillo2002_ii_approx.toml");
    let run = simulate(&sc).unwrap();
    let s = summarize(&sc, &run);
    let lc = s.limit_cycle.unwrap();
    let amp = 0.5 * lc.peak_to_peak;
    let period = lc.period_s.unwrap();
    println!("I&I (4.27): amplitude {amp:.6} (sqrt(mu) = 0.316228), period {period:.6} (2 pi)");
    assert!((amp - 0.1f64.sqrt()).abs() < 0.005 * 0.1f64.sqrt());
    assert!((period - std::f64::consts::TAU).abs() < 0.005 * std::f64::consts::TAU);
    // Much tighter than the issue's 0.5 %: the reference gets 0.3162278 and 6.2831853.
    assert!((amp - 0.316_227_8).abs() < 1e-5 && (period - std::f64::consts::TAU).abs() < 1e-5);
    // Off-manifold coordinates go to zero.
    let law = serde_json::to_value(s.law.unwrap()).unwrap();
    for z in law["z_final"].as_array().unwrap() {
        assert!(z.as_f64().unwrap().abs() < 1e-9, "{law}");
    }
    let w0 = law["asin_argument_t0"].as_f64().unwrap();
    assert!((w0 - 0.972).abs() < 1e-12, "{w0}");
}

/// The I&I law of Gordillo's section 4 with the paper's gains on (4.27): mu = 0.1,
/// ka = k1 = k2 = 1, L = g = 1.
fn paper_ii() -> IiOscillator {
    IiOscillator {
        mu: 0.1,
        ka: 1.0,
        k1: 1.0,
        k2: 1.0,
        omega_c: 1.0,
        l: 1.0,
        g: 1.0,
    }
}

#[test]
fn ii_manifold_coordinates_obey_their_designed_dynamics() {
    // On (4.27) with the law, z1' = z2 and z2' = -k1 z1 - k2 z2 (eqs. 4.30-4.31).
    let sc = load("gordillo2002_ii_approx.toml");
    let c = paper_ii();
    let modes = sc.rig.initial_modes(&State::zeros(), 0.0);
    let mut worst: f64 = 0.0;
    for i in 0..20 {
        let f = i as f64;
        let mut x = State::zeros();
        x[0] = 0.4 * (0.7 * f).sin();
        x[1] = 0.4 * (1.3 * f).cos();
        x[2] = 0.3 * (2.1 * f).sin();
        x[3] = (0.9 * f).cos();
        if c.asin_argument(&x).abs() > 0.9 {
            continue;
        }
        let dx = sc.rig.rhs(&modes, &x, c.u(&x));
        let h = 1e-6;
        let (z1p, z2p, _) = c.phi_v(&(x + h * dx));
        let (z1m, z2m, _) = c.phi_v(&(x - h * dx));
        let (z1, z2, _) = c.phi_v(&x);
        worst = worst
            .max(((z1p - z1m) / (2.0 * h) - z2).abs())
            .max(((z2p - z2m) / (2.0 * h) + z1 + z2).abs());
    }
    println!("largest violation of the z dynamics: {worst:.2e}");
    assert!(worst < 1e-6, "{worst}");
}

#[test]
fn ii_oscillator_on_the_full_model_stops_where_the_arcsin_leaves_its_domain() {
    let sc = set(
        &load("gordillo2002_ii_approx.toml"),
        &[("plant.equations", Value::String("full".into()))],
    );
    match simulate(&sc) {
        Err(Error::Integration(IntegrationError::ControllerDomain {
            t,
            controller,
            message,
        })) => {
            println!("{controller} at t = {t}: {message}");
            assert_eq!(controller, "ii_oscillator");
            // Reference: the argument reaches 1 at t = 0.1626 s.
            assert!((t - 0.1626).abs() < 1e-3, "{t}");
            assert!(message.contains("arcsin"));
        }
        other => panic!(
            "expected a domain error, got {:?}",
            other.map(|r| r.final_state)
        ),
    }
    // From a state on the manifold the full model keeps oscillating, on a smaller orbit
    // (reference: amplitude 0.28230, period 6.3472).
    let c = paper_ii();
    let x0 = c.on_manifold(0.5, 0.0).unwrap();
    let init: Vec<Value> = (0..4).map(|i| Value::Float(x0[i])).collect();
    let sc = set(&sc, &[("initial.state", Value::Array(init))]);
    let run = simulate(&sc).unwrap();
    let lc = summarize(&sc, &run).limit_cycle.unwrap();
    println!(
        "full model from the manifold: amplitude {:.5}, period {:.4}",
        0.5 * lc.peak_to_peak,
        lc.period_s.unwrap()
    );
    assert!((0.5 * lc.peak_to_peak - 0.28230).abs() < 1e-4);
    assert!((lc.period_s.unwrap() - 6.3472).abs() < 1e-3);
}

#[test]
fn wen_yu_plain_pd_leaves_an_offset_and_compensation_removes_it() {
    let base = load("yu2009_pd_parallel.toml");
    let err = |kv: &[(&str, Value)]| law_field(&set(&base, kv))["steady_error"].as_f64().unwrap();
    let plain = err(&[]);
    let fixed = err(&[
        ("controller.compensation", Value::String("fixed".into())),
        ("controller.pi_r", Value::Float(0.2)),
        ("controller.pi_cos", Value::Float(0.1)),
    ]);
    let gravity = err(&[("controller.compensation", Value::String("gravity".into()))]);
    let full = err(&[("controller.compensation", Value::String("full".into()))]);
    println!("steady error at r* = 0.3: plain {plain:.5}, printed pi {fixed:.6}, eq. 19 {gravity:.2e}, eq. 15 {full:.2e}");
    // Equilibrium of (11) with alpha = 0: k2 [2.2 (r - r*) + pi(r)] = m g r + M g L / 2.
    let (k2, g0, g1) = (1.0 / 0.3, 0.5 * 0.6 * 0.12 * 9.8, 0.06 * 9.8);
    let lin = |p0: f64, p1: f64| (k2 * 2.2 * 0.3 - k2 * p0 + g0) / (k2 * 2.2 + k2 * p1 - g1) - 0.3;
    assert!(
        (plain - 0.0785).abs() < 5e-4 && (plain - lin(0.0, 0.0)).abs() < 1e-6,
        "{plain}"
    );
    assert!(
        (fixed + 0.0006).abs() < 1e-4 && (fixed - lin(0.1, 0.2)).abs() < 1e-6,
        "{fixed}"
    );
    assert!(gravity.abs() < 1e-6);
    // Eq. 15 as printed adds + a2 rd to U, which cancels the ball loop's damping term - a2 rd
    // of the unified form (10): the loop no longer settles.
    let full_run = law_field(&set(
        &base,
        &[("controller.compensation", Value::String("full".into()))],
    ));
    println!("eq. 15: {full_run}");
    assert!(
        full.abs() > 0.01 && full_run["leaves_beam"] == true,
        "{full}"
    );
}

#[test]
fn wen_yu_simplified_model_and_the_printed_sign() {
    let base = set(
        &load("yu2009_pd_parallel.toml"),
        &[("plant.equations", Value::String("simplified".into()))],
    );
    let law = law_field(&base);
    println!("simplified (20): {law}");
    assert!(law["steady_error"].as_f64().unwrap().abs() < 1e-6);
    // Reference: overshoot 49 %, 2 % settling 10.1 s.
    assert!((law["overshoot"].as_f64().unwrap() - 0.488).abs() < 0.005);
    assert!((law["settling_time_2pct"].as_f64().unwrap() - 10.09).abs() < 0.05);
    // Slowest closed-loop pole Re = -0.375 (reference, reading I2).
    let poles = &base.controller_info.as_ref().unwrap().closed_loop_poles_s;
    assert!((poles[0].re + 0.3754).abs() < 1e-3, "{poles:?}");
    // The printed outer sign is positive feedback in the paper's coordinates.
    let printed = set(&base, &[("controller.outer_sign", Value::Integer(1))]);
    let p = &printed
        .controller_info
        .as_ref()
        .unwrap()
        .closed_loop_poles_s;
    assert!(p[0].re > 0.0, "{p:?}");
    // And the literal scaling (alpha = theta / 16 with the PD on alpha) is unstable for either sign.
    for sign in [1, -1] {
        let lit = set(
            &base,
            &[
                ("plant.d", Value::Float(0.6 / 16.0)),
                ("controller.outer_sign", Value::Integer(sign)),
            ],
        );
        let p = &lit.controller_info.as_ref().unwrap().closed_loop_poles_s;
        println!("literal reading, outer sign {sign}: slowest pole {}", p[0]);
        assert!(p[0].re > 0.0, "{p:?}");
    }
}

#[test]
fn hauser_approximate_linearisation_places_the_design_poles_and_tracks() {
    let sc = load("hauser1992_approx_tracking.toml");
    let info = sc.controller_info.as_ref().unwrap();
    for (p, want) in info
        .closed_loop_poles_s
        .iter()
        .zip([-1.0, -2.0, -3.0, -4.0])
    {
        assert!((p.re - want).abs() < 1e-6 && p.im.abs() < 1e-6, "{p}");
    }
    let law = law_field(&sc);
    let e = law["max_abs_error_second_half"].as_f64().unwrap();
    // A faster, larger sine excites the neglected centrifugal term: the error grows.
    let fast = law_field(&set(
        &sc,
        &[
            ("reference.amplitude", Value::Float(2.0)),
            ("reference.frequency_rad_s", Value::Float(1.5)),
        ],
    ));
    let ef = fast["max_abs_error_second_half"].as_f64().unwrap();
    println!("tracking error: 0.3 sin(0.5 t) {e:.2e} m, 2 sin(1.5 t) {ef:.2e} m");
    assert!(e < 1e-4 && ef > 100.0 * e, "{e} {ef}");
    // Driving the bar to vertical is outside the law's domain.
    let far = set(
        &sc,
        &[
            ("reference.amplitude", Value::Float(40.0)),
            ("reference.frequency_rad_s", Value::Float(2.0)),
        ],
    );
    match simulate(&far) {
        Err(Error::Integration(IntegrationError::ControllerDomain { controller, .. })) => {
            assert_eq!(controller, "hauser_approx")
        }
        other => panic!(
            "expected a domain error, got {:?}",
            other.map(|r| r.final_state)
        ),
    }
}

#[test]
fn dlqr_matches_the_scalar_closed_form_and_solves_the_riccati_equation() {
    // Scalar: P = q + a^2 P - a^2 b^2 P^2 / (r + b^2 P).
    let (a, b, q, r) = (1.2, 0.5, 2.0, 0.7);
    let (k, p) = dlqr(
        &DMatrix::from_element(1, 1, a),
        &DMatrix::from_element(1, 1, b),
        &DMatrix::from_element(1, 1, q),
        &DMatrix::from_element(1, 1, r),
    )
    .unwrap();
    // b^2 P^2 + (r - a^2 r - q b^2) P - q r = 0.
    let (qa, qb, qc) = (b * b, r - a * a * r - q * b * b, -q * r);
    let pc = (-qb + (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa);
    assert!((p[(0, 0)] - pc).abs() < 1e-10 * pc, "{} {pc}", p[(0, 0)]);
    assert!((k[0] - a * b * pc / (r + b * b * pc)).abs() < 1e-10);
    // The He Zhen plant: DARE residual and a stable loop.
    let text = HE_PLANT_LINEAR.to_string()
        + r#"
[controller]
kind = "lqr"
Q = [100.0, 1.0, 10.0, 0.1]
R = 0.01
sample_time = 0.05
[reference]
kind = "constant"
value = 0.1
[sim]
t_end = 20.0
"#;
    let sc = Scenario::from_toml_str(&text, "lqr", None).unwrap();
    let (am, bm) = sc.rig.plant.linear_model(1.0);
    let (ad, bd) = c2d(&am, &bm, 0.05);
    let qm = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![100.0, 1.0, 10.0, 0.1]));
    let rm = DMatrix::from_element(1, 1, 0.01);
    let (k, p) = dlqr(&ad, &bd, &qm, &rm).unwrap();
    let s = &rm + bd.transpose() * &p * &bd;
    let res = &qm + ad.transpose() * &p * &ad
        - ad.transpose() * &p * &bd * s.try_inverse().unwrap() * bd.transpose() * &p * &ad
        - &p;
    println!("LQR K = {k:?}, DARE residual {:.1e}", res.norm() / p.norm());
    assert!(res.norm() < 1e-9 * p.norm());
    let info = sc.controller_info.as_ref().unwrap();
    assert_eq!(info.k, k);
    assert!(info.closed_loop_poles_s.iter().all(|p| p.re < 0.0));
    let run = simulate(&sc).unwrap();
    // Error feedback leaves the linear offset K1 x_ref / (K1 - m g / b).
    let want = k[0] * 0.1 / (k[0] - 0.27 * 9.8 / 0.49);
    assert!(
        (run.final_state[0] - want).abs() < 1e-6,
        "{} {want}",
        run.final_state[0]
    );
}

#[test]
fn law_errors_name_the_field() {
    let he = scenario_text("he2007_kd1_backlash.toml");
    let cases: Vec<(String, &str)> = vec![
        (he.replace("kind = \"state_feedback\"\nsample_time = 0.05\nK = [25.0418, 26.9373, 56.1205, 6.1019]", "kind = \"ida_pbc\"\nkp = 1.0\nkv = 1.0"), "controller.kind"),
        (scenario_text("gordillo2002_idapbc_case1.toml").replace("log_dt = 0.02", ""), "sim.log_dt"),
        (scenario_text("gordillo2002_idapbc_case1.toml") + "[reference]\nkind = \"constant\"\nvalue = 1.0\n", "reference"),
        (scenario_text("gordillo2002_idapbc_case1.toml").replace("kv = 50.0", "kv = -1.0"), "controller.kv"),
        (scenario_text("yu2009_pd_parallel.toml").replace("J_eq = 0.01176", ""), "plant.k1"),
        (scenario_text("yu2009_pd_parallel.toml").replace("outer_sign = -1", "outer_sign = 2"), "controller.outer_sign"),
        (he.replace("[reference]", "[initial]\nmomenta = [0.0, 0.0, 0.0, 0.0]\n[reference]"), "initial.momenta"),
    ];
    for (text, field) in cases {
        let e = Scenario::from_toml_str(&text, "case", None)
            .unwrap_err()
            .to_string();
        println!("{e}");
        assert!(
            e.starts_with(field),
            "expected an error on {field}, got: {e}"
        );
    }
}
