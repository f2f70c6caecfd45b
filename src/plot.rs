//! Every plot, as self-contained SVG text (no fonts or system libraries needed, and the
//! same bytes on every machine): the ROC of `run` and `eval` ([`roc_svg`]) and the
//! heatmaps of `urbanscan sweep` ([`heatmap`]).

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
