//! From s-expressions to constructs: deftemplate, deffacts, defrule,
//! deffunction, defglobal, and the expressions of rule right-hand sides and
//! function bodies, with variables resolved to slots (CLIPS's pattern.c,
//! rulepsr.c, exprnpsr.c).

use std::rc::Rc;

use super::ast::{
    Arity, Call, Ce, Expr, FactSpec, Field, Op, Pattern, PatternPart, Query, QueryKind, RuleAst,
    Target, Term, TermKind,
};
use super::constraints::{self, Constraints, Parsed, Violation};
use super::error::{Echo, Phase, Pos, Result, RuleError};
use super::facts::{SlotDef, SlotDefault, Template, Templates};
use super::lexer::{Atom, Sexp};
use super::value::Value;

/// Variable names of one frame (rule or function), in slot order.
#[derive(Clone, Debug, Default)]
pub struct Scope {
    pub names: Vec<Rc<str>>,
    /// The slots of the members of the fact-set queries being compiled.
    pub members: Vec<usize>,
    /// The slots that hold a pattern's fact address (`?f <- (p)`).
    pub addresses: Vec<usize>,
}

impl Scope {
    pub fn find(&self, name: &str) -> Option<usize> {
        self.names.iter().rposition(|n| &**n == name)
    }
    pub fn add(&mut self, name: &str) -> usize {
        self.names.push(Rc::from(name));
        self.names.len() - 1
    }
    /// Forgets the names from slot `len` on (a group's own variables).
    pub fn truncate(&mut self, len: usize) {
        self.names.truncate(len);
        self.addresses.retain(|&slot| slot < len);
    }
    pub fn find_or_add(&mut self, name: &str) -> usize {
        self.find(name).unwrap_or_else(|| self.add(name))
    }
    /// Whether a name is a member of a fact-set query being compiled.
    pub fn is_member(&self, name: &str) -> bool {
        self.find(name).is_some_and(|s| self.members.contains(&s))
    }
}

/// CLIPS's settings for constraint checks and multifield arguments, with its
/// defaults.
#[derive(Clone, Copy, Debug)]
pub struct Settings {
    /// Literal slot values of asserts and deffacts are checked against their
    /// slot's constraints when the construct or command is read.
    pub static_checks: bool,
    /// Every slot value is checked when its fact is asserted or modified.
    /// CLIPS leaves this off, so a rule may assert a value its deftemplate
    /// does not allow.
    pub dynamic_checks: bool,
    /// `$?x` among any function's arguments is spliced into them (without it,
    /// only `create$`, `str-cat` and the like splice).
    pub sequence_operators: bool,
    /// `/` divides as floats even when every argument is an integer.
    pub auto_float_dividend: bool,
}

impl Default for Settings {
    fn default() -> Settings {
        Settings {
            static_checks: true,
            dynamic_checks: false,
            sequence_operators: false,
            auto_float_dividend: true,
        }
    }
}

/// What expression compilation may consult: templates (created for new
/// ordered facts), whether a name is a built-in function, and whether it is
/// one of the user's (a deffunction of a built-in's name replaces it, and
/// its calls are not compiled to an [`Op`]).
pub struct Ctx<'a> {
    pub templates: &'a mut Templates,
    /// The arity of a built-in function; None for a name that is not one.
    pub builtin: fn(&str) -> Option<Arity>,
    pub functions: &'a dyn Fn(&str) -> Option<Arity>,
    /// The key of the defglobal a name means in the current module, its own or
    /// an imported one (see [`crate::rules::engine`]'s `global_key`); None for a
    /// name no visible defglobal has, which is then looked up by name when used.
    pub globals: &'a dyn Fn(&Templates, &str) -> Option<Rc<str>>,
    /// How CLIPS's settings say to compile.
    pub settings: Settings,
    /// In a rule RHS, unbound variables are errors; at the top level they
    /// are not (CLIPS binds them on use).
    pub strict: bool,
    pub what: &'a str,
    /// In a rule's RHS: each fact-address variable of the LHS with the
    /// template of its pattern, so `modify` and `duplicate` of it can have their
    /// slots checked as CLIPS checks them, when the rule is read.
    pub addresses: &'a [(String, usize)],
}

/// CLIPS's syntax error for `what`; a detail in parentheses after it, as in
/// `"if (expected then)"`, is asmplan's hint.
fn syntax(pos: Pos, what: &str) -> RuleError {
    let (what, hint) = match what.split_once(" (") {
        Some((what, hint)) => (what, Some(hint.trim_end_matches(')'))),
        None => (what, None),
    };
    let e = RuleError::at(
        pos,
        "PRNTUTIL2",
        format!("Syntax Error:  Check appropriate syntax for {what}."),
    );
    match hint {
        Some(hint) => e.hint(hint),
        None => e,
    }
}

/// The key of the defglobal `name` means where it is read.
fn global(ctx: &Ctx, name: &str) -> Rc<str> {
    (ctx.globals)(ctx.templates, name).unwrap_or_else(|| Rc::from(name))
}

pub fn expr(ctx: &mut Ctx, scope: &mut Scope, form: &Sexp) -> Result<Expr> {
    match form {
        Sexp::Atom(atom, pos) => match atom {
            Atom::Value(v) => Ok(Expr::Const(v.clone())),
            Atom::Var(name) | Atom::MultiVar(name) => match scope.find(name) {
                Some(slot) if matches!(atom, Atom::MultiVar(_)) => Ok(Expr::MultiLocal(slot)),
                Some(slot) if !ctx.strict => Ok(Expr::TopLocal(slot, Rc::from(name.as_str()))),
                Some(slot) => Ok(Expr::Local(slot)),
                // `?f:slot`, where ?f is a fact-set query's member.
                None if matches!(atom, Atom::Var(_))
                    && name
                        .split_once(':')
                        .is_some_and(|(v, s)| !s.is_empty() && scope.is_member(v)) =>
                {
                    let (var, slot) = name.split_once(':').unwrap_or_default();
                    let at = scope.find(var).unwrap_or_default();
                    Ok(Expr::FactSlot(at, Rc::from(slot), *pos))
                }
                None if ctx.strict => Err(RuleError::at(
                    *pos,
                    "PRCCODE3",
                    format!("Undefined variable {name} referenced in {}.", ctx.what),
                )
                .echo(Echo::Whole)),
                None => Ok(Expr::TopLocal(scope.add(name), Rc::from(name.as_str()))),
            },
            Atom::Global(name) => Ok(Expr::Global(global(ctx, name))),
            Atom::Wild | Atom::MultiWild | Atom::And | Atom::Or | Atom::Not => Err(RuleError::at(
                *pos,
                "EXPRNPSR2",
                "Expected a constant, variable, or expression.",
            )),
            _ => Err(syntax(*pos, ctx.what)),
        },
        Sexp::List(items, pos) => {
            let name = items.first().and_then(Sexp::symbol).ok_or_else(|| {
                RuleError::at(*pos, "EXPRNPSR1", "a function name must be a symbol")
            })?;
            call(ctx, scope, name, &items[1..], *pos)
        }
    }
}

fn exprs(ctx: &mut Ctx, scope: &mut Scope, forms: &[Sexp]) -> Result<Vec<Expr>> {
    // `=(f ...)` in an action is the old spelling of `(f ...)`.
    forms
        .iter()
        .filter(|f| !matches!(f, Sexp::Atom(Atom::Equal, _)))
        .map(|f| expr(ctx, scope, f))
        .collect()
}

/// Whether `form` holds a `(bind ?var ...)`, at any depth.
fn binds(form: &Sexp, var: &str) -> bool {
    let Some(items) = form.list() else {
        return false;
    };
    let this = form.head() == Some("bind")
        && matches!(items.get(1), Some(Sexp::Atom(Atom::Var(v) | Atom::MultiVar(v), _)) if v == var);
    this || items.iter().any(|f| binds(f, var))
}

fn var_name(form: &Sexp) -> Option<&str> {
    match form {
        Sexp::Atom(Atom::Var(n) | Atom::MultiVar(n), _) => Some(n),
        _ => None,
    }
}

fn call(ctx: &mut Ctx, scope: &mut Scope, name: &str, args: &[Sexp], pos: Pos) -> Result<Expr> {
    let keyword = |i: usize, word: &str| args.get(i).and_then(Sexp::symbol) == Some(word);
    match name {
        "if" => {
            let cond = expr(ctx, scope, args.first().ok_or_else(|| syntax(pos, "if"))?)?;
            if !keyword(1, "then") {
                return Err(syntax(pos, "if (expected then)"));
            }
            let rest = &args[2..];
            let split = rest.iter().position(|f| f.symbol() == Some("else"));
            let (then, els) = match split {
                Some(i) => (&rest[..i], &rest[i + 1..]),
                None => (rest, &rest[rest.len()..]),
            };
            Ok(Expr::If(
                Box::new(cond),
                exprs(ctx, scope, then)?,
                exprs(ctx, scope, els)?,
            ))
        }
        "while" => {
            let cond = expr(
                ctx,
                scope,
                args.first().ok_or_else(|| syntax(pos, "while"))?,
            )?;
            let body = if keyword(1, "do") {
                &args[2..]
            } else {
                &args[1..]
            };
            Ok(Expr::While(Box::new(cond), exprs(ctx, scope, body)?))
        }
        "loop-for-count" => {
            let spec = args.first().ok_or_else(|| syntax(pos, "loop-for-count"))?;
            let (var, from, to) = match spec {
                Sexp::List(items, _) => {
                    let var = var_name(items.first().ok_or_else(|| syntax(pos, "loop-for-count"))?)
                        .ok_or_else(|| syntax(pos, "loop-for-count"))?;
                    let (from, to) = match items.len() {
                        2 => (Expr::Const(Value::Int(1)), expr(ctx, scope, &items[1])?),
                        3 => (expr(ctx, scope, &items[1])?, expr(ctx, scope, &items[2])?),
                        _ => return Err(syntax(pos, "loop-for-count")),
                    };
                    (Some(scope.add(var)), from, to)
                }
                other => (None, Expr::Const(Value::Int(1)), expr(ctx, scope, other)?),
            };
            let body = if keyword(1, "do") {
                &args[2..]
            } else {
                &args[1..]
            };
            let body = exprs(ctx, scope, body)?;
            Ok(Expr::Loop(var, Box::new(from), Box::new(to), body))
        }
        "progn$" | "foreach" => {
            // progn$ takes `(?var list)` or a bare list; foreach `?var list`.
            let expected = || {
                RuleError::at(
                    pos,
                    "EXPRNPSR2",
                    "Expected a constant, variable, or expression.",
                )
            };
            let (var, list) = match (name, args.first()) {
                ("progn$", Some(Sexp::List(items, _)))
                    if matches!(items.first(), Some(Sexp::Atom(Atom::Var(_), _))) =>
                {
                    if items.len() != 2 {
                        return Err(items.get(1).map_or_else(expected, |_| syntax(pos, name)));
                    }
                    (var_name(&items[0]), &items[1])
                }
                ("progn$", Some(Sexp::List(items, _))) if !matches!(items.first(), Some(f) if f.symbol().is_some()) =>
                {
                    return Err(syntax(pos, name));
                }
                ("progn$", Some(list)) => (None, list),
                ("foreach", Some(v @ Sexp::Atom(Atom::Var(_), _))) => {
                    (var_name(v), args.get(1).ok_or_else(expected)?)
                }
                ("progn$", None) => return Err(expected()),
                _ => return Err(syntax(pos, name)),
            };
            let list = expr(ctx, scope, list)?;
            if !constraints::may_be(b'm', &list) {
                return Err(syntax(pos, name));
            }
            let start = if name == "progn$" { 1 } else { 2 };
            let body = if keyword(start, "do") {
                &args[start + 1..]
            } else {
                &args[start..]
            };
            if var.is_some_and(|v| body.iter().any(|f| binds(f, v))) {
                let mut e = RuleError::at(
                    pos,
                    "MULTIFUN2",
                    format!("Cannot rebind field variable in function {name}."),
                );
                e.phase = Phase::Counted;
                return Err(e);
            }
            // Without a variable the fields are bound to names no program can write.
            let var = var.unwrap_or(" field");
            let item = scope.add(var);
            let index = scope.add(&format!("{var}-index"));
            Ok(Expr::Progn(
                item,
                index,
                Box::new(list),
                exprs(ctx, scope, body)?,
            ))
        }
        _ if QueryKind::of(name).is_some() => query(ctx, scope, name, args, pos),
        "switch" => {
            let value = expr(
                ctx,
                scope,
                args.first().ok_or_else(|| syntax(pos, "switch"))?,
            )?;
            let mut cases = Vec::new();
            let mut default = Vec::new();
            for case in &args[1..] {
                let items = case.list().ok_or_else(|| syntax(case.pos(), "switch"))?;
                match case.head() {
                    Some("case") if items.len() >= 3 && items[2].symbol() == Some("then") => {
                        let test = expr(ctx, scope, &items[1])?;
                        cases.push((test, exprs(ctx, scope, &items[3..])?));
                    }
                    Some("default") => default = exprs(ctx, scope, &items[1..])?,
                    _ => return Err(syntax(case.pos(), "switch (expected case or default)")),
                }
            }
            Ok(Expr::Switch(Box::new(value), cases, default))
        }
        "bind" => {
            let target = match args.first() {
                Some(Sexp::Atom(Atom::Var(n) | Atom::MultiVar(n), _)) => {
                    Target::Local(scope.find_or_add(n))
                }
                Some(Sexp::Atom(Atom::Global(g), _)) => Target::Global(global(ctx, g)),
                Some(other) => {
                    return Err(syntax(other.pos(), "bind function").echo(Echo::Token(other.pos())))
                }
                None => return Err(syntax(pos, "bind function")),
            };
            Ok(Expr::Bind(target, exprs(ctx, scope, &args[1..])?))
        }
        "assert" => {
            if args.is_empty() {
                return Err(syntax(pos, "assert command"));
            }
            let specs = args
                .iter()
                .map(|f| fact_spec(ctx, scope, f))
                .collect::<Result<_>>()?;
            Ok(Expr::Assert(specs, pos))
        }
        "modify" | "duplicate" => {
            let first = args.first().ok_or_else(|| syntax(pos, name))?;
            let template = match first {
                Sexp::Atom(Atom::Var(v), _) => ctx
                    .addresses
                    .iter()
                    .rfind(|(a, _)| a == v)
                    .map(|&(_, t)| t)
                    .filter(|&t| !ctx.templates.list[t].implied),
                _ => None,
            };
            // A fact's index names a fact only at the top level: in a rule or a
            // deffunction, the facts it would name are not known yet.
            if ctx.strict && matches!(first, Sexp::Atom(Atom::Value(Value::Int(_)), _)) {
                return Err(RuleError::at(
                    first.pos(),
                    "TMPLTFUN1",
                    format!("Fact-indexes can only be used by {name} as a top level command."),
                )
                .echo(Echo::Token(first.pos())));
            }
            let fact = expr(ctx, scope, first)?;
            let mut slots = Vec::new();
            for pair in &args[1..] {
                let items = pair.list().ok_or_else(|| syntax(pair.pos(), name))?;
                let slot = items
                    .first()
                    .and_then(Sexp::symbol)
                    .ok_or_else(|| syntax(pair.pos(), name))?;
                // The slot is resolved against the fact's template when it
                // runs; a fact of a known template is checked now.
                if let Some(t) = template {
                    ctx.templates.list[t]
                        .slot_named(slot)
                        .map_err(|e| e.or_at(pair.pos()).parsing().echo(Echo::Whole))?;
                }
                slots.push((Rc::from(slot), exprs(ctx, scope, &items[1..])?));
            }
            Ok(Expr::Modify(
                name == "duplicate",
                Box::new(fact),
                slots,
                pos,
            ))
        }
        _ => {
            let user_arity = (ctx.functions)(name);
            let users = user_arity.is_some();
            let arity = user_arity.or_else(|| (ctx.builtin)(name));
            if arity.is_none() && !users {
                return Err(RuleError::at(
                    pos,
                    "EXPRNPSR3",
                    format!("Missing function declaration for {name}."),
                ));
            }
            let args = exprs(ctx, scope, args)?;
            // A `$?x` spliced in changes the count when the call runs.
            let fixed = !args.iter().any(|a| matches!(a, Expr::MultiLocal(_)));
            if let Some(message) = arity
                .and_then(|a| a.refuses(name, args.len()))
                .filter(|_| fixed)
            {
                let mut e = RuleError::at(pos, "ARGACCES4", message).echo(Echo::Through(pos));
                e.phase = Phase::Counted;
                return Err(e);
            }
            // A context that reads every name as Own checks no types either.
            let typed = !users && arity.is_some_and(|a| a != Arity::Own);
            if let Some((k, words)) = typed
                .then(|| constraints::refused_argument(name, &args))
                .flatten()
            {
                let message =
                    format!("Function {name} expected argument #{k} to be of type {words}");
                let mut e = RuleError::at(pos, "ARGACCES5", message).echo(Echo::Through(pos));
                e.phase = Phase::Counted;
                return Err(e);
            }
            let spliced = ctx.settings.sequence_operators
                && args.iter().any(|a| matches!(a, Expr::MultiLocal(_)));
            let op = if users || spliced {
                None
            } else {
                Op::of(name, args.len())
            };
            Ok(Expr::Call(Box::new(Call {
                name: Rc::from(name),
                args,
                pos,
                op,
                splice: ctx.settings.sequence_operators,
                user: users,
            })))
        }
    }
}

/// The most members a fact-set query may have: each adds a nested loop over
/// the facts.
pub const MAX_QUERY_MEMBERS: usize = 32;

/// `(any-factp ((?f t1 t2) (?g t3)) query)` and its kin (see [`QueryKind`]).
/// The members are variables of the frame while the query and the actions
/// are compiled, and named nowhere after.
/// What CLIPS names in a syntax error of any fact-set query.
const QUERY: &str = "fact-set query function";

fn query(ctx: &mut Ctx, scope: &mut Scope, name: &str, args: &[Sexp], pos: Pos) -> Result<Expr> {
    let kind = QueryKind::of(name).ok_or_else(|| syntax(pos, QUERY))?;
    let enough = if kind.acts() {
        args.len() >= 2
    } else {
        args.len() == 2
    };
    let restrictions = args
        .first()
        .and_then(Sexp::list)
        .filter(|r| enough && !r.is_empty() && r.len() <= MAX_QUERY_MEMBERS)
        .ok_or_else(|| syntax(pos, QUERY))?;
    let mut members = Vec::new();
    for r in restrictions {
        let items = r.list().ok_or_else(|| syntax(r.pos(), QUERY))?;
        let var = items
            .first()
            .and_then(|v| match v {
                Sexp::Atom(Atom::Var(n), _) => Some(n.as_str()),
                _ => None,
            })
            .ok_or_else(|| syntax(r.pos(), QUERY))?;
        if items.len() < 2 {
            return Err(syntax(r.pos(), QUERY));
        }
        let mut templates = Vec::new();
        for t in &items[1..] {
            let t_name = t.symbol().ok_or_else(|| syntax(t.pos(), QUERY))?;
            let id = ctx.templates.get(t_name).ok_or_else(|| {
                let mut e = RuleError::at(
                    t.pos(),
                    "PRNTUTIL1",
                    format!("Unable to find deftemplate {t_name}."),
                );
                e.phase = Phase::Counted;
                e
            })?;
            templates.push(id);
        }
        members.push((var, templates));
    }
    let outer = scope.members.len();
    let mut compiled = Vec::new();
    for (var, templates) in members {
        let slot = scope.add(var);
        scope.members.push(slot);
        compiled.push((slot, templates));
    }
    let result = (|| {
        let query = expr(ctx, scope, &args[1])?;
        let actions = exprs(ctx, scope, &args[2..])?;
        Ok((query, actions))
    })();
    for &(slot, _) in &compiled {
        scope.names[slot] = Rc::from("");
    }
    scope.members.truncate(outer);
    let (query, actions) = result?;
    Ok(Expr::Query(Box::new(Query {
        kind,
        members: compiled,
        query,
        actions,
    })))
}

/// `(rel f1 f2 ...)` or `(template (slot v...) ...)` in assert and deffacts.
pub fn fact_spec(ctx: &mut Ctx, scope: &mut Scope, form: &Sexp) -> Result<FactSpec> {
    let items = form.list().ok_or_else(|| {
        syntax(form.pos(), "RHS patterns (expected a fact in parentheses)")
            .echo(Echo::Token(form.pos()))
    })?;
    let name = items
        .first()
        .and_then(Sexp::symbol)
        .filter(|n| !matches!(*n, "=" | ":"));
    let name = name.ok_or_else(|| {
        let what = "first field of a RHS pattern (a fact starts with a symbol)";
        syntax(form.pos(), what).echo(Echo::Through(form.pos()))
    })?;
    let pos = form.pos();
    // A constraint's connectives belong to patterns, not to the facts made.
    let connective = |f: &Sexp| matches!(f, Sexp::Atom(Atom::And | Atom::Or | Atom::Not, _));
    let templated = ctx
        .templates
        .get(name)
        .is_some_and(|id| !ctx.templates.list[id].implied);
    let in_fact = |f: &Sexp| match f {
        Sexp::List(parts, _) if templated => parts.iter().find(|p| connective(p)).map(Sexp::pos),
        f => connective(f).then(|| f.pos()),
    };
    if let Some(at) = items[1..].iter().find_map(in_fact) {
        let what = if templated {
            "deftemplate pattern"
        } else {
            "RHS patterns"
        };
        return Err(syntax(at, what));
    }
    match ctx.templates.get(name) {
        Some(id) if !ctx.templates.list[id].implied => {
            let mut slots = Vec::new();
            for pair in &items[1..] {
                let parts = pair
                    .list()
                    .ok_or_else(|| syntax(pair.pos(), "a template fact (expected (slot value))"))?;
                let slot_name = parts
                    .first()
                    .and_then(Sexp::symbol)
                    .ok_or_else(|| syntax(pair.pos(), "a slot"))?;
                let template = &ctx.templates.list[id];
                let slot = template
                    .slot_named(slot_name)
                    .map_err(|e| e.or_at(pair.pos()))?;
                if slots.iter().any(|&(s, _)| s == slot) {
                    return Err(twice(parts[0].pos(), slot_name));
                }
                let single = !template.slots[slot].multi;
                let values = exprs(ctx, scope, &parts[1..])?;
                // CLIPS refuses, as it reads it, what cannot be one field.
                let many = match values.as_slice() {
                    [Expr::MultiLocal(_)] => true,
                    [one] => Constraints::only_multifield(one),
                    _ => true,
                };
                if single && many {
                    return Err(RuleError::at(
                        pair.pos(),
                        "TMPLTDEF2",
                        format!("The single field slot {slot_name} can only contain a single field value."),
                    ));
                }
                if ctx.settings.static_checks {
                    let def = ctx.templates.list[id].slots.get(slot);
                    check_literal(def, name, &values)
                        .map_err(|e| e.or_at(pair.pos()).echo(Echo::Through(pair.pos())))?;
                }
                slots.push((slot, values));
            }
            Ok(FactSpec {
                template: id,
                slots,
                pos,
            })
        }
        _ => {
            let id = ctx.templates.implied(name).map_err(|e| e.or_at(pos))?;
            Ok(FactSpec {
                template: id,
                slots: vec![(0, exprs(ctx, scope, &items[1..])?)],
                pos,
            })
        }
    }
}

/// Static constraint checking: a slot given only constants must satisfy its
/// constraints before the command or construct runs.
fn check_literal(def: Option<&SlotDef>, template: &str, values: &[Expr]) -> Result<()> {
    let Some(def) = def else { return Ok(()) };
    let mut literal = Vec::with_capacity(values.len());
    for v in values {
        match v {
            Expr::Const(c) => literal.push(c.clone()),
            _ => return Ok(()),
        }
    }
    let value = if def.multi {
        Value::multi(literal)
    } else {
        match literal.pop() {
            Some(v) => v,
            None => return Ok(()),
        }
    };
    match def.violated(template, &value) {
        None => Ok(()),
        Some((why, e)) => Err(RuleError::new(
            "CSTRNCHK1",
            format!("A literal slot value found in the assert command\n{why}"),
        )
        .hint(e.message.clone())),
    }
}

// ---------------------------------------------------------------- constructs

/// A deftemplate. `functions` says which names are deffunctions or generics;
/// `eval` evaluates a slot's `default` expressions, once, as CLIPS does when
/// it reads them.
pub fn deftemplate(
    form: &[Sexp],
    pos: Pos,
    functions: &dyn Fn(&str) -> Option<Arity>,
    eval: &mut dyn FnMut(&Expr) -> Result<Value>,
) -> Result<Template> {
    let name = form
        .get(1)
        .and_then(Sexp::symbol)
        .ok_or_else(|| syntax(pos, "deftemplate"))?;
    let mut slots: Vec<SlotDef> = Vec::new();
    for item in &form[2..] {
        if matches!(item, Sexp::Atom(Atom::Value(Value::Str(_)), _)) {
            continue; // the comment
        }
        let parts = item
            .list()
            .ok_or_else(|| syntax(item.pos(), "deftemplate"))?;
        let multi = match item.head() {
            Some("slot" | "field") => false,
            Some("multislot" | "multifield") => true,
            _ => {
                return Err(syntax(
                    item.pos(),
                    "deftemplate (expected slot or multislot)",
                ))
            }
        };
        let slot_name = parts
            .get(1)
            .and_then(Sexp::symbol)
            .ok_or_else(|| syntax(item.pos(), "deftemplate slot"))?;
        if slots.iter().any(|s| &*s.name == slot_name) {
            return Err(twice(parts[1].pos(), slot_name));
        }
        let mut slot = SlotDef::new(slot_name, multi);
        let mut parsed = Parsed::default();
        let mut default: Option<(&Sexp, bool)> = None;
        for attr in &parts[2..] {
            let values = attr
                .list()
                .ok_or_else(|| syntax(attr.pos(), "deftemplate").echo(Echo::Token(attr.pos())))?;
            let head = values.first();
            let Some(name) = head.and_then(Sexp::symbol) else {
                let at = head.map_or(attr.pos(), Sexp::pos);
                return Err(syntax(at, "deftemplate").echo(Echo::Token(at)));
            };
            let name_pos = values[0].pos();
            match name {
                "default" | "default-dynamic" => {
                    if default.is_some() {
                        return Err(RuleError::at(
                            name_pos,
                            "PRNTUTIL5",
                            "The default attribute has already been parsed.",
                        )
                        .echo(Echo::Token(name_pos)));
                    }
                    let dynamic = name == "default-dynamic";
                    slot.default = slot_default(attr, multi, dynamic, functions, eval)?;
                    default = Some((attr, dynamic));
                }
                name if constraints::ATTRIBUTES.contains(&name) => {
                    slot.constraints.parse(attr, multi, &mut parsed)?
                }
                _ => {
                    return Err(syntax(name_pos, "slot attributes").echo(Echo::Token(name_pos)));
                }
            }
        }
        slot.constraints.check_conflicts(item.pos())?;
        if let Some((_, dynamic)) = default {
            let given: Vec<Expr> = match &slot.default {
                SlotDefault::Static(values) => values.iter().cloned().map(Expr::Const).collect(),
                SlotDefault::Dynamic(exprs) => exprs.clone(),
                SlotDefault::Derive | SlotDefault::Required => Vec::new(),
            };
            let checked = matches!(
                slot.default,
                SlotDefault::Static(_) | SlotDefault::Dynamic(_)
            );
            if let Some(violation) = checked
                .then(|| slot.constraints.check_default(&given))
                .flatten()
            {
                let what = if violation == Violation::FunctionReturn {
                    "The function return value"
                } else {
                    "An expression"
                };
                let place = if dynamic {
                    "default-dynamic"
                } else {
                    "default"
                };
                return Err(RuleError::at(
                    item.pos(),
                    "CSTRNCHK1",
                    format!(
                        "{what} found in the {place} attribute\n{}",
                        slot.constraints.explain(violation, slot_name)
                    ),
                )
                .echo(Echo::Through(item.pos())));
            }
        }
        slots.push(slot);
    }
    Ok(Template {
        name: Rc::from(name),
        slots,
        implied: false,
        module: 0,
    })
}

/// A slot's `default` or `default-dynamic` attribute (`attr`), read as CLIPS
/// reads it: `?NONE` or `?DERIVE` alone, or expressions without local
/// variables, one value for a single-field slot. A `default` is evaluated
/// now, by `eval`; a `default-dynamic` at each assert.
fn slot_default(
    attr: &Sexp,
    multi: bool,
    dynamic: bool,
    functions: &dyn Fn(&str) -> Option<Arity>,
    eval: &mut dyn FnMut(&Expr) -> Result<Value>,
) -> Result<SlotDefault> {
    let items = attr.list().unwrap_or_default();
    let values = items.get(1..).unwrap_or_default();
    let what = if dynamic {
        "default-dynamic attribute"
    } else {
        "default attribute"
    };
    for (i, v) in values.iter().enumerate() {
        match v {
            Sexp::Atom(Atom::Var(name), p) => {
                let special = !dynamic && i == 0 && (name == "NONE" || name == "DERIVE");
                if !special {
                    return Err(syntax(*p, what).echo(Echo::Token(*p)));
                }
                if let Some(next) = values.get(1) {
                    return Err(syntax(next.pos(), what).echo(Echo::Token(next.pos())));
                }
                return Ok(if name == "NONE" {
                    SlotDefault::Required
                } else {
                    SlotDefault::Derive
                });
            }
            Sexp::Atom(Atom::MultiVar(_), p) => {
                return Err(syntax(*p, what).echo(Echo::Token(*p)));
            }
            other if has_local_variable(other) => {
                return Err(syntax(other.pos(), what).echo(Echo::Through(other.pos())));
            }
            _ => {}
        }
    }
    let mut templates = Templates::default();
    let mut ctx = Ctx {
        templates: &mut templates,
        builtin: |_| Some(Arity::Own),
        functions,
        globals: &|_, _| None,
        settings: Settings::default(),
        strict: true,
        what: "a default",
        addresses: &[],
    };
    let exprs = exprs(&mut ctx, &mut Scope::default(), values)?;
    let single = || {
        RuleError::at(
            attr.pos(),
            "DEFAULT1",
            "The default value for a single field slot must be a single field value",
        )
        .echo(Echo::Through(attr.pos()))
    };
    if !multi && (exprs.len() != 1 || Constraints::only_multifield(&exprs[0])) {
        return Err(single());
    }
    if dynamic {
        return Ok(SlotDefault::Dynamic(exprs));
    }
    let mut out = Vec::new();
    for e in &exprs {
        match eval(e)? {
            Value::Multi(items) if multi => out.extend(items.iter().cloned()),
            Value::Multi(_) => return Err(single()),
            v => out.push(v),
        }
    }
    Ok(SlotDefault::Static(out))
}

/// Whether a form names a local variable (`?x`, `$?x`) anywhere in it.
fn has_local_variable(form: &Sexp) -> bool {
    match form {
        Sexp::Atom(Atom::Var(_) | Atom::MultiVar(_), _) => true,
        Sexp::Atom(..) => false,
        Sexp::List(items, _) => items.iter().any(has_local_variable),
    }
}

pub fn defrule(templates: &mut Templates, form: &[Sexp], pos: Pos) -> Result<RuleAst> {
    let name = form
        .get(1)
        .and_then(Sexp::symbol)
        .ok_or_else(|| syntax(pos, "defrule"))?
        .to_string();
    let mut at = 2;
    let mut comment = None;
    if let Some(Sexp::Atom(Atom::Value(Value::Str(s)), _)) = form.get(at) {
        comment = Some(s.to_string());
        at += 1;
    }
    let mut salience = None;
    let mut auto_focus = false;
    if form.get(at).and_then(Sexp::head) == Some("declare") {
        // CLIPS's messages, each at the token it stops on: `declare statement`
        // for what is not a property or one value too many, a property's own
        // for its value.
        for prop in &form[at].list().expect("a list")[1..] {
            let items = prop
                .list()
                .ok_or_else(|| syntax(prop.pos(), "declare statement"))?;
            let head = items.first().map_or(prop.pos(), Sexp::pos);
            if let Some(extra) = items.get(2) {
                return Err(syntax(extra.pos(), "declare statement"));
            }
            match (prop.head(), items.get(1)) {
                (Some("salience"), Some(value)) => salience = Some(value.clone()),
                (Some("salience"), None) => {
                    return Err(RuleError::at(
                        head,
                        "EXPRNPSR2",
                        "Expected a constant, variable, or expression.",
                    )
                    .parsing()
                    .echo(Echo::TokenClose(head)))
                }
                (Some("auto-focus"), Some(value)) => match value.symbol() {
                    Some("TRUE") => auto_focus = true,
                    Some("FALSE") => auto_focus = false,
                    _ => return Err(syntax(value.pos(), "auto-focus statement")),
                },
                (Some("auto-focus"), None) => {
                    return Err(syntax(head, "auto-focus statement").echo(Echo::TokenClose(head)))
                }
                _ => return Err(syntax(head, "declare statement")),
            }
        }
        at += 1;
    }
    let arrow = form[at..].iter().position(|f| f.symbol() == Some("=>"));
    let arrow = arrow.map_or(form.len(), |a| a + at);
    // Truth maintenance: the facts this rule asserts last only as long as the
    // partial match of its `(logical ...)` CEs, which come first (as in CLIPS).
    let mut body = &form[at..arrow];
    let mut lhs = Vec::new();
    while let Some(f) = body.first().filter(|f| f.head() == Some("logical")) {
        let inner = &f.list().expect("a list")[1..];
        if inner.is_empty() {
            return Err(syntax(f.pos(), "logical (it takes conditional elements)"));
        }
        lhs.extend(ces(templates, inner)?);
        body = &body[1..];
    }
    let logical = lhs.len();
    lhs.extend(ces(templates, body)?);
    // CLIPS reads the CEs before it finds the rule's end instead of `=>`,
    // so an error among them is the one it names.
    if arrow == form.len() {
        return Err(syntax(pos, "defrule")
            .hint(format!("defrule {name} has no =>"))
            .echo(Echo::Whole));
    }
    Ok(RuleAst {
        name,
        comment,
        salience,
        auto_focus,
        lhs,
        logical,
        rhs: form[arrow + 1..].to_vec(),
        pos,
    })
}

/// A list of CEs, each perhaps bound to a fact address (`?f <- (pattern)`).
fn ces(templates: &mut Templates, forms: &[Sexp]) -> Result<Vec<Ce>> {
    let mut out = Vec::new();
    let mut pending_address: Option<(String, Pos)> = None;
    let mut i = 0;
    while i < forms.len() {
        let f = &forms[i];
        // CLIPS reads `?f`, then `<-`, then `(`, and names the token that
        // is not what it wanted (the rule's `)` when there is none).
        let binding = |next: Option<&Sexp>, after: Pos| {
            let echo = match next {
                Some(n) => Echo::Token(n.pos()),
                None => Echo::TokenClose(after),
            };
            syntax(
                after,
                "binding patterns (a variable before a pattern needs <- and a pattern)",
            )
            .echo(echo)
        };
        if let Sexp::Atom(Atom::Var(v), p) = f {
            if forms.get(i + 1).and_then(Sexp::symbol) != Some("<-") {
                return Err(binding(forms.get(i + 1), *p));
            }
            if !matches!(forms.get(i + 2), Some(Sexp::List(..))) {
                return Err(binding(forms.get(i + 2), forms[i + 1].pos()));
            }
            pending_address = Some((v.clone(), *p));
            i += 2;
            continue;
        }
        let mut ce = conditional(templates, f, false)?;
        if let Some((var, p)) = pending_address.take() {
            match &mut ce {
                Ce::Pattern(pattern) => pattern.address = Some(var),
                _ => {
                    return Err(RuleError::at(
                        p,
                        "RULEPSR1",
                        "only a pattern can be bound to a fact address",
                    ))
                }
            }
        }
        out.push(ce);
        i += 1;
    }
    if let Some((_, p)) = pending_address {
        return Err(syntax(p, "defrule (a variable before a pattern needs <-)"));
    }
    Ok(out)
}

/// One CE; `negated` inside `not`, `exists` or `forall`.
fn conditional(templates: &mut Templates, form: &Sexp, negated: bool) -> Result<Ce> {
    let items = form
        .list()
        .ok_or_else(|| syntax(form.pos(), "defrule (a pattern is a list)"))?;
    let several = |templates: &mut Templates, negated: bool| -> Result<Vec<Ce>> {
        items[1..]
            .iter()
            .map(|f| conditional(templates, f, negated))
            .collect()
    };
    match form.head() {
        Some("not") if items.len() == 2 => {
            Ok(Ce::Not(Box::new(conditional(templates, &items[1], true)?)))
        }
        Some("not") => Err(syntax(form.pos(), "not (it takes one conditional element)")),
        Some("exists") => Ok(Ce::Exists(several(templates, true)?)),
        Some("and") => Ok(Ce::And(several(templates, negated)?)),
        Some("or") => Ok(Ce::Or(several(templates, negated)?)),
        Some("test") if items.len() == 2 => Ok(Ce::Test(items[1].clone())),
        // CLIPS finds this once it has read on to the logical CE's first CE.
        Some("logical") if negated => {
            let next = items.get(1).map_or(form.pos(), Sexp::pos);
            Err(RuleError::at(
                next,
                "RULELHS1",
                "The logical CE cannot be used within a not/exists/forall CE.",
            )
            .echo(Echo::Before(next)))
        }
        Some("logical") => Err(RuleError::at(
            form.pos(),
            "RULELHS1",
            "The logical CE must be at the top level of the LHS, before the other CEs",
        )),
        Some("forall") => {
            // (forall A B...) = (not (and A (not (and B...))))
            let mut inner = several(templates, true)?;
            if inner.is_empty() {
                return Err(syntax(form.pos(), "forall"));
            }
            let first = inner.remove(0);
            Ok(Ce::Not(Box::new(Ce::And(vec![
                first,
                Ce::Not(Box::new(Ce::And(inner))),
            ]))))
        }
        Some("=" | ":") => {
            Err(syntax(form.pos(), "the field field of a pattern")
                .echo(Echo::Token(items[0].pos())))
        }
        Some(name) => pattern(templates, name, &items[1..], form.pos())
            .map_err(|e| match e.id {
                // Found at the pattern's first field, which CLIPS has just read.
                "CSTRCPSR3" => e.echo(Echo::Token(items[0].pos())),
                _ => e,
            })
            .map(Ce::Pattern),
        None => Err(syntax(
            form.pos(),
            "the first field of a pattern (a pattern starts with a symbol)",
        )
        .echo(match items.first() {
            Some(first) => Echo::Token(first.pos()),
            None => Echo::AtPlace,
        })),
    }
}

/// A slot named twice in a deftemplate, a fact or a pattern, found at its name.
fn twice(name_at: Pos, slot: &str) -> RuleError {
    RuleError::at(
        name_at,
        "PRNTUTIL5",
        format!("The slot {slot} has already been parsed."),
    )
    .echo(Echo::Token(name_at))
}

fn pattern(templates: &mut Templates, name: &str, rest: &[Sexp], pos: Pos) -> Result<Pattern> {
    match templates.get(name) {
        Some(id) if !templates.list[id].implied => {
            let mut parts = Vec::new();
            for item in rest {
                let list = item.list().ok_or_else(|| {
                    syntax(
                        item.pos(),
                        "a template pattern (expected (slot constraint))",
                    )
                })?;
                let slot_name = item.head().ok_or_else(|| syntax(item.pos(), "a slot"))?;
                let template = &templates.list[id];
                let slot = template
                    .slot_named(slot_name)
                    .map_err(|e| e.or_at(item.pos()))?;
                let seen = |p: &PatternPart| matches!(p, PatternPart::Single(s, _) | PatternPart::Multi(s, _) if *s == slot);
                if parts.iter().any(seen) {
                    return Err(twice(list[0].pos(), slot_name));
                }
                let fields = fields(&list[1..])?;
                if template.slots[slot].multi {
                    parts.push(PatternPart::Multi(slot, fields));
                } else {
                    match <[Field; 1]>::try_from(fields) {
                        Ok([f]) if !f.multi => parts.push(PatternPart::Single(slot, f)),
                        _ => {
                            return Err(RuleError::at(
                                item.pos(),
                                "PATTERN1",
                                format!("slot {slot_name} of {name} is single-field; give one field constraint"),
                            ))
                        }
                    }
                }
            }
            Ok(Pattern {
                address: None,
                template: id,
                parts,
                pos,
            })
        }
        _ => {
            let id = templates.implied(name).map_err(|e| e.or_at(pos))?;
            Ok(Pattern {
                address: None,
                template: id,
                parts: vec![PatternPart::Multi(0, fields(rest)?)],
                pos,
            })
        }
    }
}

/// Split a run of atoms into fields at the connective boundaries.
fn fields(atoms: &[Sexp]) -> Result<Vec<Field>> {
    let mut fields = Vec::new();
    let mut i = 0;
    while i < atoms.len() {
        let start = i;
        // A field is term (connective term)*, where a term may start with ~.
        loop {
            while matches!(atoms.get(i), Some(Sexp::Atom(Atom::Not, _))) {
                i += 1;
            }
            match atoms.get(i) {
                Some(Sexp::Atom(Atom::Colon | Atom::Equal, _)) => i += 2,
                Some(_) => i += 1,
                None => return Err(syntax(atoms[start].pos(), "a field constraint")),
            }
            if matches!(atoms.get(i), Some(Sexp::Atom(Atom::And | Atom::Or, _))) {
                i += 1;
            } else {
                break;
            }
        }
        fields.push(field(&atoms[start..i])?);
    }
    Ok(fields)
}

fn field(atoms: &[Sexp]) -> Result<Field> {
    let pos = atoms[0].pos();
    let mut multi = false;
    let mut bind = None;
    let mut rest = atoms;
    match &atoms[0] {
        Sexp::Atom(Atom::MultiWild, _) | Sexp::Atom(Atom::Wild, _) if atoms.len() == 1 => {
            return Ok(Field {
                multi: matches!(atoms[0], Sexp::Atom(Atom::MultiWild, _)),
                bind: None,
                alternatives: vec![],
                pos,
            })
        }
        Sexp::Atom(Atom::Var(v), _) | Sexp::Atom(Atom::MultiVar(v), _)
            if atoms.len() == 1 || matches!(atoms[1], Sexp::Atom(Atom::And, _)) =>
        {
            multi = matches!(atoms[0], Sexp::Atom(Atom::MultiVar(_), _));
            bind = Some(v.clone());
            rest = if atoms.len() > 1 { &atoms[2..] } else { &[] };
        }
        Sexp::Atom(Atom::MultiWild, _)
            if matches!(atoms.get(1), Some(Sexp::Atom(Atom::And, _))) =>
        {
            multi = true;
            rest = &atoms[2..];
        }
        Sexp::Atom(Atom::Wild, _) if matches!(atoms.get(1), Some(Sexp::Atom(Atom::And, _))) => {
            rest = &atoms[2..];
        }
        _ => {}
    }
    // A multifield variable anywhere in the constraint makes the field a multifield
    // one, as in CLIPS: `~$?x` matches any number of fields unequal to `$?x`.
    multi |= rest
        .iter()
        .any(|a| matches!(a, Sexp::Atom(Atom::MultiVar(_), _)));
    let mut alternatives = vec![Vec::new()];
    let mut i = 0;
    while i < rest.len() {
        let mut negated = false;
        while let Sexp::Atom(Atom::Not, _) = rest[i] {
            negated = !negated;
            i += 1;
        }
        let kind = match &rest[i] {
            Sexp::Atom(Atom::Value(v), _) => TermKind::Literal(v.clone()),
            Sexp::Atom(Atom::Var(v) | Atom::MultiVar(v), _) => TermKind::Var(v.clone()),
            Sexp::Atom(Atom::Colon, _) => {
                i += 1;
                TermKind::Predicate(
                    rest.get(i)
                        .cloned()
                        .ok_or_else(|| syntax(pos, "a predicate constraint"))?,
                )
            }
            Sexp::Atom(Atom::Equal, _) => {
                i += 1;
                TermKind::ReturnValue(
                    rest.get(i)
                        .cloned()
                        .ok_or_else(|| syntax(pos, "a return-value constraint"))?,
                )
            }
            // CLIPS reads the `(` and stops there.
            other @ Sexp::List(..) => {
                return Err(syntax(other.pos(), "defrule (a list inside a pattern)")
                    .echo(Echo::Token(other.pos())))
            }
            other => return Err(syntax(other.pos(), "a field constraint")),
        };
        alternatives
            .last_mut()
            .expect("one")
            .push(Term { negated, kind });
        i += 1;
        match rest.get(i) {
            Some(Sexp::Atom(Atom::And, _)) => i += 1,
            Some(Sexp::Atom(Atom::Or, _)) => {
                alternatives.push(Vec::new());
                i += 1;
            }
            _ => {}
        }
    }
    if alternatives.len() == 1 && alternatives[0].is_empty() {
        alternatives.clear();
    }
    Ok(Field {
        multi,
        bind,
        alternatives,
        pos,
    })
}
