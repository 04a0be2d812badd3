//! The contact force in 3D: a penalty normal force, as the planar finger's
//! ([`super::contact`]), plus Coulomb friction regularised near zero slip.
//!
//! With penetration δ along the normal n (from the object to the link) and v the
//! velocity of the link's material point relative to the object's at the contact:
//! f_n = max(0, k δ + b δ̇) with δ̇ = −n·v, and the friction
//! f_t = −μ f_n v_t / √(|v_t|² + v_s²), v_t = v − (n·v) n. The regularisation speed v_s
//! turns the discontinuous law into a smooth one an explicit integrator can step:
//! at slips much faster than v_s it is Coulomb's, and a contact held by less than
//! μ f_n creeps at a speed of order v_s instead of sticking.

/// The constants of the contact law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactLaw {
    /// Penalty stiffness k (N/m).
    pub stiffness: f64,
    /// Penalty damping b (N s/m).
    pub damping: f64,
    /// Coulomb friction coefficient μ.
    pub mu: f64,
    /// Regularisation speed v_s (m/s), > 0.
    pub slip_speed: f64,
}

impl ContactLaw {
    /// The force on the link (N); the object takes its opposite.
    pub fn force(&self, depth: f64, normal: [f64; 3], velocity: [f64; 3]) -> [f64; 3] {
        self.force_stepped(depth, normal, velocity, 0.0, 0.0)
    }

    /// The force of [`ContactLaw::force`] on a contact that an explicit integrator
    /// steps by `dt`, where the contact point's inverse mass along its tangent
    /// plane is `mobility` (1/kg).
    ///
    /// Near zero slip the friction is viscous, with gain μ f_n / v_s; on a light
    /// link pressed hard that decays a slip at a rate μ f_n · mobility / v_s far
    /// beyond what RK4 can follow (2.8 / dt). Then the integrator does not stop the
    /// slip but locks into a false rest: the stages' velocities cancel, the joints
    /// stand still, and the joint speeds stay at tenths of a rad/s (a ball of 30 mm
    /// radius pressed with 5.6 N, 21/dt). So v_s is raised where needed to keep that rate
    /// at 1/dt: v_s ≥ μ f_n · mobility · dt. A contact that sticks creeps a little
    /// faster for it, at no more than the slip the step could resolve anyway.
    pub fn force_stepped(
        &self,
        depth: f64,
        normal: [f64; 3],
        velocity: [f64; 3],
        mobility: f64,
        dt: f64,
    ) -> [f64; 3] {
        let vn: f64 = (0..3).map(|k| normal[k] * velocity[k]).sum();
        let push = (self.stiffness * depth - self.damping * vn).max(0.0);
        let vt = [0, 1, 2].map(|k| velocity[k] - vn * normal[k]);
        let vs = self.slip_speed.max(self.mu * push * mobility * dt);
        let slip = (vt[0] * vt[0] + vt[1] * vt[1] + vt[2] * vt[2] + vs * vs).sqrt();
        let rub = self.mu * push / slip;
        [0, 1, 2].map(|k| push * normal[k] - rub * vt[k])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LAW: ContactLaw = ContactLaw {
        stiffness: 2000.0,
        damping: 5.0,
        mu: 0.4,
        slip_speed: 1e-3,
    };

    #[test]
    fn the_push_is_the_planar_law_and_friction_opposes_the_slip_up_to_mu() {
        let n = [0.0, 0.0, 1.0];
        // Pressing in at 1 cm/s: k δ + b·0.01.
        let f = LAW.force(0.001, n, [0.0, 0.0, -0.01]);
        assert!((f[2] - (2.0 + 0.05)).abs() < 1e-12 && f[0] == 0.0 && f[1] == 0.0);
        // Pulling out fast: no pull, no friction.
        assert_eq!(LAW.force(0.001, n, [0.3, 0.0, 10.0]), [0.0; 3]);
        // A fast slip along x: friction −μ f_n along x, to within (v_s/v)².
        let f = LAW.force(0.001, n, [1.0, 0.0, 0.0]);
        assert!((f[0] + 0.4 * 2.0).abs() < 1e-6 * 0.8 && f[1] == 0.0);
        // Never more than μ f_n, whatever the slip.
        for v in [1e-6, 1e-4, 1e-3, 1e-2, 10.0] {
            let f = LAW.force(0.001, n, [v, -v, 0.0]);
            assert!(f[0].hypot(f[1]) <= 0.4 * f[2] * (1.0 + 1e-15));
            assert!(f[0] < 0.0 && f[1] > 0.0);
        }
    }

    /// The step's limit raises v_s only where μ f_n · mobility · dt exceeds it, and
    /// then it is the gain μ f_n / v_s that the step can follow: mobility / dt.
    #[test]
    fn the_steps_limit_softens_only_the_friction_a_step_cannot_follow() {
        let n = [0.0, 0.0, 1.0];
        let v = [2e-4, 0.0, 0.0];
        // f_n = 2 N: μ f_n = 0.8 N; at 10/kg and 1 ms the limit is 8 mm/s > 1 mm/s.
        let light = LAW.force_stepped(0.001, n, v, 10.0, 1e-3);
        let vs: f64 = 0.8 * 10.0 * 1e-3;
        let expected = -0.8 * v[0] / (v[0] * v[0] + vs * vs).sqrt();
        assert!((light[0] - expected).abs() < 1e-15, "{light:?}");
        let gain = -light[0] / v[0];
        assert!((gain * 10.0 * 1e-3 - 1.0).abs() < 1e-3, "{gain}");
        // At 0.01/kg the limit is 8 µm/s, below v_s: the law is unchanged.
        assert_eq!(
            LAW.force_stepped(0.001, n, v, 0.01, 1e-3),
            LAW.force(0.001, n, v)
        );
        // The push never changes.
        assert_eq!(light[2], LAW.force(0.001, n, v)[2]);
    }
}
