//! The whole chain: `bind` of paper8's plan to a located bin (the program and its text
//! form), report.html over a demo folder, and `asmplan demo` itself, in-process (the
//! bar: the demo under 10 s in a release build).

use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion};

use asmplan::bind::{bind, text, FixtureDoc};
use asmplan::cli::demo::{run as demo, DemoArgs, FIXTURE8};
use asmplan::taskplan::PlanDoc;
use asmplan::vision::locate::PartsDoc;

fn demo_dir() -> (tempfile::TempDir, PathBuf) {
    let tmp = tempfile::tempdir().expect("a temporary folder");
    let out = tmp.path().join("demo");
    demo(
        &DemoArgs {
            output: out.clone(),
            seed: 7,
            no_report: true,
        },
        true,
    )
    .expect("the demo runs");
    (tmp, out)
}

fn read<T: serde::de::DeserializeOwned>(path: PathBuf) -> T {
    serde_json::from_str(&std::fs::read_to_string(&path).expect("a demo file")).expect("its JSON")
}

fn bench_chain(c: &mut Criterion) {
    let (_tmp, dir) = demo_dir();
    let plan: PlanDoc = read(dir.join("plan.json"));
    let parts: PartsDoc = read(dir.join("parts.json"));
    let fixture: FixtureDoc = serde_json::from_str(FIXTURE8).expect("the fixture");
    c.bench_function("chain/bind paper8", |b| {
        b.iter(|| {
            let p = bind(&plan, &parts, Some(&fixture)).expect("binds");
            text(&p).len()
        })
    });
    c.bench_function("chain/report.html of the demo", |b| {
        b.iter(|| asmplan::cli::report::write(&dir, &dir).expect("the report"))
    });
    let mut group = c.benchmark_group("chain");
    group.sample_size(10);
    group.bench_function("demo", |b| b.iter(demo_dir));
    group.finish();
}

criterion_group!(benches, bench_chain);
criterion_main!(benches);
