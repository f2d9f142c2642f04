//! No credit without an effect: for every catalogue effect accepted first (injected in a
//! self-made log and held at its value), every other candidate at its neutral value must
//! reproduce the earlier model's cost. A candidate at neutral that changes the cost means
//! the evaluation itself changed (a failed prediction, a lost mode switch, another band
//! history), and the search would credit that to an effect that is not there.

mod common;
use bb_core::effects::EffectSpec;
use bb_core::fit::{candidates, Candidate, Evaluator};
use bb_core::measured::MeasuredData;

/// The candidate at its neutral value, moved inside its bounds where neutral is a bound
/// that the effect excludes (a play of zero width is no play: a1 = lo = 1e-6 rad).
fn neutral(c: &Candidate) -> Vec<f64> {
    c.params
        .iter()
        .map(|p| p.neutral.clamp(p.lo, p.hi))
        .collect()
}

/// A moderate value: the grid point a third of the way from the neutral end of every
/// parameter's grid (the far end can take the ball off the beam).
fn typical(c: &Candidate) -> Vec<f64> {
    c.params
        .iter()
        .map(|p| {
            let mut g = p.grid.clone();
            g.sort_by(|a, b| (a - p.neutral).abs().total_cmp(&(b - p.neutral).abs()));
            g.retain(|v| *v != p.neutral);
            g[g.len() / 3]
        })
        .collect()
}

fn toml_of(spec: &EffectSpec) -> String {
    let mut s = format!("[[effect]]\nkind = \"{}\"\n", spec.kind.name());
    for (k, v) in &spec.values.0 {
        s.push_str(&format!("{k} = {v:e}\n"));
    }
    s
}

#[test]
fn test_every_candidate_at_neutral_reproduces_the_earlier_model() {
    let dir = std::env::temp_dir().join(format!("bbsim-neutral-{}", std::process::id()));
    let null = MeasuredData::load(&common::shared_synthetic().join("null/fit.toml")).unwrap();
    let cands = candidates(&null, &null.rig.plant);
    let mut report = Vec::new();
    let mut bad = Vec::new();
    for first in &cands {
        let spec1 = first.spec(&typical(first)).unwrap();
        let sub = dir.join(first.name());
        std::fs::create_dir_all(&sub).unwrap();
        let manifest = common::make_log(&sub, &toml_of(&spec1), 11, 12.0);
        let data = MeasuredData::load(&manifest).unwrap();
        let ev = Evaluator::new(&data, data.horizon_s);
        // As the search does once an effect is accepted: beam tracks with it.
        ev.set_track_effects(std::slice::from_ref(&spec1));
        let e1 = ev.evaluate(std::slice::from_ref(&spec1), None).unwrap();
        // The candidates' ranges on this log (saturation's neutral limit is its largest input).
        let here = candidates(&data, &data.rig.plant);
        for second in here.iter().filter(|c| c.name() != first.name()) {
            let spec2 = second.spec(&neutral(second)).unwrap();
            let e2 = match ev.evaluate(&[spec1.clone(), spec2], Some(&e1.inner)) {
                Ok(e) => e,
                // Two bands on one rig: not a pair the search tries.
                Err(bb_core::Error::Scenario(_)) => continue,
                Err(e) => panic!("{} + {}: {e}", first.name(), second.name()),
            };
            let d = e2.rss - e1.rss;
            report.push(format!(
                "{:<18} + {:<18} at neutral: rss {:.3} -> {:.3} ({d:+.3})",
                first.name(),
                second.name(),
                e1.rss,
                e2.rss
            ));
            // Within half of one parameter's BIC penalty (ln 480 = 6.2 here): the window
            // fits warm-started from the earlier model's converge to within a few 0.1 of
            // its cost, and a neutral candidate must stay far from the -10 of acceptance.
            if d.abs() > 3.0 {
                bad.push(report.last().unwrap().clone());
            }
        }
    }
    std::fs::remove_dir_all(&dir).ok();
    eprintln!("{}", report.join("\n"));
    assert!(
        bad.is_empty(),
        "candidates at neutral that change the cost:\n{}",
        bad.join("\n")
    );
}

#[test]
fn test_a_band_within_one_count_of_its_beam_angle_excludes_no_neutral_value() {
    // The shared logs measure the beam angle in counts of 4.9087e-4 rad: a band's widths
    // are resolved to that, every other parameter to no limit.
    let data = MeasuredData::load(&common::shared_synthetic().join("null/fit.toml")).unwrap();
    let q = data.sensors.alpha_quantum;
    assert!((q - 4.9087e-4).abs() < 1e-12, "{q}");
    let cands = candidates(&data, &data.rig.plant);
    let mut band_params = 0;
    for c in &cands {
        for p in &c.params {
            let band = matches!(c.name(), "backlash" | "backlash_deadzone");
            assert_eq!(
                p.resolution,
                if band { q } else { 0.0 },
                "{} {}",
                c.name(),
                p.name
            );
            band_params += usize::from(band);
        }
    }
    assert_eq!(band_params, 3);
    let a1 = &cands
        .iter()
        .find(|c| c.name() == "backlash_deadzone")
        .unwrap()
        .params[0];
    // A sub-count play with a tight interval (the spurious band of a two-stick-slip log,
    // a1 7e-5 rad) excludes nothing; a play of six counts with the same interval does.
    assert!(a1.unresolved(7e-5) && !a1.excludes_neutral(7e-5, 1e-5));
    assert!(!a1.unresolved(3e-3) && a1.excludes_neutral(3e-3, 1e-5));
    // Just beyond one count, an interval reaching into the count does not exclude it.
    assert!(!a1.excludes_neutral(q + 1e-4, 2e-4) && a1.excludes_neutral(q + 3e-4, 2e-4));
    // The DaISy rig's band acts on the commanded angle (`beam_angle`): no count limits it.
    let daisy = MeasuredData::load(&common::shared_synthetic().join("../daisy/fit.toml")).unwrap();
    for c in candidates(&daisy, &daisy.rig.plant) {
        for p in &c.params {
            assert_eq!(p.resolution, 0.0, "{} {}", c.name(), p.name);
        }
    }
}
