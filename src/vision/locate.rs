//! Locating every part of a bin scene (section 3.4, Table 4): each template searched
//! coarse to fine ([`super::search`]), in parallel over templates (collected in order, so
//! the thread count cannot change the result), matches below the threshold dropped, a
//! part with none left reported missing ("No match found"), and world coordinates
//! added through a calibration.

use image::DynamicImage;
use rayon::prelude::*;
use serde::Serialize;

use super::calibrate::Calibration;
use super::search::{search, Config, Scene, Template};
use super::value::{value_plane, Plane};

pub const SCHEMA: &str = "asmplan/locate/v1";

/// The default threshold (1000 × NCC). On the small generated scenes of
/// tests/cli/locate.rs present parts score ≥ 898 and absent parts' best places ≤ 593,
/// and the test checks that 850 separates them. On full-size scenes (1296 × 966, eight
/// parts; 16 seeds, 6 of them hard: blur, strong noise, ±20 % brightness) the two
/// ranges touch: a part of a hard scene scored 810, and an absent part's best place on
/// an easy one 817 (another part of the same shape: the value plane drops
/// hue). No threshold separates those yet; 850 keeps the false positives out.
pub const DEFAULT_THRESHOLD: f64 = 850.0;

/// One match in parts.json.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MatchDoc {
    pub x: f64,
    pub y: f64,
    pub angle_deg: f64,
    pub scale: f64,
    pub score: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub x_mm: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub y_mm: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub angle_world_deg: Option<f64>,
}

/// One part (template) in parts.json.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PartDoc {
    pub name: String,
    pub found: bool,
    /// Best first.
    pub matches: Vec<MatchDoc>,
    /// The best score seen, kept or not (1000 × NCC): how far a missing part was.
    pub best_score: f64,
    pub template: [usize; 2],
}

/// parts.json (`asmplan/locate/v1`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PartsDoc {
    pub schema: String,
    pub scene: [usize; 2],
    pub threshold: f64,
    pub levels: usize,
    pub scales: [f64; 2],
    pub parts: Vec<PartDoc>,
}

/// A named template: its value plane and optional mask.
pub struct NamedTemplate {
    pub name: String,
    pub plane: Plane,
    pub mask: Option<Plane>,
}

impl NamedTemplate {
    /// A template from its image: the value plane, and the alpha as the mask.
    pub fn from_image(name: &str, img: &DynamicImage) -> NamedTemplate {
        let (plane, mask) = value_plane(img);
        NamedTemplate {
            name: name.to_string(),
            plane,
            mask,
        }
    }
}

/// Locates every template in the scene.
///
/// # Errors
/// A template larger than the scene (NCC needs it to fit), named.
pub fn locate(
    scene: &Plane,
    templates: &[NamedTemplate],
    cfg: &Config,
    threshold: f64,
    calibration: Option<&Calibration>,
) -> Result<PartsDoc, String> {
    for t in templates {
        if t.plane.width > scene.width || t.plane.height > scene.height {
            return Err(format!(
                "template {} ({}×{}) is larger than the image ({}×{})",
                t.name, t.plane.width, t.plane.height, scene.width, scene.height
            ));
        }
    }
    let pyramid = Scene::new(scene, cfg.levels);
    let parts: Vec<PartDoc> = templates
        .par_iter()
        .map(|t| {
            let tpl = Template::new(&t.plane, t.mask.as_ref(), cfg.levels);
            let found = search(&pyramid, &tpl, cfg);
            let best_score = found.first().map_or(f64::NEG_INFINITY, |f| 1000.0 * f.ncc);
            let matches: Vec<MatchDoc> = found
                .iter()
                .filter(|f| 1000.0 * f.ncc >= threshold)
                .map(|f| {
                    let world = calibration.map(|c| {
                        (
                            c.to_world([f.x, f.y]),
                            c.world_angle([f.x, f.y], f.angle_deg),
                        )
                    });
                    MatchDoc {
                        x: f.x,
                        y: f.y,
                        angle_deg: f.angle_deg,
                        scale: f.scale,
                        score: 1000.0 * f.ncc,
                        x_mm: world.map(|w| w.0[0]),
                        y_mm: world.map(|w| w.0[1]),
                        angle_world_deg: world.map(|w| w.1),
                    }
                })
                .collect();
            PartDoc {
                name: t.name.clone(),
                found: !matches.is_empty(),
                matches,
                best_score: if best_score.is_finite() {
                    best_score
                } else {
                    -1000.0
                },
                template: [t.plane.width, t.plane.height],
            }
        })
        .collect();
    Ok(PartsDoc {
        schema: SCHEMA.into(),
        scene: [scene.width, scene.height],
        threshold,
        levels: cfg.levels,
        scales: cfg.scales,
        parts,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::scene::{generate, SceneSpec};

    /// The bars on full-size scenes (1296 × 966, eight parts of 60–120 px,
    /// two absent): seed 10 has a part the coarse plane saw half turned round, seed
    /// 16 is hard (blur, strong noise, ±20 % brightness).
    #[test]
    fn full_size_scenes_meet_the_accuracy_bars() {
        for (seed, hard) in [(10, false), (16, true)] {
            let g = generate(&SceneSpec {
                seed,
                hard,
                ..SceneSpec::default()
            });
            let scene = value_plane(&DynamicImage::ImageRgba8(g.scene)).0;
            let templates: Vec<NamedTemplate> = g
                .templates
                .iter()
                .map(|(name, t)| {
                    NamedTemplate::from_image(name, &DynamicImage::ImageRgba8(t.clone()))
                })
                .collect();
            let doc = locate(
                &scene,
                &templates,
                &Config::default(),
                DEFAULT_THRESHOLD,
                None,
            )
            .expect("templates fit");
            for (part, truth) in doc.parts.iter().zip(&g.truth) {
                assert_eq!(part.found, truth.present, "seed {seed} {}", part.name);
                if let Some(m) = part.matches.first() {
                    let dp = (m.x - truth.x).hypot(m.y - truth.y);
                    let da =
                        ((m.angle_deg - truth.angle_deg + 540.0).rem_euclid(360.0) - 180.0).abs();
                    assert!(
                        dp < 0.5 && da < 1.0,
                        "seed {seed} {}: {dp} px, {da}°",
                        part.name
                    );
                }
            }
        }
    }
}
