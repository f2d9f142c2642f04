//! Criterion benchmarks of one 120 s He Zhen K_d1 run with pure backlash (the Fig. 6 limit
//! cycle), with both integrators.

use bb_core::scenario::Scenario;
use bb_core::sim::simulate;
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::path::PathBuf;

fn kd1() -> Scenario {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenarios/he2007_kd1_backlash.toml");
    Scenario::load(&p).expect("shipped scenario")
}

fn with(sc: &Scenario, sets: &[(&str, toml::Value)]) -> Scenario {
    sc.with_overrides(sets).expect("valid overrides")
}

fn bench_kd1_backlash(c: &mut Criterion) {
    let base = kd1();
    // Log only at the controller samples, as a sweep or a fit would.
    let log = ("sim.log_dt", toml::Value::Float(0.05));
    let dopri_8 = with(
        &base,
        &[
            log.clone(),
            ("sim.rtol", toml::Value::Float(1e-8)),
            ("sim.atol", toml::Value::Float(1e-10)),
        ],
    );
    let dopri_10 = with(&base, &[log.clone()]);
    let mut rk4_file = base.file.clone();
    rk4_file.sim.integrator = Some("rk4".into());
    rk4_file.sim.dt = Some(0.0005);
    rk4_file.sim.rtol = None;
    rk4_file.sim.atol = None;
    rk4_file.sim.log_dt = Some(0.05);
    let rk4 = Scenario::from_file(rk4_file, "rk4", None).expect("valid");

    let mut g = c.benchmark_group("kd1_backlash_120s");
    g.sample_size(20);
    g.bench_function("dopri5_rtol1e-8", |b| {
        b.iter(|| simulate(black_box(&dopri_8)).unwrap())
    });
    g.bench_function("dopri5_rtol1e-10", |b| {
        b.iter(|| simulate(black_box(&dopri_10)).unwrap())
    });
    g.bench_function("rk4_dt0.5ms", |b| {
        b.iter(|| simulate(black_box(&rk4)).unwrap())
    });
    g.finish();
}

/// Run `samples` random samples of `params` on `threads` threads; the number of rows.
fn run_sweep(
    sc: &Scenario,
    params: &[bb_core::sweep::SweepParam],
    samples: usize,
    threads: usize,
) -> usize {
    use bb_core::sweep::{sweep, Plan, SweepOptions};
    let mut n = 0;
    sweep(
        sc,
        params,
        Plan::Random { samples },
        SweepOptions {
            threads: Some(threads),
            ..SweepOptions::default()
        },
        |r| {
            n += r.len();
            Ok(())
        },
        |_, _| std::ops::ControlFlow::Continue(()),
    )
    .unwrap();
    n
}

fn bench_sweep(c: &mut Criterion) {
    use bb_core::sweep::{Draw, SweepParam};
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../scenarios/he2007_kd1_deadzone_square_sweep.toml");
    let sc = Scenario::load(&p).expect("shipped scenario");
    let params = vec![
        SweepParam {
            path: "effect.0.a2".into(),
            draw: Draw::Uniform {
                lo: 0.006,
                hi: 0.0072,
            },
        },
        SweepParam {
            path: "effect.0.a1".into(),
            draw: Draw::Uniform {
                lo: 0.0065,
                hi: 0.0075,
            },
        },
    ];
    let mut g = c.benchmark_group("sweep_a1a2_square_80s");
    g.sample_size(10);
    for threads in [1usize, 2] {
        g.bench_function(format!("1000_samples_{threads}_threads"), |b| {
            b.iter(|| black_box(run_sweep(&sc, &params, 1000, threads)))
        });
    }
    g.finish();
    // The figure: a 10,000-sample a2 sweep of the square-wave scenario on 2 cores.
    let a2 = vec![params[0].clone()];
    let mut g = c.benchmark_group("sweep_a2_square_80s");
    g.sample_size(10);
    g.bench_function("10000_samples_2_threads", |b| {
        b.iter(|| black_box(run_sweep(&sc, &a2, 10_000, 2)))
    });
    g.finish();
}

criterion_group!(benches, bench_kd1_backlash, bench_sweep);
criterion_main!(benches);
