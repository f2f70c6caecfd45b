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

use std::f64::consts::{FRAC_PI_2, PI};

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::geometry::{Pose2, Vec2, wrap_angle};
use crate::scenario::{
    Agent, Behaviour, Building, Ego, Footprint, Furniture, FurnitureKind, Parked, PhysicsConfig,
    Scenario, SpeedProfile, Stop, TruthConfig, World,
};
use crate::sensor::SensorConfig;

/// Blocks along each axis.
pub const BLOCKS: usize = 8;
/// Distance between neighbouring street centre lines, metres.
pub const PITCH: f64 = 90.0;
/// Distance from a street's centre line to the nearest building face, metres.
pub const STREET_HALF_WIDTH: f64 = 10.0;
/// Offset of a traffic lane's centre from the street's centre line, metres.
pub const LANE_OFFSET: f64 = 1.75;
/// Offset of the line bicycles ride along, metres.
pub const BIKE_OFFSET: f64 = 3.1;
/// Offset of the parking lane's centre, metres.
pub const PARKING_OFFSET: f64 = 4.75;
/// Offset of the line of poles, trees and bins, metres.
pub const FURNITURE_OFFSET: f64 = 6.6;
/// Offset of the bus shelters' centres, metres.
pub const SHELTER_OFFSET: f64 = 7.0;
/// Offset of the line pedestrians walk along, metres.
pub const WALK_OFFSET: f64 = 8.2;
/// Speed of the ego, m/s (30 km/h).
pub const EGO_SPEED: f64 = 30.0 / 3.6;
/// Simulated duration, seconds.
pub const DURATION: f64 = 600.0;

/// Half the length of the stretch around an intersection kept free of furniture and
/// parked cars, metres.
const INTERSECTION_CLEARANCE: f64 = 12.0;
/// Half the width of the gap kept free of furniture and parked cars where pedestrians
/// cross mid-block, metres.
const CROSSING_CLEARANCE: f64 = 1.2;
/// Length of one parking space, metres.
const PARKING_SPACE: f64 = 6.0;
/// Spacing of the furniture slots along a sidewalk, metres.
const FURNITURE_SLOT: f64 = 5.5;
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
    let furniture = furniture(&mut rng, &crossings, &mut no_parking);
    let mut agents = Vec::new();
    cars_and_bikes(&mut rng, &mut agents);
    walkers(&mut rng, &mut agents);
    agents.extend(crossers);
    let parked = parked_cars(&mut rng, &no_parking);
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

/// Axis of a street.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Axis {
    /// Runs east–west, at `y = index · PITCH`.
    EastWest,
    /// Runs north–south, at `x = index · PITCH`.
    NorthSouth,
}

/// A street: its axis and the index of its centre line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Street {
    axis: Axis,
    index: usize,
}

impl Street {
    /// Every street of the grid, in a fixed order.
    fn all() -> impl Iterator<Item = Street> {
        [Axis::EastWest, Axis::NorthSouth]
            .into_iter()
            .flat_map(|axis| (0..=BLOCKS).map(move |index| Street { axis, index }))
    }

    /// The point `along` metres along the street (in the direction of increasing x or y)
    /// and `offset` metres to the left of that direction from its centre line.
    fn point(self, along: f64, offset: f64) -> Vec2 {
        let line = self.index as f64 * PITCH;
        match self.axis {
            Axis::EastWest => [along, line + offset],
            Axis::NorthSouth => [line - offset, along],
        }
    }

    /// Direction of increasing `along`, radians.
    fn yaw(self) -> f64 {
        match self.axis {
            Axis::EastWest => 0.0,
            Axis::NorthSouth => FRAC_PI_2,
        }
    }
}

/// A stretch of one side of a street where no car may park.
#[derive(Clone, Copy, Debug)]
struct NoParking {
    street: Street,
    /// +1 for the left side of the street (as in [`Street::point`]), -1 for the right.
    side: f64,
    from: f64,
    to: f64,
}

/// Up to nine buildings per block, one per lot.
fn buildings(rng: &mut ChaCha8Rng) -> Vec<Building> {
    let lot = (PITCH - 2.0 * STREET_HALF_WIDTH) / 3.0;
    let mut buildings = Vec::new();
    for block_x in 0..BLOCKS {
        for block_y in 0..BLOCKS {
            let x0 = block_x as f64 * PITCH + STREET_HALF_WIDTH;
            let y0 = block_y as f64 * PITCH + STREET_HALF_WIDTH;
            for lot_x in 0..3 {
                for lot_y in 0..3 {
                    let middle = lot_x == 1 && lot_y == 1;
                    if middle && rng.random_bool(0.5) {
                        continue;
                    }
                    // Street-facing sides are set back 0-1.5 m, the others leave a gap.
                    let mut margin = |faces_street: bool| {
                        if faces_street {
                            rng.random_range(0.0..1.5)
                        } else {
                            rng.random_range(0.5..2.0)
                        }
                    };
                    let west = x0 + lot_x as f64 * lot + margin(lot_x == 0);
                    let east = x0 + (lot_x + 1) as f64 * lot - margin(lot_x == 2);
                    let south = y0 + lot_y as f64 * lot + margin(lot_y == 0);
                    let north = y0 + (lot_y + 1) as f64 * lot - margin(lot_y == 2);
                    let footprint = lot_footprint(rng, [west, south], [east, north]);
                    buildings.push(Building {
                        name: format!("block-{block_x}-{block_y}-lot-{lot_x}-{lot_y}"),
                        footprint,
                        reflectivity: Some(rng.random_range(0.3..0.9)),
                    });
                }
            }
        }
    }
    buildings
}

/// A building filling the box `min`–`max`: a rectangle, an L (one corner cut away) or a
/// U (a notch in the middle of one side).
fn lot_footprint(rng: &mut ChaCha8Rng, min: Vec2, max: Vec2) -> Footprint {
    let center = [0.5 * (min[0] + max[0]), 0.5 * (min[1] + max[1])];
    let half = [0.5 * (max[0] - min[0]), 0.5 * (max[1] - min[1])];
    let choice: f64 = rng.random_range(0.0..1.0);
    // Which side or corner the concavity is on: 0..4.
    let side = rng.random_range(0..4_u8);
    if choice < 0.5 {
        return Footprint::Rect {
            center,
            size: [max[0] - min[0], max[1] - min[1]],
            yaw: 0.0,
        };
    }
    if choice < 0.8 {
        // L: cut the (+, +) corner of a local frame, then mirror it onto the chosen corner.
        let (a, b) = (half[0], half[1]);
        let cut = [
            rng.random_range(0.35..0.6) * 2.0 * a,
            rng.random_range(0.35..0.6) * 2.0 * b,
        ];
        let local = [
            [-a, -b],
            [a, -b],
            [a, b - cut[1]],
            [a - cut[0], b - cut[1]],
            [a - cut[0], b],
            [-a, b],
        ];
        let (sx, sy) = match side {
            0 => (1.0, 1.0),
            1 => (-1.0, 1.0),
            2 => (-1.0, -1.0),
            _ => (1.0, -1.0),
        };
        return Footprint::Polygon(
            local
                .iter()
                .map(|p| [center[0] + sx * p[0], center[1] + sy * p[1]])
                .collect(),
        );
    }
    // U: a notch in the +v side of a local (u, v) frame, turned onto the chosen side.
    let (a, b) = if side < 2 {
        (half[0], half[1])
    } else {
        (half[1], half[0])
    };
    let notch_half_width = rng.random_range(0.15..0.25) * 2.0 * a;
    let notch_depth = rng.random_range(0.3..0.6) * 2.0 * b;
    let local = [
        [-a, -b],
        [a, -b],
        [a, b],
        [notch_half_width, b],
        [notch_half_width, b - notch_depth],
        [-notch_half_width, b - notch_depth],
        [-notch_half_width, b],
        [-a, b],
    ];
    let place = |p: &Vec2| -> Vec2 {
        match side {
            0 => [center[0] + p[0], center[1] + p[1]],
            1 => [center[0] + p[0], center[1] - p[1]],
            2 => [center[0] + p[1], center[1] + p[0]],
            _ => [center[0] - p[1], center[1] + p[0]],
        }
    };
    Footprint::Polygon(local.iter().map(place).collect())
}

/// The stretches between intersections of every street: `(street, from, to)` in metres
/// along the street, clear of the intersections.
fn street_stretches() -> Vec<(Street, f64, f64)> {
    Street::all()
        .flat_map(|street| {
            (0..BLOCKS).map(move |segment| {
                let start = segment as f64 * PITCH;
                (
                    street,
                    start + INTERSECTION_CLEARANCE,
                    start + PITCH - INTERSECTION_CLEARANCE,
                )
            })
        })
        .collect()
}

/// Poles, trees, bins and bus shelters along every sidewalk, clear of the intersections
/// and of the mid-block `crossings`; a bus stop adds its no-parking zone.
fn furniture(
    rng: &mut ChaCha8Rng,
    crossings: &[(Street, f64)],
    no_parking: &mut Vec<NoParking>,
) -> Vec<Furniture> {
    let near_crossing = |street: Street, along: f64, clearance: f64| {
        crossings
            .iter()
            .any(|&(s, a)| s == street && (a - along).abs() < clearance)
    };
    let mut furniture = Vec::new();
    for (street, from, to) in street_stretches() {
        for side in [1.0, -1.0] {
            let slots = ((to - from) / FURNITURE_SLOT).floor() as usize;
            let shelter_slot = rng.random_bool(0.12).then_some(slots / 2).filter(|&slot| {
                !near_crossing(
                    street,
                    from + slot as f64 * FURNITURE_SLOT,
                    1.5 + CROSSING_CLEARANCE,
                )
            });
            for slot in 0..=slots {
                let along = from + slot as f64 * FURNITURE_SLOT;
                if near_crossing(street, along, CROSSING_CLEARANCE) {
                    continue;
                }
                if let Some(shelter) = shelter_slot {
                    if slot == shelter {
                        furniture.push(Furniture {
                            kind: FurnitureKind::BusShelter,
                            position: street.point(along, side * SHELTER_OFFSET),
                            yaw: street.yaw(),
                            shape: None,
                        });
                        no_parking.push(NoParking {
                            street,
                            side,
                            from: along - 10.0,
                            to: along + 10.0,
                        });
                        continue;
                    }
                    if slot.abs_diff(shelter) == 1 {
                        continue;
                    }
                }
                let kind = if slot % 4 == 0 {
                    Some(FurnitureKind::Pole)
                } else {
                    let draw: f64 = rng.random_range(0.0..1.0);
                    if draw < 0.35 {
                        Some(FurnitureKind::Tree)
                    } else if draw < 0.45 {
                        Some(FurnitureKind::Bin)
                    } else {
                        None
                    }
                };
                if let Some(kind) = kind {
                    furniture.push(Furniture {
                        kind,
                        position: street.point(along, side * FURNITURE_OFFSET),
                        yaw: 0.0,
                        shape: None,
                    });
                }
            }
        }
    }
    furniture
}

/// A closed polyline offset by `distance` to the right of its direction of travel, with
/// mitred corners.
fn offset_right(closed: &[Vec2], distance: f64) -> Vec<Vec2> {
    let n = closed.len();
    let right_normal = |from: Vec2, to: Vec2| -> Vec2 {
        let (dx, dy) = (to[0] - from[0], to[1] - from[1]);
        let length = dx.hypot(dy);
        [dy / length, -dx / length]
    };
    (0..n)
        .map(|i| {
            let previous = closed[(i + n - 1) % n];
            let here = closed[i];
            let next = closed[(i + 1) % n];
            let r_in = right_normal(previous, here);
            let r_out = right_normal(here, next);
            let denominator = 1.0 + r_in[0] * r_out[0] + r_in[1] * r_out[1];
            let scale = distance / denominator;
            [
                here[0] + (r_in[0] + r_out[0]) * scale,
                here[1] + (r_in[1] + r_out[1]) * scale,
            ]
        })
        .collect()
}

/// A route around a closed loop starting part-way along a random edge: the start point,
/// then every corner, closing back to the start.
fn loop_route(rng: &mut ChaCha8Rng, corners: &[Vec2]) -> Vec<Vec2> {
    let n = corners.len();
    let edge = rng.random_range(0..n);
    let fraction = rng.random_range(0.1..0.9);
    let (a, b) = (corners[edge], corners[(edge + 1) % n]);
    let start = [
        a[0] + (b[0] - a[0]) * fraction,
        a[1] + (b[1] - a[1]) * fraction,
    ];
    std::iter::once(start)
        .chain((1..=n).map(|k| corners[(edge + k) % n]))
        .collect()
}

/// The corners of a rectangle of street centre lines, counter-clockwise, reversed when
/// `clockwise`.
fn street_rectangle(rng: &mut ChaCha8Rng, max_blocks: usize, clockwise: bool) -> Vec<Vec2> {
    let mut corner = |max_blocks: usize| {
        let low = rng.random_range(0..BLOCKS);
        let span = rng.random_range(1..=max_blocks).min(BLOCKS - low);
        (low as f64 * PITCH, (low + span) as f64 * PITCH)
    };
    let (x0, x1) = corner(max_blocks);
    let (y0, y1) = corner(max_blocks);
    let mut corners = vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]];
    if clockwise {
        corners.reverse();
    }
    corners
}

/// Cars and bikes looping around rectangles of streets in either direction, some stopping
/// at one corner.
fn cars_and_bikes(rng: &mut ChaCha8Rng, agents: &mut Vec<Agent>) {
    for index in 0..CARS + BIKES {
        let car = index < CARS;
        let clockwise = rng.random_bool(0.5);
        let centre_line = street_rectangle(rng, if car { 3 } else { 2 }, clockwise);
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

/// Cars parked in a fifth of the parking spaces outside the no-parking zones, facing the
/// direction of traffic on their side.
fn parked_cars(rng: &mut ChaCha8Rng, no_parking: &[NoParking]) -> Vec<Parked> {
    let half_length = 0.5 * 4.5;
    let mut parked = Vec::new();
    for (street, from, to) in street_stretches() {
        for side in [1.0, -1.0] {
            let spaces = ((to - from) / PARKING_SPACE).floor() as usize;
            for space in 0..spaces {
                let along = from + (space as f64 + 0.5) * PARKING_SPACE;
                let blocked = no_parking.iter().any(|zone| {
                    zone.street == street
                        && zone.side == side
                        && along + half_length > zone.from
                        && along - half_length < zone.to
                });
                if blocked || !rng.random_bool(0.2) {
                    continue;
                }
                let jitter = rng.random_range(-0.6..0.6);
                parked.push(Parked {
                    position: street.point(along + jitter, side * PARKING_OFFSET),
                    yaw: wrap_angle(street.yaw() + if side > 0.0 { PI } else { 0.0 }),
                    shape: None,
                    reflectivity: Some(rng.random_range(0.15..0.8)),
                });
            }
        }
    }
    parked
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
