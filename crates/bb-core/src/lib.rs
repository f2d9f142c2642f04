//! # bb-core: the ball-and-beam rig as it really behaves
//!
//! A sampled-data loop around a hybrid plant: the ball sees the beam through a backlash
//! (with an optional deadzone region, He Zhen et al. 2007 eqs. 6-9), frictions stick and
//! slip, the input is delayed, lagged and saturated, and every mode switch is located on the
//! integrator's dense output and integrated across exactly.
//!
//! Tour:
//! - [`scenario::Scenario`]: a validated scenario (TOML, FORMATS.md section 3);
//! - [`rig::Rig`]: plant family ([`plant::PlantModel`]) plus effects, with the hybrid modes,
//!   guards and resets;
//! - [`integrate`]: RK4 and Dormand-Prince 5(4) with event location;
//! - [`controller`]: sampled controllers and their design (ZOH, Ackermann);
//! - [`sim::simulate`]: the loop; [`analysis::summarize`]: the run summary.
//!
//! ```
//! use bb_core::{scenario::Scenario, sim::simulate, analysis::summarize};
//! let text = r#"
//! [plant]
//! model = "he2007"
//! equations = "linear"
//! m = 0.27
//! r = 0.02
//! Ib = 4.32e-5
//! Iw = 0.1402
//! g = 9.8
//! J = 0.1402
//! input_gain = 0.49
//! [[effect]]
//! kind = "backlash"
//! a1 = 0.007
//! [controller]
//! kind = "state_feedback"
//! sample_time = 0.05
//! poles = [-1.0, -5.0, -15.0, -15.0]
//! [reference]
//! kind = "constant"
//! value = 0.1
//! [sim]
//! t_end = 5.0
//! "#;
//! let sc = Scenario::from_toml_str(text, "example", None).unwrap();
//! let run = simulate(&sc).unwrap();
//! let summary = summarize(&sc, &run);
//! assert!((summary.controller.unwrap().k[0] - 25.0418).abs() < 1e-3);
//! assert!(run.stats.events > 0);
//! ```
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod analysis;
pub mod controller;
pub mod data;
pub mod describing_function;
pub mod effects;
pub mod error;
pub mod fit;
pub mod integrate;
pub mod linear;
pub mod measured;
pub mod plant;
pub mod rig;
pub mod scenario;
pub mod signal;
pub mod sim;
pub mod sweep;
#[cfg(any(test, feature = "test-models"))]
pub mod test_models;

pub use error::{Error, Result};
