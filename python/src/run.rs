//! Running library work without the GIL, with the library's own progress callback as the one
//! way to stop it: the Python `progress(stage, done, total)` callable (called with the GIL
//! reacquired, from whichever thread the library reports on) cancels by returning `False` or
//! raising; Ctrl-C is seen by the calling thread, which waits for the work on a thread of its
//! own and checks Python's signals every [`SIGNAL_POLL`], and cancels the same way. Either
//! takes effect at the library's next callback.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Duration;

use pyo3::prelude::*;

/// How often the waiting thread checks for Ctrl-C.
const SIGNAL_POLL: Duration = Duration::from_millis(20);

/// Stack of the thread the work runs on (the CLI's main thread has 8 MiB; cuts and splits
/// recurse).
const WORK_STACK: usize = 64 << 20;

/// What the library's callback consults.
pub struct Watch {
    callback: Option<Py<PyAny>>,
    cancelled: AtomicBool,
    /// The exception that stopped the work (the callable's own, or KeyboardInterrupt).
    error: Mutex<Option<PyErr>>,
    /// Callbacks the library made.
    pub calls: AtomicUsize,
}

impl Watch {
    fn stop(&self, e: Option<PyErr>) {
        if let Some(e) = e
            && let Ok(mut slot) = self.error.lock()
            && slot.is_none()
        {
            *slot = Some(e);
        }
        self.cancelled.store(true, Ordering::SeqCst);
    }

    /// Whether the work was asked to stop.
    pub fn cancelled(&self) -> bool {
        self.cancelled.load(Ordering::SeqCst)
    }

    /// The body of the library's progress callback: `false` once cancelled.
    pub fn tell(&self, stage: &str, done: usize, total: usize) -> bool {
        self.calls.fetch_add(1, Ordering::Relaxed);
        if self.cancelled() {
            return false;
        }
        if let Some(cb) = &self.callback {
            let r = Python::attach(|py| -> PyResult<bool> {
                let out = cb.bind(py).call1((stage, done, total))?;
                Ok(out.is_none() || out.is_truthy()?)
            });
            match r {
                Ok(true) => {}
                Ok(false) => self.stop(None),
                Err(e) => self.stop(Some(e)),
            }
        }
        !self.cancelled()
    }
}

/// Runs `work` on a thread of its own with the GIL released, the caller's thread waiting and
/// watching for Ctrl-C. A cancelled run raises the exception that stopped it, else
/// `unfold_uv.Cancelled`; a library error raises its exception.
pub fn run<T: Send>(
    py: Python<'_>,
    progress: Option<Py<PyAny>>,
    work: impl FnOnce(&Watch) -> unfold::Result<T> + Send,
) -> PyResult<T> {
    let watch = Watch {
        callback: progress,
        cancelled: AtomicBool::new(false),
        error: Mutex::new(None),
        calls: AtomicUsize::new(0),
    };
    let out = py.detach(|| {
        std::thread::scope(|s| {
            let (tx, rx) = std::sync::mpsc::channel();
            let w = &watch;
            let h = std::thread::Builder::new()
                .name("unfold".into())
                .stack_size(WORK_STACK)
                .spawn_scoped(s, move || {
                    let r = work(w);
                    let _ = tx.send(());
                    r
                });
            let h = match h {
                Ok(h) => h,
                Err(e) => return Err(format!("cannot start a thread: {e}")),
            };
            // Until the work is done (or its thread is gone), Ctrl-C checks.
            while let Err(std::sync::mpsc::RecvTimeoutError::Timeout) = rx.recv_timeout(SIGNAL_POLL)
            {
                if let Err(e) = Python::attach(|py| py.check_signals()) {
                    watch.stop(Some(e));
                }
            }
            h.join().map_err(|p| {
                p.downcast_ref::<String>()
                    .cloned()
                    .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_else(|| "panic".into())
            })
        })
    });
    let r = out.map_err(|m| pyo3::panic::PanicException::new_err(format!("unfold: {m}")))?;
    if let Some(e) = watch.error.lock().ok().and_then(|mut s| s.take()) {
        return Err(e);
    }
    match r {
        Ok(_) if watch.cancelled() => Err(crate::errors::to_py(py, unfold::Error::Cancelled)),
        Ok(v) => Ok(v),
        Err(e) => Err(crate::errors::to_py(py, e)),
    }
}
