//! The Fig. 6-style task-plan workload: N components, one
//! `sequence` fact, and rules that join `(sequence (in_order_of $? ?a ?b $?))`
//! with two component patterns. Shared by benches/rules.rs and
//! benches/compare-clips.sh (through `cargo run --example workload`).

/// A CLIPS batch program: templates, rules, the facts for `n` components,
/// then `(reset)`, `(run)` and a count of the derived facts.
pub fn workload(n: usize) -> String {
    let mut s = String::from(
        "(deftemplate component (slot id) (slot tool) (slot direction))\n\
         (deftemplate sequence (multislot in_order_of))\n\
         (defrule tool-change\n   (sequence (in_order_of $? ?a ?b $?))\n   (component (id ?a) (tool ?t))\n   (component (id ?b) (tool ?u&~?t))\n   =>\n   (assert (change tool ?a ?b)))\n\
         (defrule count\n   (declare (salience -10))\n   =>\n   (printout t \"done\" crlf))\n\
         (deffacts workload\n",
    );
    // The sequence first, as taskplan's facts have it, then the components.
    s.push_str("   (sequence (in_order_of");
    for i in 1..=n {
        s.push_str(&format!(" {i}"));
    }
    s.push_str("))\n");
    let dirs = ["x+", "x-", "y+", "y-", "z+", "z-"];
    for i in 1..=n {
        s.push_str(&format!(
            "   (component (id {i}) (tool {}) (direction {}))\n",
            1 + (i * 7 + i / 3) % 4,
            dirs[(i * 5 + i / 7) % 6]
        ));
    }
    s.push_str(")\n(reset)\n(run)\n(exit)\n");
    s
}
