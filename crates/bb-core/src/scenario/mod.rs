//! Scenario files (FORMATS.md section 3): raw serde types in [`file`], validation in
//! [`resolve`].

pub mod file;
pub mod resolve;

pub use file::ScenarioFile;
pub use resolve::{ControllerInfo, LimitCycleOptions, Scenario, Sensors, SimOptions};
