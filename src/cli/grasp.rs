//! `asmplan grasp finger.toml|gripper.toml`: simulate one finger or the three-finger
//! hand closing on an object, or sweep a grid of configurations.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{anyhow, Context, Result};
use clap::Args;

use super::args::Format;
use super::io::{check_outputs, read_input, Outputs};
use super::raster::picture;
use crate::gripper::config::{parse, Input, Setup};
use crate::gripper::document::{FingerDoc, HandDoc};
use crate::gripper::draw::{finger_poses_svg, heatmap_svg, joints_svg};
use crate::gripper::draw3d::hand_poses_svg;
use crate::gripper::hand3d::{SpatialGrasp, LINKS};
use crate::gripper::hand_config::Gripper;
use crate::gripper::sim::{simulate, Event, Trajectory};
use crate::gripper::sweep::{sweep, Axis, SweepDoc};

#[derive(Debug, Args)]
pub struct GraspArgs {
    /// finger.toml (one finger) or gripper.toml (a [hand] of three), or - for stdin.
    pub input: PathBuf,
    /// Output format: grasp.json, or a short summary.
    #[arg(long, value_enum, default_value_t = Format::Json)]
    pub format: Format,
    /// Draw the joint angles and tendon force over time (Fig. 14), .svg or .png.
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
    /// Write every sample as CSV (SI units, radians).
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Draw the fingers and object at pre-shape, middle and distal closure (Fig. 15, 16).
    #[arg(long, value_name = "FILE")]
    pub poses: Option<PathBuf>,
    /// Sweep a key over a grid, KEY=FROM:TO:STEPS (repeatable), e.g.
    /// object.radius=0.01:0.03:21 or object.center[0]=0.06:0.09:16; the output is then
    /// the sweep table (asmplan/grasp-sweep/v1).
    #[arg(long, value_name = "KEY=FROM:TO:STEPS", value_parser = Axis::parse,
          conflicts_with_all = ["plot", "csv", "poses"])]
    pub sweep: Vec<Axis>,
    /// With one or two --sweep keys: draw which points grasp, .svg or .png.
    #[arg(long, value_name = "FILE", requires = "sweep")]
    pub heatmap: Option<PathBuf>,
    /// Write here instead of standard output.
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
}

/// Runs `asmplan grasp`.
///
/// # Errors
/// Invalid input or options; unwritable outputs.
pub fn run(args: &GraspArgs) -> Result<()> {
    check_outputs(&[
        ("-o", args.output.as_deref()),
        ("--plot", args.plot.as_deref()),
        ("--csv", args.csv.as_deref()),
        ("--poses", args.poses.as_deref()),
        ("--heatmap", args.heatmap.as_deref()),
    ])?;
    let input = read_input(&args.input)?;
    let parsed = parse(&input.text).map_err(|e| anyhow!(e.render(&input.name, &input.text)))?;
    // Every file is built before any is written, so a failure leaves none half-done.
    let (main, files) = if args.sweep.is_empty() {
        let out = simulate_input(args, &parsed)?;
        let main = match args.format {
            Format::Json => out.json,
            Format::Text => out.text.into_bytes(),
        };
        (main, out.files)
    } else {
        let table: toml::Table = input.text.parse().context("re-reading the input")?;
        let doc = sweep(&table, &args.sweep).map_err(|e| anyhow!("{}: {e}", input.name))?;
        let mut files = Vec::new();
        if let Some(path) = &args.heatmap {
            let svg =
                heatmap_svg(&doc).map_err(|e| anyhow!("--heatmap {}: {e}", path.display()))?;
            files.push((path.clone(), picture("--heatmap", path, &svg)?));
        }
        let main = match args.format {
            Format::Json => json(&doc)?,
            Format::Text => sweep_text(&doc).into_bytes(),
        };
        (main, files)
    };
    let mut outputs = Outputs::new();
    for (path, bytes) in files {
        outputs.file(&path, bytes);
    }
    outputs.main(args.output.as_deref(), main);
    outputs.commit()
}

fn json<T: serde::Serialize>(doc: &T) -> Result<Vec<u8>> {
    let mut v = serde_json::to_vec_pretty(doc).context("serialising grasp.json")?;
    v.push(b'\n');
    Ok(v)
}

/// A simulation's outputs, built in memory: grasp.json, the summary, the pictures.
struct Simulated {
    json: Vec<u8>,
    text: String,
    files: Vec<(PathBuf, Vec<u8>)>,
}

fn simulate_input(args: &GraspArgs, parsed: &Input) -> Result<Simulated> {
    let mut files = Vec::new();
    let (json, text) = match parsed {
        Input::Finger(s) => {
            let tr = simulate(s);
            pictures(args, &[("", s, &tr)], &mut files, || {
                finger_poses_svg(s, &tr)
            })?;
            (json(&FingerDoc::new(s, &tr))?, finger_text(s, &tr))
        }
        Input::Hand(g) => {
            let out = g
                .hand
                .grasp()
                .map_err(|e| anyhow!("{}: judging the grasp: {e}", args.input.display()))?;
            let fingers: Vec<(&str, &Setup, &Trajectory)> = g
                .hand
                .fingers
                .iter()
                .zip(&out.trajectories)
                .map(|(f, tr)| (f.name, &f.setup, tr))
                .collect();
            pictures(args, &fingers, &mut files, || hand_poses_svg(g, &out))?;
            (json(&HandDoc::new(g, &out))?, hand_text(g, &out))
        }
    };
    Ok(Simulated { json, text, files })
}

fn pictures(
    args: &GraspArgs,
    fingers: &[(&str, &Setup, &Trajectory)],
    files: &mut Vec<(PathBuf, Vec<u8>)>,
    poses: impl FnOnce() -> String,
) -> Result<()> {
    if let Some(path) = &args.plot {
        files.push((path.clone(), picture("--plot", path, &joints_svg(fingers))?));
    }
    if let Some(path) = &args.poses {
        files.push((path.clone(), picture("--poses", path, &poses())?));
    }
    if let Some(path) = &args.csv {
        files.push((path.clone(), csv(fingers).into_bytes()));
    }
    Ok(())
}

fn csv(fingers: &[(&str, &Setup, &Trajectory)]) -> String {
    let hand = fingers.len() > 1;
    let mut out = String::new();
    if hand {
        out.push_str("finger,");
    }
    out.push_str("t_s,q2_rad,q3_rad,qd2_rad_s,qd3_rad_s,fa_n,phase,f_middle_n,f_distal_n,tau_c2_nm,tau_c3_nm\n");
    for (name, _, tr) in fingers {
        for s in &tr.samples {
            if hand {
                let _ = write!(out, "{name},");
            }
            let _ = writeln!(
                out,
                "{},{},{},{},{},{},{},{},{},{},{}",
                s.t,
                s.q[0],
                s.q[1],
                s.qd[0],
                s.qd[1],
                s.fa,
                s.phase.number(),
                s.contact[0],
                s.contact[1],
                s.tau_c[0],
                s.tau_c[1]
            );
        }
    }
    out
}

fn describe(s: &Setup, tr: &Trajectory, indent: &str, hand: bool) -> String {
    let mut out = String::new();
    let end = &tr.final_state;
    let first_contact = tr.events.iter().find_map(|e| match e {
        Event::Contact { t, link, on: true } => Some(format!("{} at {t:.3} s", link.as_str())),
        _ => None,
    });
    let _ = writeln!(
        out,
        "{indent}{:.3} s at dt {} ({} RK4 steps), {}",
        end.t,
        s.sim.dt,
        (end.t / s.sim.dt).round(),
        match tr.stop {
            crate::gripper::sim::Stop::Duration => "ran to the end",
            crate::gripper::sim::Stop::Diverged => "DIVERGED: shorten sim.dt",
            crate::gripper::sim::Stop::Rest => "came to rest",
        }
    );
    let _ = writeln!(
        out,
        "{indent}first contact  {}",
        first_contact.unwrap_or_else(|| "none".into())
    );
    match &tr.switch_state {
        Some(x) => {
            let _ = writeln!(
                out,
                "{indent}phase 2 from   {:.3} s, middle at {:.2}°",
                x.t,
                x.q[0].to_degrees()
            );
        }
        None => {
            let _ = writeln!(out, "{indent}phase 2 from   never");
        }
    }
    let _ = writeln!(
        out,
        "{indent}final          q2 {:.2}°, q3 {:.2}° (targets {:.1}°, {:.1}°), f_a {:.3} N",
        end.q[0].to_degrees(),
        end.q[1].to_degrees(),
        s.control.targets[0].to_degrees(),
        s.control.targets[1].to_degrees(),
        end.fa
    );
    let _ = writeln!(
        out,
        "{indent}contact        middle {:.3} N, distal {:.3} N; tau_c = ({:.5}, {:.5}) N m",
        end.contact[0], end.contact[1], end.tau_c[0], end.tau_c[1]
    );
    if hand {
        // A hand's fingers are judged together, by the verdict above them.
        let _ = writeln!(
            out,
            "{indent}at rest        {}",
            if tr.settled {
                "yes"
            } else {
                "no (still moving at the end)"
            }
        );
    } else {
        let _ = writeln!(
            out,
            "{indent}holds          {}{}",
            if tr.holds() { "yes" } else { "no" },
            if tr.settled {
                ""
            } else {
                " (still moving at the end)"
            }
        );
    }
    out
}

fn finger_text(s: &Setup, tr: &Trajectory) -> String {
    format!("finger\n{}", describe(s, tr, "  ", false))
}

fn hand_text(g: &Gripper, out: &SpatialGrasp) -> String {
    let v = &out.verdict;
    let mut text = format!(
        "hand, {} grasp: {}\n  force closure  {}, epsilon {:.4} N\n  weight         {} ({:.3} N)\n",
        g.grasp.as_str(),
        if v.holds { "holds" } else { "does not hold" },
        if v.force_closure { "yes" } else { "no" },
        v.epsilon,
        if v.weight_held { "held" } else { "not held" },
        g.hand.body.mass * g.hand.gravity.iter().map(|x| x * x).sum::<f64>().sqrt(),
    );
    if let Some(d) = v.disturbance {
        let _ = writeln!(
            text,
            "  resists        -x {:.2}, +x {:.2}, -y {:.2}, +y {:.2}, -z {:.2}, +z {:.2} N more",
            d[0], d[1], d[2], d[3], d[4], d[5]
        );
    }
    let _ = writeln!(
        text,
        "  link overlap   {:.3} mm at most (links of different fingers, and the palm)",
        out.max_link_penetration * 1e3
    );
    let pressing: Vec<f64> = out
        .palm
        .iter()
        .map(|c| c.force)
        .filter(|&f| f > 0.0)
        .collect();
    let _ = writeln!(
        text,
        "  palm           {}",
        if pressing.is_empty() {
            "not touched".to_string()
        } else {
            format!(
                "{:.3} N at {} point{}, {:.2} mm into it (the contact's spring)",
                pressing.iter().sum::<f64>(),
                pressing.len(),
                if pressing.len() == 1 { "" } else { "s" },
                -out.palm.iter().map(|c| c.point[2]).fold(0.0, f64::min) * 1e3
            )
        }
    );
    if g.hand.free {
        // Where the fixture let go, against where the object ends.
        let released = out
            .path
            .iter()
            .find(|(t, _)| g.hand.object_moves_at(*t))
            .map(|(_, s)| s.position);
        if let Some(at) = released {
            let moved = (0..3)
                .map(|k| (out.object.position[k] - at[k]).powi(2))
                .sum::<f64>()
                .sqrt();
            let _ = writeln!(
                text,
                "  object         let go at {:.3} s, ends {:.2} mm from there",
                g.hand.release,
                moved * 1e3
            );
        }
    }
    if out.diverged {
        text.push_str("  DIVERGED: shorten sim.dt\n");
    }
    for ((f, end), tr) in g
        .hand
        .fingers
        .iter()
        .zip(&out.fingers)
        .zip(&out.trajectories)
    {
        let _ = writeln!(text, "{} (spread {:.1}°)", f.name, f.spread.to_degrees());
        text.push_str(&describe(&f.setup, tr, "  ", true));
        let touching: Vec<String> = LINKS
            .iter()
            .zip(&end.contacts)
            .filter_map(|(name, c)| c.map(|c| format!("{name} {:.3} N", c.force)))
            .collect();
        let _ = writeln!(
            text,
            "  touching       {}",
            if touching.is_empty() {
                "nothing".to_string()
            } else {
                touching.join(", ")
            }
        );
    }
    text
}

fn sweep_text(doc: &SweepDoc) -> String {
    let mut out = String::new();
    for a in &doc.axes {
        let _ = write!(out, "{:>16} ", a.key);
    }
    out.push_str("holds  result\n");
    for p in &doc.points {
        for v in &p.values {
            let _ = write!(out, "{v:>16.6} ");
        }
        let detail = match (&p.invalid, p.q, p.contact, p.epsilon) {
            (Some(why), ..) => format!("invalid: {why}"),
            (None, Some(q), Some(c), _) => format!(
                "q2 {:.2}° q3 {:.2}°, F {:.3} / {:.3} N",
                q[0].to_degrees(),
                q[1].to_degrees(),
                c[0],
                c[1]
            ),
            (None, _, _, Some(e)) => format!(
                "epsilon {e:.4} N, force closure {}, weight {}",
                if p.force_closure == Some(true) {
                    "yes"
                } else {
                    "no"
                },
                if p.weight_held == Some(true) {
                    "held"
                } else {
                    "not held"
                }
            ),
            _ => String::new(),
        };
        let _ = writeln!(out, "{:<6} {detail}", if p.holds { "yes" } else { "no" });
    }
    let _ = writeln!(
        out,
        "{} of {} points hold, {} invalid",
        doc.holding,
        doc.points.len(),
        doc.invalid
    );
    out
}

/// Files by name and their bytes.
pub type Files = Vec<(PathBuf, Vec<u8>)>;

/// Used by `demo`: simulates a finger.toml or gripper.toml text, returning the summary
/// and the files `STEM.json` (grasp.json), `STEM-joints.svg` and `STEM-poses.svg`.
///
/// # Errors
/// The text is invalid.
pub fn demo(name: &str, text: &str, stem: &str) -> Result<(String, Files)> {
    let parsed = parse(text).map_err(|e| anyhow!(e.render(name, text)))?;
    let out = |ext: &str| PathBuf::from(format!("{stem}{ext}"));
    let args = GraspArgs {
        input: PathBuf::from(name),
        format: Format::Json,
        plot: Some(out("-joints.svg")),
        csv: None,
        poses: Some(out("-poses.svg")),
        sweep: vec![],
        heatmap: None,
        output: None,
    };
    let mut outputs = simulate_input(&args, &parsed)?;
    outputs.files.push((out(".json"), outputs.json));
    Ok((outputs.text, outputs.files))
}
