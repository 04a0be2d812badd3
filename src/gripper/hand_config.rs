//! gripper.toml: the three-finger hand in 3D, its pre-shapes and the object, parsed
//! with spans and validated into a [`SpatialHand`].
//!
//! The palm frame: z is the palm's normal, pointing to where the object sits; x and
//! y lie in the palm. A finger is mounted at `base` on the palm and faces
//! `heading_deg` about z at zero spread (see [`super::spatial`]). The defaults are
//! the paper's hand: the thumb at y = −42.5 mm facing +y, the left and right fingers
//! at x = +20 and −20 mm, y = +42.5 mm, facing −y.
//!
//! The shared `[finger]` and `[control]` tables and the per-finger
//! `[fingers.NAME.finger]`, `[fingers.NAME.control]` overrides are those of a
//! finger.toml; `[sim]` is too, except that gravity is a 3-vector in the palm frame.
//!
//! A planar gripper.toml of earlier versions (`hand.palm_width`, a 2-number
//! `object.center`) is refused with the keys that replace its own.

use std::collections::BTreeMap;
use std::ops::Range;

use serde::Deserialize;
use toml::Spanned;

use super::body::Body;
use super::config::{
    arr, check, control, finger, num, positive, span, GraspType, RawControl, RawFinger,
    MAX_SAMPLES, S,
};
use super::friction::ContactLaw;
use super::geometry::{cross, dot, Shape, Solid};
use super::hand3d::{SpatialFinger, SpatialHand, LINKS};
use super::spatial::{Mount, Pose};
use crate::spanned::{Floats, SpanError};

/// The most RK4 steps one hand simulation may take: the hand runs about 10⁴ steps a
/// second, so this is under a minute of one core.
pub const MAX_HAND_STEPS: u64 = 300_000;

/// A validated gripper.toml: the grasp type it asks for and the hand it builds.
#[derive(Debug, Clone)]
pub struct Gripper {
    pub grasp: GraspType,
    pub hand: SpatialHand,
}

#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawHand {
    #[schemars(with = "String")]
    grasp: Spanned<String>,
    #[schemars(with = "Option<f64>")]
    link_radius: S<f64>,
    #[schemars(with = "Option<f64>")]
    torque_length: S<f64>,
    preshape_deg: Option<RawPreshape>,
    /// Planar hands of earlier versions: refused with the keys that replace them.
    #[schemars(skip)]
    palm_width: S<f64>,
    #[schemars(skip)]
    spread_deg: S<Vec<f64>>,
    #[schemars(skip)]
    balance_tolerance: S<f64>,
}

/// The opposing fingers' spread (left, right) for each grasp type (degrees,
/// counter-clockwise about the palm normal).
#[derive(Debug, Clone, Default, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct RawPreshape {
    #[schemars(with = "Option<[f64; 2]>")]
    cylindrical: S<Floats<2>>,
    #[schemars(with = "Option<[f64; 2]>")]
    cuboidal: S<Floats<2>>,
}

#[derive(Debug, Clone, Default, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct RawHandFinger {
    #[schemars(with = "Option<[f64; 3]>")]
    base: S<Floats<3>>,
    #[schemars(with = "Option<f64>")]
    heading_deg: S<f64>,
    finger: Option<RawFinger>,
    control: Option<RawControl>,
}

#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct RawHandObject {
    #[schemars(with = "Option<String>")]
    shape: S<String>,
    #[schemars(with = "[f64; 3]")]
    center: Spanned<Vec<f64>>,
    #[schemars(with = "Option<[f64; 3]>")]
    axis: S<Floats<3>>,
    #[schemars(with = "Option<f64>")]
    radius: S<f64>,
    #[schemars(with = "Option<f64>")]
    length: S<f64>,
    #[schemars(with = "Option<[f64; 3]>")]
    size: S<Vec<f64>>,
    #[schemars(with = "Option<f64>")]
    mass: S<f64>,
    #[schemars(with = "Option<bool>")]
    free: S<bool>,
    #[schemars(with = "Option<f64>")]
    release: S<f64>,
    /// Planar objects of earlier versions: refused with the keys that replace them.
    #[schemars(skip)]
    angle_deg: S<f64>,
    #[schemars(skip)]
    stiffness: S<f64>,
    #[schemars(skip)]
    damping: S<f64>,
}

#[derive(Debug, Clone, Default, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct RawContact {
    #[schemars(with = "Option<f64>")]
    stiffness: S<f64>,
    #[schemars(with = "Option<f64>")]
    damping: S<f64>,
    #[schemars(with = "Option<f64>")]
    mu: S<f64>,
    #[schemars(with = "Option<f64>")]
    slip_speed: S<f64>,
}

#[derive(Debug, Clone, Default, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct RawHandSim {
    #[schemars(with = "Option<f64>")]
    dt: S<f64>,
    #[schemars(with = "Option<f64>")]
    duration: S<f64>,
    #[schemars(with = "Option<[f64; 3]>")]
    gravity: S<Vec<f64>>,
    #[schemars(with = "Option<[f64; 2]>")]
    initial_deg: S<Floats<2>>,
    #[schemars(with = "Option<i64>")]
    sample_every: S<i64>,
    #[schemars(with = "Option<bool>")]
    stop_at_rest: S<bool>,
}

/// gripper.toml as written.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawGripper {
    hand: RawHand,
    finger: Option<RawFinger>,
    control: Option<RawControl>,
    sim: Option<RawHandSim>,
    object: Option<RawHandObject>,
    contact: Option<RawContact>,
    #[schemars(with = "Option<BTreeMap<String, RawHandFinger>>")]
    fingers: Option<BTreeMap<Spanned<String>, RawHandFinger>>,
}

/// The fingers, their default mounts and which pre-shape angle each takes (None for
/// the thumb, which has no spread joint).
const FINGERS: [(&str, [f64; 3], f64, Option<usize>); 3] = [
    ("thumb", [0.0, -0.0425, 0.0], 90.0, None),
    ("left", [0.02, 0.0425, 0.0], -90.0, Some(0)),
    ("right", [-0.02, 0.0425, 0.0], -90.0, Some(1)),
];

/// The default pre-shapes: for the cylinder each opposing finger turned 15° away
/// from the other (Fig. 15a; a sweep of 0–20° raised ε steadily, and turning them
/// towards each other makes them collide); none for the box (Fig. 16).
const PRESHAPE_DEG: [[f64; 2]; 2] = [[15.0, -15.0], [0.0, 0.0]];

fn planar_refusal(at: Option<Range<usize>>, what: &str) -> SpanError {
    SpanError::at(
        at,
        format!(
            "{what} belongs to the planar hand of earlier versions; the hand is 3D now. \
             In the palm frame (z out of the palm towards the object, y from the thumb \
             to the fingers): drop hand.palm_width (the fingers sit at y = ±0.0425 by \
             default; [fingers.NAME] base = [x, y, z] moves one), replace \
             hand.spread_deg = [left, right] with [hand.preshape_deg] cylindrical = \
             [left, right], drop hand.balance_tolerance (the verdict is force closure \
             and the weight held), write object.center = [a, b] as [0.0, b, a] with \
             axis = [1.0, 0.0, 0.0], a box's size = [w, h] as [0.1, h, w], and move \
             object.stiffness and object.damping to [contact]"
        ),
    )
}

fn vector3(v: &Spanned<Vec<f64>>, key: &str) -> Result<[f64; 3], SpanError> {
    let at = Some(v.span());
    let x: [f64; 3] = v.get_ref().clone().try_into().map_err(|got: Vec<f64>| {
        if got.len() == 2 && key == "object.center" {
            planar_refusal(at.clone(), "a 2-number object.center")
        } else {
            SpanError::at(
                at.clone(),
                format!("{key}: expected 3 numbers, found {}", got.len()),
            )
        }
    })?;
    for (i, xi) in x.iter().enumerate() {
        check(*xi, &format!("{key}[{i}]"), at.clone(), &|_| None)?;
    }
    Ok(x)
}

fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = dot(v, v).sqrt();
    v.map(|x| x / n)
}

/// The object's own axes in the palm frame, from its `axis`: a cylinder's axis is its
/// own z; a box's first edge (size[0]) is its own x and its second edge lies in the
/// palm's plane (along y when the axis is z).
fn object_axes(shape: &Shape, axis: [f64; 3]) -> [[f64; 3]; 3] {
    let a = unit(axis);
    let across = cross([0.0, 0.0, 1.0], a);
    let second = if dot(across, across) < 1e-12 {
        [0.0, 1.0, 0.0]
    } else {
        unit(across)
    };
    match shape {
        Shape::Cylinder { .. } => [cross(second, a), second, a],
        _ => [a, second, cross(a, second)],
    }
}

fn object(raw: &RawHandObject) -> Result<(Solid, Body, bool, f64), SpanError> {
    for (v, key) in [
        (span(&raw.angle_deg), "object.angle_deg"),
        (span(&raw.stiffness), "object.stiffness"),
        (span(&raw.damping), "object.damping"),
    ] {
        if v.is_some() {
            return Err(planar_refusal(v, key));
        }
    }
    let centre = vector3(&raw.center, "object.center")?;
    let shape_name = raw
        .shape
        .as_ref()
        .map_or("cylinder", |s| s.get_ref().as_str());
    let mass = num(&raw.mass, 0.1, "object.mass", positive)?;
    let (shape, inertia) = match shape_name {
        "cylinder" => {
            let r = num(&raw.radius, 0.02, "object.radius", positive)?;
            let l = num(&raw.length, 0.1, "object.length", positive)?;
            let side = mass * (3.0 * r * r + l * l) / 12.0;
            (
                Shape::Cylinder {
                    radius: r,
                    half_length: l / 2.0,
                },
                [side, side, mass * r * r / 2.0],
            )
        }
        "sphere" => {
            let r = num(&raw.radius, 0.02, "object.radius", positive)?;
            let i = 0.4 * mass * r * r;
            (Shape::Sphere { radius: r }, [i; 3])
        }
        "box" => {
            let s = match &raw.size {
                None => [0.1, 0.04, 0.04],
                Some(v) => {
                    if v.get_ref().len() == 2 {
                        return Err(planar_refusal(Some(v.span()), "a 2-number object.size"));
                    }
                    vector3(v, "object.size")?
                }
            };
            for (i, x) in s.iter().enumerate() {
                check(*x, &format!("object.size[{i}]"), span(&raw.size), &positive)?;
            }
            let i = |a: f64, b: f64| mass * (a * a + b * b) / 12.0;
            (
                Shape::Box {
                    half: s.map(|x| x / 2.0),
                },
                [i(s[1], s[2]), i(s[0], s[2]), i(s[0], s[1])],
            )
        }
        other => {
            return Err(SpanError::at(
                span(&raw.shape),
                crate::vocabulary::unknown_word(
                    "object.shape",
                    other,
                    &["cylinder", "box", "sphere"],
                ),
            ))
        }
    };
    let axis = arr(&raw.axis, [1.0, 0.0, 0.0], "object.axis", |_| None)?;
    if dot(axis, axis).sqrt() < 1e-9 {
        return Err(SpanError::at(
            span(&raw.axis),
            format!("object.axis = {axis:?}: must not be the zero vector"),
        ));
    }
    let solid = Solid {
        shape,
        centre,
        axes: object_axes(&shape, axis),
    };
    let free = raw.free.as_ref().is_some_and(|b| *b.get_ref());
    let release = num(&raw.release, 1.5, "object.release", |x| {
        (x < 0.0).then_some("must not be negative")
    })?;
    Ok((solid, Body { mass, inertia }, free, release))
}

/// The default slip speed of the regularised friction (m/s). Below it friction acts as
/// a viscous damper of μN / v_s, and RK4 at dt = 1 ms is stable only while that
/// damping on the lightest link stays under about 2.8 / dt; at 1 mm/s the distal
/// links chattered (their velocity stuck at 0.27 rad/s while they did not move).
pub const SLIP_SPEED: f64 = 0.01;

fn contact(raw: &RawContact) -> Result<ContactLaw, SpanError> {
    let non_negative = |x: f64| (x < 0.0).then_some("must not be negative");
    Ok(ContactLaw {
        stiffness: num(&raw.stiffness, 2000.0, "contact.stiffness", positive)?,
        damping: num(&raw.damping, 5.0, "contact.damping", non_negative)?,
        mu: num(&raw.mu, 0.5, "contact.mu", non_negative)?,
        slip_speed: num(&raw.slip_speed, SLIP_SPEED, "contact.slip_speed", positive)?,
    })
}

/// Parses and validates a gripper.toml (a file with a `[hand]` table).
///
/// # Errors
/// A [`SpanError`] naming the key, the value and what is wrong with it.
pub fn parse_gripper(text: &str) -> Result<Gripper, SpanError> {
    let raw: RawGripper = toml::from_str(text).map_err(|e| crate::spanned::toml_error(&e, text))?;
    let h = &raw.hand;
    if let Some(v) = &h.palm_width {
        return Err(planar_refusal(Some(v.span()), "hand.palm_width"));
    }
    if let Some(v) = &h.spread_deg {
        return Err(planar_refusal(Some(v.span()), "hand.spread_deg"));
    }
    if let Some(v) = &h.balance_tolerance {
        return Err(planar_refusal(Some(v.span()), "hand.balance_tolerance"));
    }
    let grasp = match h.grasp.get_ref().as_str() {
        "cylindrical" => GraspType::Cylindrical,
        "cuboidal" => GraspType::Cuboidal,
        other => {
            return Err(SpanError::at(
                Some(h.grasp.span()),
                crate::vocabulary::unknown_word("hand.grasp", other, &["cylindrical", "cuboidal"]),
            ))
        }
    };
    let link_radius = num(&h.link_radius, 0.006, "hand.link_radius", |x| {
        (!(x > 0.0 && x < 0.05)).then_some("a link's radius lies between 0 and 0.05 m")
    })?;
    let torque_length = num(&h.torque_length, 0.02, "hand.torque_length", positive)?;
    let pre = h.preshape_deg.clone().unwrap_or_default();
    let in_range =
        |x: f64| (!(-90.0..=90.0).contains(&x)).then_some("a spread lies in [-90, 90] degrees");
    let spreads = match grasp {
        GraspType::Cylindrical => arr(
            &pre.cylindrical,
            PRESHAPE_DEG[0],
            "hand.preshape_deg.cylindrical",
            in_range,
        )?,
        GraspType::Cuboidal => arr(
            &pre.cuboidal,
            PRESHAPE_DEG[1],
            "hand.preshape_deg.cuboidal",
            in_range,
        )?,
    }
    .map(f64::to_radians);
    let sim = raw.sim.clone().unwrap_or_default();
    let dt = num(&sim.dt, 0.001, "sim.dt", positive)?;
    let duration = num(&sim.duration, 3.0, "sim.duration", positive)?;
    let steps = (duration / dt).round();
    if steps > MAX_HAND_STEPS as f64 {
        return Err(SpanError::at(
            span(&sim.duration).or(span(&sim.dt)),
            format!("sim.duration / sim.dt = {steps:.0} steps: more than the hand's limit of {MAX_HAND_STEPS}; shorten the run or raise dt"),
        ));
    }
    let steps = (steps as u64).max(1);
    let every = sim.sample_every.as_ref().map_or(10, |s| *s.get_ref());
    if every < 1 || steps / every as u64 > MAX_SAMPLES {
        return Err(SpanError::at(
            span(&sim.sample_every),
            format!("sim.sample_every = {every}: must be at least 1 and give at most {MAX_SAMPLES} samples"),
        ));
    }
    let gravity = match &sim.gravity {
        None => [0.0, 0.0, 9.81],
        Some(v) => vector3(v, "sim.gravity")?,
    };
    let initial =
        arr(&sim.initial_deg, [0.0, 0.0], "sim.initial_deg", |_| None)?.map(f64::to_radians);
    let Some(raw_object) = &raw.object else {
        return Err(SpanError::at(
            None,
            "a gripper.toml needs an [object] to grasp (in the palm frame)",
        ));
    };
    let (solid, body, free, release) = object(raw_object)?;
    let law = contact(&raw.contact.clone().unwrap_or_default())?;
    let base_finger = raw.finger.clone().unwrap_or_default();
    let base_control = raw.control.clone().unwrap_or_default();
    let mut overrides = raw.fingers.clone().unwrap_or_default();
    let mut fingers = Vec::new();
    for (name, base, heading, preshape) in FINGERS {
        let over = overrides
            .keys()
            .find(|k| k.get_ref() == name)
            .cloned()
            .and_then(|k| overrides.remove(&k))
            .unwrap_or_default();
        let f = finger(&over.finger.unwrap_or_default().over(base_finger.clone()))?;
        let c = control(
            &over.control.unwrap_or_default().over(base_control.clone()),
            &f,
        )?;
        let mount = Mount {
            base: arr(&over.base, base, &format!("fingers.{name}.base"), |_| None)?,
            heading: num(
                &over.heading_deg,
                heading,
                &format!("fingers.{name}.heading_deg"),
                |_| None,
            )?
            .to_radians(),
        };
        let spread = preshape.map_or(0.0, |k| spreads[k]);
        let h = mount.closing(spread);
        let setup = super::config::Setup {
            finger: f,
            control: c,
            sim: super::config::Sim {
                dt,
                steps,
                // Gravity in the finger's plane (x_f = z, y_f = h); the bearings
                // take the rest.
                gravity: [gravity[2], dot(gravity, h)],
                initial,
                initial_velocity: [0.0, 0.0],
                sample_every: every as u64,
            },
            object: None,
        };
        fingers.push(SpatialFinger {
            name,
            mount,
            spread,
            setup,
        });
    }
    if let Some((k, _)) = overrides.into_iter().next() {
        return Err(SpanError::at(
            Some(k.span()),
            format!(
                "fingers.{}: no such finger; the fingers are thumb, left and right",
                k.get_ref()
            ),
        ));
    }
    let hand = SpatialHand {
        fingers,
        link_radius,
        object: solid,
        body,
        free,
        release,
        law,
        gravity,
        dt,
        steps,
        sample_every: every as u64,
        stop_at_rest: sim.stop_at_rest.as_ref().is_none_or(|b| *b.get_ref()),
        torque_length,
    };
    refuse_overlaps(&hand, raw_object.center.span())?;
    Ok(Gripper { grasp, hand })
}

/// The object must start clear of the palm and of every link, so that the grasp
/// begins from contact-free rest. Resting on the palm is clear: a cylinder at
/// z = its radius reaches a few 1e-18 m below z = 0 by rounding, and the
/// tolerance is far below anything a file states.
const PALM_TOLERANCE: f64 = 1e-9;

fn refuse_overlaps(hand: &SpatialHand, at: Range<usize>) -> Result<(), SpanError> {
    let below = hand
        .object
        .leading_points([0.0, 0.0, -1.0])
        .into_iter()
        .map(|p| p[2])
        .fold(f64::INFINITY, f64::min);
    if below < -PALM_TOLERANCE {
        return Err(SpanError::at(
            Some(at),
            format!(
                "the object reaches {:.3} mm through the palm (z < 0); move it out along z",
                -below * 1e3
            ),
        ));
    }
    for f in &hand.fingers {
        let chain = f.mount.chain(
            &f.setup.finger,
            Pose {
                spread: f.spread,
                q: f.setup.sim.initial,
            },
        );
        let links = [
            (chain.base, chain.middle_joint),
            (chain.middle_joint, chain.distal_joint),
            (chain.distal_joint, chain.tip),
        ];
        for ((a, b), link) in links.into_iter().zip(LINKS) {
            let segment = super::geometry::Segment { a, b };
            if hand.object.touch(&segment, hand.link_radius).is_some() {
                return Err(SpanError::at(
                    Some(at),
                    format!(
                        "the object overlaps the {} finger's {link} link at the initial pose; move it clear of the hand{}",
                        f.name,
                        if link == "knuckle" { "" } else { " or change sim.initial_deg" }
                    ),
                ));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const GRIPPER: &str = include_str!("../../fixtures/gripper.toml");

    #[test]
    fn the_fixture_builds_the_papers_hand() {
        let g = parse_gripper(GRIPPER).unwrap();
        assert_eq!(g.grasp, GraspType::Cylindrical);
        let names: Vec<&str> = g.hand.fingers.iter().map(|f| f.name).collect();
        assert_eq!(names, ["thumb", "left", "right"]);
        assert_eq!(g.hand.fingers[1].spread, 15f64.to_radians());
        assert_eq!(g.hand.fingers[2].spread, -15f64.to_radians());
        // A cylinder along x: its own z axis is the palm's x.
        assert_eq!(g.hand.object.axes[2], [1.0, 0.0, 0.0]);
    }

    #[test]
    fn planar_files_are_refused_with_the_keys_that_replace_theirs() {
        for (old, key) in [
            ("[hand]\ngrasp = \"cuboidal\"\npalm_width = 0.085\n[object]\ncenter = [0.08, 0.0]\n", "hand.palm_width"),
            ("[hand]\ngrasp = \"cuboidal\"\n[object]\ncenter = [0.08, 0.0]\n", "object.center"),
            ("[hand]\ngrasp = \"cuboidal\"\n[object]\nshape = \"box\"\ncenter = [0.0, 0.0, 0.1]\nsize = [0.04, 0.04]\n", "object.size"),
        ] {
            let e = parse_gripper(old).unwrap_err();
            assert!(e.message.contains(key), "{}", e.message);
            assert!(e.message.contains("3D now") && e.message.contains("[0.0, b, a]"), "{}", e.message);
        }
    }

    #[test]
    fn objects_in_the_palm_or_on_a_link_are_refused() {
        let with = |center: &str| {
            GRIPPER.replace("center = [0.0, 0.0, 0.1]", &format!("center = {center}"))
        };
        let e = parse_gripper(&with("[0.0, 0.0, 0.01]")).unwrap_err();
        assert!(
            e.message.contains("reaches 10.000 mm through the palm"),
            "{}",
            e.message
        );
        // On the palm is not through it, whatever the rounding of its rotated axes.
        for r in [0.02, 0.027, 0.035] {
            let on_palm = with(&format!("[0.0, 0.0, {r}]"))
                .replace("radius = 0.020", &format!("radius = {r}"));
            assert!(parse_gripper(&on_palm).is_ok(), "radius {r}");
        }
        let e = parse_gripper(&with("[0.0, -0.0425, 0.05]")).unwrap_err();
        assert!(
            e.message.contains("thumb finger's knuckle"),
            "{}",
            e.message
        );
        let e = parse_gripper(&GRIPPER.replace("mu = 0.5", "mu = -1")).unwrap_err();
        assert!(e.message.contains("contact.mu"), "{}", e.message);
    }
}
