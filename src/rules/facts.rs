//! Templates and facts: deftemplate slots with their constraints and
//! defaults, ordered facts as implied templates (CLIPS tmpltdef.c, factmngr.c).

use std::collections::BTreeMap;
use std::fmt;
use std::rc::Rc;

use rustc_hash::FxHashMap;

use super::ast::Expr;
use super::constraints::Constraints;
use super::error::{Result, RuleError};
use super::modules::{split_name, visible_in, Kind, Module};
use super::value::Value;

#[derive(Clone, Debug)]
pub enum SlotDefault {
    /// `(default ?DERIVE)` or no default: derived from the constraints.
    Derive,
    /// `(default ?NONE)`: the slot must be given.
    Required,
    Static(Vec<Value>),
    /// `(default-dynamic ...)`: evaluated at each assert.
    Dynamic(Vec<Expr>),
}

#[derive(Clone, Debug)]
pub struct SlotDef {
    pub name: Rc<str>,
    pub multi: bool,
    pub default: SlotDefault,
    /// `type`, `allowed-...`, `range` and `cardinality`.
    pub constraints: Constraints,
}

impl SlotDef {
    pub fn new(name: &str, multi: bool) -> SlotDef {
        SlotDef {
            name: Rc::from(name),
            multi,
            default: SlotDefault::Derive,
            constraints: Constraints::default(),
        }
    }

    /// The ?DERIVE default of CLIPS (see [`Constraints::derived`]).
    pub fn derived(&self) -> Result<Value> {
        self.constraints.derived(self.multi)
    }

    /// Which of the slot's constraints a value breaks, in the words CLIPS ends
    /// its CSTRNCHK1 messages with ("does not match the allowed types for
    /// slot x."), with asmplan's own error for it.
    pub fn violated(&self, template: &str, value: &Value) -> Option<(String, RuleError)> {
        let violation = self.constraints.check(value)?;
        let why = self.constraints.explain(violation, &self.name);
        let e = RuleError::new(
            "CSTRNCHK1",
            format!(
                "slot {} of deftemplate {template} does not allow {}: it {why}",
                self.name,
                value.written()
            ),
        );
        Some((why, e))
    }
}

#[derive(Clone, Debug)]
pub struct Template {
    pub name: Rc<str>,
    pub slots: Vec<SlotDef>,
    /// An ordered fact's template: one unnamed multislot.
    pub implied: bool,
    /// The module that owns it.
    pub module: usize,
}

impl Template {
    pub fn implied(name: &str) -> Template {
        Template {
            name: Rc::from(name),
            slots: vec![SlotDef::new("implied", true)],
            implied: true,
            module: 0,
        }
    }
    pub fn slot(&self, name: &str) -> Option<usize> {
        self.slots.iter().position(|s| &*s.name == name)
    }
    /// The slot named `name`, or CLIPS's TMPLTDEF1 for a name the template
    /// does not have.
    pub fn slot_named(&self, name: &str) -> Result<usize> {
        self.slot(name).ok_or_else(|| {
            RuleError::new(
                "TMPLTDEF1",
                format!(
                    "Invalid slot {name} not defined in corresponding deftemplate {}.",
                    self.name
                ),
            )
        })
    }
}

/// A fact: its index (`f-N`), its template and one value per slot (a
/// multislot holds a `Value::Multi`; an ordered fact's fields are its one
/// multislot).
/// The fact-list (CLIPS factmngr.c): the live facts by index, each fact's
/// index by its contents (for the duplicate check), the next index to give,
/// and how many fields the live facts hold (see [`fields_weight`]).
#[derive(Debug, Default)]
pub struct FactList {
    live: BTreeMap<u64, Fact>,
    by_contents: FxHashMap<(usize, Rc<[Value]>), u64>,
    next: u64,
    fields: u64,
}

impl FactList {
    #[inline]
    pub fn get(&self, id: u64) -> Option<&Fact> {
        self.live.get(&id)
    }

    #[inline]
    pub fn contains(&self, id: u64) -> bool {
        self.live.contains_key(&id)
    }

    #[inline]
    pub fn len(&self) -> usize {
        self.live.len()
    }

    #[inline]
    pub fn is_empty(&self) -> bool {
        self.live.is_empty()
    }

    /// The live facts, oldest first.
    #[inline]
    pub fn values(&self) -> impl Iterator<Item = &Fact> {
        self.live.values()
    }

    /// The oldest live fact of a template after fact `after` (from the start
    /// when None), and how many facts were passed over to find it (the caller
    /// counts them against its step limit).
    pub fn next_of(&self, template: usize, after: Option<u64>) -> (Option<u64>, u64) {
        let from = after.map_or(0, |a| a.saturating_add(1));
        let mut passed = 0;
        for (&id, f) in self.live.range(from..) {
            if f.template == template {
                return (Some(id), passed);
            }
            passed += 1;
        }
        (None, passed)
    }

    /// The live facts' indices, oldest first.
    pub fn ids(&self) -> Vec<u64> {
        self.live.keys().copied().collect()
    }

    /// The live fact with these contents, if any.
    #[inline]
    pub fn find(&self, template: usize, fields: &Rc<[Value]>) -> Option<u64> {
        self.by_contents.get(&(template, fields.clone())).copied()
    }

    /// The fields the live facts hold, as [`fields_weight`] counts them.
    #[inline]
    pub fn fields_held(&self) -> u64 {
        self.fields
    }

    /// Adds a fact under the next index. `weight` is its [`fields_weight`],
    /// which the caller has for its limit check. Of equal facts (duplication
    /// on), the contents index keeps the oldest.
    pub fn add(&mut self, template: usize, fields: Rc<[Value]>, weight: u64) -> &Fact {
        debug_assert_eq!(weight, fields_weight(&fields));
        let id = self.next;
        self.next += 1;
        self.fields += weight;
        self.by_contents
            .entry((template, fields.clone()))
            .or_insert(id);
        self.live.entry(id).or_insert(Fact {
            id,
            template,
            fields,
        })
    }

    pub fn remove(&mut self, id: u64) -> Option<Fact> {
        let fact = self.live.remove(&id)?;
        self.fields -= fields_weight(&fact.fields);
        let key = (fact.template, fact.fields.clone());
        if self.by_contents.get(&key) == Some(&id) {
            self.by_contents.remove(&key);
        }
        Some(fact)
    }

    /// `reset` numbers facts from 0 again (the list is empty by then).
    pub fn restart_numbering(&mut self) {
        self.next = 0;
    }
}

/// What a fact's fields count against the engine's field limit: one per field
/// and per field of a multifield, and one per 16 bytes of a string or symbol.
pub fn fields_weight(fields: &[Value]) -> u64 {
    fn one(v: &Value) -> u64 {
        match v {
            Value::Str(s) | Value::Symbol(s) => 1 + s.len() as u64 / 16,
            _ => 1,
        }
    }
    fields
        .iter()
        .map(|v| match v {
            Value::Multi(m) => 1 + m.iter().map(one).sum::<u64>(),
            v => one(v),
        })
        .sum()
}

#[derive(Clone, Debug)]
pub struct Fact {
    pub id: u64,
    pub template: usize,
    pub fields: Rc<[Value]>,
}

impl Fact {
    /// The values of a slot as a list: a multislot's items, or the one value.
    pub fn slot_values(&self, slot: usize) -> &[Value] {
        match &self.fields[slot] {
            Value::Multi(items) => items,
            v => std::slice::from_ref(v),
        }
    }
}

/// Prints a fact as `(facts)` does.
pub struct FactText<'a> {
    pub fact: &'a Fact,
    pub template: &'a Template,
}

impl fmt::Display for FactText<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "({}", self.template.name)?;
        if self.template.implied {
            for v in self.fact.slot_values(0) {
                write!(f, " {}", v.written())?;
            }
        } else {
            for (slot, value) in self.template.slots.iter().zip(self.fact.fields.iter()) {
                f.write_str(" ")?;
                write_slot(f, &slot.name, value)?;
            }
        }
        f.write_str(")")
    }
}

/// A template fact's slot as facts show it: `(name value...)`, a
/// multislot's items one space apart.
pub fn write_slot(out: &mut impl fmt::Write, name: &str, value: &Value) -> fmt::Result {
    write!(out, "({name}")?;
    match value {
        Value::Multi(items) => {
            for v in items.iter() {
                write!(out, " {}", v.written())?;
            }
        }
        v => write!(out, " {}", v.written())?,
    }
    out.write_str(")")
}

/// Every template, in definition order, and the modules that own them; names
/// resolve from the current module ([`super::modules`]). Ordered facts create
/// their implied template, in the current module, on first use.
#[derive(Clone, Debug)]
pub struct Templates {
    pub list: Vec<Template>,
    by_name: rustc_hash::FxHashMap<(usize, Rc<str>), usize>,
    pub modules: Vec<Module>,
    /// The module constructs are defined in and names resolve from.
    pub current: usize,
}

impl Default for Templates {
    fn default() -> Templates {
        Templates {
            list: Vec::new(),
            by_name: Default::default(),
            modules: vec![Module::new("MAIN")],
            current: 0,
        }
    }
}

impl Templates {
    /// The template a name means in the current module: its own, or one it
    /// imports (`M::name` names M's).
    pub fn get(&self, name: &str) -> Option<usize> {
        match split_name(name) {
            (Some(m), n) => {
                let m = self.module(m)?;
                self.by_name.get(&(m, Rc::from(n))).copied()
            }
            (None, n) => self.visible_from(self.current, n),
        }
    }

    /// The template `name` means in module `from`: its own, or one it imports.
    fn visible_from(&self, from: usize, name: &str) -> Option<usize> {
        let key = |m: usize| (m, Rc::from(name));
        let defines = |m: usize| self.by_name.contains_key(&key(m));
        let m = visible_in(&self.modules, from, Some(Kind::Template), name, defines)?;
        self.by_name.get(&key(m)).copied()
    }

    /// Whether a deftemplate `name` in `module` would clash with another of that
    /// name, CLIPS's import/export conflict: `module` sees one it imports, or a
    /// module that would see this one through its imports already sees another.
    pub fn conflicts(&self, module: usize, name: &str) -> bool {
        let other = |from: usize| {
            self.visible_from(from, name)
                .is_some_and(|id| self.list[id].module != module)
        };
        other(module)
            || (0..self.modules.len()).filter(|&x| x != module).any(|x| {
                let reaches = |m: usize| m == module;
                visible_in(&self.modules, x, Some(Kind::Template), name, reaches).is_some()
                    && other(x)
            })
    }

    /// A deftemplate that a new module's imports would bring in twice, two of one
    /// name from different modules (CLIPS's import/export conflict); the first
    /// such in definition order.
    pub fn import_conflict(&self, module: &Module) -> Option<Rc<str>> {
        let mut seen = rustc_hash::FxHashSet::default();
        self.list
            .iter()
            .filter(|t| self.by_name.contains_key(&(t.module, t.name.clone())))
            .map(|t| t.name.clone())
            .filter(|n| seen.insert(n.clone()))
            .find(|n| {
                let mut ids = module
                    .sources(Kind::Template, n)
                    .filter(|&m| self.modules[m].exports(Kind::Template, n))
                    .filter_map(|m| self.visible_from(m, n));
                ids.next().is_some_and(|first| ids.any(|id| id != first))
            })
    }

    pub fn module(&self, name: &str) -> Option<usize> {
        self.modules.iter().position(|m| &*m.name == name)
    }

    /// Whether facts of a template are listed by `(facts)` in the current module.
    pub fn is_visible(&self, template: usize) -> bool {
        self.get(&self.list[template].name) == Some(template)
    }

    /// The template of an ordered fact `(name ...)`, created if new.
    pub fn implied(&mut self, name: &str) -> Result<usize> {
        match self.get(name) {
            Some(id) if self.list[id].implied => Ok(id),
            Some(_) => Err(RuleError::new(
                "",
                format!("{name} is a deftemplate; use (slot value) pairs, not ordered fields"),
            )),
            None => match split_name(name) {
                // `M::name` must name a deftemplate: an ordered fact takes no
                // module, whether or not M exists.
                (Some(_), _) => Err(RuleError::new(
                    "MODULDEF1",
                    "Illegal use of the module specifier.",
                )),
                (None, bare) if self.conflicts(self.current, bare) => Err(RuleError::new(
                    "CSTRCPSR3",
                    format!(
                        "Cannot define implied deftemplate {bare} because of an import/export conflict."
                    ),
                )),
                (None, bare) => Ok(self.add(Template::implied(bare))),
            },
        }
    }

    /// Add a template to the current module.
    pub fn add(&mut self, mut template: Template) -> usize {
        let id = self.list.len();
        template.module = self.current;
        self.by_name
            .insert((self.current, template.name.clone()), id);
        self.list.push(template);
        id
    }

    /// Define a template in the current module; a redefinition keeps its id.
    pub fn define(&mut self, mut template: Template) -> usize {
        match self.by_name.get(&(self.current, template.name.clone())) {
            Some(&id) => {
                template.module = self.current;
                self.list[id] = template;
                id
            }
            None => self.add(template),
        }
    }

    /// Delete a template nothing uses: its name is free, and its entry belongs to
    /// no module, so no listing shows it (ids stay as they are, facts and
    /// patterns keep theirs).
    pub fn remove(&mut self, id: usize) {
        let t = &mut self.list[id];
        self.by_name.remove(&(t.module, t.name.clone()));
        t.module = usize::MAX;
    }

    /// The id of a template of the current module itself (not an imported one).
    pub fn own(&self, name: &str) -> Option<usize> {
        self.by_name.get(&(self.current, Rc::from(name))).copied()
    }
}
