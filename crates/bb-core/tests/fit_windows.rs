//! The windows' initial-state fits are converged whatever they are warm-started from: the
//! search evaluates a model warm-started from another model's window fits (a grid
//! neighbour, the earlier model), and a fit that stops short makes the cost depend on the
//! path. Then a parameter is fitted on a cost that is not the model's (on a stick-slip log
//! dry friction came out 1.3 % low and a sensor scale of 1.0003 was credited with the rest).

mod common;
use bb_core::fit::{candidates, Evaluator};
use bb_core::measured::MeasuredData;

/// A self-made 40 s log with one effect `kind` (its values in TOML lines), noise seed `seed`.
fn log(kind: &str, values: &str, seed: u64) -> MeasuredData {
    // One directory per log: the tests run side by side.
    let dir = std::env::temp_dir().join(format!(
        "bbsim-windows-{kind}-{seed}-{}",
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let effect = format!("[[effect]]\nkind = \"{kind}\"\n{values}");
    let manifest = common::make_log(&dir, &effect, seed, 40.0);
    let data = MeasuredData::load(&manifest).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    data
}

/// A self-made log with a backlash-deadzone band (a1 0.006, a2 0.004), and that true band.
fn band_log(seed: u64) -> (MeasuredData, Vec<bb_core::effects::EffectSpec>) {
    let data = log(
        "backlash_deadzone",
        "a1 = 0.006\na2 = 0.004\ndalpha = 1e-4\ndalphadot = 0.002\n",
        seed,
    );
    let cands = candidates(&data, &data.rig.plant);
    let band = cands
        .iter()
        .find(|c| c.name() == "backlash_deadzone")
        .unwrap();
    let truth = vec![band.spec(&[0.006, 0.004]).unwrap()];
    (data, truth)
}

/// On a stick-slip log: the true model evaluated from a far model's windows (the declared
/// model's, and friction 40 % too high) reaches its cold-start cost, and evaluating it again
/// from its own windows gains nothing (a converged fit is a fixed point).
#[test]
fn test_window_fits_from_a_far_model_converge_to_a_fixed_point() {
    let data = log("coulomb_beam", "tc = 0.02\n", 23);
    let ev = Evaluator::new(&data, data.horizon_s);
    let cands = candidates(&data, &data.rig.plant);
    let cb = cands.iter().find(|c| c.name() == "coulomb_beam").unwrap();
    let truth = vec![cb.spec(&[0.02]).unwrap()];
    let far = vec![cb.spec(&[0.028]).unwrap()];
    let declared = ev.evaluate(&[], None).unwrap();
    let far_eval = ev.evaluate(&far, Some(&declared.inner)).unwrap();
    let cold = ev.evaluate(&truth, None).unwrap();
    let n = data.t.len() as f64;
    for (from, warm) in [("declared", &declared), ("tc 0.028", &far_eval)] {
        let e1 = ev.evaluate(&truth, Some(&warm.inner)).unwrap();
        let e2 = ev.evaluate(&truth, Some(&e1.inner)).unwrap();
        eprintln!(
            "from the {from} model's windows: rss {:.2}, again from its own {:.2}, cold {:.2}",
            e1.rss, e2.rss, cold.rss
        );
        // At most 0.01 per sample (the residuals are weighted by the noise, about 2 per
        // sample at the minimum) gained by fitting again: the fit was at its minimum. Before
        // the fix the declared model's windows gave 27,192 -> 13,021 here, against 1,185.
        assert!(
            e1.rss - e2.rss <= 0.01 * n,
            "from the {from} model's windows the fit stopped short: rss {} -> {} evaluated again",
            e1.rss,
            e2.rss
        );
        assert!(
            e1.rss <= cold.rss + 0.05 * n,
            "from the {from} model's windows: rss {} against {} from the cold start",
            e1.rss,
            cold.rss
        );
    }
}

/// With a backlash-deadzone band a window is also fitted from the other band starts; a warm
/// start keeps each start's own earlier fit (`WindowFit::others`), so evaluating a model
/// again from its own windows reproduces every start's fit to the bit, the history's (which
/// the cross-validation scores) included. Before, the best start's initial state and
/// Jacobian stood in for the others': on this log the history costs of three of the four
/// windows with a second start moved (42.71809 -> 42.72081).
#[test]
fn test_every_band_start_is_warm_started_from_its_own_fit() {
    let (data, truth) = band_log(29);
    let ev = Evaluator::new(&data, data.horizon_s);
    let cold = ev.evaluate(&truth, None).unwrap();
    let again = ev.evaluate(&truth, Some(&cold.inner)).unwrap();
    let cost = |f: &bb_core::fit::predict::WindowFit| f.r.iter().map(|v| v * v).sum::<f64>();
    let mut with_others = 0;
    for (a, b) in cold.inner.iter().zip(&again.inner) {
        // The other starts' fits are kept, each a start other than the chosen one.
        assert!(a.others.iter().all(|o| o.start != a.start));
        if a.others.is_empty() {
            continue;
        }
        with_others += 1;
        assert_eq!(a.start, b.start);
        assert_eq!(
            (cost(a).to_bits(), a.history_cost.to_bits()),
            (cost(b).to_bits(), b.history_cost.to_bits()),
            "a window's fits moved when evaluated again from their own: cost {} -> {}, from the history {} -> {}",
            cost(a),
            cost(b),
            a.history_cost,
            b.history_cost
        );
    }
    eprintln!(
        "{with_others} of {} windows fitted from a second band start; rss cold {:.3}, again {:.3}",
        cold.inner.len(),
        cold.rss,
        again.rss
    );
    assert!(
        with_others > 0,
        "no window was fitted from a second band start"
    );
    // As above: at most 0.01 per sample gained by fitting again.
    let n = data.t.len() as f64;
    assert!(
        cold.rss - again.rss <= 0.01 * n,
        "evaluated again from its own windows: rss {} -> {}",
        cold.rss,
        again.rss
    );
}

/// The windows of an evaluation are handed out longest first by how long each took the last
/// time (`predict::WindowTimes`); only the order of the work depends on that, so the same
/// model gives the same bits whatever the order. On a band log, the model's cold evaluation
/// in an evaluator that has timed its windows on other evaluations (the declared model's,
/// the model's own from the declared windows) equals, residual for residual, its evaluation
/// in a fresh one (windows in order). (Another band's play first would not do: a beam track
/// is warm-started from the track of the nearest play computed before it.)
#[test]
fn test_the_order_the_windows_are_fitted_in_changes_no_bit() {
    let (data, truth) = band_log(31);
    let fresh = Evaluator::new(&data, data.horizon_s)
        .evaluate(&truth, None)
        .unwrap();
    let timed = Evaluator::new(&data, data.horizon_s);
    let declared = timed.evaluate(&[], None).unwrap();
    timed.evaluate(&truth, Some(&declared.inner)).unwrap();
    let reordered = timed.evaluate(&truth, None).unwrap();
    let bits = |e: &bb_core::fit::Evaluation| e.r.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(fresh.rss.to_bits(), reordered.rss.to_bits());
    assert_eq!(bits(&fresh), bits(&reordered));
    let p = |e: &bb_core::fit::Evaluation| -> Vec<u64> {
        e.inner
            .iter()
            .flat_map(|f| f.p.iter().map(|v| v.to_bits()))
            .collect()
    };
    assert_eq!(p(&fresh), p(&reordered));
}

/// A window's residuals given up at a bound ([`WindowModel::residuals_below`], what the
/// window fits' trial steps use) are given up only when their sum of squares is at least
/// the bound, and are otherwise the residuals to the bit: on a band log, every window and
/// band start, at a perturbed initial state and bounds around its cost.
#[test]
fn test_residuals_given_up_at_a_bound_decide_as_the_whole_residuals() {
    let (data, truth) = band_log(31);
    let ev = Evaluator::new(&data, data.horizon_s);
    let wm = ev.window_model(&ev.plant_spec, &truth).unwrap();
    let sumsq = |r: &[f64]| r.iter().map(|v| v * v).sum::<f64>();
    let bits = |r: &[f64]| r.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    let (mut given_up, mut kept) = (0, 0);
    for &k0 in &wm.starts {
        let fit = wm.fit_window(k0, None);
        let mut starts = vec![fit.start];
        starts.extend(fit.others.iter().map(|o| o.start));
        for start in starts.into_iter().filter(|s| wm.has_start(*s)) {
            for shift in [0.0, 1e-3, -2e-2] {
                let p: Vec<f64> = fit.p.iter().map(|v| v + shift).collect();
                let whole = wm.residuals_from(k0, &p, start);
                let cost = sumsq(&whole);
                for bound in [
                    0.5 * cost,
                    cost,
                    cost * (1.0 + 1e-12),
                    2.0 * cost,
                    f64::INFINITY,
                ] {
                    match wm.residuals_below(k0, &p, start, bound) {
                        None => {
                            assert!(
                                cost >= bound,
                                "window {k0}: given up at {bound} with cost {cost}"
                            );
                            given_up += 1;
                        }
                        Some(r) => {
                            assert_eq!(bits(&r), bits(&whole), "window {k0}: other residuals");
                            kept += 1;
                        }
                    }
                }
            }
        }
    }
    eprintln!("{given_up} given up, {kept} kept");
    assert!(given_up > 0 && kept > 0);
}

/// The work a search counts (its report's `work`: window simulations and their right-hand
/// sides) is the same on one thread and on two, a remembered evaluation adds none, and a
/// band model's count takes in the simulations of its beam track (two sets of window fits
/// with the plain play) besides its own windows'.
#[test]
fn test_the_work_counted_is_the_same_on_any_thread_count_and_a_remembered_evaluation_adds_none() {
    let (data, truth) = band_log(7);
    let nw = data.window_starts(data.horizon_s).len() as u64;
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let ev = Evaluator::new(&data, data.horizon_s);
            assert_eq!(ev.work().simulations(), 0);
            let e = ev.evaluate(&truth, None).unwrap();
            let first = (ev.work().simulations(), ev.work().rhs_evaluations());
            let again = ev.evaluate(&truth, None).unwrap();
            let second = (ev.work().simulations(), ev.work().rhs_evaluations());
            (e.rss.to_bits(), again.rss.to_bits(), first, second)
        })
    };
    let one = run(1);
    assert_eq!(
        one,
        run(2),
        "the same costs and work on one thread and on two"
    );
    let (rss, rss_again, first, second) = one;
    assert_eq!(rss, rss_again);
    assert_eq!(first, second, "a remembered evaluation adds no work");
    assert!(first.1 > 6 * first.0, "{} right-hand sides", first.1);
    // The beam track alone: two sets of window fits, at least one simulation each; then
    // the evaluation on it adds the rest of the count above.
    let ev = Evaluator::new(&data, data.horizon_s);
    let rig = ev.rig(&truth).unwrap();
    assert!(ev.track(&ev.plant_spec, &rig).unwrap().is_some());
    let track = ev.work().simulations();
    assert!(track >= 2 * nw - 1, "{track} simulations for the track");
    ev.evaluate(&truth, None).unwrap();
    assert_eq!(
        (ev.work().simulations(), ev.work().rhs_evaluations()),
        first
    );
}
