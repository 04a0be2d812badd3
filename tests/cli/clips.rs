//! `asmplan rules` and `asmplan taskplan` against CLIPS 6.30 itself: each
//! program runs under both, and the bytes printed must be equal. The golden
//! output is produced here by Debian's `clips` (never committed). Without
//! `clips` and `clips-common` the tests say so loudly and skip; with
//! ASMPLAN_REQUIRE_CLIPS=1 (set by .ci/run) a missing CLIPS is a failure.

use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};

use super::generator::generate;
use super::harness::{asmplan, asmplan_stdin, fixture, Dir};

const EXAMPLES: &str = "/usr/share/doc/clips-common/examples";

fn have_clips() -> bool {
    let on_path = std::env::var_os("PATH")
        .is_some_and(|p| std::env::split_paths(&p).any(|d| d.join("clips").is_file()));
    let found = on_path && Path::new(EXAMPLES).is_dir();
    if !found {
        assert!(
            std::env::var_os("ASMPLAN_REQUIRE_CLIPS").is_none(),
            "ASMPLAN_REQUIRE_CLIPS is set but clips or {EXAMPLES} is missing (apt-get install clips clips-common)"
        );
        crate::harness::skipped("the CLIPS comparison needs Debian's clips and clips-common (apt-get install clips clips-common)");
    }
    found
}

/// What `clips -f2 BATCH` prints, run in `cwd` with `stdin`.
fn clips(batch: &str, cwd: &Path, stdin: &str) -> String {
    let mut child = Command::new("clips")
        .arg("-f2")
        .arg(batch)
        .current_dir(cwd)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("running clips");
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(stdin.as_bytes())
        .expect("feeding clips");
    let out = child.wait_with_output().expect("clips output");
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The Debian examples, unzipped, in a fresh folder.
fn examples() -> Dir {
    let dir = Dir::new();
    copy_tree(Path::new(EXAMPLES), dir.path("").as_path());
    dir
}

fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("creating a folder");
    for entry in std::fs::read_dir(from).expect("reading the examples") {
        let path = entry.expect("an entry").path();
        let name = path
            .file_name()
            .expect("a name")
            .to_string_lossy()
            .into_owned();
        if path.is_dir() {
            copy_tree(&path, &to.join(&name));
        } else if let Some(stem) = name.strip_suffix(".gz") {
            let out = Command::new("gzip")
                .arg("-dc")
                .arg(&path)
                .output()
                .expect("gzip");
            std::fs::write(to.join(stem), out.stdout).expect("writing an example");
        } else {
            std::fs::copy(&path, to.join(&name)).expect("copying an example");
        }
    }
}

/// Run a batch under CLIPS and asmplan in `dir`; the outputs must be equal.
fn same_bytes(dir: &Dir, name: &str, batch: &str, stdin: &str) {
    std::fs::write(dir.path(&format!("{name}.bat")), batch).expect("writing the batch file");
    let batch_file = format!("{name}.bat");
    let golden = clips(&batch_file, &dir.path(""), stdin);
    assert!(!golden.is_empty(), "{name}: CLIPS printed nothing");
    let ours = asmplan_stdin(&["rules", &batch_file], &dir.path(""), stdin);
    assert_eq!(ours.code, 0, "{name}: asmplan failed: {}", ours.stderr);
    if ours.stdout != golden {
        let line = golden
            .lines()
            .zip(ours.stdout.lines())
            .position(|(a, b)| a != b);
        panic!(
            "{name}: output differs from CLIPS 6.30 at line {:?}\n--- clips\n{}\n--- asmplan\n{}",
            line.map(|l| l + 1),
            golden
                .lines()
                .skip(line.unwrap_or(0))
                .take(5)
                .collect::<Vec<_>>()
                .join("\n"),
            ours.stdout
                .lines()
                .skip(line.unwrap_or(0))
                .take(5)
                .collect::<Vec<_>>()
                .join("\n"),
        );
    }
}

fn load_reset_run(file: &str) -> String {
    format!("(load \"{file}\")\n(reset)\n(run)\n(exit)\n")
}

#[test]
fn zebra_wordgame_and_mab_print_what_clips_prints() {
    if !have_clips() {
        return;
    }
    let dir = examples();
    for name in ["zebra", "wordgame", "mab"] {
        same_bytes(&dir, name, &load_reset_run(&format!("{name}.clp")), "");
    }
}

#[test]
fn auto_and_stove_with_scripted_answers() {
    if !have_clips() {
        return;
    }
    let dir = examples();
    same_bytes(
        &dir,
        "auto",
        &load_reset_run("auto.clp"),
        "no\nyes\nno\nyes\nno\nno\nno\nyes\n",
    );
    same_bytes(
        &dir,
        "auto-starts",
        &load_reset_run("auto.clp"),
        "yes\nno\nyes\nno\nno\nno\n",
    );
    same_bytes(
        &dir,
        "stove-electric",
        &load_reset_run("stove.clp"),
        "1\ny\nn\ny\nn\ny\nn\ny\nn\ny\nn\n",
    );
    same_bytes(
        &dir,
        "stove-gas",
        &load_reset_run("stove.clp"),
        "2\nn\ny\ny\nn\nn\ny\ny\nn\nn\ny\nn\ny\n",
    );
}

fn sudoku(puzzle: &str) {
    let dir = examples();
    let batch = format!(
        "(load \"sudoku/sudoku.clp\")\n(load \"sudoku/solve.clp\")\n(load \"sudoku/output-simple.clp\")\n\
         (load \"sudoku/puzzles/{puzzle}.clp\")\n(reset)\n(run)\n(exit)\n"
    );
    same_bytes(&dir, puzzle, &batch, "");
}

#[test]
fn sudoku_3x3_puzzles() {
    if !have_clips() {
        return;
    }
    sudoku("grid3x3-p1");
    sudoku("grid3x3-p18");
}

#[test]
fn sudoku_4x4_p17() {
    if !have_clips() {
        return;
    }
    sudoku("grid4x4-p17");
}

/// A probe that is a batch file itself, commands and all, run as CLIPS runs it.
fn run_probe_as_batch(name: &str) {
    if !have_clips() {
        return;
    }
    let dir = probes(&[name]);
    let batch = std::fs::read_to_string(dir.path(&format!("{name}.clp"))).expect("the probe");
    same_bytes(&dir, &format!("{name}-run"), &batch, "");
}

/// A probe run as its own batch file by CLIPS and then by asmplan with the
/// folder as its output directory, as it writes files of its own; CLIPS's
/// output must hold `expected`, so that a probe that went wrong early fails.
fn run_probe_writing_files(name: &str, expected: &str) {
    if !have_clips() {
        return;
    }
    let dir = probes(&[name]);
    let file = format!("{name}.clp");
    let golden = clips(&file, &dir.path(""), "");
    assert!(golden.contains(expected), "{golden}");
    let ours = asmplan(&["rules", "--out-dir", ".", &file], &dir.path(""));
    assert_eq!(ours.code, 0, "{}", ours.stderr);
    assert_eq!(ours.stdout, golden);
}

/// A fresh folder holding the named probes of tests/rules/probes.
fn probes(names: &[&str]) -> Dir {
    let dir = Dir::new();
    let from = format!("{}/tests/rules/probes", env!("CARGO_MANIFEST_DIR"));
    for name in names {
        std::fs::copy(
            format!("{from}/{name}.clp"),
            dir.path(&format!("{name}.clp")),
        )
        .expect("copying a probe");
    }
    dir
}

/// Small programs for the orders that matter most: join sharing, newest
/// join first, multifield matches, not/exists, watch lines, printing.
#[test]
fn probes_print_what_clips_prints() {
    if !have_clips() {
        return;
    }
    let dir = probes(&[
        "sharing",
        "functions",
        "watch",
        "joins",
        "retract-order",
        "strategy",
        "multifield",
        "math",
        "facts",
        "people",
        "eval",
        "sort",
        "watch-calls",
        "constants",
        "statistics",
        "strategies",
        "matches",
        "listing",
    ]);
    for name in ["sharing", "functions"] {
        let batch = format!("(load \"{name}.clp\")\n(reset)\n(facts)\n(run)\n(exit)\n");
        same_bytes(&dir, name, &batch, "");
    }
    let batch = "(load \"watch.clp\")\n(watch facts)\n(watch activations)\n(watch rules)\n(reset)\n\
                 (assert (b 1) (b 2) (c 1))\n(assert (tp (m 1 \"a\" b 2.5)))\n(run 2)\n(run)\n(unwatch all)\n\
                 (assert (b 1))\n(facts)\n(exit)\n";
    same_bytes(&dir, "watch", batch, "");
    // Joins on `?x&?a|?b`, pattern nodes told apart by their hash keys and
    // own-variable tests, block lists and child deletion, under churn.
    let batch = "(load \"joins.clp\")\n(watch activations)\n(reset)\n(run)\n(facts)\n(exit)\n";
    same_bytes(&dir, "joins", batch, "");
    // The order a retraction deletes partial matches in.
    let batch = "(load \"retract-order.clp\")\n(watch activations)\n(assert (c))\n\
                 (assert (a 1) (b 1) (a 2) (b 2))\n(retract 2)\n(retract 3)\n(assert (b 1))\n\
                 (retract 1)\n(exit)\n";
    same_bytes(&dir, "retract-order", batch, "");
    // Breadth and depth, the agenda reordered when the strategy changes, `?f<-(`,
    // halt after its rule's last action, and a reset inside a reset.
    let batch = "(load \"strategy.clp\")\n(printout t (get-strategy) crlf)\n(reset)\n(facts)\n\
                 (printout t (set-strategy breadth) crlf)\n(agenda)\n(run)\n(reset)\n(agenda)\n\
                 (printout t (set-strategy depth) \" \" (get-strategy) crlf)\n(agenda)\n(run)\n\
                 (assert (stop))\n(run)\n(facts)\n(run)\n(exit)\n";
    same_bytes(&dir, "strategy", batch, "");
    let batch = "(load \"multifield.clp\")\n(watch activations)\n(reset)\n(run)\n(exit)\n";
    same_bytes(&dir, "multifield", batch, "");
    let batch = "(load \"math.clp\")\n(reset)\n(run)\n(exit)\n";
    same_bytes(&dir, "math", batch, "");
    let batch = "(load \"facts.clp\")\n(reset)\n(run)\n(printout t (get-fact-list) crlf)\n\
                 (printout t (length$ (get-fact-list)) crlf)\n(exit)\n";
    same_bytes(&dir, "facts", batch, "");
    let batch = "(load \"eval.clp\")\n(printout t (eval \"(+ 1 2)\") \" \" (eval \"(twice 4)\") \" \" \
                 (build \"(defrule r3 (y) => (printout t \\\"r3 fired\\\" crlf))\") crlf)\n(assert (y))\n\
                 (run)\n(printout t (eval \"?*g*\") \" \" (eval \"(create$ a b)\") crlf)\n(exit)\n";
    same_bytes(&dir, "eval", batch, "");
    // The list-def* commands, the built-in initial-fact and implied templates included;
    // nothing at all for a kind with none.
    let batch = "(list-deffacts)\n(list-defrules)\n(list-defglobals)\n(load \"eval.clp\")\n\
                 (list-defglobals)\n(list-deftemplates)\n(list-deffacts)\n(list-defrules)\n\
                 (list-defmodules)\n(list-deffunctions)\n(build \"(defrule r3 (y) =>)\")\n\
                 (list-defrules)\n(exit)\n";
    same_bytes(&dir, "lists", batch, "");
    same_bytes(&dir, "sort", &load_reset_run("sort.clp"), "");
    let batch = "(load \"watch-calls.clp\")\n(reset)\n(assert (go))\n(run)\n(facts)\n(exit)\n";
    same_bytes(&dir, "watch-calls", batch, "");
    // Rules defined after their facts exist fill their memories from them.
    let batch = "(load \"constants.clp\")\n(watch activations)\n(reset)\n(run)\n(unwatch all)\n\
                 (assert (data (index 0) (value 5) (kind p)) (pair 2 5))\n\
                 (defrule late-5 (data (index 0) (value 5)) => (printout t \"late-5\" crlf))\n\
                 (defrule late-pair (pair 2 ?x) => (printout t \"late-pair \" ?x crlf))\n\
                 (run)\n(assert (data2 (index 1) (value 5) (kind p) (tags 1 2)))\n(run)\n(facts)\n(exit)\n";
    same_bytes(&dir, "constants", batch, "");
    // The listing commands for the current module, a named one and `*`.
    let batch = "(load \"listing.clp\")\n(list-defrules)\n(list-defrules MAIN)\n(list-defrules *)\n\
                 (list-defrules NOPE)\n(list-defrules 3)\n(list-defrules MAIN B)\n(list-deftemplates *)\n\
                 (list-deffacts MAIN)\n(list-deffacts *)\n(list-deffunctions)\n(list-deffunctions *)\n\
                 (list-defglobals MAIN)\n(list-defglobals *)\n(list-defmodules)\n(list-defmodules MAIN)\n\
                 (agenda MAIN)\n(agenda *)\n(agenda NOPE)\n(set-current-module MAIN)\n(agenda)\n\
                 (list-defrules)\n(exit)\n";
    same_bytes(&dir, "listing", batch, "");
    // What matches lists, in each detail, with its totals and its errors.
    let batch = "(load \"matches.clp\")\n(reset)\n(assert (a 1) (a 2) (b (x 2)) (b (x 5)) (a 0) (d))\n\
                 (matches pair)\n(matches one)\n(assert (c 2) (c 3))\n(matches one)\n(matches gate)\n\
                 (matches empty)\n(printout t (matches some succinct) crlf)\n(matches either)\n\
                 (printout t (matches pair terse) crlf)\n(run)\n(matches pair succinct)\n\
                 (matches nope)\n(matches pair loud)\n(matches 3)\n(matches grouped succinct)\n\
                 (matches split succinct)\n(refresh pair)\n(refresh one)\n(agenda)\n(refresh nope)\n\
                 (refresh 3)\n(run)\n(refresh pair)\n(refresh pair)\n(agenda)\n(exit)\n";
    same_bytes(&dir, "matches", batch, "");
    let batch = "(watch statistics)\n(run)\n(load \"statistics.clp\")\n(assert (x 0))\n(run)\n\
                 (run)\n(reset)\n(assert (x 0))\n(run 3)\n(focus OTHER)\n(run)\n(unwatch statistics)\n\
                 (run)\n(watch all)\n(unwatch activations)\n(unwatch facts)\n(unwatch rules)\n\
                 (unwatch focus)\n(unwatch instances)\n(unwatch messages)\n(unwatch message-handlers)\n\
                 (reset)\n(run)\n(exit)\n";
    same_bytes(&dir, "statistics", batch, "");
    // The other strategies, on one agenda and as rules fire; the random
    // strategy and `random` share the C library's rand(), one number per
    // activation, transient ones of a reset's retractions included, and a
    // clear keeps its sequence (and traces its initial-fact).
    let batch = "(load \"strategies.clp\")\n(reset)\n(printout t (set-strategy lex) crlf)\n(agenda)\n\
                 (set-strategy mea)\n(agenda)\n(set-strategy complexity)\n(agenda)\n\
                 (set-strategy simplicity)\n(agenda)\n(set-strategy random)\n(agenda)\n\
                 (set-strategy lex)\n(run 6)\n(assert (a 7) (b 7) (c 9))\n(agenda)\n(set-strategy mea)\n\
                 (run 8)\n(assert (b 8) (a 8))\n(agenda)\n(set-strategy random)\n(reset)\n(agenda)\n\
                 (printout t (random) \" \" (random 1 6) \" \" (get-strategy) crlf)\n(seed 42)\n\
                 (printout t (random) crlf)\n(set-strategy simplicity)\n(run)\n\
                 (watch facts)\n(clear)\n(unwatch facts)\n(printout t (random) crlf)\n(exit)\n";
    same_bytes(&dir, "strategies", batch, "");
}

/// `not` and `exists` around several CEs, and `forall`, as CLIPS builds
/// them (a group of joins under the left input, and a join that counts
/// their matches per left token): the load trace's joins, activations made
/// and withdrawn as facts come and go (transient ones under a retraction
/// included), a rule defined after its facts, and a reset.
#[test]
fn groups_under_not_exists_and_forall_print_what_clips_prints() {
    if !have_clips() {
        return;
    }
    let dir = probes(&["groups"]);
    let batch = "(load \"groups.clp\")\n(watch activations)\n(watch facts)\n(reset)\n\
        (assert (phase check))\n(assert (task (id 1)) (task (id 2)))\n\
        (assert (part (task 1) (ok yes)) (part (task 2) (ok no)))\n(agenda)\n\
        (assert (checked 1))\n(assert (checked 2))\n(agenda)\n(run)\n(retract 5)\n\
        (assert (part (task 2) (ok yes)))\n(agenda)\n(modify 2 (state done))\n(modify 3 (state done))\n\
        (assert (part (task 1) (ok maybe)))\n(agenda)\n(run)\n\
        (defrule late (phase ?) (exists (task (id ?t)) (checked ?t) (part (task ?t) (ok yes))) \
        => (printout t \"late rule sees it\" crlf))\n\
        (agenda)\n(retract 6 7)\n(agenda)\n(reset)\n(agenda)\n(run)\n\
        (assert (order (id 1) (line a)) (hold 1) (order (id 2) (line b)) (hold 2))\n\
        (retract 2)\n(retract 4)\n(assert (hold 1))\n(assert (order (id 3) (line b)))\n\
        (retract 1)\n(exit)\n";
    same_bytes(&dir, "groups", batch, "");
    // `(not (or A B))` is `(not A) (not B)`; `logical` inside a negation is
    // CLIPS's error, and loading goes on.
    let batch = "(watch activations)\n(defrule r1 (exists (logical (a ?) (b ?))) =>)\n\
        (defrule r2 (forall (logical (a ?)) (b ?) (c ?)) =>)\n(defrule r3 (not (logical (a ?) (b ?))) =>)\n\
        (defrule foo (not (or (a) (b))) =>)\n\
        (defrule bar (c ?x) (not (or (d ?x) (and (e ?x) (f ?x)))) =>)\n(reset)\n(agenda)\n\
        (assert (a))\n(assert (c 1) (c 2) (d 1) (d 2))\n(assert (b) (f 1))\n(retract 1)\n(retract 2)\n\
        (assert (e 2))\n(retract 5)\n(agenda)\n(exit)\n";
    same_bytes(&dir, "groups-or", batch, "");
    // What `matches` lists for a group: its patterns numbered on, its own
    // joins' partial matches, and the group as one CE over its patterns.
    let batch = "(load \"groups.clp\")\n(reset)\n(assert (phase check) (task (id 1)) \
        (part (task 1) (ok no)) (checked 1) (order (id 2) (line a)) (hold 2))\n\
        (matches all-tasks-done)\n(matches group-then-pattern)\n(matches nested)\n\
        (matches not-exists)\n(matches exists-not)\n(matches gate)\n(matches some-checked-good)\n(exit)\n";
    same_bytes(&dir, "groups-matches", batch, "");
}

/// Generic functions against CLIPS 6.30: methods ranked by type, query and
/// wildcard, the next method, built-ins overloaded, the listing commands,
/// the call traces, and the errors of defgeneric and defmethod.
#[test]
fn generic_functions_print_what_clips_prints() {
    if !have_clips() {
        return;
    }
    let dir = probes(&["generics"]);
    let batch = r#"(load "generics.clp")
(printout t (area 2) " " (area 2 3) " " (area 2.5 2) " " (area square 4) " " (area circle 1 2) crlf)
(printout t (area triangle) crlf)
(printout t (total 1 2 3) " " (total 1 -2) " " (total) " " (total a) crlf)
(printout t (describe 3) "|" (describe 2.5) "|" (describe "s") "|" (describe sym) "|" (describe a b) crlf)
(printout t (+ 1 2) " " (+ "a" "b" c d) " " (+ x 1 2) " " (plus-old 1 2) crlf)
(printout t (call-specific-method describe 3 4) crlf)
(call-specific-method describe 1 a)
(call-specific-method describe 99 a)
(countdown 3)
(reset)
(run)
(list-defgenerics)
(list-defmethods)
(list-defmethods area)
(preview-generic area 2 3)
(preview-generic describe "x")
(preview-generic total 1 0)
(ppdefgeneric area)
(ppdefgeneric total)
(ppdefmethod area 4)
(ppdefmethod total 1)
(ppdefmethod describe 20)
(printout t (get-defgeneric-list) crlf)
(printout t (get-defmethod-list area) crlf)
(printout t (length$ (get-defmethod-list)) crlf)
(watch generic-functions)
(watch methods)
(watch deffunctions)
(printout t (area 2 3) crlf)
(printout t (plus-old "x" "y") crlf)
(unwatch all)
(defmethod area 2 ((?w NUMBER) (?h NUMBER)) (printout t "new" crlf) (* 2 ?w ?h))
(defmethod area ((?r NUMBER)) (* 3.14 ?r ?r))
(printout t (area 1.0 2.0) " " (area 1) crlf)
(list-defmethods area)
(undefmethod area 2)
(undefmethod area 2)
(list-defmethods area)
(undefmethod area *)
(list-defmethods area)
(printout t (area 1) crlf)
(undefgeneric area)
(undefgeneric area)
(area 1)
(undefgeneric *)
(list-defgenerics)
(call-next-method)
(override-next-method 1)
(printout t (next-methodp) crlf)
(exit)
"#;
    same_bytes(&dir, "generics", batch, "");
    // Each error of a method's definition, with CLIPS's echo, and loading
    // going on after it; redefinitions under `watch compilations`.
    let batch = r#"(defmethod m ((?a INTEGER) (?a INTEGER)) 1)
(defmethod m ((?a INTEGERX)) 1)
(defmethod m ((?a INTEGER NUMBER)) 1)
(defmethod m ((?a INTEGER INTEGER)) 1)
(defmethod m ($?a ?b) 1)
(defmethod m ((?a (bind ?x 1))) 1)
(defmethod m ((?a)) 1)
(defmethod m (?a) (zzz ?a))
(defmethod m 0 (?a) 1)
(defmethod m (?a) (+ ?a))
(defmethod m ((?a NUMBER (> ?a 0) INTEGER)) 1)
(defmethod assert ((?a STRING)) 1)
(defmethod + 1 ((?a STRING)) 1)
(defmethod m 1 ((?a STRING)) 1)
(defmethod m)
(defmethod ())
(defgeneric m 1)
(deffunction f (?x) 1)
(defgeneric f)
(defmethod f ((?x INTEGER)) 1)
(deffunction m (?x) 1)
(list-defmethods m)
(list-defgenerics)
(watch compilations)
(build "(defmethod m ((?a STRING)) 2)")
(build "(defmethod m ((?a SYMBOL)) 3)")
(build "(defgeneric m)")
(list-defmethods m)
(exit)
"#;
    same_bytes(&dir, "generics-errors", batch, "");
}

/// The fact-set query functions, with `?f:slot`, against CLIPS 6.30. The
/// probe also checks that printout prints each argument as it is evaluated:
/// a query inside printout that prints comes between the texts around it.
#[test]
fn fact_set_queries_print_what_clips_prints() {
    if !have_clips() {
        return;
    }
    let dir = probes(&["query"]);
    let batch = "(load \"query.clp\")\n(reset)\n\
        (printout t (any-factp ((?p person)) (> ?p:age 40)) \" \" (any-factp ((?p person)) (> ?p:age 50)) crlf)\n\
        (printout t (find-fact ((?p person)) (< ?p:age 35)) \" \" (find-fact ((?p person)) (> ?p:age 100)) crlf)\n\
        (printout t (find-all-facts ((?p person)) (< ?p:age 35)) crlf)\n\
        (printout t (owners) crlf)\n\
        (printout t (find-all-facts ((?p person) (?q person)) (< ?p:age ?q:age)) crlf)\n\
        (printout t (do-for-fact ((?p person)) (> ?p:age 20) (printout t ?p:name crlf) 7) crlf)\n\
        (printout t (do-for-all-facts ((?p person)) TRUE ?p:age) \" \" (do-for-all-facts ((?p person)) (> ?p:age 100) 1) crlf)\n\
        (do-for-all-facts ((?p person)) TRUE (printout t ?p:name \" \" ?p:age \" \" ?p:kids crlf))\n\
        (do-for-all-facts ((?x person pet)) TRUE (printout t (fact-relation ?x) \" \" ?x:name crlf))\n\
        (printout t (oldest) crlf)\n(run)\n(assert (n 1) (n 2))\n\
        (printout t (find-all-facts ((?f n)) TRUE) \" \" (do-for-all-facts ((?f n)) TRUE (printout t ?f:implied crlf)) crlf)\n\
        (do-for-all-facts ((?p person)) (> ?p:age 26) (retract ?p))\n(facts)\n\
        (printout t (delayed-do-for-all-facts ((?p person) (?q pet)) TRUE (retract ?q) (printout t ?p:name crlf) 5) crlf)\n\
        (facts)\n(exit)\n";
    same_bytes(&dir, "query", batch, "");
}

/// A deftemplate's slot attributes: each broken one refused with CLIPS's id,
/// text and echo, loading going on; the defaults CLIPS derives; a `default`
/// evaluated once and a `default-dynamic` at each assert; the refusals of a
/// multifield for a single-field slot as a command is read and as it runs.
#[test]
fn slot_attributes_are_checked_as_clips_checks_them() {
    if !have_clips() {
        return;
    }
    let dir = probes(&["slot-attributes"]);
    let batch = r#"(setgen 1)
(load "slot-attributes.clp")
(list-deftemplates)
(watch facts)
(assert (derived))
(assert (required))
(assert (once))
(assert (once))
(assert (each-time))
(assert (each-time))
(assert (single (s 1 2)))
(assert (single (s)))
(assert (single (s (create$ 1))))
(assert (single (s (two))))
(defrule r => (assert (single (s (two)))))
(run)
(exit)
"#;
    same_bytes(&dir, "slot-attributes", batch, "");
}

/// Calls refused as CLIPS reads them, by the argument counts and types its
/// built-ins declare, in constructs (with the echo) and at top level; a
/// variable passes until the call runs; a missing module named as CLIPS
/// names it, with or without the compilations watch; the poles CLIPS's
/// trigonometry finds, and `/` with auto-float-dividend off.
#[test]
fn argument_counts_and_types_are_checked_as_clips_reads_the_call() {
    if !have_clips() {
        return;
    }
    let dir = probes(&["argument-checks"]);
    let calls = r#"(load "argument-checks.clp")
(numberp)
(numberp 3 a)
(floatp)
(evenp 8.5)
(oddp "hit")
(str-length 12)
(sub-string a 2 "abc")
(sub-string 1 2 (create$ a))
(nth$ a (create$ a))
(first$ abc)
(fact-existp 1.5)
(fact-relation "f")
(set-strategy 3)
(div 7)
(max 1)
(pi 1)
(gensym 1)
(str-cat)
(pointerp 1)
(pointerp)
(and 1)
(or)
(watch)
(watch focus x)
(unwatch all x)
(csc 0)
(cot 0)
(csch 0)
(coth 1e-30)
(printout t (tan 1.5707963267948966) (/ 3 0) crlf)
(printout t (acot 0) " " (/ 7 2) " " (set-auto-float-dividend FALSE) crlf)
(printout t (/ 7 2) " " (/ 7 2 2) " " (/ 7 2.0) " " (/ -7 2) " " (/ 7 2 0.5) crlf)
(div 3 0)
(mod 5.0 0.0)
(fine)
(later 4)
(focus NOWHERE)
(set-current-module NOWHERE)
(assert (NOWHERE::t))
(list-deffunctions)
(exit)
"#;
    same_bytes(&dir, "argument-checks", calls, "");
    let quiet = format!("(unwatch compilations)\n{calls}");
    same_bytes(&dir, "argument-checks", &quiet, "");
}

/// undefrule, undeffacts and undeffunction delete what CLIPS deletes and
/// keep what it keeps (a construct in use, running, or called by another),
/// with its messages, going on with the actions; the get-...-list functions
/// list what is left, module by module.
#[test]
fn constructs_are_deleted_and_listed_as_in_clips() {
    if !have_clips() {
        return;
    }
    let dir = probes(&["undefine"]);
    let batch = r#"(load "undefine.clp")
(set-current-module MAIN)
(printout t (get-deffacts-list) (get-deffunction-list *) crlf)
(printout t (get-defrule-list MAIN) (get-deftemplate-list *) (get-defglobal-list) crlf)
(printout t (get-defmodule-list) (get-deffacts-list BOGUS) crlf)
(undeffunction f1)
(undeffunction f9)
(f3)
(list-deffunctions)
(reset)
(agenda)
(undefrule r1)
(undefrule r9)
(agenda)
(run)
(list-defrules)
(undeffacts d1)
(undeffacts d9)
(list-deffacts)
(undeffacts *)
(list-deffacts)
(undeffunction *)
(list-deffunctions)
(undefrule *)
(undeffunction f1)
(list-defrules)
(list-deffunctions)
(undeffacts *)
(undeffacts initial-fact)
(reset)
(facts)
(list-deffacts *)
(printout t (get-deffunction-list *) crlf)
(undeffunction "f2")
(undefrule)
(exit)
"#;
    same_bytes(&dir, "undefine", batch, "");
}

/// `eval` refuses a variable it cannot reach before running anything, but lets
/// `bind` make one; `build` of text that opens with no construct builds nothing and
/// says nothing; a defrule with nothing after its name echoes on one line; and
/// `str-compare` takes a length.
#[test]
fn eval_build_and_str_compare_of_odd_arguments_match_clips() {
    if !have_clips() {
        return;
    }
    let dir = probes(&[]);
    let batch = r#"(printout t (eval "(bind ?x 1)") crlf)
(eval "?x")
(eval "(+ 1 ?y)")
(printout t (eval "(do-for-all-facts ((?f initial-fact)) TRUE (printout t ?f crlf))") crlf)
(printout t (build "(+ 3 4)") (build deftemplate) (build "defrule foo =>)") crlf)
(build "(defrule blah)")
(build "(defrule blah2 \"comment\")")
(build "(defrule blah3 (declare (salience 1)))")
(printout t (str-compare "abc" "abd" 2) " " (str-compare "abc" "abd") " "
  (str-compare "b" "a" 5) " " (str-compare "abcz" "abd" 3) " " (str-compare "ab" "ac" -1) crlf)
(str-compare "a" "b" c)
(str-compare "a" "b" 1 2)
(exit)
"#;
    same_bytes(&dir, "odd-arguments", batch, "");
}

/// defmodule's checks: an import must take something the other module exports,
/// a defmodule's name takes no module, and ppdefmodule prints what was defined.
#[test]
fn defmodule_checks_and_ppdefmodule_match_clips() {
    run_probe_as_batch("defmodule-checks");
}

/// A slot named twice, and a fact's index in a rule's or a deffunction's modify.
#[test]
fn slots_named_twice_and_fact_indexes_in_actions_match_clips() {
    run_probe_as_batch("slot-twice");
}

/// Syntax errors named by the part CLIPS was reading (a pattern's first
/// field, a binding without `<-` or a pattern, a fact that is not a list, `?`
/// where an expression goes), `retract` and `**` refusing their arguments, and
/// `clear` refused inside a rule or a deffunction but done inside an `if`.
#[test]
fn syntax_errors_by_part_and_clear_in_actions_match_clips() {
    run_probe_as_batch("syntax-errors");
}

/// Deffunction names CLIPS refuses (a construct's, a built-in's, a generic's,
/// one running), parameter lists it refuses, and calls of a deffunction with
/// the wrong count of arguments, all found as the construct is read.
#[test]
fn deffunction_names_parameters_and_call_counts_match_clips() {
    run_probe_as_batch("deffunction-checks");
}

/// mv-append, mv-delete, mv-subseq and mv-replace with their checks, and
/// progn$ and foreach with and without a loop variable, refused where
/// CLIPS refuses them (a list that cannot be a multifield, the loop
/// variable bound in the body).
#[test]
fn old_multifield_functions_and_loop_forms_match_clips() {
    run_probe_as_batch("multifield-loops");
}

/// Instance names as values without COOL (read, printed, compared, kept in
/// facts and patterns, taken as text by the string functions, refused where
/// CLIPS refuses them) and the defaults of instance and address slot types.
#[test]
fn instance_names_and_address_defaults_match_clips() {
    run_probe_as_batch("instance-names");
}

/// `facts` with a module, a range and a maximum, in a rule too, with its
/// argument checks; save-facts's checks of its scope and templates, and
/// ARGACCES2 for a folder that is not there.
#[test]
fn facts_ranges_and_save_facts_checks_match_clips() {
    run_probe_writing_files("facts-ranges", "For a total of");
}

/// `dependencies` and `dependents` of logically supported facts (a `not`
/// inside the logical CEs included), and `ppfact` of ordered and template
/// facts, with and without the slots that hold their defaults.
#[test]
fn dependencies_dependents_and_ppfact_match_clips() {
    run_probe_as_batch("dependencies");
}

/// Defglobals of one name in several modules, read, bound, reset and deleted
/// apart, seen through imports, and found by `ppdefglobal` and `defglobal-module`.
#[test]
fn defglobals_of_one_name_in_several_modules_match_clips() {
    run_probe_as_batch("module-globals");
}

/// `undeftemplate` keeps a deftemplate that a fact, a pattern, a deffacts or an
/// assert uses (and initial-fact while its deffacts exists), naming each with
/// PRNTUTIL4, and frees the name of the rest. `set-reset-globals FALSE` keeps the
/// defglobals' values over a reset, and a clear changes no setting: the
/// strategy, fact duplication and reset-globals stay as they were set.
#[test]
fn undeftemplate_reset_globals_and_settings_over_a_clear_match_clips() {
    if !have_clips() {
        return;
    }
    let dir = probes(&["undeftemplate"]);
    let batch = r#"(load "undeftemplate.clp")
(assert (with-fact (f 3)))
(assert (ordered 1))
(undeftemplate unused)
(undeftemplate in-rule)
(undeftemplate in-facts)
(undeftemplate in-function)
(undeftemplate in-action)
(undeftemplate with-fact)
(undeftemplate nothere)
(list-deftemplates)
(undeftemplate *)
(list-deftemplates)
(undefrule uses)
(undeffacts some)
(undeffunction make)
(retract *)
(undeftemplate *)
(list-deftemplates)
(deftemplate unused (slot z))
(assert (unused (z 9)))
(facts)
(ppdeftemplate unused)
(undeftemplate)
(undeftemplate 3)
(undeffacts initial-fact)
(undeftemplate initial-fact)
(list-deftemplates)
(defglobal ?*g* = 1)
(set-strategy breadth)
(set-fact-duplication TRUE)
(bind ?*g* 2)
(printout t (set-reset-globals FALSE) " " (get-reset-globals) crlf)
(reset)
(printout t ?*g* crlf)
(clear)
(printout t (get-reset-globals) " " (get-strategy) " " (get-fact-duplication) crlf)
(defglobal ?*g* = 1)
(bind ?*g* 2)
(reset)
(printout t ?*g* crlf)
(printout t (set-reset-globals nil) " " (get-reset-globals) crlf)
(reset)
(printout t ?*g* crlf)
(set-reset-globals)
(get-reset-globals 1)
(exit)
"#;
    same_bytes(&dir, "undeftemplate", batch, "");
}

/// Under dynamic constraint checking a fact is checked once it is in the fact
/// list: CLIPS reports the first slot it breaks, naming the fact, halts the
/// rule's actions, and keeps the fact, which is matched. Modifying or
/// duplicating an ordered fact returns FALSE and says nothing.
#[test]
fn dynamic_constraint_checks_and_modify_of_an_ordered_fact_match_clips() {
    if !have_clips() {
        return;
    }
    let dir = probes(&[]);
    let batch = r#"(deftemplate p (slot a (type INTEGER)) (multislot b (type SYMBOL)))
(defrule seen (p (a ?a)) => (printout t "seen " ?a crlf))
(defrule make (go ?v) => (assert (p (a ?v))) (printout t "after" crlf))
(defrule other (go ?v) => (printout t "other " ?v crlf))
(set-dynamic-constraint-checking TRUE)
(assert (p (a 1) (b (create$ 2.5 c))))
(facts)
(reset)
(assert (go x))
(run)
(facts)
(run)
(assert (p (a 3)))
(modify 3 (a (str-cat s)))
(facts)
(duplicate 1 (b (create$ 1)))
(facts)
(clear)
(assert (go x))
(printout t (duplicate 1 (b 1)) crlf)
(printout t (modify 1 (b 1)) crlf)
(printout t (modify 1) (duplicate 1) crlf)
(printout t "next" crlf)
(facts)
(exit)
"#;
    same_bytes(&dir, "dynamic-checks", batch, "");
}

/// `M::name` names module M's construct for `ppdeftemplate`, `ppdeffacts` and
/// the `undef*` commands (an unknown M is PRNTUTIL1), a bare deftemplate name
/// may be an imported one, and `deftemplate-module` and `deffacts-module` say
/// where a construct is defined.
#[test]
fn module_qualified_names_in_pretty_printing_and_deletion_match_clips() {
    if !have_clips() {
        return;
    }
    let dir = probes(&[]);
    let batch = r#"(defmodule FOO (export ?ALL))
(deftemplate FOO::d1 (slot a))
(deftemplate FOO::d2)
(deffacts FOO::f1 (d1 (a 1)))
(defmodule BAR (import FOO ?ALL))
(deftemplate BAR::d3 (slot b))
(deffacts BAR::f2)
(ppdeftemplate d3)
(ppdeftemplate FOO::d2)
(ppdeftemplate BOGUS::d2)
(ppdeftemplate d1)
(ppdeffacts FOO::f1)
(printout t (deftemplate-module d1) " " (deftemplate-module d2) " " (deftemplate-module FOO::d2) crlf)
(printout t (deffacts-module f2) " " (deffacts-module FOO::f1) crlf)
(deftemplate-module BOGUS::d1)
(deftemplate-module)
(undeftemplate BOGUS::d2)
(undeftemplate FOO::d2)
(undeffacts FOO::f1)
(list-deftemplates *)
(list-deffacts *)
(undeftemplate FOO::d1)
(list-deftemplates *)
(exit)
"#;
    same_bytes(&dir, "module-names", batch, "");
}

/// Under `(watch focus)`, clear leaves MAIN and focuses it again, whatever
/// was on the stack, before the new initial-fact is asserted.
#[test]
fn clear_refocuses_main_under_the_focus_watch() {
    if !have_clips() {
        return;
    }
    let dir = probes(&[]);
    let batch = "(watch focus)\n(watch facts)\n(clear)\n(defmodule A)\n(focus A)\n(reset)\n\
                 (clear)\n(run)\n(exit)\n";
    same_bytes(&dir, "clear-focus", batch, "");
}

/// The fact functions: a wrong argument or a fact that is gone is printed
/// and the function gives FALSE, the actions going on; an unknown slot stops
/// them; a fact that is gone has no relation, silently; retract names each
/// index that finds no fact.
#[test]
fn fact_functions_complain_and_go_on_as_clips_does() {
    if !have_clips() {
        return;
    }
    let dir = probes(&[]);
    let batch = r#"(deftemplate foo (slot x))
(assert (foo))
(assert (a))
(printout t "x" (fact-relation a) "y" crlf)
(printout t "x" (fact-existp -1) (fact-existp 9) "y" crlf)
(printout t "x" (fact-slot-value 1 z) "y" crlf)
(printout t "x" (fact-slot-names 7) "y" crlf)
(printout t "x" (fact-slot-value 1 x) (fact-slot-value 2 implied) (fact-slot-names 2) "y" crlf)
(defrule r => (printout t (fact-relation 9) (fact-slot-value 9 x) crlf) (printout t "after" crlf))
(run)
(retract 8 9)
(retract 2 7)
(retract)
(assert-string 7)
(facts)
(exit)
"#;
    same_bytes(&dir, "fact-functions", batch, "");
}

/// A top-level command's variable read before anything binds it is CLIPS's
/// EVALUATN1, which ends the command; CLIPS 6.30 keeps no variable from
/// one command to the next; loop, progn$ and query variables are bound.
#[test]
fn unbound_top_level_variables_are_named_as_clips_names_them() {
    if !have_clips() {
        return;
    }
    let dir = probes(&[]);
    let batch = r#"(numberp ?x)
(printout t "a" ?x "b" crlf)
(progn (bind ?y 3) (printout t ?y crlf))
(bind ?z 4)
(printout t ?z crlf)
(bind ?s "ab")
(while TRUE (bind ?s (str-cat ?s ?s)))
(loop-for-count (?i 1 2) (printout t ?i crlf))
(progn$ (?v (create$ a b)) (printout t ?v ?v-index crlf))
(do-for-all-facts ((?f initial-fact)) TRUE (printout t ?f crlf))
(reset)
(do-for-all-facts ((?f initial-fact)) TRUE (printout t (fact-index ?f) crlf))
(printout t $?m crlf)
(exit)
"#;
    same_bytes(&dir, "top-level-variables", batch, "");
}

/// An assert CLIPS cannot read is named after the part that is wrong: the
/// command with nothing to assert, a fact's first field, a pattern's
/// connectives among the fields of an ordered fact or of a template's slot.
#[test]
fn assert_syntax_errors_are_named_as_clips_names_them() {
    if !have_clips() {
        return;
    }
    let dir = probes(&[]);
    let batch = r#"(deftemplate t (slot s))
(assert)
(assert ())
(assert (a) ())
(assert () (b))
(assert (c) () (d))
(assert (a ~b))
(assert (a &c))
(assert (a |d))
(assert (t (s ~b)))
(assert (1 a))
(assert ("x" a))
(defrule r => (assert (a ~b)))
(defrule r2 => (assert ()))
(facts)
(exit)
"#;
    same_bytes(&dir, "assert-syntax", batch, "");
}

/// CLIPS's settings: dynamic constraint checking is off by default, so a rule
/// may assert a value its deftemplate does not allow; static checking refuses
/// a literal one when the command or construct is read; sequence operator
/// recognition splices `$?x` into calls compiled while it is on.
#[test]
fn constraint_and_sequence_settings_behave_as_in_clips() {
    if !have_clips() {
        return;
    }
    let dir = probes(&["settings"]);
    let batch = "(load \"settings.clp\")\n\
        (printout t (get-static-constraint-checking) \" \" (get-dynamic-constraint-checking) \" \" (get-sequence-operator-recognition) crlf)\n\
        (reset)\n(assert (go y))\n(run)\n(facts)\n\
        (printout t (set-sequence-operator-recognition TRUE) crlf)\n\
        (deffunction total ($?x) (+ $?x 0))\n\
        (printout t (total 1 2 3) \" \" (late a b) crlf)\n\
        (printout t (set-sequence-operator-recognition FALSE) \" \" (get-sequence-operator-recognition) crlf)\n\
        (printout t (set-dynamic-constraint-checking TRUE) \" \" (set-dynamic-constraint-checking FALSE) crlf)\n\
        (printout t (set-static-constraint-checking FALSE) crlf)\n\
        (assert (p (a w)))\n(facts)\n(exit)\n";
    same_bytes(&dir, "settings", batch, "");
    // What CLIPS refuses, asmplan refuses too (with its own message, and it
    // stops there: error recovery is not built yet).
    for (name, batch, place) in [
        (
            "literal",
            "(load \"settings.clp\")\n(assert (p (a w)))\n(exit)\n",
            "literal.bat:2:12:",
        ),
        (
            "rule",
            "(deftemplate q (multislot b (type SYMBOL)))\n(defrule r => (assert (q (b 1 2))))\n(exit)\n",
            "rule.bat:2:",
        ),
        (
            "dynamic",
            "(load \"settings.clp\")\n(set-dynamic-constraint-checking TRUE)\n(reset)\n(assert (go y))\n(run)\n(exit)\n",
            "while firing defrule r",
        ),
    ] {
        std::fs::write(dir.path(&format!("{name}.bat")), batch).expect("writing the batch");
        let run = asmplan(&["rules", "--strict", &format!("{name}.bat")], &dir.path(""));
        assert_eq!(run.code, 1, "{name}: {}", run.stderr);
        assert!(run.stderr.contains("[CSTRNCHK1]"), "{name}: {}", run.stderr);
        assert!(run.stderr.contains(place), "{name}: {}", run.stderr);
    }
}

/// A query that asserts facts of the template it walks reaches them too, as
/// CLIPS does (CLIPS runs forever there); asmplan stops at --max-steps. A
/// member's unknown template is CLIPS's PRNTUTIL1 error.
#[test]
fn a_query_that_feeds_itself_stops_at_the_step_limit() {
    let dir = Dir::new();
    std::fs::write(
        dir.path("grow.bat"),
        "(assert (n 1))\n(do-for-all-facts ((?f n)) TRUE (assert (n (+ (nth$ 1 ?f:implied) 1))))\n(exit)\n",
    )
    .expect("writing the batch");
    let run = asmplan(&["rules", "--max-steps", "1000", "grow.bat"], &dir.path(""));
    assert_eq!(run.code, 1, "{}", run.stderr);
    assert!(run.stderr.contains("--max-steps"), "{}", run.stderr);
    std::fs::write(
        dir.path("unknown.bat"),
        "(do-for-all-facts ((?f nosuch)) TRUE (printout t x crlf))\n(exit)\n",
    )
    .expect("writing the batch");
    let run = asmplan(&["rules", "--strict", "unknown.bat"], &dir.path(""));
    assert_eq!(run.code, 1, "{}", run.stderr);
    assert!(
        run.stderr
            .contains("[PRNTUTIL1] Unable to find deftemplate nosuch."),
        "{}",
        run.stderr
    );
}

/// Modules and the focus stack under `watch focus`, and truth maintenance
/// under `watch facts`: what CLIPS prints, byte for byte.
#[test]
fn modules_focus_and_logical_probes_print_what_clips_prints() {
    if !have_clips() {
        return;
    }
    let dir = probes(&["modules", "focus", "logical", "constructs", "redefine"]);
    let watch = "(watch focus)\n(watch facts)\n(watch activations)\n(watch rules)\n";
    let batch = format!(
        "(load \"modules.clp\")\n(get-current-module)\n{watch}(reset)\n(facts)\n(list-focus-stack)\n\
         (run)\n(list-focus-stack)\n(set-current-module A)\n(facts)\n(set-current-module B)\n(facts)\n\
         (assert (z 1))\n(facts)\n(agenda)\n(run)\n(exit)\n"
    );
    same_bytes(&dir, "modules", &batch, "");
    let batch = "(load \"focus.clp\")\n(printout t (get-current-module) crlf)\n(watch focus)\n(watch facts)\n\
                 (reset)\n(printout t (get-current-module) crlf)\n(run 1)\n(printout t (get-current-module) crlf)\n\
                 (list-focus-stack)\n(run)\n(printout t \"cur \" (get-current-module) crlf)\n\
                 (printout t \"focus \" (get-focus) crlf)\n(focus A)\n(focus A)\n(list-focus-stack)\n\
                 (clear-focus-stack)\n(printout t \"focus \" (get-focus) crlf)\n(exit)\n";
    same_bytes(&dir, "focus", batch, "");
    let steps = "(reset)\n(run)\n(facts)\n(assert (blocker))\n(facts)\n(retract 2)\n(facts)\n\
                 (assert (said b))\n(run)\n(retract 3)\n(facts)\n(assert (fragile))\n(run)\n(facts)\n\
                 (modify 4 (size 40))\n(run)\n(facts)\n(modify 16 (size 1))\n(facts)\n(assert (big c))\n\
                 (assert (item (name c) (size 50)))\n(run)\n(facts)\n(retract 13)\n(facts)\n(retract 23)\n\
                 (facts)\n(retract 22)\n(facts)\n(exit)\n";
    let batch = format!("(load \"logical.clp\")\n{watch}{steps}");
    same_bytes(&dir, "logical", &batch, "");
    // Module-owned defglobals, deffunction scope, switch, loop-for-count ranges,
    // format to nil, fact duplication, default-dynamic.
    let batch = "(load \"constructs.clp\")\n(watch facts)\n(reset)\n(run)\n(facts)\n\
                 (printout t ?*count* crlf)\n(reset)\n(printout t ?*count* crlf)\n(exit)\n";
    same_bytes(&dir, "constructs", batch, "");
    // Redefinitions warn; with compilations unwatched, load prints a mark per construct.
    let batch =
        "(load \"redefine.clp\")\n(unwatch compilations)\n(load \"redefine.clp\")\n(clear)\n\
                 (load \"modules.clp\")\n(exit)\n";
    same_bytes(&dir, "redefine", batch, "");
}

/// The Debian examples that need modules, focus and `logical`: dilemma1 and
/// cam run as they are; wine and animal answer their questions from stdin.
#[test]
fn dilemma1_cam_wine_and_animal_print_what_clips_prints() {
    if !have_clips() {
        return;
    }
    let dir = examples();
    for name in ["dilemma1", "cam"] {
        same_bytes(&dir, name, &load_reset_run(&format!("{name}.clp")), "");
    }
    let wine = load_reset_run("wine.clp");
    same_bytes(
        &dir,
        "wine-red",
        &wine,
        "medium\nred\nfull\nstrong\nyes\nspicy\nmeat\n",
    );
    same_bytes(
        &dir,
        "wine-white",
        &wine,
        "sweet\nwhite\nlight\ndelicate\nno\npoultry\nyes\n",
    );
    let animal = load_reset_run("animal.clp");
    same_bytes(&dir, "animal-shark", &animal, "yes\nno\nyes\nno\n");
    same_bytes(&dir, "animal-penguin", &animal, "yes\nyes\nno\nyes\nno\n");
    same_bytes(&dir, "animal-leech", &animal, "no\nyes\nno\nyes\n");
}

/// The other Debian examples without COOL, with scripted answers (rpc is left
/// out: it plays with `(set-strategy random)`).
#[test]
fn usedcar_ttt_nematode_rx7_and_rpc_with_scripted_answers() {
    if !have_clips() {
        return;
    }
    let dir = examples();
    let ones = "1\n".repeat(200);
    same_bytes(&dir, "usedcar", &load_reset_run("usedcar.clp"), &ones);
    let moves = "1\n1\n2\n2\n3\n1\n1\n3\n2\n1\n3\n3\n1\n2\n2\n3\nno\n";
    same_bytes(&dir, "ttt", &load_reset_run("ttt.clp"), moves);
    let answers = format!("yes\nyes\npresent\n{}", "yes\n".repeat(40));
    same_bytes(&dir, "nematode", &load_reset_run("nematode.clp"), &answers);
    let answers = format!("1\n{}7\n", "no\n".repeat(30));
    same_bytes(&dir, "rx7", &load_reset_run("rx7.clp"), &answers);
    // The computer's moves come from the random strategy, so from the C
    // library's rand() as CLIPS calls it.
    let moves = "r\np\ns\nr\nr\np\nx\ns\np\np\nr\ns\nq\nn\nno\n";
    same_bytes(&dir, "rpc", &load_reset_run("rpc.clp"), moves);
}

/// `taskplan --format text` equals CLIPS running taskplan.clp on the
/// emitted facts, for the paper's products and seeded random ones.
#[test]
fn taskplan_text_is_what_clips_prints() {
    if !have_clips() {
        return;
    }
    let dir = Dir::new();
    std::fs::copy(
        format!("{}/src/taskplan/taskplan.clp", env!("CARGO_MANIFEST_DIR")),
        dir.path("taskplan.clp"),
    )
    .expect("copying the knowledge base");
    let mut products = vec![fixture("paper8.toml"), fixture("paper14.toml")];
    for (n, seed) in [(6, 1), (12, 2), (20, 3), (30, 4)] {
        products.push(
            dir.write(&format!("gen{n}.toml"), &generate(n, seed))
                .display()
                .to_string(),
        );
    }
    for (i, product) in products.iter().enumerate() {
        let seq = asmplan(
            &["sequence", product, "--quiet", "-o", "seq.json"],
            &dir.path(""),
        );
        assert_eq!(seq.code, 0, "{product}: {}", seq.stderr);
        let facts = asmplan(&["taskplan", "seq.json", "--emit-facts"], &dir.path(""));
        assert_eq!(facts.code, 0, "{}", facts.stderr);
        std::fs::write(dir.path(&format!("facts{i}.clp")), &facts.stdout).expect("writing facts");
        let ours = asmplan(&["taskplan", "seq.json", "--format", "text"], &dir.path(""));
        assert_eq!(ours.code, 0, "{}", ours.stderr);
        let batch =
            format!("(load* \"taskplan.clp\")\n(load* \"facts{i}.clp\")\n(reset)\n(run)\n(exit)\n");
        std::fs::write(dir.path("tp.bat"), batch).expect("writing the batch");
        let golden = clips("tp.bat", &dir.path(""), "");
        assert!(
            golden.contains("block 1: "),
            "{product}: CLIPS printed no plan:\n{golden}"
        );
        assert_eq!(
            ours.stdout, golden,
            "{product}: taskplan differs from CLIPS 6.30"
        );
    }
}

/// A program in Latin-1 (comments and strings in Spanish, as many are) runs, and its
/// strings print as the bytes they were, as CLIPS, which reads bytes, prints them.
#[test]
fn a_latin1_program_prints_its_own_bytes_as_clips_does() {
    if !have_clips() {
        return;
    }
    let dir = Dir::new();
    std::fs::write(
        dir.path("latin1.clp"),
        b"; comentario en espa\xf1ol: el a\xf1o\n\
          (defrule saludo => (printout t \"se\xf1or \" (str-length \"a\xf1o\") \" \" (upcase \"ni\xf1o\") crlf))\n",
    )
    .unwrap();
    std::fs::write(
        dir.path("latin1.bat"),
        "(load \"latin1.clp\")\n(reset)\n(run)\n(exit)\n",
    )
    .unwrap();
    let run = |program: &str, args: &[&str]| {
        std::process::Command::new(program)
            .args(args)
            .current_dir(dir.path(""))
            .output()
            .unwrap()
    };
    let golden = run("clips", &["-f2", "latin1.bat"]).stdout;
    let ours = run(env!("CARGO_BIN_EXE_asmplan"), &["rules", "latin1.bat"]);
    assert!(
        ours.status.success(),
        "{}",
        String::from_utf8_lossy(&ours.stderr)
    );
    assert!(golden.windows(5).any(|w| w == b"se\xf1or"), "{golden:?}");
    assert_eq!(ours.stdout, golden);
}

/// Error recovery: a batch file and a loaded file with many errors each print
/// CLIPS's messages (ids, text, blank lines, the `ERROR:` echo of the construct,
/// the `[PRCCODE4]` lines of a run-time error) on standard output and go on,
/// as CLIPS does; only the first command of a line runs.
#[test]
fn errors_are_printed_as_clips_prints_them_and_the_program_goes_on() {
    if !have_clips() {
        return;
    }
    let dir = probes(&["errors", "errors-load"]);
    let batch = std::fs::read_to_string(dir.path("errors.clp")).expect("the probe");
    same_bytes(&dir, "errors", &batch, "");
    // Loaded twice: CLIPS watches compilations in load by default, then not.
    let batch = "(load \"errors-load.clp\")\n(unwatch compilations)\n(clear)\n\
                 (load \"errors-load.clp\")\n(watch compilations)\n(load \"errors-load.clp\")\n\
                 (reset)\n(run)\n(facts)\n(exit)\n";
    same_bytes(&dir, "errors-load", batch, "");
}

/// `or` inside `exists` and inside `not (exists ...)`, under churn.
#[test]
fn exists_of_or_prints_what_clips_prints() {
    if !have_clips() {
        return;
    }
    let dir = probes(&["exists-or"]);
    let batch = "(load \"exists-or.clp\")\n(watch activations)\n(reset)\n(run)\n(retract 5)\n\
                 (assert (red 3))\n(retract 6)\n(agenda)\n(run)\n(retract 8 9)\n(assert (b 5))\n\
                 (agenda)\n(exit)\n";
    same_bytes(&dir, "exists-or", batch, "");
}

/// A function a pattern calls, trying to assert, retract, modify, build or
/// delete a rule while a fact (or a new rule) goes through the network.
#[test]
fn changes_during_pattern_matching_are_refused_as_clips_refuses_them() {
    if !have_clips() {
        return;
    }
    let dir = probes(&["during-match"]);
    let batch = "(load \"during-match.clp\")\n(reset)\n(run)\n(facts)\n\
                 (defrule after-facts (b ?y&:(add-one)) => (printout t \"after \" ?y crlf))\n\
                 (run)\n(rules)\n(assert (b 4))\n(run)\n(facts)\n(exit)\n";
    same_bytes(&dir, "during-match", batch, "");
}

/// Files opened for reading, standard input, the logical names CLIPS refuses,
/// and `format`'s directives and its checks of them.
#[test]
fn reading_files_and_format_print_what_clips_prints() {
    if !have_clips() {
        return;
    }
    let dir = probes(&["io"]);
    std::fs::write(
        dir.path("io-data.txt"),
        "red green \"a string\" 3.5\n(paren) x\n\nlast line\nafter\n",
    )
    .expect("writing the data file");
    let batch = std::fs::read_to_string(dir.path("io.clp")).expect("the probe");
    same_bytes(&dir, "io", &batch, "7 rest\nabc def\nline\nxyz\n");
}

/// `ppdefrule` and its siblings print each construct as CLIPS's pretty-printer
/// lays it out (the same layout as the `ERROR:` echo of a construct).
#[test]
fn ppdef_commands_print_what_clips_prints() {
    if !have_clips() {
        return;
    }
    let dir = probes(&["pretty"]);
    let mut batch = String::from("(load* \"pretty.clp\")\n");
    for (kind, names) in [
        ("defrule", "s r u v"),
        ("deftemplate", "f g"),
        ("deffacts", "d e"),
        ("defglobal", "g h"),
        ("deffunction", "ff gg"),
    ] {
        for name in names.split(' ') {
            batch += &format!("(pp{kind} {name})\n");
        }
    }
    batch += "(ppdefrule nosuch)\n(exit)\n";
    same_bytes(&dir, "pretty", &batch, "");
}

/// `save-facts` writes the facts one per line as CLIPS does (all of them, or
/// those of the named templates), into the output directory only; `str-explode`
/// and `wordp` are CLIPS's old names of `explode$` and `symbolp`.
#[test]
fn save_facts_writes_the_file_clips_writes() {
    if !have_clips() {
        return;
    }
    let dir = Dir::new();
    let batch = "(deftemplate p (slot x) (multislot y))\n(reset)\n\
                 (assert (a 1) (b \"x y\") (c 1.5 abc))\n(assert (p (x 1) (y a \"b c\")))\n\
                 (printout t (save-facts \"all.txt\") crlf)\n\
                 (printout t (save-facts \"some.txt\" local p a) crlf)\n\
                 (printout t (str-explode \"a b 1\") (wordp abc) (wordp \"abc\") crlf)\n\
                 (exit)\n";
    std::fs::write(dir.path("save.bat"), batch).expect("writing the batch");
    let golden = clips("save.bat", &dir.path(""), "");
    let files = ["all.txt", "some.txt"].map(|f| std::fs::read(dir.path(f)).expect("CLIPS's file"));
    for f in ["all.txt", "some.txt"] {
        std::fs::remove_file(dir.path(f)).expect("removing CLIPS's file");
    }
    let ours = asmplan(&["rules", "--out-dir", ".", "save.bat"], &dir.path(""));
    assert_eq!(ours.code, 0, "{}", ours.stderr);
    assert_eq!(ours.stdout, golden);
    for (f, theirs) in ["all.txt", "some.txt"].iter().zip(files) {
        let mine = std::fs::read(dir.path(f)).expect("our file");
        assert_eq!(
            String::from_utf8_lossy(&mine),
            String::from_utf8_lossy(&theirs),
            "{f}"
        );
    }
    // Without an output directory the program is refused, and nothing is written.
    std::fs::remove_file(dir.path("all.txt")).expect("removing our file");
    let refused = asmplan(&["rules", "save.bat"], &dir.path(""));
    assert_eq!(refused.code, 1);
    assert!(refused.stderr.contains("--out-dir"), "{}", refused.stderr);
    assert!(!std::path::Path::new(&dir.path("all.txt")).exists());
}

/// `fetch`, `print-region`, `get-region` and `toss` on help files the probe
/// writes itself: menus three deep, a root below the first, `$$` lines, the
/// current menu kept between calls, `^` and `?`, each refused file's
/// TEXTPRO message, and the argument checks.
#[test]
fn text_processing_matches_clips() {
    run_probe_writing_files("textpro", "Tendon-driven fingers.");
}
