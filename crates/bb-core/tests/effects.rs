//! Every effect of the catalogue, simulated against a closed form or a physical invariant.

mod common;
use bb_core::scenario::Scenario;
use bb_core::sim::{simulate, SimResponse};

fn beam_angle_run(
    effects: &str,
    input: &str,
    t_end: f64,
    extra_plant: &str,
) -> (Scenario, SimResponse) {
    let text = format!(
        r#"
[plant]
model = "beam_angle"
g = 9.81
inertia_ratio = 0.4
{extra_plant}
{effects}
[input]
{input}
[sim]
t_end = {t_end}
rtol = 1e-11
atol = 1e-13
log_dt = 0.01
"#
    );
    let sc = Scenario::from_toml_str(&text, "effects-test", None)
        .unwrap_or_else(|e| panic!("{e}\n{text}"));
    let r = simulate(&sc).unwrap();
    (sc, r)
}

fn at(r: &SimResponse, name: &str, t: f64) -> f64 {
    let i = r
        .time
        .iter()
        .position(|&ti| (ti - t).abs() < 1e-9)
        .expect("log time");
    r.state(name).unwrap()[i]
}

#[test]
fn test_input_delay_exact_for_non_multiple_of_sample_time() {
    // u = 0.02 rad from t = 0.1 s; the plant sees it 0.0123 s later (not a multiple of Ts).
    let (_, r) = beam_angle_run(
        "[[effect]]\nkind = \"input_delay\"\ndelay = 0.0123\n",
        "kind = \"steps\"\ntimes = [0.1]\nvalues = [0.02]\nsample_time = 0.05",
        2.0,
        "",
    );
    let a = 9.81 * 0.02f64.sin() / 1.4;
    for t in [0.5, 1.0, 2.0] {
        let exact = 0.5 * a * (t - 0.1 - 0.0123f64).powi(2);
        let got = at(&r, "x", t);
        assert!((got - exact).abs() < 1e-10, "t = {t}: {got} vs {exact}");
    }
    // Nothing moves before the delayed switch.
    assert_eq!(at(&r, "x", 0.11), 0.0);
}

#[test]
fn test_actuator_lag_first_order_response() {
    let (_, r) = beam_angle_run(
        "[[effect]]\nkind = \"actuator_lag\"\ntau = 0.2\n",
        "kind = \"constant\"\nvalue = 0.01\nsample_time = 0.05",
        1.0,
        "",
    );
    for t in [0.1, 0.4, 1.0] {
        let exact = 0.01 * (1.0 - (-t / 0.2f64).exp());
        let got = at(&r, "u_lag", t);
        assert!((got - exact).abs() < 1e-12, "t = {t}: {got} vs {exact}");
    }
}

#[test]
fn test_short_actuator_lag_settles_and_stays_cheap() {
    // A lag of ts/500: after its decay the lag state equals the input exactly and the steps
    // grow again (an explicit integrator would otherwise keep steps of a few tau to the end
    // of every sample interval). The response is that of the input delayed by tau, to
    // second order in tau.
    let tau: f64 = 1e-4;
    let (_, r) = beam_angle_run(
        &format!("[[effect]]\nkind = \"actuator_lag\"\ntau = {tau}\n"),
        "kind = \"steps\"\ntimes = [0.1]\nvalues = [0.02]\nsample_time = 0.05",
        2.0,
        "",
    );
    // 40 sample intervals: a few dozen steps resolve the one decay, then a step or two per
    // interval (unsettled: about 150 per interval at this tolerance).
    assert!(r.stats.steps < 400, "{} steps", r.stats.steps);
    let a = 9.81 * 0.02f64.sin() / 1.4;
    for t in [0.5, 1.0, 2.0] {
        let shifted = 0.5 * a * (t - 0.1 - tau).powi(2);
        let got = at(&r, "x", t);
        assert!((got - shifted).abs() < 1e-8, "t = {t}: {got} vs {shifted}");
        assert_eq!(at(&r, "u_lag", t), 0.02, "t = {t}: the lag has settled");
    }
}

#[test]
fn test_saturation_clips_applied_input() {
    let (_, r) = beam_angle_run(
        "[[effect]]\nkind = \"saturation\"\nlimit = 0.01\n",
        "kind = \"constant\"\nvalue = 0.05\nsample_time = 0.05",
        1.0,
        "",
    );
    let a = 9.81 * 0.01f64.sin() / 1.4;
    assert!((at(&r, "x", 1.0) - 0.5 * a).abs() < 1e-11);
}

#[test]
fn test_angle_offset_tilts_the_track() {
    let (_, r) = beam_angle_run(
        "[[effect]]\nkind = \"angle_offset\"\nalpha0 = 0.003\n",
        "kind = \"constant\"\nvalue = 0.0\nsample_time = 0.05",
        1.0,
        "",
    );
    let a = 9.81 * 0.003f64.sin() / 1.4;
    assert!((at(&r, "x", 1.0) - 0.5 * a).abs() < 1e-11);
}

#[test]
fn test_rolling_inertia_scales_the_rotational_inertia() {
    let (_, r) = beam_angle_run(
        "[[effect]]\nkind = \"rolling_inertia\"\nratio = 2.0\n",
        "kind = \"constant\"\nvalue = 0.01\nsample_time = 0.05",
        1.0,
        "",
    );
    let a = 9.81 * 0.01f64.sin() / (1.0 + 0.4 * 2.0);
    assert!((at(&r, "x", 1.0) - 0.5 * a).abs() < 1e-11);
}

#[test]
fn test_viscous_ball_terminal_velocity() {
    // m (1 + ir) xdd = m g sin(u) - c xd: xd -> m g sin(u) / c with time constant m (1 + ir) / c.
    let (_, r) = beam_angle_run(
        "[[effect]]\nkind = \"viscous_ball\"\nc = 2.0\n",
        "kind = \"constant\"\nvalue = 0.01\nsample_time = 0.05",
        3.0,
        "m = 0.1\nx_limit = 10.0",
    );
    let (m, c, u) = (0.1, 2.0, 0.01f64);
    let vinf = m * 9.81 * u.sin() / c;
    let tc = m * 1.4 / c;
    for t in [0.05, 0.2, 3.0] {
        let exact = vinf * (1.0 - (-t / tc).exp());
        assert!((at(&r, "xd", t) - exact).abs() < 1e-10);
    }
}

#[test]
fn test_coulomb_ball_sticks_below_and_slides_above_threshold() {
    // Driving force m g sin(u) = 0.1 * 9.81 * sin(0.01) = 9.81e-3 N.
    let stick = beam_angle_run(
        "[[effect]]\nkind = \"coulomb_ball\"\nf = 0.012\n",
        "kind = \"constant\"\nvalue = 0.01\nsample_time = 0.05",
        1.0,
        "m = 0.1",
    )
    .1;
    assert!(
        stick.state("x").unwrap().iter().all(|&x| x == 0.0),
        "a stuck ball must not move"
    );
    let (_, slide) = beam_angle_run(
        "[[effect]]\nkind = \"coulomb_ball\"\nf = 0.005\n",
        "kind = \"constant\"\nvalue = 0.01\nsample_time = 0.05",
        1.0,
        "m = 0.1",
    );
    let a = (0.1 * 9.81 * 0.01f64.sin() - 0.005) / (0.1 * 1.4);
    assert!((at(&slide, "x", 1.0) - 0.5 * a).abs() < 1e-11);
    // Reversal: the input flips sign; the ball decelerates, stops (event) and slides back.
    let (_, rev) = beam_angle_run(
        "[[effect]]\nkind = \"coulomb_ball\"\nf = 0.005\n",
        "kind = \"steps\"\ntimes = [0.0, 0.5]\nvalues = [0.01, -0.03]\nsample_time = 0.05",
        2.0,
        "m = 0.1",
    );
    assert!(
        rev.events.iter().any(|e| e.guard == "coulomb_ball.stop"),
        "{:?}",
        rev.events
    );
    assert!(*rev.state("xd").unwrap().last().unwrap() < 0.0);
}

fn he_open_loop(effects: &str, input: &str, t_end: f64, initial: &str) -> SimResponse {
    let text = format!(
        "{}\n{effects}\n[input]\n{input}\n{initial}\n[sim]\nt_end = {t_end}\nrtol = 1e-11\natol = 1e-13\nlog_dt = 0.01\n",
        common::HE_PLANT_LINEAR
    );
    let sc =
        Scenario::from_toml_str(&text, "he-open", None).unwrap_or_else(|e| panic!("{e}\n{text}"));
    simulate(&sc).unwrap()
}

#[test]
fn test_viscous_beam_damps_the_beam_rate() {
    // Ball fixed at x = 0 at the start; with a constant torque b u the beam rate tends to
    // b u / bv on the time scale J / bv while x is still small.
    let r = he_open_loop(
        "[[effect]]\nkind = \"viscous_beam\"\nb = 5.0\n",
        "kind = \"constant\"\nvalue = 0.01\nsample_time = 0.05",
        0.1,
        "",
    );
    let (b, u, bv, j) = (0.49, 0.01, 5.0, 0.1402f64);
    let t = 0.1;
    let exact = b * u / bv * (1.0 - (-t * bv / j).exp());
    let got = at(&r, "ad", t);
    // The ball starts to roll (x ~ 1e-6 m by 0.1 s): its gravity torque m g x is below
    // 1e-3 of b u here.
    assert!((got - exact).abs() < 1e-3 * exact.abs(), "{got} vs {exact}");
}

#[test]
fn test_coulomb_beam_stick_slip() {
    // Torque b u = 0.49 * 0.1 = 0.049 N m against tc = 0.1: the beam stays stuck.
    let stuck = he_open_loop(
        "[[effect]]\nkind = \"coulomb_beam\"\ntc = 0.1\n",
        "kind = \"constant\"\nvalue = 0.1\nsample_time = 0.05",
        1.0,
        "",
    );
    assert!(stuck.state("alpha").unwrap().iter().all(|&a| a == 0.0));
    assert!(
        stuck.modes.iter().all(|&m| m & 4 != 0),
        "beam-stuck bit set throughout"
    );
    // Above the threshold it slides with add = (b u - tc) / J at first.
    let slide = he_open_loop(
        "[[effect]]\nkind = \"coulomb_beam\"\ntc = 0.02\n",
        "kind = \"constant\"\nvalue = 0.1\nsample_time = 0.05",
        0.2,
        "",
    );
    let add = (0.049 - 0.02) / 0.1402;
    let got = at(&slide, "alpha", 0.2);
    let exact = 0.5 * add * 0.04;
    assert!((got - exact).abs() < 1e-3 * exact, "{got} vs {exact}");
    // Torque removed: the beam decelerates at tc / J, stops (t = 0.1 + 0.342 / 3.566 s) and
    // sticks, since the gravity torque of the ball (~0.01 N m) is below tc; a reversed torque
    // above tc breaks it loose in the other direction at the next sample.
    let rev = he_open_loop(
        "[[effect]]\nkind = \"coulomb_beam\"\ntc = 0.5\n",
        "kind = \"steps\"\ntimes = [0.0, 0.1, 0.3]\nvalues = [2.0, 0.0, -2.0]\nsample_time = 0.05",
        0.4,
        "",
    );
    let stop = rev
        .events
        .iter()
        .find(|e| e.guard == "coulomb_beam.stop")
        .expect("stop event");
    let t_stop = 0.1 + (0.98 - 0.5) / 0.1402 * 0.1 / (0.5 / 0.1402);
    assert!(
        (stop.t - t_stop).abs() < 2e-3,
        "stop at {} vs {t_stop}",
        stop.t
    );
    assert!(stop.to & 4 != 0, "stuck after the stop");
    let a1 = at(&rev, "alpha", 0.22);
    let a2 = at(&rev, "alpha", 0.29);
    assert_eq!(a1, a2, "a stuck beam does not move");
    let brk = rev
        .events
        .iter()
        .find(|e| e.guard == "coulomb_beam.break" && e.t > stop.t)
        .expect("break event");
    assert!((brk.t - 0.3).abs() < 1e-9);
    assert!(*rev.state("ad").unwrap().last().unwrap() < 0.0);
}

/// A beam started a hair from rest (a window start of the fit: rate -2e-16 rad/s) under a
/// torque within the friction band sticks: the slip mode the sign of that rate picks is left
/// at once, not driven the wrong way by its own friction (the beam used to accelerate at
/// (b u + tc) / J in Slip- for the whole sample and reverse at the next one). The window
/// model's solver settings (rtol 1e-8, steps up to the sample time).
#[test]
fn test_coulomb_beam_started_a_hair_from_rest_sticks() {
    for v0 in [-2e-16, 2e-16, -5e-14] {
        let text = format!(
            "{}\n[[effect]]\nkind = \"coulomb_beam\"\ntc = 0.1\n[input]\nkind = \"constant\"\nvalue = 0.1\nsample_time = 0.05\n[initial]\nstate = [0.0, 0.0, 0.0, {v0:e}]\n[sim]\nt_end = 0.5\nrtol = 1e-8\natol = 1e-11\nh_max = 0.05\nlog_dt = 0.01\n",
            common::HE_PLANT_LINEAR
        );
        let sc = Scenario::from_toml_str(&text, "hair", None).unwrap();
        let r = simulate(&sc).unwrap();
        let alpha = r.state("alpha").unwrap();
        let worst = alpha.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        assert!(
            worst < 1e-12,
            "v0 = {v0:e}: the beam moved, |alpha| up to {worst:e}"
        );
        assert!(
            r.modes.last().unwrap() & 4 != 0,
            "v0 = {v0:e}: not stuck at the end"
        );
    }
}

/// The band's release and the beam's stop are the same zero of the beam rate. Closed loop,
/// dry beam friction with a play of 1e-7 rad (near neutral): the run ends (it used to chatter
/// between release and contact, the beam reversing without a stop, until the event budget
/// ran out at t = 31.5 s), and it stays within the play's reach of the run without the band.
#[test]
fn test_band_release_on_the_beam_stop_does_not_chatter() {
    let text = |band: &str| {
        format!(
            "{}\n[[effect]]\nkind = \"coulomb_beam\"\ntc = 0.02\n{band}\n[controller]\nkind = \"state_feedback\"\nsample_time = 0.05\nK = [9.0318, 6.1328, 20.0327, 3.5718]\nfeedforward = \"gravity\"\n[reference]\nkind = \"square\"\namplitude = 0.1\nperiod = 20.0\n[sim]\nt_end = 40.0\nrtol = 1e-10\natol = 1e-12\nlog_dt = 0.05\n",
            common::HE_PLANT_LINEAR
        )
    };
    let run = |band: &str| {
        let sc = Scenario::from_toml_str(&text(band), "stick-band", None).unwrap();
        simulate(&sc).unwrap_or_else(|e| panic!("{band}: {e}"))
    };
    let plain = run("");
    let banded = run("[[effect]]\nkind = \"backlash\"\na1 = 1e-7\n");
    let releases = banded
        .events
        .iter()
        .filter(|e| e.guard.starts_with("band.release"))
        .count();
    assert!(
        releases > 10 && banded.events.len() < 2000,
        "{releases} releases, {} events",
        banded.events.len()
    );
    let (xp, xb) = (plain.state("x").unwrap(), banded.state("x").unwrap());
    let worst = xp
        .iter()
        .zip(xb)
        .fold(0.0f64, |a, (p, b)| a.max((p - b).abs()));
    assert!(
        worst < 1e-3,
        "x differs by {worst:e} m with a play of 1e-7 rad"
    );
}

#[test]
fn test_sensors_scale_offset_and_quantum() {
    let text = format!(
        "{}\n[[effect]]\nkind = \"ball_sensor\"\noffset = 0.01\nscale = 1.1\n[[effect]]\nkind = \"angle_sensor\"\nscale = 0.9\n[input]\nkind = \"constant\"\nvalue = 0.0\nsample_time = 0.05\n[initial]\nstate = [0.05, 0.0, 0.001, 0.0]\n[sensors]\nx_quantum = 1e-3\n[sim]\nt_end = 0.2\n",
        common::HE_PLANT_LINEAR
    );
    let sc = Scenario::from_toml_str(&text, "sensors", None).unwrap();
    let r = simulate(&sc).unwrap();
    // At t = 0: x = 0.05 -> 1.1 * 0.05 + 0.01 = 0.065, quantised to 1e-3; alpha 0.9 * 0.001.
    assert!((r.measured[0][0] - 0.065).abs() < 1e-12);
    assert!((r.measured[1][0] - 0.0009).abs() < 1e-15);
    for v in &r.measured[0] {
        assert!(
            ((v / 1e-3) - (v / 1e-3).round()).abs() < 1e-9,
            "{v} not on the 1e-3 grid"
        );
    }
}

#[test]
fn test_sensor_noise_is_seeded() {
    let text = |seed: u64| {
        format!(
            "{}\n[input]\nkind = \"constant\"\nvalue = 0.0\nsample_time = 0.05\n[sensors]\nx_noise_std = 1e-4\nseed = {seed}\n[sim]\nt_end = 1.0\n",
            common::HE_PLANT_LINEAR
        )
    };
    let run = |s| {
        simulate(&Scenario::from_toml_str(&text(s), "noise", None).unwrap())
            .unwrap()
            .measured[0]
            .clone()
    };
    assert_eq!(run(1), run(1));
    assert_ne!(run(1), run(2));
    let v = run(3);
    let std = (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    assert!(std > 3e-5 && std < 3e-4, "{std}");
}

#[test]
fn test_linearize_folds_in_smooth_effects() {
    let text = format!(
        "{}\n[[effect]]\nkind = \"viscous_ball\"\nc = 0.2\n[[effect]]\nkind = \"actuator_lag\"\ntau = 0.05\n[input]\nkind = \"constant\"\nvalue = 0.0\nsample_time = 0.05\n[sim]\nt_end = 1.0\n",
        common::HE_PLANT_LINEAR
    );
    let sc = Scenario::from_toml_str(&text, "lin", None).unwrap();
    let (a, b, c, d) = sc.rig.linearize();
    assert_eq!((a.nrows(), b.nrows(), c.nrows(), d.ncols()), (5, 5, 2, 1));
    let mb = 0.27 + 4.32e-5 / 0.0004;
    assert!((a[(1, 1)] + 0.2 / mb).abs() < 1e-12);
    // The torque enters through the lag state.
    assert!((a[(3, 4)] - 0.49 / 0.1402).abs() < 1e-12 && b[(3, 0)] == 0.0);
    assert!((a[(4, 4)] + 20.0).abs() < 1e-12 && (b[(4, 0)] - 20.0).abs() < 1e-12);
}
