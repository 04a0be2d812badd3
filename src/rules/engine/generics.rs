//! CLIPS's generic functions: `defgeneric`, `defmethod`, and the dispatch that
//! runs, for each call, the applicable method of highest precedence
//! (`call-next-method` runs the next one).
//!
//! A method's parameters are restricted by types and by a query. Types are
//! COOL's system classes, as in the CLIPS 6.30 that Debian builds (with COOL):
//! a value's class is INTEGER, FLOAT, SYMBOL, STRING, MULTIFIELD or
//! FACT-ADDRESS, and a restriction naming a superclass (NUMBER, LEXEME,
//! PRIMITIVE, OBJECT...) takes its subclasses. The methods of a generic are
//! kept in precedence order, computed as CLIPS computes it when a method is
//! added (genrcpsr.c): parameter by parameter from the left, a regular one
//! before a wildcard, a subclass before its superclass, a query before none;
//! then more regular parameters first, and no wildcard before a wildcard;
//! restrictions that differ otherwise put the newer method after the older.
//!
//! A generic named after a built-in function overloads it: the built-in
//! becomes the implicit method `#SYS1`, ranked among the others by its own
//! restrictions. CLIPS derives those from each function's argument types; the
//! table in [`system_types`] has them for the functions programs overload
//! (arithmetic, comparisons, the string and multifield functions), and other
//! built-ins take any type. Calls compiled before the generic existed go on
//! calling the built-in, as in CLIPS, where a call is bound when it is read.

use std::rc::Rc;

use rustc_hash::FxHashMap;

use super::actions::wildcard_arguments;
use super::{split_name, Engine};
use crate::rules::ast::{Arity, Expr};
use crate::rules::error::{Echo, Phase, Pos, RuleError, Unwound};
use crate::rules::lexer::{Atom, Sexp};
use crate::rules::parser::{self, Scope};
use crate::rules::value::{AddressKind, Value};

type Result<T> = std::result::Result<T, RuleError>;

/// COOL's system classes, the types a method's parameter may name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Class {
    Object,
    Primitive,
    Number,
    Integer,
    Float,
    Lexeme,
    Symbol,
    String,
    Multifield,
    Address,
    ExternalAddress,
    FactAddress,
    InstanceAddress,
    Instance,
    InstanceName,
    User,
    InitialObject,
}

const CLASSES: &[(Class, &str, &[Class])] = &[
    (Class::Object, "OBJECT", &[]),
    (Class::Primitive, "PRIMITIVE", &[Class::Object]),
    (Class::Number, "NUMBER", &[Class::Primitive]),
    (Class::Integer, "INTEGER", &[Class::Number]),
    (Class::Float, "FLOAT", &[Class::Number]),
    (Class::Lexeme, "LEXEME", &[Class::Primitive]),
    (Class::Symbol, "SYMBOL", &[Class::Lexeme]),
    (Class::String, "STRING", &[Class::Lexeme]),
    (Class::Multifield, "MULTIFIELD", &[Class::Primitive]),
    (Class::Address, "ADDRESS", &[Class::Primitive]),
    (
        Class::ExternalAddress,
        "EXTERNAL-ADDRESS",
        &[Class::Address],
    ),
    (Class::FactAddress, "FACT-ADDRESS", &[Class::Address]),
    (
        Class::InstanceAddress,
        "INSTANCE-ADDRESS",
        &[Class::Instance, Class::Address],
    ),
    (Class::Instance, "INSTANCE", &[Class::Primitive]),
    (Class::InstanceName, "INSTANCE-NAME", &[Class::Instance]),
    (Class::User, "USER", &[Class::Object]),
    (Class::InitialObject, "INITIAL-OBJECT", &[Class::User]),
];

impl Class {
    fn named(name: &str) -> Option<Class> {
        CLASSES.iter().find(|c| c.1 == name).map(|c| c.0)
    }

    pub fn name(self) -> &'static str {
        CLASSES.iter().find(|c| c.0 == self).map_or("", |c| c.1)
    }

    fn direct_superclasses(self) -> &'static [Class] {
        CLASSES.iter().find(|c| c.0 == self).map_or(&[], |c| c.2)
    }

    /// Whether `ancestor` is a superclass of this class, directly or not (the
    /// hierarchy is four deep, so the recursion is bounded).
    fn has_superclass(self, ancestor: Class) -> bool {
        self.direct_superclasses()
            .iter()
            .any(|&s| s == ancestor || s.has_superclass(ancestor))
    }

    fn of(value: &Value) -> Class {
        match value {
            Value::Int(_) => Class::Integer,
            Value::Float(_) => Class::Float,
            Value::Str(_) => Class::String,
            Value::Multi(_) => Class::Multifield,
            Value::Fact(_) => Class::FactAddress,
            Value::Instance(_) => Class::InstanceName,
            Value::NullAddress(AddressKind::Instance) => Class::InstanceAddress,
            Value::NullAddress(AddressKind::Fact) => Class::FactAddress,
            Value::NullAddress(AddressKind::External) => Class::ExternalAddress,
            Value::Symbol(_) | Value::Void => Class::Symbol,
        }
    }

    fn admits(self, value: &Value) -> bool {
        let class = Class::of(value);
        class == self || class.has_superclass(self)
    }
}

/// What one parameter of a method takes.
#[derive(Clone, Debug)]
pub struct Restriction {
    /// Empty: any type.
    pub types: Vec<Class>,
    pub query: Option<Query>,
}

#[derive(Clone, Debug)]
pub enum Query {
    /// A query the program wrote, with its text (two methods with different
    /// queries are different methods).
    Written(Expr, String),
    /// An implicit method's bound on its wildcard: at most this many arguments
    /// after the regular ones.
    AtMost(usize),
}

impl Query {
    fn same(&self, other: &Query) -> bool {
        match (self, other) {
            (Query::Written(_, a), Query::Written(_, b)) => a == b,
            (Query::AtMost(a), Query::AtMost(b)) => a == b,
            _ => false,
        }
    }
}

#[derive(Debug)]
pub struct Method {
    pub index: u32,
    /// The built-in function this generic overloads (`#SYS1`).
    pub system: bool,
    /// One per parameter, the wildcard's last.
    pub restrictions: Vec<Restriction>,
    pub wildcard: bool,
    /// Frame slots the body needs: parameters, then its own variables.
    pub frame: usize,
    pub body: Vec<Expr>,
    /// What `ppdefmethod` prints.
    pub pretty: String,
}

impl Method {
    fn regular(&self) -> usize {
        self.restrictions.len() - usize::from(self.wildcard)
    }

    /// The method as `list-defmethods` prints it after the generic's name.
    fn synopsis(&self) -> String {
        let mut text = format!(
            "#{}{:<2} ",
            if self.system { "SYS" } else { "" },
            self.index
        );
        let n = self.restrictions.len();
        for (j, r) in self.restrictions.iter().enumerate() {
            let last = j + 1 == n;
            if last && self.wildcard {
                if r.types.is_empty() && r.query.is_none() {
                    text += "$?";
                    break;
                }
                text += "($? ";
            } else {
                text += "(";
            }
            let types: Vec<&str> = r.types.iter().map(|t| t.name()).collect();
            text += &types.join(" ");
            if r.query.is_some() {
                if !r.types.is_empty() {
                    text += " ";
                }
                text += "<qry>";
            }
            text += ")";
            if !last {
                text += " ";
            }
        }
        text.trim_end().to_string()
    }
}

#[derive(Clone, Debug)]
pub struct Generic {
    pub name: Rc<str>,
    pub module: usize,
    /// In precedence order.
    pub methods: Vec<Rc<Method>>,
    next_index: u32,
    /// What `ppdefgeneric` prints.
    pub pretty: String,
}

/// The defined generics, and the methods running.
#[derive(Default)]
pub struct Generics {
    by_name: FxHashMap<Rc<str>, Rc<Generic>>,
    /// CLIPS's list order: a generic moves to the end when it is redefined
    /// or gains a method.
    order: Vec<Rc<str>>,
    /// The methods running, innermost last: what `call-next-method` continues.
    running: Vec<Running>,
}

struct Running {
    generic: Rc<Generic>,
    position: usize,
    args: Rc<[Value]>,
}

impl Generics {
    pub fn get(&self, name: &str) -> Option<&Rc<Generic>> {
        self.by_name.get(name)
    }

    pub fn names(&self) -> impl Iterator<Item = &Rc<str>> {
        self.order.iter()
    }

    fn touch(&mut self, name: &Rc<str>) {
        self.order.retain(|n| n != name);
        self.order.push(name.clone());
    }

    /// CLIPS's refusal to change a generic while one of its methods runs.
    fn unchanging(&self, name: &str) -> Result<()> {
        if self.running.iter().any(|r| &*r.generic.name == name) {
            let mut e = RuleError::new(
                "GENRCFUN1",
                format!(
                    "Defgeneric {name} cannot be modified while one of its methods is executing."
                ),
            );
            e.phase = Phase::Counted;
            return Err(e);
        }
        Ok(())
    }

    /// The generics `name` names (`*`: all of them), or `missing`'s error.
    fn named(&self, name: &str, missing: impl FnOnce() -> RuleError) -> Result<Vec<Rc<str>>> {
        if name == "*" {
            return Ok(self.order.clone());
        }
        match self.get(split_name(name).1) {
            Some(g) => Ok(vec![g.name.clone()]),
            None => Err(missing()),
        }
    }
}

/// How two methods' restrictions rank (CLIPS's RestrictionsCompare).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Rank {
    Higher,
    Identical,
    Lower,
}

/// Where `new` ranks against `old`.
fn compare(new: &Method, old: &Method) -> Rank {
    let (n, m) = (new.restrictions.len(), old.restrictions.len());
    let mut differ = false;
    for i in 0..n.min(m) {
        // A wildcard ranks below a regular parameter, whatever its types.
        if i + 1 == n && new.wildcard && !old.wildcard {
            return Rank::Lower;
        }
        if i + 1 == m && !new.wildcard && old.wildcard {
            return Rank::Higher;
        }
        let (r1, r2) = (&new.restrictions[i], &old.restrictions[i]);
        let rank = compare_types(&r1.types, &r2.types);
        if rank != Rank::Identical {
            return rank;
        }
        match (&r1.query, &r2.query) {
            (None, Some(_)) => return Rank::Lower,
            (Some(_), None) => return Rank::Higher,
            (Some(a), Some(b)) if !a.same(b) => differ = true,
            _ => {}
        }
    }
    if n == m {
        return if differ { Rank::Lower } else { Rank::Identical };
    }
    // More regular parameters rank higher. CLIPS 6.30 tests that condition
    // twice where the second test should be the reverse (genrcpsr.c), so fewer
    // regular parameters never rank lower on that count: the wildcard test
    // decides. Followed, because it decides which method runs: a method
    // `(?r NUMBER)` added after `(?w NUMBER) (?h NUMBER)` goes before it, and
    // so never meets an identical `(?r NUMBER)` after it, which it then does
    // not replace.
    if new.regular() > old.regular() {
        return Rank::Higher;
    }
    if new.wildcard {
        Rank::Lower
    } else {
        Rank::Higher
    }
}

/// CLIPS's TypeListCompare: the first pair of related classes decides; then the
/// shorter list; lists that differ otherwise rank the newer lower.
fn compare_types(t1: &[Class], t2: &[Class]) -> Rank {
    match (t1.is_empty(), t2.is_empty()) {
        (true, true) => return Rank::Identical,
        (true, false) => return Rank::Lower,
        (false, true) => return Rank::Higher,
        _ => {}
    }
    let mut differ = false;
    for (a, b) in t1.iter().zip(t2) {
        if a != b {
            differ = true;
            if a.has_superclass(*b) {
                return Rank::Higher;
            }
            if b.has_superclass(*a) {
                return Rank::Lower;
            }
        }
    }
    if t1.len() < t2.len() {
        Rank::Higher
    } else if t1.len() > t2.len() || differ {
        Rank::Lower
    } else {
        Rank::Identical
    }
}

/// Where a method with these restrictions goes: the identical method's
/// position, or the position to insert it at.
fn place(generic: &Generic, method: &Method) -> std::result::Result<usize, usize> {
    for (i, old) in generic.methods.iter().enumerate() {
        match compare(method, old) {
            Rank::Identical => return Ok(i),
            Rank::Higher => return Err(i),
            Rank::Lower => {}
        }
    }
    Err(generic.methods.len())
}

/// The system functions asmplan compiles itself, which CLIPS does not let a
/// generic overload either (they parse their arguments their own way).
const NOT_OVERLOADABLE: &[&str] = &[
    "if",
    "while",
    "loop-for-count",
    "progn$",
    "foreach",
    "switch",
    "bind",
    "assert",
    "modify",
    "duplicate",
    "any-factp",
    "find-fact",
    "find-all-facts",
    "do-for-fact",
    "do-for-all-facts",
    "delayed-do-for-all-facts",
];

/// The argument types of a built-in's implicit method: each regular argument's
/// and the wildcard's, as CLIPS declares them (see the module comment).
fn system_types(name: &str) -> (&'static [Class], Vec<Class>) {
    use Class::*;
    match name {
        "+" | "-" | "*" | "/" | "div" | "max" | "min" | "<" | ">" | "<=" | ">=" | "=" | "<>"
        | "abs" | "integer" | "float" | "sqrt" | "mod" | "**" | "exp" | "log" | "log10"
        | "round" | "sin" | "cos" | "tan" | "asin" | "acos" | "atan" | "deg-rad" | "rad-deg"
        | "pi" => (&[], vec![Number]),
        "nth$" => (&[Integer, Multifield], vec![]),
        "length$" => (&[], vec![Multifield, Lexeme]),
        "str-length" | "upcase" | "lowcase" => (&[], vec![InstanceName, Lexeme]),
        _ => (&[], vec![]),
    }
}

/// The implicit method of the built-in `name` with `arity`, as CLIPS's
/// FormMethodsFromRestrictions makes it when every argument has one type list:
/// the regular arguments, then a wildcard (bounded by a query when the
/// built-in takes at most so many) when the count may vary.
fn system_method(name: &str, arity: Arity) -> Method {
    let (min, max) = match arity {
        Arity::Exactly(k) => (k, Some(k)),
        Arity::AtLeast(k) => (k, None),
        Arity::Between(lo, hi) => (lo, Some(hi)),
        Arity::Own => (0, None),
    };
    let (positional, default) = system_types(name);
    // Without positional types every argument takes the default's.
    let types_at = |i: usize| -> Vec<Class> {
        if positional.is_empty() {
            default.clone()
        } else {
            positional.get(i).map(|c| vec![*c]).unwrap_or_default()
        }
    };
    let mut restrictions: Vec<Restriction> = (0..min)
        .map(|i| Restriction {
            types: types_at(i),
            query: None,
        })
        .collect();
    let wildcard = max != Some(min);
    if wildcard {
        restrictions.push(Restriction {
            types: default.clone(),
            query: max.map(|hi| Query::AtMost(hi - min)),
        });
    }
    Method {
        index: 1,
        system: true,
        restrictions,
        wildcard,
        frame: 0,
        body: Vec::new(),
        pretty: String::new(),
    }
}

/// What CLIPS names a method in the trail of an error that stopped it.
fn halted(generic: &str, index: u32) -> Unwound {
    Unwound::Halted(format!("generic function {generic} method #{index}"))
}

fn contains_bind(form: &Sexp) -> bool {
    match form {
        Sexp::List(items, _) => {
            items.first().and_then(Sexp::symbol) == Some("bind") || items.iter().any(contains_bind)
        }
        Sexp::Atom(..) => false,
    }
}

impl Engine {
    /// Reports and checks a generic's name as CLIPS does before it defines
    /// anything under it.
    fn valid_generic_name(&self, name: &str, pos: Pos) -> Result<()> {
        if super::is_construct(name) {
            return Err(parse_error(
                pos,
                "GENRCPSR3",
                "Defgenerics are not allowed to replace constructs.",
            ));
        }
        if self.functions.contains_key(name) {
            return Err(parse_error(
                pos,
                "GENRCPSR5",
                "Defgenerics are not allowed to replace deffunctions.",
            ));
        }
        self.generics.unchanging(name).map_err(|e| e.or_at(pos))?;
        if NOT_OVERLOADABLE.contains(&name) || name == "and" || name == "or" {
            return Err(parse_error(
                pos,
                "GENRCPSR16",
                format!("The system function {name} cannot be overloaded."),
            ));
        }
        Ok(())
    }

    /// The generic of this name, made (with the implicit method of the built-in
    /// it overloads) if new; it moves to the end of the list either way.
    fn add_generic(&mut self, name: &Rc<str>) {
        let new = !self.generics.by_name.contains_key(name);
        if new {
            let methods = match super::functions::builtin_arity(name) {
                Some(arity) => vec![Rc::new(system_method(name, arity))],
                None => Vec::new(),
            };
            let module = self.templates.modules[self.templates.current].name.clone();
            self.generics.by_name.insert(
                name.clone(),
                Rc::new(Generic {
                    name: name.clone(),
                    module: self.templates.current,
                    next_index: 1 + methods.len() as u32,
                    methods,
                    pretty: format!("(defgeneric {module}::{name})"),
                }),
            );
        }
        self.generics.touch(name);
    }

    fn drop_generic(&mut self, name: &str) {
        self.generics.by_name.remove(name);
        self.generics.order.retain(|n| &**n != name);
    }

    /// `(defgeneric name ["comment"])`.
    pub(crate) fn define_generic(&mut self, items: &[Sexp], pos: Pos) -> Result<()> {
        // The construct's name is a symbol: `construct` has checked it.
        let name_form = &items[1];
        let name = split_name(name_form.symbol().unwrap_or_default()).1;
        let redefining = self.generics.by_name.contains_key(name);
        self.echo_construct("defgeneric", name, redefining, "");
        self.valid_generic_name(name, pos)
            .map_err(|e| e.echo(Echo::Whole))?;
        let mut rest = &items[2..];
        if let Some(Sexp::Atom(Atom::Value(Value::Str(_)), _)) = rest.first() {
            rest = &rest[1..];
        }
        if let Some(extra) = rest.first() {
            return Err(parse_error(
                extra.pos(),
                "GENRCPSR1",
                "Expected ')' to complete defgeneric.",
            )
            .echo(Echo::Token(extra.pos())));
        }
        if self.checking_only {
            return Ok(());
        }
        let name: Rc<str> = Rc::from(name);
        self.add_generic(&name);
        let module = self.templates.modules[self.templates.current].name.clone();
        let text = crate::rules::pretty::construct(&Sexp::List(items.to_vec(), pos), &module);
        let generic = self.generics.by_name.get_mut(&name).expect("just added");
        Rc::make_mut(generic).pretty = text;
        Ok(())
    }

    /// What `load` prints when it meets a defmethod: CLIPS names the generic.
    fn echo_method_header(&mut self, name: &str) {
        if self.echo && !self.watch.compilations {
            self.print_mark("defmethod");
        } else if self.echo {
            self.router
                .io
                .write("wdialog", &format!("Defining defgeneric: {name}\n"));
        }
    }

    /// `(defmethod name [index] ["comment"] (parameter...) action...)`.
    pub(crate) fn define_method(&mut self, items: &[Sexp], pos: Pos) -> Result<()> {
        // The construct's name is a symbol: `construct` has checked it.
        let name_form = &items[1];
        let name = split_name(name_form.symbol().unwrap_or_default()).1;
        self.echo_method_header(name);
        let mut at = 2;
        let mut index = 0u32;
        if let Some(Sexp::Atom(Atom::Value(Value::Int(i)), p)) = items.get(at) {
            if !(1..=i64::from(u16::MAX)).contains(i) {
                return Err(parse_error(*p, "GENRCPSR6", "Method index out of range.")
                    .echo(Echo::Token(*p)));
            }
            index = *i as u32;
            at += 1;
        }
        if let Some(Sexp::Atom(Atom::Value(Value::Str(_)), _)) = items.get(at) {
            at += 1;
        }
        let after_name = items.get(at).map_or(pos, Sexp::pos);
        self.valid_generic_name(name, pos)
            .map_err(|e| e.echo(Echo::Token(after_name)))?;
        let Some(Sexp::List(params, params_pos)) = items.get(at) else {
            return Err(parse_error(
                after_name,
                "GENRCPSR7",
                "Expected a '(' to begin method parameter restrictions.",
            )
            .echo(match items.get(at) {
                Some(_) => Echo::Token(after_name),
                None => Echo::Whole,
            }));
        };
        let name: Rc<str> = Rc::from(name);
        let new_generic = !self.generics.by_name.contains_key(&name);
        if new_generic || !self.checking_only {
            self.add_generic(&name);
        }
        let result = self.method_of(&name, index, (params, *params_pos), &items[at + 1..]);
        let method = match result {
            Ok(m) if !self.checking_only => m,
            other => {
                if new_generic {
                    self.drop_generic(&name);
                }
                return other.map(|_| ());
            }
        };
        let module = self.templates.modules[self.templates.current].name.clone();
        let pretty = crate::rules::pretty::construct(&Sexp::List(items.to_vec(), pos), &module);
        let generic = Rc::make_mut(self.generics.by_name.get_mut(&name).expect("added above"));
        let mut method = Method { pretty, ..method };
        let (index, redefined) = match place(generic, &method) {
            Ok(i) => {
                method.index = generic.methods[i].index;
                generic.methods[i] = Rc::new(method);
                (generic.methods[i].index, true)
            }
            Err(mut p) => {
                let old = (index != 0)
                    .then(|| generic.methods.iter().position(|m| m.index == index))
                    .flatten();
                if let Some(old) = old {
                    generic.methods.remove(old);
                    if old < p {
                        p -= 1;
                    }
                }
                method.index = if index == 0 {
                    generic.next_index += 1;
                    generic.next_index - 1
                } else {
                    generic.next_index = generic.next_index.max(index + 1);
                    index
                };
                let index = method.index;
                generic.methods.insert(p, Rc::new(method));
                (index, old.is_some())
            }
        };
        if self.echo && self.watch.compilations {
            let text = if redefined {
                format!("\n[CSTRCPSR1] WARNING: Method #{index} redefined.\n")
            } else {
                format!("   Method #{index} defined.\n")
            };
            self.router.io.write("wdialog", &text);
        }
        Ok(())
    }

    /// The method that `params` and `body` define for the generic `name`,
    /// checked against the generic's methods (its place is found when it is
    /// added).
    fn method_of(
        &mut self,
        name: &Rc<str>,
        index: u32,
        (params, params_pos): (&[Sexp], Pos),
        body: &[Sexp],
    ) -> Result<Method> {
        let mut scope = Scope::default();
        let mut restrictions = Vec::new();
        let mut queries: Vec<(usize, &Sexp)> = Vec::new();
        let mut wildcard = false;
        for p in params {
            if wildcard {
                return Err(parse_error(
                    p.pos(),
                    "PRCCODE8",
                    "No parameters allowed after wildcard parameter.",
                )
                .echo(Echo::Token(p.pos())));
            }
            let (var, spec) = match p {
                Sexp::Atom(Atom::Var(_) | Atom::MultiVar(_), _) => (p, &[][..]),
                Sexp::List(inner, lpos) => match inner.split_first() {
                    Some((v @ Sexp::Atom(Atom::Var(_) | Atom::MultiVar(_), _), spec)) => (v, spec),
                    _ => {
                        let at = inner.first().map_or(*lpos, Sexp::pos);
                        return Err(parse_error(
                            at,
                            "GENRCPSR8",
                            "Expected a variable for parameter specification.",
                        )
                        .echo(Echo::Token(at)));
                    }
                },
                other => {
                    return Err(parse_error(
                        other.pos(),
                        "GENRCPSR9",
                        "Expected a variable or '(' for parameter specification.",
                    )
                    .echo(Echo::Token(other.pos())))
                }
            };
            let (var_name, multi) = match var {
                Sexp::Atom(Atom::Var(v), _) => (v.as_str(), false),
                Sexp::Atom(Atom::MultiVar(v), _) => (v.as_str(), true),
                _ => unreachable!("matched as a variable above"),
            };
            if scope.find(var_name).is_some() {
                return Err(parse_error(
                    var.pos(),
                    "PRCCODE7",
                    "Duplicate parameter names not allowed.",
                )
                .echo(Echo::Token(var.pos())));
            }
            scope.add(var_name);
            wildcard = multi;
            let mut types: Vec<Class> = Vec::new();
            let mut query = None;
            if let Sexp::List(_, lpos) = p {
                if spec.is_empty() {
                    return Err(restriction_expected(p.pos()).echo(Echo::Through(*lpos)));
                }
            }
            for item in spec {
                if query.is_some() {
                    return Err(parse_error(
                        item.pos(),
                        "GENRCPSR10",
                        "Query must be last in parameter restriction.",
                    )
                    .echo(Echo::Token(item.pos())));
                }
                match item {
                    Sexp::Atom(Atom::Value(Value::Symbol(t)), tpos) => {
                        let Some(class) = Class::named(t) else {
                            return Err(parse_error(
                                *tpos,
                                "GENRCPSR14",
                                "Unknown class in method.",
                            )
                            .echo(Echo::Token(*tpos)));
                        };
                        if types.contains(&class) {
                            return Err(parse_error(
                                *tpos,
                                "GENRCPSR11",
                                "Duplicate classes not allowed in parameter restriction.",
                            )
                            .echo(Echo::Token(*tpos)));
                        }
                        if let Some(sub) = types.iter().find_map(|&old| {
                            if old.has_superclass(class) {
                                Some(old)
                            } else if class.has_superclass(old) {
                                Some(class)
                            } else {
                                None
                            }
                        }) {
                            return Err(parse_error(
                                *tpos,
                                "GENRCPSR15",
                                format!("{} class is redundant.", sub.name()),
                            )
                            .echo(Echo::Token(*tpos)));
                        }
                        types.push(class);
                    }
                    Sexp::List(..) | Sexp::Atom(Atom::Global(_), _) => {
                        if contains_bind(item) {
                            let at = item.pos();
                            return Err(parse_error(
                                item.pos(),
                                "GENRCPSR12",
                                "Binds are not allowed in query expressions.",
                            )
                            .echo(Echo::Through(at)));
                        }
                        query = Some(item);
                    }
                    other => {
                        return Err(restriction_expected(other.pos()).echo(Echo::Token(other.pos())))
                    }
                }
            }
            if let Some(q) = query {
                queries.push((restrictions.len(), q));
            }
            restrictions.push(Restriction { types, query: None });
        }
        let what = "method";
        // A query sees every parameter and `?current-argument`, the argument
        // being tested, in the slot after them.
        let mut query_scope = scope.clone();
        query_scope.add("current-argument");
        for (k, form) in queries {
            let mut s = query_scope.clone();
            let e = self.with_ctx(true, what, |ctx| parser::expr(ctx, &mut s, form))?;
            restrictions[k].query = Some(Query::Written(e, crate::rules::pretty::flat(form)));
        }
        let mut method = Method {
            index,
            system: false,
            restrictions,
            wildcard,
            frame: 0,
            body: Vec::new(),
            pretty: String::new(),
        };
        let generic = self
            .generics
            .by_name
            .get(name)
            .cloned()
            .expect("added by the caller");
        match place(&generic, &method) {
            Ok(i) if generic.methods[i].system => {
                return Err(cannot_replace_system(
                    params_pos,
                    generic.methods[i].index,
                    body,
                ));
            }
            Ok(i) if index != 0 && index != generic.methods[i].index => {
                return Err(parse_error(
                    params_pos,
                    "GENRCPSR2",
                    format!(
                        "New method #{index} would be indistinguishable from method #{}.",
                        generic.methods[i].index
                    ),
                ));
            }
            Err(_) if index != 0 => {
                if let Some(old) = generic.methods.iter().find(|m| m.index == index) {
                    if old.system {
                        return Err(cannot_replace_system(params_pos, index, body));
                    }
                }
            }
            _ => {}
        }
        let body = self.with_ctx(true, what, |ctx| {
            body.iter()
                .map(|f| parser::expr(ctx, &mut scope, f))
                .collect::<Result<Vec<_>>>()
        })?;
        method.frame = scope.names.len().max(method.restrictions.len() + 1);
        method.body = body;
        Ok(method)
    }

    /// Calls the generic `generic` with `args` (see the module comment).
    pub(crate) fn call_generic(&mut self, generic: Rc<Generic>, args: Vec<Value>) -> Result<Value> {
        let args: Rc<[Value]> = args.into();
        self.evaluation_depth += 1;
        let traced = self.watch.generics;
        let result = match self.next_applicable(&generic, 0, &args) {
            Ok(Some(p)) => {
                let name = generic.name.clone();
                if traced {
                    self.trace_call("GNC >>", &format!("{name} "), &args);
                }
                let result = self.run_method(generic, p, args.clone());
                if traced {
                    self.trace_call("GNC <<", &format!("{name} "), &args);
                }
                result
            }
            Ok(None) => Err(no_applicable(&generic.name)),
            Err(e) => Err(e),
        };
        self.evaluation_depth -= 1;
        result
    }

    /// A `watch` trace line of a call: `DFN >> f ED:1 (3)`.
    pub(crate) fn trace_call(&mut self, what: &str, name: &str, args: &[Value]) {
        let args: Vec<String> = args.iter().map(|a| a.written().to_string()).collect();
        let text = format!(
            "{what} {name} ED:{} ({})\n",
            self.evaluation_depth,
            args.join(" ")
        );
        self.router.io.write("wtrace", &text);
    }

    fn next_applicable(
        &mut self,
        generic: &Generic,
        from: usize,
        args: &[Value],
    ) -> Result<Option<usize>> {
        for p in from..generic.methods.len() {
            if self.applicable(&generic.methods[p], args)? {
                return Ok(Some(p));
            }
        }
        Ok(None)
    }

    /// Whether every argument satisfies its parameter's restriction (a
    /// wildcard's applies to each argument it takes).
    fn applicable(&mut self, method: &Method, args: &[Value]) -> Result<bool> {
        let regular = method.regular();
        if args.len() < regular || (!method.wildcard && args.len() > regular) {
            return Ok(false);
        }
        let mut frame: Vec<Value> = Vec::new();
        for (i, arg) in args.iter().enumerate() {
            let r = &method.restrictions[i.min(method.restrictions.len() - 1)];
            if !r.types.is_empty() && !r.types.iter().any(|t| t.admits(arg)) {
                return Ok(false);
            }
            match &r.query {
                Some(Query::AtMost(k)) if args.len() - regular > *k => return Ok(false),
                None | Some(Query::AtMost(_)) => {}
                Some(Query::Written(query, _)) => {
                    // Made at the first query: a method frame is never empty.
                    if frame.is_empty() {
                        frame = method_frame(method, args)?;
                    }
                    frame[method.restrictions.len()] = arg.clone();
                    if !self.eval(query, &mut frame)?.is_true() {
                        return Ok(false);
                    }
                }
            }
        }
        Ok(true)
    }

    fn run_method(
        &mut self,
        generic: Rc<Generic>,
        position: usize,
        args: Rc<[Value]>,
    ) -> Result<Value> {
        let method = generic.methods[position].clone();
        if !self.watch.methods {
            return self.run_method_body(generic, position, &method, args);
        }
        let label = format!(
            "{}:#{}{} ",
            generic.name,
            if method.system { "SYS" } else { "" },
            method.index
        );
        self.trace_call("MTH >>", &label, &args);
        let result = self.run_method_body(generic, position, &method, args.clone());
        self.trace_call("MTH <<", &label, &args);
        result
    }

    fn run_method_body(
        &mut self,
        generic: Rc<Generic>,
        position: usize,
        method: &Method,
        args: Rc<[Value]>,
    ) -> Result<Value> {
        if method.system {
            return self.builtin(&generic.name, args.to_vec());
        }
        self.enter_call(|| format!("generic function {}", generic.name))?;
        let mut frame = method_frame(method, &args)?;
        let name = generic.name.clone();
        self.generics.running.push(Running {
            generic,
            position,
            args,
        });
        self.depth += 1;
        let result = self.sequence(&method.body, &mut frame);
        self.depth -= 1;
        self.generics.running.pop();
        let value = result.map_err(|mut e| {
            if e.is_recoverable() {
                e.trail.push(halted(&name, method.index));
            }
            e
        })?;
        Ok(self.returning.take().unwrap_or(value))
    }

    /// `(call-next-method)`: the next applicable method, with the same
    /// arguments; `(override-next-method args...)`: with these.
    pub(crate) fn call_next_method(&mut self, new_args: Option<Vec<Value>>) -> Result<Value> {
        let Some(top) = self.generics.running.last() else {
            return Err(shadowed());
        };
        let (generic, from) = (top.generic.clone(), top.position + 1);
        let (args, overriding) = match new_args {
            Some(a) => (Rc::from(a), true),
            None => (top.args.clone(), false),
        };
        match self.next_applicable(&generic, from, &args)? {
            Some(p) => self.run_method(generic, p, args),
            None if overriding => Err(no_applicable(&generic.name)),
            None => Err(shadowed()),
        }
    }

    /// `(next-methodp)`.
    pub(crate) fn next_methodp(&mut self) -> Result<bool> {
        let Some(top) = self.generics.running.last() else {
            return Ok(false);
        };
        let (generic, from, args) = (top.generic.clone(), top.position + 1, top.args.clone());
        Ok(self.next_applicable(&generic, from, &args)?.is_some())
    }

    /// `(call-specific-method name index args...)`.
    pub(crate) fn call_specific_method(
        &mut self,
        name: &str,
        index: i64,
        args: Vec<Value>,
    ) -> Result<Value> {
        let generic = self.generic_named(name, "call-specific-method")?;
        let position = method_position(&generic, index, "call-specific-method")?;
        if !self.applicable(&generic.methods[position], &args)? {
            return Err(RuleError::new(
                "GENRCEXE4",
                format!(
                    "Generic function {name} method #{index} is not applicable to the given arguments."
                ),
            ));
        }
        self.run_method(generic, position, args.into())
    }

    fn generic_named(&self, name: &str, function: &str) -> Result<Rc<Generic>> {
        self.generics
            .get(split_name(name).1)
            .cloned()
            .ok_or_else(|| {
                RuleError::new(
                    "GENRCFUN3",
                    format!("Unable to find generic function {name} in function {function}."),
                )
            })
    }

    /// `(ppdefgeneric name)`.
    pub(crate) fn ppdefgeneric(&mut self, name: &str) -> Result<()> {
        let generic = self
            .generics
            .get(split_name(name).1)
            .cloned()
            .ok_or_else(|| {
                RuleError::new("PRNTUTIL1", format!("Unable to find defgeneric {name}."))
            })?;
        self.router
            .io
            .write("wdisplay", &format!("{}\n", generic.pretty));
        Ok(())
    }

    /// `(ppdefmethod name index)`; an implicit method prints nothing.
    pub(crate) fn ppdefmethod(&mut self, name: &str, index: i64) -> Result<()> {
        let generic = self.generic_named(name, "ppdefmethod")?;
        let position = method_position(&generic, index, "ppdefmethod")?;
        let method = &generic.methods[position];
        if !method.system {
            self.router
                .io
                .write("wdisplay", &format!("{}\n", method.pretty));
        }
        Ok(())
    }

    /// The generic `name`, or without one every generic (of `module`, if given)
    /// in list order.
    fn listed(
        &self,
        name: Option<&str>,
        function: &str,
        module: Option<usize>,
    ) -> Result<Vec<Rc<Generic>>> {
        match name {
            Some(n) => Ok(vec![self.generic_named(n, function)?]),
            None => Ok(self
                .generics
                .order
                .iter()
                .filter_map(|n| self.generics.get(n).cloned())
                .filter(|g| module.is_none_or(|m| g.module == m))
                .collect()),
        }
    }

    /// `(list-defmethods [name])`.
    pub(crate) fn list_defmethods(&mut self, name: Option<&str>) -> Result<()> {
        let module = self.templates.current;
        let generics = self.listed(name, "list-defmethods", Some(module))?;
        let mut text = String::new();
        let mut count = 0;
        for (k, g) in generics.iter().enumerate() {
            if k > 0 {
                text.push('\n');
            }
            for m in &g.methods {
                text += &format!("{} {}\n", g.name, m.synopsis());
                count += 1;
            }
        }
        if count > 0 {
            let word = if count == 1 { "method" } else { "methods" };
            text += &format!("For a total of {count} {word}.\n");
        }
        self.router.io.write("wdisplay", &text);
        Ok(())
    }

    /// `(get-defmethod-list [name])`: name and index of each method.
    pub(crate) fn defmethod_list(&self, name: Option<&str>) -> Result<Value> {
        let generics = self.listed(name, "get-defmethod-list", None)?;
        let mut items = Vec::new();
        for g in generics {
            for m in &g.methods {
                items.push(Value::sym(&g.name));
                items.push(Value::Int(i64::from(m.index)));
            }
        }
        Ok(Value::multi(items))
    }

    /// `(preview-generic name args...)`: the applicable methods, in the order
    /// they would run.
    pub(crate) fn preview_generic(&mut self, name: &str, args: Vec<Value>) -> Result<()> {
        let generic = self.generic_named(name, "preview-generic")?;
        let mut text = String::new();
        for m in &generic.methods {
            if self.applicable(m, &args)? {
                text += &format!("{} {}\n", generic.name, m.synopsis());
            }
        }
        if text.is_empty() {
            text = format!("No applicable methods for {}.\n", generic.name);
        }
        self.router.io.write("wdisplay", &text);
        Ok(())
    }

    /// `(undefgeneric name)` or `(undefgeneric *)`.
    pub(crate) fn undefgeneric(&mut self, name: &str) -> Result<()> {
        let names = self.generics.named(name, || {
            RuleError::new("PRNTUTIL1", format!("Unable to find defgeneric {name}."))
        })?;
        for n in names {
            self.generics.unchanging(&n)?;
            self.drop_generic(&n);
        }
        Ok(())
    }

    /// `(undefmethod name index)`; `*` for either removes every explicit
    /// method.
    pub(crate) fn undefmethod(&mut self, name: &str, index: &Value) -> Result<()> {
        let names = self.generics.named(name, || {
            RuleError::new(
                "GENRCCOM1",
                format!("No such generic function {name} in function undefmethod."),
            )
        })?;
        for n in names {
            let generic = self.generics.get(&n).cloned().expect("listed above");
            let keep: Vec<Rc<Method>> = match index {
                Value::Symbol(s) if &**s == "*" => generic
                    .methods
                    .iter()
                    .filter(|m| m.system)
                    .cloned()
                    .collect(),
                Value::Int(i) => {
                    let position = method_position(&generic, *i, "undefmethod")?;
                    if generic.methods[position].system {
                        return Err(RuleError::new(
                            "GENRCCOM3",
                            "System methods cannot be individually deleted.",
                        ));
                    }
                    let mut keep = generic.methods.clone();
                    keep.remove(position);
                    keep
                }
                other => {
                    return Err(RuleError::new(
                        "GENRCCOM2",
                        format!(
                            "Expected a valid method index in function undefmethod, not {}.",
                            other.written()
                        ),
                    ))
                }
            };
            self.generics.unchanging(&n)?;
            let g = Rc::make_mut(self.generics.by_name.get_mut(&n).expect("listed above"));
            g.methods = keep;
        }
        Ok(())
    }
}

fn method_position(generic: &Generic, index: i64, function: &str) -> Result<usize> {
    generic
        .methods
        .iter()
        .position(|m| i64::from(m.index) == index)
        .ok_or_else(|| {
            RuleError::new(
                "GENRCFUN2",
                format!(
                    "Unable to find method {} #{index} in function {function}.",
                    generic.name
                ),
            )
        })
}

/// The frame a method runs in: its regular parameters, the wildcard's
/// arguments as one multifield, then room for `?current-argument` and the
/// body's own variables.
fn method_frame(method: &Method, args: &[Value]) -> Result<Vec<Value>> {
    let regular = method.regular();
    let mut frame: Vec<Value> = args[..regular.min(args.len())].to_vec();
    if method.wildcard {
        frame.push(wildcard_arguments(args.get(regular..).unwrap_or_default())?);
    }
    frame.resize(method.frame.max(method.restrictions.len() + 1), Value::Void);
    Ok(frame)
}

/// An error in a defgeneric or defmethod: CLIPS prints these without the blank
/// line before other parse errors, and echoes the construct.
fn parse_error(pos: Pos, id: &'static str, message: impl Into<String>) -> RuleError {
    let mut e = RuleError::at(pos, id, message);
    e.phase = Phase::Counted;
    e
}

fn no_applicable(name: &str) -> RuleError {
    RuleError::new("GENRCEXE1", format!("No applicable methods for {name}."))
}

fn shadowed() -> RuleError {
    RuleError::new(
        "GENRCEXE2",
        "Shadowed methods not applicable in current context.",
    )
}

fn restriction_expected(pos: Pos) -> RuleError {
    parse_error(pos, "GENRCPSR13", "Expected a valid class name or query.")
}

/// CLIPS reads the whole parameter list before it compares methods, so its
/// echo then ends after the list, at the line where the actions begin.
fn cannot_replace_system(pos: Pos, index: u32, body: &[Sexp]) -> RuleError {
    let e = parse_error(
        pos,
        "GENRCPSR17",
        format!("Cannot replace the implicit system method #{index}."),
    );
    match body.first() {
        Some(first) => e.echo(Echo::Before(first.pos())),
        None => e,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn method(params: &[&[Class]], wildcard: bool) -> Method {
        Method {
            index: 0,
            system: false,
            restrictions: params
                .iter()
                .map(|types| Restriction {
                    types: types.to_vec(),
                    query: None,
                })
                .collect(),
            wildcard,
            frame: 0,
            body: Vec::new(),
            pretty: String::new(),
        }
    }

    /// The rules of precedence the CLIPS manual gives, pair by pair.
    #[test]
    fn methods_rank_as_the_clips_manual_says() {
        use Class::*;
        let int = method(&[&[Integer]], false);
        let num = method(&[&[Number]], false);
        let any = method(&[&[]], false);
        let rest = method(&[&[Integer]], true);
        // A subclass before its superclass, whichever came first.
        assert_eq!(compare(&int, &num), Rank::Higher);
        assert_eq!(compare(&num, &int), Rank::Lower);
        // A type before none.
        assert_eq!(compare(&num, &any), Rank::Higher);
        // A regular parameter before a wildcard.
        assert_eq!(compare(&rest, &int), Rank::Lower);
        assert_eq!(compare(&int, &rest), Rank::Higher);
        // More regular parameters first.
        let two = method(&[&[Number], &[Number]], false);
        assert_eq!(compare(&two, &num), Rank::Higher);
        // Unrelated types: the newer goes after.
        let sym = method(&[&[Symbol]], false);
        assert_eq!(compare(&sym, &int), Rank::Lower);
        assert_eq!(compare(&int, &sym), Rank::Lower);
        // The same restrictions are the same method.
        assert_eq!(
            compare(&method(&[&[Integer]], false), &int),
            Rank::Identical
        );
        // A shorter class list before a longer one that shares its start.
        let lex = method(&[&[Symbol, String]], false);
        assert_eq!(compare(&sym, &lex), Rank::Higher);
    }

    #[test]
    fn values_belong_to_their_class_and_its_superclasses() {
        use Class::*;
        let five = Value::Int(5);
        for class in [Integer, Number, Primitive, Object] {
            assert!(class.admits(&five), "{class:?}");
        }
        for class in [Float, Lexeme, Multifield, User, Instance] {
            assert!(!class.admits(&five), "{class:?}");
        }
        assert!(Lexeme.admits(&Value::string("s")));
        assert!(Address.admits(&Value::Fact(1)));
        assert!(InstanceAddress.has_superclass(Address));
        assert!(InstanceAddress.has_superclass(Instance));
        assert!(!InstanceName.has_superclass(Lexeme));
    }

    #[test]
    fn an_implicit_method_takes_the_builtins_arguments() {
        let plus = system_method("+", Arity::AtLeast(2));
        assert_eq!(plus.synopsis(), "#SYS1  (NUMBER) (NUMBER) ($? NUMBER)");
        let eq = system_method("eq", Arity::AtLeast(2));
        assert_eq!(eq.synopsis(), "#SYS1  () () $?");
        let nth = system_method("nth$", Arity::Exactly(2));
        assert_eq!(nth.synopsis(), "#SYS1  (INTEGER) (MULTIFIELD)");
    }
}
