//! Wen Yu 2009: linear stability per reading, the PD variants, claims A-C.

use super::*;

pub(super) fn rows(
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
