//! A small log-log scatter plot as SVG text, for the trade benchmark: panels side by side,
//! a colour per series, each point labelled, a Pareto front drawn as a step line. SVG is
//! text, renders in browsers and on GitHub, and needs no crate (plotters would add a font
//! stack for four scatter panels).

use std::fmt::Write;

/// One series of points ((x, y), label).
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend name.
    pub name: String,
    /// Points with their labels.
    pub points: Vec<((f64, f64), String)>,
}

/// One panel.
#[derive(Clone, Debug)]
pub struct Plot {
    /// Title above the panel.
    pub title: String,
    /// Axis labels.
    pub x_label: String,
    /// Axis labels.
    pub y_label: String,
    /// The series.
    pub series: Vec<Series>,
    /// The Pareto front, sorted by x, drawn as a line.
    pub front: Vec<(f64, f64)>,
}

const COLOURS: [&str; 6] = [
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b",
];
const PANEL_W: f64 = 520.0;
const PANEL_H: f64 = 420.0;
const MARGIN_L: f64 = 70.0;
const MARGIN_B: f64 = 55.0;
const MARGIN_T: f64 = 52.0;
const MARGIN_R: f64 = 20.0;

/// Decades covering the positive finite values, at least one.
fn decades(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite() && *v > 0.0) {
        lo = lo.min(v.log10());
        hi = hi.max(v.log10());
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    // A point on a decade line gets room to its side (labels run to the right).
    let (lo, hi) = ((lo - 0.05).floor(), (hi + 0.05).ceil());
    (lo, hi)
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The panels side by side under a common `caption`, as an SVG document.
pub fn render(panels: &[Plot], caption: &str) -> String {
    let width = PANEL_W * panels.len().max(1) as f64;
    let height = PANEL_H + 60.0;
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(
        s,
        r#"<rect width="{width}" height="{height}" fill="white"/><text x="{}" y="{}" text-anchor="middle" font-size="13">{}</text>"#,
        width / 2.0,
        height - 12.0,
        escape(caption)
    );
    for (k, plot) in panels.iter().enumerate() {
        let ox = k as f64 * PANEL_W;
        let all = || {
            plot.series
                .iter()
                .flat_map(|se| se.points.iter().map(|p| p.0))
        };
        let (x0, x1) = decades(all().map(|p| p.0));
        let (y0, y1) = decades(all().map(|p| p.1));
        let (pw, ph) = (PANEL_W - MARGIN_L - MARGIN_R, PANEL_H - MARGIN_T - MARGIN_B);
        let px = |x: f64| ox + MARGIN_L + (x.max(1e-30).log10() - x0) / (x1 - x0) * pw;
        let py = |y: f64| MARGIN_T + ph - (y.max(1e-30).log10() - y0) / (y1 - y0) * ph;
        let _ = writeln!(
            s,
            r#"<text x="{}" y="22" text-anchor="middle" font-size="15">{}</text><rect x="{}" y="{MARGIN_T}" width="{pw}" height="{ph}" fill="none" stroke="black"/>"#,
            ox + MARGIN_L + pw / 2.0,
            escape(&plot.title),
            ox + MARGIN_L
        );
        // Decade grid lines and tick labels.
        for d in x0 as i32..=x1 as i32 {
            let x = px(10f64.powi(d));
            let _ = writeln!(
                s,
                r##"<line x1="{x}" y1="{MARGIN_T}" x2="{x}" y2="{}" stroke="#ddd"/><text x="{x}" y="{}" text-anchor="middle">{}</text>"##,
                MARGIN_T + ph,
                MARGIN_T + ph + 16.0,
                10f64.powi(d)
            );
        }
        for d in y0 as i32..=y1 as i32 {
            let y = py(10f64.powi(d));
            let _ = writeln!(
                s,
                r##"<line x1="{}" y1="{y}" x2="{}" y2="{y}" stroke="#ddd"/><text x="{}" y="{}" text-anchor="end">{}</text>"##,
                ox + MARGIN_L,
                ox + MARGIN_L + pw,
                ox + MARGIN_L - 6.0,
                y + 4.0,
                10f64.powi(d)
            );
        }
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{}" text-anchor="middle">{}</text><text transform="translate({},{}) rotate(-90)" text-anchor="middle">{}</text>"#,
            ox + MARGIN_L + pw / 2.0,
            PANEL_H - 18.0,
            escape(&plot.x_label),
            ox + 18.0,
            MARGIN_T + ph / 2.0,
            escape(&plot.y_label)
        );
        if plot.front.len() > 1 {
            let pts: Vec<String> = plot
                .front
                .iter()
                .map(|&(x, y)| format!("{:.1},{:.1}", px(x), py(y)))
                .collect();
            let _ = writeln!(
                s,
                r##"<polyline points="{}" fill="none" stroke="#444" stroke-width="1.5" stroke-dasharray="5,3"/>"##,
                pts.join(" ")
            );
        }
        for (c, se) in plot.series.iter().enumerate() {
            let colour = COLOURS[c % COLOURS.len()];
            for ((x, y), label) in &se.points {
                if !(x.is_finite() && y.is_finite()) {
                    continue;
                }
                let on_front = plot.front.iter().any(|f| f == &(*x, *y));
                let _ = writeln!(
                    s,
                    r#"<circle cx="{:.1}" cy="{:.1}" r="{}" fill="{colour}" stroke="black" stroke-width="{}"/><text x="{:.1}" y="{:.1}" font-size="9" fill="{colour}">{}</text>"#,
                    px(*x),
                    py(*y),
                    if on_front { 5.5 } else { 4.0 },
                    if on_front { 1.5 } else { 0.0 },
                    px(*x) + 7.0,
                    py(*y) + 3.0,
                    escape(label)
                );
            }
            // The legend: one row between the title and the frame.
            let ly = MARGIN_T - 12.0;
            let lx = ox + MARGIN_L + 100.0 * c as f64;
            let _ = writeln!(
                s,
                r#"<circle cx="{lx}" cy="{}" r="4" fill="{colour}"/><text x="{}" y="{ly}">{}</text>"#,
                ly - 4.0,
                lx + 8.0,
                escape(&se.name)
            );
        }
    }
    s.push_str("</svg>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_land_inside_their_panel_on_log_axes() {
        let plot = Plot {
            title: "t".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            series: vec![Series {
                name: "a".into(),
                points: vec![((0.5, 2.0), "p".into()), ((50.0, 0.02), "q".into())],
            }],
            front: vec![(0.5, 2.0), (50.0, 0.02)],
        };
        let svg = render(&[plot], "c");
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        // 0.5 .. 50 spans the decades 0.1 .. 100; 0.02 .. 2 spans 0.01 .. 10.
        assert_eq!(decades([0.5, 50.0].into_iter()), (-1.0, 2.0));
        assert_eq!(decades([0.02, 2.0].into_iter()), (-2.0, 1.0));
        assert_eq!(
            svg.matches("<circle").count(),
            3,
            "two points and a legend dot"
        );
        assert!(svg.contains("<polyline"), "the front is drawn");
    }
}
