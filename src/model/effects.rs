//! The catalogue of physical effects (PHYSICS.md section 6), which lives on the ground
//! floor in [`crate::effect`]; re-exported here for the code that names it through the
//! models.

pub use crate::effect::{Effect, Param, ParamSpec, Row, Start, Transform};
