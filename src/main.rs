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
    /// Fit every kind of a data set jointly: one model of the whole rig, the shared tank and bore once, the kinds compared.
    FitRig(cli::fit_rig::Args),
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

/// The allocator's settings (glibc), set before any thread starts:
/// - **one malloc arena for every thread.** The threads that read, segment and fit
///   allocate buffers that outlive them, and memory freed in one arena cannot serve
///   another: with an arena per thread, the peak RSS of `fit-pump` on a 1.29M-row set
///   rose from 146 to 164-173 MB (past 4x the parsed columns); with one it stays at
///   146 MB and no slower (the hot loops do not allocate);
/// - **buffers below 64 MiB from the heap, and the heap never trimmed during a run.**
///   A fit allocates and frees column-sized buffers (residuals, weights, predictions:
///   0.6 MB for an 80k-row log) again and again. By default each one above 128 KiB is
///   its own `mmap`, faulted in page by page and zeroed by the kernel each time; from the
///   heap, a freed buffer serves the next. `fit-pump` on a 161k-row set went from 0.106
///   to 0.097 s and on the 1.29M-row set from 0.87 to 0.69 s, at the same peak RSS
///   (147-148 MB: what is freed is reused, not added).
fn tune_malloc() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets allocator parameters; called first, before any thread.
    unsafe {
        libc::mallopt(libc::M_ARENA_MAX, 1);
        libc::mallopt(libc::M_MMAP_THRESHOLD, 64 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 256 << 20);
    }
}

fn main() -> ExitCode {
    tune_malloc();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Inspect(a) => cli::inspect::run(a),
        Command::Synth(a) => cli::synth::run(a),
        Command::FitPump(a) => cli::fit_pump::run(a),
        Command::FitActuator(a) => cli::fit_actuator::run(a),
        Command::FitTransient(a) => cli::fit_transient::run(a),
        Command::FitRig(a) => cli::fit_rig::run(a),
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
