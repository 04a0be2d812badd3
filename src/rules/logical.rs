//! Truth maintenance for the `logical` CE (CLIPS lgcldpnd.c). A fact asserted
//! by a rule with logical CEs is supported by the partial match of those CEs;
//! when every partial match that supports it is gone, it is retracted. The
//! order is CLIPS's: facts that lose their last support are retracted after
//! the assert or retract that caused it, the last one to lose it first.
//!
//! A fact asserted without logical support (from the top level, a deffacts or a
//! rule without logical CEs) is unconditional, even if it had support before;
//! a logical rule asserting an unconditional fact again leaves it unconditional.

use rustc_hash::FxHashMap;

use super::network::TokRef;

/// The supports: each supported fact's partial matches, each supporting
/// partial match's facts (newest first), the facts that lost their last
/// support and wait to be retracted, and the partial match that supports what
/// the firing rule asserts.
#[derive(Debug, Default)]
pub struct Support {
    /// The firing rule's logical partial match, if it has logical CEs.
    pub firing: Option<TokRef>,
    of_fact: FxHashMap<u64, Vec<TokRef>>,
    dependents: FxHashMap<TokRef, Vec<u64>>,
    unsupported: Vec<u64>,
    /// The engine is retracting the unsupported facts (see [`Support::next_unsupported`]).
    pub forcing: bool,
}

impl Support {
    /// Link a new fact to the partial match that supports it.
    pub fn add(&mut self, fact: u64, token: TokRef) {
        self.of_fact.insert(fact, vec![token]);
        self.dependents.entry(token).or_default().insert(0, fact);
    }

    /// An assert of a fact that exists already (duplication off): a logical rule
    /// whose partial match is still `live` adds its support to a supported fact;
    /// anything else makes the fact unconditional.
    pub fn existing(&mut self, fact: u64, live: bool) {
        match self.firing {
            None => self.drop(fact),
            Some(token) if live => {
                if let Some(list) = self.of_fact.get_mut(&fact) {
                    list.insert(0, token);
                    self.dependents.entry(token).or_default().insert(0, fact);
                }
            }
            Some(_) => {}
        }
    }

    /// The partial matches that support a fact, newest first (empty for an
    /// unconditional fact).
    pub fn supports_of(&self, fact: u64) -> &[TokRef] {
        self.of_fact.get(&fact).map_or(&[], Vec::as_slice)
    }

    /// Forget a fact's supports (it is retracted, or now unconditional).
    pub fn drop(&mut self, fact: u64) {
        let Some(tokens) = self.of_fact.remove(&fact) else {
            return;
        };
        for t in tokens {
            if let Some(facts) = self.dependents.get_mut(&t) {
                facts.retain(|&f| f != fact);
                if facts.is_empty() {
                    self.dependents.remove(&t);
                }
            }
        }
    }

    /// Whether any partial match supports a fact (the matcher skips the
    /// bookkeeping of deleted tokens when none does).
    #[inline]
    pub fn any(&self) -> bool {
        !self.dependents.is_empty()
    }

    /// A partial match is deleted: the facts it supported lose that support, and
    /// those left with none are queued for retraction.
    pub fn token_gone(&mut self, token: TokRef) {
        let Some(facts) = self.dependents.remove(&token) else {
            return;
        };
        for f in facts {
            let Some(list) = self.of_fact.get_mut(&f) else {
                continue;
            };
            list.retain(|&t| t != token);
            if list.is_empty() {
                self.of_fact.remove(&f);
                self.unsupported.push(f);
            }
        }
    }

    /// The next fact to retract for lack of support: the last queued first.
    #[inline]
    pub fn next_unsupported(&mut self) -> Option<u64> {
        self.unsupported.pop()
    }

    #[inline]
    pub fn has_unsupported(&self) -> bool {
        !self.unsupported.is_empty()
    }

    /// `reset`: no fact is supported.
    pub fn clear(&mut self) {
        self.of_fact.clear();
        self.dependents.clear();
        self.unsupported.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tok(id: u32) -> TokRef {
        TokRef { id, gen: 0 }
    }

    #[test]
    fn a_fact_lives_while_any_support_does_and_the_last_lost_goes_first() {
        let mut s = Support::default();
        s.add(1, tok(10));
        s.add(2, tok(10));
        s.firing = Some(tok(11));
        s.existing(1, true);
        s.firing = None;
        assert!(s.any());
        // Token 10 goes: fact 2 loses its only support, fact 1 keeps token 11's.
        s.token_gone(tok(10));
        assert_eq!(s.next_unsupported(), Some(2));
        assert_eq!(s.next_unsupported(), None);
        s.token_gone(tok(11));
        assert_eq!(s.next_unsupported(), Some(1));
        assert!(!s.any());
        // An assert without logical support makes a supported fact unconditional.
        s.add(3, tok(12));
        s.existing(3, true);
        s.token_gone(tok(12));
        assert!(!s.has_unsupported());
    }
}
