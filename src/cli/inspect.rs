//! `asmplan inspect stage.png --reference ref.png`: does this assembly stage look like
//! its stored correct image? "Continue assembly" (exit 0) or "Part missing, stop
//! assembly" (exit 3).

use std::path::PathBuf;

use anyhow::{anyhow, Context, Result};
use clap::Args;

use super::args::Format;
use super::args::{count_in, score};
use super::image_io::load;
use super::io::{check_outputs, write_output};
use super::Exit;
use crate::vision::inspect::{inspect, Inspection, Roi, DEFAULT_THRESHOLD};
use crate::vision::value::value_plane;

#[derive(Debug, Args)]
pub struct InspectArgs {
    /// The image of the assembly stage now (PNG; `-` reads standard input).
    pub stage: PathBuf,
    /// The stored image of the correct stage (PNG).
    #[arg(long, value_name = "FILE.png")]
    pub reference: PathBuf,
    /// Pass when the worst tile's score (1000 × NCC, -1000 to 1000) reaches this.
    #[arg(long, default_value_t = DEFAULT_THRESHOLD, value_parser = score, allow_negative_numbers = true)]
    pub threshold: f64,
    /// Compare only this region of the reference: x,y,width,height (pixels).
    #[arg(long, value_parser = parse_roi, value_name = "X,Y,W,H")]
    pub roi: Option<Roi>,
    /// Align the two images by up to this many pixels in x and y (0 to 256).
    #[arg(long, default_value_t = 8, value_parser = |s: &str| count_in(s, 0, 256))]
    pub search: usize,
    /// Side of the tiles that are compared one by one (pixels, 8 to 4096).
    #[arg(long, default_value_t = 64, value_parser = |s: &str| count_in(s, 8, 4096))]
    pub tile: usize,
    /// Output format: the inspection document, or the verdict line.
    #[arg(long, value_enum, default_value_t = Format::Json)]
    pub format: Format,
    /// Write here instead of standard output.
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
}

fn parse_roi(s: &str) -> Result<Roi, String> {
    // Each is a pixel count of an image of at most 64 megapixels.
    let v: Vec<usize> = s
        .split(',')
        .map(|p| count_in(p, 0, 1_000_000))
        .collect::<Result<_, _>>()
        .map_err(|e| format!("{s:?}: {e}; expected X,Y,W,H as four whole numbers of pixels"))?;
    <[usize; 4]>::try_from(v).map_err(|_| format!("{s:?}: expected X,Y,W,H as four whole numbers"))
}

/// The verdict as one line for people.
fn verdict_line(r: &Inspection) -> String {
    format!(
        "{} (worst tile {:.0} at {:?}, threshold {:.0}; whole region {:.0}; shift {:?} px)\n",
        r.message, r.score, r.worst_tile, r.threshold, r.region_score, r.shift
    )
}

/// Runs `asmplan inspect`. A failed stage is an error (exit 3) whose message is the
/// verdict; a passed one is said on stderr unless `quiet`.
///
/// # Errors
/// Unreadable images or a bad region; `Exit` with code 3 when the stage fails.
pub fn run(args: &InspectArgs, quiet: bool) -> Result<()> {
    check_outputs(&[("-o", args.output.as_deref())])?;
    let stage = value_plane(&load(&args.stage)?).0;
    let reference = value_plane(&load(&args.reference)?).0;
    let r = inspect(
        &stage,
        &reference,
        args.roi,
        args.search,
        args.tile,
        args.threshold,
    )
    .map_err(|e| anyhow!("{}: {e}", args.stage.display()))?;
    let bytes = match args.format {
        Format::Json => {
            let mut v = serde_json::to_vec_pretty(&r).context("serialising the inspection")?;
            v.push(b'\n');
            v
        }
        Format::Text => verdict_line(&r).into_bytes(),
    };
    write_output(args.output.as_deref(), &bytes)?;
    if args.format == Format::Json && r.verdict == "continue" && !quiet {
        eprint!("{}", verdict_line(&r));
    }
    if r.verdict != "continue" {
        return Err(Exit {
            code: 3,
            message: format!(
                "{}: {} (worst tile {:.0} < {:.0})",
                args.stage.display(),
                r.message,
                r.score,
                r.threshold
            ),
        }
        .into());
    }
    Ok(())
}
