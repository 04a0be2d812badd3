#!/usr/bin/env python3
"""Writes tests/hostile/cases.json, the hostile corpus that tests/cli/hostile.rs runs.

Each case is one run of asmplan in a scratch folder of its own: the command line, the
files it needs (text, copies of the fixtures, FIFOs, links, sparse files, generated
products and PNGs, JSON made by earlier runs and then edited), the exit code it must
end with and a regular expression its stderr must match. Run it again after changing
the cases: python3 tests/hostile/generate.py
"""

import json
import os
import re

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))

cases = []


def case(name, args, exit, stderr="", **extra):
    c = {"name": name, "args": args, "exit": exit, "stderr": stderr}
    c.update(extra)
    cases.append(c)


def fixture(name):
    with open(os.path.join(REPO, "fixtures", name), encoding="utf-8") as f:
        return f.read()


# clap's words: a bad value, or a negative number read as an unknown flag.
USAGE = r"^error: (invalid value|unexpected argument)"
PLACE = r"asmplan: [^\s:]+:\d+:\d+: \S"  # file:line:col: and a message

# --- 1. Options: every number is finite and in range (exit 2, naming the option). ---
seq14 = ["sequence", "{fixtures}/paper14.toml", "-q"]
for opt, values in {
    "--runs": ["0", "-1", "1000000000", "18446744073709551616", "x"],
    "--population": ["0", "1", "100000000"],
    "--crossover": ["NaN", "inf", "-0.5", "1.5"],
    "--mutation": ["NaN", "-inf", "2"],
    "--generations": ["0", "1e9", "99999999999"],
    "--time-limit": ["NaN", "inf", "1e308", "-1", "0"],
    "--exact-limit": ["-5", "1e12", "100000000000"],
    "--seed": ["-1", "18446744073709551616"],
}.items():
    for v in values:
        named = "" if v.startswith("-") else ".*" + re.escape(opt)
        case(f"options/sequence{opt}={v}", seq14 + [opt, v], 2, USAGE + named)
for v in ["100000", "-1", "NaN"]:
    named = "" if v.startswith("-") else ".*--threads"
    case(f"options/threads={v}", ["--threads", v] + seq14, 2, USAGE + named)
loc = ["locate", "scene.png", "--template", "p=t.png"]
loc_files = [{"path": "scene.png", "png": [200, 150]}, {"path": "t.png", "png": [40, 30]}]
for opt, values in {
    "--levels": ["0", "9", "-1"],
    "--scales": ["1e300,1e300", "0,1", "NaN,1", "1.2,0.8", "1", "0.1,1"],
    "--max-matches": ["0", "1000000"],
    "--threshold": ["NaN", "inf", "1001", "-2000"],
}.items():
    for v in values:
        case(f"options/locate{opt}={v}", loc + [opt, v], 2, USAGE, files=loc_files)
ins = ["inspect", "a.png", "--reference", "a.png"]
ins_files = [{"path": "a.png", "png": [120, 100]}]
for opt, values in {
    "--threshold": ["NaN", "-inf", "5000"],
    "--search": ["18446744073709551615", "257", "-1"],
    "--tile": ["0", "7", "1000000"],
    "--roi": ["1,1,18446744073709551615,18446744073709551615", "1,2,3", "a,b,c,d", "-1,0,10,10"],
}.items():
    for v in values:
        case(f"options/inspect{opt}={v}", ins + [opt, v], 2, USAGE, files=ins_files)
for opt, values in {
    "--max-firings": ["0", "-1", "1e20"],
    "--max-facts": ["0", "100000000000"],
    "--max-depth": ["0", "1000000"],
    "--max-steps": ["0", "NaN"],
}.items():
    for v in values:
        case(f"options/rules{opt}={v}", ["rules", "p.clp", opt, v], 2, USAGE,
             files=[{"path": "p.clp", "text": "(printout t 1 crlf)"}])
for opt, v in [("--max-firings", "0"), ("--max-steps", "-3")]:
    case(f"options/taskplan{opt}={v}", ["taskplan", "seq.json", opt, v], 2, USAGE,
         files=[{"path": "seq.json", "text": "{}"}])
case("options/grasp-sweep-steps-0", ["grasp", "{fixtures}/finger.toml", "--sweep", "object.radius=0.01:0.02:0"], 2, USAGE)
case("options/grasp-sweep-nan", ["grasp", "{fixtures}/finger.toml", "--sweep", "object.radius=NaN:0.02:3"], 2, USAGE)

# --- 2. What an input path may be: regular files only, capped, never blocking. ---
readers = {
    "sequence": ["sequence", "{in}", "-q"],
    "taskplan": ["taskplan", "{in}"],
    "grasp": ["grasp", "{in}"],
    "calibrate": ["calibrate", "{in}"],
    "locate-scene": ["locate", "{in}", "--template", "p=t.png"],
    "locate-template": ["locate", "scene.png", "--template", "p={in}"],
    "inspect": ["inspect", "{in}", "--reference", "scene.png"],
    "bind-plan": ["bind", "{in}", "parts.json"],
    "robot-program": ["robot", "{in}"],
    "robot-cell": ["robot", "program.json", "--cell", "{in}"],
    "rules": ["rules", "{in}"],
    "taskplan-rules": ["taskplan", "seq.json", "--rules", "{in}"],
}
common = [{"path": "scene.png", "png": [200, 150]}, {"path": "t.png", "png": [40, 30]},
          {"path": "parts.json", "text": "{}"}, {"path": "seq.json", "text": "{}"}]
kinds = {
    "missing": ({}, r"cannot read the file: no such file"),
    "folder": ({"dir": True}, r"not a regular file \(a folder\)|cannot read"),
    "fifo": ({"fifo": True}, r"not a regular file \(a FIFO\)"),
    "dev-zero-link": ({"link": "/dev/zero"}, r"not a regular file \(a character device\)"),
    "huge-sparse": ({"sparse": 300 << 20}, r"larger than asmplan reads"),
}
for reader, args in readers.items():
    for kind, (spec, pattern) in kinds.items():
        files = list(common)
        if kind != "missing":
            files.append(dict({"path": "input"}, **spec))
        a = [x.replace("{in}", "input") for x in args]
        extra = {}
        if reader == "taskplan-rules":
            files = [f for f in files if f["path"] != "seq.json"] + [{"path": "seq.json", "json_from": "seq0.json"}]
            extra["setup"] = [["sequence", "{fixtures}/paper8.toml", "-q", "-o", "seq0.json"]]
        case(f"inputs/{reader}/{kind}", a, 1, pattern, files=files, seconds=10, **extra)
for reader in ["sequence", "grasp", "calibrate", "taskplan", "bind-plan", "robot-program"]:
    files = list(common) + [{"path": "input", "text": "\u00ff\u00fe garbage \x00\x01 ((("}]
    a = [x.replace("{in}", "input") for x in readers[reader]]
    case(f"inputs/{reader}/garbage", a, 1, r"asmplan: input", files=files)
    files = list(common) + [{"path": "input", "text": ""}]
    # Every key of finger.toml has a default: an empty file is the default finger.
    if reader == "grasp":
        case(f"inputs/{reader}/empty", a, 0, "", files=files)
    else:
        case(f"inputs/{reader}/empty", a, 1, r"asmplan: input", files=files)
case("inputs/rules-stdin", ["rules", "-"], 0, "", stdin="(printout t \"from stdin\" crlf)")
case("inputs/sequence-bom", ["sequence", "p.toml", "-q"], 0, "",
     files=[{"path": "p.toml", "text": "\ufeff" + fixture("paper8.toml")}])
case("inputs/calibrate-bom", ["calibrate", "p.toml"], 0, "",
     files=[{"path": "p.toml", "text": "\ufeff" + fixture("points.toml")}])
case("inputs/json-bom", ["taskplan", "seq.json"], 0, "",
     setup=[["sequence", "{fixtures}/paper8.toml", "-q", "-o", "plain.json"]],
     files=[{"path": "seq.json", "json_from": "plain.json", "bom": True}])
case("inputs/templates-folder-fifo", ["locate", "scene.png", "--templates", "tpl"], 1,
     r"not a regular file \(a FIFO\)",
     files=[{"path": "scene.png", "png": [200, 150]}, {"path": "tpl/a.png", "fifo": True}])
case("inputs/bind-two-stdin", ["bind", "-", "-"], 1, "standard input", stdin="{}")

# --- 3. Outputs: all or nothing, never through a link or onto a device. ---
seq8 = ["sequence", "{fixtures}/paper8.toml", "-q"]
case("outputs/dev-null", seq8 + ["-o", "/dev/null"], 1, r"-o /dev/null: not a regular file")
case("outputs/folder", seq8 + ["-o", "d"], 1, r"not a regular file \(a folder\)", files=[{"path": "d", "dir": True}])
case("outputs/fifo", seq8 + ["-o", "f"], 1, r"not a regular file \(a FIFO\)", files=[{"path": "f", "fifo": True}])
case("outputs/link-to-victim", seq8 + ["-o", "l"], 1, r"symbolic link", files=[{"path": "l", "link": "{outside}/victim"}])
case("outputs/read-only", seq8 + ["-o", "ro.json"], 1, r"read-only",
     files=[{"path": "ro.json", "text": "old", "readonly": True}])
case("outputs/no-folder", seq8 + ["-o", "no/such/out.json"], 1, r"does not exist")
case("outputs/same-path-twice", seq8 + ["-o", "x.svg", "--plot", "x.svg"], 1, r"both name", keep=["x.svg"])
case("outputs/same-path-two-spellings", seq8 + ["-o", "./x.svg", "--plot", "x.svg"], 1, r"both name", keep=["x.svg"])
case("outputs/grasp-csv-and-o", ["grasp", "{fixtures}/finger.toml", "--csv", "x", "-o", "x"], 1, r"both name", keep=["x"])
case("outputs/plot-fails-keeps-o", seq8 + ["-o", "out.json", "--plot", "p.gif"], 1, r"plot", keep=["out.json"])
case("outputs/overlay-link", ["locate", "scene.png", "--template", "p=t.png", "--overlay", "o.png", "--threshold", "-1000"],
     1, r"symbolic link", files=loc_files + [{"path": "o.png", "link": "{outside}/victim"}])
case("outputs/failing-run-keeps-o", ["sequence", "bad.toml", "-o", "out.json"], 1, r"bad.toml",
     files=[{"path": "bad.toml", "text": "name = 1"}], keep=["out.json"])
case("outputs/locate-exit3-writes-parts", ["locate", "scene.png", "--template", "p=t.png", "-o", "parts.json"],
     3, r"No match found", files=[{"path": "scene.png", "png": [200, 150]}, {"path": "t.png", "png": [40, 30], "seed": 2}])
case("outputs/report-onto-link", ["report", ".", "-o", "r.html"], 1, r"symbolic link",
     files=[{"path": "r.html", "link": "{outside}/victim"}])
case("outputs/demo-onto-file", ["demo", "--out", "f"], 1, r"not a folder", files=[{"path": "f", "text": "x"}], seconds=30)
case("outputs/stdout-full", seq8, 1, r"writing standard output", stdout="/dev/full")
case("outputs/rules-stdout-full", ["rules", "p.clp"], 1, r"cannot write the output", stdout="/dev/full",
     files=[{"path": "p.clp", "text": "(printout t \"hello\" crlf)"}])

# --- 4. product.toml and the other TOML files, cut and corrupted. ---
def toml_cases(stem, text, args, key):
    for cut in sorted({len(text) * k // 9 for k in range(1, 9)}):
        cut_text = text[:cut]
        # A cut may land where the rest still parses; only a cut mid-value must fail.
        if cut_text.rstrip().endswith("="):
            case(f"toml/{stem}/cut-after-equals-{cut}", args, 1, PLACE, files=[{"path": "in.toml", "text": cut_text}])
    eq = text.index("\n" + key + " = ") + len(key) + 4
    end = text.index("\n", eq)
    for label, value in [("nan", "nan"), ("inf", "inf"), ("huge", "1e308"), ("neg", "-1"),
                         ("string", '"x"'), ("array", "[1, 2, [3]]"), ("table", "{ a = 1 }")]:
        case(f"toml/{stem}/value-{label}", args, 1, r"asmplan: in.toml", files=[
            {"path": "in.toml", "text": text[:eq] + value + text[end:]}])
    case(f"toml/{stem}/json-instead", args, 1, r"looks like JSON", files=[{"path": "in.toml", "text": '{"name": "x"}'}])
    case(f"toml/{stem}/unknown-key", args, 1, r"unknown field", files=[{"path": "in.toml", "text": "zzz = 1\n" + text}])
    case(f"toml/{stem}/cut-after-tool-equals", args, 1, PLACE + ".*(missing|cut short|expected|invalid)",
         files=[{"path": "in.toml", "text": text.split("\n")[0] + "\nkey ="}])


toml_cases("product", fixture("paper14.toml"), ["sequence", "in.toml", "-q"], "tool")
toml_cases("finger", fixture("finger.toml"), ["grasp", "in.toml"], "spring")
toml_cases("gripper", fixture("gripper.toml"), ["grasp", "in.toml"], "link_radius")
toml_cases("points", fixture("points.toml"), ["calibrate", "in.toml"], "pixel")
toml_cases("cell", fixture("cell.toml"), ["robot", "program.json", "--cell", "in.toml"], "safe_z_mm")

p8 = fixture("paper8.toml")
for label, old, new, pattern in [
    ("id-zero", "id = 1\n", "id = 0\n", "positive integer"),
    ("id-huge", "id = 1\n", "id = 99999999999\n", "positive integer"),
    ("count-huge", "count = 4", "count = 100000", "more than"),
    ("name-quote", 'name = "base"', 'name = "ba\\"se"', "CLIPS symbol"),
    ("name-paren", 'name = "base"', 'name = "ba(se)"', "CLIPS symbol"),
    ("name-variable", 'name = "base"', 'name = "?x"', "CLIPS symbol"),
    ("name-crlf", 'name = "base"', 'name = "crlf"', "control character"),
    ("name-newline", 'name = "base"', 'name = "ba\\nse"', "CLIPS symbol"),
    ("name-long", 'name = "base"', 'name = "' + "b" * 500 + '"', "at most"),
    ("requirement-injection", 'name = "base"', 'name = "base"\nrequirement = "none) (step 1 1 pick \\"INJECTED STEP\\")"', "not one of"),
    ("requirement-typo", 'name = "base"', 'name = "base"\nrequirement = "manul"', "did you mean \"manual\""),
    ("tool-zero", "tool = 1\n", "tool = 0\n", "numbered from 1"),
    ("base-with-predecessor", "base = 1\n", "base = 2\n", "never be placed"),
    ("direction-bad", 'direction = "z-"', 'direction = "down"', "not one of"),
    ("cycle", "after = [1]\n", "after = [1, 8]\n", "cycle|no component"),
    ("after-self", "after = [1]\n", "after = [2]\n", "itself|cycle"),
    ("weights-nan", "base = 1\n", "base = 1\n[weights]\ndirection = nan\n", "not in"),
]:
    assert old in p8, label
    case(f"product/{label}", ["sequence", "p.toml", "-q"], 1, pattern, files=[
        {"path": "p.toml", "text": p8.replace(old, new, 1)}])
case("product/no-components", ["sequence", "p.toml", "-q"], 1, "no components",
     files=[{"path": "p.toml", "text": 'name = "x"\nbase = 1\n'}])
case("product/too-many-components", ["sequence", "p.toml", "-q"], 1, "at most 5000",
     files=[{"path": "p.toml", "product": [5001, 1]}], seconds=20)

# --- 5. Bounded work in sequence. ---
case("sequence/5000-parts-time-limit", ["sequence", "p.toml", "-q", "--time-limit", "5", "--no-exact", "-o", "o.json"], 0,
     "", files=[{"path": "p.toml", "product": [5000, 1]}], seconds=12, creates=["o.json"])
case("sequence/2000-parts-time-limit", ["sequence", "p.toml", "-q", "--time-limit", "3", "-o", "o.json"], 0,
     "", files=[{"path": "p.toml", "product": [2000, 2]}], seconds=8, creates=["o.json"])
case("sequence/100-parts-exact-time-limit", ["sequence", "p.toml", "-q", "--time-limit", "3", "-o", "o.json"], 0,
     "", files=[{"path": "p.toml", "product": [100, 1]}], seconds=6, creates=["o.json"])
case("sequence/100-parts-algorithm-exact-time-limit", ["sequence", "p.toml", "-q", "--algorithm", "exact", "--time-limit", "2"], 0,
     "", files=[{"path": "p.toml", "product": [100, 1]}], seconds=5)
case("sequence/compare-time-limit", ["sequence", "p.toml", "-q", "--runs", "10", "--compare", "sga-paper", "--time-limit", "2"], 0,
     "", files=[{"path": "p.toml", "product": [100, 3]}], seconds=5)
case("sequence/evaluate-repeat", seq8 + ["--evaluate", "1,1,1"], 1, r"--evaluate")

# --- 6. JSON documents, edited. ---
mk_seq = [["sequence", "{fixtures}/paper8.toml", "-q", "-o", "seq0.json"]]
for label, pointer, value, pattern in [
    ("requirement-injection", "/product/components/0/requirement", 'none) (step 1 1 pick "INJECTED STEP")', "is not one of"),
    ("requirement-crlf", "/product/components/0/requirement", "crlf", "is not one of"),
    ("tool-zero", "/product/components/0/tool", 0, "numbered from 1"),
    ("name-quote", "/product/components/0/name", 'ba"se', "CLIPS symbol"),
    ("name-paren", "/product/components/0/name", "base)(", "CLIPS symbol"),
    ("name-newline", "/product/components/0/name", "ba\nse", "CLIPS symbol"),
    ("name-variable", "/product/components/0/name", "?x", "CLIPS symbol"),
    ("sequence-repeat", "/best/sequence", [1, 1, 1], "permutation"),
    ("sequence-short", "/best/sequence", [1], "permutation"),
    ("schema-other", "/schema", "asmplan/locate/v1", "schema is"),
    ("count-zero", "/product/components/0/count", 0, "count"),
    ("id-negative", "/product/components/0/id", -1, "invalid value|expected"),
    ("weights-big", "/product/weights/direction", 5.0, "not in"),
    ("direction-bad", "/product/components/0/direction", "up", "unknown variant|direction"),
]:
    case(f"json/seq/{label}", ["taskplan", "seq.json"], 1, pattern, setup=mk_seq,
         files=[{"path": "seq.json", "json_from": "seq0.json", "set": [[pointer, value]]}])
case("json/seq/product-name-quotes-ok", ["taskplan", "seq.json", "--format", "text"], 0, "", setup=mk_seq,
     files=[{"path": "seq.json", "json_from": "seq0.json", "set": [["/product/name", 'a "quoted" (name) ?x crlf\n; (deffacts x)']]}])
case("json/toml-instead", ["taskplan", "seq.json"], 1, "looks like TOML", files=[{"path": "seq.json", "text": 'name = "x"\n'}])

mk_plan = mk_seq + [["taskplan", "seq0.json", "-o", "plan0.json"],
                    ["calibrate", "{fixtures}/points.toml", "-o", "calib.json"],
                    ["locate", "scene.png", "--template", "base=t.png", "--template", "other=t.png",
                     "--threshold", "-1000", "--calibration", "calib.json", "-o", "parts0.json"]]
plan_files = [{"path": "scene.png", "png": [200, 150]}, {"path": "t.png", "png": [40, 30]}]
for label, doc, pointer, value, pattern in [
    ("unknown-action", "plan", "/steps/1/action", "launch_missiles", "not one of"),
    ("unknown-component", "plan", "/steps/1/component", 99, "not in the plan's product"),
    ("sequence-repeat", "plan", "/sequence", [1, 1, 1, 1, 1, 1, 1, 1], "more than once"),
    ("sequence-missing", "plan", "/sequence", [1, 2, 3], "not an order"),
    ("coordinate-huge", "parts", "/parts/0/matches/0/x", 1e308, "within"),
    ("coordinate-mm-huge", "parts", "/parts/0/matches/0/x_mm", 1e300, "within"),
    ("duplicate-part", "parts", "/parts/1/name", "base", "listed twice"),
]:
    files = plan_files + [
        {"path": "plan.json", "json_from": "plan0.json", "set": [[pointer, value]] if doc == "plan" else []},
        {"path": "parts.json", "json_from": "parts0.json", "set": [[pointer, value]] if doc == "parts" else []},
    ]
    case(f"json/bind/{label}", ["bind", "plan.json", "parts.json", "-o", "out.json"], 1, pattern,
         setup=mk_plan, files=files, keep=["out.json"])
case("json/calib-all-zero", ["locate", "scene.png", "--template", "p=t.png", "--calibration", "c.json"], 1, "singular",
     files=loc_files + [{"path": "c.json", "text": json.dumps({"schema": "asmplan/calibrate/v1", "homography": [[0, 0, 0], [0, 0, 0], [0, 0, 1]], "points": [], "rms_mm": 0, "max_mm": 0})}])
case("json/calib-nan", ["locate", "scene.png", "--template", "p=t.png", "--calibration", "c.json"], 1, "not valid JSON|finite",
     files=loc_files + [{"path": "c.json", "text": '{"schema": "asmplan/calibrate/v1", "homography": [[NaN, 0, 0], [0, 1, 0], [0, 0, 1]], "points": [], "rms_mm": 0, "max_mm": 0}'}])
for label, place, pattern in [("nan", '{"part": "base", "x_mm": NaN, "y_mm": 0}', "not valid JSON"),
                              ("huge", '{"part": "base", "x_mm": 1e308, "y_mm": 0}', "within"),
                              ("twice", '{"part": "base", "x_mm": 1, "y_mm": 0}, {"part": "base", "x_mm": 1, "y_mm": 0}', "same point")]:
    case(f"json/fixture-{label}", ["bind", "plan.json", "parts.json", "--fixture", "f.json"], 1, pattern,
         setup=mk_plan, files=plan_files + [
             {"path": "plan.json", "json_from": "plan0.json"}, {"path": "parts.json", "json_from": "parts0.json"},
             {"path": "f.json", "text": '{"schema": "asmplan/fixture/v1", "places": [' + place + "]}"}])

# --- 7. Calibration points that cannot fix a homography. ---
def points(pairs):
    return "".join(f"[[point]]\npixel = [{p[0]}, {p[1]}]\nworld = [{w[0]}, {w[1]}]\n" for p, w in pairs)


for label, pairs, pattern in [
    ("huge", [((1e308, 1e308), (-1e308, 1e308)), ((-1e308, 1e308), (1e308, 1e308)),
              ((1e308, -1e308), (1e308, -1e308)), ((-1e308, -1e308), (-1e308, -1e308))], "beyond"),
    ("three", [((0, 0), (0, 0)), ((1, 0), (1, 0)), ((0, 1), (0, 1))], "four or more"),
    ("collinear", [((0, 0), (0, 0)), ((1, 1), (1, 0)), ((2, 2), (0, 1)), ((3, 3), (1, 1))], "collinear"),
    ("repeated", [((0, 0), (0, 0)), ((0, 0), (1, 0)), ((2, 0), (0, 1)), ((3, 3), (1, 1))], "repeats"),
    ("tiny", [((0, 0), (0, 0)), ((1e-300, 0), (1, 0)), ((0, 1e-300), (0, 1)), ((1e-300, 1e-300), (1, 1))], "collinear|repeats|fix"),
]:
    case(f"calibrate/{label}", ["calibrate", "p.toml"], 1, pattern, files=[{"path": "p.toml", "text": points(pairs)}], seconds=10)
case("calibrate/many-points", ["calibrate", "p.toml"], 1, "at most", files=[{"path": "p.toml", "text": points(
    [((i, i * i % 997), (i * 2, i % 13)) for i in range(10001)])}], seconds=15)

# --- 8. Images. ---
for w, h in [(1, 1), (1000, 1), (1, 900), (5, 500), (8, 200), (20, 400)]:
    case(f"images/template-{w}x{h}", ["locate", "scene.png", "--template", "p=t.png"], 1, "pixels|too thin",
         files=[{"path": "scene.png", "png": [1296, 966]}, {"path": "t.png", "png": [w, h]}], seconds=20)
case("images/template-larger-than-scene", ["locate", "scene.png", "--template", "p=t.png"], 1, "larger than the image",
     files=[{"path": "scene.png", "png": [100, 80]}, {"path": "t.png", "png": [120, 90]}])
case("images/truncated", ["inspect", "a.png", "--reference", "a.png"], 1, "truncated|corrupt|not an image",
     files=[{"path": "a.png", "text": "\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\x00\x00\x01\x00"}])
case("images/not-an-image", ["inspect", "a.png", "--reference", "a.png"], 1, "not an image",
     files=[{"path": "a.png", "text": "hello, I am text"}])
case("images/iccp-bomb", ["inspect", "a.png", "--reference", "a.png", "--search", "2", "--tile", "16"], 0, "",
     files=[{"path": "a.png", "iccp_bomb": True}], seconds=20)
case("images/stage-size-differs", ["inspect", "a.png", "--reference", "b.png"], 1, "but the reference",
     files=[{"path": "a.png", "png": [120, 100]}, {"path": "b.png", "png": [100, 120]}])
case("images/roi-outside", ["inspect", "a.png", "--reference", "a.png", "--roi", "100,100,1000,1000"], 1, "does not fit",
     files=[{"path": "a.png", "png": [120, 100]}])
case("images/toml-as-png", ["inspect", "a.png", "--reference", "a.png"], 1, "not an image",
     files=[{"path": "a.png", "copy": "fixtures/points.toml"}])

# --- 9. Rule programs: bounded, sandboxed. ---
def rules(name, program, exit, pattern, args=(), seconds=20, **extra):
    case(f"rules/{name}", ["rules", "p.clp"] + list(args), exit, pattern,
         files=[{"path": "p.clp", "text": program}] + extra.pop("files", []), seconds=seconds, **extra)


rules("nested-plus", "(printout t " + "(+ 1 " * 5000 + "0" + ")" * 5000 + " crlf)", 1, "nested deeper")
rules("nested-parens", "(" * 50000 + ")" * 50000, 1, "nested deeper")
# CLIPS waits for the rest of an unclosed form and so prints nothing; asmplan says why.
rules("unclosed", "(printout t " * 20, 0, "the file ends inside this form")
rules("unclosed-strict", "(printout t " * 20, 1, "never closed", args=["--strict"])
rules("batch-self", '(batch "p.clp")', 1, "nested deeper than 32")
rules("load-self", '(load "p.clp")', 1, "Expected the beginning", args=["--strict"])
rules("load-self-recovers", '(load "p.clp")', 0, "went on after 1 error")
rules("format-precision", '(printout t (format nil "%.2000000000f" 1.0))', 1, "more than 10000")
rules("format-width", '(printout t (format nil "%2000000000d" 1))', 1, "more than 10000")
rules("format-width-overflow", '(printout t (format nil "%99999999999999999999999d" 1))', 1, "more than 10000")
rules("while-true", "(while TRUE (bind ?x 1))", 1, "max-steps")
rules("loop-for-count-huge", "(loop-for-count (?i 1 100000000000) (bind ?x ?i))", 1, "max-steps")
rules("recursion", "(deffunction f (?n) (f (+ ?n 1)))\n(f 1)", 1, "deeper than")
rules("recursion-deep-allowed", "(deffunction f (?n) (if (> ?n 0) then (+ 1 (f (- ?n 1))) else 0))\n(printout t (f 9000) crlf)",
      0, "", args=["--max-depth", "10000"])
rules("generic-recursion", "(defmethod f ((?n INTEGER)) (f (+ ?n 1)))\n(f 1)", 1, "deeper than")
rules("generic-query-recursion", "(defmethod g ((?x (g ?x))) 1)\n(g 1)", 1, "deeper than")
rules("generic-override-loop", "(defmethod k ((?x INTEGER)) (override-next-method ?x))\n"
      "(defmethod k ((?x NUMBER)) (k ?x))\n(k 1)", 1, "deeper than")
rules("generic-index-huge", "(defmethod m 70000 (?x) 1)", 1, "GENRCPSR6", args=["--strict"])
rules("multifield-doubling", "(deffacts d (m a))\n(defrule grow ?f <- (m $?x) => (retract ?f) (assert (m $?x $?x)))\n(reset)\n(run)",
      1, "at most|more than")
# The two heaviest rules cases (a string doubled up to the length limit; three million
# firings) take 10-14 s on a busy 2-core machine while other cases run beside them:
# their limit is a guard against a hang, with room for that.
rules("string-doubling", '(deffunction double ()\n  (bind ?s "ab")\n  (while TRUE (bind ?s (str-cat ?s ?s))))\n(double)',
      1, "longer than|max-steps", seconds=40)
rules("create-doubling", "(deffunction grow () (bind ?m (create$ a)) (while TRUE (bind ?m (create$ ?m ?m))))\n(grow)", 1, "more than")
rules("churn-flat-memory", "(deffacts d (n 0))\n(defrule r ?f <- (n ?i&:(< ?i 3000000)) => (retract ?f) (assert (n (+ ?i 1))))\n(reset)\n(run)",
      0, "", seconds=40)
rules("facts-cap", "(loop-for-count (?i 1 3000000) (assert (x ?i)))", 1, "max-facts")
rules("firings-cap", "(deffacts d (n 0))\n(defrule r ?f <- (n ?i) => (retract ?f) (assert (n (+ ?i 1))))\n(reset)\n(run)",
      1, "max-firings", args=["--max-firings", "100000"])
rules("batch-dev-zero", '(batch "/dev/zero")', 1, "outside the folders")
rules("batch-etc-passwd", '(batch "/etc/passwd")', 1, "outside the folders")
rules("load-outside", '(load "{outside}/secret.clp")', 1, "outside the folders", stderr_not="SECRET")
rules("load-link-outside", '(batch "link.clp")', 1, "outside the folders", files=[{"path": "link.clp", "link": "{outside}/secret.clp"}])
rules("load-dotdot", '(batch "../outside/secret.clp")', 1, "outside the folders")
rules("fetch-outside", '(fetch "{outside}/secret.clp")', 1, "outside the folders", stderr_not="SECRET")
rules("fetch-dev-zero", '(fetch "/dev/zero")', 1, "outside the folders")
rules("fetch-missing", '(printout t (fetch "nothing.txt") crlf)', 0, "")
rules("batch-allowed-dir", '(batch "{outside}/secret.clp")', 0, "", args=["--allow-read", "{outside}"])
rules("open-without-out-dir", '(open "x.txt" f "w")', 1, "out-dir")
rules("open-dotdot", '(open "../x.txt" f "w")', 1, "plain relative", args=["--out-dir", "out"])
rules("open-absolute", '(open "/tmp/x.txt" f "w")', 1, "plain relative", args=["--out-dir", "out"])
rules("save-facts-without-out-dir", '(save-facts "x.txt")', 1, "out-dir")
rules("save-facts-dotdot", '(save-facts "../x.txt")', 1, "plain relative", args=["--out-dir", "out"])
rules("save-facts-link-file", '(save-facts "l")', 1, "symbolic link",
      args=["--out-dir", "out"], files=[{"path": "out/l", "link": "{outside}/victim"}])
rules("open-link-file", '(open "l" f "w") (printout f "PWNED" crlf) (close f)', 1, "symbolic link",
      args=["--out-dir", "out"], files=[{"path": "out/l", "link": "{outside}/victim"}])
rules("open-link-dir", '(open "ldir/x" f "w") (printout f "PWNED" crlf) (close f)', 1, "symbolic link",
      args=["--out-dir", "out"], files=[{"path": "out/ldir", "link": "{outside}/folder"}])
rules("open-hard-link", '(open "h" f "w") (printout f "PWNED") (close f)', 1, "single name",
      args=["--out-dir", "out"], files=[{"path": "out/h", "hardlink": "{outside}/victim"}])
rules("open-read-outside", '(open "{outside}/secret.clp" f "r") (printout t (readline f))', 1,
      "outside the folders", stderr_not="SECRET")
rules("open-read-link", '(open "link.clp" f) (printout t (readline f))', 1, "outside the folders",
      stderr_not="SECRET", files=[{"path": "link.clp", "link": "{outside}/secret.clp"}])
rules("open-read-many", '(loop-for-count (?i 1 9) (open "p.clp" (sym-cat f ?i) "r"))', 1, "more than 8")
rules("remove-without-out-dir", '(remove "x.txt")', 1, "out-dir")
rules("remove-dotdot", '(remove "../outside/victim")', 1, "plain relative", args=["--out-dir", "out"])
rules("remove-link", '(remove "l")', 1, "symbolic link",
      args=["--out-dir", "out"], files=[{"path": "out/l", "link": "{outside}/victim"}])
rules("remove-through-link-dir", '(remove "ldir/victim")', 1, "symbolic link",
      args=["--out-dir", "out"], files=[{"path": "out/ldir", "link": "{outside}"}])
rules("rename-out-of-out-dir", '(rename "a.txt" "../a.txt")', 1, "plain relative",
      args=["--out-dir", "out"], files=[{"path": "out/a.txt", "text": "a"}])
rules("cardinality-huge-minimum", "(deftemplate t (multislot s (cardinality 999999999999 ?VARIABLE)))\n(assert (t))",
      1, "derived default of 999999999999 fields", args=["--strict"])
rules("wildcard-splice-bounded", "(deffunction f ($?r) (length$ ?r))\n(defglobal ?*m* = (create$))\n"
      "(loop-for-count (?i 1 19) (bind ?*m* (create$ ?*m* ?*m* 1)))\n(printout t (length$ ?*m*) crlf)\n"
      "(f" + " ?*m*" * 10 + ")", 1, "wildcard arguments")
# Deleting 3000 deffunctions that call each other and the rules that call them: one
# pass over the constructs, not one per deletion.
rules("undefine-many-at-once", "\n".join(
    ["(deffunction f0 () 0)"] + [f"(deffunction f{i} () (f{i - 1}))" for i in range(1, 3000)]
    + [f"(defrule r{i} (a {i} ?x) => (f{i}))" for i in range(3000)]
    + ["(reset)", "(assert (a 5 1))", "(undeffunction *)", "(undefrule *)", "(undeffunction *)", "(undeffacts *)",
       '(printout t (length$ (get-deffunction-list)) " " (length$ (get-defrule-list)) crlf)']), 0, "")
# CLIPS ignores a reset called while one runs; so does asmplan (it used to recurse).
rules("deffacts-reset-inside", "(deffacts first (fact1 =(reset)))\n(reset)\n(facts)", 0, "")
rules("secret-not-echoed", '(batch "/etc/shadow")', 1, "outside the folders|no such file", stderr_not="root:")
case("rules/taskplan-while-true", ["taskplan", "seq.json", "--rules", "loop.clp"], 1, "loop.clp.*max-steps",
     setup=mk_seq, files=[{"path": "seq.json", "json_from": "seq0.json"},
                          {"path": "loop.clp", "text": "(defrule spin (component (id 1)) => (while TRUE (bind ?x 1)))"}])
case("rules/taskplan-runtime-error-names-file", ["taskplan", "seq.json", "--rules", "bad.clp"], 1, "bad.clp",
     setup=mk_seq, files=[{"path": "seq.json", "json_from": "seq0.json"},
                          {"path": "bad.clp", "text": "(defrule oops (component (id 1)) => (printout t (/ 1 nothing) crlf))"}])

# --- 9b. robot: programs and cells that must not hang, blow up or pass silently. ---
def program(picks, x=450.0, tool="gripper 1", place_source="fixture"):
    steps = [{"block": 1, "component": 1, "action": "take_tool", "text": "take", "tool": tool}]
    for k in range(picks):
        t = {"name": "plate", "source": "vision", "x_mm": x, "y_mm": -100.0 + (k % 5) * 40.0, "angle_deg": 13.0 * k}
        p = {"name": "jig:plate", "source": place_source, "x_mm": 420.0, "y_mm": 220.0, "angle_deg": 0.0}
        if place_source == "taught":
            p = {"name": "jig:plate", "source": "taught"}
        steps += [{"block": 1, "component": 1, "action": "locate", "text": "see", "targets": [t]},
                  {"block": 1, "component": 1, "action": "pick", "text": "pick"},
                  {"block": 1, "component": 1, "action": "locate_place", "text": "jig", "targets": [p]},
                  {"block": 1, "component": 1, "action": "place", "text": "place"}]
    steps += [{"block": 1, "component": 1, "action": "return_tool", "text": "return", "tool": tool},
              {"block": 2, "component": 0, "action": "done", "text": "done"}]
    return json.dumps({"schema": "asmplan/program/v1", "product": "plates", "sequence": [1],
                       "complete": True, "steps": steps})

case("robot/coordinate-huge", ["robot", "p.json", "-o", "r.json"], 3, r"step 3: plate\(1\) pick: the wrist centre would be",
     files=[{"path": "p.json", "text": program(1, x=1e300)}], keep=[])
case("robot/taught-place", ["robot", "p.json"], 1, r"taught point without coordinates",
     files=[{"path": "p.json", "text": program(1, place_source="taught")}])
case("robot/unknown-tool", ["robot", "p.json"], 1, r"does not list",
     files=[{"path": "p.json", "text": program(1, tool="gripper 9")}])
case("robot/unknown-action", ["robot", "p.json"], 1, r"not one of",
     files=[{"path": "p.json", "text": program(1).replace('"pick"', '"grab"', 1)}])
case("robot/pick-without-locate", ["robot", "p.json"], 1, r"step 2: pick has no target",
     files=[{"path": "p.json", "text": program(1).replace('"action": "locate"', '"action": "block"', 1)}])
case("robot/take-without-tool", ["robot", "p.json"], 1, r"step 1: take_tool has no tool",
     files=[{"path": "p.json", "text": program(1).replace(', "tool": "gripper 1"', '', 1)}])
case("robot/many-picks", ["robot", "p.json", "-o", "r.json"], 0, "",
     files=[{"path": "p.json", "text": program(1000)}], seconds=20, creates=["r.json"])
case("robot/slowest-cell", ["robot", "p.json", "--cell", "c.toml", "--format", "ros", "-o", "r.json"], 0, "",
     files=[{"path": "p.json", "text": program(3)},
            {"path": "c.toml", "text": "speed_scale = 0.01\naccel_rad_s2 = [0.01, 0.01, 0.01, 0.01, 0.01, 0.01]\n"
                                        "linear_speed_mm_s = 1e-3\napproach_speed_mm_s = 1e-3\n"}],
     seconds=10, creates=["r.json"])
case("robot/speed-scale-zero", ["robot", "p.json", "--cell", "c.toml"], 1, r"c.toml:1:15: speed_scale = 0",
     files=[{"path": "p.json", "text": program(1)}, {"path": "c.toml", "text": "speed_scale = 0.0\n"}])
case("robot/home-outside-limits", ["robot", "p.json", "--cell", "c.toml"], 1, r"home_deg: joint joint_b at 150.0°",
     files=[{"path": "p.json", "text": program(1)}, {"path": "c.toml", "text": "home_deg = [0.0, 0.0, 0.0, 0.0, 150.0, 0.0]\n"}])

def urdf_joint(name, parent, child, kind="revolute"):
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            '<axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1"/></joint>')

for label, text, pattern in [
    ("dtd-laughs", '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">]><robot>&b;</robot>', "not a URDF"),
    ("deep-nesting", "<robot>" + "<a>" * 100000 + "</a>" * 100000 + "</robot>", "not a URDF|trees|joints"),
    ("many-joints", "<robot>" + "".join(urdf_joint(f"j{i}", f"l{i}", f"l{i + 1}") for i in range(1001)) + "</robot>", "at most 1000"),
    ("cycle", "<robot>" + urdf_joint("a", "x", "y") + urdf_joint("b", "y", "x") + "</robot>", "trees"),
    ("seven-joints", "<robot>" + "".join(urdf_joint(f"j{i}", f"l{i}", f"l{i + 1}") for i in range(7)) + "</robot>", "7 revolute joints"),
    ("huge-origin", "<robot>" + urdf_joint("a", "x", "y").replace("<axis", '<origin xyz="1e300 0 0"/><axis') + "</robot>", "origin xyz"),
    ("not-xml", "\u00ff\u00fe\x00 garbage <<<", "not a URDF|asmplan: arm.urdf"),
]:
    case(f"urdf/{label}", ["robot", "p.json", "--robot", "arm.urdf"], 1, pattern,
         files=[{"path": "p.json", "text": program(1)}, {"path": "arm.urdf", "text": text}], seconds=10)
case("urdf/fifo", ["robot", "p.json", "--robot", "arm.urdf"], 1, r"not a regular file \(a FIFO\)",
     files=[{"path": "p.json", "text": program(1)}, {"path": "arm.urdf", "fifo": True}])

# --- 10. report and demo. ---
case("report/fifo-program-txt", ["report", "."], 1, r"not a regular file \(a FIFO\)", files=[{"path": "program.txt", "fifo": True}])
case("report/program-txt-dev-zero", ["report", "."], 1, r"character device", files=[{"path": "program.txt", "link": "/dev/zero"}])
case("report/seq-json-folder", ["report", "."], 1, r"a folder", files=[{"path": "seq.json", "dir": True}])
case("report/huge-sparse", ["report", "."], 1, r"larger than", files=[{"path": "overlay.png", "sparse": 300 << 20}])
case("report/many-runs", ["report", "."], 1, r"at most 100",
     files=[{"path": f"inspect-{i}.json", "text": "{}"} for i in range(101)])
case("report/empty-folder", ["report", "."], 0, "", creates=["report.html"])
case("grasp/sweep-too-much", ["grasp", "{fixtures}/finger.toml", "--sweep", "object.radius=0.01:0.03:1000",
                              "--sweep", "object.center[0]=0.06:0.09:1000"], 1, "points|steps")
case("grasp/sweep-long-sim", ["grasp", "{fixtures}/finger.toml", "--sweep", "sim.duration=1:15000:50"], 1, "RK4 steps|limit")

with open(os.path.join(HERE, "cases.json"), "w", encoding="utf-8") as f:
    json.dump(cases, f, indent=1, ensure_ascii=False)
    f.write("\n")
print(f"{len(cases)} cases")
