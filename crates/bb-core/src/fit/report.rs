//! The fit report (FORMATS.md section 7) as typed structs. Fields are declared in the order
//! their keys sort, so the JSON is the same whether written from these structs or from a
//! `serde_json::Value` of them.

use super::residual::ResidTests;
use super::OutputMetric;
use crate::effects::EffectSpec;
use crate::scenario::file::PlantSpec;
use serde::Serialize;
use std::collections::BTreeMap;

/// Values of an effect's (or the plant's) fitted parameters, by key.
pub type Params = BTreeMap<String, f64>;

/// 95 % intervals by key (`None` where the Jacobian gave none).
pub type Intervals = BTreeMap<String, Option<[f64; 2]>>;

/// `bb fit`'s report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitReport {
    /// Error metric per output of the fitted model.
    pub after: BTreeMap<String, OutputMetric>,
    /// Error metric per output of the declared model.
    pub before: BTreeMap<String, OutputMetric>,
    /// BIC of the declared and the fitted model.
    pub bic: Bic,
    /// The discovery stage beyond the catalogue (absent when it did not run).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub discovery: Option<super::discover::Discovery>,
    /// The effects added, in the order they were found.
    pub effects: Vec<FoundEffect>,
    /// Prediction horizon (s).
    pub horizon_s: f64,
    /// How each window's initial state is obtained.
    pub initial_state_method: String,
    /// File name of the manifest.
    pub manifest: String,
    /// The fitted model in scenario syntax.
    pub model: Model,
    /// The uncertain plant parameters (`[fit] uncertain`), if any.
    pub plant_parameters: Option<PlantParameters>,
    /// Candidates of the last round, which did not lower BIC enough.
    pub rejected: Vec<Rejected>,
    /// Effects taken out again by the backward step: an earlier one once later ones made it
    /// redundant, or the newest once the earlier effects refitted jointly explained its gain.
    pub removed: Vec<Removed>,
    /// Residual tests of the declared and the fitted model, per output.
    pub residual_tests: ResidualTests,
    /// Every candidate of every accepted round.
    pub tried: Vec<Tried>,
    /// Every step's model evaluated on a second log of the same rig (`bb fit --validate`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub validation: Option<Validation>,
    /// What looked wrong in the log without being an error (units), as `bb fit` printed it.
    pub warnings: Vec<String>,
    /// Noise scale weighting each output's residuals.
    pub weights: BTreeMap<String, f64>,
    /// The simulation work the search took (not its time, which depends on the machine).
    pub work: Work,
}

/// The simulation work of a search ([`super::predict::WorkCount`]), the same on every run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Work {
    /// Right-hand-side evaluations of those simulations.
    pub rhs_evaluations: u64,
    /// Window simulations run (each from one initial state, to its end or until given up).
    pub window_simulations: u64,
}

/// Every step's model on a validation log (not used by the fit).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Validation {
    /// Prediction horizon (s), the fit's.
    pub horizon_s: f64,
    /// The validation log's manifest.
    pub manifest: String,
    /// The declared model, then (with `[fit] uncertain`) the fitted plant, then the model after
    /// each added effect, with that step's joint fit.
    pub steps: Vec<ValidationStep>,
}

/// One step's model on the validation log.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ValidationStep {
    /// The model's effects (declared ones first).
    pub effects: Vec<String>,
    /// `declared`, `uncertain plant parameters`, then the step's added effects, `+ KIND + KIND2`
    /// (a step the backward step took lists what is left)
    pub label: String,
    /// Error metric per output on the validation log.
    pub metrics: BTreeMap<String, OutputMetric>,
    /// Weighted sum of squared prediction errors on the validation log (the fit's cost).
    pub weighted_cost: f64,
}

/// BIC of the declared and the fitted model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Bic {
    /// Declared model.
    pub declared: f64,
    /// Fitted model.
    pub fitted: f64,
    /// Number of weighted residuals.
    pub n_residuals: usize,
}

/// An effect the loop added.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FoundEffect {
    /// 95 % intervals of its parameters.
    pub ci95: Intervals,
    /// Kinds within the confusable BIC margin of it in its round.
    pub confusable_with: Vec<String>,
    /// BIC change when it was added (with the joint refit).
    pub delta_bic: f64,
    /// The physical signal, the signature correlation and delta BIC, in words.
    pub evidence: String,
    /// `kind` in the catalogue.
    pub kind: String,
    /// Its fitted parameters (final joint fit).
    pub params: Params,
}

/// A candidate of the last round.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Rejected {
    /// 95 % intervals of its parameters (unclipped; `None` where the Jacobian gave none).
    pub ci95: Intervals,
    /// Blocked cross-validated cost minus the earlier model's cost (weighted squares;
    /// negative: it predicts held-out blocks better).
    pub cv_delta: f64,
    /// BIC change it would have brought.
    pub delta_bic: f64,
    /// Whether some parameter's 95 % interval excludes its neutral value.
    pub excludes_neutral: bool,
    /// The earlier effect it was fitted in place of (terms its removal leaves in the
    /// residual), if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub in_place_of: Option<String>,
    /// `kind`.
    pub kind: String,
    /// Its fitted parameters.
    pub params: Params,
    /// Why it was not added.
    pub reason: String,
    /// Correlation of the declared residual with its signature.
    pub signature_r: f64,
}

/// An effect the backward step took out again.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Removed {
    /// BIC change of taking it out (the rest refitted jointly; below the margin an effect
    /// must bring to be added); for an effect exchanged for a rival (`reason` "exchanged
    /// for ..."), the BIC change of the exchange (below minus the margin).
    pub delta_bic: f64,
    /// `kind`.
    pub kind: String,
    /// Its parameters when it was taken out.
    pub params: Params,
    /// Why it was taken out.
    pub reason: String,
    /// The round after which it was taken out.
    pub round: usize,
}

/// A candidate of an accepted round.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Tried {
    /// 95 % intervals of its parameters (unclipped; `None` where the Jacobian gave none).
    pub ci95: Intervals,
    /// Blocked cross-validated cost minus the earlier model's cost (weighted squares;
    /// negative: it predicts held-out blocks better).
    pub cv_delta: f64,
    /// BIC change it brought.
    pub delta_bic: f64,
    /// Whether some parameter's 95 % interval excludes its neutral value.
    pub excludes_neutral: bool,
    /// The earlier effect it was fitted in place of (terms its removal leaves in the
    /// residual), if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub in_place_of: Option<String>,
    /// `kind`.
    pub kind: String,
    /// Its fitted parameters.
    pub params: Params,
    /// The round (1 = first effect added).
    pub round: usize,
    /// Correlation of the declared residual with its signature.
    pub signature_r: f64,
}

/// The fitted model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Model {
    /// Declared effects, then the added ones.
    pub effect: Vec<EffectSpec>,
    /// The plant (uncertain parameters set).
    pub plant: PlantSpec,
}

/// The uncertain plant parameters.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlantParameters {
    /// 95 % intervals.
    pub ci95: Intervals,
    /// Fitted values.
    pub params: Params,
}

/// Residual tests per output.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ResidualTests {
    /// Of the fitted model.
    pub after: BTreeMap<String, ResidTests>,
    /// Of the declared model.
    pub before: BTreeMap<String, ResidTests>,
}
