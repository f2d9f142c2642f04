//! Rigorous enclosures of a guard along part of a step: the arithmetic the event search uses
//! to prove that a guard that is not affine in the state has no root on an interval of the
//! dense output.
//!
//! An [`Enclosure`] is a first-order Taylor form in one variable: the set of functions
//! `c + l e + d(e)` of `e` in `[-1, 1]` with `|d(e)| <= r` (`e` is the time on the interval,
//! scaled to `[-1, 1]`). Sums and products keep the linear part exactly and move what is of
//! second order into `r`; a smooth function `f` is linearised at `c`, with `r` growing by
//! `M1 r + M2 l^2 / 2`, where `M1` and `M2` bound `|f'|` and `|f''|` on the argument's range.
//! So the width of an enclosure shrinks with the square of the interval where the guard turns
//! (a graze), and linearly elsewhere: bisection proves a graze of depth `d` absent once the
//! intervals are about `sqrt(d)` wide, not `d`.
//!
//! Every operation's floating-point rounding is added to `r` (a relative `4 eps` of each
//! computed coefficient, `r` itself rounded up), and the elementary functions `sin`, `cos`,
//! `tanh` are taken as accurate to 4 ulps (the platform's libm is within 1). Anything that
//! cannot be bounded (a division by a range containing zero, a term the type cannot see into,
//! a non-finite value) gives the unbounded enclosure, which proves nothing.
//!
//! No interval crate is used: inari, the Rust interval crate with rigorous elementary functions,
//! needs a Haswell-specific build and GMP/MPFR for `sin`/`cos`, and interval arithmetic alone
//! would lose the second-order width that makes short grazes cheap to prove absent.
//!
//! The physics is written once, generic over [`Real`] (implemented by `f64` and by
//! [`Enclosure`]): the `f64` instance is the right-hand side and the guards the integrator
//! evaluates (bit for bit the code it was before), the [`Enclosure`] instance the guards'
//! enclosures.

use super::NX_MAX;
use nalgebra::SVector;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// A state whose entries are `T`.
pub type StateOf<T> = SVector<T, NX_MAX>;

/// The number types the physics is generic over: `f64` (evaluation) and [`Enclosure`]
/// (rigorous bounds along an interval of a step).
pub trait Real:
    Copy
    + std::fmt::Debug
    + PartialEq
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    /// A constant.
    fn cst(v: f64) -> Self;
    /// Sine.
    fn sin(self) -> Self;
    /// Cosine.
    fn cos(self) -> Self;
    /// Hyperbolic tangent.
    fn tanh(self) -> Self;
    /// Absolute value.
    fn abs(self) -> Self;
    /// The larger of two (`f64::max`).
    fn max(self, o: Self) -> Self;
    /// The deadzone `alpha - a2` above `a2`, `alpha + a2` below `-a2`, 0 between
    /// ([`crate::effects::band::deadzone`]).
    fn deadzone(self, a2: f64) -> Self;
    /// A function of the state the type cannot see into (an effect defined outside the
    /// library): evaluated for `f64`, unbounded for an enclosure.
    fn opaque(x: &StateOf<Self>, f: impl FnOnce(&StateOf<f64>) -> f64) -> Self;
}

thread_local! {
    /// The last argument of [`Real::sin`] for `f64` on this thread (as bits) and its sine.
    static LAST_SIN: std::cell::Cell<(u64, f64)> = const { std::cell::Cell::new((0, 0.0)) };
}

impl Real for f64 {
    #[inline(always)]
    fn cst(v: f64) -> f64 {
        v
    }
    /// The sine, remembered for the last argument on each thread: the ball's angle is
    /// constant while a band holds it (and zero inside Omega's deadzone), so on a band fit
    /// two thirds of the calls repeat the argument of the one before (4 % of a fit's time
    /// saved). The value is `f64::sin`'s, to the bit.
    #[inline(always)]
    fn sin(self) -> f64 {
        LAST_SIN.with(|m| {
            let (a, v) = m.get();
            if a == self.to_bits() {
                v
            } else {
                let v = f64::sin(self);
                m.set((self.to_bits(), v));
                v
            }
        })
    }
    #[inline(always)]
    fn cos(self) -> f64 {
        f64::cos(self)
    }
    #[inline(always)]
    fn tanh(self) -> f64 {
        f64::tanh(self)
    }
    #[inline(always)]
    fn abs(self) -> f64 {
        f64::abs(self)
    }
    #[inline(always)]
    fn max(self, o: f64) -> f64 {
        f64::max(self, o)
    }
    #[inline(always)]
    fn deadzone(self, a2: f64) -> f64 {
        crate::effects::band::deadzone(self, a2)
    }
    #[inline(always)]
    fn opaque(x: &StateOf<f64>, f: impl FnOnce(&StateOf<f64>) -> f64) -> f64 {
        f(x)
    }
}

/// Relative rounding allowance of one computed coefficient.
const ROUND: f64 = 4.0 * f64::EPSILON;
/// Absolute allowance for underflow.
const TINY: f64 = 1e-300;
/// Error allowance of the platform's `sin`, `cos`, `tanh` (relative).
const LIBM: f64 = 4.0 * f64::EPSILON;

/// Round a non-negative bound up (a relative allowance plus an absolute one).
#[inline]
fn up(v: f64) -> f64 {
    v * (1.0 + ROUND) + TINY
}

/// A first-order Taylor form on `e` in `[-1, 1]`: the functions `c + l e + d(e)`,
/// `|d| <= r` (see the module's documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Enclosure {
    /// Value at the interval's midpoint (`e = 0`).
    pub c: f64,
    /// Linear coefficient (per unit of `e`).
    pub l: f64,
    /// Bound on the rest (non-negative; infinite: unbounded).
    pub r: f64,
}

impl Enclosure {
    /// The unbounded enclosure.
    pub const UNBOUNDED: Enclosure = Enclosure {
        c: 0.0,
        l: 0.0,
        r: f64::INFINITY,
    };

    /// `c + l e` exactly (the rest 0).
    pub fn affine(c: f64, l: f64) -> Enclosure {
        Enclosure { c, l, r: 0.0 }.checked()
    }

    /// Every value in `[lo, hi]` (no linear part).
    pub fn hull(lo: f64, hi: f64) -> Enclosure {
        let c = 0.5 * lo + 0.5 * hi;
        let r = up((hi - c).max(c - lo));
        Enclosure { c, l: 0.0, r }.checked()
    }

    /// The unbounded enclosure unless every part is finite.
    #[inline]
    fn checked(self) -> Enclosure {
        if self.c.is_finite() && self.l.is_finite() && self.r.is_finite() {
            self
        } else {
            Enclosure::UNBOUNDED
        }
    }

    /// Whether it bounds nothing.
    pub fn is_unbounded(&self) -> bool {
        !self.r.is_finite()
    }

    /// `Some(self)` unless it bounds nothing.
    pub fn bounded(self) -> Option<Enclosure> {
        (!self.is_unbounded()).then_some(self)
    }

    /// The range `[lo, hi]` of every function in the set, rounded outwards.
    pub fn range(&self) -> (f64, f64) {
        if self.is_unbounded() {
            return (f64::NEG_INFINITY, f64::INFINITY);
        }
        let w = up(self.l.abs() + self.r);
        let lo = self.c - w;
        let hi = self.c + w;
        (
            lo - (lo.abs() * f64::EPSILON + TINY),
            hi + (hi.abs() * f64::EPSILON + TINY),
        )
    }

    /// Whether 0 is outside the range: the guard has no root on the interval.
    pub fn excludes_zero(&self) -> bool {
        let (lo, hi) = self.range();
        lo > 0.0 || hi < 0.0
    }

    /// `f(self)` for a smooth `f` with `f(c) = fc`, `f'(c) = d1`, `|f'| <= m1` and
    /// `|f''| <= m2` on the range, `fc` and `d1` computed to the relative accuracy `acc`.
    fn smooth(self, fc: f64, d1: f64, m1: f64, m2: f64, acc: f64) -> Enclosure {
        if self.is_unbounded() {
            return Enclosure::UNBOUNDED;
        }
        let l = d1 * self.l;
        let r = up(m1 * self.r
            + 0.5 * m2 * self.l * self.l
            + acc * fc.abs()
            + (acc + ROUND) * l.abs()
            + TINY);
        Enclosure { c: fc, l, r }.checked()
    }

    /// `1 / self`; unbounded when the range contains 0.
    fn recip(self) -> Enclosure {
        let (lo, hi) = self.range();
        if !(lo > 0.0 || hi < 0.0) {
            return Enclosure::UNBOUNDED;
        }
        let m = lo.abs().min(hi.abs());
        let fc = 1.0 / self.c;
        self.smooth(fc, -fc * fc, 1.0 / (m * m), 2.0 / (m * m * m), ROUND)
    }
}

impl Add for Enclosure {
    type Output = Enclosure;
    #[inline]
    fn add(self, o: Enclosure) -> Enclosure {
        let c = self.c + o.c;
        let l = self.l + o.l;
        Enclosure {
            c,
            l,
            r: up(self.r + o.r + ROUND * (c.abs() + l.abs())),
        }
        .checked()
    }
}

impl Neg for Enclosure {
    type Output = Enclosure;
    #[inline]
    fn neg(self) -> Enclosure {
        Enclosure {
            c: -self.c,
            l: -self.l,
            r: self.r,
        }
    }
}

impl Sub for Enclosure {
    type Output = Enclosure;
    #[inline]
    fn sub(self, o: Enclosure) -> Enclosure {
        self + (-o)
    }
}

impl Mul for Enclosure {
    type Output = Enclosure;
    #[inline]
    fn mul(self, o: Enclosure) -> Enclosure {
        if self.is_unbounded() || o.is_unbounded() {
            return Enclosure::UNBOUNDED;
        }
        // (c1 + l1 e + d1)(c2 + l2 e + d2): l1 l2 e^2 lies in l1 l2 [0, 1], centred at half.
        let ll = self.l * o.l;
        let c = self.c * o.c + 0.5 * ll;
        let l = self.c * o.l + o.c * self.l;
        let r = 0.5 * ll.abs()
            + (self.c.abs() + self.l.abs()) * o.r
            + (o.c.abs() + o.l.abs()) * self.r
            + self.r * o.r
            + ROUND
                * ((self.c * o.c).abs() + ll.abs() + (self.c * o.l).abs() + (o.c * self.l).abs());
        Enclosure { c, l, r: up(r) }.checked()
    }
}

impl Div for Enclosure {
    type Output = Enclosure;
    #[inline]
    fn div(self, o: Enclosure) -> Enclosure {
        self * o.recip()
    }
}

impl Add<f64> for Enclosure {
    type Output = Enclosure;
    #[inline]
    fn add(self, k: f64) -> Enclosure {
        let c = self.c + k;
        Enclosure {
            c,
            l: self.l,
            r: up(self.r + ROUND * c.abs()),
        }
        .checked()
    }
}

impl Sub<f64> for Enclosure {
    type Output = Enclosure;
    #[inline]
    fn sub(self, k: f64) -> Enclosure {
        self + (-k)
    }
}

impl Mul<f64> for Enclosure {
    type Output = Enclosure;
    #[inline]
    fn mul(self, k: f64) -> Enclosure {
        let c = self.c * k;
        let l = self.l * k;
        Enclosure {
            c,
            l,
            r: up(self.r * k.abs() + ROUND * (c.abs() + l.abs())),
        }
        .checked()
    }
}

impl Div<f64> for Enclosure {
    type Output = Enclosure;
    #[inline]
    fn div(self, k: f64) -> Enclosure {
        if k == 0.0 || !k.is_finite() {
            return Enclosure::UNBOUNDED;
        }
        let c = self.c / k;
        let l = self.l / k;
        Enclosure {
            c,
            l,
            r: up(self.r / k.abs() + ROUND * (c.abs() + l.abs())),
        }
        .checked()
    }
}

impl Real for Enclosure {
    fn cst(v: f64) -> Enclosure {
        Enclosure::affine(v, 0.0)
    }
    fn sin(self) -> Enclosure {
        self.smooth(self.c.sin(), self.c.cos(), 1.0, 1.0, LIBM)
    }
    fn cos(self) -> Enclosure {
        self.smooth(self.c.cos(), -self.c.sin(), 1.0, 1.0, LIBM)
    }
    fn tanh(self) -> Enclosure {
        let t = self.c.tanh();
        // |tanh''| <= 4 / (3 sqrt 3) = 0.7698.
        self.smooth(t, 1.0 - t * t, 1.0, 0.77, LIBM)
    }
    fn abs(self) -> Enclosure {
        let (lo, hi) = self.range();
        if lo >= 0.0 {
            self
        } else if hi <= 0.0 {
            -self
        } else {
            Enclosure::hull(0.0, (-lo).max(hi))
        }
    }
    fn max(self, o: Enclosure) -> Enclosure {
        let ((al, ah), (bl, bh)) = (self.range(), o.range());
        if al >= bh {
            self
        } else if bl >= ah {
            o
        } else if self.is_unbounded() || o.is_unbounded() {
            Enclosure::UNBOUNDED
        } else {
            Enclosure::hull(al.max(bl), ah.max(bh))
        }
    }
    fn deadzone(self, a2: f64) -> Enclosure {
        let (lo, hi) = self.range();
        if lo > a2 {
            self - a2
        } else if hi < -a2 {
            self + a2
        } else if lo >= -a2 && hi <= a2 {
            Enclosure::cst(0.0)
        } else if self.is_unbounded() {
            Enclosure::UNBOUNDED
        } else {
            // Non-decreasing and 1-Lipschitz: its range is that of its ends.
            let dz = |a: f64| crate::effects::band::deadzone(a, a2);
            let (a, b) = (dz(lo), dz(hi));
            Enclosure::hull(a - (a.abs() * ROUND + TINY), b + (b.abs() * ROUND + TINY))
        }
    }
    fn opaque(_x: &StateOf<Enclosure>, _f: impl FnOnce(&StateOf<f64>) -> f64) -> Enclosure {
        Enclosure::UNBOUNDED
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A random enclosure and a function it contains (its value at each `e`).
    fn random(rng: &mut ChaCha8Rng) -> (Enclosure, [f64; 3]) {
        let c = rng.gen_range(-3.0..3.0);
        let l = rng.gen_range(-1.0..1.0) * 10f64.powi(rng.gen_range(-6..1));
        let r = if rng.gen_bool(0.5) {
            0.0
        } else {
            rng.gen_range(0.0..0.1)
        };
        // The member: c + l e + d(e), d a smooth function of e within r.
        let a = rng.gen_range(-1.0..1.0);
        let b = rng.gen_range(0.5..5.0);
        (Enclosure { c, l, r }, [a, b, r])
    }

    fn member(e: &(Enclosure, [f64; 3]), t: f64) -> f64 {
        let (x, [a, b, r]) = *e;
        x.c + x.l * t + r * (a * (b * t).sin()).clamp(-1.0, 1.0)
    }

    /// Whether `v`, computed in floating point from operands of magnitude up to `m`, is in
    /// the enclosure (of the exact result) up to the reference's own rounding.
    fn contains(x: &Enclosure, v: f64, m: f64) -> bool {
        let (lo, hi) = x.range();
        let slack = 4.0 * f64::EPSILON * (m + v.abs());
        lo - slack <= v && v <= hi + slack
    }

    #[test]
    fn test_the_remembered_sine_is_the_sine_to_the_bit() {
        // Repeats (the memo's hits), signed zeros, a NaN and large arguments, on this thread
        // and on another one (each thread remembers its own last argument).
        let args = [
            0.0,
            0.0,
            -0.0,
            0.0031,
            0.0031,
            -0.0031,
            1e-300,
            1e-300,
            1.5,
            1.5,
            0.0,
            1e6,
            1e6,
            -2.75,
            f64::NAN,
            f64::NAN,
            0.0031,
            f64::INFINITY,
        ];
        let check = move || {
            for &a in &args {
                let (got, want) = (<f64 as Real>::sin(a), f64::sin(a));
                assert_eq!(
                    got.to_bits(),
                    want.to_bits(),
                    "sin({a:e}): {got:e} against {want:e}"
                );
            }
        };
        check();
        std::thread::spawn(check).join().expect("other thread");
        check();
    }

    /// Every operation's result contains the function computed pointwise from members of
    /// its arguments, at every point of the interval (50,000 random cases).
    #[test]
    fn test_every_operation_contains_its_pointwise_result() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for case in 0..50_000 {
            let a = random(&mut rng);
            let b = random(&mut rng);
            let k = rng.gen_range(-5.0..5.0);
            let a2 = rng.gen_range(0.0..2.0);
            let ops: [(&str, Enclosure, fn(f64, f64, f64, f64) -> f64); 14] = [
                ("add", a.0 + b.0, |x, y, _, _| x + y),
                ("sub", a.0 - b.0, |x, y, _, _| x - y),
                ("mul", a.0 * b.0, |x, y, _, _| x * y),
                ("div", a.0 / b.0, |x, y, _, _| x / y),
                ("addk", a.0 + k, |x, _, k, _| x + k),
                ("mulk", a.0 * k, |x, _, k, _| x * k),
                ("divk", a.0 / k, |x, _, k, _| x / k),
                ("sin", a.0.sin(), |x, _, _, _| x.sin()),
                ("cos", (a.0 * 3.0).cos(), |x, _, _, _| (x * 3.0).cos()),
                ("tanh", (a.0 * 2.0).tanh(), |x, _, _, _| (x * 2.0).tanh()),
                ("abs", a.0.abs(), |x, _, _, _| x.abs()),
                ("deadzone", a.0.deadzone(a2), |x, _, _, a2| {
                    crate::effects::band::deadzone(x, a2)
                }),
                ("x|x|", a.0 * a.0.abs(), |x, _, _, _| x * x.abs()),
                ("max", a.0.max(b.0), |x, y, _, _| x.max(y)),
            ];
            for (name, z, f) in ops {
                if z.is_unbounded() {
                    continue;
                }
                for j in 0..=20 {
                    let t = -1.0 + 0.1 * j as f64;
                    let (x, y) = (member(&a, t), member(&b, t));
                    let v = f(x, y, k, a2);
                    assert!(
                        contains(&z, v, x.abs() + y.abs() + k.abs() + a2),
                        "case {case} {name}: {v} at e = {t} outside {:?} ({z:?}; a {:?}, b {:?})",
                        z.range(),
                        a.0,
                        b.0
                    );
                }
            }
        }
    }

    /// The width of a product shrinks with the square of the interval where the linear
    /// parts vanish (a graze), and a range containing 0 cannot be inverted.
    #[test]
    fn test_second_order_width_and_unbounded_cases() {
        // x(e) = 1 + w e on an interval of half-width w: x^2 - 1 has width ~ 4 w.
        for w in [1e-2, 1e-4, 1e-6] {
            let x = Enclosure::affine(1.0, w);
            let g = x * x - 1.0;
            let (lo, hi) = g.range();
            assert!(hi - lo < 4.0 * w + 2.0 * w * w + 1e-14, "{w}: {lo} {hi}");
            // A parabola at its turning point, 1e-3 above zero: cos(x) near x = pi with a
            // half-width of 1e-2 stays within 1e-4 of -1, so cos + 1 - 1e-3 < 0 is proven.
            let y = Enclosure::affine(std::f64::consts::PI, 1e-2).cos() + (1.0 - 1e-3);
            assert!(y.range().1 < 0.0, "{:?}", y.range());
        }
        let z = Enclosure::affine(0.0, 1.0);
        assert!((Enclosure::cst(1.0) / z).is_unbounded());
        assert!((Enclosure::affine(f64::NAN, 0.0)).is_unbounded());
        assert!(!Enclosure::UNBOUNDED.excludes_zero());
        assert!(Enclosure::hull(1.0, 2.0).excludes_zero());
        assert!(!Enclosure::hull(-1.0, 2.0).excludes_zero());
    }
}
