//! `asmplan bind plan.json parts.json [--fixture fixture.json]`: the robot program.
//! A part missing from the bin stops binding with "No match found" (exit 3); the
//! program up to that step is written only with `--partial`.

use std::path::PathBuf;

use anyhow::{anyhow, bail, Context, Result};
use clap::Args;

use super::args::Format;
use super::io::{check_outputs, is_stdio, parse_doc, read_input, write_output};
use super::Exit;
use crate::bind::{bind, text, FixtureDoc, ProgramDoc, FIXTURE_SCHEMA};
use crate::taskplan::{PlanDoc, SCHEMA as PLAN_SCHEMA};
use crate::vision::locate::{PartsDoc, SCHEMA as PARTS_SCHEMA};

#[derive(Debug, Args)]
pub struct BindArgs {
    /// plan.json from `asmplan taskplan` (`-` reads standard input).
    pub plan: PathBuf,
    /// parts.json from `asmplan locate --calibration` (`-` reads standard input).
    pub parts: PathBuf,
    /// fixture.json: each part's place on the assembly jig (`{"schema":
    /// "asmplan/fixture/v1", "places": [{"part", "x_mm", "y_mm", "angle_deg"}]}`, a part of
    /// several pieces once per piece). Without it the places are the controller's taught
    /// points `jig:PART`.
    #[arg(long, value_name = "FILE")]
    pub fixture: Option<PathBuf>,
    /// When a part is missing, still write the program up to its step (exit 3 all the same).
    #[arg(long)]
    pub partial: bool,
    /// Output format: program.json, or numbered robot instructions.
    #[arg(long, value_enum, default_value_t = Format::Json)]
    pub format: Format,
    /// Write here instead of standard output.
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
}

/// Runs `asmplan bind`.
///
/// # Errors
/// Unreadable or unfit inputs; `Exit` with code 3 when a part is missing.
pub fn run(args: &BindArgs) -> Result<()> {
    let stdin_inputs = [Some(&args.plan), Some(&args.parts), args.fixture.as_ref()]
        .into_iter()
        .flatten()
        .filter(|p| is_stdio(p))
        .count();
    if stdin_inputs > 1 {
        bail!(
            "only one of plan.json, parts.json and --fixture can be read from standard input (-)"
        );
    }
    check_outputs(&[("-o", args.output.as_deref())])?;
    let plan_in = read_input(&args.plan)?;
    let plan: PlanDoc = parse_doc(
        &plan_in,
        PLAN_SCHEMA,
        "bind",
        "the output of asmplan taskplan",
    )?;
    let parts_in = read_input(&args.parts)?;
    let parts: PartsDoc = parse_doc(
        &parts_in,
        PARTS_SCHEMA,
        "bind",
        "the output of asmplan locate",
    )?;
    let fixture = match &args.fixture {
        Some(path) => {
            let input = read_input(path)?;
            let f: FixtureDoc = parse_doc(
                &input,
                FIXTURE_SCHEMA,
                "bind --fixture",
                "a file you write; see asmplan bind --help",
            )?;
            Some(f)
        }
        None => None,
    };
    let doc = bind(&plan, &parts, fixture.as_ref())
        .map_err(|e| anyhow!("{} and {}: {e}", plan_in.name, parts_in.name))?;
    if doc.complete || args.partial {
        write_output(args.output.as_deref(), &render(&doc, args.format)?)?;
    }
    match &doc.stopped {
        None => Ok(()),
        Some(stop) => Err(Exit {
            code: 3,
            message: format!(
                "{}: {}{}",
                parts_in.name,
                stop.message,
                if args.partial {
                    "; the program up to that step was written"
                } else {
                    "; nothing was written (--partial writes the program up to that step)"
                }
            ),
        }
        .into()),
    }
}

/// program.json, or the numbered instructions.
///
/// # Errors
/// Serialisation cannot fail for these types; the error is passed on all the same.
pub fn render(doc: &ProgramDoc, format: Format) -> Result<Vec<u8>> {
    Ok(match format {
        Format::Text => text(doc).into_bytes(),
        Format::Json => {
            let mut v = serde_json::to_vec_pretty(doc).context("serialising program.json")?;
            v.push(b'\n');
            v
        }
    })
}
