//! `bb reproduce`: the papers' reproducible numbers, paper versus ours (FORMATS.md section 9).
//!
//! Every row runs shipped scenario files (`scenarios/`) and compares with the paper's number;
//! the independent reference (`../shared/reference/reference.json`) supplies the paper values
//! and the tolerances it used, so the two implementations are checked against each other.
//! A claim that does not reproduce is a `differs` row with our number and the reason; no
//! model is tuned to force a match.

use bb_core::analysis::{summarize, Summary};
use bb_core::describing_function::analyse;
use bb_core::error::{Error, Result};
use bb_core::scenario::Scenario;
use bb_core::sim::{simulate, SimResponse};
use bb_core::sweep::{sweep, threshold, Draw, Plan, SweepOptions, SweepParam};
use serde::Serialize;
use serde_json::{json, Value};
use std::ops::ControlFlow;
use std::path::Path;

/// One row of `reproduce.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// Key path of the item in the reference (`he2007.a_Kd2_pole_placement`).
    pub id: String,
    /// What is compared.
    pub quantity: String,
    /// The paper's value.
    pub paper: Value,
    /// Ours.
    pub ours: Value,
    /// Unit.
    pub unit: String,
    /// Tolerance of the comparison.
    pub tolerance: String,
    /// `match`, `differs` or `not-reproducible`.
    pub status: String,
    /// Assumptions and reasons.
    pub note: String,
}

/// A run kept for a figure.
pub struct Figure {
    /// File stem of the plot.
    pub name: String,
    /// Caption.
    pub caption: String,
    /// The scenario.
    pub scenario: Scenario,
    /// Its run.
    pub run: SimResponse,
    /// Its summary.
    pub summary: Summary,
}

/// Everything `bb reproduce` produces.
pub struct Reproduction {
    /// The rows.
    pub rows: Vec<Row>,
    /// Runs behind the figure-like results.
    pub figures: Vec<Figure>,
    /// The describing-function analyses (K_d1, K_d2) for Nyquist plots.
    pub nyquist: Vec<(String, bb_core::describing_function::DfReport)>,
    /// Several runs on one plot (Fig. 5 of Gordillo, the Wen Yu PD variants).
    pub overlays: Vec<Overlay>,
    /// Reference items not run, with the reason.
    pub skipped: Vec<(String, String)>,
}

/// Curves of several runs on shared axes.
pub struct Overlay {
    /// File stem of the plot.
    pub name: String,
    /// Caption.
    pub caption: String,
    /// Panels: (title, y label, curves).
    pub panels: Vec<(String, String, Vec<Curve>)>,
}

/// One curve of an [`Overlay`]: (label, t, y).
pub type Curve = (String, Vec<f64>, Vec<f64>);

fn status(ok: bool) -> String {
    if ok { "match" } else { "differs" }.to_string()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

fn get<'a>(v: &'a Value, path: &str) -> &'a Value {
    path.split('.').fold(v, |acc, k| &acc[k])
}

/// Run every reproducible item whose plant family the engine has.
mod gordillo;
mod he2007;
mod report;
mod wenyu;

pub use report::report_markdown;

/// Run every reproducible item whose plant family the engine has.
pub fn reproduce(
    scenarios: &Path,
    reference: &Value,
    progress: &mut dyn FnMut(&str),
) -> Result<Reproduction> {
    let load = |n: &str| -> Result<Scenario> { Scenario::load(&scenarios.join(n)) };
    let mut rows = Vec::new();
    let mut figures = Vec::new();
    let mut nyquist = Vec::new();
    he2007::rows(
        &load,
        reference,
        progress,
        &mut rows,
        &mut figures,
        &mut nyquist,
    )?;
    let mut overlays = Vec::new();
    gordillo::rows(
        &load,
        reference,
        progress,
        &mut rows,
        &mut figures,
        &mut overlays,
    )?;
    wenyu::rows(
        &load,
        reference,
        progress,
        &mut rows,
        &mut figures,
        &mut overlays,
    )?;

    // Every reference item with a reproduced value is a row; list any that is not.
    let mut skipped = Vec::new();
    for family in ["he2007", "gordillo2002", "wenyu"] {
        if let Some(obj) = reference[family].as_object() {
            for k in obj.keys().filter(|k| !k.starts_with('_')) {
                let id = format!("{family}.{k}");
                let nested = get(reference, &id).as_object().is_some_and(|o| {
                    !o.contains_key("reproduced")
                        && o.values().any(|v| v.get("reproduced").is_some())
                });
                let has = !get(reference, &id)["reproduced"].is_null();
                let covered = rows
                    .iter()
                    .any(|r| r.id == id || r.id.starts_with(&format!("{id}.")));
                if (has || nested) && !covered {
                    skipped.push((id, "no row for this item yet".to_string()));
                }
            }
        }
    }
    Ok(Reproduction {
        rows,
        figures,
        overlays,
        nyquist,
        skipped,
    })
}

fn law_of(sc: &Scenario, run: &SimResponse) -> Value {
    bb_core::analysis::law_summary(sc, run)
        .and_then(|l| serde_json::to_value(l).ok())
        .unwrap_or(Value::Null)
}

pub(crate) fn f(v: &Value, k: &str) -> f64 {
    v[k].as_f64().unwrap_or(f64::NAN)
}

/// Time after which the state norm stays below 1 % of its initial value (momenta
/// coordinates, as the reference measures it).
pub(crate) fn t_1pct(run: &SimResponse, l: f64) -> Option<f64> {
    let n = run.time.len();
    let norm = |k: usize| {
        let (q1, q1d, q2, q2d) = (
            run.states[0][k],
            run.states[1][k],
            run.states[2][k],
            run.states[3][k],
        );
        let p2 = (l * l + q1 * q1) * q2d;
        (q1 * q1 + q2 * q2 + q1d * q1d + p2 * p2).sqrt()
    };
    let n0 = norm(0).max(1e-12);
    let last = (0..n).rev().find(|&k| norm(k) > 0.01 * n0)?;
    (last + 1 < n).then(|| run.time[last + 1])
}

pub(crate) type Load<'a> = dyn Fn(&str) -> Result<Scenario> + 'a;
