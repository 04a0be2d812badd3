//! The README's commands, run as a user would run them, so that a stale number or
//! command fails the tests.
//!
//! Every ` ```sh ` block runs, in the order of the README, in one scratch folder laid
//! out like a checkout (`fixtures/`, `src/`, `examples/` linked in, and
//! `target/release/asmplan` the binary under test), so that a block may use the files
//! an earlier one wrote. `asmplan` is on the PATH, and `cargo run --release
//! [--example NAME] -- ARGS` runs the binary or the example already built by
//! `cargo test`. Each command must exit 0, or the code its trailing `# exits N`
//! comment says. When a plain ` ``` ` block follows at once, it is what the block
//! prints (stdout and stderr): each of its lines must appear, in order, among the
//! lines printed; a `...` line stands for lines left out.
//!
//! A block fenced ` ```sh no-test ` is not run: the quickstart (`cargo test` is this
//! very run, and CI runs the demo on its own) and the benches (minutes each).

use std::path::{Path, PathBuf};
use std::process::Command;

use super::harness::skipped;

/// One fenced block: its info string, the README line of its first line, its text.
struct Block {
    info: String,
    line: usize,
    text: String,
}

fn blocks(readme: &str) -> Vec<(Block, Option<Block>)> {
    let mut all: Vec<(Block, usize)> = Vec::new();
    let mut lines = readme.lines().enumerate();
    while let Some((n, line)) = lines.next() {
        let Some(info) = line.strip_prefix("```") else {
            continue;
        };
        let mut text = String::new();
        let mut end = n;
        for (m, l) in lines.by_ref() {
            end = m;
            if l.starts_with("```") {
                break;
            }
            text.push_str(l);
            text.push('\n');
        }
        all.push((
            Block {
                info: info.trim().to_string(),
                line: n + 2,
                text,
            },
            end,
        ));
    }
    let mut out = Vec::new();
    let mut it = all.into_iter().peekable();
    while let Some((block, end)) = it.next() {
        if block.info != "sh" {
            continue;
        }
        // The output block must start on the line after the command block ends.
        let follows = it
            .peek()
            .is_some_and(|(next, _)| next.info.is_empty() && next.line == end + 3);
        let output = if follows {
            it.next().map(|(b, _)| b)
        } else {
            None
        };
        out.push((block, output));
    }
    out
}

/// The block as a script that stops at the first command whose exit code is not the
/// one expected, naming the README line.
fn script(block: &Block) -> String {
    let mut s = String::from("set -o pipefail\n");
    let mut command = String::new();
    let mut first = block.line;
    for (k, line) in block.text.lines().enumerate() {
        if command.is_empty() {
            first = block.line + k;
        }
        if line.ends_with('\\') {
            command.push_str(line);
            command.push('\n');
            continue;
        }
        command.push_str(line);
        if command.trim().is_empty() {
            command.clear();
            continue;
        }
        let expect = command
            .rsplit_once("# exits ")
            .and_then(|(_, code)| {
                code.split_whitespace()
                    .next()?
                    .trim_end_matches(':')
                    .parse()
                    .ok()
            })
            .unwrap_or(0);
        s += &format!(
            "{command}\nrc=$?; if [ $rc -ne {expect} ]; then echo \"README.md:{first}: exit $rc, expected {expect}\" >&2; exit 90; fi\n"
        );
        command.clear();
    }
    s
}

/// The scratch folder: the checkout's inputs linked in, the binary where the README
/// says it is, and `cargo` and `asmplan` on the PATH.
fn workspace(root: &Path) -> PathBuf {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    let exe = Path::new(env!("CARGO_BIN_EXE_asmplan"));
    for name in ["fixtures", "src", "examples", "benches"] {
        std::os::unix::fs::symlink(repo.join(name), root.join(name)).unwrap();
    }
    std::fs::create_dir_all(root.join("target/release")).unwrap();
    std::os::unix::fs::symlink(exe, root.join("target/release/asmplan")).unwrap();
    let bin = root.join(".bin");
    std::fs::create_dir(&bin).unwrap();
    std::os::unix::fs::symlink(exe, bin.join("asmplan")).unwrap();
    let examples = exe.parent().unwrap().join("examples");
    let cargo = format!(
        "#!/usr/bin/env bash\n\
         # cargo run --release [--example NAME] -- ARGS, from what cargo test built.\n\
         [ \"$1 $2\" = \"run --release\" ] || {{ echo \"README harness: cannot run cargo $*\" >&2; exit 97; }}\n\
         shift 2\n\
         if [ \"$1\" = --example ]; then exe={examples}/$2; shift 2; else exe={exe}; fi\n\
         [ \"$1\" = -- ] && shift\n\
         exec \"$exe\" \"$@\"\n",
        examples = examples.display(),
        exe = exe.display()
    );
    std::fs::write(bin.join("cargo"), cargo).unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(bin.join("cargo"), std::fs::Permissions::from_mode(0o755)).unwrap();
    bin
}

/// Where the shown output strays from what was printed, if it does.
fn mismatch(shown: &str, printed: &str) -> Option<String> {
    let printed: Vec<&str> = printed.lines().map(str::trim_end).collect();
    let mut at = 0;
    for want in shown.lines().map(str::trim_end) {
        if want.trim() == "..." || want.is_empty() {
            continue;
        }
        match printed[at..].iter().position(|got| *got == want) {
            Some(k) => at += k + 1,
            None => return Some(want.to_string()),
        }
    }
    None
}

fn on_path(program: &str) -> bool {
    std::env::var_os("PATH")
        .is_some_and(|p| std::env::split_paths(&p).any(|d| d.join(program).is_file()))
}

#[test]
fn readme_commands_print_what_the_readme_shows() {
    let readme =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let bin = workspace(dir.path());
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let blocks = blocks(&readme);
    assert!(blocks.len() >= 10, "found only {} sh blocks", blocks.len());
    let mut failures = Vec::new();
    for (block, shown) in &blocks {
        if block.text.contains("clips ") && !on_path("clips") {
            skipped(&format!(
                "README.md:{} needs CLIPS (apt-get install clips)",
                block.line
            ));
            continue;
        }
        let run = Command::new("bash")
            .arg("-c")
            .arg(script(block))
            .current_dir(dir.path())
            .env("PATH", &path)
            .env_remove("ASMPLAN")
            .output()
            .unwrap();
        let printed = format!(
            "{}{}",
            String::from_utf8_lossy(&run.stdout),
            String::from_utf8_lossy(&run.stderr)
        );
        if !run.status.success() {
            failures.push(format!(
                "README.md:{}: the block failed:\n{printed}",
                block.line
            ));
        } else if let Some(want) = shown.as_ref().and_then(|s| mismatch(&s.text, &printed)) {
            failures.push(format!(
                "README.md:{}: the shown output has\n  {want}\nwhich the commands did not print (in order); they printed:\n{printed}",
                block.line
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

#[test]
fn shown_output_matches_in_order_and_skips_elisions() {
    let printed = "a\nwrote x\nb 1.5\nc\n";
    assert_eq!(mismatch("a\n...\nb 1.5\n", printed), None);
    assert_eq!(mismatch("b 1.5\na\n", printed), Some("a".into()));
    assert_eq!(mismatch("b 1.6\n", printed), Some("b 1.6".into()));
    let block = Block {
        info: "sh".into(),
        line: 10,
        text: "a \\\n  b\nfalse   # exits 1: it fails\n".into(),
    };
    let s = script(&block);
    assert!(s.contains("a \\\n  b\nrc=$?; if [ $rc -ne 0 ]; then echo \"README.md:10:"));
    assert!(s.contains("if [ $rc -ne 1 ]; then echo \"README.md:12:"));
}
