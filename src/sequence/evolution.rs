//! What every optimizer run returns, and how it is told to stop.
//!
//! Core code never looks at the clock: a wall-clock budget comes in as a [`Budget`]
//! that `cli/` implements, so only a `--time-limit` run can depend on timing.

use serde::{Deserialize, Serialize};

use super::fitness::Evaluation;

/// Asked once per generation whether the run must stop now (a time limit).
pub trait Budget: Sync {
    fn exhausted(&self) -> bool;
}

/// A budget that never runs out: results depend on the seed alone.
pub struct Unlimited;

impl Budget for Unlimited {
    fn exhausted(&self) -> bool {
        false
    }
}

/// Best and mean fitness of the population at one generation (Fig. 4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GenStat {
    pub generation: usize,
    pub best: f64,
    pub mean: f64,
}

/// Why a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// The generation limit was reached.
    Generations,
    /// The best had not improved for the configured number of generations.
    Stalled,
    /// The wall-clock budget ran out.
    TimeLimit,
}

/// The outcome of one optimizer run.
#[derive(Debug, Clone)]
pub struct Evolution {
    /// The best feasible sequence seen, or the best of all when none was feasible.
    pub best: Vec<usize>,
    pub evaluation: Evaluation,
    /// The first generation at which the final best fitness was reached (0 = initial population).
    pub generation_of_best: usize,
    pub generations: usize,
    pub stop: StopReason,
    pub convergence: Vec<GenStat>,
}

/// Tracks the answer of a run: the best feasible individual seen, falling back to the
/// best infeasible one while no feasible individual has appeared.
pub(crate) struct BestSoFar {
    pub seq: Vec<usize>,
    pub fitness: f64,
    pub feasible: bool,
    pub generation: usize,
}

impl BestSoFar {
    pub fn new(seq: Vec<usize>, fitness: f64, feasible: bool) -> Self {
        BestSoFar {
            seq,
            fitness,
            feasible,
            generation: 0,
        }
    }

    /// Offers a candidate; returns true when it became the new best.
    pub fn offer(
        &mut self,
        seq: &[usize],
        fitness: f64,
        feasible: bool,
        generation: usize,
    ) -> bool {
        let better = match (feasible, self.feasible) {
            (true, false) => true,
            (false, true) => false,
            _ => fitness > self.fitness + 1e-12,
        };
        if better {
            self.seq.clear();
            self.seq.extend_from_slice(seq);
            self.fitness = fitness;
            self.feasible = feasible;
            self.generation = generation;
        }
        better
    }
}

impl BestSoFar {
    /// The run's outcome, with the answer re-scored from its integer counts.
    pub fn finish(
        self,
        p: &super::fitness::Problem,
        generations: usize,
        stop: StopReason,
        convergence: Vec<GenStat>,
    ) -> Evolution {
        Evolution {
            evaluation: p.evaluate(&self.seq),
            generation_of_best: self.generation,
            best: self.seq,
            generations,
            stop,
            convergence,
        }
    }
}

/// Mean of a slice of fitness values (0 for none).
pub(crate) fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (s, k) = v.fold((0.0, 0usize), |(s, k), x| (s + x, k + 1));
    if k == 0 {
        0.0
    } else {
        s / k as f64
    }
}
