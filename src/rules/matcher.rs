//! Incremental matching: how an asserted or retracted fact flows through
//! the network, in the order CLIPS 6.30 creates activations (drive.c):
//! a fact visits the newest alpha node first; a node feeds its newest join
//! first; a fact arriving from the right pairs with the newest partial
//! matches first; a partial match arriving from the left pairs with the
//! oldest facts first; `not` and `exists` activate when they become true.

use std::rc::Rc;

use super::analysis::{AlphaPart, AlphaSpec, CondKind, Condition, Test};
use super::engine::Engine;
use super::error::Result;
use super::facts::Fact;
use super::network::{Child, EntryId, JoinId, TokRef, ROOT};
use super::value::Value;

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
    /// Constant tests need no bindings; they still may call functions.
    fn alpha_entries_for(&mut self, spec: &AlphaSpec, fact: &Fact) -> Result<Vec<Vec<Value>>> {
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
        match error {
            Some(e) => Err(e),
            None => Ok(matches),
        }
    }

    /// Fill a new alpha node's memory from the facts already asserted.
    pub(crate) fn prime_alpha(&mut self, alpha: usize) -> Result<()> {
        let spec = self.net.alphas[alpha].spec.clone();
        let facts: Vec<Fact> = self
            .facts
            .values()
            .filter(|f| f.template == spec.template)
            .cloned()
            .collect();
        for fact in facts {
            for values in self.alpha_entries_for(&spec, &fact)?.into_iter().rev() {
                self.net.new_entry(fact.id, alpha, Rc::from(values));
            }
        }
        Ok(())
    }

    /// Recompute the values of a node's live entries after it started
    /// keeping segments it used to skip (same facts, same match order).
    pub(crate) fn rekeep_alpha(&mut self, alpha: usize) -> Result<()> {
        let spec = self.net.alphas[alpha].spec.clone();
        let facts: Vec<Fact> = self.facts.values().cloned().collect();
        for fact in facts {
            let Some(entries) = self.net.fact_entries.get(fact.id as usize) else {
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
            let matches = self.alpha_entries_for(&spec, &fact)?;
            for (e, values) in mine.into_iter().zip(matches.into_iter().rev()) {
                self.net.entries[e].values = Rc::from(values);
            }
        }
        Ok(())
    }

    /// Fill a new join from its inputs (a rule defined after facts exist).
    pub(crate) fn prime_join(&mut self, j: JoinId) -> Result<()> {
        if let Some(a) = self.net.joins[j].alpha {
            let entries: Vec<EntryId> = self.net.alphas[a].entries.clone();
            for e in entries {
                if self.net.entries[e].alive {
                    let key = self.net.right_key(j, &self.net.entries[e].values);
                    self.net.joins[j].right.entry(key).or_default().push(e);
                }
            }
        }
        let lefts = match self.net.joins[j].parent {
            None => vec![ROOT],
            Some(p) => self.live_outputs(p),
        };
        for t in lefts {
            self.left_activate(j, t)?;
        }
        Ok(())
    }

    pub(crate) fn live_outputs(&self, j: JoinId) -> Vec<TokRef> {
        self.net.joins[j]
            .outputs
            .iter()
            .copied()
            .filter(|&t| self.net.is_live(t))
            .collect()
    }

    /// Send a new fact through the network.
    pub(crate) fn match_assert(&mut self, fact: &Fact) -> Result<()> {
        let alphas = self
            .net
            .alphas_of_template
            .get(&fact.template)
            .cloned()
            .unwrap_or_default();
        for &a in alphas.iter().rev() {
            let spec = self.net.alphas[a].spec.clone();
            for values in self.alpha_entries_for(&spec, fact)?.into_iter().rev() {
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
        let entries = self
            .net
            .fact_entries
            .get_mut(fact as usize)
            .map(std::mem::take)
            .unwrap_or_default();
        for &e in &entries {
            self.net.free_entry(e);
        }
        let tokens = self
            .net
            .fact_tokens
            .get_mut(fact as usize)
            .map(std::mem::take)
            .unwrap_or_default();
        for t in tokens {
            self.delete_token(t);
        }
        for &e in &entries {
            let a = self.net.entries[e].alpha;
            let joins = self.net.alphas[a].joins.clone();
            for &j in joins.iter().rev() {
                let Some(list) = self.net.joins[j].blocked.remove(&e) else {
                    continue;
                };
                let cond = self.net.joins[j].cond.clone();
                let mut freed: Vec<TokRef> = list
                    .into_iter()
                    .filter(|&t| {
                        self.net.is_live(t) && self.net.joins[j].blocker.get(&t) == Some(&e)
                    })
                    .collect();
                freed.sort_by_key(|t| std::cmp::Reverse(self.net.tokens[t.id as usize].seq));
                freed.dedup();
                for t in freed {
                    self.net.joins[j].blocker.remove(&t);
                    let key = self.net.left_key(j, t);
                    match self.find_blocker(j, &cond, t, &key)? {
                        Some(b) => self.set_blocker(j, t, b),
                        None if cond.kind == CondKind::Not => self.emit_unary(j, t, &cond)?,
                        None => self.delete_children_at(t, j),
                    }
                }
            }
        }
        Ok(())
    }

    /// The oldest right entry that matches a left token, if any.
    fn find_blocker(
        &mut self,
        j: JoinId,
        cond: &Condition,
        t: TokRef,
        key: &[Value],
    ) -> Result<Option<EntryId>> {
        let mut env = std::mem::take(&mut self.scratch);
        self.fill_left(cond, t, &mut env);
        let left_len = env.len();
        let mut found = Ok(None);
        let bucket = self.take_right(j, key);
        let mut dead = 0;
        for &e in &bucket {
            if !self.net.entries[e].alive {
                dead += 1;
                continue;
            }
            let values = self.net.entries[e].values.clone();
            let fact = self.net.entries[e].fact;
            env.truncate(left_len);
            match self.join_test_on(cond, Some((fact, &values)), &mut env) {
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
        self.restore_right(j, key, bucket, dead);
        self.scratch = env;
        found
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
                tok.alive && tok.gen == t.gen && blocker.get(t) == Some(&e)
            });
        }
    }

    /// The left slots a join reads, gathered from the token chain into
    /// `env` (other slots stay Void: nothing reads them).
    fn fill_left(&self, cond: &Condition, t: TokRef, env: &mut Vec<Value>) {
        env.clear();
        env.resize(cond.base, Value::Void);
        for &slot in &cond.needs {
            env[slot] = self.net.resolve(t, slot);
        }
    }

    /// A join's right bucket, taken out to be walked in place (oldest
    /// first); matching never adds to the right memory of the join it walks.
    fn take_right(&mut self, j: JoinId, key: &[Value]) -> Vec<EntryId> {
        self.net.joins[j]
            .right
            .get_mut(key)
            .map(std::mem::take)
            .unwrap_or_default()
    }

    /// Put a walked right bucket back, dropping dead entries when they are
    /// more than half of it, and keeping anything added meanwhile.
    fn restore_right(&mut self, j: JoinId, key: &[Value], mut bucket: Vec<EntryId>, dead: usize) {
        if bucket.is_empty() {
            return;
        }
        if dead * 2 > bucket.len() {
            let entries = &self.net.entries;
            bucket.retain(|&e| entries[e].alive);
        }
        match self.net.joins[j].right.get_mut(key) {
            Some(slot) => {
                let added = std::mem::replace(slot, bucket);
                slot.extend(added);
            }
            None => {
                self.net.joins[j].right.insert(key.to_vec(), bucket);
            }
        }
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
        self.fill_left(cond, t, env);
        self.join_test_on(cond, entry, env)
    }

    /// As [`Self::join_test`], with the left bindings already in `env`.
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
        if matches!(cond.kind, CondKind::Positive | CondKind::Top) && !cond.tests.is_empty() {
            own.push(env);
            return self.cond_tests(cond, env);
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
            Test::Predicate(e) => {
                own.push(env);
                self.eval(e, env)?.is_true()
            }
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
        let key = self.net.right_key(j, &values);
        self.net.joins[j]
            .right
            .entry(key.clone())
            .or_default()
            .push(e);
        let cond = self.net.joins[j].cond.clone();
        // The bucket is taken out while it is walked: matching never adds to
        // the left memory of the join it is walking (see `restore_left`).
        let bucket = if self.net.joins[j].parent.is_none() {
            vec![ROOT]
        } else {
            match self.net.joins[j].left.get_mut(&key) {
                Some(b) => std::mem::take(b),
                None => return Ok(()),
            }
        };
        let mut env = std::mem::take(&mut self.scratch);
        let mut result = Ok(());
        let mut dead = 0;
        for &t in bucket.iter().rev() {
            if !self.net.is_live(t) {
                dead += 1;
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
                    let nt = self.net.new_token(t, j, Some(fact), values.clone());
                    self.emit(j, nt)
                }
                CondKind::Not | CondKind::Exists => {
                    self.set_blocker(j, t, e);
                    if cond.kind == CondKind::Not {
                        self.delete_children_at(t, j);
                        Ok(())
                    } else {
                        self.emit_unary(j, t, &cond)
                    }
                }
                CondKind::Top => Ok(()),
            };
            if let Err(err) = step {
                result = Err(err);
                break;
            }
        }
        self.scratch = env;
        if self.net.joins[j].parent.is_some() {
            self.restore_left(j, key, bucket, dead);
        }
        result
    }

    /// Put a walked left bucket back, dropping dead tokens when they are
    /// more than half of it, and keeping anything added meanwhile.
    fn restore_left(&mut self, j: JoinId, key: Vec<Value>, mut bucket: Vec<TokRef>, dead: usize) {
        if dead * 2 > bucket.len() {
            let net = &self.net;
            bucket.retain(|&t| net.is_live(t));
        }
        let slot = self.net.joins[j].left.entry(key).or_default();
        let added = std::mem::replace(slot, bucket);
        slot.extend(added);
    }

    pub(crate) fn left_activate(&mut self, j: JoinId, t: TokRef) -> Result<()> {
        let key = self.net.left_key(j, t);
        let join = &mut self.net.joins[j];
        if join.parent.is_some() {
            let bucket = join.left.entry(key.clone()).or_default();
            bucket.push(t);
        }
        let cond = join.cond.clone();
        let mut env = Vec::new();
        match cond.kind {
            CondKind::Top => {
                if self.join_test(&cond, t, None, &mut env)? {
                    let nt = self.net.new_token(t, j, None, self.net.empty());
                    self.emit(j, nt)?;
                }
            }
            CondKind::Positive => {
                let bucket = self.take_right(j, &key);
                self.fill_left(&cond, t, &mut env);
                let left_len = env.len();
                let mut dead = 0;
                let mut result = Ok(());
                for &e in &bucket {
                    if !self.net.entries[e].alive {
                        dead += 1;
                        continue;
                    }
                    let values = self.net.entries[e].values.clone();
                    let fact = self.net.entries[e].fact;
                    env.truncate(left_len);
                    match self.join_test_on(&cond, Some((fact, &values)), &mut env) {
                        Ok(true) => {
                            let nt = self.net.new_token(t, j, Some(fact), values);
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
                self.restore_right(j, &key, bucket, dead);
                result?;
            }
            CondKind::Not | CondKind::Exists => {
                let blocker = self.find_blocker(j, &cond, t, &key)?;
                if let Some(e) = blocker {
                    self.set_blocker(j, t, e);
                }
                if blocker.is_none() == (cond.kind == CondKind::Not) {
                    self.emit_unary(j, t, &cond)?;
                }
            }
        }
        Ok(())
    }

    /// A not/exists join passes its left token on (when its tests hold).
    fn emit_unary(&mut self, j: JoinId, t: TokRef, cond: &Condition) -> Result<()> {
        if !cond.tests.is_empty() {
            let mut env = Vec::new();
            self.fill_left(cond, t, &mut env);
            if !self.cond_tests(cond, &mut env)? {
                return Ok(());
            }
        }
        let nt = self.net.new_token(t, j, None, self.net.empty());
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
            }
        }
        Ok(())
    }

    fn delete_children_at(&mut self, t: TokRef, j: JoinId) {
        let children: Vec<TokRef> = if t == ROOT {
            self.live_outputs(j)
        } else {
            self.net.tokens[t.id as usize].children.clone()
        };
        for c in children {
            if self
                .net
                .token(c)
                .is_some_and(|tok| tok.join == j && tok.parent == t)
            {
                self.delete_token(c);
            }
        }
    }

    pub(crate) fn delete_token(&mut self, t: TokRef) {
        if self.net.token(t).is_none() {
            return;
        }
        let tok = &mut self.net.tokens[t.id as usize];
        let children = std::mem::take(&mut tok.children);
        let activations = std::mem::take(&mut tok.activations);
        for c in children {
            self.delete_token(c);
        }
        // Left buckets of the children joins are cleaned lazily; counts now.
        let j = self.net.tokens[t.id as usize].join;
        for i in 0..self.net.joins[j].children.len() {
            if let Child::Join(c) = self.net.joins[j].children[i] {
                if !self.net.joins[c].blocker.is_empty() {
                    self.net.joins[c].blocker.remove(&t);
                }
            }
        }
        // The newest rule's activation goes first, as its terminal is visited first.
        for key in activations.into_iter().rev() {
            self.deactivate(key);
        }
        self.net.free_token(t);
    }
}

/// A test without predicates, decided without evaluation (the hot path of
/// matching); None when it needs the evaluator.
#[inline]
fn quick_test(t: &Test, v: &Value, env: &[Value], own: &Own) -> Option<bool> {
    match t {
        Test::Literal(c) => Some(v == c),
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
