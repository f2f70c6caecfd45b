//! The pictures of `urbanscan sensor-stats --svg`: residual histograms and the residual
//! autocorrelation of several files side by side (simulated against real, say).

use super::estimate::{GROSS, HISTOGRAM_BIN, SensorStats};
use crate::plot::{Series, lines_svg};

/// Colours of the files, in order (then repeated).
const COLOURS: [&str; 6] = [
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b",
];

/// The residual histograms as densities (per metre, log scale) against the residual in
/// millimetres, one line per `(label, stats)`.
pub fn residuals_svg(files: &[(&str, &SensorStats)]) -> String {
    let curves: Vec<Vec<(f64, f64)>> = files
        .iter()
        .map(|(_, stats)| {
            let h = &stats.residuals.histogram;
            let total: u64 = h.iter().sum();
            h.iter()
                .enumerate()
                .map(|(k, &count)| {
                    let centre = -GROSS + (k as f64 + 0.5) * HISTOGRAM_BIN;
                    let density = if total > 0 {
                        count as f64 / total as f64 / HISTOGRAM_BIN
                    } else {
                        f64::NAN
                    };
                    (1000.0 * centre, density)
                })
                .collect()
        })
        .collect();
    let series = series(files, &curves);
    lines_svg(
        "Residuals of planar segments",
        "residual across the segment, mm",
        "density, 1/m (log)",
        &series,
        true,
    )
}

/// The residual autocorrelation along the sweep at lags 1, 2, …, one line per file.
pub fn autocorrelation_svg(files: &[(&str, &SensorStats)]) -> String {
    let curves: Vec<Vec<(f64, f64)>> = files
        .iter()
        .map(|(_, stats)| {
            stats
                .residuals
                .autocorrelation
                .iter()
                .enumerate()
                .map(|(k, a)| ((k + 1) as f64, a.unwrap_or(f64::NAN)))
                .collect()
        })
        .collect();
    let series = series(files, &curves);
    lines_svg(
        "Autocorrelation of the residuals along the sweep",
        "lag, beams",
        "autocorrelation",
        &series,
        false,
    )
}

fn series<'a>(files: &[(&'a str, &SensorStats)], curves: &'a [Vec<(f64, f64)>]) -> Vec<Series<'a>> {
    files
        .iter()
        .zip(curves)
        .enumerate()
        .map(|(k, ((label, _), points))| Series {
            label,
            colour: COLOURS.get(k % COLOURS.len()).copied().unwrap_or("black"),
            points,
        })
        .collect()
}
