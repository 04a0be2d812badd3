//! Permutation operators: the paper's (PMX crossover, swap mutation, random permutations)
//! and the precedence-preserving ones asmplan's optimizer uses (random topological
//! orders, precedence-preservative crossover, window-limited insertion moves, and an
//! insertion local search with O(1) score deltas).
//!
//! The random generator is always passed in, so a seed fixes every result.

use rand::seq::SliceRandom;
use rand::Rng;

use super::evolution::{Budget, Unlimited};
use super::fitness::Problem;

/// A uniformly random permutation of 0..n (the paper's initial population).
pub fn random_permutation(n: usize, rng: &mut impl Rng) -> Vec<usize> {
    let mut v: Vec<usize> = (0..n).collect();
    v.shuffle(rng);
    v
}

/// A topological order of the precedence graph by Kahn's algorithm; `pick` chooses which
/// of the ready components (all predecessors placed) comes next, by index into them.
pub fn kahn(p: &Problem, mut pick: impl FnMut(&[usize]) -> usize) -> Vec<usize> {
    let mut missing: Vec<usize> = p.preds.iter().map(Vec::len).collect();
    let mut ready: Vec<usize> = (0..p.n).filter(|&i| missing[i] == 0).collect();
    let mut out = Vec::with_capacity(p.n);
    while !ready.is_empty() {
        let k = pick(&ready);
        let c = ready.swap_remove(k);
        out.push(c);
        for &s in &p.succs[c] {
            missing[s] -= 1;
            if missing[s] == 0 {
                ready.push(s);
            }
        }
    }
    out
}

/// A random topological order (choosing uniformly among the ready components).
/// Always feasible.
pub fn random_topological(p: &Problem, rng: &mut impl Rng) -> Vec<usize> {
    kahn(p, |ready| rng.gen_range(0..ready.len()))
}

/// Partially mapped crossover (PMX) with two random cut points, both children.
/// Child 1 takes parent b's segment and parent a's genes elsewhere, mapped through
/// the segment so that it stays a permutation; child 2 the other way round.
pub fn pmx(a: &[usize], b: &[usize], rng: &mut impl Rng) -> (Vec<usize>, Vec<usize>) {
    let n = a.len();
    if n < 2 {
        return (a.to_vec(), b.to_vec());
    }
    let mut i = rng.gen_range(0..n);
    let mut j = rng.gen_range(0..n);
    if i > j {
        std::mem::swap(&mut i, &mut j);
    }
    (pmx_child(a, b, i, j), pmx_child(b, a, i, j))
}

/// PMX child: `donor`'s genes in [i, j], `base`'s elsewhere, conflicts resolved by the
/// segment's mapping.
pub fn pmx_child(base: &[usize], donor: &[usize], i: usize, j: usize) -> Vec<usize> {
    let n = base.len();
    let mut child = vec![usize::MAX; n];
    let mut pos_in_donor = vec![0usize; n];
    for (k, &g) in donor.iter().enumerate() {
        pos_in_donor[g] = k;
    }
    let mut in_segment = vec![false; n];
    for k in i..=j {
        child[k] = donor[k];
        in_segment[donor[k]] = true;
    }
    for k in (0..i).chain(j + 1..n) {
        let mut g = base[k];
        // Follow the mapping donor[k'] -> base[k'] until g is outside the segment.
        while in_segment[g] {
            g = base[pos_in_donor[g]];
        }
        child[k] = g;
    }
    child
}

/// Swap mutation: exchanges two distinct random positions.
pub fn swap_mutation(seq: &mut [usize], rng: &mut impl Rng) {
    let n = seq.len();
    if n < 2 {
        return;
    }
    let i = rng.gen_range(0..n);
    let mut j = rng.gen_range(0..n - 1);
    if j >= i {
        j += 1;
    }
    seq.swap(i, j);
}

/// Precedence-preservative crossover (Bierwirth et al.): a random mask says, gene by
/// gene, which parent donates; the child takes that parent's first gene not yet used.
/// When both parents are feasible, so is the child.
pub fn ppx(a: &[usize], b: &[usize], mask: &[bool]) -> Vec<usize> {
    let n = a.len();
    let mut used = vec![false; n];
    let (mut ia, mut ib) = (0, 0);
    let mut child = Vec::with_capacity(n);
    for &from_a in mask.iter().take(n) {
        let (src, idx) = if from_a { (a, &mut ia) } else { (b, &mut ib) };
        while used[src[*idx]] {
            *idx += 1;
        }
        let g = src[*idx];
        used[g] = true;
        child.push(g);
    }
    child
}

/// Positions of each component in `seq`.
pub fn positions(seq: &[usize]) -> Vec<usize> {
    let mut pos = vec![0; seq.len()];
    for (k, &c) in seq.iter().enumerate() {
        pos[c] = k;
    }
    pos
}

/// The insertion points `j` (into the sequence without the block `seq[i..i + len]`,
/// points 0..=n−len) at which the block may be put back without breaking precedence:
/// after every outside predecessor of its members, before every outside successor.
/// The block's own place `i` is always among them.
fn window(p: &Problem, seq: &[usize], pos: &[usize], i: usize, len: usize) -> (usize, usize) {
    let outside = |q: usize| pos[q] < i || pos[q] >= i + len;
    let reduced = |q: usize| {
        if pos[q] >= i + len {
            pos[q] - len
        } else {
            pos[q]
        }
    };
    let mut lo = 0;
    let mut hi = seq.len() - len;
    for &x in &seq[i..i + len] {
        for &q in p.preds[x].iter().filter(|&&q| outside(q)) {
            lo = lo.max(reduced(q) + 1);
        }
        for &q in p.succs[x].iter().filter(|&&q| outside(q)) {
            hi = hi.min(reduced(q));
        }
    }
    (lo, hi)
}

/// Moves one random component to a random position between its last predecessor and its
/// first successor: a mutation that keeps a feasible sequence feasible.
pub fn insertion_mutation(p: &Problem, seq: &mut Vec<usize>, rng: &mut impl Rng) {
    let n = seq.len();
    if n < 2 {
        return;
    }
    let pos = positions(seq);
    let i = rng.gen_range(0..n);
    let (lo, hi) = window(p, seq, &pos, i, 1);
    let j = rng.gen_range(lo..=hi);
    let x = seq.remove(i);
    seq.insert(j, x);
}

/// Score change of taking the block `seq[i..i + len]` out (pair-additive part).
fn removal_delta(p: &Problem, seq: &[usize], i: usize, len: usize) -> f64 {
    let n = seq.len();
    let (first, last) = (seq[i], seq[i + len - 1]);
    let after = seq.get(i + len).copied();
    let mut d = 0.0;
    if i == 0 {
        d -= p.first(first);
        if let Some(a) = after {
            d -= p.pair(last, a);
            d += p.first(a);
        }
    } else {
        let before = seq[i - 1];
        d -= p.pair(before, first);
        if let Some(a) = after {
            d -= p.pair(last, a);
            d += p.pair(before, a);
        }
    }
    debug_assert!(i + len <= n);
    d
}

/// Score change of inserting the block `seq[i..i + len]` at insertion point `j` of the
/// sequence without it.
fn insertion_delta(p: &Problem, seq: &[usize], i: usize, len: usize, j: usize) -> f64 {
    let r = |k: usize| if k < i { seq[k] } else { seq[k + len] };
    let rest = seq.len() - len;
    let (first, last) = (seq[i], seq[i + len - 1]);
    let mut d = 0.0;
    if j == 0 {
        if rest > 0 {
            d -= p.first(r(0));
            d += p.pair(last, r(0));
        }
        d += p.first(first);
    } else {
        let prev = r(j - 1);
        d += p.pair(prev, first);
        if j < rest {
            let next = r(j);
            d -= p.pair(prev, next);
            d += p.pair(last, next);
        }
    }
    d
}

/// Moves the block `seq[i..i + len]` to insertion point `j` of the sequence without it.
fn move_block(seq: &mut Vec<usize>, i: usize, len: usize, j: usize) {
    let block: Vec<usize> = seq.drain(i..i + len).collect();
    seq.splice(j..j, block);
}

/// Best-improvement local search over feasible block moves (Or-opt): every contiguous
/// block of 1..=`max_block` components is tried at every place its precedence allows;
/// the best move for each block is made when it improves by more than 1e-12. Passes
/// repeat until none improves or `max_passes` are done. Keeps a feasible sequence
/// feasible; returns the number of moves made.
pub fn block_local_search(
    p: &Problem,
    seq: &mut Vec<usize>,
    max_block: usize,
    max_passes: usize,
) -> usize {
    block_local_search_within(p, seq, max_block, max_passes, &Unlimited)
}

/// [`block_local_search`] that also stops, with the moves made so far, when `budget`
/// runs out (asked every 32 blocks tried, so a pass over thousands of components
/// cannot overrun a time limit).
pub fn block_local_search_within(
    p: &Problem,
    seq: &mut Vec<usize>,
    max_block: usize,
    max_passes: usize,
    budget: &dyn Budget,
) -> usize {
    let n = seq.len();
    let mut moves = 0;
    if n < 2 {
        return 0;
    }
    let mut pos = positions(seq);
    for _ in 0..max_passes {
        let mut improved = false;
        for len in 1..=max_block.min(n - 1) {
            let mut i = 0;
            while i + len <= n {
                if i.is_multiple_of(32) && budget.exhausted() {
                    return moves;
                }
                let (lo, hi) = window(p, seq, &pos, i, len);
                let out = removal_delta(p, seq, i, len);
                let mut best = (1e-12, usize::MAX);
                for j in lo..=hi {
                    if j == i {
                        continue;
                    }
                    let d = out + insertion_delta(p, seq, i, len, j);
                    if d > best.0 {
                        best = (d, j);
                    }
                }
                if best.1 != usize::MAX {
                    move_block(seq, i, len, best.1);
                    pos = positions(seq);
                    moves += 1;
                    improved = true;
                }
                i += 1;
            }
        }
        if !improved {
            break;
        }
    }
    moves
}

/// Local search with single-component moves only (block length 1).
pub fn insertion_local_search(p: &Problem, seq: &mut Vec<usize>, max_passes: usize) -> usize {
    block_local_search(p, seq, 1, max_passes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sequence::fitness::tests::paper14;
    use proptest::prelude::{any, prop_assert, prop_assert_eq, proptest};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn is_permutation(v: &[usize], n: usize) -> bool {
        let mut seen = vec![false; n];
        v.len() == n
            && v.iter()
                .all(|&g| g < n && !std::mem::replace(&mut seen[g], true))
    }

    proptest! {
        #[test]
        fn pmx_yields_permutations(n in 1usize..40, seed in any::<u64>()) {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let a = random_permutation(n, &mut rng);
            let b = random_permutation(n, &mut rng);
            let (c1, c2) = pmx(&a, &b, &mut rng);
            prop_assert!(is_permutation(&c1, n));
            prop_assert!(is_permutation(&c2, n));
        }

        #[test]
        fn swap_mutation_keeps_permutations(n in 1usize..40, seed in any::<u64>()) {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut a = random_permutation(n, &mut rng);
            let before = a.clone();
            swap_mutation(&mut a, &mut rng);
            prop_assert!(is_permutation(&a, n));
            if n >= 2 {
                prop_assert_eq!(a.iter().zip(&before).filter(|(x, y)| x != y).count(), 2);
            }
        }

        #[test]
        fn precedence_operators_keep_feasibility(seed in any::<u64>()) {
            let p = paper14();
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let a = random_topological(&p, &mut rng);
            let b = random_topological(&p, &mut rng);
            prop_assert!(p.is_feasible(&a) && p.is_feasible(&b));
            let mask: Vec<bool> = (0..p.n).map(|_| rng.gen()).collect();
            let mut c = ppx(&a, &b, &mask);
            prop_assert!(is_permutation(&c, p.n));
            prop_assert!(p.is_feasible(&c));
            insertion_mutation(&p, &mut c, &mut rng);
            prop_assert!(p.is_feasible(&c));
            let before = p.fitness(&c);
            insertion_local_search(&p, &mut c, 50);
            prop_assert!(p.is_feasible(&c));
            prop_assert!(p.fitness(&c) >= before - 1e-12);
            prop_assert!((p.additive_score(&c) - p.fitness(&c)).abs() < 1e-9);
        }
    }

    #[test]
    fn pmx_hand_worked() {
        // Classic example: segment [3, 6] of b = 5 6 7 8 into a = 1 2 3 4 5 6 7 8 9.
        let a = [1, 2, 3, 4, 5, 6, 7, 8, 9].map(|x| x - 1);
        let b = [9, 3, 7, 8, 2, 6, 5, 1, 4].map(|x| x - 1);
        let c = pmx_child(&a, &b, 3, 6);
        let c: Vec<usize> = c.iter().map(|x| x + 1).collect();
        // Segment 8 2 6 5 from b. Outside it a's genes stay unless taken: 2 maps 2 -> 5 -> 7
        // (through b's 2 at a's 5, b's 5 at a's 7), and 8 maps to 4.
        assert_eq!(c, vec![1, 7, 3, 8, 2, 6, 5, 4, 9]);
    }

    #[test]
    fn deltas_match_full_rescoring() {
        let p = paper14();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..300 {
            let seq = random_topological(&p, &mut rng);
            let pos = positions(&seq);
            let len = rng.gen_range(1..=4);
            let i = rng.gen_range(0..=p.n - len);
            let (lo, hi) = window(&p, &seq, &pos, i, len);
            assert!(lo <= i && i <= hi, "the block's own place is allowed");
            for j in lo..=hi {
                let mut moved = seq.clone();
                move_block(&mut moved, i, len, j);
                assert!(p.is_feasible(&moved), "the window must keep feasibility");
                let d = removal_delta(&p, &seq, i, len) + insertion_delta(&p, &seq, i, len, j);
                let want = p.additive_score(&moved) - p.additive_score(&seq);
                assert!((d - want).abs() < 1e-12, "{d} vs {want}");
            }
            // Just outside the window, precedence breaks (when there is an outside).
            if hi < p.n - len {
                let mut moved = seq.clone();
                move_block(&mut moved, i, len, hi + 1);
                assert!(!p.is_feasible(&moved));
            }
        }
    }

    #[test]
    fn block_search_never_worsens_and_reaches_single_move_optima() {
        let p = paper14();
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        for _ in 0..50 {
            let mut a = random_topological(&p, &mut rng);
            let before = p.fitness(&a);
            block_local_search(&p, &mut a, 4, 50);
            assert!(p.is_feasible(&a));
            assert!(p.fitness(&a) >= before - 1e-12);
            // A block optimum is also a single-move optimum.
            let mut b = a.clone();
            assert_eq!(insertion_local_search(&p, &mut b, 50), 0);
        }
    }
}
