//! Guards that are polynomial along a step: an affine function of the state, on the dense
//! output (a quartic in the step fraction for Dormand-Prince, a cubic for the Hermite
//! interpolant), with every real root in the step isolated exactly (critical points from
//! the derivative, recursively; the sign between them), and a Bernstein-hull proof that a
//! step has no root at all.

use super::{Dense, State};
use smallvec::SmallVec;

/// Coefficients `c[k]` of `p(s) = sum c[k] s^k`, `s` in `[0, 1]` the fraction of the step.
pub type Poly = [f64; 5];

/// A sorted list of disjoint closed intervals of the unit step (inline up to 8: a quartic's
/// sign sets and their unions stay off the heap on the event search's path).
pub type Spans = SmallVec<[(f64, f64); 8]>;

impl Dense {
    /// The dense output as a polynomial in the step fraction `s` in `[0, 1]`:
    /// `x(s) = sum C[k] s^k` (degree 4 for Dormand-Prince, 3 for Hermite).
    pub fn power_coeffs(&self) -> [State; 5] {
        match *self {
            Dense::Dopri { ref r, .. } => {
                // y(s) = r0 + s r1 + s(1-s) r2 + s^2(1-s) r3 + s^2(1-s)^2 r4.
                [
                    r[0],
                    r[1] + r[2],
                    r[3] + r[4] - r[2],
                    -(r[3] + r[4] * 2.0),
                    r[4],
                ]
            }
            Dense::Hermite {
                h,
                ref y0,
                ref y1,
                ref f0,
                ref f1,
                ..
            } => {
                let (m0, m1) = (f0 * h, f1 * h);
                [
                    *y0,
                    m0,
                    (y1 - y0) * 3.0 - m0 * 2.0 - m1,
                    (y0 - y1) * 2.0 + m0 + m1,
                    State::zeros(),
                ]
            }
        }
    }
}

/// The polynomial of the affine function `w . x + c` along a step with power coefficients
/// `pc` ([`Dense::power_coeffs`]).
#[inline]
pub fn affine_poly(pc: &[State; 5], w: &State, c: f64) -> Poly {
    [
        w.dot(&pc[0]) + c,
        w.dot(&pc[1]),
        w.dot(&pc[2]),
        w.dot(&pc[3]),
        w.dot(&pc[4]),
    ]
}

/// `p(s)` by Horner.
#[inline]
pub fn eval(c: &Poly, s: f64) -> f64 {
    eval_slice(c, s)
}

/// Whether `p` keeps one strict sign on `[0, 1]`: all its Bernstein coefficients share it
/// (the polynomial lies in their convex hull). `Some(sign)` when proven, else `None`.
pub fn sign_on_unit(c: &Poly) -> Option<f64> {
    // Power basis to Bernstein basis of degree 4: b_i = sum_{k<=i} C(i,k)/C(4,k) c_k.
    const C4: [f64; 5] = [1.0, 4.0, 6.0, 4.0, 1.0];
    let binom = |i: usize, k: usize| -> f64 {
        const T: [[f64; 5]; 5] = [
            [1.0, 0.0, 0.0, 0.0, 0.0],
            [1.0, 1.0, 0.0, 0.0, 0.0],
            [1.0, 2.0, 1.0, 0.0, 0.0],
            [1.0, 3.0, 3.0, 1.0, 0.0],
            [1.0, 4.0, 6.0, 4.0, 1.0],
        ];
        T[i][k]
    };
    let mut sign = 0.0;
    for i in 0..5 {
        let b: f64 = (0..=i).map(|k| binom(i, k) / C4[k] * c[k]).sum();
        // A margin for the rounding of the conversion.
        let tol = 1e-14 * c.iter().map(|v| v.abs()).sum::<f64>();
        let s = if b > tol {
            1.0
        } else if b < -tol {
            -1.0
        } else {
            return None;
        };
        if sign == 0.0 {
            sign = s;
        } else if s != sign {
            return None;
        }
    }
    Some(sign)
}

/// The Chebyshev-Lobatto nodes of degree 4 on `[0, 1]`: `(1 - cos(k pi / 4)) / 2`.
pub const LOBATTO: [f64; 5] = [
    0.0,
    0.146_446_609_406_726_24,
    0.5,
    0.853_553_390_593_273_8,
    1.0,
];

/// The quartic through the values `v` of a smooth function at the [`LOBATTO`] nodes (power
/// basis in the fraction of the interval), and an estimate of its interpolation error. The
/// Chebyshev coefficients of a function analytic near the interval decay geometrically, and
/// the error is about the first ones dropped, `c5` and `c6`: each is estimated from the two
/// before it of its own parity (`|c5| ~ |c3| |c3 / c1|`, `|c6| ~ |c4| |c4 / c2|`, the ratio
/// at most 1; by parity, so that an even and an odd part of different sizes do not mix),
/// doubled, plus the rounding of the values.
pub fn lobatto_quartic(v: &[f64; 5]) -> (Poly, f64) {
    // Newton's divided differences, then the nested form expanded to the power basis.
    let x = LOBATTO;
    let mut d = *v;
    for j in 1..5 {
        for i in (j..5).rev() {
            d[i] = (d[i] - d[i - 1]) / (x[i] - x[i - j]);
        }
    }
    let mut p: Poly = [0.0; 5];
    for k in (0..5).rev() {
        // p <- p (s - x_k) + d_k
        let mut q = [0.0; 5];
        for i in 0..4 {
            q[i + 1] += p[i];
            q[i] -= p[i] * x[k];
        }
        q[0] += d[k];
        p = q;
    }
    // Chebyshev coefficients 3 and 4 from the values (DCT-I of order 4; the nodes run from
    // -1 to 1 in the Chebyshev variable, which flips the sign of the odd ones).
    let r = std::f64::consts::FRAC_1_SQRT_2;
    let c1 = 0.5 * (0.5 * v[0] + r * v[1] - r * v[3] - 0.5 * v[4]);
    let c2 = 0.5 * (0.5 * v[0] - v[2] + 0.5 * v[4]);
    let c3 = 0.5 * (0.5 * v[0] - r * v[1] + r * v[3] - 0.5 * v[4]);
    let c4 = 0.25 * (0.5 * v[0] - v[1] + v[2] - v[3] + 0.5 * v[4]);
    let next = |hi: f64, lo: f64| {
        let (hi, lo) = (hi.abs(), lo.abs());
        if hi < lo {
            hi * hi / lo
        } else {
            hi
        }
    };
    let scale = v.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    (
        p,
        2.0 * (next(c3, c1) + next(c4, c2)) + 16.0 * f64::EPSILON * scale,
    )
}

/// Degree of `c` (leading exact zeros dropped); `None` for the zero polynomial.
fn degree(c: &[f64]) -> Option<usize> {
    c.iter().rposition(|v| *v != 0.0)
}

fn eval_slice(c: &[f64], s: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, v| acc * s + v)
}

/// A root of `c` in `[a, b]` where `c(a)` and `c(b)` have strict opposite signs, to the
/// floating-point limit (bisection: the bracket stays valid whatever the rounding).
///
/// The bisection's result is fixed by the signs of `c` at its midpoints. Where those signs
/// are certain they need not be computed. `c` is monotone on `[a, b]` (between critical
/// points). On the side of `a`: if `c(a)` and `c(xl)` are both farther from zero than twice
/// the bound on Horner's rounding, with one sign, `c` keeps that sign on `[a, xl]` farther
/// from zero than the rounding, so every midpoint there has it and is taken without an
/// evaluation; likewise on the side of `b` beyond `xr`. `xl` and `xr` are placed a few
/// noise widths around an estimate of the root ([`root_estimate`]). The midpoints and the
/// decisions are the bisection's own, so the root is the same to the last bit; only the
/// midpoints near the root are evaluated.
fn bisect(c: &[f64], a: f64, b: f64, fa: f64, fb: f64) -> f64 {
    // Horner's rounding on [a, b]: |computed - exact| <= gamma_2d sum |c_k| |s|^k.
    let m_abs = a.abs().max(b.abs()).max(1.0);
    let scale: f64 = c
        .iter()
        .enumerate()
        .map(|(k, v)| v.abs() * m_abs.powi(k as i32))
        .sum();
    let err = 2.0 * (2 * c.len()) as f64 * f64::EPSILON * scale;
    let same = |f: f64, g: f64| (f < 0.0) == (g < 0.0);
    let (mut xl, mut xr) = (f64::NEG_INFINITY, f64::INFINITY);
    let (left, right) = (fa.abs() > err, fb.abs() > err);
    if left || right {
        let r = root_estimate(c, a, b, fa, fb);
        let slope = eval_derivative(c, r).abs();
        // A few widths of the noise band around the root, where |c| < err.
        let mut d = if slope > 0.0 {
            4.0 * err / slope
        } else {
            1e-13 * (b - a)
        };
        let (mut need_l, mut need_r) = (left, right);
        for _ in 0..4 {
            if !(d.is_finite() && d > 0.0) {
                break;
            }
            if need_l && r - d > a {
                let fl = eval_slice(c, r - d);
                if fl.abs() > err && same(fl, fa) {
                    xl = r - d;
                    need_l = false;
                }
            }
            if need_r && r + d < b {
                let fr = eval_slice(c, r + d);
                if fr.abs() > err && same(fr, fb) {
                    xr = r + d;
                    need_r = false;
                }
            }
            if !need_l && !need_r {
                break;
            }
            d *= 16.0;
        }
    }
    bisect_outside(c, a, b, fa, xl, xr)
}

/// The bisection of [`bisect`], taking the midpoints up to `xl` to the side of `a` and
/// those from `xr` to the side of `b` without evaluating them (infinite bounds: the plain
/// bisection).
fn bisect_outside(c: &[f64], mut a: f64, mut b: f64, mut fa: f64, xl: f64, xr: f64) -> f64 {
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if m <= a || m >= b {
            break;
        }
        // Certain signs: that of `a` up to xl, that of `b` from xr.
        if m <= xl {
            a = m;
            continue;
        }
        if m >= xr {
            b = m;
            continue;
        }
        let fm = eval_slice(c, m);
        if fm == 0.0 {
            return m;
        }
        if (fm < 0.0) == (fa < 0.0) {
            a = m;
            fa = fm;
        } else {
            b = m;
        }
    }
    // The end on the far side of the sign change (where the sign has changed).
    b
}

/// `c'(s)` by Horner.
fn eval_derivative(c: &[f64], s: f64) -> f64 {
    c.iter()
        .enumerate()
        .skip(1)
        .rev()
        .fold(0.0, |acc, (k, v)| acc * s + k as f64 * v)
}

/// An estimate of the root of `c` in `[a, b]` (values `fa`, `fb` of strict opposite
/// signs) by the Illinois variant of false position; only a guess for [`bisect`], which
/// certifies what it uses of it.
fn root_estimate(c: &[f64], mut a: f64, mut b: f64, mut fa: f64, mut fb: f64) -> f64 {
    let mut side = 0i8;
    let mut r = 0.5 * (a + b);
    for _ in 0..40 {
        r = (a * fb - b * fa) / (fb - fa);
        if !(r > a && r < b) {
            r = 0.5 * (a + b);
        }
        let fr = eval_slice(c, r);
        if fr == 0.0 || (b - a) <= 1e-15 * a.abs().max(b.abs()).max(1.0) {
            break;
        }
        if (fr < 0.0) == (fa < 0.0) {
            a = r;
            fa = fr;
            if side == -1 {
                fb *= 0.5;
            }
            side = -1;
        } else {
            b = r;
            fb = fr;
            if side == 1 {
                fa *= 0.5;
            }
            side = 1;
        }
        if fr.abs() <= 1e-17 * (fa.abs() + fb.abs()) {
            break;
        }
    }
    r
}

/// Highest degree [`roots`] takes: the dense outputs' quartics (and their derivatives).
const MAX_DEGREE: usize = 4;
/// Roots one call can report: one per monotone piece or piece end, at most degree + 1.
pub(crate) const MAX_ROOTS: usize = MAX_DEGREE + 1;

/// Every real root of `c` in `[lo, hi]`, sorted (a double root at an extremum that reaches
/// zero exactly is one root). Recursion on the derivative: between consecutive critical
/// points `c` is monotone, with at most one root, found by bisection. `c` has degree at
/// most [`MAX_DEGREE`].
pub fn roots(c: &[f64], lo: f64, hi: f64, out: &mut Vec<f64>) {
    let mut r = [0.0; MAX_ROOTS];
    let n = roots_into(c, lo, hi, &mut r);
    out.extend_from_slice(&r[..n]);
}

/// [`roots`] into a fixed array (no allocation on this hot path); returns the count.
pub(crate) fn roots_into(c: &[f64], lo: f64, hi: f64, out: &mut [f64; MAX_ROOTS]) -> usize {
    let Some(d) = degree(c) else {
        return 0;
    };
    if d == 0 {
        return 0;
    }
    assert!(d <= MAX_DEGREE, "roots of a polynomial of degree {d}");
    let c = &c[..=d];
    let mut pts = [0.0; MAX_ROOTS];
    let mut np = 0;
    pts[np] = lo;
    np += 1;
    if d >= 2 {
        let mut dc = [0.0; MAX_DEGREE];
        for k in 1..=d {
            dc[k - 1] = k as f64 * c[k];
        }
        // A derivative of one sign on [0, 1] by the Bernstein hull has no root there in its
        // floating-point values either (the hull's margin is far above Horner's rounding):
        // no critical points, found without isolating them.
        let monotone = lo == 0.0 && hi == 1.0 && {
            let mut q = [0.0; 5];
            q[..d].copy_from_slice(&dc[..d]);
            sign_on_unit(&q).is_some()
        };
        if !monotone {
            let mut crit = [0.0; MAX_ROOTS];
            let nc = roots_into(&dc[..d], lo, hi, &mut crit);
            for &s in &crit[..nc] {
                if s > lo && s < hi {
                    pts[np] = s;
                    np += 1;
                }
            }
        }
    }
    pts[np] = hi;
    np += 1;
    let mut n = 0;
    let mut last: Option<f64> = None;
    let mut push = |s: f64, out: &mut [f64; MAX_ROOTS], n: &mut usize| {
        if last != Some(s) {
            out[*n] = s;
            *n += 1;
            last = Some(s);
        }
    };
    let mut fa = eval_slice(c, pts[0]);
    for w in pts[..np].windows(2) {
        let (a, b) = (w[0], w[1]);
        let fb = eval_slice(c, b);
        if fa == 0.0 {
            push(a, out, &mut n);
        }
        if (fa < 0.0 && fb > 0.0) || (fa > 0.0 && fb < 0.0) {
            push(bisect(c, a, b, fa, fb), out, &mut n);
        }
        fa = fb;
    }
    if fa == 0.0 {
        push(hi, out, &mut n);
    }
    n
}

/// Sign of `p` just after `s = 0` when `p(0)` is treated as zero: the sign of its first
/// non-zero derivative there (0 for the zero polynomial).
pub fn sign_after_start(c: &Poly) -> f64 {
    c[1..]
        .iter()
        .find(|v| **v != 0.0)
        .map_or(0.0, |v| v.signum())
}

/// The closed subsets of `[0, 1]` where `p >= 0` (`up`) and where `p <= 0` (`down`), as
/// sorted disjoint intervals (a root is in both; a touch of zero is a point interval).
///
/// A start within `zero` of zero is on zero: its side is that of the first non-zero
/// derivative ([`sign_after_start`]), and roots while `|p|` stays within `zero` of the
/// start are rounding, not crossings.
pub fn sign_sets(c: &Poly, zero: f64, up: &mut Spans, down: &mut Spans) {
    let mut found = [0.0; MAX_ROOTS];
    let n = roots_into(c, 0.0, 1.0, &mut found);
    let mut rs = &found[..n];
    let mut first_sign = None;
    if c[0].abs() <= zero {
        first_sign = Some(sign_after_start(c));
        while let Some(&r) = rs.first() {
            if r == 0.0 || eval(c, 0.5 * r).abs() <= zero {
                rs = &rs[1..];
            } else {
                break;
            }
        }
    }
    let mut pts: SmallVec<[f64; MAX_ROOTS + 2]> = SmallVec::new();
    pts.push(0.0);
    pts.extend(rs.iter().copied().filter(|r| *r > 0.0 && *r < 1.0));
    pts.push(1.0);
    let push = |set: &mut Spans, a: f64, b: f64| match set.last_mut() {
        Some(last) if last.1 >= a => last.1 = last.1.max(b),
        _ => set.push((a, b)),
    };
    // Roots (and the ends when p is zero there) belong to both sets.
    let on_zero = |s: f64| rs.contains(&s);
    for (k, w) in pts.windows(2).enumerate() {
        let (a, b) = (w[0], w[1]);
        let sign = match (k, first_sign) {
            (0, Some(s)) => s,
            _ => eval(c, 0.5 * (a + b)).signum(),
        };
        if (k == 0 && first_sign.is_some()) || on_zero(a) {
            push(up, a, a);
            push(down, a, a);
        }
        if sign >= 0.0 {
            push(up, a, b);
        }
        if sign <= 0.0 {
            push(down, a, b);
        }
        if on_zero(b) {
            push(up, b, b);
            push(down, b, b);
        }
    }
}

/// Union of two sorted lists of disjoint closed intervals.
pub fn union(a: &[(f64, f64)], b: &[(f64, f64)]) -> Spans {
    let mut all: SmallVec<[(f64, f64); 16]> = a.iter().chain(b).copied().collect();
    all.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut out = Spans::new();
    for (lo, hi) in all {
        match out.last_mut() {
            Some(last) if last.1 >= lo => last.1 = last.1.max(hi),
            _ => out.push((lo, hi)),
        }
    }
    out
}

/// Intersection of two sorted lists of disjoint closed intervals.
pub fn intersection(a: &[(f64, f64)], b: &[(f64, f64)]) -> Spans {
    let (mut i, mut j) = (0, 0);
    let mut out = Spans::new();
    while i < a.len() && j < b.len() {
        let lo = a[i].0.max(b[j].0);
        let hi = a[i].1.min(b[j].1);
        if lo <= hi {
            out.push((lo, hi));
        }
        if a[i].1 < b[j].1 {
            i += 1;
        } else {
            j += 1;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bisection_skipping_certain_midpoints_gives_the_plain_bisections_bits() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut checked = 0;
        for case in 0..20_000 {
            // Quartics through a root in [0, 1]: well scaled, near-double, and on zero at
            // the start (the guards just after an event), at scales from 1e-9 to 1e3.
            let scale = 10f64.powf(rng.gen_range(-9.0..3.0));
            let r0: f64 = match case % 3 {
                0 => rng.gen_range(0.0..1.0),
                1 => rng.gen_range(0.0..1e-12),
                _ => 0.5 + rng.gen_range(-1e-9..1e-9),
            };
            let k: [f64; 4] = std::array::from_fn(|_| rng.gen_range(-2.0..2.0));
            // (s - r0) (k0 + k1 s + k2 s^2 + k3 s^3) * scale
            let mut c = [0.0; 5];
            for (i, ki) in k.iter().enumerate() {
                c[i + 1] += ki * scale;
                c[i] -= r0 * ki * scale;
            }
            let mut out = [0.0; MAX_ROOTS];
            let n = roots_into(&c, 0.0, 1.0, &mut out);
            // Every bracket the roots came from, bisected both ways.
            let mut pts = vec![0.0];
            let dc: Vec<f64> = (1..5).map(|j| j as f64 * c[j]).collect();
            let mut crit = Vec::new();
            roots(&dc, 0.0, 1.0, &mut crit);
            pts.extend(crit.into_iter().filter(|s| *s > 0.0 && *s < 1.0));
            pts.push(1.0);
            for w in pts.windows(2) {
                let (fa, fb) = (eval_slice(&c, w[0]), eval_slice(&c, w[1]));
                if (fa < 0.0 && fb > 0.0) || (fa > 0.0 && fb < 0.0) {
                    let fast = bisect(&c, w[0], w[1], fa, fb);
                    let plain =
                        bisect_outside(&c, w[0], w[1], fa, f64::NEG_INFINITY, f64::INFINITY);
                    assert_eq!(
                        fast.to_bits(),
                        plain.to_bits(),
                        "case {case}: {c:?} on {w:?}"
                    );
                    assert!(out[..n].contains(&fast), "case {case}: {c:?}");
                    checked += 1;
                }
            }
        }
        assert!(checked > 15_000, "{checked} brackets");
    }

    #[test]
    fn roots_of_a_quartic_with_four_roots_in_the_unit_interval() {
        // (s - 0.1)(s - 0.3)(s - 0.35)(s - 0.9)
        let r = [0.1, 0.3, 0.35, 0.9];
        let e1: f64 = r.iter().sum();
        let e2 = r[0] * r[1] + r[0] * r[2] + r[0] * r[3] + r[1] * r[2] + r[1] * r[3] + r[2] * r[3];
        let e3 = r[0] * r[1] * r[2] + r[0] * r[1] * r[3] + r[0] * r[2] * r[3] + r[1] * r[2] * r[3];
        let e4: f64 = r.iter().product();
        let c = [e4, -e3, e2, -e1, 1.0];
        let mut out = Vec::new();
        roots(&c, 0.0, 1.0, &mut out);
        assert_eq!(out.len(), 4, "{out:?}");
        for (a, b) in out.iter().zip(&r) {
            assert!((a - b).abs() < 1e-12, "{out:?}");
        }
        assert_eq!(sign_on_unit(&c), None);
    }

    #[test]
    fn a_shallow_graze_between_two_close_roots_is_found() {
        // -(s - 0.5)^2 + 1e-12: two roots 1e-6 apart around 0.5.
        let c = [-0.25 + 1e-12, 1.0, -1.0, 0.0, 0.0];
        let mut out = Vec::new();
        roots(&c, 0.0, 1.0, &mut out);
        assert_eq!(out.len(), 2, "{out:?}");
        assert!((out[0] - (0.5 - 1e-6)).abs() < 1e-9 && (out[1] - (0.5 + 1e-6)).abs() < 1e-9);
        let (mut up, mut down) = (Spans::new(), Spans::new());
        sign_sets(&c, 1e-13, &mut up, &mut down);
        assert_eq!(up.len(), 1, "{up:?}");
        assert!((up[0].0 - out[0]).abs() < 1e-15 && (up[0].1 - out[1]).abs() < 1e-15);
        assert_eq!(down[..], [(0.0, out[0]), (out[1], 1.0)]);
    }

    #[test]
    fn a_start_on_zero_takes_the_side_of_its_derivative() {
        // p(s) = 1e-15 - s (on zero at the start, falling): no crossing at the start.
        let (mut up, mut down) = (Spans::new(), Spans::new());
        sign_sets(&[1e-15, -1.0, 0.0, 0.0, 0.0], 1e-13, &mut up, &mut down);
        assert_eq!(up[..], [(0.0, 0.0)]);
        assert_eq!(down[..], [(0.0, 1.0)]);
        // Touching zero from below at s = 0.5: a point of the up set.
        let (mut up, mut down) = (Spans::new(), Spans::new());
        sign_sets(&[-0.25, 1.0, -1.0, 0.0, 0.0], 1e-13, &mut up, &mut down);
        assert_eq!(up[..], [(0.5, 0.5)]);
        assert_eq!(down[..], [(0.0, 1.0)]);
        assert_eq!(
            intersection(&[(0.0, 0.4), (0.6, 1.0)], &[(0.3, 0.7)])[..],
            [(0.3, 0.4), (0.6, 0.7)]
        );
        assert_eq!(
            union(&[(0.0, 0.4)], &[(0.3, 0.7), (0.9, 1.0)])[..],
            [(0.0, 0.7), (0.9, 1.0)]
        );
    }

    #[test]
    fn lobatto_quartic_interpolates_and_estimates_its_error() {
        // A quartic is reproduced (its error estimate is its own top coefficients).
        let q = |s: f64| 0.3 - 1.2 * s + 0.7 * s * s - 0.2 * s.powi(3) + 0.05 * s.powi(4);
        let v = LOBATTO.map(q);
        let (p, _) = lobatto_quartic(&v);
        for (a, b) in p.iter().zip([0.3, -1.2, 0.7, -0.2, 0.05]) {
            assert!((a - b).abs() < 1e-13, "{p:?}");
        }
        // A smooth function: the estimate bounds the true error, and is not far above it.
        for w in [0.05, 0.5, 2.0, 6.0] {
            let f = |s: f64| (w * s).sin() + 0.1 * (1.3 * w * s).cos();
            let (p, e) = lobatto_quartic(&LOBATTO.map(f));
            let err = (0..=200)
                .map(|j| {
                    let s = j as f64 / 200.0;
                    (eval(&p, s) - f(s)).abs()
                })
                .fold(0.0, f64::max);
            assert!(err <= e, "w {w}: error {err:e} above the estimate {e:e}");
            assert!(
                e < 100.0 * err.max(1e-15),
                "w {w}: estimate {e:e}, error {err:e}"
            );
        }
    }

    #[test]
    fn bernstein_hull_proves_a_sign_and_refuses_a_root() {
        assert_eq!(sign_on_unit(&[1.0, -0.5, 0.1, 0.0, 0.0]), Some(1.0));
        assert_eq!(sign_on_unit(&[-0.25 + 1e-12, 1.0, -1.0, 0.0, 0.0]), None);
        assert_eq!(sign_on_unit(&[-1.0, 0.2, 0.1, 0.0, 0.0]), Some(-1.0));
    }

    #[test]
    fn dense_polynomials_match_the_interpolants() {
        let mut r = [State::zeros(); 5];
        for (k, rk) in r.iter_mut().enumerate() {
            for i in 0..4 {
                rk[i] = (k as f64 + 1.0) * 0.3 - i as f64 * 0.7 + (k * i) as f64 * 0.11;
            }
        }
        let dopri = Dense::Dopri { t0: 2.0, h: 0.5, r };
        let mut y0 = State::zeros();
        let mut y1 = State::zeros();
        let mut f0 = State::zeros();
        let mut f1 = State::zeros();
        for i in 0..4 {
            y0[i] = 0.1 * i as f64;
            y1[i] = -0.3 + 0.2 * i as f64;
            f0[i] = 1.0 - 0.5 * i as f64;
            f1[i] = 0.25 * i as f64;
        }
        let herm = Dense::Hermite {
            t0: 2.0,
            h: 0.5,
            y0,
            y1,
            f0,
            f1,
        };
        let mut w = State::zeros();
        w[2] = 2.0;
        w[3] = -0.5;
        let f = |x: &State| w.dot(x) + 0.125;
        for d in [dopri, herm] {
            let c = affine_poly(&d.power_coeffs(), &w, 0.125);
            for j in 0..=10 {
                let s = j as f64 / 10.0;
                let want = f(&d.eval(2.0 + 0.5 * s));
                assert!((eval(&c, s) - want).abs() < 1e-12, "{d:?} at {s}");
            }
        }
    }
}
