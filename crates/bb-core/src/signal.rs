//! Time signals: the reference of x (`[reference]`) and open-loop inputs (`[input]`).
//!
//! Signals are read only at controller sample instants, so their switches coincide with
//! samples; a switch time is compared with a tolerance of 1e-9 s so that `k Ts` computed in
//! floating point does not miss a switch that is meant to happen at that sample.

const TOL: f64 = 1e-9;

/// A piecewise signal of time.
#[derive(Debug, Clone, PartialEq)]
pub enum Signal {
    /// Constant value.
    Constant(f64),
    /// +amplitude on [0, period/2), -amplitude on [period/2, period), repeating.
    Square {
        /// Amplitude.
        amplitude: f64,
        /// Period (s).
        period: f64,
    },
    /// `values[i]` from `times[i]` on; 0 before the first time.
    Steps {
        /// Switch times (s), increasing.
        times: Vec<f64>,
        /// Values after each switch.
        values: Vec<f64>,
    },
    /// amplitude * sin(frequency t).
    Sine {
        /// Amplitude.
        amplitude: f64,
        /// Angular frequency (rad/s).
        frequency_rad_s: f64,
    },
    /// Samples `(t_i, v_i)` held from `t_i` to `t_{i+1}`; the first value before `t_0`.
    Table {
        /// Times (s), increasing.
        t: Vec<f64>,
        /// Values.
        v: Vec<f64>,
    },
}

impl Signal {
    /// Value at time `t`.
    pub fn value(&self, t: f64) -> f64 {
        match self {
            Signal::Constant(v) => *v,
            Signal::Square { amplitude, period } => {
                let phase = (t + TOL).rem_euclid(*period);
                if phase < 0.5 * period {
                    *amplitude
                } else {
                    -*amplitude
                }
            }
            Signal::Steps { times, values } => {
                let n = times.partition_point(|&ti| ti <= t + TOL);
                if n == 0 {
                    0.0
                } else {
                    values[n - 1]
                }
            }
            Signal::Sine {
                amplitude,
                frequency_rad_s,
            } => amplitude * (frequency_rad_s * t).sin(),
            Signal::Table { t: ts, v } => {
                let n = ts.partition_point(|&ti| ti <= t + TOL);
                v[n.saturating_sub(1)]
            }
        }
    }

    /// Half-period of a square wave, the unit of the per-half-period outcomes.
    pub fn half_period(&self) -> Option<f64> {
        match self {
            Signal::Square { period, .. } => Some(0.5 * period),
            _ => None,
        }
    }
}
