//! The scene the sensor looks at, built once from a scenario: the static structure in a
//! tree, the road users and parked vehicles with their motions, and the ego vehicle.
//!
//! Instance ids (the labels' `instance_id`, the collisions' `a`/`b`): agents `1..=A` in
//! file order, then parked vehicles, then furniture, then buildings, each in file order;
//! 0 means no body; [`crate::truth::EGO_INSTANCE`] is the ego.

use crate::agents::traffic::{ego_arrival, start_pose};
use crate::agents::{BodyState, Traffic, Trajectory};
use crate::geometry::{Pose2, Vec2};
use crate::polygon::footprint_vertices;
use crate::scenario::{Behaviour, Trigger};
use crate::scenario::{FurnitureKind, Scenario, Shape};
use crate::truth::Class;
use crate::world::WorldError;
use crate::world::grid::PointGrid;
use crate::world::objects::{ObjectMotion, SceneObject};
use crate::world::reflectivity;
use crate::world::shape::BodyShape;
use crate::world::static_scene::{StaticOutline, StaticScene};

/// Cell side of the parked vehicles' grid, metres.
const PARKED_CELL: f64 = 16.0;

/// Everything the sensor can see, and the vehicle that carries it.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Buildings and furniture.
    pub statics: StaticScene,
    /// Agents then parked vehicles, in instance-id order.
    pub objects: Vec<SceneObject>,
    /// The parked vehicles (keys: indices into `objects`) by where they stand, so that a
    /// scan looks only at those near the sensor.
    pub parked_grid: PointGrid,
    /// Largest bounding radius of a parked vehicle, metres (0 when there is none).
    pub parked_radius: f64,
    /// The ego vehicle's motion.
    pub ego: Trajectory,
    /// The ego vehicle's outline.
    pub ego_shape: BodyShape,
    /// `vehicle_from_sensor`.
    pub vehicle_from_sensor: Pose2,
    /// The behaviour engine that moves the `Idm` and `Social` agents.
    pub traffic: Traffic,
}

/// The class of an agent class name (`"car"`, `"bike"`, `"pedestrian"`).
pub fn agent_class(name: &str) -> Option<Class> {
    match name {
        "car" => Some(Class::Car),
        "bike" => Some(Class::Bike),
        "pedestrian" => Some(Class::Pedestrian),
        _ => None,
    }
}

/// The class of a piece of furniture.
pub fn furniture_class(kind: FurnitureKind) -> Class {
    match kind {
        FurnitureKind::Pole => Class::Pole,
        FurnitureKind::Tree => Class::Tree,
        FurnitureKind::Bin => Class::Bin,
        FurnitureKind::BusShelter => Class::BusShelter,
    }
}

/// Instance ids of a scenario's bodies, by kind (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct InstanceIds {
    agents: u32,
    parked: u32,
    furniture: u32,
}

impl InstanceIds {
    /// The numbering of a scenario.
    pub fn of(scenario: &Scenario) -> InstanceIds {
        let count = |n: usize| u32::try_from(n).unwrap_or(u32::MAX);
        InstanceIds {
            agents: count(scenario.agents.len()),
            parked: count(scenario.world.parked.len()),
            furniture: count(scenario.world.furniture.len()),
        }
    }

    /// Id of agent `index` (0-based, file order).
    pub fn agent(&self, index: usize) -> u32 {
        1 + index as u32
    }

    /// Id of parked vehicle `index`.
    pub fn parked(&self, index: usize) -> u32 {
        1 + self.agents + index as u32
    }

    /// Id of piece of furniture `index`.
    pub fn furniture(&self, index: usize) -> u32 {
        1 + self.agents + self.parked + index as u32
    }

    /// Id of building `index`.
    pub fn building(&self, index: usize) -> u32 {
        1 + self.agents + self.parked + self.furniture + index as u32
    }
}

fn positive_shape(shape: &Shape, path: &str) -> Result<BodyShape, WorldError> {
    let ok = match *shape {
        Shape::Box { length, width } => {
            length.is_finite() && width.is_finite() && length > 0.0 && width > 0.0
        }
        Shape::Circle { radius } => radius.is_finite() && radius > 0.0,
    };
    if ok {
        Ok(BodyShape::from_shape(shape))
    } else {
        Err(WorldError::new(
            path,
            format!("shape {shape:?} must have positive, finite sizes"),
        ))
    }
}

fn reflectivity_of(value: Option<f64>, class: Class, path: &str) -> Result<f64, WorldError> {
    let r = reflectivity::or_default(value, class);
    if r.is_finite() && r > 0.0 && r <= 1.0 {
        Ok(r)
    } else {
        Err(WorldError::new(
            path,
            format!("reflectivity {r} must be in (0, 1]"),
        ))
    }
}

impl Scene {
    /// Builds the scene of a scenario. The scenario should have been validated; what the
    /// scene itself cannot be built from is reported at its field path.
    pub fn new(scenario: &Scenario) -> Result<Scene, WorldError> {
        let ids = InstanceIds::of(scenario);
        let mut statics = StaticScene::new();
        for (index, furniture) in scenario.world.furniture.iter().enumerate() {
            let path = format!("world.furniture[{index}]");
            let class = furniture_class(furniture.kind);
            let shape = positive_shape(&furniture.outline_shape(), &format!("{path}.shape"))?;
            let id = ids.furniture(index);
            let pose = Pose2::new(furniture.position[0], furniture.position[1], furniture.yaw);
            match shape {
                BodyShape::Disc { radius } => statics.add_disc(
                    id,
                    class,
                    reflectivity::FURNITURE,
                    furniture.position,
                    radius,
                ),
                BodyShape::Box {
                    half_length,
                    half_width,
                } => statics.add_polygon(
                    id,
                    class,
                    reflectivity::FURNITURE,
                    crate::polygon::box_vertices(&pose, 2.0 * half_length, 2.0 * half_width),
                ),
            }
        }
        for (index, building) in scenario.world.buildings.iter().enumerate() {
            let path = format!("world.buildings[{index}]");
            let vertices = footprint_vertices(&building.footprint);
            if vertices.len() < 3 || vertices.iter().flatten().any(|v| !v.is_finite()) {
                return Err(WorldError::new(
                    &format!("{path}.footprint"),
                    format!("a footprint needs at least 3 finite vertices, got {vertices:?}"),
                ));
            }
            let r = reflectivity_of(
                building.reflectivity,
                Class::Building,
                &format!("{path}.reflectivity"),
            )?;
            statics.add_polygon(ids.building(index), Class::Building, r, vertices);
        }
        statics.build();

        let mut objects = Vec::with_capacity(scenario.agents.len() + scenario.world.parked.len());
        let ego = Trajectory::new(&scenario.ego.motion());
        let mut traffic = Traffic::new(&scenario.behaviours, &scenario.world.traffic_lights);
        for (index, agent) in scenario.agents.iter().enumerate() {
            let path = format!("agents[{index}]");
            let class = agent_class(&agent.class).ok_or_else(|| {
                WorldError::new(
                    &format!("{path}.class"),
                    format!("unknown class {:?} (car, bike or pedestrian)", agent.class),
                )
            })?;
            let shape = agent.outline_shape().ok_or_else(|| {
                WorldError::new(
                    &format!("{path}.shape"),
                    "no shape for this class".to_string(),
                )
            })?;
            let shape = positive_shape(&shape, &format!("{path}.shape"))?;
            let motion = match agent.behaviour {
                Behaviour::Scripted => {
                    let mut motion = agent.motion();
                    match agent.trigger {
                        Some(Trigger::At(t)) => motion.start_time = motion.start_time.max(t),
                        Some(Trigger::EgoWithin(distance)) => {
                            let start = start_pose(agent).translation();
                            let step = scenario.behaviours.step();
                            // Never triggered: it waits for good.
                            let fired = ego_arrival(&ego, start, distance, step, scenario.duration)
                                .unwrap_or(f64::MAX);
                            motion.start_time = motion.start_time.max(fired);
                        }
                        None => {}
                    }
                    ObjectMotion::Route(Trajectory::new(&motion))
                }
                Behaviour::Idm | Behaviour::Social => {
                    match traffic.add(agent, objects.len(), &shape) {
                        Some(timeline) => ObjectMotion::Driven(timeline),
                        None => ObjectMotion::Route(Trajectory::new(&agent.motion())),
                    }
                }
            };
            objects.push(SceneObject {
                instance_id: ids.agent(index),
                class,
                shape,
                reflectivity: reflectivity_of(
                    agent.reflectivity,
                    class,
                    &format!("{path}.reflectivity"),
                )?,
                motion,
            });
        }
        for (index, parked) in scenario.world.parked.iter().enumerate() {
            let path = format!("world.parked[{index}]");
            objects.push(SceneObject {
                instance_id: ids.parked(index),
                class: Class::Car,
                shape: positive_shape(&parked.outline_shape(), &format!("{path}.shape"))?,
                reflectivity: reflectivity_of(
                    parked.reflectivity,
                    Class::Car,
                    &format!("{path}.reflectivity"),
                )?,
                motion: ObjectMotion::Parked(Pose2::new(
                    parked.position[0],
                    parked.position[1],
                    parked.yaw,
                )),
            });
        }
        let parked: Vec<(usize, Vec2)> = objects
            .iter()
            .enumerate()
            .filter_map(|(index, object)| match &object.motion {
                ObjectMotion::Parked(pose) => Some((index, pose.translation())),
                ObjectMotion::Route(_) | ObjectMotion::Driven(_) => None,
            })
            .collect();
        let parked_radius = objects
            .iter()
            .filter(|object| object.is_parked())
            .map(|object| object.shape.bounding_radius())
            .fold(0.0, f64::max);
        let ego_shape = positive_shape(&scenario.ego.outline_shape(), "ego.shape")?;
        let mut scene = Scene {
            statics,
            parked_grid: PointGrid::new(&parked, PARKED_CELL),
            parked_radius,
            objects,
            ego,
            ego_shape,
            vehicle_from_sensor: scenario.ego.mount,
            traffic,
        };
        scene.advance_behaviours(0.0);
        Ok(scene)
    }

    /// Runs the behaviour engine up to time `t` (every step that starts by then), so that
    /// the driven agents' states are known until the step after `t`.
    pub fn advance_behaviours(&mut self, t: f64) {
        self.traffic
            .advance_to(t, &mut self.objects, &self.ego, &self.ego_shape);
    }

    /// The ego vehicle's state at time `t`.
    pub fn ego_state(&self, t: f64) -> BodyState {
        self.ego.state_at(t)
    }

    /// `world_from_sensor` at time `t`: the ego's pose then the mount.
    pub fn world_from_sensor(&self, t: f64) -> Pose2 {
        self.ego.state_at(t).pose.compose(&self.vehicle_from_sensor)
    }

    /// Outlines of the static bodies and parked vehicles, for display: class, instance
    /// id, polygon vertices in the world (discs as 16-gons).
    pub fn static_outlines(&self) -> Vec<(Class, u32, Vec<Vec2>)> {
        let mut outlines: Vec<(Class, u32, Vec<Vec2>)> = self
            .statics
            .bodies()
            .iter()
            .map(|body| {
                let vertices = match &body.outline {
                    StaticOutline::Polygon(vertices) => vertices.clone(),
                    StaticOutline::Disc { center, radius } => disc_vertices(*center, *radius),
                };
                (body.class, body.instance_id, vertices)
            })
            .collect();
        for object in &self.objects {
            if let ObjectMotion::Parked(pose) = &object.motion {
                outlines.push((
                    object.class,
                    object.instance_id,
                    shape_vertices(&object.shape, pose),
                ));
            }
        }
        outlines.sort_by_key(|(_, id, _)| *id);
        outlines
    }
}

/// The outline of a body shape placed at `world_from_body` (discs as 16-gons).
pub fn shape_vertices(shape: &BodyShape, world_from_body: &Pose2) -> Vec<Vec2> {
    match *shape {
        BodyShape::Box {
            half_length,
            half_width,
        } => crate::polygon::box_vertices(world_from_body, 2.0 * half_length, 2.0 * half_width),
        BodyShape::Disc { radius } => disc_vertices(world_from_body.translation(), radius),
    }
}

fn disc_vertices(center: Vec2, radius: f64) -> Vec<Vec2> {
    (0..16)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / 16.0;
            [center[0] + radius * a.cos(), center[1] + radius * a.sin()]
        })
        .collect()
}
