//! The conventions every stage shares (docs/cli.md): `-o` and `--format` on every
//! stage, the schemas, completions and the manual page.

use super::harness::{asmplan, fixture, Dir};

#[test]
fn every_stage_has_o_output_file_and_the_global_options_last() {
    for stage in [
        "sequence",
        "taskplan",
        "grasp",
        "calibrate",
        "locate",
        "inspect",
        "bind",
        "rules",
        "report",
    ] {
        let run = asmplan(&[stage, "--help"], std::path::Path::new("."));
        assert_eq!(run.code, 0, "{stage}: {}", run.stderr);
        assert!(
            run.stdout.contains("-o, --output <FILE>"),
            "{stage}: {}",
            run.stdout
        );
        let global = run.stdout.find("Global options:").expect("a heading");
        assert!(
            run.stdout[global..].contains("--threads") && run.stdout[global..].contains("--quiet"),
            "{stage}: {}",
            run.stdout
        );
        if stage != "rules" && stage != "report" {
            assert!(
                run.stdout.contains("[default: json]"),
                "{stage}: JSON is every stage's default\n{}",
                run.stdout
            );
        }
    }
    let demo = asmplan(&["demo", "--help"], std::path::Path::new("."));
    assert!(
        demo.stdout.contains("-o, --output <DIR>"),
        "{}",
        demo.stdout
    );
}

#[test]
fn schema_prints_the_checked_in_schema_and_names_the_documents() {
    let dir = Dir::new();
    let run = asmplan(&["schema", "program"], dir.tmp.path());
    assert_eq!(run.code, 0, "{}", run.stderr);
    let on_disk = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/schema/program.schema.json"),
    )
    .unwrap();
    assert_eq!(run.stdout, on_disk);
    let run = asmplan(&["schema", "progam"], dir.tmp.path());
    assert_eq!(run.code, 1);
    assert!(
        run.stderr.contains("did you mean \"program\"?"),
        "{}",
        run.stderr
    );
    // `list` names every document.
    let list = asmplan(&["schema", "list"], dir.tmp.path());
    assert!(list.stdout.lines().count() >= 13, "{}", list.stdout);
}

#[test]
fn completions_and_the_manual_page_come_from_the_definition() {
    let dir = Dir::new();
    let bash = asmplan(&["completions", "bash"], dir.tmp.path());
    assert_eq!(bash.code, 0, "{}", bash.stderr);
    assert!(bash.stdout.contains("_asmplan()") && bash.stdout.contains("--time-limit"));
    let man = asmplan(&["man"], dir.tmp.path());
    assert_eq!(man.code, 0, "{}", man.stderr);
    assert!(
        man.stdout.starts_with(".ie") || man.stdout.contains(".TH asmplan"),
        "{}",
        &man.stdout[..200]
    );
    let bad = asmplan(&["completions", "cmd"], dir.tmp.path());
    assert_eq!(bad.code, 2);
}

#[test]
fn rules_writes_its_output_whole_or_not_at_all() {
    let dir = Dir::new();
    dir.write("ok.clp", "(printout t \"hello\" crlf)\n");
    let run = asmplan(&["rules", "ok.clp", "-o", "out.txt"], dir.tmp.path());
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert_eq!(run.stdout, "");
    assert_eq!(
        std::fs::read_to_string(dir.path("out.txt")).unwrap(),
        "hello\n"
    );
    // A program that fails after printing leaves the old file as it was, and no
    // temporary file beside it.
    dir.write(
        "bad.clp",
        "(printout t \"partial\" crlf)\n(no-such-function)\n",
    );
    let run = asmplan(
        &["rules", "--strict", "bad.clp", "-o", "out.txt"],
        dir.tmp.path(),
    );
    assert_eq!(run.code, 1, "{}", run.stderr);
    assert_eq!(
        std::fs::read_to_string(dir.path("out.txt")).unwrap(),
        "hello\n"
    );
    let names: Vec<_> = std::fs::read_dir(dir.tmp.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert!(!names.iter().any(|n| n.ends_with(".tmp")), "{names:?}");
}

#[test]
fn inspect_writes_json_by_default_and_says_the_verdict() {
    let dir = Dir::new();
    let png = dir.path("a.png");
    let mut img = image::GrayImage::new(64, 64);
    for (x, y, p) in img.enumerate_pixels_mut() {
        p.0 = [((x * 7 + y * 13) % 256) as u8];
    }
    img.save(&png).unwrap();
    let args = [
        "inspect",
        "a.png",
        "--reference",
        "a.png",
        "--search",
        "2",
        "--tile",
        "16",
    ];
    let run = asmplan(&args, dir.tmp.path());
    assert_eq!(run.code, 0, "{}", run.stderr);
    let doc: serde_json::Value = serde_json::from_str(&run.stdout).unwrap();
    assert_eq!(doc["schema"], "asmplan/inspect/v1");
    assert!(
        run.stderr.starts_with("Continue assembly"),
        "{}",
        run.stderr
    );
    let quiet = asmplan(&[&["-q"][..], &args].concat(), dir.tmp.path());
    assert_eq!(quiet.stderr, "");
}

fn have_jsonschema() -> bool {
    crate::harness::python_has("jsonschema", "the JSON Schema validation", "jsonschema")
}

/// Python's `jsonschema`, independent of the Rust that wrote both, validates what the
/// demo writes and the fixtures against docs/schema/, and refuses a document checked
/// against the wrong schema.
#[test]
fn the_demos_documents_and_the_fixtures_validate_against_the_schemas() {
    if !have_jsonschema() {
        return;
    }
    let dir = Dir::new();
    let run = asmplan(
        &["-q", "demo", "--no-report", "--out", "out"],
        dir.tmp.path(),
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    let repo = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = dir.path("out");
    let mut pairs: Vec<String> = [
        ("sequence", "seq.json"),
        ("sequence", "seq-ga-paper.json"),
        ("sequence", "seq8.json"),
        ("taskplan", "plan.json"),
        ("calibrate", "calib.json"),
        ("locate", "parts.json"),
        ("scene-truth", "scene-truth.json"),
        ("inspect", "inspect-ok.json"),
        ("inspect", "inspect-missing.json"),
        ("fixture", "fixture.json"),
        ("program", "program.json"),
        ("grasp", "grasp-finger.json"),
        ("grasp", "grasp-cylinder.json"),
        ("grasp", "grasp-cuboid.json"),
    ]
    .iter()
    .map(|(schema, file)| format!("{schema}={}", out.join(file).display()))
    .collect();
    for (schema, file) in [
        ("product", "paper14.toml"),
        ("product", "paper8.toml"),
        ("points", "points.toml"),
        ("gripper", "finger.toml"),
        ("gripper", "gripper.toml"),
        ("gripper", "gripper-box.toml"),
    ] {
        pairs.push(format!("{schema}={}", fixture(file)));
    }
    let validate = |pairs: &[String]| {
        std::process::Command::new("python3")
            .arg(repo.join("tests/reference/validate.py"))
            .arg(repo.join("docs/schema"))
            .args(pairs)
            .output()
            .unwrap()
    };
    let run = validate(&pairs);
    let said = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{said}{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(
        said.contains(&format!("{0} of {0} documents valid", pairs.len())),
        "{said}"
    );
    let wrong = validate(&[format!("program={}", out.join("seq.json").display())]);
    assert!(!wrong.status.success(), "seq.json passed as a program");
}
