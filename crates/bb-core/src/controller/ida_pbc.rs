//! `ida_pbc`: IDA-PBC of Gordillo et al. 2002 (eqs. 2.7-2.10) on the `hauser` plant, with the
//! desired energy `Hd` and potential `Vd` (eqs. 2.4, 2.8) logged along the run.

use super::*;
use crate::analysis::{first_reach, signal};
use crate::error::check_positive;

const SQ2: f64 = std::f64::consts::SQRT_2;
use serde::Serialize;

/// IDA-PBC of Gordillo et al. 2002 (`kind = "ida_pbc"`), regulating the origin of the
/// `hauser` plant. Momenta `p1 = q1d`, `p2 = (L^2 + q1^2) q2d`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdaPbc {
    /// Proportional gain of the shaped potential (eq. 2.8).
    pub kp: f64,
    /// Damping injection gain (eq. 2.10).
    pub kv: f64,
    /// The plant's L (m).
    pub l: f64,
    /// The plant's g (m/s^2).
    pub g: f64,
}

impl IdaPbc {
    fn momenta(&self, x: &State) -> (f64, f64, f64, f64, f64) {
        let (q1, q2) = (x[0], x[2]);
        let d = self.l * self.l + q1 * q1;
        (q1, q2, x[1], d * x[3], d)
    }

    /// q2 - arcsinh(q1 / L) / sqrt(2).
    fn qt1(&self, q1: f64, q2: f64) -> f64 {
        q2 - (q1 / self.l).asinh() / SQ2
    }

    /// Desired potential energy Vd (eq. 2.8).
    pub fn vd(&self, x: &State) -> f64 {
        let (q1, q2, ..) = self.momenta(x);
        self.g * (1.0 - q2.cos()) + 0.5 * self.kp * self.qt1(q1, q2).powi(2)
    }

    /// Desired total energy Hd = p^T Md^-1 p / 2 + Vd (eqs. 2.4, 2.7).
    pub fn hd(&self, x: &State) -> f64 {
        let (_, _, p1, p2, d) = self.momenta(x);
        // Md = D [[sqrt2 / sqrt D, 1], [1, sqrt(2 D)]], det Md = D^2.
        let inv11 = SQ2 * d.powf(1.5) / (d * d);
        let inv12 = -d / (d * d);
        let inv22 = SQ2 * d.sqrt() / (d * d);
        0.5 * (inv11 * p1 * p1 + 2.0 * inv12 * p1 * p2 + inv22 * p2 * p2) + self.vd(x)
    }

    /// Proposition 3.1 (ii): Hd(0) below `kp g / (8 (2 kp + g))` keeps |q1| < L.
    pub fn bound(&self) -> f64 {
        self.kp * self.g / (8.0 * (2.0 * self.kp + self.g))
    }

    /// u = u_es + u_di (eqs. 2.9, 2.10).
    pub fn u(&self, x: &State) -> f64 {
        let (q1, q2, p1, p2, d) = self.momenta(x);
        let sd = d.sqrt();
        let xi = self.g * q1 * q2.cos()
            - self.g * (2.0 * d).sqrt() * q2.sin()
            - self.kp * (0.5 * d).sqrt() * self.qt1(q1, q2);
        let ues = q1 / (SQ2 * d) * (-sd * p1 * p1 + SQ2 * p1 * p2 + p2 * p2 / sd) + xi;
        let udi = self.kv / d * (p1 - (2.0 / d).sqrt() * p2);
        ues + udi
    }
}

/// What Gordillo et al. measure on an IDA-PBC run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IdaPbcSummary {
    /// Hd at the initial state.
    #[serde(rename = "Hd0")]
    pub hd0: f64,
    /// Whether Hd(0) < 2 g.
    #[serde(rename = "Hd0_below_2g")]
    pub hd0_below_2g: bool,
    /// Whether Hd(0) is below the bound.
    #[serde(rename = "Hd0_below_bound")]
    pub hd0_below_bound: bool,
    /// Hd at the end of the run.
    #[serde(rename = "Hd_final")]
    pub hd_final: Option<f64>,
    /// Largest rise of Hd between logged samples.
    #[serde(rename = "Hd_max_rise")]
    pub hd_max_rise: f64,
    /// Whether Hd never rises by more than 1e-9 |Hd(0)|.
    #[serde(rename = "Hd_non_increasing")]
    pub hd_non_increasing: bool,
    /// Whether Vd <= Hd at every logged sample.
    #[serde(rename = "Vd_le_Hd")]
    pub vd_le_hd: bool,
    /// Proposition 3.1's bound kp g / (8 (2 kp + g)).
    pub bound: f64,
    /// When |q1| first reaches L (s).
    pub first_exit_time: Option<f64>,
    /// Whether |q1| reaches L.
    pub leaves_bar: bool,
    /// Largest |q1| (m).
    pub max_abs_q1: f64,
    /// Largest |q2| (rad).
    pub max_abs_q2: Option<f64>,
    /// When it is reached (s).
    pub t_max_abs_q1: Option<f64>,
}

impl IdaPbc {
    /// What the paper measures on a run of `sc` with this law.
    pub fn summary(
        &self,
        sc: &crate::scenario::Scenario,
        r: &crate::sim::SimResponse,
    ) -> Option<IdaPbcSummary> {
        let c = self;
        let t = &r.time;
        let q1 = r.states.first()?;
        let hd = signal(r, "Hd");
        let vd = signal(r, "Vd");
        let hd0 = c.hd(&sc.initial);
        let rise = hd
            .windows(2)
            .map(|w| w[1] - w[0])
            .fold(f64::NEG_INFINITY, f64::max);
        let tol = 1e-9 * hd0.abs().max(1e-6);
        let vd_excess = vd
            .iter()
            .zip(hd)
            .map(|(v, h)| v - h)
            .fold(f64::NEG_INFINITY, f64::max);
        let (imax, qmax) = q1.iter().enumerate().fold((0, 0.0f64), |(i0, m), (i, v)| {
            if v.abs() > m {
                (i, v.abs())
            } else {
                (i0, m)
            }
        });
        Some(IdaPbcSummary {
            hd0: hd0,
            hd0_below_2g: hd0 < 2.0 * c.g,
            hd0_below_bound: hd0 < c.bound(),
            hd_final: hd.last().copied(),
            hd_max_rise: rise,
            hd_non_increasing: rise <= tol,
            vd_le_hd: vd_excess <= tol,
            bound: c.bound(),
            first_exit_time: first_reach(t, q1, c.l),
            leaves_bar: qmax >= c.l,
            max_abs_q1: qmax,
            max_abs_q2: r
                .states
                .get(2)
                .map(|q2| q2.iter().fold(0.0f64, |m, v| m.max(v.abs()))),
            t_max_abs_q1: t.get(imax).copied(),
        })
    }
}

/// Validate `ida_pbc`.
pub(super) fn resolve(
    rig: &Rig,
    kp: f64,
    kv: f64,
    sample_time: Option<f64>,
) -> Result<(ControllerModel, ControllerInfo)> {
    let (kp, kv, sample_time) = (&kp, &kv, &sample_time);
    let h = hauser_plant("ida_pbc", rig)?;
    let law = Law::IdaPbc(IdaPbc {
        kp: check_positive("controller.kp", *kp)?,
        kv: check_positive("controller.kv", *kv)?,
        l: h.l,
        g: h.g,
    });
    law_model(
        rig,
        law,
        opt_sample_time(*sample_time)?,
        None,
        State::zeros(),
        0.0,
    )
}
