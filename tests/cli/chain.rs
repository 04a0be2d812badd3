//! The stages as one system: shell pipelines through a real shell (each exit code,
//! the exit 3 of a missing part stopping the line), examples/ci-pipeline.sh, the demo's
//! byte-identical outputs, and report.html rendered by headless Chromium.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::bind::cell;
use crate::harness::{asmplan, fixture, Dir, Run};

/// Runs a bash script in `cwd` with the asmplan binary first on PATH.
fn bash(script: &str, cwd: &Path) -> Run {
    let bin = PathBuf::from(env!("CARGO_BIN_EXE_asmplan"));
    let path = format!(
        "{}:{}",
        bin.parent().unwrap().display(),
        std::env::var("PATH").unwrap_or_default()
    );
    Command::new("bash")
        .arg("-c")
        .arg(script)
        .current_dir(cwd)
        .env("PATH", path)
        .env("ASMPLAN", &bin)
        .output()
        .expect("running bash")
        .into()
}

/// The exit codes a script printed on its line `codes ...`.
fn codes(run: &Run) -> Vec<i32> {
    let line = run
        .stdout
        .lines()
        .find_map(|l| l.strip_prefix("codes "))
        .unwrap_or_else(|| panic!("no codes line: {} {}", run.stdout, run.stderr));
    line.split_whitespace()
        .map(|c| c.parse().unwrap())
        .collect()
}

#[test]
fn the_stages_chain_through_a_shell_pipeline() {
    let dir = Dir::new();
    let (_, code) = cell(&dir, Vec::new());
    assert_eq!(code, 0);
    let paper8 = fixture("paper8.toml");
    let jig = fixture("paper8-fixture.json");
    // Product to program in one line; the scene read from stdin too.
    let run = bash(
        &format!(
            "asmplan -q sequence {paper8} --runs 1 | asmplan taskplan - | asmplan bind - parts.json --fixture {jig} > program.json; echo \"codes ${{PIPESTATUS[*]}}\"
             cat scene.png | asmplan locate - --templates templates --max-matches 4 --calibration calib.json > piped.json; echo \"codes2 $?\""
        ),
        dir.tmp.path(),
    );
    assert_eq!(codes(&run), [0, 0, 0], "{}", run.stderr);
    assert!(
        run.stdout.contains("codes2 0"),
        "{} {}",
        run.stdout,
        run.stderr
    );
    // The same program as through files.
    let files = asmplan(
        &["bind", "plan.json", "parts.json", "--fixture", &jig],
        dir.tmp.path(),
    );
    assert_eq!(files.code, 0, "{}", files.stderr);
    let piped = std::fs::read_to_string(dir.path("program.json")).unwrap();
    assert_eq!(piped, files.stdout);
    assert_eq!(
        std::fs::read_to_string(dir.path("piped.json")).unwrap(),
        std::fs::read_to_string(dir.path("parts.json")).unwrap()
    );
    // A reader that stops early ends the demo quietly, with exit 0.
    let run = bash(
        "asmplan demo --no-report --out d | head -n 1; echo \"codes ${PIPESTATUS[*]}\"",
        dir.tmp.path(),
    );
    assert_eq!(codes(&run), [0, 0], "{}", run.stderr);
    assert!(!run.stderr.contains("panicked"), "{}", run.stderr);
}

#[test]
fn a_missing_part_stops_the_pipeline_with_exit_3() {
    let dir = Dir::new();
    // The gear (component 4) is not in the bin.
    let (_, code) = cell(&dir, vec![3]);
    assert_eq!(code, 3);
    let paper8 = fixture("paper8.toml");
    let run = bash(
        &format!(
            "asmplan -q sequence {paper8} --runs 1 | asmplan taskplan - | asmplan bind - parts.json > program.json; echo \"codes ${{PIPESTATUS[*]}}\"
             set -e -o pipefail
             asmplan -q sequence {paper8} --runs 1 | asmplan taskplan - | asmplan bind - parts.json > program.json
             echo 'sent to the robot'"
        ),
        dir.tmp.path(),
    );
    assert_eq!(codes(&run), [0, 0, 3], "{}", run.stderr);
    assert_eq!(run.code, 3, "the script stops at bind: {}", run.stdout);
    assert!(!run.stdout.contains("sent to the robot"), "{}", run.stdout);
    assert!(
        run.stderr.contains("No match found: gear"),
        "{}",
        run.stderr
    );
    assert_eq!(
        std::fs::read_to_string(dir.path("program.json")).unwrap(),
        ""
    );
}

#[test]
fn the_ci_script_plans_every_product_and_stops_at_the_first_error() {
    let dir = Dir::new();
    std::fs::create_dir_all(dir.path("products")).unwrap();
    for name in ["paper8.toml", "paper14.toml"] {
        std::fs::copy(fixture(name), dir.path(&format!("products/{name}"))).unwrap();
    }
    let script = format!("{}/examples/ci-pipeline.sh", env!("CARGO_MANIFEST_DIR"));
    let run = bash(&format!("{script} products out"), dir.tmp.path());
    assert_eq!(run.code, 0, "{} {}", run.stdout, run.stderr);
    for (name, blocks) in [("paper8", 8), ("paper14", 14)] {
        for file in ["seq.json", "plan.json", "plan.txt", "report.html"] {
            assert!(
                dir.path(&format!("out/{name}/{file}")).exists(),
                "{name}/{file}"
            );
        }
        let plan = std::fs::read_to_string(dir.path(&format!("out/{name}/plan.txt"))).unwrap();
        assert_eq!(
            plan.lines().filter(|l| l.starts_with("block ")).count(),
            blocks
        );
    }
    // Byte-identical when run again.
    let first = std::fs::read(dir.path("out/paper14/seq.json")).unwrap();
    let again = bash(&format!("{script} products out2"), dir.tmp.path());
    assert_eq!(again.code, 0, "{}", again.stderr);
    assert_eq!(
        std::fs::read(dir.path("out2/paper14/seq.json")).unwrap(),
        first
    );
    // A product with a precedence cycle: the script fails at its sequence stage.
    let cyclic = std::fs::read_to_string(fixture("paper8.toml"))
        .unwrap()
        .replacen("name = \"base\"\n", "name = \"base\"\nafter = [8]\n", 1);
    std::fs::write(dir.path("products/zz-broken.toml"), cyclic).unwrap();
    let run = bash(&format!("{script} products out3"), dir.tmp.path());
    assert_eq!(run.code, 1, "{} {}", run.stdout, run.stderr);
    assert!(run.stderr.contains("zz-broken.toml"), "{}", run.stderr);
    assert!(run.stderr.contains("cycle"), "{}", run.stderr);
    assert!(
        run.stderr.contains("ci-pipeline: sequence failed"),
        "{}",
        run.stderr
    );
    assert!(!dir.path("out3/zz-broken/seq.json").exists());
}

/// Every file under `root`, by relative path.
fn tree(root: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(root).unwrap().display().to_string();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

#[test]
fn the_demo_writes_the_same_bytes_on_every_run_and_thread_count() {
    let runs: Vec<(Dir, Run)> = ["1", "2", "2"]
        .iter()
        .map(|threads| {
            let dir = Dir::new();
            let run = asmplan(
                &["--threads", threads, "demo", "--out", "out"],
                dir.tmp.path(),
            );
            (dir, run)
        })
        .collect();
    for (_, run) in &runs {
        assert_eq!(run.code, 0, "{}", run.stderr);
    }
    let out = &runs[0].1.stdout;
    for stage in [
        "sequence", "taskplan", "locate", "bind", "inspect", "grasp", "report",
    ] {
        assert!(
            out.lines().any(|l| l.starts_with(stage)),
            "no {stage} summary: {out}"
        );
    }
    assert!(out.contains("stage-ok.png: Continue assembly"), "{out}");
    assert!(
        out.contains("stage-missing.png: Part missing, stop assembly"),
        "{out}"
    );
    assert!(
        out.contains("11 matches of 11 pieces; missing: none"),
        "{out}"
    );
    let trees: Vec<_> = runs.iter().map(|(d, _)| tree(&d.path("out"))).collect();
    for name in [
        "seq.json",
        "plan.json",
        "parts.json",
        "program.json",
        "program.txt",
        "overlay.png",
        "inspect-ok.json",
        "inspect-missing.json",
        "grasp-cuboid.json",
        "report.html",
        "templates/screw.png",
    ] {
        assert!(trees[0].contains_key(name), "{name} missing");
    }
    for t in &trees[1..] {
        assert_eq!(
            t.keys().collect::<Vec<_>>(),
            trees[0].keys().collect::<Vec<_>>()
        );
        for (name, bytes) in t {
            assert!(bytes == &trees[0][name], "{name} differs");
        }
    }
}

/// A copy of report.html that reports, once loaded, how many images it has, which did
/// not load, and every script error or console error.
fn instrumented(report: &str) -> String {
    let probe = r#"<script>
window.__errors = [];
window.addEventListener('error', e => window.__errors.push(e.message || ('failed to load ' + (e.target && e.target.tagName))), true);
const origError = console.error;
console.error = (...a) => { window.__errors.push(a.join(' ')); origError(...a); };
window.addEventListener('load', () => {
  const imgs = Array.from(document.images);
  const broken = imgs.filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.alt);
  const out = document.createElement('pre');
  out.id = 'asmplan-check';
  out.textContent = JSON.stringify({images: imgs.length, broken: broken, errors: window.__errors});
  document.body.appendChild(out);
});
</script>
"#;
    report.replacen("<head>\n", &format!("<head>\n{probe}"), 1)
}

fn chromium() -> Option<&'static str> {
    let found = ["chromium", "chromium-browser", "google-chrome"]
        .into_iter()
        .find(|b| {
            Command::new(b)
                .arg("--version")
                .output()
                .is_ok_and(|o| o.status.success())
        });
    if found.is_none() {
        assert!(
            std::env::var_os("ASMPLAN_REQUIRE_CHROMIUM").is_none(),
            "ASMPLAN_REQUIRE_CHROMIUM is set but no chromium is installed (apt-get install chromium)"
        );
        crate::harness::skipped(
            "the report rendering test needs headless Chromium (apt-get install chromium)",
        );
    }
    found
}

fn headless(browser: &str, args: &[&str]) -> std::process::Output {
    Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-dev-shm-usage",
            "--hide-scrollbars",
            "--virtual-time-budget=20000",
        ])
        .args(args)
        .output()
        .expect("running chromium")
}

#[test]
fn the_report_renders_in_chromium_with_every_image() {
    let Some(browser) = chromium() else { return };
    let dir = Dir::new();
    let run = asmplan(&["-q", "demo", "-o", "out"], dir.tmp.path());
    assert_eq!(run.code, 0, "{}", run.stderr);
    let report = std::fs::read_to_string(dir.path("out/report.html")).unwrap();
    // Self-contained: nothing to fetch.
    for needle in ["src=\"http", "href=\"http", "src=\"file", "<link"] {
        assert!(!report.contains(needle), "{needle}");
    }
    std::fs::write(dir.path("check.html"), instrumented(&report)).unwrap();
    let url = format!("file://{}", dir.path("check.html").display());
    let out = headless(browser, &["--dump-dom", &url]);
    let dom = String::from_utf8_lossy(&out.stdout);
    let json = dom
        .split("<pre id=\"asmplan-check\">")
        .nth(1)
        .and_then(|rest| rest.split("</pre>").next())
        .unwrap_or_else(|| {
            panic!(
                "no check in the DOM ({} bytes): {}",
                dom.len(),
                String::from_utf8_lossy(&out.stderr)
            )
        })
        .replace("&quot;", "\"")
        .replace("&amp;", "&");
    let check: serde_json::Value =
        serde_json::from_str(&json).unwrap_or_else(|e| panic!("{e}: {json}"));
    // Convergence, overlay, the reference and two stages, two plots for each of three
    // grasps, the robot's poses and joints.
    assert_eq!(check["images"], 13, "{check}");
    assert_eq!(check["broken"], serde_json::json!([]), "{check}");
    assert_eq!(check["errors"], serde_json::json!([]), "{check}");
    // A screenshot of the page as a person sees it, beside the report.
    let shot = dir.path("out/report.png");
    let out = headless(
        browser,
        &[
            "--window-size=1200,3000",
            &format!("--screenshot={}", shot.display()),
            &format!("file://{}", dir.path("out/report.html").display()),
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img = image::open(&shot).expect("the screenshot").to_rgb8();
    assert_eq!(img.dimensions(), (1200, 3000));
    // Not a blank page: the overlay's dark bin is in view.
    let dark = img
        .pixels()
        .filter(|p| p.0.iter().all(|&c| c < 140))
        .count();
    assert!(dark > 100_000, "{dark} dark pixels");
}
