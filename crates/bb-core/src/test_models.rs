//! Problems with exact solutions, for integrator and event tests (and benches), and the
//! model of the fit's work benchmarks.

use crate::effects::{EffectKind, EffectSpec};
use crate::integrate::{Guards, OdeSystem, State};

/// The model of the evaluation benchmark (`benches/fit.rs`) and of
/// `examples/eval_work.rs`: an input delay of 0.03 s, a backlash-deadzone band of half-width
/// `a1` (a2 0.006, Omega 1e-4 rad and 0.002 rad/s) and ball damping 0.1 N s/m.
pub fn band_delay_damping(a1: f64) -> Vec<EffectSpec> {
    vec![
        EffectSpec::new(EffectKind::InputDelay, &[("delay", 0.03)]),
        EffectSpec::new(
            EffectKind::BacklashDeadzone,
            &[
                ("a1", a1),
                ("a2", 0.006),
                ("dalpha", 1e-4),
                ("dalphadot", 0.002),
            ],
        ),
        EffectSpec::new(EffectKind::ViscousBall, &[("c", 0.1)]),
    ]
}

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

/// Mutations of TOML inputs for the fuzz suites (the scenario and manifest fuzzers of
/// `tests/fuzz.rs` and the CLI's): one place of a value changed into a hostile one.
pub mod fuzz {
    use rand::Rng;
    use rand_chacha::ChaCha8Rng;
    use toml::Value;

    /// A step of a path into a TOML value.
    #[derive(Debug, Clone)]
    pub enum Seg {
        /// A table key.
        Key(String),
        /// An array index.
        Idx(usize),
    }

    /// Every leaf of a TOML value with its path (tables and arrays are walked).
    fn leaves(v: &Value, path: &mut Vec<Seg>, out: &mut Vec<Vec<Seg>>) {
        match v {
            Value::Table(t) => {
                for (k, x) in t {
                    path.push(Seg::Key(k.clone()));
                    leaves(x, path, out);
                    path.pop();
                }
            }
            Value::Array(a) => {
                out.push(path.clone());
                for (i, x) in a.iter().enumerate() {
                    path.push(Seg::Idx(i));
                    leaves(x, path, out);
                    path.pop();
                }
            }
            _ => out.push(path.clone()),
        }
    }

    fn at<'a>(v: &'a mut Value, path: &[Seg]) -> Option<&'a mut Value> {
        let mut cur = v;
        for s in path {
            cur = match (s, cur) {
                (Seg::Key(k), Value::Table(t)) => t.get_mut(k)?,
                (Seg::Idx(i), Value::Array(a)) => a.get_mut(*i)?,
                _ => return None,
            };
        }
        Some(cur)
    }

    fn dotted(path: &[Seg]) -> String {
        path.iter()
            .map(|s| match s {
                Seg::Key(k) => k.clone(),
                Seg::Idx(i) => i.to_string(),
            })
            .collect::<Vec<_>>()
            .join(".")
    }

    /// A hostile number near `x`.
    fn hostile_number(rng: &mut ChaCha8Rng, x: f64) -> Value {
        match rng.gen_range(0..12) {
            0 => Value::Float(0.0),
            1 => Value::Float(-x),
            2 => Value::Float(f64::NAN),
            3 => Value::Float(if rng.gen() {
                f64::INFINITY
            } else {
                f64::NEG_INFINITY
            }),
            4 => Value::Float(x * 10f64.powi(rng.gen_range(1..300))),
            5 => Value::Float(x * 10f64.powi(-rng.gen_range(1..300))),
            6 => Value::Float(if rng.gen() { 1e-308 } else { 1e308 }),
            7 => Value::Integer(rng.gen_range(-3..4)),
            8 => Value::Float(x * (1.0 + rng.gen_range(-0.5..0.5))),
            9 => Value::Integer(i64::MAX),
            10 => Value::String("0.1".into()),
            _ => Value::Float(x * rng.gen_range(-10.0..10.0)),
        }
    }

    /// Mutate one place of `v` (a number into a hostile one, a key removed or misspelt, a
    /// string changed, a list emptied, shortened or lengthened); returns the path touched.
    pub fn mutate(rng: &mut ChaCha8Rng, v: &mut Value) -> String {
        let mut all = Vec::new();
        leaves(v, &mut Vec::new(), &mut all);
        if all.is_empty() {
            return String::new();
        }
        let path = all[rng.gen_range(0..all.len())].clone();
        let name = dotted(&path);
        let choice = rng.gen_range(0..10);
        // Structural mutations of the parent table.
        if choice == 0 && !path.is_empty() {
            if let (Some(Seg::Key(k)), Some(Value::Table(t))) =
                (path.last(), at(v, &path[..path.len() - 1]))
            {
                if rng.gen() {
                    t.remove(k);
                } else {
                    // A misspelt key.
                    let x = t.remove(k).unwrap_or(Value::Integer(1));
                    t.insert(format!("{k}_"), x);
                }
                return name;
            }
        }
        let Some(leaf) = at(v, &path) else {
            return name;
        };
        *leaf = match leaf.clone() {
            Value::Float(x) => hostile_number(rng, x),
            Value::Integer(i) => hostile_number(rng, i as f64),
            Value::String(s) => match rng.gen_range(0..4) {
                0 => Value::String(format!("{s}x")),
                1 => Value::String(String::new()),
                2 => Value::Float(1.0),
                _ => Value::String(s.chars().rev().collect()),
            },
            Value::Boolean(b) => Value::Boolean(!b),
            Value::Array(mut a) => match rng.gen_range(0..5) {
                0 => Value::Array(Vec::new()),
                1 if !a.is_empty() => {
                    a.pop();
                    Value::Array(a)
                }
                2 if !a.is_empty() => {
                    let x = a[0].clone();
                    a.push(x);
                    Value::Array(a)
                }
                3 => Value::Float(25.0),
                _ => Value::Array(vec![Value::String("a".into()); a.len().max(1)]),
            },
            Value::Table(_) => Value::Integer(0),
            Value::Datetime(_) => Value::Integer(0),
        };
        name
    }
}
