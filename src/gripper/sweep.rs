//! Parameter sweeps: a grid of simulations over any numeric keys of finger.toml or
//! gripper.toml (`object.radius=0.01:0.03:21`, `object.center[0]=…`), run in parallel,
//! answering the designer's question the paper leaves open: which configurations grasp.
//!
//! Each point is the input file with the swept keys replaced, validated as if a person
//! had written it, so an impossible point (an object overlapping the knuckle) is
//! reported as invalid rather than simulated. Points are run with rayon and collected
//! in grid order, so the result does not depend on the number of threads.

use rayon::prelude::*;
use serde::Serialize;

use super::config::{parse, set_key, Input, KeyError, MAX_STEPS};
use super::hand_config::MAX_HAND_STEPS;
use super::sim::simulate;

pub const SCHEMA: &str = "asmplan/grasp-sweep/v1";

/// The most points one sweep may have.
pub const MAX_POINTS: usize = 100_000;

/// The most RK4 steps a whole sweep may take, in steps of one finger, over every
/// point: about 40 seconds of one core (a 1000-point sweep of the default finger
/// takes 20 million).
pub const MAX_SWEEP_STEPS: u64 = 200_000_000;

/// What one step of the 3D hand costs in steps of one finger: the grasp bench ran
/// a step of the box grasp, the dearest shape, in 18 µs and one of the finger in
/// 0.34 µs. The budget counts every point's whole duration, though most hands come
/// to rest long before it.
pub const HAND_STEP_COST: u64 = 50;

/// One swept key: `steps` values evenly from `from` to `to` (both included).
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct Axis {
    pub key: String,
    pub from: f64,
    pub to: f64,
    pub steps: usize,
}

impl Axis {
    /// Parses `KEY=FROM:TO:STEPS`.
    ///
    /// # Errors
    /// The text is not of that form, or STEPS is 0.
    pub fn parse(text: &str) -> Result<Axis, SweepError> {
        let fail = |why: String| SweepError::Form {
            text: text.to_string(),
            why,
        };
        const FORM: &str = "expected KEY=FROM:TO:STEPS, e.g. object.radius=0.01:0.03:21";
        let form = || fail(FORM.into());
        let (key, range) = text.split_once('=').ok_or_else(form)?;
        let parts: Vec<&str> = range.split(':').collect();
        let [from, to, steps] = parts[..] else {
            return Err(form());
        };
        let num = |s: &str| {
            s.trim()
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| fail(format!("{s:?} is not a number; {FORM}")))
        };
        let steps: usize = steps
            .trim()
            .parse()
            .ok()
            .filter(|&n| n >= 1)
            .ok_or_else(|| fail("STEPS must be a whole number of at least 1".into()))?;
        Ok(Axis {
            key: key.trim().to_string(),
            from: num(from)?,
            to: num(to)?,
            steps,
        })
    }

    pub fn value(&self, i: usize) -> f64 {
        if self.steps == 1 {
            self.from
        } else {
            // Weighted ends: both exact.
            let n = (self.steps - 1) as f64;
            (self.from * (n - i as f64) + self.to * i as f64) / n
        }
    }
}

/// Why a sweep cannot run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SweepError {
    #[error("{text:?}: {why}")]
    Form { text: String, why: String },
    #[error(transparent)]
    Key(#[from] KeyError),
    #[error("cannot sweep this key: {0}")]
    UnknownKey(String),
    #[error("the sweep has more than {MAX_POINTS} points; use fewer steps")]
    TooManyPoints,
    #[error(
        "the sweep would take up to {steps} RK4 steps of one finger at each of its {points} \
         points (a step of the 3D hand counts as {HAND_STEP_COST}), more than the \
         {MAX_SWEEP_STEPS} a sweep may take; use fewer points or a shorter sim.duration"
    )]
    TooLong { steps: u64, points: usize },
}

/// The outcome at one grid point.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct Point {
    /// One value per axis, in the axes' order.
    pub values: Vec<f64>,
    /// Why the point could not be simulated (validation failed), if so.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub invalid: Option<String>,
    pub holds: bool,
    /// Finger: the final (q2, q3) (rad). Hand: absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub q: Option<[f64; 2]>,
    /// Finger: the final normal forces on middle and distal (N).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact: Option<[f64; 2]>,
    /// Hand: the Ferrari–Canny ε of the final contacts (N).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub epsilon: Option<f64>,
    /// Hand: whether the final contacts are force-closed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub force_closure: Option<bool>,
    /// Hand: whether they hold the object's weight.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub weight_held: Option<bool>,
}

/// The sweep document (`asmplan/grasp-sweep/v1`).
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct SweepDoc {
    pub schema: String,
    pub axes: Vec<Axis>,
    /// Points in row-major order: the last axis varies fastest.
    pub points: Vec<Point>,
    pub holding: usize,
    pub invalid: usize,
}

/// The most steps one point of the sweep may take: a simulation takes sim.duration /
/// sim.dt steps (at most [`MAX_STEPS`], beyond which a point is invalid) per finger, so
/// the most is at a corner of the swept `sim.` keys (the base's when none is swept).
fn most_steps(base: &toml::Table, axes: &[Axis]) -> Result<u64, KeyError> {
    let timed: Vec<&Axis> = axes.iter().filter(|a| a.key.starts_with("sim.")).collect();
    let hand = base.contains_key("hand");
    let (cost, limit, duration) = if hand {
        (HAND_STEP_COST, MAX_HAND_STEPS, 3.0)
    } else {
        (1, MAX_STEPS, 2.0)
    };
    let mut most = 0;
    for corner in 0..1usize << timed.len().min(8) {
        let mut doc = base.clone();
        for (k, a) in timed.iter().enumerate() {
            set_key(
                &mut doc,
                &a.key,
                if (corner >> k) & 1 == 1 { a.to } else { a.from },
            )?;
        }
        let sim = doc.get("sim").and_then(toml::Value::as_table);
        let get = |key: &str, default: f64| {
            sim.and_then(|t| t.get(key))
                .and_then(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
                .unwrap_or(default)
        };
        let steps = get("duration", duration) / get("dt", 0.001);
        let steps = if steps.is_finite() && steps > 0.0 {
            (steps.round() as u64).min(limit)
        } else {
            limit
        };
        most = most.max(steps * cost);
    }
    Ok(most)
}

fn run_point(base: &toml::Table, axes: &[Axis], values: Vec<f64>) -> Point {
    let mut point = Point {
        values,
        invalid: None,
        holds: false,
        q: None,
        contact: None,
        epsilon: None,
        force_closure: None,
        weight_held: None,
    };
    let mut doc = base.clone();
    for (axis, v) in axes.iter().zip(&point.values) {
        if let Err(e) = set_key(&mut doc, &axis.key, *v) {
            point.invalid = Some(e.to_string());
            return point;
        }
    }
    match parse(&doc.to_string()) {
        Err(e) => point.invalid = Some(e.message),
        Ok(Input::Finger(s)) => {
            let tr = simulate(&s);
            point.holds = tr.holds();
            point.q = Some(tr.final_state.q);
            point.contact = Some(tr.final_state.contact);
        }
        Ok(Input::Hand(g)) => match g.hand.grasp() {
            Ok(out) => {
                let v = out.verdict;
                point.holds = v.holds;
                point.epsilon = Some(v.epsilon);
                point.force_closure = Some(v.force_closure);
                point.weight_held = Some(v.weight_held);
            }
            Err(e) => point.invalid = Some(format!("the grasp's quality: {e}")),
        },
    }
    point
}

/// Runs the grid.
///
/// # Errors
/// A key that cannot be set in this file (checked on the first point, so a typo
/// fails at once rather than marking every point invalid), or too many points.
pub fn sweep(base: &toml::Table, axes: &[Axis]) -> Result<SweepDoc, SweepError> {
    let total = axes
        .iter()
        .try_fold(1usize, |n, a| n.checked_mul(a.steps))
        .filter(|&n| n <= MAX_POINTS)
        .ok_or(SweepError::TooManyPoints)?;
    let mut probe = base.clone();
    for a in axes {
        set_key(&mut probe, &a.key, a.from)?;
    }
    if let Err(e) = parse(&probe.to_string()) {
        if e.message.contains("unknown field") {
            return Err(SweepError::UnknownKey(e.message));
        }
    }
    let steps = most_steps(base, axes)?;
    if steps.saturating_mul(total as u64) > MAX_SWEEP_STEPS {
        return Err(SweepError::TooLong {
            steps,
            points: total,
        });
    }
    let points: Vec<Point> = (0..total)
        .into_par_iter()
        .map(|mut k| {
            let mut values = vec![0.0; axes.len()];
            for (j, a) in axes.iter().enumerate().rev() {
                values[j] = a.value(k % a.steps);
                k /= a.steps;
            }
            run_point(base, axes, values)
        })
        .collect();
    Ok(SweepDoc {
        schema: SCHEMA.into(),
        axes: axes.to_vec(),
        holding: points.iter().filter(|p| p.holds).count(),
        invalid: points.iter().filter(|p| p.invalid.is_some()).count(),
        points,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base() -> toml::Table {
        include_str!("../../fixtures/finger.toml").parse().unwrap()
    }

    #[test]
    fn axes_parse_and_spread_evenly() {
        let a = Axis::parse("object.radius=0.01:0.03:5").unwrap();
        assert_eq!(a.key, "object.radius");
        for (i, want) in [0.01, 0.015, 0.02, 0.025, 0.03].into_iter().enumerate() {
            assert!(
                (a.value(i) - want).abs() < 1e-17,
                "{} vs {want}",
                a.value(i)
            );
        }
        assert_eq!((a.value(0), a.value(4)), (0.01, 0.03));
        assert_eq!(Axis::parse("kp=1:1:1").unwrap().value(0), 1.0);
        for bad in [
            "object.radius",
            "a=1:2",
            "a=1:x:3",
            "a=1:2:0",
            "a=1:2:3:4",
            "a=nan:1:2",
        ] {
            assert!(Axis::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn every_point_is_the_same_as_its_own_run() {
        let axes = [
            Axis::parse("object.radius=0.015:0.025:3").unwrap(),
            Axis::parse("control.kv=0.1:1.0:2").unwrap(),
        ];
        let doc = sweep(&base(), &axes).unwrap();
        assert_eq!(doc.points.len(), 6);
        assert_eq!(doc.points[1].values, [0.015, 1.0]);
        for p in &doc.points {
            let mut t = base();
            set_key(&mut t, "object.radius", p.values[0]).unwrap();
            set_key(&mut t, "control.kv", p.values[1]).unwrap();
            let Ok(Input::Finger(s)) = parse(&t.to_string()) else {
                panic!()
            };
            let tr = simulate(&s);
            assert_eq!(p.holds, tr.holds());
            assert_eq!(p.q, Some(tr.final_state.q));
        }
    }

    #[test]
    fn impossible_points_are_invalid_not_fatal() {
        // A 70 mm cylinder reaches the knuckle.
        let axes = [Axis::parse("object.radius=0.02:0.07:2").unwrap()];
        let doc = sweep(&base(), &axes).unwrap();
        assert!(doc.points[0].invalid.is_none());
        let why = doc.points[1].invalid.as_deref().unwrap();
        assert!(why.contains("knuckle"), "{why}");
        assert_eq!(doc.invalid, 1);
    }

    #[test]
    fn a_misspelt_key_fails_at_once() {
        let err = sweep(&base(), &[Axis::parse("object.radus=0.01:0.02:3").unwrap()]).unwrap_err();
        assert!(
            matches!(&err, SweepError::UnknownKey(m) if m.contains("radus")),
            "{err}"
        );
        let err = sweep(&base(), &[Axis::parse("object.center[5]=0:1:2").unwrap()]).unwrap_err();
        assert!(err.to_string().contains("index 5"), "{err}");
    }

    #[test]
    fn the_thread_count_does_not_change_the_result() {
        let axes = [Axis::parse("finger.pretension=0:30:7").unwrap()];
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let four = rayon::ThreadPoolBuilder::new()
            .num_threads(4)
            .build()
            .unwrap();
        let a = one.install(|| sweep(&base(), &axes)).unwrap();
        let b = four.install(|| sweep(&base(), &axes)).unwrap();
        assert_eq!(
            serde_json::to_string(&a).unwrap(),
            serde_json::to_string(&b).unwrap()
        );
    }
}
