//! Progress of long work: the library reports [`Event`]s, whoever runs it decides whether
//! and how to show them. The library never prints; a program that wants progress installs
//! a [`Sink`] for the work it runs (`sysid`'s command line draws bars on a terminal).
//!
//! Without a sink every report is a check of a thread-local and nothing else. The sink is
//! scoped to a thread ([`install`], [`Context::enter`]); where the library spawns threads
//! that report (the candidate fits of a diagnosis), it carries the caller's [`Context`]
//! into them, with a task name saying which candidate an event belongs to.
//!
//! Hot loops report through throttles: a fit reports its first evaluation, then at most
//! once every [`INTERVAL`], then its end; a read reports only for files over
//! [`READ_MIN_BYTES`], at most once every [`INTERVAL`].
//!
//! ```
//! use std::sync::{Arc, Mutex};
//! use sysid::progress::{self, Event, Sink};
//!
//! #[derive(Default)]
//! struct Count(Mutex<usize>);
//! impl Sink for Count {
//!     fn event(&self, _task: Option<&str>, _event: &Event<'_>) {
//!         *self.0.lock().unwrap() += 1;
//!     }
//! }
//! let sink = Arc::new(Count::default());
//! let _scope = progress::install(sink.clone());
//! // ... fits and reads on this thread now report to `sink` ...
//! ```

use std::cell::{Cell, RefCell};
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Files larger than this (in bytes, 10 MB) report their reading.
pub const READ_MIN_BYTES: u64 = 10_000_000;

/// Throttled reports come at most this often.
pub const INTERVAL: Duration = Duration::from_millis(100);

/// Which part of reading a log a [`Event::Read`] counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReadStage {
    /// bytes loaded from the file, of its size
    Loading,
    /// bytes of the decoded text parsed into rows, of the text's length
    Parsing,
}

/// Something long work has done.
#[derive(Debug, Clone, Copy)]
#[non_exhaustive]
pub enum Event<'a> {
    /// A diagnosis started fitting one candidate effect (in its own thread).
    CandidateStarted {
        /// the effect's name
        effect: &'a str,
    },
    /// A diagnosis finished fitting and scoring one candidate effect.
    CandidateFinished {
        /// the effect's name
        effect: &'a str,
        /// how long its fits and scoring took
        elapsed: Duration,
        /// whether it earns its parameter
        earns: bool,
        /// BIC of the model minus BIC with the effect (minus infinity when its fit failed)
        delta_bic: f64,
        /// force RMSE with the effect, N
        rmse_force_n: f64,
        /// when it does not earn its parameter, why
        why_not: Option<&'a str>,
    },
    /// A nonlinear least-squares fit started.
    FitStarted {
        /// this fit's number, unique in the process
        fit: u64,
        /// free parameters
        parameters: usize,
        /// residuals
        residuals: usize,
        /// the cost (sum of squared weighted residuals) at the start
        cost: f64,
    },
    /// A fit is under way (its first evaluation, then at most once every [`INTERVAL`]).
    FitProgress {
        /// the fit's number
        fit: u64,
        /// solver iterations so far (Jacobians computed)
        iterations: usize,
        /// residual evaluations so far, Jacobian columns included
        evaluations: usize,
        /// the lowest cost reached so far
        cost: f64,
    },
    /// A fit ended.
    FitFinished {
        /// the fit's number
        fit: u64,
        /// solver iterations (Jacobians computed)
        iterations: usize,
        /// residual evaluations, Jacobian columns included
        evaluations: usize,
        /// the lowest cost reached
        cost: f64,
        /// false when it ended in an error
        ok: bool,
    },
    /// Reading a large log (over [`READ_MIN_BYTES`]) is under way. The last event of each
    /// stage has `done == total`.
    Read {
        /// the file
        path: &'a Path,
        /// what is being counted
        stage: ReadStage,
        /// bytes done
        done: u64,
        /// bytes in all
        total: u64,
    },
}

/// Receives the events of the work it was installed for. Called from the threads doing
/// the work, so it must be quick and thread-safe.
pub trait Sink: Send + Sync {
    /// Take one event; `task` names what the reporting thread works on (a diagnosis
    /// names each candidate's thread after its effect), `None` outside any task.
    fn event(&self, task: Option<&str>, event: &Event<'_>);
}

/// Where a thread's events go: its sink and its task. Carry it into threads you spawn
/// with [`Context::current`] and [`Context::enter`].
#[derive(Clone, Default)]
pub struct Context {
    sink: Option<Arc<dyn Sink>>,
    task: Option<Arc<str>>,
}

thread_local! {
    static CURRENT: RefCell<Context> = RefCell::new(Context::default());
}

impl Context {
    /// This thread's context (no sink unless one was installed or entered).
    pub fn current() -> Context {
        CURRENT.with(|c| c.borrow().clone())
    }

    /// The same sink, working on `task`.
    pub fn with_task(&self, task: &str) -> Context {
        Context {
            sink: self.sink.clone(),
            task: Some(task.into()),
        }
    }

    /// Whether events reported under this context go anywhere.
    pub fn is_active(&self) -> bool {
        self.sink.is_some()
    }

    /// Run `f` with this context as the thread's, then restore the one before.
    pub fn enter<R>(&self, f: impl FnOnce() -> R) -> R {
        let _scope = Scope::set(self.clone());
        f()
    }

    /// Report `event` to this context's sink, if any.
    pub(crate) fn emit(&self, event: &Event<'_>) {
        if let Some(s) = &self.sink {
            s.event(self.task.as_deref(), event);
        }
    }
}

/// The current thread reports to a sink until this is dropped; then the context before
/// comes back. Returned by [`install`].
#[must_use = "the sink is uninstalled when the scope is dropped"]
pub struct Scope {
    previous: Option<Context>,
    // A scope belongs to the thread whose context it replaced.
    _not_send: std::marker::PhantomData<*const ()>,
}

impl Scope {
    fn set(ctx: Context) -> Scope {
        let previous = CURRENT.with(|c| c.replace(ctx));
        Scope {
            previous: Some(previous),
            _not_send: std::marker::PhantomData,
        }
    }
}

impl Drop for Scope {
    fn drop(&mut self) {
        if let Some(p) = self.previous.take() {
            CURRENT.with(|c| *c.borrow_mut() = p);
        }
    }
}

/// Send this thread's events (and those of the threads the library spawns for its work)
/// to `sink` until the returned scope is dropped.
pub fn install(sink: Arc<dyn Sink>) -> Scope {
    Scope::set(Context {
        sink: Some(sink),
        task: None,
    })
}

/// Report `event` to the current thread's sink, if any.
pub(crate) fn emit(event: &Event<'_>) {
    CURRENT.with(|c| c.borrow().emit(event));
}

/// Whether the current thread has a sink.
pub(crate) fn active() -> bool {
    CURRENT.with(|c| c.borrow().is_active())
}

/// Whether a throttled report is due: never reported, or the last one `INTERVAL` ago.
fn due(last: &Cell<Option<Instant>>) -> bool {
    let now = Instant::now();
    match last.get() {
        Some(t) if now.duration_since(t) < INTERVAL => false,
        _ => {
            last.set(Some(now));
            true
        }
    }
}

/// The reports of one fit: started, throttled progress, finished (also when dropped
/// unfinished, as `ok: false`). Exists only when a sink listens.
pub(crate) struct FitMeter {
    ctx: Context,
    fit: u64,
    last: Cell<Option<Instant>>,
    best: Cell<f64>,
    iterations: Cell<usize>,
    evaluations: Cell<usize>,
    finished: Cell<bool>,
}

impl FitMeter {
    /// Start metering a fit, when the current thread has a sink.
    pub(crate) fn start(parameters: usize, residuals: usize, cost: f64) -> Option<FitMeter> {
        static NEXT: AtomicU64 = AtomicU64::new(1);
        let ctx = Context::current();
        if !ctx.is_active() {
            return None;
        }
        let fit = NEXT.fetch_add(1, Ordering::Relaxed);
        ctx.emit(&Event::FitStarted {
            fit,
            parameters,
            residuals,
            cost,
        });
        Some(FitMeter {
            ctx,
            fit,
            last: Cell::new(None),
            best: Cell::new(cost),
            iterations: Cell::new(0),
            evaluations: Cell::new(0),
            finished: Cell::new(false),
        })
    }

    /// The solver computed a Jacobian: one more iteration.
    pub(crate) fn iteration(&self) {
        self.iterations.set(self.iterations.get() + 1);
    }

    /// One evaluation reached `cost` (not finite: outside the model's domain).
    pub(crate) fn tick(&self, evaluations: usize, cost: f64) {
        self.evaluations.set(evaluations);
        if cost < self.best.get() || !self.best.get().is_finite() {
            self.best.set(cost);
        }
        if due(&self.last) {
            self.ctx.emit(&Event::FitProgress {
                fit: self.fit,
                iterations: self.iterations.get(),
                evaluations,
                cost: self.best.get(),
            });
        }
    }

    /// The fit ended with `evaluations` and `cost`.
    pub(crate) fn finish(&self, evaluations: usize, cost: f64, ok: bool) {
        if self.finished.replace(true) {
            return;
        }
        self.ctx.emit(&Event::FitFinished {
            fit: self.fit,
            iterations: self.iterations.get(),
            evaluations,
            cost,
            ok,
        });
    }
}

impl Drop for FitMeter {
    fn drop(&mut self) {
        self.finish(self.evaluations.get(), self.best.get(), false);
    }
}

/// The reports of reading one large file, throttled. Exists only when a sink listens and
/// the file is over [`READ_MIN_BYTES`].
pub(crate) struct ReadMeter<'a> {
    ctx: Context,
    path: &'a Path,
    last: Cell<Option<Instant>>,
}

impl<'a> ReadMeter<'a> {
    /// Meter the reading of `path`, `size` bytes, when it is large and a sink listens.
    pub(crate) fn start(path: &'a Path, size: u64) -> Option<ReadMeter<'a>> {
        (size > READ_MIN_BYTES && active()).then(|| ReadMeter {
            ctx: Context::current(),
            path,
            last: Cell::new(None),
        })
    }

    /// `done` of `total` bytes of `stage` are done; the report is sent when due, and
    /// always at the end of a stage.
    pub(crate) fn tick(&self, stage: ReadStage, done: u64, total: u64) {
        if done >= total || due(&self.last) {
            self.ctx.emit(&Event::Read {
                path: self.path,
                stage,
                done: done.min(total),
                total,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    #[derive(Default)]
    struct Record(Mutex<Vec<(Option<String>, String)>>);
    impl Sink for Record {
        fn event(&self, task: Option<&str>, event: &Event<'_>) {
            self.0
                .lock()
                .unwrap()
                .push((task.map(str::to_string), format!("{event:?}")));
        }
    }

    #[test]
    fn nothing_is_reported_without_a_sink() {
        assert!(!active());
        assert!(FitMeter::start(2, 10, 1.0).is_none());
        assert!(ReadMeter::start(Path::new("x"), u64::MAX).is_none());
    }

    #[test]
    fn a_scope_reports_on_its_thread_and_threads_that_enter_it() {
        let rec = Arc::new(Record::default());
        {
            let _s = install(rec.clone());
            let m = FitMeter::start(2, 10, 4.0).unwrap();
            m.tick(1, 3.0);
            m.tick(2, 5.0); // throttled: within INTERVAL of the first
            let ctx = Context::current().with_task("leak");
            std::thread::scope(|s| {
                s.spawn(|| ctx.enter(|| emit(&Event::CandidateStarted { effect: "leak" })));
                // a thread that does not enter reports nowhere
                s.spawn(|| emit(&Event::CandidateStarted { effect: "lost" }));
            });
            drop(m);
        }
        assert!(!active(), "the scope restores the context before it");
        let got = rec.0.lock().unwrap().clone();
        assert_eq!(got.len(), 4, "{got:?}");
        assert!(got[0].1.starts_with("FitStarted"));
        assert!(got[1].1.contains("FitProgress") && got[1].1.contains("cost: 3.0"));
        assert_eq!(got[2].0.as_deref(), Some("leak"));
        assert!(got[3].1.contains("FitFinished") && got[3].1.contains("ok: false"));
    }
}
