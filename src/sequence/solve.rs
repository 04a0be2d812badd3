//! The sequence stage as one call: [`solve`] turns a product and a [`SolveConfig`] into
//! seq.json. It owns the stage's policy: which optimizer runs with which defaults, the
//! exact solver's warm start and state limits, the fallback to asmplan's SGA when the
//! paper's GAs end infeasible, and how one time budget for the whole command is shared
//! between them ([`Deadline`]). The command line only parses, calls and writes.

use super::document::{AlgorithmInfo, Comparison, Optimum, RunRecord, SequenceDoc, SCHEMA};
use super::exact::{self, ExactConfig};
use super::fitness::SequenceError;
use super::ga::PaperConfig;
use super::sga::SgaConfig;
use super::stats::{best_so_far, summarize, Quartiles};
use super::{run_many, run_one, run_seed, Budget, Evolution, Optimizer, Problem, Unlimited};
use crate::product::Product;

/// Which optimizer `sequence` runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Algorithm {
    /// asmplan's sexual GA: feasible operators, tournament pressure, local search, restarts.
    Sga,
    /// The paper's sexual GA exactly as section 3.1.3 describes it.
    SgaPaper,
    /// The paper's plain GA (Table 2's comparison).
    GaPaper,
    /// The exact solver: proves the optimum (order-ideal DP with branch and bound).
    Exact,
}

/// What to compute. `None` fields take the algorithm's defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct SolveConfig {
    pub algorithm: Algorithm,
    /// Score this sequence of ids instead of optimizing.
    pub evaluate: Option<Vec<u32>>,
    pub runs: usize,
    pub seed: u64,
    pub population: Option<usize>,
    pub crossover: Option<f64>,
    pub mutation: Option<f64>,
    pub generations: Option<usize>,
    /// The command's time limit in seconds, as recorded in seq.json; the [`Deadline`]
    /// given to [`solve`] enforces it.
    pub time_limit: Option<f64>,
    /// The exact solver's state budget.
    pub exact_limit: Option<usize>,
    /// Whether the exact solver runs after an optimizer.
    pub exact: bool,
    /// Also run this optimizer on the same seeds.
    pub compare: Option<Algorithm>,
}

impl Default for SolveConfig {
    fn default() -> Self {
        SolveConfig {
            algorithm: Algorithm::Sga,
            evaluate: None,
            runs: 1,
            seed: 7,
            population: None,
            crossover: None,
            mutation: None,
            generations: None,
            time_limit: None,
            exact_limit: None,
            exact: true,
            compare: None,
        }
    }
}

/// Why a configuration cannot run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError {
    #[error("--evaluate: {0}")]
    Evaluate(#[from] SequenceError),
    #[error("--runs must be at least 1")]
    NoRuns,
    #[error("--population must be at least 2 (one male, one female)")]
    Population,
    #[error("--{0} {1} is not a probability in [0, 1]")]
    Probability(&'static str, f64),
    #[error("--compare takes an optimizer: sga, sga-paper or ga-paper")]
    CompareExact,
}

/// The time the whole command may take, as the core sees it: budgets that run out
/// when a share of it has been spent. The core never reads the clock; the caller's
/// implementation does.
pub trait Deadline: Sync {
    /// A budget that runs out when `share` (0 to 1) of the time is spent.
    fn at(&self, share: f64) -> Box<dyn Budget>;
    /// The budget of each of `runs` runs between the shares `from` and `to`.
    fn runs(&self, from: f64, to: f64, runs: usize)
        -> Box<dyn Fn(usize) -> Box<dyn Budget> + Sync>;
}

/// No time limit: every budget is unlimited.
pub struct NoDeadline;

impl Deadline for NoDeadline {
    fn at(&self, _share: f64) -> Box<dyn Budget> {
        Box::new(Unlimited)
    }
    fn runs(&self, _: f64, _: f64, _: usize) -> Box<dyn Fn(usize) -> Box<dyn Budget> + Sync> {
        Box::new(|_| Box::new(Unlimited))
    }
}

/// Told of the runs as they go, for a progress bar.
pub trait Progress: Sync {
    /// `runs` runs of `name` begin.
    fn start(&self, _name: &str, _runs: usize) {}
    /// One run has finished.
    fn run_done(&self) {}
    /// The runs of the last `start` are over.
    fn finish(&self) {}
}

/// Says nothing.
pub struct Silent;

impl Progress for Silent {}

/// Shares of the time limit, from the command's start: where the optimizer stops
/// when the exact solver follows, where it stops when it does not, where the exact
/// solver's warm start stops, and where the exact solver stops. The rest is left for
/// writing the output.
const OPTIMIZER_SHARE_BEFORE_EXACT: f64 = 0.6;
const OPTIMIZER_SHARE: f64 = 0.85;
const WARM_START_SHARE: f64 = 0.3;
const EXACT_SHARE: f64 = 0.9;

/// The exact solver's state budget after an optimizer: enough to prove products of
/// 50 generated parts, small enough (about 600 MB) to be worth trying on any product.
const EXACT_LIMIT_AFTER_OPTIMIZER: usize = 3_000_000;

/// The exact solver handles up to this many components; beyond, it returns at once.
const EXACT_MAX_COMPONENTS: usize = 128;

/// The least number of optimizer runs whose best warms up `--algorithm exact`: the
/// bound bites early from a good incumbent, and runs in parallel cost little.
const WARM_START_RUNS: usize = 8;

/// The optimizer of `algorithm` with the configuration's parameters over its
/// defaults.
fn optimizer(config: &SolveConfig, algorithm: Algorithm) -> Result<Optimizer, SolveError> {
    for (name, v) in [
        ("crossover", config.crossover),
        ("mutation", config.mutation),
    ] {
        if let Some(v) = v.filter(|v| !(0.0..=1.0).contains(v)) {
            return Err(SolveError::Probability(name, v));
        }
    }
    if matches!(config.population, Some(0 | 1)) {
        return Err(SolveError::Population);
    }
    // A time-limited run stops on its budget, not on a generation count.
    let generations = config
        .generations
        .unwrap_or(if config.time_limit.is_some() {
            usize::MAX
        } else {
            500
        });
    Ok(match algorithm {
        Algorithm::Sga | Algorithm::Exact => {
            let d = SgaConfig::default();
            Optimizer::Sga(SgaConfig {
                population: config.population.unwrap_or(d.population),
                crossover: config.crossover.unwrap_or(d.crossover),
                mutation: config.mutation.unwrap_or(d.mutation),
                generations,
                stall: if config.time_limit.is_some() {
                    0
                } else {
                    d.stall
                },
                ..d
            })
        }
        Algorithm::SgaPaper | Algorithm::GaPaper => {
            let d = PaperConfig::default();
            Optimizer::Paper(PaperConfig {
                population: config.population.unwrap_or(d.population),
                crossover: config.crossover.unwrap_or(d.crossover),
                mutation: config.mutation.unwrap_or(d.mutation),
                generations,
                sexual: algorithm == Algorithm::SgaPaper,
            })
        }
    })
}

fn algorithm_info(opt: &Optimizer, config: &SolveConfig) -> AlgorithmInfo {
    let (population, crossover, mutation, generations) = match opt {
        Optimizer::Sga(c) => (c.population, c.crossover, c.mutation, c.generations),
        Optimizer::Paper(c) => (c.population, c.crossover, c.mutation, c.generations),
    };
    AlgorithmInfo {
        name: opt.name().to_string(),
        population: Some(population),
        crossover: Some(crossover),
        mutation: Some(mutation),
        generations: (generations != usize::MAX).then_some(generations),
        runs: config.runs,
        seed: config.seed,
        time_limit: config.time_limit,
    }
}

/// What ran when no optimizer did (`evaluate`, `exact`).
fn solver_info(name: &str, config: &SolveConfig) -> AlgorithmInfo {
    AlgorithmInfo {
        name: name.into(),
        population: None,
        crossover: None,
        mutation: None,
        generations: None,
        runs: 0,
        seed: config.seed,
        time_limit: None,
    }
}

/// The best of several runs: feasible first, then fitness, then the lowest run index.
fn best_run(runs: &[Evolution]) -> usize {
    let mut best = 0;
    for (k, e) in runs.iter().enumerate().skip(1) {
        let (a, b) = (&e.evaluation, &runs[best].evaluation);
        if (a.feasible && !b.feasible)
            || (a.feasible == b.feasible && a.fitness > b.fitness + 1e-12)
        {
            best = k;
        }
    }
    best
}

fn records(runs: &[Evolution], seed: u64) -> Vec<RunRecord> {
    runs.iter()
        .enumerate()
        .map(|(k, e)| RunRecord {
            seed: run_seed(seed, k),
            best_fitness: e.evaluation.fitness,
            feasible: e.evaluation.feasible,
            generation_of_best: e.generation_of_best,
            generations: e.generations,
            stop: e.stop,
        })
        .collect()
}

/// The quartiles over `runs` of the best so far, per generation.
fn quartiles(runs: &[Evolution]) -> Vec<Quartiles> {
    let histories: Vec<&[super::GenStat]> = runs.iter().map(|r| r.convergence.as_slice()).collect();
    best_so_far(&histories)
}

fn exact_optimum(
    p: &Problem,
    incumbent: Option<&[usize]>,
    limit: usize,
    budget: &dyn Budget,
) -> (Optimum, Option<Vec<usize>>) {
    let r = exact::solve_within(
        p,
        incumbent,
        &ExactConfig {
            max_states: limit,
            ..ExactConfig::default()
        },
        budget,
    );
    let best_infeasible = if r.proven {
        exact::best_infeasible(p, 15)
    } else {
        None
    };
    let note = r.gave_up.clone().or_else(|| {
        best_infeasible.map(|b| {
            if b < r.fitness {
                "no precedence-violating permutation scores higher".to_string()
            } else {
                "a precedence-violating permutation scores at least as high".to_string()
            }
        })
    });
    let optimum = Optimum {
        fitness: r.fitness,
        proven: r.proven,
        method: "exact".into(),
        bound: r.bound,
        sequence: r
            .sequence
            .as_ref()
            .map(|s| s.iter().map(|&i| p.ids[i]).collect()),
        ties: r.ties,
        states: r.states,
        best_infeasible,
        note,
    };
    (optimum, r.sequence)
}

/// Runs `opt` as configured, telling `progress`.
fn run_all(
    p: &Problem,
    opt: &Optimizer,
    config: &SolveConfig,
    budget: &(dyn Fn(usize) -> Box<dyn Budget> + Sync),
    progress: &dyn Progress,
) -> Vec<Evolution> {
    progress.start(opt.name(), config.runs);
    let runs = run_many(p, opt, config.seed, config.runs, budget, &|| {
        progress.run_done()
    });
    progress.finish();
    runs
}

/// The whole seq.json document for `product`. Deterministic for a given config unless
/// the deadline cuts runs short.
///
/// # Errors
/// A configuration that cannot run ([`SolveError`]).
pub fn solve(
    product: Product,
    config: &SolveConfig,
    deadline: &dyn Deadline,
    progress: &dyn Progress,
) -> Result<SequenceDoc, SolveError> {
    let p = Problem::new(&product);
    if let Some(ids) = &config.evaluate {
        let best = p.evaluate(&p.indices_of(ids)?);
        return Ok(SequenceDoc {
            schema: SCHEMA.into(),
            product,
            algorithm: solver_info("evaluate", config),
            stats: summarize(&[], None),
            best,
            optimum: None,
            runs: vec![],
            convergence: vec![],
            best_so_far: vec![],
            comparison: None,
        });
    }
    if config.runs == 0 {
        return Err(SolveError::NoRuns);
    }
    if config.algorithm == Algorithm::Exact {
        let opt = optimizer(config, Algorithm::Sga)?;
        let warm_count = config.runs.max(WARM_START_RUNS);
        let budget = deadline.runs(0.0, WARM_START_SHARE, warm_count);
        let warm_runs = run_many(&p, &opt, config.seed, warm_count, &budget, &|| {});
        let warm = &warm_runs[best_run(&warm_runs)];
        let limit = config
            .exact_limit
            .unwrap_or(ExactConfig::default().max_states);
        let exact_budget = deadline.at(EXACT_SHARE);
        let (optimum, seq) = exact_optimum(&p, Some(&warm.best), limit, exact_budget.as_ref());
        let best = p.evaluate(seq.as_deref().unwrap_or(&warm.best));
        return Ok(SequenceDoc {
            schema: SCHEMA.into(),
            product,
            algorithm: solver_info("exact", config),
            stats: summarize(&[], Some(optimum.fitness).filter(|_| optimum.proven)),
            best,
            optimum: Some(optimum),
            runs: vec![],
            convergence: vec![],
            best_so_far: vec![],
            comparison: None,
        });
    }
    if config.compare == Some(Algorithm::Exact) {
        return Err(SolveError::CompareExact);
    }
    let opt = optimizer(config, config.algorithm)?;
    let compare = config
        .compare
        .map(|other| optimizer(config, other))
        .transpose()?;
    let exact = config.exact && p.n <= EXACT_MAX_COMPONENTS;
    let end = if exact {
        OPTIMIZER_SHARE_BEFORE_EXACT
    } else {
        OPTIMIZER_SHARE
    };
    // With --compare the two optimizers have half of the optimizer's time each.
    let mid = if compare.is_some() { end / 2.0 } else { end };
    let runs = run_all(
        &p,
        &opt,
        config,
        &deadline.runs(0.0, mid, config.runs),
        progress,
    );
    let b = best_run(&runs);
    let exact_budget = deadline.at(EXACT_SHARE);
    let optimum = config.exact.then(|| {
        // The solver needs a feasible incumbent (so that what it reports is finite): the
        // paper's GAs may end infeasible, then asmplan's SGA supplies one.
        let incumbent = if runs[b].evaluation.feasible {
            runs[b].best.clone()
        } else {
            let sga = Optimizer::Sga(SgaConfig::default());
            run_one(&p, &sga, config.seed, exact_budget.as_ref()).best
        };
        exact_optimum(
            &p,
            Some(&incumbent),
            config.exact_limit.unwrap_or(EXACT_LIMIT_AFTER_OPTIMIZER),
            exact_budget.as_ref(),
        )
        .0
    });
    let known = optimum.as_ref().filter(|o| o.proven).map(|o| o.fitness);
    let comparison = compare.map(|o| {
        let others = run_all(
            &p,
            &o,
            config,
            &deadline.runs(mid, end, config.runs),
            progress,
        );
        let ob = best_run(&others);
        Comparison {
            algorithm: algorithm_info(&o, config),
            best: others[ob].evaluation.clone(),
            stats: summarize(&others, known),
            convergence: others[ob].convergence.clone(),
            best_so_far: quartiles(&others),
        }
    });
    Ok(SequenceDoc {
        schema: SCHEMA.into(),
        algorithm: algorithm_info(&opt, config),
        best: runs[b].evaluation.clone(),
        stats: summarize(&runs, known),
        runs: records(&runs, config.seed),
        convergence: runs[b].convergence.clone(),
        best_so_far: quartiles(&runs),
        optimum,
        comparison,
        product,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::product::parse_product_toml;

    fn paper14() -> Product {
        parse_product_toml(include_str!("../../fixtures/paper14.toml")).unwrap()
    }

    #[test]
    fn the_default_proves_the_papers_optimum_and_evaluate_scores_table_1() {
        let doc = solve(paper14(), &SolveConfig::default(), &NoDeadline, &Silent).unwrap();
        let o = doc.optimum.expect("the exact solver runs after the SGA");
        assert!(o.proven);
        assert!((doc.best.fitness - o.fitness).abs() < 1e-12);
        let identity: Vec<u32> = (1..=14).collect();
        let config = SolveConfig {
            evaluate: Some(identity),
            ..SolveConfig::default()
        };
        let doc = solve(paper14(), &config, &NoDeadline, &Silent).unwrap();
        // Table 1: n_d = 4, n_t = 7, SI = 9, B = 1 for the identity sequence.
        let b = &doc.best;
        assert_eq!(
            (
                b.direction_changes,
                b.tool_changes,
                b.stability_index,
                b.base_first
            ),
            (4, 7, 9, true)
        );
    }

    #[test]
    fn configurations_that_cannot_run_say_why() {
        let run =
            |config: SolveConfig| solve(paper14(), &config, &NoDeadline, &Silent).unwrap_err();
        assert_eq!(
            run(SolveConfig {
                runs: 0,
                ..SolveConfig::default()
            }),
            SolveError::NoRuns
        );
        assert_eq!(
            run(SolveConfig {
                population: Some(1),
                ..SolveConfig::default()
            }),
            SolveError::Population
        );
        assert_eq!(
            run(SolveConfig {
                compare: Some(Algorithm::Exact),
                ..SolveConfig::default()
            }),
            SolveError::CompareExact
        );
        assert_eq!(
            run(SolveConfig {
                evaluate: Some(vec![1, 2]),
                ..SolveConfig::default()
            })
            .to_string(),
            "--evaluate: components 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14 are missing; a sequence lists every component once"
        );
    }

    /// A deadline that has already passed stops every run at once; the document is
    /// still whole and its best is a feasible sequence.
    #[test]
    fn a_spent_deadline_still_gives_a_whole_document() {
        struct Spent;
        struct Done;
        impl Budget for Done {
            fn exhausted(&self) -> bool {
                true
            }
        }
        impl Deadline for Spent {
            fn at(&self, _: f64) -> Box<dyn Budget> {
                Box::new(Done)
            }
            fn runs(
                &self,
                _: f64,
                _: f64,
                _: usize,
            ) -> Box<dyn Fn(usize) -> Box<dyn Budget> + Sync> {
                Box::new(|_| Box::new(Done))
            }
        }
        let config = SolveConfig {
            runs: 3,
            time_limit: Some(0.001),
            ..SolveConfig::default()
        };
        let doc = solve(paper14(), &config, &Spent, &Silent).unwrap();
        assert_eq!(doc.runs.len(), 3);
        assert!(doc.best.feasible);
        assert!(doc
            .runs
            .iter()
            .all(|r| r.stop == super::super::StopReason::TimeLimit));
    }
}
