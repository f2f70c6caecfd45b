//! The probabilistic TPR of one class of moving object within a range of the sensor: the
//! figure issue #14 sets for pedestrians within 20 m. The report's `per_class` and
//! `per_range_band` tables give each split alone; this crosses them.
//!
//! ```text
//! cargo run --release --example tpr_by_class_and_range -- SCENARIO.ron CLASS MAX_RANGE [CONFIG.ron]
//! cargo run --release --example tpr_by_class_and_range -- scenarios/crowded-plaza.ron pedestrian 20
//! ```
//!
//! An object-frame counts when the scorer counts it (a true positive or a miss: moving and
//! hit by enough beams), its class is CLASS and its centre is within MAX_RANGE metres.

use std::error::Error;
use std::path::Path;

use urbanscan::run::{FrameObserver, RegistrationError, RunOptions, run};
use urbanscan::score::{FrameScore, Outcome};

struct Counter {
    class: String,
    max_range: f64,
    counted: u64,
    detected: u64,
}

impl FrameObserver for Counter {
    fn frame(
        &mut self,
        frame: &sim::Frame,
        _result: &detector::FrameResult,
        score: &FrameScore,
        _registration: Option<&RegistrationError>,
    ) {
        for object in &frame.truth.objects {
            let range = object.pose_in_sensor.x.hypot(object.pose_in_sensor.y);
            if object.class.name() != self.class || range > self.max_range {
                continue;
            }
            let detected = score
                .identities
                .iter()
                .zip(&score.outcomes_probabilistic)
                .any(|(identity, outcome)| {
                    identity.instance == object.instance_id && *outcome == Outcome::TruePositive
                });
            if detected || score.missed_probabilistic.contains(&object.instance_id) {
                self.counted += 1;
                self.detected += u64::from(detected);
            }
        }
    }
}

fn main() -> Result<(), Box<dyn Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [scenario, class, max_range, rest @ ..] = args.as_slice() else {
        return Err(
            "usage: tpr_by_class_and_range SCENARIO.ron CLASS MAX_RANGE [CONFIG.ron]".into(),
        );
    };
    let scenario = sim::scenario::load_and_validate(Path::new(scenario))?;
    let detector = match rest.first() {
        Some(path) => {
            detector::DetectorConfig::from_ron_str(&std::fs::read_to_string(path)?, path)?
        }
        None => detector::DetectorConfig::default(),
    };
    let options = RunOptions {
        sim: Default::default(),
        detector,
        scoring: Default::default(),
    };
    let mut counter = Counter {
        class: class.clone(),
        max_range: max_range.parse()?,
        counted: 0,
        detected: 0,
    };
    run(&scenario, &options, &mut counter)?;
    let tpr = counter.detected as f64 / counter.counted.max(1) as f64;
    println!(
        "{}: {class} within {max_range} m: {} of {} object-frames detected, TPR {:.1} %",
        scenario.name,
        counter.detected,
        counter.counted,
        100.0 * tpr
    );
    Ok(())
}
