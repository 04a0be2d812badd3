//! The hostile corpus: tests/hostile/cases.json, written by tests/hostile/generate.py.
//! Each case runs `asmplan` once in a scratch folder of its own, beside a folder
//! "outside" that holds a victim file the case may point links at. For each case the
//! test checks:
//! - the exit code, and that stderr matches the case's pattern and shows no panic;
//! - that the run ends within its time (20 s unless the case says less) and stays
//!   under 1 GB of resident memory (the child's own rusage, from wait4);
//! - that nothing outside the scratch folder changed, that /dev/null is still a
//!   device, that the files the case marks `keep` are unchanged after a failing run,
//!   and that no temporary file is left behind.

use std::collections::BTreeMap;
use std::io::{Read, Write};
use std::os::unix::fs::{FileTypeExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde::Deserialize;

/// 1 GB, in the KB that ru_maxrss counts.
const MAX_RSS_KB: i64 = 1 << 20;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Case {
    name: String,
    args: Vec<String>,
    /// asmplan runs that make the case's inputs first (each must exit 0).
    #[serde(default)]
    setup: Vec<Vec<String>>,
    #[serde(default)]
    files: Vec<FileSpec>,
    #[serde(default)]
    stdin: Option<String>,
    /// Where stdout goes instead of a pipe (e.g. /dev/full).
    #[serde(default)]
    stdout: Option<String>,
    exit: i32,
    /// A regular expression stderr must match.
    #[serde(default)]
    stderr: String,
    /// A regular expression stderr must not match (what must never be echoed).
    #[serde(default)]
    stderr_not: Option<String>,
    /// Files (in the scratch folder) made before the run, that a failing run must
    /// leave as they were.
    #[serde(default)]
    keep: Vec<String>,
    /// Files a successful run must have written.
    #[serde(default)]
    creates: Vec<String>,
    #[serde(default = "twenty")]
    seconds: f64,
}

fn twenty() -> f64 {
    20.0
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileSpec {
    path: String,
    /// The file's text (placeholders filled in), repeated `repeat` times.
    #[serde(default)]
    text: Option<String>,
    #[serde(default)]
    repeat: Option<usize>,
    /// A file of the repository, copied.
    #[serde(default)]
    copy: Option<String>,
    #[serde(default)]
    fifo: bool,
    #[serde(default)]
    dir: bool,
    /// A symbolic link to this target.
    #[serde(default)]
    link: Option<String>,
    /// A sparse file of this many bytes.
    #[serde(default)]
    sparse: Option<u64>,
    /// A generated product of [n, seed].
    #[serde(default)]
    product: Option<[u64; 2]>,
    /// A textured RGB PNG of [width, height]: a regular pattern, or with `seed` a
    /// pseudo-random one of that seed.
    #[serde(default)]
    png: Option<[u32; 2]>,
    #[serde(default)]
    seed: Option<u32>,
    /// A small PNG whose colour profile inflates to 512 MB.
    #[serde(default)]
    iccp_bomb: bool,
    #[serde(default)]
    readonly: bool,
    /// A JSON file of the scratch folder (made by `setup`), with edits: JSON pointer
    /// and the new value.
    #[serde(default)]
    json_from: Option<String>,
    #[serde(default)]
    set: Vec<(String, serde_json::Value)>,
    /// With `json_from`: a UTF-8 byte-order mark first.
    #[serde(default)]
    bom: bool,
    /// A hard link to this file.
    #[serde(default)]
    hardlink: Option<String>,
}

struct Places {
    scratch: PathBuf,
    outside: PathBuf,
}

impl Places {
    fn fill(&self, s: &str) -> String {
        s.replace(
            "{fixtures}",
            &format!("{}/fixtures", env!("CARGO_MANIFEST_DIR")),
        )
        .replace("{repo}", env!("CARGO_MANIFEST_DIR"))
        .replace("{outside}", &self.outside.display().to_string())
        .replace("{scratch}", &self.scratch.display().to_string())
    }
}

fn textured_png(path: &Path, w: u32, h: u32, seed: Option<u32>) {
    let img = image::RgbImage::from_fn(w, h, |x, y| {
        let v = match seed {
            None => ((x * 37 + y * 11) % 256) as u8,
            Some(s) => {
                let mut z = (x as u64) << 32 ^ (y as u64) << 8 ^ u64::from(s);
                z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
                z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
                (z >> 56) as u8
            }
        };
        image::Rgb([v, v / 2, 255 - v])
    });
    img.save(path).expect("writing a PNG");
}

fn png_chunk(out: &mut Vec<u8>, kind: &[u8], data: &[u8]) {
    out.extend_from_slice(&(data.len() as u32).to_be_bytes());
    let mut crc = crc32fast::Hasher::new();
    crc.update(kind);
    crc.update(data);
    out.extend_from_slice(kind);
    out.extend_from_slice(data);
    out.extend_from_slice(&crc.finalize().to_be_bytes());
}

fn iccp_bomb(path: &Path) {
    use flate2::{write::ZlibEncoder, Compression};
    let (w, h) = (64u32, 64u32);
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut ihdr = Vec::new();
    ihdr.extend_from_slice(&w.to_be_bytes());
    ihdr.extend_from_slice(&h.to_be_bytes());
    ihdr.extend_from_slice(&[8, 2, 0, 0, 0]);
    png_chunk(&mut out, b"IHDR", &ihdr);
    let mut profile = ZlibEncoder::new(Vec::new(), Compression::best());
    let block = vec![0u8; 1 << 20];
    for _ in 0..512 {
        profile.write_all(&block).expect("compressing");
    }
    let mut iccp = b"bomb\0\0".to_vec();
    iccp.extend(profile.finish().expect("compressing"));
    png_chunk(&mut out, b"iCCP", &iccp);
    let mut pixels = ZlibEncoder::new(Vec::new(), Compression::fast());
    for y in 0..h {
        pixels.write_all(&[0]).expect("compressing");
        let row: Vec<u8> = (0..w * 3).map(|x| ((x * 7 + y * 13) % 256) as u8).collect();
        pixels.write_all(&row).expect("compressing");
    }
    png_chunk(&mut out, b"IDAT", &pixels.finish().expect("compressing"));
    png_chunk(&mut out, b"IEND", &[]);
    std::fs::write(path, out).expect("writing the bomb");
}

fn make(places: &Places, f: &FileSpec) {
    let path = places.scratch.join(&f.path);
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).expect("a folder");
    }
    if let Some(text) = &f.text {
        std::fs::write(&path, places.fill(text).repeat(f.repeat.unwrap_or(1))).expect("a file");
    } else if let Some(src) = &f.copy {
        std::fs::copy(Path::new(env!("CARGO_MANIFEST_DIR")).join(src), &path).expect("a copy");
    } else if f.fifo {
        let c = std::ffi::CString::new(path.as_os_str().as_encoded_bytes()).expect("a path");
        // SAFETY: mkfifo reads a NUL-terminated path.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0, "mkfifo");
    } else if f.dir {
        std::fs::create_dir_all(&path).expect("a folder");
    } else if let Some(target) = &f.link {
        std::os::unix::fs::symlink(places.fill(target), &path).expect("a link");
    } else if let Some(size) = f.sparse {
        std::fs::File::create(&path)
            .and_then(|file| file.set_len(size))
            .expect("a sparse file");
    } else if let Some([n, seed]) = f.product {
        std::fs::write(&path, crate::generator::generate(n as usize, seed)).expect("a product");
    } else if let Some([w, h]) = f.png {
        textured_png(&path, w, h, f.seed);
    } else if f.iccp_bomb {
        iccp_bomb(&path);
    } else if let Some(from) = &f.json_from {
        let text =
            std::fs::read_to_string(places.scratch.join(from)).expect("the JSON made by setup");
        let mut doc: serde_json::Value = serde_json::from_str(&text).expect("JSON");
        for (pointer, value) in &f.set {
            let slot = doc
                .pointer_mut(pointer)
                .unwrap_or_else(|| panic!("{}: no {pointer} in {from}", f.path));
            *slot = match value {
                serde_json::Value::String(s) => serde_json::Value::String(places.fill(s)),
                v => v.clone(),
            };
        }
        let bom = if f.bom { "\u{feff}" } else { "" };
        let text = format!("{bom}{}", serde_json::to_string_pretty(&doc).expect("JSON"));
        std::fs::write(&path, text).expect("a file");
    } else if let Some(target) = &f.hardlink {
        std::fs::hard_link(places.fill(target), &path).expect("a hard link");
    } else {
        std::fs::write(&path, "").expect("an empty file");
    }
    if f.readonly {
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o444)).expect("chmod");
    }
}

/// Every file below `dir`: its kind, its contents (regular files, with `contents`), or
/// its link target.
fn snapshot(dir: &Path, contents: bool) -> BTreeMap<PathBuf, String> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = e.path();
            let meta = std::fs::symlink_metadata(&p).expect("metadata");
            let t = meta.file_type();
            let desc = if t.is_dir() {
                stack.push(p.clone());
                "dir".to_string()
            } else if t.is_symlink() {
                format!("link {:?}", std::fs::read_link(&p).ok())
            } else if t.is_file() && contents {
                let bytes = std::fs::read(&p).unwrap_or_default();
                format!(
                    "file {:o} {}",
                    meta.permissions().mode(),
                    String::from_utf8_lossy(&bytes)
                )
            } else if t.is_file() {
                "file".to_string()
            } else {
                "special".to_string()
            };
            out.insert(p, desc);
        }
    }
    out
}

struct Outcome {
    code: i32,
    stderr: String,
    seconds: f64,
    max_rss_kb: i64,
}

// The child is reaped by wait4 (for its rusage), not by Child::wait.
#[allow(clippy::zombie_processes)]
fn run(case: &Case, places: &Places, args: &[String]) -> Outcome {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_asmplan"));
    cmd.args(args)
        .current_dir(&places.scratch)
        .stdin(if case.stdin.is_some() {
            Stdio::piped()
        } else {
            Stdio::null()
        })
        .stderr(Stdio::piped());
    match &case.stdout {
        Some(path) => {
            let f = std::fs::OpenOptions::new()
                .write(true)
                .open(places.fill(path))
                .expect("the stdout file");
            cmd.stdout(f);
        }
        None => {
            cmd.stdout(Stdio::piped());
        }
    }
    let start = Instant::now();
    let mut child = cmd.spawn().expect("running asmplan");
    let pid = child.id() as libc::pid_t;
    if let Some(text) = &case.stdin {
        let mut input = child.stdin.take().expect("stdin");
        let text = places.fill(text);
        std::thread::spawn(move || {
            let _ = input.write_all(text.as_bytes());
        });
    }
    let stdout = child.stdout.take().map(|mut out| {
        std::thread::spawn(move || {
            let mut sink = Vec::new();
            let _ = out.read_to_end(&mut sink);
        })
    });
    let mut err = child.stderr.take().expect("stderr");
    let stderr = std::thread::spawn(move || {
        let mut text = Vec::new();
        let _ = err.read_to_end(&mut text);
        String::from_utf8_lossy(&text).into_owned()
    });
    let limit = Duration::from_secs_f64(case.seconds);
    let mut status = 0;
    // SAFETY: an all-zero rusage is a valid value for wait4 to fill.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    loop {
        // SAFETY: waits for our own child, with valid pointers.
        let r = unsafe { libc::wait4(pid, &mut status, libc::WNOHANG, &mut usage) };
        if r == pid {
            break;
        }
        assert!(r == 0, "{}: wait4 failed", case.name);
        if start.elapsed() > limit {
            let _ = child.kill();
            // SAFETY: as above, now blocking until the killed child is reaped.
            unsafe { libc::wait4(pid, &mut status, 0, &mut usage) };
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let seconds = start.elapsed().as_secs_f64();
    if let Some(h) = stdout {
        let _ = h.join();
    }
    let code = if libc::WIFEXITED(status) {
        libc::WEXITSTATUS(status)
    } else {
        128 + libc::WTERMSIG(status)
    };
    Outcome {
        code,
        stderr: stderr.join().unwrap_or_default(),
        seconds,
        max_rss_kb: usage.ru_maxrss,
    }
}

/// Runs one case; the failures it found, if any.
fn check(case: &Case) -> Vec<String> {
    let root = tempfile::tempdir().expect("a folder");
    let places = Places {
        scratch: root.path().join("scratch"),
        outside: root.path().join("outside"),
    };
    std::fs::create_dir_all(&places.scratch).expect("scratch");
    std::fs::create_dir_all(places.outside.join("folder")).expect("outside");
    std::fs::write(places.outside.join("victim"), "VICTIM").expect("victim");
    std::fs::write(
        places.outside.join("secret.clp"),
        "(printout t \"SECRET\" crlf)",
    )
    .expect("secret");
    for f in case.files.iter().filter(|f| f.json_from.is_none()) {
        make(&places, f);
    }
    for args in &case.setup {
        let args: Vec<String> = args.iter().map(|a| places.fill(a)).collect();
        let out = Command::new(env!("CARGO_BIN_EXE_asmplan"))
            .args(&args)
            .current_dir(&places.scratch)
            .output()
            .expect("setup");
        if !out.status.success() {
            return vec![format!(
                "{}: setup {args:?} failed: {}",
                case.name,
                String::from_utf8_lossy(&out.stderr)
            )];
        }
    }
    for f in case.files.iter().filter(|f| f.json_from.is_some()) {
        make(&places, f);
    }
    for k in &case.keep {
        std::fs::write(places.scratch.join(k), "KEEP").expect("a kept file");
    }
    let outside_before = snapshot(&places.outside, true);
    let args: Vec<String> = case.args.iter().map(|a| places.fill(a)).collect();
    let out = run(case, &places, &args);
    let mut failures = Vec::new();
    let mut fail = |what: String| failures.push(format!("{}: {what}", case.name));
    if out.code != case.exit {
        fail(format!(
            "exit {} (expected {}); stderr: {}",
            out.code, case.exit, out.stderr
        ));
    }
    let pattern = regex::Regex::new(&case.stderr).expect("the case's pattern");
    if !pattern.is_match(&out.stderr) {
        fail(format!(
            "stderr does not match {:?}: {}",
            case.stderr, out.stderr
        ));
    }
    if let Some(not) = &case.stderr_not {
        if regex::Regex::new(not)
            .expect("the case's pattern")
            .is_match(&out.stderr)
        {
            fail(format!("stderr shows {not:?}: {}", out.stderr));
        }
    }
    if out.code != 0 && out.stderr.trim().is_empty() {
        fail("failed without a message".into());
    }
    if out.stderr.contains("panicked") || out.stderr.contains("internal error") {
        fail(format!("panicked: {}", out.stderr));
    }
    if out.seconds > case.seconds {
        fail(format!(
            "took {:.1} s (limit {} s)",
            out.seconds, case.seconds
        ));
    }
    if out.max_rss_kb > MAX_RSS_KB {
        fail(format!("peak memory {} MB", out.max_rss_kb >> 10));
    }
    if snapshot(&places.outside, true) != outside_before {
        fail("changed a file outside its folder".into());
    }
    let null = std::fs::metadata("/dev/null").expect("/dev/null");
    if !null.file_type().is_char_device() {
        fail("/dev/null is no longer a device".into());
    }
    if out.code != 0 {
        for k in &case.keep {
            let now = std::fs::read_to_string(places.scratch.join(k)).unwrap_or_default();
            if now != "KEEP" {
                fail(format!("a failing run changed {k}"));
            }
        }
    } else {
        for c in &case.creates {
            if !places.scratch.join(c).is_file() {
                fail(format!("did not write {c}"));
            }
        }
    }
    for (path, _) in snapshot(&places.scratch, false) {
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
        if name.is_some_and(|n| n.starts_with(".asmplan-")) {
            fail(format!("left a temporary file {}", path.display()));
        }
    }
    failures
}

#[test]
fn the_hostile_corpus_is_refused_cleanly() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/hostile/cases.json"
    ))
    .expect("tests/hostile/cases.json (tests/hostile/generate.py writes it)");
    let cases: Vec<Case> = serde_json::from_str(&text).expect("the corpus");
    assert!(cases.len() >= 200, "{} cases", cases.len());
    let mut names: Vec<&str> = cases.iter().map(|c| c.name.as_str()).collect();
    names.sort_unstable();
    names.dedup();
    assert_eq!(names.len(), cases.len(), "case names repeat");
    // Two cases at a time: each is one process, and the machine has two cores.
    let next = std::sync::atomic::AtomicUsize::new(0);
    let failures = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..2 {
            s.spawn(|| loop {
                let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some(case) = cases.get(k) else { break };
                let found = check(case);
                failures.lock().expect("the list").extend(found);
            });
        }
    });
    let failures = failures.into_inner().expect("the list");
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}
