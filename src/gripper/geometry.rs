//! Closest points for the hand's contacts in 3D: each link is a capsule (a segment
//! swept by a ball of the link's radius), so link–link contact is a question about
//! two segments, and a link against a sphere one about a segment and a point.
//! A capsule pair touches when its segments come closer than the sum of the radii;
//! the contact normal is along the line between the closest points.

/// A segment from `a` to `b`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    pub a: [f64; 3],
    pub b: [f64; 3],
}

fn sub(p: [f64; 3], q: [f64; 3]) -> [f64; 3] {
    [p[0] - q[0], p[1] - q[1], p[2] - q[2]]
}

fn dot(p: [f64; 3], q: [f64; 3]) -> f64 {
    p[0] * q[0] + p[1] * q[1] + p[2] * q[2]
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

/// How far two capsules overlap (m, positive when they do), with the closest points
/// of their axes: the contact of two links.
pub fn capsule_overlap(p: &Segment, rp: f64, q: &Segment, rq: f64) -> (f64, [f64; 3], [f64; 3]) {
    let (s, t) = p.closest(q);
    let (x, y) = (p.at(s), q.at(t));
    let v = sub(x, y);
    (rp + rq - dot(v, v).sqrt(), x, y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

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
        let (depth, p, q) = capsule_overlap(&x, 0.3, &y, 0.3);
        assert!((depth - 0.1).abs() < 1e-15);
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
