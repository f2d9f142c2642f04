//! The measured-data loop: simulate the declared model on a log, find the residual, trace it
//! to the effect of the catalogue the model lacks, add it, refit, report before and after.
//!
//! - [`predict`]: windowed prediction, the error metric (FORMATS.md section 6);
//! - [`lm`]: bounded Levenberg-Marquardt;
//! - [`residual`]: whiteness and cross-correlation tests (MATLAB `resid` conventions);
//! - this module: the effect search (grid start, LM refinement, BIC forward selection with
//!   joint refits, 95 % intervals from the Jacobian) and the report (section 7).
//!
//! Each candidate is scored with the initial states of every window re-fitted for it
//! (variable projection: the cost of a parameter value is the cost at the best initial
//! states), so an effect is credited only with what initial conditions cannot explain.

pub mod discover;
pub mod lm;
pub mod predict;
pub mod report;
pub mod residual;

use crate::effects::{resolve_effects, Band, EffectKind, EffectSpec, FitContext};
use crate::error::{Error, Result};
use crate::measured::MeasuredData;
use crate::plant::PlantModel;
use crate::rig::Rig;
use crate::scenario::file::PlantSpec;
use lm::{brent, levenberg_marquardt_points, LmOptions, Point};
use nalgebra::DMatrix;
use predict::{BandMemories, BeamTrack, WindowFit, WindowModel, WindowTol};
pub use report::{
    Bic, FitReport, FoundEffect, Intervals, Model, Params, PlantParameters, Rejected, Removed,
    ResidualTests, Tried, Validation, ValidationStep, Work,
};
use serde::Serialize;
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::rc::Rc;
use std::sync::{Arc, Mutex};

/// One free parameter of a candidate effect (see [`crate::effects::FitParam`]).
pub type ParamSpec = crate::effects::FitParam;

/// What a candidate adds to the model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CandidateKind {
    /// An effect of the catalogue (or a registered one).
    Effect(EffectKind),
    /// The uncertain plant parameters of `[fit] uncertain`.
    Plant,
}

/// A catalogue effect that the search may add.
#[derive(Debug, Clone)]
pub struct Candidate {
    /// What it adds.
    pub kind: CandidateKind,
    /// Free parameters.
    pub params: Vec<ParamSpec>,
    /// Keys held at fixed values.
    pub held: &'static [(&'static str, f64)],
    /// The physical signal the effect acts through (for the evidence text).
    pub acts_through: &'static str,
}

impl Candidate {
    /// `kind` in the catalogue (`"plant"` for the uncertain plant parameters).
    pub fn name(&self) -> &'static str {
        match self.kind {
            CandidateKind::Effect(k) => k.name(),
            CandidateKind::Plant => PLANT,
        }
    }

    /// Whether this is the uncertain plant parameters.
    pub fn is_plant(&self) -> bool {
        self.kind == CandidateKind::Plant
    }

    /// Whether this and `other` belong to one group of effects of which a model holds at
    /// most one (the `band`: `backlash` and `backlash_deadzone`).
    pub fn shares_group(&self, other: &Candidate) -> bool {
        let group = |c: &Candidate| match c.kind {
            CandidateKind::Effect(k) => k.def().exclusive_group(),
            CandidateKind::Plant => None,
        };
        group(self).is_some() && group(self) == group(other)
    }

    /// Why these parameter values are not plausible for the physical effect, if one is not
    /// (the first such parameter's reason).
    pub fn implausible(&self, p: &[f64]) -> Option<String> {
        self.params
            .iter()
            .zip(p)
            .find_map(|(ps, v)| ps.implausible(*v))
    }

    /// The effect with these parameter values, in scenario syntax (the held keys in their
    /// schema place); `None` for the uncertain plant parameters, which are no effect.
    pub fn spec(&self, p: &[f64]) -> Option<EffectSpec> {
        let CandidateKind::Effect(kind) = self.kind else {
            return None;
        };
        let mut values = crate::effects::Values::default();
        for key in kind.def().params() {
            if let Some(i) = self.params.iter().position(|ps| ps.name == key.name) {
                values.0.push((key.name, p[i]));
            } else if let Some((_, v)) = self.held.iter().find(|(n, _)| *n == key.name) {
                values.0.push((key.name, *v));
            }
        }
        Some(EffectSpec { kind, values })
    }
}

/// Kind of the pseudo-candidate that holds the uncertain plant parameters.
pub const PLANT: &str = "plant";

/// A plant spec with some of its keys replaced.
fn with_plant_params(plant: &PlantSpec, c: &Candidate, p: &[f64]) -> Result<PlantSpec> {
    let fail = |e: serde_json::Error| {
        crate::error::invalid(
            "fit.uncertain",
            format!("cannot set the plant parameters: {e}"),
        )
    };
    let mut v = serde_json::to_value(plant).map_err(fail)?;
    if let Some(obj) = v.as_object_mut() {
        for (ps, val) in c.params.iter().zip(p) {
            obj.insert(ps.name.to_string(), json!(val));
        }
    }
    Ok(serde_json::from_value(v).map_err(fail)?)
}

/// The uncertain plant parameters of `[fit] uncertain` as a pseudo-candidate.
fn plant_candidate(data: &MeasuredData, plant_spec: &PlantSpec) -> Result<Option<Candidate>> {
    let Some(unc) = &data.file.fit.uncertain else {
        return Ok(None);
    };
    if unc.is_empty() {
        return Ok(None);
    }
    let declared = serde_json::to_value(plant_spec).unwrap_or(Value::Null);
    let resolved = crate::scenario::resolve::resolve_plant(plant_spec)?;
    let mut params = Vec::new();
    for (key, bounds) in unc {
        let bad = |m: String| {
            Error::Data(crate::error::DataError::Invalid {
                file: data.manifest.display().to_string(),
                line: None,
                column: None,
                message: format!("fit.uncertain.{key}: {m}"),
            })
        };
        let name: &'static str = match key.as_str() {
            "m" => "m", "r" => "r", "Ib" => "Ib", "Iw" => "Iw", "g" => "g", "input_gain" => "input_gain", "J" => "J", "inertia_ratio" => "inertia_ratio",
            other => return Err(bad(format!("\"{other}\" is not an uncertain parameter of the plant (m, r, Ib, Iw, g, input_gain, J, inertia_ratio)"))),
        };
        let [lo, hi] = *bounds;
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(bad(format!("bounds [{lo}, {hi}] are not an interval")));
        }
        // Start at the declared (or defaulted) value.
        let start = declared
            .get(name)
            .and_then(|v| v.as_f64())
            .or(match (&resolved, name) {
                (PlantModel::He2007(p), "J") => Some(p.j),
                (PlantModel::He2007(p), "input_gain") => Some(p.b),
                (PlantModel::He2007(p), "g") => Some(p.g),
                (PlantModel::BeamAngle(p), "g") => Some(p.g),
                (PlantModel::BeamAngle(p), "inertia_ratio") => Some(p.inertia_ratio),
                _ => None,
            })
            .unwrap_or(0.5 * (lo + hi))
            .clamp(lo, hi);
        params.push(par(
            name,
            lo,
            hi,
            0.01 * start.abs().max(1e-6),
            vec![start],
            start,
        ));
    }
    Ok(Some(Candidate {
        kind: CandidateKind::Plant,
        params,
        held: &[],
        acts_through: "the plant's own parameters",
    }))
}

fn par(
    name: &'static str,
    lo: f64,
    hi: f64,
    scale: f64,
    grid: Vec<f64>,
    neutral: f64,
) -> ParamSpec {
    ParamSpec::new(name, lo, hi, scale, grid, neutral)
}

/// The quantum of the measured beam angle a band acts on ([`FitContext::angle_quantum`]).
pub(crate) fn angle_quantum(data: &MeasuredData, plant: &PlantModel) -> f64 {
    let measured = plant.has_beam()
        && data
            .outputs
            .iter()
            .any(|o| o.role == Some(crate::plant::Role::Beam));
    if measured {
        data.sensors.alpha_quantum
    } else {
        0.0
    }
}

/// Every effect (catalogue and registered) that applies to the data's plant family, that the
/// fit can try there and that is not declared yet, with parameter ranges scaled to the rig
/// (masses, inertias, the logged input, the sample time); `[fit] candidates` narrows the list.
pub fn candidates(data: &MeasuredData, plant: &PlantModel) -> Vec<Candidate> {
    let declared: Vec<EffectKind> = data.file.effect.iter().map(|e| e.kind).collect();
    let umax = data.u.iter().fold(0.0f64, |a, v| a.max(v.abs())).max(1e-12);
    let ctx = FitContext {
        plant,
        ts: data.ts,
        umax,
        angle_quantum: angle_quantum(data, plant),
    };
    let declared_groups: Vec<&str> = declared
        .iter()
        .filter_map(|k| k.def().exclusive_group())
        .collect();
    let mut v = Vec::new();
    for kind in EffectKind::all() {
        let def = kind.def();
        if declared.contains(&kind)
            || def
                .exclusive_group()
                .is_some_and(|g| declared_groups.contains(&g))
            || def.applies_to(plant).is_err()
        {
            continue;
        }
        let Some(params) = def.fit_ranges(&ctx) else {
            continue;
        };
        v.push(Candidate {
            kind: CandidateKind::Effect(kind),
            params,
            held: def.fit_held(),
            acts_through: def.acts_through(),
        });
    }
    if let Some(list) = &data.file.fit.candidates {
        v.retain(|c| list.iter().any(|k| k == c.name()));
    }
    v
}

/// Error metric of one output.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OutputMetric {
    /// `100 (1 - |y - yhat| / |y - mean(y)|)` over all windows.
    pub fit_percent: f64,
    /// Root-mean-square prediction error (output units).
    pub rmse: f64,
}

/// A model evaluated on the data: residuals at the best initial states of every window.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// Weighted residuals, window after window (`[sample][output]` inside a window).
    pub r: Vec<f64>,
    /// Fitted initial state of every window.
    pub inner: Vec<WindowFit>,
    /// Weighted sum of squares.
    pub rss: f64,
}

/// A beam track and the window fits behind it.
struct CachedTrack {
    plant: PlantSpec,
    key: u64,
    a1: f64,
    track: Arc<BeamTrack>,
    fits: Arc<Vec<WindowFit>>,
}

/// Ratio between the play widths of neighbouring beam tracks.
const TRACK_PLAY_STEP: f64 = 1.03;

/// One remembered evaluation: everything it was computed from, and its result.
struct MemoEntry {
    plant: PlantSpec,
    added: Vec<EffectSpec>,
    /// The beam track it used (held, so that its address is not reused).
    track: Option<Arc<BeamTrack>>,
    /// The warm start's window fits (only their parameters and Jacobians are read).
    warm: Option<Vec<WindowFit>>,
    /// How closely its window fits converged.
    tol: WindowTol,
    eval: Evaluation,
}

/// Models refitted jointly at most when a round adds nothing, each until it stops gaining
/// ([`Search::refit_until_converged`]).
const MAX_END_REFITS: usize = 2;

/// Joint refits at most of a model compared one step ahead
/// ([`Search::refit_until_converged`]).
const LOOKAHEAD_REFITS: usize = 4;

/// Evaluations remembered by [`Evaluator::evaluate_with`], at most...
const MEMO_LEN: usize = 16;
/// ... and at most this many numbers in all (64 MB: a long log keeps fewer).
const MEMO_FLOATS: usize = 8 << 20;

/// Chunks of windows an evaluation that may be given up is fitted in
/// ([`Evaluator::evaluate_unless`]).
pub const EVAL_CHUNKS: usize = 5;

impl MemoEntry {
    /// Numbers held.
    fn size(&self) -> usize {
        self.eval.size() + self.warm.as_deref().map_or(0, fits_size)
    }
}

/// Numbers held by window fits.
fn fits_size(v: &[WindowFit]) -> usize {
    v.iter()
        .map(|f| {
            f.p.len()
                + f.r.len()
                + f.jac.as_ref().map_or(0, |j| j.len())
                + f.others
                    .iter()
                    .map(|o| o.p.len() + o.jac.as_ref().map_or(0, |j| j.len()))
                    .sum::<usize>()
        })
        .sum()
}

impl Evaluation {
    /// Numbers held.
    fn size(&self) -> usize {
        self.r.len() + fits_size(&self.inner)
    }
}

/// Whether two warm starts are the same to the bit, in what a window fit reads of them.
fn same_warm(a: Option<&[WindowFit]>, b: Option<&[WindowFit]>) -> bool {
    let bits = |x: &[f64], y: &[f64]| {
        x.len() == y.len() && x.iter().zip(y).all(|(u, v)| u.to_bits() == v.to_bits())
    };
    let same_jac = |a: &Option<DMatrix<f64>>, b: &Option<DMatrix<f64>>| match (a, b) {
        (None, None) => true,
        (Some(j), Some(k)) => j.shape() == k.shape() && bits(j.as_slice(), k.as_slice()),
        _ => false,
    };
    match (a, b) {
        (None, None) => true,
        (Some(a), Some(b)) => {
            a.len() == b.len()
                && a.iter().zip(b).all(|(f, g)| {
                    f.start == g.start
                        && bits(&f.p, &g.p)
                        && same_jac(&f.jac, &g.jac)
                        && f.others.len() == g.others.len()
                        && f.others.iter().zip(&g.others).all(|(o, q)| {
                            o.start == q.start && bits(&o.p, &q.p) && same_jac(&o.jac, &q.jac)
                        })
                })
        }
        _ => false,
    }
}

/// Evaluates models made of the declared rig plus added effects.
pub struct Evaluator<'a> {
    /// The data.
    pub data: &'a MeasuredData,
    /// Plant (with a unit mass set for a `beam_angle` without one, so force effects exist).
    pub plant_spec: PlantSpec,
    /// Horizon (s).
    pub horizon_s: f64,
    /// Effects every model has (the manifest's declared ones).
    pub declared: Vec<EffectSpec>,
    /// Beam tracks already computed, by plant and play half-width.
    tracks: Mutex<Vec<CachedTrack>>,
    /// Effects (besides the declared ones) the beam tracks are computed with: those the
    /// search has accepted, not the candidate being tried.
    track_effects: Mutex<Vec<EffectSpec>>,
    /// The last evaluations (newest last): a search asks for the same one again (a line
    /// search's best point, a polish of a model just polished), and an evaluation is a
    /// pure function of its model, beam track and warm start.
    memo: Mutex<std::collections::VecDeque<MemoEntry>>,
    /// How long each window took last (the order in which the windows are handed out).
    times: Arc<predict::WindowTimes>,
    /// The band memories of the last few beam tracks and bands (see
    /// [`Evaluator::band_memories`]), keyed by the track and the band's parameters' bits.
    memories: Mutex<Vec<(Arc<BeamTrack>, [u64; 5], BandMemories)>>,
    /// How closely the window fits of the evaluations asked for now converge (see
    /// [`Evaluator::with_tol`]).
    tol: Mutex<WindowTol>,
    /// The simulations of its window models, counted.
    pub(crate) work: Arc<predict::WorkCount>,
}

/// Band memories kept by an [`Evaluator`]: a search's models share a few bands at a time.
const MEMORIES_KEPT: usize = 8;

/// Whether two parameter vectors are the same to the bit.
fn bits_equal(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// The bits of a band's kind and parameters (a key that tells apart what `==` on floats
/// would not).
fn band_bits(band: Band) -> [u64; 5] {
    match band {
        Band::Backlash { a1 } => [0, a1.to_bits(), 0, 0, 0],
        Band::BacklashDeadzone {
            a1,
            a2,
            dalpha,
            dalphadot,
        } => [
            1,
            a1.to_bits(),
            a2.to_bits(),
            dalpha.to_bits(),
            dalphadot.to_bits(),
        ],
    }
}

impl<'a> Evaluator<'a> {
    /// For the data's declared model.
    pub fn new(data: &'a MeasuredData, horizon_s: f64) -> Self {
        let mut plant_spec = data.file.plant.clone();
        if let PlantSpec::BeamAngle(s) = &mut plant_spec {
            if s.m.is_none() {
                s.m = Some(1.0);
            }
        }
        Evaluator {
            data,
            plant_spec,
            horizon_s,
            declared: data.file.effect.clone(),
            tracks: Mutex::new(Vec::new()),
            track_effects: Mutex::new(Vec::new()),
            memo: Mutex::new(std::collections::VecDeque::new()),
            times: predict::WindowTimes::new(data.window_starts(horizon_s).len()),
            memories: Mutex::new(Vec::new()),
            tol: Mutex::new(WindowTol::Tight),
            work: Arc::default(),
        }
    }

    /// For a given model (plant and full effect list, e.g. a fit report's `model`).
    pub fn for_model(
        data: &'a MeasuredData,
        plant_spec: PlantSpec,
        effects: Vec<EffectSpec>,
        horizon_s: f64,
    ) -> Self {
        Evaluator {
            data,
            plant_spec,
            horizon_s,
            declared: effects,
            tracks: Mutex::new(Vec::new()),
            track_effects: Mutex::new(Vec::new()),
            memo: Mutex::new(std::collections::VecDeque::new()),
            times: predict::WindowTimes::new(data.window_starts(horizon_s).len()),
            memories: Mutex::new(Vec::new()),
            tol: Mutex::new(WindowTol::Tight),
            work: Arc::default(),
        }
    }

    /// The effect list of a model: declared effects, then the added ones.
    pub fn effects(&self, added: &[EffectSpec]) -> Vec<EffectSpec> {
        let mut v = self.declared.clone();
        v.extend_from_slice(added);
        v
    }

    /// The rig of a model.
    pub fn rig(&self, added: &[EffectSpec]) -> Result<Rig> {
        self.rig_with(&self.plant_spec, added)
    }

    /// The rig of a model with another plant (uncertain plant parameters set).
    pub fn rig_with(&self, plant_spec: &PlantSpec, added: &[EffectSpec]) -> Result<Rig> {
        let plant = crate::scenario::resolve::resolve_plant(plant_spec)?;
        let effects = resolve_effects(&plant, &self.effects(added))?;
        Ok(Rig { plant, effects })
    }

    /// Evaluate a model, re-fitting every window's initial state (warm-started from `warm`).
    pub fn evaluate(&self, added: &[EffectSpec], warm: Option<&[WindowFit]>) -> Result<Evaluation> {
        self.evaluate_with(&self.plant_spec, added, warm)
    }

    /// [`Evaluator::evaluate`] without the windows' Jacobians (a prediction needs only the
    /// residuals): memory per window stays at its residuals, whatever the log's length.
    pub fn evaluate_lean(&self, added: &[EffectSpec]) -> Result<Evaluation> {
        self.evaluate_lean_ticked(added, None, &|| {})
    }

    /// [`Evaluator::evaluate_lean`], calling `tick` after each window (from any thread).
    /// With `also_from`, each window is also fitted from that window fit (another model's,
    /// of the same log: the declared model's, as the search reaches a model from it) and
    /// the better fit is kept: the window costs of a model with a position-periodic term
    /// have several minima, and a cold start alone can stop in a worse one than the path
    /// the search took.
    pub fn evaluate_lean_ticked(
        &self,
        added: &[EffectSpec],
        also_from: Option<&[WindowFit]>,
        tick: &(dyn Fn() + Sync),
    ) -> Result<Evaluation> {
        let wm = self.window_model(&self.plant_spec, added)?;
        let per = wm.map_windows(|w, k0| {
            let mut f = wm.fit_window(k0, None);
            if let Some(from) = also_from.and_then(|a| a.get(w)) {
                let g = wm.fit_window(k0, Some(from));
                if g.cost() < f.cost() {
                    f = g;
                }
            }
            f.jac = None;
            f.others = Vec::new();
            tick();
            f
        });
        let mut r = Vec::with_capacity(per.len() * wm.n_resid());
        for f in &per {
            r.extend_from_slice(&f.r);
        }
        let rss = r.iter().map(|v| v * v).sum();
        Ok(Evaluation { r, inner: per, rss })
    }

    /// `f()` with the window fits of its evaluations converged to `tol` (the tolerance
    /// before is restored after it).
    pub fn with_tol<T>(&self, tol: WindowTol, f: impl FnOnce() -> T) -> T {
        let before = std::mem::replace(&mut *self.tol.lock().expect("tolerance"), tol);
        let out = f();
        *self.tol.lock().expect("tolerance") = before;
        out
    }

    /// The tolerance of the window fits asked for now.
    fn tol(&self) -> WindowTol {
        *self.tol.lock().expect("tolerance")
    }

    /// Drop the cached beam tracks, their window fits and band memories (a prediction
    /// evaluates each model once: keeping them would hold two window fits per sample of a
    /// long log).
    pub fn forget_tracks(&self) {
        self.tracks.lock().expect("track cache").clear();
        self.memories.lock().expect("memory cache").clear();
    }

    /// [`Evaluator::evaluate`] with another plant.
    pub fn evaluate_with(
        &self,
        plant_spec: &PlantSpec,
        added: &[EffectSpec],
        warm: Option<&[WindowFit]>,
    ) -> Result<Evaluation> {
        let rig = self.rig_with(plant_spec, added)?;
        let track = self.track(plant_spec, &rig)?;
        if let Some(e) = self.remembered(plant_spec, added, &track, warm) {
            return Ok(e);
        }
        let wm = self.model_on(rig, &track);
        let per = wm.map_windows(|w, k0| wm.fit_window(k0, warm.and_then(|c| c.get(w))));
        Ok(self.remember(plant_spec, added, track, warm, per, wm.n_resid()))
    }

    /// [`Evaluator::evaluate_with`], given up (`Ok(None)`) as soon as `hopeless` says so of
    /// the window costs known so far (`Some` for a window fitted). The windows are fitted in
    /// [`EVAL_CHUNKS`] interleaved chunks (window `w` in chunk `w % EVAL_CHUNKS`), asked after
    /// each; every window's fit is the one [`Evaluator::evaluate_with`] makes, so a complete
    /// evaluation is the same to the bit. Only complete evaluations are remembered.
    pub fn evaluate_unless(
        &self,
        plant_spec: &PlantSpec,
        added: &[EffectSpec],
        warm: Option<&[WindowFit]>,
        hopeless: &dyn Fn(&[Option<f64>]) -> bool,
    ) -> Result<Option<Evaluation>> {
        let rig = self.rig_with(plant_spec, added)?;
        let track = self.track(plant_spec, &rig)?;
        if let Some(e) = self.remembered(plant_spec, added, &track, warm) {
            return Ok(Some(e));
        }
        let wm = self.model_on(rig, &track);
        let nw = wm.starts.len();
        let mut fits: Vec<Option<WindowFit>> = (0..nw).map(|_| None).collect();
        let mut costs: Vec<Option<f64>> = vec![None; nw];
        for c in 0..EVAL_CHUNKS.min(nw) {
            let ws: Vec<usize> = (c..nw).step_by(EVAL_CHUNKS).collect();
            let chunk =
                wm.map_windows_at(&ws, |w, k0| wm.fit_window(k0, warm.and_then(|a| a.get(w))));
            for (w, f) in ws.into_iter().zip(chunk) {
                costs[w] = Some(f.cost());
                fits[w] = Some(f);
            }
            if c + 1 < EVAL_CHUNKS.min(nw) && hopeless(&costs) {
                return Ok(None);
            }
        }
        let per: Vec<WindowFit> = fits
            .into_iter()
            .map(|f| f.expect("every chunk fitted"))
            .collect();
        Ok(Some(self.remember(
            plant_spec,
            added,
            track,
            warm,
            per,
            wm.n_resid(),
        )))
    }

    /// A remembered evaluation of the same model, beam track and warm start.
    fn remembered(
        &self,
        plant_spec: &PlantSpec,
        added: &[EffectSpec],
        track: &Option<Arc<BeamTrack>>,
        warm: Option<&[WindowFit]>,
    ) -> Option<Evaluation> {
        let same_track = |t: &Option<Arc<BeamTrack>>| match (t, track) {
            (None, None) => true,
            (Some(a), Some(b)) => Arc::ptr_eq(a, b),
            _ => false,
        };
        let tol = self.tol();
        self.memo
            .lock()
            .expect("memo")
            .iter()
            .rev()
            .find(|m| {
                m.plant == *plant_spec
                    && m.added == added
                    && same_track(&m.track)
                    && m.tol == tol
                    && same_warm(m.warm.as_deref(), warm)
            })
            .map(|m| m.eval.clone())
    }

    /// The evaluation of the window fits `per`, remembered.
    fn remember(
        &self,
        plant_spec: &PlantSpec,
        added: &[EffectSpec],
        track: Option<Arc<BeamTrack>>,
        warm: Option<&[WindowFit]>,
        per: Vec<WindowFit>,
        n_resid: usize,
    ) -> Evaluation {
        let mut r = Vec::with_capacity(per.len() * n_resid);
        for f in &per {
            r.extend_from_slice(&f.r);
        }
        let rss = r.iter().map(|v| v * v).sum();
        let eval = Evaluation { r, inner: per, rss };
        let entry = MemoEntry {
            plant: plant_spec.clone(),
            added: added.to_vec(),
            track,
            warm: warm.map(<[WindowFit]>::to_vec),
            tol: self.tol(),
            eval: eval.clone(),
        };
        let keep = (MEMO_FLOATS / entry.size().max(1)).min(MEMO_LEN);
        let mut memo = self.memo.lock().expect("memo");
        while memo.len() >= keep.max(1) {
            memo.pop_front();
        }
        if keep > 0 {
            memo.push_back(entry);
        }
        eval
    }

    /// The window model of a plant with `added` effects (on the beam track it implies).
    pub fn window_model(
        &self,
        plant_spec: &PlantSpec,
        added: &[EffectSpec],
    ) -> Result<WindowModel<'a>> {
        let rig = self.rig_with(plant_spec, added)?;
        let track = self.track(plant_spec, &rig)?;
        Ok(self.model_on(rig, &track))
    }

    /// The window model of `rig` on `track`, its windows handed out by this search's
    /// timings (see [`predict::WindowTimes`]).
    fn model_on(&self, rig: Rig, track: &Option<Arc<BeamTrack>>) -> WindowModel<'a> {
        let memories = match (track, rig.effects.band) {
            (Some(t), Some(band)) => self.band_memories(t, band),
            _ => BandMemories::of(self.data, rig.effects.band, track.as_deref()),
        };
        WindowModel::with_memories(self.data, rig, self.horizon_s, memories)
            .timed(&self.times)
            .with_tol(self.tol())
            .counted(&self.work)
    }

    /// The simulation work of this evaluator's window models so far.
    pub fn work(&self) -> &predict::WorkCount {
        &self.work
    }

    /// The band memories of `band` along `track` ([`BandMemories::of`]), remembered for
    /// the last few pairs: the models of a line search over another effect's parameter
    /// share them.
    fn band_memories(&self, track: &Arc<BeamTrack>, band: Band) -> BandMemories {
        let key = band_bits(band);
        if let Some((_, _, m)) = self
            .memories
            .lock()
            .expect("memory cache")
            .iter()
            .find(|(t, k, _)| Arc::ptr_eq(t, track) && *k == key)
        {
            return m.clone();
        }
        let m = BandMemories::of(self.data, Some(band), Some(track));
        let mut cache = self.memories.lock().expect("memory cache");
        if cache.len() >= MEMORIES_KEPT {
            cache.remove(0);
        }
        cache.push((track.clone(), key, m.clone()));
        m
    }

    /// The beam track behind a band's memory (see [`BeamTrack`]). It is
    /// computed with the declared effects only and the band's play, so that every model
    /// with the same plant and play sees the same band history: an effect added beside the
    /// band is judged on what it does, not on a changed smoothing of the angle.
    pub fn track(&self, plant_spec: &PlantSpec, rig: &Rig) -> Result<Option<Arc<BeamTrack>>> {
        let Some(a1) = rig.effects.band.map(|b| b.a1()) else {
            return Ok(None);
        };
        // The play only steers the smoother (through the ball's weight on the beam), so
        // widths within 3 % share a track: the optimiser's nearby trial widths reuse it.
        let (key, a1) = if a1 > 0.0 {
            let b = (a1.ln() / TRACK_PLAY_STEP.ln()).round();
            (b.to_bits(), TRACK_PLAY_STEP.powf(b))
        } else {
            (a1.to_bits(), a1)
        };
        // The window fits of the cached track with the nearest play warm-start this one.
        let warm = {
            let cache = self.tracks.lock().expect("track cache");
            if let Some(c) = cache
                .iter()
                .find(|c| c.key == key && c.plant == *plant_spec)
            {
                return Ok(Some(c.track.clone()));
            }
            cache
                .iter()
                .filter(|c| c.plant == *plant_spec)
                .min_by(|x, y| {
                    let d = |c: &&CachedTrack| (c.a1.ln() - a1.ln()).abs();
                    d(x).total_cmp(&d(y))
                })
                .map(|c| c.fits.clone())
        };
        let extra = self.track_effects.lock().expect("track effects").clone();
        let mut base = self.rig_with(plant_spec, &extra)?;
        base.effects.band = Some(crate::effects::Band::Backlash { a1 });
        let Some((t, fits)) = BeamTrack::of(
            self.data,
            &base,
            self.horizon_s,
            warm.as_deref().map(|v| v.as_slice()),
            Some(&self.work),
        ) else {
            return Ok(None);
        };
        let t = Arc::new(t);
        let mut cache = self.tracks.lock().expect("track cache");
        if cache.len() >= 64 {
            cache.remove(0);
        }
        cache.push(CachedTrack {
            plant: plant_spec.clone(),
            key,
            a1,
            track: t.clone(),
            fits: Arc::new(fits),
        });
        Ok(Some(t))
    }

    /// Compute beam tracks with these effects from now on (bands among them are ignored:
    /// the track has its own play). Returns whether that changed anything.
    pub fn set_track_effects(&self, effects: &[EffectSpec]) -> bool {
        let v: Vec<EffectSpec> = effects
            .iter()
            .filter(|e| !e.kind.is_band())
            .cloned()
            .collect();
        let mut cur = self.track_effects.lock().expect("track effects");
        if *cur == v {
            return false;
        }
        *cur = v;
        self.tracks.lock().expect("track cache").clear();
        true
    }

    /// `f()` with the beam tracks of a model with `effects` when it has a band (a band is
    /// judged on the track the model implies; without one no track is used), then the
    /// tracks of `restore` (the current model's, at its current values) from then on.
    pub fn on_tracks_of<T>(
        &self,
        effects: &[EffectSpec],
        restore: &[EffectSpec],
        f: impl FnOnce() -> T,
    ) -> T {
        if effects.iter().any(|e| e.kind.is_band()) {
            self.set_track_effects(effects);
        }
        let out = f();
        self.set_track_effects(restore);
        out
    }

    /// Number of free per-window parameters of a model over all windows: the initial
    /// states, and every discrete choice of a window's start (capture or not, another band
    /// history), which the window fit makes by its cost like any parameter.
    pub fn n_inner_total_with(
        &self,
        plant_spec: &PlantSpec,
        added: &[EffectSpec],
    ) -> Result<usize> {
        let wm = self.window_model(plant_spec, added)?;
        Ok(wm.n_inner() * wm.starts.len() + wm.n_choices())
    }

    /// Per-output error metrics from weighted residuals.
    pub fn metrics(&self, r: &[f64]) -> BTreeMap<String, OutputMetric> {
        let no = self.data.outputs.len();
        let per = self.data.window_len(self.horizon_s);
        let starts = self.data.window_starts(self.horizon_s);
        let mut out = BTreeMap::new();
        for (o, output) in self.data.outputs.iter().enumerate() {
            let mut ys = Vec::new();
            let mut es = Vec::new();
            for (w, &k0) in starts.iter().enumerate() {
                for i in 0..per {
                    ys.push(output.values[k0 + i]);
                    es.push(r[(w * per + i) * no + o] * output.sigma);
                }
            }
            let mean = ys.iter().sum::<f64>() / ys.len() as f64;
            let den = ys.iter().map(|y| (y - mean).powi(2)).sum::<f64>().sqrt();
            let num = es.iter().map(|e| e * e).sum::<f64>().sqrt();
            out.insert(
                output.name.clone(),
                OutputMetric {
                    fit_percent: 100.0 * (1.0 - num / den.max(1e-300)),
                    rmse: num / (es.len() as f64).sqrt(),
                },
            );
        }
        out
    }

    /// The residual of one output, unweighted, concatenated over windows.
    pub fn output_residual(&self, r: &[f64], o: usize) -> Vec<f64> {
        let no = self.data.outputs.len();
        let sigma = self.data.outputs[o].sigma;
        r.iter().skip(o).step_by(no).map(|v| v * sigma).collect()
    }

    /// The logged input at the samples of the residual.
    pub fn input_at_windows(&self) -> Vec<f64> {
        let per = self.data.window_len(self.horizon_s);
        self.data
            .window_starts(self.horizon_s)
            .into_iter()
            .flat_map(|k0| self.data.u[k0..k0 + per].to_vec())
            .collect()
    }
}

/// Number of a round's best candidates whose window fits the earlier model is evaluated
/// again from (the same effort for both sides of a comparison).
const REFINE_FROM: usize = 3;

/// BIC of a weighted least-squares fit with `k` free parameters.
pub fn bic(rss: f64, n: usize, k: usize) -> f64 {
    let n = n as f64;
    n * (rss / n).ln() + k as f64 * n.ln()
}

/// A fitted set of added effects.
#[derive(Debug, Clone)]
pub struct FittedSet {
    /// Candidates (indices into the candidate list) and their parameter values.
    pub members: Vec<(usize, Vec<f64>)>,
    /// The evaluation at the optimum.
    pub eval: Evaluation,
    /// BIC.
    pub bic: f64,
    /// 95 % half-widths of every parameter, in member order.
    pub half_width: Vec<f64>,
    /// For a parameter of the last member the data carry no local information on (a NaN
    /// half-width: a deadzone's edge, whose cost is flat between the angles the beam comes
    /// to rest at, with steps), the likelihood-ratio statistic of its neutral value: the
    /// weighted cost with that parameter alone at neutral (the rest held), less the fit's,
    /// over the residual variance. NaN where not computed: only the exchange step, where
    /// one form of the band is tried in place of the other already in the model
    /// ([`Start::BandInPlace`]), computes it ([`Search::with_neutral_profile`]). In member
    /// order.
    pub neutral_lr: Vec<f64>,
}

/// The 95 % point of chi-squared with one degree of freedom: a parameter whose neutral
/// value raises the cost by more (in units of the residual variance) is excluded from it.
const CHI2_1_95: f64 = 3.841;

/// Options of the effect search.
#[derive(Debug, Clone, Copy)]
pub struct SearchOptions {
    /// BIC improvement an effect must bring to be added (default 10).
    pub min_delta_bic: f64,
    /// Effects within this BIC of the best are reported as confusable (default 10).
    pub confusable_delta_bic: f64,
    /// Largest number of effects added (default 4).
    pub max_effects: usize,
    /// When the search goes beyond the catalogue (default: when a residual test fails
    /// after it; see [`discover`]).
    pub discover: discover::DiscoverMode,
}

impl Default for SearchOptions {
    fn default() -> Self {
        SearchOptions {
            min_delta_bic: 10.0,
            confusable_delta_bic: 10.0,
            max_effects: 4,
            discover: discover::DiscoverMode::default(),
        }
    }
}

/// Terms proposed in place of an earlier effect of the model.
struct InPlace {
    /// Its kind.
    kind: &'static str,
    /// The model without it (evaluated, the others held).
    without: FittedSet,
}

/// Tolerance of a line search, relative to its bracket: a final bracket of about 0.3 % of
/// the start's, what 12 golden-section steps reach (Brent stops at about four tolerances).
const LINE_SEARCH_TOL: f64 = 8e-4;
/// At most the 14 evaluations those 12 steps take.
const LINE_SEARCH_EVALS: u64 = 14;

/// A rival of an added effect: a catalogue effect of the effect's round that passed there
/// on its own and explained at least [`RIVAL_SHARE`] of what the effect did, tried again in
/// its place once later effects are in the model (the exchange step).
struct Rival {
    /// Its candidate.
    ci: usize,
    /// Its values in that round.
    p: Vec<f64>,
    /// How far behind the effect it was by BIC in that round.
    gap: f64,
    /// The round the effect was added in.
    round: usize,
}

/// A rival explained at least this share of the added effect's BIC gain in its round.
const RIVAL_SHARE: f64 = 0.5;
/// A catalogue effect is compared one step ahead with the terms that win its round when it
/// gains at least this share of what they gain.
const TERMS_RIVAL_SHARE: f64 = 0.25;
/// At most this many rivals are kept per added effect (the best of its round).
const MAX_RIVALS: usize = 2;

/// Where [`Search::fit`] starts the last member's parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Start {
    /// The best point of the parameters' grid (a new member).
    Grid,
    /// The member's values (a joint refit of members fitted before).
    Values,
    /// The member's values, the member being one form of the band tried in place of the
    /// other (the exchange step): a scanned parameter's coarse scan is followed by a fine
    /// scan at the ends of its plateau ([`fine_scan_points`]) instead of a line search.
    /// Only there, where a band is in the model on its own evidence and the question is
    /// its form: in the rounds a flat edge is no evidence of a band at all, and the rounds'
    /// fits stay as they were.
    BandInPlace,
}

struct Search<'a, 'b> {
    ev: &'b Evaluator<'a>,
    cands: Vec<Candidate>,
    n_resid: usize,
    /// While a candidate is fitted: the last member's parameters and the per-window costs
    /// of every evaluation on its path (grid, scans, line searches, LM, polish), for the
    /// blocked cross-validation.
    path: std::cell::RefCell<Option<FitPath>>,
}

/// The members of a fitted set: candidate indices and their parameter values.
type Members = Vec<(usize, Vec<f64>)>;

/// The points a candidate's fit evaluated: the model (plant and effects, as evaluated: a
/// candidate's parameter list can be pruned after its fit), per-window costs, and
/// per-window costs from the band's history ([`WindowFit::history_cost`]).
type FitPath = Vec<(Option<PathModel>, Vec<f64>, Vec<f64>)>;

/// A path point's model: its plant and effects.
type PathModel = (PlantSpec, Vec<EffectSpec>);

/// A held-out window whose cost from the band's history, at the point chosen for its
/// block, exceeds the earlier model's there by more than this (the BIC margin an effect
/// needs by default) is fitted again from that start before it is scored (see
/// [`blocked_cv`]).
const CV_REFIT_MARGIN: f64 = 10.0;

/// Contiguous blocks of windows of the blocked cross-validation.
const CV_BLOCKS: usize = 5;

/// Per-window costs of an evaluation.
fn window_costs(e: &Evaluation) -> Vec<f64> {
    e.inner.iter().map(WindowFit::cost).collect()
}

/// Per-window costs of an evaluation with every window fitted from the band's history
/// (the window's own cost where it made no choice of band start).
fn history_costs(e: &Evaluation) -> Vec<f64> {
    e.inner
        .iter()
        .map(|f| {
            if f.history_cost.is_nan() {
                f.cost()
            } else {
                f.history_cost
            }
        })
        .collect()
}

/// The evaluation made of the better of two fits of every window (`a` on ties).
fn best_of_windows(a: Vec<WindowFit>, b: Vec<WindowFit>) -> Evaluation {
    let inner: Vec<WindowFit> = a
        .into_iter()
        .zip(b)
        .map(|(w, c)| if c.cost() < w.cost() { c } else { w })
        .collect();
    let r: Vec<f64> = inner.iter().flat_map(|f| f.r.iter().copied()).collect();
    let rss = r.iter().map(|v| v * v).sum();
    Evaluation { r, inner, rss }
}

/// The windows `lo..hi` of each cross-validation block of `nw` windows.
fn cv_blocks(nw: usize) -> impl Iterator<Item = (usize, usize)> {
    let blocks = CV_BLOCKS.min(nw.max(1));
    (0..blocks).map(move |b| (b * nw / blocks, (b + 1) * nw / blocks))
}

/// The blocked cross-validated cost of a candidate's fit `path` minus the earlier model's
/// cost (`earlier`, the model the candidate is added to or exchanged in), scored the same
/// way: its held-out windows from the band's history too. Below 0 when the candidate
/// predicts held-out blocks better.
/// `refit` fits held-out windows again from the band's history (see [`blocked_cv`]).
fn cv_delta_of(path: &FitPath, earlier: &Evaluation, refit: &Refit) -> Result<f64> {
    let costs = window_costs(earlier);
    let history = history_costs(earlier);
    let earlier_cv: f64 = if history == costs {
        earlier.rss
    } else {
        history.iter().sum()
    };
    let (cv, earlier_gain) = blocked_cv(path, &costs, &history, refit)?;
    Ok(cv - (earlier_cv + earlier_gain))
}

/// Fits held-out windows again from the band's history: for each (path point, window)
/// pair, the least history cost found at the point's model and at the earlier model's.
type Refit<'r> = dyn Fn(&[(usize, usize)]) -> Result<Vec<(f64, f64)>> + 'r;

/// Blocked cross-validated cost of a candidate from its fit's path: for each of
/// `CV_BLOCKS` contiguous blocks of windows, the parameters are those of the path's point
/// with the least cost on the other windows, and the block is scored at them. The path
/// holds every point the fit evaluated (dense near the optimum: line searches, LM steps)
/// and the neutral value (the earlier model, `earlier`), so a block whose neighbours do not
/// want the effect is scored without it. The windows' initial states are fitted on each
/// window itself at every point, as in the prediction error of `bb predict`; a held-out
/// window is scored from the band's history (`earlier_history`, the path's third column),
/// not from the band start that fits it best: that choice would be made on the data it is
/// scored on.
///
/// That fit was warm-started along the path, from another start than the one that fits
/// the window best, and it can stop far from where it should. On the seed-908 band log
/// (with the window solver's damping rule changed, which moved the search's path), one
/// window's history cost at `viscous_ball`'s point was 4,805 above the earlier model's
/// while its best start's was 0.8 below, and that one window turned the true effect's
/// cross-validated gain (-2,231 on the usual path) into +2,805: it was not tried again,
/// and the loop ended with the wrong model. So a held-out window whose history cost
/// exceeds the earlier model's there by more than [`CV_REFIT_MARGIN`] is fitted again from
/// the band's history (`refit`, given the (point, window) pairs), at the point's model and
/// at the earlier model's alike (each from the window's cold start and from the other's
/// fit), and each is scored at the least cost found. Returns the candidate's cost and the
/// change this made to the earlier model's (at most 0).
fn blocked_cv(
    path: &FitPath,
    earlier: &[f64],
    earlier_history: &[f64],
    refit: &Refit,
) -> Result<(f64, f64)> {
    let nw = earlier.len();
    let (mut total, mut earlier_gain) = (0.0, 0.0);
    // Each block's point (`None`: the earlier model), then the windows to fit again.
    let mut chosen: Vec<(usize, usize, Option<usize>)> = Vec::new();
    for (lo, hi) in cv_blocks(nw) {
        let outside = |c: &[f64]| -> f64 {
            c.iter()
                .enumerate()
                .filter(|(w, _)| *w < lo || *w >= hi)
                .map(|(_, v)| v)
                .sum()
        };
        let mut best = (outside(earlier), None);
        for (k, (_, c, h)) in path.iter().enumerate() {
            if c.len() != nw || h.len() != nw {
                continue;
            }
            let o = outside(c);
            if o < best.0 {
                best = (o, Some(k));
            }
        }
        chosen.push((lo, hi, best.1));
    }
    let suspect: Vec<(usize, usize)> = chosen
        .iter()
        .filter_map(|&(lo, hi, k)| k.map(|k| (lo, hi, k)))
        .flat_map(|(lo, hi, k)| {
            let h = &path[k].2;
            (lo..hi)
                .filter(move |&w| h[w] > earlier_history[w] + CV_REFIT_MARGIN)
                .map(move |w| (k, w))
        })
        .collect();
    let refitted = if suspect.is_empty() {
        vec![]
    } else {
        refit(&suspect)?
    };
    for (lo, hi, k) in chosen {
        match k {
            None => total += earlier_history[lo..hi].iter().sum::<f64>(),
            Some(k) => {
                for w in lo..hi {
                    let h = path[k].2[w];
                    total += match suspect.iter().position(|&s| s == (k, w)) {
                        Some(i) => {
                            let (at_point, at_earlier) = refitted[i];
                            earlier_gain += (at_earlier - earlier_history[w]).min(0.0);
                            h.min(at_point)
                        }
                        None => h,
                    };
                }
            }
        }
    }
    Ok((total, earlier_gain))
}

/// Evaluations a [`Neighbours`] or [`LmPoints`] keeps besides its first (each holds every
/// window's fit), and at most [`MEMO_FLOATS`] numbers' worth of them (a long log keeps
/// fewer, at least one).
const NEIGHBOURS_KEPT: usize = 40;

/// How many evaluations like `e` a [`Neighbours`] or [`LmPoints`] keeps besides its first.
fn neighbours_kept(e: &Evaluation) -> usize {
    (MEMO_FLOATS / e.size().max(1)).clamp(1, NEIGHBOURS_KEPT)
}

/// The points a one-parameter search (scan, line search) has evaluated, with their
/// evaluations: each new point's windows are warm-started from the nearest of them. The
/// windows' optimum moves with the parameter, and a cost with several minima (a band's
/// captures, dry friction's sticking) keeps to the basin of its neighbour, so the frozen
/// Gauss-Newton steps of the window fits converge where a warm start from the search's
/// first point, far off once the bracket has shrunk, needed the full solver.
struct Neighbours {
    pts: Vec<(f64, Evaluation)>,
    kept: usize,
}

impl Neighbours {
    /// Starting from the point `x` evaluated as `e`.
    fn new(x: f64, e: &Evaluation) -> Self {
        Neighbours {
            pts: vec![(x, e.clone())],
            kept: neighbours_kept(e),
        }
    }

    /// The window fits of the evaluated point nearest `x` (the earliest on ties).
    fn nearest(&self, x: f64) -> &[WindowFit] {
        let mut best = &self.pts[0];
        for p in &self.pts[1..] {
            if (p.0 - x).abs() < (best.0 - x).abs() {
                best = p;
            }
        }
        &best.1.inner
    }

    /// Add a point; beyond the number kept, the oldest after the first is dropped.
    fn push(&mut self, x: f64, e: Evaluation) {
        if self.pts.len() > self.kept {
            self.pts.remove(1);
        }
        self.pts.push((x, e));
    }

    /// The evaluation at `x`, if it was evaluated and is kept (the earliest there).
    fn take(&mut self, x: f64) -> Option<Evaluation> {
        let k = self.pts.iter().position(|p| p.0 == x)?;
        Some(self.pts.swap_remove(k).1)
    }
}

/// The start and trial points of an LM solve of [`Search::fit`]: for each, the evaluation
/// whose window fits it was warm-started from, and its own evaluation.
struct LmPoints {
    pts: Vec<(Vec<f64>, Arc<Evaluation>, Arc<Evaluation>)>,
    kept: usize,
}

impl LmPoints {
    /// Starting at `p0`, evaluated as `e0` (its own windows are its warm start).
    fn new(p0: &[f64], e0: &Evaluation) -> Self {
        let e = Arc::new(e0.clone());
        LmPoints {
            pts: vec![(p0.to_vec(), e.clone(), e)],
            kept: neighbours_kept(e0),
        }
    }

    /// The evaluation whose window fits a point of `role` is warm-started from: for a
    /// trial, the point it steps from; for a difference point, the one its base was
    /// warm-started from; for the start (or a point no longer kept), the start.
    fn warm(&self, role: Point) -> Arc<Evaluation> {
        let find = |x: &[f64]| self.pts.iter().rev().find(|p| p.0 == x);
        let start = &self.pts[0];
        match role {
            Point::Start => start.2.clone(),
            Point::Trial { from } => find(from).map_or_else(|| start.2.clone(), |p| p.2.clone()),
            Point::Difference { base } => {
                find(base).map_or_else(|| start.2.clone(), |p| p.1.clone())
            }
        }
    }

    /// Add a point; beyond the number kept, the oldest after the start is dropped.
    fn push(&mut self, x: &[f64], warm: Arc<Evaluation>, e: Evaluation) {
        if self.pts.len() > self.kept {
            self.pts.remove(1);
        }
        self.pts.push((x.to_vec(), warm, Arc::new(e)));
    }

    /// The evaluation at `x` (the latest there), if it is kept.
    fn take(self, x: &[f64]) -> Option<Evaluation> {
        let k = self.pts.iter().rposition(|p| p.0 == x)?;
        let e = self.pts.into_iter().nth(k)?.2;
        Some(Arc::try_unwrap(e).unwrap_or_else(|e| (*e).clone()))
    }
}

impl Search<'_, '_> {
    /// A step of the search named by its added effects: `+ viscous_ball + input_delay`.
    fn step_label(&self, members: &[(usize, Vec<f64>)]) -> String {
        members
            .iter()
            .filter(|(c, _)| !self.cands[*c].is_plant())
            .map(|(c, _)| format!("+ {}", self.cands[*c].name()))
            .collect::<Vec<_>>()
            .join(" ")
    }

    fn specs(&self, members: &[(usize, Vec<f64>)]) -> Vec<EffectSpec> {
        members
            .iter()
            .filter_map(|(c, p)| self.cands[*c].spec(p))
            .collect()
    }

    /// The plant with the uncertain parameters of `members` set.
    fn plant(&self, members: &[(usize, Vec<f64>)]) -> Result<PlantSpec> {
        let mut plant = self.ev.plant_spec.clone();
        for (c, p) in members.iter().filter(|(c, _)| self.cands[*c].is_plant()) {
            plant = with_plant_params(&plant, &self.cands[*c], p)?;
        }
        Ok(plant)
    }

    fn evaluate(
        &self,
        members: &[(usize, Vec<f64>)],
        warm: Option<&[WindowFit]>,
    ) -> Result<Evaluation> {
        let e = self
            .ev
            .evaluate_with(&self.plant(members)?, &self.specs(members), warm)?;
        self.record(members, &e);
        Ok(e)
    }

    /// Start keeping the path of the next fit, for its blocked cross-validation.
    fn start_path(&self) {
        *self.path.borrow_mut() = Some(Vec::new());
    }

    /// The path kept since [`Search::start_path`], ending with the fit's final point when
    /// it succeeded.
    fn take_path(&self, fitted: &Result<FittedSet>) -> FitPath {
        let mut path = self.path.borrow_mut().take().unwrap_or_default();
        if let Ok(fs) = fitted {
            path.push((
                self.path_model(&fs.members),
                window_costs(&fs.eval),
                history_costs(&fs.eval),
            ));
        }
        path
    }

    /// The blocked cross-validated cost of a candidate's fit `path` minus the earlier
    /// model's (`earlier`, [`cv_delta_of`]), the suspect held-out windows fitted again at
    /// their points' models and at the earlier model's (in parallel; each fit is the same
    /// whatever the thread).
    fn cv_delta(&self, path: &FitPath, earlier: &FittedSet) -> Result<f64> {
        let refit = |pairs: &[(usize, usize)]| -> Result<Vec<(f64, f64)>> {
            let before = self.ev.window_model(
                &self.plant(&earlier.members)?,
                &self.specs(&earlier.members),
            )?;
            let mut models: BTreeMap<usize, WindowModel> = BTreeMap::new();
            for &(k, _) in pairs {
                if let (std::collections::btree_map::Entry::Vacant(v), Some((plant, specs))) =
                    (models.entry(k), &path[k].0)
                {
                    v.insert(self.ev.window_model(plant, specs)?);
                }
            }
            use rayon::prelude::*;
            Ok(pairs
                .par_iter()
                .map(|&(k, w)| {
                    // Each model from the window's cold start and from the other's fit (a
                    // point without its model keeps its cost).
                    let Some(wm) = models.get(&k) else {
                        return (f64::INFINITY, f64::INFINITY);
                    };
                    let (at_point, fit) =
                        wm.history_refit(wm.starts[w], Some(&earlier.eval.inner[w]));
                    let (at_earlier, _) = before.history_refit(before.starts[w], Some(&fit));
                    (at_point, at_earlier)
                })
                .collect())
        };
        cv_delta_of(path, &earlier.eval, &refit)
    }

    /// The model of `members` as a path keeps it.
    fn path_model(&self, members: &[(usize, Vec<f64>)]) -> Option<PathModel> {
        Some((self.plant(members).ok()?, self.specs(members)))
    }

    /// Add an evaluation of `members` to the candidate's path, while it is kept.
    fn record(&self, members: &[(usize, Vec<f64>)], e: &Evaluation) {
        if let Some(path) = self.path.borrow_mut().as_mut() {
            if !members.is_empty() {
                path.push((self.path_model(members), window_costs(e), history_costs(e)));
            }
        }
    }

    /// [`Search::evaluate`], given up (`None`) once the windows fitted so far prove that
    /// it is worse than `than` (an evaluation on the path) wherever it could be chosen: in
    /// its cost, and, while the path is kept, in its cost outside every cross-validation
    /// block (the held-out choice takes the path's least there, see [`blocked_cv`]). What
    /// is given up would never have been chosen, so results are the same to the bit.
    fn evaluate_unless_worse(
        &self,
        members: &[(usize, Vec<f64>)],
        warm: Option<&[WindowFit]>,
        than: &Evaluation,
    ) -> Result<Option<Evaluation>> {
        // Window costs sum in another order than an evaluation's cost: a margin far above
        // the rounding of 10^4 terms.
        const MARGIN: f64 = 1.0 + 1e-9;
        let bar = window_costs(than);
        let blocks: Vec<(usize, usize, f64)> = if self.path.borrow().is_some() {
            cv_blocks(bar.len())
                .map(|(lo, hi)| {
                    let out: f64 = bar[..lo].iter().chain(&bar[hi..]).sum();
                    (lo, hi, out)
                })
                .collect()
        } else {
            vec![]
        };
        let hopeless = |c: &[Option<f64>]| {
            let known = |r: std::ops::Range<usize>| -> f64 { c[r].iter().flatten().sum() };
            known(0..c.len()) > than.rss * MARGIN
                && blocks
                    .iter()
                    .all(|&(lo, hi, out)| known(0..lo) + known(hi..c.len()) > out * MARGIN)
        };
        let e = self.ev.evaluate_unless(
            &self.plant(members)?,
            &self.specs(members),
            warm,
            &hopeless,
        )?;
        if let Some(e) = &e {
            self.record(members, e);
        }
        Ok(e)
    }

    /// Parameter `j` of member `i` over the points `pts`, the others held; the best point is
    /// kept if it improves on `e0`. Each point's windows are warm-started from the nearest
    /// point evaluated before it ([`Neighbours`]), and fitted at the tolerance of a comparison
    /// ([`WindowTol::Loose`]). Returns every point's cost.
    fn scan(
        &self,
        members: &mut [(usize, Vec<f64>)],
        e0: &mut Evaluation,
        i: usize,
        j: usize,
        pts: &[f64],
    ) -> Result<Vec<(f64, f64)>> {
        let mut near = Neighbours::new(members[i].1[j], e0);
        let mut best_x = members[i].1[j];
        let mut costs = Vec::with_capacity(pts.len());
        for &x in pts {
            members[i].1[j] = x;
            let e = self.ev.with_tol(WindowTol::Loose, || {
                self.evaluate(members, Some(near.nearest(x)))
            })?;
            costs.push((x, e.rss));
            if e.rss < e0.rss {
                *e0 = e.clone();
                best_x = x;
            }
            near.push(x, e);
        }
        members[i].1[j] = best_x;
        Ok(costs)
    }

    /// Brent's search ([`brent`]: golden-section steps, parabolic where the cost allows) on
    /// parameter `j` of member `i` over `[a, b]` (within its bounds), the others held, to a
    /// bracket of about 0.3 % of `[a, b]` (what 12 golden-section steps reach) and at most
    /// 14 evaluations (what they take); the result is kept if it improves on `e0`.
    /// Its windows are fitted at the tolerance of a comparison ([`WindowTol::Loose`]).
    fn line_search(
        &self,
        members: &mut [(usize, Vec<f64>)],
        e0: &mut Evaluation,
        i: usize,
        j: usize,
        a: f64,
        b: f64,
    ) -> Result<()> {
        let ps = &self.cands[members[i].0].params[j];
        let (a, b) = (a.max(ps.lo), b.min(ps.hi));
        if !(b > a) {
            return Ok(());
        }
        let v = members[i].1[j];
        let mut near = Neighbours::new(v, e0);
        let mut failed = None;
        let (xb, _) = brent(
            |x| {
                members[i].1[j] = x;
                let got = self.ev.with_tol(WindowTol::Loose, || {
                    self.evaluate(members, Some(near.nearest(x)))
                });
                match got {
                    Ok(e) => {
                        let rss = e.rss;
                        near.push(x, e);
                        rss
                    }
                    Err(err) => {
                        failed = Some(err);
                        f64::INFINITY
                    }
                }
            },
            a,
            b,
            LINE_SEARCH_TOL * (b - a),
            LINE_SEARCH_EVALS,
        );
        if let Some(err) = failed {
            return Err(err);
        }
        match near.take(xb) {
            Some(e) if e.rss < e0.rss => {
                members[i].1[j] = xb;
                *e0 = e;
            }
            _ => members[i].1[j] = v,
        }
        Ok(())
    }

    /// `eval` with every window replaced by its cold-start fit where that is better.
    fn polish(&self, members: &[(usize, Vec<f64>)], eval: Evaluation) -> Result<Evaluation> {
        let cold = self.evaluate(members, None)?;
        Ok(best_of_windows(eval.inner, cold.inner))
    }

    /// `eval` of `members` improved window by window from the window fits `warm` (of a
    /// model with one more effect); `None` when that improves nothing or the windows have
    /// other parameters.
    fn refine(
        &self,
        members: &[(usize, Vec<f64>)],
        eval: &Evaluation,
        warm: &[WindowFit],
    ) -> Result<Option<Evaluation>> {
        if warm.len() != eval.inner.len()
            || warm
                .iter()
                .zip(&eval.inner)
                .any(|(a, b)| a.p.len() != b.p.len())
        {
            return Ok(None);
        }
        let e = self.evaluate(members, Some(warm))?;
        let merged = best_of_windows(eval.inner.clone(), e.inner);
        Ok((merged.rss < eval.rss).then_some(merged))
    }

    /// The 95 % intervals of the last member of `fs` (candidate `ci`), unclipped, and
    /// whether one of them excludes its parameter's neutral value.
    /// With member `i` of `current` replaced by the last member of `fs` (the rest refitted
    /// jointly), the earlier effects' parameters that moved beyond their 95 % intervals in
    /// `current`, described ("backlash_deadzone a1 moved from 0.00114 to 0.00298 (+- 0.0002)"),
    /// or `None` if none did. Plant parameters and parameters without a finite interval are
    /// not counted.
    fn earlier_moved(&self, current: &FittedSet, i: usize, fs: &FittedSet) -> Option<String> {
        let mut out = Vec::new();
        let mut offset = 0;
        for (j, (ci, p)) in current.members.iter().enumerate() {
            let cand = &self.cands[*ci];
            if j != i && !cand.is_plant() {
                let q = &fs.members[if j < i { j } else { j - 1 }].1;
                for (k, ps) in cand.params.iter().enumerate() {
                    let hw = current
                        .half_width
                        .get(offset + k)
                        .copied()
                        .unwrap_or(f64::NAN);
                    if hw.is_finite() && hw > 0.0 && (q[k] - p[k]).abs() > hw {
                        out.push(format!(
                            "{} {} moved from {:.5} to {:.5} (+- {:.2e})",
                            cand.name(),
                            ps.name,
                            p[k],
                            q[k],
                            hw
                        ));
                    }
                }
            }
            offset += p.len();
        }
        (!out.is_empty()).then(|| out.join(", "))
    }

    fn last_interval(&self, ci: usize, fs: &FittedSet) -> (Intervals, bool) {
        let cand = &self.cands[ci];
        let offset: usize = fs.members[..fs.members.len() - 1]
            .iter()
            .map(|(_, p)| p.len())
            .sum();
        let p = &fs.members.last().expect("member").1;
        let mut out = Intervals::new();
        let mut excludes = false;
        // Terms beyond the catalogue: every coefficient's interval must exclude 0 (each is
        // an effect of its own); the wavelength has no neutral value.
        let terms = cand.kind == CandidateKind::Effect(EffectKind::ForceTerms);
        let mut all_exclude = true;
        // A parameter the data carry no local information on at the fit (NaN: its
        // derivative, the windows' initial states projected out, is zero) is judged by its
        // profile: unless its neutral value raises the cost beyond the 95 % point, it leaves
        // the effect undetermined. A band whose deadzone edge no capture reaches is no band
        // fitted to the data but a stand-in, and it is not added; a deadzone the beam rests
        // in, whose cost is flat between the resting angles, is excluded from 0 by them.
        let mut undetermined = false;
        for (j, ps) in cand.params.iter().enumerate() {
            let hw = fs.half_width.get(offset + j).copied().unwrap_or(f64::NAN);
            // Within the measurements' resolution of the neutral value, no interval
            // excludes it (a band narrower than one count of its beam angle), and a
            // deadzone edge there, without local information, leaves the band's form
            // undetermined whatever its profile: the play is the band the log shows.
            let unresolved = ps.unresolved(p[j]);
            if hw.is_nan() {
                // No local information: its profile decides (see `FittedSet::neutral_lr`).
                let lr = fs.neutral_lr.get(offset + j).copied().unwrap_or(f64::NAN);
                out.insert(ps.name.into(), None);
                if lr > CHI2_1_95 && !unresolved {
                    excludes = true;
                } else {
                    undetermined = true;
                    all_exclude = false;
                }
                continue;
            }
            if hw.is_finite() {
                out.insert(ps.name.into(), Some([p[j] - hw, p[j] + hw]));
                let ex = ps.excludes_neutral(p[j], hw);
                excludes |= ex;
                if ps.name != "wavelength" {
                    all_exclude &= ex;
                }
            } else {
                out.insert(ps.name.into(), None);
                if ps.name != "wavelength" {
                    all_exclude = false;
                }
            }
        }
        if terms {
            excludes = all_exclude;
        }
        (out, excludes && !undetermined)
    }

    /// 95 % half-widths of the parameters `free` of `members`, fitted to `eval`: the
    /// covariance `s^2 (Jp^T Jp)^-1` of the parameters with every window's initial state
    /// projected out (variable projection, [`predict::projected_information`]), at the
    /// final windows. It does not depend on how the optimiser got there: the Jacobian of
    /// the optimiser's last step, taken with the windows re-fitted from its own path, gave
    /// DaISy's position-sensor offset (a shift of every window's start with `beam_angle`,
    /// so not identified) an interval 4.6 mm wide. Infinite where the data hold no
    /// information on a combination a parameter is part of; NaN where they hold none on the
    /// parameter itself.
    fn intervals(
        &self,
        members: &[(usize, Vec<f64>)],
        free: &[(usize, usize)],
        eval: &Evaluation,
    ) -> Result<Vec<f64>> {
        let wm = self
            .ev
            .window_model(&self.plant(members)?, &self.specs(members))?;
        if eval.inner.len() != wm.starts.len() || free.is_empty() {
            return Ok(vec![f64::NAN; free.len()]);
        }
        let mut perturbed = Vec::with_capacity(free.len());
        for &(i, j) in free {
            let ps = &self.cands[members[i].0].params[j];
            let v = members[i].1[j];
            // The outer solver's relative step, inward at the upper bound.
            let mut h = 1e-4 * v.abs().max(ps.scale);
            if v + h > ps.hi {
                h = -h;
            }
            let mut m = members.to_vec();
            m[i].1[j] = v + h;
            perturbed.push((h, self.ev.window_model(&self.plant(&m)?, &self.specs(&m))?));
        }
        let n = free.len();
        let info = wm
            .map_windows(|w, k0| {
                predict::projected_information(&wm, k0, &eval.inner[w], &perturbed)
            })
            .into_iter()
            .fold(DMatrix::<f64>::zeros(n, n), |a, b| a + b);
        let dof = (self.n_resid as f64 - (n + self.n_inner(members)?) as f64).max(1.0);
        Ok(half_widths(&info, eval.rss / dof))
    }

    fn n_inner(&self, members: &[(usize, Vec<f64>)]) -> Result<usize> {
        self.ev
            .n_inner_total_with(&self.plant(members)?, &self.specs(members))
    }

    fn score(&self, members: &[(usize, Vec<f64>)], eval: &Evaluation) -> Result<f64> {
        let k_global: usize = members.iter().map(|(_, p)| p.len()).sum();
        let k_inner = self.n_inner(members)?;
        Ok(bic(eval.rss, self.n_resid, k_global + k_inner))
    }

    /// `fs` refitted jointly, every member from its values (the same effort for every side of
    /// a comparison).
    fn refit_jointly(&self, fs: &FittedSet) -> Result<FittedSet> {
        self.fit(fs.members.clone(), &fs.eval.inner, true, Start::Values)
    }

    /// [`Search::refit_jointly`] again from its result while a refit lowers BIC by more
    /// than `min_gain`, at most [`LOOKAHEAD_REFITS`] refits in all; the best fit is kept.
    /// One joint refit moves an earlier effect's parameter by at most a quarter of its
    /// value (its line search), so two models compared one step ahead are each refitted
    /// until they stop gaining: otherwise the comparison tells which started nearer its
    /// optimum (dry ball friction fitted at 0.034 alone on a sagging track, 0.020 beside the
    /// slope).
    fn refit_until_converged(&self, fs: &FittedSet, min_gain: f64) -> Result<FittedSet> {
        let mut best = self.refit_jointly(fs)?;
        let mut gain = fs.bic - best.bic;
        if best.bic > fs.bic {
            best = fs.clone();
        }
        for _ in 1..LOOKAHEAD_REFITS {
            if gain <= min_gain {
                break;
            }
            let next = self.refit_jointly(&best)?;
            gain = best.bic - next.bic;
            if next.bic < best.bic {
                best = next;
            }
        }
        Ok(best)
    }

    /// Fit the parameters of the last member and then, when `joint`, all members jointly.
    /// With [`Start::Grid`] the last member starts from the best point of its grid; with
    /// [`Start::Values`] (a joint refit of members fitted before) from its values.
    fn fit(
        &self,
        mut members: Vec<(usize, Vec<f64>)>,
        warm: &[WindowFit],
        joint: bool,
        start: Start,
    ) -> Result<FittedSet> {
        let last = members.len() - 1;
        let cand = &self.cands[members[last].0];
        // Grid start over the new member's parameters (the product grid), or its values.
        let mut grid: Vec<Vec<f64>> = vec![vec![]];
        match start {
            Start::Grid => {
                for p in &cand.params {
                    grid = grid
                        .iter()
                        .flat_map(|g| {
                            p.grid.iter().map(move |v| {
                                let mut h = g.clone();
                                h.push(*v);
                                h
                            })
                        })
                        .collect();
                }
            }
            Start::Values | Start::BandInPlace => grid = vec![members[last].1.clone()],
        }
        let mut best: Option<(f64, Vec<f64>, Evaluation)> = None;
        for g in grid {
            members[last].1 = g.clone();
            // After the first point, a point is given up once it cannot be the best.
            let e = self.ev.with_tol(WindowTol::Loose, || match &best {
                None => self.evaluate(&members, Some(warm)).map(Some),
                Some((_, _, b)) => self.evaluate_unless_worse(&members, Some(warm), b),
            })?;
            if let Some(e) = e {
                if best.as_ref().is_none_or(|b| e.rss < b.0) {
                    best = Some((e.rss, g, e));
                }
            }
        }
        let (_, g0, mut e0) = best.expect("non-empty grid");
        members[last].1 = g0.clone();
        // Line searches between the grid neighbours of each new parameter in turn, the
        // others held (Brent's: robust for the non-smooth costs of bands, delays and dry
        // friction, and fewer evaluations where the cost is smooth),
        // then LM below. Two passes when there are several parameters, the second on
        // brackets half as wide.
        let passes = if cand.params.len() == 1 { 1 } else { 2 };
        for pass in 0..passes {
            for (j, ps) in cand.params.iter().enumerate() {
                let mut pts = &ps.grid;
                let mut coarse = Vec::new();
                if pass == 0 && !ps.scan.is_empty() {
                    coarse = self.scan(&mut members, &mut e0, last, j, &ps.scan)?;
                    pts = &ps.scan;
                }
                let v = members[last].1[j];
                let below = pts
                    .iter()
                    .copied()
                    .filter(|g| *g < v)
                    .fold(f64::NAN, f64::max);
                let above = pts
                    .iter()
                    .copied()
                    .filter(|g| *g > v)
                    .fold(f64::NAN, f64::min);
                let spread = if above.is_finite() && below.is_finite() {
                    above - below
                } else if above.is_finite() {
                    above - v
                } else if below.is_finite() {
                    v - below
                } else {
                    ps.scale
                };
                let mut a = if below.is_finite() { below } else { v - spread };
                let mut b = if above.is_finite() { above } else { v + spread };
                if pass > 0 {
                    a = v - 0.5 * (v - a);
                    b = v + 0.5 * (b - v);
                }
                if pass == 0 && !coarse.is_empty() && start == Start::BandInPlace {
                    let fine = fine_scan_points(&coarse, e0.rss, self.n_resid, ps, (a, b));
                    self.scan(&mut members, &mut e0, last, j, &fine)?;
                } else {
                    self.line_search(&mut members, &mut e0, last, j, a, b)?;
                }
            }
        }
        // Joint: the earlier effects' parameters too, within 25 % of their values (after a
        // scan where the parameter has one), since LM cannot move the non-smooth ones.
        if joint {
            for i in 0..last {
                let c = &self.cands[members[i].0];
                if c.is_plant() {
                    continue;
                }
                for (j, ps) in c.params.iter().enumerate() {
                    if !ps.scan.is_empty() {
                        self.scan(&mut members, &mut e0, i, j, &ps.scan)?;
                    }
                    let v = members[i].1[j];
                    let w = 0.25 * (v - ps.neutral).abs() + 0.1 * ps.scale;
                    self.line_search(&mut members, &mut e0, i, j, v - w, v + w)?;
                }
            }
        }
        // LM over the free parameters (the new member's, or all of them when joint).
        let free: Vec<(usize, usize)> = members
            .iter()
            .enumerate()
            .filter(|(i, (c, _))| joint || *i == last || self.cands[*c].is_plant())
            .flat_map(|(i, (_, p))| (0..p.len()).map(move |j| (i, j)))
            .collect();
        let spec_of = |i: usize, j: usize| &self.cands[members[i].0].params[j];
        let lo: Vec<f64> = free.iter().map(|&(i, j)| spec_of(i, j).lo).collect();
        let hi: Vec<f64> = free.iter().map(|&(i, j)| spec_of(i, j).hi).collect();
        let scale: Vec<f64> = free.iter().map(|&(i, j)| spec_of(i, j).scale).collect();
        let p0: Vec<f64> = free.iter().map(|&(i, j)| members[i].1[j]).collect();
        // A trial step's windows are warm-started from the converged windows of the point
        // it steps from; a Jacobian's difference points from the windows its base was
        // warm-started from, so that each difference is taken between two window solves
        // from one start and their convergence errors cancel. (From its base's converged
        // windows, a point a finite-difference step away can stop before the initial
        // states follow the parameter: the difference is then the derivative with the
        // initial states held, and LM stops short.)
        let points = std::cell::RefCell::new(LmPoints::new(&p0, &e0));
        let err_cell = std::cell::RefCell::new(None);
        // The optimiser's current point and its evaluation.
        let held: std::cell::RefCell<Option<(Vec<f64>, Arc<Evaluation>)>> =
            std::cell::RefCell::new(None);
        let base_members = members.clone();
        let eval_at = |q: &[f64], role: Point| -> Vec<f64> {
            let mut m = base_members.clone();
            for (k, &(i, j)) in free.iter().enumerate() {
                m[i].1[j] = q[k];
            }
            let warm = points.borrow().warm(role);
            // A trial step is taken only if it costs less than the point it steps from (the
            // optimiser's current point, `held`, followed here by the optimiser's own rule):
            // it is given up, with an infinite cost, once its windows prove that it cannot,
            // nor (while the path is kept) be chosen there. It is rejected either way.
            let bar = match (role, &*held.borrow()) {
                (Point::Trial { from }, Some((x, e))) if bits_equal(x, from) => Some(e.clone()),
                _ => None,
            };
            let got = match &bar {
                Some(b) => self.evaluate_unless_worse(&m, Some(&warm.inner), b),
                None => self.evaluate(&m, Some(&warm.inner)).map(Some),
            };
            match got {
                Ok(Some(e)) => {
                    let r = e.r.clone();
                    let taken = match role {
                        Point::Start => true,
                        // The optimiser's test: finite and below the current cost.
                        Point::Trial { .. } => {
                            let c = held.borrow().as_ref().map_or(f64::INFINITY, |h| h.1.rss);
                            e.rss.is_finite() && e.rss < c
                        }
                        Point::Difference { .. } => false,
                    };
                    if taken {
                        *held.borrow_mut() = Some((q.to_vec(), Arc::new(e.clone())));
                    }
                    if !matches!(role, Point::Difference { .. }) {
                        points.borrow_mut().push(q, warm, e);
                    }
                    r
                }
                Ok(None) => vec![f64::INFINITY; self.n_resid],
                Err(err) => {
                    *err_cell.borrow_mut() = Some(err);
                    vec![1e3; self.n_resid]
                }
            }
        };
        let res = levenberg_marquardt_points(
            eval_at,
            &p0,
            &lo,
            &hi,
            &scale,
            LmOptions {
                max_iter: 10,
                ftol: 1e-7,
                xtol: 1e-6,
                fd_rel: 1e-4,
                // The intervals come from the final windows (`intervals`), not from it.
                final_jacobian: false,
            },
        );
        if let Some(err) = err_cell.into_inner() {
            return Err(err);
        }
        for (k, &(i, j)) in free.iter().enumerate() {
            members[i].1[j] = res.p[k];
        }
        // LM's optimum is its start or one of its trials.
        let eval = match points.into_inner().take(&res.p) {
            Some(e) => e,
            None => self.evaluate(&members, Some(&e0.inner))?,
        };
        let (eval, members) = if eval.rss <= e0.rss {
            (eval, members)
        } else {
            let mut m = members;
            for (k, &(i, j)) in free.iter().enumerate() {
                m[i].1[j] = p0[k];
            }
            (e0, m)
        };
        // The windows' initial states were warm-started along the optimiser's path; with a
        // band the window cost has several minima (captured or not) and a warm start can
        // hold a worse one. The score is the minimum over initial states, so the windows are
        // fitted again from their cold start and the better fit of each is kept: models are
        // compared at their best windows, not at their paths'.
        let eval = self.polish(&members, eval)?;
        // 95 % intervals of the free parameters, by variable projection at the final
        // windows (see `intervals`).
        let mut half_width = vec![f64::NAN; members.iter().map(|(_, p)| p.len()).sum()];
        let offsets: Vec<usize> = members
            .iter()
            .scan(0, |acc, (_, p)| {
                let o = *acc;
                *acc += p.len();
                Some(o)
            })
            .collect();
        for (k, hw) in self
            .intervals(&members, &free, &eval)?
            .into_iter()
            .enumerate()
        {
            let (i, jj) = free[k];
            half_width[offsets[i] + jj] = hw;
        }
        let bic = self.score(&members, &eval)?;
        let neutral_lr = vec![f64::NAN; half_width.len()];
        Ok(FittedSet {
            members,
            eval,
            bic,
            half_width,
            neutral_lr,
        })
    }

    /// `fs` with [`FittedSet::neutral_lr`] filled in: each parameter of the last member
    /// with no local information, set alone to its neutral value (the rest held) and
    /// evaluated from the fit's windows and from their cold starts.
    fn with_neutral_profile(&self, mut fs: FittedSet) -> Result<FittedSet> {
        let last = fs.members.len() - 1;
        let cand = &self.cands[fs.members[last].0];
        let offset: usize = fs.members[..last].iter().map(|(_, p)| p.len()).sum();
        let k_global: usize = fs.members.iter().map(|(_, p)| p.len()).sum();
        let dof = (self.n_resid as f64 - (k_global + self.n_inner(&fs.members)?) as f64).max(1.0);
        for (j, ps) in cand.params.iter().enumerate() {
            let k = offset + j;
            if !fs.half_width.get(k).is_some_and(|h| h.is_nan())
                || fs.members[last].1[j] == ps.neutral
            {
                continue;
            }
            let mut m = fs.members.clone();
            m[last].1[j] = ps.neutral;
            let e = match self.evaluate(&m, Some(&fs.eval.inner)) {
                Ok(e) => self.polish(&m, e)?,
                Err(Error::Scenario(_)) => continue,
                Err(e) => return Err(e),
            };
            fs.neutral_lr[k] = (e.rss - fs.eval.rss) / (fs.eval.rss / dof);
        }
        Ok(fs)
    }
}

/// Points of the fine scan that follows a coarse scan (points and costs `coarse`, the best
/// cost `best`) of a parameter whose cost is a staircase: a deadzone edge, flat between
/// the angles the beam rests at, with narrow steps. Brent's method, which assumes one
/// minimum, settles on whichever step its golden-section points land on. The coarse points
/// the profile cannot tell from the best at 95 % (within 3.84 residual variances) make a
/// plateau, and a narrower step down lies at its ends (on a log with a deadzone of
/// 0.005 rad, the cost was flat within 3 from 0.00495 to 0.0075 and 28 lower on
/// [0.0048, 0.00495), between two coarse points): half of
/// [`LINE_SEARCH_EVALS`] points are spread inside the coarse interval below the plateau
/// and half inside the one above it (`around`, the best point's neighbours, where the
/// plateau is one point), as many evaluations as the line search they replace.
fn fine_scan_points(
    coarse: &[(f64, f64)],
    best: f64,
    n_resid: usize,
    ps: &ParamSpec,
    around: (f64, f64),
) -> Vec<f64> {
    let tol = CHI2_1_95 * best / n_resid.max(1) as f64;
    let plateau: Vec<f64> = coarse
        .iter()
        .filter(|(_, c)| *c <= best + tol)
        .map(|(x, _)| *x)
        .collect();
    let (Some(lo), Some(hi)) = (
        plateau.iter().copied().reduce(f64::min),
        plateau.iter().copied().reduce(f64::max),
    ) else {
        return vec![];
    };
    // Beyond the coarse points: half the best point's bracket.
    let reach = 0.5 * (around.1 - around.0).abs();
    let below = coarse
        .iter()
        .map(|(x, _)| *x)
        .filter(|x| *x < lo)
        .reduce(f64::max)
        .unwrap_or(lo - reach);
    let above = coarse
        .iter()
        .map(|(x, _)| *x)
        .filter(|x| *x > hi)
        .reduce(f64::min)
        .unwrap_or(hi + reach);
    let half = (LINE_SEARCH_EVALS / 2) as usize;
    let inside =
        |a: f64, b: f64| (1..=half).map(move |k| a + (b - a) * k as f64 / (half + 1) as f64);
    inside(below, lo)
        .chain(inside(hi, above))
        .filter(|x| *x >= ps.lo && *x <= ps.hi)
        .collect()
}

/// 95 % half-widths `1.96 sqrt(s2 (A^-1)_kk)` from the information `A`: through the
/// eigen-decomposition of `A` scaled to unit diagonal, so that a parameter in a direction
/// the data do not see (an eigenvalue below 1e-12 of the largest) gets an infinite
/// half-width instead of a number from rounding. NaN for a parameter with no information
/// at all (a zero diagonal: moving it changes no residual).
pub(crate) fn half_widths(info: &DMatrix<f64>, s2: f64) -> Vec<f64> {
    let n = info.nrows();
    let d: Vec<f64> = (0..n).map(|k| info[(k, k)].max(0.0).sqrt()).collect();
    let mut out: Vec<f64> = d
        .iter()
        .map(|&v| if v > 0.0 { f64::INFINITY } else { f64::NAN })
        .collect();
    let idx: Vec<usize> = (0..n).filter(|&k| d[k] > 0.0 && d[k].is_finite()).collect();
    if idx.is_empty() || !s2.is_finite() {
        return out;
    }
    let scaled = DMatrix::from_fn(idx.len(), idx.len(), |a, b| {
        info[(idx[a], idx[b])] / (d[idx[a]] * d[idx[b]])
    });
    let eig = scaled.symmetric_eigen();
    let lmax = eig.eigenvalues.max();
    for (a, &k) in idx.iter().enumerate() {
        let mut var = 0.0;
        for e in 0..idx.len() {
            let (lam, v) = (eig.eigenvalues[e], eig.eigenvectors[(a, e)]);
            if lam > 1e-12 * lmax {
                var += v * v / lam;
            } else if v.abs() > 1e-6 {
                var = f64::INFINITY;
            }
        }
        out[k] = 1.96 * (s2 * var).sqrt() / d[k];
    }
    out
}

/// Correlation of two equally long vectors (0 when either is constant).
fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len()) as f64;
    if n < 2.0 {
        return 0.0;
    }
    let ma = a.iter().sum::<f64>() / n;
    let mb = b.iter().sum::<f64>() / n;
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    if saa <= 0.0 || sbb <= 0.0 {
        0.0
    } else {
        sab / (saa * sbb).sqrt()
    }
}

/// Progress messages of a fit.
pub trait Progress {
    /// One line of progress.
    fn message(&mut self, line: &str);
    /// One line of progress with the count of candidate fits done and the count the search
    /// makes if it stops after the round it is in (the total grows by a round's candidates
    /// each time an effect is added; with a validation log, one evaluation per step is
    /// added at the end). The default passes the line to [`Progress::message`].
    fn step(&mut self, done: usize, total: usize, line: &str) {
        let _ = (done, total);
        self.message(line);
    }
    /// Asked between candidate fits: `true` stops the fit with [`Error::Interrupted`].
    fn cancelled(&mut self) -> bool {
        false
    }
}

impl Progress for () {
    fn message(&mut self, _line: &str) {}
}

impl<F: FnMut(&str)> Progress for F {
    fn message(&mut self, line: &str) {
        self(line)
    }
}

/// A fit's progress with its counts (see [`Progress::step`]).
struct Counted<'p> {
    inner: &'p mut dyn Progress,
    done: usize,
    total: usize,
}

impl Counted<'_> {
    fn say(&mut self, line: &str) {
        self.inner.step(self.done, self.total, line);
    }
}

/// Time series behind a fit report, for plots.
#[derive(Debug, Clone, Default)]
pub struct FitSeries {
    /// Times of the samples inside the windows (s).
    pub t: Vec<f64>,
    /// Index of the window of each sample.
    pub window: Vec<usize>,
    /// The logged input at each sample.
    pub u: Vec<f64>,
    /// Per output: (name, measured, predicted by the declared model, predicted by the fitted model).
    pub outputs: Vec<(String, Vec<f64>, Vec<f64>, Vec<f64>)>,
}

/// A fit: the report (FORMATS.md section 7) and the series behind it.
#[derive(Debug, Clone)]
pub struct FitOutcome {
    /// The report.
    pub report: FitReport,
    /// The series.
    pub series: FitSeries,
}

fn series(ev: &Evaluator, before: &[f64], after: &[f64]) -> FitSeries {
    let data = ev.data;
    let per = data.window_len(ev.horizon_s);
    let starts = data.window_starts(ev.horizon_s);
    let mut out = FitSeries::default();
    for (w, &k0) in starts.iter().enumerate() {
        for i in 0..per {
            out.t.push(data.t[k0 + i]);
            out.window.push(w);
            out.u.push(data.u[k0 + i]);
        }
    }
    for (o, output) in data.outputs.iter().enumerate() {
        let rb = ev.output_residual(before, o);
        let ra = ev.output_residual(after, o);
        let meas: Vec<f64> = starts
            .iter()
            .flat_map(|&k0| output.values[k0..k0 + per].to_vec())
            .collect();
        let pb = meas.iter().zip(&rb).map(|(y, e)| y - e).collect();
        let pa = meas.iter().zip(&ra).map(|(y, e)| y - e).collect();
        out.outputs.push((output.name.clone(), meas, pb, pa));
    }
    out
}

/// Run the whole loop on a measured log and return the fit report (FORMATS.md section 7).
pub fn fit(data: &MeasuredData, opts: SearchOptions, progress: &mut dyn Progress) -> Result<Value> {
    let report = fit_with_series(data, opts, progress)?.report;
    serde_json::to_value(&report).map_err(|e| {
        Error::Data(crate::error::DataError::Invalid {
            file: data.manifest.display().to_string(),
            line: None,
            column: None,
            message: format!("the report could not be written as JSON: {e}"),
        })
    })
}

/// [`fit`], with the time series behind the report.
pub fn fit_with_series(
    data: &MeasuredData,
    opts: SearchOptions,
    progress: &mut dyn Progress,
) -> Result<FitOutcome> {
    fit_validated(data, None, opts, progress)
}

/// [`fit_with_series`], and every step's model (the declared one, then after each added
/// effect, with that step's joint fit) evaluated on `validate`, a second log of the same rig:
/// the report's `validation` section.
pub fn fit_validated(
    data: &MeasuredData,
    validate: Option<&MeasuredData>,
    opts: SearchOptions,
    progress: &mut dyn Progress,
) -> Result<FitOutcome> {
    if let Some(v) = validate {
        check_same_rig(data, v)?;
    }
    let mut progress = Counted {
        inner: progress,
        done: 0,
        total: 0,
    };
    let horizon = data.horizon_s;
    let ev = Evaluator::new(data, horizon);
    let plant = crate::scenario::resolve::resolve_plant(&ev.plant_spec)?;
    let cands = candidates(data, &plant);
    for w in &data.warnings {
        progress.say(&format!("warning: {w}"));
    }
    let mut base = ev.evaluate(&[], None)?;
    let n_resid = base.r.len();
    let mut cands = cands;
    let plant_cand = plant_candidate(data, &ev.plant_spec)?;
    let plant_index = plant_cand.map(|c| {
        cands.push(c);
        cands.len() - 1
    });
    let mut search = Search {
        ev: &ev,
        cands,
        n_resid,
        path: std::cell::RefCell::new(None),
    };
    let mut base_bic = search.score(&[], &base)?;
    let before = ev.metrics(&base.r);
    progress.say(&format!(
        "declared model: {} windows of {} s, {} residuals; fit {}",
        base.inner.len(),
        horizon,
        n_resid,
        fmt_metrics(&before)
    ));

    // Signatures: how each effect, switched on slightly, changes the prediction at the
    // declared model's initial states (a score test); correlated with the residual.
    let signature_r = |c: &Candidate| -> Result<f64> {
        let rig0 = ev.rig(&[])?;
        let p: Vec<f64> = c
            .params
            .iter()
            .map(|s| {
                let step = 0.05
                    * (s.grid
                        .iter()
                        .fold(0.0f64, |a, v| a.max((v - s.neutral).abs())))
                    .max(s.scale);
                if s.neutral + step <= s.hi {
                    s.neutral + step
                } else {
                    s.neutral - step
                }
            })
            .collect();
        // The uncertain plant parameters are no effect: they have no signature.
        let Some(spec) = c.spec(&p) else {
            return Ok(f64::NAN);
        };
        let rig1 = ev.rig(&[spec])?;
        // Own (cold) beam tracks, outside the search's cache: the signature's small play
        // must not become the warm start of the search's tracks.
        let w0 = WindowModel::new_counted(data, rig0, horizon, &ev.work);
        let w1 = WindowModel::new_counted(data, rig1, horizon, &ev.work);
        let mut sig = Vec::with_capacity(n_resid);
        for (w, &k0) in w0.starts.iter().enumerate() {
            let mut q = base.inner[w].p.clone();
            if w1.n_inner() > q.len() {
                q.push(0.0);
            }
            let a = w0.residuals(k0, &base.inner[w].p);
            let b = w1.residuals(k0, &q);
            sig.extend(a.iter().zip(&b).map(|(x, y)| x - y));
        }
        Ok(correlation(&base.r, &sig))
    };

    // The score test of every candidate against the declared model's residual.
    let mut signatures = Vec::with_capacity(search.cands.len());
    for c in &search.cands {
        signatures.push(signature_r(c).unwrap_or(f64::NAN));
    }
    let mut chosen: Vec<(usize, Vec<f64>)> = Vec::new();
    let mut current = FittedSet {
        members: vec![],
        eval: base.clone(),
        bic: base_bic,
        half_width: vec![],
        neutral_lr: vec![],
    };
    // Uncertain plant parameters: fitted first on the declared model, then along with every
    // candidate; the BIC counts them.
    if let Some(pi) = plant_index {
        let start: Vec<f64> = search.cands[pi].params.iter().map(|p| p.neutral).collect();
        current = search.fit(vec![(pi, start)], &base.inner, true, Start::Grid)?;
        chosen = current.members.clone();
        progress.say(&format!(
            "uncertain plant parameters: {}; fit {}",
            fmt_params(&search.cands[pi], &current.members[0].1),
            fmt_metrics(&ev.metrics(&current.eval.r))
        ));
    }
    let n_plant = usize::from(plant_index.is_some());
    let mut found: Vec<FoundEffect> = Vec::new();
    let mut rejected: Vec<Rejected> = Vec::new();
    let mut tried: Vec<Tried> = Vec::new();
    let mut removed: Vec<Removed> = Vec::new();
    // Kinds the backward step took out: not tried again.
    let mut gone: Vec<usize> = Vec::new();
    // The rivals of each added catalogue effect, by its candidate (the exchange step).
    let mut rivals: BTreeMap<usize, Vec<Rival>> = BTreeMap::new();
    // Every step's model, for the validation log: (label, members).
    let mut steps: Vec<(String, Members)> = vec![("declared".into(), vec![])];
    if plant_index.is_some() {
        steps.push(("uncertain plant parameters".into(), current.members.clone()));
    }
    let resid_tests = |r: &[f64]| -> BTreeMap<String, residual::ResidTests> {
        let u = ev.input_at_windows();
        let per = data.window_len(horizon);
        data.outputs
            .iter()
            .enumerate()
            .map(|(o, out)| {
                let e = ev.output_residual(r, o);
                (out.name.clone(), residual::resid_tests(&e, &u, per, 25))
            })
            .collect()
    };
    // Beyond the catalogue: the latest proposal, the metrics and residual tests of the model
    // the terms were added to, and why the terms were not kept.
    let mut proposal: Option<discover::Proposal> = None;
    let mut terms_added_to: Option<(
        BTreeMap<String, OutputMetric>,
        BTreeMap<String, residual::ResidTests>,
    )> = None;
    let mut terms_reason: Option<String> = None;
    let mut terms_cv: Option<f64> = None;
    // Auto mode: a round with the terms as its only candidate, after a catalogue round that
    // added nothing (the stage runs after the catalogue).
    let mut terms_only_round = false;
    let is_terms = |c: &Candidate| c.kind == CandidateKind::Effect(EffectKind::ForceTerms);
    // A later round's proposal to extend the model's terms, until it is judged; what each
    // such round proposed and whether it was kept.
    let mut pending: Option<discover::Proposal> = None;
    let mut extensions: Vec<String> = Vec::new();
    // A round that extends the terms adds no member: the rounds are bounded on their own.
    let mut rounds = 0usize;
    // Rounds that extended the terms (the round number counts them; `chosen` does not).
    let mut extended = 0usize;
    // The models refitted jointly before the search would have ended (see below), and what
    // each refit that gained changed (for the report's warnings).
    let mut end_refits: Vec<Vec<(usize, Vec<f64>)>> = Vec::new();
    let mut end_notes: Vec<String> = Vec::new();
    loop {
        rounds += 1;
        if chosen.len() >= opts.max_effects + n_plant
            || rounds > 2 * (opts.max_effects + discover::MAX_TERMS) + 2
        {
            break;
        }
        let mut round: Vec<(usize, FittedSet)> = Vec::new();
        let mut paths: BTreeMap<usize, FitPath> = BTreeMap::new();
        // Progress only: the time taken so far gives the estimate of the round's rest.
        let t_round = std::time::Instant::now();
        // The round's candidates: not chosen, not taken out, not the plant pseudo-candidate,
        // not an earlier round's proposal of terms.
        let in_round: Vec<usize> = (0..search.cands.len())
            .filter(|ci| {
                !chosen.iter().any(|(c, _)| c == ci)
                    && !search.cands[*ci].is_plant()
                    && !gone.contains(ci)
                    && !is_terms(&search.cands[*ci])
            })
            .collect();
        let mut in_round = if terms_only_round {
            Vec::new()
        } else {
            in_round
        };
        // Terms proposed in place of an earlier effect: the member taken out, and the model
        // without it (evaluated).
        let mut in_place: BTreeMap<usize, Rc<InPlace>> = BTreeMap::new();
        // The discovery's candidate: the terms beyond the catalogue that explain the current
        // model's residual, fitted and judged beside the catalogue's (one group of terms per
        // round; a model that has terms gets its next group proposed as their extension).
        let model_terms = discover::model_terms(&search, &current.members);
        let has_terms = !model_terms.is_empty();
        let terms_room = discover::n_coefficients(&model_terms) < discover::MAX_TERMS;
        // This round's number (effects added so far, the terms' extensions counted).
        let round_no = chosen.len() + 1 - n_plant + extended;
        let why = match opts.discover {
            _ if !terms_room => None,
            discover::DiscoverMode::Off => None,
            discover::DiscoverMode::On => Some("asked for".to_string()),
            discover::DiscoverMode::Auto if !terms_only_round => None,
            discover::DiscoverMode::Auto => {
                let not_white: Vec<String> = resid_tests(&current.eval.r)
                    .into_iter()
                    .filter(|(_, t)| !t.white)
                    .map(|(k, _)| k)
                    .collect();
                (!not_white.is_empty())
                    .then(|| format!("the residual of {} is not white", not_white.join(", ")))
            }
        };
        if let Some(why) = why {
            if progress.inner.cancelled() {
                return Err(Error::Interrupted);
            }
            progress.say(&format!(
                "  [round {}] beyond the catalogue ({why})",
                round_no
            ));
            let prop = {
                let mut say = |line: &str| progress.say(&format!("  {line}"));
                discover::propose(&search, &current, &why, &mut say)
            };
            let stage_ran = prop.is_ok();
            match prop {
                Ok(mut prop) => {
                    for cand in std::mem::take(&mut prop.candidates) {
                        search.cands.push(cand);
                        signatures.push(f64::NAN);
                        in_round.push(search.cands.len() - 1);
                    }
                    if has_terms {
                        pending = Some(prop);
                    } else {
                        proposal = Some(prop);
                    }
                }
                // A model the engine cannot evaluate with a term switched on (a scenario
                // error) ends the stage, not the fit: the catalogue's answer stands.
                Err(Error::Scenario(e)) => {
                    progress.say(&format!("  beyond the catalogue: skipped ({e})"));
                    terms_reason = Some(format!("the stage could not run: {e}"));
                }
                Err(e) => return Err(e),
            }
            // Terms in place of a stand-in: an effect accepted earlier at a plausible value
            // can have taken up part of what terms describe (a linear sensor gain for a
            // cubic sensor error, found first). Beside it the terms gain little, and the
            // terms the current residual proposes are sized for what it leaves. So for each
            // earlier catalogue effect the model without it is evaluated (the others held),
            // the terms its residual proposes are fitted in its place, and they are judged
            // in the round with the rest; added, they take the effect out.
            if !has_terms && stage_ran {
                for (i, (ce, pe)) in current.members.clone().into_iter().enumerate() {
                    if search.cands[ce].is_plant() || is_terms(&search.cands[ce]) {
                        continue;
                    }
                    if progress.inner.cancelled() {
                        return Err(Error::Interrupted);
                    }
                    let mut reduced = current.members.clone();
                    reduced.remove(i);
                    let (specs, restore) = (search.specs(&reduced), search.specs(&current.members));
                    let proposed = ev.on_tracks_of(&specs, &restore, || {
                        let e = search.evaluate(&reduced, Some(&current.eval.inner))?;
                        let bic = search.score(&reduced, &e)?;
                        let fs = FittedSet {
                            members: reduced.clone(),
                            eval: e,
                            bic,
                            half_width: vec![],
                            neutral_lr: vec![],
                        };
                        let mut quiet = |_: &str| {};
                        let prop = discover::propose(&search, &fs, &why, &mut quiet)?;
                        Ok((fs, prop))
                    });
                    match proposed {
                        Ok((fs, prop)) => {
                            let e_name = search.cands[ce].name();
                            progress.say(&format!(
                                "  without {e_name} {} (delta BIC {:+.1}) the residual proposes {}",
                                fmt_params(&search.cands[ce], &pe),
                                fs.bic - current.bic,
                                if prop.candidates.is_empty() {
                                    "nothing".to_string()
                                } else {
                                    prop.discovery.proposed.join(", ")
                                }
                            ));
                            let base = Rc::new(InPlace {
                                kind: e_name,
                                without: fs,
                            });
                            for cand in prop.candidates {
                                search.cands.push(cand);
                                signatures.push(f64::NAN);
                                in_round.push(search.cands.len() - 1);
                                in_place.insert(search.cands.len() - 1, base.clone());
                            }
                        }
                        Err(Error::Scenario(_)) => {}
                        Err(e) => return Err(e),
                    }
                }
            }
        }
        let n_round = in_round.len();
        progress.total = progress.done + n_round;
        let mut n_done = 0usize;
        for &ci in &in_round {
            if progress.inner.cancelled() {
                return Err(Error::Interrupted);
            }
            let kind = search.cands[ci].name();
            let base = in_place.get(&ci).cloned();
            let (mut members, warm) = match &base {
                Some(b) => (b.without.members.clone(), &b.without.eval.inner),
                None => (current.members.clone(), &current.eval.inner),
            };
            // Terms extending the model's: the extended effect replaces the model's.
            if is_terms(&search.cands[ci]) {
                members.retain(|(c, _)| !is_terms(&search.cands[*c]));
            }
            // In place of an earlier effect, the model is judged on the tracks it implies.
            let restore = search.specs(&current.members);
            let specs = if base.is_some() {
                search.specs(&members)
            } else {
                restore.clone()
            };
            members.push((
                ci,
                search.cands[ci].params.iter().map(|p| p.neutral).collect(),
            ));
            search.start_path();
            let fitted = ev.on_tracks_of(&specs, &restore, || {
                match search.fit(members, warm, false, Start::Grid) {
                    Ok(fs) if is_terms(&search.cands[ci]) => {
                        let mut say = |line: &str| progress.say(&format!("  {line}"));
                        discover::prune(&mut search, ci, fs, warm, opts.min_delta_bic, &mut say)
                    }
                    other => other,
                }
            });
            let kind_label = match &base {
                Some(b) => format!("{kind} (in place of {})", b.kind),
                None => kind.to_string(),
            };
            let path = search.take_path(&fitted);
            match fitted {
                Ok(fs) => {
                    paths.insert(ci, path);
                    n_done += 1;
                    progress.done += 1;
                    let spent = t_round.elapsed().as_secs_f64();
                    let left = spent / n_done as f64 * (n_round - n_done) as f64;
                    progress.say(&format!(
                        "  [round {}, {n_done}/{n_round}, {spent:.0} s, about {left:.0} s left] tried {kind_label:<18} {}  delta BIC {:+.1}",
                        round_no,
                        fmt_params(&search.cands[ci], &fs.members.last().expect("member").1),
                        fs.bic - current.bic
                    ));
                    round.push((ci, fs));
                }
                Err(Error::Scenario(e)) => {
                    progress.done += 1;
                    progress.say(&format!("  skipped {kind}: {e}"));
                }
                Err(e) => return Err(e),
            }
        }
        round.sort_by(|a, b| a.1.bic.total_cmp(&b.1.bic));
        if round.is_empty() {
            break;
        }
        let in_place_of = |ci: usize| in_place.get(&ci).map(|b| b.kind.to_string());
        // The same effort for the earlier model: every candidate's fit ends with cold
        // restarts of its windows; the earlier model is evaluated again from the window fits
        // of the best candidates of the round and keeps, window by window, the better fit.
        // A gain that is only a better optimum of the windows is then no gain.
        for (_, fs) in round.iter().take(REFINE_FROM) {
            if let Some(e) = search.refine(&current.members, &current.eval, &fs.eval.inner)? {
                current.eval = e;
            }
        }
        current.bic = search.score(&current.members, &current.eval)?;
        if current.members.is_empty() {
            base = current.eval.clone();
            base_bic = current.bic;
        }
        // Added: the best candidate by BIC that lowers it by the margin and whose 95 %
        // interval excludes its neutral value (an effect fitted at neutral adds nothing).
        let neutral_ok: Vec<(Intervals, bool)> = round
            .iter()
            .map(|(ci, fs)| search.last_interval(*ci, fs))
            .collect();
        // And whose blocked cross-validated cost is below the earlier model's.
        let cv_delta: Vec<f64> = round
            .iter()
            .map(|(ci, _)| {
                paths
                    .get(ci)
                    .map_or(Ok(f64::NAN), |p| search.cv_delta(p, &current))
            })
            .collect::<Result<_>>()?;
        for (i, (ci, fs)) in round.iter().enumerate().take(5) {
            progress.say(&format!(
                "  best {}: {:<18} delta BIC {:+.1}, cross-validated {:+.1}, 95 % interval {} neutral",
                i + 1,
                search.cands[*ci].name(),
                fs.bic - current.bic,
                cv_delta[i],
                if neutral_ok[i].1 { "excludes" } else { "contains" }
            ));
        }
        let passes_own = |i: usize| {
            round[i].1.bic - current.bic <= -opts.min_delta_bic
                && neutral_ok[i].1
                && cv_delta[i] < 0.0
        };
        let passed_own: Vec<bool> = (0..round.len()).map(passes_own).collect();
        // Terms beyond the catalogue are added only if they beat every catalogue effect that
        // passes by the margin: a named effect of the catalogue, with its own physics, is the
        // better explanation of what both explain.
        let best_catalogue = (0..round.len())
            .filter(|&i| passes_own(i) && !is_terms(&search.cands[round[i].0]))
            .map(|i| round[i].1.bic)
            .fold(f64::INFINITY, f64::min);
        // While the model holds an effect at a value the physical effect cannot have, the
        // search's path is suspect (a rolling inertia of 20 standing in for dry friction, say):
        // terms added then would patch what a later catalogue effect and the backward step
        // put right, so the catalogue goes first and terms are added only in a round where
        // no catalogue effect passes.
        let held_implausible = current.members.iter().any(|(c, p)| {
            let cand = &search.cands[*c];
            !cand.is_plant() && cand.implausible(p).is_some()
        });
        let terms_ok = |i: usize| {
            round[i].1.bic <= best_catalogue - opts.min_delta_bic
                && !(held_implausible && best_catalogue.is_finite())
        };
        let passes =
            |i: usize| passes_own(i) && (!is_terms(&search.cands[round[i].0]) || terms_ok(i));
        if let Some(i) = round
            .iter()
            .position(|(ci, _)| is_terms(&search.cands[*ci]))
        {
            let d = round[i].1.bic - current.bic;
            terms_reason = (!passes(i)).then(|| {
                if d > -opts.min_delta_bic {
                    format!(
                        "the refitted terms change BIC by {d:+.1}; an effect must lower it by {}",
                        opts.min_delta_bic
                    )
                } else if !neutral_ok[i].1 {
                    "the 95 % interval of a term's coefficient contains 0".into()
                } else if cv_delta[i] >= 0.0 {
                    "the refitted terms do not lower the blocked cross-validated cost".into()
                } else if held_implausible && best_catalogue.is_finite() {
                    "the model holds an effect at an implausible value and a catalogue effect still passes: the catalogue goes first".into()
                } else {
                    format!(
                        "a catalogue effect explains the residual within {} of BIC of the terms (delta BIC {:+.1} against {:+.1})",
                        opts.min_delta_bic,
                        d,
                        best_catalogue - current.bic
                    )
                }
            });
        }
        // Among the passing candidates within the confusable margin of the best of them,
        // BIC cannot choose: the one that predicts held-out blocks best is added (the
        // others are reported as confusable with it).
        let pick = (0..round.len()).find(|&i| passes(i)).map(|first| {
            (first..round.len())
                .filter(|&i| {
                    passes(i) && round[i].1.bic - round[first].1.bic < opts.confusable_delta_bic
                })
                .min_by(|&a, &b| cv_delta[a].total_cmp(&cv_delta[b]))
                .unwrap_or(first)
        });
        // A pick at a value its physical effect cannot have (a rolling-inertia ratio of 8 for
        // dry friction beside a bowed track) stands in for something the catalogue lacks.
        // With the search beyond the catalogue on, it is compared one step ahead with the
        // best catalogue effects at plausible values that pass too: each completed by the
        // terms its own residual proposes. A plausible effect whose completion beats the
        // stand-in's by the margin is added instead; its terms come in the next round.
        // With the search beyond the catalogue asked for, a plausible pick is compared so too
        // with its rivals (plausible catalogue effects that pass and explained at least
        // half as much), while the model has no terms: a plausible value does not make an
        // effect the explanation. On a log of dry ball friction on a sagging track, a
        // deadzone band 0.019 rad wide took round 1 (delta BIC -15,186 against -13,031 for the
        // friction) and terms fitted in its place, without the friction, could not win.
        let implausible: Vec<Option<String>> = round
            .iter()
            .map(|(ci, fs)| search.cands[*ci].implausible(&fs.members.last().expect("member").1))
            .collect();
        let mut lookahead_note: Option<String> = None;
        let passed: Vec<bool> = (0..round.len()).map(passes).collect();
        let close_rival = |s: usize, i: usize| {
            let gain_s = round[s].1.bic - current.bic;
            gain_s < 0.0 && round[i].1.bic - current.bic <= RIVAL_SHARE * gain_s
        };
        let pick = match pick {
            Some(s)
                if opts.discover != discover::DiscoverMode::Off
                    && terms_room
                    && !is_terms(&search.cands[round[s].0])
                    && (implausible[s].is_some()
                        || (opts.discover == discover::DiscoverMode::On && !has_terms)) =>
            {
                let mut others: Vec<usize> = (0..round.len())
                    .filter(|&i| {
                        i != s
                            && passes(i)
                            && !is_terms(&search.cands[round[i].0])
                            && !in_place.contains_key(&round[i].0)
                            && implausible[i].is_none()
                            && (implausible[s].is_some() || close_rival(s, i))
                    })
                    .take(discover::LOOKAHEAD)
                    .collect();
                // Beside a stand-in, the round's terms that pass on their own are alternatives
                // too: they are what the catalogue lacks. Fitted beside the earlier effects
                // held, their order in the round says little (beside dry ball friction fitted
                // alone, a quadratic drag led a sagging track's slope, -1,816 against -939;
                // refitted jointly, -2,064 against -10,700).
                if implausible[s].is_some() {
                    others.extend(
                        (0..round.len())
                            .filter(|&i| {
                                is_terms(&search.cands[round[i].0])
                                    && !in_place.contains_key(&round[i].0)
                                    && passes_own(i)
                            })
                            .take(discover::LOOKAHEAD),
                    );
                }
                if others.is_empty() {
                    Some(s)
                } else {
                    if progress.inner.cancelled() {
                        return Err(Error::Interrupted);
                    }
                    // One step ahead: a catalogue effect completed by the terms its residual
                    // proposes; terms refitted jointly with the earlier effects (the step
                    // they take when added). A stand-in that its completion still holds at a
                    // value its effect cannot have is no explanation, however well it fits.
                    let ahead = |search: &mut Search, i: usize| -> Result<f64> {
                        let (ci, fs) = &round[i];
                        if is_terms(&search.cands[*ci]) {
                            let j = search.refit_until_converged(fs, opts.min_delta_bic)?;
                            let warm = j.eval.inner.clone();
                            let mut quiet = |_: &str| {};
                            let j = discover::prune(
                                search,
                                *ci,
                                j,
                                &warm,
                                opts.min_delta_bic,
                                &mut quiet,
                            )?;
                            return Ok(j.bic.min(fs.bic));
                        }
                        let done = discover::completed_by_terms(search, fs, opts.min_delta_bic)?;
                        let still_implausible = |members: &[(usize, Vec<f64>)]| {
                            members
                                .iter()
                                .find(|(c, _)| c == ci)
                                .is_some_and(|(c, p)| search.cands[*c].implausible(p).is_some())
                        };
                        Ok(match done {
                            Some(g) if g.bic < fs.bic => {
                                if still_implausible(&g.members) {
                                    f64::INFINITY
                                } else {
                                    g.bic
                                }
                            }
                            _ if still_implausible(&fs.members) => f64::INFINITY,
                            _ => fs.bic,
                        })
                    };
                    let s_ahead = ahead(&mut search, s)?;
                    let s_name = search.cands[round[s].0].name();
                    let s_said = if s_ahead.is_finite() {
                        format!("{:+.1} for {s_name} with its own", s_ahead - current.bic)
                    } else {
                        format!("{s_name}, which its own hold at an implausible value")
                    };
                    let mut aheads: Vec<(usize, f64)> = Vec::with_capacity(others.len());
                    for &i in &others {
                        let v = ahead(&mut search, i)?;
                        let with = if is_terms(&search.cands[round[i].0]) {
                            "refitted jointly"
                        } else {
                            "with its terms"
                        };
                        progress.say(&format!(
                            "  one step ahead: {} {with} delta BIC {:+.1}, against {s_said}",
                            search.cands[round[i].0].name(),
                            v - current.bic,
                        ));
                        aheads.push((i, v));
                    }
                    signatures.resize(search.cands.len(), f64::NAN);
                    // A stand-in gives way to a plausible alternative that does at least as
                    // well one step ahead (the effect it names cannot be what the data show):
                    // beside dry friction on a sagging track, a rolling inertia of 8.6
                    // completed by its terms reached -10,690.7, the sag's slope refitted
                    // jointly -10,699.9. A plausible pick has evidence of its own: it gives way
                    // to a rival only if the rival's completion beats its own by the margin and
                    // by as much as the pick led the rival alone (on a log of an actuator lag
                    // and a cubic sensor error, dry beam friction completed by its terms beat
                    // the sensor gain completed by its own by 56, having trailed it by 1,252;
                    // the deadzone band of the sagging track led the friction by 2,155, whose
                    // completion then led by 8,023).
                    let bar = |i: usize| {
                        if implausible[s].is_some() {
                            s_ahead
                        } else {
                            s_ahead - opts.min_delta_bic - (round[i].1.bic - round[s].1.bic)
                        }
                    };
                    // The alternative that clears its bar by the most (the best one step
                    // ahead, when the stand-in's own completion is no explanation).
                    let clearance = |(i, v): (usize, f64)| {
                        if bar(i).is_finite() {
                            v - bar(i)
                        } else {
                            v
                        }
                    };
                    let best_other = aheads
                        .into_iter()
                        .filter(|&(i, v)| v < bar(i))
                        .min_by(|&a, &b| clearance(a).total_cmp(&clearance(b)));
                    match best_other {
                        Some((i, v)) => {
                            let why = match &implausible[s] {
                                Some(r) => format!("{r}; the stand-in"),
                                None => format!(
                                    "which lowered BIC by {:.1} more on its own; it",
                                    round[i].1.bic - round[s].1.bic
                                ),
                            };
                            let reach = if s_ahead.is_finite() {
                                format!("reaches {:+.1}", s_ahead - current.bic)
                            } else {
                                "still holds it at an implausible value".into()
                            };
                            let how = if is_terms(&search.cands[round[i].0]) {
                                "refitted jointly with the earlier effects"
                            } else {
                                "completed by the terms its residual proposes"
                            };
                            let note = format!(
                                "added in place of {s_name} ({why} completed by its own terms {reach}): {how}, it reaches delta BIC {:+.1}",
                                v - current.bic,
                            );
                            progress.say(&format!("  {note}"));
                            lookahead_note = Some(note);
                            Some(i)
                        }
                        _ => Some(s),
                    }
                }
            }
            other => other,
        };
        // Terms that win a round in a model without terms are compared one step ahead too,
        // with the best catalogue effects at plausible values that pass and gain at least a
        // quarter as much: the terms completed by the catalogue effect (fitted beside them)
        // against the catalogue effect completed by the terms its own residual proposes. A
        // short ripple whose troughs hold the ball mimics dry friction and beats it alone
        // (a 16.5 mm wave for dry friction beside a 60 mm one); the friction completed by the
        // wave its residual proposes beats the ripple completed by the friction. The same
        // number of steps on both sides: a catalogue effect whose completion wins by the
        // margin is added first, its terms in the next round.
        let pick = match pick {
            Some(s)
                if is_terms(&search.cands[round[s].0])
                    && !has_terms
                    && terms_room
                    && !in_place.contains_key(&round[s].0) =>
            {
                let gain_s = round[s].1.bic - current.bic;
                let others: Vec<usize> = (0..round.len())
                    .filter(|&i| {
                        i != s
                            && passed[i]
                            && !is_terms(&search.cands[round[i].0])
                            && implausible[i].is_none()
                            && round[i].1.bic - current.bic <= TERMS_RIVAL_SHARE * gain_s
                    })
                    .take(discover::LOOKAHEAD)
                    .collect();
                let mut best_other: Option<(usize, f64, f64, f64)> = None;
                for &i in &others {
                    if progress.inner.cancelled() {
                        return Err(Error::Interrupted);
                    }
                    let fs = &round[i].1;
                    let c_ahead =
                        discover::completed_by_terms(&mut search, fs, opts.min_delta_bic)?
                            .map_or(fs.bic, |g| g.bic.min(fs.bic));
                    let ci = round[i].0;
                    let mut m = round[s].1.members.clone();
                    m.push((
                        ci,
                        search.cands[ci].params.iter().map(|p| p.neutral).collect(),
                    ));
                    // Refitted jointly, as the catalogue effect's completion is.
                    let t_ahead = match search.fit(m, &round[s].1.eval.inner, false, Start::Grid) {
                        Ok(f) => {
                            let j = search.refit_jointly(&f)?;
                            f.bic.min(j.bic).min(round[s].1.bic)
                        }
                        Err(Error::Scenario(_)) => round[s].1.bic,
                        Err(e) => return Err(e),
                    };
                    let name = search.cands[ci].name();
                    progress.say(&format!(
                        "  one step ahead: {name} with its terms delta BIC {:+.1}, against {:+.1} for the terms with {name}",
                        c_ahead - current.bic,
                        t_ahead - current.bic
                    ));
                    let adv = c_ahead - t_ahead;
                    if adv < -opts.min_delta_bic && best_other.is_none_or(|(_, a, _, _)| adv < a) {
                        best_other = Some((i, adv, c_ahead, t_ahead));
                    }
                }
                signatures.resize(search.cands.len(), f64::NAN);
                match best_other {
                    Some((i, _, c_ahead, t_ahead)) => {
                        let name = search.cands[round[i].0].name();
                        let note = format!(
                            "added before the terms that won its round (delta BIC {:+.1}): completed by the terms its residual proposes, it reaches delta BIC {:+.1}, against {:+.1} for the terms completed by {name}",
                            gain_s,
                            c_ahead - current.bic,
                            t_ahead - current.bic
                        );
                        progress.say(&format!("  {note}"));
                        terms_reason = Some(format!("{name} goes first: {note}"));
                        lookahead_note = Some(note);
                        Some(i)
                    }
                    None => Some(s),
                }
            }
            other => other,
        };
        let Some(pick) = pick else {
            // Before the search ends, the model is refitted jointly until it stops gaining
            // (every member from its values, scans and line searches included): an earlier
            // step's joint fit can have left a parameter at a worse optimum, and neither the
            // backward step nor a round refits the whole model (seen: on a log of a play and
            // a delay, the joint fit that added the play stopped at a1 = 0.003917 with an
            // interval 1e-5 wide that excluded the 0.004 injected; refitted, 0.003987).
            // Here, not after each step: every path of the search (an addition, a removal,
            // an exchange) ends in this branch. A refit that lowers BIC by the margin means
            // the round was judged against the wrong model: it runs again against the
            // refitted one. Once per model (a round of the terms alone that follows is
            // judged against the same one), and not with terms, which are pruned after each
            // of their refits.
            let with_terms = current
                .members
                .iter()
                .any(|(c, _)| is_terms(&search.cands[*c]));
            if end_refits.len() < MAX_END_REFITS
                && current.members.len() > n_plant
                && !with_terms
                && !end_refits.contains(&current.members)
            {
                end_refits.push(current.members.clone());
                let refit = search.refit_until_converged(&current, opts.min_delta_bic)?;
                let d = refit.bic - current.bic;
                if d < -opts.min_delta_bic {
                    let note = format!(
                        "before the search ended, the model refitted jointly lowered BIC by {:.1} (from {} to {}): an earlier joint fit had stopped at a worse optimum; round {round_no} ran again against the refitted model",
                        -d,
                        fmt_params_all(&search, &current.members),
                        fmt_params_all(&search, &refit.members)
                    );
                    progress.say(&format!(
                        "refitted jointly: delta BIC {d:+.1}; round {round_no} again against it"
                    ));
                    end_notes.push(note);
                    ev.set_track_effects(&search.specs(&refit.members));
                    current = refit;
                    chosen = current.members.clone();
                    if let Some(last) = steps.last_mut() {
                        last.1 = current.members.clone();
                    }
                    continue;
                }
            }
            for (i, (ci, fs)) in round.iter().enumerate() {
                let d = fs.bic - current.bic;
                rejected.push(Rejected {
                    in_place_of: in_place_of(*ci),
                    ci95: neutral_ok[i].0.clone(),
                    cv_delta: round2(cv_delta[i], 2),
                    delta_bic: round2(d, 1),
                    excludes_neutral: neutral_ok[i].1,
                    kind: search.cands[*ci].name().into(),
                    params: params_of(&search.cands[*ci], &fs.members.last().expect("member").1),
                    reason: if d > -opts.min_delta_bic {
                        format!("lowers BIC by less than {}", opts.min_delta_bic)
                    } else if !neutral_ok[i].1 {
                        "its 95 % interval contains the neutral value".into()
                    } else {
                        "it does not lower the blocked cross-validated cost".into()
                    },
                    signature_r: round2(signatures[*ci], 3),
                });
            }
            if let Some(later) = pending.take() {
                extensions.push(discover::extension_note(
                    round_no,
                    &later,
                    terms_reason.as_deref().unwrap_or("no effect passes"),
                ));
            }
            // By default the stage beyond the catalogue runs once the catalogue has nothing
            // more to add: one more round, with the terms as its only candidate.
            if opts.discover == discover::DiscoverMode::Auto && !terms_only_round && terms_room {
                terms_only_round = true;
                continue;
            }
            break;
        };
        terms_only_round = false;
        // Terms that win a round after the first are compared once more with the round's
        // best passing catalogue effect, both refitted jointly with the earlier effects (the
        // same effort for both sides): terms fitted beside fixed earlier effects can take up
        // what a refit of those would absorb (a band's width, say), and a catalogue effect
        // that is as good after the refit is the better explanation.
        let best_cat_i = (0..round.len())
            .filter(|&i| passes_own(i) && !is_terms(&search.cands[round[i].0]))
            .min_by(|&a, &b| round[a].1.bic.total_cmp(&round[b].1.bic));
        let mut pick = pick;
        let has_earlier = current
            .members
            .iter()
            .any(|(c, _)| !search.cands[*c].is_plant());
        if is_terms(&search.cands[round[pick].0]) && has_earlier {
            if progress.inner.cancelled() {
                return Err(Error::Interrupted);
            }
            let mut jt = search.refit_jointly(&round[pick].1)?;
            // The round's other groups of terms that pass are refitted jointly too, and the
            // best of them goes on: fitted beside the earlier effects held, a group can win by
            // standing in for their misfit (x_ad2 beside a dry ball friction of 0.029, where
            // the sagging track's x with the friction refitted to 0.020 is the model).
            for i in 0..round.len() {
                if i == pick || !is_terms(&search.cands[round[i].0]) || !passes_own(i) {
                    continue;
                }
                if progress.inner.cancelled() {
                    return Err(Error::Interrupted);
                }
                let ji = search.refit_jointly(&round[i].1)?;
                progress.say(&format!(
                    "  refitted jointly: force_terms {} delta BIC {:+.1} (the pick's {:+.1})",
                    fmt_params(
                        &search.cands[round[i].0],
                        &ji.members.last().expect("member").1
                    ),
                    ji.bic - current.bic,
                    jt.bic - current.bic
                ));
                if ji.bic < jt.bic - opts.min_delta_bic {
                    jt = ji;
                    pick = i;
                }
            }
            match best_cat_i {
                Some(ic) => {
                    let jc = search.refit_jointly(&round[ic].1)?;
                    let kind = search.cands[round[ic].0].name();
                    progress.say(&format!(
                        "  refitted jointly: force_terms delta BIC {:+.1}, {kind} {:+.1}",
                        jt.bic - current.bic,
                        jc.bic - current.bic
                    ));
                    if jt.bic > jc.bic - opts.min_delta_bic {
                        terms_reason = Some(format!(
                            "refitted jointly with the earlier effects, the terms (delta BIC {:+.1}) do not beat {kind} ({:+.1}) by {}",
                            jt.bic - current.bic,
                            jc.bic - current.bic,
                            opts.min_delta_bic
                        ));
                        if jc.bic <= round[ic].1.bic {
                            round[ic].1 = jc;
                        }
                        pick = ic;
                    } else if jt.bic <= round[pick].1.bic {
                        round[pick].1 = jt;
                    }
                }
                None => {
                    if jt.bic <= round[pick].1.bic {
                        round[pick].1 = jt;
                    }
                }
            }
        }
        let (best_c, best) = round[pick].clone();
        let pick_cv = cv_delta[pick];
        let adds_terms = is_terms(&search.cands[best_c]);
        // The pick's rivals: catalogue effects of the round that could have been added in
        // it (they pass on their own), at plausible values, and explained at least half of
        // what it did. An effect found first can take up what a
        // later one explains (a delay found before the beam's damping, for the actuator's
        // lag): once later effects are in the model, each rival is tried in its place.
        // Another form of the pick's exclusive group (the other band) is a rival without
        // its interval test, which the exchange makes: its round's evidence is made with the
        // model of that round, and the discrete choices it counts (the band starts the
        // beam track cannot settle) are fewer once the later effects sharpen the track.
        // On a log with a deadzone wider than its play and an undeclared delay, the
        // deadzone band tied with the play in round 1 (its edge's interval undetermined; it
        // also counted 86 more band-start choices than the play), and with the delay in the
        // model the true band is 1,590 of BIC ahead of the play.
        if !adds_terms && !search.cands[best_c].is_plant() {
            let gain = best.bic - current.bic;
            let sibling_passes = |i: usize| {
                search.cands[round[i].0].shares_group(&search.cands[best_c])
                    && round[i].1.bic - current.bic <= -opts.min_delta_bic
                    && cv_delta[i] < 0.0
            };
            let rs: Vec<Rival> = round
                .iter()
                .enumerate()
                .filter(|(i, (ci, fs))| {
                    let cand = &search.cands[*ci];
                    *i != pick
                        && (passed_own[*i] || sibling_passes(*i))
                        && !is_terms(cand)
                        && !cand.is_plant()
                        && !in_place.contains_key(ci)
                        && gain < 0.0
                        && fs.bic - current.bic <= RIVAL_SHARE * gain
                        && cand
                            .implausible(&fs.members.last().expect("member").1)
                            .is_none()
                })
                .take(MAX_RIVALS)
                .map(|(_, (ci, fs))| Rival {
                    ci: *ci,
                    p: fs.members.last().expect("member").1.clone(),
                    gap: fs.bic - best.bic,
                    round: round_no,
                })
                .collect();
            if !rs.is_empty() {
                rivals.insert(best_c, rs);
            }
        }
        if let Some(later) = pending.take() {
            if adds_terms {
                extensions.push(format!(
                    "round {round_no}: proposed {}, added to the terms (delta BIC {:+.1})",
                    later.discovery.proposed.join(", "),
                    best.bic - current.bic
                ));
                if let Some(prop) = proposal.as_mut() {
                    prop.absorb(later);
                }
            } else {
                let instead = format!("{} was added instead", search.cands[best_c].name());
                extensions.push(discover::extension_note(
                    round_no,
                    &later,
                    terms_reason.as_deref().unwrap_or(&instead),
                ));
            }
        }
        if adds_terms {
            // The model the first group was added to is the "before" of the section; the
            // cross-validated gain is over every group's round.
            if has_terms {
                terms_cv = terms_cv.map(|c| round2(c + pick_cv, 2));
            } else {
                terms_added_to = Some((ev.metrics(&current.eval.r), resid_tests(&current.eval.r)));
                terms_cv = Some(round2(pick_cv, 2));
            }
            terms_reason = None;
        }
        let confusable: Vec<&str> = round
            .iter()
            .enumerate()
            .filter(|(i, (_, fs))| *i != pick && fs.bic - best.bic < opts.confusable_delta_bic)
            .map(|(_, (ci, _))| search.cands[*ci].name())
            .collect();
        for (i, (ci, fs)) in round.iter().enumerate() {
            tried.push(Tried {
                ci95: neutral_ok[i].0.clone(),
                cv_delta: round2(cv_delta[i], 2),
                delta_bic: round2(fs.bic - current.bic, 1),
                excludes_neutral: neutral_ok[i].1,
                in_place_of: in_place_of(*ci),
                kind: search.cands[*ci].name().into(),
                params: params_of(&search.cands[*ci], &fs.members.last().expect("member").1),
                round: round_no + n_plant,
                signature_r: round2(signatures[*ci], 3),
            });
        }
        if adds_terms && has_terms {
            extended += 1;
        }
        // Beam tracks are computed with the accepted effects; when the set has a band, it is
        // evaluated again on the track it now implies.
        let mut best = best;
        let changed = ev.set_track_effects(&search.specs(&best.members));
        let rig = ev.rig_with(&search.plant(&best.members)?, &search.specs(&best.members))?;
        if changed && rig.effects.band.is_some() {
            let e = search.evaluate(&best.members, Some(&best.eval.inner))?;
            let e = search.polish(&best.members, e)?;
            best.bic = search.score(&best.members, &e)?;
            best.eval = e;
        }
        // Joint refit of every added parameter.
        let joint = if best.members.len() > 1 {
            let j = search.refit_jointly(&best)?;
            if j.bic <= best.bic {
                j
            } else {
                best.clone()
            }
        } else {
            best.clone()
        };
        // Terms refitted jointly are pruned again as in their round: a coefficient that took
        // up what the earlier effects' refit now gives loses its interval (seen: beside dry
        // ball friction, x_ad2 and xd_abs_xd kept once x had grown to the sagging track's
        // -0.263, both intervals containing 0).
        let joint = if adds_terms && best.members.len() > 1 {
            let warm = joint.eval.inner.clone();
            let mut say = |line: &str| progress.say(&format!("  {line}"));
            discover::prune(
                &mut search,
                best_c,
                joint,
                &warm,
                opts.min_delta_bic,
                &mut say,
            )?
        } else {
            joint
        };
        // On the beam track the model with it implies (a band in the model), and refitted
        // jointly, the pick must still bring the margin: an input-path effect (a saturation,
        // say) changes the track, and its gain on the old one may be gone. Then it is not
        // added, and not tried again.
        if !adds_terms && joint.bic - current.bic > -opts.min_delta_bic {
            ev.set_track_effects(&search.specs(&current.members));
            let cand = &search.cands[best_c];
            let d = joint.bic - current.bic;
            progress.say(&format!(
                "not added: {} {}  (on the beam track it implies, refitted jointly, delta BIC {d:+.1})",
                cand.name(),
                fmt_params(cand, &joint.members.last().expect("member").1)
            ));
            rejected.push(Rejected {
                in_place_of: None,
                ci95: neutral_ok[pick].0.clone(),
                cv_delta: round2(pick_cv, 2),
                delta_bic: round2(d, 1),
                excludes_neutral: neutral_ok[pick].1,
                kind: cand.name().into(),
                params: params_of(cand, &joint.members.last().expect("member").1),
                reason: format!(
                    "it lowered BIC by {:.1} in round {round_no}, but on the beam track the model with it implies, refitted jointly, it changes BIC by {d:+.1} (an effect must lower it by {})",
                    current.bic - round[pick].1.bic,
                    opts.min_delta_bic
                ),
                signature_r: round2(signatures[best_c], 3),
            });
            rivals.remove(&best_c);
            gone.push(best_c);
            continue;
        }
        let cand = &search.cands[best_c];
        let sig = signatures[best_c];
        chosen = joint.members.clone();
        progress.say(&format!(
            "added {} {}  (delta BIC {:.1})",
            cand.name(),
            fmt_params(cand, &joint.members.last().expect("member").1),
            joint.bic - current.bic
        ));
        // Terms fitted in place of an earlier effect: that effect is taken out.
        let old_effects: Vec<usize> = (0..current.members.len())
            .filter(|&i| !search.cands[current.members[i].0].is_plant())
            .collect();
        for (pos, &i) in old_effects.iter().enumerate().rev() {
            let (ce, pe) = &current.members[i];
            if is_terms(&search.cands[*ce]) || joint.members.iter().any(|(c, _)| c == ce) {
                continue;
            }
            let e_cand = &search.cands[*ce];
            progress.say(&format!(
                "removed {} {}  (replaced by the terms)",
                e_cand.name(),
                fmt_params(e_cand, pe)
            ));
            let without = in_place.get(&best_c).map_or(f64::NAN, |b| b.without.bic);
            removed.push(Removed {
                delta_bic: round2(without - current.bic, 1),
                kind: e_cand.name().into(),
                params: params_of(e_cand, pe),
                reason: format!(
                    "the terms its removal leaves in the residual, fitted in its place in round {round_no}, lower BIC by {:.1} against the model with it: it stood in for part of what they describe",
                    current.bic - best.bic
                ),
                round: round_no,
            });
            found.remove(pos);
            gone.push(*ce);
        }
        // Extended terms replace the model's entry; their BIC change and cross-validated
        // gain are over their rounds.
        let mut delta_bic = round2(joint.bic - current.bic, 1);
        let mut cv_gain = pick_cv;
        if adds_terms {
            if let Some(pos) = found.iter().position(|f| f.kind == cand.name()) {
                delta_bic = round2(found[pos].delta_bic + delta_bic, 1);
                cv_gain = terms_cv.unwrap_or(pick_cv);
                found.remove(pos);
            }
        }
        let mut evidence = format!(
            "acts through {}; the declared model's residual correlates with its signature (r = {:.2}); delta BIC = {:.1}",
            cand.acts_through,
            sig,
            delta_bic
        );
        evidence.push_str(&format!(
            "; blocked cross-validation over {CV_BLOCKS} blocks of windows lowers the held-out cost by {:.1}",
            -cv_gain
        ));
        if let Some(note) = &lookahead_note {
            evidence.push_str(&format!("; {note}"));
        }
        if !confusable.is_empty() {
            evidence.push_str(&format!(
                "; confusable with {} (within {} of BIC)",
                confusable.join(", "),
                opts.confusable_delta_bic
            ));
        }
        if matches!(plant, PlantModel::BeamAngle(_))
            && data.rig.plant != plant
            && matches!(
                cand.kind,
                CandidateKind::Effect(EffectKind::ViscousBall | EffectKind::CoulombBall)
            )
        {
            evidence.push_str("; the ball mass is not declared: the force is per kg of ball (plant.m = 1 in the model)");
        }
        found.push(FoundEffect {
            kind: cand.name().into(),
            evidence,
            confusable_with: confusable.iter().map(|k| k.to_string()).collect(),
            delta_bic,
            params: Params::new(),
            ci95: Intervals::new(),
        });
        current = joint;
        steps.push((search.step_label(&current.members), current.members.clone()));
        // The backward step: an effect added earlier may be redundant now that a later one
        // explains what it did (greedy forward selection takes, say, a rolling inertia for
        // the slowing that dry ball friction causes, before the friction itself is found).
        // Each earlier effect is taken out in turn and the rest refitted jointly; the one
        // whose removal costs least is taken out if it no longer brings the margin an effect
        // needs to be added. Repeated until none is; removed kinds are not tried again.
        // The newest effect is tried too (no credit without an effect): it was fitted beside
        // the earlier effects held, so its gain includes what refitting them would give;
        // against them refitted jointly with the same effort it must still bring the margin.
        // Then the exchange step (below); after an exchange, the backward step again.
        loop {
            loop {
                let effect_members: Vec<usize> = (0..current.members.len())
                    .filter(|&i| !search.cands[current.members[i].0].is_plant())
                    .collect();
                if effect_members.len() < 2 {
                    break;
                }
                let newest = *effect_members.last().expect("two effects");
                let mut best_drop: Option<(usize, FittedSet)> = None;
                for &i in &effect_members {
                    if progress.inner.cancelled() {
                        return Err(Error::Interrupted);
                    }
                    let mut reduced = current.members.clone();
                    reduced.remove(i);
                    // A band in the reduced set is judged on the beam track the reduced set
                    // implies.
                    let (specs, restore) = (search.specs(&reduced), search.specs(&current.members));
                    let fs = ev.on_tracks_of(&specs, &restore, || {
                        search.fit(reduced, &current.eval.inner, true, Start::Values)
                    })?;
                    let kind = search.cands[current.members[i].0].name();
                    progress.say(&format!(
                        "  without {kind}: delta BIC {:+.1}",
                        fs.bic - current.bic
                    ));
                    if fs.bic - current.bic < opts.min_delta_bic
                        && best_drop.as_ref().is_none_or(|(_, b)| fs.bic < b.bic)
                    {
                        best_drop = Some((i, fs));
                    }
                }
                let Some((i, fs)) = best_drop else {
                    break;
                };
                ev.set_track_effects(&search.specs(&fs.members));
                let (ci, p) = current.members[i].clone();
                let cand = &search.cands[ci];
                let later: Vec<&str> = current.members[i + 1..]
                    .iter()
                    .filter(|(c, _)| !search.cands[*c].is_plant())
                    .map(|(c, _)| search.cands[*c].name())
                    .collect();
                let d = fs.bic - current.bic;
                progress.say(&format!(
                    "removed {} {}  (taking it out changes BIC by {:+.1})",
                    cand.name(),
                    fmt_params(cand, &p),
                    d
                ));
                removed.push(Removed {
                    delta_bic: round2(d, 1),
                    kind: cand.name().into(),
                    params: params_of(cand, &p),
                    reason: if i == newest {
                        format!(
                            "against the earlier effects refitted jointly with the same effort, taking it out changes BIC by only {d:+.1} (an effect must lower BIC by {} to be added): its gain was their better optimum",
                            opts.min_delta_bic
                        )
                    } else {
                        format!(
                            "once {} was added, taking it out changes BIC by only {:+.1} (an effect must lower BIC by {} to be added): what it explained, the later effects explain",
                            later.join(", "),
                            d,
                            opts.min_delta_bic
                        )
                    },
                    round: effect_members.len(),
                });
                let pos = effect_members
                    .iter()
                    .position(|&m| m == i)
                    .expect("an effect member");
                found.remove(pos);
                gone.push(ci);
                current = fs;
                chosen = current.members.clone();
                steps.push((search.step_label(&current.members), current.members.clone()));
            }
            // The exchange step: each earlier effect's rivals (catalogue effects of its round
            // that explained at least half as much) are tried in its place, the rest refitted
            // jointly. A rival is taken in its place when that lowers BIC by the margin an effect
            // needs to be added, lowers the blocked cross-validated cost, and its interval
            // excludes its neutral value at a plausible value; greedy forward selection cannot
            // undo a choice made before the effect that decides it was in the model. A rival
            // that falls further behind than it was in its round is not tried again.
            let effect_members: Vec<usize> = (0..current.members.len())
                .filter(|&i| !search.cands[current.members[i].0].is_plant())
                .collect();
            // The newest effect's rivals are tried too, once an earlier effect is in the
            // model: in its round they were fitted beside the earlier effects held. One is
            // taken in its place only if, refitted jointly with it, an earlier effect moves
            // beyond its 95 % interval: the round's ranking was made at earlier values the
            // rival does not share. Without such a move the round's ranking stands (a gain
            // would be only a better optimum of the same model).
            let newest = effect_members.last().copied();
            let mut best_x: Option<(usize, usize, FittedSet, f64, Option<String>)> = None;
            let mut dropped: Vec<(usize, usize)> = Vec::new();
            for &i in &effect_members {
                let e_ci = current.members[i].0;
                if Some(i) == newest && effect_members.len() < 2 {
                    continue;
                }
                let Some(rs) = rivals.get(&e_ci) else {
                    continue;
                };
                for (k, r) in rs.iter().enumerate() {
                    if chosen.iter().any(|(c, _)| *c == r.ci) || gone.contains(&r.ci) {
                        continue;
                    }
                    if progress.inner.cancelled() {
                        return Err(Error::Interrupted);
                    }
                    let mut m = current.members.clone();
                    m.remove(i);
                    m.push((r.ci, r.p.clone()));
                    let (specs, restore) = (search.specs(&m), search.specs(&current.members));
                    search.start_path();
                    // A band in place of the other band: a deadzone edge the beam rests
                    // inside is judged by its profile (see `FittedSet::neutral_lr`). Not in
                    // the rounds: there a flat edge is no evidence of a band at all, and
                    // a wide deadzone stands in for the ball's stiction (on a log with dry
                    // ball friction, a saturation and an offset, a2 0.044 rad was taken).
                    let fitted = ev.on_tracks_of(&specs, &restore, || {
                        if search.cands[e_ci].shares_group(&search.cands[r.ci]) {
                            search
                                .fit(m, &current.eval.inner, true, Start::BandInPlace)
                                .and_then(|fs| search.with_neutral_profile(fs))
                        } else {
                            search.fit(m, &current.eval.inner, true, Start::Values)
                        }
                    });
                    let path = search.take_path(&fitted);
                    let fs = match fitted {
                        Ok(fs) => fs,
                        Err(Error::Scenario(e)) => {
                            progress.say(&format!(
                                "  {} exchanged for {}: skipped ({e})",
                                search.cands[e_ci].name(),
                                search.cands[r.ci].name()
                            ));
                            dropped.push((e_ci, k));
                            continue;
                        }
                        Err(e) => return Err(e),
                    };
                    let rp = fs.members.last().expect("member").1.clone();
                    let cv = search.cv_delta(&path, &current)?;
                    let d = fs.bic - current.bic;
                    let excludes = search.last_interval(r.ci, &fs).1;
                    let plausible = search.cands[r.ci].implausible(&rp).is_none();
                    progress.say(&format!(
                        "  {} exchanged for {} {}: delta BIC {d:+.1}, cross-validated {cv:+.1}",
                        search.cands[e_ci].name(),
                        search.cands[r.ci].name(),
                        fmt_params(&search.cands[r.ci], &rp)
                    ));
                    let passes = d <= -opts.min_delta_bic && cv < 0.0 && excludes && plausible;
                    let moved = if Some(i) == newest {
                        search.earlier_moved(&current, i, &fs)
                    } else {
                        None
                    };
                    if passes && Some(i) == newest {
                        progress.say(&format!(
                            "    {}",
                            moved.as_deref().unwrap_or(
                                "no earlier effect moved beyond its interval: not taken"
                            )
                        ));
                    }
                    if passes && (Some(i) != newest || moved.is_some()) {
                        if best_x.as_ref().is_none_or(|(_, _, b, _, _)| fs.bic < b.bic) {
                            best_x = Some((i, k, fs, cv, moved));
                        }
                    } else if d > r.gap.max(0.0) + opts.min_delta_bic {
                        dropped.push((e_ci, k));
                    }
                }
            }
            let exchanged = best_x.is_some();
            if let Some((i, k, fs, cv, moved)) = best_x {
                let (e_ci, e_p) = current.members[i].clone();
                let r = &rivals[&e_ci][k];
                let (e_name, r_name) = (search.cands[e_ci].name(), search.cands[r.ci].name());
                ev.set_track_effects(&search.specs(&fs.members));
                // The exchange's joint fit moves the earlier effects far (a band's play
                // doubling as a friction) on a cost with kinks, and one joint fit can stop
                // short of that model's optimum: refitted until it stops gaining (as the
                // model is before the search ends; an added effect has one joint refit), so
                // that the next round is judged against the model at its optimum (stopped
                // short, a damping of 0.075 for 0.1 beside a play of 0.0024 for 0.003
                // brought a spurious rolling inertia in the next round).
                // The exchange's delta BIC is the refitted model's.
                let refit = search.refit_until_converged(&fs, opts.min_delta_bic)?;
                let refit_gain = refit.bic - fs.bic;
                let fs = if refit.bic < fs.bic { refit } else { fs };
                let d = fs.bic - current.bic;
                let later: Vec<&str> = current.members[i + 1..]
                    .iter()
                    .filter(|(c, _)| !search.cands[*c].is_plant())
                    .map(|(c, _)| search.cands[*c].name())
                    .collect();
                progress.say(&format!(
                    "exchanged {e_name} {} for {r_name} {}  (delta BIC {d:+.1})",
                    fmt_params(&search.cands[e_ci], &e_p),
                    fmt_params(&search.cands[r.ci], &fs.members.last().expect("member").1)
                ));
                if refit_gain < 0.0 {
                    progress.say(&format!(
                        "  of which the joint refit after the exchange: {refit_gain:+.1} ({})",
                        fmt_params_all(&search, &fs.members)
                    ));
                }
                let context = match &moved {
                    Some(m) => format!("refitted jointly with it, {m}"),
                    None => format!("with {} in the model", later.join(", ")),
                };
                let why = format!(
                    "{r_name} was {:.1} of BIC behind {e_name} in round {}; {context}, {r_name} in its place lowers BIC by {:.1} and the blocked cross-validated cost by {:.1}",
                    r.gap,
                    r.round,
                    -d,
                    -cv
                );
                removed.push(Removed {
                    delta_bic: round2(d, 1),
                    kind: e_name.into(),
                    params: params_of(&search.cands[e_ci], &e_p),
                    reason: format!("exchanged for {r_name}: {why}"),
                    round: effect_members.len(),
                });
                let pos = effect_members
                    .iter()
                    .position(|&m| m == i)
                    .expect("an effect member");
                let was = found.remove(pos);
                let cand = &search.cands[r.ci];
                found.push(FoundEffect {
                    kind: r_name.into(),
                    evidence: format!(
                        "acts through {}; the declared model's residual correlates with its signature (r = {:.2}); exchanged for {e_name}: {why}",
                        cand.acts_through,
                        signatures[r.ci]
                    ),
                    confusable_with: vec![],
                    delta_bic: round2(was.delta_bic + d, 1),
                    params: Params::new(),
                    ci95: Intervals::new(),
                });
                gone.push(e_ci);
                rivals.remove(&e_ci);
                current = fs;
                chosen = current.members.clone();
                steps.push((search.step_label(&current.members), current.members.clone()));
            }
            for (e_ci, k) in dropped.into_iter().rev() {
                if let Some(rs) = rivals.get_mut(&e_ci) {
                    if k < rs.len() {
                        rs.remove(k);
                    }
                }
            }
            if !exchanged {
                break;
            }
        }
    }
    // The final model's windows fitted again from their own fits at the default tolerance,
    // the better fit of each kept: a window whose fit stopped at a line search's looser
    // tolerance ([`WindowTol::Loose`]) would leave the report's metrics up to 1e-5 of its
    // cost from what `bb predict` computes for the same model.
    if !current.members.is_empty() {
        if let Some(e) = search.refine(&current.members, &current.eval, &current.eval.inner)? {
            current.bic = search.score(&current.members, &e)?;
            current.eval = e;
        }
    }
    // Parameters and intervals of the final joint fit, in the order the effects were added.
    let mut implausible: Vec<String> = Vec::new();
    let mut offset = 0;
    let mut plant_parameters = None;
    let mut k = 0;
    for (ci, p) in current.members.iter() {
        let cand = &search.cands[*ci];
        let mut params = Params::new();
        let mut ci95 = Intervals::new();
        for (j, ps) in cand.params.iter().enumerate() {
            params.insert(ps.name.into(), p[j]);
            let hw = current
                .half_width
                .get(offset + j)
                .copied()
                .unwrap_or(f64::NAN);
            if hw.is_finite() {
                // Within the parameter's bounds (a2 >= 0, a delay >= 0, ...).
                ci95.insert(
                    ps.name.into(),
                    Some([(p[j] - hw).max(ps.lo), (p[j] + hw).min(ps.hi)]),
                );
            } else {
                ci95.insert(ps.name.into(), None);
            }
        }
        let hws: Vec<f64> = (0..p.len())
            .map(|j| {
                current
                    .half_width
                    .get(offset + j)
                    .copied()
                    .unwrap_or(f64::NAN)
            })
            .collect();
        offset += p.len();
        if cand.is_plant() {
            plant_parameters = Some(PlantParameters { ci95, params });
            continue;
        }
        if let Some(f) = found.get_mut(k) {
            f.params = params;
            f.ci95 = ci95;
            if is_terms(cand) {
                if let Some(prop) = proposal.as_mut() {
                    let (terms, summary) = prop.found(cand, p, &hws);
                    let d = &mut prop.discovery;
                    f.evidence = format!(
                        "beyond the catalogue: {summary}; chosen in {} of {} block-bootstrap resamples; {}",
                        d.proposed
                            .iter()
                            .map(|t| format!("{t} {:.0} %", 100.0 * d.stability.get(t).copied().unwrap_or(0.0)))
                            .collect::<Vec<_>>()
                            .join(", "),
                        discover::BOOTSTRAPS,
                        f.evidence
                            .split_once("; delta BIC")
                            .map_or(String::new(), |(_, rest)| format!("delta BIC{rest}"))
                    );
                    d.accepted = true;
                    d.delta_bic = Some(f.delta_bic);
                    d.found = terms;
                    d.summary = summary;
                }
            }
            // A value the physical effect cannot have: the effect stands in for another.
            let why: Vec<String> = cand
                .params
                .iter()
                .enumerate()
                .filter_map(|(j, ps)| ps.implausible(p[j]).or_else(|| ps.at_bound(p[j])))
                .collect();
            if !why.is_empty() {
                let line = format!(
                    "{}: {}; the effect is standing in for something the catalogue lacks",
                    f.kind,
                    why.join("; ")
                );
                f.evidence.push_str(&format!("; {line}"));
                progress.say(&format!("warning: {line}"));
                implausible.push(line);
            }
        }
        k += 1;
    }
    let after = ev.metrics(&current.eval.r);
    // The discovery section: the proposal of the round the terms were added in (or the last
    // one), with the model they were added to (or the final one) and the final model.
    let discovery = proposal.map(|prop| {
        let mut d = prop.discovery;
        let (before_m, before_t) = terms_added_to
            .clone()
            .unwrap_or_else(|| (after.clone(), resid_tests(&current.eval.r)));
        if !d.accepted {
            d.reason = terms_reason.clone().or(d.reason);
            if d.reason.is_none() && terms_added_to.is_some() {
                d.reason = Some("the backward step took the terms out again".into());
            }
            if d.proposed.is_empty() {
                d.summary = "nothing discovered beyond the catalogue".into();
            } else {
                d.summary = format!(
                    "proposed {}, not kept: {}",
                    d.proposed.join(", "),
                    d.reason.clone().unwrap_or_default()
                );
            }
        }
        d.before = before_m;
        d.after = after.clone();
        d.extensions = extensions.clone();
        if d.accepted {
            d.cv_delta = terms_cv;
        }
        d.residual_tests = Some(ResidualTests {
            before: before_t,
            after: resid_tests(&current.eval.r),
        });
        d
    });
    let validation = match validate {
        None => None,
        Some(other) => {
            progress.total = progress.done + steps.len();
            let mut out = Vec::with_capacity(steps.len());
            // The declared model's window fits (the first step): every later step's windows
            // are also fitted from them, as `bb predict` fits the fitted model's.
            let mut declared: Option<Vec<WindowFit>> = None;
            for (label, members) in &steps {
                if progress.inner.cancelled() {
                    return Err(Error::Interrupted);
                }
                let effects = ev.effects(&search.specs(members));
                let names = effects.iter().map(|s| s.kind.name().to_string()).collect();
                let model_ev =
                    Evaluator::for_model(other, search.plant(members)?, effects, horizon);
                let e = model_ev.evaluate_lean_ticked(&[], declared.as_deref(), &|| {})?;
                let m = model_ev.metrics(&e.r);
                if declared.is_none() {
                    declared = Some(e.inner.clone());
                }
                progress.done += 1;
                progress.say(&format!("validation log, {label}: fit {}", fmt_metrics(&m)));
                out.push(ValidationStep {
                    effects: names,
                    label: label.clone(),
                    metrics: m,
                    weighted_cost: e.rss,
                });
            }
            Some(Validation {
                horizon_s: horizon,
                manifest: other.manifest.display().to_string(),
                steps: out,
            })
        }
    };
    progress.say(&format!("fitted model: fit {}", fmt_metrics(&after)));
    let added_specs = search.specs(&current.members);
    let model = Model {
        plant: search.plant(&current.members)?,
        effect: ev.effects(&added_specs),
    };
    let series = series(&ev, &base.r, &current.eval.r);
    let report = FitReport {
        manifest: data
            .manifest
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
        horizon_s: horizon,
        initial_state_method: INITIAL_STATE_METHOD.into(),
        weights: data
            .outputs
            .iter()
            .map(|o| (o.name.clone(), o.sigma))
            .collect(),
        before: ev.metrics(&base.r),
        plant_parameters,
        effects: found,
        after,
        rejected,
        removed,
        tried,
        bic: Bic {
            declared: round2(base_bic, 1),
            fitted: round2(current.bic, 1),
            n_residuals: n_resid,
        },
        work: Work {
            window_simulations: ev.work().simulations(),
            rhs_evaluations: ev.work().rhs_evaluations(),
        },
        residual_tests: ResidualTests {
            before: resid_tests(&base.r),
            after: resid_tests(&current.eval.r),
        },
        model,
        validation,
        discovery,
        warnings: data
            .warnings
            .iter()
            .cloned()
            .chain(implausible)
            .chain(end_notes)
            .collect(),
    };
    Ok(FitOutcome { report, series })
}

/// A validation log must come from the same rig: the same plant family, an output the fit
/// also weighs.
fn check_same_rig(data: &MeasuredData, other: &MeasuredData) -> Result<()> {
    let bad = |message: String| {
        Error::Data(crate::error::DataError::Invalid {
            file: other.manifest.display().to_string(),
            line: None,
            column: None,
            message,
        })
    };
    let kind = |p: &PlantSpec| p.family();
    if kind(&data.file.plant) != kind(&other.file.plant) {
        return Err(bad(format!(
            "plant.model: the validation log is of a \"{}\" plant, the fitted log of a \"{}\" plant (a validation log must come from the same rig)",
            kind(&other.file.plant),
            kind(&data.file.plant)
        )));
    }
    if !other
        .outputs
        .iter()
        .any(|o| data.outputs.iter().any(|d| d.name == o.name))
    {
        return Err(bad(format!(
            "signals.outputs: the validation log measures {:?}, none of the fitted log's outputs {:?}",
            other.outputs.iter().map(|o| o.name.as_str()).collect::<Vec<_>>(),
            data.outputs.iter().map(|o| o.name.as_str()).collect::<Vec<_>>()
        )));
    }
    // The fit's windows on the validation log.
    other.check_horizon(data.horizon_s)
}

fn round2(v: f64, d: i32) -> f64 {
    let s = 10f64.powi(d);
    (v * s).round() / s
}

fn params_of(c: &Candidate, p: &[f64]) -> Params {
    c.params
        .iter()
        .zip(p)
        .map(|(s, v)| (s.name.to_string(), *v))
        .collect()
}

/// How the report says each window's initial state is obtained.
const INITIAL_STATE_METHOD: &str = "per window: all plant states fitted by least squares to the window's samples, starting from the measured positions and velocities of a local quadratic fit; band memory from the band's rules over the beam's history (a beam track from window fits of the model with the plain play when the beam angle is a state; alternative histories where a capture is uncertain, the best kept); actuator-lag state from the logged input";

/// Every member's kind and parameters: `input_delay delay = 0.03, backlash a1 = 0.004`.
fn fmt_params_all(search: &Search, members: &[(usize, Vec<f64>)]) -> String {
    members
        .iter()
        .map(|(c, p)| {
            let cand = &search.cands[*c];
            format!("{} {}", cand.name(), fmt_params(cand, p))
        })
        .collect::<Vec<_>>()
        .join(", ")
}

fn fmt_params(c: &Candidate, p: &[f64]) -> String {
    c.params
        .iter()
        .zip(p)
        .map(|(s, v)| format!("{} = {:.5}", s.name, v))
        .collect::<Vec<_>>()
        .join(", ")
}

fn fmt_metrics(m: &BTreeMap<String, OutputMetric>) -> String {
    m.iter()
        .map(|(k, v)| format!("{k} {:.1} % (rmse {:.3e})", v.fit_percent, v.rmse))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Evaluate the declared model of `data` (before) and a fitted `model` (after, the `model`
/// section of a fit report) on `data`: `{ "horizon_s", "before", "after" }`.
pub fn predict(data: &MeasuredData, model: &Value) -> Result<Value> {
    predict_inner(data, model, false, &|_, _| {}).map(|(v, _)| v)
}

/// [`predict`], with the series behind it: measured, predicted by the declared model and by
/// `model`, per output (for the compare and residual plots).
pub fn predict_with_series(data: &MeasuredData, model: &Value) -> Result<(Value, FitSeries)> {
    predict_inner(data, model, true, &|_, _| {})
}

/// [`predict`] (with the series when `with_series`), calling `progress(done, total)` after
/// each window fit, from any thread: `total` counts the windows of both models (a beam
/// track, when a band needs one, is computed before its model's windows and not counted).
pub fn predict_with_progress(
    data: &MeasuredData,
    model: &Value,
    with_series: bool,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<(Value, FitSeries)> {
    predict_inner(data, model, with_series, progress)
}

fn predict_inner(
    data: &MeasuredData,
    model: &Value,
    with_series: bool,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<(Value, FitSeries)> {
    let bad = |what: &str, e: String| {
        Error::Data(crate::error::DataError::Invalid {
            file: "model".into(),
            line: None,
            column: None,
            message: format!("{what}: {e}"),
        })
    };
    let m = model.get("model").unwrap_or(model);
    let plant: PlantSpec = serde_json::from_value(
        m.get("plant")
            .cloned()
            .ok_or_else(|| bad("model.plant", "missing".into()))?,
    )
    .map_err(|e| bad("model.plant", e.to_string()))?;
    if plant.family() != data.file.plant.family() {
        return Err(bad(
            "model.plant.model",
            format!(
                "the model is of a \"{}\" plant, the log's manifest declares a \"{}\" plant: a model is evaluated on a log of the same rig",
                plant.family(),
                data.file.plant.family()
            ),
        ));
    }
    let effects: Vec<EffectSpec> = match m.get("effect") {
        None | Some(Value::Null) => Vec::new(),
        Some(v) => {
            serde_json::from_value(v.clone()).map_err(|e| bad("model.effect", e.to_string()))?
        }
    };
    let horizon = data.horizon_s;
    let total = 2 * data.window_starts(horizon).len();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let tick = || {
        let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        progress(d, total);
    };
    let declared = Evaluator::new(data, horizon);
    let before = declared.evaluate_lean_ticked(&[], None, &tick)?;
    declared.forget_tracks();
    let fitted = Evaluator::for_model(data, plant, effects, horizon);
    let after = fitted.evaluate_lean_ticked(&[], Some(&before.inner), &tick)?;
    fitted.forget_tracks();
    let series = if with_series {
        series(&declared, &before.r, &after.r)
    } else {
        FitSeries::default()
    };
    Ok((
        json!({
            "manifest": data.manifest.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(),
            "horizon_s": horizon,
            "before": declared.metrics(&before.r),
            "after": fitted.metrics(&after.r),
        }),
        series,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_a_held_out_history_fit_far_above_the_earlier_models_is_fitted_again_at_both() {
        // Ten windows in five blocks of two; one path point, better than the earlier model
        // everywhere (so chosen for every block), whose window 3 was left stuck from the
        // band's history (5,000 against 10) and window 6 only a little above (19.9, within
        // the margin).
        let earlier = vec![10.0; 10];
        let mut history = vec![9.0; 10];
        history[3] = 5000.0;
        history[6] = 10.0 + CV_REFIT_MARGIN - 0.1;
        let path: FitPath = vec![(None, vec![9.0; 10], history)];
        let asked = std::cell::RefCell::new(Vec::new());
        let refit = |answer: (f64, f64)| {
            move |pairs: &[(usize, usize)]| -> Result<Vec<(f64, f64)>> {
                Ok(pairs.iter().map(|_| answer).collect())
            }
        };
        // Only the stuck window is fitted again; it is scored at the least cost found.
        let spy = |pairs: &[(usize, usize)]| -> Result<Vec<(f64, f64)>> {
            asked.borrow_mut().extend_from_slice(pairs);
            refit((8.0, 10.0))(pairs)
        };
        let (cv, gain) = blocked_cv(&path, &earlier, &earlier, &spy).unwrap();
        assert_eq!(*asked.borrow(), vec![(0, 3)]);
        assert_eq!(cv, 8.0 * 9.0 + 8.0 + (10.0 + CV_REFIT_MARGIN - 0.1));
        assert_eq!(gain, 0.0);
        // A refit that finds nothing better keeps the path's cost.
        let (cv, _) = blocked_cv(&path, &earlier, &earlier, &refit((6000.0, 10.0))).unwrap();
        assert_eq!(cv, 8.0 * 9.0 + 5000.0 + (10.0 + CV_REFIT_MARGIN - 0.1));
        // The earlier model's refit counts for it as well: the delta is taken between two
        // models fitted the same way.
        let (cv, gain) = blocked_cv(&path, &earlier, &earlier, &refit((8.0, 7.0))).unwrap();
        assert_eq!(cv, 8.0 * 9.0 + 8.0 + (10.0 + CV_REFIT_MARGIN - 0.1));
        assert_eq!(gain, 7.0 - 10.0);
        // A block whose point is the earlier model (no path point better outside it) asks
        // for nothing.
        let worse: FitPath = vec![(None, vec![11.0; 10], vec![5000.0; 10])];
        let none =
            |_: &[(usize, usize)]| -> Result<Vec<(f64, f64)>> { panic!("nothing to fit again") };
        assert_eq!(
            blocked_cv(&worse, &earlier, &earlier, &none).unwrap(),
            (100.0, 0.0)
        );
    }

    #[test]
    fn test_half_widths_from_the_information() {
        // Independent parameters: 1.96 sqrt(s2 / a_kk).
        let a = DMatrix::from_row_slice(2, 2, &[4.0, 0.0, 0.0, 100.0]);
        let hw = half_widths(&a, 2.0);
        assert!(
            (hw[0] - 1.96 * (2.0f64 / 4.0).sqrt()).abs() < 1e-12,
            "{hw:?}"
        );
        assert!(
            (hw[1] - 1.96 * (2.0f64 / 100.0).sqrt()).abs() < 1e-12,
            "{hw:?}"
        );
        // Correlated: the diagonal of the inverse, not the inverse of the diagonal.
        let a = DMatrix::from_row_slice(2, 2, &[2.0, 1.0, 1.0, 2.0]);
        let hw = half_widths(&a, 1.0);
        assert!(
            (hw[0] - 1.96 * (2.0f64 / 3.0).sqrt()).abs() < 1e-12,
            "{hw:?}"
        );
        // Two parameters that only act together: neither is determined.
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 1.0, 1.0]);
        assert!(half_widths(&a, 1.0).iter().all(|v| v.is_infinite()));
        // A parameter that changes no residual: NaN (no information), the other as alone.
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 0.0, 0.0, 4.0]);
        let hw = half_widths(&a, 1.0);
        assert!(hw[0].is_nan() && (hw[1] - 0.98).abs() < 1e-12, "{hw:?}");
    }
}
