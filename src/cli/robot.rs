//! `asmplan robot program.json [--cell cell.toml]`: the program on the arm (the MH5
//! built in), checked for reach, joint limits and singularities, and timed. A step the
//! arm cannot do gets exit 3; `--partial` writes the rest all the same.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context, Result};
use clap::{Args, ValueEnum};

use super::io::{check_outputs, parse_doc, read_input, Outputs};
use super::raster::picture;
use super::Exit;
use crate::bind::{ProgramDoc, SCHEMA as PROGRAM_SCHEMA};
use crate::robot::cell::{parse_cell, Cell};
use crate::robot::draw::{joints_svg, poses_svg};
use crate::robot::export::{inform, ros, text};
use crate::robot::model::Robot;
use crate::robot::motion::{plan, Planned};
use crate::robot::urdf::parse_urdf;

/// What `robot` writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RobotFormat {
    /// robot.json.
    Json,
    /// A table of the waypoints and the cycle time.
    Text,
    /// A trajectory_msgs/JointTrajectory as JSON, for ROS-Industrial's motoman_driver.
    Ros,
    /// An INFORM job (.JBI) for the controller.
    Inform,
}

#[derive(Debug, Args)]
pub struct RobotArgs {
    /// program.json from `asmplan bind --fixture` (`-` reads standard input).
    pub program: PathBuf,
    /// The arm: `mh5` (the Yaskawa Motoman MH5, built in), or a URDF file of a six-axis
    /// arm (FILE.urdf). An arm whose wrist is not spherical is solved numerically.
    #[arg(long, default_value = "mh5", value_name = "mh5|FILE.urdf")]
    pub robot: String,
    /// cell.toml: the robot base, table, tools and their rack, heights, speeds and step
    /// times. Without it, the defaults of the paper's cell (docs/formats.md).
    #[arg(long, value_name = "FILE")]
    pub cell: Option<PathBuf>,
    /// When a step is unreachable, still write the program without it (exit 3 all the same).
    #[arg(long)]
    pub partial: bool,
    /// Output format.
    #[arg(long, value_enum, default_value_t = RobotFormat::Json)]
    pub format: RobotFormat,
    /// Write here instead of standard output.
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Draw the joint angles and speeds over time, with their limits (.svg or .png).
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
    /// Draw the arm from above and from the side at each pick and place (.svg or .png).
    #[arg(long, value_name = "FILE")]
    pub poses: Option<PathBuf>,
}

/// The arm a `--robot` names: the built-in MH5, or a URDF file.
///
/// # Errors
/// A name that is neither, or a URDF that is not a six-axis revolute arm.
pub fn robot_named(name: &str) -> Result<Robot> {
    if name == "mh5" {
        return Ok(Robot::mh5());
    }
    if !name.to_ascii_lowercase().ends_with(".urdf") {
        return Err(anyhow!(
            "--robot {name:?}: give \"mh5\" (the Yaskawa Motoman MH5, built in) or a URDF file (FILE.urdf)"
        ));
    }
    let input = read_input(Path::new(name))?;
    parse_urdf(&input.text).map_err(|e| anyhow!("{}: {e}", input.name))
}

/// Reads a cell.toml.
///
/// # Errors
/// Unreadable, or not a valid cell.
pub fn read_cell(path: &std::path::Path) -> Result<Cell> {
    let input = read_input(path)?;
    parse_cell(&input.text).map_err(|e| anyhow!(e.render(&input.name, &input.text)))
}

/// Runs `asmplan robot`.
///
/// # Errors
/// Unreadable or unfit inputs; `Exit` with code 3 when a step is unreachable.
pub fn run(args: &RobotArgs) -> Result<()> {
    check_outputs(&[
        ("-o", args.output.as_deref()),
        ("--plot", args.plot.as_deref()),
        ("--poses", args.poses.as_deref()),
    ])?;
    let robot = robot_named(&args.robot)?;
    let cell = match &args.cell {
        Some(path) => read_cell(path)?,
        None => Cell::default(),
    };
    let input = read_input(&args.program)?;
    let program: ProgramDoc = parse_doc(
        &input,
        PROGRAM_SCHEMA,
        "robot",
        "the output of asmplan bind",
    )?;
    let planned = plan(&robot, &cell, &program).map_err(|e| anyhow!("{}: {e}", input.name))?;
    let problems = planned.doc.problems.clone();
    if problems.is_empty() || args.partial {
        let mut outputs = Outputs::new();
        for (path, bytes) in pictures(args, &robot, &planned)? {
            outputs.file(&path, bytes);
        }
        outputs.main(args.output.as_deref(), render(&planned, args.format)?);
        outputs.commit()?;
    }
    if problems.is_empty() {
        return Ok(());
    }
    let first = &problems[0];
    Err(Exit {
        code: 3,
        message: format!(
            "{}: step {}: {}{}{}",
            input.name,
            first.step,
            first.why,
            if problems.len() > 1 {
                format!(" (and {} more unreachable steps)", problems.len() - 1)
            } else {
                String::new()
            },
            if args.partial {
                "; the program without them was written"
            } else {
                "; nothing was written (--partial writes the reachable steps)"
            }
        ),
    }
    .into())
}

/// The pictures asked for.
///
/// # Errors
/// A picture's name is neither .svg nor .png, or it cannot be rendered.
pub fn pictures(
    args: &RobotArgs,
    robot: &Robot,
    planned: &Planned,
) -> Result<Vec<(PathBuf, Vec<u8>)>> {
    let mut files = Vec::new();
    if let Some(path) = &args.plot {
        files.push((
            path.clone(),
            picture("--plot", path, &joints_svg(robot, planned))?,
        ));
    }
    if let Some(path) = &args.poses {
        files.push((
            path.clone(),
            picture("--poses", path, &poses_svg(robot, planned))?,
        ));
    }
    Ok(files)
}

/// The main output in the format asked for.
///
/// # Errors
/// Serialisation cannot fail for these types; the error is passed on all the same.
pub fn render(planned: &Planned, format: RobotFormat) -> Result<Vec<u8>> {
    Ok(match format {
        RobotFormat::Json => {
            let mut v =
                serde_json::to_vec_pretty(&planned.doc).context("serialising robot.json")?;
            v.push(b'\n');
            v
        }
        RobotFormat::Text => text(&planned.doc).into_bytes(),
        RobotFormat::Ros => ros(&planned.doc, &planned.trajectory).into_bytes(),
        RobotFormat::Inform => inform(&planned.doc).into_bytes(),
    })
}
