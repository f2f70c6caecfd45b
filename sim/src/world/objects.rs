//! Road users and parked vehicles: the bodies the sensor casts against analytically, each
//! at the pose its motion gives it at the beam's own time.

use crate::agents::{BodyState, Timeline, Trajectory};
use crate::geometry::{Pose2, Vec2};
use crate::truth::Class;
use crate::world::shape::BodyShape;

/// How an object moves.
#[derive(Clone, Debug)]
pub enum ObjectMotion {
    /// Along its route ([`Trajectory`]).
    Route(Trajectory),
    /// Moved by the behaviour engine ([`crate::agents::Traffic`]), step by step.
    Driven(Timeline),
    /// Standing at `world_from_body` for good (a parked vehicle).
    Parked(Pose2),
}

/// An agent or a parked vehicle.
#[derive(Clone, Debug)]
pub struct SceneObject {
    /// Instance id, as in the labels.
    pub instance_id: u32,
    /// Its class (car, bike or pedestrian).
    pub class: Class,
    /// Its outline.
    pub shape: BodyShape,
    /// Diffuse reflectivity in (0, 1].
    pub reflectivity: f64,
    /// How it moves.
    pub motion: ObjectMotion,
}

impl SceneObject {
    /// Its pose and velocity at time `t`, seconds.
    pub fn state_at(&self, t: f64) -> BodyState {
        match &self.motion {
            ObjectMotion::Route(trajectory) => trajectory.state_at(t),
            ObjectMotion::Driven(timeline) => timeline.state_at(t),
            ObjectMotion::Parked(pose) => BodyState {
                pose: *pose,
                velocity: [0.0, 0.0],
                yaw_rate: 0.0,
            },
        }
    }

    /// The largest speed it ever reaches, m/s.
    pub fn max_speed(&self) -> f64 {
        match &self.motion {
            ObjectMotion::Route(trajectory) => trajectory.max_speed(),
            ObjectMotion::Driven(timeline) => timeline.max_speed(),
            ObjectMotion::Parked(_) => 0.0,
        }
    }

    /// Its timeline, when the behaviour engine moves it.
    pub fn timeline_mut(&mut self) -> Option<&mut Timeline> {
        match &mut self.motion {
            ObjectMotion::Driven(timeline) => Some(timeline),
            _ => None,
        }
    }

    /// True for a body that never moves.
    pub fn is_parked(&self) -> bool {
        matches!(self.motion, ObjectMotion::Parked(_))
    }
}

/// The nearest entry of a world-frame ray (`origin`, unit `direction`) into a body at
/// `world_from_body`, metres.
pub fn ray_entry(
    shape: &BodyShape,
    world_from_body: &Pose2,
    origin: Vec2,
    direction: Vec2,
) -> Option<f64> {
    ray_entry_rotated(
        shape,
        world_from_body,
        world_from_body.yaw.sin_cos(),
        origin,
        direction,
    )
}

/// [`ray_entry`] with `world_from_body.yaw.sin_cos()` given (callers that test many rays
/// against one pose compute it once); the same result, bit for bit.
pub fn ray_entry_rotated(
    shape: &BodyShape,
    world_from_body: &Pose2,
    (s, c): (f64, f64),
    origin: Vec2,
    direction: Vec2,
) -> Option<f64> {
    let offset = [origin[0] - world_from_body.x, origin[1] - world_from_body.y];
    let origin_in_body = [
        c * offset[0] + s * offset[1],
        -s * offset[0] + c * offset[1],
    ];
    let direction_in_body = [
        c * direction[0] + s * direction[1],
        -s * direction[0] + c * direction[1],
    ];
    shape.ray_entry(origin_in_body, direction_in_body)
}

/// Velocity of the point `point_in_world` of a rigid body in the state `state`, m/s.
pub fn point_velocity(state: &BodyState, point_in_world: Vec2) -> Vec2 {
    let r = [
        point_in_world[0] - state.pose.x,
        point_in_world[1] - state.pose.y,
    ];
    [
        state.velocity[0] - state.yaw_rate * r[1],
        state.velocity[1] + state.yaw_rate * r[0],
    ]
}
