//! seq.json, the output of `asmplan sequence` and the input of `taskplan`
//! (`"schema": "asmplan/sequence/v1"`).
//!
//! Self-contained: it carries the validated product it was computed for.
//! - `algorithm`: what ran (`sga`, `sga-paper`, `ga-paper`, `exact` or `evaluate`), its
//!   parameters, the number of runs and the seed (run k used seed + k);
//! - `best`: the best sequence of all runs with every part of its fitness (Eq. 1–8);
//! - `optimum` (when the exact solver ran): the proven optimum or the best bound, how many
//!   sequences tie, and the best infeasible fitness where it could be computed;
//! - `runs`: one record per run; `stats`: over all runs (Table 2);
//! - `convergence`: best and mean per generation of the run that produced `best`;
//! - `best_so_far`: per generation, the quartiles over all runs of the best so far (the
//!   convergence figure, Fig. 4 for many runs);
//! - `comparison` (with `--compare`): the same statistics for the other algorithm.
//!
//! Fields may be added; a change that breaks readers bumps the schema to v2.

use serde::{Deserialize, Serialize};

use super::evolution::{GenStat, StopReason};
use super::fitness::Evaluation;
use super::stats::{Quartiles, Stats};
use crate::product::Product;

/// The schema tag of seq.json.
pub const SCHEMA: &str = "asmplan/sequence/v1";

/// The whole seq.json document.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SequenceDoc {
    pub schema: String,
    pub product: Product,
    pub algorithm: AlgorithmInfo,
    pub best: Evaluation,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub optimum: Option<Optimum>,
    pub runs: Vec<RunRecord>,
    pub stats: Stats,
    pub convergence: Vec<GenStat>,
    /// Per generation, the quartiles over all runs of the best FF so far.
    #[serde(skip_serializing_if = "Vec::is_empty", default)]
    pub best_so_far: Vec<Quartiles>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub comparison: Option<Comparison>,
}

/// What ran, with which parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct AlgorithmInfo {
    pub name: String,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub population: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub crossover: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub mutation: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub generations: Option<usize>,
    pub runs: usize,
    pub seed: u64,
    /// Seconds per run when a wall-clock budget was set; the output then depends on timing.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub time_limit: Option<f64>,
}

/// The exact solver's answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Optimum {
    pub fitness: f64,
    pub proven: bool,
    pub method: String,
    /// An upper bound on the best feasible FF (equal to `fitness` when proven).
    pub bound: f64,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub sequence: Option<Vec<u32>>,
    /// How many feasible sequences reach the optimum.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub ties: Option<u64>,
    pub states: usize,
    /// The best FF of any precedence-violating permutation, where it could be computed
    /// (products of up to 15 components); below `fitness` means no infeasible sequence wins.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub best_infeasible: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub note: Option<String>,
}

/// One optimizer run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RunRecord {
    pub seed: u64,
    pub best_fitness: f64,
    pub feasible: bool,
    pub generation_of_best: usize,
    pub generations: usize,
    pub stop: StopReason,
}

/// The other algorithm's results on the same seeds (`--compare`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Comparison {
    pub algorithm: AlgorithmInfo,
    pub best: Evaluation,
    pub stats: Stats,
    pub convergence: Vec<GenStat>,
    #[serde(skip_serializing_if = "Vec::is_empty", default)]
    pub best_so_far: Vec<Quartiles>,
}
