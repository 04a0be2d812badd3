//! Reading inputs (a path or `-` for stdin) and writing outputs (stdout, or a file
//! written whole: to a temporary file beside it, then renamed, so a failure never
//! leaves half a file).

use std::fs;
use std::io::{self, Read, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

/// An input's display name and its text.
pub struct Input {
    pub name: String,
    pub text: String,
}

/// Reads `path`, or stdin for `-`.
///
/// # Errors
/// The file cannot be read or is not UTF-8.
pub fn read_input(path: &Path) -> Result<Input> {
    if path.as_os_str() == "-" {
        let mut text = String::new();
        io::stdin()
            .read_to_string(&mut text)
            .context("reading standard input")?;
        return Ok(Input {
            name: "<stdin>".into(),
            text,
        });
    }
    let name = path.display().to_string();
    let bytes = fs::read(path).with_context(|| format!("{name}: cannot read the file"))?;
    let text = String::from_utf8(bytes).map_err(|e| {
        anyhow::anyhow!(
            "{name}: not UTF-8 text (byte {})",
            e.utf8_error().valid_up_to()
        )
    })?;
    Ok(Input { name, text })
}

/// Writes `bytes` to `out` (a file, written whole) or to stdout when `out` is None or `-`.
///
/// # Errors
/// The file cannot be written (a broken stdout pipe is reported as such; see [`is_broken_pipe`]).
pub fn write_output(out: Option<&Path>, bytes: &[u8]) -> Result<()> {
    match out {
        Some(p) if p.as_os_str() != "-" => write_file(p, bytes),
        _ => {
            let mut stdout = io::stdout().lock();
            stdout.write_all(bytes)?;
            stdout.flush()?;
            Ok(())
        }
    }
}

/// Writes a file whole: a temporary sibling, then a rename.
///
/// # Errors
/// The folder does not exist or is not writable.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    let name = path.display().to_string();
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
    let file_name = path
        .file_name()
        .with_context(|| format!("{name}: not a file name"))?;
    let tmp = dir.join(format!(
        ".{}.tmp{}",
        file_name.to_string_lossy(),
        std::process::id()
    ));
    fs::write(&tmp, bytes).with_context(|| format!("{name}: cannot write the file"))?;
    fs::rename(&tmp, path).map_err(|e| {
        let _ = fs::remove_file(&tmp);
        anyhow::Error::new(e).context(format!("{name}: cannot write the file"))
    })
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
    let value: serde_json::Value = serde_json::from_str(&input.text)
        .map_err(|e| anyhow::anyhow!("{name}:{}:{}: not valid JSON: {e}", e.line(), e.column()))?;
    match value.get("schema").and_then(|s| s.as_str()) {
        Some(s) if s == schema => {}
        Some(other) => {
            anyhow::bail!("{name}: schema is {other:?}, but {reader} reads {schema:?} ({producer})")
        }
        None => anyhow::bail!(
            "{name}: no \"schema\" field; {reader} reads {schema:?} documents ({producer})"
        ),
    }
    serde_json::from_str(&input.text)
        .map_err(|e| anyhow::anyhow!("{name}:{}:{}: {e}", e.line(), e.column()))
}
