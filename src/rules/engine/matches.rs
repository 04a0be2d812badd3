//! `matches`: what a rule's patterns, its partial matches and its
//! activations hold, as CLIPS 6.30 prints them.

use rustc_hash::{FxHashMap, FxHashSet};

use super::Engine;
use crate::rules::error::{self, RuleError};
use crate::rules::modules::split_name;
use crate::rules::network::{JoinId, TokRef};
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
    /// `(refresh rule)`: each whole match of the rule whose activation has
    /// fired goes back on the agenda. CLIPS walks the rule's last memory,
    /// where the newest match is first.
    pub(crate) fn refresh(&mut self, name: &str) -> error::Result<()> {
        let unknown = || RuleError::new("PRNTUTIL1", format!("Unable to find defrule {name}."));
        let &rule = self.rule_ids.get(split_name(name).1).ok_or_else(unknown)?;
        let waiting: FxHashSet<(usize, TokRef)> = self
            .agenda
            .iter()
            .filter(|(_, a)| a.rule == rule)
            .map(|(_, a)| (a.disjunct, a.token))
            .collect();
        for (d, last) in self.rules[rule].last_joins.clone().into_iter().enumerate() {
            for t in self.net.live_outputs(last).into_iter().rev() {
                if !waiting.contains(&(d, t)) {
                    self.activate(rule, d, t);
                }
            }
        }
        Ok(())
    }

    pub(crate) fn matches(&mut self, name: &str, detail: Detail) -> error::Result<Value> {
        let unknown = || RuleError::new("PRNTUTIL1", format!("Unable to find defrule {name}."));
        let &rule = self.rule_ids.get(split_name(name).1).ok_or_else(unknown)?;
        let mut text = String::new();
        let (mut patterns, mut partials) = (0, 0);
        for &last in &self.rules[rule].last_joins {
            let mut joins = Vec::new();
            self.spans(last, &mut FxHashMap::default(), &mut joins, &mut 0);
            let pattern_joins = joins.iter().filter(|(j, _)| !self.is_group(*j));
            for (i, (j, _)) in pattern_joins.enumerate() {
                let items = self.pattern_matches(*j);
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
            for (j, spans) in joins.iter().filter(|(_, spans)| spans[..] != [(1, 1)]) {
                let items: Vec<String> = self
                    .net
                    .live_outputs(*j)
                    .into_iter()
                    .rev()
                    .map(|t| self.basis_text(t))
                    .collect();
                let what = format!("CEs {}", spans_label(spans));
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

    fn is_group(&self, j: JoinId) -> bool {
        self.net.joins[j].group_partner.is_some()
    }

    /// The joins up to `j`, first CE first, a group's own joins before it,
    /// each with the CEs its partial matches span as (first pattern, last
    /// pattern) pairs; `numbered` counts the patterns met so far. A group's
    /// own joins continue its left token's CEs, one pattern each; the group
    /// is one CE over all of its patterns.
    fn spans(
        &self,
        j: JoinId,
        known: &mut FxHashMap<JoinId, Vec<(usize, usize)>>,
        out: &mut Vec<(JoinId, Vec<(usize, usize)>)>,
        numbered: &mut usize,
    ) -> Vec<(usize, usize)> {
        if let Some(spans) = known.get(&j) {
            return spans.clone();
        }
        let join = &self.net.joins[j];
        let (parent, partner) = (join.parent, join.group_partner);
        let mut spans = match parent {
            Some(p) => self.spans(p, known, out, numbered),
            None => Vec::new(),
        };
        match partner {
            Some(last) => {
                let first = *numbered + 1;
                self.spans(last, known, out, numbered);
                spans.push((first, *numbered));
            }
            None => {
                *numbered += 1;
                spans.push((*numbered, *numbered));
            }
        }
        known.insert(j, spans.clone());
        out.push((j, spans.clone()));
        spans
    }

    /// The facts a join's pattern matches, oldest first; a join without a
    /// pattern first in a rule (a first `test` CE, or no CE at all) matches
    /// once, as `*`.
    fn pattern_matches(&self, j: JoinId) -> Vec<String> {
        match self.net.joins[j].alpha {
            Some(a) => self.net.alphas[a]
                .entries
                .iter()
                .map(|&e| &self.net.entries[e])
                .filter(|e| e.alive)
                .map(|e| format!("f-{}", e.fact))
                .collect(),
            // A test first inside a group, on a left token, matches nothing.
            None if self.net.joins[j].parent.is_some() => Vec::new(),
            None => self
                .net
                .live_outputs(j)
                .iter()
                .map(|_| "*".to_string())
                .collect(),
        }
    }
}

/// CLIPS's name for the CEs a partial match spans: each run of CEs of one
/// pattern as its first and last (`1 - 3`), runs and CEs of several
/// patterns apart (` , `), and, once any CE has several, each CE with its
/// patterns: `1 (P1) - 2 (P2) , 3 (P3 - P4)`.
fn spans_label(spans: &[(usize, usize)]) -> String {
    let nested = spans.iter().any(|&(a, b)| a != b);
    let label = |i: usize| match spans[i] {
        _ if !nested => format!("{}", i + 1),
        (a, b) if a == b => format!("{} (P{a})", i + 1),
        (a, b) => format!("{} (P{a} - P{b})", i + 1),
    };
    let single = |i: usize| spans[i].0 == spans[i].1;
    let mut parts = Vec::new();
    let mut i = 0;
    while i < spans.len() {
        let mut end = i;
        if single(i) {
            while end + 1 < spans.len() && single(end + 1) {
                end += 1;
            }
        }
        parts.push(if end == i {
            label(i)
        } else {
            format!("{} - {}", label(i), label(end))
        });
        i = end + 1;
    }
    parts.join(" , ")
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
