//! The hand in three dimensions: a palm frame and three fingers, each closing in its
//! own plane (Fig. 15a). The finger in its plane is the planar model of [`super::model`]
//! unchanged; this module places that plane in the palm.
//!
//! Palm frame: z is the palm's normal, pointing to where the object sits; x and y lie
//! in the palm. A finger is mounted at a base point on the palm. Its knuckle stands
//! along z; its closing plane contains z and the closing direction
//! h = (cos ψ, sin ψ, 0), ψ = heading + spread: the heading is where the finger faces
//! at rest, and the spread is the position-controlled base joint that turns the
//! closing plane about z through the base (the opposing fingers' pre-shape).
//!
//! The finger's planar frame maps to the palm as x_f = z and y_f = h, so a point (a, b)
//! of the finger's plane is base + a·z + b·h, and the finger's joints turn about
//! z × h. With q2 = q3 = 0 the finger points straight out of the palm; positive
//! angles curl it towards h.

use super::model::{Finger, Trig};

/// Where and how a finger sits on the palm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mount {
    /// The knuckle's foot in the palm frame (m).
    pub base: [f64; 3],
    /// The closing direction at zero spread, as an angle about the palm normal (rad).
    pub heading: f64,
}

/// A finger's configuration: the spread (base joint, rad) and the middle and distal
/// joint angles q2, q3 (rad) of the planar model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    pub spread: f64,
    pub q: [f64; 2],
}

/// The palm-frame points of one finger: the knuckle's foot, the middle joint, the
/// distal joint and the fingertip.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chain {
    pub base: [f64; 3],
    pub middle_joint: [f64; 3],
    pub distal_joint: [f64; 3],
    pub tip: [f64; 3],
    /// The closing direction h and the joint axis z × h.
    pub closing: [f64; 3],
    pub axis: [f64; 3],
}

impl Mount {
    /// The closing direction h for a spread.
    pub fn closing(&self, spread: f64) -> [f64; 3] {
        let (s, c) = (self.heading + spread).sin_cos();
        [c, s, 0.0]
    }

    /// A point (a, b) of the finger's plane, in the palm frame.
    pub fn to_palm(&self, spread: f64, p: [f64; 2]) -> [f64; 3] {
        self.place(self.closing(spread), p)
    }

    /// A point (a, b) of the plane whose closing direction is `h`, in the palm frame.
    fn place(&self, h: [f64; 3], p: [f64; 2]) -> [f64; 3] {
        [
            self.base[0] + p[1] * h[0],
            self.base[1] + p[1] * h[1],
            self.base[2] + p[0],
        ]
    }

    /// Forward kinematics of the finger in the palm.
    pub fn chain(&self, finger: &Finger, pose: Pose) -> Chain {
        let [q2, q3] = pose.q;
        self.chain_at(finger, self.closing(pose.spread), &Trig::new(q2, q3))
    }

    /// Forward kinematics for the closing direction `h` of a spread and the joint
    /// angles' sines and cosines `t`, which the finger's dynamics share: a hand's
    /// step would otherwise take a third of its time in `sin_cos`.
    pub fn chain_at(&self, finger: &Finger, h: [f64; 3], t: &Trig) -> Chain {
        let [l1, l2, l3] = finger.lengths;
        let j2 = [l1, 0.0];
        let j3 = [l1 + l2 * t.c2, l2 * t.s2];
        let tip = [j3[0] + l3 * t.c23, j3[1] + l3 * t.s23];
        Chain {
            base: self.base,
            middle_joint: self.place(h, j2),
            distal_joint: self.place(h, j3),
            tip: self.place(h, tip),
            closing: h,
            // z × h = (−h_y, h_x, 0).
            axis: [-h[1], h[0], 0.0],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
        (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt()
    }

    #[test]
    fn links_keep_their_lengths_and_the_finger_stays_in_its_plane() {
        let finger = Finger::default();
        let mount = Mount {
            base: [0.01, -0.02, 0.003],
            heading: 1.1,
        };
        for (spread, q2, q3) in [(0.0, 0.0, 0.0), (0.3, 0.7, 0.4), (-0.5, 1.2, 1.4)] {
            let c = mount.chain(
                &finger,
                Pose {
                    spread,
                    q: [q2, q3],
                },
            );
            let [l1, l2, l3] = finger.lengths;
            assert!((dist(c.base, c.middle_joint) - l1).abs() < 1e-15);
            assert!((dist(c.middle_joint, c.distal_joint) - l2).abs() < 1e-15);
            assert!((dist(c.distal_joint, c.tip) - l3).abs() < 1e-15);
            // Every point lies in the plane through the base normal to the axis.
            for p in [c.middle_joint, c.distal_joint, c.tip] {
                let along: f64 = (0..3).map(|k| (p[k] - c.base[k]) * c.axis[k]).sum();
                assert!(along.abs() < 1e-15);
            }
            // The planar model's own joints, mapped into the palm.
            let (_, j3, tip) = crate::gripper::model::Dynamics::new(&finger)
                .joints(&crate::gripper::model::Trig::new(q2, q3));
            assert!(dist(c.distal_joint, mount.to_palm(spread, j3)) < 1e-15);
            assert!(dist(c.tip, mount.to_palm(spread, tip)) < 1e-15);
            // Curling moves the tip towards h.
            let towards: f64 = (0..3).map(|k| (c.tip[k] - c.base[k]) * c.closing[k]).sum();
            assert!(towards >= -1e-15 && (q2 == 0.0 || towards > 0.0));
        }
    }
}
