//! `urbanscan detect`: the detector on a recorded log.

use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use urbanscan::recorded::{self, DetectError, DetectOptions, ScanObserver};
use urbanscan_io::detections::DetectionsWriter;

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

/// Where each scan's result goes: `detections.jsonl` and the rerun recording, if any.
struct Sinks {
    writer: DetectionsWriter<BufWriter<File>>,
    recorder: Option<urbanscan::viz::DetectRecorder>,
}

impl ScanObserver for Sinks {
    fn scan(
        &mut self,
        index: u64,
        recorded: &urbanscan_io::RecordedScan,
        result: &detector::FrameResult,
    ) -> std::io::Result<()> {
        self.writer.write(result)?;
        if let Some(r) = self.recorder.as_mut() {
            r.log_scan(index, recorded, result);
        }
        Ok(())
    }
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
    let file = File::create(&path).with_context(|| format!("cannot create {}", path.display()))?;
    let writer = DetectionsWriter::new(BufWriter::new(file));
    let rrd = match (&viz.save, viz.rerun) {
        (Some(file), _) => Some((file.clone(), file.clone())),
        (None, true) => Some((staging.path("detect.rrd"), out.join("detect.rrd"))),
        (None, false) => None,
    };
    let recorder = match &rrd {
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
    let options = DetectOptions { detector: cfg };
    let mut sinks = Sinks { writer, recorder };
    let outcome = recorded::detect(reader, &options, &mut sinks).map_err(|e| match e {
        DetectError::Observer(e) => {
            anyhow::Error::new(e).context(format!("cannot write {}", path.display()))
        }
        other => other.into(),
    })?;
    let Sinks { writer, recorder } = sinks;
    writer
        .into_inner()
        .and_then(|mut w| std::io::Write::flush(&mut w))
        .with_context(|| format!("cannot write {}", path.display()))?;
    let scans = outcome.scans;
    let summary = urbanscan::recorded::DetectSummary {
        input: input.display().to_string(),
        scans,
        detector: options.detector,
        registration_vs_reference: outcome.registration_vs_reference,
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
