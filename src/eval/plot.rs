//! `trajectory.svg`: ground truth, raw GPS, the estimate and the outages, north up, to scale.
//!
//! Plain SVG 1.1 text. Every polyline carries a class: `ground-truth`, `raw-gps`, `estimate`,
//! `outage` (a wide translucent band under the ground truth inside each outage).

use std::fmt::Write;

/// What to draw; positions `[east_m, north_m]`.
#[derive(Debug, Clone, Copy)]
pub struct PlotInput<'a> {
    pub title: &'a str,
    pub ground_truth: &'a [[f64; 2]],
    pub raw_gps: &'a [Vec<[f64; 2]>],
    pub estimate: &'a [Vec<[f64; 2]>],
    pub outages: &'a [Vec<[f64; 2]>],
}

/// Image width, pixels; the height follows the trajectory's aspect ratio within
/// [`MIN_PLOT_PX`, `MAX_PLOT_PX`] plus the legend band on top and the scale-bar band below.
const WIDTH_PX: f64 = 900.0;
const MARGIN_PX: f64 = 20.0;
const LEGEND_BAND_PX: f64 = 30.0;
const SCALE_BAND_PX: f64 = 30.0;
const MIN_PLOT_PX: f64 = 200.0;
const MAX_PLOT_PX: f64 = 860.0;

/// Escapes `&`, `<`, `>` and `"` for SVG text and attributes.
pub fn xml_escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            c => o.push(c),
        }
    }
    o
}

/// The largest `{1, 2, 5}·10^k` not above `x` (for the scale bar).
pub fn nice_length(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(x.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * p)
        .find(|&v| v <= x)
        .unwrap_or(p)
}

/// `x = x₀ + (e − e_min)·k`, `y = y₀ − (n − n_min)·k` (north up), content centred.
struct View {
    min: [f64; 2],
    px_per_m: f64,
    x0_px: f64,
    y0_px: f64,
}

impl View {
    fn px(&self, p: [f64; 2]) -> (f64, f64) {
        (
            self.x0_px + (p[0] - self.min[0]) * self.px_per_m,
            self.y0_px - (p[1] - self.min[1]) * self.px_per_m,
        )
    }

    fn points(&self, line: &[[f64; 2]]) -> String {
        let mut s = String::with_capacity(line.len() * 14);
        for p in line.iter().filter(|p| p[0].is_finite() && p[1].is_finite()) {
            let (x, y) = self.px(*p);
            let _ = write!(s, "{x:.1},{y:.1} ");
        }
        s.trim_end().to_string()
    }
}

/// The SVG document.
pub fn trajectory_svg(input: &PlotInput) -> String {
    let all = input
        .ground_truth
        .iter()
        .chain(input.raw_gps.iter().flatten())
        .chain(input.estimate.iter().flatten())
        .filter(|p| p[0].is_finite() && p[1].is_finite());
    let (mut min, mut max) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in all {
        for i in 0..2 {
            min[i] = min[i].min(p[i]);
            max[i] = max[i].max(p[i]);
        }
    }
    if !min[0].is_finite() {
        (min, max) = ([0.0, 0.0], [1.0, 1.0]);
    }
    let span = [(max[0] - min[0]).max(1.0), (max[1] - min[1]).max(1.0)];
    let inner_w = WIDTH_PX - 2.0 * MARGIN_PX;
    let px_per_m = (inner_w / span[0]).min(MAX_PLOT_PX / span[1]);
    let plot_h = (span[1] * px_per_m).clamp(MIN_PLOT_PX, MAX_PLOT_PX).ceil();
    let height_px = LEGEND_BAND_PX + 2.0 * MARGIN_PX + plot_h + SCALE_BAND_PX;
    let view = View {
        min,
        px_per_m,
        x0_px: MARGIN_PX + 0.5 * (inner_w - span[0] * px_per_m),
        y0_px: LEGEND_BAND_PX + MARGIN_PX + 0.5 * (plot_h + span[1] * px_per_m),
    };
    let mut s = String::new();
    let _ = writeln!(
        s,
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" width=\"{WIDTH_PX}\" height=\"{height_px}\" viewBox=\"0 0 {WIDTH_PX} {height_px}\" font-family=\"sans-serif\" font-size=\"12\">"
    );
    let _ = writeln!(s, "<title>{}</title>", xml_escape(input.title));
    let _ = writeln!(
        s,
        "<rect x=\"0\" y=\"0\" width=\"{WIDTH_PX}\" height=\"{height_px}\" fill=\"white\"/>"
    );
    let line = |s: &mut String, class: &str, pts: &[[f64; 2]], style: &str| {
        let _ = writeln!(
            s,
            "<polyline class=\"{class}\" fill=\"none\" {style} points=\"{}\"/>",
            view.points(pts)
        );
    };
    for o in input.outages.iter().filter(|o| !o.is_empty()) {
        line(&mut s, "outage", o, "stroke=\"#ff9900\" stroke-opacity=\"0.35\" stroke-width=\"14\" stroke-linecap=\"round\"");
    }
    if !input.ground_truth.is_empty() {
        line(
            &mut s,
            "ground-truth",
            input.ground_truth,
            "stroke=\"#222222\" stroke-width=\"2\"",
        );
    }
    for g in input.raw_gps {
        line(
            &mut s,
            "raw-gps",
            g,
            "stroke=\"#d62728\" stroke-width=\"1\" stroke-dasharray=\"3,2\"",
        );
    }
    for e in input.estimate {
        line(
            &mut s,
            "estimate",
            e,
            "stroke=\"#1f77b4\" stroke-width=\"1.5\"",
        );
    }
    let legend: Vec<(&str, &str, f64)> = [
        (
            !input.ground_truth.is_empty(),
            ("#222222", "ground truth", 2.0),
        ),
        (!input.raw_gps.is_empty(), ("#d62728", "raw GPS", 1.0)),
        (!input.estimate.is_empty(), ("#1f77b4", "estimate", 1.5)),
        (!input.outages.is_empty(), ("#ffd699", "GPS outage", 10.0)),
    ]
    .into_iter()
    .filter_map(|(shown, entry)| shown.then_some(entry))
    .collect();
    for (k, (color, label, w)) in legend.iter().enumerate() {
        let x = 10.0 + 130.0 * k as f64;
        let _ = writeln!(
            s,
            "<line x1=\"{x}\" y1=\"16\" x2=\"{}\" y2=\"16\" stroke=\"{color}\" stroke-width=\"{w}\"/><text x=\"{}\" y=\"20\">{label}</text>",
            x + 24.0,
            x + 30.0
        );
    }
    let bar_m = nice_length(0.2 * inner_w / px_per_m);
    let bar_px = bar_m * px_per_m;
    let (x0, y0) = (MARGIN_PX, height_px - 14.0);
    let label = if bar_m >= 1000.0 {
        format!("{} km", bar_m / 1000.0)
    } else {
        format!("{bar_m} m")
    };
    let _ = writeln!(
        s,
        "<g class=\"scale-bar\"><line x1=\"{x0}\" y1=\"{y0}\" x2=\"{:.1}\" y2=\"{y0}\" stroke=\"black\" stroke-width=\"3\"/><text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{label}</text></g>",
        x0 + bar_px,
        x0 + bar_px / 2.0,
        y0 - 5.0
    );
    let _ = writeln!(
        s,
        "<text x=\"{:.1}\" y=\"20\" text-anchor=\"end\">N ↑</text>",
        WIDTH_PX - 10.0
    );
    s.push_str("</svg>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_lengths_are_1_2_5_decades() {
        assert_eq!(nice_length(180.0), 100.0);
        assert_eq!(nice_length(230.0), 200.0);
        assert_eq!(nice_length(7.0), 5.0);
        assert_eq!(nice_length(0.03), 0.02);
    }

    #[test]
    fn north_is_up_and_text_is_escaped() {
        let gt = [[0.0, 0.0], [0.0, 100.0]];
        let svg = trajectory_svg(&PlotInput {
            title: "a<b & c",
            ground_truth: &gt,
            raw_gps: &[],
            estimate: &[],
            outages: &[],
        });
        assert!(svg.contains("<title>a&lt;b &amp; c</title>"), "{svg}");
        let pts = svg
            .lines()
            .find(|l| l.contains("class=\"ground-truth\""))
            .and_then(|l| l.split("points=\"").nth(1))
            .expect("ground truth polyline");
        let ys: Vec<f64> = pts
            .trim_end_matches("\"/>")
            .split(' ')
            .filter_map(|p| p.split(',').nth(1)?.parse().ok())
            .collect();
        assert!(ys[1] < ys[0], "north is drawn above the start: {ys:?}");
    }
}
