//! The rule engine on the task-plan workload (benches/workload.rs) and on
//! the embedded knowledge base for paper14.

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

criterion_group!(benches, bench_workload, bench_taskplan);
criterion_main!(benches);
