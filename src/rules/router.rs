//! The I/O router (CLIPS router.c): the logical names a program prints to,
//! standard input as `read` and `readline` take it, and the files `open`
//! adds, for writing or for reading. Everything outside the process goes
//! through [`Io`], so the engine stays pure and testable.

use std::collections::BTreeMap;

use super::error::{Result, RuleError};
use super::lexer::number;
use super::value::Value;

/// The world outside the engine: output routers, stdin, files.
pub trait Io {
    /// Text for a router: `t`/`stdout` and CLIPS's w* routers go to
    /// standard output; other names are files opened with `open`.
    fn write(&mut self, router: &str, text: &str);
    /// One line of standard input without its newline; None at the end.
    fn read_line(&mut self) -> Option<String>;
    /// Read a file named by `load` or `batch`. The error gives the reason; the
    /// engine's message adds the path.
    fn read_file(&mut self, path: &str) -> std::io::Result<String>;
    /// Open a file router for writing; the engine has already confined the
    /// path to the output directory.
    fn open(&mut self, path: &str, router: &str, append: bool) -> std::io::Result<()>;
    fn close(&mut self, router: &str) -> bool;
    /// Deletes a file (`rename` to `Some(new)` renames it instead); the engine has
    /// already confined the paths to the output directory. `NotFound` when there
    /// is no such file.
    fn remove(&mut self, _path: &str, _rename_to: Option<&str>) -> std::io::Result<()> {
        Err(std::io::Error::new(
            std::io::ErrorKind::PermissionDenied,
            "this engine has no output directory",
        ))
    }
    /// A remark for the person running the program, kept out of its output
    /// (what CLIPS passes over without a word, such as a second command on a
    /// line). Dropped unless the Io shows it.
    fn note(&mut self, _text: &str) {}
    /// Flushes everything written; the first write error since the start, if any.
    fn finish(&mut self) -> std::result::Result<(), std::io::Error> {
        Ok(())
    }
    /// What was written to standard output so far, for an Io that keeps it.
    fn take_output(&mut self) -> String {
        String::new()
    }
}

/// An [`Io`] that keeps standard output in a string and reads scripted input.
#[derive(Debug, Default)]
pub struct BufferIo {
    pub output: String,
    pub input: std::collections::VecDeque<String>,
    pub files: BTreeMap<String, String>,
}

impl Io for BufferIo {
    fn write(&mut self, _router: &str, text: &str) {
        self.output.push_str(text);
    }
    fn read_line(&mut self) -> Option<String> {
        self.input.pop_front()
    }
    fn read_file(&mut self, path: &str) -> std::io::Result<String> {
        self.files.get(path).cloned().ok_or_else(|| {
            std::io::Error::new(std::io::ErrorKind::NotFound, format!("no file {path}"))
        })
    }
    fn open(&mut self, _path: &str, _router: &str, _append: bool) -> std::io::Result<()> {
        Err(std::io::Error::new(
            std::io::ErrorKind::PermissionDenied,
            "this engine has no output directory",
        ))
    }
    fn close(&mut self, _router: &str) -> bool {
        false
    }
    fn take_output(&mut self) -> String {
        std::mem::take(&mut self.output)
    }
}

/// The routers' state: the [`Io`], the unread rest of the current input line,
/// the logical names of the files `open` opened, and where `open` may write
/// (None forbids it).
pub struct Router {
    pub io: Box<dyn Io>,
    line: String,
    at: usize,
    open: Vec<String>,
    /// Files `open` opened for reading: their text, read whole when opened
    /// (within the Io's size limit), and how far the program has read.
    inputs: Vec<InputFile>,
    pub out_dir: Option<String>,
}

struct InputFile {
    name: String,
    text: String,
    at: usize,
}

/// Where `read`, `readline` and `get-char` take their input from.
pub enum Source<'a> {
    Stdin,
    File(&'a str),
}

/// Files open for reading at once: each holds its whole text in memory.
pub const MAX_INPUT_FILES: usize = 8;

/// CLIPS's own logical names for output: all of them standard output but `nil`.
const OUTPUT_NAMES: [&str; 9] = [
    "nil", "t", "stdout", "wdisplay", "wdialog", "wtrace", "werror", "wwarning", "wprompt",
];

impl Router {
    pub fn new(io: Box<dyn Io>) -> Router {
        Router {
            io,
            line: String::new(),
            at: 0,
            open: Vec::new(),
            inputs: Vec::new(),
            out_dir: None,
        }
    }

    /// A file router `open` has opened.
    pub fn opened(&mut self, name: String) {
        self.open.push(name);
    }

    /// The open file routers, oldest first: written ones, then read ones.
    pub fn open_names(&self) -> Vec<String> {
        let mut names = self.open.clone();
        names.extend(self.inputs.iter().map(|f| f.name.clone()));
        names
    }

    /// Whether a logical name is taken: CLIPS's own names and every open file.
    pub fn in_use(&self, name: &str) -> bool {
        name == "stdin"
            || OUTPUT_NAMES.contains(&name)
            || self.open.iter().any(|x| x == name)
            || self.inputs.iter().any(|f| f.name == name)
    }

    /// A file opened for reading under `name`, with all its text.
    ///
    /// # Errors
    /// Already [`MAX_INPUT_FILES`] files open for reading (asmplan's limit).
    pub fn opened_for_reading(&mut self, name: String, text: String) -> Result<()> {
        if self.inputs.len() >= MAX_INPUT_FILES {
            return Err(RuleError::new(
                "",
                format!("open {name}: more than {MAX_INPUT_FILES} files open for reading at once"),
            ));
        }
        self.inputs.push(InputFile { name, text, at: 0 });
        Ok(())
    }

    /// Closes a file router; whether one was open under that name.
    pub fn close(&mut self, name: &str) -> bool {
        if let Some(k) = self.inputs.iter().position(|f| f.name == name) {
            self.inputs.remove(k);
            return true;
        }
        self.open.retain(|x| x != name);
        self.io.close(name)
    }

    /// The source a logical name reads from, or CLIPS's ROUTER1 error.
    pub fn source<'a>(&self, name: &'a str) -> Result<Source<'a>> {
        match name {
            "t" | "stdin" => Ok(Source::Stdin),
            n if self.inputs.iter().any(|f| f.name == n) => Ok(Source::File(n)),
            n => Err(RuleError::new(
                "ROUTER1",
                format!("Logical name {n} was not recognized by any routers"),
            )),
        }
    }

    /// The text of a file open for reading, and how far it has been read.
    fn input(&mut self, name: &str) -> Option<(&str, &mut usize)> {
        let f = self.inputs.iter_mut().find(|f| f.name == name)?;
        Some((&f.text, &mut f.at))
    }

    /// Writes to a logical name: standard output for `t` and CLIPS's w* names,
    /// nothing for `nil`, an opened file, or CLIPS's ROUTER1 error.
    pub fn route(&mut self, router: &str, text: &str) -> Result<()> {
        self.check(router)?;
        match router {
            "nil" => {}
            r if OUTPUT_NAMES.contains(&r) => self.io.write("t", text),
            r => self.io.write(r, text),
        }
        Ok(())
    }

    /// Whether a logical name has a router, or CLIPS's ROUTER1 error.
    pub fn check(&self, router: &str) -> Result<()> {
        match router {
            r if OUTPUT_NAMES.contains(&r) || self.open.iter().any(|x| x == r) => Ok(()),
            r => Err(RuleError::new(
                "ROUTER1",
                format!("Logical name {r} was not recognized by any routers"),
            )),
        }
    }

    /// One line of input, pulled when the current one is used up.
    fn fill_input(&mut self) -> bool {
        if self.at < self.line.len() {
            return true;
        }
        match self.io.read_line() {
            Some(line) => {
                self.line = line;
                self.line.push('\n');
                self.at = 0;
                true
            }
            None => false,
        }
    }

    /// `(read)`: the next token of standard input (CLIPS leaves the rest of
    /// the line for the next read from a file, and drops it from the terminal).
    pub fn read_value(&mut self, from: Source) -> Value {
        if let Source::File(name) = from {
            let Some((text, at)) = self.input(name) else {
                return Value::sym("EOF");
            };
            let (value, used) = read_token(&text[*at..]);
            *at += used.min(text.len() - *at);
            return value;
        }
        loop {
            if !self.fill_input() {
                return Value::sym("EOF");
            }
            let rest = &self.line[self.at..];
            let trimmed = rest.trim_start();
            if trimmed.is_empty() {
                self.at = self.line.len();
                continue;
            }
            let (value, _) = read_token(trimmed);
            self.at = self.line.len();
            return value;
        }
    }

    /// `(readline)`: the rest of the current line, without its line break.
    pub fn read_rest_of_line(&mut self, from: Source) -> Option<String> {
        if let Source::File(name) = from {
            let (text, at) = self.input(name)?;
            let rest = &text[*at..];
            if rest.is_empty() {
                return None;
            }
            let end = rest.find('\n').unwrap_or(rest.len());
            let line = rest[..end].trim_end_matches('\r').to_string();
            *at += (end + 1).min(rest.len());
            return Some(line);
        }
        if !self.fill_input() {
            return None;
        }
        let line = self.line[self.at..].trim_end_matches('\n').to_string();
        self.at = self.line.len();
        Some(line)
    }

    /// `(get-char)`: the next character's code, -1 at the end of the input.
    pub fn read_char(&mut self, from: Source) -> i64 {
        let (text, at) = match from {
            Source::File(name) => match self.input(name) {
                Some(input) => input,
                None => return -1,
            },
            Source::Stdin => {
                if !self.fill_input() {
                    return -1;
                }
                (self.line.as_str(), &mut self.at)
            }
        };
        match text[*at..].chars().next() {
            Some(c) => {
                *at += c.len_utf8();
                i64::from(u32::from(c))
            }
            None => -1,
        }
    }
}

/// The first token of a text as `read` sees it, and the bytes it used.
pub(crate) fn read_token(s: &str) -> (Value, usize) {
    let s_trim = s.trim_start();
    let skipped = s.len() - s_trim.len();
    if s_trim.is_empty() {
        return (Value::sym("EOF"), s.len());
    }
    if let Some(body) = s_trim.strip_prefix('"') {
        let end = body.find('"').unwrap_or(body.len());
        return (Value::string(&body[..end]), skipped + end + 2);
    }
    let end = s_trim
        .find(|c: char| c.is_whitespace() || matches!(c, '(' | ')' | '"' | ';' | '&' | '|' | '~'))
        .unwrap_or(s_trim.len());
    let end = if end == 0 {
        s_trim.chars().next().map_or(0, char::len_utf8)
    } else {
        end
    };
    let word = &s_trim[..end];
    (
        number(word).unwrap_or_else(|| Value::sym(word)),
        skipped + end,
    )
}
