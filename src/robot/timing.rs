//! Rest-to-rest trapezoidal velocity profiles: accelerate at the limit, cruise at the
//! speed limit, decelerate; a triangle when the distance is too short to reach the
//! speed. For a joint move all joints follow one normalised profile s(t) from 0 to 1
//! (a straight line in joint space, every joint starting and stopping together); its
//! rate and acceleration are the largest that keep every joint inside its own limits,
//! which makes it the fastest synchronised straight-line move.

/// A trapezoid over a distance: reaches `rate` after `rate / accel`, stops at `duration`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Profile {
    pub distance: f64,
    /// The peak rate reached (the cruise speed, or the triangle's top).
    pub rate: f64,
    pub accel: f64,
    pub duration: f64,
}

impl Profile {
    /// The fastest profile over `distance` under a speed and an acceleration limit.
    pub fn new(distance: f64, speed: f64, accel: f64) -> Profile {
        let d = distance.abs();
        if d == 0.0 {
            return Profile {
                distance: d,
                rate: 0.0,
                accel,
                duration: 0.0,
            };
        }
        if speed * speed >= accel * d {
            let rate = (accel * d).sqrt();
            Profile {
                distance: d,
                rate,
                accel,
                duration: 2.0 * rate / accel,
            }
        } else {
            Profile {
                distance: d,
                rate: speed,
                accel,
                duration: d / speed + speed / accel,
            }
        }
    }

    /// The synchronised joint move over `delta` (rad): normalised to distance 1, with
    /// the rate and acceleration the most-limited joints allow.
    pub fn joint_move(delta: &[f64; 6], speed: &[f64; 6], accel: &[f64; 6]) -> Profile {
        let mut v = f64::INFINITY;
        let mut a = f64::INFINITY;
        for k in 0..6 {
            let d = delta[k].abs();
            if d > 0.0 {
                v = v.min(speed[k] / d);
                a = a.min(accel[k] / d);
            }
        }
        if v.is_infinite() {
            return Profile {
                distance: 0.0,
                rate: 0.0,
                accel: 0.0,
                duration: 0.0,
            };
        }
        Profile::new(1.0, v, a)
    }

    /// Distance covered and rate at time t.
    pub fn at(&self, t: f64) -> (f64, f64) {
        let t = t.clamp(0.0, self.duration);
        if self.duration == 0.0 {
            return (self.distance, 0.0);
        }
        let ta = self.rate / self.accel;
        if t < ta {
            (0.5 * self.accel * t * t, self.accel * t)
        } else if t <= self.duration - ta {
            (0.5 * self.rate * ta + self.rate * (t - ta), self.rate)
        } else {
            let r = self.duration - t;
            (self.distance - 0.5 * self.accel * r * r, self.accel * r)
        }
    }

    /// The time at which distance s is reached (the inverse of [`Profile::at`]).
    pub fn time_at(&self, s: f64) -> f64 {
        if self.duration == 0.0 {
            return 0.0;
        }
        let s = s.clamp(0.0, self.distance);
        let ta = self.rate / self.accel;
        let sa = 0.5 * self.rate * ta;
        if s <= sa {
            (2.0 * s / self.accel).sqrt()
        } else if s <= self.distance - sa {
            ta + (s - sa) / self.rate
        } else {
            self.duration - (2.0 * (self.distance - s) / self.accel).max(0.0).sqrt()
        }
    }

    /// The times where the profile changes phase: end of acceleration, start of
    /// deceleration (equal for a triangle).
    pub fn corners(&self) -> [f64; 2] {
        if self.duration == 0.0 {
            return [0.0, 0.0];
        }
        let ta = self.rate / self.accel;
        [ta, self.duration - ta]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 1 rad at 2 rad/s and 4 rad/s²: 0.5 s to reach speed over 0.5 rad, so there is
    /// no cruise and the move is a triangle of 2·√(1/4) = 1 s. 3 rad at the same limits:
    /// 0.5 s up, 2 rad cruising for 1 s, 0.5 s down: 2 s.
    #[test]
    fn hand_worked_trapezoids() {
        let p = Profile::new(1.0, 2.0, 4.0);
        assert!((p.duration - 1.0).abs() < 1e-12);
        assert!((p.rate - 2.0).abs() < 1e-12);
        let p = Profile::new(3.0, 2.0, 4.0);
        assert!((p.duration - 2.0).abs() < 1e-12);
        assert!((p.at(1.0).0 - 1.5).abs() < 1e-12);
        assert!((p.at(2.0).0 - 3.0).abs() < 1e-12);
        for s in [0.0, 0.1, 0.5, 1.7, 2.9, 3.0] {
            assert!((p.at(p.time_at(s)).0 - s).abs() < 1e-12, "{s}");
        }
    }

    /// The synchronised move is as slow as its slowest joint, and when one joint is the
    /// most limited in both speed and acceleration, exactly as slow.
    #[test]
    fn a_joint_move_takes_its_slowest_joint_s_time() {
        let speed = [2.96, 2.96, 2.96, 3.48, 3.48, 6.97];
        let accel = [8.0, 8.0, 8.0, 12.0, 12.0, 20.0];
        let delta = [2.0, 0.3, -0.5, 1.0, 0.0, 1.0];
        let p = Profile::joint_move(&delta, &speed, &accel);
        let single = Profile::new(2.0, 2.96, 8.0).duration;
        assert!((p.duration - single).abs() < 1e-12);
        for k in 0..6 {
            assert!(p.duration >= Profile::new(delta[k], speed[k], accel[k]).duration - 1e-12);
        }
    }
}
