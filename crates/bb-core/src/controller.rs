//! Sampled-data controllers (FORMATS.md section 4), held by a zero-order hold.
//!
//! The controller is evaluated exactly at `k Ts` on the measured outputs and its output is
//! held until the next sample; the loop in [`crate::sim`] never lets a step straddle a sample.

use crate::error::{AnalysisError, Result};
use crate::integrate::State;
use nalgebra::DMatrix;
use num_complex::Complex64;

/// Which torque is added to the state feedback.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Feedforward {
    /// u = -K (s - s_ref).
    None,
    /// Adds the input that holds the ball at x_ref (`-m g x_ref / b` for he2007).
    Gravity,
}

/// Where the velocity entries of the fed-back state come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VelocitySource {
    /// The true velocities of the simulated state.
    State,
    /// Velocities measured directly (tachometers), through the sensor scale of their position.
    Tachometer,
    /// First difference of the measured positions over one sample (zero at the first sample).
    FirstDifference,
}

/// Measured outputs at a sample instant, in the plant's state order. Position entries are
/// the sensor readings; velocity entries come from [`VelocitySource::Tachometer`] or truth.
#[derive(Debug, Clone, Copy)]
pub struct Measurement {
    /// Position readings and tachometer rates (state order).
    pub y: State,
    /// The true state (for `velocity_source = "state"`).
    pub truth: State,
}

/// Discrete state feedback u_k = -K (s_k - s_ref) [+ feedforward] (He Zhen eqs. 5, 10).
#[derive(Debug, Clone, PartialEq)]
pub struct StateFeedback {
    /// Gain row (input units per state unit), in the plant's state order.
    pub k: Vec<f64>,
    /// Sample time in s.
    pub ts: f64,
    /// Feedforward term.
    pub feedforward: Feedforward,
    /// Velocity source.
    pub velocity_source: VelocitySource,
    /// Gain of the feedforward per metre of x_ref (input units per m).
    pub ff_per_m: f64,
    /// (position, velocity) index pairs of the plant.
    pub pairs: Vec<(usize, usize)>,
    /// Positions measured at the previous sample (first difference).
    prev: Option<State>,
}

impl StateFeedback {
    /// New controller with cleared memory.
    pub fn new(
        k: Vec<f64>,
        ts: f64,
        feedforward: Feedforward,
        velocity_source: VelocitySource,
        ff_per_m: f64,
        pairs: Vec<(usize, usize)>,
    ) -> Self {
        StateFeedback {
            k,
            ts,
            feedforward,
            velocity_source,
            ff_per_m,
            pairs,
            prev: None,
        }
    }
}

/// A sampled-data controller with zero-order hold.
pub trait Controller {
    /// Sample time (s).
    fn period(&self) -> f64;
    /// Output at sample time `t` from measurement `y` and reference `r` (x set-point, m).
    fn update(&mut self, t: f64, y: &Measurement, r: f64) -> f64;
    /// Clear the memory.
    fn reset(&mut self);
}

impl Controller for StateFeedback {
    fn period(&self) -> f64 {
        self.ts
    }

    fn update(&mut self, _t: f64, m: &Measurement, r: f64) -> f64 {
        let mut s = m.y;
        match self.velocity_source {
            VelocitySource::Tachometer => {}
            VelocitySource::State => {
                for &(_, v) in &self.pairs {
                    s[v] = m.truth[v];
                }
            }
            VelocitySource::FirstDifference => {
                for &(p, v) in &self.pairs {
                    s[v] = match &self.prev {
                        Some(prev) => (m.y[p] - prev[p]) / self.ts,
                        None => 0.0,
                    };
                }
                self.prev = Some(m.y);
            }
        }
        s[0] -= r;
        let mut u = 0.0;
        for (i, ki) in self.k.iter().enumerate() {
            u -= ki * s[i];
        }
        if self.feedforward == Feedforward::Gravity {
            u += self.ff_per_m * r;
        }
        u
    }

    fn reset(&mut self) {
        self.prev = None;
    }
}

/// A nonlinear law of [`crate::laws`], continuous or sampled.
#[derive(Debug, Clone, PartialEq)]
pub struct LawController {
    /// The law.
    pub law: crate::laws::Law,
    /// `None`: evaluated continuously inside the right-hand side (the papers' setting);
    /// `Some(Ts)`: evaluated at `k Ts` on the measured positions (true rates) and held.
    pub sample_time: Option<f64>,
}

/// The controllers a scenario can declare.
#[derive(Debug, Clone, PartialEq)]
pub enum ControllerModel {
    /// `state_feedback` and `lqr`.
    StateFeedback(StateFeedback),
    /// `ida_pbc`, `ii_oscillator`, `pd_serial`, `pd_parallel`, `hauser_approx`.
    Law(LawController),
}

impl ControllerModel {
    /// The law evaluated continuously, if this is a continuous-time controller.
    pub fn continuous_law(&self) -> Option<&crate::laws::Law> {
        match self {
            ControllerModel::Law(LawController {
                law,
                sample_time: None,
            }) => Some(law),
            _ => None,
        }
    }

    /// The nonlinear law, sampled or not.
    pub fn law(&self) -> Option<&crate::laws::Law> {
        match self {
            ControllerModel::Law(l) => Some(&l.law),
            ControllerModel::StateFeedback(_) => None,
        }
    }

    /// Output at a sample instant: `y` the measurement, `r` the reference samples (value and
    /// four derivatives). Continuous laws are evaluated on the true state.
    pub fn output(&mut self, t: f64, y: &Measurement, r: &crate::laws::RefSample) -> f64 {
        match self {
            ControllerModel::StateFeedback(c) => c.update(t, y, r[0]),
            ControllerModel::Law(l) => match l.sample_time {
                None => l.law.u(&y.truth, r),
                Some(_) => {
                    // Measured positions, true rates.
                    let mut s = y.truth;
                    s[0] = y.y[0];
                    s[2] = y.y[2];
                    l.law.u(&s, r)
                }
            },
        }
    }

    /// Clear the memory.
    pub fn reset(&mut self) {
        if let ControllerModel::StateFeedback(c) = self {
            c.reset();
        }
    }
}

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

/// Ackermann's formula for a single-input pair: `K = e_n^T C^-1 phi(Ad)` with the
/// controllability matrix `C = [B, A B, ..., A^(n-1) B]` and the desired characteristic
/// polynomial `phi`. Repeated poles are allowed.
pub fn ackermann(ad: &DMatrix<f64>, bd: &DMatrix<f64>, poles_z: &[Complex64]) -> Result<Vec<f64>> {
    let n = ad.nrows();
    if poles_z.len() != n {
        return Err(AnalysisError::Singular {
            what: "pole placement".into(),
            message: format!(
                "{} poles given for a plant with {} states",
                poles_z.len(),
                n
            ),
        }
        .into());
    }
    let coeffs = poly_from_roots(poles_z)?;
    let mut ctrb = DMatrix::zeros(n, n);
    let mut col = bd.column(0).into_owned();
    for i in 0..n {
        ctrb.set_column(i, &col);
        col = ad * col;
    }
    // phi(A) by Horner.
    let mut phi = DMatrix::<f64>::identity(n, n) * coeffs[0];
    for &c in &coeffs[1..] {
        phi = &phi * ad + DMatrix::<f64>::identity(n, n) * c;
    }
    // Solve C^T w = e_n, then K = w^T phi(A).
    let mut en = nalgebra::DVector::zeros(n);
    en[n - 1] = 1.0;
    let w = ctrb
        .transpose()
        .lu()
        .solve(&en)
        .ok_or_else(|| AnalysisError::Singular {
            what: "pole placement".into(),
            message:
                "the plant is not controllable from its input (singular controllability matrix)"
                    .into(),
        })?;
    let k = w.transpose() * phi;
    Ok(k.iter().copied().collect())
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
    let z = acl.complex_eigenvalues();
    let mut s: Vec<Complex64> = z.iter().map(|z| z.ln() / ts).collect();
    s.sort_by(|a, b| b.re.total_cmp(&a.re).then(b.im.total_cmp(&a.im)));
    s
}
