//! `lqr`: discrete LQR on the ZOH model, the Riccati equation solved by the
//! structure-preserving doubling algorithm.

use super::*;
use crate::error::{check_finite, check_nonnegative, AnalysisError};
use crate::scenario::file::MatrixSpec;
use nalgebra::DMatrix;

/// Discrete-time LQR gain: `K = (R + B^T P B)^-1 B^T P A` with P the stabilising solution of
/// the discrete algebraic Riccati equation `P = Q + A^T P A - A^T P B (R + B^T P B)^-1 B^T P A`,
/// found by the structure-preserving doubling algorithm (quadratic convergence).
pub fn dlqr(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<(Vec<f64>, DMatrix<f64>)> {
    let n = a.nrows();
    let singular = |m: &str| AnalysisError::Singular {
        what: "LQR".into(),
        message: m.to_string(),
    };
    let rinv = r
        .clone()
        .try_inverse()
        .ok_or_else(|| singular("R is singular"))?;
    let id = DMatrix::<f64>::identity(n, n);
    let mut ak = a.clone();
    let mut gk = b * &rinv * b.transpose();
    let mut hk = q.clone();
    let mut converged = false;
    for _ in 0..100 {
        let w = (&id + &gk * &hk)
            .try_inverse()
            .ok_or_else(|| singular("I + G H is singular in the doubling iteration"))?;
        let a_next = &ak * &w * &ak;
        let g_next = &gk + &ak * &w * &gk * ak.transpose();
        let h_next = &hk + ak.transpose() * &hk * &w * &ak;
        let change = (&h_next - &hk).norm() / h_next.norm().max(1e-300);
        ak = a_next;
        gk = g_next;
        hk = h_next;
        if !hk.iter().all(|v| v.is_finite()) {
            break;
        }
        if change < 1e-14 {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(singular(
            "the Riccati iteration did not converge: (A, B) not stabilisable or (A, Q) has              unobservable modes on the unit circle",
        )
        .into());
    }
    let p = 0.5 * (&hk + hk.transpose());
    let s = r + b.transpose() * &p * b;
    let k = s
        .try_inverse()
        .ok_or_else(|| singular("R + B^T P B is singular"))?
        * b.transpose()
        * &p
        * a;
    Ok((k.iter().copied().collect(), p))
}

fn matrix(path: &str, m: &MatrixSpec, n: usize) -> Result<nalgebra::DMatrix<f64>> {
    let mut out = nalgebra::DMatrix::zeros(n, n);
    match m {
        MatrixSpec::Diagonal(d) => {
            if d.len() != n {
                return Err(invalid(
                    path,
                    format!("has {} diagonal entries, expected {n}", d.len()),
                )
                .into());
            }
            for (i, v) in d.iter().enumerate() {
                out[(i, i)] = check_nonnegative(&format!("{path}.{i}"), *v)?;
            }
        }
        MatrixSpec::Rows(rows) => {
            if rows.len() != n || rows.iter().any(|r| r.len() != n) {
                return Err(invalid(path, format!("must be {n} rows of {n} entries")).into());
            }
            for (i, r) in rows.iter().enumerate() {
                for (j, v) in r.iter().enumerate() {
                    out[(i, j)] = check_finite(&format!("{path}.{i}.{j}"), *v)?;
                }
            }
            if (&out - out.transpose()).norm() > 1e-12 * out.norm().max(1.0) {
                return Err(invalid(path, "must be symmetric").into());
            }
            // The iteration is capped (nalgebra's `symmetric_eigenvalues` has no cap).
            let eig = nalgebra::linalg::SymmetricEigen::try_new(out.clone(), f64::EPSILON, 1000)
                .map(|e| e.eigenvalues);
            let Some(eig) = eig else {
                return Err(
                    invalid(path, "its eigenvalues do not converge: check the entries").into(),
                );
            };
            if eig.iter().any(|&e| e < -1e-12 * out.norm().max(1.0)) {
                return Err(invalid(path, "must be positive semi-definite").into());
            }
        }
    }
    Ok(out)
}

/// Validate `lqr` and solve for its gain.
pub(super) fn resolve(
    rig: &Rig,
    q: &MatrixSpec,
    r: f64,
    sample_time: f64,
    feedforward: Option<&str>,
    velocity_source: Option<&str>,
) -> Result<(ControllerModel, ControllerInfo)> {
    let n = rig.plant.nx();
    let (r, sample_time) = (&r, &sample_time);
    let ts = super::check_sample_time(*sample_time)?;
    let qm = matrix("controller.Q", q, n)?;
    let rm = nalgebra::DMatrix::from_element(1, 1, check_positive("controller.R", *r)?);
    let (a, b) = rig.plant_linear_model();
    let (ad, bd) = c2d(&a, &b, ts);
    let (gain, _) = dlqr(&ad, &bd, &qm, &rm).map_err(|e| match e {
        Error::Analysis(a) => Error::Scenario(invalid("controller.Q", a.to_string())),
        other => other,
    })?;
    sampled(rig, "lqr", gain, None, ts, feedforward, velocity_source)
}
