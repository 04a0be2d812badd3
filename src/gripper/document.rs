//! grasp.json (`asmplan/grasp/v1`): what a grasp simulation produced. Written, never
//! read back by asmplan (tests decode it with their own strict types).
//!
//! For a finger.toml:
//! - `schema`, `input` ("finger"), `params` (the values the run used, radians and SI),
//! - `samples`: `{ "t", "q": [q2, q3], "qd": [..], "fa", "phase": 1|2, "contact": [normal
//!   force on middle, on distal], "tau_c": [τc at joint 2, at joint 3] }` with τc = −τext,
//!   every `sim.sample_every` steps from t = 0, and the last step,
//! - `events`: `{ "t", "kind", ... }`, kind one of `contact` / `contact_lost` (with
//!   `link`), `limit` / `limit_released` (with `joint` 2|3 and `stop` lower|upper),
//!   `phase_switch` (with `reason` settled|time), `diverged`; at most 10 000, then
//!   `events_truncated` is true,
//! - `switch` (the sample where phase 2 began, or null), `final` (the last state),
//!   `stop` (duration|diverged, or rest for a hand's finger), `settled`, `holds`.
//!
//! For a gripper.toml (`input` "hand"): `grasp`, `object_force` (`net` Σ F on the
//! object in the hand frame, `total` Σ |F|, `imbalance`, `tolerance`), `holds`, and
//! `fingers`: one block per finger (`name`, `base` with `origin`, `x_axis`, `y_axis`,
//! `spread`, `pushes` (contact point and force on the object, hand frame), and the
//! finger's own `params`, `samples`, `events`, … as above).

use serde::Serialize;

use super::config::{Control, Law, Setup, Switch};
use super::contact;
use super::control::SwitchReason;
use super::geometry::Shape;
use super::hand3d::{Decided, LinkContact, SpatialGrasp};
use super::hand_config::Gripper;
use super::sim::{Event, Sample, Stop, Trajectory};

/// A finger's grasp.json.
pub const SCHEMA: &str = "asmplan/grasp/v1";
/// A hand's grasp.json.
pub const SCHEMA_V2: &str = "asmplan/grasp/v2";

#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct SampleDoc {
    pub t: f64,
    pub q: [f64; 2],
    pub qd: [f64; 2],
    pub fa: f64,
    pub phase: u8,
    pub contact: [f64; 2],
    pub tau_c: [f64; 2],
}

impl From<&Sample> for SampleDoc {
    fn from(s: &Sample) -> SampleDoc {
        SampleDoc {
            t: s.t,
            q: s.q,
            qd: s.qd,
            fa: s.fa,
            phase: s.phase.number(),
            contact: s.contact,
            tau_c: s.tau_c,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct EventDoc {
    pub t: f64,
    pub kind: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub link: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub joint: Option<u8>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stop: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

impl From<&Event> for EventDoc {
    fn from(e: &Event) -> EventDoc {
        let mut d = EventDoc {
            t: 0.0,
            kind: String::new(),
            link: None,
            joint: None,
            stop: None,
            reason: None,
        };
        match *e {
            Event::Contact { t, link, on } => {
                d.t = t;
                d.kind = if on { "contact" } else { "contact_lost" }.into();
                d.link = Some(link.as_str().into());
            }
            Event::Limit {
                t,
                joint,
                upper,
                on,
            } => {
                d.t = t;
                d.kind = if on { "limit" } else { "limit_released" }.into();
                d.joint = Some(joint);
                d.stop = Some(if upper { "upper" } else { "lower" }.into());
            }
            Event::PhaseSwitch { t, reason } => {
                d.t = t;
                d.kind = "phase_switch".into();
                d.reason = Some(
                    match reason {
                        SwitchReason::Settled => "settled",
                        SwitchReason::Time => "time",
                    }
                    .into(),
                );
            }
            Event::Diverged { t } => {
                d.t = t;
                d.kind = "diverged".into();
            }
        }
        d
    }
}

/// The values a run used (after defaults), so a document says how it was made.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct ParamsDoc {
    pub lengths: [f64; 3],
    pub masses: [f64; 3],
    pub pulleys: [f64; 2],
    pub spring: f64,
    pub pretension: f64,
    pub limits: [f64; 2],
    pub limit_stiffness: f64,
    pub limit_damping: f64,
    pub law: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub force: Option<f64>,
    pub kp: f64,
    pub kv: f64,
    pub targets: [f64; 2],
    pub switch: String,
    pub switch_time: f64,
    pub settle: [f64; 3],
    pub dt: f64,
    pub duration: f64,
    pub gravity: [f64; 2],
    pub initial: [f64; 2],
    pub initial_velocity: [f64; 2],
    #[serde(skip_serializing_if = "Option::is_none")]
    pub object: Option<ObjectDoc>,
}

#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct ObjectDoc {
    pub shape: String,
    pub center: [f64; 2],
    #[serde(skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub size: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub angle: Option<f64>,
    pub stiffness: f64,
    pub damping: f64,
}

impl ObjectDoc {
    pub fn new(o: &super::contact::Object) -> ObjectDoc {
        let (shape, center, radius, size, angle) = match o.shape {
            contact::Shape::Cylinder { center, radius } => {
                ("cylinder", center, Some(radius), None, None)
            }
            contact::Shape::Box { center, half, axis } => (
                "box",
                center,
                None,
                Some([2.0 * half[0], 2.0 * half[1]]),
                Some(axis[1].atan2(axis[0])),
            ),
        };
        ObjectDoc {
            shape: shape.into(),
            center,
            radius,
            size,
            angle,
            stiffness: o.stiffness,
            damping: o.damping,
        }
    }
}

impl ParamsDoc {
    pub fn new(s: &Setup) -> ParamsDoc {
        let f = &s.finger;
        let c: &Control = &s.control;
        ParamsDoc {
            lengths: f.lengths,
            masses: f.masses,
            pulleys: f.pulleys,
            spring: f.spring,
            pretension: f.pretension,
            limits: f.limits,
            limit_stiffness: f.limit_stiffness,
            limit_damping: f.limit_damping,
            law: match c.law {
                Law::Impedance => "impedance",
                Law::Constant(_) => "constant",
            }
            .into(),
            force: match c.law {
                Law::Constant(x) => Some(x),
                Law::Impedance => None,
            },
            kp: c.kp,
            kv: c.kv,
            targets: c.targets,
            switch: match c.switch {
                Switch::Settle => "settle",
                Switch::Time => "time",
            }
            .into(),
            switch_time: c.switch_time,
            settle: [c.settle_velocity, c.settle_band, c.settle_hold],
            dt: s.sim.dt,
            duration: s.sim.steps as f64 * s.sim.dt,
            gravity: s.sim.gravity,
            initial: s.sim.initial,
            initial_velocity: s.sim.initial_velocity,
            object: s.object.as_ref().map(ObjectDoc::new),
        }
    }
}

/// One finger's run.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct FingerRun {
    pub params: ParamsDoc,
    pub samples: Vec<SampleDoc>,
    pub events: Vec<EventDoc>,
    pub events_truncated: bool,
    pub switch: Option<SampleDoc>,
    #[serde(rename = "final")]
    pub final_state: SampleDoc,
    pub stop: String,
    pub settled: bool,
    pub holds: bool,
}

impl FingerRun {
    pub fn new(s: &Setup, tr: &Trajectory) -> FingerRun {
        FingerRun {
            params: ParamsDoc::new(s),
            samples: tr.samples.iter().map(SampleDoc::from).collect(),
            events: tr.events.iter().map(EventDoc::from).collect(),
            events_truncated: tr.events_truncated,
            switch: tr.switch_state.as_ref().map(SampleDoc::from),
            final_state: SampleDoc::from(&tr.final_state),
            stop: match tr.stop {
                Stop::Duration => "duration",
                Stop::Diverged => "diverged",
                Stop::Rest => "rest",
            }
            .into(),
            settled: tr.settled,
            holds: tr.holds(),
        }
    }
}

/// grasp.json for one finger.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct FingerDoc {
    pub schema: String,
    pub input: String,
    #[serde(flatten)]
    pub run: FingerRun,
}

/// Where a finger sits on the palm and its pre-shape.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct HandFingerDoc {
    pub name: String,
    /// The knuckle's foot in the palm frame (m).
    pub base: [f64; 3],
    /// The closing direction at zero spread, about the palm normal (rad).
    pub heading: f64,
    /// The spread joint's angle, held through the grasp (rad).
    pub spread: f64,
    #[serde(flatten)]
    pub run: FingerRun,
}

/// The object as simulated: shape, pose at the start, mass.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct SolidDoc {
    /// cylinder, box or sphere.
    pub shape: String,
    /// The centre at the start (palm frame, m).
    pub center: [f64; 3],
    /// The object's own x, y, z axes in the palm frame (a cylinder's axis is its z).
    pub axes: [[f64; 3]; 3],
    #[serde(skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub length: Option<f64>,
    /// A box's edges along its own x, y, z (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub size: Option<[f64; 3]>,
    pub mass: f64,
    pub free: bool,
    pub release: f64,
}

/// The contact law every contact uses.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct ContactDoc {
    pub stiffness: f64,
    pub damping: f64,
    pub mu: f64,
    pub slip_speed: f64,
}

/// The object's pose at one sample time.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct PoseDoc {
    pub t: f64,
    /// Centre (palm frame, m).
    pub position: [f64; 3],
    /// Unit quaternion (w, x, y, z).
    pub orientation: [f64; 4],
}

/// One link's contact with the object at the end.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct LinkDoc {
    /// The normal force (N); 0 without contact.
    pub contact_force_n: f64,
    /// Where it touches the object (palm frame, mm), or null.
    pub contact_point_mm: Option<[f64; 3]>,
}

#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct LinksDoc {
    pub knuckle: LinkDoc,
    pub middle: LinkDoc,
    pub distal: LinkDoc,
}

#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct FinalFingerDoc {
    pub name: String,
    pub links: LinksDoc,
}

/// A point where the object presses on the palm at the end.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct PalmContactDoc {
    /// The normal force (N).
    pub contact_force_n: f64,
    /// Where it touches the palm (palm frame, mm).
    pub contact_point_mm: [f64; 3],
}

/// The hand at the end of the run.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct HandFinalDoc {
    pub fingers: Vec<FinalFingerDoc>,
    /// The object's points on the palm (empty when it does not touch it).
    pub palm: Vec<PalmContactDoc>,
    /// The deepest overlap of a link with a link of another finger or with the palm
    /// over the whole run (mm).
    pub max_link_penetration_mm: f64,
    /// The object's centre at the end (palm frame, mm).
    pub object_position_mm: [f64; 3],
}

/// The largest extra force (N) along each palm axis the grasp resists on top of the
/// weight, with the contact forces it has.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct DisturbanceDoc {
    pub minus_x: f64,
    pub plus_x: f64,
    pub minus_y: f64,
    pub plus_y: f64,
    pub minus_z: f64,
    pub plus_z: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct VerdictDoc {
    /// Force-closed and the weight held.
    pub holds: bool,
    pub force_closure: bool,
    /// The Ferrari–Canny ε: the radius of the largest ball about the origin in the
    /// hull of the contact wrenches (N; torques divided by `torque_length`).
    pub epsilon: f64,
    pub weight_held: bool,
    /// both, force_closure or weight: which condition decided `holds`.
    pub decided_by: String,
    /// Null when the weight is not held.
    pub disturbance_n: Option<DisturbanceDoc>,
}

/// grasp.json for a hand (`asmplan/grasp/v2`).
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct HandDoc {
    pub schema: String,
    pub input: String,
    /// cylindrical or cuboidal: the pre-shape used.
    pub grasp: String,
    pub object: SolidDoc,
    pub contact: ContactDoc,
    /// Every link's capsule radius (m).
    pub link_radius: f64,
    /// The length that turns torques into forces in ε (m).
    pub torque_length: f64,
    /// Gravity in the palm frame (m/s²).
    pub gravity: [f64; 3],
    pub fingers: Vec<HandFingerDoc>,
    /// The object's pose at every sample time.
    pub object_path: Vec<PoseDoc>,
    #[serde(rename = "final")]
    pub final_state: HandFinalDoc,
    pub verdict: VerdictDoc,
    pub holds: bool,
    /// The simulation left any sensible range and stopped.
    pub diverged: bool,
}

impl FingerDoc {
    pub fn new(s: &Setup, tr: &Trajectory) -> FingerDoc {
        FingerDoc {
            schema: SCHEMA.into(),
            input: "finger".into(),
            run: FingerRun::new(s, tr),
        }
    }
}

impl HandDoc {
    pub fn new(g: &Gripper, out: &SpatialGrasp) -> HandDoc {
        let h = &g.hand;
        let (shape, radius, length, size) = match h.object.shape {
            Shape::Sphere { radius } => ("sphere", Some(radius), None, None),
            Shape::Cylinder {
                radius,
                half_length,
            } => ("cylinder", Some(radius), Some(2.0 * half_length), None),
            Shape::Box { half } => ("box", None, None, Some(half.map(|x| 2.0 * x))),
        };
        let mm = |p: [f64; 3]| p.map(|x| x * 1e3);
        let link = |c: &Option<LinkContact>| LinkDoc {
            contact_force_n: c.map_or(0.0, |c| c.force),
            contact_point_mm: c.map(|c| mm(c.point)),
        };
        let v = &out.verdict;
        HandDoc {
            schema: SCHEMA_V2.into(),
            input: "hand".into(),
            grasp: g.grasp.as_str().into(),
            object: SolidDoc {
                shape: shape.into(),
                center: h.object.centre,
                axes: h.object.axes,
                radius,
                length,
                size,
                mass: h.body.mass,
                free: h.free,
                release: h.release,
            },
            contact: ContactDoc {
                stiffness: h.law.stiffness,
                damping: h.law.damping,
                mu: h.law.mu,
                slip_speed: h.law.slip_speed,
            },
            link_radius: h.link_radius,
            torque_length: h.torque_length,
            gravity: h.gravity,
            fingers: h
                .fingers
                .iter()
                .zip(&out.trajectories)
                .map(|(f, tr)| HandFingerDoc {
                    name: f.name.into(),
                    base: f.mount.base,
                    heading: f.mount.heading,
                    spread: f.spread,
                    run: FingerRun::new(&f.setup, tr),
                })
                .collect(),
            object_path: out
                .path
                .iter()
                .map(|(t, s)| PoseDoc {
                    t: *t,
                    position: s.position,
                    orientation: s.orientation,
                })
                .collect(),
            final_state: HandFinalDoc {
                fingers: h
                    .fingers
                    .iter()
                    .zip(&out.fingers)
                    .map(|(f, end)| FinalFingerDoc {
                        name: f.name.into(),
                        links: LinksDoc {
                            knuckle: link(&end.contacts[0]),
                            middle: link(&end.contacts[1]),
                            distal: link(&end.contacts[2]),
                        },
                    })
                    .collect(),
                palm: out
                    .palm
                    .iter()
                    .map(|c| PalmContactDoc {
                        contact_force_n: c.force,
                        contact_point_mm: mm(c.point),
                    })
                    .collect(),
                max_link_penetration_mm: out.max_link_penetration * 1e3,
                object_position_mm: mm(out.object.position),
            },
            verdict: VerdictDoc {
                holds: v.holds,
                force_closure: v.force_closure,
                epsilon: v.epsilon,
                weight_held: v.weight_held,
                decided_by: match v.decided_by {
                    Decided::Both => "both",
                    Decided::ForceClosure => "force_closure",
                    Decided::Weight => "weight",
                }
                .into(),
                disturbance_n: v.disturbance.map(|d| DisturbanceDoc {
                    minus_x: d[0],
                    plus_x: d[1],
                    minus_y: d[2],
                    plus_y: d[3],
                    minus_z: d[4],
                    plus_z: d[5],
                }),
            },
            holds: v.holds,
            diverged: out.diverged,
        }
    }
}
