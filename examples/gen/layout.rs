//! One bin and one jig for any product, inside the MH5's reach in the default cell:
//! each component's pieces on a grid in the bin at fixed angles, each with its place on
//! the jig. Shared by examples/robot_objective.rs and benches/robot.rs, so that a
//! program of any sequence can be bound without a camera.

use asmplan::bind::{FixtureDoc, Place, FIXTURE_SCHEMA};
use asmplan::product::Product;
use asmplan::vision::locate::{MatchDoc, PartDoc, PartsDoc, SCHEMA as PARTS_SCHEMA};

/// One bin and one jig for every sequence of the product.
pub fn bin_and_jig(product: &Product) -> (PartsDoc, FixtureDoc) {
    let mut parts = Vec::new();
    let mut places = Vec::new();
    let mut k = 0usize;
    for c in &product.components {
        let mut matches = Vec::new();
        for piece in 0..c.count.max(1) as usize {
            // The bin: x 400–580 mm, y −140–140 mm, in a 5 × 6 grid.
            let (col, row) = (k % 5, k / 5);
            let x = 400.0 + 45.0 * col as f64;
            let y = -140.0 + 56.0 * (row % 6) as f64;
            let angle = (37.0 * k as f64) % 360.0;
            matches.push(MatchDoc {
                x: 0.0,
                y: 0.0,
                angle_deg: angle,
                scale: 1.0,
                score: 950.0,
                x_mm: Some(x),
                y_mm: Some(y),
                angle_world_deg: Some(angle),
            });
            // The jig: around (470, 240) mm.
            places.push(Place {
                part: c.name.clone(),
                x_mm: 440.0 + 15.0 * (k % 5) as f64,
                y_mm: 200.0 + 20.0 * ((k / 5) % 4) as f64 + 5.0 * piece as f64,
                angle_deg: 0.0,
            });
            k += 1;
        }
        parts.push(PartDoc {
            name: c.name.clone(),
            found: true,
            matches,
            best_score: 950.0,
            template: [40, 40],
            suppressed: 0,
        });
    }
    (
        PartsDoc {
            schema: PARTS_SCHEMA.into(),
            scene: [1296, 966],
            threshold: 700.0,
            levels: 3,
            scales: [1.0, 1.0],
            parts,
        },
        FixtureDoc {
            schema: FIXTURE_SCHEMA.into(),
            name: String::new(),
            places,
        },
    )
}
