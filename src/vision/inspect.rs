//! Stage inspection (section 3.4, Fig. 21): is the assembly at this stage as it should
//! be? The stage image is compared with the stored image of the correct stage by NCC on
//! the value plane, after aligning the two by the best translation within a small
//! search window (the fixture is never put back to the pixel).
//!
//! One NCC over the whole region hides a small missing part: on a 1296 × 966 scene with
//! eight parts, leaving one out still scored 861–959 in our generated scenes. So the
//! aligned region is also cut into tiles (64 px by default) and each textured tile
//! (reference standard deviation ≥ 0.02) is correlated on its own; the verdict goes by
//! the worst tile, and the document says where it is. Over four generated full-size
//! scenes, the correct stages' worst tiles (moved a few pixels, fresh noise) scored
//! ≥ 925 and the stages with a part left out ≤ −125; the default threshold, 700, sits
//! between (`threshold_separates_the_cases`).

use serde::{Deserialize, Serialize};

use super::ncc::{as_template, ncc_at, ncc_map, Sums};
use super::value::Plane;

pub const SCHEMA: &str = "asmplan/inspect/v1";

/// The default threshold on the worst tile (1000 × NCC), between the correct stages'
/// worst tiles (≥ 925) and the missing parts' (≤ −125) in `threshold_separates_the_cases`.
pub const DEFAULT_THRESHOLD: f64 = 700.0;

/// A region of interest: x, y, width, height (pixels).
pub type Roi = [usize; 4];

/// The inspection's result (the document `inspect --format json` writes).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Inspection {
    pub schema: String,
    /// 1000 × NCC of the worst tile at the best shift: the verdict's score.
    pub score: f64,
    /// 1000 × NCC of the whole region at the best shift.
    pub region_score: f64,
    /// The worst tile (x, y, width, height in the reference).
    pub worst_tile: Roi,
    pub threshold: f64,
    /// The stage image's offset from the reference (pixels).
    pub shift: [i64; 2],
    pub roi: Roi,
    /// "continue" or "part_missing".
    pub verdict: String,
    /// The paper's words: "Continue assembly" or "Part missing, stop assembly".
    pub message: String,
}

/// Where the tiles along a side of `total` pixels start, and their lengths: whole
/// tiles, and a remainder of less than half a tile joined to the last one: a thin
/// strip at the image's edge holds too few pixels for its NCC to mean much, so no
/// tile is shorter than half a tile, unless the side is.
fn tile_spans(total: usize, tile: usize) -> Vec<(usize, usize)> {
    let whole = total / tile;
    let rest = total % tile;
    if whole == 0 {
        return vec![(0, total)];
    }
    let mut spans: Vec<(usize, usize)> = (0..whole).map(|k| (k * tile, tile)).collect();
    if 2 * rest < tile {
        if let Some(last) = spans.last_mut() {
            last.1 += rest;
        }
    } else {
        spans.push((whole * tile, rest));
    }
    spans
}

/// Why two images cannot be compared.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum InspectError {
    #[error("the stage image is {}×{} but the reference is {}×{}", stage.0, stage.1, reference.0, reference.1)]
    Sizes {
        stage: (usize, usize),
        reference: (usize, usize),
    },
    #[error("--roi {},{},{},{} does not fit the {}×{} images", roi[0], roi[1], roi[2], roi[3], size.0, size.1)]
    RegionOutside { roi: Roi, size: (usize, usize) },
    #[error("the region {}×{} is too small for a ±{search} px alignment search", size.0, size.1)]
    RegionTooSmall { size: (usize, usize), search: usize },
    #[error("the reference region is flat: nothing to compare")]
    Flat,
}

/// Compares `stage` with `reference` inside `roi` (the whole reference by default),
/// searching shifts up to ±`search` pixels.
///
/// # Errors
/// The region does not fit the reference, the images differ in size, the region is too
/// small once the search margin is taken off, or it is flat (nothing to compare).
pub fn inspect(
    stage: &Plane,
    reference: &Plane,
    roi: Option<Roi>,
    search: usize,
    tile: usize,
    threshold: f64,
) -> Result<Inspection, InspectError> {
    if (stage.width, stage.height) != (reference.width, reference.height) {
        return Err(InspectError::Sizes {
            stage: (stage.width, stage.height),
            reference: (reference.width, reference.height),
        });
    }
    let roi = roi.unwrap_or([0, 0, reference.width, reference.height]);
    let [x, y, w, h] = roi;
    let fits =
        |at: usize, len: usize, limit: usize| at.checked_add(len).is_some_and(|e| e <= limit);
    if w == 0 || h == 0 || !fits(x, w, reference.width) || !fits(y, h, reference.height) {
        return Err(InspectError::RegionOutside {
            roi,
            size: (reference.width, reference.height),
        });
    }
    // The reference region, shrunk by the search margin so every shift stays inside.
    let m = search;
    let needed = m.saturating_mul(2).saturating_add(4);
    if w <= needed || h <= needed {
        return Err(InspectError::RegionTooSmall {
            size: (w, h),
            search: m,
        });
    }
    let (tw, th) = (w - 2 * m, h - 2 * m);
    let mut tpl = Plane::new(tw, th);
    for r in 0..th {
        tpl.data[r * tw..(r + 1) * tw]
            .copy_from_slice(&reference.row(y + m + r)[x + m..x + m + tw]);
    }
    let rendered = as_template(&tpl).ok_or(InspectError::Flat)?;
    // The shrunk region sits at (x + m, y + m); shifts of ±m put its corner anywhere
    // from (x, y) to (x + 2m, y + 2m), clipped at the image border.
    let (x0, y0) = (x, y);
    let x1 = (x + 2 * m).min(stage.width - tw);
    let y1 = (y + 2 * m).min(stage.height - th);
    let sums = Sums::new(stage);
    let map = ncc_map(&rendered, stage, &sums, x0..x1 + 1, y0..y1 + 1);
    let nx = x1 + 1 - x0;
    let (best, k) =
        map.iter().enumerate().fold(
            (f32::MIN, 0),
            |(b, bk), (k, &v)| if v > b { (v, k) } else { (b, bk) },
        );
    let shift = [
        (x0 + k % nx) as i64 - (x + m) as i64,
        (y0 + k / nx) as i64 - (y + m) as i64,
    ];
    // Tiles of the shrunk region, each against the stage at the same shift.
    let (mut worst, mut worst_tile) = (f64::INFINITY, [x + m, y + m, tw, th]);
    let tile = tile.max(8);
    for &(ty, hh) in &tile_spans(th, tile) {
        for &(tx, ww) in &tile_spans(tw, tile) {
            let (rx, ry) = (x + m + tx, y + m + ty);
            if ww >= 8 && hh >= 8 {
                let mut piece = Plane::new(ww, hh);
                for r in 0..hh {
                    piece.data[r * ww..(r + 1) * ww]
                        .copy_from_slice(&reference.row(ry + r)[rx..rx + ww]);
                }
                // Textured tiles only: the template's norm is √n times its std.
                if let Some(t) = as_template(&piece).filter(|t| t.norm / t.n.sqrt() >= 0.02) {
                    let sx = (rx as i64 + shift[0]) as usize;
                    let sy = (ry as i64 + shift[1]) as usize;
                    let v = ncc_at(&t, stage, &sums, sx, sy);
                    if v < worst {
                        (worst, worst_tile) = (v, [rx, ry, ww, hh]);
                    }
                }
            }
        }
    }
    // Without a textured tile, the whole region decides.
    if worst == f64::INFINITY {
        worst = f64::from(best);
    }
    let score = 1000.0 * worst;
    let ok = score >= threshold;
    Ok(Inspection {
        schema: SCHEMA.into(),
        score,
        region_score: 1000.0 * f64::from(best),
        worst_tile,
        threshold,
        shift,
        roi,
        verdict: if ok { "continue" } else { "part_missing" }.into(),
        message: if ok {
            "Continue assembly"
        } else {
            "Part missing, stop assembly"
        }
        .into(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_edge_remainder_under_half_a_tile_joins_the_last_tile() {
        assert_eq!(tile_spans(144, 64), vec![(0, 64), (64, 80)]);
        assert_eq!(tile_spans(160, 64), vec![(0, 64), (64, 64), (128, 32)]);
        assert_eq!(tile_spans(128, 64), vec![(0, 64), (64, 64)]);
        assert_eq!(tile_spans(40, 64), vec![(0, 40)]);
        // The spans cover the side exactly, without overlap.
        for total in 1..300 {
            let spans = tile_spans(total, 64);
            let mut at = 0;
            for (start, len) in spans {
                assert_eq!(start, at);
                assert!(len >= 32.min(total) && len < 96);
                at += len;
            }
            assert_eq!(at, total);
        }
    }
    use crate::vision::scene::{generate, SceneSpec};
    use crate::vision::value::value_plane;
    use image::DynamicImage;

    fn plane(spec: &SceneSpec) -> Plane {
        value_plane(&DynamicImage::ImageRgba8(generate(spec).scene)).0
    }

    fn spec(absent: usize) -> SceneSpec {
        SceneSpec {
            width: 400,
            height: 300,
            parts: 4,
            sizes: [50, 80],
            absent,
            seed: 11,
            ..SceneSpec::default()
        }
    }

    /// The same scene moved by (dx, dy) with fresh noise.
    fn moved(p: &Plane, dx: i64, dy: i64) -> Plane {
        let mut out = p.clone();
        let mut s = 12345u32;
        for y in 0..p.height {
            for x in 0..p.width {
                let (sx, sy) = (
                    (x as i64 - dx).clamp(0, p.width as i64 - 1),
                    (y as i64 - dy).clamp(0, p.height as i64 - 1),
                );
                s ^= s << 13;
                s ^= s >> 17;
                s ^= s << 5;
                let n = ((s % 1000) as f32 / 1000.0 - 0.5) * 0.03;
                out.data[y * p.width + x] = (p.at(sx as usize, sy as usize) + n).clamp(0.0, 1.0);
            }
        }
        out
    }

    #[test]
    fn the_correct_stage_passes_and_a_missing_part_stops_it() {
        let reference = plane(&spec(1));
        let good = moved(&reference, 3, -2);
        let r = inspect(&good, &reference, None, 8, 64, DEFAULT_THRESHOLD).unwrap();
        assert_eq!(r.verdict, "continue", "{r:?}");
        assert_eq!(r.shift, [3, -2]);
        assert!(r.region_score > 950.0 && r.score > 900.0, "{r:?}");
        // The same scene with one more part left out.
        let missing = moved(&plane(&spec(2)), 3, -2);
        let r = inspect(&missing, &reference, None, 8, 64, DEFAULT_THRESHOLD).unwrap();
        assert_eq!(
            (r.verdict.as_str(), r.message.as_str()),
            ("part_missing", "Part missing, stop assembly"),
            "{r:?}"
        );
    }

    #[test]
    fn a_region_looks_only_there() {
        let reference = plane(&spec(1));
        let missing = moved(&plane(&spec(2)), 0, 0);
        // Far from the missing part (part 2), the region still matches.
        let g = generate(&spec(2));
        let gone = &g.truth[1];
        let x = if gone.x > 200.0 { 10 } else { 250 };
        let r = inspect(
            &missing,
            &reference,
            Some([x, 10, 140, 280]),
            4,
            64,
            DEFAULT_THRESHOLD,
        )
        .unwrap();
        let whole = inspect(&missing, &reference, None, 4, 64, DEFAULT_THRESHOLD).unwrap();
        assert!(r.score > whole.score, "{} vs {}", r.score, whole.score);
        assert_eq!(r.verdict, "continue");
        // The worst tile of the whole image lies on the missing part.
        let [tx, ty, tw, th] = whole.worst_tile;
        let (cx, cy) = ((tx + tw / 2) as f64, (ty + th / 2) as f64);
        assert!(
            (cx - gone.x).hypot(cy - gone.y) < 80.0,
            "{:?} vs ({}, {})",
            whole.worst_tile,
            gone.x,
            gone.y
        );
    }

    /// Correct stages (moved, fresh noise) against stages with one part left out, over
    /// full-size scenes: every correct stage's worst tile above the default threshold,
    /// every missing part's below it.
    #[test]
    fn threshold_separates_the_cases() {
        let (mut correct, mut missing) = (f64::MAX, f64::MIN);
        for seed in 1..5 {
            let spec = |absent| SceneSpec {
                absent,
                seed,
                ..SceneSpec::default()
            };
            let reference = plane(&spec(2));
            let good = moved(&reference, -2, 3);
            correct = correct.min(inspect(&good, &reference, None, 8, 64, 0.0).unwrap().score);
            let gone = moved(&plane(&spec(3)), -2, 3);
            missing = missing.max(inspect(&gone, &reference, None, 8, 64, 0.0).unwrap().score);
        }
        eprintln!("worst tiles: correct stages ≥ {correct:.1}, missing parts ≤ {missing:.1}");
        assert!(
            missing < DEFAULT_THRESHOLD && DEFAULT_THRESHOLD < correct,
            "missing ≤ {missing}, correct ≥ {correct}"
        );
    }

    #[test]
    fn bad_regions_and_sizes_are_errors() {
        let a = plane(&spec(1));
        let small = Plane::new(10, 10);
        let e = inspect(&small, &a, None, 4, 64, 900.0).unwrap_err();
        assert!(
            matches!(
                e,
                InspectError::Sizes {
                    stage: (10, 10),
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains("the stage image is 10×10"), "{e}");
        let e = inspect(&a, &a, Some([390, 0, 20, 20]), 4, 64, 900.0).unwrap_err();
        assert!(matches!(e, InspectError::RegionOutside { .. }), "{e}");
        assert!(e.to_string().contains("does not fit"), "{e}");
        let e = inspect(&a, &a, Some([0, 0, 10, 10]), 4, 64, 900.0).unwrap_err();
        assert_eq!(
            e,
            InspectError::RegionTooSmall {
                size: (10, 10),
                search: 4
            }
        );
        assert!(e.to_string().contains("too small"), "{e}");
        let flat = Plane::new(400, 300);
        let e = inspect(&flat, &flat, None, 4, 64, 900.0).unwrap_err();
        assert_eq!(e, InspectError::Flat);
        assert!(e.to_string().contains("flat"), "{e}");
    }
}
