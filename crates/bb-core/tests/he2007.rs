//! He Zhen et al. 2007: the paper's numbers, as reproduced in shared/reference.

mod common;
use bb_core::analysis::summarize;
use bb_core::sim::simulate;
use common::*;

const KD1_PAPER: [f64; 4] = [25.0418, 26.9373, 56.1205, 6.1019];
const KD2_PAPER: [f64; 4] = [37.5559, 50.8261, 97.2558, 6.6962];

#[test]
fn test_kd2_designed_from_paper_poles_matches_printed_gain() {
    let sc = load("he2007_kd2_backlash.toml");
    let k = &sc.controller_info.as_ref().unwrap().k;
    for i in 0..4 {
        assert!(
            rel(k[i], KD2_PAPER[i]) < 1e-4,
            "K[{i}] = {} vs paper {}",
            k[i],
            KD2_PAPER[i]
        );
    }
}

#[test]
fn test_kd1_from_poles_with_repeated_pole_matches_printed_gain() {
    let text = format!(
        "{HE_PLANT_LINEAR}\n[controller]\nkind = \"state_feedback\"\nsample_time = 0.05\npoles = [-1.0, -5.0, -15.0, -15.0]\n[sim]\nt_end = 1.0\n"
    );
    let sc = bb_core::scenario::Scenario::from_toml_str(&text, "kd1", None).unwrap();
    let info = sc.controller_info.unwrap();
    for i in 0..4 {
        assert!(
            rel(info.k[i], KD1_PAPER[i]) < 1e-4,
            "K[{i}] = {} vs paper {}",
            info.k[i],
            KD1_PAPER[i]
        );
    }
    // The designed closed loop has exactly the design poles.
    let mut re: Vec<f64> = info.closed_loop_poles_s.iter().map(|p| p.re).collect();
    re.sort_by(f64::total_cmp);
    for (got, want) in re.iter().zip([-15.0, -15.0, -5.0, -1.0]) {
        assert!((got - want).abs() < 1e-4 * 15.0, "pole {got} vs {want}");
    }
}

#[test]
fn test_kd1_printed_gain_closed_loop_poles() {
    // Reference: s = -1.0000, -5.0001, -14.885, -15.116 (the double pole splits by rounding).
    let sc = load("he2007_kd1_backlash.toml");
    let p = &sc.controller_info.as_ref().unwrap().closed_loop_poles_s;
    let re: Vec<f64> = p.iter().map(|c| c.re).collect();
    let want = [-1.0000, -5.0001, -14.885, -15.116];
    for (g, w) in re.iter().zip(want) {
        assert!((g - w).abs() < 2e-3, "{re:?}");
    }
}

#[test]
fn test_dopri5_kd1_backlash_limit_cycle() {
    let sc = load("he2007_kd1_backlash.toml");
    let r = simulate(&sc).unwrap();
    let lc = summarize(&sc, &r).limit_cycle.unwrap();
    assert!(lc.detected);
    let w = lc.frequency_rad_s.unwrap();
    // Reference (event-driven DOP853, rtol 1e-10): 0.9751 rad/s, 0.01716 rad; paper 0.97, 0.0171.
    assert!(rel(w, 0.975) < 0.01, "frequency {w}");
    assert!(
        rel(lc.peak_to_peak, 0.01716) < 0.01,
        "p-p {}",
        lc.peak_to_peak
    );
    assert!(
        rel(w, 0.9751) < 1e-3 && rel(lc.peak_to_peak, 0.01716) < 1e-3,
        "{lc:?}"
    );
    assert!(lc.cycles >= 10);
}

#[test]
fn test_rk4_kd1_backlash_agrees_with_dopri5() {
    let sc = load("he2007_kd1_backlash.toml");
    let lc_d = summarize(&sc, &simulate(&sc).unwrap()).limit_cycle.unwrap();
    let mut file = sc.file.clone();
    file.sim.integrator = Some("rk4".into());
    file.sim.dt = Some(0.0005);
    file.sim.rtol = None;
    file.sim.atol = None;
    let sc_rk = bb_core::scenario::Scenario::from_file(file, "rk4", None).unwrap();
    let lc_r = summarize(&sc_rk, &simulate(&sc_rk).unwrap())
        .limit_cycle
        .unwrap();
    let (wd, wr) = (lc_d.frequency_rad_s.unwrap(), lc_r.frequency_rad_s.unwrap());
    assert!(rel(wr, wd) < 0.005, "rk4 {wr} vs dopri5 {wd}");
    assert!(rel(lc_r.peak_to_peak, lc_d.peak_to_peak) < 0.005);
    assert!(rel(lc_r.period_s.unwrap(), lc_d.period_s.unwrap()) < 0.005);
}

#[test]
fn test_kd2_backlash_still_oscillates() {
    let sc = load("he2007_kd2_backlash.toml");
    let lc = summarize(&sc, &simulate(&sc).unwrap()).limit_cycle.unwrap();
    assert!(lc.detected);
    // Reference: 0.798 rad/s, 7.874 s, 0.01621 rad: the paper's claim does not hold here.
    assert!(rel(lc.frequency_rad_s.unwrap(), 0.798) < 0.005, "{lc:?}");
    assert!(rel(lc.peak_to_peak, 0.01621) < 0.01, "{lc:?}");
}

fn outcomes(a2: f64) -> Vec<&'static str> {
    let sc = load("he2007_kd1_deadzone_square.toml")
        .with_overrides(&[("effect.0.a2", toml::Value::Float(a2))])
        .unwrap();
    let s = summarize(&sc, &simulate(&sc).unwrap());
    s.segments.iter().map(|s| s.outcome).collect()
}

#[test]
fn test_deadzone_square_wave_capture_depends_on_a2() {
    // Second half period (+0.1 -> -0.1 m): oscillates for a2 = 0.0063, settles for 0.0070.
    let low = outcomes(0.0063);
    let high = outcomes(0.0070);
    assert_eq!(low.len(), 4);
    assert_eq!(low[1], "oscillating", "{low:?}");
    assert_eq!(high[1], "settled", "{high:?}");
    // The first step from rest is captured in both.
    assert_eq!(low[0], "settled");
    assert_eq!(high[0], "settled");
}

#[test]
fn test_paper_a2_reproduces_reference_patterns() {
    // Reference: K_d1, a2 = 0.0065 gives SOOO; K_d2 gives SSOS.
    let p1: Vec<_> = {
        let sc = load("he2007_kd1_deadzone_square.toml");
        summarize(&sc, &simulate(&sc).unwrap())
            .segments
            .iter()
            .map(|s| s.outcome)
            .collect()
    };
    assert_eq!(p1, ["settled", "oscillating", "oscillating", "oscillating"]);
    let p2: Vec<_> = {
        let sc = load("he2007_kd2_deadzone_square.toml");
        summarize(&sc, &simulate(&sc).unwrap())
            .segments
            .iter()
            .map(|s| s.outcome)
            .collect()
    };
    assert_eq!(p2, ["settled", "settled", "oscillating", "settled"]);
}

#[test]
fn test_reference_trace_kd1_backlash_at_samples() {
    // shared/reference/traces: states at the sample instants before u_k is applied.
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/reference/traces/he2007_Kd1_backlash_step0.1.csv");
    let Ok(text) = std::fs::read_to_string(&path) else {
        panic!("reference trace missing: {}", path.display());
    };
    let sc = load("he2007_kd1_backlash.toml");
    let r = simulate(&sc).unwrap();
    let alpha = r.state("alpha").unwrap();
    let mut checked = 0;
    let mut worst: f64 = 0.0;
    for line in text.lines().filter(|l| !l.starts_with('#')) {
        let v: Vec<f64> = line.split(',').map(|c| c.trim().parse().unwrap()).collect();
        let (t, a_ref) = (v[0], v[4]);
        if t > 30.0 {
            break;
        }
        // log_dt = 0.002 divides 0.05: sample k sits at log index 25 k.
        let i = (t / 0.002).round() as usize;
        assert!((r.time[i] - t).abs() < 1e-9);
        worst = worst.max((alpha[i] - a_ref).abs());
        checked += 1;
    }
    assert!(checked > 500);
    // Two event-driven solvers at rtol 1e-10 agree to well below the cycle's 0.0086 amplitude.
    assert!(worst < 1e-6, "max |alpha - reference| = {worst}");
}
