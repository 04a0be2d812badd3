//! Slot constraints: a deftemplate slot's `type`, `allowed-...`, `range` and
//! `cardinality` attributes, parsed and checked against each other and
//! against values as CLIPS 6.30 does (cstrnpsr.c, cstrnchk.c), and the value
//! CLIPS derives from them when a slot has no default (default.c).
//!
//! The rules, in CLIPS's terms:
//! - `type` names the types a slot takes; without it (or with `?VARIABLE`)
//!   every type. `allowed-symbols` and its siblings restrict the values of
//!   their own type only; `allowed-values` restricts every value.
//! - An attribute may appear once; `allowed-values` excludes the other
//!   `allowed-...`, `allowed-lexemes` excludes `allowed-symbols` and
//!   `allowed-strings`, `allowed-numbers` excludes `allowed-integers` and
//!   `allowed-floats`, and `range` excludes the numeric `allowed-...`.
//! - Once the slot is read, `type` must admit the types the other attributes
//!   name (CSTRNPSR1).
//! - A derived value is of the first type the slot takes among symbol,
//!   string, integer, float, instance name and the addresses of an
//!   instance, a fact and an external object (in that order): the first
//!   allowed value of that type, else for numbers the range's lower bound
//!   (then its upper), else `nil`, `""`, `0`, `0.0`, `[nil]`, or an address
//!   of nothing (`<Dummy Instance>`, `<Dummy Fact>`, `<Pointer-C-(nil)>`). A
//!   multislot derives its minimum cardinality's worth of that value.

use super::ast::Expr;
use super::engine::actions::MAX_MULTIFIELD;
use super::error::{Echo, Pos, Result, RuleError};
use super::lexer::{Atom, Sexp};
use super::value::{AddressKind, Value};

const SYMBOL: u16 = 1;
const STRING: u16 = 2;
const INTEGER: u16 = 4;
const FLOAT: u16 = 8;
const INSTANCE_NAME: u16 = 16;
const INSTANCE_ADDRESS: u16 = 32;
const FACT_ADDRESS: u16 = 64;
const EXTERNAL_ADDRESS: u16 = 128;
const MULTIFIELD: u16 = 256;
/// A function whose return type CLIPS does not declare.
const UNKNOWN: u16 = u16::MAX;

/// The constraints of one slot.
#[derive(Clone, Debug, Default)]
pub struct Constraints {
    /// The types the slot takes (bits); `None`: every type.
    types: Option<u16>,
    /// The types whose values must be among `allowed`.
    restricted: u16,
    /// `allowed-values`: every value must be among `allowed`.
    restrict_all: bool,
    allowed: Vec<Value>,
    /// `range`: numbers, `None` for an open end.
    min: Option<Value>,
    max: Option<Value>,
    /// `cardinality` of a multislot.
    min_fields: Option<i64>,
    max_fields: Option<i64>,
}

/// Which constraint a value breaks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Violation {
    Type,
    FunctionReturn,
    Allowed,
    Range,
    Cardinality,
}

/// The attributes read so far for one slot, so that a second one, or one that
/// excludes another, is refused.
#[derive(Default)]
pub struct Parsed {
    seen: Vec<&'static str>,
}

/// The attribute names [`Constraints::parse`] reads.
pub const ATTRIBUTES: [&str; 12] = [
    "type",
    "range",
    "cardinality",
    "allowed-symbols",
    "allowed-strings",
    "allowed-lexemes",
    "allowed-integers",
    "allowed-floats",
    "allowed-numbers",
    "allowed-instance-names",
    "allowed-classes",
    "allowed-values",
];

fn type_bits(name: &str) -> Option<u16> {
    Some(match name {
        "SYMBOL" => SYMBOL,
        "STRING" => STRING,
        "LEXEME" => SYMBOL | STRING,
        "INTEGER" => INTEGER,
        "FLOAT" => FLOAT,
        "NUMBER" => INTEGER | FLOAT,
        "INSTANCE-NAME" => INSTANCE_NAME,
        "INSTANCE-ADDRESS" => INSTANCE_ADDRESS,
        "INSTANCE" => INSTANCE_NAME | INSTANCE_ADDRESS,
        "EXTERNAL-ADDRESS" => EXTERNAL_ADDRESS,
        "FACT-ADDRESS" => FACT_ADDRESS,
        _ => return None,
    })
}

fn value_bits(v: &Value) -> u16 {
    match v {
        Value::Symbol(_) => SYMBOL,
        Value::Str(_) => STRING,
        Value::Int(_) => INTEGER,
        Value::Float(_) => FLOAT,
        Value::Fact(_) => FACT_ADDRESS,
        Value::Instance(_) => INSTANCE_NAME,
        Value::NullAddress(AddressKind::Instance) => INSTANCE_ADDRESS,
        Value::NullAddress(AddressKind::Fact) => FACT_ADDRESS,
        Value::NullAddress(AddressKind::External) => EXTERNAL_ADDRESS,
        Value::Multi(_) => MULTIFIELD,
        Value::Void => 0,
    }
}

/// The types of value a built-in returns, as CLIPS 6.30 declares them;
/// [`UNKNOWN`] for the functions it declares as returning anything, and for
/// deffunctions and generics.
fn return_bits(function: &str) -> u16 {
    match function {
        "+" | "-" | "*" | "/" | "abs" | "max" | "min" | "mod" => INTEGER | FLOAT,
        "**" | "acos" | "acosh" | "acot" | "acoth" | "acsc" | "acsch" | "asec" | "asech"
        | "asin" | "asinh" | "atan" | "atanh" | "cos" | "cosh" | "cot" | "coth" | "csc"
        | "csch" | "deg-grad" | "deg-rad" | "exp" | "float" | "grad-deg" | "log" | "log10"
        | "pi" | "rad-deg" | "sec" | "sech" | "sin" | "sinh" | "sqrt" | "tan" | "tanh" | "time" => {
            FLOAT
        }
        "div" | "integer" | "length" | "length$" | "random" | "round" | "setgen"
        | "str-compare" | "str-length" | "timetag" | "mem-used" | "get-char" => INTEGER,
        "format" | "get-region" | "implode$" | "str-implode" | "sub-string" => STRING,
        "str-cat" | "sym-cat" | "readline" | "lowcase" | "upcase" => SYMBOL | STRING,
        "gensym" | "gensym*" | "fact-relation" | "get-current-module" | "get-focus"
        | "get-strategy" | "set-strategy" | "pop-focus" | "set-current-module" | "eq" | "neq"
        | "=" | "<>" | "!=" | ">" | "<" | ">=" | "<=" | "and" | "or" | "not" | "numberp"
        | "integerp" | "floatp" | "symbolp" | "stringp" | "lexemep" | "wordp" | "multifieldp"
        | "sequencep" | "evenp" | "oddp" | "subsetp" | "fact-existp" | "any-factp" | "pointerp"
        | "print-region" | "toss" => SYMBOL,
        "create$"
        | "delete$"
        | "delete-member$"
        | "explode$"
        | "find-all-facts"
        | "find-fact"
        | "first$"
        | "get-fact-list"
        | "insert$"
        | "mv-append"
        | "mv-delete"
        | "mv-replace"
        | "mv-subseq"
        | "replace$"
        | "replace-member$"
        | "rest$"
        | "str-explode"
        | "subseq$"
        | "get-deftemplate-list"
        | "get-defrule-list"
        | "get-deffacts-list"
        | "get-deffunction-list"
        | "get-defglobal-list"
        | "get-defmodule-list"
        | "get-defgeneric-list"
        | "get-defmethod-list"
        | "get-focus-stack" => MULTIFIELD,
        _ => UNKNOWN,
    }
}

/// The argument codes of a built-in's restriction string as CLIPS 6.30
/// declares it to DefineFunction2, after the counts the arity holds: the
/// first is every argument's default, each next one the code of the argument
/// in its place (`*`: the default). The letters are CLIPS's (see
/// [`argument_code`]); "" for a built-in whose arguments are unrestricted.
fn argument_codes(function: &str) -> &'static str {
    match function {
        "sub-string" => "*iij",
        "nth" | "nth$" => "*im",
        "str-compare" => "*jji",
        "get-region" | "open" => "*k",
        "print-region" => "*wk",
        "insert$" => "*mi",
        "mv-delete" | "mv-replace" => "*im",
        "mv-subseq" => "*iim",
        "replace$" => "*mii",
        "subsetp" => "*mm",
        "member" | "member$" => "*um",
        "format" => "*us",
        "preview-generic" | "sort" | "unwatch" | "watch" => "*w",
        "undefmethod" => "*wg",
        "call-specific-method" | "ppdefmethod" => "*wi",
        "fact-slot-value" => "*zw",
        "evenp" | "oddp" | "random" | "run" | "seed" | "setgen" => "i",
        "delete$" | "subseq$" => "im",
        "lowcase" | "str-index" | "str-length" | "string-to-field" | "upcase" => "j",
        "build" | "eval" | "fetch" | "toss" => "k",
        "first$" | "implode$" | "str-implode" | "rest$" => "m",
        "!=" | "*" | "**" | "+" | "-" | "/" | "<" | "<=" | "<>" | "=" | ">" | ">=" | "abs"
        | "acos" | "acosh" | "acot" | "acoth" | "acsc" | "acsch" | "asec" | "asech" | "asin"
        | "asinh" | "atan" | "atanh" | "cos" | "cosh" | "cot" | "coth" | "csc" | "csch"
        | "deg-grad" | "deg-rad" | "div" | "exp" | "float" | "grad-deg" | "integer" | "log"
        | "log10" | "max" | "min" | "mod" | "rad-deg" | "round" | "sec" | "sech" | "sin"
        | "sinh" | "sqrt" | "tan" | "tanh" => "n",
        "length" | "length$" => "q",
        "check-syntax" | "explode$" | "str-explode" => "s",
        "agenda"
        | "focus"
        | "get-defmethod-list"
        | "get-fact-list"
        | "list-deffacts"
        | "list-defglobals"
        | "list-defmethods"
        | "list-defrules"
        | "list-deftemplates"
        | "matches"
        | "ppdeffacts"
        | "ppdeffunction"
        | "ppdefgeneric"
        | "ppdefglobal"
        | "ppdefrule"
        | "ppdeftemplate"
        | "set-current-module"
        | "set-strategy"
        | "symbol-to-instance-name"
        | "undefgeneric"
        | "get-deffacts-list"
        | "get-deffunction-list"
        | "get-defgeneric-list"
        | "get-defglobal-list"
        | "get-defrule-list"
        | "get-deftemplate-list"
        | "undefrule"
        | "undeffacts"
        | "undeffunction"
        | "undeftemplate" => "w",
        "fact-existp" | "fact-relation" | "fact-slot-names" | "retract" => "z",
        _ => "",
    }
}

/// The types a DefineFunction2 argument code admits, and CLIPS's words for
/// them; None for `u` and `*`, which admit any value.
fn argument_code(code: u8) -> Option<(u16, &'static str)> {
    Some(match code {
        b'd' | b'f' => (FLOAT, "float"),
        b'g' => (INTEGER | FLOAT | SYMBOL, "integer, float, or symbol"),
        b'i' | b'l' => (INTEGER, "integer"),
        b'j' => (
            SYMBOL | STRING | INSTANCE_NAME,
            "symbol, string, or instance name",
        ),
        b'k' => (SYMBOL | STRING, "symbol or string"),
        b'm' => (MULTIFIELD, "multifield"),
        b'n' => (INTEGER | FLOAT, "integer or float"),
        b'q' => (
            MULTIFIELD | SYMBOL | STRING,
            "multifield, symbol, or string",
        ),
        b's' => (STRING, "string"),
        b'w' => (SYMBOL, "symbol"),
        b'y' => (FACT_ADDRESS, "fact-address"),
        b'z' => (
            FACT_ADDRESS | INTEGER | SYMBOL,
            "fact-address, integer, or symbol",
        ),
        _ => return None,
    })
}

/// CLIPS's check of a built-in call's arguments as it reads the call: the
/// first argument (from 1) whose constant's type, or whose call's declared
/// return type, the function's restriction for that place cannot admit, and
/// the restriction's words. Variables and user functions may give anything,
/// so they always pass, as in CLIPS.
pub fn refused_argument(function: &str, args: &[Expr]) -> Option<(usize, &'static str)> {
    let codes = argument_codes(function).as_bytes();
    let (&default, places) = codes.split_first()?;
    for (k, arg) in args.iter().enumerate() {
        let code = match places.get(k) {
            Some(b'*') | None => default,
            Some(&c) => c,
        };
        let Some((_, words)) = argument_code(code) else {
            continue;
        };
        if !may_be(code, arg) {
            return Some((k + 1, words));
        }
    }
    None
}

/// Whether `arg` may be of the types that restriction `code` admits, as
/// CLIPS judges it when it reads the argument: by a constant's type or a
/// built-in's declared return type; anything else may be anything.
pub fn may_be(code: u8, arg: &Expr) -> bool {
    let Some((admits, _)) = argument_code(code) else {
        return true;
    };
    let gives = match arg {
        Expr::Const(v) => value_bits(v),
        Expr::Call(call) if !call.user => return_bits(&call.name),
        _ => UNKNOWN,
    };
    gives == UNKNOWN || gives == 0 || gives & admits != 0
}

fn syntax(pos: Pos, what: &str, echo: Echo) -> RuleError {
    RuleError::at(
        pos,
        "PRNTUTIL2",
        format!("Syntax Error:  Check appropriate syntax for {what}."),
    )
    .echo(echo)
}

/// CLIPS's error for an attribute that excludes one read before it.
fn not_with(pos: Pos, attribute: &str, other: &str) -> RuleError {
    RuleError::at(
        pos,
        "CSTRNPSR3",
        format!(
            "The {attribute} attribute cannot be used\nin conjunction with the {other} attribute."
        ),
    )
    .echo(Echo::Token(pos))
}

fn conflict(pos: Pos, other: &str) -> RuleError {
    RuleError::at(
        pos,
        "CSTRNPSR1",
        format!("The type attribute conflicts with the {other} attribute."),
    )
    .echo(Echo::Through(pos))
}

fn number(v: &Value) -> Option<f64> {
    v.as_number()
}

impl Constraints {
    /// Reads the attribute `attr` (`(name value...)`, `name` one of
    /// [`ATTRIBUTES`]) of a slot that is a multislot when `multi`.
    pub fn parse(&mut self, form: &Sexp, multi: bool, parsed: &mut Parsed) -> Result<()> {
        let attr = form.list().unwrap_or_default();
        let Some(head) = attr.first() else {
            return Ok(());
        };
        let list = form.pos();
        let name_pos = head.pos();
        let name = ATTRIBUTES
            .iter()
            .copied()
            .find(|a| Some(*a) == head.symbol())
            .unwrap_or("type");
        if parsed.seen.contains(&name) {
            return Err(RuleError::at(
                name_pos,
                "PRNTUTIL5",
                format!("The {name} attribute has already been parsed."),
            )
            .echo(Echo::Token(name_pos)));
        }
        let values = &attr[1..];
        let result = match name {
            "type" => self.parse_type(values, list),
            "range" | "cardinality" => {
                self.parse_bounds(name, values, multi, parsed, name_pos, list)
            }
            _ => self.parse_allowed(name, values, parsed, name_pos, list),
        };
        parsed.seen.push(name);
        result
    }

    fn parse_type(&mut self, values: &[Sexp], list: Pos) -> Result<()> {
        let mut types = 0u16;
        let mut variable = false;
        for v in values {
            let bad = || syntax(v.pos(), "type attribute", Echo::TokenSpace(v.pos()));
            match v {
                Sexp::Atom(Atom::Value(Value::Symbol(s)), _) => {
                    let bits = type_bits(s).ok_or_else(bad)?;
                    if variable || types & bits != 0 {
                        return Err(bad());
                    }
                    types |= bits;
                }
                Sexp::Atom(Atom::Var(s), _) if s == "VARIABLE" && types == 0 && !variable => {
                    variable = true;
                }
                _ => return Err(bad()),
            }
        }
        if types == 0 && !variable {
            return Err(syntax(list, "type attribute", Echo::Through(list)));
        }
        if types != 0 {
            self.types = Some(types);
        }
        Ok(())
    }

    fn parse_bounds(
        &mut self,
        name: &'static str,
        values: &[Sexp],
        multi: bool,
        parsed: &Parsed,
        name_pos: Pos,
        list: Pos,
    ) -> Result<()> {
        let range = name == "range";
        if !range && !multi {
            return Err(RuleError::at(
                name_pos,
                "CSTRNPSR5",
                "The cardinality attribute can only be used with multifield slots.",
            )
            .echo(Echo::Token(name_pos)));
        }
        if range {
            let numeric = [
                "allowed-values",
                "allowed-integers",
                "allowed-floats",
                "allowed-numbers",
            ];
            if let Some(other) = numeric.iter().find(|a| parsed.seen.contains(a)) {
                return Err(not_with(name_pos, "range", other));
            }
        }
        let what = format!("{name} attribute");
        let bound = |v: Option<&Sexp>| -> Result<Option<Value>> {
            match v {
                Some(Sexp::Atom(Atom::Value(n @ Value::Int(_)), _)) => Ok(Some(n.clone())),
                Some(Sexp::Atom(Atom::Value(n @ Value::Float(_)), _)) if range => {
                    Ok(Some(n.clone()))
                }
                Some(Sexp::Atom(Atom::Var(s), _)) if s == "VARIABLE" => Ok(None),
                Some(other) => Err(syntax(other.pos(), &what, Echo::Token(other.pos()))),
                None => Err(syntax(list, &what, Echo::Through(list))),
            }
        };
        let low = bound(values.first())?;
        let high = bound(values.get(1))?;
        if let Some(extra) = values.get(2) {
            return Err(syntax(
                extra.pos(),
                "range attribute",
                Echo::Token(extra.pos()),
            ));
        }
        if let (Some(l), Some(h)) = (
            low.as_ref().and_then(number),
            high.as_ref().and_then(number),
        ) {
            if l > h {
                let what = if range { "range" } else { "cardinality" };
                return Err(RuleError::at(
                    name_pos,
                    "CSTRNPSR2",
                    format!(
                        "Minimum {what} value must be less than\nor equal to the maximum {what} value"
                    ),
                )
                .echo(Echo::Through(list)));
            }
        }
        if range {
            self.min = low;
            self.max = high;
        } else {
            let count = |v: Option<Value>| match v {
                Some(Value::Int(n)) => Some(n),
                _ => None,
            };
            self.min_fields = count(low);
            self.max_fields = count(high);
        }
        Ok(())
    }

    fn parse_allowed(
        &mut self,
        name: &'static str,
        values: &[Sexp],
        parsed: &Parsed,
        name_pos: Pos,
        list: Pos,
    ) -> Result<()> {
        let seen = |a: &str| parsed.seen.contains(&a);
        let numeric = matches!(
            name,
            "allowed-values" | "allowed-numbers" | "allowed-integers" | "allowed-floats"
        );
        if numeric && seen("range") {
            return Err(not_with(name_pos, name, "range"));
        }
        if name != "allowed-values" && seen("allowed-values") {
            return Err(not_with(name_pos, name, "allowed-values"));
        }
        // An attribute that covers others refuses them, and they it; CLIPS
        // names allowed-numbers without its "s" in the second case.
        for (whole, parts, named) in [
            (
                "allowed-numbers",
                ["allowed-floats", "allowed-integers"],
                "allowed-number",
            ),
            (
                "allowed-lexemes",
                ["allowed-symbols", "allowed-strings"],
                "allowed-lexemes",
            ),
        ] {
            if name == whole {
                if let Some(other) = parts.into_iter().find(|a| seen(a)) {
                    return Err(not_with(name_pos, name, other));
                }
            }
            if parts.contains(&name) && seen(whole) {
                return Err(not_with(name_pos, name, named));
            }
        }
        // The types the attribute restricts; None for allowed-values (all).
        let kind: Option<u16> = match name {
            "allowed-symbols" => Some(SYMBOL),
            "allowed-strings" => Some(STRING),
            "allowed-lexemes" => Some(SYMBOL | STRING),
            "allowed-integers" => Some(INTEGER),
            "allowed-floats" => Some(FLOAT),
            "allowed-numbers" => Some(INTEGER | FLOAT),
            "allowed-instance-names" => Some(INSTANCE_NAME),
            "allowed-classes" => Some(SYMBOL),
            _ => None,
        };
        let what = format!("{name} attribute");
        let mut constant = false;
        let mut variable = false;
        let mut listed = Vec::new();
        for v in values {
            match v {
                Sexp::Atom(Atom::Value(c), _) if !matches!(c, Value::Multi(_)) => {
                    if kind.is_some_and(|k| k & value_bits(c) == 0) {
                        return Err(RuleError::at(
                            v.pos(),
                            "CSTRNPSR4",
                            format!(
                                "Value does not match the expected type for the {name} attribute"
                            ),
                        )
                        .echo(Echo::TokenSpace(v.pos())));
                    }
                    constant = true;
                    listed.push(c.clone());
                }
                Sexp::Atom(Atom::Var(s), _) if s == "VARIABLE" => variable = true,
                _ => return Err(syntax(v.pos(), &what, Echo::Token(v.pos()))),
            }
            if constant && variable {
                return Err(syntax(v.pos(), &what, Echo::Token(v.pos())));
            }
        }
        if !constant && !variable {
            return Err(syntax(list, &what, Echo::Through(list)));
        }
        if name == "allowed-classes" || variable {
            // Classes are COOL's; `?VARIABLE` lifts the restriction.
            return Ok(());
        }
        match kind {
            Some(k) => self.restricted |= k,
            None => self.restrict_all = true,
        }
        self.allowed.extend(listed);
        Ok(())
    }

    /// CLIPS's check, once a slot is read, that its `type` admits what its
    /// other attributes name. `slot` places the error.
    pub fn check_conflicts(&self, slot: Pos) -> Result<()> {
        let Some(types) = self.types else {
            return Ok(());
        };
        let checks: [(u16, u16, &str); 4] = [
            (SYMBOL, SYMBOL, "allowed-symbols"),
            (STRING, STRING, "allowed-strings"),
            (INTEGER, INTEGER, "allowed-integers/numbers"),
            (FLOAT, FLOAT, "allowed-floats/numbers"),
        ];
        if let Some((_, _, what)) = checks.iter().find(|(restriction, needs, _)| {
            self.restricted & restriction != 0 && types & needs == 0
        }) {
            return Err(conflict(slot, what));
        }
        if self.restricted & INSTANCE_NAME != 0 && types & INSTANCE_NAME == 0 {
            return Err(conflict(slot, "allowed-instance-names"));
        }
        if self.restrict_all && self.allowed.iter().any(|v| self.check_field(v).is_some()) {
            return Err(conflict(slot, "allowed-values"));
        }
        for bound in [&self.max, &self.min].into_iter().flatten() {
            if types & value_bits(bound) == 0 {
                return Err(conflict(slot, "range"));
            }
        }
        Ok(())
    }

    /// The constraint one field breaks, if any: type, then allowed values,
    /// then range, in CLIPS's order.
    pub fn check_field(&self, v: &Value) -> Option<Violation> {
        let bits = value_bits(v);
        if bits == 0 || self.types.is_some_and(|t| t & bits == 0) {
            return Some(Violation::Type);
        }
        let restricted = (self.restrict_all || self.restricted & bits != 0)
            && bits & (SYMBOL | STRING | INTEGER | FLOAT) != 0;
        if restricted && !self.allowed.contains(v) {
            return Some(Violation::Allowed);
        }
        if let Some(x) = number(v) {
            let below = self.min.as_ref().and_then(number).is_some_and(|lo| x < lo);
            let above = self.max.as_ref().and_then(number).is_some_and(|hi| x > hi);
            if below || above {
                return Some(Violation::Range);
            }
        }
        None
    }

    /// Whether `n` fields satisfy the cardinality.
    fn holds_fields(&self, n: usize) -> bool {
        let n = n as i64;
        self.min_fields.is_none_or(|lo| n >= lo) && self.max_fields.is_none_or(|hi| n <= hi)
    }

    /// The constraint a slot's value breaks (a multislot's: its cardinality,
    /// then each field), if any.
    pub fn check(&self, value: &Value) -> Option<Violation> {
        match value {
            Value::Multi(items) => {
                if !self.holds_fields(items.len()) {
                    return Some(Violation::Cardinality);
                }
                items.iter().find_map(|v| self.check_field(v))
            }
            v => self.check_field(v),
        }
    }

    /// CLIPS's check of a default's expressions: how many values they can
    /// give against the cardinality, then each constant's value and each
    /// call's declared return type.
    pub fn check_default(&self, exprs: &[Expr]) -> Option<Violation> {
        let mut least = 0usize;
        let mut unbounded = false;
        for e in exprs {
            match e {
                Expr::Const(_) => least += 1,
                Expr::Call(call) if !call.user => match return_bits(&call.name) {
                    MULTIFIELD | UNKNOWN => unbounded = true,
                    _ => least += 1,
                },
                _ => unbounded = true,
            }
        }
        let most = (!unbounded).then_some(least as i64);
        let too_few = most.is_some_and(|most| self.min_fields.is_some_and(|lo| most < lo));
        let too_many = self.max_fields.is_some_and(|hi| least as i64 > hi);
        if too_few || too_many {
            return Some(Violation::Cardinality);
        }
        for e in exprs {
            match e {
                Expr::Const(v) => {
                    if let Some(violation) = self.check_field(v) {
                        return Some(violation);
                    }
                }
                Expr::Call(call) if !call.user => {
                    let returns = return_bits(&call.name);
                    let admitted = match self.types {
                        None => true,
                        Some(t) => returns == UNKNOWN || t & returns != 0 || returns == MULTIFIELD,
                    };
                    if !admitted {
                        return Some(Violation::FunctionReturn);
                    }
                }
                _ => {}
            }
        }
        None
    }

    /// Whether a single-field slot's default expression can only give a
    /// multifield (a call of `create$` and the like).
    pub fn only_multifield(e: &Expr) -> bool {
        matches!(e, Expr::Call(call) if !call.user && return_bits(&call.name) == MULTIFIELD)
    }

    /// How CLIPS ends a violation's message, after "does not ...": the
    /// constraint's words and the slot's name.
    pub fn explain(&self, violation: Violation, slot: &str) -> String {
        let what = match violation {
            Violation::Type | Violation::FunctionReturn => {
                "does not match the allowed types".to_string()
            }
            Violation::Allowed => "does not match the allowed values".to_string(),
            Violation::Cardinality => "does not satisfy the cardinality restrictions".to_string(),
            Violation::Range => {
                let end = |b: &Option<Value>, open: &str| match b {
                    Some(v) => v.written().to_string(),
                    None => open.to_string(),
                };
                format!(
                    "does not fall in the allowed range {} to {}",
                    end(&self.min, "-oo"),
                    end(&self.max, "+oo")
                )
            }
        };
        format!("{what} for slot {slot}.")
    }

    /// The value CLIPS derives for a slot without a default (see the module
    /// comment).
    pub fn derived(&self, multi: bool) -> Result<Value> {
        let types = self.types.unwrap_or(u16::MAX);
        let first_allowed =
            |bits: u16| self.allowed.iter().find(|v| value_bits(v) == bits).cloned();
        let bound = || self.min.clone().or_else(|| self.max.clone());
        let value = if types & SYMBOL != 0 {
            first_allowed(SYMBOL).unwrap_or_else(|| Value::sym("nil"))
        } else if types & STRING != 0 {
            first_allowed(STRING).unwrap_or_else(|| Value::string(""))
        } else if types & INTEGER != 0 {
            first_allowed(INTEGER).unwrap_or_else(|| match bound() {
                Some(Value::Float(x)) => Value::Int(x as i64),
                Some(v @ Value::Int(_)) => v,
                _ => Value::Int(0),
            })
        } else if types & FLOAT != 0 {
            first_allowed(FLOAT).unwrap_or_else(|| match bound() {
                Some(Value::Int(i)) => Value::Float(i as f64),
                Some(v @ Value::Float(_)) => v,
                _ => Value::Float(0.0),
            })
        } else if types & INSTANCE_NAME != 0 {
            Value::Instance("nil".into())
        } else if types & INSTANCE_ADDRESS != 0 {
            Value::NullAddress(AddressKind::Instance)
        } else if types & FACT_ADDRESS != 0 {
            Value::NullAddress(AddressKind::Fact)
        } else if types & EXTERNAL_ADDRESS != 0 {
            Value::NullAddress(AddressKind::External)
        } else {
            Value::sym("nil")
        };
        if !multi {
            return Ok(value);
        }
        // The minimum cardinality is as many copies; a minimum beyond what a
        // value may hold is refused rather than cut short.
        let count = self.min_fields.unwrap_or(0).max(0);
        if count > MAX_MULTIFIELD as i64 {
            return Err(RuleError::new(
                "TMPLTDEF1",
                format!(
                    "the derived default of {count} fields (the minimum cardinality) is more than the {MAX_MULTIFIELD} a value may hold"
                ),
            ));
        }
        Ok(Value::multi(vec![value; count as usize]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rules::lexer::read_all;

    fn slot(text: &str, multi: bool) -> Result<Constraints> {
        let forms = read_all(text).expect("reads");
        let mut c = Constraints::default();
        let mut parsed = Parsed::default();
        for form in &forms {
            c.parse(form, multi, &mut parsed)?;
        }
        c.check_conflicts(forms[0].pos())?;
        Ok(c)
    }

    #[test]
    fn derived_values_follow_the_type_order_and_the_bounds() {
        // CLIPS 6.30 derives these (tests/rules/probes/slot-attributes.clp shows them).
        let cases = [
            ("(type INTEGER) (range ?VARIABLE 43)", false, "43"),
            ("(type FLOAT) (range 9.8 20.1)", false, "9.8"),
            ("(type INTEGER) (allowed-integers 3 4 5)", false, "3"),
            ("(allowed-values 1 2)", false, "nil"),
            ("(type STRING NUMBER)", false, "\"\""),
            ("(type NUMBER)", false, "0"),
            ("(cardinality 3 5) (allowed-symbols a b c)", true, "(a a a)"),
            (
                "(cardinality 3 5) (type INTEGER) (range 8 9)",
                true,
                "(8 8 8)",
            ),
            ("(cardinality ?VARIABLE 5)", true, "()"),
            // tests/rules/probes/instance-names.clp shows these.
            ("(type INSTANCE FACT-ADDRESS)", false, "[nil]"),
            (
                "(type INSTANCE-ADDRESS FACT-ADDRESS)",
                false,
                "<Dummy Instance>",
            ),
            (
                "(type FACT-ADDRESS EXTERNAL-ADDRESS)",
                false,
                "<Dummy Fact>",
            ),
            ("(type EXTERNAL-ADDRESS)", false, "<Pointer-C-(nil)>"),
        ];
        for (text, multi, derived) in cases {
            let c = slot(text, multi).expect(text);
            assert_eq!(
                c.derived(multi).unwrap().written().to_string(),
                derived,
                "{text}"
            );
        }
    }

    #[test]
    fn attributes_that_exclude_each_other_are_refused_with_clipss_ids() {
        let cases = [
            ("(type SYMBOL) (allowed-integers 1)", false, "CSTRNPSR1"),
            ("(type INTEGER) (range 3.5 ?VARIABLE)", false, "CSTRNPSR1"),
            ("(type SYMBOL) (allowed-values 1 a)", false, "CSTRNPSR1"),
            (
                "(allowed-symbols a) (allowed-lexemes b)",
                false,
                "CSTRNPSR3",
            ),
            ("(range 1 2) (allowed-integers 1)", false, "CSTRNPSR3"),
            ("(type SYMBOL) (type SYMBOL)", false, "PRNTUTIL5"),
            ("(cardinality 1 2)", false, "CSTRNPSR5"),
            ("(range 5 1)", false, "CSTRNPSR2"),
            ("(allowed-integers a)", false, "CSTRNPSR4"),
            ("(type SYMBOL SYMBOL)", false, "PRNTUTIL2"),
            ("(type ?VARIABLE SYMBOL)", false, "PRNTUTIL2"),
            ("(type INTEGERFLOAT)", false, "PRNTUTIL2"),
            ("(type)", false, "PRNTUTIL2"),
            ("(range 1)", false, "PRNTUTIL2"),
            ("(allowed-symbols)", false, "PRNTUTIL2"),
        ];
        for (text, multi, id) in cases {
            let e = slot(text, multi).expect_err(text);
            assert_eq!(e.id, id, "{text}: {}", e.message);
        }
    }

    #[test]
    fn values_break_type_then_allowed_then_range() {
        let c = slot(
            "(type INTEGER SYMBOL) (allowed-symbols a) (range 1 5)",
            false,
        )
        .unwrap();
        assert_eq!(c.check_field(&Value::string("s")), Some(Violation::Type));
        assert_eq!(c.check_field(&Value::sym("b")), Some(Violation::Allowed));
        assert_eq!(c.check_field(&Value::Int(7)), Some(Violation::Range));
        assert_eq!(c.check_field(&Value::Int(3)), None);
        assert_eq!(c.check_field(&Value::sym("a")), None);
        let m = slot("(cardinality 1 2)", true).unwrap();
        assert_eq!(m.check(&Value::multi(vec![])), Some(Violation::Cardinality));
        assert_eq!(m.check(&Value::multi(vec![Value::Int(1)])), None);
        assert_eq!(
            c.explain(Violation::Range, "x"),
            "does not fall in the allowed range 1 to 5 for slot x."
        );
    }
}
