//! Charts as SVG: the convergence chart of Fig. 4 (per algorithm, the median over runs
//! of the best fitness so far, with its interquartile band, on one shared axis) and
//! time charts stacked over one time axis (the joint angles and tendon force of
//! Fig. 14).
//!
//! Written by hand because the chart is simple and the bytes must be deterministic
//! (numbers are printed with fixed precision).

use std::fmt::Write;

/// One line of a chart.
pub struct Series<'a> {
    pub label: &'a str,
    pub colour: &'a str,
    pub points: Vec<(f64, f64)>,
}

const LEFT: f64 = 64.0;
const RIGHT: f64 = 16.0;
const TOP: f64 = 36.0;
const BOTTOM: f64 = 48.0;

/// "Nice" tick step for a range (1, 2 or 5 × 10^k), about `want` ticks.
fn tick_step(span: f64, want: f64) -> f64 {
    if span <= 0.0 || !span.is_finite() {
        return 1.0;
    }
    let raw = span / want;
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    let nice = if norm < 1.5 {
        1.0
    } else if norm < 3.5 {
        2.0
    } else if norm < 7.5 {
        5.0
    } else {
        10.0
    };
    nice * mag
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// A series as a polyline through the mapped points.
fn polyline(s: &mut String, series: &Series, px: &dyn Fn(f64) -> f64, py: &dyn Fn(f64) -> f64) {
    let pts: Vec<String> = series
        .points
        .iter()
        .map(|&(x, y)| format!("{:.1},{:.1}", px(x), py(y)))
        .collect();
    let _ = writeln!(
        s,
        r#"<polyline fill="none" stroke="{}" stroke-width="1.5" points="{}"/>"#,
        series.colour,
        pts.join(" ")
    );
}

/// A legend entry: a short line in the series' colour and its label, at (lx, ly).
fn legend(s: &mut String, series: &Series, lx: f64, ly: f64) {
    let _ = writeln!(
        s,
        r#"<line x1="{lx:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{}" stroke-width="2"/><text x="{:.1}" y="{ly:.1}">{}</text>"#,
        ly - 4.0,
        lx + 20.0,
        ly - 4.0,
        series.colour,
        lx + 26.0,
        escape(series.label)
    );
}

/// A median line with its band (x, lower, median, upper) for one algorithm.
pub struct Band<'a> {
    pub label: String,
    pub colour: &'a str,
    pub points: Vec<(f64, f64, f64, f64)>,
}

const BW: f64 = 760.0;
const BH: f64 = 420.0;

/// One chart of bands on a shared axis: each band shaded between its lower and upper
/// values, its median drawn over it, and a legend naming each; `reference` is a
/// dashed horizontal line with its label (the proven optimum).
pub fn band_chart_svg(
    title: &str,
    bands: &[Band],
    x_label: &str,
    y_label: &str,
    reference: Option<(f64, &str)>,
) -> String {
    let all = || bands.iter().flat_map(|b| b.points.iter());
    let (mut y0, mut y1) = all().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
        (a.min(p.1), b.max(p.3))
    });
    if let Some((r, _)) = reference {
        (y0, y1) = (y0.min(r), y1.max(r));
    }
    if !y0.is_finite() {
        (y0, y1) = (0.0, 1.0);
    }
    if y1 - y0 < 1e-9 {
        y0 -= 0.05;
        y1 += 0.05;
    }
    let ystep = tick_step(y1 - y0, 6.0);
    let (y0, y1) = ((y0 / ystep).floor() * ystep, (y1 / ystep).ceil() * ystep);
    let x1 = all().map(|p| p.0).fold(1.0f64, f64::max);
    let xstep = tick_step(x1, 8.0);
    let x1 = (x1 / xstep).ceil() * xstep;
    let (pw, ph) = (BW - LEFT - RIGHT, BH - TOP - BOTTOM);
    let px = |x: f64| LEFT + x / x1 * pw;
    let py = |y: f64| TOP + (1.0 - (y - y0) / (y1 - y0)) * ph;
    let mut s = String::new();
    let _ = write!(
        s,
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{BW:.0}" height="{BH:.0}" viewBox="0 0 {BW:.0} {BH:.0}" font-family="DejaVu Sans, Arial, sans-serif" font-size="12">
<rect width="100%" height="100%" fill="white"/>
<text x="{:.1}" y="22" text-anchor="middle" font-size="14" font-weight="bold">{}</text>
<rect x="{LEFT:.1}" y="{TOP:.1}" width="{pw:.1}" height="{ph:.1}" fill="none" stroke="#444"/>
"##,
        LEFT + pw / 2.0,
        escape(title)
    );
    let mut t = 0.0;
    while t <= x1 + 1e-9 {
        let x = px(t);
        let _ = writeln!(
            s,
            r##"<line x1="{x:.1}" y1="{:.1}" x2="{x:.1}" y2="{:.1}" stroke="#444"/><text x="{x:.1}" y="{:.1}" text-anchor="middle">{}</text>"##,
            TOP + ph,
            TOP + ph + 5.0,
            TOP + ph + 18.0,
            t
        );
        t += xstep;
    }
    let mut v = y0;
    while v <= y1 + 1e-9 {
        let y = py(v);
        let _ = writeln!(
            s,
            r##"<line x1="{LEFT:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#ddd"/><text x="{:.1}" y="{:.1}" text-anchor="end">{:.2}</text>"##,
            LEFT + pw,
            LEFT - 6.0,
            y + 4.0,
            v
        );
        v += ystep;
    }
    let _ = writeln!(
        s,
        r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
        LEFT + pw / 2.0,
        BH - 10.0,
        escape(x_label)
    );
    let _ = writeln!(
        s,
        r#"<text transform="translate(16,{:.1}) rotate(-90)" text-anchor="middle">{}</text>"#,
        TOP + ph / 2.0,
        escape(y_label)
    );
    for band in bands {
        // The band: along the upper values, then back along the lower ones.
        let outline: Vec<String> = band
            .points
            .iter()
            .map(|p| format!("{:.1},{:.1}", px(p.0), py(p.3)))
            .chain(
                band.points
                    .iter()
                    .rev()
                    .map(|p| format!("{:.1},{:.1}", px(p.0), py(p.1))),
            )
            .collect();
        let _ = writeln!(
            s,
            r#"<polygon fill="{}" fill-opacity="0.18" stroke="none" points="{}"/>"#,
            band.colour,
            outline.join(" ")
        );
    }
    if let Some((r, label)) = reference {
        let y = py(r);
        let _ = writeln!(
            s,
            r##"<line x1="{LEFT:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#222" stroke-dasharray="6 4"/><text x="{:.1}" y="{:.1}" text-anchor="end">{} {r:.6}</text>"##,
            LEFT + pw,
            LEFT + pw - 6.0,
            y - 5.0,
            escape(label)
        );
    }
    for (k, band) in bands.iter().enumerate() {
        let median = Series {
            label: &band.label,
            colour: band.colour,
            points: band.points.iter().map(|p| (p.0, p.2)).collect(),
        };
        polyline(&mut s, &median, &px, &py);
        let ly = TOP + ph - 12.0 - 18.0 * (bands.len() - 1 - k) as f64;
        let lx = LEFT + pw - 190.0;
        let _ = writeln!(
            s,
            r#"<rect x="{lx:.1}" y="{:.1}" width="20" height="10" fill="{}" fill-opacity="0.18"/>"#,
            ly - 9.0,
            band.colour
        );
        legend(&mut s, &median, lx, ly);
    }
    s.push_str("</svg>\n");
    s
}

/// One panel of a time chart: its own y range and label, and vertical markers
/// (time, label) drawn dashed across it.
pub struct TimePanel<'a> {
    pub title: String,
    pub y_label: &'a str,
    pub series: Vec<Series<'a>>,
    /// Dashed horizontal reference lines (value, colour, legend label): targets,
    /// limits. Lines with the same label share one legend entry.
    pub references: Vec<(f64, &'a str, &'a str)>,
    pub markers: Vec<(f64, String)>,
    /// The markers' legend entry.
    pub marker_label: &'a str,
}

const TW: f64 = 720.0;
const TH: f64 = 230.0;

/// Panels stacked vertically over a shared time axis, each with its own y range
/// (joint angles and tendon force, as in Fig. 14).
pub fn time_chart_svg(panels: &[TimePanel], x_label: &str) -> String {
    let x1 = panels
        .iter()
        .flat_map(|p| p.series.iter())
        .flat_map(|s| s.points.iter())
        .map(|&(x, _)| x)
        .fold(0.0f64, f64::max)
        .max(1e-9);
    let xstep = tick_step(x1, 8.0);
    let x1 = (x1 / xstep).ceil() * xstep;
    let total_h = TH * panels.len().max(1) as f64 + 20.0;
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{TW:.0}" height="{total_h:.0}" viewBox="0 0 {TW:.0} {total_h:.0}" font-family="DejaVu Sans, Arial, sans-serif" font-size="12">
<rect width="100%" height="100%" fill="white"/>
"#
    );
    let pw = TW - LEFT - RIGHT - 110.0;
    for (k, panel) in panels.iter().enumerate() {
        let oy = TH * k as f64;
        let ph = TH - TOP - BOTTOM;
        let values = panel
            .series
            .iter()
            .flat_map(|s| s.points.iter().map(|p| p.1))
            .chain(panel.references.iter().map(|r| r.0));
        let (mut y0, mut y1) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
            (a.min(y), b.max(y))
        });
        if !y0.is_finite() {
            (y0, y1) = (0.0, 1.0);
        }
        if y1 - y0 < 1e-9 {
            y0 -= 0.5;
            y1 += 0.5;
        }
        let ystep = tick_step(y1 - y0, 5.0);
        let (y0, y1) = ((y0 / ystep).floor() * ystep, (y1 / ystep).ceil() * ystep);
        let px = |x: f64| LEFT + x / x1 * pw;
        let py = |y: f64| oy + TOP + (1.0 - (y - y0) / (y1 - y0)) * ph;
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle" font-size="14" font-weight="bold">{}</text>"#,
            LEFT + pw / 2.0,
            oy + 22.0,
            escape(&panel.title)
        );
        let _ = writeln!(
            s,
            r##"<rect x="{LEFT:.1}" y="{:.1}" width="{pw:.1}" height="{ph:.1}" fill="none" stroke="#444"/>"##,
            oy + TOP
        );
        let mut t = 0.0;
        while t <= x1 + 1e-9 {
            let x = px(t);
            let _ = writeln!(
                s,
                r##"<line x1="{x:.1}" y1="{:.1}" x2="{x:.1}" y2="{:.1}" stroke="#444"/><text x="{x:.1}" y="{:.1}" text-anchor="middle">{}</text>"##,
                oy + TOP + ph,
                oy + TOP + ph + 5.0,
                oy + TOP + ph + 18.0,
                format_tick(t, xstep)
            );
            t += xstep;
        }
        let mut v = y0;
        while v <= y1 + 1e-9 {
            let y = py(v);
            let _ = writeln!(
                s,
                r##"<line x1="{LEFT:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#ddd"/><text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"##,
                LEFT + pw,
                LEFT - 6.0,
                y + 4.0,
                format_tick(v, ystep)
            );
            v += ystep;
        }
        let _ = writeln!(
            s,
            r#"<text transform="translate(16,{:.1}) rotate(-90)" text-anchor="middle">{}</text>"#,
            oy + TOP + ph / 2.0,
            escape(panel.y_label)
        );
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
            LEFT + pw / 2.0,
            oy + TH - 10.0,
            escape(x_label)
        );
        for (value, colour, _) in &panel.references {
            let y = py(*value);
            let _ = writeln!(
                s,
                r#"<line x1="{LEFT:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="{colour}" stroke-dasharray="6 4" stroke-width="1"/>"#,
                LEFT + pw
            );
        }
        for (t, label) in &panel.markers {
            let x = px(*t);
            let _ = writeln!(
                s,
                r##"<line x1="{x:.1}" y1="{:.1}" x2="{x:.1}" y2="{:.1}" stroke="#888" stroke-dasharray="3 3"/><text x="{:.1}" y="{:.1}" fill="#666" font-size="11">{}</text>"##,
                oy + TOP,
                oy + TOP + ph,
                x + 4.0,
                oy + TOP + 14.0,
                escape(label)
            );
        }
        for (j, series) in panel.series.iter().enumerate() {
            polyline(&mut s, series, &px, &py);
            legend(
                &mut s,
                series,
                LEFT + pw + 12.0,
                oy + TOP + 12.0 + 16.0 * j as f64,
            );
        }
        // Every drawn line is in the legend: the references, then the markers.
        let mut labels: Vec<(&str, &str, &str)> = Vec::new();
        for (_, colour, label) in &panel.references {
            if !labels.iter().any(|l| l.2 == *label) {
                labels.push((colour, "6 4", label));
            }
        }
        if !panel.markers.is_empty() {
            labels.push(("#888", "3 3", panel.marker_label));
        }
        for (k, (colour, dash, label)) in labels.into_iter().enumerate() {
            let ly = oy + TOP + 12.0 + 16.0 * (panel.series.len() + k) as f64;
            let lx = LEFT + pw + 12.0;
            let _ = writeln!(
                s,
                r#"<line x1="{lx:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{colour}" stroke-dasharray="{dash}" stroke-width="1.5"/><text x="{:.1}" y="{ly:.1}">{}</text>"#,
                ly - 4.0,
                lx + 20.0,
                ly - 4.0,
                lx + 26.0,
                escape(label)
            );
        }
    }
    s.push_str("</svg>\n");
    s
}

/// A tick label with as many decimals as the step needs.
fn format_tick(v: f64, step: f64) -> String {
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    let v = if v.abs() < step * 1e-9 { 0.0 } else { v };
    format!("{v:.decimals$}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_nice() {
        assert_eq!(tick_step(100.0, 5.0), 20.0);
        assert_eq!(tick_step(0.5, 5.0), 0.1);
        assert_eq!(tick_step(7.0, 5.0), 1.0);
    }

    #[test]
    fn time_chart_has_its_panels_markers_and_references() {
        let panel = |title: &str| TimePanel {
            title: title.into(),
            y_label: "deg",
            series: vec![Series {
                label: "q2",
                colour: "blue",
                points: vec![(0.0, 0.0), (2.0, 60.0)],
            }],
            references: vec![(60.0, "blue", "q2 target")],
            markers: vec![(0.9, "phase 2".into())],
            marker_label: "phase switch",
        };
        let svg = time_chart_svg(&[panel("angles"), panel("force")], "time (s)");
        assert_eq!(svg.matches("<polyline").count(), 2);
        // The reference line and its legend entry, in each panel.
        assert_eq!(svg.matches("stroke-dasharray=\"6 4\"").count(), 4);
        assert_eq!(svg.matches(">q2 target<").count(), 2);
        assert_eq!(svg.matches(">phase switch<").count(), 2);
        assert_eq!(svg.matches("phase 2").count(), 2);
        assert!(
            svg.contains(">0.4<") && svg.contains(">60<"),
            "ticks of 0.2 s and 10°"
        );
        crate::cli::raster::svg_to_png(&svg).unwrap();
    }

    #[test]
    fn band_chart_draws_a_band_a_median_and_a_legend_per_algorithm() {
        let band = |label: &str, colour| Band {
            label: label.into(),
            colour,
            points: vec![(0.0, 1.0, 1.1, 1.2), (10.0, 1.3, 1.4, 1.5)],
        };
        let svg = band_chart_svg(
            "A <title>",
            &[
                band("sga (10 runs)", "red"),
                band("ga-paper (10 runs)", "blue"),
            ],
            "generation",
            "FF",
            Some((1.45, "proven optimum")),
        );
        assert_eq!(svg.matches("<polygon").count(), 2);
        // Two medians; the optimum is a dashed line.
        assert_eq!(svg.matches("<polyline").count(), 2);
        assert_eq!(svg.matches("stroke-dasharray").count(), 1);
        assert!(svg.contains("A &lt;title&gt;") && svg.contains("ga-paper (10 runs)"));
        // A band goes out along the upper values and back along the lower ones.
        let outline = svg.split("points=\"").nth(1).unwrap();
        let outline = outline.split('"').next().unwrap();
        assert_eq!(outline.split(' ').count(), 4, "{outline}");
    }
}
