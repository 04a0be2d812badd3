//! The finger's rigid-body model (Eq. 12, 15, 17) and its tendons (Eq. 9–11, 16).
//!
//! Frame: origin at the knuckle base, +x along the fixed knuckle link (0,0)→(l1,0),
//! +y the flexion side, hinges about +z. q = (q2, q3) are the relative angles
//! knuckle→middle and middle→distal: 0 = in line, positive = flexion. SI units,
//! radians. Links are uniform rods (COM at mid-length, I = m l²/12 about the COM).
//!
//! M q̈ + H(q, q̇) + G(q) = τa + τp + τlim + τext, with
//! M = [[a + 2b cos q3, d + b cos q3], [d + b cos q3, d]],
//! a = I2 + m2 lc2² + I3 + m3(l2² + lc3²), b = m3 l2 lc3, d = I3 + m3 lc3²,
//! H = (−b sin q3 (2 q̇2 q̇3 + q̇3²), b sin q3 q̇2²), and G = ∂V/∂q for the potential
//! V = −Σ m_i g·r_i of the gravity g = (gx, gy) given in the finger frame.

/// Sines and cosines of one configuration: two `sin_cos` calls give all six
/// (the sum angle by the addition formulas), which is most of a step's cost.
#[derive(Debug, Clone, Copy)]
pub struct Trig {
    pub c2: f64,
    pub s2: f64,
    pub c3: f64,
    pub s3: f64,
    pub c23: f64,
    pub s23: f64,
}

impl Trig {
    #[inline(always)]
    pub fn new(q2: f64, q3: f64) -> Trig {
        let (s2, c2) = q2.sin_cos();
        let (s3, c3) = q3.sin_cos();
        Trig::of(s2, c2, s3, c3)
    }

    /// From the two joints' sines and cosines; the sum angle by the addition formulas.
    #[inline(always)]
    fn of(s2: f64, c2: f64, s3: f64, c3: f64) -> Trig {
        Trig {
            c2,
            s2,
            c3,
            s3,
            c23: c2 * c3 - s2 * s3,
            s23: s2 * c3 + c2 * s3,
        }
    }

    /// The sines and cosines at (q2 + d2, q3 + d3) from those at (q2, q3), by the
    /// addition formulas with Taylor series of the small offsets — an RK4 stage
    /// moves the joints by a few hundredths of a radian, and this is several times
    /// cheaper than new `sin_cos` calls. Offsets of 0.1 rad or more take the full
    /// route; below that the series' first omitted terms, d¹¹/11! and d¹⁰/10!, are
    /// under 3e-17, so the result is libm's to a few ulps.
    #[inline(always)]
    pub fn shifted(&self, q2: f64, q3: f64, d2: f64, d3: f64) -> Trig {
        if d2.abs() >= 0.1 || d3.abs() >= 0.1 {
            return Trig::new(q2 + d2, q3 + d3);
        }
        let (sd2, cd2) = small_sin_cos(d2);
        let (sd3, cd3) = small_sin_cos(d3);
        Trig::of(
            self.s2 * cd2 + self.c2 * sd2,
            self.c2 * cd2 - self.s2 * sd2,
            self.s3 * cd3 + self.c3 * sd3,
            self.c3 * cd3 - self.s3 * sd3,
        )
    }

    /// The sines and cosines at `to` from these at `from`: [`Trig::shifted`] by the
    /// difference, or libm's at `to` when the move is large.
    #[inline(always)]
    pub fn moved(&self, from: [f64; 2], to: [f64; 2]) -> Trig {
        let (d2, d3) = (to[0] - from[0], to[1] - from[1]);
        if d2.abs() >= 0.1 || d3.abs() >= 0.1 {
            return Trig::new(to[0], to[1]);
        }
        self.shifted(from[0], from[1], d2, d3)
    }
}

/// sin and cos of |x| < 0.1 by their Taylor series (to x⁹ and x⁸).
#[inline(always)]
fn small_sin_cos(x: f64) -> (f64, f64) {
    // Reciprocals fixed at compile time: six of these per step, eight divisions each,
    // would be a fifth of a step.
    const S: [f64; 4] = [1.0 / 6.0, 1.0 / 20.0, 1.0 / 42.0, 1.0 / 72.0];
    const C: [f64; 4] = [0.5, 1.0 / 12.0, 1.0 / 30.0, 1.0 / 56.0];
    let x2 = x * x;
    let sin = x * (1.0 - x2 * S[0] * (1.0 - x2 * S[1] * (1.0 - x2 * S[2] * (1.0 - x2 * S[3]))));
    let cos = 1.0 - x2 * C[0] * (1.0 - x2 * C[1] * (1.0 - x2 * C[2] * (1.0 - x2 * C[3])));
    (sin, cos)
}

/// The finger's geometry, inertia and tendon constants (Table 3), validated.
#[derive(Debug, Clone, PartialEq)]
pub struct Finger {
    /// Knuckle, middle, distal lengths (m).
    pub lengths: [f64; 3],
    /// Knuckle, middle, distal masses (kg); the knuckle is fixed, its mass unused.
    pub masses: [f64; 3],
    /// Pulley radii r1 (middle joint), r2 (distal joint) (m).
    pub pulleys: [f64; 2],
    /// Passive tendon stiffness k (N/m).
    pub spring: f64,
    /// Passive tendon pretension T0 (N): the l0 of Eq. 9 times k.
    pub pretension: f64,
    /// Joint range [lo, hi] of both joints (rad).
    pub limits: [f64; 2],
    /// Penalty stiffness of the joint stops (N m/rad); 0 turns them off.
    pub limit_stiffness: f64,
    /// Penalty damping of the joint stops (N m s/rad).
    pub limit_damping: f64,
}

impl Default for Finger {
    /// Table 3 and the defaults of fixtures/finger.toml.
    fn default() -> Finger {
        Finger {
            lengths: [0.060, 0.060, 0.040],
            masses: [0.050, 0.050, 0.040],
            pulleys: [0.010, 0.008],
            spring: 200.0,
            pretension: 22.0,
            limits: [0.0, std::f64::consts::FRAC_PI_2],
            limit_stiffness: 5.0,
            limit_damping: 0.01,
        }
    }
}

/// Constants of the equations of motion, computed once from a [`Finger`].
#[derive(Debug, Clone, Copy)]
pub struct Dynamics {
    pub l1: f64,
    pub l2: f64,
    pub l3: f64,
    pub a: f64,
    pub b: f64,
    pub d: f64,
    /// (m2 lc2 + m3 l2) and m3 lc3: the gravity moments of Eq. 17.
    pub g2: f64,
    pub g3: f64,
    pub r1: f64,
    pub r2: f64,
    pub k: f64,
    pub t0: f64,
}

impl Dynamics {
    pub fn new(f: &Finger) -> Dynamics {
        let [l1, l2, l3] = f.lengths;
        let [_, m2, m3] = f.masses;
        let (lc2, lc3) = (l2 / 2.0, l3 / 2.0);
        let (i2, i3) = (m2 * l2 * l2 / 12.0, m3 * l3 * l3 / 12.0);
        Dynamics {
            l1,
            l2,
            l3,
            a: i2 + m2 * lc2 * lc2 + i3 + m3 * (l2 * l2 + lc3 * lc3),
            b: m3 * l2 * lc3,
            d: i3 + m3 * lc3 * lc3,
            g2: m2 * lc2 + m3 * l2,
            g3: m3 * lc3,
            r1: f.pulleys[0],
            r2: f.pulleys[1],
            k: f.spring,
            t0: f.pretension,
        }
    }

    /// The mass matrix M(q) (Eq. 12) as (m11, m12, m22).
    #[inline(always)]
    pub fn mass(&self, t: &Trig) -> [f64; 3] {
        let bc = self.b * t.c3;
        [self.a + 2.0 * bc, self.d + bc, self.d]
    }

    /// Coriolis and centrifugal terms H(q, q̇) (Eq. 15).
    #[inline(always)]
    pub fn coriolis(&self, t: &Trig, w: [f64; 2]) -> [f64; 2] {
        let bs = self.b * t.s3;
        [-bs * (2.0 * w[0] * w[1] + w[1] * w[1]), bs * w[0] * w[0]]
    }

    /// Gravity torques G(q) (Eq. 17) for g = (gx, gy) in the finger frame.
    #[inline(always)]
    pub fn gravity(&self, t: &Trig, g: [f64; 2]) -> [f64; 2] {
        let distal = self.g3 * (g[0] * t.s23 - g[1] * t.c23);
        [self.g2 * (g[0] * t.s2 - g[1] * t.c2) + distal, distal]
    }

    /// Passive tendon torques τp = J_pᵀ T_p (Eq. 11, 16), with the spring-loaded
    /// tensions T_p = T0·(1, 1) − k J_p q and J_p = [[r1, −r2], [−r1, 0]].
    ///
    /// The tensions are not clipped at zero: with the default pretension they stay
    /// positive over the whole joint range, and a clip would break the energy balance.
    #[inline(always)]
    pub fn passive(&self, q: [f64; 2]) -> [f64; 2] {
        let t = self.passive_tensions(q);
        [self.r1 * (t[0] - t[1]), -self.r2 * t[0]]
    }

    /// The two passive tendon tensions (N).
    #[inline(always)]
    pub fn passive_tensions(&self, q: [f64; 2]) -> [f64; 2] {
        let e1 = self.r1 * q[0] - self.r2 * q[1];
        let e2 = -self.r1 * q[0];
        [self.t0 - self.k * e1, self.t0 - self.k * e2]
    }

    /// The active tendon's torques τa = J_aᵀ f_a with J_a = (r1, r2) (Eq. 10).
    #[inline(always)]
    pub fn active(&self, fa: f64) -> [f64; 2] {
        [self.r1 * fa, self.r2 * fa]
    }

    /// Potential energy of gravity and the passive springs, minus the work of a
    /// constant active force `fa`: E = ½ q̇ᵀ M q̇ + this is conserved without damping.
    pub fn potential(&self, q: [f64; 2], g: [f64; 2], fa: f64) -> f64 {
        let t = Trig::new(q[0], q[1]);
        // V = −Σ m_i g·r_i over the COMs, the constant knuckle offset l1 dropped.
        let v_grav =
            -(self.g2 * (g[0] * t.c2 + g[1] * t.s2) + self.g3 * (g[0] * t.c23 + g[1] * t.s23));
        let e = [self.r1 * q[0] - self.r2 * q[1], -self.r1 * q[0]];
        let v_spring: f64 = e.iter().map(|x| -self.t0 * x + 0.5 * self.k * x * x).sum();
        v_grav + v_spring - fa * (self.r1 * q[0] + self.r2 * q[1])
    }

    /// Kinetic energy ½ q̇ᵀ M q̇.
    pub fn kinetic(&self, q: [f64; 2], w: [f64; 2]) -> f64 {
        let m = self.mass(&Trig::new(q[0], q[1]));
        0.5 * (m[0] * w[0] * w[0] + 2.0 * m[1] * w[0] * w[1] + m[2] * w[1] * w[1])
    }

    /// Joint 3 (the middle→distal hinge) and the fingertip.
    #[inline(always)]
    pub fn joints(&self, t: &Trig) -> ([f64; 2], [f64; 2], [f64; 2]) {
        let j2 = [self.l1, 0.0];
        let j3 = [self.l1 + self.l2 * t.c2, self.l2 * t.s2];
        let tip = [j3[0] + self.l3 * t.c23, j3[1] + self.l3 * t.s23];
        (j2, j3, tip)
    }
}

/// Solves the 2×2 symmetric system M x = r.
#[inline(always)]
pub fn solve(m: [f64; 3], r: [f64; 2]) -> [f64; 2] {
    let inv = 1.0 / (m[0] * m[2] - m[1] * m[1]);
    [
        (m[2] * r[0] - m[1] * r[1]) * inv,
        (m[0] * r[1] - m[1] * r[0]) * inv,
    ]
}

/// The one-sided penalty of a joint stop: below `lo`, max(0, k(lo − q) − b q̇);
/// above `hi`, min(0, k(hi − q) − b q̇); zero in range.
#[inline(always)]
pub fn limit_torque(q: f64, w: f64, lo: f64, hi: f64, k: f64, b: f64) -> f64 {
    if q < lo {
        (k * (lo - q) - b * w).max(0.0)
    } else if q > hi {
        (k * (hi - q) - b * w).min(0.0)
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dyn_default() -> Dynamics {
        Dynamics::new(&Finger::default())
    }

    #[test]
    fn mass_matrix_at_zero_matches_the_reference() {
        let m = dyn_default().mass(&Trig::new(0.0, 0.0));
        let want = [3.213_333_333e-4, 6.933_333_333e-5, 2.133_333_333e-5];
        for (got, want) in m.iter().zip(want) {
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
    }

    /// Kinetic and potential energy from the links' own positions and velocities
    /// (COM velocities differentiated by hand from the positions), independent of
    /// the closed forms of M, H and G.
    fn link_energy(d: &Dynamics, f: &Finger, q: [f64; 2], w: [f64; 2], g: [f64; 2]) -> (f64, f64) {
        let [_, m2, m3] = f.masses;
        let [_, l2, l3] = f.lengths;
        let (a2, a3) = (q[0], q[0] + q[1]);
        let (lc2, lc3) = (l2 / 2.0, l3 / 2.0);
        let c2 = [d.l1 + lc2 * a2.cos(), lc2 * a2.sin()];
        let c3 = [
            d.l1 + l2 * a2.cos() + lc3 * a3.cos(),
            l2 * a2.sin() + lc3 * a3.sin(),
        ];
        let v2 = [-lc2 * a2.sin() * w[0], lc2 * a2.cos() * w[0]];
        let v3 = [
            -l2 * a2.sin() * w[0] - lc3 * a3.sin() * (w[0] + w[1]),
            l2 * a2.cos() * w[0] + lc3 * a3.cos() * (w[0] + w[1]),
        ];
        let i2 = m2 * l2 * l2 / 12.0;
        let i3 = m3 * l3 * l3 / 12.0;
        let t = 0.5 * m2 * (v2[0] * v2[0] + v2[1] * v2[1])
            + 0.5 * m3 * (v3[0] * v3[0] + v3[1] * v3[1])
            + 0.5 * i2 * w[0] * w[0]
            + 0.5 * i3 * (w[0] + w[1]) * (w[0] + w[1]);
        let v = -(m2 * (g[0] * c2[0] + g[1] * c2[1]) + m3 * (g[0] * c3[0] + g[1] * c3[1]));
        (t, v)
    }

    #[test]
    fn mass_coriolis_gravity_match_finite_differences_of_the_lagrangian() {
        let f = Finger::default();
        let d = Dynamics::new(&f);
        let g = [9.81, -3.0];
        for &(q, w) in &[
            ([0.3, 0.7], [1.5, -2.0]),
            ([1.2, 0.1], [-0.4, 3.0]),
            ([-0.5, 2.0], [2.0, 1.0]),
        ] {
            let t = Trig::new(q[0], q[1]);
            // M from the kinetic energy's Hessian in q̇ (T is exactly quadratic).
            let kin = |w: [f64; 2]| link_energy(&d, &f, q, w, g).0;
            let m = d.mass(&t);
            let m11 = 2.0 * kin([1.0, 0.0]);
            let m22 = 2.0 * kin([0.0, 1.0]);
            let m12 = kin([1.0, 1.0]) - 0.5 * m11 - 0.5 * m22;
            for (got, want) in [(m[0], m11), (m[1], m12), (m[2], m22)] {
                assert!((got - want).abs() < 1e-9 * m11, "M {got} vs {want}");
            }
            // G = ∂V/∂q.
            let h = 1e-5;
            let gv = d.gravity(&t, g);
            for i in 0..2 {
                let mut qa = q;
                let mut qb = q;
                qa[i] -= h;
                qb[i] += h;
                let want =
                    (link_energy(&d, &f, qb, w, g).1 - link_energy(&d, &f, qa, w, g).1) / (2.0 * h);
                assert!((gv[i] - want).abs() < 1e-7, "G{i} {} vs {want}", gv[i]);
            }
            // H_i = Σ_jk ∂M_ij/∂q_k q̇_k q̇_j − ½ ∂(q̇ᵀMq̇)/∂q_i, by differences of T(q, q̇).
            let tq = |q: [f64; 2], w: [f64; 2]| link_energy(&d, &f, q, w, g).0;
            let hv = d.coriolis(&t, w);
            for i in 0..2 {
                let mut e = [0.0; 2];
                e[i] = 1.0;
                // d/dt (∂T/∂q̇_i) at fixed q̈ = 0: directional derivative of ∂T/∂q̇_i along q̇.
                let h = 1e-3;
                let dtdw = |q: [f64; 2]| {
                    (tq(q, [w[0] + h * e[0], w[1] + h * e[1]])
                        - tq(q, [w[0] - h * e[0], w[1] - h * e[1]]))
                        / (2.0 * h)
                };
                let hq = 1e-4;
                let ddt = (dtdw([q[0] + hq * w[0], q[1] + hq * w[1]])
                    - dtdw([q[0] - hq * w[0], q[1] - hq * w[1]]))
                    / (2.0 * hq);
                let mut qa = q;
                let mut qb = q;
                qa[i] -= hq;
                qb[i] += hq;
                let dtdq = (tq(qb, w) - tq(qa, w)) / (2.0 * hq);
                let want = ddt - dtdq;
                assert!((hv[i] - want).abs() < 1e-9, "H{i} {} vs {want}", hv[i]);
            }
        }
    }

    #[test]
    fn zero_pretension_closes_the_distal_first_at_ratio_1_875() {
        // Static balance without gravity: τa + τp = 0 solved for q at a constant f_a.
        let f = Finger {
            pretension: 0.0,
            ..Finger::default()
        };
        let d = Dynamics::new(&f);
        for fa in [0.5, 2.0, 7.0] {
            // τp is linear in q at T0 = 0: τp = −K q with K from two unit probes.
            let k1 = d.passive([1.0, 0.0]);
            let k2 = d.passive([0.0, 1.0]);
            let kmat = [-k1[0], -k2[0], -k2[1]];
            let q = solve(kmat, d.active(fa));
            assert!((q[1] / q[0] - 1.875).abs() < 1e-12, "{:?}", q);
        }
    }

    #[test]
    fn quasi_static_pretension_minimum_is_about_9_4_newtons() {
        // Middle held at 60° by the controller, distal on its stop, gravity along +x:
        // the distal stays down while r2 f_a + τp3 − G3 ≤ 0.
        let f = Finger::default();
        let d = Dynamics::new(&f);
        let q = [60f64.to_radians(), 0.0];
        let t = Trig::new(q[0], q[1]);
        let g = d.gravity(&t, [9.81, 0.0]);
        let tp0 = Dynamics::new(&Finger {
            pretension: 0.0,
            ..f.clone()
        })
        .passive(q);
        let fa = (g[0] - tp0[0]) / d.r1;
        // τp3 = −r2 (T0 − k e1): solve r2 fa − r2 (T0 − k e1) − G3 = 0 for T0.
        let t0 = fa + tp0[1] / d.r2 - g[1] / d.r2;
        assert!((t0 - 9.43).abs() < 0.01, "{t0}");
    }

    /// The simulation moves its sines and cosines for 63 steps before computing them
    /// afresh: the error built up over 64 moves of a grasp's size stays under 1e-14.
    #[test]
    fn trig_moved_step_by_step_stays_on_libm() {
        let mut q = [0.4, -0.9];
        let mut t = Trig::new(q[0], q[1]);
        for k in 0..64 {
            let to = [q[0] + 0.013 * (k as f64 * 0.7).sin(), q[1] - 0.021];
            t = t.moved(q, to);
            q = to;
            let want = Trig::new(q[0], q[1]);
            for (a, b) in [
                (t.s2, want.s2),
                (t.c2, want.c2),
                (t.s23, want.s23),
                (t.c23, want.c23),
            ] {
                assert!((a - b).abs() < 1e-14, "after {k} moves: {a} vs {b}");
            }
        }
        let far = t.moved(q, [q[0] + 0.5, q[1]]);
        assert_eq!(far.s2, (q[0] + 0.5).sin());
    }

    #[test]
    fn shifted_trig_matches_libm() {
        for &(q2, q3) in &[(0.3, -1.2), (2.0, 0.7), (-3.0, 3.1)] {
            let base = Trig::new(q2, q3);
            for &d in &[0.0, 1e-6, -0.003, 0.05, -0.0999, 0.2] {
                let got = base.shifted(q2, q3, d, -0.7 * d);
                let want = Trig::new(q2 + d, q3 - 0.7 * d);
                for (a, b) in [
                    (got.s2, want.s2),
                    (got.c2, want.c2),
                    (got.s3, want.s3),
                    (got.c3, want.c3),
                    (got.s23, want.s23),
                    (got.c23, want.c23),
                ] {
                    assert!((a - b).abs() < 4e-15, "d = {d}: {a} vs {b}");
                }
            }
        }
    }

    #[test]
    fn stops_push_back_only_outside_the_range() {
        assert_eq!(limit_torque(0.5, 3.0, 0.0, 1.0, 5.0, 0.01), 0.0);
        assert!((limit_torque(-0.1, 0.0, 0.0, 1.0, 5.0, 0.01) - 0.5).abs() < 1e-15);
        // Moving out of the stop fast: the damping would pull, the penalty never does.
        assert_eq!(limit_torque(-0.01, 100.0, 0.0, 1.0, 5.0, 0.01), 0.0);
        assert!((limit_torque(1.1, 0.0, 0.0, 1.0, 5.0, 0.01) + 0.5).abs() < 1e-15);
    }
}
