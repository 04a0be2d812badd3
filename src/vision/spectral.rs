//! The coarse sweep's numerators by FFT: Σ T′(q) S(p + q) for one rendering at every
//! position p of a plane costs O(N log N) for the plane's N pixels this way, against
//! O(N · M) directly for the rendering's M mask pixels (OpenCV's matchTemplate takes
//! the same path for large templates). For part1 of `make_scene` seed 1 (63 × 114 px,
//! a coarse plane of 360 × 268, 116 poses) the sweep took 104 ms of one core instead
//! of 227 ms with the direct kernel.
//!
//! The correlation is circular over an FFT frame at least the plane's size; a
//! position whose rendering fits inside the plane reads no wrapped pixel, so the
//! frame needs no margin. The plane is shifted by its mean before the transform (the
//! numerator does not change, since Σ T′ = 0), which keeps f32's rounding small: the
//! ranking map stays within 1e-4 of the definition's NCC at every position, on a
//! bright, faint, unevenly lit plane too (a proptest in `ncc`). The sweep only ranks;
//! every pose it keeps is scored again directly in f64.

use std::sync::Arc;

use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::num_complex::Complex32;
use rustfft::{Fft, FftPlanner};

use super::ncc::Rendered;
use super::value::Plane;

/// A plane's spectrum, ready to correlate renderings with.
pub struct Spectrum {
    /// The plane's size.
    width: usize,
    height: usize,
    /// The FFT frame's size (at least the plane's, with small prime factors).
    frame_w: usize,
    frame_h: usize,
    /// The plane's spectrum over 1/(frame_w · frame_h) (the inverse transforms do not
    /// scale), column-major: `frame_w / 2 + 1` columns of `frame_h`.
    spectrum: Vec<Complex32>,
    rows_forward: Arc<dyn RealToComplex<f32>>,
    rows_inverse: Arc<dyn ComplexToReal<f32>>,
    cols_forward: Arc<dyn Fft<f32>>,
    cols_inverse: Arc<dyn Fft<f32>>,
}

/// One worker's buffers for [`Spectrum::correlate`].
pub struct Workspace {
    spectrum: Vec<Complex32>,
    row: Vec<f32>,
    row_spectrum: Vec<Complex32>,
    scratch: Vec<Complex32>,
    out: Vec<f32>,
}

/// The smallest n′ ≥ n whose prime factors are 2, 3 and 5: mixed-radix FFTs of such
/// lengths are several times faster than of a length with a large prime factor
/// (361 × 271 took four times as long as 360 × 270).
fn smooth(n: usize) -> usize {
    (n.max(2)..)
        .find(|&m| {
            let mut m = m;
            for p in [2, 3, 5] {
                while m % p == 0 {
                    m /= p;
                }
            }
            m == 1
        })
        .expect("smooth numbers are unbounded")
}

impl Spectrum {
    pub fn new(p: &Plane) -> Spectrum {
        let (frame_w, frame_h) = (smooth(p.width).next_multiple_of(2), smooth(p.height));
        let mut real = RealFftPlanner::<f32>::new();
        let mut complex = FftPlanner::<f32>::new();
        let mut s = Spectrum {
            width: p.width,
            height: p.height,
            frame_w,
            frame_h,
            spectrum: Vec::new(),
            rows_forward: real.plan_fft_forward(frame_w),
            rows_inverse: real.plan_fft_inverse(frame_w),
            cols_forward: complex.plan_fft_forward(frame_h),
            cols_inverse: complex.plan_fft_inverse(frame_h),
        };
        let mean = p.data.iter().map(|&v| f64::from(v)).sum::<f64>() / p.data.len().max(1) as f64;
        let mut ws = s.workspace();
        let rows = (0..p.height).map(|y| p.row(y).iter().map(|&v| (f64::from(v) - mean) as f32));
        s.forward(rows, &mut ws);
        let scale = 1.0 / (frame_w * frame_h) as f32;
        ws.spectrum.iter_mut().for_each(|c| *c *= scale);
        s.spectrum = ws.spectrum;
        s
    }

    /// Buffers for one worker.
    pub fn workspace(&self) -> Workspace {
        let cols = self.frame_w / 2 + 1;
        let scratch = [
            self.rows_forward.get_scratch_len(),
            self.rows_inverse.get_scratch_len(),
            self.cols_forward.get_inplace_scratch_len(),
            self.cols_inverse.get_inplace_scratch_len(),
        ]
        .into_iter()
        .max()
        .unwrap_or(0);
        Workspace {
            spectrum: vec![Complex32::default(); cols * self.frame_h],
            row: vec![0.0; self.frame_w],
            row_spectrum: vec![Complex32::default(); cols],
            scratch: vec![Complex32::default(); scratch],
            out: vec![0.0; self.frame_w * self.height],
        }
    }

    /// The 2-D spectrum of the rows given (the rest of the frame zero) into
    /// `ws.spectrum`: each row's real FFT, then every column's.
    fn forward<R: Iterator<Item = f32>>(&self, rows: impl Iterator<Item = R>, ws: &mut Workspace) {
        let (h, cols) = (self.frame_h, self.frame_w / 2 + 1);
        ws.spectrum.fill(Complex32::default());
        for (r, values) in rows.enumerate() {
            ws.row.fill(0.0);
            for (o, v) in ws.row.iter_mut().zip(values) {
                *o = v;
            }
            let scratch = &mut ws.scratch[..self.rows_forward.get_scratch_len()];
            self.rows_forward
                .process_with_scratch(&mut ws.row, &mut ws.row_spectrum, scratch)
                .expect("buffer lengths come from the plan");
            for (c, &v) in ws.row_spectrum.iter().enumerate() {
                ws.spectrum[c * h + r] = v;
            }
        }
        let scratch = &mut ws.scratch[..self.cols_forward.get_inplace_scratch_len()];
        self.cols_forward
            .process_with_scratch(&mut ws.spectrum[..cols * h], scratch);
    }

    /// Σ T′(q) (S(p + q) − mean) for every position p = (x, y) where the rendering
    /// fits in the plane, as rows of `frame width` values (x < plane width − rendering
    /// width + 1 valid in each). Σ T′ = 0, so this is the numerator of the NCC.
    pub fn correlate<'w>(&self, t: &Rendered, ws: &'w mut Workspace) -> (&'w [f32], usize) {
        assert!(t.width <= self.width && t.height <= self.height);
        let (w, h, cols) = (self.frame_w, self.frame_h, self.frame_w / 2 + 1);
        let rows = t.t.chunks_exact(t.width).map(|r| r.iter().copied());
        self.forward(rows, ws);
        // Correlation: the rendering's spectrum conjugated, times the plane's.
        for (a, &b) in ws.spectrum.iter_mut().zip(&self.spectrum) {
            *a = a.conj() * b;
        }
        let scratch = &mut ws.scratch[..self.cols_inverse.get_inplace_scratch_len()];
        self.cols_inverse
            .process_with_scratch(&mut ws.spectrum[..cols * h], scratch);
        let ny = self.height - t.height + 1;
        for (r, out) in ws.out.chunks_exact_mut(w).take(ny).enumerate() {
            for (c, v) in ws.row_spectrum.iter_mut().enumerate() {
                *v = ws.spectrum[c * h + r];
            }
            // A real row's spectrum is real at 0 and at w/2; rounding leaves a trace.
            ws.row_spectrum[0].im = 0.0;
            ws.row_spectrum[cols - 1].im = 0.0;
            let scratch = &mut ws.scratch[..self.rows_inverse.get_scratch_len()];
            self.rows_inverse
                .process_with_scratch(&mut ws.row_spectrum, out, scratch)
                .expect("buffer lengths come from the plan");
        }
        (&ws.out[..ny * w], w)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::ncc::render;

    #[test]
    fn smooth_lengths() {
        assert_eq!(smooth(360), 360);
        assert_eq!(smooth(361), 375);
        assert_eq!(smooth(97), 100);
        assert_eq!(smooth(1), 2);
    }

    /// A textured plane of odd size and a rotated, masked rendering: the FFT's
    /// numerators against the direct sum over the mask, in f64.
    #[test]
    fn correlation_matches_the_direct_sum() {
        let (w, h) = (97, 61);
        let mut p = Plane::new(w, h);
        for y in 0..h {
            for x in 0..w {
                let (fx, fy) = (x as f64, y as f64);
                p.data[y * w + x] =
                    (0.5 + 0.3 * (0.37 * fx + 0.11 * fy).sin() * (0.23 * fy).cos()) as f32;
            }
        }
        let mut src = Plane::new(21, 13);
        for (i, v) in src.data.iter_mut().enumerate() {
            *v = ((i * 37 % 23) as f32) / 23.0;
        }
        let t = render(&src, None, [10.0, 6.0], 0.6, 1.1).expect("a textured rendering");
        let spectrum = Spectrum::new(&p);
        let mut ws = spectrum.workspace();
        let (nums, stride) = spectrum.correlate(&t, &mut ws);
        let (nx, ny) = (w - t.width + 1, h - t.height + 1);
        let mut worst: f64 = 0.0;
        for y in 0..ny {
            for x in 0..nx {
                let mut direct = 0.0;
                for &(r, x0, x1) in &t.runs {
                    for c in x0..x1 {
                        direct += f64::from(t.t[r * t.width + c]) * f64::from(p.at(x + c, y + r));
                    }
                }
                worst = worst.max((f64::from(nums[y * stride + x]) - direct).abs());
            }
        }
        // f32 rounding of the transforms, not a wrong sum or a wrapped pixel (those
        // miss by the size of a term, about a hundredth of the norm here).
        assert!(
            worst < 1e-4 * t.norm,
            "{worst} against a norm of {}",
            t.norm
        );
    }
}
