//! Statistics over many runs (Table 2): success rate against a proven optimum, mean
//! best, median generation of the best.

use serde::{Deserialize, Serialize};

use super::evolution::{Evolution, GenStat};

/// The `stats` block of seq.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Stats {
    pub runs: usize,
    /// Share of runs whose best equals the optimum (within 1e-9); only with a known optimum.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub success_rate: Option<f64>,
    pub mean_best: f64,
    /// Share of runs whose answer satisfies every precedence.
    pub feasible_rate: f64,
    /// Median over runs of the generation at which the final best was first reached.
    pub median_generation_of_best: f64,
}

/// Median of a list (mean of the middle two for an even count; 0 for none).
///
/// ```
/// use asmplan::sequence::stats::median;
/// assert_eq!(median(&mut [19.0, 3.0, 7.0]), 7.0);
/// assert_eq!(median(&mut [4.0, 1.0]), 2.5);
/// ```
pub fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        (v[m - 1] + v[m]) / 2.0
    }
}

/// The `q`-quantile of sorted values, interpolating linearly between neighbours (so
/// that the 0.5-quantile is [`median`]).
fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let at = q * (sorted.len() - 1) as f64;
    let (lo, hi) = (at.floor() as usize, at.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (at - lo as f64)
}

/// The spread over runs of the best fitness found so far, at one generation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Quartiles {
    pub generation: usize,
    /// The lower quartile over runs.
    pub lower: f64,
    pub median: f64,
    /// The upper quartile over runs.
    pub upper: f64,
}

/// The most generations [`best_so_far`] reports: beyond it, generations are sampled
/// evenly (and the last one always), which keeps seq.json small for long runs.
pub const MAX_QUARTILE_POINTS: usize = 1000;

/// Per generation, the quartiles over runs of each run's best fitness so far (Fig. 4
/// drawn for many runs). A run that stopped early keeps its final best: it would
/// not have got worse.
pub fn best_so_far(histories: &[&[GenStat]]) -> Vec<Quartiles> {
    let Some(last) = histories
        .iter()
        .filter_map(|h| h.last())
        .map(|g| g.generation)
        .max()
    else {
        return Vec::new();
    };
    let step = last.div_ceil(MAX_QUARTILE_POINTS).max(1);
    let mut at: Vec<usize> = (0..=last).step_by(step).collect();
    if at.last() != Some(&last) {
        at.push(last);
    }
    // One cursor per run, moved forward through its history.
    let mut cursor = vec![(0usize, f64::NEG_INFINITY); histories.len()];
    let mut values = Vec::with_capacity(histories.len());
    at.into_iter()
        .map(|generation| {
            values.clear();
            for (h, (next, best)) in histories.iter().zip(cursor.iter_mut()) {
                while *next < h.len() && h[*next].generation <= generation {
                    *best = best.max(h[*next].best);
                    *next += 1;
                }
                if best.is_finite() {
                    values.push(*best);
                }
            }
            values.sort_by(f64::total_cmp);
            Quartiles {
                generation,
                lower: quantile(&values, 0.25),
                median: quantile(&values, 0.5),
                upper: quantile(&values, 0.75),
            }
        })
        .collect()
}

/// Whether a fitness equals the optimum (the tolerance absorbs summation order).
pub fn reaches(fitness: f64, optimum: f64) -> bool {
    fitness >= optimum - 1e-9
}

/// Summarises runs; `optimum` is the proven best feasible FF when known.
pub fn summarize(runs: &[Evolution], optimum: Option<f64>) -> Stats {
    let k = runs.len();
    let per = |f: &dyn Fn(&Evolution) -> bool| {
        if k == 0 {
            0.0
        } else {
            runs.iter().filter(|e| f(e)).count() as f64 / k as f64
        }
    };
    let mut gens: Vec<f64> = runs.iter().map(|e| e.generation_of_best as f64).collect();
    Stats {
        runs: k,
        success_rate: optimum.map(|o| {
            per(&|e: &Evolution| e.evaluation.feasible && reaches(e.evaluation.fitness, o))
        }),
        mean_best: if k == 0 {
            0.0
        } else {
            runs.iter().map(|e| e.evaluation.fitness).sum::<f64>() / k as f64
        },
        feasible_rate: per(&|e: &Evolution| e.evaluation.feasible),
        median_generation_of_best: median(&mut gens),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn history(bests: &[f64]) -> Vec<GenStat> {
        bests
            .iter()
            .enumerate()
            .map(|(generation, &best)| GenStat {
                generation,
                best,
                mean: best,
            })
            .collect()
    }

    /// Checked against numpy's default (linear) percentiles of the same columns:
    /// np.percentile([[1,2,0,5],[1,3,0,5],[1,3,0,5]], [25,50,75], axis=1) etc.
    #[test]
    fn best_so_far_keeps_each_runs_maximum_and_carries_short_runs() {
        // A GA without elitism can lose its best; the best so far cannot drop.
        let a = history(&[1.0, 3.0, 2.0]);
        let b = history(&[2.0, 2.0]);
        let c = history(&[0.0, 0.0, 0.0]);
        let d = history(&[5.0]);
        let q = best_so_far(&[&a, &b, &c, &d]);
        let rows: Vec<(usize, f64, f64, f64)> = q
            .iter()
            .map(|r| (r.generation, r.lower, r.median, r.upper))
            .collect();
        // Generation 0: [1, 2, 0, 5]; 1 and 2: [3, 2, 0, 5].
        assert_eq!(
            rows,
            vec![(0, 0.75, 1.5, 2.75), (1, 1.5, 2.5, 3.5), (2, 1.5, 2.5, 3.5)]
        );
        assert_eq!(
            quantile(&[1.0, 2.0, 3.0, 4.0], 0.5),
            median(&mut [4.0, 1.0, 3.0, 2.0])
        );
    }

    #[test]
    fn long_runs_are_sampled_and_end_on_the_last_generation() {
        let long: Vec<f64> = (0..=2500).map(f64::from).collect();
        let q = best_so_far(&[&history(&long)]);
        assert!(q.len() <= MAX_QUARTILE_POINTS + 1, "{}", q.len());
        assert_eq!(q.last().map(|r| r.generation), Some(2500));
        assert_eq!(q.last().map(|r| r.median), Some(2500.0));
        assert!(best_so_far(&[]).is_empty());
    }

    #[test]
    fn median_odd_and_even() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 2.0, 3.0]), 2.5);
        assert_eq!(median(&mut []), 0.0);
    }
}
