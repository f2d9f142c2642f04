//! Measured-data manifests and their logs (FORMATS.md section 5).
//!
//! A manifest declares a rig's nominal model next to a CSV log; the log may hold effects the
//! manifest does not declare. Every problem with either file is a [`DataError`] naming the
//! file, the line and the column.

use crate::error::{DataError, Error, Result, ScenarioError};
use crate::rig::Rig;
use crate::scenario::file::{ControllerSpec, EffectSpec, PlantSpec, SensorsSpec};
use crate::scenario::resolve::{resolve_effects, resolve_plant, Sensors};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// `[data]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DataSpec {
    /// CSV file, relative to the manifest (may be left out when the data is given in
    /// memory: [`MeasuredData::from_manifest_text`]).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub file: String,
    /// Column of the time stamps (s); omit it and give `sample_time`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_column: Option<String>,
    /// Sample time (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sample_time: Option<f64>,
}

/// `[signals]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SignalsSpec {
    /// Column of the input actually commanded.
    pub input: String,
    /// Column of the reference (optional).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<String>,
    /// State name -> column.
    pub outputs: BTreeMap<String, String>,
}

/// `uncertain = { KEY = [lo, hi], ... }`, each bound pair exactly two numbers.
fn bounds_map<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> std::result::Result<Option<BTreeMap<String, [f64; 2]>>, D::Error> {
    #[derive(Deserialize)]
    struct Two(#[serde(deserialize_with = "crate::scenario::file::exactly_two")] [f64; 2]);
    let m: Option<BTreeMap<String, Two>> = Option::deserialize(d)?;
    Ok(m.map(|m| m.into_iter().map(|(k, v)| (k, v.0)).collect()))
}

/// `[fit]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitSpec {
    /// Windowed prediction horizon (s).
    pub horizon_s: f64,
    /// Effect kinds to try (default: every kind of the catalogue that applies to the plant).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub candidates: Option<Vec<String>>,
    /// Plant parameters known only within bounds, fitted with the effects:
    /// `uncertain = { J = [0.1, 0.2], input_gain = [0.4, 0.6] }`.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "bounds_map"
    )]
    pub uncertain: Option<BTreeMap<String, [f64; 2]>>,
}

/// A whole manifest file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ManifestFile {
    /// `[data]`.
    pub data: DataSpec,
    /// `[signals]`.
    pub signals: SignalsSpec,
    /// `[plant]`.
    pub plant: PlantSpec,
    /// `[[effect]]`: effects already known for this rig.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub effect: Vec<EffectSpec>,
    /// `[controller]`: the controller that ran (not needed by the open-loop prediction).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controller: Option<ControllerSpec>,
    /// `[sensors]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensors: Option<SensorsSpec>,
    /// `[fit]`.
    pub fit: FitSpec,
}

/// One measured output.
#[derive(Debug, Clone, PartialEq)]
pub struct Output {
    /// State name (`x`, `alpha`).
    pub name: String,
    /// Index of the state in the plant.
    pub index: usize,
    /// What the output measures (ball position or beam angle), whatever the family calls it;
    /// `None` for an output that is not a position.
    pub role: Option<crate::plant::Role>,
    /// Column in the CSV.
    pub column: String,
    /// Samples.
    pub values: Vec<f64>,
    /// Noise scale used to weight this output's residuals (std of noise and quantisation,
    /// from `[sensors]`, or estimated from the data when not declared).
    pub sigma: f64,
}

/// A validated manifest with its log.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasuredData {
    /// Manifest path as given.
    pub manifest: PathBuf,
    /// The parsed manifest.
    pub file: ManifestFile,
    /// The declared rig (plant + declared effects).
    pub rig: Rig,
    /// Sample time (s).
    pub ts: f64,
    /// Time stamps (s).
    pub t: Vec<f64>,
    /// The commanded input.
    pub u: Vec<f64>,
    /// The reference, if logged.
    pub reference: Option<Vec<f64>>,
    /// Measured outputs, in the plant's state order.
    pub outputs: Vec<Output>,
    /// Declared sensor noise and quantisation.
    pub sensors: Sensors,
    /// `[fit] horizon_s`.
    pub horizon_s: f64,
    /// What looks wrong but is not an error, e.g. a position beyond the beam's end (a log in
    /// mm?), in words naming the signal.
    pub warnings: Vec<String>,
}

/// Warnings about the units of the logged positions: a ball beyond the beam's end or a beam
/// angle beyond a quarter turn is not this rig; the likely unit is named.
fn unit_warnings(rig: &Rig, outputs: &[Output]) -> Vec<String> {
    let mut w = Vec::new();
    for o in outputs {
        let peak = o.values.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        match o.role {
            Some(crate::plant::Role::Ball) => {
                let lim = rig.plant.x_limit();
                if lim.is_finite() && peak > 1.05 * lim {
                    let unit = if peak > 100.0 * lim {
                        " (in mm? the model is in m)"
                    } else if peak > 10.0 * lim {
                        " (in cm? the model is in m)"
                    } else {
                        ""
                    };
                    w.push(format!(
                        "signals.outputs.{}: |{}| reaches {peak} m, beyond the beam's end at {lim} m{unit}",
                        o.name, o.column
                    ));
                }
            }
            Some(crate::plant::Role::Beam) if peak > std::f64::consts::FRAC_PI_2 => {
                w.push(format!(
                    "signals.outputs.{}: |{}| reaches {peak} rad, beyond a quarter turn (in degrees? the model is in rad)",
                    o.name, o.column
                ));
            }
            _ => {}
        }
    }
    w
}

fn data_err(
    file: &str,
    line: Option<usize>,
    column: Option<&str>,
    message: impl Into<String>,
) -> Error {
    Error::Data(DataError::Invalid {
        file: file.to_string(),
        line,
        column: column.map(str::to_string),
        message: message.into(),
    })
}

/// Re-attribute a validation error of the manifest's sections to the manifest file.
fn in_manifest(name: &str, e: Error) -> Error {
    match e {
        Error::Scenario(ScenarioError::Invalid { path, message }) => {
            data_err(name, None, None, format!("{path}: {message}"))
        }
        other => other,
    }
}

/// Noise scale of a signal estimated from its second differences (robust to smooth motion):
/// for white noise of std s, the second difference has std s sqrt(6).
fn noise_from_data(v: &[f64]) -> f64 {
    if v.len() < 3 {
        return 0.0;
    }
    let mut d: Vec<f64> = v
        .windows(3)
        .map(|w| (w[2] - 2.0 * w[1] + w[0]).abs())
        .collect();
    d.sort_by(f64::total_cmp);
    // Median absolute value of a zero-mean Gaussian is 0.6745 of its std.
    d[d.len() / 2] / 0.6745 / 6f64.sqrt()
}

/// The `wanted` columns of a CSV log, in order; every cell a finite number.
fn read_csv_columns(csv_path: &Path, cname: &str, wanted: &[String]) -> Result<Vec<Vec<f64>>> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .from_path(csv_path)
        .map_err(|e| match e.into_kind() {
            csv::ErrorKind::Io(source) => Error::Io {
                path: cname.to_string(),
                source,
            },
            other => data_err(cname, None, None, format!("{other:?}")),
        })?;
    let headers: Vec<String> = rdr
        .headers()
        .map_err(|e| data_err(cname, Some(1), None, e.to_string()))?
        .iter()
        .map(str::to_string)
        .collect();
    if headers.iter().all(|h| h.is_empty()) {
        return Err(data_err(
            cname,
            Some(1),
            None,
            format!(
                "the log is empty: no header line (the manifest names the columns {})",
                wanted.join(", ")
            ),
        ));
    }
    let index: Vec<usize> = wanted
        .iter()
        .map(|c| {
            headers.iter().position(|h| h == c).ok_or_else(|| {
                data_err(
                    cname,
                    Some(1),
                    Some(c),
                    format!("missing column (the header has: {})", headers.join(", ")),
                )
            })
        })
        .collect::<Result<_>>()?;
    let mut columns: Vec<Vec<f64>> = vec![Vec::new(); wanted.len()];
    for (row, rec) in rdr.records().enumerate() {
        let line = row + 2;
        let rec = rec.map_err(|e| data_err(cname, Some(line), None, e.to_string()))?;
        for (j, (cn, ci)) in wanted.iter().zip(&index).enumerate() {
            let cell = rec
                .get(*ci)
                .ok_or_else(|| data_err(cname, Some(line), Some(cn), "missing cell (short row)"))?;
            let v: f64 = cell.parse().map_err(|_| {
                data_err(
                    cname,
                    Some(line),
                    Some(cn),
                    format!("not a number: \"{cell}\""),
                )
            })?;
            if !v.is_finite() {
                return Err(data_err(
                    cname,
                    Some(line),
                    Some(cn),
                    format!("not a finite number: {cell}"),
                ));
            }
            columns[j].push(v);
        }
    }
    Ok(columns)
}

/// The `wanted` columns of a log held in memory, in order: every one present, all of one
/// length, every value finite.
fn memory_columns(
    map: &BTreeMap<String, Vec<f64>>,
    cname: &str,
    wanted: &[String],
) -> Result<Vec<Vec<f64>>> {
    let have: Vec<&str> = map.keys().map(String::as_str).collect();
    let mut columns = Vec::with_capacity(wanted.len());
    for c in wanted {
        let v = map.get(c).ok_or_else(|| {
            data_err(
                cname,
                None,
                Some(c),
                format!("missing column (the data has: {})", have.join(", ")),
            )
        })?;
        if let Some(first) = columns.first().map(|f: &Vec<f64>| f.len()) {
            if v.len() != first {
                return Err(data_err(
                    cname,
                    None,
                    Some(c),
                    format!(
                        "{} samples, but column \"{}\" has {first}: the columns of a log have one length",
                        v.len(),
                        wanted[0]
                    ),
                ));
            }
        }
        if let Some((k, x)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            return Err(data_err(
                &format!("{cname} row {k}"),
                None,
                Some(c),
                format!("not a finite number: {x}"),
            ));
        }
        columns.push(v.clone());
    }
    Ok(columns)
}

impl MeasuredData {
    /// Load a manifest and its log, checking everything listed in FORMATS.md section 5.
    pub fn load(manifest: &Path) -> Result<MeasuredData> {
        let name = manifest.display().to_string();
        let text = std::fs::read_to_string(manifest).map_err(|source| Error::Io {
            path: name.clone(),
            source,
        })?;
        MeasuredData::from_manifest_text(&text, manifest, None)
    }

    /// A manifest given as TOML text, with its log either in the CSV its `[data] file` names
    /// (relative to `manifest`'s folder; `columns` = `None`) or in memory: `columns` maps each
    /// column name of `[signals]` (and `[data] time_column`) to its samples, and `[data] file`
    /// may be left empty. `manifest` names the manifest in messages (`<manifest>` for one that
    /// is not a file). Checked exactly as [`MeasuredData::load`] checks a file: a missing
    /// column, columns of different lengths, a non-finite value or a gap in the time stamps is
    /// an error naming the column and the row.
    pub fn from_manifest_text(
        text: &str,
        manifest: &Path,
        columns: Option<&BTreeMap<String, Vec<f64>>>,
    ) -> Result<MeasuredData> {
        let name = manifest.display().to_string();
        let text = text.to_string();
        let file: ManifestFile = toml::from_str(&text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].lines().count().max(1));
            data_err(&name, line, None, e.message().trim_end().to_string())
        })?;
        let plant = resolve_plant(&file.plant).map_err(|e| in_manifest(&name, e))?;
        let effects = resolve_effects(&plant, &file.effect).map_err(|e| in_manifest(&name, e))?;
        let rig = Rig { plant, effects };
        if let Some(c) = &file.controller {
            // The controller is not needed by the open-loop prediction, but a manifest that
            // declares one must declare a valid one.
            crate::controller::resolve_controller(c, &rig).map_err(|e| in_manifest(&name, e))?;
        }
        let horizon_s = crate::error::check_positive("fit.horizon_s", file.fit.horizon_s)
            .map_err(|e| in_manifest(&name, e.into()))?;
        // `[fit] candidates`: every name a kind of the catalogue (or registered) that the fit
        // can try on this rig; a typo would otherwise try nothing and report "no effect".
        for (i, k) in file.fit.candidates.iter().flatten().enumerate() {
            let field = format!("fit.candidates[{i}]");
            let Some(kind) = crate::effects::EffectKind::from_name(k) else {
                let known: Vec<&str> = crate::effects::EffectKind::all()
                    .iter()
                    .map(|k| k.name())
                    .collect();
                return Err(data_err(
                    &name,
                    None,
                    None,
                    format!(
                        "{field}: unknown effect kind \"{k}\" (known: {})",
                        known.join(", ")
                    ),
                ));
            };
            if let Err(why) = kind.def().applies_to(&rig.plant) {
                return Err(data_err(
                    &name,
                    None,
                    None,
                    format!("{field}: \"{k}\" cannot be tried on this plant: {why}"),
                ));
            }
            if file.effect.iter().any(|e| e.kind == kind) {
                return Err(data_err(&name, None, None, format!("{field}: \"{k}\" is already declared in [[effect]]: it is part of the model, not a candidate")));
            }
        }
        let sensors = match &file.sensors {
            None => Sensors::default(),
            Some(ss) => {
                let c = |p: &str, v: Option<f64>| -> Result<f64> {
                    crate::error::check_sensor_level(p, v.unwrap_or(0.0))
                        .map_err(|e| in_manifest(&name, e.into()))
                };
                Sensors {
                    x_quantum: c("sensors.x_quantum", ss.x_quantum)?,
                    alpha_quantum: c("sensors.alpha_quantum", ss.alpha_quantum)?,
                    x_noise_std: c("sensors.x_noise_std", ss.x_noise_std)?,
                    alpha_noise_std: c("sensors.alpha_noise_std", ss.alpha_noise_std)?,
                    seed: ss.seed.unwrap_or(0),
                }
            }
        };
        if let Some(ts) = file.data.sample_time {
            crate::error::check_positive("data.sample_time", ts)
                .map_err(|e| in_manifest(&name, e.into()))?;
        }
        if file.data.time_column.is_none() && file.data.sample_time.is_none() {
            return Err(data_err(
                &name,
                None,
                None,
                "data: give time_column or sample_time",
            ));
        }
        let names = plant.state_names();
        for state in file.signals.outputs.keys() {
            if !names.contains(&state.as_str()) {
                return Err(data_err(
                    &name,
                    None,
                    None,
                    format!(
                        "signals.outputs: \"{state}\" is not a state of plant \"{}\" (states: {})",
                        plant.family(),
                        names.join(", ")
                    ),
                ));
            }
        }
        if file.signals.outputs.is_empty() {
            return Err(data_err(
                &name,
                None,
                None,
                "signals.outputs: at least one measured state is needed",
            ));
        }

        // The log's columns: the wanted names in order (time, input, reference, outputs).
        let mut wanted: Vec<String> = Vec::new();
        if let Some(tc) = &file.data.time_column {
            wanted.push(tc.clone());
        }
        wanted.push(file.signals.input.clone());
        if let Some(rc) = &file.signals.reference {
            wanted.push(rc.clone());
        }
        let mut out_cols: Vec<(String, usize, String)> = Vec::new();
        for (state, c) in &file.signals.outputs {
            out_cols.push((
                state.clone(),
                plant
                    .state_names()
                    .iter()
                    .position(|n| n == state)
                    .unwrap_or(0),
                c.clone(),
            ));
            wanted.push(c.clone());
        }
        let (cname, mut columns, line_of) = match columns {
            None => {
                if file.data.file.trim().is_empty() {
                    return Err(data_err(
                        &name,
                        None,
                        None,
                        "data.file: missing (name the CSV log, or pass the data in memory)",
                    ));
                }
                let csv_path = manifest
                    .parent()
                    .unwrap_or(Path::new("."))
                    .join(&file.data.file);
                let cname = csv_path.display().to_string();
                let cols = read_csv_columns(&csv_path, &cname, &wanted)?;
                // Row k of the data is line k + 2 of the file (after the header).
                (cname, cols, 2usize)
            }
            Some(map) => {
                let cname = "<data>".to_string();
                (cname.clone(), memory_columns(map, &cname, &wanted)?, 0usize)
            }
        };
        // Where row k (0-based) is: a line of the CSV, or a row of the data in memory.
        let at = |k: usize| -> (String, Option<usize>) {
            if line_of == 0 {
                (format!("{cname} row {k}"), None)
            } else {
                (cname.clone(), Some(k + line_of))
            }
        };
        let n = columns[0].len();
        let mut idx = 0;
        let (t, ts) = if let Some(tc) = &file.data.time_column {
            let t = std::mem::take(&mut columns[0]);
            idx = 1;
            if n < 2 {
                return Err(data_err(&cname, None, None, format!("only {n} samples")));
            }
            let span = t[n - 1] - t[0];
            let ts_est = span / (n - 1) as f64;
            for k in 1..n {
                if t[k] <= t[k - 1] {
                    let (f, l) = at(k);
                    return Err(data_err(
                        &f,
                        l,
                        Some(tc),
                        format!(
                            "time stamp {} does not increase (previous {})",
                            t[k],
                            t[k - 1]
                        ),
                    ));
                }
            }
            let ts = file.data.sample_time.unwrap_or(ts_est);
            for k in 1..n {
                let dt = t[k] - t[k - 1];
                if (dt - ts).abs() > 0.01 * ts {
                    let (f, l) = at(k);
                    return Err(data_err(
                        &f,
                        l,
                        Some(tc),
                        format!("irregular time stamps: step {dt} s from {} to {} (sample time {ts} s, 1 % jitter allowed): a gap in the log?", t[k - 1], t[k]),
                    ));
                }
            }
            if (ts_est - ts).abs() > 0.01 * ts {
                return Err(data_err(
                    &cname,
                    None,
                    Some(tc),
                    format!(
                        "mean sample interval {ts_est} s differs from data.sample_time = {ts} s"
                    ),
                ));
            }
            (t, ts)
        } else {
            let ts = file.data.sample_time.unwrap_or(1.0);
            ((0..n).map(|k| k as f64 * ts).collect(), ts)
        };
        let u = std::mem::take(&mut columns[idx]);
        idx += 1;
        let reference = if file.signals.reference.is_some() {
            idx += 1;
            Some(std::mem::take(&mut columns[idx - 1]))
        } else {
            None
        };
        let mut outputs = Vec::new();
        for (state, index, column) in out_cols {
            let values = std::mem::take(&mut columns[idx]);
            idx += 1;
            let role = plant.role_of(index);
            let (q, s) = match role {
                Some(crate::plant::Role::Ball) => (sensors.x_quantum, sensors.x_noise_std),
                _ => (sensors.alpha_quantum, sensors.alpha_noise_std),
            };
            let declared = (s * s + q * q / 12.0).sqrt();
            let sigma = if declared > 0.0 {
                declared
            } else {
                noise_from_data(&values)
            };
            let sigma = if sigma > 0.0 { sigma } else { 1e-9 };
            outputs.push(Output {
                name: state,
                index,
                role,
                column,
                values,
                sigma,
            });
        }
        outputs.sort_by_key(|o| o.index);
        let per = (horizon_s / ts).round() as usize;
        if per < 2 {
            return Err(data_err(
                &name,
                None,
                None,
                format!("fit.horizon_s = {horizon_s} s is shorter than two samples ({ts} s)"),
            ));
        }
        if n < per.saturating_mul(2) {
            return Err(data_err(&cname, None, None, format!("{n} samples: fewer than two horizons of {per} samples (fit.horizon_s = {horizon_s} s)")));
        }
        let warnings = unit_warnings(&rig, &outputs);
        Ok(MeasuredData {
            manifest: manifest.to_path_buf(),
            file,
            rig,
            ts,
            t,
            u,
            reference,
            outputs,
            sensors,
            horizon_s,
            warnings,
        })
    }

    /// The same data with another prediction horizon (checked like `[fit] horizon_s`).
    pub fn with_horizon(mut self, horizon_s: f64) -> Result<MeasuredData> {
        self.check_horizon(horizon_s)?;
        self.horizon_s = horizon_s;
        self.file.fit.horizon_s = horizon_s;
        Ok(self)
    }

    /// Whether windows of `horizon_s` fit this log: at least 2 samples each, 2 windows.
    pub fn check_horizon(&self, horizon_s: f64) -> Result<()> {
        let name = self.manifest.display().to_string();
        crate::error::check_positive("fit.horizon_s", horizon_s)
            .map_err(|e| in_manifest(&name, e.into()))?;
        let per = (horizon_s / self.ts).round() as usize;
        if per < 2 || self.t.len() < per.saturating_mul(2) {
            return Err(data_err(&name, None, None, format!("horizon {horizon_s} s: needs at least 2 samples per window and 2 windows ({} samples at {} s)", self.t.len(), self.ts)));
        }
        Ok(())
    }

    /// [`MeasuredData::load`], then [`MeasuredData::with_horizon`] when a horizon is given
    /// (`bb fit --horizon`, `bbcore.fit(horizon_s=...)`).
    pub fn load_with_horizon(manifest: &Path, horizon_s: Option<f64>) -> Result<MeasuredData> {
        let data = MeasuredData::load(manifest)?;
        match horizon_s {
            Some(h) => data.with_horizon(h),
            None => Ok(data),
        }
    }

    /// The CSV log the manifest names (its `[data] file`, relative to the manifest).
    pub fn csv_path(&self) -> PathBuf {
        self.manifest
            .parent()
            .unwrap_or(Path::new("."))
            .join(&self.file.data.file)
    }

    /// The measured output of `role`, if logged.
    pub fn output(&self, role: crate::plant::Role) -> Option<&Output> {
        self.outputs.iter().find(|o| o.role == Some(role))
    }

    /// Samples per prediction window.
    pub fn window_len(&self, horizon_s: f64) -> usize {
        (horizon_s / self.ts).round() as usize
    }

    /// First sample of every whole prediction window of `horizon_s` (consecutive windows;
    /// a tail shorter than a window is left out).
    pub fn window_starts(&self, horizon_s: f64) -> Vec<usize> {
        let per = self.window_len(horizon_s).max(1);
        let n = self.t.len();
        (0..)
            .map(|w| w * per)
            .take_while(|s| s + per <= n)
            .collect()
    }
}
