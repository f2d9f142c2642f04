//! He Zhen et al. 2007: gains, poles, limit cycles, square-wave patterns, the a2 threshold,
//! the describing function and Table 1.

use super::*;

pub(super) fn rows(
    load: &Load,
    reference: &Value,
    progress: &mut dyn FnMut(&str),
    rows: &mut Vec<Row>,
    figures: &mut Vec<Figure>,
    nyquist: &mut Vec<(String, bb_core::describing_function::DfReport)>,
) -> Result<()> {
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
            Error::Scenario(bb_core::error::invalid(
                file,
                "needs [analysis] limit_cycle",
            ))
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
        figures,
        Some(("fig6_kd1_limit_cycle", "He Zhen Fig. 6: K_d1 with backlash a1 = 0.007, the self-oscillation of the beam angle")),
    )?);
    progress("he2007.c_hybrid_simulation.Kd1_backlash_limit_cycle_rk4_crosscheck");
    {
        let mut r = lc_row(
            "he2007.c_hybrid_simulation.Kd1_backlash_limit_cycle_rk4_crosscheck",
            "he2007_kd1_backlash_rk4.toml",
            "Kd1_backlash_limit_cycle",
            true,
            "fixed-step RK4, dt = 0.5 ms, events located on the step's Hermite interpolant",
            figures,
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
        figures,
        Some(("kd2_backlash_limit_cycle", "He Zhen, K_d2 with pure backlash: a limit cycle exists, against the paper's claim")),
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
                        caption: format!("He Zhen Fig. {}: {kname} with backlash + deadzone (a2 = 0.0065), square wave +-0.1 m of period 40 s: {p}", if kname == "Kd1" { 7 } else { 8 }),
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

    Ok(())
}
