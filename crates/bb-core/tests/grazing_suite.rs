//! The grazing suite: randomised runs of the He Zhen rig (linear equations, K_d1, K_d2 or
//! open loop, random references and initial states) that stay in one band mode, rebuilt
//! exactly between samples (the mode's affine dynamics under the held input, by the matrix
//! exponential), with one band parameter set so that a guard just reaches its threshold by
//! a margin of 1e-9..1e-4 of its scale (the switch must happen) or just misses it (it must
//! not). The engine's first band event is compared with the exact first crossing.
//!
//! Families: the play's edge touched at a turning point of the beam angle; Omega entered
//! through its angle bound at a turning point (smooth); Omega entered through its rate bound
//! (at a minimum of |rate|, inside a sample interval or at a sample instant's corner); an
//! edge crossed 1e-13..1e-7 s before or after a sample instant; the ball's and the beam's
//! dry friction sliding to a velocity minimum that just reaches zero (a stop) or just misses;
//! the ball at a turning point of |x| at the beam's end (`x_limit`, a terminal event); an
//! edge crossed 1e-13..1e-7 s from a delayed input switch (`input_delay`); Omega entered at
//! its corner (the angle and the rate bound reached at one instant, each by a margin); a
//! stuck beam whose torque rises to a maximum at its friction torque (break-away); the same
//! for a stuck ball (its force m g alpha); a stuck ball on the nonlinear equations, whose
//! force m x alphadot^2 + m g sin(alpha) is not affine in the state (its truth a fine
//! reference run, see [`nonlinear_break_case`]); two grazes at one instant (the play's edge and
//! Omega's angle bound at one turning point of the beam angle).
//!
//! A switch is on time within 1e-9 s of the exact one, or within the time the exact guard
//! stays within 10 (rtol scale + atol) of its threshold around it (a graze's crossing time is
//! ill-conditioned); deep grazes are those deeper than that band. Every case is also run
//! with a fine reference (dopri5 at rtol 1e-13, atol 1e-15, h_max 1 ms), and the engine's
//! first switch compared with the reference's in the same way. `BB_GRAZE_CASES`
//! (default 1000) cases per integrator (the default dopri5, rtol 1e-8 atol
//! 1e-10, and RK4 at dt 0.5 ms), spread over the families; `BB_GRAZE_SHOW=1` prints every
//! miss. The 10^4 study: `BB_GRAZE_CASES=10000 cargo test --release -p bb-core --test
//! grazing_suite -- --nocapture`.

mod common;

use bb_core::controller::law::reference_samples;
use bb_core::controller::Measurement;
use bb_core::integrate::State;
use bb_core::rig::{BandMode, Friction, Modes};
use bb_core::scenario::Scenario;
use bb_core::sim::simulate;
use nalgebra::{SMatrix, SVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;

type M5 = SMatrix<f64, 5, 5>;
type V5 = SVector<f64, 5>;

/// A run in the Hold mode with theta held at `memory`, exact between samples.
struct Exact {
    ts: f64,
    t_end: f64,
    /// Start of each segment of constant input (s): the sample instants, or the delayed
    /// switches.
    starts: Vec<f64>,
    /// State at each segment's start (augmented with 1).
    z: Vec<V5>,
    /// Augmented generator of each segment.
    m: Vec<M5>,
    /// The held input of each segment.
    u: Vec<f64>,
}

impl Exact {
    fn new(sc: &Scenario, memory: f64) -> Exact {
        Exact::in_modes(
            sc,
            Modes {
                band: BandMode::Hold,
                memory,
                beam: Friction::Absent,
                ball: Friction::Absent,
            },
        )
    }

    /// The run in `modes` throughout.
    fn in_modes(sc: &Scenario, modes: Modes) -> Exact {
        let rig = &sc.rig;
        let f = |x: &State, u: f64| rig.rhs(&modes, x, u);
        let generator = |u: f64| -> M5 {
            let f0 = f(&State::zeros(), u);
            let mut m = M5::zeros();
            for j in 0..4 {
                let mut e = State::zeros();
                e[j] = 1.0;
                let col = f(&e, u) - f0;
                for i in 0..4 {
                    m[(i, j)] = col[i];
                }
            }
            for i in 0..4 {
                m[(i, 4)] = f0[i];
            }
            m
        };
        // The mode's dynamics must be affine (linear equations, a sliding friction): checked.
        let mut probe = State::zeros();
        probe[0] = 0.07;
        probe[1] = -0.3;
        probe[2] = 0.02;
        probe[3] = 0.4;
        let g = generator(0.3);
        let lin = f(&probe, 0.3);
        for i in 0..4 {
            let want: f64 = (0..4).map(|j| g[(i, j)] * probe[j]).sum::<f64>() + g[(i, 4)];
            assert!(
                (lin[i] - want).abs() < 1e-12,
                "the Hold dynamics are not affine"
            );
        }
        let ts = sc.sample_time;
        let t_end = sc.sim.t_end;
        let n = ((t_end / ts) - 1e-9).ceil() as usize;
        assert!(n >= 1);
        let mut ctl = sc.controller.clone();
        if let Some(c) = ctl.as_mut() {
            c.reset();
        }
        let mut x = sc.initial;
        // Segments of constant input: the command of sample k reaches the plant at
        // k Ts + delay (the `input_delay` effect); before the first, the input is 0.
        let delay = rig.effects.input_delay;
        let mut starts = Vec::with_capacity(2 * n + 1);
        let mut z = Vec::with_capacity(2 * n + 1);
        let mut m: Vec<M5> = Vec::with_capacity(2 * n + 1);
        let mut us: Vec<f64> = Vec::with_capacity(2 * n + 1);
        let mut zc = V5::new(x[0], x[1], x[2], x[3], 1.0);
        let (mut t, mut mc) = (0.0, generator(0.0));
        starts.push(0.0);
        z.push(zc);
        m.push(mc);
        us.push(0.0);
        let mut pending: Option<(f64, f64)> = None;
        let advance_to = |t_new: f64, t: &mut f64, zc: &mut V5, mc: &M5| {
            *zc = (mc * (t_new - *t)).exp() * *zc;
            *t = t_new;
        };
        for k in 0..=n {
            let tk = k as f64 * ts;
            // A delayed switch due before this sample.
            if let Some((tsw, u)) = pending {
                if tsw < tk.min(t_end) - 1e-15 {
                    advance_to(tsw, &mut t, &mut zc, &mc);
                    mc = generator(u);
                    starts.push(t);
                    z.push(zc);
                    m.push(mc);
                    us.push(u);
                    pending = None;
                }
            }
            if k == n {
                break;
            }
            advance_to(tk, &mut t, &mut zc, &mc);
            for i in 0..4 {
                x[i] = zc[i];
            }
            let rs = reference_samples(&sc.reference, tk);
            let u = match (ctl.as_mut(), &sc.input) {
                (Some(c), _) => c.output(tk, &Measurement { y: x, truth: x }, &rs),
                (None, Some(s)) => s.value(tk),
                (None, None) => 0.0,
            };
            if delay > 0.0 {
                pending = Some((tk + delay, u));
            } else {
                mc = generator(u);
                if tk > 0.0 {
                    starts.push(t);
                    z.push(zc);
                    m.push(mc);
                    us.push(u);
                } else {
                    m[0] = mc;
                    us[0] = u;
                }
            }
        }
        Exact {
            ts,
            t_end,
            starts,
            z,
            m,
            u: us,
        }
    }

    fn interval(&self, t: f64) -> usize {
        self.starts.partition_point(|s| *s <= t).saturating_sub(1)
    }

    /// The exact augmented state at `t`.
    fn at(&self, t: f64) -> V5 {
        let k = self.interval(t);
        (self.m[k] * (t - self.starts[k])).exp() * self.z[k]
    }

    /// Its derivative.
    fn rate(&self, t: f64) -> V5 {
        let k = self.interval(t);
        self.m[k] * self.at(t)
    }

    /// Breakpoints between which `q` (the state component `c`) is monotone: the sample
    /// instants and the roots of its derivative inside each interval.
    fn monotone_pieces(&self, c: usize) -> Vec<f64> {
        let dq = |t: f64| self.rate(t)[c];
        let mut pts = vec![0.0];
        const SUB: usize = 64;
        for k in 0..self.m.len() {
            let t0 = self.starts[k];
            let t1 = self
                .starts
                .get(k + 1)
                .copied()
                .unwrap_or(self.t_end)
                .min(self.t_end);
            if t1 <= t0 {
                continue;
            }
            // Inside the segment, just off its ends (the derivative jumps there).
            let eps = 1e-12 * (t1 - t0);
            let mut a = t0 + eps;
            let mut fa = dq(a);
            for j in 1..=SUB {
                let b = if j == SUB {
                    t1 - eps
                } else {
                    t0 + (t1 - t0) * j as f64 / SUB as f64
                };
                let fb = dq(b);
                if (fa < 0.0) != (fb < 0.0) {
                    pts.push(bisect(&dq, a, b));
                }
                a = b;
                fa = fb;
            }
            pts.push(t1);
        }
        pts.dedup();
        pts
    }

    /// The first time `h(t) = |q(t) - q0|` (`absolute`) or `q(t)` reaches `level` going
    /// `up` (or down), with the pieces where `h` is monotone; `None` within the run.
    fn first_crossing(
        &self,
        h: &dyn Fn(f64) -> f64,
        pieces: &[f64],
        level: f64,
        up: bool,
    ) -> Option<f64> {
        let e = |t: f64| if up { h(t) - level } else { level - h(t) };
        for w in pieces.windows(2) {
            let (a, b) = (w[0], w[1]);
            let (fa, fb) = (e(a), e(b));
            if fa < 0.0 && fb >= 0.0 {
                return Some(bisect(&e, a, b));
            }
            // Past the threshold at a piece's start (at the run's start too).
            if fa >= 0.0 {
                return Some(a);
            }
        }
        None
    }
}

/// A sign change of `f` in `[a, b]` by bisection to the floating-point limit (the time on
/// the far side).
fn bisect(f: &dyn Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    let fa0 = f(a) < 0.0;
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if m <= a || m >= b {
            break;
        }
        if (f(m) < 0.0) == fa0 {
            a = m;
        } else {
            b = m;
        }
    }
    b
}

/// The first local maximum (`max`) or minimum of `h` over monotone `pieces`, when `h` starts
/// the run going that way.
fn first_extremum(h: &dyn Fn(f64) -> f64, pieces: &[f64], max: bool) -> Option<f64> {
    let up = |a: f64, b: f64| if max { h(b) > h(a) } else { h(b) < h(a) };
    if !up(pieces[0], *pieces.get(1)?) {
        return None;
    }
    for w in pieces.windows(3) {
        if !up(w[1], w[2]) {
            return Some(w[1]);
        }
    }
    None
}

/// Pieces of `|q - c|`: the monotone pieces of `q` split where `q = c`.
fn abs_pieces(q: &dyn Fn(f64) -> f64, pieces: &[f64], c: f64) -> Vec<f64> {
    let mut out = vec![pieces[0]];
    for w in pieces.windows(2) {
        let (a, b) = (w[0], w[1]);
        let g = |t: f64| q(t) - c;
        if (g(a) < 0.0) != (g(b) < 0.0) && g(a) != 0.0 {
            out.push(bisect(&g, a, b));
        }
        out.push(b);
    }
    out.dedup();
    out
}

#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Debug)]
enum Family {
    EdgeAtTurningPoint,
    OmegaAngle,
    OmegaRate,
    EdgeNearSample,
    BallStop,
    BeamStop,
    BeamEnd,
    EdgeNearDelayedSwitch,
    OmegaCorner,
    BeamBreakAway,
    BallBreakAway,
    NonlinearBallBreakAway,
    EdgeAndOmegaInOneStep,
}

#[derive(Default, Debug)]
struct Count {
    cases: usize,
    must: usize,
    must_not: usize,
    deep: usize,
    missed_deep: usize,
    spurious_deep: usize,
    late_deep: usize,
    missed_shallow: usize,
    spurious_shallow: usize,
    late_shallow: usize,
    same_instant_exits: usize,
    worst_late: f64,
    /// Largest |engine - exact| of a switch time (s).
    worst_off: f64,
    skipped: usize,
    /// Deep (shallow) cases where the engine's first switch differs from the fine
    /// reference's.
    fine_differ_deep: usize,
    fine_differ_shallow: usize,
    /// Deep cases where the fine reference differs from the truth.
    fine_wrong_deep: usize,
}

struct Case {
    /// The exact guard quantity along the run (for the report of a miss).
    h: Box<dyn Fn(f64) -> f64>,
    level: f64,
    text: String,
    truth: Option<f64>,
    /// Depth of the graze (guard units) and the guard's scale.
    depth: f64,
    scale: f64,
    must: bool,
}

/// The rig, with the beam's ends out of reach (a run continues past its first switch,
/// where it leaves the exact run; only the first switch is compared).
fn plant_text() -> String {
    plant_with_limit(1000.0)
}

fn plant_with_limit(l: f64) -> String {
    format!("{}x_limit = {l:?}\n", common::HE_PLANT_LINEAR)
}

/// A random loop: K_d1, K_d2 or an open-loop constant input; reference, initial state.
fn random_loop(rng: &mut ChaCha8Rng, t_end: f64, integ: &str) -> String {
    let ctl = match rng.gen_range(0..3) {
        0 => "[controller]\nkind = \"state_feedback\"\nsample_time = 0.05\nK = [25.0418, 26.9373, 56.1205, 6.1019]\n".to_string(),
        1 => "[controller]\nkind = \"state_feedback\"\nsample_time = 0.05\nK = [37.5559, 50.8261, 97.2558, 6.6962]\n".to_string(),
        _ => format!(
            "[input]\nkind = \"constant\"\nvalue = {:?}\nsample_time = 0.05\n",
            rng.gen_range(-0.3..0.3)
        ),
    };
    let reference = format!(
        "[reference]\nkind = \"square\"\namplitude = {:?}\nperiod = {:?}\n",
        rng.gen_range(0.02..0.1),
        rng.gen_range(1.0..6.0)
    );
    let init = format!(
        "[initial]\nstate = [{:?}, {:?}, {:?}, {:?}]\n",
        rng.gen_range(-0.15..0.15),
        rng.gen_range(-0.2..0.2),
        rng.gen_range(-0.03..0.03),
        rng.gen_range(-0.2..0.2)
    );
    format!("{ctl}{reference}{init}[sim]\nt_end = {t_end:?}\n{integ}log_dt = 0.05\n")
}

fn log_uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    (rng.gen_range(lo.ln()..hi.ln())).exp()
}

/// Build one case of `family`, or `None` when the random run has no usable turning point.
fn make_case(family: Family, rng: &mut ChaCha8Rng, integ: &str) -> Option<Case> {
    let t_end = 1.5;
    let lp = random_loop(rng, t_end, integ);
    if matches!(family, Family::BallStop | Family::BeamStop) {
        return stop_case(family, rng, &lp, t_end);
    }
    if family == Family::BeamBreakAway {
        return break_case(rng, &lp, t_end);
    }
    if family == Family::BallBreakAway {
        return ball_break_case(rng, &lp, t_end);
    }
    if family == Family::NonlinearBallBreakAway {
        return nonlinear_break_case(rng, &lp, t_end);
    }
    // The delayed switches of the input (k Ts + delay) are segment boundaries as well.
    let delay = if family == Family::EdgeNearDelayedSwitch {
        format!(
            "[[effect]]\nkind = \"input_delay\"\ndelay = {:?}\n",
            rng.gen_range(0.005..0.045)
        )
    } else {
        String::new()
    };
    // The run without any switch: a play too wide to be reached (Hold throughout).
    let base = format!(
        "{}\n{delay}[[effect]]\nkind = \"backlash\"\na1 = 1.5\n{lp}",
        plant_text()
    );
    let sc = Scenario::from_toml_str(&base, "graze", None).ok()?;
    let alpha0 = sc.initial[2];
    let ex = std::rc::Rc::new(Exact::new(&sc, alpha0));
    // The ball stays well on the beam (its end is a terminal event).
    // The ball stays well on the beam and the beam well inside the wide play (the
    // families' other thresholds are then the only ones reached).
    let far = |z: &V5| z[0].abs() > 0.3 || (z[2] - alpha0).abs() > 0.5 || z[2].abs() > 0.5;
    if ex.z.iter().any(far) || far(&ex.at(t_end)) {
        return None;
    }
    let (e2, e3) = (ex.clone(), ex.clone());
    let alpha = move |t: f64| e2.at(t)[2];
    let rate = move |t: f64| e3.at(t)[3];
    let margin = log_uniform(rng, 1e-9, 1e-4);
    let must = rng.gen_bool(0.5);
    match family {
        Family::EdgeAtTurningPoint | Family::EdgeNearSample | Family::EdgeNearDelayedSwitch => {
            let pieces = abs_pieces(&alpha, &ex.monotone_pieces(2), alpha0);
            let al = alpha.clone();
            let h = move |t: f64| (al(t) - alpha0).abs();
            // The first local maximum of |alpha - alpha0|.
            let t1 = first_extremum(&h, &pieces, true)?;
            if t1 >= t_end - 1e-9 {
                return None;
            }
            let e1 = h(t1);
            if e1 < 1e-5 {
                return None;
            }
            let (a1, depth) = if family == Family::EdgeAtTurningPoint {
                let a1 = if must {
                    e1 * (1.0 - margin)
                } else {
                    e1 * (1.0 + margin)
                };
                (a1, e1 * margin)
            } else {
                // A crossing 1e-13..1e-7 s before or after a sample instant (or a delayed
                // input switch) on the way up.
                let instants: Vec<f64> = if family == Family::EdgeNearSample {
                    (1..)
                        .map(|k| k as f64 * ex.ts)
                        .take_while(|t| *t < t1 - 1e-6)
                        .collect()
                } else {
                    ex.starts[1..]
                        .iter()
                        .copied()
                        .filter(|t| {
                            (t / ex.ts - (t / ex.ts).round()).abs() > 1e-6 && *t < t1 - 1e-6
                        })
                        .collect()
                };
                if instants.is_empty() {
                    return None;
                }
                let d = log_uniform(rng, 1e-13, 1e-7) * if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
                let tc = instants[rng.gen_range(0..instants.len())] + d;
                (h(tc), f64::INFINITY)
            };
            let truth = ex.first_crossing(&h, &pieces, a1, true);
            let text = format!(
                "{}\n{delay}[[effect]]\nkind = \"backlash\"\na1 = {a1:?}\n{lp}",
                plant_text()
            );
            Some(Case {
                h: Box::new(h),
                level: a1,
                text,
                truth,
                depth,
                scale: a1,
                must: family != Family::EdgeAtTurningPoint || must,
            })
        }
        Family::OmegaAngle => {
            // Outside Omega at the start, |alpha| falling to a local minimum above zero.
            let pieces = abs_pieces(&alpha, &ex.monotone_pieces(2), 0.0);
            let al = alpha.clone();
            let h = move |t: f64| al(t).abs();
            let t1 = first_extremum(&h, &pieces, false)?;
            if t1 >= t_end - 1e-9 || h(t1) >= h(0.0) || h(t1) < 1e-4 {
                return None;
            }
            // A minimum, not a zero crossing of alpha.
            if alpha(t1).signum() != alpha0.signum() || rate(t1).abs() > 1e-6 {
                return None;
            }
            let e1 = h(t1);
            let big = if must {
                e1 * (1.0 + margin)
            } else {
                e1 * (1.0 - margin)
            };
            if h(0.0) <= big * (1.0 + 1e-6) {
                return None;
            }
            let dalpha = 0.1 * big;
            let a2 = big - dalpha;
            let truth = ex.first_crossing(&h, &pieces, big, false);
            let text = format!(
                "{}\n[[effect]]\nkind = \"backlash_deadzone\"\na1 = 1.5\na2 = {a2:?}\ndalpha = {dalpha:?}\ndalphadot = 100.0\n{lp}",
                plant_text()
            );
            Some(Case {
                h: Box::new(h),
                level: big,
                text,
                truth,
                depth: e1 * margin,
                scale: big,
                must,
            })
        }
        Family::BeamBreakAway | Family::BallBreakAway | Family::NonlinearBallBreakAway => {
            unreachable!("break cases")
        }
        Family::EdgeAndOmegaInOneStep => {
            // Two grazes at one instant: the beam angle's first turning point t1 is both a
            // maximum of |alpha - alpha0| (the play's edge) and a minimum of |alpha| (Omega's
            // angle bound; its rate bound out of the way), each threshold set by a margin of
            // its own. The engine must take the earlier of the two crossings (the deeper
            // graze's), or none.
            let t1 = first_extremum(&alpha, &ex.monotone_pieces(2), alpha0 < 0.0)?;
            let at1 = alpha(t1);
            if t1 >= t_end - 1e-9
                || at1.signum() != alpha0.signum()
                || at1.abs() >= alpha0.abs()
                || at1.abs() < 1e-4
            {
                return None;
            }
            let e_edge = (at1 - alpha0).abs();
            if e_edge < 1e-5 {
                return None;
            }
            let m2 = log_uniform(rng, 1e-9, 1e-4);
            let must2 = rng.gen_bool(0.5);
            let a1 = e_edge * if must { 1.0 - margin } else { 1.0 + margin };
            let big = at1.abs() * if must2 { 1.0 + m2 } else { 1.0 - m2 };
            if alpha0.abs() <= big * (1.0 + 1e-6) {
                return None;
            }
            let (al, al2) = (alpha.clone(), alpha.clone());
            let he = move |t: f64| (al(t) - alpha0).abs();
            let ho = move |t: f64| al2(t).abs();
            let t_edge = ex.first_crossing(
                &he,
                &abs_pieces(&alpha, &ex.monotone_pieces(2), alpha0),
                a1,
                true,
            );
            let t_omega = ex.first_crossing(
                &ho,
                &abs_pieces(&alpha, &ex.monotone_pieces(2), 0.0),
                big,
                false,
            );
            let truth = match (t_edge, t_omega) {
                (Some(a), Some(b)) => Some(a.min(b)),
                (a, b) => a.or(b),
            };
            let dalpha = 0.1 * big;
            let text = format!(
                "{}\n[[effect]]\nkind = \"backlash_deadzone\"\na1 = {a1:?}\na2 = {:?}\ndalpha = {dalpha:?}\ndalphadot = 100.0\n{lp}",
                plant_text(),
                big - dalpha
            );
            // Past zero once either threshold is passed.
            let h = move |t: f64| (he(t) - a1).max(big - ho(t));
            Some(Case {
                h: Box::new(h),
                level: 0.0,
                text,
                truth,
                depth: (e_edge * margin).min(at1.abs() * m2),
                scale: a1.min(big),
                must: must || must2,
            })
        }
        Family::OmegaCorner => {
            // Omega entered at its corner: |alpha| and |rate| both falling, the angle and
            // rate bounds set so that both are reached at one instant t*, each by a margin
            // (the entry is at the later of the two crossings).
            let pa = abs_pieces(&alpha, &ex.monotone_pieces(2), 0.0);
            let pr = abs_pieces(&rate, &ex.monotone_pieces(3), 0.0);
            let (al, ra) = (alpha.clone(), rate.clone());
            let ha = move |t: f64| al(t).abs();
            let hr = move |t: f64| ra(t).abs();
            // A time on the first stretch where both fall.
            let end_a = first_extremum(&ha, &pa, false)?;
            let end_r = first_extremum(&hr, &pr, false)?;
            let t_star = rng.gen_range(0.1..0.9) * end_a.min(end_r);
            if t_star < 1e-3 || ha(t_star) < 1e-4 || hr(t_star) < 1e-3 {
                return None;
            }
            let big = ha(t_star) * (1.0 + if rng.gen_bool(0.5) { margin } else { -margin });
            let dd = hr(t_star) * (1.0 + if rng.gen_bool(0.5) { margin } else { -margin });
            if ha(0.0) <= big * (1.0 + 1e-6) || hr(0.0) <= dd * (1.0 + 1e-6) {
                return None;
            }
            let ta = ex.first_crossing(&ha, &pa, big, false)?;
            let tr = ex.first_crossing(&hr, &pr, dd, false)?;
            let truth = ta.max(tr);
            // Both bounds hold at the later crossing (each stays inside on its stretch).
            if ha(truth) > big || hr(truth) > dd {
                return None;
            }
            let dalpha = 0.1 * big;
            let text = format!(
                "{}\n[[effect]]\nkind = \"backlash_deadzone\"\na1 = 1.5\na2 = {:?}\ndalpha = {dalpha:?}\ndalphadot = {dd:?}\n{lp}",
                plant_text(),
                big - dalpha
            );
            // The guard near the entry: the max of the two scaled distances.
            let (ha2, hr2) = (ha.clone(), hr.clone());
            let h = move |t: f64| ((ha2(t) - big) / big).max((hr2(t) - dd) / dd);
            Some(Case {
                h: Box::new(h),
                level: 0.0,
                text,
                truth: Some(truth),
                depth: margin,
                scale: 1.0,
                must: true,
            })
        }
        Family::BallStop | Family::BeamStop => unreachable!("stop_case"),
        Family::BeamEnd => {
            // The ball moving out to a turning point of |x| near the beam's end.
            let ball = {
                let e0 = ex.clone();
                move |t: f64| e0.at(t)[0]
            };
            let pieces = abs_pieces(&ball, &ex.monotone_pieces(0), 0.0);
            let b2 = ball.clone();
            let h = move |t: f64| b2(t).abs();
            let t1 = first_extremum(&h, &pieces, true)?;
            let e1 = h(t1);
            if t1 >= t_end - 1e-9 || e1 < 1e-3 || e1 - h(0.0) < 1e-4 {
                return None;
            }
            let l = if must {
                e1 * (1.0 - margin)
            } else {
                e1 * (1.0 + margin)
            };
            if h(0.0) >= l {
                return None;
            }
            let truth = ex.first_crossing(&h, &pieces, l, true);
            let text = format!(
                "{}\n[[effect]]\nkind = \"backlash\"\na1 = 1.5\n{lp}",
                plant_with_limit(l)
            );
            Some(Case {
                h: Box::new(h),
                level: l,
                text,
                truth,
                depth: e1 * margin,
                scale: l,
                must,
            })
        }
        Family::OmegaRate => {
            let pieces = abs_pieces(&rate, &ex.monotone_pieces(3), 0.0);
            let ra = rate.clone();
            let h = move |t: f64| ra(t).abs();
            let t1 = first_extremum(&h, &pieces, false)?;
            if t1 >= t_end - 1e-9 || h(t1) >= h(0.0) || h(t1) < 1e-3 {
                return None;
            }
            if rate(t1).signum() != rate(0.0).signum() {
                return None;
            }
            let e1 = h(t1);
            let dd = if must {
                e1 * (1.0 + margin)
            } else {
                e1 * (1.0 - margin)
            };
            if h(0.0) <= dd * (1.0 + 1e-6) {
                return None;
            }
            let truth = ex.first_crossing(&h, &pieces, dd, false);
            let text = format!(
                "{}\n[[effect]]\nkind = \"backlash_deadzone\"\na1 = 1.5\na2 = 1.0\ndalpha = 0.1\ndalphadot = {dd:?}\n{lp}",
                plant_text()
            );
            Some(Case {
                h: Box::new(h),
                level: dd,
                text,
                truth,
                depth: e1 * margin,
                scale: dd,
                must,
            })
        }
    }
}

/// A sliding friction (the ball's or the beam's) whose velocity falls to a minimum that
/// just reaches zero (a stop must happen) or just misses it: the initial velocity is set so,
/// by Newton on the exact runs (the loop is affine in the initial state, so the velocity is
/// the base run's plus the shift times the sensitivity run's).
fn stop_case(family: Family, rng: &mut ChaCha8Rng, lp: &str, t_end: f64) -> Option<Case> {
    let (comp, effect) = match family {
        Family::BallStop => (
            1,
            format!(
                "[[effect]]\nkind = \"coulomb_ball\"\nf = {:?}\n",
                rng.gen_range(0.005..0.1)
            ),
        ),
        _ => (
            3,
            format!(
                "[[effect]]\nkind = \"coulomb_beam\"\ntc = {:?}\n",
                rng.gen_range(0.005..0.1)
            ),
        ),
    };
    let text_with = |shift: f64| -> Option<(String, Scenario)> {
        let base = format!("{}\n{effect}{lp}", plant_text());
        let sc0 = Scenario::from_toml_str(&base, "graze", None).ok()?;
        let mut x0 = sc0.initial;
        x0[comp] += shift;
        let init = format!(
            "[initial]\nstate = [{:?}, {:?}, {:?}, {:?}]\n",
            x0[0], x0[1], x0[2], x0[3]
        );
        let start = base.find("[initial]")?;
        let end = start + base[start..].find("[sim]")?;
        let text = format!("{}{init}{}", &base[..start], &base[end..]);
        let sc = Scenario::from_toml_str(&text, "graze", None).ok()?;
        Some((text, sc))
    };
    let (_, sc) = text_with(0.0)?;
    let v0 = sc.initial[comp];
    if v0.abs() < 0.02 {
        return None;
    }
    let sigma = v0.signum();
    let slip = if sigma > 0.0 {
        Friction::SlipPlus
    } else {
        Friction::SlipMinus
    };
    let modes = |sc: &Scenario| Modes {
        band: BandMode::Hold,
        memory: sc.initial[2],
        beam: if comp == 3 { slip } else { Friction::Absent },
        ball: if comp == 1 { slip } else { Friction::Absent },
    };
    let base = Exact::in_modes(&sc, modes(&sc));
    let (_, sc1) = text_with(1e-2)?;
    let unit = Exact::in_modes(&sc1, modes(&sc1));
    // sigma * velocity along the run with the initial velocity shifted by d.
    let vel = |d: f64, t: f64| {
        sigma * (base.at(t)[comp] + d * (unit.at(t)[comp] - base.at(t)[comp]) / 1e-2)
    };
    // The first local minimum of sigma v (it decelerates first), on a fine grid then golden
    // sections.
    let first_min = |d: f64| -> Option<f64> {
        let n = (t_end / base.ts * 64.0) as usize;
        let dt = t_end / n as f64;
        let mut prev = vel(d, 0.0);
        for j in 1..n {
            let t = j as f64 * dt;
            let v = vel(d, t);
            if v > prev {
                if j == 1 {
                    return None;
                }
                let (mut a, mut b) = (t - 2.0 * dt, t);
                for _ in 0..100 {
                    let m1 = a + 0.382 * (b - a);
                    let m2 = a + 0.618 * (b - a);
                    if vel(d, m1) < vel(d, m2) {
                        b = m2;
                    } else {
                        a = m1;
                    }
                }
                return Some(0.5 * (a + b));
            }
            prev = v;
        }
        None
    };
    let t1 = first_min(0.0)?;
    let scale = v0.abs();
    let margin = log_uniform(rng, 1e-9, 1e-4);
    let must = rng.gen_bool(0.5);
    let target = if must {
        -margin * scale
    } else {
        margin * scale
    };
    // Newton on the minimum's value: its derivative in d is the sensitivity there.
    let mut d = 0.0;
    let mut tm = t1;
    for _ in 0..8 {
        let sens = sigma * (unit.at(tm)[comp] - base.at(tm)[comp]) / 1e-2;
        if sens.abs() < 1e-6 {
            return None;
        }
        d -= (vel(d, tm) - target) / sens;
        tm = first_min(d)?;
    }
    if ((vel(d, tm) - target) / scale).abs() > 1e-3 * margin {
        return None;
    }
    let (text, sc) = text_with(d)?;
    // The shifted start still slides the same way, clearly (its mode is the truth's).
    if sigma * sc.initial[comp] < 1e-3 {
        return None;
    }
    let ex = std::rc::Rc::new(Exact::in_modes(&sc, modes(&sc)));
    if ex.z.iter().any(|z| z[0].abs() > 0.3 || z[2].abs() > 0.5) {
        return None;
    }
    let e2 = ex.clone();
    let h = move |t: f64| sigma * e2.at(t)[comp];
    let pieces = ex.monotone_pieces(comp);
    let truth = ex.first_crossing(&h, &pieces, 0.0, false);
    Some(Case {
        h: Box::new(h),
        level: 0.0,
        text,
        truth,
        depth: margin * scale,
        scale,
        must,
    })
}

/// A beam stuck by its dry friction while the ball rolls under a held input: the torque on
/// it, b u + m g x (the linear equations), rises to a maximum that just reaches the friction
/// torque tc (it must break away) or just misses it.
fn break_case(rng: &mut ChaCha8Rng, lp: &str, t_end: f64) -> Option<Case> {
    // A held input throughout (open loop): the torque is continuous, its maximum a graze.
    if !lp.contains("[input]") {
        return None;
    }
    // At rest on the beam: the beam's rate starts at zero.
    let start = lp.find("[initial]")?;
    let end = start + lp[start..].find("[sim]")?;
    let sc0 = Scenario::from_toml_str(&format!("{}\n{lp}", plant_text()), "graze", None).ok()?;
    let v = sc0.initial;
    let lp = format!(
        "{}[initial]\nstate = [{:?}, {:?}, {:?}, 0.0]\n{}",
        &lp[..start],
        v[0],
        v[1],
        v[2],
        &lp[end..]
    );
    let text_tc = |tc: f64| {
        format!(
            "{}\n[[effect]]\nkind = \"coulomb_beam\"\ntc = {tc:?}\n{lp}",
            plant_text()
        )
    };
    let sc = Scenario::from_toml_str(&text_tc(100.0), "graze", None).ok()?;
    let modes = Modes {
        band: BandMode::Hold,
        memory: sc.initial[2],
        beam: Friction::Stuck,
        ball: Friction::Absent,
    };
    let ex = std::rc::Rc::new(Exact::in_modes(&sc, modes));
    if ex.z.iter().any(|z| z[0].abs() > 0.3) {
        return None;
    }
    // The torque on the stuck beam (he2007 linear: input_gain u + m g x).
    let e2 = ex.clone();
    let torque = move |t: f64| 0.49 * e2.u[e2.interval(t)] + 0.27 * 9.8 * e2.at(t)[0];
    let pieces = abs_pieces(&torque, &ex.monotone_pieces(0), 0.0);
    let tq = torque.clone();
    let h = move |t: f64| tq(t).abs();
    peak_case(rng, &ex, h, &pieces, t_end, &text_tc)
}

/// The friction limit set at the first maximum of `h` (a break-away force or torque on the
/// exact run `ex`, monotone on `pieces`) by a margin below (the break-away must happen) or
/// above it (it must not); `text(limit)` is the case's scenario.
fn peak_case(
    rng: &mut ChaCha8Rng,
    ex: &Exact,
    h: impl Fn(f64) -> f64 + 'static,
    pieces: &[f64],
    t_end: f64,
    text: &dyn Fn(f64) -> String,
) -> Option<Case> {
    let t1 = first_extremum(&h, pieces, true)?;
    let e1 = h(t1);
    if t1 >= t_end - 1e-9 || e1 < 1e-3 || e1 - h(0.0) < 1e-3 * e1 {
        return None;
    }
    let margin = log_uniform(rng, 1e-9, 1e-4);
    let must = rng.gen_bool(0.5);
    let limit = if must {
        e1 * (1.0 - margin)
    } else {
        e1 * (1.0 + margin)
    };
    if h(0.0) >= limit {
        return None;
    }
    let truth = ex.first_crossing(&h, pieces, limit, true);
    Some(Case {
        h: Box::new(h),
        level: limit,
        text: text(limit),
        truth,
        depth: e1 * margin,
        scale: limit,
        must,
    })
}

/// A ball stuck by its dry friction (at rest at the start) while the beam moves: the force on
/// it, m g alpha (the linear equations, no band), rises to a maximum that just reaches the
/// static friction f (it must break away) or just misses it.
fn ball_break_case(rng: &mut ChaCha8Rng, lp: &str, t_end: f64) -> Option<Case> {
    let lp = at_rest(lp, 1)?;
    let text_f = |f: f64| {
        format!(
            "{}\n[[effect]]\nkind = \"coulomb_ball\"\nf = {f:?}\n{lp}",
            plant_text()
        )
    };
    let sc = Scenario::from_toml_str(&text_f(100.0), "graze", None).ok()?;
    let modes = Modes {
        band: BandMode::Hold,
        memory: sc.initial[2],
        beam: Friction::Absent,
        ball: Friction::Stuck,
    };
    let ex = std::rc::Rc::new(Exact::in_modes(&sc, modes));
    if ex.z.iter().any(|z| z[2].abs() > 0.5) {
        return None;
    }
    let e2 = ex.clone();
    let force = move |t: f64| 0.27 * 9.8 * e2.at(t)[2];
    let pieces = abs_pieces(&force, &ex.monotone_pieces(2), 0.0);
    let fo = force.clone();
    let h = move |t: f64| fo(t).abs();
    peak_case(rng, &ex, h, &pieces, t_end, &text_f)
}

/// The loop `lp` with the initial state's component `comp` set to 0 (at rest).
fn at_rest(lp: &str, comp: usize) -> Option<String> {
    let start = lp.find("[initial]")?;
    let end = start + lp[start..].find("[sim]")?;
    let sc0 = Scenario::from_toml_str(&format!("{}\n{lp}", plant_text()), "graze", None).ok()?;
    let mut v = sc0.initial;
    v[comp] = 0.0;
    Some(format!(
        "{}[initial]\nstate = [{:?}, {:?}, {:?}, {:?}]\n{}",
        &lp[..start],
        v[0],
        v[1],
        v[2],
        v[3],
        &lp[end..]
    ))
}

/// Samples of a smooth function on a uniform grid, read back by cubic Lagrange
/// interpolation.
struct Sampled {
    dt: f64,
    v: Vec<f64>,
}

impl Sampled {
    /// The maximum on `[lo, hi]` (unimodal there) by golden sections: (value, time).
    fn peak(&self, mut lo: f64, mut hi: f64) -> (f64, f64) {
        for _ in 0..100 {
            let m1 = lo + 0.381966 * (hi - lo);
            let m2 = lo + 0.618034 * (hi - lo);
            if self.at(m1) < self.at(m2) {
                lo = m1;
            } else {
                hi = m2;
            }
        }
        let t = 0.5 * (lo + hi);
        (self.at(t), t)
    }

    fn at(&self, t: f64) -> f64 {
        let n = self.v.len();
        let k = ((t / self.dt).floor() as usize).clamp(1, n - 3);
        let s = t / self.dt - k as f64;
        let (a, b, c, d) = (self.v[k - 1], self.v[k], self.v[k + 1], self.v[k + 2]);
        // Nodes at -1, 0, 1, 2.
        -a * s * (s - 1.0) * (s - 2.0) / 6.0 + b * (s + 1.0) * (s - 1.0) * (s - 2.0) / 2.0
            - c * (s + 1.0) * s * (s - 2.0) / 2.0
            + d * (s + 1.0) * s * (s - 1.0) / 6.0
    }
}

/// The ball stuck at rest on the nonlinear equations (no band): the force on it,
/// m x alphadot^2 + m g sin(alpha), is not affine in the state, so its guard is not a
/// polynomial along a step. Its truth is a fine reference (dopri5 at rtol 1e-13, h_max 1 ms)
/// of the run that stays stuck, logged every 20 us and read by cubic interpolation; the
/// static friction is set at the first maximum of |force| by a margin.
fn nonlinear_break_case(rng: &mut ChaCha8Rng, lp: &str, t_end: f64) -> Option<Case> {
    let lp = at_rest(lp, 1)?;
    let plant = plant_text().replace("\"linear\"", "\"nonlinear\"");
    let text_f = |f: f64, sim: &str| {
        let cut = lp.find("[sim]").unwrap_or(lp.len());
        let sim = if sim.is_empty() { &lp[cut..] } else { sim };
        format!(
            "{plant}\n[[effect]]\nkind = \"coulomb_ball\"\nf = {f:?}\n{}{sim}",
            &lp[..cut]
        )
    };
    let dt = 2e-5;
    let fine = format!(
        "[sim]\nt_end = {t_end:?}\nrtol = 1e-13\natol = 1e-15\nh_max = 0.001\nlog_dt = {dt:?}\n"
    );
    let sc = Scenario::from_toml_str(&text_f(100.0, &fine), "graze", None).ok()?;
    let r = simulate(&sc).ok()?;
    if !r.events.iter().all(|e| e.t == 0.0) {
        return None;
    }
    let (x, al, ad) = (&r.states[0], &r.states[2], &r.states[3]);
    if al.iter().any(|a| a.abs() > 0.5) {
        return None;
    }
    let v: Vec<f64> = (0..r.time.len())
        .map(|k| (0.27 * x[k] * ad[k] * ad[k] + 0.27 * 9.8 * al[k].sin()).abs())
        .collect();
    // The first maximum of |force| (rising from the start), refined by a parabola.
    if v.len() < 8 || v[1] <= v[0] {
        return None;
    }
    let k = (1..v.len() - 1).find(|&k| v[k] >= v[k - 1] && v[k] > v[k + 1])?;
    let t1 = k as f64 * dt;
    if t1 >= t_end - 0.01 || k < 2 {
        return None;
    }
    let v0 = v[0];
    let s = Sampled { dt, v };
    // The maximum on the interpolant (a parabola through the samples is off by the third
    // derivative times dt^3, 1e-10 N on a fast beam).
    let (e1, _) = s.peak(t1 - dt, t1 + dt);
    if e1 < 1e-3 || e1 - v0 < 1e-3 * e1 {
        return None;
    }
    let margin = log_uniform(rng, 1e-9, 1e-4);
    let must = rng.gen_bool(0.5);
    let f = if must {
        e1 * (1.0 - margin)
    } else {
        e1 * (1.0 + margin)
    };
    // The first crossing over the whole run (a later maximum may be higher), on the
    // interpolant: a sample reaching f, or a peak between samples (at a samples' maximum).
    let mut truth = None;
    for j in 1..s.v.len() - 1 {
        let (t0, t1) = ((j - 1) as f64 * dt, j as f64 * dt);
        let hi = if s.v[j] >= f {
            Some(t1)
        } else if s.v[j] >= s.v[j - 1] && s.v[j] >= s.v[j + 1] {
            let (p, tp) = s.peak(t0, t1 + dt);
            (p >= f).then_some(tp)
        } else {
            None
        };
        if let Some(mut hi) = hi {
            let mut lo = t0;
            if s.at(lo) >= f {
                return None;
            }
            for _ in 0..100 {
                let m = 0.5 * (lo + hi);
                if s.at(m) >= f {
                    hi = m;
                } else {
                    lo = m;
                }
            }
            truth = Some(hi);
            break;
        }
    }
    let h = move |t: f64| s.at(t);
    Some(Case {
        h: Box::new(h),
        level: f,
        text: text_f(f, ""),
        truth,
        depth: e1 * margin,
        scale: f,
        must,
    })
}

fn run_suite(
    integ: &str,
    rtol: f64,
    atol: f64,
    cases: usize,
    seed: u64,
    fine: bool,
) -> BTreeMap<Family, Count> {
    let families = [
        Family::EdgeAtTurningPoint,
        Family::OmegaAngle,
        Family::OmegaRate,
        Family::EdgeNearSample,
        Family::BallStop,
        Family::BeamStop,
        Family::BeamEnd,
        Family::EdgeNearDelayedSwitch,
        Family::OmegaCorner,
        Family::BeamBreakAway,
        Family::BallBreakAway,
        Family::NonlinearBallBreakAway,
        Family::EdgeAndOmegaInOneStep,
    ];
    let show = std::env::var("BB_GRAZE_SHOW").is_ok();
    let mut out: BTreeMap<Family, Count> = BTreeMap::new();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut made = 0usize;
    let mut attempts = 0usize;
    while made < cases && attempts < 50 * cases {
        let family = families[attempts % families.len()];
        attempts += 1;
        if out
            .get(&family)
            .is_some_and(|c| c.cases >= cases.div_ceil(families.len()))
        {
            continue;
        }
        let Some(case) = make_case(family, &mut rng, integ) else {
            out.entry(family).or_default().skipped += 1;
            continue;
        };
        made += 1;
        let c = out.entry(family).or_default();
        c.cases += 1;
        if case.must {
            c.must += 1;
        } else {
            c.must_not += 1;
        }
        let (first, r) = first_switch(&case.text, family);
        let band: Vec<_> = r
            .events
            .iter()
            .filter(|e| e.guard.starts_with(switch_prefix(family)))
            .collect();
        // Deep enough that the integration error cannot hide it: 10 rtol of the guard's
        // scale and 10 atol.
        let deep = case.depth >= 10.0 * rtol * case.scale + 10.0 * atol;
        if deep {
            c.deep += 1;
        }
        if let (Some(e0), Some(e1)) = (band.first(), band.get(1)) {
            if e0.guard == "band.omega_entry"
                && e1.guard == "band.omega_exit"
                && e1.t - e0.t < 1e-12
                && deep
            {
                c.same_instant_exits += 1;
            }
        }
        // On time: within 1e-9 s, or within the time the exact guard stays within the
        // integration tolerance of its threshold around the crossing (a graze's crossing
        // time is ill-conditioned: near a minimum a state error dv moves it by
        // sqrt(2 dv / v'')).
        let dg = 10.0 * (rtol * case.scale + atol);
        let window = |t: f64| -> f64 {
            let mut tau = 1e-12;
            while tau < 1e-2 {
                let off = |s: f64| ((case.h)(s) - case.level).abs() > dg;
                if off(t - tau) && off(t + tau) {
                    break;
                }
                tau *= 2.0;
            }
            tau
        };
        let verdict = match (case.truth, first) {
            (None, None) => None,
            (Some(_), None) => Some("missed"),
            (None, Some(_)) => Some("spurious"),
            (Some(t), Some(e)) => {
                c.worst_off = c.worst_off.max((e - t).abs());
                let tol = 1e-9_f64.max(if (e - t).abs() > 1e-9 { window(t) } else { 0.0 });
                if e > t + tol {
                    c.worst_late = c.worst_late.max(e - t);
                    // Far later: the graze was missed and a later crossing taken.
                    Some(if e > t + 1e-3 { "missed" } else { "late" })
                } else if e < t - tol {
                    Some("spurious")
                } else {
                    None
                }
            }
        };
        if let Some(v) = verdict {
            match (v, deep) {
                ("missed", true) => c.missed_deep += 1,
                ("spurious", true) => c.spurious_deep += 1,
                ("late", true) => c.late_deep += 1,
                ("missed", false) => c.missed_shallow += 1,
                ("spurious", false) => c.spurious_shallow += 1,
                (_, false) => c.late_shallow += 1,
                _ => unreachable!(),
            }
            if show {
                let at = |t: Option<f64>| t.map(|t| (case.h)(t) - case.level);
                eprintln!(
                    "{family:?} {v} (depth {:.3e}, scale {:.3e}, deep {deep}): truth {:?}, engine {:?} ({:?}); exact guard there {:?} and at the truth {:?}\nevents: {:?}\n{}",
                    case.depth, case.scale, case.truth, first, band.first().map(|e| e.guard), at(first), at(case.truth),
                    r.events.iter().take(4).map(|e| (e.t, e.guard)).collect::<Vec<_>>(), case.text
                );
            }
        }
        // The same case against a fine reference (dopri5 at rtol 1e-13, atol 1e-15, h_max
        // 1 ms): does the engine's first switch agree with it, within the same window?
        if fine {
            let (f_first, _) = first_switch(&fine_text(&case.text), family);
            let differs = match (f_first, first) {
                (None, None) => false,
                (Some(t), Some(e)) => {
                    (e - t).abs() > 1e-9_f64.max(if (e - t).abs() > 1e-9 { window(t) } else { 0.0 })
                }
                _ => true,
            };
            let fine_wrong = match (case.truth, f_first) {
                (None, None) => false,
                (Some(t), Some(e)) => {
                    (e - t).abs() > 1e-9_f64.max(if (e - t).abs() > 1e-9 { window(t) } else { 0.0 })
                }
                _ => true,
            };
            match (differs, deep) {
                (true, true) => c.fine_differ_deep += 1,
                (true, false) => c.fine_differ_shallow += 1,
                _ => {}
            }
            if fine_wrong && deep {
                c.fine_wrong_deep += 1;
            }
            if show && differs {
                eprintln!(
                    "{family:?} differs from the fine reference (deep {deep}): fine {f_first:?}, engine {first:?}, truth {:?}\n{}",
                    case.truth, case.text
                );
            }
        }
    }
    out
}

/// The events that count as the family's switch.
fn switch_prefix(family: Family) -> &'static str {
    match family {
        Family::BallStop => "coulomb_ball.",
        Family::BeamStop => "coulomb_beam.",
        // The stuck mode's own record at the start is not a switch.
        Family::BeamBreakAway => "coulomb_beam.break",
        Family::BallBreakAway | Family::NonlinearBallBreakAway => "coulomb_ball.break",
        _ => "band.",
    }
}

/// The first switch of the case `text` (for the beam's end, the time the ball leaves it),
/// and the run.
fn first_switch(text: &str, family: Family) -> (Option<f64>, bb_core::sim::SimResponse) {
    let sc = Scenario::from_toml_str(text, "graze", None).unwrap_or_else(|e| panic!("{e}\n{text}"));
    match simulate(&sc) {
        Ok(r) => {
            let first = r
                .events
                .iter()
                .find(|e| e.guard.starts_with(switch_prefix(family)))
                .map(|e| e.t);
            (
                if family == Family::BeamEnd {
                    None
                } else {
                    first
                },
                r,
            )
        }
        Err(bb_core::Error::Integration(bb_core::error::IntegrationError::BallLeftBeam {
            t,
            ..
        })) if family == Family::BeamEnd => (Some(t), Default::default()),
        Err(e) => panic!("{e}\n{text}"),
    }
}

/// The case with the fine reference's integrator settings.
fn fine_text(text: &str) -> String {
    let cut = text.find("[sim]").expect("a [sim] table");
    format!(
        "{}[sim]\nt_end = 1.5\nrtol = 1e-13\natol = 1e-15\nh_max = 0.001\nlog_dt = 0.05\n",
        &text[..cut]
    )
}

fn report(name: &str, counts: &BTreeMap<Family, Count>) {
    eprintln!("{name}:");
    eprintln!(
        "  {:<20} {:>5} {:>5} {:>5} {:>5} | deep: {:>6} {:>6} {:>6} | shallow: {:>6} {:>6} {:>6} | {:>9} {:>10} {:>10} {:>7}",
        "family", "cases", "must", "not", "deep", "missed", "spur.", "late", "missed", "spur.", "late", "same-inst", "worst late", "worst |dt|", "skipped"
    );
    eprintln!("  (then: differing from the fine reference, deep and shallow; the fine reference wrong on deep grazes)");
    for (f, c) in counts {
        eprintln!(
            "  {:<20} {:>5} {:>5} {:>5} {:>5} | deep: {:>6} {:>6} {:>6} | shallow: {:>6} {:>6} {:>6} | {:>9} {:>10.2e} {:>10.2e} {:>7} | fine: {:>4} {:>4} {:>4}",
            format!("{f:?}"),
            c.cases,
            c.must,
            c.must_not,
            c.deep,
            c.missed_deep,
            c.spurious_deep,
            c.late_deep,
            c.missed_shallow,
            c.spurious_shallow,
            c.late_shallow,
            c.same_instant_exits,
            c.worst_late,
            c.worst_off,
            c.skipped,
            c.fine_differ_deep,
            c.fine_differ_shallow,
            c.fine_wrong_deep
        );
    }
}

fn n_cases() -> usize {
    std::env::var("BB_GRAZE_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1000)
}

fn check(counts: &BTreeMap<Family, Count>) {
    for (f, c) in counts {
        assert!(c.cases > 0, "{f:?}: no case made");
        assert_eq!(
            (
                c.missed_deep,
                c.spurious_deep,
                c.late_deep,
                c.same_instant_exits,
                c.fine_differ_deep
            ),
            (0, 0, 0, 0, 0),
            "{f:?}: grazes deeper than the integration error handled wrongly: {c:?}"
        );
    }
}

#[test]
fn test_grazing_suite_default_dopri5() {
    let counts = run_suite("", 1e-8, 1e-10, n_cases(), 7, true);
    report("default dopri5 (rtol 1e-8, atol 1e-10)", &counts);
    check(&counts);
}

#[test]
fn test_grazing_suite_rk4() {
    // RK4 at 0.5 ms: its error is far below the dopri5 tolerances above. `BB_GRAZE_RK4_DT`
    // sets another step; the error scale of "deep" grows with dt^4 from 1e-10 at 0.5 ms.
    let dt: f64 = std::env::var("BB_GRAZE_RK4_DT")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0.0005);
    let scale = (dt / 0.0005).powi(4);
    let counts = run_suite(
        &format!("integrator = \"rk4\"\ndt = {dt:?}\n"),
        1e-10 * scale,
        1e-12 * scale,
        n_cases(),
        8,
        true,
    );
    report(&format!("RK4 dt {} ms", dt * 1e3), &counts);
    check(&counts);
}
