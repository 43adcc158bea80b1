//! Where an atlas is, for its progress callback: [`Stage`], [`AtlasProgress`], and [`Poll`],
//! the parameterize stage's cancellation point. Imports `error` only; nothing of `atlas::`
//! (`build` imports it).
//!
//! One mechanism serves the CLI's progress bar, the library and the Python package: the
//! callback sees every stage's start and end and every chart flattened, and is called again
//! at least every [`HEARTBEAT`] while a chart's steps or the packer's density steps run (the
//! same counts), so a caller that polls for an interrupt there (Python's Ctrl-C) is heard
//! within a step; returning `false` cancels.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering::Relaxed};
use std::time::{Duration, Instant};

use crate::error::{Error, Result};

/// A stage of [`super::atlas_with`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Stage {
    /// Making the mesh manifold ([`crate::mesh::repair`]); only where it is not.
    Repair,
    Segment,
    /// Flattening the segmented charts (and splitting those that are not valid).
    Parameterize,
    /// Joining small charts to a neighbour.
    Absorb,
    Pack,
}

impl Stage {
    pub fn name(self) -> &'static str {
        match self {
            Stage::Repair => "repair",
            Stage::Segment => "segment",
            Stage::Parameterize => "parameterize",
            Stage::Absorb => "absorb",
            Stage::Pack => "pack",
        }
    }
}

/// Where [`super::atlas_with`] is: `done` of `total` units of `stage` (charts while
/// parameterizing, else 0 of 1 at the start of a stage and 1 of 1 at its end).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AtlasProgress {
    pub stage: Stage,
    pub done: usize,
    pub total: usize,
}

/// A progress callback: `false` cancels.
pub type Callback<'a> = &'a (dyn Fn(&AtlasProgress) -> bool + Sync);

/// Reports `stage` at `done` of `total`; `Err(Cancelled)` once the callback said stop.
pub(super) fn tell(progress: Callback<'_>, stage: Stage, done: usize, total: usize) -> Result<()> {
    if progress(&AtlasProgress { stage, done, total }) {
        Ok(())
    } else {
        Err(Error::Cancelled)
    }
}

/// Longest wait between two calls of the callback while charts are flattened.
pub const HEARTBEAT: Duration = Duration::from_millis(50);

/// A stage's counter of units done and its cancellation point, shared by the threads that
/// work on it (charts flattened, or packings tried).
pub(super) struct Poll<'a> {
    progress: Callback<'a>,
    stage: Stage,
    done: AtomicUsize,
    total: usize,
    stop: AtomicBool,
    last: Mutex<Instant>,
}

impl<'a> Poll<'a> {
    pub(super) fn new(progress: Callback<'a>, stage: Stage, total: usize) -> Poll<'a> {
        Poll {
            progress,
            stage,
            done: AtomicUsize::new(0),
            total,
            stop: AtomicBool::new(false),
            last: Mutex::new(Instant::now()),
        }
    }

    /// Counts the charts again from zero (the second, plain pass).
    pub(super) fn restart(&self) {
        self.done.store(0, Relaxed);
    }

    /// Whether to go on: `false` once the callback has said stop. Calls it where the last call
    /// is at least [`HEARTBEAT`] ago.
    pub(super) fn go(&self) -> bool {
        if self.stop.load(Relaxed) {
            return false;
        }
        let due = {
            let mut last = self.last.lock().unwrap_or_else(|e| e.into_inner());
            let due = last.elapsed() >= HEARTBEAT;
            if due {
                *last = Instant::now();
            }
            due
        };
        if due {
            self.call(self.done.load(Relaxed));
        }
        !self.stop.load(Relaxed)
    }

    /// [`Poll::go`] as a result.
    pub(super) fn check(&self) -> Result<()> {
        if self.go() {
            Ok(())
        } else {
            Err(Error::Cancelled)
        }
    }

    /// One more chart done: always reported.
    pub(super) fn chart_done(&self) {
        let d = self.done.fetch_add(1, Relaxed) + 1;
        *self.last.lock().unwrap_or_else(|e| e.into_inner()) = Instant::now();
        self.call(d);
    }

    pub(super) fn stopped(&self) -> bool {
        self.stop.load(Relaxed)
    }

    fn call(&self, done: usize) {
        let p = AtlasProgress {
            stage: self.stage,
            done: done.min(self.total),
            total: self.total,
        };
        if !(self.progress)(&p) {
            self.stop.store(true, Relaxed);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_poll_calls_back_after_a_heartbeat_and_stops_for_good() {
        let calls = Mutex::new(Vec::new());
        let answer = AtomicBool::new(true);
        let cb = |p: &AtlasProgress| {
            calls.lock().unwrap().push((p.done, p.total));
            answer.load(Relaxed)
        };
        let poll = Poll::new(&cb, Stage::Parameterize, 3);
        // Within a heartbeat of the start: no call.
        assert!(poll.go());
        assert!(calls.lock().unwrap().len() <= 1);
        let before = calls.lock().unwrap().len();
        std::thread::sleep(HEARTBEAT + Duration::from_millis(10));
        assert!(poll.go());
        assert_eq!(calls.lock().unwrap().len(), before + 1);
        // A chart done is always reported, with its count.
        poll.chart_done();
        assert_eq!(calls.lock().unwrap().last(), Some(&(1, 3)));
        // `false` from the callback stops every later poll, without calling it again.
        answer.store(false, Relaxed);
        std::thread::sleep(HEARTBEAT + Duration::from_millis(10));
        assert!(!poll.go());
        let n = calls.lock().unwrap().len();
        answer.store(true, Relaxed);
        assert!(!poll.go() && poll.stopped());
        assert!(matches!(poll.check(), Err(Error::Cancelled)));
        assert_eq!(calls.lock().unwrap().len(), n);
        // The second pass counts from zero again.
        poll.restart();
        poll.chart_done();
        assert_eq!(calls.lock().unwrap().last(), Some(&(1, 3)));
    }
}
