//! The program as arm motions (Fig. 20): each instruction of program.json becomes a
//! visit, a joint move followed by linear moves and actions, timed and checked.
//!
//! - A pick: joint move to the safe height above the part; linear move down to the
//!   approach height; the approach at approach speed; close; the retreat; linear move
//!   up to the safe height. A place is the same at the jig, opening instead.
//! - A vision step: joint move to the camera-clear pose (unless there), then the
//!   camera's time. The start and end are at home.
//! - A tool change: the same down-and-up at the tool's rack slot, locking or unlocking
//!   the tool changer at the bottom. The screwdriver is grasped from its holder.
//! - The gripper points down, turned by the part's angle plus a multiple of the
//!   gripper's symmetry, the multiple that turns the wrist least; the place turns the
//!   part by the jig's angle the shorter way round.
//!
//! Each joint move's target takes, of the inverse-kinematics branches, the one the
//! synchronised move reaches soonest (ties: the least total joint travel) from which
//! the linear moves of the visit can be followed in the same configuration. A linear
//! move is checked along its path: bisected until the joint-interpolated motion between
//! checked points keeps the TCP within `path_tolerance_mm` of the line, with every
//! checked point inside the limits and clear of the wrist's and the shoulder's
//! singularities by the cell's margins.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

use super::cell::Cell;
use super::document::{
    BlockTime, Breakdown, Kind, Point, Problem, RobotDoc, Tcp, Waypoint, SCHEMA,
};
use super::ik::{Config, Unreachable};
use super::model::{rotation, to_rpy, Pose, Robot};
use super::solver::Solver;
use super::timing::Profile;
use crate::bind::{unroll, Line, ProgramDoc, ProgramStep, Target};
use crate::taskplan::Action;

/// A sample of the joint trajectory (for `--format ros` and the joint plot).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub t: f64,
    pub q: [f64; 6],
    pub qd: [f64; 6],
}

/// What [`plan`] makes: robot.json and the sampled trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct Planned {
    pub doc: RobotDoc,
    pub trajectory: Vec<Sample>,
}

/// An input the robot stage cannot work from (exit 1, unlike an unreachable step).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    #[error("the plan takes {tool:?}, which the cell does not list; add [tool.\"{tool}\"] with its rack = [x_mm, y_mm, z_mm, yaw_deg]")]
    UnknownTool { tool: String },
    #[error("step {step}: {action} has {what}; program.json is written by asmplan bind")]
    Incomplete {
        step: usize,
        action: &'static str,
        what: &'static str,
    },
    #[error("step {step}: {target} is a taught point without coordinates; bind the plan with --fixture so that every place has coordinates")]
    Taught { step: usize, target: String },
    #[error(
        "{pose}: joint {joint} at {value:.1}° is outside its limits ({lower:.1}° … {upper:.1}°)"
    )]
    RestPose {
        pose: &'static str,
        joint: String,
        value: f64,
        lower: f64,
        upper: f64,
    },
}

/// Where a visit's time is counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Share {
    Motion,
    ToolChange,
    Gripper,
    Vision,
    Other,
}

/// One thing a visit does.
#[derive(Debug, Clone)]
enum Item {
    /// Joint move to a flange pose (the branch is chosen).
    Joint { flange: Pose, what: String },
    /// Joint move to joint angles.
    JointTo { q: [f64; 6], what: String },
    /// Linear move of the TCP to where it is when the flange is at `flange`.
    Line {
        flange: Pose,
        speed: f64,
        what: String,
    },
    /// An action in place; it may change the TCP's distance from the flange.
    Act {
        kind: Kind,
        seconds: f64,
        what: String,
        share: Share,
        tool_length: Option<f64>,
    },
}

/// A visit done: its segments, ready to append.
struct Segment {
    kind: Kind,
    what: String,
    share: Share,
    q: [f64; 6],
    tool_length: f64,
    duration: f64,
    /// Samples relative to the segment's start.
    samples: Vec<Sample>,
    config: Config,
    branches: Vec<[f64; 6]>,
}

struct Arm<'a> {
    robot: &'a Robot,
    solver: Solver,
    cell: &'a Cell,
    speed: [f64; 6],
    accel: [f64; 6],
    /// The robot base in the world frame.
    base: Pose,
}

/// The flange-to-TCP transform of a tool of this length: the TCP's z axis is the
/// flange's x axis (the approach), the TCP `length` along it.
fn tool_frame(length: f64) -> Pose {
    Pose {
        p: Vector3::new(length, 0.0, 0.0),
        r: rotation([0.0, 1.0, 0.0], std::f64::consts::FRAC_PI_2),
    }
}

/// A TCP pointing down at a world point, turned by `yaw` about the vertical.
fn down(p: Vector3<f64>, yaw: f64) -> Pose {
    Pose {
        p,
        r: rotation([0.0, 0.0, 1.0], yaw) * rotation([1.0, 0.0, 0.0], std::f64::consts::PI),
    }
}

/// The yaw of a down-pointing TCP: the angle of its x axis about the vertical.
fn yaw_of(r: &Matrix3<f64>) -> f64 {
    r[(1, 0)].atan2(r[(0, 0)])
}

fn config_name(c: Config) -> String {
    format!(
        "{} {} {}",
        if c.front { "front" } else { "back" },
        if c.elbow_plus { "elbow+" } else { "elbow-" },
        if c.wrist_plus { "wrist+" } else { "wrist-" }
    )
}

fn config_of(solver: &Solver, robot: &Robot, q: &[f64; 6]) -> Config {
    let pose = robot.flange(q);
    solver
        .solve(robot, &pose, q)
        .ok()
        .and_then(|sols| {
            sols.into_iter()
                .min_by(|a, b| dist(&a.q, q).total_cmp(&dist(&b.q, q)))
                .map(|s| s.config)
        })
        .unwrap_or(Config {
            front: true,
            elbow_plus: true,
            wrist_plus: true,
        })
}

fn dist(a: &[f64; 6], b: &[f64; 6]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum()
}

fn lerp(a: &[f64; 6], b: &[f64; 6], s: f64) -> [f64; 6] {
    std::array::from_fn(|k| a[k] + (b[k] - a[k]) * s)
}

/// Distance of a point from the segment a–b.
fn off_line(p: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let ab = b - a;
    let l2 = ab.norm_squared();
    let s = if l2 == 0.0 {
        0.0
    } else {
        ((p - a).dot(&ab) / l2).clamp(0.0, 1.0)
    };
    (p - (a + ab * s)).norm()
}

const MAX_DEPTH: u32 = 18;
const MAX_PATH_POINTS: usize = 20_000;

impl Arm<'_> {
    fn tcp(&self, q: &[f64; 6], length: f64) -> Pose {
        self.robot.flange(q).then(&tool_frame(length))
    }

    /// The flange pose that puts a tool of this length's TCP at a down pose given in
    /// the world frame.
    fn flange_for(&self, world_tcp: Vector3<f64>, world_yaw: f64, length: f64) -> Pose {
        let inv = self.base.inverse();
        let tcp = inv.then(&down(world_tcp, world_yaw));
        tcp.then(&tool_frame(length).inverse())
    }

    fn why(&self, u: &Unreachable) -> String {
        match u {
            Unreachable::TooFar {
                distance_mm,
                reach_mm,
            } => format!(
                "the wrist centre would be {distance_mm:.0} mm from the shoulder; the arm reaches {reach_mm:.0} mm"
            ),
            Unreachable::TooNear {
                distance_mm,
                nearest_mm,
            } => format!(
                "the wrist centre would be {distance_mm:.0} mm from the shoulder; the folded arm comes no nearer than {nearest_mm:.0} mm"
            ),
            Unreachable::NoSolution { error_mm } => format!(
                "no joint angles reach the pose (the nearest found is {error_mm:.1} mm off)"
            ),
            Unreachable::Limit {
                joint,
                value,
                lower,
                upper,
            } => {
                let name = self.robot.joints[*joint].name.trim_start_matches("joint_");
                let (bound, word) = if value > upper {
                    (*upper, "beyond")
                } else {
                    (*lower, "below")
                };
                format!(
                    "joint {name} at {:.1}° {word} its limit {:.1}°",
                    value.to_degrees(),
                    bound.to_degrees()
                )
            }
        }
    }

    /// Checks a point of a linear move against the singularity margins.
    fn clear(&self, q: &[f64; 6]) -> Result<(), String> {
        let (wrist, shoulder) = self.solver.conditioning(self.robot, q);
        let margin = self.cell.wrist_margin_deg.to_radians();
        if wrist < margin.sin() {
            return Err(format!(
                "passes within {:.1}° of the wrist singularity (joint b at 0°; margin {}°)",
                wrist.asin().to_degrees(),
                self.cell.wrist_margin_deg
            ));
        }
        if shoulder < self.cell.shoulder_margin_mm {
            return Err(format!(
                "passes the wrist centre within {shoulder:.0} mm of the S axis (margin {} mm)",
                self.cell.shoulder_margin_mm
            ));
        }
        Ok(())
    }

    /// The checked points of a linear move from `q0` (TCP at `a`) to `b` in
    /// configuration `config`, as (fraction of the way, joints), the start excluded.
    fn line(
        &self,
        q0: &[f64; 6],
        a: &Pose,
        b: &Pose,
        length: f64,
        config: Config,
    ) -> Result<Vec<(f64, [f64; 6])>, String> {
        // The direct conversion: the iterative `from_matrix` starts from the identity and
        // can settle elsewhere for the half-turns a downward tool is made of.
        let quat = |r: &Matrix3<f64>| {
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*r))
        };
        let (qa, qb) = (quat(&a.r), quat(&b.r));
        let at = |s: f64| -> Pose {
            let r = qa.slerp(&qb, s).to_rotation_matrix().into_inner();
            Pose {
                p: a.p + (b.p - a.p) * s,
                r,
            }
        };
        let tool_inv = tool_frame(length).inverse();
        let solve = |s: f64, seed: &[f64; 6]| -> Result<[f64; 6], String> {
            let flange = at(s).then(&tool_inv);
            let sol = self
                .solver
                .solve_in(self.robot, &flange, seed, config)
                .map_err(|u| self.why(&u))?;
            self.clear(&sol.q)?;
            Ok(sol.q)
        };
        let q1 = solve(1.0, q0)?;
        let mut out = Vec::new();
        // Depth-first bisection: pieces still to check, as (s0, q0, s1, q1, depth).
        let mut stack = vec![(0.0, *q0, 1.0, q1, 0u32)];
        while let Some((s0, p0, s1, p1, depth)) = stack.pop() {
            let deviation = [0.25, 0.5, 0.75]
                .iter()
                .map(|&f| off_line(&self.tcp(&lerp(&p0, &p1, f), length).p, &a.p, &b.p))
                .fold(0.0, f64::max);
            if deviation <= self.cell.path_tolerance_mm {
                out.push((s1, p1));
                continue;
            }
            if depth >= MAX_DEPTH || out.len() + stack.len() > MAX_PATH_POINTS {
                return Err(format!(
                    "cannot be followed within {} mm of its line (it passes near a singularity)",
                    self.cell.path_tolerance_mm
                ));
            }
            let sm = 0.5 * (s0 + s1);
            let pm = solve(sm, &lerp(&p0, &p1, 0.5))?;
            // The second half is checked after the first: push it first.
            stack.push((sm, pm, s1, p1, depth + 1));
            stack.push((s0, p0, sm, pm, depth + 1));
        }
        Ok(out)
    }

    /// A joint move's profile and samples.
    fn joint_segment(&self, q0: &[f64; 6], q1: &[f64; 6]) -> (f64, Vec<Sample>) {
        let delta: [f64; 6] = std::array::from_fn(|k| q1[k] - q0[k]);
        let p = Profile::joint_move(&delta, &self.speed, &self.accel);
        let mut times = vec![0.0];
        let [c1, c2] = p.corners();
        // A sample every 0.1 s, at most 1000 (a move of the slowest cell's lasts minutes).
        let pieces = (p.duration / 0.1).ceil().clamp(1.0, 1000.0) as usize;
        times.extend((1..pieces).map(|i| p.duration * i as f64 / pieces as f64));
        times.extend([c1, c2, p.duration]);
        times.sort_by(f64::total_cmp);
        times.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        let samples = times
            .into_iter()
            .map(|t| {
                let (s, sd) = p.at(t);
                Sample {
                    t,
                    q: std::array::from_fn(|k| q0[k] + delta[k] * s),
                    qd: std::array::from_fn(|k| delta[k] * sd),
                }
            })
            .collect();
        (p.duration, samples)
    }

    /// A linear move's time and samples, from its checked points: the TCP's trapezoid
    /// along the line, slowed so that no joint exceeds its speed, and its acceleration
    /// (dq/ds·s̈ + d²q/ds²·ṡ²) stays within the limit.
    fn line_segment(
        &self,
        q0: &[f64; 6],
        points: &[(f64, [f64; 6])],
        length_mm: f64,
        speed: f64,
    ) -> (f64, Vec<Sample>) {
        let mut all = vec![(0.0, *q0)];
        all.extend_from_slice(points);
        if length_mm < 1e-9 {
            return (0.0, vec![]);
        }
        let slopes: Vec<[f64; 6]> = all
            .windows(2)
            .map(|w| {
                let ds = (w[1].0 - w[0].0) * length_mm;
                std::array::from_fn(|k| (w[1].1[k] - w[0].1[k]) / ds)
            })
            .collect();
        let mut g = [0.0f64; 6];
        let mut c = [0.0f64; 6];
        for s in &slopes {
            for k in 0..6 {
                g[k] = g[k].max(s[k].abs());
            }
        }
        for i in 1..slopes.len() {
            let ds = 0.5 * (all[i + 1].0 - all[i - 1].0) * length_mm;
            for k in 0..6 {
                c[k] = c[k].max((slopes[i][k] - slopes[i - 1][k]).abs() / ds);
            }
        }
        let mut v = speed;
        for k in 0..6 {
            if g[k] > 0.0 {
                v = v.min(self.speed[k] / g[k]);
            }
            if c[k] > 0.0 {
                v = v.min((self.accel[k] / (2.0 * c[k])).sqrt());
            }
        }
        let mut a = f64::INFINITY;
        for k in 0..6 {
            if g[k] > 0.0 {
                a = a.min((self.accel[k] - c[k] * v * v) / g[k]);
            }
        }
        if !a.is_finite() {
            a = 1e6;
        }
        let p = Profile::new(length_mm, v, a);
        let samples = all
            .iter()
            .enumerate()
            .map(|(i, &(s, q))| {
                let t = p.time_at(s * length_mm);
                let rate = p.at(t).1;
                let slope = slopes[i.min(slopes.len() - 1)];
                Sample {
                    t,
                    q,
                    qd: std::array::from_fn(|k| slope[k] * rate),
                }
            })
            .collect();
        (p.duration, samples)
    }

    /// Runs a visit from `q0`, trying the first item's branches in order of cost.
    fn visit(&self, q0: &[f64; 6], length0: f64, items: &[Item]) -> Result<Vec<Segment>, String> {
        let Some((first, rest)) = items.split_first() else {
            return Ok(vec![]);
        };
        let starts: Vec<([f64; 6], Config, Vec<[f64; 6]>)> = match first {
            Item::JointTo { q, .. } => {
                vec![(*q, config_of(&self.solver, self.robot, q), vec![])]
            }
            Item::Joint { flange, .. } => {
                let sols = self
                    .solver
                    .solve(self.robot, flange, q0)
                    .map_err(|u| self.why(&u))?;
                let cost = |q: &[f64; 6]| {
                    let delta: [f64; 6] = std::array::from_fn(|k| q[k] - q0[k]);
                    (
                        Profile::joint_move(&delta, &self.speed, &self.accel).duration,
                        dist(q, q0),
                    )
                };
                let mut sols = sols;
                sols.sort_by(|a, b| {
                    let (ca, cb) = (cost(&a.q), cost(&b.q));
                    ca.0.total_cmp(&cb.0).then(ca.1.total_cmp(&cb.1))
                });
                let all: Vec<[f64; 6]> = sols.iter().map(|s| s.q).collect();
                sols.iter()
                    .map(|s| {
                        let others = all.iter().filter(|o| **o != s.q).copied().collect();
                        (s.q, s.config, others)
                    })
                    .collect()
            }
            _ => {
                // A visit that starts in place.
                let config = config_of(&self.solver, self.robot, q0);
                let mut segs = Vec::new();
                self.follow(q0, length0, config, items, &mut segs)?;
                return Ok(segs);
            }
        };
        let mut first_failure = None;
        for (q, config, branches) in starts {
            let (duration, samples) = self.joint_segment(q0, &q);
            let what = match first {
                Item::Joint { what, .. } | Item::JointTo { what, .. } => what.clone(),
                _ => String::new(),
            };
            let mut segs = vec![Segment {
                kind: Kind::Joint,
                what,
                share: Share::Motion,
                q,
                tool_length: length0,
                duration,
                samples,
                config,
                branches,
            }];
            match self.follow(&q, length0, config, rest, &mut segs) {
                Ok(()) => return Ok(segs),
                Err(e) => {
                    first_failure.get_or_insert(e);
                }
            }
        }
        Err(first_failure.unwrap_or_else(|| "no branch".into()))
    }

    /// The linear moves and actions of a visit after its joint move.
    fn follow(
        &self,
        q0: &[f64; 6],
        length0: f64,
        config: Config,
        items: &[Item],
        segs: &mut Vec<Segment>,
    ) -> Result<(), String> {
        let mut q = *q0;
        let mut length = length0;
        for item in items {
            match item {
                Item::Line {
                    flange,
                    speed,
                    what,
                } => {
                    let a = self.tcp(&q, length);
                    let b = flange.then(&tool_frame(length));
                    let points = self
                        .line(&q, &a, &b, length, config)
                        .map_err(|e| format!("{what}: {e}"))?;
                    let (duration, samples) =
                        self.line_segment(&q, &points, (b.p - a.p).norm(), *speed);
                    let end = points.last().map_or(q, |p| p.1);
                    let branches = self
                        .solver
                        .solve(self.robot, &self.robot.flange(&end), &end)
                        .map(|s| {
                            s.into_iter()
                                .map(|s| s.q)
                                .filter(|o| dist(o, &end) > 1e-9)
                                .collect()
                        })
                        .unwrap_or_default();
                    segs.push(Segment {
                        kind: Kind::Linear,
                        what: what.clone(),
                        share: Share::Motion,
                        q: end,
                        tool_length: length,
                        duration,
                        samples,
                        config,
                        branches,
                    });
                    q = end;
                }
                Item::Act {
                    kind,
                    seconds,
                    what,
                    share,
                    tool_length,
                } => {
                    if let Some(l) = tool_length {
                        length = *l;
                    }
                    segs.push(Segment {
                        kind: *kind,
                        what: what.clone(),
                        share: *share,
                        q,
                        tool_length: length,
                        duration: *seconds,
                        samples: vec![
                            Sample {
                                t: 0.0,
                                q,
                                qd: [0.0; 6],
                            },
                            Sample {
                                t: *seconds,
                                q,
                                qd: [0.0; 6],
                            },
                        ],
                        config,
                        branches: vec![],
                    });
                }
                Item::Joint { .. } | Item::JointTo { .. } => {
                    return Err("a visit has one joint move, first".into());
                }
            }
        }
        Ok(())
    }
}

/// The down-and-up at a point: joint move to the safe height, linear move to the
/// approach height, the approach, the action, the retreat, linear move to the safe
/// height. `z` is the world height at the bottom of the TCP of a tool `length` long
/// (the one held, or for a tool change the one in the rack); the flange poses follow
/// from it, whatever the action changes.
fn down_and_up(
    arm: &Arm,
    xy: [f64; 2],
    z: f64,
    yaw: f64,
    length: f64,
    name: &str,
    act: Item,
) -> Vec<Item> {
    let cell = arm.cell;
    let safe = (z + cell.safe_z_mm).max(z + cell.approach_mm.max(cell.retreat_mm));
    let at = |h: f64| arm.flange_for(Vector3::new(xy[0], xy[1], h), yaw, length);
    vec![
        Item::Joint {
            flange: at(safe),
            what: format!("above {name}"),
        },
        Item::Line {
            flange: at(z + cell.approach_mm),
            speed: cell.linear_speed_mm_s,
            what: format!("down to {name}"),
        },
        Item::Line {
            flange: at(z),
            speed: cell.approach_speed_mm_s,
            what: format!("approach {name}"),
        },
        act,
        Item::Line {
            flange: at(z + cell.retreat_mm),
            speed: cell.approach_speed_mm_s,
            what: format!("retreat from {name}"),
        },
        Item::Line {
            flange: at(safe),
            speed: cell.linear_speed_mm_s,
            what: format!("up from {name}"),
        },
    ]
}

/// The part a step acts on, for messages: `cover(6)`, `screw#2(7)`.
fn part_label(step: &ProgramStep, target: Option<&Target>) -> String {
    match target {
        Some(t) => format!("{}({})", t.name.trim_start_matches("jig:"), step.component),
        None => step
            .tool
            .clone()
            .unwrap_or_else(|| format!("component {}", step.component)),
    }
}

/// The multiple of `symmetry` added to `angle` that is nearest `current` (radians).
fn nearest_turn(angle: f64, symmetry: f64, current: f64) -> f64 {
    angle + ((current - angle) / symmetry).round() * symmetry
}

/// The program on the arm.
///
/// # Errors
/// A tool the cell does not list, a place without
/// coordinates, or a rest pose outside the limits. Unreachable steps are not errors:
/// they are listed in the document's `problems`.
pub fn plan(robot: &Robot, cell: &Cell, program: &ProgramDoc) -> Result<Planned, PlanError> {
    let solver = Solver::of(robot);
    let scale = cell.speed_scale;
    let [bx, by, bz, byaw] = cell.base;
    let arm = Arm {
        robot,
        solver,
        cell,
        speed: std::array::from_fn(|k| robot.joints[k].speed * scale),
        accel: cell.accel_rad_s2,
        base: Pose {
            p: Vector3::new(bx, by, bz),
            r: rotation([0.0, 0.0, 1.0], byaw.to_radians()),
        },
    };
    let deg = |a: [f64; 6]| a.map(f64::to_radians);
    let home = deg(cell.home_deg);
    let camera = deg(cell.camera_clear_deg);
    for (pose, q) in [("home_deg", home), ("camera_clear_deg", camera)] {
        if let Some(k) = robot.outside_limits(&q) {
            let j = &robot.joints[k];
            return Err(PlanError::RestPose {
                pose,
                joint: j.name.clone(),
                value: q[k].to_degrees(),
                lower: j.lower.to_degrees(),
                upper: j.upper.to_degrees(),
            });
        }
    }
    let lines = unroll(program);
    // Input errors first, before any motion is planned.
    for line in &lines {
        if let Line::Instruction {
            number,
            step,
            target,
            ..
        } = line
        {
            if let Some(t) = target {
                if t.x_mm.is_none() || t.y_mm.is_none() {
                    return Err(PlanError::Taught {
                        step: *number,
                        target: t.name.clone(),
                    });
                }
            }
            if let Some(tool) = &step.tool {
                if !cell.tools.contains_key(tool) {
                    return Err(PlanError::UnknownTool { tool: tool.clone() });
                }
            }
            let needs_target = matches!(step.action, Action::Pick | Action::Place | Action::Screw);
            let needs_tool = matches!(step.action, Action::TakeTool | Action::ReturnTool);
            if (needs_target && target.is_none()) || (needs_tool && step.tool.is_none()) {
                return Err(PlanError::Incomplete {
                    step: *number,
                    action: step.action.as_str(),
                    what: if needs_tool {
                        "no tool"
                    } else {
                        "no target: its block has no locate or locate_place step with one"
                    },
                });
            }
        }
    }

    let mut state = State {
        q: home,
        length: 0.0,
        tool: None,
        t: 0.0,
        offset: 0.0,
        waypoints: Vec::new(),
        trajectory: vec![Sample {
            t: 0.0,
            q: home,
            qd: [0.0; 6],
        }],
        problems: Vec::new(),
        shares: [0.0; 5],
        per_block: Vec::new(),
    };
    state.push_waypoint(
        &arm,
        0,
        0,
        &Segment {
            kind: Kind::Joint,
            what: "home".into(),
            share: Share::Motion,
            q: home,
            tool_length: 0.0,
            duration: 0.0,
            samples: vec![],
            config: config_of(&arm.solver, robot, &home),
            branches: vec![],
        },
    );
    let t = &cell.times;
    let mut block = (0i64, 0i64);
    for line in &lines {
        let Line::Instruction {
            number,
            step,
            target,
            ..
        } = *line
        else {
            continue;
        };
        if (step.block, step.component) != block {
            block = (step.block, step.component);
            state.per_block.push(BlockTime {
                block: step.block,
                component: step.component,
                time_s: 0.0,
            });
        }
        let label = part_label(step, target);
        let world = |t: &Target| -> (f64, f64, f64) {
            (
                t.x_mm.unwrap_or(0.0),
                t.y_mm.unwrap_or(0.0),
                t.angle_deg.unwrap_or(0.0).to_radians(),
            )
        };
        let current_yaw = || {
            let tcp = arm.base.then(&arm.tcp(&state.q, state.length));
            yaw_of(&tcp.r)
        };
        let wait = |kind: Kind, seconds: f64, what: &str, share: Share| Item::Act {
            kind,
            seconds,
            what: what.into(),
            share,
            tool_length: None,
        };
        let (items, share): (Vec<Item>, Share) = match step.action {
            Action::TakeTool | Action::ReturnTool => {
                // Checked above: the step names a tool, and the cell lists it.
                let name = step.tool.clone().unwrap_or_default();
                let Some(tool) = cell.tools.get(&name) else {
                    continue;
                };
                let [x, y, z, yaw] = tool.rack;
                let take = step.action == Action::TakeTool;
                let act = Item::Act {
                    kind: Kind::Tool,
                    seconds: t.tool_lock_s,
                    what: format!("{} {name}", if take { "lock" } else { "unlock" }),
                    share: Share::ToolChange,
                    tool_length: Some(if take { tool.length_mm } else { 0.0 }),
                };
                let items = down_and_up(
                    &arm,
                    [x, y],
                    z,
                    yaw.to_radians(),
                    tool.length_mm,
                    &name,
                    act,
                );
                (items, Share::ToolChange)
            }
            Action::TakeScrewdriver | Action::ReturnScrewdriver => {
                // The holder's point is where the gripper's TCP grasps the screwdriver.
                // Every cell lists the screwdriver: a cell.toml can change tools, not
                // remove them.
                let Some(sd) = cell.tools.get("screwdriver") else {
                    continue;
                };
                let [x, y, z, yaw] = sd.rack;
                let take = step.action == Action::TakeScrewdriver;
                let g = state.gripper(cell).map_or(0.0, |(_, l)| l);
                let act = Item::Act {
                    kind: Kind::Gripper,
                    seconds: if take { t.close_s } else { t.open_s },
                    what: format!("{} the screwdriver", if take { "grasp" } else { "release" }),
                    share: Share::ToolChange,
                    tool_length: Some(if take { sd.length_mm } else { g }),
                };
                let items = down_and_up(
                    &arm,
                    [x, y],
                    z,
                    yaw.to_radians(),
                    g,
                    "the screwdriver holder",
                    act,
                );
                (items, Share::ToolChange)
            }
            Action::Locate => {
                let mut items = Vec::new();
                if dist(&state.q, &camera) > 1e-9 {
                    items.push(Item::JointTo {
                        q: camera,
                        what: "clear of the camera".into(),
                    });
                }
                items.push(wait(
                    Kind::Vision,
                    t.vision_s,
                    &format!("vision {label}"),
                    Share::Vision,
                ));
                (items, Share::Motion)
            }
            Action::Pick | Action::Place | Action::Screw => {
                // Checked above: every pick, place and screw has its target.
                let Some(target) = target else {
                    continue;
                };
                let (x, y, angle) = world(target);
                let z = cell.table_z_mm + cell.grasp_z_mm;
                let (yaw, act) = match step.action {
                    Action::Pick => {
                        let sym = state
                            .tool
                            .as_ref()
                            .and_then(|n| cell.tools.get(n))
                            .map_or(360.0, |t| t.symmetry_deg)
                            .to_radians();
                        let yaw = nearest_turn(angle, sym, current_yaw());
                        state.offset = angle - yaw;
                        (
                            yaw,
                            Item::Act {
                                kind: Kind::Gripper,
                                seconds: t.close_s,
                                what: format!("close on {label}"),
                                share: Share::Gripper,
                                tool_length: None,
                            },
                        )
                    }
                    Action::Place => {
                        // The part turns from its angle in the bin to the jig's angle, the
                        // shorter way round.
                        let yaw = nearest_turn(
                            angle - state.offset,
                            std::f64::consts::TAU,
                            current_yaw(),
                        );
                        (
                            yaw,
                            Item::Act {
                                kind: Kind::Gripper,
                                seconds: t.open_s,
                                what: format!("open at {label}"),
                                share: Share::Gripper,
                                tool_length: None,
                            },
                        )
                    }
                    _ => (
                        current_yaw(),
                        wait(
                            Kind::Wait,
                            t.screw_s,
                            &format!("screw {label}"),
                            Share::Other,
                        ),
                    ),
                };
                let items = down_and_up(&arm, [x, y], z, yaw, state.length, &label, act);
                (items, Share::Motion)
            }
            Action::Operator | Action::Confirm => (
                vec![wait(Kind::Wait, t.operator_s, &step.text, Share::Other)],
                Share::Other,
            ),
            Action::Reorient => (
                vec![wait(Kind::Wait, t.reorient_s, &step.text, Share::Other)],
                Share::Other,
            ),
            Action::Done => (
                vec![Item::JointTo {
                    q: home,
                    what: "home".into(),
                }],
                Share::Motion,
            ),
            Action::Block | Action::LocatePlace | Action::Repeat => (vec![], Share::Motion),
        };
        match arm.visit(&state.q, state.length, &items) {
            Ok(segs) => {
                for seg in segs {
                    let share = if share == Share::ToolChange {
                        Share::ToolChange
                    } else {
                        seg.share
                    };
                    state.append(&arm, number, step.block, seg, share);
                }
                match step.action {
                    Action::TakeTool => state.tool = step.tool.clone(),
                    Action::ReturnTool => state.tool = None,
                    _ => {}
                }
            }
            Err(why) => {
                let what = match step.action {
                    Action::Pick => "pick",
                    Action::Place => "place",
                    Action::Screw => "screw",
                    Action::TakeTool | Action::TakeScrewdriver => "take",
                    Action::ReturnTool | Action::ReturnScrewdriver => "return",
                    _ => "move",
                };
                state.problems.push(Problem {
                    step: number,
                    part: label.clone(),
                    why: format!("{label} {what}: {why}"),
                });
            }
        }
    }
    let [motion_s, tool_change_s, gripper_s, vision_s, other_s] = state.shares;
    let doc = RobotDoc {
        schema: SCHEMA.into(),
        robot: robot.name.clone(),
        ik: arm.solver.name().into(),
        product: program.product.clone(),
        sequence: program.sequence.clone(),
        joint_names: robot.joints.iter().map(|j| j.name.clone()).collect(),
        cell: cell.clone(),
        waypoints: state.waypoints,
        cycle_time_s: state.t,
        breakdown: Breakdown {
            motion_s,
            tool_change_s,
            gripper_s,
            vision_s,
            other_s,
            per_block: state.per_block,
        },
        reachable: state.problems.is_empty(),
        problems: state.problems,
    };
    Ok(Planned {
        doc,
        trajectory: state.trajectory,
    })
}

/// The arm as the program runs.
struct State {
    q: [f64; 6],
    /// The TCP's distance from the flange: 0 without a tool.
    length: f64,
    /// The gripper on the tool changer.
    tool: Option<String>,
    t: f64,
    /// The part's angle less the gripper's yaw at the last pick (rad).
    offset: f64,
    waypoints: Vec<Waypoint>,
    trajectory: Vec<Sample>,
    problems: Vec<Problem>,
    /// Motion, tool change, gripper, vision, other (s).
    shares: [f64; 5],
    per_block: Vec<BlockTime>,
}

impl State {
    fn gripper<'c>(&self, cell: &'c Cell) -> Option<(&'c str, f64)> {
        let name = self.tool.as_deref()?;
        cell.tools
            .get_key_value(name)
            .map(|(n, t)| (n.as_str(), t.length_mm))
    }

    fn push_waypoint(&mut self, arm: &Arm, step: usize, block: i64, seg: &Segment) {
        let tcp = arm.tcp(&seg.q, seg.tool_length);
        let [rx, ry, rz] = to_rpy(&tcp.r).map(f64::to_degrees);
        let f = arm.robot.flange(&seg.q).p;
        self.waypoints.push(Waypoint {
            step,
            block,
            kind: seg.kind,
            what: seg.what.clone(),
            tcp: Tcp {
                x_mm: tcp.p.x,
                y_mm: tcp.p.y,
                z_mm: tcp.p.z,
                rx_deg: rx,
                ry_deg: ry,
                rz_deg: rz,
            },
            flange: Point {
                x_mm: f.x,
                y_mm: f.y,
                z_mm: f.z,
            },
            joints_rad: seg.q,
            config: config_name(seg.config),
            branches: seg.branches.clone(),
            t_s: self.t,
        });
    }

    fn append(&mut self, arm: &Arm, step: usize, block: i64, seg: Segment, share: Share) {
        let t0 = self.t;
        self.trajectory.extend(
            seg.samples
                .iter()
                .skip(1)
                .map(|s| Sample { t: t0 + s.t, ..*s }),
        );
        self.t += seg.duration;
        self.q = seg.q;
        self.length = seg.tool_length;
        let k = match share {
            Share::Motion => 0,
            Share::ToolChange => 1,
            Share::Gripper => 2,
            Share::Vision => 3,
            Share::Other => 4,
        };
        self.shares[k] += seg.duration;
        if let Some(b) = self.per_block.last_mut() {
            b.time_s += seg.duration;
        }
        self.push_waypoint(arm, step, block, &seg);
    }
}
