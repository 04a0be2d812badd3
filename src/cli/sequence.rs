//! `asmplan sequence product.toml`: reads a product, hands it to
//! [`crate::sequence::solve`] with the options and the clock of `--time-limit`, and
//! writes seq.json or a text summary and the convergence chart.

use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use clap::Args;

use super::args::{count_in, float_in, probability, Format};
use super::io::{check_outputs, read_input, Outputs};
use crate::plot::{band_chart_svg, Band};
use crate::product::{parse_product_toml, Product};
use crate::sequence::document::SequenceDoc;
pub use crate::sequence::solve::Algorithm;
use crate::sequence::solve::{solve, Deadline, Progress, SolveConfig};
use crate::sequence::{Budget, Unlimited};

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

    /// The optimizer: sga (asmplan's sexual GA), sga-paper and ga-paper (the paper's
    /// sexual and plain GA, as section 3.1.3 gives them), or exact (proves the optimum).
    #[arg(long, value_enum, default_value_t = Algorithm::Sga, hide_possible_values = true)]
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

    /// Also run this algorithm (a word of --algorithm) on the same seeds, for a
    /// side-by-side table and plot.
    #[arg(
        long,
        value_enum,
        value_name = "ALGORITHM",
        hide_possible_values = true
    )]
    pub compare: Option<Algorithm>,

    /// Draw the convergence chart (Fig. 4 over many runs) into this .svg or .png file:
    /// per algorithm, the median over runs of the best fitness so far, with its
    /// interquartile band.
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

/// The clock behind `--time-limit`: it bounds the whole command, from the start of
/// reading the product to the last byte written. How the time is shared is
/// [`solve`]'s policy; this only turns shares into moments.
#[derive(Clone, Copy)]
struct TimePlan {
    start: Instant,
    limit: Option<Duration>,
}

impl TimePlan {
    fn new(start: Instant, time_limit: Option<f64>) -> TimePlan {
        TimePlan {
            start,
            limit: time_limit.map(Duration::from_secs_f64),
        }
    }

    /// A budget that runs out at `until` (never without one).
    fn until(until: Option<Instant>) -> Box<dyn Budget> {
        match until {
            Some(until) => Box::new(TimeBudget { until }),
            None => Box::new(Unlimited),
        }
    }
}

impl Deadline for TimePlan {
    fn at(&self, share: f64) -> Box<dyn Budget> {
        TimePlan::until(self.limit.map(|l| self.start + l.mul_f64(share)))
    }

    /// The runs go in waves of one per thread, so each gets the interval's length
    /// times threads/runs, from when it starts, and none outlasts `to`.
    fn runs(
        &self,
        from: f64,
        to: f64,
        runs: usize,
    ) -> Box<dyn Fn(usize) -> Box<dyn Budget> + Sync> {
        let Some(limit) = self.limit else {
            return Box::new(|_| Box::new(Unlimited));
        };
        let waves = runs.div_ceil(rayon::current_num_threads().max(1)).max(1);
        let end = self.start + limit.mul_f64(to);
        let slice = limit.mul_f64((to - from).max(0.0) / waves as f64);
        Box::new(move |_k: usize| TimePlan::until(Some((Instant::now() + slice).min(end))))
    }
}

/// A progress bar on a terminal for commands of several runs.
struct Bar {
    quiet: bool,
    bar: std::sync::Mutex<Option<indicatif::ProgressBar>>,
}

impl Progress for Bar {
    fn start(&self, name: &str, runs: usize) {
        if self.quiet || runs < 2 || !std::io::stderr().is_terminal() {
            return;
        }
        let bar = indicatif::ProgressBar::new(runs as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{prefix} [{bar:30}] {pos}/{len} runs {elapsed}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        bar.set_prefix(name.to_string());
        if let Ok(mut slot) = self.bar.lock() {
            *slot = Some(bar);
        }
    }
    fn run_done(&self) {
        if let Ok(slot) = self.bar.lock() {
            if let Some(b) = slot.as_ref() {
                b.inc(1);
            }
        }
    }
    fn finish(&self) {
        if let Ok(mut slot) = self.bar.lock() {
            if let Some(b) = slot.take() {
                b.finish_and_clear();
            }
        }
    }
}

/// The command line's options as the stage's configuration.
///
/// # Errors
/// `--evaluate` lists something other than ids.
fn config(args: &SequenceArgs) -> Result<SolveConfig> {
    let evaluate = match &args.evaluate {
        None => None,
        Some(list) => Some(
            list.split(',')
                .map(str::trim)
                .filter(|s| !s.is_empty())
                .map(|s| {
                    s.parse::<u32>()
                        .with_context(|| format!("--evaluate: \"{s}\" is not a component id"))
                })
                .collect::<Result<Vec<u32>>>()?,
        ),
    };
    Ok(SolveConfig {
        algorithm: args.algorithm,
        evaluate,
        runs: args.runs,
        seed: args.seed,
        population: args.population,
        crossover: args.crossover,
        mutation: args.mutation,
        generations: args.generations,
        time_limit: args.time_limit,
        exact_limit: args.exact_limit,
        exact: !args.no_exact,
        compare: args.compare,
    })
}

/// Builds the whole seq.json document for the command line's options.
fn build(
    args: &SequenceArgs,
    product: Product,
    quiet: bool,
    time: TimePlan,
) -> Result<SequenceDoc> {
    let bar = Bar {
        quiet,
        bar: std::sync::Mutex::new(None),
    };
    Ok(solve(product, &config(args)?, &time, &bar)?)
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

/// The colours of the algorithms in the convergence chart, by name.
fn colour_of(name: &str) -> &'static str {
    match name {
        "sga" => "#c0392b",
        "sga-paper" => "#2c6fbb",
        "ga-paper" => "#27864a",
        _ => "#555555",
    }
}

/// The convergence chart (Fig. 4) of every algorithm in `docs` (each document's own
/// and its comparison's), on one shared axis: the median over runs of the best so
/// far, with its interquartile band. SVG, or PNG by `path`'s extension.
pub(crate) fn plot(docs: &[&SequenceDoc], path: &Path) -> Result<Vec<u8>> {
    let mut bands = Vec::new();
    for doc in docs {
        let runs = doc.algorithm.runs;
        bands.push((doc.algorithm.name.as_str(), runs, &doc.best_so_far));
        if let Some(c) = &doc.comparison {
            bands.push((c.algorithm.name.as_str(), c.algorithm.runs, &c.best_so_far));
        }
    }
    let bands: Vec<Band> = bands
        .into_iter()
        .filter(|(_, _, q)| !q.is_empty())
        .map(|(name, runs, q)| Band {
            label: format!("{name} ({runs} run{})", if runs == 1 { "" } else { "s" }),
            colour: colour_of(name),
            points: q
                .iter()
                .map(|r| (r.generation as f64, r.lower, r.median, r.upper))
                .collect(),
        })
        .collect();
    let optimum = docs
        .iter()
        .find_map(|d| d.optimum.as_ref().filter(|o| o.proven))
        .map(|o| (o.fitness, "proven optimum"));
    let svg = band_chart_svg(
        "Best fitness so far: median over runs, band from lower to upper quartile",
        &bands,
        "generation",
        "fitness FF",
        optimum,
    );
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
        outputs.file(path, plot(&[&doc], path)?);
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
