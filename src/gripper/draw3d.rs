//! Fig. 15 and 16 for the 3D hand, as SVG: for each stage of the grasp (pre-shape,
//! middle closed, distal closed) an isometric view and two orthographic views, one
//! along the object's axis and one along the palm normal. Every view has the same
//! scale, a scale bar in mm, the palm frame's axes, the contact points and the
//! contact forces on the object as arrows, with a legend of their scale.
//!
//! Views are orthographic: a point p is drawn at (p·u, p·v) for the view's screen
//! axes u (right) and v (up), and e = u × v points at the viewer. Shapes are drawn
//! far to near by the depth of their centres along e (a painter's order, which is
//! exact for the separate convex pieces of a grasp except where they touch).

use std::fmt::Write;

use super::body::axes;
use super::draw::scale_bar;
use super::geometry::{cross, dot, Segment, Shape, Solid};
use super::hand3d::{SpatialGrasp, SpatialHand};
use super::hand_config::Gripper;
use super::spatial::{Chain, Pose};

const FINGER_COLOURS: [&str; 3] = ["#1f77b4", "#d62728", "#2ca02c"];
const FORCE_COLOUR: &str = "#e8a000";
const PANEL: f64 = 300.0;
const GAP: f64 = 16.0;
const ROW_HEAD: f64 = 22.0;
/// The force arrows' scale: 1 N is this long in the world (m).
const ARROW_PER_N: f64 = 0.01;

type V3 = [f64; 3];

fn unit(v: V3) -> V3 {
    let n = dot(v, v).sqrt();
    v.map(|x| x / n)
}

fn add(a: V3, b: V3, s: f64) -> V3 {
    [0, 1, 2].map(|k| a[k] + s * b[k])
}

/// A view: its name and its screen axes.
struct View {
    name: String,
    u: V3,
    v: V3,
}

impl View {
    /// Looking along −e (e towards the viewer), with `up` drawn as near to up as it
    /// can be.
    fn new(name: String, e: V3, up: V3) -> View {
        let e = unit(e);
        let mut up = add(up, e, -dot(up, e));
        if dot(up, up) < 1e-12 {
            up = add([0.0, 1.0, 0.0], e, -e[1]);
        }
        let v = unit(up);
        View {
            name,
            u: cross(v, e),
            v,
        }
    }

    fn e(&self) -> V3 {
        cross(self.u, self.v)
    }

    fn flat(&self, p: V3) -> [f64; 2] {
        [dot(p, self.u), dot(p, self.v)]
    }
}

/// One stage: its title, each finger's joints and the object's pose.
struct Stage {
    title: String,
    chains: Vec<Chain>,
    object: Solid,
    /// Contact points on the object and the force on it (N, palm frame).
    forces: Vec<(V3, V3)>,
}

fn stages(hand: &SpatialHand, out: &SpatialGrasp) -> Vec<Stage> {
    let n = out.path.len();
    let switch = out
        .fingers
        .iter()
        .filter_map(|f| f.switched_at)
        .fold(None, |a: Option<f64>, t| Some(a.map_or(t, |a| a.max(t))));
    let middle = switch
        .and_then(|ts| out.path.iter().position(|(t, _)| *t >= ts - 1e-12))
        .unwrap_or(n - 1);
    [
        ("pre-shape", 0),
        ("middle closed", middle),
        ("distal closed", n - 1),
    ]
    .into_iter()
    .map(|(name, k)| {
        let (t, state) = out.path[k];
        let object = Solid {
            centre: state.position,
            axes: axes(state.orientation),
            ..hand.object
        };
        let chains: Vec<Chain> = hand
            .fingers
            .iter()
            .zip(&out.trajectories)
            .map(|(f, tr)| {
                f.mount.chain(
                    &f.setup.finger,
                    Pose {
                        spread: f.spread,
                        q: tr.samples[k].q,
                    },
                )
            })
            .collect();
        let mut forces = Vec::new();
        for (chain, tr) in chains.iter().zip(&out.trajectories) {
            let normal_forces = tr.samples[k].contact;
            for (link, (a, b)) in links(chain).into_iter().enumerate() {
                let Some(touch) = object.touch(&Segment { a, b }, hand.link_radius) else {
                    continue;
                };
                // The recorded normal force of the middle and distal links; the
                // knuckle's from the contact law's spring.
                let f = if link == 0 {
                    hand.law.stiffness * touch.depth
                } else {
                    normal_forces[link - 1]
                };
                forces.push((touch.point, touch.normal.map(|x| -f * x)));
            }
        }
        // The palm's push, by the contact law's spring as the knuckle's.
        for p in object.leading_points([0.0, 0.0, -1.0]) {
            if p[2] < 0.0 {
                forces.push((p, [0.0, 0.0, -hand.law.stiffness * p[2]]));
            }
        }
        Stage {
            title: format!("{name}, t = {t:.3} s"),
            chains,
            object,
            forces,
        }
    })
    .collect()
}

fn links(c: &Chain) -> [(V3, V3); 3] {
    [
        (c.base, c.middle_joint),
        (c.middle_joint, c.distal_joint),
        (c.distal_joint, c.tip),
    ]
}

/// Points whose 2D convex hull is the object's outline in any view, and the edges
/// drawn on it (rims of a cylinder, edges of a box).
fn outline(s: &Solid, view: &View) -> (Vec<V3>, Vec<Vec<V3>>) {
    let local = |p: V3| -> V3 {
        let mut out = s.centre;
        for (k, axis) in s.axes.iter().enumerate() {
            out = add(out, *axis, p[k]);
        }
        out
    };
    let ring = |r: f64, z: f64| -> Vec<V3> {
        (0..=48)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / 48.0;
                local([r * a.cos(), r * a.sin(), z])
            })
            .collect()
    };
    match s.shape {
        Shape::Sphere { radius } => {
            let circle: Vec<V3> = (0..=48)
                .map(|i| {
                    let a = std::f64::consts::TAU * i as f64 / 48.0;
                    add(
                        add(s.centre, view.u, radius * a.cos()),
                        view.v,
                        radius * a.sin(),
                    )
                })
                .collect();
            (circle.clone(), vec![circle])
        }
        Shape::Cylinder {
            radius,
            half_length,
        } => {
            let (a, b) = (ring(radius, half_length), ring(radius, -half_length));
            let all = a.iter().chain(&b).copied().collect();
            (all, vec![a, b])
        }
        Shape::Box { half } => {
            let corner = |k: usize| {
                local([0, 1, 2].map(|j| if (k >> j) & 1 == 1 { half[j] } else { -half[j] }))
            };
            let corners: Vec<V3> = (0..8).map(corner).collect();
            let mut edges = Vec::new();
            for k in 0..8usize {
                for j in 0..3 {
                    if k & (1 << j) == 0 {
                        edges.push(vec![corner(k), corner(k | (1 << j))]);
                    }
                }
            }
            (corners, edges)
        }
    }
}

/// The convex hull of 2D points (Andrew's monotone chain), counter-clockwise.
fn hull(mut p: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let turn = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut h: Vec<[f64; 2]> = Vec::new();
    for pass in 0..2 {
        let start = h.len();
        let points: Vec<[f64; 2]> = if pass == 0 {
            p.clone()
        } else {
            p.iter().rev().copied().collect()
        };
        for q in points {
            while h.len() >= start + 2 && turn(h[h.len() - 2], h[h.len() - 1], q) <= 0.0 {
                h.pop();
            }
            h.push(q);
        }
        h.pop();
    }
    h
}

/// The palm: a plate around the finger bases, 15 mm beyond them.
fn palm(hand: &SpatialHand) -> [V3; 4] {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for f in &hand.fingers {
        for k in 0..2 {
            lo[k] = lo[k].min(f.mount.base[k] - 0.015);
            hi[k] = hi[k].max(f.mount.base[k] + 0.015);
        }
    }
    [
        [lo[0], lo[1], 0.0],
        [hi[0], lo[1], 0.0],
        [hi[0], hi[1], 0.0],
        [lo[0], hi[1], 0.0],
    ]
}

/// A panel being drawn: where its origin goes and the scale (px per m).
struct Panel<'a> {
    out: &'a mut String,
    view: &'a View,
    x0: f64,
    y0: f64,
    centre: [f64; 2],
    scale: f64,
}

impl Panel<'_> {
    fn px(&self, p: V3) -> (f64, f64) {
        let f = self.view.flat(p);
        (
            self.x0 + PANEL / 2.0 + (f[0] - self.centre[0]) * self.scale,
            self.y0 + PANEL / 2.0 - (f[1] - self.centre[1]) * self.scale,
        )
    }

    fn polygon(&mut self, points: &[V3], style: &str) {
        let flat: Vec<[f64; 2]> = points.iter().map(|&p| self.view.flat(p)).collect();
        let text: Vec<String> = hull(flat)
            .into_iter()
            .map(|f| {
                let x = self.x0 + PANEL / 2.0 + (f[0] - self.centre[0]) * self.scale;
                let y = self.y0 + PANEL / 2.0 - (f[1] - self.centre[1]) * self.scale;
                format!("{x:.1},{y:.1}")
            })
            .collect();
        let _ = writeln!(
            self.out,
            r#"<polygon points="{}" {style}/>"#,
            text.join(" ")
        );
    }

    fn polyline(&mut self, points: &[V3], style: &str) {
        let text: Vec<String> = points
            .iter()
            .map(|&p| {
                let (x, y) = self.px(p);
                format!("{x:.1},{y:.1}")
            })
            .collect();
        let _ = writeln!(
            self.out,
            r#"<polyline points="{}" fill="none" {style}/>"#,
            text.join(" ")
        );
    }

    fn line(&mut self, a: V3, b: V3, colour: &str, width: f64, extra: &str) {
        let ((x1, y1), (x2, y2)) = (self.px(a), self.px(b));
        let _ = writeln!(
            self.out,
            r#"<line x1="{x1:.1}" y1="{y1:.1}" x2="{x2:.1}" y2="{y2:.1}" stroke="{colour}" stroke-width="{width:.1}" stroke-linecap="round"{extra}/>"#
        );
    }

    fn arrow(&mut self, from: V3, to: V3) {
        let ((x1, y1), (x2, y2)) = (self.px(from), self.px(to));
        arrow_px(self.out, (x1, y1), (x2, y2));
    }

    fn dot(&mut self, p: V3, r: f64, fill: &str) {
        let (x, y) = self.px(p);
        let _ = writeln!(
            self.out,
            r##"<circle cx="{x:.1}" cy="{y:.1}" r="{r}" fill="{fill}" stroke="#222" stroke-width="0.8"/>"##
        );
    }
}

fn arrow_px(out: &mut String, (x1, y1): (f64, f64), (x2, y2): (f64, f64)) {
    let _ = writeln!(
        out,
        r#"<line x1="{x1:.1}" y1="{y1:.1}" x2="{x2:.1}" y2="{y2:.1}" stroke="{FORCE_COLOUR}" stroke-width="2"/>"#
    );
    let (dx, dy) = (x2 - x1, y2 - y1);
    let l = dx.hypot(dy);
    if l < 1.0 {
        return;
    }
    let (ux, uy) = (dx / l, dy / l);
    let head = 6.0_f64.min(l);
    let (bx, by) = (x2 - head * ux, y2 - head * uy);
    let _ = writeln!(
        out,
        r#"<polygon points="{x2:.1},{y2:.1} {:.1},{:.1} {:.1},{:.1}" fill="{FORCE_COLOUR}"/>"#,
        bx - 0.5 * head * uy,
        by + 0.5 * head * ux,
        bx + 0.5 * head * uy,
        by - 0.5 * head * ux
    );
}

/// Draws one stage in one view.
fn draw_view(p: &mut Panel, hand: &SpatialHand, stage: &Stage) {
    let e = p.view.e();
    let depth = |q: V3| dot(q, e);
    // Far to near: the palm, the object, each link.
    enum Piece {
        Palm,
        Object,
        Link(usize, V3, V3),
    }
    let plate = palm(hand);
    let mut pieces: Vec<(f64, Piece)> = vec![
        (
            depth([0, 1, 2].map(|k| plate.iter().map(|c| c[k]).sum::<f64>() / 4.0)),
            Piece::Palm,
        ),
        (depth(stage.object.centre), Piece::Object),
    ];
    for (i, chain) in stage.chains.iter().enumerate() {
        for (a, b) in links(chain) {
            pieces.push((depth(add(a, b, 1.0)) / 2.0, Piece::Link(i, a, b)));
        }
    }
    pieces.sort_by(|a, b| a.0.total_cmp(&b.0));
    let link_width = 2.0 * hand.link_radius * p.scale;
    for (_, piece) in pieces {
        match piece {
            Piece::Palm => p.polygon(&plate, r##"fill="#e4e4e4" stroke="#888" stroke-width="1""##),
            Piece::Object => {
                let (points, edges) = outline(&stage.object, p.view);
                p.polygon(
                    &points,
                    r##"fill="#cfe3f3" fill-opacity="0.85" stroke="#2b6a9b" stroke-width="1.5""##,
                );
                for edge in edges {
                    p.polyline(&edge, r##"stroke="#2b6a9b" stroke-width="0.8""##);
                }
            }
            Piece::Link(i, a, b) => {
                let colour = FINGER_COLOURS[i % 3];
                p.line(a, b, "#222", link_width + 1.5, "");
                p.line(a, b, colour, link_width, r#" stroke-opacity="0.9""#);
                p.dot(a, 2.0, "#fff");
            }
        }
    }
    for (point, force) in &stage.forces {
        p.dot(*point, 2.5, FORCE_COLOUR);
        p.arrow(*point, add(*point, *force, ARROW_PER_N));
    }
}

/// The palm frame's axes, drawn at (x, y) in px.
fn triad(out: &mut String, view: &View, x: f64, y: f64) {
    for (axis, name, colour) in [
        ([1.0, 0.0, 0.0], "x", "#c00"),
        ([0.0, 1.0, 0.0], "y", "#080"),
        ([0.0, 0.0, 1.0], "z", "#00c"),
    ] {
        let f = view.flat(axis);
        let (dx, dy) = (22.0 * f[0], -22.0 * f[1]);
        if dx.hypot(dy) < 3.0 {
            // Along the line of sight: ⊙ towards the viewer, ⊗ away.
            let towards = dot(axis, view.e()) > 0.0;
            let _ = writeln!(
                out,
                r#"<circle cx="{x:.1}" cy="{y:.1}" r="4" fill="none" stroke="{colour}"/><text x="{:.1}" y="{:.1}" fill="{colour}" font-size="11">{name} {}</text>"#,
                x + 6.0,
                y - 6.0,
                if towards { "⊙" } else { "⊗" }
            );
            continue;
        }
        let _ = writeln!(
            out,
            r#"<line x1="{x:.1}" y1="{y:.1}" x2="{:.1}" y2="{:.1}" stroke="{colour}" stroke-width="1.5"/><text x="{:.1}" y="{:.1}" fill="{colour}" font-size="11">{name}</text>"#,
            x + dx,
            y + dy,
            x + 1.25 * dx - 3.0,
            y + 1.25 * dy + 4.0
        );
    }
}

/// The views of a hand around its object: isometric, along the object's axis and
/// along the palm normal, each with the palm drawn above the object as a hand that
/// reaches down would be seen.
fn views(hand: &SpatialHand) -> [View; 3] {
    let down = [0.0, 0.0, -1.0];
    let (axis, axis_name) = match hand.object.shape {
        Shape::Cylinder { .. } => (hand.object.axes[2], "the cylinder's axis"),
        Shape::Box { .. } => (hand.object.axes[0], "the box's first edge"),
        Shape::Sphere { .. } => ([1.0, 0.0, 0.0], "x"),
    };
    [
        View::new("isometric".into(), [1.0, -1.0, 1.0], down),
        View::new(format!("along {axis_name}"), axis, down),
        View::new(
            "along the palm normal, from the object".into(),
            [0.0, 0.0, 1.0],
            [0.0, 1.0, 0.0],
        ),
    ]
}

/// Fig. 15/16 for the 3D hand: three stages, each in three views.
pub fn hand_poses_svg(g: &Gripper, out: &SpatialGrasp) -> String {
    let hand = &g.hand;
    let stages = stages(hand, out);
    let views = views(hand);
    // One scale for every panel: the largest extent of any stage in any view.
    let mut extent = 0.0_f64;
    let mut centres = Vec::new();
    for view in &views {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        let mut grow = |p: V3, r: f64| {
            let f = view.flat(p);
            for k in 0..2 {
                lo[k] = lo[k].min(f[k] - r);
                hi[k] = hi[k].max(f[k] + r);
            }
        };
        for s in &stages {
            for c in &s.chains {
                for q in [c.base, c.middle_joint, c.distal_joint, c.tip] {
                    grow(q, hand.link_radius);
                }
            }
            grow(s.object.centre, s.object.shape.bounding_radius());
        }
        for q in palm(hand) {
            grow(q, 0.0);
        }
        extent = extent.max(hi[0] - lo[0]).max(hi[1] - lo[1]);
        centres.push([(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0]);
    }
    let scale = (PANEL - 40.0) / extent.max(1e-3);
    let head = 52.0;
    let legend = 58.0;
    let width = 3.0 * PANEL + 4.0 * GAP;
    let height = head + 3.0 * (PANEL + ROW_HEAD + GAP) + legend;
    let mut svg = String::new();
    let _ = write!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" viewBox="0 0 {width:.0} {height:.0}" font-family="DejaVu Sans, Arial, sans-serif" font-size="12">
<rect width="100%" height="100%" fill="white"/>
"#
    );
    let v = &out.verdict;
    let _ = writeln!(
        svg,
        r#"<text x="{GAP}" y="22" font-size="15" font-weight="bold">{} grasp: {}</text>"#,
        g.grasp.as_str(),
        if v.holds { "holds" } else { "does not hold" }
    );
    let _ = writeln!(
        svg,
        r#"<text x="{GAP}" y="40">force closure {}, ε = {:.4}, weight {}; deepest link overlap {:.2} mm</text>"#,
        if v.force_closure { "yes" } else { "no" },
        v.epsilon,
        if v.weight_held { "held" } else { "not held" },
        out.max_link_penetration * 1e3
    );
    for (row, stage) in stages.iter().enumerate() {
        let y0 = head + row as f64 * (PANEL + ROW_HEAD + GAP);
        for (col, view) in views.iter().enumerate() {
            let x0 = GAP + col as f64 * (PANEL + GAP);
            if col == 0 {
                let _ = writeln!(
                    svg,
                    r#"<text x="{x0:.1}" y="{:.1}" font-weight="bold">{}</text>"#,
                    y0 + 14.0,
                    stage.title
                );
            }
            let _ = writeln!(
                svg,
                r##"<text x="{:.1}" y="{:.1}" fill="#444" font-size="11">{}</text>"##,
                x0 + 6.0,
                y0 + ROW_HEAD + 14.0,
                view.name
            );
            let top = y0 + ROW_HEAD;
            let _ = writeln!(
                svg,
                r##"<rect x="{x0:.1}" y="{top:.1}" width="{PANEL}" height="{PANEL}" fill="none" stroke="#bbb"/>"##
            );
            let mut panel = Panel {
                out: &mut svg,
                view,
                x0,
                y0: top,
                centre: centres[col],
                scale,
            };
            draw_view(&mut panel, hand, stage);
            // A 20 mm scale bar, bottom left; the axes, bottom right.
            scale_bar(&mut svg, x0 + 12.0, top + PANEL - 14.0, scale);
            triad(&mut svg, view, x0 + PANEL - 40.0, top + PANEL - 30.0);
        }
    }
    // The legend.
    let ly = height - legend + 18.0;
    let mut x = GAP;
    for (f, colour) in hand.fingers.iter().zip(FINGER_COLOURS) {
        let _ = writeln!(
            svg,
            r##"<line x1="{x:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{colour}" stroke-width="6" stroke-linecap="round"/><text x="{:.1}" y="{ly:.1}">{}</text>"##,
            ly - 4.0,
            x + 24.0,
            ly - 4.0,
            x + 32.0,
            f.name
        );
        x += 90.0;
    }
    let _ = writeln!(
        svg,
        r##"<rect x="{x:.1}" y="{:.1}" width="20" height="10" fill="#cfe3f3" stroke="#2b6a9b"/><text x="{:.1}" y="{ly:.1}">object</text><rect x="{:.1}" y="{:.1}" width="20" height="10" fill="#e4e4e4" stroke="#888"/><text x="{:.1}" y="{ly:.1}">palm (z = 0)</text>"##,
        ly - 9.0,
        x + 26.0,
        x + 90.0,
        ly - 9.0,
        x + 116.0
    );
    let ly2 = ly + 24.0;
    let _ = writeln!(
        svg,
        r##"<circle cx="{:.1}" cy="{:.1}" r="2.5" fill="{FORCE_COLOUR}" stroke="#222" stroke-width="0.8"/><text x="{:.1}" y="{ly2:.1}">contact point</text>"##,
        GAP + 6.0,
        ly2 - 4.0,
        GAP + 16.0
    );
    let one_newton = ARROW_PER_N * scale;
    let ax = GAP + 130.0;
    arrow_px(&mut svg, (ax, ly2 - 4.0), (ax + one_newton, ly2 - 4.0));
    let _ = writeln!(
        svg,
        r#"<text x="{:.1}" y="{ly2:.1}">contact force on the object: this arrow is 1 N (drawn {:.0} mm per N)</text>"#,
        ax + one_newton + 8.0,
        ARROW_PER_N * 1e3
    );
    svg.push_str("</svg>\n");
    svg
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hull_of_a_square_and_its_centre_is_the_square() {
        let h = hull(vec![
            [0.0, 0.0],
            [1.0, 0.0],
            [1.0, 1.0],
            [0.0, 1.0],
            [0.5, 0.5],
        ]);
        assert_eq!(h, [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
    }

    #[test]
    fn views_are_right_handed_and_keep_the_palm_up() {
        let hand =
            crate::gripper::hand_config::parse_gripper(include_str!("../../fixtures/gripper.toml"))
                .unwrap()
                .hand;
        for view in views(&hand) {
            let e = view.e();
            assert!((dot(view.u, view.v)).abs() < 1e-12);
            assert!((dot(e, e) - 1.0).abs() < 1e-12);
            // The palm (z = 0) is drawn above the object (z > 0) wherever z is seen.
            let up = view.flat([0.0, 0.0, -1.0])[1];
            assert!(up >= -1e-12, "{}", view.name);
        }
    }
}
