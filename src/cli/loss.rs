//! `--loss`: the loss every `fit-*` command minimises (src/fit/robust.rs).

/// `--loss`: the loss a fit minimises.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct LossArg {
    /// the loss: squares, or huber / soft-l1 for a fit robust to glitches (iteratively
    /// reweighted; thresholds in noise floors)
    #[arg(long, value_name = "LOSS", default_value = "squares")]
    pub loss: String,
}

impl LossArg {
    /// The loss asked for; an unknown name is bad input.
    pub fn loss(&self) -> Result<sysid::fit::Loss, sysid::Error> {
        sysid::fit::Loss::from_name(&self.loss).ok_or_else(|| {
            sysid::Error::Data(format!(
                "--loss: unknown loss `{}`; use squares, huber or soft-l1",
                self.loss
            ))
        })
    }

    /// Record a robust loss in the model file.
    pub fn record(&self, file: &mut sysid::modelfile::ModelFile) -> Result<(), sysid::Error> {
        let loss = self.loss()?;
        file.loss = (loss != sysid::fit::Loss::Squares).then(|| loss.name().to_string());
        Ok(())
    }
}
