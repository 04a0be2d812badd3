//! `asmplan taskplan seq.json`: the task-level plan of a sequence (Fig. 8),
//! from the embedded knowledge base plus any `--rules` files.

use std::path::PathBuf;

use anyhow::{anyhow, bail, Context, Result};
use clap::Args;

use super::io::{parse_doc, read_input, write_output, Input};
use super::sequence::Format;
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
    #[arg(long, default_value_t = 1_000_000)]
    pub max_firings: u64,
    /// Write here instead of standard output.
    #[arg(long, short)]
    pub output: Option<PathBuf>,
}

pub fn run(args: &TaskplanArgs) -> Result<()> {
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
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        files.push((path.display().to_string(), text));
    }
    let extra: Vec<RuleFile> = files
        .iter()
        .map(|(name, text)| RuleFile { name, text })
        .collect();
    let limits = Limits {
        max_firings: Some(args.max_firings),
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
