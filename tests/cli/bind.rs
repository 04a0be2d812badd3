//! `asmplan bind` on the chain's real outputs: paper8's plan, a generated bin of its
//! parts (four screws) located with the four-point calibration, and the jig fixture.
//! The coordinates are checked against the generator's truth and against the
//! calibration's homography applied here, not against bind's own arithmetic.

use asmplan::vision::scene::{Generated, SceneSpec};
use serde_json::Value;

use crate::harness::{asmplan, fixture, Dir};
use crate::locate::save_scene;

/// paper8's components: (name, pieces), in id order.
pub const PAPER8: [(&str, usize); 8] = [
    ("base", 1),
    ("bearing_block", 1),
    ("shaft", 1),
    ("gear", 1),
    ("pin", 1),
    ("cover", 1),
    ("screw", 4),
    ("knob", 1),
];

/// The cell's files in `dir`: plan.json, calib.json, scene.png and templates/, with
/// the parts in `hidden` left out of the bin; then locate → parts.json (its exit code
/// returned).
pub fn cell(dir: &Dir, hidden: Vec<usize>) -> (Generated, i32) {
    let cwd = dir.tmp.path();
    let run = asmplan(
        &[
            "-q",
            "sequence",
            &fixture("paper8.toml"),
            "--runs",
            "1",
            "-o",
            "seq.json",
        ],
        cwd,
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    let run = asmplan(&["taskplan", "seq.json", "-o", "plan.json"], cwd);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let run = asmplan(
        &["calibrate", &fixture("points.toml"), "-o", "calib.json"],
        cwd,
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    let g = save_scene(
        dir,
        &SceneSpec {
            width: 900,
            height: 700,
            parts: 8,
            sizes: [44, 70],
            absent: 0,
            pieces: PAPER8.iter().map(|p| p.1).collect(),
            names: PAPER8.iter().map(|p| p.0.to_string()).collect(),
            hidden,
            seed: 5,
            ..SceneSpec::default()
        },
    );
    let run = asmplan(
        &[
            "locate",
            "scene.png",
            "--templates",
            "templates",
            "--max-matches",
            "4",
            "--calibration",
            "calib.json",
            "-o",
            "parts.json",
        ],
        cwd,
    );
    (g, run.code)
}

fn json(dir: &Dir, name: &str) -> Value {
    let text = std::fs::read_to_string(dir.path(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The homography of calib.json applied to a pixel: an implementation of its own.
fn to_world(calib: &Value, u: f64, v: f64) -> [f64; 2] {
    let h = |r: usize, c: usize| calib["homography"][r][c].as_f64().unwrap();
    let w = h(2, 0) * u + h(2, 1) * v + h(2, 2);
    [
        (h(0, 0) * u + h(0, 1) * v + h(0, 2)) / w,
        (h(1, 0) * u + h(1, 1) * v + h(1, 2)) / w,
    ]
}

#[test]
fn every_vision_step_gets_the_located_pose_and_the_jig_place() {
    let dir = Dir::new();
    let (g, code) = cell(&dir, Vec::new());
    assert_eq!(code, 0, "every part is in the bin");
    let run = asmplan(
        &[
            "bind",
            "plan.json",
            "parts.json",
            "--fixture",
            &fixture("paper8-fixture.json"),
            "-o",
            "program.json",
        ],
        dir.tmp.path(),
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    let program = json(&dir, "program.json");
    let plan = json(&dir, "plan.json");
    let calib = json(&dir, "calib.json");
    let fix = json(&dir, &fixture("paper8-fixture.json"));
    assert_eq!(program["schema"], "asmplan/program/v1");
    assert_eq!(program["complete"], true);
    let steps = program["steps"].as_array().unwrap();
    assert_eq!(steps.len(), plan["steps"].as_array().unwrap().len());
    let mut located = 0;
    for s in steps {
        let component = s["component"].as_u64().unwrap() as usize;
        let targets = s.get("targets").and_then(Value::as_array);
        match s["action"].as_str().unwrap() {
            "locate" => {
                let (name, pieces) = PAPER8[component - 1];
                let targets = targets.expect("a locate step has targets");
                assert_eq!(targets.len(), pieces, "{name}");
                for t in targets {
                    let (x, y) = (t["x_px"].as_f64().unwrap(), t["y_px"].as_f64().unwrap());
                    // A true piece of this part lies under the located pixel.
                    let err = g
                        .truth
                        .iter()
                        .filter(|tr| tr.name == name)
                        .map(|tr| (tr.x - x).hypot(tr.y - y))
                        .fold(f64::MAX, f64::min);
                    assert!(err < 1.0, "{name}: {err} px from the truth");
                    let w = to_world(&calib, x, y);
                    assert!((w[0] - t["x_mm"].as_f64().unwrap()).abs() < 1e-6, "{t}");
                    assert!((w[1] - t["y_mm"].as_f64().unwrap()).abs() < 1e-6, "{t}");
                    assert!(t["score"].as_f64().unwrap() >= 725.0, "{t}");
                    located += 1;
                }
            }
            "locate_place" => {
                let (name, _) = PAPER8[component - 1];
                let places: Vec<&Value> = fix["places"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .filter(|p| p["part"] == name)
                    .collect();
                let targets = targets.expect("a locate_place step has targets");
                assert_eq!(targets.len(), places.len(), "{name}");
                for (t, p) in targets.iter().zip(places) {
                    assert_eq!(t["source"], "fixture");
                    assert_eq!(t["x_mm"], p["x_mm"]);
                    assert_eq!(t["y_mm"], p["y_mm"]);
                }
            }
            _ => assert!(targets.is_none(), "{s}"),
        }
    }
    assert_eq!(located, 11, "eleven pieces");
    // The text form: numbered instructions, the screw block unrolled for four pieces.
    let run = asmplan(
        &["bind", "plan.json", "parts.json", "--format", "text"],
        dir.tmp.path(),
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(run.stdout.contains("VISION   screw#4 "), "{}", run.stdout);
    assert!(
        run.stdout
            .contains("JIG      jig:knob             (taught point)"),
        "{}",
        run.stdout
    );
}

#[test]
fn a_part_missing_from_the_bin_stops_the_program_at_its_step() {
    let dir = Dir::new();
    // The knob (component 8) is not in the bin.
    let (_, code) = cell(&dir, vec![7]);
    assert_eq!(code, 3, "locate reports the knob missing");
    let cwd = dir.tmp.path();
    let run = asmplan(
        &["bind", "plan.json", "parts.json", "-o", "program.json"],
        cwd,
    );
    assert_eq!(run.code, 3, "{}", run.stderr);
    assert!(
        run.stderr.contains("No match found: knob (block"),
        "{}",
        run.stderr
    );
    assert!(run.stderr.contains("nothing was written"), "{}", run.stderr);
    assert!(!dir.path("program.json").exists());
    let run = asmplan(
        &[
            "bind",
            "plan.json",
            "parts.json",
            "--partial",
            "-o",
            "program.json",
        ],
        cwd,
    );
    assert_eq!(run.code, 3, "{}", run.stderr);
    let program = json(&dir, "program.json");
    let plan = json(&dir, "plan.json");
    assert_eq!(program["complete"], false);
    assert_eq!(program["stopped"]["part"], "knob");
    // Written up to the knob's locate step, the same steps as the plan.
    let at = plan["steps"]
        .as_array()
        .unwrap()
        .iter()
        .position(|s| s["action"] == "locate" && s["component"] == 8)
        .unwrap();
    let steps = program["steps"].as_array().unwrap();
    assert_eq!(steps.len(), at);
    for (p, s) in plan["steps"].as_array().unwrap().iter().zip(steps) {
        assert_eq!((&p["action"], &p["text"]), (&s["action"], &s["text"]));
    }
}

#[test]
fn unusable_inputs_are_clear_errors() {
    let dir = Dir::new();
    let (_, code) = cell(&dir, Vec::new());
    assert_eq!(code, 0);
    let cwd = dir.tmp.path();
    let fails = |args: &[&str], needle: &str| {
        let run = asmplan(args, cwd);
        assert_eq!(run.code, 1, "{args:?}: {}", run.stderr);
        assert!(run.stderr.contains(needle), "{args:?}: {}", run.stderr);
        assert!(!run.stderr.contains("panicked"), "{}", run.stderr);
    };
    fails(
        &["bind", "seq.json", "parts.json"],
        "seq.json: schema is \"asmplan/sequence/v1\", but bind reads \"asmplan/taskplan/v1\" (the output of asmplan taskplan)",
    );
    fails(&["bind", "-", "-"], "can be read from standard input");
    dir.write(
        "broken.json",
        "{\"schema\": \"asmplan/fixture/v1\",\n \"places\": [ {\"part\": 3} ]}",
    );
    fails(
        &[
            "bind",
            "plan.json",
            "parts.json",
            "--fixture",
            "broken.json",
        ],
        "broken.json:2:",
    );
    dir.write(
        "short.json",
        r#"{"schema": "asmplan/fixture/v1", "places": [{"part": "screw", "x_mm": 1, "y_mm": 2}]}"#,
    );
    fails(
        &["bind", "plan.json", "parts.json", "--fixture", "short.json"],
        "gives 0 place(s) for \"base\"",
    );
    // Located without a calibration: no world coordinates to bind.
    let run = asmplan(
        &[
            "locate",
            "scene.png",
            "--templates",
            "templates",
            "--max-matches",
            "4",
            "-o",
            "pixels.json",
        ],
        cwd,
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    fails(
        &["bind", "plan.json", "pixels.json"],
        "has no world coordinates; run locate with --calibration calib.json",
    );
    // Templates not named after the components.
    let parts = std::fs::read_to_string(dir.path("parts.json")).unwrap();
    dir.write("renamed.json", &parts.replace("\"knob\"", "\"part8\""));
    fails(
        &["bind", "plan.json", "renamed.json"],
        "has no part \"knob\" (component 8); name the templates after the product's components (knob.png)",
    );
}
