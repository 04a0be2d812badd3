//! Constructs laid out as CLIPS's pretty-printer lays them out.
//!
//! CLIPS records each construct's text as it parses it (its "pretty-print
//! buffer"), putting each condition, the `=>` and each action on a line of its
//! own. When a construct has an error, CLIPS echoes that buffer after `ERROR:`,
//! cut where it stopped reading. [`echo`] gives the same text from the form read.
//!
//! The layout follows what CLIPS 6.30 prints: three spaces before each part of a
//! construct; `or`, `and` and `not` keep their first condition on their own line
//! and line the others up under it; `exists`, `logical` and `forall` start their
//! conditions on a new line; the actions of `if` and of the loops are indented
//! three more than the call.

use super::error::{Echo, Pos};
use super::lexer::{Atom, Sexp};
use super::value::Value;

/// The construct `form` (`(defrule name ...)`) as CLIPS echoes it after an error:
/// its name qualified by `module`, laid out as CLIPS lays it out, and cut after
/// the token `echo` names (`place` is the error's place, for [`Echo::AtPlace`]).
pub fn echo(form: &Sexp, module: &str, echo: Echo, place: Option<Pos>) -> String {
    let (cut, cut_after_list) = match echo {
        Echo::Whole => (None, None),
        Echo::Token(p) | Echo::TokenSpace(p) | Echo::TokenClose(p) | Echo::Before(p) => {
            (Some(p), None)
        }
        Echo::Through(p) => (None, Some(p)),
        Echo::AtPlace => (
            place
                .filter(|p| *p != form.pos())
                .map(|p| token_at(form, p)),
            None,
        ),
    };
    let mut out = Printer {
        text: String::new(),
        cut,
        cut_after_list,
        before: false,
        done: false,
    };
    out.before = matches!(echo, Echo::Before(_));
    out.construct(form, module, echo == Echo::Whole);
    match echo {
        Echo::TokenSpace(_) => out.text.push(' '),
        Echo::TokenClose(_) => out.text.push_str(" )"),
        _ => {}
    }
    out.text
}

/// The construct `form` as `ppdefrule` and its siblings print it, its name
/// qualified by `module`.
pub fn construct(form: &Sexp, module: &str) -> String {
    let mut out = Printer {
        text: String::new(),
        cut: None,
        cut_after_list: None,
        before: false,
        done: false,
    };
    out.construct(form, module, false);
    out.text
}

/// A form on one line, as CLIPS writes an expression in a message.
pub fn flat(form: &Sexp) -> String {
    let mut out = Printer {
        text: String::new(),
        cut: None,
        cut_after_list: None,
        before: false,
        done: false,
    };
    out.flat(form);
    out.text
}

/// The token CLIPS had read last when it stopped at the form at `place`: an
/// atom itself, or a list's first word.
fn token_at(form: &Sexp, place: Pos) -> Pos {
    fn find(form: &Sexp, place: Pos) -> Option<Pos> {
        match form {
            Sexp::Atom(_, p) => (*p == place).then_some(*p),
            Sexp::List(items, p) if *p == place => {
                Some(items.first().map_or(*p, |first| first.pos()))
            }
            Sexp::List(items, _) => items.iter().find_map(|i| find(i, place)),
        }
    }
    find(form, place).unwrap_or(place)
}

struct Printer {
    text: String,
    /// Stop after the token that starts here.
    cut: Option<Pos>,
    /// Stop after the list that starts here.
    cut_after_list: Option<Pos>,
    /// Stop before the `cut` token instead of after it.
    before: bool,
    done: bool,
}

const STEP: usize = 3;

impl Printer {
    /// Layout between tokens (spaces, line breaks), dropped once cut.
    fn raw(&mut self, s: &str) {
        if !self.done {
            self.text.push_str(s);
        }
    }

    fn newline(&mut self, indent: usize) {
        self.raw("\n");
        self.raw(&" ".repeat(indent));
    }

    fn token(&mut self, s: &str, pos: Option<Pos>) {
        if self.done {
            return;
        }
        let at_cut = pos.is_some() && pos == self.cut;
        if at_cut && self.before {
            self.done = true;
            return;
        }
        self.text.push_str(s);
        if at_cut {
            self.done = true;
        }
    }

    /// `read_all`: the error was found at the closing parenthesis, which a
    /// deffunction then has on a line of its own.
    fn construct(&mut self, form: &Sexp, module: &str, read_all: bool) {
        let Sexp::List(items, pos) = form else {
            self.flat(form);
            return;
        };
        let kind = form.head().unwrap_or("");
        self.token("(", Some(*pos));
        self.token(kind, items.first().map(Sexp::pos));
        let mut rest = items.get(1..).unwrap_or_default();
        // A defmodule's name and comment on the first line, a port on each next.
        if kind == "defmodule" {
            for (k, item) in rest.iter().enumerate() {
                let comment = matches!(item, Sexp::Atom(Atom::Value(Value::Str(_)), _));
                if k == 0 || (k == 1 && comment) {
                    self.raw(" ");
                } else {
                    self.newline(STEP);
                }
                self.flat(item);
            }
            self.token(")", None);
            return;
        }
        if kind == "defglobal" {
            for item in rest {
                self.raw(" ");
                self.flat(item);
            }
            self.token(")", None);
            return;
        }
        if let Some((name, tail)) = rest.split_first() {
            self.raw(" ");
            match name.symbol() {
                Some(n) if !n.contains("::") => {
                    self.token(&format!("{module}::{n}"), Some(name.pos()))
                }
                _ => self.flat(name),
            }
            rest = tail;
        }
        // A method's index follows its generic's name.
        if kind == "defmethod" {
            if let Some((index @ Sexp::Atom(Atom::Value(Value::Int(_)), _), tail)) =
                rest.split_first()
            {
                self.raw(" ");
                self.flat(index);
                rest = tail;
            }
        }
        // A comment after the name stays on the name's line (a deffunction's
        // string after its parameters is an action).
        if let Some((comment @ Sexp::Atom(Atom::Value(Value::Str(_)), _), tail)) =
            rest.split_first()
        {
            self.raw(" ");
            self.flat(comment);
            rest = tail;
        }
        if kind == "defrule" {
            let mut actions = false;
            let mut k = 0;
            while k < rest.len() {
                let item = &rest[k];
                k += 1;
                // `?f <- (pattern)` is one condition, on one line.
                if !actions && rest.get(k).and_then(Sexp::symbol) == Some("<-") {
                    self.newline(STEP);
                    self.flat(item);
                    self.raw(" ");
                    self.flat(&rest[k]);
                    if let Some(pattern) = rest.get(k + 1) {
                        self.raw(" ");
                        self.condition(pattern, STEP);
                    }
                    k += 2;
                    continue;
                }
                // A variable without its `<-`: CLIPS read what followed it on
                // the same line, and stopped there.
                if let (false, Sexp::Atom(Atom::Var(_), _), Some(next)) =
                    (actions, item, rest.get(k))
                {
                    self.newline(STEP);
                    self.flat(item);
                    self.raw(" ");
                    self.condition(next, STEP);
                    k += 1;
                    continue;
                }
                self.newline(STEP);
                if actions {
                    self.action(item, STEP);
                } else if item.symbol() == Some("=>") {
                    self.flat(item);
                    actions = true;
                } else {
                    self.condition(item, STEP);
                }
            }
            // Without `=>` CLIPS has already begun the next line when it meets
            // the closing parenthesis, unless nothing followed the name.
            if !actions && !rest.is_empty() {
                self.newline(STEP);
            }
        } else {
            for (k, item) in rest.iter().enumerate() {
                self.newline(STEP);
                if kind == "defmethod" && k == 0 {
                    self.parameters(item, STEP);
                } else if kind == "deffunction" || kind == "defmethod" {
                    self.action(item, STEP);
                } else {
                    self.flat(item);
                }
            }
            if (kind == "deffunction" || kind == "defmethod") && read_all && !rest.is_empty() {
                self.newline(STEP);
            }
        }
        self.token(")", None);
    }

    /// A method's parameters, one to a line, lined up after the list's `(`.
    fn parameters(&mut self, list: &Sexp, indent: usize) {
        let Sexp::List(items, pos) = list else {
            self.flat(list);
            return;
        };
        self.token("(", Some(*pos));
        for (k, item) in items.iter().enumerate() {
            if k > 0 {
                self.newline(indent + 1);
            }
            self.flat(item);
        }
        self.token(")", None);
    }

    /// A condition of a rule's left-hand side that starts at column `indent`.
    fn condition(&mut self, ce: &Sexp, indent: usize) {
        let Sexp::List(items, pos) = ce else {
            self.flat(ce);
            return;
        };
        let (Some(head), Some(children)) = (ce.head(), items.get(1..)) else {
            self.flat(ce);
            return;
        };
        match head {
            "or" | "and" | "not" => {
                self.token("(", Some(*pos));
                self.token(head, Some(items[0].pos()));
                self.raw(if head == "or" { "  " } else { " " });
                for (k, child) in children.iter().enumerate() {
                    if k > 0 {
                        self.newline(indent + 5);
                    }
                    self.condition(child, indent + 5);
                }
                self.token(")", None);
            }
            "exists" | "logical" | "forall" => {
                self.token("(", Some(*pos));
                self.token(head, Some(items[0].pos()));
                for child in children {
                    self.newline(indent + 5);
                    self.condition(child, indent + 5);
                }
                self.token(")", None);
            }
            _ => self.flat(ce),
        }
    }

    /// An action (or a deffunction's part) that starts at column `indent`.
    fn action(&mut self, action: &Sexp, indent: usize) {
        let Sexp::List(items, pos) = action else {
            self.flat(action);
            return;
        };
        let head = action.head().unwrap_or("");
        let body_from = match head {
            "if" => 2,
            "while" | "loop-for-count" | "progn$" | "foreach" => {
                match items.iter().position(|i| i.symbol() == Some("do")) {
                    Some(k) => k + 1,
                    // The body starts after the condition or the loop's range.
                    None if items.len() > 2 => 2,
                    None => {
                        self.flat(action);
                        return;
                    }
                }
            }
            _ => {
                self.flat(action);
                return;
            }
        };
        self.token("(", Some(*pos));
        for (k, item) in items[..body_from.min(items.len())].iter().enumerate() {
            // CLIPS writes two spaces before a loop's `do`, one after a range
            // without `do`.
            if k > 0 && !(head == "loop-for-count" && item.symbol() == Some("do")) {
                self.raw(" ");
            } else if k > 0 {
                self.raw("  ");
            }
            if head == "if" || item.symbol() != Some("do") {
                self.flat(item);
            } else {
                self.token("do", Some(item.pos()));
            }
        }
        if head != "if"
            && head != "while"
            && items.get(body_from - 1).and_then(Sexp::symbol) != Some("do")
        {
            self.raw(" ");
        }
        for item in items.get(body_from..).unwrap_or_default() {
            self.newline(indent + STEP);
            if head == "if" && matches!(item.symbol(), Some("then" | "else")) {
                self.flat(item);
            } else {
                self.action(item, indent + STEP);
            }
        }
        self.token(")", None);
    }

    /// A form on one line: tokens one space apart, none inside the parentheses,
    /// and constraints (`?x&~1|2`, `?x&:(> ?x 1)`) written together.
    fn flat(&mut self, form: &Sexp) {
        match form {
            Sexp::Atom(atom, pos) => self.token(&atom_text(atom), Some(*pos)),
            Sexp::List(items, pos) => {
                self.token("(", Some(*pos));
                let mut previous: Option<&Atom> = None;
                for (k, item) in items.iter().enumerate() {
                    let this = match item {
                        Sexp::Atom(a, _) => Some(a),
                        Sexp::List(..) => None,
                    };
                    let joined = matches!(this, Some(Atom::And | Atom::Or))
                        || matches!(
                            previous,
                            Some(Atom::And | Atom::Or | Atom::Not | Atom::Colon | Atom::Equal)
                        );
                    if k > 0 && !joined {
                        self.raw(" ");
                    }
                    self.flat(item);
                    previous = this;
                }
                self.token(")", None);
                if self.cut_after_list == Some(*pos) {
                    self.done = true;
                }
            }
        }
    }
}

fn atom_text(atom: &Atom) -> String {
    match atom {
        Atom::Value(v) => v.written().to_string(),
        Atom::Var(n) => format!("?{n}"),
        Atom::MultiVar(n) => format!("$?{n}"),
        Atom::Global(n) => format!("?*{n}*"),
        Atom::Wild => "?".into(),
        Atom::MultiWild => "$?".into(),
        Atom::And => "&".into(),
        Atom::Or => "|".into(),
        Atom::Not => "~".into(),
        Atom::Colon => ":".into(),
        Atom::Equal => "=".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rules::lexer::read_all;

    fn laid_out(text: &str) -> String {
        echo(&read_all(text).unwrap()[0], "MAIN", Echo::Whole, None)
    }

    /// The layouts CLIPS 6.30 echoes for these constructs when it finds an error
    /// at their end (from its `ppdefrule` and its error output).
    #[test]
    fn constructs_are_laid_out_as_clips_lays_them_out() {
        assert_eq!(
            laid_out(
                "(defrule r \"comment\" (declare (salience 10)) (or (a) (and (b) (c))) \
                 (not (d)) ?f <- (e ?x&~1|2 $?y) (exists (a) (b)) => (printout t \"x\" crlf) \
                 (if (> 1 2) then (printout t 1) else (printout t 2)) \
                 (while (> ?x 1) do (bind ?x (- ?x 1))))"
            ),
            "(defrule MAIN::r \"comment\"\n   (declare (salience 10))\n   (or  (a)\n        (and (b)\n             (c)))\n   (not (d))\n   ?f <- (e ?x&~1|2 $?y)\n   (exists\n        (a)\n        (b))\n   =>\n   (printout t \"x\" crlf)\n   (if (> 1 2)\n      then\n      (printout t 1)\n      else\n      (printout t 2))\n   (while (> ?x 1) do\n      (bind ?x (- ?x 1))))"
        );
        assert_eq!(
            laid_out("(defrule s (a) =>)"),
            "(defrule MAIN::s\n   (a)\n   =>)"
        );
        let pp = |text: &str| construct(&read_all(text).unwrap()[0], "MAIN");
        assert_eq!(
            pp("(deffunction ff (?a $?b) \"doc\" (bind ?a 1) (printout t ?a))"),
            "(deffunction MAIN::ff\n   (?a $?b)\n   \"doc\"\n   (bind ?a 1)\n   (printout t ?a))"
        );
        assert_eq!(
            pp("(deftemplate f \"c\" (slot x (type INTEGER) (default 3)) (multislot y))"),
            "(deftemplate MAIN::f \"c\"\n   (slot x (type INTEGER) (default 3))\n   (multislot y))"
        );
        assert_eq!(pp("(deffacts e)"), "(deffacts MAIN::e)");
        assert_eq!(
            laid_out("(deffunction ff (?a $?b) \"doc\" (bind ?a 1) (printout t ?a))"),
            "(deffunction MAIN::ff\n   (?a $?b)\n   \"doc\"\n   (bind ?a 1)\n   (printout t ?a)\n   )"
        );
    }

    #[test]
    fn an_echo_stops_where_clips_stopped_reading() {
        let text = "(defrule r (a) => (nosuch 1))";
        let form = &read_all(text).unwrap()[0];
        let place = Pos { line: 1, col: 19 };
        assert_eq!(
            echo(form, "MAIN", Echo::AtPlace, Some(place)),
            "(defrule MAIN::r\n   (a)\n   =>\n   (nosuch"
        );
        assert_eq!(
            echo(form, "MAIN", Echo::Token(place), None),
            "(defrule MAIN::r\n   (a)\n   =>\n   ("
        );
        let no_arrow = &read_all("(defrule r (a))").unwrap()[0];
        assert_eq!(
            echo(no_arrow, "MAIN", Echo::Whole, None),
            "(defrule MAIN::r\n   (a)\n   )"
        );
    }
}
