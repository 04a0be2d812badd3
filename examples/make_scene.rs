//! Writes a synthetic bin scene (1296 × 966 by default), its part templates and the
//! truth, for trying the vision stage by hand:
//!
//! `cargo run --release --example make_scene -- OUT_DIR [SEED] [--hard] [--absent N]`
//!
//! The same seed with a larger `--absent` gives the same scene with more parts left
//! out (the first N parts are the absent ones): a stage with a part missing, for
//! `asmplan inspect`.
//!
//! OUT_DIR/scene.png, OUT_DIR/templates/partN.png (the shape in alpha) and
//! OUT_DIR/truth.json (scene-truth: name, present, x, y, angle_deg, scale per part).

use std::path::PathBuf;

use asmplan::vision::scene::{generate, SceneSpec, TruthDoc};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = PathBuf::from(
        args.first()
            .ok_or("usage: make_scene OUT_DIR [SEED] [--hard]")?,
    );
    let seed = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(1);
    let hard = args.iter().any(|a| a == "--hard");
    let absent = args
        .iter()
        .position(|a| a == "--absent")
        .and_then(|i| args.get(i + 1))
        .map(|n| n.parse())
        .transpose()?
        .unwrap_or(2);
    let g = generate(&SceneSpec {
        seed,
        hard,
        absent,
        ..SceneSpec::default()
    });
    std::fs::create_dir_all(out.join("templates"))?;
    g.scene.save(out.join("scene.png"))?;
    for (name, t) in &g.templates {
        t.save(out.join("templates").join(format!("{name}.png")))?;
    }
    let truth = TruthDoc::new(g.scene.width(), g.scene.height(), g.truth.clone());
    let mut text = serde_json::to_string_pretty(&truth)?;
    text.push('\n');
    std::fs::write(out.join("truth.json"), text)?;
    println!("wrote {}", out.display());
    Ok(())
}
