//! Pictures of a grasp, as SVG: the joint angles and tendon force over time (Fig. 14),
//! the fingers and object at pre-shape, middle closure and distal closure (Fig. 15,
//! 16), and the heat map of a two-parameter sweep.
//!
//! Pictures show the finger plane with +y up (SVG's y runs down, so y is flipped).

use std::fmt::Write;

use super::config::Setup;
use super::contact::Shape;
use super::model::{Dynamics, Trig};
use super::sim::{Plant, Sample, Trajectory};
use super::sweep::SweepDoc;
use crate::plot::{time_chart_svg, Series, TimePanel};

const COLOURS: [&str; 3] = ["#1f77b4", "#d62728", "#2ca02c"];

/// Fig. 14: joint angles (degrees) and tendon force over time, one pair of panels per
/// finger, with the targets dashed and the phase switch marked.
pub fn joints_svg(fingers: &[(&str, &Setup, &Trajectory)]) -> String {
    let mut panels = Vec::new();
    for (name, setup, tr) in fingers {
        let deg = |i: usize| -> Vec<(f64, f64)> {
            tr.samples
                .iter()
                .map(|s| (s.t, s.q[i].to_degrees()))
                .collect()
        };
        let markers: Vec<(f64, String)> = tr
            .switch_state
            .iter()
            .map(|s| (s.t, format!("phase 2 at {:.3} s", s.t)))
            .collect();
        let prefix = if name.is_empty() {
            String::new()
        } else {
            format!("{name}: ")
        };
        panels.push(TimePanel {
            title: format!("{prefix}joint angles"),
            y_label: "angle (deg)",
            series: vec![
                Series {
                    label: "q2 middle",
                    colour: COLOURS[0],
                    points: deg(0),
                },
                Series {
                    label: "q3 distal",
                    colour: COLOURS[1],
                    points: deg(1),
                },
            ],
            references: vec![
                (
                    setup.control.targets[0].to_degrees(),
                    COLOURS[0],
                    "q2 target",
                ),
                (
                    setup.control.targets[1].to_degrees(),
                    COLOURS[1],
                    "q3 target",
                ),
            ],
            markers: markers.clone(),
            marker_label: "phase switch",
        });
        panels.push(TimePanel {
            title: format!("{prefix}tendon force and contact"),
            y_label: "force (N)",
            series: vec![
                Series {
                    label: "f_a tendon",
                    colour: COLOURS[2],
                    points: tr.samples.iter().map(|s| (s.t, s.fa)).collect(),
                },
                Series {
                    label: "F middle",
                    colour: COLOURS[0],
                    points: tr.samples.iter().map(|s| (s.t, s.contact[0])).collect(),
                },
                Series {
                    label: "F distal",
                    colour: COLOURS[1],
                    points: tr.samples.iter().map(|s| (s.t, s.contact[1])).collect(),
                },
            ],
            references: vec![],
            markers,
            marker_label: "phase switch",
        });
    }
    time_chart_svg(&panels, "time (s)")
}

/// The world window of a picture: x0, y0, x1, y1 (m).
type Window = [f64; 4];

struct Canvas {
    window: Window,
    scale: f64,
    ox: f64,
    oy: f64,
    out: String,
}

impl Canvas {
    fn px(&self, p: [f64; 2]) -> (f64, f64) {
        (
            self.ox + (p[0] - self.window[0]) * self.scale,
            self.oy + (self.window[3] - p[1]) * self.scale,
        )
    }

    fn line(&mut self, a: [f64; 2], b: [f64; 2], colour: &str, width: f64) {
        let (x1, y1) = self.px(a);
        let (x2, y2) = self.px(b);
        let _ = writeln!(
            self.out,
            r#"<line x1="{x1:.1}" y1="{y1:.1}" x2="{x2:.1}" y2="{y2:.1}" stroke="{colour}" stroke-width="{width}" stroke-linecap="round"/>"#
        );
    }

    fn dot(&mut self, p: [f64; 2], r: f64, fill: &str) {
        let (x, y) = self.px(p);
        let _ = writeln!(
            self.out,
            r##"<circle cx="{x:.1}" cy="{y:.1}" r="{r}" fill="{fill}" stroke="#222"/>"##
        );
    }

    fn shape(&mut self, shape: &Shape, to_world: &dyn Fn([f64; 2]) -> [f64; 2]) {
        let style = r##"fill="#cfe3f3" stroke="#2b6a9b" stroke-width="1.5""##;
        match *shape {
            Shape::Cylinder { center, radius } => {
                let (x, y) = self.px(to_world(center));
                let r = radius * self.scale;
                let _ = writeln!(
                    self.out,
                    r#"<circle cx="{x:.1}" cy="{y:.1}" r="{r:.1}" {style}/>"#
                );
            }
            Shape::Box { center, half, axis } => {
                let pts: Vec<String> = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                    .iter()
                    .map(|&(i, j)| {
                        let (u, v) = (i * half[0], j * half[1]);
                        let p = [
                            center[0] + u * axis[0] - v * axis[1],
                            center[1] + u * axis[1] + v * axis[0],
                        ];
                        let (x, y) = self.px(to_world(p));
                        format!("{x:.1},{y:.1}")
                    })
                    .collect();
                let _ = writeln!(self.out, r#"<polygon points="{}" {style}/>"#, pts.join(" "));
            }
        }
    }

    fn text(&mut self, x: f64, y: f64, size: u32, weight: &str, text: &str) {
        let _ = writeln!(
            self.out,
            r#"<text x="{x:.1}" y="{y:.1}" font-size="{size}" font-weight="{weight}">{text}</text>"#
        );
    }
}

/// Draws one finger at `state`: links, joints and the contact forces as arrows.
fn draw_finger(
    c: &mut Canvas,
    setup: &Setup,
    state: &Sample,
    to_world: &dyn Fn([f64; 2]) -> [f64; 2],
) {
    let d = Dynamics::new(&setup.finger);
    let t = Trig::new(state.q[0], state.q[1]);
    let (j2, j3, tip) = d.joints(&t);
    c.line(to_world([0.0, 0.0]), to_world(j2), "#555", 7.0);
    c.line(to_world(j2), to_world(j3), COLOURS[0], 6.0);
    c.line(to_world(j3), to_world(tip), COLOURS[1], 5.0);
    c.dot(to_world([0.0, 0.0]), 4.0, "#555");
    c.dot(to_world(j2), 4.0, "#fff");
    c.dot(to_world(j3), 4.0, "#fff");
    let plant = Plant::new(setup);
    // Force arrows on the links: 1 N is 4 mm of the picture's world.
    for (touch, force) in plant.contacts(state.q).iter().zip(state.contact) {
        if let Some((p, n)) = touch {
            if force > 0.0 {
                let a = to_world(*p);
                let e = to_world([p[0] + 0.004 * force * n[0], p[1] + 0.004 * force * n[1]]);
                c.line(a, e, "#e8a000", 2.5);
            }
        }
    }
}

/// A 20 mm scale bar with its label, its left end at (bx, by) px, for a picture
/// drawn at `px_per_m`.
pub(super) fn scale_bar(out: &mut String, bx: f64, by: f64, px_per_m: f64) {
    let bar = 0.02 * px_per_m;
    let _ = writeln!(
        out,
        r##"<path d="M{bx:.1},{:.1} V{by:.1} H{:.1} V{:.1}" fill="none" stroke="#222" stroke-width="1.5"/><text x="{:.1}" y="{:.1}" font-size="11" text-anchor="middle">20 mm</text>"##,
        by - 4.0,
        bx + bar,
        by - 4.0,
        bx + bar / 2.0,
        by - 6.0
    );
}

fn canvas(window: Window, panels: usize, title_lines: usize) -> (Canvas, f64, f64) {
    let width_m = window[2] - window[0];
    let height_m = window[3] - window[1];
    let pw = 320.0;
    let scale = pw / width_m;
    let ph = height_m * scale;
    let head = 24.0 + 16.0 * title_lines as f64;
    let total_w = pw * panels as f64 + 20.0 * (panels as f64 + 1.0);
    // Room below the panels for the legend.
    let total_h = ph + head + 44.0;
    let mut out = String::new();
    let _ = write!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{total_w:.0}" height="{total_h:.0}" viewBox="0 0 {total_w:.0} {total_h:.0}" font-family="DejaVu Sans, Arial, sans-serif" font-size="12">
<rect width="100%" height="100%" fill="white"/>
"#
    );
    (
        Canvas {
            window,
            scale,
            ox: 20.0,
            oy: head,
            out,
        },
        pw,
        head,
    )
}

/// The three moments of a grasp: pre-shape (t = 0), middle closure (the phase
/// switch, or the end if there was none) and distal closure (the end).
fn moments(tr: &Trajectory) -> [(&'static str, Sample); 3] {
    let start = tr.samples[0];
    let switch = tr.switch_state.unwrap_or(tr.final_state);
    [
        ("pre-shape", start),
        ("middle closed", switch),
        ("distal closed", tr.final_state),
    ]
}

/// Fig. 15/16 for one finger: its frame, the object, three poses side by side.
pub fn finger_poses_svg(setup: &Setup, tr: &Trajectory) -> String {
    let [l1, l2, l3] = setup.finger.lengths;
    let reach = l2 + l3;
    let window = [-0.01, -0.25 * reach, l1 + reach + 0.01, reach + 0.01];
    let (mut c, pw, head) = canvas(window, 3, 1);
    let id = |p: [f64; 2]| p;
    for (k, (title, state)) in moments(tr).iter().enumerate() {
        c.ox = 20.0 + k as f64 * (pw + 20.0);
        let x = c.ox;
        c.text(
            x,
            20.0,
            14,
            "bold",
            &format!("{title}, t = {:.3} s", state.t),
        );
        c.text(
            x,
            36.0,
            12,
            "normal",
            &format!(
                "q2 {:.1}°, q3 {:.1}°, F {:.2} / {:.2} N",
                state.q[0].to_degrees(),
                state.q[1].to_degrees(),
                state.contact[0],
                state.contact[1]
            ),
        );
        let _ = writeln!(
            c.out,
            r##"<rect x="{x:.1}" y="{head:.1}" width="{pw:.1}" height="{:.1}" fill="none" stroke="#bbb"/>"##,
            (window[3] - window[1]) * c.scale
        );
        if let Some(obj) = &setup.object {
            c.shape(&obj.shape, &id);
        }
        draw_finger(&mut c, setup, state, &id);
        // A 20 mm scale bar, bottom left; the finger frame's axes, top right, clear
        // of the finger lying along the bottom.
        let bottom = head + (window[3] - window[1]) * c.scale;
        scale_bar(&mut c.out, x + 10.0, bottom - 10.0, c.scale);
        let (ax, ay) = (x + pw - 40.0, head + 36.0);
        let _ = writeln!(
            c.out,
            r##"<path d="M{ax:.1},{ay:.1} h22 M{ax:.1},{ay:.1} v-22" fill="none" stroke="#444" stroke-width="1.5"/><text x="{:.1}" y="{:.1}" font-size="11">x</text><text x="{:.1}" y="{:.1}" font-size="11">y</text>"##,
            ax + 25.0,
            ay + 4.0,
            ax - 3.0,
            ay - 26.0
        );
    }
    // The legend: what each line is, and the force arrows' scale.
    let ly = head + (window[3] - window[1]) * c.scale + 30.0;
    let mut lx = 20.0;
    for (colour, width, label) in [
        ("#555", 7.0, "knuckle (fixed)"),
        (COLOURS[0], 6.0, "middle"),
        (COLOURS[1], 5.0, "distal"),
    ] {
        let _ = writeln!(
            c.out,
            r#"<line x1="{lx:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{colour}" stroke-width="{width}" stroke-linecap="round"/><text x="{:.1}" y="{ly:.1}">{label}</text>"#,
            ly - 4.0,
            lx + 22.0,
            ly - 4.0,
            lx + 30.0
        );
        lx += 150.0;
    }
    let newton = 0.004 * c.scale;
    let _ = writeln!(
        c.out,
        r##"<line x1="{lx:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="#e8a000" stroke-width="2.5"/><text x="{:.1}" y="{ly:.1}">contact force on a link, along its normal: this line is 1 N (4 mm per N)</text>"##,
        ly - 4.0,
        lx + newton,
        ly - 4.0,
        lx + newton + 8.0
    );
    c.out.push_str("</svg>\n");
    c.out
}

/// A sweep of other than one or two keys, which a heat map cannot show.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("a heat map shows one or two swept keys, not {0}")]
pub struct HeatmapError(pub usize);

/// The sweep as a grid of cells: green where the grasp holds, red where it does not,
/// grey where the point is invalid. One axis draws one row.
///
/// # Errors
/// More than two axes.
pub fn heatmap_svg(doc: &SweepDoc) -> Result<String, HeatmapError> {
    let (ax, ay) = match doc.axes.as_slice() {
        [x] => (x, None),
        [x, y] => (x, Some(y)),
        _ => return Err(HeatmapError(doc.axes.len())),
    };
    let (nx, ny) = (ax.steps, ay.map_or(1, |a| a.steps));
    let cell = (480.0 / nx as f64).min(360.0 / ny as f64).clamp(4.0, 40.0);
    let (left, top) = (90.0, 50.0);
    // Wide enough for the title and the legend.
    let (w, h) = (
        (left + cell * nx as f64 + 30.0).max(660.0),
        top + cell * ny as f64 + 60.0,
    );
    // The range of ε over the holding points, for a hand's sweep.
    let range = doc
        .points
        .iter()
        .filter(|p| p.holds)
        .filter_map(|p| p.epsilon)
        .fold(None, |a: Option<(f64, f64)>, e| {
            Some(a.map_or((e, e), |(lo, hi)| (lo.min(e), hi.max(e))))
        });
    let mut s = String::new();
    let shade = match range {
        Some((lo, hi)) => format!("light to dark green: ε {lo:.4} to {hi:.4} N"),
        None => String::new(),
    };
    let _ = write!(
        s,
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0}" height="{h:.0}" viewBox="0 0 {w:.0} {h:.0}" font-family="DejaVu Sans, Arial, sans-serif" font-size="12">
<rect width="100%" height="100%" fill="white"/>
<text x="{left:.1}" y="20" font-size="14" font-weight="bold">grasp holds: {} of {} ({} invalid)</text>
<text x="{left:.1}" y="38" fill="#2e7d32">■ holds</text><text x="{:.1}" y="38" fill="#c62828">■ slips or misses</text><text x="{:.1}" y="38" fill="#888">■ invalid</text><text x="{:.1}" y="38" fill="#1b5e20">{shade}</text>
"##,
        doc.holding,
        doc.points.len(),
        doc.invalid,
        left + 70.0,
        left + 200.0,
        left + 280.0
    );
    for (k, p) in doc.points.iter().enumerate() {
        // Row-major with the last axis fastest: with two axes, x is the first.
        let (i, j) = if ay.is_some() {
            (k / ny, k % ny)
        } else {
            (k, 0)
        };
        let fill = if p.invalid.is_some() {
            "#cccccc".to_string()
        } else if p.holds {
            match (p.epsilon, range) {
                // A hand's holding points shade from light (the sweep's least ε)
                // to dark green (its largest).
                (Some(e), Some((lo, hi))) => {
                    let f = if hi > lo {
                        ((e - lo) / (hi - lo)).clamp(0.0, 1.0)
                    } else {
                        1.0
                    };
                    let mix = |a: f64, b: f64| (a + f * (b - a)).round() as u8;
                    format!(
                        "#{:02x}{:02x}{:02x}",
                        mix(200.0, 27.0),
                        mix(230.0, 94.0),
                        mix(201.0, 32.0)
                    )
                }
                _ => "#66bb6a".to_string(),
            }
        } else {
            "#ef9a9a".to_string()
        };
        let x = left + i as f64 * cell;
        let y = top + (ny - 1 - j) as f64 * cell;
        let _ = writeln!(
            s,
            r#"<rect x="{x:.1}" y="{y:.1}" width="{cell:.1}" height="{cell:.1}" fill="{fill}" stroke="white" stroke-width="0.5"/>"#
        );
    }
    // About six labels per axis, always the first and the last, each once.
    let labelled = |n: usize| -> std::collections::BTreeSet<usize> {
        (0..n)
            .step_by(n.div_ceil(6).max(1))
            .chain(std::iter::once(n - 1))
            .collect()
    };
    for i in labelled(nx) {
        let x = left + (i as f64 + 0.5) * cell;
        let _ = writeln!(
            s,
            r#"<text x="{x:.1}" y="{:.1}" text-anchor="middle" font-size="10">{}</text>"#,
            top + cell * ny as f64 + 14.0,
            short(ax.value(i))
        );
    }
    let _ = writeln!(
        s,
        r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
        left + cell * nx as f64 / 2.0,
        top + cell * ny as f64 + 34.0,
        ax.key
    );
    if let Some(ay) = ay {
        for j in labelled(ny) {
            let y = top + (ny - 1 - j) as f64 * cell + cell / 2.0 + 4.0;
            let _ = writeln!(
                s,
                r#"<text x="{:.1}" y="{y:.1}" text-anchor="end" font-size="10">{}</text>"#,
                left - 4.0,
                short(ay.value(j))
            );
        }
        let _ = writeln!(
            s,
            r#"<text transform="translate(14,{:.1}) rotate(-90)" text-anchor="middle">{}</text>"#,
            top + cell * ny as f64 / 2.0,
            ay.key
        );
    }
    s.push_str("</svg>\n");
    Ok(s)
}

fn short(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.into()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::raster::svg_to_png;
    use crate::gripper::sim::simulate;

    #[test]
    fn pictures_render() {
        let s = crate::gripper::sim::tests::fixture();
        let tr = simulate(&s);
        let svg = finger_poses_svg(&s, &tr);
        assert_eq!(
            svg.matches("<circle").count() - 3,
            9,
            "one object, three joints per pose"
        );
        // A scale bar and axes in each pose, and the legend once.
        assert_eq!(svg.matches(">20 mm<").count(), 3);
        assert_eq!(svg.matches(">y<").count(), 3);
        assert_eq!(svg.matches("this line is 1 N").count(), 1);
        svg_to_png(&svg).unwrap();
        let svg = joints_svg(&[("", &s, &tr)]);
        assert!(svg.contains("phase 2 at 0.876 s"));
        svg_to_png(&svg).unwrap();
    }

    #[test]
    fn short_numbers() {
        assert_eq!(short(0.0150), "0.015");
        assert_eq!(short(20.0), "20");
        assert_eq!(short(-0.0), "0");
        assert_eq!(short(-1.25), "-1.25");
    }
}
