//! Object-level scoring of the detector against the simulator's labels, as in the paper's
//! Section IV (Table I, Fig. 3). The rules are documented for people in `docs/scoring.md`;
//! in short, per frame:
//!
//! - a **ground-truth moving object** is an agent whose speed is at or above the moving
//!   threshold and that at least [`ScoringConfig::min_beams`] beams of the frame hit; agents
//!   slower than that but faster than [`ScoringConfig::static_speed`] (and moving agents hit
//!   by too few beams) are *don't care*;
//! - a cluster's **identity** is the majority instance of its points, each point labelled
//!   by the scan it came from (clusters of merged buffers mix scans);
//! - **TP**: a moving object matched by a dynamic cluster (each object at most once);
//!   **FN**: a moving object with none; **FP**: a dynamic cluster whose identity is static
//!   (building, furniture, parked or stopped agent) or no object; **TN**: a cluster whose
//!   identity is static and that the detector classified static. Clusters without a
//!   correspondence (label unknown) were not classified: they count neither as TN nor FP.

use std::collections::{BTreeMap, VecDeque};

use detector::{Cluster, FrameResult, Label};
use serde::{Deserialize, Serialize};
use sim::ScanTruth;
use sim::truth::Class;

use crate::mot::{self, MotAccumulator, MotFrame};
use crate::roc::{self, RocAccumulator};

/// Settings of the scoring.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScoringConfig {
    /// A moving agent counts as a ground-truth moving object when at least this many beams
    /// of the frame hit it.
    pub min_beams: u32,
    /// Agents at or above this speed (m/s) but below the moving threshold are "don't care";
    /// below it they are static.
    pub static_speed: f64,
    /// Upper edges of the range bands, metres (the last band is open).
    pub range_bands: Vec<f64>,
    /// CLEAR MOT gate, metres: a ground-truth moving object and a track farther apart
    /// than this cannot be matched ([`crate::mot`]). The default, 3 m, is above half a
    /// car's length: a car seen end-on shows only its front or rear, whose points' mean
    /// (the track's position) lies about 2.3 m from the car's centre.
    pub mot_gate: f64,
}

impl Default for ScoringConfig {
    fn default() -> Self {
        Self {
            min_beams: 3,
            static_speed: 0.1,
            range_bands: vec![10.0, 20.0, 40.0],
            mot_gate: 3.0,
        }
    }
}

/// The two classification schemes compared by the paper.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Scheme {
    /// NIS chi-square gate (eq. 3).
    Probabilistic,
    /// Centroid displacement threshold.
    Deterministic,
}

/// Confusion counts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Counts {
    /// True positives.
    pub tp: u64,
    /// False negatives.
    #[serde(rename = "fn")]
    pub fn_: u64,
    /// False positives.
    pub fp: u64,
    /// True negatives.
    pub tn: u64,
}

fn ratio(a: u64, b: u64) -> Option<f64> {
    (b > 0).then(|| a as f64 / b as f64)
}

impl Counts {
    /// TP / (TP + FN); undefined without moving objects.
    pub fn tpr(&self) -> Option<f64> {
        ratio(self.tp, self.tp + self.fn_)
    }
    /// 1 − TPR.
    pub fn fnr(&self) -> Option<f64> {
        ratio(self.fn_, self.tp + self.fn_)
    }
    /// FP / (FP + TN): over static clusters.
    pub fn fpr(&self) -> Option<f64> {
        ratio(self.fp, self.fp + self.tn)
    }
    /// TP / (TP + FP): over detections.
    pub fn precision(&self) -> Option<f64> {
        ratio(self.tp, self.tp + self.fp)
    }
    /// FP / (TP + FP) = 1 − precision: the false positive rate over detections.
    pub fn fdr(&self) -> Option<f64> {
        ratio(self.fp, self.tp + self.fp)
    }
    /// Adds another set of counts.
    pub fn add(&mut self, o: &Counts) {
        self.tp += o.tp;
        self.fn_ += o.fn_;
        self.fp += o.fp;
        self.tn += o.tn;
    }
}

/// What scoring made of one cluster under one scheme.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Dynamic, on a ground-truth moving object.
    TruePositive,
    /// Dynamic, on a static object or on nothing.
    FalsePositive,
    /// Static, on a static object.
    TrueNegative,
    /// Static (or unknown) on a ground-truth moving object that no other cluster detected.
    Missed,
    /// Not counted: unknown label on a static object, a don't-care object, or a second
    /// dynamic cluster on an object already matched.
    Ignored,
}

/// What a cluster is, according to the labels of its points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Identity {
    /// Majority instance (0 = no object).
    pub instance: u32,
    /// Its class.
    pub class: Class,
    /// Its status in the current frame.
    pub status: Status,
}

/// Status of an instance in the current frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// A ground-truth moving object.
    Moving,
    /// Neither moving nor static enough to count.
    DontCare,
    /// Static structure, a parked vehicle, a stopped agent, or nothing.
    Static,
}

/// The scoring of one frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrameScore {
    /// Identity of each cluster (same order as the result's clusters).
    pub identities: Vec<Identity>,
    /// Outcome of each cluster, probabilistic scheme.
    pub outcomes_probabilistic: Vec<Outcome>,
    /// Outcome of each cluster, deterministic scheme.
    pub outcomes_deterministic: Vec<Outcome>,
    /// Ground-truth moving objects missed by the probabilistic scheme.
    pub missed_probabilistic: Vec<u32>,
    /// Ground-truth moving objects missed by the deterministic scheme.
    pub missed_deterministic: Vec<u32>,
    /// Counts of this frame, probabilistic scheme.
    pub probabilistic: Counts,
    /// Counts of this frame, deterministic scheme.
    pub deterministic: Counts,
    /// Number of ground-truth moving objects in the frame.
    pub moving_objects: u32,
    /// The frame's CLEAR MOT input (ground-truth moving objects, confirmed dynamic
    /// tracks, their distances), when the scorer computes CLEAR MOT ([`Scorer::with_mot`]).
    pub mot: Option<MotFrame>,
}

impl Default for Identity {
    fn default() -> Self {
        Identity {
            instance: 0,
            class: Class::None,
            status: Status::Static,
        }
    }
}

/// Confusion counts broken down overall, per class and per range band.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Tally {
    /// All objects and clusters.
    pub overall: Counts,
    /// By class name (of the moving object for TP/FN, of the cluster's identity for FP/TN).
    pub per_class: BTreeMap<String, Counts>,
    /// By range band (index into the configured bands; the last is open).
    pub per_band: Vec<Counts>,
}

impl Tally {
    fn new(bands: usize) -> Self {
        Self {
            overall: Counts::default(),
            per_class: BTreeMap::new(),
            per_band: vec![Counts::default(); bands + 1],
        }
    }

    fn record(&mut self, class: Class, band: usize, f: impl Fn(&mut Counts)) {
        f(&mut self.overall);
        f(self.per_class.entry(class.name().to_string()).or_default());
        if let Some(c) = self.per_band.get_mut(band) {
            f(c);
        }
    }

    /// Adds another tally with the same bands.
    pub fn merge(&mut self, o: &Tally) {
        self.overall.add(&o.overall);
        for (k, v) in &o.per_class {
            self.per_class.entry(k.clone()).or_default().add(v);
        }
        for (a, b) in self.per_band.iter_mut().zip(&o.per_band) {
            a.add(b);
        }
    }
}

/// Everything accumulated for one scheme.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SchemeScore {
    /// Counts at the detector's working point (its labels, occlusion checking as configured).
    pub tally: Tally,
    /// ROC without occlusion checking (the paper's Fig. 3).
    pub roc: RocAccumulator,
    /// ROC with occlusion checking applied at its threshold.
    pub roc_occlusion: RocAccumulator,
    /// ROC of the gate alone, without occlusion checking: positives are only the moving
    /// objects that at least one associated cluster represents (the gate cannot decide
    /// on the others), negatives as in `roc`.
    pub roc_associated: RocAccumulator,
}

impl SchemeScore {
    fn new(bands: usize, grid: Vec<f64>) -> Self {
        Self {
            tally: Tally::new(bands),
            roc: RocAccumulator::new(grid.clone()),
            roc_occlusion: RocAccumulator::new(grid.clone()),
            roc_associated: RocAccumulator::new(grid),
        }
    }

    /// Adds another scheme score over the same grids.
    pub fn merge(&mut self, o: &SchemeScore) {
        self.tally.merge(&o.tally);
        self.roc.merge(&o.roc);
        self.roc_occlusion.merge(&o.roc_occlusion);
        self.roc_associated.merge(&o.roc_associated);
    }
}

/// Per-beam labels of one past scan, kept to label the points of merged buffers.
#[derive(Clone, Debug, Default)]
struct BeamLabels {
    instance: Vec<u32>,
    class: Vec<u8>,
}

/// How many past scans' labels are kept (bounds the buffer ages that can be scored).
pub const LABEL_HISTORY: usize = 32;

/// Accumulates the scores of a run, frame by frame, in bounded memory. Serialised without
/// the per-run state between frames (the labels of past scans), as a finished run's
/// scores to merge with others ([`Scorer::merge`]).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Scorer {
    config: ScoringConfig,
    occlusion_threshold: Option<f64>,
    /// Whether the probabilistic labels are demoted by occlusion (the paper's gate); the
    /// tracker's decisions are not.
    probabilistic_occlusion: bool,
    #[serde(skip)]
    history: VecDeque<BeamLabels>,
    /// Probabilistic scheme.
    pub probabilistic: SchemeScore,
    /// Deterministic scheme.
    pub deterministic: SchemeScore,
    /// Frames scored.
    pub frames: u64,
    /// Ground-truth moving object-frames.
    pub moving_objects: u64,
    /// CLEAR MOT of the tracks (`None` unless asked for with [`Scorer::with_mot`]).
    pub mot: Option<MotAccumulator>,
}

/// Per-instance facts of the current frame.
#[derive(Clone, Copy, Debug)]
struct ObjectFacts {
    class: Class,
    status: Status,
    range: f64,
    /// `sensor_from_object` translation, metres.
    position: [f64; 2],
}

impl Scorer {
    /// A scorer. `occlusion_threshold` is the detector's demotion threshold on
    /// `p_occluded` (None when occlusion checking is off); `nis_working` and
    /// `distance_working` are the working-point thresholds, added to the ROC grids.
    pub fn new(
        config: ScoringConfig,
        occlusion_threshold: Option<f64>,
        nis_working: f64,
        distance_working: f64,
    ) -> Self {
        let bands = config.range_bands.len();
        Self {
            occlusion_threshold,
            probabilistic_occlusion: true,
            history: VecDeque::with_capacity(LABEL_HISTORY),
            probabilistic: SchemeScore::new(bands, roc::nis_grid(&[nis_working])),
            deterministic: SchemeScore::new(bands, roc::distance_grid(&[distance_working])),
            frames: 0,
            moving_objects: 0,
            mot: None,
            config,
        }
    }

    /// The same scorer for a detector whose probabilistic labels do not use the
    /// occlusion demotion (the tracker's): its `roc_occlusion` then equals its `roc`, and
    /// the curve at the working point still equals its labels.
    pub fn probabilistic_without_occlusion(mut self) -> Self {
        self.probabilistic_occlusion = false;
        self
    }

    /// The same scorer, also computing the CLEAR MOT metrics of the detector's tracks
    /// ([`crate::mot`]; for detectors with tracking).
    pub fn with_mot(mut self) -> Self {
        self.mot = Some(MotAccumulator::new());
        self
    }

    /// The settings.
    pub fn config(&self) -> &ScoringConfig {
        &self.config
    }

    fn band(&self, range: f64) -> usize {
        self.config.range_bands.partition_point(|b| *b <= range)
    }

    fn demoted(&self, c: &Cluster) -> bool {
        match (self.occlusion_threshold, c.p_occluded) {
            (Some(t), Some(p)) => p > t,
            _ => false,
        }
    }

    /// Identity of a cluster: majority instance of its points, ties to the smaller id.
    fn identity(&self, cluster: &Cluster, facts: &BTreeMap<u32, ObjectFacts>) -> Identity {
        let mut votes: BTreeMap<u32, (u32, u8)> = BTreeMap::new();
        for p in &cluster.points {
            let Some(labels) = self.history.get(usize::from(p.age)) else {
                continue;
            };
            let b = p.beam as usize;
            if let (Some(&inst), Some(&class)) = (labels.instance.get(b), labels.class.get(b)) {
                let e = votes.entry(inst).or_insert((0, class));
                e.0 += 1;
            }
        }
        let Some((&instance, &(_, class_id))) = votes
            .iter()
            .max_by(|a, b| a.1.0.cmp(&b.1.0).then(b.0.cmp(a.0)))
        else {
            return Identity::default();
        };
        match facts.get(&instance) {
            Some(f) => Identity {
                instance,
                class: f.class,
                status: f.status,
            },
            None => Identity {
                instance,
                class: Class::from_id(class_id).unwrap_or(Class::None),
                status: Status::Static,
            },
        }
    }

    /// Scores one frame: the simulator's truth for the scan and the detector's result.
    pub fn score_frame(&mut self, truth: &ScanTruth, result: &FrameResult) -> FrameScore {
        // Labels of this scan become age 0.
        if self.history.len() == LABEL_HISTORY {
            self.history.pop_back();
        }
        self.history.push_front(BeamLabels {
            instance: truth.beams.instance_id.clone(),
            class: truth.beams.class_id.clone(),
        });
        self.frames += 1;

        let mut facts: BTreeMap<u32, ObjectFacts> = BTreeMap::new();
        for o in &truth.objects {
            let status = if o.moving && o.beams >= self.config.min_beams {
                Status::Moving
            } else if o.moving || o.speed >= self.config.static_speed {
                Status::DontCare
            } else {
                Status::Static
            };
            let range = o.pose_in_sensor.x.hypot(o.pose_in_sensor.y);
            facts.insert(
                o.instance_id,
                ObjectFacts {
                    class: o.class,
                    status,
                    range,
                    position: [o.pose_in_sensor.x, o.pose_in_sensor.y],
                },
            );
        }
        let identities: Vec<Identity> = result
            .clusters
            .iter()
            .map(|c| self.identity(c, &facts))
            .collect();
        let moving: Vec<(u32, ObjectFacts)> = facts
            .iter()
            .filter(|(_, f)| f.status == Status::Moving)
            .map(|(i, f)| (*i, *f))
            .collect();
        self.moving_objects += moving.len() as u64;

        let mot = self.mot.as_mut().map(|acc| {
            let objects: Vec<(u32, [f64; 2])> =
                moving.iter().map(|(i, f)| (*i, f.position)).collect();
            let hypotheses = mot::hypotheses(result, |index| {
                identities
                    .get(index)
                    .is_some_and(|identity| identity.status == Status::DontCare)
            });
            let input = MotFrame::new(&objects, &hypotheses, self.config.mot_gate);
            acc.update(&input);
            input
        });
        let mut score = FrameScore {
            identities: identities.clone(),
            moving_objects: moving.len() as u32,
            mot,
            ..FrameScore::default()
        };
        for scheme in [Scheme::Probabilistic, Scheme::Deterministic] {
            let (outcomes, missed, counts) =
                self.score_scheme(scheme, result, &identities, &moving);
            match scheme {
                Scheme::Probabilistic => {
                    score.outcomes_probabilistic = outcomes;
                    score.missed_probabilistic = missed;
                    score.probabilistic = counts;
                }
                Scheme::Deterministic => {
                    score.outcomes_deterministic = outcomes;
                    score.missed_deterministic = missed;
                    score.deterministic = counts;
                }
            }
        }
        score
    }

    fn score_scheme(
        &mut self,
        scheme: Scheme,
        result: &FrameResult,
        identities: &[Identity],
        moving: &[(u32, ObjectFacts)],
    ) -> (Vec<Outcome>, Vec<u32>, Counts) {
        let label_of = |c: &Cluster| match scheme {
            Scheme::Probabilistic => c.label,
            Scheme::Deterministic => c.label_deterministic,
        };
        let score_of = |c: &Cluster| match scheme {
            Scheme::Probabilistic => c.score,
            Scheme::Deterministic => c.displacement,
        };
        let mut outcomes = vec![Outcome::Ignored; result.clusters.len()];
        let mut counts = Counts::default();
        let mut matched: BTreeMap<u32, usize> = BTreeMap::new();
        let mut best: BTreeMap<u32, (f64, f64)> = BTreeMap::new();
        let mut negatives: Vec<(f64, f64)> = Vec::new();
        let mut tally_events: Vec<(Class, usize, Outcome)> = Vec::new();

        for (i, (c, id)) in result.clusters.iter().zip(identities).enumerate() {
            let label = label_of(c);
            let raw = score_of(c).unwrap_or(f64::NEG_INFINITY);
            let demotion_applies = scheme == Scheme::Deterministic || self.probabilistic_occlusion;
            let with_occlusion = if demotion_applies && self.demoted(c) {
                f64::NEG_INFINITY
            } else {
                raw
            };
            let range = c.mean[0].hypot(c.mean[1]);
            match id.status {
                Status::Moving => {
                    let e = best
                        .entry(id.instance)
                        .or_insert((f64::NEG_INFINITY, f64::NEG_INFINITY));
                    e.0 = e.0.max(raw);
                    e.1 = e.1.max(with_occlusion);
                    if label == Label::Dynamic && !matched.contains_key(&id.instance) {
                        matched.insert(id.instance, i);
                        if let Some(o) = outcomes.get_mut(i) {
                            *o = Outcome::TruePositive;
                        }
                    }
                }
                Status::DontCare => {}
                Status::Static => {
                    if label != Label::Unknown {
                        negatives.push((raw, with_occlusion));
                    }
                    let outcome = match label {
                        Label::Dynamic => Outcome::FalsePositive,
                        Label::Static => Outcome::TrueNegative,
                        Label::Unknown => Outcome::Ignored,
                    };
                    if outcome != Outcome::Ignored {
                        tally_events.push((id.class, self.band(range), outcome));
                    }
                    if let Some(o) = outcomes.get_mut(i) {
                        *o = outcome;
                    }
                }
            }
        }
        let mut missed = Vec::new();
        for (instance, f) in moving {
            let band = self.band(f.range);
            if matched.contains_key(instance) {
                tally_events.push((f.class, band, Outcome::TruePositive));
            } else {
                missed.push(*instance);
                tally_events.push((f.class, band, Outcome::Missed));
                for (o, id) in outcomes.iter_mut().zip(identities) {
                    if id.instance == *instance {
                        *o = Outcome::Missed;
                    }
                }
            }
        }

        let acc = match scheme {
            Scheme::Probabilistic => &mut self.probabilistic,
            Scheme::Deterministic => &mut self.deterministic,
        };
        for (instance, _) in moving {
            let (raw, occ) = best
                .get(instance)
                .copied()
                .unwrap_or((f64::NEG_INFINITY, f64::NEG_INFINITY));
            acc.roc.add_positive(raw);
            acc.roc_occlusion.add_positive(occ);
            if raw > f64::NEG_INFINITY {
                acc.roc_associated.add_positive(raw);
            }
        }
        for (raw, occ) in negatives {
            acc.roc.add_negative(raw);
            acc.roc_associated.add_negative(raw);
            acc.roc_occlusion.add_negative(occ);
        }
        for (class, band, outcome) in tally_events {
            let f = |c: &mut Counts| match outcome {
                Outcome::TruePositive => c.tp += 1,
                Outcome::Missed => c.fn_ += 1,
                Outcome::FalsePositive => c.fp += 1,
                Outcome::TrueNegative => c.tn += 1,
                Outcome::Ignored => {}
            };
            f(&mut counts);
            acc.tally.record(class, band, f);
        }
        (outcomes, missed, counts)
    }

    /// Adds the scores of another run scored with the same settings (for aggregation over
    /// scenarios and seeds).
    pub fn merge(&mut self, o: &Scorer) {
        self.probabilistic.merge(&o.probabilistic);
        self.deterministic.merge(&o.deterministic);
        self.frames += o.frames;
        self.moving_objects += o.moving_objects;
        // The counts add up; the matching state is per run and does not carry over.
        if let (Some(a), Some(b)) = (self.mot.as_mut(), o.mot.as_ref()) {
            a.counts.add(&b.counts);
        }
    }
}
