//! The rapier2d world: fixed bodies for the buildings, kinematic position-based bodies for
//! the agents and the ego, and the contacts between them reported as [`Collision`]s.
//!
//! The contacts reported are those between agents, between an agent and the ego, and
//! between an agent (or the ego) and a building. Street furniture and parked vehicles are
//! not in the rapier world: an agent passing through a pole or a parked car reports no
//! contact. (Kept out, they leave a tree of buildings and moving bodies only; with them
//! the moving bodies were more than 1/16 of the ~3,600 leaves, so rapier refitted and
//! re-optimised its whole tree every step, which cost more than the sensor.)
//!
//! The physics only tells who touches whom: beams never depend on it (the sensor casts
//! against every body where its motion puts it at the beam's own time). A step at time
//! `t` teleports every kinematic body to its pose at `t` and runs rapier's collision
//! detection (broad and narrow phase; there is nothing to integrate or solve). Every
//! collider has `ActiveCollisionTypes::all()` but fixed–fixed, and
//! `ActiveEvents::COLLISION_EVENTS`: a contact that starts in the step is reported with
//! that step's time. Buildings with a polygon footprint are closed polylines (concave
//! outlines need no decomposition), rectangles are cuboids.
//!
//! (Grouping the buildings into a few composite colliders makes the broad phase
//! smaller, but rapier's per-pair composite caches then grow with the distance the agents
//! travel: memory would depend on the duration.)

use std::sync::Mutex;

use rapier2d::dynamics::{SoftBodySet, SoftBodyTearEvent};
use rapier2d::math::Real;
use rapier2d::prelude::{
    ActiveCollisionTypes, ActiveEvents, ColliderBuilder, ColliderHandle, ColliderSet,
    CollisionEvent, ContactPair, EventHandler, PhysicsWorld, Pose, RigidBodyBuilder,
    RigidBodyHandle, RigidBodySet, SharedShape, Vector,
};

use crate::geometry::{Pose2, Vec2};
use crate::polygon::footprint_vertices;
use crate::scenario::{Footprint, Scenario};
use crate::truth::{Collision, EGO_INSTANCE};
use crate::world::objects::ObjectMotion;
use crate::world::scene::{InstanceIds, Scene};
use crate::world::shape::BodyShape;

/// Collects the colliders of every contact that started during a step.
#[derive(Default)]
struct StartedContacts {
    pairs: Mutex<Vec<(ColliderHandle, ColliderHandle)>>,
}

impl EventHandler for StartedContacts {
    fn handle_collision_event(
        &self,
        _bodies: &RigidBodySet,
        _colliders: &ColliderSet,
        event: CollisionEvent,
        _contact_pair: Option<&ContactPair>,
    ) {
        if let CollisionEvent::Started(a, b, _) = event
            && let Ok(mut pairs) = self.pairs.lock()
        {
            pairs.push((a, b));
        }
    }

    fn handle_contact_force_event(
        &self,
        _dt: Real,
        _bodies: &RigidBodySet,
        _colliders: &ColliderSet,
        _contact_pair: &ContactPair,
        _total_force_magnitude: Real,
    ) {
    }

    fn handle_soft_body_tear_event(&self, _soft_bodies: &SoftBodySet, _event: &SoftBodyTearEvent) {}
}

/// Which colliders take part in contact detection: everything but fixed–fixed pairs.
fn collision_types() -> ActiveCollisionTypes {
    ActiveCollisionTypes::all() - ActiveCollisionTypes::FIXED_FIXED
}

fn to_pose(pose: &Pose2) -> Pose {
    Pose::new(Vector::new(pose.x as f32, pose.y as f32), pose.yaw as f32)
}

fn shape_collider(shape: &BodyShape) -> ColliderBuilder {
    match *shape {
        BodyShape::Box {
            half_length,
            half_width,
        } => ColliderBuilder::cuboid(half_length as f32, half_width as f32),
        BodyShape::Disc { radius } => ColliderBuilder::ball(radius as f32),
    }
}

fn points(vertices: &[Vec2]) -> Vec<Vector> {
    vertices
        .iter()
        .map(|v| Vector::new(v[0] as f32, v[1] as f32))
        .collect()
}

/// A moving body of the physics world.
struct Kinematic {
    /// Index into the scene's objects, or `None` for the ego.
    object: Option<usize>,
    body: RigidBodyHandle,
}

/// The rapier world of a scene, stepped at a fixed rate.
pub struct Physics {
    world: PhysicsWorld,
    kinematic: Vec<Kinematic>,
    events: StartedContacts,
    rate_hz: f64,
    /// Index of the next step (step `n` is at time `n / rate_hz`).
    next_step: u64,
}

impl Physics {
    /// Builds the rapier world of a scenario's scene (buildings, agents, ego). `rate_hz`
    /// must be positive.
    pub fn new(scenario: &Scenario, scene: &Scene, rate_hz: f64) -> Physics {
        let ids = InstanceIds::of(scenario);
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::ZERO;
        world.integration_parameters.dt = (1.0 / rate_hz) as f32;
        let tag = |builder: ColliderBuilder, id: u32| {
            builder
                .user_data(u128::from(id))
                .active_collision_types(collision_types())
                .active_events(ActiveEvents::COLLISION_EVENTS)
        };

        for (index, building) in scenario.world.buildings.iter().enumerate() {
            let collider = match &building.footprint {
                Footprint::Rect { center, size, yaw } => {
                    ColliderBuilder::cuboid((0.5 * size[0]) as f32, (0.5 * size[1]) as f32)
                        .position(to_pose(&Pose2::new(center[0], center[1], *yaw)))
                }
                footprint @ Footprint::Polygon(_) => {
                    let vertices = points(&footprint_vertices(footprint));
                    let n = vertices.len() as u32;
                    let indices = (0..n).map(|i| [i, (i + 1) % n]).collect();
                    ColliderBuilder::new(SharedShape::polyline(vertices, Some(indices)))
                }
            };
            world.insert(
                RigidBodyBuilder::fixed(),
                tag(collider, ids.building(index)),
            );
        }
        let mut kinematic = Vec::new();
        for (index, object) in scene.objects.iter().enumerate() {
            let collider = tag(shape_collider(&object.shape), object.instance_id);
            match &object.motion {
                // Parked vehicles take no part in contacts (see the module docs).
                ObjectMotion::Parked(_) => {}
                ObjectMotion::Route(_) | ObjectMotion::Driven(_) => {
                    let pose = to_pose(&object.state_at(0.0).pose);
                    let (body, _) = world.insert(
                        RigidBodyBuilder::kinematic_position_based().pose(pose),
                        collider,
                    );
                    kinematic.push(Kinematic {
                        object: Some(index),
                        body,
                    });
                }
            }
        }
        let (ego, _) = world.insert(
            RigidBodyBuilder::kinematic_position_based()
                .pose(to_pose(&scene.ego.state_at(0.0).pose)),
            tag(shape_collider(&scene.ego_shape), EGO_INSTANCE),
        );
        kinematic.push(Kinematic {
            object: None,
            body: ego,
        });
        Physics {
            world,
            kinematic,
            events: StartedContacts::default(),
            rate_hz,
            next_step: 0,
        }
    }

    /// Time of step `n`, seconds.
    fn step_time(&self, n: u64) -> f64 {
        n as f64 / self.rate_hz
    }

    /// Runs every step up to and including time `t`, appending the contacts that
    /// started, in time order, then by ids (`a < b`).
    pub fn advance_to(&mut self, scene: &Scene, t: f64, collisions: &mut Vec<Collision>) {
        while self.step_time(self.next_step) <= t {
            let time = self.step_time(self.next_step);
            self.step(scene, time, collisions);
            self.next_step += 1;
        }
    }

    fn step(&mut self, scene: &Scene, time: f64, collisions: &mut Vec<Collision>) {
        for moving in &self.kinematic {
            let pose = match moving.object.and_then(|i| scene.objects.get(i)) {
                Some(object) => object.state_at(time).pose,
                None => scene.ego.state_at(time).pose,
            };
            if let Some(body) = self.world.bodies.get_mut(moving.body) {
                body.set_position(to_pose(&pose), true);
            }
        }
        self.world.detect_collisions(&(), &self.events);
        let pairs = match self.events.pairs.lock() {
            Ok(mut pairs) => std::mem::take(&mut *pairs),
            Err(_) => Vec::new(),
        };
        let id = |handle| {
            self.world
                .colliders
                .get(handle)
                .and_then(|c| u32::try_from(c.user_data).ok())
        };
        let mut started: Vec<Collision> = pairs
            .into_iter()
            .filter_map(|(ca, cb)| {
                let (a, b) = (id(ca)?, id(cb)?);
                Some(Collision {
                    time,
                    a: a.min(b),
                    b: a.max(b),
                })
            })
            .collect();
        // Event order is rapier's; the output's is by ids.
        started.sort_by_key(|c| (c.a, c.b));
        started.dedup_by_key(|c| (c.a, c.b));
        collisions.extend(started);
    }
}
