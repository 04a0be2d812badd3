//! The robot stage: the closed-form inverse kinematics of the MH5 (all branches of one
//! pose), and `robot` on the demo's program and on paper14's optimal one (every visit
//! planned, every linear move checked along its path, timed), in-process.

#[path = "../examples/gen/layout.rs"]
mod layout;

use criterion::{criterion_group, criterion_main, Criterion};
use rand::{Rng, SeedableRng};

use asmplan::bind::{bind, ProgramDoc};
use asmplan::cli::demo::{run as demo, DemoArgs};
use asmplan::product::parse_product_toml;
use asmplan::robot::cell::Cell;
use asmplan::robot::ik::Geometry;
use asmplan::robot::model::Robot;
use asmplan::robot::motion::plan;
use asmplan::rules::engine::Limits;
use asmplan::sequence::exact::{solve, ExactConfig};
use asmplan::sequence::fitness::Problem;
use asmplan::taskplan::plan as taskplan;

fn bench_robot(c: &mut Criterion) {
    let robot = Robot::mh5();
    let geometry = Geometry::of(&robot).expect("the MH5 has the closed form's shape");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let poses: Vec<_> = (0..1000)
        .map(|_| {
            let q: [f64; 6] = std::array::from_fn(|k| {
                let j = &robot.joints[k];
                rng.gen_range(j.lower..j.upper)
            });
            (robot.flange(&q), q)
        })
        .collect();
    c.bench_function("robot/ik 1000 poses, all branches", |b| {
        b.iter(|| {
            poses
                .iter()
                .map(|(p, q)| geometry.solve(&robot, p, q).map_or(0, |s| s.len()))
                .sum::<usize>()
        })
    });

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
    let program: ProgramDoc = serde_json::from_str(
        &std::fs::read_to_string(out.join("program.json")).expect("program.json"),
    )
    .expect("its JSON");
    let cell = Cell::default();
    c.bench_function("robot/the demo's program (paper8)", |b| {
        b.iter(|| {
            plan(&robot, &cell, &program)
                .expect("plans")
                .doc
                .cycle_time_s
        })
    });

    // paper14's FF-optimal sequence, planned and bound to the shared bin and jig.
    let product = parse_product_toml(include_str!("../fixtures/paper14.toml")).expect("paper14");
    let problem = Problem::new(&product);
    let best = solve(&problem, None, &ExactConfig::default());
    let ids = product.ids();
    let order: Vec<u32> = best
        .sequence
        .expect("an optimum")
        .iter()
        .map(|&i| ids[i])
        .collect();
    let plan14 = taskplan(&product, &order, &[], Limits::default()).expect("a plan");
    let (parts, fixture) = layout::bin_and_jig(&product);
    let program14 = bind(&plan14, &parts, Some(&fixture)).expect("binds");
    c.bench_function("robot/paper14's optimal program", |b| {
        b.iter(|| {
            plan(&robot, &cell, &program14)
                .expect("plans")
                .doc
                .cycle_time_s
        })
    });
}

criterion_group!(benches, bench_robot);
criterion_main!(benches);
