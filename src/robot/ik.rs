//! Analytic inverse kinematics for six-axis arms with an ortho-parallel base and a
//! spherical wrist (the MH5's shape, and most small industrial arms'): joint 1 turns
//! about the vertical, joints 2 and 3 about parallel horizontal axes, and joints 4–6
//! meet in the wrist centre.
//!
//! Written here rather than taken from a crate: the arm is given as URDF joint origins,
//! and deriving the few lengths the closed form needs straight from those origins
//! keeps one model for forward and inverse kinematics, with no parameter convention to
//! translate (OPW's a1, a2, b, c1–c4 and their sign rules).
//!
//! With θk = sk·qk (sk the sign of joint k's axis), the flange is
//! R = Rz(θ1)·Ry(θ2 + θ3)·Rx(θ4)·Ry(θ5)·Rx(θ6). The wrist centre is the flange less
//! the last offset along the flange's x axis; it fixes θ1 (front or back), θ3 (two
//! elbows, by the law of cosines in the arm's plane) and θ2; the rest of R fixes the
//! wrist's X-Y-X angles (flipped or not). That is up to 8 branches.
//!
//! Angles are returned as the 2π-equivalent nearest a seed that lies inside the limits,
//! so that a path keeps turning the way it was turning.

use std::f64::consts::{PI, TAU};

use nalgebra::{Matrix3, Vector3};

use super::model::{Pose, Robot};

/// The lengths of an arm of this shape (mm), read from its joint origins.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geometry {
    /// Axis signs (+1 or −1) of the six joints along z, y, y, x, y, x.
    pub sign: [f64; 6],
    /// Height of joint 1's origin above the base.
    pub base_z: f64,
    /// The shoulder (joint 2's axis) in the arm's plane: forward and up from joint 1.
    pub shoulder: [f64; 2],
    /// Upper arm: shoulder to elbow, in the arm's plane at θ2 = 0.
    pub upper: [f64; 2],
    /// Forearm: elbow to wrist centre at θ3 = 0.
    pub fore: [f64; 2],
    /// Wrist centre to flange, along the flange's x axis.
    pub flange: f64,
}

/// Which of the up to 8 closed-form solutions a joint vector is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Config {
    /// The wrist centre in front of joint 1 (θ1 towards it), not behind.
    pub front: bool,
    /// The + root of the elbow's law of cosines.
    pub elbow_plus: bool,
    /// θ5 > 0.
    pub wrist_plus: bool,
}

/// One inverse-kinematics solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Solution {
    pub q: [f64; 6],
    pub config: Config,
}

/// Why a pose has no solution inside the limits.
#[derive(Debug, Clone, PartialEq)]
pub enum Unreachable {
    /// The wrist centre is farther from the shoulder than the arm reaches.
    TooFar { distance_mm: f64, reach_mm: f64 },
    /// Nearer to the shoulder than the folded arm allows.
    TooNear { distance_mm: f64, nearest_mm: f64 },
    /// Every branch puts a joint past its limits; the one nearest inside is named.
    Limit {
        joint: usize,
        value: f64,
        lower: f64,
        upper: f64,
    },
    /// The numerical solver found no joint angles; the nearest it came (mm, with
    /// rotation weighted 100 mm per radian).
    NoSolution { error_mm: f64 },
}

/// Why an arm is not of the shape the closed form solves.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ShapeError {
    #[error("{0} joints; a six-axis arm is needed")]
    JointCount(usize),
    /// `joint` counts from 1.
    #[error(
        "joint {joint} ({name}): {why}; the closed-form solver needs joint 1 about z, joints 2 \
         and 3 about parallel y axes and a spherical wrist (x, y, x)"
    )]
    Joint {
        joint: usize,
        name: String,
        why: &'static str,
    },
}

impl Geometry {
    /// The geometry of an arm of the supported shape.
    ///
    /// # Errors
    /// Names the first joint whose origin or axis does not fit the shape.
    pub fn of(robot: &Robot) -> Result<Geometry, ShapeError> {
        if robot.joints.len() != 6 {
            return Err(ShapeError::JointCount(robot.joints.len()));
        }
        // (axis index, which origin coordinates must be zero)
        let shape: [(usize, &[usize]); 6] = [
            (2, &[0, 1]),
            (1, &[1]),
            (1, &[1]),
            (0, &[1]),
            (1, &[1, 2]),
            (0, &[1, 2]),
        ];
        let mut sign = [0.0; 6];
        for (k, (j, &(axis, zero))) in robot.joints.iter().zip(&shape).enumerate() {
            let along = j.axis[axis];
            let norm = j.axis.iter().map(|v| v * v).sum::<f64>().sqrt();
            let why = if j.origin_rpy.iter().any(|&v| v.abs() > 1e-12) {
                Some("its origin is rotated")
            } else if (along.abs() - norm).abs() > 1e-9 || norm == 0.0 {
                Some("its axis is not along the expected direction")
            } else if zero.iter().any(|&i| j.origin_mm[i].abs() > 1e-9) {
                Some("its origin is off the arm's plane or the wrist's axis")
            } else {
                None
            };
            if let Some(why) = why {
                return Err(ShapeError::Joint {
                    joint: k + 1,
                    name: j.name.clone(),
                    why,
                });
            }
            sign[k] = along.signum();
        }
        let o = |k: usize| robot.joints[k].origin_mm;
        Ok(Geometry {
            sign,
            base_z: o(0)[2],
            shoulder: [o(1)[0], o(1)[2]],
            upper: [o(2)[0], o(2)[2]],
            fore: [o(3)[0] + o(4)[0], o(3)[2]],
            flange: o(5)[0],
        })
    }

    /// The longest distance from the shoulder to the wrist centre.
    pub fn reach(&self) -> f64 {
        norm2(self.upper) + norm2(self.fore)
    }

    /// The wrist centre of a flange pose.
    pub fn wrist_centre(&self, flange: &Pose) -> Vector3<f64> {
        flange.p - self.flange * flange.r.column(0)
    }

    /// The geometric angles θk = sk·qk.
    fn theta(&self, q: &[f64; 6]) -> [f64; 6] {
        std::array::from_fn(|k| self.sign[k] * q[k])
    }

    /// How far the wrist is from its singularity (|sin θ5|) and the elbow from being
    /// stretched or folded (|sin| of the elbow's angle), and the wrist centre's
    /// distance from joint 1's axis (mm).
    pub fn conditioning(&self, q: &[f64; 6]) -> (f64, f64, f64) {
        let th = self.theta(q);
        let [ux, uz] = self.upper;
        let [fx, fz] = self.fore;
        let phi = (ux * fz - uz * fx).atan2(ux * fx + uz * fz);
        let elbow = (th[2] - phi).sin().abs();
        // The wrist centre's radius: shoulder + upper + forearm in the arm's plane.
        let (s2, c2) = th[1].sin_cos();
        let (s23, c23) = (th[1] + th[2]).sin_cos();
        let x = self.shoulder[0] + ux * c2 + uz * s2 + fx * c23 + fz * s23;
        (th[4].sin().abs(), elbow, x.abs())
    }

    /// Every solution inside the limits, each angle the equivalent nearest `seed`.
    ///
    /// # Errors
    /// Why there is none.
    pub fn solve(
        &self,
        robot: &Robot,
        flange: &Pose,
        seed: &[f64; 6],
    ) -> Result<Vec<Solution>, Unreachable> {
        let b = self.branches(robot, flange, seed);
        if !b.found.is_empty() {
            return Ok(b.found);
        }
        Err(b
            .rejected
            .into_iter()
            .min_by(|x, y| x.2.total_cmp(&y.2))
            .map_or_else(|| self.out_of_reach(b.distance), |(_, why, _)| why))
    }

    /// The solution of one configuration, for following a path without leaving it.
    ///
    /// # Errors
    /// Why that configuration has no solution: out of reach, or a joint past its limit.
    pub fn solve_in(
        &self,
        robot: &Robot,
        flange: &Pose,
        seed: &[f64; 6],
        config: Config,
    ) -> Result<Solution, Unreachable> {
        let b = self.branches(robot, flange, seed);
        if let Some(s) = b.found.iter().find(|s| s.config == config) {
            return Ok(*s);
        }
        if let Some((_, why, _)) = b.rejected.into_iter().find(|r| r.0 == config) {
            return Err(why);
        }
        Err(self.out_of_reach(b.distance))
    }

    fn out_of_reach(&self, distance: f64) -> Unreachable {
        let (lu, lf) = (norm2(self.upper), norm2(self.fore));
        if distance > self.reach() {
            Unreachable::TooFar {
                distance_mm: distance,
                reach_mm: self.reach(),
            }
        } else {
            Unreachable::TooNear {
                distance_mm: distance,
                nearest_mm: (lu - lf).abs(),
            }
        }
    }

    /// The closed-form branches: those inside the limits, and those that are not with
    /// the joint that is past its limit and by how much.
    fn branches(&self, robot: &Robot, flange: &Pose, seed: &[f64; 6]) -> Branches {
        let w = self.wrist_centre(flange);
        let wz = w.z - self.base_z;
        let rho = w.x.hypot(w.y);
        let [ux, uz] = self.upper;
        let [fx, fz] = self.fore;
        let (lu, lf) = (norm2(self.upper), norm2(self.fore));
        let phi = (ux * fz - uz * fx).atan2(ux * fx + uz * fz);
        let seed_th = self.theta(seed);
        let mut out = Branches {
            found: Vec::with_capacity(8),
            rejected: Vec::new(),
            distance: f64::NAN,
        };
        for front in [true, false] {
            let (t1, r) = if rho < 1e-9 {
                // On joint 1's axis: any θ1 does; keep the seed's.
                (seed_th[0], if front { rho } else { -rho })
            } else if front {
                (w.y.atan2(w.x), rho)
            } else {
                (w.y.atan2(w.x) + PI, -rho)
            };
            let p = [r - self.shoulder[0], wz - self.shoulder[1]];
            let d2 = p[0] * p[0] + p[1] * p[1];
            if front {
                out.distance = d2.sqrt();
            }
            let k = (d2 - lu * lu - lf * lf) / (2.0 * lu * lf);
            if !(-1.0 - 1e-12..=1.0 + 1e-12).contains(&k) {
                continue;
            }
            let a = k.clamp(-1.0, 1.0).acos();
            for elbow_plus in [true, false] {
                let t3 = if elbow_plus { phi + a } else { phi - a };
                let (s3, c3) = t3.sin_cos();
                let v = [ux + fx * c3 + fz * s3, uz - fx * s3 + fz * c3];
                let t2 = p[0].atan2(p[1]) - v[0].atan2(v[1]);
                let r03 = rot_z(t1) * rot_y(t2 + t3);
                let m = r03.transpose() * flange.r;
                for (wrist_plus, t4, t5, t6) in wrist(&m, seed_th[3]) {
                    let th = [t1, t2, t3, t4, t5, t6];
                    let config = Config {
                        front,
                        elbow_plus,
                        wrist_plus,
                    };
                    let mut q = [0.0; 6];
                    let mut bad = None;
                    for j in 0..6 {
                        match nearest_inside(robot, j, self.sign[j] * th[j], seed[j]) {
                            Ok(v) => q[j] = v,
                            Err(over) => {
                                bad = Some((j, over));
                                break;
                            }
                        }
                    }
                    match bad {
                        None => {
                            if !out.found.iter().any(|s| same(&s.q, &q)) {
                                out.found.push(Solution { q, config });
                            }
                        }
                        Some((j, (value, over))) => {
                            let joint = &robot.joints[j];
                            let why = Unreachable::Limit {
                                joint: j,
                                value,
                                lower: joint.lower,
                                upper: joint.upper,
                            };
                            out.rejected.push((config, why, over));
                        }
                    }
                }
            }
        }
        out
    }
}

/// What [`Geometry::branches`] finds.
struct Branches {
    found: Vec<Solution>,
    rejected: Vec<(Config, Unreachable, f64)>,
    /// The wrist centre's distance from the shoulder, facing it.
    distance: f64,
}

fn norm2(v: [f64; 2]) -> f64 {
    v[0].hypot(v[1])
}

fn same(a: &[f64; 6], b: &[f64; 6]) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-9)
}

fn rot_z(t: f64) -> Matrix3<f64> {
    let (s, c) = t.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

fn rot_y(t: f64) -> Matrix3<f64> {
    let (s, c) = t.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

/// The X-Y-X angles (α, β, γ) with Rx(α)·Ry(β)·Rx(γ) = m: both signs of β, or, at the
/// singularity β = 0 or π where only α ± γ is fixed, the one with α = `seed_alpha`.
fn wrist(m: &Matrix3<f64>, seed_alpha: f64) -> Vec<(bool, f64, f64, f64)> {
    let sb = m[(1, 0)].hypot(m[(2, 0)]);
    if sb < 1e-12 {
        if m[(0, 0)] > 0.0 {
            let sum = m[(2, 1)].atan2(m[(1, 1)]);
            return vec![(true, seed_alpha, 0.0, sum - seed_alpha)];
        }
        let diff = m[(2, 1)].atan2(m[(1, 1)]);
        return vec![(true, seed_alpha, PI, seed_alpha - diff)];
    }
    let b = sb.atan2(m[(0, 0)]);
    let a = m[(1, 0)].atan2(-m[(2, 0)]);
    let g = m[(0, 1)].atan2(m[(0, 2)]);
    vec![(true, a, b, g), (false, a + PI, -b, g + PI)]
}

/// The 2π-equivalent of `q` inside joint `j`'s limits nearest `seed`; or how far the
/// nearest equivalent lies outside (its value and the excess).
pub(crate) fn nearest_inside(
    robot: &Robot,
    j: usize,
    q: f64,
    seed: f64,
) -> Result<f64, (f64, f64)> {
    let joint = &robot.joints[j];
    // The equivalent nearest the seed, then its neighbours one turn either way.
    let base = q + ((seed - q) / TAU).round() * TAU;
    let mut best: Option<f64> = None;
    let mut outside = (base, f64::INFINITY);
    for n in [0.0, -1.0, 1.0, -2.0, 2.0] {
        let c = base + n * TAU;
        if joint.allows(c) {
            if best.is_none_or(|b| (c - seed).abs() < (b - seed).abs()) {
                best = Some(c);
            }
        } else {
            let over = (joint.lower - c).max(c - joint.upper);
            if over < outside.1 {
                outside = (c, over);
            }
        }
    }
    best.ok_or(outside)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The angle of the rotation from `a` to `b`, accurate near 0 (atan2 of the
    /// rotation's sine and cosine, where acos of the cosine alone loses half the digits).
    fn angle_between(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
        let m = a.transpose() * b;
        let v = Vector3::new(
            m[(2, 1)] - m[(1, 2)],
            m[(0, 2)] - m[(2, 0)],
            m[(1, 0)] - m[(0, 1)],
        );
        (v.norm() / 2.0).atan2((m.trace() - 1.0) / 2.0)
    }

    /// The round trip the closed form must pass: for random joint vectors inside the
    /// limits, every solution returned reproduces the flange pose, and the vector that
    /// made the pose is one of them.
    #[test]
    fn every_branch_reproduces_the_pose_and_the_source_is_among_them() {
        let robot = Robot::mh5();
        let g = Geometry::of(&robot).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(22);
        let mut branches = 0;
        for _ in 0..100_000 {
            let q: [f64; 6] = std::array::from_fn(|k| {
                let j = &robot.joints[k];
                rng.gen_range(j.lower..j.upper)
            });
            let pose = robot.flange(&q);
            let sols = g.solve(&robot, &pose, &q).unwrap();
            branches += sols.len();
            for s in &sols {
                let back = robot.flange(&s.q);
                assert!((back.p - pose.p).norm() < 1e-6, "{q:?} → {:?}", s.q);
                assert!(angle_between(&back.r, &pose.r) < 1e-9, "{q:?} → {:?}", s.q);
                assert!(robot.outside_limits(&s.q).is_none());
            }
            let source = sols
                .iter()
                .map(|s| {
                    s.q.iter()
                        .zip(&q)
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0, f64::max)
                })
                .fold(f64::INFINITY, f64::min);
            // Near the wrist's and the elbow's singularities the joint angles are
            // ill-conditioned (a 1e-16 error in the pose moves them by 1e-16 over the
            // sine), so there the source is found to a looser bound.
            let (wrist, elbow, _) = g.conditioning(&q);
            let bound = if wrist.min(elbow) > 1e-2 { 1e-9 } else { 1e-5 };
            assert!(source < bound, "{q:?} not among {sols:?}");
        }
        // Most poses have several branches inside the MH5's wide limits.
        assert!(branches > 200_000, "{branches}");
    }

    #[test]
    fn a_pose_beyond_reach_says_how_far() {
        let robot = Robot::mh5();
        let g = Geometry::of(&robot).unwrap();
        let mut pose = robot.flange(&[0.0; 6]);
        pose.p.x += 300.0;
        match g.solve(&robot, &pose, &[0.0; 6]) {
            Err(Unreachable::TooFar {
                distance_mm,
                reach_mm,
            }) => {
                assert!((reach_mm - (310.0 + 305f64.hypot(39.9))).abs() < 1e-9);
                assert!(distance_mm > reach_mm);
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_rotated_origin_is_refused_with_the_joint_named() {
        let mut robot = Robot::mh5();
        robot.joints[4].origin_rpy[0] = 0.3;
        let e = Geometry::of(&robot).unwrap_err();
        assert!(matches!(&e, ShapeError::Joint { joint: 5, .. }), "{e}");
        assert!(
            e.to_string()
                .starts_with("joint 5 (joint_b): its origin is rotated"),
            "{e}"
        );
    }
}
