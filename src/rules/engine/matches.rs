//! `matches`: what a rule's patterns, its partial matches and its
//! activations hold, as CLIPS 6.30 prints them.

use super::Engine;
use crate::rules::error::{self, RuleError};
use crate::rules::modules::split_name;
use crate::rules::network::JoinId;
use crate::rules::value::Value;

crate::vocabulary! {
    /// How much `matches` prints.
    pub enum Detail("detail") {
        Verbose = "verbose",
        Succinct = "succinct",
        Terse = "terse",
    }
}

impl Engine {
    /// `(matches rule [verbose|succinct|terse])`: for each disjunct, the
    /// facts of each pattern (oldest first) and the partial matches of CEs
    /// 1 to k for k from 2 (newest first, as CLIPS keeps its beta
    /// memories); then the rule's activations in agenda order. Succinct
    /// prints their counts, terse nothing. Returns the three totals.
    pub(crate) fn matches(&mut self, name: &str, detail: Detail) -> error::Result<Value> {
        let unknown = || RuleError::new("PRNTUTIL1", format!("Unable to find defrule {name}."));
        let &rule = self.rule_ids.get(split_name(name).1).ok_or_else(unknown)?;
        let mut text = String::new();
        let (mut patterns, mut partials) = (0, 0);
        for &last in &self.rules[rule].last_joins {
            let chain = self.chain(last);
            for (i, &j) in chain.iter().enumerate() {
                let items = self.pattern_matches(j);
                let what = format!("Pattern {}", i + 1);
                section(
                    detail,
                    &format!("Matches for {what}"),
                    &what,
                    &items,
                    &mut text,
                );
                patterns += items.len();
            }
            for (k, &j) in chain.iter().enumerate().skip(1) {
                let items: Vec<String> = self
                    .net
                    .live_outputs(j)
                    .into_iter()
                    .rev()
                    .map(|t| self.basis_text(t))
                    .collect();
                let what = format!("CEs 1 - {}", k + 1);
                section(
                    detail,
                    &format!("Partial matches for {what}"),
                    &what,
                    &items,
                    &mut text,
                );
                partials += items.len();
            }
        }
        let module = self.rules[rule].module;
        let activations: Vec<String> = self
            .agenda
            .of(module)
            .filter(|(_, a)| a.rule == rule)
            .map(|(_, a)| self.basis_text(a.token))
            .collect();
        section(
            detail,
            "Activations",
            "Activations",
            &activations,
            &mut text,
        );
        if !text.is_empty() {
            self.router.io.write("wdisplay", &text);
        }
        let totals = [patterns, partials, activations.len()];
        Ok(Value::multi(totals.map(|n| Value::Int(n as i64)).to_vec()))
    }

    /// A disjunct's joins, first CE first.
    fn chain(&self, last: JoinId) -> Vec<JoinId> {
        let mut chain = Vec::new();
        let mut j = Some(last);
        while let Some(at) = j {
            chain.push(at);
            j = self.net.joins[at].parent;
        }
        chain.reverse();
        chain
    }

    /// The facts a join's pattern matches, oldest first; a join without a
    /// pattern (a first `test` CE, or no CE at all) matches once, as `*`.
    fn pattern_matches(&self, j: JoinId) -> Vec<String> {
        match self.net.joins[j].alpha {
            Some(a) => self.net.alphas[a]
                .entries
                .iter()
                .map(|&e| &self.net.entries[e])
                .filter(|e| e.alive)
                .map(|e| format!("f-{}", e.fact))
                .collect(),
            None => self
                .net
                .live_outputs(j)
                .iter()
                .map(|_| "*".to_string())
                .collect(),
        }
    }
}

/// One part of the listing: verbose, its heading and items (or " None");
/// succinct, its count.
fn section(detail: Detail, heading: &str, counted: &str, items: &[String], out: &mut String) {
    match detail {
        Detail::Terse => {}
        Detail::Succinct => out.push_str(&format!("{counted}: {}\n", items.len())),
        Detail::Verbose => {
            out.push_str(heading);
            out.push('\n');
            if items.is_empty() {
                out.push_str(" None\n");
            }
            for item in items {
                out.push_str(item);
                out.push('\n');
            }
        }
    }
}
