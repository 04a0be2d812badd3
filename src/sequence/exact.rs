//! The exact solver (`--algorithm exact`): proves the best feasible FF.
//!
//! For a feasible sequence FF = constant + w_b·B(s₁) + Σᵢ pair(sᵢ₋₁, sᵢ) (see
//! [`Problem::pair`]): B depends on the first component only, every other term on a
//! consecutive pair. So the best completion of a prefix depends only on the *set* of
//! components placed, which is precedence-closed (an order ideal), and on the last one.
//! The solver is a forward dynamic programme over (ideal, last) states, layer by layer
//! (|ideal| = 1 … n), merging the states that meet (dominance: of two prefixes with the
//! same set and the same last component only the better can matter; last components
//! with the same futures share a class, [`Bounds::last_class`]), with branch and bound:
//! a state is dropped when its score plus an admissible upper bound on what the
//! remaining components can still add falls below what is needed. The bound is a
//! Lagrangian in-edge relaxation refined by the runs precedence forces on each
//! (direction, tool) label ([`HybridBound`]); a state's children are bounded from its
//! terms, looking up again only what the placed components change. (Two weaker bounds
//! that used to be taken with it, the best in-edges without multipliers and the
//! direction and tool run counts, were the least in under 2 % of states and cost a
//! fifth of the time.)
//!
//! It runs in two modes. First every sequence is searched, keeping each state that can
//! still reach the incumbent's score (the optimizer's best, passed in), so ties (within
//! 1e-9 of the optimum) are counted through the merged states — exact because no
//! optimal path is pruned. When that needs more than `tie_states` states, the search
//! restarts over canonical sequences only: every run of one label is closed as soon as
//! it can be ([`Bounds::close`]; some optimal sequence is canonical), and, since every
//! score lies on a lattice ([`lattice_step`]), only states that can beat the incumbent by
//! a whole step are kept. That proves the same optimum with far fewer states (a tenth on
//! generated 30-part products) but counts no ties. At `max_states` the solver stops
//! before allocating more and reports the incumbent, `proven: false`, and the best bound
//! over the states it had not finished.

use std::collections::hash_map::Entry;

use rustc_hash::FxHashMap;

use super::bound::{all_of, labels, HybridBound, Prepared};
use super::evolution::{Budget, Unlimited};
use super::fitness::Problem;
use super::operators::kahn;

/// Limits of the exact solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExactConfig {
    /// Most (ideal, last) states kept over all layers: about 40 bytes each once finished,
    /// about 100 on the frontier with its hash index; the default of 20 million stays
    /// within 4 GB.
    pub max_states: usize,
    /// Most states the first search, which counts ties, may create before the canonical
    /// search (no tie count, far fewer states) takes over.
    pub tie_states: usize,
}

impl Default for ExactConfig {
    fn default() -> Self {
        ExactConfig {
            max_states: 20_000_000,
            tie_states: 200_000,
        }
    }
}

/// What the exact solver found.
#[derive(Debug, Clone, PartialEq)]
pub struct ExactResult {
    /// An optimal sequence when proven, else the best known (incumbent or found).
    pub sequence: Option<Vec<usize>>,
    /// FF of `sequence` (−∞ when there is none).
    pub fitness: f64,
    pub proven: bool,
    /// An upper bound on the best feasible FF (equals `fitness` when proven).
    pub bound: f64,
    /// How many feasible sequences reach the optimum (when proven).
    pub ties: Option<u64>,
    /// States created.
    pub states: usize,
    /// Why it stopped short, when it did.
    pub gave_up: Option<String>,
}

const EPS: f64 = 1e-9;

struct Bounds {
    hybrid: HybridBound,
    /// Components each one has a stability pair to (as `from`), and from (as `to`).
    sm_out: Vec<u128>,
    sm_in: Vec<u128>,
    /// The components of each (direction, tool) label.
    label_mask: Vec<u128>,
    /// Components with no successor and no stability pair: a run of only these
    /// unlocks nothing and gains nothing ([`Bounds::deferrable`]).
    idle_leaves: u128,
    /// Components with no stability pair to any other (as `from`).
    no_sm_out: u128,
    /// Every component.
    full: u128,
    /// (direction, tool class) of each component, as one number.
    dir_tool: Vec<u16>,
    n: usize,
}

impl Bounds {
    fn new(p: &Problem) -> Bounds {
        let n = p.n;
        // descendants[c]: components that must come after c (transitively).
        let mut desc = vec![0u128; n];
        let order = topological(p);
        for &c in order.iter().rev() {
            for &s in &p.succs[c] {
                desc[c] |= desc[s] | (1u128 << s);
            }
        }
        let (dir_tool, labels) = labels(p);
        let has_pair = |a: usize, b: usize| p.stab[a * n + b] > 0;
        let mask_of = |keep: &dyn Fn(usize) -> bool| {
            (0..n).filter(|&c| keep(c)).fold(0u128, |m, c| m | 1 << c)
        };
        Bounds {
            hybrid: HybridBound::new(p, &desc, &order),
            sm_out: (0..n).map(|a| mask_of(&|b| has_pair(a, b))).collect(),
            sm_in: (0..n).map(|b| mask_of(&|a| has_pair(a, b))).collect(),
            label_mask: (0..labels)
                .map(|l| mask_of(&|c| usize::from(dir_tool[c]) == l))
                .collect(),
            full: all_of(n),
            idle_leaves: mask_of(&|c| {
                p.succs[c].is_empty() && (0..n).all(|q| !has_pair(c, q) && !has_pair(q, c))
            }),
            no_sm_out: mask_of(&|c| (0..n).all(|q| !has_pair(c, q))),
            dir_tool,
            n,
        }
    }

    /// The dominance class of a state's last component: two states with the same ideal
    /// whose last components share direction and tool, and have no stability pair to any
    /// remaining component, have the same futures (every pair score to come is equal),
    /// so they merge. A last component with such a pair is a class of its own.
    fn last_class(&self, last: usize, rest: u128) -> u16 {
        if self.sm_out[last] & rest != 0 {
            last as u16
        } else {
            self.n as u16 + self.dir_tool[last]
        }
    }

    /// Closes the run of `tail`'s label after the prefix `set` (which holds `tail`):
    /// places, while one exists, a component m of that label that may come next and has
    /// no stability pair with anything still to place, provided `tail` has none towards
    /// what is still to place either, but for one towards m itself; `placed` sees each.
    ///
    /// Why this loses no optimum: take a best completion x₁ x₂ … of the prefix in which
    /// such an m sits at x_j, j > 1, and move m to the front. Front: (tail, x₁) becomes
    /// (tail, m)(m, x₁), the same label changes since m has tail's label, and no
    /// stability term is lost (tail has none towards x₁ ≠ m), one maybe gained. Old place:
    /// (x_{j−1}, m)(m, x_{j+1}) becomes (x_{j−1}, x_{j+1}), no more changes by the
    /// triangle inequality of the change count, no stability lost (m has none), some
    /// maybe gained. Precedence holds (m was ready, its successors come later anyway).
    /// So some optimal sequence is canonical: every run closed.
    fn close(
        &self,
        mut set: u128,
        mut tail: usize,
        pred_mask: &[u128],
        mut placed: impl FnMut(usize),
    ) -> (u128, usize) {
        let label = usize::from(self.dir_tool[tail]);
        loop {
            let rest = self.full & !set;
            let tail_pairs = self.sm_out[tail] & rest;
            if tail_pairs & tail_pairs.wrapping_sub(1) != 0 {
                break;
            }
            // With one pair out of `tail`, only its partner may go next.
            let partner = if tail_pairs == 0 {
                u128::MAX
            } else {
                tail_pairs
            };
            let mut cands = self.label_mask[label] & rest & partner;
            let mut next = None;
            while cands != 0 {
                let c = cands.trailing_zeros() as usize;
                cands &= cands - 1;
                if pred_mask[c] & !set == 0 && (self.sm_in[c] | self.sm_out[c]) & rest == 0 {
                    next = Some(c);
                    break;
                }
            }
            let Some(c) = next else { break };
            set |= 1 << c;
            tail = c;
            placed(c);
        }
        (set, tail)
    }

    /// Whether the run just placed (`placed`, entered after a non-empty prefix, leaving
    /// `rest`) can wait: it holds only idle leaves, and a component of its label with no
    /// stability pair out remains. Some optimal canonical sequence has no such run:
    /// move the run's components to the first later point where [`Bounds::close`] would
    /// take them (at the latest right after that component). Removing the run costs no
    /// change (triangle inequality) and no stability term (they have none); appending them
    /// to a run of their label costs nothing; they are leaves, so nothing else moves, and
    /// they were ready. The first component keeps its place (B is not at stake).
    fn deferrable(&self, placed: u128, rest: u128, label: usize) -> bool {
        placed & !self.idle_leaves == 0 && self.label_mask[label] & rest & self.no_sm_out != 0
    }

    /// Admissible bound on the pair score still to gain from state (set, last).
    fn remaining(&self, rest: u128, last: usize) -> f64 {
        self.hybrid.bound(rest, last)
    }
}

/// A deterministic topological order (the newest ready component first).
fn topological(p: &Problem) -> Vec<usize> {
    kahn(p, |ready| ready.len() - 1)
}

/// How the layered search treats sequences that tie.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Mode {
    /// Every sequence: keep each state that can still reach the incumbent's score, so
    /// every optimal sequence is found and the ties are counted.
    AllTies,
    /// Canonical sequences only (runs closed, see [`Bounds::close`]), keeping only the
    /// states that can still beat the incumbent by one lattice step: far fewer states,
    /// the same optimum, no tie count.
    Canonical,
}

/// The states of one size |ideal|: filled while smaller layers are expanded, then
/// expanded in turn.
struct Layer {
    set: Vec<u128>,
    last: Vec<u16>,
    score: Vec<f64>,
    count: Vec<u64>,
    /// The state this one is best reached from: (its layer, its index); `NO_PARENT`
    /// for a first state.
    parent: Vec<(u8, u32)>,
    /// The component that transition placed (before its run was closed).
    entry: Vec<u16>,
    /// The admissible bound on what the state can still gain, as computed when it was
    /// kept (it depends on the set and the last component's class only), so that the
    /// bound of a whole frontier costs no more bound computations.
    bound: Vec<f64>,
    index: FxHashMap<(u128, u16), u32>,
}

const NO_PARENT: (u8, u32) = (u8::MAX, u32::MAX);

impl Layer {
    fn new() -> Layer {
        Layer {
            set: Vec::new(),
            last: Vec::new(),
            score: Vec::new(),
            count: Vec::new(),
            parent: Vec::new(),
            entry: Vec::new(),
            bound: Vec::new(),
            index: FxHashMap::default(),
        }
    }

    fn len(&self) -> usize {
        self.score.len()
    }
}

/// A proposed state: the set placed, its last component, the score so far, how many
/// best paths reach it, where from, and the component that entered.
struct Arrival {
    set: u128,
    tail: usize,
    score: f64,
    count: u64,
    parent: (u8, u32),
    entry: usize,
}

/// Why [`Search::offer`] could not keep a state: the search is out of states or of
/// time, and ends with the bound of what it kept.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Halt {
    States,
    Time,
}

/// What one layered search ended with.
enum Outcome {
    /// Searched to the end: the best sequence found that the pruning let through (none
    /// when nothing beats or, with [`Mode::AllTies`], reaches the incumbent) and, with
    /// [`Mode::AllTies`], how many sequences tie with it.
    Finished {
        best: Option<(Vec<usize>, Option<u64>)>,
        states: usize,
    },
    /// Reached the state limit: an upper bound on every sequence not yet ruled out.
    Limit { bound: f64, states: usize },
}

/// The layered branch and bound of the module doc, with every state created in
/// `mode`, pruned against `target` (an additive score), and at most `max_states`.
struct Search<'a> {
    p: &'a Problem,
    bounds: &'a Bounds,
    pred_mask: &'a [u128],
    mode: Mode,
    /// A state is kept when its bound reaches this.
    needed: f64,
    max_states: usize,
    states: usize,
    budget: &'a dyn Budget,
    /// Set when the search stopped because `budget` ran out.
    timed_out: bool,
}

impl Search<'_> {
    /// Adds `a` to its layer, merging with the state of the same (set, class); `Err`
    /// at the state limit. `layers[0]` is the layer of size `first + 1`; `parent` is
    /// the prepared bound terms of the state `a` comes from, if any.
    fn offer(
        &mut self,
        layers: &mut [Layer],
        first: usize,
        a: Arrival,
        parent: Option<&Prepared>,
    ) -> Result<(), Halt> {
        let rest = self.bounds.full & !a.set;
        let layer = &mut layers[a.set.count_ones() as usize - 1 - first];
        match layer
            .index
            .entry((a.set, self.bounds.last_class(a.tail, rest)))
        {
            Entry::Occupied(e) => {
                // The state's last component must be the one its best path ends with
                // (the class may hold several).
                let j = *e.get() as usize;
                if a.score > layer.score[j] + EPS {
                    layer.count[j] = a.count;
                } else if a.score >= layer.score[j] - EPS {
                    layer.count[j] = layer.count[j].saturating_add(a.count);
                }
                if a.score > layer.score[j] {
                    layer.score[j] = a.score;
                    layer.last[j] = a.tail as u16;
                    layer.parent[j] = a.parent;
                    layer.entry[j] = a.entry as u16;
                }
            }
            Entry::Vacant(e) => {
                // The bound depends on (set, class) only: a state kept already needs none.
                let bound = match parent {
                    Some(prepared) => self.bounds.hybrid.child(prepared, rest, a.tail),
                    None => self.bounds.remaining(rest, a.tail),
                };
                if a.score + bound < self.needed {
                    return Ok(());
                }
                if self.states >= self.max_states {
                    return Err(Halt::States);
                }
                if self.states.is_multiple_of(4096) && self.budget.exhausted() {
                    self.timed_out = true;
                    return Err(Halt::Time);
                }
                self.states += 1;
                e.insert(layer.score.len() as u32);
                layer.set.push(a.set);
                layer.last.push(a.tail as u16);
                layer.score.push(a.score);
                layer.count.push(a.count);
                layer.parent.push(a.parent);
                layer.entry.push(a.entry as u16);
                layer.bound.push(bound);
            }
        }
        Ok(())
    }

    /// Places `c` after the prefix `set` and, in canonical mode, closes its run: the new
    /// set, its last component, and the pair scores within the closed run (a stability
    /// pair the closure completes).
    fn extend(&self, set: u128, c: usize, mut placed: impl FnMut(usize)) -> (u128, usize, f64) {
        let set = set | 1 << c;
        match self.mode {
            Mode::AllTies => (set, c, 0.0),
            Mode::Canonical => {
                let (mut prev, mut gain) = (c, 0.0);
                let (set, tail) = self.bounds.close(set, c, self.pred_mask, |x| {
                    gain += self.p.pair(prev, x);
                    prev = x;
                    placed(x);
                });
                (set, tail, gain)
            }
        }
    }

    /// The best bound over the states not yet expanded (the frontier), in additive
    /// units: every sequence not ruled out passes through one of them (or through the
    /// parent of the one not kept), and each state's bound is admissible.
    fn frontier_bound(&self, frontier: &[&Layer]) -> f64 {
        frontier
            .iter()
            .flat_map(|l| (0..l.len()).map(|k| l.score[k] + l.bound[k]))
            .fold(f64::NEG_INFINITY, f64::max)
    }

    fn limit(&self, bound: f64) -> Outcome {
        Outcome::Limit {
            bound,
            states: self.states,
        }
    }

    /// The best bound over every first state (each start component, its run closed).
    fn first_states_bound(&self) -> f64 {
        (0..self.p.n)
            .filter(|&c| self.pred_mask[c] == 0)
            .map(|c| {
                let (set, tail, gain) = self.extend(0, c, |_| {});
                self.p.constant()
                    + self.p.first(c)
                    + gain
                    + self.bounds.remaining(self.bounds.full & !set, tail)
            })
            .fold(f64::NEG_INFINITY, f64::max)
    }

    fn run(&mut self) -> Outcome {
        let n = self.p.n;
        let mut layers: Vec<Layer> = (0..n).map(|_| Layer::new()).collect();
        let constant = self.p.constant();
        for c in 0..n {
            if self.pred_mask[c] != 0 {
                continue;
            }
            let (set, tail, gain) = self.extend(0, c, |_| {});
            let arrival = Arrival {
                set,
                tail,
                score: constant + self.p.first(c) + gain,
                count: 1,
                parent: NO_PARENT,
                entry: c,
            };
            if self.offer(&mut layers, 0, arrival, None).is_err() {
                // The first states not kept have no parent to stand for them.
                let kept = self.frontier_bound(&layers.iter().collect::<Vec<_>>());
                return self.limit(kept.max(self.first_states_bound()));
            }
        }
        for depth in 0..n - 1 {
            let (done, todo) = layers.split_at_mut(depth + 1);
            let cur = &mut done[depth];
            // Every arrival to this layer came from a smaller one.
            cur.index = FxHashMap::default();
            let mut prepared = Prepared::default();
            for k in 0..cur.len() {
                // Most expansions create no state (their children are pruned), so the
                // budget is asked here too, not only when a state is kept.
                if k.is_multiple_of(256) && self.budget.exhausted() {
                    self.timed_out = true;
                    let frontier: Vec<&Layer> = std::iter::once(&*cur).chain(todo.iter()).collect();
                    return self.limit(self.frontier_bound(&frontier));
                }
                let (set, last) = (cur.set[k], cur.last[k] as usize);
                let (g, count) = (cur.score[k], cur.count[k]);
                self.bounds
                    .hybrid
                    .prepare(self.bounds.full & !set, last, &mut prepared);
                let mut avail = self.bounds.full & !set;
                while avail != 0 {
                    let c = avail.trailing_zeros() as usize;
                    avail &= avail - 1;
                    if self.pred_mask[c] & !set != 0 {
                        continue;
                    }
                    let (nset, tail, gain) = self.extend(set, c, |_| {});
                    if self.mode == Mode::Canonical
                        && self.bounds.deferrable(
                            nset & !set,
                            self.bounds.full & !nset,
                            usize::from(self.bounds.dir_tool[c]),
                        )
                    {
                        continue;
                    }
                    let arrival = Arrival {
                        set: nset,
                        tail,
                        score: g + self.p.pair(last, c) + gain,
                        count,
                        parent: (depth as u8, k as u32),
                        entry: c,
                    };
                    if self
                        .offer(todo, depth + 1, arrival, Some(&prepared))
                        .is_err()
                    {
                        let frontier: Vec<&Layer> =
                            std::iter::once(&*cur).chain(todo.iter()).collect();
                        return self.limit(self.frontier_bound(&frontier));
                    }
                }
            }
            cur.set = Vec::new();
        }
        let last = &layers[n - 1];
        let Some(b) =
            (0..last.len()).reduce(|b, k| if last.score[k] > last.score[b] { k } else { b })
        else {
            return Outcome::Finished {
                best: None,
                states: self.states,
            };
        };
        let ties = (self.mode == Mode::AllTies).then(|| {
            let top = last.score[b];
            (0..last.len())
                .filter(|&k| last.score[k] >= top - EPS)
                .fold(0u64, |t, k| t.saturating_add(last.count[k]))
        });
        // The entries from the last state back to a first one, then replayed forwards
        // (each run's closure is a function of the prefix).
        let mut entries = Vec::new();
        let (mut layer, mut k) = (n - 1, b);
        loop {
            entries.push(layers[layer].entry[k] as usize);
            let (pl, pk) = layers[layer].parent[k];
            if (pl, pk) == NO_PARENT {
                break;
            }
            (layer, k) = (pl as usize, pk as usize);
        }
        let mut seq = Vec::with_capacity(n);
        let mut set = 0u128;
        for &c in entries.iter().rev() {
            seq.push(c);
            (set, _, _) = self.extend(set, c, |x| seq.push(x));
        }
        debug_assert_eq!(set, self.bounds.full);
        Outcome::Finished {
            best: Some((seq, ties)),
            states: self.states,
        }
    }
}
/// Proves the best feasible FF of `p`, pruning with `incumbent` (a feasible sequence,
/// e.g. the optimizer's answer; the better the incumbent, the fewer states). It first
/// searches every sequence, counting ties, within a small budget; when that is not
/// enough it searches canonical sequences only, which proves the same optimum with far
/// fewer states but cannot count ties.
pub fn solve(p: &Problem, incumbent: Option<&[usize]>, cfg: &ExactConfig) -> ExactResult {
    solve_within(p, incumbent, cfg, &Unlimited)
}

/// [`solve`] that also stops, with the best bound so far, when `budget` runs out.
pub fn solve_within(
    p: &Problem,
    incumbent: Option<&[usize]>,
    cfg: &ExactConfig,
    budget: &dyn Budget,
) -> ExactResult {
    let n = p.n;
    let inc_seq = incumbent
        .filter(|s| s.len() == n && p.is_feasible(s))
        .map(<[usize]>::to_vec);
    let inc_fit = inc_seq.as_ref().map_or(f64::NEG_INFINITY, |s| p.fitness(s));
    if n > 128 {
        return ExactResult {
            sequence: inc_seq,
            fitness: inc_fit,
            proven: false,
            // The trivial bound: every term of Eq. 8 at its best (kept finite for JSON).
            bound: {
                let w = &p.weights;
                w.direction + w.tool + w.base + w.stability + 1.0
            },
            ties: None,
            states: 0,
            gave_up: Some(format!(
                "the exact solver handles up to 128 components; this product has {n}"
            )),
        };
    }
    let bounds = Bounds::new(p);
    // Work in the additive score; `target` is the incumbent's.
    let target = inc_seq
        .as_ref()
        .map_or(f64::NEG_INFINITY, |s| p.additive_score(s));
    let pred_mask: Vec<u128> = p
        .preds
        .iter()
        .map(|ps| ps.iter().fold(0u128, |m, &q| m | 1 << q))
        .collect();
    let step = lattice_step(p);
    let search = |mode: Mode, max_states: usize| {
        let needed = match mode {
            Mode::AllTies => target - EPS,
            Mode::Canonical => target + (step - EPS).max(EPS),
        };
        let mut search = Search {
            p,
            bounds: &bounds,
            pred_mask: &pred_mask,
            mode,
            needed,
            max_states,
            states: 0,
            budget,
            timed_out: false,
        };
        let outcome = search.run();
        (outcome, search.timed_out)
    };
    let mut spent = 0;
    let (mut outcome, mut timed_out) = search(Mode::AllTies, cfg.max_states.min(cfg.tie_states));
    if let (Outcome::Limit { states, .. }, false) = (&outcome, timed_out) {
        spent = *states;
        (outcome, timed_out) = search(Mode::Canonical, cfg.max_states);
    }
    match outcome {
        Outcome::Finished {
            best: Some((seq, ties)),
            states,
        } => {
            let fitness = p.fitness(&seq);
            ExactResult {
                sequence: Some(seq),
                fitness,
                proven: true,
                bound: fitness,
                ties,
                states: spent + states,
                gave_up: None,
            }
        }
        // Everything was pruned: nothing beats the incumbent.
        Outcome::Finished { best: None, states } => ExactResult {
            fitness: inc_fit,
            bound: inc_fit,
            proven: inc_seq.is_some(),
            sequence: inc_seq,
            ties: None,
            states: spent + states,
            gave_up: None,
        },
        Outcome::Limit { bound, states } => ExactResult {
            sequence: inc_seq,
            fitness: inc_fit,
            proven: false,
            bound: bound.max(inc_fit),
            ties: None,
            states: spent + states,
            gave_up: Some(if timed_out {
                "stopped at the time limit (--time-limit)".to_string()
            } else {
                format!(
                    "stopped at the state limit ({} states, --exact-limit)",
                    cfg.max_states
                )
            }),
        },
    }
}

/// The step of the lattice every additive score lies on (scores differ by whole
/// multiples of it), or 0 when the weights admit none: then "beats the incumbent"
/// can be asked as "reaches the incumbent plus one step". With the default weights
/// and n components it is 0.05/(n − 1).
fn lattice_step(p: &Problem) -> f64 {
    let mut values: Vec<f64> = (0..p.n)
        .flat_map(|a| (0..p.n).map(move |b| (a, b)))
        .filter(|&(a, b)| a != b)
        .map(|(a, b)| p.pair(a, b))
        .chain([p.weights.base])
        .map(f64::abs)
        .filter(|&v| v > 1e-12)
        .collect();
    values.sort_by(f64::total_cmp);
    values.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    let Some(&smallest) = values.first() else {
        return 0.0;
    };
    (1..=64)
        .map(|k| smallest / f64::from(k))
        .find(|&step| {
            values.iter().all(|&v| {
                let q = v / step;
                (q - q.round()).abs() < 1e-9 * q.max(1.0)
            })
        })
        .unwrap_or(0.0)
}

/// The best FF of any permutation that violates precedence, for products of up to
/// `max_n` components (`None` above that): a DP over all subsets × last × FV, where FV
/// grows by the predecessors of the added component not yet placed. Violation counts
/// above a cap K are not tracked; they cannot matter once max X + n/(n+K+1) is below the
/// best found, which is checked (else `None`).
pub fn best_infeasible(p: &Problem, max_n: usize) -> Option<f64> {
    let n = p.n;
    if n > max_n || !(2..=20).contains(&n) {
        return None;
    }
    let cap = 24usize;
    let nn = n as f64;
    let width = cap + 1;
    let size = (1usize << n) * n * width;
    let mut dp = vec![f64::NEG_INFINITY; size];
    let at = |set: usize, last: usize, fv: usize| (set * n + last) * width + fv;
    let pred_mask: Vec<usize> = p
        .preds
        .iter()
        .map(|ps| ps.iter().fold(0usize, |m, &q| m | 1 << q))
        .collect();
    let base = p.weights.direction + p.weights.tool;
    for c in 0..n {
        let fv = pred_mask[c].count_ones() as usize;
        if fv <= cap {
            dp[at(1 << c, c, fv)] = base + p.first(c);
        }
    }
    for set in 1usize..(1 << n) {
        for last in 0..n {
            if set >> last & 1 == 0 {
                continue;
            }
            for fv in 0..=cap {
                let v = dp[at(set, last, fv)];
                if v == f64::NEG_INFINITY {
                    continue;
                }
                let mut avail = !set & ((1 << n) - 1);
                while avail != 0 {
                    let c = avail.trailing_zeros() as usize;
                    avail &= avail - 1;
                    let nfv = fv + (pred_mask[c] & !set).count_ones() as usize;
                    if nfv > cap {
                        continue;
                    }
                    let slot = at(set | 1 << c, c, nfv);
                    let nv = v + p.pair(last, c);
                    if nv > dp[slot] {
                        dp[slot] = nv;
                    }
                }
            }
        }
    }
    let full = (1usize << n) - 1;
    let mut best = f64::NEG_INFINITY;
    for last in 0..n {
        for fv in 1..=cap {
            let v = dp[at(full, last, fv)];
            if v > f64::NEG_INFINITY {
                best = best.max(v + nn / (nn + fv as f64));
            }
        }
    }
    let w = &p.weights;
    let max_x = w.direction + w.tool + w.base + w.stability;
    (max_x + nn / (nn + (cap + 1) as f64) < best).then_some(best)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::product::{Component, Direction, Kind, Product, Stability, StabilityPair, Weights};
    use crate::sequence::fitness::tests::paper14;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Every permutation of 0..n, by Heap's algorithm.
    fn for_each_permutation(n: usize, mut f: impl FnMut(&[usize])) {
        let mut a: Vec<usize> = (0..n).collect();
        let mut c = vec![0; n];
        f(&a);
        let mut i = 0;
        while i < n {
            if c[i] < i {
                if i % 2 == 0 {
                    a.swap(0, i);
                } else {
                    a.swap(c[i], i);
                }
                f(&a);
                c[i] += 1;
                i = 0;
            } else {
                c[i] = 0;
                i += 1;
            }
        }
    }

    fn random_product(n: usize, rng: &mut impl Rng) -> Product {
        random_product_with(n, rng, 3, 3, 0.2)
    }

    /// `labels` directions and `tools` tools drawn at random; each ordered pair is a
    /// stability pair with probability `sm`.
    fn random_product_with(
        n: usize,
        rng: &mut impl Rng,
        labels: usize,
        tools: u32,
        sm: f64,
    ) -> Product {
        let mut components = Vec::new();
        for id in 1..=n as u32 {
            let after: Vec<u32> = (1..id).filter(|_| rng.gen_bool(0.25)).collect();
            components.push(Component {
                id,
                name: format!("c{id}"),
                kind: Kind::FunctionalPart,
                count: 1,
                direction: Direction::ALL[rng.gen_range(0..labels)],
                tool: rng.gen_range(1..=tools),
                after,
                contacts: vec![],
                thread: false,
                requirement: crate::product::Requirement::None,
            });
        }
        let mut stability = Vec::new();
        for a in 1..=n as u32 {
            for b in 1..=n as u32 {
                if a != b && rng.gen_bool(sm) {
                    let kind = if rng.gen() {
                        Stability::Stable
                    } else {
                        Stability::Conditional
                    };
                    stability.push(StabilityPair {
                        from: a,
                        to: b,
                        kind,
                    });
                }
            }
        }
        // A random base may have predecessors: the solver must handle B = 0 too.
        Product {
            allow_base_predecessors: true,
            name: "random".into(),
            base: rng.gen_range(1..=n as u32),
            weights: Weights::default(),
            components,
            stability,
        }
    }

    #[test]
    fn exact_equals_brute_force_on_small_random_products() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for trial in 0..150 {
            let n = rng.gen_range(1..=8);
            let product = random_product(n, &mut rng);
            product.validate().unwrap();
            let p = Problem::new(&product);
            let mut best = f64::NEG_INFINITY;
            let mut ties = 0u64;
            for_each_permutation(n, |s| {
                if p.is_feasible(s) {
                    let f = p.fitness(s);
                    if f > best + EPS {
                        best = f;
                        ties = 1;
                    } else if f >= best - EPS {
                        ties += 1;
                    }
                }
            });
            // Without an incumbent, and with a (feasible, not optimal) one.
            let plain = solve(&p, None, &ExactConfig::default());
            assert!(plain.proven, "trial {trial}");
            assert!(
                (plain.fitness - best).abs() < 1e-9,
                "trial {trial}: {} vs {best}",
                plain.fitness
            );
            assert_eq!(plain.ties, Some(ties), "trial {trial}");
            let inc = topological(&p);
            let pruned = solve(&p, Some(&inc), &ExactConfig::default());
            assert!((pruned.fitness - best).abs() < 1e-9, "trial {trial}");
            if let Some(t) = pruned.ties {
                assert_eq!(t, ties, "trial {trial}");
            }
            let seq = pruned.sequence.unwrap();
            assert!(p.is_feasible(&seq));
            // With an optimal incumbent the bound prunes hardest; ties must survive.
            let tight = solve(&p, plain.sequence.as_deref(), &ExactConfig::default());
            assert!(tight.proven);
            assert!((tight.fitness - best).abs() < 1e-9, "trial {trial}");
            assert_eq!(tight.ties, Some(ties), "trial {trial}");
        }
    }

    /// The brute-force optimum of `p` (feasible sequences only).
    fn brute_force(p: &Problem) -> f64 {
        let mut best = f64::NEG_INFINITY;
        for_each_permutation(p.n, |s| {
            if p.is_feasible(s) {
                best = best.max(p.fitness(s));
            }
        });
        best
    }

    const CANONICAL: ExactConfig = ExactConfig {
        max_states: 20_000_000,
        tie_states: 0,
    };

    #[test]
    fn canonical_search_equals_brute_force() {
        // Few labels and sparse stability pairs, so that runs close often, and the
        // usual mix; default weights (a lattice) and weights without one.
        let mut rng = ChaCha8Rng::seed_from_u64(23);
        for trial in 0..240 {
            let n = if trial < 24 { 9 } else { rng.gen_range(1..=8) };
            let mut product = match trial % 3 {
                0 => random_product_with(n, &mut rng, 2, 2, 0.05),
                1 => random_product_with(n, &mut rng, 2, 3, 0.15),
                _ => random_product(n, &mut rng),
            };
            if trial % 4 == 3 {
                product.weights = Weights {
                    direction: 0.3141,
                    tool: 0.2718,
                    base: 0.1414,
                    stability: 0.5772,
                };
            }
            product.validate().unwrap();
            let p = Problem::new(&product);
            let best = brute_force(&p);
            for incumbent in [None, Some(topological(&p))] {
                let r = solve(&p, incumbent.as_deref(), &CANONICAL);
                assert!(r.proven, "trial {trial}");
                assert_eq!(r.ties, None, "a canonical search counts no ties");
                assert!(
                    (r.fitness - best).abs() < 1e-9,
                    "trial {trial}: {} vs {best}",
                    r.fitness
                );
                let seq = r.sequence.expect("a sequence");
                assert!(p.is_feasible(&seq), "trial {trial}");
                assert!((p.fitness(&seq) - best).abs() < 1e-9, "trial {trial}");
            }
        }
    }

    #[test]
    fn the_lattice_step_divides_every_score_difference() {
        let p = paper14();
        let step = lattice_step(&p);
        assert!((step - 0.05 / 13.0).abs() < 1e-15, "{step}");
        let mut product =
            crate::product::parse_product_toml(include_str!("../../fixtures/paper14.toml"))
                .unwrap();
        product.weights.stability = 0.123456789;
        assert_eq!(lattice_step(&Problem::new(&product)), 0.0);
    }

    #[test]
    fn a_limit_of_no_states_still_bounds_the_optimum() {
        // Several start components, so that the first layer is cut short.
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        for trial in 0..40 {
            let product = random_product(7, &mut rng);
            let p = Problem::new(&product);
            let best = brute_force(&p);
            for (max_states, tie_states) in [(0, 0), (1, 0), (2, 0), (1, 1), (3, 200)] {
                let r = solve(
                    &p,
                    None,
                    &ExactConfig {
                        max_states,
                        tie_states,
                    },
                );
                if !r.proven {
                    assert!(
                        r.bound >= best - 1e-9,
                        "trial {trial}, limit {max_states}: bound {} < {best}",
                        r.bound
                    );
                }
            }
        }
    }

    #[test]
    fn a_canonical_search_at_its_limit_keeps_an_admissible_bound() {
        let p = paper14();
        let r = solve(
            &p,
            None,
            &ExactConfig {
                max_states: 40,
                tie_states: 0,
            },
        );
        assert!(!r.proven && r.gave_up.is_some());
        assert!(r.bound >= 397.0 / 260.0 - 1e-9, "{}", r.bound);
    }

    #[test]
    fn paper14_optimum_and_ties() {
        let p = paper14();
        let r = solve(&p, None, &ExactConfig::default());
        assert!(r.proven);
        assert!((r.fitness - 397.0 / 260.0).abs() < 1e-12, "{}", r.fitness);
        assert_eq!(r.ties, Some(8));
    }

    #[test]
    fn paper14_best_infeasible_does_not_beat_the_optimum() {
        let p = paper14();
        let b = best_infeasible(&p, 16).expect("paper14 is small enough");
        assert_eq!(format!("{b:.6}"), "1.460256");
        assert!(b < 397.0 / 260.0);
    }

    #[test]
    fn too_many_components_give_a_finite_bound() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let p = Problem::new(&random_product(130, &mut rng));
        let inc = topological(&p);
        let r = solve(&p, Some(&inc), &ExactConfig::default());
        assert!(!r.proven);
        assert!(r.bound.is_finite() && r.bound >= r.fitness);
        assert_eq!(r.bound, 2.0);
    }

    #[test]
    fn state_limit_gives_up_with_a_bound() {
        let p = paper14();
        let r = solve(
            &p,
            None,
            &ExactConfig {
                max_states: 50,
                ..ExactConfig::default()
            },
        );
        assert!(!r.proven);
        assert!(r.gave_up.is_some());
        assert!(
            r.bound >= 397.0 / 260.0 - 1e-9,
            "the bound must stay admissible: {}",
            r.bound
        );
    }
}
