//! `hauser_approx`: approximate input-output linearisation of Hauser, Sastry and Kokotovic
//! 1992 on the `hauser` plant; the run stops when cos q2 falls to 1e-3.

use super::law::partial_linearisation;
use super::*;
use crate::error::check_positive;
use serde::Serialize;

/// Smallest |cos q2| the approximate linearisation accepts: its decoupling term is `-g cos q2`.
pub const HAUSER_MIN_COS: f64 = 1e-3;

/// Approximate input-output linearisation of Hauser, Sastry and Kokotovic 1992 (`kind =
/// "hauser_approx"`) on the `hauser` plant. Neglecting the centrifugal term, the output y = q1
/// has relative degree four with coordinates `xi = (q1, q1d, -g sin q2, -g q2d cos q2)` and
/// `xi4d = g q2d^2 sin q2 - g cos q2 q2dd`; the beam acceleration
/// `q2dd = (v - g q2d^2 sin q2) / (-g cos q2)` with the linear outer loop
/// `v = yd'''' - a3 (xi4 - yd''') - a2 (xi3 - yd'') - a1 (xi2 - yd') - a0 (xi1 - yd)` is
/// realised by the partial-linearisation torque.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HauserApprox {
    /// Outer-loop gains [a0, a1, a2, a3]: s^4 + a3 s^3 + a2 s^2 + a1 s + a0.
    pub a: [f64; 4],
    /// The plant's L.
    pub l: f64,
    /// The plant's g.
    pub g: f64,
}

impl HauserApprox {
    /// The approximate-linearisation coordinates xi.
    pub fn xi(&self, x: &State) -> [f64; 4] {
        let (s2, c2) = x[2].sin_cos();
        [x[0], x[1], -self.g * s2, -self.g * x[3] * c2]
    }

    /// Torque for the reference samples `r` (yd and its four derivatives).
    pub fn u(&self, x: &State, r: &RefSample) -> f64 {
        let xi = self.xi(x);
        let a = &self.a;
        let v = r[4]
            - a[3] * (xi[3] - r[3])
            - a[2] * (xi[2] - r[2])
            - a[1] * (xi[1] - r[1])
            - a[0] * (xi[0] - r[0]);
        let (s2, c2) = x[2].sin_cos();
        let c2 = if c2.abs() < HAUSER_MIN_COS {
            HAUSER_MIN_COS.copysign(c2)
        } else {
            c2
        };
        let accel = (v - self.g * x[3] * x[3] * s2) / (-self.g * c2);
        partial_linearisation(self.l, self.g, x, accel)
    }
}

/// Tracking error of the approximate linearisation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HauserApproxSummary {
    /// Largest |q1 - yd| over the second half of the run (m).
    pub max_abs_error_second_half: f64,
    /// RMS of q1 - yd over the second half (m).
    pub rms_error_second_half: f64,
}

impl HauserApprox {
    /// What the paper measures on a run of `sc` with this law.
    pub fn summary(
        &self,
        sc: &crate::scenario::Scenario,
        r: &crate::sim::SimResponse,
    ) -> Option<HauserApproxSummary> {
        let t = &r.time;
        let q1 = r.states.first()?;
        let half = sc.sim.t_end / 2.0;
        let errs: Vec<f64> = t
            .iter()
            .zip(q1.iter().zip(&r.reference))
            .filter(|(ti, _)| **ti >= half)
            .map(|(_, (y, rr))| y - rr)
            .collect();
        let n = errs.len().max(1) as f64;
        Some(HauserApproxSummary {
            max_abs_error_second_half: errs.iter().fold(0.0f64, |m, v| m.max(v.abs())),
            rms_error_second_half: (errs.iter().map(|e| e * e).sum::<f64>() / n).sqrt(),
        })
    }
}

/// Validate `hauser_approx` (`gains` or four `poles`).
pub(super) fn resolve(
    rig: &Rig,
    gains: Option<&[f64]>,
    poles: Option<&[PoleSpec]>,
    sample_time: Option<f64>,
) -> Result<(ControllerModel, ControllerInfo)> {
    let sample_time = &sample_time;
    let h = hauser_plant("hauser_approx", rig)?;
    let (a, design) = match (gains, poles) {
        (Some(_), Some(_)) => {
            return Err(invalid("controller.poles", "give either gains or poles, not both").into())
        }
        (None, None) => {
            return Err(invalid(
                "controller.gains",
                "missing: give gains = [a0, a1, a2, a3] or four poles",
            )
            .into())
        }
        (Some(g), None) => {
            if g.len() != 4 {
                return Err(invalid(
                    "controller.gains",
                    format!("has {} entries, expected 4: [a0, a1, a2, a3]", g.len()),
                )
                .into());
            }
            let mut a = [0.0; 4];
            for (i, v) in g.iter().enumerate() {
                a[i] = check_positive(&format!("controller.gains.{i}"), *v)?;
            }
            (a, None)
        }
        (None, Some(p)) => {
            let s = parse_poles("controller.poles", p, 4)?;
            if let Some(i) = s.iter().position(|p| p.re >= 0.0) {
                return Err(invalid(
                    format!("controller.poles.{i}"),
                    format!("must have a negative real part, got {}", s[i]),
                )
                .into());
            }
            let c = poly_from_roots(&s).map_err(|e| match e {
                Error::Analysis(a) => Error::Scenario(invalid("controller.poles", a.to_string())),
                other => other,
            })?;
            // c = [1, c1, c2, c3, c4]: s^4 + c1 s^3 + c2 s^2 + c3 s + c4.
            ([c[4], c[3], c[2], c[1]], Some(s))
        }
    };
    let law = Law::HauserApprox(HauserApprox { a, l: h.l, g: h.g });
    law_model(
        rig,
        law,
        opt_sample_time(*sample_time)?,
        design,
        State::zeros(),
        0.0,
    )
}
