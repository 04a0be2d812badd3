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
//!   `stop` (duration|diverged), `settled`, `holds`.
//!
//! For a gripper.toml (`input` "hand"): `grasp`, `object_force` (`net` Σ F on the
//! object in the hand frame, `total` Σ |F|, `imbalance`, `tolerance`), `holds`, and
//! `fingers`: one block per finger (`name`, `base` with `origin`, `x_axis`, `y_axis`,
//! `spread`, `pushes` (contact point and force on the object, hand frame), and the
//! finger's own `params`, `samples`, `events`, … as above).

use serde::Serialize;

use super::config::{Control, Hand, HandFinger, Law, Setup, Switch};
use super::contact::Shape;
use super::control::SwitchReason;
use super::hand::HandGrasp;
use super::sim::{Event, Sample, Stop, Trajectory};

pub const SCHEMA: &str = "asmplan/grasp/v1";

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
            Shape::Cylinder { center, radius } => ("cylinder", center, Some(radius), None, None),
            Shape::Box { center, half, axis } => (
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

#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct BaseDoc {
    pub origin: [f64; 2],
    pub x_axis: [f64; 2],
    pub y_axis: [f64; 2],
    pub spread: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct PushDoc {
    pub point: [f64; 2],
    pub force: [f64; 2],
}

#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct HandFingerDoc {
    pub name: String,
    pub base: BaseDoc,
    pub pushes: Vec<PushDoc>,
    #[serde(flatten)]
    pub run: FingerRun,
}

#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct ObjectForceDoc {
    pub net: [f64; 2],
    pub total: f64,
    pub imbalance: f64,
    pub tolerance: f64,
}

/// grasp.json for a hand.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct HandDoc {
    pub schema: String,
    pub input: String,
    pub grasp: String,
    pub palm_width: f64,
    pub object: ObjectDoc,
    pub object_force: ObjectForceDoc,
    pub holds: bool,
    pub fingers: Vec<HandFingerDoc>,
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
    pub fn new(h: &Hand, g: &HandGrasp) -> HandDoc {
        let finger = |f: &HandFinger, fg: &super::hand::FingerGrasp| HandFingerDoc {
            name: f.name.into(),
            base: BaseDoc {
                origin: f.origin,
                x_axis: f.x_axis,
                y_axis: f.y_axis,
                spread: f.spread,
            },
            pushes: fg
                .pushes
                .iter()
                .map(|&(point, force)| PushDoc { point, force })
                .collect(),
            run: FingerRun::new(&f.setup, &fg.trajectory),
        };
        HandDoc {
            schema: SCHEMA.into(),
            input: "hand".into(),
            grasp: h.grasp.as_str().into(),
            palm_width: h.palm_width,
            object: ObjectDoc::new(&h.object),
            object_force: ObjectForceDoc {
                net: g.net_force,
                total: g.total_force,
                imbalance: g.imbalance,
                tolerance: h.balance_tolerance,
            },
            holds: g.holds,
            fingers: h
                .fingers
                .iter()
                .zip(&g.fingers)
                .map(|(f, fg)| finger(f, fg))
                .collect(),
        }
    }
}
