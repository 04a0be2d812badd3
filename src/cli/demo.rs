//! `asmplan demo`: the whole chain on the built-in examples compiled into the binary
//! (the paper's 14- and 8-component products, a generated bin of the 8 parts, the
//! four-point calibration, the jig, the finger and the gripper, the MH5 in its default
//! cell), every file written
//! into one folder, with report.html over all of them.

use crate::report::names;
use crate::vision::scene::TruthDoc;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context, Result};
use clap::Args;
use image::{DynamicImage, RgbaImage};

use super::image_io::encode_png;
use super::io::{check_output, Outputs};
use super::sequence::{plot, text_summary};
use crate::bind::{bind, text as bind_text, FixtureDoc};
use crate::product::{parse_product_toml, Product};
use crate::robot::cell::Cell;
use crate::robot::draw::{joints_svg, poses_svg};
use crate::robot::export::inform;
use crate::robot::model::Robot;
use crate::robot::motion::plan as plan_on_arm;
use crate::sequence::document::SequenceDoc;
use crate::sequence::solve::{solve, Algorithm, NoDeadline, Silent, SolveConfig};
use crate::taskplan::PlanDoc;
use crate::vision::calibrate::{fit, parse_points};
use crate::vision::inspect::{inspect, DEFAULT_THRESHOLD as INSPECT_THRESHOLD};
use crate::vision::locate::{locate, NamedTemplate, DEFAULT_THRESHOLD};
use crate::vision::scene::{generate, reshoot, SceneSpec};
use crate::vision::search::Config;
use crate::vision::value::value_plane;

/// The paper's 14-component product (Table 1, Fig. 3), as shipped in fixtures/.
pub const PAPER14: &str = include_str!("../../fixtures/paper14.toml");
/// The eight-component product of Fig. 7, for the task plan.
pub const PAPER8: &str = include_str!("../../fixtures/paper8.toml");
/// One finger closing on a cylinder (Table 3, the paper's gains), and the hand's
/// cylindrical (Fig. 15) and cuboidal (Fig. 16) grasps.
pub const FINGER: &str = include_str!("../../fixtures/finger.toml");
pub const GRIPPER: &str = include_str!("../../fixtures/gripper.toml");
pub const GRIPPER_BOX: &str = include_str!("../../fixtures/gripper-box.toml");
/// The four calibration marks of the camera over the bin.
pub const POINTS: &str = include_str!("../../fixtures/points.toml");
/// Where paper8's parts go on the assembly jig.
pub const FIXTURE8: &str = include_str!("../../fixtures/paper8-fixture.json");

#[derive(Debug, Args)]
pub struct DemoArgs {
    /// The folder to write into (created if missing; `--out` is an older name).
    #[arg(
        short,
        long,
        alias = "out",
        value_name = "DIR",
        default_value = "asmplan-demo"
    )]
    pub output: PathBuf,

    /// Seed of every run and of the generated images.
    #[arg(long, default_value_t = 7)]
    pub seed: u64,

    /// Do not write report.html.
    #[arg(long)]
    pub no_report: bool,
}

/// Gathers the demo's files for one folder, printing what it writes. They are written
/// into a fresh staging folder beside it (so that the report can read them), and moved
/// into place only when every stage has succeeded.
struct Out<'a> {
    /// The folder the user named.
    dir: &'a Path,
    /// The staging folder, removed when the demo ends.
    stage: &'a Path,
    /// Every file written, by its name inside the folder.
    names: std::cell::RefCell<Vec<PathBuf>>,
    quiet: bool,
}

impl Out<'_> {
    /// A line on stdout (a closed pipe is an error, which `main` treats as the end).
    fn say(&self, line: &str) -> Result<()> {
        if !self.quiet {
            let mut stdout = std::io::stdout().lock();
            writeln!(stdout, "{line}")?;
        }
        Ok(())
    }

    fn bytes(&self, name: &str, bytes: &[u8]) -> Result<PathBuf> {
        let staged = self.stage.join(name);
        if let Some(parent) = staged.parent() {
            std::fs::create_dir_all(parent)
                .with_context(|| format!("{}: cannot create the folder", parent.display()))?;
        }
        std::fs::write(&staged, bytes)
            .with_context(|| format!("{}: cannot write the file", self.dir.join(name).display()))?;
        self.names.borrow_mut().push(PathBuf::from(name));
        let path = self.dir.join(name);
        self.say(&format!("  wrote {}", path.display()))?;
        Ok(staged)
    }

    /// Moves every staged file into the user's folder, all or none.
    fn commit(&self) -> Result<()> {
        let mut outputs = Outputs::new();
        for name in self.names.borrow().iter() {
            let target = self.dir.join(name);
            if let Some(parent) = target.parent() {
                std::fs::create_dir_all(parent)
                    .with_context(|| format!("{}: cannot create the folder", parent.display()))?;
            }
            check_output("-o", &target)?;
            let bytes = std::fs::read(self.stage.join(name))
                .with_context(|| format!("{}: cannot read the staged file", name.display()))?;
            outputs.file(&target, bytes);
        }
        outputs.commit()
    }

    fn json<T: serde::Serialize>(&self, name: &str, doc: &T) -> Result<PathBuf> {
        let mut v =
            serde_json::to_vec_pretty(doc).with_context(|| format!("serialising {name}"))?;
        v.push(b'\n');
        self.bytes(name, &v)
    }

    fn png(&self, name: &str, img: &RgbaImage) -> Result<PathBuf> {
        self.bytes(name, &encode_png(img)?)
    }
}

fn parse(name: &str, text: &str) -> Result<Product> {
    parse_product_toml(text).map_err(|e| anyhow!(e.render(name, text)))
}

/// Runs the demo.
///
/// # Errors
/// The folder cannot be created or written.
pub fn run(args: &DemoArgs, quiet: bool) -> Result<()> {
    let dir = &args.output;
    match std::fs::symlink_metadata(dir) {
        Ok(m) if m.is_dir() => {}
        Ok(_) => anyhow::bail!("--out {}: exists and is not a folder", dir.display()),
        Err(_) => std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create the folder", dir.display()))?,
    }
    let stage = tempfile::Builder::new()
        .prefix(".asmplan-demo-")
        .tempdir_in(dir)
        .with_context(|| format!("{}: cannot write into the folder", dir.display()))?;
    let out = Out {
        dir,
        stage: stage.path(),
        names: std::cell::RefCell::new(Vec::new()),
        quiet,
    };
    sequence(&out, args.seed)?;
    let plan = taskplan(&out, args.seed)?;
    vision(&out, args.seed, &plan)?;
    grasp(&out)?;
    if !args.no_report {
        super::report::write(out.stage, dir)?;
        out.names.borrow_mut().push(PathBuf::from(names::REPORT));
    }
    out.commit()?;
    if !args.no_report {
        let path = dir.join(names::REPORT);
        out.say(&format!("report    open {} in a browser", path.display()))?;
    }
    Ok(())
}

/// The demo's sequence runs: `runs` seeded runs of `algorithm`, untimed.
fn solve_demo(
    product: Product,
    algorithm: Algorithm,
    runs: usize,
    seed: u64,
    compare: Option<Algorithm>,
) -> Result<SequenceDoc> {
    let config = SolveConfig {
        algorithm,
        runs,
        seed,
        compare,
        ..SolveConfig::default()
    };
    Ok(solve(product, &config, &NoDeadline, &Silent)?)
}

/// paper14: asmplan's SGA against the paper's SGA over 10 runs (Table 2, Fig. 4), and
/// the paper's plain GA on the same seeds.
fn sequence(out: &Out, seed: u64) -> Result<()> {
    out.say(&format!(
        "sequence  (paper14: 10 runs of sga vs the paper's sga and ga, seed {seed})"
    ))?;
    out.bytes("paper14.toml", PAPER14.as_bytes())?;
    let product = parse("paper14.toml", PAPER14)?;
    let doc = solve_demo(
        product.clone(),
        Algorithm::Sga,
        10,
        seed,
        Some(Algorithm::SgaPaper),
    )?;
    let ga = solve_demo(product, Algorithm::GaPaper, 10, seed, None)?;
    for line in text_summary(&doc).lines() {
        out.say(&format!("  {line}"))?;
    }
    // The plain GA's statistics line, under the two sexual GAs' (Table 2).
    if let Some(line) = text_summary(&ga).lines().last() {
        out.say(&format!("  {line}"))?;
    }
    out.json(names::SEQUENCE, &doc)?;
    for name in [names::CONVERGENCE_SVG, names::CONVERGENCE_PNG] {
        out.bytes(name, &plot(&[&doc, &ga], Path::new(name))?)?;
    }
    out.json(&names::sequence("ga-paper"), &ga)?;
    Ok(())
}

/// paper8: its best sequence and the task-level plan (Fig. 7, 8).
fn taskplan(out: &Out, seed: u64) -> Result<PlanDoc> {
    out.bytes("paper8.toml", PAPER8.as_bytes())?;
    let seq = solve_demo(parse("paper8.toml", PAPER8)?, Algorithm::Sga, 1, seed, None)?;
    out.json("seq8.json", &seq)?;
    let plan = crate::taskplan::plan(
        &seq.product,
        &seq.best.sequence,
        &[],
        crate::rules::Limits::default(),
    )
    .map_err(|e| anyhow!("{e}"))?;
    let blocks = plan
        .steps
        .iter()
        .filter(|s| s.action == crate::taskplan::Action::Block)
        .count();
    out.say(&format!(
        "taskplan  (paper8, sequence {:?})",
        seq.best.sequence
    ))?;
    out.say(&format!(
        "  {} steps in {blocks} blocks; the first block:",
        plan.steps.len()
    ))?;
    for line in plan.text.lines().take_while(|l| !l.starts_with("block 2")) {
        out.say(&format!("    {line}"))?;
    }
    out.json(names::PLAN, &plan)?;
    out.bytes(names::PLAN_TEXT, plan.text.as_bytes())?;
    Ok(plan)
}

/// A generated bin of paper8's parts (four screws), located with the four-point
/// calibration, the plan bound to it, and two assembly stages inspected.
fn vision(out: &Out, seed: u64, plan: &PlanDoc) -> Result<()> {
    let product = &plan.product;
    let names: Vec<String> = product.components.iter().map(|c| c.name.clone()).collect();
    let pieces: Vec<usize> = product
        .components
        .iter()
        .map(|c| c.count.max(1) as usize)
        .collect();
    let max_pieces = pieces.iter().copied().max().unwrap_or(1);
    let bin = generate(&SceneSpec {
        parts: names.len(),
        absent: 0,
        pieces,
        names,
        seed,
        ..SceneSpec::default()
    });
    out.say(&format!(
        "locate    (a generated {}×{} bin of paper8's {} parts, {} pieces)",
        bin.scene.width(),
        bin.scene.height(),
        bin.templates.len(),
        bin.truth.len()
    ))?;
    out.png(names::SCENE, &bin.scene)?;
    out.json(
        names::SCENE_TRUTH,
        &TruthDoc::new(bin.scene.width(), bin.scene.height(), bin.truth.clone()),
    )?;
    for (name, t) in &bin.templates {
        out.png(&format!("templates/{name}.png"), t)?;
    }
    out.bytes("points.toml", POINTS.as_bytes())?;
    let pairs = parse_points(POINTS).map_err(|e| anyhow!(e.render("points.toml", POINTS)))?;
    let calib = fit(&pairs).map_err(|e| anyhow!("points.toml: {e}"))?;
    out.json(names::CALIBRATION, &calib)?;
    let named: Vec<NamedTemplate> = bin
        .templates
        .iter()
        .map(|(name, t)| NamedTemplate::from_image(name, &DynamicImage::ImageRgba8(t.clone())))
        .collect();
    let cfg = Config {
        max_matches: max_pieces,
        ..Config::default()
    };
    let scene = value_plane(&DynamicImage::ImageRgba8(bin.scene.clone())).0;
    let parts = locate(&scene, &named, &cfg, DEFAULT_THRESHOLD, Some(&calib))
        .map_err(|e| anyhow!("scene.png: {e}"))?;
    let found: usize = parts.parts.iter().map(|p| p.matches.len()).sum();
    let missing: Vec<&str> = parts
        .parts
        .iter()
        .filter(|p| !p.found)
        .map(|p| p.name.as_str())
        .collect();
    out.say(&format!(
        "  {found} matches of {} pieces; missing: {}",
        bin.truth.len(),
        if missing.is_empty() {
            "none".to_string()
        } else {
            missing.join(", ")
        }
    ))?;
    out.json(names::PARTS, &parts)?;
    out.bytes(
        names::OVERLAY,
        &super::locate::draw(Path::new(names::OVERLAY), &bin.scene, &parts)?,
    )?;

    let fixture: FixtureDoc =
        serde_json::from_str(FIXTURE8).context("the built-in paper8-fixture.json")?;
    out.bytes(names::FIXTURE, FIXTURE8.as_bytes())?;
    let program = bind(plan, &parts, Some(&fixture)).map_err(|e| anyhow!("bind: {e}"))?;
    out.say(&format!(
        "bind      ({} steps{})",
        program.steps.len(),
        program
            .stopped
            .as_ref()
            .map_or(String::new(), |s| format!(", stopped: {}", s.message))
    ))?;
    out.json(names::PROGRAM, &program)?;
    out.bytes(names::PROGRAM_TEXT, bind_text(&program).as_bytes())?;

    // The program on the paper's robot, in the default cell.
    let robot = Robot::mh5();
    let planned =
        plan_on_arm(&robot, &Cell::default(), &program).map_err(|e| anyhow!("robot: {e}"))?;
    let r = &planned.doc;
    out.say(&format!(
        "robot     ({} waypoints on the {}, cycle time {:.1} s; {})",
        r.waypoints.len(),
        r.robot,
        r.cycle_time_s,
        if r.reachable {
            "every step reachable".to_string()
        } else {
            format!("{} unreachable: {}", r.problems.len(), r.problems[0].why)
        }
    ))?;
    out.json(names::ROBOT, r)?;
    out.bytes(names::ROBOT_JOB, inform(r).as_bytes())?;
    out.bytes(names::ROBOT_JOINTS, joints_svg(&robot, &planned).as_bytes())?;
    out.bytes(names::ROBOT_POSES, poses_svg(&robot, &planned).as_bytes())?;

    // The stage after block 4 (base, bearing block, shaft, gear), seen by the camera
    // again a little moved, and the same stage with the gear left out.
    let stage = |hidden: Vec<usize>| {
        generate(&SceneSpec {
            width: 640,
            height: 480,
            parts: 4,
            sizes: [60, 100],
            absent: 0,
            names: product
                .components
                .iter()
                .take(4)
                .map(|c| c.name.clone())
                .collect(),
            hidden,
            seed: seed + 1,
            ..SceneSpec::default()
        })
        .scene
    };
    let reference = stage(Vec::new());
    out.say("inspect   (the stage after block 4: as stored, seen again, and without the gear)")?;
    out.png(names::STAGE_REFERENCE, &reference)?;
    let value = |img: &RgbaImage| value_plane(&DynamicImage::ImageRgba8(img.clone())).0;
    let reference_v = value(&reference);
    for (name, img) in [
        ("ok", reshoot(&reference, 3, -2, seed)),
        ("missing", reshoot(&stage(vec![3]), 3, -2, seed)),
    ] {
        out.png(&names::stage(name), &img)?;
        let r = inspect(&value(&img), &reference_v, None, 8, 64, INSPECT_THRESHOLD)
            .map_err(|e| anyhow!("stage-{name}.png: {e}"))?;
        out.say(&format!(
            "  stage-{name}.png: {} (worst tile {:.0}, threshold {:.0})",
            r.message, r.score, r.threshold
        ))?;
        out.json(&names::inspection(name), &r)?;
    }
    Ok(())
}

/// The gripper: one finger, then the hand on a cylinder and on a cuboid.
fn grasp(out: &Out) -> Result<()> {
    for (file, text, stem, what) in [
        (
            "finger.toml",
            FINGER,
            "grasp-finger",
            "one finger on a cylinder",
        ),
        (
            "gripper.toml",
            GRIPPER,
            "grasp-cylinder",
            "the hand on a cylinder (Fig. 15)",
        ),
        (
            "gripper-box.toml",
            GRIPPER_BOX,
            "grasp-cuboid",
            "the hand on a cuboid (Fig. 16)",
        ),
    ] {
        out.say(&format!("grasp     ({what})"))?;
        out.bytes(file, text.as_bytes())?;
        let (summary, files) = super::grasp::demo(file, text, stem)?;
        for line in summary
            .lines()
            .take(if stem == "grasp-finger" { 7 } else { 2 })
        {
            out.say(&format!("  {line}"))?;
        }
        for (name, bytes) in files {
            out.bytes(&name.to_string_lossy(), &bytes)?;
        }
    }
    Ok(())
}
