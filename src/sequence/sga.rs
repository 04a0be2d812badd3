//! asmplan's sexual GA (`--algorithm sga`, the default): the paper's sexual selection
//! kept, the rest rebuilt so that the search stays among feasible sequences and has
//! real selection pressure.
//!
//! - Initial population: random topological orders of the precedence graph (feasible).
//! - Sexes: half the population male, half female. Each female picks her mate as the
//!   best of `males_drawn` random males (the paper's sexual selection); females are
//!   chosen by tournament of `tournament` (rank pressure instead of roulette, whose
//!   pressure vanishes when FF lies between 1.0 and 1.53).
//! - Crossover: precedence-preservative (PPX), so children of feasible parents are feasible;
//!   each mating yields one son and one daughter, so the sex ratio holds.
//! - Mutation: move a component within the window between its last predecessor and its
//!   first successor (keeps feasibility).
//! - Memetic step: a best-improvement insertion local search on every child with
//!   probability `local_search`, and on the best of each sex every generation a block
//!   local search (Or-opt: runs of up to `block` components moved as one, which lets
//!   a same-label run travel past precedence-free stretches that single moves cannot).
//! - Survival: (μ + λ) per sex, duplicates removed, so the best are never lost.
//! - Restarts: after `restart_after` generations without improvement the population is
//!   re-seeded with new random orders, keeping the best.
//! - Stops at `generations`, after `stall` generations without improvement, or when
//!   the budget (time limit) runs out.

use rand::Rng;
use serde::{Deserialize, Serialize};

use super::evolution::{mean, BestSoFar, Budget, Evolution, GenStat, StopReason};
use super::fitness::Problem;
use super::operators::{block_local_search_within, insertion_mutation, ppx, random_topological};

/// Parameters of asmplan's sexual GA.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct SgaConfig {
    pub population: usize,
    pub crossover: f64,
    pub mutation: f64,
    pub generations: usize,
    pub tournament: usize,
    pub males_drawn: usize,
    pub local_search: f64,
    pub restart_after: usize,
    /// Stop after this many generations without improvement; 0 = never (time-limited runs).
    pub stall: usize,
    /// Longest block the memetic step moves as one (Or-opt); 1 = single components.
    pub block: usize,
}

impl Default for SgaConfig {
    fn default() -> Self {
        SgaConfig {
            population: 20,
            crossover: 0.9,
            mutation: 0.3,
            generations: 500,
            tournament: 3,
            males_drawn: 4,
            local_search: 0.5,
            restart_after: 6,
            stall: 30,
            block: 6,
        }
    }
}

struct Individual {
    seq: Vec<usize>,
    score: f64,
}

fn individual(p: &Problem, seq: Vec<usize>) -> Individual {
    let score = p.additive_score(&seq);
    Individual { seq, score }
}

fn fresh(p: &Problem, rng: &mut impl Rng, ls: bool, budget: &dyn Budget) -> Individual {
    let mut seq = random_topological(p, rng);
    if ls {
        block_local_search_within(p, &mut seq, 1, 20, budget);
    }
    individual(p, seq)
}

fn tournament<'a>(group: &'a [Individual], k: usize, rng: &mut impl Rng) -> &'a Individual {
    let mut best = &group[rng.gen_range(0..group.len())];
    for _ in 1..k.max(1) {
        let c = &group[rng.gen_range(0..group.len())];
        if c.score > best.score {
            best = c;
        }
    }
    best
}

/// Keeps the best `keep` distinct individuals (ties by sequence, for determinism).
fn survive(mut group: Vec<Individual>, keep: usize) -> Vec<Individual> {
    group.sort_by(|a, b| b.score.total_cmp(&a.score).then_with(|| a.seq.cmp(&b.seq)));
    group.dedup_by(|a, b| a.seq == b.seq);
    group.truncate(keep);
    group
}

/// Runs asmplan's sexual GA. The product must have a feasible order (validation
/// guarantees acyclic precedence), so every individual is feasible.
pub fn evolve(p: &Problem, cfg: &SgaConfig, rng: &mut impl Rng, budget: &dyn Budget) -> Evolution {
    let half = (cfg.population / 2).max(1);
    let mut males: Vec<Individual> = (0..half).map(|_| fresh(p, rng, false, budget)).collect();
    let mut females: Vec<Individual> = (0..half).map(|_| fresh(p, rng, false, budget)).collect();
    let first = &males[0];
    let mut best = BestSoFar::new(first.seq.clone(), first.score, true);
    let mut convergence = Vec::new();
    let mut record =
        |g: usize, males: &[Individual], females: &[Individual], best: &mut BestSoFar| {
            let all = || males.iter().chain(females);
            for ind in all() {
                best.offer(&ind.seq, ind.score, true, g);
            }
            convergence.push(GenStat {
                generation: g,
                best: all().map(|i| i.score).fold(f64::NEG_INFINITY, f64::max),
                mean: mean(all().map(|i| i.score)),
            });
        };
    record(0, &males, &females, &mut best);
    let mut stop = StopReason::Generations;
    let mut generation = 0;
    let mut last_restart = 0;
    while generation < cfg.generations {
        if budget.exhausted() {
            stop = StopReason::TimeLimit;
            break;
        }
        if cfg.stall > 0 && generation - best.generation >= cfg.stall {
            stop = StopReason::Stalled;
            break;
        }
        generation += 1;
        if generation - best.generation.max(last_restart) > cfg.restart_after {
            last_restart = generation;
            for group in [&mut males, &mut females] {
                for ind in group.iter_mut().skip(1) {
                    *ind = fresh(p, rng, true, budget);
                }
            }
        }
        let mut sons = Vec::with_capacity(half);
        let mut daughters = Vec::with_capacity(half);
        for _ in 0..half {
            let mother = tournament(&females, cfg.tournament, rng);
            let father = tournament(&males, cfg.males_drawn, rng);
            let (mut son, mut daughter) = if rng.gen::<f64>() < cfg.crossover {
                let mask: Vec<bool> = (0..p.n).map(|_| rng.gen()).collect();
                let inverse: Vec<bool> = mask.iter().map(|b| !b).collect();
                (
                    ppx(&father.seq, &mother.seq, &mask),
                    ppx(&father.seq, &mother.seq, &inverse),
                )
            } else {
                (father.seq.clone(), mother.seq.clone())
            };
            for child in [&mut son, &mut daughter] {
                if rng.gen::<f64>() < cfg.mutation {
                    insertion_mutation(p, child, rng);
                }
                if rng.gen::<f64>() < cfg.local_search {
                    block_local_search_within(p, child, cfg.block, 20, budget);
                }
            }
            sons.push(individual(p, son));
            daughters.push(individual(p, daughter));
        }
        males.extend(sons);
        females.extend(daughters);
        males = survive(males, half);
        females = survive(females, half);
        // The memetic step on the generation's best: polish it to a local optimum.
        for group in [&mut males, &mut females] {
            let mut seq = group[0].seq.clone();
            if block_local_search_within(p, &mut seq, cfg.block, 50, budget) > 0 {
                let polished = individual(p, seq);
                if !group.iter().any(|g| g.seq == polished.seq) {
                    group[0] = polished;
                    group.sort_by(|a, b| {
                        b.score.total_cmp(&a.score).then_with(|| a.seq.cmp(&b.seq))
                    });
                }
            }
        }
        record(generation, &males, &females, &mut best);
    }
    best.finish(p, generation, stop, convergence)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sequence::evolution::Unlimited;
    use crate::sequence::fitness::tests::paper14;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn finds_the_paper14_optimum_from_most_seeds() {
        let p = paper14();
        let opt = 397.0 / 260.0;
        // The bar: the proven optimum in at least 99 of 100 seeded runs.
        let hits = (0..100)
            .filter(|&s| {
                let e = evolve(
                    &p,
                    &SgaConfig::default(),
                    &mut ChaCha8Rng::seed_from_u64(s),
                    &Unlimited,
                );
                assert!(e.evaluation.feasible);
                (e.evaluation.fitness - opt).abs() < 1e-9
            })
            .count();
        assert!(hits >= 99, "{hits} of 100");
    }

    #[test]
    fn same_seed_same_result() {
        let p = paper14();
        let run = |s| {
            evolve(
                &p,
                &SgaConfig::default(),
                &mut ChaCha8Rng::seed_from_u64(s),
                &Unlimited,
            )
        };
        let (a, b) = (run(5), run(5));
        assert_eq!(a.best, b.best);
        assert_eq!(a.convergence, b.convergence);
    }
}
