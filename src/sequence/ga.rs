//! The paper's optimizers, literally (section 3.1.3): the sexual GA (`sga-paper`) and the
//! plain GA it is compared with in Table 2 (`ga-paper`).
//!
//! Both work on unrestricted permutations, scored by FF (Eq. 8) whose precedence term
//! n/(n + FV) penalises violations:
//! - initial population: uniformly random permutations;
//! - selection: roulette wheel on FF into a mating pool of population size;
//! - SGA: the pool is split at random into equal male and female halves; each female in
//!   turn (without replacement) mates with the best of 4 or 5 (uniformly) randomly drawn
//!   males; each mating yields one male and one female child, so the sex ratio holds;
//! - GA: consecutive pool members mate;
//! - crossover: two-point PMX with probability `crossover` (else the children are copies);
//! - mutation: each child, with probability `mutation`, has two random genes swapped
//!   (the per-individual reading of "mutation probability"; the paper does not say);
//! - generational replacement with no elitism, as printed. The answer is the best
//!   individual seen in any generation ("best so far"), preferring feasible ones: the best
//!   feasible individual seen is returned whenever one appeared.

use rand::seq::SliceRandom;
use rand::Rng;
use serde::{Deserialize, Serialize};

use super::evolution::{mean, BestSoFar, Budget, Evolution, GenStat, StopReason};
use super::fitness::Problem;
use super::operators::{pmx, random_permutation, swap_mutation};

/// Parameters of the paper's GA and SGA; defaults are the paper's (population 20,
/// crossover 0.9, mutation 0.05) with 500 generations.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct PaperConfig {
    pub population: usize,
    pub crossover: f64,
    pub mutation: f64,
    pub generations: usize,
    /// Sexual selection (SGA) or not (GA).
    pub sexual: bool,
}

impl Default for PaperConfig {
    fn default() -> Self {
        PaperConfig {
            population: 20,
            crossover: 0.9,
            mutation: 0.05,
            generations: 500,
            sexual: true,
        }
    }
}

/// Roulette-wheel pick: index i with probability fᵢ / Σf (FF is always positive).
fn roulette(fit: &[f64], total: f64, rng: &mut impl Rng) -> usize {
    let mut r = rng.gen::<f64>() * total;
    for (i, &f) in fit.iter().enumerate() {
        r -= f;
        if r < 0.0 {
            return i;
        }
    }
    fit.len() - 1
}

/// Runs the paper's GA or SGA.
pub fn evolve_paper(
    p: &Problem,
    cfg: &PaperConfig,
    rng: &mut impl Rng,
    budget: &dyn Budget,
) -> Evolution {
    let pop_size = cfg.population.max(2) & !1; // even, so the sexes split equally
    let mut pop: Vec<Vec<usize>> = (0..pop_size)
        .map(|_| random_permutation(p.n, rng))
        .collect();
    let mut fit: Vec<f64> = pop.iter().map(|s| p.fitness(s)).collect();
    let mut best = BestSoFar::new(pop[0].clone(), f64::NEG_INFINITY, false);
    let mut convergence = Vec::with_capacity(cfg.generations.min(10_000) + 1);
    let mut record = |g: usize, pop: &[Vec<usize>], fit: &[f64], best: &mut BestSoFar| {
        for (s, &f) in pop.iter().zip(fit) {
            best.offer(s, f, p.violations(s) == 0, g);
        }
        let top = fit.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        convergence.push(GenStat {
            generation: g,
            best: top,
            mean: mean(fit.iter().copied()),
        });
    };
    record(0, &pop, &fit, &mut best);
    let mut stop = StopReason::Generations;
    let mut generation = 0;
    while generation < cfg.generations {
        if budget.exhausted() {
            stop = StopReason::TimeLimit;
            break;
        }
        generation += 1;
        let total: f64 = fit.iter().sum();
        let pool: Vec<usize> = (0..pop_size).map(|_| roulette(&fit, total, rng)).collect();
        let mut children = Vec::with_capacity(pop_size);
        if cfg.sexual {
            let mut order = pool.clone();
            order.shuffle(rng);
            let (males, females) = order.split_at(pop_size / 2);
            for &f in females {
                let draws = rng.gen_range(4..=5);
                let mut mate = males[rng.gen_range(0..males.len())];
                for _ in 1..draws {
                    let m = males[rng.gen_range(0..males.len())];
                    if fit[m] > fit[mate] {
                        mate = m;
                    }
                }
                let (son, daughter) = mate_pair(&pop[mate], &pop[f], cfg.crossover, rng);
                children.push(son);
                children.push(daughter);
            }
        } else {
            for pair in pool.chunks(2) {
                let (a, b) = mate_pair(&pop[pair[0]], &pop[pair[1]], cfg.crossover, rng);
                children.push(a);
                children.push(b);
            }
        }
        for c in &mut children {
            if rng.gen::<f64>() < cfg.mutation {
                swap_mutation(c, rng);
            }
        }
        pop = children;
        fit = pop.iter().map(|s| p.fitness(s)).collect();
        record(generation, &pop, &fit, &mut best);
    }
    best.finish(p, generation, stop, convergence)
}

fn mate_pair(
    a: &[usize],
    b: &[usize],
    crossover: f64,
    rng: &mut impl Rng,
) -> (Vec<usize>, Vec<usize>) {
    if rng.gen::<f64>() < crossover {
        pmx(a, b, rng)
    } else {
        (a.to_vec(), b.to_vec())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sequence::evolution::Unlimited;
    use crate::sequence::fitness::tests::paper14;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn paper_ga_returns_its_best_and_records_every_generation() {
        let p = paper14();
        for sexual in [true, false] {
            let cfg = PaperConfig {
                generations: 50,
                sexual,
                ..PaperConfig::default()
            };
            let e = evolve_paper(&p, &cfg, &mut ChaCha8Rng::seed_from_u64(1), &Unlimited);
            assert_eq!(e.convergence.len(), 51);
            assert_eq!(e.evaluation.fitness, p.fitness(&e.best));
            assert_eq!(e.evaluation.feasible, p.is_feasible(&e.best));
            // Every individual is in some generation's population, so the returned best
            // never beats the best any generation recorded; a feasible best is preferred,
            // so only an infeasible one (no feasible individual was ever seen) must
            // reach it.
            let top = e
                .convergence
                .iter()
                .map(|g| g.best)
                .fold(f64::MIN, f64::max);
            assert!(e.evaluation.fitness <= top + 1e-12);
            if !e.evaluation.feasible {
                assert!(e.evaluation.fitness >= top - 1e-12);
            }
        }
    }

    #[test]
    fn roulette_prefers_the_fitter() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let fit = [1.0, 3.0];
        let hits = (0..4000)
            .filter(|_| roulette(&fit, 4.0, &mut rng) == 1)
            .count();
        assert!((2800..3200).contains(&hits), "{hits}");
    }
}
