//! `asmplan calibrate points.toml`: the pixel → world homography from four or more
//! point pairs (the paper's four-point calibration), with residuals.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{anyhow, Context, Result};
use clap::Args;

use super::args::Format;
use super::io::{check_outputs, read_input, write_output};
use crate::vision::calibrate::{fit, parse_points, Calibration};

#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// points.toml: `[[point]] pixel = [u, v]` and `world = [x_mm, y_mm]`, four or more
    /// (`-` reads standard input).
    pub input: PathBuf,
    /// Output format: calib.json, or a table of the residuals.
    #[arg(long, value_enum, default_value_t = Format::Json)]
    pub format: Format,
    /// Write here instead of standard output.
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
}

/// Runs `asmplan calibrate`.
///
/// # Errors
/// Invalid or degenerate points; an unwritable output.
pub fn run(args: &CalibrateArgs) -> Result<()> {
    check_outputs(&[("-o", args.output.as_deref())])?;
    let input = read_input(&args.input)?;
    let pairs =
        parse_points(&input.text).map_err(|e| anyhow!(e.render(&input.name, &input.text)))?;
    let calib = fit(&pairs).map_err(|e| anyhow!("{}: {e}", input.name))?;
    let bytes = match args.format {
        Format::Json => {
            let mut v = serde_json::to_vec_pretty(&calib).context("serialising calib.json")?;
            v.push(b'\n');
            v
        }
        Format::Text => text(&calib).into_bytes(),
    };
    write_output(args.output.as_deref(), &bytes)
}

fn text(c: &Calibration) -> String {
    let mut out =
        String::from("point      pixel u      pixel v     world x mm   world y mm   residual mm\n");
    for (i, p) in c.points.iter().enumerate() {
        let _ = writeln!(
            out,
            "{:>5} {:>12.3} {:>12.3} {:>14.3} {:>12.3} {:>13.4}",
            i + 1,
            p.pixel[0],
            p.pixel[1],
            p.world[0],
            p.world[1],
            p.residual_mm
        );
    }
    let _ = writeln!(out, "RMS {:.4} mm, largest {:.4} mm", c.rms_mm, c.max_mm);
    out
}
