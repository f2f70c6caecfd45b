//! Procedural cities: `urbanscan generate --seed N [--blocks WxH] [--traffic LEVEL]`.
//!
//! [`generate`] builds a [`Scenario`] from [`CityOptions`]: a street grid of W × H
//! blocks laid out like the benchmark's reference city ([`crate::reference`]; the same
//! street cross-section, lanes and sidewalks), with
//!
//! - buildings on every block, cut into 2 × 2 to 3 × 3 lots: rectangles, L, U and T
//!   footprints set back from the street (an inner lot is sometimes a courtyard);
//! - poles, trees, bins and bus shelters on the sidewalks, and cars parked in the parking
//!   lanes, both clear of the intersections, the bus stops and the mid-block crossings;
//! - traffic lights on some of the inner (four-way) intersections: one stop line per
//!   approach lane and per cycling line, the east–west and north–south directions never
//!   green together;
//! - traffic scaled by [`Traffic`]: cars and bikes ([`Behaviour::Idm`]) looping around
//!   one to three blocks in their right-hand lane, several sharing a route and spread
//!   along it by [`Agent::route_offset`]; pedestrians ([`Behaviour::Social`]) walking
//!   around blocks on the sidewalks and crosswalks and around intersections over their
//!   crosswalks; a few mid-block crossers (scripted) who step out between parked cars
//!   when the ego comes near ([`Trigger::EgoWithin`]);
//! - an ego that drives a serpentine along every street of one axis at 30 km/h in its
//!   lane, stopping at red lights; the scenario lasts as long as that drive (at most
//!   [`MAX_DURATION`]).
//!
//! Every random draw comes from one `ChaCha8Rng` seeded with [`CityOptions::seed`], in a
//! fixed order, and nothing depends on hash-map order: the same options always give the
//! same scenario, and [`to_ron`](crate::to_ron) the same text, byte for byte.

use std::collections::BTreeMap;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::Traffic;
use crate::city::{
    self, Axis, BIKE_OFFSET, CROSSING_CLEARANCE, EGO_SPEED, Grid, LANE_OFFSET, LotShape, NoParking,
    PARKING_SPACE, PITCH, ShapeMix, Street, WALK_OFFSET, loop_route, offset_right,
    offset_right_open, street_rectangle,
};
use sim::agents::Trajectory;
use sim::geometry::{Pose2, Vec2};
use sim::polygon::{self, Outline};
use sim::scenario::{
    Agent, Behaviour, Building, CAR_SHAPE, Ego, Motion, PEDESTRIAN_SHAPE, PhysicsConfig, Scenario,
    Shape, SpeedProfile, Stop, TrafficLight, Trigger, TruthConfig, World,
};
use sim::sensor::SensorConfig;

/// Most blocks along either axis.
pub const MAX_BLOCKS: usize = 30;
/// Longest scenario, seconds: a longer ego drive is cut off there.
pub const MAX_DURATION: f64 = 600.0;
/// Distance from an intersection's centre to the stop lines of its approaches, metres
/// (before the crosswalks, which pedestrians walk at [`WALK_OFFSET`]).
pub const STOP_LINE_DISTANCE: f64 = 10.0;
/// Reach of the traffic lights of the car lanes, metres: less than the 1.35 m to the
/// cycling line, so that each governs its lane only.
pub const CAR_LIGHT_REACH: f64 = 1.2;
/// Reach of the traffic lights of the cycling lines, metres.
pub const BIKE_LIGHT_REACH: f64 = 1.0;
/// Amber phase of every light, seconds.
pub const AMBER: f64 = 3.0;

/// Building outlines of generated cities: 40 % rectangles, 25 % L, 20 % U, 15 % T.
const SHAPES: ShapeMix = ShapeMix {
    rect: 0.4,
    l: 0.65,
    u: 0.85,
};
/// Probability that an inner lot (3 × 3 cut) is a courtyard.
const EMPTY_INNER_LOT: f64 = 0.4;
/// Probability that an inner intersection has traffic lights.
const LIGHTS_PROBABILITY: f64 = 0.5;
/// Probability that a free parking space is taken.
const PARKING_OCCUPANCY: f64 = 0.25;
/// Vehicles sharing a route, or starting on different ones, start at least this far
/// apart, metres.
const VEHICLE_START_SPACING: f64 = 10.0;
/// Vehicles start at least this far from an intersection's centre, metres.
const VEHICLE_START_INTERSECTION_CLEARANCE: f64 = 14.0;
/// The ego stops this far (its centre) before a stop line, metres.
const EGO_STOP_BEFORE_LINE: f64 = 3.0;
/// The ego goes through a light that has at least this much green left, seconds.
const EGO_MIN_GREEN_LEFT: f64 = 1.0;
/// Mid-block crossings are at least this far from an intersection's centre, metres.
const CROSSING_INTERSECTION_CLEARANCE: f64 = 25.0;
/// Distance kept between a crosser and the ego at every instant of the crossing, metres.
const CROSSER_EGO_MARGIN: f64 = 1.0;
/// Time step of the checks that follow the ego, seconds.
const EGO_SAMPLE_STEP: f64 = 0.1;
/// Tries to place one body before giving up on it.
const PLACEMENT_TRIES: usize = 6;

/// What to generate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CityOptions {
    /// Seed of every random draw (also the scenario's own seed).
    pub seed: u64,
    /// Blocks along x (east) and y (north), each 1 to [`MAX_BLOCKS`].
    pub blocks: (usize, usize),
    /// How much moving traffic.
    pub traffic: Traffic,
}

impl Default for CityOptions {
    /// Seed 0, 4 × 4 blocks, medium traffic.
    fn default() -> Self {
        CityOptions {
            seed: 0,
            blocks: (4, 4),
            traffic: Traffic::Medium,
        }
    }
}

/// Why a city cannot be generated (or its options not read).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum GenerateError {
    /// A block count out of range.
    #[error(
        "blocks must be 1 to {max} along each axis, got {width}x{height}",
        max = MAX_BLOCKS
    )]
    Blocks {
        /// Blocks along x.
        width: usize,
        /// Blocks along y.
        height: usize,
    },
    /// Text that is not of the form `WxH`.
    #[error("blocks must be written WxH with two whole numbers, such as 4x3; got {text:?}")]
    BlocksSyntax {
        /// What was given.
        text: String,
    },
}

/// Reads a block count written `WxH` (`4x3`, also `4X3`), each 1 to [`MAX_BLOCKS`].
pub fn parse_blocks(text: &str) -> Result<(usize, usize), GenerateError> {
    let syntax = || GenerateError::BlocksSyntax {
        text: text.to_string(),
    };
    let (width, height) = text.trim().split_once(['x', 'X']).ok_or_else(syntax)?;
    let width: usize = width.trim().parse().map_err(|_| syntax())?;
    let height: usize = height.trim().parse().map_err(|_| syntax())?;
    check_blocks((width, height))?;
    Ok((width, height))
}

fn check_blocks((width, height): (usize, usize)) -> Result<(), GenerateError> {
    if (1..=MAX_BLOCKS).contains(&width) && (1..=MAX_BLOCKS).contains(&height) {
        Ok(())
    } else {
        Err(GenerateError::Blocks { width, height })
    }
}

/// The scenario's name: `city-<seed>-<W>x<H>-<level>`.
pub fn scenario_name(options: &CityOptions) -> String {
    let (width, height) = options.blocks;
    format!("city-{}-{width}x{height}-{}", options.seed, options.traffic)
}

/// Generates the city described by `options` (see the module documentation); fails only
/// for a block count out of range.
pub fn generate(options: &CityOptions) -> Result<Scenario, GenerateError> {
    check_blocks(options.blocks)?;
    let grid = Grid {
        blocks_x: options.blocks.0,
        blocks_y: options.blocks.1,
    };
    let traffic = options.traffic;
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);

    let (buildings, shapes): (Vec<Building>, Vec<LotShape>) =
        buildings(&mut rng, grid).into_iter().unzip();
    let (lights, lit) = traffic_lights(&mut rng, grid);
    let (ego, ego_rows, ego_time) = ego(&mut rng, grid, &lights);
    let duration = ego_time.min(MAX_DURATION);
    let ego_track = EgoTrack::new(&ego, duration);

    let blocks = (grid.blocks_x * grid.blocks_y) as f64;
    let pedestrians = target(traffic.pedestrians_per_block(), blocks);
    let crossers_wanted = if pedestrians == 0 {
        0
    } else {
        (pedestrians / 8).max(1)
    };
    let crossers = midblock_crossers(&mut rng, grid, &ego_rows, &ego_track, crossers_wanted);

    let crossings: Vec<(Street, f64)> = crossers.iter().map(|c| (c.street, c.along)).collect();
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
    let furniture = city::furniture(&mut rng, grid, &crossings, &mut no_parking);
    // The spaces either side of a crossing, on the side the crosser steps out from, are
    // always taken: the crosser appears between parked cars.
    let flank = PARKING_SPACE + CROSSING_CLEARANCE + 2.5;
    let parked = city::parked_cars(&mut rng, grid, &no_parking, |street, side, along| {
        let flanks_crossing = crossers
            .iter()
            .any(|c| c.street == street && c.side == side && (c.along - along).abs() < flank);
        if flanks_crossing {
            1.0
        } else {
            PARKING_OCCUPANCY
        }
    });

    let world = World {
        buildings,
        furniture,
        parked,
        traffic_lights: lights,
    };
    let mut starts = Starts::new(&world);
    starts.add_vehicle(start_pose(&ego.route, false, 0.0), CAR_SHAPE);
    let mut agents: Vec<Agent> = Vec::new();
    let mut crosser_agents = Vec::new();
    for (index, crosser) in crossers.into_iter().enumerate() {
        let pose = start_pose(&crosser.route, false, 0.0);
        if starts.pedestrian_fits(pose) {
            starts.add_pedestrian(pose);
            crosser_agents.push(crosser.into_agent(index));
        }
    }
    let mut routes = 0;
    routes += vehicles(
        &mut rng,
        grid,
        &mut starts,
        VehicleKind::Car,
        target(traffic.cars_per_block(), blocks),
        &mut agents,
    );
    routes += vehicles(
        &mut rng,
        grid,
        &mut starts,
        VehicleKind::Bike,
        target(traffic.bikes_per_block(), blocks),
        &mut agents,
    );
    let walkers = pedestrians.saturating_sub(crosser_agents.len());
    let sidewalk_walkers = (2 * walkers).div_ceil(3);
    routes += sidewalk_walkers_on(&mut rng, grid, &mut starts, sidewalk_walkers, &mut agents);
    routes += crosswalk_walkers_on(
        &mut rng,
        grid,
        &mut starts,
        walkers - sidewalk_walkers,
        &mut agents,
    );
    let crosser_count = crosser_agents.len();
    agents.extend(crosser_agents);

    let description = describe(
        options,
        &world,
        &shapes,
        &agents,
        routes,
        crosser_count,
        lit,
        &ego,
        duration,
    );
    Ok(Scenario {
        name: scenario_name(options),
        description,
        duration,
        seed: options.seed,
        sensor: SensorConfig::default(),
        ego,
        world,
        agents,
        truth: TruthConfig::default(),
        physics: PhysicsConfig::default(),
        behaviours: Default::default(),
        params: BTreeMap::new(),
        expect: Vec::new(),
    })
}

/// `rate × blocks`, rounded.
fn target(rate: f64, blocks: f64) -> usize {
    (rate * blocks).round() as usize
}

/// Every block cut into 2 × 2 to 3 × 3 lots, one building per lot (inner lots sometimes
/// left as courtyards).
fn buildings(rng: &mut ChaCha8Rng, grid: Grid) -> Vec<(Building, LotShape)> {
    let mut buildings = Vec::new();
    for block_x in 0..grid.blocks_x {
        for block_y in 0..grid.blocks_y {
            let lots = [rng.random_range(2..=3), rng.random_range(2..=3)];
            buildings.extend(city::block_buildings(
                rng,
                [block_x, block_y],
                lots,
                EMPTY_INNER_LOT,
                SHAPES,
            ));
        }
    }
    buildings
}

/// An approach to an intersection: the direction its traffic drives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Approach {
    Eastbound,
    Westbound,
    Northbound,
    Southbound,
}

impl Approach {
    const ALL: [Approach; 4] = [
        Approach::Eastbound,
        Approach::Westbound,
        Approach::Northbound,
        Approach::Southbound,
    ];

    fn name(self) -> &'static str {
        match self {
            Approach::Eastbound => "eastbound",
            Approach::Westbound => "westbound",
            Approach::Northbound => "northbound",
            Approach::Southbound => "southbound",
        }
    }

    /// The stop line of the lane `offset` metres right of the centre line, before the
    /// intersection at `center`.
    fn stop_line(self, center: Vec2, offset: f64) -> Vec2 {
        let d = STOP_LINE_DISTANCE;
        match self {
            Approach::Eastbound => [center[0] - d, center[1] - offset],
            Approach::Westbound => [center[0] + d, center[1] + offset],
            Approach::Northbound => [center[0] + offset, center[1] - d],
            Approach::Southbound => [center[0] - offset, center[1] + d],
        }
    }

    fn east_west(self) -> bool {
        matches!(self, Approach::Eastbound | Approach::Westbound)
    }
}

/// Traffic lights on about half of the inner intersections (at least one when there is
/// one): a light per approach lane and per approach cycling line. East–west traffic has
/// green from the start of the cycle, north–south traffic once east–west has had its
/// amber and an all-red clearance; both share one cycle. Also returns how many
/// intersections have lights.
fn traffic_lights(rng: &mut ChaCha8Rng, grid: Grid) -> (Vec<TrafficLight>, usize) {
    let inner: Vec<[usize; 2]> = (1..grid.blocks_x)
        .flat_map(|i| (1..grid.blocks_y).map(move |j| [i, j]))
        .collect();
    let mut chosen: Vec<[usize; 2]> = inner
        .iter()
        .copied()
        .filter(|_| rng.random_bool(LIGHTS_PROBABILITY))
        .collect();
    if chosen.is_empty() && !inner.is_empty() {
        let pick = rng.random_range(0..inner.len());
        chosen.extend(inner.get(pick).copied());
    }
    let mut lights = Vec::new();
    for &[i, j] in &chosen {
        let center = [i as f64 * PITCH, j as f64 * PITCH];
        let green_east_west = rng.random_range(15.0..30.0_f64).round();
        let green_north_south = rng.random_range(15.0..30.0_f64).round();
        let all_red = rng.random_range(1..=2) as f64;
        let cycle = green_east_west + green_north_south + 2.0 * (AMBER + all_red);
        for approach in Approach::ALL {
            let (green, offset) = if approach.east_west() {
                (green_east_west, 0.0)
            } else {
                // Into the cycle at t = 0: it turns green at t = green_east_west + AMBER
                // + all_red, when east–west traffic has had its amber and the clearance.
                (green_north_south, green_north_south + AMBER + all_red)
            };
            for (offset_from_centre, reach, suffix) in [
                (LANE_OFFSET, CAR_LIGHT_REACH, ""),
                (BIKE_OFFSET, BIKE_LIGHT_REACH, "-bike"),
            ] {
                lights.push(TrafficLight {
                    name: format!("light-{i}-{j}-{}{suffix}", approach.name()),
                    position: approach.stop_line(center, offset_from_centre),
                    reach,
                    green,
                    amber: AMBER,
                    red: cycle - green - AMBER,
                    offset,
                });
            }
        }
    }
    (lights, chosen.len())
}

/// One street the ego drives along, in the direction of increasing (`forward`) or
/// decreasing distance along it.
#[derive(Clone, Copy, Debug)]
struct EgoRow {
    street: Street,
    forward: bool,
}

/// The ego: a serpentine along every street of one axis (drawn), joined along the edge
/// streets, in the right-hand lane at [`EGO_SPEED`], with a stop before each red light;
/// with the streets it drives and the time the whole drive takes.
fn ego(rng: &mut ChaCha8Rng, grid: Grid, lights: &[TrafficLight]) -> (Ego, Vec<EgoRow>, f64) {
    let axis = if rng.random_bool(0.5) {
        Axis::EastWest
    } else {
        Axis::NorthSouth
    };
    let reverse_rows = rng.random_bool(0.5);
    let first_forward = rng.random_bool(0.5);
    let (count, length) = match axis {
        Axis::EastWest => (grid.blocks_y + 1, grid.blocks_x as f64 * PITCH),
        Axis::NorthSouth => (grid.blocks_x + 1, grid.blocks_y as f64 * PITCH),
    };
    let mut indices: Vec<usize> = (0..count).collect();
    if reverse_rows {
        indices.reverse();
    }
    let mut rows = Vec::new();
    let mut centre_line = Vec::new();
    for (k, index) in indices.into_iter().enumerate() {
        let street = Street { axis, index };
        let forward = (k % 2 == 0) == first_forward;
        let (from, to) = if forward {
            (0.0, length)
        } else {
            (length, 0.0)
        };
        centre_line.push(street.point(from, 0.0));
        centre_line.push(street.point(to, 0.0));
        rows.push(EgoRow { street, forward });
    }
    let lane = offset_right_open(&centre_line, LANE_OFFSET);
    let (route, stops, time) = stop_at_red_lights(&lane, lights);
    let ego = Ego {
        route,
        speed: SpeedProfile::Constant(EGO_SPEED),
        stops,
        start_time: 0.0,
        looping: false,
        shape: None,
        mount: Pose2::new(1.5, 0.0, 0.0),
    };
    (ego, rows, time)
}

/// Unit vector and length of `a → b`.
fn direction(a: Vec2, b: Vec2) -> (Vec2, f64) {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let length = dx.hypot(dy);
    if length > 0.0 {
        ([dx / length, dy / length], length)
    } else {
        ([0.0, 0.0], 0.0)
    }
}

/// Whether `light` governs a body driving `a → b`: its path passes within reach of the
/// stop line, heading towards the intersection the light guards (the grid node nearest
/// the stop line, which is before it).
fn governs(light: &TrafficLight, a: Vec2, b: Vec2) -> bool {
    if polygon::distance_to_segment(light.position, a, b) > light.reach {
        return false;
    }
    let (heading, length) = direction(a, b);
    let node = [
        (light.position[0] / PITCH).round() * PITCH,
        (light.position[1] / PITCH).round() * PITCH,
    ];
    let (towards, _) = direction(light.position, node);
    let along = (light.position[0] - a[0]) * heading[0] + (light.position[1] - a[1]) * heading[1];
    length > 0.0
        && along > 0.0
        && along < length
        && heading[0] * towards[0] + heading[1] * towards[1] > 0.9
}

/// Seconds to wait at a light reached at time `t` before going: none when it is green
/// for long enough, else until its next green, rounded up to a tenth of a second.
fn wait_for_green(light: &TrafficLight, t: f64) -> f64 {
    let cycle = light.cycle();
    let into = (t + light.offset).rem_euclid(cycle);
    if into < light.green - EGO_MIN_GREEN_LEFT {
        0.0
    } else {
        (10.0 * (cycle - into)).ceil() / 10.0
    }
}

/// The ego's route along `lane` with a waypoint and a stop before each light it reaches
/// on red (the ego is scripted and ignores lights otherwise), and the time it takes.
fn stop_at_red_lights(lane: &[Vec2], lights: &[TrafficLight]) -> (Vec<Vec2>, Vec<Stop>, f64) {
    let car_lights: Vec<&TrafficLight> = lights
        .iter()
        .filter(|light| light.reach == CAR_LIGHT_REACH)
        .collect();
    let mut route: Vec<Vec2> = lane.first().copied().into_iter().collect();
    let mut stops = Vec::new();
    let mut time = 0.0;
    for pair in lane.windows(2) {
        let &[a, b] = pair else { continue };
        let (heading, length) = direction(a, b);
        let mut on_segment: Vec<(f64, &TrafficLight)> = car_lights
            .iter()
            .filter(|light| governs(light, a, b))
            .map(|&light| {
                let along = (light.position[0] - a[0]) * heading[0]
                    + (light.position[1] - a[1]) * heading[1];
                (along, light)
            })
            .collect();
        on_segment.sort_by(|x, y| x.0.total_cmp(&y.0));
        let mut done = 0.0;
        for (along, light) in on_segment {
            let stop_at = along - EGO_STOP_BEFORE_LINE;
            if stop_at <= done + 0.5 {
                continue;
            }
            let arrival = time + (stop_at - done) / EGO_SPEED;
            let wait = wait_for_green(light, arrival);
            if wait > 0.0 {
                route.push([a[0] + heading[0] * stop_at, a[1] + heading[1] * stop_at]);
                stops.push(Stop {
                    waypoint: route.len() - 1,
                    duration: wait,
                });
                time = arrival + wait;
                done = stop_at;
            }
        }
        time += (length - done) / EGO_SPEED;
        route.push(b);
    }
    (route, stops, time)
}

/// The ego's pose sampled every [`EGO_SAMPLE_STEP`] over the scenario.
struct EgoTrack {
    poses: Vec<Pose2>,
}

impl EgoTrack {
    fn new(ego: &Ego, duration: f64) -> EgoTrack {
        let trajectory = Trajectory::new(&ego.motion());
        let samples = (duration / EGO_SAMPLE_STEP).ceil() as usize;
        let poses = (0..=samples)
            .map(|k| trajectory.state_at(k as f64 * EGO_SAMPLE_STEP).pose)
            .collect();
        EgoTrack { poses }
    }

    /// First sampled time at which the ego's reference point is within `distance` of
    /// `point`.
    fn first_within(&self, point: Vec2, distance: f64) -> Option<f64> {
        self.poses
            .iter()
            .position(|pose| (pose.x - point[0]).hypot(pose.y - point[1]) < distance)
            .map(|k| k as f64 * EGO_SAMPLE_STEP)
    }

    /// The sampled pose at or just before `t`.
    fn at(&self, t: f64) -> Option<&Pose2> {
        let k = (t / EGO_SAMPLE_STEP).floor();
        if k < 0.0 {
            return None;
        }
        self.poses.get(k as usize).or(self.poses.last())
    }
}

/// A pedestrian who crosses a street mid-block when the ego comes near.
struct Crosser {
    street: Street,
    /// Where it crosses, metres along the street.
    along: f64,
    /// The side it starts from (+1 left of the street's direction, -1 right).
    side: f64,
    route: Vec<Vec2>,
    speed: f64,
    trigger: f64,
}

impl Crosser {
    fn motion(&self, start_time: f64) -> Motion {
        Motion {
            route: self.route.clone(),
            speed: SpeedProfile::Constant(self.speed),
            stops: Vec::new(),
            start_time,
            looping: false,
        }
    }

    fn into_agent(self, index: usize) -> Agent {
        Agent {
            name: format!("crosser-{index}"),
            class: "pedestrian".to_string(),
            shape: None,
            route: self.route,
            speed: SpeedProfile::Constant(self.speed),
            stops: Vec::new(),
            start_time: 0.0,
            looping: false,
            reflectivity: None,
            behaviour: Behaviour::Scripted,
            trigger: Some(Trigger::EgoWithin(self.trigger)),
            route_offset: 0.0,
        }
    }
}

/// Up to `wanted` pedestrians crossing the streets the ego drives, mid-block, each
/// started by the ego coming within 15–40 m and timed (checked against the ego's drive)
/// so that the ego never runs into them.
fn midblock_crossers(
    rng: &mut ChaCha8Rng,
    grid: Grid,
    rows: &[EgoRow],
    track: &EgoTrack,
    wanted: usize,
) -> Vec<Crosser> {
    let mut crossers: Vec<Crosser> = Vec::new();
    if rows.is_empty() {
        return crossers;
    }
    for _ in 0..wanted * PLACEMENT_TRIES {
        if crossers.len() == wanted {
            break;
        }
        let Some(&row) = rows.get(rng.random_range(0..rows.len())) else {
            continue;
        };
        let segment = rng.random_range(0..grid.segments(row.street).max(1));
        let along = segment as f64 * PITCH
            + rng.random_range(
                CROSSING_INTERSECTION_CLEARANCE..PITCH - CROSSING_INTERSECTION_CLEARANCE,
            );
        let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        let speed = rng.random_range(1.0..1.6);
        let trigger = rng.random_range(15.0..40.0);
        // Along the far sidewalk after crossing, in the ego's direction of travel.
        let onwards = if row.forward { 4.0 } else { -4.0 };
        let crosser = Crosser {
            street: row.street,
            along,
            side,
            route: vec![
                row.street.point(along, side * WALK_OFFSET),
                row.street.point(along, -side * WALK_OFFSET),
                row.street.point(along + onwards, -side * WALK_OFFSET),
            ],
            speed,
            trigger,
        };
        let clear_of_others = crossers
            .iter()
            .all(|c| c.street != crosser.street || (c.along - crosser.along).abs() > 12.0);
        if clear_of_others && crosser_is_safe(&crosser, track) {
            crossers.push(crosser);
        }
    }
    crossers
}

/// Whether the ego triggers the crosser during the scenario and then never comes within
/// [`CROSSER_EGO_MARGIN`] of it while it walks.
fn crosser_is_safe(crosser: &Crosser, track: &EgoTrack) -> bool {
    let Some(&start) = crosser.route.first() else {
        return false;
    };
    let Some(triggered) = track.first_within(start, crosser.trigger) else {
        return false;
    };
    let walk = Trajectory::new(&crosser.motion(triggered));
    let Some(end) = walk.end_time() else {
        return false;
    };
    let radius = match PEDESTRIAN_SHAPE {
        Shape::Circle { radius } => radius,
        Shape::Box { width, .. } => 0.5 * width,
    };
    let steps = ((end - triggered) / EGO_SAMPLE_STEP).ceil() as usize + 10;
    (0..=steps).all(|k| {
        let t = triggered + k as f64 * EGO_SAMPLE_STEP;
        let Some(ego) = track.at(t) else {
            return true;
        };
        let body = Outline::of_shape(&CAR_SHAPE, ego);
        let person = Outline::Circle {
            center: walk.state_at(t).pose.translation(),
            radius: radius + CROSSER_EGO_MARGIN,
        };
        !body.overlaps(&person)
    })
}

/// Length of a route, the closing segment of a looping one included.
fn route_length(route: &[Vec2], looping: bool) -> f64 {
    let open: f64 = route.windows(2).map(|w| direction(w[0], w[1]).1).sum();
    let closing = match (looping, route.first(), route.last()) {
        (true, Some(&first), Some(&last)) => direction(last, first).1,
        _ => 0.0,
    };
    open + closing
}

/// The pose `offset` metres along a route (wrapping round a looping one), heading along
/// its segment there.
fn start_pose(route: &[Vec2], looping: bool, offset: f64) -> Pose2 {
    let mut points: Vec<Vec2> = route.to_vec();
    if looping && let Some(&first) = route.first() {
        points.push(first);
    }
    let total = route_length(route, looping);
    let mut remaining = if looping && total > 0.0 {
        offset.rem_euclid(total)
    } else {
        offset
    };
    let mut last = Pose2::new(0.0, 0.0, 0.0);
    for pair in points.windows(2) {
        let (heading, length) = direction(pair[0], pair[1]);
        if length == 0.0 {
            continue;
        }
        let yaw = heading[1].atan2(heading[0]);
        if remaining <= length {
            return Pose2::new(
                pair[0][0] + heading[0] * remaining,
                pair[0][1] + heading[1] * remaining,
                yaw,
            );
        }
        remaining -= length;
        last = Pose2::new(pair[1][0], pair[1][1], yaw);
    }
    last
}

/// Axis-aligned bounds of an outline, grown by `margin`.
fn bounds(outline: &Outline, margin: f64) -> (Vec2, Vec2) {
    let (min, max) = match outline {
        Outline::Circle { center, radius } => (
            [center[0] - radius, center[1] - radius],
            [center[0] + radius, center[1] + radius],
        ),
        Outline::Polygon(vertices) => vertices.iter().fold(
            ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]),
            |(min, max), v| {
                (
                    [min[0].min(v[0]), min[1].min(v[1])],
                    [max[0].max(v[0]), max[1].max(v[1])],
                )
            },
        ),
    };
    (
        [min[0] - margin, min[1] - margin],
        [max[0] + margin, max[1] + margin],
    )
}

/// Side of the cells of [`Cells`], metres.
const CELL: f64 = 10.0;

/// Items bucketed by the square cells their bounds cover (a `BTreeMap`: no dependence on
/// hash order).
#[derive(Default)]
struct Cells {
    cells: BTreeMap<(i64, i64), Vec<usize>>,
}

impl Cells {
    fn span((min, max): (Vec2, Vec2)) -> impl Iterator<Item = (i64, i64)> {
        let cell = |v: f64| (v / CELL).floor() as i64;
        let (x0, x1, y0, y1) = (cell(min[0]), cell(max[0]), cell(min[1]), cell(max[1]));
        (x0..=x1).flat_map(move |x| (y0..=y1).map(move |y| (x, y)))
    }

    fn insert(&mut self, area: (Vec2, Vec2), item: usize) {
        for key in Cells::span(area) {
            self.cells.entry(key).or_default().push(item);
        }
    }

    /// The items whose cells meet `area`, each once, in increasing order.
    fn near(&self, area: (Vec2, Vec2)) -> Vec<usize> {
        let mut items: Vec<usize> = Cells::span(area)
            .filter_map(|key| self.cells.get(&key))
            .flatten()
            .copied()
            .collect();
        items.sort_unstable();
        items.dedup();
        items
    }
}

/// The static outlines and the start poses of the moving bodies placed so far, for
/// keeping starts apart.
struct Starts {
    statics: Vec<Outline>,
    static_cells: Cells,
    /// Start outlines, with whether each is a vehicle.
    bodies: Vec<(Outline, Vec2, bool)>,
    body_cells: Cells,
}

impl Starts {
    fn new(world: &World) -> Starts {
        let mut statics: Vec<Outline> = world
            .buildings
            .iter()
            .map(|b| Outline::of_footprint(&b.footprint))
            .collect();
        statics.extend(world.furniture.iter().map(|f| {
            Outline::of_shape(
                &f.outline_shape(),
                &Pose2::new(f.position[0], f.position[1], f.yaw),
            )
        }));
        statics.extend(world.parked.iter().map(|p| {
            Outline::of_shape(
                &p.outline_shape(),
                &Pose2::new(p.position[0], p.position[1], p.yaw),
            )
        }));
        let mut static_cells = Cells::default();
        for (index, outline) in statics.iter().enumerate() {
            static_cells.insert(bounds(outline, 0.0), index);
        }
        Starts {
            statics,
            static_cells,
            bodies: Vec::new(),
            body_cells: Cells::default(),
        }
    }

    /// Whether `body` overlaps a static outline.
    fn hits_static(&self, body: &Outline) -> bool {
        self.static_cells
            .near(bounds(body, 0.0))
            .into_iter()
            .filter_map(|index| self.statics.get(index))
            .any(|outline| outline.overlaps(body))
    }

    /// Starts within `distance` of `point`, with whether each is a vehicle.
    fn near(&self, point: Vec2, distance: f64) -> impl Iterator<Item = &(Outline, Vec2, bool)> {
        let area = (
            [point[0] - distance, point[1] - distance],
            [point[0] + distance, point[1] + distance],
        );
        self.body_cells
            .near(area)
            .into_iter()
            .filter_map(|index| self.bodies.get(index))
            .filter(move |(_, centre, _)| {
                (centre[0] - point[0]).hypot(centre[1] - point[1]) < distance
            })
    }

    fn add(&mut self, outline: Outline, centre: Vec2, vehicle: bool) {
        self.body_cells
            .insert(bounds(&outline, 0.0), self.bodies.len());
        self.bodies.push((outline, centre, vehicle));
    }

    /// Whether a vehicle of `shape` may start at `pose`: clear of the intersections, of
    /// every static outline, [`VEHICLE_START_SPACING`] from every other vehicle and 4 m
    /// from every pedestrian.
    fn vehicle_fits(&self, pose: Pose2, shape: Shape) -> bool {
        let centre = pose.translation();
        let node = [
            (centre[0] / PITCH).round() * PITCH,
            (centre[1] / PITCH).round() * PITCH,
        ];
        if (centre[0] - node[0]).hypot(centre[1] - node[1]) < VEHICLE_START_INTERSECTION_CLEARANCE {
            return false;
        }
        let outline = Outline::of_shape(&shape, &pose);
        !self.hits_static(&outline)
            && self
                .near(centre, VEHICLE_START_SPACING)
                .all(|&(_, other, vehicle)| {
                    !vehicle && (other[0] - centre[0]).hypot(other[1] - centre[1]) >= 4.0
                })
    }

    fn add_vehicle(&mut self, pose: Pose2, shape: Shape) {
        self.add(Outline::of_shape(&shape, &pose), pose.translation(), true);
    }

    /// Whether a pedestrian may start at `pose`: clear of every static outline, 1 m from
    /// every other pedestrian and 4 m from every vehicle.
    fn pedestrian_fits(&self, pose: Pose2) -> bool {
        let centre = pose.translation();
        let outline = Outline::of_shape(&PEDESTRIAN_SHAPE, &pose);
        !self.hits_static(&outline)
            && self.near(centre, 4.0).all(|&(_, other, vehicle)| {
                !vehicle && (other[0] - centre[0]).hypot(other[1] - centre[1]) >= 1.0
            })
    }

    fn add_pedestrian(&mut self, pose: Pose2) {
        self.add(
            Outline::of_shape(&PEDESTRIAN_SHAPE, &pose),
            pose.translation(),
            false,
        );
    }
}

/// Cars or bikes.
#[derive(Clone, Copy, PartialEq, Eq)]
enum VehicleKind {
    Car,
    Bike,
}

/// Places `bodies` along a shared looping `route`, evenly spread from a random start
/// with a little jitter, each where `fits` allows; returns the offsets placed.
fn spread_along(
    rng: &mut ChaCha8Rng,
    route: &[Vec2],
    bodies: usize,
    mut place: impl FnMut(Pose2) -> bool,
) -> Vec<f64> {
    let length = route_length(route, true);
    let mut offsets = Vec::new();
    if !length.is_finite() || length <= 0.0 || bodies == 0 {
        return offsets;
    }
    let spacing = length / bodies as f64;
    let base = rng.random_range(0.0..length);
    for k in 0..bodies {
        for _ in 0..PLACEMENT_TRIES {
            let jitter = rng.random_range(-0.2..0.2) * spacing;
            let offset = (base + k as f64 * spacing + jitter).rem_euclid(length);
            if place(start_pose(route, true, offset)) {
                offsets.push(offset);
                break;
            }
        }
    }
    offsets
}

/// About `wanted` cars or bikes in groups of one to three (bikes one or two) sharing a
/// looping route around one to three blocks (bikes two) in their lane, either way round;
/// returns how many routes were used.
fn vehicles(
    rng: &mut ChaCha8Rng,
    grid: Grid,
    starts: &mut Starts,
    kind: VehicleKind,
    wanted: usize,
    agents: &mut Vec<Agent>,
) -> usize {
    let (shape, offset, max_blocks, max_group, class) = match kind {
        VehicleKind::Car => (CAR_SHAPE, LANE_OFFSET, 3, 3, "car"),
        VehicleKind::Bike => (sim::scenario::BIKE_SHAPE, BIKE_OFFSET, 2, 2, "bike"),
    };
    let mut made = 0;
    let mut routes = 0;
    for _ in 0..wanted * 2 {
        if made >= wanted {
            break;
        }
        let group = rng.random_range(1..=max_group).min(wanted - made);
        let clockwise = rng.random_bool(0.5);
        let centre_line = street_rectangle(rng, grid, max_blocks, clockwise);
        let lane = offset_right(&centre_line, offset);
        let route = loop_route(rng, &lane);
        let offsets = spread_along(rng, &route, group, |pose| {
            if starts.vehicle_fits(pose, shape) {
                starts.add_vehicle(pose, shape);
                true
            } else {
                false
            }
        });
        if !offsets.is_empty() {
            routes += 1;
        }
        for route_offset in offsets {
            let (speed, reflectivity) = match kind {
                VehicleKind::Car => (
                    rng.random_range(8.0..14.0),
                    Some(rng.random_range(0.15..0.8)),
                ),
                VehicleKind::Bike => (rng.random_range(4.0..7.0), None),
            };
            agents.push(Agent {
                name: format!("{class}-{made}"),
                class: class.to_string(),
                shape: None,
                route: route.clone(),
                speed: SpeedProfile::Constant(speed),
                stops: Vec::new(),
                start_time: 0.0,
                looping: true,
                reflectivity,
                behaviour: Behaviour::Idm,
                trigger: None,
                route_offset,
            });
            made += 1;
        }
    }
    routes
}

/// A looping walk (social force) for each of `offsets` along `route`.
fn walkers_along(
    rng: &mut ChaCha8Rng,
    prefix: &str,
    route: &[Vec2],
    offsets: Vec<f64>,
    agents: &mut Vec<Agent>,
    count: &mut usize,
) {
    for route_offset in offsets {
        agents.push(Agent {
            name: format!("{prefix}-{count}"),
            class: "pedestrian".to_string(),
            shape: None,
            route: route.to_vec(),
            speed: SpeedProfile::Constant(rng.random_range(1.0..1.6)),
            stops: Vec::new(),
            start_time: 0.0,
            looping: true,
            reflectivity: None,
            behaviour: Behaviour::Social,
            trigger: None,
            route_offset,
        });
        *count += 1;
    }
}

/// Places pedestrians along `route` (groups share it) where they fit.
fn place_pedestrians(
    rng: &mut ChaCha8Rng,
    starts: &mut Starts,
    route: &[Vec2],
    group: usize,
) -> Vec<f64> {
    spread_along(rng, route, group, |pose| {
        if starts.pedestrian_fits(pose) {
            starts.add_pedestrian(pose);
            true
        } else {
            false
        }
    })
}

/// About `wanted` pedestrians in groups of one to three walking round one or two blocks
/// (either way round) on the sidewalk, crossing streets on the crosswalks; returns how
/// many routes were used.
fn sidewalk_walkers_on(
    rng: &mut ChaCha8Rng,
    grid: Grid,
    starts: &mut Starts,
    wanted: usize,
    agents: &mut Vec<Agent>,
) -> usize {
    let mut made = 0;
    let mut routes = 0;
    for _ in 0..wanted * 2 {
        if made >= wanted {
            break;
        }
        let group = rng.random_range(1..=3).min(wanted - made);
        let clockwise = rng.random_bool(0.5);
        let blocks = street_rectangle(rng, grid, 2, false);
        let (Some(&[x0, y0]), Some(&[x1, y1])) = (blocks.first(), blocks.get(2)) else {
            continue;
        };
        let mut corners = vec![
            [x0 + WALK_OFFSET, y0 + WALK_OFFSET],
            [x1 - WALK_OFFSET, y0 + WALK_OFFSET],
            [x1 - WALK_OFFSET, y1 - WALK_OFFSET],
            [x0 + WALK_OFFSET, y1 - WALK_OFFSET],
        ];
        if clockwise {
            corners.reverse();
        }
        let route = loop_route(rng, &corners);
        let offsets = place_pedestrians(rng, starts, &route, group);
        if !offsets.is_empty() {
            routes += 1;
        }
        walkers_along(rng, "walker", &route, offsets, agents, &mut made);
    }
    routes
}

/// About `wanted` pedestrians in groups of one or two walking round an intersection over
/// its four crosswalks; returns how many routes were used.
fn crosswalk_walkers_on(
    rng: &mut ChaCha8Rng,
    grid: Grid,
    starts: &mut Starts,
    wanted: usize,
    agents: &mut Vec<Agent>,
) -> usize {
    let mut made = 0;
    let mut routes = 0;
    for _ in 0..wanted * 2 {
        if made >= wanted {
            break;
        }
        let group = rng.random_range(1..=2).min(wanted - made);
        let x = rng.random_range(0..=grid.blocks_x) as f64 * PITCH;
        let y = rng.random_range(0..=grid.blocks_y) as f64 * PITCH;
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
        let offsets = place_pedestrians(rng, starts, &route, group);
        if !offsets.is_empty() {
            routes += 1;
        }
        walkers_along(rng, "crosswalk", &route, offsets, agents, &mut made);
    }
    routes
}

/// The scenario's description: what the city holds.
#[allow(clippy::too_many_arguments)]
fn describe(
    options: &CityOptions,
    world: &World,
    shapes: &[LotShape],
    agents: &[Agent],
    routes: usize,
    crossers: usize,
    lit: usize,
    ego: &Ego,
    duration: f64,
) -> String {
    let shape_count = |kind: LotShape| shapes.iter().filter(|&&s| s == kind).count();
    let [rectangles, ls, us, ts] =
        [LotShape::Rect, LotShape::L, LotShape::U, LotShape::T].map(shape_count);
    let count = |class: &str| agents.iter().filter(|a| a.class == class).count();
    let (width, height) = options.blocks;
    let ego_length = route_length(&ego.route, false);
    format!(
        "Generated city (seed {seed}, traffic {traffic}): {width} x {height} blocks of {PITCH} m; \
         {buildings} ({rectangles} rectangular, {ls} L, {us} U, {ts} T), {furniture}, {parked}, \
         traffic lights at {lit}; {cars} and {bikes} (IDM) and {walkers} (social force) on \
         {routes} (some shared), {crossers} started by the ego; the ego drives a \
         {ego_length:.0} m serpentine at 30 km/h in its lane, stopping at red lights \
         ({duration:.0} s).",
        seed = options.seed,
        traffic = options.traffic,
        buildings = plural(world.buildings.len(), "building", "buildings"),
        furniture = plural(
            world.furniture.len(),
            "piece of furniture",
            "pieces of furniture"
        ),
        parked = plural(world.parked.len(), "parked car", "parked cars"),
        lit = plural(lit, "intersection", "intersections"),
        cars = plural(count("car"), "car", "cars"),
        bikes = plural(count("bike"), "bike", "bikes"),
        walkers = plural(
            count("pedestrian").saturating_sub(crossers),
            "pedestrian",
            "pedestrians"
        ),
        routes = plural(routes, "looping route", "looping routes"),
        crossers = plural(crossers, "mid-block crosser", "mid-block crossers"),
    )
}

/// `count` and the noun, singular for one.
fn plural(count: usize, one: &str, many: &str) -> String {
    format!("{count} {}", if count == 1 { one } else { many })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_parse_and_are_bounded() {
        assert_eq!(parse_blocks("4x3"), Ok((4, 3)));
        assert_eq!(parse_blocks(" 30X1 "), Ok((30, 1)));
        for bad in ["4", "x3", "4x", "4x3x2", "-1x2", "ax2", ""] {
            assert!(
                matches!(parse_blocks(bad), Err(GenerateError::BlocksSyntax { .. })),
                "{bad}"
            );
        }
        assert_eq!(
            parse_blocks("0x3"),
            Err(GenerateError::Blocks {
                width: 0,
                height: 3
            })
        );
        let error = parse_blocks("31x2").unwrap_err();
        assert_eq!(
            error.to_string(),
            "blocks must be 1 to 30 along each axis, got 31x2"
        );
        for blocks in [(0, 1), (1, 0), (31, 4), (4, 31)] {
            let options = CityOptions {
                blocks,
                ..CityOptions::default()
            };
            assert_eq!(
                generate(&options),
                Err(GenerateError::Blocks {
                    width: blocks.0,
                    height: blocks.1
                })
            );
        }
    }

    #[test]
    fn default_options() {
        let options = CityOptions::default();
        assert_eq!(options.seed, 0);
        assert_eq!(options.blocks, (4, 4));
        assert_eq!(options.traffic, Traffic::Medium);
        assert_eq!(scenario_name(&options), "city-0-4x4-medium");
    }

    #[test]
    fn start_pose_walks_and_wraps_a_loop() {
        let square = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]];
        assert_eq!(route_length(&square, true), 40.0);
        assert_eq!(route_length(&square, false), 30.0);
        let pose = start_pose(&square, true, 15.0);
        assert!((pose.x - 10.0).abs() < 1e-12 && (pose.y - 5.0).abs() < 1e-12);
        assert!((pose.yaw - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        // The closing segment, and a wrap round.
        let pose = start_pose(&square, true, 75.0);
        assert!((pose.x - 0.0).abs() < 1e-12 && (pose.y - 5.0).abs() < 1e-12);
        assert!((pose.yaw + std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    fn light_at(position: Vec2, offset: f64) -> TrafficLight {
        TrafficLight {
            name: String::new(),
            position,
            reach: CAR_LIGHT_REACH,
            green: 20.0,
            amber: 3.0,
            red: 25.0,
            offset,
        }
    }

    #[test]
    fn the_ego_waits_for_green() {
        // The stop line of eastbound traffic 10 m before the intersection at x = 90.
        let lane = [[0.0, 0.0], [200.0, 0.0]];
        let light = light_at([80.0, 0.0], 0.0);
        // Arrives at the stop point 77 m along at 77 / EGO_SPEED = 9.24 s: green, goes.
        let (route, stops, time) = stop_at_red_lights(&lane, &[light]);
        assert!(stops.is_empty() && route.len() == 2);
        assert!((time - 200.0 / EGO_SPEED).abs() < 1e-9);
        // Shifted by 12 s it arrives 21.24 s into the cycle (amber): waits until 48 s.
        let (route, stops, time) = stop_at_red_lights(&lane, &[light_at([80.0, 0.0], 12.0)]);
        assert_eq!(route, vec![[0.0, 0.0], [77.0, 0.0], [200.0, 0.0]]);
        let arrival = 77.0 / EGO_SPEED;
        assert_eq!(stops.len(), 1);
        assert_eq!(stops[0].waypoint, 1);
        let exact = 48.0 - (arrival + 12.0);
        assert!(stops[0].duration >= exact && stops[0].duration < exact + 0.1);
        assert!((time - (200.0 / EGO_SPEED + stops[0].duration)).abs() < 1e-9);
        // Driving the other way it is not governed.
        let back = [[200.0, 0.0], [0.0, 0.0]];
        let (_, stops, _) = stop_at_red_lights(&back, &[light_at([80.0, 0.0], 12.0)]);
        assert!(stops.is_empty());
    }
}
