//! The pipeline: owns the order of the stages.
//!
//! For each scan k: valid returns and their covariances (eq. 1, [`crate::scan`],
//! [`crate::gaussian`]) → registration against scan k − 1 ([`crate::register`], II-B) →
//! the window of the last m scans merged into frame k ([`crate::integrate`], III-C) →
//! Euclidean clustering ([`crate::segment`], II-A) → cluster Gaussians (eq. 2) → mutual
//! nearest-neighbour correspondence with the window ending at k − p
//! ([`crate::associate`], III-A) → minimum-points filter → NIS gate and deterministic
//! baseline ([`crate::gate`], III-B, eq. 3) → occlusion probability
//! ([`crate::occlude`], III-D, eq. 4–6) → labels.
//!
//! With tracking enabled (the default; off in [`crate::DetectorConfig::paper`]), two more
//! stages follow: the clusters' newest returns go to the tracker in the world frame (the
//! registration chain composed into `world_from_sensor`, [`crate::track`]), and each
//! track's motion score is weighed by free-space evidence ([`crate::freespace`]); the
//! cluster's `score` and `label` then come from its track. The paper's association, NIS
//! and displacement are still computed (the deterministic baseline and the stored scores).
//!
//! Labels (the paper's pipeline): an associated cluster is `Dynamic` when its score exceeds
//! the threshold and it is not explained by occlusion (`p_occluded > occlusion.threshold`,
//! only when occlusion checking is enabled), else `Static`; a cluster without
//! correspondence is `Unknown`.
//! `nis`, `displacement` and `p_occluded` are stored for every associated cluster, so the
//! decision at any other threshold can be recomputed from one pass.

use std::collections::{BTreeMap, BTreeSet};

use nalgebra::Vector2;

use crate::associate::mutual_nearest_neighbours;
use crate::config::InitialGuess;
use crate::freespace::{FreeSpace, ScanRays, weighted_score};
use crate::gate;
use crate::gaussian::{Gaussian2, mixture_moments, return_covariance};
use crate::integrate::{BufferedScan, MergedPoints, ScanBuffer, WindowClusters, structure_size};
use crate::occlude::pair_occlusion_probabilities;
use crate::register::{ReferenceScan, Sequence, register_with_hold_voting};
use crate::result::{Association, Cluster, Label, Registration, TrackState};
use crate::scan::{Pose2, ScanReturn};
use crate::segment::{Breakpoint, adaptive_clusters, euclidean_clusters};
use crate::track::{Observation, ScanVisibility, Tracker};
use crate::{DetectorConfig, FrameResult, Scan};

/// The motion detector: feed it scans in time order.
pub struct Detector {
    config: DetectorConfig,
    buffer: ScanBuffer,
    frame: u64,
    prior_error: PriorError,
    /// The current scan's pose in the world frame (the first scan's sensor frame), by
    /// composing the registration chain.
    world_from_sensor: Pose2,
    tracker: Tracker,
    free_space: FreeSpace,
    /// Whether the last registration failed (with failure detection enabled): the next
    /// one then starts without a velocity prior (global alignment).
    lost: bool,
    /// The last motion registered from a trusted prior (kept through a failure).
    last_good_motion: Option<Pose2>,
    /// Moving average of the fine vote's correction without the prior minus the one with
    /// it, metres ([`crate::config::ConsensusConfig::fine_prior_max_disagreement`]).
    prior_disagreement: [f64; 2],
    /// The scan the next one is registered against ([`crate::config::KeyframeConfig`]).
    keyframe: Option<Keyframe>,
    /// The previous scan's stamp (for de-skewing), seconds.
    last_stamp: Option<f64>,
}

/// Per-beam de-skewing: a scanner sweeps its beams one after the other while it moves, so
/// each return is expressed in the sensor frame at its own beam's time. Returns are moved
/// into the frame of the scan's first beam (its stamp), assuming the motion `motion`
/// (`previous_from_current` over `period` seconds) spread evenly over time: beam i, taken
/// `i·time_increment` after the first, sits at the fraction `f = i·time_increment / period`
/// of that motion, `first_from_beam = (f·x, f·y, f·θ)`. Nothing changes without a positive,
/// finite period and time increment.
fn deskew(returns: &mut [ScanReturn], scan: &Scan, period: f64, motion: &Pose2) {
    let increment = scan.time_increment;
    let usable = period.is_finite()
        && period > 0.0
        && increment.is_finite()
        && increment > 0.0
        && motion.is_finite();
    if !usable || *motion == Pose2::IDENTITY {
        return;
    }
    for r in returns {
        let fraction = f64::from(r.beam) * increment / period;
        let first_from_beam = Pose2::new(
            fraction * motion.x,
            fraction * motion.y,
            fraction * motion.theta,
        );
        r.point_in_sensor = first_from_beam.transform_point(r.point_in_sensor);
    }
}

/// The registration reference: a recent scan prepared for matching, and where the previous
/// scan is relative to it.
struct Keyframe {
    reference: ReferenceScan,
    /// The previous scan's pose in the keyframe's sensor frame (identity when the previous
    /// scan is the keyframe).
    keyframe_from_previous: Pose2,
    /// Scans registered against it so far.
    scans: u32,
}

/// Weight of the newest registration in [`Detector`]'s moving average of the fine vote's
/// disagreements with the prior (about the last ten scans).
const PRIOR_DISAGREEMENT_RATE: f64 = 0.1;

/// Running RMS of how far registration moved away from its initial guess (translation plus
/// rotation times a 10 m lever arm): the expected error of the next guess, after the
/// adaptive threshold of KISS-ICP (Vizzo et al., 2023).
#[derive(Clone, Copy, Debug, Default)]
struct PriorError {
    sum_sq: f64,
    count: u32,
}

impl PriorError {
    /// Lever arm converting a rotation error into metres.
    const LEVER_ARM: f64 = 10.0;

    fn record(&mut self, guess: &Pose2, estimate: &Pose2) {
        let deviation = Pose2::relative(guess, estimate);
        let error = deviation.translation_norm() + deviation.theta.abs() * Self::LEVER_ARM;
        if error.is_finite() {
            self.sum_sq += error * error;
            self.count = self.count.saturating_add(1);
        }
    }

    /// Three RMS deviations; `+inf` (unknown) before any registration.
    fn spread(&self) -> f64 {
        if self.count == 0 {
            f64::INFINITY
        } else {
            3.0 * (self.sum_sq / f64::from(self.count)).sqrt()
        }
    }
}

impl Detector {
    /// A detector with the given configuration (not validated: see [`Detector::try_new`];
    /// out-of-range values never panic, they only give poor results).
    pub fn new(config: DetectorConfig) -> Detector {
        let buffer = ScanBuffer::new(
            config.integration.buffer_size,
            config.integration.separation,
        );
        Detector {
            tracker: Tracker::new(config.tracking.clone()),
            config,
            buffer,
            frame: 0,
            prior_error: PriorError::default(),
            world_from_sensor: Pose2::IDENTITY,
            free_space: FreeSpace::default(),
            lost: false,
            last_good_motion: None,
            prior_disagreement: [0.0, 0.0],
            keyframe: None,
            last_stamp: None,
        }
    }

    /// A detector with a validated configuration.
    pub fn try_new(config: DetectorConfig) -> Result<Detector, crate::config::ConfigError> {
        config.validate()?;
        Ok(Detector::new(config))
    }

    /// The configuration in use.
    pub fn config(&self) -> &DetectorConfig {
        &self.config
    }

    /// Forgets all buffered scans (the next scan is treated as the first).
    pub fn reset(&mut self) {
        self.buffer = ScanBuffer::new(
            self.config.integration.buffer_size,
            self.config.integration.separation,
        );
        self.frame = 0;
        self.prior_error = PriorError::default();
        self.world_from_sensor = Pose2::IDENTITY;
        self.tracker.reset();
        self.free_space.reset();
        self.lost = false;
        self.last_good_motion = None;
        self.prior_disagreement = [0.0, 0.0];
        self.keyframe = None;
        self.last_stamp = None;
    }

    /// Processes the next scan and returns the frame's result.
    pub fn process(&mut self, scan: &Scan) -> FrameResult {
        let config = &self.config;
        let frame = self.frame;
        self.frame = self.frame.wrapping_add(1);

        // Valid returns and their eq. 1 covariances, in this scan's sensor frame.
        let mut returns = scan.returns();
        // Mixed pixels at depth edges ([`crate::mixed`]) are registered (ICP's outlier gate
        // copes with them, and on the Radish logs leaving them out costs a few pairs) but
        // not clustered: next to an object they would widen it and move its mean.
        let mixed = crate::mixed::mixed_pixels(&returns, &config.mixed_pixels);
        let odometry = scan.odometry.filter(Pose2::is_finite);
        let previous_stamp = self.last_stamp.replace(scan.stamp);
        if config.registration.deskew
            && !self.lost
            && let (Some(previous), Some(previous_stamp)) = (self.buffer.newest(), previous_stamp)
        {
            let motion = self.initial_guess(previous.odometry, odometry);
            deskew(&mut returns, scan, scan.stamp - previous_stamp, &motion);
        }
        let points: Vec<[f64; 2]> = returns.iter().map(|r| r.point_in_sensor).collect();
        let clustered = || {
            returns
                .iter()
                .zip(&mixed)
                .filter(|(_, mixed)| !**mixed)
                .map(|(r, _)| r)
        };
        let covs = clustered()
            .map(|r| {
                return_covariance(
                    r.range,
                    r.bearing,
                    config.noise.range_sigma,
                    config.noise.bearing_sigma,
                )
            })
            .collect();

        // Registration against the keyframe (the previous scan unless keyframes are
        // enabled), expressed as the motion since the previous scan.
        let previous_odometry = self.buffer.newest().map(|previous| previous.odometry);
        let (registration, previous_from_current) = match (previous_odometry, &self.keyframe) {
            (Some(previous_odometry), Some(keyframe)) => {
                let mut guess = self.initial_guess(previous_odometry, odometry);
                let mut spread = match config.registration.initial_guess {
                    InitialGuess::Identity => f64::INFINITY,
                    _ => self.prior_error.spread(),
                };
                // After a failure the velocity prior is reset: re-acquire without a prior
                // (odometry, independent of the estimates, stays the search centre).
                if self.lost {
                    spread = f64::INFINITY;
                    if config.registration.initial_guess == InitialGuess::ConstantVelocity
                        || odometry.is_none()
                        || previous_odometry.is_none()
                    {
                        guess = Pose2::IDENTITY;
                    }
                }
                // Composition rounds: the previous scan as the keyframe is the exact
                // consecutive registration.
                let keyframe_from_previous = (keyframe.keyframe_from_previous != Pose2::IDENTITY)
                    .then_some(keyframe.keyframe_from_previous);
                let initial = keyframe_from_previous.map_or(guess, |k| k.compose(&guess));
                // Along directions too few objects constrain, the registration keeps the
                // trusted guess, or without one (a re-acquisition) the last motion
                // registered from a trusted prior: a corridor says nothing of the speed
                // along it.
                let hold = if spread.is_finite() {
                    Some(initial)
                } else {
                    self.last_good_motion
                        .map(|m| keyframe_from_previous.map_or(m, |k| k.compose(&m)))
                };
                let voted = register_with_hold_voting(
                    &keyframe.reference,
                    &points,
                    initial,
                    spread,
                    hold,
                    Sequence {
                        prior_votes: self.prior_disagreement[0].hypot(self.prior_disagreement[1])
                            <= config.registration.consensus.fine_prior_max_disagreement,
                        start_up: hold.is_none(),
                    },
                    &config.registration,
                );
                if let Some((_, disagreement)) = voted {
                    for (average, value) in self.prior_disagreement.iter_mut().zip(disagreement) {
                        *average = (1.0 - PRIOR_DISAGREEMENT_RATE) * *average
                            + PRIOR_DISAGREEMENT_RATE * value;
                    }
                }
                let registration =
                    voted
                        .map(|(registration, _)| registration)
                        .map(|mut registration| {
                            // keyframe_from_current → previous_from_current.
                            if let Some(k) = keyframe_from_previous {
                                registration.previous_from_current =
                                    k.inverse().compose(&registration.previous_from_current);
                            }
                            registration
                        });
                let motion = registration.map_or(guess, |r| r.previous_from_current);
                // Only guesses that predicted something count: the very first registration
                // starts from nothing (identity) and says nothing about the prediction error.
                let predicted = self.buffer.last_motion().is_some()
                    || config.registration.initial_guess == InitialGuess::Odometry;
                if predicted && !self.lost && registration.is_some_and(|r| r.converged) {
                    self.prior_error.record(&guess, &motion);
                    self.last_good_motion = Some(motion);
                }
                if config.registration.failure.enabled {
                    self.lost = !registration.is_some_and(|r| r.converged);
                    if self.lost {
                        self.prior_error = PriorError::default();
                    }
                }
                (registration, motion)
            }
            _ => (None, Pose2::IDENTITY),
        };
        if frame > 0 {
            self.world_from_sensor = self.world_from_sensor.compose(&previous_from_current);
        }
        self.buffer.push(
            BufferedScan {
                beams: clustered().map(|r| r.beam).collect(),
                points_in_sensor: clustered()
                    .map(|r| Vector2::new(r.point_in_sensor[0], r.point_in_sensor[1]))
                    .collect(),
                covs_in_sensor: covs,
                odometry,
            },
            previous_from_current,
        );

        // The current window: merge, cluster, eq. 2.
        let merged = self.buffer.merged();
        let members = match config.segmentation.breakpoint_incidence {
            None => euclidean_clusters(
                &merged.points,
                &merged.refs,
                config.segmentation.distance_threshold,
            ),
            Some(incidence) => adaptive_clusters(
                &merged.points,
                &merged.refs,
                &Breakpoint {
                    floor: config.segmentation.distance_threshold,
                    angle_increment: scan.angle_increment,
                    incidence,
                    range_sigma: config.noise.range_sigma,
                },
            ),
        };
        let mut clusters = Vec::with_capacity(members.len());
        let mut window = WindowClusters::default();
        for indices in &members {
            let moments: Vec<_> = indices
                .iter()
                .filter_map(|&i| {
                    let point = merged.points.get(i)?;
                    Some((Vector2::new(point[0], point[1]), *merged.covs.get(i)?))
                })
                .collect();
            let Some(gaussian) = mixture_moments(&moments) else {
                continue;
            };
            let points: Vec<_> = indices
                .iter()
                .filter_map(|&i| merged.refs.get(i).copied())
                .collect();
            window.sizes.push(structure_size(&points));
            clusters.push(Cluster {
                mean: gaussian.mean_array(),
                cov: gaussian.cov_array(),
                points,
                label: Label::Unknown,
                label_deterministic: Label::Unknown,
                score: None,
                nis: None,
                displacement: None,
                p_occluded: None,
                track: None,
            });
            window.gaussians.push(gaussian);
        }
        // Correspondence with the window ending p scans earlier.
        let mut associations = Vec::new();
        if let Some((earlier, earlier_sensor)) = self.buffer.earlier_window_before_push() {
            associations = self.classify(
                &mut clusters,
                &window.gaussians,
                &window.sizes,
                &earlier,
                earlier_sensor,
                frame,
            );
        }
        self.buffer.push_window(window);
        if self.config.tracking.enabled {
            self.track(scan, &merged, &members, &mut clusters);
        }
        self.advance_keyframe(
            &returns,
            &clusters,
            registration.as_ref(),
            previous_from_current,
        );
        FrameResult {
            stamp: scan.stamp,
            registration,
            clusters,
            associations,
        }
    }

    /// Keeps the keyframe, or makes the current scan the next keyframe when the sensor
    /// has moved or turned enough since it, after enough scans, or when registration
    /// failed ([`crate::config::KeyframeConfig`]). A new keyframe leaves out the returns of
    /// the clusters labelled dynamic when moving-object rejection is on.
    fn advance_keyframe(
        &mut self,
        returns: &[ScanReturn],
        clusters: &[Cluster],
        registration: Option<&Registration>,
        previous_from_current: Pose2,
    ) {
        let config = &self.config.registration;
        let keyframes = &config.keyframe;
        if let Some(keyframe) = self.keyframe.as_mut() {
            let keyframe_from_current = keyframe
                .keyframe_from_previous
                .compose(&previous_from_current);
            let keep = registration.is_some_and(|r| r.converged && !r.degenerate)
                && keyframe.scans.saturating_add(1) < keyframes.max_scans
                && keyframe_from_current.translation_norm() < keyframes.distance
                && keyframe_from_current.theta.abs() < keyframes.rotation;
            if keep {
                keyframe.keyframe_from_previous = keyframe_from_current;
                keyframe.scans = keyframe.scans.saturating_add(1);
                return;
            }
        }
        // Moving-object rejection: this scan's returns on clusters labelled dynamic do
        // not serve as a reference.
        let moving_beams: BTreeSet<u32> = if config.exclude_moving {
            clusters
                .iter()
                .filter(|c| {
                    c.label == Label::Dynamic
                        && c.track.is_some_and(|t| {
                            t.velocity[0].hypot(t.velocity[1]) >= config.exclude_min_speed
                        })
                })
                .flat_map(|c| c.points.iter().filter(|p| p.age == 0).map(|p| p.beam))
                .collect()
        } else {
            BTreeSet::new()
        };
        let reference_points: Vec<[f64; 2]> = returns
            .iter()
            .filter(|r| !moving_beams.contains(&r.beam))
            .map(|r| r.point_in_sensor)
            .collect();
        self.keyframe = Some(Keyframe {
            reference: ReferenceScan::new(&reference_points, config),
            keyframe_from_previous: Pose2::IDENTITY,
            scans: 0,
        });
    }

    /// The tracking stage ([`crate::track`]): each cluster's points from the newest scan
    /// become an observation in the world frame (the older scans of the window were
    /// observed before: using them again would count the same returns several times);
    /// the tracker associates, updates and judges motion; a cluster takes its track's
    /// motion score, weighed by the track's free-space evidence ([`crate::freespace`]), as
    /// its score, and is `Dynamic` when that exceeds the motion threshold (`Unknown` while
    /// the track is tentative).
    fn track(
        &mut self,
        scan: &Scan,
        merged: &MergedPoints,
        members: &[Vec<usize>],
        clusters: &mut [Cluster],
    ) {
        let world_from_sensor = self.world_from_sensor;
        let rotation = world_from_sensor.rotation_matrix();
        let mut points_in_world: Vec<Vec<[f64; 2]>> = Vec::with_capacity(members.len());
        let mut gaussians: Vec<Option<Gaussian2>> = Vec::with_capacity(members.len());
        for indices in members {
            let newest: Vec<(Vector2<f64>, nalgebra::Matrix2<f64>)> = indices
                .iter()
                .filter(|&&i| merged.refs.get(i).is_some_and(|r| r.age == 0))
                .filter_map(|&i| {
                    let p = merged.points.get(i)?;
                    let [x, y] = world_from_sensor.transform_point(*p);
                    let cov = merged.covs.get(i)?;
                    Some((Vector2::new(x, y), rotation * cov * rotation.transpose()))
                })
                .collect();
            points_in_world.push(newest.iter().map(|(p, _)| [p.x, p.y]).collect());
            gaussians.push(mixture_moments(&newest));
        }
        // Clusters and observations: `members` and `clusters` are in the same order, one
        // cluster per non-empty member list.
        let mut observation_of_cluster = Vec::with_capacity(clusters.len());
        let mut observations = Vec::with_capacity(clusters.len());
        for (gaussian, points) in gaussians.iter().zip(&points_in_world) {
            let Some(gaussian) = gaussian else {
                observation_of_cluster.push(None);
                continue;
            };
            observation_of_cluster.push(Some(observations.len()));
            observations.push(Observation {
                mean_in_world: gaussian.mean_array(),
                cov_in_world: gaussian.cov_array(),
                points_in_world: points,
                size: points.len(),
            });
        }
        let visibility = ScanVisibility::new(
            scan,
            &world_from_sensor,
            self.config.tracking.visibility_margin,
            self.config.tracking.visibility_beams,
        );
        let reports = self.tracker.update(scan.stamp, &observations, &visibility);
        let sensor_from_world = world_from_sensor.inverse();
        let free_space_config = &self.config.free_space;
        let current_rays = ScanRays::new(scan, &world_from_sensor);
        let threshold = self.tracker.motion_threshold();
        let mut points_by_track = BTreeMap::new();
        for ((cluster, observation), points) in clusters
            .iter_mut()
            .zip(observation_of_cluster)
            .zip(points_in_world)
        {
            let report = observation.and_then(|o| reports.get(o).copied().flatten());
            let Some(report) = report else {
                cluster.score = None;
                cluster.label = Label::Unknown;
                continue;
            };
            cluster.track = Some(TrackState {
                id: report.track_id,
                velocity: sensor_from_world.rotate_vector(report.velocity_in_world),
                velocity_covariance: rotate_covariance(
                    &sensor_from_world,
                    report.velocity_covariance,
                ),
                confirmed: report.confirmed,
            });
            let score = if free_space_config.enabled {
                let fraction = self.free_space.violation_fraction(
                    Some(report.track_id),
                    &points,
                    &current_rays,
                    free_space_config,
                );
                let evidence =
                    self.free_space
                        .update_evidence(report.track_id, fraction, free_space_config);
                weighted_score(report.motion_score, evidence, free_space_config)
            } else {
                report.motion_score
            };
            points_by_track.insert(report.track_id, points);
            if report.confirmed {
                cluster.score = Some(score);
                cluster.label = if score > threshold {
                    Label::Dynamic
                } else {
                    Label::Static
                };
            } else {
                cluster.score = None;
                cluster.label = Label::Unknown;
            }
        }
        if free_space_config.enabled {
            let tracker = &self.tracker;
            self.free_space.finish_frame(
                current_rays,
                points_by_track,
                |id| tracker.track(id).is_some(),
                free_space_config,
            );
        }
    }

    /// The initial guess for registering the new scan against the previous one.
    fn initial_guess(
        &self,
        previous_odometry: Option<Pose2>,
        current_odometry: Option<Pose2>,
    ) -> Pose2 {
        let constant_velocity = || self.buffer.last_motion().unwrap_or(Pose2::IDENTITY);
        match self.config.registration.initial_guess {
            InitialGuess::Identity => Pose2::IDENTITY,
            InitialGuess::ConstantVelocity => constant_velocity(),
            InitialGuess::Odometry => match (previous_odometry, current_odometry) {
                (Some(previous), Some(current)) => Pose2::relative(&previous, &current),
                _ => constant_velocity(),
            },
        }
    }

    /// Associates, gates and occlusion-checks the current clusters against the earlier
    /// window (already in the current frame); fills the clusters' scores and labels.
    fn classify(
        &self,
        clusters: &mut [Cluster],
        current: &[Gaussian2],
        current_sizes: &[usize],
        earlier: &WindowClusters,
        earlier_sensor: [f64; 2],
        frame: u64,
    ) -> Vec<Association> {
        let config = &self.config;
        let current_means: Vec<[f64; 2]> = current.iter().map(Gaussian2::mean_array).collect();
        let earlier_means: Vec<[f64; 2]> = earlier
            .gaussians
            .iter()
            .map(Gaussian2::mean_array)
            .collect();
        let min_points = config.association.min_points;
        // Minimum-points filter after the association (Section III-A).
        let pairs: Vec<(usize, usize)> = mutual_nearest_neighbours(
            &current_means,
            &earlier_means,
            config.association.max_distance,
        )
        .into_iter()
        .filter(|&(c, e)| {
            current_sizes.get(c).is_some_and(|&size| size >= min_points)
                && earlier.sizes.get(e).is_some_and(|&size| size >= min_points)
        })
        .collect();
        let nis_threshold = config.gating.threshold();
        // Each pair's NIS (eq. 2) and displacement, the inputs of the two gates.
        let gated: Vec<Option<(f64, f64)>> = pairs
            .iter()
            .map(|&(c, e)| {
                let (now, before) = (current.get(c)?, earlier.gaussians.get(e)?);
                let innovation = before.mean - now.mean;
                let nis = gate::nis(
                    &innovation,
                    &before.cov,
                    &now.cov,
                    config.gating.covariance_floor,
                );
                Some((nis, innovation.norm()))
            })
            .collect();
        let occlusion: Vec<Option<f64>> = if config.occlusion.enabled {
            // Occlusion only explains apparent motion: unless asked for every pair, only
            // the pairs a gate calls dynamic are evaluated (the labels are the same).
            let evaluated: Vec<usize> =
                (0..pairs.len())
                    .filter(|&index| {
                        config.occlusion.all_pairs
                            || gated.get(index).copied().flatten().is_some_and(
                                |(nis, displacement)| {
                                    gate::is_dynamic_probabilistic(nis, nis_threshold)
                                        || gate::is_dynamic_deterministic(
                                            displacement,
                                            config.deterministic.threshold,
                                        )
                                },
                            )
                    })
                    .collect();
            let evaluated_pairs: Vec<(usize, usize)> = evaluated
                .iter()
                .filter_map(|&index| pairs.get(index).copied())
                .collect();
            // Each pair's value is independent of which other pairs are evaluated (one
            // random stream per frame, view and cluster).
            let values = pair_occlusion_probabilities(
                &evaluated_pairs,
                current,
                &earlier.gaussians,
                earlier_sensor,
                &config.occlusion,
                frame,
            );
            let mut occlusion = vec![None; pairs.len()];
            for (&index, value) in evaluated.iter().zip(values) {
                if let Some(slot) = occlusion.get_mut(index) {
                    *slot = Some(value);
                }
            }
            occlusion
        } else {
            Vec::new()
        };
        let mut associations = Vec::with_capacity(pairs.len());
        for (pair_index, &(c, e)) in pairs.iter().enumerate() {
            let (Some(before), Some(cluster), Some(Some((nis, displacement)))) = (
                earlier.gaussians.get(e),
                clusters.get_mut(c),
                gated.get(pair_index).copied(),
            ) else {
                continue;
            };
            let p_occluded = occlusion.get(pair_index).copied().flatten();
            let explained = p_occluded.is_some_and(|p| p > config.occlusion.threshold);
            let label_of = |moved: bool| {
                if moved && !explained {
                    Label::Dynamic
                } else {
                    Label::Static
                }
            };
            cluster.score = Some(nis);
            cluster.nis = Some(nis);
            cluster.displacement = Some(displacement);
            cluster.p_occluded = p_occluded;
            cluster.label = label_of(gate::is_dynamic_probabilistic(nis, nis_threshold));
            cluster.label_deterministic = label_of(gate::is_dynamic_deterministic(
                displacement,
                config.deterministic.threshold,
            ));
            associations.push(Association {
                current: c,
                previous_mean: before.mean_array(),
                previous_cov: before.cov_array(),
            });
        }
        associations
    }
}

/// `R C Rᵀ` for the rotation of `a_from_b` and a covariance `C` in frame `b`.
fn rotate_covariance(a_from_b: &Pose2, c: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
    let rotation = a_from_b.rotation_matrix();
    let rotated = rotation
        * nalgebra::Matrix2::new(c[0][0], c[0][1], c[1][0], c[1][1])
        * rotation.transpose();
    [
        [rotated[(0, 0)], rotated[(0, 1)]],
        [rotated[(1, 0)], rotated[(1, 1)]],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deskewing_puts_a_swept_wall_back_on_its_line() {
        // The sensor drives at 30 m/s towards a wall at x = 10 m (in the frame of the first
        // beam) while its 121 beams sweep ±60° at 20 µs per beam: beam i is taken from
        // x = v·τ_i and sees the wall at range (10 − v·τ_i) / cos(bearing).
        let (speed, period, increment) = (30.0, 1.0 / 37.5, 2e-5);
        let beams = 121u32;
        let angle_min = -60f64.to_radians();
        let angle_increment = 120f64.to_radians() / f64::from(beams - 1);
        let ranges: Vec<f32> = (0..beams)
            .map(|i| {
                let bearing = angle_min + f64::from(i) * angle_increment;
                let x = speed * f64::from(i) * increment;
                ((10.0 - x) / bearing.cos()) as f32
            })
            .collect();
        let scan = Scan {
            stamp: 1.0,
            angle_min,
            angle_increment,
            time_increment: increment,
            range_min: 0.0,
            range_max: 80.0,
            ranges,
            odometry: None,
        };
        let mut returns = scan.returns();
        let raw_spread = returns
            .iter()
            .map(|r| (r.point_in_sensor[0] - 10.0).abs())
            .fold(0.0, f64::max);
        assert!(raw_spread > 0.06, "{raw_spread}");
        deskew(
            &mut returns,
            &scan,
            period,
            &Pose2::new(speed * period, 0.0, 0.0),
        );
        for r in &returns {
            // The f32 ranges round to ~1 µm at 10 m.
            assert!((r.point_in_sensor[0] - 10.0).abs() < 1e-5, "{r:?}");
        }
        // No period, no change.
        let mut unchanged = scan.returns();
        deskew(&mut unchanged, &scan, 0.0, &Pose2::new(1.0, 0.0, 0.0));
        assert_eq!(unchanged, scan.returns());
    }
}
