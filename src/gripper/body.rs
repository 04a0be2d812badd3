//! The grasped object as a free rigid body (6 DOF) under gravity and contact forces,
//! integrated by classic RK4 like the fingers.
//!
//! State: the centre of mass x, the orientation as a unit quaternion (w, x, y, z), the
//! velocity v and the angular velocity ω, all in the palm frame. Newton–Euler:
//! m v̇ = F + m g, I ω̇ = τ − ω × I ω with I = R I_body Rᵀ, and q̇ = ½ (0, ω) ⊗ q. The
//! quaternion is renormalised after each step (RK4 keeps it unit only to its order).

/// Mass and principal moments of inertia (about the centre of mass, along the body's
/// own axes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Body {
    pub mass: f64,
    pub inertia: [f64; 3],
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyState {
    pub position: [f64; 3],
    pub orientation: [f64; 4],
    pub velocity: [f64; 3],
    pub angular_velocity: [f64; 3],
}

use super::geometry::{cross, dot};

/// A force and a torque about the centre of mass (palm frame).
pub type Load = ([f64; 3], [f64; 3]);

/// The rotation matrix of a unit quaternion; its columns are the body's axes.
pub fn rotation(q: [f64; 4]) -> [[f64; 3]; 3] {
    let [w, x, y, z] = q;
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

/// The body's axes in the palm frame (the columns of its rotation).
pub fn axes(q: [f64; 4]) -> [[f64; 3]; 3] {
    let r = rotation(q);
    [0, 1, 2].map(|j| [r[0][j], r[1][j], r[2][j]])
}

impl Body {
    /// I ω in the palm frame, for the orientation q.
    pub fn angular_momentum(&self, s: &BodyState) -> [f64; 3] {
        let a = axes(s.orientation);
        let mut out = [0.0; 3];
        for (axis, i) in a.iter().zip(self.inertia) {
            let along = i * dot(*axis, s.angular_velocity);
            for k in 0..3 {
                out[k] += along * axis[k];
            }
        }
        out
    }

    /// Kinetic energy plus the potential of gravity g.
    pub fn energy(&self, s: &BodyState, gravity: [f64; 3]) -> f64 {
        let l = self.angular_momentum(s);
        0.5 * self.mass * dot(s.velocity, s.velocity) + 0.5 * dot(l, s.angular_velocity)
            - self.mass * dot(gravity, s.position)
    }

    /// The velocity of the body's material point at `p` (palm frame).
    pub fn point_velocity(s: &BodyState, p: [f64; 3]) -> [f64; 3] {
        let r = [0, 1, 2].map(|k| p[k] - s.position[k]);
        let w = cross(s.angular_velocity, r);
        [0, 1, 2].map(|k| s.velocity[k] + w[k])
    }

    /// The inverse mass (1/kg) of the body's material point at `p` along the
    /// tangent plane of the unit normal `n`: the trace on that plane of
    /// 1/m + [r]ₓᵀ I⁻¹ [r]ₓ, r = p − x. The rotation counts as much as the
    /// translation: a cylinder's surface point has twice the inverse mass of its
    /// centre about its axis.
    pub fn tangent_mobility(&self, s: &BodyState, p: [f64; 3], n: [f64; 3]) -> f64 {
        let r = [0, 1, 2].map(|k| p[k] - s.position[k]);
        let turning: f64 = axes(s.orientation)
            .iter()
            .zip(self.inertia)
            .map(|(e, i)| {
                let u = cross(*e, r);
                (dot(u, u) - dot(n, u).powi(2)) / i
            })
            .sum();
        2.0 / self.mass + turning
    }

    /// The state's time derivative under `load`, as a state-shaped tuple.
    pub fn derivative(&self, s: &BodyState, load: Load, gravity: [f64; 3]) -> BodyState {
        let (force, torque) = load;
        let a = axes(s.orientation);
        let l = self.angular_momentum(s);
        // I ω̇ = τ − ω × L, solved in the body's principal axes.
        let rhs = {
            let g = cross(s.angular_velocity, l);
            [0, 1, 2].map(|k| torque[k] - g[k])
        };
        let mut alpha = [0.0; 3];
        for (axis, i) in a.iter().zip(self.inertia) {
            let along = dot(*axis, rhs) / i;
            for k in 0..3 {
                alpha[k] += along * axis[k];
            }
        }
        let [w, x, y, z] = s.orientation;
        let [p, q, r] = s.angular_velocity;
        BodyState {
            position: s.velocity,
            orientation: [
                0.5 * (-p * x - q * y - r * z),
                0.5 * (p * w + q * z - r * y),
                0.5 * (q * w + r * x - p * z),
                0.5 * (r * w + p * y - q * x),
            ],
            velocity: [0, 1, 2].map(|k| force[k] / self.mass + gravity[k]),
            angular_velocity: alpha,
        }
    }

    /// One RK4 step of `dt` with the load evaluated at every stage.
    pub fn step(
        &self,
        s: &BodyState,
        dt: f64,
        gravity: [f64; 3],
        mut load: impl FnMut(&BodyState) -> Load,
    ) -> BodyState {
        let k1 = self.derivative(s, load(s), gravity);
        let s2 = shifted(s, &k1, dt / 2.0);
        let k2 = self.derivative(&s2, load(&s2), gravity);
        let s3 = shifted(s, &k2, dt / 2.0);
        let k3 = self.derivative(&s3, load(&s3), gravity);
        let s4 = shifted(s, &k3, dt);
        let k4 = self.derivative(&s4, load(&s4), gravity);
        let mix = |f: fn(&BodyState) -> &[f64]| -> Vec<f64> {
            let (a, b, c, d) = (f(&k1), f(&k2), f(&k3), f(&k4));
            (0..a.len())
                .map(|k| dt / 6.0 * (a[k] + 2.0 * b[k] + 2.0 * c[k] + d[k]))
                .collect()
        };
        let (dx, dq, dv, dw) = (
            mix(|s| &s.position),
            mix(|s| &s.orientation),
            mix(|s| &s.velocity),
            mix(|s| &s.angular_velocity),
        );
        let mut q = [0, 1, 2, 3].map(|k| s.orientation[k] + dq[k]);
        let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
        q.iter_mut().for_each(|v| *v /= n);
        BodyState {
            position: [0, 1, 2].map(|k| s.position[k] + dx[k]),
            orientation: q,
            velocity: [0, 1, 2].map(|k| s.velocity[k] + dv[k]),
            angular_velocity: [0, 1, 2].map(|k| s.angular_velocity[k] + dw[k]),
        }
    }
}

/// s + h·d, for a state s and a derivative d (an RK4 stage).
pub fn shifted(s: &BodyState, d: &BodyState, h: f64) -> BodyState {
    BodyState {
        position: [0, 1, 2].map(|k| s.position[k] + h * d.position[k]),
        orientation: [0, 1, 2, 3].map(|k| s.orientation[k] + h * d.orientation[k]),
        velocity: [0, 1, 2].map(|k| s.velocity[k] + h * d.velocity[k]),
        angular_velocity: [0, 1, 2].map(|k| s.angular_velocity[k] + h * d.angular_velocity[k]),
    }
}

/// The unit quaternion of a rotation given by its columns (Shepperd's method).
pub fn quaternion_of(axes: [[f64; 3]; 3]) -> [f64; 4] {
    // r[i][j]: row i, column j; the columns are the axes.
    let r = |i: usize, j: usize| axes[j][i];
    let trace = r(0, 0) + r(1, 1) + r(2, 2);
    let q = if trace > 0.0 {
        let s = 2.0 * (1.0 + trace).sqrt();
        [
            s / 4.0,
            (r(2, 1) - r(1, 2)) / s,
            (r(0, 2) - r(2, 0)) / s,
            (r(1, 0) - r(0, 1)) / s,
        ]
    } else if r(0, 0) > r(1, 1) && r(0, 0) > r(2, 2) {
        let s = 2.0 * (1.0 + r(0, 0) - r(1, 1) - r(2, 2)).sqrt();
        [
            (r(2, 1) - r(1, 2)) / s,
            s / 4.0,
            (r(0, 1) + r(1, 0)) / s,
            (r(0, 2) + r(2, 0)) / s,
        ]
    } else if r(1, 1) > r(2, 2) {
        let s = 2.0 * (1.0 + r(1, 1) - r(0, 0) - r(2, 2)).sqrt();
        [
            (r(0, 2) - r(2, 0)) / s,
            (r(0, 1) + r(1, 0)) / s,
            s / 4.0,
            (r(1, 2) + r(2, 1)) / s,
        ]
    } else {
        let s = 2.0 * (1.0 + r(2, 2) - r(0, 0) - r(1, 1)).sqrt();
        [
            (r(1, 0) - r(0, 1)) / s,
            (r(0, 2) + r(2, 0)) / s,
            (r(1, 2) + r(2, 1)) / s,
            s / 4.0,
        ]
    };
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    q.map(|v| v / n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gripper::friction::ContactLaw;
    use crate::gripper::geometry::{Segment, Shape, Solid};

    const G: [f64; 3] = [0.0, 0.0, -9.81];

    /// The tangent mobility is what Newton–Euler gives: a unit force along each of
    /// two tangents at p, through [`Body::derivative`] at rest, accelerates p along
    /// that tangent by the mobility's two terms.
    #[test]
    fn tangent_mobility_is_the_point_acceleration_of_a_unit_push() {
        let body = Body {
            mass: 0.3,
            inertia: [2e-4, 5e-4, 9e-4],
        };
        let q = [0.1_f64, 0.7, -0.3, 0.2];
        let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
        let s = BodyState {
            orientation: q.map(|v| v / n),
            ..at_rest([0.01, -0.02, 0.05])
        };
        for (p, normal) in [
            ([0.04_f64, -0.02, 0.05], [1.0_f64, 0.0, 0.0]),
            ([0.0, 0.01, 0.02], [0.6, 0.0, -0.8]),
        ] {
            let r = [0, 1, 2].map(|k| p[k] - s.position[k]);
            // Two unit tangents of the normal.
            let a = if normal[0].abs() < 0.9 {
                [1.0, 0.0, 0.0]
            } else {
                [0.0, 1.0, 0.0]
            };
            let t1 = {
                let c = cross(normal, a);
                let l = dot(c, c).sqrt();
                c.map(|v| v / l)
            };
            let t2 = cross(normal, t1);
            let pushed: f64 = [t1, t2]
                .iter()
                .map(|&t| {
                    let d = body.derivative(&s, (t, cross(r, t)), [0.0; 3]);
                    let acc = [0, 1, 2].map(|k| d.velocity[k] + cross(d.angular_velocity, r)[k]);
                    dot(acc, t)
                })
                .sum();
            let m = body.tangent_mobility(&s, p, normal);
            assert!((m - pushed).abs() < 1e-9 * pushed, "{m} vs {pushed}");
            assert!(m > 2.0 / body.mass);
        }
    }

    #[test]
    fn quaternions_round_trip() {
        for q in [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
            [0.5, -0.5, 0.5, 0.5],
            [0.1, 0.7, -0.3, 0.2],
        ] {
            let n = q.iter().map(|v: &f64| v * v).sum::<f64>().sqrt();
            let q = q.map(|v| v / n);
            let back = quaternion_of(axes(q));
            let sign = if back[0] * q[0] + back[1] * q[1] + back[2] * q[2] + back[3] * q[3] < 0.0 {
                -1.0
            } else {
                1.0
            };
            for k in 0..4 {
                assert!((back[k] * sign - q[k]).abs() < 1e-12, "{q:?} {back:?}");
            }
        }
    }

    fn at_rest(position: [f64; 3]) -> BodyState {
        BodyState {
            position,
            orientation: [1.0, 0.0, 0.0, 0.0],
            velocity: [0.0; 3],
            angular_velocity: [0.0; 3],
        }
    }

    #[test]
    fn a_free_object_falls_at_g() {
        let body = Body {
            mass: 0.2,
            inertia: [1e-4, 2e-4, 3e-4],
        };
        let mut s = at_rest([0.0, 0.0, 0.1]);
        s.velocity = [0.3, 0.0, 0.5];
        let (s0, dt) = (s, 1e-3);
        for _ in 0..500 {
            s = body.step(&s, dt, G, |_| ([0.0; 3], [0.0; 3]));
        }
        // RK4 integrates a quadratic exactly.
        let t = 0.5;
        for (k, g) in G.iter().enumerate() {
            let expected = s0.position[k] + s0.velocity[k] * t + 0.5 * g * t * t;
            assert!((s.position[k] - expected).abs() < 1e-12);
        }
    }

    #[test]
    fn a_tumbling_object_keeps_its_energy_and_angular_momentum() {
        let body = Body {
            mass: 0.2,
            inertia: [1e-4, 2e-4, 3e-4],
        };
        let mut s = at_rest([0.0; 3]);
        // Spinning near the unstable middle axis: it tumbles.
        s.angular_velocity = [0.1, 20.0, 0.3];
        let (e0, l0) = (body.energy(&s, [0.0; 3]), body.angular_momentum(&s));
        for _ in 0..20_000 {
            s = body.step(&s, 1e-4, [0.0; 3], |_| ([0.0; 3], [0.0; 3]));
        }
        let (e, l) = (body.energy(&s, [0.0; 3]), body.angular_momentum(&s));
        assert!(((e - e0) / e0).abs() < 1e-8, "{e} vs {e0}");
        let dl = (0..3).map(|k| (l[k] - l0[k]).powi(2)).sum::<f64>().sqrt();
        assert!(dl / dot(l0, l0).sqrt() < 1e-8);
        // It did tumble: the spin moved off the middle axis and back.
        assert!(s.orientation[0].abs() < 0.999);
    }

    /// The load of a fixed link capsule on a free object, for the contact tests.
    fn capsule_load(
        shape: Shape,
        link: Segment,
        radius: f64,
        law: ContactLaw,
    ) -> impl Fn(&BodyState) -> (Load, f64) {
        move |s| {
            let solid = Solid {
                shape,
                centre: s.position,
                axes: axes(s.orientation),
            };
            match solid.touch(&link, radius) {
                None => (([0.0; 3], [0.0; 3]), 0.0),
                Some(t) => {
                    let v_object = Body::point_velocity(s, t.point);
                    let on_link = law.force(t.depth, t.normal, v_object.map(|v| -v));
                    let f = on_link.map(|v| -v);
                    let r = [0, 1, 2].map(|k| t.point[k] - s.position[k]);
                    ((f, cross(r, f)), t.depth)
                }
            }
        }
    }

    /// A solid ball of 100 g and 20 mm radius, and a link (6 mm radius) along x from
    /// −half to +half, at z = 0.
    fn ball_on_a_link(half: f64, law: ContactLaw) -> (Body, impl Fn(&BodyState) -> (Load, f64)) {
        let (mass, radius) = (0.1, 0.02);
        let body = Body {
            mass,
            inertia: [0.4 * mass * radius * radius; 3],
        };
        let link = Segment {
            a: [-half, 0.0, 0.0],
            b: [half, 0.0, 0.0],
        };
        (
            body,
            capsule_load(Shape::Sphere { radius }, link, 0.006, law),
        )
    }

    /// A sphere dropped onto a horizontal link: it bounces and settles where the
    /// penalty spring carries its weight, and its energy (with the spring's) never
    /// grows.
    #[test]
    fn a_resting_contact_dissipates() {
        let law = ContactLaw {
            stiffness: 2000.0,
            damping: 2.0,
            mu: 0.5,
            slip_speed: 1e-3,
        };
        let (body, load) = ball_on_a_link(0.05, law);
        let (mass, radius, r_link) = (body.mass, 0.02, 0.006);
        let mut s = at_rest([0.0, 0.0, radius + r_link + 0.003]);
        let mut last = f64::INFINITY;
        for _ in 0..20_000 {
            s = body.step(&s, 1e-4, G, |s| load(s).0);
            let depth = load(&s).1;
            let e = body.energy(&s, G) + 0.5 * law.stiffness * depth * depth;
            assert!(e <= last + 1e-9, "energy grew: {e} after {last}");
            last = e;
        }
        let depth = load(&s).1;
        assert!(
            (depth - mass * 9.81 / law.stiffness).abs() < 1e-6,
            "{depth}"
        );
        assert!(dot(s.velocity, s.velocity).sqrt() < 1e-4);
    }

    /// A sphere sent sliding along the top of a long horizontal link: friction
    /// slows it and spins it up until it rolls, at 5/7 of its initial speed, after
    /// 2 v0 / (7 μ g), as on a plane.
    #[test]
    fn a_sliding_sphere_starts_to_roll_at_five_sevenths() {
        let law = ContactLaw {
            stiffness: 20_000.0,
            damping: 20.0,
            mu: 0.3,
            slip_speed: 1e-4,
        };
        let (body, load) = ball_on_a_link(1.0, law);
        let (mass, radius, r_link) = (body.mass, 0.02, 0.006);
        let rest = radius + r_link - mass * 9.81 / law.stiffness;
        let mut s = at_rest([0.0, 0.0, rest]);
        let v0 = 0.5;
        s.velocity = [v0, 0.0, 0.0];
        let dt = 2e-5;
        let t_roll = 2.0 * v0 / (7.0 * law.mu * 9.81);
        for _ in 0..((1.5 * t_roll / dt) as usize) {
            s = body.step(&s, dt, G, |s| load(s).0);
        }
        let rolling = v0 * 5.0 / 7.0;
        assert!(
            (s.velocity[0] - rolling).abs() < 2e-3 * v0,
            "{:?}",
            s.velocity
        );
        // Rolling without slip: v = ω × r at the contact, ω_y = v / R.
        assert!((s.angular_velocity[1] * radius - s.velocity[0]).abs() < 2e-3 * v0);
    }
}
