//! The task-level plan (section 3.2, Fig. 5, 6, 8): a product and its
//! assembly sequence become CLIPS facts, the knowledge base taskplan.clp
//! (embedded, an ordinary CLIPS 6.30 program) runs on them, and the lines
//! it prints, with the `step` facts it asserts, become plan.json.

use serde::{Deserialize, Serialize};

use crate::product::{Kind, Product, Requirement};
use crate::rules::{BufferIo, Engine, Limits, RuleError, Value};

/// The default knowledge base.
pub const KNOWLEDGE_BASE: &str = include_str!("taskplan.clp");

/// The schema tag of plan.json.
pub const SCHEMA: &str = "asmplan/taskplan/v1";

/// plan.json: the product and sequence it was planned for, the steps in
/// order, and the text the knowledge base printed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PlanDoc {
    pub schema: String,
    pub product: Product,
    pub sequence: Vec<u32>,
    pub steps: Vec<Step>,
    pub text: String,
}

crate::vocabulary! {
    /// What one step of the plan does: the actions the knowledge base's `step` facts
    /// name (a rule file given with `--rules` must use these words too, since `bind`
    /// turns each into a robot instruction).
    pub enum Action("action") {
        Block = "block",
        TakeTool = "take_tool",
        ReturnTool = "return_tool",
        TakeScrewdriver = "take_screwdriver",
        ReturnScrewdriver = "return_screwdriver",
        Reorient = "reorient",
        Locate = "locate",
        Pick = "pick",
        LocatePlace = "locate_place",
        Place = "place",
        Screw = "screw",
        Operator = "operator",
        Confirm = "confirm",
        Repeat = "repeat",
        Done = "done",
    }
}

/// One printed line of the plan: the block (one per component, Fig. 8),
/// the component id (0 for the closing steps), what the robot or operator
/// does, and the line itself.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Step {
    pub block: i64,
    pub component: i64,
    pub action: Action,
    pub text: String,
}

/// The knowledge base's assembly method for a requirement: `manual` and `hybrid`
/// select the operator's steps, anything else the robot's.
pub fn method(requirement: Requirement) -> &'static str {
    match requirement {
        Requirement::Manual => "manual",
        Requirement::Hybrid => "hybrid",
        Requirement::None => "robotic",
    }
}

fn clp_string(s: &str) -> String {
    format!("\"{}\"", s.replace('\\', "\\\\").replace('"', "\\\""))
}

fn ids(list: &[u32]) -> String {
    list.iter()
        .map(u32::to_string)
        .collect::<Vec<_>>()
        .join(" ")
}

/// The deffacts that `taskplan` loads: one `component` and one
/// `assembly_method` per part, and the `sequence`.
///
/// No input can add a construct here: the product's name is written as an escaped
/// CLIPS string (and, in the leading comment, with its control characters blanked);
/// component names are CLIPS symbols, which validation guarantees
/// on every path (product.toml and seq.json) can hold no delimiter, quote or space;
/// everything else, requirements included, is a number or a word of a closed set.
pub fn facts_clp(product: &Product, sequence: &[u32]) -> String {
    let mut out = format!(
        ";;; facts for {} (asmplan taskplan --emit-facts)\n",
        product.name.replace(char::is_control, " ")
    );
    out.push_str(&format!(
        "(deffacts asmplan-product {}\n",
        clp_string(&product.name)
    ));
    for c in &product.components {
        let kind = match c.kind {
            Kind::Fastener => "fastener",
            Kind::FunctionalPart => "functional_part",
        };
        out.push_str(&format!(
            "   (component (id {}) (name {}) (kind {kind}) (count {}) (direction {}) (tool {}) (thread {}) (requirement {}) (after {}) (contacts {}))\n",
            c.id,
            c.name,
            c.count,
            c.direction.as_str(),
            c.tool,
            if c.thread { "TRUE" } else { "FALSE" },
            c.requirement.as_str(),
            ids(&c.after),
            ids(&c.contacts),
        ));
    }
    for c in &product.components {
        out.push_str(&format!(
            "   (assembly_method (component {}) (method {}))\n",
            c.id,
            method(c.requirement)
        ));
    }
    out.push_str(&format!("   (sequence (in_order_of {})))\n", ids(sequence)));
    out
}

/// A knowledge-base file: its name for messages and its text.
pub struct RuleFile<'a> {
    pub name: &'a str,
    pub text: &'a str,
}

/// Run the knowledge base (the embedded one, then `extra` files, which may
/// add or redefine rules) on the product and sequence.
pub fn plan(
    product: &Product,
    sequence: &[u32],
    extra: &[RuleFile],
    limits: Limits,
) -> Result<PlanDoc, RuleError> {
    let mut engine = Engine::new(Box::new(BufferIo::default()));
    engine.limits = limits;
    engine.load_file("taskplan.clp (embedded)", KNOWLEDGE_BASE, false)?;
    for file in extra {
        engine.load_file(file.name, file.text, false)?;
    }
    engine
        .load_text(&facts_clp(product, sequence), false)
        .map_err(|e| e.in_file("the emitted facts"))?;
    engine.reset()?;
    engine.run(None)?;
    let text = engine.router.io.take_output();
    let mut steps: Vec<(i64, Step)> = Vec::new();
    if let Some(template) = engine.templates.get("step") {
        for fact in engine.facts.values().filter(|f| f.template == template) {
            let slot = |name: &str| {
                engine.templates.list[template]
                    .slot(name)
                    .map(|s| fact.fields[s].clone())
                    .unwrap_or(Value::Void)
            };
            let int = |v: Value| if let Value::Int(i) = v { i } else { 0 };
            let text = |v: Value| v.display().to_string();
            let index = int(slot("index"));
            let action = Action::parse_or_explain(&text(slot("action")))
                .map_err(|e| RuleError::new("", format!("step {index}: {e}")))?;
            steps.push((
                index,
                Step {
                    block: int(slot("block")),
                    component: int(slot("component")),
                    action,
                    text: text(slot("text")),
                },
            ));
        }
    }
    steps.sort_by_key(|(i, _)| *i);
    Ok(PlanDoc {
        schema: SCHEMA.to_string(),
        product: product.clone(),
        sequence: sequence.to_vec(),
        steps: steps.into_iter().map(|(_, s)| s).collect(),
        text,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::product::parse_product_toml;

    #[test]
    fn paper14_identity_plan_has_a_block_per_component() {
        let product = parse_product_toml(include_str!("../../fixtures/paper14.toml")).unwrap();
        let sequence: Vec<u32> = (1..=14).collect();
        let doc = plan(&product, &sequence, &[], Limits::default()).unwrap();
        let blocks: Vec<i64> = doc
            .steps
            .iter()
            .filter(|s| s.action == Action::Block)
            .map(|s| s.block)
            .collect();
        assert_eq!(blocks, (1..=14).collect::<Vec<i64>>());
        // Every printed line is a step, in order.
        let lines: Vec<&str> = doc.text.lines().collect();
        let texts: Vec<&str> = doc.steps.iter().map(|s| s.text.as_str()).collect();
        assert_eq!(lines, texts);
        // The identity has n_d = 4 direction changes and n_t = 7 tool changes (Table 1).
        assert_eq!(
            doc.steps
                .iter()
                .filter(|s| s.action == Action::Reorient)
                .count(),
            4
        );
        assert_eq!(
            doc.steps
                .iter()
                .filter(|s| s.action == Action::TakeTool)
                .count(),
            1 + 7
        );
        assert!(doc
            .text
            .starts_with("block 1: base_plate(1)\ntake gripper 4 from the tool rack\n"));
    }
}
