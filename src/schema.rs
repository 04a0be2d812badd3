//! JSON Schemas of every document asmplan reads or writes, generated from the Rust
//! types that read and write them, so that a schema cannot drift from the code.
//! The checked-in copies under docs/schema/ are compared with these by a test.
//!
//! The TOML inputs have schemas too (a TOML file is a JSON document in another
//! syntax; editors such as Taplo check TOML against a JSON Schema). Where a reader
//! checks more than a type can say (ids that exist, a finite number in a range), the
//! schema gives the type and docs/formats.md the rule.

use schemars::schema::RootSchema;
use schemars::{schema_for, JsonSchema};

/// grasp.json is one of two documents, by what the file simulated.
#[derive(JsonSchema)]
#[serde(untagged)]
#[allow(dead_code, clippy::large_enum_variant)] // a type for its schema only
enum GraspDoc {
    Finger(crate::gripper::document::FingerDoc),
    Hand(crate::gripper::document::HandDoc),
}

/// finger.toml or gripper.toml: a file with a [hand] table is a gripper.
#[derive(JsonSchema)]
#[serde(untagged)]
#[allow(dead_code, clippy::large_enum_variant)] // a type for its schema only
enum GripperInput {
    Finger(crate::gripper::config::RawFile),
    Hand(crate::gripper::hand_config::RawGripper),
}

/// One document: the name `asmplan schema NAME` takes, the file it is usually in, and
/// its schema.
pub struct Document {
    pub name: &'static str,
    pub file: &'static str,
    pub what: &'static str,
    pub schema: fn() -> RootSchema,
}

/// Every document, inputs first, in the order of the chain.
pub const DOCUMENTS: &[Document] = &[
    Document {
        name: "product",
        file: "product.toml",
        what: "a product: its components, precedence and stability (input of sequence)",
        schema: || schema_for!(crate::product::RawProduct),
    },
    Document {
        name: "sequence",
        file: "seq.json",
        what: "the assembly sequence and how it was found (output of sequence)",
        schema: || schema_for!(crate::sequence::document::SequenceDoc),
    },
    Document {
        name: "taskplan",
        file: "plan.json",
        what: "the task plan, step by step (output of taskplan)",
        schema: || schema_for!(crate::taskplan::PlanDoc),
    },
    Document {
        name: "points",
        file: "points.toml",
        what: "calibration marks: pixel and world position (input of calibrate)",
        schema: || schema_for!(crate::vision::calibrate::RawPoints),
    },
    Document {
        name: "calibrate",
        file: "calib.json",
        what: "the pixel-to-world homography and its residuals (output of calibrate)",
        schema: || schema_for!(crate::vision::calibrate::Calibration),
    },
    Document {
        name: "locate",
        file: "parts.json",
        what: "every part found in a bin image (output of locate)",
        schema: || schema_for!(crate::vision::locate::PartsDoc),
    },
    Document {
        name: "scene-truth",
        file: "scene-truth.json",
        what: "where the generator put each part of a synthetic scene (demo, make_scene)",
        schema: || schema_for!(crate::vision::scene::TruthDoc),
    },
    Document {
        name: "inspect",
        file: "inspect.json",
        what: "the verdict on one assembly stage (output of inspect)",
        schema: || schema_for!(crate::vision::inspect::Inspection),
    },
    Document {
        name: "fixture",
        file: "fixture.json",
        what: "each part's place on the assembly jig (input of bind)",
        schema: || schema_for!(crate::bind::FixtureDoc),
    },
    Document {
        name: "program",
        file: "program.json",
        what: "the robot program (output of bind)",
        schema: || schema_for!(crate::bind::ProgramDoc),
    },
    Document {
        name: "cell",
        file: "cell.toml",
        what: "the robot cell: base, table, tools and rack, heights, speeds, step times (input of robot)",
        schema: || schema_for!(crate::robot::cell::RawCell),
    },
    Document {
        name: "robot",
        file: "robot.json",
        what: "the program on the arm: waypoints, joint angles, cycle time (output of robot)",
        schema: || schema_for!(crate::robot::document::RobotDoc),
    },
    Document {
        name: "gripper",
        file: "finger.toml, gripper.toml",
        what: "one finger, or a hand of three, and the object (input of grasp)",
        schema: || schema_for!(GripperInput),
    },
    Document {
        name: "grasp",
        file: "grasp.json",
        what: "the simulated grasp of a finger or a hand (output of grasp)",
        schema: || schema_for!(GraspDoc),
    },
    Document {
        name: "grasp-sweep",
        file: "sweep.json",
        what: "which points of a parameter grid grasp (output of grasp --sweep)",
        schema: || schema_for!(crate::gripper::sweep::SweepDoc),
    },
];

/// The document called `name`.
pub fn find(name: &str) -> Option<&'static Document> {
    DOCUMENTS.iter().find(|d| d.name == name)
}

/// The schema of `doc` as the pretty JSON checked in under docs/schema/, titled with
/// the file name and described by what it holds.
pub fn render(doc: &Document) -> String {
    let mut schema = (doc.schema)();
    let meta = schema.schema.metadata();
    meta.title = Some(doc.file.to_string());
    meta.description = Some(format!("asmplan: {}", doc.what));
    let mut text = serde_json::to_string_pretty(&schema).unwrap_or_default();
    text.push('\n');
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The checked-in schemas are the ones the types give. After changing a document's
    /// type, regenerate with `asmplan schema NAME > docs/schema/NAME.schema.json`.
    #[test]
    fn checked_in_schemas_match_the_types() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/schema");
        let mut stale = Vec::new();
        for d in DOCUMENTS {
            let path = dir.join(format!("{}.schema.json", d.name));
            let on_disk = std::fs::read_to_string(&path).unwrap_or_default();
            if on_disk != render(d) {
                stale.push(d.name);
            }
        }
        assert!(
            stale.is_empty(),
            "docs/schema/ differs from the types for {stale:?}: run `asmplan schema NAME > docs/schema/NAME.schema.json`"
        );
        let files = std::fs::read_dir(&dir).unwrap().count();
        assert_eq!(
            files,
            DOCUMENTS.len(),
            "docs/schema/ has a file for no document"
        );
    }

    #[test]
    fn every_document_has_a_distinct_name_and_a_schema_with_properties() {
        let mut names: Vec<_> = DOCUMENTS.iter().map(|d| d.name).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), DOCUMENTS.len());
        for d in DOCUMENTS {
            let text = render(d);
            assert!(
                text.contains("\"properties\""),
                "{}: no properties in {text}",
                d.name
            );
        }
    }
}
