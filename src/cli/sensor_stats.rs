//! `urbanscan sensor-stats`: the noise statistics of a recording or a simulated
//! `scans.parquet`, printed and written as JSON.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use urbanscan::fidelity::{self, SensorStats};

#[derive(Args)]
pub struct SensorStatsArgs {
    /// Recordings (CARMEN, JSON lines, MCAP; plain or .gz) or `scans.parquet` files of
    /// `urbanscan simulate`: each is measured on its own.
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Write the statistics here as JSON: one file's object, or for several files an
    /// array of objects, each with its `file`.
    #[arg(long, value_name = "FILE.json")]
    out: Option<PathBuf>,
    /// Write residuals.svg (residual histograms) and autocorrelation.svg, every file's
    /// curve in one chart, into this directory.
    #[arg(long, value_name = "DIR")]
    svg: Option<PathBuf>,
    /// The LaserScan topic of MCAP recordings (default /scan).
    #[arg(long)]
    topic: Option<String>,
}

pub fn run(args: SensorStatsArgs) -> Result<()> {
    let mut all = Vec::new();
    for file in &args.files {
        let stats = fidelity::stats_of_file(file, args.topic.as_deref())?;
        print!("{}", summary(&file.display().to_string(), &stats));
        all.push((file.display().to_string(), stats));
    }
    // Every output checked writable before any is written.
    for dir in args.svg.iter() {
        if !dir.is_dir() {
            anyhow::bail!("--svg {}: not a directory", dir.display());
        }
    }
    if let Some(out) = &args.out {
        let json = match all.as_slice() {
            [(_, stats)] => serde_json::to_value(stats)?,
            _ => serde_json::Value::Array(
                all.iter()
                    .map(|(file, stats)| {
                        let mut value = serde_json::to_value(stats)?;
                        if let Some(object) = value.as_object_mut() {
                            object.insert("file".into(), file.clone().into());
                        }
                        Ok(value)
                    })
                    .collect::<Result<_, serde_json::Error>>()?,
            ),
        };
        let text = serde_json::to_string_pretty(&json).context("serialising the statistics")?;
        urbanscan::output::write_atomically(out, &(text + "\n"))?;
        println!("wrote {}", out.display());
    }
    if let Some(dir) = &args.svg {
        let labelled: Vec<(&str, &SensorStats)> = all
            .iter()
            .map(|(file, stats)| (file.as_str(), stats))
            .collect();
        for (name, svg) in [
            ("residuals.svg", fidelity::figures::residuals_svg(&labelled)),
            (
                "autocorrelation.svg",
                fidelity::figures::autocorrelation_svg(&labelled),
            ),
        ] {
            let path = dir.join(name);
            urbanscan::output::write_atomically(&path, &svg)?;
            println!("wrote {}", path.display());
        }
    }
    Ok(())
}

/// The statistics as a few lines of text.
fn summary(name: &str, s: &SensorStats) -> String {
    let num = |v: Option<f64>, digits: usize| v.map_or("-".to_owned(), |v| format!("{v:.digits$}"));
    let pct = |v: Option<f64>, digits: usize| {
        v.map_or("-".to_owned(), |v| format!("{:.digits$} %", 100.0 * v))
    };
    let mm = |v: Option<f64>| v.map_or("-".to_owned(), |v| format!("{:.1} mm", 1000.0 * v));
    let r = &s.residuals;
    let d = &s.dropouts;
    let mut out = format!(
        "{name}: {} scans, {} beams, {} returns{}; quantum {}\n",
        s.scans,
        s.beams,
        s.returns,
        s.no_return_code
            .map_or(String::new(), |c| format!(" (no-return code {c} m)")),
        mm(s.quantum),
    );
    out += &format!(
        "planar residuals: {} blocks, {} points: std {}, beyond 3 cm {}, kurtosis {}, lag-1 autocorrelation {} ({} pairs)\n",
        r.blocks,
        r.points,
        mm(r.std),
        pct(r.tail_fraction, 2),
        num(r.kurtosis, 1),
        num(r.autocorrelation.first().copied().flatten(), 2),
        r.lag1_pairs,
    );
    let bands = |bands: &[fidelity::estimate::Band], unit: &str| {
        bands
            .iter()
            .map(|b| {
                format!(
                    "{}–{}{unit} {} (n={})",
                    b.lo,
                    b.hi.map_or("∞".to_owned(), |h| h.to_string()),
                    mm(b.std),
                    b.points
                )
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    out += &format!("  by incidence: {}\n", bands(&r.by_incidence, "°"));
    out += &format!("  by range: {}\n", bands(&r.by_range, " m"));
    out += &format!(
        "  std at 60–80° over 0–30° incidence: {}\n",
        num(r.oblique_ratio, 2)
    );
    out += &format!(
        "depth edges: {} clean, {} with a mixed point ({} per edge)\n",
        s.edges.clean,
        s.edges.with_mixed_point,
        num(s.edges.mixed_per_edge, 3)
    );
    out += &format!(
        "in-surface dropouts: runs of 1..5 beams {:?}, 2-beam runs per 1-beam run {}, rate {}, at 8–16 m over 1–2 m {}\n",
        d.runs_by_length,
        num(d.pair_ratio, 2),
        pct(d.rate, 3),
        num(d.far_over_near, 1),
    );
    out += &format!(
        "  by range: {}\n",
        d.by_range
            .iter()
            .map(|b| format!(
                "{}–{} m {} ({}/{})",
                b.lo,
                b.hi.map_or("∞".to_owned(), |h| h.to_string()),
                pct(b.rate, 2),
                b.dropped,
                b.returns + b.dropped
            ))
            .collect::<Vec<_>>()
            .join(", ")
    );
    out += &format!(
        "isolated returns: {} ({} per 1,000 beams)\n",
        s.isolated.count,
        num(s.isolated.per_1000_beams, 2)
    );
    out
}
