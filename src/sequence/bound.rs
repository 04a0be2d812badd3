//! The exact solver's bound: a Lagrangian in-edge relaxation refined by the
//! runs that precedence forces on each (direction, tool) label.
//!
//! What remains of a sequence after state (ideal, last) is a path through the remaining
//! set R, entered from `last`: every c ∈ R gets exactly one in-edge from a q ∈ R ∪ {last}
//! that may precede it, and every q but the final one gives exactly one out-edge. For any
//! multipliers π,
//!
//!   Σ_edges pair(q, c) = Σ_c (pair(q_c, c) − π_{q_c}) + Σ_{q ≠ final} π_q
//!                      ≤ Σ_c max_q (pair(q, c) − π_q) + Σ_q π_q − min_q π_q,
//!
//! so the bound is admissible whatever π is; π is tuned once, by subgradient steps on
//! this bound (run charges included) for the whole product, to penalise components
//! that many others would like to follow.
//!
//! The refinement: components with one (direction, tool) label L form runs in the
//! sequence, and precedence forces at least r_L of them (the most L-segments along any
//! precedence chain, see [`ChainRuns`]). Each run but one continuing `last`'s
//! label is entered from another label, so at least r_L components of L take their
//! in-edge from another label; the bound charges, per label, the r_L smallest losses
//! (best in-edge value less the best from another label).

use std::cell::RefCell;

use super::fitness::Problem;

pub(crate) struct HybridBound {
    label: Vec<u16>,
    /// Per component: may-precede candidates with the same label, best modified value first.
    same: Vec<Candidates>,
    /// Likewise with another label.
    cross: Vec<Candidates>,
    pi: Vec<f64>,
    runs: ChainRuns,
    scratch: RefCell<Scratch>,
}

struct Scratch {
    best: Vec<u8>,
    losses: Vec<Vec<f64>>,
    /// A child's looked-up-again in-edges, by component.
    fresh: Vec<Edges>,
}

/// Each component's (direction, tool) label as one number below the second result,
/// the number of labels (6 directions × the distinct tools).
pub(crate) fn labels(p: &Problem) -> (Vec<u16>, usize) {
    let mut tools: Vec<u32> = p.tool.clone();
    tools.sort_unstable();
    tools.dedup();
    let label = (0..p.n)
        .map(|c| {
            let t = tools.binary_search(&p.tool[c]).unwrap_or(0);
            (usize::from(p.direction[c]) * tools.len() + t) as u16
        })
        .collect();
    (label, 6 * tools.len())
}

/// The set of all n components.
pub(crate) fn all_of(n: usize) -> u128 {
    if n == 128 {
        u128::MAX
    } else {
        (1u128 << n) - 1
    }
}

/// For each component x and colour, the most segments of that colour along any
/// precedence chain that starts at x (x < y₁ < y₂ …). Components of one colour that
/// another colour separates on a chain sit in different runs of any sequence, so the
/// remaining set R needs at least max over x ∈ R of these runs per colour.
///
/// R is always the complement of an order ideal, closed upwards, so every chain from
/// an x ∈ R stays in R: each row is a fixed property of x, computed once by a longest
/// path pass in reverse topological order over direct precedence edges (dropping
/// chain elements never adds segments). Per state, the bound is then a max over rows.
pub(crate) struct ChainRuns {
    /// Row width (colours, padded so the max over rows vectorizes).
    width: usize,
    rows: Vec<u8>,
    /// Components with a required predecessor: their rows are dominated by it
    /// (the chain may start one step lower), so only minimal ones need be read.
    pred_mask: Vec<u128>,
}

impl ChainRuns {
    pub(crate) fn new(p: &Problem, topo: &[usize], colour: &[u16], colours: usize) -> ChainRuns {
        let width = colours.div_ceil(16).max(1) * 16;
        let mut rows = vec![0u8; p.n * width];
        for &x in topo.iter().rev() {
            let cx = usize::from(colour[x]);
            let mut row = vec![0u8; width];
            row[cx] = 1;
            for &y in &p.succs[x] {
                let sy = &rows[y * width..(y + 1) * width];
                let through = sy[cx].saturating_add(u8::from(usize::from(colour[y]) != cx));
                for (r, &v) in row.iter_mut().zip(sy) {
                    *r = (*r).max(v);
                }
                row[cx] = row[cx].max(through);
            }
            rows[x * width..(x + 1) * width].copy_from_slice(&row);
        }
        let pred_mask = p
            .preds
            .iter()
            .map(|ps| ps.iter().fold(0u128, |m, &q| m | 1 << q))
            .collect();
        ChainRuns {
            width,
            rows,
            pred_mask,
        }
    }

    /// Runs needed per colour by the remaining set `rest` (closed upwards), into `best`
    /// (at least `width` long).
    pub(crate) fn needed(&self, rest: u128, best: &mut [u8]) {
        let best = &mut best[..self.width];
        best.fill(0);
        let mut r = rest;
        while r != 0 {
            let x = r.trailing_zeros() as usize;
            r &= r - 1;
            if self.pred_mask[x] & rest != 0 {
                continue;
            }
            let row = &self.rows[x * self.width..(x + 1) * self.width];
            for (b, &v) in best.iter_mut().zip(row) {
                *b = (*b).max(v);
            }
        }
    }
}

impl HybridBound {
    pub(crate) fn new(p: &Problem, desc: &[u128], topo: &[usize]) -> HybridBound {
        let n = p.n;
        let (label, labels) = labels(p);
        let may_precede = |q: usize, c: usize| q != c && desc[c] >> q & 1 == 0;
        let runs = ChainRuns::new(p, topo, &label, labels);
        let pi = tune_multipliers(p, desc, &label, labels, &runs);
        let mut same = vec![Vec::new(); n];
        let mut cross = vec![Vec::new(); n];
        for c in 0..n {
            for q in 0..n {
                if !may_precede(q, c) {
                    continue;
                }
                let v = p.pair(q, c) - pi[q];
                if label[q] == label[c] {
                    same[c].push((v, q as u16));
                } else {
                    cross[c].push((v, q as u16));
                }
            }
            for list in [&mut same[c], &mut cross[c]] {
                list.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
            }
        }
        let same = same.iter().map(|l| Candidates::new(l)).collect();
        let cross = cross.iter().map(|l| Candidates::new(l)).collect();
        HybridBound {
            label,
            same,
            cross,
            pi,
            runs,
            scratch: RefCell::new(Scratch {
                best: vec![0; labels.div_ceil(16).max(1) * 16],
                losses: vec![Vec::new(); labels],
                fresh: vec![Edges::NONE; n],
            }),
        }
    }

    /// Admissible bound on the pair score still to gain from state (rest, last).
    pub(crate) fn bound(&self, rest: u128, last: usize) -> f64 {
        let mut prepared = Prepared::default();
        self.prepare(rest, last, &mut prepared);
        prepared.bound
    }

    /// Computes state (rest, last)'s in-edge terms into `out`, and its bound; its
    /// children are then bounded by [`HybridBound::child`] from these.
    pub(crate) fn prepare(&self, rest: u128, last: usize, out: &mut Prepared) {
        let n = self.label.len();
        out.rest = rest;
        out.last = last;
        out.edges.clear();
        out.edges.resize(n, Edges::NONE);
        out.depends.clear();
        out.depends.resize(n, 0);
        let usable = rest | 1 << last;
        let mut total = 0.0;
        let mut r = rest;
        while r != 0 {
            let c = r.trailing_zeros() as usize;
            r &= r - 1;
            let e = Edges {
                same: self.same[c].best(usable),
                cross: self.cross[c].best(usable),
            };
            for (_, q) in [e.same, e.cross] {
                if q != NOBODY {
                    out.depends[usize::from(q)] |= 1 << c;
                }
            }
            total += e.value();
            out.edges[c] = e;
        }
        out.total = total;
        out.bound = self.finish(rest, last, total, |c| out.edges[c]);
    }

    /// The bound of the child of `prepared`'s state that leaves `rest` and ends with
    /// `tail`: equal to [`HybridBound::bound`] of it. Only components whose best in-edge
    /// came from one no longer usable (the parent's last, or one placed before `tail`)
    /// are looked up again.
    pub(crate) fn child(&self, prepared: &Prepared, rest: u128, tail: usize) -> f64 {
        let placed = prepared.rest & !rest;
        if rest == 0 {
            return 0.0;
        }
        if !prepared.total.is_finite() {
            return self.bound(rest, tail);
        }
        let usable = rest | 1 << tail;
        let gone = (prepared.rest | 1 << prepared.last) & !usable;
        let mut affected = 0u128;
        let mut g = gone;
        while g != 0 {
            affected |= prepared.depends[g.trailing_zeros() as usize];
            g &= g - 1;
        }
        affected &= rest;
        let mut total = prepared.total;
        let mut p = placed;
        while p != 0 {
            total -= prepared.edges[p.trailing_zeros() as usize].value();
            p &= p - 1;
        }
        let mut fresh = std::mem::take(&mut self.scratch.borrow_mut().fresh);
        let mut a = affected;
        while a != 0 {
            let c = a.trailing_zeros() as usize;
            a &= a - 1;
            let old = prepared.edges[c];
            let keep = |(_, q): (f64, u16)| q == NOBODY || gone >> q & 1 == 0;
            let e = Edges {
                same: if keep(old.same) {
                    old.same
                } else {
                    self.same[c].best(usable)
                },
                cross: if keep(old.cross) {
                    old.cross
                } else {
                    self.cross[c].best(usable)
                },
            };
            total += e.value() - old.value();
            fresh[c] = e;
        }
        let bound = self.finish(rest, tail, total, |c| {
            if affected >> c & 1 == 1 {
                fresh[c]
            } else {
                prepared.edges[c]
            }
        });
        self.scratch.borrow_mut().fresh = fresh;
        bound
    }

    /// The bound from the in-edge sum `total` over `rest`: less the run charges, plus
    /// the multiplier terms.
    fn finish(&self, rest: u128, last: usize, total: f64, edges: impl Fn(usize) -> Edges) -> f64 {
        if rest == 0 {
            return 0.0;
        }
        if total == f64::NEG_INFINITY {
            // Cannot happen for a reachable state (every c has some predecessor in the
            // sequence); stay admissible regardless.
            return f64::INFINITY;
        }
        let mut guard = self.scratch.borrow_mut();
        let Scratch { best, losses, .. } = &mut *guard;
        self.runs.needed(rest, best);
        let last_label = self.label[last] as usize;
        let forced = |l: usize| usize::from(best[l]).saturating_sub(usize::from(l == last_label));
        let mut r = rest;
        while r != 0 {
            let c = r.trailing_zeros() as usize;
            r &= r - 1;
            let l = self.label[c] as usize;
            if forced(l) > 0 {
                losses[l].push(edges(c).loss());
            }
        }
        let mut total = total;
        for (l, list) in losses.iter_mut().enumerate() {
            if list.is_empty() {
                continue;
            }
            let forced = forced(l);
            list.sort_by(f64::total_cmp);
            let charge: f64 = list.iter().take(forced).sum();
            list.clear();
            if charge.is_infinite() {
                // A run entered from another label where none may precede: impossible.
                return f64::NEG_INFINITY;
            }
            total -= charge;
        }
        let mut sum_pi = self.pi[last];
        let mut min_pi = self.pi[last];
        let mut r = rest;
        while r != 0 {
            let q = r.trailing_zeros() as usize;
            r &= r - 1;
            sum_pi += self.pi[q];
            min_pi = min_pi.min(self.pi[q]);
        }
        total + sum_pi - min_pi
    }
}

/// No component (an empty candidate list).
const NOBODY: u16 = u16::MAX;

/// A component's best usable in-edges, (modified value, from whom), from its own label
/// and from another.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Edges {
    same: (f64, u16),
    cross: (f64, u16),
}

impl Edges {
    const NONE: Edges = Edges {
        same: (f64::NEG_INFINITY, NOBODY),
        cross: (f64::NEG_INFINITY, NOBODY),
    };

    fn value(&self) -> f64 {
        self.same.0.max(self.cross.0)
    }

    /// What entering a run of its label from another label costs it.
    fn loss(&self) -> f64 {
        if self.cross.0 == f64::NEG_INFINITY {
            f64::INFINITY
        } else {
            self.value() - self.cross.0
        }
    }
}

/// One state's in-edge terms, for bounding its children.
#[derive(Debug, Default)]
pub(crate) struct Prepared {
    rest: u128,
    last: usize,
    edges: Vec<Edges>,
    /// For each q, the components whose best same- or cross-label in-edge is from q.
    depends: Vec<u128>,
    total: f64,
    /// The state's own bound.
    pub(crate) bound: f64,
}

/// A component's possible predecessors, best value first, with the set of the first k
/// of them for each k: the best usable one is then a binary search.
pub(crate) struct Candidates {
    values: Vec<f64>,
    who: Vec<u16>,
    /// `prefix[k]`: the components among the first k + 1 candidates.
    prefix: Vec<u128>,
}

impl Candidates {
    /// From (value, component) pairs sorted best first.
    pub(crate) fn new(sorted: &[(f64, u16)]) -> Candidates {
        let mut m = 0u128;
        Candidates {
            values: sorted.iter().map(|&(v, _)| v).collect(),
            who: sorted.iter().map(|&(_, q)| q).collect(),
            prefix: sorted
                .iter()
                .map(|&(_, q)| {
                    m |= 1 << q;
                    m
                })
                .collect(),
        }
    }

    /// The best value from a component in `usable`, and that component
    /// ((−∞, [`NOBODY`]) when none is).
    #[inline]
    pub(crate) fn best(&self, usable: u128) -> (f64, u16) {
        let k = self.prefix.partition_point(|&m| m & usable == 0);
        match self.values.get(k) {
            Some(&v) => (v, self.who[k]),
            None => (f64::NEG_INFINITY, NOBODY),
        }
    }
}

/// Subgradient steps on the bound of the whole product, run charges included: π_q
/// rises when several components take their in-edge from q (a charged component its
/// in-edge from another label), falls when none does. Tuning on the in-edges alone,
/// as this did first, left the run charges out of the balance (worse than π = 0);
/// tuned with them, the bound proves generated 50-part products with a twentieth of
/// the states.
fn tune_multipliers(
    p: &Problem,
    desc: &[u128],
    label: &[u16],
    labels: usize,
    runs: &ChainRuns,
) -> Vec<f64> {
    let n = p.n;
    let full = all_of(n);
    let mut best = vec![0u8; labels.div_ceil(16).max(1) * 16];
    runs.needed(full, &mut best);
    let mut pi = vec![0.0; n];
    let mut best_pi = pi.clone();
    let mut best_val = f64::INFINITY;
    let mut step = 0.5 * p.weights.direction.max(p.weights.tool).max(1e-3) / (n.max(2) - 1) as f64;
    // 200 steps of decay 0.97; on generated 50-part products 100–400 steps and decays
    // of 0.95–0.985 prove with 10 % more or fewer states, no schedule best on all.
    for _ in 0..200 {
        let mut uses = vec![0i32; n];
        let mut val = 0.0;
        // Per label: (loss, best in-edge from, best cross-label in-edge from, best value).
        let mut per_label: Vec<Vec<(f64, usize, usize, f64)>> = vec![Vec::new(); labels];
        for (c, &after_c) in desc.iter().enumerate() {
            let mut bs = (f64::NEG_INFINITY, usize::MAX);
            let mut bc = (f64::NEG_INFINITY, usize::MAX);
            for (q, &pi_q) in pi.iter().enumerate() {
                if q == c || after_c >> q & 1 == 1 {
                    continue;
                }
                let v = p.pair(q, c) - pi_q;
                let slot = if label[q] == label[c] {
                    &mut bs
                } else {
                    &mut bc
                };
                if v > slot.0 {
                    *slot = (v, q);
                }
            }
            let top = if bs.0 >= bc.0 { bs } else { bc };
            if top.1 == usize::MAX {
                continue;
            }
            let loss = if bc.1 == usize::MAX {
                f64::INFINITY
            } else {
                top.0 - bc.0
            };
            per_label[label[c] as usize].push((loss, top.1, bc.1, top.0));
        }
        for (l, list) in per_label.iter_mut().enumerate() {
            list.sort_by(|a, b| a.0.total_cmp(&b.0));
            let forced = usize::from(best[l]);
            for (k, &(loss, top_q, cross_q, v)) in list.iter().enumerate() {
                if k < forced && loss.is_finite() {
                    val += v - loss;
                    uses[cross_q] += 1;
                } else {
                    val += v;
                    uses[top_q] += 1;
                }
            }
        }
        val += pi.iter().sum::<f64>() - pi.iter().copied().fold(f64::INFINITY, f64::min);
        if val < best_val {
            best_val = val;
            best_pi.clone_from(&pi);
        }
        for (x, &u) in pi.iter_mut().zip(&uses) {
            *x -= step * f64::from(1 - u);
        }
        step *= 0.97;
    }
    best_pi
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sequence::fitness::tests::paper14;
    use crate::sequence::operators::random_topological;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The incremental child bound equals the bound computed afresh, for children that
    /// place one component or a run of several.
    #[test]
    fn child_bounds_equal_fresh_ones() {
        let p = paper14();
        let n = p.n;
        let order: Vec<usize> = crate::sequence::operators::kahn(&p, |ready| ready.len() - 1);
        let mut desc = vec![0u128; n];
        for &c in order.iter().rev() {
            for &s in &p.succs[c] {
                desc[c] |= desc[s] | (1u128 << s);
            }
        }
        let hybrid = HybridBound::new(&p, &desc, &order);
        let full = (1u128 << n) - 1;
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut prepared = Prepared::default();
        for _ in 0..200 {
            // A random feasible prefix, then one to three more components of it placed.
            let seq = random_topological(&p, &mut rng);
            let cut = rng.gen_range(1..n);
            let more = rng.gen_range(1..=3).min(n - cut);
            let set: u128 = seq[..cut].iter().fold(0, |m, &c| m | 1 << c);
            hybrid.prepare(full & !set, seq[cut - 1], &mut prepared);
            assert_eq!(prepared.bound, hybrid.bound(full & !set, seq[cut - 1]));
            let child: u128 = seq[..cut + more].iter().fold(0, |m, &c| m | 1 << c);
            let tail = seq[cut + more - 1];
            let fresh = hybrid.bound(full & !child, tail);
            let incremental = hybrid.child(&prepared, full & !child, tail);
            assert!(
                (fresh - incremental).abs() < 1e-12,
                "{fresh} vs {incremental} after {:?}",
                &seq[..cut + more]
            );
        }
    }
}
