//! Bounded Levenberg-Marquardt on a residual vector with a finite-difference Jacobian.

use nalgebra::{DMatrix, DVector};

/// Options of [`levenberg_marquardt`].
#[derive(Debug, Clone, Copy)]
pub struct LmOptions {
    /// Largest number of iterations (default 50).
    pub max_iter: usize,
    /// Stop when an accepted step lowers the cost by less than this fraction (default 1e-10).
    pub ftol: f64,
    /// Stop when the scaled step is below this (default 1e-10).
    pub xtol: f64,
    /// Relative finite-difference step (default 1e-6).
    pub fd_rel: f64,
}

impl Default for LmOptions {
    fn default() -> Self {
        LmOptions {
            max_iter: 50,
            ftol: 1e-10,
            xtol: 1e-10,
            fd_rel: 1e-6,
        }
    }
}

/// Result of a fit.
#[derive(Debug, Clone)]
pub struct LmResult {
    /// Parameters at the optimum.
    pub p: Vec<f64>,
    /// Residuals at the optimum.
    pub r: Vec<f64>,
    /// Sum of squared residuals.
    pub cost: f64,
    /// Jacobian of the residuals at the optimum (rows: residuals).
    pub jacobian: Option<DMatrix<f64>>,
    /// Iterations used.
    pub iterations: usize,
    /// Whether a convergence test was met (rather than the iteration limit).
    pub converged: bool,
}

fn sumsq(r: &[f64]) -> f64 {
    r.iter().map(|v| v * v).sum()
}

/// Forward-difference Jacobian, stepping inward at an upper bound.
pub fn jacobian<F: FnMut(&[f64]) -> Vec<f64>>(
    f: &mut F,
    p: &[f64],
    r0: &[f64],
    hi: &[f64],
    scale: &[f64],
    fd_rel: f64,
) -> DMatrix<f64> {
    let m = r0.len();
    let n = p.len();
    let mut j = DMatrix::zeros(m, n);
    let mut q = p.to_vec();
    for c in 0..n {
        let mut h = fd_rel * p[c].abs().max(scale[c]);
        if p[c] + h > hi[c] {
            h = -h;
        }
        q[c] = p[c] + h;
        let r1 = f(&q);
        q[c] = p[c];
        for i in 0..m.min(r1.len()) {
            j[(i, c)] = (r1[i] - r0[i]) / h;
        }
    }
    j
}

/// Minimise `|f(p)|^2` over the box `[lo, hi]`, starting at `p0`. `scale` gives each
/// parameter's typical magnitude (finite-difference steps and step scaling).
pub fn levenberg_marquardt<F: FnMut(&[f64]) -> Vec<f64>>(
    mut f: F,
    p0: &[f64],
    lo: &[f64],
    hi: &[f64],
    scale: &[f64],
    opts: LmOptions,
) -> LmResult {
    let n = p0.len();
    let clamp = |p: &mut [f64]| {
        for i in 0..n {
            p[i] = p[i].clamp(lo[i], hi[i]);
        }
    };
    let mut p = p0.to_vec();
    clamp(&mut p);
    let mut r = f(&p);
    let mut cost = sumsq(&r);
    if n == 0 {
        return LmResult {
            p,
            r,
            cost,
            jacobian: None,
            iterations: 0,
            converged: true,
        };
    }
    let mut lambda = 1e-3;
    let mut converged = false;
    let mut iterations = 0;
    let mut jac = jacobian(&mut f, &p, &r, hi, scale, opts.fd_rel);
    'outer: for it in 0..opts.max_iter {
        iterations = it + 1;
        let jtj = jac.transpose() * &jac;
        let g = jac.transpose() * DVector::from_column_slice(&r);
        // Marquardt scaling by the diagonal, floored so a flat direction stays damped.
        let dmax = (0..n).map(|i| jtj[(i, i)]).fold(0.0, f64::max);
        let mut accepted = false;
        for _ in 0..12 {
            let mut a = jtj.clone();
            for i in 0..n {
                a[(i, i)] += lambda * jtj[(i, i)].max(1e-12 * dmax).max(1e-300);
            }
            let Some(step) = a.lu().solve(&(-&g)) else {
                lambda *= 10.0;
                continue;
            };
            let mut q: Vec<f64> = (0..n).map(|i| p[i] + step[i]).collect();
            clamp(&mut q);
            let rq = f(&q);
            let cq = sumsq(&rq);
            if cq.is_finite() && cq < cost {
                let rel_drop = (cost - cq) / cost.max(1e-300);
                let small_step =
                    (0..n).all(|i| (q[i] - p[i]).abs() <= opts.xtol * p[i].abs().max(scale[i]));
                p = q;
                r = rq;
                cost = cq;
                lambda = (lambda * 0.3).max(1e-12);
                accepted = true;
                if rel_drop < opts.ftol || small_step {
                    converged = true;
                    jac = jacobian(&mut f, &p, &r, hi, scale, opts.fd_rel);
                    break 'outer;
                }
                break;
            }
            lambda *= 10.0;
        }
        if !accepted {
            // No descent from here: a (possibly constrained) minimum.
            converged = true;
            break;
        }
        jac = jacobian(&mut f, &p, &r, hi, scale, opts.fd_rel);
    }
    LmResult {
        p,
        r,
        cost,
        jacobian: Some(jac),
        iterations,
        converged,
    }
}

/// Minimise a scalar function of one variable on `[a, b]` by golden-section search
/// (derivative-free: the cost of a non-smooth effect such as a backlash is only continuous).
pub fn golden_section<F: FnMut(f64) -> f64>(
    mut f: F,
    mut a: f64,
    mut b: f64,
    iters: usize,
) -> (f64, f64) {
    let gr = (5f64.sqrt() - 1.0) / 2.0;
    let mut c = b - gr * (b - a);
    let mut d = a + gr * (b - a);
    let mut fc = f(c);
    let mut fd = f(d);
    for _ in 0..iters {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - gr * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + gr * (b - a);
            fd = f(d);
        }
    }
    if fc < fd {
        (c, fc)
    } else {
        (d, fd)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_lm_rosenbrock_residuals() {
        let f = |p: &[f64]| vec![10.0 * (p[1] - p[0] * p[0]), 1.0 - p[0]];
        let r = levenberg_marquardt(
            f,
            &[-1.2, 1.0],
            &[-5.0, -5.0],
            &[5.0, 5.0],
            &[1.0, 1.0],
            LmOptions::default(),
        );
        assert!(
            (r.p[0] - 1.0).abs() < 1e-6 && (r.p[1] - 1.0).abs() < 1e-6,
            "{:?}",
            r.p
        );
        assert!(r.converged);
    }

    #[test]
    fn test_lm_respects_bounds() {
        let f = |p: &[f64]| vec![p[0] - 3.0];
        let r = levenberg_marquardt(f, &[0.0], &[-1.0], &[2.0], &[1.0], LmOptions::default());
        assert!((r.p[0] - 2.0).abs() < 1e-12);
    }

    #[test]
    fn test_golden_section_non_smooth() {
        let (x, _) = golden_section(|x| (x - 0.3).abs(), 0.0, 1.0, 60);
        assert!((x - 0.3).abs() < 1e-9);
    }
}
