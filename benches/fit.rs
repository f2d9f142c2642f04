//! Criterion benchmarks of the measured-data loop's unit of work: one evaluation of a model
//! on a log (every 1 s window's initial state fitted), the call a fit makes thousands of
//! times (issue "A fit you can trust", item 4). The model is the slowest kind of the
//! held-out band logs: a backlash-deadzone band, an input delay and ball damping, on the
//! shared backlash log (120 windows of 20 samples, two outputs).
//!
//! - `cold`: from each window's starting guess (a polish, or a model's first evaluation).
//! - `warm`: from the fits of the same model with the band 1 % wider (a line search's next
//!   point).

use bb_core::fit::Evaluator;
use bb_core::measured::MeasuredData;
use bb_core::test_models::band_delay_damping as model;
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::path::PathBuf;

fn bench_evaluation(c: &mut Criterion) {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/data/synthetic/backlash/fit.toml");
    let data = MeasuredData::load(&p).expect("shared backlash log");
    let ev = Evaluator::new(&data, data.horizon_s);
    // The beam track is computed once, with the first evaluation (as in a search).
    let warm = ev
        .evaluate(&model(0.00303), None)
        .expect("evaluation")
        .inner;
    let mut g = c.benchmark_group("evaluation_band_delay_damping_120_windows");
    g.sample_size(10);
    // The evaluator remembers its last evaluations: each iteration's band is wider by
    // another 1e-9 (the same beam track, the same cost to the eye, another model).
    let mut k = 0u32;
    let mut next = || {
        k += 1;
        model(0.003 * (1.0 + 1e-9 * f64::from(k)))
    };
    g.bench_function("cold", |b| {
        b.iter(|| ev.evaluate(black_box(&next()), None).unwrap().rss)
    });
    g.bench_function("warm", |b| {
        b.iter(|| ev.evaluate(black_box(&next()), Some(&warm)).unwrap().rss)
    });
    g.finish();
}

criterion_group!(benches, bench_evaluation);
criterion_main!(benches);
