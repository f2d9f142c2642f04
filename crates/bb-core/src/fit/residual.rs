//! Residual tests with MATLAB `resid`'s conventions: the autocorrelation of the residual and
//! its cross-correlation with the input at lags -M..M, normalised, with the 99 % confidence
//! bound 2.58 / sqrt(N) of a white residual independent of the input.
//!
//! The residual is made of windows: products are summed only over sample pairs that lie in
//! the same window, since consecutive windows restart from fitted initial states.

use serde::Serialize;

/// Result of the residual tests of one output.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ResidTests {
    /// Lags 0..=M of the autocorrelation.
    pub autocorrelation: Vec<f64>,
    /// Lags -M..=M of the cross-correlation with the input (positive lag: input leads).
    pub cross_correlation: Vec<f64>,
    /// The 99 % bound.
    pub bound_99: f64,
    /// Largest lag.
    pub max_lag: usize,
    /// Autocorrelation lags 1..=M outside the bound.
    pub autocorrelation_outside: usize,
    /// Cross-correlation lags outside the bound.
    pub cross_correlation_outside: usize,
    /// Whether the residual passes as white (at most 1 % of the lags outside).
    pub white: bool,
}

fn windowed_corr(a: &[f64], b: &[f64], per: usize, lag: isize) -> f64 {
    // sum over pairs (i, i + lag) inside one window of a[i + lag] * b[i]
    let n = a.len().min(b.len());
    let mut s = 0.0;
    let mut w0 = 0;
    while w0 + per <= n {
        for i in 0..per {
            let j = i as isize + lag;
            if j >= 0 && (j as usize) < per {
                s += a[w0 + j as usize] * b[w0 + i];
            }
        }
        w0 += per;
    }
    s
}

/// Tests of residual `e` against input `u` (both concatenated over windows of `per`).
pub fn resid_tests(e: &[f64], u: &[f64], per: usize, max_lag: usize) -> ResidTests {
    let n = e.len();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let me = mean(e);
    let mu = mean(u);
    let ec: Vec<f64> = e.iter().map(|v| v - me).collect();
    let uc: Vec<f64> = u.iter().map(|v| v - mu).collect();
    let ree0 = windowed_corr(&ec, &ec, per, 0);
    let ruu0 = windowed_corr(&uc, &uc, per, 0);
    let m = max_lag.min(per.saturating_sub(1));
    let autocorrelation: Vec<f64> = (0..=m)
        .map(|k| {
            if ree0 > 0.0 {
                windowed_corr(&ec, &ec, per, k as isize) / ree0
            } else {
                0.0
            }
        })
        .collect();
    let norm = (ree0 * ruu0).sqrt();
    let cross_correlation: Vec<f64> = (-(m as isize)..=(m as isize))
        .map(|k| {
            if norm > 0.0 {
                windowed_corr(&ec, &uc, per, k) / norm
            } else {
                0.0
            }
        })
        .collect();
    let bound_99 = 2.58 / (n as f64).sqrt();
    let autocorrelation_outside = autocorrelation
        .iter()
        .skip(1)
        .filter(|v| v.abs() > bound_99)
        .count();
    let cross_correlation_outside = cross_correlation
        .iter()
        .filter(|v| v.abs() > bound_99)
        .count();
    let white = (autocorrelation_outside as f64) <= 0.01 * (m as f64).max(1.0) + 0.5;
    ResidTests {
        autocorrelation,
        cross_correlation,
        bound_99,
        max_lag: m,
        autocorrelation_outside,
        cross_correlation_outside,
        white,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn test_white_noise_is_white_and_a_random_walk_is_not() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let e: Vec<f64> = (0..4000).map(|_| rng.gen::<f64>() - 0.5).collect();
        let u: Vec<f64> = (0..4000).map(|_| rng.gen::<f64>() - 0.5).collect();
        let t = resid_tests(&e, &u, 40, 25);
        assert!((t.autocorrelation[0] - 1.0).abs() < 1e-12);
        assert!(t.autocorrelation_outside <= 2, "{:?}", t.autocorrelation);
        let mut walk = vec![0.0; 4000];
        for i in 1..4000 {
            walk[i] = walk[i - 1] + e[i];
        }
        let t2 = resid_tests(&walk, &u, 40, 25);
        assert!(!t2.white);
    }
}
