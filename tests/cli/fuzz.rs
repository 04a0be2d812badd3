//! Property tests of every parser: arbitrary bytes, and arbitrary edits of the valid
//! documents (the fixtures, and what the demo writes), fed to the code that reads
//! each kind of input. They must return, an error or a value, within a bounded time:
//! never panic (a panic fails the test), never run away.

use std::path::PathBuf;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use proptest::prelude::*;

use asmplan::cli::io::{parse_doc, Input};

/// The longest one parse may take: the largest inputs here are a few kilobytes.
const BOUND: Duration = Duration::from_secs(5);

fn timed<T>(what: &str, f: impl FnOnce() -> T) -> T {
    let start = Instant::now();
    let out = f();
    assert!(start.elapsed() < BOUND, "{what} took {:?}", start.elapsed());
    out
}

/// The demo's folder, written once: the JSON documents and images to mutate.
fn demo() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("fuzz-demo");
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_asmplan"))
            .args(["demo", "-q", "--no-report", "--out"])
            .arg(&dir)
            .output()
            .expect("running the demo");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        dir
    })
}

fn demo_text(name: &str) -> String {
    std::fs::read_to_string(demo().join(name)).expect("a demo file")
}

fn fixture(name: &str) -> String {
    std::fs::read_to_string(format!("{}/fixtures/{name}", env!("CARGO_MANIFEST_DIR")))
        .expect("a fixture")
}

/// Pieces that break parsers: delimiters, quotes, numbers at their limits, CLIPS
/// syntax, a byte-order mark, control characters.
const TOKENS: &[&str] = &[
    "(",
    ")",
    "\"",
    "\\",
    "[",
    "]",
    "{",
    "}",
    "=",
    ",",
    ":",
    "\n",
    "#",
    ";",
    "nan",
    "inf",
    "-inf",
    "1e308",
    "-1",
    "0",
    "18446744073709551616",
    "?x",
    "$?x",
    "crlf",
    "\u{feff}",
    "\u{0}",
    "(((((((((",
    ")))))))))",
    "\"\"\"",
    "true",
    "null",
    "[[component]]",
    "(deffacts x (a))",
    "(reset)",
    "(run)",
    "(while TRUE)",
    "(batch \"x\")",
    "%999999d",
];

/// An edit: at a fraction of the text, delete up to `len` bytes and insert a token.
fn edits() -> impl Strategy<Value = Vec<(f64, usize, usize)>> {
    prop::collection::vec((0.0..1.0f64, 0..8usize, 0..TOKENS.len()), 1..6)
}

fn mutate(text: &str, edits: &[(f64, usize, usize)]) -> String {
    let mut bytes = text.as_bytes().to_vec();
    for &(at, len, token) in edits {
        let i = ((bytes.len() as f64) * at) as usize;
        let j = (i + len).min(bytes.len());
        bytes.splice(i..j, TOKENS[token].bytes());
    }
    String::from_utf8_lossy(&bytes).into_owned()
}

fn input(text: String) -> Input {
    Input {
        name: "fuzz".into(),
        text,
    }
}

/// Every JSON reader on one text: seq.json, plan.json, parts.json, calib.json,
/// fixture.json, each through the checks its reader applies, and bind on the results.
fn read_every_document(text: &str) {
    use asmplan::bind::{bind, FixtureDoc, FIXTURE_SCHEMA};
    use asmplan::taskplan::{PlanDoc, SCHEMA as PLAN};
    use asmplan::vision::calibrate::{Calibration, SCHEMA as CALIB};
    use asmplan::vision::locate::{PartsDoc, SCHEMA as PARTS};
    let doc = input(text.to_string());
    let _ = asmplan::cli::taskplan::parse_sequence_doc(&doc);
    let plan = parse_doc::<PlanDoc>(&doc, PLAN, "fuzz", "fuzz").ok();
    let parts = parse_doc::<PartsDoc>(&doc, PARTS, "fuzz", "fuzz").ok();
    if let Ok(c) = parse_doc::<Calibration>(&doc, CALIB, "fuzz", "fuzz") {
        if c.check().is_ok() {
            let _ = c.to_world([10.0, 20.0]);
        }
    }
    let fixture = parse_doc::<FixtureDoc>(&doc, FIXTURE_SCHEMA, "fuzz", "fuzz").ok();
    if let Ok(p) =
        parse_doc::<asmplan::bind::ProgramDoc>(&doc, asmplan::bind::SCHEMA, "fuzz", "fuzz")
    {
        let cell = asmplan::robot::cell::Cell::default();
        let _ = asmplan::robot::motion::plan(&asmplan::robot::model::Robot::mh5(), &cell, &p);
    }
    let real_plan: PlanDoc = serde_json::from_str(&demo_text("plan.json")).expect("plan");
    let real_parts: PartsDoc = serde_json::from_str(&demo_text("parts.json")).expect("parts");
    let _ = bind(
        plan.as_ref().unwrap_or(&real_plan),
        parts.as_ref().unwrap_or(&real_parts),
        fixture.as_ref(),
    );
}

/// A CLIPS program run with small limits, on a stack as large as the binary's.
fn run_clips(text: String) {
    std::thread::Builder::new()
        .stack_size(512 << 20)
        .spawn(move || {
            let mut engine =
                asmplan::rules::Engine::new(Box::new(asmplan::rules::BufferIo::default()));
            engine.limits = asmplan::rules::Limits {
                max_firings: Some(10_000),
                max_steps: 100_000,
                max_facts: 10_000,
                ..asmplan::rules::Limits::default()
            };
            let _ = engine.batch(&text);
        })
        .expect("a thread")
        .join()
        .expect("the engine returned");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    #[test]
    fn toml_readers_take_any_bytes(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        let text = String::from_utf8_lossy(&bytes).into_owned();
        timed("product", || { let _ = asmplan::product::parse_product_toml(&text); });
        timed("gripper", || { let _ = asmplan::gripper::config::parse(&text); });
        timed("points", || { let _ = asmplan::vision::calibrate::parse_points(&text); });
    }

    #[test]
    fn product_toml_takes_any_edit(e in edits()) {
        for name in ["paper14.toml", "paper8.toml"] {
            let text = mutate(&fixture(name), &e);
            timed(name, || {
                if let Ok(p) = asmplan::product::parse_product_toml(&text) {
                    let _ = asmplan::taskplan::facts_clp(&p, &p.ids());
                }
            });
        }
    }

    #[test]
    fn finger_and_gripper_toml_take_any_edit(e in edits()) {
        for name in ["finger.toml", "gripper.toml", "gripper-box.toml", "gripper-sphere.toml"] {
            let text = mutate(&fixture(name), &e);
            timed(name, || { let _ = asmplan::gripper::config::parse(&text); });
        }
    }

    #[test]
    fn points_toml_takes_any_edit(e in edits()) {
        let text = mutate(&fixture("points.toml"), &e);
        timed("points", || {
            if let Ok(pairs) = asmplan::vision::calibrate::parse_points(&text) {
                let _ = asmplan::vision::calibrate::fit(&pairs);
            }
        });
    }

    #[test]
    fn cell_toml_takes_any_edit(e in edits()) {
        let text = mutate(&fixture("cell.toml"), &e);
        let program: asmplan::bind::ProgramDoc =
            serde_json::from_str(&demo_text("program.json")).expect("program");
        timed("cell", || {
            if let Ok(cell) = asmplan::robot::cell::parse_cell(&text) {
                let _ = asmplan::robot::motion::plan(&asmplan::robot::model::Robot::mh5(), &cell, &program);
            }
        });
    }

    #[test]
    fn json_readers_take_any_bytes(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        let text = String::from_utf8_lossy(&bytes).into_owned();
        timed("json", || read_every_document(&text));
    }

    #[test]
    fn json_readers_take_any_edit_of_the_demo_documents(e in edits()) {
        for name in ["seq8.json", "plan.json", "parts.json", "calib.json", "fixture.json", "program.json"] {
            let text = mutate(&demo_text(name), &e);
            timed(name, || read_every_document(&text));
        }
    }

    #[test]
    fn clips_takes_any_bytes(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        let text = String::from_utf8_lossy(&bytes).into_owned();
        timed("clips", || run_clips(text));
    }

    #[test]
    fn clips_takes_any_edit_of_the_knowledge_base(e in edits()) {
        let kb = include_str!("../../src/taskplan/taskplan.clp");
        let facts = {
            let p = asmplan::product::parse_product_toml(&fixture("paper8.toml")).expect("paper8");
            asmplan::taskplan::facts_clp(&p, &p.ids())
        };
        let text = mutate(&format!("{kb}\n{facts}\n(reset)\n(run)\n"), &e);
        timed("clips", || run_clips(text));
    }

    #[test]
    fn png_reader_takes_any_bytes(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        timed("png", || { let _ = asmplan::cli::image_io::decode("fuzz", &bytes); });
    }

    #[test]
    fn png_reader_takes_any_edit_of_a_template(
        flips in prop::collection::vec((0.0..1.0f64, any::<u8>()), 1..8),
        cut in 0.0..1.0f64,
    ) {
        let mut bytes = std::fs::read(demo().join("templates/base.png")).expect("a template");
        for (at, b) in flips {
            let i = ((bytes.len() as f64) * at) as usize;
            if let Some(x) = bytes.get_mut(i) {
                *x = b;
            }
        }
        // Half of the cases also cut the file short.
        if cut < 0.5 {
            bytes.truncate(((bytes.len() as f64) * cut * 2.0) as usize);
        }
        timed("png", || { let _ = asmplan::cli::image_io::decode("fuzz", &bytes); });
    }
}
