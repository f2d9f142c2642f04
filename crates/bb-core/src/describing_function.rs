//! Describing-function analysis of the hybrid band against the sampled-data loop
//! (He Zhen et al. 2007, Fig. 5 and Table 1).
//!
//! - [`Element`]: backlash (play), deadzone, saturation, relay with hysteresis and the combined
//!   `backlash_deadzone` of eqs. 6-9, each with its own explicit state machine;
//!   [`Element::df_exact`] is the closed form where one exists, [`Element::df_numeric`] the
//!   first harmonic of the element's steady response to `A sin(w t)`, integrated over one
//!   period after a warm-up period (the element's memory is explicit, so no hidden state).
//! - [`loop_response`]: the linear part seen by the nonlinearity, `G = theta -> alpha` with the
//!   sampled state feedback, the ZOH and the gravity coupling closed, as the exact fundamental
//!   harmonic of the sampled-data response to `theta = e^{j w t}`; [`LoopModel`]
//!   the continuous approximations (controller without, or with a `Ts/2` delay for the ZOH).
//! - [`intersections`]: solutions of `N(A, w) G(j w) = 1` by Newton on `(A, w)` from a grid of
//!   starts, with the Loeb stability index.

use crate::controller::c2d;
use crate::effects::band::{deadzone, rate_reversed, Band, SampledPlay};
use crate::error::{AnalysisError, Result};
use crate::plant::PlantModel;
use crate::rig::Rig;
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;
use serde::Serialize;
use std::f64::consts::PI;

/// A static or hysteretic nonlinearity with unit slope.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Element {
    /// Play operator of half-width `a1` (rad).
    Backlash {
        /// Half-width.
        a1: f64,
    },
    /// Deadzone of half-width `a2`.
    Deadzone {
        /// Half-width.
        a2: f64,
    },
    /// Saturation at `limit`.
    Saturation {
        /// Limit.
        limit: f64,
    },
    /// Relay with output `+-m` switching at `+-h`.
    RelayHysteresis {
        /// Output level.
        m: f64,
        /// Switching half-width.
        h: f64,
    },
    /// He Zhen eqs. 6-9 (depends on the rate, hence on w).
    BacklashDeadzone {
        /// Half-width of the play.
        a1: f64,
        /// Half-width of the deadzone.
        a2: f64,
        /// Margin of Omega in alpha.
        dalpha: f64,
        /// Bound of Omega in alpha rate.
        dalphadot: f64,
    },
}

impl Element {
    /// The band of a rig as an element.
    pub fn from_band(b: Band) -> Element {
        match b {
            Band::Backlash { a1 } => Element::Backlash { a1 },
            Band::BacklashDeadzone {
                a1,
                a2,
                dalpha,
                dalphadot,
            } => Element::BacklashDeadzone {
                a1,
                a2,
                dalpha,
                dalphadot,
            },
        }
    }

    /// Kind and parameters, in the catalogue's syntax.
    pub fn describe(&self) -> serde_json::Value {
        use serde_json::json;
        match *self {
            Element::Backlash { a1 } => json!({ "kind": "backlash", "a1": a1 }),
            Element::Deadzone { a2 } => json!({ "kind": "deadzone", "a2": a2 }),
            Element::Saturation { limit } => json!({ "kind": "saturation", "limit": limit }),
            Element::RelayHysteresis { m, h } => {
                json!({ "kind": "relay_hysteresis", "m": m, "h": h })
            }
            Element::BacklashDeadzone {
                a1,
                a2,
                dalpha,
                dalphadot,
            } => {
                json!({ "kind": "backlash_deadzone", "a1": a1, "a2": a2, "dalpha": dalpha, "dalphadot": dalphadot })
            }
        }
    }

    /// Smallest input amplitude with a non-zero (or non-trivial) describing function.
    pub fn threshold(&self) -> f64 {
        match *self {
            Element::Backlash { a1 } | Element::BacklashDeadzone { a1, .. } => a1,
            Element::Deadzone { a2 } => a2,
            Element::Saturation { .. } => 0.0,
            Element::RelayHysteresis { h, .. } => h,
        }
    }

    /// Whether the element depends on the input's rate (so N depends on w).
    pub fn frequency_dependent(&self) -> bool {
        matches!(self, Element::BacklashDeadzone { .. })
    }

    /// Closed-form describing function for input amplitude `a`, where one exists.
    pub fn df_exact(&self, a: f64) -> Option<Complex64> {
        let asin_term = |r: f64| r.asin() + r * (1.0 - r * r).max(0.0).sqrt();
        match *self {
            Element::Backlash { a1: b } => {
                if a <= b {
                    return Some(Complex64::new(0.0, 0.0));
                }
                let x = 1.0 - 2.0 * b / a;
                let np = (PI / 2.0 + x.asin() + 2.0 * x * ((b / a) * (1.0 - b / a)).sqrt()) / PI;
                let nq = -(4.0 * b / (PI * a)) * (1.0 - b / a);
                Some(Complex64::new(np, nq))
            }
            Element::Deadzone { a2 } => {
                if a <= a2 {
                    return Some(Complex64::new(0.0, 0.0));
                }
                Some(Complex64::new(1.0 - 2.0 / PI * asin_term(a2 / a), 0.0))
            }
            Element::Saturation { limit } => {
                if a <= limit {
                    return Some(Complex64::new(1.0, 0.0));
                }
                Some(Complex64::new(2.0 / PI * asin_term(limit / a), 0.0))
            }
            Element::RelayHysteresis { m, h } => {
                if a <= h {
                    return Some(Complex64::new(0.0, 0.0));
                }
                let r = h / a;
                Some(Complex64::new(
                    4.0 * m / (PI * a) * (1.0 - r * r).sqrt(),
                    -4.0 * m / (PI * a) * r,
                ))
            }
            Element::BacklashDeadzone { .. } => None,
        }
    }

    /// Describing function by numerical first-harmonic integration: the element's state
    /// machine driven by `a sin(w t)` on `n` points per period, one warm-up period, then the
    /// Fourier coefficients of the second period (trapezoidal rule, exact for the periodic
    /// steady state up to the O(1/n^2) error at the element's corners).
    pub fn df_numeric(&self, a: f64, w: f64, n: usize) -> Complex64 {
        if let Element::RelayHysteresis { m, h } = *self {
            return relay_numeric(m, h, a, n);
        }
        // The play operators run the band's own sampled rules (crate::effects::band); the
        // input's rate is exact here, so a sign change between two points is a rest.
        let mut play = match *self {
            Element::Backlash { a1 } => Some(SampledPlay::new(Band::Backlash { a1 }, 0.0)),
            Element::BacklashDeadzone {
                a1,
                a2,
                dalpha,
                dalphadot,
            } => Some(SampledPlay::new(
                Band::BacklashDeadzone {
                    a1,
                    a2,
                    dalpha,
                    dalphadot,
                },
                0.0,
            )),
            _ => None,
        };
        let (mut s1, mut c1) = (0.0, 0.0);
        let mut prev_xd = a * w;
        for period in 0..2 {
            for i in 0..n {
                let ph = 2.0 * PI * i as f64 / n as f64;
                let x = a * ph.sin();
                let xd = a * w * ph.cos();
                let y = match (*self, play.as_mut()) {
                    (Element::Deadzone { a2 }, _) => deadzone(x, a2),
                    (Element::Saturation { limit }, _) => x.clamp(-limit, limit),
                    (_, Some(p)) => p.step(x, xd, rate_reversed(prev_xd, xd)),
                    _ => x,
                };
                prev_xd = xd;
                if period == 1 {
                    s1 += y * ph.sin();
                    c1 += y * ph.cos();
                }
            }
        }
        let k = 2.0 / n as f64;
        Complex64::new(k * s1, k * c1) / a
    }

    /// N(A, w): the closed form when there is one, else numerical.
    pub fn df(&self, a: f64, w: f64) -> Complex64 {
        self.df_exact(a)
            .unwrap_or_else(|| self.df_numeric(a, w, 20_000))
    }
}

/// First harmonic of a relay with hysteresis: its output is piecewise constant, so each step's
/// contribution is integrated exactly, with the switching phase located by bisection on the
/// input inside the step (the relay's own event location).
fn relay_numeric(m: f64, h: f64, a: f64, n: usize) -> Complex64 {
    let mut y = -m;
    let (mut s1, mut c1) = (0.0, 0.0);
    let dphi = 2.0 * PI / n as f64;
    for period in 0..2 {
        for i in 0..n {
            let (pa, pb) = (i as f64 * dphi, (i + 1) as f64 * dphi);
            let x = |p: f64| a * p.sin();
            let target = if y < 0.0 { h } else { -h };
            let crosses = if y < 0.0 {
                x(pb) >= h && x(pa) < h
            } else {
                x(pb) <= -h && x(pa) > -h
            };
            let mut segs = vec![(pa, pb, y)];
            if crosses {
                let (mut lo, mut hi) = (pa, pb);
                for _ in 0..80 {
                    let mid = 0.5 * (lo + hi);
                    let past = if y < 0.0 {
                        x(mid) >= target
                    } else {
                        x(mid) <= target
                    };
                    if past {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                segs = vec![(pa, hi, y), (hi, pb, -y)];
                y = -y;
            }
            if period == 1 {
                for (u, v, val) in segs {
                    s1 += val * (u.cos() - v.cos());
                    c1 += val * (v.sin() - u.sin());
                }
            }
        }
    }
    Complex64::new(s1 / PI, c1 / PI) / a
}

/// Matrices of the loop broken at the nonlinearity: continuous `A0` (ball-angle coupling
/// removed), the input of theta `b_theta`, the input of u `b_u`, and the controller gain.
struct LoopMatrices {
    a0: DMatrix<f64>,
    b_theta: DVector<f64>,
    b_u: DVector<f64>,
    ad: DMatrix<f64>,
    bd: DVector<f64>,
    k: Vec<f64>,
    ts: f64,
    /// Index of the nonlinearity's input (alpha) in the state.
    alpha: usize,
}

fn loop_matrices(rig: &Rig, k: &[f64], ts: f64) -> Result<LoopMatrices> {
    match rig.plant {
        PlantModel::He2007(p) => {
            let (mut a, b) = p.linear_model(rig.effects.rolling_inertia);
            // theta drives the ball; the linear viscous effects stay in the linear part.
            let coupling = a[(1, 2)];
            a[(1, 2)] = 0.0;
            p.add_viscous(&rig.effects, &mut a);
            let mut b_theta = DVector::zeros(4);
            b_theta[1] = coupling;
            let b_u = b.column(0).into_owned();
            let (ad, bd) = c2d(&a, &b, ts);
            Ok(LoopMatrices { a0: a, b_theta, b_u, ad, bd: bd.column(0).into_owned(), k: k.to_vec(), ts, alpha: 2 })
        }
        _ => Err(AnalysisError::Singular {
            what: "describing function".into(),
            message: format!("the loop through a band is analysed for the torque-driven plant he2007 with state feedback, not for \"{}\"", rig.plant.family()),
        }
        .into()),
    }
}

fn solve_c(m: &DMatrix<Complex64>, b: &DVector<Complex64>) -> Option<DVector<Complex64>> {
    m.clone().lu().solve(b)
}

fn to_c(m: &DMatrix<f64>) -> DMatrix<Complex64> {
    m.map(|v| Complex64::new(v, 0.0))
}

fn to_cv(v: &DVector<f64>) -> DVector<Complex64> {
    v.map(|x| Complex64::new(x, 0.0))
}

impl LoopMatrices {
    /// Exact fundamental of alpha for theta = e^{jwt}: the controller samples
    /// y = P_theta(jw) e^{jw kT}, so u_k = U e^{jw kT} with
    /// U = -K P_theta / (1 + K Pd(e^{jwT})), and the held u contributes its fundamental
    /// P_u(jw) H(jw) U with H = (1 - e^{-jwT}) / (jwT).
    fn sampled(&self, w: f64) -> Option<Complex64> {
        let n = self.a0.nrows();
        let s = Complex64::new(0.0, w);
        let z = (s * self.ts).exp();
        let si = DMatrix::<Complex64>::identity(n, n) * s - to_c(&self.a0);
        let p_theta = solve_c(&si, &to_cv(&self.b_theta))?;
        let p_u = solve_c(&si, &to_cv(&self.b_u))?;
        let zi = DMatrix::<Complex64>::identity(n, n) * z - to_c(&self.ad);
        let pd = solve_c(&zi, &to_cv(&self.bd))?;
        let kc: Vec<Complex64> = self.k.iter().map(|v| Complex64::new(*v, 0.0)).collect();
        let kp: Complex64 = kc.iter().zip(p_theta.iter()).map(|(a, b)| a * b).sum();
        let kpd: Complex64 = kc.iter().zip(pd.iter()).map(|(a, b)| a * b).sum();
        let u = -kp / (Complex64::new(1.0, 0.0) + kpd);
        let h = (Complex64::new(1.0, 0.0) - (-s * self.ts).exp()) / (s * self.ts);
        Some(p_theta[self.alpha] + p_u[self.alpha] * h * u)
    }

    /// Continuous approximation: u = -K y e^{-s delay}.
    fn continuous(&self, w: f64, delay: f64) -> Option<Complex64> {
        let n = self.a0.nrows();
        let s = Complex64::new(0.0, w);
        let si = DMatrix::<Complex64>::identity(n, n) * s - to_c(&self.a0);
        let p_theta = solve_c(&si, &to_cv(&self.b_theta))?;
        let p_u = solve_c(&si, &to_cv(&self.b_u))?;
        let e = (-s * delay).exp();
        let kc: Vec<Complex64> = self.k.iter().map(|v| Complex64::new(*v, 0.0)).collect();
        let kp: Complex64 = kc.iter().zip(p_theta.iter()).map(|(a, b)| a * b).sum();
        let kpu: Complex64 = kc.iter().zip(p_u.iter()).map(|(a, b)| a * b).sum();
        let u = -kp * e / (Complex64::new(1.0, 0.0) + e * kpu);
        Some(p_theta[self.alpha] + p_u[self.alpha] * u)
    }
}

/// Which linear part to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LoopModel {
    /// The exact sampled-data fundamental (the default).
    Sampled,
    /// Continuous controller, no delay.
    Continuous,
    /// Continuous controller with a Ts/2 delay approximating the ZOH.
    ContinuousHalfDelay,
}

/// The linear part `G(jw)` (theta -> alpha) of a rig under state feedback `k` at sample time
/// `ts`, at each frequency of `w`.
pub fn loop_response(
    rig: &Rig,
    k: &[f64],
    ts: f64,
    w: &[f64],
    model: LoopModel,
) -> Result<Vec<Complex64>> {
    let m = loop_matrices(rig, k, ts)?;
    w.iter()
        .map(|&wi| {
            let g = match model {
                LoopModel::Sampled => m.sampled(wi),
                LoopModel::Continuous => m.continuous(wi, 0.0),
                LoopModel::ContinuousHalfDelay => m.continuous(wi, 0.5 * ts),
            };
            g.ok_or_else(|| {
                AnalysisError::Singular {
                    what: "loop frequency response".into(),
                    message: format!("singular at w = {wi} rad/s"),
                }
                .into()
            })
        })
        .collect()
}

/// A predicted limit cycle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Intersection {
    /// Frequency (rad/s).
    pub omega_rad_s: f64,
    /// Amplitude of the nonlinearity's input (rad).
    pub amplitude: f64,
    /// Amplitude relative to the element's threshold (A / a1 for a band).
    pub amplitude_ratio: f64,
    /// Period 2 pi / w (s).
    pub period_s: f64,
    /// Predicted peak-to-peak 2 A.
    pub peak_to_peak: f64,
    /// Loeb index (dX/dA)(dY/dw) - (dX/dw)(dY/dA) of X + jY = N G - 1.
    pub loeb_index: f64,
    /// Stable (an attracting cycle) when the Loeb index is positive.
    pub stable: bool,
    /// |N G - 1| at the solution.
    pub residual: f64,
}

/// Solutions of `N(A, w) G(jw) = 1` (harmonic balance of the positive-feedback loop
/// theta -> alpha -> theta; equivalently `-G = -1/N` as the paper plots), by Newton on
/// `(ln A, ln w)` from a grid of starts; duplicates are merged.
pub fn intersections<G: Fn(f64) -> Option<Complex64>>(
    element: &Element,
    g: G,
) -> Result<Vec<Intersection>> {
    let a0 = element.threshold().max(1e-12);
    // Evaluations of N(A, w) the search may make: a numerical describing function costs
    // 40,000 steps of the element, and a hostile band must not keep the search going for
    // minutes. The shipped deadzone scenarios use about a third of it.
    let evals = std::cell::Cell::new(0usize);
    let numeric = element.df_exact(a0 * 1.5).is_none();
    let f = |la: f64, lw: f64| -> Option<Complex64> {
        if numeric {
            if evals.get() >= DF_EVAL_BUDGET {
                return None;
            }
            evals.set(evals.get() + 1);
        }
        let (a, w) = (la.exp(), lw.exp());
        Some(element.df(a, w) * g(w)? - Complex64::new(1.0, 0.0))
    };
    let mut out: Vec<Intersection> = Vec::new();
    for &w0 in &[0.3, 0.6, 1.0, 1.5, 2.5, 4.0, 7.0, 12.0] {
        for &r0 in &[1.02, 1.2, 1.5, 2.5, 5.0, 10.0] {
            let (mut la, mut lw) = ((a0 * r0).ln(), f64::ln(w0));
            let mut ok = false;
            for _ in 0..60 {
                let Some(v) = f(la, lw) else { break };
                if v.norm() < 1e-12 {
                    ok = true;
                    break;
                }
                let h = 1e-6;
                let (Some(fa), Some(fw)) = (f(la + h, lw), f(la, lw + h)) else {
                    break;
                };
                let da = (fa - v) / h;
                let dw = (fw - v) / h;
                let det = da.re * dw.im - dw.re * da.im;
                if det.abs() < 1e-300 {
                    break;
                }
                // Solve [da dw] [x y]^T = -v (real 2x2).
                let x = (-v.re * dw.im + v.im * dw.re) / det;
                let y = (-da.re * v.im + da.im * v.re) / det;
                let step = (x * x + y * y).sqrt();
                let scale = if step > 0.5 { 0.5 / step } else { 1.0 };
                la += scale * x;
                lw += scale * y;
                if !(la.is_finite() && lw.is_finite())
                    || lw > 7.0
                    || lw < -7.0
                    || la > a0.ln() + 12.0
                {
                    break;
                }
                if step < 1e-13 {
                    ok = f(la, lw).is_some_and(|v| v.norm() < 1e-9);
                    break;
                }
            }
            let (a, w) = (la.exp(), lw.exp());
            if !ok || a <= a0 * (1.0 + 1e-9) || w <= 0.0 {
                continue;
            }
            if out
                .iter()
                .any(|s| (s.omega_rad_s - w).abs() < 1e-6 * w && (s.amplitude - a).abs() < 1e-6 * a)
            {
                continue;
            }
            // Loeb index on (A, w) themselves.
            let fa = |a_: f64, w_: f64| {
                g(w_).map(|gw| element.df(a_, w_) * gw - Complex64::new(1.0, 0.0))
            };
            let ea = 1e-6 * a;
            let ew = 1e-6 * w;
            let loeb = match (fa(a + ea, w), fa(a - ea, w), fa(a, w + ew), fa(a, w - ew)) {
                (Some(ap), Some(am), Some(wp), Some(wm)) => {
                    let d_a = (ap - am) / (2.0 * ea);
                    let d_w = (wp - wm) / (2.0 * ew);
                    d_a.re * d_w.im - d_w.re * d_a.im
                }
                _ => f64::NAN,
            };
            let residual = fa(a, w).map_or(f64::NAN, |v| v.norm());
            out.push(Intersection {
                omega_rad_s: w,
                amplitude: a,
                amplitude_ratio: a / a0,
                period_s: 2.0 * PI / w,
                peak_to_peak: 2.0 * a,
                loeb_index: loeb,
                stable: loeb > 0.0,
                residual,
            });
        }
    }
    out.sort_by(|a, b| a.omega_rad_s.total_cmp(&b.omega_rad_s));
    if evals.get() >= DF_EVAL_BUDGET {
        return Err(crate::error::Error::Analysis(crate::error::AnalysisError::Singular {
            what: "describing-function intersections".into(),
            message: format!(
                "the harmonic-balance search of N(A, w) G(jw) = 1 did not settle within {DF_EVAL_BUDGET} evaluations of the numerical describing function ({} found so far): the band's parameters make N(A, w) ill-conditioned",
                out.len()
            ),
        }));
    }
    Ok(out)
}

/// Largest number of numerical describing-function evaluations of one intersection search.
pub const DF_EVAL_BUDGET: usize = 6000;

/// Data of a describing-function analysis of a scenario (FORMATS.md section 10).
#[derive(Debug, Clone, Serialize)]
pub struct DfReport {
    /// The band, in the catalogue's syntax.
    pub nonlinearity: serde_json::Value,
    /// Predicted cycles with the exact sampled-data linear part.
    pub intersections: Vec<Intersection>,
    /// The same with the continuous approximations (`continuous`, `continuous_half_delay`).
    pub approximations: serde_json::Value,
    /// Nyquist data: frequencies (rad/s) and -G(jw) as `[re, im]`.
    pub nyquist_omega: Vec<f64>,
    /// -G(jw).
    pub nyquist_minus_g: Vec<[f64; 2]>,
    /// Amplitudes (rad) and -1/N(A) as `[re, im]` (at the first intersection's w for a
    /// rate-dependent element).
    pub locus_amplitude: Vec<f64>,
    /// -1/N(A).
    pub locus_minus_inv_n: Vec<[f64; 2]>,
}

/// Describing-function analysis of a scenario's band against its state-feedback loop.
pub fn analyse(sc: &crate::scenario::Scenario) -> Result<DfReport> {
    // What the analysis needs from the scenario is bad input when missing (exit code 2),
    // not a failed analysis.
    let band = sc.rig.effects.band.ok_or_else(|| {
        crate::error::invalid(
            "effect",
            "the describing function needs a band: the scenario has no backlash or backlash_deadzone effect",
        )
    })?;
    let info = sc.controller_info.as_ref().ok_or_else(|| {
        crate::error::invalid(
            "controller",
            "the describing function needs a sampled linear state feedback: the scenario has no controller",
        )
    })?;
    let el = Element::from_band(band);
    let ts = match (info.sample_time, info.k.is_empty()) {
        (Some(ts), false) => ts,
        _ => {
            return Err(crate::error::invalid(
                "controller.kind",
                format!(
                    "the loop is analysed for a sampled linear state feedback, not for \"{}\"",
                    info.kind
                ),
            )
            .into())
        }
    };
    let m = loop_matrices(&sc.rig, &info.k, ts)?;
    let inter = intersections(&el, |w| m.sampled(w))?;
    let cont = intersections(&el, |w| m.continuous(w, 0.0))?;
    let half = intersections(&el, |w| m.continuous(w, 0.5 * ts))?;
    let nyquist_omega: Vec<f64> = (0..400)
        .map(|i| 0.1 * (1000f64).powf(i as f64 / 399.0))
        .collect();
    let nyquist_minus_g = nyquist_omega
        .iter()
        .map(|&w| {
            m.sampled(w)
                .map_or([f64::NAN, f64::NAN], |g| [-g.re, -g.im])
        })
        .collect();
    let w_locus = inter.first().map_or(1.0, |i| i.omega_rad_s);
    let a0 = el.threshold();
    let locus_amplitude: Vec<f64> = (0..300)
        .map(|i| a0 * (1.0 + 1e-3) * (200f64).powf(i as f64 / 299.0))
        .collect();
    let locus_minus_inv_n = locus_amplitude
        .iter()
        .map(|&a| {
            let n = el.df(a, w_locus);
            let v = -Complex64::new(1.0, 0.0) / n;
            [v.re, v.im]
        })
        .collect();
    Ok(DfReport {
        nonlinearity: el.describe(),
        intersections: inter,
        approximations: serde_json::json!({ "continuous": cont, "continuous_half_delay": half }),
        nyquist_omega,
        nyquist_minus_g,
        locus_amplitude,
        locus_minus_inv_n,
    })
}
