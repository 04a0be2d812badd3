//! Evaluation of expressions and right-hand-side actions: control forms
//! (if, while, loop-for-count, progn$, switch, bind, return), fact actions
//! (assert, retract, modify, duplicate) and user deffunctions (CLIPS's
//! prccode.c, factrhs.c, dffnxexe.c).

use super::functions::{logical_name, printed};
use super::Engine;
use crate::rules::ast::{Expr, Op, Query, QueryKind, Target};
use crate::rules::error::{Result, RuleError, Unwound};
use crate::rules::modules::split_name;
use crate::rules::value::Value;

/// The deepest nesting of evaluation: expressions within expressions, through
/// deffunction calls (three levels per call of a recursive function, so that
/// `--max-depth 10000` fits). Each level takes about 2.5 KB of stack; the binary runs
/// the engine on a stack that holds this many.
pub const MAX_EVAL_DEPTH: usize = 40_000;

/// The most fields a multifield value may hold, and the longest string or symbol (in
/// bytes): a value that doubles on every firing reaches them in a few dozen steps
/// instead of exhausting memory.
pub const MAX_MULTIFIELD: usize = 1_000_000;
pub const MAX_STRING_BYTES: usize = 16 << 20;

/// How many facts a fact-set query passes over, looking for a member's next
/// fact, for one step of `--max-steps`.
pub const FACTS_PER_STEP: u64 = 64;

impl Engine {
    /// Evaluates an expression, within [`MAX_EVAL_DEPTH`]; a value it makes must fit
    /// [`MAX_MULTIFIELD`] and [`MAX_STRING_BYTES`].
    #[inline]
    pub fn eval(&mut self, e: &Expr, frame: &mut Vec<Value>) -> Result<Value> {
        match e {
            Expr::Const(v) => Ok(v.clone()),
            Expr::Local(s) | Expr::MultiLocal(s) => {
                Ok(frame.get(*s).cloned().unwrap_or(Value::Void))
            }
            Expr::TopLocal(s, name) => top_local(frame, *s, name),
            _ => {
                if self.eval_depth >= MAX_EVAL_DEPTH {
                    return Err(RuleError::new(
                        "",
                        format!(
                            "expressions and calls nested deeper than {MAX_EVAL_DEPTH} levels; \
                             is a recursion unbounded?"
                        ),
                    ));
                }
                self.eval_depth += 1;
                let result = self.eval_compound(e, frame);
                self.eval_depth -= 1;
                match result? {
                    Value::Multi(m) if m.len() > MAX_MULTIFIELD => Err(RuleError::new(
                        "",
                        format!(
                            "a multifield of {} fields is more than the {MAX_MULTIFIELD} a value may hold",
                            m.len()
                        ),
                    )),
                    Value::Str(t) | Value::Symbol(t) if t.len() > MAX_STRING_BYTES => {
                        Err(RuleError::new(
                            "",
                            format!(
                                "a string of {} bytes is longer than the {} MB a value may hold",
                                t.len(),
                                MAX_STRING_BYTES >> 20
                            ),
                        ))
                    }
                    v => Ok(v),
                }
            }
        }
    }

    /// Counts one step of a loop or one deffunction call against `--max-steps`.
    #[inline]
    pub(crate) fn step(&mut self) -> Result<()> {
        self.steps += 1;
        if self.steps > self.limits.max_steps {
            return Err(RuleError::new(
                "",
                format!(
                    "stopped after {} loop iterations and function calls (--max-steps); a loop may not end",
                    self.limits.max_steps
                ),
            ));
        }
        Ok(())
    }

    fn eval_compound(&mut self, e: &Expr, frame: &mut Vec<Value>) -> Result<Value> {
        match e {
            Expr::Const(v) => Ok(v.clone()),
            Expr::Local(s) | Expr::MultiLocal(s) => {
                Ok(frame.get(*s).cloned().unwrap_or(Value::Void))
            }
            Expr::TopLocal(s, name) => top_local(frame, *s, name),
            Expr::Global(g) => self.global_values.get(g).cloned().ok_or_else(|| {
                let (_, name) = split_name(g);
                RuleError::new("GLOBLDEF1", format!("Global variable ?*{name}* is unbound"))
            }),
            Expr::Call(call) => {
                if let Some(op) = call.op {
                    let a = self
                        .eval(&call.args[0], frame)
                        .map_err(|e| returned_false(e, &call.name, 1))?;
                    let b = self
                        .eval(&call.args[1], frame)
                        .map_err(|e| returned_false(e, &call.name, 2))?;
                    if let Some(v) = fast_op(op, &a, &b) {
                        return Ok(v);
                    }
                    return self
                        .builtin(&call.name, vec![a, b])
                        .map_err(|e| e.or_at(call.pos));
                }
                match &*call.name {
                    "and" => {
                        for a in &call.args {
                            if !self.eval(a, frame)?.is_true() {
                                return Ok(Value::bool(false));
                            }
                        }
                        return Ok(Value::bool(true));
                    }
                    "or" => {
                        for a in &call.args {
                            if self.eval(a, frame)?.is_true() {
                                return Ok(Value::bool(true));
                            }
                        }
                        return Ok(Value::bool(false));
                    }
                    // CLIPS prints each argument as it is evaluated, so what an
                    // argument prints itself comes between the ones around it.
                    // Text is gathered while the arguments cannot print.
                    "printout" if !call.args.is_empty() => {
                        let first = self.eval(&call.args[0], frame)?;
                        let router = logical_name("printout", Some(&first))
                            .map_err(|e| e.or_at(call.pos))?;
                        // An unknown router is refused before any argument runs.
                        self.router.check(&router).map_err(|e| e.or_at(call.pos))?;
                        let mut out = String::new();
                        for a in &call.args[1..] {
                            let quiet = matches!(
                                a,
                                Expr::Const(_)
                                    | Expr::Local(_)
                                    | Expr::MultiLocal(_)
                                    | Expr::Global(_)
                            );
                            if !quiet && !out.is_empty() {
                                self.router
                                    .route(&router, &std::mem::take(&mut out))
                                    .map_err(|e| e.or_at(call.pos))?;
                            }
                            let v = self.eval(a, frame)?;
                            if self.returning.is_some() {
                                return Ok(Value::Void);
                            }
                            printed(&mut out, &v);
                        }
                        self.router
                            .route(&router, &out)
                            .map_err(|e| e.or_at(call.pos))?;
                        return Ok(Value::Void);
                    }
                    _ => {}
                }
                let mut args = Vec::with_capacity(call.args.len());
                for a in &call.args {
                    let v = self.eval(a, frame).map_err(|e| {
                        let e = returned_false(e, &call.name, args.len() + 1);
                        if call.user {
                            self.arguments_failed(e, &call.name)
                        } else {
                            e
                        }
                    })?;
                    // $?x spliced into the arguments of create$ and friends.
                    match (a, v) {
                        (Expr::MultiLocal(_), Value::Multi(items))
                            if call.splice || splices(&call.name) =>
                        {
                            args.extend(items.iter().cloned())
                        }
                        (_, v) => args.push(v),
                    }
                    if self.returning.is_some() {
                        return Ok(Value::Void);
                    }
                }
                if call.user {
                    if let Some(f) = self.functions.get(&call.name).cloned() {
                        return self.call_function(&f, args).map_err(|e| e.or_at(call.pos));
                    }
                    if let Some(g) = self.generics.get(&call.name).cloned() {
                        return self.call_generic(g, args).map_err(|e| e.or_at(call.pos));
                    }
                }
                self.builtin(&call.name, args)
                    .map_err(|e| e.or_at(call.pos))
            }
            Expr::If(cond, then, els) => {
                let branch = if self.eval(cond, frame)?.is_true() {
                    then
                } else {
                    els
                };
                self.sequence(branch, frame)
            }
            Expr::While(cond, body) => {
                while self.eval(cond, frame)?.is_true() {
                    self.step()?;
                    self.sequence(body, frame)?;
                    if self.returning.is_some() {
                        break;
                    }
                }
                Ok(Value::bool(false))
            }
            Expr::Loop(var, from, to, body) => {
                let from = self.integer(from, frame, "loop-for-count")?;
                let to = self.integer(to, frame, "loop-for-count")?;
                for i in from..=to {
                    self.step()?;
                    if let Some(s) = var {
                        set(frame, *s, Value::Int(i));
                    }
                    self.sequence(body, frame)?;
                    if self.returning.is_some() {
                        break;
                    }
                }
                Ok(Value::bool(false))
            }
            Expr::Progn(item, index, list, body) => {
                let list = self.eval(list, frame)?.fields();
                let mut last = Value::bool(false);
                for (i, v) in list.into_iter().enumerate() {
                    self.step()?;
                    set(frame, *item, v);
                    set(frame, *index, Value::Int(i as i64 + 1));
                    last = self.sequence(body, frame)?;
                    if self.returning.is_some() {
                        break;
                    }
                }
                Ok(last)
            }
            Expr::Query(q) => self.query(q, frame),
            Expr::FactSlot(at, slot, pos) => {
                let fact = match frame.get(*at) {
                    Some(Value::Fact(id)) => self.facts.get(*id),
                    _ => None,
                };
                let Some(fact) = fact else {
                    return Err(RuleError::at(
                        *pos,
                        "INSFUN3",
                        format!("No such slot {slot} in function fact-set query."),
                    ));
                };
                let template = &self.templates.list[fact.template];
                let k = if template.implied && &**slot == "implied" {
                    Some(0)
                } else if template.implied {
                    None
                } else {
                    template.slot(slot)
                };
                match k {
                    Some(k) => Ok(fact.fields[k].clone()),
                    None => Err(RuleError::at(
                        *pos,
                        "INSFUN3",
                        format!("No such slot {slot} in function fact-set query."),
                    )),
                }
            }
            Expr::Switch(value, cases, default) => {
                let v = self.eval(value, frame)?;
                for (test, body) in cases {
                    if self.eval(test, frame)? == v {
                        return self.sequence(body, frame);
                    }
                }
                self.sequence(default, frame)
            }
            Expr::Bind(target, values) => {
                let mut vals = Vec::new();
                for e in values {
                    vals.push(self.eval(e, frame)?);
                }
                let v = match vals.len() {
                    1 => vals.pop().expect("one"),
                    _ => Value::multi(vals.into_iter().flat_map(|v| v.fields()).collect()),
                };
                match target {
                    Target::Local(s) => set(frame, *s, v.clone()),
                    Target::Global(g) => {
                        self.global_values.insert(g.clone(), v.clone());
                    }
                }
                Ok(v)
            }
            Expr::Assert(specs, pos) => {
                let mut last = Value::bool(false);
                for spec in specs {
                    let mut cut_short = false;
                    let (t, fields) = self.build_fact(spec, frame, Some(&mut cut_short))?;
                    last = match self.assert_fact(t, fields).map_err(|e| e.or_at(*pos))? {
                        Some(id) => Value::Fact(id),
                        None => Value::bool(false),
                    };
                    if cut_short {
                        break;
                    }
                }
                Ok(last)
            }
            Expr::Modify(duplicate, fact, slots, pos) => {
                let id = match self.eval(fact, frame)? {
                    Value::Fact(id) => id,
                    Value::Int(i) if i >= 0 => i as u64,
                    v => {
                        return Err(RuleError::at(
                            *pos,
                            "ARGACCES5",
                            format!("modify expects a fact address, not {}", v.written()),
                        ))
                    }
                };
                let Some(old) = self.facts.get(id).cloned() else {
                    return Err(RuleError::at(
                        *pos,
                        "PRNTUTIL1",
                        format!("Unable to find fact f-{id}."),
                    ));
                };
                let template = old.template;
                // An ordered fact has no slots to change: CLIPS 6.30 returns
                // FALSE and says nothing.
                if self.templates.list[template].implied {
                    return Ok(Value::bool(false));
                }
                let mut fields: Vec<Value> = old.fields.to_vec();
                for (name, exprs) in slots {
                    let slot = self.templates.list[template]
                        .slot_named(name)
                        .map_err(|e| e.or_at(*pos))?;
                    let mut values = Vec::new();
                    for e in exprs {
                        values.extend(self.eval(e, frame)?.fields());
                    }
                    let def = &self.templates.list[template].slots[slot];
                    fields[slot] = if def.multi {
                        Value::multi(values)
                    } else if values.len() == 1 {
                        values.pop().expect("one")
                    } else {
                        let template = &self.templates.list[template].name;
                        return Err(multi_into_single(name, template).or_at(*pos));
                    };
                }
                if !duplicate {
                    self.retract_fact(id)?;
                }
                Ok(match self.assert_fact(template, fields)? {
                    Some(id) => Value::Fact(id),
                    None => Value::bool(false),
                })
            }
        }
    }

    /// Runs a fact-set query: every combination of the members' facts, the first
    /// member outermost, each member's facts template by template in the order
    /// given and oldest first. Facts asserted while the query runs are reached
    /// when their turn comes and retracted ones are skipped, as in CLIPS, so a
    /// query that asserts what it matches runs until `--max-steps`.
    fn query(&mut self, q: &Query, frame: &mut Vec<Value>) -> Result<Value> {
        let n = q.members.len();
        // Per member: the index of its template in the list, and its fact.
        let mut at: Vec<(usize, Option<u64>)> = vec![(0, None); n];
        let mut found: Vec<Value> = Vec::new();
        let mut delayed: Vec<Vec<u64>> = Vec::new();
        let mut last = Value::bool(false);
        let mut m = 0;
        loop {
            let (slot, templates) = &q.members[m];
            let next = self.next_member_fact(templates, &mut at[m])?;
            let Some(id) = next else {
                if m == 0 {
                    break;
                }
                m -= 1;
                continue;
            };
            set(frame, *slot, Value::Fact(id));
            if m + 1 < n {
                m += 1;
                at[m] = (0, None);
                continue;
            }
            self.step()?;
            // A member retracted by an action since it was reached is passed over.
            let live = at
                .iter()
                .all(|(_, f)| f.is_some_and(|f| self.facts.contains(f)));
            if !live || !self.eval(&q.query, frame)?.is_true() {
                continue;
            }
            let set_ids = || at.iter().filter_map(|(_, f)| *f);
            match q.kind {
                QueryKind::Any => return Ok(Value::bool(true)),
                QueryKind::Find => return Ok(Value::multi(set_ids().map(Value::Fact).collect())),
                QueryKind::FindAll => {
                    found.extend(set_ids().map(Value::Fact));
                    // Past the limit, `eval` refuses the value with its message.
                    if found.len() > MAX_MULTIFIELD {
                        break;
                    }
                }
                QueryKind::DoFor => return self.sequence(&q.actions, frame),
                QueryKind::DoForAll => {
                    last = self.sequence(&q.actions, frame)?;
                    if self.returning.is_some() {
                        return Ok(last);
                    }
                }
                QueryKind::DelayedDoForAll => {
                    delayed.push(set_ids().collect());
                    if delayed.len() > MAX_MULTIFIELD {
                        return Err(RuleError::new(
                            "",
                            format!(
                                "delayed-do-for-all-facts found more than {MAX_MULTIFIELD} fact sets"
                            ),
                        ));
                    }
                }
            }
        }
        match q.kind {
            QueryKind::Any => Ok(Value::bool(false)),
            QueryKind::Find | QueryKind::FindAll => Ok(Value::multi(found)),
            QueryKind::DoFor | QueryKind::DoForAll => Ok(last),
            QueryKind::DelayedDoForAll => {
                for ids in delayed {
                    self.step()?;
                    for ((slot, _), id) in q.members.iter().zip(ids) {
                        set(frame, *slot, Value::Fact(id));
                    }
                    last = self.sequence(&q.actions, frame)?;
                    if self.returning.is_some() {
                        break;
                    }
                }
                Ok(last)
            }
        }
    }

    /// Moves a query member to its next fact: the next one of its current
    /// template after its current fact, else the first of the next template.
    /// Every [`FACTS_PER_STEP`] facts passed over count as a step, so a query
    /// over a large fact-list stays within `--max-steps` however it nests.
    fn next_member_fact(
        &mut self,
        templates: &[usize],
        at: &mut (usize, Option<u64>),
    ) -> Result<Option<u64>> {
        while let Some(&t) = templates.get(at.0) {
            let (next, passed) = self.facts.next_of(t, at.1);
            self.steps += passed / FACTS_PER_STEP;
            self.step()?;
            if let Some(id) = next {
                at.1 = Some(id);
                return Ok(Some(id));
            }
            *at = (at.0 + 1, None);
        }
        Ok(None)
    }

    /// Evaluate a body; its value is the last expression's.
    pub fn sequence(&mut self, body: &[Expr], frame: &mut Vec<Value>) -> Result<Value> {
        let mut last = Value::bool(false);
        for e in body {
            last = self.eval(e, frame)?;
            if self.returning.is_some() {
                break;
            }
        }
        Ok(last)
    }

    fn integer(&mut self, e: &Expr, frame: &mut Vec<Value>, what: &str) -> Result<i64> {
        match self.eval(e, frame)? {
            Value::Int(i) => Ok(i),
            Value::Float(f) => Ok(f as i64),
            v => Err(RuleError::new(
                "ARGACCES5",
                format!("{what} expects an integer, not {}", v.written()),
            )),
        }
    }

    pub(crate) fn call_function(&mut self, f: &super::Function, args: Vec<Value>) -> Result<Value> {
        if args.len() < f.required || (!f.rest && args.len() > f.required) {
            return Err(RuleError::new(
                "ARGACCES4",
                format!(
                    "Function {} expected {} {} argument(s)",
                    f.name,
                    if f.rest { "at least" } else { "exactly" },
                    f.required,
                ),
            )
            .hint(format!("got {}", args.len())));
        }
        self.enter_call(|| format!("deffunction {}", f.name))?;
        let mut frame = args[..f.required].to_vec();
        if f.rest {
            frame.push(wildcard_arguments(&args[f.required..])?);
        }
        frame.resize(f.frame.max(frame.len()), Value::Void);
        self.depth += 1;
        self.evaluation_depth += 1;
        let traced = self.watch.deffunctions;
        if traced {
            self.trace_call("DFN >>", &f.name, &args);
        }
        self.running_functions.push(f.name.clone());
        let result = self.sequence(&f.body, &mut frame);
        self.running_functions.pop();
        if traced {
            self.trace_call("DFN <<", &f.name, &args);
        }
        self.evaluation_depth -= 1;
        self.depth -= 1;
        let value = result.map_err(|mut e| {
            if e.is_recoverable() {
                e.trail
                    .push(Unwound::Halted(format!("deffunction {}", f.name)));
            }
            e
        })?;
        Ok(self.returning.take().unwrap_or(value))
    }

    /// An error while the arguments of a deffunction's or a generic's call were
    /// evaluated: CLIPS names the call it was evaluating them for.
    #[cold]
    fn arguments_failed(&self, mut e: RuleError, name: &str) -> RuleError {
        let what = if self.functions.contains_key(name) {
            "deffunction"
        } else if self.generics.get(name).is_some() {
            "generic function"
        } else {
            return e;
        };
        if e.is_recoverable() {
            e.trail.push(Unwound::Arguments(format!("{what} {name}")));
        }
        e
    }

    /// Counts a call of a deffunction or a method as a step, and refuses it
    /// past [`super::Limits::max_depth`] nested calls (`what` names it then).
    pub(crate) fn enter_call(&mut self, what: impl FnOnce() -> String) -> Result<()> {
        self.step()?;
        if self.depth >= self.limits.max_depth {
            return Err(RuleError::new(
                "",
                format!(
                    "{} nested deeper than {} calls; is the recursion unbounded?",
                    what(),
                    self.limits.max_depth
                ),
            ));
        }
        Ok(())
    }

    /// `retract` of indices or addresses.
    pub(crate) fn retract_values(&mut self, args: Vec<Value>) -> Result<Value> {
        for (k, a) in args.into_iter().enumerate() {
            let id = match a {
                Value::Fact(id) => id,
                Value::Int(i) if i >= 0 => i as u64,
                Value::Symbol(s) if &*s == "*" => {
                    let ids = self.facts.ids();
                    for id in ids {
                        self.retract_fact(id)?;
                    }
                    continue;
                }
                _ => {
                    return Err(RuleError::new(
                        "ARGACCES5",
                        format!(
                            "Function retract expected argument #{} to be of type fact-address, \
                             fact-index, or the symbol *",
                            k + 1
                        ),
                    ))
                }
            };
            // CLIPS names each index that finds no fact and goes on.
            if !self.retract_fact(id)? && matches!(a, Value::Int(_)) {
                self.complain(RuleError::new(
                    "PRNTUTIL1",
                    format!("Unable to find fact f-{id}."),
                ))?;
            }
        }
        Ok(Value::Void)
    }
}

/// Two-argument comparisons and integer arithmetic without the general
/// dispatch; None sends the call to the builtin (floats mixed with
/// integers, overflow, wrong types and their errors).
#[inline]
pub(crate) fn fast_op(op: Op, a: &Value, b: &Value) -> Option<Value> {
    match op {
        Op::Eq => return Some(Value::bool(a == b)),
        Op::Neq => return Some(Value::bool(a != b)),
        _ => {}
    }
    let (Value::Int(x), Value::Int(y)) = (a, b) else {
        return None;
    };
    Some(match op {
        Op::Lt => Value::bool(x < y),
        Op::Gt => Value::bool(x > y),
        Op::Le => Value::bool(x <= y),
        Op::Ge => Value::bool(x >= y),
        Op::NumEq => Value::bool(x == y),
        Op::NumNe => Value::bool(x != y),
        Op::Add => Value::Int(x.checked_add(*y)?),
        Op::Sub => Value::Int(x.checked_sub(*y)?),
        Op::Mul => Value::Int(x.checked_mul(*y)?),
        Op::Eq | Op::Neq => unreachable!("handled above"),
    })
}

/// An error met while evaluating argument `arg` of `function`. Where the
/// argument was a deffunction that stopped, or a top-level variable that is
/// unbound, CLIPS gives the function FALSE for it and goes on, so an arithmetic
/// function reports it as not a number, and `retract` as not a fact; `/` and
/// `div` take that argument as 0 and, past the first, report a zero divisor too.
#[cold]
fn returned_false(mut e: RuleError, function: &str, arg: usize) -> RuleError {
    let what = match function {
        "+" | "-" | "*" | "/" | "div" | "<" | ">" | "<=" | ">=" | "=" | "<>" | "!=" => {
            "integer or float"
        }
        "retract" => "fact-address, fact-index, or the symbol *",
        _ => return e,
    };
    let unbound = e.id == "EVALUATN1" && e.trail.is_empty();
    if e.is_recoverable()
        && (unbound
            || matches!(e.trail.last(), Some(Unwound::Halted(w))
            if w.starts_with("deffunction") || w.starts_with("generic function")))
    {
        e.trail.push(Unwound::WrongType {
            function: function.to_string(),
            arg,
            what,
        });
        match function {
            "/" if arg > 1 => e.trail.push(Unwound::DivideByZero("/")),
            "div" if arg > 1 => e.trail.push(Unwound::DivideByZero("div")),
            _ => {}
        }
    }
    e
}

fn set(frame: &mut Vec<Value>, slot: usize, v: Value) {
    if frame.len() <= slot {
        frame.resize(slot + 1, Value::Void);
    }
    frame[slot] = v;
}

/// A top-level command's variable: its value, or CLIPS's error when nothing
/// has bound it yet.
fn top_local(frame: &[Value], slot: usize, name: &str) -> Result<Value> {
    match frame.get(slot) {
        Some(Value::Void) | None => Err(RuleError::new(
            "EVALUATN1",
            format!("Variable {name} is unbound"),
        )),
        Some(v) => Ok(v.clone()),
    }
}

/// CLIPS's error for a multifield value given to a single-field slot as the
/// fact is made.
pub(crate) fn multi_into_single(slot: &str, template: &str) -> RuleError {
    RuleError::new(
        "TMPLTFUN2",
        format!(
            "Attempted to assert a multifield value \ninto the single field slot {slot} of deftemplate {template}."
        ),
    )
    .spaced()
}

/// A deffunction's or a method's wildcard arguments as the one multifield
/// CLIPS gathers them into: each multifield among them spliced in, as
/// multifields never nest, within [`MAX_MULTIFIELD`] fields.
pub(crate) fn wildcard_arguments(args: &[Value]) -> Result<Value> {
    let fields: usize = args
        .iter()
        .map(|v| match v {
            Value::Multi(m) => m.len(),
            _ => 1,
        })
        .sum();
    if fields > MAX_MULTIFIELD {
        return Err(RuleError::new(
            "",
            format!("wildcard arguments of {fields} fields are more than the {MAX_MULTIFIELD} a value may hold"),
        ));
    }
    if !args.iter().any(|v| matches!(v, Value::Multi(_))) {
        return Ok(Value::multi(args.to_vec()));
    }
    let mut items = Vec::with_capacity(fields);
    for v in args {
        match v {
            Value::Multi(m) => items.extend(m.iter().cloned()),
            v => items.push(v.clone()),
        }
    }
    Ok(Value::multi(items))
}

/// Functions whose multifield arguments are spliced into their argument list.
fn splices(name: &str) -> bool {
    matches!(name, "create$" | "insert$" | "replace$")
}
