//! Nonlinear state-feedback laws of the papers (FORMATS.md section 4), evaluated on the plant
//! state: continuous-time (inside the right-hand side, the papers' setting) or sampled and held
//! when the scenario gives a `sample_time`.
//!
//! - [`IdaPbc`]: Gordillo et al. 2002 eqs. 2.7-2.10 on the `hauser` plant, with the desired
//!   energy `Hd` and potential `Vd` (eqs. 2.4, 2.8) logged along the run.
//! - [`IiOscillator`]: Gordillo et al. section 4 (immersion and invariance), with the corrected
//!   partial-linearisation law and a domain guard on the arcsin of the manifold (4.28).
//! - [`Pd`]: Wen Yu 2009 serial (8) and parallel (9) PD with the compensations (15), (19).
//! - [`HauserApprox`]: approximate input-output linearisation of Hauser, Sastry and Kokotovic
//!   1992, on the `hauser` plant.

use crate::error::IntegrationError;
use crate::integrate::State;
use crate::plant::Yu2009;
use crate::signal::Signal;

const SQ2: f64 = std::f64::consts::SQRT_2;

/// The reference of the ball position and its first four time derivatives.
pub type RefSample = [f64; 5];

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
    pub fn asin_argument(&self, x: &State) -> f64 {
        let (x1, x2) = (x[0], x[1]);
        let wc2 = self.omega_c * self.omega_c;
        let pp = wc2 * x1 * x1 + x2 * x2 - self.mu;
        (wc2 * x1 + self.ka * x2 * pp) / self.g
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

/// Beam torque of the `hauser` plant that gives the beam angular acceleration `v`:
/// `u = 2 q1 q1d q2d + g q1 cos q2 + (L^2 + q1^2) v` (exact for eq. 2.1).
fn partial_linearisation(l: f64, g: f64, x: &State, v: f64) -> f64 {
    2.0 * x[0] * x[1] * x[3] + g * x[0] * x[2].cos() + (l * l + x[0] * x[0]) * v
}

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

/// Compensation term pi of the Wen Yu PD laws.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Compensation {
    /// pi = 0 (the "normal" PD).
    None,
    /// Eq. 19: pi = (m g r + L/2 M g) cos(alpha) / k2.
    Gravity,
    /// Eq. 15: pi = {[k2 a2 + (2m - 3) r ad] rd + (m g r + L/2 M g) cos(alpha)} / k2, as
    /// printed (the factor `2m - 3` adds kilograms to a pure number; it is kept literally).
    Full,
    /// pi = pi_r r + pi_cos cos(alpha): the fixed numbers of the paper's simulation section
    /// (0.2 r + 0.1 cos alpha).
    Fixed {
        /// V/m.
        pi_r: f64,
        /// V.
        pi_cos: f64,
    },
}

/// Wen Yu's serial (eq. 8) or parallel (eq. 9) PD on the `yu2009` plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pd {
    /// Serial (cascade, eq. 8) or parallel (eq. 9).
    pub serial: bool,
    /// Motor proportional gain (V/rad).
    pub kpm: f64,
    /// Motor derivative gain (V s/rad).
    pub kdm: f64,
    /// Ball proportional gain (rad/m serial, V/m parallel).
    pub kpb: f64,
    /// Ball derivative gain.
    pub kdb: f64,
    /// +1: the ball loop as printed; -1: reversed (the printed sign is positive feedback in
    /// the paper's own coordinates, REPORT.md P1).
    pub outer_sign: f64,
    /// The compensation pi.
    pub compensation: Compensation,
    /// The plant (for the model ball acceleration and the gravity torque).
    pub plant: Yu2009,
}

impl Pd {
    /// Coefficient a2 of the unified form (10) multiplying -rd, with the outer sign:
    /// serial `kpm kdb + kdm kpb` (the expansion of eq. 8; the paper prints `(kpm + kdm) kdb`),
    /// parallel `kdb`.
    pub fn a2(&self) -> f64 {
        let a = if self.serial {
            self.kpm * self.kdb + self.kdm * self.kpb
        } else {
            self.kdb
        };
        self.outer_sign * a
    }

    /// The compensation pi at state `x` (V).
    pub fn pi(&self, x: &State) -> f64 {
        let p = &self.plant;
        match self.compensation {
            Compensation::None => 0.0,
            Compensation::Gravity => p.gravity_torque(x[0], x[2]) / p.k2,
            Compensation::Full => {
                ((p.k2 * self.a2() + (2.0 * p.m - 3.0) * x[0] * x[3]) * x[1]
                    + p.gravity_torque(x[0], x[2]))
                    / p.k2
            }
            Compensation::Fixed { pi_r, pi_cos } => pi_r * x[0] + pi_cos * x[2].cos(),
        }
    }

    /// Motor voltage U for the set-point samples `r` (r* and its derivatives).
    pub fn u(&self, x: &State, r: &RefSample) -> f64 {
        let (rr, rd, al, ad) = (x[0], x[1], x[2], x[3]);
        let s = self.outer_sign;
        if self.serial {
            // alpha* = kpb (r* - r) + kdb (r*' - rd); its rate uses the model acceleration of
            // the ball (eq. 4b), rdd = (r ad^2 - g sin alpha) / k4.
            let rdd = (rr * ad * ad - self.plant.g * al.sin()) / self.plant.k4;
            let a_star = s * (self.kpb * (r[0] - rr) + self.kdb * (r[1] - rd));
            let ad_star = s * (self.kpb * (r[1] - rd) + self.kdb * (r[2] - rdd));
            self.kpm * (a_star - al) + self.kdm * (ad_star - ad) + self.pi(x)
        } else {
            let ball = s * (self.kpb * (r[0] - rr) + self.kdb * (r[1] - rd));
            -self.kpm * al - self.kdm * ad + ball + self.pi(x)
        }
    }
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
    pub fn domain(&self, x: &State) -> f64 {
        match self {
            Law::IiOscillator(c) => c.asin_argument(x).abs() - II_ASIN_LIMIT,
            Law::HauserApprox(_) => HAUSER_MIN_COS - x[2].cos(),
            _ => -1.0,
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
