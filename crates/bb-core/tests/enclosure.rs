//! Rigorous enclosures of the guards that are not affine in the state: every value of the
//! guard on an interval of a step lies in its enclosure (every plant family, the frictions'
//! break-away forces with the band, the terms outside the catalogue, a lagged and saturated
//! input), they are tight enough to prove short intervals free of roots, and the event search
//! takes a visit between its interpolation nodes that the interpolation's error estimate
//! alone does not see.

use bb_core::integrate::{
    Dense, Dopri5, Enclosure, Guards, Integrator, OdeSystem, Real, State, StateOf, StepStats,
    StopReason, Workspace, NX_MAX,
};
use bb_core::rig::{BandMode, Friction, ModeSystem, Modes};
use bb_core::scenario::Scenario;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

mod common;

/// The He Zhen plant's keys (the shared linear rig's, without its `equations`).
fn he2007() -> String {
    common::HE_PLANT_LINEAR
        .replace("[plant]\n", "")
        .replace("equations = \"linear\"\n", "")
}

/// A scenario with `plant` (the `[plant]` table's keys) and `effects` (`[[effect]]` tables).
fn scenario(plant: &str, effects: &str) -> Scenario {
    let k = if plant.contains("beam_angle") {
        "[1.0, 1.0]"
    } else {
        "[1.0, 1.0, 1.0, 1.0]"
    };
    let text = format!(
        "[plant]\n{plant}\n{effects}\n[controller]\nkind = \"state_feedback\"\nsample_time = 0.05\nK = {k}\n[reference]\nkind = \"constant\"\nvalue = 0.0\n[sim]\nt_end = 1.0\n"
    );
    Scenario::from_toml_str(&text, "enclosure", None).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

/// The rigs: every plant family, with both frictions, a band, terms and the input effects.
fn rigs() -> Vec<(&'static str, Scenario)> {
    let frictions = "[[effect]]\nkind = \"coulomb_ball\"\nf = 0.01\n";
    let beam = "[[effect]]\nkind = \"coulomb_beam\"\ntc = 0.02\n";
    let bdz = "[[effect]]\nkind = \"backlash_deadzone\"\na1 = 0.01\na2 = 0.004\ndalpha = 0.001\ndalphadot = 0.01\n";
    let terms = "[[effect]]\nkind = \"force_terms\"\nx = 0.3\nxd_abs_xd = -0.5\nwave_sin = 0.02\nwave_cos = 0.01\nwavelength = 0.04\ntanh_xd = 0.003\ntheta3 = 2.0\nx_ad2 = 0.1\nbeam_ad_abs_ad = 0.01\nbeam_alpha = 0.05\n";
    let input = "[[effect]]\nkind = \"actuator_lag\"\ntau = 0.03\n[[effect]]\nkind = \"saturation\"\nlimit = 1.5\n";
    vec![
        (
            "he2007 nonlinear",
            scenario(
                &format!("{}equations = \"nonlinear\"\n", he2007()),
                &format!("{frictions}{beam}{bdz}{terms}"),
            ),
        ),
        (
            "he2007 linear, lag",
            scenario(
                &format!("{}equations = \"linear\"\n", he2007()),
                &format!("{frictions}{beam}{bdz}{terms}{input}"),
            ),
        ),
        (
            "hauser",
            scenario(
                "model = \"hauser\"\nL = 1.0\ng = 9.8\n",
                &format!("{frictions}{beam}{terms}"),
            ),
        ),
        (
            "yu2009",
            scenario(
                "model = \"yu2009\"\nequations = \"full\"\nm = 0.06\nM = 0.12\nL = 0.6\nd = 0.6\ng = 9.8\nk2 = 3.3\nJ_eq = 0.01176\nB_eq = 0.45823\n",
                &format!("{frictions}{beam}{bdz}"),
            ),
        ),
        (
            "beam_angle",
            scenario(
                "model = \"beam_angle\"\nm = 0.05\ng = 9.81\ninertia_ratio = 0.4\n",
                &format!("{frictions}{bdz}{input}"),
            ),
        ),
    ]
}

/// A random dense output (Dormand-Prince's or RK4's Hermite interpolant) around a state of
/// the rig's size.
fn dense(rng: &mut ChaCha8Rng, n: usize, h: f64) -> Dense {
    let scale = [0.2, 0.3, 0.05, 0.5, 1.0, 1.0];
    let mut r = [State::zeros(); 5];
    for (j, rj) in r.iter_mut().enumerate() {
        for k in 0..n {
            let s = scale[k] * if j == 0 { 1.0 } else { h * 10.0 / j as f64 };
            rj[k] = rng.gen_range(-s..s);
        }
    }
    if rng.gen_bool(0.5) {
        return Dense::Dopri { t0: 0.3, h, r };
    }
    // RK4's cubic Hermite interpolant from the same numbers.
    Dense::Hermite {
        t0: 0.3,
        h,
        y0: r[0],
        y1: r[0] + r[1],
        f0: r[2] / h,
        f1: r[3] / h,
    }
}

/// Every guard value on a random interval of a random step lies in the guard's enclosure,
/// for every rig, mode and guard that has one; and on short intervals the enclosures are
/// tight (their width within a small multiple of the spread of the sampled values plus the
/// second-order term), so they do prove intervals free of roots.
#[test]
fn test_guard_enclosures_contain_every_value_and_are_tight() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut checked = 0usize;
    let mut excluded = 0usize;
    for (name, sc) in rigs() {
        let rig = &sc.rig;
        let n = rig.nx();
        for case in 0..400 {
            let band = [
                BandMode::Hold,
                BandMode::ContactPlus,
                BandMode::ContactMinus,
                BandMode::Omega,
            ][case % 4];
            let fr = |k: usize| [Friction::Stuck, Friction::SlipPlus, Friction::SlipMinus][k % 3];
            let modes = Modes {
                band,
                memory: rng.gen_range(-0.02..0.02),
                beam: fr(case / 4),
                ball: fr(case / 12),
            };
            let modes = Modes {
                beam: if rig.effects.coulomb_beam.is_some() && n >= 4 {
                    modes.beam
                } else {
                    Friction::Absent
                },
                ..modes
            };
            let u = rng.gen_range(-2.0..2.0);
            let sys = ModeSystem::new(rig, modes, u);
            let h = 10f64.powi(rng.gen_range(-4..-1));
            let d = dense(&mut rng, n, h);
            let (a, b) = if case % 2 == 0 {
                (0.3, 0.3 + h)
            } else {
                let a = 0.3 + rng.gen_range(0.0..0.9) * h;
                (a, a + h * 10f64.powi(rng.gen_range(-6..-1)))
            };
            let xs = d.enclose(a, b, n);
            for i in 0..sys.nguards() {
                if !sys.encloses(i) {
                    continue;
                }
                let Some(g) = sys.guard_enclosure(i, &xs) else {
                    continue;
                };
                let (lo, hi) = g.range();
                let (mut vmin, mut vmax) = (f64::INFINITY, f64::NEG_INFINITY);
                let mut vals = [0.0; 41];
                for j in 0..=40 {
                    let t = a + (b - a) * j as f64 / 40.0;
                    let mut out: Guards = [0.0; 10];
                    sys.guards(t, &d.eval(t), &mut out);
                    let v = out[i];
                    assert!(
                        lo <= v && v <= hi,
                        "{name}, case {case}, guard {i} ({:?}): {v} at t = {t} outside [{lo}, {hi}]",
                        sys.kind(i)
                    );
                    vmin = vmin.min(v);
                    vmax = vmax.max(v);
                    vals[j] = v;
                }
                // Tight everywhere: the width is of the order of the values' spread and their
                // curvature over the interval (second differences, per unit of the scaled
                // time squared), not of the state's size (no cancellation of the
                // interpolant's basis functions).
                let curv = (1..40)
                    .map(|j| (vals[j + 1] - 2.0 * vals[j] + vals[j - 1]).abs() * 400.0)
                    .fold(0.0, f64::max);
                let scale = vmin.abs().max(vmax.abs()).max(1e-3);
                assert!(
                    hi - lo <= 20.0 * (vmax - vmin + curv) + 1e-12 * scale,
                    "{name}, case {case}, guard {i}: width {:e} for a spread {:e}, curvature {curv:e}",
                    hi - lo,
                    vmax - vmin
                );
                checked += 1;
                if g.excludes_zero() {
                    excluded += 1;
                }
                // Tight on short intervals: the width is the spread plus second-order terms.
                if (b - a) < 1e-6 * h {
                    let scale = vmin.abs().max(vmax.abs()).max(1e-3);
                    assert!(
                        hi - lo <= 4.0 * (vmax - vmin) + 1e-9 * scale,
                        "{name}, case {case}, guard {i}: width {} for a spread {}",
                        hi - lo,
                        vmax - vmin
                    );
                }
            }
        }
    }
    eprintln!("{checked} guard enclosures checked, {excluded} exclude zero");
    // Not vacuous: thousands of guard enclosures checked, most of them proving no root.
    assert!(checked > 2000, "{checked} enclosures checked");
    assert!(
        excluded * 2 > checked,
        "{excluded} of {checked} exclude zero"
    );
}

/// `x' = 1` with a guard that dips below zero only for `|x - x0| < w` (a visit 2 w long):
/// `g = 1 - 2 / (1 + ((x - x0) / w)^2)`. With `enclose` false it offers no enclosure, as a
/// guard the event search only interpolates.
struct Dip {
    x0: f64,
    w: f64,
    enclose: bool,
}

impl OdeSystem for Dip {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&self, _t: f64, _x: &State) -> State {
        let mut d = State::zeros();
        d[0] = 1.0;
        d
    }
    fn nguards(&self) -> usize {
        1
    }
    fn guards(&self, _t: f64, x: &State, out: &mut Guards) {
        out[0] = dip(x[0], self.x0, self.w);
    }
    fn direction(&self, _i: usize) -> i8 {
        -1
    }
    fn encloses(&self, _i: usize) -> bool {
        self.enclose
    }
    fn guard_enclosure(&self, _i: usize, x: &StateOf<Enclosure>) -> Option<Enclosure> {
        dip(x[0], self.x0, self.w).bounded()
    }
}

fn dip<T: Real>(x: T, x0: f64, w: f64) -> T {
    let d = (x - x0) / w;
    T::cst(1.0) - T::cst(2.0) / (d * d + 1.0)
}

fn first_event(sys: &Dip) -> Option<f64> {
    let integ = Dopri5 {
        h_max: 0.5,
        ..Dopri5::default()
    };
    let mut ws = Workspace::default();
    let mut stats = StepStats::default();
    let x = State::zeros();
    let seg = integ
        .advance(sys, 0.0, x, 2.0, &mut ws, &mut stats, &mut |_, _, _| {})
        .unwrap();
    matches!(seg.reason, StopReason::Guard { index: 0 }).then_some(seg.t)
}

/// A visit of 2e-4 s between the interpolation nodes of a 0.5 s step: the quartic through
/// the nodes stays near 1 and its error estimate near 0, so the interpolation alone misses
/// it (how every guard that is not affine was searched before); the enclosure finds it, at
/// its exact entry `x0 - w` (where g = 0), to 1e-9 s.
#[test]
fn test_a_visit_between_the_nodes_is_found_by_the_enclosure() {
    let mut found = 0;
    let mut missed_without = 0;
    for k in 0..20 {
        // Entries spread over the first step, away from the nodes.
        let x0 = 0.61 + 0.017 * k as f64;
        let w = 1e-4;
        let with = first_event(&Dip {
            x0,
            w,
            enclose: true,
        });
        let t = with.unwrap_or_else(|| panic!("x0 {x0}: the visit was missed"));
        assert!(
            (t - (x0 - w)).abs() < 1e-9,
            "x0 {x0}: event at {t}, entry {}",
            x0 - w
        );
        found += 1;
        if first_event(&Dip {
            x0,
            w,
            enclose: false,
        })
        .is_none_or(|t| (t - (x0 - w)).abs() > 1e-6)
        {
            missed_without += 1;
        }
    }
    eprintln!("{found} of 20 visits found with enclosures, {missed_without} missed without");
    assert_eq!(found, 20);
    // The interpolation alone misses most of them: the enclosure is what finds them.
    assert!(
        missed_without >= 10,
        "only {missed_without} of 20 missed without enclosures"
    );
    let _ = NX_MAX;
}

/// The domain guards of the continuous laws (Gordillo's ii_oscillator, Hauser's
/// approximate linearisation) are enclosed too: every value on a random interval of a
/// random step lies in the enclosure.
#[test]
fn test_law_domain_enclosures_contain_every_value() {
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let mut checked = 0;
    for file in [
        "gordillo2002_ii_approx.toml",
        "hauser1992_approx_tracking.toml",
    ] {
        let sc = common::load(file);
        let law = sc.controller.as_ref().and_then(|c| c.law()).unwrap();
        assert!(law.has_domain(), "{file}");
        for case in 0..2000 {
            let h = 10f64.powi(rng.gen_range(-4..-1));
            let d = dense(&mut rng, 4, h);
            let a = 0.3 + rng.gen_range(0.0..0.9) * h;
            let b = a + h * 10f64.powi(rng.gen_range(-6..-1));
            let g: Enclosure = law.domain(&d.enclose(a, b, 4));
            if g.is_unbounded() {
                continue;
            }
            let (lo, hi) = g.range();
            for j in 0..=20 {
                let t = a + (b - a) * j as f64 / 20.0;
                let v: f64 = law.domain(&d.eval(t));
                assert!(
                    lo <= v && v <= hi,
                    "{file}, case {case}: {v} outside [{lo}, {hi}]"
                );
            }
            checked += 1;
        }
    }
    assert!(checked > 3000, "{checked}");
}

/// Under a continuous law (its input not enclosed) the guards that do not read the input
/// are enclosed all the same: the ball's dry friction on Gordillo's ii_oscillator loop.
#[test]
fn test_ball_guards_under_a_continuous_law_are_enclosed() {
    use bb_core::controller::{reference_samples, LawDrive};
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let path = common::scenario_path("gordillo2002_ii_approx.toml");
    let text = std::fs::read_to_string(&path).unwrap()
        + "\n[[effect]]\nkind = \"coulomb_ball\"\nf = 0.05\n";
    let sc = Scenario::from_toml_str(&text, "law", path.parent()).unwrap();
    let law = sc.controller.as_ref().and_then(|c| c.law()).unwrap();
    let mut checked = 0;
    for case in 0..600 {
        let ball = [Friction::Stuck, Friction::SlipPlus, Friction::SlipMinus][case % 3];
        let modes = Modes {
            band: BandMode::Hold,
            memory: 0.0,
            beam: Friction::Absent,
            ball,
        };
        let drive = LawDrive {
            law,
            reference: &sc.reference,
            held: reference_samples(&sc.reference, 0.3),
        };
        let sys = ModeSystem::with_drive(&sc.rig, modes, drive);
        let h = 10f64.powi(rng.gen_range(-4..-1));
        let d = dense(&mut rng, 4, h);
        let a = 0.3 + rng.gen_range(0.0..0.9) * h;
        let b = a + h * 10f64.powi(rng.gen_range(-6..-1));
        let xs = d.enclose(a, b, 4);
        for i in 0..sys.nguards() {
            let is_ball = matches!(sys.kind(i), bb_core::rig::GuardKind::Ball(_));
            if is_ball {
                assert!(sys.encloses(i), "case {case}: ball guard {i} not enclosed");
            }
            let Some(g) = sys
                .encloses(i)
                .then(|| sys.guard_enclosure(i, &xs))
                .flatten()
            else {
                continue;
            };
            let (lo, hi) = g.range();
            for j in 0..=20 {
                let t = a + (b - a) * j as f64 / 20.0;
                let mut out: Guards = [0.0; 10];
                sys.guards(t, &d.eval(t), &mut out);
                assert!(
                    lo <= out[i] && out[i] <= hi,
                    "case {case}, guard {i} ({:?}): {} outside [{lo}, {hi}]",
                    sys.kind(i),
                    out[i]
                );
            }
            checked += 1;
        }
    }
    assert!(checked > 600, "{checked}");
}
