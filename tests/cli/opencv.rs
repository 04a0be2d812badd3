//! asmplan's NCC against OpenCV's TM_CCOEFF_NORMED (tests/reference/ncc_opencv.py, the
//! opencv-python-headless package) on the same value planes: an upright template cut
//! from a generated scene, and a rotated, scaled rendering with its mask. Where python3
//! cannot import cv2 the test says so loudly and skips; with ASMPLAN_REQUIRE_REFERENCE=1
//! (set by .ci/run) that is a failure.

use std::path::Path;
use std::process::Command;

use asmplan::vision::ncc::{as_template, ncc_map, render, Rendered, Sums};
use asmplan::vision::scene::{generate, SceneSpec};
use asmplan::vision::value::{value_plane, Plane};
use image::DynamicImage;

use crate::harness::Dir;

fn have_opencv() -> bool {
    crate::harness::python_has(
        "cv2, numpy",
        "the OpenCV NCC comparison",
        "opencv-python-headless",
    )
}

fn write_f32(path: &Path, data: &[f32]) {
    let bytes: Vec<u8> = data.iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(path, bytes).expect("writing a plane");
}

/// OpenCV's score map for the rendering's values (and mask) over the scene.
fn opencv_map(dir: &Dir, scene: &Plane, r: &Rendered, values: &[f32], masked: bool) -> Vec<f32> {
    let script = format!(
        "{}/tests/reference/ncc_opencv.py",
        env!("CARGO_MANIFEST_DIR")
    );
    write_f32(&dir.path("scene.f32"), &scene.data);
    write_f32(&dir.path("tpl.f32"), values);
    let mask: Vec<f32> = (0..r.width * r.height)
        .map(|k| {
            let (x, y) = (k % r.width, k / r.width);
            let on = r
                .runs
                .iter()
                .any(|&(ry, a, b)| ry == y && (a..b).contains(&x));
            if on {
                1.0
            } else {
                0.0
            }
        })
        .collect();
    write_f32(&dir.path("mask.f32"), &mask);
    let (w, h, tw, th) = (
        scene.width.to_string(),
        scene.height.to_string(),
        r.width.to_string(),
        r.height.to_string(),
    );
    let mask_arg = if masked {
        dir.path("mask.f32").to_str().unwrap().to_string()
    } else {
        "-".into()
    };
    let out = Command::new("python3")
        .args([
            script.as_str(),
            dir.path("scene.f32").to_str().unwrap(),
            &w,
            &h,
            dir.path("tpl.f32").to_str().unwrap(),
            &tw,
            &th,
            &mask_arg,
            dir.path("out.f32").to_str().unwrap(),
        ])
        .output()
        .expect("running the OpenCV reference");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::read(dir.path("out.f32"))
        .unwrap()
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

fn compare(ours: &[f32], theirs: &[f32]) -> f64 {
    assert_eq!(ours.len(), theirs.len());
    ours.iter()
        .zip(theirs)
        .filter(|(_, t)| t.is_finite())
        .map(|(a, b)| f64::from((a - b).abs()))
        .fold(0.0, f64::max)
}

#[test]
fn ncc_equals_opencv_tm_ccoeff_normed() {
    if !have_opencv() {
        return;
    }
    let dir = Dir::new();
    let g = generate(&SceneSpec {
        width: 220,
        height: 160,
        parts: 2,
        sizes: [40, 60],
        absent: 0,
        seed: 31,
        ..SceneSpec::default()
    });
    let scene = value_plane(&DynamicImage::ImageRgba8(g.scene)).0;
    let sums = Sums::new(&scene);
    // An upright template cut from the scene, around the first part.
    let t = &g.truth[0];
    let (x0, y0) = (t.x as usize - 20, t.y as usize - 15);
    let mut cut = Plane::new(40, 30);
    for r in 0..30 {
        cut.data[r * 40..(r + 1) * 40].copy_from_slice(&scene.row(y0 + r)[x0..x0 + 40]);
    }
    let r = as_template(&cut).unwrap();
    let ours = ncc_map(&r, &scene, &sums, 0..220 - 40 + 1, 0..160 - 30 + 1);
    let theirs = opencv_map(&dir, &scene, &r, &cut.data, false);
    let d = compare(&ours, &theirs);
    eprintln!("upright template: largest |asmplan − OpenCV| = {d:.2e}");
    assert!(d < 1e-3, "upright: largest difference {d}");
    // The part's own template, rotated and scaled, with its mask.
    let (tv, tm) = value_plane(&DynamicImage::ImageRgba8(g.templates[1].1.clone()));
    let centre = [
        (tv.width as f64 - 1.0) / 2.0,
        (tv.height as f64 - 1.0) / 2.0,
    ];
    let r = render(&tv, tm.as_ref(), centre, 0.6, 0.9).unwrap();
    // The rendering holds T′ = T − mean on the mask; OpenCV removes the mean itself,
    // so it gets T′ as the template and the same mask.
    let (nx, ny) = (220 - r.width + 1, 160 - r.height + 1);
    let ours = ncc_map(&r, &scene, &sums, 0..nx, 0..ny);
    let theirs = opencv_map(&dir, &scene, &r, &r.t, true);
    let d = compare(&ours, &theirs);
    eprintln!("rotated template with mask: largest |asmplan − OpenCV| = {d:.2e}");
    assert!(d < 1e-3, "rotated with mask: largest difference {d}");
}
