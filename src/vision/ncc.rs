//! Zero-mean normalized cross-correlation, as OpenCV's TM_CCOEFF_NORMED, over a mask:
//!
//! NCC(x, y) = Σ_m T′(p) S(x + p) / √(Σ_m T′(p)² · Σ_m (S(x + p) − S̄)²),
//!
//! sums over the template's mask m, T′ = T − T̄ (means over the mask), S̄ the scene's
//! mean under the mask at (x, y). Σ_m T′ = 0 makes the numerator need S itself, not
//! S − S̄. The mask of a rendered (rotated, scaled) template is a set of row runs, so
//! the scene sums under it come from per-row prefix sums in O(rows) per position, and
//! the numerator is one multiply-add per mask pixel, vectorized across positions.
//! Score = 1000 × NCC.

use multiversion::multiversion;
use rayon::prelude::*;

use super::value::Plane;

/// Bilinear sample at (x, y), which must lie in [0, w − 1] × [0, h − 1].
#[inline(always)]
pub(crate) fn bilinear(p: &Plane, x: f64, y: f64) -> f32 {
    Bilinear::new(p, x, y).sample(p)
}

/// A template rendered at one angle and scale, ready to correlate.
#[derive(Debug, Clone)]
pub struct Rendered {
    pub width: usize,
    pub height: usize,
    /// T′ on the mask, 0 off it, row-major.
    pub t: Vec<f32>,
    /// Mask runs: (row, first column, one past the last).
    pub runs: Vec<(usize, usize, usize)>,
    /// Mask pixels.
    pub n: f64,
    /// √(Σ T′²).
    pub norm: f64,
    /// Where the template's centre falls in this rendering (pixel coordinates).
    pub centre: [f64; 2],
}

/// Renders the template `src` (with an optional 0/1 `mask`) so that its point `centre`
/// lands at the rendering's `centre`, turned by `angle` (radians, counter-clockwise as
/// seen in the image, y down) and scaled by `scale`: a template point p goes to
/// c′ + scale · [[cos a, sin a], [−sin a, cos a]] · (p − c). Bilinear sampling; a pixel
/// is on the mask when its source lies on the template (and on its mask).
/// None when fewer than 9 pixels remain or the template is flat there.
pub fn render(
    src: &Plane,
    mask: Option<&Plane>,
    centre: [f64; 2],
    angle: f64,
    scale: f64,
) -> Option<Rendered> {
    let (c, s) = (angle.cos(), angle.sin());
    let (w, h) = (src.width as f64, src.height as f64);
    // Forward map of the template's outer corners (pixel edges at −0.5 and w − 0.5).
    let fwd = |p: [f64; 2]| {
        let (dx, dy) = (p[0] - centre[0], p[1] - centre[1]);
        [scale * (c * dx + s * dy), scale * (-s * dx + c * dy)]
    };
    let corners = [
        [-0.5, -0.5],
        [w - 0.5, -0.5],
        [w - 0.5, h - 0.5],
        [-0.5, h - 0.5],
    ]
    .map(fwd);
    let min_x = corners.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
    let max_x = corners
        .iter()
        .map(|p| p[0])
        .fold(f64::NEG_INFINITY, f64::max);
    let min_y = corners.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
    let max_y = corners
        .iter()
        .map(|p| p[1])
        .fold(f64::NEG_INFINITY, f64::max);
    // Pixel centres inside the box by at least half a pixel; 1e-9 keeps exact
    // half-integers (no rotation) from losing a column to rounding.
    let (ox, oy) = ((-min_x - 0.5 - 1e-9).ceil(), (-min_y - 0.5 - 1e-9).ceil());
    let width = (ox + max_x - 0.5 + 1e-9).floor() as usize + 1;
    let height = (oy + max_y - 0.5 + 1e-9).floor() as usize + 1;
    // The values go straight into the rendering's buffer and become deviations from
    // the mean below; the mask is kept as its row runs.
    let mut vals = vec![0.0f32; width * height];
    let mut on = vec![false; width];
    let mut runs = Vec::new();
    let (mut n, mut total) = (0usize, 0.0f64);
    let inv = 1.0 / scale;
    // The columns of row qy whose source can lie on the template: px and py are linear
    // in qx, so solve for the interval, widened by a pixel (the test below decides).
    let span = |base: f64, slope: f64, hi: f64| interval(base, slope, -0.5, hi);
    for qy in 0..height {
        let dy = (qy as f64 - oy) * inv;
        let (ax, bx) = span(centre[0] - c * ox * inv - s * dy, c * inv, w - 0.5);
        let (ay, by) = span(centre[1] - s * ox * inv + c * dy, s * inv, h - 0.5);
        let (lo, hi) = (ax.max(ay) - 1.0, bx.min(by) + 1.0);
        if lo > hi {
            continue;
        }
        let first = (lo.max(0.0).ceil() as usize).min(width);
        let last = (hi.min((width - 1) as f64).floor().max(-1.0) + 1.0) as usize;
        let (first, last) = (first, last.max(first));
        // px and py are affine in qx. Where both lie inside [0, w − 1) × [0, h − 1),
        // every pixel is on the template and its four neighbours exist: no clamps
        // and no range tests there (the fine stage of the bench scene takes a tenth
        // less). The ends of the row take the general path.
        let (px0, pxs) = (centre[0] - c * ox * inv - s * dy, c * inv);
        let (py0, pys) = (centre[1] - s * ox * inv + c * dy, s * inv);
        // A margin keeps rounding in px0 + pxs · qx from stepping outside.
        let (ix, jx) = interval(px0, pxs, 1e-9, w - 1.0 - 1e-9);
        let (iy, jy) = interval(py0, pys, 1e-9, h - 1.0 - 1e-9);
        let a = ix.max(iy).max(first as f64).ceil().min(last as f64) as usize;
        let b = (jx.min(jy).floor() + 1.0).clamp(a as f64, last as f64) as usize;
        let row_runs = runs.len();
        let row = &mut vals[qy * width..(qy + 1) * width];
        let general = |qx: usize, out: &mut f32| {
            let dx = (qx as f64 - ox) * inv;
            let px = centre[0] + c * dx - s * dy;
            let py = centre[1] + s * dx + c * dy;
            px >= -0.5 && py >= -0.5 && px <= w - 0.5 && py <= h - 0.5 && {
                let (px, py) = (px.clamp(0.0, w - 1.0), py.clamp(0.0, h - 1.0));
                let at = Bilinear::new(src, px, py);
                let on = mask.is_none_or(|m| at.sample(m) >= 0.5);
                if on {
                    *out = at.sample(src);
                }
                on
            }
        };
        let flags = &mut on;
        for qx in (first..a).chain(b..last) {
            flags[qx] = general(qx, &mut row[qx]);
        }
        sample_inside_row(
            src,
            mask,
            (px0, pxs),
            (py0, pys),
            a,
            &mut row[a..b],
            &mut flags[a..b],
        );
        let mut run_start = None;
        for (qx, &f) in flags.iter().enumerate().take(last).skip(first) {
            match (f, run_start) {
                (true, None) => run_start = Some(qx),
                (false, Some(a)) => {
                    runs.push((qy, a, qx));
                    run_start = None;
                }
                _ => {}
            }
        }
        if let Some(a) = run_start {
            runs.push((qy, a, last));
        }
        for &(_, a, b) in &runs[row_runs..] {
            n += b - a;
            total += row[a..b].iter().map(|&v| f64::from(v)).sum::<f64>();
        }
    }
    centred(width, height, vals, runs, n, total, [ox, oy])
}

/// The real interval of q where lo ≤ base + slope · q ≤ hi (empty as (1, 0)).
fn interval(base: f64, slope: f64, lo: f64, hi: f64) -> (f64, f64) {
    if slope.abs() < 1e-12 {
        return if (lo..=hi).contains(&base) {
            (f64::NEG_INFINITY, f64::INFINITY)
        } else {
            (1.0, 0.0)
        };
    }
    let (a, b) = ((lo - base) / slope, (hi - base) / slope);
    (a.min(b), a.max(b))
}

/// The bilinear samples at (x, y) = (x0 + xs · q, y0 + ys · q) for q = first, first + 1,
/// …, each strictly inside [0, w − 1) × [0, h − 1) of the template: the value into
/// `out` (0 off the mask) and whether it is on the mask into `on`. The arithmetic is
/// [`Bilinear`]'s, step for step; the AVX2 kernel does eight samples at a time with
/// gathers (the refinement's renderings were a fifth of the search) and gives the
/// same bits.
fn sample_inside_row(
    src: &Plane,
    mask: Option<&Plane>,
    xs: (f64, f64),
    ys: (f64, f64),
    first: usize,
    out: &mut [f32],
    on: &mut [bool],
) {
    assert!(mask.is_none_or(|m| m.data.len() == src.data.len()) && out.len() == on.len());
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    if avx2::available() {
        // SAFETY: AVX2 and FMA are present (checked).
        done = unsafe { avx2::sample_inside_row(src, mask, xs, ys, first, out, on) };
    }
    for i in done..out.len() {
        let q = (first + i) as f64;
        let (x, y) = (xs.0 + xs.1 * q, ys.0 + ys.1 * q);
        on[i] = sample_inside(src, mask, x, y, &mut out[i]);
        if !on[i] {
            out[i] = 0.0;
        }
    }
}

/// The bilinear sample at (x, y) strictly inside [0, w − 1) × [0, h − 1) of the
/// template, written to `out` when it is on the mask; whether it is.
#[inline(always)]
fn sample_inside(src: &Plane, mask: Option<&Plane>, x: f64, y: f64, out: &mut f32) -> bool {
    let (x0, y0) = (x as usize, y as usize);
    let (fx, fy) = ((x - x0 as f64) as f32, (y - y0 as f64) as f32);
    let at = y0 * src.width + x0;
    let w = src.width;
    let sample = |d: &[f32]| {
        let (top, bottom) = (&d[at..at + 2], &d[at + w..at + w + 2]);
        let t = top[0] * (1.0 - fx) + top[1] * fx;
        let b = bottom[0] * (1.0 - fx) + bottom[1] * fx;
        t * (1.0 - fy) + b * fy
    };
    let on = mask.is_none_or(|m| sample(&m.data) >= 0.5);
    if on {
        *out = sample(&src.data);
    }
    on
}

/// Where a bilinear sample at (x, y) reads and how it weighs the four pixels; (x, y)
/// must lie in [0, w − 1] × [0, h − 1]. Shared by planes of one size (a template and
/// its mask).
struct Bilinear {
    at: [usize; 4],
    fx: f32,
    fy: f32,
}

impl Bilinear {
    #[inline(always)]
    fn new(p: &Plane, x: f64, y: f64) -> Bilinear {
        debug_assert!(x >= 0.0 && y >= 0.0);
        // Truncation is the floor here (x, y ≥ 0), without a call to libm's floor.
        let (x0, y0) = (x as usize, y as usize);
        let (x1, y1) = ((x0 + 1).min(p.width - 1), (y0 + 1).min(p.height - 1));
        let (fx, fy) = ((x - x0 as f64) as f32, (y - y0 as f64) as f32);
        let w = p.width;
        Bilinear {
            at: [y0 * w + x0, y0 * w + x1, y1 * w + x0, y1 * w + x1],
            fx,
            fy,
        }
    }

    #[inline(always)]
    fn sample(&self, p: &Plane) -> f32 {
        let d = &p.data;
        let (fx, fy) = (self.fx, self.fy);
        let top = d[self.at[0]] * (1.0 - fx) + d[self.at[1]] * fx;
        let bottom = d[self.at[2]] * (1.0 - fx) + d[self.at[3]] * fx;
        top * (1.0 - fy) + bottom * fy
    }
}

/// The rendering from its values (zero off the mask), the mask's row runs, its pixel
/// count and the values' sum: T′ = T − T̄ on the mask and its norm. None when fewer
/// than 9 pixels are on the mask or the values are flat there.
fn centred(
    width: usize,
    height: usize,
    mut t: Vec<f32>,
    runs: Vec<(usize, usize, usize)>,
    n: usize,
    total: f64,
    centre: [f64; 2],
) -> Option<Rendered> {
    if n < 9 {
        return None;
    }
    let mean = total / n as f64;
    let mut norm2 = 0.0;
    for &(y, a, b) in &runs {
        for v in &mut t[y * width + a..y * width + b] {
            let d = f64::from(*v) - mean;
            *v = d as f32;
            norm2 += d * d;
        }
    }
    if norm2 < 1e-9 {
        return None;
    }
    Some(Rendered {
        width,
        height,
        t,
        runs,
        n: n as f64,
        norm: norm2.sqrt(),
        centre,
    })
}

/// A plane as it is (no rotation, no resampling, every pixel on the mask), ready to
/// correlate: inspection compares images pixel for pixel.
pub fn as_template(p: &Plane) -> Option<Rendered> {
    let centre = [(p.width as f64 - 1.0) / 2.0, (p.height as f64 - 1.0) / 2.0];
    let runs = (0..p.height).map(|y| (y, 0, p.width)).collect();
    let total = p.data.iter().map(|&v| f64::from(v)).sum();
    centred(
        p.width,
        p.height,
        p.data.clone(),
        runs,
        p.data.len(),
        total,
        centre,
    )
}

/// Per-row prefix sums of a scene and of its square (f64: the variance is a difference).
#[derive(Debug, Clone)]
pub struct Sums {
    stride: usize,
    s1: Vec<f64>,
    s2: Vec<f64>,
}

impl Sums {
    pub fn new(p: &Plane) -> Sums {
        let stride = p.width + 1;
        let mut s1 = vec![0.0; stride * p.height];
        let mut s2 = vec![0.0; stride * p.height];
        // Rows in parallel: at full resolution this is 20 MB that every search waits for.
        s1.par_chunks_mut(stride)
            .zip(s2.par_chunks_mut(stride))
            .enumerate()
            .for_each(|(y, (r1, r2))| {
                let (mut a, mut b) = (0.0, 0.0);
                for (x, &v) in p.row(y).iter().enumerate() {
                    let v = f64::from(v);
                    a += v;
                    b += v * v;
                    r1[x + 1] = a;
                    r2[x + 1] = b;
                }
            });
        Sums { stride, s1, s2 }
    }
}

/// Per-row prefix sums of a plane less its mean, and of that squared, in f32: the
/// coarse sweep's sums, whose loads were the larger half of its time in f64. The
/// variance under a mask is the same for the shifted values, and the numerator needs
/// no shift (Σ T′ = 0). Shifted, a prefix stays within the row's width times the
/// largest departure from the mean, so on a 324-pixel row the sums under a mask are
/// good to about 1e-4 of a textured window's Σ (S − S̄)², and the NCC to a few
/// 1e-5; the sweep only ranks, and every pose it keeps is scored again in f64.
#[derive(Debug, Clone)]
pub struct RankSums {
    stride: usize,
    s1: Vec<f32>,
    s2: Vec<f32>,
}

impl RankSums {
    pub fn new(p: &Plane) -> RankSums {
        let stride = p.width + 1;
        let mean = p.data.iter().map(|&v| f64::from(v)).sum::<f64>() / p.data.len().max(1) as f64;
        let mut s1 = vec![0.0; stride * p.height];
        let mut s2 = vec![0.0; stride * p.height];
        for (y, (r1, r2)) in s1.chunks_mut(stride).zip(s2.chunks_mut(stride)).enumerate() {
            // Summed in f64, stored rounded: the rounding does not accumulate.
            let (mut a, mut b) = (0.0f64, 0.0f64);
            for (x, &v) in p.row(y).iter().enumerate() {
                let v = f64::from(v) - mean;
                a += v;
                b += v * v;
                r1[x + 1] = a as f32;
                r2[x + 1] = b as f32;
            }
        }
        RankSums { stride, s1, s2 }
    }
}

/// Positions whose f32 mask sums one pass over the runs accumulates together.
const RANK_BLOCK: usize = 32;

/// As [`masked_sums_block`] for [`RankSums`]: the sums of the shifted S and S² under
/// the mask for the RANK_BLOCK positions (x .. x + RANK_BLOCK, y).
fn rank_sums_block(
    t: &Rendered,
    sums: &RankSums,
    x: usize,
    y: usize,
) -> ([f32; RANK_BLOCK], [f32; RANK_BLOCK]) {
    let (mut s1, mut s2) = ([0.0; RANK_BLOCK], [0.0; RANK_BLOCK]);
    for &(r, x0, x1) in &t.runs {
        let base = (y + r) * sums.stride + x;
        let (a0, a1) = (
            &sums.s1[base + x0..][..RANK_BLOCK],
            &sums.s1[base + x1..][..RANK_BLOCK],
        );
        let (b0, b1) = (
            &sums.s2[base + x0..][..RANK_BLOCK],
            &sums.s2[base + x1..][..RANK_BLOCK],
        );
        for i in 0..RANK_BLOCK {
            s1[i] += a1[i] - a0[i];
            s2[i] += b1[i] - b0[i];
        }
    }
    (s1, s2)
}

/// The same sums one position at a time.
fn rank_sums(t: &Rendered, sums: &RankSums, x: usize, y: usize) -> (f32, f32) {
    let (mut a, mut b) = (0.0, 0.0);
    for &(r, x0, x1) in &t.runs {
        let base = (y + r) * sums.stride + x;
        a += sums.s1[base + x1] - sums.s1[base + x0];
        b += sums.s2[base + x1] - sums.s2[base + x0];
    }
    (a, b)
}

/// Calls a kernel with the fastest instruction set this CPU has: the AVX-512
/// module's, else the AVX2 module's, else the portable one (all give the same
/// bits; a proptest checks it). Used as the whole body of a `*_fast` function.
macro_rules! fastest {
    ($kernel:ident $(::<$($g:ident),*>)? ($($arg:expr),*)) => {{
        #[cfg(target_arch = "x86_64")]
        {
            if avx512::available() {
                // SAFETY: AVX-512F is present (checked).
                return unsafe { avx512::$kernel$(::<$($g),*>)?($($arg),*) };
            }
            if avx2::available() {
                // SAFETY: AVX2 is present (checked).
                return unsafe { avx2::$kernel$(::<$($g),*>)?($($arg),*) };
            }
        }
        $kernel$(::<$($g),*>)?($($arg),*)
    }};
}

/// [`rank_sums_block`] with the fastest kernel this CPU has.
#[inline(always)]
fn rank_sums_block_fast(
    t: &Rendered,
    sums: &RankSums,
    x: usize,
    y: usize,
) -> ([f32; RANK_BLOCK], [f32; RANK_BLOCK]) {
    fastest!(rank_sums_block(t, sums, x, y))
}

/// The coarse sweep's map: the NCC with [`RankSums`] at every top-left corner (x, y),
/// x < `nx`, y < `ny`, from the numerators (rows of `stride` values, as
/// [`super::spectral::Spectrum::correlate`] gives them), handed to `each` a block at a
/// time (x, y, scores of x, x + 1, …) while it is in registers. Blocks cover each row;
/// the last one may overlap the one before (its positions are handed over twice).
#[multiversion(targets("x86_64+avx2"))]
pub fn rank_rows(
    t: &Rendered,
    (nums, stride): (&[f32], usize),
    sums: &RankSums,
    nx: usize,
    ny: usize,
    each: &mut dyn FnMut(usize, usize, &[f32]),
) {
    let (n_pixels, norm) = (t.n as f32, t.norm as f32);
    let inv_n = 1.0 / n_pixels;
    let mut out = [0.0f32; RANK_BLOCK];
    for y in 0..ny {
        let num = &nums[y * stride..][..nx];
        if nx < RANK_BLOCK {
            for (x, o) in out.iter_mut().enumerate().take(nx) {
                let (a, b) = rank_sums(t, sums, x, y);
                *o = rank_finish(num[x], a, b, n_pixels, inv_n, norm);
            }
            each(0, y, &out[..nx]);
            continue;
        }
        blocks::<RANK_BLOCK>(nx, |at| {
            let (a, b) = rank_sums_block_fast(t, sums, at, y);
            for (i, o) in out.iter_mut().enumerate() {
                *o = rank_finish(num[at + i], a[i], b[i], n_pixels, inv_n, norm);
            }
            each(at, y, &out);
        });
    }
}

/// The NCC from the numerator and the scene sums under the mask.
#[inline(always)]
fn finish(t: &Rendered, num: f64, sum1: f64, sum2: f64) -> f64 {
    let var = sum2 - sum1 * sum1 / t.n;
    let ncc = (num / (t.norm * var.max(0.0).sqrt())).clamp(-1.0, 1.0);
    if var <= 1e-10 * t.n {
        0.0
    } else {
        ncc
    }
}

/// [`finish`] in f32 for the ranking map: twice the lanes for its square roots and
/// divisions. Its sums are f32 already ([`RankSums`]), and at f32's resolution a
/// window is flat (NCC 0) when its pixels' deviation is under 1/1000, a quarter of
/// an 8-bit grey level. `inv_n` is 1/n: a multiplication where a second division
/// cost a fifth of the sweep's finishing.
#[inline(always)]
fn rank_finish(num: f32, sum1: f32, sum2: f32, n: f32, inv_n: f32, norm: f32) -> f32 {
    let var = sum2 - sum1 * sum1 * inv_n;
    let ncc = (num / (norm * var.max(0.0).sqrt())).clamp(-1.0, 1.0);
    if var <= 1e-6 * n {
        0.0
    } else {
        ncc
    }
}

/// The scene's sums of S and S² under the mask with its top-left corner at (x, y).
fn masked_sums(t: &Rendered, sums: &Sums, x: usize, y: usize) -> (f64, f64) {
    let (mut a, mut b) = (0.0, 0.0);
    for &(r, x0, x1) in &t.runs {
        let base = (y + r) * sums.stride + x;
        a += sums.s1[base + x1] - sums.s1[base + x0];
        b += sums.s2[base + x1] - sums.s2[base + x0];
    }
    (a, b)
}

/// Σ T′ S with the rendering's top-left corner at scene pixel (x, y).
fn numerator_at(t: &Rendered, scene: &Plane, x: usize, y: usize) -> f64 {
    t.runs
        .iter()
        .map(|&(r, x0, x1)| {
            let srow = &scene.row(y + r)[x + x0..x + x1];
            let trow = &t.t[r * t.width + x0..r * t.width + x1];
            f64::from(dot(srow, trow))
        })
        .sum()
}

/// Σ a·b in eight interleaved partial sums, which vectorize (a single running sum
/// must add in order, one product at a time): the refinement scores a few positions
/// per rendering, each through here.
#[inline(always)]
fn dot(a: &[f32], b: &[f32]) -> f32 {
    let mut acc = [0.0f32; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f32 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (u, v) in ca.zip(cb) {
        for i in 0..8 {
            acc[i] += u[i] * v[i];
        }
    }
    acc.iter().sum::<f32>() + tail
}

/// NCC with the rendering's top-left corner at scene pixel (x, y); the rendering must fit.
pub fn ncc_at(t: &Rendered, scene: &Plane, sums: &Sums, x: usize, y: usize) -> f64 {
    let (a, b) = masked_sums(t, sums, x, y);
    finish(t, numerator_at(t, scene, x, y), a, b)
}

/// Positions whose numerators one pass over the template accumulates together: 64 f32
/// accumulators stay in registers (8 AVX2 or 4 AVX-512 ones), so each template pixel
/// costs one load of 64 scene pixels and 64 multiply-adds, and nothing is stored until
/// the template row ends. With 32 the adds wait on each other (each register's chain
/// is as long as the template), and AVX-512 gained nothing over AVX2.
pub const BLOCK: usize = 64;

/// Σ T′ S for the N positions whose top-left corners are (x .. x + N, y + dy), for each
/// of R rows dy: f32 fused multiply-adds (one rounding each, `mul_add`) within a
/// template row, summed into f64 row by row, since a large region (inspection) would
/// otherwise lose digits. Each lane adds its products in template order, so the SIMD
/// kernels give the same bits, and so does any R for a row. Fused, the kernel takes
/// 10 % less than a multiply and an add; without FMA hardware `mul_add` is a slow
/// library call, but every x86-64 CPU with AVX2 has it (and that kernel is the one
/// used). R > 1 is for narrow windows (see [`NARROW`]): one register per row is one
/// chain of dependent adds, and R rows at once keep R chains going.
fn numerators_block<const N: usize, const R: usize>(
    t: &Rendered,
    scene: &Plane,
    x: usize,
    y: usize,
) -> [[f64; N]; R] {
    let mut total = [[0.0f64; N]; R];
    let mut acc = [[0.0f32; N]; R];
    let mut last_row = usize::MAX;
    for &(r, x0, x1) in &t.runs {
        if r != last_row {
            for (tot, a) in total.iter_mut().flatten().zip(acc.iter_mut().flatten()) {
                *tot += f64::from(*a);
                *a = 0.0;
            }
            last_row = r;
        }
        let trow = &t.t[r * t.width..(r + 1) * t.width];
        for (dy, acc) in acc.iter_mut().enumerate() {
            let srow = &scene.row(y + dy + r)[x..];
            for c in x0..x1 {
                let coef = trow[c];
                for (a, s) in acc.iter_mut().zip(&srow[c..c + N]) {
                    *a = coef.mul_add(*s, *a);
                }
            }
        }
    }
    for (tot, a) in total.iter_mut().flatten().zip(acc.iter().flatten()) {
        *tot += f64::from(*a);
    }
    total
}

/// One SIMD kernel of the mask sums ([`masked_sums_block`], [`rank_sums_block`]) for
/// one instruction set: `$width` lanes of `$vec` per register, each lane adding its
/// runs in order, so every kernel gives the portable bits.
#[cfg(target_arch = "x86_64")]
macro_rules! mask_sums_kernel {
    ($(#[$doc:meta])* $name:ident, $feature:literal, $sums:ty, $elem:ty, $block:ident,
     $vec:ty, $width:literal, $zero:ident, $load:ident, $sub:ident, $add:ident,
     $store:ident) => {
        $(#[$doc])*
        #[target_feature(enable = $feature)]
        pub fn $name(
            t: &Rendered,
            sums: &$sums,
            x: usize,
            y: usize,
        ) -> ([$elem; $block], [$elem; $block]) {
            const LANES: usize = $block / $width;
            let mut a: [$vec; LANES] = [$zero(); LANES];
            let mut b: [$vec; LANES] = [$zero(); LANES];
            for &(r, x0, x1) in &t.runs {
                let base = (y + r) * sums.stride + x;
                let a0 = &sums.s1[base + x0..][..$block];
                let a1 = &sums.s1[base + x1..][..$block];
                let b0 = &sums.s2[base + x0..][..$block];
                let b1 = &sums.s2[base + x1..][..$block];
                for i in 0..LANES {
                    // SAFETY: each slice holds $block = $width · LANES values (checked above).
                    unsafe {
                        let (u, v) = (a1[$width * i..].as_ptr(), a0[$width * i..].as_ptr());
                        let d1 = $sub($load(u), $load(v));
                        a[i] = $add(a[i], d1);
                        let (u, v) = (b1[$width * i..].as_ptr(), b0[$width * i..].as_ptr());
                        let d2 = $sub($load(u), $load(v));
                        b[i] = $add(b[i], d2);
                    }
                }
            }
            let (mut s1, mut s2) = ([0.0; $block], [0.0; $block]);
            for i in 0..LANES {
                // SAFETY: the arrays hold $block = $width · LANES values.
                unsafe {
                    $store(s1[$width * i..].as_mut_ptr(), a[i]);
                    $store(s2[$width * i..].as_mut_ptr(), b[i]);
                }
            }
            (s1, s2)
        }
    };
}

/// The numerator kernel ([`numerators_block`]) for one instruction set: `$width` f32
/// lanes of `$vec` per register, fused multiply-adds, each lane adding its products
/// in template order, so every kernel gives the portable bits.
#[cfg(target_arch = "x86_64")]
macro_rules! numerators_kernel {
    ($feature:literal, $vec:ty, $width:literal, $zero:ident, $store:ident, $load:ident,
     $splat:ident, $fmadd:ident) => {
        /// As [`super::numerators_block`], bit for bit.
        #[target_feature(enable = $feature)]
        pub fn numerators_block<const N: usize, const R: usize>(
            t: &Rendered,
            scene: &Plane,
            x: usize,
            y: usize,
        ) -> [[f64; N]; R] {
            // Registers for the widest block; a narrower one uses the first N / $width.
            let lanes_used = N / $width;
            debug_assert!(N.is_multiple_of($width) && N <= BLOCK);
            let mut total = [[0.0f64; N]; R];
            let mut acc: [[$vec; BLOCK / $width]; R] = [[$zero(); BLOCK / $width]; R];
            let flush = |total: &mut [[f64; N]; R], acc: &mut [[$vec; BLOCK / $width]; R]| {
                for (total, acc) in total.iter_mut().zip(acc.iter_mut()) {
                    let mut lanes = [0.0f32; N];
                    for (i, a) in acc.iter_mut().enumerate().take(lanes_used) {
                        // SAFETY: `lanes[$width * i..]` holds at least $width floats.
                        unsafe { $store(lanes[$width * i..].as_mut_ptr(), *a) };
                        *a = $zero();
                    }
                    for (tot, l) in total.iter_mut().zip(&lanes) {
                        *tot += f64::from(*l);
                    }
                }
            };
            let mut last_row = usize::MAX;
            for &(r, x0, x1) in &t.runs {
                if r != last_row {
                    flush(&mut total, &mut acc);
                    last_row = r;
                }
                let srows: [&[f32]; R] = std::array::from_fn(|dy| &scene.row(y + dy + r)[x..]);
                let trow = &t.t[r * t.width..(r + 1) * t.width];
                for c in x0..x1 {
                    let coef = $splat(trow[c]);
                    for (acc, srow) in acc.iter_mut().zip(&srows) {
                        let s = &srow[c..c + N];
                        for (i, a) in acc.iter_mut().enumerate().take(lanes_used) {
                            // SAFETY: `s` holds N ≥ $width · (i + 1) floats (checked by
                            // the slice).
                            let v = unsafe { $load(s[$width * i..].as_ptr()) };
                            *a = $fmadd(coef, v, *a);
                        }
                    }
                }
            }
            flush(&mut total, &mut acc);
            total
        }
    };
}

/// The numerator kernel in 256-bit registers: LLVM's cost model for generic x86-64
/// keeps the portable loop in 128-bit ones (unaligned 32-byte loads count as slow),
/// which halves its speed on every CPU made since 2013.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{Plane, RankSums, Rendered, Sums, BLOCK, RANK_BLOCK, SUMS_BLOCK};
    use std::arch::x86_64::*;

    mask_sums_kernel!(
        /// As [`super::rank_sums_block`], bit for bit.
        rank_sums_block, "avx2", RankSums, f32, RANK_BLOCK, __m256, 8,
        _mm256_setzero_ps, _mm256_loadu_ps, _mm256_sub_ps, _mm256_add_ps, _mm256_storeu_ps
    );

    mask_sums_kernel!(
        /// As [`super::masked_sums_block`], bit for bit: each lane adds its runs in order.
        masked_sums_block, "avx2", Sums, f64, SUMS_BLOCK, __m256d, 4,
        _mm256_setzero_pd, _mm256_loadu_pd, _mm256_sub_pd, _mm256_add_pd, _mm256_storeu_pd
    );

    /// As [`super::sample_inside_row`] for the first multiple of eight samples, bit
    /// for bit (no fused multiply-adds: each product and sum rounds as the portable
    /// code's does); returns how many it did. The gather indices are clamped to the
    /// plane, so a caller's wrong interval gives wrong values, never a wild read.
    #[target_feature(enable = "avx2,fma")]
    pub fn sample_inside_row(
        src: &Plane,
        mask: Option<&Plane>,
        (x0, xs): (f64, f64),
        (y0, ys): (f64, f64),
        first: usize,
        out: &mut [f32],
        on: &mut [bool],
    ) -> usize {
        let w = src.width;
        let n = src.data.len();
        if n < w + 2 || n > i32::MAX as usize || out.len() < 8 {
            return 0;
        }
        let last = (n - w - 2) as i32;
        let (vx0, vxs) = (_mm256_set1_pd(x0), _mm256_set1_pd(xs));
        let (vy0, vys) = (_mm256_set1_pd(y0), _mm256_set1_pd(ys));
        let (vw, vlast) = (_mm256_set1_epi32(w as i32), _mm256_set1_epi32(last));
        let (one, half) = (_mm256_set1_ps(1.0), _mm256_set1_ps(0.5));
        // The bilinear sample of plane `d` at indices `at` (top-left) and weights.
        let sample = |d: &[f32], at: __m256i, fx: __m256, fy: __m256| {
            let p = d.as_ptr();
            // SAFETY: 0 ≤ at ≤ n − w − 2 (clamped below), so at + w + 1 < n.
            let (t0, t1, b0, b1) = unsafe {
                (
                    _mm256_i32gather_ps::<4>(p, at),
                    _mm256_i32gather_ps::<4>(p.add(1), at),
                    _mm256_i32gather_ps::<4>(p.add(w), at),
                    _mm256_i32gather_ps::<4>(p.add(w + 1), at),
                )
            };
            let (gx, gy) = (_mm256_sub_ps(one, fx), _mm256_sub_ps(one, fy));
            let t = _mm256_add_ps(_mm256_mul_ps(t0, gx), _mm256_mul_ps(t1, fx));
            let b = _mm256_add_ps(_mm256_mul_ps(b0, gx), _mm256_mul_ps(b1, fx));
            _mm256_add_ps(_mm256_mul_ps(t, gy), _mm256_mul_ps(b, fy))
        };
        // Four coordinates in f64, their integer parts in i32 and fractions in f32.
        let split = |q: __m256d, v0: __m256d, vs: __m256d| {
            let c = _mm256_add_pd(v0, _mm256_mul_pd(vs, q));
            let i = _mm256_cvttpd_epi32(c);
            (i, _mm256_cvtpd_ps(_mm256_sub_pd(c, _mm256_cvtepi32_pd(i))))
        };
        let count = out.len() / 8 * 8;
        for k in (0..count).step_by(8) {
            let q0 = (first + k) as f64;
            let lo = _mm256_setr_pd(q0, q0 + 1.0, q0 + 2.0, q0 + 3.0);
            let hi = _mm256_setr_pd(q0 + 4.0, q0 + 5.0, q0 + 6.0, q0 + 7.0);
            let ((ix0, fx0), (ix1, fx1)) = (split(lo, vx0, vxs), split(hi, vx0, vxs));
            let ((iy0, fy0), (iy1, fy1)) = (split(lo, vy0, vys), split(hi, vy0, vys));
            let ix = _mm256_set_m128i(ix1, ix0);
            let iy = _mm256_set_m128i(iy1, iy0);
            let (fx, fy) = (_mm256_set_m128(fx1, fx0), _mm256_set_m128(fy1, fy0));
            let at = _mm256_add_epi32(_mm256_mullo_epi32(iy, vw), ix);
            let at = _mm256_max_epi32(_mm256_min_epi32(at, vlast), _mm256_setzero_si256());
            let inside = match mask {
                Some(m) => _mm256_cmp_ps::<_CMP_GE_OQ>(sample(&m.data, at, fx, fy), half),
                None => _mm256_castsi256_ps(_mm256_set1_epi32(-1)),
            };
            let v = _mm256_and_ps(sample(&src.data, at, fx, fy), inside);
            // SAFETY: `out[k..]` holds at least eight floats (k + 8 ≤ count).
            unsafe { _mm256_storeu_ps(out[k..].as_mut_ptr(), v) };
            let bits = _mm256_movemask_ps(inside);
            for (j, f) in on[k..k + 8].iter_mut().enumerate() {
                *f = bits >> j & 1 == 1;
            }
        }
        count
    }

    /// Whether this CPU can run these kernels (detected once, then cached).
    pub fn available() -> bool {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }

    numerators_kernel!(
        "avx2,fma",
        __m256,
        8,
        _mm256_setzero_ps,
        _mm256_storeu_ps,
        _mm256_loadu_ps,
        _mm256_set1_ps,
        _mm256_fmadd_ps
    );
}

/// The two kernels in 512-bit registers, where the CPU has them: half the
/// instructions of [`avx2`] for the same lanes.
#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::{Plane, RankSums, Rendered, Sums, BLOCK, RANK_BLOCK, SUMS_BLOCK};
    use std::arch::x86_64::{
        __m512, __m512d, _mm512_add_pd, _mm512_add_ps, _mm512_fmadd_ps, _mm512_loadu_pd,
        _mm512_loadu_ps, _mm512_set1_ps, _mm512_setzero_pd, _mm512_setzero_ps, _mm512_storeu_pd,
        _mm512_storeu_ps, _mm512_sub_pd, _mm512_sub_ps,
    };

    /// Whether this CPU can run these kernels (detected once, then cached).
    pub fn available() -> bool {
        std::arch::is_x86_feature_detected!("avx512f")
    }

    numerators_kernel!(
        "avx512f",
        __m512,
        16,
        _mm512_setzero_ps,
        _mm512_storeu_ps,
        _mm512_loadu_ps,
        _mm512_set1_ps,
        _mm512_fmadd_ps
    );

    mask_sums_kernel!(
        /// As [`super::rank_sums_block`], bit for bit.
        rank_sums_block, "avx512f", RankSums, f32, RANK_BLOCK, __m512, 16,
        _mm512_setzero_ps, _mm512_loadu_ps, _mm512_sub_ps, _mm512_add_ps, _mm512_storeu_ps
    );

    mask_sums_kernel!(
        /// As [`super::masked_sums_block`], bit for bit.
        masked_sums_block, "avx512f", Sums, f64, SUMS_BLOCK, __m512d, 8,
        _mm512_setzero_pd, _mm512_loadu_pd, _mm512_sub_pd, _mm512_add_pd, _mm512_storeu_pd
    );
}

/// The numerators of N positions (BLOCK or NARROW) in each of R rows with the fastest
/// kernel this CPU has.
#[inline(always)]
fn numerators_block_fast<const N: usize, const R: usize>(
    t: &Rendered,
    scene: &Plane,
    x: usize,
    y: usize,
) -> [[f64; N]; R] {
    fastest!(numerators_block::<N, R>(t, scene, x, y))
}

/// Σ T′ S for the positions (x .. x + num.len(), y), written into `num`.
#[inline(always)]
fn numerators_row(t: &Rendered, scene: &Plane, x: usize, y: usize, num: &mut [f64]) {
    let n = num.len();
    if n >= BLOCK {
        blocks::<BLOCK>(n, |s| {
            let [row] = numerators_block_fast::<BLOCK, 1>(t, scene, x + s, y);
            num[s..s + BLOCK].copy_from_slice(&row);
        });
    } else if n >= NARROW {
        blocks::<NARROW>(n, |s| {
            let [row] = numerators_block_fast::<NARROW, 1>(t, scene, x + s, y);
            num[s..s + NARROW].copy_from_slice(&row);
        });
    } else {
        for (i, v) in num.iter_mut().enumerate() {
            *v = numerator_at(t, scene, x + i, y);
        }
    }
}

/// Rows a window of [`NARROW`] columns scores at once: the ±2 rows of a rescan.
const NARROW_ROWS: usize = 5;

/// Σ T′ S for the positions (x .. x + nx, ys), row-major into `num`: a window
/// [`NARROW`] across takes [`NARROW_ROWS`] rows at a time (a rescan's window was
/// latency-bound a row at a time, a sixth of the search).
fn numerators_window(
    t: &Rendered,
    scene: &Plane,
    x: usize,
    ys: std::ops::Range<usize>,
    nx: usize,
    num: &mut [f64],
) {
    let rows = ys.len();
    let mut y = 0;
    if nx == NARROW {
        while y + NARROW_ROWS <= rows {
            let block = numerators_block_fast::<NARROW, NARROW_ROWS>(t, scene, x, ys.start + y);
            for (dy, values) in block.iter().enumerate() {
                num[(y + dy) * nx..][..nx].copy_from_slice(values);
            }
            y += NARROW_ROWS;
        }
    }
    for (i, row) in num.chunks_exact_mut(nx.max(1)).enumerate().skip(y) {
        numerators_row(t, scene, x, ys.start + i, row);
    }
}

/// Calls `each` with the start of every block of N positions that covers 0..n (n ≥ N):
/// whole blocks, then one more ending at the last position (overlapping the one
/// before: the same values are written twice).
#[inline(always)]
fn blocks<const N: usize>(n: usize, mut each: impl FnMut(usize)) {
    let mut start = 0;
    loop {
        let s = start.min(n - N);
        each(s);
        if s + N == n {
            break;
        }
        start += N;
    }
}

/// The narrower numerator block, one AVX-512 register: windows a few positions
/// across (the rescan of coarse peaks) cost a quarter of a [`BLOCK`].
pub const NARROW: usize = 16;

/// Positions whose mask sums one pass over the runs accumulates together (two sums of
/// 16 f64 fill 8 of the 16 AVX2 registers).
const SUMS_BLOCK: usize = 16;

/// The scene's sums of S and S² under the mask for the SUMS_BLOCK positions whose
/// top-left corners are (x .. x + SUMS_BLOCK, y).
fn masked_sums_block(
    t: &Rendered,
    sums: &Sums,
    x: usize,
    y: usize,
) -> ([f64; SUMS_BLOCK], [f64; SUMS_BLOCK]) {
    let (mut s1, mut s2) = ([0.0; SUMS_BLOCK], [0.0; SUMS_BLOCK]);
    for &(r, x0, x1) in &t.runs {
        let base = (y + r) * sums.stride + x;
        let (a0, a1) = (
            &sums.s1[base + x0..][..SUMS_BLOCK],
            &sums.s1[base + x1..][..SUMS_BLOCK],
        );
        let (b0, b1) = (
            &sums.s2[base + x0..][..SUMS_BLOCK],
            &sums.s2[base + x1..][..SUMS_BLOCK],
        );
        for i in 0..SUMS_BLOCK {
            s1[i] += a1[i] - a0[i];
            s2[i] += b1[i] - b0[i];
        }
    }
    (s1, s2)
}

/// The scene's sums of S and S² under the mask for the positions (x .. x + len, y).
fn masked_sums_row(t: &Rendered, sums: &Sums, x: usize, y: usize, s1: &mut [f64], s2: &mut [f64]) {
    let n = s1.len();
    if n < SUMS_BLOCK {
        for i in 0..n {
            (s1[i], s2[i]) = masked_sums(t, sums, x + i, y);
        }
        return;
    }
    blocks::<SUMS_BLOCK>(n, |s| {
        let (a, b) = masked_sums_block_fast(t, sums, x + s, y);
        s1[s..s + SUMS_BLOCK].copy_from_slice(&a);
        s2[s..s + SUMS_BLOCK].copy_from_slice(&b);
    });
}

/// [`masked_sums_block`] with the fastest kernel this CPU has.
#[inline(always)]
fn masked_sums_block_fast(
    t: &Rendered,
    sums: &Sums,
    x: usize,
    y: usize,
) -> ([f64; SUMS_BLOCK], [f64; SUMS_BLOCK]) {
    fastest!(masked_sums_block(t, sums, x, y))
}

/// NCC at every top-left corner (x, y) with x in `xs`, y in `ys` (the rendering must
/// fit at all of them), row-major by y then x.
pub fn ncc_map(
    t: &Rendered,
    scene: &Plane,
    sums: &Sums,
    xs: std::ops::Range<usize>,
    ys: std::ops::Range<usize>,
) -> Vec<f32> {
    let mut out = Vec::new();
    ncc_map_into(t, scene, sums, xs, ys, &mut out);
    out
}

/// [`ncc_map`] into a buffer the caller keeps: the coarse search maps a hundred
/// renderings per template, and fresh pages for each cost a sixth of the time.
/// Compiled also for AVX2, chosen at run time; the finishing arithmetic has no
/// multiply-adds for the compiler to fuse, so every CPU computes the same bits.
#[multiversion(targets("x86_64+avx2"))]
pub fn ncc_map_into(
    t: &Rendered,
    scene: &Plane,
    sums: &Sums,
    xs: std::ops::Range<usize>,
    ys: std::ops::Range<usize>,
    out: &mut Vec<f32>,
) {
    let nx = xs.len();
    out.clear();
    out.resize(nx * ys.len(), 0.0);
    let mut num = vec![0.0f64; nx * ys.len()];
    numerators_window(t, scene, xs.start, ys.clone(), nx, &mut num);
    let (mut s1, mut s2) = (vec![0.0f64; nx], vec![0.0f64; nx]);
    let num_rows = num.chunks_exact(nx.max(1));
    for ((row, y), num) in out.chunks_exact_mut(nx.max(1)).zip(ys).zip(num_rows) {
        masked_sums_row(t, sums, xs.start, y, &mut s1, &mut s2);
        // A loop of its own, so the square roots and divisions vectorize too.
        for (((o, &n), &a), &b) in row.iter_mut().zip(num).zip(&s1).zip(&s2) {
            *o = finish(t, n, a, b) as f32;
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A deterministic textured plane.
    pub(crate) fn texture(w: usize, h: usize, seed: u32) -> Plane {
        let mut p = Plane::new(w, h);
        let mut s = seed.wrapping_mul(2_654_435_761).wrapping_add(1);
        for v in p.data.iter_mut() {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            *v = (s % 1000) as f32 / 1000.0;
        }
        p
    }

    /// The definition, in f64, over the rendering's mask.
    fn brute(t: &Rendered, scene: &Plane, x: usize, y: usize) -> f64 {
        let mut pix = Vec::new();
        for &(r, x0, x1) in &t.runs {
            for c in x0..x1 {
                pix.push((
                    f64::from(t.t[r * t.width + c]),
                    f64::from(scene.at(x + c, y + r)),
                ));
            }
        }
        let n = pix.len() as f64;
        let sm = pix.iter().map(|p| p.1).sum::<f64>() / n;
        let tm = pix.iter().map(|p| p.0).sum::<f64>() / n;
        let num: f64 = pix.iter().map(|p| (p.0 - tm) * (p.1 - sm)).sum();
        let dt: f64 = pix.iter().map(|p| (p.0 - tm).powi(2)).sum();
        let ds: f64 = pix.iter().map(|p| (p.1 - sm).powi(2)).sum();
        num / (dt * ds).sqrt()
    }

    #[test]
    fn a_template_cut_from_the_scene_scores_1000_there() {
        let scene = texture(40, 30, 7);
        let mut tpl = Plane::new(9, 7);
        for y in 0..7 {
            for x in 0..9 {
                tpl.data[y * 9 + x] = scene.at(12 + x, 8 + y);
            }
        }
        let r = render(&tpl, None, [4.0, 3.0], 0.0, 1.0).unwrap();
        assert_eq!((r.width, r.height, r.centre), (9, 7, [4.0, 3.0]));
        let sums = Sums::new(&scene);
        assert!((ncc_at(&r, &scene, &sums, 12, 8) - 1.0).abs() < 1e-6);
        assert!(ncc_at(&r, &scene, &sums, 13, 8) < 0.5);
    }

    #[test]
    fn a_nearly_unturned_rendering_keeps_its_rows_in_range() {
        // At 0.35° a row's span of source columns starts past the rendering's last
        // column; the rendering sliced its row from there and panicked.
        let tpl = texture(13, 9, 1);
        let r = render(&tpl, None, [6.0, 4.0], 0.006078229719138861, 1.1).unwrap();
        assert!(r
            .runs
            .iter()
            .all(|&(y, a, b)| y < r.height && a < b && b <= r.width));
    }

    #[test]
    fn a_quarter_turn_is_exact() {
        // 90° counter-clockwise as seen (y down): template +x goes to image −y.
        let tpl = texture(5, 3, 3);
        let r = render(&tpl, None, [2.0, 1.0], std::f64::consts::FRAC_PI_2, 1.0).unwrap();
        assert_eq!((r.width, r.height), (3, 5));
        // Template (4, 1) (right of centre) lands above the centre: rendering (1, 0).
        let mean = tpl.data.iter().map(|&v| f64::from(v)).sum::<f64>() / 15.0;
        assert!((f64::from(r.t[1]) - (f64::from(tpl.at(4, 1)) - mean)).abs() < 1e-6);
    }

    #[cfg(target_arch = "x86_64")]
    proptest! {
        #[test]
        fn the_simd_kernels_give_the_portable_bits(seed in 0u32..1000, angle in 0.0f64..std::f64::consts::TAU) {
            let scene = texture(128, 40, seed);
            let tpl = texture(13, 9, seed + 1);
            let r = render(&tpl, None, [6.0, 4.0], angle, 1.1).unwrap();
            let (sums, ranks) = (Sums::new(&scene), RankSums::new(&scene));
            for (x, y) in [(0, 0), (128 - r.width - BLOCK + 1, 40 - r.height - NARROW_ROWS + 1)] {
                let (num, ms) = (numerators_block::<BLOCK, 1>(&r, &scene, x, y), masked_sums_block(&r, &sums, x, y));
                let narrow = numerators_block::<NARROW, NARROW_ROWS>(&r, &scene, x, y);
                // The narrow block is the wide one's first lanes, and each of its rows
                // the row's own block, bit for bit.
                prop_assert_eq!(&narrow[0][..], &num[0][..NARROW]);
                for (dy, row) in narrow.iter().enumerate() {
                    prop_assert_eq!(&numerators_block::<NARROW, 1>(&r, &scene, x, y + dy)[0], row);
                }
                let rx = x.min(128 - r.width - RANK_BLOCK + 1);
                let rs = rank_sums_block(&r, &ranks, rx, y);
                if avx2::available() {
                    // SAFETY: AVX2 is present (checked).
                    prop_assert_eq!(unsafe { avx2::numerators_block::<BLOCK, 1>(&r, &scene, x, y) }, num);
                    prop_assert_eq!(unsafe { avx2::numerators_block::<NARROW, NARROW_ROWS>(&r, &scene, x, y) }, narrow);
                    prop_assert_eq!(unsafe { avx2::masked_sums_block(&r, &sums, x, y) }, ms);
                    prop_assert_eq!(unsafe { avx2::rank_sums_block(&r, &ranks, rx, y) }, rs);
                }
                if avx512::available() {
                    // SAFETY: AVX-512F is present (checked).
                    prop_assert_eq!(unsafe { avx512::numerators_block::<BLOCK, 1>(&r, &scene, x, y) }, num);
                    prop_assert_eq!(unsafe { avx512::numerators_block::<NARROW, NARROW_ROWS>(&r, &scene, x, y) }, narrow);
                    prop_assert_eq!(unsafe { avx512::masked_sums_block(&r, &sums, x, y) }, ms);
                    prop_assert_eq!(unsafe { avx512::rank_sums_block(&r, &ranks, rx, y) }, rs);
                }
            }
        }

        #[test]
        fn the_gathering_sampler_gives_the_portable_bits(
            seed in 0u32..1000,
            angle in 0.0f64..std::f64::consts::TAU,
            scale in 0.6f64..1.5,
            masked in proptest::bool::ANY,
        ) {
            // A row of samples along a rotated, scaled line through a 40 × 30 template
            // (with an elliptic mask or none), kept strictly inside as `render` does.
            let tpl = texture(40, 30, seed);
            let mut mask = Plane::new(40, 30);
            for (i, m) in mask.data.iter_mut().enumerate() {
                let (x, y) = ((i % 40) as f64 - 19.5, (i / 40) as f64 - 14.5);
                *m = f32::from(u8::from(x * x / 400.0 + y * y / 225.0 <= 1.0));
            }
            let mask = masked.then_some(&mask);
            let (c, s) = (angle.cos() / scale, angle.sin() / scale);
            let n = (15.0 / c.abs().max(s.abs()).max(1e-3)).min(37.0) as usize;
            let (xs, ys) = ((19.5 - c * n as f64 / 2.0, c), (14.5 - s * n as f64 / 2.0, s));
            let (mut fast, mut slow) = (vec![0.0f32; n], vec![0.0f32; n]);
            let (mut fast_on, mut slow_on) = (vec![false; n], vec![false; n]);
            sample_inside_row(&tpl, mask, xs, ys, 0, &mut fast, &mut fast_on);
            for i in 0..n {
                let q = i as f64;
                slow_on[i] = sample_inside(&tpl, mask, xs.0 + xs.1 * q, ys.0 + ys.1 * q, &mut slow[i]);
            }
            prop_assert_eq!(fast_on, slow_on);
            prop_assert_eq!(
                fast.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                slow.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
            );
        }
    }

    proptest! {
        #[test]
        fn a_rendering_samples_where_the_pose_says(seed in 0u32..1000, angle in 0.0f64..std::f64::consts::TAU, scale in 0.6f64..1.4) {
            // Every pixel of the rendering against the pose's inverse map, sampled by
            // `bilinear` with the range test and clamps of the definition: the fast
            // interior path must agree with it (a pixel whose mask sample is within
            // rounding of ½ may go either way).
            let tpl = texture(23, 17, seed);
            let mut mask = Plane::new(23, 17);
            for (i, m) in mask.data.iter_mut().enumerate() {
                let (x, y) = ((i % 23) as f64 - 11.0, (i / 23) as f64 - 8.0);
                *m = f32::from(u8::from(x * x / 121.0 + y * y / 64.0 <= 1.0));
            }
            let centre = [11.0, 8.0];
            let r = render(&tpl, Some(&mask), centre, angle, scale).unwrap();
            let (c, s) = (angle.cos(), angle.sin());
            let mut on = vec![false; r.width * r.height];
            for &(y, a, b) in &r.runs {
                on[y * r.width + a..y * r.width + b].fill(true);
            }
            let mut first: Option<(f32, f32)> = None;
            for qy in 0..r.height {
                for qx in 0..r.width {
                    let (dx, dy) = ((qx as f64 - r.centre[0]) / scale, (qy as f64 - r.centre[1]) / scale);
                    let (px, py) = (centre[0] + c * dx - s * dy, centre[1] + s * dx + c * dy);
                    let inside = px >= -0.5 && py >= -0.5 && px <= 22.5 && py <= 16.5;
                    let (px, py) = (px.clamp(0.0, 22.0), py.clamp(0.0, 16.0));
                    let m = if inside { bilinear(&mask, px, py) } else { 0.0 };
                    let i = qy * r.width + qx;
                    if (m - 0.5).abs() > 1e-5 {
                        prop_assert_eq!(on[i], m >= 0.5, "pixel ({}, {})", qx, qy);
                    }
                    if on[i] && (m - 0.5).abs() > 1e-5 {
                        let want = bilinear(&tpl, px, py);
                        // T′ is T less the mean: compare differences from the first pixel.
                        let (t0, w0) = *first.get_or_insert((r.t[i], want));
                        prop_assert!(((r.t[i] - t0) - (want - w0)).abs() < 1e-5);
                    }
                }
            }
        }

        #[test]
        fn map_and_point_agree_with_the_definition(seed in 0u32..1000, angle in 0.0f64..std::f64::consts::TAU, scale in 0.7f64..1.3) {
            let scene = texture(48, 40, seed);
            let tpl = texture(13, 9, seed + 1);
            let r = render(&tpl, None, [6.0, 4.0], angle, scale).unwrap();
            let sums = Sums::new(&scene);
            let (nx, ny) = (48 - r.width + 1, 40 - r.height + 1);
            let map = ncc_map(&r, &scene, &sums, 0..nx, 0..ny);
            for &(x, y) in &[(0, 0), (nx - 1, ny - 1), (nx / 2, ny / 3)] {
                let want = brute(&r, &scene, x, y);
                prop_assert!((f64::from(map[y * nx + x]) - want).abs() < 1e-4, "map {} vs {want}", map[y * nx + x]);
                prop_assert!((ncc_at(&r, &scene, &sums, x, y) - want).abs() < 1e-4);
            }
        }

        #[test]
        fn the_ranking_map_agrees_with_the_definition_under_a_gradient(seed in 0u32..1000, angle in 0.0f64..std::f64::consts::TAU) {
            // A bright, faint, lit-from-one-side scene, 324 pixels wide as a coarse plane
            // is: the f32 prefix sums of the ranking map, and the numerators by FFT, must
            // still give the NCC to 1e-4 at every position, the edges too (unshifted, the
            // prefix sums miss by more than 5e-4 here).
            // A plane narrower than a block of positions takes them one at a time.
            for width in [324, 40] {
            let mut scene = texture(width, 40, seed);
            for (i, v) in scene.data.iter_mut().enumerate() {
                *v = 0.8 + 0.03 * *v + 0.15 * (i % width) as f32 / width as f32;
            }
            let tpl = texture(17, 14, seed + 1);
            let r = render(&tpl, None, [8.0, 6.5], angle, 1.0).unwrap();
            let (nx, ny) = (width - r.width + 1, 40 - r.height + 1);
            let spectrum = super::super::spectral::Spectrum::new(&scene);
            let mut ws = spectrum.workspace();
            let nums = spectrum.correlate(&r, &mut ws);
            let mut map = vec![f32::NAN; nx * ny];
            rank_rows(&r, nums, &RankSums::new(&scene), nx, ny, &mut |x, y, row| {
                map[y * nx + x..][..row.len()].copy_from_slice(row);
            });
            for y in 0..ny {
                for x in 0..nx {
                    let want = brute(&r, &scene, x, y);
                    prop_assert!((f64::from(map[y * nx + x]) - want).abs() < 1e-4, "({x}, {y}): map {} vs {want}", map[y * nx + x]);
                }
            }
            }
        }
    }
}
