//! Property: TP + FN equals the number of ground-truth moving object-frames (agents at or
//! above the moving threshold hit by at least `min_beams` beams), for both schemes,
//! overall, by class and by range band, on the small street with random seeds,
//! durations, agent speeds and gating certainties. The count is taken independently from
//! the simulator's truth, frame by frame.
//!
//! Property: moving the whole world (buildings, furniture, parked cars, agents' and the
//! ego's routes) by any whole number of metres up to 2 km changes no cluster's labels or
//! scores in any frame, and no count.

mod common;

use proptest::prelude::*;
use urbanscan::run::{self, FrameObserver, RunOptions};
use urbanscan::score::{Counts, FrameScore};

/// Moving object-frames counted from the truth, and the per-frame counts' TP + FN.
#[derive(Default)]
struct Count {
    min_beams: u32,
    from_truth: u64,
    frame_tp_fn: [u64; 2],
}

impl FrameObserver for Count {
    fn frame(
        &mut self,
        frame: &sim::Frame,
        _: &detector::FrameResult,
        score: &FrameScore,
        _: Option<&run::RegistrationError>,
    ) {
        self.from_truth += frame
            .truth
            .objects
            .iter()
            .filter(|o| o.moving && o.beams >= self.min_beams)
            .count() as u64;
        self.frame_tp_fn[0] += score.probabilistic.tp + score.probabilistic.fn_;
        self.frame_tp_fn[1] += score.deterministic.tp + score.deterministic.fn_;
    }
}

/// The small street with these agent speeds, seed, duration and gating certainty.
fn run_small_street(
    seed: u64,
    duration: f64,
    speeds: &[f64],
    certainty: f64,
) -> (run::RunOutcome, Count) {
    let text = std::fs::read_to_string(common::data("small-street.ron")).unwrap();
    let mut scenario = sim::scenario::parse(&text, "small-street.ron").unwrap();
    for (agent, speed) in scenario.agents.iter_mut().zip(speeds) {
        agent.speed = sim::scenario::SpeedProfile::Constant(*speed);
    }
    let mut options = RunOptions {
        sim: sim::SimOptions {
            seed: Some(seed),
            duration: Some(duration),
        },
        ..RunOptions::default()
    };
    options.detector.gating.certainty = certainty;
    let mut count = Count {
        min_beams: options.scoring.min_beams,
        ..Count::default()
    };
    let outcome = run::run(&scenario, &options, &mut count).unwrap();
    (outcome, count)
}

/// The property is not vacuous: the street has moving object-frames, found and missed.
#[test]
fn the_small_street_has_true_positives_and_misses() {
    let (outcome, count) = run_small_street(7, 1.5, &[10.0, 1.4], 0.99);
    let overall = &outcome.scorer.probabilistic.tally.overall;
    assert!(
        count.from_truth > 20 && overall.tp > 0 && overall.fn_ > 0,
        "{overall:?}"
    );
}

fn tp_fn(c: &Counts) -> u64 {
    c.tp + c.fn_
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 32,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(16),
        ..ProptestConfig::default()
    })]

    #[test]
    fn tp_plus_fn_is_the_number_of_moving_object_frames(
        seed in any::<u64>(),
        duration in 0.2f64..1.5,
        speeds in proptest::collection::vec(0.0f64..15.0, 2),
        certainty in 0.05f64..0.999,
    ) {
        let (outcome, count) = run_small_street(seed, duration, &speeds, certainty);
        let scorer = &outcome.scorer;
        prop_assert_eq!(scorer.moving_objects, count.from_truth);
        for (i, scheme) in [&scorer.probabilistic, &scorer.deterministic].into_iter().enumerate() {
            let tally = &scheme.tally;
            prop_assert_eq!(tp_fn(&tally.overall), count.from_truth);
            prop_assert_eq!(count.frame_tp_fn[i], count.from_truth);
            prop_assert_eq!(tally.per_class.values().map(tp_fn).sum::<u64>(), count.from_truth);
            prop_assert_eq!(tally.per_band.iter().map(tp_fn).sum::<u64>(), count.from_truth);
        }
    }
}

/// A cluster's labels (probabilistic/deterministic), score and displacement.
type ClusterLabels = (String, Option<f64>, Option<f64>);

/// Every cluster's labels and scores, frame by frame, and the frame's counts.
#[derive(Default)]
struct Labels(Vec<(Vec<ClusterLabels>, Counts, Counts)>);

impl FrameObserver for Labels {
    fn frame(
        &mut self,
        _: &sim::Frame,
        result: &detector::FrameResult,
        score: &FrameScore,
        _: Option<&run::RegistrationError>,
    ) {
        let clusters = result
            .clusters
            .iter()
            .map(|c| {
                (
                    format!("{:?}/{:?}", c.label, c.label_deterministic),
                    c.score,
                    c.displacement,
                )
            })
            .collect();
        self.0
            .push((clusters, score.probabilistic, score.deterministic));
    }
}

/// The small street moved by (dx, dy): every building, piece of furniture, parked car,
/// agent route and the ego's route.
fn moved(dx: f64, dy: f64) -> sim::Scenario {
    let text = std::fs::read_to_string(common::data("small-street.ron")).unwrap();
    let mut s = sim::scenario::parse(&text, "small-street.ron").unwrap();
    let shift = |p: &mut [f64; 2]| {
        p[0] += dx;
        p[1] += dy;
    };
    for b in &mut s.world.buildings {
        match &mut b.footprint {
            sim::scenario::Footprint::Rect { center, .. } => shift(center),
            sim::scenario::Footprint::Polygon(points) => points.iter_mut().for_each(shift),
        }
    }
    s.world
        .furniture
        .iter_mut()
        .for_each(|f| shift(&mut f.position));
    s.world
        .parked
        .iter_mut()
        .for_each(|p| shift(&mut p.position));
    assert!(s.world.traffic_lights.is_empty());
    for a in &mut s.agents {
        a.route.iter_mut().for_each(shift);
    }
    s.ego.route.iter_mut().for_each(shift);
    s
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 8,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(16),
        ..ProptestConfig::default()
    })]

    /// Moving the whole world leaves every label, score and count unchanged.
    #[test]
    fn moving_the_world_changes_no_label_or_score(
        dx in -2000i32..2000,
        dy in -2000i32..2000,
        seed in any::<u64>(),
    ) {
        let options = RunOptions {
            sim: sim::SimOptions { seed: Some(seed), duration: Some(1.5) },
            ..RunOptions::default()
        };
        let mut here = Labels::default();
        let a = run::run(&moved(0.0, 0.0), &options, &mut here).unwrap();
        let mut there = Labels::default();
        let b = run::run(&moved(f64::from(dx), f64::from(dy)), &options, &mut there).unwrap();
        prop_assert_eq!(here.0.len(), there.0.len());
        for (i, (x, y)) in here.0.iter().zip(&there.0).enumerate() {
            prop_assert_eq!(x, y, "frame {}", i);
        }
        prop_assert_eq!(&a.scorer.probabilistic.tally, &b.scorer.probabilistic.tally);
        prop_assert_eq!(&a.scorer.deterministic.tally, &b.scorer.deterministic.tally);
    }
}
