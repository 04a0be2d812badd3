//! `asmplan report DIR`: DIR/report.html over the stage outputs in DIR (see
//! [`crate::report`] for what it shows). The files are found by the names `demo`
//! writes; a file that is there but unreadable is an error, one that is absent leaves
//! its section saying so.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;

use super::io::{parse_doc, read_input, write_file};
use crate::bind::SCHEMA as PROGRAM_SCHEMA;
use crate::report::{html, GraspRun, InspectRun, Picture, Sources};
use crate::sequence::document::SCHEMA as SEQUENCE_SCHEMA;
use crate::taskplan::SCHEMA as PLAN_SCHEMA;
use crate::vision::calibrate::SCHEMA as CALIB_SCHEMA;
use crate::vision::inspect::SCHEMA as INSPECT_SCHEMA;
use crate::vision::locate::SCHEMA as PARTS_SCHEMA;

#[derive(Debug, Args)]
pub struct ReportArgs {
    /// The folder of stage outputs: seq.json, seq-*.json, convergence.svg, plan.json,
    /// calib.json, parts.json, scene-truth.json, overlay.png, program.json, program.txt,
    /// inspect-NAME.json (+ stage-NAME.png, stage-reference.png), grasp-NAME.json (+
    /// -joints.svg, -poses.svg).
    pub dir: PathBuf,
    /// Write here instead of DIR/report.html.
    #[arg(long, short)]
    pub output: Option<PathBuf>,
}

/// Runs `asmplan report`.
///
/// # Errors
/// The folder cannot be read, or a file in it is not what its name says.
pub fn run(args: &ReportArgs, quiet: bool) -> Result<()> {
    let out = args
        .output
        .clone()
        .unwrap_or_else(|| args.dir.join("report.html"));
    write_to(&args.dir, &out)?;
    if !quiet {
        eprintln!("wrote {}", out.display());
    }
    Ok(())
}

/// Writes DIR/report.html; returns its path.
///
/// # Errors
/// As [`run`].
pub fn write(dir: &Path) -> Result<PathBuf> {
    let out = dir.join("report.html");
    write_to(dir, &out)?;
    Ok(out)
}

fn write_to(dir: &Path, out: &Path) -> Result<()> {
    let sources = gather(dir)?;
    write_file(out, html(&sources).as_bytes())
}

fn doc<T: serde::de::DeserializeOwned>(
    dir: &Path,
    name: &str,
    schema: &str,
    producer: &str,
) -> Result<Option<T>> {
    let path = dir.join(name);
    if !path.exists() {
        return Ok(None);
    }
    parse_doc(&read_input(&path)?, schema, "report", producer).map(Some)
}

fn picture(dir: &Path, name: &str, caption: &str) -> Result<Option<Picture>> {
    let path = dir.join(name);
    if !path.exists() {
        return Ok(None);
    }
    let bytes = std::fs::read(&path).with_context(|| format!("{}: cannot read", path.display()))?;
    let mime = if name.ends_with(".svg") {
        "image/svg+xml"
    } else if bytes.starts_with(b"\x89PNG") {
        "image/png"
    } else {
        anyhow::bail!("{}: not a PNG image", path.display());
    };
    Ok(Some(Picture {
        caption: caption.to_string(),
        mime,
        bytes,
    }))
}

/// The stems of DIR's files named PREFIX-STEM.json, sorted.
fn stems(dir: &Path, prefix: &str) -> Result<Vec<String>> {
    let mut out: Vec<String> = std::fs::read_dir(dir)
        .with_context(|| format!("{}: cannot read the folder", dir.display()))?
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter_map(|n| {
            n.strip_prefix(prefix)?
                .strip_suffix(".json")
                .map(str::to_string)
        })
        .collect();
    out.sort();
    Ok(out)
}

fn gather(dir: &Path) -> Result<Sources> {
    let mut s = Sources {
        folder: dir.display().to_string(),
        sequence: doc(
            dir,
            "seq.json",
            SEQUENCE_SCHEMA,
            "the output of asmplan sequence",
        )?,
        convergence: picture(
            dir,
            "convergence.svg",
            "Best and mean fitness per generation (Fig. 4)",
        )?,
        plan: doc(
            dir,
            "plan.json",
            PLAN_SCHEMA,
            "the output of asmplan taskplan",
        )?,
        calibration: doc(
            dir,
            "calib.json",
            CALIB_SCHEMA,
            "the output of asmplan calibrate",
        )?,
        parts: doc(
            dir,
            "parts.json",
            PARTS_SCHEMA,
            "the output of asmplan locate",
        )?,
        overlay: picture(
            dir,
            "overlay.png",
            "The bin with every match: turned rectangle, centre and direction",
        )?,
        program: doc(
            dir,
            "program.json",
            PROGRAM_SCHEMA,
            "the output of asmplan bind",
        )?,
        ..Sources::default()
    };
    let truth = dir.join("scene-truth.json");
    if truth.exists() {
        let input = read_input(&truth)?;
        s.truth = Some(
            serde_json::from_str(&input.text)
                .with_context(|| format!("{}: not a scene truth list", input.name))?,
        );
    }
    s.reference = picture(
        dir,
        "stage-reference.png",
        "stage-reference.png: the stored image of the correct stage",
    )?;
    let text = dir.join("program.txt");
    if text.exists() {
        s.program_text = Some(read_input(&text)?.text);
    }
    for stem in stems(dir, "seq-")? {
        if let Some(d) = doc(
            dir,
            &format!("seq-{stem}.json"),
            SEQUENCE_SCHEMA,
            "the output of asmplan sequence",
        )? {
            s.other_sequences.push(d);
        }
    }
    for stem in stems(dir, "inspect-")? {
        let Some(d) = doc(
            dir,
            &format!("inspect-{stem}.json"),
            INSPECT_SCHEMA,
            "the output of asmplan inspect --format json",
        )?
        else {
            continue;
        };
        s.inspections.push(InspectRun {
            picture: picture(
                dir,
                &format!("stage-{stem}.png"),
                &format!("stage-{stem}.png"),
            )?,
            name: stem,
            doc: d,
        });
    }
    for stem in stems(dir, "grasp-")? {
        let path = dir.join(format!("grasp-{stem}.json"));
        let input = read_input(&path)?;
        let value: serde_json::Value = serde_json::from_str(&input.text)
            .with_context(|| format!("{}: not JSON", input.name))?;
        if value.get("schema").and_then(|v| v.as_str()) != Some(crate::gripper::document::SCHEMA) {
            anyhow::bail!("{}: not a grasp document (asmplan grasp)", input.name);
        }
        let mut pictures = Vec::new();
        for (suffix, caption) in [
            (
                "-joints.svg",
                "joint angles, tendon force and contact forces (Fig. 14)",
            ),
            (
                "-poses.svg",
                "the finger poses as the grasp closes (Fig. 15, 16)",
            ),
        ] {
            if let Some(p) = picture(dir, &format!("grasp-{stem}{suffix}"), caption)? {
                pictures.push(p);
            }
        }
        s.grasps.push(GraspRun {
            name: stem,
            doc: value,
            pictures,
        });
    }
    Ok(s)
}
