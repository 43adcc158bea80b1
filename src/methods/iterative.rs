//! What the iterative methods (ARAP, SLIM) share: the stopping rule, the energy history and the
//! driver loop. A solver implements [`Iterative::step`] and keeps an [`History`]; `solve`,
//! `energy`, `energies`, `iterations` and `stop_reason` come with the trait.
//!
//! Imports nothing but `error`.

use crate::error::Result;

/// Default stopping threshold on the relative energy decrease `(E_{k-1} − E_k) / E_{k-1}`.
pub const DEFAULT_TOL: f64 = 1e-7;

/// Why the iteration ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Stop {
    Running,
    MaxIterations,
    Converged,
    Cancelled,
}

/// The energy after each iteration, the iteration count and the stop reason of a solver.
#[derive(Debug, Clone)]
pub struct History {
    /// `energies[k]` is the energy after `k` iterations (`energies[0]` of the start map).
    energies: Vec<f64>,
    iteration: usize,
    stop: Stop,
    max_iterations: usize,
    tol: f64,
}

impl History {
    /// A history that starts at the start map's energy `e0`.
    pub fn new(e0: f64, max_iterations: usize, tol: f64) -> History {
        History {
            energies: vec![e0],
            iteration: 0,
            stop: Stop::Running,
            max_iterations,
            tol,
        }
    }

    /// Whether another iteration may run; marks the run stopped at the iteration cap.
    pub fn may_step(&mut self) -> bool {
        if self.stop != Stop::Running {
            return false;
        }
        if self.iteration >= self.max_iterations {
            self.stop = Stop::MaxIterations;
            return false;
        }
        true
    }

    /// Whether `before → after` lowered the energy by less than the tolerance (relative); never
    /// with `tol = 0`.
    pub fn below_tol(&self, before: f64, after: f64) -> bool {
        self.tol > 0.0 && before > 0.0 && (before - after) / before < self.tol
    }

    /// Records one iteration that reached energy `e`; `converged` is the solver's own verdict.
    pub fn record(&mut self, e: f64, converged: bool) {
        self.iteration += 1;
        self.energies.push(e);
        if converged {
            self.stop = Stop::Converged;
        } else if self.iteration >= self.max_iterations {
            self.stop = Stop::MaxIterations;
        }
    }

    /// The latest energy (the start map's before any iteration).
    pub fn energy(&self) -> f64 {
        self.energies.last().copied().unwrap_or(f64::NAN)
    }
    /// Energy after each iteration, starting with the start map's.
    pub fn energies(&self) -> &[f64] {
        &self.energies
    }
    pub fn iterations(&self) -> usize {
        self.iteration
    }
    pub fn stop(&self) -> Stop {
        self.stop
    }
    fn cancel(&mut self) {
        self.stop = Stop::Cancelled;
    }
}

/// A solver object driven one iteration at a time (libigl's precompute-then-solve split: build
/// once, then step).
pub trait Iterative {
    /// What one iteration reports.
    type Step;
    /// Runs one iteration; `None` once the iteration has stopped.
    fn step(&mut self) -> Result<Option<Self::Step>>;
    fn history(&self) -> &History;
    fn history_mut(&mut self) -> &mut History;

    /// Runs up to `n` more iterations; `progress` sees every step and the energy after it, and
    /// may cancel by returning `false`. Returns why the run stopped.
    fn solve(
        &mut self,
        n: usize,
        mut progress: impl FnMut(&Self::Step, f64) -> bool,
    ) -> Result<Stop>
    where
        Self: Sized,
    {
        for _ in 0..n {
            match self.step()? {
                Some(s) => {
                    if !progress(&s, self.history().energy()) {
                        self.history_mut().cancel();
                        return Ok(Stop::Cancelled);
                    }
                }
                None => break,
            }
        }
        Ok(match self.history().stop() {
            Stop::Running => Stop::MaxIterations,
            s => s,
        })
    }
    /// The current energy.
    fn energy(&self) -> f64 {
        self.history().energy()
    }
    /// Energy after each iteration, starting with the start map's.
    fn energies(&self) -> &[f64] {
        self.history().energies()
    }
    fn iterations(&self) -> usize {
        self.history().iterations()
    }
    fn stop_reason(&self) -> Stop {
        self.history().stop()
    }
}
