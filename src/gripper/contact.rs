//! Penalty contact between the object and the finger's links (zero-thickness segments).
//!
//! Cylinder (a circle in the finger plane): the penetration is δ = R − distance from
//! the centre to the closest point of the segment, along the unit normal n from the
//! centre to that point. Box (a rectangle): the paper gives the cylinder's rule only;
//! the same rule for a convex body is the minimum translation that separates the
//! segment from it. For two convex polygons that translation lies along one of their
//! edge normals (the separating-axis theorem), so δ and n come from the box's two axes
//! and the segment's normal. The contact point is the segment's deepest point along
//! −n inside the box (a face contact) or the box corner's foot on the segment (a
//! corner poking the link). For a circle this gives back the cylinder's rule.
//!
//! The force is F = max(0, k_c δ + b_c δ̇) along n, δ̇ = −n·v with v the velocity of
//! the link's material point at the contact.

/// The object's shape in the finger frame (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    Cylinder {
        center: [f64; 2],
        radius: f64,
    },
    Box {
        center: [f64; 2],
        /// Half width and half height.
        half: [f64; 2],
        /// (cos, sin) of the box's angle, counter-clockwise from +x.
        axis: [f64; 2],
    },
}

/// An object that the fingers press against, fixed in space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Object {
    pub shape: Shape,
    /// Penalty stiffness k_c (N/m).
    pub stiffness: f64,
    /// Penalty damping b_c (N s/m).
    pub damping: f64,
}

/// Where a segment penetrates an object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Touch {
    /// Penetration depth δ > 0 (m).
    pub depth: f64,
    /// Unit normal from the object towards the link: the direction of the force on the link.
    pub normal: [f64; 2],
    /// Distance of the contact point from the segment's start along it (m).
    pub along: f64,
}

#[inline(always)]
fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

impl Shape {
    /// The penetration of the segment from `p0` along the unit vector `dir` for
    /// `len` metres, or None when they do not overlap.
    #[inline(always)]
    pub fn touch(&self, p0: [f64; 2], dir: [f64; 2], len: f64) -> Option<Touch> {
        match *self {
            Shape::Cylinder { center, radius } => {
                let rel = [center[0] - p0[0], center[1] - p0[1]];
                let along = dot(rel, dir).clamp(0.0, len);
                let d = [
                    p0[0] + along * dir[0] - center[0],
                    p0[1] + along * dir[1] - center[1],
                ];
                let dist2 = dot(d, d);
                if dist2 >= radius * radius {
                    return None;
                }
                // 1/dist as dist/dist²: the division and the square root run side
                // by side rather than one after the other, on a stage's critical path.
                let dist = dist2.sqrt();
                let inv2 = 1.0 / dist2;
                // The centre on the link itself: push the link to its extension side.
                let normal = if dist > 1e-15 {
                    let inv = dist * inv2;
                    [d[0] * inv, d[1] * inv]
                } else {
                    [dir[1], -dir[0]]
                };
                Some(Touch {
                    depth: radius - dist,
                    normal,
                    along,
                })
            }
            Shape::Box { center, half, axis } => box_touch(center, half, axis, p0, dir, len),
        }
    }

    /// Whether the segment from `a` to `b` overlaps the shape.
    pub fn overlaps(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        let v = [b[0] - a[0], b[1] - a[1]];
        let len = dot(v, v).sqrt();
        let dir = if len > 0.0 {
            [v[0] / len, v[1] / len]
        } else {
            [1.0, 0.0]
        };
        self.touch(a, dir, len).is_some()
    }
}

/// Separating-axis penetration of a segment into a box.
fn box_touch(
    center: [f64; 2],
    half: [f64; 2],
    axis: [f64; 2],
    p0: [f64; 2],
    dir: [f64; 2],
    len: f64,
) -> Option<Touch> {
    // Into box coordinates: u = axis, v = axis rotated by +90°.
    let to_box = |p: [f64; 2]| {
        [
            p[0] * axis[0] + p[1] * axis[1],
            -p[0] * axis[1] + p[1] * axis[0],
        ]
    };
    let from_box = |p: [f64; 2]| {
        [
            p[0] * axis[0] - p[1] * axis[1],
            p[0] * axis[1] + p[1] * axis[0],
        ]
    };
    let a = to_box([p0[0] - center[0], p0[1] - center[1]]);
    let dv = to_box(dir);
    let b = [a[0] + len * dv[0], a[1] + len * dv[1]];
    // Best (smallest) separating translation: (depth, normal in box coordinates, kind).
    let mut best: Option<(f64, [f64; 2], usize)> = None;
    let mut consider = |depth: f64, normal: [f64; 2], kind: usize| -> bool {
        if depth <= 0.0 {
            return false;
        }
        if best.is_none_or(|(d, _, _)| depth < d) {
            best = Some((depth, normal, kind));
        }
        true
    };
    for k in 0..2 {
        let (lo, hi) = (a[k].min(b[k]), a[k].max(b[k]));
        let mut n = [0.0; 2];
        // Pushing the segment to + needs h − lo, to − needs hi + h.
        let (plus, minus) = (half[k] - lo, hi + half[k]);
        if plus <= 0.0 || minus <= 0.0 {
            return None;
        }
        if plus <= minus {
            n[k] = 1.0;
            consider(plus, n, k);
        } else {
            n[k] = -1.0;
            consider(minus, n, k);
        }
    }
    let m = [-dv[1], dv[0]];
    let s0 = dot(m, a);
    let extent = half[0] * m[0].abs() + half[1] * m[1].abs();
    let (plus, minus) = (extent - s0, s0 + extent);
    if plus <= 0.0 || minus <= 0.0 {
        return None;
    }
    if plus <= minus {
        consider(plus, m, 2);
    } else {
        consider(minus, [-m[0], -m[1]], 2);
    }
    let (depth, n, kind) = best?;
    // The part of the segment inside the box: the contact point lies on it.
    let (mut t0, mut t1) = (0.0f64, len);
    for k in 0..2 {
        if dv[k].abs() < 1e-15 {
            continue;
        }
        let ta = (-half[k] - a[k]) / dv[k];
        let tb = (half[k] - a[k]) / dv[k];
        t0 = t0.max(ta.min(tb));
        t1 = t1.min(ta.max(tb));
    }
    if t1 < t0 {
        // Overlapping on every axis means they intersect; only rounding gets here.
        t1 = t0;
    }
    let along = if kind == 2 {
        // The corner that pokes furthest through the segment (furthest along n), dropped
        // onto it and kept on the part inside (a long thin box crossed at a slant has
        // its far corner's foot beyond the crossing). (signum(0) = 1: an exact tie
        // between two corners takes the + one.)
        let corner = [n[0].signum() * half[0], n[1].signum() * half[1]];
        dot([corner[0] - a[0], corner[1] - a[1]], dv).clamp(t0, t1)
    } else {
        // The deepest end of the inside part along −n.
        let slope = dot(n, dv);
        if slope.abs() < 1e-12 {
            0.5 * (t0 + t1)
        } else if slope > 0.0 {
            t0
        } else {
            t1
        }
    };
    Some(Touch {
        depth,
        normal: from_box(n),
        along,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn cylinder_tangent_at_45_degrees_touches_40_mm_along_the_middle() {
        // fixtures/finger.toml: the middle at 45°, from the joint at (0.06, 0).
        let s = Shape::Cylinder {
            center: [0.074142, 0.042426],
            radius: 0.020,
        };
        let c = std::f64::consts::FRAC_1_SQRT_2;
        let far = s.touch([0.06, 0.0], [c, c], 0.06);
        // Tangent to 1e-6 m: the fixture's centre is rounded to the micrometre.
        assert!(far.is_none_or(|t| t.depth < 1e-6));
        let q = 46f64.to_radians();
        let t = s.touch([0.06, 0.0], [q.cos(), q.sin()], 0.06).unwrap();
        assert!((t.along - 0.040).abs() < 2e-3);
        // The normal points from the centre to the link: away from the flexion side.
        assert!(t.normal[1] < 0.0 && t.normal[0] > 0.0);
    }

    #[test]
    fn box_face_contact_pushes_along_the_face_normal() {
        // A 40 mm square at (0, 0.03): a horizontal link 5 mm inside its bottom face.
        let s = Shape::Box {
            center: [0.0, 0.03],
            half: [0.02, 0.02],
            axis: [1.0, 0.0],
        };
        let t = s.touch([-0.05, 0.015], [1.0, 0.0], 0.1).unwrap();
        assert!((t.depth - 0.005).abs() < 1e-12);
        assert_eq!(t.normal, [0.0, -1.0]);
        // Parallel to the face: the middle of the part inside, x = 0.
        assert!((t.along - 0.05).abs() < 1e-12);
        // Tilted: the deepest end inside the box.
        let dir = [0.8f64, 0.6];
        let t = s.touch([-0.01, 0.005], dir, 0.03).unwrap();
        // The segment enters through the bottom face and ends inside at y = 0.023:
        // pushing it down 13 mm is the shortest way out, at its inner end.
        assert!((t.depth - 0.013).abs() < 1e-12, "{t:?}");
        assert_eq!(t.normal, [0.0, -1.0]);
        assert!((t.along - 0.03).abs() < 1e-12);
    }

    #[test]
    fn box_corner_pokes_the_link_along_its_normal() {
        // A square turned 45°: its bottom corner 3 mm above... below a horizontal link.
        let h = 0.02;
        let c = std::f64::consts::FRAC_1_SQRT_2;
        let corner_y = 0.05 - h * std::f64::consts::SQRT_2;
        let s = Shape::Box {
            center: [0.0, 0.05],
            half: [h, h],
            axis: [c, c],
        };
        let y = corner_y + 0.003;
        let t = s.touch([-0.03, y], [1.0, 0.0], 0.06).unwrap();
        assert!((t.depth - 0.003).abs() < 1e-12, "{t:?}");
        assert!((t.normal[0]).abs() < 1e-12 && (t.normal[1] + 1.0).abs() < 1e-12);
        assert!((t.along - 0.03).abs() < 1e-12);
    }

    /// The minimum translation by brute force over directions.
    fn brute_depth(s: &Shape, p0: [f64; 2], p1: [f64; 2]) -> f64 {
        let Shape::Box { center, half, axis } = *s else {
            unreachable!()
        };
        let corners: Vec<[f64; 2]> = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
            .iter()
            .map(|&(i, j)| {
                let (x, y) = (i * half[0], j * half[1]);
                [
                    center[0] + x * axis[0] - y * axis[1],
                    center[1] + x * axis[1] + y * axis[0],
                ]
            })
            .collect();
        let mut best = f64::INFINITY;
        for k in 0..36000 {
            let th = k as f64 * std::f64::consts::TAU / 36000.0;
            let u = [th.cos(), th.sin()];
            let bmax = corners.iter().map(|c| dot(*c, u)).fold(f64::MIN, f64::max);
            let smin = dot(p0, u).min(dot(p1, u));
            best = best.min(bmax - smin);
        }
        best.max(0.0)
    }

    proptest! {
        #[test]
        fn box_depth_is_the_minimum_translation(
            cx in -0.02f64..0.02, cy in -0.02f64..0.02, hx in 0.005f64..0.03, hy in 0.005f64..0.03,
            ang in 0.0f64..std::f64::consts::TAU, x0 in -0.04f64..0.04, y0 in -0.04f64..0.04,
            th in 0.0f64..std::f64::consts::TAU, len in 0.01f64..0.06,
        ) {
            let s = Shape::Box { center: [cx, cy], half: [hx, hy], axis: [ang.cos(), ang.sin()] };
            let dir = [th.cos(), th.sin()];
            let p1 = [x0 + len * dir[0], y0 + len * dir[1]];
            let want = brute_depth(&s, [x0, y0], p1);
            match s.touch([x0, y0], dir, len) {
                None => prop_assert!(want < 1e-5, "missed a depth of {want}"),
                Some(t) => {
                    // The sampled directions miss the exact one by up to 1.7e-4 rad.
                    prop_assert!(t.depth <= want + 1e-12 && want - t.depth < 1e-5, "{} vs {want}", t.depth);
                    // Moving the segment by the depth along the normal separates them.
                    let e = t.depth + 1e-9;
                    let q0 = [x0 + e * t.normal[0], y0 + e * t.normal[1]];
                    prop_assert!(s.touch(q0, dir, len).is_none_or(|u| u.depth < 1e-8));
                    prop_assert!(t.along >= 0.0 && t.along <= len);
                    // The contact point is inside the box, unless clamped to an end.
                    if t.along > 1e-12 && t.along < len - 1e-12 {
                        let p = [x0 + t.along * dir[0] - cx, y0 + t.along * dir[1] - cy];
                        let (u, v) = (p[0] * ang.cos() + p[1] * ang.sin(), -p[0] * ang.sin() + p[1] * ang.cos());
                        prop_assert!(u.abs() <= hx + 1e-9 && v.abs() <= hy + 1e-9, "contact point {p:?} outside");
                    }
                }
            }
        }
    }
}
