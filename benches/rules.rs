//! The rule engine on the task-plan workload (benches/workload.rs), on
//! the embedded knowledge base for paper14, and on Debian's CLIPS example
//! programs when `clips-common` is installed (benches/compare-clips.sh
//! times the same programs as whole processes against CLIPS itself).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};

use asmplan::product::parse_product_toml;
use asmplan::rules::{BufferIo, Engine, Limits};

#[path = "workload.rs"]
mod workload;

fn bench_workload(c: &mut Criterion) {
    let mut group = c.benchmark_group("rules/workload");
    group.sample_size(10);
    for n in [100, 1000] {
        let program = workload::workload(n);
        group.bench_with_input(BenchmarkId::from_parameter(n), &program, |b, program| {
            b.iter(|| {
                let mut engine = Engine::new(Box::new(BufferIo::default()));
                engine.batch(program).expect("the workload runs");
                engine.firings()
            })
        });
    }
    group.finish();
}

fn bench_taskplan(c: &mut Criterion) {
    let product = parse_product_toml(include_str!("../fixtures/paper14.toml")).expect("paper14");
    let sequence: Vec<u32> = (1..=14).collect();
    c.bench_function("taskplan/paper14", |b| {
        b.iter(|| {
            asmplan::taskplan::plan(&product, &sequence, &[], Limits::default()).expect("a plan")
        })
    });
}

const EXAMPLES: &str = "/usr/share/doc/clips-common/examples";

/// An example file's text (Debian gzips most of them).
fn example(path: &str) -> Option<String> {
    let plain = format!("{EXAMPLES}/{path}");
    if let Ok(text) = std::fs::read_to_string(&plain) {
        return Some(text);
    }
    let out = std::process::Command::new("gzip")
        .args(["-dc", &format!("{plain}.gz")])
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).into_owned())
}

/// Scripted answers (as in tests/cli/clips.rs and benches/compare-clips.sh).
const USEDCAR: &str = "1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n1\n";
const NEMATODE: &str = "yes\nyes\npresent\nyes\nyes\nyes\nyes\nyes\nyes\nyes\nyes\nyes\nyes\n";
const RX7: &str = "1\nno\nno\nno\nno\nno\nno\nno\nno\nno\nno\nno\nno\n7\n";

/// Every program of the README's compatibility table, in process, with the
/// scripted answers the CLIPS comparison uses (benches/compare-clips.sh times
/// the same programs as whole processes next to CLIPS).
fn bench_examples(c: &mut Criterion) {
    let sudoku = |puzzle: &str| {
        let files = [
            "sudoku/sudoku.clp".to_string(),
            "sudoku/solve.clp".to_string(),
            "sudoku/output-simple.clp".to_string(),
            format!("sudoku/puzzles/{puzzle}.clp"),
        ];
        (format!("sudoku-{puzzle}"), files.to_vec(), "")
    };
    let one = |name: &str, answers: &'static str| {
        (name.to_string(), vec![format!("{name}.clp")], answers)
    };
    let programs = [
        one("zebra", ""),
        one("wordgame", ""),
        one("mab", ""),
        one("auto", "no\nyes\nno\nyes\nno\nno\nno\nyes\n"),
        one("stove", "1\ny\nn\ny\nn\ny\nn\ny\nn\ny\nn\n"),
        one("dilemma1", ""),
        one("cam", ""),
        one("wine", "medium\nred\nfull\nstrong\nyes\nspicy\nmeat\n"),
        one("animal", "yes\nyes\nno\nyes\nno\n"),
        one("usedcar", USEDCAR),
        one(
            "ttt",
            "1\n1\n2\n2\n3\n1\n1\n3\n2\n1\n3\n3\n1\n2\n2\n3\nno\n",
        ),
        one("nematode", NEMATODE),
        one("rx7", RX7),
        sudoku("grid3x3-p1"),
        sudoku("grid3x3-p18"),
        sudoku("grid4x4-p17"),
    ];
    let mut group = c.benchmark_group("rules/clips-examples");
    group.sample_size(10);
    for (name, files, answers) in programs {
        let Some(texts) = files.iter().map(|f| example(f)).collect::<Option<Vec<_>>>() else {
            eprintln!("rules/clips-examples/{name}: SKIPPED, {EXAMPLES} (clips-common) is missing");
            continue;
        };
        let batch: String = files
            .iter()
            .map(|f| format!("(load \"{f}\")\n"))
            .chain(["(reset)\n(run)\n".to_string()])
            .collect();
        group.bench_function(&name, |b| {
            b.iter(|| {
                let io = BufferIo {
                    files: files.iter().cloned().zip(texts.iter().cloned()).collect(),
                    input: answers.lines().map(str::to_string).collect(),
                    ..BufferIo::default()
                };
                let mut engine = Engine::new(Box::new(io));
                engine.batch(&batch).expect("the example runs");
                engine.firings()
            })
        });
    }
    group.finish();
}

/// 20,000 calls of a generic with four methods (types and a query), and the
/// same choice made by a deffunction's `if`s, in one run: what dispatch costs.
fn bench_generics(c: &mut Criterion) {
    let methods = "(defmethod kind ((?x INTEGER (> ?x 100))) big)\n\
                   (defmethod kind ((?x INTEGER)) small)\n\
                   (defmethod kind ((?x FLOAT)) real)\n\
                   (defmethod kind ((?x LEXEME)) word)\n";
    let function = "(deffunction kind (?x) (if (and (integerp ?x) (> ?x 100)) then big \
                    else (if (integerp ?x) then small else (if (floatp ?x) then real else word))))\n";
    let calls = "(loop-for-count (?i 1 5000) (kind ?i) (kind (* 1.0 ?i)) (kind a) (kind 7))\n";
    let mut group = c.benchmark_group("rules/generics");
    group.sample_size(10);
    for (name, defs) in [
        ("generic-20000-calls", methods),
        ("deffunction-20000-calls", function),
    ] {
        let program = format!("{defs}{calls}");
        group.bench_function(name, |b| {
            b.iter(|| {
                let mut engine = Engine::new(Box::new(BufferIo::default()));
                engine.batch(&program).expect("the calls run");
            })
        });
    }
    group.finish();
}

criterion_group!(
    benches,
    bench_workload,
    bench_taskplan,
    bench_examples,
    bench_generics
);
criterion_main!(benches);
