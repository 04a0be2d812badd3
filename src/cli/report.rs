//! `asmplan report DIR`: DIR/report.html over the stage outputs in DIR (see
//! [`crate::report`] for what it shows). The files are found by the names `demo`
//! writes; a file that is there but unreadable is an error, one that is absent leaves
//! its section saying so.

use crate::report::names;
use crate::vision::scene::{TruthDoc, TRUTH_SCHEMA};
use std::cell::Cell;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;

use super::io::{
    check_outputs, exists, parse_doc, read_bytes, text_of, write_output, Input, MAX_IMAGE_BYTES,
    MAX_TEXT_BYTES,
};
use crate::bind::SCHEMA as PROGRAM_SCHEMA;
use crate::report::{html, GraspRun, InspectRun, Picture, Sources};
use crate::robot::document::SCHEMA as ROBOT_SCHEMA;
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
    /// -joints.svg, -poses.svg), robot.json (+ robot-joints.svg, robot-poses.svg).
    pub dir: PathBuf,
    /// Write here instead of DIR/report.html.
    #[arg(short, long, value_name = "FILE")]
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
        .unwrap_or_else(|| args.dir.join(names::REPORT));
    write_to(&args.dir, &out)?;
    if !quiet {
        eprintln!("wrote {}", out.display());
    }
    Ok(())
}

/// Writes DIR/report.html over the files in DIR, titled with the folder `shown` (the
/// demo builds its folder elsewhere first).
///
/// # Errors
/// As [`run`].
pub fn write(dir: &Path, shown: &Path) -> Result<()> {
    let mut sources = gather(&Folder::new(dir))?;
    sources.folder = shown.display().to_string();
    write_output(Some(&dir.join(names::REPORT)), html(&sources).as_bytes())
}

fn write_to(dir: &Path, out: &Path) -> Result<()> {
    check_outputs(&[("-o", Some(out))])?;
    let sources = gather(&Folder::new(dir))?;
    write_output(Some(out), html(&sources).as_bytes())
}

/// The most a report reads from its folder, all files together: every image is inlined
/// into one page, which a browser must still open.
const MAX_REPORT_BYTES: u64 = 256 << 20;

/// The most files of one kind (seq-*, inspect-*, grasp-*) a report shows.
const MAX_RUNS: usize = 100;

/// The folder a report reads, with what is left of its reading budget.
struct Folder<'a> {
    dir: &'a Path,
    left: Cell<u64>,
}

impl Folder<'_> {
    fn new(dir: &Path) -> Folder<'_> {
        Folder {
            dir,
            left: Cell::new(MAX_REPORT_BYTES),
        }
    }

    /// The file `name` if it is there (absent: None), read within the budget.
    fn read(&self, name: &str, cap: u64) -> Result<Option<(PathBuf, Vec<u8>)>> {
        let path = self.dir.join(name);
        if !exists(&path) {
            return Ok(None);
        }
        let bytes = read_bytes(&path, cap.min(self.left.get())).with_context(|| {
            format!(
                "the report reads at most {} MB in all",
                MAX_REPORT_BYTES >> 20
            )
        })?;
        self.left.set(self.left.get() - bytes.len() as u64);
        Ok(Some((path, bytes)))
    }

    fn text(&self, name: &str) -> Result<Option<Input>> {
        let Some((path, bytes)) = self.read(name, MAX_TEXT_BYTES)? else {
            return Ok(None);
        };
        let name = path.display().to_string();
        let text = text_of(&name, bytes)?;
        Ok(Some(Input { name, text }))
    }
}

fn doc<T: serde::de::DeserializeOwned>(
    dir: &Folder,
    name: &str,
    schema: &str,
    producer: &str,
) -> Result<Option<T>> {
    match dir.text(name)? {
        Some(input) => parse_doc(&input, schema, "report", producer).map(Some),
        None => Ok(None),
    }
}

fn picture(dir: &Folder, name: &str, caption: &str) -> Result<Option<Picture>> {
    let Some((path, bytes)) = dir.read(name, MAX_IMAGE_BYTES)? else {
        return Ok(None);
    };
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
fn stems(dir: &Folder, prefix: &str) -> Result<Vec<String>> {
    let mut out: Vec<String> = std::fs::read_dir(dir.dir)
        .with_context(|| format!("{}: cannot read the folder", dir.dir.display()))?
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter_map(|n| {
            n.strip_prefix(prefix)?
                .strip_suffix(".json")
                .map(str::to_string)
        })
        .collect();
    out.sort();
    if out.len() > MAX_RUNS {
        anyhow::bail!(
            "{}: {} files named {prefix}*.json; a report shows at most {MAX_RUNS}",
            dir.dir.display(),
            out.len()
        );
    }
    Ok(out)
}

fn gather(dir: &Folder) -> Result<Sources> {
    let mut s = Sources {
        folder: dir.dir.display().to_string(),
        sequence: doc(
            dir,
            names::SEQUENCE,
            SEQUENCE_SCHEMA,
            "the output of asmplan sequence",
        )?,
        convergence: picture(
            dir,
            names::CONVERGENCE_SVG,
            "Best and mean fitness per generation (Fig. 4)",
        )?,
        plan: doc(
            dir,
            names::PLAN,
            PLAN_SCHEMA,
            "the output of asmplan taskplan",
        )?,
        calibration: doc(
            dir,
            names::CALIBRATION,
            CALIB_SCHEMA,
            "the output of asmplan calibrate",
        )?,
        parts: doc(
            dir,
            names::PARTS,
            PARTS_SCHEMA,
            "the output of asmplan locate",
        )?,
        overlay: picture(
            dir,
            names::OVERLAY,
            "The bin with every match: turned rectangle, centre and direction",
        )?,
        program: doc(
            dir,
            names::PROGRAM,
            PROGRAM_SCHEMA,
            "the output of asmplan bind",
        )?,
        ..Sources::default()
    };
    s.truth = doc::<TruthDoc>(
        dir,
        names::SCENE_TRUTH,
        TRUTH_SCHEMA,
        "written by asmplan demo beside its generated scene",
    )?
    .map(|t| t.parts);
    s.reference = picture(
        dir,
        names::STAGE_REFERENCE,
        "stage-reference.png: the stored image of the correct stage",
    )?;
    s.robot = doc(
        dir,
        names::ROBOT,
        ROBOT_SCHEMA,
        "the output of asmplan robot",
    )?;
    for (file, caption) in [
        (
            names::ROBOT_POSES,
            "The arm at every pick and place, from above and from the side",
        ),
        (
            names::ROBOT_JOINTS,
            "Joint angles and speeds over the cycle, with their limits",
        ),
    ] {
        if let Some(p) = picture(dir, file, caption)? {
            s.robot_pictures.push(p);
        }
    }
    if let Some(input) = dir.text(names::PROGRAM_TEXT)? {
        s.program_text = Some(input.text);
    }
    for stem in stems(dir, names::SEQUENCE_PREFIX)? {
        if let Some(d) = doc(
            dir,
            &names::sequence(&stem),
            SEQUENCE_SCHEMA,
            "the output of asmplan sequence",
        )? {
            s.other_sequences.push(d);
        }
    }
    for stem in stems(dir, names::INSPECTION_PREFIX)? {
        let Some(d) = doc(
            dir,
            &names::inspection(&stem),
            INSPECT_SCHEMA,
            "the output of asmplan inspect --format json",
        )?
        else {
            continue;
        };
        s.inspections.push(InspectRun {
            picture: picture(dir, &names::stage(&stem), &names::stage(&stem))?,
            name: stem,
            doc: d,
        });
    }
    for stem in stems(dir, names::GRASP_PREFIX)? {
        let Some(input) = dir.text(&names::grasp(&stem))? else {
            continue;
        };
        let value: serde_json::Value = serde_json::from_str(&input.text)
            .with_context(|| format!("{}: not JSON", input.name))?;
        let schema = value.get("schema").and_then(|v| v.as_str());
        if !matches!(
            schema,
            Some(crate::gripper::document::SCHEMA | crate::gripper::document::SCHEMA_V2)
        ) {
            anyhow::bail!("{}: not a grasp document (asmplan grasp)", input.name);
        }
        let mut pictures = Vec::new();
        for (suffix, caption) in [
            (
                names::JOINTS_SUFFIX,
                "joint angles, tendon force and contact forces (Fig. 14)",
            ),
            (
                names::POSES_SUFFIX,
                "the poses as the grasp closes: pre-shape, middle closed, distal closed (Fig. 15, 16)",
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
