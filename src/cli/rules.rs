//! `asmplan rules FILE.clp...`: run CLIPS batch files like `clips -f2`, with standard
//! input for `read`/`readline`.
//!
//! The program runs in a sandbox. It reads (`load`, `batch` and their `*` forms) only
//! files under the current folder, the folders of the files named on the command line
//! and any `--allow-read DIR`, and writes (`open`) only under `--out-dir`. Paths are
//! resolved, links included, before they are checked, and a refused path is named but
//! never read.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufRead, BufWriter, Read, Write};
use std::path::{Component, Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;

use super::args::{count_in, u64_in, DEFAULT_MAX_FIRINGS};
use super::io::{
    clips_text, display_name, is_broken_pipe, is_stdio, persist, read_bytes, stream_to,
    MAX_TEXT_BYTES,
};
use crate::rules::engine::{DEFAULT_MAX_FACTS, DEFAULT_MAX_STEPS};
use crate::rules::{BufferIo, Engine, Flow, Io, Limits};

#[derive(Debug, Args)]
pub struct RulesArgs {
    /// Batch files of CLIPS commands and constructs, run in order (`-` reads the
    /// program from standard input).
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Stop with an error after this many rule firings (a guard against loops).
    #[arg(long, default_value_t = DEFAULT_MAX_FIRINGS, value_parser = |s: &str| u64_in(s, 1, 1_000_000_000_000))]
    pub max_firings: u64,
    /// Stop with an error when more facts than this exist at once.
    #[arg(long, default_value_t = DEFAULT_MAX_FACTS, value_parser = |s: &str| count_in(s, 1, 50_000_000))]
    pub max_facts: usize,
    /// Deepest nesting of deffunction calls (1 to 10000).
    #[arg(long, default_value_t = 2000, value_parser = |s: &str| count_in(s, 1, 10_000))]
    pub max_depth: usize,
    /// Stop with an error after this many loop iterations and deffunction calls.
    #[arg(long, default_value_t = DEFAULT_MAX_STEPS, value_parser = |s: &str| u64_in(s, 1, 1_000_000_000_000))]
    pub max_steps: u64,
    /// The only folder `(open ...)` may write into; without it `open` is refused.
    #[arg(long, value_name = "DIR")]
    pub out_dir: Option<PathBuf>,
    /// A folder `load`, `batch` and `load-facts` may also read from (repeatable).
    #[arg(long, value_name = "DIR")]
    pub allow_read: Vec<PathBuf>,
    /// Write what the program prints here instead of standard output, whole once the
    /// program has finished without error. (There is no --format: the output is the
    /// program's own.)
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Stop at the first error, with its place and exit status 1. Without it, a
    /// CLIPS error is printed in the output as CLIPS prints it and the program
    /// goes on, as CLIPS does (asmplan's own limits stop it either way).
    #[arg(long)]
    pub strict: bool,
}

/// Standard output, standard input, the file system, and files opened by rules.
pub struct ProcessIo {
    out: BufWriter<Box<dyn Write>>,
    files: BTreeMap<String, (String, BufWriter<File>)>,
    stdin: std::io::StdinLock<'static>,
    /// A program file or an input line was Latin-1: print characters up to U+00FF as
    /// one byte each, so that its text comes out as the bytes it went in as.
    latin1: bool,
    /// The first write error, with the path it happened on.
    write_error: Option<(String, std::io::Error)>,
    sandbox: Sandbox,
}

/// Where a program may read and write: resolved folders.
#[derive(Debug, Default)]
pub struct Sandbox {
    pub read: Vec<PathBuf>,
    pub write: Option<PathBuf>,
}

impl Sandbox {
    /// The resolved path of `path` if it lies under one of the readable folders.
    ///
    /// # Errors
    /// The file does not exist (`NotFound`: CLIPS's own message, and the program
    /// goes on), or lies outside every readable folder (`PermissionDenied`).
    pub fn readable(&self, path: &str) -> std::io::Result<PathBuf> {
        let resolved = std::fs::canonicalize(path).map_err(|_| {
            std::io::Error::new(
                std::io::ErrorKind::NotFound,
                "no such file, or it cannot be read",
            )
        })?;
        if self.read.iter().any(|root| resolved.starts_with(root)) {
            Ok(resolved)
        } else {
            Err(refused(
                "outside the folders a program may read (the current folder, the folders of \
                 the files named on the command line, and --allow-read DIR)"
                    .into(),
            ))
        }
    }

    /// Opens `relative` (already a plain relative path) under the writable folder
    /// without following any link: every folder on the way must be a real folder,
    /// and the file a regular file with no other name.
    ///
    /// # Errors
    /// A missing folder on the way (`NotFound`: `open` gives the program FALSE,
    /// as CLIPS does); no writable folder, a link on the way, or an unfit file
    /// (`PermissionDenied`: the run stops with the reason).
    pub fn create(&self, relative: &Path, append: bool) -> std::io::Result<File> {
        use std::os::unix::fs::{MetadataExt, OpenOptionsExt};
        let root = self.write.as_ref().ok_or_else(|| {
            refused("writing files needs an output directory (--out-dir DIR)".into())
        })?;
        let mut at = root.clone();
        let parts: Vec<Component> = relative.components().collect();
        for (k, part) in parts.iter().enumerate() {
            let Component::Normal(name) = part else {
                return Err(refused(
                    "only plain relative paths inside the output directory".into(),
                ));
            };
            at.push(name);
            let meta = std::fs::symlink_metadata(&at);
            if k + 1 < parts.len() {
                match meta {
                    Ok(m) if m.file_type().is_dir() => {}
                    Ok(m) if m.file_type().is_symlink() => {
                        return Err(refused("a folder on the way is a symbolic link".into()))
                    }
                    _ => {
                        return Err(std::io::Error::new(
                            std::io::ErrorKind::NotFound,
                            "a folder on the way does not exist",
                        ))
                    }
                }
            } else if let Ok(m) = meta {
                if m.file_type().is_symlink() {
                    return Err(refused("the file is a symbolic link".into()));
                }
                if !m.file_type().is_file() {
                    return Err(refused("not a regular file".into()));
                }
            }
        }
        let file = std::fs::OpenOptions::new()
            .create(true)
            .write(true)
            .append(append)
            .custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK)
            .open(&at)
            .map_err(|e| refused(e.to_string()))?;
        let meta = file.metadata().map_err(|e| refused(e.to_string()))?;
        if !meta.is_file() || meta.nlink() > 1 {
            return Err(refused("not a regular file with a single name".into()));
        }
        if !append {
            file.set_len(0).map_err(|e| refused(e.to_string()))?;
        }
        Ok(file)
    }
}

impl Sandbox {
    /// A path the engine gave inside the writable folder, relative to it.
    fn relative(&self, path: &str) -> PathBuf {
        let root = self
            .write
            .as_ref()
            .map(|r| format!("{}/", r.display()))
            .unwrap_or_default();
        PathBuf::from(path.strip_prefix(&root).unwrap_or(path))
    }

    /// The path of an existing regular file (or, with `folder`, a real folder)
    /// that `relative` names under the writable folder, through no link;
    /// `NotFound` when there is none.
    fn existing(&self, relative: &Path, folder: bool) -> std::io::Result<PathBuf> {
        let mut at = self.write.clone().ok_or_else(|| {
            refused("changing files needs an output directory (--out-dir DIR)".into())
        })?;
        for part in relative.components() {
            let Component::Normal(name) = part else {
                return Err(refused(
                    "only plain relative paths inside the output directory".into(),
                ));
            };
            at.push(name);
            match std::fs::symlink_metadata(&at) {
                Ok(m) if m.file_type().is_symlink() => {
                    return Err(refused("a symbolic link on the way".into()))
                }
                Ok(_) => {}
                Err(e) => return Err(std::io::Error::new(std::io::ErrorKind::NotFound, e)),
            }
        }
        let meta = std::fs::symlink_metadata(&at)?;
        match (folder, meta.is_dir(), meta.is_file()) {
            (true, true, _) | (false, _, true) => Ok(at),
            (true, ..) => Err(refused("not a folder".into())),
            (false, ..) => Err(refused("not a regular file".into())),
        }
    }
}

impl ProcessIo {
    /// Printing goes to `out`.
    pub fn new(sandbox: Sandbox, out: Box<dyn Write>) -> ProcessIo {
        ProcessIo {
            out: BufWriter::new(out),
            files: BTreeMap::new(),
            stdin: std::io::stdin().lock(),
            latin1: false,
            write_error: None,
            sandbox,
        }
    }
}

/// A path the sandbox refuses, as the engine's file error.
fn refused(why: String) -> std::io::Error {
    std::io::Error::new(std::io::ErrorKind::PermissionDenied, why)
}

impl Io for ProcessIo {
    fn write(&mut self, router: &str, text: &str) {
        let mut latin1 = Vec::new();
        let bytes = if self.latin1 && !text.is_ascii() {
            for c in text.chars() {
                match u8::try_from(u32::from(c)) {
                    Ok(b) => latin1.push(b),
                    Err(_) => latin1.extend_from_slice(c.encode_utf8(&mut [0; 4]).as_bytes()),
                }
            }
            &latin1[..]
        } else {
            text.as_bytes()
        };
        let (what, result) = match self.files.get_mut(router) {
            Some((path, f)) => (path.as_str(), f.write_all(bytes)),
            None => ("standard output", self.out.write_all(bytes)),
        };
        if let Err(e) = result {
            self.write_error.get_or_insert((what.to_string(), e));
        }
    }
    fn read_line(&mut self) -> Option<String> {
        let _ = self.out.flush();
        let mut line = Vec::new();
        // One line is at most as long as a program may be.
        match (&mut self.stdin)
            .take(MAX_TEXT_BYTES)
            .read_until(b'\n', &mut line)
        {
            Ok(0) | Err(_) => return None,
            Ok(_) => {}
        }
        if line.ends_with(b"\n") {
            line.pop();
            if line.ends_with(b"\r") {
                line.pop();
            }
        }
        let (text, latin1) = clips_text(line);
        self.latin1 |= latin1;
        Some(text)
    }
    fn read_file(&mut self, path: &str) -> std::io::Result<String> {
        let resolved = self.sandbox.readable(path)?;
        let bytes = read_bytes(&resolved, MAX_TEXT_BYTES).map_err(|e| {
            // The message names the path and the reason, never the contents.
            let e = e.to_string();
            std::io::Error::other(e.rsplit(": ").next().unwrap_or(&e).to_string())
        })?;
        let (text, latin1) = clips_text(bytes);
        self.latin1 |= latin1;
        Ok(text)
    }
    fn open(&mut self, path: &str, router: &str, append: bool) -> std::io::Result<()> {
        let file = self.sandbox.create(&self.sandbox.relative(path), append)?;
        self.files
            .insert(router.to_string(), (path.to_string(), BufWriter::new(file)));
        Ok(())
    }
    fn note(&mut self, text: &str) {
        eprintln!("asmplan: note: {text}");
    }
    fn remove(&mut self, path: &str, rename_to: Option<&str>) -> std::io::Result<()> {
        let relative = |p: &str| self.sandbox.relative(p);
        let file = self.sandbox.existing(&relative(path), false)?;
        match rename_to {
            None => std::fs::remove_file(file),
            Some(new) => {
                let new = relative(new);
                // The new name's folder must be a real folder inside the output
                // directory, and the name itself free or a regular file.
                let at = self
                    .sandbox
                    .existing(new.parent().unwrap_or(Path::new("")), true)?;
                let target = at.join(
                    new.file_name()
                        .ok_or_else(|| refused("no file name".into()))?,
                );
                if std::fs::symlink_metadata(&target).is_ok_and(|m| !m.is_file()) {
                    return Err(refused("the new name is not a regular file".into()));
                }
                std::fs::rename(file, target)
            }
        }
    }
    fn close(&mut self, router: &str) -> bool {
        match self.files.remove(router) {
            Some((path, mut f)) => match f.flush() {
                Ok(()) => true,
                Err(e) => {
                    self.write_error.get_or_insert((path, e));
                    false
                }
            },
            None => false,
        }
    }
    fn finish(&mut self) -> std::result::Result<(), std::io::Error> {
        if let Err(e) = self.out.flush() {
            self.write_error
                .get_or_insert(("standard output".into(), e));
        }
        for (path, f) in self.files.values_mut() {
            if let Err(e) = f.flush() {
                self.write_error.get_or_insert((path.clone(), e));
            }
        }
        match self.write_error.take() {
            None => Ok(()),
            Some((what, e)) => Err(std::io::Error::new(e.kind(), format!("{what}: {e}"))),
        }
    }
}

/// The folders a program may read: the current folder, each named file's folder, and
/// the `--allow-read` folders, resolved.
fn read_roots(args: &RulesArgs) -> Result<Vec<PathBuf>> {
    let mut roots = vec![std::env::current_dir().context("the current folder")?];
    for file in args.files.iter().filter(|f| f.as_os_str() != "-") {
        let dir = file
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        roots.push(dir.to_path_buf());
    }
    for dir in &args.allow_read {
        if !dir.is_dir() {
            anyhow::bail!("--allow-read {}: not a folder", dir.display());
        }
        roots.push(dir.clone());
    }
    Ok(roots
        .into_iter()
        .filter_map(|d| std::fs::canonicalize(d).ok())
        .collect())
}

pub fn run(args: &RulesArgs) -> Result<()> {
    let mut sandbox = Sandbox {
        read: read_roots(args)?,
        write: None,
    };
    if let Some(dir) = &args.out_dir {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        sandbox.write = Some(
            std::fs::canonicalize(dir).with_context(|| format!("--out-dir {}", dir.display()))?,
        );
    }
    // Every program is read before any runs, so a missing file stops nothing half-way.
    let mut programs = Vec::new();
    let mut latin1 = false;
    for file in &args.files {
        let (text, is_latin1) = clips_text(read_bytes(file, MAX_TEXT_BYTES)?);
        latin1 |= is_latin1;
        programs.push((display_name(file), text));
    }
    let out_dir = sandbox.write.as_ref().map(|d| d.display().to_string());
    let output = args.output.as_deref().filter(|p| !is_stdio(p));
    let staged = output.map(stream_to).transpose()?;
    let out: Box<dyn Write> = match (&staged, output) {
        (Some(tmp), Some(path)) => Box::new(
            tmp.reopen()
                .with_context(|| format!("{}: cannot write the file", path.display()))?,
        ),
        _ => Box::new(std::io::stdout()),
    };
    let mut io = ProcessIo::new(sandbox, out);
    io.latin1 = latin1;
    let mut engine = Engine::new(Box::new(io));
    engine.limits = Limits {
        max_firings: Some(args.max_firings),
        max_depth: args.max_depth,
        max_facts: args.max_facts,
        max_steps: args.max_steps,
        ..Limits::default()
    };
    engine.router.out_dir = out_dir;
    engine.recover = !args.strict;
    let mut result = Ok(());
    for (name, text) in &programs {
        match engine.batch_file(name, text) {
            Ok(Flow::Exit) => break,
            Ok(Flow::Continue) => {}
            Err(e) => {
                result = Err(anyhow::Error::new(e));
                break;
            }
        }
    }
    if engine.errors_reported > 0 && result.is_ok() {
        let n = engine.errors_reported;
        eprintln!(
            "asmplan: note: the program went on after {n} error{} printed in its output, as \
             CLIPS does (--strict stops at the first)",
            if n == 1 { "" } else { "s" }
        );
    }
    // The process ends here: flush the output, and leave the network to the OS
    // rather than free it token by token (a few percent of a short program).
    let finished = engine.router.io.finish();
    drop(std::mem::replace(
        &mut engine.router.io,
        Box::new(BufferIo::default()),
    ));
    std::mem::forget(engine);
    if let Err(e) = finished {
        let e = anyhow::Error::new(e).context("cannot write the output");
        if !is_broken_pipe(&e) || result.is_ok() {
            return Err(e);
        }
    }
    if let (Some(tmp), Some(path), Ok(())) = (staged, output, &result) {
        persist(tmp, path)?;
    }
    result
}
