//! Force terms the simulator can hide in its logs (`synth --force-term EXPR`, issue 9
//! part 7), and pressure terms on the measured tank pressure (`synth --pressure-term
//! EXPR`, kPa): an expression of the simulation's own state, in the variables of
//! [`crate::effect_file::formula::VARIABLES`] (the true `d`, `v` = dd/dt, chamber and
//! tank gauge pressures, time, stroke and area), added to the simulated force of pump
//! and actuator logs in each kind's convention. The simulator evaluates it from its own
//! physics, never through a model's code.

use crate::effect_file::formula::{Formula, Vars};
use crate::{Error, Result};

/// The kinds a force term is added to.
pub const KINDS: [crate::dataset::Kind; 2] =
    [crate::dataset::Kind::Pump, crate::dataset::Kind::Actuator];

/// Compiled force terms, summed.
#[derive(Debug, Clone, Default)]
pub struct ForceTerms(Vec<Formula>);

impl ForceTerms {
    /// Compile each expression (no parameters: numbers only beside the variables); the
    /// error names the term and the character where it fails.
    pub fn compile(exprs: &[String]) -> Result<ForceTerms> {
        Self::compile_as("--force-term", exprs)
    }

    /// [`ForceTerms::compile`], the errors naming the option `flag` that gave the terms.
    pub fn compile_as(flag: &str, exprs: &[String]) -> Result<ForceTerms> {
        exprs
            .iter()
            .map(|x| {
                Formula::compile(x, &[]).map_err(|e| {
                    Error::Data(format!(
                        "synth: {flag} \"{x}\", at character {}: {}",
                        e.offset + 1,
                        e.message
                    ))
                })
            })
            .collect::<Result<Vec<_>>>()
            .map(ForceTerms)
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// The sum of the terms at one sample, N (kPa for pressure terms; a term undefined
    /// there counts 0).
    pub fn at(&self, x: &Vars) -> f64 {
        self.0
            .iter()
            .map(|f| f.eval(x, &[]))
            .filter(|v| v.is_finite())
            .sum()
    }
}
