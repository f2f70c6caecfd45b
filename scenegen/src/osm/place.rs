//! Putting the scene together: furniture, the ego's drive, parked cars and moving road
//! users, each checked against buildings and against one another, then the scenario.

use std::collections::BTreeMap;
use std::path::Path;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::buildings::{self, Skip};
use super::network::{self, Graph, Mode, Network, Walk};
use super::spatial::{Grid, Outlines, bounds};
use super::{Context, ImportOptions, ImportStats, OsmError};
use sim::agents::traffic::start_pose;
use sim::geometry::{Pose2, Vec2};
use sim::polygon::Outline;
use sim::scenario::{
    Agent, BIKE_SHAPE, Behaviour, Building, CAR_SHAPE, Ego, Footprint, Furniture, FurnitureKind,
    PEDESTRIAN_SHAPE, Parked, Scenario, Shape, SpeedProfile, World,
};

/// Speed of the ego, m/s (30 km/h).
pub const EGO_SPEED: f64 = 30.0 / 3.6;
/// Longest scenario, seconds.
pub const MAX_DURATION: f64 = 600.0;
/// The ego's route is searched up to this length, metres.
const EGO_MAX_ROUTE: f64 = 3000.0;
/// A route of this length ends the ego's search early, metres.
const EGO_GOOD_ROUTE: f64 = 2000.0;
/// A shorter ego route is reported, metres.
const EGO_MIN_ROUTE: f64 = 1000.0;
/// Parked cars keep this far from road junctions, metres.
const JUNCTION_CLEARANCE: f64 = 12.0;
/// Parked cars keep this far from pedestrian crossings, metres.
const CROSSING_CLEARANCE: f64 = 6.0;
/// Spacing of parking slots along a kerb, metres.
const PARKING_SLOT: f64 = 6.5;
/// Gap between a carriageway's edge and a parked car's side, metres.
const PARKING_GAP: f64 = 0.2;
/// Road users start on an edge within this distance of a vertex of the ego's route with
/// probability [`NEAR_EGO_SHARE`], metres.
const NEAR_EGO: f64 = 120.0;
/// Share of road users started near the ego's route.
const NEAR_EGO_SHARE: f64 = 0.7;
/// Shape of a bench.
const BENCH: Shape = Shape::Box {
    length: 1.8,
    width: 0.6,
};

/// A finished scene.
pub(crate) struct Built {
    pub scenario: Scenario,
    pub warnings: Vec<String>,
    pub stats: ImportStats,
}

/// Reasons a candidate piece of furniture was skipped, counted.
#[derive(Default)]
struct FurnitureSkips {
    outside: usize,
    in_building: usize,
    on_road: usize,
    overlapping: usize,
    in_the_way: usize,
}

fn half_extent(shape: &Shape) -> (f64, f64) {
    match *shape {
        Shape::Box { length, width } => (0.5 * length, 0.5 * width),
        Shape::Circle { radius } => (radius, radius),
    }
}

fn grown(shape: &Shape, margin: f64) -> Shape {
    match *shape {
        Shape::Box { length, width } => Shape::Box {
            length: length + 2.0 * margin,
            width: width + 2.0 * margin,
        },
        Shape::Circle { radius } => Shape::Circle {
            radius: radius + margin,
        },
    }
}

fn length_of(route: &[Vec2]) -> f64 {
    route
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum()
}

/// The segments of a route, the closing one of a loop included.
fn segments(route: &[Vec2], looping: bool) -> Vec<(Vec2, Vec2)> {
    let mut out: Vec<(Vec2, Vec2)> = route.windows(2).map(|w| (w[0], w[1])).collect();
    if looping && let (Some(&first), Some(&last)) = (route.first(), route.last()) {
        out.push((last, first));
    }
    out
}

/// The strips (centre-line segments) with a grid over their boxes grown by their half
/// widths.
struct Strips<'a> {
    net: &'a Network,
    grid: Grid,
}

impl<'a> Strips<'a> {
    fn new(net: &'a Network) -> Strips<'a> {
        let mut grid = Grid::default();
        for (index, strip) in net.strips.iter().enumerate() {
            let (min, max) = bounds(&[strip.a, strip.b]);
            let h = strip.half_width;
            grid.insert(index, [min[0] - h, min[1] - h], [max[0] + h, max[1] + h]);
        }
        Strips { net, grid }
    }

    /// The strips within `radius` of `point`, with their distances.
    fn near(&self, point: Vec2, radius: f64) -> Vec<(usize, f64)> {
        self.grid
            .query(
                [point[0] - radius, point[1] - radius],
                [point[0] + radius, point[1] + radius],
            )
            .into_iter()
            .filter_map(|i| {
                let s = self.net.strips.get(i)?;
                let d = sim::polygon::distance_to_segment(point, s.a, s.b);
                (d < radius + s.half_width).then_some((i, d))
            })
            .collect()
    }

    /// The carriageway (car strip) an outline reaches into, if any.
    fn carriageway(&self, outline: &Outline, reach: f64) -> Option<usize> {
        let (min, max) = super::spatial::outline_bounds(outline);
        let centre = [0.5 * (min[0] + max[0]), 0.5 * (min[1] + max[1])];
        self.near(centre, reach)
            .into_iter()
            .filter(|(i, _)| {
                self.net.strips.get(*i).is_some_and(|s| {
                    s.mode == Mode::Car
                        && super::spatial::segment_outline_distance(s.a, s.b, outline)
                            < s.half_width
                })
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
    }

    /// Direction (yaw) of the nearest strip within `radius`, preferring roads.
    fn nearest_yaw(&self, point: Vec2, radius: f64) -> Option<f64> {
        let near = self.near(point, radius);
        let best = near
            .iter()
            .filter(|(i, _)| self.net.strips.get(*i).is_some_and(|s| s.mode == Mode::Car))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .or_else(|| near.iter().min_by(|a, b| a.1.total_cmp(&b.1)))?;
        let s = self.net.strips.get(best.0)?;
        Some((s.b[1] - s.a[1]).atan2(s.b[0] - s.a[0]))
    }
}

/// What a furniture node becomes: kind, shape override, whether it may be moved off the
/// carriageway to its edge, whether it stands in a carriageway by design (a bollard that
/// bars cars).
fn classify(
    ctx: &Context<'_>,
    id: i64,
    tags: &super::read::Tags,
) -> Option<(FurnitureKind, Option<Shape>, bool, bool)> {
    let is = |k: &str, v: &str| tags.get(k).is_some_and(|x| x == v);
    if is("highway", "bus_stop") || is("public_transport", "platform") {
        Some((FurnitureKind::BusShelter, None, true, false))
    } else if is("highway", "traffic_signals") {
        Some((FurnitureKind::Pole, None, true, false))
    } else if is("natural", "tree") {
        Some((FurnitureKind::Tree, None, false, false))
    } else if is("highway", "street_lamp") {
        Some((FurnitureKind::Pole, None, false, false))
    } else if is("barrier", "bollard") {
        Some((FurnitureKind::Pole, None, false, ctx.car_barrier(id)))
    } else if is("amenity", "bench") {
        Some((FurnitureKind::Bin, Some(BENCH), false, false))
    } else {
        None
    }
}

fn furniture(
    ctx: &Context<'_>,
    strips: &Strips<'_>,
    walls: &Outlines,
    skips: &mut FurnitureSkips,
) -> Vec<Furniture> {
    let mut placed: Vec<Furniture> = Vec::new();
    let mut outlines = Outlines::default();
    for (&id, tags) in &ctx.data.node_tags {
        let Some((kind, shape, movable, barrier)) = classify(ctx, id, tags) else {
            continue;
        };
        if !ctx.node_in_bbox(id) {
            skips.outside += 1;
            continue;
        }
        let Some(mut position) = ctx.local(id) else {
            continue;
        };
        let outline_shape = shape.unwrap_or(kind.default_shape());
        let aligned = matches!(outline_shape, Shape::Box { .. });
        let mut yaw = if aligned {
            strips.nearest_yaw(position, 15.0).unwrap_or(0.0)
        } else {
            0.0
        };
        let (_, half_width) = half_extent(&outline_shape);
        let reach = half_extent(&outline_shape).0 + 1.0;
        let outline_at =
            |p: Vec2, yaw: f64| Outline::of_shape(&outline_shape, &Pose2::new(p[0], p[1], yaw));
        let mut outline = outline_at(position, yaw);
        if !barrier && let Some(strip) = strips.carriageway(&outline, reach) {
            let Some(s) = strips.net.strips.get(strip).filter(|_| movable) else {
                skips.on_road += 1;
                continue;
            };
            // Move it to the right edge of the carriageway (right of the way's direction).
            let length = (s.b[0] - s.a[0]).hypot(s.b[1] - s.a[1]);
            let d = [(s.b[0] - s.a[0]) / length, (s.b[1] - s.a[1]) / length];
            let t =
                ((position[0] - s.a[0]) * d[0] + (position[1] - s.a[1]) * d[1]).clamp(0.0, length);
            let foot = [s.a[0] + t * d[0], s.a[1] + t * d[1]];
            let out = s.half_width + half_width + 0.3;
            position = [foot[0] + out * d[1], foot[1] - out * d[0]];
            position = [
                (position[0] * 1000.0).round() / 1000.0,
                (position[1] * 1000.0).round() / 1000.0,
            ];
            if aligned {
                yaw = d[1].atan2(d[0]);
            }
            outline = outline_at(position, yaw);
            if strips.carriageway(&outline, reach).is_some() {
                skips.on_road += 1;
                continue;
            }
        }
        if walls.overlaps(&outline) {
            skips.in_building += 1;
            continue;
        }
        if outlines.overlaps(&outline) {
            skips.overlapping += 1;
            continue;
        }
        outlines.push(outline);
        placed.push(Furniture {
            kind,
            position,
            yaw: (yaw * 1e6).round() / 1e6,
            shape,
        });
    }
    placed
}

/// A route checked against the buildings: cut before its first segment that comes within
/// `clearance` of one (a loop so cut becomes an open route). Returns the route, whether
/// it still loops, and whether it was cut.
fn clear_route(
    route: Vec<Vec2>,
    looping: bool,
    clearance: f64,
    walls: &Outlines,
) -> (Vec<Vec2>, bool, bool) {
    let segs = segments(&route, looping);
    match segs
        .iter()
        .position(|(a, b)| walls.segment_blocked(*a, *b, clearance))
    {
        None => (route, looping, false),
        Some(bad) => {
            let mut prefix = route;
            prefix.truncate(bad + 1);
            (prefix, false, true)
        }
    }
}

/// How a class of road user is placed.
struct Class<'g> {
    class: &'static str,
    prefix: &'static str,
    graph: &'g Graph,
    behaviour: Behaviour,
    shape: Shape,
    lanes: usize,
    route_length: (f64, f64),
    min_route: f64,
    min_loop: f64,
    speed: (f64, f64),
}

/// What the agents leave for the final pass: every route with the half width of its
/// body, and every start outline.
#[derive(Default)]
struct Occupied {
    routes: Vec<(Vec<Vec2>, bool, f64)>,
    starts: Outlines,
    start_bodies: Vec<Outline>,
}

#[allow(clippy::too_many_arguments)]
fn place_class(
    ctx: &Context<'_>,
    spec: &Class<'_>,
    count: usize,
    rng: &mut ChaCha8Rng,
    walls: &Outlines,
    occupied: &mut Occupied,
    stats: &mut ImportStats,
    agents: &mut Vec<Agent>,
) -> usize {
    if count == 0 || spec.graph.edges.is_empty() {
        return 0;
    }
    let (_, half_width) = half_extent(&spec.shape);
    let clearance = half_width + 0.2;
    // Edges near the ego's drive, where road users are seen.
    let near_ego: Vec<usize> = match occupied.routes.first() {
        Some((ego, _, _)) => {
            let mut ego_points = Grid::default();
            for (i, p) in ego.iter().enumerate() {
                ego_points.insert(i, *p, *p);
            }
            spec.graph
                .edges
                .iter()
                .enumerate()
                .filter(|(_, e)| {
                    let m = [0.5 * (e.a[0] + e.b[0]), 0.5 * (e.a[1] + e.b[1])];
                    let r = NEAR_EGO;
                    ego_points
                        .query([m[0] - r, m[1] - r], [m[0] + r, m[1] + r])
                        .into_iter()
                        .filter_map(|i| ego.get(i))
                        .any(|p| (p[0] - m[0]).hypot(p[1] - m[1]) < r)
                })
                .map(|(i, _)| i)
                .collect()
        }
        None => Vec::new(),
    };
    let mut placed = 0;
    for _ in 0..count * 40 {
        if placed == count {
            break;
        }
        let by_ego = rng.random_bool(NEAR_EGO_SHARE);
        let start = match near_ego.len() {
            n if n > 0 && by_ego => near_ego[rng.random_range(0..n)],
            _ => rng.random_range(0..spec.graph.edges.len()),
        };
        let target = rng.random_range(spec.route_length.0..spec.route_length.1);
        let walk: Walk = network::walk(spec.graph, rng, start, target, Some(spec.min_loop));
        let rank = rng.random_range(0..spec.lanes.max(1));
        let offset_draw: f64 = rng.random_range(0.0..1.0);
        let speed = rng.random_range(spec.speed.0..spec.speed.1);
        if walk.length < spec.min_route {
            continue;
        }
        let route = network::lane_polyline(spec.graph, &walk, rank);
        if route.len() < 2 {
            continue;
        }
        let (route, looping, cut) = clear_route(route, walk.looping, clearance, walls);
        if cut {
            stats.routes_cut += 1;
        }
        let length = length_of(&route)
            + if looping {
                match (route.first(), route.last()) {
                    (Some(a), Some(b)) => (a[0] - b[0]).hypot(a[1] - b[1]),
                    _ => 0.0,
                }
            } else {
                0.0
            };
        if route.len() < 2 || length < spec.min_route {
            continue;
        }
        let route_offset = if looping {
            offset_draw * length
        } else {
            offset_draw * 0.5 * length
        };
        let route_offset = (route_offset * 1000.0).round() / 1000.0;
        let agent = Agent {
            name: format!("{}-{}", spec.prefix, placed + 1),
            class: spec.class.to_string(),
            shape: None,
            route,
            speed: SpeedProfile::Constant((speed * 100.0).round() / 100.0),
            stops: Vec::new(),
            start_time: 0.0,
            looping,
            reflectivity: None,
            behaviour: spec.behaviour,
            trigger: None,
            route_offset,
        };
        let pose = start_pose(&agent);
        let body = Outline::of_shape(&spec.shape, &pose);
        if walls.overlaps(&body) {
            continue;
        }
        let spaced = Outline::of_shape(&grown(&spec.shape, 0.6), &pose);
        if occupied.starts.overlaps(&spaced) {
            continue;
        }
        if spec.class == "pedestrian" {
            let crosses = walk
                .edges
                .iter()
                .filter_map(|&i| spec.graph.edges.get(i))
                .any(|e| {
                    ctx.data
                        .node_tags
                        .get(&e.to)
                        .is_some_and(|t| t.get("highway").is_some_and(|v| v == "crossing"))
                });
            if crosses {
                stats.pedestrians_crossing += 1;
            }
        }
        occupied.starts.push(spaced);
        occupied.start_bodies.push(body);
        occupied
            .routes
            .push((agent.route.clone(), agent.looping, clearance));
        agents.push(agent);
        placed += 1;
    }
    placed
}

/// The ego's drive: the longest of many random walks without revisits, cut before any
/// building; `None` when the network has no road.
fn ego_route(net: &Network, rng: &mut ChaCha8Rng, walls: &Outlines) -> Option<Vec<Vec2>> {
    let graph = &net.car;
    if graph.edges.is_empty() {
        return None;
    }
    let (_, half_width) = half_extent(&CAR_SHAPE);
    let mut best: Option<(Vec<Vec2>, f64)> = None;
    for _ in 0..300 {
        let start = rng.random_range(0..graph.edges.len());
        let walk = network::walk(graph, rng, start, EGO_MAX_ROUTE, None);
        let route = network::lane_polyline(graph, &walk, 0);
        let (route, _, _) = clear_route(route, false, half_width + 0.2, walls);
        if route.len() < 2 {
            continue;
        }
        let pose = {
            let (a, b) = (route[0], route[1]);
            Pose2::new(a[0], a[1], (b[1] - a[1]).atan2(b[0] - a[0]))
        };
        if walls.overlaps(&Outline::of_shape(&CAR_SHAPE, &pose)) {
            continue;
        }
        let length = length_of(&route);
        if best.as_ref().is_none_or(|(_, l)| length > *l) {
            best = Some((route, length));
        }
        if length >= EGO_GOOD_ROUTE {
            break;
        }
    }
    best.map(|(route, _)| route)
}

fn parked_cars(
    ctx: &Context<'_>,
    net: &Network,
    strips: &Strips<'_>,
    rng: &mut ChaCha8Rng,
    walls: &Outlines,
    furniture: &[Furniture],
) -> Vec<Parked> {
    // Points to keep clear of: junctions and crossings.
    let mut keep_clear: Vec<(Vec2, f64)> = net
        .junctions
        .iter()
        .filter_map(|&n| ctx.local(n).map(|p| (p, JUNCTION_CLEARANCE)))
        .collect();
    for (&id, tags) in &ctx.data.node_tags {
        if tags
            .get("highway")
            .is_some_and(|v| v == "crossing" || v == "bus_stop")
            && let Some(p) = ctx.local(id)
        {
            keep_clear.push((p, CROSSING_CLEARANCE));
        }
    }
    let mut clear_grid = Grid::default();
    for (i, (p, r)) in keep_clear.iter().enumerate() {
        clear_grid.insert(i, [p[0] - r, p[1] - r], [p[0] + r, p[1] + r]);
    }
    let mut obstacles = Outlines::default();
    for f in furniture {
        obstacles.push(Outline::of_shape(
            &f.outline_shape(),
            &Pose2::new(f.position[0], f.position[1], f.yaw),
        ));
    }
    let mut parked = Vec::new();
    let mut cars = Outlines::default();
    let (half_length, half_width) = half_extent(&CAR_SHAPE);
    for strip in net.strips.iter().filter(|s| s.parking) {
        let length = (strip.b[0] - strip.a[0]).hypot(strip.b[1] - strip.a[1]);
        if length < PARKING_SLOT {
            continue;
        }
        let d = [
            (strip.b[0] - strip.a[0]) / length,
            (strip.b[1] - strip.a[1]) / length,
        ];
        let right = [d[1], -d[0]];
        let yaw = d[1].atan2(d[0]);
        let offset = strip.half_width + PARKING_GAP + half_width;
        for side in [1.0, -1.0] {
            let mut s = half_length + 0.5;
            while s + half_length + 0.5 <= length {
                let keep = rng.random_bool(0.55);
                let along = s;
                s += PARKING_SLOT;
                if !keep {
                    continue;
                }
                let centre = [
                    strip.a[0] + along * d[0] + side * offset * right[0],
                    strip.a[1] + along * d[1] + side * offset * right[1],
                ];
                let centre = [
                    (centre[0] * 1000.0).round() / 1000.0,
                    (centre[1] * 1000.0).round() / 1000.0,
                ];
                let near_point = clear_grid
                    .query(centre, centre)
                    .into_iter()
                    .filter_map(|i| keep_clear.get(i))
                    .any(|(p, r)| (p[0] - centre[0]).hypot(p[1] - centre[1]) < *r);
                if near_point || !ctx_bbox_contains(ctx, centre) {
                    continue;
                }
                let yaw = (yaw * 1e6).round() / 1e6;
                let pose = Pose2::new(centre[0], centre[1], yaw);
                let body = Outline::of_shape(&CAR_SHAPE, &pose);
                let spaced = Outline::of_shape(&grown(&CAR_SHAPE, 0.3), &pose);
                if walls.overlaps(&spaced) || obstacles.overlaps(&spaced) || cars.overlaps(&body) {
                    continue;
                }
                let on_a_way = strips
                    .near(centre, half_length + 1.0)
                    .into_iter()
                    .any(|(i, _)| {
                        net.strips.get(i).is_some_and(|o| {
                            super::spatial::segment_outline_distance(o.a, o.b, &body) < o.half_width
                        })
                    });
                if on_a_way {
                    continue;
                }
                cars.push(body);
                parked.push(Parked {
                    position: centre,
                    yaw,
                    shape: None,
                    reflectivity: None,
                });
            }
        }
    }
    parked
}

/// Whether a local point maps back inside the bbox (always, without one).
fn ctx_bbox_contains(ctx: &Context<'_>, point: Vec2) -> bool {
    match ctx.bbox {
        None => true,
        Some([min_lon, min_lat, max_lon, max_lat]) => {
            let (lat, lon) = ctx.projection.to_geodetic(point[0], point[1]);
            lon >= min_lon && lon <= max_lon && lat >= min_lat && lat <= max_lat
        }
    }
}

fn building_warnings(b: &buildings::Buildings, warnings: &mut Vec<String>) {
    let mut incomplete = Vec::new();
    let mut outside = 0;
    for (label, skip) in &b.skipped {
        match skip {
            Skip::Incomplete => incomplete.push(label.as_str()),
            Skip::OutsideBbox => outside += 1,
            Skip::Other(reason) => warnings.push(format!("{label}: building skipped: {reason}")),
        }
    }
    if !incomplete.is_empty() {
        warnings.push(format!(
            "{} buildings cut by the extract's edge skipped (nodes or member ways missing from the file): {}",
            incomplete.len(),
            incomplete.join(", ")
        ));
    }
    if outside > 0 {
        warnings.push(format!(
            "{outside} buildings not wholly inside the bounding box skipped"
        ));
    }
    warnings.extend(b.repairs.iter().cloned());
}

/// Refuses a network and footprints spanning more than [`super::MAX_EXTENT`] on a side,
/// before the street furniture and parked cars are laid along them.
fn check_extent(net: &Network, buildings: &[Building], path: &Path) -> Result<(), OsmError> {
    let mut low = [f64::INFINITY; 2];
    let mut high = [f64::NEG_INFINITY; 2];
    let mut add = |p: Vec2| {
        for axis in 0..2 {
            low[axis] = low[axis].min(p[axis]);
            high[axis] = high[axis].max(p[axis]);
        }
    };
    for strip in &net.strips {
        add(strip.a);
        add(strip.b);
    }
    for building in buildings {
        match &building.footprint {
            Footprint::Polygon(vertices) => vertices.iter().copied().for_each(&mut add),
            Footprint::Rect { center, .. } => add(*center),
        }
    }
    let (width, height) = (high[0] - low[0], high[1] - low[1]);
    // NaN-safe: only finite extents within the limit pass.
    if width <= super::MAX_EXTENT && height <= super::MAX_EXTENT || low[0] > high[0] {
        Ok(())
    } else {
        Err(OsmError::TooLarge {
            path: path.to_path_buf(),
            width,
            height,
        })
    }
}

/// Builds the whole scene.
pub(crate) fn build(
    ctx: &Context<'_>,
    options: &ImportOptions,
    path: &Path,
    name: &str,
    file_name: &str,
) -> Result<Built, OsmError> {
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    let mut warnings = Vec::new();
    let mut stats = ImportStats::default();

    let b = buildings::buildings(ctx);
    stats.building_elements = b.imported + b.skipped.len();
    stats.buildings_imported = b.imported;
    stats.buildings_skipped = b.skipped.len();
    stats.buildings_repaired = b.repairs.len();
    stats.footprints = b.buildings.len();
    building_warnings(&b, &mut warnings);
    let mut walls = Outlines::default();
    for building in &b.buildings {
        walls.push(Outline::of_footprint(&building.footprint));
    }

    let net = network::network(ctx);
    stats.road_length = net.car.length();
    if net.excluded > 0 {
        warnings.push(format!(
            "{} road and path ways left out: in tunnels, covered, underground, indoor or areas",
            net.excluded
        ));
    }
    if net.clipped_segments > 0 {
        warnings.push(format!(
            "{} road and path segments skipped: a node missing from the file or outside the bounding box",
            net.clipped_segments
        ));
    }
    check_extent(&net, &b.buildings, path)?;
    let strips = Strips::new(&net);

    let mut skips = FurnitureSkips::default();
    let mut furniture = furniture(ctx, &strips, &walls, &mut skips);

    let ego_route = ego_route(&net, &mut rng, &walls).ok_or_else(|| OsmError::Empty {
        path: path.to_path_buf(),
        message:
            "no drivable road (highway=primary..residential, service, ...) to drive the ego along"
                .to_string(),
    })?;
    let ego_length = length_of(&ego_route);
    stats.ego_route_length = (ego_length * 10.0).round() / 10.0;
    if ego_length < EGO_MIN_ROUTE {
        warnings.push(format!(
            "the longest connected drive found for the ego is {ego_length:.0} m (less than {EGO_MIN_ROUTE} m)"
        ));
    }
    let mut occupied = Occupied::default();
    {
        let pose = {
            let (a, b) = (ego_route[0], ego_route[1]);
            Pose2::new(a[0], a[1], (b[1] - a[1]).atan2(b[0] - a[0]))
        };
        let spaced = Outline::of_shape(&grown(&CAR_SHAPE, 1.0), &pose);
        occupied.starts.push(spaced);
        occupied
            .start_bodies
            .push(Outline::of_shape(&CAR_SHAPE, &pose));
        occupied
            .routes
            .push((ego_route.clone(), false, half_extent(&CAR_SHAPE).1 + 0.2));
    }

    let mut parked = if options.parked_cars {
        parked_cars(ctx, &net, &strips, &mut rng, &walls, &furniture)
    } else {
        Vec::new()
    };

    let (cars, bikes, pedestrians) = options.traffic.counts();
    let mut agents = Vec::new();
    let car_class = Class {
        class: "car",
        prefix: "car",
        graph: &net.car,
        behaviour: Behaviour::Idm,
        shape: CAR_SHAPE,
        lanes: 2,
        route_length: (400.0, 1500.0),
        min_route: 60.0,
        min_loop: 150.0,
        speed: (7.0, 11.0),
    };
    stats.cars = place_class(
        ctx,
        &car_class,
        cars,
        &mut rng,
        &walls,
        &mut occupied,
        &mut stats,
        &mut agents,
    );
    let (bike_graph, bike_lanes) = if net.bike.length() >= 200.0 {
        (&net.bike, 1)
    } else {
        (&net.car, 1)
    };
    let bike_class = Class {
        class: "bike",
        prefix: "bike",
        graph: bike_graph,
        behaviour: Behaviour::Idm,
        shape: BIKE_SHAPE,
        lanes: bike_lanes,
        route_length: (200.0, 900.0),
        min_route: 40.0,
        min_loop: 80.0,
        speed: (3.5, 6.0),
    };
    stats.bikes = place_class(
        ctx,
        &bike_class,
        bikes,
        &mut rng,
        &walls,
        &mut occupied,
        &mut stats,
        &mut agents,
    );
    let walker_class = Class {
        class: "pedestrian",
        prefix: "pedestrian",
        graph: &net.foot,
        behaviour: Behaviour::Social,
        shape: PEDESTRIAN_SHAPE,
        lanes: 1,
        route_length: (150.0, 600.0),
        min_route: 30.0,
        min_loop: 60.0,
        speed: (1.0, 1.6),
    };
    stats.pedestrians = place_class(
        ctx,
        &walker_class,
        pedestrians,
        &mut rng,
        &walls,
        &mut occupied,
        &mut stats,
        &mut agents,
    );
    for (what, asked, got) in [
        ("cars", cars, stats.cars),
        ("bikes", bikes, stats.bikes),
        ("pedestrians", pedestrians, stats.pedestrians),
    ] {
        if got < asked {
            warnings.push(format!(
                "placed {got} of the {asked} {what} asked for: no more room found on the network"
            ));
        }
    }
    if stats.routes_cut > 0 {
        warnings.push(format!(
            "{} candidate routes were cut short (or dropped) where they came within a body's half width of a building",
            stats.routes_cut
        ));
    }

    // Nothing static in anybody's way.
    let mut furniture_outlines = Outlines::default();
    for f in &furniture {
        furniture_outlines.push(Outline::of_shape(
            &f.outline_shape(),
            &Pose2::new(f.position[0], f.position[1], f.yaw),
        ));
    }
    let mut parked_outlines = Outlines::default();
    for p in &parked {
        parked_outlines.push(Outline::of_shape(
            &p.outline_shape(),
            &Pose2::new(p.position[0], p.position[1], p.yaw),
        ));
    }
    let mut drop_furniture: BTreeMap<usize, ()> = BTreeMap::new();
    let mut drop_parked: BTreeMap<usize, ()> = BTreeMap::new();
    for (route, looping, clearance) in &occupied.routes {
        for (a, b) in segments(route, *looping) {
            for i in furniture_outlines.near_segment(a, b, clearance + 0.1) {
                drop_furniture.insert(i, ());
            }
            for i in parked_outlines.near_segment(a, b, clearance + 0.1) {
                drop_parked.insert(i, ());
            }
        }
    }
    for body in &occupied.start_bodies {
        for i in furniture_outlines.overlapping(body) {
            drop_furniture.insert(i, ());
        }
        for i in parked_outlines.overlapping(body) {
            drop_parked.insert(i, ());
        }
    }
    skips.in_the_way = drop_furniture.len();
    furniture = furniture
        .into_iter()
        .enumerate()
        .filter(|(i, _)| !drop_furniture.contains_key(i))
        .map(|(_, f)| f)
        .collect();
    parked = parked
        .into_iter()
        .enumerate()
        .filter(|(i, _)| !drop_parked.contains_key(i))
        .map(|(_, p)| p)
        .collect();
    let furniture_skipped =
        skips.outside + skips.in_building + skips.on_road + skips.overlapping + skips.in_the_way;
    if furniture_skipped > 0 {
        warnings.push(format!(
            "{furniture_skipped} furniture nodes skipped: {} outside the bounding box, {} inside a building, \
             {} on a carriageway, {} overlapping other furniture, {} in an agent's or the ego's way",
            skips.outside, skips.in_building, skips.on_road, skips.overlapping, skips.in_the_way
        ));
    }
    if !drop_parked.is_empty() {
        warnings.push(format!(
            "{} parked cars removed: in an agent's or the ego's way",
            drop_parked.len()
        ));
    }
    stats.furniture = furniture.len();
    stats.furniture_skipped = furniture_skipped;
    stats.parked = parked.len();

    let duration = (ego_length / EGO_SPEED).min(MAX_DURATION);
    let duration = (duration * 10.0).round().max(1.0) / 10.0;
    let (lat, lon) = ctx.projection.origin();
    let description = format!(
        "Imported from the OpenStreetMap extract {file_name} (map data {}): {} buildings, {} pieces of \
         furniture, {} parked cars, {} cars, {} bikes and {} pedestrians (traffic {}, seed {}); the ego \
         drives {:.0} m at 30 km/h. Local frame x east, y north in metres: {}, origin lat {lat:.9}, \
         lon {lon:.9}.",
        super::ATTRIBUTION,
        stats.footprints,
        stats.furniture,
        stats.parked,
        stats.cars,
        stats.bikes,
        stats.pedestrians,
        options.traffic,
        options.seed,
        ego_length,
        super::Projection::METHOD,
    );
    let scenario = Scenario {
        name: name.to_string(),
        description,
        duration,
        seed: options.seed,
        sensor: Default::default(),
        ego: Ego {
            route: ego_route,
            speed: SpeedProfile::Constant(EGO_SPEED),
            stops: Vec::new(),
            start_time: 0.0,
            looping: false,
            shape: None,
            mount: Pose2::new(1.5, 0.0, 0.0),
        },
        world: World {
            buildings: b.buildings,
            furniture,
            parked,
            traffic_lights: Vec::new(),
        },
        agents,
        truth: Default::default(),
        physics: Default::default(),
        behaviours: Default::default(),
        params: Default::default(),
        expect: Vec::new(),
    };
    Ok(Built {
        scenario,
        warnings,
        stats,
    })
}
