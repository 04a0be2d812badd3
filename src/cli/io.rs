//! Reading inputs and writing outputs under one policy for every subcommand.
//!
//! Inputs are a path or `-` for standard input. A path must name a regular file
//! (a folder, FIFO or device is refused before it is read, so none can block or
//! stream forever), and no input is read past its cap.
//!
//! Outputs are written all or nothing. A command names its output paths before it
//! starts ([`check_outputs`]), gathers their bytes in an [`Outputs`], and commits them
//! at the end: each file goes to a temporary file created exclusively (random name,
//! never through a link) in the target's own folder, and only when every one of them
//! is written whole are they renamed into place. A failing command therefore changes
//! no existing file and leaves no temporary one.

use std::fs::{self, File};
use std::io::{self, Read, Write};
use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};

/// The largest text input (TOML, JSON, CLIPS) asmplan reads: its parsed form takes up
/// to about ten times its size, and the largest real input, a product of 5,000 parts,
/// is under 2 MB.
pub const MAX_TEXT_BYTES: u64 = 64 << 20;

/// The largest image file asmplan reads (the pixels have their own cap,
/// [`super::image_io::MAX_PIXELS`]).
pub const MAX_IMAGE_BYTES: u64 = 256 << 20;

/// An input's display name and its text.
pub struct Input {
    pub name: String,
    pub text: String,
}

/// The name an input is shown by in messages.
pub fn display_name(path: &Path) -> String {
    if is_stdio(path) {
        "<stdin>".into()
    } else {
        path.display().to_string()
    }
}

/// Whether `path` is `-`, standard input or output.
pub fn is_stdio(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// Reads at most `cap` bytes of `path` (`-` is standard input), which must be a
/// regular file.
///
/// # Errors
/// Not a regular file, larger than `cap`, or unreadable.
pub fn read_bytes(path: &Path, cap: u64) -> Result<Vec<u8>> {
    let name = display_name(path);
    let too_large = || {
        anyhow!(
            "{name}: larger than asmplan reads ({} MB); is this the right file?",
            cap >> 20
        )
    };
    let mut bytes = Vec::new();
    if is_stdio(path) {
        io::stdin()
            .lock()
            .take(cap + 1)
            .read_to_end(&mut bytes)
            .map_err(|e| anyhow!("{name}: cannot read standard input: {e}"))?;
    } else {
        let file = open_regular(path)?;
        let len = file.metadata().map(|m| m.len()).unwrap_or(0);
        if len > cap {
            return Err(too_large());
        }
        bytes.reserve(usize::try_from(len).unwrap_or(0));
        file.take(cap + 1)
            .read_to_end(&mut bytes)
            .map_err(|e| anyhow!("{name}: cannot read the file: {e}"))?;
    }
    if bytes.len() as u64 > cap {
        return Err(too_large());
    }
    Ok(bytes)
}

/// Opens `path` for reading if it is a regular file (through links). The open does not
/// block on a FIFO, and the type is checked on the opened file itself.
///
/// # Errors
/// Absent, unreadable, or not a regular file.
pub fn open_regular(path: &Path) -> Result<File> {
    use std::os::unix::fs::OpenOptionsExt;
    let name = path.display();
    let file = fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK | libc::O_NOCTTY)
        .open(path)
        .map_err(|e| anyhow!("{name}: cannot read the file: {}", io_reason(&e)))?;
    let meta = file
        .metadata()
        .map_err(|e| anyhow!("{name}: cannot read the file: {}", io_reason(&e)))?;
    if !meta.is_file() {
        bail!(
            "{name}: not a regular file ({}); asmplan reads files, or - for standard input",
            file_kind(&meta)
        );
    }
    Ok(file)
}

/// Whether anything is at `path` (a dangling link counts): the test for optional
/// inputs, such as a report's sections. What is there is read, so a FIFO or a broken
/// link is an error rather than a silently missing section.
pub fn exists(path: &Path) -> bool {
    fs::symlink_metadata(path).is_ok()
}

/// Reads a text input: at most [`MAX_TEXT_BYTES`], UTF-8, a leading byte-order mark
/// dropped.
///
/// # Errors
/// As [`read_bytes`], or not UTF-8.
pub fn read_input(path: &Path) -> Result<Input> {
    let name = display_name(path);
    let bytes = read_bytes(path, MAX_TEXT_BYTES)?;
    let text = text_of(&name, bytes)?;
    Ok(Input { name, text })
}

/// Bytes as UTF-8 text without a leading byte-order mark.
///
/// # Errors
/// Not UTF-8, with the byte offset, line and column of the first bad byte.
pub fn text_of(name: &str, mut bytes: Vec<u8>) -> Result<String> {
    if bytes.starts_with(b"\xEF\xBB\xBF") {
        bytes.drain(..3);
    }
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let before = &e.as_bytes()[..at];
        let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
        let col = at
            - before
                .iter()
                .rposition(|&b| b == b'\n')
                .map_or(0, |p| p + 1)
            + 1;
        anyhow!("{name}:{line}:{col}: not UTF-8 text (byte {at}); save the file as UTF-8")
    })
}

/// Bytes as a CLIPS program's text: UTF-8 when they are, else Latin-1, one character
/// per byte, which gives back the same bytes when printed as Latin-1 (CLIPS reads and
/// prints bytes, so programs in Latin-1 are common). The flag says it was Latin-1.
pub fn clips_text(mut bytes: Vec<u8>) -> (String, bool) {
    if bytes.starts_with(b"\xEF\xBB\xBF") {
        bytes.drain(..3);
    }
    match String::from_utf8(bytes) {
        Ok(text) => (text, false),
        Err(e) => (e.as_bytes().iter().map(|&b| char::from(b)).collect(), true),
    }
}

/// A short reason for an I/O error, without the OS's error number.
fn io_reason(e: &io::Error) -> String {
    match e.kind() {
        io::ErrorKind::NotFound => "no such file or folder".into(),
        io::ErrorKind::PermissionDenied => "permission denied".into(),
        _ => {
            let s = e.to_string();
            s.split(" (os error").next().unwrap_or(&s).to_string()
        }
    }
}

fn file_kind(meta: &fs::Metadata) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    let t = meta.file_type();
    if t.is_dir() {
        "a folder"
    } else if t.is_symlink() {
        "a symbolic link"
    } else if t.is_fifo() {
        "a FIFO"
    } else if t.is_char_device() {
        "a character device"
    } else if t.is_block_device() {
        "a block device"
    } else if t.is_socket() {
        "a socket"
    } else {
        "not a plain file"
    }
}

/// Checks an output path before any work: its folder exists, and the path is absent
/// or a regular, writable file (not a link, folder, FIFO or device, which a rename
/// would replace).
///
/// # Errors
/// Says which option names the path and what is wrong with it.
pub fn check_output(flag: &str, path: &Path) -> Result<()> {
    let name = path.display();
    if path.file_name().is_none() {
        bail!("{flag} {name}: not a file name");
    }
    let dir = folder_of(path);
    match fs::metadata(&dir) {
        Ok(m) if m.is_dir() => {}
        Ok(_) => bail!("{flag} {name}: {} is not a folder", dir.display()),
        Err(_) => bail!("{flag} {name}: the folder {} does not exist", dir.display()),
    }
    match fs::symlink_metadata(path) {
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(()),
        Err(e) => bail!("{flag} {name}: {}", io_reason(&e)),
        Ok(m) if m.file_type().is_symlink() => bail!(
            "{flag} {name}: is a symbolic link; asmplan replaces only regular files \
             (give the link's target instead)"
        ),
        Ok(m) if !m.is_file() => {
            use std::os::unix::fs::FileTypeExt;
            let hint = if m.file_type().is_char_device() || m.file_type().is_fifo() {
                "; to send the output there, leave out the option and redirect standard output"
            } else {
                ""
            };
            bail!(
                "{flag} {name}: not a regular file ({}); asmplan writes only regular files{hint}",
                file_kind(&m)
            )
        }
        Ok(m) if m.permissions().readonly() => {
            bail!("{flag} {name}: the file is read-only; asmplan does not replace it")
        }
        Ok(_) => Ok(()),
    }
}

/// Checks every output of a command (flag, path) before any work: each as
/// [`check_output`], and no two naming the same file. `-` (standard output) may be
/// named once.
///
/// # Errors
/// The first path that is wrong, or two options naming one file.
pub fn check_outputs(outputs: &[(&str, Option<&Path>)]) -> Result<()> {
    let mut seen: Vec<(&str, PathBuf)> = Vec::new();
    for &(flag, path) in outputs {
        let Some(path) = path else { continue };
        let key = if is_stdio(path) {
            PathBuf::from("-")
        } else {
            check_output(flag, path)?;
            identity(path)
        };
        if let Some((other, _)) = seen.iter().find(|(_, p)| *p == key) {
            bail!(
                "{other} and {flag} both name {}; give each output its own file",
                path.display()
            );
        }
        seen.push((flag, key));
    }
    Ok(())
}

/// A path's identity for the same-file test: its folder resolved, and its name.
fn identity(path: &Path) -> PathBuf {
    let dir = folder_of(path);
    let dir = fs::canonicalize(&dir).unwrap_or(dir);
    match path.file_name() {
        Some(n) => dir.join(n),
        None => dir,
    }
}

fn folder_of(path: &Path) -> PathBuf {
    path.parent()
        .filter(|d| !d.as_os_str().is_empty())
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf)
}

/// The outputs of one command, committed together ([`Outputs::commit`]).
#[derive(Default)]
pub struct Outputs {
    files: Vec<(PathBuf, Vec<u8>)>,
    stdout: Vec<u8>,
}

impl Outputs {
    pub fn new() -> Outputs {
        Outputs::default()
    }

    /// A file to write at commit.
    pub fn file(&mut self, path: &Path, bytes: Vec<u8>) {
        self.files.push((path.to_path_buf(), bytes));
    }

    /// The command's main output: to `out`, or to standard output for None or `-`.
    pub fn main(&mut self, out: Option<&Path>, bytes: Vec<u8>) {
        match out {
            Some(p) if !is_stdio(p) => self.file(p, bytes),
            _ => self.stdout.extend_from_slice(&bytes),
        }
    }

    /// Writes every file to a temporary sibling; when all are whole, renames them into
    /// place; then writes standard output.
    ///
    /// # Errors
    /// A file cannot be written (the temporary files are removed, no target is
    /// changed), or standard output fails (a broken pipe is reported as such; see
    /// [`is_broken_pipe`]).
    pub fn commit(self) -> Result<()> {
        let mut staged = Vec::with_capacity(self.files.len());
        for (path, bytes) in &self.files {
            check_output("output", path)?;
            staged.push((path, stage(path, bytes)?));
        }
        for (path, tmp) in staged {
            tmp.persist(path)
                .map_err(|e| anyhow!("{}: cannot write the file: {}", path.display(), e.error))?;
        }
        if !self.stdout.is_empty() {
            let mut out = io::stdout().lock();
            out.write_all(&self.stdout)
                .and_then(|()| out.flush())
                .context("writing standard output")?;
        }
        Ok(())
    }
}

/// A file written as it goes and put in place whole by [`persist`]: for output that
/// streams, such as a rule program's. Dropped without `persist`, it leaves nothing.
///
/// # Errors
/// As [`check_output`], or the folder cannot take a file.
pub fn stream_to(path: &Path) -> Result<tempfile::NamedTempFile> {
    check_output("-o", path)?;
    stage(path, &[])
}

/// Renames a file begun by [`stream_to`] into place.
///
/// # Errors
/// The rename fails.
pub fn persist(tmp: tempfile::NamedTempFile, path: &Path) -> Result<()> {
    tmp.persist(path)
        .map_err(|e| anyhow!("{}: cannot write the file: {}", path.display(), e.error))?;
    Ok(())
}

/// Writes `bytes` to a fresh temporary file beside `path`, with the target's permissions
/// (or the usual ones for a new file).
fn stage(path: &Path, bytes: &[u8]) -> Result<tempfile::NamedTempFile> {
    use std::os::unix::fs::PermissionsExt;
    let name = path.display();
    let mut tmp = tempfile::Builder::new()
        .prefix(".asmplan-")
        .suffix(".tmp")
        .tempfile_in(folder_of(path))
        .map_err(|e| anyhow!("{name}: cannot write the file: {}", io_reason(&e)))?;
    let mode = fs::metadata(path).map_or_else(|_| 0o666 & !umask(), |m| m.permissions().mode());
    tmp.write_all(bytes)
        .and_then(|()| tmp.flush())
        .and_then(|()| {
            tmp.as_file()
                .set_permissions(fs::Permissions::from_mode(mode))
        })
        .map_err(|e| anyhow!("{name}: cannot write the file: {}", io_reason(&e)))?;
    Ok(tmp)
}

/// The process's file-mode creation mask.
fn umask() -> u32 {
    // SAFETY: umask only swaps the process's mask; it is put back at once.
    let mask = unsafe { libc::umask(0o022) };
    unsafe { libc::umask(mask) };
    mask
}

/// Writes `bytes` to `out` (a file, written whole) or to stdout when `out` is None or `-`.
///
/// # Errors
/// As [`check_output`] and [`Outputs::commit`].
pub fn write_output(out: Option<&Path>, bytes: &[u8]) -> Result<()> {
    let mut outputs = Outputs::new();
    outputs.main(out, bytes.to_vec());
    outputs.commit()
}

/// Whether an error is a broken pipe on stdout (the reader went away: exit 0).
pub fn is_broken_pipe(err: &anyhow::Error) -> bool {
    err.chain().any(|c| {
        c.downcast_ref::<io::Error>()
            .is_some_and(|e| e.kind() == io::ErrorKind::BrokenPipe)
    })
}

/// Parses a stage's JSON document: valid JSON first, then the schema (a document of
/// another kind is named as such, with the stage that writes the right one), then the
/// fields, with line and column.
///
/// # Errors
/// Not JSON, another schema or none, or fields that do not fit `T`.
pub fn parse_doc<T: serde::de::DeserializeOwned>(
    input: &Input,
    schema: &str,
    reader: &str,
    // Where such a document comes from, e.g. "the output of asmplan locate".
    producer: &str,
) -> Result<T> {
    let name = &input.name;
    let value: serde_json::Value = serde_json::from_str(&input.text).map_err(|e| {
        let hint = if looks_like_toml(&input.text) {
            " (this looks like TOML; this input is a JSON document)"
        } else {
            ""
        };
        anyhow!(
            "{name}:{}:{}: not valid JSON: {e}{hint}",
            e.line(),
            e.column()
        )
    })?;
    match value.get("schema").and_then(|s| s.as_str()) {
        Some(s) if s == schema => {}
        Some(other) => {
            bail!("{name}: schema is {other:?}, but {reader} reads {schema:?} ({producer})")
        }
        None => {
            bail!("{name}: no \"schema\" field; {reader} reads {schema:?} documents ({producer})")
        }
    }
    serde_json::from_str(&input.text)
        .map_err(|e| anyhow!("{name}:{}:{}: {e}", e.line(), e.column()))
}

/// Whether a text that failed to parse as JSON reads like TOML (a `key =` line or a
/// `[table]` header first).
fn looks_like_toml(text: &str) -> bool {
    let first = text
        .lines()
        .map(str::trim)
        .find(|l| !l.is_empty() && !l.starts_with('#'));
    first.is_some_and(|l| {
        (l.starts_with('[') && l.ends_with(']') && !l.contains(','))
            || l.split_once('=').is_some_and(|(k, _)| {
                let k = k.trim().trim_matches('"');
                !k.is_empty() && k.chars().all(|c| c.is_alphanumeric() || "_-.".contains(c))
            })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bom_is_dropped_and_bad_utf8_is_placed() {
        assert_eq!(
            text_of("f", b"\xEF\xBB\xBFa = 1".to_vec()).unwrap(),
            "a = 1"
        );
        let e = text_of("f", b"ab\ncd\xFF".to_vec())
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("f:2:3: not UTF-8"), "{e}");
    }

    #[test]
    fn json_and_toml_are_told_apart() {
        use crate::spanned::looks_like_json;
        assert!(looks_like_json("{\"schema\": 1}"));
        assert!(looks_like_json("  [1, 2]"));
        assert!(!looks_like_json("[[component]]\nid = 1"));
        assert!(looks_like_toml("name = \"x\"\n"));
        assert!(looks_like_toml("# c\n[finger]\n"));
        assert!(!looks_like_toml("{\"a\": 1}"));
    }

    #[test]
    fn outputs_are_refused_when_not_regular_files_or_named_twice() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("a.json");
        assert!(check_outputs(&[("-o", Some(&f)), ("--plot", Some(&f))]).is_err());
        assert!(check_output("-o", dir.path()).is_err());
        assert!(check_output("-o", Path::new("/dev/null")).is_err());
        assert!(check_output("-o", &dir.path().join("no/such/x")).is_err());
        std::os::unix::fs::symlink(&f, dir.path().join("link")).unwrap();
        assert!(check_output("-o", &dir.path().join("link")).is_err());
        assert!(check_outputs(&[("-o", Some(&f)), ("--csv", Some(Path::new("-")))]).is_ok());
    }

    #[test]
    fn a_failed_commit_changes_nothing_and_leaves_no_temporary_file() {
        let dir = tempfile::tempdir().unwrap();
        let kept = dir.path().join("kept.json");
        fs::write(&kept, "old").unwrap();
        let mut out = Outputs::new();
        out.file(&kept, b"new".to_vec());
        out.file(&dir.path().join("gone/x.png"), b"png".to_vec());
        assert!(out.commit().is_err());
        assert_eq!(fs::read_to_string(&kept).unwrap(), "old");
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
