//! Diagnosis: where a model fails and which physical effect of the catalogue is missing
//! (issue 5). [`residuals`] analyses a residual (whiteness, correlation with the physical
//! variables effects act through, spectral peaks); [`engine`] fits every missing effect
//! as the model plus that effect and ranks them; a [`subject::Subject`] is what each kind
//! of model provides for that.

pub mod actuator;
pub mod by_file;
pub mod candidate;
pub mod compare;
pub mod custom;
pub mod defined;
pub mod engine;
pub mod evidence;
pub mod outliers;
#[cfg(feature = "polars")]
pub mod parquet;
pub mod pump;
pub mod residuals;
pub mod rig;
pub mod signature;
pub mod subject;
pub mod table;
pub mod transient;
pub mod user_effect;
pub mod verdict;

pub use candidate::seed_user_start;
pub use engine::{diagnose, Candidate, Diagnosis};
pub use signature::{signature, Signature, SignatureTerm};
pub use subject::{Evaluation, Part, Subject, Variable};
