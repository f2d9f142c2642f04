//! The band as a hybrid element: play-operator invariants, mode sequences, energy.

mod common;
use bb_core::scenario::Scenario;
use bb_core::sim::simulate;
use proptest::prelude::*;

fn open_loop_backlash(
    a1: f64,
    times: &[f64],
    values: &[f64],
    integrator: &str,
) -> bb_core::sim::SimResponse {
    let fmt = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:e}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let integ = if integrator == "rk4" {
        "integrator = \"rk4\"\ndt = 0.001"
    } else {
        "integrator = \"dopri5\""
    };
    let text = format!(
        "{}x_limit = 1e6\n[[effect]]\nkind = \"backlash\"\na1 = {a1:e}\n[input]\nkind = \"steps\"\ntimes = [{}]\nvalues = [{}]\nsample_time = 0.05\n[sim]\nt_end = 3.0\n{integ}\nlog_dt = 0.002\n",
        common::HE_PLANT_LINEAR,
        fmt(times),
        fmt(values)
    );
    let sc = Scenario::from_toml_str(&text, "prop", None).unwrap();
    simulate(&sc).unwrap()
}

proptest! {
    #![proptest_config(common::proptest_config(48))]

    /// Whatever torque sequence drives the beam, theta stays within a1 of alpha, and it moves
    /// only while alpha pushes an edge of the band.
    #[test]
    fn prop_play_operator_keeps_theta_within_a1(
        a1 in 1e-4f64..0.02,
        torques in proptest::collection::vec(-0.2f64..0.2, 1..12),
        rk4 in any::<bool>(),
    ) {
        let times: Vec<f64> = (0..torques.len()).map(|i| i as f64 * 0.25).collect();
        let r = open_loop_backlash(a1, &times, &torques, if rk4 { "rk4" } else { "dopri5" });
        let alpha = r.state("alpha").unwrap();
        let ad = r.state("ad").unwrap();
        for i in 0..r.time.len() {
            let gap = (r.theta[i] - alpha[i]).abs();
            prop_assert!(gap <= a1 * (1.0 + 1e-9) + 1e-12, "t = {}: |theta - alpha| = {gap} > a1 = {a1}", r.time[i]);
            if i > 0 && r.theta[i] != r.theta[i - 1] {
                // theta moves only in the direction alpha moves.
                let dtheta = r.theta[i] - r.theta[i - 1];
                prop_assert!(dtheta * ad[i] >= 0.0 || dtheta * ad[i - 1] >= 0.0,
                    "theta moved against alpha at t = {}", r.time[i]);
            }
        }
    }
}

#[test]
fn test_mode_sequence_under_slow_oscillation() {
    // A slow sinusoidal beam angle (beam_angle plant, the angle smoothed by an actuator lag):
    // Hold -> Contact+ -> Hold -> Contact- -> Hold ..., never two contacts in a row.
    let text = r#"
[plant]
model = "beam_angle"
[[effect]]
kind = "actuator_lag"
tau = 0.1
[[effect]]
kind = "backlash"
a1 = 0.002
[input]
kind = "sine"
amplitude = 0.01
frequency_rad_s = 2.0
sample_time = 0.05
[sim]
t_end = 10.0
log_dt = 0.01
"#;
    let r = simulate(&Scenario::from_toml_str(text, "slow", None).unwrap()).unwrap();
    let seq: Vec<&str> = r
        .events
        .iter()
        .map(|e| e.guard)
        .filter(|g| g.starts_with("band."))
        .collect();
    // About 10 s * 2 rad/s / pi = 6.4 half-cycles, each with one contact and one release.
    assert!(seq.len() >= 10, "{seq:?}");
    for w in seq.windows(2) {
        let ok = matches!(
            (w[0], w[1]),
            ("band.contact_plus", "band.release_plus")
                | ("band.release_plus", "band.contact_minus")
                | ("band.contact_minus", "band.release_minus")
                | ("band.release_minus", "band.contact_plus")
        );
        assert!(ok, "unexpected transition {} -> {} in {seq:?}", w[0], w[1]);
    }
    let alpha = r.state("u_lag").unwrap();
    for i in 0..r.time.len() {
        assert!((r.theta[i] - alpha[i]).abs() <= 0.002 + 1e-12);
    }
}

#[test]
fn test_deadzone_entry_and_exit_are_located() {
    let sc = common::load("he2007_kd1_deadzone_square.toml");
    let r = simulate(&sc).unwrap();
    let entries: Vec<_> = r
        .events
        .iter()
        .filter(|e| e.guard == "band.omega_entry")
        .collect();
    assert!(!entries.is_empty());
    // At every located entry the state is strictly inside Omega; theta = dz(alpha).
    for e in &entries {
        assert_eq!(e.to & 3, 3);
    }
    let alpha = r.state("alpha").unwrap();
    let ad = r.state("ad").unwrap();
    for i in 0..r.time.len() {
        if r.modes[i] & 3 == 3 {
            assert!(ad[i].abs() <= 0.002 + 1e-9 && alpha[i].abs() <= 0.0066 + 1e-9);
            let dz = bb_core::rig::deadzone(alpha[i], 0.0065);
            assert!((r.theta[i] - dz).abs() < 1e-15);
        }
    }
}

#[test]
fn test_frictionless_nonlinear_plant_conserves_energy() {
    let text = r#"
[plant]
model = "he2007"
equations = "nonlinear"
m = 0.27
r = 0.02
Ib = 4.32e-5
Iw = 0.1402
g = 9.81
x_limit = 1000.0
[input]
kind = "constant"
value = 0.0
sample_time = 0.05
[initial]
state = [0.05, 0.0, -0.02, 0.0]
[sim]
t_end = 10.0
rtol = 1e-11
atol = 1e-14
log_dt = 0.01
"#;
    let sc = Scenario::from_toml_str(text, "energy", None).unwrap();
    let r = simulate(&sc).unwrap();
    let (m, rr, ib, j, g) = (0.27, 0.02, 4.32e-5, 0.1402 + 4.32e-5, 9.81);
    let mb = m + ib / (rr * rr);
    let energy = |i: usize| {
        let (x, xd, a, ad) = (
            r.states[0][i],
            r.states[1][i],
            r.states[2][i],
            r.states[3][i],
        );
        0.5 * mb * xd * xd + 0.5 * (m * x * x + j) * ad * ad - m * g * x * a.sin()
    };
    let e0 = energy(0);
    // Scale of the energy exchanged: the largest kinetic energy along the run.
    let mut scale: f64 = e0.abs();
    let mut worst: f64 = 0.0;
    for i in 0..r.time.len() {
        let (x, xd, ad) = (r.states[0][i], r.states[1][i], r.states[3][i]);
        scale = scale.max(0.5 * mb * xd * xd + 0.5 * (m * x * x + j) * ad * ad);
        worst = worst.max((energy(i) - e0).abs());
    }
    eprintln!(
        "energy drift {:.2e} relative to the energy exchanged {scale:.3e} J",
        worst / scale
    );
    assert!(
        scale > 1e-4,
        "the run must actually exchange energy (scale {scale})"
    );
    assert!(
        worst / scale < 1e-8,
        "energy drift {worst:e} relative to {scale:e}"
    );
}

#[test]
fn test_same_scenario_gives_identical_bits() {
    let sc = common::load("he2007_kd1_deadzone_square.toml");
    let a = simulate(&sc).unwrap();
    let b = simulate(&sc).unwrap();
    assert_eq!(a.time.len(), b.time.len());
    for (sa, sb) in a.states.iter().zip(&b.states) {
        assert!(sa.iter().zip(sb).all(|(x, y)| x.to_bits() == y.to_bits()));
    }
    assert_eq!(a.events, b.events);
    assert_eq!(a.stats, b.stats);
}

#[test]
fn test_event_chattering_is_an_error_naming_time_and_guard() {
    let sc = common::load("he2007_kd1_deadzone_square.toml")
        .with_overrides(&[("sim.max_events_per_sample", toml::Value::Integer(1))])
        .unwrap();
    let err = match simulate(&sc) {
        Ok(_) => panic!("expected an event-chattering error"),
        Err(e) => e.to_string(),
    };
    assert!(err.contains("more than 1 events"), "{err}");
    assert!(err.contains("t = ") && err.contains("band."), "{err}");
}
