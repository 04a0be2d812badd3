//! CLIPS tokens and the s-expression reader.
//!
//! Follows CLIPS's scanner (scanner.c): `;` comments, strings with `\`
//! escapes, integers and floats in C syntax, `?x`, `$?x`, `?`, `$?`, `?*g*`,
//! and the constraint connectives `&`, `|`, `~`, `:(`, `=(`.

use super::error::{Phase, Pos, RuleError};
use super::value::Value;

#[derive(Clone, Debug, PartialEq)]
pub enum Atom {
    Value(Value),
    /// `?name`
    Var(String),
    /// `$?name`
    MultiVar(String),
    /// `?*name*`
    Global(String),
    /// `?`
    Wild,
    /// `$?`
    MultiWild,
    And,
    Or,
    Not,
    /// `:` right before `(`: a predicate constraint.
    Colon,
    /// `=` right before `(`: a return-value constraint.
    Equal,
}

/// A read form: an atom or a parenthesised list, with where it starts.
#[derive(Clone, Debug)]
pub enum Sexp {
    Atom(Atom, Pos),
    List(Vec<Sexp>, Pos),
}

impl Sexp {
    pub fn pos(&self) -> Pos {
        match self {
            Sexp::Atom(_, p) | Sexp::List(_, p) => *p,
        }
    }
    pub fn symbol(&self) -> Option<&str> {
        match self {
            Sexp::Atom(Atom::Value(Value::Symbol(s)), _) => Some(s),
            _ => None,
        }
    }
    pub fn list(&self) -> Option<&[Sexp]> {
        match self {
            Sexp::List(items, _) => Some(items),
            _ => None,
        }
    }
    /// The head symbol of a list: `(assert ...)` → "assert".
    pub fn head(&self) -> Option<&str> {
        self.list()?.first()?.symbol()
    }
}

/// The deepest nesting of parentheses a source may have. Reading, parsing and
/// evaluating a form recurse once per level, so this bounds their stack; real CLIPS
/// programs nest a few dozen levels at most.
pub const MAX_NESTING: usize = 500;

/// A reader over one source text.
pub struct Reader<'a> {
    text: &'a [u8],
    at: usize,
    line: u32,
    col: u32,
    depth: usize,
}

fn is_delimiter(c: u8) -> bool {
    c.is_ascii_whitespace() || matches!(c, b'(' | b')' | b'"' | b';' | b'&' | b'|' | b'~')
}

impl<'a> Reader<'a> {
    pub fn new(text: &'a str) -> Reader<'a> {
        Reader {
            text: text.as_bytes(),
            at: 0,
            line: 1,
            col: 1,
            depth: 0,
        }
    }

    fn peek(&self) -> Option<u8> {
        self.text.get(self.at).copied()
    }

    fn bump(&mut self) -> Option<u8> {
        let c = self.peek()?;
        self.at += 1;
        if c == b'\n' {
            self.line += 1;
            self.col = 1;
        } else {
            self.col += 1;
        }
        Some(c)
    }

    pub fn pos(&self) -> Pos {
        Pos {
            line: self.line,
            col: self.col,
        }
    }

    fn skip_space(&mut self) {
        while let Some(c) = self.peek() {
            if c.is_ascii_whitespace() {
                self.bump();
            } else if c == b';' {
                while let Some(c) = self.bump() {
                    if c == b'\n' {
                        break;
                    }
                }
            } else {
                break;
            }
        }
    }

    /// Skips what follows a command on its line, as CLIPS's batch files do: CLIPS
    /// reads a command up to the end of the line it ends on and runs only that
    /// command (commline.c's CompleteCommand). A string may carry the line on. The
    /// place of the first word skipped, if any.
    pub fn skip_rest_of_command(&mut self) -> Option<Pos> {
        let mut skipped = None;
        while let Some(c) = self.peek() {
            match c {
                b'\n' | b'\r' => {
                    self.bump();
                    break;
                }
                b';' => {
                    while self.peek().is_some_and(|c| c != b'\n' && c != b'\r') {
                        self.bump();
                    }
                }
                c if c.is_ascii_whitespace() => {
                    self.bump();
                }
                c => {
                    skipped.get_or_insert(self.pos());
                    self.bump();
                    if c == b'"' {
                        while let Some(c) = self.bump() {
                            match c {
                                b'"' => break,
                                b'\\' => {
                                    self.bump();
                                }
                                _ => {}
                            }
                        }
                    }
                }
            }
        }
        skipped
    }

    /// The next complete form, or None at the end of the text.
    pub fn next_form(&mut self) -> Result<Option<Sexp>, RuleError> {
        self.skip_space();
        let pos = self.pos();
        match self.peek() {
            None => Ok(None),
            Some(b')') => {
                self.bump();
                let mut e =
                    RuleError::at(pos, "COMMLINE1", "Expected a '(', constant, or variable");
                e.phase = Phase::Command;
                Err(e)
            }
            Some(b'(') => {
                if self.depth >= MAX_NESTING {
                    // asmplan's own bound (no CLIPS id): it always stops the run.
                    return Err(RuleError::at(
                        pos,
                        "",
                        format!("parentheses nested deeper than {MAX_NESTING} levels"),
                    ));
                }
                self.bump();
                self.depth += 1;
                let items = self.items(pos);
                self.depth -= 1;
                items
            }
            Some(_) => Ok(Some(Sexp::Atom(self.atom()?, pos))),
        }
    }

    /// The rest of a list whose `(` at `pos` was just read.
    fn items(&mut self, pos: Pos) -> Result<Option<Sexp>, RuleError> {
        let mut items = Vec::new();
        loop {
            self.skip_space();
            match self.peek() {
                None => return Err(RuleError::at(pos, "PRNTUTIL2", "this `(` is never closed")),
                Some(b')') => {
                    self.bump();
                    return Ok(Some(Sexp::List(items, pos)));
                }
                _ => items.push(self.next_form()?.expect("not at end")),
            }
        }
    }

    fn atom(&mut self) -> Result<Atom, RuleError> {
        let pos = self.pos();
        let c = self.peek().expect("caller checked");
        match c {
            b'"' => {
                self.bump();
                let mut s = Vec::new();
                loop {
                    match self.bump() {
                        None => {
                            return Err(RuleError::at(
                                pos,
                                "PRNTUTIL2",
                                "this string is never closed",
                            ))
                        }
                        Some(b'"') => break,
                        Some(b'\\') => {
                            if let Some(e) = self.bump() {
                                s.push(e);
                            }
                        }
                        Some(c) => s.push(c),
                    }
                }
                Ok(Atom::Value(Value::string(&String::from_utf8_lossy(&s))))
            }
            b'&' => {
                self.bump();
                Ok(Atom::And)
            }
            b'|' => {
                self.bump();
                Ok(Atom::Or)
            }
            b'~' => {
                self.bump();
                Ok(Atom::Not)
            }
            _ => {
                let start = self.at;
                // A variable ends at `<` as well, as in CLIPS: `?f<-(a)` is `?f`, `<-`,
                // `(a)`. Other symbols may contain it (`<=`, `a<b`).
                let variable =
                    self.text[start..].starts_with(b"?") || self.text[start..].starts_with(b"$?");
                while let Some(c) = self.peek() {
                    if is_delimiter(c) || (variable && c == b'<' && self.at > start + 1) {
                        break;
                    }
                    self.bump();
                }
                let word = String::from_utf8_lossy(&self.text[start..self.at]).into_owned();
                let next_is_paren = self.peek() == Some(b'(');
                Ok(classify(&word, next_is_paren))
            }
        }
    }
}

/// The fields `explode$` makes of a text, as CLIPS's scanner reads them: numbers,
/// symbols and strings as they are, and every other token (a parenthesis, a
/// variable, `&`, `|`, `~`) as a string of its text. Comments are skipped.
///
/// # Errors
/// A string that is never closed; more than `max` fields (asmplan's limit).
pub fn explode(text: &str, max: usize) -> Result<Vec<Value>, RuleError> {
    let mut reader = Reader::new(text);
    let mut fields = Vec::new();
    loop {
        reader.skip_space();
        let Some(c) = reader.peek() else {
            return Ok(fields);
        };
        if fields.len() == max {
            return Err(RuleError::new(
                "",
                format!("explode$: more than {max} fields"),
            ));
        }
        if matches!(c, b'(' | b')') {
            reader.bump();
            fields.push(Value::string(if c == b'(' { "(" } else { ")" }));
            continue;
        }
        fields.push(match reader.atom()? {
            Atom::Value(v) => v,
            Atom::Var(n) => Value::string(&format!("?{n}")),
            Atom::MultiVar(n) => Value::string(&format!("$?{n}")),
            Atom::Global(n) => Value::string(&format!("?*{n}*")),
            Atom::Wild => Value::string("?"),
            Atom::MultiWild => Value::string("$?"),
            Atom::And => Value::string("&"),
            Atom::Or => Value::string("|"),
            Atom::Not => Value::string("~"),
            Atom::Colon => Value::sym(":"),
            Atom::Equal => Value::sym("="),
        });
    }
}

fn classify(word: &str, next_is_paren: bool) -> Atom {
    match word {
        ":" if next_is_paren => return Atom::Colon,
        "=" if next_is_paren => return Atom::Equal,
        "?" => return Atom::Wild,
        "$?" => return Atom::MultiWild,
        _ => {}
    }
    // `[name]` is an instance name, as CLIPS's scanner reads it.
    if let Some(name) = word.strip_prefix('[').and_then(|w| w.strip_suffix(']')) {
        if !name.is_empty() {
            return Atom::Value(Value::Instance(std::rc::Rc::from(name)));
        }
    }
    if let Some(rest) = word.strip_prefix("$?") {
        return Atom::MultiVar(rest.to_string());
    }
    if let Some(rest) = word.strip_prefix('?') {
        if rest.len() > 2 && rest.starts_with('*') && rest.ends_with('*') {
            return Atom::Global(rest[1..rest.len() - 1].to_string());
        }
        return Atom::Var(rest.to_string());
    }
    Atom::Value(number(word).unwrap_or_else(|| Value::sym(word)))
}

/// A number in C syntax, as CLIPS reads it; None for anything else.
pub fn number(word: &str) -> Option<Value> {
    let body = word.strip_prefix(['+', '-']).unwrap_or(word);
    if body.is_empty() || !body.starts_with(|c: char| c.is_ascii_digit() || c == '.') {
        return None;
    }
    if body.bytes().all(|c| c.is_ascii_digit()) {
        return match word.parse::<i64>() {
            Ok(i) => Some(Value::Int(i)),
            Err(_) => word.parse::<f64>().ok().map(Value::Float),
        };
    }
    let valid = body
        .bytes()
        .all(|c| c.is_ascii_digit() || matches!(c, b'.' | b'e' | b'E' | b'+' | b'-'));
    if !valid || body.contains("..") {
        return None;
    }
    word.parse::<f64>().ok().map(Value::Float)
}

/// Every form of a text.
pub fn read_all(text: &str) -> Result<Vec<Sexp>, RuleError> {
    let mut reader = Reader::new(text);
    let mut forms = Vec::new();
    while let Some(form) = reader.next_form()? {
        forms.push(form);
    }
    Ok(forms)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn connectives_split_from_words() {
        let forms =
            read_all("(h ?c3&~?c2&=(+ ?c2 1)) ; note\n(x $?a $? ? ?*g* \"s\\\"q\" -3 2.5 1e3 a-b)")
                .unwrap();
        let first = forms[0].list().unwrap();
        assert!(matches!(&first[1], Sexp::Atom(Atom::Var(v), _) if v == "c3"));
        assert!(matches!(&first[2], Sexp::Atom(Atom::And, _)));
        assert!(matches!(&first[3], Sexp::Atom(Atom::Not, _)));
        assert!(matches!(&first[6], Sexp::Atom(Atom::Equal, _)));
        let second = forms[1].list().unwrap();
        assert!(matches!(&second[1], Sexp::Atom(Atom::MultiVar(v), _) if v == "a"));
        assert!(matches!(&second[2], Sexp::Atom(Atom::MultiWild, _)));
        assert!(matches!(&second[3], Sexp::Atom(Atom::Wild, _)));
        assert!(matches!(&second[4], Sexp::Atom(Atom::Global(g), _) if g == "g"));
        assert!(matches!(&second[5], Sexp::Atom(Atom::Value(Value::Str(s)), _) if &**s == "s\"q"));
        assert!(matches!(
            &second[6],
            Sexp::Atom(Atom::Value(Value::Int(-3)), _)
        ));
        assert!(matches!(
            &second[7],
            Sexp::Atom(Atom::Value(Value::Float(_)), _)
        ));
        assert!(matches!(
            &second[8],
            Sexp::Atom(Atom::Value(Value::Float(_)), _)
        ));
        assert_eq!(second[9].symbol(), Some("a-b"));
        assert_eq!(second[1].pos(), Pos { line: 2, col: 4 });
    }

    #[test]
    fn unclosed_forms_name_their_start() {
        let err = read_all("\n  (defrule x").unwrap_err();
        assert_eq!(err.pos, Some(Pos { line: 2, col: 3 }));
    }
}
