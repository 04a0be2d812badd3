//! How joint angles are found for a flange pose: the closed form ([`super::ik`]) for
//! arms of its shape, and otherwise damped least squares.
//!
//! The numerical solver starts from each branch of the closed form of the nearest arm
//! of that shape (the arm with its joint origins' rotations and off-plane offsets
//! dropped, its axes snapped to the shape's), and from the seed; it iterates
//! Δq = Jᵀ(JJᵀ + λ²I)⁻¹e on the pose error e (position in mm, orientation in rad
//! weighted by 100 mm), at most 200 times, and keeps what converges to 1e-6 mm and
//! 1e-9 rad. A solution is labelled with the configuration of the branch it started
//! from; on a path, each point starts from the last, so the label follows the path.

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

use super::ik::{nearest_inside, Config, Geometry, Solution, Unreachable};
use super::model::{Pose, Robot};

/// The joint-angle solver for one arm.
#[derive(Debug, Clone)]
pub enum Solver {
    Closed(Geometry),
    /// The arm's nearest closed-form shape, for seeds, when there is one.
    Numeric(Option<(Robot, Geometry)>),
}

const ROTATION_WEIGHT_MM: f64 = 100.0;
const MAX_ITERATIONS: usize = 200;

/// The axis-angle vector of a rotation (its log). The angle is atan2 of the
/// rotation's sine and cosine, which keeps every digit near 0 where acos of the
/// cosine alone loses half of them; near a half-turn, where the sine vanishes,
/// nalgebra's eigen-axis is used.
fn log(r: &Matrix3<f64>) -> Vector3<f64> {
    let v = Vector3::new(
        r[(2, 1)] - r[(1, 2)],
        r[(0, 2)] - r[(2, 0)],
        r[(1, 0)] - r[(0, 1)],
    );
    let sin = v.norm() / 2.0;
    let angle = sin.atan2((r.trace() - 1.0) / 2.0);
    if angle > std::f64::consts::PI - 1e-3 {
        return nalgebra::Rotation3::from_matrix_unchecked(*r).scaled_axis();
    }
    if sin < 1e-300 {
        return Vector3::zeros();
    }
    v * (angle / (2.0 * sin))
}

impl Solver {
    /// The closed form when the arm has its shape; damped least squares otherwise.
    pub fn of(robot: &Robot) -> Solver {
        match Geometry::of(robot) {
            Ok(g) => Solver::Closed(g),
            Err(_) => {
                let mut near = robot.clone();
                let axes = [2usize, 1, 1, 0, 1, 0];
                let zero: [&[usize]; 6] = [&[0, 1], &[1], &[1], &[1], &[1, 2], &[1, 2]];
                for (k, j) in near.joints.iter_mut().enumerate() {
                    j.origin_rpy = [0.0; 3];
                    let sign = if j.axis[axes[k]] < 0.0 { -1.0 } else { 1.0 };
                    j.axis = [0.0; 3];
                    j.axis[axes[k]] = sign;
                    for &i in zero[k] {
                        j.origin_mm[i] = 0.0;
                    }
                }
                Solver::Numeric(Geometry::of(&near).ok().map(|g| (near, g)))
            }
        }
    }

    /// How robot.json names the method.
    pub fn name(&self) -> &'static str {
        match self {
            Solver::Closed(_) => "closed form",
            Solver::Numeric(_) => "numerical (damped least squares; the wrist is not spherical)",
        }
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
        match self {
            Solver::Closed(g) => g.solve(robot, flange, seed),
            Solver::Numeric(near) => {
                let mut starts: Vec<([f64; 6], Config)> = Vec::new();
                if let Some((nr, g)) = near {
                    if let Ok(sols) = g.solve(nr, flange, seed) {
                        starts.extend(sols.iter().map(|s| (s.q, s.config)));
                    }
                }
                starts.push((*seed, default_config()));
                let mut found: Vec<Solution> = Vec::new();
                let mut nearest = f64::INFINITY;
                let mut limit: Option<Unreachable> = None;
                for (start, config) in starts {
                    match dls(robot, flange, &start, seed) {
                        Ok(q) => {
                            if !found
                                .iter()
                                .any(|s| s.q.iter().zip(&q).all(|(a, b)| (a - b).abs() < 1e-7))
                            {
                                found.push(Solution { q, config });
                            }
                        }
                        Err(Failure::Limit(u)) => limit = limit.or(Some(u)),
                        Err(Failure::Far(d)) => nearest = nearest.min(d),
                    }
                }
                if !found.is_empty() {
                    return Ok(found);
                }
                Err(limit.unwrap_or(Unreachable::NoSolution { error_mm: nearest }))
            }
        }
    }

    /// The solution that continues a path in configuration `config`.
    ///
    /// # Errors
    /// Why there is none.
    pub fn solve_in(
        &self,
        robot: &Robot,
        flange: &Pose,
        seed: &[f64; 6],
        config: Config,
    ) -> Result<Solution, Unreachable> {
        match self {
            Solver::Closed(g) => g.solve_in(robot, flange, seed, config),
            Solver::Numeric(_) => match dls(robot, flange, seed, seed) {
                Ok(q) => Ok(Solution { q, config }),
                Err(Failure::Limit(u)) => Err(u),
                Err(Failure::Far(d)) => Err(Unreachable::NoSolution { error_mm: d }),
            },
        }
    }

    /// |sin| of the wrist's bend (joint 5), and the wrist centre's distance from joint
    /// 1's axis (mm): the closeness to the wrist's and the shoulder's singularities.
    pub fn conditioning(&self, robot: &Robot, q: &[f64; 6]) -> (f64, f64) {
        match self {
            Solver::Closed(g) => {
                let (w, _, s) = g.conditioning(q);
                (w, s)
            }
            Solver::Numeric(_) => {
                let f = robot.frames(q);
                let axis = f[0].r * Vector3::from(robot.joints[0].axis);
                let d = f[4].p - f[0].p;
                let off = (d - axis * d.dot(&axis)).norm();
                (q[4].sin().abs(), off)
            }
        }
    }
}

fn default_config() -> Config {
    Config {
        front: true,
        elbow_plus: true,
        wrist_plus: true,
    }
}

enum Failure {
    Limit(Unreachable),
    /// Did not converge; the nearest it came (mm, with rotation weighted).
    Far(f64),
}

/// Damped least squares from `start`; the result wrapped to the equivalents nearest
/// `seed` inside the limits.
fn dls(
    robot: &Robot,
    target: &Pose,
    start: &[f64; 6],
    seed: &[f64; 6],
) -> Result<[f64; 6], Failure> {
    let mut q = *start;
    let mut lambda = 1.0;
    let error = |q: &[f64; 6]| -> Vector6<f64> {
        let f = robot.flange(q);
        let p = target.p - f.p;
        let r = log(&(target.r * f.r.transpose())) * ROTATION_WEIGHT_MM;
        Vector6::new(p.x, p.y, p.z, r.x, r.y, r.z)
    };
    let mut e = error(&q);
    for _ in 0..MAX_ITERATIONS {
        let pos = Vector3::new(e[0], e[1], e[2]).norm();
        let rot = Vector3::new(e[3], e[4], e[5]).norm() / ROTATION_WEIGHT_MM;
        if pos < 1e-7 && rot < 1e-10 {
            break;
        }
        let frames = robot.frames(&q);
        let end = frames[5].p;
        let mut j = Matrix6::zeros();
        for k in 0..6 {
            let a = frames[k].r * Vector3::from(robot.joints[k].axis);
            let v = a.cross(&(end - frames[k].p));
            let w = a * ROTATION_WEIGHT_MM;
            for i in 0..3 {
                j[(i, k)] = v[i];
                j[(i + 3, k)] = w[i];
            }
        }
        let jjt = j * j.transpose() + Matrix6::identity() * (lambda * lambda);
        let Some(step) = jjt.lu().solve(&e).map(|x| j.transpose() * x) else {
            break;
        };
        let trial: [f64; 6] = std::array::from_fn(|k| q[k] + step[k]);
        let e2 = error(&trial);
        if e2.norm() < e.norm() {
            q = trial;
            e = e2;
            lambda = (lambda * 0.3).max(1e-9);
        } else {
            lambda = (lambda * 4.0).min(1e6);
        }
    }
    let pos = Vector3::new(e[0], e[1], e[2]).norm();
    let rot = Vector3::new(e[3], e[4], e[5]).norm() / ROTATION_WEIGHT_MM;
    if pos > 1e-6 || rot > 1e-9 {
        return Err(Failure::Far(e.norm()));
    }
    let mut out = [0.0; 6];
    for k in 0..6 {
        let j = &robot.joints[k];
        out[k] = nearest_inside(robot, k, q[k], seed[k]).map_err(|(value, _)| {
            Failure::Limit(Unreachable::Limit {
                joint: k,
                value,
                lower: j.lower,
                upper: j.upper,
            })
        })?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// An MH5 whose wrist is 10 mm off its axis (T's origin moved sideways): no closed
    /// form, so damped least squares, which must reproduce random poses from the branches
    /// of the nearest spherical-wrist arm.
    #[test]
    fn damped_least_squares_solves_an_arm_without_a_spherical_wrist() {
        let mut robot = Robot::mh5();
        robot.joints[5].origin_mm[1] = 10.0;
        let solver = Solver::of(&robot);
        assert!(matches!(solver, Solver::Numeric(Some(_))));
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut solved = 0;
        for _ in 0..300 {
            let q: [f64; 6] = std::array::from_fn(|k| {
                let j = &robot.joints[k];
                rng.gen_range(j.lower * 0.8..j.upper * 0.8)
            });
            let pose = robot.flange(&q);
            let seed = [0.0, 0.3, 0.0, 0.0, -0.8, 0.0];
            if let Ok(sols) = solver.solve(&robot, &pose, &seed) {
                solved += 1;
                for s in sols {
                    let back = robot.flange(&s.q);
                    assert!((back.p - pose.p).norm() < 1e-6);
                    assert!(log(&(back.r.transpose() * pose.r)).norm() < 1e-9);
                }
            }
            // Seeded at the answer, it finds the answer.
            let s = solver
                .solve_in(&robot, &pose, &q, default_config())
                .unwrap();
            assert!((robot.flange(&s.q).p - pose.p).norm() < 1e-6);
        }
        assert!(solved > 270, "{solved} of 300");
    }
}
