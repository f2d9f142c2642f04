//! The nonlinear laws as one type ([`Law`]): evaluated on the plant state, continuous-time
//! (inside the right-hand side, the papers' setting) or sampled and held when the scenario
//! gives a `sample_time`; their logged signals, domain guards and reference samples.

use super::{
    HauserApprox, HauserApproxSummary, IdaPbc, IdaPbcSummary, IiOscillator, IiOscillatorSummary,
    Pd, PdSummary,
};
use super::{HAUSER_MIN_COS, II_ASIN_LIMIT};
use crate::error::IntegrationError;
use crate::integrate::{Real, State, StateOf};
use crate::signal::Signal;
use serde::Serialize;

/// The reference of the ball position and its first four time derivatives.
pub type RefSample = [f64; 5];

/// Beam torque of the `hauser` plant that gives the beam angular acceleration `v`:
/// `u = 2 q1 q1d q2d + g q1 cos q2 + (L^2 + q1^2) v` (exact for eq. 2.1).
pub(crate) fn partial_linearisation(l: f64, g: f64, x: &State, v: f64) -> f64 {
    2.0 * x[0] * x[1] * x[3] + g * x[0] * x[2].cos() + (l * l + x[0] * x[0]) * v
}

/// What a law's paper measures on a run (the run summary's `law` block).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum LawSummary {
    /// `ida_pbc`.
    IdaPbc(IdaPbcSummary),
    /// `ii_oscillator`.
    IiOscillator(IiOscillatorSummary),
    /// `pd_serial`, `pd_parallel`.
    Pd(PdSummary),
    /// `hauser_approx`.
    HauserApprox(HauserApproxSummary),
}

/// A nonlinear state-feedback law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Law {
    /// `ida_pbc`.
    IdaPbc(IdaPbc),
    /// `ii_oscillator`.
    IiOscillator(IiOscillator),
    /// `pd_serial` / `pd_parallel`.
    Pd(Pd),
    /// `hauser_approx`.
    HauserApprox(HauserApprox),
}

impl Law {
    /// Input at state `x` with the reference samples `r`.
    #[inline]
    pub fn u(&self, x: &State, r: &RefSample) -> f64 {
        match self {
            Law::IdaPbc(c) => c.u(x),
            Law::IiOscillator(c) => c.u(x),
            Law::Pd(c) => c.u(x, r),
            Law::HauserApprox(c) => c.u(x, r),
        }
    }

    /// `kind` in the scenario file.
    pub fn kind(&self) -> &'static str {
        match self {
            Law::IdaPbc(_) => "ida_pbc",
            Law::IiOscillator(_) => "ii_oscillator",
            Law::Pd(p) if p.serial => "pd_serial",
            Law::Pd(_) => "pd_parallel",
            Law::HauserApprox(_) => "hauser_approx",
        }
    }

    /// Whether the law has a domain guard ([`Law::domain`]).
    pub fn has_domain(&self) -> bool {
        matches!(self, Law::IiOscillator(_) | Law::HauserApprox(_))
    }

    /// Domain guard: negative inside the domain where the law is defined, rising through
    /// zero where the state leaves it.
    #[inline]
    pub fn domain<T: Real>(&self, x: &StateOf<T>) -> T {
        match self {
            Law::IiOscillator(c) => c.asin_argument(x).abs() - II_ASIN_LIMIT,
            Law::HauserApprox(_) => T::cst(HAUSER_MIN_COS) - x[2].cos(),
            _ => T::cst(-1.0),
        }
    }

    /// The error for a state at (or beyond) the domain boundary.
    pub fn domain_error(&self, t: f64, x: &State) -> IntegrationError {
        let message = match self {
            Law::IiOscillator(c) => format!(
                "the arcsin argument (wc^2 x1 + ka x2 P) / g of the manifold pi3 reached {:.7} \
                 (x1 = {:.6}, x2 = {:.6}); pi3 is undefined beyond +-1 (Gordillo eq. 4.28)",
                c.asin_argument(x),
                x[0],
                x[1]
            ),
            Law::HauserApprox(_) => format!(
                "cos(q2) fell to {:.3e} (q2 = {:.6} rad): the decoupling term -g cos q2 of the \
                 approximate linearisation vanishes at |q2| = pi/2",
                x[2].cos(),
                x[2]
            ),
            _ => "outside the law's domain".to_string(),
        };
        IntegrationError::ControllerDomain {
            t,
            controller: self.kind().to_string(),
            message,
        }
    }

    /// Names of the law's own signals logged along the run.
    pub fn signal_names(&self) -> &'static [&'static str] {
        match self {
            Law::IdaPbc(_) => &["Hd", "Vd"],
            Law::IiOscillator(_) => &["z1", "z2", "asin_argument"],
            Law::Pd(_) => &["pi"],
            Law::HauserApprox(_) => &["xi3", "xi4"],
        }
    }

    /// Values of [`Law::signal_names`] at state `x`: the first `n` entries of the array
    /// (no allocation: this runs at every log point).
    pub fn signals(&self, x: &State) -> ([f64; 3], usize) {
        match self {
            Law::IdaPbc(c) => ([c.hd(x), c.vd(x), 0.0], 2),
            Law::IiOscillator(c) => {
                let (z1, z2, _) = c.phi_v(x);
                ([z1, z2, c.asin_argument(x)], 3)
            }
            Law::Pd(c) => ([c.pi(x), 0.0, 0.0], 1),
            Law::HauserApprox(c) => {
                let xi = c.xi(x);
                ([xi[2], xi[3], 0.0], 2)
            }
        }
    }
}

/// Reference samples (value and four derivatives) at time `t`: analytic for a sine,
/// piecewise constant (derivatives zero) otherwise.
pub fn reference_samples(sig: &Signal, t: f64) -> RefSample {
    match *sig {
        Signal::Sine {
            amplitude: a,
            frequency_rad_s: w,
        } => {
            let (s, c) = (w * t).sin_cos();
            [
                a * s,
                a * w * c,
                -a * w * w * s,
                -a * w * w * w * c,
                a * w * w * w * w * s,
            ]
        }
        _ => [sig.value(t), 0.0, 0.0, 0.0, 0.0],
    }
}

/// A law driving the plant continuously: the input is evaluated at every stage of the
/// integrator. A sine reference is evaluated at the stage time; other references are held at
/// the value of the last loop instant (their switches fall on loop instants).
#[derive(Debug, Clone, Copy)]
pub struct LawDrive<'a> {
    /// The law.
    pub law: &'a Law,
    /// The reference signal.
    pub reference: &'a Signal,
    /// Reference samples held since the last loop instant.
    pub held: RefSample,
}

impl LawDrive<'_> {
    /// Reference samples at time `t`.
    #[inline]
    pub fn reference_at(&self, t: f64) -> RefSample {
        match self.reference {
            Signal::Sine { .. } => reference_samples(self.reference, t),
            _ => self.held,
        }
    }

    /// Input at `(t, x)`.
    #[inline]
    pub fn u(&self, t: f64, x: &State) -> f64 {
        self.law.u(x, &self.reference_at(t))
    }
}
