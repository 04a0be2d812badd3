//! Errors of the rule engine: a place in a .clp file and, where CLIPS has
//! one, CLIPS's own error id (`[PRCCODE3]`, `[ANALYSIS1]`...).

use std::fmt;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Pos {
    pub line: u32,
    pub col: u32,
}

#[derive(Clone, Debug, PartialEq)]
pub struct RuleError {
    /// The file the error is in, when known (set by the caller that read it).
    pub file: Option<String>,
    pub pos: Option<Pos>,
    /// CLIPS's error id, e.g. "PRNTUTIL2"; empty when CLIPS has none.
    pub id: &'static str,
    pub message: String,
}

impl RuleError {
    pub fn at(pos: Pos, id: &'static str, message: impl Into<String>) -> RuleError {
        RuleError {
            file: None,
            pos: Some(pos),
            id,
            message: message.into(),
        }
    }
    pub fn new(id: &'static str, message: impl Into<String>) -> RuleError {
        RuleError {
            file: None,
            pos: None,
            id,
            message: message.into(),
        }
    }
    /// Fill in the place if the error has none yet.
    pub fn or_at(mut self, pos: Pos) -> RuleError {
        self.pos.get_or_insert(pos);
        self
    }
    pub fn in_file(mut self, file: &str) -> RuleError {
        self.file.get_or_insert_with(|| file.to_string());
        self
    }
}

impl fmt::Display for RuleError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(file) = &self.file {
            write!(f, "{file}:")?;
        }
        if let Some(p) = self.pos {
            write!(f, "{}:{}:", p.line, p.col)?;
        }
        if self.file.is_some() || self.pos.is_some() {
            f.write_str(" ")?;
        }
        if !self.id.is_empty() {
            write!(f, "[{}] ", self.id)?;
        }
        f.write_str(&self.message)
    }
}

impl std::error::Error for RuleError {}

pub type Result<T> = std::result::Result<T, RuleError>;
