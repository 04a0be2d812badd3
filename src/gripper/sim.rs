//! Simulation of one finger: classic RK4 on (q, q̇) at a fixed step, the tendon force
//! held over each step (computed from the state at its start), joint-stop and contact
//! torques evaluated at every RK4 stage. Samples, events and the final state come out.

use super::config::{Control, Setup};
use super::contact::{Object, Shape};
use super::control::{tendon_force, Phase, SwitchReason, SwitchWatch};
use super::model::{limit_torque, solve, Dynamics, Trig};

/// Everything acting on the finger in one state.
#[derive(Debug, Clone, Copy)]
pub struct Forces {
    /// M(q) as (m11, m12, m22).
    pub mass: [f64; 3],
    /// H + G.
    pub bias: [f64; 2],
    /// τp.
    pub passive: [f64; 2],
    /// τlim.
    pub limit: [f64; 2],
    /// τext: the object's push on the links, at the joints.
    pub ext: [f64; 2],
    /// Normal contact force magnitudes on the middle and distal links (N).
    pub normal: [f64; 2],
    /// Whether each link penetrates the object.
    pub touching: [bool; 2],
}

/// The constant part of a simulation: the model, the object and the gravity.
#[derive(Debug, Clone)]
pub struct Plant {
    pub dynamics: Dynamics,
    pub object: Option<Object>,
    pub gravity: [f64; 2],
    lim: [f64; 4],
    /// Objects farther than this from joint 2 cannot touch the moving links.
    reach2: f64,
}

impl Plant {
    pub fn new(s: &Setup) -> Plant {
        let d = Dynamics::new(&s.finger);
        let reach2 = s.object.map_or(0.0, |o| {
            let r = match o.shape {
                Shape::Cylinder { radius, .. } => radius,
                Shape::Box { half, .. } => half[0].hypot(half[1]),
            };
            let reach = d.l2 + d.l3 + r;
            reach * reach
        });
        Plant {
            dynamics: d,
            object: s.object,
            gravity: s.sim.gravity,
            lim: [
                s.finger.limits[0],
                s.finger.limits[1],
                s.finger.limit_stiffness,
                s.finger.limit_damping,
            ],
            reach2,
        }
    }

    /// The forces in state (q, q̇).
    #[inline(always)]
    pub fn forces(&self, q: [f64; 2], w: [f64; 2]) -> Forces {
        self.forces_with(&Trig::new(q[0], q[1]), q, w)
    }

    /// The forces in state (q, q̇) whose sines and cosines are `t`.
    #[inline(always)]
    pub fn forces_with(&self, t: &Trig, q: [f64; 2], w: [f64; 2]) -> Forces {
        let d = &self.dynamics;
        let h = d.coriolis(t, w);
        let g = d.gravity(t, self.gravity);
        let [lo, hi, kl, bl] = self.lim;
        let mut f = Forces {
            mass: d.mass(t),
            bias: [h[0] + g[0], h[1] + g[1]],
            passive: d.passive(q),
            limit: [
                limit_torque(q[0], w[0], lo, hi, kl, bl),
                limit_torque(q[1], w[1], lo, hi, kl, bl),
            ],
            ext: [0.0; 2],
            normal: [0.0; 2],
            touching: [false; 2],
        };
        if let Some(obj) = &self.object {
            self.contact(obj, t, w, &mut f);
        }
        f
    }

    #[inline(always)]
    fn contact(&self, obj: &Object, t: &Trig, w: [f64; 2], f: &mut Forces) {
        let d = &self.dynamics;
        let centre = match obj.shape {
            Shape::Cylinder { center, .. } | Shape::Box { center, .. } => center,
        };
        let (dx, dy) = (centre[0] - d.l1, centre[1]);
        if dx * dx + dy * dy >= self.reach2 {
            return;
        }
        let (j2, j3, _) = d.joints(t);
        let e2 = [t.c2, t.s2];
        let p2 = [-t.s2, t.c2];
        let e23 = [t.c23, t.s23];
        let p23 = [-t.s23, t.c23];
        if let Some(c) = obj.shape.touch(j2, e2, d.l2) {
            // Material point velocity: s q̇2 e2⊥.
            let s = c.along;
            let vn = s * w[0] * (p2[0] * c.normal[0] + p2[1] * c.normal[1]);
            let force = (obj.stiffness * c.depth - obj.damping * vn).max(0.0);
            f.ext[0] += s * (p2[0] * c.normal[0] + p2[1] * c.normal[1]) * force;
            f.normal[0] = force;
            f.touching[0] = true;
        }
        if let Some(c) = obj.shape.touch(j3, e23, d.l3) {
            // ∂p/∂q2 = l2 e2⊥ + s e23⊥, ∂p/∂q3 = s e23⊥.
            let s = c.along;
            let jn3 = s * (p23[0] * c.normal[0] + p23[1] * c.normal[1]);
            let jn2 = d.l2 * (p2[0] * c.normal[0] + p2[1] * c.normal[1]) + jn3;
            let vn = jn2 * w[0] + jn3 * w[1];
            let force = (obj.stiffness * c.depth - obj.damping * vn).max(0.0);
            f.ext[0] += jn2 * force;
            f.ext[1] += jn3 * force;
            f.normal[1] = force;
            f.touching[1] = true;
        }
    }

    /// Where each moving link touches the object at q: the contact point (finger frame)
    /// and the unit normal from the object towards the link.
    pub fn contacts(&self, q: [f64; 2]) -> [Option<([f64; 2], [f64; 2])>; 2] {
        let Some(obj) = &self.object else {
            return [None, None];
        };
        let d = &self.dynamics;
        let t = Trig::new(q[0], q[1]);
        let (j2, j3, _) = d.joints(&t);
        let at = |p0: [f64; 2], e: [f64; 2], len: f64| {
            obj.shape
                .touch(p0, e, len)
                .map(|c| ([p0[0] + c.along * e[0], p0[1] + c.along * e[1]], c.normal))
        };
        [at(j2, [t.c2, t.s2], d.l2), at(j3, [t.c23, t.s23], d.l3)]
    }

    /// q̈ for the forces and a tendon force.
    #[inline(always)]
    pub fn accel(&self, f: &Forces, fa: f64) -> [f64; 2] {
        let a = self.dynamics.active(fa);
        solve(
            f.mass,
            [
                a[0] + f.passive[0] + f.limit[0] + f.ext[0] - f.bias[0],
                a[1] + f.passive[1] + f.limit[1] + f.ext[1] - f.bias[1],
            ],
        )
    }

    /// q̈ at (q + dq, w), with the sines and cosines shifted from `t1` at q.
    #[inline(always)]
    fn stage(&self, t1: &Trig, q: [f64; 2], dq: [f64; 2], w: [f64; 2], fa: f64) -> [f64; 2] {
        let qs = [q[0] + dq[0], q[1] + dq[1]];
        self.accel(
            &self.forces_with(&t1.shifted(q[0], q[1], dq[0], dq[1]), qs, w),
            fa,
        )
    }

    /// One RK4 step of length `dt` at the constant tendon force `fa`, given the forces
    /// `f1` already evaluated at the step's start, whose sines and cosines are `t1`.
    #[inline(always)]
    pub fn step(
        &self,
        q: [f64; 2],
        w: [f64; 2],
        t1: &Trig,
        f1: &Forces,
        fa: f64,
        dt: f64,
    ) -> ([f64; 2], [f64; 2]) {
        let h = 0.5 * dt;
        let at = |dq: [f64; 2], w: [f64; 2]| self.stage(t1, q, dq, w, fa);
        let a1 = self.accel(f1, fa);
        let w2 = [w[0] + h * a1[0], w[1] + h * a1[1]];
        let a2 = at([h * w[0], h * w[1]], w2);
        let w3 = [w[0] + h * a2[0], w[1] + h * a2[1]];
        let a3 = at([h * w2[0], h * w2[1]], w3);
        let w4 = [w[0] + dt * a3[0], w[1] + dt * a3[1]];
        let a4 = at([dt * w3[0], dt * w3[1]], w4);
        let s = dt / 6.0;
        (
            [
                q[0] + s * (w[0] + 2.0 * w2[0] + 2.0 * w3[0] + w4[0]),
                q[1] + s * (w[1] + 2.0 * w2[1] + 2.0 * w3[1] + w4[1]),
            ],
            [
                w[0] + s * (a1[0] + 2.0 * a2[0] + 2.0 * a3[0] + a4[0]),
                w[1] + s * (a1[1] + 2.0 * a2[1] + 2.0 * a3[1] + a4[1]),
            ],
        )
    }
}

/// One recorded instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub t: f64,
    pub q: [f64; 2],
    pub qd: [f64; 2],
    /// The tendon force applied over the step that starts here (N).
    pub fa: f64,
    pub phase: Phase,
    /// Normal contact force on the middle and distal links (N).
    pub contact: [f64; 2],
    /// Contact torque τc = −τext at joints 2 and 3 (N m).
    pub tau_c: [f64; 2],
}

/// Something that happened, at the start of the step where it was first seen.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// A link started (`true`) or stopped touching the object.
    Contact {
        t: f64,
        link: Link,
        on: bool,
    },
    /// A joint went past (`true`) or came back from a stop.
    Limit {
        t: f64,
        joint: u8,
        upper: bool,
        on: bool,
    },
    PhaseSwitch {
        t: f64,
        reason: SwitchReason,
    },
    /// The state stopped being finite or left any sensible range.
    Diverged {
        t: f64,
    },
}

/// The two moving links.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Link {
    Middle,
    Distal,
}

impl Link {
    pub fn as_str(self) -> &'static str {
        match self {
            Link::Middle => "middle",
            Link::Distal => "distal",
        }
    }
}

/// Why the simulation stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stop {
    Duration,
    Diverged,
    /// The hand came to rest before the duration ([`super::hand3d::REST_SPEED`]).
    Rest,
}

/// The result of one simulation.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    pub samples: Vec<Sample>,
    pub events: Vec<Event>,
    /// Events beyond [`MAX_EVENTS`] were dropped.
    pub events_truncated: bool,
    pub final_state: Sample,
    /// The pose when phase 2 began (the middle closure), if it did.
    pub switch_state: Option<Sample>,
    pub stop: Stop,
    /// Whether the joints came to rest (|q̇| below the settle velocity) by the end.
    pub settled: bool,
}

impl Trajectory {
    /// The finger holds the object: it touches it, pushes on it, and has come to rest.
    pub fn holds(&self) -> bool {
        self.stop != Stop::Diverged
            && self.settled
            && self.final_state.contact.iter().any(|&f| f > 0.0)
    }
}

/// The most events one simulation records.
pub const MAX_EVENTS: usize = 10_000;

fn sample(t: f64, q: [f64; 2], w: [f64; 2], fa: f64, phase: Phase, f: &Forces) -> Sample {
    Sample {
        t,
        q,
        qd: w,
        fa,
        phase,
        contact: f.normal,
        // + 0.0: no contact gives 0, not −0.
        tau_c: [0.0 - f.ext[0], 0.0 - f.ext[1]],
    }
}

/// A step's sines and cosines are its predecessor's moved by the step's small
/// offset ([`Trig::moved`]), a few ulps off libm each time; every this many steps
/// they are computed afresh, so the error cannot build up beyond about 1e-15.
const EXACT_TRIG_EVERY: u64 = 64;

/// Simulates a validated set-up.
pub fn simulate(s: &Setup) -> Trajectory {
    let plant = Plant::new(s);
    let c: &Control = &s.control;
    let dt = s.sim.dt;
    let (mut q, mut w) = (s.sim.initial, s.sim.initial_velocity);
    let mut phase = Phase::Middle;
    let mut watch = SwitchWatch::new();
    let every = s.sim.sample_every;
    let mut samples = Vec::with_capacity((s.sim.steps / every + 1) as usize);
    let mut events = Vec::new();
    let mut truncated = false;
    let mut push = |events: &mut Vec<Event>, e: Event| {
        if events.len() < MAX_EVENTS {
            events.push(e);
        } else {
            truncated = true;
        }
    };
    let [lo, hi] = s.finger.limits;
    let mut touching = [false; 2];
    let mut past = [[false; 2]; 2];
    let mut switch_state = None;
    let mut stop = Stop::Duration;
    let control =
        |f: &Forces, q, w, phase| tendon_force(c, &plant.dynamics, phase, q, w, f.bias, f.passive);
    let mut step = 0u64;
    let mut trig = Trig::new(q[0], q[1]);
    let mut until_sample = 0;
    loop {
        let t = step as f64 * dt;
        let f = plant.forces_with(&trig, q, w);
        let fa = control(&f, q, w, phase);
        for (i, link) in [Link::Middle, Link::Distal].into_iter().enumerate() {
            if f.touching[i] != touching[i] {
                touching[i] = f.touching[i];
                push(
                    &mut events,
                    Event::Contact {
                        t,
                        link,
                        on: touching[i],
                    },
                );
            }
            for (k, upper) in [false, true].into_iter().enumerate() {
                let now = if upper { q[i] > hi } else { q[i] < lo };
                if now != past[i][k] {
                    past[i][k] = now;
                    push(
                        &mut events,
                        Event::Limit {
                            t,
                            joint: i as u8 + 2,
                            upper,
                            on: now,
                        },
                    );
                }
            }
        }
        // A countdown, not step % every: a division would be a twentieth of a step.
        if until_sample == 0 || step == s.sim.steps {
            samples.push(sample(t, q, w, fa, phase, &f));
            until_sample = every;
        }
        until_sample -= 1;
        if step == s.sim.steps {
            break;
        }
        let (nq, nw) = plant.step(q, w, &trig, &f, fa, dt);
        step += 1;
        if !(nq
            .iter()
            .chain(nw.iter())
            .all(|x| x.is_finite() && x.abs() < 1e6))
        {
            push(
                &mut events,
                Event::Diverged {
                    t: step as f64 * dt,
                },
            );
            stop = Stop::Diverged;
            break;
        }
        trig = if step.is_multiple_of(EXACT_TRIG_EVERY) {
            Trig::new(nq[0], nq[1])
        } else {
            trig.moved(q, nq)
        };
        (q, w) = (nq, nw);
        if phase == Phase::Middle {
            if let Some(reason) = watch.check(c, step as f64 * dt, q[0], w[0]) {
                phase = Phase::Distal;
                let t = step as f64 * dt;
                push(&mut events, Event::PhaseSwitch { t, reason });
                let f = plant.forces(q, w);
                switch_state = Some(sample(t, q, w, control(&f, q, w, phase), phase, &f));
            }
        }
    }
    let t = step as f64 * dt;
    let f = plant.forces(q, w);
    let final_state = sample(t, q, w, control(&f, q, w, phase), phase, &f);
    let settled = stop == Stop::Duration && w.iter().all(|x| x.abs() < c.settle_velocity);
    Trajectory {
        samples,
        events,
        events_truncated: truncated,
        final_state,
        switch_state,
        stop,
        settled,
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::gripper::config::{parse, Input, Law, Switch};

    pub(crate) fn fixture() -> Setup {
        match parse(include_str!("../../fixtures/finger.toml")) {
            Ok(Input::Finger(s)) => *s,
            other => panic!("fixtures/finger.toml: {other:?}"),
        }
    }

    /// A finger in free space at a constant tendon force, without stops or damping.
    fn conservative(dt: f64, duration: f64) -> Setup {
        let mut s = fixture();
        s.object = None;
        s.finger.limit_stiffness = 0.0;
        s.finger.limit_damping = 0.0;
        // Without pretension: T0 pulls the free distal round and round (no stops here).
        s.finger.pretension = 0.0;
        s.control.law = Law::Constant(3.0);
        s.sim.dt = dt;
        s.sim.steps = (duration / dt).round() as u64;
        s.sim.initial = [0.3, 0.2];
        s.sim.initial_velocity = [2.0, -1.0];
        s.sim.gravity = [9.81, -2.0];
        s.sim.sample_every = 1;
        s
    }

    #[test]
    fn energy_is_conserved_without_damping() {
        let s = conservative(1e-3, 1.0);
        let d = Dynamics::new(&s.finger);
        let tr = simulate(&s);
        let energy = |x: &Sample| d.kinetic(x.q, x.qd) + d.potential(x.q, s.sim.gravity, 3.0);
        let e0 = energy(&tr.samples[0]);
        let ke_max = tr
            .samples
            .iter()
            .map(|x| d.kinetic(x.q, x.qd))
            .fold(0.0, f64::max);
        let drift = tr
            .samples
            .iter()
            .map(|x| (energy(x) - e0).abs())
            .fold(0.0, f64::max);
        assert!(ke_max > 1e-4, "the finger must move: {ke_max}");
        assert!(drift <= 1e-6 * ke_max, "drift {drift:e} of KE {ke_max:e}");
    }

    #[test]
    fn rk4_converges_at_fourth_order() {
        let end = |dt: f64| simulate(&conservative(dt, 0.5)).final_state;
        let reference = end(1.25e-4);
        let err = |dt: f64| {
            let x = end(dt);
            (0..2)
                .map(|i| (x.q[i] - reference.q[i]).abs() + 0.01 * (x.qd[i] - reference.qd[i]).abs())
                .sum::<f64>()
        };
        let (e1, e2, e3) = (err(4e-3), err(2e-3), err(1e-3));
        for (a, b) in [(e1, e2), (e2, e3)] {
            let order = (a / b).log2();
            assert!(
                (3.7..4.3).contains(&order),
                "order {order}: errors {e1:e} {e2:e} {e3:e}"
            );
        }
    }

    /// The largest distal angle during phase 1 (degrees) at a pretension and Kv.
    fn distal_lift(t0: f64, kv: f64, object: bool) -> f64 {
        let mut s = fixture();
        s.control.kv = kv;
        s.finger.pretension = t0;
        s.sim.sample_every = 1;
        if !object {
            s.object = None;
        }
        let tr = simulate(&s);
        tr.samples
            .iter()
            .filter(|x| x.phase == Phase::Middle)
            .map(|x| x.q[1])
            .fold(f64::MIN, f64::max)
            .to_degrees()
    }

    /// The least pretension that keeps the distal within 0.5° of its stop in phase 1.
    fn least_pretension(kv: f64, object: bool) -> f64 {
        let (mut lo, mut hi) = (0.0, 40.0);
        for _ in 0..30 {
            let m = 0.5 * (lo + hi);
            if distal_lift(m, kv, object) <= 0.5 {
                hi = m;
            } else {
                lo = m;
            }
        }
        hi
    }

    #[test]
    fn pretension_figures_of_the_mujoco_model_are_reproduced() {
        // The MuJoCo model: about 12.2 N with Kv = 1 and 21.3 N with Kv = 0.1, including the
        // impact on the cylinder; the quasi-static minimum is about 9.4 N.
        let kv1 = least_pretension(1.0, true);
        let kv01 = least_pretension(0.1, true);
        let free = least_pretension(1.0, false);
        assert!((kv1 - 12.2).abs() < 0.1, "{kv1}");
        assert!((kv01 - 21.3).abs() < 0.1, "{kv01}");
        assert!((free - 9.4).abs() < 0.1, "{free}");
        // The default pretension clears the paper's gains.
        assert!(fixture().finger.pretension > kv01);
    }

    #[test]
    fn the_default_closes_the_middle_first_then_the_distal() {
        let mut s = fixture();
        s.sim.sample_every = 1;
        let tr = simulate(&s);
        let switch = tr.switch_state.expect("phase 2 begins");
        assert!(tr.events.iter().any(|e| matches!(
            e,
            Event::PhaseSwitch {
                reason: SwitchReason::Settled,
                ..
            }
        )));
        let phase1: Vec<&Sample> = tr
            .samples
            .iter()
            .filter(|x| x.phase == Phase::Middle)
            .collect();
        let phase2: Vec<&Sample> = tr
            .samples
            .iter()
            .filter(|x| x.phase == Phase::Distal)
            .collect();
        // The distal stays within 2° of its stop while the middle closes onto the cylinder.
        for x in &phase1 {
            assert!(
                x.q[1].to_degrees().abs() < 2.0,
                "distal at {}° at t = {}",
                x.q[1].to_degrees(),
                x.t
            );
        }
        assert!(
            switch.contact[0] > 0.0,
            "the cylinder holds the middle at the switch"
        );
        assert!(
            (switch.q[0].to_degrees() - 45.0).abs() < 1.0,
            "{}",
            switch.q[0].to_degrees()
        );
        // Then the distal closes to its target while the object keeps holding the middle.
        for x in &phase2 {
            assert!(
                x.contact[0] > 0.0,
                "the middle lost the cylinder at t = {}",
                x.t
            );
        }
        let end = tr.final_state;
        assert!(
            (end.q[1].to_degrees() - 45.0).abs() < 0.01,
            "{}",
            end.q[1].to_degrees()
        );
        assert!(end.q[0].to_degrees() < 50.0);
        assert!(tr.holds());
    }

    #[test]
    fn without_pretension_the_distal_closes_first() {
        let mut s = fixture();
        s.finger.pretension = 0.0;
        s.object = None;
        s.sim.sample_every = 1;
        let tr = simulate(&s);
        let first = |i: usize| {
            tr.samples
                .iter()
                .find(|x| x.q[i] > 10f64.to_radians())
                .map(|x| x.t)
        };
        let (middle, distal) = (first(0).unwrap(), first(1).unwrap());
        assert!(
            distal < middle,
            "distal at {distal} s, middle at {middle} s"
        );
    }

    fn settle(mut s: Setup, seconds: f64) -> Trajectory {
        s.sim.steps = (seconds / s.sim.dt) as u64;
        s.sim.sample_every = 1000;
        let tr = simulate(&s);
        assert!(
            tr.final_state.qd.iter().all(|w| w.abs() < 1e-10),
            "not at rest: {:?}",
            tr.final_state
        );
        tr
    }

    #[test]
    fn eq_21_holds_at_rest_in_phase_1() {
        let mut s = fixture();
        s.control.switch = Switch::Time;
        s.control.switch_time = 1e9;
        let tr = settle(s.clone(), 20.0);
        let x = tr.final_state;
        let want = s.finger.pulleys[0] * s.control.kp * (s.control.targets[0] - x.q[0]);
        assert!(x.contact[0] > 0.0 && x.fa > 0.0);
        assert!(
            (x.tau_c[0] - want).abs() <= 1e-9 * want.abs(),
            "τc1 {} vs {want}",
            x.tau_c[0]
        );
    }

    #[test]
    fn eq_23_holds_at_rest_in_phase_2_with_the_distal_on_the_object() {
        // A 30 mm cylinder tangent to the middle at 45°, 40 mm out: the distal meets it
        // near q3 = 67°, short of its 80° target.
        let mut s = fixture();
        let (c, r) = (std::f64::consts::FRAC_1_SQRT_2, 0.030);
        let centre = [0.06 + 0.04 * c - r * c, 0.04 * c + r * c];
        s.object = Some(Object {
            shape: Shape::Cylinder {
                center: centre,
                radius: r,
            },
            ..s.object.unwrap()
        });
        s.control.targets[1] = 80f64.to_radians();
        let tr = settle(s.clone(), 20.0);
        let x = tr.final_state;
        assert_eq!(x.phase, Phase::Distal);
        assert!(x.contact[1] > 0.0, "the distal touches the cylinder: {x:?}");
        assert!(x.q[1] < s.control.targets[1] && x.fa > 0.0);
        let want = s.finger.pulleys[1] * s.control.kp * (s.control.targets[1] - x.q[1]);
        assert!(
            (x.tau_c[1] - want).abs() <= 1e-9 * want.abs(),
            "τc2 {} vs {want}",
            x.tau_c[1]
        );
    }

    #[test]
    fn the_time_switch_happens_on_time() {
        let mut s = fixture();
        s.control.switch = Switch::Time;
        s.control.switch_time = 0.25;
        let tr = simulate(&s);
        let t = tr.switch_state.unwrap().t;
        assert!((t - 0.25).abs() < 1e-9, "{t}");
    }

    #[test]
    fn a_box_is_grasped_on_its_face() {
        // A 40 mm square whose near face the middle meets at 40°, 30 mm out: clear of the
        // distal joint, so the distal closes in free space.
        let mut s = fixture();
        let a = 40f64.to_radians();
        let (n, e) = ([-a.sin(), a.cos()], [a.cos(), a.sin()]);
        let touch = [0.06 + 0.03 * e[0], 0.03 * e[1]];
        s.object = Some(Object {
            shape: Shape::Box {
                center: [touch[0] + 0.02 * n[0], touch[1] + 0.02 * n[1]],
                half: [0.02, 0.02],
                axis: e,
            },
            ..s.object.unwrap()
        });
        let tr = simulate(&s);
        assert!(tr.holds(), "{:?}", tr.final_state);
        // Pressed in, the link pivots on the box's far corner 50 mm out: F·0.05 m carries
        // the middle joint's torque: F = k_c · 0.05 sin(q2 − 40°) at 0.05 cos(q2 − 40°)
        // along the link.
        let x = tr.final_state;
        let q2 = x.q[0].to_degrees();
        let depth = 0.05 * (q2 - 40.0).to_radians().sin();
        assert!(
            (x.contact[0] - 2000.0 * depth).abs() < 1e-6 * x.contact[0],
            "{x:?}"
        );
        let arm = 0.05 * (q2 - 40.0).to_radians().cos();
        assert!((x.tau_c[0] - arm * x.contact[0]).abs() < 1e-9, "{x:?}");
    }

    #[test]
    fn a_huge_step_diverges_and_says_so() {
        let mut s = fixture();
        s.sim.dt = 0.05;
        s.sim.steps = 100;
        let tr = simulate(&s);
        assert_eq!(tr.stop, Stop::Diverged);
        assert!(matches!(tr.events.last(), Some(Event::Diverged { .. })));
        assert!(!tr.holds());
    }
}
