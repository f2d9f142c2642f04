//! Guard crossings: exact root isolation for affine guards on the dense output's polynomial;
//! subdivision with rigorous enclosures (or the interpolation's error estimate) and Illinois
//! refinement for the others.

use super::poly::{
    affine_poly, eval, intersection, lobatto_quartic, roots, roots_into, sign_after_start,
    sign_on_unit, sign_sets, union, Poly, Spans, LOBATTO, MAX_ROOTS,
};
use super::{Dense, Enclosure, Guards, OdeSystem, State, EVENT_TOL, NG_MAX};

/// Whether a guard going from `ga` to `gb` crosses zero in direction `dir`
/// (+1: from below to zero or above; -1: from above to zero or below; 0: either).
///
/// A guard that *starts* at exactly zero has not crossed: this is what lets the mode entered
/// at an event start on its own boundary without firing again at once.
#[inline]
pub fn crossed(ga: f64, gb: f64, dir: i8) -> bool {
    match dir {
        1 => ga < 0.0 && gb >= 0.0,
        -1 => ga > 0.0 && gb <= 0.0,
        _ => (ga < 0.0 && gb >= 0.0) || (ga > 0.0 && gb <= 0.0),
    }
}

/// Illinois (modified regula falsi) on a bracket `[a, b]` with `f(a) = fa` on the side before
/// the crossing and `f(b) = fb` on or past it. Returns the final bracket `(a, b)`, with
/// `b - a <= tol` (or the floating-point limit), `b` still on the crossed side.
pub fn illinois<F: FnMut(f64) -> f64>(
    mut f: F,
    mut a: f64,
    mut b: f64,
    mut fa: f64,
    mut fb: f64,
    tol: f64,
) -> (f64, f64) {
    let before_negative = fa < 0.0;
    let is_past = |v: f64| if before_negative { v >= 0.0 } else { v <= 0.0 };
    let mut side = 0i8;
    for _ in 0..200 {
        let width = b - a;
        if width <= tol || width <= 4.0 * f64::EPSILON * b.abs().max(a.abs()) {
            break;
        }
        let mut c = if fb != fa {
            b - fb * (b - a) / (fb - fa)
        } else {
            0.5 * (a + b)
        };
        // Keep the iterate strictly inside the bracket, away from its ends.
        let margin = 0.25 * tol.min(width);
        if !(c > a + margin && c < b - margin) {
            c = 0.5 * (a + b);
        }
        let fc = f(c);
        if is_past(fc) {
            b = c;
            fb = fc;
            if side == 1 {
                fa *= 0.5;
            }
            side = 1;
        } else {
            a = c;
            fa = fc;
            if side == -1 {
                fb *= 0.5;
            }
            side = -1;
        }
    }
    (a, b)
}

/// Guard values this close to zero at a step start count as "on the boundary".
pub(crate) const ZERO_START: f64 = 1e-13;
/// Where in the step the starting sign of such a guard is probed (fraction of the step).
const PROBE: f64 = 1e-6;
/// Where in the step an affine guard on zero at the start that moves into its crossed side
/// fires (fraction of the step: 5e-11 s for a step of 0.05 s).
const AT_START: f64 = 1e-9;

/// Result of an event search in one accepted step.
pub(crate) struct Found {
    pub index: usize,
    pub t: f64,
    pub x: State,
}

/// Whether guard `i` at `(t, x)` is on the side its crossing leads to (for direction 0,
/// away from the start side `from`).
pub(crate) fn on_crossed_side<S: OdeSystem>(
    sys: &S,
    i: usize,
    t: f64,
    x: &State,
    from: f64,
) -> bool {
    let mut g = [0.0; NG_MAX];
    sys.guards(t, x, &mut g);
    match sys.direction(i) {
        1 => g[i] >= 0.0,
        -1 => g[i] <= 0.0,
        _ => g[i] == 0.0 || g[i].signum() != from,
    }
}

/// The earliest crossing of an affine (or max-of-affine) guard along the step, as a step
/// fraction, and the guard's start side: every root of every part isolated on the dense
/// output's polynomial, the sets where the guard is on its crossed side combined (a max
/// rises through zero when any part does; it falls to zero when all parts are at or below
/// it), and the first entry into them taken. A guard on zero at the start (within
/// [`ZERO_START`]) takes its side from its derivative: it crosses at the start only if it
/// moves into the crossed side; a guard already past zero (inconsistent with its mode) is
/// left until it comes back and crosses.
fn affine_crossing(pc: &[State; 5], parts: &[(State, f64)], dir: i8) -> Option<(f64, f64)> {
    // Each part's polynomial, and its sign where it starts off zero and keeps that sign
    // on the whole step (proven by the Bernstein hull).
    let mut polys: [(Poly, Option<f64>); 4] = [([0.0; 5], None); 4];
    let mut all_proven = true;
    for (q, (w, c)) in polys.iter_mut().zip(parts) {
        let p = affine_poly(pc, w, *c);
        let proven = if p[0].abs() > ZERO_START {
            sign_on_unit(&p)
        } else {
            None
        };
        all_proven &= proven.is_some();
        *q = (p, proven);
    }
    // Every part proven: the max keeps one sign and starts off zero, so nothing below can
    // cross (the common case, decided without building the sets).
    if all_proven {
        return None;
    }
    let mut sets_up = Spans::new();
    let mut sets_down: Spans = smallvec::smallvec![(0.0, 1.0)];
    // The side each part takes just after the start: its sign, or for a part on zero
    // (within ZERO_START) that of its first non-zero derivative (0: it does not move).
    let mut starts: [(f64, f64); 4] = [(0.0, 0.0); 4];
    for (j, &(p, proven)) in polys[..parts.len()].iter().enumerate() {
        let on_zero = p[0].abs() <= ZERO_START;
        starts[j] = (
            p[0],
            if on_zero {
                sign_after_start(&p)
            } else {
                p[0].signum()
            },
        );
        let (up, down): (Spans, Spans) = match proven {
            Some(sg) => {
                if sg > 0.0 {
                    (smallvec::smallvec![(0.0, 1.0)], Spans::new())
                } else {
                    (Spans::new(), smallvec::smallvec![(0.0, 1.0)])
                }
            }
            _ => match leaves_zero(&p) {
                // A part on zero at the start that leaves it for good: its sign sets are
                // the start point and the whole step (what `sign_sets` finds, without
                // isolating roots that are all rounding).
                Some(sg) if sg > 0.0 => (
                    smallvec::smallvec![(0.0, 1.0)],
                    smallvec::smallvec![(0.0, 0.0)],
                ),
                Some(_) => (
                    smallvec::smallvec![(0.0, 0.0)],
                    smallvec::smallvec![(0.0, 1.0)],
                ),
                None => {
                    let (mut up, mut down) = (Spans::new(), Spans::new());
                    sign_sets(&p, ZERO_START, &mut up, &mut down);
                    (up, down)
                }
            },
        };
        sets_up = if j == 0 { up } else { union(&sets_up, &up) };
        sets_down = intersection(&sets_down, &down);
    }
    let starts = &starts[..parts.len()];
    let g0 = starts.iter().fold(f64::NEG_INFINITY, |a, s| a.max(s.0));
    // The side of the max just after the start: + when a part at the max rises (or is
    // above zero), - when every part is below zero or on zero and falling, 0 when the
    // parts on zero do not move.
    let on = |s: &(f64, f64)| s.0.abs() <= ZERO_START;
    let start_side = if g0 > ZERO_START || starts.iter().any(|s| on(s) && s.1 > 0.0) {
        1.0
    } else if starts
        .iter()
        .all(|s| s.0 < -ZERO_START || (on(s) && s.1 < 0.0))
    {
        -1.0
    } else {
        0.0
    };
    let use_up = match dir {
        1 => true,
        -1 => false,
        // Either direction (one part): towards the side opposite the start.
        _ => start_side < 0.0,
    };
    let set = if use_up { &sets_up } else { &sets_down };
    for &(a, b) in set {
        if a > 0.0 {
            return Some((a, start_side));
        }
        // On the crossed side at the start: a crossing only for a guard on zero that
        // moves into that side (not one that stays on zero: a stuck beam on a band edge).
        let into = if use_up {
            start_side > 0.0
        } else {
            start_side < 0.0
        };
        if g0.abs() <= ZERO_START && b > 0.0 && into && dir != 0 {
            return Some((0.0, start_side));
        }
    }
    None
}

/// The side a part on zero at the start (within [`ZERO_START`]) takes on the whole step
/// after it, when that is proven: `p(s) = p(0) + s q(s)` with the cubic `q` of one strict
/// sign on `[0, 1]` (the Bernstein hull) and `p(0)` zero or of that sign. Then `p` has that
/// sign on `(0, 1]`, in its floating-point values too (`q`'s margin is far above Horner's
/// rounding, and the two terms add with one sign), so [`sign_sets`] finds no root there
/// but ones it drops as rounding; `None` otherwise.
fn leaves_zero(p: &Poly) -> Option<f64> {
    if p[0].abs() > ZERO_START {
        return None;
    }
    let sg = sign_on_unit(&[p[1], p[2], p[3], p[4], 0.0])?;
    (p[0] == 0.0 || p[0].signum() == sg).then_some(sg)
}

/// The earliest extremum of an affine (or max-of-affine) guard inside the step that comes
/// within the step's error of zero without the sign being certain: a critical point of a
/// part, where that part is the guard (the max of the parts, within the error), with
/// `|p| <= |w| . |err|` (the part's error bound from the step's local error vector). A part
/// that hardly moves over the step (a stuck beam resting on an edge) is not a graze.
fn near_graze(pc: &[State; 5], parts: &[(State, f64)], err: &State) -> Option<f64> {
    let mut polys = [([0.0; 5], 0.0); 4];
    for (q, (w, c)) in polys.iter_mut().zip(parts) {
        *q = (affine_poly(pc, w, *c), w.abs().dot(&err.abs()));
    }
    let polys = &polys[..parts.len()];
    let mut first: Option<f64> = None;
    for (j, (p, tol)) in polys.iter().enumerate() {
        let moves: f64 = p[1..].iter().map(|v| v.abs()).sum();
        if !(*tol > 0.0) || moves <= *tol {
            continue;
        }
        // Proven to stay clear of zero by more than the error: resolved.
        let sg = if p[0] > 0.0 { 1.0 } else { -1.0 };
        let mut shifted = *p;
        shifted[0] -= sg * tol;
        if sign_on_unit(&shifted) == Some(sg) {
            continue;
        }
        let dc = [p[1], 2.0 * p[2], 3.0 * p[3], 4.0 * p[4]];
        let mut crit = [0.0; MAX_ROOTS];
        let nc = roots_into(&dc, 0.0, 1.0, &mut crit);
        for &sc in &crit[..nc] {
            if sc <= 0.0 || sc >= 1.0 || first.is_some_and(|f| sc >= f) {
                continue;
            }
            let v = eval(p, sc);
            let is_max = polys
                .iter()
                .enumerate()
                .all(|(k, (q, _))| k == j || eval(q, sc) <= v + tol);
            if v.abs() <= *tol && is_max {
                first = Some(sc);
            }
        }
    }
    first
}

/// What the event search of one step found.
pub(crate) enum Search {
    /// No crossing.
    Nothing,
    /// The earliest crossing.
    Event(Found),
    /// A guard's extremum is within the step's error of zero before any crossing: the
    /// sign is not resolved at this step size.
    Unresolved,
}

/// Search the step `[ta, tb]` (dense output `dense`, end state `xb`) for the earliest guard
/// crossing, given the guards `ga` at `ta`. On return without an event (an unresolved graze
/// included), `gb` holds the guards at `tb`.
///
/// Guards that are affine in the state (or a max of affine parts: the band's edges and
/// Omega, the friction stops, the beam's ends, the break-away terms of the linear
/// equations) are polynomials along the step: their crossings are located exactly
/// ([`affine_crossing`]), however short the visit. The others (the nonlinear break-away
/// terms, a law's domain) are searched by subdivision with their rigorous enclosures where
/// the system has them ([`sampled_crossing`]), refined by [`illinois`].
///
/// With the step's local error vector `err` it also reports a graze whose sign the step
/// cannot resolve ([`Search::Unresolved`]; the caller shortens the step around it).
#[allow(clippy::too_many_arguments)]
pub(crate) fn find_event<S: OdeSystem>(
    sys: &S,
    dense: &Dense,
    ta: f64,
    tb: f64,
    xb: &State,
    ga: &Guards,
    gb: &mut Guards,
    err: Option<&State>,
) -> Search {
    let ng = sys.nguards();
    if ng == 0 {
        return Search::Nothing;
    }
    // A step whose dense output stays in a box where no guard can vanish has no crossing:
    // only the end values are needed.
    if let Some((lo, hi)) = dense.bounds() {
        if sys.guards_exclude_box(&lo, &hi) {
            sys.guards(tb, xb, gb);
            return Search::Nothing;
        }
    }
    let mut affine = [false; NG_MAX];
    // Each affine guard's parts, read once for the crossing and the near-graze check (one
    // guard at a time: an array of every guard's parts was a 2 KB fill per step).
    let mut parts = [(State::zeros(), 0.0); 4];
    // Each affine guard's earliest unresolved graze (with the step's error vector).
    let mut grazes = [None; NG_MAX];
    let mut best: Option<(usize, f64, f64)> = None;
    let mut pc: Option<[State; 5]> = None;
    for (i, is_affine) in affine.iter_mut().enumerate().take(ng) {
        let k = sys.guard_affine(i, &mut parts);
        if k == 0 {
            continue;
        }
        *is_affine = true;
        let pc = pc.get_or_insert_with(|| dense.power_coeffs());
        if let Some((s, from)) = affine_crossing(pc, &parts[..k], sys.direction(i)) {
            if best.is_none_or(|(_, sb, _)| s < sb) {
                best = Some((i, s, from));
            }
        }
        if let Some(e) = err {
            grazes[i] = near_graze(pc, &parts[..k], e);
        }
    }
    // A graze before the earliest crossing is unresolved.
    let until = best.map_or(1.0, |b| b.1);
    if grazes[..ng].iter().flatten().any(|&sc| sc < until) {
        // The end guards all the same: at its shortest step the integrator takes the step.
        sys.guards(tb, xb, gb);
        return Search::Unresolved;
    }
    let h = tb - ta;
    let exact = best.map(|(i, s, from)| {
        // A guard on zero that moves into its crossed side fires just after the start,
        // where the state has begun to move (a contact made at rest has its rate pushing
        // into the edge there, not the zero rate of the start that would release it).
        let t = if s >= 1.0 {
            tb
        } else if s == 0.0 {
            ta + AT_START * h
        } else {
            ta + s * h
        };
        (i, t, from)
    });
    // The other guards, sampled; only up to the exact crossing when there is one.
    // (With every guard affine, as in the sweeps, nothing more is built or searched.)
    let (sampled, near_first) = if affine[..ng].iter().all(|a| *a) {
        (None, None)
    } else {
        let mut near = Near::new(err);
        let found = sampled_crossing(
            sys,
            dense,
            ta,
            tb,
            xb,
            ga,
            &affine,
            exact.map(|e| e.1),
            &mut near,
        );
        (found, near.first)
    };
    // One of them has an extremum within the step's error of zero before any crossing.
    if let Some(tn) = near_first {
        let t_event = match (&exact, &sampled) {
            (Some(e), Some(f)) => e.1.min(f.t),
            (Some(e), None) => e.1,
            (None, Some(f)) => f.t,
            (None, None) => f64::INFINITY,
        };
        if tn < t_event {
            sys.guards(tb, xb, gb);
            return Search::Unresolved;
        }
    }
    let (index, t, x) = match (exact, sampled) {
        (Some((i, t, from)), s) if s.as_ref().is_none_or(|f| f.t >= t) => {
            // Onto the crossed side of the guard itself (the polynomial and the
            // interpolant round differently), by at most a few ulps to EVENT_TOL.
            let (mut te, mut xe) = if t == tb {
                (tb, *xb)
            } else {
                (t, dense.eval(t))
            };
            let mut d = 4.0 * f64::EPSILON * te.abs().max(1.0);
            while !on_crossed_side(sys, i, te, &xe, from) && te < tb && d <= 64.0 * EVENT_TOL {
                te = (te + d).min(tb);
                xe = if te == tb { *xb } else { dense.eval(te) };
                d *= 2.0;
            }
            (i, te, xe)
        }
        (_, Some(f)) => (f.index, f.t, f.x),
        (None, None) => {
            sys.guards(tb, xb, gb);
            return Search::Nothing;
        }
        (Some(_), None) => unreachable!("handled by the first arm"),
    };
    Search::Event(Found { index, t, x })
}

/// The earliest crossing of the guards not marked `skip` (those that are not affine in the
/// state), by subdivision of the step (see [`find_event`]); the search stops at `until`
/// when an earlier guard already crossed.
///
/// On an interval of the step each guard is interpolated by a quartic at the
/// Chebyshev-Lobatto nodes, with an estimate `e` of its interpolation error
/// ([`lobatto_quartic`]). A guard the system encloses ([`OdeSystem::guard_enclosure`]) has
/// no root on the interval when its enclosure there excludes zero, and only then; one
/// without an enclosure when its quartic stays farther than `e` from zero (the Bernstein
/// hull). One whose quartic is monotone and whose values at the interval's ends cross in its
/// direction has its crossing bracketed, refined by [`illinois`] (with an enclosure, the
/// part before it is then proven free of roots, [`enclosed_crossing`], or its first root
/// taken). Any other interval is halved, the earlier half first, down to [`MIN_SPLIT`]
/// seconds, where the ends' signs decide. A visit shorter than the nodes' spacing is so
/// seen: with an enclosure always, down to that width; without, when the quartic dips
/// towards zero.
#[allow(clippy::too_many_arguments)]
fn sampled_crossing<S: OdeSystem>(
    sys: &S,
    dense: &Dense,
    ta: f64,
    tb: f64,
    xb: &State,
    ga: &Guards,
    skip: &[bool; NG_MAX],
    until: Option<f64>,
    near: &mut Near,
) -> Option<Found> {
    let ng = sys.nguards();
    let mut t_start = ta;
    let mut g_start = *ga;
    // A guard that starts on zero (the mode was entered on its own boundary, or a state was
    // reset onto it, as a bouncing ball on the ground) takes its starting sign from a probe
    // just after the start, so a crossing later in the same step is not mistaken for "no
    // change" (zero -> negative) and a departure is not mistaken for a crossing.
    //
    // A guard that starts within ZERO_START of zero on its uncrossed side and has crossed by
    // the probe crossed at the start: a slipping mode started a hair from rest (a fitted
    // initial rate of -2e-16 rad/s in Slip-) whose force drives the velocity the other way.
    // It fires at the probe instead of being taken for a departure. A guard on zero or past
    // it (the one just handled) and one that does not move (a stuck beam resting on a band
    // edge) do not. The others are searched from the start to the probe by their signs.
    if (0..ng).any(|i| !skip[i] && g_start[i].abs() <= ZERO_START) {
        let tp = ta + PROBE * (tb - ta);
        let xp = dense.eval(tp);
        let mut gp = [0.0; NG_MAX];
        sys.guards(tp, &xp, &mut gp);
        let mut best: Option<(usize, f64)> = None;
        for i in 0..ng {
            if skip[i] {
                continue;
            }
            let dir = sys.direction(i);
            if g_start[i].abs() <= ZERO_START {
                if dir != 0 && crossed(g_start[i], gp[i], dir) {
                    return Some(Found {
                        index: i,
                        t: tp,
                        x: xp,
                    });
                }
            } else if crossed(g_start[i], gp[i], dir) {
                let t = refine(sys, dense, i, ta, tp, g_start[i], gp[i]).1;
                if best.is_none_or(|(_, b)| t < b) {
                    best = Some((i, t));
                }
            }
        }
        if let Some((index, t)) = best {
            return Some(Found {
                index,
                t,
                x: dense.eval(t),
            });
        }
        t_start = tp;
        g_start = gp;
    }
    let t_stop = until.map_or(tb, |u| u.min(tb));
    if t_stop <= t_start {
        return None;
    }
    let g_stop = if t_stop == tb {
        let mut g = [0.0; NG_MAX];
        sys.guards(tb, xb, &mut g);
        g
    } else {
        let mut g = [0.0; NG_MAX];
        sys.guards(t_stop, &dense.eval(t_stop), &mut g);
        g
    };
    let g_end = if t_stop == tb {
        g_stop
    } else {
        let mut g = [0.0; NG_MAX];
        if near.err.is_some() {
            sys.guards(tb, xb, &mut g);
        }
        g
    };
    let mut active = [false; NG_MAX];
    for i in 0..ng {
        active[i] = !skip[i];
    }
    let mut budget = SPLIT_BUDGET;
    let found = subdivide(
        sys,
        dense,
        (t_start, t_stop),
        (&g_start, &g_stop),
        active,
        &mut budget,
        &mut Step {
            tb,
            xb,
            gb: g_end,
            near,
        },
    );
    let (index, t) = found?;
    let x = if t == tb { *xb } else { dense.eval(t) };
    Some(Found { index, t, x })
}

/// The derivative of a quartic (power basis).
fn dp_of(p: &Poly) -> Poly {
    [p[1], 2.0 * p[2], 3.0 * p[3], 4.0 * p[4], 0.0]
}

/// What the subdivision learns about grazes it cannot resolve: the step's local error
/// vector (dopri5's embedded estimate, or RK4's), the guards' errors it implies (computed
/// once, when first needed), and the earliest extremum of a guard within its error of zero.
pub(crate) struct Near {
    err: Option<State>,
    tol: Option<Guards>,
    first: Option<f64>,
}

impl Near {
    fn new(err: Option<&State>) -> Near {
        Near {
            err: err.copied(),
            tol: None,
            first: None,
        }
    }
}

/// The step's end, for the guards' errors.
struct Step<'a> {
    tb: f64,
    xb: &'a State,
    /// The guards at the end.
    gb: Guards,
    near: &'a mut Near,
}

impl Step<'_> {
    /// The error of guard `i` implied by the step's local error vector: its change between
    /// the end state and the end state less the error (the embedded solution).
    fn guard_error<S: OdeSystem>(&mut self, sys: &S, i: usize) -> Option<f64> {
        let err = self.near.err?;
        if self.near.tol.is_none() {
            let mut g0 = [0.0; NG_MAX];
            sys.guards(self.tb, &(self.xb - err), &mut g0);
            let mut tol = [0.0; NG_MAX];
            for k in 0..sys.nguards() {
                tol[k] = (self.gb[k] - g0[k]).abs();
            }
            self.near.tol = Some(tol);
        }
        self.near.tol.map(|t| t[i])
    }
}

/// Steps are not shortened for an unresolved graze below this length (s).
pub(crate) const GRAZE_H_MIN: f64 = 1e-7;

/// Narrowest interval [`sampled_crossing`] splits (s).
pub(crate) const MIN_SPLIT: f64 = 1e-12;
/// Most intervals one step's subdivision examines (past it, the signs at the ends of the
/// intervals reached decide: a safeguard; a guard resting on zero is decided at once).
const SPLIT_BUDGET: usize = 4096;

/// The crossing of guard `i` bracketed by `[a, b]`, to [`EVENT_TOL`]: the final bracket,
/// its end on the crossed side.
fn refine<S: OdeSystem>(
    sys: &S,
    dense: &Dense,
    i: usize,
    a: f64,
    b: f64,
    ga: f64,
    gb: f64,
) -> (f64, f64) {
    let tol = EVENT_TOL.max(4.0 * f64::EPSILON * b.abs());
    illinois(
        |t| {
            let mut g = [0.0; NG_MAX];
            sys.guards(t, &dense.eval(t), &mut g);
            g[i]
        },
        a,
        b,
        ga,
        gb,
        tol,
    )
}

/// The earliest crossing of guard `i` on `[a, b]` (values `ga`, `gb` at the ends) by its
/// enclosures alone: an interval whose enclosure excludes zero has no root; any other is
/// halved, the earlier half first, down to [`MIN_SPLIT`] seconds (or the end of the
/// budget), where the ends' signs decide.
fn enclosed_crossing<S: OdeSystem>(
    sys: &S,
    dense: &Dense,
    i: usize,
    (a, b): (f64, f64),
    (ga, gb): (f64, f64),
    budget: &mut usize,
) -> Option<f64> {
    let dir = sys.direction(i);
    let clear = sys
        .guard_enclosure(i, &dense.enclose(a, b, sys.dim()))
        .is_some_and(|g| g.excludes_zero());
    if clear {
        return None;
    }
    *budget = budget.saturating_sub(1);
    if b - a <= MIN_SPLIT || *budget == 0 {
        return crossed(ga, gb, dir).then_some(b);
    }
    let m = a + 0.5 * (b - a);
    let mut g = [0.0; NG_MAX];
    sys.guards(m, &dense.eval(m), &mut g);
    enclosed_crossing(sys, dense, i, (a, m), (ga, g[i]), budget)
        .or_else(|| enclosed_crossing(sys, dense, i, (m, b), (g[i], gb), budget))
}

/// The earliest crossing on `[a, b]` of the `active` guards, with their values at the ends
/// (see [`sampled_crossing`]).
fn subdivide<S: OdeSystem>(
    sys: &S,
    dense: &Dense,
    (a, b): (f64, f64),
    (ga, gb): (&Guards, &Guards),
    mut active: [bool; NG_MAX],
    budget: &mut usize,
    step: &mut Step,
) -> Option<(usize, f64)> {
    let ng = sys.nguards();
    let w = b - a;
    // The dense output's enclosure on the interval, built when a guard has one.
    let mut xs = None;
    // The interior nodes.
    let mut gn = [[0.0; NG_MAX]; 5];
    gn[0] = *ga;
    gn[4] = *gb;
    for k in 1..4 {
        let t = a + w * LOBATTO[k];
        sys.guards(t, &dense.eval(t), &mut gn[k]);
    }
    *budget = budget.saturating_sub(1);
    let narrow = w <= MIN_SPLIT || *budget == 0;
    let mut best: Option<(usize, f64)> = None;
    let mut split = false;
    for i in 0..ng {
        if !active[i] {
            continue;
        }
        let dir = sys.direction(i);
        let v = [gn[0][i], gn[1][i], gn[2][i], gn[3][i], gn[4][i]];
        let (p, e) = lobatto_quartic(&v);
        let (mut lo, mut hi) = (p, p);
        lo[0] -= e;
        hi[0] += e;
        // No root on the interval: proven by the guard's enclosure where it has one (the
        // quartic's error is an estimate), else by the quartic staying farther than it.
        // (A guard the system encloses whose enclosure is unbounded here proves nothing:
        // the interval is split, not left to the quartic.)
        let enclosed = sys.encloses(i).then(|| {
            sys.guard_enclosure(i, xs.get_or_insert_with(|| dense.enclose(a, b, sys.dim())))
                .unwrap_or(Enclosure::UNBOUNDED)
        });
        let quartic_clear = sign_on_unit(&lo) == Some(1.0) || sign_on_unit(&hi) == Some(-1.0);
        let clear = match enclosed {
            Some(g) => g.excludes_zero(),
            None => quartic_clear,
        };
        if clear || quartic_clear {
            // No root on the interval (proven, or by the quartic while the enclosure goes on
            // splitting); with the step's error vector, an extremum of the quartic within the
            // guard's error of zero is a graze the step cannot resolve: the step is shortened
            // around it (the interpolant of a longer step may not cross where the solution
            // does, which no enclosure of the interpolant can see).
            //
            // Only a quartic that turns inside the interval can graze there (the ends are
            // the guard's own values).
            let turns = step.near.err.is_some() && sign_on_unit(&dp_of(&p)).is_none();
            if let Some(tol) = turns.then(|| step.guard_error(sys, i)).flatten() {
                let sg = if p[0] > 0.0 { 1.0 } else { -1.0 };
                let mut shifted = p;
                shifted[0] -= sg * (e + tol);
                if sign_on_unit(&shifted) != Some(sg) {
                    let mut crit = Vec::with_capacity(3);
                    roots(&dp_of(&p), 0.0, 1.0, &mut crit);
                    if let Some(sc) = crit
                        .into_iter()
                        .find(|sc| *sc > 0.0 && *sc < 1.0 && eval(&p, *sc).abs() <= e + tol)
                    {
                        let t = a + sc * w;
                        if step.near.first.is_none_or(|f| t < f) {
                            step.near.first = Some(t);
                        }
                    }
                }
            }
        }
        if clear {
            active[i] = false;
            continue;
        }
        let dp = dp_of(&p);
        let ends_cross = crossed(v[0], v[4], dir);
        // A guard that does not move on the interval beyond rounding or ZERO_START (one
        // resting on zero: the beam rate of a beam-angle plant under a held input) has no
        // visit a split could find: the ends decide. With an enclosure, only its own width
        // shows that (the quartic through the nodes is flat over a visit between them).
        let scale = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let still = ZERO_START.max(16.0 * f64::EPSILON * scale);
        let flat = match enclosed {
            Some(g) => g.l.abs() + g.r <= still,
            None => p[1..].iter().map(|c| c.abs()).sum::<f64>() <= still,
        };
        // Monotone, with the ends farther than the error from zero unless they cross (or as
        // narrow as it gets): the ends' signs decide.
        let monotone = sign_on_unit(&dp).is_some();
        // (With an enclosure, ends on one side prove nothing: it did not exclude zero.)
        let apart = enclosed.is_none() && v[0].abs().min(v[4].abs()) > e;
        if narrow || flat || (monotone && (ends_cross || apart)) {
            active[i] = false;
            if ends_cross {
                let t = if narrow || flat {
                    b
                } else {
                    let (t0, t1) = refine(sys, dense, i, a, b, v[0], v[4]);
                    // With an enclosure, the crossing is the first only once the part
                    // before it is proven free of roots (the quartic's monotony is an
                    // estimate).
                    if enclosed.is_some() && t0 > a {
                        let mut g = [0.0; NG_MAX];
                        sys.guards(t0, &dense.eval(t0), &mut g);
                        enclosed_crossing(sys, dense, i, (a, t0), (v[0], g[i]), budget)
                            .unwrap_or(t1)
                    } else {
                        t1
                    }
                };
                if best.is_none_or(|(_, tb)| t < tb) {
                    best = Some((i, t));
                }
            }
            continue;
        }
        split = true;
    }
    if split {
        // Only a crossing earlier than the best one found can matter.
        let m = a + 0.5 * w;
        if let Some(e) = subdivide(sys, dense, (a, m), (&gn[0], &gn[2]), active, budget, step) {
            if best.is_none_or(|(_, tb)| e.1 < tb) {
                best = Some(e);
            }
            return best;
        }
        if best.is_none_or(|(_, tb)| tb > m) {
            if let Some(e) = subdivide(sys, dense, (m, b), (&gn[2], &gn[4]), active, budget, step) {
                if best.is_none_or(|(_, tb)| e.1 < tb) {
                    best = Some(e);
                }
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn sets(p: &Poly) -> (Spans, Spans) {
        let (mut up, mut down) = (Spans::new(), Spans::new());
        sign_sets(p, ZERO_START, &mut up, &mut down);
        (up, down)
    }

    #[test]
    fn test_a_part_leaving_zero_has_the_sign_sets_that_sign_sets_finds() {
        // Parts of band guards at the start of a step after a contact (seen on a fit).
        let rising = [2.6e-18, 7.077e-5, 1.689e-7, -1.018e-9, -6.2e-15];
        let falling = [0.0, -1.341e-6, -1.35e-6, -4.263e-8, -3.743e-14];
        assert_eq!(leaves_zero(&rising), Some(1.0));
        assert_eq!(leaves_zero(&falling), Some(-1.0));
        let (up, down) = sets(&rising);
        assert_eq!(
            (up.as_slice(), down.as_slice()),
            (&[(0.0, 1.0)][..], &[(0.0, 0.0)][..])
        );
        let (up, down) = sets(&falling);
        assert_eq!(
            (up.as_slice(), down.as_slice()),
            (&[(0.0, 0.0)][..], &[(0.0, 1.0)][..])
        );
        // Not proven: a start a hair on the other side (a root just after it), one that
        // turns back inside the step, and one off zero.
        assert_eq!(leaves_zero(&[-4.3e-18, 7.077e-5, 1.689e-7, 0.0, 0.0]), None);
        assert_eq!(leaves_zero(&[0.0, -1.17e-5, 5.11e-5, -5.4e-9, 0.0]), None);
        assert_eq!(leaves_zero(&[1e-9, 1.0, 0.0, 0.0, 0.0]), None);
    }

    /// One state; guard 0 is `x` (affine, rising), guard 1 is `x + 5` (sampled).
    struct Graze;
    impl OdeSystem for Graze {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&self, _t: f64, _x: &State) -> State {
            State::zeros()
        }
        fn nguards(&self) -> usize {
            2
        }
        fn guards(&self, _t: f64, x: &State, out: &mut Guards) {
            out[0] = x[0];
            out[1] = x[0] + 5.0;
        }
        fn direction(&self, _i: usize) -> i8 {
            1
        }
        fn guard_affine(&self, i: usize, parts: &mut [(State, f64); 4]) -> usize {
            if i != 0 {
                return 0;
            }
            let mut w = State::zeros();
            w[0] = 1.0;
            parts[0] = (w, 0.0);
            1
        }
    }

    #[test]
    fn test_an_unresolved_graze_leaves_the_guards_at_the_step_end() {
        // A cubic from -1e-3 back to -1e-3 whose top, -1e-12 at mid-step, is within the
        // step's error (1e-9) of zero: the sign there is not resolved.
        let (y0, y1) = (State::from_element(-1e-3), State::from_element(-1e-3));
        let slope = 4.0 * (1e-3 - 1e-12);
        let (f0, f1) = (State::from_element(slope), State::from_element(-slope));
        let dense = Dense::Hermite {
            t0: 0.0,
            h: 1.0,
            y0,
            y1,
            f0,
            f1,
        };
        let mut ga = [0.0; NG_MAX];
        Graze.guards(0.0, &y0, &mut ga);
        // What an earlier step left in the end guards.
        let mut gb = [f64::NAN; NG_MAX];
        let err = State::from_element(1e-9);
        let found = find_event(&Graze, &dense, 0.0, 1.0, &y1, &ga, &mut gb, Some(&err));
        assert!(matches!(found, Search::Unresolved));
        // An integrator at its shortest step takes the step all the same, and its end
        // guards start the next one.
        let mut want = [0.0; NG_MAX];
        Graze.guards(1.0, &y1, &mut want);
        assert_eq!(gb[..2], want[..2]);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(4000))]
        #[test]
        fn prop_leaves_zero_agrees_with_sign_sets(
            p0 in prop_oneof![Just(0.0), Just(-0.0), -1e-13f64..1e-13],
            c in proptest::array::uniform4(-1.0f64..1.0),
            e in proptest::array::uniform4(-12i32..3),
            dominant in any::<bool>(),
        ) {
            let mut p: Poly = [
                p0,
                c[0] * 10f64.powi(e[0]),
                c[1] * 10f64.powi(e[1]),
                c[2] * 10f64.powi(e[2]),
                c[3] * 10f64.powi(e[3]),
            ];
            // Half the cases with a slope that outweighs the rest of the cubic after the
            // start: one sign on the whole step, which the hull must prove.
            if dominant {
                let rest: f64 = p[2..].iter().map(|v| v.abs()).sum();
                p[1] = if c[0] < 0.0 { -1.0 } else { 1.0 } * (2.0 * rest + 1e-9);
                let agrees = p0 == 0.0 || p0.signum() == p[1].signum();
                prop_assert_eq!(leaves_zero(&p).is_some(), agrees);
            }
            if let Some(sg) = leaves_zero(&p) {
                let (up, down) = sets(&p);
                let (whole, start): (&[(f64, f64)], &[(f64, f64)]) =
                    (&[(0.0, 1.0)], &[(0.0, 0.0)]);
                if sg > 0.0 {
                    prop_assert_eq!((up.as_slice(), down.as_slice()), (whole, start));
                } else {
                    prop_assert_eq!((up.as_slice(), down.as_slice()), (start, whole));
                }
            }
        }
    }
}
