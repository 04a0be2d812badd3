//! The robot stage's pictures: the joint angles and speeds over the cycle with their
//! limits, and the arm from above and from the side at each pick and place, over the
//! table with the bin, the jig and the tool rack.

use std::fmt::Write as _;

use nalgebra::Vector3;

use super::document::Kind;
use super::model::Robot;
use super::motion::Planned;
use crate::plot::{time_chart_svg, Series, TimePanel};

const COLOURS: [&str; 6] = [
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf",
];

/// Six panels of joint angles (deg) with the limits dashed, and one of every joint's
/// speed as a percentage of its limit.
pub fn joints_svg(robot: &Robot, planned: &Planned) -> String {
    let tr = &planned.trajectory;
    let mut panels = Vec::new();
    for (k, j) in robot.joints.iter().enumerate() {
        let short = j.name.trim_start_matches("joint_").to_uppercase();
        panels.push(TimePanel {
            title: format!(
                "joint {short}: angle (limits {:.0}° and {:.0}°, dashed)",
                j.lower.to_degrees(),
                j.upper.to_degrees()
            ),
            y_label: "angle (deg)",
            series: vec![Series {
                label: "angle",
                colour: COLOURS[k],
                points: tr.iter().map(|s| (s.t, s.q[k].to_degrees())).collect(),
            }],
            references: vec![
                (j.lower.to_degrees(), "#888", "joint limits"),
                (j.upper.to_degrees(), "#888", "joint limits"),
            ],
            markers: vec![],
            marker_label: "",
        });
    }
    let names: Vec<String> = robot
        .joints
        .iter()
        .map(|j| j.name.trim_start_matches("joint_").to_uppercase())
        .collect();
    let scale = planned.doc.cell.speed_scale;
    panels.push(TimePanel {
        title: format!(
            "joint speeds, % of each joint's limit (dashed: the cell's speed scale, {:.0} %)",
            scale * 100.0
        ),
        y_label: "speed (% of limit)",
        series: (0..6)
            .map(|k| Series {
                label: names[k].as_str(),
                colour: COLOURS[k],
                points: tr
                    .iter()
                    .map(|s| (s.t, 100.0 * s.qd[k].abs() / robot.joints[k].speed))
                    .collect(),
            })
            .collect(),
        references: vec![(100.0 * scale, "#888", "cell speed scale")],
        markers: vec![],
        marker_label: "",
    });
    time_chart_svg(&panels, "time from the start of the cycle (s)")
}

/// A view's window: the world range it shows (mm) and where it sits on the page (px).
struct View {
    x0: f64,
    y0: f64,
    scale: f64,
    left: f64,
    top: f64,
    height: f64,
}

impl View {
    fn px(&self, x: f64, y: f64) -> (f64, f64) {
        (
            self.left + (x - self.x0) * self.scale,
            self.top + self.height - (y - self.y0) * self.scale,
        )
    }
}

fn polyline(out: &mut String, v: &View, pts: &[(f64, f64)], colour: &str, width: f64) {
    let d: Vec<String> = pts
        .iter()
        .map(|&(x, y)| {
            let (a, b) = v.px(x, y);
            format!("{a:.1},{b:.1}")
        })
        .collect();
    let _ = writeln!(
        out,
        r#"<polyline points="{}" fill="none" stroke="{colour}" stroke-width="{width}" stroke-linejoin="round" stroke-opacity="0.85"/>"#,
        d.join(" ")
    );
}

fn rect(out: &mut String, v: &View, x: [f64; 2], y: [f64; 2], fill: &str, label: &str) {
    let (a, b) = v.px(x[0], y[1]);
    let (c, d) = v.px(x[1], y[0]);
    let _ = writeln!(
        out,
        r##"<rect x="{a:.1}" y="{b:.1}" width="{:.1}" height="{:.1}" fill="{fill}" stroke="#666"/><text x="{:.1}" y="{:.1}" font-size="11" fill="#333">{label}</text>"##,
        c - a,
        d - b,
        a + 3.0,
        b + 12.0
    );
}

/// Top view (x right, y up) and side view (x right, z up, seen from −y) of the arm at
/// the bottom of every pick and place, links as segments through the joint origins
/// to the TCP; the bin, the jig and the rack as the rectangles that hold their points.
pub fn poses_svg(robot: &Robot, planned: &Planned) -> String {
    let doc = &planned.doc;
    // The bottom of each pick and place: the approach a close or an open follows.
    let poses: Vec<_> = doc
        .waypoints
        .windows(2)
        .filter(|w| {
            w[0].kind == Kind::Linear
                && (w[1].what.starts_with("close on ") || w[1].what.starts_with("open at "))
        })
        .map(|w| (&w[0], w[1].what.starts_with("close on ")))
        .collect();
    // The rectangles that hold the picks (the bin) and the places (the jig).
    let world_box = |pick: bool| -> Option<([f64; 2], [f64; 2])> {
        let pts: Vec<(f64, f64)> = poses
            .iter()
            .filter(|p| p.1 == pick)
            .map(|p| (p.0.tcp.x_mm, p.0.tcp.y_mm))
            .collect();
        if pts.is_empty() {
            return None;
        }
        let (mut x, mut y) = (
            [f64::INFINITY, f64::NEG_INFINITY],
            [f64::INFINITY, f64::NEG_INFINITY],
        );
        for (a, b) in pts {
            x = [x[0].min(a - 30.0), x[1].max(a + 30.0)];
            y = [y[0].min(b - 30.0), y[1].max(b + 30.0)];
        }
        Some((x, y))
    };
    let bin = world_box(true);
    let jig = world_box(false);

    let chains: Vec<(Vec<Vector3<f64>>, String, bool)> = poses
        .iter()
        .map(|&(w, pick)| {
            let mut pts = vec![Vector3::zeros()];
            pts.extend(robot.frames(&w.joints_rad).iter().map(|f| f.p));
            pts.push(Vector3::new(w.tcp.x_mm, w.tcp.y_mm, w.tcp.z_mm));
            (
                pts,
                w.what.trim_start_matches("approach ").to_string(),
                pick,
            )
        })
        .collect();
    let mut lo = Vector3::new(-100.0, -100.0, 0.0);
    let mut hi = Vector3::new(100.0, 100.0, 700.0);
    for (pts, _, _) in &chains {
        for p in pts {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
    }
    for t in doc.cell.tools.values() {
        lo = lo.inf(&Vector3::new(t.rack[0], t.rack[1], t.rack[2]));
        hi = hi.sup(&Vector3::new(t.rack[0], t.rack[1], t.rack[2]));
    }
    let pad = 60.0;
    let (w_mm, d_mm, h_mm) = (
        hi.x - lo.x + 2.0 * pad,
        hi.y - lo.y + 2.0 * pad,
        hi.z - lo.z + 2.0 * pad,
    );
    let scale = (420.0 / w_mm).min(460.0 / d_mm.max(h_mm));
    let panel_h = d_mm.max(h_mm) * scale;
    let top = View {
        x0: lo.x - pad,
        y0: lo.y - pad,
        scale,
        left: 50.0,
        top: 50.0,
        height: d_mm * scale,
    };
    let side = View {
        x0: lo.x - pad,
        y0: lo.z - pad,
        scale,
        left: 50.0 + w_mm * scale + 60.0,
        top: 50.0,
        height: h_mm * scale,
    };
    let width = side.left + w_mm * scale + 30.0;
    let height = 50.0 + panel_h + 110.0;
    let mut out = String::new();
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" viewBox="0 0 {width:.0} {height:.0}" font-family="DejaVu Sans, Arial, sans-serif" font-size="12">
<rect width="100%" height="100%" fill="white"/>
<text x="{:.1}" y="22" text-anchor="middle" font-size="14" font-weight="bold">{} on the {}: the arm at every pick and place</text>"#,
        width / 2.0,
        escape(&doc.product),
        escape(&doc.robot)
    );
    for (v, title, w_span, h_span) in [
        (
            &top,
            "from above (x, y in the robot base frame)",
            w_mm,
            d_mm,
        ),
        (&side, "from the side (x, z, seen from −y)", w_mm, h_mm),
    ] {
        let _ = writeln!(
            out,
            r##"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="#fafafa" stroke="#444"/><text x="{:.1}" y="{:.1}" text-anchor="middle">{title}</text>"##,
            v.left,
            v.top,
            w_span * v.scale,
            h_span * v.scale,
            v.left + w_span * v.scale / 2.0,
            v.top - 8.0
        );
    }
    // The scale bar: 100 mm.
    let (a, b) = (top.left + 10.0, top.top + d_mm * scale + 30.0);
    let _ = writeln!(
        out,
        r##"<line x1="{a:.1}" y1="{b:.1}" x2="{:.1}" y2="{b:.1}" stroke="#000" stroke-width="2"/><text x="{:.1}" y="{:.1}">100 mm</text>"##,
        a + 100.0 * scale,
        a + 100.0 * scale + 6.0,
        b + 4.0
    );
    // The table in the side view, the bin, the jig and the rack from above.
    let table = doc.cell.table_z_mm;
    polyline(
        &mut out,
        &side,
        &[(side.x0, table), (side.x0 + w_mm, table)],
        "#8c564b",
        2.0,
    );
    let (tx, ty) = side.px(side.x0 + 4.0, table);
    let _ = writeln!(
        out,
        r##"<text x="{tx:.1}" y="{:.1}" font-size="11" fill="#8c564b">table</text>"##,
        ty - 4.0
    );
    if let Some((x, y)) = bin {
        rect(&mut out, &top, x, y, "#e8f0ff", "bin");
    }
    if let Some((x, y)) = jig {
        rect(&mut out, &top, x, y, "#fff0e0", "jig (the places)");
    }
    for (name, t) in &doc.cell.tools {
        let (a, b) = top.px(t.rack[0], t.rack[1]);
        // `G1` for gripper 1, `SD` for the screwdriver: the slots are close together.
        let short = name
            .strip_prefix("gripper ")
            .map_or_else(|| "SD".to_string(), |n| format!("G{n}"));
        let _ = writeln!(
            out,
            r##"<rect x="{:.1}" y="{:.1}" width="8" height="8" fill="#bbb" stroke="#555"/><text x="{:.1}" y="{:.1}" font-size="10" fill="#555">{}</text>"##,
            a - 4.0,
            b - 4.0,
            a - 6.0,
            b + 16.0,
            escape(&short)
        );
    }
    let (bx, by) = top.px(0.0, 0.0);
    let _ = writeln!(
        out,
        r##"<circle cx="{bx:.1}" cy="{by:.1}" r="6" fill="#333"/><text x="{:.1}" y="{:.1}" font-size="10">base</text>"##,
        bx + 8.0,
        by + 14.0
    );
    for (i, (pts, name, pick)) in chains.iter().enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        let xy: Vec<(f64, f64)> = pts.iter().map(|p| (p.x, p.y)).collect();
        let xz: Vec<(f64, f64)> = pts.iter().map(|p| (p.x, p.z)).collect();
        polyline(&mut out, &top, &xy, colour, 2.0);
        polyline(&mut out, &side, &xz, colour, 2.0);
        let tcp = pts[pts.len() - 1];
        let (a, b) = top.px(tcp.x, tcp.y);
        let _ = writeln!(
            out,
            r#"<circle cx="{a:.1}" cy="{b:.1}" r="3" fill="{colour}"/>"#
        );
        // Picks are named where they lie; places share the jig and are not.
        if *pick {
            let _ = writeln!(
                out,
                r#"<text x="{:.1}" y="{:.1}" font-size="9" fill="{colour}">{}</text>"#,
                a + 4.0,
                b - 3.0,
                escape(name)
            );
        }
    }
    let _ = writeln!(
        out,
        r##"<text x="50" y="{:.1}" font-size="11" fill="#333">Each line is the arm at the bottom of one pick or place: base, S, L (shoulder), U (elbow), R, B (wrist centre), flange, TCP.</text>
<text x="50" y="{:.1}" font-size="11" fill="#333">The bin and the jig are the rectangles that hold the picks and the places; grey squares: the tool rack (G1 … for the grippers) and the screwdriver holder (SD).</text>"##,
        height - 36.0,
        height - 20.0
    );
    out.push_str("</svg>\n");
    out
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}
