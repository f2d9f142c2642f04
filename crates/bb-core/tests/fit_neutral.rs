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
