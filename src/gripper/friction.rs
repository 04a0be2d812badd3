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
        let vn: f64 = (0..3).map(|k| normal[k] * velocity[k]).sum();
        let push = (self.stiffness * depth - self.damping * vn).max(0.0);
        let vt = [0, 1, 2].map(|k| velocity[k] - vn * normal[k]);
        let slip =
            (vt[0] * vt[0] + vt[1] * vt[1] + vt[2] * vt[2] + self.slip_speed * self.slip_speed)
                .sqrt();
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
}
