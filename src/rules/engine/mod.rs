//! The engine: it owns the templates and the fact-list, the network, the
//! agenda, the focus stack, the supports and the router, with the rules,
//! deffunctions and globals; it runs the top-level commands of a batch file
//! (load, reset, run, facts, watch...) and the run loop (CLIPS's engine.c,
//! commline.c). Its children: `matcher` (asserts and retracts through the
//! network), `actions` (evaluation), [`functions`] (the built-ins) and
//! `modules` (focus and defmodule commands). Everything outside the process
//! goes through [`Io`], so the core stays pure and testable.

pub mod actions;
pub mod functions;
pub mod generics;
pub mod matcher;
pub mod matches;
mod modules;
mod undefine;

use std::rc::Rc;

use rustc_hash::{FxHashMap, FxHashSet};

use crate::rules::agenda::{self, Activation, Agenda, Recency};
use crate::rules::analysis::{self, CondKind, Disjunct};
use crate::rules::ast::{Expr, FactSpec};
use crate::rules::clib_rand::ClibRand;
use crate::rules::error::{Echo, Phase, Result, RuleError, Unwound};
use crate::rules::facts::{
    fields_weight, write_slot, Fact, FactList, FactText, SlotDefault, Templates,
};
use crate::rules::focus::FocusStack;
use crate::rules::lexer::{read_all, Atom, Sexp};
use crate::rules::logical::Support;
use crate::rules::modules::split_name;
use crate::rules::network::{Child, Network, TokRef, ROOT};
use crate::rules::parser::{self, Ctx, Scope, Settings};
use crate::rules::router::Router;
pub use crate::rules::router::{BufferIo, Io};
use crate::rules::textpro::TextFiles;
use crate::rules::value::Value;
use modules::{global_key, visible_global};

/// Limits on a run, so that no program loops forever.
#[derive(Clone, Debug)]
pub struct Limits {
    /// Rule firings over the engine's life; None = no limit.
    pub max_firings: Option<u64>,
    /// Nesting of deffunction calls.
    pub max_depth: usize,
    /// Facts alive at once.
    pub max_facts: usize,
    /// Loop iterations (`while`, `loop-for-count`, `progn$`) and deffunction calls
    /// over the engine's life.
    pub max_steps: u64,
    /// Fields of all live facts together (a multifield counts its length, a string
    /// one per 16 bytes).
    pub max_fact_fields: u64,
}

/// The default of [`Limits::max_facts`]: a simple fact with its alpha entry and
/// token takes about 300 bytes, so a million stay well within 1 GB.
pub const DEFAULT_MAX_FACTS: usize = 1_000_000;

/// The default of [`Limits::max_steps`]: about two seconds of the tightest loop.
pub const DEFAULT_MAX_STEPS: u64 = 20_000_000;

/// The default of [`Limits::max_fact_fields`]: 16 bytes a field, 128 MB in all, and
/// the network keeps a copy of what its patterns match.
pub const DEFAULT_MAX_FACT_FIELDS: u64 = 8_000_000;

impl Default for Limits {
    fn default() -> Limits {
        Limits {
            max_firings: None,
            max_depth: 2000,
            max_facts: DEFAULT_MAX_FACTS,
            max_steps: DEFAULT_MAX_STEPS,
            max_fact_fields: DEFAULT_MAX_FACT_FIELDS,
        }
    }
}

#[derive(Clone, Copy, Debug, Default)]
pub struct Watch {
    pub facts: bool,
    pub rules: bool,
    pub activations: bool,
    pub compilations: bool,
    pub focus: bool,
    pub statistics: bool,
    /// Calls of deffunctions, generics and methods (`DFN >>`, `GNC >>`, `MTH >>`).
    pub deffunctions: bool,
    pub generics: bool,
    pub methods: bool,
}

/// What `(watch statistics)` reports after a run: the rules fired, and the
/// facts and activations, counted when the run starts and after each firing
/// (CLIPS's EnvRun), as mean and maximum.
struct RunStatistics {
    counts: u64,
    facts: (u64, u64),
    activations: (u64, u64),
}

impl RunStatistics {
    fn new() -> RunStatistics {
        RunStatistics {
            counts: 0,
            facts: (0, 0),
            activations: (0, 0),
        }
    }

    fn count(&mut self, facts: usize, activations: usize) {
        self.counts += 1;
        for (sum_max, n) in [
            (&mut self.facts, facts),
            (&mut self.activations, activations),
        ] {
            sum_max.0 += n as u64;
            sum_max.1 = sum_max.1.max(n as u64);
        }
    }

    /// CLIPS's lines. Debian's CLIPS 6.30 prints no run time (its build has
    /// no timer), which keeps the lines the same from run to run. CLIPS's
    /// object system always holds its initial-object instance; asmplan has
    /// no objects and prints the line CLIPS prints for that one instance.
    fn text(&self, fired: u64) -> String {
        let mean = |sum: u64| (sum as f64 / self.counts.max(1) as f64 + 0.5) as u64;
        format!(
            "{fired} rules fired\n{} mean number of facts ({} maximum).\n\
             1 mean number of instances (1 maximum).\n\
             {} mean number of activations ({} maximum).\n",
            mean(self.facts.0),
            self.facts.1,
            mean(self.activations.0),
            self.activations.1
        )
    }
}

pub struct Rule {
    pub name: Rc<str>,
    pub module: usize,
    pub auto_focus: bool,
    pub salience: i32,
    pub disjuncts: Vec<Disjunct>,
    /// The last join of each disjunct (its terminal hangs there).
    pub last_joins: Vec<usize>,
    /// The join of each disjunct's last logical CE, if it has any.
    pub logical_joins: Vec<Option<usize>>,
    /// The file the rule was loaded from, for run-time errors.
    pub file: Option<Rc<str>>,
}

pub struct Function {
    pub name: Rc<str>,
    pub required: usize,
    pub rest: bool,
    pub frame: usize,
    pub body: Vec<Expr>,
}

/// The deepest nesting of `batch` and `load` files: each level reads a whole file.
pub const MAX_BATCH_DEPTH: usize = 32;

/// What a top-level command asks the batch loop to do next.
#[derive(Debug, PartialEq)]
pub enum Flow {
    Continue,
    Exit,
}

pub struct Engine {
    pub templates: Templates,
    pub facts: FactList,
    pub(crate) net: Network,
    pub agenda: Agenda,
    pub rules: Vec<Rule>,
    rule_ids: FxHashMap<Rc<str>, usize>,
    /// (name, module, facts), in definition order.
    deffacts: Vec<(Rc<str>, usize, Vec<FactSpec>)>,
    pub functions: FxHashMap<Rc<str>, Rc<Function>>,
    /// The deffunctions' names in definition order (for `list-deffunctions`).
    /// Deffunction names in definition order, with their modules.
    function_order: Vec<(Rc<str>, usize)>,
    /// Defgenerics and their methods ([`generics`]).
    pub(crate) generics: generics::Generics,
    /// Defglobals: name, initial value and module, in definition order.
    globals: Vec<(Rc<str>, Expr, usize)>,
    pub(crate) global_values: FxHashMap<Rc<str>, Value>,
    pub watch: Watch,
    /// The C library's `rand()`, as CLIPS calls it: for `random`, and once
    /// for every activation (the random strategy's order).
    pub rng: ClibRand,
    /// Output routers, standard input and files ([`crate::rules::router`]).
    pub router: Router,
    pub limits: Limits,
    pub(crate) fact_duplication: bool,
    /// `set-reset-globals`: whether a reset gives the defglobals their
    /// initial values again (CLIPS's default).
    pub(crate) reset_globals: bool,
    /// CLIPS's checking and parsing settings.
    pub(crate) settings: Settings,
    pub(crate) halted: bool,
    /// A reset is running (see [`Engine::reset`]).
    resetting: bool,
    /// Set by `return` until the enclosing function or rule sees it.
    pub(crate) returning: Option<Value>,
    pub(crate) depth: usize,
    /// CLIPS's evaluation depth, which `watch` traces print (`ED:2`): one more
    /// inside each deffunction, generic and rule's actions.
    pub(crate) evaluation_depth: usize,
    /// Nesting of [`Engine::eval`] (see `actions::MAX_EVAL_DEPTH`).
    pub(crate) eval_depth: usize,
    /// Loop iterations and function calls so far ([`Limits::max_steps`]).
    pub(crate) steps: u64,
    /// Nesting of `batch` and `load` files.
    batch_depth: usize,
    /// The file whose constructs are being defined ([`Engine::load_file`]).
    loading: Option<Rc<str>>,
    firings: u64,
    pub(crate) next_gensym: u64,
    /// The files `fetch` read ([`crate::rules::textpro`]); `clear` keeps
    /// them, as CLIPS does.
    pub(crate) text_files: TextFiles,
    /// The deffunctions running now, innermost last: one may not be
    /// redefined meanwhile.
    pub(crate) running_functions: Vec<Rc<str>>,
    /// A reused buffer for join bindings.
    pub(crate) scratch: Vec<Vec<Value>>,
    /// Reused lists of right entries and of left tokens to walk.
    pub(crate) candidate_pool: Vec<Vec<crate::rules::network::EntryId>>,
    pub(crate) token_pool: Vec<Vec<TokRef>>,
    /// While a retraction deletes its fact's tokens: the (group, left token)
    /// pairs whose group lost its last match, in the order they lost it.
    /// They are acted on once the fact has left the network (a `not` group's
    /// new tokens cannot take it then), in that order, as CLIPS does.
    pub(crate) groups_freed: Option<Vec<(crate::rules::network::JoinId, TokRef)>>,
    /// `load` echoes definitions; `batch*` and `load*` do not.
    echo: bool,
    /// Go on after a CLIPS error, printing it as CLIPS does (`asmplan rules`
    /// without `--strict`); otherwise the first error ends the run.
    pub recover: bool,
    /// The errors printed and gone on after.
    pub errors_reported: u64,
    /// `check-syntax` is reading a construct: parse and check it, define nothing.
    checking_only: bool,
    /// What `ppdefrule` and its siblings print, by kind and name ("defrule r").
    pub(crate) pretty: FxHashMap<String, String>,
    /// `load` printed construct marks (compilations unwatched) and owes a newline.
    marks_printed: bool,
    /// The focus stack ([`crate::rules::focus`]).
    pub(crate) focus: FocusStack,
    /// Truth maintenance ([`crate::rules::logical`]).
    pub(crate) support: Support,
    initial_fact: usize,
    /// Whether reset asserts (initial-fact): `(undeffacts initial-fact)` stops it.
    initial_fact_deffacts: bool,
    /// The rule whose actions are running, which `undefrule` may not delete.
    firing_rule: Option<usize>,
    /// Whether a fact or a new rule is going through the network. A function
    /// a pattern calls may then not assert, retract, build or delete a rule,
    /// as in CLIPS (FACTMNGR1/2): the network is half updated, and a walk
    /// over its memories is under way.
    pub(crate) matching: bool,
}

impl Engine {
    pub fn new(io: Box<dyn Io>) -> Engine {
        let mut engine = Engine {
            templates: Templates::default(),
            facts: FactList::default(),
            net: Network::new(),
            agenda: Agenda::default(),
            rules: Vec::new(),
            rule_ids: FxHashMap::default(),
            deffacts: Vec::new(),
            functions: FxHashMap::default(),
            function_order: Vec::new(),
            generics: generics::Generics::default(),
            globals: Vec::new(),
            global_values: FxHashMap::default(),
            watch: Watch {
                compilations: true,
                ..Watch::default()
            },
            rng: ClibRand::default(),
            router: Router::new(io),
            limits: Limits::default(),
            fact_duplication: false,
            reset_globals: true,
            settings: Settings::default(),
            halted: false,
            evaluation_depth: 0,
            resetting: false,
            returning: None,
            depth: 0,
            eval_depth: 0,
            steps: 0,
            batch_depth: 0,
            loading: None,
            firings: 0,
            next_gensym: 0,
            text_files: TextFiles::default(),
            running_functions: Vec::new(),
            scratch: Vec::new(),
            candidate_pool: Vec::new(),
            token_pool: Vec::new(),
            groups_freed: None,
            echo: false,
            recover: false,
            errors_reported: 0,
            pretty: FxHashMap::default(),
            checking_only: false,
            marks_printed: false,
            focus: FocusStack::main(),
            support: Support::default(),
            initial_fact: 0,
            initial_fact_deffacts: true,
            firing_rule: None,
            matching: false,
        };
        // CLIPS 6.30 starts (and clears) with (initial-fact) as f-0.
        let id = engine.templates.implied("initial-fact").expect("new");
        engine.initial_fact = id;
        engine
            .assert_fact(id, vec![Value::multi(Vec::new())])
            .expect("initial fact");
        engine
    }

    pub fn firings(&self) -> u64 {
        self.firings
    }

    // ------------------------------------------------------------ facts

    pub fn fact_text(&self, fact: &Fact) -> String {
        FactText {
            fact,
            template: &self.templates.list[fact.template],
        }
        .to_string()
    }

    /// CLIPS's `ppfact`: an ordered fact on one line; a template fact with a
    /// slot a line (each slot but the template's last ends in a space, as
    /// CLIPS lays it out),
    /// leaving out, when `skip_defaults`, the slots that hold their static
    /// or derived default.
    pub(crate) fn pretty_fact(&self, fact: &Fact, skip_defaults: bool) -> String {
        let template = &self.templates.list[fact.template];
        if template.implied {
            return self.fact_text(fact);
        }
        let mut text = format!("({}", template.name);
        let last = template.slots.len().saturating_sub(1);
        let mut first = true;
        for (k, (slot, value)) in template.slots.iter().zip(fact.fields.iter()).enumerate() {
            let default = match &slot.default {
                SlotDefault::Static(values) => Some(default_value(slot.multi, values.clone())),
                SlotDefault::Derive => slot.derived().ok(),
                SlotDefault::Required | SlotDefault::Dynamic(_) => None,
            };
            if skip_defaults && default.as_ref() == Some(value) {
                continue;
            }
            if std::mem::take(&mut first) {
                text.push(' ');
            }
            text.push_str("\n   ");
            // Writing to a String cannot fail.
            let _ = write_slot(&mut text, &slot.name, value);
            if k < last {
                text.push(' ');
            }
        }
        text.push(')');
        text
    }

    /// Assert a fact; None when an equal fact exists (duplication off).
    pub fn assert_fact(&mut self, template: usize, fields: Vec<Value>) -> Result<Option<u64>> {
        if self.matching {
            self.complain(
                RuleError::new(
                    "FACTMNGR2",
                    "Facts may not be asserted during pattern-matching",
                )
                .spaced(),
            )?;
            return Ok(None);
        }
        let fields: Rc<[Value]> = Rc::from(fields);
        let weight = fields_weight(&fields);
        if !self.fact_duplication {
            if let Some(existing) = self.facts.find(template, &fields) {
                let live = self.support.firing.is_some_and(|t| self.net.is_live(t));
                self.support.existing(existing, live);
                return Ok(None);
            }
        }
        // A fact whose logical support went away earlier in the RHS is not asserted.
        if self.support.firing.is_some_and(|t| !self.net.is_live(t)) {
            return Ok(None);
        }
        if self.facts.len() >= self.limits.max_facts {
            return Err(RuleError::new(
                "",
                format!(
                    "more than {} facts at once; raise --max-facts if this is intended",
                    self.limits.max_facts
                ),
            ));
        }
        if self.facts.fields_held() + weight > self.limits.max_fact_fields {
            return Err(RuleError::new(
                "",
                format!(
                    "the live facts would hold more than {} fields in all; retract facts or make them smaller",
                    self.limits.max_fact_fields
                ),
            ));
        }
        let fact = self.facts.add(template, fields, weight).clone();
        let id = fact.id;
        if self.watch.facts {
            let text = format!("==> f-{id:<5} {}\n", self.fact_text(&fact));
            self.router.io.write("wtrace", &text);
        }
        // CLIPS checks a fact against its deftemplate's constraints once it is
        // in the fact list: a violation is reported, and halts what runs, but the
        // fact stays and is matched.
        let violation = self.violation(&fact);
        if let Some(t) = self.support.firing {
            self.support.add(id, t);
        }
        self.while_matching(|e| e.match_assert(&fact))?;
        self.force_logical_retractions()?;
        match violation {
            Some(e) => Err(e),
            None => Ok(Some(id)),
        }
    }

    /// Under dynamic constraint checking, CLIPS's CSTRNCHK1 for the first slot
    /// of an asserted fact whose value its deftemplate does not allow.
    fn violation(&self, fact: &crate::rules::facts::Fact) -> Option<RuleError> {
        let template = &self.templates.list[fact.template];
        if !self.settings.dynamic_checks || template.implied {
            return None;
        }
        template
            .slots
            .iter()
            .zip(fact.fields.iter())
            .find_map(|(def, value)| {
                let (why, _) = def.violated(&template.name, value)?;
                Some(
                    RuleError::new(
                        "CSTRNCHK1",
                        format!(
                            "Slot value {} found in fact f-{:<5} \n{why}",
                            value.written(),
                            fact.id
                        ),
                    )
                    .spaced(),
                )
            })
    }

    /// Runs `f` with [`Engine::matching`] set.
    fn while_matching<T>(&mut self, f: impl FnOnce(&mut Engine) -> T) -> T {
        let outer = std::mem::replace(&mut self.matching, true);
        let result = f(self);
        self.matching = outer;
        result
    }

    /// Retract the facts that lost their logical support, last queued first; the
    /// retractions may queue more, which this same loop takes.
    fn force_logical_retractions(&mut self) -> Result<()> {
        if self.support.forcing || !self.support.has_unsupported() {
            return Ok(());
        }
        self.support.forcing = true;
        let mut result = Ok(());
        while let Some(f) = self.support.next_unsupported() {
            if let Err(e) = self.retract_fact(f) {
                result = Err(e);
                break;
            }
        }
        self.support.forcing = false;
        result
    }

    /// Retract a fact; false when it does not exist.
    pub fn retract_fact(&mut self, id: u64) -> Result<bool> {
        if self.matching && self.facts.get(id).is_some() {
            self.complain(
                RuleError::new(
                    "FACTMNGR1",
                    "Facts may not be retracted during pattern-matching",
                )
                .spaced(),
            )?;
            return Ok(true);
        }
        let Some(fact) = self.facts.remove(id) else {
            return Ok(false);
        };
        if self.watch.facts {
            let text = format!("<== f-{id:<5} {}\n", self.fact_text(&fact));
            self.router.io.write("wtrace", &text);
        }
        self.support.drop(id);
        self.while_matching(|e| e.match_retract(id))?;
        self.force_logical_retractions()?;
        Ok(true)
    }

    /// Build a fact from a spec: given slots, defaults for the rest.
    ///
    /// With `cut_short`, an ordered fact with a top-level variable that nothing
    /// bound is what CLIPS makes of it: the error is reported, the fact keeps the
    /// fields before it, and `cut_short` is set (the `assert` asserts no more).
    pub fn build_fact(
        &mut self,
        spec: &FactSpec,
        frame: &mut Vec<Value>,
        mut cut_short: Option<&mut bool>,
    ) -> Result<(usize, Vec<Value>)> {
        let template = spec.template;
        let n = self.templates.list[template].slots.len();
        let mut fields: Vec<Option<Value>> = vec![None; n];
        let implied = self.templates.list[template].implied;
        for (slot, exprs) in &spec.slots {
            let mut values = Vec::new();
            for e in exprs {
                let v = match self.eval(e, frame) {
                    Ok(v) => v,
                    Err(error) if implied && error.id == "EVALUATN1" && error.trail.is_empty() => {
                        let Some(flag) = cut_short.as_deref_mut() else {
                            return Err(error);
                        };
                        self.complain(error)?;
                        *flag = true;
                        break;
                    }
                    Err(error) => return Err(error),
                };
                match v {
                    Value::Multi(items) => values.extend(items.iter().cloned()),
                    Value::Void => {}
                    v => values.push(v),
                }
                if values.len() > actions::MAX_MULTIFIELD {
                    return Err(RuleError::at(
                        spec.pos,
                        "",
                        format!(
                            "a slot of more than {} fields; a value may hold at most that many",
                            actions::MAX_MULTIFIELD
                        ),
                    ));
                }
            }
            let def = &self.templates.list[template].slots[*slot];
            let value = if def.multi {
                Value::multi(values)
            } else {
                match <[Value; 1]>::try_from(values) {
                    Ok([v]) => v,
                    Err(_) => {
                        let template = &self.templates.list[template].name;
                        return Err(actions::multi_into_single(&def.name, template).or_at(spec.pos));
                    }
                }
            };
            fields[*slot] = Some(value);
        }
        self.complete_fact(template, fields, spec.pos)
    }

    /// Fill absent slots with their defaults and check constraints.
    pub(crate) fn complete_fact(
        &mut self,
        template: usize,
        fields: Vec<Option<Value>>,
        pos: crate::rules::error::Pos,
    ) -> Result<(usize, Vec<Value>)> {
        let mut out = Vec::with_capacity(fields.len());
        for (slot, given) in fields.into_iter().enumerate() {
            let def = self.templates.list[template].slots[slot].clone();
            let value = match given {
                Some(v) => v,
                None => match &def.default {
                    crate::rules::facts::SlotDefault::Derive => def.derived()?,
                    crate::rules::facts::SlotDefault::Required => {
                        return Err(RuleError::at(
                            pos,
                            "TMPLTRHS1",
                            format!(
                                "Slot {} requires a value because of its (default ?NONE) attribute.",
                                def.name
                            ),
                        )
                        .spaced());
                    }
                    crate::rules::facts::SlotDefault::Static(values) => {
                        default_value(def.multi, values.clone())
                    }
                    crate::rules::facts::SlotDefault::Dynamic(exprs) => {
                        let mut frame = Vec::new();
                        let mut values = Vec::new();
                        for e in exprs {
                            values.extend(self.eval(e, &mut frame)?.fields());
                        }
                        default_value(def.multi, values)
                    }
                },
            };
            out.push(value);
        }
        Ok((template, out))
    }

    // ------------------------------------------------------------ rules

    fn define_rule(&mut self, form: &[Sexp], pos: crate::rules::error::Pos) -> Result<()> {
        let ast = parser::defrule(&mut self.templates, form, pos)?;
        let arities = self.user_arities();
        let globals = &self.globals;
        let disjuncts = analysis::analyse(
            &mut self.templates,
            functions::builtin_arity,
            &|n| arities.get(n).copied(),
            &|t, n| visible_global(globals, t, n),
            self.settings,
            &ast,
        )?;
        let salience = match &ast.salience {
            None => 0,
            Some(form) => {
                let mut scope = Scope::default();
                let mut ctx = Ctx {
                    templates: &mut self.templates,
                    builtin: |_| Some(crate::rules::ast::Arity::Own),
                    functions: &|_| Some(crate::rules::ast::Arity::Own),
                    globals: &|t, n| visible_global(&self.globals, t, n),
                    settings: Settings::default(),
                    strict: false,
                    what: "a salience",
                    addresses: &[],
                };
                let e = parser::expr(&mut ctx, &mut scope, form)?;
                // CLIPS echoes the rule through the salience's expression, and
                // prints an error of its evaluation without a blank line first.
                let echo = match form {
                    Sexp::List(..) => Echo::Through(form.pos()),
                    Sexp::Atom(..) => Echo::AtPlace,
                };
                let value = self
                    .eval(&e, &mut vec![Value::Void; scope.names.len()])
                    .map_err(|mut error| {
                        if error.phase == Phase::Run {
                            error.phase = Phase::Counted;
                        }
                        error.or_at(form.pos()).echo(echo)
                    })?;
                match value {
                    Value::Int(i) if (-10000..=10000).contains(&i) => i as i32,
                    Value::Int(_) => {
                        return Err(RuleError::at(
                            form.pos(),
                            "PRNTUTIL9",
                            "Salience value out of range -10000 to 10000.",
                        )
                        .echo(echo))
                    }
                    _ => {
                        return Err(RuleError::at(
                            form.pos(),
                            "PRNTUTIL10",
                            "Salience value must be an integer value.",
                        )
                        .echo(echo))
                    }
                }
            }
        };
        if self.checking_only {
            return Ok(());
        }
        let name: Rc<str> = Rc::from(split_name(&ast.name).1);
        let redefining = self.rule_ids.contains_key(&name);
        if let Some(&old) = self.rule_ids.get(&name) {
            self.remove_rule(old);
        }
        let rule_id = self.rules.len();
        let mut marks = String::new();
        let mut last_joins = Vec::new();
        let mut logical_joins = Vec::new();
        for (d, disjunct) in disjuncts.iter().enumerate() {
            if d > 0 {
                marks.push('\n');
            }
            let mut parent = None;
            let mut logical_join = None;
            // The parent each condition is built under, for groups to find
            // the parent their own joins began from.
            let mut parents = Vec::with_capacity(disjunct.conditions.len());
            for (c, cond) in disjunct.conditions.iter().enumerate() {
                parents.push(parent);
                if cond.group > 0 {
                    let partner = parent.expect("a group has joins of its own");
                    let (j, new) = self.net.group_join(parents[c - cond.group], cond, partner);
                    if new {
                        marks.push_str("+j");
                        self.while_matching(|e| e.prime_group(j, partner))?;
                    } else {
                        marks.push_str("=j");
                    }
                    if disjunct.logical == Some(c) {
                        logical_join = Some(j);
                    }
                    parent = Some(j);
                    continue;
                }
                let alpha = match &cond.alpha {
                    Some(spec) => {
                        let (a, new, widened) = self.net.alpha(spec);
                        if new {
                            self.while_matching(|e| e.prime_alpha(a))?;
                        } else if widened {
                            self.while_matching(|e| e.rekeep_alpha(a))?;
                        }
                        Some(a)
                    }
                    None => None,
                };
                let (j, new) = self.net.join(parent, cond, alpha);
                let bare_top = cond.kind == CondKind::Top && cond.tests.is_empty();
                if new {
                    marks.push_str("+j");
                    self.while_matching(|e| e.prime_join(j))?;
                } else if !bare_top {
                    marks.push_str("=j");
                }
                if disjunct.logical == Some(c) {
                    logical_join = Some(j);
                }
                parent = Some(j);
            }
            logical_joins.push(logical_join);
            let last = parent.expect("a disjunct has a condition");
            marks.push_str("+j");
            last_joins.push(last);
        }
        self.rules.push(Rule {
            file: self.loading.clone(),
            name: name.clone(),
            module: self.templates.current,
            auto_focus: ast.auto_focus,
            salience,
            disjuncts,
            last_joins: last_joins.clone(),
            logical_joins,
        });
        self.rule_ids.insert(name.clone(), rule_id);
        self.echo_construct("defrule", &name, redefining, &format!(" {marks}"));
        for (d, &last) in last_joins.iter().enumerate() {
            self.net.joins[last]
                .children
                .push(Child::Terminal(rule_id, d));
            for t in self.net.live_outputs(last) {
                self.activate(rule_id, d, t);
            }
        }
        Ok(())
    }

    fn remove_rule(&mut self, rule: usize) {
        self.remove_rules(&FxHashSet::from_iter([rule]));
    }

    /// Removes rules at once, so that removing many visits the agenda and
    /// the network once rather than once a rule.
    pub(crate) fn remove_rules(&mut self, rules: &FxHashSet<usize>) {
        let keys: Vec<(i32, u64)> = self
            .agenda
            .iter()
            .filter(|(_, a)| rules.contains(&a.rule))
            .map(|(k, _)| k)
            .collect();
        for k in keys {
            self.deactivate(k);
        }
        for &rule in rules {
            for j in self.rules[rule].last_joins.clone() {
                self.net.joins[j]
                    .children
                    .retain(|c| !matches!(c, Child::Terminal(r, _) if rules.contains(r)));
            }
            let name = self.rules[rule].name.clone();
            self.rule_ids.remove(&name);
        }
        // The joins only this rule used go with it.
        let chain = |net: &Network, last: usize, set: &mut FxHashSet<usize>| {
            let mut todo = vec![last];
            while let Some(mut at) = todo.pop() {
                loop {
                    if !set.insert(at) {
                        break;
                    }
                    if let Some(partner) = net.joins[at].group_partner {
                        todo.push(partner);
                    }
                    match net.joins[at].parent {
                        Some(p) => at = p,
                        None => break,
                    }
                }
            }
        };
        let mut retired = FxHashSet::default();
        for &rule in rules {
            for &last in &self.rules[rule].last_joins {
                chain(&self.net, last, &mut retired);
            }
        }
        let mut used = FxHashSet::default();
        for &r in self.rule_ids.values() {
            for &last in &self.rules[r].last_joins {
                chain(&self.net, last, &mut used);
            }
        }
        retired.retain(|j| !used.contains(j));
        self.net.retire_joins(&retired);
    }

    pub(crate) fn activate(&mut self, rule: usize, disjunct: usize, token: TokRef) {
        let (salience, module) = (self.rules[rule].salience, self.rules[rule].module);
        if self.rules[rule].auto_focus {
            self.focus_on(module);
        }
        let recency = self
            .agenda
            .strategy()
            .needs_recency()
            .then(|| Rc::new(Recency::of(&self.net.basis(token))));
        let key = self.agenda.add(
            module,
            salience,
            Activation {
                rule,
                disjunct,
                token,
                complexity: self.rules[rule].disjuncts[disjunct].complexity,
                random: self.rng.rand(),
                recency,
            },
        );
        self.net.add_activation(token, key);
        if self.watch.activations {
            let text = format!(
                "==> Activation {salience:<6} {}: {}\n",
                self.rules[rule].name,
                self.basis_text(token)
            );
            self.router.io.write("wtrace", &text);
        }
    }

    /// `set-strategy`: the agendas are reordered by the new strategy.
    pub(crate) fn set_strategy(&mut self, strategy: agenda::Strategy) {
        let net = &self.net;
        self.agenda
            .set_strategy(strategy, &|t| Recency::of(&net.basis(t)));
    }

    pub(crate) fn deactivate(&mut self, key: (i32, u64)) {
        if let Some(a) = self.agenda.remove(key) {
            if self.watch.activations {
                let text = format!(
                    "<== Activation {:<6} {}: {}\n",
                    key.0,
                    self.rules[a.rule].name,
                    self.basis_text(a.token)
                );
                self.router.io.write("wtrace", &text);
            }
        }
    }

    pub(crate) fn basis_text(&self, t: TokRef) -> String {
        let parts: Vec<String> = self
            .net
            .basis(t)
            .into_iter()
            .map(|f| f.map_or_else(|| "*".to_string(), |id| format!("f-{id}")))
            .collect();
        parts.join(",")
    }

    /// Compile with a context that knows this engine's templates and
    /// deffunctions (`strict`: an unbound variable is an error).
    fn with_ctx<T>(
        &mut self,
        strict: bool,
        what: &str,
        compile: impl FnOnce(&mut Ctx) -> Result<T>,
    ) -> Result<T> {
        let arities = self.user_arities();
        let known = |n: &str| arities.get(n).copied();
        let globals = &self.globals;
        let mut ctx = Ctx {
            templates: &mut self.templates,
            builtin: functions::builtin_arity,
            functions: &known,
            globals: &|t, n| visible_global(globals, t, n),
            settings: self.settings,
            strict,
            what,
            addresses: &[],
        };
        compile(&mut ctx)
    }

    /// The arguments each deffunction and generic takes, as a call to it is
    /// checked when it is read: a deffunction's parameters fix their count, as
    /// CLIPS checks it then; a generic's methods may differ.
    fn user_arities(&self) -> FxHashMap<Rc<str>, crate::rules::ast::Arity> {
        use crate::rules::ast::Arity;
        let mut arities: FxHashMap<Rc<str>, Arity> = self
            .functions
            .values()
            .map(|f| {
                let arity = if f.rest {
                    Arity::AtLeast(f.required)
                } else {
                    Arity::Exactly(f.required)
                };
                (f.name.clone(), arity)
            })
            .collect();
        arities.extend(self.generics.names().cloned().map(|g| (g, Arity::Own)));
        arities
    }

    // ------------------------------------------------------------ running

    /// Fire rules until the agenda is empty, `halt`, or `limit` firings.
    pub fn run(&mut self, limit: Option<i64>) -> Result<u64> {
        self.halted = false;
        let mut fired = 0u64;
        let mut statistics = self.watch.statistics.then(RunStatistics::new);
        if let Some(s) = &mut statistics {
            s.count(self.facts.len(), self.agenda.len());
        }
        if self.focus.is_empty() {
            self.focus_on(0);
        }
        while limit.is_none_or(|l| l < 0 || (fired as i64) < l) && !self.halted {
            // The module with the focus fires; an empty agenda gives the focus back.
            let Some(module) = self.focus.top() else {
                break;
            };
            let Some((key, act)) = self.agenda.pop(module) else {
                self.pop_focus();
                continue;
            };
            let token = act.token;
            self.net.remove_activation(token, key);
            self.net.recycle_entries();
            self.templates.current = module;
            fired += 1;
            self.firings += 1;
            if let Some(max) = self.limits.max_firings {
                if self.firings > max {
                    return Err(RuleError::new(
                        "",
                        format!(
                            "stopped after {max} rule firings (--max-firings); the rules may loop"
                        ),
                    ));
                }
            }
            let rule = &self.rules[act.rule];
            if self.watch.rules {
                let text = format!(
                    "FIRE {fired:>4} {}: {}\n",
                    rule.name,
                    self.basis_text(token)
                );
                self.router.io.write("wtrace", &text);
            }
            let disjunct = &rule.disjuncts[act.disjunct];
            let rhs = disjunct.rhs.clone();
            let last = rule.last_joins[act.disjunct];
            let logical =
                rule.logical_joins[act.disjunct].and_then(|j| self.net.ancestor_of(token, j));
            let len = disjunct
                .scope
                .names
                .len()
                .max(self.net.joins[last].cond.out_len);
            let mut frame = self.net.frame(token, len);
            let name = rule.name.clone();
            let saved_bind = std::mem::replace(&mut self.support.firing, logical);
            let saved_rule = self.firing_rule.replace(act.rule);
            self.focus.returned = false;
            let mut result = Ok(());
            self.evaluation_depth += 1;
            for e in rhs.iter() {
                if let Err(e) = self.eval(e, &mut frame) {
                    let mut e = e;
                    if e.is_recoverable() {
                        e.trail.push(Unwound::Halted(format!("defrule {name}")));
                    }
                    if let Some(file) = &self.rules[act.rule].file {
                        e = e.in_file(file);
                    }
                    result = Err(e);
                    break;
                }
                // `halt` stops the run after this rule, not its actions (CLIPS's
                // HaltRules); `return` ends the actions.
                if self.returning.is_some() {
                    break;
                }
            }
            self.evaluation_depth -= 1;
            self.support.firing = saved_bind;
            self.firing_rule = saved_rule;
            self.returning = None;
            result?;
            if std::mem::take(&mut self.focus.returned) {
                self.remove_focus(self.rules[act.rule].module);
            }
            if let Some(s) = &mut statistics {
                s.count(self.facts.len(), self.agenda.len());
            }
        }
        if let Some(s) = statistics {
            self.router.io.write("wdialog", &s.text(fired));
        }
        Ok(fired)
    }

    /// The names `list-defrules` and its siblings print: the constructs of `kind`
    /// (`defrule`, `deftemplate`, `deffacts`, `defglobal`, `deffunction`,
    /// `defmodule`) of the current module, in definition order, as CLIPS lists them.
    /// Deffunctions share one namespace here (see the README), but each is listed
    /// in the module that defined it.
    pub(crate) fn construct_names(&self, kind: &str) -> Vec<Rc<str>> {
        self.construct_names_in(kind, self.templates.current)
    }

    /// The constructs of a kind defined in a module, in definition order
    /// (every module for defmodule).
    pub(crate) fn construct_names_in(&self, kind: &str, current: usize) -> Vec<Rc<str>> {
        match kind {
            "defrule" => self
                .rules
                .iter()
                .enumerate()
                .filter(|(k, r)| r.module == current && self.rule_ids.get(&r.name) == Some(k))
                .map(|(_, r)| r.name.clone())
                .collect(),
            "deftemplate" => self
                .templates
                .list
                .iter()
                .filter(|t| t.module == current)
                .map(|t| t.name.clone())
                .collect(),
            // CLIPS 6.30 defines the initial-fact deffacts itself, in MAIN.
            "deffacts" => (current == 0 && self.initial_fact_deffacts)
                .then(|| Rc::from("initial-fact"))
                .into_iter()
                .chain(
                    self.deffacts
                        .iter()
                        .filter(|(_, m, _)| *m == current)
                        .map(|(n, _, _)| n.clone()),
                )
                .collect(),
            "defglobal" => self
                .globals
                .iter()
                .filter(|(_, _, m)| *m == current)
                .map(|(n, _, _)| n.clone())
                .collect(),
            "defgeneric" => self
                .generics
                .names()
                .filter(|n| self.generics.get(n).is_some_and(|g| g.module == current))
                .cloned()
                .collect(),
            "deffunction" => self
                .function_order
                .iter()
                .filter(|(_, m)| *m == current)
                .map(|(n, _)| n.clone())
                .collect(),
            "defmodule" => self
                .templates
                .modules
                .iter()
                .map(|m| Rc::from(&*m.name))
                .collect(),
            _ => Vec::new(),
        }
    }

    pub fn reset(&mut self) -> Result<()> {
        // A reset called while one runs (`(deffacts d (f =(reset)))`) is ignored, as
        // CLIPS ignores it; it would otherwise recurse without end. So is one a
        // pattern calls while a fact goes through the network, which CLIPS
        // refuses too (it may not delete its initial instance then).
        if self.resetting || self.matching {
            return Ok(());
        }
        self.resetting = true;
        let done = self.reset_now();
        self.resetting = false;
        done
    }

    fn reset_now(&mut self) -> Result<()> {
        // Partial matches that need no fact go first (the first joins of rules
        // without patterns or beginning with `not`), then every fact, oldest
        // first, each through the network as a retraction, transient
        // activations included, as in CLIPS.
        let roots: Vec<usize> = self.net.root_joins().collect();
        for &j in roots.iter().rev() {
            if self.net.joins[j].cond.kind == CondKind::Positive {
                continue;
            }
            for t in self.net.live_outputs(j) {
                self.delete_token(t)?;
            }
            self.net.joins[j].blocker.clear();
            self.net.joins[j].blocked.clear();
            self.net.joins[j].group_lefts.clear();
        }
        self.reset_focus();
        for id in self.facts.ids() {
            self.retract_fact(id)?;
        }
        self.agenda.clear();
        self.support.clear();
        self.facts.restart_numbering();
        let globals = if self.reset_globals {
            self.globals.clone()
        } else {
            Vec::new()
        };
        for (name, e, module) in globals {
            let v = self.eval(&e, &mut Vec::new())?;
            self.global_values
                .insert(global_key(&self.templates, module, &name), v);
        }
        // CLIPS 6.30 primes the joins of rules without patterns first (its
        // right-prime joins), then those of rules that begin with `not`
        // (its left-prime joins), each list newest rule first.
        let (empty, negated): (Vec<usize>, Vec<usize>) = roots
            .iter()
            .partition(|&&j| self.net.joins[j].cond.kind == CondKind::Top);
        for &j in empty.iter().rev().chain(negated.iter().rev()) {
            self.left_activate(j, ROOT)?;
        }
        if self.initial_fact_deffacts {
            self.assert_fact(self.initial_fact, vec![Value::multi(Vec::new())])?;
        }
        // Module by module, each module's deffacts in definition order.
        let mut deffacts = self.deffacts.clone();
        deffacts.sort_by_key(|d| d.1);
        for (_, _, specs) in deffacts {
            for spec in specs {
                let (t, fields) = self.build_fact(&spec, &mut Vec::new(), None)?;
                self.assert_fact(t, fields)?;
            }
        }
        self.templates.current = 0;
        Ok(())
    }

    /// `(watch ITEM)` or `(unwatch ITEM)`, at the top level or in a function.
    pub(crate) fn set_watch(&mut self, on: bool, what: &str) -> Result<()> {
        let head = if on { "watch" } else { "unwatch" };
        match what {
            "facts" => self.watch.facts = on,
            "rules" => self.watch.rules = on,
            "activations" => self.watch.activations = on,
            "compilations" => self.watch.compilations = on,
            "focus" => self.watch.focus = on,
            "all" => {
                self.watch = Watch {
                    facts: on,
                    rules: on,
                    activations: on,
                    compilations: on,
                    focus: on,
                    statistics: on,
                    deffunctions: on,
                    generics: on,
                    methods: on,
                };
            }
            "statistics" => self.watch.statistics = on,
            "deffunctions" => self.watch.deffunctions = on,
            "generic-functions" => self.watch.generics = on,
            "methods" => self.watch.methods = on,
            "globals" | "instances" | "slots" | "messages" | "message-handlers" => {}
            other => {
                return Err(RuleError::new(
                    "ARGACCES5",
                    format!("Function {head} expected argument #1 to be of type watchable symbol"),
                )
                .hint(format!("{other} is not one")))
            }
        }
        Ok(())
    }

    /// `(facts)`: every fact the current module sees, and their count.
    pub fn print_facts(&mut self) {
        self.list_facts(Some(self.templates.current), None, None, None);
    }

    /// CLIPS's `facts`: `[module | *] [start [end [max]]]`, with its checks
    /// of each argument.
    pub(crate) fn facts_command(&mut self, args: &[Value]) -> Result<()> {
        let index = |k: usize| -> Result<Option<u64>> {
            match args.get(k) {
                None => Ok(None),
                Some(Value::Int(i)) if *i >= 0 => Ok(Some(*i as u64)),
                Some(Value::Int(_)) => Err(functions::expected("facts", k + 1, "positive number")),
                Some(_) => Err(functions::expected("facts", k + 1, "integer")),
            }
        };
        let (module, start, rest) = match args.first() {
            None => (Some(self.templates.current), None, 1),
            Some(Value::Symbol(name)) => {
                let module = if &**name == "*" {
                    None
                } else {
                    let found = self
                        .templates
                        .modules
                        .iter()
                        .position(|m| *m.name == **name);
                    Some(found.ok_or_else(|| {
                        RuleError::new("PRNTUTIL1", format!("Unable to find defmodule {name}."))
                    })?)
                };
                (module, index(1)?, 2)
            }
            Some(Value::Int(i)) if *i >= 0 => (Some(self.templates.current), Some(*i as u64), 1),
            Some(_) => {
                return Err(functions::expected("facts", 1, "symbol or positive number"));
            }
        };
        let (end, max) = (index(rest)?, index(rest + 1)?);
        self.list_facts(module, start, end, max);
        Ok(())
    }

    /// Lists the facts a module sees (every fact for None) from index
    /// `start`, until one past `end` or `max` of them, then their tally.
    fn list_facts(
        &mut self,
        module: Option<usize>,
        start: Option<u64>,
        end: Option<u64>,
        max: Option<u64>,
    ) {
        // Templates are seen from the module listed, as CLIPS lists them.
        let current = self.templates.current;
        self.templates.current = module.unwrap_or(current);
        let mut text = String::new();
        let mut n = 0u64;
        for fact in self.facts.values() {
            // Only the facts of templates the module sees.
            if module.is_some() && !self.templates.is_visible(fact.template) {
                continue;
            }
            if end.is_some_and(|end| fact.id > end) || max.is_some_and(|max| n >= max) {
                break;
            }
            if start.is_some_and(|start| fact.id < start) {
                continue;
            }
            n += 1;
            text.push_str(&format!("f-{:<5} {}\n", fact.id, self.fact_text(fact)));
        }
        self.templates.current = current;
        // CLIPS's tally is left out when there is nothing to count.
        if n > 0 {
            let word = if n == 1 { "fact" } else { "facts" };
            text.push_str(&format!("For a total of {n} {word}.\n"));
        }
        self.router.io.write("wdisplay", &text);
    }

    // ------------------------------------------------------------ commands

    /// Run a source text as top-level commands (`batch*`): as CLIPS does, the first
    /// command of each line, to the line's end (see
    /// [`crate::rules::lexer::Reader::skip_rest_of_command`]).
    ///
    /// With [`Engine::recover`], a CLIPS error is printed as CLIPS prints it and
    /// the next command runs; otherwise it ends the batch.
    pub fn batch(&mut self, text: &str) -> Result<Flow> {
        let mut reader = crate::rules::lexer::Reader::new(text);
        loop {
            let form = match reader.next_form() {
                Ok(Some(form)) => form,
                Ok(None) => return Ok(Flow::Continue),
                Err(e) if self.recover && e.phase == Phase::Command => {
                    self.report(&e, None);
                    reader.skip_rest_of_command();
                    continue;
                }
                Err(e) if self.recover && e.is_recoverable() => {
                    // Only an unclosed `(` or string ends a file early; CLIPS
                    // waits for the rest, so it prints nothing.
                    self.note_at(e.pos, "the file ends inside this form, which is not run");
                    return Ok(Flow::Continue);
                }
                Err(e) => return Err(e),
            };
            if let Some(p) = reader.skip_rest_of_command() {
                self.note_at(
                    Some(p),
                    "not run: CLIPS runs only the first command of a line",
                );
            }
            match self.command(&form) {
                Ok(Flow::Exit) => return Ok(Flow::Exit),
                Ok(Flow::Continue) => {}
                Err(e) if self.recover && e.is_recoverable() => {
                    let construct = form.head().is_some_and(is_construct);
                    self.report(&e, construct.then_some(&form));
                }
                Err(e) => return Err(e),
            }
        }
    }

    /// Print a CLIPS error as CLIPS does, on its error router (standard output),
    /// echoing the construct it was found in, and count it.
    /// An error CLIPS prints and goes on from, in the middle of evaluating
    /// (the function then gives its fallback value); under `--strict` it
    /// stops the program as any other.
    pub(crate) fn complain(&mut self, e: RuleError) -> Result<()> {
        if !self.recover {
            return Err(e);
        }
        self.report(&e, None);
        Ok(())
    }

    fn report(&mut self, e: &RuleError, construct: Option<&Sexp>) {
        let text = self.error_text(e, construct);
        self.router.io.write("werror", &text);
        self.errors_reported += 1;
    }

    /// What CLIPS prints for an error, with the echo of the construct it was
    /// found in.
    fn error_text(&self, e: &RuleError, construct: Option<&Sexp>) -> String {
        let mut text = e.clips_text();
        if let (Phase::Parse | Phase::Counted, Some(form)) = (e.phase, construct) {
            let module = &self.templates.modules[self.templates.current].name;
            text.push_str("\nERROR:\n");
            text.push_str(&crate::rules::pretty::echo(form, module, e.echo, e.pos));
            text.push('\n');
        }
        text
    }

    /// `check-syntax`: FALSE when the text reads as a construct or a command
    /// without error, else CLIPS's pair of the error text, as it would have been
    /// printed, and FALSE (asmplan gives no warnings). Nothing is defined.
    pub(crate) fn check_syntax(&mut self, text: &str) -> Value {
        let module = self.templates.current;
        let form = match crate::rules::lexer::Reader::new(text).next_form() {
            Ok(Some(form @ Sexp::List(..))) => form,
            Ok(_) | Err(_) => return Value::sym("MISSING-LEFT-PARENTHESIS"),
        };
        let construct = form.head().is_some_and(is_construct);
        let result = if construct {
            self.checking_only = true;
            let r = self.construct(&form);
            self.checking_only = false;
            r
        } else {
            let mut scope = Scope::default();
            self.with_ctx(false, "a command", |ctx| {
                parser::expr(ctx, &mut scope, &form)
            })
            .map(drop)
        };
        self.templates.current = module;
        match result {
            Ok(()) => Value::bool(false),
            Err(e) => self.syntax_error(&e.parsing(), construct.then_some(&form)),
        }
    }

    fn syntax_error(&self, e: &RuleError, construct: Option<&Sexp>) -> Value {
        let text = self.error_text(e, construct);
        Value::multi(vec![Value::string(&text), Value::bool(false)])
    }

    /// [`Engine::batch`] for a named file: errors and notes name it.
    pub fn batch_file(&mut self, name: &str, text: &str) -> Result<Flow> {
        let saved = self.loading.replace(Rc::from(name));
        let result = self.batch(text);
        self.loading = saved;
        result.map_err(|e| e.in_file(name))
    }

    /// A note on the place `pos` of the file being read.
    fn note_at(&mut self, pos: Option<crate::rules::error::Pos>, what: &str) {
        let file = self.loading.as_deref().unwrap_or("");
        let place = pos
            .map(|p| format!("{}:{}", p.line, p.col))
            .unwrap_or_default();
        let text = format!("{file}:{place}: {what}");
        self.router.io.note(&text);
    }

    /// [`Engine::load_text`] for a named file: errors name it, and so do run-time
    /// errors of the rules it defines.
    pub fn load_file(&mut self, name: &str, text: &str, echo: bool) -> Result<()> {
        let saved = self.loading.replace(Rc::from(name));
        let result = self.load_text(text, echo);
        self.loading = saved;
        result.map_err(|e| e.in_file(name))
    }

    /// Define every construct of a text, echoing as `load` does when `echo`.
    ///
    /// With [`Engine::recover`], an error is printed as CLIPS prints it, and
    /// what follows up to the next construct is passed over, as CLIPS does.
    pub fn load_text(&mut self, text: &str, echo: bool) -> Result<()> {
        let forms = if self.recover {
            let mut reader = crate::rules::lexer::Reader::new(text);
            let mut forms = Vec::new();
            loop {
                match reader.next_form() {
                    Ok(Some(form)) => forms.push(Ok(form)),
                    Ok(None) => break,
                    Err(e) if e.phase == Phase::Command => forms.push(Err(e)),
                    Err(e) if e.is_recoverable() => {
                        self.note_at(e.pos, "the file ends inside this form, which is not read");
                        break;
                    }
                    Err(e) => return Err(e),
                }
            }
            forms
        } else {
            read_all(text)?.into_iter().map(Ok).collect()
        };
        let saved = self.echo;
        self.echo = echo;
        let result = (|| {
            // After an error CLIPS looks for the next `(def...` without a word.
            let mut skipping = false;
            for form in &forms {
                let construct = match form {
                    Ok(form) if form.head().is_some_and(is_construct) => form,
                    other => {
                        let pos = match other {
                            Ok(form) => form.pos(),
                            Err(e) => e.pos.unwrap_or_default(),
                        };
                        let e = RuleError::at(
                            pos,
                            "CSTRCPSR1",
                            "Expected the beginning of a construct.",
                        )
                        .parsing();
                        if !self.recover {
                            return Err(e);
                        }
                        if !std::mem::replace(&mut skipping, true) {
                            self.report(&e, None);
                        }
                        continue;
                    }
                };
                skipping = false;
                if let Err(e) = self.construct(construct) {
                    let e = e.parsing();
                    if !(self.recover && e.is_recoverable()) {
                        return Err(e);
                    }
                    // CLIPS names the construct before parsing it, except when it
                    // refuses a redefinition, which it checks first, or finds no
                    // name, or finds no module of that name for `M::name`;
                    // defgeneric and defmethod have named theirs already.
                    let kind = construct.head().unwrap_or("");
                    let named = !matches!(e.id, "CSTRCPSR4" | "CSTRCPSR2")
                        && !e.message.starts_with("Unable to find defmodule")
                        && !matches!(kind, "defgeneric" | "defmethod");
                    if self.echo && !self.watch.compilations && named {
                        self.print_mark(kind);
                    } else if self.echo && named {
                        let name = construct
                            .list()
                            .and_then(|l| l.get(1))
                            .and_then(Sexp::symbol);
                        // A defrule's join marks would follow on its line.
                        let space = if kind == "defrule" { " " } else { "\n" };
                        self.router.io.write(
                            "wdialog",
                            &format!("Defining {kind}: {}{space}", name.unwrap_or("")),
                        );
                    }
                    self.report(&e, Some(construct));
                    skipping = true;
                }
            }
            Ok(())
        })();
        self.echo = saved;
        if std::mem::take(&mut self.marks_printed) {
            self.router.io.write("wdialog", "\n");
        }
        result
    }

    /// CLIPS's `clear`: everything defined and asserted goes, and a new
    /// MAIN and initial-fact come; the settings, what is watched, the limits
    /// spent, the random sequence and the fetched text files stay.
    pub(crate) fn clear(&mut self) -> Result<()> {
        // CLIPS's clear retracts the facts through the network first,
        // unwatched: the activations this makes for a moment each
        // draw their rand() number.
        let watch = std::mem::take(&mut self.watch);
        for id in self.facts.ids() {
            self.retract_fact(id)?;
        }
        self.watch = watch;
        let io = std::mem::replace(&mut self.router.io, Box::new(BufferIo::default()));
        let limits = self.limits.clone();
        let out_dir = self.router.out_dir.take();
        let watch = self.watch;
        let (steps, firings, batch_depth) = (self.steps, self.firings, self.batch_depth);
        // A clear called from an expression returns into it: the nesting
        // counts it unwinds stay right.
        let nesting = (self.depth, self.eval_depth, self.evaluation_depth);
        let (recover, errors, loading) = (self.recover, self.errors_reported, self.loading.take());
        let rng = self.rng.clone();
        let text_files = std::mem::take(&mut self.text_files);
        let strategy = self.agenda.strategy();
        let (settings, duplication, reset_globals) =
            (self.settings, self.fact_duplication, self.reset_globals);
        *self = Engine::new(io);
        // CLIPS never reseeds rand(): a clear keeps its sequence.
        self.rng = rng;
        // Nor does it touch the settings: the strategy, the constraint
        // checks, fact duplication and the rest stay as they were set.
        self.set_strategy(strategy);
        (self.settings, self.fact_duplication, self.reset_globals) =
            (settings, duplication, reset_globals);
        (self.recover, self.errors_reported, self.loading) = (recover, errors, loading);
        // What is watched survives a clear, as in CLIPS; the limits
        // bound the whole process, so what was spent stays spent.
        self.limits = limits;
        self.router.out_dir = out_dir;
        self.text_files = text_files;
        self.watch = watch;
        (self.steps, self.firings, self.batch_depth) = (steps, firings, batch_depth);
        (self.depth, self.eval_depth, self.evaluation_depth) = nesting;
        // Then CLIPS's clear leaves MAIN and focuses it again (the rest of
        // the old stack goes unwatched), and asserts the new initial-fact,
        // both under the old watch.
        if self.watch.focus {
            self.router
                .io
                .write("wtrace", "<== Focus MAIN\n==> Focus MAIN\n");
        }
        if self.watch.facts {
            let text = self.facts.values().next().map(|f| {
                format!(
                    "==> f-{:<5} {}
",
                    f.id,
                    self.fact_text(f)
                )
            });
            if let Some(text) = text {
                self.router.io.write("wtrace", &text);
            }
        }
        Ok(())
    }

    pub fn command(&mut self, form: &Sexp) -> Result<Flow> {
        let pos = form.pos();
        let Some(items) = form.list() else {
            return Ok(Flow::Continue); // a bare atom at top level just evaluates
        };
        let head = form.head().unwrap_or("");
        self.net.recycle_entries();
        let result: Result<Flow> = (|| {
            match head {
                // `deftemplate-module` and its kin are functions, not constructs.
                h if h.starts_with("def") && functions::builtin_arity(h).is_none() => {
                    self.construct(form).map_err(RuleError::parsing)?;
                }
                "exit" => return Ok(Flow::Exit),
                "reset" => self.reset()?,
                "clear" => self.clear()?,
                "run" => {
                    let limit = match items.get(1) {
                        Some(e) => match self.eval_top(e)? {
                            Value::Int(i) => Some(i),
                            v => {
                                return Err(RuleError::new(
                                    "ARGACCES5",
                                    format!("run expects an integer, not {}", v.written()),
                                ))
                            }
                        },
                        None => None,
                    };
                    self.run(limit)?;
                }
                "load" | "load*" | "batch" | "batch*" => {
                    let path = match items.get(1) {
                        Some(e) => match self.eval_top(e)? {
                            Value::Str(s) | Value::Symbol(s) => s.to_string(),
                            v => {
                                return Err(RuleError::new(
                                    "ARGACCES5",
                                    format!("{head} expects a file name, not {}", v.written()),
                                ))
                            }
                        },
                        None => {
                            return Err(RuleError::new(
                                "ARGACCES4",
                                format!("{head} expects a file name"),
                            ))
                        }
                    };
                    if self.batch_depth >= MAX_BATCH_DEPTH {
                        return Err(RuleError::new(
                            "",
                            format!(
                                "{head} {path}: files nested deeper than {MAX_BATCH_DEPTH} \
                                 (does a file {head} itself?)"
                            ),
                        ));
                    }
                    let text = self.router.io.read_file(&path).map_err(|e| {
                        // CLIPS names batch* as batch.
                        let function = if head == "batch*" { "batch" } else { head };
                        unreadable(function, &path, &e)
                    })?;
                    self.batch_depth += 1;
                    let r = if head.starts_with("load") {
                        self.load_file(&path, &text, head == "load")
                            .map(|()| Flow::Continue)
                    } else {
                        self.batch_file(&path, &text)
                    };
                    self.batch_depth -= 1;
                    let flow = r.map_err(|e| e.in_file(&path))?;
                    if flow == Flow::Exit {
                        return Ok(Flow::Exit);
                    }
                }
                _ => {
                    self.eval_top(form)?;
                }
            }
            Ok(Flow::Continue)
        })();
        result.map_err(|e| e.or_at(pos))
    }

    /// Evaluate a form at the top level (variables are not errors there).
    pub fn eval_top(&mut self, form: &Sexp) -> Result<Value> {
        self.run_form(form, false, "a command", RuleError::parsing)
    }

    /// Reads one form (`strict`: as a rule's action is read, each variable bound
    /// before use) and runs it; a reading error goes through `refused` first.
    fn run_form(
        &mut self,
        form: &Sexp,
        strict: bool,
        what: &str,
        refused: impl FnOnce(RuleError) -> RuleError,
    ) -> Result<Value> {
        let mut scope = Scope::default();
        let e = self
            .with_ctx(strict, what, |ctx| parser::expr(ctx, &mut scope, form))
            .map_err(refused)?;
        let mut frame = vec![Value::Void; scope.names.len()];
        let v = self.eval(&e, &mut frame);
        self.returning = None;
        v
    }

    /// `eval` of one form: a command read as a rule's action is, so that a
    /// variable it uses unbound is refused before anything runs, with CLIPS's
    /// message (`bind` may still make one).
    pub(crate) fn eval_text(&mut self, form: &Sexp) -> Result<Value> {
        self.run_form(form, true, "eval", |err| match err.id {
            "PRCCODE3" => RuleError::new(
                "STRNGFUN2",
                "Some variables could not be accessed by the eval function.",
            ),
            _ => err.parsing(),
        })
    }

    fn construct(&mut self, form: &Sexp) -> Result<()> {
        let items = form.list().expect("a list");
        let pos = form.pos();
        let head = form.head().unwrap_or("");
        let name = items
            .get(1)
            .and_then(Sexp::symbol)
            .unwrap_or("")
            .to_string();
        if matches!(
            head,
            "deftemplate"
                | "deffacts"
                | "defrule"
                | "deffunction"
                | "defgeneric"
                | "defmethod"
                | "defmodule"
        ) && items.get(1).and_then(Sexp::symbol).is_none()
        {
            // A method's construct is its generic's.
            let kind = if head == "defmethod" {
                "defgeneric"
            } else {
                head
            };
            // CLIPS has laid out a space after the keyword, then read the bad token.
            let echo = match items.get(1) {
                Some(f) => Echo::Token(f.pos()),
                None => Echo::TokenClose(items[0].pos()),
            };
            return Err(RuleError::at(
                pos,
                "CSTRCPSR2",
                format!("Missing name for {kind} construct"),
            )
            .echo(echo));
        }
        // A defmodule's name takes no module; another's `M::name` needs both parts.
        if let (Some(m), bare) = split_name(&name) {
            let part = match head {
                "defmodule" => Some("module specifier"),
                _ if m.is_empty() || bare.is_empty() => Some("construct name"),
                _ => None,
            };
            if let Some(part) = part {
                return Err(RuleError::at(
                    items[1].pos(),
                    "PRNTUTIL2",
                    format!("Syntax Error:  Check appropriate syntax for {part}."),
                )
                .echo(Echo::Token(items[1].pos())));
            }
        }
        // `M::name` defines the construct in M, which becomes the current module.
        let (module, bare) = split_name(&name);
        if let (Some(m), false) = (module, matches!(head, "defmodule" | "defglobal")) {
            self.enter_module(m, items[1].pos())?;
        }
        let name = bare.to_string();
        match head {
            "deftemplate" => {
                let arities = self.user_arities();
                let known = |n: &str| arities.get(n).copied();
                let mut template = parser::deftemplate(items, pos, &known, &mut |e| {
                    self.eval(e, &mut Vec::new())
                })?;
                if self.checking_only {
                    return Ok(());
                }
                if self.templates.conflicts(self.templates.current, &name) {
                    return Err(RuleError::at(
                        items[1].pos(),
                        "CSTRCPSR3",
                        format!("Cannot define deftemplate {name} because of an import/export conflict."),
                    )
                    .echo(Echo::Token(items[1].pos())));
                }
                template.name = Rc::from(name.as_str());
                if let Some(id) = self.templates.own(&template.name) {
                    if self.facts.values().any(|f| f.template == id)
                        || self.net.alphas_of_template.contains_key(&id)
                    {
                        return Err(RuleError::at(
                            pos,
                            "CSTRCPSR4",
                            format!("Cannot redefine deftemplate {name} while it is in use."),
                        )
                        .echo(crate::rules::error::Echo::Token(items[1].pos())));
                    }
                }
                let redefining = self.templates.own(&template.name).is_some();
                self.templates.define(template);
                self.echo_construct("deftemplate", &name, redefining, "");
            }
            "deffacts" => {
                let mut scope = Scope::default();
                let start = if matches!(
                    items.get(2),
                    Some(Sexp::Atom(
                        crate::rules::lexer::Atom::Value(Value::Str(_)),
                        _
                    ))
                ) {
                    3
                } else {
                    2
                };
                let specs = self.with_ctx(true, "deffacts", |ctx| {
                    items[start..]
                        .iter()
                        .map(|f| parser::fact_spec(ctx, &mut scope, f))
                        .collect::<Result<Vec<_>>>()
                })?;
                if self.checking_only {
                    return Ok(());
                }
                let name: Rc<str> = Rc::from(name.as_str());
                let module = self.templates.current;
                let before = self.deffacts.len();
                self.deffacts.retain(|(n, m, _)| *n != name || *m != module);
                let redefining = self.deffacts.len() < before;
                self.deffacts.push((name.clone(), module, specs));
                self.echo_construct("deffacts", &name, redefining, "");
            }
            "defrule" => self.define_rule(items, pos)?,
            "deffunction" => self.define_function(items, pos)?,
            "defgeneric" => self.define_generic(items, pos)?,
            "defmethod" => self.define_method(items, pos)?,
            "defglobal" => {
                let mut i = 1;
                if let Some(m) = items.get(1).and_then(Sexp::symbol) {
                    self.enter_module(m, items[1].pos())?;
                    i = 2;
                }
                while i < items.len() {
                    let name = match &items[i] {
                        Sexp::Atom(crate::rules::lexer::Atom::Global(g), _) => g.clone(),
                        other => {
                            return Err(RuleError::at(
                                other.pos(),
                                "GLOBLPSR1",
                                "expected ?*name* in defglobal",
                            ))
                        }
                    };
                    if items.get(i + 1).and_then(Sexp::symbol) != Some("=") || i + 2 >= items.len()
                    {
                        return Err(RuleError::at(
                            items[i].pos(),
                            "GLOBLPSR1",
                            "expected ?*name* = value in defglobal",
                        ));
                    }
                    let mut scope = Scope::default();
                    let e = self.with_ctx(true, "defglobal", |ctx| {
                        parser::expr(ctx, &mut scope, &items[i + 2])
                    })?;
                    if self.checking_only {
                        i += 3;
                        continue;
                    }
                    let v = self.eval(&e, &mut Vec::new())?;
                    let name: Rc<str> = Rc::from(name.as_str());
                    let module = self.templates.current;
                    self.global_values
                        .insert(global_key(&self.templates, module, &name), v);
                    let before = self.globals.len();
                    self.globals
                        .retain(|(n, _, m)| *n != name || *m != module);
                    let redefining = self.globals.len() < before;
                    self.globals.push((name.clone(), e, module));
                    let module = self.templates.modules[self.templates.current].name.clone();
                    let value = crate::rules::pretty::flat(&items[i + 2]);
                    self.pretty.insert(
                        pretty_key("defglobal", self.templates.current, &name),
                        format!("(defglobal {module} ?*{name}* = {value})"),
                    );
                    self.echo_construct("defglobal", &name, redefining, "");
                    i += 3;
                }
            }
            "defmodule" if self.checking_only => return Ok(()),
            "defmodule" => self.define_module(items, pos)?,
            // COOL's constructs are not defined, so CLIPS without COOL reads
            // them as calls of unknown functions.
            _ => {
                return Err(RuleError::at(
                    pos,
                    "EXPRNPSR3",
                    format!("Missing function declaration for {head}."),
                )
                .hint("COOL (defclass, definstances, defmessage-handler) is outside asmplan's CLIPS subset"))
            }
        }
        if !self.checking_only
            && matches!(head, "deftemplate" | "deffacts" | "defrule" | "deffunction")
        {
            let module = self.templates.modules[self.templates.current].name.clone();
            let text = crate::rules::pretty::construct(form, &module);
            self.pretty
                .insert(pretty_key(head, self.templates.current, &name), text);
        }
        Ok(())
    }

    /// `ppdefrule` and its siblings: the construct as CLIPS prints it.
    pub(crate) fn print_construct(&mut self, kind: &str, name: &str) -> Result<()> {
        // `M::name` is M's own; a bare name may be imported, and is its own module's.
        // A defmodule is in no module and takes no qualifier.
        let (module, bare) = match self.owner_of(name) {
            _ if kind == "defmodule" => (split_name(name).0.is_none().then_some(0), name),
            (module, bare) if split_name(name).0.is_some() => (module, bare),
            (_, bare) => (self.visible_owner(kind, self.templates.current, bare), bare),
        };
        let found = module.and_then(|m| {
            let defined = self
                .construct_names_in(kind, m)
                .iter()
                .any(|n| &**n == bare);
            self.pretty
                .get(&pretty_key(kind, m, bare))
                .filter(|_| defined)
        });
        match found {
            Some(text) => {
                let text = format!("{text}\n");
                self.router.io.write("wdisplay", &text);
                Ok(())
            }
            // The MAIN that CLIPS makes itself has no text, and prints none.
            None if kind == "defmodule" && name == "MAIN" => Ok(()),
            _ => Err(RuleError::new(
                "PRNTUTIL1",
                format!("Unable to find {kind} {name}."),
            )),
        }
    }

    pub(crate) fn forget_pretty(&mut self, kind: &str, name: &str) {
        self.pretty
            .remove(&pretty_key(kind, self.templates.current, name));
    }

    pub(crate) fn echo_definition(&mut self, kind: &str, name: &str) {
        self.echo_construct(kind, name, false, "");
    }

    /// `load`'s trace of one construct; a redefinition is CLIPS's warning.
    /// `marks` follows a defrule's name (its joins, `+j` new and `=j` shared).
    pub(crate) fn echo_construct(&mut self, kind: &str, name: &str, redefining: bool, marks: &str) {
        if self.echo && !self.watch.compilations {
            self.print_mark(kind);
        } else if self.echo {
            let text = if redefining {
                format!("\n[CSTRCPSR1] WARNING: Redefining {kind}: {name}{marks}\n")
            } else {
                format!("Defining {kind}: {name}{marks}\n")
            };
            self.router.io.write("wdialog", &text);
        }
    }

    /// Unwatched, `load` prints one character per construct, and a newline after
    /// the file.
    fn print_mark(&mut self, kind: &str) {
        let mark = match kind {
            "defrule" => "*",
            "deftemplate" => "%",
            "deffacts" => "$",
            "deffunction" => "!",
            "defgeneric" => "^",
            "defmethod" => "&",
            "defglobal" => ":",
            _ => "+",
        };
        self.router.io.write("wdialog", mark);
        self.marks_printed = true;
    }

    fn define_function(&mut self, items: &[Sexp], pos: crate::rules::error::Pos) -> Result<()> {
        let name = items.get(1).and_then(Sexp::symbol).ok_or_else(|| {
            RuleError::at(pos, "PRNTUTIL2", "Syntax Error: deffunction needs a name")
        })?;
        let name = split_name(name).1;
        let mut at = 2;
        if matches!(
            items.get(at),
            Some(Sexp::Atom(
                crate::rules::lexer::Atom::Value(Value::Str(_)),
                _
            ))
        ) {
            at += 1;
        }
        // CLIPS checks the name once it has read the token after it (or
        // after the comment), which its message echoes.
        let refused = |id, message: String| {
            let mut e = RuleError::at(pos, id, message);
            e.phase = Phase::Counted;
            match items.get(at) {
                Some(next) => e.echo(Echo::Token(next.pos())),
                None => e,
            }
        };
        if is_construct(name) {
            let message = "Deffunctions are not allowed to replace constructs.";
            return Err(refused("DFFNXPSR1", message.into()));
        }
        if functions::builtin_arity(name).is_some() {
            let message = "Deffunctions are not allowed to replace external functions.";
            return Err(refused("DFFNXPSR2", message.into()));
        }
        if self.generics.get(name).is_some() {
            let message = "Deffunctions are not allowed to replace generic functions.";
            return Err(refused("DFFNXPSR3", message.into()));
        }
        if self.running_functions.iter().any(|f| &**f == name) {
            let message = format!("Deffunction {name} may not be redefined while it is executing.");
            return Err(refused("DFNXPSR4", message));
        }
        let params = items.get(at).and_then(Sexp::list).ok_or_else(|| {
            RuleError::at(
                pos,
                "PRNTUTIL2",
                "Syntax Error:  Check appropriate syntax for parameter list.",
            )
        })?;
        let mut scope = Scope::default();
        let mut rest = false;
        for p in params {
            let param_error = |id, message: &str| {
                let mut e = RuleError::at(p.pos(), id, message).echo(Echo::Token(p.pos()));
                if id != "PRNTUTIL2" {
                    e.phase = Phase::Counted;
                }
                e
            };
            let (Sexp::Atom(Atom::Var(v), _) | Sexp::Atom(Atom::MultiVar(v), _)) = p else {
                let message = "Syntax Error:  Check appropriate syntax for parameter list.";
                return Err(param_error("PRNTUTIL2", message));
            };
            if scope.find(v).is_some() {
                return Err(param_error(
                    "PRCCODE7",
                    "Duplicate parameter names not allowed.",
                ));
            }
            if rest {
                let message = "No parameters allowed after wildcard parameter.";
                return Err(param_error("PRCCODE8", message));
            }
            scope.add(v);
            rest = matches!(p, Sexp::Atom(Atom::MultiVar(_), _));
        }
        let required = scope.names.len() - usize::from(rest);
        let name_rc: Rc<str> = Rc::from(name);
        let redefining = self.functions.contains_key(&name_rc);
        let old = self.functions.get(&name_rc).cloned();
        // Declare first, so the body may call itself.
        self.functions.insert(
            name_rc.clone(),
            Rc::new(Function {
                name: name_rc.clone(),
                required,
                rest,
                frame: 0,
                body: Vec::new(),
            }),
        );
        let body = self.with_ctx(true, "deffunction", |ctx| {
            items[at + 1..]
                .iter()
                .map(|f| parser::expr(ctx, &mut scope, f))
                .collect::<Result<Vec<_>>>()
        });
        // A redefinition that fails leaves no deffunction of the name, as in
        // CLIPS; a check leaves what was there.
        match old {
            Some(f) if self.checking_only => {
                self.functions.insert(name_rc.clone(), f);
            }
            _ if body.is_err() || self.checking_only => {
                self.functions.remove(&name_rc);
                self.function_order.retain(|(n, _)| *n != name_rc);
            }
            _ => {}
        }
        let body = body?;
        if self.checking_only {
            return Ok(());
        }
        if !self.function_order.iter().any(|(n, _)| *n == name_rc) {
            self.function_order
                .push((name_rc.clone(), self.templates.current));
        }
        self.functions.insert(
            name_rc.clone(),
            Rc::new(Function {
                name: name_rc,
                required,
                rest,
                frame: scope.names.len(),
                body,
            }),
        );
        self.echo_construct("deffunction", name, redefining, "");
        Ok(())
    }
}

fn default_value(multi: bool, values: Vec<Value>) -> Value {
    if multi {
        Value::multi(values)
    } else {
        values
            .into_iter()
            .next()
            .unwrap_or_else(|| Value::sym("nil"))
    }
}

/// The constructs asmplan defines (COOL's are not among them).
fn is_construct(head: &str) -> bool {
    matches!(
        head,
        "deftemplate"
            | "deffacts"
            | "defrule"
            | "deffunction"
            | "defglobal"
            | "defmodule"
            | "defgeneric"
            | "defmethod"
    )
}

/// The error for a file `function` could not read: CLIPS's own when there is no
/// such file (the program goes on), asmplan's when its sandbox or its size limit
/// refused the file (that stops the run, with the reason).
pub(crate) fn unreadable(function: &str, path: &str, why: &std::io::Error) -> RuleError {
    if why.kind() == std::io::ErrorKind::NotFound {
        RuleError::new(
            "ARGACCES2",
            format!("Function {function} was unable to open file {path}."),
        )
    } else {
        RuleError::new("", format!("{function}: cannot read {path}: {why}"))
    }
}

/// The key of a construct's pretty-printed text: two modules may each have a
/// construct of one name.
pub(crate) fn pretty_key(kind: &str, module: usize, name: &str) -> String {
    format!("{kind} {module} {name}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rules::ast::Op;
    use proptest::prelude::*;

    /// A field of a generated pattern: one of three symbols, one of three
    /// rule variables, a variable local to a `not` or `exists`, or `?`.
    #[derive(Clone, Copy, Debug)]
    enum Field {
        Const(u8),
        Var(u8),
        Local(u8),
        Wild,
    }

    #[derive(Clone, Debug)]
    struct Pattern {
        relation: u8,
        fields: [Field; 2],
    }

    /// A generated CE: a pattern, or `not`/`exists` around one or more CEs
    /// (several make a group; nested ones a `forall`-like shape).
    #[derive(Clone, Debug)]
    enum Item {
        Pat(Pattern),
        Not(Vec<Item>),
        Exists(Vec<Item>),
        /// `(exists (or A B ...))`, each item one alternative.
        ExistsOr(Vec<Item>),
    }

    fn field() -> impl Strategy<Value = Field> {
        prop_oneof![
            3 => (0u8..3).prop_map(Field::Const),
            3 => (0u8..3).prop_map(Field::Var),
            1 => Just(Field::Wild),
        ]
    }

    fn pattern() -> impl Strategy<Value = Pattern> {
        (0u8..3, field(), field()).prop_map(|(relation, a, b)| Pattern {
            relation,
            fields: [a, b],
        })
    }

    fn item() -> impl Strategy<Value = Item> {
        let leaf = pattern().prop_map(Item::Pat);
        leaf.prop_recursive(2, 8, 3, |inner| {
            let group = prop::collection::vec(inner.clone(), 1..=3);
            prop_oneof![
                6 => pattern().prop_map(Item::Pat),
                2 => group.clone().prop_map(Item::Not),
                1 => group.clone().prop_map(Item::Exists),
                1 => prop::collection::vec(inner, 2..=3).prop_map(Item::ExistsOr),
            ]
        })
    }

    /// A rule's CEs. A variable first met inside a `not` or an `exists`
    /// becomes a local one, named apart from every other (a variable bound
    /// inside one is local to it, and CLIPS refuses its use after).
    fn rule() -> impl Strategy<Value = Vec<Item>> {
        fn scope(items: &mut [Item], bound: &mut [bool; 3], inside: bool, locals: &mut u8) {
            for item in items {
                match item {
                    Item::Pat(p) => {
                        for f in &mut p.fields {
                            if let Field::Var(v) = *f {
                                if !bound[v as usize] {
                                    if inside {
                                        *f = Field::Local(*locals);
                                        *locals += 1;
                                    } else {
                                        bound[v as usize] = true;
                                    }
                                }
                            }
                        }
                    }
                    Item::Not(group) | Item::Exists(group) | Item::ExistsOr(group) => {
                        scope(group, &mut bound.clone(), true, locals);
                    }
                }
            }
        }
        prop::collection::vec(item(), 1..=3).prop_map(|mut items| {
            scope(&mut items, &mut [false; 3], false, &mut 0);
            items
        })
    }

    fn item_text(item: &Item) -> String {
        let field = |f: &Field| match f {
            Field::Const(c) => format!("c{c}"),
            Field::Var(v) => format!("?x{v}"),
            Field::Local(v) => format!("?l{v}"),
            Field::Wild => "?".to_string(),
        };
        let group = |items: &[Item]| items.iter().map(item_text).collect::<Vec<_>>().join(" ");
        match item {
            Item::Pat(p) => format!(
                "(rel{} {} {})",
                p.relation,
                field(&p.fields[0]),
                field(&p.fields[1])
            ),
            Item::Not(items) if items.len() == 1 => format!("(not {})", group(items)),
            Item::Not(items) => format!("(not (and {}))", group(items)),
            Item::Exists(items) => format!("(exists {})", group(items)),
            Item::ExistsOr(items) => format!("(exists (or {}))", group(items)),
        }
    }

    fn text(rules: &[Vec<Item>]) -> String {
        let mut out = String::new();
        for (i, r) in rules.iter().enumerate() {
            let ces: Vec<String> = r.iter().map(item_text).collect();
            out.push_str(&format!("(defrule r{i} {} =>)\n", ces.join(" ")));
        }
        out
    }

    type Bound = Vec<(String, String)>;

    /// Every match of a rule by brute force: each positive pattern against
    /// every live fact, with the bindings so far; a `not` holds when its CEs
    /// have no match with those bindings, an `exists` when they have one
    /// (once, however many).
    fn naive(rule: &[Item], facts: &[(u64, String, Vec<String>)]) -> Vec<Vec<u64>> {
        fn fits(p: &Pattern, fact: &(u64, String, Vec<String>), bound: &mut Bound) -> bool {
            if fact.1 != format!("rel{}", p.relation) || fact.2.len() != 2 {
                return false;
            }
            for (f, v) in p.fields.iter().zip(&fact.2) {
                let name = match f {
                    Field::Const(c) if *v != format!("c{c}") => return false,
                    Field::Var(x) => format!("x{x}"),
                    Field::Local(x) => format!("l{x}"),
                    _ => continue,
                };
                match bound.iter().find(|(n, _)| *n == name) {
                    Some((_, b)) if b != v => return false,
                    Some(_) => {}
                    None => bound.push((name, v.clone())),
                }
            }
            true
        }
        fn walk(
            rule: &[Item],
            facts: &[(u64, String, Vec<String>)],
            bound: Bound,
            chosen: Vec<u64>,
            out: &mut Vec<Vec<u64>>,
        ) {
            let Some((item, rest)) = rule.split_first() else {
                out.push(chosen);
                return;
            };
            match item {
                Item::Not(group) | Item::Exists(group) => {
                    let mut inner = Vec::new();
                    walk(group, facts, bound.clone(), Vec::new(), &mut inner);
                    if inner.is_empty() == matches!(item, Item::Not(_)) {
                        walk(rest, facts, bound, chosen, out);
                    }
                }
                Item::ExistsOr(alternatives) => {
                    let holds = alternatives.iter().any(|alternative| {
                        let mut inner = Vec::new();
                        let one = std::slice::from_ref(alternative);
                        walk(one, facts, bound.clone(), Vec::new(), &mut inner);
                        !inner.is_empty()
                    });
                    if holds {
                        walk(rest, facts, bound, chosen, out);
                    }
                }
                Item::Pat(p) => {
                    for f in facts {
                        let mut b = bound.clone();
                        if fits(p, f, &mut b) {
                            let mut c = chosen.clone();
                            c.push(f.0);
                            walk(rest, facts, b, c, out);
                        }
                    }
                }
            }
        }
        let mut out = Vec::new();
        walk(rule, facts, Vec::new(), Vec::new(), &mut out);
        out
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(1000))]
        /// The agenda after every assert and retract is what matching every
        /// rule against the whole fact-list from scratch gives: the Rete
        /// network's incremental bookkeeping (joins, hashed memories, negation,
        /// deletion, groups under `not` and `exists`) loses and invents
        /// nothing.
        #[test]
        fn the_agenda_is_what_matching_from_scratch_gives(
            rules in prop::collection::vec(rule(), 1..=4),
            ops in prop::collection::vec((any::<bool>(), 0u8..3, 0u8..3, 0u8..3), 1..60),
        ) {
            let mut e = Engine::new(Box::new(BufferIo::default()));
            e.load_text(&text(&rules), false).unwrap();
            e.batch("(reset)").unwrap();
            for (assert, relation, a, b) in ops {
                let live: Vec<u64> = e.facts.ids().into_iter().filter(|&id| id != 0).collect();
                if assert || live.is_empty() {
                    e.batch(&format!("(assert (rel{relation} c{a} c{b}))")).unwrap();
                } else {
                    let id = live[(a as usize * 3 + b as usize) % live.len()];
                    e.batch(&format!("(retract {id})")).unwrap();
                }
                let facts: Vec<(u64, String, Vec<String>)> = e
                    .facts
                    .values()
                    .map(|f| {
                        let values = f.fields.iter().flat_map(|v| v.fields()).map(|v| v.display().to_string()).collect();
                        (f.id, e.templates.list[f.template].name.to_string(), values)
                    })
                    .collect();
                let mut expected: Vec<(String, Vec<u64>)> = Vec::new();
                for (i, r) in rules.iter().enumerate() {
                    for m in naive(r, &facts) {
                        expected.push((format!("r{i}"), m));
                    }
                }
                let mut got: Vec<(String, Vec<u64>)> = e
                    .agenda
                    .iter()
                    .map(|(_, a)| {
                        let facts = e.net.basis(a.token).into_iter().flatten().filter(|&f| f != 0).collect();
                        (e.rules[a.rule].name.to_string(), facts)
                    })
                    .collect();
                expected.sort();
                got.sort();
                prop_assert_eq!(got, expected, "rules:\n{}", text(&rules));
            }
        }
    }

    /// What a group cannot hold is refused by name, with the rule's.
    #[test]
    fn an_empty_group_is_refused_by_name() {
        let mut e = Engine::new(Box::new(BufferIo::default()));
        let err = e
            .load_text("(defrule r (not (and)) =>)", false)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("defrule r: an empty not or exists is outside asmplan's CLIPS subset"),
            "{err}"
        );
    }

    /// The matcher's fast path needs the operator decided at compile time: a
    /// call of a built-in comparison or arithmetic function on two arguments
    /// compiles to its [`Op`], in a deffunction and in a rule's test alike.
    #[test]
    fn built_in_operators_compile_to_their_op() {
        let mut e = Engine::new(Box::new(BufferIo::default()));
        e.load_text(
            "(deffunction f (?x) (< ?x 3) (+ ?x 1) (str-cat ?x))\n\
             (defrule r (n ?x&:(>= ?x 2)) (test (eq ?x 4)) =>)",
            false,
        )
        .unwrap();
        let ops: Vec<Option<Op>> = e.functions["f"]
            .body
            .iter()
            .map(|x| match x {
                Expr::Call(c) => c.op,
                other => panic!("{other:?}"),
            })
            .collect();
        assert_eq!(ops, [Some(Op::Lt), Some(Op::Add), None]);
        let tests = format!("{:?}", e.rules[0].disjuncts);
        assert!(tests.contains("op: Some(Ge)"), "{tests}");
        assert!(tests.contains("op: Some(Eq)"), "{tests}");
    }
}
