//! `asmplan locate` on generated scenes: every present part found where the truth says,
//! absent parts reported missing with exit 3, world coordinates through a calibration,
//! and the errors of bad templates.

use asmplan::vision::scene::{generate, Generated, SceneSpec};
use serde::Deserialize;

use crate::harness::{asmplan, Dir};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Match {
    x: f64,
    y: f64,
    angle_deg: f64,
    scale: f64,
    score: f64,
    x_mm: Option<f64>,
    y_mm: Option<f64>,
    angle_world_deg: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Part {
    name: String,
    found: bool,
    matches: Vec<Match>,
    best_score: f64,
    template: [usize; 2],
    #[serde(default)]
    #[allow(dead_code)]
    suppressed: usize,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Parts {
    schema: String,
    scene: [usize; 2],
    threshold: f64,
    levels: usize,
    scales: [f64; 2],
    parts: Vec<Part>,
}

fn scene(dir: &Dir, seed: u64, hard: bool) -> Generated {
    save_scene(
        dir,
        &SceneSpec {
            width: 480,
            height: 360,
            parts: 4,
            sizes: [48, 72],
            absent: 1,
            hard,
            seed,
            ..SceneSpec::default()
        },
    )
}

/// Generates a scene and writes scene.png and templates/*.png into the folder.
pub fn save_scene(dir: &Dir, spec: &SceneSpec) -> Generated {
    let g = generate(spec);
    g.scene.save(dir.path("scene.png")).unwrap();
    std::fs::create_dir_all(dir.path("templates")).unwrap();
    for (name, t) in &g.templates {
        t.save(dir.path(&format!("templates/{name}.png"))).unwrap();
    }
    g
}

fn angle_error(a: f64, b: f64) -> f64 {
    ((a - b + 540.0).rem_euclid(360.0) - 180.0).abs()
}

fn run_locate(dir: &Dir, extra: &[&str]) -> (i32, Parts, String) {
    let mut args = vec!["locate", "scene.png", "--templates", "templates"];
    args.extend_from_slice(extra);
    let run = asmplan(&args, dir.tmp.path());
    let parts: Parts =
        serde_json::from_str(&run.stdout).unwrap_or_else(|e| panic!("{e}: {}", run.stderr));
    (run.code, parts, run.stderr)
}

#[test]
fn every_present_part_is_found_and_the_absent_one_is_missing() {
    let (mut worst_present, mut best_absent) = (f64::MAX, f64::MIN);
    for (seed, hard) in [(41, false), (42, false), (43, true)] {
        let dir = Dir::new();
        let g = scene(&dir, seed, hard);
        let (code, doc, stderr) = run_locate(&dir, &[]);
        assert_eq!(doc.schema, "asmplan/locate/v1");
        assert_eq!(
            (doc.scene, doc.levels, doc.scales, doc.threshold),
            ([480, 360], 4, [0.8, 1.25], 725.0)
        );
        assert_eq!(code, 3, "part1 is absent: {stderr}");
        assert!(stderr.contains("No match found: part1"), "{stderr}");
        for (p, t) in doc.parts.iter().zip(&g.truth) {
            assert_eq!(p.name, t.name);
            if !t.present {
                assert!(!p.found && p.matches.is_empty(), "seed {seed}: {p:?}");
                best_absent = best_absent.max(p.best_score);
                continue;
            }
            assert!(
                p.found,
                "seed {seed}: {} not found ({})",
                p.name, p.best_score
            );
            let m = &p.matches[0];
            worst_present = worst_present.min(m.score);
            let (dp, da, ds) = (
                (m.x - t.x).hypot(m.y - t.y),
                angle_error(m.angle_deg, t.angle_deg),
                m.scale / t.scale - 1.0,
            );
            let (max_dp, max_da) = if hard { (1.0, 1.0) } else { (0.5, 1.0) };
            assert!(
                dp <= max_dp && da <= max_da && ds.abs() <= 0.03,
                "seed {seed} {}: {dp:.3} px, {da:.3}°, {ds:.4}",
                p.name
            );
            assert!(m.x_mm.is_none() && m.angle_world_deg.is_none());
        }
    }
    eprintln!("present parts scored ≥ {worst_present:.1}, absent parts' best ≤ {best_absent:.1}");
    assert!(best_absent < 725.0 && 725.0 < worst_present);
}

/// Two full-size scenes that each had one part outside the bars: seed 23's part5
/// (67 × 103 px) was 13.4 px across on the coarse plane the search chose for it, and
/// converged 16 px off at 651; hard seed 24's part8 stopped 0.52 px off, at the clamp
/// of its sub-pixel fit.
#[test]
fn full_size_scenes_that_had_a_part_off_are_within_the_bars() {
    for (seed, hard) in [(23, false), (24, true)] {
        let dir = Dir::new();
        let g = save_scene(
            &dir,
            &SceneSpec {
                seed,
                hard,
                ..SceneSpec::default()
            },
        );
        let (_, doc, stderr) = run_locate(&dir, &[]);
        for (p, t) in doc.parts.iter().zip(&g.truth) {
            assert_eq!(p.found, t.present, "seed {seed} {}: {stderr}", p.name);
            if let Some(m) = p.matches.first() {
                let dp = (m.x - t.x).hypot(m.y - t.y);
                let da = angle_error(m.angle_deg, t.angle_deg);
                assert!(
                    dp <= 0.5 && da <= 1.0,
                    "seed {seed} {}: {dp:.3} px, {da:.3}°",
                    p.name
                );
            }
        }
    }
}

#[test]
fn the_thread_count_does_not_change_parts_json() {
    // Templates and the coarse sweep of each run in parallel; both merge in order.
    let dir = Dir::new();
    scene(&dir, 44, false);
    let one = asmplan(
        &[
            "locate",
            "scene.png",
            "--templates",
            "templates",
            "--threads",
            "1",
        ],
        dir.tmp.path(),
    );
    let two = asmplan(
        &[
            "locate",
            "scene.png",
            "--templates",
            "templates",
            "--threads",
            "2",
        ],
        dir.tmp.path(),
    );
    assert_eq!((one.code, two.code), (3, 3), "{}", one.stderr);
    assert!(one.stdout.contains("\"found\": true"));
    assert_eq!(one.stdout, two.stdout);
}

#[test]
fn a_calibration_adds_world_coordinates_and_the_text_is_table_4() {
    let dir = Dir::new();
    scene(&dir, 44, false);
    let pts = "[[point]]\npixel = [0, 0]\nworld = [0, 0]\n[[point]]\npixel = [480, 0]\nworld = [240, 0]\n\
               [[point]]\npixel = [480, 360]\nworld = [240, -180]\n[[point]]\npixel = [0, 360]\nworld = [0, -180]\n";
    dir.write("points.toml", pts);
    let run = asmplan(
        &["calibrate", "points.toml", "-o", "calib.json"],
        dir.tmp.path(),
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    let (_, doc, _) = run_locate(&dir, &["--calibration", "calib.json", "--threshold", "500"]);
    for p in doc.parts.iter().filter(|p| p.found) {
        let m = &p.matches[0];
        // Half scale, y flipped: angles as seen in the image are the world's.
        assert!(
            (m.x_mm.unwrap() - m.x / 2.0).abs() < 1e-6
                && (m.y_mm.unwrap() + m.y / 2.0).abs() < 1e-6
        );
        assert!(angle_error(m.angle_world_deg.unwrap(), m.angle_deg) < 1e-6);
        assert_eq!(p.template.len(), 2);
    }
    let run = asmplan(
        &[
            "locate",
            "scene.png",
            "--template",
            "bracket=templates/part2.png",
            "--format",
            "text",
            "--overlay",
            "found.png",
        ],
        dir.tmp.path(),
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    let lines: Vec<&str> = run.stdout.lines().collect();
    assert!(
        lines[0].starts_with("part ") && lines[1].starts_with("bracket "),
        "{}",
        run.stdout
    );
    assert_eq!(&std::fs::read(dir.path("found.png")).unwrap()[1..4], b"PNG");
    // The overlay: the scene where nothing is drawn, the part's colour (red, the first
    // part's) on the ring around the found centre.
    let json = asmplan(
        &[
            "locate",
            "scene.png",
            "--template",
            "bracket=templates/part2.png",
        ],
        dir.tmp.path(),
    );
    let doc: Parts = serde_json::from_str(&json.stdout).unwrap();
    let m = &doc.parts[0].matches[0];
    let found = image::open(dir.path("found.png")).unwrap().to_rgba8();
    let scene = image::open(dir.path("scene.png")).unwrap().to_rgba8();
    assert_eq!(found.dimensions(), scene.dimensions());
    let ring = found
        .get_pixel(m.x.round() as u32 + 4, m.y.round() as u32)
        .0;
    assert!(ring[0] > 200 && ring[1] < 90 && ring[2] < 90, "{ring:?}");
    let far = |x: u32, y: u32| ((x as f64 - m.x).hypot(y as f64 - m.y)) > 120.0;
    let same = found
        .enumerate_pixels()
        .filter(|(x, y, _)| far(*x, *y) && *y > 40)
        .all(|(x, y, p)| p == scene.get_pixel(x, y));
    assert!(same, "the overlay changed pixels far from the match");
    // As SVG: the scene embedded under the vectors and the label.
    let with_overlay = |overlay: &str, out: &str| {
        asmplan(
            &[
                "locate",
                "scene.png",
                "--template",
                "bracket=templates/part2.png",
                "--overlay",
                overlay,
                "-o",
                out,
            ],
            dir.tmp.path(),
        )
    };
    let run = with_overlay("found.svg", "p.json");
    assert_eq!(run.code, 0, "{}", run.stderr);
    let svg = std::fs::read_to_string(dir.path("found.svg")).unwrap();
    assert!(svg.contains("<image width=\"480\" height=\"360\" href=\"data:image/png;base64,"));
    assert!(
        svg.contains(&format!(
            ">bracket {:.1}° {:.0}</text>",
            m.angle_deg, m.score
        )),
        "{svg}"
    );
    // Another extension: an error before anything is written.
    let run = with_overlay("found.gif", "q.json");
    assert_eq!(run.code, 1);
    assert!(
        run.stderr
            .contains("found.gif: the file must end in .png or .svg"),
        "{}",
        run.stderr
    );
    assert!(!dir.path("q.json").exists() && !dir.path("found.gif").exists());
}

#[test]
fn bad_templates_are_clear_errors() {
    let dir = Dir::new();
    scene(&dir, 45, false);
    std::fs::create_dir_all(dir.path("empty")).unwrap();
    let run = asmplan(
        &["locate", "scene.png", "--templates", "empty"],
        dir.tmp.path(),
    );
    assert_eq!(run.code, 1);
    assert!(
        run.stderr
            .contains("empty: no .png templates in the folder"),
        "{}",
        run.stderr
    );
    // A template as large as the scene is allowed: it fits at one place, the centre.
    let run = asmplan(
        &["locate", "scene.png", "--template", "whole=scene.png"],
        dir.tmp.path(),
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    let doc: Parts = serde_json::from_str(&run.stdout).unwrap();
    let m = &doc.parts[0].matches[0];
    assert!(
        (m.x - 239.5).abs() <= 0.5 && (m.y - 179.5).abs() <= 0.5,
        "{m:?}"
    );
    image::RgbaImage::new(500, 20)
        .save(dir.path("wide.png"))
        .unwrap();
    let run = asmplan(
        &["locate", "scene.png", "--template", "wide=wide.png"],
        dir.tmp.path(),
    );
    assert_eq!(run.code, 1);
    assert!(
        run.stderr
            .contains("scene.png: template wide (500×20) is larger than the image (480×360)"),
        "{}",
        run.stderr
    );
    let run = asmplan(&["locate", "scene.png"], dir.tmp.path());
    assert_eq!(run.code, 1);
    assert!(
        run.stderr
            .contains("no templates: give --templates DIR or --template NAME=FILE"),
        "{}",
        run.stderr
    );
    let run = asmplan(
        &[
            "locate",
            "scene.png",
            "--templates",
            "templates",
            "--scales",
            "1.2,0.9",
        ],
        dir.tmp.path(),
    );
    assert_eq!(run.code, 2, "{}", run.stderr);
}

#[test]
fn max_matches_finds_every_instance() {
    let dir = Dir::new();
    let g = save_scene(
        &dir,
        &SceneSpec {
            width: 480,
            height: 360,
            parts: 3,
            sizes: [48, 64],
            absent: 1,
            copies: 2,
            seed: 46,
            ..SceneSpec::default()
        },
    );
    let (_, one, _) = run_locate(&dir, &[]);
    let (_, two, _) = run_locate(&dir, &["--max-matches", "2"]);
    for (p1, p2) in one
        .parts
        .iter()
        .zip(&two.parts)
        .filter(|(p, _)| p.name != "part1")
    {
        assert_eq!(p1.matches.len(), 1, "{}", p1.name);
        assert_eq!(p2.matches.len(), 2, "{}: {:?}", p2.name, p2.matches);
        // Each instance of the truth has one of the two matches on it, best first.
        for t in g.truth.iter().filter(|t| t.name == p2.name) {
            assert!(
                p2.matches.iter().any(|m| (m.x - t.x).hypot(m.y - t.y) < 1.0
                    && angle_error(m.angle_deg, t.angle_deg) < 1.0),
                "{}: no match at ({:.1}, {:.1}): {:?}",
                t.name,
                t.x,
                t.y,
                p2.matches
            );
        }
        assert!(p2.matches[0].score >= p2.matches[1].score);
    }
}
