//! The agendas under CLIPS 6.30's default depth strategy (strategy.c):
//! higher salience first; among equal salience the most recently created
//! activation first, by creation order alone.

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
}

impl Agenda {
    /// Queue an activation on its module's agenda; returns its key.
    pub fn add(&mut self, module: usize, salience: i32, activation: Activation) -> (i32, u64) {
        self.created += 1;
        if self.queues.len() <= module {
            self.queues.resize_with(module + 1, Queue::new);
        }
        self.queues[module].insert((Reverse(salience), Reverse(self.created)), activation);
        (salience, self.created)
    }

    /// Take an activation off whichever agenda holds it (there are few modules).
    pub fn remove(&mut self, key: (i32, u64)) -> Option<Activation> {
        let k = (Reverse(key.0), Reverse(key.1));
        self.queues.iter_mut().find_map(|q| q.remove(&k))
    }

    /// The next activation of a module to fire, taken off its agenda.
    pub fn pop(&mut self, module: usize) -> Option<((i32, u64), Activation)> {
        self.queues
            .get_mut(module)?
            .pop_first()
            .map(|((Reverse(s), Reverse(c)), a)| ((s, c), a))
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
            .map(|((Reverse(s), Reverse(c)), a)| ((*s, *c), a))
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
}
