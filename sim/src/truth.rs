//! Ground-truth labels: per beam, per object and per scan.
//!
//! Class ids are stable and written into every output's manifest ([`CLASS_MAP`]).

use serde::{Deserialize, Serialize};

use crate::geometry::{Pose2, Vec2};

/// Ground-truth class of a surface or object. The numeric id is part of the output formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[repr(u8)]
pub enum Class {
    /// No return (the beam hit nothing within range, or the return was lost).
    None = 0,
    /// Building wall.
    Building = 1,
    /// Pole (lamp post, sign).
    Pole = 2,
    /// Tree trunk.
    Tree = 3,
    /// Litter bin.
    Bin = 4,
    /// Bus shelter.
    BusShelter = 5,
    /// Car (moving or parked).
    Car = 6,
    /// Bicycle with rider.
    Bike = 7,
    /// Pedestrian.
    Pedestrian = 8,
}

/// Every class, id → name, in id order (written to manifests).
pub const CLASS_MAP: [(u8, &str); 9] = [
    (0, "none"),
    (1, "building"),
    (2, "pole"),
    (3, "tree"),
    (4, "bin"),
    (5, "bus_shelter"),
    (6, "car"),
    (7, "bike"),
    (8, "pedestrian"),
];

impl Class {
    /// The numeric id used in the outputs.
    pub fn id(self) -> u8 {
        self as u8
    }

    /// The lower-case name used in the outputs.
    pub fn name(self) -> &'static str {
        CLASS_MAP[self as usize].1
    }

    /// The class of an id, if the id is known.
    pub fn from_id(id: u8) -> Option<Class> {
        use Class::*;
        [
            None, Building, Pole, Tree, Bin, BusShelter, Car, Bike, Pedestrian,
        ]
        .get(id as usize)
        .copied()
    }

    /// True for the road users that can move (car, bike, pedestrian).
    pub fn is_road_user(self) -> bool {
        matches!(self, Class::Car | Class::Bike | Class::Pedestrian)
    }
}

/// Instance id of the ego vehicle in collision records (it is never hit by its own sensor).
pub const EGO_INSTANCE: u32 = u32::MAX;

/// Per-beam ground truth of one scan, one entry per beam in beam order (struct of arrays).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BeamTruth {
    /// Time of each beam after the scan's `stamp` (first beam), seconds.
    pub time_offset: Vec<f32>,
    /// Noiseless range along the nominal beam direction, metres; +inf where nothing is hit
    /// within the sensor's range.
    pub true_range: Vec<f32>,
    /// Class id of the surface hit ([`Class::None`] = 0 for no return, and for a spurious
    /// return of the `Lms` noise model: a finite range with no surface behind it).
    pub class_id: Vec<u8>,
    /// Instance id of the body hit (0 = none, as for no return or a spurious return).
    pub instance_id: Vec<u32>,
    /// Whether the body hit is moving (speed at or above the truth threshold).
    pub moving: Vec<bool>,
    /// World-frame velocity of the surface hit, m/s (zero for static bodies and no return).
    pub velocity: Vec<[f32; 2]>,
    /// Whether the reported range is a mixed pixel (between two surfaces of a depth edge).
    pub mixed: Vec<bool>,
}

/// One object (agent or parked vehicle) within range at a scan.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObjectTruth {
    /// Instance id, as in the per-beam labels.
    pub instance_id: u32,
    /// Its class.
    pub class: Class,
    /// `sensor_from_object` at the scan's first beam: its pose in the sensor frame.
    pub pose_in_sensor: Pose2,
    /// `world_from_object` at the scan's first beam.
    pub pose_in_world: Pose2,
    /// Box length along the object's x, metres (a disc: its diameter).
    pub length: f64,
    /// Box width along the object's y, metres (a disc: its diameter).
    pub width: f64,
    /// World-frame velocity, m/s.
    pub velocity_in_world: Vec2,
    /// The same velocity (relative to the ground, not to the ego) expressed in the sensor
    /// frame's axes at the first beam, m/s.
    pub velocity_in_sensor: Vec2,
    /// Speed over ground, m/s.
    pub speed: f64,
    /// Speed at or above the moving threshold.
    pub moving: bool,
    /// Number of beams whose return is on this object.
    pub beams: u32,
    /// Beams that hit it divided by beams whose rays would hit it were nothing else in the
    /// way (0 when no ray could reach it: outside the field of view or too far).
    pub visible_fraction: f64,
}

/// A contact between two bodies (instance ids; [`EGO_INSTANCE`] for the ego).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Collision {
    /// Simulated time at which the contact started, seconds.
    pub time: f64,
    /// One body.
    pub a: u32,
    /// The other body.
    pub b: u32,
}

/// Ground truth of one scan.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ScanTruth {
    /// `world_from_sensor` at the first beam.
    pub world_from_sensor_first: Pose2,
    /// `world_from_sensor` at the last beam.
    pub world_from_sensor_last: Pose2,
    /// The ego's world-frame velocity at the first beam, m/s.
    pub ego_velocity: Vec2,
    /// The ego's yaw rate at the first beam, rad/s.
    pub ego_yaw_rate: f64,
    /// Per-beam labels.
    pub beams: BeamTruth,
    /// Every agent and parked vehicle within the sensor's range at the first beam.
    pub objects: Vec<ObjectTruth>,
    /// Contacts that started since the previous scan.
    pub collisions: Vec<Collision>,
}
