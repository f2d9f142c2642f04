//! One play operator (He Zhen eqs. 6-9), three uses: the rig's hybrid guards and resets, the
//! sampled rules of the describing function's element (dense exact samples), and the fit's
//! band memory along a beam track (cubic Hermite sub-samples between samples 0.05 s apart).
//! Random smooth beam-angle histories (rests inside Omega, reversals, grazes of the band
//! edges) go through each; theta and the mode sequence must agree.

use bb_core::effects::{Band, BandMode, SampledPlay};
use bb_core::fit::predict::BeamTrack;
use bb_core::integrate::{OdeSystem, State};
use bb_core::rig::{ModeSystem, Modes, Rig};
use bb_core::scenario::Scenario;
use proptest::prelude::*;

mod common;

/// A beam-angle history and its rate: c + A sin(w t) + B sin(2 w t + phi).
#[derive(Debug, Clone, Copy)]
struct History {
    c: f64,
    a: f64,
    w: f64,
    b: f64,
    phi: f64,
}

impl History {
    fn at(&self, t: f64) -> (f64, f64) {
        let h = self;
        (
            h.c + h.a * (h.w * t).sin() + h.b * (2.0 * h.w * t + h.phi).sin(),
            h.a * h.w * (h.w * t).cos() + 2.0 * h.w * h.b * (2.0 * h.w * t + h.phi).cos(),
        )
    }
}

fn rig_with(band: Band) -> Rig {
    let text = format!(
        "{}\n[sim]\nt_end = 1.0\n[input]\nkind = \"constant\"\nvalue = 0.0\nsample_time = 0.05\n",
        common::HE_PLANT_LINEAR
    );
    let mut rig = Scenario::from_toml_str(&text, "play", None).unwrap().rig;
    rig.effects.band = Some(band);
    rig
}

fn state(h: &History, t: f64) -> State {
    let (a, ad) = h.at(t);
    let mut x = State::zeros();
    x[2] = a;
    x[3] = ad;
    x
}

/// The rig's hybrid band driven by the history: guards evaluated on it, crossings located
/// by bisection to 1e-13 s, then the rig's reset and its instantaneous transitions. Returns
/// (theta, mode) at every multiple of `dt`.
fn hybrid(rig: &Rig, h: &History, dt: f64, n: usize) -> Vec<(f64, BandMode)> {
    let mut x0 = state(h, 0.0);
    let mut modes: Modes = rig.initial_modes(&x0, 0.0);
    let mut sink = |_: &'static str, _: Modes, _: Modes| {};
    rig.refresh(&mut modes, &mut x0, 0.0, &mut sink);
    let mut out = vec![(rig.theta(&modes, &x0, 0.0), modes.band)];
    let mut t0 = 0.0;
    for k in 1..n {
        let t1 = k as f64 * dt;
        // Several events may fall inside one step.
        for _ in 0..20 {
            let sys = ModeSystem::new(rig, modes, 0.0);
            let ng = sys.nguards();
            let mut g0 = [0.0; 10];
            let mut g1 = [0.0; 10];
            let ta = t0 + 1e-12;
            sys.guards(ta, &state(h, ta), &mut g0);
            sys.guards(t1, &state(h, t1), &mut g1);
            let fires = |i: usize, a: f64, b: f64| match sys.direction(i) {
                1 => a < 0.0 && b >= 0.0,
                -1 => a > 0.0 && b <= 0.0,
                _ => (a < 0.0) != (b < 0.0),
            };
            let mut first: Option<(f64, usize)> = None;
            for i in 0..ng {
                if !fires(i, g0[i], g1[i]) {
                    continue;
                }
                let (mut lo, mut hi) = (ta, t1);
                let mut glo = g0[i];
                while hi - lo > 1e-13 {
                    let mid = 0.5 * (lo + hi);
                    let mut g = [0.0; 10];
                    sys.guards(mid, &state(h, mid), &mut g);
                    if fires(i, glo, g[i]) {
                        hi = mid;
                    } else {
                        lo = mid;
                        glo = g[i];
                    }
                }
                if first.is_none_or(|(t, _)| hi < t) {
                    first = Some((hi, i));
                }
            }
            let Some((te, i)) = first else { break };
            let mut xe = state(h, te);
            rig.on_guard(sys.kind(i), te, &mut modes, &mut xe, 0.0)
                .unwrap();
            rig.refresh(&mut modes, &mut xe, 0.0, &mut sink);
            t0 = te;
        }
        let mut x1 = state(h, t1);
        rig.refresh(&mut modes, &mut x1, 0.0, &mut sink);
        out.push((rig.theta(&modes, &x1, 0.0), modes.band));
        t0 = t1;
    }
    out
}

/// The mode a sampled play is in, read off its output.
fn sampled_mode(p: &SampledPlay, a1: f64, alpha: f64, ad: f64) -> BandMode {
    if p.inside() {
        BandMode::Omega
    } else if p.theta() == alpha - a1 && ad > 0.0 {
        BandMode::ContactPlus
    } else if p.theta() == alpha + a1 && ad < 0.0 {
        BandMode::ContactMinus
    } else {
        BandMode::Hold
    }
}

/// How closely the hybrid and the dense sampled theta must agree (rad). The sampled rules
/// see the history only every 1 ms, so they leave Omega up to one sample late and their theta
/// at the exit differs from the hybrid's by up to |alphadot| * 1 ms (about 2e-6 rad at the
/// exit rate dalphadot = 2e-3 rad/s, more when the rate grows fast).
const THETA_TOL: f64 = 1e-5;

/// Consecutive distinct modes, leaving out grazes: a contact that moves theta by less than
/// THETA_TOL. Where the two thetas differ by the sampled form's resolution, a later touch of
/// the edge pushes one of them by that difference and misses the other; such a touch cannot be
/// told apart at the resolution the thetas are compared at.
fn sequence(samples: &[(f64, BandMode)]) -> Vec<BandMode> {
    let mut runs: Vec<(BandMode, f64, f64)> = Vec::new();
    for &(th, m) in samples {
        match runs.last_mut() {
            Some(r) if r.0 == m => r.2 = th,
            _ => runs.push((m, th, th)),
        }
    }
    let mut v: Vec<BandMode> = Vec::new();
    for (i, (m, t0, t1)) in runs.iter().enumerate() {
        let graze = matches!(m, BandMode::ContactPlus | BandMode::ContactMinus)
            && (t1 - t0).abs() < THETA_TOL
            && i > 0;
        if !graze && v.last() != Some(m) {
            v.push(*m);
        }
    }
    v
}

fn check(band: Band, h: History) -> Result<(), TestCaseError> {
    let rig = rig_with(band);
    let (dt, t_end, ts) = (1e-3, 12.0, 0.05);
    let n = (t_end / dt) as usize + 1;
    let hyb = hybrid(&rig, &h, dt, n);
    // The describing function's sampled rules on exact dense samples.
    let (a0, _) = h.at(0.0);
    let mut play = SampledPlay::new(band, a0);
    let mut prev = h.at(0.0).1;
    let mut dense = Vec::with_capacity(n);
    for k in 0..n {
        let (a, ad) = h.at(k as f64 * dt);
        let th = play.step(
            a,
            ad,
            k > 0 && bb_core::effects::band::rate_reversed(prev, ad),
        );
        prev = ad;
        dense.push((th, sampled_mode(&play, band.a1(), a, ad)));
    }
    // The hybrid form starts theta centred in the play: compare from the first contact on,
    // where both forms forget their start.
    let start = hyb
        .iter()
        .position(|(_, m)| *m != BandMode::Hold)
        .unwrap_or(n);
    for k in start..n {
        prop_assert!(
            (hyb[k].0 - dense[k].0).abs() < THETA_TOL,
            "t = {}: theta hybrid {} sampled {} ({:?} / {:?})",
            k as f64 * dt,
            hyb[k].0,
            dense[k].0,
            hyb[k].1,
            dense[k].1
        );
    }
    let sh = sequence(&hyb[start..]);
    let sd = sequence(&dense[start..]);
    prop_assert_eq!(&sh, &sd, "mode sequences differ");
    // The fit's band memory along a beam track sampled every 0.05 s.
    let per = (ts / dt).round() as usize;
    let (alpha, ad): (Vec<f64>, Vec<f64>) = (0..=(t_end / ts) as usize)
        .map(|k| h.at(k as f64 * ts))
        .unzip();
    let track = BeamTrack {
        alpha,
        ad,
        ad_sigma: 0.0,
    };
    let mem = track.band_memory(band, ts);
    // Omega visits shorter than two sub-samples (6 ms) fall between the track's sub-samples.
    let short_visit = {
        let mut run = 0usize;
        let mut short = false;
        for (_, m) in &hyb[start..] {
            if *m == BandMode::Omega {
                run += 1;
            } else {
                if run > 0 && run < 7 {
                    short = true;
                }
                run = 0;
            }
        }
        short
    };
    if !short_visit {
        for (j, m) in mem.iter().enumerate() {
            let k = j * per;
            if k < start + per || k >= n {
                continue;
            }
            prop_assert!(
                (m - hyb[k].0).abs() < 5e-5,
                "t = {}: theta hybrid {} track {}",
                k as f64 * dt,
                hyb[k].0,
                m
            );
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(common::proptest_config(200))]

    #[test]
    fn prop_one_play_operator_backlash_deadzone(
        c in -0.004f64..0.004,
        a in 0.001f64..0.02,
        w in 0.3f64..3.0,
        b in 0.0f64..0.004,
        phi in 0.0f64..6.28,
        a1 in 0.001f64..0.01,
        a2 in 0.0f64..0.008,
    ) {
        let band = Band::BacklashDeadzone { a1, a2, dalpha: 1e-4, dalphadot: 2e-3 };
        check(band, History { c, a, w, b, phi })?;
    }

    #[test]
    fn prop_one_play_operator_backlash(
        c in -0.004f64..0.004,
        a in 0.001f64..0.02,
        w in 0.3f64..3.0,
        b in 0.0f64..0.004,
        phi in 0.0f64..6.28,
        a1 in 0.001f64..0.01,
    ) {
        check(Band::Backlash { a1 }, History { c, a, w, b, phi })?;
    }
}

/// A graze: the history turns exactly at the band's edge (alpha - memory = a1 at its maximum).
#[test]
fn test_graze_of_the_band_edge_agrees() {
    // alpha = 0.006 sin t: from the first contact on the play's upper edge is alpha - a1; a
    // later maximum of 0.006 touches memory + a1 without pushing it.
    let band = Band::Backlash { a1: 0.003 };
    check(
        band,
        History {
            c: 0.0,
            a: 0.006,
            w: 1.0,
            b: 0.0,
            phi: 0.0,
        },
    )
    .unwrap();
}
