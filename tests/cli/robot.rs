//! `asmplan robot`: the demo's program on the MH5, checked against numbers that do not
//! come from asmplan's kinematics — the MH5's published joint table (typed here from
//! ROS-Industrial's description), Pinocchio's forward kinematics of it, and the
//! trapezoid's lower bound on the cycle time — and the messages for steps the arm
//! cannot do.

use serde_json::Value;

use crate::harness::{asmplan, python_has, Dir};

/// One joint: origin xyz (m), axis, lower, upper (rad), speed (rad/s).
type JointRow = ([f64; 3], [f64; 3], f64, f64, f64);

/// The MH5 as ROS-Industrial's `motoman_mh5_support` gives it (T's ±6.2831 as written).
#[allow(clippy::approx_constant)]
const MH5: [JointRow; 6] = [
    ([0.0, 0.0, 0.199], [0.0, 0.0, 1.0], -2.9671, 2.9671, 2.96),
    ([0.088, 0.0, 0.131], [0.0, 1.0, 0.0], -1.1345, 2.6180, 2.96),
    ([0.0, 0.0, 0.310], [0.0, -1.0, 0.0], -1.0122, 3.2218, 2.96),
    (
        [0.0715, 0.0, 0.0399],
        [-1.0, 0.0, 0.0],
        -3.3161,
        3.3161,
        3.48,
    ),
    ([0.2335, 0.0, 0.0], [0.0, -1.0, 0.0], -2.1817, 2.1817, 3.48),
    ([0.0865, 0.0, 0.0], [-1.0, 0.0, 0.0], -6.2831, 6.2831, 6.97),
];

/// The table as a URDF, for Pinocchio and `--robot FILE.urdf`; `wrist_offset` (m)
/// moves T's origin sideways, so that the wrist is no longer spherical.
fn mh5_urdf(wrist_offset: f64) -> String {
    let links = [
        "base_link",
        "link_s",
        "link_l",
        "link_u",
        "link_r",
        "link_b",
        "link_t",
    ];
    let mut s = String::from("<?xml version=\"1.0\"?>\n<robot name=\"mh5\">\n");
    for l in links {
        s.push_str(&format!("  <link name=\"{l}\"/>\n"));
    }
    for (k, (xyz, axis, lo, hi, v)) in MH5.iter().enumerate() {
        let name = ["s", "l", "u", "r", "b", "t"][k];
        let mut xyz = *xyz;
        if k == 5 {
            xyz[1] += wrist_offset;
        }
        s.push_str(&format!(
            "  <joint name=\"joint_{name}\" type=\"revolute\"><parent link=\"{}\"/><child link=\"{}\"/>\
             <origin xyz=\"{} {} {}\" rpy=\"0 0 0\"/><axis xyz=\"{} {} {}\"/>\
             <limit lower=\"{lo}\" upper=\"{hi}\" effort=\"100\" velocity=\"{v}\"/></joint>\n",
            links[k], links[k + 1], xyz[0], xyz[1], xyz[2], axis[0], axis[1], axis[2]
        ));
    }
    s.push_str("</robot>\n");
    s
}

/// The demo's folder (program.json, robot.json and the rest).
fn demo(dir: &Dir) -> std::path::PathBuf {
    let run = asmplan(&["-q", "demo", "-o", "d"], dir.tmp.path());
    assert_eq!(run.code, 0, "{}", run.stderr);
    dir.path("d")
}

fn read(path: &std::path::Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Every step of the demo's program is reachable in the default cell; the joint angles
/// respect the published limits; the cycle time is at least the sum, over motions, of
/// the slowest joint's |Δq| / speed, plus the step times; and its parts add up.
#[test]
fn the_demo_program_runs_on_the_mh5_within_its_limits_and_no_faster_than_its_joints() {
    let dir = Dir::new();
    let d = demo(&dir);
    let run = asmplan(
        &["robot", "d/program.json", "-o", "robot.json"],
        dir.tmp.path(),
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    let doc = read(&dir.path("robot.json"));
    assert_eq!(doc, read(&d.join("robot.json")), "robot and demo disagree");
    assert_eq!(doc["schema"], "asmplan/robot/v1");
    assert_eq!(doc["reachable"], true, "{}", doc["problems"]);
    let w = doc["waypoints"].as_array().unwrap();
    assert!(w.len() > 100);
    let mut bound = 0.0;
    let mut acts = 0.0;
    let mut last_t = 0.0;
    let mut prev: Option<[f64; 6]> = None;
    for p in w {
        let q: Vec<f64> = p["joints_rad"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        for (k, (_, _, lo, hi, _)) in MH5.iter().enumerate() {
            assert!(
                q[k] >= lo - 1e-9 && q[k] <= hi + 1e-9,
                "joint {k} at {} in {p}",
                q[k]
            );
        }
        let t = p["t_s"].as_f64().unwrap();
        assert!(t >= last_t - 1e-12, "time goes back at {p}");
        let kind = p["kind"].as_str().unwrap();
        if let Some(prev) = prev {
            let slowest = (0..6)
                .map(|k| (q[k] - prev[k]).abs() / MH5[k].4)
                .fold(0.0, f64::max);
            if kind == "joint" || kind == "linear" {
                assert!(
                    t - last_t >= slowest - 1e-9,
                    "{p}: {} s < {slowest} s",
                    t - last_t
                );
                bound += slowest;
            } else {
                assert!(slowest < 1e-12, "an action moved the arm: {p}");
                acts += t - last_t;
            }
        }
        prev = Some(std::array::from_fn(|k| q[k]));
        last_t = t;
    }
    let cycle = doc["cycle_time_s"].as_f64().unwrap();
    assert!((cycle - last_t).abs() < 1e-9);
    assert!(cycle >= bound + acts - 1e-9, "{cycle} < {bound} + {acts}");
    let b = &doc["breakdown"];
    let parts: f64 = [
        "motion_s",
        "tool_change_s",
        "gripper_s",
        "vision_s",
        "other_s",
    ]
    .iter()
    .map(|k| b[k].as_f64().unwrap())
    .sum();
    assert!((parts - cycle).abs() < 1e-6, "{parts} vs {cycle}");
    let blocks: f64 = b["per_block"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["time_s"].as_f64().unwrap())
        .sum();
    assert!((blocks - cycle).abs() < 1e-6, "{blocks} vs {cycle}");
}

/// Pinocchio, given the published joint table as a URDF, puts every waypoint's joint
/// angles at robot.json's flange to 1e-6 mm, and robot.json's TCP on the flange's
/// approach axis with the tool frame's orientation.
#[test]
fn pinocchio_agrees_with_every_waypoint() {
    if !python_has("pinocchio", "the Pinocchio forward-kinematics check", "pin") {
        return;
    }
    let dir = Dir::new();
    let d = demo(&dir);
    let urdf = dir.write("mh5.urdf", &mh5_urdf(0.0));
    pinocchio_check(&urdf, &d.join("robot.json"));
    // The same with the wrist 10 mm off its axis, solved numerically.
    let urdf = dir.write("offset.urdf", &mh5_urdf(0.01));
    let run = asmplan(
        &[
            "robot",
            "d/program.json",
            "--robot",
            "offset.urdf",
            "-o",
            "offset.json",
        ],
        dir.tmp.path(),
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    pinocchio_check(&urdf, &dir.path("offset.json"));
}

fn pinocchio_check(urdf: &std::path::Path, robot_json: &std::path::Path) {
    let script = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/reference/pinocchio_fk.py"
    );
    let out = std::process::Command::new("python3")
        .args([script, urdf.to_str().unwrap(), robot_json.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(r["waypoints"].as_u64().unwrap() > 100);
    assert!(r["flange_mm"].as_f64().unwrap() < 1e-6, "{r}");
    assert!(r["tcp_angle_rad"].as_f64().unwrap() < 1e-9, "{r}");
    assert!(r["tcp_off_axis_mm"].as_f64().unwrap() < 1e-6, "{r}");
}

/// The MH5 given as its URDF plans exactly as the built-in one; with its wrist 10 mm
/// off its axis it is solved numerically, says so, and still grasps every part where
/// program.json says it lies, gripper down.
#[test]
fn a_urdf_arm_plans_like_the_built_in_one_or_numerically() {
    let dir = Dir::new();
    let d = demo(&dir);
    dir.write("mh5.urdf", &mh5_urdf(0.0));
    dir.write("offset.urdf", &mh5_urdf(0.01));
    let cwd = dir.tmp.path();
    let run = asmplan(
        &[
            "robot",
            "d/program.json",
            "--robot",
            "mh5.urdf",
            "-o",
            "u.json",
        ],
        cwd,
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert_eq!(
        std::fs::read(dir.path("u.json")).unwrap(),
        std::fs::read(d.join("robot.json")).unwrap()
    );
    let run = asmplan(
        &[
            "robot",
            "d/program.json",
            "--robot",
            "offset.urdf",
            "-o",
            "o.json",
        ],
        cwd,
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    let doc = read(&dir.path("o.json"));
    assert!(
        doc["ik"].as_str().unwrap().starts_with("numerical"),
        "{}",
        doc["ik"]
    );
    assert_eq!(doc["reachable"], true);
    let program = read(&d.join("program.json"));
    let mut targets = std::collections::BTreeMap::new();
    for s in program["steps"].as_array().unwrap() {
        for t in s["targets"].as_array().into_iter().flatten() {
            targets.insert(t["name"].as_str().unwrap().to_string(), t.clone());
        }
    }
    let mut checked = 0;
    for w in doc["waypoints"].as_array().unwrap() {
        let what = w["what"].as_str().unwrap();
        let Some(part) = what.strip_prefix("close on ") else {
            continue;
        };
        let name = part.rsplit_once('(').unwrap().0;
        let t = &targets[name];
        assert!(
            (w["tcp"]["x_mm"].as_f64().unwrap() - t["x_mm"].as_f64().unwrap()).abs() < 1e-6,
            "{w}"
        );
        assert!(
            (w["tcp"]["y_mm"].as_f64().unwrap() - t["y_mm"].as_f64().unwrap()).abs() < 1e-6,
            "{w}"
        );
        assert!(
            (w["tcp"]["z_mm"].as_f64().unwrap() - 10.0).abs() < 1e-6,
            "{w}"
        );
        assert!(
            (w["tcp"]["rx_deg"].as_f64().unwrap().abs() - 180.0).abs() < 1e-6,
            "{w}"
        );
        checked += 1;
    }
    assert_eq!(checked, 11, "every piece of paper8 is grasped once");
    dir.write(
        "bad.urdf",
        "<robot name=\"r\"><joint name=\"j\" type=\"prismatic\"/></robot>",
    );
    let run = asmplan(&["robot", "d/program.json", "--robot", "bad.urdf"], cwd);
    assert_eq!(run.code, 1);
    assert!(run.stderr.contains("bad.urdf: 1:"), "{}", run.stderr);
}

/// A program of one part: take gripper 1, see it at (x, y), pick it, place it at the
/// jig point, return the gripper.
fn program(part: (f64, f64), place: (f64, f64)) -> String {
    let target = |name: &str, source: &str, (x, y): (f64, f64)| {
        format!(
            r#"{{"name": "{name}", "source": "{source}", "x_mm": {x}, "y_mm": {y}, "angle_deg": 30.0}}"#
        )
    };
    let step = |action: &str, tool: Option<&str>, targets: Option<String>| {
        format!(
            r#"{{"block": 1, "component": 1, "action": "{action}", "text": "{action}"{}{}}}"#,
            tool.map_or(String::new(), |t| format!(r#", "tool": "{t}""#)),
            targets.map_or(String::new(), |t| format!(r#", "targets": [{t}]"#))
        )
    };
    let steps = [
        step("block", None, None),
        step("take_tool", Some("gripper 1"), None),
        step("locate", None, Some(target("plate", "vision", part))),
        step("pick", None, None),
        step(
            "locate_place",
            None,
            Some(target("jig:plate", "fixture", place)),
        ),
        step("place", None, None),
        step("return_tool", Some("gripper 1"), None),
        step("done", None, None),
    ];
    format!(
        r#"{{"schema": "asmplan/program/v1", "product": "one plate", "sequence": [1], "complete": true, "steps": [{}]}}"#,
        steps.join(", ")
    )
}

#[test]
fn a_place_800_mm_out_is_unreachable_and_says_how_far() {
    let dir = Dir::new();
    dir.write("far.json", &program((450.0, 0.0), (800.0, 0.0)));
    let run = asmplan(&["robot", "far.json", "-o", "robot.json"], dir.tmp.path());
    assert_eq!(run.code, 3, "{}", run.stderr);
    assert!(
        regex::Regex::new(r"step 5: plate\(1\) place: .*the wrist centre would be \d+ mm from the shoulder; the arm reaches 618 mm")
            .unwrap()
            .is_match(&run.stderr),
        "{}",
        run.stderr
    );
    assert!(run.stderr.contains("nothing was written"), "{}", run.stderr);
    assert!(!dir.path("robot.json").exists());
    // --partial writes the rest, marked unreachable.
    let run = asmplan(
        &["robot", "far.json", "--partial", "-o", "robot.json"],
        dir.tmp.path(),
    );
    assert_eq!(run.code, 3, "{}", run.stderr);
    let doc = read(&dir.path("robot.json"));
    assert_eq!(doc["reachable"], false);
    assert_eq!(doc["problems"][0]["step"], 5);
    assert_eq!(doc["problems"][0]["part"], "plate(1)");
    // The pick before it is in the program, the place is not.
    let whats: Vec<&str> = doc["waypoints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w["what"].as_str().unwrap())
        .collect();
    assert!(whats.contains(&"close on plate(1)"), "{whats:?}");
    assert!(!whats.contains(&"open at plate(1)"), "{whats:?}");
}

/// 200 mm in front of the base, at the table, the arm would have to fold its elbow past
/// U's −58°; the message names the joint.
#[test]
fn a_pick_too_near_the_base_names_the_joint_past_its_limit() {
    let dir = Dir::new();
    dir.write("near.json", &program((200.0, 0.0), (450.0, 0.0)));
    let run = asmplan(&["robot", "near.json"], dir.tmp.path());
    assert_eq!(run.code, 3, "{}", run.stderr);
    assert!(
        regex::Regex::new(
            r"step 3: plate\(1\) pick: .*joint [slurbt] at -?\d+\.\d° (beyond|below) its limit -?\d+\.\d°"
        )
        .unwrap()
        .is_match(&run.stderr),
        "{}",
        run.stderr
    );
    assert!(run.stdout.is_empty());
}

/// The ROS trajectory's times increase strictly and end at the cycle time; the INFORM
/// job declares every position it moves to; the text form ends with the cycle time.
#[test]
fn the_robot_side_formats_are_consistent_with_robot_json() {
    let dir = Dir::new();
    dir.write("one.json", &program((450.0, -100.0), (400.0, 200.0)));
    let cwd = dir.tmp.path();
    let run = asmplan(&["robot", "one.json", "-o", "robot.json"], cwd);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let doc = read(&dir.path("robot.json"));
    let cycle = doc["cycle_time_s"].as_f64().unwrap();

    let run = asmplan(&["robot", "one.json", "--format", "ros"], cwd);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let ros: Value = serde_json::from_str(&run.stdout).unwrap();
    assert_eq!(ros["joint_names"][0], "joint_s");
    assert_eq!(ros["joint_names"][5], "joint_t");
    let points = ros["points"].as_array().unwrap();
    let time = |p: &Value| {
        p["time_from_start"]["secs"].as_f64().unwrap()
            + p["time_from_start"]["nsecs"].as_f64().unwrap() * 1e-9
    };
    for w in points.windows(2) {
        assert!(time(&w[1]) > time(&w[0]), "{} then {}", w[0], w[1]);
    }
    assert!((time(points.last().unwrap()) - cycle).abs() < 1e-6);
    let last = &points.last().unwrap()["positions"];
    let home = &doc["waypoints"].as_array().unwrap().last().unwrap()["joints_rad"];
    for k in 0..6 {
        assert!((last[k].as_f64().unwrap() - home[k].as_f64().unwrap()).abs() < 1e-9);
    }

    let run = asmplan(&["robot", "one.json", "--format", "inform"], cwd);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let job = run.stdout;
    assert!(
        job.starts_with("/JOB\r\n//NAME ASMPLAN\r\n//POS\r\n"),
        "{job}"
    );
    assert!(
        job.ends_with("NOP\r\nEND\r\n") || job.ends_with("END\r\n"),
        "{job}"
    );
    let declared = regex::Regex::new(r"(?m)^C(\d{5})=")
        .unwrap()
        .captures_iter(&job)
        .count();
    let npos: usize = regex::Regex::new(r"///NPOS (\d+),")
        .unwrap()
        .captures(&job)
        .unwrap()[1]
        .parse()
        .unwrap();
    assert_eq!(declared, npos);
    for c in regex::Regex::new(r"(?m)^MOV[JL] C(\d{5})")
        .unwrap()
        .captures_iter(&job)
    {
        let n: usize = c[1].parse().unwrap();
        assert!(n < npos, "C{n:05} is not declared");
    }
    let moves = doc["waypoints"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|w| w["kind"] == "joint" || w["kind"] == "linear")
        .count();
    assert_eq!(npos, moves);

    let run = asmplan(&["robot", "one.json", "--format", "text"], cwd);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(
        run.stdout.contains(&format!("cycle time {cycle:.2} s")),
        "{}",
        run.stdout
    );
    assert!(run.stdout.contains("every step is reachable"));
}

#[test]
fn unfit_inputs_are_refused_before_any_work() {
    let dir = Dir::new();
    let cwd = dir.tmp.path();
    dir.write("one.json", &program((450.0, -100.0), (400.0, 200.0)));
    dir.write("cell.toml", "safe_z_mm = 150.0\ntabel_z_mm = 3.0\n");
    let run = asmplan(&["robot", "one.json", "--cell", "cell.toml"], cwd);
    assert_eq!(run.code, 1);
    assert!(
        run.stderr
            .contains("cell.toml:2:1: unknown field `tabel_z_mm`"),
        "{}",
        run.stderr
    );
    dir.write("cell.toml", "[tool.\"gripper 1\"]\nlength_mm = -5.0\n");
    let run = asmplan(&["robot", "one.json", "--cell", "cell.toml"], cwd);
    assert_eq!(run.code, 1);
    assert!(
        run.stderr.contains(
            "cell.toml:2:13: tool.\"gripper 1\".length_mm = -5: must be a number in [0, 100000]"
        ),
        "{}",
        run.stderr
    );
    // A place without coordinates (bind without --fixture).
    let taught = program((450.0, -100.0), (400.0, 200.0)).replace(
        r#""source": "fixture", "x_mm": 400, "y_mm": 200, "#,
        r#""source": "taught", "#,
    );
    assert!(taught.contains("taught"));
    dir.write("taught.json", &taught);
    let run = asmplan(&["robot", "taught.json"], cwd);
    assert_eq!(run.code, 1, "{}", run.stderr);
    assert!(
        run.stderr
            .contains("step 4: jig:plate is a taught point without coordinates"),
        "{}",
        run.stderr
    );
    let run = asmplan(&["robot", "one.json", "--robot", "ur5"], cwd);
    assert_eq!(run.code, 1);
    assert!(run.stderr.contains("give \"mh5\""), "{}", run.stderr);
    let run = asmplan(&["robot", "one.json", "--plot", "j.pdf"], cwd);
    assert_eq!(run.code, 1);
    assert!(
        run.stderr.contains("must end in .svg or .png"),
        "{}",
        run.stderr
    );
    assert!(!dir.path("j.pdf").exists());
}
