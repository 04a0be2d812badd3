//! `bind`: the task plan (plan.json) with its vision steps resolved from the located
//! parts (parts.json) and the assembly fixture's destinations: the robot program a cell
//! controller runs (program.json, Fig. 17 and 20 of the paper).
//!
//! - Each "obtain coordinates of X by vision" step (`locate`) gets X's world pose from
//!   parts.json, with the pixel pose and the score. Templates are named after the
//!   product's components: component `shaft` is the part `shaft` of parts.json.
//! - Each "obtain coordinates on assembly jig where X is to be placed" (`locate_place`)
//!   gets X's destination from the fixture (Table 4, last column). Without a fixture the
//!   destination is the controller's taught point `jig:X`, named but without coordinates:
//!   cells commonly teach jig positions by hand, and a program that names them is still
//!   complete.
//! - A component of count k (the REPEAT line of Fig. 8) binds k pieces: the k best
//!   matches, and k fixture places (the fixture lists the part k times, in order).
//! - A part that parts.json reports missing, or with fewer matches than pieces, stops
//!   binding at its locate step: the paper's "No match found". The program up to that
//!   step is returned with the stop, so that the caller may write it (`--partial`).
//!
//! Everything that makes the inputs unusable (a component without a part in parts.json,
//! matches without world coordinates, a fixture without the part's place) is an input
//! error, found before any step is bound, so it never hides behind a missing part.

use serde::{Deserialize, Serialize};

use crate::product::Component;
use crate::taskplan::{Action, PlanDoc, Step};
use crate::vision::locate::{PartDoc, PartsDoc};

pub const SCHEMA: &str = "asmplan/program/v1";
pub const FIXTURE_SCHEMA: &str = "asmplan/fixture/v1";

/// fixture.json: where each part goes on the assembly jig, in robot-table millimetres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FixtureDoc {
    pub schema: String,
    /// What the fixture is, for people.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub name: String,
    /// One entry per piece; a part of count k is listed k times, in the order placed.
    pub places: Vec<Place>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Place {
    pub part: String,
    pub x_mm: f64,
    pub y_mm: f64,
    #[serde(default)]
    pub angle_deg: f64,
}

/// Where a target's coordinates come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Source {
    /// A match in parts.json.
    Vision,
    /// A place in fixture.json.
    Fixture,
    /// A point taught on the controller: named, no coordinates.
    Taught,
}

/// One pose the robot moves to: a located piece or its place on the jig.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Target {
    /// `shaft`, `screw#2` (piece 2 of 4), `jig:shaft`.
    pub name: String,
    pub source: Source,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub x_mm: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub y_mm: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub angle_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub x_px: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub y_px: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub angle_px_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub score: Option<f64>,
}

/// A plan step, with its targets when it is a vision step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ProgramStep {
    pub block: i64,
    pub component: i64,
    pub action: Action,
    pub text: String,
    /// The tool a tool step takes or returns: `gripper N` (the component's tool; the
    /// one held, for a return) or `screwdriver`.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub tool: Option<String>,
    #[serde(skip_serializing_if = "Vec::is_empty", default)]
    pub targets: Vec<Target>,
}

/// Why binding stopped: the part was not found (enough times) in the bin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Stop {
    pub block: i64,
    pub component: i64,
    pub part: String,
    pub needed: usize,
    pub found: usize,
    pub message: String,
}

/// program.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ProgramDoc {
    pub schema: String,
    pub product: String,
    pub sequence: Vec<u32>,
    /// False when binding stopped at a missing part; `steps` then ends before it.
    pub complete: bool,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub stopped: Option<Stop>,
    pub steps: Vec<ProgramStep>,
}

fn component<'a>(plan: &'a PlanDoc, step: &Step) -> Option<&'a Component> {
    let id = u32::try_from(step.component).ok()?;
    plan.product.components.iter().find(|c| c.id == id)
}

/// The part a plan step's component is, and how many pieces it has.
fn part_of(plan: &PlanDoc, step: &Step) -> Option<(String, usize)> {
    component(plan, step).map(|c| (c.name.clone(), c.count.max(1) as usize))
}

/// The farthest a pose may lie from the robot table's origin (mm), and the largest
/// pixel coordinate: beyond them a number is a mistake, not a cell.
pub const MAX_WORLD_MM: f64 = 100_000.0;
pub const MAX_PIXEL: f64 = 1e7;

/// Why a plan, its parts and its fixture cannot be bound. Each message names the
/// file and the place in it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BindError {
    #[error("{what} = {value} is not a number within ±{limit}")]
    OutOfRange {
        what: String,
        value: f64,
        limit: f64,
    },
    #[error("plan.json: product: {0}")]
    Product(String),
    #[error("plan.json: sequence names component {0} more than once")]
    RepeatedComponent(u32),
    #[error("plan.json: sequence is not an order of the product's components (one is missing or unknown)")]
    NotAnOrder,
    #[error("plan.json: steps[{step}] ({text:?}) names component {component}, which is not in the plan's product")]
    UnknownComponent {
        step: usize,
        text: String,
        component: i64,
    },
    #[error("parts.json: part {0:?} is listed twice")]
    RepeatedPart(String),
    #[error("fixture.json: places[{later}] and places[{earlier}] put two pieces of {part} at the same point; each piece needs its own place")]
    SharedPlace {
        later: usize,
        earlier: usize,
        part: String,
    },
    #[error("parts.json has no part {name:?} (component {component}); name the templates after the product's components ({name}.png); it has: {}", known.join(", "))]
    MissingPart {
        name: String,
        component: i64,
        known: Vec<String>,
    },
    #[error(
        "parts.json: part {0:?} has no world coordinates; run locate with --calibration calib.json"
    )]
    NotCalibrated(String),
    #[error("fixture.json gives {places} place(s) for {part:?}, which has {pieces} piece(s); list the part once per piece")]
    TooFewPlaces {
        part: String,
        places: usize,
        pieces: usize,
    },
}

/// Checks that a number is finite and within ±`limit`, naming it.
fn within(v: f64, limit: f64, what: impl FnOnce() -> String) -> Result<(), BindError> {
    if v.is_finite() && v.abs() <= limit {
        Ok(())
    } else {
        Err(BindError::OutOfRange {
            what: what(),
            value: v,
            limit,
        })
    }
}

/// Checks the three documents on their own: a valid product whose sequence names
/// each component once, steps with known actions and components, finite and
/// plausible coordinates, each part once in parts.json, no two pieces of a part at
/// one fixture place.
fn check_documents(
    plan: &PlanDoc,
    parts: &PartsDoc,
    fixture: Option<&FixtureDoc>,
) -> Result<(), BindError> {
    plan.product
        .validate()
        .map_err(|e| BindError::Product(e.message))?;
    let mut seq = plan.sequence.clone();
    seq.sort_unstable();
    let ids = plan.product.ids();
    if seq != ids {
        let repeated = seq.windows(2).find(|w| w[0] == w[1]).map(|w| w[0]);
        return Err(match repeated {
            Some(id) => BindError::RepeatedComponent(id),
            None => BindError::NotAnOrder,
        });
    }
    for (k, step) in plan.steps.iter().enumerate() {
        // Component 0 is none: the closing tool return belongs to no component.
        if step.component != 0 && component(plan, step).is_none() {
            return Err(BindError::UnknownComponent {
                step: k,
                text: step.text.clone(),
                component: step.component,
            });
        }
    }
    for (k, part) in parts.parts.iter().enumerate() {
        if parts.parts[..k].iter().any(|p| p.name == part.name) {
            return Err(BindError::RepeatedPart(part.name.clone()));
        }
        for (j, m) in part.matches.iter().enumerate() {
            let at = |f: &str| format!("parts.json: {} match {}: {f}", part.name, j + 1);
            within(m.x, MAX_PIXEL, || at("x"))?;
            within(m.y, MAX_PIXEL, || at("y"))?;
            within(m.angle_deg, 3600.0, || at("angle_deg"))?;
            within(m.score, 1000.0, || at("score"))?;
            for (v, f) in [(m.x_mm, "x_mm"), (m.y_mm, "y_mm")] {
                if let Some(v) = v {
                    within(v, MAX_WORLD_MM, || at(f))?;
                }
            }
            if let Some(a) = m.angle_world_deg {
                within(a, 3600.0, || at("angle_world_deg"))?;
            }
        }
    }
    if let Some(f) = fixture {
        for (k, p) in f.places.iter().enumerate() {
            let at = |f: &str| format!("fixture.json: places[{k}] ({}): {f}", p.part);
            within(p.x_mm, MAX_WORLD_MM, || at("x_mm"))?;
            within(p.y_mm, MAX_WORLD_MM, || at("y_mm"))?;
            within(p.angle_deg, 3600.0, || at("angle_deg"))?;
            // Parts stack on the jig (a shaft goes into its bearing block), but two
            // pieces of one part cannot share a place.
            if let Some(j) = f.places[..k]
                .iter()
                .position(|q| q.part == p.part && (q.x_mm, q.y_mm) == (p.x_mm, p.y_mm))
            {
                return Err(BindError::SharedPlace {
                    later: k,
                    earlier: j,
                    part: p.part.clone(),
                });
            }
        }
    }
    Ok(())
}

/// Checks, before binding, that every vision step can be bound from these inputs.
fn check(plan: &PlanDoc, parts: &PartsDoc, fixture: Option<&FixtureDoc>) -> Result<(), BindError> {
    check_documents(plan, parts, fixture)?;
    for (k, step) in plan.steps.iter().enumerate() {
        if step.action != Action::Locate && step.action != Action::LocatePlace {
            continue;
        }
        let (name, pieces) = part_of(plan, step).ok_or_else(|| BindError::UnknownComponent {
            step: k,
            text: step.text.clone(),
            component: step.component,
        })?;
        if step.action == Action::Locate {
            let part = find_part(parts, &name).ok_or_else(|| BindError::MissingPart {
                name: name.clone(),
                component: step.component,
                known: parts.parts.iter().map(|p| p.name.clone()).collect(),
            })?;
            if part.matches.iter().any(|m| m.x_mm.is_none()) {
                return Err(BindError::NotCalibrated(name));
            }
        } else if let Some(f) = fixture {
            let places = f.places.iter().filter(|p| p.part == name).count();
            if places < pieces {
                return Err(BindError::TooFewPlaces {
                    part: name,
                    places,
                    pieces,
                });
            }
        }
    }
    Ok(())
}

fn find_part<'a>(parts: &'a PartsDoc, name: &str) -> Option<&'a PartDoc> {
    parts.parts.iter().find(|p| p.name == name)
}

fn piece_name(name: &str, k: usize, pieces: usize) -> String {
    if pieces > 1 {
        format!("{name}#{}", k + 1)
    } else {
        name.to_string()
    }
}

fn vision_targets(part: &PartDoc, pieces: usize) -> Vec<Target> {
    part.matches
        .iter()
        .take(pieces)
        .enumerate()
        .map(|(k, m)| Target {
            name: piece_name(&part.name, k, pieces),
            source: Source::Vision,
            x_mm: m.x_mm,
            y_mm: m.y_mm,
            angle_deg: m.angle_world_deg,
            x_px: Some(m.x),
            y_px: Some(m.y),
            angle_px_deg: Some(m.angle_deg),
            score: Some(m.score),
        })
        .collect()
}

fn jig_targets(name: &str, pieces: usize, fixture: Option<&FixtureDoc>) -> Vec<Target> {
    let empty = Target {
        name: String::new(),
        source: Source::Taught,
        x_mm: None,
        y_mm: None,
        angle_deg: None,
        x_px: None,
        y_px: None,
        angle_px_deg: None,
        score: None,
    };
    let jig = |k| format!("jig:{}", piece_name(name, k, pieces));
    match fixture {
        None => (0..pieces)
            .map(|k| Target {
                name: jig(k),
                ..empty.clone()
            })
            .collect(),
        Some(f) => f
            .places
            .iter()
            .filter(|p| p.part == name)
            .take(pieces)
            .enumerate()
            .map(|(k, p)| Target {
                name: jig(k),
                source: Source::Fixture,
                x_mm: Some(p.x_mm),
                y_mm: Some(p.y_mm),
                angle_deg: Some(p.angle_deg),
                ..empty.clone()
            })
            .collect(),
    }
}

/// Binds a plan to the located parts and the fixture.
///
/// # Errors
/// The inputs cannot be bound (see the module doc); a missing part is not an error but
/// a program with `complete: false` and `stopped` set.
pub fn bind(
    plan: &PlanDoc,
    parts: &PartsDoc,
    fixture: Option<&FixtureDoc>,
) -> Result<ProgramDoc, BindError> {
    check(plan, parts, fixture)?;
    let mut steps = Vec::with_capacity(plan.steps.len());
    let mut stopped = None;
    let mut held: Option<String> = None;
    for step in &plan.steps {
        let mut targets = Vec::new();
        let tool = match step.action {
            Action::TakeTool => {
                held = component(plan, step).map(|c| format!("gripper {}", c.tool));
                held.clone()
            }
            Action::ReturnTool => held.take(),
            Action::TakeScrewdriver | Action::ReturnScrewdriver => Some("screwdriver".to_string()),
            _ => None,
        };
        if let Some((name, pieces)) = part_of(plan, step) {
            match step.action {
                Action::Locate => {
                    // `check` found every part; a missing one here is still an error.
                    let part = find_part(parts, &name).ok_or_else(|| BindError::MissingPart {
                        name: name.clone(),
                        component: step.component,
                        known: parts.parts.iter().map(|p| p.name.clone()).collect(),
                    })?;
                    targets = vision_targets(part, pieces);
                    if targets.len() < pieces {
                        let message = if pieces == 1 && part.suppressed > 0 {
                            format!(
                                "No match found: {name} (block {}; its best place is taken by a better match of another part)",
                                step.block
                            )
                        } else if pieces == 1 {
                            format!(
                                "No match found: {name} (block {}; best score {:.0} < threshold {:.0})",
                                step.block, part.best_score, parts.threshold
                            )
                        } else {
                            format!(
                                "No match found: {name} (block {}): {} of {pieces} pieces found; locate finds that many only with --max-matches {pieces}",
                                step.block,
                                targets.len()
                            )
                        };
                        stopped = Some(Stop {
                            block: step.block,
                            component: step.component,
                            part: name,
                            needed: pieces,
                            found: targets.len(),
                            message,
                        });
                        break;
                    }
                }
                Action::LocatePlace => targets = jig_targets(&name, pieces, fixture),
                _ => {}
            }
        }
        steps.push(ProgramStep {
            block: step.block,
            component: step.component,
            action: step.action,
            text: step.text.clone(),
            tool,
            targets,
        });
    }
    Ok(ProgramDoc {
        schema: SCHEMA.into(),
        product: plan.product.name.clone(),
        sequence: plan.sequence.clone(),
        complete: stopped.is_none(),
        stopped,
        steps,
    })
}

/// The robot instruction of a plan action, and whether it moves to the block's part
/// (`Some(false)`) or to its place on the jig (`Some(true)`).
fn instruction_of(action: Action) -> (&'static str, Option<bool>) {
    match action {
        Action::TakeTool | Action::TakeScrewdriver => ("TAKE", None),
        Action::ReturnTool | Action::ReturnScrewdriver => ("RETURN", None),
        Action::Reorient => ("REORIENT", None),
        Action::Locate => ("VISION", Some(false)),
        Action::Pick => ("MOVJ", Some(false)),
        Action::LocatePlace => ("JIG", Some(true)),
        Action::Place | Action::Screw => ("MOVL", Some(true)),
        Action::Operator | Action::Confirm => ("WAIT", None),
        Action::Repeat => ("REPEAT", None),
        Action::Done => ("END", None),
        Action::Block => ("NOTE", None),
    }
}

fn pose(t: &Target) -> String {
    match (t.x_mm, t.y_mm, t.angle_deg) {
        (Some(x), Some(y), Some(a)) => format!("X {x:>9.2} Y {y:>9.2} A {a:>7.2}"),
        _ => format!("{:<33}", "(taught point)"),
    }
}

/// One line of the program with its pieces unrolled.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Line<'a> {
    /// A block's heading.
    Note(&'a ProgramStep),
    /// An instruction, numbered from 1 in order, with the piece it acts on (0 for a
    /// part of one piece) and the target it moves to, if any.
    Instruction {
        number: usize,
        step: &'a ProgramStep,
        piece: usize,
        target: Option<&'a Target>,
    },
    /// The REPEAT step of a part of several pieces, after its last piece.
    Repeated(&'a ProgramStep),
}

/// The program as the robot runs it: a component of several pieces has its block
/// unrolled once per piece, from its locate step on, each pick going to piece k and each
/// place to place k.
pub fn unroll<'a>(doc: &'a ProgramDoc) -> Vec<Line<'a>> {
    let mut lines = Vec::with_capacity(doc.steps.len());
    let mut number = 0;
    let mut instruction = |lines: &mut Vec<Line<'a>>, step: &'a ProgramStep, piece, target| {
        number += 1;
        lines.push(Line::Instruction {
            number,
            step,
            piece,
            target,
        });
    };
    let mut i = 0;
    while i < doc.steps.len() {
        let block = doc.steps[i].block;
        let end = doc.steps[i..]
            .iter()
            .position(|s| s.block != block)
            .map_or(doc.steps.len(), |k| i + k);
        let steps = &doc.steps[i..end];
        let part = steps.iter().find(|s| s.action == Action::Locate);
        let jig = steps.iter().find(|s| s.action == Action::LocatePlace);
        let pieces = part.map_or(1, |s| s.targets.len().max(1));
        let first_piece_step = steps
            .iter()
            .position(|s| s.action == Action::Locate)
            .unwrap_or(steps.len());
        for s in &steps[..first_piece_step] {
            if s.action == Action::Block {
                lines.push(Line::Note(s));
            } else {
                instruction(&mut lines, s, 0, None);
            }
        }
        for k in 0..pieces {
            for s in &steps[first_piece_step..] {
                if s.action == Action::Repeat {
                    if k + 1 == pieces {
                        lines.push(Line::Repeated(s));
                    }
                    continue;
                }
                let target = match instruction_of(s.action).1 {
                    Some(false) => part.and_then(|p| p.targets.get(k)),
                    Some(true) => jig.and_then(|p| p.targets.get(k)),
                    None => None,
                };
                instruction(&mut lines, s, k, target);
            }
        }
        i = end;
    }
    lines
}

/// The text form: numbered robot instructions, one block per component, the pieces of
/// a part unrolled ([`unroll`]).
pub fn text(doc: &ProgramDoc) -> String {
    use std::fmt::Write as _;
    let mut out = format!(
        "; {} — sequence {}\n",
        doc.product,
        doc.sequence
            .iter()
            .map(u32::to_string)
            .collect::<Vec<_>>()
            .join(" ")
    );
    for line in unroll(doc) {
        match line {
            Line::Note(s) => {
                let _ = writeln!(out, "; {}", s.text);
            }
            Line::Repeated(s) => {
                let _ = writeln!(out, "; {} (unrolled above)", s.text);
            }
            Line::Instruction {
                number,
                step: s,
                target,
                ..
            } => {
                let op = instruction_of(s.action).0;
                let (name, at) = target.map_or_else(
                    || (s.tool.clone().unwrap_or_default(), format!("{:<33}", "")),
                    |t| (t.name.clone(), pose(t)),
                );
                let _ = writeln!(out, "{number:04}  {op:<8} {name:<20} {at}  ; {}", s.text);
            }
        }
    }
    if let Some(stop) = &doc.stopped {
        let _ = writeln!(out, "; STOPPED: {}", stop.message);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::product::parse_product_toml;
    use crate::vision::locate::MatchDoc;

    fn plan(toml: &str, sequence: &[u32]) -> PlanDoc {
        let product = parse_product_toml(toml).expect("product");
        crate::taskplan::plan(&product, sequence, &[], crate::rules::Limits::default())
            .expect("plan")
    }

    const TWO: &str = r#"
name = "two"
base = 1
[[component]]
id = 1
name = "base"
direction = "z-"
tool = 1
[[component]]
id = 2
name = "screw"
kind = "fastener"
count = 3
direction = "z-"
tool = 2
after = [1]
"#;

    fn found(name: &str, n: usize) -> PartDoc {
        PartDoc {
            name: name.into(),
            found: n > 0,
            matches: (0..n)
                .map(|k| MatchDoc {
                    x: 100.0 + k as f64,
                    y: 50.0,
                    angle_deg: 10.0 * k as f64,
                    scale: 1.0,
                    score: 990.0 - k as f64,
                    x_mm: Some(200.0 + k as f64),
                    y_mm: Some(-5.0),
                    angle_world_deg: Some(350.0 - 10.0 * k as f64),
                })
                .collect(),
            best_score: if n > 0 { 990.0 } else { 700.0 },
            template: [40, 30],
            suppressed: 0,
        }
    }

    fn parts(list: Vec<PartDoc>) -> PartsDoc {
        PartsDoc {
            schema: crate::vision::locate::SCHEMA.into(),
            scene: [640, 480],
            threshold: 850.0,
            levels: 4,
            scales: [0.8, 1.25],
            parts: list,
        }
    }

    fn fixture(places: &[(&str, f64)]) -> FixtureDoc {
        FixtureDoc {
            schema: FIXTURE_SCHEMA.into(),
            name: String::new(),
            places: places
                .iter()
                .map(|&(part, x)| Place {
                    part: part.into(),
                    x_mm: x,
                    y_mm: 1.0,
                    angle_deg: 90.0,
                })
                .collect(),
        }
    }

    #[test]
    fn every_vision_step_gets_its_pieces_and_places() {
        let plan = plan(TWO, &[1, 2]);
        let fix = fixture(&[
            ("screw", 11.0),
            ("base", 5.0),
            ("screw", 12.0),
            ("screw", 13.0),
        ]);
        let doc = bind(
            &plan,
            &parts(vec![found("base", 1), found("screw", 4)]),
            Some(&fix),
        )
        .expect("binds");
        assert!(doc.complete);
        assert_eq!(doc.steps.len(), plan.steps.len());
        let targets = |action: &str, component: i64| {
            doc.steps
                .iter()
                .find(|s| s.action.as_str() == action && s.component == component)
                .map(|s| s.targets.clone())
                .expect("step")
        };
        let screws = targets("locate", 2);
        // Three pieces: the three best of four matches, in order.
        let names: Vec<&str> = screws.iter().map(|t| t.name.as_str()).collect();
        assert_eq!(names, ["screw#1", "screw#2", "screw#3"]);
        assert_eq!(screws[2].x_mm, Some(202.0));
        assert_eq!(screws[2].angle_deg, Some(330.0));
        assert_eq!(screws[2].x_px, Some(102.0));
        assert_eq!(screws[2].score, Some(988.0));
        let jig = targets("locate_place", 2);
        let xs: Vec<Option<f64>> = jig.iter().map(|t| t.x_mm).collect();
        assert_eq!(xs, [Some(11.0), Some(12.0), Some(13.0)]);
        assert_eq!(targets("locate_place", 1)[0].x_mm, Some(5.0));
        assert!(targets("pick", 1).is_empty());
    }

    #[test]
    fn without_a_fixture_the_places_are_taught_points() {
        let plan = plan(TWO, &[1, 2]);
        let doc = bind(
            &plan,
            &parts(vec![found("base", 1), found("screw", 3)]),
            None,
        )
        .expect("binds");
        let jig = &doc
            .steps
            .iter()
            .find(|s| s.action == Action::LocatePlace && s.component == 2)
            .expect("step")
            .targets;
        assert_eq!(jig.len(), 3);
        assert!(jig
            .iter()
            .all(|t| t.source == Source::Taught && t.x_mm.is_none()));
        assert_eq!(jig[1].name, "jig:screw#2");
    }

    #[test]
    fn a_missing_part_stops_at_its_locate_step() {
        let plan = plan(TWO, &[1, 2]);
        let doc = bind(
            &plan,
            &parts(vec![found("base", 1), found("screw", 2)]),
            None,
        )
        .expect("binds");
        assert!(!doc.complete);
        let stop = doc.stopped.as_ref().expect("stopped");
        assert_eq!(
            (stop.part.as_str(), stop.needed, stop.found),
            ("screw", 3, 2)
        );
        assert!(
            stop.message.starts_with("No match found: screw"),
            "{}",
            stop.message
        );
        assert!(stop.message.contains("--max-matches 3"), "{}", stop.message);
        // The program ends right before the screw's locate step.
        let at = plan
            .steps
            .iter()
            .position(|s| s.action == Action::Locate && s.component == 2)
            .expect("locate step");
        assert_eq!(doc.steps.len(), at);
        let doc = bind(
            &plan,
            &parts(vec![found("base", 0), found("screw", 3)]),
            None,
        )
        .expect("binds");
        assert_eq!(doc.stopped.expect("stopped").part, "base");
        assert!(doc.steps.iter().all(|s| s.action != Action::Locate));
    }

    #[test]
    fn unusable_inputs_are_errors_even_after_a_missing_part() {
        let plan = plan(TWO, &[1, 2]);
        let err = bind(&plan, &parts(vec![found("base", 0)]), None).unwrap_err();
        assert!(
            matches!(&err, BindError::MissingPart { name, .. } if name == "screw"),
            "{err}"
        );
        assert!(err.to_string().contains("no part \"screw\""), "{err}");
        let mut uncalibrated = found("screw", 3);
        uncalibrated.matches[1].x_mm = None;
        let err = bind(&plan, &parts(vec![found("base", 1), uncalibrated]), None).unwrap_err();
        assert_eq!(err, BindError::NotCalibrated("screw".into()));
        assert!(err.to_string().contains("--calibration"), "{err}");
        let fix = fixture(&[("base", 5.0), ("screw", 1.0)]);
        let err = bind(
            &plan,
            &parts(vec![found("base", 1), found("screw", 3)]),
            Some(&fix),
        )
        .unwrap_err();
        assert_eq!(
            err,
            BindError::TooFewPlaces {
                part: "screw".into(),
                places: 1,
                pieces: 3
            }
        );
        assert!(
            err.to_string()
                .contains("1 place(s) for \"screw\", which has 3"),
            "{err}"
        );
    }

    #[test]
    fn the_text_form_unrolls_the_pieces_with_their_coordinates() {
        let plan = plan(TWO, &[1, 2]);
        let fix = fixture(&[
            ("base", 5.0),
            ("screw", 11.0),
            ("screw", 12.0),
            ("screw", 13.0),
        ]);
        let doc = bind(
            &plan,
            &parts(vec![found("base", 1), found("screw", 3)]),
            Some(&fix),
        )
        .expect("binds");
        let t = text(&doc);
        let lines: Vec<&str> = t.lines().collect();
        let with = |needle: &str| lines.iter().filter(|l| l.contains(needle)).count();
        // Each piece is located, picked, aligned and screwed at its own coordinates.
        for k in 1..=3 {
            assert_eq!(with(&format!("VISION   screw#{k} ")), 1, "{t}");
            assert_eq!(with(&format!("MOVJ     screw#{k} ")), 1, "{t}");
            assert_eq!(with(&format!("MOVL     jig:screw#{k} ")), 2, "{t}");
        }
        assert!(
            t.contains("MOVL     jig:screw#3          X     13.00 Y      1.00 A   90.00"),
            "{t}"
        );
        assert!(
            t.contains("VISION   screw#2              X    201.00 Y     -5.00 A  340.00"),
            "{t}"
        );
        assert_eq!(with("(unrolled above)"), 1, "{t}");
        // Numbered without gaps.
        let numbers: Vec<usize> = lines
            .iter()
            .filter_map(|l| l.split_whitespace().next()?.parse().ok())
            .collect();
        assert_eq!(numbers, (1..=numbers.len()).collect::<Vec<_>>());
        assert!(lines.last().expect("lines").contains("END"), "{t}");
        // Tools by name: the base's gripper 1, returned when the screws need gripper 2.
        let tools: Vec<&str> = lines
            .iter()
            .filter(|l| l.contains("TAKE") || l.contains("RETURN"))
            .map(|l| l.split(';').next().unwrap_or("").trim_end())
            .collect();
        assert_eq!(
            &tools[..4],
            [
                "0001  TAKE     gripper 1",
                "0006  RETURN   gripper 1",
                "0007  TAKE     gripper 2",
                "0012  TAKE     screwdriver"
            ],
            "{t}"
        );
        assert!(
            tools.last().expect("tools").ends_with("RETURN   gripper 2"),
            "{t}"
        );
    }
}
