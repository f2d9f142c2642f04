//! Criterion benchmarks of bbsim live in the `[[bench]]` targets of this crate.
