//! `locate` on a full generated bin scene: 1296 × 966, eight templates of 60–120 px, all
//! rotations, scales 0.8–1.25 — the paper's camera and the OpenCV comparison
//! case (the bar is under 300 ms wall on 2 cores; benches/compare-opencv.sh times the
//! same method written with OpenCV).

use criterion::{criterion_group, criterion_main, Criterion};
use image::DynamicImage;

use asmplan::vision::locate::{locate, NamedTemplate, DEFAULT_THRESHOLD};
use asmplan::vision::scene::{generate, SceneSpec};
use asmplan::vision::search::Config;
use asmplan::vision::value::value_plane;

fn bench_locate(c: &mut Criterion) {
    let g = generate(&SceneSpec {
        seed: 3,
        ..SceneSpec::default()
    });
    let scene = value_plane(&DynamicImage::ImageRgba8(g.scene.clone())).0;
    let templates: Vec<NamedTemplate> = g
        .templates
        .iter()
        .map(|(name, t)| NamedTemplate::from_image(name, &DynamicImage::ImageRgba8(t.clone())))
        .collect();
    let cfg = Config::default();
    let mut group = c.benchmark_group("locate");
    group.sample_size(10);
    group.bench_function("scene-1296x966-8-templates", |b| {
        b.iter(|| {
            let doc =
                locate(&scene, &templates, &cfg, DEFAULT_THRESHOLD, None).expect("locate runs");
            assert_eq!(doc.parts.iter().filter(|p| p.found).count(), 6);
            doc
        })
    });
    group.finish();
}

criterion_group!(benches, bench_locate);
criterion_main!(benches);
