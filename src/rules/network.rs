//! The Rete network: alpha nodes (one per distinct single-fact pattern,
//! with their memories), joins (shared between rules whose leading
//! conditions are identical, as CLIPS shares them: `=j` in its load trace),
//! tokens (partial matches) and the hashed memories that index them.

use std::hash::{Hash, Hasher};
use std::rc::Rc;

use rustc_hash::{FxHashMap, FxHashSet, FxHasher};
use smallvec::SmallVec;

use super::alpha_index::{NodeKeys, TemplateAlphas};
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
    /// Its constants and its place in the pattern network's order.
    pub keys: NodeKeys,
    /// Live entries in insertion order (lazily cleaned).
    pub entries: Vec<EntryId>,
    /// The alpha memory, bucketed by the spec's `right_hash` elements: the
    /// right memory of every join on this node (all hash alike), as in
    /// CLIPS. Joins with an `any_key` keep their own as well.
    pub memory: Memory<EntryId>,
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
    /// The group join whose own joins end here: each token made here is
    /// one more match extending the group's left token (its ancestor).
    Partner(JoinId),
}

#[derive(Debug)]
pub struct Join {
    /// The first join made under this one: its tokens keep their key in
    /// this join's left memory ([`Token::left_key`]), so that a token that
    /// goes finds its bucket there without walking its chain again.
    pub keyed_child: Option<JoinId>,
    /// `cond.base` and `cond.out_len`, here for walks up a token chain,
    /// which read them at every step.
    pub base: u32,
    pub out_len: u32,
    pub cond: Rc<Condition>,
    pub parent: Option<JoinId>,
    pub alpha: Option<AlphaId>,
    /// Successors in creation order; visited newest first.
    pub children: Vec<Child>,
    /// Tokens of the parent, bucketed by this join's key.
    pub left: Memory<TokRef>,
    /// For a join with an `any_key` only: alpha entries, bucketed by its
    /// keys and then the `any_key` element (others use the alpha memory).
    pub right: Memory<EntryId>,
    /// For not/exists, as CLIPS does it: the one right entry that blocks a
    /// left token (the first match found), and the tokens each entry blocks.
    /// A token is looked at again only when its blocker goes.
    pub blocker: FxHashMap<TokRef, EntryId>,
    pub blocked: FxHashMap<EntryId, Vec<TokRef>>,
    /// Tokens this join produced, oldest first, for joins on the root only
    /// (lazily cleaned; see [`Network::live_outputs`]).
    pub outputs: Vec<TokRef>,
    /// For a group join: how many matches of its own joins extend each
    /// left token (tokens with none are not kept), and the left tokens it
    /// has been given. Matches may come before their left token does (the
    /// group's joins run first), so only a token it has been given is
    /// passed on or withdrawn when its count moves between 0 and 1.
    pub group_counts: FxHashMap<TokRef, u32>,
    pub group_lefts: FxHashSet<TokRef>,
    /// Whether a group join takes this join's tokens as its left input
    /// (a token that goes must leave its `group_lefts` before its
    /// descendants do, so their going is not taken for a new absence).
    pub feeds_group: bool,
    /// For a group join: the last of its own joins.
    pub group_partner: Option<JoinId>,
}

/// A join's left or right memory: items bucketed by a key hash, each
/// bucket in insertion order. A bucket counts its live items: one whose
/// items are all gone is dropped, and one mostly dead is cleaned, so a
/// memory stays proportional to what is live however many keys come and go.
#[derive(Debug)]
pub struct Memory<T> {
    buckets: FxHashMap<u64, Bucket<T>>,
}

#[derive(Debug)]
struct Bucket<T> {
    /// Inline while small: most keys hold one or two items, and a bucket is
    /// made and dropped as often as its key comes and goes.
    items: SmallVec<[T; 3]>,
    live: usize,
}

impl<T> Default for Memory<T> {
    fn default() -> Self {
        Memory {
            buckets: FxHashMap::default(),
        }
    }
}

impl<T: Copy> Memory<T> {
    pub fn insert(&mut self, key: u64, item: T) {
        let b = self.buckets.entry(key).or_insert_with(|| Bucket {
            items: SmallVec::new(),
            live: 0,
        });
        b.items.push(item);
        b.live += 1;
    }

    /// A bucket's items, oldest first, appended to `out`: walks copy them,
    /// as matching may change the memory meanwhile.
    pub fn copy_into(&self, key: u64, out: &mut Vec<T>) {
        if let Some(b) = self.buckets.get(&key) {
            out.extend_from_slice(&b.items);
        }
    }

    /// One item of a bucket is gone (it is no longer live).
    pub fn remove_one(&mut self, key: u64, is_live: impl Fn(&T) -> bool) {
        let Some(b) = self.buckets.get_mut(&key) else {
            return;
        };
        b.live -= 1;
        if b.live == 0 {
            self.buckets.remove(&key);
        } else if b.items.len() >= 8 && b.live * 2 < b.items.len() {
            b.items.retain(|t| is_live(t));
        }
    }

    /// Keeps only the live items (empty buckets go).
    pub fn retain(&mut self, is_live: impl Fn(&T) -> bool) {
        self.buckets.retain(|_, b| {
            b.items.retain(|t| is_live(t));
            b.live = b.items.len();
            b.live > 0
        });
    }

    /// Every item, bucket by bucket.
    #[cfg(test)]
    pub fn items(&self) -> impl Iterator<Item = &[T]> + '_ {
        self.buckets.values().map(|b| b.items.as_slice())
    }
}

/// An activation's key on the agenda: (salience, creation counter).
pub type AgendaKey = (i32, u64);

/// No token (the end of an intrusive list).
const NONE: u32 = u32::MAX;
/// The join of a freed token slot.
const DEAD: u32 = u32::MAX - 1;
const NO_ENTRY: u32 = u32::MAX;
/// A token's packed first activation ([`pack_activation`]), or none, or one
/// too large to pack, kept first in `Network::more_activations`.
const NO_ACTIVATION: u64 = u64::MAX;
const FIRST_IN_MORE: u64 = u64::MAX - 1;
const CREATED_BITS: u32 = 48;

/// An agenda key in one word: the salience (-10000 to 10000, as CLIPS
/// allows) offset to 0..=20000 in the top 16 bits, the creation number in
/// the 48 below. None for a key outside those ranges.
fn pack_activation((salience, created): AgendaKey) -> Option<u64> {
    let s = u64::try_from(i64::from(salience) + 10000).ok()?;
    (s <= 20000 && created < 1 << CREATED_BITS).then_some(s << CREATED_BITS | created)
}

fn unpack_activation(packed: u64) -> AgendaKey {
    let salience = (packed >> CREATED_BITS) as i64 - 10000;
    (salience as i32, packed & ((1 << CREATED_BITS) - 1))
}

/// A partial match. Its children and the tokens of one fact are intrusive
/// doubly linked lists (oldest first), as CLIPS keeps them: no allocation
/// per token, and unlinking on deletion is O(1). Kept to one cache line:
/// matching is bound by memory, and every byte here slows every join.
#[derive(Debug)]
pub struct Token {
    pub gen: u32,
    /// Its join, or DEAD once the slot is freed.
    join: u32,
    /// Creation order, for listing a join's tokens oldest first
    /// ([`Network::live_outputs`]).
    pub seq: u64,
    /// Its parent's slot (the parent outlives it, so the slot's generation is
    /// the parent's).
    parent: u32,
    /// Its key in the left memory of its join's `keyed_child`, written when
    /// it goes in there.
    pub left_key: u64,
    /// The alpha entry whose fact and values are this join's own
    /// (NO_ENTRY for not/exists/top); earlier slots live in the parents.
    entry: u32,
    /// Its first activation's agenda key, packed; the rare others (rules
    /// with an identical left-hand side) are in `Network::more_activations`.
    activation: u64,
    first_child: u32,
    last_child: u32,
    prev_sibling: u32,
    next_sibling: u32,
    prev_of_fact: u32,
    next_of_fact: u32,
}

const _: () = assert!(
    std::mem::size_of::<Token>() <= 64,
    "a token fits one cache line"
);

impl Token {
    fn new(gen: u32, seq: u64, parent: TokRef, join: JoinId, entry: Option<EntryId>) -> Token {
        Token {
            gen,
            join: join as u32,
            seq,
            parent: parent.id,
            left_key: 0,
            entry: entry.map_or(NO_ENTRY, |e| e as u32),
            activation: NO_ACTIVATION,
            first_child: NONE,
            last_child: NONE,
            prev_sibling: NONE,
            next_sibling: NONE,
            prev_of_fact: NONE,
            next_of_fact: NONE,
        }
    }

    pub fn join(&self) -> JoinId {
        self.join as usize
    }

    pub fn alive(&self) -> bool {
        self.join != DEAD
    }

    /// Its parent's slot id (0 for the root).
    pub fn parent_id(&self) -> u32 {
        self.parent
    }
}

#[derive(Debug, Default)]
pub struct Network {
    pub alphas: Vec<AlphaNode>,
    alpha_by_key: FxHashMap<String, AlphaId>,
    /// Alpha nodes per template, with the index of their constants.
    pub alphas_of_template: FxHashMap<usize, TemplateAlphas>,
    pub joins: Vec<Join>,
    join_by_key: FxHashMap<(Option<JoinId>, String), JoinId>,
    pub entries: Vec<Entry>,
    pub tokens: Vec<Token>,
    /// Freed token slots with the generation their next token takes: a
    /// slot is reused by writing it whole, without reading it first (it is
    /// seldom in the cache by then, and a read would wait for it).
    free_tokens: Vec<TokRef>,
    /// Live alpha entries of each live fact. Keyed, not indexed, by fact id: ids
    /// grow for ever, and a retraction removes its fact's key, so memory follows the
    /// live facts however many come and go.
    pub fact_entries: FxHashMap<u64, Vec<EntryId>>,
    /// The first and last token whose own fact is this one (facts with tokens only).
    fact_tokens: FxHashMap<u64, (u32, u32)>,
    /// Entry slots freed since the last [`Network::recycle_entries`]: a stale copy of
    /// their ids may still sit in a lazily cleaned memory, so they are not reused yet.
    freed_entries: Vec<EntryId>,
    /// Entry slots no memory refers to, reused by [`Network::new_entry`].
    free_entries: Vec<EntryId>,
    more_activations: FxHashMap<u32, Vec<AgendaKey>>,
    next_seq: u64,
    /// The values of freed entries (one shared allocation).
    empty: Option<Rc<[Value]>>,
}

impl Network {
    pub fn new() -> Network {
        let mut net = Network {
            empty: Some(Rc::from(Vec::new())),
            ..Network::default()
        };
        net.tokens.push(Token::new(0, 0, ROOT, NONE as usize, None));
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
            keys: NodeKeys::of(spec),
            joins: Vec::new(),
            entries: Vec::new(),
            memory: Memory::default(),
        });
        self.alpha_by_key.insert(key, id);
        self.alphas_of_template
            .entry(spec.template)
            .or_default()
            .push(id);
        (id, true, false)
    }

    /// The alpha nodes a fact of a template with these fields visits,
    /// in the pattern network's order ([`TemplateAlphas::visited`]).
    pub fn alphas_visited(&mut self, template: usize, fields: &[Value]) -> Vec<AlphaId> {
        let Some(of_template) = self.alphas_of_template.get_mut(&template) else {
            return Vec::new();
        };
        let alphas = &self.alphas;
        of_template.visited(fields, &|a| &alphas[a].keys)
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
        let id = self.push_join(parent, cond, alpha);
        self.join_by_key.insert(key, id);
        if let Some(p) = parent {
            self.joins[p].children.push(Child::Join(id));
            self.joins[p].keyed_child.get_or_insert(id);
        }
        if let Some(a) = alpha {
            self.alphas[a].joins.push(id);
        }
        (id, true)
    }

    fn push_join(
        &mut self,
        parent: Option<JoinId>,
        cond: &Condition,
        alpha: Option<AlphaId>,
    ) -> JoinId {
        self.joins.push(Join {
            base: cond.base as u32,
            out_len: cond.out_len as u32,
            cond: Rc::new(cond.clone()),
            parent,
            alpha,
            keyed_child: None,
            children: Vec::new(),
            left: Memory::default(),
            right: Memory::default(),
            blocker: FxHashMap::default(),
            blocked: FxHashMap::default(),
            outputs: Vec::new(),
            group_counts: FxHashMap::default(),
            group_lefts: FxHashSet::default(),
            feeds_group: false,
            group_partner: None,
        });
        self.joins.len() - 1
    }

    /// The group join for a condition under a parent, its own joins ending
    /// at `partner`, and whether it is new. A parent's group joins are its
    /// oldest children (in creation order), so a new left token reaches them
    /// after it has gone through the groups' own joins, and their matches
    /// are counted when they look; among themselves the newest goes first,
    /// as in CLIPS.
    pub fn group_join(
        &mut self,
        parent: Option<JoinId>,
        cond: &Condition,
        partner: JoinId,
    ) -> (JoinId, bool) {
        let key = (parent, format!("{}|partner {partner}", cond.share_key()));
        if let Some(&id) = self.join_by_key.get(&key) {
            return (id, false);
        }
        let id = self.push_join(parent, cond, None);
        self.join_by_key.insert(key, id);
        if let Some(p) = parent {
            let groups = self.joins[p]
                .children
                .iter()
                .take_while(
                    |c| matches!(c, Child::Join(j) if self.joins[*j].group_partner.is_some()),
                )
                .count();
            self.joins[p].children.insert(groups, Child::Join(id));
            self.joins[p].feeds_group = true;
        }
        self.joins[partner].children.push(Child::Partner(id));
        self.joins[id].group_partner = Some(partner);
        (id, true)
    }

    /// The left token of group join `g` that a match of its own joins
    /// (token `t`) extends.
    pub fn group_owner(&self, g: JoinId, t: TokRef) -> Option<TokRef> {
        match self.joins[g].parent {
            None => Some(ROOT),
            Some(p) => self.ancestor_of(t, p),
        }
    }

    /// Joins whose left input is the root token, in creation order.
    /// Joins no rule uses any more (their rule was redefined or removed) are
    /// not shared again: CLIPS deletes them, so the new definition builds its
    /// own (`+j`, not `=j`, in the load trace).
    pub fn retire_joins(&mut self, retired: &FxHashSet<JoinId>) {
        self.join_by_key.retain(|_, j| !retired.contains(j));
    }

    pub fn root_joins(&self) -> impl DoubleEndedIterator<Item = JoinId> + '_ {
        self.joins
            .iter()
            .enumerate()
            .filter(|(_, j)| j.parent.is_none())
            .map(|(i, _)| i)
    }

    pub fn token(&self, t: TokRef) -> Option<&Token> {
        let tok = self.tokens.get(t.id as usize)?;
        (tok.alive() && tok.gen == t.gen).then_some(tok)
    }

    /// The token's ancestor made by join `j` (itself included), if any.
    pub fn ancestor_of(&self, t: TokRef, j: JoinId) -> Option<TokRef> {
        self.token(t)?;
        let mut id = t.id;
        while id != ROOT.id {
            let tok = &self.tokens[id as usize];
            if tok.join() == j {
                return self.live_ref(id);
            }
            id = tok.parent;
        }
        None
    }

    pub fn is_live(&self, t: TokRef) -> bool {
        self.token(t).is_some()
    }

    pub fn new_token(&mut self, parent: TokRef, join: JoinId, entry: Option<EntryId>) -> TokRef {
        let fact = entry.map(|e| self.entries[e].fact);
        self.next_seq += 1;
        let seq = self.next_seq;
        let t = match self.free_tokens.pop() {
            Some(t) => {
                self.tokens[t.id as usize] = Token::new(t.gen, seq, parent, join, entry);
                t
            }
            None => {
                self.tokens.push(Token::new(0, seq, parent, join, entry));
                TokRef {
                    id: (self.tokens.len() - 1) as u32,
                    gen: 0,
                }
            }
        };
        let id = t.id;
        if parent != ROOT {
            let last = self.tokens[parent.id as usize].last_child;
            self.tokens[id as usize].prev_sibling = last;
            match last {
                NONE => self.tokens[parent.id as usize].first_child = id,
                l => self.tokens[l as usize].next_sibling = id,
            }
            self.tokens[parent.id as usize].last_child = id;
        }
        if let Some(f) = fact {
            let ends = self.fact_tokens.entry(f).or_insert((NONE, NONE));
            let last = ends.1;
            match last {
                NONE => ends.0 = id,
                l => self.tokens[l as usize].next_of_fact = id,
            }
            ends.1 = id;
            self.tokens[id as usize].prev_of_fact = last;
        }
        if self.joins[join].parent.is_none() {
            let outputs = &mut self.joins[join].outputs;
            outputs.push(t);
            compact_if_due(outputs, &self.tokens);
        }
        t
    }

    /// A join's live tokens, oldest first. Only joins on the root keep a
    /// list (a blocked root `not` deletes them all); for the others, which
    /// are only asked when a rule is added after facts, the tokens are
    /// scanned.
    pub fn live_outputs(&self, j: JoinId) -> Vec<TokRef> {
        if self.joins[j].parent.is_none() {
            return self.joins[j]
                .outputs
                .iter()
                .copied()
                .filter(|&t| self.is_live(t))
                .collect();
        }
        let mut out: Vec<(u64, TokRef)> = self
            .tokens
            .iter()
            .enumerate()
            .filter(|(_, tok)| tok.alive() && tok.join() == j)
            .map(|(id, tok)| {
                let t = TokRef {
                    id: id as u32,
                    gen: tok.gen,
                };
                (tok.seq, t)
            })
            .collect();
        out.sort_unstable_by_key(|&(seq, _)| seq);
        out.into_iter().map(|(_, t)| t).collect()
    }

    fn live_ref(&self, id: u32) -> Option<TokRef> {
        (id != NONE).then(|| TokRef {
            id,
            gen: self.tokens[id as usize].gen,
        })
    }

    /// A token's newest child.
    pub fn last_child(&self, t: TokRef) -> Option<TokRef> {
        self.live_ref(self.tokens[t.id as usize].last_child)
    }

    /// A token's children, oldest first.
    pub fn children(&self, t: TokRef) -> Vec<TokRef> {
        let mut out = Vec::new();
        let mut c = self.tokens[t.id as usize].first_child;
        while c != NONE {
            out.push(self.live_ref(c).expect("a linked child"));
            c = self.tokens[c as usize].next_sibling;
        }
        out
    }

    pub fn has_tokens(&self, fact: u64) -> bool {
        self.fact_tokens
            .get(&fact)
            .is_some_and(|&(first, _)| first != NONE)
    }

    /// The tokens whose own fact this is, newest first, each with its alpha entry.
    pub fn tokens_of_fact(&self, fact: u64) -> Vec<(EntryId, TokRef)> {
        let mut out = Vec::new();
        let Some(&(_, mut at)) = self.fact_tokens.get(&fact) else {
            return out;
        };
        while at != NONE {
            let tok = &self.tokens[at as usize];
            out.extend(self.live_ref(at).map(|t| (tok.entry as EntryId, t)));
            at = tok.prev_of_fact;
        }
        out
    }

    pub fn add_activation(&mut self, t: TokRef, key: AgendaKey) {
        if self.tokens[t.id as usize].activation == NO_ACTIVATION {
            self.set_first_activation(t, key);
        } else {
            self.more_activations.entry(t.id).or_default().push(key);
        }
    }

    /// Makes `key` a token that has none's first activation.
    fn set_first_activation(&mut self, t: TokRef, key: AgendaKey) {
        self.tokens[t.id as usize].activation = match pack_activation(key) {
            Some(packed) => packed,
            None => {
                self.more_activations
                    .entry(t.id)
                    .or_default()
                    .insert(0, key);
                FIRST_IN_MORE
            }
        };
    }

    /// Forget one activation of a token (it fired).
    pub fn remove_activation(&mut self, t: TokRef, key: AgendaKey) {
        let (first, mut more) = self.take_activations(t);
        if let Some(m) = &mut more {
            m.retain(|k| *k != key);
        }
        let rest = more.into_iter().flatten();
        for k in first.filter(|&k| k != key).into_iter().chain(rest) {
            self.add_activation(t, k);
        }
    }

    /// A token's activations, forgotten: the first, and any others oldest
    /// first.
    pub fn take_activations(&mut self, t: TokRef) -> (Option<AgendaKey>, Option<Vec<AgendaKey>>) {
        let tok = &mut self.tokens[t.id as usize];
        let packed = std::mem::replace(&mut tok.activation, NO_ACTIVATION);
        if packed == NO_ACTIVATION {
            return (None, None);
        }
        let mut more = self.more_activations.remove(&t.id);
        let first = match packed {
            FIRST_IN_MORE => more.as_mut().filter(|m| !m.is_empty()).map(|m| m.remove(0)),
            p => Some(unpack_activation(p)),
        };
        (first, more)
    }

    /// The fact a token's own pattern matched (None for not/exists/top).
    pub fn fact_of(&self, tok: &Token) -> Option<u64> {
        match tok.entry {
            NO_ENTRY => None,
            e => Some(self.entries[e as usize].fact),
        }
    }

    /// Unlink a token from its parent and its fact, and free its slot.
    /// Its children must be gone already.
    pub fn free_token(&mut self, t: TokRef) {
        let id = t.id as usize;
        debug_assert_eq!(self.tokens[id].first_child, NONE);
        let (parent, prev, next) = {
            let tok = &self.tokens[id];
            (tok.parent, tok.prev_sibling, tok.next_sibling)
        };
        if parent != ROOT.id {
            match prev {
                NONE => self.tokens[parent as usize].first_child = next,
                p => self.tokens[p as usize].next_sibling = next,
            }
            match next {
                NONE => self.tokens[parent as usize].last_child = prev,
                n => self.tokens[n as usize].prev_sibling = prev,
            }
        }
        if let Some(f) = self.fact_of(&self.tokens[id]) {
            let (prev, next) = (self.tokens[id].prev_of_fact, self.tokens[id].next_of_fact);
            match prev {
                NONE => {
                    if let Some(ends) = self.fact_tokens.get_mut(&f) {
                        ends.0 = next;
                    }
                }
                p => self.tokens[p as usize].next_of_fact = next,
            }
            match next {
                NONE => {
                    if let Some(ends) = self.fact_tokens.get_mut(&f) {
                        ends.1 = prev;
                    }
                }
                n => self.tokens[n as usize].prev_of_fact = prev,
            }
            if prev == NONE && next == NONE {
                self.fact_tokens.remove(&f);
            }
        }
        let tok = &mut self.tokens[id];
        tok.join = DEAD;
        self.free_tokens.push(TokRef {
            id: t.id,
            gen: tok.gen.wrapping_add(1),
        });
    }

    pub fn new_entry(&mut self, fact: u64, alpha: AlphaId, values: Rc<[Value]>) -> EntryId {
        let entry = Entry {
            fact,
            alpha,
            values,
            alive: true,
        };
        let key = elems_key(&self.alphas[alpha].spec.right_hash, &entry.values);
        let id = match self.free_entries.pop() {
            Some(id) => {
                self.entries[id] = entry;
                id
            }
            None => {
                self.entries.push(entry);
                self.entries.len() - 1
            }
        };
        self.alphas[alpha].memory.insert(key, id);
        let list = &mut self.alphas[alpha].entries;
        list.push(id);
        let n = list.len();
        if n >= 64 && n.is_power_of_two() {
            let entries = &self.entries;
            list.retain(|&e| entries[e].alive);
        }
        self.fact_entries.entry(fact).or_default().push(id);
        id
    }

    /// Mark an entry dead (the caller takes it out of the memories, which
    /// clean a bucket once it is mostly dead). Its tokens must be gone: they
    /// read their values from it. Its id is not reused before
    /// [`Network::recycle_entries`] has swept every memory, so a stale id in a
    /// bucket is always recognised as dead.
    pub fn free_entry(&mut self, id: EntryId) {
        self.entries[id].alive = false;
        self.entries[id].values = self.empty();
        self.freed_entries.push(id);
    }

    /// Makes freed entry slots reusable once they are as many as the live ones (and
    /// at least a few thousand): every memory is swept of dead ids first, so the work
    /// is linear in what the memories hold and paid for by the frees, and the entry
    /// table stays within about twice the live entries however many facts come and
    /// go. Call it only where no walk holds copied entry ids (between firings).
    pub fn recycle_entries(&mut self) {
        let freed = self.freed_entries.len();
        let live = self.entries.len() - freed - self.free_entries.len();
        if freed < 4096 || freed < live {
            return;
        }
        let entries = &self.entries;
        let alive = |&e: &EntryId| entries[e].alive;
        for alpha in &mut self.alphas {
            alpha.memory.retain(alive);
            alpha.entries.retain(alive);
        }
        for join in &mut self.joins {
            join.right.retain(alive);
        }
        self.free_entries.append(&mut self.freed_entries);
    }

    /// A shared empty value list.
    pub fn empty(&self) -> Rc<[Value]> {
        self.empty.clone().unwrap_or_else(|| Rc::from(Vec::new()))
    }

    /// A token's own values: its entry's (none for not/exists/top).
    fn own(&self, tok: &Token) -> &[Value] {
        match tok.entry {
            NO_ENTRY => &[],
            e => &self.entries[e as usize].values,
        }
    }

    /// Every slot of a token, as the right-hand side sees them.
    pub fn frame(&self, t: TokRef, len: usize) -> Vec<Value> {
        let mut frame = vec![Value::Void; len];
        let mut cur = t.id;
        while cur != ROOT.id {
            let tok = &self.tokens[cur as usize];
            let cond = &self.joins[tok.join()].cond;
            if cond.out_len > cond.base && cond.out_len <= len {
                frame[cond.base] = self.fact_of(tok).map_or(Value::Void, Value::Fact);
                frame[cond.base + 1..cond.out_len].clone_from_slice(self.own(tok));
            }
            cur = tok.parent;
        }
        frame
    }

    /// The left slots a join reads, gathered from the token chain into
    /// `env` in one walk up it. `env` is `cond.base` long afterwards; slots
    /// the join does not read may hold anything, as nothing reads them.
    pub fn fill_left(&self, cond: &Condition, t: TokRef, env: &mut Vec<Value>) {
        self.fill_slots(cond.base, &cond.needs, t, env);
    }

    /// As [`Network::fill_left`], for the given slots (ascending) only.
    pub fn fill_slots(&self, base: usize, needs: &[usize], t: TokRef, env: &mut Vec<Value>) {
        if env.len() < base {
            env.resize(base, Value::Void);
        } else {
            env.truncate(base);
        }
        let mut i = needs.len();
        let mut cur = t.id;
        while i > 0 && cur != ROOT.id {
            let tok = &self.tokens[cur as usize];
            let join = &self.joins[tok.join()];
            let (base, out_len) = (join.base as usize, join.out_len as usize);
            // Slots grow down the chain: the ones at or above this token's
            // base are its own, or bound nowhere.
            while i > 0 && needs[i - 1] >= base {
                let slot = needs[i - 1];
                env[slot] = if slot >= out_len {
                    Value::Void
                } else if slot == base {
                    self.fact_of(tok).map_or(Value::Void, Value::Fact)
                } else {
                    self.own(tok)[slot - base - 1].clone()
                };
                i -= 1;
            }
            cur = tok.parent;
        }
        for &slot in &needs[..i] {
            env[slot] = Value::Void;
        }
    }

    /// The fact ids (or None for not/exists/top) of a token, first join first.
    pub fn basis(&self, t: TokRef) -> Vec<Option<u64>> {
        let mut out = Vec::new();
        let mut cur = t.id;
        while cur != ROOT.id {
            let tok = &self.tokens[cur as usize];
            let kind = self.joins[tok.join()].cond.kind;
            out.push(if kind == CondKind::Positive {
                self.fact_of(tok)
            } else {
                None
            });
            cur = tok.parent;
        }
        out.reverse();
        out
    }
}

/// The key of a bucket: a hash of the given elements' values, in order.
/// Memories are bucketed by the hash alone; a collision only adds
/// candidates, which the join's own tests (they still hold every equality
/// a key stands for) turn away.
pub fn elems_key(elems: &[usize], values: &[Value]) -> u64 {
    let mut h = FxHasher::default();
    for &e in elems {
        values[e].hash(&mut h);
    }
    h.finish()
}

/// Whether a reference names a live token (not a freed or reused slot).
pub fn is_live_in(tokens: &[Token], t: TokRef) -> bool {
    let tok = &tokens[t.id as usize];
    tok.alive() && tok.gen == t.gen
}

/// Drop stale references once a list has doubled since its last cleaning.
fn compact_if_due(list: &mut Vec<TokRef>, tokens: &[Token]) {
    let n = list.len();
    if n >= 64 && n.is_power_of_two() {
        list.retain(|t| {
            let tok = &tokens[t.id as usize];
            tok.alive() && tok.gen == t.gen
        });
    }
}

#[cfg(test)]
impl Network {
    /// Every live token is linked once under its parent and its fact, and
    /// the lists hold nothing else.
    pub fn check_lists(&self) {
        let live = |id: u32| self.tokens[id as usize].alive();
        let mut seen_child = vec![0u32; self.tokens.len()];
        let mut seen_fact = vec![0u32; self.tokens.len()];
        for (id, tok) in self.tokens.iter().enumerate().skip(1) {
            if !tok.alive() {
                continue;
            }
            let mut prev = NONE;
            let mut c = tok.first_child;
            while c != NONE {
                assert!(live(c), "a dead token in a child list");
                assert_eq!(self.tokens[c as usize].parent as usize, id);
                assert_eq!(self.tokens[c as usize].prev_sibling, prev);
                seen_child[c as usize] += 1;
                prev = c;
                c = self.tokens[c as usize].next_sibling;
            }
            assert_eq!(tok.last_child, prev);
        }
        for &(first, last) in self.fact_tokens.values() {
            let mut prev = NONE;
            let mut c = first;
            while c != NONE {
                assert!(live(c), "a dead token in a fact list");
                assert_eq!(self.tokens[c as usize].prev_of_fact, prev);
                seen_fact[c as usize] += 1;
                prev = c;
                c = self.tokens[c as usize].next_of_fact;
            }
            assert_eq!(last, prev);
        }
        for (id, tok) in self.tokens.iter().enumerate().skip(1) {
            if tok.alive() {
                assert_eq!(seen_child[id], u32::from(tok.parent != ROOT.id));
                assert_eq!(seen_fact[id], u32::from(self.fact_of(tok).is_some()));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn agenda_keys_pack_and_unpack_over_the_whole_salience_range() {
        for key in [
            (-10000, 0),
            (0, 1),
            (10000, (1 << CREATED_BITS) - 1),
            (-3, 12345),
        ] {
            let packed = pack_activation(key).expect("in range");
            assert!(packed < FIRST_IN_MORE);
            assert_eq!(unpack_activation(packed), key);
        }
        assert_eq!(pack_activation((10001, 1)), None);
        assert_eq!(pack_activation((0, 1 << CREATED_BITS)), None);
    }

    /// A key too large to pack is kept first among the others, and the
    /// token's activations come back in the order they were added.
    #[test]
    fn activations_too_large_to_pack_keep_their_order() {
        let mut net = Network::new();
        let top = Condition::top_at(0);
        let (j, _) = net.join(None, &top, None);
        let t = net.new_token(ROOT, j, None);
        let big = (5, 1 << CREATED_BITS);
        for (keys, removed) in [
            (vec![big, (1, 2), (3, 4)], Some((1, 2))),
            (vec![(1, 2), big, (3, 4)], Some((1, 2))),
            (vec![(1, 2), big], Some(big)),
            (vec![big], None),
        ] {
            for &k in &keys {
                net.add_activation(t, k);
            }
            let mut expected = keys.clone();
            if let Some(r) = removed {
                net.remove_activation(t, r);
                expected.retain(|&k| k != r);
            }
            let (first, more) = net.take_activations(t);
            let got: Vec<AgendaKey> = first
                .into_iter()
                .chain(more.into_iter().flatten())
                .collect();
            assert_eq!(got, expected, "{keys:?} less {removed:?}");
            assert_eq!(net.take_activations(t), (None, None));
        }
    }
}
