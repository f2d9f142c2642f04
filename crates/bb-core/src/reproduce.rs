//! `bb reproduce`: the papers' reproducible numbers, paper versus ours (FORMATS.md section 9).
//!
//! Every row runs shipped scenario files (`scenarios/`) and compares with the paper's number;
//! the independent reference (`../shared/reference/reference.json`) supplies the paper values
//! and the tolerances it used, so the two implementations are checked against each other.
//! A claim that does not reproduce is a `differs` row with our number and the reason; no
//! model is tuned to force a match.

use crate::analysis::{summarize, Summary};
use crate::describing_function::analyse;
use crate::error::{Error, Result};
use crate::scenario::Scenario;
use crate::sim::{simulate, SimResponse};
use crate::sweep::{sweep, threshold, Draw, Plan, SweepOptions, SweepParam};
use serde::Serialize;
use serde_json::{json, Value};
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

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
    pub nyquist: Vec<(String, crate::describing_function::DfReport)>,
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
pub fn reproduce(
    scenarios: &Path,
    reference: &Value,
    progress: &mut dyn FnMut(&str),
) -> Result<Reproduction> {
    let load = |n: &str| -> Result<Scenario> { Scenario::load(&scenarios.join(n)) };
    let mut rows = Vec::new();
    let mut figures = Vec::new();
    let mut nyquist = Vec::new();
    let he = &reference["he2007"];

    // Gains.
    for (id, file, key) in [
        (
            "he2007.a_Kd2_pole_placement",
            "he2007_kd2_backlash.toml",
            "a_Kd2_pole_placement",
        ),
        (
            "he2007.a_Kd1_design_poles_found",
            "he2007_kd1_poles_backlash.toml",
            "a_Kd1_design_poles_found",
        ),
    ] {
        progress(id);
        let sc = load(file)?;
        let k = sc
            .controller_info
            .as_ref()
            .map(|c| c.k.clone())
            .unwrap_or_default();
        let paper: Vec<f64> = he[key]["paper"]
            .as_array()
            .map(|a| a.iter().filter_map(|v| v.as_f64()).collect())
            .unwrap_or_default();
        let worst = k
            .iter()
            .zip(&paper)
            .map(|(a, b)| rel(*a, *b))
            .fold(0.0, f64::max);
        let poles = sc
            .controller_info
            .as_ref()
            .and_then(|c| c.design_poles_s.clone())
            .unwrap_or_default();
        rows.push(Row {
            id: id.into(),
            quantity: "state-feedback gain K".into(),
            paper: json!(paper),
            ours: json!(k.iter().map(|v| (v * 1e5).round() / 1e5).collect::<Vec<_>>()),
            unit: "-".into(),
            tolerance: "relative 1e-5 per entry".into(),
            status: status(worst < 1e-5 && k.len() == paper.len()),
            note: format!(
                "designed from continuous poles {} (z = exp(s Ts), Ts = 0.05 s), exact ZOH, Ackermann; g = 9.8, J = Iw, input_gain = 0.49, x measured so that positive alpha accelerates the ball toward +x; worst relative difference {worst:.1e}",
                poles.iter().map(|p| if p.im == 0.0 { format!("{}", p.re) } else { format!("{}{:+}j", p.re, p.im) }).collect::<Vec<_>>().join(", ")
            ),
        });
    }

    // Closed-loop eigenvalues of the printed gains.
    progress("he2007.b_closed_loop_eigs");
    {
        let s1 = load("he2007_kd1_backlash.toml")?;
        let s2 = load("he2007_kd2_backlash.toml")?;
        let p = |sc: &Scenario| -> Vec<[f64; 2]> {
            sc.controller_info
                .as_ref()
                .map(|c| {
                    c.closed_loop_poles_s
                        .iter()
                        .map(|z| [(z.re * 1e4).round() / 1e4, (z.im * 1e4).round() / 1e4])
                        .collect()
                })
                .unwrap_or_default()
        };
        let r1 = p(&s1);
        let want = [-1.0, -5.0001, -14.885, -15.116];
        let mut re: Vec<f64> = r1.iter().map(|z| z[0]).collect();
        re.sort_by(|a, b| b.total_cmp(a));
        let ok = re.iter().zip(want).all(|(a, b)| (a - b).abs() < 2e-3);
        rows.push(Row {
            id: "he2007.b_closed_loop_eigs".into(),
            quantity: "closed-loop poles of the printed gains (s = ln z / Ts)".into(),
            paper: json!("not printed"),
            ours: json!({ "Kd1": r1, "Kd2": p(&s2) }),
            unit: "rad/s".into(),
            tolerance: "2e-3 against the reference".into(),
            status: status(ok),
            note: "K_d1's designed double pole at -15 splits into -14.885 and -15.116 because the printed gain is rounded to 4 decimals".into(),
        });
    }

    // Limit cycles with pure backlash.
    let lc_row = |id: &str,
                  file: &str,
                  key: &str,
                  paper_match: bool,
                  note: &str,
                  figures: &mut Vec<Figure>,
                  fig: Option<(&str, &str)>|
     -> Result<Row> {
        let sc = load(file)?;
        let run = simulate(&sc)?;
        let s = summarize(&sc, &run);
        let lc = s.limit_cycle.clone().ok_or_else(|| {
            Error::Scenario(crate::error::invalid(file, "needs [analysis] limit_cycle"))
        })?;
        let w = lc.frequency_rad_s.unwrap_or(f64::NAN);
        let item = &he["c_hybrid_simulation"][key];
        let rref = &item["reproduced"];
        let (rw, rpp) = (
            rref["freq_rad_s"].as_f64().unwrap_or(f64::NAN),
            rref["pp_rad"].as_f64().unwrap_or(f64::NAN),
        );
        let (ok, tol) = if paper_match {
            let p = &item["paper"];
            (
                rel(w, p["freq_rad_s"].as_f64().unwrap_or(f64::NAN)) < 0.01
                    && rel(lc.peak_to_peak, p["pp_rad"].as_f64().unwrap_or(f64::NAN)) < 0.01,
                "1 % on frequency and peak-to-peak".to_string(),
            )
        } else {
            (false, "the paper claims no self-oscillation".to_string())
        };
        let row = Row {
            id: id.into(),
            quantity: "limit cycle of alpha (frequency, period, peak-to-peak)".into(),
            paper: item["paper"].clone(),
            ours: json!({ "freq_rad_s": w, "period_s": lc.period_s, "pp_rad": lc.peak_to_peak, "cycles": lc.cycles, "detected": lc.detected }),
            unit: "rad/s, s, rad".into(),
            tolerance: tol,
            status: status(ok && lc.detected),
            note: format!("{note}; reference (SciPy DOP853): {rw:.4} rad/s, {rpp:.5} rad; ours differs from it by {:.1e} and {:.1e} (relative)", rel(w, rw), rel(lc.peak_to_peak, rpp)),
        };
        if let Some((name, caption)) = fig {
            figures.push(Figure {
                name: name.into(),
                caption: caption.into(),
                scenario: sc,
                run,
                summary: s,
            });
        }
        Ok(row)
    };
    progress("he2007.c_hybrid_simulation.Kd1_backlash_limit_cycle");
    rows.push(lc_row(
        "he2007.c_hybrid_simulation.Kd1_backlash_limit_cycle",
        "he2007_kd1_backlash.toml",
        "Kd1_backlash_limit_cycle",
        true,
        "pure backlash a1 = 0.007, step 0 -> 0.1 m from rest, cycle on [40, 120] s, dopri5 rtol 1e-10 with located events",
        &mut figures,
        Some(("fig6_kd1_limit_cycle", "Fig. 6: K_d1 with backlash a1 = 0.007, the self-oscillation of the beam angle")),
    )?);
    progress("he2007.c_hybrid_simulation.Kd1_backlash_limit_cycle_rk4_crosscheck");
    {
        let mut r = lc_row(
            "he2007.c_hybrid_simulation.Kd1_backlash_limit_cycle_rk4_crosscheck",
            "he2007_kd1_backlash_rk4.toml",
            "Kd1_backlash_limit_cycle",
            true,
            "fixed-step RK4, dt = 0.5 ms, events located on the step's Hermite interpolant",
            &mut figures,
            None,
        )?;
        r.quantity = "limit cycle of alpha with fixed-step RK4".into();
        rows.push(r);
    }
    progress("he2007.c_hybrid_simulation.Kd2_backlash_limit_cycle");
    rows.push(lc_row(
        "he2007.c_hybrid_simulation.Kd2_backlash_limit_cycle",
        "he2007_kd2_backlash.toml",
        "Kd2_backlash_limit_cycle",
        false,
        "with pure backlash K_d2 oscillates too (the describing function predicts it as well); K_d2 can only help through how transients approach the deadzone region Omega",
        &mut figures,
        Some(("kd2_backlash_limit_cycle", "K_d2 with pure backlash: a limit cycle exists, against the paper's claim")),
    )?);

    // Square-wave runs with the deadzone region (Figs. 7-8).
    let pattern = |sc: &Scenario| -> Result<(String, SimResponse, Summary)> {
        let run = simulate(sc)?;
        let s = summarize(sc, &run);
        let p: String = s
            .segments
            .iter()
            .map(|g| if g.outcome == "settled" { 'S' } else { 'O' })
            .collect();
        Ok((p, run, s))
    };
    progress("he2007.c_hybrid_simulation.square_wave_deadzone_runs");
    {
        let runs = &he["c_hybrid_simulation"]["square_wave_deadzone_runs"]["runs"];
        let mut ours = serde_json::Map::new();
        let mut all = true;
        for (kname, file) in [
            ("Kd1", "he2007_kd1_deadzone_square.toml"),
            ("Kd2", "he2007_kd2_deadzone_square.toml"),
        ] {
            for a2 in [0.0065, 0.0064] {
                let sc = load(file)?.with_overrides(&[("effect.0.a2", toml::Value::Float(a2))])?;
                let (p, run, s) = pattern(&sc)?;
                let key = format!("{kname}_a2={a2:.4}_ref=error");
                all &= runs[&key]["pattern"].as_str() == Some(p.as_str());
                ours.insert(key.clone(), json!(p));
                if a2 == 0.0065 {
                    figures.push(Figure {
                        name: format!("fig{}_{}_deadzone_square", if kname == "Kd1" { 7 } else { 8 }, kname.to_lowercase()),
                        caption: format!("{kname} with backlash + deadzone (a2 = 0.0065), square wave +-0.1 m of period 40 s: {p}"),
                        scenario: sc,
                        run,
                        summary: s,
                    });
                }
            }
        }
        rows.push(Row {
            id: "he2007.c_hybrid_simulation.square_wave_deadzone_runs".into(),
            quantity: "outcome per half period (S settled, O oscillating)".into(),
            paper: json!("a2 = 0.0065: oscillates once, then settles (Fig. 7); a2 = 0.0064: sustained self-oscillation; K_d2: every step settles (Fig. 8)"),
            ours: Value::Object(ours),
            unit: "-".into(),
            tolerance: "same pattern as the reference".into(),
            status: "differs".into(),
            note: format!(
                "patterns {} the independent reference; against the paper: K_d1 settles the first step and oscillates on every later one for both a2 (the switch is near a2 = 0.00666, see a2_sensitivity), K_d2 settles 3 of 4 steps",
                if all { "equal" } else { "DIFFER from" }
            ),
        });
    }
    progress("he2007.c_hybrid_simulation.Kd2_square_wave_a2_scan");
    {
        let mut ours = serde_json::Map::new();
        let want = &he["c_hybrid_simulation"]["Kd2_square_wave_a2_scan"]["reproduced"];
        let mut same = true;
        for a2 in [0.0060, 0.0062, 0.0064, 0.0065, 0.0066, 0.0068] {
            let sc = load("he2007_kd2_deadzone_square.toml")?
                .with_overrides(&[("effect.0.a2", toml::Value::Float(a2))])?;
            let (p, _, _) = pattern(&sc)?;
            let key = format!("{a2:.4}");
            same &= want[&key].as_str() == Some(p.as_str());
            ours.insert(key, json!(p));
        }
        let all_settle = ours.values().all(|v| v == "SSSS");
        rows.push(Row {
            id: "he2007.c_hybrid_simulation.Kd2_square_wave_a2_scan".into(),
            quantity: "K_d2 outcome per half period against a2".into(),
            paper: json!("K_d2: every step settles, no self-oscillation"),
            ours: Value::Object(ours),
            unit: "-".into(),
            tolerance: "SSSS for every a2".into(),
            status: status(all_settle),
            note: format!("K_d2 settles more often than K_d1 but not every step below a2 ~ 0.0067; {} the reference's scan", if same { "identical to" } else { "differs from" }),
        });
    }
    progress("he2007.c_hybrid_simulation.a2_sensitivity");
    {
        let sc = load("he2007_kd1_deadzone_square.toml")?
            .with_overrides(&[("sim.t_end", toml::Value::Float(40.0))])?;
        let params = vec![SweepParam {
            path: "effect.0.a2".into(),
            draw: Draw::Uniform {
                lo: 0.0060,
                hi: 0.0069,
            },
        }];
        let mut vals = Vec::new();
        let mut outs = Vec::new();
        sweep(
            &sc,
            &params,
            Plan::LatinHypercube { samples: 400 },
            SweepOptions {
                seed: 1,
                ..SweepOptions::default()
            },
            |rows| {
                for r in rows {
                    if let Some(o) = r.segment_outcomes.get(1) {
                        vals.push(r.values[0]);
                        outs.push(*o == 1);
                    }
                }
                Ok(())
            },
            |_, _| ControlFlow::Continue(()),
        )?;
        let th = threshold(&vals, &outs);
        let ref_t = he["c_hybrid_simulation"]["a2_sensitivity"]["reproduced"]
            ["Kd1, error feedback, 2nd step (+0.1->-0.1)"]["a2_threshold"]
            .as_f64();
        let (t, err) = th.map_or((f64::NAN, 0), |t| (t.0, t.1));
        rows.push(Row {
            id: "he2007.c_hybrid_simulation.a2_sensitivity".into(),
            quantity: "a2 at which the second half period (+0.1 -> -0.1 m) switches from oscillating to settled".into(),
            paper: json!("between 0.0064 and 0.0065"),
            ours: json!({ "a2_threshold": t, "samples": vals.len(), "misclassified": err }),
            unit: "rad".into(),
            tolerance: "would have to lie in (0.0064, 0.0065]".into(),
            status: status(t > 0.0064 && t <= 0.0065),
            note: format!(
                "a sharp switch exists (capture above, limit cycle below) but at {t:.5} (reference: {}); it is set by |alpha| at the first turning point after the step (it must be < a2 + 1e-4 while |ad| < 2e-3), so it depends on the step size, the reference injection and the initial state, which the paper does not fully give",
                ref_t.map_or("n/a".into(), |v| format!("{v:.5}"))
            ),
        });
    }

    // Describing function (Fig. 5) and the Table 1 comparison.
    progress("he2007.d_describing_function");
    {
        let mut table = serde_json::Map::new();
        let mut kd1_ok = false;
        let mut kd1 = json!(null);
        for (name, file) in [
            ("Kd1", "he2007_kd1_backlash.toml"),
            ("Kd2", "he2007_kd2_backlash.toml"),
        ] {
            let sc = load(file)?;
            let rep = analyse(&sc)?;
            let sim = figures
                .iter()
                .find(|f| f.scenario.name == sc.name)
                .and_then(|f| f.summary.limit_cycle.clone());
            let i = rep.intersections.first().copied();
            if let Some(i) = i {
                if name == "Kd1" {
                    kd1_ok = rel(i.omega_rad_s, 1.19) < 0.01 && rel(i.amplitude_ratio, 1.32) < 0.01;
                    kd1 = json!({ "w0_rad_s": i.omega_rad_s, "A_over_a1": i.amplitude_ratio, "A_rad": i.amplitude, "period_s": i.period_s, "pp_rad": i.peak_to_peak, "stable": i.stable });
                }
                table.insert(
                    name.into(),
                    json!({
                        "describing_function": { "freq_rad_s": i.omega_rad_s, "period_s": i.period_s, "pp_rad": i.peak_to_peak, "stable": i.stable },
                        "simulation": sim.map(|l| json!({ "freq_rad_s": l.frequency_rad_s, "period_s": l.period_s, "pp_rad": l.peak_to_peak })),
                    }),
                );
            }
            nyquist.push((name.to_string(), rep));
        }
        rows.push(Row {
            id: "he2007.d_describing_function".into(),
            quantity: "intersection of -G(jw) with -1/N(A) (K_d1), and Table 1: DF versus simulation".into(),
            paper: he["d_describing_function"]["paper"].clone(),
            ours: json!({ "Kd1": kd1, "table1": Value::Object(table) }),
            unit: "rad/s, -, rad, s, rad".into(),
            tolerance: "1 % on w0 and A/a1 (the paper's values are read off a plot)".into(),
            status: status(kd1_ok),
            note: "linear part: the exact sampled-data fundamental of theta -> alpha with the state feedback, ZOH and gravity coupling closed; harmonic balance N(A) G(jw) = 1; Loeb criterion for stability; the DF overestimates the simulated frequency (1.19 vs 0.975 rad/s), as in the paper's Table 1".into(),
        });
    }
    rows.push(Row {
        id: "he2007.table1_experiment".into(),
        quantity: "Table 1, experiment row".into(),
        paper: he["table1_experiment"]["paper"].clone(),
        ours: Value::Null,
        unit: "rad/s, s, rad".into(),
        tolerance: "-".into(),
        status: "not-reproducible".into(),
        note: "a hardware record (Fig. 2b); nothing in the paper allows recomputing it".into(),
    });

    let mut overlays = Vec::new();
    gordillo_rows(
        &load,
        reference,
        progress,
        &mut rows,
        &mut figures,
        &mut overlays,
    )?;
    wenyu_rows(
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

/// The reference file next to the project (`../shared/reference/reference.json`).
pub fn default_reference_path(project_root: &Path) -> PathBuf {
    project_root.join("../shared/reference/reference.json")
}

/// `REPORT.md`: the rows as a table a person reads.
pub fn report_markdown(rep: &Reproduction) -> String {
    let mut s = String::from("# bbsim: the papers' numbers, paper versus ours\n\nGenerated by `bb reproduce`. Every row runs shipped scenario files; `match` means within the stated tolerance of the paper.\n\n| id | quantity | paper | ours | status | note |\n| --- | --- | --- | --- | --- | --- |\n");
    let cell = |v: &Value| -> String {
        let t = match v {
            Value::String(s) => s.clone(),
            other => other.to_string(),
        };
        t.replace('|', "/").replace('\n', " ")
    };
    for r in &rep.rows {
        s.push_str(&format!(
            "| `{}` | {} | {} | {} | **{}** | {} |\n",
            r.id,
            r.quantity,
            cell(&r.paper),
            cell(&r.ours),
            r.status,
            r.note.replace('|', "/")
        ));
    }
    if !rep.skipped.is_empty() {
        s.push_str("\n## Not run yet\n\n");
        for (id, why) in &rep.skipped {
            s.push_str(&format!("- `{id}`: {why}\n"));
        }
    }
    s.push_str("\n## Figures\n\n");
    for f in &rep.figures {
        s.push_str(&format!("- `{}.svg`: {}\n", f.name, f.caption));
    }
    for o in &rep.overlays {
        s.push_str(&format!("- `{}.svg`: {}\n", o.name, o.caption));
    }
    for (n, _) in &rep.nyquist {
        s.push_str(&format!(
            "- `fig5_nyquist_{}.svg`: describing-function analysis of {n} (-G(jw) and -1/N(A))\n",
            n.to_lowercase()
        ));
    }
    s
}

fn law_of(sc: &Scenario, run: &SimResponse) -> Value {
    crate::analysis::law_summary(sc, run).unwrap_or(Value::Null)
}

fn f(v: &Value, k: &str) -> f64 {
    v[k].as_f64().unwrap_or(f64::NAN)
}

/// Time after which the state norm stays below 1 % of its initial value (momenta
/// coordinates, as the reference measures it).
fn t_1pct(run: &SimResponse, l: f64) -> Option<f64> {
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

type Load<'a> = dyn Fn(&str) -> Result<Scenario> + 'a;

fn gordillo_rows(
    load: &Load,
    reference: &Value,
    progress: &mut dyn FnMut(&str),
    rows: &mut Vec<Row>,
    figures: &mut Vec<Figure>,
    overlays: &mut Vec<Overlay>,
) -> Result<()> {
    use crate::laws::Law;
    let g = &reference["gordillo2002"];
    let ida = |sc: &Scenario| match sc.controller.as_ref().and_then(|c| c.law()) {
        Some(Law::IdaPbc(c)) => Some(*c),
        _ => None,
    };
    // Hd(0) and the bound.
    let c1 = load("gordillo2002_idapbc_case1.toml")?;
    let c2 = load("gordillo2002_idapbc_case2.toml")?;
    for (id, sc, what) in [
        ("Hd0_case1", &c1, "Hd(0) at (q1, q2, p1, p2) = (8, 0, 1, 1)"),
        (
            "Hd0_case2",
            &c2,
            "Hd(0) at (q1, q2, p1, p2) = (6, 0, 0.5, 1)",
        ),
    ] {
        progress(&format!("gordillo2002.{id}"));
        let c = ida(sc).ok_or_else(|| {
            Error::Scenario(crate::error::invalid("controller.kind", "expected ida_pbc"))
        })?;
        let ours = c.hd(&sc.initial);
        let paper = g[id]["paper"].as_f64().unwrap_or(f64::NAN);
        rows.push(Row {
            id: format!("gordillo2002.{id}"),
            quantity: what.into(),
            paper: json!(paper),
            ours: json!(ours),
            unit: "-".into(),
            tolerance: "abs 5e-5 (4 printed digits)".into(),
            status: status((ours - paper).abs() < 5e-5),
            note: "eqs. 2.4, 2.7, 2.8 with kp = 1, L = 10, g = 9.8; the printed initial states are momenta (p2 = (L^2 + q1^2) q2d), given in the scenario as initial.momenta".into(),
        });
    }
    progress("gordillo2002.bound_kp_g_over_8(2kp+g)");
    {
        let c = ida(&c1).ok_or_else(|| {
            Error::Scenario(crate::error::invalid("controller.kind", "expected ida_pbc"))
        })?;
        let paper = g["bound_kp_g_over_8(2kp+g)"]["paper"]
            .as_f64()
            .unwrap_or(f64::NAN);
        rows.push(Row {
            id: "gordillo2002.bound_kp_g_over_8(2kp+g)".into(),
            quantity: "Proposition 3.1 (ii) bound kp g / (8 (2 kp + g))".into(),
            paper: json!(paper),
            ours: json!(c.bound()),
            unit: "-".into(),
            tolerance: "abs 5e-5".into(),
            status: status((c.bound() - paper).abs() < 5e-5),
            note: "kp = 1, g = 9.8; Hd(0) below it guarantees |q1| < L for all t".into(),
        });
    }
    // The two Fig. 6 runs.
    for (id, sc, leaves, name) in [
        (
            "sim_case1_leaves_bar",
            c1,
            true,
            "gordillo_fig6a_idapbc_case1",
        ),
        (
            "sim_case2_stays_on_bar",
            c2,
            false,
            "gordillo_fig6b_idapbc_case2",
        ),
    ] {
        progress(&format!("gordillo2002.{id}"));
        let run = simulate(&sc)?;
        let s = summarize(&sc, &run);
        let law = s.law.clone().unwrap_or(Value::Null);
        let rref = &g[id]["reproduced"];
        let ok = law["leaves_bar"] == leaves && law["Hd_non_increasing"] == true;
        let qmax = f(&law, "max_abs_q1");
        rows.push(Row {
            id: format!("gordillo2002.{id}"),
            quantity: "closed-loop run with kp = 1, kv = 50, L = 10: max |q1|, first |q1| >= L, Hd non-increasing".into(),
            paper: g[id]["paper"].clone(),
            ours: json!({ "max_abs_q1": qmax, "first_exit_time": law["first_exit_time"], "Hd0": law["Hd0"], "Hd_final": law["Hd_final"], "Hd_non_increasing": law["Hd_non_increasing"], "Hd_max_rise": law["Hd_max_rise"], "final_state": s.final_state }),
            unit: "-, s".into(),
            tolerance: if leaves { "|q1| reaches L; Hd non-increasing at every logged sample" } else { "|q1| < L throughout; Hd non-increasing at every logged sample" }.into(),
            status: status(ok),
            note: format!(
                "dopri5 rtol 1e-10, logged every 0.02 s; the model has no bar end, so the run continues past |q1| = L and converges; reference (SciPy DOP853): max |q1| = {:.6} (ours differs by {:.1e})",
                f(rref, "max_abs_q1"),
                (qmax - f(rref, "max_abs_q1")).abs()
            ),
        });
        figures.push(Figure {
            name: name.into(),
            caption: format!("Fig. 6: IDA-PBC from {}, q1, q2, the input and Hd, Vd along the run (Hd(0) = {:.4} {} the bound 0.1038)", if leaves { "(8, 0, 1, 1)" } else { "(6, 0, 0.5, 1)" }, f(&law, "Hd0"), if leaves { "above" } else { "below" }),
            scenario: sc,
            run,
            summary: s,
        });
    }
    // Fig. 5: from rest.
    progress("gordillo2002.sim_from_rest_fig5_like");
    {
        let vert = load("gordillo2002_idapbc_vertical.toml")?;
        let mut ours = serde_json::Map::new();
        let mut curves_q1 = Vec::new();
        let mut curves_hd = Vec::new();
        let mut all_ok = true;
        let mut t1 = Vec::new();
        for kv in [1.0, 10.0, 50.0] {
            let sc = vert.with_overrides(&[("controller.kv", toml::Value::Float(kv))])?;
            let run = simulate(&sc)?;
            let law = law_of(&sc, &run);
            let tt = t_1pct(&run, 1.0);
            all_ok &= law["Hd_non_increasing"] == true && law["Hd0_below_2g"] == true;
            t1.push(tt.unwrap_or(f64::INFINITY));
            ours.insert(format!("L=1, q=(0,pi/2) at rest, kv={kv}"), json!({ "Hd0": law["Hd0"], "Hd_non_increasing": law["Hd_non_increasing"], "max_abs_q1": law["max_abs_q1"], "t_1pct": tt, "final_state": run.final_state }));
            curves_q1.push((
                format!("kv = {kv}"),
                run.time.clone(),
                run.states[0].clone(),
            ));
            curves_hd.push((
                format!("kv = {kv}"),
                run.time.clone(),
                run.signal("Hd").unwrap_or(&[]).to_vec(),
            ));
        }
        let edge = load("gordillo2002_idapbc_edge.toml")?;
        let run = simulate(&edge)?;
        let s = summarize(&edge, &run);
        let law = s.law.clone().unwrap_or(Value::Null);
        let te = t_1pct(&run, 1.0);
        all_ok &= law["Hd_non_increasing"] == true && te.is_some();
        ours.insert("L=1, q=(L,0) at rest (ball at edge), kv=10".into(), json!({ "Hd0": law["Hd0"], "Hd_non_increasing": law["Hd_non_increasing"], "t_1pct": te, "final_state": s.final_state }));
        figures.push(Figure {
            name: "gordillo_fig5c_idapbc_ball_at_edge".into(),
            caption:
                "Fig. 5 (third run): IDA-PBC from rest with the ball at the edge, L = 1, kv = 10"
                    .into(),
            scenario: edge,
            run,
            summary: s,
        });
        let slower = t1[2] > t1[0];
        let rref = &g["sim_from_rest_fig5_like"]["reproduced"];
        rows.push(Row {
            id: "gordillo2002.sim_from_rest_fig5_like".into(),
            quantity: "runs from rest (Fig. 5): convergence, Hd monotone, time to 1 % of the initial norm".into(),
            paper: g["sim_from_rest_fig5_like"]["paper"].clone(),
            ours: Value::Object(ours),
            unit: "-, s".into(),
            tolerance: "qualitative: every run converges with Hd non-increasing, and kv = 50 is slower than kv = 1".into(),
            status: status(all_ok && slower),
            note: format!(
                "L and kv of Fig. 5 are not given: L = 1 with kv = 1, 10, 50 (reference: 1 % times {:.1}, {:.1}, {:.1} s; ours {:.1}, {:.1}, {:.1} s); from the vertical bar the ball travels ~300 L because the model's bar is infinite",
                f(&rref["L=1, q=(0,pi/2) at rest, kv=1"], "t_1pct"),
                f(&rref["L=1, q=(0,pi/2) at rest, kv=10"], "t_1pct"),
                f(&rref["L=1, q=(0,pi/2) at rest, kv=50"], "t_1pct"),
                t1[0], t1[1], t1[2]
            ),
        });
        overlays.push(Overlay {
            name: "gordillo_fig5ab_idapbc_vertical_bar".into(),
            caption: "Fig. 5 (first runs): IDA-PBC from rest with the bar vertical, L = 1, kv = 1, 10, 50: q1 and Hd".into(),
            panels: vec![
                ("ball position q1 from the vertical bar".into(), "q1".into(), curves_q1),
                ("desired energy Hd (non-increasing)".into(), "Hd".into(), curves_hd),
            ],
        });
    }
    // I&I.
    progress("gordillo2002.II_approx_model");
    let ii = load("gordillo2002_ii_approx.toml")?;
    {
        let run = simulate(&ii)?;
        let s = summarize(&ii, &run);
        let lc = s.limit_cycle.clone().ok_or_else(|| {
            Error::Scenario(crate::error::invalid(
                "gordillo2002_ii_approx.toml",
                "needs [analysis] limit_cycle",
            ))
        })?;
        let amp = 0.5 * lc.peak_to_peak;
        let period = lc.period_s.unwrap_or(f64::NAN);
        let (pa, pp) = (0.1f64.sqrt(), std::f64::consts::TAU);
        let law = s.law.clone().unwrap_or(Value::Null);
        rows.push(Row {
            id: "gordillo2002.II_approx_model".into(),
            quantity: "I&I oscillation on the approximate model (4.27): amplitude and period of x1".into(),
            paper: g["II_approx_model"]["paper"].clone(),
            ours: json!({ "amplitude_x1": amp, "period": period, "z_final": law["z_final"], "max_abs_asin_argument": law["max_abs_asin_argument"] }),
            unit: "m (scaled), s".into(),
            tolerance: "0.5 % on amplitude and period".into(),
            status: status(rel(amp, pa) < 0.005 && rel(period, pp) < 0.005),
            note: format!("mu = 0.1, ka = k1 = k2 = 1, omega_c = 1, g = 1 (as section 4), x(0) = [0.9, 0.1, 0, 0], measured on [140, 200] s; corrected partial linearisation u = 2 q1 q1d q2d + g q1 cos q2 + (L^2 + q1^2) v (the paper's is misprinted); relative errors {:.1e}, {:.1e}", rel(amp, pa), rel(period, pp)),
        });
        figures.push(Figure {
            name: "gordillo_fig8_10_ii_oscillation".into(),
            caption: "Figs. 8-10: I&I oscillator on (4.27): x1 = q1 and x2 = q1d settle on the orbit of amplitude sqrt(mu) (Fig. 9), z1, z2 -> 0 (Fig. 8), phase portrait (x1, x2) (Fig. 10)".into(),
            scenario: ii.clone(),
            run,
            summary: s,
        });
    }
    progress("gordillo2002.II_full_model_paper_x0");
    {
        let full = ii.with_overrides(&[("plant.equations", toml::Value::String("full".into()))])?;
        let rref = &g["II_full_model_paper_x0"]["reproduced"];
        let (ours, ok, note) = match simulate(&full) {
            Err(Error::Integration(crate::error::IntegrationError::ControllerDomain {
                t,
                message,
                ..
            })) => {
                let tr = f(rref, "t_fail");
                (json!({ "failed": true, "t_fail": t, "message": message }), (t - tr).abs() < 1e-3, format!("the run stops with a domain error where |asin argument| reaches 1 - 1e-6; reference (solver failure): t = {tr:.4} s"))
            }
            Err(e) => return Err(e),
            Ok(r) => (
                json!({ "failed": false, "final_state": r.final_state }),
                false,
                "expected the arcsin argument to reach 1".into(),
            ),
        };
        rows.push(Row {
            id: "gordillo2002.II_full_model_paper_x0".into(),
            quantity: "I&I on the full model (4.23)-(4.26) from the paper's x(0)".into(),
            paper: g["II_full_model_paper_x0"]["paper"].clone(),
            ours,
            unit: "s".into(),
            tolerance: "against the reference (the paper gives no number): stop time within 1e-3 s"
                .into(),
            status: status(ok),
            note,
        });
    }
    progress("gordillo2002.II_full_model_from_manifold");
    {
        let c = match ii.controller.as_ref().and_then(|c| c.law()) {
            Some(Law::IiOscillator(c)) => *c,
            _ => {
                return Err(Error::Scenario(crate::error::invalid(
                    "controller.kind",
                    "expected ii_oscillator",
                )))
            }
        };
        let x0 = c.on_manifold(0.5, 0.0).ok_or_else(|| {
            Error::Scenario(crate::error::invalid(
                "initial.state",
                "no manifold point at x1 = 0.5",
            ))
        })?;
        let init = toml::Value::Array((0..4).map(|i| toml::Value::Float(x0[i])).collect());
        let full = ii.with_overrides(&[
            ("plant.equations", toml::Value::String("full".into())),
            ("initial.state", init),
        ])?;
        let run = simulate(&full)?;
        let lc = summarize(&full, &run).limit_cycle;
        let (amp, period) = lc.as_ref().map_or((f64::NAN, f64::NAN), |l| {
            (0.5 * l.peak_to_peak, l.period_s.unwrap_or(f64::NAN))
        });
        let rref = &g["II_full_model_from_manifold"]["reproduced"]["x1"];
        let (ra, rp) = (f(rref, "amplitude"), f(rref, "period"));
        rows.push(Row {
            id: "gordillo2002.II_full_model_from_manifold".into(),
            quantity: "I&I on the full model from the manifold at x1 = 0.5: amplitude and period of x1".into(),
            paper: g["II_full_model_from_manifold"]["paper"].clone(),
            ours: json!({ "amplitude_x1": amp, "period": period, "x0": [x0[0], x0[1], x0[2], x0[3]] }),
            unit: "m (scaled), s".into(),
            tolerance: "against the reference (the paper gives no number): 1e-4".into(),
            status: status((amp - ra).abs() < 1e-4 && (period - rp).abs() < 1e-3),
            note: format!("the uncompensated centrifugal term shrinks the orbit: {:.1} % in amplitude, {:+.1} % in period against sqrt(mu) and 2 pi; reference {ra:.5}, {rp:.4}", 100.0 * (amp / 0.1f64.sqrt() - 1.0), 100.0 * (period / std::f64::consts::TAU - 1.0)),
        });
    }
    Ok(())
}

fn wenyu_rows(
    load: &Load,
    reference: &Value,
    progress: &mut dyn FnMut(&str),
    rows: &mut Vec<Row>,
    figures: &mut Vec<Figure>,
    overlays: &mut Vec<Overlay>,
) -> Result<()> {
    use toml::Value as T;
    let w = &reference["wenyu"];
    let base = load("yu2009_pd_parallel.toml")?;
    let simplified = base.with_overrides(&[("plant.equations", T::String("simplified".into()))])?;
    // Linear stability of (20) + (21) under the three readings and both signs.
    progress("wenyu.simplified_model_linear_stability");
    {
        let rref = &w["simplified_model_linear_stability"]["reproduced"];
        let mut ours = serde_json::Map::new();
        let mut worst: f64 = 0.0;
        for (reading, d, gain) in [
            ("literal", 0.6 / 16.0, 1.0),
            ("I1", 0.6 / 16.0, 16.0),
            ("I2", 0.6, 1.0),
        ] {
            for sign in [1i64, -1] {
                for c2 in [0.45823, 0.58823] {
                    let sc = simplified.with_overrides(&[
                        ("plant.d", T::Float(d)),
                        ("plant.B_eq", T::Float(c2)),
                        ("controller.kpm", T::Float(5.8 * gain)),
                        ("controller.kdm", T::Float(0.1 * gain)),
                        ("controller.outer_sign", T::Integer(sign)),
                    ])?;
                    let poles = &sc
                        .controller_info
                        .as_ref()
                        .map(|c| c.closed_loop_poles_s.clone())
                        .unwrap_or_default();
                    let max_re = poles.iter().map(|p| p.re).fold(f64::NEG_INFINITY, f64::max);
                    let key = format!(
                        "{reading}_outer{}_c2={c2:.5}",
                        if sign > 0 { "+" } else { "-" }
                    );
                    let r = f(&rref[&key], "max_real_part");
                    worst = worst.max((max_re - r).abs());
                    ours.insert(
                        key,
                        json!({ "stable": max_re < 0.0, "max_real_part": max_re }),
                    );
                }
            }
        }
        rows.push(Row {
            id: "wenyu.simplified_model_linear_stability".into(),
            quantity: "largest real part of the closed-loop poles of (20) + (21), per reading and outer sign".into(),
            paper: w["simplified_model_linear_stability"]["paper"].clone(),
            ours: Value::Object(ours),
            unit: "rad/s".into(),
            tolerance: "against the reference: 1e-3 on every largest real part".into(),
            status: status(worst < 1e-3),
            note: format!("Jacobian of the nonlinear closed loop at (r*, 0, 0, 0); literal = alpha = theta / 16 with the PD on alpha (d = L/16), I1 = the PD gains on theta = 16 alpha, I2 = the motor equation in alpha (d = L); the printed outer sign (+) is unstable in every reading and the literal scaling is unstable for both signs, so claim A holds only after reversing the ball loop and reading I1 or I2; worst difference from the reference {worst:.1e}"),
        });
    }
    let pd = |sc: &Scenario| -> Result<(SimResponse, Value)> {
        let run = simulate(sc)?;
        let law = law_of(sc, &run);
        Ok((run, law))
    };
    let mut curves = Vec::new();
    progress("wenyu.claim_A_simplified_PD_works");
    {
        let (run, law) = pd(&simplified)?;
        let rref = &w["claim_A_simplified_PD_works"]["reproduced"]["I2_simplified_normalPD"];
        let ok = f(&law, "steady_error").abs() < 1e-3 && law["leaves_beam"] == false;
        rows.push(Row {
            id: "wenyu.claim_A_simplified_PD_works".into(),
            quantity: "normal PD (21) on the simplified model (20): final r, overshoot, 2 % settling time".into(),
            paper: w["claim_A_simplified_PD_works"]["paper"].clone(),
            ours: json!({ "r_final": law["r_final"], "overshoot": law["overshoot"], "settling_time_2pct": law["settling_time_2pct"] }),
            unit: "m, -, s".into(),
            tolerance: "settles at r* = 0.3 within 1 mm".into(),
            status: status(ok),
            note: format!("only with the ball loop reversed (outer_sign = -1, P1) and the motor equation read in alpha (I2, P2); r(0) = 0.1, r* = 0.3 (not given); reference: overshoot {:.3}, settling {:.2} s", f(rref, "overshoot"), f(rref, "settling_time_2pct")),
        });
        curves.push((
            "simplified (20), plain PD".to_string(),
            run.time.clone(),
            run.states[0].clone(),
        ));
    }
    progress("wenyu.claim_B_full_normal_PD_fails");
    {
        let (run, law) = pd(&base)?;
        let far = base.with_overrides(&[("reference.value", T::Float(0.55))])?;
        let (_, law55) = pd(&far)?;
        let e = f(&law, "steady_error");
        let rref = &w["claim_B_full_normal_PD_fails"]["reproduced"]["I2"];
        rows.push(Row {
            id: "wenyu.claim_B_full_normal_PD_fails".into(),
            quantity: "normal PD (21) on the complete model (11): steady error at r* = 0.3 (and r* = 0.55)".into(),
            paper: w["claim_B_full_normal_PD_fails"]["paper"].clone(),
            ours: json!({ "steady_error_r*=0.3": e, "r_final_r*=0.55": law55["r_final"], "leaves_beam_r*=0.55": law55["leaves_beam"] }),
            unit: "m".into(),
            tolerance: "'does not work' read as a steady error above 5 cm".into(),
            status: status(e.abs() > 0.05),
            note: format!("the loop stays stable but the beam's weight M g L/2 = 0.353 N m is not compensated: k2 2.2 (r - r*) = m g r + M g L/2 gives +7.85 cm; with r* = 0.55 the equilibrium lies beyond the beam end (0.6 m); reference {:.6} m", f(rref, "steady_error")),
        });
        curves.push((
            "complete (11), plain PD".to_string(),
            run.time.clone(),
            run.states[0].clone(),
        ));
    }
    progress("wenyu.claim_C_full_compensated_PD_works");
    {
        let fixed = base.with_overrides(&[
            ("controller.compensation", T::String("fixed".into())),
            ("controller.pi_r", T::Float(0.2)),
            ("controller.pi_cos", T::Float(0.1)),
        ])?;
        let (run, law) = pd(&fixed)?;
        let grav =
            base.with_overrides(&[("controller.compensation", T::String("gravity".into()))])?;
        let (run_g, law_g) = pd(&grav)?;
        let full = base.with_overrides(&[("controller.compensation", T::String("full".into()))])?;
        let (_, law_f) = pd(&full)?;
        let e = f(&law, "steady_error");
        let rref = &w["claim_C_full_compensated_PD_works"]["reproduced"]["I2"];
        rows.push(Row {
            id: "wenyu.claim_C_full_compensated_PD_works".into(),
            quantity: "PD (21) + pi on the complete model (11): steady error at r* = 0.3".into(),
            paper: w["claim_C_full_compensated_PD_works"]["paper"].clone(),
            ours: json!({ "printed_pi_0.2r+0.1cos": e, "gravity_eq19": law_g["steady_error"], "full_eq15": { "steady_error": law_f["steady_error"], "leaves_beam": law_f["leaves_beam"] } }),
            unit: "m".into(),
            tolerance: "steady error below 2 mm, stable".into(),
            status: status(e.abs() < 2e-3 && law["leaves_beam"] == false),
            note: format!("k2 = 1/0.3 (with k2 = 1 the printed pi under-compensates by ~3x); the exact gravity compensation (19) leaves {:.1e} m; eq. 15 as printed adds + a2 rd, which cancels the PD's ball damping - a2 rd of form (10), and that loop does not settle; reference for the printed pi: {:.6} m", f(&law_g, "steady_error"), f(rref, "steady_error")),
        });
        curves.push((
            "complete (11), pi = 0.2 r + 0.1 cos(alpha)".to_string(),
            run.time.clone(),
            run.states[0].clone(),
        ));
        curves.push((
            "complete (11), gravity compensation (19)".to_string(),
            run_g.time.clone(),
            run_g.states[0].clone(),
        ));
        let s = summarize(&fixed, &run);
        figures.push(Figure {
            name: "wenyu_pd_compensated".into(),
            caption: "Wen Yu: parallel PD (21) with pi = 0.2 r + 0.1 cos(alpha) on the complete model (11): r, alpha, the voltage and pi".into(),
            scenario: fixed,
            run,
            summary: s,
        });
    }
    overlays.push(Overlay {
        name: "wenyu_pd_variants".into(),
        caption: "Wen Yu: ball position under the normal PD (21) on the simplified and the complete model, and with the two compensations (r* = 0.3 m)".into(),
        panels: vec![("ball position r (set-point 0.3 m)".into(), "r [m]".into(), curves)],
    });
    Ok(())
}
