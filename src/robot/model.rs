//! The robot as a serial chain of six revolute joints, URDF style: each joint has an
//! origin (translation and roll-pitch-yaw from the parent link's frame), an axis in its
//! own frame, position limits and a speed limit. Forward kinematics multiplies the
//! chain out; the flange is the frame of the last link (`link_t` on the MH5).
//!
//! Lengths are millimetres and angles radians throughout the core.
//!
//! The built-in Yaskawa Motoman MH5 takes its numbers from ROS-Industrial's
//! `motoman_mh5_support` description (`mh5_macro.xacro`): joint origins, axes, limits
//! and speeds. The URDF has no acceleration limits; they come from the cell.

use nalgebra::{Matrix3, Rotation3, Unit, Vector3};

/// A pose: position (mm) and orientation (a rotation matrix whose columns are the
/// frame's x, y and z axes in the parent frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    pub p: Vector3<f64>,
    pub r: Matrix3<f64>,
}

impl Pose {
    pub fn identity() -> Pose {
        Pose {
            p: Vector3::zeros(),
            r: Matrix3::identity(),
        }
    }

    /// This pose followed by `other` expressed in this pose's frame.
    pub fn then(&self, other: &Pose) -> Pose {
        Pose {
            p: self.p + self.r * other.p,
            r: self.r * other.r,
        }
    }

    pub fn inverse(&self) -> Pose {
        let rt = self.r.transpose();
        Pose {
            p: -(rt * self.p),
            r: rt,
        }
    }
}

/// Rotation about an axis through the origin (the axis need not be normalised).
pub fn rotation(axis: [f64; 3], angle: f64) -> Matrix3<f64> {
    let a = Vector3::from(axis);
    if a.norm() == 0.0 {
        return Matrix3::identity();
    }
    Rotation3::from_axis_angle(&Unit::new_normalize(a), angle).into_inner()
}

/// URDF's roll-pitch-yaw: fixed-axis rotations about x, then y, then z
/// (R = Rz(yaw) · Ry(pitch) · Rx(roll)). Yaskawa's Rx, Ry, Rz use the same order.
pub fn rpy(roll: f64, pitch: f64, yaw: f64) -> Matrix3<f64> {
    rotation([0.0, 0.0, 1.0], yaw)
        * rotation([0.0, 1.0, 0.0], pitch)
        * rotation([1.0, 0.0, 0.0], roll)
}

/// The roll, pitch and yaw of a rotation (the inverse of [`rpy`]); pitch in
/// [−π/2, π/2]. At pitch ±π/2 roll is taken as 0.
pub fn to_rpy(r: &Matrix3<f64>) -> [f64; 3] {
    let pitch = (-r[(2, 0)]).clamp(-1.0, 1.0).asin();
    if r[(2, 0)].abs() > 1.0 - 1e-12 {
        let yaw = (-r[(0, 1)]).atan2(r[(1, 1)]);
        return [0.0, pitch, yaw];
    }
    let roll = r[(2, 1)].atan2(r[(2, 2)]);
    let yaw = r[(1, 0)].atan2(r[(0, 0)]);
    [roll, pitch, yaw]
}

/// One revolute joint.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// ROS-Industrial's name: `joint_s` … `joint_t` on the MH5.
    pub name: String,
    /// Origin in the parent link's frame: translation (mm) and roll, pitch, yaw (rad).
    pub origin_mm: [f64; 3],
    pub origin_rpy: [f64; 3],
    /// Rotation axis in the joint's frame.
    pub axis: [f64; 3],
    pub lower: f64,
    pub upper: f64,
    /// Largest speed (rad/s).
    pub speed: f64,
}

impl Joint {
    /// Whether `q` is inside the limits (with a tolerance for rounding).
    pub fn allows(&self, q: f64) -> bool {
        q >= self.lower - 1e-9 && q <= self.upper + 1e-9
    }
}

/// A six-axis serial arm.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    /// `mh5`, or the URDF's robot name.
    pub name: String,
    pub joints: Vec<Joint>,
}

/// One joint as the URDF gives it: origin xyz (m), axis, lower and upper limit (rad),
/// speed (rad/s).
type JointRow = ([f64; 3], [f64; 3], f64, f64, f64);

/// The joint names a six-axis Motoman has in ROS-Industrial.
pub const MH5_JOINTS: [&str; 6] = [
    "joint_s", "joint_l", "joint_u", "joint_r", "joint_b", "joint_t",
];

impl Robot {
    /// The Yaskawa Motoman MH5 (ROS-Industrial `motoman_mh5_support`).
    // T's limits are the URDF's ±6.2831, just inside ±2π: kept as written.
    #[allow(clippy::approx_constant)]
    pub fn mh5() -> Robot {
        let table: [JointRow; 6] = [
            ([0.0, 0.0, 0.199], [0.0, 0.0, 1.0], -2.9671, 2.9671, 2.96),
            ([0.088, 0.0, 0.131], [0.0, 1.0, 0.0], -1.1345, 2.6180, 2.96),
            ([0.0, 0.0, 0.310], [0.0, -1.0, 0.0], -1.0122, 3.2218, 2.96),
            (
                [0.0715, 0.0, 0.0399],
                [-1.0, 0.0, 0.0],
                -3.3161,
                3.3161,
                3.48,
            ),
            ([0.2335, 0.0, 0.0], [0.0, -1.0, 0.0], -2.1817, 2.1817, 3.48),
            ([0.0865, 0.0, 0.0], [-1.0, 0.0, 0.0], -6.2831, 6.2831, 6.97),
        ];
        Robot {
            name: "mh5".into(),
            joints: table
                .iter()
                .zip(MH5_JOINTS)
                .map(|(&(xyz, axis, lower, upper, speed), name)| Joint {
                    name: name.into(),
                    origin_mm: xyz.map(|v| v * 1000.0),
                    origin_rpy: [0.0; 3],
                    axis,
                    lower,
                    upper,
                    speed,
                })
                .collect(),
        }
    }

    /// The frame of every link after joint k (k = 0..6), in the base frame; the last
    /// is the flange.
    pub fn frames(&self, q: &[f64; 6]) -> [Pose; 6] {
        let mut t = Pose::identity();
        let mut out = [Pose::identity(); 6];
        for (k, (j, &qk)) in self.joints.iter().zip(q).enumerate() {
            let origin = Pose {
                p: Vector3::from(j.origin_mm),
                r: rpy(j.origin_rpy[0], j.origin_rpy[1], j.origin_rpy[2]) * rotation(j.axis, qk),
            };
            t = t.then(&origin);
            out[k] = t;
        }
        out
    }

    /// The flange pose (link_t) in the base frame.
    pub fn flange(&self, q: &[f64; 6]) -> Pose {
        self.frames(q)[5]
    }

    /// Whether every joint is inside its limits; otherwise the first that is not.
    pub fn outside_limits(&self, q: &[f64; 6]) -> Option<usize> {
        (0..6).find(|&k| !self.joints[k].allows(q[k]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Vector3<f64>, b: [f64; 3], tol: f64) {
        assert!((a - Vector3::from(b)).norm() < tol, "{a:?} vs {b:?}");
    }

    /// At all zeros the MH5's flange is at (479.5, 0, 679.9) mm: 88 + 71.5 + 233.5 + 86.5
    /// forward, 199 + 131 + 310 + 39.9 up, its axes those of the base.
    #[test]
    fn the_mh5_flange_at_zero_is_where_the_urdf_puts_it() {
        let f = Robot::mh5().flange(&[0.0; 6]);
        close(f.p, [479.5, 0.0, 679.9], 1e-9);
        assert!((f.r - Matrix3::identity()).norm() < 1e-12);
    }

    /// Hand-worked poses: S at +90° swings the arm to +y; L at +90° (axis +y) tips
    /// the upper arm forward, so the elbow is 310 mm ahead of the shoulder; U at +90°
    /// (axis −y) lifts the forearm; B at −90° (axis −y) points the flange down.
    #[test]
    fn hand_worked_poses() {
        let r = Robot::mh5();
        let h = std::f64::consts::FRAC_PI_2;
        close(
            r.flange(&[h, 0.0, 0.0, 0.0, 0.0, 0.0]).p,
            [0.0, 479.5, 679.9],
            1e-9,
        );
        // L +90° (Ry(90°): x → −z, z → +x): the elbow is at (88 + 310, 330); the forearm's
        // 305 mm turn downward and its 39.9 mm forward, the flange 86.5 mm further down.
        close(
            r.flange(&[0.0, h, 0.0, 0.0, 0.0, 0.0]).p,
            [437.9, 0.0, -61.5],
            1e-9,
        );
        // U +90° (axis −y) lifts the forearm: x → +z, z → −x.
        close(
            r.flange(&[0.0, 0.0, h, 0.0, 0.0, 0.0]).p,
            [88.0 - 39.9, 0.0, 640.0 + 391.5],
            1e-9,
        );
        // B −90° (axis −y): the flange's x axis turns from +x to −z.
        let f = r.flange(&[0.0, 0.0, 0.0, 0.0, -h, 0.0]);
        close(f.p, [393.0, 0.0, 679.9 - 86.5], 1e-9);
        close(f.r.column(0).into(), [0.0, 0.0, -1.0], 1e-12);
        // T turns about the flange's own x axis: the position does not change.
        close(
            r.flange(&[0.0, 0.0, 0.0, 0.0, 0.0, 1.0]).p,
            [479.5, 0.0, 679.9],
            1e-9,
        );
    }

    #[test]
    fn rpy_round_trips() {
        for &(a, b, c) in &[(0.1, 0.2, 0.3), (-2.0, 1.0, 3.0), (3.0, -1.5, -0.5)] {
            let back = to_rpy(&rpy(a, b, c));
            assert!((rpy(back[0], back[1], back[2]) - rpy(a, b, c)).norm() < 1e-12);
        }
    }
}
