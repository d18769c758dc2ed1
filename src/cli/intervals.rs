//! `--intervals`: how every `fit-*` command finds its parameters' 95 % intervals
//! (src/fit/uncertainty.rs).

use sysid::fit::IntervalMethod;

/// `--intervals`: profile likelihood, covariance, or none.
#[derive(clap::Args, Debug, Clone)]
pub struct IntervalsArg {
    /// 95 % intervals of the parameters: `profile` (likelihood profile, every other
    /// parameter re-optimised), `covariance` (value -+ 1.96 stderr) or `none`; by default
    /// the profile when the first parameter's profile projects the whole to cost less than
    /// 5x the fit's evaluations, else the covariance (with a note)
    #[arg(long, value_name = "METHOD")]
    pub intervals: Option<String>,
}

impl IntervalsArg {
    /// The method asked for; an unknown name is bad input.
    pub fn method(&self) -> Result<IntervalMethod, sysid::Error> {
        let Some(name) = &self.intervals else {
            return Ok(IntervalMethod::Auto);
        };
        match IntervalMethod::from_name(name) {
            Some(IntervalMethod::Auto) | None => Err(sysid::Error::Data(format!(
                "--intervals: unknown method `{name}`; use profile, covariance or none"
            ))),
            Some(m) => Ok(m),
        }
    }
}
