//! Closest points for the hand's contacts in 3D: each link is a capsule (a segment
//! swept by a ball of the link's radius), so link–link contact is a question about
//! two segments: a capsule pair touches when its segments come closer than the sum
//! of the radii, with the normal along the line between the closest points.
//!
//! The object is a sphere, a cylinder or a box ([`Solid`]). A link touches it where
//! the object's signed distance along the link's axis falls below the link's radius.
//! The signed distance of a convex body is a convex function of the point, hence of
//! the position along a segment. Its minimum on the axis is found in closed form
//! for a sphere, a box and a cylinder's side wall, and by a golden-section search
//! near a cylinder's caps ([`Solid::touch`]).

/// A segment from `a` to `b`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    pub a: [f64; 3],
    pub b: [f64; 3],
}

pub(crate) fn sub(p: [f64; 3], q: [f64; 3]) -> [f64; 3] {
    [p[0] - q[0], p[1] - q[1], p[2] - q[2]]
}

pub(crate) fn dot(p: [f64; 3], q: [f64; 3]) -> f64 {
    p[0] * q[0] + p[1] * q[1] + p[2] * q[2]
}

pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

impl Segment {
    /// The point at parameter t ∈ [0, 1].
    pub fn at(&self, t: f64) -> [f64; 3] {
        [0, 1, 2].map(|k| self.a[k] + t * (self.b[k] - self.a[k]))
    }

    /// The parameter of the segment's point nearest to `p`.
    pub fn nearest_to(&self, p: [f64; 3]) -> f64 {
        let d = sub(self.b, self.a);
        let dd = dot(d, d);
        if dd == 0.0 {
            0.0
        } else {
            (dot(sub(p, self.a), d) / dd).clamp(0.0, 1.0)
        }
    }

    /// The parameters (s on self, t on other) of the two segments' closest points.
    /// Parallel segments have a whole range of closest pairs; this returns one.
    ///
    /// The distance² is a convex quadratic in (s, t) on the unit square: the
    /// unconstrained minimiser when it lies inside, else the best of the minima on
    /// the four edges, each a clamped one-dimensional problem.
    pub fn closest(&self, other: &Segment) -> (f64, f64) {
        let d1 = sub(self.b, self.a);
        let d2 = sub(other.b, other.a);
        let r = sub(self.a, other.a);
        let (a, e, f) = (dot(d1, d1), dot(d2, d2), dot(d2, r));
        let (b, c) = (dot(d1, d2), dot(d1, r));
        let denominator = a * e - b * b;
        // Inside the square, when the segments are not parallel.
        if denominator > 1e-14 * a * e {
            let s = (b * f - c * e) / denominator;
            let t = (a * f - b * c) / denominator;
            if (0.0..=1.0).contains(&s) && (0.0..=1.0).contains(&t) {
                return (s, t);
            }
        }
        let candidates = [
            (0.0, other.nearest_to(self.a)),
            (1.0, other.nearest_to(self.b)),
            (self.nearest_to(other.a), 0.0),
            (self.nearest_to(other.b), 1.0),
        ];
        let squared = |(s, t): (f64, f64)| {
            let v = sub(self.at(s), other.at(t));
            dot(v, v)
        };
        candidates
            .into_iter()
            .min_by(|&x, &y| squared(x).total_cmp(&squared(y)))
            .expect("four candidates")
    }

    /// The distance between the two segments.
    pub fn distance(&self, other: &Segment) -> f64 {
        let (s, t) = self.closest(other);
        let v = sub(self.at(s), other.at(t));
        dot(v, v).sqrt()
    }
}

/// How far two capsules overlap (m, > 0), with the closest points of their axes:
/// the contact of two links, or None when they do not touch.
pub fn capsule_overlap(
    p: &Segment,
    rp: f64,
    q: &Segment,
    rq: f64,
) -> Option<(f64, [f64; 3], [f64; 3])> {
    // Most link pairs are far apart: capsules whose bounding boxes are apart along
    // an axis cannot touch.
    let apart = (0..3).any(|k| {
        p.a[k].min(p.b[k]) - rp > q.a[k].max(q.b[k]) + rq
            || q.a[k].min(q.b[k]) - rq > p.a[k].max(p.b[k]) + rp
    });
    if apart {
        return None;
    }
    let (s, t) = p.closest(q);
    let (x, y) = (p.at(s), q.at(t));
    let v = sub(x, y);
    let depth = rp + rq - dot(v, v).sqrt();
    (depth > 0.0).then_some((depth, x, y))
}

/// The object's shape, in its own frame: centred on the origin, a cylinder's axis
/// along z.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    Sphere {
        radius: f64,
    },
    Cylinder {
        radius: f64,
        half_length: f64,
    },
    /// Half sizes along x, y, z.
    Box {
        half: [f64; 3],
    },
}

/// A shape placed in the palm frame: its centre and the columns of its rotation (the
/// object's own axes in the palm frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Solid {
    pub shape: Shape,
    pub centre: [f64; 3],
    pub axes: [[f64; 3]; 3],
}

/// Where a capsule presses into a solid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Touch {
    /// How deep the capsule's surface is inside the solid (m, > 0).
    pub depth: f64,
    /// The solid's outward unit normal there: the direction of the push on the link.
    pub normal: [f64; 3],
    /// The nearest point of the solid's surface to the capsule's axis.
    pub point: [f64; 3],
    /// Where along the capsule's axis (0 at `a`, 1 at `b`).
    pub t: f64,
}

fn norm(v: [f64; 3]) -> f64 {
    dot(v, v).sqrt()
}

impl Shape {
    /// The radius of the smallest ball about the centre that holds the shape.
    pub fn bounding_radius(&self) -> f64 {
        match *self {
            Shape::Sphere { radius } => radius,
            Shape::Cylinder {
                radius,
                half_length,
            } => (radius * radius + half_length * half_length).sqrt(),
            Shape::Box { half } => dot(half, half).sqrt(),
        }
    }

    /// The signed distance of a point (in the shape's frame) and the outward unit
    /// normal of the nearest surface point: p − distance·normal is that point.
    pub fn signed_distance(&self, p: [f64; 3]) -> (f64, [f64; 3]) {
        match *self {
            Shape::Sphere { radius } => {
                let r = norm(p);
                let n = if r > 0.0 {
                    p.map(|v| v / r)
                } else {
                    [0.0, 0.0, 1.0]
                };
                (r - radius, n)
            }
            Shape::Box { half } => {
                let q = [0, 1, 2].map(|k| p[k].abs() - half[k]);
                let sign = p.map(|v| if v < 0.0 { -1.0 } else { 1.0 });
                if q.iter().any(|&v| v > 0.0) {
                    let v = [0, 1, 2].map(|k| q[k].max(0.0) * sign[k]);
                    let d = norm(v);
                    (d, v.map(|x| x / d))
                } else {
                    let k = (0..3)
                        .max_by(|&a, &b| q[a].total_cmp(&q[b]))
                        .expect("three axes");
                    let mut n = [0.0; 3];
                    n[k] = sign[k];
                    (q[k], n)
                }
            }
            Shape::Cylinder {
                radius,
                half_length,
            } => {
                let rho = (p[0] * p[0] + p[1] * p[1]).sqrt();
                let u = if rho > 0.0 {
                    [p[0] / rho, p[1] / rho]
                } else {
                    [1.0, 0.0]
                };
                let up = if p[2] < 0.0 { -1.0 } else { 1.0 };
                let (dr, dz) = (rho - radius, p[2].abs() - half_length);
                if dr > 0.0 || dz > 0.0 {
                    let (wr, wz) = (dr.max(0.0), dz.max(0.0));
                    let d = (wr * wr + wz * wz).sqrt();
                    (d, [wr * u[0] / d, wr * u[1] / d, wz * up / d])
                } else if dr > dz {
                    (dr, [u[0], u[1], 0.0])
                } else {
                    (dz, [0.0, 0.0, up])
                }
            }
        }
    }
}

// Lengths here are millimetres to metres, far from overflow, so √(x² + y²) stands
// in for the slower `hypot`.

/// Golden-section steps of [`Solid::touch`]: 0.618^40 of a 60 mm link is 0.3 nm, a
/// thousandth of a micrometre of depth, which moves a 2000 N/m contact by 1e-6 N.
const GOLDEN_STEPS: usize = 40;

impl Solid {
    /// A point of the palm frame in the solid's frame.
    fn local_point(&self, p: [f64; 3]) -> [f64; 3] {
        let d = sub(p, self.centre);
        self.axes.map(|axis| dot(axis, d))
    }

    /// A direction of the solid's frame in the palm frame.
    fn palm_direction(&self, v: [f64; 3]) -> [f64; 3] {
        [0, 1, 2].map(|k| (0..3).map(|j| self.axes[j][k] * v[j]).sum())
    }

    /// The signed distance of a palm-frame point and the outward normal (palm frame).
    pub fn signed_distance(&self, p: [f64; 3]) -> (f64, [f64; 3]) {
        let (d, n) = self.shape.signed_distance(self.local_point(p));
        (d, self.palm_direction(n))
    }

    /// The points of the solid that lead along the direction `d` (palm frame): a
    /// sphere's one, the rim point of each of a cylinder's two caps, a box's eight
    /// corners. The solid's extreme point along d is always among them, and a face
    /// or edge that lies flat against a plane is represented by its corners, so a
    /// flat contact is spread over them rather than taken at one point.
    pub fn leading_points(&self, d: [f64; 3]) -> Vec<[f64; 3]> {
        let l = self.axes.map(|axis| dot(axis, d));
        let local: Vec<[f64; 3]> = match self.shape {
            Shape::Sphere { radius } => {
                let n = norm(l);
                vec![if n > 0.0 {
                    l.map(|v| radius * v / n)
                } else {
                    [0.0, 0.0, -radius]
                }]
            }
            Shape::Cylinder {
                radius,
                half_length,
            } => {
                let rho = l[0].hypot(l[1]);
                let (x, y) = if rho > 0.0 {
                    (radius * l[0] / rho, radius * l[1] / rho)
                } else {
                    (0.0, 0.0)
                };
                vec![[x, y, half_length], [x, y, -half_length]]
            }
            Shape::Box { half } => (0..8)
                .map(|k| [0, 1, 2].map(|j| if (k >> j) & 1 == 1 { half[j] } else { -half[j] }))
                .collect(),
        };
        local
            .into_iter()
            .map(|p| {
                let v = self.palm_direction(p);
                [0, 1, 2].map(|k| self.centre[k] + v[k])
            })
            .collect()
    }

    /// Where a capsule (axis `link`, radius `radius`) presses into the solid, or None.
    pub fn touch(&self, link: &Segment, radius: f64) -> Option<Touch> {
        // Most links are far from the object most of the time: a link that misses
        // the solid's bounding ball misses the solid.
        let near = link.at(link.nearest_to(self.centre));
        let v = sub(near, self.centre);
        if dot(v, v) > (self.shape.bounding_radius() + radius).powi(2) {
            return None;
        }
        let t = match self.closed_form(link, near) {
            Some(t) => t,
            None => self.golden_section(link),
        };
        let p = link.at(t);
        let (d, normal) = self.signed_distance(p);
        (d < radius).then(|| Touch {
            depth: radius - d,
            normal,
            point: [0, 1, 2].map(|k| p[k] - d * normal[k]),
            t,
        })
    }

    /// Where along `link` the signed distance is least, in closed form where there
    /// is one. A sphere's is the segment's point nearest the centre (`near`). A
    /// cylinder's signed distance is never below ρ − r (ρ the distance from its axis
    /// line), and equals it beside the side wall (|z| ≤ h, ρ ≥ r); so where the
    /// segment's point nearest the axis line lies there, it is the minimum. Else
    /// (near the caps) None. A box's is [`box_minimum`].
    fn closed_form(&self, link: &Segment, near: [f64; 3]) -> Option<f64> {
        match self.shape {
            Shape::Sphere { .. } => Some(link.nearest_to(self.centre)).filter(|_| {
                let v = sub(near, self.centre);
                dot(v, v) > 0.0
            }),
            Shape::Cylinder {
                radius,
                half_length,
            } => {
                let (a, b) = (self.local_point(link.a), self.local_point(link.b));
                let d = sub(b, a);
                let across = d[0] * d[0] + d[1] * d[1];
                if across < 1e-18 {
                    return None;
                }
                let t = (-(a[0] * d[0] + a[1] * d[1]) / across).clamp(0.0, 1.0);
                let p = [0, 1, 2].map(|k| a[k] + t * d[k]);
                (p[2].abs() <= half_length && p[0] * p[0] + p[1] * p[1] >= radius * radius)
                    .then_some(t)
            }
            Shape::Box { half } => {
                let a = self.local_point(link.a);
                let d = sub(self.local_point(link.b), a);
                Some(box_minimum(a, d, half))
            }
        }
    }

    /// The least signed distance along `link` by golden-section search (the signed
    /// distance of a convex body is convex along a segment), the ends included.
    fn golden_section(&self, link: &Segment) -> f64 {
        let f = |t: f64| self.signed_distance(link.at(t)).0;
        let golden = (5.0_f64.sqrt() - 1.0) / 2.0;
        let (mut lo, mut hi) = (0.0, 1.0);
        let mut x1 = hi - golden * (hi - lo);
        let mut x2 = lo + golden * (hi - lo);
        let (mut f1, mut f2) = (f(x1), f(x2));
        for _ in 0..GOLDEN_STEPS {
            if f1 <= f2 {
                hi = x2;
                (x2, f2) = (x1, f1);
                x1 = hi - golden * (hi - lo);
                f1 = f(x1);
            } else {
                lo = x1;
                (x1, f1) = (x2, f2);
                x2 = lo + golden * (hi - lo);
                f2 = f(x2);
            }
        }
        // The ends, where a convex function on [0, 1] often has its minimum.
        [0.0, (lo + hi) / 2.0, 1.0]
            .into_iter()
            .min_by(|&a, &b| f(a).total_cmp(&f(b)))
            .expect("three candidates")
    }
}

/// Where along the segment a + t·d (t ∈ [0, 1], box frame) the signed distance of
/// the box with half sizes `half` is least, exactly.
///
/// Where the segment passes through the box, the signed distance there is
/// max_k(|p_k| − h_k): convex and piecewise linear, so its least value is at an end
/// of the part inside or at a kink, where some p_k = 0 or two of the six lines
/// ±p_k − h_k cross. Where the segment misses the box, the squared distance
/// Σ_k max(0, |p_k| − h_k)² is a convex quadratic between the points where some
/// p_k = ±h_k, minimised piece by piece. A flat minimum (a link lying on a face)
/// is taken at the middle of its range, where a uniform pressure would act.
fn box_minimum(a: [f64; 3], d: [f64; 3], half: [f64; 3]) -> f64 {
    let p = |t: f64| [0, 1, 2].map(|k| a[k] + t * d[k]);
    // The part of [0, 1] inside the box's slabs.
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    for k in 0..3 {
        if d[k] == 0.0 {
            if a[k].abs() > half[k] {
                (lo, hi) = (1.0, 0.0);
            }
        } else {
            let (t1, t2) = ((-half[k] - a[k]) / d[k], (half[k] - a[k]) / d[k]);
            lo = lo.max(t1.min(t2));
            hi = hi.min(t1.max(t2));
        }
    }
    // At most 17 candidates inside (the two ends, three zeros, twelve crossings)
    // and 21 outside (three for each of at most seven pieces): kept on the stack,
    // as this runs for every link near a box at every evaluation.
    let mut candidates = Few::<(f64, f64), 24>::default();
    if lo <= hi {
        let inside = |t: f64| {
            let q = p(t);
            (0..3)
                .map(|k| q[k].abs() - half[k])
                .fold(f64::NEG_INFINITY, f64::max)
        };
        let mut ts = Few::<f64, 17>::default();
        ts.push(lo);
        ts.push(hi);
        for k in 0..3 {
            if d[k] != 0.0 {
                ts.push(-a[k] / d[k]);
            }
            for j in k + 1..3 {
                for (sk, sj) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
                    // sk·p_k − h_k = sj·p_j − h_j.
                    let slope = sk * d[k] - sj * d[j];
                    if slope != 0.0 {
                        ts.push((sj * a[j] - half[j] - sk * a[k] + half[k]) / slope);
                    }
                }
            }
        }
        for &t in ts.items() {
            if (lo..=hi).contains(&t) {
                candidates.push((t, inside(t)));
            }
        }
    } else {
        let squared = |t: f64| {
            let q = p(t);
            (0..3)
                .map(|k| (q[k].abs() - half[k]).max(0.0).powi(2))
                .sum::<f64>()
        };
        let mut breaks = Few::<f64, 8>::default();
        breaks.push(0.0);
        breaks.push(1.0);
        for k in 0..3 {
            if d[k] != 0.0 {
                for h in [half[k], -half[k]] {
                    let t = (h - a[k]) / d[k];
                    if t > 0.0 && t < 1.0 {
                        breaks.push(t);
                    }
                }
            }
        }
        let breaks = breaks.items_mut();
        breaks.sort_by(f64::total_cmp);
        for w in breaks.windows(2) {
            let (t0, t1) = (w[0], w[1]);
            let q = p(0.5 * (t0 + t1));
            let (mut num, mut den) = (0.0, 0.0);
            for k in 0..3 {
                if q[k].abs() > half[k] {
                    num += d[k] * (half[k].copysign(q[k]) - a[k]);
                    den += d[k] * d[k];
                }
            }
            let t = if den > 0.0 {
                (num / den).clamp(t0, t1)
            } else {
                0.5 * (t0 + t1)
            };
            candidates.push((t, squared(t)));
            candidates.push((t0, squared(t0)));
            candidates.push((t1, squared(t1)));
        }
    }
    let candidates = candidates.items();
    let least = candidates.iter().map(|c| c.1).fold(f64::INFINITY, f64::min);
    let tol = 1e-15 + 1e-12 * least.abs();
    let (first, last) = candidates
        .iter()
        .filter(|c| c.1 <= least + tol)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(f, l), c| {
            (f.min(c.0), l.max(c.0))
        });
    0.5 * (first + last)
}

/// Up to N values on the stack; pushing more is a bug, and panics.
struct Few<T: Copy + Default, const N: usize> {
    items: [T; N],
    len: usize,
}

impl<T: Copy + Default, const N: usize> Default for Few<T, N> {
    fn default() -> Self {
        Few {
            items: [T::default(); N],
            len: 0,
        }
    }
}

impl<T: Copy + Default, const N: usize> Few<T, N> {
    fn push(&mut self, item: T) {
        self.items[self.len] = item;
        self.len += 1;
    }

    fn items(&self) -> &[T] {
        &self.items[..self.len]
    }

    fn items_mut(&mut self) -> &mut [T] {
        &mut self.items[..self.len]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    const SHAPES: [Shape; 3] = [
        Shape::Sphere { radius: 0.02 },
        Shape::Cylinder {
            radius: 0.015,
            half_length: 0.04,
        },
        Shape::Box {
            half: [0.02, 0.03, 0.01],
        },
    ];

    /// Points spread over the shape's surface, about 0.3 mm apart.
    fn surface(shape: &Shape) -> Vec<[f64; 3]> {
        let n = 160;
        let mut out = Vec::new();
        let grid = |i: usize| i as f64 / n as f64;
        match *shape {
            Shape::Sphere { radius } => {
                for i in 0..=n {
                    for j in 0..=2 * n {
                        let (th, ph) = (
                            std::f64::consts::PI * grid(i),
                            std::f64::consts::PI * grid(j),
                        );
                        out.push([
                            radius * th.sin() * ph.cos(),
                            radius * th.sin() * ph.sin(),
                            radius * th.cos(),
                        ]);
                    }
                }
            }
            Shape::Cylinder {
                radius,
                half_length,
            } => {
                for i in 0..=2 * n {
                    let ph = std::f64::consts::PI * grid(i);
                    for j in 0..=n {
                        out.push([
                            radius * ph.cos(),
                            radius * ph.sin(),
                            half_length * (2.0 * grid(j) - 1.0),
                        ]);
                        for z in [-half_length, half_length] {
                            out.push([radius * grid(j) * ph.cos(), radius * grid(j) * ph.sin(), z]);
                        }
                    }
                }
            }
            Shape::Box { half } => {
                for face in 0..6 {
                    let (k, s) = (face / 2, if face % 2 == 0 { 1.0 } else { -1.0 });
                    for i in 0..=n {
                        for j in 0..=n {
                            let mut p = [0.0; 3];
                            p[k] = s * half[k];
                            p[(k + 1) % 3] = half[(k + 1) % 3] * (2.0 * grid(i) - 1.0);
                            p[(k + 2) % 3] = half[(k + 2) % 3] * (2.0 * grid(j) - 1.0);
                            out.push(p);
                        }
                    }
                }
            }
        }
        out
    }

    #[test]
    fn signed_distances_match_the_nearest_sampled_surface_point() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
        for shape in SHAPES {
            let samples = surface(&shape);
            for _ in 0..40 {
                let p: [f64; 3] = std::array::from_fn(|_| rng.gen_range(-0.06..0.06));
                let (d, n) = shape.signed_distance(p);
                let nearest = samples
                    .iter()
                    .map(|s| norm(sub(p, *s)))
                    .fold(f64::INFINITY, f64::min);
                // The samples are 0.3 mm apart at most, so the nearest is within
                // about half of that of the true distance.
                assert!(
                    (d.abs() - nearest).abs() < 3e-4,
                    "{shape:?} at {p:?}: {d} vs {nearest}"
                );
                // The foot p − d·n lies on the surface, and n is a unit vector.
                let foot = [0, 1, 2].map(|k| p[k] - d * n[k]);
                assert!(shape.signed_distance(foot).0.abs() < 1e-15);
                assert!((norm(n) - 1.0).abs() < 1e-15);
            }
        }
    }

    /// The leading points hold the solid's extreme point along any direction: the
    /// largest d·p over them equals the largest over the sampled surface.
    #[test]
    fn leading_points_reach_as_far_as_the_surface() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let (s, c) = 0.4_f64.sin_cos();
        for shape in SHAPES {
            let solid = Solid {
                shape,
                centre: [0.01, -0.02, 0.03],
                axes: [[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]],
            };
            let samples: Vec<[f64; 3]> = surface(&shape)
                .into_iter()
                .map(|p| {
                    let v = solid.palm_direction(p);
                    [0, 1, 2].map(|k| solid.centre[k] + v[k])
                })
                .collect();
            for _ in 0..20 {
                let d: [f64; 3] = std::array::from_fn(|_| rng.gen_range(-1.0..1.0));
                let reach = |points: &[[f64; 3]]| {
                    points.iter().map(|p| dot(*p, d)).fold(f64::MIN, f64::max)
                };
                let (lead, sampled) = (reach(&solid.leading_points(d)), reach(&samples));
                // Exact for the box's corners; the sphere and the rims are sampled
                // 0.3 mm apart, so the samples fall short by a little.
                assert!(lead >= sampled - 1e-12, "{shape:?} {d:?}");
                assert!(lead - sampled < 3e-4 * norm(d), "{shape:?} {d:?}");
            }
        }
    }

    #[test]
    fn a_link_touches_where_its_axis_comes_nearest() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(6);
        let angle: f64 = 0.7;
        let (s, c) = angle.sin_cos();
        for shape in SHAPES {
            let solid = Solid {
                shape,
                centre: [0.01, -0.02, 0.03],
                axes: [[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]],
            };
            for _ in 0..40 {
                let mut end =
                    || -> [f64; 3] { std::array::from_fn(|_| rng.gen_range(-0.05..0.08)) };
                let link = Segment { a: end(), b: end() };
                let radius = 0.006;
                // A dense scan of the axis, the reference: its steps are up to 11 µm
                // long and the distance changes by at most a step's length per step.
                let best = (0..=20_000)
                    .map(|i| solid.signed_distance(link.at(i as f64 / 20_000.0)).0)
                    .fold(f64::INFINITY, f64::min);
                match solid.touch(&link, radius) {
                    Some(t) => {
                        assert!(best < radius);
                        let ours = radius - t.depth;
                        assert!(
                            ours <= best + 1e-12 && ours > best - 1.2e-5,
                            "{ours} vs {best}"
                        );
                        assert!(solid.signed_distance(t.point).0.abs() < 1e-12);
                    }
                    None => assert!(best >= radius, "{shape:?}: missed {best}"),
                }
            }
        }
    }

    /// Where the closed form applies (a sphere; a cylinder beside its wall), it finds
    /// the same least distance as the golden-section search, and it applies to most
    /// links that come near the cylinder's side.
    #[test]
    fn the_closed_forms_equal_the_search() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(10);
        let (s, c) = 0.3_f64.sin_cos();
        for shape in &SHAPES {
            let solid = Solid {
                shape: *shape,
                centre: [0.0, 0.01, -0.01],
                axes: [[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]],
            };
            let mut closed = 0;
            for _ in 0..400 {
                let mut end =
                    || -> [f64; 3] { std::array::from_fn(|_| rng.gen_range(-0.06..0.06)) };
                let link = Segment { a: end(), b: end() };
                let near = link.at(link.nearest_to(solid.centre));
                let Some(t) = solid.closed_form(&link, near) else {
                    continue;
                };
                closed += 1;
                let f = |t: f64| solid.signed_distance(link.at(t)).0;
                let searched = f(solid.golden_section(&link));
                assert!(
                    f(t) <= searched + 1e-12,
                    "{shape:?}: {} vs {searched}",
                    f(t)
                );
                assert!(f(t) >= searched - 1e-9, "{shape:?}: {} vs {searched}", f(t));
            }
            assert!(closed > 150, "{shape:?}: {closed} of 400");
        }
        // A link lying 1 mm deep on a box's face, from x = −10 to 50 mm, is deepest
        // all along x ∈ [−10, 19] mm: its contact is the middle of that range.
        let solid = Solid {
            shape: SHAPES[2],
            centre: [0.0; 3],
            axes: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        };
        let link = Segment {
            a: [-0.01, 0.0, 0.009],
            b: [0.05, 0.0, 0.009],
        };
        let t = solid.touch(&link, 0.0).expect("it presses");
        assert!(
            (link.at(t.t)[0] - 0.0045).abs() < 1e-12,
            "{:?}",
            link.at(t.t)
        );
        assert!((t.depth - 0.001).abs() < 1e-15 && t.normal == [0.0, 0.0, 1.0]);
    }

    /// The distance by a fine grid over (s, t) then a local refinement: slow and
    /// independent of the edge reasoning above.
    fn brute(p: &Segment, q: &Segment) -> f64 {
        let d = |s: f64, t: f64| {
            let v = sub(p.at(s), q.at(t));
            dot(v, v)
        };
        let n = 200;
        let (mut bs, mut bt) = (0.0, 0.0);
        for i in 0..=n {
            for j in 0..=n {
                let (s, t) = (i as f64 / n as f64, j as f64 / n as f64);
                if d(s, t) < d(bs, bt) {
                    (bs, bt) = (s, t);
                }
            }
        }
        // Coordinate descent on the convex quadratic, each step exact on its line.
        for _ in 0..2000 {
            bs = p.nearest_to(q.at(bt));
            bt = q.nearest_to(p.at(bs));
        }
        d(bs, bt).sqrt()
    }

    #[test]
    fn segment_distances_equal_a_brute_force() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let mut point = || -> [f64; 3] { std::array::from_fn(|_| rng.gen_range(-1.0..1.0)) };
        for round in 0..300 {
            let p = Segment {
                a: point(),
                b: point(),
            };
            let mut q = Segment {
                a: point(),
                b: point(),
            };
            if round % 5 == 0 {
                // Parallel, and sometimes overlapping along their line.
                let shift = point().map(|v| v * 0.3);
                q = Segment {
                    a: [0, 1, 2].map(|k| p.a[k] + shift[k]),
                    b: [0, 1, 2].map(|k| p.b[k] + shift[k]),
                };
            }
            let (ours, theirs) = (p.distance(&q), brute(&p, &q));
            assert!(
                (ours - theirs).abs() < 1e-9,
                "round {round}: {ours} vs {theirs}"
            );
        }
    }

    #[test]
    fn crossing_and_touching_capsules() {
        let x = Segment {
            a: [-1.0, 0.0, 0.0],
            b: [1.0, 0.0, 0.0],
        };
        let y = Segment {
            a: [0.3, -1.0, 0.5],
            b: [0.3, 1.0, 0.5],
        };
        let (depth, p, q) = capsule_overlap(&x, 0.3, &y, 0.3).expect("they cross");
        assert!((depth - 0.1).abs() < 1e-15);
        // Apart by more than the radii, near and far from the bounding balls.
        for lift in [0.61, 0.7, 3.0] {
            let above = Segment {
                a: [0.3, -1.0, lift],
                b: [0.3, 1.0, lift],
            };
            assert_eq!(capsule_overlap(&x, 0.3, &above, 0.3), None, "{lift}");
        }
        let near = |u: [f64; 3], v: [f64; 3]| dot(sub(u, v), sub(u, v)) < 1e-30;
        assert!(
            near(p, [0.3, 0.0, 0.0]) && near(q, [0.3, 0.0, 0.5]),
            "{p:?} {q:?}"
        );
        // End to end along one line: the nearest ends.
        let far = Segment {
            a: [3.0, 0.0, 0.0],
            b: [5.0, 0.0, 0.0],
        };
        assert_eq!(x.closest(&far), (1.0, 0.0));
        // A degenerate segment is a point.
        let dot_seg = Segment {
            a: [0.0, 2.0, 0.0],
            b: [0.0, 2.0, 0.0],
        };
        assert!((x.distance(&dot_seg) - 2.0).abs() < 1e-15);
    }
}
