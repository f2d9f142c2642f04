//! Exact grazing: the four minimal scenarios of the grazing study (a switch missed between
//! guard sub-samples, Omega entered and left at one instant, a guard within rounding of zero
//! at a step start, RK4 re-contact at release), each against its true switch times; and a
//! graze of a guard that is not affine in the state (a break-away on the nonlinear
//! equations) against a fine reference.

mod common;

use bb_core::scenario::Scenario;
use bb_core::sim::{simulate, EventRecord};

fn run(effects: &str, body: &str) -> Vec<EventRecord> {
    let text = format!("{}\n{effects}\n{body}\n", common::HE_PLANT_LINEAR);
    let sc =
        Scenario::from_toml_str(&text, "grazing", None).unwrap_or_else(|e| panic!("{e}\n{text}"));
    simulate(&sc).unwrap().events
}

fn times(ev: &[EventRecord], guard: &str) -> Vec<f64> {
    ev.iter()
        .filter(|e| e.guard == guard)
        .map(|e| e.t)
        .collect()
}

fn show(ev: &[EventRecord]) -> String {
    ev.iter()
        .map(|e| format!("{:.9} {} {}->{}", e.t, e.guard, e.from, e.to))
        .collect::<Vec<_>>()
        .join("\n")
}

/// Mechanism 1: the ball's beam overshoots the play's edge by a few 1e-9 rad for about
/// 1 ms, shorter than a quarter of the default dopri5's step: the contact must be made.
#[test]
fn test_graze_between_guard_subsamples_is_made() {
    let body = "[input]\nkind = \"constant\"\nvalue = -0.1\nsample_time = 0.05\n\
                [initial]\nstate = [0.0, 0.0, 0.0, 0.05]\n\
                [sim]\nt_end = 0.3\nrtol = 1e-8\natol = 1e-10\n";
    let ev = run(
        "[[effect]]\nkind = \"backlash\"\na1 = 3.576527035714286e-3\n",
        body,
    );
    let c = times(&ev, "band.contact_plus");
    assert_eq!(c.len(), 1, "events:\n{}", show(&ev));
    assert!((c[0] - 0.142918).abs() < 2e-6, "contact at {}", c[0]);
}

/// Mechanism 2: a crossing located exactly on Omega's boundary is an entry; the visit
/// 0.017167..0.028612 s must not be left at the instant it starts.
#[test]
fn test_omega_entry_on_the_boundary_is_kept() {
    let body = "[input]\nkind = \"constant\"\nvalue = 0.1\nsample_time = 0.05\n\
                [initial]\nstate = [0.0, 0.0, 0.004, -0.008]\n\
                [sim]\nt_end = 0.1\nrtol = 1e-8\natol = 1e-10\n";
    let ev = run(
        "[[effect]]\nkind = \"backlash_deadzone\"\na1 = 0.05\na2 = 0.006\ndalpha = 1e-4\ndalphadot = 0.002\n\
         [[effect]]\nkind = \"angle_offset\"\nalpha0 = -0.004\n",
        body,
    );
    let entry = times(&ev, "band.omega_entry");
    let exit = times(&ev, "band.omega_exit");
    assert_eq!(entry.len(), 1, "events:\n{}", show(&ev));
    assert_eq!(exit.len(), 1, "events:\n{}", show(&ev));
    assert!((entry[0] - 0.017167).abs() < 2e-6, "entry at {}", entry[0]);
    assert!((exit[0] - 0.028612).abs() < 2e-6, "exit at {}", exit[0]);
}

/// Mechanism 3: the contact is 1e-13 s after a sample instant (the guard within rounding of
/// zero at the step start): it is made then, not at the next sample.
#[test]
fn test_guard_within_rounding_at_a_step_start_is_not_dropped() {
    let body = "[input]\nkind = \"constant\"\nvalue = 0.0\nsample_time = 0.05\n\
                [initial]\nstate = [0.0, 0.0, 0.0, 0.1]\n\
                [sim]\nt_end = 0.3\nintegrator = \"rk4\"\ndt = 0.0005\n";
    let ev = run(
        "[[effect]]\nkind = \"backlash\"\na1 = 1.00000000000100009e-2\n",
        body,
    );
    let c = times(&ev, "band.contact_plus");
    assert_eq!(c.len(), 1, "events:\n{}", show(&ev));
    assert!((c[0] - 0.1).abs() < 1e-9, "contact at {}", c[0]);
}

/// Mechanism 4: at an RK4 release the event state must be consistent with the mode it
/// enters: the contact is not restored and held to the next sample.
#[test]
fn test_rk4_release_is_not_undone() {
    let body = "[controller]\nkind = \"state_feedback\"\nK = [37.5559, 50.8261, 97.2558, 6.6962]\nsample_time = 0.05\n\
                [reference]\nkind = \"square\"\namplitude = 0.03720516724753013\nperiod = 3.860768204346344\n\
                [initial]\nstate = [-0.10677024945288549, 0.056139136563323866, 0.0038126251923123813, -0.1930466515937378]\n\
                [sim]\nt_end = 0.2\nintegrator = \"rk4\"\ndt = 0.0005\n";
    let text = format!(
        "{}\n[[effect]]\nkind = \"backlash\"\na1 = 0.0018783465856763533\n{body}\n",
        common::HE_PLANT_LINEAR.replace("\"linear\"", "\"nonlinear\"")
    );
    let sc =
        Scenario::from_toml_str(&text, "grazing", None).unwrap_or_else(|e| panic!("{e}\n{text}"));
    let ev = simulate(&sc).unwrap().events;
    // After a release, no contact of the same edge at the same instant.
    for w in ev.windows(2) {
        if w[0].guard.starts_with("band.release") && w[1].guard.starts_with("band.contact") {
            assert!(
                w[1].t - w[0].t > 1e-9,
                "release at {} undone at {}:\n{}",
                w[0].t,
                w[1].t,
                show(&ev)
            );
        }
    }
    let held: Vec<&EventRecord> = ev
        .iter()
        .filter(|e| e.t > 0.136 && e.t < 0.15 && e.guard.starts_with("band.contact"))
        .collect();
    assert!(
        held.is_empty(),
        "contact restored after 0.136 s:\n{}",
        show(&ev)
    );
}

/// A guard that is not affine in the state (the break-away force on a stuck ball in the
/// nonlinear equations, m x alphadot^2 + m g sin(alpha)) reaching the static friction for
/// 0.34 ms at the beam's turning point: far shorter than the gaps between the four
/// sub-samples of a default dopri5 step that the search used to look at. The threshold is
/// set 1e-6 below (above) the force's peak, taken from a fine reference run that stays
/// stuck: the break-away must (must not) happen.
#[test]
fn test_nonlinear_break_away_graze_is_made() {
    let plant = common::HE_PLANT_LINEAR.replace("\"linear\"", "\"nonlinear\"");
    let run_f = |f: f64, sim: &str| {
        let text = format!(
            "{plant}\n[[effect]]\nkind = \"coulomb_ball\"\nf = {f:?}\n\
             [input]\nkind = \"constant\"\nvalue = -0.5\nsample_time = 0.05\n\
             [initial]\nstate = [0.05, 0.0, 0.01, 0.05]\n[sim]\nt_end = 0.15\n{sim}"
        );
        let sc = Scenario::from_toml_str(&text, "grazing", None)
            .unwrap_or_else(|e| panic!("{e}\n{text}"));
        simulate(&sc).unwrap()
    };
    let fine = run_f(
        100.0,
        "rtol = 1e-13\natol = 1e-15\nh_max = 0.001\nlog_dt = 0.00001\n",
    );
    let force: Vec<f64> = (0..fine.time.len())
        .map(|k| {
            let (x, a, ad) = (fine.states[0][k], fine.states[2][k], fine.states[3][k]);
            0.27 * x * ad * ad + 0.27 * 9.8 * a.sin()
        })
        .collect();
    let k = (1..force.len() - 1)
        .max_by(|a, b| force[*a].total_cmp(&force[*b]))
        .unwrap();
    let (a, b, c) = (force[k - 1], force[k], force[k + 1]);
    let peak = b + 0.125 * (c - a) * (c - a) / (2.0 * b - a - c);
    let t_peak = fine.time[k];
    assert!(t_peak > 0.05 && t_peak < 0.08, "peak at {t_peak}");
    for integ in ["", "integrator = \"rk4\"\ndt = 0.0005\n"] {
        let must = run_f(peak * (1.0 - 1e-6), integ);
        let brk = times(&must.events, "coulomb_ball.break_plus");
        assert_eq!(brk.len(), 1, "{integ}events:\n{}", show(&must.events));
        // Half the visit before the peak: sqrt(2 depth / |F''|) = 0.17 ms.
        assert!(
            (brk[0] - (t_peak - 1.7e-4)).abs() < 3e-5,
            "{integ}break-away at {}, peak at {t_peak}",
            brk[0]
        );
        let must_not = run_f(peak * (1.0 + 1e-6), integ);
        assert!(
            times(&must_not.events, "coulomb_ball.break_plus").is_empty(),
            "{integ}events:\n{}",
            show(&must_not.events)
        );
    }
}
