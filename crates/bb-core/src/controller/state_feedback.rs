//! `state_feedback`: u_k = -K (s_k - s_ref) [+ feedforward] (He Zhen et al. 2007 eqs. 5, 10),
//! with K given or designed from continuous poles by exact ZOH discretisation and Ackermann's
//! formula.

use super::*;
use crate::error::{check_finite, AnalysisError};
use nalgebra::DMatrix;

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

impl StateFeedback {
    /// The output held at a steady state: `m.y` measured positions, the rates taken as
    /// exact (the true rates for `velocity_source = "state"`, else through the sensor scale),
    /// whatever the velocity estimate's memory.
    pub fn static_output(&self, m: &Measurement, r: f64) -> f64 {
        let mut s = m.y;
        if self.velocity_source == VelocitySource::State {
            for &(_, v) in &self.pairs {
                s[v] = m.truth[v];
            }
        }
        self.law(s, r)
    }

    /// `u = -K (s - s_ref)` plus the feedforward, on the fed-back state `s`.
    fn law(&self, mut s: crate::integrate::State, r: f64) -> f64 {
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
        self.law(s, r)
    }

    fn reset(&mut self) {
        self.prev = None;
    }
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

/// Validate `state_feedback` and design its gain.
pub(super) fn resolve(
    rig: &Rig,
    k: Option<&[f64]>,
    poles: Option<&[PoleSpec]>,
    sample_time: f64,
    feedforward: Option<&str>,
    velocity_source: Option<&str>,
) -> Result<(ControllerModel, ControllerInfo)> {
    let n = rig.plant.nx();
    let sample_time = &sample_time;
    let ts = super::check_sample_time(*sample_time)?;
    let (a, b) = rig.plant_linear_model();
    let (ad, bd) = c2d(&a, &b, ts);
    let (gain, design_poles) = match (k, poles) {
        (Some(_), Some(_)) => {
            return Err(invalid("controller.poles", "give either K or poles, not both").into())
        }
        (None, None) => return Err(invalid("controller.K", "missing: give K or poles").into()),
        (Some(k), None) => {
            if k.len() != n {
                return Err(invalid(
                    "controller.K",
                    format!(
                        "has {} entries, the plant has {n} states ({})",
                        k.len(),
                        rig.plant.state_names().join(", ")
                    ),
                )
                .into());
            }
            for (i, v) in k.iter().enumerate() {
                check_finite(&format!("controller.K.{i}"), *v)?;
            }
            (k.to_vec(), None)
        }
        (None, Some(p)) => {
            let s = parse_poles("controller.poles", p, n)?;
            let z: Vec<Complex64> = s.iter().map(|si| (si * ts).exp()).collect();
            let k = ackermann(&ad, &bd, &z).map_err(|e| match e {
                Error::Analysis(a) => Error::Scenario(invalid("controller.poles", a.to_string())),
                other => other,
            })?;
            (k, Some(s))
        }
    };
    sampled(
        rig,
        "state_feedback",
        gain,
        design_poles,
        ts,
        feedforward,
        velocity_source,
    )
}
