//! `asmplan taskplan seq.json`: the task-level plan of a sequence (Fig. 8),
//! from the embedded knowledge base plus any `--rules` files.

use std::path::PathBuf;

use anyhow::{anyhow, bail, Result};
use clap::Args;

use super::args::Format;
use super::args::{u64_in, DEFAULT_MAX_FIRINGS};
use super::io::{check_outputs, parse_doc, read_input, write_output, Input};
use crate::rules::engine::DEFAULT_MAX_STEPS;
use crate::rules::Limits;
use crate::sequence::document::{SequenceDoc, SCHEMA as SEQUENCE_SCHEMA};
use crate::taskplan::{facts_clp, plan, RuleFile};

#[derive(Debug, Args)]
pub struct TaskplanArgs {
    /// seq.json from `asmplan sequence` (`-` reads standard input).
    pub input: PathBuf,
    /// Output format: the plan document, or the printed plan alone.
    #[arg(long, value_enum, default_value_t = Format::Json)]
    pub format: Format,
    /// CLIPS files loaded after the embedded knowledge base (to add or redefine rules).
    #[arg(long = "rules", value_name = "FILE.clp")]
    pub rules: Vec<PathBuf>,
    /// Print the deffacts the plan is computed from, and stop.
    #[arg(long)]
    pub emit_facts: bool,
    /// Stop with an error after this many rule firings.
    #[arg(long, default_value_t = DEFAULT_MAX_FIRINGS, value_parser = |s: &str| u64_in(s, 1, 1_000_000_000_000))]
    pub max_firings: u64,
    /// Stop with an error after this many loop iterations and deffunction calls.
    #[arg(long, default_value_t = DEFAULT_MAX_STEPS, value_parser = |s: &str| u64_in(s, 1, 1_000_000_000_000))]
    pub max_steps: u64,
    /// Write here instead of standard output.
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
}

pub fn run(args: &TaskplanArgs) -> Result<()> {
    check_outputs(&[("-o", args.output.as_deref())])?;
    let input = read_input(&args.input)?;
    let doc = parse_sequence_doc(&input)?;
    let sequence = doc.best.sequence.clone();
    if args.emit_facts {
        return write_output(
            args.output.as_deref(),
            facts_clp(&doc.product, &sequence).as_bytes(),
        );
    }
    let mut files = Vec::new();
    for path in &args.rules {
        let input = read_input(path)?;
        files.push((input.name, input.text));
    }
    let extra: Vec<RuleFile> = files
        .iter()
        .map(|(name, text)| RuleFile { name, text })
        .collect();
    let limits = Limits {
        max_firings: Some(args.max_firings),
        max_steps: args.max_steps,
        ..Limits::default()
    };
    let plan = plan(&doc.product, &sequence, &extra, limits).map_err(|e| anyhow!("{e}"))?;
    let bytes = match args.format {
        Format::Text => plan.text.into_bytes(),
        Format::Json => {
            let mut s = serde_json::to_string_pretty(&plan)?;
            s.push('\n');
            s.into_bytes()
        }
    };
    write_output(args.output.as_deref(), &bytes)
}

/// Read seq.json, checking its schema first and the product after.
pub fn parse_sequence_doc(input: &Input) -> Result<SequenceDoc> {
    let name = &input.name;
    let doc: SequenceDoc = parse_doc(
        input,
        SEQUENCE_SCHEMA,
        "taskplan",
        "the output of asmplan sequence",
    )?;
    doc.product
        .validate()
        .map_err(|e| anyhow!("{name}: product: {}", e.message))?;
    let mut ids: Vec<u32> = doc.best.sequence.clone();
    ids.sort_unstable();
    let mut expected: Vec<u32> = doc.product.components.iter().map(|c| c.id).collect();
    expected.sort_unstable();
    if ids != expected {
        bail!("{name}: best.sequence is not a permutation of the product's component ids");
    }
    Ok(doc)
}
