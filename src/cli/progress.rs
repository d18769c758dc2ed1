//! Progress bars on stderr (indicatif) for the library's progress events: one line per
//! candidate of a diagnosis, a line per fit with its evaluations and cost, a bar per
//! large read. Only on a terminal and without `--json`; anywhere else nothing is drawn.

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::collections::HashMap;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use sysid::progress::{self, Event, ReadStage, Scope, Sink};

/// Show progress on stderr until the returned scope is dropped, when stderr is a terminal
/// and the output is not JSON.
pub fn show(json: bool) -> Option<Scope> {
    (!json && std::io::stderr().is_terminal()).then(|| progress::install(Arc::new(Bars::new())))
}

/// The indicatif sink.
struct Bars {
    multi: MultiProgress,
    state: Mutex<State>,
}

#[derive(Default)]
struct State {
    /// a running candidate's line, and how many fits it has started
    candidates: HashMap<String, (ProgressBar, usize)>,
    /// the line of a fit outside any candidate
    fits: HashMap<u64, ProgressBar>,
    /// the bar of a large read
    reads: HashMap<PathBuf, ProgressBar>,
}

const TICK: Duration = Duration::from_millis(120);

fn style(template: &str) -> ProgressStyle {
    ProgressStyle::with_template(template).expect("a valid progress template")
}

fn running() -> ProgressStyle {
    style("{spinner:.cyan} {prefix:<20} {elapsed:>4} {wide_msg}")
}

fn done() -> ProgressStyle {
    style("{prefix:<22} {wide_msg}")
}

fn cost(iterations: usize, evaluations: usize, cost: f64) -> String {
    let s = if evaluations == 1 { "" } else { "s" };
    format!("iteration {iterations}, {evaluations} evaluation{s}, cost {cost:.6e}")
}

fn outcome(elapsed: Duration, earns: bool, delta_bic: f64, rmse: f64, why: Option<&str>) -> String {
    let time = format!("{:>6.1} s", elapsed.as_secs_f64());
    if !delta_bic.is_finite() {
        // The innermost reason; the report below gives the whole chain.
        let reason = why.and_then(|w| w.rsplit(": ").next()).unwrap_or("");
        return format!("{time}  fit failed: {reason}");
    }
    let numbers = format!("dBIC {delta_bic:>10.1}, RMSE {rmse:.4} N");
    if earns {
        format!("{time}  {numbers}  earns its parameter")
    } else {
        format!("{time}  {numbers}  {}", why.unwrap_or("does not earn it"))
    }
}

impl Bars {
    fn new() -> Bars {
        Bars {
            multi: MultiProgress::with_draw_target(ProgressDrawTarget::stderr()),
            state: Mutex::new(State::default()),
        }
    }

    fn spinner(&self, prefix: String, msg: String) -> ProgressBar {
        let pb = self.multi.add(ProgressBar::new_spinner());
        pb.set_style(running());
        pb.set_prefix(prefix);
        pb.set_message(msg);
        pb.enable_steady_tick(TICK);
        pb
    }
}

impl Sink for Bars {
    fn event(&self, task: Option<&str>, event: &Event<'_>) {
        let mut st = self.state.lock().unwrap_or_else(|e| e.into_inner());
        let st = &mut *st;
        match *event {
            Event::CandidateStarted { effect } => {
                let pb = self.spinner(effect.to_string(), "fitting ...".into());
                st.candidates.insert(effect.to_string(), (pb, 0));
            }
            Event::CandidateFinished {
                effect,
                elapsed,
                earns,
                delta_bic,
                rmse_force_n,
                why_not,
            } => {
                if let Some((pb, _)) = st.candidates.remove(effect) {
                    pb.set_style(done());
                    pb.set_prefix(format!("{} {effect}", if earns { "+" } else { " " }));
                    let what = outcome(elapsed, earns, delta_bic, rmse_force_n, why_not);
                    pb.finish_with_message(what);
                }
            }
            Event::FitStarted {
                fit,
                parameters,
                residuals,
                cost,
            } => {
                let what =
                    format!("{parameters} parameters, {residuals} residuals, cost {cost:.6e}");
                self.fit_started(st, task, fit, what);
            }
            Event::FitProgress {
                fit,
                iterations,
                evaluations,
                cost: c,
            } => {
                let now = cost(iterations, evaluations, c);
                match task.and_then(|t| st.candidates.get(t)) {
                    Some((pb, n)) => pb.set_message(format!("fit {n}: {now}")),
                    None => {
                        if let Some(pb) = st.fits.get(&fit) {
                            pb.set_message(now);
                        }
                    }
                }
            }
            Event::FitFinished {
                fit,
                iterations,
                evaluations,
                cost: c,
                ok,
            } => {
                if let Some(pb) = st.fits.remove(&fit) {
                    fit_finished(&pb, task, ok, iterations, evaluations, c);
                }
            }
            Event::Read {
                path,
                stage,
                done,
                total,
            } => self.read(st, path, stage, done, total),
            _ => {}
        }
    }
}

impl Bars {
    /// A fit began: a line of its own, or the next fit of the candidate it belongs to.
    fn fit_started(&self, st: &mut State, task: Option<&str>, fit: u64, what: String) {
        match task.and_then(|t| st.candidates.get_mut(t)) {
            Some((pb, n)) => {
                *n += 1;
                pb.set_message(format!("fit {n}: {what}"));
            }
            None => {
                let pb = self.spinner(task.unwrap_or("fit").to_string(), what);
                st.fits.insert(fit, pb);
            }
        }
    }

    /// A file is being read: its bar, by bytes, loading then parsing; cleared when done.
    fn read(
        &self,
        st: &mut State,
        path: &std::path::Path,
        stage: ReadStage,
        done: u64,
        total: u64,
    ) {
        let pb = st.reads.entry(path.to_path_buf()).or_insert_with(|| {
            let pb = self.multi.add(ProgressBar::new(total));
            pb.set_style(style(
                "{prefix} {msg:<8} [{bar:30}] {bytes}/{total_bytes} ({binary_bytes_per_sec})",
            ));
            pb.set_prefix(path.display().to_string());
            pb
        });
        let label = match stage {
            ReadStage::Loading => "loading",
            ReadStage::Parsing => "parsing",
        };
        if pb.message() != label {
            pb.set_message(label);
            pb.set_length(total);
            pb.reset();
        }
        pb.set_position(done);
        if stage == ReadStage::Parsing && done >= total {
            if let Some(pb) = st.reads.remove(path) {
                pb.finish_and_clear();
            }
        }
    }
}

/// A fit's line when it ends: its time, iterations, evaluations and cost.
fn fit_finished(
    pb: &ProgressBar,
    task: Option<&str>,
    ok: bool,
    iterations: usize,
    evaluations: usize,
    c: f64,
) {
    let secs = pb.elapsed().as_secs_f64();
    pb.set_style(done());
    let name = task.unwrap_or("fit");
    pb.set_prefix(if ok {
        name.to_string()
    } else {
        format!("{name} (failed)")
    });
    let s = if iterations == 1 { "" } else { "s" };
    pb.finish_with_message(format!(
        "{secs:>6.1} s  {iterations} iteration{s}, {evaluations} evaluations, cost {c:.6e}"
    ));
}

impl Drop for Bars {
    fn drop(&mut self) {
        // Work that ended in an error leaves no half-drawn line above the message.
        let st = self.state.get_mut().unwrap_or_else(|e| e.into_inner());
        let open = st.candidates.drain().map(|(_, (pb, _))| pb);
        for pb in open.chain(st.fits.drain().map(|(_, pb)| pb)) {
            pb.finish_and_clear();
        }
        for (_, pb) in st.reads.drain() {
            pb.finish_and_clear();
        }
    }
}
