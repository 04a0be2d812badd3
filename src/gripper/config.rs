//! finger.toml and gripper.toml: parsing with spans, then validation into types that
//! cannot hold bad values. Every key has the default shown in fixtures/finger.toml (Table 3 and the
//! paper's gains); angles are degrees in TOML (keys ending `_deg`), radians inside.
//!
//! gripper.toml holds the same `[finger]`, `[control]` and `[sim]` tables, shared by
//! the three fingers, plus `[hand]`, the object in the hand frame, and optional
//! per-finger overrides `[fingers.thumb.control]`, `[fingers.left.finger]`, ….

use std::collections::BTreeMap;
use std::ops::Range;

use serde::Deserialize;
use toml::Spanned;

use super::contact::{Object, Shape};
use super::model::Finger;
use crate::spanned::{Floats, SpanError};

/// The active tendon's control law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Law {
    /// The two-phase impedance controller (Eq. 20–23, corrected; see [`super::control`]).
    Impedance,
    /// A constant tendon force (N), for tests and open-loop studies.
    Constant(f64),
}

/// When phase 1 (middle joint) hands over to phase 2 (distal joint).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Switch {
    /// When the middle joint has settled, or at `switch_time` at the latest.
    Settle,
    /// At `switch_time`.
    Time,
}

/// The controller's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct Control {
    pub law: Law,
    /// Stiffness gain Kp (N/rad) and damping gain Kv (N s/rad).
    pub kp: f64,
    pub kv: f64,
    /// Targets (q2d, q3d) (rad).
    pub targets: [f64; 2],
    pub switch: Switch,
    /// The phase switch time (s): the latest switch under `Settle`.
    pub switch_time: f64,
    /// Settled: |q̇2| below this (rad/s) …
    pub settle_velocity: f64,
    /// … and q2 within this band (rad) …
    pub settle_band: f64,
    /// … for this long (s).
    pub settle_hold: f64,
}

/// The integration settings.
#[derive(Debug, Clone, PartialEq)]
pub struct Sim {
    pub dt: f64,
    pub steps: u64,
    /// Gravity in the finger frame (m/s²).
    pub gravity: [f64; 2],
    pub initial: [f64; 2],
    pub initial_velocity: [f64; 2],
    pub sample_every: u64,
}

/// One finger's complete, validated set-up (finger.toml).
#[derive(Debug, Clone, PartialEq)]
pub struct Setup {
    pub finger: Finger,
    pub control: Control,
    pub sim: Sim,
    pub object: Option<Object>,
}

/// The hand's grasp type (Fig. 15, 16).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GraspType {
    /// The opposing fingers are pre-shaped by their spread angles.
    Cylindrical,
    /// The opposing fingers stay straight across from the thumb.
    Cuboidal,
}

impl GraspType {
    pub fn as_str(self) -> &'static str {
        match self {
            GraspType::Cylindrical => "cylindrical",
            GraspType::Cuboidal => "cuboidal",
        }
    }
}

/// A parsed input: one finger or a hand.
#[derive(Debug, Clone)]
pub enum Input {
    Finger(Box<Setup>),
    Hand(Box<super::hand_config::Gripper>),
}

// ---- raw, spanned forms ----

pub(super) type S<T> = Option<Spanned<T>>;

#[derive(Debug, Clone, Default, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub(super) struct RawFinger {
    #[schemars(with = "Option<[f64; 3]>")]
    lengths: S<Floats<3>>,
    #[schemars(with = "Option<[f64; 3]>")]
    masses: S<Floats<3>>,
    #[schemars(with = "Option<[f64; 2]>")]
    pulleys: S<Floats<2>>,
    #[schemars(with = "Option<f64>")]
    spring: S<f64>,
    #[schemars(with = "Option<f64>")]
    pretension: S<f64>,
    #[schemars(with = "Option<[f64; 2]>")]
    limits_deg: S<Floats<2>>,
    #[schemars(with = "Option<f64>")]
    limit_stiffness: S<f64>,
    #[schemars(with = "Option<f64>")]
    limit_damping: S<f64>,
}

#[derive(Debug, Clone, Default, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub(super) struct RawControl {
    #[schemars(with = "Option<String>")]
    law: S<String>,
    #[schemars(with = "Option<f64>")]
    force: S<f64>,
    #[schemars(with = "Option<f64>")]
    kp: S<f64>,
    #[schemars(with = "Option<f64>")]
    kv: S<f64>,
    #[schemars(with = "Option<[f64; 2]>")]
    targets_deg: S<Floats<2>>,
    #[schemars(with = "Option<String>")]
    switch: S<String>,
    #[schemars(with = "Option<f64>")]
    switch_time: S<f64>,
    #[schemars(with = "Option<f64>")]
    settle_velocity_deg: S<f64>,
    #[schemars(with = "Option<f64>")]
    settle_band_deg: S<f64>,
    #[schemars(with = "Option<f64>")]
    settle_hold: S<f64>,
}

#[derive(Debug, Clone, Default, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct RawSim {
    #[schemars(with = "Option<f64>")]
    dt: S<f64>,
    #[schemars(with = "Option<f64>")]
    duration: S<f64>,
    #[schemars(with = "Option<[f64; 2]>")]
    gravity: S<Floats<2>>,
    #[schemars(with = "Option<[f64; 2]>")]
    initial_deg: S<Floats<2>>,
    #[schemars(with = "Option<[f64; 2]>")]
    initial_velocity_deg: S<Floats<2>>,
    #[schemars(with = "Option<i64>")]
    sample_every: S<i64>,
}

#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct RawObject {
    #[schemars(with = "Option<String>")]
    shape: S<String>,
    #[schemars(with = "[f64; 2]")]
    center: Spanned<Floats<2>>,
    #[schemars(with = "Option<f64>")]
    radius: S<f64>,
    #[schemars(with = "Option<[f64; 2]>")]
    size: S<Floats<2>>,
    #[schemars(with = "Option<f64>")]
    angle_deg: S<f64>,
    #[schemars(with = "Option<f64>")]
    stiffness: S<f64>,
    #[schemars(with = "Option<f64>")]
    damping: S<f64>,
}

#[derive(Debug, Clone, Default, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawFile {
    finger: Option<RawFinger>,
    control: Option<RawControl>,
    sim: Option<RawSim>,
    object: Option<RawObject>,
    /// A gripper.toml's per-finger overrides, refused here with a hint.
    #[schemars(skip)]
    fingers: Option<BTreeMap<Spanned<String>, toml::Value>>,
}

/// Field-wise "this, else that": a finger's override over the shared table.
macro_rules! overlay {
    ($over:expr, $base:expr, $($field:ident),*) => {{
        let (o, b) = ($over, $base);
        Self { $($field: o.$field.or(b.$field)),* }
    }};
}

impl RawFinger {
    pub(super) fn over(self, base: RawFinger) -> RawFinger {
        overlay!(
            self,
            base,
            lengths,
            masses,
            pulleys,
            spring,
            pretension,
            limits_deg,
            limit_stiffness,
            limit_damping
        )
    }
}

impl RawControl {
    pub(super) fn over(self, base: RawControl) -> RawControl {
        overlay!(
            self,
            base,
            law,
            force,
            kp,
            kv,
            targets_deg,
            switch,
            switch_time,
            settle_velocity_deg,
            settle_band_deg,
            settle_hold
        )
    }
}

// ---- validation helpers ----

pub(super) fn span<T>(v: &S<T>) -> Option<Range<usize>> {
    v.as_ref().map(Spanned::span)
}

/// A number with its default, checked by `ok` (which says what is wrong).
pub(super) fn num(
    v: &S<f64>,
    default: f64,
    key: &str,
    ok: impl Fn(f64) -> Option<&'static str>,
) -> Result<f64, SpanError> {
    let x = v.as_ref().map_or(default, |s| *s.get_ref());
    check(x, key, span(v), &ok)?;
    Ok(x)
}

pub(super) fn check(
    x: f64,
    key: &str,
    at: Option<Range<usize>>,
    ok: &impl Fn(f64) -> Option<&'static str>,
) -> Result<(), SpanError> {
    if !x.is_finite() {
        return Err(SpanError::at(
            at,
            format!("{key} = {x}: must be a finite number"),
        ));
    }
    if x.abs() > MAX_MAGNITUDE {
        return Err(SpanError::at(
            at,
            format!("{key} = {x:e}: beyond ±{MAX_MAGNITUDE:e}; the units are SI (m, kg, N, s) and degrees"),
        ));
    }
    match ok(x) {
        Some(why) => Err(SpanError::at(at, format!("{key} = {x}: {why}"))),
        None => Ok(()),
    }
}

pub(super) fn arr<const N: usize>(
    v: &S<Floats<N>>,
    default: [f64; N],
    key: &str,
    ok: impl Fn(f64) -> Option<&'static str>,
) -> Result<[f64; N], SpanError> {
    let x = v.as_ref().map_or(default, |s| s.get_ref().0);
    for (i, &xi) in x.iter().enumerate() {
        check(xi, &format!("{key}[{i}]"), span(v), &ok)?;
    }
    Ok(x)
}

/// The largest magnitude of any number in a finger or gripper file: in SI units
/// nothing in a hand comes near it, and squares of larger ones overflow the simulation.
pub const MAX_MAGNITUDE: f64 = 1e9;

pub(super) fn positive(x: f64) -> Option<&'static str> {
    (x <= 0.0).then_some("must be positive")
}

fn non_negative(x: f64) -> Option<&'static str> {
    (x < 0.0).then_some("must not be negative")
}

fn any(_: f64) -> Option<&'static str> {
    None
}

pub(super) fn finger(raw: &RawFinger) -> Result<Finger, SpanError> {
    let d = Finger::default();
    let lengths = arr(&raw.lengths, d.lengths, "finger.lengths", positive)?;
    let masses = arr(&raw.masses, d.masses, "finger.masses", positive)?;
    let pulleys = arr(&raw.pulleys, d.pulleys, "finger.pulleys", positive)?;
    let limits = arr(&raw.limits_deg, [0.0, 90.0], "finger.limits_deg", any)?;
    if limits[0] >= limits[1] {
        return Err(SpanError::at(
            span(&raw.limits_deg),
            format!("finger.limits_deg = {limits:?}: the lower stop must be below the upper"),
        ));
    }
    Ok(Finger {
        lengths,
        masses,
        pulleys,
        spring: num(&raw.spring, d.spring, "finger.spring", non_negative)?,
        pretension: num(
            &raw.pretension,
            d.pretension,
            "finger.pretension",
            non_negative,
        )?,
        limits: limits.map(f64::to_radians),
        limit_stiffness: num(
            &raw.limit_stiffness,
            d.limit_stiffness,
            "finger.limit_stiffness",
            non_negative,
        )?,
        limit_damping: num(
            &raw.limit_damping,
            d.limit_damping,
            "finger.limit_damping",
            non_negative,
        )?,
    })
}

pub(super) fn control(raw: &RawControl, finger: &Finger) -> Result<Control, SpanError> {
    let law = match raw
        .law
        .as_ref()
        .map_or("impedance", |s| s.get_ref().as_str())
    {
        "impedance" => Law::Impedance,
        "constant" => Law::Constant(num(&raw.force, 0.0, "control.force", |x| {
            (x < 0.0).then_some("a tendon only pulls: the force must not be negative")
        })?),
        other => {
            return Err(SpanError::at(
                span(&raw.law),
                crate::vocabulary::unknown_word("control.law", other, &["impedance", "constant"]),
            ))
        }
    };
    let switch = match raw
        .switch
        .as_ref()
        .map_or("settle", |s| s.get_ref().as_str())
    {
        "settle" => Switch::Settle,
        "time" => Switch::Time,
        other => {
            return Err(SpanError::at(
                span(&raw.switch),
                crate::vocabulary::unknown_word("control.switch", other, &["settle", "time"]),
            ))
        }
    };
    let targets = arr(&raw.targets_deg, [60.0, 45.0], "control.targets_deg", any)?;
    let [lo, hi] = finger.limits.map(f64::to_degrees);
    for (i, t) in targets.iter().enumerate() {
        if *t < lo - 1e-9 || *t > hi + 1e-9 {
            return Err(SpanError::at(
                span(&raw.targets_deg),
                format!(
                    "control.targets_deg[{i}] = {t}: outside the joint's range [{lo}, {hi}] (finger.limits_deg)"
                ),
            ));
        }
    }
    Ok(Control {
        law,
        kp: num(&raw.kp, 10.0, "control.kp", non_negative)?,
        kv: num(&raw.kv, 0.1, "control.kv", non_negative)?,
        targets: targets.map(f64::to_radians),
        switch,
        switch_time: num(&raw.switch_time, 1.0, "control.switch_time", non_negative)?,
        settle_velocity: num(
            &raw.settle_velocity_deg,
            1.0,
            "control.settle_velocity_deg",
            positive,
        )?
        .to_radians(),
        settle_band: num(
            &raw.settle_band_deg,
            0.1,
            "control.settle_band_deg",
            positive,
        )?
        .to_radians(),
        settle_hold: num(&raw.settle_hold, 0.05, "control.settle_hold", non_negative)?,
    })
}

/// The most steps and samples one simulation may take (long loops have limits): 20
/// million RK4 steps are about four seconds of one core per finger.
pub const MAX_STEPS: u64 = 20_000_000;
pub const MAX_SAMPLES: u64 = 1_000_000;

fn sim(raw: &RawSim) -> Result<Sim, SpanError> {
    let dt = num(&raw.dt, 0.001, "sim.dt", positive)?;
    let duration = num(&raw.duration, 2.0, "sim.duration", positive)?;
    let steps = (duration / dt).round();
    if steps > MAX_STEPS as f64 {
        return Err(SpanError::at(
            span(&raw.duration).or(span(&raw.dt)),
            format!("sim.duration / sim.dt = {steps:.0} steps: more than the limit of {MAX_STEPS}; shorten the run or raise dt"),
        ));
    }
    let steps = (steps as u64).max(1);
    let every = raw.sample_every.as_ref().map_or(10, |s| *s.get_ref());
    if every < 1 {
        return Err(SpanError::at(
            span(&raw.sample_every),
            format!("sim.sample_every = {every}: must be at least 1"),
        ));
    }
    let every = every as u64;
    if steps / every > MAX_SAMPLES {
        return Err(SpanError::at(
            span(&raw.sample_every),
            format!("sim.sample_every = {every}: {} samples is more than {MAX_SAMPLES}; sample less often", steps / every),
        ));
    }
    Ok(Sim {
        dt,
        steps,
        gravity: arr(&raw.gravity, [9.81, 0.0], "sim.gravity", any)?,
        initial: arr(&raw.initial_deg, [0.0, 0.0], "sim.initial_deg", any)?.map(f64::to_radians),
        initial_velocity: arr(
            &raw.initial_velocity_deg,
            [0.0, 0.0],
            "sim.initial_velocity_deg",
            any,
        )?
        .map(f64::to_radians),
        sample_every: every,
    })
}

fn object(raw: &RawObject) -> Result<Object, SpanError> {
    let center = raw.center.get_ref().0;
    for (i, c) in center.iter().enumerate() {
        check(
            *c,
            &format!("object.center[{i}]"),
            Some(raw.center.span()),
            &any,
        )?;
    }
    let shape = match raw
        .shape
        .as_ref()
        .map_or("cylinder", |s| s.get_ref().as_str())
    {
        "cylinder" => Shape::Cylinder {
            center,
            radius: num(&raw.radius, 0.020, "object.radius", positive)?,
        },
        "box" => {
            let size = arr(&raw.size, [0.04, 0.04], "object.size", positive)?;
            let a = num(&raw.angle_deg, 0.0, "object.angle_deg", any)?.to_radians();
            Shape::Box {
                center,
                half: [size[0] / 2.0, size[1] / 2.0],
                axis: [a.cos(), a.sin()],
            }
        }
        other => {
            return Err(SpanError::at(
                span(&raw.shape),
                crate::vocabulary::unknown_word("object.shape", other, &["cylinder", "box"]),
            ))
        }
    };
    Ok(Object {
        shape,
        stiffness: num(&raw.stiffness, 2000.0, "object.stiffness", positive)?,
        damping: num(&raw.damping, 5.0, "object.damping", non_negative)?,
    })
}

/// Which link of the finger overlaps the object at the initial pose, if any.
pub fn overlapping_link(f: &Finger, q: [f64; 2], shape: &Shape) -> Option<&'static str> {
    let [l1, l2, l3] = f.lengths;
    let j2 = [l1, 0.0];
    let j3 = [l1 + l2 * q[0].cos(), l2 * q[0].sin()];
    let a = q[0] + q[1];
    let tip = [j3[0] + l3 * a.cos(), j3[1] + l3 * a.sin()];
    [
        ("knuckle", [0.0, 0.0], j2),
        ("middle", j2, j3),
        ("distal", j3, tip),
    ]
    .into_iter()
    .find(|(_, a, b)| shape.overlaps(*a, *b))
    .map(|(name, _, _)| name)
}

fn setup(
    raw_finger: &RawFinger,
    raw_control: &RawControl,
    raw_sim: &RawSim,
) -> Result<Setup, SpanError> {
    let finger = finger(raw_finger)?;
    let control = control(raw_control, &finger)?;
    Ok(Setup {
        control,
        sim: sim(raw_sim)?,
        finger,
        object: None,
    })
}

fn refuse_overlap(s: &Setup, what: &str, at: Option<Range<usize>>) -> Result<(), SpanError> {
    let Some(obj) = &s.object else { return Ok(()) };
    match overlapping_link(&s.finger, s.sim.initial, &obj.shape) {
        Some(link) => Err(SpanError::at(
            at,
            format!(
                "{what} overlaps the {link} link at the initial pose; move it clear of the finger{}",
                if link == "knuckle" { "" } else { " or change sim.initial_deg" }
            ),
        )),
        None => Ok(()),
    }
}

fn parse_raw(text: &str) -> Result<RawFile, SpanError> {
    toml::from_str(text).map_err(|e| crate::spanned::toml_error(&e, text))
}

/// Parses and validates finger.toml or gripper.toml (a `[hand]` table makes it a hand).
///
/// # Errors
/// A [`SpanError`] naming the key, the value and what is wrong with it.
pub fn parse(text: &str) -> Result<Input, SpanError> {
    let has_hand = text
        .parse::<toml::Table>()
        .is_ok_and(|t| t.contains_key("hand"));
    if has_hand {
        return super::hand_config::parse_gripper(text).map(|g| Input::Hand(Box::new(g)));
    }
    let raw = parse_raw(text)?;
    if let Some(f) = &raw.fingers {
        let at = f.keys().next().map(Spanned::span);
        return Err(SpanError::at(
            at,
            "[fingers.*] overrides belong to a gripper.toml: add a [hand] table",
        ));
    }
    let mut s = setup(
        &raw.finger.clone().unwrap_or_default(),
        &raw.control.clone().unwrap_or_default(),
        &raw.sim.clone().unwrap_or_default(),
    )?;
    if let Some(o) = &raw.object {
        s.object = Some(object(o)?);
        refuse_overlap(&s, "the object", Some(o.center.span()))?;
    }
    Ok(Input::Finger(Box::new(s)))
}

/// Sets `key` (dotted, with `[i]` for an array element: `object.center[1]`) in a TOML
/// document to `value`, for parameter sweeps.
///
/// # Errors
/// The key does not name a number or an element of a number array.
pub fn set_key(doc: &mut toml::Table, key: &str, value: f64) -> Result<(), KeyError> {
    let fail = |why| KeyError {
        key: key.to_string(),
        why,
    };
    let (path, index) = match key.strip_suffix(']').and_then(|k| k.rsplit_once('[')) {
        Some((p, i)) => (
            p,
            Some(i.parse::<usize>().map_err(|_| fail(KeyProblem::Index))?),
        ),
        None => (key, None),
    };
    let parts: Vec<&str> = path.split('.').collect();
    let (last, tables) = parts.split_last().ok_or_else(|| fail(KeyProblem::Empty))?;
    let mut table = doc;
    for t in tables {
        table = table
            .entry(t.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .ok_or_else(|| fail(KeyProblem::NotATable(t.to_string())))?;
    }
    match index {
        None => {
            table.insert(last.to_string(), toml::Value::Float(value));
        }
        Some(i) => {
            let arr = table
                .get_mut(*last)
                .and_then(toml::Value::as_array_mut)
                .ok_or_else(|| fail(KeyProblem::NotAnArray(last.to_string())))?;
            let len = arr.len();
            let slot = arr
                .get_mut(i)
                .ok_or_else(|| fail(KeyProblem::PastEnd { index: i, len }))?;
            *slot = toml::Value::Float(value);
        }
    }
    Ok(())
}

/// A key [`set_key`] cannot set, and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key}: {why}")]
pub struct KeyError {
    pub key: String,
    pub why: KeyProblem,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KeyProblem {
    #[error("the index must be a number")]
    Index,
    #[error("empty key")]
    Empty,
    #[error("{0} is not a table")]
    NotATable(String),
    #[error("{0} must be given as an array in the file to sweep an element")]
    NotAnArray(String),
    #[error("index {index} is past the array's {len} elements")]
    PastEnd { index: usize, len: usize },
}
