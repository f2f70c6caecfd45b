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
//! Labels: an associated cluster is `Dynamic` when its score exceeds the threshold and it
//! is not explained by occlusion (`p_occluded > occlusion.threshold`, only when occlusion
//! checking is enabled), else `Static`; a cluster without correspondence is `Unknown`.
//! `nis`, `displacement` and `p_occluded` are stored for every associated cluster, so the
//! decision at any other threshold can be recomputed from one pass.

use nalgebra::Vector2;

use crate::associate::mutual_nearest_neighbours;
use crate::config::InitialGuess;
use crate::gate;
use crate::gaussian::{Gaussian2, mixture_moments, return_covariance};
use crate::integrate::{BufferedScan, ScanBuffer, WindowClusters, structure_size};
use crate::occlude::pair_occlusion_probabilities;
use crate::register::{ReferenceScan, register_with_prior};
use crate::result::{Association, Cluster, Label};
use crate::scan::Pose2;
use crate::segment::euclidean_clusters;
use crate::{DetectorConfig, FrameResult, Scan};

/// The motion detector: feed it scans in time order.
pub struct Detector {
    config: DetectorConfig,
    buffer: ScanBuffer,
    frame: u64,
    prior_error: PriorError,
    /// Whether the last registration failed (with failure detection enabled): the next
    /// one then starts without a velocity prior (global alignment).
    lost: bool,
}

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
            config,
            buffer,
            frame: 0,
            prior_error: PriorError::default(),
            lost: false,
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
        self.lost = false;
    }

    /// Processes the next scan and returns the frame's result.
    pub fn process(&mut self, scan: &Scan) -> FrameResult {
        let config = &self.config;
        let frame = self.frame;
        self.frame = self.frame.wrapping_add(1);

        // Valid returns and their eq. 1 covariances, in this scan's sensor frame.
        let returns = scan.returns();
        let points: Vec<[f64; 2]> = returns.iter().map(|r| r.point_in_sensor).collect();
        let covs = returns
            .iter()
            .map(|r| {
                return_covariance(
                    r.range,
                    r.bearing,
                    config.noise.range_sigma,
                    config.noise.bearing_sigma,
                )
            })
            .collect();
        let odometry = scan.odometry.filter(Pose2::is_finite);

        // Registration against the previous scan.
        let (registration, previous_from_current) = match self.buffer.newest() {
            None => (None, Pose2::IDENTITY),
            Some(previous) => {
                let mut guess = self.initial_guess(previous.odometry, odometry);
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
                        || previous.odometry.is_none()
                    {
                        guess = Pose2::IDENTITY;
                    }
                }
                let registration = register_with_prior(
                    &previous.reference,
                    &points,
                    guess,
                    spread,
                    &config.registration,
                );
                let motion = registration.map_or(guess, |r| r.previous_from_current);
                // Only guesses that predicted something count: the very first registration
                // starts from nothing (identity) and says nothing about the prediction error.
                let predicted = self.buffer.last_motion().is_some()
                    || config.registration.initial_guess == InitialGuess::Odometry;
                if predicted && !self.lost && registration.is_some_and(|r| r.converged) {
                    self.prior_error.record(&guess, &motion);
                }
                if config.registration.failure.enabled {
                    self.lost = !registration.is_some_and(|r| r.converged);
                    if self.lost {
                        self.prior_error = PriorError::default();
                    }
                }
                (registration, motion)
            }
        };
        let reference = ReferenceScan::new(&points, &config.registration);
        self.buffer.push(
            BufferedScan {
                beams: returns.iter().map(|r| r.beam).collect(),
                points_in_sensor: points.iter().map(|p| Vector2::new(p[0], p[1])).collect(),
                covs_in_sensor: covs,
                reference,
                odometry,
            },
            previous_from_current,
        );

        // The current window: merge, cluster, eq. 2.
        let merged = self.buffer.merged();
        let members = euclidean_clusters(
            &merged.points,
            &merged.refs,
            config.segmentation.distance_threshold,
        );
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
                nis: None,
                displacement: None,
                p_occluded: None,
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

        FrameResult {
            stamp: scan.stamp,
            registration,
            clusters,
            associations,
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
        let occlusion = if config.occlusion.enabled {
            pair_occlusion_probabilities(
                &pairs,
                current,
                &earlier.gaussians,
                earlier_sensor,
                &config.occlusion,
                frame,
            )
        } else {
            Vec::new()
        };
        let nis_threshold = config.gating.threshold();
        let mut associations = Vec::with_capacity(pairs.len());
        for (pair_index, &(c, e)) in pairs.iter().enumerate() {
            let (Some(now), Some(before), Some(cluster)) = (
                current.get(c),
                earlier.gaussians.get(e),
                clusters.get_mut(c),
            ) else {
                continue;
            };
            let innovation = before.mean - now.mean;
            let nis = gate::nis(
                &innovation,
                &before.cov,
                &now.cov,
                config.gating.covariance_floor,
            );
            let displacement = innovation.norm();
            let p_occluded = occlusion.get(pair_index).copied();
            let explained = p_occluded.is_some_and(|p| p > config.occlusion.threshold);
            let label_of = |moved: bool| {
                if moved && !explained {
                    Label::Dynamic
                } else {
                    Label::Static
                }
            };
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
