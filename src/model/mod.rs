//! The models `sysid` fits: the pump (PHYSICS.md section 3, the paper's eqs. 1-5), the
//! quasi-static actuator (section 4, eq. 6), the valve transient (section 5, eqs. 7-8),
//! the lumped pneumatic force (eq. 9), the catalogue of physical effects (section 6), and
//! the delta-method bands their parameters' covariance puts on their outputs.

pub mod effects;
pub mod pump;

pub use effects::{Effect, ParamSpec};
pub mod actuator;
pub mod band;
pub mod dual;
pub mod lag;
pub mod lumped;
pub mod offset;
pub mod transient;
