//! cell.toml: where the robot stands and what it holds, the heights it moves at, the
//! tool rack, its rest poses, and the times of the steps that are not motions. Every
//! key has a default, chosen for the paper's cell: the calibration maps pixels straight
//! to robot coordinates, so the robot base is the world origin; the table top is the
//! base plane; the gripper points down.
//!
//! Decisions where the paper is silent:
//! - The screwdriver stands in a holder and the hand grasps it (the paper's gripper is
//!   a dexterous hand); while held, the TCP is its tip, `length_mm` below the flange.
//! - Acceleration limits are not in the URDF; the defaults below are conservative
//!   values for an arm of the MH5's class, to be replaced by the controller's.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use toml::Spanned;

use crate::spanned::{Floats, SpanError};

/// One tool: its TCP's distance from the flange along the approach axis, its symmetry
/// about that axis, and where it rests (the TCP's world position and yaw when docked).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Tool {
    pub length_mm: f64,
    /// A grasp turned by this angle is the same grasp (a thumb against two fingers
    /// grasps a part alike from either side: 180°). 360 for none.
    pub symmetry_deg: f64,
    /// x, y, z (mm) and yaw (deg) of the TCP in the rack slot or holder.
    pub rack: [f64; 4],
}

/// The times of the steps that are not motions (s).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Times {
    pub close_s: f64,
    pub open_s: f64,
    pub vision_s: f64,
    /// Locking or unlocking the tool changer.
    pub tool_lock_s: f64,
    pub screw_s: f64,
    /// An operator step (assembling, fixing or confirming by hand).
    pub operator_s: f64,
    /// Turning the assembly for a new insertion direction.
    pub reorient_s: f64,
}

/// The cell, as used: every key resolved (cell.toml's values, or the defaults).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Cell {
    /// The robot base in the world frame of `calibrate`: x, y, z (mm), yaw (deg).
    pub base: [f64; 4],
    /// The table top's world height (mm).
    pub table_z_mm: f64,
    /// The TCP's height above the table where a part is grasped or released.
    pub grasp_z_mm: f64,
    /// Joint moves start and end this high above the table.
    pub safe_z_mm: f64,
    /// The last stretch down to a grasp or release, taken at `approach_speed_mm_s`.
    pub approach_mm: f64,
    /// The first stretch up after it, at the same speed.
    pub retreat_mm: f64,
    /// TCP speed of linear moves, and of the approach and retreat (mm/s).
    pub linear_speed_mm_s: f64,
    pub approach_speed_mm_s: f64,
    /// The fraction of each joint's speed limit that motions may use.
    pub speed_scale: f64,
    /// Joint acceleration limits (rad/s²), s to t.
    pub accel_rad_s2: [f64; 6],
    /// The rest pose the program starts and ends at, and the pose that leaves the
    /// camera's view of the bin free (joint angles, deg).
    pub home_deg: [f64; 6],
    pub camera_clear_deg: [f64; 6],
    /// The closest a linear move may pass to the wrist's singularity (|B| → 0, deg)
    /// and to the shoulder's (wrist centre on the S axis, mm).
    pub wrist_margin_deg: f64,
    pub shoulder_margin_mm: f64,
    /// How far the TCP may stray from a linear move's line between the joint
    /// positions the path is checked at (mm).
    pub path_tolerance_mm: f64,
    /// Tools by the names the plan gives them: `gripper 1` …, `screwdriver`.
    pub tools: BTreeMap<String, Tool>,
    pub times: Times,
}

impl Default for Cell {
    fn default() -> Cell {
        // The rack stands on the table at the bin's right (−y), the jig at its left.
        let gripper = |x: f64, length: f64| Tool {
            length_mm: length,
            symmetry_deg: 180.0,
            rack: [x, -300.0, 0.0, 0.0],
        };
        let mut tools = BTreeMap::new();
        tools.insert("gripper 1".to_string(), gripper(330.0, 160.0));
        tools.insert("gripper 2".to_string(), gripper(400.0, 160.0));
        tools.insert("gripper 3".to_string(), gripper(470.0, 140.0));
        tools.insert("gripper 4".to_string(), gripper(540.0, 160.0));
        tools.insert(
            "screwdriver".to_string(),
            Tool {
                length_mm: 230.0,
                symmetry_deg: 360.0,
                rack: [610.0, -300.0, 0.0, 0.0],
            },
        );
        Cell {
            base: [0.0; 4],
            table_z_mm: 0.0,
            grasp_z_mm: 10.0,
            safe_z_mm: 120.0,
            approach_mm: 30.0,
            retreat_mm: 30.0,
            linear_speed_mm_s: 500.0,
            approach_speed_mm_s: 50.0,
            speed_scale: 1.0,
            accel_rad_s2: [8.0, 8.0, 8.0, 12.0, 12.0, 20.0],
            home_deg: [0.0, 0.0, 0.0, 0.0, -90.0, 0.0],
            camera_clear_deg: [90.0, 0.0, 0.0, 0.0, -90.0, 0.0],
            wrist_margin_deg: 5.0,
            shoulder_margin_mm: 30.0,
            path_tolerance_mm: 0.1,
            tools,
            times: Times {
                close_s: 0.4,
                open_s: 0.3,
                vision_s: 0.5,
                tool_lock_s: 1.0,
                screw_s: 2.0,
                operator_s: 10.0,
                reorient_s: 5.0,
            },
        }
    }
}

#[derive(Debug, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct RawTool {
    #[schemars(with = "Option<f64>")]
    length_mm: Option<Spanned<f64>>,
    #[schemars(with = "Option<f64>")]
    symmetry_deg: Option<Spanned<f64>>,
    #[schemars(with = "Option<[f64; 4]>")]
    rack: Option<Spanned<Floats<4>>>,
}

#[derive(Debug, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct RawTimes {
    #[schemars(with = "Option<f64>")]
    close_s: Option<Spanned<f64>>,
    #[schemars(with = "Option<f64>")]
    open_s: Option<Spanned<f64>>,
    #[schemars(with = "Option<f64>")]
    vision_s: Option<Spanned<f64>>,
    #[schemars(with = "Option<f64>")]
    tool_lock_s: Option<Spanned<f64>>,
    #[schemars(with = "Option<f64>")]
    screw_s: Option<Spanned<f64>>,
    #[schemars(with = "Option<f64>")]
    operator_s: Option<Spanned<f64>>,
    #[schemars(with = "Option<f64>")]
    reorient_s: Option<Spanned<f64>>,
}

/// cell.toml as written: every key optional.
#[derive(Debug, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawCell {
    #[schemars(with = "Option<[f64; 4]>")]
    base: Option<Spanned<Floats<4>>>,
    #[schemars(with = "Option<f64>")]
    table_z_mm: Option<Spanned<f64>>,
    #[schemars(with = "Option<f64>")]
    grasp_z_mm: Option<Spanned<f64>>,
    #[schemars(with = "Option<f64>")]
    safe_z_mm: Option<Spanned<f64>>,
    #[schemars(with = "Option<f64>")]
    approach_mm: Option<Spanned<f64>>,
    #[schemars(with = "Option<f64>")]
    retreat_mm: Option<Spanned<f64>>,
    #[schemars(with = "Option<f64>")]
    linear_speed_mm_s: Option<Spanned<f64>>,
    #[schemars(with = "Option<f64>")]
    approach_speed_mm_s: Option<Spanned<f64>>,
    #[schemars(with = "Option<f64>")]
    speed_scale: Option<Spanned<f64>>,
    #[schemars(with = "Option<[f64; 6]>")]
    accel_rad_s2: Option<Spanned<Floats<6>>>,
    #[schemars(with = "Option<[f64; 6]>")]
    home_deg: Option<Spanned<Floats<6>>>,
    #[schemars(with = "Option<[f64; 6]>")]
    camera_clear_deg: Option<Spanned<Floats<6>>>,
    #[schemars(with = "Option<f64>")]
    wrist_margin_deg: Option<Spanned<f64>>,
    #[schemars(with = "Option<f64>")]
    shoulder_margin_mm: Option<Spanned<f64>>,
    #[schemars(with = "Option<f64>")]
    path_tolerance_mm: Option<Spanned<f64>>,
    #[schemars(with = "Option<BTreeMap<String, RawTool>>")]
    tool: Option<BTreeMap<String, Spanned<RawTool>>>,
    #[schemars(with = "Option<RawTimes>")]
    times: Option<Spanned<RawTimes>>,
}

/// The largest length, speed or time a cell may give: far beyond any cell, and small
/// enough that no computation with it overflows or runs long.
const LIMIT: f64 = 100_000.0;

/// A number's allowed range, for the message: [lo, hi], or (lo, hi] when `open`.
#[derive(Clone, Copy)]
struct Range {
    lo: f64,
    hi: f64,
    open: bool,
}

/// A length or position (mm).
const ANY: Range = Range {
    lo: -LIMIT,
    hi: LIMIT,
    open: false,
};
/// A length, time or margin that cannot be negative.
const NON_NEGATIVE: Range = Range {
    lo: 0.0,
    hi: LIMIT,
    open: false,
};
/// A speed or height that must be positive.
const POSITIVE: Range = Range {
    lo: 0.0,
    hi: LIMIT,
    open: true,
};

fn within(lo: f64, hi: f64) -> Range {
    Range {
        lo,
        hi,
        open: false,
    }
}

fn checked(v: &Spanned<f64>, key: &str, range: Range) -> Result<f64, SpanError> {
    let x = *v.get_ref();
    let above = if range.open {
        x > range.lo
    } else {
        x >= range.lo
    };
    if x.is_finite() && above && x <= range.hi {
        return Ok(x);
    }
    let bracket = if range.open { "(" } else { "[" };
    Err(SpanError::at(
        Some(v.span()),
        format!(
            "{key} = {x}: must be a number in {bracket}{}, {}]",
            range.lo, range.hi
        ),
    ))
}

fn set(slot: &mut f64, v: &Option<Spanned<f64>>, key: &str, range: Range) -> Result<(), SpanError> {
    if let Some(v) = v {
        *slot = checked(v, key, range)?;
    }
    Ok(())
}

fn set_array<const N: usize>(
    slot: &mut [f64; N],
    v: &Option<Spanned<Floats<N>>>,
    key: &str,
    range: Range,
) -> Result<(), SpanError> {
    if let Some(v) = v {
        let a = v.get_ref().0;
        if a.iter()
            .any(|&x| !x.is_finite() || x < range.lo || x > range.hi)
        {
            return Err(SpanError::at(
                Some(v.span()),
                format!(
                    "{key}: every number must be in [{}, {}]",
                    range.lo, range.hi
                ),
            ));
        }
        *slot = a;
    }
    Ok(())
}

/// The tool names a cell may list: what the task plan's tool steps name.
fn is_tool_name(name: &str) -> bool {
    name == "screwdriver"
        || name
            .strip_prefix("gripper ")
            .is_some_and(|n| n.parse::<u32>().is_ok_and(|n| n > 0))
}

/// Parses and checks cell.toml; keys left out keep their defaults, and a tool it
/// lists replaces the default's keys it names.
///
/// # Errors
/// Malformed TOML, an unknown key, or a value out of its range, naming the key.
pub fn parse_cell(text: &str) -> Result<Cell, SpanError> {
    let raw: RawCell = toml::from_str(text).map_err(|e| crate::spanned::toml_error(&e, text))?;
    let mut c = Cell::default();
    set_array(&mut c.base, &raw.base, "base", ANY)?;
    set(&mut c.table_z_mm, &raw.table_z_mm, "table_z_mm", ANY)?;
    set(
        &mut c.grasp_z_mm,
        &raw.grasp_z_mm,
        "grasp_z_mm",
        NON_NEGATIVE,
    )?;
    set(&mut c.safe_z_mm, &raw.safe_z_mm, "safe_z_mm", POSITIVE)?;
    set(
        &mut c.approach_mm,
        &raw.approach_mm,
        "approach_mm",
        NON_NEGATIVE,
    )?;
    set(
        &mut c.retreat_mm,
        &raw.retreat_mm,
        "retreat_mm",
        NON_NEGATIVE,
    )?;
    set(
        &mut c.linear_speed_mm_s,
        &raw.linear_speed_mm_s,
        "linear_speed_mm_s",
        POSITIVE,
    )?;
    set(
        &mut c.approach_speed_mm_s,
        &raw.approach_speed_mm_s,
        "approach_speed_mm_s",
        POSITIVE,
    )?;
    set(
        &mut c.speed_scale,
        &raw.speed_scale,
        "speed_scale",
        within(0.01, 1.0),
    )?;
    set_array(
        &mut c.accel_rad_s2,
        &raw.accel_rad_s2,
        "accel_rad_s2",
        within(0.01, 10_000.0),
    )?;
    set_array(
        &mut c.home_deg,
        &raw.home_deg,
        "home_deg",
        within(-720.0, 720.0),
    )?;
    set_array(
        &mut c.camera_clear_deg,
        &raw.camera_clear_deg,
        "camera_clear_deg",
        within(-720.0, 720.0),
    )?;
    set(
        &mut c.wrist_margin_deg,
        &raw.wrist_margin_deg,
        "wrist_margin_deg",
        within(0.0, 45.0),
    )?;
    set(
        &mut c.shoulder_margin_mm,
        &raw.shoulder_margin_mm,
        "shoulder_margin_mm",
        NON_NEGATIVE,
    )?;
    set(
        &mut c.path_tolerance_mm,
        &raw.path_tolerance_mm,
        "path_tolerance_mm",
        within(0.001, 10.0),
    )?;
    for (name, tool) in raw.tool.iter().flatten() {
        if !is_tool_name(name) {
            return Err(SpanError::at(
                Some(tool.span()),
                format!(
                    "[tool.\"{name}\"]: tools are named as the plan names them: \"gripper 1\", \
                     \"gripper 2\", … or \"screwdriver\""
                ),
            ));
        }
        let t = tool.get_ref();
        let entry = c.tools.entry(name.clone()).or_insert(Tool {
            length_mm: 150.0,
            symmetry_deg: 360.0,
            rack: [f64::NAN; 4],
        });
        let key = |k: &str| format!("tool.\"{name}\".{k}");
        set(
            &mut entry.length_mm,
            &t.length_mm,
            &key("length_mm"),
            NON_NEGATIVE,
        )?;
        set(
            &mut entry.symmetry_deg,
            &t.symmetry_deg,
            &key("symmetry_deg"),
            Range {
                lo: 0.0,
                hi: 360.0,
                open: true,
            },
        )?;
        set_array(&mut entry.rack, &t.rack, &key("rack"), ANY)?;
        if entry.rack.iter().any(|v| v.is_nan()) {
            return Err(SpanError::at(
                Some(tool.span()),
                format!("[tool.\"{name}\"] is not one of the default tools, so it needs rack = [x_mm, y_mm, z_mm, yaw_deg]"),
            ));
        }
    }
    if let Some(times) = &raw.times {
        let t = times.get_ref();
        let c = &mut c.times;
        for (slot, v, key) in [
            (&mut c.close_s, &t.close_s, "times.close_s"),
            (&mut c.open_s, &t.open_s, "times.open_s"),
            (&mut c.vision_s, &t.vision_s, "times.vision_s"),
            (&mut c.tool_lock_s, &t.tool_lock_s, "times.tool_lock_s"),
            (&mut c.screw_s, &t.screw_s, "times.screw_s"),
            (&mut c.operator_s, &t.operator_s, "times.operator_s"),
            (&mut c.reorient_s, &t.reorient_s, "times.reorient_s"),
        ] {
            set(slot, v, key, NON_NEGATIVE)?;
        }
    }
    if c.approach_mm + c.grasp_z_mm > c.safe_z_mm || c.retreat_mm + c.grasp_z_mm > c.safe_z_mm {
        let span = raw.safe_z_mm.as_ref().map(Spanned::span);
        return Err(SpanError::at(
            span,
            format!(
                "safe_z_mm = {}: joint moves must start above the approach and retreat \
                 (grasp_z_mm {} + approach_mm {} / retreat_mm {})",
                c.safe_z_mm, c.grasp_z_mm, c.approach_mm, c.retreat_mm
            ),
        ));
    }
    Ok(c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_empty_file_and_the_written_out_default_are_the_default_cell() {
        assert_eq!(parse_cell("").unwrap(), Cell::default());
        let written = include_str!("../../fixtures/cell.toml");
        assert_eq!(parse_cell(written).unwrap(), Cell::default());
    }

    #[test]
    fn keys_override_and_tools_merge() {
        let c = parse_cell(
            "table_z_mm = -20.0\n[tool.\"gripper 2\"]\nlength_mm = 200.0\n\
             [tool.\"gripper 4\"]\nrack = [100.0, 400.0, 0.0, 90.0]\n[times]\nvision_s = 1.5\n",
        )
        .unwrap();
        assert_eq!(c.table_z_mm, -20.0);
        assert_eq!(c.tools["gripper 2"].length_mm, 200.0);
        assert_eq!(
            c.tools["gripper 2"].rack,
            Cell::default().tools["gripper 2"].rack
        );
        assert_eq!(c.tools["gripper 4"].rack, [100.0, 400.0, 0.0, 90.0]);
        assert_eq!(c.times.vision_s, 1.5);
        assert_eq!(c.times.close_s, Cell::default().times.close_s);
    }

    #[test]
    fn bad_values_name_the_key_and_the_line() {
        let text = "speed_scale = 1.5\n";
        let e = parse_cell(text).unwrap_err().render("cell.toml", text);
        assert_eq!(
            e,
            "cell.toml:1:15: speed_scale = 1.5: must be a number in [0.01, 1]"
        );
        let text = "\n[tool.\"gripper x\"]\nlength_mm = 1.0\n";
        let e = parse_cell(text).unwrap_err().render("cell.toml", text);
        assert!(e.starts_with("cell.toml:2:1: [tool.\"gripper x\"]"), "{e}");
        let text = "tabel_z_mm = 1.0\n";
        let e = parse_cell(text).unwrap_err().render("cell.toml", text);
        assert!(e.contains("unknown field `tabel_z_mm`"), "{e}");
        let text = "safe_z_mm = 20.0\n";
        let e = parse_cell(text).unwrap_err().render("cell.toml", text);
        assert!(e.starts_with("cell.toml:1:13: safe_z_mm = 20"), "{e}");
    }
}
