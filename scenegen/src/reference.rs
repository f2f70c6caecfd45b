//! The benchmark's reference city: a deterministic, generated street grid with hundreds of
//! buildings, street furniture, parked cars and moving road users, and an ego vehicle
//! that drives its streets.
//!
//! Layout (metres, x east, y north, right-hand traffic):
//!
//! - [`BLOCKS`] × [`BLOCKS`] square blocks between street centre lines at multiples of
//!   [`PITCH`]; the city spans `[0, BLOCKS · PITCH]` on both axes.
//! - Across a street, measured from its centre line: two traffic lanes (centres at
//!   ±[`LANE_OFFSET`]), cycling lines at ±[`BIKE_OFFSET`], parking lanes at
//!   ±[`PARKING_OFFSET`], furniture at ±[`FURNITURE_OFFSET`], walking lines at
//!   ±[`WALK_OFFSET`], and building faces at ±[`STREET_HALF_WIDTH`] or further.
//! - Each block is cut into 3 × 3 lots; the eight lots along the streets always hold a
//!   building (a rectangle, an L or a U, set back a little from the street), the middle
//!   lot holds one half of the time.
//! - Furniture and parked cars keep clear of the intersections; no car parks at a bus
//!   stop or where pedestrians cross mid-block.
//! - Moving agents all loop: cars and bikes around rectangles of one to three blocks
//!   in their lane (some stopping at a corner for a while), pedestrians around blocks on
//!   the sidewalk, around intersections across the crosswalks, or across a street
//!   between parked cars.
//! - The ego drives a serpentine through six east–west streets and back along the west
//!   edge at 30 km/h: about 5.2 km, a little more than the 600 s scenario.
//!
//! Agents are kinematic and follow their routes regardless of one another, so cars may
//! pass through pedestrians on crosswalks or through a slower car in their lane; those
//! contacts show up as collisions in the ground truth.
//!
//! Every random draw comes from one `ChaCha8Rng` seeded with the given seed, in a fixed
//! order: the same seed always gives the same city.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::city::{
    self, Axis, CROSSING_CLEARANCE, Grid, NoParking, ShapeMix, Street, loop_route, offset_right,
    street_rectangle,
};
// The street cross-section, defined with the layout both cities share.
pub use crate::city::{
    BIKE_OFFSET, EGO_SPEED, FURNITURE_OFFSET, LANE_OFFSET, PARKING_OFFSET, PITCH, SHELTER_OFFSET,
    STREET_HALF_WIDTH, WALK_OFFSET,
};
use sim::geometry::{Pose2, Vec2};
use sim::scenario::{
    Agent, Behaviour, Building, Ego, PhysicsConfig, Scenario, SpeedProfile, Stop, TruthConfig,
    World,
};
use sim::sensor::SensorConfig;

/// Blocks along each axis.
pub const BLOCKS: usize = 8;
/// Simulated duration, seconds.
pub const DURATION: f64 = 600.0;

/// The reference city's grid.
const GRID: Grid = Grid {
    blocks_x: BLOCKS,
    blocks_y: BLOCKS,
};
/// Half rectangles, three in ten L, two in ten U, no T.
const SHAPES: ShapeMix = ShapeMix {
    rect: 0.5,
    l: 0.8,
    u: 1.0,
};
/// Cars looping in their lane.
const CARS: usize = 110;
/// Bicycles looping along the cycling line.
const BIKES: usize = 40;
/// Pedestrians walking around a block.
const SIDEWALK_WALKERS: usize = 60;
/// Pedestrians walking around an intersection over its crosswalks.
const CROSSWALK_WALKERS: usize = 30;
/// Pedestrians crossing a street mid-block.
const MIDBLOCK_CROSSERS: usize = 20;

/// The reference city generated from `seed` (also the scenario's own seed).
pub fn reference_city(seed: u64) -> Scenario {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let buildings = buildings(&mut rng);
    let (crossers, crossings) = midblock_crossers(&mut rng);
    let mut no_parking: Vec<NoParking> = crossings
        .iter()
        .flat_map(|&(street, along)| {
            [1.0, -1.0].map(|side| NoParking {
                street,
                side,
                from: along - CROSSING_CLEARANCE,
                to: along + CROSSING_CLEARANCE,
            })
        })
        .collect();
    let furniture = city::furniture(&mut rng, GRID, &crossings, &mut no_parking);
    let mut agents = Vec::new();
    cars_and_bikes(&mut rng, &mut agents);
    walkers(&mut rng, &mut agents);
    agents.extend(crossers);
    let parked = city::parked_cars(&mut rng, GRID, &no_parking, |_, _, _| 0.2);
    Scenario {
        name: "reference-city".to_string(),
        description: format!(
            "Generated reference city (seed {seed}): {BLOCKS} x {BLOCKS} blocks of {PITCH} m, \
             concave and rectangular buildings, furniture, parked cars, looping cars, bikes and \
             pedestrians; the ego drives a serpentine at 30 km/h."
        ),
        duration: DURATION,
        seed,
        sensor: SensorConfig::default(),
        ego: ego(),
        world: World {
            buildings,
            furniture,
            parked,
            traffic_lights: Vec::new(),
        },
        agents,
        truth: TruthConfig::default(),
        physics: PhysicsConfig::default(),
        behaviours: Default::default(),
        params: Default::default(),
        expect: Vec::new(),
    }
}

/// Up to nine buildings per block, one per lot of a 3 × 3 cut.
fn buildings(rng: &mut ChaCha8Rng) -> Vec<Building> {
    let mut buildings = Vec::new();
    for block_x in 0..BLOCKS {
        for block_y in 0..BLOCKS {
            let block = city::block_buildings(rng, [block_x, block_y], [3, 3], 0.5, SHAPES);
            buildings.extend(block.into_iter().map(|(building, _)| building));
        }
    }
    buildings
}

/// Cars and bikes looping around rectangles of streets in either direction, some stopping
/// at one corner.
fn cars_and_bikes(rng: &mut ChaCha8Rng, agents: &mut Vec<Agent>) {
    for index in 0..CARS + BIKES {
        let car = index < CARS;
        let clockwise = rng.random_bool(0.5);
        let centre_line = street_rectangle(rng, GRID, if car { 3 } else { 2 }, clockwise);
        let lane = offset_right(&centre_line, if car { LANE_OFFSET } else { BIKE_OFFSET });
        let route = loop_route(rng, &lane);
        let speed = if car {
            rng.random_range(6.5..11.0)
        } else {
            rng.random_range(3.5..6.0)
        };
        let stops = if rng.random_bool(0.3) {
            vec![Stop {
                waypoint: rng.random_range(1..route.len()),
                duration: rng.random_range(3.0..12.0),
            }]
        } else {
            Vec::new()
        };
        agents.push(Agent {
            name: if car {
                format!("car-{index}")
            } else {
                format!("bike-{}", index - CARS)
            },
            class: if car { "car" } else { "bike" }.to_string(),
            shape: None,
            route,
            speed: SpeedProfile::Constant(speed),
            stops,
            start_time: 0.0,
            looping: true,
            reflectivity: car.then(|| rng.random_range(0.15..0.8)),
            behaviour: Behaviour::Scripted,
            trigger: None,
            route_offset: 0.0,
        });
    }
}

/// A looping pedestrian.
fn pedestrian(name: String, route: Vec<Vec2>, speed: f64, stops: Vec<Stop>) -> Agent {
    Agent {
        name,
        class: "pedestrian".to_string(),
        shape: None,
        route,
        speed: SpeedProfile::Constant(speed),
        stops,
        start_time: 0.0,
        looping: true,
        reflectivity: None,
        behaviour: Behaviour::Scripted,
        trigger: None,
        route_offset: 0.0,
    }
}

/// Pedestrians walking around a block on its sidewalk, and around an intersection over
/// its four crosswalks (waiting at some corners).
fn walkers(rng: &mut ChaCha8Rng, agents: &mut Vec<Agent>) {
    // Around one block on its sidewalk.
    for index in 0..SIDEWALK_WALKERS {
        let block = [rng.random_range(0..BLOCKS), rng.random_range(0..BLOCKS)];
        let x0 = block[0] as f64 * PITCH + WALK_OFFSET;
        let y0 = block[1] as f64 * PITCH + WALK_OFFSET;
        let x1 = (block[0] + 1) as f64 * PITCH - WALK_OFFSET;
        let y1 = (block[1] + 1) as f64 * PITCH - WALK_OFFSET;
        let mut corners = vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]];
        if rng.random_bool(0.5) {
            corners.reverse();
        }
        let route = loop_route(rng, &corners);
        let stops = if rng.random_bool(0.3) {
            vec![Stop {
                waypoint: rng.random_range(1..route.len()),
                duration: rng.random_range(2.0..10.0),
            }]
        } else {
            Vec::new()
        };
        let speed = rng.random_range(1.0..1.6);
        agents.push(pedestrian(format!("walker-{index}"), route, speed, stops));
    }
    // Around an intersection over its four crosswalks, waiting at some corners.
    for index in 0..CROSSWALK_WALKERS {
        let x = rng.random_range(0..=BLOCKS) as f64 * PITCH;
        let y = rng.random_range(0..=BLOCKS) as f64 * PITCH;
        let mut corners = vec![
            [x + WALK_OFFSET, y + WALK_OFFSET],
            [x - WALK_OFFSET, y + WALK_OFFSET],
            [x - WALK_OFFSET, y - WALK_OFFSET],
            [x + WALK_OFFSET, y - WALK_OFFSET],
        ];
        if rng.random_bool(0.5) {
            corners.reverse();
        }
        let route = loop_route(rng, &corners);
        let mut stops = Vec::new();
        for waypoint in 1..route.len() {
            if rng.random_bool(0.5) {
                stops.push(Stop {
                    waypoint,
                    duration: rng.random_range(2.0..8.0),
                });
            }
        }
        let speed = rng.random_range(1.1..1.5);
        agents.push(pedestrian(
            format!("crosswalk-{index}"),
            route,
            speed,
            stops,
        ));
    }
}

/// Pedestrians crossing an inner street and back a little further on, through gaps in
/// the parking; with the places they cross (street, metres along it).
fn midblock_crossers(rng: &mut ChaCha8Rng) -> (Vec<Agent>, Vec<(Street, f64)>) {
    let mut crossers = Vec::new();
    let mut crossings = Vec::new();
    for index in 0..MIDBLOCK_CROSSERS {
        let street = Street {
            axis: if rng.random_bool(0.5) {
                Axis::EastWest
            } else {
                Axis::NorthSouth
            },
            index: rng.random_range(1..BLOCKS),
        };
        let segment = rng.random_range(0..BLOCKS) as f64 * PITCH;
        let first = segment + rng.random_range(20.0..45.0);
        let second = first + rng.random_range(10.0..25.0);
        let route = vec![
            street.point(first, WALK_OFFSET),
            street.point(first, -WALK_OFFSET),
            street.point(second, -WALK_OFFSET),
            street.point(second, WALK_OFFSET),
        ];
        crossings.push((street, first));
        crossings.push((street, second));
        let speed = rng.random_range(1.1..1.6);
        let stops = vec![Stop {
            waypoint: 0,
            duration: rng.random_range(1.0..6.0),
        }];
        crossers.push(pedestrian(format!("crosser-{index}"), route, speed, stops));
    }
    (crossers, crossings)
}

/// The ego's route: east along street 1, north, west along street 2, ... six streets, then
/// south along the west edge back to the start, in the right-hand lane.
fn ego() -> Ego {
    let east = BLOCKS as f64 * PITCH;
    let mut centre_line = Vec::new();
    for row in 1..=6_usize {
        let y = row as f64 * PITCH;
        if row % 2 == 1 {
            centre_line.push([0.0, y]);
            centre_line.push([east, y]);
        } else {
            centre_line.push([east, y]);
            centre_line.push([0.0, y]);
        }
    }
    Ego {
        route: offset_right(&centre_line, LANE_OFFSET),
        speed: SpeedProfile::Constant(EGO_SPEED),
        stops: Vec::new(),
        start_time: 0.0,
        looping: true,
        shape: None,
        // The scenario format's default mount: 1.5 m ahead of the vehicle's centre.
        mount: Pose2::new(1.5, 0.0, 0.0),
    }
}
