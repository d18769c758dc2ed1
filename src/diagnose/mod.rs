//! Diagnosis: where a model fails and which physical effect of the catalogue is missing
//! (issue 5). [`residuals`] analyses a residual: whiteness, correlation with the physical
//! variables effects act through, spectral peaks.

pub mod residuals;
