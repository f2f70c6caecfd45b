//! Every plot, as self-contained SVG text (no fonts or system libraries needed, and the
//! same bytes on every machine): the ROC of `run` and `eval` ([`roc_svg`]), the
//! heatmaps of `urbanscan sweep` ([`heatmap`]) and the line charts of
//! `urbanscan sensor-stats` ([`lines_svg`]).

use std::fmt::Write as _;

use crate::sweep::{SweepCell, SweepRow};

/// One curve of a ROC plot.
pub struct Curve<'a> {
    /// Legend text.
    pub label: &'a str,
    /// Stroke colour (any SVG colour).
    pub colour: &'a str,
    /// Points `[fpr, tpr, threshold]`.
    pub points: &'a [[f64; 3]],
    /// The working point `(fpr, tpr)`, marked with a dot.
    pub working_point: Option<(f64, f64)>,
    /// Its area under the curve, shown in the legend.
    pub auc: Option<f64>,
}

/// Escapes text for an XML element or attribute (SVG here, JUnit in
/// [`crate::testing`]): the five predefined entities, and control characters other than
/// tab and line breaks, which XML 1.0 does not allow, left out.
pub(crate) fn xml(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c if (c as u32) < 0x20 && !matches!(c, '\n' | '\t' | '\r') => {}
            c => out.push(c),
        }
    }
    out
}

/// A ROC plot: true positive rate against false positive rate, both from 0 to 1.
pub fn roc_svg(title: &str, curves: &[Curve<'_>]) -> String {
    let (w, h) = (640.0, 560.0);
    let (left, right, top, bottom) = (80.0, 30.0, 50.0, 70.0);
    let pw = w - left - right;
    let ph = h - top - bottom;
    let x = |fpr: f64| left + fpr.clamp(0.0, 1.0) * pw;
    let y = |tpr: f64| top + (1.0 - tpr.clamp(0.0, 1.0)) * ph;
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif">"#
    );
    let _ = writeln!(s, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="{}" y="28" font-size="18" text-anchor="middle">{}</text>"#,
        left + pw / 2.0,
        xml(title)
    );
    for i in 0..=10 {
        let v = f64::from(i) / 10.0;
        let _ = writeln!(
            s,
            r##"<line x1="{:.1}" y1="{top}" x2="{:.1}" y2="{:.1}" stroke="#e0e0e0"/><line x1="{left}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="#e0e0e0"/>"##,
            x(v),
            x(v),
            top + ph,
            y(v),
            left + pw,
            y(v)
        );
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}" font-size="12" text-anchor="middle">{v:.1}</text><text x="{:.1}" y="{:.1}" font-size="12" text-anchor="end">{v:.1}</text>"#,
            x(v),
            top + ph + 18.0,
            left - 8.0,
            y(v) + 4.0
        );
    }
    let _ = writeln!(
        s,
        r#"<rect x="{left}" y="{top}" width="{pw}" height="{ph}" fill="none" stroke="black"/>"#
    );
    let _ = writeln!(
        s,
        r##"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="#999" stroke-dasharray="4 4"/>"##,
        x(0.0),
        y(0.0),
        x(1.0),
        y(1.0)
    );
    let _ = writeln!(
        s,
        r#"<text x="{:.1}" y="{:.1}" font-size="14" text-anchor="middle">False positive rate (FP / (FP + TN), static clusters)</text>"#,
        left + pw / 2.0,
        h - 22.0
    );
    let _ = writeln!(
        s,
        r#"<text x="20" y="{:.1}" font-size="14" text-anchor="middle" transform="rotate(-90 20 {:.1})">True positive rate (moving objects detected)</text>"#,
        top + ph / 2.0,
        top + ph / 2.0
    );
    for (k, c) in curves.iter().enumerate() {
        let mut pts: Vec<(f64, f64)> = c.points.iter().map(|p| (p[0], p[1])).collect();
        pts.push((0.0, 0.0));
        pts.push((1.0, 1.0));
        pts.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
        let path: Vec<String> = pts
            .iter()
            .map(|(f, t)| format!("{:.2},{:.2}", x(*f), y(*t)))
            .collect();
        let _ = writeln!(
            s,
            r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="2"/>"#,
            path.join(" "),
            c.colour
        );
        if let Some((f, t)) = c.working_point {
            let _ = writeln!(
                s,
                r#"<circle cx="{:.2}" cy="{:.2}" r="5" fill="{}" stroke="black"/>"#,
                x(f),
                y(t),
                c.colour
            );
        }
        let ly = top + ph - 20.0 - 22.0 * k as f64;
        let auc = c
            .auc
            .map_or_else(|| "n/a".to_string(), |a| format!("{a:.3}"));
        let _ = writeln!(
            s,
            r#"<line x1="{:.1}" y1="{ly:.1}" x2="{:.1}" y2="{ly:.1}" stroke="{}" stroke-width="3"/><text x="{:.1}" y="{:.1}" font-size="13" text-anchor="end">{} (AUC {auc}; ● working point)</text>"#,
            // The swatch at the plot's right edge, the text ending just left of it, so
            // that a long label stays inside the plot.
            left + pw - 40.0,
            left + pw - 10.0,
            c.colour,
            left + pw - 48.0,
            ly + 4.0,
            xml(c.label)
        );
    }
    s.push_str("</svg>\n");
    s
}

/// One series of a line chart.
pub struct Series<'a> {
    /// Legend text.
    pub label: &'a str,
    /// Stroke colour (any SVG colour).
    pub colour: &'a str,
    /// Points `(x, y)`; a point whose `y` is not finite (or not positive on a log axis)
    /// breaks the line.
    pub points: &'a [(f64, f64)],
}

/// A line chart of `series` over the x range of their points: linear y, or `log_y`
/// (decades), with the legend at the top right.
pub fn lines_svg(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series<'_>],
    log_y: bool,
) -> String {
    let (w, h) = (640.0, 440.0);
    let (left, right, top, bottom) = (80.0, 30.0, 50.0, 60.0);
    let (pw, ph) = (w - left - right, h - top - bottom);
    let shown = |y: f64| y.is_finite() && (!log_y || y > 0.0);
    let ty = |y: f64| if log_y { y.log10() } else { y };
    let points = || {
        series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(|p| p.0.is_finite() && shown(p.1))
    };
    let (mut x0, mut x1) = points().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
        (a.min(p.0), b.max(p.0))
    });
    let (mut y0, mut y1) = points().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
        (a.min(ty(p.1)), b.max(ty(p.1)))
    });
    if x0.is_nan() || x1.is_nan() || x0 >= x1 {
        (x0, x1) = (x0.min(0.0).min(x1), x0.max(1.0).max(x1 + 1.0));
    }
    // The x axis from tick to tick, about five of a round step apart.
    let x_step = nice_step((x1 - x0) / 5.0);
    (x0, x1) = (
        (x0 / x_step).floor() * x_step,
        (x1 / x_step).ceil() * x_step,
    );
    if !(y0.is_finite() && y1.is_finite()) {
        (y0, y1) = (0.0, 1.0);
    }
    if log_y {
        (y0, y1) = (y0.floor(), y1.ceil().max(y0.floor() + 1.0));
    } else {
        let pad = 0.05 * (y1 - y0).max(1e-9);
        (y0, y1) = (y0.min(0.0) - pad, y1 + pad);
    }
    let x = |v: f64| left + (v - x0) / (x1 - x0) * pw;
    let y = |v: f64| top + (1.0 - (ty(v) - y0) / (y1 - y0)) * ph;
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif">"#
    );
    let _ = writeln!(s, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="{:.1}" y="28" font-size="17" text-anchor="middle">{}</text>"#,
        left + pw / 2.0,
        xml(title)
    );
    let x_ticks = ((x1 - x0) / x_step).round() as i32;
    for i in 0..=x_ticks {
        let v = x0 + x_step * f64::from(i);
        let _ = writeln!(
            s,
            r##"<line x1="{:.1}" y1="{top}" x2="{:.1}" y2="{:.1}" stroke="#e8e8e8"/><text x="{:.1}" y="{:.1}" font-size="12" text-anchor="middle">{}</text>"##,
            x(v),
            x(v),
            top + ph,
            x(v),
            top + ph + 18.0,
            tick(v, 10.0 * x_step)
        );
    }
    let rows: Vec<f64> = if log_y {
        (y0 as i32..=y1 as i32).map(f64::from).collect()
    } else {
        (0..=6)
            .map(|i| y0 + (y1 - y0) * f64::from(i) / 6.0)
            .collect()
    };
    for v in rows {
        let (py, label) = if log_y {
            (top + (1.0 - (v - y0) / (y1 - y0)) * ph, format!("1e{v}"))
        } else {
            (y(v), tick(v, y1 - y0))
        };
        let _ = writeln!(
            s,
            r##"<line x1="{left}" y1="{py:.1}" x2="{:.1}" y2="{py:.1}" stroke="#e8e8e8"/><text x="{:.1}" y="{:.1}" font-size="12" text-anchor="end">{label}</text>"##,
            left + pw,
            left - 8.0,
            py + 4.0
        );
    }
    let _ = writeln!(
        s,
        r#"<rect x="{left}" y="{top}" width="{pw}" height="{ph}" fill="none" stroke="black"/>"#
    );
    let _ = writeln!(
        s,
        r#"<text x="{:.1}" y="{:.1}" font-size="14" text-anchor="middle">{}</text>"#,
        left + pw / 2.0,
        h - 18.0,
        xml(x_label)
    );
    let _ = writeln!(
        s,
        r#"<text x="20" y="{:.1}" font-size="14" text-anchor="middle" transform="rotate(-90 20 {:.1})">{}</text>"#,
        top + ph / 2.0,
        top + ph / 2.0,
        xml(y_label)
    );
    // The legend's backing, so that the lines behind it do not cross its text.
    let widest = series
        .iter()
        .map(|s| s.label.chars().count())
        .max()
        .unwrap_or(0);
    let legend_width = 7.0 * widest as f64 + 60.0;
    let legend_height = 20.0 * series.len() as f64 + 8.0;
    let mut legend = format!(
        r#"<rect x="{:.1}" y="{:.1}" width="{legend_width:.1}" height="{legend_height:.1}" fill="white" fill-opacity="0.85"/>"#,
        left + pw - legend_width - 2.0,
        top + 6.0
    );
    legend.push('\n');
    for (k, series) in series.iter().enumerate() {
        let mut run: Vec<String> = Vec::new();
        let flush = |run: &mut Vec<String>, s: &mut String| {
            if run.len() > 1 {
                let _ = writeln!(
                    s,
                    r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="2"/>"#,
                    run.join(" "),
                    series.colour
                );
            }
            run.clear();
        };
        for &(px, py) in series.points {
            if px.is_finite() && shown(py) {
                run.push(format!("{:.2},{:.2}", x(px), y(py)));
            } else {
                flush(&mut run, &mut s);
            }
        }
        flush(&mut run, &mut s);
        let ly = top + 18.0 + 20.0 * k as f64;
        let _ = writeln!(
            legend,
            r#"<line x1="{:.1}" y1="{ly:.1}" x2="{:.1}" y2="{ly:.1}" stroke="{}" stroke-width="3"/><text x="{:.1}" y="{:.1}" font-size="13" text-anchor="end">{}</text>"#,
            left + pw - 40.0,
            left + pw - 10.0,
            series.colour,
            left + pw - 48.0,
            ly + 4.0,
            xml(series.label)
        );
    }
    s.push_str(&legend);
    s.push_str("</svg>\n");
    s
}

/// The round step (1, 2 or 5 times a power of ten) at or above `raw` (> 0; else 1).
fn nice_step(raw: f64) -> f64 {
    if !(raw.is_finite() && raw > 0.0) {
        return 1.0;
    }
    let power = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * power)
        .find(|step| *step >= raw * (1.0 - 1e-9))
        .unwrap_or(10.0 * power)
}

/// A tick label of `v` on an axis spanning `span`: as many decimals as the span needs.
fn tick(v: f64, span: f64) -> String {
    let decimals = if span >= 10.0 {
        0
    } else if span >= 1.0 {
        1
    } else if span >= 0.1 {
        2
    } else {
        3
    };
    let text = format!("{v:.decimals$}");
    // No "-0.0".
    if text
        .trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        text.trim_start_matches('-').to_owned()
    } else {
        text
    }
}

/// Colour of a value in [0, 1] (dark blue to yellow, viridis-like), or grey for none.
fn colour(value: Option<f64>) -> String {
    let Some(v) = value else {
        return "#d0d0d0".to_string();
    };
    let v = v.clamp(0.0, 1.0);
    let stops = [
        (0.0, (68.0, 1.0, 84.0)),
        (0.25, (59.0, 82.0, 139.0)),
        (0.5, (33.0, 145.0, 140.0)),
        (0.75, (94.0, 201.0, 98.0)),
        (1.0, (253.0, 231.0, 37.0)),
    ];
    let mut c = stops[4].1;
    for pair in stops.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        if v <= b.0 {
            let t = (v - a.0) / (b.0 - a.0);
            c = (
                a.1.0 + t * (b.1.0 - a.1.0),
                a.1.1 + t * (b.1.1 - a.1.1),
                a.1.2 + t * (b.1.2 - a.1.2),
            );
            break;
        }
    }
    format!(
        "#{:02x}{:02x}{:02x}",
        c.0.round() as u8,
        c.1.round() as u8,
        c.2.round() as u8
    )
}

/// A heatmap SVG of the cells of `grid`: one panel per scan rate, ego speed across,
/// target speed up, each cell with a row in `rows` coloured by `value` (scaled by `scale`
/// into [0, 1]) and labelled, with the boundary between cells that hold (`holds`) and
/// cells that do not drawn in red; a cell of the grid without a row is hatched and
/// labelled `missing`.
pub fn heatmap(
    title: &str,
    grid: &[SweepCell],
    rows: &[SweepRow],
    value: &dyn Fn(&SweepRow) -> Option<f64>,
    scale: f64,
    holds: &dyn Fn(&SweepRow) -> bool,
) -> String {
    let rates = crate::sweep::rates(grid.iter().copied());
    let mut egos: Vec<f64> = grid.iter().map(|c| c.ego_speed_kmh).collect();
    egos.sort_by(f64::total_cmp);
    egos.dedup();
    let mut targets: Vec<f64> = grid.iter().map(|c| c.target_speed_kmh).collect();
    targets.sort_by(f64::total_cmp);
    targets.dedup();
    let cell = 44.0;
    let (left, top, gap) = (70.0, 60.0, 40.0);
    let panel_w = cell * egos.len() as f64;
    let panel_h = cell * targets.len() as f64;
    let width = left + rates.len() as f64 * (panel_w + gap) + 20.0;
    let any_missing = grid
        .iter()
        .any(|c| !rows.iter().any(|r| SweepCell::of(r) == *c));
    // A second legend line for the missing cells.
    let legend = if any_missing { 16.0 } else { 0.0 };
    let height = top + panel_h + 70.0 + legend;
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="sans-serif">"#
    );
    let _ = writeln!(
        s,
        r#"<rect width="{width}" height="{height}" fill="white"/>"#
    );
    if any_missing {
        let _ = writeln!(
            s,
            r##"<defs><pattern id="missing" width="8" height="8" patternUnits="userSpaceOnUse" patternTransform="rotate(45)"><rect width="8" height="8" fill="#f2f2f2"/><line x1="0" y1="0" x2="0" y2="8" stroke="#a0a0a0" stroke-width="3"/></pattern></defs>"##
        );
    }
    let _ = writeln!(
        s,
        r#"<text x="{}" y="24" font-size="16" text-anchor="middle">{}</text>"#,
        width / 2.0,
        xml(title)
    );
    for (p, &rate) in rates.iter().enumerate() {
        let x0 = left + p as f64 * (panel_w + gap);
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{}" font-size="13" text-anchor="middle">{rate} Hz</text>"#,
            x0 + panel_w / 2.0,
            top - 10.0
        );
        let find = |e: f64, t: f64| {
            rows.iter()
                .find(|r| r.scan_rate_hz == rate && r.ego_speed_kmh == e && r.target_speed_kmh == t)
        };
        let in_grid = |e: f64, t: f64| {
            grid.iter()
                .any(|c| c.scan_rate_hz == rate && c.ego_speed_kmh == e && c.target_speed_kmh == t)
        };
        for (i, &e) in egos.iter().enumerate() {
            for (j, &t) in targets.iter().enumerate() {
                let x = x0 + i as f64 * cell;
                let y = top + (targets.len() - 1 - j) as f64 * cell;
                let row = find(e, t);
                if row.is_none() && in_grid(e, t) {
                    let _ = writeln!(
                        s,
                        r#"<rect x="{x}" y="{y}" width="{cell}" height="{cell}" fill="url(#missing)" stroke="white"/>"#
                    );
                    let _ = writeln!(
                        s,
                        r#"<text x="{}" y="{}" font-size="9" text-anchor="middle" fill="black">missing</text>"#,
                        x + cell / 2.0,
                        y + cell / 2.0 + 3.0
                    );
                    continue;
                }
                let v = row.and_then(value);
                let _ = writeln!(
                    s,
                    r#"<rect x="{x}" y="{y}" width="{cell}" height="{cell}" fill="{}" stroke="white"/>"#,
                    colour(v.map(|v| v / scale))
                );
                let label = v.map_or_else(|| "n/a".to_string(), |v| format!("{v:.2}"));
                let ink = if v.is_some_and(|v| v / scale > 0.6) {
                    "black"
                } else {
                    "white"
                };
                let _ = writeln!(
                    s,
                    r#"<text x="{}" y="{}" font-size="10" text-anchor="middle" fill="{ink}">{label}</text>"#,
                    x + cell / 2.0,
                    y + cell / 2.0 + 3.0
                );
                // Boundary: right and upper neighbours that differ (missing cells have none).
                let here = row.is_some_and(holds);
                if let Some(&next) = egos.get(i + 1)
                    && let Some(neighbour) = find(next, t)
                    && holds(neighbour) != here
                {
                    let _ = writeln!(
                        s,
                        r##"<line x1="{0}" y1="{y}" x2="{0}" y2="{1}" stroke="#d62728" stroke-width="3"/>"##,
                        x + cell,
                        y + cell
                    );
                }
                if let Some(&up) = targets.get(j + 1)
                    && let Some(neighbour) = find(e, up)
                    && holds(neighbour) != here
                {
                    let _ = writeln!(
                        s,
                        r##"<line x1="{x}" y1="{y}" x2="{}" y2="{y}" stroke="#d62728" stroke-width="3"/>"##,
                        x + cell
                    );
                }
            }
        }
        for (i, &e) in egos.iter().enumerate() {
            let _ = writeln!(
                s,
                r#"<text x="{}" y="{}" font-size="10" text-anchor="middle">{e}</text>"#,
                x0 + i as f64 * cell + cell / 2.0,
                top + panel_h + 14.0
            );
        }
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{}" font-size="12" text-anchor="middle">ego speed (km/h)</text>"#,
            x0 + panel_w / 2.0,
            top + panel_h + 34.0
        );
        if p == 0 {
            for (j, &t) in targets.iter().enumerate() {
                let _ = writeln!(
                    s,
                    r#"<text x="{}" y="{}" font-size="10" text-anchor="end">{t}</text>"#,
                    x0 - 6.0,
                    top + (targets.len() - 1 - j) as f64 * cell + cell / 2.0 + 3.0
                );
            }
            let _ = writeln!(
                s,
                r#"<text x="18" y="{0}" font-size="12" text-anchor="middle" transform="rotate(-90 18 {0})">target speed (km/h)</text>"#,
                top + panel_h / 2.0
            );
        }
    }
    let _ = writeln!(
        s,
        r#"<text x="{}" y="{}" font-size="11" text-anchor="middle">red line: boundary between cells that hold and cells that break down</text>"#,
        width / 2.0,
        height - 10.0 - legend
    );
    if any_missing {
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{}" font-size="11" text-anchor="middle">hatched: cells missing (not run yet)</text>"#,
            width / 2.0,
            height - 10.0
        );
    }
    s.push_str("</svg>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_are_round() {
        assert_eq!(nice_step(0.8), 1.0);
        assert_eq!(nice_step(39.0), 50.0);
        assert_eq!(nice_step(0.11), 0.2);
        assert_eq!(nice_step(2.0), 2.0);
        assert_eq!(nice_step(f64::NAN), 1.0);
    }

    #[test]
    fn a_missing_point_breaks_the_line_and_a_log_axis_skips_zeros() {
        let points = [
            (1.0, 1.0),
            (2.0, 2.0),
            (3.0, f64::NAN),
            (4.0, 3.0),
            (5.0, 4.0),
        ];
        let series = [Series {
            label: "a <b>",
            colour: "red",
            points: &points,
        }];
        let svg = lines_svg("t", "x", "y", &series, false);
        assert_eq!(svg.matches("<polyline").count(), 2);
        assert!(svg.contains("a &lt;b&gt;"));
        let zeros = [(1.0, 1.0), (2.0, 0.0), (3.0, 10.0), (4.0, 100.0)];
        let series = [Series {
            label: "log",
            colour: "blue",
            points: &zeros,
        }];
        let svg = lines_svg("t", "x", "y", &series, true);
        // The zero breaks the line; the one point before it draws none.
        assert_eq!(svg.matches("<polyline").count(), 1);
        assert!(svg.contains(">1e0<") && svg.contains(">1e2<"));
    }
}
