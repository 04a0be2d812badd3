//! The four-point (or more) camera calibration: the plane homography from pixels to
//! robot-table millimetres, fitted by the normalized direct linear transform
//! (Hartley's normalization, then the least-squares null vector by SVD), with each
//! point's residual and the RMS.
//!
//! points.toml: `[[point]] pixel = [u, v]`, `world = [x_mm, y_mm]`, four or more.
//! A set that does not fix a homography — fewer than four points, a repeated point,
//! three collinear of four, all collinear — is refused with the reason.

use nalgebra::{DMatrix, Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use toml::Spanned;

use crate::spanned::{Floats, SpanError};

pub const SCHEMA: &str = "asmplan/calibrate/v1";

/// One pixel–world pair.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Pair {
    pub pixel: [f64; 2],
    pub world: [f64; 2],
}

#[derive(Debug, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct RawPoint {
    #[schemars(with = "[f64; 2]")]
    pixel: Spanned<Floats<2>>,
    #[schemars(with = "[f64; 2]")]
    world: Spanned<Floats<2>>,
}

#[derive(Debug, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawPoints {
    #[schemars(with = "Vec<RawPoint>")]
    point: Vec<Spanned<RawPoint>>,
}

/// Parses and checks points.toml.
///
/// # Errors
/// Malformed TOML, non-finite numbers, fewer than four points, repeated or collinear
/// points — each naming the point.
pub fn parse_points(text: &str) -> Result<Vec<Pair>, SpanError> {
    let raw: RawPoints = toml::from_str(text).map_err(|e| crate::spanned::toml_error(&e, text))?;
    let mut pairs = Vec::new();
    for (i, p) in raw.point.iter().enumerate() {
        let p = p.get_ref();
        for (what, v) in [("pixel", &p.pixel), ("world", &p.world)] {
            if v.get_ref().0.iter().any(|x| !x.is_finite()) {
                return Err(SpanError::at(
                    Some(v.span()),
                    format!("point {}: {what} must be two finite numbers", i + 1),
                ));
            }
        }
        pairs.push(Pair {
            pixel: p.pixel.get_ref().0,
            world: p.world.get_ref().0,
        });
    }
    check_geometry(&pairs).map_err(|(i, why)| {
        SpanError::at(i.and_then(|i| raw.point.get(i)).map(Spanned::span), why)
    })?;
    Ok(pairs)
}

/// Twice the signed area of a triangle, against the square of its longest side:
/// near 0 means the three points are (nearly) on one line.
fn flatness(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    let cross = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
    let d2 = |p: [f64; 2], q: [f64; 2]| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
    let longest = d2(a, b).max(d2(b, c)).max(d2(a, c));
    if longest == 0.0 {
        0.0
    } else {
        cross.abs() / longest
    }
}

const FLAT: f64 = 1e-6;

/// The largest coordinate a point may have, pixels and millimetres alike: ten
/// kilometres of table, or an image a million pixels wide. Beyond, the DLT's squares
/// lose all precision (and at 1e308 overflow).
pub const MAX_COORDINATE: f64 = 1e7;

/// The most points a calibration takes (the repeated-point test is quadratic).
pub const MAX_POINTS: usize = 10_000;

/// The SVD's iteration cap: a well-posed 2n × 9 system converges in a few dozen.
const MAX_SVD_ITERATIONS: usize = 10_000;

/// The index of a point to blame (0-based) and the reason, when the set is degenerate.
fn check_geometry(pairs: &[Pair]) -> Result<(), (Option<usize>, String)> {
    if pairs.len() > MAX_POINTS {
        return Err((
            None,
            format!(
                "{} points: a calibration takes at most {MAX_POINTS}",
                pairs.len()
            ),
        ));
    }
    for (i, p) in pairs.iter().enumerate() {
        for (side, v) in [("pixel", p.pixel), ("world", p.world)] {
            if !v.iter().all(|x| x.is_finite() && x.abs() <= MAX_COORDINATE) {
                return Err((
                    Some(i),
                    format!(
                        "point {}: {side} = [{:e}, {:e}] is beyond ±{MAX_COORDINATE:e}; give pixels and millimetres",
                        i + 1,
                        v[0],
                        v[1]
                    ),
                ));
            }
        }
    }
    if pairs.len() < 4 {
        return Err((
            None,
            format!(
                "{} point(s): a homography needs four or more [[point]] pairs",
                pairs.len()
            ),
        ));
    }
    for side in ["pixel", "world"] {
        let pt = |p: &Pair| if side == "pixel" { p.pixel } else { p.world };
        for i in 0..pairs.len() {
            for j in 0..i {
                if pt(&pairs[i]) == pt(&pairs[j]) {
                    return Err((
                        Some(i),
                        format!(
                            "point {} repeats the {side} position of point {}",
                            i + 1,
                            j + 1
                        ),
                    ));
                }
            }
        }
        if pairs.len() == 4 {
            for skip in 0..4 {
                let t: Vec<usize> = (0..4).filter(|&k| k != skip).collect();
                if flatness(pt(&pairs[t[0]]), pt(&pairs[t[1]]), pt(&pairs[t[2]])) < FLAT {
                    return Err((
                        Some(t[2]),
                        format!(
                            "points {}, {} and {} are collinear in {side} coordinates: four points fix a homography only if no three are on a line",
                            t[0] + 1,
                            t[1] + 1,
                            t[2] + 1
                        ),
                    ));
                }
            }
        } else {
            // More points: enough that some three span the plane.
            let (a, b) = (pt(&pairs[0]), pt(&pairs[1]));
            if pairs[2..].iter().all(|p| flatness(a, b, pt(p)) < FLAT) {
                return Err((
                    None,
                    format!("all points are collinear in {side} coordinates"),
                ));
            }
        }
    }
    Ok(())
}

/// A fitted calibration: calib.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    pub schema: String,
    /// H with H[2][2] = 1: world ~ H · (u, v, 1).
    pub homography: [[f64; 3]; 3],
    pub points: Vec<Residual>,
    pub rms_mm: f64,
    pub max_mm: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Residual {
    pub pixel: [f64; 2],
    pub world: [f64; 2],
    /// Where the fit puts the pixel (mm), and how far that is from `world`.
    pub fitted: [f64; 2],
    pub residual_mm: f64,
}

/// Hartley's normalization: centroid to the origin, mean distance √2.
fn normalizer(pts: &[[f64; 2]]) -> Matrix3<f64> {
    let n = pts.len() as f64;
    let cx = pts.iter().map(|p| p[0]).sum::<f64>() / n;
    let cy = pts.iter().map(|p| p[1]).sum::<f64>() / n;
    let mean = pts
        .iter()
        .map(|p| (p[0] - cx).hypot(p[1] - cy))
        .sum::<f64>()
        / n;
    let s = std::f64::consts::SQRT_2 / mean;
    Matrix3::new(s, 0.0, -s * cx, 0.0, s, -s * cy, 0.0, 0.0, 1.0)
}

fn apply(h: &Matrix3<f64>, p: [f64; 2]) -> [f64; 2] {
    let v = h * Vector3::new(p[0], p[1], 1.0);
    [v[0] / v[2], v[1] / v[2]]
}

/// Why a set of points gives no calibration, or a calibration file is unfit.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibrationError {
    /// The points are too few, too many, out of range, repeated or collinear;
    /// `point` is the first offending one (from 0) where there is one.
    #[error("{why}")]
    Points { point: Option<usize>, why: String },
    /// The points pass the checks but the least-squares fit has no unique answer.
    #[error("{0}")]
    NoFit(&'static str),
    #[error("homography: every entry must be a finite number")]
    NotFinite,
    #[error("homography: H[2][2] is {0}, but asmplan calibrate writes it as 1")]
    NotNormalized(f64),
    #[error("homography: singular (it maps the image onto a line or a point); run asmplan calibrate again")]
    Singular,
}

/// Fits the homography by the normalized DLT.
///
/// # Errors
/// A degenerate set (see [`parse_points`]), or one whose fit is singular.
pub fn fit(pairs: &[Pair]) -> Result<Calibration, CalibrationError> {
    check_geometry(pairs).map_err(|(point, why)| CalibrationError::Points { point, why })?;
    let px: Vec<[f64; 2]> = pairs.iter().map(|p| p.pixel).collect();
    let wd: Vec<[f64; 2]> = pairs.iter().map(|p| p.world).collect();
    let (tp, tw) = (normalizer(&px), normalizer(&wd));
    let mut a = DMatrix::<f64>::zeros(2 * pairs.len().max(5), 9);
    for (i, (p, w)) in px.iter().zip(&wd).enumerate() {
        let p = tp * Vector3::new(p[0], p[1], 1.0);
        let w = tw * Vector3::new(w[0], w[1], 1.0);
        let (x, y, u, v) = (p[0], p[1], w[0], w[1]);
        let r = 2 * i;
        for (k, val) in [-x, -y, -1.0, 0.0, 0.0, 0.0, u * x, u * y, u]
            .into_iter()
            .enumerate()
        {
            a[(r, k)] = val;
        }
        for (k, val) in [0.0, 0.0, 0.0, -x, -y, -1.0, v * x, v * y, v]
            .into_iter()
            .enumerate()
        {
            a[(r + 1, k)] = val;
        }
    }
    // (Four points give 8 rows; a zero row pads A to 10 × 9 so the SVD has all 9
    // right singular vectors.)
    let svd = nalgebra::linalg::SVD::try_new(a, false, true, f64::EPSILON, MAX_SVD_ITERATIONS)
        .ok_or(CalibrationError::NoFit(
            "the points do not fix a homography (the fit did not converge)",
        ))?;
    let vt = svd
        .v_t
        .ok_or(CalibrationError::NoFit("the SVD did not converge"))?;
    let (k, _) = svd
        .singular_values
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .ok_or(CalibrationError::NoFit("empty SVD"))?;
    let h = vt.row(k);
    let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    let inv = tw
        .try_inverse()
        .ok_or(CalibrationError::NoFit("singular world normalization"))?;
    let mut hm = inv * hn * tp;
    let scale = hm[(2, 2)];
    if scale.abs() < 1e-300 || !hm.iter().all(|x| x.is_finite()) {
        return Err(CalibrationError::NoFit(
            "the points do not fix a homography (the fit is singular)",
        ));
    }
    hm /= scale;
    let points: Vec<Residual> = pairs
        .iter()
        .map(|p| {
            let f = apply(&hm, p.pixel);
            Residual {
                pixel: p.pixel,
                world: p.world,
                fitted: f,
                residual_mm: (f[0] - p.world[0]).hypot(f[1] - p.world[1]),
            }
        })
        .collect();
    let n = points.len() as f64;
    let rms = (points.iter().map(|r| r.residual_mm.powi(2)).sum::<f64>() / n).sqrt();
    let max = points.iter().map(|r| r.residual_mm).fold(0.0, f64::max);
    let mut homography = [[0.0; 3]; 3];
    for (i, row) in homography.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = hm[(i, j)];
        }
    }
    Ok(Calibration {
        schema: SCHEMA.into(),
        homography,
        points,
        rms_mm: rms,
        max_mm: max,
    })
}

impl Calibration {
    /// Checks a calibration read from a file: a finite homography with H[2][2] = 1
    /// that maps the pixel plane one to one (not singular), so that every pixel has one
    /// world position.
    ///
    /// # Errors
    /// Says which condition fails.
    pub fn check(&self) -> Result<(), CalibrationError> {
        let m = self.matrix();
        if !m.iter().all(|x| x.is_finite() && x.abs() <= 1e12) {
            return Err(CalibrationError::NotFinite);
        }
        if (m[(2, 2)] - 1.0).abs() > 1e-9 {
            return Err(CalibrationError::NotNormalized(m[(2, 2)]));
        }
        // The determinant against the size of the linear part: near 0, the homography
        // folds the image onto a line (an all-zero matrix puts every part at one spot).
        let scale = m.fixed_view::<2, 2>(0, 0).norm().max(1e-300);
        if m.determinant().abs() <= 1e-9 * scale * scale {
            return Err(CalibrationError::Singular);
        }
        Ok(())
    }

    fn matrix(&self) -> Matrix3<f64> {
        let h = &self.homography;
        Matrix3::new(
            h[0][0], h[0][1], h[0][2], h[1][0], h[1][1], h[1][2], h[2][0], h[2][1], h[2][2],
        )
    }

    /// The world position (mm) of a pixel.
    pub fn to_world(&self, p: [f64; 2]) -> [f64; 2] {
        apply(&self.matrix(), p)
    }

    /// The world angle (degrees in [0, 360)) of an image direction at pixel `p` whose
    /// angle `a_deg` is counter-clockwise as seen in the image (y down): the image
    /// direction (cos a, −sin a) pushed through the homography's local linear map.
    pub fn world_angle(&self, p: [f64; 2], a_deg: f64) -> f64 {
        let a = a_deg.to_radians();
        let eps = 1e-3;
        let q = [p[0] + eps * a.cos(), p[1] - eps * a.sin()];
        let (w0, w1) = (self.to_world(p), self.to_world(q));
        let ang = (w1[1] - w0[1]).atan2(w1[0] - w0[0]).to_degrees();
        ang.rem_euclid(360.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn truth() -> Matrix3<f64> {
        // A camera looking down at a slant: scale, rotation, shear and perspective.
        Matrix3::new(0.31, -0.05, 112.0, 0.04, -0.29, 420.0, 2.0e-5, -1.5e-5, 1.0)
    }

    fn pairs(pixels: &[[f64; 2]]) -> Vec<Pair> {
        pixels
            .iter()
            .map(|&p| Pair {
                pixel: p,
                world: apply(&truth(), p),
            })
            .collect()
    }

    #[test]
    fn recovers_a_known_homography_from_four_points() {
        let c = fit(&pairs(&[
            [40.0, 30.0],
            [1250.0, 55.0],
            [1210.0, 930.0],
            [70.0, 900.0],
        ]))
        .unwrap();
        let h = truth();
        for i in 0..3 {
            for j in 0..3 {
                let (got, want) = (c.homography[i][j], h[(i, j)]);
                assert!(
                    (got - want).abs() <= 1e-6 * want.abs().max(1e-3),
                    "H[{i}][{j}] {got} vs {want}"
                );
            }
        }
        assert!(c.rms_mm < 1e-6 && c.max_mm < 1e-6);
    }

    #[test]
    fn noisy_points_report_their_residuals() {
        let mut p = pairs(&[
            [40.0, 30.0],
            [1250.0, 55.0],
            [1210.0, 930.0],
            [70.0, 900.0],
            [640.0, 480.0],
            [300.0, 700.0],
        ]);
        p[4].world[0] += 0.5;
        let c = fit(&p).unwrap();
        assert!(
            c.rms_mm > 0.05 && c.max_mm < 0.5,
            "{} {}",
            c.rms_mm,
            c.max_mm
        );
        let worst = c.points.iter().map(|r| r.residual_mm).fold(0.0, f64::max);
        assert_eq!(worst, c.max_mm);
        let rms = (c.points.iter().map(|r| r.residual_mm.powi(2)).sum::<f64>() / 6.0).sqrt();
        assert!((rms - c.rms_mm).abs() < 1e-12);
    }

    #[test]
    fn degenerate_sets_are_refused() {
        let e = fit(&pairs(&[
            [0.0, 0.0],
            [100.0, 0.0],
            [200.0, 0.0],
            [50.0, 80.0],
        ]))
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("points 1, 2 and 3 are collinear in pixel coordinates"),
            "{e}"
        );
        let e = fit(&pairs(&[
            [0.0, 0.0],
            [100.0, 0.0],
            [100.0, 0.0],
            [50.0, 80.0],
        ]))
        .unwrap_err();
        assert!(
            matches!(&e, CalibrationError::Points { point: Some(2), .. }),
            "{e}"
        );
        let e = e.to_string();
        assert!(
            e.contains("point 3 repeats the pixel position of point 2"),
            "{e}"
        );
        let e = fit(&pairs(&[[0.0, 0.0], [100.0, 0.0], [50.0, 80.0]]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("four or more"), "{e}");
        let line: Vec<[f64; 2]> = (0..6).map(|i| [i as f64 * 10.0, i as f64 * 5.0]).collect();
        assert!(fit(&pairs(&line))
            .unwrap_err()
            .to_string()
            .contains("all points are collinear"));
    }

    #[test]
    fn world_angle_follows_the_map() {
        // A pure scale with y flipped (image y down, world y up): angles are kept.
        let c = fit(&[
            Pair {
                pixel: [0.0, 0.0],
                world: [0.0, 0.0],
            },
            Pair {
                pixel: [100.0, 0.0],
                world: [50.0, 0.0],
            },
            Pair {
                pixel: [100.0, 100.0],
                world: [50.0, -50.0],
            },
            Pair {
                pixel: [0.0, 100.0],
                world: [0.0, -50.0],
            },
        ])
        .unwrap();
        for a in [0.0, 30.0, 135.0, 300.0] {
            assert!((c.world_angle([20.0, 40.0], a) - a).abs() < 1e-6, "{a}");
        }
        assert!((c.to_world([20.0, 40.0])[1] + 20.0).abs() < 1e-9);
    }

    #[test]
    fn points_toml_errors_name_the_place() {
        let e = parse_points("[[point]]\npixel = [0, 0]\nworld = [0, 0]\n").unwrap_err();
        assert!(e.message.contains("1 point(s)"), "{e}");
        let e = parse_points("[[point]]\npixel = [0, nan]\nworld = [0, 0]\n").unwrap_err();
        assert!(
            e.render("p.toml", "[[point]]\npixel = [0, nan]\nworld = [0, 0]\n")
                .starts_with("p.toml:2:9: point 1: pixel"),
            "{e:?}"
        );
        assert!(parse_points("[[point]]\npixel = [0, 0]\nworld = [0, 0]\nz = 1\n").is_err());
    }
}
