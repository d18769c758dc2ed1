//! The uncertainty section of a model file, as data: the 95 % interval of each parameter,
//! the correlation matrix and the confounded parameters. [`crate::fit::uncertainty`]
//! computes it (profile likelihood or `value -+ 1.96 stderr`, and `rho_ij =
//! C_ij / sqrt(C_ii C_jj)`).

use super::Covariance;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A 95 % interval in file units; an end is `None` where the data do not bound it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    /// lower end
    pub lo: Option<f64>,
    /// upper end
    pub hi: Option<f64>,
    /// the optimum sits at a physical bound of the parameter
    pub at_bound: bool,
}

/// Parameters the data pin only in combination.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Confounding {
    /// the parameters, by PHYSICS.md name
    pub parameters: Vec<String>,
    /// their correlation, for a pair with |rho| > [`crate::fit::uncertainty::RHO_CONFOUNDED`]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rho: Option<f64>,
    /// the singular value of the scaled Jacobian along a flat direction
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub singular_value: Option<f64>,
    /// the finding in words
    pub meaning: String,
}

/// The uncertainty section of a model file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Uncertainty {
    /// how the intervals were found: `profile`, `covariance` or `none`
    pub method: String,
    /// why the method differs from the one asked for, when it does
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
    /// 95 % interval of each parameter, by name
    #[serde(default)]
    pub intervals: BTreeMap<String, Interval>,
    /// the correlation matrix of the parameters (the covariance's order)
    pub correlation: Covariance,
    /// confounded pairs and flat directions
    #[serde(default)]
    pub confounded: Vec<Confounding>,
}
