//! Multiple scan integration (Section III-C).
//!
//! A buffer keeps the last scans (their returns in their own sensor frames, with eq. 1
//! covariances) and the chain of registrations between consecutive scans: scan k is only
//! ever registered against scan k − 1, and older scans reach the current frame by composing
//! the chain. The last m scans merged into the current sensor frame form the *window*
//! ending at k: a denser, time-mixed point set whose points keep their
//! [`PointRef`] `{age, beam}`. The window ending at k is compared with the window ending at
//! k − p ("segmentation and ICP registration for the frames (k − p, k − p + m)").
//!
//! Cheap by construction: each scan is registered once, each window is clustered once
//! (when it is the current one) and its cluster Gaussians are cached; p frames later they
//! are only moved into the then-current frame (a rigid motion does not change a Euclidean
//! clustering). m = 1, p = 1 is the paper's two-scan scheme.

use std::collections::VecDeque;

use nalgebra::{Matrix2, Vector2};

use crate::gaussian::Gaussian2;
use crate::result::PointRef;
use crate::scan::Pose2;

/// One scan as the buffer keeps it.
pub struct BufferedScan {
    /// Beam index of each return.
    pub beams: Vec<u32>,
    /// Returns in this scan's sensor frame, metres.
    pub points_in_sensor: Vec<Vector2<f64>>,
    /// Eq. 1 covariance of each return in this scan's sensor frame, m².
    pub covs_in_sensor: Vec<Matrix2<f64>>,
    /// Odometry pose, when the scan carries one.
    pub odometry: Option<Pose2>,
}

/// The cluster Gaussians (eq. 2) and sizes of one window, in that window's sensor frame.
///
/// A cluster's *size* for the minimum-points filter is the number of its points from its
/// best-covered scan (see [`crate::config::AssociationConfig::min_points`]).
#[derive(Clone, Debug, Default)]
pub struct WindowClusters {
    /// Mean and covariance of each cluster.
    pub gaussians: Vec<Gaussian2>,
    /// Size of each cluster: its points in the scan that contributes most of them.
    pub sizes: Vec<usize>,
}

/// A window's points merged into the current sensor frame.
#[derive(Clone, Debug, Default)]
pub struct MergedPoints {
    /// Points, metres.
    pub points: Vec<[f64; 2]>,
    /// Their covariances, m².
    pub covs: Vec<Matrix2<f64>>,
    /// Which scan and beam each point is.
    pub refs: Vec<PointRef>,
}

/// The scan buffer, the registration chain and the cached window clusterings.
pub struct ScanBuffer {
    buffer_size: usize,
    separation: usize,
    /// Newest first.
    scans: VecDeque<BufferedScan>,
    /// `previous_from_current` of each frame, newest first: element i maps scan age i into
    /// the frame of scan age i + 1.
    chain: VecDeque<Pose2>,
    /// Window clusterings of earlier frames, newest first: element i is the window ending
    /// at age i + 1 (while the current frame's window is not yet pushed).
    windows: VecDeque<WindowClusters>,
}

impl ScanBuffer {
    /// A buffer merging `buffer_size` scans and comparing windows `separation` scans apart
    /// (both at least 1).
    pub fn new(buffer_size: usize, separation: usize) -> ScanBuffer {
        ScanBuffer {
            buffer_size: buffer_size.max(1),
            separation: separation.max(1),
            scans: VecDeque::new(),
            chain: VecDeque::new(),
            windows: VecDeque::new(),
        }
    }

    /// The newest scan (age 0).
    pub fn newest(&self) -> Option<&BufferedScan> {
        self.scans.front()
    }

    /// The last `previous_from_current` estimate (for a constant-velocity guess).
    pub fn last_motion(&self) -> Option<Pose2> {
        self.chain.front().copied()
    }

    /// Adds a new scan; `previous_from_current` is its pose in the previous scan's frame
    /// (ignored for the first scan).
    pub fn push(&mut self, scan: BufferedScan, previous_from_current: Pose2) {
        if !self.scans.is_empty() {
            self.chain.push_front(previous_from_current);
        }
        self.scans.push_front(scan);
        self.scans.truncate(self.buffer_size);
        self.chain.truncate(self.buffer_size.max(self.separation));
    }

    /// `current_from_scan` for the scan of age `age` (identity for 0), if the chain reaches.
    pub fn current_from_age(&self, age: usize) -> Option<Pose2> {
        let mut scan_from_current = Pose2::IDENTITY;
        for index in 0..age {
            let previous_from_this = self.chain.get(index)?;
            scan_from_current = previous_from_this.compose(&scan_from_current);
        }
        Some(scan_from_current.inverse())
    }

    /// The current window: the buffered scans merged into the newest scan's frame.
    pub fn merged(&self) -> MergedPoints {
        let mut merged = MergedPoints::default();
        for (age, scan) in self.scans.iter().enumerate() {
            let (Some(current_from_scan), Ok(age_tag)) =
                (self.current_from_age(age), u16::try_from(age))
            else {
                break;
            };
            let rotation = current_from_scan.rotation_matrix();
            for ((beam, point), cov) in scan
                .beams
                .iter()
                .zip(&scan.points_in_sensor)
                .zip(&scan.covs_in_sensor)
            {
                merged
                    .points
                    .push(current_from_scan.transform_point([point.x, point.y]));
                merged.covs.push(rotation * cov * rotation.transpose());
                merged.refs.push(PointRef {
                    age: age_tag,
                    beam: *beam,
                });
            }
        }
        merged
    }

    /// Stores the clustering of the current window (call once per frame, after [`push`](Self::push)).
    pub fn push_window(&mut self, window: WindowClusters) {
        self.windows.push_front(window);
        self.windows.truncate(self.separation);
    }

    /// The window ending `separation` scans before the newest, moved into the current
    /// sensor frame, with that window's sensor position in the current frame; call it
    /// after [`push`](Self::push) and before [`push_window`](Self::push_window) of the
    /// current window. `None` until enough scans have been seen.
    pub fn earlier_window_before_push(&self) -> Option<(WindowClusters, [f64; 2])> {
        let window = self.windows.get(self.separation - 1)?;
        let current_from_earlier = self.current_from_age(self.separation)?;
        let moved = WindowClusters {
            gaussians: window
                .gaussians
                .iter()
                .map(|gaussian| gaussian.transformed(&current_from_earlier))
                .collect(),
            sizes: window.sizes.clone(),
        };
        Some((moved, [current_from_earlier.x, current_from_earlier.y]))
    }
}

/// A cluster's size for the minimum-points filter: the largest number of its points that
/// come from one scan of the window. A single beam hitting a far wall in each of m merged
/// scans gives m points but no more structure than one return.
pub fn structure_size(points: &[PointRef]) -> usize {
    let mut counts: Vec<(u16, usize)> = Vec::new();
    for point in points {
        match counts.iter_mut().find(|(age, _)| *age == point.age) {
            Some((_, count)) => *count += 1,
            None => counts.push((point.age, 1)),
        }
    }
    counts.iter().map(|(_, count)| *count).max().unwrap_or(0)
}
