//! The exact solver against an independent one: OR-Tools CP-SAT on the same model
//! (tests/reference/cpsat.py), on seeded generated products. Where python3 with
//! `ortools` is missing the test says so loudly and skips; with
//! ASMPLAN_REQUIRE_REFERENCE=1 (set by .ci/run) a missing reference is a failure.

use std::process::Command;

use crate::harness::{asmplan, Dir};

fn have_ortools() -> bool {
    crate::harness::python_has(
        "ortools.sat.python.cp_model",
        "the CP-SAT comparison",
        "ortools",
    )
}

#[test]
fn exact_optimum_equals_cp_sat_on_generated_products() {
    if !have_ortools() {
        return;
    }
    let script = format!("{}/tests/reference/cpsat.py", env!("CARGO_MANIFEST_DIR"));
    let dir = Dir::new();
    for (n, seed) in [(18usize, 11u64), (22, 12), (26, 13)] {
        let path = dir.write(&format!("p{n}.toml"), &crate::generator::generate(n, seed));
        let path = path.to_str().unwrap();
        let r = asmplan(&["sequence", path, "--algorithm", "exact"], dir.tmp.path());
        assert_eq!(r.code, 0, "{}", r.stderr);
        let doc: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
        assert_eq!(doc["optimum"]["proven"], true, "n = {n}");
        let ours = doc["optimum"]["fitness"].as_f64().unwrap();
        let out = Command::new("python3")
            .args([&script, path, "--time", "120"])
            .output()
            .expect("running the CP-SAT reference");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let cp: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(
            cp["status"], "OPTIMAL",
            "CP-SAT did not prove n = {n} in time"
        );
        let theirs = cp["best"].as_f64().unwrap();
        assert!(
            (ours - theirs).abs() < 1e-9,
            "n = {n}: asmplan {ours} vs CP-SAT {theirs}"
        );
    }
}
