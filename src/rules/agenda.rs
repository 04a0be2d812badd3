//! The agendas (CLIPS 6.30's crstrtgy.c): higher salience first; among equal
//! salience, by the strategy:
//! - depth (the default): the newest activation first;
//! - breadth: the oldest first;
//! - lex: by the recency of the facts matched, most recent first (OPS5's
//!   LEX): their time tags sorted newest first and compared one by one, a
//!   longer list first where one begins the other, then the more complex
//!   rule, then the oldest activation;
//! - mea: as lex, but first by the recency of the fact that the first
//!   pattern matched;
//! - complexity / simplicity: the more / less complex rule first
//!   ([`crate::rules::analysis::Disjunct::complexity`]), then the oldest;
//! - random: by a number the C library's `rand()` gave the activation when
//!   it was made, then the oldest.
//!
//! CLIPS places each new activation by walking its list; asmplan keeps each
//! agenda sorted by a key that gives the same order.

use std::cmp::Reverse;
use std::collections::{BTreeMap, VecDeque};
use std::rc::Rc;

use rustc_hash::FxHashMap;

use super::network::TokRef;

#[derive(Clone, Debug)]
pub struct Activation {
    pub rule: usize,
    pub disjunct: usize,
    pub token: TokRef,
    /// The rule's complexity, for lex, mea, complexity and simplicity.
    pub complexity: u32,
    /// Its `rand()` number, drawn when it was made (CLIPS draws one for
    /// every activation, whatever the strategy).
    pub random: i32,
    /// The recency of what it matched, for lex and mea: filled when the
    /// strategy needs it.
    pub recency: Option<Rc<Recency>>,
}

/// The time tags of the facts an activation matched (0 for a pattern that
/// matched none, as `not`), newest first, and the first pattern's.
#[derive(Clone, Debug, Default, PartialEq, Eq, PartialOrd, Ord)]
pub struct Recency {
    pub first: Option<u64>,
    pub sorted: Vec<u64>,
}

impl Recency {
    /// From the facts of each pattern, first pattern first (None where a
    /// pattern matched no fact). Time tags count from 1, as CLIPS's do.
    pub fn of(basis: &[Option<u64>]) -> Recency {
        let tag = |f: &Option<u64>| f.map_or(0, |id| id + 1);
        let mut sorted: Vec<u64> = basis.iter().map(tag).collect();
        sorted.sort_unstable_by(|a, b| b.cmp(a));
        Recency {
            first: basis.first().copied().flatten().map(|id| id + 1),
            sorted,
        }
    }
}

/// Where an activation sorts within its salience: each variant orders as
/// its strategy does, and holds the activation's creation number.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Order {
    /// Lex: the most recent facts, then the more complex rule, first.
    Lex(Reverse<(Rc<[u64]>, u32)>, u64),
    /// Mea: the most recent first-pattern fact (None last), then as lex.
    Mea(Reverse<(Option<u64>, Rc<[u64]>, u32)>, u64),
    MoreComplex(Reverse<u32>, u64),
    LessComplex(u32, u64),
    Random(i32, u64),
}

impl Order {
    fn created(&self) -> u64 {
        match *self {
            Order::Lex(_, c)
            | Order::Mea(_, c)
            | Order::MoreComplex(_, c)
            | Order::LessComplex(_, c)
            | Order::Random(_, c) => c,
        }
    }
}

/// The activations of one salience on one module's agenda.
#[derive(Debug)]
enum Level {
    /// Depth and breadth: in creation order, oldest at the front, so that
    /// both the newest and the oldest are at an end. Taking one off from
    /// the middle leaves a hole, swept when holes outnumber activations.
    Chrono {
        entries: VecDeque<(u64, Option<Activation>)>,
        live: usize,
    },
    /// The other strategies: by their order.
    Keyed(BTreeMap<Order, Activation>),
}

impl Level {
    fn is_empty(&self) -> bool {
        match self {
            Level::Chrono { live, .. } => *live == 0,
            Level::Keyed(map) => map.is_empty(),
        }
    }
}

/// One module's agenda: its saliences, highest first.
type Queue = BTreeMap<Reverse<i32>, Level>;

/// One agenda per module (CLIPS keeps them apart: a rule fires only while its
/// module has the focus). Creation numbers are global, so a key
/// (salience, creation number) names one activation whatever its module.
#[derive(Debug, Default)]
pub struct Agenda {
    queues: Vec<Queue>,
    created: u64,
    len: usize,
    strategy: Strategy,
    /// The order of each activation, by creation number, under the
    /// strategies that keep their levels keyed.
    orders: FxHashMap<u64, Order>,
}
crate::vocabulary! {
    /// The conflict resolution strategies (CLIPS's `set-strategy`).
    #[derive(Default)]
    pub enum Strategy("strategy") {
        #[default]
        Depth = "depth",
        Breadth = "breadth",
        Lex = "lex",
        Mea = "mea",
        Complexity = "complexity",
        Simplicity = "simplicity",
        Random = "random",
    }
}

impl Strategy {
    /// Whether its order reads the recency of the facts matched.
    pub fn needs_recency(self) -> bool {
        matches!(self, Strategy::Lex | Strategy::Mea)
    }
}

/// An activation's order under a keyed strategy: None under depth and
/// breadth, whose order is the creation order. The recency is there whenever the strategy reads it
/// ([`Agenda::add`], [`Agenda::set_strategy`]); were it not, the activation
/// would sort as one that matched no fact.
fn order_under(strategy: Strategy, created: u64, a: &Activation) -> Option<Order> {
    let recency = || a.recency.clone().unwrap_or_default();
    Some(match strategy {
        Strategy::Depth | Strategy::Breadth => return None,
        Strategy::Lex => {
            let r = recency();
            Order::Lex(
                Reverse((Rc::from(r.sorted.as_slice()), a.complexity)),
                created,
            )
        }
        Strategy::Mea => {
            let r = recency();
            Order::Mea(
                Reverse((r.first, Rc::from(r.sorted.as_slice()), a.complexity)),
                created,
            )
        }
        Strategy::Complexity => Order::MoreComplex(Reverse(a.complexity), created),
        Strategy::Simplicity => Order::LessComplex(a.complexity, created),
        Strategy::Random => Order::Random(a.random, created),
    })
}

impl Agenda {
    pub fn strategy(&self) -> Strategy {
        self.strategy
    }

    fn new_level(&self) -> Level {
        match self.strategy {
            Strategy::Depth | Strategy::Breadth => Level::Chrono {
                entries: VecDeque::new(),
                live: 0,
            },
            _ => Level::Keyed(BTreeMap::new()),
        }
    }

    /// Changes the strategy and reorders every agenda by it, as CLIPS does;
    /// `recency` gives a token's recency when the new strategy reads it.
    pub fn set_strategy(&mut self, strategy: Strategy, recency: &dyn Fn(TokRef) -> Recency) {
        let mut all: Vec<(usize, i32, u64, Activation)> = Vec::with_capacity(self.len);
        for (module, queue) in self.queues.iter_mut().enumerate() {
            for (Reverse(salience), level) in std::mem::take(queue) {
                match level {
                    Level::Chrono { entries, .. } => all.extend(
                        entries
                            .into_iter()
                            .filter_map(|(c, a)| Some((module, salience, c, a?))),
                    ),
                    Level::Keyed(map) => all.extend(
                        map.into_iter()
                            .map(|(o, a)| (module, salience, o.created(), a)),
                    ),
                }
            }
        }
        self.strategy = strategy;
        self.orders.clear();
        self.len = 0;
        // Creation order, so that the chronological levels fill in order.
        all.sort_unstable_by_key(|&(_, _, created, _)| created);
        for (module, salience, created, mut a) in all {
            if strategy.needs_recency() && a.recency.is_none() {
                a.recency = Some(Rc::new(recency(a.token)));
            }
            self.insert(module, salience, created, a);
        }
    }

    /// Queue an activation on its module's agenda; returns its key. Its
    /// recency must be there when the strategy reads it.
    pub fn add(&mut self, module: usize, salience: i32, activation: Activation) -> (i32, u64) {
        self.created += 1;
        self.insert(module, salience, self.created, activation);
        (salience, self.created)
    }

    /// Queue an activation made `created`th; under depth and breadth, after
    /// every one made before it.
    fn insert(&mut self, module: usize, salience: i32, created: u64, activation: Activation) {
        if self.queues.len() <= module {
            self.queues.resize_with(module + 1, Queue::new);
        }
        let order = order_under(self.strategy, created, &activation);
        let fresh = self.new_level();
        let level = self.queues[module]
            .entry(Reverse(salience))
            .or_insert(fresh);
        match (level, order) {
            (Level::Chrono { entries, live }, _) => {
                entries.push_back((created, Some(activation)));
                *live += 1;
            }
            (Level::Keyed(map), order) => {
                // A keyed level exists only under a keyed strategy, so the
                // order is there; the creation order stands in otherwise.
                let order = order.unwrap_or(Order::Random(0, created));
                self.orders.insert(created, order.clone());
                map.insert(order, activation);
            }
        }
        self.len += 1;
    }

    /// Take an activation off whichever agenda holds it (there are few modules).
    pub fn remove(&mut self, (salience, created): (i32, u64)) -> Option<Activation> {
        for queue in &mut self.queues {
            let Some(level) = queue.get_mut(&Reverse(salience)) else {
                continue;
            };
            let found = match level {
                Level::Chrono { entries, live } => {
                    let Ok(at) = entries.binary_search_by_key(&created, |e| e.0) else {
                        continue;
                    };
                    let found = entries[at].1.take();
                    if found.is_some() {
                        *live -= 1;
                        if entries.len() > 2 * *live + 32 {
                            entries.retain(|e| e.1.is_some());
                        }
                    }
                    found
                }
                Level::Keyed(map) => {
                    let Some(order) = self.orders.get(&created) else {
                        continue;
                    };
                    map.remove(order)
                }
            };
            if let Some(a) = found {
                if level.is_empty() {
                    queue.remove(&Reverse(salience));
                }
                self.orders.remove(&created);
                self.len -= 1;
                return Some(a);
            }
        }
        None
    }

    /// The next activation of a module to fire, taken off its agenda.
    pub fn pop(&mut self, module: usize) -> Option<((i32, u64), Activation)> {
        let newest = self.strategy == Strategy::Depth;
        let queue = self.queues.get_mut(module)?;
        let mut top = queue.first_entry()?;
        let Reverse(salience) = *top.key();
        let (created, a) = match top.get_mut() {
            Level::Chrono { entries, live } => loop {
                let next = if newest {
                    entries.pop_back()
                } else {
                    entries.pop_front()
                };
                // A level holds at least one activation.
                match next? {
                    (c, Some(a)) => {
                        *live -= 1;
                        break (c, a);
                    }
                    (_, None) => continue,
                }
            },
            Level::Keyed(map) => {
                let (o, a) = map.pop_first()?;
                (o.created(), a)
            }
        };
        if top.get().is_empty() {
            top.remove();
        }
        self.orders.remove(&created);
        self.len -= 1;
        Some(((salience, created), a))
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// A module's activations, next first.
    pub fn of<'a>(&'a self, module: usize) -> impl Iterator<Item = ((i32, u64), &'a Activation)> {
        let newest = self.strategy == Strategy::Depth;
        self.queues.get(module).into_iter().flatten().flat_map(
            move |(&Reverse(s), level)| -> Box<dyn Iterator<Item = _> + 'a> {
                match level {
                    Level::Chrono { entries, .. } => {
                        let live = move |(c, a): &'a (u64, Option<Activation>)| {
                            Some(((s, *c), a.as_ref()?))
                        };
                        if newest {
                            Box::new(entries.iter().rev().filter_map(live))
                        } else {
                            Box::new(entries.iter().filter_map(live))
                        }
                    }
                    Level::Keyed(map) => {
                        Box::new(map.iter().map(move |(o, a)| ((s, o.created()), a)))
                    }
                }
            },
        )
    }

    /// Every activation, module by module.
    pub fn iter(&self) -> impl Iterator<Item = ((i32, u64), &Activation)> {
        (0..self.queues.len()).flat_map(move |m| self.of(m))
    }

    pub fn clear(&mut self) {
        self.queues.iter_mut().for_each(BTreeMap::clear);
        self.orders.clear();
        self.len = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rules::network::ROOT;

    #[test]
    fn salience_then_newest_first() {
        let mut agenda = Agenda::default();
        let act = |rule| Activation {
            rule,
            disjunct: 0,
            token: ROOT,
            complexity: 0,
            random: 0,
            recency: None,
        };
        agenda.add(0, 0, act(1));
        agenda.add(0, 10, act(2));
        agenda.add(1, 5, act(4));
        agenda.add(0, 0, act(3));
        let order: Vec<usize> = std::iter::from_fn(|| agenda.pop(0).map(|(_, a)| a.rule)).collect();
        assert_eq!(order, vec![2, 3, 1]);
        assert_eq!(agenda.len(), 1, "the other module's activation stays");
        assert!(agenda.remove((5, 3)).is_some());
        assert!(agenda.is_empty());
    }

    #[test]
    fn breadth_takes_the_oldest_first_and_reorders_what_is_queued() {
        let mut agenda = Agenda::default();
        let act = |rule| Activation {
            rule,
            disjunct: 0,
            token: ROOT,
            complexity: 0,
            random: 0,
            recency: None,
        };
        for rule in 1..=3 {
            agenda.add(0, 0, act(rule));
        }
        agenda.add(0, 10, act(4));
        agenda.set_strategy(Strategy::Breadth, &|_| unreachable!());
        let (key, first) = agenda.pop(0).unwrap();
        assert_eq!(
            (key, first.rule),
            ((10, 4), 4),
            "salience still comes first"
        );
        assert!(
            agenda.remove((0, 2)).is_some(),
            "keys keep naming activations"
        );
        agenda.add(0, 0, act(5));
        let order: Vec<usize> = agenda.of(0).map(|(_, a)| a.rule).collect();
        assert_eq!(order, vec![1, 3, 5]);
        agenda.set_strategy(Strategy::Depth, &|_| unreachable!());
        let order: Vec<usize> = agenda.of(0).map(|(_, a)| a.rule).collect();
        assert_eq!(order, vec![5, 3, 1]);
    }

    /// Lex and mea on hand-made recencies, as crstrtgy.c compares them.
    #[test]
    fn lex_and_mea_order_by_the_recency_of_the_facts() {
        let mut agenda = Agenda::default();
        let act = |rule, basis: &[Option<u64>], complexity| Activation {
            rule,
            disjunct: 0,
            token: ROOT,
            complexity,
            random: 0,
            recency: Some(Rc::new(Recency::of(basis))),
        };
        agenda.set_strategy(Strategy::Lex, &|_| unreachable!());
        agenda.add(0, 0, act(1, &[Some(5), Some(2)], 3));
        agenda.add(0, 0, act(2, &[Some(2), Some(5), None], 3));
        agenda.add(0, 0, act(3, &[Some(9)], 1));
        agenda.add(0, 0, act(4, &[Some(5), Some(2)], 4));
        agenda.add(0, 0, act(5, &[Some(5), Some(2)], 3));
        agenda.add(0, 0, act(6, &[Some(2), Some(7)], 3));
        let order: Vec<usize> = agenda.of(0).map(|(_, a)| a.rule).collect();
        // 9 first; then [7 2] before [5 2 0] before [5 2]; among equal
        // facts the more complex rule, then the older activation.
        assert_eq!(order, vec![3, 6, 2, 4, 1, 5]);
        agenda.set_strategy(Strategy::Mea, &|_| unreachable!());
        let order: Vec<usize> = agenda.of(0).map(|(_, a)| a.rule).collect();
        // The first pattern's fact first (9, then 5, then 2), then as lex.
        assert_eq!(order, vec![3, 4, 1, 5, 6, 2]);
        assert!(
            agenda.remove((0, 4)).is_some(),
            "keys still name activations"
        );
        assert_eq!(agenda.len(), 5);
    }

    /// Holes left by removals, and the sweep of them, keep the order of a
    /// plain sorted list under depth and breadth (a naive model here).
    #[test]
    fn removals_in_the_middle_keep_the_order_of_a_sorted_list() {
        for strategy in [Strategy::Depth, Strategy::Breadth] {
            let mut agenda = Agenda::default();
            agenda.set_strategy(strategy, &|_| unreachable!());
            // (salience, creation number, rule) of what is queued.
            let mut model: Vec<(i32, u64, usize)> = Vec::new();
            let mut state = 12345_u64;
            let mut next = |n: u64| {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (state >> 33) % n
            };
            for step in 0..5000 {
                let roll = next(10);
                if roll < 6 || model.is_empty() {
                    let salience = next(3) as i32 - 1;
                    let act = Activation {
                        rule: step,
                        disjunct: 0,
                        token: ROOT,
                        complexity: 0,
                        random: 0,
                        recency: None,
                    };
                    let (s, created) = agenda.add(0, salience, act);
                    model.push((s, created, step));
                } else if roll < 9 {
                    let (s, created, rule) = model.swap_remove(next(model.len() as u64) as usize);
                    assert_eq!(agenda.remove((s, created)).map(|a| a.rule), Some(rule));
                    assert!(agenda.remove((s, created)).is_none(), "removed once");
                } else {
                    // Higher salience first; then newest (depth) or oldest.
                    let newest = strategy == Strategy::Depth;
                    model.sort_by_key(|&(s, c, _)| {
                        (Reverse(s), if newest { u64::MAX - c } else { c })
                    });
                    let expected: Vec<usize> = model.iter().map(|m| m.2).collect();
                    let listed: Vec<usize> = agenda.of(0).map(|(_, a)| a.rule).collect();
                    assert_eq!(listed, expected);
                    let (key, a) = agenda.pop(0).expect("not empty");
                    let (s, c, rule) = model.remove(0);
                    assert_eq!((key, a.rule), ((s, c), rule));
                }
                assert_eq!(agenda.len(), model.len());
            }
        }
    }
}
