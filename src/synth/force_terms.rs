//! Force terms the simulator can hide in its logs (`synth --force-term EXPR`, issue 9
//! part 7), and pressure terms on the measured tank pressure (`synth --pressure-term
//! EXPR`, kPa): an expression of the simulation's own state, in the variables of
//! [`crate::effect_file::formula::VARIABLES`] (the true `d`, `v` = dd/dt, chamber and
//! tank gauge pressures, time, stroke and area), added to the simulated force of pump,
//! actuator and transient logs in each kind's convention (a transient's state: the held
//! `d`, `v = 0`, `P_t0`, `src/synth/transient.rs`). The simulator evaluates it from its own
//! physics, never through a model's code. The terms are read in the language of effect
//! files ([`crate::effect_file::syntax`]); a term that is NaN or infinite at a sample is
//! refused ([`Undefined`]), never written.

use crate::effect_file::formula::{Formula, Vars};
use crate::{Error, Result};
use std::sync::OnceLock;

/// The kinds a force term is added to (a pressure term: pump and actuator only, the
/// transient's tank pressure is held).
pub const KINDS: [crate::dataset::Kind; 3] = [
    crate::dataset::Kind::Pump,
    crate::dataset::Kind::Actuator,
    crate::dataset::Kind::Transient,
];

/// What a simulation of one log gives: sample times, noise-free channels and the log's
/// truth, or the first sample where a hidden term was not finite.
pub(crate) type Simulated<T> = std::result::Result<(Vec<f64>, super::Channels, T), Box<Undefined>>;

/// Compiled force terms, summed.
#[derive(Debug, Clone, Default)]
pub struct ForceTerms {
    terms: Vec<Formula>,
    /// the option that gave them, for messages
    flag: String,
    /// the first sample where a term was not finite
    undefined: OnceLock<Undefined>,
}

/// A term that was NaN or infinite at a sample of the simulation.
#[derive(Debug, Clone)]
pub struct Undefined {
    /// the option that gave it (`--force-term`)
    pub flag: String,
    /// the term as written
    pub term: String,
    /// the simulation's state there
    pub x: Vars,
    /// the values there, the part that fails and a guard ([`Formula::explain`])
    pub why: String,
}

impl Undefined {
    /// The refusal, naming the log `log` (`instron/pump/pump_01.csv`) and the sample's time.
    pub fn error(&self, log: &str) -> Error {
        Error::Data(format!(
            "synth: {} \"{}\" is not finite in {log} at t = {:.4} s, {}; nothing was written",
            self.flag, self.term, self.x[4], self.why
        ))
    }
}

impl ForceTerms {
    /// Compile each expression (no parameters: numbers only beside the variables); the
    /// error names the term and the character where it fails.
    pub fn compile(exprs: &[String]) -> Result<ForceTerms> {
        Self::compile_as("--force-term", exprs)
    }

    /// [`ForceTerms::compile`], the errors naming the option `flag` that gave the terms.
    pub fn compile_as(flag: &str, exprs: &[String]) -> Result<ForceTerms> {
        let terms = exprs
            .iter()
            .map(|x| {
                Formula::compile(x, &[])
                    .map_err(|e| Error::Data(format!("synth: {flag} \"{x}\": {}", e.message)))
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(ForceTerms {
            terms,
            flag: flag.to_string(),
            undefined: OnceLock::new(),
        })
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.terms.is_empty()
    }

    /// The sum of the terms at one sample, N (kPa for pressure terms); not finite where a
    /// term is undefined there, the first such sample kept for [`ForceTerms::defined`].
    pub fn at(&self, x: &Vars) -> f64 {
        let mut sum = 0.0;
        for f in &self.terms {
            let v = f.eval(x, &[]);
            if !v.is_finite() {
                self.undefined.get_or_init(|| Undefined {
                    flag: self.flag.clone(),
                    term: f.text().to_string(),
                    x: *x,
                    why: f.explain(x, &[]),
                });
            }
            sum += v;
        }
        sum
    }

    /// `Err` with the first sample where a term was not finite, if any.
    pub fn defined(&self) -> std::result::Result<(), Box<Undefined>> {
        match self.undefined.get() {
            Some(u) => Err(Box::new(u.clone())),
            None => Ok(()),
        }
    }
}
