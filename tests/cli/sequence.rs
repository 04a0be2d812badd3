//! `asmplan sequence`: the paper's numbers through the command line, every validation
//! error with its place, and byte-identical output across thread counts.

use serde::Deserialize;

use crate::harness::{asmplan, asmplan_stdin, fixture, Dir};

/// seq.json as this test reads it: its own types, unknown fields refused.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Doc {
    schema: String,
    product: serde_json::Value,
    algorithm: Algo,
    best: Best,
    optimum: Option<Optimum>,
    runs: Vec<serde_json::Value>,
    stats: Stats,
    convergence: Vec<serde_json::Value>,
    #[serde(default)]
    best_so_far: Vec<serde_json::Value>,
    comparison: Option<serde_json::Value>,
}

#[derive(Debug, Deserialize)]
struct Algo {
    name: String,
    runs: usize,
    seed: u64,
    #[serde(flatten)]
    _rest: serde_json::Map<String, serde_json::Value>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Best {
    sequence: Vec<u32>,
    fitness: f64,
    direction_changes: u32,
    tool_changes: u32,
    stability_index: u32,
    base_first: bool,
    violations: u32,
    feasible: bool,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Optimum {
    fitness: f64,
    proven: bool,
    method: String,
    bound: f64,
    sequence: Option<Vec<u32>>,
    ties: Option<u64>,
    states: usize,
    best_infeasible: Option<f64>,
    note: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Stats {
    runs: usize,
    success_rate: Option<f64>,
    mean_best: f64,
    feasible_rate: f64,
    median_generation_of_best: f64,
}

fn paper14() -> String {
    fixture("paper14.toml")
}

#[test]
fn evaluate_identity_reproduces_the_paper() {
    let dir = Dir::new();
    let r = asmplan(
        &[
            "sequence",
            &paper14(),
            "--evaluate",
            "1,2,3,4,5,6,7,8,9,10,11,12,13,14",
        ],
        dir.tmp.path(),
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    let doc: Doc = serde_json::from_str(&r.stdout).unwrap();
    assert_eq!(doc.schema, "asmplan/sequence/v1");
    assert_eq!(doc.algorithm.name, "evaluate");
    let b = &doc.best;
    assert_eq!(b.sequence, (1..=14).collect::<Vec<u32>>());
    assert_eq!(format!("{:.4}", b.fitness), "1.5269");
    assert_eq!(
        (b.tool_changes, b.direction_changes, b.stability_index),
        (7, 4, 9)
    );
    assert!(b.base_first && b.feasible);
    assert_eq!(b.violations, 0);
    assert_eq!(doc.product["components"].as_array().unwrap().len(), 14);
}

#[test]
fn evaluate_text_prints_every_part() {
    let dir = Dir::new();
    let r = asmplan(
        &[
            "sequence",
            &paper14(),
            "--evaluate",
            "2,1,3,4,5,6,7,8,9,10,11,12,13,14",
            "--format",
            "text",
        ],
        dir.tmp.path(),
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stdout.contains("FV 1"), "{}", r.stdout);
    assert!(r.stdout.contains("B 0"), "{}", r.stdout);
    assert!(r.stdout.contains("INFEASIBLE"), "{}", r.stdout);
}

#[test]
fn evaluate_rejects_non_permutations() {
    let dir = Dir::new();
    for (seq, want) in [
        ("1,2,3", "missing"),
        ("1,1,2,3,4,5,6,7,8,9,10,11,12,13", "more than once"),
        (
            "1,2,3,4,5,6,7,8,9,10,11,12,13,99",
            "99 is not in the product",
        ),
        ("1,x", "\"x\" is not a component id"),
    ] {
        let r = asmplan(&["sequence", &paper14(), "--evaluate", seq], dir.tmp.path());
        assert_eq!(r.code, 1, "{seq}");
        assert!(r.stderr.contains(want), "{seq}: {}", r.stderr);
        assert!(r.stdout.is_empty());
    }
}

#[test]
fn default_run_finds_the_proven_optimum_and_reports_ties() {
    let dir = Dir::new();
    let r = asmplan(&["sequence", &paper14(), "--runs", "20"], dir.tmp.path());
    assert_eq!(r.code, 0, "{}", r.stderr);
    let doc: Doc = serde_json::from_str(&r.stdout).unwrap();
    assert_eq!(doc.algorithm.name, "sga");
    assert_eq!(doc.algorithm.runs, 20);
    assert_eq!(doc.runs.len(), 20);
    let o = doc.optimum.expect("paper14 proves quickly");
    assert!(o.proven);
    assert_eq!(o.method, "exact");
    assert!((o.fitness - 397.0 / 260.0).abs() < 1e-12);
    assert_eq!(o.bound, o.fitness);
    assert_eq!(o.ties, Some(8));
    assert!(o.states > 0);
    assert_eq!(o.sequence.map(|s| s.len()), Some(14));
    assert_eq!(format!("{:.6}", o.best_infeasible.unwrap()), "1.460256");
    assert!(o.note.unwrap().contains("no precedence-violating"));
    assert!((doc.best.fitness - o.fitness).abs() < 1e-12);
    assert_eq!(doc.stats.runs, 20);
    assert!(doc.stats.success_rate.unwrap() >= 0.95);
    assert_eq!(doc.stats.feasible_rate, 1.0);
    assert!(doc.stats.mean_best <= o.fitness + 1e-12);
    let mut generations: Vec<f64> = doc
        .runs
        .iter()
        .map(|r| r["generation_of_best"].as_f64().unwrap())
        .collect();
    generations.sort_by(f64::total_cmp);
    let n = generations.len();
    let median = (generations[(n - 1) / 2] + generations[n / 2]) / 2.0;
    assert_eq!(doc.stats.median_generation_of_best, median);
    assert!(!doc.convergence.is_empty());
    assert!(doc.comparison.is_none());
    // At the last generation each run's best so far is its best: the band's quartiles
    // there are the quartiles of the runs' best fitness (linear, as numpy's default).
    let mut bests: Vec<f64> = doc
        .runs
        .iter()
        .map(|r| r["best_fitness"].as_f64().unwrap())
        .collect();
    bests.sort_by(f64::total_cmp);
    let quantile = |q: f64| {
        let at = q * (n - 1) as f64;
        let (lo, hi) = (at.floor() as usize, at.ceil() as usize);
        bests[lo] + (bests[hi] - bests[lo]) * (at - lo as f64)
    };
    let last = doc.best_so_far.last().expect("quartiles per generation");
    for (key, q) in [("lower", 0.25), ("median", 0.5), ("upper", 0.75)] {
        assert!(
            (last[key].as_f64().unwrap() - quantile(q)).abs() < 1e-12,
            "{key}: {last}"
        );
    }
    let first = &doc.best_so_far[0];
    assert_eq!(first["generation"], 0);
    assert!(first["median"].as_f64().unwrap() <= last["median"].as_f64().unwrap());
}

#[test]
fn exact_algorithm_proves_paper14() {
    let dir = Dir::new();
    let r = asmplan(
        &["sequence", &paper14(), "--algorithm", "exact"],
        dir.tmp.path(),
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    let doc: Doc = serde_json::from_str(&r.stdout).unwrap();
    assert_eq!(doc.algorithm.name, "exact");
    let o = doc.optimum.unwrap();
    assert!(o.proven);
    assert_eq!(o.ties, Some(8));
    assert_eq!(doc.best.fitness, o.fitness);
    assert!(doc.best.feasible);
}

#[test]
fn exact_limit_gives_up_honestly() {
    let dir = Dir::new();
    let r = asmplan(
        &[
            "sequence",
            &paper14(),
            "--algorithm",
            "exact",
            "--exact-limit",
            "10",
        ],
        dir.tmp.path(),
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    let doc: Doc = serde_json::from_str(&r.stdout).unwrap();
    let o = doc.optimum.unwrap();
    assert!(!o.proven);
    assert!(o.bound >= o.fitness);
    assert!(o.note.unwrap().contains("state limit"));
}

#[test]
fn output_is_byte_identical_across_thread_counts() {
    let dir = Dir::new();
    let args = |t: &'static str| {
        vec![
            "--threads",
            t,
            "sequence",
            "--runs",
            "8",
            "--seed",
            "3",
            "--compare",
            "ga-paper",
        ]
    };
    let mut one = args("1");
    let p = paper14();
    one.push(&p);
    let mut two = args("2");
    two.push(&p);
    let a = asmplan(&one, dir.tmp.path());
    let b = asmplan(&two, dir.tmp.path());
    assert_eq!(a.code, 0, "{}", a.stderr);
    assert_eq!(a.stdout, b.stdout);
    let doc: Doc = serde_json::from_str(&a.stdout).unwrap();
    assert!(doc.comparison.is_some());
    assert_eq!(doc.algorithm.seed, 3);
}

#[test]
fn paper_algorithms_run_and_stay_feasible_when_possible() {
    let dir = Dir::new();
    for algo in ["sga-paper", "ga-paper"] {
        let r = asmplan(
            &[
                "sequence",
                &paper14(),
                "--algorithm",
                algo,
                "--runs",
                "5",
                "--generations",
                "200",
            ],
            dir.tmp.path(),
        );
        assert_eq!(r.code, 0, "{}", r.stderr);
        let doc: Doc = serde_json::from_str(&r.stdout).unwrap();
        assert_eq!(doc.algorithm.name, algo);
        assert_eq!(doc.convergence.len(), 201);
        // The best of the runs is a feasible one whenever any run ended feasible, and
        // then the fittest of those; the rate counts them.
        let feasible: Vec<f64> = doc
            .runs
            .iter()
            .filter(|r| r["feasible"].as_bool().unwrap())
            .map(|r| r["best_fitness"].as_f64().unwrap())
            .collect();
        assert_eq!(doc.best.feasible, !feasible.is_empty(), "{algo}");
        assert_eq!(
            doc.stats.feasible_rate,
            feasible.len() as f64 / 5.0,
            "{algo}"
        );
        if let Some(top) = feasible.iter().copied().reduce(f64::max) {
            assert_eq!(doc.best.fitness, top, "{algo}");
        }
        // The paper's SGA keeps a feasible sequence on paper14 in most seeds.
        if algo == "sga-paper" {
            assert!(doc.best.feasible);
        }
    }
}

#[test]
fn reads_stdin_and_writes_files_whole() {
    let dir = Dir::new();
    let text = std::fs::read_to_string(paper14()).unwrap();
    let out = dir.path("seq.json");
    let plot = dir.path("conv.svg");
    let r = asmplan_stdin(
        &[
            "sequence",
            "-",
            "-o",
            out.to_str().unwrap(),
            "--plot",
            plot.to_str().unwrap(),
            "--compare",
            "ga-paper",
        ],
        dir.tmp.path(),
        &text,
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stdout.is_empty());
    let doc: Doc = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(doc.best.sequence.len(), 14);
    let svg = std::fs::read_to_string(&plot).unwrap();
    // Per algorithm, a median line over its interquartile band, named with its runs.
    assert_eq!(svg.matches("<polyline").count(), 2, "two medians");
    assert_eq!(svg.matches("<polygon").count(), 2, "two bands");
    assert!(
        svg.contains(">sga (1 run)<") && svg.contains(">ga-paper (1 run)<"),
        "{svg}"
    );
    // A failing run writes nothing.
    let bad = dir.path("bad.json");
    let r = asmplan(
        &[
            "sequence",
            &paper14(),
            "--evaluate",
            "1",
            "-o",
            bad.to_str().unwrap(),
        ],
        dir.tmp.path(),
    );
    assert_eq!(r.code, 1);
    assert!(!bad.exists());
}

#[test]
fn usage_errors_exit_2() {
    let dir = Dir::new();
    let r = asmplan(
        &["sequence", &paper14(), "--algorithm", "magic"],
        dir.tmp.path(),
    );
    assert_eq!(r.code, 2);
    let r = asmplan(&["sequence"], dir.tmp.path());
    assert_eq!(r.code, 2);
}

const GOOD: &str = r#"name = "small"
base = 1

[[component]]
id = 1
name = "base"
direction = "z-"
tool = 1

[[component]]
id = 3
name = "pin"
direction = "z-"
tool = 2
after = [1]

[[component]]
id = 5
name = "cap"
direction = "y+"
tool = 2
after = [3]

[[stability]]
from = 1
to = 3
kind = "stable"
"#;

/// Replaces `from` by `to` in the good product, runs it, expects exit 1 and all of `want`
/// in the message, with the place `file:line:col` at `line`.
fn expect_error(from: &str, to: &str, line: Option<usize>, want: &[&str]) {
    assert!(GOOD.contains(from), "fixture text {from:?}");
    let dir = Dir::new();
    let path = dir.write("product.toml", &GOOD.replacen(from, to, 1));
    let r = asmplan(&["sequence", path.to_str().unwrap()], dir.tmp.path());
    assert_eq!(r.code, 1, "{from:?} -> {to:?}: {}", r.stderr);
    assert!(r.stdout.is_empty());
    assert!(!r.stderr.contains("panicked"), "{}", r.stderr);
    let msg = r.stderr.trim();
    assert_eq!(msg.lines().count(), 1, "one error line: {msg}");
    if let Some(line) = line {
        let place = format!("product.toml:{line}:");
        assert!(msg.contains(&place), "{place} in {msg}");
    }
    for w in want {
        assert!(msg.contains(w), "{w:?} in {msg}");
    }
}

#[test]
fn the_good_product_is_good() {
    let dir = Dir::new();
    let path = dir.write("product.toml", GOOD);
    let r = asmplan(
        &["sequence", path.to_str().unwrap(), "--format", "text"],
        dir.tmp.path(),
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stdout.contains("best:      1 3 5"), "{}", r.stdout);
}

#[test]
fn misspelt_key() {
    expect_error(
        "tool = 2\nafter = [3]",
        "tol = 2\nafter = [3]",
        Some(21),
        &["tol"],
    );
}

#[test]
fn unknown_id_in_after() {
    expect_error(
        "after = [3]",
        "after = [17]",
        Some(22),
        &["component 5", "no component 17"],
    );
}

#[test]
fn unknown_id_in_stability() {
    expect_error(
        "to = 3",
        "to = 4",
        Some(26),
        &["stability 1 -> 4", "no component 4"],
    );
}

#[test]
fn duplicate_id() {
    expect_error("id = 5", "id = 3", Some(18), &["duplicate component id 3"]);
}

#[test]
fn invalid_direction() {
    expect_error(
        "direction = \"y+\"",
        "direction = \"up\"",
        Some(20),
        &["\"up\"", "\"x+\", \"x-\", \"y+\", \"y-\", \"z+\", \"z-\""],
    );
}

#[test]
fn invalid_kind() {
    expect_error(
        "name = \"cap\"",
        "name = \"cap\"\nkind = \"glue\"",
        Some(20),
        &["\"glue\"", "fastener"],
    );
    expect_error(
        "kind = \"stable\"",
        "kind = \"solid\"",
        Some(27),
        &["\"solid\"", "conditional"],
    );
}

#[test]
fn base_not_a_component() {
    expect_error(
        "base = 1",
        "base = 9",
        Some(2),
        &["base = 9", "known ids: 1, 3, 5"],
    );
}

#[test]
fn precedence_cycle_is_named() {
    expect_error(
        "tool = 2\nafter = [1]",
        "tool = 2\nafter = [1, 5]",
        None,
        &["cycle 3 -> 5 -> 3"],
    );
}

#[test]
fn weight_out_of_range() {
    expect_error(
        "base = 1\n",
        "base = 1\n[weights]\nstability = 1.5\n",
        Some(4),
        &["weights.stability = 1.5", "[0, 1]"],
    );
}

#[test]
fn empty_product() {
    let dir = Dir::new();
    let path = dir.write("product.toml", "name = \"nothing\"\nbase = 1\n");
    let r = asmplan(&["sequence", path.to_str().unwrap()], dir.tmp.path());
    assert_eq!(r.code, 1);
    assert!(r.stderr.contains("no components"), "{}", r.stderr);
}

#[test]
fn malformed_toml() {
    expect_error("tool = 1", "tool = = 1", Some(8), &["invalid string"]);
}

#[test]
fn bad_name_for_a_clips_symbol() {
    expect_error(
        "name = \"pin\"",
        "name = \"big pin\"",
        Some(12),
        &["big pin", "CLIPS symbol"],
    );
}

#[test]
fn missing_file_is_named() {
    let dir = Dir::new();
    let r = asmplan(&["sequence", "nope.toml"], dir.tmp.path());
    assert_eq!(r.code, 1);
    assert!(r.stderr.contains("nope.toml"), "{}", r.stderr);
}

#[test]
fn large_products_stay_feasible_and_their_json_reads_back() {
    let dir = Dir::new();
    // 150 parts: beyond the exact solver's 128, so optimum is a finite, unproven bound.
    let path = dir.write("p150.toml", &crate::generator::generate(150, 4));
    let r = asmplan(&["sequence", path.to_str().unwrap()], dir.tmp.path());
    assert_eq!(r.code, 0, "{}", r.stderr);
    let doc: Doc = serde_json::from_str(&r.stdout).expect("finite numbers only");
    assert!(doc.best.feasible);
    assert_eq!(doc.best.sequence.len(), 150);
    let o = doc.optimum.unwrap();
    assert!(!o.proven);
    assert!(o.bound >= doc.best.fitness);
    assert!(o.note.unwrap().contains("up to 128"));
}

#[test]
fn time_limit_bounds_every_run_including_the_exact_warm_start() {
    let dir = Dir::new();
    let start = std::time::Instant::now();
    for algo in ["exact", "sga", "sga-paper"] {
        let r = asmplan(
            &[
                "sequence",
                &paper14(),
                "--algorithm",
                algo,
                "--time-limit",
                "0.3",
                "--runs",
                "2",
            ],
            dir.tmp.path(),
        );
        assert_eq!(r.code, 0, "{algo}: {}", r.stderr);
        let doc: Doc = serde_json::from_str(&r.stdout).unwrap();
        assert!(doc.best.feasible, "{algo}");
    }
    assert!(
        start.elapsed().as_secs() < 20,
        "time-limited runs must stop"
    );
}

#[test]
fn plot_writes_png_and_refuses_other_extensions() {
    let dir = Dir::new();
    let png = dir.path("conv.png");
    let r = asmplan(
        &[
            "sequence",
            &paper14(),
            "--plot",
            png.to_str().unwrap(),
            "-o",
            "-",
        ],
        dir.tmp.path(),
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
    let gif = dir.path("conv.gif");
    let r = asmplan(
        &["sequence", &paper14(), "--plot", gif.to_str().unwrap()],
        dir.tmp.path(),
    );
    assert_eq!(r.code, 1);
    assert!(r.stderr.contains(".svg or .png"), "{}", r.stderr);
    assert!(r.stdout.is_empty(), "no document when the plot fails");
    assert!(!gif.exists());
}

/// The canonical search (runs closed, lattice pruning) against the full one, which
/// the unit tests check against brute force and tests/cli/reference.rs against CP-SAT,
/// on generated products too large for brute force.
#[test]
fn canonical_exact_search_equals_the_full_search_on_generated_products() {
    use asmplan::product::parse_product_toml;
    use asmplan::sequence::exact::{solve, ExactConfig};
    use asmplan::sequence::sga::SgaConfig;
    use asmplan::sequence::{run_one, Optimizer, Problem, Unlimited};
    for (n, seed) in [(22usize, 5u64), (26, 6), (28, 7)] {
        let text = crate::generator::generate(n, seed);
        let p = Problem::new(&parse_product_toml(&text).expect("generated products are valid"));
        let warm = run_one(&p, &Optimizer::Sga(SgaConfig::default()), 1, &Unlimited).best;
        let full = solve(
            &p,
            Some(&warm),
            &ExactConfig {
                tie_states: usize::MAX,
                ..ExactConfig::default()
            },
        );
        let canonical = solve(
            &p,
            Some(&warm),
            &ExactConfig {
                tie_states: 0,
                ..ExactConfig::default()
            },
        );
        assert!(full.proven && canonical.proven, "n = {n}");
        assert!(full.ties.is_some() && canonical.ties.is_none());
        assert!(
            (full.fitness - canonical.fitness).abs() < 1e-9,
            "n = {n}: full {} vs canonical {}",
            full.fitness,
            canonical.fitness
        );
        assert!(
            canonical.states * 2 < full.states,
            "n = {n}: canonical {} states, full {}",
            canonical.states,
            full.states
        );
    }
}
