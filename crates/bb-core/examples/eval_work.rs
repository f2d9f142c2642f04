//! A fixed unit of the measured-data loop's work, for counting instructions rather than
//! timing it (issue "A fit you can trust", item 4): the shared machines' speed drifts by
//! more than the changes measured (one build's criterion evaluation benchmark moved by 19 %
//! between two runs), while an instruction count is the same on every run.
//!
//! One cold and three warm evaluations (every 1 s window's initial state fitted) of the
//! model of the criterion benchmark `benches/fit.rs`, a backlash-deadzone band, an input
//! delay and ball damping, on the shared backlash log; the band 1 %, 2 % and 3 % wider for
//! the warm ones. It prints the sum of the four costs, to compare changes meant to leave
//! the numbers as they were to the bit:
//!
//! ```sh
//! cargo build --release -p bb-core --example eval_work
//! RAYON_NUM_THREADS=1 valgrind --tool=callgrind --callgrind-out-file=/tmp/cg.out \
//!     target/release/examples/eval_work
//! ```
//!
//! (`Collected :` is the count; `callgrind_annotate /tmp/cg.out` says where it goes.)

use bb_core::fit::Evaluator;
use bb_core::measured::MeasuredData;
use bb_core::test_models::band_delay_damping as model;
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/synthetic/backlash/fit.toml");
    let data = MeasuredData::load(&p)?;
    let ev = Evaluator::new(&data, data.horizon_s);
    let cold = ev.evaluate(&model(0.00303), None)?;
    let mut total = cold.rss;
    for k in 1..4 {
        let a1 = 0.003 * (1.0 + 0.01 * f64::from(k));
        total += ev.evaluate(&model(a1), Some(&cold.inner))?.rss;
    }
    println!("sum of the four costs {total:.17e}");
    Ok(())
}
