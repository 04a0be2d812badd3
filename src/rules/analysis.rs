//! Rule analysis: `or` expanded into disjuncts, variables given slots, each
//! field constraint split into the part the alpha network can test alone
//! (constants) and the part a join tests (variables), and the shared
//! variables a join hashes on (CLIPS's analysis.c, reorder.c, rulebld.c).

use std::rc::Rc;

use super::ast::{Ce, Expr, Field, Pattern, PatternPart, RuleAst, TermKind};
use super::error::{Echo, Result, RuleError};
use super::facts::Templates;
use super::lexer::{Atom, Sexp};
use super::parser::{self, Ctx, Scope, Settings};
use super::value::Value;

/// A field test. `Eq`/`Pred` reference slots of the join's environment.
#[derive(Clone, Debug)]
pub enum Test {
    Literal(Value),
    Var(usize),
    Predicate(Expr),
    ReturnValue(Expr),
    Not(Box<Test>),
    And(Vec<Test>),
    Or(Vec<Test>),
}

impl Test {
    pub fn uses_variables(&self) -> bool {
        match self {
            Test::Literal(_) => false,
            Test::Var(_) => true,
            Test::Predicate(e) | Test::ReturnValue(e) => expr_uses_variables(e),
            Test::Not(t) => t.uses_variables(),
            Test::And(ts) | Test::Or(ts) => ts.iter().any(Test::uses_variables),
        }
    }
}

fn expr_uses_variables(e: &Expr) -> bool {
    match e {
        Expr::Const(_) | Expr::Global(_) => false,
        Expr::Call(c) => c.args.iter().any(expr_uses_variables),
        _ => true,
    }
}

/// The alpha (single-fact) part of a pattern; equal specs share one alpha node.
#[derive(Clone, Debug)]
pub struct AlphaSpec {
    pub template: usize,
    pub parts: Vec<AlphaPart>,
    /// The elements its join hashes on (the join's `keys`). CLIPS 6.30
    /// hashes alpha memories and shares a pattern node only between
    /// patterns with the same hash expression, so patterns that differ only
    /// here are different nodes, visited newest first.
    pub right_hash: Vec<usize>,
    /// Join-time tests that read only this pattern's own variables
    /// (`?y&:(> ?y ?x)` with ?x bound in the same pattern, or `(p ?x ?x)`),
    /// as text with slots counted from the pattern's first. CLIPS tests
    /// these in the pattern network, so they make the node different.
    pub own_tests: String,
    /// The same tests as they are run: on the alpha node, before an entry
    /// is made, as (element, test with slots counted from the first
    /// element). Their join no longer runs them.
    pub own: Vec<(usize, Test)>,
}

#[derive(Clone, Debug)]
pub enum AlphaPart {
    Single(usize, Option<Test>),
    /// A multislot (or an ordered fact's fields), element by element.
    /// (is-multifield, constant test, value needed by a join or the RHS).
    Multi(usize, Vec<(bool, Option<Test>, bool)>),
}

impl AlphaSpec {
    /// The spec without the "value kept" flags, which never make two
    /// patterns different.
    pub fn bare(&self) -> AlphaSpec {
        let mut bare = self.clone();
        for part in &mut bare.parts {
            if let AlphaPart::Multi(_, elems) = part {
                for e in elems.iter_mut() {
                    e.2 = false;
                }
            }
        }
        bare
    }
}

/// What a join does with one element of an alpha match.
#[derive(Clone, Debug)]
pub struct ElemJoin {
    pub bind: Option<usize>,
    pub test: Option<Test>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum CondKind {
    Positive,
    Not,
    Exists,
    /// No pattern: the empty LHS, or a leading `test`.
    Top,
    /// `(not (and A B ...))`: passes its left token on while the group's own
    /// joins (A, B ... under the same parent, [`Condition::group`] of them
    /// just before it) extend that token by no match.
    NotGroup,
    /// `(exists A B ...)`: passes its left token on once while the group's
    /// joins extend it by at least one match.
    ExistsGroup,
}

/// One join of a rule: its pattern (absent for Top), how it binds and tests,
/// and the `test` CEs attached after it.
#[derive(Clone, Debug)]
pub struct Condition {
    pub kind: CondKind,
    pub alpha: Option<AlphaSpec>,
    pub address: Option<usize>,
    pub elems: Vec<ElemJoin>,
    pub tests: Vec<Expr>,
    /// Hash keys: (slot bound on the left, element index of this pattern).
    pub keys: Vec<(usize, usize)>,
    /// An element that must equal one of several left slots (`?x&?a|?b`):
    /// (those slots, the element). The right memory is hashed on it after
    /// `keys`, and a left token looks in one bucket per distinct value, so
    /// such a join does not test every fact (the left memory is hashed on
    /// `keys` alone).
    pub any_key: Option<(Vec<usize>, usize)>,
    /// Slots bound before this join (its left input's layout).
    pub base: usize,
    /// Slots its output tokens carry (base, plus the fact address and the
    /// element values of a positive pattern).
    pub out_len: usize,
    /// Left slots its tests and keys read; only these are gathered from the
    /// token chain when the join runs.
    pub needs: Vec<usize>,
    /// The left slots of its keys alone, ascending.
    pub key_needs: Vec<usize>,
    /// For NotGroup and ExistsGroup: how many conditions before it are the
    /// group's own (nested groups included); 0 for every other kind.
    pub group: usize,
}

impl Condition {
    /// A join without a pattern or tests, its slots starting at `base`.
    pub fn top_at(base: usize) -> Condition {
        Condition {
            kind: CondKind::Top,
            alpha: None,
            address: None,
            elems: Vec::new(),
            tests: Vec::new(),
            keys: Vec::new(),
            any_key: None,
            base,
            out_len: base,
            needs: Vec::new(),
            key_needs: Vec::new(),
            group: 0,
        }
    }

    /// Text that is equal for joins CLIPS would share.
    pub fn share_key(&self) -> String {
        let tests: Vec<_> = self.elems.iter().map(|e| &e.test).collect();
        without_positions(&format!(
            "{:?}|{:?}|{:?}|{:?}|{:?}",
            self.kind,
            self.alpha.as_ref().map(AlphaSpec::bare),
            tests,
            self.tests,
            self.keys
        ))
    }
}

/// Drop source positions from a Debug text, so equal code in two places
/// compares equal.
pub fn without_positions(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(i) = rest.find("pos: Pos {") {
        out.push_str(&rest[..i]);
        rest = &rest[i..];
        let end = rest.find('}').map_or(rest.len(), |e| e + 1);
        rest = &rest[end..];
    }
    out.push_str(rest);
    out
}

/// One disjunct of a rule, ready to be joined into the network.
#[derive(Clone, Debug)]
pub struct Disjunct {
    pub conditions: Vec<Condition>,
    /// The condition whose partial matches logically support what the rule
    /// asserts: the last of the `(logical ...)` CEs.
    pub logical: Option<usize>,
    pub scope: Scope,
    /// Shared, so firing the rule does not copy its actions.
    pub rhs: std::rc::Rc<[Expr]>,
    /// CLIPS's complexity of the rule ([`complexity`]).
    pub complexity: u32,
}

/// CLIPS's complexity of a rule (rulepsr.c's RuleComplexity), which the
/// lex, mea, complexity and simplicity strategies order by: 1 for each
/// pattern, and 1 for each test in it or after it: a constant or a
/// variable compared, or a function called (`and`, `or` and `not` count
/// only their arguments; a call's arguments do not count).
pub fn complexity(conditions: &[Condition]) -> u32 {
    fn test(t: &Test) -> u32 {
        match t {
            Test::Literal(_) | Test::Var(_) | Test::ReturnValue(_) => 1,
            Test::Predicate(e) => expr(e),
            Test::Not(t) => test(t),
            Test::And(ts) | Test::Or(ts) => ts.iter().map(test).sum(),
        }
    }
    fn expr(e: &Expr) -> u32 {
        match e {
            Expr::Const(_) | Expr::Local(_) | Expr::MultiLocal(_) | Expr::Global(_) => 0,
            Expr::Call(c) if matches!(&*c.name, "and" | "or" | "not") => {
                c.args.iter().map(expr).sum()
            }
            _ => 1,
        }
    }
    let tests = |t: &Option<Test>| t.as_ref().map_or(0, test);
    conditions
        .iter()
        .map(|c| {
            let mut n = u32::from(c.kind != CondKind::Top);
            if let Some(alpha) = &c.alpha {
                for part in &alpha.parts {
                    n += match part {
                        AlphaPart::Single(_, t) => tests(t),
                        AlphaPart::Multi(_, elems) => elems.iter().map(|e| tests(&e.1)).sum(),
                    };
                }
                n += alpha.own.iter().map(|(_, t)| test(t)).sum::<u32>();
            }
            n + c.elems.iter().map(|e| tests(&e.test)).sum::<u32>()
                + c.tests.iter().map(expr).sum::<u32>()
        })
        .sum()
}

/// Expand `or` (and flatten `and`) into a list of CE lists.
fn disjuncts(ces: &[Ce]) -> Result<Vec<Vec<Ce>>> {
    let mut out: Vec<Vec<Ce>> = vec![Vec::new()];
    for ce in ces {
        let options: Vec<Vec<Ce>> = match ce {
            Ce::And(inner) => disjuncts(inner)?,
            Ce::Or(alternatives) => {
                let mut all = Vec::new();
                for alt in alternatives {
                    all.extend(disjuncts(std::slice::from_ref(alt))?);
                }
                all
            }
            other => vec![vec![other.clone()]],
        };
        let mut next = Vec::new();
        for prefix in &out {
            for option in &options {
                let mut v = prefix.clone();
                v.extend(option.iter().cloned());
                next.push(v);
            }
        }
        out = next;
    }
    Ok(out)
}

pub fn analyse(
    templates: &mut Templates,
    builtin: fn(&str) -> Option<super::ast::Arity>,
    functions: &dyn Fn(&str) -> Option<super::ast::Arity>,
    globals: &dyn Fn(&Templates, &str) -> Option<Rc<str>>,
    settings: Settings,
    rule: &RuleAst,
) -> Result<Vec<Disjunct>> {
    let mut result = Vec::new();
    // The logical CEs expanded apart, so each disjunct knows how many of its CEs
    // they are (the product is in the order `disjuncts` gives the whole LHS).
    let (logical, rest) = rule.lhs.split_at(rule.logical);
    let heads = disjuncts(logical)?;
    let tails = disjuncts(rest)?;
    let expanded = heads.iter().flat_map(|h| {
        tails
            .iter()
            .map(move |t| (h.len(), h.iter().chain(t).cloned().collect::<Vec<Ce>>()))
    });
    for (n_logical, ces) in expanded {
        let mut scope = Scope::default();
        let mut conditions: Vec<Condition> = Vec::new();
        let mut logical_at = None;
        let what = "RHS of defrule";
        for (i, ce) in ces.iter().enumerate() {
            if i == n_logical && n_logical > 0 {
                logical_at = conditions.len().checked_sub(1);
            }
            let mut ctx = Ctx {
                templates,
                builtin,
                functions,
                globals,
                settings,
                strict: true,
                what,
                addresses: &[],
            };
            add_ce(&mut ctx, &mut scope, rule, ce, i + 1, &mut conditions)?;
        }
        if conditions.is_empty() {
            conditions.push(top(&scope));
        }
        if n_logical > 0 && n_logical == ces.len() {
            logical_at = Some(conditions.len() - 1);
        }
        for cond in &mut conditions {
            cond.needs = needed_slots(cond);
            cond.key_needs = cond.keys.iter().map(|&(s, _)| s).collect();
            cond.key_needs.sort_unstable();
            cond.key_needs.dedup();
        }
        let mut rhs_scope = scope.clone();
        let addresses: Vec<(String, usize)> = ces
            .iter()
            .filter_map(|ce| match ce {
                Ce::Pattern(p) => Some((p.address.clone()?, p.template)),
                _ => None,
            })
            .collect();
        let mut ctx = Ctx {
            templates,
            builtin,
            functions,
            globals,
            settings,
            strict: true,
            what,
            addresses: &addresses,
        };
        let rhs = rule
            .rhs
            .iter()
            .map(|f| parser::expr(&mut ctx, &mut rhs_scope, f))
            .collect::<Result<std::rc::Rc<[Expr]>>>()?;
        result.push(Disjunct {
            complexity: complexity(&conditions),
            conditions,
            logical: logical_at,
            scope: rhs_scope,
            rhs,
        });
    }
    Ok(result)
}

/// Appends the joins of one CE (`number` counts from 1 in the rule).
fn add_ce(
    ctx: &mut Ctx,
    scope: &mut Scope,
    rule: &RuleAst,
    ce: &Ce,
    number: usize,
    conditions: &mut Vec<Condition>,
) -> Result<()> {
    match ce {
        Ce::Test(form) => {
            let test = parser::expr(ctx, scope, form)
                .map_err(|e| undefined_in(e, form, scope, &format!("CE #{number}")))?;
            if conditions.is_empty() {
                conditions.push(top(scope));
            }
            conditions.last_mut().expect("one").tests.push(test);
        }
        Ce::Pattern(p) => conditions.push(pattern(ctx, scope, p, CondKind::Positive, number)?),
        Ce::Not(inner) => negation(
            ctx,
            scope,
            rule,
            true,
            std::slice::from_ref(&**inner),
            number,
            conditions,
        )?,
        Ce::Exists(list) => negation(ctx, scope, rule, false, list, number, conditions)?,
        Ce::And(_) | Ce::Or(_) => unreachable!("flattened by disjuncts"),
    }
    Ok(())
}

/// The joins of `(not X...)` (`negated`) or `(exists X...)`. Nested
/// negations fold first: `(not (not X))` is `(exists X)`, `(not (exists X))`
/// is `(not X)`, `(exists (not X))` is `(not X)`. One pattern is then a single
/// not or exists join; several CEs (`(not (and A B))`, `(exists A B)`, and
/// `forall`, which the parser writes as `(not (and A (not (and B...))))`) are
/// a group: their own joins, then a [`CondKind::NotGroup`] or
/// [`CondKind::ExistsGroup`] join. Variables bound inside are not seen after.
fn negation(
    ctx: &mut Ctx,
    scope: &mut Scope,
    rule: &RuleAst,
    mut negated: bool,
    mut inner: &[Ce],
    number: usize,
    conditions: &mut Vec<Condition>,
) -> Result<()> {
    loop {
        match inner {
            [Ce::Not(x)] => {
                negated = !negated;
                inner = std::slice::from_ref(&**x);
            }
            // (not (exists (or A B))) is one join, as in CLIPS: a group that
            // holds when no alternative does.
            [Ce::Exists(list)] if negated && has_or(list) => {
                let alternatives: Vec<Ce> = disjuncts(list)?
                    .into_iter()
                    .map(|alternative| Ce::Not(Box::new(Ce::And(alternative))))
                    .collect();
                return negation(ctx, scope, rule, false, &alternatives, number, conditions);
            }
            [Ce::Exists(list)] => inner = list,
            _ => break,
        }
    }
    let mut flat = Vec::new();
    flatten_and(inner, &mut flat);
    if flat.iter().any(|ce| matches!(ce, Ce::Or(_))) {
        if !negated {
            // (exists (or A B)) is (not (and (not A) (not B))): one match for
            // each left token that any alternative matches, as CLIPS gives it
            // (CLIPS builds exists as a not of a not).
            let owned: Vec<Ce> = flat.into_iter().cloned().collect();
            let alternatives = disjuncts(&owned)?
                .into_iter()
                .map(|alternative| Ce::Not(Box::new(Ce::And(alternative))))
                .collect();
            let none = Ce::And(alternatives);
            return negation(
                ctx,
                scope,
                rule,
                true,
                std::slice::from_ref(&none),
                number,
                conditions,
            );
        }
        // (not (or A B)) is (not A) (not B), as CLIPS builds it; an `or`
        // among several CEs is expanded first, as at the top of a rule.
        let owned: Vec<Ce> = flat.into_iter().cloned().collect();
        for alternative in disjuncts(&owned)? {
            negation(ctx, scope, rule, true, &alternative, number, conditions)?;
        }
        return Ok(());
    }
    let kind = if negated {
        CondKind::Not
    } else {
        CondKind::Exists
    };
    // One pattern, perhaps with tests after it, is one not or exists join
    // (as CLIPS builds it): the tests join its pattern's elements.
    let tests_only = |rest: &[&Ce]| rest.iter().all(|ce| matches!(ce, Ce::Test(_)));
    match flat.as_slice() {
        [] => return Err(unsupported(rule, "an empty not or exists")),
        [Ce::Pattern(p), rest @ ..] if tests_only(rest) => {
            if p.address.is_some() {
                return Err(RuleError::at(
                    p.pos,
                    "RULEPSR2",
                    "a pattern inside not cannot be bound to a fact address",
                ));
            }
            let left = scope.names.len();
            let mut cond = pattern(ctx, scope, p, kind, number)?;
            if rest.is_empty() || !cond.elems.is_empty() {
                for ce in rest {
                    let Ce::Test(form) = ce else { continue };
                    let test = Test::Predicate(
                        parser::expr(ctx, scope, form)
                            .map_err(|e| undefined_in(e, form, scope, &format!("CE #{number}")))?,
                    );
                    let last = &mut cond.elems.last_mut().expect("an element").test;
                    *last = Some(match last.take() {
                        None => test,
                        Some(Test::And(mut ts)) => {
                            ts.push(test);
                            Test::And(ts)
                        }
                        Some(t) => Test::And(vec![t, test]),
                    });
                }
                scope.truncate(left);
                conditions.push(Condition {
                    out_len: left,
                    ..cond
                });
                return Ok(());
            }
            // A pattern without elements has nowhere to test: a group.
            scope.truncate(left);
        }
        _ => {}
    }
    let left = scope.names.len();
    let start = conditions.len();
    if matches!(flat[0], Ce::Test(_)) {
        // A test first is a join of its own, on the group's left token.
        conditions.push(top(scope));
    }
    // CLIPS counts the CEs of a group on from the group's own number.
    for (k, ce) in flat.into_iter().enumerate() {
        add_ce(ctx, scope, rule, ce, number + k, conditions)?;
    }
    scope.truncate(left);
    let mut group = Condition::top_at(left);
    group.kind = if negated {
        CondKind::NotGroup
    } else {
        CondKind::ExistsGroup
    };
    group.group = conditions.len() - start;
    conditions.push(group);
    Ok(())
}

/// Whether an `or` is among CEs, within nested `and`s.
fn has_or(ces: &[Ce]) -> bool {
    let mut flat = Vec::new();
    flatten_and(ces, &mut flat);
    flat.iter().any(|ce| matches!(ce, Ce::Or(_)))
}

/// The CEs of nested `and`s, in order.
fn flatten_and<'a>(ces: &'a [Ce], out: &mut Vec<&'a Ce>) {
    for ce in ces {
        match ce {
            Ce::And(inner) => flatten_and(inner, out),
            other => out.push(other),
        }
    }
}

/// The left slots of `?a|?b|...`, when every alternative is a variable
/// bound on the left.
fn left_alternatives(t: &Test, left: usize) -> Option<Vec<usize>> {
    let Test::Or(alternatives) = t else {
        return None;
    };
    alternatives
        .iter()
        .map(|a| match a {
            Test::Var(s) if *s < left => Some(*s),
            _ => None,
        })
        .collect()
}

/// The conjuncts of each element's test that read no slot bound before
/// `left`, with slots renumbered from `left`, as text.
fn own_tests(elems: &[ElemJoin], left: usize) -> String {
    let mut text = String::new();
    for (i, e) in elems.iter().enumerate() {
        let conjuncts = match &e.test {
            Some(Test::And(ts)) => ts.as_slice(),
            Some(t) => std::slice::from_ref(t),
            None => continue,
        };
        for t in conjuncts {
            let mut slots = Vec::new();
            test_slots(t, &mut slots);
            if slots.iter().all(|&s| s >= left) {
                let mut t = t.clone();
                shift_test(&mut t, left);
                text.push_str(&format!("{i}:{t:?};"));
            }
        }
    }
    without_positions(&text)
}

/// Takes out of each element's test the conjuncts that read only this
/// pattern's elements (slots from `first`, the first element), renumbered
/// from it, for the alpha node to run. Hash keys are chosen before this, and
/// the conjuncts that read earlier slots, which keys stand for, stay.
fn take_own_tests(elems: &mut [ElemJoin], first: usize) -> Vec<(usize, Test)> {
    let mut own = Vec::new();
    for (i, e) in elems.iter_mut().enumerate() {
        let Some(test) = e.test.take() else {
            continue;
        };
        let conjuncts = match test {
            Test::And(ts) => ts,
            t => vec![t],
        };
        let mut rest = Vec::new();
        for t in conjuncts {
            let mut slots = Vec::new();
            test_slots(&t, &mut slots);
            if slots.iter().all(|&s| s >= first) && shiftable_test(&t) {
                let mut t = t;
                shift_test(&mut t, first);
                own.push((i, t));
            } else {
                rest.push(t);
            }
        }
        e.test = match rest.len() {
            0 => None,
            1 => rest.pop(),
            _ => Some(Test::And(rest)),
        };
    }
    own
}

/// Whether [`shift_test`] renumbers every slot the test reads.
fn shiftable_test(t: &Test) -> bool {
    fn shiftable(e: &Expr) -> bool {
        match e {
            Expr::Const(_) | Expr::Global(_) | Expr::Local(_) | Expr::MultiLocal(_) => true,
            Expr::Call(c) => c.args.iter().all(shiftable),
            Expr::If(c, a, b) => shiftable(c) && a.iter().chain(b.iter()).all(shiftable),
            _ => false,
        }
    }
    match t {
        Test::Literal(_) | Test::Var(_) => true,
        Test::Predicate(e) | Test::ReturnValue(e) => shiftable(e),
        Test::Not(t) => shiftable_test(t),
        Test::And(ts) | Test::Or(ts) => ts.iter().all(shiftable_test),
    }
}

/// Renumber the slots a test reads, counting from `by`.
fn shift_test(t: &mut Test, by: usize) {
    match t {
        Test::Literal(_) => {}
        Test::Var(s) => *s -= by,
        Test::Predicate(e) | Test::ReturnValue(e) => shift_expr(e, by),
        Test::Not(t) => shift_test(t, by),
        Test::And(ts) | Test::Or(ts) => ts.iter_mut().for_each(|t| shift_test(t, by)),
    }
}

/// Renumber the slots of a pattern's predicate (only the forms a
/// predicate can hold; actions never occur there).
fn shift_expr(e: &mut Expr, by: usize) {
    match e {
        Expr::Local(s) | Expr::MultiLocal(s) => *s -= by,
        Expr::Call(c) => c.args.iter_mut().for_each(|a| shift_expr(a, by)),
        Expr::If(c, a, b) => {
            shift_expr(c, by);
            a.iter_mut()
                .chain(b.iter_mut())
                .for_each(|x| shift_expr(x, by));
        }
        _ => {}
    }
}

/// The left slots a condition reads: in its tests, its test CEs and its keys.
fn needed_slots(cond: &Condition) -> Vec<usize> {
    let mut slots = Vec::new();
    for e in &cond.elems {
        if let Some(t) = &e.test {
            test_slots(t, &mut slots);
        }
    }
    for e in &cond.tests {
        expr_slots(e, &mut slots);
    }
    slots.extend(cond.keys.iter().map(|&(s, _)| s));
    slots.retain(|&s| s < cond.base);
    slots.sort_unstable();
    slots.dedup();
    slots
}

fn test_slots(t: &Test, out: &mut Vec<usize>) {
    match t {
        Test::Literal(_) => {}
        Test::Var(s) => out.push(*s),
        Test::Predicate(e) | Test::ReturnValue(e) => expr_slots(e, out),
        Test::Not(t) => test_slots(t, out),
        Test::And(ts) | Test::Or(ts) => ts.iter().for_each(|t| test_slots(t, out)),
    }
}

fn expr_slots(e: &Expr, out: &mut Vec<usize>) {
    e.visit(&mut |e| match e {
        Expr::Local(s) | Expr::MultiLocal(s) | Expr::FactSlot(s, _, _) => out.push(*s),
        _ => {}
    });
}

/// A variable of a `test` CE, or of a pattern's predicate or return-value
/// constraint, that nothing before binds is CLIPS's ANALYSIS4, which names the
/// expression and where it is (`CE #2`, `CE #1 slot y`, `CE #1 field #1`).
fn undefined_in(e: RuleError, form: &Sexp, scope: &Scope, at: &str) -> RuleError {
    /// The first unbound variable, and the innermost call it is an argument of.
    fn unbound<'a>(form: &'a Sexp, scope: &Scope) -> Option<(&'a str, &'a Sexp)> {
        let Sexp::List(items, _) = form else {
            return None;
        };
        items.iter().find_map(|item| match item {
            Sexp::Atom(Atom::Var(n) | Atom::MultiVar(n), _) => {
                scope.find(n).is_none().then_some((n.as_str(), form))
            }
            Sexp::Atom(..) => None,
            Sexp::List(..) => unbound(item, scope),
        })
    }
    if e.id != "PRCCODE3" {
        return e;
    }
    let Some((name, form)) = unbound(form, scope) else {
        return e;
    };
    let mut analysis = RuleError::at(
        e.pos.unwrap_or_default(),
        "ANALYSIS4",
        format!(
            "Variable ?{name} found in the expression {}\nwas referenced in {at} before being defined.",
            crate::rules::pretty::flat(form)
        ),
    );
    analysis.echo = Echo::Whole;
    analysis
}

fn unsupported(rule: &RuleAst, what: &str) -> RuleError {
    RuleError::at(
        rule.pos,
        "",
        format!(
            "defrule {}: {what} is outside asmplan's CLIPS subset",
            rule.name
        ),
    )
}

fn top(scope: &Scope) -> Condition {
    Condition::top_at(scope.names.len())
}

/// Where a field is in its pattern, for CLIPS's messages: a slot of a
/// deftemplate, or a field (from 1) of an ordered fact.
#[derive(Clone, Copy)]
enum Place {
    Slot(usize),
    Field(usize),
}

impl Place {
    fn text(self, ctx: &Ctx, template: usize) -> String {
        match self {
            Place::Slot(s) => format!("slot {}", ctx.templates.list[template].slots[s].name),
            Place::Field(k) => format!("field #{k}"),
        }
    }
}

/// The joins of pattern `p`, CE number `ce` of its rule (for CLIPS's messages).
fn pattern(
    ctx: &mut Ctx,
    scope: &mut Scope,
    p: &Pattern,
    kind: CondKind,
    ce: usize,
) -> Result<Condition> {
    let left = scope.names.len();
    // A fact address names a variable of its own: CLIPS refuses one bound
    // before, as an address (ANALYSIS1) or in a pattern (ANALYSIS2).
    if let Some(name) = p.address.as_deref().filter(|_| kind == CondKind::Positive) {
        if let Some(slot) = scope.find(name) {
            let (id, text) = if scope.addresses.contains(&slot) {
                (
                    "ANALYSIS1",
                    format!("Duplicate pattern-address ?{name} found in CE #{ce}."),
                )
            } else {
                (
                    "ANALYSIS2",
                    format!("Pattern-address ?{name} used in CE #{ce} was previously bound within a pattern CE."),
                )
            };
            return Err(RuleError::at(p.pos, id, text).echo(Echo::Whole));
        }
    }
    // Every positive pattern binds its fact address, named or not, so that
    // `?f <- (p)` and `(p)` give the same layout and share a join as in CLIPS.
    let address =
        (kind == CondKind::Positive).then(|| scope.add(p.address.as_deref().unwrap_or("")));
    if let (Some(slot), Some(_)) = (address, &p.address) {
        scope.addresses.push(slot);
    }
    let compile_field = |ctx: &mut Ctx,
                         scope: &mut Scope,
                         f: &Field,
                         slot: usize,
                         place: Place|
     -> Result<(Option<Test>, ElemJoin)> {
        // Every element occupies one slot (its value), named when it
        // introduces a variable: slots follow the pattern's shape, not its
        // variable names, so joins share as CLIPS shares them.
        let mut bound_test = None;
        let sole_var = match f.alternatives.as_slice() {
            [conj] if f.bind.is_none() => match conj.as_slice() {
                [t] if !t.negated => match &t.kind {
                    TermKind::Var(name) if scope.find(name).is_none() => Some(name.as_str()),
                    _ => None,
                },
                _ => None,
            },
            _ => None,
        };
        let mut introduced = sole_var;
        if let Some(name) = &f.bind {
            match scope.find(name) {
                Some(slot) => bound_test = Some(Test::Var(slot)),
                None => introduced = Some(name),
            }
        }
        if let Some(name) = introduced {
            scope.names[slot] = name.into();
        }
        let bind = introduced.map(|_| slot);
        let mut alternatives = Vec::new();
        for conj in &f.alternatives {
            let mut terms = Vec::new();
            for term in conj {
                let t = match &term.kind {
                    TermKind::Literal(v) => Test::Literal(v.clone()),
                    TermKind::Var(name) if sole_var == Some(name.as_str()) => continue,
                    TermKind::Var(name) => match scope.find(name) {
                        Some(slot) => Test::Var(slot),
                        None => {
                            return Err(RuleError::at(
                                f.pos,
                                "ANALYSIS4",
                                format!(
                                    "Variable ?{name} was referenced in CE #{ce} {} before being defined.",
                                    place.text(ctx, p.template)
                                ),
                            )
                            .echo(Echo::Whole))
                        }
                    },
                    TermKind::Predicate(form) | TermKind::ReturnValue(form) => {
                        let e = parser::expr(ctx, scope, form).map_err(|e| {
                            let at = format!("CE #{ce} {}", place.text(ctx, p.template));
                            undefined_in(e, form, scope, &at)
                        })?;
                        if matches!(term.kind, TermKind::Predicate(_)) {
                            Test::Predicate(e)
                        } else {
                            Test::ReturnValue(e)
                        }
                    }
                };
                terms.push(if term.negated {
                    Test::Not(Box::new(t))
                } else {
                    t
                });
            }
            if !terms.is_empty() {
                alternatives.push(if terms.len() == 1 {
                    terms.pop().expect("one")
                } else {
                    Test::And(terms)
                });
            }
        }
        let mut test = match alternatives.len() {
            0 => None,
            1 => alternatives.pop(),
            _ => Some(Test::Or(alternatives)),
        };
        if let Some(b) = bound_test {
            test = Some(match test {
                None => b,
                Some(t) => Test::And(vec![b, t]),
            });
        }
        // Constant-only tests go to the alpha node; the rest to the join.
        Ok(match test {
            Some(t) if !t.uses_variables() => (Some(t), ElemJoin { bind, test: None }),
            t => (None, ElemJoin { bind, test: t }),
        })
    };
    // The element layout: every single slot of the template in slot order
    // (mentioned or not), then the elements of each mentioned multislot.
    // A multislot of a deftemplate given as a bare `$?` is not mentioned:
    // it tests and binds nothing, and CLIPS shares such a pattern with one
    // that leaves the slot out.
    let template = &ctx.templates.list[p.template];
    let parts: Vec<&PatternPart> = p
        .parts
        .iter()
        .filter(|part| match part {
            PatternPart::Multi(_, fields) => {
                template.implied
                    || !matches!(fields.as_slice(), [f] if f.multi && f.bind.is_none() && f.alternatives.is_empty())
            }
            PatternPart::Single(..) => true,
        })
        .collect();
    let singles: Vec<usize> = (0..template.slots.len())
        .filter(|&s| !template.slots[s].multi)
        .collect();
    let n_multi: usize = parts
        .iter()
        .map(|part| match part {
            PatternPart::Multi(_, fields) => fields.len(),
            PatternPart::Single(..) => 0,
        })
        .sum();
    let base = scope.names.len();
    scope.names.extend(std::iter::repeat_n(
        std::rc::Rc::from(""),
        singles.len() + n_multi,
    ));
    let mut elems = vec![
        ElemJoin {
            bind: None,
            test: None
        };
        singles.len() + n_multi
    ];
    let implied = template.implied;
    let mut single_tests: Vec<Option<Test>> = vec![None; singles.len()];
    let mut next_multi = singles.len();
    let mut multis = Vec::new();
    for part in parts {
        match part {
            PatternPart::Single(slot, f) => {
                let k = singles
                    .iter()
                    .position(|s| s == slot)
                    .expect("a single slot");
                let (alpha, join) = compile_field(ctx, scope, f, base + k, Place::Slot(*slot))?;
                single_tests[k] = alpha;
                elems[k] = join;
            }
            PatternPart::Multi(slot, fields) => {
                let mut alpha_elems = Vec::new();
                for (k, f) in fields.iter().enumerate() {
                    let place = if implied {
                        Place::Field(k + 1)
                    } else {
                        Place::Slot(*slot)
                    };
                    let (alpha, join) = compile_field(ctx, scope, f, base + next_multi, place)?;
                    let keep = join.bind.is_some() || join.test.is_some();
                    alpha_elems.push((f.multi, alpha, keep));
                    elems[next_multi] = join;
                    next_multi += 1;
                }
                multis.push(AlphaPart::Multi(*slot, alpha_elems));
            }
        }
    }
    let mut parts: Vec<AlphaPart> = singles
        .iter()
        .zip(single_tests)
        .map(|(&s, t)| AlphaPart::Single(s, t))
        .collect();
    parts.extend(multis);
    // Hash on elements equal to a variable bound by an earlier pattern.
    let keys = elems
        .iter()
        .enumerate()
        .filter_map(|(i, e)| {
            let first = match &e.test {
                Some(Test::Var(s)) => Some(*s),
                Some(Test::And(ts)) => match ts.first() {
                    Some(Test::Var(s)) => Some(*s),
                    _ => None,
                },
                _ => None,
            }?;
            (first < left).then_some((first, i))
        })
        .collect::<Vec<_>>();
    let any_key = elems.iter().enumerate().find_map(|(i, e)| {
        if keys.iter().any(|&(_, k)| k == i) {
            return None;
        }
        let conjuncts = match &e.test {
            Some(Test::And(ts)) => ts.as_slice(),
            Some(t) => std::slice::from_ref(t),
            None => return None,
        };
        conjuncts
            .iter()
            .find_map(|t| left_alternatives(t, left))
            .map(|s| (s, i))
    });
    Ok(Condition {
        kind,
        alpha: Some(AlphaSpec {
            template: p.template,
            parts,
            right_hash: keys.iter().map(|&(_, elem)| elem).collect(),
            own_tests: own_tests(&elems, left),
            own: take_own_tests(&mut elems, left + usize::from(address.is_some())),
        }),
        address,
        elems,
        tests: Vec::new(),
        keys,
        any_key,
        base: left,
        out_len: scope.names.len(),
        needs: Vec::new(),
        key_needs: Vec::new(),
        group: 0,
    })
}
