//! Beyond the catalogue: after the effect search, find the physical terms that explain what
//! the catalogue could not, and name them.
//!
//! 1. **Sensitivities.** Every term of the library ([`crate::effects::terms::TERMS`]: forces
//!    on the ball, torques on the beam, position-sensor errors) is switched on at a small
//!    coefficient in the fitted model, and every window's initial state is fitted again. The
//!    change of the windowed residual per unit coefficient is the term's column: what the term
//!    does to the prediction that initial conditions cannot do (variable projection, as for
//!    the catalogue's candidates). The closed loop, the hybrid modes, the sampled control and
//!    the sensor quantisation are all in it, since it is the engine's own prediction.
//! 2. **Waviness.** The wave pair `sin, cos(2 pi x / wavelength)` is scanned over
//!    wavelengths from 1/25 of the ball's travel to half of it, uniformly in wavenumber with
//!    0.5 rad of phase at the ends of the travel between neighbours; the wavelength
//!    whose pair explains most of the residual beyond a constant and a linear force along the
//!    track (a tilt or a bow the model lacks) enters the library. Waves longer than half the
//!    travel are left to the position terms (a bow), which they would otherwise mimic.
//! 3. **Residual force.** Per window, the constant force on the ball and torque on the beam
//!    that best explain the window's residual (with the initial state), with their standard
//!    errors: the missing generalised forces along the log.
//! 4. **Sparse selection.** Best-subset regression of the residual on the columns (an L0
//!    path up to four terms, chosen by BIC), on the log and on 100 circular block-bootstrap
//!    resamples of its windows; the terms chosen in at least 60 % of the resamples are
//!    stable (stability selection). Each stable group (a term, or the wave pair) is a
//!    candidate of its own: it competes with the round's catalogue effects on equal terms,
//!    one physical effect against another, and at most one group is added per round.
//! 5. **Back into the model.** The proposed group becomes a `force_terms` effect (or, when
//!    the model already has one, extends it: the earlier terms are refitted with the new
//!    ones and only the new group's coefficients are counted again), the whole model is
//!    refitted by windowed prediction (its earlier effects jointly), and it is kept only if
//!    it passes the acceptance of the catalogue's effects: BIC lower by the margin, blocked
//!    cross-validated cost lower, every coefficient's 95 % interval excluding 0. A catalogue
//!    effect the terms make redundant is then taken out (the backward step).

use super::{Candidate, CandidateKind, Evaluation, FittedSet, Members, Search, Start};
use crate::effects::terms::{Dof, TermState, TERMS, WAVE};
use crate::effects::{EffectKind, EffectSpec, FitParam, Values};
use crate::error::Result;
use crate::plant::Role;
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use serde::Serialize;
use std::collections::BTreeMap;

/// When the discovery stage runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DiscoverMode {
    /// Never (default).
    #[default]
    Off,
    /// After the catalogue, when a residual test still fails.
    Auto,
    /// Always.
    On,
}

/// Bootstrap resamples of the stability selection.
pub const BOOTSTRAPS: usize = 100;
/// Share of the resamples a term must be chosen in to be proposed.
pub const STABILITY: f64 = 0.6;
/// Most coefficients of a proposal's best subset, and of the model's `force_terms` effect
/// over all its rounds.
pub const MAX_TERMS: usize = 4;
/// Phase step (rad) at the ends of the ball's travel between scanned wavelengths.
pub const WAVE_PHASE_STEP: f64 = 0.5;
/// Phase (rad) at the ends of the travel within which the refit moves the wavelength.
pub const WAVE_REFIT_PHASE: f64 = 2.0;
/// Most wavelengths scanned.
pub const MAX_WAVELENGTHS: usize = 400;

/// One column group of the library: a term, or the wave pair at the scanned wavelength.
#[derive(Debug, Clone)]
struct Group {
    /// Indices into [`TERMS`].
    terms: Vec<usize>,
    /// Columns (into the column list).
    cols: Vec<usize>,
    /// Extra parameters the group has besides its coefficients (the wavelength).
    extra: usize,
}

/// A term with a value (linear estimate or refitted).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TermValue {
    /// Key in `force_terms`.
    pub term: String,
    /// Coefficient.
    pub value: f64,
    /// Standard error (linear estimate) or 95 % interval half-width (refit).
    pub uncertainty: f64,
    /// Unit of the coefficient.
    pub unit: String,
}

/// A found term in the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FoundTerm {
    /// 95 % interval.
    pub ci95: Option<[f64; 2]>,
    /// The term as a formula.
    pub formula: String,
    /// What it is.
    pub meaning: String,
    /// Key in `force_terms`.
    pub term: String,
    /// Unit of the coefficient.
    pub unit: String,
    /// Fitted coefficient.
    pub value: f64,
    /// What it says about the rig, in words.
    pub words: String,
}

/// The residual force along the log: per window, the constant generalised force that best
/// explains the window's residual with its initial state.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct ResidualForce {
    /// Middle of each window (s).
    pub t: Vec<f64>,
    /// Force on the ball (N; per kg of ball when the mass is not declared).
    pub ball_force: Vec<f64>,
    /// Its standard error.
    pub ball_force_std: Vec<f64>,
    /// Torque on the beam (N m; empty without a beam equation).
    pub beam_torque: Vec<f64>,
    /// Its standard error.
    pub beam_torque_std: Vec<f64>,
    /// Mean measured ball position of the window (m).
    pub x_mean: Vec<f64>,
    /// Largest |force| / standard error over the windows (a white residual gives about 3).
    pub max_ball_z: f64,
}

/// The discovery stage in the fit report (`discovery`).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Discovery {
    /// Whether the refitted terms passed and are in the model.
    pub accepted: bool,
    /// Error metric per output of the model with the terms (the catalogue's when none kept).
    pub after: BTreeMap<String, super::OutputMetric>,
    /// Error metric per output of the catalogue's model, before the terms.
    pub before: BTreeMap<String, super::OutputMetric>,
    /// Blocked cross-validated cost change of the refitted terms.
    pub cv_delta: Option<f64>,
    /// BIC change of the refitted terms against the catalogue's model.
    pub delta_bic: Option<f64>,
    /// The terms of the model, refitted (empty when nothing was accepted).
    pub found: Vec<FoundTerm>,
    /// Keys of the library tried on this rig (terms with no effect here left out).
    pub library: Vec<String>,
    /// The best subset on the whole log, linear estimates with standard errors.
    pub linear: Vec<TermValue>,
    /// The terms proposed by the stability selection.
    pub proposed: Vec<String>,
    /// Why the stage ran.
    pub ran_because: String,
    /// Why nothing was kept, when nothing was.
    pub reason: Option<String>,
    /// The residual force along the log.
    pub residual_force: ResidualForce,
    /// Share of the bootstrap resamples each term was chosen in (terms chosen at least once).
    pub stability: BTreeMap<String, f64>,
    /// What was found, in words.
    pub summary: String,
    /// The wavelength whose wave pair explains most beyond a constant and a linear force
    /// along the track, with the share of the residual's sum of squares it explains so.
    pub wavelength: Option<[f64; 2]>,
    /// Residual tests of the catalogue's model (`before`) and with the terms (`after`, the
    /// same when nothing was kept).
    pub residual_tests: Option<super::ResidualTests>,
    /// The rounds after the terms were first added, each proposing a group to extend them:
    /// what was proposed and whether it was kept (an addition to FORMATS.md section 9).
    pub extensions: Vec<String>,
}

/// Typical magnitudes of the rig along the log, from the measured signals.
struct Scales {
    /// Ball mass and gravity of the model.
    m: f64,
    g: f64,
    /// Largest |x| and range of x in the log (m).
    x_abs_max: f64,
    x_range: f64,
    /// Beam torque scale (N m), `None` without a beam equation.
    torque: Option<f64>,
    /// Samples of the term state along the log (for the basis magnitudes).
    states: Vec<TermState>,
}

fn scales(search: &Search, members: &Members) -> Result<Scales> {
    let data = search.ev.data;
    let rig = search
        .ev
        .rig_with(&search.plant(members)?, &search.specs(members))?;
    let ctx = crate::effects::FitContext {
        plant: &rig.plant,
        ts: data.ts,
        umax: data.u.iter().fold(0.0f64, |a, v| a.max(v.abs())).max(1e-12),
        angle_quantum: super::angle_quantum(data, &rig.plant),
    };
    let (m, g) = ctx.ball_weight();
    let torque = crate::effects::friction::fit_beam_scales(&ctx).map(|(_, t)| t.max(1e-9));
    let pos = |role: Role| {
        data.outputs
            .iter()
            .find(|o| o.role == Some(role))
            .map(|o| o.values.clone())
    };
    let n = data.t.len();
    let x = pos(Role::Ball).unwrap_or_else(|| vec![0.0; n]);
    let alpha = pos(Role::Beam).unwrap_or_else(|| data.u.clone());
    // Rates by central differences over two samples each side (a scale, not an estimate).
    let rate = |v: &[f64], i: usize| {
        let (a, b) = (i.saturating_sub(2), (i + 2).min(n - 1));
        if b > a {
            (v[b] - v[a]) / (data.t[b] - data.t[a])
        } else {
            0.0
        }
    };
    let has_beam = rig.plant.nx() >= 4;
    let states = (0..n)
        .map(|i| TermState {
            x: x[i],
            xd: rate(&x, i),
            theta: alpha[i],
            alpha: alpha[i],
            ad: if has_beam { rate(&alpha, i) } else { 0.0 },
            wavenumber: 0.0,
        })
        .collect();
    let (lo, hi) = x
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        });
    Ok(Scales {
        m,
        g,
        x_abs_max: x.iter().fold(0.0f64, |a, v| a.max(v.abs())),
        x_range: (hi - lo).max(1e-6),
        torque,
        states,
    })
}

/// RMS of a term's basis along the log.
fn basis_rms(t: usize, s: &Scales, wavenumber: f64) -> f64 {
    let sum: f64 = s
        .states
        .iter()
        .map(|st| {
            let st = TermState { wavenumber, ..*st };
            TERMS[t].basis.eval(&st).powi(2)
        })
        .sum();
    (sum / s.states.len().max(1) as f64).sqrt()
}

/// The coefficient at which a term's sensitivity is taken: a force of a 1 mrad slope, a
/// torque of 1 % of the drive's, a sensor error of 0.1 mm, at the term's RMS along the log.
fn probe(t: usize, s: &Scales, wavenumber: f64) -> Option<f64> {
    let rms = basis_rms(t, s, wavenumber);
    if !(rms > 1e-12) {
        return None;
    }
    let size = match TERMS[t].dof {
        Dof::Ball => 1e-3 * s.m * s.g,
        Dof::Beam => 1e-2 * s.torque?,
        Dof::Sensor => 1e-4,
    };
    Some(size / rms)
}

/// A `force_terms` spec with these terms set.
fn spec(terms: &[(usize, f64)], wavelength: Option<f64>) -> EffectSpec {
    let mut v = Values::default();
    for &(t, c) in terms {
        v.set(TERMS[t].key, c);
    }
    if let Some(l) = wavelength {
        v.set("wavelength", l);
    }
    EffectSpec {
        kind: EffectKind::ForceTerms,
        values: v,
    }
}

/// The model's effects with the terms `add` switched on: set in the model's own
/// `force_terms` effect when it has one (an effect appears once), added otherwise.
fn with_terms(mut specs: Vec<EffectSpec>, add: EffectSpec) -> Vec<EffectSpec> {
    match specs.iter_mut().find(|s| s.kind == EffectKind::ForceTerms) {
        Some(s) => {
            for (k, v) in add.values.0 {
                s.values.set(k, v);
            }
        }
        None => specs.push(add),
    }
    specs
}

/// The model's `force_terms` member: its candidate's parameters and their values.
fn terms_member<'a>(
    search: &'a Search,
    members: &'a Members,
) -> Option<(&'a [FitParam], &'a [f64])> {
    members
        .iter()
        .find(|(c, _)| search.cands[*c].kind == CandidateKind::Effect(EffectKind::ForceTerms))
        .map(|(c, p)| (search.cands[*c].params.as_slice(), p.as_slice()))
}

/// The terms (coefficient keys, and the wavelength) of the model's `force_terms` member.
pub(super) fn model_terms(search: &Search, members: &Members) -> Vec<&'static str> {
    terms_member(search, members)
        .map_or_else(Vec::new, |(ps, _)| ps.iter().map(|p| p.name).collect())
}

/// The number of coefficients (the wavelength left out) among `terms`.
pub(super) fn n_coefficients(terms: &[&str]) -> usize {
    terms.iter().filter(|n| **n != "wavelength").count()
}

/// The sensitivity column of a term set switched on at `probe` (per unit of its coefficient).
fn column(
    search: &Search,
    members: &Members,
    base: &Evaluation,
    terms: &[(usize, f64)],
    wavelength: Option<f64>,
) -> Result<Vec<f64>> {
    let specs = with_terms(search.specs(members), spec(terms, wavelength));
    let e = search
        .ev
        .evaluate_with(&search.plant(members)?, &specs, Some(&base.inner))?;
    let c = terms[0].1;
    Ok(e.r.iter().zip(&base.r).map(|(a, b)| (a - b) / c).collect())
}

/// Per window, an orthonormal basis of the residual's directions that the window's initial
/// state moves (from its fit's Jacobian), to project a column onto what they cannot do.
fn inner_bases(base: &Evaluation) -> Vec<Option<DMatrix<f64>>> {
    base.inner
        .iter()
        .map(|f| {
            let j = f.jac.as_ref()?;
            if j.nrows() < j.ncols() || j.ncols() == 0 {
                return None;
            }
            Some(j.clone().qr().q())
        })
        .collect()
}

/// [`column`] without refitting the windows: the change at the fitted initial states,
/// projected off what the initial states can do (the first-order equivalent of the refit),
/// at one simulation per window.
fn column_fixed(
    search: &Search,
    members: &Members,
    base: &Evaluation,
    r_hist: &[Vec<f64>],
    bases: &[Option<DMatrix<f64>>],
    terms: &[(usize, f64)],
    wavelength: Option<f64>,
) -> Result<Vec<f64>> {
    let specs = with_terms(search.specs(members), spec(terms, wavelength));
    let plant = search.plant(members)?;
    let rig = search.ev.rig_with(&plant, &specs)?;
    let track = search.ev.track(&plant, &rig)?;
    let wm = super::predict::WindowModel::with_track(
        search.ev.data,
        rig,
        search.ev.horizon_s,
        track.as_deref(),
    )
    .counted(&search.ev.work);
    let c = terms[0].1;
    let per: Vec<Vec<f64>> = wm.map_windows(|w, k0| {
        let r1 = wm.residuals(k0, &base.inner[w].p);
        let mut d = DVector::from_iterator(
            r1.len(),
            r1.iter().zip(&r_hist[w]).map(|(a, b)| (a - b) / c),
        );
        if let Some(q) = &bases[w] {
            if q.nrows() == d.len() {
                let proj = q * (q.transpose() * &d);
                d -= proj;
            }
        }
        d.iter().copied().collect()
    });
    Ok(per.into_iter().flatten().collect())
}

/// Best subset of groups (up to [`MAX_TERMS`] coefficients) by BIC, for Gram `g`, cross
/// products `b` (`A^T r`) and residual sum of squares `e0` of `n` residuals, worth `n_eff`
/// independent ones (the residual is correlated along a window): the groups and
/// coefficients, or an empty set when no subset beats none.
fn best_subset(
    groups: &[Group],
    g: &DMatrix<f64>,
    b: &DVector<f64>,
    e0: f64,
    n: usize,
    n_eff: f64,
) -> (Vec<usize>, Vec<f64>, f64) {
    let nf = n as f64;
    let bic = |rss: f64, k: usize| n_eff * (rss.max(1e-300) / nf).ln() + k as f64 * n_eff.ln();
    let mut best = (Vec::new(), Vec::new(), bic(e0, 0));
    let ng = groups.len();
    let mut stack: Vec<usize> = Vec::new();
    // Depth-first over increasing group indices.
    fn rec(
        start: usize,
        ng: usize,
        stack: &mut Vec<usize>,
        visit: &mut dyn FnMut(&[usize]),
        groups: &[Group],
    ) {
        for i in start..ng {
            stack.push(i);
            let k: usize = stack.iter().map(|&j| groups[j].cols.len()).sum();
            if k <= MAX_TERMS {
                visit(stack);
                rec(i + 1, ng, stack, visit, groups);
            }
            stack.pop();
        }
    }
    let mut visit = |set: &[usize]| {
        let cols: Vec<usize> = set
            .iter()
            .flat_map(|&i| groups[i].cols.iter().copied())
            .collect();
        let k = cols.len();
        let gs = DMatrix::from_fn(k, k, |i, j| g[(cols[i], cols[j])]);
        let bs = DVector::from_fn(k, |i, _| b[cols[i]]);
        let Some(ch) = gs.cholesky() else {
            return;
        };
        let c = -ch.solve(&bs);
        let rss = e0 + bs.dot(&c);
        let extra: usize = set.iter().map(|&i| groups[i].extra).sum();
        let s = bic(rss, k + extra);
        if s < best.2 {
            best = (set.to_vec(), c.iter().copied().collect(), s);
        }
    };
    rec(0, ng, &mut stack, &mut visit, groups);
    best
}

/// Words for a found term: what it says about the rig.
fn words(t: usize, c: f64, s: &Scales, wavelength: f64) -> String {
    let w = s.m * s.g;
    let xm = s.x_abs_max.max(1e-3);
    let key = TERMS[t].key;
    match key {
        "const" => format!(
            "a constant force of {c:.4} N along the track: the track is tilted by {:.4} rad against the beam",
            c / w
        ),
        "x" => {
            let k = c / w;
            let shape = if k < 0.0 {
                "a track sagging in the middle (a bowl), pulling the ball back to the centre"
            } else {
                "a track bowed up in the middle (a crown), pushing the ball away from the centre"
            };
            format!("the track's slope grows by {k:.4} rad per metre of travel: {shape}")
        }
        "x2" => format!(
            "the track's slope changes by {:.4} rad at {:.0} mm from the centre, the same way on both sides",
            c * xm * xm / w,
            xm * 1e3
        ),
        "x3" => format!(
            "the track's slope changes by {:.4} rad at the ends of the travel ({:.0} mm): a track bent {} at both ends",
            c * xm.powi(3) / w,
            xm * 1e3,
            if c > 0.0 { "down" } else { "up" }
        ),
        "xd" => format!("a linear drag of {:.4} N s/m on the ball", -c),
        "xd_abs_xd" => format!(
            "a quadratic drag on the ball: {:.4} N per (m/s)^2 of speed, {:.5} N at 0.1 m/s",
            -c,
            -c * 0.01
        ),
        "tanh_xd" => format!("dry friction of {:.4} N on the ball", -c),
        "wave_sin" | "wave_cos" => format!(
            "a wavy track: the slope ripples with a wavelength of {:.1} mm",
            wavelength * 1e3
        ),
        "theta3" => format!(
            "the slope force is not proportional to the beam angle: {:.4} N at 0.05 rad beyond it",
            c * 0.05f64.powi(3)
        ),
        "ad" => format!("the turning beam pushes the ball with {c:.4} N per rad/s"),
        "x_ad2" => format!("a centripetal pull of {c:.4} N s^2/(m rad^2) on the ball"),
        "x_xd" => format!(
            "a drag that changes along the track: {:.4} N s/m per metre of position",
            -c
        ),
        "beam_const" => format!("a constant torque of {c:.5} N m on the beam: it is out of balance"),
        "beam_alpha" => format!(
            "a spring on the beam: {:.4} N m per rad {}",
            c.abs(),
            if c < 0.0 { "pulling it level" } else { "pushing it away from level" }
        ),
        "beam_ad" => format!("damping of {:.4} N m s/rad in the beam drive", -c),
        "beam_ad_abs_ad" => format!(
            "a quadratic damping of {:.4} N m s^2/rad^2 in the beam drive",
            -c
        ),
        "beam_x" => format!(
            "a torque of {c:.4} N m per metre of ball position beyond the ball's weight (a ball mass or pivot not as declared)"
        ),
        "sensor_x2" => format!(
            "the position sensor reads {:.2} mm more at both ends of the travel ({:.0} mm) than a linear one",
            c * xm * xm * 1e3,
            xm * 1e3
        ),
        "sensor_x3" => format!(
            "the position sensor's gain changes towards the ends: {:+.2} mm at +{:.0} mm, {:+.2} mm at -{:.0} mm",
            c * xm.powi(3) * 1e3,
            xm * 1e3,
            -c * xm.powi(3) * 1e3,
            xm * 1e3
        ),
        _ => format!("{key} = {c}"),
    }
}

/// A proposal of the discovery stage: the report section so far and the candidate to fit.
pub(super) struct Proposal {
    /// The report section (without the refit's results).
    pub discovery: Discovery,
    /// One `force_terms` candidate per proposed group (its linear estimate as the start;
    /// with the model's terms first when it has some); empty when nothing is proposed.
    pub candidates: Vec<Candidate>,
    /// Typical magnitudes, for the words.
    scales: Scales,
}

impl Proposal {
    /// A later round's proposal, whose group was added to this one's terms: its terms,
    /// linear estimates and stability join this one's.
    pub fn absorb(&mut self, later: Proposal) {
        let (d, l) = (&mut self.discovery, later.discovery);
        // The new group's stability is its own round's; the others' stay the first's.
        for (k, v) in l.stability {
            if l.proposed.contains(&k) {
                d.stability.insert(k, v);
            } else {
                d.stability.entry(k).or_insert(v);
            }
        }
        for t in l.proposed {
            if !d.proposed.contains(&t) {
                d.proposed.push(t);
            }
        }
        d.linear.extend(l.linear);
        if d.wavelength.is_none() {
            d.wavelength = l.wavelength;
        }
    }

    /// The found terms of a fitted `force_terms` member (values `p` in the candidate's
    /// parameter order, 95 % half-widths `hw`), with their words, and the summary.
    pub fn found(&self, cand: &Candidate, p: &[f64], hw: &[f64]) -> (Vec<FoundTerm>, String) {
        let s = &self.scales;
        let wl = cand
            .params
            .iter()
            .position(|q| q.name == "wavelength")
            .map_or(0.0, |j| p[j]);
        let mut found = Vec::new();
        let mut sentences = Vec::new();
        let mut wave = [0.0; 2];
        for (j, ps) in cand.params.iter().enumerate() {
            let Some((t, def)) = crate::effects::terms::term(ps.name) else {
                continue;
            };
            let h = hw.get(j).copied().unwrap_or(f64::NAN);
            let w = words(t, p[j], s, wl);
            if WAVE.contains(&t) {
                wave[usize::from(t == WAVE[1])] = p[j];
            } else {
                sentences.push(w.clone());
            }
            found.push(FoundTerm {
                ci95: h.is_finite().then(|| [p[j] - h, p[j] + h]),
                formula: def.formula.into(),
                meaning: def.meaning.into(),
                term: ps.name.into(),
                unit: def.unit.into(),
                value: p[j],
                words: w,
            });
        }
        if wave != [0.0; 2] {
            sentences.push(format!(
                "a wavy track: the slope ripples by +-{:.4} rad with a wavelength of {:.1} mm",
                (wave[0] * wave[0] + wave[1] * wave[1]).sqrt() / (s.m * s.g),
                wl * 1e3
            ));
        }
        (found, sentences.join("; "))
    }
}

/// What a round that could have extended the model's terms did, when they were not
/// extended: its proposal and `why` it was not kept (or why nothing was proposed).
pub(super) fn extension_note(round: usize, later: &Proposal, why: &str) -> String {
    let d = &later.discovery;
    if d.proposed.is_empty() {
        format!(
            "round {round}: nothing more proposed ({})",
            d.reason.as_deref().unwrap_or(&d.summary)
        )
    } else {
        format!(
            "round {round}: proposed {}, not kept: {why}",
            d.proposed.join(", ")
        )
    }
}

/// Terms of the library the discovery does not propose: each is a catalogue effect already
/// (`const` is `angle_offset`, `xd` `viscous_ball`, `tanh_xd` a smoothed `coulomb_ball`,
/// `beam_ad` `viscous_beam`), which the search tries with its own physics.
pub const LIKE_CATALOGUE: [&str; 4] = ["const", "xd", "tanh_xd", "beam_ad"];

/// Propose terms beyond the catalogue for the fitted set `current` (steps 1-4 of the module
/// text): their sensitivities, the residual force, the sparse and stable selection, and the
/// `force_terms` candidate that starts the refit.
pub(super) fn propose(
    search: &Search,
    current: &FittedSet,
    ran_because: &str,
    say: &mut dyn FnMut(&str),
) -> Result<Proposal> {
    let members = current.members.clone();
    let base = &current.eval;
    let data = search.ev.data;
    let s = scales(search, &members)?;
    let n = base.r.len();
    let nw = base.inner.len();
    let per_w = if nw > 0 { n / nw } else { 0 };
    let mut out = Discovery {
        ran_because: ran_because.into(),
        ..Default::default()
    };
    // The terms the model already has (this round would extend them) are not proposed
    // again, and the effect's coefficients stay within MAX_TERMS.
    let existing = model_terms(search, &members);
    let room = MAX_TERMS.saturating_sub(n_coefficients(&existing));
    let scan_waves = room >= WAVE.len() && !existing.iter().any(|n| n.starts_with("wave_"));

    // 1. The wave pair's wavelength.
    // At least two periods over the ball's travel: a longer wave is a bow or a tilt, which
    // the position terms describe.
    // The pair's effect turns with the phase 2 pi x / lambda at the ends of the travel, so
    // the scan is uniform in wavenumber, WAVE_PHASE_STEP of phase there apart; its columns
    // are taken at the fitted initial states and projected (the refit's first order).
    let (k_lo, k_hi) = (
        2.0 * std::f64::consts::PI / (s.x_range / 2.0),
        2.0 * std::f64::consts::PI / (s.x_range / 25.0),
    );
    let dk = WAVE_PHASE_STEP / s.x_abs_max.max(1e-3);
    let n_k = (((k_hi - k_lo) / dk).ceil() as usize + 1).min(MAX_WAVELENGTHS);
    let lambdas: Vec<f64> = (0..n_k)
        .map(|i| {
            2.0 * std::f64::consts::PI / (k_lo + (k_hi - k_lo) * i as f64 / (n_k - 1).max(1) as f64)
        })
        .collect();
    let e0: f64 = base.r.iter().map(|v| v * v).sum();
    // The scan's columns at the fitted initial states (one simulation per window each): the
    // base residuals from the band's history at those states, and each window's basis of
    // initial-state directions.
    let bases = inner_bases(base);
    let r_hist: Vec<Vec<f64>> = {
        let plant = search.plant(&members)?;
        let specs = search.specs(&members);
        let rig = search.ev.rig_with(&plant, &specs)?;
        let track = search.ev.track(&plant, &rig)?;
        let wm = super::predict::WindowModel::with_track(
            data,
            rig,
            search.ev.horizon_s,
            track.as_deref(),
        )
        .counted(&search.ev.work);
        wm.map_windows(|w, k0| wm.residuals(k0, &base.inner[w].p))
    };
    // The wavelength is chosen by what the pair explains beyond a constant and a linear
    // force along the track: an undeclared tilt (angle offset) or bow would otherwise pull
    // the scan to the wavelength whose values at the ball's resting places mimic them.
    let mut nuisance: Vec<Vec<f64>> = Vec::new();
    if scan_waves {
        for key in ["const", "x"] {
            let Some((t, _)) = crate::effects::terms::term(key) else {
                continue;
            };
            if let Some(p) = probe(t, &s, 0.0) {
                nuisance.push(column_fixed(
                    search,
                    &members,
                    base,
                    &r_hist,
                    &bases,
                    &[(t, p)],
                    None,
                )?);
            }
        }
    }
    let explained_by = |cols: &[&Vec<f64>]| -> f64 {
        let k = cols.len();
        let g = DMatrix::from_fn(k, k, |i, j| {
            cols[i]
                .iter()
                .zip(cols[j].iter())
                .map(|(x, y)| x * y)
                .sum::<f64>()
        });
        let b = DVector::from_fn(k, |i, _| {
            cols[i].iter().zip(&base.r).map(|(x, y)| x * y).sum::<f64>()
        });
        g.cholesky().map_or(0.0, |ch| b.dot(&ch.solve(&b)))
    };
    let nuisance_refs: Vec<&Vec<f64>> = nuisance.iter().collect();
    let by_nuisance = explained_by(&nuisance_refs);
    let mut best_wave: Option<(f64, f64, [Vec<f64>; 2], [f64; 2])> = None;
    for &l in lambdas.iter().filter(|_| scan_waves) {
        if !(1e-3..=1e3).contains(&l) {
            continue;
        }
        let k = 2.0 * std::f64::consts::PI / l;
        let (Some(ps), Some(pc)) = (probe(WAVE[0], &s, k), probe(WAVE[1], &s, k)) else {
            continue;
        };
        let cs = column_fixed(
            search,
            &members,
            base,
            &r_hist,
            &bases,
            &[(WAVE[0], ps)],
            Some(l),
        )?;
        let cc = column_fixed(
            search,
            &members,
            base,
            &r_hist,
            &bases,
            &[(WAVE[1], pc)],
            Some(l),
        )?;
        let mut with: Vec<&Vec<f64>> = nuisance_refs.clone();
        with.push(&cs);
        with.push(&cc);
        let explained = (explained_by(&with) - by_nuisance).max(0.0);
        if best_wave.as_ref().is_none_or(|w| explained > w.1) {
            best_wave = Some((l, explained, [cs, cc], [ps, pc]));
        }
    }
    if let Some((l, ex, _, _)) = &best_wave {
        out.wavelength = Some([*l, ex / e0.max(1e-300)]);
        say(&format!(
            "discovery: wave pair best at wavelength {:.1} mm (explains {:.1} % of the residual beyond a constant and a linear force)",
            l * 1e3,
            100.0 * ex / e0.max(1e-300)
        ));
    }

    // 2. The library's columns.
    let mut cols: Vec<Vec<f64>> = Vec::new();
    let mut col_term: Vec<usize> = Vec::new();
    let mut groups: Vec<Group> = Vec::new();
    for t in 0..TERMS.len() {
        // The constant force is computed for the residual force, not proposed.
        let like_catalogue = LIKE_CATALOGUE.contains(&TERMS[t].key);
        if WAVE.contains(&t)
            || (like_catalogue && TERMS[t].key != "const")
            || existing.contains(&TERMS[t].key)
        {
            continue;
        }
        let Some(p) = probe(t, &s, 0.0) else {
            continue;
        };
        let c = column(search, &members, base, &[(t, p)], None)?;
        let norm = c.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !(norm > 1e-9 * (n as f64).sqrt()) || !norm.is_finite() {
            continue;
        }
        if !like_catalogue {
            groups.push(Group {
                terms: vec![t],
                cols: vec![cols.len()],
                extra: 0,
            });
        }
        col_term.push(t);
        cols.push(c);
    }
    let wavelength = best_wave.as_ref().map(|w| w.0);
    if let Some((_, _, wc, _)) = best_wave.take() {
        let [cs, cc] = wc;
        groups.push(Group {
            terms: WAVE.to_vec(),
            cols: vec![cols.len(), cols.len() + 1],
            extra: 1,
        });
        col_term.push(WAVE[0]);
        cols.push(cs);
        col_term.push(WAVE[1]);
        cols.push(cc);
    }
    out.library = groups
        .iter()
        .flat_map(|g| g.terms.iter().map(|&t| TERMS[t].key.to_string()))
        .collect();
    let k = cols.len();
    say(&format!(
        "discovery: {} terms' sensitivities on {} windows",
        k, nw
    ));
    if k == 0 || nw == 0 {
        out.reason = Some("no term of the library changes the prediction on this log".into());
        out.summary = "nothing discovered: no term of the library acts on this log".into();
        return Ok(Proposal {
            discovery: out,
            candidates: Vec::new(),
            scales: s,
        });
    }
    // Column norms (the Gram matrices are scaled by them).
    let norms: Vec<f64> = cols
        .iter()
        .map(|c| c.iter().map(|v| v * v).sum::<f64>().sqrt())
        .collect();
    // Per-window Gram matrices, cross products and sums of squares.
    let mut gw: Vec<DMatrix<f64>> = Vec::with_capacity(nw);
    let mut bw: Vec<DVector<f64>> = Vec::with_capacity(nw);
    let mut ew: Vec<f64> = Vec::with_capacity(nw);
    for w in 0..nw {
        let rows = w * per_w..(w + 1) * per_w;
        let g = DMatrix::from_fn(k, k, |i, j| {
            rows.clone().map(|r| cols[i][r] * cols[j][r]).sum::<f64>() / (norms[i] * norms[j])
        });
        let b = DVector::from_fn(k, |i, _| {
            rows.clone().map(|r| cols[i][r] * base.r[r]).sum::<f64>() / norms[i]
        });
        gw.push(g);
        bw.push(b);
        ew.push(rows.clone().map(|r| base.r[r] * base.r[r]).sum());
    }

    // 3. The residual force per window: constant ball force (and beam torque).
    let const_col = col_term.iter().position(|&t| TERMS[t].key == "const");
    let beam_col = col_term.iter().position(|&t| TERMS[t].key == "beam_const");
    let n_inner = base.inner.first().map_or(0, |f| f.p.len());
    let s2 = e0 / (n as f64 - (nw * n_inner) as f64).max(1.0);
    let mut rf = ResidualForce::default();
    let ball_out = data.outputs.iter().find(|o| o.role == Some(Role::Ball));
    let starts = data.window_starts(search.ev.horizon_s);
    let per = data.window_len(search.ev.horizon_s);
    for w in 0..nw {
        let idx: Vec<usize> = [const_col, beam_col].into_iter().flatten().collect();
        if idx.is_empty() {
            break;
        }
        let m = idx.len();
        let g = DMatrix::from_fn(m, m, |i, j| gw[w][(idx[i], idx[j])]);
        let b = DVector::from_fn(m, |i, _| bw[w][idx[i]]);
        // A small ridge keeps windows that do not see a force at a zero estimate.
        let ridge = 1e-9 * (0..m).map(|i| g[(i, i)]).fold(0.0, f64::max).max(1e-300);
        let g = g + DMatrix::identity(m, m) * ridge;
        let Some(inv) = g.clone().try_inverse() else {
            continue;
        };
        let c = -(&inv * &b);
        let k0 = starts[w];
        rf.t.push(data.t[k0] + 0.5 * per as f64 * data.ts);
        rf.x_mean.push(ball_out.map_or(f64::NAN, |o| {
            o.values[k0..k0 + per].iter().sum::<f64>() / per as f64
        }));
        for (i, &ci) in idx.iter().enumerate() {
            let v = c[i] / norms[ci];
            let sd = (s2 * inv[(i, i)]).max(0.0).sqrt() / norms[ci];
            if Some(ci) == const_col {
                rf.ball_force.push(v);
                rf.ball_force_std.push(sd);
            } else {
                rf.beam_torque.push(v);
                rf.beam_torque_std.push(sd);
            }
        }
    }
    rf.max_ball_z = rf
        .ball_force
        .iter()
        .zip(&rf.ball_force_std)
        .map(|(f, s)| if *s > 0.0 { (f / s).abs() } else { 0.0 })
        .fold(0.0, f64::max);
    out.residual_force = rf;

    // 4. Sparse selection: the whole log, then the bootstrap.
    let sum_with = |mult: &[f64]| {
        let mut g = DMatrix::zeros(k, k);
        let mut b = DVector::zeros(k);
        let mut e = 0.0;
        for w in 0..nw {
            if mult[w] != 0.0 {
                g += &gw[w] * mult[w];
                b += &bw[w] * mult[w];
                e += ew[w] * mult[w];
            }
        }
        (g, b, e)
    };
    let (g_all, b_all, e_all) = sum_with(&vec![1.0; nw]);
    // Lag-one products along each window (the next sample of the same output), for the
    // residual's correlation and so the number of independent residuals it is worth.
    let no = data.outputs.len().max(1);
    let mut l1 = DMatrix::<f64>::zeros(k, k);
    let mut pq = DVector::<f64>::zeros(k);
    let mut e1 = 0.0;
    for w in 0..nw {
        for r in w * per_w..(w + 1) * per_w - no.min(per_w) {
            let r2 = r + no;
            e1 += base.r[r] * base.r[r2];
            for i in 0..k {
                let ai = cols[i][r] / norms[i];
                pq[i] += ai * base.r[r2] + base.r[r] * cols[i][r2] / norms[i];
                for j in 0..k {
                    l1[(i, j)] += ai * cols[j][r2] / norms[j];
                }
            }
        }
    }
    let n_eff_of = |sel: &[usize], coef: &[f64]| -> f64 {
        let cs: Vec<usize> = sel
            .iter()
            .flat_map(|&i| groups[i].cols.iter().copied())
            .collect();
        let rss = e_all + cs.iter().zip(coef).map(|(&c, v)| b_all[c] * v).sum::<f64>();
        let mut cov1 = e1 + cs.iter().zip(coef).map(|(&c, v)| pq[c] * v).sum::<f64>();
        for (a, &ca) in cs.iter().enumerate() {
            for (b, &cb) in cs.iter().enumerate() {
                cov1 += coef[a] * coef[b] * l1[(ca, cb)];
            }
        }
        let rho = (cov1 / rss.max(1e-300)).clamp(0.0, 0.995);
        (n as f64 * (1.0 - rho) / (1.0 + rho)).max(2.0)
    };
    // The subset and the residual's worth in independent samples fixed together: a subset
    // that leaves structure is judged on the fewer samples that structure is worth.
    let mut n_eff = n_eff_of(&[], &[]);
    let (mut sel, mut coef, _) = best_subset(&groups, &g_all, &b_all, e_all, n, n_eff);
    for _ in 0..5 {
        let ne = n_eff_of(&sel, &coef);
        let (s2, c2, _) = best_subset(&groups, &g_all, &b_all, e_all, n, ne);
        n_eff = ne;
        if s2 == sel {
            break;
        }
        sel = s2;
        coef = c2;
    }
    say(&format!(
        "discovery: the residual is worth {:.0} independent samples of {n}",
        n_eff
    ));
    {
        let cols_sel: Vec<usize> = sel
            .iter()
            .flat_map(|&i| groups[i].cols.iter().copied())
            .collect();
        let kk = cols_sel.len();
        let gs = DMatrix::from_fn(kk, kk, |i, j| g_all[(cols_sel[i], cols_sel[j])]);
        let inv = gs.try_inverse();
        let rss = e_all
            + cols_sel
                .iter()
                .zip(&coef)
                .map(|(&c, v)| b_all[c] * v)
                .sum::<f64>();
        let s2 = rss / (n as f64 - kk as f64).max(1.0);
        for (i, &c) in cols_sel.iter().enumerate() {
            let t = col_term[c];
            let sd = inv
                .as_ref()
                .map_or(f64::NAN, |m| (s2 * m[(i, i)]).max(0.0).sqrt());
            out.linear.push(TermValue {
                term: TERMS[t].key.into(),
                value: coef[i] / norms[c],
                uncertainty: sd / norms[c],
                unit: TERMS[t].unit.into(),
            });
        }
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x5eed_d15c);
    let block = (nw / 8).max(1);
    let mut counts = vec![0usize; groups.len()];
    for _ in 0..BOOTSTRAPS {
        let mut mult = vec![0.0; nw];
        let mut filled = 0;
        while filled < nw {
            let start = rng.gen_range(0..nw);
            for j in 0..block.min(nw - filled) {
                mult[(start + j) % nw] += 1.0;
            }
            filled += block;
        }
        let (g, b, e) = sum_with(&mult);
        let (sel_b, _, _) = best_subset(&groups, &g, &b, e, n, n_eff);
        for i in sel_b {
            counts[i] += 1;
        }
    }
    for (i, gr) in groups.iter().enumerate() {
        if counts[i] > 0 {
            for &t in &gr.terms {
                out.stability
                    .insert(TERMS[t].key.into(), counts[i] as f64 / BOOTSTRAPS as f64);
            }
        }
    }
    // Every stable group that fits in the effect becomes a candidate of its own.
    let stable: Vec<usize> = (0..groups.len())
        .filter(|&i| counts[i] as f64 >= STABILITY * BOOTSTRAPS as f64)
        .filter(|&i| groups[i].cols.len() <= room)
        .collect();
    out.proposed = stable
        .iter()
        .flat_map(|&i| groups[i].terms.iter().map(|&t| TERMS[t].key.to_string()))
        .collect();
    say(&format!(
        "discovery: best subset {}; stable over {BOOTSTRAPS} block resamples: {}",
        if out.linear.is_empty() {
            "none".to_string()
        } else {
            out.linear
                .iter()
                .map(|t| format!("{} {:.4e}", t.term, t.value))
                .collect::<Vec<_>>()
                .join(", ")
        },
        if out.proposed.is_empty() {
            "none".to_string()
        } else {
            out.proposed.join(", ")
        }
    ));
    say(&format!(
        "discovery: chosen in the resamples: {}",
        out.stability
            .iter()
            .map(|(k, v)| format!("{k} {:.0} %", 100.0 * v))
            .collect::<Vec<_>>()
            .join(", ")
    ));
    if stable.is_empty() {
        out.reason = Some(format!(
            "no term was chosen in {:.0} % of the {BOOTSTRAPS} bootstrap resamples",
            STABILITY * 100.0
        ));
        out.summary = "nothing discovered beyond the catalogue".into();
        return Ok(Proposal {
            discovery: out,
            candidates: Vec::new(),
            scales: s,
        });
    }

    // 5. Back into the model: one candidate per stable group (with the model's terms, when
    // it has some), its linear estimate alone starting the refit; the round's fits judge
    // them beside the catalogue's effects, one physical effect against another.
    // The model's terms start at their values, their ranges centred there (as wide as
    // before, and at least 10 times the value either side): a coefficient proposed small
    // beside a stand-in (a play, say) may grow once the stand-in goes, and a range fixed at
    // its first proposal would hold it at an end (seen: x at -0.126 on a sagging track of
    // -0.265 N/m with dry ball friction).
    let existing_params: Vec<FitParam> =
        terms_member(search, &members).map_or_else(Vec::new, |(ps, p)| {
            ps.iter()
                .zip(p)
                .map(|(q, v)| {
                    let (lo, hi) = if q.neutral == 0.0 {
                        let half = (0.5 * (q.hi - q.lo)).max(10.0 * v.abs());
                        (v - half, v + half)
                    } else {
                        (q.lo, q.hi)
                    };
                    FitParam {
                        lo,
                        hi,
                        grid: vec![*v],
                        ..q.clone()
                    }
                })
                .collect()
        });
    let mut candidates = Vec::new();
    for &gi in &stable {
        let cols_g = &groups[gi].cols;
        let kk = cols_g.len();
        let gs = DMatrix::from_fn(kk, kk, |i, j| g_all[(cols_g[i], cols_g[j])]);
        let bs = DVector::from_fn(kk, |i, _| b_all[cols_g[i]]);
        let Some(inv) = gs.clone().try_inverse() else {
            continue;
        };
        let c_lin = -(&inv * &bs);
        let rss_lin = e_all + bs.dot(&c_lin);
        let s2_lin = rss_lin / (n as f64 - kk as f64).max(1.0);
        let mut params = existing_params.clone();
        for (i, &c) in cols_g.iter().enumerate() {
            let (t, v) = (col_term[c], c_lin[i] / norms[c]);
            let sd = (s2_lin * inv[(i, i)]).max(0.0).sqrt() / norms[c];
            let width = (10.0 * v.abs()).max(20.0 * sd).max(1e-12);
            params.push(FitParam::new(
                TERMS[t].key,
                v - width,
                v + width,
                (3.0 * sd).max(0.05 * v.abs()).max(1e-12),
                vec![v],
                0.0,
            ));
        }
        if let (true, Some(l)) = (
            groups[gi].terms.iter().any(|t| WAVE.contains(t)),
            wavelength,
        ) {
            // Within 2 rad of phase at the ends of the travel: the cost is close to periodic
            // in that phase, with a minimum per period, and the scan's linearised optimum can
            // be several steps from the refitted one when the ripple is strong.
            let w = (WAVE_REFIT_PHASE / (2.0 * std::f64::consts::PI * s.x_abs_max.max(1e-3) / l))
                .min(0.3);
            params.push(FitParam::new(
                "wavelength",
                l * (1.0 - w),
                l * (1.0 + w),
                0.1 * w * l,
                vec![l],
                f64::INFINITY,
            ));
        }
        candidates.push(Candidate {
            kind: CandidateKind::Effect(EffectKind::ForceTerms),
            params,
            held: &[],
            acts_through: "the terms found beyond the catalogue",
        });
    }
    if candidates.is_empty() {
        out.reason = Some("the proposed terms' sensitivities are degenerate".into());
        out.summary = "nothing discovered beyond the catalogue".into();
    } else {
        out.summary = format!("proposed {}", out.proposed.join(", "));
    }
    Ok(Proposal {
        discovery: out,
        candidates,
        scales: s,
    })
}

/// The fit of a `force_terms` candidate `ci` refitted without the terms whose 95 % interval
/// contains 0 (each term is an effect of its own and must earn its place), until every
/// remaining coefficient's interval excludes 0 or none is left to drop.
pub(super) fn prune(
    search: &mut Search,
    ci: usize,
    fs: FittedSet,
    warm: &[super::predict::WindowFit],
    min_delta_bic: f64,
    say: &mut dyn FnMut(&str),
) -> Result<FittedSet> {
    let fs = prune_intervals(search, ci, fs, warm, say)?;
    prune_bic(search, ci, fs, warm, min_delta_bic, say)
}

/// The candidate's parameters without the coefficients `drop` (and without the wavelength
/// when no wave coefficient is left), each starting at its value in `p`.
fn without(params: &[FitParam], p: &[f64], drop: &[usize]) -> (Vec<FitParam>, Vec<f64>) {
    let wave_left =
        (0..params.len()).any(|j| !drop.contains(&j) && params[j].name.starts_with("wave_"));
    let keep: Vec<usize> = (0..params.len())
        .filter(|j| !drop.contains(j))
        .filter(|&j| params[j].name != "wavelength" || wave_left)
        .collect();
    (
        keep.iter()
            .map(|&j| FitParam {
                grid: vec![p[j]],
                ..params[j].clone()
            })
            .collect(),
        keep.iter().map(|&j| p[j]).collect(),
    )
}

/// Backward elimination among the terms: the term (the wave pair counts as one) whose
/// removal raises BIC least is taken out while that rise is below the margin an effect needs
/// to be added; a term must pay for itself as a catalogue effect does.
fn prune_bic(
    search: &mut Search,
    ci: usize,
    mut fs: FittedSet,
    warm: &[super::predict::WindowFit],
    min_delta_bic: f64,
    say: &mut dyn FnMut(&str),
) -> Result<FittedSet> {
    loop {
        let params = search.cands[ci].params.clone();
        let p = fs.members.last().expect("member").1.clone();
        // Groups of coefficients: each term, the wave pair together.
        let mut groups: Vec<Vec<usize>> = Vec::new();
        let waves: Vec<usize> = (0..params.len())
            .filter(|&j| params[j].name.starts_with("wave_"))
            .collect();
        if !waves.is_empty() {
            groups.push(waves);
        }
        for j in 0..params.len() {
            let n = params[j].name;
            if n != "wavelength" && !n.starts_with("wave_") {
                groups.push(vec![j]);
            }
        }
        if groups.len() < 2 {
            return Ok(fs);
        }
        let mut best: Option<(Vec<FitParam>, FittedSet, f64, String)> = None;
        for g in &groups {
            let (reduced, start) = without(&params, &p, g);
            search.cands[ci].params = reduced.clone();
            let mut members = fs.members.clone();
            members.last_mut().expect("member").1 = start;
            let r = search.fit(members, warm, false, Start::Grid)?;
            let d = r.bic - fs.bic;
            let names = g
                .iter()
                .map(|&j| params[j].name)
                .collect::<Vec<_>>()
                .join(" + ");
            say(&format!("discovery: without {names}: delta BIC {d:+.1}"));
            if best.as_ref().is_none_or(|b| d < b.2) {
                best = Some((reduced, r, d, names));
            }
        }
        search.cands[ci].params = params.clone();
        let Some((reduced, r, d, names)) = best else {
            return Ok(fs);
        };
        if d >= min_delta_bic {
            return Ok(fs);
        }
        say(&format!(
            "discovery: dropping {names} (taking it out changes BIC by only {d:+.1})"
        ));
        search.cands[ci].params = reduced;
        fs = r;
    }
}

/// [`prune`]'s first part: the terms whose 95 % interval contains 0 are dropped.
fn prune_intervals(
    search: &mut Search,
    ci: usize,
    mut fs: FittedSet,
    warm: &[super::predict::WindowFit],
    say: &mut dyn FnMut(&str),
) -> Result<FittedSet> {
    for _ in 0..3 {
        let offset: usize = fs.members[..fs.members.len() - 1]
            .iter()
            .map(|(_, p)| p.len())
            .sum();
        let p = fs.members.last().expect("member").1.clone();
        let params = search.cands[ci].params.clone();
        let is_coef = |j: usize| params[j].name != "wavelength";
        let weak: Vec<usize> = (0..params.len())
            .filter(|&j| is_coef(j))
            .filter(|&j| {
                let hw = fs.half_width.get(offset + j).copied().unwrap_or(f64::NAN);
                !(hw.is_finite() && p[j].abs() > hw)
            })
            .collect();
        let n_coef = (0..params.len()).filter(|&j| is_coef(j)).count();
        if weak.is_empty() || weak.len() == n_coef {
            return Ok(fs);
        }
        let (reduced, start) = without(&params, &p, &weak);
        say(&format!(
            "discovery: dropping {} (95 % interval contains 0), refitting {}",
            weak.iter()
                .map(|&j| params[j].name)
                .collect::<Vec<_>>()
                .join(", "),
            reduced
                .iter()
                .filter(|q| q.name != "wavelength")
                .map(|q| q.name)
                .collect::<Vec<_>>()
                .join(", ")
        ));
        search.cands[ci].params = reduced;
        let mut members = fs.members.clone();
        members.last_mut().expect("member").1 = start;
        fs = search.fit(members, warm, false, Start::Grid)?;
    }
    Ok(fs)
}

/// Catalogue effects at plausible values tried against a stand-in by [`completed_by_terms`].
pub(super) const LOOKAHEAD: usize = 3;

/// `fs` (a round's fit of one candidate beside the model) completed by the best group of
/// terms that its own residual proposes: each group fitted beside it and pruned like a
/// round's terms, the candidate then fitted again from its grid beside them, and the best
/// refitted jointly; `None` when nothing is proposed. A stand-in at an implausible value and a plausible effect are
/// compared one step ahead this way: the catalogue lacks what the stand-in covers, and the
/// plausible effect completed by the terms it leaves may explain more than the stand-in
/// completed by its own.
pub(super) fn completed_by_terms(
    search: &mut Search,
    fs: &FittedSet,
    min_delta_bic: f64,
) -> Result<Option<FittedSet>> {
    let mut quiet = |_: &str| {};
    let prop = propose(
        search,
        fs,
        "a stand-in is compared one step ahead",
        &mut quiet,
    )?;
    let is_terms = |c: &Candidate| c.kind == CandidateKind::Effect(EffectKind::ForceTerms);
    // The effect the round fitted (the last member): fitted without the terms, it can be far
    // from where it is beside them (dry ball friction fitted at 0.034 alone on a sagging
    // track is 0.02 beside the slope its residual proposes; held at 0.034, the slope lost to
    // a quadratic drag, 13,986 against 13,109 of BIC). So each group of terms, once fitted
    // with the effect held, has the effect fitted again from its own grid with the terms
    // held; the best completion is refitted jointly until it stops gaining.
    let own = fs.members.last().map(|(c, _)| *c);
    let mut best: Option<FittedSet> = None;
    for cand in prop.candidates {
        let start: Vec<f64> = cand.params.iter().map(|p| p.neutral).collect();
        search.cands.push(cand);
        let ci = search.cands.len() - 1;
        let mut members = fs.members.clone();
        members.retain(|(c, _)| !is_terms(&search.cands[*c]));
        members.push((ci, start));
        let g = match search.fit(members, &fs.eval.inner, false, Start::Grid) {
            Ok(g) => prune(search, ci, g, &fs.eval.inner, min_delta_bic, &mut quiet)?,
            Err(crate::error::Error::Scenario(_)) => continue,
            Err(e) => return Err(e),
        };
        let g = match own.and_then(|o| g.members.iter().position(|(c, _)| *c == o)) {
            Some(pos) if !search.cands[g.members[pos].0].is_plant() => {
                let mut m = g.members.clone();
                let moved = m.remove(pos);
                m.push(moved);
                match search.fit(m, &g.eval.inner, false, Start::Grid) {
                    Ok(a) if a.bic < g.bic => a,
                    Ok(_) | Err(crate::error::Error::Scenario(_)) => g,
                    Err(e) => return Err(e),
                }
            }
            _ => g,
        };
        if best.as_ref().is_none_or(|b| g.bic < b.bic) {
            best = Some(g);
        }
    }
    match best {
        Some(g) if g.members.len() > 1 => {
            Ok(Some(search.refit_until_converged(&g, min_delta_bic)?))
        }
        other => Ok(other),
    }
}
