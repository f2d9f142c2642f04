//! Design tools shared by the sampled controllers: exact ZOH discretisation, polynomials from
//! roots, the closed-loop poles of a sampled state feedback.

use crate::error::{AnalysisError, Result};
use nalgebra::DMatrix;
use num_complex::Complex64;

/// Exact zero-order-hold discretisation: `[Ad Bd; 0 I] = expm([A B; 0 0] Ts)`.
pub fn c2d(a: &DMatrix<f64>, b: &DMatrix<f64>, ts: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = a.nrows();
    let m = b.ncols();
    let mut big = DMatrix::zeros(n + m, n + m);
    big.view_mut((0, 0), (n, n)).copy_from(a);
    big.view_mut((0, n), (n, m)).copy_from(b);
    let e = (big * ts).exp();
    (
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, m)).into_owned(),
    )
}

/// Real coefficients of the monic polynomial with the given roots, highest power first
/// (`[1, c1, ..., cn]`). Fails when the roots are not closed under conjugation.
pub fn poly_from_roots(roots: &[Complex64]) -> Result<Vec<f64>> {
    let mut c = vec![Complex64::new(1.0, 0.0)];
    for &r in roots {
        let mut next = vec![Complex64::new(0.0, 0.0); c.len() + 1];
        for (i, &ci) in c.iter().enumerate() {
            next[i] += ci;
            next[i + 1] -= ci * r;
        }
        c = next;
    }
    let scale = c.iter().map(|v| v.norm()).fold(1.0, f64::max);
    if c.iter().any(|v| v.im.abs() > 1e-9 * scale) {
        return Err(AnalysisError::Singular {
            what: "pole placement".into(),
            message: "complex poles must come in conjugate pairs".into(),
        }
        .into());
    }
    Ok(c.iter().map(|v| v.re).collect())
}

/// Eigenvalues of a square matrix by a Schur decomposition with an iteration cap: `None`
/// when an entry is not finite or the iteration does not converge (nalgebra's own
/// `complex_eigenvalues` iterates without a cap and never returns on such matrices, e.g. the
/// exponential of a plant with g = 1e9 over a sample).
pub fn eigenvalues(m: &DMatrix<f64>) -> Option<Vec<Complex64>> {
    if m.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let n = m.nrows().max(1);
    nalgebra::linalg::Schur::try_new(m.clone(), f64::EPSILON, 1000 * n)
        .map(|s| s.complex_eigenvalues().iter().copied().collect())
}

/// Closed-loop poles of `Ad - Bd K` in the s-plane (`s = ln(z) / Ts`), sorted by decreasing
/// real part.
pub fn closed_loop_poles_s(
    ad: &DMatrix<f64>,
    bd: &DMatrix<f64>,
    k: &[f64],
    ts: f64,
) -> Vec<Complex64> {
    let n = ad.nrows();
    let kr = DMatrix::from_row_slice(1, n, k);
    let acl = ad - bd * kr;
    let Some(z) = eigenvalues(&acl) else {
        return vec![Complex64::new(f64::NAN, f64::NAN); n];
    };
    let mut s: Vec<Complex64> = z.iter().map(|z| z.ln() / ts).collect();
    s.sort_by(|a, b| b.re.total_cmp(&a.re).then(b.im.total_cmp(&a.im)));
    s
}
