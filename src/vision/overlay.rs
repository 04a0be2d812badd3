//! What `locate` found, drawn as vectors over the scene (Fig. 23 as a picture): each
//! match's turned rectangle, centre and direction (the template's +x axis), with a label
//! "name angle° score"; the parts not found are listed in the top-left corner.
//!
//! The drawing is an SVG of the scene's size with a transparent background: the CLI
//! renders it and lays it over the scene for a PNG, or embeds the scene under it for
//! an SVG. Labels need a system font when rendered to PNG (see `cli::raster`); the
//! shapes do not.

use std::fmt::Write as _;

use super::locate::PartsDoc;

/// One colour per part, cycled: distinct on the grey-brown bin and on coloured parts.
const COLOURS: [&str; 8] = [
    "#ff2d2d", "#00e5ff", "#ffe100", "#ff7bf0", "#7dff4d", "#ff9a1f", "#ffffff", "#4d8dff",
];

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The corners of a match's rectangle and the end of its direction line, in pixels:
/// template point p goes to (x, y) + scale·[[cos a, sin a], [−sin a, cos a]]·(p − centre).
pub fn corners(x: f64, y: f64, angle_deg: f64, scale: f64, size: [usize; 2]) -> [[f64; 2]; 5] {
    let (w, h) = (size[0] as f64, size[1] as f64);
    let (s, c) = angle_deg.to_radians().sin_cos();
    let at = |dx: f64, dy: f64| {
        [
            x + scale * (c * dx + s * dy),
            y + scale * (-s * dx + c * dy),
        ]
    };
    [
        at(-w / 2.0, -h / 2.0),
        at(w / 2.0, -h / 2.0),
        at(w / 2.0, h / 2.0),
        at(-w / 2.0, h / 2.0),
        at(w / 2.0, 0.0),
    ]
}

/// The overlay's SVG elements (no `<svg>` wrapper), for a scene `width` × `height`.
pub fn overlay_elements(doc: &PartsDoc) -> String {
    let mut s = String::new();
    let font = "font-family=\"DejaVu Sans, Arial, sans-serif\" font-size=\"15\"";
    let halo =
        "stroke=\"#000\" stroke-width=\"3\" paint-order=\"stroke\" stroke-linejoin=\"round\"";
    for (k, p) in doc.parts.iter().enumerate() {
        let colour = COLOURS[k % COLOURS.len()];
        for m in &p.matches {
            let q = corners(m.x, m.y, m.angle_deg, m.scale, p.template);
            let points: Vec<String> = q[..4]
                .iter()
                .map(|c| format!("{:.1},{:.1}", c[0], c[1]))
                .collect();
            let _ = writeln!(
                s,
                "<polygon points=\"{}\" fill=\"none\" stroke=\"{colour}\" stroke-width=\"2\"/>",
                points.join(" ")
            );
            let _ = writeln!(
                s,
                "<line x1=\"{:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"{colour}\" stroke-width=\"2\"/>\n<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"4\" fill=\"none\" stroke=\"{colour}\" stroke-width=\"2\"/>",
                m.x, m.y, q[4][0], q[4][1], m.x, m.y
            );
            // The label sits above the rectangle's top-most corner.
            let top = q[..4].iter().fold(
                [m.x, f64::INFINITY],
                |t, c| if c[1] < t[1] { *c } else { t },
            );
            let ly = if top[1] > 22.0 {
                top[1] - 6.0
            } else {
                top[1] + 40.0
            };
            let _ = writeln!(
                s,
                "<text x=\"{:.1}\" y=\"{ly:.1}\" text-anchor=\"middle\" fill=\"{colour}\" {halo} {font}>{} {:.1}° {:.0}</text>",
                m.x,
                escape(&p.name),
                m.angle_deg,
                m.score
            );
        }
    }
    let missing: Vec<&str> = doc
        .parts
        .iter()
        .filter(|p| !p.found)
        .map(|p| p.name.as_str())
        .collect();
    if !missing.is_empty() {
        let lines = missing.len() + 1;
        let _ = writeln!(
            s,
            "<rect x=\"6\" y=\"6\" width=\"260\" height=\"{}\" fill=\"#000\" fill-opacity=\"0.6\"/>",
            8 + 19 * lines
        );
        let _ = writeln!(
            s,
            "<text x=\"14\" y=\"26\" fill=\"#ff5050\" {font}>No match found:</text>"
        );
        for (i, name) in missing.iter().enumerate() {
            let _ = writeln!(
                s,
                "<text x=\"24\" y=\"{}\" fill=\"#ffffff\" {font}>{}</text>",
                26 + 19 * (i + 1),
                escape(name)
            );
        }
    }
    s
}

/// The overlay alone, transparent where nothing is drawn.
pub fn overlay_svg(doc: &PartsDoc) -> String {
    let [w, h] = doc.scene;
    format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\">\n{}</svg>\n",
        overlay_elements(doc)
    )
}

/// The overlay over the scene, which is embedded as a PNG data URL.
pub fn overlay_over(doc: &PartsDoc, scene_png_base64: &str) -> String {
    let [w, h] = doc.scene;
    format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\">\n<image width=\"{w}\" height=\"{h}\" href=\"data:image/png;base64,{scene_png_base64}\"/>\n{}</svg>\n",
        overlay_elements(doc)
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::locate::{MatchDoc, PartDoc};

    #[test]
    fn corners_follow_the_design_convention() {
        // A 40 × 20 template turned 90° counter-clockwise (as seen, y down) at scale 2:
        // its +x axis points up the image.
        let q = corners(100.0, 50.0, 90.0, 2.0, [40, 20]);
        let near =
            |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9;
        assert!(near(q[4], [100.0, 10.0]), "{q:?}");
        // Template corner (−w/2, −h/2) goes to (x − 20, y + 40).
        assert!(near(q[0], [80.0, 90.0]), "{q:?}");
    }

    #[test]
    fn every_match_is_drawn_and_labelled_and_missing_parts_are_listed() {
        let m = |x: f64| MatchDoc {
            x,
            y: 60.0,
            angle_deg: 12.5,
            scale: 1.0,
            score: 987.0,
            x_mm: None,
            y_mm: None,
            angle_world_deg: None,
        };
        let part = |name: &str, matches: Vec<MatchDoc>| PartDoc {
            name: name.into(),
            found: !matches.is_empty(),
            matches,
            best_score: 500.0,
            template: [30, 20],
            suppressed: 0,
        };
        let doc = PartsDoc {
            schema: crate::vision::locate::SCHEMA.into(),
            scene: [320, 240],
            threshold: 850.0,
            levels: 4,
            scales: [0.8, 1.25],
            parts: vec![part("gear", vec![m(60.0), m(200.0)]), part("a<b", vec![])],
        };
        let svg = overlay_svg(&doc);
        assert_eq!(svg.matches("<polygon").count(), 2);
        assert_eq!(svg.matches(">gear 12.5° 987</text>").count(), 2);
        assert!(svg.contains(">No match found:</text>") && svg.contains(">a&lt;b</text>"));
        assert!(svg.starts_with("<svg") && svg.contains("width=\"320\" height=\"240\""));
    }
}
