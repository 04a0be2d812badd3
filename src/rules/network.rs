//! The Rete network: alpha nodes (one per distinct single-fact pattern,
//! with their memories), joins (shared between rules whose leading
//! conditions are identical, as CLIPS shares them: `=j` in its load trace),
//! tokens (partial matches) and the hashed memories that index them.

use std::rc::Rc;

use rustc_hash::FxHashMap;

use super::analysis::{AlphaPart, AlphaSpec, CondKind, Condition};
use super::value::Value;

pub type AlphaId = usize;
pub type JoinId = usize;
pub type EntryId = usize;

/// A token slot with a generation, so stale references in lazily cleaned
/// lists are recognised.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct TokRef {
    pub id: u32,
    pub gen: u32,
}

pub const ROOT: TokRef = TokRef { id: 0, gen: 0 };

#[derive(Debug)]
pub struct AlphaNode {
    /// Shared, so matching a fact does not copy the spec's tests.
    pub spec: Rc<AlphaSpec>,
    /// Joins fed by this node from the right, in creation order.
    pub joins: Vec<JoinId>,
    /// Live entries in insertion order (lazily cleaned).
    pub entries: Vec<EntryId>,
}

/// One match of an alpha node on a fact: the values of its elements.
#[derive(Debug)]
pub struct Entry {
    pub fact: u64,
    pub alpha: AlphaId,
    pub values: Rc<[Value]>,
    pub alive: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Child {
    Join(JoinId),
    /// A rule's terminal: (rule, disjunct).
    Terminal(usize, usize),
}

#[derive(Debug)]
pub struct Join {
    pub cond: Rc<Condition>,
    pub parent: Option<JoinId>,
    pub alpha: Option<AlphaId>,
    /// Successors in creation order; visited newest first.
    pub children: Vec<Child>,
    /// Tokens of the parent, bucketed by this join's key.
    pub left: FxHashMap<Vec<Value>, Vec<TokRef>>,
    /// Alpha entries, bucketed by this join's key.
    pub right: FxHashMap<Vec<Value>, Vec<EntryId>>,
    /// For not/exists, as CLIPS does it: the one right entry that blocks a
    /// left token (the first match found), and the tokens each entry blocks.
    /// A token is looked at again only when its blocker goes.
    pub blocker: FxHashMap<TokRef, EntryId>,
    pub blocked: FxHashMap<EntryId, Vec<TokRef>>,
    /// Tokens this join produced, oldest first (lazily cleaned; for priming
    /// joins and terminals added later).
    pub outputs: Vec<TokRef>,
}

#[derive(Debug)]
pub struct Token {
    pub gen: u32,
    /// Creation order, for visiting unblocked tokens newest first.
    pub seq: u64,
    pub alive: bool,
    pub parent: TokRef,
    pub join: JoinId,
    pub fact: Option<u64>,
    /// This join's own values (the alpha entry's, shared, not copied);
    /// empty for not/exists/top. Earlier slots live in the parents.
    pub own: Rc<[Value]>,
    pub children: Vec<TokRef>,
    /// Agenda keys of this token's activations.
    pub activations: Vec<(i32, u64)>,
}

#[derive(Debug, Default)]
pub struct Network {
    pub alphas: Vec<AlphaNode>,
    alpha_by_key: FxHashMap<String, AlphaId>,
    /// Alpha nodes per template, in creation order.
    pub alphas_of_template: FxHashMap<usize, Vec<AlphaId>>,
    pub joins: Vec<Join>,
    join_by_key: FxHashMap<(Option<JoinId>, String), JoinId>,
    pub entries: Vec<Entry>,
    pub tokens: Vec<Token>,
    free_tokens: Vec<u32>,
    /// Live alpha entries of each fact.
    /// (Indexed by fact id: ids are dense, and a retraction empties its slot.)
    pub fact_entries: Vec<Vec<EntryId>>,
    /// Tokens whose own fact is this one (lazily cleaned).
    pub fact_tokens: Vec<Vec<TokRef>>,
    next_seq: u64,
    /// The bindings of freed tokens (one shared allocation).
    empty: Option<Rc<[Value]>>,
}

impl Network {
    pub fn new() -> Network {
        let mut net = Network {
            empty: Some(Rc::from(Vec::new())),
            ..Network::default()
        };
        net.tokens.push(Token {
            gen: 0,
            seq: 0,
            alive: true,
            parent: ROOT,
            join: usize::MAX,
            fact: None,
            own: Rc::from(Vec::new()),
            children: Vec::new(),
            activations: Vec::new(),
        });
        net
    }

    /// The alpha node for a spec, and whether it is new.
    /// The alpha node for a spec: (id, is new, needs values it did not keep).
    /// Whether an element's value is kept does not make a node different
    /// (CLIPS shares `$?` and `$?x` patterns); a node keeps what any user needs.
    pub fn alpha(&mut self, spec: &AlphaSpec) -> (AlphaId, bool, bool) {
        let bare = spec.bare();
        let key = super::analysis::without_positions(&format!("{bare:?}"));
        if let Some(&id) = self.alpha_by_key.get(&key) {
            let mut widened = false;
            let mine_spec = Rc::make_mut(&mut self.alphas[id].spec);
            for (mine, theirs) in mine_spec.parts.iter_mut().zip(&spec.parts) {
                if let (AlphaPart::Multi(_, a), AlphaPart::Multi(_, b)) = (mine, theirs) {
                    for (x, y) in a.iter_mut().zip(b) {
                        if y.2 && !x.2 {
                            x.2 = true;
                            widened = true;
                        }
                    }
                }
            }
            return (id, false, widened);
        }
        let id = self.alphas.len();
        self.alphas.push(AlphaNode {
            spec: Rc::new(spec.clone()),
            joins: Vec::new(),
            entries: Vec::new(),
        });
        self.alpha_by_key.insert(key, id);
        self.alphas_of_template
            .entry(spec.template)
            .or_default()
            .push(id);
        (id, true, false)
    }

    /// The join for a condition under a parent, and whether it is new.
    pub fn join(
        &mut self,
        parent: Option<JoinId>,
        cond: &Condition,
        alpha: Option<AlphaId>,
    ) -> (JoinId, bool) {
        let key = (parent, cond.share_key());
        if let Some(&id) = self.join_by_key.get(&key) {
            return (id, false);
        }
        let id = self.joins.len();
        self.joins.push(Join {
            cond: Rc::new(cond.clone()),
            parent,
            alpha,
            children: Vec::new(),
            left: FxHashMap::default(),
            right: FxHashMap::default(),
            blocker: FxHashMap::default(),
            blocked: FxHashMap::default(),
            outputs: Vec::new(),
        });
        self.join_by_key.insert(key, id);
        if let Some(p) = parent {
            self.joins[p].children.push(Child::Join(id));
        }
        if let Some(a) = alpha {
            self.alphas[a].joins.push(id);
        }
        (id, true)
    }

    /// Joins whose left input is the root token, in creation order.
    pub fn root_joins(&self) -> impl DoubleEndedIterator<Item = JoinId> + '_ {
        self.joins
            .iter()
            .enumerate()
            .filter(|(_, j)| j.parent.is_none())
            .map(|(i, _)| i)
    }

    pub fn token(&self, t: TokRef) -> Option<&Token> {
        let tok = self.tokens.get(t.id as usize)?;
        (tok.alive && tok.gen == t.gen).then_some(tok)
    }

    pub fn is_live(&self, t: TokRef) -> bool {
        self.token(t).is_some()
    }

    pub fn new_token(
        &mut self,
        parent: TokRef,
        join: JoinId,
        fact: Option<u64>,
        own: Rc<[Value]>,
    ) -> TokRef {
        self.next_seq += 1;
        let seq = self.next_seq;
        let token = |gen| Token {
            gen,
            seq,
            alive: true,
            parent,
            join,
            fact,
            own,
            children: Vec::new(),
            activations: Vec::new(),
        };
        let t = match self.free_tokens.pop() {
            Some(id) => {
                let gen = self.tokens[id as usize].gen.wrapping_add(1);
                self.tokens[id as usize] = token(gen);
                TokRef { id, gen }
            }
            None => {
                self.tokens.push(token(0));
                TokRef {
                    id: (self.tokens.len() - 1) as u32,
                    gen: 0,
                }
            }
        };
        if parent != ROOT {
            let mut children = std::mem::take(&mut self.tokens[parent.id as usize].children);
            children.push(t);
            compact_if_due(&mut children, &self.tokens);
            self.tokens[parent.id as usize].children = children;
        }
        if let Some(f) = fact {
            let f = f as usize;
            if self.fact_tokens.len() <= f {
                self.fact_tokens.resize_with(f + 1, Vec::new);
            }
            let list = &mut self.fact_tokens[f];
            list.push(t);
            compact_if_due(list, &self.tokens);
        }
        let outputs = &mut self.joins[join].outputs;
        outputs.push(t);
        compact_if_due(outputs, &self.tokens);
        t
    }

    pub fn free_token(&mut self, t: TokRef) {
        let tok = &mut self.tokens[t.id as usize];
        tok.alive = false;
        tok.children = Vec::new();
        if let Some(empty) = &self.empty {
            tok.own = empty.clone();
        }
        self.free_tokens.push(t.id);
    }

    pub fn new_entry(&mut self, fact: u64, alpha: AlphaId, values: Rc<[Value]>) -> EntryId {
        let entry = Entry {
            fact,
            alpha,
            values,
            alive: true,
        };
        self.entries.push(entry);
        let id = self.entries.len() - 1;
        let list = &mut self.alphas[alpha].entries;
        list.push(id);
        let n = list.len();
        if n >= 64 && n.is_power_of_two() {
            let entries = &self.entries;
            list.retain(|&e| entries[e].alive);
        }
        let f = fact as usize;
        if self.fact_entries.len() <= f {
            self.fact_entries.resize_with(f + 1, Vec::new);
        }
        self.fact_entries[f].push(id);
        id
    }

    /// Mark an entry dead; buckets that hold it drop it lazily. Entry ids
    /// are never reused, so a stale id in a bucket is always recognised.
    pub fn free_entry(&mut self, id: EntryId) {
        self.entries[id].alive = false;
        // Tokens hold their own reference to the values.
        self.entries[id].values = self.empty();
    }

    /// A shared empty value list.
    pub fn empty(&self) -> Rc<[Value]> {
        self.empty.clone().unwrap_or_else(|| Rc::from(Vec::new()))
    }

    /// The value of a slot for a token: found in the join that bound it.
    pub fn resolve(&self, t: TokRef, slot: usize) -> Value {
        let mut cur = t;
        while cur != ROOT {
            let tok = &self.tokens[cur.id as usize];
            let cond = &self.joins[tok.join].cond;
            if slot >= cond.base && slot < cond.out_len {
                return if slot == cond.base {
                    tok.fact.map_or(Value::Void, Value::Fact)
                } else {
                    tok.own[slot - cond.base - 1].clone()
                };
            }
            cur = tok.parent;
        }
        Value::Void
    }

    /// Every slot of a token, as the right-hand side sees them.
    pub fn frame(&self, t: TokRef, len: usize) -> Vec<Value> {
        let mut frame = vec![Value::Void; len];
        let mut cur = t;
        while cur != ROOT {
            let tok = &self.tokens[cur.id as usize];
            let cond = &self.joins[tok.join].cond;
            if cond.out_len > cond.base && cond.out_len <= len {
                frame[cond.base] = tok.fact.map_or(Value::Void, Value::Fact);
                frame[cond.base + 1..cond.out_len].clone_from_slice(&tok.own);
            }
            cur = tok.parent;
        }
        frame
    }

    /// The key of a token for a join: the values of the left slots it hashes on.
    pub fn left_key(&self, join: JoinId, t: TokRef) -> Vec<Value> {
        self.joins[join]
            .cond
            .keys
            .iter()
            .map(|&(slot, _)| self.resolve(t, slot))
            .collect()
    }

    pub fn right_key(&self, join: JoinId, values: &[Value]) -> Vec<Value> {
        self.joins[join]
            .cond
            .keys
            .iter()
            .map(|&(_, elem)| values[elem].clone())
            .collect()
    }

    /// The fact ids (or None for not/exists/top) of a token, first join first.
    pub fn basis(&self, t: TokRef) -> Vec<Option<u64>> {
        let mut out = Vec::new();
        let mut cur = t;
        while cur != ROOT {
            let tok = &self.tokens[cur.id as usize];
            let kind = self.joins[tok.join].cond.kind;
            out.push(if kind == CondKind::Positive {
                tok.fact
            } else {
                None
            });
            cur = tok.parent;
        }
        out.reverse();
        out
    }
}

/// Drop stale references once a list has doubled since its last cleaning.
fn compact_if_due(list: &mut Vec<TokRef>, tokens: &[Token]) {
    let n = list.len();
    if n >= 64 && n.is_power_of_two() {
        list.retain(|t| {
            let tok = &tokens[t.id as usize];
            tok.alive && tok.gen == t.gen
        });
    }
}
