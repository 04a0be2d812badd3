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

/// Rounds of each phase, each ended by recomputing the tableau from the rows.
const REFINEMENTS: usize = 2;

/// Degenerate pivots in a row after which the entering rule becomes Bland's.
const STALL: usize = 50;

/// The smallest pivot, relative to the tableau's largest entry: dividing by less
/// loses more digits than the answer can spare.
const PIVOT: f64 = 1e-7;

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
    // The rows as built, and which of them are still in the tableau: each phase
    // ends by recomputing the tableau from them and its basis (B⁻¹ [A | b]), which
    // clears the rounding that pivoting on a dense tableau gathers.
    let original = t.clone();
    let mut kept: Vec<usize> = (0..m).collect();
    let tol = TOLERANCE * scale;
    let budget = 50 * (width + m) + 1000;

    // Phase 1: minimise the artificials' sum, i.e. maximise its negative.
    let mut phase1 = vec![0.0; width - 1];
    for v in &mut phase1[n + slacks..] {
        *v = -1.0;
    }
    let pivot_tol = PIVOT * scale;
    for _ in 0..REFINEMENTS {
        let Some(()) = run(
            &mut t,
            &mut basis,
            &phase1,
            n + slacks + m,
            [tol, pivot_tol],
            budget,
        ) else {
            return Outcome::GaveUp;
        };
        match refactor(&original, &kept, &basis) {
            Some(fresh) => t = fresh,
            None => return Outcome::GaveUp,
        }
    }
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
            // The largest entry: a tiny pivot would blow the tableau up.
            let best = (0..n + slacks)
                .max_by(|&a, &b| t[i][a].abs().total_cmp(&t[i][b].abs()))
                .filter(|&j| t[i][j].abs() > PIVOT * scale);
            match best {
                Some(j) => pivot(&mut t, &mut basis, i, j),
                None => {
                    t.remove(i);
                    basis.remove(i);
                    kept.remove(i);
                    continue;
                }
            }
        }
        i += 1;
    }
    // Phase 2 on the real objective, artificials barred from entering.
    let mut objective = vec![0.0; width - 1];
    objective[..n].copy_from_slice(c);
    let mut finished = Some(());
    for _ in 0..REFINEMENTS {
        finished = run(
            &mut t,
            &mut basis,
            &objective,
            n + slacks,
            [tol, pivot_tol],
            budget,
        );
        match refactor(&original, &kept, &basis) {
            Some(fresh) => t = fresh,
            None => return Outcome::GaveUp,
        }
    }
    match finished {
        None => Outcome::GaveUp,
        Some(()) if unbounded(&t, &basis, &objective, n + slacks, [tol, pivot_tol]) => {
            Outcome::Unbounded
        }
        Some(()) => {
            let mut x = vec![0.0; n];
            for (row, &b) in t.iter().zip(&basis) {
                if b < n {
                    x[b] = row[rhs];
                }
            }
            // The tableau is checked against the rows it came from: rounding that
            // went too far is a failure to say, not an answer to give.
            if !feasible(rows, &x, 1e-7 * scale) {
                return Outcome::GaveUp;
            }
            let value = x.iter().zip(c).map(|(x, c)| x * c).sum();
            Outcome::Optimal { value, x }
        }
    }
}

/// The tableau B⁻¹ [A | b] of the `kept` rows of `original` for `basis`, with
/// right-hand sides a rounding below zero set to zero; None when B is singular.
fn refactor(original: &[Vec<f64>], kept: &[usize], basis: &[usize]) -> Option<Vec<Vec<f64>>> {
    let r = kept.len();
    let width = original.first().map_or(0, Vec::len);
    let b = nalgebra::DMatrix::from_fn(r, r, |i, j| original[kept[i]][basis[j]]);
    let a = nalgebra::DMatrix::from_fn(r, width, |i, j| original[kept[i]][j]);
    let lu = b.lu();
    let solved = lu.solve(&a)?;
    if !solved.iter().all(|v| v.is_finite()) {
        return None;
    }
    Some(
        (0..r)
            .map(|i| {
                let mut row: Vec<f64> = (0..width).map(|j| solved[(i, j)]).collect();
                let last = width - 1;
                row[last] = row[last].max(0.0);
                // The basic columns are exactly unit vectors.
                for (k, &bj) in basis.iter().enumerate() {
                    row[bj] = if k == i { 1.0 } else { 0.0 };
                }
                row
            })
            .collect(),
    )
}

/// Whether x satisfies every row to within `tol`.
fn feasible(rows: &[Row], x: &[f64], tol: f64) -> bool {
    rows.iter().all(|r| {
        let ax: f64 = r.a.iter().zip(x).map(|(a, x)| a * x).sum();
        match r.relation {
            Relation::Equal => (ax - r.b).abs() <= tol,
            Relation::AtMost => ax <= r.b + tol,
        }
    })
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
/// budget runs out (None). An improving column with no entry above the pivot
/// tolerance leaves the tableau as it is, for [`unbounded`] to see. `tols` holds the
/// optimality and the pivot tolerance.
fn run(
    t: &mut [Vec<f64>],
    basis: &mut [usize],
    c: &[f64],
    columns: usize,
    tols: [f64; 2],
    budget: usize,
) -> Option<()> {
    let [tol, pivot_tol] = tols;
    let rhs = t.first().map_or(0, |r| r.len() - 1);
    // Dantzig's rule (the most improving column) with Harris's ratio test (of the
    // rows whose step is within the tolerance of the shortest, the largest pivot):
    // large pivots keep the dense tableau accurate. After a run of degenerate pivots
    // (no progress) the rule becomes Bland's (the lowest-numbered improving column,
    // the lowest-numbered leaving variable), which cannot cycle, until progress
    // resumes. Right-hand sides a rounding below zero count as zero. An improving
    // column with no pivot is passed over; [`unbounded`] judges it at the end.
    let mut stalled = 0;
    for _ in 0..budget {
        let bland = stalled > STALL;
        let mut improving: Vec<(usize, f64)> = (0..columns)
            .map(|j| (j, reduced(t, basis, c, j)))
            .filter(|&(_, d)| d > tol)
            .collect();
        if !bland {
            improving.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        }
        let mut step = None;
        for &(enter, _) in &improving {
            let rows = || (0..t.len()).filter(|&i| t[i][enter] > pivot_tol);
            let ratio = |i: usize| t[i][rhs].max(0.0) / t[i][enter];
            let leave = if bland {
                rows().min_by(|&a, &b| ratio(a).total_cmp(&ratio(b)).then(basis[a].cmp(&basis[b])))
            } else {
                let bound = rows()
                    .map(|i| (t[i][rhs].max(0.0) + tol) / t[i][enter])
                    .fold(f64::INFINITY, f64::min);
                rows().filter(|&i| ratio(i) <= bound).max_by(|&a, &b| {
                    t[a][enter]
                        .total_cmp(&t[b][enter])
                        .then(basis[b].cmp(&basis[a]))
                })
            };
            if let Some(i) = leave {
                step = Some((i, enter));
                break;
            }
        }
        let Some((i, enter)) = step else {
            return Some(());
        };
        let degenerate = t[i][rhs] <= tol;
        pivot(t, basis, i, enter);
        for row in t.iter_mut() {
            if row[rhs] < 0.0 {
                row[rhs] = 0.0;
            }
        }
        stalled = if degenerate { stalled + 1 } else { 0 };
    }
    None
}

/// Whether some improving column has no positive entry: c·x grows without bound.
fn unbounded(t: &[Vec<f64>], basis: &[usize], c: &[f64], columns: usize, tols: [f64; 2]) -> bool {
    let [tol, pivot_tol] = tols;
    (0..columns).any(|j| reduced(t, basis, c, j) > tol && t.iter().all(|row| row[j] <= pivot_tol))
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
