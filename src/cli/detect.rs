//! `urbanscan detect`: the detector on a recorded log.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;

use super::args::{ConfigArg, Prior};
use super::{viz_finished, viz_live, viz_notice};

#[derive(Args)]
pub struct DetectArgs {
    /// The recording.
    #[arg(long)]
    input: PathBuf,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    config: ConfigArg,
    /// Initial guess of the registration (overrides the configuration's).
    #[arg(long, value_enum)]
    prior: Option<Prior>,
    /// The LaserScan topic of an MCAP recording (default /scan).
    #[arg(long)]
    topic: Option<String>,
    #[command(flatten)]
    viz: DetectViz,
}

/// Rerun flags of `detect`.
#[derive(Args)]
struct DetectViz {
    /// Show the detection live in a spawned rerun viewer (also saved, to DIR/detect.rrd
    /// unless --save names a file).
    #[arg(long)]
    rerun: bool,
    /// Save the rerun recording to this file.
    #[arg(long, value_name = "FILE.rrd")]
    save: Option<PathBuf>,
}

pub fn run(args: DetectArgs) -> Result<()> {
    let DetectArgs {
        input,
        out,
        config,
        prior,
        topic,
        viz,
    } = args;
    let (input, out) = (input.as_path(), out.as_path());
    let mut cfg = config.detector()?;
    if let Some(p) = prior {
        cfg.registration.initial_guess = p.into();
    }
    let mut reader = urbanscan_io::open_recording(input, topic.as_deref())?.peekable();
    if reader.peek().is_none() {
        bail!("no scans in {}", input.display());
    }
    let staging = urbanscan::output::StagingDir::new(out)?;
    let path = staging.path("detections.jsonl");
    let file = std::fs::File::create(&path)
        .with_context(|| format!("cannot create {}", path.display()))?;
    let mut writer = urbanscan_io::detections::DetectionsWriter::new(std::io::BufWriter::new(file));
    let mut det = detector::Detector::new(cfg.clone());
    let rrd = match (&viz.save, viz.rerun) {
        (Some(file), _) => Some((file.clone(), file.clone())),
        (None, true) => Some((staging.path("detect.rrd"), out.join("detect.rrd"))),
        (None, false) => None,
    };
    let mut recorder = match &rrd {
        Some((file, shown)) => {
            let sinks = urbanscan::viz::Sinks {
                file: Some(file.clone()),
                live: viz_live(viz.rerun, None),
            };
            let r =
                urbanscan::viz::DetectRecorder::new(&input.display().to_string(), &sinks, &cfg)?;
            viz_notice(r.live_status(), Some(shown));
            Some(r)
        }
        None => None,
    };
    let mut accuracy = urbanscan::recorded::RegistrationAccuracy::default();
    let mut previous_reference = None;
    let mut scans = 0u64;
    for rec in reader {
        let rec = rec?;
        let result = det.process(&rec.scan);
        if let (Some(prev), Some(now), Some(reg)) =
            (previous_reference, rec.reference_pose, &result.registration)
        {
            accuracy.add(&prev, &now, &reg.previous_from_current);
        }
        previous_reference = rec.reference_pose;
        writer
            .write(&result)
            .with_context(|| format!("cannot write {}", path.display()))?;
        if let Some(r) = recorder.as_mut() {
            r.log_scan(scans, &rec, &result);
        }
        scans += 1;
    }
    writer
        .into_inner()
        .and_then(|mut w| std::io::Write::flush(&mut w))
        .with_context(|| format!("cannot write {}", path.display()))?;
    let summary = urbanscan::recorded::DetectSummary {
        input: input.display().to_string(),
        scans,
        detector: cfg,
        registration_vs_reference: accuracy.summary(),
    };
    urbanscan::output::manifest::write_json(&staging.path("manifest.json"), &summary)?;
    if let Some(r) = recorder {
        viz_finished(&r.finish()?);
    }
    let dir = staging.commit()?;
    println!("{scans} scans -> {}/detections.jsonl", dir.display());
    if let Some(a) = summary.registration_vs_reference {
        println!(
            "registration against the reference poses ({} pairs): {:.1} % within 10 cm and 2°, {:.1} % within 5 cm and 1°",
            a.pairs,
            a.within_10cm_2deg * 100.0,
            a.within_5cm_1deg * 100.0
        );
    }
    Ok(())
}
