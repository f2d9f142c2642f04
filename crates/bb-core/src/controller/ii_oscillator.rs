//! `ii_oscillator`: immersion and invariance of Gordillo et al. 2002 section 4 on the `hauser`
//! plant, with the corrected partial-linearisation law and a domain guard on the arcsin of the
//! manifold (4.28).

use super::law::partial_linearisation;
use super::*;
use crate::analysis::signal;
use crate::error::check_positive;
use crate::integrate::{Real, StateOf};
use crate::plant::opt_pos;
use serde::Serialize;

/// Largest |arcsin argument| of the I&I manifold before the run stops: beyond it pi3 and its
/// derivatives (which carry 1/sqrt(1 - w^2)^3) are no longer a usable control law.
pub const II_ASIN_LIMIT: f64 = 1.0 - 1e-6;

/// Immersion-and-invariance oscillator of Gordillo et al. section 4 (`kind =
/// "ii_oscillator"`) on the `hauser` plant. Target `xi1d = xi2`, `xi2d = -wc^2 xi1 - ka P
/// xi2`, `P = wc^2 xi1^2 + xi2^2 - mu`; manifold `x3 = pi3 = asin(w)`, `w = (wc^2 x1 + ka x2
/// P) / g` (eq. 4.28, where the paper has g = 1 and wc = 1). The beam acceleration `v` is
/// realised with the corrected partial linearisation `u = 2 q1 q1d q2d + g q1 cos q2 +
/// (L^2 + q1^2) v` (the paper prints it divided by `L^2 + q1^2` and with the signs flipped).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IiOscillator {
    /// Squared amplitude of the target orbit (x1 amplitude sqrt(mu) / wc).
    pub mu: f64,
    /// Damping of the target oscillator.
    pub ka: f64,
    /// Gain on phi1 (off-manifold coordinate z1).
    pub k1: f64,
    /// Gain on phi2 (z2).
    pub k2: f64,
    /// Frequency of the target orbit (rad/s).
    pub omega_c: f64,
    /// The plant's L.
    pub l: f64,
    /// The plant's g.
    pub g: f64,
}

/// pi3 = asin(w) and its partial derivatives in (x1, x2) up to second order.
struct Pi3 {
    p: f64,
    p1: f64,
    p2: f64,
    p11: f64,
    p12: f64,
    p22: f64,
}

impl IiOscillator {
    /// The arcsin argument w(x1, x2) of the manifold.
    pub fn asin_argument<T: Real>(&self, x: &StateOf<T>) -> T {
        let (x1, x2) = (x[0], x[1]);
        let wc2 = self.omega_c * self.omega_c;
        let pp = x1 * wc2 * x1 + x2 * x2 - self.mu;
        (x1 * wc2 + x2 * self.ka * pp) / self.g
    }

    fn pi3(&self, x1: f64, x2: f64) -> Pi3 {
        let (ka, g) = (self.ka, self.g);
        let wc2 = self.omega_c * self.omega_c;
        let pp = wc2 * x1 * x1 + x2 * x2 - self.mu;
        // Clamped only so that trial stages past the domain guard stay finite; the guard
        // stops the run at |w| = II_ASIN_LIMIT.
        let w = ((wc2 * x1 + ka * x2 * pp) / g).clamp(-1.0 + 1e-12, 1.0 - 1e-12);
        let w1 = (wc2 + 2.0 * ka * wc2 * x1 * x2) / g;
        let w2 = ka * (pp + 2.0 * x2 * x2) / g;
        let w11 = 2.0 * ka * wc2 * x2 / g;
        let w12 = 2.0 * ka * wc2 * x1 / g;
        let w22 = 6.0 * ka * x2 / g;
        let c = 1.0 / (1.0 - w * w).sqrt();
        let c3w = w * c * c * c;
        Pi3 {
            p: w.asin(),
            p1: w1 * c,
            p2: w2 * c,
            p11: w11 * c + w1 * w1 * c3w,
            p12: w12 * c + w1 * w2 * c3w,
            p22: w22 * c + w2 * w2 * c3w,
        }
    }

    /// Off-manifold coordinates (phi1, phi2) = (z1, z2), and the beam acceleration v.
    pub fn phi_v(&self, x: &State) -> (f64, f64, f64) {
        let (x1, x2, x3, x4) = (x[0], x[1], x[2], x[3]);
        let g = self.g;
        let pi = self.pi3(x1, x2);
        let (s3, c3) = x3.sin_cos();
        // S = -dpi3/dx1 x2 - dpi3/dx2 (-g sin x3): phi2 = x4 + S.
        let s = -pi.p1 * x2 + pi.p2 * g * s3;
        let ds1 = -pi.p11 * x2 + pi.p12 * g * s3;
        let ds2 = -pi.p12 * x2 - pi.p1 + pi.p22 * g * s3;
        let ds3 = pi.p2 * g * c3;
        let phi1 = x3 - pi.p;
        let phi2 = x4 + s;
        let v = -ds1 * x2 + ds2 * g * s3 - ds3 * x4 - self.k1 * phi1 - self.k2 * phi2;
        (phi1, phi2, v)
    }

    /// Torque of the corrected partial linearisation realising q2dd = v.
    pub fn u(&self, x: &State) -> f64 {
        let (_, _, v) = self.phi_v(x);
        partial_linearisation(self.l, self.g, x, v)
    }

    /// A state on the manifold (phi1 = phi2 = 0) with the given (x1, x2), if it exists.
    pub fn on_manifold(&self, x1: f64, x2: f64) -> Option<State> {
        let mut x = State::zeros();
        x[0] = x1;
        x[1] = x2;
        if self.asin_argument(&x).abs() >= II_ASIN_LIMIT {
            return None;
        }
        let pi = self.pi3(x1, x2);
        x[2] = pi.p;
        x[3] = pi.p1 * x2 - pi.p2 * self.g * pi.p.sin();
        Some(x)
    }
}

/// What Gordillo et al. measure on an I&I run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IiOscillatorSummary {
    /// The manifold's arcsin argument at t = 0.
    pub asin_argument_t0: f64,
    /// Its largest magnitude along the run.
    pub max_abs_asin_argument: f64,
    /// Amplitude of q1 on the target orbit, sqrt(mu) / omega_c (m).
    pub target_amplitude_q1: f64,
    /// Period of the target orbit (s).
    pub target_period_s: f64,
    /// (z1, z2) at the end of the run.
    pub z_final: [Option<f64>; 2],
}

impl IiOscillator {
    /// What the paper measures on a run of `sc` with this law.
    pub fn summary(
        &self,
        sc: &crate::scenario::Scenario,
        r: &crate::sim::SimResponse,
    ) -> IiOscillatorSummary {
        let c = self;
        let w = signal(r, "asin_argument");
        IiOscillatorSummary {
            asin_argument_t0: c.asin_argument(&sc.initial),
            max_abs_asin_argument: w.iter().fold(0.0f64, |m, v| m.max(v.abs())),
            target_amplitude_q1: c.mu.sqrt() / c.omega_c,
            target_period_s: 2.0 * std::f64::consts::PI / c.omega_c,
            z_final: [
                signal(r, "z1").last().copied(),
                signal(r, "z2").last().copied(),
            ],
        }
    }
}

/// Validate `ii_oscillator` (`[mu, ka, k1, k2]`).
pub(super) fn resolve(
    rig: &Rig,
    [mu, ka, k1, k2]: [f64; 4],
    omega_c: Option<f64>,
    sample_time: Option<f64>,
) -> Result<(ControllerModel, ControllerInfo)> {
    let (mu, ka, k1, k2, omega_c, sample_time) = (&mu, &ka, &k1, &k2, &omega_c, &sample_time);
    let h = hauser_plant("ii_oscillator", rig)?;
    let law = Law::IiOscillator(IiOscillator {
        mu: check_positive("controller.mu", *mu)?,
        ka: check_positive("controller.ka", *ka)?,
        k1: check_positive("controller.k1", *k1)?,
        k2: check_positive("controller.k2", *k2)?,
        omega_c: opt_pos("controller.omega_c", *omega_c, 1.0)?,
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
