//! Minimal SVG line plots for reports: axes, ticks, labels and a legend, with linear or
//! logarithmic axes. Text is left to the viewer's fonts, so no font files are needed.

use std::fmt::Write as _;

/// One line of a plot.
#[derive(Debug, Clone)]
pub struct Series<'a> {
    /// Legend label.
    pub label: String,
    /// Abscissae.
    pub x: &'a [f64],
    /// Ordinates.
    pub y: &'a [f64],
}

/// A plot's frame.
#[derive(Debug, Clone)]
pub struct Frame {
    /// Title.
    pub title: String,
    /// X label with unit.
    pub xlabel: String,
    /// Y label with unit.
    pub ylabel: String,
    /// Logarithmic x axis.
    pub logx: bool,
    /// Logarithmic y axis.
    pub logy: bool,
}

const COLORS: [&str; 6] = [
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b",
];
const W: f64 = 720.0;
const H: f64 = 360.0;
const L: f64 = 80.0;
const R: f64 = 20.0;
const T: f64 = 36.0;
const B: f64 = 50.0;

fn ticks(lo: f64, hi: f64, log: bool) -> Vec<f64> {
    if log {
        let (a, b) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
        let step = ((b - a) / 6).max(1);
        (a..=b)
            .step_by(step as usize)
            .map(|k| 10f64.powi(k))
            .filter(|v| *v >= lo * 0.999 && *v <= hi * 1.001)
            .collect()
    } else {
        let span = (hi - lo).max(1e-300);
        let raw = span / 6.0;
        let mag = 10f64.powf(raw.log10().floor());
        let step = [1.0, 2.0, 5.0, 10.0]
            .iter()
            .map(|m| m * mag)
            .find(|s| span / s <= 7.0)
            .unwrap_or(10.0 * mag);
        let mut v = (lo / step).ceil() * step;
        let mut out = vec![];
        while v <= hi + 1e-9 * step {
            out.push(if v.abs() < 1e-12 * step { 0.0 } else { v });
            v += step;
        }
        out
    }
}

fn fmt_tick(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.abs() >= 1e4 || v.abs() < 1e-2 {
        format!("{v:.0e}")
    } else {
        format!("{}", (v * 1e6).round() / 1e6)
    }
}

/// Renders `series` in `frame` as an SVG document of lines.
pub fn svg(frame: &Frame, series: &[Series]) -> String {
    render(frame, series, false)
}

/// Renders `series` in `frame` as an SVG document of points: each series' points as dots
/// of its colour, growing with the series' index (a cloud, then a front, then marks).
pub fn scatter(frame: &Frame, series: &[Series]) -> String {
    render(frame, series, true)
}

fn render(frame: &Frame, series: &[Series], points: bool) -> String {
    let ok = |v: f64, log: bool| v.is_finite() && (!log || v > 0.0);
    let pts: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| s.x.iter().zip(s.y.iter()))
        .map(|(&x, &y)| (x, y))
        .filter(|&(x, y)| ok(x, frame.logx) && ok(y, frame.logy))
        .collect();
    let range = |vals: &mut dyn Iterator<Item = f64>| {
        vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        })
    };
    let (mut x0, mut x1) = range(&mut pts.iter().map(|p| p.0));
    let (mut y0, mut y1) = range(&mut pts.iter().map(|p| p.1));
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    if frame.logy && y1 / y0 > 1e8 {
        y0 = y1 * 1e-8;
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    if y1 <= y0 {
        y1 = y0 + if frame.logy { y0.max(1e-300) } else { 1.0 };
    }
    let map = |v: f64, lo: f64, hi: f64, log: bool| {
        if log {
            (v.log10() - lo.log10()) / (hi.log10() - lo.log10())
        } else {
            (v - lo) / (hi - lo)
        }
    };
    let px = |x: f64| L + map(x, x0, x1, frame.logx) * (W - L - R);
    let py = |y: f64| H - B - map(y.max(y0), y0, y1, frame.logy) * (H - T - B);
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" font-family="sans-serif" font-size="12"><rect width="100%" height="100%" fill="white"/><text x="{}" y="22" text-anchor="middle" font-size="15">{}</text>"#,
        W / 2.0,
        esc(&frame.title)
    );
    for t in ticks(x0, x1, frame.logx) {
        let x = px(t);
        let _ = write!(
            s,
            r##"<line x1="{x:.1}" y1="{T}" x2="{x:.1}" y2="{}" stroke="#ddd"/><text x="{x:.1}" y="{}" text-anchor="middle">{}</text>"##,
            H - B,
            H - B + 16.0,
            fmt_tick(t)
        );
    }
    for t in ticks(y0, y1, frame.logy) {
        let y = py(t);
        let _ = write!(
            s,
            r##"<line x1="{L}" y1="{y:.1}" x2="{}" y2="{y:.1}" stroke="#ddd"/><text x="{}" y="{:.1}" text-anchor="end">{}</text>"##,
            W - R,
            L - 6.0,
            y + 4.0,
            fmt_tick(t)
        );
    }
    let _ = write!(
        s,
        r#"<rect x="{L}" y="{T}" width="{}" height="{}" fill="none" stroke="black"/><text x="{}" y="{}" text-anchor="middle">{}</text><text transform="translate(18,{}) rotate(-90)" text-anchor="middle">{}</text>"#,
        W - L - R,
        H - T - B,
        (L + W - R) / 2.0,
        H - 10.0,
        esc(&frame.xlabel),
        (T + H - B) / 2.0,
        esc(&frame.ylabel)
    );
    for (k, ser) in series.iter().enumerate() {
        let color = COLORS[k % COLORS.len()];
        let stride = (ser.x.len() / 4000).max(1);
        let mut d = String::new();
        for (x, y) in ser.x.iter().zip(ser.y.iter()).step_by(stride) {
            if ok(*x, frame.logx) && ok(*y, frame.logy) && *x >= x0 && *x <= x1 {
                let _ = write!(
                    d,
                    "{}{:.1},{:.1} ",
                    if d.is_empty() { "M" } else { "L" },
                    px(*x),
                    py(*y)
                );
            }
        }
        if points {
            let r = 1.5 + 1.5 * k as f64;
            for (x, y) in ser.x.iter().zip(ser.y.iter()).step_by(stride) {
                if ok(*x, frame.logx) && ok(*y, frame.logy) && *x >= x0 && *x <= x1 {
                    let _ = write!(
                        s,
                        r#"<circle cx="{:.1}" cy="{:.1}" r="{r}" fill="{color}" fill-opacity="0.8"/>"#,
                        px(*x),
                        py(*y)
                    );
                }
            }
        } else {
            let _ = write!(
                s,
                r#"<path d="{d}" fill="none" stroke="{color}" stroke-width="1.2"/>"#
            );
        }
        let ly = T + 16.0 + 16.0 * k as f64;
        let _ = write!(
            s,
            r#"<line x1="{}" y1="{ly}" x2="{}" y2="{ly}" stroke="{color}" stroke-width="2"/><text x="{}" y="{}">{}</text>"#,
            W - R - 150.0,
            W - R - 130.0,
            W - R - 125.0,
            ly + 4.0,
            esc(&ser.label)
        );
    }
    s.push_str("</svg>\n");
    s
}

/// A heat map: `values[r][c]` for row labels `rows` and column labels `cols`, white (0)
/// to dark red (the largest value), each cell printed in percent of the total.
pub fn heatmap(title: &str, rows: &[String], cols: &[String], values: &[Vec<f64>]) -> String {
    let (cw, ch, left, top) = (34.0, 20.0, 110.0, 60.0);
    let w = left + cw * cols.len() as f64 + 20.0;
    let h = top + ch * rows.len() as f64 + 40.0;
    let vmax = values
        .iter()
        .flatten()
        .fold(0.0f64, |m, v| m.max(*v))
        .max(1e-300);
    let total: f64 = values.iter().flatten().sum::<f64>().max(1e-300);
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="10"><rect width="100%" height="100%" fill="white"/><text x="{}" y="20" text-anchor="middle" font-size="14">{}</text>"#,
        w / 2.0,
        esc(title)
    );
    for (j, c) in cols.iter().enumerate() {
        let x = left + cw * (j as f64 + 0.5);
        let _ = write!(
            s,
            r#"<text transform="translate({x:.1},{}) rotate(-45)" text-anchor="start">{}</text>"#,
            top - 6.0,
            esc(c)
        );
    }
    for (i, row) in rows.iter().enumerate() {
        let y = top + ch * i as f64;
        let _ = write!(
            s,
            r#"<text x="{}" y="{:.1}" text-anchor="end">{}</text>"#,
            left - 6.0,
            y + ch * 0.7,
            esc(row)
        );
        for (j, v) in values[i].iter().enumerate() {
            let a = (v / vmax).clamp(0.0, 1.0);
            let (r, gb) = ((255.0 - 75.0 * a) as u8, (255.0 * (1.0 - a)) as u8);
            let x = left + cw * j as f64;
            let pct = 100.0 * v / total;
            let _ = write!(
                s,
                r##"<rect x="{x:.1}" y="{y:.1}" width="{cw}" height="{ch}" fill="rgb({r},{gb},{gb})" stroke="#eee"><title>{}: {} — {pct:.1} %</title></rect>"##,
                esc(row),
                esc(&cols[j])
            );
            if pct >= 1.0 {
                let _ = write!(
                    s,
                    r#"<text x="{:.1}" y="{:.1}" text-anchor="middle" fill="{}">{pct:.0}</text>"#,
                    x + cw / 2.0,
                    y + ch * 0.7,
                    if a > 0.6 { "white" } else { "black" }
                );
            }
        }
    }
    let _ = write!(
        s,
        r#"<text x="{left}" y="{}">cell: % of the total gap (residual power over measured variance, summed over channels)</text></svg>"#,
        h - 12.0
    );
    s.push('\n');
    s
}

/// A horizontal bar chart of `values` (labels beside), for candidate gains.
pub fn bars(title: &str, xlabel: &str, labels: &[String], values: &[f64]) -> String {
    let (left, top, bh, width) = (200.0, 40.0, 22.0, 420.0);
    let h = top + bh * labels.len() as f64 + 50.0;
    let w = left + width + 80.0;
    let lo = values.iter().fold(0.0f64, |m, v| m.min(*v)).max(-1.0);
    let hi = values.iter().fold(0.0f64, |m, v| m.max(*v)).max(1e-9);
    let px = |v: f64| left + (v.clamp(lo, hi) - lo) / (hi - lo) * width;
    let mut s = String::new();
    chart_head(&mut s, w, h, title);
    for (i, (l, v)) in labels.iter().zip(values).enumerate() {
        let y = top + bh * i as f64;
        let (a, b) = (px(0.0).min(px(*v)), px(0.0).max(px(*v)));
        let _ = write!(
            s,
            r##"<text x="{}" y="{:.1}" text-anchor="end">{}</text><rect x="{a:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="{}"/><text x="{:.1}" y="{:.1}">{:.1} %</text>"##,
            left - 6.0,
            y + bh * 0.7,
            esc(l),
            y + 3.0,
            (b - a).max(0.5),
            bh - 6.0,
            if *v >= 0.0 { "#2ca02c" } else { "#d62728" },
            b + 4.0,
            y + bh * 0.7,
            100.0 * v
        );
    }
    chart_foot(
        &mut s,
        px(0.0),
        (top, top + bh * labels.len() as f64),
        left + width / 2.0,
        h - 14.0,
        xlabel,
    );
    s.push('\n');
    s
}

/// Interval bars: for each label, a line from `low` to `high` with a dot at 0, in per
/// cent of the value (`(low, high)` each as value·(1 + x)); a row drawn grey and marked
/// when it is not identified.
pub fn intervals(
    title: &str,
    labels: &[String],
    spans: &[(f64, f64)],
    identified: &[bool],
) -> String {
    let (left, top, bh, width) = (260.0, 40.0, 22.0, 400.0);
    let h = top + bh * labels.len() as f64 + 50.0;
    let w = left + width + 150.0;
    let reach = spans
        .iter()
        .zip(identified)
        .filter(|(_, i)| **i)
        .map(|((a, b), _)| a.abs().max(b.abs()))
        .fold(1e-6f64, f64::max)
        .min(10.0);
    let px = |v: f64| left + (v.clamp(-reach, reach) + reach) / (2.0 * reach) * width;
    let mut s = String::new();
    chart_head(&mut s, w, h, title);
    for (i, ((l, (a, b)), ok)) in labels.iter().zip(spans).zip(identified).enumerate() {
        let y = top + bh * i as f64 + bh / 2.0;
        let colour = if *ok { "#1f77b4" } else { "#aaaaaa" };
        let _ = write!(
            s,
            r##"<text x="{}" y="{:.1}" text-anchor="end">{}</text><line x1="{:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="{colour}" stroke-width="4"/><circle cx="{:.1}" cy="{y:.1}" r="3" fill="black"/><text x="{:.1}" y="{:.1}">{:+.2} / {:+.2} %{}</text>"##,
            left - 6.0,
            y + 4.0,
            esc(l),
            px(*a),
            px(*b),
            px(0.0),
            left + width + 6.0,
            y + 4.0,
            100.0 * a,
            100.0 * b,
            if *ok { "" } else { " (not identified)" }
        );
    }
    chart_foot(
        &mut s,
        px(0.0),
        (top, top + bh * labels.len() as f64),
        left + width / 2.0,
        h - 14.0,
        &format!(
            "interval about the fitted value (± {:.1} % shown)",
            100.0 * reach
        ),
    );
    s.push('\n');
    s
}

/// A row chart's opening: the document `w` × `h` px on white, and its title.
fn chart_head(s: &mut String, w: f64, h: f64, title: &str) {
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="12"><rect width="100%" height="100%" fill="white"/><text x="{}" y="22" text-anchor="middle" font-size="14">{}</text>"#,
        w / 2.0,
        esc(title)
    );
}

/// A row chart's close: the zero line at `x0` from `y.0` to `y.1`, the axis label at
/// (`lx`, `ly`), and the document's end.
fn chart_foot(s: &mut String, x0: f64, y: (f64, f64), lx: f64, ly: f64, label: &str) {
    let _ = write!(
        s,
        r#"<line x1="{x0:.1}" y1="{:.1}" x2="{x0:.1}" y2="{:.1}" stroke="black"/><text x="{lx:.1}" y="{ly:.1}" text-anchor="middle">{}</text></svg>"#,
        y.0,
        y.1,
        esc(label)
    );
}

fn esc(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_a_well_formed_document() {
        let x = [1.0, 2.0, 3.0];
        let y = [1e-3, 1e-2, 1e-1];
        let f = Frame {
            title: "a < b".into(),
            xlabel: "f (Hz)".into(),
            ylabel: "PSD".into(),
            logx: true,
            logy: true,
        };
        let s = svg(
            &f,
            &[Series {
                label: "LM".into(),
                x: &x,
                y: &y,
            }],
        );
        assert!(s.starts_with("<svg") && s.trim_end().ends_with("</svg>"));
        assert!(s.contains("a &lt; b") && s.contains("<path d=\"M"));
        assert_eq!(ticks(0.0, 10.0, false), [0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
    }
}
