//! Guard crossings: detection on sub-sampled dense output and Illinois refinement.

use super::{Dense, Guards, OdeSystem, State, EVENT_TOL, GUARD_SUBSAMPLES, NG_MAX};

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
const ZERO_START: f64 = 1e-13;
/// Where in the step the starting sign of such a guard is probed (fraction of the step).
const PROBE: f64 = 1e-6;

/// Result of an event search in one accepted step.
pub(crate) struct Found {
    pub index: usize,
    pub t: f64,
    pub x: State,
}

/// Search the step `[ta, tb]` (dense output `dense`, end state `xb`) for the earliest guard
/// crossing, given the guards `ga` at `ta`. On return without an event, `gb` holds the guards
/// at `tb`.
pub(crate) fn find_event<S: OdeSystem>(
    sys: &S,
    dense: &Dense,
    ta: f64,
    tb: f64,
    xb: &State,
    ga: &Guards,
    gb: &mut Guards,
) -> Option<Found> {
    let ng = sys.nguards();
    if ng == 0 {
        return None;
    }
    let mut t_prev = ta;
    let mut g_prev = *ga;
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
    // edge) do not.
    if (0..ng).any(|i| g_prev[i].abs() <= ZERO_START) {
        let tp = ta + PROBE * (tb - ta);
        let xp = dense.eval(tp);
        let mut gp = [0.0; NG_MAX];
        sys.guards(tp, &xp, &mut gp);
        for i in 0..ng {
            if g_prev[i].abs() <= ZERO_START {
                let dir = sys.direction(i);
                if dir != 0 && crossed(g_prev[i], gp[i], dir) {
                    return Some(Found {
                        index: i,
                        t: tp,
                        x: xp,
                    });
                }
                g_prev[i] = gp[i];
            }
        }
    }
    // A step whose dense output stays in a box where no guard can vanish has no crossing:
    // only the end values are needed (the interior sub-samples would find nothing).
    if let Some((lo, hi)) = dense.bounds() {
        if sys.guards_exclude_box(&lo, &hi) {
            sys.guards(tb, xb, gb);
            return None;
        }
    }
    for j in 1..=GUARD_SUBSAMPLES {
        let (tj, xj) = if j == GUARD_SUBSAMPLES {
            (tb, *xb)
        } else {
            let tj = ta + (tb - ta) * (j as f64) / (GUARD_SUBSAMPLES as f64);
            (tj, dense.eval(tj))
        };
        let mut gj = [0.0; NG_MAX];
        sys.guards(tj, &xj, &mut gj);
        let mut best: Option<(usize, f64)> = None;
        for i in 0..ng {
            let dir = sys.direction(i);
            if crossed(g_prev[i], gj[i], dir) {
                let tol = EVENT_TOL.max(4.0 * f64::EPSILON * tj.abs());
                let (_, t_hi) = illinois(
                    |t| {
                        let mut g = [0.0; NG_MAX];
                        sys.guards(t, &dense.eval(t), &mut g);
                        g[i]
                    },
                    t_prev,
                    tj,
                    g_prev[i],
                    gj[i],
                    tol,
                );
                if best.is_none_or(|(_, tb_)| t_hi < tb_) {
                    best = Some((i, t_hi));
                }
            }
        }
        if let Some((index, t)) = best {
            let x = if t == tb { *xb } else { dense.eval(t) };
            return Some(Found { index, t, x });
        }
        t_prev = tj;
        g_prev = gj;
    }
    *gb = g_prev;
    None
}
