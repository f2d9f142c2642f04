//! `pd_serial` and `pd_parallel`: Wen Yu 2009 serial (eq. 8) and parallel (eq. 9) PD on the
//! `yu2009` plant, with the compensations (15), (19) or a fixed pi.

use super::*;
use crate::analysis::step_metrics;
use crate::error::{check_finite, check_nonnegative};
use crate::plant::{PlantModel, Yu2009, YuEquations};
use crate::scenario::file::PdSpec;
use serde::Serialize;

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

/// What Wen Yu measures on a PD run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PdSummary {
    /// Whether r leaves [0, L].
    pub leaves_beam: bool,
    /// Largest |alpha| (rad).
    pub max_abs_alpha: Option<f64>,
    /// Overshoot of the step (fraction).
    pub overshoot: Option<f64>,
    /// Final ball position (m).
    pub r_final: f64,
    /// Smallest and largest r (m).
    pub r_range: [f64; 2],
    /// 2 % settling time (s).
    pub settling_time_2pct: Option<f64>,
    /// Final error against the set-point (m).
    pub steady_error: f64,
}

impl Pd {
    /// What the paper measures on a run of `sc` with this law.
    pub fn summary(
        &self,
        sc: &crate::scenario::Scenario,
        r: &crate::sim::SimResponse,
    ) -> Option<PdSummary> {
        let c = self;
        let t = &r.time;
        let q1 = r.states.first()?;
        let rf = *q1.last()?;
        let target = sc.reference.value(sc.sim.t_end);
        let (overshoot, settle) = step_metrics(t, q1, sc.initial[0], target);
        let (lo, hi) = q1
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                (l.min(*v), h.max(*v))
            });
        Some(PdSummary {
            leaves_beam: lo < 0.0 || hi > c.plant.l,
            max_abs_alpha: r
                .states
                .get(2)
                .map(|a| a.iter().fold(0.0f64, |m, v| m.max(v.abs()))),
            overshoot: overshoot,
            r_final: rf,
            r_range: [lo, hi],
            settling_time_2pct: settle,
            steady_error: rf - target,
        })
    }
}

/// Validate `pd_serial` (`serial`) or `pd_parallel`.
pub(super) fn resolve(
    rig: &Rig,
    spec: &PdSpec,
    serial: bool,
) -> Result<(ControllerModel, ControllerInfo)> {
    let yu = match rig.plant {
        PlantModel::Yu2009(y) => Some(y),
        _ => None,
    };
    let kind = if serial { "pd_serial" } else { "pd_parallel" };
    let plant = require_plant(kind, yu, "yu2009", rig)?;
    let compensation = match (spec.compensation.as_deref(), spec.pi_r, spec.pi_cos) {
        (Some("fixed"), Some(pr), Some(pc)) => Compensation::Fixed {
            pi_r: check_finite("controller.pi_r", pr)?,
            pi_cos: check_finite("controller.pi_cos", pc)?,
        },
        (Some("fixed"), _, _) => {
            return Err(invalid(
                "controller.pi_r",
                "compensation = \"fixed\" needs pi_r and pi_cos",
            )
            .into())
        }
        (_, Some(_), _) | (_, _, Some(_)) => {
            return Err(invalid(
                "controller.pi_r",
                "pi_r and pi_cos are only used with compensation = \"fixed\"",
            )
            .into())
        }
        (None | Some("none"), ..) => Compensation::None,
        (Some("gravity"), ..) => Compensation::Gravity,
        (Some("full"), ..) => Compensation::Full,
        (Some(o), ..) => {
            return Err(invalid(
                "controller.compensation",
                format!("must be \"none\", \"gravity\", \"full\" or \"fixed\", got \"{o}\""),
            )
            .into())
        }
    };
    let outer_sign = match spec.outer_sign {
        None => 1.0,
        Some(v) if v == 1.0 || v == -1.0 => v,
        Some(v) => {
            return Err(
                invalid("controller.outer_sign", format!("must be 1 or -1, got {v}")).into(),
            )
        }
    };
    let law = Law::Pd(Pd {
        serial,
        kpm: check_nonnegative("controller.kpm", spec.kpm)?,
        kdm: check_nonnegative("controller.kdm", spec.kdm)?,
        kpb: check_nonnegative("controller.kpb", spec.kpb)?,
        kdb: check_nonnegative("controller.kdb", spec.kdb)?,
        outer_sign,
        compensation,
        plant,
    });
    // Poles about the equilibrium for the set point r* = 0.3 m: the simplified model rests
    // at the set point; the full model's equilibrium is offset by the uncompensated weight
    // (found by Newton), and without one no poles are given.
    let ts = opt_sample_time(spec.sample_time)?;
    let r0 = 0.3;
    let mut x0 = State::zeros();
    x0[0] = r0;
    if plant.equations == YuEquations::Full {
        let rs = [r0, 0.0, 0.0, 0.0, 0.0];
        match crate::linear::equilibrium_with(rig, r0, |x| law.u(x, &rs)) {
            Ok(p) => {
                for (i, v) in p.state.iter().enumerate() {
                    x0[i] = *v;
                }
            }
            Err(_) => {
                let (m, mut info) = law_model(rig, law, ts, None, x0, r0)?;
                info.closed_loop_poles_s.clear();
                return Ok((m, info));
            }
        }
    }
    law_model(rig, law, ts, None, x0, r0)
}
