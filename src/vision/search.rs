//! Coarse-to-fine search for one template in a scene (section 3.4, Fig. 19): every
//! angle (0–360°) and scale at the template's coarsest pyramid level, several
//! candidates kept there, then at each finer level only a neighbourhood of each
//! candidate in position, angle and scale, and at full resolution a parabola through
//! the scores around the peak for sub-pixel position and sub-degree angle.
//!
//! The coarse search runs on a plane of the template's own size: the pyramid level
//! shrunk by a factor in [1, 2) so that the template is `MIN_COARSE_PX` across at the
//! smallest scale. Its cost falls with the third power of that size (positions, rows
//! of the mask, angles; the numerators come by FFT, [`super::spectral`], whatever the
//! template's area), and a whole octave is too coarse a step: at /8 the parts' texture
//! is gone and a blurred template matches the background's blobs, at /4 most of these
//! templates cost several times what they need. The coarse plane's peaks are then
//! searched again, at nearby angles and scales, at the level it was shrunk from
//! (`rescan`). Coarse steps follow the template's size: at radius r (pixels) an angle step of ARC/r radians and a
//! scale step of e^(ARC/r) move its rim by ARC pixels; each finer level halves both.
//! ARC = 4 finds every part of the generated scenes as well as ARC = 1 did (0.4 px,
//! 0.8°, 1.3 %) at a sixteenth of the renderings.

use std::borrow::Cow;
use std::collections::VecDeque;
use std::sync::OnceLock;

use rayon::prelude::*;

use super::ncc::{ncc_at, ncc_map_into, rank_rows, render, RankSums, Rendered, Sums, NARROW};
use super::pyramid::{down_masked, pyramid, shrink, shrink_blur_masked};
use super::spectral::Spectrum;
use super::value::Plane;

/// Search settings.
#[derive(Debug, Clone, PartialEq)]
pub struct Config {
    /// Pyramid levels (1 = full resolution only).
    pub levels: usize,
    /// Smallest and largest scale (rendered size over template size).
    pub scales: [f64; 2],
    /// Matches wanted per template.
    pub max_matches: usize,
    /// Coarse candidates kept per wanted match.
    pub candidates_per_match: usize,
    /// Further candidates returned after the wanted matches (other places, best first,
    /// from the candidates already refined), so that a caller may drop some.
    pub spare: usize,
}

impl Default for Config {
    fn default() -> Config {
        Config {
            levels: 4,
            scales: [0.8, 1.25],
            max_matches: 1,
            candidates_per_match: 6,
            spare: 0,
        }
    }
}

/// One match: where the template's centre lands (full-resolution pixels), its angle
/// (degrees counter-clockwise as seen, [0, 360)), scale, and NCC (−1…1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Found {
    pub x: f64,
    pub y: f64,
    pub angle_deg: f64,
    pub scale: f64,
    pub ncc: f64,
}

/// A scene ready to search: its pyramid and each level's sums.
pub struct Scene {
    pub levels: Vec<Plane>,
    sums: Vec<Sums>,
}

impl Scene {
    pub fn new(v: &Plane, levels: usize) -> Scene {
        Scene::build(v, levels, |_| ()).0
    }

    /// The scene, built while `during` runs on its pyramid: the coarse sweeps need
    /// only the levels, so the sums the finer stages need (20 MB at full resolution)
    /// are made alongside them instead of before.
    pub fn build<R: Send>(
        v: &Plane,
        levels: usize,
        during: impl FnOnce(&[Plane]) -> R + Send,
    ) -> (Scene, R) {
        let levels = pyramid(v, levels);
        let (sums, r) = rayon::join(
            || levels.iter().map(Sums::new).collect(),
            || during(&levels),
        );
        (Scene { levels, sums }, r)
    }
}

/// A template ready to search: its pyramid (and its mask's) and its size.
pub struct Template {
    pub levels: Vec<(Plane, Option<Plane>)>,
    pub width: usize,
    pub height: usize,
}

impl Template {
    pub fn new(v: &Plane, mask: Option<&Plane>, levels: usize) -> Template {
        let full = mask.cloned().unwrap_or_else(|| full_mask(v));
        let mut out = vec![(v.clone(), mask.map(erode))];
        let (mut pv, mut pm) = (v.clone(), full);
        for _ in 1..levels.max(1) {
            (pv, pm) = down_masked(&pv, &pm);
            out.push((pv.clone(), Some(pm.clone())));
        }
        Template {
            levels: out,
            width: v.width,
            height: v.height,
        }
    }

    /// The template's centre ((w − 1)/2, (h − 1)/2) in level-l pixels.
    fn centre(&self, l: usize) -> [f64; 2] {
        let f = f64::from(1u32 << l);
        [
            (self.width as f64 - 1.0) / 2.0 / f,
            (self.height as f64 - 1.0) / 2.0 / f,
        ]
    }

    fn render(&self, l: usize, angle_deg: f64, scale: f64) -> Option<Rendered> {
        let (p, m) = &self.levels[l];
        render(p, m.as_ref(), self.centre(l), angle_deg.to_radians(), scale)
    }

    /// Half the diagonal at level l and scale 1 (pixels).
    fn radius(&self, l: usize) -> f64 {
        0.5 * (self.width as f64).hypot(self.height as f64) / f64::from(1u32 << l)
    }
}

/// The mask without its rim: the pixels whose 3 × 3 neighbourhood lies on it. In the
/// scene a part's rim pixels mix it with the background, which the template cannot
/// know; counting them made every match prefer a scale about 1.5 % small (the
/// rendering that leaves them out) and moved the centres of asymmetric parts by up
/// to 0.75 px. The pyramid's levels drop their rim the same way ([`down_masked`]).
fn erode(m: &Plane) -> Plane {
    let mut out = Plane::new(m.width, m.height);
    for y in 0..m.height {
        for x in 0..m.width {
            let on = (y.saturating_sub(1)..(y + 2).min(m.height)).all(|yy| {
                (x.saturating_sub(1)..(x + 2).min(m.width)).all(|xx| m.at(xx, yy) >= 0.5)
            });
            out.data[y * m.width + x] = if on { 1.0 } else { 0.0 };
        }
    }
    out
}

fn full_mask(v: &Plane) -> Plane {
    let mut m = Plane::new(v.width, v.height);
    m.data.iter_mut().for_each(|x| *x = 1.0);
    m
}

/// The plane of one template's coarse search: scene level `level` shrunk by `zoom`
/// ([`shrink`]), so that the template is [`MIN_COARSE_PX`] across at the smallest
/// scale, and the template's level blurred to match.
struct CoarsePlane<'a> {
    level: usize,
    zoom: f64,
    /// Borrowed from the pyramids when the level is searched as it is.
    plane: Cow<'a, Plane>,
    sums: RankSums,
    spectrum: Spectrum,
    template: Cow<'a, Plane>,
    mask: Option<Cow<'a, Plane>>,
}

/// Below this a shrink is not worth its cost: the level is searched as it is.
const MIN_ZOOM: f64 = 1.05;

impl<'a> CoarsePlane<'a> {
    fn new(t: &'a Template, cfg: &Config, levels: &'a [Plane]) -> CoarsePlane<'a> {
        let deepest = cfg.levels.min(levels.len()).min(t.levels.len()) - 1;
        let small = t.width.min(t.height) as f64 * cfg.scales[0];
        // Level-0 pixels per coarse pixel, within the pyramid.
        let factor = (small / MIN_COARSE_PX).clamp(1.0, f64::from(1u32 << deepest));
        // Never the next level as it is when the template would be under size there:
        // seed 23's part 5 (67 × 103 px) was 13.4 px across on level 2, and its coarse
        // peak converged 16 px off; shrunk from level 1 (and rescanned there) it is
        // found, and seeds 1–30 keep every part. The cost: level-1 rescans for such
        // templates, about a tenth of the bench scene's time.
        let level = (factor.log2().floor() as usize).min(deepest);
        let zoom = factor / f64::from(1u32 << level);
        let (tv, tm) = &t.levels[level];
        if zoom < MIN_ZOOM {
            return CoarsePlane {
                level,
                zoom: 1.0,
                plane: Cow::Borrowed(&levels[level]),
                sums: RankSums::new(&levels[level]),
                spectrum: Spectrum::new(&levels[level]),
                template: Cow::Borrowed(tv),
                mask: tm.as_ref().map(Cow::Borrowed),
            };
        }
        let full = tm.clone().unwrap_or_else(|| full_mask(tv));
        let (template, mask) = shrink_blur_masked(tv, &full, zoom);
        let plane = shrink(&levels[level], zoom);
        let sums = RankSums::new(&plane);
        let spectrum = Spectrum::new(&plane);
        CoarsePlane {
            level,
            zoom,
            plane: Cow::Owned(plane),
            sums,
            spectrum,
            template: Cow::Owned(template),
            mask: Some(Cow::Owned(mask)),
        }
    }

    /// The template at this plane's spacing.
    fn render(&self, t: &Template, angle_deg: f64, scale: f64) -> Option<Rendered> {
        render(
            &self.template,
            self.mask.as_deref(),
            t.centre(self.level),
            angle_deg.to_radians(),
            scale / self.zoom,
        )
    }
}

/// A hypothesis being refined: level-l position of the centre, angle, scale, score.
#[derive(Debug, Clone, Copy)]
struct Cand {
    x: f64,
    y: f64,
    angle: f64,
    scale: f64,
    score: f64,
}

/// Scores the rendering with its centre at integer level pixel (cx, cy), or None when it
/// does not fit inside the scene there.
fn score_at(r: &Rendered, scene: &Plane, sums: &Sums, cx: i64, cy: i64) -> Option<f64> {
    let (x, y) = (cx - r.centre[0] as i64, cy - r.centre[1] as i64);
    if x < 0 || y < 0 || x as usize + r.width > scene.width || y as usize + r.height > scene.height
    {
        return None;
    }
    Some(ncc_at(r, scene, sums, x as usize, y as usize))
}

/// The offset of a parabola's vertex through (−1, a), (0, b), (1, c), in [−0.5, 0.5].
pub fn parabola_peak(a: f64, b: f64, c: f64) -> f64 {
    let den = a - 2.0 * b + c;
    if den >= 0.0 {
        return 0.0;
    }
    (0.5 * (a - c) / den).clamp(-0.5, 0.5)
}

/// The template's smaller side at the smallest scale on its coarse plane (pixels). On
/// 16 generated full-size scenes (`make_scene` seeds 1–16, six of them hard): at 12 the
/// true place of one part in ten ranked below the top 200 coarse peaks (its texture
/// is gone there); at 14 it ranked in the top 60, and all 16 scenes kept every part
/// the earlier fixed-level search found; 16 cost 2.4 times as much. With the FFT
/// numerators the cost grows with the third power of the size, and the bar is the
/// same: on `make_scene` seeds 1–60, 13 (and 12.5) lose four parts that 14 finds.
const MIN_COARSE_PX: f64 = 14.0;

/// Coarse peaks searched again per wanted match ([`rescan`]): 30 lost two parts of the
/// 16 scenes that 60 finds.
const COARSE_PEAKS: usize = 60;

/// All angles and scales at the coarse level: the best (score, angle, scale) for every
/// centre pixel, then the strongest local peaks, at least a template radius apart.
/// The size of a template's coarse sweep, as [`CoarsePlane::new`] and [`coarse`] choose
/// it: the poses tried, and the level-0 pixels per coarse pixel. Its work is the poses
/// times the scene's pixels over the square of the factor.
pub fn coarse_size(width: usize, height: usize, cfg: &Config) -> (usize, f64) {
    let deepest = cfg.levels.max(1) - 1;
    let small = width.min(height) as f64 * cfg.scales[0];
    let factor = (small / MIN_COARSE_PX).clamp(1.0, f64::from(1u32 << deepest));
    let level = (factor.log2().floor() as usize).min(deepest);
    let mut zoom = factor / f64::from(1u32 << level);
    if zoom < MIN_ZOOM {
        zoom = 1.0;
    }
    let r = 0.5 * (width as f64).hypot(height as f64) / f64::from(1u32 << level) / zoom;
    let (_, n_angles, _, n_scales) = steps(r, cfg);
    (n_angles * n_scales, f64::from(1u32 << level) * zoom)
}

/// How far (pixels) the template's rim moves between neighbouring coarse angles and scales.
const ARC: f64 = 4.0;

/// The angle step (degrees) and count, and the log-scale step and count, that move the
/// rim of a template of radius `r` (pixels at scale 1) by [`ARC`] pixels.
fn steps(r: f64, cfg: &Config) -> (f64, usize, f64, usize) {
    let r = r * (cfg.scales[0] * cfg.scales[1]).sqrt();
    let n_angles = ((std::f64::consts::TAU * r / ARC).ceil() as usize).max(12);
    let span = (cfg.scales[1] / cfg.scales[0]).ln();
    let n_scales = ((span * r / ARC).ceil() as usize + 1).max(1);
    let scale_step = if n_scales > 1 {
        span / (n_scales - 1) as f64
    } else {
        0.0
    };
    (360.0 / n_angles as f64, n_angles, scale_step, n_scales)
}

fn coarse(t: &Template, cfg: &Config, cp: &CoarsePlane, keep: usize) -> (Vec<Cand>, f64, f64) {
    let (plane, sums) = (&cp.plane, &cp.sums);
    let (angle_step, n_angles, scale_step, n_scales) = steps(t.radius(cp.level) / cp.zoom, cfg);
    let r = t.radius(cp.level) / cp.zoom * (cfg.scales[0] * cfg.scales[1]).sqrt();
    let (w, h) = (plane.width, plane.height);
    // Every rendering in parallel (a template's sweep is most of its time, and the
    // templates differ in size), each worker keeping its own best map; merged by the
    // higher score, ties to the first pose in (scale, angle) order, so the result is
    // the sequential sweep's for any number of threads.
    let poses: Vec<(u32, u32)> = (0..n_scales as u32)
        .flat_map(|k| (0..n_angles as u32).map(move |j| (k, j)))
        .collect();
    // The best score and pose (k · 2¹⁶ + j, so that the first pose in (scale, angle)
    // order is the lowest) at each centre pixel, in two planes: the update vectorizes.
    let fresh = || (vec![f32::MIN; w * h], vec![u32::MAX; w * h]);
    let (best, pose) = poses
        .par_iter()
        .fold(
            || {
                let (b, p) = fresh();
                (b, p, cp.spectrum.workspace())
            },
            |(mut best, mut pose, mut ws), &(k, j)| {
                let scale = cfg.scales[0] * (scale_step * f64::from(k)).exp();
                let Some(rend) = cp.render(t, f64::from(j) * angle_step, scale) else {
                    return (best, pose, ws);
                };
                if rend.width > w || rend.height > h {
                    return (best, pose, ws);
                }
                let (nx, ny) = (w - rend.width + 1, h - rend.height + 1);
                let (ox, oy) = (rend.centre[0] as usize, rend.centre[1] as usize);
                let code = k << 16 | j;
                let nums = cp.spectrum.correlate(&rend, &mut ws);
                rank_rows(&rend, nums, sums, nx, ny, &mut |x, y, row| {
                    let at = (y + oy) * w + ox + x;
                    let n = row.len();
                    let targets = best[at..at + n].iter_mut().zip(&mut pose[at..at + n]);
                    for ((b, p), &s) in targets.zip(row) {
                        let up = s > *b;
                        *b = if up { s } else { *b };
                        *p = if up { code } else { *p };
                    }
                });
                (best, pose, ws)
            },
        )
        .map(|(b, p, _)| (b, p))
        .reduce_with(|(mut a, mut pa), (b, pb)| {
            for (((x, px), y), py) in a.iter_mut().zip(&mut pa).zip(&b).zip(&pb) {
                if *y > *x || (*y == *x && *py < *px) {
                    (*x, *px) = (*y, *py);
                }
            }
            (a, pa)
        })
        .unwrap_or_else(fresh);
    // Peaks: the local maxima (3 × 3), the strongest first, each suppressing its
    // neighbourhood.
    let is_peak = |i: usize| {
        let (x, y) = (i % w, i / w);
        let v = best[i];
        v > 0.0
            && (y.saturating_sub(1)..(y + 2).min(h))
                .all(|yy| (x.saturating_sub(1)..(x + 2).min(w)).all(|xx| best[yy * w + xx] <= v))
    };
    let mut order: Vec<usize> = (0..w * h).filter(|&i| is_peak(i)).collect();
    order.sort_by(|&a, &b| best[b].total_cmp(&best[a]).then(a.cmp(&b)));
    let min_d2 = (0.75 * r).powi(2);
    let mut out: Vec<Cand> = Vec::new();
    for i in order {
        if out.len() >= keep {
            break;
        }
        let (x, y) = ((i % w) as f64, (i / w) as f64);
        if out
            .iter()
            .any(|c| (c.x - x).powi(2) + (c.y - y).powi(2) < min_d2)
        {
            continue;
        }
        let (s, j, k) = (best[i], pose[i] & 0xffff, pose[i] >> 16);
        out.push(Cand {
            x,
            y,
            angle: j as f64 * angle_step,
            scale: cfg.scales[0] * (scale_step * k as f64).exp(),
            score: f64::from(s),
        });
    }
    (out, angle_step, scale_step)
}

/// The coarse plane's peaks (moved to level-l pixels) searched again at pyramid level
/// l, where the template has its texture back: the angles and scales within one
/// coarse step of the peak's, and positions within ±`reach` rows and a kernel block
/// of columns. The coarse plane is cheap enough to rank the whole scene but not to
/// tell the part among its peaks (see [`MIN_COARSE_PX`]). The best pose near each
/// peak, and the angle and scale steps used. (Every scale, as before, found the same
/// parts of seeds 1–60 to the same accuracy, at 3 % more of the whole search.)
fn rescan(
    t: &Template,
    cfg: &Config,
    scene: &Scene,
    l: usize,
    peaks: &[Cand],
    (coarse_angle_step, coarse_scale_step): (f64, f64),
    reach: i64,
) -> (Vec<Cand>, f64, f64) {
    let (plane, sums) = (&scene.levels[l], &scene.sums[l]);
    let (angle_step, n_angles, scale_step, n_scales) = steps(t.radius(l), cfg);
    let m = (coarse_angle_step / angle_step).ceil() as i64;
    // Renderings on this level's grid of angles and scales, each made once: the peaks
    // share most of them. The peaks are searched in parallel (a part searched again
    // after the others is searched alone).
    let cache: Vec<OnceLock<Option<Rendered>>> =
        (0..n_angles * n_scales).map(|_| OnceLock::new()).collect();
    let best_near = |p: &Cand| {
        let mut map = Vec::new();
        let mut best: Option<Cand> = None;
        let j0 = (p.angle / angle_step).round() as i64;
        let (k_lo, k_hi) = if scale_step > 0.0 {
            let kc = ((p.scale / cfg.scales[0]).ln() / scale_step).round() as i64;
            let ms = (coarse_scale_step / scale_step).ceil() as i64;
            (
                (kc - ms).max(0) as usize,
                ((kc + ms).max(0) as usize).min(n_scales - 1),
            )
        } else {
            (0, n_scales - 1)
        };
        for k in k_lo..=k_hi {
            let scale = cfg.scales[0] * (scale_step * k as f64).exp();
            for j in j0 - m..=j0 + m {
                let jj = j.rem_euclid(n_angles as i64) as usize;
                let angle = jj as f64 * angle_step;
                let rend = cache[k * n_angles + jj].get_or_init(|| t.render(l, angle, scale));
                let Some(rend) = rend.as_ref() else {
                    continue;
                };
                if rend.width > plane.width || rend.height > plane.height {
                    continue;
                }
                let (nx, ny) = (
                    (plane.width - rend.width + 1) as i64,
                    (plane.height - rend.height + 1) as i64,
                );
                let (ox, oy) = (rend.centre[0] as i64, rend.centre[1] as i64);
                let (cx, cy) = (p.x.round() as i64 - ox, p.y.round() as i64 - oy);
                // A window one narrow kernel block across: wider than ±reach costs
                // nothing, as the kernel scores NARROW positions at once (a full
                // BLOCK cost four times as much for the ±2 columns wanted).
                let half = (NARROW as i64 / 2).max(reach);
                let x0 = (cx - half).clamp(0, (nx - 2 * half).max(0));
                let x1 = (x0 + 2 * half).min(nx);
                let (y0, y1) = ((cy - reach).max(0), (cy + reach + 1).min(ny));
                if x0 >= x1 || y0 >= y1 {
                    continue;
                }
                let w = (x1 - x0) as usize;
                ncc_map_into(
                    rend,
                    plane,
                    sums,
                    x0 as usize..x1 as usize,
                    y0 as usize..y1 as usize,
                    &mut map,
                );
                for (i, &v) in map.iter().enumerate() {
                    if best.is_none_or(|b| f64::from(v) > b.score) {
                        best = Some(Cand {
                            x: (x0 as usize + i % w) as f64 + rend.centre[0].floor(),
                            y: (y0 as usize + i / w) as f64 + rend.centre[1].floor(),
                            angle,
                            scale,
                            score: f64::from(v),
                        });
                    }
                }
            }
        }
        best
    };
    let out: Vec<Cand> = peaks.par_iter().filter_map(best_near).collect();
    (out, angle_step, scale_step)
}

/// Best position within ±`reach` pixels of the candidate for one rendering.
fn best_position(
    r: &Rendered,
    scene: &Plane,
    sums: &Sums,
    cx: i64,
    cy: i64,
    reach: i64,
) -> Option<(i64, i64, f64)> {
    let mut best: Option<(i64, i64, f64)> = None;
    for dy in -reach..=reach {
        for dx in -reach..=reach {
            if let Some(s) = score_at(r, scene, sums, cx + dx, cy + dy) {
                if best.is_none_or(|b| s > b.2) {
                    best = Some((cx + dx, cy + dy, s));
                }
            }
        }
    }
    best
}

/// A template's renderings at the poses its refinement tried last, so that a pose is
/// rendered once: every pass tries its centre pose again, a repeated pass most of its
/// neighbours, and [`polish`] the poses of the last pass. Renderings are most of the
/// refinement's time (a full-resolution one is 10,000–20,000 bilinear samples).
struct Renders<'t> {
    template: &'t Template,
    /// (level, angle bits, scale bits, rendering), oldest first.
    kept: VecDeque<(usize, u64, u64, Option<Rendered>)>,
}

impl<'t> Renders<'t> {
    /// Enough for a candidate's passes at one step (five poses each, most shared by a
    /// repeated pass) and the poses [`polish`] takes from the last: a megabyte or so
    /// at full resolution.
    const KEEP: usize = 16;

    fn new(template: &'t Template) -> Renders<'t> {
        Renders {
            template,
            kept: VecDeque::with_capacity(Self::KEEP),
        }
    }

    /// The template at level l, angle (degrees) and scale; None as [`render`] gives it.
    fn get(&mut self, l: usize, angle: f64, scale: f64) -> Option<&Rendered> {
        let key = (l, angle.to_bits(), scale.to_bits());
        let at = match self.kept.iter().position(|e| (e.0, e.1, e.2) == key) {
            Some(i) => i,
            None => {
                if self.kept.len() == Self::KEEP {
                    self.kept.pop_front();
                }
                let r = self.template.render(l, angle, scale);
                self.kept.push_back((key.0, key.1, key.2, r));
                self.kept.len() - 1
            }
        };
        self.kept[at].3.as_ref()
    }
}

/// A candidate being refined and the renderings made for it: each candidate keeps its
/// own, so that the candidates of one part refine in parallel (candidates rarely share
/// a pose, and results do not depend on the order they are refined in).
struct Track<'t> {
    c: Cand,
    renders: Renders<'t>,
}

impl<'t> Track<'t> {
    fn new(template: &'t Template, c: Cand) -> Track<'t> {
        Track {
            c,
            renders: Renders::new(template),
        }
    }
}

/// One refinement pass at level l: position ±reach for the current angle and scale, then
/// the angle ±da and the scale ×e^(±ds), each kept when it scores better.
fn refine(
    renders: &mut Renders,
    scene: &Scene,
    l: usize,
    c: Cand,
    da: f64,
    ds: f64,
    reach: i64,
) -> Cand {
    let (plane, sums) = (&scene.levels[l], &scene.sums[l]);
    let mut best: Option<Cand> = None;
    let (cx, cy) = (c.x.round() as i64, c.y.round() as i64);
    let mut try_pose = |best: &mut Option<Cand>, angle: f64, scale: f64| {
        let Some(r) = renders.get(l, angle, scale) else {
            return;
        };
        if let Some((x, y, v)) = best_position(r, plane, sums, cx, cy, reach) {
            if best.is_none_or(|b| v > b.score) {
                *best = Some(Cand {
                    x: x as f64,
                    y: y as f64,
                    angle,
                    scale,
                    score: v,
                });
            }
        }
    };
    try_pose(&mut best, c.angle, c.scale);
    if da > 0.0 {
        try_pose(&mut best, c.angle - da, c.scale);
        try_pose(&mut best, c.angle + da, c.scale);
    }
    if ds > 0.0 {
        let angle = best.map_or(c.angle, |b| b.angle);
        try_pose(&mut best, angle, c.scale * (-ds).exp());
        try_pose(&mut best, angle, c.scale * ds.exp());
    }
    best.unwrap_or(c)
}

/// Sub-pixel position, sub-step angle and scale at full resolution by parabolas.
fn polish(renders: &mut Renders, scene: &Scene, c: Cand, da: f64, ds: f64) -> Found {
    let (plane, sums) = (&scene.levels[0], &scene.sums[0]);
    let (mut cx, mut cy) = (c.x as i64, c.y as i64);
    let mut angle = c.angle;
    let mut scale = c.scale;
    let mut at = |a: f64, sc: f64| {
        renders
            .get(0, a, sc)
            .and_then(|r| score_at(r, plane, sums, cx, cy))
    };
    if let (Some(a), Some(b)) = (at(c.angle - da, c.scale), at(c.angle + da, c.scale)) {
        angle += da * parabola_peak(a, c.score, b);
    }
    if ds > 0.0 {
        if let (Some(a), Some(b)) = (
            at(c.angle, c.scale * (-ds).exp()),
            at(c.angle, c.scale * ds.exp()),
        ) {
            scale *= (ds * parabola_peak(a, c.score, b)).exp();
        }
    }
    // The position last, at the polished pose: a part's texture is not centred on
    // its centre, so a change of scale moves where the scores peak.
    let (mut x, mut y, mut ncc) = (c.x, c.y, c.score);
    if let Some(r) = renders.get(0, angle, scale) {
        let grid = |cx: i64, cy: i64| -> Option<[[f64; 3]; 3]> {
            let mut g = [[0.0; 3]; 3];
            for (j, row) in g.iter_mut().enumerate() {
                for (i, v) in row.iter_mut().enumerate() {
                    *v = score_at(r, plane, sums, cx + i as i64 - 1, cy + j as i64 - 1)?;
                }
            }
            Some(g)
        };
        // Climb to the best pixel at this pose (a step or two at most).
        let mut g = grid(cx, cy);
        for _ in 0..3 {
            let Some(cur) = g else { break };
            let (mut bi, mut bj) = (1, 1);
            for j in 0..3 {
                for i in 0..3 {
                    if cur[j][i] > cur[bj][bi] {
                        (bi, bj) = (i, j);
                    }
                }
            }
            if (bi, bj) == (1, 1) {
                break;
            }
            let moved = grid(cx + bi as i64 - 1, cy + bj as i64 - 1);
            if moved.is_none() {
                break;
            }
            (cx, cy, g) = (cx + bi as i64 - 1, cy + bj as i64 - 1, moved);
        }
        if let Some(g) = g {
            let (mut dx, mut dy) = quadratic_peak(&g);
            (x, y, ncc) = (cx as f64 + dx, cy as f64 + dy, g[1][1].max(c.score));
            // A vertex at the edge of the centre pixel (the fit's clamp) lies nearer
            // the neighbour: fit again around it, and keep that vertex if it falls
            // inside. Hard seed 24's part8 stopped at a clamped −0.5, 0.52 px off.
            let step = |d: f64| if d.abs() >= 0.5 { d.signum() as i64 } else { 0 };
            let (sx, sy) = (step(dx), step(dy));
            if (sx, sy) != (0, 0) {
                if let Some(h) = grid(cx + sx, cy + sy) {
                    (dx, dy) = quadratic_peak(&h);
                    if dx.abs() < 0.5 && dy.abs() < 0.5 {
                        let (nx, ny) = ((cx + sx) as f64 + dx, (cy + sy) as f64 + dy);
                        (x, y, ncc) = (nx, ny, ncc.max(h[1][1]));
                    }
                }
            }
        }
    }
    Found {
        x,
        y,
        angle_deg: angle.rem_euclid(360.0),
        scale,
        ncc,
    }
}

/// The NCC at full resolution with the template's centre at sub-pixel scene position
/// (x, y): rendered so that the template point landing on the pixel nearest (x, y)
/// is the one that puts the centre at (x, y).
fn score_subpixel(
    t: &Template,
    scene: &Scene,
    x: f64,
    y: f64,
    angle: f64,
    scale: f64,
) -> Option<f64> {
    let (ix, iy) = (x.round(), y.round());
    let (dx, dy) = (ix - x, iy - y);
    let a = angle.to_radians();
    let (c, s) = (a.cos(), a.sin());
    // The inverse of the rendering's map p′ = c′ + scale · [[c, s], [−s, c]] (p − c).
    let tc = t.centre(0);
    let at = [
        tc[0] + (c * dx - s * dy) / scale,
        tc[1] + (s * dx + c * dy) / scale,
    ];
    let (p, m) = &t.levels[0];
    let r = render(p, m.as_ref(), at, a, scale)?;
    score_at(&r, &scene.levels[0], &scene.sums[0], ix as i64, iy as i64)
}

/// Renderings a sub-pixel refinement may make ([`refine_subpixel`]; a round in
/// progress finishes, so up to seven more). Refining each search's best candidate on
/// seeds 1–60, 24 gave a mean position error of 0.10 px, 32 of 0.09, 48 of 0.08, and
/// the same worst part (0.45 px) with each; as `locate` applies it, to the matches it
/// keeps, 32 gives 0.089 px and a worst of 0.40 px.
const SUBPIXEL_RENDERINGS: usize = 32;

/// A match refined without the pixel grid: a pattern search over position, angle and
/// log-scale, each pose scored by a rendering placed at its sub-pixel position
/// ([`score_subpixel`]), each step tried both ways and all of them halved when none
/// helps, down to 1/32 px, 1/32° and 0.02 %. The parabolas of [`polish`] fit scores at
/// whole pixels, and position and scale are coupled (a part's texture is not centred
/// on its centre): moving the scale moved the peak towards a pixel, and the parabola
/// through the scale's samples lands low where the score falls off faster above the
/// true scale than below it (at 1.002 × the truth a part lost 0.010, at 0.998 × 0.0003).
/// On seeds 1–60 this took the mean position error from 0.11 to 0.09 px, the worst
/// from 0.61 to 0.45 px, and the mean scale error from −0.7 % to −0.35 %. The score is
/// the NCC at the refined pose; it starts from the match's pose, so it never ends
/// below the score there.
pub fn refine_subpixel(scene: &Scene, t: &Template, f: &Found) -> Found {
    let eval = |p: &[f64; 4]| score_subpixel(t, scene, p[0], p[1], p[2], p[3].exp());
    let mut p = [f.x, f.y, f.angle_deg, f.scale.ln()];
    let Some(mut best) = eval(&p) else {
        return *f;
    };
    let mut step = [0.25, 0.25, 0.5, 0.004];
    let finest = [1.0 / 32.0, 1.0 / 32.0, 1.0 / 32.0, 2e-4];
    let mut renderings = 1;
    while renderings < SUBPIXEL_RENDERINGS && (0..4).any(|k| step[k] > finest[k]) {
        let mut moved = false;
        for k in (0..4).filter(|&k| step[k] > finest[k]) {
            for sign in [-1.0, 1.0] {
                let mut q = p;
                q[k] += sign * step[k];
                renderings += 1;
                if let Some(v) = eval(&q).filter(|&v| v > best) {
                    (best, p) = (v, q);
                    moved = true;
                    break;
                }
            }
        }
        if !moved {
            step.iter_mut().for_each(|s| *s /= 2.0);
        }
    }
    Found {
        x: p[0],
        y: p[1],
        angle_deg: p[2].rem_euclid(360.0),
        scale: p[3].exp(),
        ncc: best,
    }
}

/// The offset of the peak of the quadratic through a 3 × 3 grid of scores (rows by y),
/// each coordinate in [−0.5, 0.5]; separate parabolas where the fit has no maximum.
fn quadratic_peak(g: &[[f64; 3]; 3]) -> (f64, f64) {
    let gx = 0.5 * (g[1][2] - g[1][0]);
    let gy = 0.5 * (g[2][1] - g[0][1]);
    let hxx = g[1][2] - 2.0 * g[1][1] + g[1][0];
    let hyy = g[2][1] - 2.0 * g[1][1] + g[0][1];
    let hxy = 0.25 * (g[2][2] - g[0][2] - g[2][0] + g[0][0]);
    let det = hxx * hyy - hxy * hxy;
    if hxx < 0.0 && det > 0.0 {
        let dx = (-gx * hyy + gy * hxy) / det;
        let dy = (-gy * hxx + gx * hxy) / det;
        return (dx.clamp(-0.5, 0.5), dy.clamp(-0.5, 0.5));
    }
    (
        parabola_peak(g[1][0], g[1][1], g[1][2]),
        parabola_peak(g[0][1], g[1][1], g[2][1]),
    )
}

/// A template's coarse sweep over the scene: its peaks, strongest first (three times
/// as many as a search takes, so that one that excludes places still has enough), the
/// angle and scale steps, and where the coarse plane sits in the pyramid.
pub struct Coarse {
    level: usize,
    zoom: f64,
    peaks: Vec<Cand>,
    angle_step: f64,
    scale_step: f64,
}

/// The coarse sweep: the expensive half of a search, kept so that the template can be
/// searched again elsewhere ([`search_from`]).
pub fn coarse_sweep(levels: &[Plane], t: &Template, cfg: &Config) -> Coarse {
    let cp = CoarsePlane::new(t, cfg, levels);
    let keep = 3 * cfg.max_matches.max(1) * COARSE_PEAKS;
    let (peaks, angle_step, scale_step) = coarse(t, cfg, &cp, keep);
    Coarse {
        level: cp.level,
        zoom: cp.zoom,
        peaks,
        angle_step,
        scale_step,
    }
}

/// Finds up to `cfg.max_matches` matches of the template, best first, then up to
/// `cfg.spare` further candidates.
pub fn search(scene: &Scene, t: &Template, cfg: &Config) -> Vec<Found> {
    search_from(scene, t, cfg, &coarse_sweep(&scene.levels, t, cfg), &[])
}

/// [`search`] from a coarse sweep, skipping its peaks inside the `exclude` circles
/// (full-resolution x, y, radius): places taken by other parts.
pub fn search_from(
    scene: &Scene,
    t: &Template,
    cfg: &Config,
    sweep: &Coarse,
    exclude: &[[f64; 3]],
) -> Vec<Found> {
    let wanted = cfg.max_matches.max(1);
    let to_full = sweep.zoom * (1u64 << sweep.level) as f64;
    let free = |c: &&Cand| {
        let (x, y) = (c.x * to_full, c.y * to_full);
        exclude.iter().all(|e| (x - e[0]).hypot(y - e[1]) >= e[2])
    };
    let peaks: Vec<Cand> = sweep
        .peaks
        .iter()
        .filter(free)
        .take(wanted * COARSE_PEAKS)
        .copied()
        .collect();
    let (mut da, mut ds) = (sweep.angle_step, sweep.scale_step);
    // The coarse plane ranks the scene; unless it is a pyramid level itself, its peaks
    // are searched again at the level it was shrunk from.
    let mut l = sweep.level;
    let mut cands = if sweep.zoom > 1.0 {
        let moved: Vec<Cand> = peaks
            .iter()
            .map(|c| Cand {
                x: c.x * sweep.zoom,
                y: c.y * sweep.zoom,
                ..*c
            })
            .collect();
        let (found, a, s) = rescan(t, cfg, scene, l, &moved, (da, ds), 2);
        (da, ds) = (a, s);
        found
    } else {
        peaks
    };
    cands.sort_by(|a, b| b.score.total_cmp(&a.score));
    cands.truncate(wanted * cfg.candidates_per_match.max(1));
    // Each candidate turned half round too: at coarse sizes a part's texture can look
    // alike both ways, and the coarse plane picked the wrong one (seen on a 90 × 70
    // part, off by 180° and scoring 730 instead of 970).
    let flipped: Vec<Track> = cands
        .par_iter()
        .map(|c| {
            let mut tr = Track::new(
                t,
                Cand {
                    angle: c.angle + 180.0,
                    ..*c
                },
            );
            tr.c = refine(&mut tr.renders, scene, l, tr.c, da, ds, 2);
            tr
        })
        .collect();
    let mut tracks: Vec<Track> = cands.iter().map(|c| Track::new(t, *c)).collect();
    tracks.extend(flipped);
    prune(&mut tracks, cfg.max_matches);
    while l > 0 {
        l -= 1;
        da /= 2.0;
        ds /= 2.0;
        tracks.par_iter_mut().for_each(|tr| {
            let moved = Cand {
                x: tr.c.x * 2.0,
                y: tr.c.y * 2.0,
                ..tr.c
            };
            tr.c = refine(&mut tr.renders, scene, l, moved, da, ds, 2);
        });
        prune(&mut tracks, cfg.max_matches);
    }
    // Full resolution: halve the steps until they are under 1° and 1 % (on the 16
    // scenes, stopping at 0.5° and 0.5 % gained nothing); the parabolas of `polish`
    // take it from there.
    for _ in 0..8 {
        if da < 1.0 && ds < 0.01 {
            break;
        }
        da /= 2.0;
        ds /= 2.0;
        let lead = tracks.iter().map(|tr| tr.c.score).fold(f64::MIN, f64::max);
        tracks.par_iter_mut().for_each(|tr| {
            // A pass that moves the angle or the scale is repeated at the same step (a
            // few times at most, and only for candidates near the lead): halving after
            // every pass let a pose that arrived 2° off from the coarser levels stop
            // 1.4° off.
            let repeats = if tr.c.score >= lead - 0.1 { 4 } else { 1 };
            for _ in 0..repeats {
                let next = refine(&mut tr.renders, scene, 0, tr.c, da, ds, 1);
                let moved = next.angle != tr.c.angle || next.scale != tr.c.scale;
                tr.c = next;
                if !moved {
                    break;
                }
            }
        });
    }
    let mut found: Vec<Found> = tracks
        .par_iter_mut()
        .map(|tr| polish(&mut tr.renders, scene, tr.c, da, ds))
        .collect();
    found.sort_by(|a, b| b.ncc.total_cmp(&a.ncc));
    // Two candidates that converged on one part: keep the better.
    let r = 0.5 * t.radius(0);
    let mut out: Vec<Found> = Vec::new();
    for f in found {
        if out.iter().all(|o| (o.x - f.x).hypot(o.y - f.y) > r) {
            out.push(f);
        }
    }
    out.truncate(cfg.max_matches.max(1) + cfg.spare);
    out
}

/// Keeps the candidates that can still become one of the wanted matches: the best few
/// times `wanted`, and none far below the best.
fn prune(tracks: &mut Vec<Track>, wanted: usize) {
    tracks.sort_by(|a, b| b.c.score.total_cmp(&a.c.score));
    let best = tracks.first().map_or(0.0, |tr| tr.c.score);
    tracks.retain(|tr| tr.c.score >= best - 0.35);
    tracks.truncate((3 * wanted.max(1)).max(4));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parabola_vertices() {
        assert_eq!(parabola_peak(0.5, 1.0, 0.5), 0.0);
        assert!((parabola_peak(0.0, 1.0, 0.5) - (0.5 * -0.5 / -1.5)).abs() < 1e-12);
        assert_eq!(parabola_peak(1.0, 0.0, 1.0), 0.0, "a valley has no peak");
    }

    #[test]
    fn a_tilted_quadratic_gives_its_peak_back() {
        // f = 1 − (x − 0.3)² − (y + 0.2)² − 0.8 (x − 0.3)(y + 0.2): a coupled peak that
        // separate parabolas along x and y would miss.
        let f = |x: f64, y: f64| {
            let (u, v) = (x - 0.3, y + 0.2);
            1.0 - u * u - v * v - 0.8 * u * v
        };
        let g: [[f64; 3]; 3] =
            std::array::from_fn(|j| std::array::from_fn(|i| f(i as f64 - 1.0, j as f64 - 1.0)));
        let (dx, dy) = quadratic_peak(&g);
        assert!(
            (dx - 0.3).abs() < 1e-12 && (dy + 0.2).abs() < 1e-12,
            "{dx} {dy}"
        );
        let (sx, sy) = (
            parabola_peak(g[1][0], g[1][1], g[1][2]),
            parabola_peak(g[0][1], g[1][1], g[2][1]),
        );
        assert!(
            (sx - 0.3).abs() > 0.05,
            "the separate fit is off: {sx} {sy}"
        );
    }

    #[test]
    fn erosion_drops_the_rim() {
        let mut m = Plane::new(5, 4);
        for y in 0..4 {
            for x in 0..5 {
                m.data[y * 5 + x] = 1.0;
            }
        }
        m.data[0] = 0.0;
        let e = erode(&m);
        let on: Vec<(usize, usize)> = (0..4)
            .flat_map(|y| (0..5).map(move |x| (x, y)))
            .filter(|&(x, y)| e.at(x, y) > 0.5)
            .collect();
        // The image border counts as inside; only (0, 0)'s neighbours are lost.
        assert!(!on.contains(&(0, 0)) && !on.contains(&(1, 1)) && !on.contains(&(1, 0)));
        assert!(on.contains(&(2, 0)) && on.contains(&(4, 3)) && on.contains(&(0, 2)));
    }
}

#[cfg(test)]
mod brute {
    use super::*;
    use crate::vision::ncc::{ncc_map, render, Sums};
    use crate::vision::scene::{generate, SceneSpec};
    use crate::vision::value::value_plane;
    use image::DynamicImage;

    /// Every position and every 2° at full resolution, one scale: the best NCC.
    fn brute_force(scene: &Plane, tpl: &Plane, mask: Option<&Plane>) -> (f64, f64, f64, f64) {
        let sums = Sums::new(scene);
        let c = [
            (tpl.width as f64 - 1.0) / 2.0,
            (tpl.height as f64 - 1.0) / 2.0,
        ];
        let mut best = (f64::MIN, 0.0, 0.0, 0.0);
        for k in 0..180 {
            let a = 2.0 * k as f64;
            let Some(r) = render(tpl, mask, c, a.to_radians(), 1.0) else {
                continue;
            };
            let (nx, ny) = (scene.width - r.width + 1, scene.height - r.height + 1);
            let map = ncc_map(&r, scene, &sums, 0..nx, 0..ny);
            for (i, &v) in map.iter().enumerate() {
                if f64::from(v) > best.0 {
                    best = (
                        f64::from(v),
                        (i % nx) as f64 + r.centre[0],
                        (i / nx) as f64 + r.centre[1],
                        a,
                    );
                }
            }
        }
        best
    }

    #[test]
    fn the_subpixel_refinement_finds_the_truth_from_off_the_grid() {
        // Three parts of a 400 × 300 scene, each match started 0.25 px, 0.25 px, 0.3°
        // and 0.5 % off its known pose (the polished matches of seeds 1–60 were 0.11 px
        // off on average): the refinement must come back near the truth.
        let g = generate(&SceneSpec {
            width: 400,
            height: 300,
            parts: 3,
            absent: 0,
            seed: 5,
            ..SceneSpec::default()
        });
        let scene = value_plane(&DynamicImage::ImageRgba8(g.scene)).0;
        let pyramid = Scene::new(&scene, 1);
        for ((_, img), truth) in g.templates.iter().zip(&g.truth) {
            let (tv, tm) = value_plane(&DynamicImage::ImageRgba8(img.clone()));
            let t = Template::new(&tv, tm.as_ref(), 1);
            // At a whole pixel the sub-pixel score is the plain one.
            let (ix, iy) = (truth.x.round(), truth.y.round());
            let r = t
                .render(0, truth.angle_deg, truth.scale)
                .expect("a rendering");
            let plain = score_at(
                &r,
                &pyramid.levels[0],
                &pyramid.sums[0],
                ix as i64,
                iy as i64,
            );
            let sub = score_subpixel(&t, &pyramid, ix, iy, truth.angle_deg, truth.scale);
            assert!((plain.unwrap() - sub.unwrap()).abs() < 1e-9);
            let off = Found {
                x: truth.x + 0.25,
                y: truth.y - 0.25,
                angle_deg: truth.angle_deg + 0.3,
                scale: truth.scale * 1.005,
                ncc: 0.0,
            };
            let start =
                score_subpixel(&t, &pyramid, off.x, off.y, off.angle_deg, off.scale).unwrap();
            let f = refine_subpixel(&pyramid, &t, &off);
            let dp = (f.x - truth.x).hypot(f.y - truth.y);
            let da = ((f.angle_deg - truth.angle_deg + 540.0).rem_euclid(360.0) - 180.0).abs();
            let dscale = (f.scale / truth.scale - 1.0).abs();
            let at_truth =
                score_subpixel(&t, &pyramid, truth.x, truth.y, truth.angle_deg, truth.scale)
                    .unwrap();
            assert!(
                dp < 0.15 && da < 0.2 && dscale < 0.003,
                "{}: {dp} px, {da}°, {dscale}",
                truth.name
            );
            // Within noise of the score at the truth, and better than where it started.
            assert!((f.ncc - at_truth).abs() < 1e-3, "{} vs {at_truth}", f.ncc);
            assert!(f.ncc > start, "{} vs {start}", f.ncc);
        }
    }

    #[test]
    fn coarse_to_fine_agrees_with_brute_force_on_a_small_image() {
        let g = generate(&SceneSpec {
            width: 128,
            height: 96,
            parts: 1,
            sizes: [40, 40],
            scales: [1.0, 1.0],
            absent: 0,
            seed: 8,
            ..SceneSpec::default()
        });
        let scene = value_plane(&DynamicImage::ImageRgba8(g.scene)).0;
        let (tv, tm) = value_plane(&DynamicImage::ImageRgba8(g.templates[0].1.clone()));
        let (score, bx, by, ba) = brute_force(&scene, &tv, tm.as_ref());
        let cfg = Config {
            scales: [1.0, 1.0],
            ..Config::default()
        };
        let pyramid = Scene::new(&scene, cfg.levels);
        let t = Template::new(&tv, tm.as_ref(), cfg.levels);
        let cp = CoarsePlane::new(&t, &cfg, &pyramid.levels);
        assert_eq!(cp.level, 1, "a real coarse-to-fine run");
        assert!(
            (cp.zoom - 40.0 / 14.0 / 2.0).abs() < 1e-9,
            "shrunk to 14 px, then searched again at level 1"
        );
        let f = search(&pyramid, &t, &cfg)[0];
        let da = ((f.angle_deg - ba + 540.0).rem_euclid(360.0) - 180.0).abs();
        assert!(
            (f.x - bx).abs() <= 1.0 && (f.y - by).abs() <= 1.0,
            "({}, {}) vs ({bx}, {by})",
            f.x,
            f.y
        );
        assert!(da <= 2.0, "{} vs {ba}", f.angle_deg);
        // Off the brute force's 2° grid the search can only do better.
        assert!(f.ncc >= score - 1e-3, "{} vs {score}", f.ncc);
        let truth = &g.truth[0];
        assert!((f.x - truth.x).hypot(f.y - truth.y) < 0.5);
    }
}
