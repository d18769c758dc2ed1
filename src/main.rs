//! `sysid`: the command line. Parses flags, calls the library, maps errors to exit codes
//! (2 bad input, 1 a check that failed, 0 fine). Nothing else lives here.

use clap::{Parser, Subcommand};
use std::process::ExitCode;

mod cli;

/// System identification for the pneumatic augmentation of a hopping robot: read
/// tensile-tester logs, fit the pump, actuator and valve-transient models, report, diagnose.
#[derive(Parser)]
#[command(name = "sysid", version, about, long_about = None, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Show what sysid finds in a log or a data set: dialect, channels, units, flags.
    Inspect(cli::inspect::Args),
    /// Simulate the rig (PHYSICS.md) and write a whole data set with noise.
    Synth(cli::synth::Args),
    /// Fit the pump model (Boyle-law or the paper's stage-wise polynomials) to pump logs.
    FitPump(cli::fit_pump::Args),
    /// Fit the quasi-static actuator force curve to actuator logs.
    FitActuator(cli::fit_actuator::Args),
    /// Fit the valve-step transient ODE k1 d'' + k2 d' + k3 d = s_v(t) to transient logs.
    FitTransient(cli::fit_transient::Args),
    /// Draw SVG figures of a model against its data.
    Report(cli::report::Args),
    /// Compare a model with measurements: RMSE and fit % per file and regime, the worst stretch.
    Compare(cli::compare::Args),
    /// Where a model fails and which physical effect of the catalogue is missing.
    Diagnose(cli::diagnose::Args),
    /// List every version of a kind's model with its effects and error, and draw the error waterfall.
    History(cli::history::Args),
    /// Check model files: schema, physical bounds, stale data, limits, and (with --data) a refit.
    Validate(cli::validate::Args),
    /// Write model files as C99 (for the controller) or MATLAB functions (for Simulink and optimisers).
    Export(cli::export::Args),
    /// Which test to run next: candidate tests scored by the information they add to the model.
    Plan(cli::plan::Args),
}

/// One malloc arena for every thread (glibc). The threads that read, segment and fit
/// allocate buffers that outlive them, and memory freed in one arena cannot serve
/// another: with an arena per thread, the peak RSS of `fit-pump` on a 1.29M-row set rose
/// from 146 to 164-173 MB (past 4x the parsed columns), with one it stays at 146 MB and
/// no slower (the hot loops do not allocate).
fn one_malloc_arena() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets an allocator parameter; called first, before any thread.
    unsafe {
        libc::mallopt(libc::M_ARENA_MAX, 1);
    }
}

fn main() -> ExitCode {
    one_malloc_arena();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Inspect(a) => cli::inspect::run(a),
        Command::Synth(a) => cli::synth::run(a),
        Command::FitPump(a) => cli::fit_pump::run(a),
        Command::FitActuator(a) => cli::fit_actuator::run(a),
        Command::FitTransient(a) => cli::fit_transient::run(a),
        Command::Report(a) => cli::report::run(a),
        Command::Validate(a) => cli::validate::run(a),
        Command::Diagnose(a) => cli::diagnose::run(a),
        Command::Compare(a) => cli::compare::run(a),
        Command::History(a) => cli::history::run(a),
        Command::Export(a) => cli::export::run(a),
        Command::Plan(a) => cli::plan::run(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => cli::report_error(&e),
    }
}
