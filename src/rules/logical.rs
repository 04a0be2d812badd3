//! Truth maintenance for the `logical` CE (CLIPS lgcldpnd.c). A fact asserted
//! by a rule with logical CEs is supported by the partial match of those CEs;
//! when every partial match that supports it is gone, it is retracted. The
//! order is CLIPS's: facts that lose their last support are retracted after
//! the assert or retract that caused it, the last one to lose it first.
//!
//! A fact asserted without logical support (from the top level, a deffacts or a
//! rule without logical CEs) is unconditional, even if it had support before;
//! a logical rule asserting an unconditional fact again leaves it unconditional.

use super::engine::Engine;
use super::error::Result;
use super::network::TokRef;

impl Engine {
    /// Link a new fact to the partial match that supports it.
    pub(crate) fn add_support(&mut self, fact: u64, token: TokRef) {
        self.support.insert(fact, vec![token]);
        self.dependents.entry(token).or_default().insert(0, fact);
    }

    /// An assert of a fact that exists already (duplication off): a logical rule
    /// adds its support to a supported fact; anything else makes it unconditional.
    pub(crate) fn support_existing(&mut self, fact: u64) {
        match self.logical_bind {
            None => self.drop_support(fact),
            Some(token) if self.net.is_live(token) => {
                if let Some(list) = self.support.get_mut(&fact) {
                    list.insert(0, token);
                    self.dependents.entry(token).or_default().insert(0, fact);
                }
            }
            Some(_) => {}
        }
    }

    /// Forget a fact's supports (it is retracted, or now unconditional).
    pub(crate) fn drop_support(&mut self, fact: u64) {
        let Some(tokens) = self.support.remove(&fact) else {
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

    /// A partial match is deleted: the facts it supported lose that support, and
    /// those left with none are queued for retraction.
    pub(crate) fn token_gone(&mut self, token: TokRef) {
        let Some(facts) = self.dependents.remove(&token) else {
            return;
        };
        for f in facts {
            let Some(list) = self.support.get_mut(&f) else {
                continue;
            };
            list.retain(|&t| t != token);
            if list.is_empty() {
                self.support.remove(&f);
                self.unsupported.push(f);
            }
        }
    }

    /// Retract the facts that lost their support, last queued first; the
    /// retractions may queue more, which this same loop takes.
    pub(crate) fn force_logical_retractions(&mut self) -> Result<()> {
        if self.forcing_retractions || self.unsupported.is_empty() {
            return Ok(());
        }
        self.forcing_retractions = true;
        let mut result = Ok(());
        while let Some(f) = self.unsupported.pop() {
            if let Err(e) = self.retract_fact(f) {
                result = Err(e);
                break;
            }
        }
        self.forcing_retractions = false;
        result
    }
}
