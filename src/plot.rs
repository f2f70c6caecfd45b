//! Plots as self-contained SVG text (no fonts or system libraries needed, and the same
//! bytes on every machine).

use std::fmt::Write as _;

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

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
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
        esc(title)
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
            esc(c.label)
        );
    }
    s.push_str("</svg>\n");
    s
}
