//! Multi-object tracking in the world frame (beyond the paper; issue #14).
//!
//! The paper decides motion from two windows of m scans (eq. 3). A tracker decides it from
//! as many scans as an object has been seen: a slow walker becomes as certain over a
//! second as a car over four scans.
//!
//! **Model.** Each track carries a constant-velocity Kalman filter on a *reference point*
//! of its object, state `x = (x, y, vx, vy)` in the world frame, with continuous white
//! noise acceleration of intensity `q = σ_a²` (Bar-Shalom, Li, Kirubarajan 2001, §6.2.2):
//!
//! `F = [[I, Δt I], [0, I]]`, `Q = q [[Δt³/3 I, Δt²/2 I], [Δt²/2 I, Δt I]]`.
//!
//! The reference point starts at the first observation's centroid and is then moved by
//! the *shape-aware displacement* of each new observation ([`crate::shape`]): the new
//! points aligned to the track's previous points, with the covariance of that alignment.
//! The centroid of the visible points (eq. 2, with its covariance) is the fallback when an
//! alignment is not possible. Both are position measurements `z = r + d` (the reference
//! point of the previous snapshot plus the measured displacement). An alignment measures
//! only the directions the shape constrains (scalar updates along the Hessian's axes);
//! along the unconstrained axis of a straight object (a wall, a side-on bus) the filter
//! is frozen (a Schmidt "consider" update), unless both snapshots saw a **true end**
//! there (free space just beyond it, [`VisibilityQuery::is_free`]): then the ends'
//! displacement measures the motion along the object. A wall cut by the range limit, the
//! field of view or an occluder has no true end and stays unmeasured along its length.
//!
//! **Association.** Each track predicts where the centroid of its next observation will be
//! (its predicted reference point plus the last centroid's offset from it). The squared
//! Mahalanobis distance of an observation's centroid, with `S = P_pos + P_obs + P_last +
//! σ_min² I` (the eq. 3 form: both centroids' eq. 2 covariances, extent included, plus the
//! track's predicted position covariance), is gated at the χ²₂ quantile of
//! `gate_certainty`; the gated pairs are assigned globally ([`crate::assignment`],
//! Hungarian method per connected component).
//!
//! **Life cycle.** An unassigned observation with at least `min_birth_points` points starts
//! a tentative track (a smaller one can continue a track but never starts one). A track is
//! confirmed after M hits within N scans; a tentative track that can no longer reach M
//! hits in its first N scans is deleted. An unassigned track whose predicted centroid is
//! **occluded** (the [`VisibilityQuery`]: a return nearer along the bearing of its
//! predicted centroid or of one of its predicted points; eq. 4–6 in spirit, on tracks) is
//! held, coasting without counting a miss, up to
//! `occlusion_hold_time` after its last observation; a visible (or out-of-view) track that
//! is not observed for `deletion_time` is deleted. Ids are never reused.
//!
//! **Motion test.** Under the hypothesis "static" the velocity estimate is zero-mean with
//! covariance `P_v` (the velocity block of the filter's covariance), so
//! `s = vᵀ P_v⁻¹ v ~ χ²₂` ([`Track::motion_score`]); a confirmed track is moving when `s`
//! exceeds the χ²₂ quantile of `motion_certainty`. `s` is the score to rank by (ROC).

use nalgebra::{Matrix2, Matrix4, Matrix4x2, Vector2, Vector4};

use crate::assignment::gated_assignment;
use crate::config::TrackingConfig;
use crate::scan::{Pose2, Scan};
use crate::shape::{Ends, ShapeTemplate, align_translation, symmetric_eigen2};

/// Bound on the position variance of a track, m² (100 m standard deviation): beyond it
/// the position along an unmeasured direction means nothing anyway.
const MAX_POSITION_VARIANCE: f64 = 1e4;

/// The constant-velocity Kalman filter of one track: state `(x, y, vx, vy)` (metres,
/// m/s, world frame) and its 4×4 covariance.
#[derive(Clone, Debug, PartialEq)]
pub struct ConstantVelocityFilter {
    /// State `(x, y, vx, vy)`.
    pub state: Vector4<f64>,
    /// Covariance of the state (m², m²/s, m²/s²).
    pub covariance: Matrix4<f64>,
}

impl ConstantVelocityFilter {
    /// The transition matrix `F(Δt) = [[I, Δt I], [0, I]]`.
    pub fn transition(dt: f64) -> Matrix4<f64> {
        let mut f = Matrix4::identity();
        f[(0, 2)] = dt;
        f[(1, 3)] = dt;
        f
    }

    /// The process noise of continuous white noise acceleration with intensity
    /// `q = acceleration_sigma²`: `q [[Δt³/3, Δt²/2], [Δt²/2, Δt]]` per axis.
    pub fn process_noise(dt: f64, acceleration_sigma: f64) -> Matrix4<f64> {
        let q = acceleration_sigma * acceleration_sigma;
        let (pp, pv, vv) = (q * dt.powi(3) / 3.0, q * dt * dt / 2.0, q * dt);
        #[rustfmt::skip]
        let noise = Matrix4::new(
            pp, 0.0, pv, 0.0,
            0.0, pp, 0.0, pv,
            pv, 0.0, vv, 0.0,
            0.0, pv, 0.0, vv,
        );
        noise
    }

    /// Prediction over `dt` seconds: `x ← F x`, `P ← F P Fᵀ + Q`. A non-finite or
    /// negative `dt` predicts nothing.
    pub fn predict(&mut self, dt: f64, acceleration_sigma: f64) {
        if !(dt.is_finite() && dt > 0.0) {
            return;
        }
        let f = Self::transition(dt);
        self.state = f * self.state;
        let covariance =
            f * self.covariance * f.transpose() + Self::process_noise(dt, acceleration_sigma);
        self.covariance = symmetrised(&covariance);
    }

    /// Update with a position measurement `z` of covariance `r` (`H = [I 0]`), Joseph
    /// form. Returns the normalised innovation squared, or `None` (and no change) when the
    /// innovation covariance is not invertible or the input not finite.
    pub fn update_position(&mut self, z: Vector2<f64>, r: &Matrix2<f64>) -> Option<f64> {
        if !(z.iter().all(|v| v.is_finite()) && r.iter().all(|v| v.is_finite())) {
            return None;
        }
        let innovation = z - self.position();
        let s = symmetrised2(&(self.position_covariance() + r));
        let s_inverse = s.try_inverse()?;
        let p_ht: Matrix4x2<f64> = self.covariance.fixed_view::<4, 2>(0, 0).into_owned();
        let gain = p_ht * s_inverse;
        let mut i_kh = Matrix4::identity();
        {
            let mut block = i_kh.fixed_view_mut::<4, 2>(0, 0);
            block -= gain;
        }
        let state = self.state + gain * innovation;
        let covariance = i_kh * self.covariance * i_kh.transpose() + gain * r * gain.transpose();
        if !(state.iter().all(|v| v.is_finite()) && covariance.iter().all(|v| v.is_finite())) {
            return None;
        }
        self.state = state;
        self.covariance = symmetrised(&covariance);
        Some((innovation.transpose() * s_inverse * innovation).x.max(0.0))
    }

    /// Update with the scalar measurement `z = axisᵀ (x, y)` of variance `r` (a component
    /// of the position along the unit vector `axis`), Joseph form. Returns the normalised
    /// innovation squared, or `None` (and no change) for a non-positive innovation
    /// variance or non-finite input.
    ///
    /// `frozen`, a unit vector, names a direction whose position and velocity components
    /// the update must not change (a Schmidt "consider" update: those rows of the gain
    /// are zeroed, the Joseph form keeps the covariance exact for that gain, and their
    /// variances stay as they are). Along a wall the alignment's constrained axis is the
    /// wall's normal up to the noise of the normals; without freezing, the filter would
    /// read that tilt as information about the position along the wall.
    pub fn update_projected(
        &mut self,
        axis: &Vector2<f64>,
        z: f64,
        r: f64,
        frozen: Option<&Vector2<f64>>,
    ) -> Option<f64> {
        if !(z.is_finite() && r.is_finite() && axis.iter().all(|v| v.is_finite())) {
            return None;
        }
        let h = Vector4::new(axis.x, axis.y, 0.0, 0.0);
        let p_h = self.covariance * h;
        let s = h.dot(&p_h) + r;
        if !(s.is_finite() && s > 0.0) {
            return None;
        }
        let innovation = z - h.dot(&self.state);
        let mut gain = p_h / s;
        if let Some(u) = frozen {
            let position = Vector2::new(gain.x, gain.y);
            let velocity = Vector2::new(gain.z, gain.w);
            let position = position - u * u.dot(&position);
            let velocity = velocity - u * u.dot(&velocity);
            gain = Vector4::new(position.x, position.y, velocity.x, velocity.y);
        }
        let i_kh = Matrix4::identity() - gain * h.transpose();
        let state = self.state + gain * innovation;
        let covariance = i_kh * self.covariance * i_kh.transpose() + gain * gain.transpose() * r;
        if !(state.iter().all(|v| v.is_finite()) && covariance.iter().all(|v| v.is_finite())) {
            return None;
        }
        self.state = state;
        self.covariance = symmetrised(&covariance);
        Some(innovation * innovation / s)
    }

    /// Bounds the largest variance of the position block by `max_position_variance` (m²)
    /// and of the velocity block by `max_velocity_variance` (m²/s²), by scaling the rows
    /// and columns of a block that exceeds its bound (a congruence: the covariance stays
    /// positive semi-definite, correlations are kept). Along a direction that is never
    /// measured (a wall's length) the variances would otherwise grow without bound.
    pub fn cap_covariance(&mut self, max_position_variance: f64, max_velocity_variance: f64) {
        let mut scale = [1.0f64; 2];
        for (block, (cap, factor)) in [max_position_variance, max_velocity_variance]
            .iter()
            .zip(scale.iter_mut())
            .enumerate()
        {
            let start = 2 * block;
            let view: Matrix2<f64> = self
                .covariance
                .fixed_view::<2, 2>(start, start)
                .into_owned();
            let ([largest, _], _) = symmetric_eigen2(&view);
            if largest.is_finite() && *cap > 0.0 && largest > *cap {
                *factor = (cap / largest).sqrt();
            }
        }
        if scale == [1.0, 1.0] {
            return;
        }
        let d = Matrix4::from_diagonal(&Vector4::new(scale[0], scale[0], scale[1], scale[1]));
        self.covariance = d * self.covariance * d;
    }

    /// Position `(x, y)`, metres.
    pub fn position(&self) -> Vector2<f64> {
        Vector2::new(self.state.x, self.state.y)
    }

    /// Velocity `(vx, vy)`, m/s.
    pub fn velocity(&self) -> Vector2<f64> {
        Vector2::new(self.state.z, self.state.w)
    }

    /// The position block of the covariance, m².
    pub fn position_covariance(&self) -> Matrix2<f64> {
        self.covariance.fixed_view::<2, 2>(0, 0).into_owned()
    }

    /// The velocity block of the covariance, m²/s².
    pub fn velocity_covariance(&self) -> Matrix2<f64> {
        self.covariance.fixed_view::<2, 2>(2, 2).into_owned()
    }
}

fn symmetrised(m: &Matrix4<f64>) -> Matrix4<f64> {
    (m + m.transpose()) * 0.5
}

fn symmetrised2(m: &Matrix2<f64>) -> Matrix2<f64> {
    (m + m.transpose()) * 0.5
}

/// `vᵀ P⁻¹ v` for a 2-vector and a 2×2 covariance; 0 when `P` is not positive definite.
fn quadratic_form(v: &Vector2<f64>, p: &Matrix2<f64>) -> f64 {
    let p = symmetrised2(p);
    let determinant = p[(0, 0)] * p[(1, 1)] - p[(0, 1)] * p[(0, 1)];
    if !(determinant.is_finite() && determinant > 0.0 && p[(0, 0)] > 0.0) {
        return 0.0;
    }
    let value =
        (p[(1, 1)] * v.x * v.x - 2.0 * p[(0, 1)] * v.x * v.y + p[(0, 0)] * v.y * v.y) / determinant;
    if value.is_finite() {
        value.max(0.0)
    } else {
        0.0
    }
}

/// Whether a point can be seen by the sensor in the current scan.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Visibility {
    /// In the field of view and range, and nothing nearer along its bearing: an object
    /// there would have been observed.
    Visible,
    /// A return along its bearing is nearer: something hides it.
    Occluded,
    /// Outside the field of view or beyond the maximum range.
    OutOfView,
}

/// A visibility query for world points, answered from the current scan (for instance
/// [`ScanVisibility`]). Any `Fn([f64; 2]) -> Visibility` is one.
pub trait VisibilityQuery {
    /// The visibility of `point_in_world` (metres, world frame) in the current scan.
    fn visibility(&self, point_in_world: [f64; 2]) -> Visibility;

    /// Whether the scan saw *through* `point_in_world`: in view and range, and the
    /// returns along its bearing are farther (or absent). Used to tell an object's true
    /// ends from ends cut by occlusion, range or field of view. The default, `false`
    /// (never known), disables the end measurement ([`crate::config::ShapeConfig::ends`]).
    fn is_free(&self, point_in_world: [f64; 2]) -> bool {
        let _ = point_in_world;
        false
    }
}

impl<F: Fn([f64; 2]) -> Visibility> VisibilityQuery for F {
    fn visibility(&self, point_in_world: [f64; 2]) -> Visibility {
        self(point_in_world)
    }
}

/// Visibility from a scan's ranges: the point is transformed into the sensor frame
/// (`world_from_sensor` is the scan's pose in the world), its bearing picks a beam, and
/// it is [`Visibility::Occluded`] when a valid return of that beam or of its
/// `beams` neighbours on each side is nearer than the point by more than `margin`.
#[derive(Clone, Debug)]
pub struct ScanVisibility<'a> {
    scan: &'a Scan,
    sensor_from_world: Pose2,
    margin: f64,
    beams: u32,
}

impl<'a> ScanVisibility<'a> {
    /// A query on `scan`, taken at the pose `world_from_sensor`; `margin` (metres) and
    /// `beams` as in the [`TrackingConfig`] fields `visibility_margin` and
    /// `visibility_beams`.
    pub fn new(scan: &'a Scan, world_from_sensor: &Pose2, margin: f64, beams: u32) -> Self {
        ScanVisibility {
            scan,
            sensor_from_world: world_from_sensor.inverse(),
            margin,
            beams,
        }
    }
}

impl ScanVisibility<'_> {
    /// The point's range (sensor frame) and the valid ranges of its beam and of its
    /// `beams` neighbours (`None` for a beam without a valid return); `None` outside the
    /// field of view.
    fn beams_of(&self, point_in_world: [f64; 2]) -> Option<(f64, Vec<Option<f64>>)> {
        let scan = self.scan;
        let [x, y] = self.sensor_from_world.transform_point(point_in_world);
        let range = x.hypot(y);
        let bearing = y.atan2(x);
        let increment = scan.angle_increment;
        if !(range.is_finite() && increment.is_finite() && increment != 0.0) {
            return None;
        }
        let count = scan.ranges.len() as f64;
        let beam = [0.0, std::f64::consts::TAU, -std::f64::consts::TAU]
            .iter()
            .map(|turn| ((bearing + turn - scan.angle_min) / increment).round())
            .find(|index| *index >= 0.0 && *index < count)? as i64;
        let spread = i64::from(self.beams);
        let ranges = (beam - spread..=beam + spread)
            .filter_map(|index| usize::try_from(index).ok())
            .filter_map(|index| scan.ranges.get(index))
            .map(|&measured| scan.is_valid_range(measured).then_some(f64::from(measured)))
            .collect();
        Some((range, ranges))
    }

    fn within_range(&self, range: f64) -> bool {
        !(self.scan.range_max.is_finite() && range > self.scan.range_max)
    }
}

impl VisibilityQuery for ScanVisibility<'_> {
    fn visibility(&self, point_in_world: [f64; 2]) -> Visibility {
        let Some((range, ranges)) = self.beams_of(point_in_world) else {
            return Visibility::OutOfView;
        };
        let occluded = ranges
            .iter()
            .flatten()
            .any(|measured| measured + self.margin < range);
        if occluded {
            Visibility::Occluded
        } else if !self.within_range(range) {
            Visibility::OutOfView
        } else {
            Visibility::Visible
        }
    }

    fn is_free(&self, point_in_world: [f64; 2]) -> bool {
        let Some((range, ranges)) = self.beams_of(point_in_world) else {
            return false;
        };
        self.within_range(range)
            && ranges
                .iter()
                .all(|measured| measured.is_none_or(|m| m > range + self.margin))
    }
}

/// One observation (a cluster) given to the tracker, in the world frame.
#[derive(Clone, Copy, Debug)]
pub struct Observation<'a> {
    /// Centroid of the points (eq. 2), metres, world frame.
    pub mean_in_world: [f64; 2],
    /// Its eq. 2 covariance (extent included), m², world frame.
    pub cov_in_world: [[f64; 2]; 2],
    /// The points, metres, world frame (for the shape-aware displacement).
    pub points_in_world: &'a [[f64; 2]],
    /// Number of points that counts for birth (the pipeline's count in the best-covered
    /// scan of a merged window; else `points_in_world.len()`).
    pub size: usize,
}

impl Observation<'_> {
    fn mean(&self) -> Vector2<f64> {
        Vector2::new(self.mean_in_world[0], self.mean_in_world[1])
    }

    fn cov(&self) -> Matrix2<f64> {
        let c = self.cov_in_world;
        symmetrised2(&Matrix2::new(c[0][0], c[0][1], c[1][0], c[1][1]))
    }

    fn is_finite(&self) -> bool {
        self.mean_in_world.iter().all(|v| v.is_finite())
            && self.cov_in_world.iter().flatten().all(|v| v.is_finite())
    }
}

/// Confirmation status of a track.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TrackStatus {
    /// Fewer than M hits so far.
    Tentative,
    /// M hits within N scans were reached.
    Confirmed,
}

/// How a track's last update measured its displacement.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Measurement {
    /// The track was born from the observation.
    Birth,
    /// Shape-aware: the points aligned to the previous points ([`crate::shape`]).
    Shape,
    /// The centroid of the points with its eq. 2 covariance (alignment not possible).
    Centroid,
}

/// The reference point and centroid of a track at its last observation.
#[derive(Clone, Debug, PartialEq)]
struct CentroidSnapshot {
    reference: Vector2<f64>,
    centroid: Vector2<f64>,
    cov: Matrix2<f64>,
}

/// The reference point and points of a track at its last observation with enough points.
#[derive(Clone, Debug, PartialEq)]
struct ShapeSnapshot {
    reference: Vector2<f64>,
    centroid: Vector2<f64>,
    template: ShapeTemplate,
    /// The observation's extent along its axis when elongated, with whether each end
    /// (low, high) was a true end.
    ends: Option<(Ends, [bool; 2])>,
}

/// The ends of an elongated observation (along `axis`, or its own major axis) and whether
/// the scan saw free space just beyond each.
fn observed_ends<V: VisibilityQuery + ?Sized>(
    observation: &Observation<'_>,
    axis: Option<Vector2<f64>>,
    config: &TrackingConfig,
    visibility: &V,
) -> Option<(Ends, [bool; 2])> {
    if !config.shape.ends {
        return None;
    }
    let ends = match axis {
        Some(axis) => Ends::along(observation.points_in_world, axis)?,
        None => Ends::of_elongated(
            observation.points_in_world,
            &observation.cov(),
            config.shape.line_ratio,
        )?,
    };
    let through = observation.mean();
    let probe = config.shape.end_probe;
    let low = ends.point_at(ends.low - probe, through);
    let high = ends.point_at(ends.high + probe, through);
    Some((
        ends,
        [
            visibility.is_free([low.x, low.y]),
            visibility.is_free([high.x, high.y]),
        ],
    ))
}

fn new_shape_snapshot<V: VisibilityQuery + ?Sized>(
    reference: Vector2<f64>,
    observation: &Observation<'_>,
    config: &TrackingConfig,
    visibility: &V,
) -> ShapeSnapshot {
    ShapeSnapshot {
        reference,
        centroid: observation.mean(),
        template: ShapeTemplate::new(observation.points_in_world, &config.shape),
        ends: observed_ends(observation, None, config, visibility),
    }
}

/// One tracked object.
#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    id: u64,
    status: TrackStatus,
    filter: ConstantVelocityFilter,
    hits: u32,
    misses: u32,
    age: u32,
    history: u64,
    last_hit: f64,
    unseen_visible_time: f64,
    held: bool,
    last_measurement: Measurement,
    centroid: CentroidSnapshot,
    shape: Option<ShapeSnapshot>,
}

impl Track {
    /// The id (unique over the tracker's life, never reused; the first is 1).
    pub fn id(&self) -> u64 {
        self.id
    }

    /// Tentative or confirmed.
    pub fn status(&self) -> TrackStatus {
        self.status
    }

    /// Whether the track is confirmed.
    pub fn is_confirmed(&self) -> bool {
        self.status == TrackStatus::Confirmed
    }

    /// The Kalman filter (state and covariance).
    pub fn filter(&self) -> &ConstantVelocityFilter {
        &self.filter
    }

    /// Reference point, metres, world frame.
    pub fn position(&self) -> [f64; 2] {
        let p = self.filter.position();
        [p.x, p.y]
    }

    /// Velocity, m/s, world frame.
    pub fn velocity(&self) -> [f64; 2] {
        let v = self.filter.velocity();
        [v.x, v.y]
    }

    /// The velocity block of the covariance, m²/s².
    pub fn velocity_covariance(&self) -> [[f64; 2]; 2] {
        let p = self.filter.velocity_covariance();
        [[p[(0, 0)], p[(0, 1)]], [p[(1, 0)], p[(1, 1)]]]
    }

    /// The motion score `vᵀ P_v⁻¹ v`, χ²₂-distributed for a static object (0 when `P_v` is
    /// not positive definite).
    pub fn motion_score(&self) -> f64 {
        quadratic_form(&self.filter.velocity(), &self.filter.velocity_covariance())
    }

    /// Observations assigned to the track (its birth included).
    pub fn hits(&self) -> u32 {
        self.hits
    }

    /// Scans in which it was visible but not observed.
    pub fn misses(&self) -> u32 {
        self.misses
    }

    /// Scans since its birth (1 in the scan it was born in).
    pub fn age(&self) -> u32 {
        self.age
    }

    /// Whether it is currently held by occlusion (coasting, not counting misses).
    pub fn is_held(&self) -> bool {
        self.held
    }

    /// How its last observation was measured.
    pub fn last_measurement(&self) -> Measurement {
        self.last_measurement
    }

    /// Stamp of its last observation, seconds.
    pub fn last_observed(&self) -> f64 {
        self.last_hit
    }

    /// The (subsampled) points of its last observation with enough points, world frame.
    pub fn points_in_world(&self) -> Vec<[f64; 2]> {
        self.shape.as_ref().map_or_else(Vec::new, |shape| {
            shape.template.points().iter().map(|p| [p.x, p.y]).collect()
        })
    }

    /// Where the centroid of its next observation is expected (the reference point plus
    /// the last centroid's offset from it), world frame.
    pub fn predicted_centroid(&self) -> [f64; 2] {
        let c = self.centroid_prediction();
        [c.x, c.y]
    }

    fn centroid_prediction(&self) -> Vector2<f64> {
        self.filter.position() + (self.centroid.centroid - self.centroid.reference)
    }

    fn hits_in_window(&self, window: u32) -> u32 {
        let mask = if window >= 64 {
            u64::MAX
        } else {
            (1u64 << window) - 1
        };
        (self.history & mask).count_ones()
    }
}

/// What became of one observation in [`Tracker::update`]: the track it went to and that
/// track's state after the update.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackReport {
    /// The track's id.
    pub track_id: u64,
    /// How the observation was used (`Birth`: it started the track).
    pub measurement: Measurement,
    /// The track's reference point, metres, world frame.
    pub position_in_world: [f64; 2],
    /// The track's velocity, m/s, world frame.
    pub velocity_in_world: [f64; 2],
    /// The velocity covariance, m²/s².
    pub velocity_covariance: [[f64; 2]; 2],
    /// [`Track::motion_score`].
    pub motion_score: f64,
    /// Whether the track is confirmed.
    pub confirmed: bool,
    /// Confirmed and `motion_score` above the motion threshold.
    pub moving: bool,
    /// Squared Mahalanobis distance of the association (0 for a birth).
    pub association_distance: f64,
}

/// The multi-object tracker. Feed it, in time order, each frame's observations in the
/// world frame.
///
/// ```
/// use detector::config::TrackingConfig;
/// use detector::track::{Observation, Tracker, Visibility};
///
/// let mut tracker = Tracker::new(TrackingConfig::default());
/// let everything_visible = |_point_in_world: [f64; 2]| Visibility::Visible;
/// // A small object moving along x at 1.5 m/s, observed at 37.5 Hz.
/// for k in 0..40 {
///     let t = k as f64 / 37.5;
///     let x = 5.0 + 1.5 * t;
///     let points_in_world = [[x - 0.1, 2.0], [x, 1.9], [x + 0.1, 2.0], [x, 2.1]];
///     let observation = Observation {
///         mean_in_world: [x, 2.0],
///         cov_in_world: [[0.005, 0.0], [0.0, 0.005]],
///         points_in_world: &points_in_world,
///         size: points_in_world.len(),
///     };
///     let reports = tracker.update(t, &[observation], &everything_visible);
///     if k == 39 {
///         let report = reports[0].expect("the observation went to a track");
///         assert_eq!(report.track_id, 1);
///         assert!(report.confirmed && report.moving);
///         assert!((report.velocity_in_world[0] - 1.5).abs() < 0.1);
///     }
/// }
/// ```
#[derive(Clone, Debug)]
pub struct Tracker {
    config: TrackingConfig,
    tracks: Vec<Track>,
    next_id: u64,
    last_stamp: Option<f64>,
    gate_threshold: f64,
    motion_threshold: f64,
}

impl Tracker {
    /// A tracker with the given configuration (not validated here:
    /// [`crate::DetectorConfig::validate`] checks it; out-of-range values never panic).
    pub fn new(config: TrackingConfig) -> Tracker {
        Tracker {
            gate_threshold: config.gate_threshold(),
            motion_threshold: config.motion_threshold(),
            config,
            tracks: Vec::new(),
            next_id: 1,
            last_stamp: None,
        }
    }

    /// The configuration in use.
    pub fn config(&self) -> &TrackingConfig {
        &self.config
    }

    /// The live tracks, in order of birth.
    pub fn tracks(&self) -> &[Track] {
        &self.tracks
    }

    /// The track with this id, if alive.
    pub fn track(&self, id: u64) -> Option<&Track> {
        self.tracks.iter().find(|track| track.id == id)
    }

    /// Whether a track is moving: confirmed, and its motion score above the χ²₂ quantile
    /// of `motion_certainty`.
    pub fn is_moving(&self, track: &Track) -> bool {
        track.is_confirmed() && track.motion_score() > self.motion_threshold
    }

    /// The motion-test threshold in use.
    pub fn motion_threshold(&self) -> f64 {
        self.motion_threshold
    }

    /// Forgets every track (ids keep increasing: they are never reused).
    pub fn reset(&mut self) {
        self.tracks.clear();
        self.last_stamp = None;
    }

    /// Processes one frame: predicts every track to `stamp` (seconds), associates the
    /// observations (world frame), updates, holds occluded tracks, deletes lost ones and
    /// starts new ones. Returns, for each observation, the track it went to (`None`: it
    /// was not associated and too small to start a track, or tracking is disabled).
    ///
    /// `visibility` answers for the current scan whether a world point can be seen
    /// ([`ScanVisibility`], or a closure).
    pub fn update<V: VisibilityQuery + ?Sized>(
        &mut self,
        stamp: f64,
        observations: &[Observation<'_>],
        visibility: &V,
    ) -> Vec<Option<TrackReport>> {
        let mut reports = vec![None; observations.len()];
        if !self.config.enabled || !stamp.is_finite() {
            return reports;
        }
        let dt = match self.last_stamp {
            Some(last) if stamp > last => stamp - last,
            _ => 0.0,
        };
        if self.last_stamp.is_none_or(|last| stamp > last) {
            self.last_stamp = Some(stamp);
        }
        let config = &self.config;
        let velocity_cap = config.initial_velocity_sigma * config.initial_velocity_sigma;
        for track in &mut self.tracks {
            track.filter.predict(dt, config.acceleration_sigma);
            track
                .filter
                .cap_covariance(MAX_POSITION_VARIANCE, velocity_cap);
            track.age = track.age.saturating_add(1);
            track.history <<= 1;
        }

        // Gate.
        let floor_sq = config.min_measurement_sigma * config.min_measurement_sigma;
        let max_distance_sq = config.max_association_distance * config.max_association_distance;
        let mut pairs = Vec::new();
        // Centroids and inflated covariances of the valid observations, once.
        let candidates: Vec<(usize, Vector2<f64>, Matrix2<f64>)> = observations
            .iter()
            .enumerate()
            .filter(|(_, observation)| observation.is_finite())
            .map(|(o, observation)| {
                (
                    o,
                    observation.mean(),
                    observation.cov() * config.measurement_inflation,
                )
            })
            .collect();
        for (t, track) in self.tracks.iter().enumerate() {
            let predicted = track.centroid_prediction();
            let base = track.filter.position_covariance()
                + track.centroid.cov * config.measurement_inflation
                + Matrix2::identity() * floor_sq;
            for &(o, mean, cov) in &candidates {
                let innovation = mean - predicted;
                if innovation.norm_squared() > max_distance_sq {
                    continue;
                }
                let s = base + cov;
                let distance = mahalanobis_sq(&innovation, &s);
                if distance <= self.gate_threshold {
                    pairs.push((t, o, distance));
                }
            }
        }
        let assigned = gated_assignment(self.tracks.len(), observations.len(), &pairs);
        let mut track_assigned = vec![false; self.tracks.len()];
        let mut observation_assigned = vec![false; observations.len()];
        for &(t, o) in &assigned {
            let (Some(track), Some(observation)) = (self.tracks.get_mut(t), observations.get(o))
            else {
                continue;
            };
            let distance = pairs
                .iter()
                .find(|p| p.0 == t && p.1 == o)
                .map_or(0.0, |p| p.2);
            let measurement = correct(track, observation, stamp, config, visibility);
            if let Some(flag) = track_assigned.get_mut(t) {
                *flag = true;
            }
            if let Some(flag) = observation_assigned.get_mut(o) {
                *flag = true;
            }
            if let Some(slot) = reports.get_mut(o) {
                *slot = Some(report(track, measurement, distance, self.motion_threshold));
            }
        }

        // Unassigned tracks: hold, miss, delete.
        let hits_needed = config.confirmation_hits;
        let window = config.confirmation_window;
        for (track, assigned) in self.tracks.iter_mut().zip(&track_assigned) {
            if *assigned {
                continue;
            }
            match track_visibility(track, visibility) {
                Visibility::Occluded => track.held = true,
                Visibility::Visible => {
                    track.held = false;
                    track.misses = track.misses.saturating_add(1);
                    track.unseen_visible_time += dt;
                }
                Visibility::OutOfView => {
                    track.held = false;
                    track.unseen_visible_time += dt;
                }
            }
        }
        let (deletion_time, hold_time) = (config.deletion_time, config.occlusion_hold_time);
        self.tracks.retain(|track| {
            let unseen = stamp - track.last_hit;
            let lost = track.unseen_visible_time > deletion_time || unseen > hold_time;
            let hopeless = track.status == TrackStatus::Tentative
                && track.hits.saturating_add(window.saturating_sub(track.age)) < hits_needed;
            !(lost || hopeless)
        });

        // Births.
        for (o, observation) in observations.iter().enumerate() {
            if observation_assigned.get(o).copied().unwrap_or(true)
                || observation.size < config.min_birth_points
                || !observation.is_finite()
            {
                continue;
            }
            let track = birth(self.next_id, observation, stamp, config, visibility);
            self.next_id = self.next_id.saturating_add(1);
            if let Some(slot) = reports.get_mut(o) {
                *slot = Some(report(
                    &track,
                    Measurement::Birth,
                    0.0,
                    self.motion_threshold,
                ));
            }
            self.tracks.push(track);
        }
        reports
    }
}

/// How visible a track's predicted extent is: [`Visibility::Occluded`] when its predicted
/// centroid or any of (at most 8 of) its template points, moved by the predicted
/// displacement, is occluded (a partly hidden object may well go unobserved: its cluster
/// splits or shrinks); otherwise the visibility of the predicted centroid.
fn track_visibility<V: VisibilityQuery + ?Sized>(track: &Track, visibility: &V) -> Visibility {
    let centroid = visibility.visibility(track.predicted_centroid());
    if centroid == Visibility::Occluded {
        return centroid;
    }
    if let Some(shape) = &track.shape {
        let shift = track.filter.position() - shape.reference;
        let points = shape.template.points();
        let step = points.len().div_ceil(8).max(1);
        let occluded = points.iter().step_by(step).any(|point| {
            let moved = point + shift;
            visibility.visibility([moved.x, moved.y]) == Visibility::Occluded
        });
        if occluded {
            return Visibility::Occluded;
        }
    }
    centroid
}

/// The axes along which an alignment's displacement is measured, and the direction to
/// freeze (see [`ConstantVelocityFilter::update_projected`]).
///
/// With two constrained directions: the Hessian's axes, nothing frozen. With one (a
/// straight wall): the unconstrained axis is frozen, and it is taken from the
/// observation's own eq. 2 covariance (its major axis) when that is elongated, because the
/// major axis of all the points is steadier from scan to scan than the Hessian's axis from
/// the (subsampled) normals: a frozen axis that turns from scan to scan lets the large
/// variance along the wall leak, a little each scan, into the velocity across it.
fn measurement_axes(
    alignment: &crate::shape::Alignment,
    observation_cov: &Matrix2<f64>,
) -> ([Vector2<f64>; 2], Option<Vector2<f64>>) {
    match alignment.variances {
        [Some(_), Some(_)] => (alignment.axes, None),
        [Some(_), None] => {
            let ([large, small], [major, minor]) = symmetric_eigen2(observation_cov);
            let [constrained, free] = alignment.axes;
            // Use the covariance's axes when they agree with the alignment's (elongated,
            // and within ~6° of the same direction).
            if large > 0.0 && small < 0.01 * large && major.dot(&free).abs() > 0.995 {
                let sign = if minor.dot(&constrained) < 0.0 {
                    -1.0
                } else {
                    1.0
                };
                ([minor * sign, major], Some(major))
            } else {
                ([constrained, free], Some(free))
            }
        }
        _ => (alignment.axes, None),
    }
}

/// `νᵀ S⁻¹ ν`, `+inf` when `S` is not positive definite.
fn mahalanobis_sq(innovation: &Vector2<f64>, s: &Matrix2<f64>) -> f64 {
    let s = symmetrised2(s);
    let determinant = s[(0, 0)] * s[(1, 1)] - s[(0, 1)] * s[(0, 1)];
    if !(determinant.is_finite() && determinant > 0.0 && s[(0, 0)] > 0.0) {
        return f64::INFINITY;
    }
    let (x, y) = (innovation.x, innovation.y);
    let value = (s[(1, 1)] * x * x - 2.0 * s[(0, 1)] * x * y + s[(0, 0)] * y * y) / determinant;
    if value.is_nan() { f64::INFINITY } else { value }
}

fn report(
    track: &Track,
    measurement: Measurement,
    association_distance: f64,
    motion_threshold: f64,
) -> TrackReport {
    let motion_score = track.motion_score();
    TrackReport {
        track_id: track.id,
        measurement,
        position_in_world: track.position(),
        velocity_in_world: track.velocity(),
        velocity_covariance: track.velocity_covariance(),
        motion_score,
        confirmed: track.is_confirmed(),
        moving: track.is_confirmed() && motion_score > motion_threshold,
        association_distance,
    }
}

fn birth<V: VisibilityQuery + ?Sized>(
    id: u64,
    observation: &Observation<'_>,
    stamp: f64,
    config: &TrackingConfig,
    visibility: &V,
) -> Track {
    let mean = observation.mean();
    let floor_sq = config.min_measurement_sigma * config.min_measurement_sigma;
    let position_cov =
        observation.cov() * config.measurement_inflation + Matrix2::identity() * floor_sq;
    let velocity_var = config.initial_velocity_sigma * config.initial_velocity_sigma;
    let mut covariance = Matrix4::zeros();
    covariance
        .fixed_view_mut::<2, 2>(0, 0)
        .copy_from(&position_cov);
    covariance[(2, 2)] = velocity_var;
    covariance[(3, 3)] = velocity_var;
    let shape = (config.shape.enabled
        && observation.points_in_world.len() >= config.shape.min_points)
        .then(|| new_shape_snapshot(mean, observation, config, visibility));
    let mut track = Track {
        id,
        status: TrackStatus::Tentative,
        filter: ConstantVelocityFilter {
            state: Vector4::new(mean.x, mean.y, 0.0, 0.0),
            covariance,
        },
        hits: 1,
        misses: 0,
        age: 1,
        history: 1,
        last_hit: stamp,
        unseen_visible_time: 0.0,
        held: false,
        last_measurement: Measurement::Birth,
        centroid: CentroidSnapshot {
            reference: mean,
            centroid: mean,
            cov: observation.cov(),
        },
        shape,
    };
    if config.confirmation_hits <= 1 {
        track.status = TrackStatus::Confirmed;
    }
    track
}

/// The Kalman update of `track` with `observation`: shape-aware displacement when the
/// alignment succeeds, else the centroid's.
fn correct<V: VisibilityQuery + ?Sized>(
    track: &mut Track,
    observation: &Observation<'_>,
    stamp: f64,
    config: &TrackingConfig,
    visibility: &V,
) -> Measurement {
    let inflation = config.measurement_inflation;
    let mean = observation.mean();
    let predicted = track.filter.position();
    // A compact object (a walker) is measured by its centroid: its few returns on an arc
    // look like a short line to the alignment, which would then refuse to measure the
    // motion along it.
    let extent = {
        let c = observation.cov();
        let half_trace = 0.5 * (c[(0, 0)] + c[(1, 1)]);
        let radius = (0.25 * (c[(0, 0)] - c[(1, 1)]).powi(2) + c[(0, 1)] * c[(0, 1)]).sqrt();
        (12.0 * (half_trace + radius).max(0.0)).sqrt()
    };
    let aligned = if config.shape.enabled && extent >= config.shape.min_extent {
        track.shape.as_ref().and_then(|shape| {
            // Start from the prediction once the velocity is known, from the centroid's
            // displacement before.
            let initial = if track.hits >= 2 {
                predicted - shape.reference
            } else {
                mean - shape.centroid
            };
            let alignment = align_translation(
                &shape.template,
                observation.points_in_world,
                initial,
                &config.shape,
            )?;
            Some((
                shape.reference + alignment.displacement,
                alignment,
                shape.reference,
                shape.ends,
            ))
        })
    } else {
        None
    };
    let floor_sq = config.min_measurement_sigma * config.min_measurement_sigma;
    let measurement = match aligned {
        Some((z, alignment, shape_reference, shape_ends)) => {
            // Only the constrained components are measured (scalar updates along the
            // Hessian's axes), and an unconstrained axis is frozen: nothing is learnt
            // along a wall, not even through the noise in the wall's direction.
            let (axes, frozen) = measurement_axes(&alignment, &observation.cov());
            for (axis, variance) in axes.iter().zip(alignment.variances.iter()) {
                if let Some(variance) = variance {
                    let _ = track.filter.update_projected(
                        axis,
                        axis.dot(&z),
                        variance * inflation + floor_sq,
                        frozen.as_ref(),
                    );
                }
            }
            // Along the unconstrained axis: the displacement of the true ends.
            if let (Some(free), Some((then, then_true))) = (frozen, shape_ends)
                && then.axis.dot(&free).abs() > 0.99
                && let Some((now, now_true)) =
                    observed_ends(observation, Some(then.axis), config, visibility)
            {
                let shifts = [
                    (then_true[0] && now_true[0]).then_some(now.low - then.low),
                    (then_true[1] && now_true[1]).then_some(now.high - then.high),
                ];
                let count = shifts.iter().flatten().count();
                if count > 0 {
                    let count = count as f64;
                    let shift = shifts.iter().flatten().sum::<f64>() / count;
                    let sigma = config.shape.end_sigma;
                    let spacing = then.spacing.max(now.spacing);
                    let variance = 2.0 * (sigma * sigma + spacing * spacing / 12.0) / count
                        * inflation
                        + floor_sq;
                    let axis = then.axis;
                    let _ = track.filter.update_projected(
                        &axis,
                        axis.dot(&shape_reference) + shift,
                        variance,
                        None,
                    );
                }
            }
            Measurement::Shape
        }
        None => {
            let z = track.centroid.reference + (mean - track.centroid.centroid);
            let r = (observation.cov() + track.centroid.cov) * inflation
                + Matrix2::identity() * floor_sq;
            // A failed update (singular or non-finite) keeps the prediction; the hit
            // still counts.
            let _ = track.filter.update_position(z, &r);
            Measurement::Centroid
        }
    };
    let reference = track.filter.position();
    track.centroid = CentroidSnapshot {
        reference,
        centroid: mean,
        cov: observation.cov(),
    };
    if config.shape.enabled && observation.points_in_world.len() >= config.shape.min_points {
        track.shape = Some(new_shape_snapshot(
            reference,
            observation,
            config,
            visibility,
        ));
    }
    track.hits = track.hits.saturating_add(1);
    track.history |= 1;
    track.last_hit = stamp;
    track.unseen_visible_time = 0.0;
    track.held = false;
    track.last_measurement = measurement;
    if track.status == TrackStatus::Tentative
        && track.hits_in_window(config.confirmation_window) >= config.confirmation_hits
    {
        track.status = TrackStatus::Confirmed;
    }
    measurement
}
