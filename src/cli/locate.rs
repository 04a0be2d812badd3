//! `asmplan locate scene.png --templates DIR`: find every part in the bin image, with
//! position, angle, scale and score (Table 4), world coordinates through a calibration,
//! and a picture of what was found. A part not found is "No match found": exit 3.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use image::{Rgba, RgbaImage};
use imageproc::drawing::{draw_hollow_circle_mut, draw_line_segment_mut};

use super::image_io::load;
use super::io::{read_input, write_file, write_output};
use super::sequence::Format;
use super::Exit;
use crate::vision::calibrate::{Calibration, SCHEMA as CALIB_SCHEMA};
use crate::vision::locate::{locate, NamedTemplate, PartsDoc, DEFAULT_THRESHOLD};
use crate::vision::search::Config;
use crate::vision::value::value_plane;

#[derive(Debug, Args)]
pub struct LocateArgs {
    /// The bin image (PNG).
    pub scene: PathBuf,
    /// A folder of templates: every .png in it, the part's name is the file stem; an
    /// alpha channel masks the part's shape.
    #[arg(long, value_name = "DIR")]
    pub templates: Option<PathBuf>,
    /// One template, NAME=FILE (repeatable).
    #[arg(long = "template", value_name = "NAME=FILE")]
    pub template: Vec<String>,
    /// Pyramid levels.
    #[arg(long, default_value_t = 4)]
    pub levels: usize,
    /// Smallest and largest scale searched, MIN,MAX.
    #[arg(long, default_value = "0.8,1.25", value_parser = parse_scales)]
    pub scales: [f64; 2],
    /// Up to this many instances of each part.
    #[arg(long, default_value_t = 1)]
    pub max_matches: usize,
    /// A match needs at least this score (1000 × NCC).
    #[arg(long, default_value_t = DEFAULT_THRESHOLD)]
    pub threshold: f64,
    /// calib.json from `asmplan calibrate`: adds world x, y (mm) and angle.
    #[arg(long, value_name = "FILE")]
    pub calibration: Option<PathBuf>,
    /// Draw what was found over the scene (PNG).
    #[arg(long, value_name = "FILE.png")]
    pub overlay: Option<PathBuf>,
    /// Output format: parts.json, or a table like the paper's Table 4.
    #[arg(long, value_enum, default_value_t = Format::Json)]
    pub format: Format,
    /// Write here instead of standard output.
    #[arg(long, short)]
    pub output: Option<PathBuf>,
}

fn parse_scales(s: &str) -> Result<[f64; 2], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("{s:?}: expected MIN,MAX, e.g. 0.8,1.25"))?;
    match v[..] {
        [a, b] if a > 0.0 && b >= a && b.is_finite() => Ok([a, b]),
        _ => Err(format!("{s:?}: expected MIN,MAX with 0 < MIN ≤ MAX")),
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
    let v: serde_json::Value =
        serde_json::from_str(&input.text).with_context(|| format!("{}: not JSON", input.name))?;
    let schema = v.get("schema").and_then(|s| s.as_str()).unwrap_or("(none)");
    if schema != CALIB_SCHEMA {
        bail!(
            "{}: schema {schema:?}, expected {CALIB_SCHEMA:?} (from asmplan calibrate)",
            input.name
        );
    }
    serde_json::from_value(v).with_context(|| format!("{}: not a calibration", input.name))
}

/// Runs `asmplan locate`.
///
/// # Errors
/// Unreadable inputs; `Exit` with code 3 when a part is not found.
pub fn run(args: &LocateArgs) -> Result<()> {
    let scene_img = load(&args.scene)?;
    let scene = value_plane(&scene_img).0;
    let mut named = Vec::new();
    for (name, path) in templates(args)? {
        named.push(NamedTemplate::from_image(&name, &load(&path)?));
    }
    let calibration = args
        .calibration
        .as_deref()
        .map(load_calibration)
        .transpose()?;
    if args.levels == 0 || args.levels > 8 {
        bail!("--levels {}: use 1 to 8", args.levels);
    }
    let cfg = Config {
        levels: args.levels,
        scales: args.scales,
        max_matches: args.max_matches.max(1),
        ..Config::default()
    };
    let doc = locate(&scene, &named, &cfg, args.threshold, calibration.as_ref())
        .map_err(|e| anyhow!("{}: {e}", args.scene.display()))?;
    let overlay = match &args.overlay {
        Some(path) => Some((path, draw(&scene_img.to_rgba8(), &doc, &named)?)),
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
    if let Some((path, png)) = overlay {
        write_file(path, &png)?;
    }
    write_output(args.output.as_deref(), &bytes)?;
    let missing: Vec<String> = doc
        .parts
        .iter()
        .filter(|p| !p.found)
        .map(|p| {
            format!(
                "{} (best {:.0} < {:.0})",
                p.name, p.best_score, doc.threshold
            )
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

/// The scene with each match's turned rectangle, centre and direction (Fig. 23).
fn draw(scene: &RgbaImage, doc: &PartsDoc, named: &[NamedTemplate]) -> Result<Vec<u8>> {
    let mut img = scene.clone();
    let colour = Rgba([255, 40, 40, 255]);
    for (p, t) in doc.parts.iter().zip(named) {
        let (w, h) = (t.plane.width as f64, t.plane.height as f64);
        for m in &p.matches {
            let a = m.angle_deg.to_radians();
            let (c, s) = (a.cos(), a.sin());
            // Template point p goes to (x, y) + scale·[[cos, sin], [−sin, cos]]·(p − centre).
            let at = |dx: f64, dy: f64| {
                (
                    (m.x + m.scale * (c * dx + s * dy)) as f32,
                    (m.y + m.scale * (-s * dx + c * dy)) as f32,
                )
            };
            let corners = [
                at(-w / 2.0, -h / 2.0),
                at(w / 2.0, -h / 2.0),
                at(w / 2.0, h / 2.0),
                at(-w / 2.0, h / 2.0),
            ];
            for k in 0..4 {
                draw_line_segment_mut(&mut img, corners[k], corners[(k + 1) % 4], colour);
            }
            draw_line_segment_mut(&mut img, at(0.0, 0.0), at(w / 2.0, 0.0), colour);
            draw_hollow_circle_mut(
                &mut img,
                (m.x.round() as i32, m.y.round() as i32),
                3,
                colour,
            );
        }
    }
    let mut png = Vec::new();
    image::DynamicImage::ImageRgba8(img)
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .context("encoding the overlay")?;
    Ok(png)
}
