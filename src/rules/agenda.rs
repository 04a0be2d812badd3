//! The agenda under CLIPS 6.30's default depth strategy (strategy.c):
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

/// Activations keyed by (salience, creation number); the first key is next.
#[derive(Debug, Default)]
pub struct Agenda {
    queue: BTreeMap<(Reverse<i32>, Reverse<u64>), Activation>,
    created: u64,
}

impl Agenda {
    /// Queue an activation; returns its key.
    pub fn add(&mut self, salience: i32, activation: Activation) -> (i32, u64) {
        self.created += 1;
        self.queue
            .insert((Reverse(salience), Reverse(self.created)), activation);
        (salience, self.created)
    }

    pub fn remove(&mut self, key: (i32, u64)) -> Option<Activation> {
        self.queue.remove(&(Reverse(key.0), Reverse(key.1)))
    }

    /// The next activation to fire, taken off the agenda.
    pub fn pop(&mut self) -> Option<((i32, u64), Activation)> {
        self.queue
            .pop_first()
            .map(|((Reverse(s), Reverse(c)), a)| ((s, c), a))
    }

    pub fn len(&self) -> usize {
        self.queue.len()
    }

    pub fn is_empty(&self) -> bool {
        self.queue.is_empty()
    }

    pub fn iter(&self) -> impl Iterator<Item = ((i32, u64), &Activation)> {
        self.queue
            .iter()
            .map(|((Reverse(s), Reverse(c)), a)| ((*s, *c), a))
    }

    pub fn clear(&mut self) {
        self.queue.clear();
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
        agenda.add(0, act(1));
        agenda.add(10, act(2));
        agenda.add(0, act(3));
        let order: Vec<usize> = std::iter::from_fn(|| agenda.pop().map(|(_, a)| a.rule)).collect();
        assert_eq!(order, vec![2, 3, 1]);
    }
}
