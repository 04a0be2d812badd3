//! Benches of `asmplan sequence`: one run of asmplan's SGA on paper14 against the
//! paper's SGA and GA in the same run (the bar: a default run under 5 ms), the
//! exact solver on paper14 and on generated 30- and 50-part products (the bar: 50 parts
//! proven under 20 s), and a fitness evaluation.
//!
//! `cargo bench --bench sequence`; ids name the parameters actually passed.

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion};

use asmplan::product::parse_product_toml;
use asmplan::sequence::exact::{self, ExactConfig};
use asmplan::sequence::ga::PaperConfig;
use asmplan::sequence::sga::SgaConfig;
use asmplan::sequence::{run_one, Optimizer, Problem, Unlimited};

#[path = "../examples/gen/generator.rs"]
mod generator;

fn paper14() -> Problem {
    let text = include_str!("../fixtures/paper14.toml");
    Problem::new(&parse_product_toml(text).expect("the fixture is valid"))
}

fn optimizers(c: &mut Criterion) {
    let p = paper14();
    let mut group = c.benchmark_group("paper14_one_run");
    let algos = [
        Optimizer::Sga(SgaConfig::default()),
        Optimizer::Paper(PaperConfig::default()),
        Optimizer::Paper(PaperConfig {
            sexual: false,
            ..PaperConfig::default()
        }),
    ];
    for opt in algos {
        let mut seed = 0u64;
        group.bench_function(BenchmarkId::from_parameter(opt.name()), |b| {
            b.iter(|| {
                seed += 1;
                black_box(run_one(&p, &opt, seed, &Unlimited).evaluation.fitness)
            })
        });
    }
    group.finish();
}

fn exact_solver(c: &mut Criterion) {
    let mut group = c.benchmark_group("exact");
    group.sample_size(10);
    let p = paper14();
    group.bench_function("paper14", |b| {
        b.iter(|| black_box(exact::solve(&p, None, &ExactConfig::default()).fitness))
    });
    // The 50-part product is the hardest of seeds 1-15 but one (benches/exact-scale.sh).
    for (n, seed) in [(30usize, 2u64), (30, 3), (50, 1)] {
        let text = generator::generate(n, seed);
        let p = Problem::new(&parse_product_toml(&text).expect("generated products are valid"));
        let warm = run_one(&p, &Optimizer::Sga(SgaConfig::default()), 1, &Unlimited).best;
        group.bench_function(
            BenchmarkId::new("generated", format!("n{n}_seed{seed}")),
            |b| {
                b.iter(|| black_box(exact::solve(&p, Some(&warm), &ExactConfig::default()).fitness))
            },
        );
    }
    group.finish();
}

fn fitness(c: &mut Criterion) {
    let p = paper14();
    let seq: Vec<usize> = (0..p.n).collect();
    c.bench_function("fitness/paper14_evaluate", |b| {
        b.iter(|| black_box(p.evaluate(black_box(&seq)).fitness))
    });
}

criterion_group!(benches, optimizers, exact_solver, fitness);
criterion_main!(benches);
