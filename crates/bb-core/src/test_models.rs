//! Problems with exact solutions, for integrator and event tests (and benches).

use crate::integrate::{Guards, OdeSystem, State};

/// x'' = -w^2 x, state `[x, v]`; exact `x = cos(w t)` from `[1, 0]`.
pub struct Harmonic {
    /// Angular frequency (rad/s).
    pub w: f64,
}

impl OdeSystem for Harmonic {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&self, _t: f64, x: &State) -> State {
        let mut d = State::zeros();
        d[0] = x[1];
        d[1] = -self.w * self.w * x[0];
        d
    }
}

/// x' = -k x; exact `x0 exp(-k t)`.
pub struct Decay {
    /// Rate (1/s).
    pub k: f64,
}

impl OdeSystem for Decay {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&self, _t: f64, x: &State) -> State {
        let mut d = State::zeros();
        d[0] = -self.k * x[0];
        d
    }
}

/// Falling ball `[y, v]` with one guard: y falls through 0.
pub struct BouncingBall {
    /// Gravity (m/s^2).
    pub g: f64,
}

impl OdeSystem for BouncingBall {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&self, _t: f64, x: &State) -> State {
        let mut d = State::zeros();
        d[0] = x[1];
        d[1] = -self.g;
        d
    }
    fn nguards(&self) -> usize {
        1
    }
    fn guards(&self, _t: f64, x: &State, out: &mut Guards) {
        out[0] = x[0];
    }
    fn direction(&self, _i: usize) -> i8 {
        -1
    }
}

impl BouncingBall {
    /// Exact impact times from rest at height `h` with restitution `e`.
    pub fn impact_times(&self, h: f64, e: f64, n: usize) -> Vec<f64> {
        let t1 = (2.0 * h / self.g).sqrt();
        let mut v = self.g * t1;
        let mut t = t1;
        let mut out = vec![t1];
        for _ in 1..n {
            v *= e;
            t += 2.0 * v / self.g;
            out.push(t);
        }
        out
    }
}

/// Relay oscillator x' = -x + s b, the relay switching s to -1 when x rises through +h and
/// to +1 when x falls through -h. Half period `ln((b + h) / (b - h))`.
pub struct Relay {
    /// Relay output amplitude.
    pub b: f64,
    /// Relay hysteresis half-width.
    pub h: f64,
    /// Current relay output (+1 or -1).
    pub s: f64,
}

impl OdeSystem for Relay {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&self, _t: f64, x: &State) -> State {
        let mut d = State::zeros();
        d[0] = -x[0] + self.s * self.b;
        d
    }
    fn nguards(&self) -> usize {
        1
    }
    fn guards(&self, _t: f64, x: &State, out: &mut Guards) {
        out[0] = if self.s > 0.0 {
            x[0] - self.h
        } else {
            x[0] + self.h
        };
    }
    fn direction(&self, _i: usize) -> i8 {
        if self.s > 0.0 {
            1
        } else {
            -1
        }
    }
}

impl Relay {
    /// Exact half period.
    pub fn half_period(&self) -> f64 {
        ((self.b + self.h) / (self.b - self.h)).ln()
    }
}
