//! Errors of the rule engine: a place in a .clp file and, where CLIPS has
//! one, CLIPS's own error id (`[PRCCODE3]`, `[ANALYSIS1]`...).

use std::fmt;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Pos {
    pub line: u32,
    pub col: u32,
}

/// When an error was found, which decides how CLIPS prints it (see
/// [`RuleError::clips_text`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Phase {
    /// By the command loop, before any parsing (a stray `)`).
    Command,
    /// While parsing a construct or a command: CLIPS opens with a blank line and,
    /// for a construct, echoes what it had read.
    Parse,
    /// While counting a call's arguments as it is parsed: no blank line, but a
    /// construct is echoed.
    Counted,
    /// While evaluating.
    #[default]
    Run,
    /// While evaluating, by one of the messages CLIPS opens with a blank line.
    RunSpaced,
}

/// How much of a construct CLIPS echoes after `ERROR:` (what it had read when it
/// found the error).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Echo {
    /// Up to the token at the error's place (a list's first word).
    #[default]
    AtPlace,
    /// Up to and including the token that starts at this place (a list's `(`).
    Token(Pos),
    /// As `Token`, and the space CLIPS lays out after that token before it
    /// reads the next (an attribute's value that it then refuses).
    TokenSpace(Pos),
    /// As `TokenSpace`, and the `)` CLIPS then read: a list that ended where
    /// a value was wanted (`(salience )`).
    TokenClose(Pos),
    /// Up to the list that starts at this place: the line break and indent
    /// laid out before it, not its `(`.
    Before(Pos),
    /// Through the end of the list that starts at this place.
    Through(Pos),
    /// The whole construct: the error was found once it had all been read.
    Whole,
}

/// A line CLIPS prints after a run-time error while it leaves what was running.
#[derive(Clone, Debug, PartialEq)]
pub enum Unwound {
    /// `deffunction f` or `defrule r` stopped (`[PRCCODE4] Execution halted ...`).
    Halted(String),
    /// A deffunction that stopped returns FALSE to the function that called it,
    /// and the function then finds that argument `arg` (from 1) is not of the
    /// type it takes (CLIPS's words for it: `integer or float` for arithmetic).
    WrongType {
        function: String,
        arg: usize,
        what: &'static str,
    },
    /// CLIPS takes an argument of `/` or `div` that was not a number as 0, and
    /// then finds it is a zero divisor (`[PRNTUTIL7]`).
    DivideByZero(&'static str),
    /// The error came while evaluating the arguments of this deffunction's or
    /// generic's call.
    Arguments(String),
}

/// An error of the rule engine. Boxed: evaluation returns `Result<Value>` at
/// every step, and an error is rare, so the `Err` side stays one pointer wide.
#[derive(Clone, Debug, PartialEq)]
pub struct RuleError(Box<Details>);

impl std::ops::Deref for RuleError {
    type Target = Details;
    fn deref(&self) -> &Details {
        &self.0
    }
}

impl std::ops::DerefMut for RuleError {
    fn deref_mut(&mut self) -> &mut Details {
        &mut self.0
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Details {
    /// The file the error is in, when known (set by the caller that read it).
    pub file: Option<String>,
    pub pos: Option<Pos>,
    /// CLIPS's error id, e.g. "PRNTUTIL2"; empty when CLIPS has none, which marks
    /// asmplan's own errors (its limits, its sandbox): those always stop the run.
    pub id: &'static str,
    /// CLIPS's text for the error, without the id.
    pub message: String,
    pub phase: Phase,
    pub echo: Echo,
    /// What CLIPS printed after the error as it unwound, innermost first.
    pub trail: Vec<Unwound>,
    /// More than CLIPS says, for asmplan's own report of the error.
    pub hint: Option<String>,
}

impl RuleError {
    pub fn at(pos: Pos, id: &'static str, message: impl Into<String>) -> RuleError {
        RuleError(Box::new(Details {
            file: None,
            pos: Some(pos),
            id,
            message: message.into(),
            phase: Phase::Run,
            echo: Echo::AtPlace,
            trail: Vec::new(),
            hint: None,
        }))
    }
    pub fn new(id: &'static str, message: impl Into<String>) -> RuleError {
        RuleError(Box::new(Details {
            file: None,
            pos: None,
            id,
            message: message.into(),
            phase: Phase::Run,
            echo: Echo::AtPlace,
            trail: Vec::new(),
            hint: None,
        }))
    }
    /// A CLIPS error a program may go on after (not one of asmplan's limits).
    pub fn is_recoverable(&self) -> bool {
        !self.id.is_empty()
    }
    /// Mark the error as found while parsing, unless it already has a phase of its
    /// own (a command-loop error inside a parse stays one).
    pub fn parsing(mut self) -> RuleError {
        if self.phase == Phase::Run {
            self.phase = Phase::Parse;
        }
        self
    }
    pub fn hint(mut self, hint: impl Into<String>) -> RuleError {
        self.hint = Some(hint.into());
        self
    }
    pub fn echo(mut self, echo: Echo) -> RuleError {
        self.echo = echo;
        self
    }
    /// The error as CLIPS 6.30 prints it on its error router (standard output),
    /// without the `ERROR:` echo of a construct: a blank line first for parse
    /// errors, and the halt line after an error in a rule's actions.
    pub fn clips_text(&self) -> String {
        let mut text = String::new();
        if matches!(self.phase, Phase::Parse | Phase::RunSpaced) {
            text.push('\n');
        }
        text.push_str(&format!("[{}] {}\n", self.id, self.message));
        for line in &self.trail {
            text.push_str(&match line {
                Unwound::Halted(what) => {
                    format!("[PRCCODE4] Execution halted during the actions of {what}.\n")
                }
                Unwound::Arguments(what) => {
                    format!("[PRCCODE6] This error occurred while evaluating arguments for the {what}.\n")
                }
                Unwound::WrongType {
                    function,
                    arg,
                    what,
                } => format!(
                    "[ARGACCES5] Function {function} expected argument #{arg} to be of type {what}\n"
                ),
                Unwound::DivideByZero(function) => {
                    format!("[PRNTUTIL7] Attempt to divide by zero in {function} function.\n")
                }
            });
        }
        text
    }
    /// The same error, printed after a blank line as CLIPS prints some.
    pub fn spaced(mut self) -> RuleError {
        self.phase = Phase::RunSpaced;
        self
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
        f.write_str(&self.message)?;
        if let Some(hint) = &self.hint {
            write!(f, " ({hint})")?;
        }
        for line in &self.trail {
            match line {
                Unwound::Halted(what) if what.starts_with("defrule") => {
                    write!(f, " (while firing {what})")?
                }
                Unwound::Halted(what) => write!(f, " (in {what})")?,
                Unwound::WrongType { .. } | Unwound::DivideByZero(_) | Unwound::Arguments(_) => {}
            }
        }
        Ok(())
    }
}

impl std::error::Error for RuleError {}

pub type Result<T> = std::result::Result<T, RuleError>;
