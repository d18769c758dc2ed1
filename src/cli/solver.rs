//! `--solver`: which least-squares solver the fits use (src/fit/lm.rs, src/fit/nonlinear.rs).

/// `--solver`: the least-squares solver.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct SolverArg {
    /// the least-squares solver: `lm` (Levenberg-Marquardt on streamed normal equations,
    /// the default) or `minpack` (the MINPACK port on the dense Jacobian, kept for one
    /// release)
    #[arg(long, value_name = "SOLVER")]
    pub solver: Option<String>,
}

impl SolverArg {
    /// The solver asked for, else `kind`'s default; an unknown name is bad input.
    pub fn solver(&self, kind: sysid::dataset::Kind) -> Result<sysid::fit::Solver, sysid::Error> {
        let Some(name) = &self.solver else {
            return Ok(sysid::fit::Solver::default_for(kind));
        };
        sysid::fit::Solver::from_name(name).ok_or_else(|| {
            sysid::Error::Data(format!(
                "--solver: unknown solver `{name}`; use lm or minpack"
            ))
        })
    }
}
