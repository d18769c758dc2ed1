//! `--solver`: which least-squares solver the fits use (src/fit/lm.rs, src/fit/nonlinear.rs).

/// `--solver`: the least-squares solver.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct SolverArg {
    /// the least-squares solver: `lm` (Levenberg-Marquardt on streamed normal equations,
    /// the default) or `minpack` (the MINPACK port on the dense Jacobian, kept for one
    /// release)
    #[arg(long, value_name = "SOLVER", default_value = "lm")]
    pub solver: String,
}

impl SolverArg {
    /// The solver asked for; an unknown name is bad input.
    pub fn solver(&self) -> Result<sysid::fit::Solver, sysid::Error> {
        sysid::fit::Solver::from_name(&self.solver).ok_or_else(|| {
            sysid::Error::Data(format!(
                "--solver: unknown solver `{}`; use lm or minpack",
                self.solver
            ))
        })
    }
}
