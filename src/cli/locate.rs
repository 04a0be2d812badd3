//! `asmplan locate scene.png --templates DIR`: find every part in the bin image, with
//! position, angle, scale and score (Table 4), world coordinates through a calibration,
//! and a picture of what was found. A part not found is "No match found": exit 3.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};
use base64::Engine as _;
use clap::Args;
use image::RgbaImage;
use rayon::prelude::*;

use super::args::Format;
use super::args::{count_in, float_in, score};
use super::image_io::{encode_png, load};
use super::io::{check_outputs, parse_doc, read_input, Outputs};
use super::raster::{extension, svg_to_pixmap};
use super::Exit;
use crate::vision::calibrate::{Calibration, SCHEMA as CALIB_SCHEMA};
use crate::vision::locate::{locate, NamedTemplate, PartsDoc, DEFAULT_THRESHOLD};
use crate::vision::overlay::{overlay_over, overlay_svg};
use crate::vision::search::Config;
use crate::vision::value::value_plane;

#[derive(Debug, Args)]
pub struct LocateArgs {
    /// The bin image (PNG; `-` reads standard input).
    pub scene: PathBuf,
    /// A folder of templates: every .png in it, the part's name is the file stem; an
    /// alpha channel masks the part's shape.
    #[arg(long, value_name = "DIR")]
    pub templates: Option<PathBuf>,
    /// One template, NAME=FILE (repeatable).
    #[arg(long = "template", value_name = "NAME=FILE")]
    pub template: Vec<String>,
    /// Pyramid levels, 1 to 8.
    #[arg(long, default_value_t = 4, value_parser = |s: &str| count_in(s, 1, 8))]
    pub levels: usize,
    /// Smallest and largest scale searched, MIN,MAX, within 0.25 to 4.
    #[arg(long, default_value = "0.8,1.25", value_parser = parse_scales)]
    pub scales: [f64; 2],
    /// Up to this many instances of each part (1 to 1000).
    #[arg(long, default_value_t = 1, value_parser = |s: &str| count_in(s, 1, 1000))]
    pub max_matches: usize,
    /// A match needs at least this score (1000 × NCC, -1000 to 1000).
    #[arg(long, default_value_t = DEFAULT_THRESHOLD, value_parser = score, allow_negative_numbers = true)]
    pub threshold: f64,
    /// calib.json from `asmplan calibrate`: adds world x, y (mm) and angle.
    #[arg(long, value_name = "FILE")]
    pub calibration: Option<PathBuf>,
    /// Draw what was found over the scene: a .png, or a .svg with the scene embedded.
    #[arg(long, value_name = "FILE.svg|FILE.png")]
    pub overlay: Option<PathBuf>,
    /// Output format: parts.json, or a table like the paper's Table 4.
    #[arg(long, value_enum, default_value_t = Format::Json)]
    pub format: Format,
    /// Write here instead of standard output.
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
}

/// The scales searched: a template is rendered at every scale step between them, so
/// the range is bounded (a quarter to four times the template's size).
fn parse_scales(s: &str) -> Result<[f64; 2], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| float_in(p, 0.25, 4.0))
        .collect::<Result<_, _>>()
        .map_err(|e| format!("{s:?}: {e}; expected MIN,MAX within 0.25 to 4, e.g. 0.8,1.25"))?;
    match v[..] {
        [a, b] if b >= a => Ok([a, b]),
        _ => Err(format!(
            "{s:?}: expected MIN,MAX with MIN ≤ MAX, e.g. 0.8,1.25"
        )),
    }
}

fn templates(args: &LocateArgs) -> Result<Vec<(String, PathBuf)>> {
    let mut out = Vec::new();
    if let Some(dir) = &args.templates {
        let entries = std::fs::read_dir(dir)
            .with_context(|| format!("{}: cannot read the folder", dir.display()))?;
        let mut files: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("png")))
            .collect();
        files.sort();
        if files.is_empty() {
            bail!("{}: no .png templates in the folder", dir.display());
        }
        for f in files {
            let name = f
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            out.push((name, f));
        }
    }
    for t in &args.template {
        let (name, file) = t
            .split_once('=')
            .filter(|(n, f)| !n.is_empty() && !f.is_empty())
            .ok_or_else(|| anyhow!("--template {t:?}: expected NAME=FILE"))?;
        out.push((name.to_string(), PathBuf::from(file)));
    }
    if out.is_empty() {
        bail!("no templates: give --templates DIR or --template NAME=FILE");
    }
    Ok(out)
}

fn load_calibration(path: &Path) -> Result<Calibration> {
    let input = read_input(path)?;
    let calibration: Calibration = parse_doc(
        &input,
        CALIB_SCHEMA,
        "locate --calibration",
        "the output of asmplan calibrate",
    )?;
    calibration
        .check()
        .map_err(|e| anyhow!("{}: {e}", input.name))?;
    Ok(calibration)
}

/// Runs `asmplan locate`.
///
/// # Errors
/// Unreadable inputs; `Exit` with code 3 when a part is not found.
pub fn run(args: &LocateArgs) -> Result<()> {
    check_outputs(&[
        ("-o", args.output.as_deref()),
        ("--overlay", args.overlay.as_deref()),
    ])?;
    // The scene and the templates decode on different threads (each decoder is
    // serial); the first error in argument order is the one reported.
    let (scene, named) = rayon::join(
        || load(&args.scene).map(|img| (value_plane(&img).0, img)),
        || {
            let loaded: Vec<Result<NamedTemplate>> = templates(args)?
                .into_par_iter()
                .map(|(name, path)| Ok(NamedTemplate::from_image(&name, &load(&path)?)))
                .collect();
            loaded.into_iter().collect::<Result<Vec<_>>>()
        },
    );
    let (scene, scene_img) = scene?;
    let named = named?;
    let calibration = args
        .calibration
        .as_deref()
        .map(load_calibration)
        .transpose()?;
    let cfg = Config {
        levels: args.levels,
        scales: args.scales,
        max_matches: args.max_matches,
        ..Config::default()
    };
    let doc = locate(&scene, &named, &cfg, args.threshold, calibration.as_ref())
        .map_err(|e| anyhow!("{}: {e}", args.scene.display()))?;
    let overlay = match &args.overlay {
        Some(path) => Some((path, draw(path, &scene_img.to_rgba8(), &doc)?)),
        None => None,
    };
    let bytes = match args.format {
        Format::Json => {
            let mut v = serde_json::to_vec_pretty(&doc).context("serialising parts.json")?;
            v.push(b'\n');
            v
        }
        Format::Text => table(&doc).into_bytes(),
    };
    let mut outputs = Outputs::new();
    if let Some((path, png)) = overlay {
        outputs.file(path, png);
    }
    outputs.main(args.output.as_deref(), bytes);
    outputs.commit()?;
    let missing: Vec<String> = doc
        .parts
        .iter()
        .filter(|p| !p.found)
        .map(|p| {
            if p.suppressed > 0 {
                format!(
                    "{} (its best place is taken by a better match of another part)",
                    p.name
                )
            } else {
                format!(
                    "{} (best {:.0} < {:.0})",
                    p.name, p.best_score, doc.threshold
                )
            }
        })
        .collect();
    if !missing.is_empty() {
        return Err(Exit {
            code: 3,
            message: format!(
                "{}: No match found: {}; pass --threshold to accept weaker matches",
                args.scene.display(),
                missing.join(", ")
            ),
        }
        .into());
    }
    Ok(())
}

/// The text form: one line per match, like Table 4.
fn table(doc: &PartsDoc) -> String {
    let mut out = String::from("part          x px      y px   angle °   scale   score  matches   world x mm   world y mm\n");
    for p in &doc.parts {
        if p.matches.is_empty() {
            let _ = writeln!(
                out,
                "{:<10} No match found (best score {:.0})",
                p.name, p.best_score
            );
        }
        for m in &p.matches {
            let world = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |v| format!("{v:.2}"));
            let _ = writeln!(
                out,
                "{:<10} {:>8.2} {:>9.2} {:>9.2} {:>7.3} {:>7.1} {:>8} {:>12} {:>12}",
                p.name,
                m.x,
                m.y,
                m.angle_deg,
                m.scale,
                m.score,
                p.matches.len(),
                world(m.x_mm),
                world(m.y_mm)
            );
        }
    }
    out
}

/// The overlay file's bytes: the scene with what was found drawn over it (Fig. 23), as
/// a PNG, or for a .svg path an SVG with the scene embedded under the vectors.
///
/// # Errors
/// The path ends in neither .png nor .svg, or encoding fails.
pub(crate) fn draw(path: &Path, scene: &RgbaImage, doc: &PartsDoc) -> Result<Vec<u8>> {
    match extension(path).as_str() {
        "svg" => {
            let data = base64::engine::general_purpose::STANDARD.encode(encode_png(scene)?);
            Ok(overlay_over(doc, &data).into_bytes())
        }
        "png" => {
            let layer = svg_to_pixmap(&overlay_svg(doc))
                .with_context(|| format!("--overlay {}: rendering", path.display()))?;
            let mut img = scene.clone();
            // Source over, the layer premultiplied.
            for (dst, src) in img.pixels_mut().zip(layer.pixels()) {
                let a = u32::from(src.alpha());
                if a == 0 {
                    continue;
                }
                let mix = |s: u8, d: u8| {
                    (u32::from(s) + (u32::from(d) * (255 - a) + 127) / 255).min(255) as u8
                };
                dst.0 = [
                    mix(src.red(), dst.0[0]),
                    mix(src.green(), dst.0[1]),
                    mix(src.blue(), dst.0[2]),
                    255,
                ];
            }
            encode_png(&img)
        }
        _ => bail!(
            "--overlay {}: the file must end in .png or .svg",
            path.display()
        ),
    }
}
