//! CLEAR MOT metrics of the detector's tracks (Bernardin & Stiefelhagen 2008), computed
//! frame by frame exactly as the `motmetrics` Python package (`MOTAccumulator.update`,
//! version 1.4.0) computes them, so that its figures can be checked against it (the test
//! `tests/mot.rs` does). The rules are documented for people in `docs/scoring.md`.
//!
//! **Objects** (ground truth) of a frame are the scorer's ground-truth moving objects
//! ([`crate::score::Status::Moving`]) at their `sensor_from_object` position (the object's
//! centre in the scan's sensor frame at its first beam). **Hypotheses** are the detector's
//! confirmed tracks whose cluster is labelled dynamic, one per track id and frame, at the
//! mean of that cluster (the track's observation in the same sensor frame), except the
//! clusters that represent a *don't care* object (see [`hypotheses`]). The distance
//! of a pair is the Euclidean distance of the two positions, metres; pairs farther apart
//! than the gate ([`crate::score::ScoringConfig::mot_gate`]) cannot be matched.
//!
//! **Matching**, per frame ([`MotAccumulator::update`]):
//!
//! 1. every object, in id order, whose last matched hypothesis (in any earlier frame) is
//!    present, not yet taken and within the gate is matched to it again (a *match*);
//! 2. the remaining objects and hypotheses are paired by the Hungarian method
//!    ([`detector::assignment::min_cost_assignment`]: as many gated pairs as possible,
//!    then the least total distance); a pair is a *switch* when the object had been
//!    matched before to another hypothesis, otherwise a *match*;
//! 3. objects left over are *misses*, hypotheses left over *false positives*.
//!
//! A **fragmentation** is counted each time an object goes from tracked (match or switch)
//! to missed and is tracked again later (`motmetrics`' `num_fragmentations`: transitions
//! from not-missed to missed within the span between an object's first and last
//! non-missed frame). MOTA = 1 − (misses + switches + false positives) / object-frames;
//! MOTP = the sum of the matched (and switched) pairs' distances / (matches + switches),
//! metres. As in `motmetrics`, `matches` does not include switches.

use std::collections::{BTreeMap, BTreeSet};

use detector::{FrameResult, Label};
use serde::{Deserialize, Serialize};

/// The CLEAR MOT input of one frame: the objects, the hypotheses and their distances, as
/// given to `motmetrics.MOTAccumulator.update(oids, hids, dists)`.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct MotFrame {
    /// Ground-truth object ids (instance ids), ascending.
    pub objects: Vec<u32>,
    /// Hypothesis ids (track ids), in the order of the frame's clusters.
    pub hypotheses: Vec<u64>,
    /// `distances[i][j]`: distance between object `i` and hypothesis `j`, metres; `None`
    /// (`null` in JSON, NaN for `motmetrics`) when it exceeds the gate.
    pub distances: Vec<Vec<Option<f64>>>,
}

impl MotFrame {
    /// The input of a frame from the objects' and hypotheses' positions (the same frame
    /// for both), gating distances above `gate` metres. Objects are sorted by id; a
    /// hypothesis id that appears twice is kept once (its first position).
    pub fn new(objects: &[(u32, [f64; 2])], hypotheses: &[(u64, [f64; 2])], gate: f64) -> Self {
        let mut objects = objects.to_vec();
        objects.sort_by_key(|(id, _)| *id);
        objects.dedup_by_key(|(id, _)| *id);
        let mut seen = BTreeSet::new();
        let hypotheses: Vec<(u64, [f64; 2])> = hypotheses
            .iter()
            .filter(|(id, _)| seen.insert(*id))
            .copied()
            .collect();
        let distances = objects
            .iter()
            .map(|(_, o)| {
                hypotheses
                    .iter()
                    .map(|(_, h)| {
                        let d = (o[0] - h[0]).hypot(o[1] - h[1]);
                        (d.is_finite() && d <= gate).then_some(d)
                    })
                    .collect()
            })
            .collect();
        MotFrame {
            objects: objects.iter().map(|(id, _)| *id).collect(),
            hypotheses: hypotheses.iter().map(|(id, _)| *id).collect(),
            distances,
        }
    }

    fn distance(&self, object: usize, hypothesis: usize) -> Option<f64> {
        self.distances
            .get(object)
            .and_then(|row| row.get(hypothesis))
            .copied()
            .flatten()
    }
}

/// The hypotheses of a detector frame: each confirmed track whose cluster is labelled
/// dynamic, with the cluster's mean (the current scan's sensor frame, metres), except the
/// clusters for which `ignored(index)` holds (the scorer ignores those that represent a
/// *don't care* object: a moving agent hit by too few beams of this scan to count as an
/// object, whose track rightly continues: counting it as a false positive would punish a
/// correct track, as an ignore region does in the MOT benchmarks).
pub fn hypotheses(result: &FrameResult, ignored: impl Fn(usize) -> bool) -> Vec<(u64, [f64; 2])> {
    result
        .clusters
        .iter()
        .enumerate()
        .filter(|&(index, c)| c.label == Label::Dynamic && !ignored(index))
        .map(|(_, c)| c)
        .filter_map(|c| {
            let track = c.track?;
            track.confirmed.then_some((track.id, c.mean))
        })
        .collect()
}

/// The CLEAR MOT counts of a run (or of several, added up).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MotCounts {
    /// Frames given to the accumulator.
    pub frames: u64,
    /// Ground-truth object-frames (`motmetrics`' `num_objects`).
    pub object_frames: u64,
    /// Hypothesis-frames (`num_predictions`).
    pub hypotheses: u64,
    /// Correspondences that are not switches (`num_matches`).
    pub matches: u64,
    /// Correspondences to another hypothesis than the object's last (`num_switches`).
    pub switches: u64,
    /// Object-frames without a correspondence (`num_misses`).
    pub misses: u64,
    /// Hypothesis-frames without a correspondence (`num_false_positives`).
    pub false_positives: u64,
    /// Tracked → missed → tracked again (`num_fragmentations`).
    pub fragmentations: u64,
    /// Sum of the distances of matches and switches, metres.
    pub distance_sum: f64,
}

impl MotCounts {
    /// 1 − (misses + switches + false positives) / object-frames; undefined without objects.
    pub fn mota(&self) -> Option<f64> {
        (self.object_frames > 0).then(|| {
            1.0 - (self.misses + self.switches + self.false_positives) as f64
                / self.object_frames as f64
        })
    }

    /// Mean distance of the correspondences (matches and switches), metres; undefined
    /// without any.
    pub fn motp(&self) -> Option<f64> {
        let n = self.matches + self.switches;
        (n > 0).then(|| self.distance_sum / n as f64)
    }

    /// Adds another run's counts.
    pub fn add(&mut self, o: &MotCounts) {
        self.frames += o.frames;
        self.object_frames += o.object_frames;
        self.hypotheses += o.hypotheses;
        self.matches += o.matches;
        self.switches += o.switches;
        self.misses += o.misses;
        self.false_positives += o.false_positives;
        self.fragmentations += o.fragmentations;
        self.distance_sum += o.distance_sum;
    }
}

/// What happened to one object in one frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MotEvent {
    /// Matched to a hypothesis (the same as before, or its first).
    Match,
    /// Matched to another hypothesis than its last one.
    Switch,
    /// Not matched.
    Miss,
}

/// Per-object state between frames.
#[derive(Clone, Copy, Debug, Default)]
struct ObjectState {
    /// The hypothesis it was last matched to (in any earlier frame).
    last_hypothesis: Option<u64>,
    /// Its previous event was a match or a switch.
    tracked: bool,
    /// It was missed after being tracked and is not tracked again yet.
    gap: bool,
}

/// Accumulates CLEAR MOT counts frame by frame (see the module documentation).
/// Serialised as its counts (the matching state is per run; [`crate::score::Scorer::merge`]
/// adds counts only).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct MotAccumulator {
    /// The counts so far.
    pub counts: MotCounts,
    #[serde(skip)]
    objects: BTreeMap<u32, ObjectState>,
}

impl MotAccumulator {
    /// An empty accumulator.
    pub fn new() -> Self {
        Self::default()
    }

    /// Matches one frame and adds its events; returns each object's event (in the order
    /// of `frame.objects`) and, per hypothesis, the object it was matched to.
    pub fn update(&mut self, frame: &MotFrame) -> (Vec<MotEvent>, Vec<Option<u32>>) {
        let rows = frame.objects.len();
        let cols = frame.hypotheses.len();
        let mut events = vec![MotEvent::Miss; rows];
        let mut taken: Vec<Option<u32>> = vec![None; cols];
        let mut object_taken = vec![false; rows];
        let mut distance_sum = 0.0;

        // 1. Last correspondences that are still within the gate.
        for (i, object) in frame.objects.iter().enumerate() {
            let Some(previous) = self.objects.get(object).and_then(|s| s.last_hypothesis) else {
                continue;
            };
            let Some(j) = frame
                .hypotheses
                .iter()
                .zip(&taken)
                .position(|(h, t)| *h == previous && t.is_none())
            else {
                continue;
            };
            if let Some(d) = frame.distance(i, j) {
                if let (Some(t), Some(o), Some(e)) =
                    (taken.get_mut(j), object_taken.get_mut(i), events.get_mut(i))
                {
                    *t = Some(*object);
                    *o = true;
                    *e = MotEvent::Match;
                }
                distance_sum += d;
            }
        }

        // 2. The Hungarian method on the rest.
        let mut costs = vec![None; rows * cols];
        for (i, row_taken) in object_taken.iter().enumerate() {
            if *row_taken {
                continue;
            }
            for (j, col_taken) in taken.iter().enumerate() {
                if col_taken.is_none()
                    && let Some(cost) = costs.get_mut(i * cols + j)
                {
                    *cost = frame.distance(i, j);
                }
            }
        }
        let assignment = detector::assignment::min_cost_assignment(&costs, rows, cols);
        for (i, j) in assignment.iter().enumerate() {
            let Some(j) = *j else { continue };
            let (Some(object), Some(hypothesis), Some(d)) = (
                frame.objects.get(i),
                frame.hypotheses.get(j),
                frame.distance(i, j),
            ) else {
                continue;
            };
            let switch = self
                .objects
                .get(object)
                .and_then(|s| s.last_hypothesis)
                .is_some_and(|last| last != *hypothesis);
            if let (Some(t), Some(e)) = (taken.get_mut(j), events.get_mut(i)) {
                *t = Some(*object);
                *e = if switch {
                    MotEvent::Switch
                } else {
                    MotEvent::Match
                };
            }
            distance_sum += d;
        }

        // 3–4. Misses and false positives; the objects' states.
        let c = &mut self.counts;
        c.frames += 1;
        c.object_frames += rows as u64;
        c.hypotheses += cols as u64;
        c.distance_sum += distance_sum;
        c.false_positives += taken.iter().filter(|t| t.is_none()).count() as u64;
        for (object, event) in frame.objects.iter().zip(&events) {
            let state = self.objects.entry(*object).or_default();
            match event {
                MotEvent::Match | MotEvent::Switch => {
                    if *event == MotEvent::Match {
                        c.matches += 1;
                    } else {
                        c.switches += 1;
                    }
                    if state.gap {
                        c.fragmentations += 1;
                    }
                    state.gap = false;
                    state.tracked = true;
                    if let Some(j) = taken.iter().position(|t| *t == Some(*object)) {
                        state.last_hypothesis = frame.hypotheses.get(j).copied();
                    }
                }
                MotEvent::Miss => {
                    c.misses += 1;
                    if state.tracked {
                        state.gap = true;
                    }
                    state.tracked = false;
                }
            }
        }
        (events, taken)
    }
}

/// The `mot` part of a report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MotReport {
    /// 1 − (misses + switches + false positives) / object-frames (`null` without objects).
    pub mota: Option<f64>,
    /// Mean distance of the correspondences, metres (`null` without any).
    pub motp: Option<f64>,
    /// The counts.
    #[serde(flatten)]
    pub counts: MotCounts,
}

impl From<&MotCounts> for MotReport {
    fn from(c: &MotCounts) -> Self {
        MotReport {
            mota: c.mota(),
            motp: c.motp(),
            counts: *c,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(objects: &[(u32, f64)], hypotheses: &[(u64, f64)]) -> MotFrame {
        let o: Vec<(u32, [f64; 2])> = objects.iter().map(|(id, x)| (*id, [*x, 0.0])).collect();
        let h: Vec<(u64, [f64; 2])> = hypotheses.iter().map(|(id, x)| (*id, [*x, 0.0])).collect();
        MotFrame::new(&o, &h, 2.0)
    }

    #[test]
    fn a_hand_built_sequence_has_its_closed_form_figures() {
        // Objects 1 (near x = 0) and 2 (near x = 10) over six frames; tracks 10, 11, 12, 13.
        let frames = [
            // 0: both matched, 10 → 1 (0.5 m), 11 → 2 (0.5 m).
            frame(&[(1, 0.0), (2, 10.0)], &[(10, 0.5), (11, 10.5)]),
            // 1: 1 missed (no hypothesis near), 11 → 2 (0.25 m); 12 far from everything: FP.
            frame(&[(1, 0.0), (2, 10.0)], &[(11, 10.25), (12, 50.0)]),
            // 2: 1 tracked again by 10 (1 m): fragmentation; 2 taken by 13 (1.5 m): switch.
            frame(&[(1, 0.0), (2, 10.0)], &[(10, 1.0), (13, 11.5)]),
            // 3: 2 nearer to 11 (0.5 m) than to 13 (1 m), but 13 is its last: kept (match).
            frame(&[(1, 0.0), (2, 10.0)], &[(10, 0.0), (11, 10.5), (13, 11.0)]),
            // 4: 1 missed (its track is 3 m away: beyond the gate, FP); 2 by 13 (0 m).
            frame(&[(1, 0.0), (2, 10.0)], &[(10, 3.0), (13, 10.0)]),
            // 5: object 1 gone; 2 missed.
            frame(&[(2, 10.0)], &[]),
        ];
        let mut acc = MotAccumulator::new();
        let mut all = Vec::new();
        for f in &frames {
            all.push(acc.update(f).0);
        }
        use MotEvent::*;
        assert_eq!(
            all,
            vec![
                vec![Match, Match],
                vec![Miss, Match],
                vec![Match, Switch],
                vec![Match, Match],
                vec![Miss, Match],
                vec![Miss],
            ]
        );
        let c = acc.counts;
        assert_eq!(c.frames, 6);
        assert_eq!(c.object_frames, 11);
        assert_eq!(c.hypotheses, 11);
        assert_eq!(c.matches, 7);
        assert_eq!(c.switches, 1);
        assert_eq!(c.misses, 3);
        // Frame 1: track 12; frame 3: track 11; frame 4: track 10.
        assert_eq!(c.false_positives, 3);
        // Object 1: tracked, missed, tracked (one); missed at the end (none). Object 2:
        // missed only at the end (none).
        assert_eq!(c.fragmentations, 1);
        // MOTA = 1 − (3 + 1 + 3) / 11 = 4 / 11.
        assert_eq!(c.mota(), Some(1.0 - 7.0 / 11.0));
        // MOTP = (0.5 + 0.5 + 0.25 + 1 + 1.5 + 0 + 1 + 0) / 8 = 4.75 / 8.
        let motp = c.motp().unwrap_or(f64::NAN);
        assert!((motp - 4.75 / 8.0).abs() < 1e-12, "{motp}");
    }

    #[test]
    fn a_lost_correspondence_is_restored_after_a_gap_without_a_switch() {
        // motmetrics 1.4.0 keeps an object's last hypothesis across frames it is missed in.
        let mut acc = MotAccumulator::new();
        acc.update(&frame(&[(1, 0.0)], &[(7, 0.1)]));
        acc.update(&frame(&[(1, 0.0)], &[]));
        acc.update(&frame(&[], &[(7, 0.0)]));
        let (events, _) = acc.update(&frame(&[(1, 0.0)], &[(8, 0.0), (7, 1.0)]));
        assert_eq!(events, vec![MotEvent::Match]);
        let c = acc.counts;
        assert_eq!((c.matches, c.switches, c.misses), (2, 0, 1));
        assert_eq!((c.false_positives, c.fragmentations), (2, 1));
    }

    #[test]
    fn the_assignment_prefers_more_pairs_then_less_distance() {
        // Greedy would give 1 → 10 (0.1 m) and leave 2 unmatched; the optimum pairs both.
        let mut acc = MotAccumulator::new();
        let (events, taken) = acc.update(&frame(&[(1, 0.0), (2, 1.5)], &[(10, 0.1), (11, -1.0)]));
        assert_eq!(events, vec![MotEvent::Match, MotEvent::Match]);
        assert_eq!(taken, vec![Some(2), Some(1)]);
        assert_eq!(acc.counts.distance_sum, 1.4 + 1.0);
    }

    #[test]
    fn empty_runs_have_undefined_rates() {
        let c = MotCounts::default();
        assert_eq!((c.mota(), c.motp()), (None, None));
        let f = MotFrame::new(
            &[(3, [0.0, 0.0]), (3, [1.0, 0.0])],
            &[(1, [f64::NAN, 0.0])],
            2.0,
        );
        assert_eq!(f.objects, vec![3]);
        assert_eq!(f.distances, vec![vec![None]]);
    }
}
