//! `asmplan rules FILE.clp...`: run CLIPS batch files like `clips -f2`,
//! with standard input for `read`/`readline` and `open` confined to
//! `--out-dir`.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufRead, BufWriter, Write};
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use crate::rules::{BufferIo, Engine, Flow, Io, Limits};

#[derive(Debug, Args)]
pub struct RulesArgs {
    /// Batch files of CLIPS commands and constructs, run in order.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Stop with an error after this many rule firings (a guard against loops).
    #[arg(long, default_value_t = 50_000_000)]
    pub max_firings: u64,
    /// Stop with an error when more facts than this exist at once.
    #[arg(long, default_value_t = 5_000_000)]
    pub max_facts: usize,
    /// Deepest nesting of deffunction calls.
    #[arg(long, default_value_t = 2000)]
    pub max_depth: usize,
    /// The only directory `(open ...)` may write into; without it `open` is refused.
    #[arg(long)]
    pub out_dir: Option<PathBuf>,
}

/// Standard output, standard input, the file system, and files opened by rules.
pub struct ProcessIo {
    out: BufWriter<std::io::Stdout>,
    files: BTreeMap<String, BufWriter<File>>,
    stdin_lines: std::io::Lines<std::io::StdinLock<'static>>,
    pub write_error: Option<std::io::Error>,
}

impl ProcessIo {
    pub fn new() -> ProcessIo {
        ProcessIo {
            out: BufWriter::new(std::io::stdout()),
            files: BTreeMap::new(),
            stdin_lines: std::io::stdin().lock().lines(),
            write_error: None,
        }
    }
}

impl Default for ProcessIo {
    fn default() -> ProcessIo {
        ProcessIo::new()
    }
}

impl Io for ProcessIo {
    fn write(&mut self, router: &str, text: &str) {
        let result = match self.files.get_mut(router) {
            Some(f) => f.write_all(text.as_bytes()),
            None => self.out.write_all(text.as_bytes()),
        };
        if let Err(e) = result {
            self.write_error.get_or_insert(e);
        }
    }
    fn read_line(&mut self) -> Option<String> {
        let _ = self.out.flush();
        self.stdin_lines.next()?.ok()
    }
    fn read_file(&mut self, path: &str) -> std::result::Result<String, String> {
        std::fs::read_to_string(path).map_err(|e| e.to_string())
    }
    fn open(&mut self, path: &str, router: &str, append: bool) -> std::result::Result<(), String> {
        let file = std::fs::OpenOptions::new()
            .create(true)
            .write(true)
            .append(append)
            .truncate(!append)
            .open(path)
            .map_err(|e| e.to_string())?;
        self.files.insert(router.to_string(), BufWriter::new(file));
        Ok(())
    }
    fn close(&mut self, router: &str) -> bool {
        match self.files.remove(router) {
            Some(mut f) => f.flush().is_ok(),
            None => false,
        }
    }
}

impl Drop for ProcessIo {
    fn drop(&mut self) {
        let _ = self.out.flush();
        for f in self.files.values_mut() {
            let _ = f.flush();
        }
    }
}

pub fn run(args: &RulesArgs) -> Result<()> {
    let mut engine = Engine::new(Box::new(ProcessIo::new()));
    engine.limits = Limits {
        max_firings: Some(args.max_firings),
        max_depth: args.max_depth,
        max_facts: args.max_facts,
    };
    if let Some(dir) = &args.out_dir {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        engine.out_dir = Some(dir.display().to_string());
    }
    for file in &args.files {
        let name = file.display().to_string();
        let text = std::fs::read_to_string(file).with_context(|| format!("reading {name}"))?;
        let flow = engine.batch(&text).map_err(|e| e.in_file(&name))?;
        if flow == Flow::Exit {
            break;
        }
    }
    // The process ends here: flush the output, and leave the network to the OS
    // rather than free it token by token (a few percent of a short program).
    drop(std::mem::replace(
        &mut engine.io,
        Box::new(BufferIo::default()),
    ));
    std::mem::forget(engine);
    Ok(())
}
