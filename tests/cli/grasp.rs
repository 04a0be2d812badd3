//! `asmplan grasp`: the documents it writes, decoded strictly; its pictures; its errors.

use serde::Deserialize;

use crate::harness::{asmplan, asmplan_stdin, Dir};

const FINGER: &str = include_str!("../../fixtures/finger.toml");
const GRIPPER: &str = include_str!("../../fixtures/gripper.toml");
const GRIPPER_BOX: &str = include_str!("../../fixtures/gripper-box.toml");
const GRIPPER_SPHERE: &str = include_str!("../../fixtures/gripper-sphere.toml");
const GRIPPER_FREE: &str = include_str!("../../fixtures/gripper-free.toml");

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Sample {
    t: f64,
    q: [f64; 2],
    qd: [f64; 2],
    fa: f64,
    phase: u8,
    contact: [f64; 2],
    tau_c: [f64; 2],
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Event {
    t: f64,
    kind: String,
    link: Option<String>,
    joint: Option<u8>,
    stop: Option<String>,
    reason: Option<String>,
}

#[derive(Debug, Deserialize)]
struct FingerDoc {
    schema: String,
    input: String,
    params: serde_json::Value,
    samples: Vec<Sample>,
    events: Vec<Event>,
    events_truncated: bool,
    switch: Option<Sample>,
    #[serde(rename = "final")]
    final_state: Sample,
    stop: String,
    settled: bool,
    holds: bool,
}

fn decode(text: &str) -> FingerDoc {
    serde_json::from_str(text).unwrap_or_else(|e| panic!("grasp.json: {e}\n{text}"))
}

#[test]
fn the_finger_fixture_closes_middle_then_distal_and_holds() {
    let dir = Dir::new();
    let path = dir.write("finger.toml", FINGER);
    let run = asmplan(&["grasp", path.to_str().unwrap()], dir.tmp.path());
    assert_eq!(run.code, 0, "{}", run.stderr);
    let doc = decode(&run.stdout);
    assert_eq!(doc.schema, "asmplan/grasp/v1");
    assert_eq!(doc.input, "finger");
    assert_eq!(doc.params["pretension"], 22.0);
    assert!(doc.holds && doc.settled && doc.stop == "duration" && !doc.events_truncated);
    // t = 0 and every 10th step of 2000, the last included.
    assert_eq!(doc.samples.len(), 201);
    assert_eq!(doc.samples[0].t, 0.0);
    assert!((doc.samples[200].t - 2.0).abs() < 1e-12);
    let switch = doc.switch.as_ref().expect("a phase switch");
    assert_eq!(switch.phase, 2);
    let kinds: Vec<&str> = doc.events.iter().map(|e| e.kind.as_str()).collect();
    let first_contact = kinds.iter().position(|k| *k == "contact").unwrap();
    let phase_switch = kinds.iter().position(|k| *k == "phase_switch").unwrap();
    assert!(first_contact < phase_switch);
    let e = &doc.events[phase_switch];
    assert_eq!((e.reason.as_deref(), e.t), (Some("settled"), switch.t));
    let e = &doc.events[first_contact];
    assert_eq!(e.link.as_deref(), Some("middle"));
    assert!(doc
        .events
        .iter()
        .any(|e| e.kind == "limit" && e.joint == Some(3) && e.stop.as_deref() == Some("lower")));
    for s in doc.samples.iter().filter(|s| s.phase == 1) {
        assert!(
            s.q[1].to_degrees().abs() < 2.0,
            "distal off its stop at {}",
            s.t
        );
    }
    let end = &doc.final_state;
    assert!((end.q[1].to_degrees() - 45.0).abs() < 0.01);
    assert!(end.contact[0] > 0.0 && end.fa > 0.0 && end.qd.iter().all(|w| w.abs() < 1e-3));
    assert!(end.tau_c[0] > 0.0);
}

#[test]
fn same_input_same_bytes_whatever_the_threads() {
    let dir = Dir::new();
    let path = dir.write("gripper.toml", GRIPPER);
    let p = path.to_str().unwrap();
    let one = asmplan(&["--threads", "1", "grasp", p], dir.tmp.path());
    let four = asmplan(&["--threads", "4", "grasp", p], dir.tmp.path());
    assert_eq!(one.code, 0, "{}", one.stderr);
    assert_eq!(one.stdout, four.stdout);
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct LinkEnd {
    contact_force_n: f64,
    contact_point_mm: Option<[f64; 3]>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FingerEnd {
    name: String,
    links: std::collections::BTreeMap<String, LinkEnd>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PalmEnd {
    contact_force_n: f64,
    contact_point_mm: [f64; 3],
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct HandEnd {
    fingers: Vec<FingerEnd>,
    palm: Vec<PalmEnd>,
    max_link_penetration_mm: f64,
    object_position_mm: [f64; 3],
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Verdict {
    holds: bool,
    force_closure: bool,
    epsilon: f64,
    weight_held: bool,
    decided_by: String,
    disturbance_n: Option<std::collections::BTreeMap<String, f64>>,
}

#[derive(Debug, Deserialize)]
struct HandDoc {
    schema: String,
    input: String,
    grasp: String,
    fingers: Vec<serde_json::Value>,
    object_path: Vec<serde_json::Value>,
    #[serde(rename = "final")]
    final_state: HandEnd,
    verdict: Verdict,
    holds: bool,
    diverged: bool,
}

/// Both built-in grasps (Fig. 15, 16): every finger ends with its distal link
/// pressing on the object, the middle links too (the placements were chosen so),
/// force-closed with a margin, the weight held, and no link deeper than 0.1 mm in
/// another finger's or the palm.
#[test]
fn the_built_in_grasps_press_every_distal_and_are_force_closed() {
    let dir = Dir::new();
    for (file, text, grasp) in [
        ("gripper.toml", GRIPPER, "cylindrical"),
        ("gripper-box.toml", GRIPPER_BOX, "cuboidal"),
        ("gripper-sphere.toml", GRIPPER_SPHERE, "cylindrical"),
    ] {
        let run = asmplan_stdin(&["grasp", "-"], dir.tmp.path(), text);
        assert_eq!(run.code, 0, "{file}: {}", run.stderr);
        let v: HandDoc = serde_json::from_str(&run.stdout).unwrap();
        assert_eq!(
            (v.schema.as_str(), v.input.as_str()),
            ("asmplan/grasp/v2", "hand")
        );
        assert_eq!(v.grasp, grasp);
        let names: Vec<&str> = v
            .final_state
            .fingers
            .iter()
            .map(|f| f.name.as_str())
            .collect();
        assert_eq!(names, ["thumb", "left", "right"], "{file}");
        for f in &v.final_state.fingers {
            for link in ["middle", "distal"] {
                let l = &f.links[link];
                assert!(
                    l.contact_force_n > 0.1 && l.contact_point_mm.is_some(),
                    "{file}: the {} finger's {link} link ends without contact: {l:?}",
                    f.name
                );
            }
        }
        let verdict = &v.verdict;
        assert!(
            verdict.holds && v.holds && !v.diverged,
            "{file}: {verdict:?}"
        );
        assert!(
            verdict.force_closure && verdict.weight_held,
            "{file}: {verdict:?}"
        );
        assert_eq!(verdict.decided_by, "both");
        assert!(verdict.epsilon > 0.01, "{file}: {verdict:?}");
        let d = verdict.disturbance_n.as_ref().expect("the weight is held");
        assert_eq!(d.len(), 6);
        assert!(d.values().all(|&x| x > 0.0), "{file}: {d:?}");
        assert!(v.final_state.max_link_penetration_mm < 0.1, "{file}");
        assert!(
            v.final_state.palm.is_empty(),
            "{file}: the object is held off the palm"
        );
        // The run ends once the hand is at rest, well before its 3 s.
        let samples = v.fingers[0]["samples"].as_array().unwrap();
        assert_eq!(v.object_path.len(), samples.len());
        assert!(samples.len() < 301, "{file}: {} samples", samples.len());
        assert_eq!(v.fingers[0]["stop"], "rest", "{file}");
        // The object is held by its fixture: it ends where it began.
        let start = &v.object_path[0]["position"];
        for k in 0..3 {
            let mm = start[k].as_f64().unwrap() * 1e3;
            assert!((mm - v.final_state.object_position_mm[k]).abs() < 1e-9);
        }
        // Each finger's block is a complete finger document without the header.
        let mut block = v.fingers[1].clone();
        let m = block.as_object_mut().unwrap();
        for key in ["name", "base", "heading", "spread"] {
            assert!(m.remove(key).is_some(), "{key}");
        }
        m.insert("schema".into(), "asmplan/grasp/v1".into());
        m.insert("input".into(), "finger".into());
        let doc = decode(&block.to_string());
        assert!(doc.switch.is_some(), "{file}: phase 2 began");
        let first = doc.events.iter().position(|e| e.kind == "contact").unwrap();
        let switch = doc
            .events
            .iter()
            .position(|e| e.kind == "phase_switch")
            .unwrap();
        assert!(first < switch, "{file}: contact before phase 2");
    }
}

/// A gripper.toml of the planar hand is refused with the keys that replace its own.
#[test]
fn a_planar_gripper_file_gets_the_conversion() {
    let old = "[hand]\ngrasp = \"cuboidal\"\npalm_width = 0.085\n\n[object]\nshape = \"box\"\ncenter = [0.08, 0.0]\nsize = [0.04, 0.04]\n";
    let e = error_of(old);
    assert!(
        e.contains("finger.toml:3:14: hand.palm_width belongs to the planar hand of earlier versions; the hand is 3D now"),
        "{e}"
    );
    assert!(e.contains("object.center = [a, b] as [0.0, b, a]"), "{e}");
}

/// The hand's pictures: three stages in three views, each view with a scale bar and
/// the palm axes, and a legend naming every finger and the force arrows' scale.
#[test]
fn the_hand_pictures_show_stages_views_scales_and_a_legend() {
    let dir = Dir::new();
    let path = dir.write("gripper.toml", GRIPPER);
    let run = asmplan(
        &[
            "grasp",
            path.to_str().unwrap(),
            "--poses",
            "poses.svg",
            "--plot",
            "joints.svg",
            "--format",
            "text",
        ],
        dir.tmp.path(),
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(
        run.stdout.starts_with("hand, cylindrical grasp: holds\n"),
        "{}",
        run.stdout
    );
    let svg = std::fs::read_to_string(dir.path("poses.svg")).unwrap();
    // The last stage is where the hand came to rest, before the 3 s were up.
    for stage in [
        "pre-shape, t = 0.000 s",
        "middle closed",
        "distal closed, t = 0.",
    ] {
        assert_eq!(svg.matches(stage).count(), 1, "{stage}");
    }
    for view in [
        "isometric",
        "along the cylinder's axis",
        "along the palm normal",
    ] {
        assert_eq!(svg.matches(view).count(), 3, "{view}");
    }
    assert_eq!(svg.matches(">20 mm<").count(), 9);
    assert_eq!(
        svg.matches(">z<").count() + svg.matches(">z ⊙<").count() + svg.matches(">z ⊗<").count(),
        9
    );
    for name in [">thumb<", ">left<", ">right<", "this arrow is 1 N"] {
        assert!(svg.contains(name), "{name}");
    }
    let joints = std::fs::read_to_string(dir.path("joints.svg")).unwrap();
    for label in [
        ">q2 target<",
        ">q3 target<",
        ">phase switch<",
        ">thumb: joint angles<",
    ] {
        assert!(joints.contains(label), "{label}");
    }
}

/// A sweep of the hand reports ε at each point, and the heat map shades by it.
#[test]
fn a_hand_sweep_reports_epsilon() {
    let dir = Dir::new();
    let path = dir.write("gripper.toml", GRIPPER);
    let run = asmplan(
        &[
            "grasp",
            path.to_str().unwrap(),
            "--sweep",
            "object.center[2]=0.08:0.1:2",
            "--heatmap",
            "eps.svg",
        ],
        dir.tmp.path(),
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    let v: serde_json::Value = serde_json::from_str(&run.stdout).unwrap();
    let points = v["points"].as_array().unwrap();
    // 80 mm out only the middle links reach the cylinder; 100 mm out it is wrapped.
    assert_eq!(points[0]["force_closure"], false);
    assert_eq!(points[0]["epsilon"], 0.0);
    assert_eq!(points[1]["force_closure"], true);
    assert!(points[1]["epsilon"].as_f64().unwrap() > 0.01);
    let svg = std::fs::read_to_string(dir.path("eps.svg")).unwrap();
    assert!(svg.contains("light to dark green: ε "), "{svg}");
    // Two thousand 3 s grasps of the hand are beyond a sweep's budget (should none
    // come to rest): refused at once, before any point runs.
    let run = asmplan(
        &[
            "grasp",
            path.to_str().unwrap(),
            "--sweep",
            "object.center[2]=0.09:0.11:2000",
        ],
        dir.tmp.path(),
    );
    assert_eq!(run.code, 1, "{}", run.stdout);
    assert!(
        run.stderr.contains("150000 RK4 steps of one finger at each of its 2000 points (a step of the 3D hand counts as 50)"),
        "{}",
        run.stderr
    );
}

#[test]
fn text_summary_pictures_and_csv() {
    let dir = Dir::new();
    let path = dir.write("finger.toml", FINGER);
    let run = asmplan(
        &[
            "grasp",
            path.to_str().unwrap(),
            "--format",
            "text",
            "--plot",
            "joints.png",
            "--poses",
            "poses.svg",
            "--csv",
            "traj.csv",
        ],
        dir.tmp.path(),
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(run.stdout.contains("holds          yes"), "{}", run.stdout);
    assert!(
        run.stdout.contains("phase 2 from   0.876 s"),
        "{}",
        run.stdout
    );
    let png = std::fs::read(dir.path("joints.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let svg = std::fs::read_to_string(dir.path("poses.svg")).unwrap();
    assert!(
        svg.contains("pre-shape") && svg.contains("middle closed") && svg.contains("distal closed")
    );
    let csv = std::fs::read_to_string(dir.path("traj.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t_s,q2_rad,q3_rad,qd2_rad_s,qd3_rad_s,fa_n,phase,f_middle_n,f_distal_n,tau_c2_nm,tau_c3_nm"
    );
    assert_eq!(lines.count(), 201);
}

#[test]
fn a_sweep_writes_its_table_and_heat_map() {
    let dir = Dir::new();
    let path = dir.write("finger.toml", FINGER);
    let run = asmplan(
        &[
            "grasp",
            path.to_str().unwrap(),
            "--sweep",
            "object.radius=0.01:0.07:4",
            "--sweep",
            "finger.pretension=0:30:3",
            "--heatmap",
            "map.svg",
        ],
        dir.tmp.path(),
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    let v: serde_json::Value = serde_json::from_str(&run.stdout).unwrap();
    assert_eq!(v["schema"], "asmplan/grasp-sweep/v1");
    let points = v["points"].as_array().unwrap();
    assert_eq!(points.len(), 12);
    assert_eq!(points[1]["values"], serde_json::json!([0.01, 15.0]));
    // 70 mm reaches the knuckle: invalid, with the reason.
    assert!(points[11]["invalid"].as_str().unwrap().contains("knuckle"));
    let svg = std::fs::read_to_string(dir.path("map.svg")).unwrap();
    assert_eq!(svg.matches("<rect x=").count(), 12);
    let text = asmplan(
        &[
            "grasp",
            path.to_str().unwrap(),
            "--sweep",
            "control.kp=5:10:2",
            "--format",
            "text",
        ],
        dir.tmp.path(),
    );
    assert_eq!(text.code, 0, "{}", text.stderr);
    assert!(
        text.stdout.ends_with("2 of 2 points hold, 0 invalid\n"),
        "{}",
        text.stdout
    );
}

fn error_of(toml: &str) -> String {
    let dir = Dir::new();
    let path = dir.write("finger.toml", toml);
    let run = asmplan(
        &[
            "grasp",
            path.to_str().unwrap(),
            "-o",
            "out.json",
            "--plot",
            "p.svg",
        ],
        dir.tmp.path(),
    );
    assert_eq!(run.code, 1, "{toml}: {}", run.stdout);
    assert!(
        !dir.path("out.json").exists() && !dir.path("p.svg").exists(),
        "nothing is written on error"
    );
    assert!(!run.stderr.contains("panicked"), "{}", run.stderr);
    run.stderr
}

#[test]
fn bad_values_are_clear_errors() {
    let e = error_of(&FINGER.replace(
        "masses = [0.050, 0.050, 0.040]",
        "masses = [0.050, -0.050, 0.040]",
    ));
    assert!(
        e.contains("finger.toml:10:10: finger.masses[1] = -0.05: must be positive"),
        "{e}"
    );
    let e = error_of(&FINGER.replace("dt = 0.001", "dt = 0.0"));
    assert!(
        e.contains("finger.toml:30:6: sim.dt = 0: must be positive"),
        "{e}"
    );
    let e = error_of(&FINGER.replace("center = [0.074142, 0.042426]", "center = [0.03, 0.01]"));
    assert!(
        e.contains("the object overlaps the knuckle link at the initial pose"),
        "{e}"
    );
    let e = error_of(&FINGER.replace("kp = 10.0", "kpp = 10.0"));
    assert!(e.contains("finger.toml:23:1: unknown field `kpp`"), "{e}");
    let e = error_of(&FINGER.replace("shape = \"cylinder\"", "shape = \"sphere\""));
    assert!(
        e.contains("object.shape = \"sphere\" is not one of \"cylinder\", \"box\""),
        "{e}"
    );
    let e = error_of(&FINGER.replace("targets_deg = [60.0, 45.0]", "targets_deg = [60.0, 120.0]"));
    assert!(
        e.contains("control.targets_deg[1] = 120: outside the joint's range [0, 90]"),
        "{e}"
    );
    let e = error_of(&FINGER.replace("duration = 2.0", "duration = 1e9"));
    assert!(e.contains("more than the limit"), "{e}");
    let e = error_of(&FINGER.replace("gravity = [9.81, 0.0]", "gravity = [nan, 0.0]"));
    assert!(
        e.contains("sim.gravity[0] = NaN: must be a finite number"),
        "{e}"
    );
    let e = error_of(&FINGER.replace("pulleys = [0.010, 0.008]", "pulleys = [0.010, 0.008, 5.0]"));
    assert!(
        e.contains("finger.toml:11:11: expected 2 numbers, found 3"),
        "{e}"
    );
    let e = error_of("[finger\nlengths = 1");
    assert!(e.contains("finger.toml:1:"), "{e}");
    let e = error_of(&format!("{GRIPPER}\n[fingers.pinky.control]\nkp = 1.0\n"));
    assert!(
        e.contains("fingers.pinky: no such finger; the fingers are thumb, left and right"),
        "{e}"
    );
}

#[test]
fn bad_options_are_usage_errors() {
    let dir = Dir::new();
    let path = dir.write("finger.toml", FINGER);
    let p = path.to_str().unwrap();
    let run = asmplan(
        &["grasp", p, "--sweep", "object.radius=0.01:0.02"],
        dir.tmp.path(),
    );
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert!(run.stderr.contains("KEY=FROM:TO:STEPS"), "{}", run.stderr);
    let run = asmplan(&["grasp", p, "--heatmap", "m.svg"], dir.tmp.path());
    assert_eq!(run.code, 2, "{}", run.stderr);
    let run = asmplan(&["grasp", p, "--plot", "p.pdf"], dir.tmp.path());
    assert_eq!(run.code, 1);
    assert!(
        run.stderr
            .contains("--plot p.pdf: the file must end in .svg or .png"),
        "{}",
        run.stderr
    );
    let run = asmplan(
        &["grasp", p, "--sweep", "object.radus=0.01:0.02:2"],
        dir.tmp.path(),
    );
    assert_eq!(run.code, 1);
    assert!(
        run.stderr.contains("cannot sweep this key") && run.stderr.contains("radus"),
        "{}",
        run.stderr
    );
}

/// The grasp's disturbance limits (linear programs on the contacts' friction
/// pyramids) against COIN-OR CLP (through OR-Tools) on the same programs
/// (tests/reference/grasp_lp.py): random contacts on a sphere, a weight, and a
/// disturbance along each axis in each sense.
#[test]
fn disturbance_limits_equal_clp_on_random_grasps() {
    use asmplan::gripper::quality::{max_disturbance, spatial_wrenches, Contact};
    use rand::{Rng, SeedableRng};
    if !crate::harness::python_has(
        "ortools.linear_solver.pywraplp",
        "the grasp LP comparison",
        "ortools",
    ) {
        return;
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let mut problems = Vec::new();
    let mut ours = Vec::new();
    for _ in 0..40 {
        let contacts: Vec<Contact<3>> = (0..rng.gen_range(2..6))
            .map(|_| {
                let v: [f64; 3] = std::array::from_fn(|_| rng.gen_range(-1.0..1.0));
                let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                let n = v.map(|x| -x / l);
                Contact {
                    point: n.map(|x| -0.03 * x),
                    normal: n,
                    mu: rng.gen_range(0.2..1.0),
                    max_normal_force: rng.gen_range(2.0..15.0),
                }
            })
            .collect();
        let w = spatial_wrenches(&contacts, [0.0; 3], 0.03);
        let weight = rng.gen_range(0.05..1.0) * 9.81;
        let load = [0.0, 0.0, -weight, 0.0, 0.0, 0.0];
        for axis in 0..6 {
            let mut direction = [0.0; 6];
            direction[axis / 2] = if axis % 2 == 0 { 1.0 } else { -1.0 };
            ours.push(max_disturbance(&w, load, direction).unwrap());
            problems.push(serde_json::json!({
                "wrenches": w.wrenches,
                "contact_of": w.contact_of,
                "max_normal_force": w.max_normal_force,
                "load": load,
                "direction": direction,
            }));
        }
    }
    let theirs: Vec<Option<f64>> = serde_json::from_value(crate::harness::python_json(
        "grasp_lp.py",
        &serde_json::Value::from(problems),
    ))
    .expect("a list of optima");
    assert_eq!(theirs.len(), ours.len());
    let held = ours.iter().filter(|o| o.is_some()).count();
    assert!(held > 20 && held < ours.len() - 20, "both kinds: {held}");
    for (i, (a, b)) in ours.iter().zip(&theirs).enumerate() {
        match (a, b) {
            (Some(a), Some(b)) => assert!(
                (a - b).abs() < 1e-6 * (1.0 + b.abs()),
                "problem {i}: asmplan {a} vs CLP {b}"
            ),
            (None, None) => {}
            _ => panic!("problem {i}: asmplan {a:?} vs CLP {b:?}"),
        }
    }
}

/// The hand's kinematics in the palm against MuJoCo's (tests/reference/mujoco_hand.py
/// writes the same hand as MJCF): every joint, fingertip and joint axis of three
/// mounted fingers, for random spreads and joint angles, to 1e-9.
#[test]
fn palm_kinematics_equal_mujoco() {
    use asmplan::gripper::model::Finger;
    use asmplan::gripper::spatial::{Mount, Pose};
    use rand::{Rng, SeedableRng};
    if !crate::harness::python_has("mujoco", "the hand kinematics comparison", "mujoco") {
        return;
    }
    let finger = Finger::default();
    let half_pi = std::f64::consts::FRAC_PI_2;
    let mounts = [
        Mount {
            base: [0.0, -0.03, 0.0],
            heading: half_pi,
        },
        Mount {
            base: [0.02, 0.03, 0.001],
            heading: -half_pi,
        },
        Mount {
            base: [-0.02, 0.03, -0.002],
            heading: -half_pi + 0.05,
        },
    ];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let poses: Vec<Vec<Pose>> = (0..25)
        .map(|_| {
            (0..3)
                .map(|_| Pose {
                    spread: rng.gen_range(-0.6..0.6),
                    q: [rng.gen_range(-0.2..1.7), rng.gen_range(-0.2..1.7)],
                })
                .collect()
        })
        .collect();
    let input = serde_json::json!({
        "lengths": finger.lengths,
        "mounts": mounts.iter().map(|m| serde_json::json!({"base": m.base, "heading": m.heading})).collect::<Vec<_>>(),
        "poses": poses.iter().map(|p| p.iter().map(|f| [f.spread, f.q[0], f.q[1]]).collect::<Vec<_>>()).collect::<Vec<_>>(),
    });
    let theirs = crate::harness::python_json("mujoco_hand.py", &input);
    let mut worst = 0.0_f64;
    for (pose, reference) in poses.iter().zip(theirs.as_array().expect("a list")) {
        for ((mount, f), r) in mounts.iter().zip(pose).zip(reference.as_array().unwrap()) {
            let c = mount.chain(&finger, *f);
            for (ours, key) in [
                (c.base, "base"),
                (c.middle_joint, "middle_joint"),
                (c.distal_joint, "distal_joint"),
                (c.tip, "tip"),
                (c.axis, "axis"),
            ] {
                let theirs: [f64; 3] = serde_json::from_value(r[key].clone()).unwrap();
                for k in 0..3 {
                    worst = worst.max((ours[k] - theirs[k]).abs());
                }
            }
        }
    }
    assert!(worst < 1e-9, "largest difference from MuJoCo {worst:e} m");
}

/// fixtures/gripper-free.toml, a power grasp: the object, let go, stays on the
/// palm, which pushes at its two lowest points; grasp.json lists them, and the text
/// form says how hard the palm pushes and how far the object moved once let go.
#[test]
fn a_free_object_held_against_the_palm_is_reported_with_the_palms_push() {
    let dir = Dir::new();
    let run = asmplan_stdin(&["grasp", "-"], dir.tmp.path(), GRIPPER_FREE);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let v: HandDoc = serde_json::from_str(&run.stdout).unwrap();
    assert!(v.holds && v.verdict.force_closure && v.verdict.weight_held);
    let palm = &v.final_state.palm;
    assert_eq!(palm.len(), 2, "{palm:?}");
    for c in palm {
        // The cylinder's lowest line, 50 mm either side of its centre, a little
        // into the palm's contact spring.
        assert!(c.contact_force_n > 1.0, "{c:?}");
        assert!((c.contact_point_mm[0].abs() - 50.0).abs() < 0.5, "{c:?}");
        assert!(
            c.contact_point_mm[2] < 0.0 && c.contact_point_mm[2] > -3.0,
            "{c:?}"
        );
    }
    let text = asmplan_stdin(
        &["grasp", "-", "--format", "text"],
        dir.tmp.path(),
        GRIPPER_FREE,
    );
    let line = |key: &str| -> String {
        text.stdout
            .lines()
            .find(|l| l.trim_start().starts_with(key))
            .unwrap_or_else(|| panic!("no {key} line in {}", text.stdout))
            .to_string()
    };
    let total: f64 = palm.iter().map(|c| c.contact_force_n).sum();
    assert!(
        line("palm").contains(&format!("{total:.3} N at 2 points")),
        "{}",
        line("palm")
    );
    let moved: f64 = line("object")
        .split("ends ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|x| x.parse().ok())
        .expect("ends X mm");
    assert!(moved > 0.5 && moved < 3.0, "{}", line("object"));
    // The fixed cylinder of gripper.toml does not touch the palm.
    let fixed = asmplan_stdin(&["grasp", "-", "--format", "text"], dir.tmp.path(), GRIPPER);
    assert!(
        fixed.stdout.contains("  palm           not touched\n"),
        "{}",
        fixed.stdout
    );
    assert!(!fixed.stdout.contains("let go at"));
}

/// The grasp's ε (a quickhull of the contact wrenches) against Qhull's hull of the
/// same wrenches (tests/reference/hull_qhull.py): contacts with friction on a
/// cylinder, in mirror-image pairs as a symmetric hand places them, whose wrenches
/// have the nearly flat facets that defeat a naive hull, and the 3D hand's own
/// grasps of its cylinder under asymmetric pre-shapes.
#[test]
fn epsilon_equals_qhull_on_symmetric_and_hand_grasps() {
    use asmplan::gripper::quality::{epsilon, inradius_within, spatial_wrenches, Contact};
    use rand::{Rng, SeedableRng};
    if !crate::harness::python_has("scipy.spatial", "the ε comparison with Qhull", "scipy") {
        return;
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
    let mut sets = Vec::new();
    for round in 0..40 {
        // A cylinder of radius 20 mm along x; a contact at angle θ round it and
        // position x along it pushes along the inward normal.
        let on_cylinder = |theta: f64, x: f64| {
            let (s, c) = theta.sin_cos();
            ([x, 0.02 * c, 0.02 * s], [0.0, -c, -s])
        };
        let mut contacts = Vec::new();
        let thumb: f64 = rng.gen_range(-2.0..-1.0);
        let (p, n) = on_cylinder(thumb, 0.0);
        contacts.push((p, n));
        for _ in 0..rng.gen_range(1..3) {
            let theta: f64 = rng.gen_range(0.5..2.5);
            let x: f64 = rng.gen_range(0.005..0.03);
            for side in [-1.0, 1.0] {
                contacts.push(on_cylinder(theta, side * x));
            }
        }
        let mu = [0.02, 0.3, 0.8][round % 3];
        let contacts: Vec<Contact<3>> = contacts
            .into_iter()
            .map(|(point, normal)| Contact {
                point,
                normal,
                mu,
                max_normal_force: 1.0,
            })
            .collect();
        let w = spatial_wrenches(&contacts, [0.0; 3], 0.02);
        sets.push(w.wrenches);
    }
    // And the hand's own final contacts, pre-shaped asymmetrically: the fingers'
    // nearly parallel normals gave a hull with a hole at a coarse tolerance. Then
    // free cylinders held against the palm: its two contacts' wrenches are nearly
    // coplanar with the fingers', and no hull of them was sound at any tolerance
    // until the hull learnt to joggle. Then the two such sets kept in tests/data.
    let spread = [[0.0, -20.0], [5.0, -10.0], [10.0, 0.0], [20.0, -5.0]].map(|s: [f64; 2]| {
        GRIPPER.replace(
            "cylindrical = [15.0, -15.0]",
            &format!("cylindrical = [{:.1}, {:.1}]", s[0], s[1]),
        )
    });
    let on_palm = [(0.03, 0.03), (0.03, 0.027), (0.1, 0.03), (0.07, 0.027)].map(|(z, r)| {
        GRIPPER_FREE
            .replace(
                "center = [0.0, 0.0, 0.03]",
                &format!("center = [0.0, 0.0, {z}]"),
            )
            .replace("radius = 0.030", &format!("radius = {r}"))
    });
    for text in spread.iter().chain(&on_palm) {
        let hand = asmplan::gripper::hand_config::parse_gripper(text)
            .unwrap()
            .hand;
        let out = hand.grasp().unwrap();
        let w = hand.wrenches(&out.fingers, &out.palm, &out.object);
        assert_eq!(out.verdict.epsilon, epsilon(&w).unwrap());
        sets.push(w.wrenches);
    }
    for text in [
        include_str!("../data/hull-spoilt-open.json"),
        include_str!("../data/hull-spoilt-closed.json"),
    ] {
        sets.push(serde_json::from_str(text).unwrap());
    }
    // ε of each set, and how far it may be from the exact one: the hull's tolerance,
    // and on the sets with the palm, which are judged on a joggled hull, the
    // joggle's length.
    let ours: Vec<(f64, f64)> = sets.iter().map(|w| inradius_within(w).unwrap()).collect();
    let theirs: Vec<f64> = serde_json::from_value(crate::harness::python_json(
        "hull_qhull.py",
        &serde_json::json!(sets),
    ))
    .expect("a list of distances");
    let closed = ours.iter().filter(|&&(e, _)| e > 0.0).count();
    assert!(
        closed > 14 && closed < 44,
        "{closed} of {} closed",
        ours.len()
    );
    for (i, (&(a, within), b)) in ours.iter().zip(&theirs).enumerate() {
        assert!(
            (a - b).abs() < 1e-9 + within,
            "set {i}: asmplan {a} vs Qhull {b}, true to {within}"
        );
    }
    // Most sets are judged at a tolerance that Qhull's distance shows is fine.
    let fine = ours.iter().filter(|&&(_, within)| within < 1e-9).count();
    assert!(
        fine >= 40,
        "{fine} of {} sets at a fine tolerance",
        ours.len()
    );
}

/// The 3D hand's dynamics without contact against MuJoCo's RK4 on the same three
/// fingers (tests/reference/mujoco_rollout.py): a constant tendon force, no passive
/// tendons or stops, and gravity oblique to every finger's plane, so that each
/// finger's share of it is its in-plane projection.
#[test]
fn open_loop_rollouts_equal_mujoco() {
    if !crate::harness::python_has("mujoco", "the hand rollout comparison", "mujoco") {
        return;
    }
    let text = format!(
        "{}\n{}",
        GRIPPER
            .replace("center = [0.0, 0.0, 0.1]", "center = [0.0, 0.0, 1.0]")
            .replace("gravity = [0.0, 0.0, 9.81]", "gravity = [2.0, -3.0, 9.81]")
            .replace("duration = 3.0", "duration = 0.2"),
        "[finger]\nspring = 0.0\npretension = 0.0\nlimits_deg = [-170.0, 170.0]\n\
         [control]\nlaw = \"constant\"\nforce = 0.3\n"
    );
    let hand = asmplan::gripper::hand_config::parse_gripper(&text)
        .unwrap()
        .hand;
    let out = hand.grasp().unwrap();
    for tr in &out.trajectories {
        let touched = tr
            .samples
            .iter()
            .find(|s| s.contact != [0.0, 0.0] || s.tau_c != [0.0, 0.0]);
        assert!(touched.is_none(), "{touched:?}");
    }
    assert_eq!(out.max_link_penetration, 0.0);
    let f = &hand.fingers[0].setup.finger;
    let input = serde_json::json!({
        "lengths": f.lengths,
        "masses": f.masses,
        "mounts": hand.fingers.iter().map(|f| serde_json::json!({
            "base": f.mount.base, "heading": f.mount.heading, "spread": f.spread,
        })).collect::<Vec<_>>(),
        "torques": hand.fingers.iter().map(|f| {
            let p = f.setup.finger.pulleys;
            [p[0] * 0.3, p[1] * 0.3]
        }).collect::<Vec<_>>(),
        "gravity": hand.gravity,
        "dt": hand.dt,
        "steps": hand.steps,
        "every": hand.sample_every,
    });
    let theirs: Vec<Vec<[f64; 2]>> =
        serde_json::from_value(crate::harness::python_json("mujoco_rollout.py", &input)).unwrap();
    assert_eq!(theirs.len(), out.path.len());
    let mut moved = 0.0_f64;
    for (k, pose) in theirs.iter().enumerate() {
        for (i, q) in pose.iter().enumerate() {
            let ours = out.trajectories[i].samples[k].q;
            moved = moved.max(ours[0].abs());
            for j in 0..2 {
                assert!(
                    (ours[j] - q[j]).abs() < 1e-9,
                    "finger {i} q{} at sample {k}: asmplan {} vs MuJoCo {}",
                    j + 2,
                    ours[j],
                    q[j]
                );
            }
        }
    }
    assert!(moved > 0.1, "the fingers moved {moved} rad");
}

#[derive(Deserialize)]
struct MujocoContact {
    finger: usize,
    link: usize,
    point: [f64; 3],
    normal: [f64; 3],
    force: f64,
}

#[derive(Deserialize)]
struct MujocoPalmContact {
    point: [f64; 3],
    force: f64,
}

#[derive(Deserialize)]
struct MujocoRest {
    q: Vec<[f64; 2]>,
    velocity: f64,
    contacts: Vec<MujocoContact>,
    palm: Vec<MujocoPalmContact>,
    centre: [f64; 3],
}

/// MuJoCo's contacts, an independent model of the same links and object, agree
/// with the hand's on the built-in grasps. MuJoCo holds each finger's joints under
/// the constant torques that drive them at the end of asmplan's grasp (tendon,
/// return springs and stops; MuJoCo adds gravity itself) and lets the hand come to
/// rest from asmplan's final pose. Its contacts are soft constraints, not
/// penalties, so the numbers differ: on the cylinder by under 1° and 6%, on the
/// box by 3.5° and a factor of 1.8 on the distals, on the sphere, whose spread
/// fingers meet it obliquely, by 10° and a factor of 3.5. The gap is asmplan's
/// softer contact: its 2000 N/m penalty lets a 5.6 N contact sink 2.8 mm, which
/// turns a 35 mm link by 5°, while MuJoCo's contacts barely sink (without friction,
/// or with a contact time constant ten times shorter, it rests in the same poses). With a 20 000 N/m penalty
/// the thumb's rest pose on the sphere is MuJoCo's to 0.4°.
/// The verdicts must agree: the same links touch, each pushing into the object
/// with a force of the same order (within a factor of five), the pose within 15°,
/// and MuJoCo's contacts, judged by the same metric, are force-closed and hold the
/// weight as asmplan's are, with an ε within a factor of five.
///
/// The free cylinder held against the palm (fixtures/gripper-free.toml) is a free
/// body in MuJoCo too, with the palm as the plane z = 0, starting where asmplan's
/// came to rest. Constant torques cannot hold it: the thumb's distal touches
/// nothing and has no stiffness under them, so it drifts. There MuJoCo runs the
/// fingers' phase-2 law on its own state instead (mujoco_contact.py). It rests with
/// the palm pushing 7.8 N against asmplan's 7.4 N, the middles 3.4 and 2.6 N
/// against 3.0 and 2.6 N, the distals 0.11 N as asmplan's, and the cylinder 2 mm
/// from asmplan's (its contacts sink less); the palm's push must agree within a
/// factor of five and the cylinder within 3 mm.
#[test]
fn contacts_and_verdicts_equal_mujocos() {
    use asmplan::gripper::geometry::Shape;
    use asmplan::gripper::quality::{epsilon, holds, spatial_wrenches, Contact};
    use asmplan::gripper::sim::Plant;
    if !crate::harness::python_has("mujoco", "the hand contact comparison", "mujoco") {
        return;
    }
    for (name, text) in [
        ("cylinder", GRIPPER),
        ("box", GRIPPER_BOX),
        ("sphere", GRIPPER_SPHERE),
        ("free cylinder on the palm", GRIPPER_FREE),
    ] {
        let hand = asmplan::gripper::hand_config::parse_gripper(text)
            .unwrap()
            .hand;
        let out = hand.grasp().unwrap();
        // A free object starts from where asmplan's came to rest, on the palm.
        let (centre, axes) = if hand.free {
            let o = &out.object;
            (o.position, asmplan::gripper::body::axes(o.orientation))
        } else {
            (hand.object.centre, hand.object.axes)
        };
        let torques: Vec<[f64; 2]> = hand
            .fingers
            .iter()
            .zip(&out.trajectories)
            .map(|(f, tr)| {
                let plant = Plant::new(&f.setup);
                let end = &tr.final_state;
                let at_rest = plant.forces(end.q, [0.0; 2]);
                let tendon = plant.dynamics.active(end.fa);
                [0, 1].map(|k| tendon[k] + at_rest.passive[k] + at_rest.limit[k])
            })
            .collect();
        let o = &hand.object;
        let (shape, radius, half_length, half) = match o.shape {
            Shape::Sphere { radius } => ("sphere", radius, 0.0, [0.0; 3]),
            Shape::Cylinder {
                radius,
                half_length,
            } => ("cylinder", radius, half_length, [0.0; 3]),
            Shape::Box { half } => ("box", 0.0, 0.0, half),
        };
        let f = &hand.fingers[0].setup.finger;
        let input = serde_json::json!({
            "lengths": f.lengths,
            "masses": f.masses,
            "link_radius": hand.link_radius,
            "mu": hand.law.mu,
            "gravity": hand.gravity,
            "mounts": hand.fingers.iter().map(|f| serde_json::json!({
                "base": f.mount.base, "heading": f.mount.heading, "spread": f.spread,
            })).collect::<Vec<_>>(),
            "start": out.fingers.iter().map(|f| f.q).collect::<Vec<_>>(),
            "torques": torques,
            "object": {
                "shape": shape, "centre": centre, "axes": axes,
                "radius": radius, "half_length": half_length, "half": half,
            },
            "seconds": 8.0,
        });
        let mut input = input;
        // Every finger ends in phase 2; on the free grasp MuJoCo runs that law itself.
        let control: Vec<serde_json::Value> = hand
            .fingers
            .iter()
            .zip(&out.trajectories)
            .map(|(f, tr)| {
                assert_eq!(
                    tr.final_state.phase,
                    asmplan::gripper::control::Phase::Distal
                );
                let (c, finger) = (&f.setup.control, &f.setup.finger);
                assert_eq!(c.law, asmplan::gripper::config::Law::Impedance);
                serde_json::json!({
                    "kp": c.kp, "kv": c.kv, "target": c.targets[1],
                    "pulleys": finger.pulleys, "spring": finger.spring,
                    "pretension": finger.pretension, "limits": finger.limits,
                    "limit_stiffness": finger.limit_stiffness,
                    "limit_damping": finger.limit_damping,
                })
            })
            .collect();
        if hand.free {
            input["control"] = serde_json::json!(control);
            // MuJoCo's soft contacts let the held cylinder creep 1 mm before it rests.
            input["seconds"] = serde_json::json!(16.0);
            input["palm"] = serde_json::json!(true);
            input["free"] = serde_json::json!({
                "mass": hand.body.mass, "inertia": hand.body.inertia,
            });
        }
        let theirs: MujocoRest =
            serde_json::from_value(crate::harness::python_json("mujoco_contact.py", &input))
                .unwrap();
        assert!(theirs.velocity < 1e-3, "{name}: MuJoCo still moves");
        let mut table = String::new();
        for (i, (ours, q)) in out.fingers.iter().zip(&theirs.q).enumerate() {
            let forces: Vec<String> = (0..3)
                .map(|link| {
                    let f: f64 = theirs
                        .contacts
                        .iter()
                        .filter(|c| c.finger == i && c.link == link)
                        .map(|c| c.force)
                        .sum();
                    format!("{:.3}/{f:.3}", ours.contacts[link].map_or(0.0, |c| c.force))
                })
                .collect();
            table += &format!(
                "\nfinger {i}: q {:.2?} vs MuJoCo {:.2?} (°); link forces (N, asmplan/MuJoCo) {forces:?}",
                ours.q.map(f64::to_degrees),
                q.map(f64::to_degrees)
            );
        }
        for (i, (ours, q)) in out.fingers.iter().zip(&theirs.q).enumerate() {
            for (k, (a, b)) in ours.q.iter().zip(q).enumerate() {
                let gap = (a - b).abs().to_degrees();
                assert!(gap < 15.0, "{name} q{}: {gap:.2}° apart{table}", k + 2);
            }
            for link in 0..3 {
                let force: f64 = theirs
                    .contacts
                    .iter()
                    .filter(|c| c.finger == i && c.link == link)
                    .map(|c| c.force)
                    .sum();
                match ours.contacts[link] {
                    None => assert!(force < 1e-3, "{name} finger {i} link {link}{table}"),
                    Some(c) => {
                        let ratio = force / c.force;
                        assert!(
                            (0.2..5.0).contains(&ratio),
                            "{name} finger {i} link {link}{table}"
                        );
                    }
                }
            }
        }
        // The palm: the same total push, and the object held where asmplan's is.
        let ours_palm: f64 = out.palm.iter().map(|c| c.force).sum();
        let their_palm: f64 = theirs.palm.iter().map(|c| c.force).sum();
        table += &format!("\npalm: {ours_palm:.3}/{their_palm:.3} N (asmplan/MuJoCo)");
        if hand.free {
            assert!(
                (0.2..5.0).contains(&(their_palm / ours_palm)),
                "{name}: the palm's push{table}"
            );
            let moved = (0..3)
                .map(|k| (theirs.centre[k] - centre[k]).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!(
                moved < 3e-3,
                "{name}: MuJoCo's object moved {moved} m{table}"
            );
        } else {
            assert!(
                theirs.palm.is_empty() && out.palm.is_empty(),
                "{name}{table}"
            );
        }
        let palm = theirs
            .palm
            .iter()
            .map(|c| (c.point, [0.0, 0.0, 1.0], c.force));
        let contacts: Vec<Contact<3>> = theirs
            .contacts
            .iter()
            .map(|c| (c.point, c.normal, c.force))
            .chain(palm)
            .filter(|c| c.2 > 0.0)
            .map(|(point, normal, force)| Contact {
                point,
                normal,
                mu: hand.law.mu,
                max_normal_force: force,
            })
            .collect();
        let w = spatial_wrenches(&contacts, theirs.centre, hand.torque_length);
        let m = hand.body.mass;
        let weight = [0, 1, 2, 3, 4, 5].map(|k| if k < 3 { m * hand.gravity[k] } else { 0.0 });
        let v = &out.verdict;
        let e = epsilon(&w).unwrap();
        assert_eq!(
            e > 0.0,
            v.force_closure,
            "{name}: MuJoCo's ε {e}, ours {}",
            v.epsilon
        );
        assert_eq!(holds(&w, weight).unwrap(), v.weight_held, "{name}");
        assert!(
            (0.2..5.0).contains(&(e / v.epsilon)),
            "{name}: MuJoCo's ε {e}, ours {}",
            v.epsilon
        );
    }
}
