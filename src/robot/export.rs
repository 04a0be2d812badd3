//! robot.json for the robot side and for people: a table (`--format text`), a
//! `trajectory_msgs/JointTrajectory` as JSON (`--format ros`, what ROS-Industrial's
//! `motoman_driver` streams to the controller), and an INFORM job (`--format inform`,
//! a .JBI file for the teach pendant).

use std::fmt::Write as _;

use serde::Serialize;

use super::document::{Kind, RobotDoc};
use super::motion::Sample;

/// `v` rounded to `digits` decimals, without a minus sign on zero: so that a value of
/// −1e-17 prints as 0.0, not −0.0.
fn tidy(v: f64, digits: i32) -> f64 {
    let m = 10f64.powi(digits);
    let r = (v * m).round() / m;
    if r == 0.0 {
        0.0
    } else {
        r
    }
}

/// The table: one line per waypoint, then the cycle time and where it goes.
pub fn text(doc: &RobotDoc) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "; {} on the {} ({}), sequence {}",
        doc.product,
        doc.robot,
        doc.ik,
        doc.sequence
            .iter()
            .map(u32::to_string)
            .collect::<Vec<_>>()
            .join(" ")
    );
    let _ = writeln!(
        out,
        "{:>4} {:>8}  {:<7} {:<34} {:>8} {:>8} {:>7} {:>7}  {:>7} {:>7} {:>7} {:>7} {:>7} {:>7}  config",
        "step", "t (s)", "kind", "what", "x (mm)", "y (mm)", "z (mm)", "rz (°)", "S", "L", "U", "R", "B", "T"
    );
    for w in &doc.waypoints {
        let q = w.joints_rad.map(|v| tidy(v.to_degrees(), 1));
        let what: String = w.what.chars().take(34).collect();
        let _ = writeln!(
            out,
            "{:>4} {:>8.2}  {:<7} {:<34} {:>8.1} {:>8.1} {:>7.1} {:>7.1}  {:>7.1} {:>7.1} {:>7.1} {:>7.1} {:>7.1} {:>7.1}  {}",
            w.step,
            w.t_s,
            w.kind.as_str(),
            what,
            tidy(w.tcp.x_mm, 1),
            tidy(w.tcp.y_mm, 1),
            tidy(w.tcp.z_mm, 1),
            tidy(w.tcp.rz_deg, 1),
            q[0],
            q[1],
            q[2],
            q[3],
            q[4],
            q[5],
            w.config
        );
    }
    let b = &doc.breakdown;
    let _ = writeln!(
        out,
        "cycle time {:.2} s: motion {:.2} s, tool changes {:.2} s, gripper {:.2} s, vision {:.2} s, other {:.2} s",
        doc.cycle_time_s, b.motion_s, b.tool_change_s, b.gripper_s, b.vision_s, b.other_s
    );
    for p in &b.per_block {
        let _ = writeln!(
            out,
            "  block {} (component {}): {:.2} s",
            p.block, p.component, p.time_s
        );
    }
    if doc.problems.is_empty() {
        let _ = writeln!(out, "every step is reachable");
    }
    for p in &doc.problems {
        let _ = writeln!(out, "UNREACHABLE step {}: {}", p.step, p.why);
    }
    out
}

#[derive(Serialize)]
struct Duration {
    secs: i64,
    nsecs: i64,
}

#[derive(Serialize)]
struct Point {
    positions: [f64; 6],
    velocities: [f64; 6],
    accelerations: Vec<f64>,
    effort: Vec<f64>,
    time_from_start: Duration,
}

#[derive(Serialize)]
struct Header {
    seq: u32,
    stamp: Duration,
    frame_id: String,
}

#[derive(Serialize)]
struct JointTrajectory {
    header: Header,
    joint_names: Vec<String>,
    points: Vec<Point>,
}

/// The trajectory as a `trajectory_msgs/JointTrajectory` in JSON (rosbridge's and
/// `rostopic pub`'s form): positions in rad, velocities in rad/s, strictly increasing
/// `time_from_start`. It carries no `schema` field: it is the ROS message, field for
/// field.
pub fn ros(doc: &RobotDoc, trajectory: &[Sample]) -> String {
    let mut points: Vec<Point> = Vec::with_capacity(trajectory.len());
    let mut last = f64::NEG_INFINITY;
    for s in trajectory {
        if s.t <= last + 1e-9 {
            continue;
        }
        last = s.t;
        let ns = (s.t * 1e9).round() as i64;
        points.push(Point {
            positions: s.q,
            velocities: s.qd,
            accelerations: vec![],
            effort: vec![],
            time_from_start: Duration {
                secs: ns / 1_000_000_000,
                nsecs: ns % 1_000_000_000,
            },
        });
    }
    let msg = JointTrajectory {
        header: Header {
            seq: 0,
            stamp: Duration { secs: 0, nsecs: 0 },
            frame_id: "base_link".into(),
        },
        joint_names: doc.joint_names.clone(),
        points,
    };
    let mut s = serde_json::to_string_pretty(&msg).unwrap_or_default();
    s.push('\n');
    s
}

/// The digital outputs the INFORM job switches, and the job's name.
pub const GRIPPER_OUTPUT: u32 = 1;
pub const TOOL_CHANGER_OUTPUT: u32 = 2;
pub const JOB_NAME: &str = "ASMPLAN";

/// An INFORM job: the waypoints as Cartesian positions in the robot frame (`C00000=x,
/// y, z, rx, ry, rz` under `///POSTYPE ROBOT`, each with its `///RCONF`). The positions
/// are the flange's, under tool 0, with the tool frame's orientation (z along the
/// approach): one job then serves every gripper, whatever the controller's tool files
/// say, since the TCP lengths are already in the positions. Joint moves are
/// `MOVJ`, linear moves `MOVL` at the cell's speeds, the gripper and the tool
/// changer as `DOUT`, waits as `TIMER`. The date is fixed so that the same input gives
/// the same bytes.
///
/// RCONF's flags are written as: flip = the wrist bent the + way, lower arm = the −
/// elbow root, back = behind the S axis, and R, T, S at or beyond ±180°.
pub fn inform(doc: &RobotDoc) -> String {
    let mut pos = String::new();
    let mut inst = String::new();
    let mut n = 0usize;
    let speed = doc.cell.linear_speed_mm_s;
    let approach = doc.cell.approach_speed_mm_s;
    let vj = (doc.cell.speed_scale * 100.0).clamp(0.01, 100.0);
    for (i, w) in doc.waypoints.iter().enumerate() {
        let dt = i
            .checked_sub(1)
            .map_or(0.0, |p| w.t_s - doc.waypoints[p].t_s);
        let what: String = w
            .what
            .chars()
            .filter(|c| c.is_ascii() && *c != '\'')
            .take(60)
            .collect();
        let _ = writeln!(inst, "'{} {what}", w.step);
        match w.kind {
            Kind::Joint | Kind::Linear => {
                let q = w.joints_rad.map(f64::to_degrees);
                let flag = |b: bool| u8::from(b);
                let front = w.config.starts_with("front");
                let _ = writeln!(
                    pos,
                    "///RCONF {},{},{},{},{},{},0,0",
                    flag(w.config.contains("wrist+")),
                    flag(w.config.contains("elbow-")),
                    flag(!front),
                    flag(q[3].abs() >= 180.0),
                    flag(q[5].abs() >= 180.0),
                    flag(q[0].abs() >= 180.0)
                );
                let (t, f) = (&w.tcp, &w.flange);
                let _ = writeln!(
                    pos,
                    "C{n:05}={:.3},{:.3},{:.3},{:.4},{:.4},{:.4}",
                    tidy(f.x_mm, 3),
                    tidy(f.y_mm, 3),
                    tidy(f.z_mm, 3),
                    tidy(t.rx_deg, 4),
                    tidy(t.ry_deg, 4),
                    tidy(t.rz_deg, 4)
                );
                if w.kind == Kind::Joint {
                    let _ = writeln!(inst, "MOVJ C{n:05} VJ={vj:.2}");
                } else {
                    let v = if w.what.starts_with("approach") || w.what.starts_with("retreat") {
                        approach
                    } else {
                        speed
                    };
                    let _ = writeln!(inst, "MOVL C{n:05} V={v:.1}");
                }
                n += 1;
            }
            Kind::Gripper | Kind::Tool => {
                let out = if w.kind == Kind::Gripper {
                    GRIPPER_OUTPUT
                } else {
                    TOOL_CHANGER_OUTPUT
                };
                let on = w.what.starts_with("close")
                    || w.what.starts_with("grasp")
                    || w.what.starts_with("lock");
                let _ = writeln!(inst, "DOUT OT#({out}) {}", if on { "ON" } else { "OFF" });
                let _ = writeln!(inst, "TIMER T={dt:.2}");
            }
            Kind::Vision | Kind::Wait => {
                let _ = writeln!(inst, "TIMER T={dt:.2}");
            }
        }
    }
    let mut out = String::new();
    let _ = writeln!(out, "/JOB");
    let _ = writeln!(out, "//NAME {JOB_NAME}");
    let _ = writeln!(out, "//POS");
    let _ = writeln!(out, "///NPOS {n},0,0,0,0,0");
    let _ = writeln!(out, "///TOOL 0");
    let _ = writeln!(out, "///POSTYPE ROBOT");
    let _ = writeln!(out, "///RECTAN");
    out.push_str(&pos);
    let _ = writeln!(out, "//INST");
    let _ = writeln!(out, "///DATE 2000/01/01 00:00");
    let _ = writeln!(out, "///ATTR SC,RW");
    let _ = writeln!(out, "///GROUP1 RB1");
    let _ = writeln!(out, "NOP");
    out.push_str(&inst);
    let _ = writeln!(out, "END");
    out.replace('\n', "\r\n")
}
