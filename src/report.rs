//! report.html: one self-contained page over a folder of stage outputs (what `demo`
//! writes, or a user's own run): the product and its best sequence with the parts of
//! its fitness, the convergence plot and the GA/SGA table (Table 2, Fig. 4), the task
//! plan (Fig. 8), the bin overlay with the located parts (Table 4, Fig. 23), the robot
//! program, the inspections (Fig. 21), and the grasp plots and poses (Fig. 14–16).
//!
//! Pure: the caller reads the files; every image is inlined as a data URL, so the page
//! needs no network and no other file. A section whose inputs are absent says which
//! file would fill it.

/// The file names of a run folder: what `demo` writes and `report` reads, in one
/// place so that the two cannot disagree. Files of which a folder may hold several
/// are named by a stem: `seq-STEM.json`, `inspect-STEM.json` with `stage-STEM.png`,
/// `grasp-STEM.json` with `grasp-STEM-joints.svg` and `grasp-STEM-poses.svg`.
pub mod names {
    pub const SEQUENCE: &str = "seq.json";
    pub const CONVERGENCE_SVG: &str = "convergence.svg";
    pub const CONVERGENCE_PNG: &str = "convergence.png";
    pub const PLAN: &str = "plan.json";
    pub const PLAN_TEXT: &str = "plan.txt";
    pub const SCENE: &str = "scene.png";
    pub const SCENE_TRUTH: &str = "scene-truth.json";
    pub const CALIBRATION: &str = "calib.json";
    pub const PARTS: &str = "parts.json";
    pub const OVERLAY: &str = "overlay.png";
    pub const FIXTURE: &str = "fixture.json";
    pub const PROGRAM: &str = "program.json";
    pub const PROGRAM_TEXT: &str = "program.txt";
    pub const ROBOT: &str = "robot.json";
    pub const ROBOT_JOB: &str = "robot.jbi";
    pub const ROBOT_JOINTS: &str = "robot-joints.svg";
    pub const ROBOT_POSES: &str = "robot-poses.svg";
    pub const STAGE_REFERENCE: &str = "stage-reference.png";
    pub const REPORT: &str = "report.html";
    /// The prefixes of the files named by a stem.
    pub const SEQUENCE_PREFIX: &str = "seq-";
    pub const INSPECTION_PREFIX: &str = "inspect-";
    pub const STAGE_PREFIX: &str = "stage-";
    pub const GRASP_PREFIX: &str = "grasp-";
    /// The suffixes of a grasp's pictures, after `grasp-STEM`.
    pub const JOINTS_SUFFIX: &str = "-joints.svg";
    pub const POSES_SUFFIX: &str = "-poses.svg";

    /// `seq-STEM.json`: another algorithm's sequence document.
    pub fn sequence(stem: &str) -> String {
        format!("{SEQUENCE_PREFIX}{stem}.json")
    }
    /// `inspect-STEM.json`: one inspection.
    pub fn inspection(stem: &str) -> String {
        format!("{INSPECTION_PREFIX}{stem}.json")
    }
    /// `stage-STEM.png`: the stage image of that inspection.
    pub fn stage(stem: &str) -> String {
        format!("{STAGE_PREFIX}{stem}.png")
    }
    /// `grasp-STEM.json`: one grasp.
    pub fn grasp(stem: &str) -> String {
        format!("{GRASP_PREFIX}{stem}.json")
    }
}

use std::fmt::Write as _;

use base64::Engine as _;
use serde_json::Value;

use crate::bind::ProgramDoc;
use crate::robot::document::RobotDoc;
use crate::sequence::document::SequenceDoc;
use crate::taskplan::PlanDoc;
use crate::vision::calibrate::Calibration;
use crate::vision::inspect::Inspection;
use crate::vision::locate::PartsDoc;
use crate::vision::scene::Truth;

/// An image to inline.
pub struct Picture {
    pub caption: String,
    /// "image/png" or "image/svg+xml".
    pub mime: &'static str,
    pub bytes: Vec<u8>,
}

/// A grasp run: grasp.json as read (its shape differs between a finger and a hand),
/// with its plots.
pub struct GraspRun {
    pub name: String,
    pub doc: Value,
    pub pictures: Vec<Picture>,
}

/// One inspection and the stage image it judged.
pub struct InspectRun {
    pub name: String,
    pub doc: Inspection,
    pub picture: Option<Picture>,
}

/// Everything the report can show; each part may be missing.
#[derive(Default)]
pub struct Sources {
    pub folder: String,
    pub sequence: Option<SequenceDoc>,
    /// Further runs on the same product (other algorithms), for the Table 2 rows.
    pub other_sequences: Vec<SequenceDoc>,
    pub convergence: Option<Picture>,
    pub plan: Option<PlanDoc>,
    pub calibration: Option<Calibration>,
    pub parts: Option<PartsDoc>,
    pub truth: Option<Vec<Truth>>,
    pub overlay: Option<Picture>,
    pub program: Option<ProgramDoc>,
    pub program_text: Option<String>,
    pub inspections: Vec<InspectRun>,
    /// The stored image of the correct stage the inspections compared with.
    pub reference: Option<Picture>,
    pub grasps: Vec<GraspRun>,
    pub robot: Option<RobotDoc>,
    /// The joint plot and the arm's poses.
    pub robot_pictures: Vec<Picture>,
}

/// Escapes text for HTML.
fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(c),
        }
    }
    out
}

/// The picture as an `<img>` with a data URL.
fn img(p: &Picture) -> String {
    let data = base64::engine::general_purpose::STANDARD.encode(&p.bytes);
    format!(
        "<img src=\"data:{};base64,{data}\" alt=\"{}\">",
        p.mime,
        esc(&p.caption)
    )
}

fn figure(p: &Picture) -> String {
    format!(
        "<figure>{}<figcaption>{}</figcaption></figure>\n",
        img(p),
        esc(&p.caption)
    )
}

fn absent(out: &mut String, what: &str) {
    let _ = writeln!(
        out,
        "<p class=\"absent\">Not in this folder: {}.</p>",
        esc(what)
    );
}

fn table(out: &mut String, head: &[&str], rows: &[Vec<String>]) {
    out.push_str("<table><thead><tr>");
    for h in head {
        let _ = write!(out, "<th>{}</th>", esc(h));
    }
    out.push_str("</tr></thead><tbody>\n");
    for r in rows {
        out.push_str("<tr>");
        for c in r {
            // Numbers right-aligned, words left.
            let number = c.trim_end_matches(" %").parse::<f64>().is_ok() || c == "–";
            let class = if number { " class=\"num\"" } else { "" };
            let _ = write!(out, "<td{class}>{}</td>", esc(c));
        }
        out.push_str("</tr>\n");
    }
    out.push_str("</tbody></table>\n");
}

fn f(v: f64, digits: usize) -> String {
    format!("{v:.digits$}")
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "–".into(), |v| f(v, digits))
}

fn ids(v: &[u32]) -> String {
    v.iter().map(u32::to_string).collect::<Vec<_>>().join(" ")
}

fn sequence_section(out: &mut String, s: &Sources) {
    out.push_str(
        "<section id=\"sequence\"><h2>1. Assembly sequence (Eq. 1–8, Table 2, Fig. 4)</h2>\n",
    );
    let Some(doc) = &s.sequence else {
        absent(out, &format!("{} (asmplan sequence)", names::SEQUENCE));
        out.push_str("</section>\n");
        return;
    };
    let p = &doc.product;
    let _ = writeln!(
        out,
        "<p><b>{}</b>: {} components, base {}.</p>",
        esc(&p.name),
        p.components.len(),
        p.base
    );
    let rows: Vec<Vec<String>> = p
        .components
        .iter()
        .map(|c| {
            vec![
                c.id.to_string(),
                c.name.clone(),
                serde_json::to_value(c.kind)
                    .ok()
                    .and_then(|v| v.as_str().map(str::to_string))
                    .unwrap_or_default(),
                c.count.to_string(),
                c.direction.to_string(),
                c.tool.to_string(),
                ids(&c.after),
            ]
        })
        .collect();
    table(
        out,
        &["id", "name", "kind", "count", "direction", "tool", "after"],
        &rows,
    );
    let b = &doc.best;
    let _ = writeln!(
        out,
        "<p>Best sequence ({}): <b>{}</b></p>",
        esc(&doc.algorithm.name),
        ids(&b.sequence)
    );
    table(
        out,
        &["FF", "n_d", "n_t", "SI", "B", "FV", "feasible"],
        &[vec![
            f(b.fitness, 6),
            b.direction_changes.to_string(),
            b.tool_changes.to_string(),
            b.stability_index.to_string(),
            u8::from(b.base_first).to_string(),
            b.violations.to_string(),
            if b.feasible { "yes" } else { "no" }.into(),
        ]],
    );
    if let Some(o) = &doc.optimum {
        let _ = writeln!(
            out,
            "<p>Exact solver: {} {}{}{}.</p>",
            f(o.fitness, 6),
            if o.proven {
                "proven optimal".to_string()
            } else {
                format!("best found, bound {}", f(o.bound, 6))
            },
            o.ties
                .map_or(String::new(), |t| format!(", {t} sequence(s) tie")),
            o.best_infeasible.map_or(String::new(), |v| format!(
                "; the best precedence-violating permutation scores {}",
                f(v, 6)
            ))
        );
    }
    // Table 2: one row per algorithm run on this product.
    let mut rows = Vec::new();
    let row = |name: &str, runs: usize, st: &crate::sequence::stats::Stats, best: f64| {
        vec![
            name.to_string(),
            runs.to_string(),
            st.success_rate
                .map_or_else(|| "–".into(), |r| format!("{:.0} %", 100.0 * r)),
            f(st.mean_best, 6),
            f(best, 6),
            format!("{:.0} %", 100.0 * st.feasible_rate),
            f(st.median_generation_of_best, 1),
        ]
    };
    rows.push(row(
        &doc.algorithm.name,
        doc.algorithm.runs,
        &doc.stats,
        doc.best.fitness,
    ));
    if let Some(c) = &doc.comparison {
        rows.push(row(
            &c.algorithm.name,
            c.algorithm.runs,
            &c.stats,
            c.best.fitness,
        ));
    }
    for o in s
        .other_sequences
        .iter()
        .filter(|o| o.product == doc.product)
    {
        let mut st = o.stats.clone();
        // Measured against the same optimum as the main run, where that one knows it.
        if st.success_rate.is_none() {
            if let Some(opt) = &doc.optimum {
                if opt.proven && !o.runs.is_empty() {
                    let hits = o
                        .runs
                        .iter()
                        .filter(|r| (r.best_fitness - opt.fitness).abs() < 1e-9)
                        .count();
                    st.success_rate = Some(hits as f64 / o.runs.len() as f64);
                }
            }
        }
        rows.push(row(
            &o.algorithm.name,
            o.algorithm.runs,
            &st,
            o.best.fitness,
        ));
    }
    table(
        out,
        &[
            "algorithm",
            "runs",
            "optimum reached",
            "mean best FF",
            "best FF",
            "feasible",
            "median generation of best",
        ],
        &rows,
    );
    match &s.convergence {
        Some(p) => out.push_str(&figure(p)),
        None => absent(
            out,
            &format!("{} (asmplan sequence --plot)", names::CONVERGENCE_SVG),
        ),
    }
    out.push_str("</section>\n");
}

fn plan_section(out: &mut String, s: &Sources) {
    out.push_str("<section id=\"plan\"><h2>2. Task-level plan (Fig. 8)</h2>\n");
    match &s.plan {
        Some(plan) => {
            let blocks = plan
                .steps
                .iter()
                .filter(|st| st.action == crate::taskplan::Action::Block)
                .count();
            let _ = writeln!(
                out,
                "<p><b>{}</b>, sequence {}: {} steps in {blocks} blocks.</p>\n<pre>{}</pre>",
                esc(&plan.product.name),
                ids(&plan.sequence),
                plan.steps.len(),
                esc(&plan.text)
            );
        }
        None => absent(out, &format!("{} (asmplan taskplan)", names::PLAN)),
    }
    out.push_str("</section>\n");
}

fn vision_section(out: &mut String, s: &Sources) {
    out.push_str("<section id=\"locate\"><h2>3. Located parts (Table 4, Fig. 23)</h2>\n");
    if let Some(c) = &s.calibration {
        let _ = writeln!(
            out,
            "<p>Calibration: {} points, residual RMS {} mm, largest {} mm.</p>",
            c.points.len(),
            f(c.rms_mm, 3),
            f(c.max_mm, 3)
        );
    }
    match &s.overlay {
        Some(p) => out.push_str(&figure(p)),
        None => absent(
            out,
            &format!("{} (asmplan locate --overlay)", names::OVERLAY),
        ),
    }
    match &s.parts {
        Some(parts) => {
            let truth = s.truth.as_deref().unwrap_or(&[]);
            let mut rows = Vec::new();
            for p in &parts.parts {
                if p.matches.is_empty() {
                    rows.push(vec![
                        p.name.clone(),
                        "No match found".into(),
                        String::new(),
                        String::new(),
                        String::new(),
                        f(p.best_score, 0),
                        "0".into(),
                        String::new(),
                        String::new(),
                        String::new(),
                        String::new(),
                    ]);
                }
                for m in &p.matches {
                    // The error against the generator's truth, where the folder has it:
                    // the nearest true piece of the same part.
                    let err = truth
                        .iter()
                        .filter(|t| t.present && t.name == p.name)
                        .map(|t| (t.x - m.x).hypot(t.y - m.y))
                        .min_by(f64::total_cmp);
                    rows.push(vec![
                        p.name.clone(),
                        f(m.x, 2),
                        f(m.y, 2),
                        f(m.angle_deg, 2),
                        f(m.scale, 3),
                        f(m.score, 0),
                        p.matches.len().to_string(),
                        opt(m.x_mm, 2),
                        opt(m.y_mm, 2),
                        opt(m.angle_world_deg, 2),
                        opt(err, 2),
                    ]);
                }
            }
            table(
                out,
                &[
                    "part",
                    "x px",
                    "y px",
                    "angle °",
                    "scale",
                    "score",
                    "matches",
                    "world x mm",
                    "world y mm",
                    "world angle °",
                    "error px",
                ],
                &rows,
            );
            let _ = writeln!(
                out,
                "<p>Scene {}×{} px, threshold {}, {} pyramid levels, scales {}–{}.{}</p>",
                parts.scene[0],
                parts.scene[1],
                f(parts.threshold, 0),
                parts.levels,
                parts.scales[0],
                parts.scales[1],
                if truth.is_empty() {
                    ""
                } else {
                    " The error is the distance to the nearest true piece of the generated scene."
                }
            );
        }
        None => absent(out, &format!("{} (asmplan locate)", names::PARTS)),
    }
    out.push_str("</section>\n");
    out.push_str("<section id=\"program\"><h2>4. Robot program (bind)</h2>\n");
    match (&s.program, &s.program_text) {
        (Some(p), text) => {
            let _ = writeln!(
                out,
                "<p>{} steps; {}.</p>",
                p.steps.len(),
                match &p.stopped {
                    None => "complete".to_string(),
                    Some(st) => format!("stopped: {}", esc(&st.message)),
                }
            );
            if let Some(t) = text {
                let _ = writeln!(out, "<pre>{}</pre>", esc(t));
            }
        }
        (None, _) => absent(out, &format!("{} (asmplan bind)", names::PROGRAM)),
    }
    out.push_str("</section>\n");
    out.push_str("<section id=\"inspect\"><h2>5. Inspection of assembly stages (Fig. 21)</h2>\n");
    if s.inspections.is_empty() {
        absent(
            out,
            &format!("{} (asmplan inspect)", names::inspection("*")),
        );
    }
    out.push_str("<div class=\"grid\">\n");
    if let Some(p) = &s.reference {
        out.push_str(&figure(p));
    }
    for r in &s.inspections {
        let d = &r.doc;
        let verdict = format!(
            "<span class=\"{}\">{}</span>",
            if d.verdict == "continue" {
                "pass"
            } else {
                "fail"
            },
            esc(&d.message)
        );
        let detail = format!(
            "{}: worst tile {} (threshold {}, outlined), whole region {}, shift {:?} px",
            esc(&r.name),
            f(d.score, 0),
            f(d.threshold, 0),
            f(d.region_score, 0),
            d.shift
        );
        match r
            .picture
            .as_ref()
            .and_then(|p| png_size(&p.bytes).map(|size| (p, size)))
        {
            Some((p, (w, h))) => {
                // The worst tile, in the stage image: the reference's tile moved by the shift.
                let [tx, ty, tw, th] = d.worst_tile;
                let pct = |v: f64, of: u32| 100.0 * v / f64::from(of);
                let _ = writeln!(
                    out,
                    "<figure><span class=\"marked\">{}<span class=\"mark\" style=\"left:{:.2}%;top:{:.2}%;width:{:.2}%;height:{:.2}%\"></span></span><figcaption>{verdict}<br>{detail}</figcaption></figure>",
                    img(p),
                    pct(tx as f64 + d.shift[0] as f64, w),
                    pct(ty as f64 + d.shift[1] as f64, h),
                    pct(tw as f64, w),
                    pct(th as f64, h),
                );
            }
            None => {
                let _ = writeln!(out, "<p>{verdict}<br>{detail}</p>");
            }
        }
    }
    out.push_str("</div>\n</section>\n");
}

/// Width and height from a PNG's IHDR chunk.
fn png_size(png: &[u8]) -> Option<(u32, u32)> {
    if png.len() < 24 || !png.starts_with(b"\x89PNG") {
        return None;
    }
    let be = |i: usize| u32::from_be_bytes([png[i], png[i + 1], png[i + 2], png[i + 3]]);
    Some((be(16), be(20)))
}

fn grasp_section(out: &mut String, s: &Sources) {
    out.push_str("<section id=\"grasp\"><h2>6. Grasps (Fig. 14–16)</h2>\n");
    if s.grasps.is_empty() {
        absent(out, &format!("{} (asmplan grasp)", names::grasp("*")));
    }
    for g in &s.grasps {
        let d = &g.doc;
        let holds = d.get("holds").and_then(Value::as_bool);
        let what = match d.get("grasp").and_then(Value::as_str) {
            Some(kind) => format!("the hand, {kind} grasp"),
            None => "one finger".to_string(),
        };
        let _ = writeln!(
            out,
            "<h3>{}: {what} — <span class=\"{}\">{}</span></h3>",
            esc(&g.name),
            if holds == Some(true) { "pass" } else { "fail" },
            match holds {
                Some(true) => "holds",
                Some(false) => "does not hold",
                None => "no verdict",
            }
        );
        if let Some(v) = d.get("verdict") {
            let num = |k: &str| v.get(k).and_then(Value::as_f64).unwrap_or(f64::NAN);
            let yes = |k: &str| v.get(k).and_then(Value::as_bool) == Some(true);
            let _ = writeln!(
                out,
                "<p>Force closure: {}, ε = {:.4} N; weight {}; decided by {}; deepest link overlap {:.2} mm.</p>",
                if yes("force_closure") { "yes" } else { "no" },
                num("epsilon"),
                if yes("weight_held") { "held" } else { "not held" },
                esc(v.get("decided_by").and_then(Value::as_str).unwrap_or("?")),
                d.pointer("/final/max_link_penetration_mm")
                    .and_then(Value::as_f64)
                    .unwrap_or(f64::NAN)
            );
        }
        for p in &g.pictures {
            out.push_str(&figure(p));
        }
    }
    out.push_str("</section>\n");
}

fn robot_section(out: &mut String, s: &Sources) {
    out.push_str("<section id=\"robot\"><h2>7. The program on the robot (Fig. 17, 20, 22)</h2>\n");
    let Some(r) = &s.robot else {
        absent(out, &format!("{} (asmplan robot)", names::ROBOT));
        out.push_str("</section>\n");
        return;
    };
    let b = &r.breakdown;
    let _ =
        writeln!(
        out,
        "<p>On the {} ({} inverse kinematics): {} waypoints, cycle time <b>{:.1} s</b>; {}.</p>",
        esc(&r.robot),
        esc(&r.ik),
        r.waypoints.len(),
        r.cycle_time_s,
        if r.reachable {
            "<span class=\"pass\">every step is reachable</span>".to_string()
        } else {
            format!("<span class=\"fail\">{} steps are unreachable</span>", r.problems.len())
        }
    );
    table(
        out,
        &[
            "motion (s)",
            "tool changes (s)",
            "gripper (s)",
            "vision (s)",
            "other (s)",
        ],
        &[vec![
            f(b.motion_s, 2),
            f(b.tool_change_s, 2),
            f(b.gripper_s, 2),
            f(b.vision_s, 2),
            f(b.other_s, 2),
        ]],
    );
    let rows: Vec<Vec<String>> = b
        .per_block
        .iter()
        .map(|p| vec![p.block.to_string(), p.component.to_string(), f(p.time_s, 2)])
        .collect();
    table(out, &["block", "component", "time (s)"], &rows);
    for p in &r.problems {
        let _ = writeln!(
            out,
            "<p class=\"fail\">step {}: {}</p>",
            p.step,
            esc(&p.why)
        );
    }
    for p in &s.robot_pictures {
        out.push_str(&figure(p));
    }
    out.push_str("</section>\n");
}

const STYLE: &str = "body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}\
h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}\
table{border-collapse:collapse;margin:1em 0;font-size:.9em}th,td{border:1px solid #ccc;padding:.25em .6em;text-align:left}\
th{background:#f3f3f3}td.num{text-align:right;font-variant-numeric:tabular-nums}\
pre{background:#f7f7f7;padding:1em;overflow-x:auto;font-size:.85em;max-height:40em}\
figure{margin:1em 0}figure img{max-width:100%;border:1px solid #ddd}figcaption{font-size:.85em;color:#555}\
.grid{display:grid;grid-template-columns:repeat(auto-fill,minmax(320px,1fr));gap:1em}\
.marked{position:relative;display:inline-block;line-height:0}.marked img{border:1px solid #ddd}\
.mark{position:absolute;border:2px solid #ff2d2d;box-sizing:border-box}\
.absent{color:#888;font-style:italic}.pass{color:#1a7f37}.fail{color:#c0392b}";

/// The whole page.
pub fn html(s: &Sources) -> String {
    let mut out = format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>asmplan report: {}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n<h1>asmplan report</h1>\n<p>The stage outputs in <code>{}</code>, after Mishra et al. (2018). Sections: <a href=\"#sequence\">sequence</a>, <a href=\"#plan\">task plan</a>, <a href=\"#locate\">located parts</a>, <a href=\"#program\">robot program</a>, <a href=\"#inspect\">inspection</a>, <a href=\"#grasp\">grasps</a>, <a href=\"#robot\">robot</a>.</p>\n",
        esc(&s.folder),
        esc(&s.folder)
    );
    sequence_section(&mut out, s);
    plan_section(&mut out, s);
    vision_section(&mut out, s);
    grasp_section(&mut out, s);
    robot_section(&mut out, s);
    out.push_str("</body>\n</html>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_escaped_and_empty_sections_say_what_is_missing() {
        assert_eq!(esc("<a & \"b\">"), "&lt;a &amp; &quot;b&quot;&gt;");
        let page = html(&Sources {
            folder: "out<1>".into(),
            ..Sources::default()
        });
        assert!(page.contains("<code>out&lt;1&gt;</code>"));
        for file in [
            "seq.json",
            "plan.json",
            "parts.json",
            "program.json",
            "inspect-*.json",
            "grasp-*.json",
        ] {
            assert!(
                page.contains(&format!("Not in this folder: {file}")),
                "{file}"
            );
        }
        assert!(!page.contains("<img"));
    }

    #[test]
    fn pictures_are_inlined_as_data_urls() {
        let p = Picture {
            caption: "a <plot>".into(),
            mime: "image/png",
            bytes: vec![0x89, b'P', b'N', b'G'],
        };
        let html = figure(&p);
        assert!(
            html.contains("src=\"data:image/png;base64,iVBORw==\""),
            "{html}"
        );
        assert!(html.contains("alt=\"a &lt;plot&gt;\""), "{html}");
    }
}
