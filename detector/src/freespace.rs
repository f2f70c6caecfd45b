//! Free-space evidence of motion (beyond the paper; in the spirit of its occlusion
//! reasoning, Section III-D).
//!
//! A track's velocity says that its points moved; it cannot tell a moving object from a
//! static one whose *visible part* changes: a stretch of facade whose ends are set by
//! occlusion or by the segmentation at grazing incidence slides along the wall as the
//! sensor drives past, and its points move with it. The sensor model separates the two.
//! A laser ray that returned at range R crossed free space up to R − margin, so:
//!
//! * **appeared**: a point seen now at a place that an earlier scan's ray crossed (the
//!   earlier return along that bearing lies beyond the point by more than the margin) is
//!   on something that was not there then;
//! * **vacated**: a point of the track seen earlier at a place that the current scan's ray
//!   crosses is on something that is no longer there.
//!
//! A static surface never does either, whatever part of it is visible (where its new
//! points were hidden before the earlier ray stopped short: no evidence, not a
//! violation). A moving object does one or both, even when it keeps its range and
//! bearing (an object pacing the sensor vacates the place where the world-frame
//! registration puts its earlier points). Each test looks at the beam of the point's
//! bearing and its two neighbours, and counts a violation only when all three rays went
//! beyond the point, so that the mixed pixels of depth edges do not count; returns that
//! are missing (no return, REP 117) are no evidence either way.
//!
//! The tests run against the scans `baselines` scans back (several baselines: a walker
//! moves 0.13 m in 4 scans at 37.5 Hz, less than the margin, but 0.4 m in 12 and 0.8 m
//! in 24). A cluster's *violation fraction* is the largest, over the baselines, share of
//! a baseline's checked tests that are violations (a baseline too short for the object's
//! speed finds its points where they were: it must not dilute the longer ones); a
//! track's *evidence* is the running mean of its clusters' fractions (exponential, rate
//! `evidence_rate`).
//!
//! Margins grow with range: `margin + margin_per_metre · r`, for the rotation error of the
//! registration chain (2 mrad at 30 m is 6 cm).

use std::collections::{BTreeMap, VecDeque};

use crate::config::FreeSpaceConfig;
use crate::scan::{Pose2, Scan};

/// One scan's rays, kept to test points against.
#[derive(Clone, Debug)]
pub struct ScanRays {
    sensor_from_world: Pose2,
    angle_min: f64,
    angle_increment: f64,
    /// Valid returns by beam (`None`: no valid return).
    ranges: Vec<Option<f64>>,
}

/// What a ray says about a point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RayTest {
    /// The rays along the point's bearing went beyond it: the place was free.
    Free,
    /// A ray returned at the point (within the margin): the place was occupied.
    Occupied,
    /// No evidence: a ray stopped short of the point, returned nothing, or the point is
    /// outside the field of view.
    Unknown,
}

impl ScanRays {
    /// The rays of `scan`, taken at the pose `world_from_sensor`.
    pub fn new(scan: &Scan, world_from_sensor: &Pose2) -> ScanRays {
        ScanRays {
            sensor_from_world: world_from_sensor.inverse(),
            angle_min: scan.angle_min,
            angle_increment: scan.angle_increment,
            ranges: scan
                .ranges
                .iter()
                .map(|&r| scan.is_valid_range(r).then_some(f64::from(r)))
                .collect(),
        }
    }

    /// Tests `point_in_world` against the beam of its bearing and both neighbours.
    pub fn test(&self, point_in_world: [f64; 2], config: &FreeSpaceConfig) -> RayTest {
        let [x, y] = self.sensor_from_world.transform_point(point_in_world);
        let range = (x * x + y * y).sqrt();
        let increment = self.angle_increment;
        if !(range.is_finite() && increment.is_finite() && increment != 0.0) {
            return RayTest::Unknown;
        }
        let index = ((y.atan2(x) - self.angle_min) / increment).round();
        let count = self.ranges.len() as f64;
        if !(index >= 1.0 && index < count - 1.0) {
            return RayTest::Unknown;
        }
        let beam = index as usize;
        let margin = config.margin + config.margin_per_metre * range;
        let mut nearest = f64::INFINITY;
        for measured in self.ranges.get(beam - 1..=beam + 1).unwrap_or_default() {
            match measured {
                Some(measured) => nearest = nearest.min(*measured),
                None => return RayTest::Unknown,
            }
        }
        if nearest > range + margin {
            RayTest::Free
        } else if nearest >= range - margin {
            RayTest::Occupied
        } else {
            RayTest::Unknown
        }
    }
}

/// The scan history, the tracks' point history and their evidence.
#[derive(Clone, Debug, Default)]
pub struct FreeSpace {
    /// Earlier scans' rays, newest first (index 0: the previous scan).
    scans: VecDeque<ScanRays>,
    /// Each track's newest points of earlier frames (world frame), newest first.
    track_points: BTreeMap<u64, VecDeque<Vec<[f64; 2]>>>,
    /// Each track's evidence.
    evidence: BTreeMap<u64, f64>,
}

impl FreeSpace {
    /// The violation fraction of one cluster of the current scan: its newest points
    /// (`points_in_world`) against the earlier scans' rays, and its track's earlier points
    /// against `current`'s rays. `None` when no test gave evidence.
    pub fn violation_fraction(
        &self,
        track_id: Option<u64>,
        points_in_world: &[[f64; 2]],
        current: &ScanRays,
        config: &FreeSpaceConfig,
    ) -> Option<f64> {
        let history = track_id.and_then(|id| self.track_points.get(&id));
        let mut largest: Option<f64> = None;
        for &baseline in &config.baselines {
            let Some(age) = baseline.checked_sub(1) else {
                continue;
            };
            let (mut free, mut checked) = (0usize, 0usize);
            let mut count = |test: RayTest| match test {
                RayTest::Free => {
                    free += 1;
                    checked += 1;
                }
                RayTest::Occupied => checked += 1,
                RayTest::Unknown => {}
            };
            if let Some(earlier) = self.scans.get(age) {
                for point in points_in_world {
                    count(earlier.test(*point, config));
                }
            }
            if let Some(points) = history.and_then(|h| h.get(age)) {
                for point in points {
                    count(current.test(*point, config));
                }
            }
            if checked > 0 {
                let fraction = free as f64 / checked as f64;
                largest = Some(largest.map_or(fraction, |l: f64| l.max(fraction)));
            }
        }
        largest
    }

    /// Updates a track's evidence with a cluster's violation fraction and returns it;
    /// `None` until the track has any.
    pub fn update_evidence(
        &mut self,
        track_id: u64,
        fraction: Option<f64>,
        config: &FreeSpaceConfig,
    ) -> Option<f64> {
        let rate = config.evidence_rate.clamp(0.0, 1.0);
        match (self.evidence.get_mut(&track_id), fraction) {
            (Some(evidence), Some(f)) => {
                *evidence += rate * (f - *evidence);
                Some(*evidence)
            }
            (Some(evidence), None) => Some(*evidence),
            (None, Some(f)) => {
                self.evidence.insert(track_id, f);
                Some(f)
            }
            (None, None) => None,
        }
    }

    /// Ends the frame: remembers this frame's points per track and the current scan's
    /// rays, and forgets tracks that are no longer alive.
    pub fn finish_frame(
        &mut self,
        current: ScanRays,
        points_by_track: BTreeMap<u64, Vec<[f64; 2]>>,
        alive: impl Fn(u64) -> bool,
        config: &FreeSpaceConfig,
    ) {
        let depth = config.baselines.iter().copied().max().unwrap_or(0);
        self.track_points.retain(|id, _| alive(*id));
        self.evidence.retain(|id, _| alive(*id));
        for history in self.track_points.values_mut() {
            // A frame where the track was not observed leaves an empty entry, so that ages
            // stay ages.
            history.push_front(Vec::new());
            history.truncate(depth);
        }
        for (id, points) in points_by_track {
            let history = self.track_points.entry(id).or_default();
            match history.front_mut() {
                Some(front) if front.is_empty() => *front = points,
                _ => history.push_front(points),
            }
            history.truncate(depth);
        }
        self.scans.push_front(current);
        self.scans.truncate(depth);
    }

    /// Forgets everything.
    pub fn reset(&mut self) {
        *self = FreeSpace::default();
    }
}

/// The motion score weighed by the free-space evidence: unchanged when the evidence is at
/// least `min_evidence`, scaled down in proportion below it (`evidence` unknown: 0).
pub fn weighted_score(motion_score: f64, evidence: Option<f64>, config: &FreeSpaceConfig) -> f64 {
    let evidence = evidence.unwrap_or(0.0);
    if config.min_evidence > 0.0 {
        motion_score * (evidence / config.min_evidence).clamp(0.0, 1.0)
    } else {
        motion_score
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wall_scan(range: f32) -> Scan {
        Scan {
            angle_min: -std::f64::consts::FRAC_PI_2,
            angle_increment: std::f64::consts::PI / 360.0,
            range_max: 80.0,
            ranges: vec![range; 361],
            ..Scan::default()
        }
    }

    #[test]
    fn a_point_in_front_of_an_earlier_return_was_free_and_one_on_it_occupied() {
        let config = FreeSpaceConfig::default();
        let rays = ScanRays::new(&wall_scan(10.0), &Pose2::IDENTITY);
        assert_eq!(rays.test([5.0, 0.0], &config), RayTest::Free);
        assert_eq!(rays.test([10.05, 0.0], &config), RayTest::Occupied);
        // Behind the wall: hidden.
        assert_eq!(rays.test([12.0, 0.0], &config), RayTest::Unknown);
        // Behind the sensor: outside the field of view.
        assert_eq!(rays.test([-5.0, 0.0], &config), RayTest::Unknown);
        // The earlier sensor stood 3 m further on: the point 5 m ahead of the origin is 2 m
        // ahead of it, its ray returned at 10 m.
        let moved = ScanRays::new(&wall_scan(10.0), &Pose2::new(3.0, 0.0, 0.0));
        assert_eq!(moved.test([5.0, 0.0], &config), RayTest::Free);
        assert_eq!(moved.test([13.0, 0.0], &config), RayTest::Occupied);
    }

    #[test]
    fn missing_returns_are_no_evidence() {
        let config = FreeSpaceConfig::default();
        let mut scan = wall_scan(10.0);
        scan.ranges[180] = f32::INFINITY;
        let rays = ScanRays::new(&scan, &Pose2::IDENTITY);
        assert_eq!(rays.test([5.0, 0.0], &config), RayTest::Unknown);
    }

    #[test]
    fn the_score_is_scaled_below_the_minimum_evidence() {
        let config = FreeSpaceConfig {
            min_evidence: 0.2,
            ..FreeSpaceConfig::default()
        };
        assert_eq!(weighted_score(10.0, Some(0.5), &config), 10.0);
        assert_eq!(weighted_score(10.0, Some(0.1), &config), 5.0);
        assert_eq!(weighted_score(10.0, None, &config), 0.0);
    }
}
