//! The agendas (CLIPS 6.30's strategy.c): higher salience first; among equal
//! salience, by the strategy, the most recently created activation first (depth,
//! the default) or the oldest first (breadth).

use std::cmp::Reverse;
use std::collections::BTreeMap;

use super::network::TokRef;

#[derive(Clone, Copy, Debug)]
pub struct Activation {
    pub rule: usize,
    pub disjunct: usize,
    pub token: TokRef,
}

/// One module's agenda: activations by (salience, creation), next first.
type Queue = BTreeMap<(Reverse<i32>, Reverse<u64>), Activation>;

/// One agenda per module (CLIPS keeps them apart: a rule fires only while its
/// module has the focus), each keyed by (salience, creation number); the first
/// key of a module's agenda is next. Creation numbers are global, so a key
/// names one activation whatever its module.
#[derive(Debug, Default)]
pub struct Agenda {
    queues: Vec<Queue>,
    created: u64,
    strategy: Strategy,
}

crate::vocabulary! {
    /// The conflict resolution strategies asmplan has (CLIPS's `set-strategy`).
    #[derive(Default)]
    pub enum Strategy("strategy") {
        #[default]
        Depth = "depth",
        Breadth = "breadth",
    }
}

/// Where an activation created `created`th sorts within one salience under
/// `strategy`: first for the newest under depth, for the oldest under breadth.
fn order_under(strategy: Strategy, created: u64) -> Reverse<u64> {
    match strategy {
        Strategy::Depth => Reverse(created),
        Strategy::Breadth => Reverse(u64::MAX - created),
    }
}

/// The strategies CLIPS has and asmplan has not yet.
pub const OTHER_STRATEGIES: &[&str] = &["lex", "mea", "complexity", "simplicity", "random"];

impl Agenda {
    /// The queue's order for an activation created `created`th ([`order_under`]).
    fn order(&self, created: u64) -> Reverse<u64> {
        order_under(self.strategy, created)
    }

    /// The creation number back from a queue's order.
    fn created(&self, order: Reverse<u64>) -> u64 {
        match self.strategy {
            Strategy::Depth => order.0,
            Strategy::Breadth => u64::MAX - order.0,
        }
    }

    pub fn strategy(&self) -> Strategy {
        self.strategy
    }

    /// Changes the strategy and reorders every agenda by it, as CLIPS does.
    pub fn set_strategy(&mut self, strategy: Strategy) {
        let old: Vec<Vec<((i32, u64), Activation)>> = self
            .queues
            .iter()
            .map(|q| {
                q.iter()
                    .map(|(&(Reverse(s), o), a)| ((s, self.created(o)), *a))
                    .collect()
            })
            .collect();
        self.strategy = strategy;
        for (queue, items) in self.queues.iter_mut().zip(old) {
            queue.clear();
            for ((s, c), a) in items {
                queue.insert((Reverse(s), order_under(strategy, c)), a);
            }
        }
    }

    /// Queue an activation on its module's agenda; returns its key.
    pub fn add(&mut self, module: usize, salience: i32, activation: Activation) -> (i32, u64) {
        self.created += 1;
        if self.queues.len() <= module {
            self.queues.resize_with(module + 1, Queue::new);
        }
        let order = self.order(self.created);
        self.queues[module].insert((Reverse(salience), order), activation);
        (salience, self.created)
    }

    /// Take an activation off whichever agenda holds it (there are few modules).
    pub fn remove(&mut self, key: (i32, u64)) -> Option<Activation> {
        let k = (Reverse(key.0), self.order(key.1));
        self.queues.iter_mut().find_map(|q| q.remove(&k))
    }

    /// The next activation of a module to fire, taken off its agenda.
    pub fn pop(&mut self, module: usize) -> Option<((i32, u64), Activation)> {
        let ((Reverse(s), o), a) = self.queues.get_mut(module)?.pop_first()?;
        Some(((s, self.created(o)), a))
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
            .map(|(&(Reverse(s), o), a)| ((s, self.created(o)), a))
    }

    /// Every activation, module by module.
    pub fn iter(&self) -> impl Iterator<Item = ((i32, u64), &Activation)> {
        (0..self.queues.len()).flat_map(move |m| self.of(m))
    }

    pub fn clear(&mut self) {
        self.queues.iter_mut().for_each(BTreeMap::clear);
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
        };
        for rule in 1..=3 {
            agenda.add(0, 0, act(rule));
        }
        agenda.add(0, 10, act(4));
        agenda.set_strategy(Strategy::Breadth);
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
        agenda.set_strategy(Strategy::Depth);
        let order: Vec<usize> = agenda.of(0).map(|(_, a)| a.rule).collect();
        assert_eq!(order, vec![5, 3, 1]);
    }
}
