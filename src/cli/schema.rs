//! `asmplan schema NAME`: print the JSON Schema of one document.

use anyhow::{bail, Result};
use clap::Args;

use super::io::write_output;
use crate::schema::{find, render, DOCUMENTS};

#[derive(Debug, Args)]
pub struct SchemaArgs {
    /// The document: product, sequence, taskplan, points, calibrate, locate,
    /// scene-truth, inspect, fixture, program, gripper, grasp, grasp-sweep; or `list`.
    pub name: String,
}

/// Runs `asmplan schema`.
///
/// # Errors
/// An unknown name (the message lists the names).
pub fn run(args: &SchemaArgs) -> Result<()> {
    if args.name == "list" {
        let mut text = String::new();
        for d in DOCUMENTS {
            text += &format!("{:<12} {:<26} {}\n", d.name, d.file, d.what);
        }
        return write_output(None, text.as_bytes());
    }
    match find(&args.name) {
        Some(doc) => write_output(None, render(doc).as_bytes()),
        None => {
            let names: Vec<_> = DOCUMENTS.iter().map(|d| d.name).collect();
            let hint = crate::vocabulary::did_you_mean(&args.name, &names);
            bail!(
                "no document called {:?}; the documents are: {}{hint}",
                args.name,
                names.join(", ")
            )
        }
    }
}
