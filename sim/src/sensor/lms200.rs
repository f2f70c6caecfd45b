//! The virtual LMS200 taking one scan of a [`Scene`]: every beam cast at its own time,
//! from where the sensor is at that time, against every body where it is at that time.
//!
//! One scan, in stages:
//! 1. **Beams.** Each beam's time, sensor origin (`world_from_sensor(t_beam)`), nominal
//!    direction (the pattern's sensor-frame direction, rotated by the sensor's yaw) and
//!    cast direction (the nominal turned by the bearing noise) and its random draws.
//! 2. **Culling.** The agents, and the parked vehicles the scene's grid puts near the
//!    sensor, that could be within range each get the interval of beams whose rays could
//!    reach them during the scan: their bounding disc seen from the first beam's origin,
//!    inflated by how far it and the sensor can move, how far the sensor can turn, and
//!    the widest bearing perturbation.
//! 3. **Objects.** Each candidate is tested, analytically, against the beams of its
//!    interval at its pose at each beam's time (nominal and cast ray; a ray that misses
//!    the body's bounding disc is not tested further).
//! 4. **Static scene.** Each beam's nominal and cast rays go through the static tree in
//!    one traversal ([`crate::world::static_scene::StaticScene::cast_pair`]), bounded by
//!    the nearest object hit.
//! 5. **Mixed pixels** at depth edges ([`crate::sensor::mixed_pixel`]).
//! 6. **Measurement** ([`RangeModel`], by the configured [`crate::sensor::NoiseModel`];
//!    the `Lms` model takes each beam's incidence and depth-edge flag from the nominal
//!    distances of the beam and its neighbours) and **labels**: the labels describe the
//!    return, i.e. the surface the cast ray hit; a lost return, and a
//!    spurious return of the `Lms` model (a range with no surface behind it), is labelled
//!    [`Class::None`] (instance 0, not moving, not mixed, no velocity).
//!
//! Nothing is allocated per scan but the frame itself: the scratch buffers are reused.

use std::f64::consts::FRAC_PI_4;

use crate::Frame;
use crate::agents::BodyState;
use crate::geometry::{Pose2, Vec2, wrap_angle};
use crate::sensor::mixed_pixel::{SUB_RAYS, footprint_range, sub_ray_offset};
use crate::sensor::noise::{BeamDraws, NoiseStreams};
use crate::sensor::pattern::{PatternError, ScanPattern};
use crate::sensor::range_model::{LmsSweep, RangeModel};
use crate::sensor::{LaserScan, NoiseModel, SensorConfig};
use crate::truth::{BeamTruth, Class, ObjectTruth, ScanTruth};
use crate::world::Scene;
use crate::world::objects::{ObjectMotion, point_velocity, ray_entry_rotated};
use crate::world::shape::BodyShape;
use crate::world::static_scene::PrimitiveProbe;

/// What a ray hit.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Surface {
    /// Nothing within range.
    None,
    /// A static primitive (wall segment or disc; index into the static scene's primitives)
    /// of a static body (index into its bodies).
    Static {
        /// The primitive.
        primitive: usize,
        /// Its body.
        body: usize,
    },
    /// An object (index into the scene's objects).
    Object(usize),
}

/// One beam while a scan is being taken.
#[derive(Clone, Copy, Debug)]
struct Beam {
    /// Simulated time, seconds.
    time: f64,
    /// Sensor origin in the world at `time`.
    origin: Vec2,
    /// World direction of the nominal beam.
    nominal: Vec2,
    /// Angle from the nominal to the cast beam (the bearing noise), radians.
    perturbation: f64,
    /// World direction of the cast beam.
    cast: Vec2,
    /// The beam's random draws.
    draws: BeamDraws,
    /// Distance to the nearest surface along the nominal beam (+inf: none in range).
    nominal_distance: f64,
    /// Distance to the nearest surface along the cast beam (+inf: none in range).
    distance: f64,
    /// The surface the cast beam hit.
    surface: Surface,
    /// Velocity of the point hit, world frame.
    velocity: Vec2,
    /// Speed of the body hit.
    body_speed: f64,
}

/// An object that some beams of the scan may reach: beams `first..=last`.
#[derive(Clone, Copy, Debug)]
struct Candidate {
    object: usize,
    first: usize,
    last: usize,
}

/// An object that may be within range at the first beam, with its state then.
#[derive(Clone, Copy, Debug)]
struct Nearby {
    object: usize,
    state: BodyState,
}

/// A surface prepared for many rays from one beam (the sub-rays of a footprint).
#[derive(Clone, Copy, Debug)]
enum Probe {
    Static(PrimitiveProbe),
    Object {
        shape: BodyShape,
        pose: Pose2,
        rotation: (f64, f64),
    },
}

/// `(sin, cos)` of a small angle by its Taylor series (exact to rounding below 1/64 rad,
/// far cheaper than `sin_cos`), else `sin_cos`.
fn small_sin_cos(angle: f64) -> (f64, f64) {
    if angle.abs() < 1.0 / 64.0 {
        let a2 = angle * angle;
        let sin = angle
            * (1.0 - a2 * (1.0 / 6.0) * (1.0 - a2 * (1.0 / 20.0) * (1.0 - a2 * (1.0 / 42.0))));
        let cos = 1.0
            - a2 * 0.5
                * (1.0 - a2 * (1.0 / 12.0) * (1.0 - a2 * (1.0 / 30.0) * (1.0 - a2 * (1.0 / 56.0))));
        (sin, cos)
    } else {
        angle.sin_cos()
    }
}

/// `v` rotated by the angle whose `(sin, cos)` is given.
#[inline]
pub fn rotate(v: Vec2, (s, c): (f64, f64)) -> Vec2 {
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

/// True when the ray from `origin` along unit `direction` surely misses, within `range`,
/// the disc of `radius` (slightly grown against rounding) at `offset` from the origin.
#[inline]
fn misses_disc(offset: Vec2, radius: f64, direction: Vec2, range: f64) -> bool {
    let along = offset[0] * direction[0] + offset[1] * direction[1];
    let across = offset[0] * direction[1] - offset[1] * direction[0];
    across.abs() > radius || along < -radius || along - radius > range
}

/// The LMS200 model: its pattern, its range model, its random streams and scratch space.
#[derive(Clone, Debug)]
pub struct Lms200 {
    config: SensorConfig,
    pattern: ScanPattern,
    model: RangeModel,
    noise: NoiseStreams,
    moving_speed_threshold: f64,
    /// Unit direction of each beam in the sensor frame.
    directions: Vec<Vec2>,
    /// [`ScanPattern::sweep_duration`].
    sweep_duration: f64,
    /// `(sin, cos)` of each footprint sub-ray's angle from the cast direction.
    sub_rays: [(f64, f64); SUB_RAYS],
    /// Largest turn of the sensor from its first-beam yaw during the scan, radians.
    sensor_turn: f64,
    beams: Vec<Beam>,
    nearby: Vec<Nearby>,
    keys: Vec<usize>,
    candidates: Vec<Candidate>,
    /// Per object: beams labelled on it this scan.
    labelled: Vec<u32>,
    /// Per object: beams whose cast ray meets it within range this scan.
    reachable: Vec<u32>,
    /// Per beam: mixed range, if the beam is a mixed pixel.
    mixed: Vec<Option<f64>>,
    /// Phase hints for [`crate::agents::Trajectory::state_at_hinted`]: the ego's, and each
    /// object's (by index into the scene's objects).
    ego_hint: usize,
    object_hints: Vec<usize>,
}

impl Lms200 {
    /// A sensor of `config`, drawing its noise from `seed`; bodies at or above
    /// `moving_speed_threshold` m/s are labelled moving.
    pub fn new(
        config: &SensorConfig,
        seed: u64,
        moving_speed_threshold: f64,
    ) -> Result<Lms200, PatternError> {
        let pattern = ScanPattern::new(config)?;
        Ok(Lms200 {
            config: config.clone(),
            model: RangeModel::new(config),
            noise: match config.noise_model {
                NoiseModel::Gaussian => NoiseStreams::new(seed),
                NoiseModel::Lms => NoiseStreams::with_lms(seed),
            },
            moving_speed_threshold,
            directions: pattern
                .angles
                .iter()
                .map(|a| {
                    let (s, c) = a.sin_cos();
                    [c, s]
                })
                .collect(),
            sweep_duration: pattern.sweep_duration(),
            sub_rays: std::array::from_fn(|k| {
                small_sin_cos(sub_ray_offset(k, config.beam_divergence.abs()))
            }),
            sensor_turn: 0.0,
            beams: Vec::with_capacity(pattern.beam_count()),
            nearby: Vec::new(),
            keys: Vec::new(),
            candidates: Vec::new(),
            labelled: Vec::new(),
            reachable: Vec::new(),
            mixed: Vec::new(),
            ego_hint: usize::MAX,
            object_hints: Vec::new(),
            pattern,
        })
    }

    /// The beam pattern.
    pub fn pattern(&self) -> &ScanPattern {
        &self.pattern
    }

    /// The range model.
    pub fn range_model(&self) -> &RangeModel {
        &self.model
    }

    /// Unit direction of each beam in the sensor frame (`cos`, `sin` of its bearing). The
    /// world direction of a beam is this [`rotate`]d by `sin_cos` of the sensor's yaw.
    pub fn beam_directions(&self) -> &[Vec2] {
        &self.directions
    }

    /// Scan number `frame`, whose first beam is at time `stamp`. The frame's collisions
    /// are left empty.
    pub fn scan(&mut self, scene: &Scene, frame: u64, stamp: f64) -> Frame {
        self.prepare_beams(scene, stamp);
        self.cull(scene);
        self.cast_objects(scene);
        self.cast_static(scene);
        if self.config.mixed_pixels {
            self.find_mixed_pixels(scene);
        }
        self.assemble(scene, frame, stamp)
    }

    /// Stage 1: beam times, origins, directions and draws.
    fn prepare_beams(&mut self, scene: &Scene, stamp: f64) {
        let sigma_bearing = self.config.sigma_bearing;
        let mount = scene.vehicle_from_sensor;
        self.beams.clear();
        self.sensor_turn = 0.0;
        // The ego's yaw changes only at its waypoints: rotations are computed once per
        // yaw, exactly as `Scene::world_from_sensor` computes them.
        let mut cached_yaw: Option<u64> = None;
        let mut ego_rotation = (0.0, 1.0);
        let mut sensor_rotation = (0.0, 1.0);
        let mut first_sensor_yaw: Option<f64> = None;
        for (&offset, &direction) in self.pattern.time_offsets.iter().zip(&self.directions) {
            let time = stamp + offset;
            let ego = scene.ego.state_at_hinted(time, &mut self.ego_hint).pose;
            if cached_yaw != Some(ego.yaw.to_bits()) {
                cached_yaw = Some(ego.yaw.to_bits());
                ego_rotation = ego.yaw.sin_cos();
                let sensor_yaw = wrap_angle(ego.yaw + mount.yaw);
                sensor_rotation = sensor_yaw.sin_cos();
                let first = *first_sensor_yaw.get_or_insert(sensor_yaw);
                self.sensor_turn = self.sensor_turn.max(wrap_angle(sensor_yaw - first).abs());
            }
            let (s, c) = ego_rotation;
            let origin = [
                ego.x + c * mount.x - s * mount.y,
                ego.y + s * mount.x + c * mount.y,
            ];
            let nominal = rotate(direction, sensor_rotation);
            let draws = self.noise.next_beam();
            let perturbation = sigma_bearing * draws.bearing;
            let cast = if perturbation == 0.0 {
                nominal
            } else {
                rotate(nominal, small_sin_cos(perturbation))
            };
            self.beams.push(Beam {
                time,
                origin,
                nominal,
                perturbation,
                cast,
                draws,
                nominal_distance: f64::INFINITY,
                distance: f64::INFINITY,
                surface: Surface::None,
                velocity: [0.0, 0.0],
                body_speed: 0.0,
            });
        }
    }

    /// Stage 2: the objects some beam may reach, each with its beam interval; and every
    /// object that may be within range at the first beam, with its state then.
    fn cull(&mut self, scene: &Scene) {
        self.candidates.clear();
        self.nearby.clear();
        let Some(first) = self.beams.first().copied() else {
            return;
        };
        let max_range = self.model.max_range;
        // The largest distance is the root of the largest square (the root is monotone).
        let sensor_motion = self
            .beams
            .iter()
            .map(|b| {
                let (dx, dy) = (b.origin[0] - first.origin[0], b.origin[1] - first.origin[1]);
                dx * dx + dy * dy
            })
            .fold(0.0, f64::max)
            .sqrt();
        let half_footprint = if self.config.mixed_pixels {
            0.5 * self.config.beam_divergence.abs()
        } else {
            0.0
        };
        let perturbation = self
            .beams
            .iter()
            .map(|b| b.perturbation.abs())
            .fold(0.0, f64::max)
            + half_footprint;
        let span = self.sweep_duration;
        let reach_of =
            |radius: f64, max_speed: f64| radius + max_speed * span + sensor_motion + 1e-6;
        let within = |state: &BodyState, reach: f64| {
            let (dx, dy) = (
                state.pose.x - first.origin[0],
                state.pose.y - first.origin[1],
            );
            (dx * dx + dy * dy).sqrt() - reach <= max_range
        };
        self.object_hints.resize(scene.objects.len(), usize::MAX);
        for ((object, scene_object), hint) in
            scene.objects.iter().enumerate().zip(&mut self.object_hints)
        {
            if !scene_object.is_parked() {
                let state = match &scene_object.motion {
                    ObjectMotion::Route(trajectory) => trajectory.state_at_hinted(first.time, hint),
                    _ => scene_object.state_at(first.time),
                };
                let max_speed = scene_object.max_speed();
                // Most agents are far out of range: a cheap bound on the radius (a larger
                // reach) rules them out first.
                if !within(
                    &state,
                    reach_of(scene_object.shape.radius_bound(), max_speed),
                ) {
                    continue;
                }
                let reach = reach_of(scene_object.shape.bounding_radius(), max_speed);
                if within(&state, reach) {
                    self.nearby.push(Nearby { object, state });
                }
            }
        }
        self.keys.clear();
        scene.parked_grid.query(
            first.origin,
            max_range + reach_of(scene.parked_radius, 0.0) + 1e-6,
            &mut self.keys,
        );
        for &object in &self.keys {
            if let Some(scene_object) = scene.objects.get(object)
                && let ObjectMotion::Parked(pose) = scene_object.motion
            {
                let state = BodyState {
                    pose,
                    velocity: [0.0, 0.0],
                    yaw_rate: 0.0,
                };
                if within(&state, reach_of(scene_object.shape.bounding_radius(), 0.0)) {
                    self.nearby.push(Nearby { object, state });
                }
            }
        }
        self.nearby.sort_unstable_by_key(|n| n.object);

        let n = self.beams.len();
        let (angle_min, increment) = (self.pattern.angle_min(), self.pattern.angle_increment);
        let first_sensor_yaw = scene.world_from_sensor(first.time).yaw;
        for nearby in &self.nearby {
            let Some(object) = scene.objects.get(nearby.object) else {
                continue;
            };
            let centre = nearby.state.pose;
            let offset = [centre.x - first.origin[0], centre.y - first.origin[1]];
            let distance = (offset[0] * offset[0] + offset[1] * offset[1]).sqrt();
            let reach = reach_of(object.shape.bounding_radius(), object.max_speed());
            if distance - reach > max_range {
                continue;
            }
            let all = Candidate {
                object: nearby.object,
                first: 0,
                last: n.saturating_sub(1),
            };
            if distance <= reach {
                self.candidates.push(all);
                continue;
            }
            let half_width = (reach / distance).asin() + self.sensor_turn + perturbation;
            if half_width >= FRAC_PI_4 {
                self.candidates.push(all);
                continue;
            }
            // Half-widths below π/4 keep the interval clear of the ±π seam within the
            // field of view (|bearing| ≤ π/2), so no wrapping is needed.
            let bearing = wrap_angle(offset[1].atan2(offset[0]) - first_sensor_yaw);
            let lo_index = ((bearing - half_width - angle_min) / increment)
                .ceil()
                .max(0.0);
            let hi_index = ((bearing + half_width - angle_min) / increment).floor();
            if hi_index < lo_index || lo_index >= n as f64 {
                continue;
            }
            self.candidates.push(Candidate {
                object: nearby.object,
                first: lo_index as usize,
                last: (hi_index as usize).min(n.saturating_sub(1)),
            });
        }
    }

    /// Stage 3: analytic casts against the candidates at their per-beam poses.
    fn cast_objects(&mut self, scene: &Scene) {
        let max_range = self.model.max_range;
        let noiseless = self.config.sigma_bearing == 0.0;
        self.reachable.clear();
        self.reachable.resize(scene.objects.len(), 0);
        for candidate in &self.candidates {
            let Some(object) = scene.objects.get(candidate.object) else {
                continue;
            };
            let Some(beams) = self.beams.get_mut(candidate.first..=candidate.last) else {
                continue;
            };
            // Grown a little so that rounding never skips a grazing hit.
            let radius = object.shape.bounding_radius() * (1.0 + 1e-9) + 1e-9;
            let mut cached_yaw: Option<u64> = None;
            let mut rotation = (0.0, 1.0);
            for beam in beams {
                let state = object.state_at(beam.time);
                let offset = [state.pose.x - beam.origin[0], state.pose.y - beam.origin[1]];
                let cast_misses = misses_disc(offset, radius, beam.cast, max_range);
                let nominal_misses =
                    noiseless || misses_disc(offset, radius, beam.nominal, max_range);
                if cast_misses && nominal_misses {
                    continue;
                }
                if cached_yaw != Some(state.pose.yaw.to_bits()) {
                    cached_yaw = Some(state.pose.yaw.to_bits());
                    rotation = state.pose.yaw.sin_cos();
                }
                let entry = |direction: Vec2| {
                    ray_entry_rotated(&object.shape, &state.pose, rotation, beam.origin, direction)
                };
                let cast = if cast_misses { None } else { entry(beam.cast) };
                let nominal = if noiseless {
                    cast
                } else if nominal_misses {
                    None
                } else {
                    entry(beam.nominal)
                };
                if let Some(d) = nominal
                    && d <= max_range
                {
                    beam.nominal_distance = beam.nominal_distance.min(d);
                }
                if let Some(d) = cast
                    && d <= max_range
                {
                    if let Some(count) = self.reachable.get_mut(candidate.object) {
                        *count += 1;
                    }
                    if d < beam.distance {
                        set_object_hit(beam, candidate.object, &state, d);
                    }
                }
            }
        }
    }

    /// Stage 4: the static scene, nearer than any object hit.
    fn cast_static(&mut self, scene: &Scene) {
        let max_range = self.model.max_range;
        let noiseless = self.config.sigma_bearing == 0.0;
        for beam in &mut self.beams {
            let nominal_bound = beam.nominal_distance.min(max_range);
            let cast_bound = beam.distance.min(max_range);
            let (cast, nominal) = if noiseless {
                let hit = scene.statics.cast(beam.origin, beam.cast, cast_bound);
                (hit, hit)
            } else {
                scene.statics.cast_pair(
                    beam.origin,
                    beam.cast,
                    cast_bound,
                    beam.nominal,
                    nominal_bound,
                )
            };
            if let Some(hit) = nominal {
                beam.nominal_distance = beam.nominal_distance.min(hit.distance);
            }
            if let Some(hit) = cast
                && hit.distance <= beam.distance
            {
                beam.distance = hit.distance;
                beam.surface = Surface::Static {
                    primitive: hit.primitive,
                    body: hit.body,
                };
                beam.velocity = [0.0, 0.0];
                beam.body_speed = 0.0;
            }
        }
    }

    /// Stage 5: mixed ranges of the beams whose footprint straddles a depth edge.
    fn find_mixed_pixels(&mut self, scene: &Scene) {
        let min_depth = self.config.mixed_pixel_min_depth;
        let divergence = self.config.beam_divergence.abs();
        let max_range = self.model.max_range;
        self.mixed.clear();
        self.mixed.resize(self.beams.len(), None);
        for (index, beam) in self.beams.iter().enumerate() {
            if !beam.distance.is_finite() {
                continue;
            }
            let neighbour = |i: Option<usize>| {
                i.and_then(|i| self.beams.get(i))
                    .filter(|n| {
                        // A jump between two points of one primitive (one straight wall,
                        // one convex body) is a slanted surface, not an edge.
                        n.surface != beam.surface
                            && n.distance.is_finite()
                            && (n.distance - beam.distance).abs() > min_depth
                    })
                    .map(|n| n.surface)
            };
            let before = neighbour(index.checked_sub(1));
            let after = neighbour(Some(index + 1));
            if before.is_none() && after.is_none() {
                continue;
            }
            // Sub-ray by sub-ray, the nearest hit within range (+inf: none) and the key (0:
            // the beam's surface, 1: the one before, 2: the one after) of the surface hit,
            // taking the surfaces in key order and a later one only when strictly nearer.
            let directions: [Vec2; SUB_RAYS] =
                std::array::from_fn(|k| rotate(beam.cast, self.sub_rays[k]));
            let mut nearest = [f64::INFINITY; SUB_RAYS];
            let mut keys = [0usize; SUB_RAYS];
            for (key, surface) in [Some(beam.surface), before, after].into_iter().enumerate() {
                // The surface after, when it is the one before, is never strictly nearer.
                if key == 2 && surface == before {
                    continue;
                }
                let Some(probe) = surface.and_then(|s| probe(scene, s, beam.origin, beam.time))
                else {
                    continue;
                };
                for ((best, best_key), &direction) in
                    nearest.iter_mut().zip(&mut keys).zip(&directions)
                {
                    // `d <= max_range` also keeps out NaN, and any hit kept is below +inf.
                    if let Some(d) = probe.distance(beam.origin, direction)
                        && d <= max_range
                        && d < *best
                    {
                        *best = d;
                        *best_key = key;
                    }
                }
            }
            let sample = |k: usize, _offset: f64| {
                let (&d, &key) = (nearest.get(k)?, keys.get(k)?);
                (d < f64::INFINITY).then_some((d, key))
            };
            if let Some(slot) = self.mixed.get_mut(index) {
                *slot = footprint_range(sample, divergence, min_depth);
            }
        }
    }

    /// Stage 6: measured ranges, per-beam labels, object truth.
    fn assemble(&mut self, scene: &Scene, frame: u64, stamp: f64) -> Frame {
        let n = self.beams.len();
        let mut ranges = Vec::with_capacity(n);
        let mut truth = BeamTruth {
            time_offset: Vec::with_capacity(n),
            true_range: Vec::with_capacity(n),
            class_id: Vec::with_capacity(n),
            instance_id: Vec::with_capacity(n),
            moving: Vec::with_capacity(n),
            velocity: Vec::with_capacity(n),
            mixed: Vec::with_capacity(n),
        };
        self.labelled.clear();
        self.labelled.resize(scene.objects.len(), 0);
        let increment = self.pattern.angle_increment;
        let min_depth = self.config.mixed_pixel_min_depth;
        let mut sweep = LmsSweep::default();
        for (index, beam) in self.beams.iter().enumerate() {
            let mixed = self
                .mixed
                .get(index)
                .copied()
                .flatten()
                .filter(|_| self.config.mixed_pixels)
                // The `Lms` model keeps a straddling footprint's mixed range with its
                // probability, else the beam reports the surface its ray hit.
                .filter(|_| {
                    self.model
                        .lms
                        .is_none_or(|lms| beam.draws.lms.mixed_select < lms.mixed_pixel_probability)
                });
            let (class, instance, reflectivity) = match beam.surface {
                Surface::None => (Class::None, 0, 0.0),
                Surface::Static { body, .. } => scene
                    .statics
                    .bodies()
                    .get(body)
                    .map_or((Class::None, 0, 0.0), |b| {
                        (b.class, b.instance_id, b.reflectivity)
                    }),
                Surface::Object(object) => scene
                    .objects
                    .get(object)
                    .map_or((Class::None, 0, 0.0), |o| {
                        (o.class, o.instance_id, o.reflectivity)
                    }),
            };
            let distance = mixed.unwrap_or(beam.distance);
            let (range, spurious) = match &self.model.lms {
                None => {
                    let range = if class == Class::None {
                        f32::INFINITY
                    } else {
                        self.model.measure(
                            distance,
                            reflectivity,
                            beam.draws.range,
                            beam.draws.dropout,
                        )
                    };
                    (range, false)
                }
                Some(lms) => {
                    let (tan_incidence, edge) =
                        neighbourhood(&self.beams, index, increment, min_depth);
                    let distance = if class == Class::None {
                        f64::INFINITY
                    } else {
                        distance
                    };
                    let measured = self.model.measure_lms(
                        lms,
                        &mut sweep,
                        distance,
                        reflectivity,
                        tan_incidence,
                        edge,
                        &beam.draws,
                    );
                    (measured.range, measured.spurious)
                }
            };
            // A spurious return has no surface behind it: labelled as no return.
            let returned = range.is_finite() && !spurious;
            ranges.push(range);
            truth.time_offset.push((beam.time - stamp) as f32);
            truth.true_range.push(beam.nominal_distance as f32);
            truth.mixed.push(returned && mixed.is_some());
            if returned {
                if let Surface::Object(object) = beam.surface
                    && let Some(count) = self.labelled.get_mut(object)
                {
                    *count += 1;
                }
                truth.class_id.push(class.id());
                truth.instance_id.push(instance);
                truth
                    .moving
                    .push(beam.body_speed >= self.moving_speed_threshold);
                truth
                    .velocity
                    .push([beam.velocity[0] as f32, beam.velocity[1] as f32]);
            } else {
                truth.class_id.push(Class::None.id());
                truth.instance_id.push(0);
                truth.moving.push(false);
                truth.velocity.push([0.0, 0.0]);
            }
        }

        let first_time = stamp;
        let last_time = stamp + self.sweep_duration;
        let world_from_sensor_first = scene.world_from_sensor(first_time);
        let ego = scene.ego_state(first_time);
        let objects = self.object_truth(scene, &world_from_sensor_first, first_time);
        Frame {
            scan: LaserScan {
                frame,
                stamp,
                angle_min: self.pattern.angle_min() as f32,
                angle_max: self.pattern.angle_max() as f32,
                angle_increment: self.pattern.angle_increment as f32,
                time_increment: self.pattern.time_increment as f32,
                scan_time: (1.0 / self.pattern.scan_rate_hz) as f32,
                range_min: self.model.range_min as f32,
                range_max: self.model.max_range as f32,
                ranges,
            },
            truth: ScanTruth {
                world_from_sensor_first,
                world_from_sensor_last: scene.world_from_sensor(last_time),
                ego_velocity: ego.velocity,
                ego_yaw_rate: ego.yaw_rate,
                beams: truth,
                objects,
                collisions: Vec::new(),
            },
        }
    }

    /// Truth of every object whose centre is within range of the sensor at the first beam
    /// (the candidates of stage 2 include every such object).
    fn object_truth(
        &self,
        scene: &Scene,
        world_from_sensor: &Pose2,
        time: f64,
    ) -> Vec<ObjectTruth> {
        let sensor_from_world = world_from_sensor.inverse();
        let origin = world_from_sensor.translation();
        let same_time = self.beams.first().is_some_and(|b| b.time == time);
        let mut objects = Vec::new();
        for nearby in &self.nearby {
            let Some(object) = scene.objects.get(nearby.object) else {
                continue;
            };
            let state = if same_time {
                nearby.state
            } else {
                object.state_at(time)
            };
            let pose = state.pose;
            if (pose.x - origin[0]).hypot(pose.y - origin[1]) > self.model.max_range {
                continue;
            }
            let beams = self.labelled.get(nearby.object).copied().unwrap_or(0);
            let reachable = self.reachable.get(nearby.object).copied().unwrap_or(0);
            let (length, width) = object.shape.extents();
            let speed = state.speed();
            objects.push(ObjectTruth {
                instance_id: object.instance_id,
                class: object.class,
                pose_in_sensor: sensor_from_world.compose(&pose),
                pose_in_world: pose,
                length,
                width,
                velocity_in_world: state.velocity,
                velocity_in_sensor: sensor_from_world.transform_vector(state.velocity),
                speed,
                moving: speed >= self.moving_speed_threshold,
                beams,
                visible_fraction: if reachable > 0 {
                    f64::from(beams) / f64::from(reachable)
                } else {
                    0.0
                },
            });
        }
        objects
    }
}

/// The `Lms` model's view of beam `index`'s surroundings, from the nominal (true)
/// distances: the tangent of its incidence angle, and whether it is next to a depth edge.
///
/// In polar coordinates any surface has `tan α = (dd/dθ) / d` (for a plane,
/// `d(θ) = p / cos(θ - θn)` gives exactly `tan(θ - θn)`), estimated from the neighbours on
/// the same surface (`Surface` value), `increment` radians apart: the central difference
/// `|d_{i+1} - d_{i-1}| / (2 d_i Δθ)`, one-sided `|d_{i±1} - d_i| / (d_i Δθ)` with one such
/// neighbour, 0 with none (or without a surface). The beam is next to a depth edge when a
/// neighbour has no surface or a true distance more than `min_depth` from its own.
///
/// In interlaced and 0.25° scans the neighbours come from other partial scans (mirror
/// turns): a moving sensor shifts their distances, which this reads as incidence or edges.
fn neighbourhood(beams: &[Beam], index: usize, increment: f64, min_depth: f64) -> (f64, bool) {
    let Some(beam) = beams.get(index) else {
        return (0.0, false);
    };
    let d = beam.nominal_distance;
    let before = index.checked_sub(1).and_then(|i| beams.get(i));
    let after = beams.get(index + 1);
    let edge = [before, after].into_iter().flatten().any(|n| {
        // Written so that NaN (two infinite distances) counts as a jump.
        let level = (n.nominal_distance - d).abs() <= min_depth;
        n.surface == Surface::None || !level
    });
    if beam.surface == Surface::None || !(d.is_finite() && d > 0.0) {
        return (0.0, edge);
    }
    let same = |n: Option<&Beam>| {
        n.filter(|n| n.surface == beam.surface && n.nominal_distance.is_finite())
            .map(|n| n.nominal_distance)
    };
    let tan_incidence = match (same(before), same(after)) {
        (Some(a), Some(b)) => (b - a).abs() / (2.0 * d * increment),
        (Some(n), None) | (None, Some(n)) => (n - d).abs() / (d * increment),
        (None, None) => 0.0,
    };
    (tan_incidence, edge)
}

fn set_object_hit(beam: &mut Beam, object: usize, state: &BodyState, distance: f64) {
    let point = [
        beam.origin[0] + distance * beam.cast[0],
        beam.origin[1] + distance * beam.cast[1],
    ];
    beam.distance = distance;
    beam.surface = Surface::Object(object);
    beam.velocity = point_velocity(state, point);
    beam.body_speed = state.speed();
}

/// A surface ready for the sub-rays of a beam from `origin` at time `time`; `None` for no
/// surface.
fn probe(scene: &Scene, surface: Surface, origin: Vec2, time: f64) -> Option<Probe> {
    match surface {
        Surface::None => None,
        Surface::Static { primitive, .. } => scene
            .statics
            .probe_primitive(primitive, origin)
            .map(Probe::Static),
        Surface::Object(object) => scene.objects.get(object).map(|object| {
            let pose = object.state_at(time).pose;
            Probe::Object {
                shape: object.shape,
                pose,
                rotation: pose.yaw.sin_cos(),
            }
        }),
    }
}

impl Probe {
    /// Distance along a ray from the probe's origin to its surface.
    #[inline]
    fn distance(&self, origin: Vec2, direction: Vec2) -> Option<f64> {
        match self {
            Probe::Static(primitive) => primitive.cast(direction),
            Probe::Object {
                shape,
                pose,
                rotation,
            } => ray_entry_rotated(shape, pose, *rotation, origin, direction),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{Beam, Surface, neighbourhood};
    use crate::sensor::noise::{BeamDraws, LmsDraws};

    /// A beam at `distance` on `surface`.
    fn beam(distance: f64, surface: Surface) -> Beam {
        Beam {
            time: 0.0,
            origin: [0.0, 0.0],
            nominal: [1.0, 0.0],
            perturbation: 0.0,
            cast: [1.0, 0.0],
            draws: BeamDraws {
                bearing: 0.0,
                range: 0.0,
                dropout: 0.0,
                lms: LmsDraws::default(),
            },
            nominal_distance: distance,
            distance,
            surface,
            velocity: [0.0, 0.0],
            body_speed: 0.0,
        }
    }

    #[test]
    fn the_incidence_is_the_relative_slope_of_the_distances_on_one_surface() {
        // A plane 5 m from the origin with its normal at -0.3 rad, seen at 0.02 rad steps:
        // d(θ) = 5 / cos(θ + 0.3), incidence |θ + 0.3|.
        let wall = Surface::Static {
            primitive: 3,
            body: 1,
        };
        let step = 0.02;
        let d = |k: usize| 5.0 / (k as f64 * step + 0.3).cos();
        let mut beams: Vec<Beam> = (0..6).map(|k| beam(d(k), wall)).collect();
        // Central difference: tan(0.34) to O(Δθ²).
        let (tan, edge) = neighbourhood(&beams, 2, step, 0.1);
        assert!((tan - 0.34_f64.tan()).abs() < 1e-3, "{tan}");
        assert!(!edge);
        // The first beam has one neighbour: one-sided, tan(0.3) to first order (the error is
        // about Δθ/2 · d''/d = 0.01 · (1 + 2 tan² 0.3) = 0.012).
        let (tan, _) = neighbourhood(&beams, 0, step, 0.1);
        assert!(((d(1) - d(0)) / (d(0) * step) - tan).abs() < 1e-12);
        assert!((tan - 0.3_f64.tan()).abs() < 0.015, "{tan}");
        // A neighbour on another surface does not count; one with none is an edge.
        beams[3].surface = Surface::Object(0);
        beams[1].surface = Surface::None;
        beams[1].nominal_distance = f64::INFINITY;
        let (tan, edge) = neighbourhood(&beams, 2, step, 0.1);
        assert_eq!(tan, 0.0);
        assert!(edge);
        // A neighbour on another surface more than `min_depth` away is an edge; the one on
        // the beam's surface gives the one-sided slope.
        beams[3].surface = wall;
        beams[5].nominal_distance = d(5) + 0.2;
        beams[5].surface = Surface::Object(0);
        let (tan, edge) = neighbourhood(&beams, 4, step, 0.1);
        assert!(((d(4) - d(3)) / (d(4) * step) - tan).abs() < 1e-12);
        assert!(edge);
        // No surface: no incidence.
        assert_eq!(neighbourhood(&beams, 1, step, 0.1).0, 0.0);
    }
}
