//! Locating every part of a bin scene (section 3.4, Table 4): each template searched
//! coarse to fine ([`super::search`]), in parallel over templates (collected in order, so
//! the thread count cannot change the result), matches below the threshold dropped, a
//! part with none left reported missing ("No match found"), and world coordinates
//! added through a calibration.

use image::DynamicImage;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::calibrate::Calibration;
use super::search::{
    coarse_size, coarse_sweep, refine_subpixel, search_from, Coarse, Config, Found, Scene, Template,
};
use super::value::{value_plane, Plane};

pub const SCHEMA: &str = "asmplan/locate/v1";

/// The default threshold (1000 × NCC), halfway between the score ranges of present
/// and absent parts on 30 full-size generated scenes (1296 × 966, eight parts, two of
/// them absent; `make_scene` seeds 1–30, 5, 6, 13–16 and 24–30 hard: blur, strong
/// noise, ±20 % brightness). Present parts scored at least 816 (hard scenes; 977 on
/// easy ones) and absent parts' best free places at most 641, once a place holds one
/// part ([`suppress_overlaps`]): before that, an absent part's best place was another
/// part of the same shape (817; the value plane drops hue), and no threshold separated
/// the two. Every present part of those scenes is found (since the coarse plane is
/// never under size: seed 23's part5, at 981, was lost at 651 before). On the small
/// scenes of tests/cli/locate.rs the ranges are ≥ 898 and ≤ 593.
pub const DEFAULT_THRESHOLD: f64 = 725.0;

/// One match in parts.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MatchDoc {
    pub x: f64,
    pub y: f64,
    pub angle_deg: f64,
    pub scale: f64,
    pub score: f64,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub x_mm: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub y_mm: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub angle_world_deg: Option<f64>,
}

/// One part (template) in parts.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PartDoc {
    pub name: String,
    pub found: bool,
    /// Best first.
    pub matches: Vec<MatchDoc>,
    /// The best score (1000 × NCC) at a place no better match of another part holds,
    /// kept or not: how far a missing part was (−1000 when every place it matched is
    /// held by another part).
    pub best_score: f64,
    pub template: [usize; 2],
    /// Matches above the threshold dropped because a better match of another part sits
    /// on the same place (see [`suppress_overlaps`]).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub suppressed: usize,
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

/// parts.json (`asmplan/locate/v1`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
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

/// The smallest template side: the search's coarse level shrinks a template to about
/// 14 px across, and a part a few pixels wide has no shape to correlate.
pub const MIN_TEMPLATE_PX: usize = 8;

/// The most coarse-sweep work (poses × coarse pixels) one template may cost, and all
/// of them together, in units of a 60 × 120 px part's on the same image: a thin
/// template keeps the search at full resolution with many angles, and 25 units take
/// a few seconds.
pub const MAX_TEMPLATE_WORK: f64 = 25.0;
pub const MAX_TOTAL_WORK: f64 = 200.0;

/// The coarse work of a 60 × 120 px part on `scene`, the yardstick of the message.
fn reference_work(scene: &Plane, cfg: &Config) -> f64 {
    let (poses, factor) = coarse_size(60, 120, cfg);
    poses as f64 * (scene.width * scene.height) as f64 / (factor * factor)
}

/// The most templates one search takes.
pub const MAX_TEMPLATES: usize = 1_000;

/// Templates that [`locate`] refuses before searching, each named.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LocateError {
    #[error("{0} templates; locate searches at most {MAX_TEMPLATES} parts at once")]
    TooManyTemplates(usize),
    #[error("template {name} is {}×{} pixels; a part needs at least {MIN_TEMPLATE_PX}×{MIN_TEMPLATE_PX} to be told from the background", size.0, size.1)]
    TooSmall { name: String, size: (usize, usize) },
    #[error("template {name} ({}×{}) is larger than the image ({}×{})", size.0, size.1, scene.0, scene.1)]
    LargerThanScene {
        name: String,
        size: (usize, usize),
        scene: (usize, usize),
    },
    #[error(
        "template {name} ({}×{} px) is too thin or too large for the scales searched: its \
         coarse sweep would try {poses} poses at 1/{factor:.1} resolution, {times:.0} times the \
         work of a 60×120 px part (at most {MAX_TEMPLATE_WORK:.0}); crop it to the part, \
         or narrow --scales",
        size.0,
        size.1
    )]
    TooMuchWork {
        name: String,
        size: (usize, usize),
        poses: usize,
        factor: f64,
        times: f64,
    },
    #[error(
        "the {templates} templates together would cost {times:.0} times the coarse work of a \
         60×120 px part (at most {MAX_TOTAL_WORK:.0}); search fewer parts at once"
    )]
    TooMuchTotalWork { templates: usize, times: f64 },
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
) -> Result<PartsDoc, LocateError> {
    if templates.len() > MAX_TEMPLATES {
        return Err(LocateError::TooManyTemplates(templates.len()));
    }
    let reference = reference_work(scene, cfg);
    let mut total = 0.0;
    for t in templates {
        if t.plane.width < MIN_TEMPLATE_PX || t.plane.height < MIN_TEMPLATE_PX {
            return Err(LocateError::TooSmall {
                name: t.name.clone(),
                size: (t.plane.width, t.plane.height),
            });
        }
        if t.plane.width > scene.width || t.plane.height > scene.height {
            return Err(LocateError::LargerThanScene {
                name: t.name.clone(),
                size: (t.plane.width, t.plane.height),
                scene: (scene.width, scene.height),
            });
        }
        let (poses, factor) = coarse_size(t.plane.width, t.plane.height, cfg);
        let work = poses as f64 * (scene.width * scene.height) as f64 / (factor * factor);
        if work > MAX_TEMPLATE_WORK * reference {
            return Err(LocateError::TooMuchWork {
                name: t.name.clone(),
                size: (t.plane.width, t.plane.height),
                poses,
                factor,
                times: work / reference,
            });
        }
        total += work;
    }
    if total > MAX_TOTAL_WORK * reference {
        return Err(LocateError::TooMuchTotalWork {
            templates: templates.len(),
            times: total / reference,
        });
    }
    let search_cfg = Config {
        spare: SPARE,
        ..cfg.clone()
    };
    // Every template's coarse sweep first (while the scene's sums are made), then
    // every fine search: the first phase needs only the pyramid.
    let (pyramid, swept) = Scene::build(scene, cfg.levels, |levels| {
        templates
            .par_iter()
            .map(|t| {
                let tpl = Template::new(&t.plane, t.mask.as_ref(), cfg.levels);
                let sweep = coarse_sweep(levels, &tpl, &search_cfg);
                (tpl, sweep)
            })
            .collect::<Vec<_>>()
    });
    let to_doc = |f: &Found| {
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
    };
    let searched: Vec<(Template, Coarse, Vec<MatchDoc>)> = swept
        .into_par_iter()
        .map(|(tpl, sweep)| {
            let found = search_from(&pyramid, &tpl, &search_cfg, &sweep, &[]);
            let matches = found.iter().map(to_doc).collect();
            (tpl, sweep, matches)
        })
        .collect();
    let mut parts: Vec<PartDoc> = templates
        .iter()
        .zip(&searched)
        .map(|(t, (_, _, matches))| PartDoc {
            name: t.name.clone(),
            found: false,
            matches: matches.clone(),
            best_score: -1000.0,
            template: [t.plane.width, t.plane.height],
            suppressed: 0,
        })
        .collect();
    // A part whose candidates all lie on other parts (its texture looks like theirs
    // at the coarse level, so their places outrank its own) is searched again with
    // those places left out of its coarse peaks.
    let mut first = parts.clone();
    suppress_overlaps(&mut first, threshold);
    let taken = |except: usize| -> Vec<[f64; 3]> {
        first
            .iter()
            .enumerate()
            .filter(|&(q, _)| q != except)
            .flat_map(|(_, p)| {
                let side = p.template[0].min(p.template[1]) as f64;
                p.matches
                    .iter()
                    .filter(|m| m.score >= threshold)
                    .map(move |m| [m.x, m.y, 0.5 * side * m.scale])
            })
            .collect()
    };
    let retried: Vec<(usize, Vec<MatchDoc>)> = (0..parts.len())
        .into_par_iter()
        .filter(|&k| !first[k].matches.iter().any(|m| m.score >= threshold))
        .map(|k| {
            let (tpl, sweep, _) = &searched[k];
            let found = search_from(&pyramid, tpl, &search_cfg, sweep, &taken(k));
            (k, found.iter().map(to_doc).collect())
        })
        .collect();
    for (k, more) in retried {
        let p = &mut parts[k];
        let r = 0.5 * p.template[0].min(p.template[1]) as f64;
        for m in more {
            if p.matches
                .iter()
                .all(|o| (o.x - m.x).hypot(o.y - m.y) > r * m.scale)
            {
                p.matches.push(m);
            }
        }
        p.matches.sort_by(|a, b| b.score.total_cmp(&a.score));
    }
    // Every candidate, kept or not, takes part in one part per place; what is left
    // gives each part its best score and its matches.
    suppress_overlaps(&mut parts, threshold);
    for p in &mut parts {
        p.best_score = p.matches.first().map_or(-1000.0, |m| m.score);
        p.matches.retain(|m| m.score >= threshold);
        p.matches.truncate(cfg.max_matches.max(1));
        p.found = !p.matches.is_empty();
    }
    // The matches kept, refined off the pixel grid ([`refine_subpixel`]).
    let kept: Vec<(usize, usize)> = (0..parts.len())
        .flat_map(|k| (0..parts[k].matches.len()).map(move |m| (k, m)))
        .collect();
    let refined: Vec<MatchDoc> = kept
        .par_iter()
        .map(|&(k, m)| {
            let d = &parts[k].matches[m];
            let f = Found {
                x: d.x,
                y: d.y,
                angle_deg: d.angle_deg,
                scale: d.scale,
                ncc: d.score / 1000.0,
            };
            to_doc(&refine_subpixel(&pyramid, &searched[k].0, &f))
        })
        .collect();
    for (&(k, m), d) in kept.iter().zip(refined) {
        parts[k].matches[m] = d;
    }
    for p in parts.iter_mut().filter(|p| p.found) {
        p.matches.sort_by(|a, b| b.score.total_cmp(&a.score));
        p.best_score = p.matches[0].score;
    }
    Ok(PartsDoc {
        schema: SCHEMA.into(),
        scene: [scene.width, scene.height],
        threshold,
        levels: cfg.levels,
        scales: cfg.scales,
        parts,
    })
}

/// Candidates searched per part beyond the wanted matches: other places, in case the
/// best one is taken by another part (see [`suppress_overlaps`]).
const SPARE: usize = 3;

/// One place holds one part: a match whose centre lies within the inscribed circle of
/// a better match of another part (parts in a bin do not lie on each other) is dropped; those
/// at or above `threshold` are counted in `suppressed`. Parts
/// that differ in hue only look alike on the value plane: in the demo's bin the knob's
/// template scored 877 on the gear, above any threshold that keeps the hard scenes'
/// parts (810). Matches are taken best first (ties in part and match order), so the
/// answer does not depend on the order the parts were searched in.
pub fn suppress_overlaps(parts: &mut [PartDoc], threshold: f64) {
    let mut all: Vec<(usize, usize)> = parts
        .iter()
        .enumerate()
        .flat_map(|(p, part)| (0..part.matches.len()).map(move |m| (p, m)))
        .collect();
    let score = |&(p, m): &(usize, usize)| parts[p].matches[m].score;
    all.sort_by(|a, b| score(b).total_cmp(&score(a)).then(a.cmp(b)));
    let radius = |p: usize, m: usize| {
        let [w, h] = parts[p].template;
        0.5 * w.min(h) as f64 * parts[p].matches[m].scale
    };
    let mut kept: Vec<(usize, f64, f64, f64)> = Vec::new();
    let mut dropped = Vec::new();
    for (p, m) in all {
        let (x, y, r) = (parts[p].matches[m].x, parts[p].matches[m].y, radius(p, m));
        let taken = kept
            .iter()
            .any(|&(q, kx, ky, kr)| q != p && (kx - x).hypot(ky - y) < kr);
        if taken {
            dropped.push((p, m));
        } else {
            kept.push((p, x, y, r));
        }
    }
    dropped.sort_unstable_by(|a, b| b.cmp(a));
    for (p, m) in dropped {
        let gone = parts[p].matches.remove(m);
        if gone.score >= threshold {
            parts[p].suppressed += 1;
        }
    }
    for part in parts.iter_mut() {
        part.found = !part.matches.is_empty();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn part(name: &str, matches: &[(f64, f64, f64)]) -> PartDoc {
        PartDoc {
            name: name.into(),
            found: !matches.is_empty(),
            matches: matches
                .iter()
                .map(|&(x, y, score)| MatchDoc {
                    x,
                    y,
                    angle_deg: 0.0,
                    scale: 1.0,
                    score,
                    x_mm: None,
                    y_mm: None,
                    angle_world_deg: None,
                })
                .collect(),
            best_score: matches.iter().map(|m| m.2).fold(-1000.0, f64::max),
            template: [60, 40],
            suppressed: 0,
        }
    }

    #[test]
    fn a_place_taken_by_a_better_match_of_another_part_is_dropped() {
        // Radius 20 px (half the template's smaller side): 17.5 px apart is the same
        // place, 25 px apart is not; a part's own second match is never dropped here.
        let mut parts = vec![
            part("knob", &[(638.0, 899.0, 973.0), (561.0, 658.0, 877.0)]),
            part("gear", &[(565.0, 675.0, 990.0)]),
            part("pin", &[(665.0, 899.0, 900.0), (650.0, 900.0, 860.0)]),
        ];
        suppress_overlaps(&mut parts, 850.0);
        let at: Vec<Vec<(f64, f64)>> = parts
            .iter()
            .map(|p| p.matches.iter().map(|m| (m.x, m.y)).collect())
            .collect();
        assert_eq!(at[0], [(638.0, 899.0)]);
        assert_eq!(at[1], [(565.0, 675.0)]);
        // (650, 900) is 12 px from the knob's better match; (665, 899) is 27 px away.
        assert_eq!(at[2], [(665.0, 899.0)]);
        let counts: Vec<usize> = parts.iter().map(|p| p.suppressed).collect();
        assert_eq!(counts, [1, 0, 1]);
        // A part whose only match is taken is not found.
        let mut parts = vec![
            part("knob", &[(561.0, 658.0, 877.0)]),
            part("gear", &[(565.0, 675.0, 990.0)]),
        ];
        suppress_overlaps(&mut parts, 850.0);
        assert!(!parts[0].found && parts[1].found);
    }
    use crate::vision::scene::{generate, SceneSpec};

    /// The accuracy bars on full-size scenes (1296 × 966, eight parts of 60–120 px,
    /// two absent): seed 10 has a part the coarse plane saw half turned round, seed
    /// 16 is hard (blur, strong noise, ±20 % brightness).
    #[test]
    fn full_size_scenes_meet_the_accuracy_bars() {
        // 6: a hard part scoring 810; 19: an absent part's best place (777) half on
        // another part; 20: a part that arrived 2° off at full resolution.
        for (seed, hard) in [(10, false), (16, true), (6, true), (19, false), (20, false)] {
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
