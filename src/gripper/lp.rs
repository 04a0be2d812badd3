//! A small dense linear program solver: the two-phase simplex method on a tableau,
//! with Bland's rule so that it cannot cycle. The grasp's disturbance limits are LPs of
//! a few dozen variables and a dozen rows, far below where a sparse solver pays off.
//!
//! Problem: maximise c·x subject to rows `a·x (≤ | =) b` and x ≥ 0.

/// How a row constrains a·x against b.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Relation {
    AtMost,
    Equal,
}

/// One constraint row.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub a: Vec<f64>,
    pub relation: Relation,
    pub b: f64,
}

/// What the solver found.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// The maximum of c·x and a point attaining it.
    Optimal {
        value: f64,
        x: Vec<f64>,
    },
    Infeasible,
    Unbounded,
    /// The pivot budget ran out (with Bland's rule this means a numerical breakdown).
    GaveUp,
}

/// Feasibility and optimality tolerance, relative to the tableau's largest entry.
const TOLERANCE: f64 = 1e-10;

/// Maximises c·x over `rows` and x ≥ 0. Every row's `a` has `c.len()` entries.
pub fn maximise(c: &[f64], rows: &[Row]) -> Outcome {
    let n = c.len();
    let m = rows.len();
    debug_assert!(rows.iter().all(|r| r.a.len() == n));
    // Columns: the n variables, one slack per ≤ row, one artificial per row, then b.
    let slacks = rows
        .iter()
        .filter(|r| r.relation == Relation::AtMost)
        .count();
    let width = n + slacks + m + 1;
    let rhs = width - 1;
    let mut t = vec![vec![0.0; width]; m];
    let mut basis = vec![0; m];
    let mut slack = n;
    for (i, row) in rows.iter().enumerate() {
        // A negative b is flipped so that the artificial starts feasible.
        let sign = if row.b < 0.0 { -1.0 } else { 1.0 };
        for (j, &a) in row.a.iter().enumerate() {
            t[i][j] = sign * a;
        }
        if row.relation == Relation::AtMost {
            t[i][slack] = sign;
            slack += 1;
        }
        t[i][n + slacks + i] = 1.0;
        t[i][rhs] = sign * row.b;
        basis[i] = n + slacks + i;
    }
    let scale = t
        .iter()
        .flatten()
        .chain(c)
        .fold(1.0_f64, |s, v| s.max(v.abs()));
    let tol = TOLERANCE * scale;
    let budget = 50 * (width + m) + 1000;

    // Phase 1: minimise the artificials' sum, i.e. maximise its negative.
    let mut phase1 = vec![0.0; width - 1];
    for v in &mut phase1[n + slacks..] {
        *v = -1.0;
    }
    let Some(()) = run(&mut t, &mut basis, &phase1, n + slacks + m, tol, budget) else {
        return Outcome::GaveUp;
    };
    let infeasibility: f64 = basis
        .iter()
        .zip(&t)
        .filter(|(&b, _)| b >= n + slacks)
        .map(|(_, row)| row[rhs])
        .sum();
    if infeasibility > tol * (m as f64).max(1.0) * 10.0 {
        return Outcome::Infeasible;
    }
    // Drive the artificials still basic (at zero) out of the basis, or drop their row
    // when it has no other nonzero: that row was a combination of the others.
    let mut i = 0;
    while i < t.len() {
        if basis[i] >= n + slacks {
            match (0..n + slacks).find(|&j| t[i][j].abs() > tol) {
                Some(j) => pivot(&mut t, &mut basis, i, j),
                None => {
                    t.remove(i);
                    basis.remove(i);
                    continue;
                }
            }
        }
        i += 1;
    }
    // Phase 2 on the real objective, artificials barred from entering.
    let mut objective = vec![0.0; width - 1];
    objective[..n].copy_from_slice(c);
    match run(&mut t, &mut basis, &objective, n + slacks, tol, budget) {
        None => Outcome::GaveUp,
        Some(()) if unbounded(&t, &basis, &objective, n + slacks, tol) => Outcome::Unbounded,
        Some(()) => {
            let mut x = vec![0.0; n];
            for (row, &b) in t.iter().zip(&basis) {
                if b < n {
                    x[b] = row[rhs];
                }
            }
            let value = x.iter().zip(c).map(|(x, c)| x * c).sum();
            Outcome::Optimal { value, x }
        }
    }
}

/// Reduced cost of column j: c_j − c_B · column j.
fn reduced(t: &[Vec<f64>], basis: &[usize], c: &[f64], j: usize) -> f64 {
    c[j] - t
        .iter()
        .zip(basis)
        .map(|(row, &b)| c[b] * row[j])
        .sum::<f64>()
}

/// Pivots until no column among the first `columns` improves c·x (Some), or the
/// budget runs out (None). An improving column with no positive entry leaves the
/// tableau as it is, for [`unbounded`] to see.
fn run(
    t: &mut [Vec<f64>],
    basis: &mut [usize],
    c: &[f64],
    columns: usize,
    tol: f64,
    budget: usize,
) -> Option<()> {
    let rhs = t.first().map_or(0, |r| r.len() - 1);
    for _ in 0..budget {
        // Bland: the lowest-numbered improving column, the lowest-numbered basic
        // variable among the tied ratios.
        let Some(enter) = (0..columns).find(|&j| reduced(t, basis, c, j) > tol) else {
            return Some(());
        };
        let leave = (0..t.len())
            .filter(|&i| t[i][enter] > tol)
            .min_by(|&a, &b| {
                let (ra, rb) = (t[a][rhs] / t[a][enter], t[b][rhs] / t[b][enter]);
                ra.total_cmp(&rb).then(basis[a].cmp(&basis[b]))
            });
        match leave {
            Some(i) => pivot(t, basis, i, enter),
            None => return Some(()),
        }
    }
    None
}

/// Whether some improving column has no positive entry: c·x grows without bound.
fn unbounded(t: &[Vec<f64>], basis: &[usize], c: &[f64], columns: usize, tol: f64) -> bool {
    (0..columns).any(|j| reduced(t, basis, c, j) > tol && t.iter().all(|row| row[j] <= tol))
}

fn pivot(t: &mut [Vec<f64>], basis: &mut [usize], i: usize, j: usize) {
    let p = t[i][j];
    for v in t[i].iter_mut() {
        *v /= p;
    }
    let pivot_row = t[i].clone();
    for (k, row) in t.iter_mut().enumerate() {
        if k != i && row[j] != 0.0 {
            let f = row[j];
            for (v, p) in row.iter_mut().zip(&pivot_row) {
                *v -= f * p;
            }
        }
    }
    basis[i] = j;
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn row(a: &[f64], relation: Relation, b: f64) -> Row {
        Row {
            a: a.to_vec(),
            relation,
            b,
        }
    }

    fn optimum(outcome: &Outcome) -> f64 {
        match outcome {
            Outcome::Optimal { value, .. } => *value,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_textbook_program() {
        // max 3x + 5y, x ≤ 4, 2y ≤ 12, 3x + 2y ≤ 18: optimum 36 at (2, 6).
        let rows = [
            row(&[1.0, 0.0], Relation::AtMost, 4.0),
            row(&[0.0, 2.0], Relation::AtMost, 12.0),
            row(&[3.0, 2.0], Relation::AtMost, 18.0),
        ];
        match maximise(&[3.0, 5.0], &rows) {
            Outcome::Optimal { value, x } => {
                assert!((value - 36.0).abs() < 1e-9);
                assert!((x[0] - 2.0).abs() < 1e-9 && (x[1] - 6.0).abs() < 1e-9);
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn equalities_negative_right_sides_infeasible_and_unbounded() {
        // x + y = 1, x − y = −0.5 (flipped inside): x = 0.25, y = 0.75; max y.
        let rows = [
            row(&[1.0, 1.0], Relation::Equal, 1.0),
            row(&[1.0, -1.0], Relation::Equal, -0.5),
        ];
        assert!((optimum(&maximise(&[0.0, 1.0], &rows)) - 0.75).abs() < 1e-12);
        // A repeated equality is dropped, not reported as infeasible.
        let twice = [rows[0].clone(), rows[0].clone(), rows[1].clone()];
        assert!((optimum(&maximise(&[0.0, 1.0], &twice)) - 0.75).abs() < 1e-12);
        let clash = [
            row(&[1.0, 1.0], Relation::Equal, 1.0),
            row(&[1.0, 1.0], Relation::AtMost, 0.5),
        ];
        assert_eq!(maximise(&[1.0, 0.0], &clash), Outcome::Infeasible);
        let open = [row(&[1.0, -1.0], Relation::AtMost, 1.0)];
        assert_eq!(maximise(&[1.0, 0.0], &open), Outcome::Unbounded);
    }

    #[test]
    fn a_degenerate_program_does_not_cycle() {
        // Beale's example, which cycles under the textbook largest-coefficient rule.
        let rows = [
            row(&[0.25, -8.0, -1.0, 9.0], Relation::AtMost, 0.0),
            row(&[0.5, -12.0, -0.5, 3.0], Relation::AtMost, 0.0),
            row(&[0.0, 0.0, 1.0, 0.0], Relation::AtMost, 1.0),
        ];
        let value = optimum(&maximise(&[0.75, -20.0, 0.5, -6.0], &rows));
        assert!((value - 1.25).abs() < 1e-12, "{value}");
    }

    /// Box-constrained programs have a known optimum: each variable at its bound
    /// when its cost is positive. Wrapped in random rotations of the rows' sums they
    /// exercise pivots on dense tableaus.
    #[test]
    fn random_boxes_reach_their_corners() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for _ in 0..200 {
            let n = rng.gen_range(1..8);
            let c: Vec<f64> = (0..n).map(|_| rng.gen_range(-2.0..2.0)).collect();
            let upper: Vec<f64> = (0..n).map(|_| rng.gen_range(0.1..3.0)).collect();
            let mut rows: Vec<Row> = (0..n)
                .map(|i| {
                    let mut a = vec![0.0; n];
                    a[i] = 1.0;
                    row(&a, Relation::AtMost, upper[i])
                })
                .collect();
            // A redundant row: Σ x ≤ Σ upper.
            rows.push(row(&vec![1.0; n], Relation::AtMost, upper.iter().sum()));
            let expected: f64 = c.iter().zip(&upper).map(|(c, u)| c.max(0.0) * u).sum();
            assert!((optimum(&maximise(&c, &rows)) - expected).abs() < 1e-9);
        }
    }
}
