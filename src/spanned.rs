//! Errors in files that people write (TOML), located by the byte span toml reports,
//! rendered as `file:line:col: message`.

use std::fmt;
use std::ops::Range;

/// A validation error, with the byte range in the source it refers to when known.
#[derive(Debug, Clone, PartialEq)]
pub struct SpanError {
    pub message: String,
    pub span: Option<Range<usize>>,
}

impl SpanError {
    pub fn at(span: Option<Range<usize>>, message: impl Into<String>) -> Self {
        SpanError {
            message: message.into(),
            span,
        }
    }

    /// Formats as `file:line:col: message` given the source text the span refers to.
    pub fn render(&self, file: &str, source: &str) -> String {
        match &self.span {
            Some(span) => {
                let (line, col) = line_col(source, span.start);
                format!("{file}:{line}:{col}: {}", self.message)
            }
            None => format!("{file}: {}", self.message),
        }
    }
}

impl fmt::Display for SpanError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for SpanError {}

/// A TOML syntax or type error as a one-line [`SpanError`]. toml's messages may span
/// lines, and one for a file cut short after `key =` is empty; a file that is JSON is
/// named as such.
pub fn toml_error(e: &toml::de::Error, text: &str) -> SpanError {
    let mut message = e
        .message()
        .trim()
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ");
    if message.is_empty() {
        message = "the value is missing or cut short here".into();
    }
    if message.starts_with("unknown field") {
        message.push_str(" (check the spelling; docs/formats.md lists every key)");
    }
    if looks_like_json(text) {
        message.push_str(" (this looks like JSON; this input is a TOML file)");
    }
    SpanError::at(e.span(), message)
}

/// Whether a text reads like JSON: an object, or an array that is not a TOML
/// `[table]` header.
pub fn looks_like_json(text: &str) -> bool {
    let t = text.trim_start();
    let first = t.lines().next().unwrap_or("").trim_end();
    let table_header = first.starts_with('[')
        && first.ends_with(']')
        && first
            .trim_matches(['[', ']'])
            .chars()
            .all(|c| c.is_alphanumeric() || "_-.\"' ".contains(c));
    t.starts_with('{') || (t.starts_with('[') && !table_header)
}

/// 1-based line and column of a byte offset.
pub fn line_col(source: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(source.len());
    let before = &source[..offset];
    let line = before.matches('\n').count() + 1;
    let col = before.rfind('\n').map_or(before.chars().count(), |nl| {
        before[nl + 1..].chars().count()
    }) + 1;
    (line, col)
}

/// A fixed number of floats in TOML: `[f64; N]` alone would silently drop extra
/// elements (`pulleys = [0.01, 0.008, 5]`), so the length is checked and named.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Floats<const N: usize>(pub [f64; N]);

impl<'de, const N: usize> serde::Deserialize<'de> for Floats<N> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = Vec::<f64>::deserialize(d)?;
        let n = v.len();
        v.try_into()
            .map(Floats)
            .map_err(|_| serde::de::Error::custom(format!("expected {N} numbers, found {n}")))
    }
}
