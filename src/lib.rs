//! # sysid: system identification for the pneumatic augmentation of a hopping robot
//!
//! A one-legged hopping robot charges a tank with a pump in its leg and releases the
//! stored air through a solenoid valve into a pneumatic actuator for one explosive jump.
//! `sysid` identifies the models its controller and trajectory optimiser need (the pump,
//! the check valve, the actuator and the valve transient) from tensile-tester
//! force-displacement logs and valve-step logs, writes them as versioned model files,
//! draws SVG fit reports, and tells the user which physical effect a model is missing.
//!
//! The modules stand on floors (docs/ARCHITECTURE.md; `tests/floors.rs` keeps them): a
//! module uses its own floor and those below. From the ground up: [`stats`], [`effect`]
//! (the kinds of test and the catalogue of effects with their parameters as data),
//! [`units`], [`files`], [`progress`]; then [`log`] (reading exports), [`rig`] (the checked
//! rig description) and [`dataset`] (a folder of logs, typed per test, flagged rows left
//! out); then [`segment`] (motion between samples, strokes, valve edges) and
//! [`modelfile`] (versioned JSON); then [`model`] (the paper's and PHYSICS.md's models and
//! their effects), [`effect_file`] (user effects) and [`synth`]; then [`fit`] (least
//! squares); then [`diagnose`], [`plan`] and [`validate`]; and on top [`identify`] (one
//! fit entry for every kind: the parent, the start, the user effects), [`report`] (SVG)
//! and [`export`].
//! [`synth`] simulates the rig, with every effect of PHYSICS.md section 6.
//! [`progress`] lets the caller watch long work (fits, diagnoses, large reads); the
//! library itself never prints.
//!
//! ```no_run
//! use sysid::dataset::Dataset;
//! let ds = Dataset::open(std::path::Path::new("data")).unwrap();
//! for log in ds.pump_logs().unwrap() {
//!     println!("{}: {} rows", log.path.display(), log.t.len());
//! }
//! ```
#![deny(missing_docs)]

pub mod dataset;
pub mod diagnose;
pub mod effect;
pub mod effect_file;
pub mod error;
pub mod export;
pub mod files;
pub mod fit;
pub mod identify;
pub mod log;
pub mod model;
pub mod modelfile;
pub mod par;
pub mod plan;
pub mod progress;
pub mod report;
pub mod rig;
pub mod segment;
pub mod stats;
pub mod synth;
pub mod units;
pub mod validate;

pub use error::{Error, Result};

/// The version of this tool, as written into model files.
pub const TOOL_VERSION: &str = env!("CARGO_PKG_VERSION");
