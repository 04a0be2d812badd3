//! The product model: components, precedence, stability and fitness weights.
//!
//! `product.toml` is what people write (fixtures/paper14.toml is a full example); it is parsed
//! with spans so that every validation error names the file, line and column.
//! The validated [`Product`] is also the `product` block that seq.json carries,
//! so one type serves both and [`Product::validate`] guards both doors.
//!
//! What validation guarantees: at least one component, unique positive ids,
//! `base`, `after` and `stability` refer to existing components, no component
//! needs itself, precedence is acyclic, weights lie in [0, 1], names are valid
//! CLIPS symbols (the task plan turns them into symbols), `count` ≥ 1, tools ≥ 0.

use std::collections::BTreeMap;
use std::ops::Range;

use serde::{Deserialize, Serialize};
use toml::Spanned;

use crate::spanned::toml_error;

pub use crate::spanned::{line_col, SpanError};

crate::vocabulary! {
    /// Assembly direction of a component (Table 1): the axis and sign along which it is
    /// inserted.
    pub enum Direction("direction") {
        XPlus = "x+",
        XMinus = "x-",
        YPlus = "y+",
        YMinus = "y-",
        ZPlus = "z+",
        ZMinus = "z-",
    }
}

impl Direction {
    /// Index 0..6 into [`Direction::ALL`].
    ///
    /// ```
    /// use asmplan::product::Direction;
    /// assert_eq!(Direction::parse("y-").map(Direction::index), Some(3));
    /// assert_eq!(Direction::parse("up"), None);
    /// ```
    pub fn index(self) -> usize {
        self as usize
    }
}

crate::vocabulary! {
    /// Who assembles a component (the knowledge base's `assembly_method`): the robot
    /// alone (`none`, the default), the operator by hand (`manual`), or the robot
    /// holding it while the operator fixes it (`hybrid`).
    #[derive(Default)]
    pub enum Requirement("requirement") {
        #[default]
        None = "none",
        Manual = "manual",
        Hybrid = "hybrid",
    }
}

crate::vocabulary! {
    /// What a component is; fasteners get the screwing tool in the task plan.
    #[derive(Default)]
    pub enum Kind("kind") {
        #[default]
        FunctionalPart = "functional_part",
        Fastener = "fastener",
    }
}

crate::vocabulary! {
    /// Stability of assembling `to` right after `from` (Eq. 6): stable = 2,
    /// conditional = 1.
    pub enum Stability("kind") {
        Stable = "stable",
        Conditional = "conditional",
    }
}

impl Stability {
    /// The value in the stability matrix SM (Eq. 6); unlisted pairs are 0.
    pub fn value(self) -> u32 {
        match self {
            Stability::Stable => 2,
            Stability::Conditional => 1,
        }
    }
}

/// Weights of Eq. 8. Defaults are the paper's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Weights {
    pub direction: f64,
    pub tool: f64,
    pub base: f64,
    pub stability: f64,
}

impl Default for Weights {
    fn default() -> Self {
        Weights {
            direction: 0.25,
            tool: 0.25,
            base: 0.1,
            stability: 0.4,
        }
    }
}

/// One component of the product (one row of Table 1 plus its precedence from Fig. 3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Component {
    pub id: u32,
    pub name: String,
    #[serde(default)]
    pub kind: Kind,
    #[serde(default = "one")]
    pub count: u32,
    pub direction: Direction,
    pub tool: u32,
    /// Ids that must already be assembled before this one.
    #[serde(default)]
    pub after: Vec<u32>,
    #[serde(default)]
    pub contacts: Vec<u32>,
    #[serde(default)]
    pub thread: bool,
    #[serde(default)]
    pub requirement: Requirement,
}

fn one() -> u32 {
    1
}

/// A directed stability pair: `to` assembled right after `from`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StabilityPair {
    pub from: u32,
    pub to: u32,
    pub kind: Stability,
}

/// A validated product. Components are kept in ascending id order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Product {
    pub name: String,
    pub base: u32,
    /// The base is placed first (Eq. 5), so it may list no predecessors: a base with
    /// `after` is refused unless this is set, for a product whose base really waits
    /// (B is then 0 for every feasible sequence).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub allow_base_predecessors: bool,
    #[serde(default)]
    pub weights: Weights,
    pub components: Vec<Component>,
    #[serde(default)]
    pub stability: Vec<StabilityPair>,
}

// ---- raw, spanned form of product.toml ----

#[derive(Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(rename = "product.toml")]
pub(crate) struct RawProduct {
    /// The product's name, free text of at most 1000 bytes.
    #[schemars(with = "String")]
    name: Spanned<String>,
    /// The id of the base component, placed first (B = 1 in Eq. 5).
    #[schemars(with = "u32")]
    base: Spanned<i64>,
    /// Allow the base to have `after` (it then cannot be first without a violation).
    #[serde(default)]
    allow_base_predecessors: bool,
    /// The weights of Eq. 8; each defaults to the paper's.
    #[schemars(with = "Option<RawWeights>")]
    weights: Option<Spanned<RawWeights>>,
    /// The components, at least one, at most 5000.
    #[serde(default)]
    #[schemars(with = "Vec<RawComponent>")]
    component: Vec<Spanned<RawComponent>>,
    /// Stable and conditionally stable consecutive pairs (Eq. 6); unlisted pairs are unstable.
    #[serde(default)]
    #[schemars(with = "Vec<RawStability>")]
    stability: Vec<Spanned<RawStability>>,
}

#[derive(Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct RawWeights {
    /// Weight of the direction-change term (default 0.25).
    #[schemars(with = "Option<f64>")]
    direction: Option<Spanned<f64>>,
    /// Weight of the tool-change term (default 0.25).
    #[schemars(with = "Option<f64>")]
    tool: Option<Spanned<f64>>,
    /// Weight of the base term (default 0.1).
    #[schemars(with = "Option<f64>")]
    base: Option<Spanned<f64>>,
    /// Weight of the stability term (default 0.4).
    #[schemars(with = "Option<f64>")]
    stability: Option<Spanned<f64>>,
}

#[derive(Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct RawComponent {
    /// A unique id, 1 or more.
    #[schemars(with = "u32")]
    id: Spanned<i64>,
    /// A CLIPS symbol (default `partID`): the template file of `locate` is NAME.png.
    #[schemars(with = "Option<String>")]
    name: Option<Spanned<String>>,
    /// functional_part (default) or fastener (screwed in).
    #[schemars(with = "Option<Kind>")]
    kind: Option<Spanned<String>>,
    /// Identical pieces of this component, 1 (default) to 1000.
    #[schemars(with = "Option<u32>")]
    count: Option<Spanned<i64>>,
    /// The axis and sign of insertion.
    #[schemars(with = "Direction")]
    direction: Spanned<String>,
    /// The gripper, numbered from 1.
    #[schemars(with = "u32")]
    tool: Spanned<i64>,
    /// Ids that must be in place before this one (precedence).
    #[schemars(with = "Option<Vec<u32>>")]
    after: Option<Vec<Spanned<i64>>>,
    /// Ids this one touches once assembled: given to the knowledge base, not scored.
    #[schemars(with = "Option<Vec<u32>>")]
    contacts: Option<Vec<Spanned<i64>>>,
    /// A threaded part: screwed in like a fastener (default false).
    thread: Option<bool>,
    /// Who assembles it: none (the robot, default), manual or hybrid.
    #[schemars(with = "Option<Requirement>")]
    requirement: Option<Spanned<String>>,
}

#[derive(Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct RawStability {
    /// The component assembled first.
    #[schemars(with = "u32")]
    from: Spanned<i64>,
    /// The component assembled right after it.
    #[schemars(with = "u32")]
    to: Spanned<i64>,
    /// stable (2 in SM) or conditional (1).
    #[schemars(with = "Stability")]
    kind: Spanned<String>,
}

fn span_of<T>(s: &Spanned<T>) -> Option<Range<usize>> {
    Some(s.span())
}

/// Parses and validates product.toml text.
///
/// # Errors
/// A [`SpanError`] whose span points at the offending key or value.
pub fn parse_product_toml(text: &str) -> Result<Product, SpanError> {
    let raw: RawProduct = toml::from_str(text).map_err(|e| toml_error(&e, text))?;
    let mut spans = Spans::default();
    let weights = match &raw.weights {
        None => Weights::default(),
        Some(w) => {
            let d = Weights::default();
            let w = w.get_ref();
            let get = |v: &Option<Spanned<f64>>, def: f64, key: &str| -> Result<f64, SpanError> {
                match v {
                    None => Ok(def),
                    Some(x) => {
                        let value = *x.get_ref();
                        if (0.0..=1.0).contains(&value) {
                            Ok(value)
                        } else {
                            Err(SpanError::at(
                                span_of(x),
                                format!("weights.{key} = {value} is not in [0, 1]"),
                            ))
                        }
                    }
                }
            };
            Weights {
                direction: get(&w.direction, d.direction, "direction")?,
                tool: get(&w.tool, d.tool, "tool")?,
                base: get(&w.base, d.base, "base")?,
                stability: get(&w.stability, d.stability, "stability")?,
            }
        }
    };
    let mut components = Vec::with_capacity(raw.component.len());
    for c in &raw.component {
        let table = c.get_ref();
        let id = positive_id(&table.id, "component id")?;
        let ctx = format!("component {id}");
        let name = match &table.name {
            Some(n) => {
                check_symbol(n.get_ref())
                    .map_err(|why| SpanError::at(span_of(n), format!("{ctx}: name {why}")))?;
                n.get_ref().clone()
            }
            None => format!("part{id}"),
        };
        let kind = match &table.kind {
            None => Kind::FunctionalPart,
            Some(k) => Kind::parse_or_explain(k.get_ref())
                .map_err(|e| SpanError::at(span_of(k), format!("{ctx}: {e}")))?,
        };
        let count = match &table.count {
            None => 1,
            Some(n) => match u32::try_from(*n.get_ref()) {
                Ok(v) if v >= 1 => v,
                _ => {
                    return Err(SpanError::at(
                        span_of(n),
                        format!("{ctx}: count = {} must be a whole number ≥ 1", n.get_ref()),
                    ))
                }
            },
        };
        let direction = Direction::parse_or_explain(table.direction.get_ref())
            .map_err(|e| SpanError::at(span_of(&table.direction), format!("{ctx}: {e}")))?;
        let tool = u32::try_from(*table.tool.get_ref())
            .ok()
            .filter(|&t| t >= 1)
            .ok_or_else(|| {
                SpanError::at(
                    span_of(&table.tool),
                    format!(
                        "{ctx}: tool = {}: tools are numbered from 1",
                        table.tool.get_ref()
                    ),
                )
            })?;
        let mut after = Vec::new();
        for a in table.after.iter().flatten() {
            let v = positive_id(a, &format!("{ctx}: after"))?;
            spans.after.insert((id, v), span_of(a));
            if !after.contains(&v) {
                after.push(v);
            }
        }
        let mut contacts = Vec::new();
        for a in table.contacts.iter().flatten() {
            let v = positive_id(a, &format!("{ctx}: contacts"))?;
            spans.contacts.insert((id, v), span_of(a));
            contacts.push(v);
        }
        let requirement = match &table.requirement {
            None => Requirement::None,
            Some(r) => Requirement::parse_or_explain(r.get_ref())
                .map_err(|e| SpanError::at(span_of(r), format!("{ctx}: {e}")))?,
        };
        if spans.ids.insert(id, span_of(&table.id)).is_some() {
            return Err(SpanError::at(
                span_of(&table.id),
                format!("duplicate component id {id}: each id must be unique"),
            ));
        }
        components.push(Component {
            id,
            name,
            kind,
            count,
            direction,
            tool,
            after,
            contacts,
            thread: table.thread.unwrap_or(false),
            requirement,
        });
    }
    let mut stability = Vec::with_capacity(raw.stability.len());
    for s in &raw.stability {
        let t = s.get_ref();
        let from = positive_id(&t.from, "stability from")?;
        let to = positive_id(&t.to, "stability to")?;
        let kind = Stability::parse_or_explain(t.kind.get_ref()).map_err(|e| {
            SpanError::at(
                span_of(&t.kind),
                format!("stability {from} -> {to}: {e} (leave unstable pairs out)"),
            )
        })?;
        spans
            .stability
            .push([span_of(&t.from), span_of(&t.to), span_of(s)]);
        stability.push(StabilityPair { from, to, kind });
    }
    spans.base = span_of(&raw.base);
    let base = positive_id(&raw.base, "base")?;
    let product = Product {
        name: raw.name.into_inner(),
        base,
        allow_base_predecessors: raw.allow_base_predecessors,
        weights,
        components,
        stability,
    };
    product.validate_with(&spans).map(|()| product.sorted())
}

fn positive_id(v: &Spanned<i64>, what: &str) -> Result<u32, SpanError> {
    match u32::try_from(*v.get_ref()) {
        Ok(id) if id >= 1 => Ok(id),
        _ => Err(SpanError::at(
            span_of(v),
            format!("{what} = {} is not a positive integer id", v.get_ref()),
        )),
    }
}

/// The most components a product may have: the exact solver stops at 128 and the
/// optimizers keep a pair table of n² entries (200 MB at this size).
pub const MAX_COMPONENTS: usize = 5_000;

/// The most pieces one component may stand for (`count`): each is a robot step.
pub const MAX_COUNT: u32 = 1_000;

/// The longest symbol (a component's name) and product name, in bytes.
pub const MAX_NAME_BYTES: usize = 200;
pub const MAX_PRODUCT_NAME_BYTES: usize = 1_000;

/// A CLIPS symbol may not be empty, contain white space or any of `( ) " ; & | ~ <`,
/// nor start with `?` or `$?` (variables) or look like a number. `crlf`, `tab`, `vtab`
/// and `ff` are refused too: `printout` prints them as control characters, so a rule
/// that prints a name would print a line break instead.
fn check_symbol(s: &str) -> Result<(), SymbolError> {
    if s.is_empty() {
        return Err(SymbolError::Empty);
    }
    if s.len() > MAX_NAME_BYTES {
        return Err(SymbolError::TooLong(s.len()));
    }
    if ["crlf", "tab", "vtab", "ff"].contains(&s) {
        return Err(SymbolError::ControlWord(s.to_string()));
    }
    if let Some(c) = s
        .chars()
        .find(|c| c.is_whitespace() || "()\";&|~<".contains(*c) || c.is_control())
    {
        return Err(SymbolError::Character(s.to_string(), c));
    }
    if s.starts_with('?') || s.starts_with("$?") || s.parse::<f64>().is_ok() {
        return Err(SymbolError::NotASymbol(s.to_string()));
    }
    Ok(())
}

/// Why a name cannot be a CLIPS symbol.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SymbolError {
    #[error("is empty; give a symbol such as \"shaft\"")]
    Empty,
    #[error("is {0} bytes long; a symbol has at most {MAX_NAME_BYTES}")]
    TooLong(usize),
    #[error("\"{0}\" is a word CLIPS prints as a control character; choose another")]
    ControlWord(String),
    #[error(
        "\"{0}\" contains {1:?}, which a CLIPS symbol cannot hold; use letters, digits, _ or -"
    )]
    Character(String, char),
    #[error("\"{0}\" would not read back as a CLIPS symbol; start it with a letter")]
    NotASymbol(String),
}

/// Where things were written, for the checks that compare several places.
#[derive(Default)]
struct Spans {
    base: Option<Range<usize>>,
    ids: BTreeMap<u32, Option<Range<usize>>>,
    after: BTreeMap<(u32, u32), Option<Range<usize>>>,
    contacts: BTreeMap<(u32, u32), Option<Range<usize>>>,
    /// Per stability table: the spans of `from`, `to` and the whole table.
    stability: Vec<[Option<Range<usize>>; 3]>,
}

impl Product {
    /// Checks everything validation guarantees (see the module doc).
    ///
    /// # Errors
    /// The first problem found, without a source span (JSON input has none).
    pub fn validate(&self) -> Result<(), SpanError> {
        let mut spans = Spans::default();
        for c in &self.components {
            if let Err(why) = check_symbol(&c.name) {
                return Err(SpanError::at(
                    None,
                    format!("component {}: name {why}", c.id),
                ));
            }
            if c.id == 0 {
                return Err(SpanError::at(None, "component id 0: ids start at 1"));
            }
            if c.tool == 0 {
                return Err(SpanError::at(
                    None,
                    format!("component {}: tool 0: tools are numbered from 1", c.id),
                ));
            }
            if c.count == 0 {
                return Err(SpanError::at(
                    None,
                    format!("component {}: count must be ≥ 1", c.id),
                ));
            }
            if spans.ids.insert(c.id, None).is_some() {
                return Err(SpanError::at(
                    None,
                    format!("duplicate component id {}", c.id),
                ));
            }
        }
        spans.stability = vec![[None, None, None]; self.stability.len()];
        for (k, w) in [
            ("direction", self.weights.direction),
            ("tool", self.weights.tool),
            ("base", self.weights.base),
            ("stability", self.weights.stability),
        ] {
            if !(0.0..=1.0).contains(&w) {
                return Err(SpanError::at(
                    None,
                    format!("weights.{k} = {w} is not in [0, 1]"),
                ));
            }
        }
        self.validate_with(&spans)
    }

    fn validate_with(&self, spans: &Spans) -> Result<(), SpanError> {
        if self.components.is_empty() {
            return Err(SpanError::at(
                None,
                "the product has no components: add at least one [[component]] table",
            ));
        }
        if self.components.len() > MAX_COMPONENTS {
            return Err(SpanError::at(
                None,
                format!(
                    "the product has {} components; asmplan plans at most {MAX_COMPONENTS} \
                     (split it into sub-assemblies)",
                    self.components.len()
                ),
            ));
        }
        if self.name.len() > MAX_PRODUCT_NAME_BYTES {
            return Err(SpanError::at(
                None,
                format!(
                    "name is {} bytes long; a product name has at most {MAX_PRODUCT_NAME_BYTES}",
                    self.name.len()
                ),
            ));
        }
        if let Some(c) = self.components.iter().find(|c| c.count > MAX_COUNT) {
            return Err(SpanError::at(
                spans.ids.get(&c.id).cloned().flatten(),
                format!(
                    "component {}: count = {} is more than {MAX_COUNT} pieces",
                    c.id, c.count
                ),
            ));
        }
        let ids: BTreeMap<u32, &Component> = self.components.iter().map(|c| (c.id, c)).collect();
        let id_span = |id: u32| spans.ids.get(&id).cloned().flatten();
        let Some(base) = ids.get(&self.base) else {
            return Err(SpanError::at(
                spans.base.clone(),
                format!(
                    "base = {} is not a component; known ids: {}",
                    self.base,
                    list(ids.keys())
                ),
            ));
        };
        for c in &self.components {
            for &a in &c.after {
                let span = spans.after.get(&(c.id, a)).cloned().flatten();
                if a == c.id {
                    return Err(SpanError::at(
                        span,
                        format!("component {}: after lists the component itself", c.id),
                    ));
                }
                if !ids.contains_key(&a) {
                    return Err(SpanError::at(
                        span,
                        format!(
                            "component {}: after = [{a}], but there is no component {a}",
                            c.id
                        ),
                    ));
                }
            }
            for &a in &c.contacts {
                if !ids.contains_key(&a) {
                    let span = spans.contacts.get(&(c.id, a)).cloned().flatten();
                    return Err(SpanError::at(
                        span,
                        format!(
                            "component {}: contacts = [{a}], but there is no component {a}",
                            c.id
                        ),
                    ));
                }
            }
        }
        let mut seen_pairs = BTreeMap::new();
        for (k, s) in self.stability.iter().enumerate() {
            let [from_span, to_span, table_span] =
                spans.stability.get(k).cloned().unwrap_or_default();
            for (id, span) in [(s.from, from_span), (s.to, to_span)] {
                if !ids.contains_key(&id) {
                    return Err(SpanError::at(
                        span,
                        format!(
                            "stability {} -> {}: there is no component {id}",
                            s.from, s.to
                        ),
                    ));
                }
            }
            if s.from == s.to {
                return Err(SpanError::at(
                    table_span,
                    format!(
                        "stability {} -> {}: a pair needs two different components",
                        s.from, s.to
                    ),
                ));
            }
            if seen_pairs.insert((s.from, s.to), ()).is_some() {
                return Err(SpanError::at(
                    table_span,
                    format!("stability {} -> {} is listed twice; keep one", s.from, s.to),
                ));
            }
        }
        if let Some(cycle) = find_cycle(&self.components) {
            let first = cycle[0];
            let text: Vec<String> = cycle.iter().map(u32::to_string).collect();
            return Err(SpanError::at(
                id_span(first),
                format!(
                    "precedence cycle {}: no sequence can satisfy it; remove one of these `after` entries",
                    text.join(" -> ")
                ),
            ));
        }
        if !base.after.is_empty() && !self.allow_base_predecessors {
            return Err(SpanError::at(
                spans.base.clone(),
                format!(
                    "base = {}, but component {} must come after {}, so it can never be placed \
                     first (B = 0 in every feasible sequence); name the component that goes \
                     first as the base, or set allow_base_predecessors = true",
                    self.base,
                    self.base,
                    list(base.after.iter())
                ),
            ));
        }
        Ok(())
    }

    fn sorted(mut self) -> Product {
        self.components.sort_by_key(|c| c.id);
        self
    }

    /// Component ids in ascending order.
    pub fn ids(&self) -> Vec<u32> {
        let mut v: Vec<u32> = self.components.iter().map(|c| c.id).collect();
        v.sort_unstable();
        v
    }
}

fn list<'a>(ids: impl Iterator<Item = &'a u32>) -> String {
    let v: Vec<String> = ids.map(u32::to_string).collect();
    v.join(", ")
}

/// Finds a precedence cycle, as the ids along it with the first repeated at the end
/// (`3 -> 5 -> 3` means 3 needs 5 and 5 needs 3). Depth-first search from the lowest id.
pub fn find_cycle(components: &[Component]) -> Option<Vec<u32>> {
    let needs: BTreeMap<u32, &Vec<u32>> = components.iter().map(|c| (c.id, &c.after)).collect();
    #[derive(Clone, Copy, PartialEq)]
    enum Mark {
        New,
        Active,
        Done,
    }
    let mut mark: BTreeMap<u32, Mark> = needs.keys().map(|&k| (k, Mark::New)).collect();
    for &start in needs.keys() {
        if mark[&start] != Mark::New {
            continue;
        }
        // Iterative DFS: stack of (node, next edge index); `path` mirrors the active nodes.
        let mut stack: Vec<(u32, usize)> = vec![(start, 0)];
        mark.insert(start, Mark::Active);
        while let Some(&mut (node, ref mut edge)) = stack.last_mut() {
            let edges = needs.get(&node).map_or(&[][..], |v| v.as_slice());
            if *edge < edges.len() {
                let next = edges[*edge];
                *edge += 1;
                match mark.get(&next).copied() {
                    Some(Mark::New) => {
                        mark.insert(next, Mark::Active);
                        stack.push((next, 0));
                    }
                    Some(Mark::Active) => {
                        let pos = stack.iter().position(|&(n, _)| n == next)?;
                        let mut cycle: Vec<u32> = stack[pos..].iter().map(|&(n, _)| n).collect();
                        cycle.push(next);
                        return Some(cycle);
                    }
                    _ => {}
                }
            } else {
                mark.insert(node, Mark::Done);
                stack.pop();
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn comp(id: u32, after: &[u32]) -> Component {
        Component {
            id,
            name: format!("c{id}"),
            kind: Kind::FunctionalPart,
            count: 1,
            direction: Direction::ZMinus,
            tool: 1,
            after: after.to_vec(),
            contacts: vec![],
            thread: false,
            requirement: Requirement::None,
        }
    }

    const TWO: &str = "name = \"two\"\nbase = 1\n[[component]]\nid = 1\ndirection = \"z-\"\ntool = 1\n[[component]]\nid = 2\ndirection = \"z-\"\ntool = 2\nafter = [1]\n";

    #[test]
    fn a_word_outside_its_vocabulary_names_the_words_and_the_nearest() {
        let e = parse_product_toml(&TWO.replace("tool = 2", "tool = 2\nrequirement = \"manul\""))
            .unwrap_err();
        assert!(
            e.message.contains(
                "requirement = \"manul\" is not one of \"none\", \"manual\", \"hybrid\"; did you mean \"manual\"?"
            ),
            "{}",
            e.message
        );
        let e = parse_product_toml(&TWO.replace("z-\"\ntool = 2", "up\"\ntool = 2")).unwrap_err();
        assert!(!e.message.contains("did you mean"), "{}", e.message);
        // The same words, and the same message, on the JSON path (seq.json, plan.json).
        let e = serde_json::from_str::<Requirement>("\"manul\"").unwrap_err();
        assert!(e.to_string().contains("did you mean \"manual\"?"), "{e}");
        let e = serde_json::from_str::<Direction>("\"z\"").unwrap_err();
        assert!(e.to_string().contains("did you mean \"z+\"?"), "{e}");
        assert_eq!(
            serde_json::to_string(&Kind::Fastener).unwrap(),
            "\"fastener\""
        );
        assert_eq!(
            serde_json::from_str::<Stability>("\"conditional\"").unwrap(),
            Stability::Conditional
        );
        let p = parse_product_toml(&TWO.replace("tool = 2", "tool = 2\nrequirement = \"hybrid\""))
            .unwrap();
        assert_eq!(p.components[1].requirement, Requirement::Hybrid);
    }

    #[test]
    fn tools_are_numbered_from_one() {
        let e = parse_product_toml(&TWO.replace("tool = 2", "tool = 0")).unwrap_err();
        assert!(e.message.contains("numbered from 1"), "{}", e.message);
        let mut p = parse_product_toml(TWO).unwrap();
        p.components[1].tool = 0;
        assert!(p
            .validate()
            .unwrap_err()
            .message
            .contains("numbered from 1"));
    }

    #[test]
    fn a_base_with_predecessors_needs_to_be_allowed() {
        let text = TWO.replace("base = 1", "base = 2");
        let e = parse_product_toml(&text).unwrap_err();
        assert!(e.message.contains("must come after 1"), "{}", e.message);
        let p = parse_product_toml(&format!("allow_base_predecessors = true\n{text}")).unwrap();
        assert!(p.allow_base_predecessors);
        assert!(p.validate().is_ok());
    }

    #[test]
    fn cycle_is_named_along_its_edges() {
        let cs = vec![comp(1, &[]), comp(3, &[1, 5]), comp(5, &[3])];
        assert_eq!(find_cycle(&cs), Some(vec![3, 5, 3]));
        let cs = vec![comp(1, &[2]), comp(2, &[3]), comp(3, &[1])];
        assert_eq!(find_cycle(&cs), Some(vec![1, 2, 3, 1]));
    }

    #[test]
    fn acyclic_precedence_has_no_cycle() {
        let cs = vec![
            comp(1, &[]),
            comp(2, &[1]),
            comp(3, &[1, 2]),
            comp(4, &[2, 3]),
        ];
        assert_eq!(find_cycle(&cs), None);
    }

    #[test]
    fn line_col_counts_from_one() {
        let s = "ab\ncde\nf";
        assert_eq!(line_col(s, 0), (1, 1));
        assert_eq!(line_col(s, 4), (2, 2));
        assert_eq!(line_col(s, 7), (3, 1));
    }

    #[test]
    fn misspelt_key_is_an_error_with_place() {
        let text = "name = \"p\"\nbase = 1\n[[component]]\nid = 1\ndirektion = \"z-\"\ntool = 1\n";
        let e = parse_product_toml(text).unwrap_err();
        assert!(e.message.contains("direktion"), "{}", e.message);
        assert_eq!(line_col(text, e.span.unwrap().start).0, 5);
    }

    #[test]
    fn symbols_are_checked() {
        assert!(check_symbol("shaft").is_ok());
        assert!(check_symbol("bolt-m6_2").is_ok());
        assert_eq!(
            check_symbol("two words"),
            Err(SymbolError::Character("two words".into(), ' '))
        );
        assert_eq!(
            check_symbol("?x"),
            Err(SymbolError::NotASymbol("?x".into()))
        );
        assert_eq!(
            check_symbol("12"),
            Err(SymbolError::NotASymbol("12".into()))
        );
        assert_eq!(check_symbol(""), Err(SymbolError::Empty));
    }
}
