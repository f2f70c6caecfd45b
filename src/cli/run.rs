//! `urbanscan run`, the main job: simulate, detect, score against ground truth, report.

use std::path::PathBuf;

use clap::Args;
use indicatif::ProgressBar;
use urbanscan::{defaults, eval, report};

use super::args::ScenarioArgs;
use super::{Failure, progress_bar, viz_finished, viz_live, viz_notice};

#[derive(Args)]
#[command(mut_arg("config", |a| a.help("Detector configuration: a RON file (any subset of the settings), or a preset: `paper` (the paper's pipeline) or `default`")))]
pub struct RunArgs {
    /// Scenario file; the built-in default street when omitted.
    scenario: Option<PathBuf>,
    /// Output directory.
    #[arg(long, default_value = "urbanscan-out")]
    out: PathBuf,
    #[command(flatten)]
    scenario_args: ScenarioArgs,
    #[command(flatten)]
    viz: RunViz,
}

/// Rerun flags of `run`.
#[derive(Args)]
struct RunViz {
    /// Do not write the rerun recording DIR/run.rrd.
    #[arg(long, conflicts_with_all = ["rerun", "connect"])]
    no_rerun: bool,
    /// Also show the run live in a spawned rerun viewer (needs `rerun` on PATH:
    /// `pip install rerun-sdk==0.36.3`).
    #[arg(long, conflicts_with = "connect")]
    rerun: bool,
    /// Also stream the run to a running rerun viewer [default: rerun+http://127.0.0.1:9876/proxy].
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = urbanscan::viz::DEFAULT_CONNECT_URL)]
    connect: Option<String>,
}

struct Progress(ProgressBar);

impl urbanscan::run::FrameObserver for Progress {
    fn start(&mut self, simulator: &sim::Simulator) {
        self.0.set_length(simulator.scan_count());
    }
    fn frame(
        &mut self,
        _: &sim::Frame,
        _: &detector::FrameResult,
        _: &urbanscan::score::FrameScore,
        _: Option<&urbanscan::run::RegistrationError>,
    ) {
        self.0.inc(1);
    }
}

pub fn run(args: RunArgs) -> Result<(), Failure> {
    let RunArgs {
        scenario,
        out,
        scenario_args,
        viz,
    } = args;
    let overrides = scenario_args.overrides()?;
    let (sc, _) = defaults::load_scenario(scenario.as_deref(), &overrides)?;
    let options = scenario_args.run_options()?;
    let out = out.as_path();
    let staging = urbanscan::output::StagingDir::new(out)?;
    let mut progress = Progress(progress_bar(0));
    let sinks = urbanscan::viz::Sinks {
        file: Some(staging.path("run.rrd")),
        live: viz_live(viz.rerun, viz.connect.as_deref()),
    };
    let mut expectations = urbanscan::expect::ExpectationObserver::default();
    let mut recorder = match viz.no_rerun {
        true => None,
        false => Some(
            urbanscan::viz::RerunObserver::new(&sc.name, &sinks, &options.detector).map_err(
                |e| match e {
                    // The URL came from --connect.
                    urbanscan::viz::VizError::Url { url, message } => {
                        anyhow::Error::msg(urbanscan::viz::url_message("--connect", &url, &message))
                    }
                    other => other.into(),
                },
            )?,
        ),
    };
    if let Some(r) = &recorder {
        viz_notice(r.live_status(), Some(&out.join("run.rrd")));
    }
    let outcome = {
        let mut watch = urbanscan::viz::Tee(&mut progress, &mut expectations);
        match recorder.as_mut() {
            Some(r) => urbanscan::run::run(&sc, &options, &mut urbanscan::viz::Tee(&mut watch, r))?,
            None => urbanscan::run::run(&sc, &options, &mut watch)?,
        }
    };
    progress.0.finish_and_clear();
    if let Some(r) = recorder {
        viz_finished(&r.finish()?);
    }
    let mut rep = report::Report::new(&outcome, &options.detector);
    // The paper's pipeline on the same scenario and seed, beside the configured detector.
    rep.paper_preset = report::paper_preset(&sc, &options)?;
    report::write_report_files(
        &staging,
        &rep,
        &eval::roc_plot(&format!("ROC: {}", rep.scenario), &rep),
    )?;
    let dir = staging.commit()?;
    print!("{}", report::table_one(&rep));
    println!(
        "Registration error: median {:.3} m / {:.4} rad; simulator {:.0} scans/s, detector {:.0} frames/s, wall {:.1} s",
        rep.registration
            .translation_error
            .median
            .unwrap_or(f64::NAN),
        rep.registration.rotation_error.median.unwrap_or(f64::NAN),
        rep.timing.sim_scans_per_s,
        rep.timing.detector_frames_per_s,
        rep.timing.wall_s
    );
    if let Some(m) = &rep.mot {
        println!(
            "CLEAR MOT (gate {} m): MOTA {}, MOTP {} m, {} matches, {} switches, {} misses, {} false positives, {} fragmentations over {} object-frames",
            rep.scoring.mot_gate,
            m.mota
                .map_or_else(|| "n/a".to_string(), |v| format!("{v:.3}")),
            m.motp
                .map_or_else(|| "n/a".to_string(), |v| format!("{v:.3}")),
            m.counts.matches,
            m.counts.switches,
            m.counts.misses,
            m.counts.false_positives,
            m.counts.fragmentations,
            m.counts.object_frames
        );
    }
    let rrd = if viz.no_rerun { "" } else { ", run.rrd" };
    println!(
        "Wrote {}/{{report.json, roc.svg, summary.md{rrd}}}",
        dir.display()
    );
    if sc.expect.is_empty() {
        return Ok(());
    }
    let checks = urbanscan::expect::evaluate(&sc, &rep, &expectations, &outcome.registration);
    let result = urbanscan::testing::ScenarioResult {
        file: scenario.map_or_else(
            || defaults::DEFAULT_SCENARIO_NAME.to_string(),
            |p| p.display().to_string(),
        ),
        scenario: sc.name.clone(),
        frames: outcome.frames,
        wall_s: rep.timing.wall_s,
        checks,
    };
    print!(
        "{}",
        urbanscan::testing::table(std::slice::from_ref(&result))
    );
    if result.passed() {
        Ok(())
    } else {
        Err(Failure::Check(format!(
            "{}: an expectation does not hold",
            sc.name
        )))
    }
}
