//! `asmplan sequence product.toml`: reads a product, runs an optimizer (and the exact
//! solver where it proves quickly), writes seq.json or a text summary, and draws the
//! convergence plot.

use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};

use super::args::{count_in, float_in, probability};
use super::io::{check_outputs, read_input, Outputs};
use crate::plot::{line_chart_svg, Panel, Series};
use crate::product::{parse_product_toml, Product};
use crate::sequence::document::{
    AlgorithmInfo, Comparison, Optimum, RunRecord, SequenceDoc, SCHEMA,
};
use crate::sequence::exact::{self, ExactConfig};
use crate::sequence::ga::PaperConfig;
use crate::sequence::sga::SgaConfig;
use crate::sequence::stats::summarize;
use crate::sequence::{run_many, run_seed, Budget, Evolution, Optimizer, Problem, Unlimited};

/// Which optimizer `sequence` runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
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

/// Output format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    Json,
    Text,
}

/// The most runs of one command: each keeps its convergence history.
const MAX_RUNS: u64 = 10_000;
/// The longest `--time-limit`, a day.
const MAX_SECONDS: f64 = 86_400.0;
/// The exact solver's largest state budget, about 4 GB (see `ExactConfig`).
const MAX_EXACT_STATES: u64 = 20_000_000;

#[derive(Debug, Args)]
pub struct SequenceArgs {
    /// The product file (TOML), or - for stdin.
    pub input: PathBuf,

    /// The optimizer.
    #[arg(long, value_enum, default_value_t = Algorithm::Sga)]
    pub algorithm: Algorithm,

    /// Score this sequence instead of optimizing: comma-separated ids, e.g. 1,2,3.
    #[arg(long, value_name = "IDS")]
    pub evaluate: Option<String>,

    /// Independent runs (in parallel), 1 to 10000; run k uses seed SEED + k.
    #[arg(long, default_value_t = 1, value_parser = |s: &str| count_in(s, 1, MAX_RUNS))]
    pub runs: usize,

    /// Seed of the random generator (ChaCha8).
    #[arg(long, default_value_t = 7)]
    pub seed: u64,

    /// Population size, 2 to 10000 [default: 20].
    #[arg(long, value_parser = |s: &str| count_in(s, 2, 10_000))]
    pub population: Option<usize>,

    /// Crossover probability [default: 0.9].
    #[arg(long, value_parser = probability)]
    pub crossover: Option<f64>,

    /// Mutation probability per child [default: 0.3 for sga, 0.05 for the paper's].
    #[arg(long, value_parser = probability)]
    pub mutation: Option<f64>,

    /// Generation limit, 1 to 1000000 [default: 500].
    #[arg(long, value_parser = |s: &str| count_in(s, 1, 1_000_000))]
    pub generations: Option<usize>,

    /// Seconds for the whole command (at most a day): the runs share the first 60 %
    /// (85 % with --no-exact) and run until it is spent instead of stopping when the best
    /// stalls, the exact solver stops at 90 %. Trades away byte-identical output.
    #[arg(long, value_name = "SECONDS", value_parser = |s: &str| float_in(s, 0.001, MAX_SECONDS))]
    pub time_limit: Option<f64>,

    /// Most states the exact solver may keep (40–100 bytes each; the default stays within 4 GB) before it gives up
    /// with the best bound [default: 20000000 for --algorithm exact, 3000000 otherwise].
    #[arg(long, value_name = "STATES", value_parser = |s: &str| count_in(s, 0, MAX_EXACT_STATES))]
    pub exact_limit: Option<usize>,

    /// Do not run the exact solver after the optimizer (no optimum, no success rate).
    #[arg(long)]
    pub no_exact: bool,

    /// Also run this algorithm on the same seeds, for a side-by-side table and plot.
    #[arg(long, value_enum, value_name = "ALGORITHM")]
    pub compare: Option<Algorithm>,

    /// Draw best and mean fitness per generation (Fig. 4) into this .svg or .png file.
    #[arg(long, value_name = "FILE.svg|FILE.png")]
    pub plot: Option<PathBuf>,

    /// Write the document here instead of stdout.
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,

    /// json (seq.json) or text (a summary).
    #[arg(long, value_enum, default_value_t = Format::Json)]
    pub format: Format,
}

/// Reads and validates product.toml, errors rendered as `file:line:col: message`.
///
/// # Errors
/// Unreadable file or invalid product.
pub fn load_product(path: &Path) -> Result<Product> {
    let input = read_input(path)?;
    parse_product_toml(&input.text).map_err(|e| anyhow::anyhow!(e.render(&input.name, &input.text)))
}

struct TimeBudget {
    until: Instant,
}

impl Budget for TimeBudget {
    fn exhausted(&self) -> bool {
        Instant::now() >= self.until
    }
}

fn optimizer(args: &SequenceArgs, algorithm: Algorithm) -> Result<Optimizer> {
    for (name, v) in [("crossover", args.crossover), ("mutation", args.mutation)] {
        if let Some(v) = v {
            if !(0.0..=1.0).contains(&v) {
                bail!("--{name} {v} is not a probability in [0, 1]");
            }
        }
    }
    if args.population == Some(0) || args.population == Some(1) {
        bail!("--population must be at least 2 (one male, one female)");
    }
    // A time-limited run stops on its budget, not on a generation count.
    let generations = args.generations.unwrap_or(if args.time_limit.is_some() {
        usize::MAX
    } else {
        500
    });
    Ok(match algorithm {
        Algorithm::Sga | Algorithm::Exact => {
            let d = SgaConfig::default();
            Optimizer::Sga(SgaConfig {
                population: args.population.unwrap_or(d.population),
                crossover: args.crossover.unwrap_or(d.crossover),
                mutation: args.mutation.unwrap_or(d.mutation),
                generations,
                stall: if args.time_limit.is_some() {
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
                population: args.population.unwrap_or(d.population),
                crossover: args.crossover.unwrap_or(d.crossover),
                mutation: args.mutation.unwrap_or(d.mutation),
                generations,
                sexual: algorithm == Algorithm::SgaPaper,
            })
        }
    })
}

fn algorithm_info(opt: &Optimizer, args: &SequenceArgs, runs: usize) -> AlgorithmInfo {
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
        runs,
        seed: args.seed,
        time_limit: args.time_limit,
    }
}

/// How a `--time-limit` is spent. It bounds the whole command, from the start of
/// reading the product to the last byte written: the optimizer's runs have the first
/// part, the exact solver the next, and the rest is left for writing the output.
#[derive(Clone, Copy)]
pub(crate) struct TimePlan {
    start: Instant,
    limit: Option<Duration>,
}

/// Shares of the time limit, from the command's start: where the optimizer stops
/// when the exact solver follows, where it stops when it does not, and where the
/// exact solver stops.
const OPTIMIZER_SHARE_BEFORE_EXACT: f64 = 0.6;
const OPTIMIZER_SHARE: f64 = 0.85;
const EXACT_SHARE: f64 = 0.9;

impl TimePlan {
    pub(crate) fn new(start: Instant, time_limit: Option<f64>) -> TimePlan {
        TimePlan {
            start,
            limit: time_limit.map(Duration::from_secs_f64),
        }
    }

    /// The moment a share of the limit is spent (None without a limit).
    fn at(&self, share: f64) -> Option<Instant> {
        self.limit.map(|l| self.start + l.mul_f64(share))
    }

    /// A budget that runs out at `until` (never without one).
    fn until(until: Option<Instant>) -> Box<dyn Budget> {
        match until {
            Some(until) => Box::new(TimeBudget { until }),
            None => Box::new(Unlimited),
        }
    }

    /// The budget maker for `runs` runs between `from` and `to` (shares of the limit):
    /// the runs go in waves of one per thread, so each gets the interval's length
    /// times threads/runs, from when it starts, and none outlasts `to`.
    fn runs(&self, from: f64, to: f64, runs: usize) -> impl Fn(usize) -> Box<dyn Budget> + Sync {
        let (end, slice) = match self.limit {
            Some(l) => {
                let waves = runs.div_ceil(rayon::current_num_threads().max(1)).max(1);
                (
                    self.at(to),
                    Some(l.mul_f64((to - from).max(0.0) / waves as f64)),
                )
            }
            None => (None, None),
        };
        move |_k: usize| {
            let own = slice.map(|s| Instant::now() + s);
            TimePlan::until(match (own, end) {
                (Some(a), Some(b)) => Some(a.min(b)),
                (a, b) => a.or(b),
            })
        }
    }
}

/// Runs `opt` `runs` times with a progress bar on a terminal, within `budget`.
fn run_runs(
    p: &Problem,
    opt: &Optimizer,
    args: &SequenceArgs,
    quiet: bool,
    budget: &(dyn Fn(usize) -> Box<dyn Budget> + Sync),
) -> Vec<Evolution> {
    let bar = (!quiet && args.runs > 1 && std::io::stderr().is_terminal()).then(|| {
        let bar = indicatif::ProgressBar::new(args.runs as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{prefix} [{bar:30}] {pos}/{len} runs {elapsed}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        bar.set_prefix(opt.name());
        bar
    });
    let done = || {
        if let Some(b) = &bar {
            b.inc(1);
        }
    };
    let runs = run_many(p, opt, args.seed, args.runs, budget, &done);
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    runs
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

/// Builds the whole seq.json document (pure but for timing under --time-limit).
pub(crate) fn build(
    args: &SequenceArgs,
    product: Product,
    quiet: bool,
    time: TimePlan,
) -> Result<SequenceDoc> {
    let p = Problem::new(&product);
    if let Some(list) = &args.evaluate {
        let ids: Vec<u32> = list
            .split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(|s| {
                s.parse::<u32>()
                    .with_context(|| format!("--evaluate: \"{s}\" is not a component id"))
            })
            .collect::<Result<_>>()?;
        let seq = p
            .indices_of(&ids)
            .map_err(|e| anyhow::anyhow!("--evaluate {list}: {e}"))?;
        let best = p.evaluate(&seq);
        return Ok(SequenceDoc {
            schema: SCHEMA.into(),
            product,
            algorithm: AlgorithmInfo {
                name: "evaluate".into(),
                population: None,
                crossover: None,
                mutation: None,
                generations: None,
                runs: 0,
                seed: args.seed,
                time_limit: None,
            },
            stats: summarize(&[], None),
            best,
            optimum: None,
            runs: vec![],
            convergence: vec![],
            comparison: None,
        });
    }
    if args.runs == 0 {
        bail!("--runs must be at least 1");
    }
    if args.algorithm == Algorithm::Exact {
        // An incumbent from the optimizer makes the bound bite early: the best of at
        // least 8 seeded runs (in parallel, so as deterministic as any run).
        let opt = optimizer(args, Algorithm::Sga)?;
        let warm_count = args.runs.max(8);
        let budget = time.runs(0.0, 0.3, warm_count);
        let warm_runs = run_many(&p, &opt, args.seed, warm_count, &budget, &|| {});
        let warm = &warm_runs[best_run(&warm_runs)];
        let limit = args
            .exact_limit
            .unwrap_or(ExactConfig::default().max_states);
        let exact_budget = TimePlan::until(time.at(EXACT_SHARE));
        let (optimum, seq) = exact_optimum(&p, Some(&warm.best), limit, exact_budget.as_ref());
        let best = p.evaluate(seq.as_deref().unwrap_or(&warm.best));
        return Ok(SequenceDoc {
            schema: SCHEMA.into(),
            product,
            algorithm: AlgorithmInfo {
                name: "exact".into(),
                population: None,
                crossover: None,
                mutation: None,
                generations: None,
                runs: 0,
                seed: args.seed,
                time_limit: None,
            },
            stats: summarize(&[], Some(optimum.fitness).filter(|_| optimum.proven)),
            best,
            optimum: Some(optimum),
            runs: vec![],
            convergence: vec![],
            comparison: None,
        });
    }
    let opt = optimizer(args, args.algorithm)?;
    // The exact solver handles up to 128 components (beyond, it returns at once).
    let end = if args.no_exact || p.n > 128 {
        OPTIMIZER_SHARE
    } else {
        OPTIMIZER_SHARE_BEFORE_EXACT
    };
    // With --compare the two optimizers have half of the optimizer's time each.
    let mid = if args.compare.is_some() {
        end / 2.0
    } else {
        end
    };
    let runs = run_runs(&p, &opt, args, quiet, &time.runs(0.0, mid, args.runs));
    let b = best_run(&runs);
    let exact_budget = TimePlan::until(time.at(EXACT_SHARE));
    let optimum = (!args.no_exact).then(|| {
        // The solver needs a feasible incumbent (so that what it reports is finite): the
        // paper's GAs may end infeasible, then asmplan's SGA supplies one.
        let incumbent = if runs[b].evaluation.feasible {
            runs[b].best.clone()
        } else {
            let sga = Optimizer::Sga(SgaConfig::default());
            crate::sequence::run_one(&p, &sga, args.seed, exact_budget.as_ref()).best
        };
        exact_optimum(
            &p,
            Some(&incumbent),
            args.exact_limit.unwrap_or(3_000_000),
            exact_budget.as_ref(),
        )
        .0
    });
    let known = optimum.as_ref().filter(|o| o.proven).map(|o| o.fitness);
    let comparison = match args.compare {
        None => None,
        Some(Algorithm::Exact) => bail!("--compare takes an optimizer: sga, sga-paper or ga-paper"),
        Some(other) => {
            let o = optimizer(args, other)?;
            let others = run_runs(&p, &o, args, quiet, &time.runs(mid, end, args.runs));
            let ob = best_run(&others);
            Some(Comparison {
                algorithm: algorithm_info(&o, args, args.runs),
                best: others[ob].evaluation.clone(),
                stats: summarize(&others, known),
                convergence: others[ob].convergence.clone(),
            })
        }
    };
    Ok(SequenceDoc {
        schema: SCHEMA.into(),
        algorithm: algorithm_info(&opt, args, args.runs),
        best: runs[b].evaluation.clone(),
        stats: summarize(&runs, known),
        runs: records(&runs, args.seed),
        convergence: runs[b].convergence.clone(),
        optimum,
        comparison,
        product,
    })
}

/// The `--format text` summary.
pub fn text_summary(doc: &SequenceDoc) -> String {
    let mut s = String::new();
    let b = &doc.best;
    let ids: Vec<String> = b.sequence.iter().map(u32::to_string).collect();
    let _ = writeln!(
        s,
        "product:   {} ({} components)",
        doc.product.name,
        doc.product.components.len()
    );
    let _ = writeln!(
        s,
        "algorithm: {}, {} run(s), seed {}",
        doc.algorithm.name, doc.algorithm.runs, doc.algorithm.seed
    );
    let _ = writeln!(s, "best:      {}", ids.join(" "));
    let _ = writeln!(
        s,
        "           FF {:.6}  n_d {}  n_t {}  SI {}  B {}  FV {}  {}",
        b.fitness,
        b.direction_changes,
        b.tool_changes,
        b.stability_index,
        u8::from(b.base_first),
        b.violations,
        if b.feasible { "feasible" } else { "INFEASIBLE" }
    );
    if let Some(o) = &doc.optimum {
        if o.proven {
            let ties = o
                .ties
                .map_or(String::new(), |t| format!(", {t} sequence(s) tie"));
            let _ = writeln!(
                s,
                "optimum:   {:.6} (proven{ties}; {} states)",
                o.fitness, o.states
            );
        } else {
            let _ = writeln!(
                s,
                "optimum:   not proven; best known {:.6}, bound {:.6} ({})",
                o.fitness,
                o.bound,
                o.note.as_deref().unwrap_or("")
            );
        }
        if let Some(bi) = o.best_infeasible {
            let _ = writeln!(
                s,
                "           best precedence-violating permutation: {bi:.6}"
            );
        }
    }
    let mut stat_line = |name: &str, st: &crate::sequence::stats::Stats| {
        if st.runs == 0 {
            return;
        }
        let rate = st.success_rate.map_or(String::new(), |r| {
            format!("optimum in {:.0}% of runs, ", 100.0 * r)
        });
        let _ = writeln!(
            s,
            "{:<11}{rate}mean best {:.6}, feasible {:.0}%, median generation of best {}",
            format!("{name}:"),
            st.mean_best,
            100.0 * st.feasible_rate,
            st.median_generation_of_best
        );
    };
    stat_line(&doc.algorithm.name, &doc.stats);
    if let Some(c) = &doc.comparison {
        stat_line(&c.algorithm.name, &c.stats);
    }
    s
}

/// The convergence chart for `path` (SVG or PNG by its extension).
pub(crate) fn plot(doc: &SequenceDoc, path: &Path) -> Result<Vec<u8>> {
    let panel = |name: &str, conv: &[crate::sequence::GenStat]| Panel {
        title: name.to_uppercase(),
        series: vec![
            Series {
                label: "best",
                colour: "#c0392b",
                points: conv.iter().map(|g| (g.generation as f64, g.best)).collect(),
            },
            Series {
                label: "mean",
                colour: "#2c6fbb",
                points: conv.iter().map(|g| (g.generation as f64, g.mean)).collect(),
            },
        ],
    };
    let mut panels = vec![panel(&doc.algorithm.name, &doc.convergence)];
    if let Some(c) = &doc.comparison {
        panels.push(panel(&c.algorithm.name, &c.convergence));
    }
    let svg = line_chart_svg(&panels, "generation", "fitness FF");
    super::raster::picture("--plot", path, &svg)
}

/// Runs `asmplan sequence`.
///
/// # Errors
/// Invalid input or options; unwritable outputs.
pub fn run(args: &SequenceArgs, quiet: bool) -> Result<()> {
    let time = TimePlan::new(Instant::now(), args.time_limit);
    check_outputs(&[
        ("-o", args.output.as_deref()),
        ("--plot", args.plot.as_deref()),
    ])?;
    let product = load_product(&args.input)?;
    let doc = build(args, product, quiet, time)?;
    let mut outputs = Outputs::new();
    if let Some(path) = &args.plot {
        if doc.convergence.is_empty() {
            bail!("--plot needs an optimizer run (not --evaluate or --algorithm exact)");
        }
        outputs.file(path, plot(&doc, path)?);
    }
    let bytes = match args.format {
        Format::Json => {
            let mut v = serde_json::to_vec_pretty(&doc).context("serialising seq.json")?;
            v.push(b'\n');
            v
        }
        Format::Text => text_summary(&doc).into_bytes(),
    };
    outputs.main(args.output.as_deref(), bytes);
    outputs.commit()
}
