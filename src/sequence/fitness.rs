//! The fitness of an assembly sequence (Eq. 1–8).
//!
//! For a sequence s₁ … sₙ of the product's n components:
//! - n_d (Eq. 1–2): direction changes, the i in 2..n with dir(sᵢ) ≠ dir(sᵢ₋₁); fewer is better.
//! - n_t (Eq. 3–4): tool changes, likewise with the tool number; fewer is better.
//! - B (Eq. 5): 1 when s₁ is the base component, else 0.
//! - SI (Eq. 6): Σ_{i=2..n} SM[sᵢ₋₁][sᵢ], SM = 2 stable, 1 conditional, 0 unlisted; larger
//!   is better. The printed subscripts are ambiguous; (previous, current) reproduces the
//!   paper's FF = 1.5269 for the identity sequence of the 14-component product.
//! - FV (Eq. 7): precedence violations, for each component the number of its required
//!   predecessors (`after`) placed after it; the paper's [4, 1, 2, 3] example gives 3.
//! - FF (Eq. 8) = w_d (1 − n_d/(n−1)) + w_t (1 − n_t/(n−1)) + w_b B + w_s SI/(2(n−1))
//!   + n/(n + FV); larger is better.
//!
//! The printed Eq. 8 does not survive the extract intact; this reading is the one that
//! reproduces both numbers the paper's 14-component product is known by: the identity
//! sequence scores 1 + 137/260 = 1.526923 (n_t = 7, n_d = 4, SI = 9, B = 1, FV = 0) and the
//! best infeasible permutation 1.460256 (= 1 + 137/260 − 1/15: one violation, the penalty
//! term 14/15). The precedence term n/(n + FV) is 1 for a feasible sequence, stays
//! positive (roulette selection needs positive fitness) and falls as violations grow.
//! For n = 1 the change and stability terms use n − 1 = 1 (no pair exists).
//!
//! Scores are computed from the integer counts, never accumulated, so sequences with
//! equal counts have bit-identical fitness. Search code uses [`Problem::pair`] deltas and
//! re-scores with [`Problem::evaluate`] before reporting.

use serde::{Deserialize, Serialize};

use crate::product::{Product, Weights};

/// The product compiled for fast scoring: components by index 0..n in ascending id order.
#[derive(Debug, Clone)]
pub struct Problem {
    pub n: usize,
    pub ids: Vec<u32>,
    pub direction: Vec<u8>,
    pub tool: Vec<u32>,
    /// Required predecessors of each component, as indices.
    pub preds: Vec<Vec<usize>>,
    /// Required successors (the inverse of `preds`).
    pub succs: Vec<Vec<usize>>,
    /// SM, row-major n × n: `stab[a * n + b]` for b right after a.
    pub stab: Vec<u8>,
    pub base: usize,
    pub weights: Weights,
    /// Score of each ordered pair (a then b) for the pair-additive part of FF, see [`Problem::pair`].
    pair: Vec<f64>,
}

/// All parts of the fitness of one sequence (ids, not indices).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Evaluation {
    pub sequence: Vec<u32>,
    pub fitness: f64,
    pub direction_changes: u32,
    pub tool_changes: u32,
    pub stability_index: u32,
    pub base_first: bool,
    pub violations: u32,
    pub feasible: bool,
}

/// Why a sequence given by a user cannot be scored.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SequenceError {
    #[error("component {0} is not in the product")]
    Unknown(u32),
    #[error("component {0} appears more than once")]
    Repeated(u32),
    #[error("components {0} are missing; a sequence lists every component once")]
    Missing(String),
}

impl Problem {
    /// Compiles a validated product.
    pub fn new(product: &Product) -> Problem {
        let ids = product.ids();
        let n = ids.len();
        let index = |id: u32| ids.binary_search(&id).ok();
        let mut direction = vec![0; n];
        let mut tool = vec![0; n];
        let mut preds = vec![Vec::new(); n];
        let mut succs = vec![Vec::new(); n];
        for c in &product.components {
            // Validation guarantees every referenced id exists.
            let Some(i) = index(c.id) else { continue };
            direction[i] = c.direction.index() as u8;
            tool[i] = c.tool;
            for &a in &c.after {
                if let Some(j) = index(a) {
                    preds[i].push(j);
                    succs[j].push(i);
                }
            }
        }
        for v in preds.iter_mut().chain(succs.iter_mut()) {
            v.sort_unstable();
            v.dedup();
        }
        let mut stab = vec![0u8; n * n];
        for s in &product.stability {
            if let (Some(a), Some(b)) = (index(s.from), index(s.to)) {
                stab[a * n + b] = s.kind.value() as u8;
            }
        }
        let base = index(product.base).unwrap_or(0);
        let mut p = Problem {
            n,
            ids,
            direction,
            tool,
            preds,
            succs,
            stab,
            base,
            weights: product.weights,
            pair: Vec::new(),
        };
        p.pair = (0..n * n).map(|k| p.pair_exact(k / n, k % n)).collect();
        p
    }

    fn denom(&self) -> f64 {
        (self.n.max(2) - 1) as f64
    }

    fn pair_exact(&self, a: usize, b: usize) -> f64 {
        let d = self.denom();
        let w = &self.weights;
        let mut v = w.stability * f64::from(self.stab[a * self.n + b]) / (2.0 * d);
        if self.direction[a] != self.direction[b] {
            v -= w.direction / d;
        }
        if self.tool[a] != self.tool[b] {
            v -= w.tool / d;
        }
        v
    }

    /// The pair-additive part of FF for `b` placed right after `a`:
    /// w_s·SM[a][b]/(2(n−1)) − w_d/(n−1)·[dir change] − w_t/(n−1)·[tool change].
    /// For a feasible sequence FF = [`Problem::constant`] + [`Problem::first`](s₁) + Σ pair.
    #[inline]
    pub fn pair(&self, a: usize, b: usize) -> f64 {
        self.pair[a * self.n + b]
    }

    /// The part of FF owed to the first component: w_b·B.
    #[inline]
    pub fn first(&self, c: usize) -> f64 {
        if c == self.base {
            self.weights.base
        } else {
            0.0
        }
    }

    /// The part of FF that every feasible sequence gets: w_d + w_t + 1 (the precedence term).
    pub fn constant(&self) -> f64 {
        self.weights.direction + self.weights.tool + 1.0
    }

    /// FF from its integer parts (Eq. 8).
    pub fn fitness_of(&self, nd: u32, nt: u32, si: u32, base_first: bool, fv: u32) -> f64 {
        let w = &self.weights;
        let d = self.denom();
        let n = self.n as f64;
        w.direction * (1.0 - f64::from(nd) / d)
            + w.tool * (1.0 - f64::from(nt) / d)
            + if base_first { w.base } else { 0.0 }
            + w.stability * f64::from(si) / (2.0 * d)
            + n / (n + f64::from(fv))
    }

    /// Scores a permutation of indices 0..n (Eq. 1–8).
    pub fn evaluate(&self, seq: &[usize]) -> Evaluation {
        let (mut nd, mut nt, mut si) = (0u32, 0u32, 0u32);
        for w in seq.windows(2) {
            let (a, b) = (w[0], w[1]);
            nd += u32::from(self.direction[a] != self.direction[b]);
            nt += u32::from(self.tool[a] != self.tool[b]);
            si += u32::from(self.stab[a * self.n + b]);
        }
        let fv = self.violations(seq);
        let base_first = seq.first() == Some(&self.base);
        Evaluation {
            sequence: seq.iter().map(|&i| self.ids[i]).collect(),
            fitness: self.fitness_of(nd, nt, si, base_first, fv),
            direction_changes: nd,
            tool_changes: nt,
            stability_index: si,
            base_first,
            violations: fv,
            feasible: fv == 0,
        }
    }

    /// FF alone.
    pub fn fitness(&self, seq: &[usize]) -> f64 {
        self.evaluate(seq).fitness
    }

    /// FV (Eq. 7): for each component, its required predecessors placed after it.
    pub fn violations(&self, seq: &[usize]) -> u32 {
        let mut pos = vec![0usize; self.n];
        for (k, &c) in seq.iter().enumerate() {
            pos[c] = k;
        }
        let mut fv = 0;
        for (c, ps) in self.preds.iter().enumerate() {
            fv += ps.iter().filter(|&&p| pos[p] > pos[c]).count() as u32;
        }
        fv
    }

    /// Whether a permutation respects every precedence.
    pub fn is_feasible(&self, seq: &[usize]) -> bool {
        self.violations(seq) == 0
    }

    /// Converts a user's id list into indices, checking that it is a permutation.
    ///
    /// # Errors
    /// Unknown, repeated or missing ids.
    pub fn indices_of(&self, ids: &[u32]) -> Result<Vec<usize>, SequenceError> {
        let mut seen = vec![false; self.n];
        let mut out = Vec::with_capacity(ids.len());
        for &id in ids {
            let i = self
                .ids
                .binary_search(&id)
                .map_err(|_| SequenceError::Unknown(id))?;
            if seen[i] {
                return Err(SequenceError::Repeated(id));
            }
            seen[i] = true;
            out.push(i);
        }
        let missing: Vec<String> = (0..self.n)
            .filter(|&i| !seen[i])
            .map(|i| self.ids[i].to_string())
            .collect();
        if !missing.is_empty() {
            return Err(SequenceError::Missing(missing.join(", ")));
        }
        Ok(out)
    }

    /// Score of a feasible sequence from the pair decomposition (for search code).
    pub fn additive_score(&self, seq: &[usize]) -> f64 {
        let mut v = self.constant() + seq.first().map_or(0.0, |&c| self.first(c));
        for w in seq.windows(2) {
            v += self.pair(w[0], w[1]);
        }
        v
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::product::parse_product_toml;

    pub fn paper14() -> Problem {
        let text = include_str!("../../fixtures/paper14.toml");
        Problem::new(&parse_product_toml(text).unwrap())
    }

    #[test]
    fn identity_on_paper14_scores_the_papers_value() {
        let p = paper14();
        let seq: Vec<usize> = (0..14).collect();
        let e = p.evaluate(&seq);
        assert_eq!(e.tool_changes, 7);
        assert_eq!(e.direction_changes, 4);
        assert_eq!(e.stability_index, 9);
        assert!(e.base_first);
        assert_eq!(e.violations, 0);
        assert_eq!(format!("{:.4}", e.fitness), "1.5269");
        assert!((e.fitness - 397.0 / 260.0).abs() < 1e-12);
        assert!((p.additive_score(&seq) - e.fitness).abs() < 1e-12);
    }

    #[test]
    fn papers_violation_example_counts_three() {
        // The paper's example is a chain 1 < 2 < 3 < 4: in [4, 1, 2, 3] component 4 has all
        // three of its required predecessors after it, and 1, 2, 3 keep their order.
        let mut text = String::from("name = \"chain\"\nbase = 1\n");
        for id in 1..=4 {
            let after: Vec<String> = (1..id).map(|a| a.to_string()).collect();
            text.push_str(&format!(
                "[[component]]\nid = {id}\ndirection = \"z-\"\ntool = 1\nafter = [{}]\n",
                after.join(", ")
            ));
        }
        let p = Problem::new(&parse_product_toml(&text).unwrap());
        assert_eq!(p.violations(&p.indices_of(&[4, 1, 2, 3]).unwrap()), 3);
        assert_eq!(p.violations(&p.indices_of(&[1, 2, 3, 4]).unwrap()), 0);
        assert_eq!(p.violations(&p.indices_of(&[4, 3, 2, 1]).unwrap()), 6);
        let e = p.evaluate(&p.indices_of(&[4, 1, 2, 3]).unwrap());
        assert!(!e.feasible);
        // n / (n + FV) = 4/7 for the precedence term; no changes; SI = 0; B = 0.
        assert!((e.fitness - (0.25 + 0.25 + 4.0 / 7.0)).abs() < 1e-12);
    }

    #[test]
    fn hand_checked_small_sequence() {
        let p = paper14();
        let seq = p
            .indices_of(&[2, 1, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14])
            .unwrap();
        let e = p.evaluate(&seq);
        // 2 before 1 violates "2 needs 1".
        assert_eq!(e.violations, 1);
        assert!(!e.base_first);
        // pairs: 2->1 conditional (1), 1->3 stable (2), then as identity from 3 on (5->6, 7->8,
        // 8->9 = 1 each, 9->10 = 2, 13->14 = 2): SI = 1 + 2 + 1 + 1 + 1 + 2 + 2 = 10.
        assert_eq!(e.stability_index, 10);
        let expect = p.fitness_of(e.direction_changes, e.tool_changes, 10, false, 1);
        assert_eq!(e.fitness, expect);
    }

    #[test]
    fn bad_sequences_are_named() {
        let p = paper14();
        assert_eq!(p.indices_of(&[1, 2, 99]), Err(SequenceError::Unknown(99)));
        assert_eq!(p.indices_of(&[1, 1]), Err(SequenceError::Repeated(1)));
        assert!(matches!(
            p.indices_of(&[1, 2]),
            Err(SequenceError::Missing(_))
        ));
    }
}
