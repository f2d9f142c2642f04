//! Gordillo et al. 2002: IDA-PBC (Hd(0), the bound, Figs. 5-6) and the I&I oscillator (Figs. 8-10).

use super::*;

pub(super) fn rows(
    load: &Load,
    reference: &Value,
    progress: &mut dyn FnMut(&str),
    rows: &mut Vec<Row>,
    figures: &mut Vec<Figure>,
    overlays: &mut Vec<Overlay>,
) -> Result<()> {
    use bb_core::controller::Law;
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
            Error::Scenario(bb_core::error::invalid(
                "controller.kind",
                "expected ida_pbc",
            ))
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
            Error::Scenario(bb_core::error::invalid(
                "controller.kind",
                "expected ida_pbc",
            ))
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
        let law = serde_json::to_value(&s.law).unwrap_or(Value::Null);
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
            caption: format!("Gordillo Fig. 6: IDA-PBC from {}, q1, q2, the input and Hd, Vd along the run (Hd(0) = {:.4} {} the bound 0.1038)", if leaves { "(8, 0, 1, 1)" } else { "(6, 0, 0.5, 1)" }, f(&law, "Hd0"), if leaves { "above" } else { "below" }),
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
        let law = serde_json::to_value(&s.law).unwrap_or(Value::Null);
        let te = t_1pct(&run, 1.0);
        all_ok &= law["Hd_non_increasing"] == true && te.is_some();
        ours.insert("L=1, q=(L,0) at rest (ball at edge), kv=10".into(), json!({ "Hd0": law["Hd0"], "Hd_non_increasing": law["Hd_non_increasing"], "t_1pct": te, "final_state": s.final_state }));
        figures.push(Figure {
            name: "gordillo_fig5c_idapbc_ball_at_edge".into(),
            caption:
                "Gordillo Fig. 5 (third run): IDA-PBC from rest with the ball at the edge, L = 1, kv = 10"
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
            caption: "Gordillo Fig. 5 (first runs): IDA-PBC from rest with the bar vertical, L = 1, kv = 1, 10, 50: q1 and Hd".into(),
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
            Error::Scenario(bb_core::error::invalid(
                "gordillo2002_ii_approx.toml",
                "needs [analysis] limit_cycle",
            ))
        })?;
        let amp = 0.5 * lc.peak_to_peak;
        let period = lc.period_s.unwrap_or(f64::NAN);
        let (pa, pp) = (0.1f64.sqrt(), std::f64::consts::TAU);
        let law = serde_json::to_value(&s.law).unwrap_or(Value::Null);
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
            caption: "Gordillo Figs. 8-10: I&I oscillator on (4.27): x1 = q1 and x2 = q1d settle on the orbit of amplitude sqrt(mu) (Fig. 9), z1, z2 -> 0 (Fig. 8), phase portrait (x1, x2) (Fig. 10)".into(),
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
            Err(Error::Integration(bb_core::error::IntegrationError::ControllerDomain {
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
                return Err(Error::Scenario(bb_core::error::invalid(
                    "controller.kind",
                    "expected ii_oscillator",
                )))
            }
        };
        let x0 = c.on_manifold(0.5, 0.0).ok_or_else(|| {
            Error::Scenario(bb_core::error::invalid(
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
