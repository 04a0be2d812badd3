//! The Gaussian pyramid: each level blurs the one below with the 5-tap binomial kernel
//! [1 4 6 4 1]/16 in x and y (borders reflected without repeating the edge, OpenCV's
//! BORDER_REFLECT_101) and keeps every second pixel, so level-l pixel i sits on level-0
//! pixel 2^l · i — as OpenCV's pyrDown.

use rayon::prelude::*;

use super::ncc::bilinear;
use super::value::Plane;

fn reflect(i: isize, n: usize) -> usize {
    let n = n as isize;
    if n == 1 {
        return 0;
    }
    let mut i = i;
    while i < 0 || i >= n {
        i = if i < 0 { -i } else { 2 * (n - 1) - i };
    }
    i as usize
}

/// One pyrDown step: ((w + 1) / 2) × ((h + 1) / 2).
pub fn down(p: &Plane) -> Plane {
    let (w, h) = (p.width, p.height);
    let (ow, oh) = (w.div_ceil(2), h.div_ceil(2));
    const K: [f32; 5] = [1.0 / 16.0, 4.0 / 16.0, 6.0 / 16.0, 4.0 / 16.0, 1.0 / 16.0];
    // Horizontal pass at the kept columns, then vertical at the kept rows; rows in
    // parallel (the scene's first step is 1.3 Mpx that every search waits for).
    let mut tmp = Plane::new(ow, h);
    tmp.data
        .par_chunks_mut(ow)
        .zip(p.data.par_chunks(w))
        .for_each(|(out, row)| {
            for (ox, o) in out.iter_mut().enumerate() {
                let c = 2 * ox as isize;
                let mut acc = 0.0;
                for (k, wk) in K.iter().enumerate() {
                    acc += wk * row[reflect(c + k as isize - 2, w)];
                }
                *o = acc;
            }
        });
    let mut out = Plane::new(ow, oh);
    out.data
        .par_chunks_mut(ow)
        .enumerate()
        .for_each(|(oy, out)| {
            let c = 2 * oy as isize;
            let rows: [usize; 5] = std::array::from_fn(|k| reflect(c + k as isize - 2, h));
            for (ox, o) in out.iter_mut().enumerate() {
                let mut acc = 0.0;
                for (k, wk) in K.iter().enumerate() {
                    acc += wk * tmp.data[rows[k] * ow + ox];
                }
                *o = acc;
            }
        });
    out
}

/// One pyrDown step of a template and its mask by normalized convolution: the blurred
/// product v·m over the blurred mask, with nothing outside the image, so neither the
/// pixels off the mask nor the border leak into the part. The new mask keeps only
/// pixels whose whole kernel lay on the old mask (blurred mask ≥ 0.999): at the edge
/// the scene mixes the part with its background, which a template cannot know.
pub fn down_masked(v: &Plane, m: &Plane) -> (Plane, Plane) {
    const K: [f32; 5] = [1.0 / 16.0, 4.0 / 16.0, 6.0 / 16.0, 4.0 / 16.0, 1.0 / 16.0];
    blur_masked(v, m, &K, 2)
}

/// Normalized convolution of v·m by the separable kernel `k` (odd length, centred),
/// kept at every `step`-th pixel; the new mask is where the blurred mask ≥ 0.999.
fn blur_masked(v: &Plane, m: &Plane, k: &[f32], step: usize) -> (Plane, Plane) {
    let (w, h) = (v.width, v.height);
    let (ow, oh) = (w.div_ceil(step), h.div_ceil(step));
    let r = (k.len() / 2) as isize;
    let mut nv = Plane::new(ow, oh);
    let mut nm = Plane::new(ow, oh);
    for oy in 0..oh {
        for ox in 0..ow {
            let (mut acc, mut wsum) = (0.0f32, 0.0f32);
            for (j, kj) in k.iter().enumerate() {
                let y = (step * oy) as isize + j as isize - r;
                if y < 0 || y >= h as isize {
                    continue;
                }
                for (i, ki) in k.iter().enumerate() {
                    let x = (step * ox) as isize + i as isize - r;
                    if x < 0 || x >= w as isize {
                        continue;
                    }
                    let wgt = kj * ki * m.at(x as usize, y as usize);
                    acc += wgt * v.at(x as usize, y as usize);
                    wsum += wgt;
                }
            }
            nv.data[oy * ow + ox] = if wsum > 0.0 { acc / wsum } else { 0.0 };
            nm.data[oy * ow + ox] = if wsum >= 0.999 { 1.0 } else { 0.0 };
        }
    }
    (nv, nm)
}

/// The Gaussian that precedes shrinking by `zoom` ∈ (1, 2]: variance (zoom² − 1)/2
/// pixels², which is 1/2 for a half octave and 3/2 for a whole one, normalized, out
/// to 2.5 σ.
fn shrink_kernel(zoom: f64) -> Vec<f32> {
    let var = 0.5 * (zoom * zoom - 1.0);
    let radius = (2.5 * var.sqrt()).ceil().max(1.0) as isize;
    let w: Vec<f64> = (-radius..=radius)
        .map(|k| (-((k * k) as f64) / (2.0 * var)).exp())
        .collect();
    let total: f64 = w.iter().sum();
    w.iter().map(|v| (v / total) as f32).collect()
}

/// Shrinks a plane by `zoom` ∈ (1, 2]: blurred by `shrink_kernel` (borders as in
/// [`down`]), then sampled every `zoom` pixels, so new pixel i sits on old pixel
/// zoom · i. Between pyramid levels it gives each template a coarse plane of its own
/// size: the coarse search's cost falls with the third power of the size (positions,
/// rows of the mask and angles).
pub fn shrink(p: &Plane, zoom: f64) -> Plane {
    let k = shrink_kernel(zoom);
    let (w, h) = (p.width, p.height);
    let mut tmp = Plane::new(w, h);
    for (out, row) in tmp.data.chunks_exact_mut(w).zip(p.data.chunks_exact(w)) {
        convolve_row(row, &k, out);
    }
    let mut blurred = Plane::new(w, h);
    let r = (k.len() / 2) as isize;
    for (y, out) in blurred.data.chunks_exact_mut(w).enumerate() {
        // Tap by tap over the whole row, which vectorizes; each pixel still adds its
        // taps in order, from zero.
        for (j, &kj) in k.iter().enumerate() {
            let src = &tmp.data[reflect(y as isize + j as isize - r, h) * w..][..w];
            for (o, &v) in out.iter_mut().zip(src) {
                *o += kj * v;
            }
        }
    }
    let ow = ((w - 1) as f64 / zoom).floor() as usize + 1;
    let oh = ((h - 1) as f64 / zoom).floor() as usize + 1;
    let mut out = Plane::new(ow, oh);
    for oy in 0..oh {
        for ox in 0..ow {
            out.data[oy * ow + ox] = bilinear(&blurred, ox as f64 * zoom, oy as f64 * zoom);
        }
    }
    out
}

/// One row convolved with the centred kernel `k`, borders reflected as in [`down`]:
/// each pixel adds its taps in order, from zero; the reflection only near the ends.
fn convolve_row(row: &[f32], k: &[f32], out: &mut [f32]) {
    let (w, r) = (row.len(), k.len() / 2);
    let tap = |x: usize| -> f32 {
        k.iter()
            .enumerate()
            .map(|(j, kj)| kj * row[reflect(x as isize + j as isize - r as isize, w)])
            .sum()
    };
    if w <= 2 * r {
        for (x, o) in out.iter_mut().enumerate() {
            *o = tap(x);
        }
        return;
    }
    for x in (0..r).chain(w - r..w) {
        out[x] = tap(x);
    }
    let inner = &mut out[r..w - r];
    inner.fill(0.0);
    for (j, &kj) in k.iter().enumerate() {
        for (o, &v) in inner.iter_mut().zip(&row[j..]) {
            *o += kj * v;
        }
    }
}

/// A template and its mask blurred for shrinking by `zoom`, by normalized convolution
/// as in [`down_masked`] (the mask keeps the pixels whose whole kernel lay on it), and
/// not resampled: the renderer samples it at the new spacing.
pub fn shrink_blur_masked(v: &Plane, m: &Plane, zoom: f64) -> (Plane, Plane) {
    blur_masked(v, m, &shrink_kernel(zoom), 1)
}

/// Levels 0 (the plane itself) to `levels − 1`.
pub fn pyramid(p: &Plane, levels: usize) -> Vec<Plane> {
    let mut out = vec![p.clone()];
    while out.len() < levels.max(1) {
        let next = down(out.last().expect("at least level 0"));
        out.push(next);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_stays_flat_and_sizes_halve_up() {
        let mut p = Plane::new(7, 5);
        p.data.iter_mut().for_each(|v| *v = 0.25);
        let d = down(&p);
        assert_eq!((d.width, d.height), (4, 3));
        assert!(d.data.iter().all(|v| (v - 0.25).abs() < 1e-7));
    }

    #[test]
    fn an_impulse_spreads_as_the_binomial_kernel() {
        let mut p = Plane::new(9, 9);
        p.data[4 * 9 + 4] = 1.0;
        let d = down(&p);
        // Output (2, 2) sits on input (4, 4): weight (6/16)²; (1, 2) on (2, 4): (1/16)(6/16).
        assert!((d.at(2, 2) - 36.0 / 256.0).abs() < 1e-7);
        assert!((d.at(1, 2) - 6.0 / 256.0).abs() < 1e-7);
        assert_eq!(reflect(-1, 5), 1);
        assert_eq!(reflect(5, 5), 3);
    }
}
