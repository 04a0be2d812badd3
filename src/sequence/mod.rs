//! Stage 1, `asmplan sequence`: the optimal assembly sequence (section 3.1).
//!
//! [`fitness`] scores sequences (Eq. 1–8); [`operators`] are the permutation operators,
//! the paper's and the precedence-preserving ones; [`evolution`] is what a run returns
//! and how it is told to stop; [`ga`] is the paper's GA and SGA; [`sga`] is asmplan's
//! improved sexual GA (the default); [`exact`] proves optima, with the bound of the
//! private `bound` module; [`stats`] summarises many runs; [`document`] is seq.json;
//! and [`solve`] is the stage as one call, with its policy.

mod bound;
pub mod document;
pub mod evolution;
pub mod exact;
pub mod fitness;
pub mod ga;
pub mod operators;
pub mod sga;
pub mod solve;
pub mod stats;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

pub use evolution::{Budget, Evolution, GenStat, StopReason, Unlimited};
pub use fitness::{Evaluation, Problem};

/// Which optimizer runs, with its parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Optimizer {
    /// asmplan's sexual GA (`sga`).
    Sga(sga::SgaConfig),
    /// The paper's GA (`ga-paper`) or SGA (`sga-paper`).
    Paper(ga::PaperConfig),
}

impl Optimizer {
    /// The name used on the command line and in seq.json.
    pub fn name(&self) -> &'static str {
        match self {
            Optimizer::Sga(_) => "sga",
            Optimizer::Paper(c) if c.sexual => "sga-paper",
            Optimizer::Paper(_) => "ga-paper",
        }
    }
}

/// The generator of run `k` of a job seeded with `seed`: run k uses seed `seed + k`
/// (wrapping), so `--seed S+k --runs 1` repeats run k on its own.
pub fn run_seed(seed: u64, k: usize) -> u64 {
    seed.wrapping_add(k as u64)
}

/// One seeded run of an optimizer.
pub fn run_one(p: &Problem, opt: &Optimizer, seed: u64, budget: &dyn Budget) -> Evolution {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    match opt {
        Optimizer::Sga(cfg) => sga::evolve(p, cfg, &mut rng, budget),
        Optimizer::Paper(cfg) => ga::evolve_paper(p, cfg, &mut rng, budget),
    }
}

/// `runs` independent runs in parallel (rayon), collected in run order, so the result
/// never depends on the thread count. `budget(k)` makes run k's budget; `done` is
/// called once per finished run (for a progress bar).
pub fn run_many(
    p: &Problem,
    opt: &Optimizer,
    seed: u64,
    runs: usize,
    budget: &(dyn Fn(usize) -> Box<dyn Budget> + Sync),
    done: &(dyn Fn() + Sync),
) -> Vec<Evolution> {
    use rayon::prelude::*;
    (0..runs)
        .into_par_iter()
        .map(|k| {
            let b = budget(k);
            let e = run_one(p, opt, run_seed(seed, k), b.as_ref());
            done();
            e
        })
        .collect()
}
