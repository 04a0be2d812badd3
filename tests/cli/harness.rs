//! A temporary folder, the `asmplan` binary, and what it printed.

use std::path::{Path, PathBuf};
use std::process::Output;

use assert_cmd::Command;

pub struct Dir {
    pub tmp: tempfile::TempDir,
}

impl Dir {
    pub fn new() -> Dir {
        Dir {
            tmp: tempfile::tempdir().expect("a temporary folder"),
        }
    }

    pub fn path(&self, name: &str) -> PathBuf {
        self.tmp.path().join(name)
    }

    pub fn write(&self, name: &str, text: &str) -> PathBuf {
        let p = self.path(name);
        std::fs::write(&p, text).expect("writing a fixture");
        p
    }
}

/// The result of one run of asmplan.
pub struct Run {
    pub code: i32,
    pub stdout: String,
    pub stderr: String,
}

impl From<Output> for Run {
    fn from(o: Output) -> Run {
        Run {
            code: o.status.code().unwrap_or(-1),
            stdout: String::from_utf8_lossy(&o.stdout).into_owned(),
            stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
        }
    }
}

pub fn asmplan(args: &[&str], cwd: &Path) -> Run {
    let mut cmd = Command::cargo_bin("asmplan").expect("the asmplan binary");
    cmd.current_dir(cwd).args(args);
    cmd.output().expect("running asmplan").into()
}

pub fn asmplan_stdin(args: &[&str], cwd: &Path, stdin: &str) -> Run {
    let mut cmd = Command::cargo_bin("asmplan").expect("the asmplan binary");
    cmd.current_dir(cwd)
        .args(args)
        .write_stdin(stdin.to_string());
    cmd.output().expect("running asmplan").into()
}

/// The repository's fixtures folder.
pub fn fixture(name: &str) -> String {
    format!("{}/fixtures/{name}", env!("CARGO_MANIFEST_DIR"))
}

/// Says once per process, on the terminal, that a reference check was skipped and
/// what to install for it. Written straight to the process's stderr: the test
/// harness captures `eprintln!`, which would hide the line from a passing run.
pub fn skipped(message: &str) {
    use std::io::Write;
    static SAID: std::sync::Mutex<Vec<String>> = std::sync::Mutex::new(Vec::new());
    let mut said = SAID
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    if !said.iter().any(|m| m == message) {
        said.push(message.to_string());
        let _ = writeln!(std::io::stderr(), "SKIPPED: {message}");
    }
}

/// Whether python3 can run `import MODULES`, for a reference check described by
/// `what`, installed by `pip install PACKAGE`. A missing module fails the test when
/// ASMPLAN_REQUIRE_REFERENCE is set (as in CI) and is said once otherwise.
pub fn python_has(modules: &str, what: &str, package: &str) -> bool {
    let ok = std::process::Command::new("python3")
        .args(["-c", &format!("import {modules}")])
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        assert!(
            std::env::var_os("ASMPLAN_REQUIRE_REFERENCE").is_none(),
            "ASMPLAN_REQUIRE_REFERENCE is set but python3 cannot import {modules} (pip install {package})"
        );
        skipped(&format!(
            "{what} needs python3 with {modules} (pip install {package})"
        ));
    }
    ok
}

/// Runs the reference script tests/reference/`script` with `input` as JSON on its
/// stdin and returns the JSON it prints.
pub fn python_json(script: &str, input: &serde_json::Value) -> serde_json::Value {
    use std::io::Write;
    let path = format!("{}/tests/reference/{script}", env!("CARGO_MANIFEST_DIR"));
    let mut child = std::process::Command::new("python3")
        .arg(&path)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("running {path}: {e}"));
    let text = serde_json::to_string(input).expect("JSON");
    child
        .stdin
        .take()
        .expect("a stdin")
        .write_all(text.as_bytes())
        .expect("writing to the reference");
    let out = child.wait_with_output().expect("the reference's output");
    assert!(
        out.status.success(),
        "{script}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("the reference prints JSON")
}
