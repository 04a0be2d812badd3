//! Incremental matching: how an asserted or retracted fact flows through
//! the network, in the order CLIPS 6.30 creates activations (drive.c):
//! a fact visits the alpha nodes in the pattern network's order
//! ([`crate::rules::alpha_index`]); a node feeds its newest join
//! first; a fact arriving from the right pairs with the newest partial
//! matches first; a partial match arriving from the left pairs with the
//! oldest facts first; `not` and `exists` activate when they become true.

use std::hash::{Hash, Hasher};
use std::rc::Rc;

use rustc_hash::FxHasher;
use smallvec::SmallVec;

use super::actions::fast_op;
use super::Engine;
use crate::rules::analysis::{AlphaPart, AlphaSpec, CondKind, Condition, Test};
use crate::rules::ast::Expr;
use crate::rules::error::Result;
use crate::rules::facts::Fact;
use crate::rules::network::{elems_key, is_live_in, Child, EntryId, JoinId, TokRef, ROOT};
use crate::rules::value::Value;

/// Every way a fact matches an alpha node's constant tests, leftmost and
/// shortest multifield segments first; each is the list of element values.
pub fn alpha_matches(
    spec: &AlphaSpec,
    fact: &Fact,
    eval: &mut dyn FnMut(&Test, &Value) -> bool,
) -> Vec<Vec<Value>> {
    let mut out = Vec::new();
    let mut current = Vec::new();
    match_parts(&spec.parts, fact, &mut current, &mut out, eval);
    out
}

fn match_parts(
    parts: &[AlphaPart],
    fact: &Fact,
    current: &mut Vec<Value>,
    out: &mut Vec<Vec<Value>>,
    eval: &mut dyn FnMut(&Test, &Value) -> bool,
) {
    let Some((first, rest)) = parts.split_first() else {
        out.push(current.clone());
        return;
    };
    match first {
        AlphaPart::Single(slot, test) => {
            let v = &fact.fields[*slot];
            if test.as_ref().is_none_or(|t| eval(t, v)) {
                current.push(v.clone());
                match_parts(rest, fact, current, out, eval);
                current.pop();
            }
        }
        AlphaPart::Multi(slot, elems) => {
            let values = fact.slot_values(*slot);
            let mut segs = Vec::new();
            segment(elems, values, 0, current.len(), current, &mut segs, eval);
            for seg in segs {
                let mark = current.len();
                current.extend(seg);
                match_parts(rest, fact, current, out, eval);
                current.truncate(mark);
            }
        }
    }
}

/// Split `values[at..]` among the elements; pushes each complete split.
fn segment(
    elems: &[(bool, Option<Test>, bool)],
    values: &[Value],
    at: usize,
    base: usize,
    current: &mut Vec<Value>,
    out: &mut Vec<Vec<Value>>,
    eval: &mut dyn FnMut(&Test, &Value) -> bool,
) {
    let Some(((multi, test, keep), rest)) = elems.split_first() else {
        if at == values.len() {
            out.push(current[base..].to_vec());
        }
        return;
    };
    let min_rest = rest.iter().filter(|(m, _, _)| !m).count();
    let remaining = values.len() - at;
    if remaining < min_rest + usize::from(!multi) {
        return;
    }
    if *multi {
        // Only the last multifield may take all that is left.
        let lengths: Box<dyn Iterator<Item = usize>> = if rest.iter().any(|(m, _, _)| *m) {
            Box::new(0..=remaining - min_rest)
        } else {
            Box::new(std::iter::once(remaining - min_rest))
        };
        for len in lengths {
            // A bare `$?` is never read: skip copying its segment.
            let v = if *keep || test.is_some() {
                Value::multi(values[at..at + len].to_vec())
            } else {
                Value::Void
            };
            if test.as_ref().is_none_or(|t| eval(t, &v)) {
                current.push(v);
                segment(rest, values, at + len, base, current, out, eval);
                current.pop();
            }
        }
    } else {
        let v = &values[at];
        if test.as_ref().is_none_or(|t| eval(t, v)) {
            current.push(v.clone());
            segment(rest, values, at + 1, base, current, out, eval);
            current.pop();
        }
    }
}

impl Engine {
    /// The entries of a fact in an alpha node. Constant tests need no
    /// bindings; they still may call functions, but the constants checked
    /// first call none.
    fn alpha_entries_for(&mut self, alpha: usize, fact: &Fact) -> Result<Vec<Vec<Value>>> {
        let node = &self.net.alphas[alpha];
        if node
            .keys
            .constants
            .iter()
            .any(|(place, v)| place.of(&fact.fields) != Some(v))
        {
            return Ok(Vec::new());
        }
        let spec = node.spec.clone();
        let spec = &*spec;
        if let Some(pass) = whole_fact_test(spec, fact) {
            return Ok(if pass {
                vec![fact.fields.to_vec()]
            } else {
                Vec::new()
            });
        }
        let mut error = None;
        let mut env = Vec::new();
        let matches = alpha_matches(
            spec,
            fact,
            &mut |t, v| match self.field_test(t, v, &mut env) {
                Ok(b) => b,
                Err(e) => {
                    error.get_or_insert(e);
                    false
                }
            },
        );
        if let Some(e) = error {
            return Err(e);
        }
        if spec.own.is_empty() {
            return Ok(matches);
        }
        let mut kept = Vec::with_capacity(matches.len());
        for values in matches {
            if self.own_tests_pass(&spec.own, &values)? {
                kept.push(values);
            }
        }
        Ok(kept)
    }

    /// Whether an alpha match passes the tests that read only its own
    /// elements (the frame is its values, so slots count from the first).
    fn own_tests_pass(&mut self, own: &[(usize, Test)], values: &[Value]) -> Result<bool> {
        let mut env = values.to_vec();
        for (i, t) in own {
            if !self.field_test(t, &values[*i], &mut env)? {
                return Ok(false);
            }
        }
        Ok(true)
    }

    /// Fill a new alpha node's memory from the facts already asserted.
    pub(crate) fn prime_alpha(&mut self, alpha: usize) -> Result<()> {
        let template = self.net.alphas[alpha].spec.template;
        let facts: Vec<Fact> = self
            .facts
            .values()
            .filter(|f| f.template == template)
            .cloned()
            .collect();
        for fact in facts {
            for values in self.alpha_entries_for(alpha, &fact)?.into_iter().rev() {
                self.net.new_entry(fact.id, alpha, Rc::from(values));
            }
        }
        Ok(())
    }

    /// Recompute the values of a node's live entries after it started
    /// keeping segments it used to skip (same facts, same match order).
    pub(crate) fn rekeep_alpha(&mut self, alpha: usize) -> Result<()> {
        let facts: Vec<Fact> = self.facts.values().cloned().collect();
        for fact in facts {
            let Some(entries) = self.net.fact_entries.get(&fact.id) else {
                continue;
            };
            let mine: Vec<EntryId> = entries
                .iter()
                .copied()
                .filter(|&e| self.net.entries[e].alpha == alpha)
                .collect();
            if mine.is_empty() {
                continue;
            }
            let matches = self.alpha_entries_for(alpha, &fact)?;
            for (e, values) in mine.into_iter().zip(matches.into_iter().rev()) {
                self.net.entries[e].values = Rc::from(values);
            }
        }
        Ok(())
    }

    /// Fill a new join from its inputs (a rule defined after facts exist).
    pub(crate) fn prime_join(&mut self, j: JoinId) -> Result<()> {
        if let Some(a) = self.net.joins[j].alpha {
            if self.net.joins[j].cond.any_key.is_some() {
                let entries: Vec<EntryId> = self.net.alphas[a].entries.clone();
                for e in entries {
                    if self.net.entries[e].alive {
                        let (key, _) =
                            right_keys(&self.net.joins[j].cond, &self.net.entries[e].values);
                        self.net.joins[j].right.insert(key, e);
                    }
                }
            }
        }
        let lefts = match self.net.joins[j].parent {
            None => vec![ROOT],
            Some(p) => self.net.live_outputs(p),
        };
        for t in lefts {
            self.left_activate(j, t)?;
        }
        Ok(())
    }

    /// Primes a new group join: counts the matches its own joins (ending
    /// at `partner`) already hold, then takes its parent's tokens.
    pub(crate) fn prime_group(&mut self, g: JoinId, partner: JoinId) -> Result<()> {
        for t in self.net.live_outputs(partner) {
            if let Some(owner) = self.net.group_owner(g, t) {
                *self.net.joins[g].group_counts.entry(owner).or_insert(0) += 1;
            }
        }
        self.prime_join(g)
    }

    /// Send a new fact through the network.
    pub(crate) fn match_assert(&mut self, fact: &Fact) -> Result<()> {
        for a in self.net.alphas_visited(fact.template, &fact.fields) {
            for values in self.alpha_entries_for(a, fact)?.into_iter().rev() {
                let e = self.net.new_entry(fact.id, a, Rc::from(values));
                let joins = self.net.alphas[a].joins.clone();
                for &j in joins.iter().rev() {
                    self.right_activate(j, e)?;
                }
            }
        }
        Ok(())
    }

    /// Take a retracted fact out of the network.
    pub(crate) fn match_retract(&mut self, fact: u64) -> Result<()> {
        let entries = self.net.fact_entries.remove(&fact).unwrap_or_default();
        // The entries leave their alpha memory, and the memory of each
        // join on their node that keeps its own.
        let mut keys = Vec::new();
        for &e in &entries {
            let entry = &self.net.entries[e];
            let alpha = &self.net.alphas[entry.alpha];
            keys.push((
                None,
                entry.alpha,
                elems_key(&alpha.spec.right_hash, &entry.values),
            ));
            for &j in &alpha.joins {
                if self.net.joins[j].cond.any_key.is_some() {
                    let (key, _) = right_keys(&self.net.joins[j].cond, &entry.values);
                    keys.push((Some(j), entry.alpha, key));
                }
            }
        }
        // Tokens first: they read their values from the entries. Entry by entry
        // (CLIPS walks the fact's pattern matches, newest first), and each entry's
        // newest token first, as CLIPS prepends an alpha match's children.
        let tokens = self.net.tokens_of_fact(fact);
        let mut result = Ok(());
        let outer_freed = self.groups_freed.replace(Vec::new());
        for &e in entries.iter().rev() {
            for &(_, t) in tokens.iter().filter(|&&(en, _)| en == e) {
                keep_first_error(&mut result, self.delete_token(t));
            }
        }
        let freed_groups =
            std::mem::replace(&mut self.groups_freed, outer_freed).unwrap_or_default();
        debug_assert!(
            !self.net.has_tokens(fact),
            "every token of the fact is gone"
        );
        for &e in &entries {
            self.net.free_entry(e);
        }
        let net = &mut self.net;
        for (j, a, key) in keys {
            let all = &net.entries;
            let memory = match j {
                Some(j) => &mut net.joins[j].right,
                None => &mut net.alphas[a].memory,
            };
            memory.remove_one(key, |&x| all[x].alive);
        }
        for (g, owner) in freed_groups {
            let join = &self.net.joins[g];
            if join.group_lefts.contains(&owner) && !join.group_counts.contains_key(&owner) {
                keep_first_error(&mut result, self.group_emptied(g, owner));
            }
        }
        for &e in &entries {
            let a = self.net.entries[e].alpha;
            let joins = self.net.alphas[a].joins.clone();
            for &j in joins.iter().rev() {
                let Some(list) = self.net.joins[j].blocked.remove(&e) else {
                    continue;
                };
                let cond = self.net.joins[j].cond.clone();
                // The tokens it blocks, last blocked first: CLIPS prepends
                // to an entry's block list. (A token is listed once: it
                // stays blocked by the entry until one of them goes.)
                let freed: Vec<TokRef> = list
                    .into_iter()
                    .rev()
                    .filter(|&t| {
                        self.net.is_live(t) && self.net.joins[j].blocker.get(&t) == Some(&e)
                    })
                    .collect();
                for t in freed {
                    self.net.joins[j].blocker.remove(&t);
                    let mut env = self.take_env();
                    self.net.fill_left(&cond, t, &mut env);
                    let blocker = self.find_blocker(j, &cond, &mut env);
                    self.give_env(env);
                    match blocker? {
                        Some(b) => self.set_blocker(j, t, b),
                        None if cond.kind == CondKind::Not => self.emit_unary(j, t, &cond)?,
                        None => self.delete_children_at(t, j)?,
                    }
                }
            }
        }
        result
    }

    /// The oldest right entry that matches a left token, if any; `env`
    /// holds the token's left slots (see [`Network::fill_left`]).
    fn find_blocker(
        &mut self,
        j: JoinId,
        cond: &Condition,
        env: &mut Vec<Value>,
    ) -> Result<Option<EntryId>> {
        let left_len = env.len();
        let key = left_key(cond, env);
        let mut found = Ok(None);
        let taken = self.candidates(j, cond, key, env);
        for &e in &taken {
            if !self.net.entries[e].alive {
                continue;
            }
            env.truncate(left_len);
            match self.test_entry(cond, e, env) {
                Ok(true) => {
                    found = Ok(Some(e));
                    break;
                }
                Ok(false) => {}
                Err(err) => {
                    found = Err(err);
                    break;
                }
            }
        }
        env.truncate(left_len);
        self.give_candidates(taken);
        found
    }

    /// A join's test of one right entry against the left slots in `env`:
    /// in place when no test needs the evaluator, else on a frame.
    fn test_entry(&mut self, cond: &Condition, e: EntryId, env: &mut Vec<Value>) -> Result<bool> {
        let entry = &self.net.entries[e];
        if let Some(pass) = quick_join_test(cond, entry.fact, &entry.values, env) {
            return Ok(pass);
        }
        let (fact, values) = (entry.fact, entry.values.clone());
        self.join_test_on(cond, Some((fact, &values)), env)
    }

    /// A binding buffer from the pool (matching recurses, so one is not enough).
    fn take_env(&mut self) -> Vec<Value> {
        self.scratch.pop().unwrap_or_default()
    }

    fn give_env(&mut self, env: Vec<Value>) {
        self.scratch.push(env);
    }

    fn set_blocker(&mut self, j: JoinId, t: TokRef, e: EntryId) {
        let join = &mut self.net.joins[j];
        join.blocker.insert(t, e);
        let list = join.blocked.entry(e).or_default();
        list.push(t);
        let n = list.len();
        if n >= 64 && n.is_power_of_two() {
            let blocker = &join.blocker;
            let tokens = &self.net.tokens;
            list.retain(|t| {
                let tok = &tokens[t.id as usize];
                tok.alive() && tok.gen == t.gen && blocker.get(t) == Some(&e)
            });
        }
    }

    /// The right entries a left token may pair with, oldest first (one
    /// bucket of the alpha memory, or of the join's own memory one per
    /// `any_key` value), copied: matching may add to the memory meanwhile.
    fn candidates(&mut self, j: JoinId, cond: &Condition, key: u64, env: &[Value]) -> Vec<EntryId> {
        let mut out = self.candidate_pool.pop().unwrap_or_default();
        match probe_keys(cond, env) {
            None => {
                if let Some(a) = self.net.joins[j].alpha {
                    self.net.alphas[a].memory.copy_into(key, &mut out);
                }
            }
            Some(keys) => {
                for k in keys {
                    self.net.joins[j].right.copy_into(k, &mut out);
                }
                // Entry ids grow in insertion order, as each bucket does.
                out.sort_unstable();
            }
        }
        out
    }

    fn give_candidates(&mut self, mut list: Vec<EntryId>) {
        list.clear();
        self.candidate_pool.push(list);
    }

    /// Bind and test one pattern's elements against a left token.
    /// Leaves the extended bindings in `env`.
    fn join_test(
        &mut self,
        cond: &Condition,
        t: TokRef,
        entry: Option<(u64, &[Value])>,
        env: &mut Vec<Value>,
    ) -> Result<bool> {
        self.net.fill_left(cond, t, env);
        self.join_test_on(cond, entry, env)
    }

    /// As [`Self::join_test`], with the left bindings already in `env`.
    /// Inlined: it is the inner loop of every join, and code placement
    /// otherwise decides whether LLVM inlines it.
    #[inline]
    fn join_test_on(
        &mut self,
        cond: &Condition,
        entry: Option<(u64, &[Value])>,
        env: &mut Vec<Value>,
    ) -> Result<bool> {
        let mut own = Own {
            base: env.len(),
            address: cond.address.is_some(),
            fact: 0,
            values: &[],
            pushed: true,
        };
        if let Some((fact, values)) = entry {
            // The pattern's own values are read in place; they are pushed
            // onto `env` only if a predicate needs a whole frame.
            own = Own {
                fact,
                values,
                pushed: false,
                ..own
            };
            for (el, v) in cond.elems.iter().zip(values.iter()) {
                if let Some(t) = &el.test {
                    let pass = match quick_test(t, v, env, &own) {
                        Some(pass) => pass,
                        None => self.join_field_test(t, v, env, &mut own)?,
                    };
                    if !pass {
                        return Ok(false);
                    }
                }
            }
        }
        if matches!(cond.kind, CondKind::Positive | CondKind::Top) {
            for t in &cond.tests {
                let pass = match quick_predicate(t, env, &own) {
                    Some(pass) => pass,
                    None => {
                        own.push(env);
                        self.eval(t, env)?.is_true()
                    }
                };
                if !pass {
                    return Ok(false);
                }
            }
        }
        Ok(true)
    }

    fn join_field_test(
        &mut self,
        t: &Test,
        v: &Value,
        env: &mut Vec<Value>,
        own: &mut Own,
    ) -> Result<bool> {
        Ok(match t {
            Test::Literal(c) => v == c,
            Test::Var(s) => match own.get(*s, env) {
                Some(x) => *v == *x,
                None => *v == Value::Fact(own.fact),
            },
            Test::Predicate(e) => match quick_predicate(e, env, own) {
                Some(pass) => pass,
                None => {
                    own.push(env);
                    self.eval(e, env)?.is_true()
                }
            },
            Test::ReturnValue(e) => {
                own.push(env);
                *v == self.eval(e, env)?
            }
            Test::Not(t) => !self.join_field_test(t, v, env, own)?,
            Test::And(ts) => {
                for t in ts {
                    if !self.join_field_test(t, v, env, own)? {
                        return Ok(false);
                    }
                }
                true
            }
            Test::Or(ts) => {
                for t in ts {
                    if self.join_field_test(t, v, env, own)? {
                        return Ok(true);
                    }
                }
                false
            }
        })
    }

    fn cond_tests(&mut self, cond: &Condition, env: &mut Vec<Value>) -> Result<bool> {
        for t in &cond.tests {
            if !self.eval(t, env)?.is_true() {
                return Ok(false);
            }
        }
        Ok(true)
    }

    pub(crate) fn field_test(&mut self, t: &Test, v: &Value, env: &mut Vec<Value>) -> Result<bool> {
        Ok(match t {
            Test::Literal(c) => v == c,
            Test::Var(s) => *v == env[*s],
            Test::Predicate(e) => self.eval(e, env)?.is_true(),
            Test::ReturnValue(e) => *v == self.eval(e, env)?,
            Test::Not(t) => !self.field_test(t, v, env)?,
            Test::And(ts) => {
                for t in ts {
                    if !self.field_test(t, v, env)? {
                        return Ok(false);
                    }
                }
                true
            }
            Test::Or(ts) => {
                for t in ts {
                    if self.field_test(t, v, env)? {
                        return Ok(true);
                    }
                }
                false
            }
        })
    }

    fn right_activate(&mut self, j: JoinId, e: EntryId) -> Result<()> {
        let values = self.net.entries[e].values.clone();
        let fact = self.net.entries[e].fact;
        let (right_key, key) = right_keys(&self.net.joins[j].cond, &values);
        if self.net.joins[j].cond.any_key.is_some() {
            self.net.joins[j].right.insert(right_key, e);
        }
        let cond = self.net.joins[j].cond.clone();
        let mut bucket = self.token_pool.pop().unwrap_or_default();
        if self.net.joins[j].parent.is_none() {
            bucket.push(ROOT);
        } else {
            self.net.joins[j].left.copy_into(key, &mut bucket);
        }
        let mut env = self.take_env();
        let mut result = Ok(());
        for &t in bucket.iter().rev() {
            if !self.net.is_live(t) {
                continue;
            }
            let unary = matches!(cond.kind, CondKind::Not | CondKind::Exists);
            if unary && self.net.joins[j].blocker.contains_key(&t) {
                continue; // already blocked; another blocker changes nothing
            }
            match self.join_test(&cond, t, Some((fact, &values)), &mut env) {
                Ok(true) => {}
                Ok(false) => continue,
                Err(err) => {
                    result = Err(err);
                    break;
                }
            }
            let step = match cond.kind {
                CondKind::Positive => {
                    let nt = self.net.new_token(t, j, Some(e));
                    self.emit(j, nt)
                }
                CondKind::Not | CondKind::Exists => {
                    self.set_blocker(j, t, e);
                    if cond.kind == CondKind::Not {
                        self.delete_children_at(t, j)
                    } else {
                        self.emit_unary(j, t, &cond)
                    }
                }
                CondKind::Top | CondKind::NotGroup | CondKind::ExistsGroup => Ok(()),
            };
            if let Err(err) = step {
                result = Err(err);
                break;
            }
        }
        self.give_env(env);
        bucket.clear();
        self.token_pool.push(bucket);
        result
    }

    pub(crate) fn left_activate(&mut self, j: JoinId, t: TokRef) -> Result<()> {
        let cond = self.net.joins[j].cond.clone();
        let mut env = self.take_env();
        self.net.fill_left(&cond, t, &mut env);
        let key = left_key(&cond, &env);
        // A group keeps its left tokens in `group_lefts` (nothing walks its
        // left memory: no fact reaches it from the right).
        let group = matches!(cond.kind, CondKind::NotGroup | CondKind::ExistsGroup);
        if let Some(p) = self.net.joins[j].parent.filter(|_| !group) {
            self.net.joins[j].left.insert(key, t);
            if self.net.joins[p].keyed_child == Some(j) {
                self.net.tokens[t.id as usize].left_key = key;
            }
        }
        let result = self.left_activate_with(j, &cond, t, key, &mut env);
        self.give_env(env);
        result
    }

    fn left_activate_with(
        &mut self,
        j: JoinId,
        cond: &Condition,
        t: TokRef,
        key: u64,
        env: &mut Vec<Value>,
    ) -> Result<()> {
        match cond.kind {
            CondKind::Top => {
                if self.join_test_on(cond, None, env)? {
                    let nt = self.net.new_token(t, j, None);
                    self.emit(j, nt)?;
                }
            }
            CondKind::Positive => {
                let taken = self.candidates(j, cond, key, env);
                let left_len = env.len();
                let mut result = Ok(());
                for &e in &taken {
                    if !self.net.entries[e].alive {
                        continue;
                    }
                    env.truncate(left_len);
                    match self.test_entry(cond, e, env) {
                        Ok(true) => {
                            let nt = self.net.new_token(t, j, Some(e));
                            if let Err(err) = self.emit(j, nt) {
                                result = Err(err);
                                break;
                            }
                        }
                        Ok(false) => {}
                        Err(err) => {
                            result = Err(err);
                            break;
                        }
                    }
                }
                self.give_candidates(taken);
                result?;
            }
            CondKind::Not | CondKind::Exists => {
                let blocker = self.find_blocker(j, cond, env)?;
                if let Some(e) = blocker {
                    self.set_blocker(j, t, e);
                }
                if blocker.is_none() == (cond.kind == CondKind::Not) {
                    self.emit_unary(j, t, cond)?;
                }
            }
            CondKind::NotGroup | CondKind::ExistsGroup => {
                let join = &mut self.net.joins[j];
                join.group_lefts.insert(t);
                let matched = join.group_counts.contains_key(&t);
                if matched == (cond.kind == CondKind::ExistsGroup) {
                    self.emit_unary(j, t, cond)?;
                }
            }
        }
        Ok(())
    }

    /// A not/exists join passes its left token on (when its tests hold).
    fn emit_unary(&mut self, j: JoinId, t: TokRef, cond: &Condition) -> Result<()> {
        if !cond.tests.is_empty() {
            let mut env = self.take_env();
            self.net.fill_left(cond, t, &mut env);
            let pass = self.cond_tests(cond, &mut env);
            self.give_env(env);
            if !pass? {
                return Ok(());
            }
        }
        let nt = self.net.new_token(t, j, None);
        self.emit(j, nt)
    }

    fn emit(&mut self, j: JoinId, t: TokRef) -> Result<()> {
        // Matching never changes a join's children, so walk them in place.
        for i in (0..self.net.joins[j].children.len()).rev() {
            if !self.net.is_live(t) {
                break;
            }
            match self.net.joins[j].children[i] {
                Child::Join(c) => self.left_activate(c, t)?,
                Child::Terminal(rule, disjunct) => self.activate(rule, disjunct, t),
                Child::Partner(g) => self.group_match_added(g, t)?,
            }
        }
        Ok(())
    }

    fn delete_children_at(&mut self, t: TokRef, j: JoinId) -> Result<()> {
        let children: Vec<TokRef> = if t == ROOT {
            self.net.live_outputs(j)
        } else {
            self.net.children(t)
        };
        let mut result = Ok(());
        for c in children {
            if self
                .net
                .token(c)
                .is_some_and(|tok| tok.join() == j && tok.parent_id() == t.id)
            {
                keep_first_error(&mut result, self.delete_token(c));
            }
        }
        result
    }

    /// Deletes a token and everything below it. A group whose last match
    /// goes passes its left token on, and that may fail (a test); the
    /// deletion still finishes, and the first such error is returned.
    pub(crate) fn delete_token(&mut self, t: TokRef) -> Result<()> {
        if self.net.token(t).is_none() {
            return Ok(());
        }
        let j = self.net.tokens[t.id as usize].join();
        if self.net.joins[j].feeds_group {
            for i in 0..self.net.joins[j].children.len() {
                if let Child::Join(c) = self.net.joins[j].children[i] {
                    self.net.joins[c].group_lefts.remove(&t);
                }
            }
        }
        let mut result = Ok(());
        // Newest child first, as CLIPS keeps children (prepended).
        while let Some(c) = self.net.last_child(t) {
            keep_first_error(&mut result, self.delete_token(c));
        }
        let (first, more) = self.net.take_activations(t);
        // The token leaves the left memory of each join below its own; the
        // bucket is found again from its bindings.
        let mut env = self.take_env();
        let mut groups_losing: SmallVec<[(JoinId, TokRef); 2]> = SmallVec::new();
        for i in 0..self.net.joins[j].children.len() {
            if let Child::Partner(g) = self.net.joins[j].children[i] {
                if let Some(owner) = self.net.group_owner(g, t) {
                    groups_losing.push((g, owner));
                }
            }
            if let Child::Join(c) = self.net.joins[j].children[i] {
                let net = &mut self.net;
                let cond = &net.joins[c].cond;
                let key = if net.joins[j].keyed_child == Some(c) {
                    net.tokens[t.id as usize].left_key
                } else {
                    if !cond.keys.is_empty() {
                        net.fill_slots(cond.base, &cond.key_needs, t, &mut env);
                    }
                    left_key(cond, &env)
                };
                let tokens = &net.tokens;
                let join = &mut net.joins[c];
                join.left
                    .remove_one(key, |&x| x != t && is_live_in(tokens, x));
                if !join.blocker.is_empty() {
                    join.blocker.remove(&t);
                }
            }
        }
        self.give_env(env);
        // The newest rule's activation goes first, as its terminal is visited first.
        for key in more.into_iter().flatten().rev().chain(first) {
            self.deactivate(key);
        }
        if self.support.any() {
            self.support.token_gone(t);
        }
        self.net.free_token(t);
        for (g, owner) in groups_losing {
            keep_first_error(&mut result, self.group_match_gone(g, owner));
        }
        result
    }

    /// Token `t` of a group's last own join is one more match of the group.
    fn group_match_added(&mut self, g: JoinId, t: TokRef) -> Result<()> {
        let Some(owner) = self.net.group_owner(g, t) else {
            return Ok(());
        };
        let join = &mut self.net.joins[g];
        let n = join.group_counts.entry(owner).or_insert(0);
        *n += 1;
        if *n > 1 || !join.group_lefts.contains(&owner) {
            return Ok(());
        }
        let cond = join.cond.clone();
        if cond.kind == CondKind::NotGroup {
            self.delete_children_at(owner, g)
        } else {
            self.emit_unary(g, owner, &cond)
        }
    }

    /// A match of group `g` extending `owner` is gone.
    fn group_match_gone(&mut self, g: JoinId, owner: TokRef) -> Result<()> {
        let join = &mut self.net.joins[g];
        let Some(n) = join.group_counts.get_mut(&owner) else {
            return Ok(());
        };
        *n -= 1;
        if *n > 0 {
            return Ok(());
        }
        join.group_counts.remove(&owner);
        if !join.group_lefts.contains(&owner) {
            return Ok(());
        }
        if let Some(freed) = &mut self.groups_freed {
            freed.push((g, owner));
            return Ok(());
        }
        self.group_emptied(g, owner)
    }

    /// Group `g` has no match left extending `owner`, a token it was given:
    /// a `not` group passes it on, an `exists` group withdraws it.
    fn group_emptied(&mut self, g: JoinId, owner: TokRef) -> Result<()> {
        let cond = self.net.joins[g].cond.clone();
        if cond.kind == CondKind::NotGroup {
            self.emit_unary(g, owner, &cond)
        } else {
            self.delete_children_at(owner, g)
        }
    }
}

fn keep_first_error(result: &mut Result<()>, next: Result<()>) {
    if result.is_ok() {
        *result = next;
    }
}

/// A test without predicates, decided without evaluation (the hot path of
/// matching); None when it needs the evaluator.
#[inline]
fn quick_test(t: &Test, v: &Value, env: &[Value], own: &Own) -> Option<bool> {
    match t {
        Test::Literal(c) => Some(v == c),
        Test::Predicate(e) => quick_predicate(e, env, own),
        Test::Var(s) => Some(match own.get(*s, env) {
            Some(x) => v == x,
            None => *v == Value::Fact(own.fact),
        }),
        Test::Not(t) => quick_test(t, v, env, own).map(|b| !b),
        Test::And(ts) => {
            for t in ts {
                if !quick_test(t, v, env, own)? {
                    return Some(false);
                }
            }
            Some(true)
        }
        Test::Or(ts) => {
            for t in ts {
                if quick_test(t, v, env, own)? {
                    return Some(true);
                }
            }
            Some(false)
        }
        _ => None,
    }
}

/// The alpha tests of a fact of a template without multislots, decided on
/// its fields in place (its one match is its fields, in slot order); None
/// when the template has multislots or a test needs the evaluator.
fn whole_fact_test(spec: &AlphaSpec, fact: &Fact) -> Option<bool> {
    let fields = &fact.fields[..];
    if spec.parts.len() != fields.len() {
        return None;
    }
    let own = Own {
        base: 0,
        address: false,
        fact: fact.id,
        values: fields,
        pushed: false,
    };
    let mut pass = true;
    for (i, part) in spec.parts.iter().enumerate() {
        let AlphaPart::Single(slot, test) = part else {
            return None;
        };
        if *slot != i {
            return None;
        }
        if let Some(t) = test {
            pass = pass && quick_test(t, &fields[i], &[], &own)?;
        }
    }
    for (i, t) in &spec.own {
        pass = pass && quick_test(t, &fields[*i], &[], &own)?;
    }
    Some(pass)
}

/// The key of a left token in a join's memories: a hash of the left
/// slots the join hashes on (`env` holds them). Memories are bucketed by
/// the hash alone; a collision only adds candidates, which the join's own
/// tests (they still hold every equality a key stands for) turn away.
fn left_key(cond: &Condition, env: &[Value]) -> u64 {
    let mut h = FxHasher::default();
    for &(slot, _) in &cond.keys {
        env[slot].hash(&mut h);
    }
    h.finish()
}

/// The keys of an alpha entry: in the join's right memory (its hashed
/// elements, then the `any_key` element) and in its left memory (the
/// hashed elements alone).
pub(crate) fn right_keys(cond: &Condition, values: &[Value]) -> (u64, u64) {
    let mut h = FxHasher::default();
    for &(_, elem) in &cond.keys {
        values[elem].hash(&mut h);
    }
    let left = h.finish();
    match &cond.any_key {
        Some((_, elem)) => {
            values[*elem].hash(&mut h);
            (h.finish(), left)
        }
        None => (left, left),
    }
}

/// The right buckets a left token may pair with when the join has an
/// `any_key`: one per distinct value of its slots.
fn probe_keys(cond: &Condition, env: &[Value]) -> Option<Vec<u64>> {
    let (slots, _) = cond.any_key.as_ref()?;
    let mut h = FxHasher::default();
    for &(slot, _) in &cond.keys {
        env[slot].hash(&mut h);
    }
    let mut keys: Vec<u64> = slots
        .iter()
        .map(|&s| {
            let mut h = h.clone();
            env[s].hash(&mut h);
            h.finish()
        })
        .collect();
    keys.sort_unstable();
    keys.dedup();
    Some(keys)
}

/// A whole join test decided without the evaluator, reading the entry's
/// values in place; None when some test needs it (the caller then runs
/// [`Engine::join_test_on`], and the tests done here are pure).
fn quick_join_test(cond: &Condition, fact: u64, values: &[Value], env: &[Value]) -> Option<bool> {
    if matches!(cond.kind, CondKind::Positive | CondKind::Top) && !cond.tests.is_empty() {
        return None;
    }
    let own = Own {
        base: env.len(),
        address: cond.address.is_some(),
        fact,
        values,
        pushed: false,
    };
    for (el, v) in cond.elems.iter().zip(values.iter()) {
        if let Some(t) = &el.test {
            if !quick_test(t, v, env, &own)? {
                return Some(false);
            }
        }
    }
    Some(true)
}

/// A predicate that is one comparison or arithmetic test of two variables
/// or constants (`:(< ?a ?b)`), decided on the values in place, without
/// copying the pattern's values onto the frame; None otherwise.
fn quick_predicate<'a>(e: &'a Expr, env: &'a [Value], own: &'a Own) -> Option<bool> {
    let Expr::Call(call) = e else {
        return None;
    };
    let op = call.op?;
    let arg = |a: &'a Expr| -> Option<&'a Value> {
        match a {
            Expr::Const(v) => Some(v),
            Expr::Local(s) => own.get(*s, env),
            _ => None,
        }
    };
    let (a, b) = (arg(&call.args[0])?, arg(&call.args[1])?);
    fast_op(op, a, b).map(|v| v.is_true())
}

/// The values a join is testing, before they are pushed onto the frame.
struct Own<'a> {
    base: usize,
    address: bool,
    fact: u64,
    values: &'a [Value],
    pushed: bool,
}

impl Own<'_> {
    /// A slot's value; None for this pattern's fact address (not stored).
    fn get<'e>(&'e self, slot: usize, env: &'e [Value]) -> Option<&'e Value> {
        if slot < self.base || self.pushed {
            return Some(&env[slot]);
        }
        let i = slot - self.base;
        match (self.address, i) {
            (true, 0) => None,
            (true, i) => Some(&self.values[i - 1]),
            (false, i) => Some(&self.values[i]),
        }
    }

    fn push(&mut self, env: &mut Vec<Value>) {
        if !self.pushed {
            env.truncate(self.base);
            if self.address {
                env.push(Value::Fact(self.fact));
            }
            env.extend_from_slice(self.values);
            self.pushed = true;
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::rules::analysis::Test;
    use crate::rules::engine::{BufferIo, Engine};
    use crate::rules::network::{EntryId, Memory};

    fn engine(program: &str) -> Engine {
        let mut e = Engine::new(Box::<BufferIo>::default());
        e.load_text(program, false).expect("the program loads");
        e
    }

    const CHURN: &str = include_str!("../../../tests/rules/probes/joins.clp");

    fn conjuncts(t: &Option<Test>) -> Vec<Test> {
        match t {
            Some(Test::And(ts)) => ts.clone(),
            Some(t) => vec![t.clone()],
            None => Vec::new(),
        }
    }

    /// Memories are bucketed by a hash of the keys alone, which is sound
    /// only because each join still tests every equality a key stands for.
    #[test]
    fn every_hashed_equality_is_still_tested_by_its_join() {
        let e = engine(CHURN);
        let mut keyed = 0;
        let mut any = 0;
        for j in &e.net.joins {
            let cond = &j.cond;
            for &(slot, elem) in &cond.keys {
                keyed += 1;
                let tests = conjuncts(&cond.elems[elem].test);
                assert!(matches!(tests.first(), Some(Test::Var(s)) if *s == slot));
            }
            if let Some((slots, elem)) = &cond.any_key {
                any += 1;
                let tests = conjuncts(&cond.elems[*elem].test);
                let or = tests.iter().find_map(|t| match t {
                    Test::Or(alts) => Some(alts.clone()),
                    _ => None,
                });
                let alts: Vec<usize> = or
                    .expect("the alternatives are tested")
                    .iter()
                    .map(|a| match a {
                        Test::Var(s) => *s,
                        other => panic!("not a variable: {other:?}"),
                    })
                    .collect();
                assert_eq!(&alts, slots);
            }
        }
        assert!(
            keyed >= 3 && any >= 3,
            "{keyed} keyed joins, {any} with any_key"
        );
    }

    /// Every bucket of every memory holds a live item, and at most twice
    /// as many items as are live (or 7).
    fn check_memories(e: &Engine) {
        fn check<T: Copy>(memory: &Memory<T>, is_live: impl Fn(T) -> bool) {
            for items in memory.items() {
                let live = items.iter().filter(|&&x| is_live(x)).count();
                assert!(
                    live > 0 && items.len() <= (2 * live).max(7),
                    "{} for {live}",
                    items.len()
                );
            }
        }
        let entry_live = |x: EntryId| e.net.entries[x].alive;
        for j in &e.net.joins {
            check(&j.left, |t| e.net.is_live(t));
            check(&j.right, entry_live);
        }
        for a in &e.net.alphas {
            check(&a.memory, entry_live);
        }
    }

    /// Under asserts, retracts and blocking, the intrusive token lists stay
    /// consistent and the memories keep only what is live.
    #[test]
    fn token_lists_and_memories_stay_consistent_under_churn() {
        let mut e = engine(CHURN);
        e.reset().expect("reset");
        e.net.check_lists();
        check_memories(&e);
        for _ in 0..4 {
            e.run(Some(7)).expect("run");
            e.net.check_lists();
            check_memories(&e);
        }
        e.run(None).expect("run");
        e.net.check_lists();
        check_memories(&e);
        e.reset().expect("reset again");
        e.net.check_lists();
        check_memories(&e);
        let live = e.net.tokens.iter().skip(1).filter(|t| t.alive()).count();
        assert!(live > 0, "the start facts match again");
    }

    /// A pattern whose function resets, asserts or retracts while a fact
    /// goes through the network changes nothing there: the fact matches
    /// once, and the token lists stay whole.
    #[test]
    fn a_pattern_cannot_reset_or_change_facts_while_matching() {
        let mut e = engine(
            "(deffunction meddle () (reset) (assert (c 1)) (retract 1) TRUE)
             (deffacts f (a 1))
             (defrule r (a ?x) (b ?y&:(meddle)) =>)",
        );
        e.recover = true;
        e.reset().expect("reset");
        e.batch("(assert (b 3))").expect("assert");
        assert_eq!(e.agenda.len(), 1, "one activation of r");
        assert_eq!(e.facts.len(), 3, "(initial-fact), (a 1) and (b 3)");
        e.net.check_lists();
        check_memories(&e);
    }

    /// A long run through ever new keys leaves no buckets behind: memory
    /// is bounded by what is live, not by what ever matched.
    #[test]
    fn memories_do_not_grow_with_keys_that_come_and_go() {
        let mut e = engine(
            "(defrule step ?c <- (count ?n&:(< ?n 3000)) => (retract ?c) (assert (count (+ ?n 1))))
             (defrule pair (count ?n) (other ?n) =>)
             (defrule left-only (count ?n) (not (other ?n)) (count ?m&~?n) =>)
             (deffacts start (count 0) (other 5))",
        );
        e.reset().expect("reset");
        e.run(None).expect("run");
        let buckets: usize = e
            .net
            .joins
            .iter()
            .map(|j| j.left.items().count() + j.right.items().count())
            .sum::<usize>()
            + e.net
                .alphas
                .iter()
                .map(|a| a.memory.items().count())
                .sum::<usize>();
        assert!(buckets <= 8, "{buckets} buckets after 3000 keys");
        assert!(
            e.net.tokens.len() < 50,
            "{} token slots",
            e.net.tokens.len()
        );
        check_memories(&e);
    }

    #[test]
    fn entry_slots_and_fact_tables_are_recycled_under_churn() {
        let mut e = engine(
            "(defrule step ?c <- (count ?n&:(< ?n 50000)) => (retract ?c) (assert (count (+ ?n 1))))
             (defrule seen (count ?n) (other ?n) =>)
             (deffacts start (count 0) (other 7))",
        );
        e.reset().expect("reset");
        e.run(None).expect("run");
        // 50,000 facts came and went; two are alive. Freed slots wait for a sweep
        // (at 4,096 of them) before they are reused, so the table stays below that.
        assert!(
            e.net.entries.len() <= 2 * 4096 + 16,
            "{} entry slots after 50,000 facts",
            e.net.entries.len()
        );
        assert!(
            e.net.fact_entries.len() <= 3,
            "{}",
            e.net.fact_entries.len()
        );
        check_memories(&e);
    }
}
