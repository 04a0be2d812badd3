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
use std::collections::BTreeMap;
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
    Newest(Reverse<u64>),
    Oldest(u64),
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
            Order::Newest(Reverse(c)) => c,
            Order::Oldest(c)
            | Order::Lex(_, c)
            | Order::Mea(_, c)
            | Order::MoreComplex(_, c)
            | Order::LessComplex(_, c)
            | Order::Random(_, c) => c,
        }
    }
}

/// One module's agenda: activations by (salience, order), next first.
type Queue = BTreeMap<(Reverse<i32>, Order), Activation>;

/// One agenda per module (CLIPS keeps them apart: a rule fires only while its
/// module has the focus). Creation numbers are global, so a key
/// (salience, creation number) names one activation whatever its module.
#[derive(Debug, Default)]
pub struct Agenda {
    queues: Vec<Queue>,
    created: u64,
    strategy: Strategy,
    /// The order of each activation, by creation number, under the
    /// strategies whose order the key alone does not give.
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

/// An activation's order under a strategy. The recency is there whenever
/// the strategy reads it ([`Agenda::add`], [`Agenda::set_strategy`]); were it
/// not, the activation would sort as one that matched no fact.
fn order_under(strategy: Strategy, created: u64, a: &Activation) -> Order {
    let recency = || a.recency.clone().unwrap_or_default();
    match strategy {
        Strategy::Depth => Order::Newest(Reverse(created)),
        Strategy::Breadth => Order::Oldest(created),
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
    }
}

impl Agenda {
    pub fn strategy(&self) -> Strategy {
        self.strategy
    }

    /// The queue key of an activation created `created`th, as it is now.
    fn queue_key(&self, salience: i32, created: u64) -> Option<(Reverse<i32>, Order)> {
        let order = match self.strategy {
            Strategy::Depth => Order::Newest(Reverse(created)),
            Strategy::Breadth => Order::Oldest(created),
            _ => self.orders.get(&created)?.clone(),
        };
        Some((Reverse(salience), order))
    }

    /// Changes the strategy and reorders every agenda by it, as CLIPS does;
    /// `recency` gives a token's recency when the new strategy reads it.
    pub fn set_strategy(&mut self, strategy: Strategy, recency: &dyn Fn(TokRef) -> Recency) {
        self.strategy = strategy;
        self.orders.clear();
        for queue in &mut self.queues {
            let items: Vec<((Reverse<i32>, Order), Activation)> =
                std::mem::take(queue).into_iter().collect();
            for ((s, order), mut a) in items {
                if strategy.needs_recency() && a.recency.is_none() {
                    a.recency = Some(Rc::new(recency(a.token)));
                }
                let created = order.created();
                let order = order_under(strategy, created, &a);
                if !matches!(strategy, Strategy::Depth | Strategy::Breadth) {
                    self.orders.insert(created, order.clone());
                }
                queue.insert((s, order), a);
            }
        }
    }

    /// Queue an activation on its module's agenda; returns its key. Its
    /// recency must be there when the strategy reads it.
    pub fn add(&mut self, module: usize, salience: i32, activation: Activation) -> (i32, u64) {
        self.created += 1;
        if self.queues.len() <= module {
            self.queues.resize_with(module + 1, Queue::new);
        }
        let order = order_under(self.strategy, self.created, &activation);
        if !matches!(self.strategy, Strategy::Depth | Strategy::Breadth) {
            self.orders.insert(self.created, order.clone());
        }
        self.queues[module].insert((Reverse(salience), order), activation);
        (salience, self.created)
    }

    /// Take an activation off whichever agenda holds it (there are few modules).
    pub fn remove(&mut self, key: (i32, u64)) -> Option<Activation> {
        let k = self.queue_key(key.0, key.1)?;
        let found = self.queues.iter_mut().find_map(|q| q.remove(&k));
        if found.is_some() {
            self.orders.remove(&key.1);
        }
        found
    }

    /// The next activation of a module to fire, taken off its agenda.
    pub fn pop(&mut self, module: usize) -> Option<((i32, u64), Activation)> {
        let ((Reverse(s), o), a) = self.queues.get_mut(module)?.pop_first()?;
        let created = o.created();
        self.orders.remove(&created);
        Some(((s, created), a))
    }

    pub fn len(&self) -> usize {
        self.queues.iter().map(BTreeMap::len).sum()
    }

    pub fn is_empty(&self) -> bool {
        self.queues.iter().all(BTreeMap::is_empty)
    }

    /// A module's activations, next first.
    pub fn of(&self, module: usize) -> impl Iterator<Item = ((i32, u64), &Activation)> {
        self.queues
            .get(module)
            .into_iter()
            .flatten()
            .map(|((Reverse(s), o), a)| ((*s, o.created()), a))
    }

    /// Every activation, module by module.
    pub fn iter(&self) -> impl Iterator<Item = ((i32, u64), &Activation)> {
        (0..self.queues.len()).flat_map(move |m| self.of(m))
    }

    pub fn clear(&mut self) {
        self.queues.iter_mut().for_each(BTreeMap::clear);
        self.orders.clear();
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
}
