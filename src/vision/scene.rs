//! Synthetic bin scenes with known truth, for tests, benches and the demo: a textured
//! background (value noise at several frequencies) under an illumination gradient,
//! parts with their own multi-frequency textures and shapes (alpha masks), pasted at
//! known position, rotation (0–360°) and scale, some left out, then sensor noise —
//! optionally harder: blur, stronger noise, ±20 % brightness on the parts.
//!
//! A part is pasted with the same convention as locate: template point p lands at
//! (x, y) + scale · [[cos a, sin a], [−sin a, cos a]] · (p − c), c its centre.

use image::{Rgba, RgbaImage};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// One part's place in a scene, or its absence.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct Truth {
    pub name: String,
    pub present: bool,
    pub x: f64,
    pub y: f64,
    pub angle_deg: f64,
    pub scale: f64,
}

/// The schema name of scene-truth.json.
pub const TRUTH_SCHEMA: &str = "asmplan/scene-truth/v1";

/// scene-truth.json: where the generator put each part (pixels, degrees), so that
/// what `locate` finds can be scored against it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TruthDoc {
    pub schema: String,
    /// The scene's width and height in pixels.
    pub scene: [u32; 2],
    pub parts: Vec<Truth>,
}

impl TruthDoc {
    pub fn new(width: u32, height: u32, parts: Vec<Truth>) -> TruthDoc {
        TruthDoc {
            schema: TRUTH_SCHEMA.into(),
            scene: [width, height],
            parts,
        }
    }
}

/// What to generate.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneSpec {
    pub width: u32,
    pub height: u32,
    pub parts: usize,
    /// Template sides are drawn from this range (pixels).
    pub sizes: [u32; 2],
    pub scales: [f64; 2],
    /// How many of the parts are left out.
    pub absent: usize,
    /// Instances of each present part (the truth lists each).
    pub copies: usize,
    /// Instances of part k, where given (overrides `copies`).
    pub pieces: Vec<usize>,
    /// Parts placed but not drawn: the scene is the one without this list, less these
    /// parts (everything else, noise included, is identical), as an assembly stage
    /// with a part missing.
    pub hidden: Vec<usize>,
    /// Name of part k, where given (else `part{k+1}`): the template's file stem.
    pub names: Vec<String>,
    /// Harder: Gaussian-ish blur, noise σ 0.04 instead of 0.015, part brightness ±20 %.
    pub hard: bool,
    pub seed: u64,
}

impl Default for SceneSpec {
    fn default() -> SceneSpec {
        SceneSpec {
            width: 1296,
            height: 966,
            parts: 8,
            sizes: [60, 120],
            scales: [0.85, 1.2],
            absent: 2,
            copies: 1,
            pieces: Vec::new(),
            hidden: Vec::new(),
            names: Vec::new(),
            hard: false,
            seed: 1,
        }
    }
}

/// A generated scene: the image, each part's template (RGBA, shape in alpha) and the
/// truth, one entry per instance (in part order).
pub struct Generated {
    pub scene: RgbaImage,
    pub templates: Vec<(String, RgbaImage)>,
    pub truth: Vec<Truth>,
}

/// Smooth value noise: a lattice of random values every `cell` pixels, interpolated.
struct Noise {
    cell: f64,
    w: usize,
    lattice: Vec<f64>,
}

impl Noise {
    fn new(rng: &mut ChaCha8Rng, width: u32, height: u32, cell: f64) -> Noise {
        let w = (f64::from(width) / cell).ceil() as usize + 2;
        let h = (f64::from(height) / cell).ceil() as usize + 2;
        Noise {
            cell,
            w,
            lattice: (0..w * h).map(|_| rng.gen::<f64>()).collect(),
        }
    }

    fn at(&self, x: f64, y: f64) -> f64 {
        let (gx, gy) = (x / self.cell, y / self.cell);
        let (ix, iy) = (gx.floor() as usize, gy.floor() as usize);
        let (fx, fy) = (gx - ix as f64, gy - iy as f64);
        let s = |t: f64| t * t * (3.0 - 2.0 * t);
        let (sx, sy) = (s(fx), s(fy));
        let v = |i: usize, j: usize| self.lattice[j * self.w + i];
        let top = v(ix, iy) * (1.0 - sx) + v(ix + 1, iy) * sx;
        let bottom = v(ix, iy + 1) * (1.0 - sx) + v(ix + 1, iy + 1) * sx;
        top * (1.0 - sy) + bottom * sy
    }
}

fn octaves(rng: &mut ChaCha8Rng, w: u32, h: u32, cells: &[f64]) -> Vec<(Noise, f64)> {
    let mut amp = 1.0;
    cells
        .iter()
        .map(|&c| {
            let n = Noise::new(rng, w, h, c);
            amp *= 0.6;
            (n, amp)
        })
        .collect()
}

fn sample(oct: &[(Noise, f64)], x: f64, y: f64) -> f64 {
    let total: f64 = oct.iter().map(|o| o.1).sum();
    oct.iter().map(|(n, a)| a * n.at(x, y)).sum::<f64>() / total
}

/// One part template: a textured shape with a hole or notch so that it is not symmetric.
fn part(rng: &mut ChaCha8Rng, k: usize, w: u32, h: u32) -> RgbaImage {
    let tex = octaves(rng, w, h, &[w as f64 / 2.0, 9.0, 4.0, 2.0]);
    let hue = [
        [0.9, 0.5, 0.2],
        [0.3, 0.6, 0.9],
        [0.5, 0.9, 0.4],
        [0.9, 0.8, 0.3],
        [0.7, 0.4, 0.8],
        [0.4, 0.8, 0.8],
        [0.9, 0.4, 0.5],
        [0.6, 0.6, 0.6],
    ][k % 8];
    let (fw, fh) = (f64::from(w), f64::from(h));
    let shape = k % 4;
    let notch = [rng.gen_range(0.2..0.4) * fw, rng.gen_range(0.2..0.4) * fh];
    RgbaImage::from_fn(w, h, |x, y| {
        let (u, v) = ((f64::from(x) + 0.5) / fw, (f64::from(y) + 0.5) / fh);
        let inside = match shape {
            // A plate with a corner notch.
            0 => !(f64::from(x) > fw - notch[0] && f64::from(y) < notch[1]),
            // A disc with an off-centre hole.
            1 => {
                let r = ((u - 0.5).powi(2) + (v - 0.5).powi(2)).sqrt();
                r < 0.5 && ((u - 0.68).powi(2) + (v - 0.4).powi(2)).sqrt() > 0.12
            }
            // An L.
            2 => u < 0.45 || v > 0.55,
            // A bar with a round end.
            _ => v > 0.2 && v < 0.8 && (u < 0.75 || ((u - 0.75) * fw / fh).hypot(v - 0.5) < 0.3),
        };
        let t = sample(&tex, f64::from(x), f64::from(y));
        // Stripes give the texture a direction.
        let stripe = 0.15 * ((f64::from(x) * 0.35 + f64::from(y) * 0.12).sin());
        let value = (0.35 + 0.6 * t + stripe).clamp(0.0, 1.0);
        let c = |i: usize| (255.0 * (value * hue[i] + 0.1).min(1.0)) as u8;
        Rgba([c(0), c(1), c(2), if inside { 255 } else { 0 }])
    })
}

/// Bilinear RGBA sample with alpha 0 outside.
fn rgba_at(img: &RgbaImage, x: f64, y: f64) -> [f64; 4] {
    let (w, h) = (img.width() as f64, img.height() as f64);
    if x < -0.5 || y < -0.5 || x > w - 0.5 || y > h - 0.5 {
        return [0.0; 4];
    }
    let (x, y) = (x.clamp(0.0, w - 1.0), y.clamp(0.0, h - 1.0));
    let (x0, y0) = (x.floor() as u32, y.floor() as u32);
    let (x1, y1) = (
        (x0 + 1).min(img.width() - 1),
        (y0 + 1).min(img.height() - 1),
    );
    let (fx, fy) = (x - f64::from(x0), y - f64::from(y0));
    let mut out = [0.0; 4];
    for (i, o) in out.iter_mut().enumerate() {
        let p = |a: u32, b: u32| f64::from(img.get_pixel(a, b).0[i]);
        *o = (p(x0, y0) * (1.0 - fx) + p(x1, y0) * fx) * (1.0 - fy)
            + (p(x0, y1) * (1.0 - fx) + p(x1, y1) * fx) * fy;
    }
    out
}

/// Generates a scene.
pub fn generate(spec: &SceneSpec) -> Generated {
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    let (w, h) = (spec.width, spec.height);
    let bg = octaves(&mut rng, w, h, &[160.0, 40.0, 9.0, 3.0]);
    let gradient = [rng.gen_range(-0.25..0.25), rng.gen_range(-0.25..0.25)];
    let mut canvas: Vec<[f64; 3]> = (0..w * h)
        .map(|i| {
            let (x, y) = (f64::from(i % w), f64::from(i / w));
            let light = 1.0
                + gradient[0] * (x / f64::from(w) - 0.5)
                + gradient[1] * (y / f64::from(h) - 0.5);
            let v = (0.25 + 0.4 * sample(&bg, x, y)) * light;
            [v * 0.95, v * 0.9, v * 0.8]
        })
        .collect();
    let mut templates = Vec::new();
    let mut truth = Vec::new();
    let mut placed: Vec<([f64; 2], f64)> = Vec::new();
    for k in 0..spec.parts {
        let (tw, th) = (
            rng.gen_range(spec.sizes[0]..=spec.sizes[1]),
            rng.gen_range(spec.sizes[0]..=spec.sizes[1]),
        );
        let tpl = part(&mut rng, k, tw, th);
        let name = spec
            .names
            .get(k)
            .cloned()
            .unwrap_or_else(|| format!("part{}", k + 1));
        let present = k >= spec.absent;
        let copies = if present {
            spec.pieces.get(k).copied().unwrap_or(spec.copies).max(1)
        } else {
            1
        };
        for _ in 0..copies {
            let scale = rng.gen_range(spec.scales[0]..=spec.scales[1]);
            let angle = rng.gen_range(0.0..360.0f64);
            let radius = 0.5 * f64::from(tw).hypot(f64::from(th)) * scale;
            // A free spot: inside the image with a margin, apart from the other parts.
            let mut pos = [0.0, 0.0];
            for _ in 0..1000 {
                pos = [
                    rng.gen_range(radius + 4.0..f64::from(w) - radius - 4.0),
                    rng.gen_range(radius + 4.0..f64::from(h) - radius - 4.0),
                ];
                if placed
                    .iter()
                    .all(|(p, r)| (p[0] - pos[0]).hypot(p[1] - pos[1]) > r + radius + 6.0)
                {
                    break;
                }
            }
            if present {
                placed.push((pos, radius));
                let gain = if spec.hard {
                    rng.gen_range(0.8..1.2)
                } else {
                    1.0
                };
                if !spec.hidden.contains(&k) {
                    paste(&mut canvas, w, h, &tpl, pos, angle, scale, gain);
                }
            }
            truth.push(Truth {
                name: name.clone(),
                present: present && !spec.hidden.contains(&k),
                x: pos[0],
                y: pos[1],
                angle_deg: angle,
                scale,
            });
        }
        templates.push((name, tpl));
    }
    if spec.hard {
        canvas = blur(&canvas, w as usize, h as usize);
    }
    let sigma = if spec.hard { 0.04 } else { 0.015 };
    let scene = RgbaImage::from_fn(w, h, |x, y| {
        let v = canvas[(y * w + x) as usize];
        // Noise: the sum of three uniforms, about Gaussian, same in each channel.
        let n = sigma * (rng.gen::<f64>() + rng.gen::<f64>() + rng.gen::<f64>() - 1.5) * 2.0;
        let c = |i: usize| (255.0 * (v[i] + n).clamp(0.0, 1.0)).round() as u8;
        Rgba([c(0), c(1), c(2), 255])
    });
    Generated {
        scene,
        templates,
        truth,
    }
}

/// The camera's next picture of the same stage: `img` moved by (dx, dy) pixels (the
/// fixture is never put back to the pixel; edges repeat), with fresh noise of the easy
/// scenes' strength. For inspection: a correct stage that is not the reference's bits.
pub fn reshoot(img: &RgbaImage, dx: i64, dy: i64, seed: u64) -> RgbaImage {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (w, h) = (i64::from(img.width()), i64::from(img.height()));
    RgbaImage::from_fn(img.width(), img.height(), |x, y| {
        let sx = (i64::from(x) - dx).clamp(0, w - 1) as u32;
        let sy = (i64::from(y) - dy).clamp(0, h - 1) as u32;
        let p = img.get_pixel(sx, sy).0;
        let n =
            0.015 * 255.0 * (rng.gen::<f64>() + rng.gen::<f64>() + rng.gen::<f64>() - 1.5) * 2.0;
        let c = |i: usize| (f64::from(p[i]) + n).round().clamp(0.0, 255.0) as u8;
        Rgba([c(0), c(1), c(2), p[3]])
    })
}

/// Pastes a part with its centre at `pos`, turned by `angle` (degrees) and scaled, its
/// colour times `gain`, alpha-blended onto the canvas.
#[allow(clippy::too_many_arguments)]
fn paste(
    canvas: &mut [[f64; 3]],
    w: u32,
    h: u32,
    tpl: &RgbaImage,
    pos: [f64; 2],
    angle: f64,
    scale: f64,
    gain: f64,
) {
    let (tw, th) = (tpl.width(), tpl.height());
    let radius = 0.5 * f64::from(tw).hypot(f64::from(th)) * scale;
    let (c, s) = (angle.to_radians().cos(), angle.to_radians().sin());
    let centre = [(f64::from(tw) - 1.0) / 2.0, (f64::from(th) - 1.0) / 2.0];
    let r = radius.ceil() as i64 + 1;
    for y in (pos[1] as i64 - r).max(0)..(pos[1] as i64 + r).min(i64::from(h)) {
        for x in (pos[0] as i64 - r).max(0)..(pos[0] as i64 + r).min(i64::from(w)) {
            let (dx, dy) = ((x as f64 - pos[0]) / scale, (y as f64 - pos[1]) / scale);
            let px = centre[0] + c * dx - s * dy;
            let py = centre[1] + s * dx + c * dy;
            let p = rgba_at(tpl, px, py);
            let a = p[3] / 255.0;
            if a > 0.0 {
                let dst = &mut canvas[(y as u32 * w + x as u32) as usize];
                for i in 0..3 {
                    dst[i] = dst[i] * (1.0 - a) + a * gain * p[i] / 255.0;
                }
            }
        }
    }
}

/// A 3 × 3 binomial blur.
fn blur(c: &[[f64; 3]], w: usize, h: usize) -> Vec<[f64; 3]> {
    let k = [0.25, 0.5, 0.25];
    let mut out = c.to_vec();
    for y in 0..h {
        for x in 0..w {
            let mut acc = [0.0; 3];
            for (j, kj) in k.iter().enumerate() {
                for (i, ki) in k.iter().enumerate() {
                    let xx = (x + i).saturating_sub(1).min(w - 1);
                    let yy = (y + j).saturating_sub(1).min(h - 1);
                    for ch in 0..3 {
                        acc[ch] += kj * ki * c[yy * w + xx][ch];
                    }
                }
            }
            out[y * w + x] = acc;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::ncc::{ncc_at, render, Sums};
    use crate::vision::value::value_plane;
    use image::DynamicImage;

    fn small(seed: u64, hard: bool) -> Generated {
        generate(&SceneSpec {
            width: 320,
            height: 240,
            parts: 3,
            sizes: [40, 60],
            absent: 1,
            hard,
            seed,
            ..SceneSpec::default()
        })
    }

    /// NCC of the template rendered at the truth's pose, at the truth's position.
    fn truth_score(g: &Generated, k: usize) -> f64 {
        let (v, _) = value_plane(&DynamicImage::ImageRgba8(g.scene.clone()));
        let (tv, tm) = value_plane(&DynamicImage::ImageRgba8(g.templates[k].1.clone()));
        let t = &g.truth[k];
        let c = [
            (tv.width as f64 - 1.0) / 2.0,
            (tv.height as f64 - 1.0) / 2.0,
        ];
        let r = render(&tv, tm.as_ref(), c, t.angle_deg.to_radians(), t.scale).unwrap();
        // The rendering's centre pixel sits on the truth's nearest pixel; the sub-pixel
        // remainder costs a little correlation.
        let (x, y) = (
            t.x.round() as usize - r.centre[0] as usize,
            t.y.round() as usize - r.centre[1] as usize,
        );
        ncc_at(&r, &v, &Sums::new(&v), x, y)
    }

    #[test]
    fn parts_are_pasted_where_the_truth_says() {
        for seed in 1..4 {
            let g = small(seed, false);
            assert!(!g.truth[0].present);
            for k in 1..3 {
                let s = truth_score(&g, k);
                assert!(s > 0.8, "seed {seed} part {k}: {s}");
            }
            // The absent part's would-be place holds background only.
            assert!(truth_score(&g, 0) < 0.5);
        }
    }

    #[test]
    fn hard_scenes_still_put_parts_where_the_truth_says() {
        let g = small(2, true);
        for k in 1..3 {
            let s = truth_score(&g, k);
            assert!(s > 0.6, "part {k}: {s}");
        }
    }

    #[test]
    fn a_seed_gives_the_same_scene() {
        let (a, b) = (small(5, false), small(5, false));
        assert_eq!(a.scene.as_raw(), b.scene.as_raw());
        assert_eq!(a.truth, b.truth);
        assert_ne!(small(6, false).scene.as_raw(), a.scene.as_raw());
    }

    #[test]
    fn a_hidden_part_leaves_the_rest_of_the_scene_unchanged() {
        let spec = SceneSpec {
            width: 320,
            height: 240,
            parts: 3,
            sizes: [40, 60],
            absent: 0,
            pieces: vec![1, 2, 1],
            names: vec!["base".into(), "screw".into()],
            seed: 3,
            ..SceneSpec::default()
        };
        let full = generate(&spec);
        let names: Vec<&str> = full.truth.iter().map(|t| t.name.as_str()).collect();
        assert_eq!(names, ["base", "screw", "screw", "part3"]);
        let less = generate(&SceneSpec {
            hidden: vec![0],
            ..spec
        });
        assert!(!less.truth[0].present && less.truth[1..].iter().all(|t| t.present));
        // Every pixel away from the hidden part is the same; the part's own are not.
        let t = &full.truth[0];
        let (tw, th) = full.templates[0].1.dimensions();
        let reach = 0.5 * f64::from(tw).hypot(f64::from(th)) * t.scale + 2.0;
        let mut inside_changed = 0;
        for (x, y, p) in full.scene.enumerate_pixels() {
            let q = less.scene.get_pixel(x, y);
            if (f64::from(x) - t.x).hypot(f64::from(y) - t.y) > reach {
                assert_eq!(p, q, "pixel {x},{y}");
            } else if p != q {
                inside_changed += 1;
            }
        }
        assert!(inside_changed > 500, "{inside_changed}");
    }
}
