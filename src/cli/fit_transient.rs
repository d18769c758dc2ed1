//! `sysid fit-transient`: fit the valve-step ODE `k1 d'' + k2 d' + k3 d = s_v(t)`
//! (PHYSICS.md section 5, the paper's eqs. 7-8) jointly to every transient log and write a
//! new model file version.

use std::path::PathBuf;
use std::process::ExitCode;
use sysid::dataset::Kind;
use sysid::identify::KindOptions;

/// Arguments of `sysid fit-transient`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub fit: super::fit_args::FitArgs<super::fit_args::Transient>,
    /// normalise each log by F_static(d_hold) of this actuator model file instead of its plateau
    #[arg(long = "static", value_name = "MODEL_FILE")]
    pub static_model: Option<PathBuf>,
}

/// Run `sysid fit-transient`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let static_model = match &args.static_model {
        None => None,
        Some(p) => {
            let m = super::load_model(p)?;
            if m.kind != Kind::Actuator {
                return Err(super::bad(format!(
                    "--static {}: expected an actuator model file (fits/actuator/vNNNN.json), found a {} one",
                    p.display(),
                    m.kind.name()
                )));
            }
            Some((p.clone(), m))
        }
    };
    let what = "the transient ODE";
    super::fit_args::run(&args.fit, KindOptions::Transient(static_model), what)
}
