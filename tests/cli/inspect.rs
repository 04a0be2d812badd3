//! `asmplan inspect`: a correct stage continues, a stage with a part left out stops the
//! assembly with exit 3; bad images are clear errors.

use asmplan::vision::scene::{generate, SceneSpec};
use serde::Deserialize;

use crate::harness::{asmplan, Dir};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Inspection {
    schema: String,
    score: f64,
    region_score: f64,
    worst_tile: [usize; 4],
    threshold: f64,
    shift: [i64; 2],
    roi: [usize; 4],
    verdict: String,
    message: String,
}

fn scenes(dir: &Dir) -> (String, String, String) {
    let spec = |absent| SceneSpec {
        width: 480,
        height: 360,
        parts: 4,
        sizes: [50, 80],
        absent,
        seed: 21,
        ..SceneSpec::default()
    };
    let save = |name: &str, absent: usize| {
        let p = dir.path(name);
        generate(&spec(absent))
            .scene
            .save(&p)
            .expect("saving a scene");
        p.to_str().unwrap().to_string()
    };
    (
        save("ref.png", 1),
        save("same.png", 1),
        save("missing.png", 2),
    )
}

#[test]
fn a_correct_stage_continues_and_a_missing_part_stops() {
    let dir = Dir::new();
    let (reference, same, missing) = scenes(&dir);
    let run = asmplan(
        &[
            "inspect",
            &same,
            "--reference",
            &reference,
            "--format",
            "text",
        ],
        dir.tmp.path(),
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(
        run.stdout.starts_with("Continue assembly (worst tile "),
        "{}",
        run.stdout
    );
    let run = asmplan(
        &[
            "inspect",
            &same,
            "--reference",
            &reference,
            "--format",
            "json",
        ],
        dir.tmp.path(),
    );
    let r: Inspection = serde_json::from_str(&run.stdout).unwrap();
    assert_eq!(
        (r.shift, r.roi, r.verdict.as_str()),
        ([0, 0], [0, 0, 480, 360], "continue")
    );
    assert!(r.score > 990.0, "the same image: {}", r.score);
    let run = asmplan(
        &[
            "inspect",
            &missing,
            "--reference",
            &reference,
            "--format",
            "json",
        ],
        dir.tmp.path(),
    );
    assert_eq!(run.code, 3, "{}", run.stderr);
    let r: Inspection = serde_json::from_str(&run.stdout).unwrap();
    assert_eq!(r.schema, "asmplan/inspect/v1");
    assert_eq!(
        (r.verdict.as_str(), r.message.as_str()),
        ("part_missing", "Part missing, stop assembly")
    );
    assert!(r.score < r.threshold && r.region_score > r.score);
    assert!(r.worst_tile[2] > 0);
    assert!(
        run.stderr
            .contains("Part missing, stop assembly (worst tile"),
        "{}",
        run.stderr
    );
}

/// Runs `asmplan inspect STAGE --reference REF [extra]` and checks the exit code and
/// that stderr says `needle`.
fn fails(dir: &Dir, stage: &str, reference: &str, extra: &[&str], code: i32, needle: &str) {
    let mut args = vec!["inspect", stage, "--reference", reference];
    args.extend_from_slice(extra);
    let run = asmplan(&args, dir.tmp.path());
    assert_eq!(run.code, code, "{}", run.stderr);
    assert!(run.stderr.contains(needle), "{}", run.stderr);
}

#[test]
fn bad_images_are_clear_errors() {
    let dir = Dir::new();
    let (reference, _, _) = scenes(&dir);
    let text = dir.write("notes.png", "not an image at all");
    fails(
        &dir,
        text.to_str().unwrap(),
        &reference,
        &[],
        1,
        "notes.png: not an image (PNG expected)",
    );
    // A PNG cut in half.
    let bytes = std::fs::read(&reference).unwrap();
    let cut = dir.path("cut.png");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    fails(
        &dir,
        cut.to_str().unwrap(),
        &reference,
        &[],
        1,
        "cut.png: the image is truncated or corrupt",
    );
    // A header that claims 50000 × 50000: refused before decoding.
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut ihdr = b"IHDR".to_vec();
    ihdr.extend_from_slice(&50_000u32.to_be_bytes());
    ihdr.extend_from_slice(&50_000u32.to_be_bytes());
    ihdr.extend_from_slice(&[8, 2, 0, 0, 0]);
    png.extend_from_slice(&13u32.to_be_bytes());
    png.extend_from_slice(&ihdr);
    png.extend_from_slice(&crc32(&ihdr).to_be_bytes());
    // An empty IDAT and IEND: the header is all a reader needs to see.
    for chunk in [&b"IDAT"[..], &b"IEND"[..]] {
        png.extend_from_slice(&0u32.to_be_bytes());
        png.extend_from_slice(chunk);
        png.extend_from_slice(&crc32(chunk).to_be_bytes());
    }
    let huge = dir.path("huge.png");
    std::fs::write(&huge, &png).unwrap();
    fails(
        &dir,
        huge.to_str().unwrap(),
        &reference,
        &[],
        1,
        "huge.png: 50000×50000 is larger than asmplan reads",
    );
    fails(
        &dir,
        &reference,
        &reference,
        &["--roi", "470,0,50,50"],
        1,
        "--roi 470,0,50,50 does not fit the 480×360 images",
    );
    fails(
        &dir,
        &reference,
        &reference,
        &["--roi", "1,2,3"],
        2,
        "X,Y,W,H",
    );
}

/// CRC-32 (PNG's), bit by bit.
fn crc32(data: &[u8]) -> u32 {
    let mut c = 0xffff_ffffu32;
    for &b in data {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xedb8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}
