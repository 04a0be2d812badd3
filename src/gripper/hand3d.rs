//! The three-finger hand in 3D: the fingers of [`super::spatial`] close on an object
//! that is fixed or free, through capsule contacts with friction, and the final
//! contacts are judged by [`super::quality`].
//!
//! Each finger is the planar model with its two-phase controller, unchanged: the
//! contacts enter its equations as the joint torques τ_j = a·((p − j) × F) of the
//! forces F on its links (a the joint axis, j the joint), and gravity as its
//! components in the finger's plane (the bearings take the rest). The spread joints
//! are position-controlled and held at the pre-shape, so they do not move. The
//! knuckle is fixed to the palm: it can push the object but does not move.
//!
//! Links of different fingers push each other apart by the same contact law, so
//! fingers cannot pass through each other; links of one finger are jointed and
//! skipped.
//!
//! One RK4 step advances every finger and the object together; each finger's tendon
//! force is held over the step, as in the single finger's simulation.

use super::body::{axes, quaternion_of, shifted, Body, BodyState, Load};
use super::config::Setup;
use super::control::{tendon_force, Phase, SwitchWatch};
use super::friction::ContactLaw;
use super::geometry::{capsule_overlap, cross, dot, sub, Segment, Solid};
use super::model::Trig;
use super::quality::{self, Contact, QualityError};
use super::sim::{Event, Forces, Link, Plant, Sample, Stop, Trajectory, MAX_EVENTS};
use super::spatial::{Chain, Mount};

/// One finger of the hand: where it sits, its pre-shape, and its planar set-up
/// (finger, controller, time step, initial joints; the set-up's own object and
/// gravity are not used).
#[derive(Debug, Clone)]
pub struct SpatialFinger {
    pub name: &'static str,
    pub mount: Mount,
    pub spread: f64,
    pub setup: Setup,
}

/// The hand and its object.
#[derive(Debug, Clone)]
pub struct SpatialHand {
    pub fingers: Vec<SpatialFinger>,
    /// Every link's capsule radius (m).
    pub link_radius: f64,
    /// The object's shape and initial pose; its centre is its centre of mass.
    pub object: Solid,
    /// Mass and inertia; the weight is m g whether or not the object is free.
    pub body: Body,
    /// Whether the object moves (6 DOF) or is held fixed while the fingers close.
    pub free: bool,
    /// When a free object is let go (s): until then it is held where it is, as on
    /// the fixture the hand picks it from, so that the fingers close on it first.
    pub release: f64,
    pub law: ContactLaw,
    /// Gravity in the palm frame (m/s²): the hand's orientation in the world.
    pub gravity: [f64; 3],
    pub dt: f64,
    pub steps: u64,
    /// Steps between recorded samples; t = 0 and the last step are recorded.
    pub sample_every: u64,
    /// End the run once the hand is at rest ([`REST_SPEED`]) rather than at `steps`.
    pub stop_at_rest: bool,
    /// The length that scales torques into forces in ε (m).
    pub torque_length: f64,
}

/// The hand is at rest when every finger is in phase 2, the object has been let
/// go (if it is free), and every joint speed (rad/s) and the object's speeds (m/s,
/// rad/s) have stayed below this for [`REST_HOLD`]. The grasps settle
/// exponentially, with time constants of tens of milliseconds, so at this speed
/// the rest of the run changes nothing the verdict reads: on the built-in grasps
/// the joints end within 1e-6 rad, and the contact forces within 1e-5 N, of a
/// whole 3 s run, which takes three times as long.
pub const REST_SPEED: f64 = 1e-5;

/// How long (s) the hand must stay below [`REST_SPEED`] to count as at rest.
pub const REST_HOLD: f64 = 0.05;

/// The links of a finger, in the order of [`LINKS`].
pub const LINKS: [&str; 3] = ["knuckle", "middle", "distal"];

/// A link's contact with the object at the end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkContact {
    /// Normal force (N).
    pub force: f64,
    /// On the object's surface, palm frame (m).
    pub point: [f64; 3],
    /// Unit, into the object.
    pub normal: [f64; 3],
}

#[derive(Debug, Clone, PartialEq)]
pub struct FingerEnd {
    pub q: [f64; 2],
    pub qd: [f64; 2],
    pub phase: Phase,
    /// When phase 2 began (s).
    pub switched_at: Option<f64>,
    /// Knuckle, middle, distal.
    pub contacts: [Option<LinkContact>; 3],
    /// When each link first touched the object (s), and how often it let go.
    pub first_touch: [Option<f64>; 3],
    pub losses: [u32; 3],
}

/// The outcome of a grasp and its verdict.
#[derive(Debug, Clone, PartialEq)]
pub struct SpatialGrasp {
    pub fingers: Vec<FingerEnd>,
    /// Where the object presses on the palm at the end (the palm's contacts are
    /// the hand's as much as the fingers' are, and a power grasp needs them).
    pub palm: Vec<LinkContact>,
    /// Each finger's samples and events, as the single finger records them (the
    /// contact events are the middle's and the distal's).
    pub trajectories: Vec<Trajectory>,
    /// The object's state at each sample time.
    pub path: Vec<(f64, BodyState)>,
    pub object: BodyState,
    /// The deepest overlap of two links of different fingers over the whole run (m).
    pub max_link_penetration: f64,
    pub diverged: bool,
    pub verdict: Verdict,
}

/// Which condition decided the verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Decided {
    /// Force-closed and the weight held: it holds.
    Both,
    ForceClosure,
    Weight,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    pub holds: bool,
    pub force_closure: bool,
    pub epsilon: f64,
    pub weight_held: bool,
    /// The largest extra force (N) along −x, +x, −y, +y, −z, +z of the palm frame the
    /// grasp resists with the contact forces it has, on top of the weight; None where
    /// the weight alone is not held.
    pub disturbance: Option<[f64; 6]>,
    pub decided_by: Decided,
}

/// Everything a state produces: the fingers' forces and the object's load.
struct Evaluation {
    forces: Vec<Forces>,
    load: Load,
    contacts: Vec<[Option<LinkContact>; 3]>,
    /// The object's points pressed on the palm.
    palm: Vec<LinkContact>,
    link_overlap: f64,
}

/// The hand's state.
#[derive(Debug, Clone, Copy)]
struct Joint {
    q: [f64; 2],
    w: [f64; 2],
}

/// One finger's recorded samples and events.
#[derive(Debug, Clone, Default)]
struct Record {
    samples: Vec<Sample>,
    events: Vec<Event>,
    truncated: bool,
}

impl Record {
    fn event(&mut self, e: Event) {
        if self.events.len() < MAX_EVENTS {
            self.events.push(e);
        } else {
            self.truncated = true;
        }
    }
}

fn sample(t: f64, j: &Joint, fa: f64, phase: Phase, f: &Forces) -> Sample {
    Sample {
        t,
        q: j.q,
        qd: j.w,
        fa,
        phase,
        contact: f.normal,
        // + 0.0: no contact gives 0, not −0.
        tau_c: [0.0 - f.ext[0], 0.0 - f.ext[1]],
    }
}

/// The axes of a finger's knuckle, middle and distal links.
fn links(c: &Chain) -> [Segment; 3] {
    [
        Segment {
            a: c.base,
            b: c.middle_joint,
        },
        Segment {
            a: c.middle_joint,
            b: c.distal_joint,
        },
        Segment {
            a: c.distal_joint,
            b: c.tip,
        },
    ]
}

/// The velocity of link `link`'s material point p, and the joint torques of a force
/// F there: the Jacobian's two columns at p.
fn jacobian(c: &Chain, link: usize, p: [f64; 3]) -> [[f64; 3]; 2] {
    let col = |joint: [f64; 3]| cross(c.axis, sub(p, joint));
    match link {
        0 => [[0.0; 3]; 2],
        1 => [col(c.middle_joint), [0.0; 3]],
        _ => [col(c.middle_joint), col(c.distal_joint)],
    }
}

/// The inverse mass (1/kg) that a finger's point `p` on `link` has along the
/// tangent plane of the normal `n`: the trace of J M⁻¹ Jᵀ on that plane, J the
/// point's Jacobian and M the finger's mass matrix (m11, m12, m22).
fn tangent_mobility(chain: &Chain, link: usize, p: [f64; 3], n: [f64; 3], m: [f64; 3]) -> f64 {
    let jac = jacobian(chain, link, p);
    let det = m[0] * m[2] - m[1] * m[1];
    if det <= 0.0 {
        return 0.0;
    }
    let g = |a: usize, b: usize| dot(jac[a], jac[b]) - dot(jac[a], n) * dot(jac[b], n);
    (m[2] * g(0, 0) - 2.0 * m[1] * g(0, 1) + m[0] * g(1, 1)) / det
}

impl SpatialHand {
    fn plants(&self) -> Vec<Plant> {
        self.fingers
            .iter()
            .map(|f| {
                let h = f.mount.closing(f.spread);
                let mut setup = f.setup.clone();
                setup.object = None;
                // The finger's frame is (z, h): gravity's components there.
                setup.sim.gravity = [self.gravity[2], dot(self.gravity, h)];
                Plant::new(&setup)
            })
            .collect()
    }

    /// Each finger's closing direction: the spreads hold still over a grasp.
    fn closings(&self) -> Vec<[f64; 3]> {
        self.fingers
            .iter()
            .map(|f| f.mount.closing(f.spread))
            .collect()
    }

    /// Whether the object moves at time t: it is free and has been let go.
    pub fn object_moves_at(&self, t: f64) -> bool {
        self.free && t >= self.release - 1e-12
    }

    fn evaluate(
        &self,
        plants: &[Plant],
        closings: &[[f64; 3]],
        joints: &[Joint],
        object: &BodyState,
        object_moves: bool,
    ) -> Evaluation {
        let trigs: Vec<Trig> = joints.iter().map(|j| Trig::new(j.q[0], j.q[1])).collect();
        let chains: Vec<Chain> = self
            .fingers
            .iter()
            .zip(closings)
            .zip(&trigs)
            .map(|((f, &h), t)| f.mount.chain_at(&f.setup.finger, h, t))
            .collect();
        let solid = Solid {
            centre: object.position,
            axes: axes(object.orientation),
            ..self.object
        };
        let mut forces: Vec<Forces> = plants
            .iter()
            .zip(joints)
            .zip(&trigs)
            .map(|((p, j), t)| p.forces_with(t, j.q, j.w))
            .collect();
        let mut load = ([0.0; 3], [0.0; 3]);
        let mut contacts = vec![[None; 3]; joints.len()];
        let velocity = |chain: &Chain, j: &Joint, link: usize, p: [f64; 3]| {
            let jac = jacobian(chain, link, p);
            [0, 1, 2].map(|k| jac[0][k] * j.w[0] + jac[1][k] * j.w[1])
        };
        // The object's share of a contact's tangent mobility, for the friction's
        // step limit; a fixed object, or a free one not yet let go, does not move.
        let object_mobility = |p: [f64; 3], n: [f64; 3]| {
            if object_moves {
                self.body.tangent_mobility(object, p, n)
            } else {
                0.0
            }
        };
        let push = |f: &mut Forces, chain: &Chain, link: usize, p: [f64; 3], force: [f64; 3]| {
            let jac = jacobian(chain, link, p);
            f.ext[0] += dot(jac[0], force);
            f.ext[1] += dot(jac[1], force);
        };
        for (i, chain) in chains.iter().enumerate() {
            for (link, segment) in links(chain).iter().enumerate() {
                let Some(t) = solid.touch(segment, self.link_radius) else {
                    continue;
                };
                let v = sub(
                    velocity(chain, &joints[i], link, t.point),
                    Body::point_velocity(object, t.point),
                );
                let mobility = tangent_mobility(chain, link, t.point, t.normal, forces[i].mass);
                let on_link = self.law.force_stepped(
                    t.depth,
                    t.normal,
                    v,
                    mobility + object_mobility(t.point, t.normal),
                    self.dt,
                );
                push(&mut forces[i], chain, link, t.point, on_link);
                let r = sub(t.point, object.position);
                let on_object = on_link.map(|x| -x);
                let tau = cross(r, on_object);
                for k in 0..3 {
                    load.0[k] += on_object[k];
                    load.1[k] += tau[k];
                }
                if link > 0 {
                    forces[i].normal[link - 1] = dot(on_link, t.normal).max(0.0);
                    forces[i].touching[link - 1] = true;
                }
                contacts[i][link] = Some(LinkContact {
                    force: dot(on_link, t.normal).max(0.0),
                    point: t.point,
                    normal: t.normal.map(|x| -x),
                });
            }
        }
        // The palm is the plane z = 0 and nothing passes through it: the object's
        // points below it, and the moving links' joints and tips nearer to it than
        // their radius, are pushed back out along +z.
        let up = [0.0, 0.0, 1.0];
        let mut palm = Vec::new();
        for p in solid.leading_points([0.0, 0.0, -1.0]) {
            if p[2] >= 0.0 {
                continue;
            }
            let on_object = self.law.force_stepped(
                -p[2],
                up,
                Body::point_velocity(object, p),
                object_mobility(p, up),
                self.dt,
            );
            let tau = cross(sub(p, object.position), on_object);
            for k in 0..3 {
                load.0[k] += on_object[k];
                load.1[k] += tau[k];
            }
            palm.push(LinkContact {
                force: on_object[2].max(0.0),
                point: p,
                normal: up,
            });
        }
        let mut link_overlap = 0.0_f64;
        for (i, chain) in chains.iter().enumerate() {
            for (link, p) in [(1, chain.distal_joint), (2, chain.tip)] {
                let depth = self.link_radius - p[2];
                if depth <= 0.0 {
                    continue;
                }
                link_overlap = link_overlap.max(depth);
                let mobility = tangent_mobility(chain, link, p, up, forces[i].mass);
                let on_link = self.law.force_stepped(
                    depth,
                    up,
                    velocity(chain, &joints[i], link, p),
                    mobility,
                    self.dt,
                );
                push(&mut forces[i], chain, link, p, on_link);
            }
        }
        for i in 0..chains.len() {
            for j in i + 1..chains.len() {
                let (li, lj) = (links(&chains[i]), links(&chains[j]));
                for (a, sa) in li.iter().enumerate() {
                    for (b, sb) in lj.iter().enumerate() {
                        let Some((depth, pa, pb)) =
                            capsule_overlap(sa, self.link_radius, sb, self.link_radius)
                        else {
                            continue;
                        };
                        link_overlap = link_overlap.max(depth);
                        let d = sub(pa, pb);
                        let l = dot(d, d).sqrt();
                        if l == 0.0 {
                            continue;
                        }
                        let n = d.map(|x| x / l);
                        let mid = [0, 1, 2].map(|k| 0.5 * (pa[k] + pb[k]));
                        let v = sub(
                            velocity(&chains[i], &joints[i], a, mid),
                            velocity(&chains[j], &joints[j], b, mid),
                        );
                        let mobility = tangent_mobility(&chains[i], a, mid, n, forces[i].mass)
                            + tangent_mobility(&chains[j], b, mid, n, forces[j].mass);
                        let on_a = self.law.force_stepped(depth, n, v, mobility, self.dt);
                        push(&mut forces[i], &chains[i], a, mid, on_a);
                        push(&mut forces[j], &chains[j], b, mid, on_a.map(|x| -x));
                    }
                }
            }
        }
        Evaluation {
            forces,
            load,
            contacts,
            palm,
            link_overlap,
        }
    }

    /// Simulates the grasp and judges it.
    pub fn grasp(&self) -> Result<SpatialGrasp, QualityError> {
        let plants = self.plants();
        let closings = self.closings();
        let mut joints: Vec<Joint> = self
            .fingers
            .iter()
            .map(|f| Joint {
                q: f.setup.sim.initial,
                w: f.setup.sim.initial_velocity,
            })
            .collect();
        let mut object = BodyState {
            position: self.object.centre,
            orientation: quaternion_of(self.object.axes),
            velocity: [0.0; 3],
            angular_velocity: [0.0; 3],
        };
        let n = joints.len();
        let mut phases = vec![Phase::Middle; n];
        let mut watches = vec![SwitchWatch::new(); n];
        let mut switched_at = vec![None; n];
        let mut first_touch = vec![[None; 3]; n];
        let mut losses = vec![[0u32; 3]; n];
        let mut touching = vec![[false; 3]; n];
        let mut max_overlap = 0.0_f64;
        let mut diverged = false;
        let mut records = vec![Record::default(); n];
        let mut path = Vec::new();
        let dt = self.dt;
        let every = self.sample_every.max(1);
        let hold = (REST_HOLD / dt).ceil() as u64;
        let mut still = 0;
        let mut step = 0;
        loop {
            let t = step as f64 * dt;
            let moving = self.object_moves_at(t);
            let gravity = if moving { self.gravity } else { [0.0; 3] };
            let e = self.evaluate(&plants, &closings, &joints, &object, moving);
            max_overlap = max_overlap.max(e.link_overlap);
            for i in 0..n {
                for link in 0..3 {
                    let on = e.contacts[i][link].is_some();
                    if on && first_touch[i][link].is_none() {
                        first_touch[i][link] = Some(t);
                    }
                    if touching[i][link] && !on {
                        losses[i][link] += 1;
                    }
                    if touching[i][link] != on && link > 0 {
                        let link = if link == 1 {
                            Link::Middle
                        } else {
                            Link::Distal
                        };
                        records[i].event(Event::Contact { t, link, on });
                    }
                    touching[i][link] = on;
                }
            }
            let fa: Vec<f64> = (0..n)
                .map(|i| {
                    let f = &e.forces[i];
                    let c = &self.fingers[i].setup.control;
                    tendon_force(
                        c,
                        &plants[i].dynamics,
                        phases[i],
                        joints[i].q,
                        joints[i].w,
                        f.bias,
                        f.passive,
                    )
                })
                .collect();
            let at_rest = self.stop_at_rest && still >= hold;
            let last = step == self.steps || at_rest;
            if step % every == 0 || last {
                for i in 0..n {
                    let sample = sample(t, &joints[i], fa[i], phases[i], &e.forces[i]);
                    records[i].samples.push(sample);
                }
                path.push((t, object));
            }
            if last {
                break;
            }
            let derivative = |joints: &[Joint], object: &BodyState, e: &Evaluation| {
                let dj: Vec<Joint> = (0..n)
                    .map(|i| Joint {
                        q: joints[i].w,
                        w: plants[i].accel(&e.forces[i], fa[i]),
                    })
                    .collect();
                let load = if moving { e.load } else { ([0.0; 3], [0.0; 3]) };
                (dj, self.body.derivative(object, load, gravity))
            };
            let shift = |d: &(Vec<Joint>, BodyState), h: f64| {
                let js: Vec<Joint> = joints
                    .iter()
                    .zip(&d.0)
                    .map(|(j, dj)| Joint {
                        q: [j.q[0] + h * dj.q[0], j.q[1] + h * dj.q[1]],
                        w: [j.w[0] + h * dj.w[0], j.w[1] + h * dj.w[1]],
                    })
                    .collect();
                let o = if moving {
                    shifted(&object, &d.1, h)
                } else {
                    object
                };
                (js, o)
            };
            let k1 = derivative(&joints, &object, &e);
            let (j2, o2) = shift(&k1, dt / 2.0);
            let k2 = derivative(
                &j2,
                &o2,
                &self.evaluate(&plants, &closings, &j2, &o2, moving),
            );
            let (j3, o3) = shift(&k2, dt / 2.0);
            let k3 = derivative(
                &j3,
                &o3,
                &self.evaluate(&plants, &closings, &j3, &o3, moving),
            );
            let (j4, o4) = shift(&k3, dt);
            let k4 = derivative(
                &j4,
                &o4,
                &self.evaluate(&plants, &closings, &j4, &o4, moving),
            );
            let s = dt / 6.0;
            for (i, joint) in joints.iter_mut().enumerate() {
                let mix = |f: fn(&Joint) -> [f64; 2], k: usize| {
                    f(&k1.0[i])[k] + 2.0 * f(&k2.0[i])[k] + 2.0 * f(&k3.0[i])[k] + f(&k4.0[i])[k]
                };
                *joint = Joint {
                    q: [0, 1].map(|k| joint.q[k] + s * mix(|j| j.q, k)),
                    w: [0, 1].map(|k| joint.w[k] + s * mix(|j| j.w, k)),
                };
            }
            if moving {
                let mut sum = k1.1;
                for (d, weight) in [(&k2.1, 2.0), (&k3.1, 2.0), (&k4.1, 1.0)] {
                    sum = shifted(&sum, d, weight);
                }
                object = shifted(&object, &sum, s);
                let norm = object.orientation.iter().map(|v| v * v).sum::<f64>().sqrt();
                object.orientation.iter_mut().for_each(|v| *v /= norm);
            }
            let finite = joints
                .iter()
                .flat_map(|j| j.q.iter().chain(&j.w))
                .chain(&object.position)
                .chain(&object.velocity)
                .all(|x| x.is_finite() && x.abs() < 1e6);
            step += 1;
            let t = step as f64 * dt;
            let slow = |v: &[f64]| v.iter().all(|x| x.abs() < REST_SPEED);
            let resting = phases.iter().all(|&p| p == Phase::Distal)
                && joints.iter().all(|j| slow(&j.w))
                && (!self.free
                    || (moving && slow(&object.velocity) && slow(&object.angular_velocity)));
            still = if resting { still + 1 } else { 0 };
            if !finite {
                diverged = true;
                records
                    .iter_mut()
                    .for_each(|r| r.event(Event::Diverged { t }));
                break;
            }
            for i in 0..n {
                if phases[i] == Phase::Middle {
                    let c = &self.fingers[i].setup.control;
                    if let Some(reason) = watches[i].check(c, t, joints[i].q[0], joints[i].w[0]) {
                        phases[i] = Phase::Distal;
                        switched_at[i] = Some(t);
                        records[i].event(Event::PhaseSwitch { t, reason });
                    }
                }
            }
        }
        let t = step as f64 * dt;
        let e = self.evaluate(
            &plants,
            &closings,
            &joints,
            &object,
            self.object_moves_at(t),
        );
        let trajectories: Vec<Trajectory> = records
            .into_iter()
            .enumerate()
            .map(|(i, r)| {
                let c = &self.fingers[i].setup.control;
                let fa = tendon_force(
                    c,
                    &plants[i].dynamics,
                    phases[i],
                    joints[i].q,
                    joints[i].w,
                    e.forces[i].bias,
                    e.forces[i].passive,
                );
                let final_state = sample(t, &joints[i], fa, phases[i], &e.forces[i]);
                let switch_state = switched_at[i]
                    .and_then(|ts| r.samples.iter().find(|s| s.t >= ts - 1e-12).copied());
                Trajectory {
                    samples: r.samples,
                    events: r.events,
                    events_truncated: r.truncated,
                    final_state,
                    switch_state,
                    stop: if diverged {
                        Stop::Diverged
                    } else if step < self.steps {
                        Stop::Rest
                    } else {
                        Stop::Duration
                    },
                    settled: !diverged && joints[i].w.iter().all(|x| x.abs() < c.settle_velocity),
                }
            })
            .collect();
        let fingers: Vec<FingerEnd> = (0..n)
            .map(|i| FingerEnd {
                q: joints[i].q,
                qd: joints[i].w,
                phase: phases[i],
                switched_at: switched_at[i],
                contacts: e.contacts[i],
                first_touch: first_touch[i],
                losses: losses[i],
            })
            .collect();
        let verdict = self.verdict(&fingers, &e.palm, &object)?;
        Ok(SpatialGrasp {
            fingers,
            palm: e.palm,
            trajectories,
            path,
            object,
            max_link_penetration: max_overlap.max(e.link_overlap),
            diverged,
            verdict,
        })
    }

    /// Force closure and ε of the final contacts, the weight held with the forces
    /// they have, and the disturbance limits.
    pub fn verdict(
        &self,
        fingers: &[FingerEnd],
        palm: &[LinkContact],
        object: &BodyState,
    ) -> Result<Verdict, QualityError> {
        let w = self.wrenches(fingers, palm, object);
        let epsilon = quality::epsilon(&w)?;
        let m = self.body.mass;
        let weight = [
            m * self.gravity[0],
            m * self.gravity[1],
            m * self.gravity[2],
            0.0,
            0.0,
            0.0,
        ];
        let weight_held = quality::holds(&w, weight)?;
        let disturbance = if weight_held {
            let mut out = [0.0; 6];
            for (k, slot) in out.iter_mut().enumerate() {
                let mut d = [0.0; 6];
                d[k / 2] = if k % 2 == 0 { -1.0 } else { 1.0 };
                *slot = quality::max_disturbance(&w, weight, d)?.unwrap_or(0.0);
            }
            Some(out)
        } else {
            None
        };
        let force_closure = epsilon > 0.0;
        let decided_by = match (force_closure, weight_held) {
            (true, true) => Decided::Both,
            (false, _) => Decided::ForceClosure,
            (true, false) => Decided::Weight,
        };
        Ok(Verdict {
            holds: force_closure && weight_held,
            force_closure,
            epsilon,
            weight_held,
            disturbance,
            decided_by,
        })
    }
}

impl SpatialHand {
    /// The primitive wrenches of the final contacts that press, the fingers' and
    /// the palm's, each able to push as hard as it does, about the object's centre
    /// of mass.
    pub fn wrenches(
        &self,
        fingers: &[FingerEnd],
        palm: &[LinkContact],
        object: &BodyState,
    ) -> quality::Wrenches<6> {
        let contacts: Vec<Contact<3>> = fingers
            .iter()
            .flat_map(|f| f.contacts.iter().flatten())
            .chain(palm)
            .filter(|c| c.force > 0.0)
            .map(|c| Contact {
                point: c.point,
                normal: c.normal,
                mu: self.law.mu,
                max_normal_force: c.force,
            })
            .collect();
        quality::spatial_wrenches(&contacts, object.position, self.torque_length)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gripper::hand_config::parse_gripper;

    /// The 15° pre-shape of fixtures/gripper.toml.
    const SPREAD_DEG: f64 = 15.0;

    fn cylinder_hand(free: bool) -> SpatialHand {
        let mut h = parse_gripper(include_str!("../../fixtures/gripper.toml"))
            .unwrap()
            .hand;
        h.free = free;
        h
    }

    /// Fig. 15a's pre-shape: the opposing fingers turned apart about the palm
    /// normal widen the grasp along the cylinder (a larger ε); turned towards each
    /// other they meet, and the link–link contact keeps them from passing through.
    #[test]
    fn spreading_the_fingers_apart_widens_the_grasp() {
        let with_spread = |degrees: f64| {
            let mut h = cylinder_hand(false);
            h.fingers[1].spread = degrees.to_radians();
            h.fingers[2].spread = -degrees.to_radians();
            h.grasp().unwrap()
        };
        let (flat, spread) = (with_spread(0.0), with_spread(SPREAD_DEG));
        assert!(
            spread.verdict.epsilon > flat.verdict.epsilon * 1.03,
            "{:?}",
            spread.verdict
        );
        assert_eq!(flat.max_link_penetration, 0.0);
        let inward = with_spread(-10.0);
        assert!(
            inward.max_link_penetration > 0.0 && inward.max_link_penetration < 2e-3,
            "{}",
            inward.max_link_penetration
        );
    }

    /// Stopping once the hand is at rest changes nothing the verdict reads: on the
    /// built-in cylinder and box, the run ends before half of its 3 s, and the
    /// joints and ε equal those of the whole run to 1e-6, the contact forces to
    /// 1e-5 N.
    #[test]
    fn stopping_at_rest_keeps_the_whole_runs_result() {
        for text in [
            include_str!("../../fixtures/gripper.toml"),
            include_str!("../../fixtures/gripper-box.toml"),
        ] {
            let hand = parse_gripper(text).unwrap().hand;
            let whole = SpatialHand {
                stop_at_rest: false,
                ..hand.clone()
            }
            .grasp()
            .unwrap();
            let rest = hand.grasp().unwrap();
            let ran = rest.path.last().unwrap().0;
            assert!(ran < 1.5, "{ran} s");
            assert_eq!(whole.path.last().unwrap().0, 3.0);
            for (tr, w) in rest.trajectories.iter().zip(&whole.trajectories) {
                assert_eq!((tr.stop, w.stop), (Stop::Rest, Stop::Duration));
                assert!(tr.settled && tr.holds());
            }
            for (a, b) in rest.fingers.iter().zip(&whole.fingers) {
                for k in 0..2 {
                    assert!((a.q[k] - b.q[k]).abs() < 1e-6, "{a:?} {b:?}");
                }
                for (x, y) in a.contacts.iter().zip(&b.contacts) {
                    match (x, y) {
                        (Some(x), Some(y)) => {
                            assert!((x.force - y.force).abs() < 1e-5, "{} {}", x.force, y.force)
                        }
                        (None, None) => {}
                        _ => panic!("the contact sets differ: {a:?} {b:?}"),
                    }
                }
            }
            let (v, w) = (&rest.verdict, &whole.verdict);
            assert_eq!((v.holds, v.decided_by), (w.holds, w.decided_by));
            assert!((v.epsilon - w.epsilon).abs() < 1e-6, "{v:?} {w:?}");
        }
    }

    /// The cylinder 100 mm out from the palm: the middle links stop on its near
    /// half, phase 2 curls the distals over its far half, and every link of every
    /// finger ends on it, pressing; the grasp is force-closed and holds the weight,
    /// and no two fingers overlap.
    #[test]
    fn the_fixed_cylinder_is_wrapped_by_every_middle_and_distal() {
        let g = cylinder_hand(false).grasp().unwrap();
        assert!(!g.diverged);
        for f in &g.fingers {
            let [_, middle, distal] = f.contacts;
            assert!(middle.is_some_and(|c| c.force > 0.5), "{f:?}");
            assert!(distal.is_some_and(|c| c.force > 0.5), "{f:?}");
            // Phase 2 began once the middle link had been stopped by the object.
            let switched = f.switched_at.expect("phase 2");
            assert!(f.first_touch[1].is_some_and(|t| t < switched));
        }
        let v = &g.verdict;
        assert!(v.holds && v.force_closure && v.weight_held, "{v:?}");
        assert_eq!(v.decided_by, Decided::Both);
        assert!(v.epsilon > 0.01, "{v:?}");
        assert!(g.max_link_penetration < 1e-4);
        // Pulling the object out of the hand (+z, with gravity) is resisted by the
        // distals' push; pushing it into the palm (−z) only by friction.
        let d = v.disturbance.expect("the weight is held");
        assert!(d.iter().all(|&x| x > 0.0), "{d:?}");
    }

    /// fixtures/gripper-free.toml: a 60 mm cylinder on the palm of the hand facing
    /// down, let go once the fingers have closed. The middle links hold it against
    /// the palm, so it stays within 3 mm of where it was let go and comes to rest;
    /// the grasp is force-closed by the palm's push with the fingers', and not by the
    /// fingers' alone.
    #[test]
    fn a_free_cylinder_on_the_palm_is_held_there_once_let_go() {
        let h = parse_gripper(include_str!("../../fixtures/gripper-free.toml"))
            .unwrap()
            .hand;
        assert!(h.free && h.gravity[2] > 0.0);
        let g = h.grasp().unwrap();
        let released = g.path.iter().find(|(t, _)| *t >= h.release).unwrap().1;
        let moved = sub(g.object.position, released.position);
        assert!(dot(moved, moved).sqrt() < 3e-3, "{moved:?}");
        // At rest, not turning: the friction's step limit counts the object's
        // rotation, without which the palm's friction chattered and spun the
        // cylinder about its axis at 9°/s.
        assert!(
            dot(g.object.velocity, g.object.velocity).sqrt() < 1e-4,
            "{:?}",
            g.object
        );
        let w = g.object.angular_velocity;
        assert!(dot(w, w).sqrt() < 1e-3, "{:?}", g.object);
        let turned = 2.0
            * dot4(g.object.orientation, released.orientation)
                .abs()
                .acos();
        assert!(turned.to_degrees() < 2.0, "turned {turned} rad");
        assert!(
            g.palm.iter().filter(|c| c.force > 0.5).count() == 2,
            "{:?}",
            g.palm
        );
        for f in &g.fingers {
            assert!(f.contacts[1].is_some_and(|c| c.force > 1.0), "{f:?}");
        }
        let v = &g.verdict;
        assert!(v.holds && v.force_closure && v.weight_held, "{v:?}");
        let fingers_alone = h.wrenches(&g.fingers, &[], &g.object);
        assert_eq!(quality::epsilon(&fingers_alone).unwrap(), 0.0);
    }

    /// Until it is let go, a free object is held by the fixture: the fingers close
    /// on it exactly as on a fixed one, sample for sample (the friction's step limit
    /// used to count the object's mobility before the release, which softened the
    /// friction on the held object).
    #[test]
    fn a_free_object_not_yet_let_go_is_a_fixed_one() {
        let mut held = parse_gripper(include_str!("../../fixtures/gripper-free.toml"))
            .unwrap()
            .hand;
        held.release = 1.0;
        held.steps = (1.0 / held.dt).round() as u64;
        held.stop_at_rest = false;
        let mut fixed = held.clone();
        fixed.free = false;
        let (a, b) = (held.grasp().unwrap(), fixed.grasp().unwrap());
        assert_eq!(a.path.len(), b.path.len());
        for (ta, tb) in a.trajectories.iter().zip(&b.trajectories) {
            // Every sample but the last: at t = 1 s the free object is let go.
            let n = ta.samples.len() - 1;
            assert!(n > 50 && ta.samples.len() == tb.samples.len());
            let differ = (0..n).find(|&k| ta.samples[k] != tb.samples[k]);
            assert_eq!(differ, None, "the first sample that differs");
        }
        // The comparison covers contacts, where friction acts on the held object.
        let touched = |t: &Trajectory| t.samples.iter().any(|s| s.contact[0] > 1.0);
        assert!(b.trajectories.iter().all(touched));
    }

    fn dot4(a: [f64; 4], b: [f64; 4]) -> f64 {
        (0..4).map(|k| a[k] * b[k]).sum::<f64>().min(1.0)
    }

    /// Let go 100 mm out, a 60 mm cylinder is pulled in by the distals, which the
    /// fixture no longer resists, until it lands on the palm; there it is held as
    /// in the grasp above.
    #[test]
    fn a_free_cylinder_let_go_further_out_is_pulled_onto_the_palm_and_held() {
        let text = include_str!("../../fixtures/gripper-free.toml")
            .replace("center = [0.0, 0.0, 0.03]", "center = [0.0, 0.0, 0.1]");
        let h = parse_gripper(&text).unwrap().hand;
        let g = h.grasp().unwrap();
        assert!((g.object.position[2] - 0.03).abs() < 3e-3, "{:?}", g.object);
        assert!(g.palm.iter().any(|c| c.force > 0.5));
        assert!(g.verdict.holds, "{:?}", g.verdict);
    }

    /// Where the cylinder sits closer to the palm, only the middle links reach it:
    /// every contact pushes towards the palm and nothing pushes back, so the grasp is
    /// not force-closed. Across placements, force closure by the hull agrees with
    /// force closure by linear programming (an independent test of ε > 0).
    #[test]
    fn placements_closer_to_the_palm_are_not_closed_and_both_tests_agree() {
        for (z, closed) in [(0.08, false), (0.09, false), (0.1, true), (0.105, true)] {
            let mut h = cylinder_hand(false);
            h.object.centre[2] = z;
            let g = h.grasp().unwrap();
            let w = h.wrenches(&g.fingers, &g.palm, &g.object);
            assert_eq!(g.verdict.force_closure, closed, "z {z}: {:?}", g.verdict);
            assert_eq!(quality::closed_by_lp(&w.wrenches), closed, "z {z}");
            let distals = g.fingers.iter().filter(|f| f.contacts[2].is_some()).count();
            assert_eq!(distals == 3, closed, "z {z}");
        }
    }
}
