//! Scenario files: the data that drives a simulation (RON, serde).
//!
//! The types here are plain data, exactly as written in a scenario file. Loading
//! ([`load`], [`parse`]) reports syntax errors with file, line and column; validation
//! ([`validate`]) reports every semantic problem at once, each with the path of the
//! offending field (`agents[3].speed`). The format is documented for people in
//! `scenarios/README.md`; every default below is listed there too.
//!
//! Units: metres, seconds, metres per second, radians — except the LMS200's discrete
//! settings, which are named in degrees as the device names them (`fov_deg`,
//! `resolution_deg`).

mod load;
mod params;
mod source_lines;
mod validate;

pub use load::{
    LoadError, ScenarioError, load, load_and_validate, parse, parse_and_validate, read_text,
};
pub use params::{Reference, Template, parse_override};
pub use validate::{Issue, ValidationErrors, validate, validate_source};

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::geometry::Vec2;
use crate::sensor::SensorConfig;

/// The longest simulated duration a scenario (or `--duration`) may ask for, seconds: 24 h
/// of simulated time (at 75 scans/s, 6.5 million scans).
pub const MAX_DURATION: f64 = 86_400.0;

/// The most agents a scenario may have: 20,000 (the largest generated city, 30 × 30
/// blocks of heavy traffic, has 6,300; a million took `check` 8–16 s and 569 MB, and
/// `simulate` 2 GB for one simulated second).
pub const MAX_AGENTS: usize = 20_000;

/// The largest scenario file that is read, bytes: 64 MiB (the largest generated city is
/// 14 MB). Larger files are refused before they are parsed.
pub const MAX_FILE_BYTES: u64 = 64 << 20;

/// What is wrong with `duration` as a simulated duration (positive, finite, at most
/// [`MAX_DURATION`]), the rule it breaks as the end of a message naming the field; `None`
/// when it is valid.
///
/// ```
/// use sim::scenario::duration_problem;
/// assert_eq!(duration_problem(30.0), None);
/// assert_eq!(duration_problem(-5.0).as_deref(), Some("must be a positive number of seconds"));
/// assert!(duration_problem(1e12).is_some_and(|m| m.starts_with("must be at most 86400 s")));
/// ```
pub fn duration_problem(duration: f64) -> Option<String> {
    if !(duration.is_finite() && duration > 0.0) {
        Some("must be a positive number of seconds".to_owned())
    } else if duration > MAX_DURATION {
        Some(format!(
            "must be at most {MAX_DURATION} s (24 h of simulated time)"
        ))
    } else {
        None
    }
}

/// A complete scenario: world, agents, ego vehicle and sensor.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name, used in reports and manifests.
    pub name: String,
    /// What the scenario is for (free text).
    #[serde(default)]
    pub description: String,
    /// Simulated duration, seconds (> 0, at most [`MAX_DURATION`]).
    pub duration: f64,
    /// Seed of every random draw (sensor noise, dropouts); the command line may override it.
    #[serde(default)]
    pub seed: u64,
    /// The laser scanner. Defaults are the LMS200's.
    #[serde(default)]
    pub sensor: SensorConfig,
    /// The vehicle that carries the sensor.
    pub ego: Ego,
    /// Static structure: buildings, street furniture, parked vehicles.
    #[serde(default)]
    pub world: World,
    /// Moving road users.
    #[serde(default)]
    pub agents: Vec<Agent>,
    /// Ground-truth labelling settings.
    #[serde(default)]
    pub truth: TruthConfig,
    /// Physics settings (rate of the rapier step used for contacts).
    #[serde(default)]
    pub physics: PhysicsConfig,
    /// Parameters of the behaviour models (IDM car following, social-force walking).
    #[serde(default)]
    pub behaviours: BehaviourConfig,
    /// Named numeric parameters with their defaults: `"ego.speed": 8.0`. The file uses
    /// them as `$ego.speed` wherever a number goes; the command line overrides them
    /// (`--set ego.speed=12.5`). See [`Template`].
    #[serde(default)]
    pub params: BTreeMap<String, f64>,
    /// What must hold when the scenario is run and scored (`urbanscan test`).
    #[serde(default)]
    pub expect: Vec<Expectation>,
}

/// Static structure of the scene.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct World {
    /// Building footprints.
    #[serde(default)]
    pub buildings: Vec<Building>,
    /// Poles, trees, bins, bus shelters.
    #[serde(default)]
    pub furniture: Vec<Furniture>,
    /// Parked vehicles (class car, never moving).
    #[serde(default)]
    pub parked: Vec<Parked>,
    /// Traffic lights: agents driven by the IDM stop at their stop lines on red.
    #[serde(default)]
    pub traffic_lights: Vec<TrafficLight>,
}

/// A traffic light: a stop line at `position` with a fixed cycle green → amber → red.
///
/// It applies to every agent of behaviour [`Behaviour::Idm`] whose path passes within
/// [`TrafficLight::reach`] of `position`; such an agent brakes for the stop line (the
/// point of its path nearest `position`) while the light is red, and while it is amber
/// if it can still stop comfortably. Scripted agents and the ego ignore lights (give them
/// stops).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrafficLight {
    /// Optional name, for messages.
    #[serde(default)]
    pub name: String,
    /// A point of the stop line, metres.
    pub position: Vec2,
    /// How far from `position` a path may pass and still be governed by the light, m
    /// (default 3).
    #[serde(default = "default_light_reach")]
    pub reach: f64,
    /// Green phase, s (> 0).
    pub green: f64,
    /// Amber phase, s (≥ 0; default 3).
    #[serde(default = "default_amber")]
    pub amber: f64,
    /// Red phase, s (> 0).
    pub red: f64,
    /// Time into the cycle at t = 0, s (the cycle starts with green; default 0).
    #[serde(default)]
    pub offset: f64,
}

fn default_light_reach() -> f64 {
    3.0
}

fn default_amber() -> f64 {
    3.0
}

/// The phase of a traffic light.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LightPhase {
    /// Go.
    Green,
    /// Stop if you can.
    Amber,
    /// Stop.
    Red,
}

impl TrafficLight {
    /// Length of one cycle, s.
    pub fn cycle(&self) -> f64 {
        self.green + self.amber + self.red
    }

    /// The phase at time `t`, s (green for a light of zero cycle).
    pub fn phase_at(&self, t: f64) -> LightPhase {
        let cycle = self.cycle();
        if !(cycle.is_finite() && cycle > 0.0) {
            return LightPhase::Green;
        }
        let into = (t + self.offset).rem_euclid(cycle);
        if into < self.green {
            LightPhase::Green
        } else if into < self.green + self.amber {
            LightPhase::Amber
        } else {
            LightPhase::Red
        }
    }
}

/// A building: a footprint that blocks beams and agents.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Building {
    /// Optional name, for messages.
    #[serde(default)]
    pub name: String,
    /// Its outline.
    pub footprint: Footprint,
    /// Diffuse reflectivity (remission) in (0, 1]; default 0.8.
    #[serde(default)]
    pub reflectivity: Option<f64>,
}

/// A footprint outline in world coordinates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Footprint {
    /// A rectangle centred at `center` (m), `size` = (length along its x, width), rotated by `yaw` (rad).
    Rect {
        /// Centre, metres.
        center: Vec2,
        /// (length, width), metres.
        size: Vec2,
        /// Rotation, radians.
        #[serde(default)]
        yaw: f64,
    },
    /// A simple polygon (concave allowed, not self-intersecting), vertices in either winding, not repeated at the end.
    Polygon(Vec<Vec2>),
}

/// Street furniture kinds, each with a default shape.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum FurnitureKind {
    /// Lamp post or sign pole: disc of radius 0.08 m.
    Pole,
    /// Tree trunk: disc of radius 0.25 m.
    Tree,
    /// Litter bin: disc of radius 0.3 m.
    Bin,
    /// Bus shelter: 3.0 × 1.5 m box (modelled as its solid back wall footprint).
    BusShelter,
}

/// One piece of street furniture.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Furniture {
    /// What it is.
    pub kind: FurnitureKind,
    /// Position of its centre, metres.
    pub position: Vec2,
    /// Rotation, radians (matters for boxes).
    #[serde(default)]
    pub yaw: f64,
    /// Override of the kind's default shape.
    #[serde(default)]
    pub shape: Option<Shape>,
}

/// A parked vehicle: class car, never moving.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Parked {
    /// Centre, metres.
    pub position: Vec2,
    /// Heading, radians.
    #[serde(default)]
    pub yaw: f64,
    /// Override of the car's default 4.5 × 1.8 m box.
    #[serde(default)]
    pub shape: Option<Shape>,
    /// Reflectivity in (0, 1]; default 0.5.
    #[serde(default)]
    pub reflectivity: Option<f64>,
}

/// A body outline in its own frame (centred, x forward).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Shape {
    /// A box of `length` along x by `width` along y, metres.
    Box {
        /// Along x, metres.
        length: f64,
        /// Along y, metres.
        width: f64,
    },
    /// A disc, metres.
    Circle {
        /// Radius, metres.
        radius: f64,
    },
}

/// A moving road user.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Agent {
    /// Optional name, for messages.
    #[serde(default)]
    pub name: String,
    /// `"car"`, `"bike"` or `"pedestrian"` (validated, so that an unknown class is
    /// reported with every other problem rather than stopping the parse).
    pub class: String,
    /// Override of the class's default shape (car 4.5 × 1.8 m box, bike 1.8 × 0.6 m box,
    /// pedestrian disc of radius 0.25 m).
    #[serde(default)]
    pub shape: Option<Shape>,
    /// Waypoints, metres; at least two. The body heads along the current segment.
    pub route: Vec<Vec2>,
    /// Speed along the route.
    pub speed: SpeedProfile,
    /// Stops at waypoints, each with its duration.
    #[serde(default)]
    pub stops: Vec<Stop>,
    /// Time at which the body starts moving (it waits at the first waypoint before), s.
    #[serde(default)]
    pub start_time: f64,
    /// When true the route is driven again from its start after the last waypoint
    /// (closed back to the first waypoint when they differ).
    #[serde(default)]
    pub looping: bool,
    /// Reflectivity in (0, 1]; default per class (car 0.5, bike 0.4, pedestrian 0.3).
    #[serde(default)]
    pub reflectivity: Option<f64>,
    /// How it moves: along its script (default), as a driver following the vehicle ahead,
    /// or as a pedestrian avoiding others.
    #[serde(default)]
    pub behaviour: Behaviour,
    /// What starts it moving, besides `start_time` (it starts at the later of the two).
    #[serde(default)]
    pub trigger: Option<Trigger>,
    /// Where along its route it starts, metres of path from the first waypoint (behaviours
    /// `Idm` and `Social` only; default 0). On a looping route any offset wraps round.
    #[serde(default)]
    pub route_offset: f64,
}

/// How an agent moves.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Behaviour {
    /// Along its route at its speed profile, whatever is around it: an exact, analytic
    /// motion.
    #[default]
    Scripted,
    /// Intelligent driver model (Treiber, Hennecke and Helbing 2000) along its route: the
    /// speed profile gives the desired speed; it brakes for whatever stands on its path
    /// ahead (other agents, the ego), for red lights, for its stops and for the end of
    /// its route. Cars and bikes.
    Idm,
    /// Social force (Helbing and Molnár 1995): walks towards its waypoints at the
    /// profile's speed, pushed away from other road users and the ego. Pedestrians.
    Social,
}

/// What starts an agent moving.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Trigger {
    /// When the ego vehicle's reference point comes within this many metres of the
    /// agent's start position.
    EgoWithin(f64),
    /// At this time, s.
    At(f64),
}

/// The two gating schemes the paper compares.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Scheme {
    /// NIS chi-square gate on the Gaussian clusters (eq. 3).
    #[default]
    Probabilistic,
    /// Displacement threshold on the cluster means.
    Deterministic,
}

/// Something that must hold when the scenario is run, detected and scored.
///
/// A concept of the loop (the root crate's `expect` module evaluates it), kept beside the
/// scenario because the `expect:` field is parsed and validated with the rest of the file:
/// one pass, with file, line and column for a bad entry, and `expect[i].agent` checked
/// against the scenario's agents.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Expectation {
    /// The named agent is detected as moving (a true positive) within `within` seconds of
    /// first being a ground-truth moving object (moving, hit by enough beams).
    Detected {
        /// The agent's `name`.
        agent: String,
        /// Seconds.
        within: f64,
        /// Which scheme must detect it (default probabilistic).
        #[serde(default)]
        scheme: Scheme,
    },
    /// Overall true positive rate at the working point at least `value`.
    TprAtLeast {
        /// Which scheme.
        scheme: Scheme,
        /// In [0, 1].
        value: f64,
    },
    /// Overall false positive rate at the working point at most `value`.
    FprAtMost {
        /// Which scheme.
        scheme: Scheme,
        /// In [0, 1].
        value: f64,
    },
    /// Area under the ROC curve at least `value`.
    AucAtLeast {
        /// Which scheme.
        scheme: Scheme,
        /// In [0, 1].
        value: f64,
    },
    /// In no scan more than `value` false positives (dynamic clusters on static things).
    FalsePositivesPerScanAtMost {
        /// Which scheme.
        scheme: Scheme,
        /// Count.
        value: u32,
    },
    /// No contact between two road users, or between a road user or the ego and a
    /// building.
    NoCollision,
    /// The scan registration's error against the true sensor motion, at the given
    /// percentile over frames (default 95), at most `translation` metres and `rotation`
    /// radians.
    RegistrationErrorAtMost {
        /// Metres.
        translation: f64,
        /// Radians.
        rotation: f64,
        /// Percentile in (0, 100] (default 95).
        #[serde(default = "default_percentile")]
        percentile: f64,
    },
}

fn default_percentile() -> f64 {
    95.0
}

/// Parameters of the behaviour models.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BehaviourConfig {
    /// Integration step of the behaviours, s (default 0.05). Between steps every body
    /// moves with constant acceleration, so beams still see it at their own time.
    pub step: Option<f64>,
    /// Car following.
    pub idm: IdmConfig,
    /// Pedestrian walking.
    pub social: SocialConfig,
}

impl BehaviourConfig {
    /// The integration step, s.
    pub fn step(&self) -> f64 {
        self.step.unwrap_or(0.05)
    }
}

/// Intelligent driver model parameters (Treiber et al. 2000, urban values).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IdmConfig {
    /// Maximum acceleration a, m/s² (default 1.5).
    pub max_acceleration: f64,
    /// Comfortable deceleration b, m/s² (default 2.0).
    pub comfortable_deceleration: f64,
    /// Strongest braking, m/s² (default 9).
    pub max_deceleration: f64,
    /// Desired time headway T, s (default 1.2).
    pub time_headway: f64,
    /// Minimum bumper-to-bumper gap s0, m (default 2.0).
    pub min_gap: f64,
    /// Acceleration exponent δ (default 4).
    pub exponent: f64,
    /// How far ahead along its path a driver looks, m (default 60).
    pub lookahead: f64,
}

impl Default for IdmConfig {
    fn default() -> Self {
        Self {
            max_acceleration: 1.5,
            comfortable_deceleration: 2.0,
            max_deceleration: 9.0,
            time_headway: 1.2,
            min_gap: 2.0,
            exponent: 4.0,
            lookahead: 60.0,
        }
    }
}

/// Social force parameters (Helbing and Molnár 1995).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SocialConfig {
    /// Relaxation time τ towards the desired velocity, s (default 0.5).
    pub relaxation_time: f64,
    /// Repulsion strength A at contact, m/s² (default 7: Helbing and Molnár's
    /// V0 / σ = 2.1 m²/s² / 0.3 m).
    pub strength: f64,
    /// Repulsion range B, m (default 0.3).
    pub range: f64,
    /// Weight λ of what is behind (0 = ignore, 1 = isotropic; default 0.5).
    pub anisotropy: f64,
    /// Largest speed as a multiple of the desired speed (default 1.3).
    pub max_speed_factor: f64,
    /// Bodies farther than this are ignored, m (default 5).
    pub cutoff: f64,
}

impl Default for SocialConfig {
    fn default() -> Self {
        Self {
            relaxation_time: 0.5,
            strength: 7.0,
            range: 0.3,
            anisotropy: 0.5,
            max_speed_factor: 1.3,
            cutoff: 5.0,
        }
    }
}

/// A route through waypoints with a speed profile: the motion part of an [`Agent`] or
/// the [`Ego`], gathered for the motion model (`crate::agents`).
#[derive(Clone, Debug, PartialEq)]
pub struct Motion {
    /// Waypoints, metres; at least two. The body heads along the current segment.
    pub route: Vec<Vec2>,
    /// Speed along the route.
    pub speed: SpeedProfile,
    /// Stops at waypoints, each with its duration.
    pub stops: Vec<Stop>,
    /// Time at which the body starts moving (it waits at the first waypoint before), s.
    pub start_time: f64,
    /// When true the route is driven again from its start after the last waypoint
    /// (closed back to the first waypoint when they differ).
    pub looping: bool,
}

macro_rules! impl_motion {
    ($t:ty) => {
        impl $t {
            /// The motion part of this body, for the motion model.
            pub fn motion(&self) -> Motion {
                Motion {
                    route: self.route.clone(),
                    speed: self.speed.clone(),
                    stops: self.stops.clone(),
                    start_time: self.start_time,
                    looping: self.looping,
                }
            }
        }
    };
}
impl_motion!(Agent);
impl_motion!(Ego);

/// Speed along a route, m/s.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum SpeedProfile {
    /// One speed for the whole route.
    Constant(f64),
    /// One speed per segment (as many as the route has segments, counting the closing
    /// segment of a looping route).
    PerSegment(Vec<f64>),
}

/// A stop at a waypoint.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stop {
    /// Index of the waypoint in `route`.
    pub waypoint: usize,
    /// How long the body stands still there, s.
    pub duration: f64,
}

/// The ego vehicle that carries the sensor.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ego {
    /// Waypoints, metres; at least two. The body heads along the current segment.
    pub route: Vec<Vec2>,
    /// Speed along the route.
    pub speed: SpeedProfile,
    /// Stops at waypoints, each with its duration.
    #[serde(default)]
    pub stops: Vec<Stop>,
    /// Time at which the body starts moving (it waits at the first waypoint before), s.
    #[serde(default)]
    pub start_time: f64,
    /// When true the route is driven again from its start after the last waypoint
    /// (closed back to the first waypoint when they differ).
    #[serde(default)]
    pub looping: bool,
    /// Its outline; default a 4.5 × 1.8 m box.
    #[serde(default)]
    pub shape: Option<Shape>,
    /// `vehicle_from_sensor`: where the sensor sits on the vehicle (x forward, y left, yaw).
    #[serde(default = "default_mount")]
    pub mount: crate::geometry::Pose2,
}

fn default_mount() -> crate::geometry::Pose2 {
    crate::geometry::Pose2::new(1.5, 0.0, 0.0)
}

/// Ground-truth labelling settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TruthConfig {
    /// An object is labelled moving when its speed is at or above this, m/s (default 0.5).
    pub moving_speed_threshold: f64,
}

impl Default for TruthConfig {
    fn default() -> Self {
        Self {
            moving_speed_threshold: 0.5,
        }
    }
}

/// Physics settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PhysicsConfig {
    /// Rate of the rapier step that moves the kinematic bodies and reports contacts, Hz
    /// (default 10: a contact shorter than a step, a graze, can fall between two steps;
    /// on the reference city 10 Hz misses about 2 % of the distinct contacting pairs that
    /// 20 Hz reports). Beams never depend on it: every beam sees the bodies where their
    /// motion puts them at the beam's own time.
    pub rate_hz: f64,
}

impl Default for PhysicsConfig {
    fn default() -> Self {
        Self { rate_hz: 10.0 }
    }
}

/// The agent classes a scenario may name, as written in `Agent::class`.
pub const AGENT_CLASSES: [&str; 3] = ["car", "bike", "pedestrian"];

/// Default outline of a car (moving, parked, or the ego): a 4.5 × 1.8 m box.
pub const CAR_SHAPE: Shape = Shape::Box {
    length: 4.5,
    width: 1.8,
};

/// Default outline of a bicycle with its rider: a 1.8 × 0.6 m box.
pub const BIKE_SHAPE: Shape = Shape::Box {
    length: 1.8,
    width: 0.6,
};

/// Default outline of a pedestrian: a disc of radius 0.25 m.
pub const PEDESTRIAN_SHAPE: Shape = Shape::Circle { radius: 0.25 };

impl FurnitureKind {
    /// The kind's default outline (see the variants).
    pub fn default_shape(self) -> Shape {
        match self {
            FurnitureKind::Pole => Shape::Circle { radius: 0.08 },
            FurnitureKind::Tree => Shape::Circle { radius: 0.25 },
            FurnitureKind::Bin => Shape::Circle { radius: 0.3 },
            FurnitureKind::BusShelter => Shape::Box {
                length: 3.0,
                width: 1.5,
            },
        }
    }
}

impl Furniture {
    /// Its outline: the override, else the kind's default.
    pub fn outline_shape(&self) -> Shape {
        self.shape.unwrap_or(self.kind.default_shape())
    }
}

impl Parked {
    /// Its outline: the override, else [`CAR_SHAPE`].
    pub fn outline_shape(&self) -> Shape {
        self.shape.unwrap_or(CAR_SHAPE)
    }
}

impl Ego {
    /// Its outline: the override, else [`CAR_SHAPE`].
    pub fn outline_shape(&self) -> Shape {
        self.shape.unwrap_or(CAR_SHAPE)
    }
}

impl Agent {
    /// Its outline: the override, else its class's default; `None` for an unknown class
    /// without an override.
    pub fn outline_shape(&self) -> Option<Shape> {
        self.shape.or(match self.class.as_str() {
            "car" => Some(CAR_SHAPE),
            "bike" => Some(BIKE_SHAPE),
            "pedestrian" => Some(PEDESTRIAN_SHAPE),
            _ => None,
        })
    }
}
