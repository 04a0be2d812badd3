//! The finger simulator: RK4 steps per second for one finger with contact (the bar:
//! 5e6 per core, 30× MuJoCo's 1.7e5), measured on the whole simulation of a 2 s grasp
//! (2000 steps, samples and events recorded), and a 1000-point sweep of 2 s grasps on
//! all cores (the bar: under 1 s on 2 cores). Then the grasp-quality analysis of a
//! three-finger spatial grasp (six contacts, 48 primitive wrenches): ε from the
//! wrenches' convex hull, and the six disturbance limits, each a linear program. A
//! 1000-point sweep of hand grasps runs this once per point, so it must stay well
//! under a millisecond. Last, the 3D hand's steps per second: a whole grasp of the
//! built-in cylinder and box examples (three fingers, capsule contacts with friction,
//! link–link checks, the verdict at the end), run for the whole duration and until
//! the hand comes to rest, and a 100-point sweep of the cylinder (the bar: 1 s on 2
//! cores, for 1000 points in 10 s).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

use asmplan::gripper::config::{parse, Input, Setup};
use asmplan::gripper::hand3d::SpatialHand;
use asmplan::gripper::hand_config::parse_gripper;
use asmplan::gripper::quality::{epsilon, max_disturbance, spatial_wrenches, Contact};
use asmplan::gripper::sim::simulate;
use asmplan::gripper::sweep::{sweep, Axis};

fn fixture() -> Setup {
    match parse(include_str!("../fixtures/finger.toml")) {
        Ok(Input::Finger(s)) => *s,
        other => panic!("fixtures/finger.toml: {other:?}"),
    }
}

fn bench_steps(c: &mut Criterion) {
    let mut group = c.benchmark_group("grasp/steps");
    let contact = fixture();
    let mut free = fixture();
    free.object = None;
    group.throughput(Throughput::Elements(contact.sim.steps));
    for (name, s) in [("contact", &contact), ("free", &free)] {
        group.bench_with_input(BenchmarkId::new(name, s.sim.steps), s, |b, s| {
            b.iter(|| simulate(s))
        });
    }
    group.finish();
}

/// 1000 valid points (40 gains × 25 pretensions), each a full 2 s grasp with samples,
/// on one thread and on two: the bar is the two-thread time, the one-thread time is
/// the baseline that shows what the cores add.
fn bench_sweep(c: &mut Criterion) {
    let base: toml::Table = include_str!("../fixtures/finger.toml")
        .parse()
        .expect("finger.toml");
    let axes = [
        Axis::parse("control.kp=5:15:40").expect("an axis"),
        Axis::parse("finger.pretension=15:30:25").expect("an axis"),
    ];
    let mut group = c.benchmark_group("grasp/sweep-1000");
    group.sample_size(10);
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a pool");
        group.bench_with_input(BenchmarkId::new("threads", threads), &threads, |b, _| {
            b.iter(|| {
                let doc = pool
                    .install(|| sweep(&base, &axes))
                    .expect("the sweep runs");
                assert_eq!((doc.points.len(), doc.invalid), (1000, 0));
                doc.holding
            })
        });
    }
    group.finish();
}

/// Two contacts (middle and distal link) per finger on a 30 mm cylinder along z:
/// the thumb at 0°, the two fingers at ±120°, at different heights.
fn bench_quality(c: &mut Criterion) {
    let contacts: Vec<Contact<3>> = [(0.0_f64, 0.0), (120.0, 0.012), (-120.0, -0.012)]
        .iter()
        .flat_map(|&(angle, z)| {
            [(-15.0, 4.0), (15.0, 2.5)].map(|(offset, force)| {
                let t = (angle + offset).to_radians();
                Contact {
                    point: [0.015 * t.cos(), 0.015 * t.sin(), z],
                    normal: [-t.cos(), -t.sin(), 0.0],
                    mu: 0.5,
                    max_normal_force: force,
                }
            })
        })
        .collect();
    let w = spatial_wrenches(&contacts, [0.0; 3], 0.015);
    let mut group = c.benchmark_group("grasp/quality");
    group.bench_function("epsilon-48-wrenches", |b| {
        b.iter(|| epsilon(&w).expect("a hull"))
    });
    let load = [0.0, 0.0, -0.2 * 9.81, 0.0, 0.0, 0.0];
    group.bench_function("disturbance-6-axes", |b| {
        b.iter(|| {
            (0..6)
                .map(|k| {
                    let mut d = [0.0; 6];
                    d[k / 2] = if k % 2 == 0 { 1.0 } else { -1.0 };
                    max_disturbance(&w, load, d).expect("an LP")
                })
                .collect::<Vec<_>>()
        })
    });
    group.finish();
}

fn bench_hand3d(c: &mut Criterion) {
    let mut group = c.benchmark_group("grasp/hand3d");
    group.sample_size(10);
    for (name, text) in [
        ("cylinder", include_str!("../fixtures/gripper.toml")),
        ("box", include_str!("../fixtures/gripper-box.toml")),
    ] {
        let hand = parse_gripper(text).expect("a gripper").hand;
        let full = SpatialHand {
            stop_at_rest: false,
            ..hand.clone()
        };
        group.throughput(Throughput::Elements(hand.steps));
        group.bench_function(BenchmarkId::new(name, "full"), |b| {
            b.iter(|| full.grasp().expect("a grasp"))
        });
        group.bench_function(BenchmarkId::new(name, "until-rest"), |b| {
            b.iter(|| hand.grasp().expect("a grasp"))
        });
    }
    group.finish();
}

/// 100 points of the cylinder grasp (10 distances from the palm × 10 radii), each
/// simulated until the hand comes to rest and judged, on two threads: the bar is
/// 1 s, for a 1000-point sweep in 10 s.
fn bench_hand_sweep(c: &mut Criterion) {
    let base: toml::Table = include_str!("../fixtures/gripper.toml")
        .parse()
        .expect("gripper.toml");
    let axes = [
        Axis::parse("object.center[2]=0.09:0.11:10").expect("an axis"),
        Axis::parse("object.radius=0.015:0.025:10").expect("an axis"),
    ];
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("a pool");
    let mut group = c.benchmark_group("grasp/hand-sweep-100");
    group.sample_size(10);
    group.bench_function(BenchmarkId::new("threads", 2), |b| {
        b.iter(|| {
            let doc = pool
                .install(|| sweep(&base, &axes))
                .expect("the sweep runs");
            assert_eq!(doc.points.len(), 100);
            doc.holding
        })
    });
    group.finish();
}

criterion_group!(
    benches,
    bench_steps,
    bench_sweep,
    bench_quality,
    bench_hand3d,
    bench_hand_sweep
);
criterion_main!(benches);
