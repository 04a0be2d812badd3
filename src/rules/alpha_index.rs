//! Which alpha nodes a new fact visits, and in what order.
//!
//! **Order.** CLIPS 6.30 keeps a template's patterns as a tree of tests
//! (its pattern network): one node per tested field, in slot order, shared
//! by patterns that begin with the same tests; a node's alternatives are
//! tried newest first, and a pattern that ends at a node gets the fact
//! before the longer patterns below it do. A fields without a test has no
//! node, and a pattern with no test at all is one test-less node. Nodes are
//! kept here as a flat list, so that order is computed from each node's
//! path of tests ([`network_path`]) and used as the visiting order.
//!
//! **Index.** Most nodes of a large rule base test one element against a
//! constant (`(data (value 7))`), and a fact carries one value there. So each
//! template's nodes are indexed by the constant of the element most of them
//! test: a fact visits the nodes of its own value there and those without
//! such a constant, and never looks at the rest, as CLIPS 6.30 hashes its
//! pattern network's constant tests. The nodes it visits still run all their
//! tests; the index only skips nodes that would have failed.

use std::hash::{Hash, Hasher};

use rustc_hash::{FxHashMap, FxHasher};

use super::analysis::{without_positions, AlphaPart, AlphaSpec, Test};
use super::value::Value;

/// An element with a fixed place in every fact of a template: a single
/// slot, or the k-th value of a multislot (or of an ordered fact) when
/// nothing before it in the pattern may take several values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Place {
    Slot(usize),
    Elem(usize, usize),
}

impl Place {
    /// The value at this place in a fact's fields, if the fact has one.
    pub fn of(self, fields: &[Value]) -> Option<&Value> {
        match self {
            Place::Slot(s) => fields.get(s),
            Place::Elem(s, k) => match fields.get(s)? {
                Value::Multi(items) => items.get(k),
                v => (k == 0).then_some(v),
            },
        }
    }
}

/// The constants a node's pattern requires, each at a fixed place, that may
/// be checked before the node's other tests without changing what they do:
/// only tests without function calls come before them in the pattern, so
/// skipping the node skips no call that matching it would have made.
pub fn required_constants(spec: &AlphaSpec) -> Vec<(Place, Value)> {
    let mut out = Vec::new();
    for part in &spec.parts {
        match part {
            AlphaPart::Single(slot, test) => {
                if let Some(t) = test {
                    if let Some(v) = required_literal(t) {
                        out.push((Place::Slot(*slot), v.clone()));
                    }
                    if !calls_nothing(t) {
                        return out;
                    }
                }
            }
            AlphaPart::Multi(slot, elems) => {
                for (k, (multi, test, _)) in elems.iter().enumerate() {
                    if *multi {
                        return out;
                    }
                    if let Some(t) = test {
                        if let Some(v) = required_literal(t) {
                            out.push((Place::Elem(*slot, k), v.clone()));
                        }
                        if !calls_nothing(t) {
                            return out;
                        }
                    }
                }
                // Past a multislot, the next pattern elements may sit
                // anywhere, and the slot's length test comes first.
                return out;
            }
        }
    }
    out
}

/// A constant the test cannot pass without: the test itself, or a conjunct
/// that no call precedes.
fn required_literal(t: &Test) -> Option<&Value> {
    match t {
        Test::Literal(v) => Some(v),
        Test::And(ts) => {
            for t in ts {
                if let Test::Literal(v) = t {
                    return Some(v);
                }
                if !calls_nothing(t) {
                    return None;
                }
            }
            None
        }
        _ => None,
    }
}

fn calls_nothing(t: &Test) -> bool {
    match t {
        Test::Literal(_) | Test::Var(_) => true,
        Test::Predicate(_) | Test::ReturnValue(_) => false,
        Test::Not(t) => calls_nothing(t),
        Test::And(ts) | Test::Or(ts) => ts.iter().all(calls_nothing),
    }
}

/// A node's tests as CLIPS's pattern network lays them out, one step per
/// tested single slot in slot order, and one per element of a multislot
/// (tested or not: each element takes a place), with the shape of the whole
/// multislot pattern, which decides where each may sit; a multislot that is
/// one untested `$?` takes none;
/// `["-"]` for a pattern without tests. Nodes share the steps of a common
/// beginning. The last step also names the elements the node's memory is
/// hashed on (after [`HASH_MARK`]): CLIPS ends two patterns at one node
/// only when they are hashed alike, so two nodes that differ only there are
/// two alternatives of their last test, in creation order among the others
/// (probe `groups`).
pub fn network_path(spec: &AlphaSpec) -> Vec<String> {
    let owns = |elem: usize| -> Vec<&Test> {
        spec.own
            .iter()
            .filter(|(i, _)| *i == elem)
            .map(|(_, t)| t)
            .collect()
    };
    let mut steps = Vec::new();
    let mut elem = 0;
    for part in &spec.parts {
        match part {
            AlphaPart::Single(slot, test) => {
                let own = owns(elem);
                if test.is_some() || !own.is_empty() {
                    steps.push(without_positions(&format!("{slot}:{test:?}:{own:?}")));
                }
                elem += 1;
            }
            AlphaPart::Multi(slot, elems) => {
                let shape: String = elems.iter().map(|e| if e.0 { '$' } else { '?' }).collect();
                let bare = shape == "$" && elems[0].1.is_none() && owns(elem).is_empty();
                if !bare {
                    for (k, (_, test, _)) in elems.iter().enumerate() {
                        let own = owns(elem + k);
                        steps.push(without_positions(&format!(
                            "{slot}[{shape}]{k}:{test:?}:{own:?}"
                        )));
                    }
                }
                elem += elems.len();
            }
        }
    }
    if steps.is_empty() {
        steps.push("-".to_string());
    }
    if let Some(last) = steps.last_mut() {
        last.push_str(&format!("{HASH_MARK}{:?}", spec.right_hash));
    }
    steps
}

/// Separates the last step's test from the elements the node is hashed on.
const HASH_MARK: char = '\u{1}';

/// The order a fact visits these nodes in ([`network_path`] gives each
/// node's steps): the tree of their steps walked depth first, a node's
/// own pattern before the longer ones below it, newest alternative first.
fn visiting_order<'p>(alphas: &[usize], path: &dyn Fn(usize) -> &'p [String]) -> Vec<usize> {
    #[derive(Default)]
    struct Node {
        /// (test, the hashing of the patterns that end there, if any, node).
        children: Vec<(String, Option<String>, usize)>,
        ends: Vec<usize>,
    }
    let mut tree = vec![Node::default()];
    for &a in alphas {
        let steps = path(a);
        let mut at = 0;
        for (i, step) in steps.iter().enumerate() {
            let (test, hash) = match step.split_once(HASH_MARK) {
                Some((t, h)) => (t, Some(h)),
                None => (step.as_str(), None),
            };
            let last = i + 1 == steps.len();
            let found = tree[at]
                .children
                .iter_mut()
                .find(|(s, h, _)| s == test && (!last || h.is_none() || h.as_deref() == hash));
            at = match found {
                Some((_, h, child)) => {
                    if last && h.is_none() {
                        *h = hash.map(str::to_string);
                    }
                    *child
                }
                None => {
                    tree.push(Node::default());
                    let child = tree.len() - 1;
                    let h = if last { hash.map(str::to_string) } else { None };
                    tree[at].children.push((test.to_string(), h, child));
                    child
                }
            };
        }
        tree[at].ends.push(a);
    }
    // Depth first without recursion (paths are as long as patterns).
    let mut order = Vec::with_capacity(alphas.len());
    let mut stack = vec![0];
    while let Some(at) = stack.pop() {
        order.extend(tree[at].ends.iter().rev());
        // Pushed oldest first, so the newest is walked first.
        stack.extend(tree[at].children.iter().map(|&(_, _, child)| child));
    }
    order
}

fn key(v: &Value) -> u64 {
    let mut h = FxHasher::default();
    v.hash(&mut h);
    h.finish()
}

/// What the order and the index need of a node, fixed when it is made.
#[derive(Debug)]
pub struct NodeKeys {
    /// The constants it requires ([`required_constants`]).
    pub constants: Vec<(Place, Value)>,
    /// Its steps in the pattern network ([`network_path`]).
    pub path: Vec<String>,
}

impl NodeKeys {
    pub fn of(spec: &AlphaSpec) -> NodeKeys {
        NodeKeys {
            constants: required_constants(spec),
            path: network_path(spec),
        }
    }
}

/// One template's alpha nodes, their visiting order and their index.
#[derive(Debug, Default)]
pub struct TemplateAlphas {
    /// Every node, in creation order.
    pub all: Vec<usize>,
    /// Every node, in the order a fact visits them.
    order: Vec<usize>,
    /// The place most nodes test, and the nodes by the hash of their
    /// constant there (a collision only adds nodes to visit), as positions
    /// in `order`, ascending; None when no place is tested by two nodes.
    index: Option<(Place, FxHashMap<u64, Vec<usize>>)>,
    /// The nodes without a constant at the indexed place, likewise.
    rest: Vec<usize>,
    stale: bool,
}

impl TemplateAlphas {
    pub fn push(&mut self, alpha: usize) {
        self.all.push(alpha);
        self.stale = true;
    }

    /// Rebuilds the order and the index after nodes were added.
    fn rebuild<'k>(&mut self, keys: &dyn Fn(usize) -> &'k NodeKeys) {
        self.stale = false;
        self.order = visiting_order(&self.all, &|a| keys(a).path.as_slice());
        let mut counts: FxHashMap<Place, usize> = FxHashMap::default();
        for &a in &self.all {
            for (place, _) in &keys(a).constants {
                *counts.entry(*place).or_default() += 1;
            }
        }
        let best = counts
            .into_iter()
            .filter(|&(_, n)| n >= 2)
            .max_by_key(|&(place, n)| (n, std::cmp::Reverse(place)));
        self.rest.clear();
        self.index = best.map(|(place, _)| {
            let mut by_value: FxHashMap<u64, Vec<usize>> = FxHashMap::default();
            for (rank, &a) in self.order.iter().enumerate() {
                match keys(a).constants.iter().find(|(p, _)| *p == place) {
                    Some((_, v)) => by_value.entry(key(v)).or_default().push(rank),
                    None => self.rest.push(rank),
                }
            }
            (place, by_value)
        });
    }

    /// The nodes a fact with these fields visits, in order.
    pub fn visited<'k>(
        &mut self,
        fields: &[Value],
        keys: &dyn Fn(usize) -> &'k NodeKeys,
    ) -> Vec<usize> {
        if self.stale {
            self.rebuild(keys);
        }
        let Some((place, by_value)) = &self.index else {
            return self.order.clone();
        };
        let same = place
            .of(fields)
            .and_then(|v| by_value.get(&key(v)))
            .map_or(&[][..], Vec::as_slice);
        // Both lists are ascending positions in the order: merge them.
        let mut out = Vec::with_capacity(same.len() + self.rest.len());
        let (mut i, mut j) = (0, 0);
        while i < same.len() || j < self.rest.len() {
            if j == self.rest.len() || (i < same.len() && same[i] < self.rest[j]) {
                out.push(self.order[same[i]]);
                i += 1;
            } else {
                out.push(self.order[self.rest[j]]);
                j += 1;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(parts: Vec<AlphaPart>) -> AlphaSpec {
        AlphaSpec {
            template: 0,
            parts,
            right_hash: Vec::new(),
            own_tests: String::new(),
            own: Vec::new(),
        }
    }

    fn lit(i: i64) -> Option<Test> {
        Some(Test::Literal(Value::Int(i)))
    }

    #[test]
    fn constants_after_a_call_or_a_multifield_are_not_required_up_front() {
        let call = Some(Test::Predicate(crate::rules::ast::Expr::Const(Value::Int(
            1,
        ))));
        let s = spec(vec![
            AlphaPart::Single(0, lit(1)),
            AlphaPart::Single(1, call),
            AlphaPart::Single(2, lit(3)),
        ]);
        assert_eq!(
            required_constants(&s),
            vec![(Place::Slot(0), Value::Int(1))]
        );
        let s = spec(vec![AlphaPart::Multi(
            0,
            vec![
                (false, lit(5), false),
                (true, None, false),
                (false, lit(6), false),
            ],
        )]);
        assert_eq!(
            required_constants(&s),
            vec![(Place::Elem(0, 0), Value::Int(5))]
        );
        let not = Some(Test::Not(Box::new(Test::Literal(Value::Int(2)))));
        assert!(required_constants(&spec(vec![AlphaPart::Single(0, not)])).is_empty());
    }

    /// The order CLIPS 6.30 gave activations for one fact matching seven
    /// patterns (tests/rules/probes/constants.clp has them): newest
    /// alternative first, a pattern before the longer ones below it.
    #[test]
    fn nodes_are_visited_in_the_pattern_networks_order() {
        let paths: Vec<Vec<&str>> = vec![
            vec!["value=5"],
            vec!["-"],
            vec!["index=1"],
            vec!["tags[?$]0=1"],
            vec!["tags[??]0=1"],
            vec!["tags[?$]0:pred"],
            vec!["value=5", "tags[$?]1=2"],
        ];
        let paths: Vec<Vec<String>> = paths
            .iter()
            .map(|p| p.iter().map(|s| s.to_string()).collect())
            .collect();
        let all: Vec<usize> = (0..paths.len()).collect();
        assert_eq!(
            visiting_order(&all, &|a| paths[a].as_slice()),
            vec![5, 4, 3, 2, 1, 0, 6]
        );
    }

    /// The index visits exactly the nodes whose constants the fact carries
    /// (and those without one), in the visiting order, as a scan would.
    #[test]
    fn the_index_visits_what_a_scan_would_not_reject() {
        let mut keys: Vec<NodeKeys> = Vec::new();
        let mut t = TemplateAlphas::default();
        for a in 0..40usize {
            let constants = match a % 4 {
                0 => vec![(Place::Slot(1), Value::Int((a % 7) as i64))],
                1 => vec![],
                2 => vec![(Place::Slot(0), Value::Int(1))],
                _ => vec![
                    (Place::Slot(0), Value::Int(2)),
                    (Place::Slot(1), Value::Int((a % 5) as i64)),
                ],
            };
            // Every third node below the one before it in the network.
            let path = if a % 3 == 2 {
                vec![format!("{}", a - 1), format!("{a}")]
            } else {
                vec![format!("{a}")]
            };
            keys.push(NodeKeys { constants, path });
            t.push(a);
        }
        let lookup = |a: usize| &keys[a];
        let all: Vec<usize> = (0..40).collect();
        let order = visiting_order(&all, &|a| keys[a].path.as_slice());
        let passes = |a: usize, fields: &[Value]| {
            keys[a]
                .constants
                .iter()
                .all(|(p, v)| p.of(fields) == Some(v))
        };
        for x in 0..3 {
            for y in 0..8 {
                let fields = [Value::Int(x), Value::Int(y)];
                let scan: Vec<usize> = order
                    .iter()
                    .copied()
                    .filter(|&a| passes(a, &fields))
                    .collect();
                let visited = t.visited(&fields, &lookup);
                let kept: Vec<usize> = visited
                    .iter()
                    .copied()
                    .filter(|&a| passes(a, &fields))
                    .collect();
                assert_eq!(kept, scan, "fact {fields:?}");
                assert!(visited.len() < 40, "the index skips nodes");
            }
        }
    }
}
