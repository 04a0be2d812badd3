//! robot.json (`asmplan/robot/v1`): the program on the arm, waypoint by waypoint, with
//! the joint angles chosen and the time, and the cycle time broken down.

use serde::{Deserialize, Serialize};

use super::cell::Cell;

pub const SCHEMA: &str = "asmplan/robot/v1";

crate::vocabulary! {
    /// What a waypoint ends: a joint move, a linear move, a gripper action, a vision
    /// step, a tool change's lock or unlock, or a wait (screwing, an operator step, a
    /// reorientation).
    pub enum Kind("kind") {
        Joint = "joint",
        Linear = "linear",
        Gripper = "gripper",
        Vision = "vision",
        Tool = "tool",
        Wait = "wait",
    }
}

/// The TCP pose in the robot base frame: position (mm) and roll, pitch, yaw (deg,
/// R = Rz·Ry·Rx, as Yaskawa's Rx, Ry, Rz).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Tcp {
    pub x_mm: f64,
    pub y_mm: f64,
    pub z_mm: f64,
    pub rx_deg: f64,
    pub ry_deg: f64,
    pub rz_deg: f64,
}

/// A point in the robot base frame (mm).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Point {
    pub x_mm: f64,
    pub y_mm: f64,
    pub z_mm: f64,
}

/// One waypoint: where a motion or an action ends.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Waypoint {
    /// The instruction's number in program.txt (0 for the start at home).
    pub step: usize,
    pub block: i64,
    pub kind: Kind,
    /// What it is, for people: `above shaft`, `grasp shaft`, `close`.
    pub what: String,
    pub tcp: Tcp,
    /// The flange origin (link_t).
    pub flange: Point,
    /// Joint angles s, l, u, r, b, t (rad).
    pub joints_rad: [f64; 6],
    /// The arm's configuration: `front`/`back`, `elbow+`/`elbow-` (the root of the
    /// elbow's law of cosines), `wrist+`/`wrist-` (the sign of the wrist's bend).
    pub config: String,
    /// The other solutions inside the limits for the same TCP pose (rad).
    pub branches: Vec<[f64; 6]>,
    /// Time from the start when the waypoint is reached (s).
    pub t_s: f64,
}

/// A block's share of the cycle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BlockTime {
    pub block: i64,
    pub component: i64,
    pub time_s: f64,
}

/// Where the cycle time goes: the five parts sum to the cycle time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Breakdown {
    /// Moves to, at and from parts, places, the camera-clear and home poses.
    pub motion_s: f64,
    /// Everything a tool change takes: the moves to and at the rack, and the lock.
    pub tool_change_s: f64,
    /// Closing and opening the gripper on parts.
    pub gripper_s: f64,
    pub vision_s: f64,
    /// Screwing, operator steps and reorientations.
    pub other_s: f64,
    pub per_block: Vec<BlockTime>,
}

/// A step the robot cannot do.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Problem {
    pub step: usize,
    pub part: String,
    pub why: String,
}

/// robot.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RobotDoc {
    pub schema: String,
    /// `mh5`, or the URDF's robot name.
    pub robot: String,
    /// How joint angles were found: `closed form`.
    pub ik: String,
    pub product: String,
    pub sequence: Vec<u32>,
    /// ROS-Industrial's joint names, in the order of `joints_rad`.
    pub joint_names: Vec<String>,
    /// The cell as used (cell.toml's values, or the defaults).
    pub cell: Cell,
    pub waypoints: Vec<Waypoint>,
    pub cycle_time_s: f64,
    pub breakdown: Breakdown,
    /// Whether every step is reachable; `problems` lists those that are not (their
    /// motions are left out).
    pub reachable: bool,
    pub problems: Vec<Problem>,
}
