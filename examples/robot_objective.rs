//! Does the paper's objective pay off on the robot? For paper8 and paper14: the
//! FF-optimal sequence (proven by the exact solver) and the distinct ones among 200
//! random precedence-feasible sequences, each planned (taskplan), bound to one fixed bin and jig, and run on the
//! MH5 in the default cell (`robot`). Prints FF against cycle time: their correlation,
//! and the optimum's cycle time against the fastest sequence found; writes the scatter
//! plot to robot-objective.svg (or the folder given).
//!
//! `cargo run --release --example robot_objective [OUT_DIR]`
//!
//! The bin and the jig are the same for every sequence: each component's pieces lie on
//! a grid in the bin at fixed angles, and have fixed places on the jig, so that the
//! cycle times differ by the order alone.

use std::fmt::Write as _;

use rand::SeedableRng;

#[path = "gen/layout.rs"]
mod layout;

use asmplan::bind::bind;
use asmplan::product::parse_product_toml;
use asmplan::robot::cell::Cell;
use asmplan::robot::model::Robot;
use asmplan::robot::motion::plan as on_arm;
use asmplan::rules::engine::Limits;
use asmplan::sequence::exact::{solve, ExactConfig};
use asmplan::sequence::fitness::Problem;
use asmplan::sequence::operators::random_topological;
use asmplan::taskplan::plan as taskplan;

const SAMPLES: usize = 200;

/// Pearson's r, and Spearman's ρ (Pearson's on the ranks, ties averaged).
fn correlations(x: &[f64], y: &[f64]) -> (f64, f64) {
    fn pearson(x: &[f64], y: &[f64]) -> f64 {
        let n = x.len() as f64;
        let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
        let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
        let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
        let syy: f64 = y.iter().map(|b| (b - my).powi(2)).sum();
        sxy / (sxx * syy).sqrt()
    }
    fn ranks(v: &[f64]) -> Vec<f64> {
        let mut idx: Vec<usize> = (0..v.len()).collect();
        idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
        let mut r = vec![0.0; v.len()];
        let mut i = 0;
        while i < idx.len() {
            let mut j = i;
            while j + 1 < idx.len() && v[idx[j + 1]] == v[idx[i]] {
                j += 1;
            }
            for &k in &idx[i..=j] {
                r[k] = (i + j) as f64 / 2.0;
            }
            i = j + 1;
        }
        r
    }
    (pearson(x, y), pearson(&ranks(x), &ranks(y)))
}

struct Outcome {
    name: String,
    points: Vec<(f64, f64)>,
    optimum: (f64, f64),
    pearson: f64,
    spearman: f64,
}

fn study(text: &str, seed: u64) -> Outcome {
    let product = parse_product_toml(text).expect("a built-in product");
    let problem = Problem::new(&product);
    let ids = product.ids();
    let robot = Robot::mh5();
    let cell = Cell::default();
    let (parts, fixture) = layout::bin_and_jig(&product);
    let cycle = |seq: &[usize]| -> f64 {
        let order: Vec<u32> = seq.iter().map(|&i| ids[i]).collect();
        let plan = taskplan(&product, &order, &[], Limits::default()).expect("a plan");
        let program = bind(&plan, &parts, Some(&fixture)).expect("binds");
        let run = on_arm(&robot, &cell, &program).expect("runs on the arm");
        assert!(run.doc.reachable, "{:?}", run.doc.problems);
        run.doc.cycle_time_s
    };
    let best = solve(&problem, None, &ExactConfig::default());
    let optimum_seq = best.sequence.expect("an optimum");
    let optimum = (problem.fitness(&optimum_seq), cycle(&optimum_seq));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    // Distinct sequences only: a product with few feasible orders draws each many times.
    let mut seen = std::collections::BTreeSet::new();
    seen.insert(optimum_seq.clone());
    let mut points = vec![optimum];
    for _ in 0..SAMPLES {
        let seq = random_topological(&problem, &mut rng);
        if seen.insert(seq.clone()) {
            points.push((problem.fitness(&seq), cycle(&seq)));
        }
    }
    let (x, y): (Vec<f64>, Vec<f64>) = points.iter().copied().unzip();
    let (pearson, spearman) = correlations(&x, &y);
    Outcome {
        name: product.name.clone(),
        points,
        optimum,
        pearson,
        spearman,
    }
}

fn scatter_svg(outcomes: &[Outcome]) -> String {
    let (w, h, pad) = (460.0, 340.0, 56.0);
    let mut s = format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{}" height="{}" font-family="DejaVu Sans, Arial, sans-serif" font-size="12">
<rect width="100%" height="100%" fill="white"/>
"#,
        w * outcomes.len() as f64,
        h + 30.0
    );
    for (i, o) in outcomes.iter().enumerate() {
        let ox = w * i as f64;
        let (x0, x1) = o
            .points
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.0), b.max(p.0))
            });
        let (y0, y1) = o
            .points
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.1), b.max(p.1))
            });
        let (x0, x1) = (x0 - 0.02 * (x1 - x0), x1 + 0.02 * (x1 - x0));
        let (y0, y1) = (y0 - 0.05 * (y1 - y0), y1 + 0.05 * (y1 - y0));
        let px = |x: f64| ox + pad + (x - x0) / (x1 - x0) * (w - 1.5 * pad);
        let py = |y: f64| 30.0 + (1.0 - (y - y0) / (y1 - y0)) * (h - pad - 10.0);
        let _ = writeln!(
            s,
            r##"<text x="{:.1}" y="18" text-anchor="middle" font-weight="bold">{} (r = {:.2}, ρ = {:.2})</text>
<rect x="{:.1}" y="30" width="{:.1}" height="{:.1}" fill="none" stroke="#444"/>"##,
            ox + w / 2.0,
            o.name.split(" (").next().unwrap_or(&o.name),
            o.pearson,
            o.spearman,
            ox + pad,
            w - 1.5 * pad,
            h - pad - 10.0
        );
        for k in 0..=4 {
            let xv = x0 + (x1 - x0) * k as f64 / 4.0;
            let yv = y0 + (y1 - y0) * k as f64 / 4.0;
            let _ = writeln!(
                s,
                r##"<text x="{:.1}" y="{:.1}" text-anchor="middle" font-size="10">{xv:.3}</text><text x="{:.1}" y="{:.1}" text-anchor="end" font-size="10">{yv:.0}</text>"##,
                px(xv),
                h - pad + 34.0,
                ox + pad - 4.0,
                py(yv) + 4.0
            );
        }
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">FF (Eq. 8)</text><text transform="translate({:.1},{:.1}) rotate(-90)" text-anchor="middle">cycle time on the MH5 (s)</text>"#,
            ox + pad + (w - 1.5 * pad) / 2.0,
            h + 22.0,
            ox + 16.0,
            30.0 + (h - pad) / 2.0
        );
        for p in &o.points[1..] {
            let _ = writeln!(
                s,
                r##"<circle cx="{:.1}" cy="{:.1}" r="2.5" fill="#1f77b4" fill-opacity="0.6"/>"##,
                px(p.0),
                py(p.1)
            );
        }
        let _ = writeln!(
            s,
            r##"<circle cx="{:.1}" cy="{:.1}" r="6" fill="none" stroke="#d62728" stroke-width="2"/><text x="{:.1}" y="{:.1}" fill="#d62728" text-anchor="end">FF optimum</text>"##,
            px(o.optimum.0),
            py(o.optimum.1),
            px(o.optimum.0) - 9.0,
            py(o.optimum.1) + 4.0
        );
    }
    s.push_str("</svg>\n");
    s
}

fn main() {
    let out = std::env::args()
        .nth(1)
        .map_or_else(|| std::path::PathBuf::from("."), Into::into);
    let products = [
        include_str!("../fixtures/paper8.toml"),
        include_str!("../fixtures/paper14.toml"),
    ];
    let outcomes: Vec<Outcome> = products.iter().map(|t| study(t, 22)).collect();
    println!(
        "{:<12} {:>9} {:>8} {:>8} {:>12} {:>12} {:>12}",
        "product", "sequences", "r", "rho", "optimum (s)", "fastest (s)", "its rank"
    );
    for o in &outcomes {
        let fastest = o.points.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
        let rank = 1 + o.points[1..].iter().filter(|p| p.1 < o.optimum.1).count();
        println!(
            "{:<12} {:>9} {:>8.3} {:>8.3} {:>12.2} {:>12.2} {:>5} of {}",
            o.name.split(' ').next().unwrap_or(""),
            o.points.len(),
            o.pearson,
            o.spearman,
            o.optimum.1,
            fastest,
            rank,
            o.points.len()
        );
    }
    let path = out.join("robot-objective.svg");
    std::fs::write(&path, scatter_svg(&outcomes)).expect("writing the plot");
    println!("wrote {}", path.display());
}
