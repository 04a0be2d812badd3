//! `asmplan rules` and `asmplan taskplan` on bad input and at their limits:
//! a clear message naming the file and place, exit 1, no panic.

use super::harness::{asmplan, fixture, Dir};

#[test]
fn malformed_clp_names_file_line_and_column() {
    let dir = Dir::new();
    dir.write(
        "bad.clp",
        "(defrule ok => (printout t hi crlf))\n\n  (defrule broken (a ?x) =>\n",
    );
    let run = asmplan(&["rules", "--strict", "bad.clp"], &dir.path(""));
    assert_eq!(run.code, 1);
    assert!(run.stderr.contains("bad.clp:3:3:"), "{}", run.stderr);
    assert!(run.stderr.contains("never closed"), "{}", run.stderr);
    assert!(!run.stderr.contains("panicked"));
}

#[test]
fn undefined_rhs_variable_has_clips_error_id() {
    let dir = Dir::new();
    dir.write(
        "bad.clp",
        "(defrule r (a ?x)\n  =>\n  (printout t ?y crlf))\n",
    );
    let run = asmplan(&["rules", "--strict", "bad.clp"], &dir.path(""));
    assert_eq!(run.code, 1);
    assert!(
        run.stderr
            .contains("bad.clp:3:15: [PRCCODE3] Undefined variable y"),
        "{}",
        run.stderr
    );
}

#[test]
fn unknown_function_and_slot_are_errors() {
    let dir = Dir::new();
    dir.write("f.clp", "(defrule r => (frobnicate 1))\n");
    let run = asmplan(&["rules", "--strict", "f.clp"], &dir.path(""));
    assert_eq!(run.code, 1);
    assert!(
        run.stderr
            .contains("[EXPRNPSR3] Missing function declaration for frobnicate"),
        "{}",
        run.stderr
    );
    dir.write(
        "s.clp",
        "(deftemplate t (slot a))\n(defrule r (t (b 1)) => )\n",
    );
    let run = asmplan(&["rules", "--strict", "s.clp"], &dir.path(""));
    assert_eq!(run.code, 1);
    assert!(
        run.stderr.contains("s.clp:2:15:") && run.stderr.contains("slot b"),
        "{}",
        run.stderr
    );
}

#[test]
fn a_looping_program_stops_at_max_firings() {
    let dir = Dir::new();
    dir.write(
        "loop.clp",
        "(defrule r ?f <- (n ?x) => (retract ?f) (assert (n (+ ?x 1))))\n(assert (n 0))\n(run)\n",
    );
    let run = asmplan(
        &["rules", "loop.clp", "--max-firings", "1000"],
        &dir.path(""),
    );
    assert_eq!(run.code, 1);
    assert!(
        run.stderr.contains("stopped after 1000 rule firings"),
        "{}",
        run.stderr
    );
}

#[test]
fn unbounded_recursion_is_an_error_not_a_crash() {
    let dir = Dir::new();
    dir.write(
        "rec.clp",
        "(deffunction f (?x) (f ?x))\n(defrule r => (f 1))\n(run)\n",
    );
    let run = asmplan(&["rules", "rec.clp"], &dir.path(""));
    assert_eq!(run.code, 1);
    assert!(run.stderr.contains("nested deeper than"), "{}", run.stderr);
}

#[test]
fn open_is_confined_to_the_output_directory() {
    let dir = Dir::new();
    let program = |path: &str| {
        format!("(defrule w => (open \"{path}\" out \"w\") (printout out hello crlf) (close out))\n(run)\n")
    };
    dir.write("none.clp", &program("x.txt"));
    let run = asmplan(&["rules", "none.clp"], &dir.path(""));
    assert_eq!(run.code, 1);
    assert!(
        run.stderr.contains("needs an output directory"),
        "{}",
        run.stderr
    );
    for bad in ["../escape.txt", "/tmp/escape.txt"] {
        dir.write("bad.clp", &program(bad));
        let run = asmplan(&["rules", "bad.clp", "--out-dir", "out"], &dir.path(""));
        assert_eq!(run.code, 1, "{bad}");
        assert!(
            run.stderr.contains("only plain relative paths"),
            "{}",
            run.stderr
        );
    }
    assert!(!dir.path("escape.txt").exists());
    dir.write("ok.clp", &program("x.txt"));
    let run = asmplan(&["rules", "ok.clp", "--out-dir", "out"], &dir.path(""));
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert_eq!(
        std::fs::read_to_string(dir.path("out/x.txt")).unwrap(),
        "hello\n"
    );
}

#[test]
fn taskplan_refuses_other_documents() {
    let dir = Dir::new();
    dir.write("other.json", "{\"schema\": \"asmplan/taskplan/v1\"}");
    let run = asmplan(&["taskplan", "other.json"], &dir.path(""));
    assert_eq!(run.code, 1);
    assert!(
        run.stderr
            .contains("other.json: schema is \"asmplan/taskplan/v1\""),
        "{}",
        run.stderr
    );
    dir.write("broken.json", "{\n  \"schema\": ");
    let run = asmplan(&["taskplan", "broken.json"], &dir.path(""));
    assert_eq!(run.code, 1);
    assert!(run.stderr.contains("broken.json:2:"), "{}", run.stderr);
}

#[test]
fn taskplan_json_steps_follow_the_text_and_rules_can_be_added() {
    let dir = Dir::new();
    let seq = asmplan(
        &[
            "sequence",
            &fixture("paper8.toml"),
            "--quiet",
            "-o",
            "seq.json",
        ],
        &dir.path(""),
    );
    assert_eq!(seq.code, 0, "{}", seq.stderr);
    let run = asmplan(&["taskplan", "seq.json"], &dir.path(""));
    assert_eq!(run.code, 0, "{}", run.stderr);
    let plan: serde_json::Value = serde_json::from_str(&run.stdout).unwrap();
    assert_eq!(plan["schema"], "asmplan/taskplan/v1");
    let steps = plan["steps"].as_array().unwrap();
    let texts: Vec<&str> = steps.iter().map(|s| s["text"].as_str().unwrap()).collect();
    assert_eq!(
        texts,
        plan["text"].as_str().unwrap().lines().collect::<Vec<_>>()
    );
    // paper8's screws (count 4) give the REPEAT line; the knob is threaded.
    assert!(
        texts
            .iter()
            .any(|t| t.starts_with("REPEAT block") && t.ends_with("3 pieces of screw")),
        "{texts:?}"
    );
    assert!(texts.contains(&"screw knob(8) home along z-"), "{texts:?}");
    // An extra rule file adds a step to every block, with one of the plan's actions.
    dir.write("extra.clp", "(defrule inspect (declare (salience 1)) (current (component ?id) (block ?b))\n  => (step ?b ?id confirm \"inspect the stage by vision\"))\n");
    let run = asmplan(
        &[
            "taskplan",
            "seq.json",
            "--rules",
            "extra.clp",
            "--format",
            "text",
        ],
        &dir.path(""),
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert_eq!(run.stdout.matches("inspect the stage by vision").count(), 8);
    // An action outside the plan's words would reach bind unbound: it is refused.
    dir.write("typo.clp", "(defrule inspect (declare (salience 1)) (current (component ?id) (block ?b))\n  => (step ?b ?id confrim \"inspect the stage by vision\"))\n");
    let run = asmplan(
        &["taskplan", "seq.json", "--rules", "typo.clp"],
        &dir.path(""),
    );
    assert_eq!(run.code, 1, "{}", run.stderr);
    assert!(
        run.stderr.contains("action = \"confrim\" is not one of")
            && run.stderr.contains("did you mean \"confirm\"?"),
        "{}",
        run.stderr
    );
}

#[test]
fn bad_modules_and_logical_ces_name_the_place() {
    let dir = Dir::new();
    let cases = [
        (
            "(defmodule A (import B ?ALL))\n",
            "1:22:",
            "Unable to find defmodule B",
        ),
        (
            "(defrule r (a) (logical (b)) => (assert (c)))\n",
            "1:16:",
            "logical CE must be at the top level of the LHS, before the other CEs",
        ),
        (
            "(defrule NOPE::r => )\n",
            "1:10:",
            "Unable to find defmodule NOPE.",
        ),
        (
            "(defrule r => (focus NOWHERE))\n(reset)\n(run)\n",
            "",
            "Unable to find defmodule NOWHERE.",
        ),
        (
            "(defmodule A)\n(defmodule A)\n",
            "2:1:",
            "Cannot redefine defmodule A",
        ),
    ];
    for (text, place, message) in cases {
        dir.write("bad.clp", text);
        let run = asmplan(&["rules", "--strict", "bad.clp"], &dir.path(""));
        assert_eq!(run.code, 1, "{text}: {}", run.stderr);
        assert!(
            run.stderr.contains(&format!("bad.clp:{place}")),
            "{text}: {}",
            run.stderr
        );
        assert!(run.stderr.contains(message), "{text}: {}", run.stderr);
        assert!(!run.stderr.contains("panicked"));
    }
}

/// Without --strict a CLIPS error is printed in the output and the program goes
/// on (exit 0, the count on stderr); with it the first error stops the program
/// with its file, line and column and exit 1, and nothing after it runs.
#[test]
fn strict_stops_at_the_first_error_and_recovery_goes_on() {
    let dir = Dir::new();
    dir.write(
        "p.bat",
        "(printout t \"one\" crlf)\n(frobnicate 1)\n(printout t \"two\" crlf)\n\
         (printout t \"three\" crlf) (printout t \"four\" crlf)\n(exit)\n",
    );
    let run = asmplan(&["rules", "p.bat"], &dir.path(""));
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert_eq!(
        run.stdout,
        "one\n\n[EXPRNPSR3] Missing function declaration for frobnicate.\ntwo\nthree\n"
    );
    assert!(run.stderr.contains("p.bat:4:27: not run"), "{}", run.stderr);
    assert!(run.stderr.contains("after 1 error"), "{}", run.stderr);
    let strict = asmplan(&["rules", "--strict", "p.bat"], &dir.path(""));
    assert_eq!(strict.code, 1);
    assert_eq!(strict.stdout, "one\n");
    assert!(
        strict
            .stderr
            .contains("p.bat:2:1: [EXPRNPSR3] Missing function declaration for frobnicate."),
        "{}",
        strict.stderr
    );
}

/// asmplan's own limits stop a program even without --strict.
#[test]
fn limits_stop_a_recovering_program() {
    let dir = Dir::new();
    dir.write(
        "loop.bat",
        "(defrule again ?f <- (n ?x) => (retract ?f) (assert (n (+ ?x 1))))\n\
         (assert (n 0))\n(run)\n(printout t \"not reached\" crlf)\n",
    );
    let run = asmplan(
        &["rules", "--max-firings", "100", "loop.bat"],
        &dir.path(""),
    );
    assert_eq!(run.code, 1);
    assert!(run.stderr.contains("--max-firings"), "{}", run.stderr);
    assert!(!run.stdout.contains("not reached"));
}
