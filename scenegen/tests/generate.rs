//! The procedural city generator (`scenegen::generate`): validity over many seeds, routes that
//! stay out of buildings (checked here with our own geometry), determinism, the RON round
//! trip, traffic scaling, traffic-light phases, and the reference city it shares code with.

use std::collections::BTreeMap;

use scenegen::generate::{self, CityOptions, GenerateError};
use scenegen::reference::reference_city;
use scenegen::{Traffic, to_ron};
use sim::agents::Trajectory;
use sim::geometry::{Pose2, Vec2};
use sim::polygon::Outline;
use sim::scenario::{
    self, Agent, Behaviour, Footprint, LightPhase, Scenario, Shape, SpeedProfile, TrafficLight,
    Trigger,
};

const PITCH: f64 = 90.0;

fn city(seed: u64, blocks: (usize, usize), traffic: Traffic) -> Scenario {
    match generate::generate(&CityOptions {
        seed,
        blocks,
        traffic,
    }) {
        Ok(s) => s,
        Err(e) => panic!("seed {seed}: {e}"),
    }
}

/// The cities most tests look at: 100 seeds, small grids, busy traffic.
fn hundred_cities() -> impl Iterator<Item = Scenario> {
    (0..100_u64).map(|seed| {
        let blocks = if seed % 2 == 0 { (2, 2) } else { (3, 2) };
        let traffic = if seed % 3 == 0 {
            Traffic::Heavy
        } else {
            Traffic::Medium
        };
        city(seed, blocks, traffic)
    })
}

// ---------------------------------------------------------------- our own geometry

fn sub(a: Vec2, b: Vec2) -> Vec2 {
    [a[0] - b[0], a[1] - b[1]]
}

fn cross(a: Vec2, b: Vec2) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

fn dot(a: Vec2, b: Vec2) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

fn norm(a: Vec2) -> f64 {
    a[0].hypot(a[1])
}

/// Distance from `p` to the segment `a b`.
fn point_segment(p: Vec2, a: Vec2, b: Vec2) -> f64 {
    let ab = sub(b, a);
    let l2 = dot(ab, ab);
    let s = if l2 > 0.0 {
        (dot(sub(p, a), ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    norm(sub(p, [a[0] + s * ab[0], a[1] + s * ab[1]]))
}

/// Whether the segments `a b` and `c d` cross or touch.
fn crossing(a: Vec2, b: Vec2, c: Vec2, d: Vec2) -> bool {
    let o1 = cross(sub(b, a), sub(c, a));
    let o2 = cross(sub(b, a), sub(d, a));
    let o3 = cross(sub(d, c), sub(a, c));
    let o4 = cross(sub(d, c), sub(b, c));
    if o1 * o2 < 0.0 && o3 * o4 < 0.0 {
        return true;
    }
    // Touching or collinear: some end lies on the other segment.
    point_segment(c, a, b) == 0.0
        || point_segment(d, a, b) == 0.0
        || point_segment(a, c, d) == 0.0
        || point_segment(b, c, d) == 0.0
}

/// Distance between the segments `a b` and `c d` (0 when they cross).
fn segment_segment(a: Vec2, b: Vec2, c: Vec2, d: Vec2) -> f64 {
    if crossing(a, b, c, d) {
        return 0.0;
    }
    point_segment(a, c, d)
        .min(point_segment(b, c, d))
        .min(point_segment(c, a, b))
        .min(point_segment(d, a, b))
}

/// Even-odd rule.
fn inside(p: Vec2, polygon: &[Vec2]) -> bool {
    let mut inside = false;
    let n = polygon.len();
    for i in 0..n {
        let (a, b) = (polygon[i], polygon[(i + 1) % n]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if p[0] < x {
                inside = !inside;
            }
        }
    }
    inside
}

/// A footprint's corners, computed here.
fn corners(footprint: &Footprint) -> Vec<Vec2> {
    match footprint {
        Footprint::Rect { center, size, yaw } => {
            let (c, s) = (yaw.cos(), yaw.sin());
            [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]]
                .iter()
                .map(|k| {
                    let (x, y) = (0.5 * k[0] * size[0], 0.5 * k[1] * size[1]);
                    [center[0] + c * x - s * y, center[1] + s * x + c * y]
                })
                .collect()
        }
        Footprint::Polygon(vertices) => vertices.clone(),
    }
}

/// Whether the band of half width `half_width` around the segment `a b` meets the
/// polygon.
fn band_meets_polygon(a: Vec2, b: Vec2, half_width: f64, polygon: &[Vec2]) -> bool {
    if inside(a, polygon) || inside(b, polygon) {
        return true;
    }
    let n = polygon.len();
    (0..n).any(|i| segment_segment(a, b, polygon[i], polygon[(i + 1) % n]) < half_width)
}

fn half_width(shape: Shape) -> f64 {
    match shape {
        Shape::Box { width, .. } => 0.5 * width,
        Shape::Circle { radius } => radius,
    }
}

/// Every segment of a route, the closing one of a looping route included.
fn segments(route: &[Vec2], looping: bool) -> Vec<(Vec2, Vec2)> {
    let mut points = route.to_vec();
    if looping && route.first() != route.last() {
        points.push(route[0]);
    }
    points.windows(2).map(|w| (w[0], w[1])).collect()
}

fn length(route: &[Vec2], looping: bool) -> f64 {
    segments(route, looping)
        .iter()
        .map(|&(a, b)| norm(sub(b, a)))
        .sum()
}

/// The pose `offset` metres along a route, computed here.
fn pose_along(route: &[Vec2], looping: bool, offset: f64) -> Pose2 {
    let total = length(route, looping);
    let mut rest = if looping {
        offset.rem_euclid(total)
    } else {
        offset
    };
    for (a, b) in segments(route, looping) {
        let l = norm(sub(b, a));
        if l == 0.0 {
            continue;
        }
        let yaw = (b[1] - a[1]).atan2(b[0] - a[0]);
        if rest <= l {
            let f = rest / l;
            return Pose2::new(a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), yaw);
        }
        rest -= l;
    }
    panic!("offset {offset} beyond the route's {total} m");
}

/// The light's intersection: the grid node nearest its stop line.
fn node_of(light: &TrafficLight) -> (i64, i64) {
    (
        (light.position[0] / PITCH).round() as i64,
        (light.position[1] / PITCH).round() as i64,
    )
}

/// Whether the light's stop line is on an east–west street (it controls east–west
/// traffic).
fn controls_east_west(light: &TrafficLight) -> bool {
    let (_, j) = node_of(light);
    (light.position[1] - j as f64 * PITCH).abs() < 5.0
}

/// The way the light's traffic drives: along its street, towards its intersection.
fn light_heading(light: &TrafficLight) -> Vec2 {
    let (i, j) = node_of(light);
    let d = sub([i as f64 * PITCH, j as f64 * PITCH], light.position);
    if controls_east_west(light) {
        [d[0].signum(), 0.0]
    } else {
        [0.0, d[1].signum()]
    }
}

// ---------------------------------------------------------------- tests

#[test]
fn hundred_seeds_are_valid_and_no_route_passes_through_a_building() {
    for s in hundred_cities() {
        if let Err(e) = scenario::validate(&s, &s.name) {
            panic!("{e}");
        }
        let buildings: Vec<(String, Vec<Vec2>, Vec2, Vec2)> = s
            .world
            .buildings
            .iter()
            .map(|b| {
                let polygon = corners(&b.footprint);
                let min = polygon
                    .iter()
                    .fold([f64::INFINITY; 2], |m, v| [m[0].min(v[0]), m[1].min(v[1])]);
                let max = polygon.iter().fold([f64::NEG_INFINITY; 2], |m, v| {
                    [m[0].max(v[0]), m[1].max(v[1])]
                });
                (b.name.clone(), polygon, min, max)
            })
            .collect();
        let mut bodies: Vec<(String, f64, Vec<Vec2>, bool)> = s
            .agents
            .iter()
            .map(|a| {
                (
                    a.name.clone(),
                    half_width(a.outline_shape().unwrap()),
                    a.route.clone(),
                    a.looping,
                )
            })
            .collect();
        bodies.push((
            "ego".to_string(),
            half_width(s.ego.outline_shape()),
            s.ego.route.clone(),
            s.ego.looping,
        ));
        for (name, hw, route, looping) in &bodies {
            for (a, b) in segments(route, *looping) {
                for (building, polygon, min, max) in &buildings {
                    let clear_of_box = a[0].max(b[0]) + hw < min[0]
                        || a[0].min(b[0]) - hw > max[0]
                        || a[1].max(b[1]) + hw < min[1]
                        || a[1].min(b[1]) - hw > max[1];
                    assert!(
                        clear_of_box || !band_meets_polygon(a, b, *hw, polygon),
                        "{}: {name}'s segment {a:?} -> {b:?} passes through {building}",
                        s.name
                    );
                }
            }
        }
    }
}

#[test]
fn the_building_check_catches_a_route_through_a_building() {
    // The check above must be able to fail: an L-shaped building and routes near it.
    let l_shape = [
        [0.0, 0.0],
        [20.0, 0.0],
        [20.0, 10.0],
        [10.0, 10.0],
        [10.0, 20.0],
        [0.0, 20.0],
    ];
    // Straight through.
    assert!(band_meets_polygon([-5.0, 5.0], [25.0, 5.0], 0.25, &l_shape));
    // Through the cut-away corner only: clear, unless the body is wide.
    assert!(!band_meets_polygon(
        [15.0, 25.0],
        [25.0, 15.0],
        0.9,
        &l_shape
    ));
    assert!(!band_meets_polygon(
        [12.0, 30.0],
        [12.0, 12.0],
        0.9,
        &l_shape
    ));
    assert!(band_meets_polygon(
        [12.0, 30.0],
        [12.0, 12.0],
        2.5,
        &l_shape
    ));
    // Wholly inside.
    assert!(band_meets_polygon([2.0, 2.0], [4.0, 4.0], 0.25, &l_shape));
    // Alongside, closer than the half width.
    assert!(band_meets_polygon(
        [-0.5, -5.0],
        [-0.5, 25.0],
        0.9,
        &l_shape
    ));
    assert!(!band_meets_polygon(
        [-1.0, -5.0],
        [-1.0, 25.0],
        0.9,
        &l_shape
    ));
}

#[test]
fn agents_have_sensible_behaviours_speeds_and_triggers() {
    for s in hundred_cities() {
        for a in &s.agents {
            let SpeedProfile::Constant(speed) = a.speed else {
                panic!("{}: {} has a per-segment speed", s.name, a.name);
            };
            let offset = a.route_offset;
            assert!(offset.is_finite() && offset >= 0.0, "{}", a.name);
            match (a.class.as_str(), a.behaviour) {
                ("car", Behaviour::Idm) => assert!((8.0..=14.0).contains(&speed)),
                ("bike", Behaviour::Idm) => assert!((4.0..=7.0).contains(&speed)),
                ("pedestrian", Behaviour::Social) => {
                    assert!((1.0..=1.6).contains(&speed))
                }
                ("pedestrian", Behaviour::Scripted) => {
                    assert!((1.0..=1.6).contains(&speed));
                    assert_eq!(offset, 0.0, "{}", a.name);
                    assert!(!a.looping);
                    match a.trigger {
                        Some(Trigger::EgoWithin(d)) => assert!((15.0..40.0).contains(&d)),
                        other => panic!("{}: crosser trigger {other:?}", a.name),
                    }
                }
                (class, behaviour) => panic!("{}: a {class} with {behaviour:?}", a.name),
            }
            if a.behaviour != Behaviour::Scripted {
                assert!(a.looping && a.trigger.is_none(), "{}", a.name);
                assert!(offset < length(&a.route, true), "{}", a.name);
            }
        }
        let ego_speed = match s.ego.speed {
            SpeedProfile::Constant(v) => v,
            SpeedProfile::PerSegment(_) => panic!("ego speed"),
        };
        assert!((ego_speed - 30.0 / 3.6).abs() < 1e-9);
        // The scenario lasts as long as the drive (capped at 600 s).
        let drive: f64 = length(&s.ego.route, s.ego.looping) / ego_speed
            + s.ego.stops.iter().map(|stop| stop.duration).sum::<f64>();
        assert!(!s.ego.looping);
        assert!((s.duration - drive.min(600.0)).abs() < 1e-6, "{}", s.name);
    }
}

/// The start pose of an agent: at its route offset.
fn start_of(a: &Agent) -> Pose2 {
    pose_along(&a.route, a.looping, a.route_offset)
}

#[test]
fn shared_routes_spread_their_agents_and_no_start_overlaps_anything() {
    let mut shared = 0;
    for s in hundred_cities() {
        // Agents on one route, by the route's text (exact coordinates).
        let mut by_route: BTreeMap<String, Vec<&Agent>> = BTreeMap::new();
        for a in s
            .agents
            .iter()
            .filter(|a| a.behaviour != Behaviour::Scripted)
        {
            by_route
                .entry(format!("{:?}", a.route))
                .or_default()
                .push(a);
        }
        for group in by_route.values().filter(|g| g.len() > 1) {
            shared += 1;
            let total = length(&group[0].route, true);
            for (i, a) in group.iter().enumerate() {
                for b in &group[i + 1..] {
                    let gap = (a.route_offset - b.route_offset).rem_euclid(total);
                    let gap = gap.min(total - gap);
                    assert!(
                        gap >= 10.0,
                        "{}: {} and {} start {gap} m apart on one route",
                        s.name,
                        a.name,
                        b.name
                    );
                }
            }
        }

        let mut statics: Vec<(String, Outline)> = s
            .world
            .buildings
            .iter()
            .map(|b| (b.name.clone(), Outline::Polygon(corners(&b.footprint))))
            .collect();
        for (i, f) in s.world.furniture.iter().enumerate() {
            let pose = Pose2::new(f.position[0], f.position[1], f.yaw);
            statics.push((
                format!("furniture {i}"),
                Outline::of_shape(&f.outline_shape(), &pose),
            ));
        }
        for (i, p) in s.world.parked.iter().enumerate() {
            let pose = Pose2::new(p.position[0], p.position[1], p.yaw);
            statics.push((
                format!("parked {i}"),
                Outline::of_shape(&p.outline_shape(), &pose),
            ));
        }
        let ego_start = pose_along(&s.ego.route, false, 0.0);
        let mut starts: Vec<(String, Outline)> = vec![(
            "ego".to_string(),
            Outline::of_shape(&s.ego.outline_shape(), &ego_start),
        )];
        starts.extend(s.agents.iter().map(|a| {
            (
                a.name.clone(),
                Outline::of_shape(&a.outline_shape().unwrap(), &start_of(a)),
            )
        }));
        for (i, (name, body)) in starts.iter().enumerate() {
            for (other, outline) in statics.iter().chain(&starts[i + 1..]) {
                assert!(
                    !body.overlaps(outline),
                    "{}: {name} starts overlapping {other}",
                    s.name
                );
            }
        }
    }
    assert!(shared > 100, "only {shared} shared routes");
}

#[test]
fn same_seed_same_text_other_seed_other_text() {
    for (blocks, traffic) in [((2, 2), Traffic::Medium), ((5, 3), Traffic::Heavy)] {
        let a = to_ron(&city(42, blocks, traffic));
        let b = to_ron(&city(42, blocks, traffic));
        assert!(a == b, "seed 42 {blocks:?} gave two texts");
        let c = to_ron(&city(43, blocks, traffic));
        assert_ne!(a, c);
    }
    // The seed changes the city, not just the name.
    let mut other = city(43, (2, 2), Traffic::Medium);
    other.name = city(42, (2, 2), Traffic::Medium).name;
    assert_ne!(other.world, city(42, (2, 2), Traffic::Medium).world);
}

#[test]
fn ron_text_parses_back_to_the_same_scenario() {
    for (seed, blocks, traffic) in [
        (1, (2, 2), Traffic::Medium),
        (2, (3, 2), Traffic::Heavy),
        (3, (1, 1), Traffic::None),
        (4, (4, 3), Traffic::Light),
    ] {
        let s = city(seed, blocks, traffic);
        let text = to_ron(&s);
        let back = match scenario::parse_and_validate(&text, &s.name) {
            Ok(back) => back,
            Err(e) => panic!("{e}"),
        };
        assert!(back == s, "{} changed on the round trip", s.name);
        assert_eq!(to_ron(&back), text);
    }
}

#[test]
fn name_and_description() {
    let s = city(7, (3, 2), Traffic::Heavy);
    assert_eq!(s.name, "city-7-3x2-heavy");
    assert_eq!(s.seed, 7);
    for word in [
        "3 x 2 blocks",
        "buildings",
        "parked cars",
        "traffic lights",
        "cars",
        "bikes",
        "pedestrians",
        "mid-block crosser",
        "serpentine",
    ] {
        assert!(s.description.contains(word), "{word}: {}", s.description);
    }
}

fn count(s: &Scenario, class: &str) -> usize {
    s.agents.iter().filter(|a| a.class == class).count()
}

#[test]
fn counts_scale_with_traffic_and_blocks() {
    let blocks = 9.0;
    for seed in 0..5 {
        let cities: Vec<Scenario> = Traffic::ALL
            .iter()
            .map(|&t| city(seed, (3, 3), t))
            .collect();
        assert!(cities[0].agents.is_empty(), "traffic none has agents");
        for pair in cities.windows(2) {
            for class in ["car", "pedestrian"] {
                assert!(
                    count(&pair[0], class) < count(&pair[1], class),
                    "{class}s do not grow from {} to {}",
                    pair[0].name,
                    pair[1].name
                );
            }
            assert!(count(&pair[0], "bike") <= count(&pair[1], "bike"));
        }
        for (s, traffic) in cities.iter().zip(Traffic::ALL) {
            for (class, rate) in [
                ("car", traffic.cars_per_block()),
                ("bike", traffic.bikes_per_block()),
                ("pedestrian", traffic.pedestrians_per_block()),
            ] {
                let wanted = (rate * blocks).round();
                let got = count(s, class) as f64;
                assert!(
                    got <= wanted && got >= (0.8 * wanted).floor(),
                    "{}: {got} {class}s for {wanted} wanted",
                    s.name
                );
            }
            // Fewer bikes than cars.
            assert!(count(s, "bike") <= count(s, "car"));
        }
        // More blocks, more of everything.
        let small = city(seed, (2, 2), Traffic::Medium);
        let large = city(seed, (5, 4), Traffic::Medium);
        for class in ["car", "bike", "pedestrian"] {
            assert!(count(&small, class) < count(&large, class), "{class}");
        }
        assert!(small.world.buildings.len() < large.world.buildings.len());
        assert!(small.world.parked.len() < large.world.parked.len());
    }
}

#[test]
fn the_city_is_varied() {
    let s = city(3, (6, 6), Traffic::Heavy);
    let polygons: Vec<usize> = s
        .world
        .buildings
        .iter()
        .filter_map(|b| match &b.footprint {
            Footprint::Polygon(v) => Some(v.len()),
            Footprint::Rect { .. } => None,
        })
        .collect();
    let rectangles = s.world.buildings.len() - polygons.len();
    let ls = polygons.iter().filter(|&&n| n == 6).count();
    let eights = polygons.iter().filter(|&&n| n == 8).count();
    assert!(
        rectangles >= 20 && ls >= 10 && eights >= 20,
        "{rectangles} rectangles, {ls} L, {eights} U or T"
    );
    for kind in [
        scenario::FurnitureKind::Pole,
        scenario::FurnitureKind::Tree,
        scenario::FurnitureKind::Bin,
        scenario::FurnitureKind::BusShelter,
    ] {
        assert!(s.world.furniture.iter().any(|f| f.kind == kind), "{kind:?}");
    }
    assert!(!s.world.traffic_lights.is_empty());
    // Cars go both ways round.
    let clockwise = s
        .agents
        .iter()
        .filter(|a| a.class == "car")
        .map(|a| {
            let route = &a.route;
            let n = route.len();
            (0..n)
                .map(|i| cross(route[i], route[(i + 1) % n]))
                .sum::<f64>()
                < 0.0
        })
        .collect::<Vec<bool>>();
    assert!(clockwise.contains(&true) && clockwise.contains(&false));
}

#[test]
fn crossing_directions_are_never_green_together() {
    let mut checked = 0;
    for s in hundred_cities() {
        let mut by_node: BTreeMap<(i64, i64), Vec<&TrafficLight>> = BTreeMap::new();
        for light in &s.world.traffic_lights {
            by_node.entry(node_of(light)).or_default().push(light);
        }
        for (node, lights) in by_node {
            checked += 1;
            let cycle = lights[0].cycle();
            assert!(lights.iter().all(|l| (l.cycle() - cycle).abs() < 1e-9));
            for light in &lights {
                assert!((1.0..=1.5).contains(&light.reach), "{}", light.name);
                assert!(light.green > 0.0 && light.red > 0.0 && light.amber >= 0.0);
            }
            let (east_west, north_south): (Vec<&TrafficLight>, Vec<&TrafficLight>) =
                lights.into_iter().partition(|l| controls_east_west(l));
            assert!(!east_west.is_empty() && !north_south.is_empty(), "{node:?}");
            let (mut ew_green, mut ns_green) = (false, false);
            let steps = (2.0 * cycle / 0.05) as usize;
            for k in 0..=steps {
                let t = k as f64 * 0.05;
                let green = |l: &&TrafficLight| l.phase_at(t) == LightPhase::Green;
                let ew = east_west.iter().any(green);
                let ns = north_south.iter().any(green);
                assert!(!(ew && ns), "{}: {node:?} green both ways at {t} s", s.name);
                ew_green |= ew;
                ns_green |= ns;
            }
            assert!(ew_green && ns_green, "{}: {node:?} never green", s.name);
        }
    }
    assert!(checked >= 50, "only {checked} intersections with lights");
}

#[test]
fn each_light_governs_its_own_lane_and_every_vehicle_through_a_lit_intersection() {
    for s in hundred_cities() {
        let lights = &s.world.traffic_lights;
        let lit: BTreeMap<(i64, i64), ()> = lights.iter().map(|l| (node_of(l), ())).collect();
        for a in s.agents.iter().filter(|a| a.behaviour == Behaviour::Idm) {
            let segs = segments(&a.route, a.looping);
            let mut governed_at: BTreeMap<(i64, i64), ()> = BTreeMap::new();
            for light in lights {
                for &(p, q) in &segs {
                    if point_segment(light.position, p, q) > light.reach {
                        continue;
                    }
                    let d = sub(q, p);
                    let heading = [d[0] / norm(d), d[1] / norm(d)];
                    assert!(
                        dot(heading, light_heading(light)) > 0.99,
                        "{}: {} passes {} driving {heading:?}",
                        s.name,
                        a.name,
                        light.name
                    );
                    governed_at.insert(node_of(light), ());
                }
            }
            for (&(i, j), ()) in &lit {
                let centre = [i as f64 * PITCH, j as f64 * PITCH];
                let through = segs.iter().any(|&(p, q)| point_segment(centre, p, q) < 5.0);
                assert!(
                    !through || governed_at.contains_key(&(i, j)),
                    "{}: {} drives through the lights at {:?} ungoverned",
                    s.name,
                    a.name,
                    (i, j)
                );
            }
        }
    }
}

#[test]
fn the_ego_passes_stop_lines_on_green() {
    let mut passes = 0;
    let mut stops = 0;
    for s in hundred_cities() {
        let trajectory = Trajectory::new(&s.ego.motion());
        stops += s.ego.stops.len();
        let step = 0.05;
        let samples = (s.duration / step) as usize;
        let poses: Vec<Pose2> = (0..=samples)
            .map(|k| trajectory.state_at(k as f64 * step).pose)
            .collect();
        for light in &s.world.traffic_lights {
            let heading = light_heading(light);
            for k in 1..poses.len() {
                let (before, after) = (poses[k - 1].translation(), poses[k].translation());
                // Crossing the stop line: from behind it to past it, near it.
                let behind = dot(sub(before, light.position), heading) < 0.0;
                let past = dot(sub(after, light.position), heading) >= 0.0;
                if behind && past && point_segment(light.position, before, after) < 1.0 {
                    passes += 1;
                    let t = k as f64 * step;
                    assert_eq!(
                        light.phase_at(t),
                        LightPhase::Green,
                        "{}: the ego passes {} at {t} s",
                        s.name,
                        light.name
                    );
                }
            }
        }
    }
    assert!(passes > 50 && stops > 10, "{passes} passes, {stops} stops");
}

#[test]
fn crossers_start_when_the_ego_comes_near_and_never_meet_it() {
    let mut crossers = 0;
    for s in hundred_cities() {
        let ego = Trajectory::new(&s.ego.motion());
        let step = 0.05;
        let samples = (s.duration / step) as usize;
        let poses: Vec<Pose2> = (0..=samples)
            .map(|k| ego.state_at(k as f64 * step).pose)
            .collect();
        for a in s.agents.iter().filter(|a| a.trigger.is_some()) {
            crossers += 1;
            let Some(Trigger::EgoWithin(d)) = a.trigger else {
                unreachable!()
            };
            let start = a.route[0];
            let triggered = poses
                .iter()
                .position(|p| norm(sub(p.translation(), start)) < d)
                .unwrap_or_else(|| panic!("{}: the ego never comes near {}", s.name, a.name));
            let mut motion = a.motion();
            motion.start_time = triggered as f64 * step;
            let walk = Trajectory::new(&motion);
            for (k, pose) in poses.iter().enumerate().skip(triggered) {
                let t = k as f64 * step;
                let body = Outline::of_shape(&s.ego.outline_shape(), pose);
                let person = Outline::of_shape(&a.outline_shape().unwrap(), &walk.state_at(t).pose);
                assert!(
                    !body.overlaps(&person),
                    "{}: the ego runs into {} at {t} s",
                    s.name,
                    a.name
                );
            }
        }
    }
    assert!(crossers >= 100, "{crossers} crossers");
}

#[test]
fn bad_options_are_refused_with_a_clear_message() {
    let options = CityOptions {
        blocks: (0, 4),
        ..CityOptions::default()
    };
    let error = generate::generate(&options).unwrap_err();
    assert_eq!(
        error,
        GenerateError::Blocks {
            width: 0,
            height: 4
        }
    );
    assert_eq!(
        error.to_string(),
        "blocks must be 1 to 30 along each axis, got 0x4"
    );
    assert!(
        generate::generate(&CityOptions {
            blocks: (30, 31),
            ..CityOptions::default()
        })
        .is_err()
    );
    let error = "rush-hour".parse::<Traffic>().unwrap_err();
    assert!(error.to_string().contains("\"rush-hour\""));
    assert!(error.to_string().contains("none, light, medium, heavy"));
}

/// FNV-1a, 64 bits.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |hash, &byte| {
        (hash ^ u64::from(byte)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The benchmark city shares its layout code with the generator; sharing must not move a
/// single draw. The fingerprint is of the RON text, taken before the code was shared:
/// it changes with the city, and also with the scenario format (a new field) or
/// `to_ron`'s layout — then, and only then, check the change and update it.
#[test]
fn the_reference_city_is_unchanged() {
    let text = to_ron(&reference_city(1));
    assert_eq!(
        (text.len(), fnv1a(text.as_bytes())),
        (880_254, 0x2026_4b0d_8171_5130),
        "reference_city(1) changed"
    );
}
