//! The street network: drivable roads, cycleways and footways as directed graphs of OSM
//! nodes, with the lane geometry agents drive along and random walks through them.
//!
//! Right-hand traffic. On a two-way road each direction's lanes lie right of the centre
//! line, [`LANE_WIDTH`] wide: the rightmost lane centre of a direction with `n` lanes is
//! `3.5 n − 1.75` m right of the centre line (1.75 m for one lane each way). A one-way
//! road's lanes are centred on the centre line (a one-lane one-way road is driven on it).
//! Two-way cycleways are ridden [`BIKE_OFFSET`] right of their centre line, one-way
//! cycleways and footways on it.

use std::collections::{BTreeMap, BTreeSet};

use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use super::Context;
use super::read::Tags;
use sim::geometry::Vec2;

/// Width of one traffic lane, metres.
pub const LANE_WIDTH: f64 = 3.5;
/// Offset of a bicycle's line right of a two-way cycleway's centre line, metres.
pub const BIKE_OFFSET: f64 = 0.6;

/// `highway=*` values driven by cars.
pub const DRIVABLE: [&str; 17] = [
    "motorway",
    "trunk",
    "primary",
    "secondary",
    "tertiary",
    "motorway_link",
    "trunk_link",
    "primary_link",
    "secondary_link",
    "tertiary_link",
    "unclassified",
    "residential",
    "living_street",
    "service",
    "road",
    "busway",
    "bus_guideway",
];
/// `highway=*` values walked by pedestrians.
pub const WALKABLE: [&str; 6] = [
    "footway",
    "pedestrian",
    "path",
    "steps",
    "sidewalk",
    "crossing",
];
/// `highway=*` values ridden by bicycles.
pub const CYCLABLE: [&str; 1] = ["cycleway"];
/// `barrier=*` values that no car passes (the road is cut there for cars).
const CAR_BARRIERS: [&str; 5] = ["bollard", "block", "jersey_barrier", "planter", "bus_trap"];

/// Who uses a graph.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Mode {
    Car,
    Bike,
    Foot,
}

/// One directed piece of a way between two consecutive nodes.
#[derive(Clone, Debug)]
pub(crate) struct Edge {
    /// The OSM way.
    pub way: i64,
    /// Node ids at its ends.
    pub from: i64,
    pub to: i64,
    /// Centre-line end points, metres.
    pub a: Vec2,
    pub b: Vec2,
    /// Lateral offsets right of the centre line of the lanes in this direction, rightmost
    /// first (at least one).
    pub lanes: Vec<f64>,
    /// Length, metres.
    pub length: f64,
}

/// A directed graph of edges between OSM nodes.
#[derive(Clone, Debug, Default)]
pub(crate) struct Graph {
    pub edges: Vec<Edge>,
    /// Outgoing edges of each node, in the order they were added.
    pub out: BTreeMap<i64, Vec<usize>>,
}

impl Graph {
    fn add(&mut self, edge: Edge) {
        let index = self.edges.len();
        self.out.entry(edge.from).or_default().push(index);
        self.edges.push(edge);
    }

    /// Total length of the edges, metres.
    pub fn length(&self) -> f64 {
        self.edges.iter().map(|e| e.length).sum()
    }
}

/// One centre-line segment of a way, with the half width of what it carries.
#[derive(Clone, Debug)]
pub(crate) struct Strip {
    pub mode: Mode,
    pub a: Vec2,
    pub b: Vec2,
    /// Half the width of the carriageway or path, metres.
    pub half_width: f64,
    /// Whether cars may park along it (`highway=residential` or `living_street`).
    pub parking: bool,
}

/// The whole network.
#[derive(Clone, Debug, Default)]
pub(crate) struct Network {
    pub car: Graph,
    pub bike: Graph,
    pub foot: Graph,
    /// Every centre-line segment of every imported way.
    pub strips: Vec<Strip>,
    /// Road nodes shared by two or more drivable ways, or where a way ends.
    pub junctions: BTreeSet<i64>,
    /// Ways (road, path) left out: tunnels, covered, underground, areas, indoor.
    pub excluded: usize,
    /// Segments left out because a node is missing or outside the bounding box.
    pub clipped_segments: usize,
}

fn tag<'a>(tags: &'a Tags, key: &str) -> Option<&'a str> {
    tags.get(key).map(String::as_str)
}

/// Which way a road may be driven: (forward, backward) along its node order.
pub(crate) fn car_directions(tags: &Tags) -> (bool, bool) {
    match tag(tags, "oneway") {
        Some("yes" | "true" | "1") => (true, false),
        Some("-1" | "reverse") => (false, true),
        Some("no" | "false" | "0") => (true, true),
        _ => {
            let roundabout = matches!(tag(tags, "junction"), Some("roundabout" | "circular"));
            let motorway = matches!(tag(tags, "highway"), Some("motorway"));
            if roundabout || motorway {
                (true, false)
            } else {
                (true, true)
            }
        }
    }
}

fn count(tags: &Tags, key: &str) -> Option<usize> {
    tag(tags, key)
        .and_then(|v| v.split(';').next())
        .and_then(|v| v.trim().parse::<usize>().ok())
        .filter(|&n| (1..=8).contains(&n))
}

/// Lanes (forward, backward) of a road that may be driven as `directions` says.
pub(crate) fn lane_counts(tags: &Tags, directions: (bool, bool)) -> (usize, usize) {
    let total = count(tags, "lanes");
    match directions {
        (true, true) => {
            let forward = count(tags, "lanes:forward")
                .or(total.map(|n| (n / 2).max(1)))
                .unwrap_or(1);
            let backward = count(tags, "lanes:backward")
                .or(total.map(|n| n.saturating_sub(forward).max(1)))
                .unwrap_or(1);
            (forward, backward)
        }
        (true, false) => (total.unwrap_or(1), 0),
        (false, true) => (0, total.unwrap_or(1)),
        (false, false) => (0, 0),
    }
}

/// Offsets right of the centre line of a direction's lanes, rightmost first.
fn lane_offsets(lanes: usize, two_way: bool) -> Vec<f64> {
    let n = lanes.max(1);
    (0..n)
        .map(|rank| {
            if two_way {
                LANE_WIDTH * (n - rank) as f64 - 0.5 * LANE_WIDTH
            } else {
                LANE_WIDTH * (0.5 * (n as f64 - 1.0) - rank as f64)
            }
        })
        .collect()
}

/// Whether a way is left out of every network: it runs under or inside something.
fn excluded(tags: &Tags) -> bool {
    let tunnel = tag(tags, "tunnel").is_some_and(|v| v != "no");
    let covered = tag(tags, "covered").is_some_and(|v| v != "no");
    let underground = tag(tags, "layer")
        .and_then(|v| v.trim().parse::<i32>().ok())
        .is_some_and(|layer| layer < 0);
    let indoor = tag(tags, "indoor").is_some_and(|v| v != "no");
    let area = tag(tags, "area") == Some("yes");
    tunnel || covered || underground || indoor || area
}

/// Builds the network of the data.
pub(crate) fn network(ctx: &Context<'_>) -> Network {
    let mut net = Network::default();
    let mut road_ways_at: BTreeMap<i64, BTreeSet<i64>> = BTreeMap::new();
    let mut road_ends: BTreeSet<i64> = BTreeSet::new();
    for (&id, way) in &ctx.data.ways {
        let Some(highway) = tag(&way.tags, "highway") else {
            continue;
        };
        let mode = if DRIVABLE.contains(&highway) {
            Mode::Car
        } else if CYCLABLE.contains(&highway) {
            Mode::Bike
        } else if WALKABLE.contains(&highway) {
            Mode::Foot
        } else {
            continue;
        };
        if excluded(&way.tags) {
            net.excluded += 1;
            continue;
        }
        let tags = &way.tags;
        let (forward, backward, half_width, lanes_forward, lanes_backward) = match mode {
            Mode::Car => {
                let car_banned = matches!(tag(tags, "access"), Some("no"))
                    || matches!(tag(tags, "motor_vehicle"), Some("no"))
                    || matches!(tag(tags, "motorcar"), Some("no"));
                let directions = if car_banned {
                    (false, false)
                } else {
                    car_directions(tags)
                };
                let (nf, nb) = lane_counts(tags, directions);
                let two_way = directions.0 && directions.1;
                let half = if two_way {
                    LANE_WIDTH * nf.max(nb) as f64
                } else {
                    0.5 * LANE_WIDTH * nf.max(nb).max(1) as f64
                };
                (
                    directions.0,
                    directions.1,
                    half,
                    lane_offsets(nf, two_way),
                    lane_offsets(nb, two_way),
                )
            }
            Mode::Bike => {
                let mut d = car_directions(tags);
                if tag(tags, "oneway:bicycle") == Some("no") {
                    d = (true, true);
                }
                let two_way = d.0 && d.1;
                let offset = if two_way { BIKE_OFFSET } else { 0.0 };
                let half = if two_way { 1.25 } else { 0.75 };
                (d.0, d.1, half, vec![offset], vec![offset])
            }
            Mode::Foot => (true, true, 1.0, vec![0.0], vec![0.0]),
        };
        let parking = mode == Mode::Car && matches!(highway, "residential" | "living_street");
        let oneway = mode == Mode::Car && forward != backward;
        for pair in way.refs.windows(2) {
            let (from, to) = (pair[0], pair[1]);
            let (Some(a), Some(b)) = (ctx.local(from), ctx.local(to)) else {
                net.clipped_segments += 1;
                continue;
            };
            if !(ctx.node_in_bbox(from) && ctx.node_in_bbox(to)) {
                net.clipped_segments += 1;
                continue;
            }
            let length = (b[0] - a[0]).hypot(b[1] - a[1]);
            if length < 1e-3 {
                continue;
            }
            // A one-way road's strip points the way it is driven.
            let (sa, sb) = if oneway && !forward { (b, a) } else { (a, b) };
            net.strips.push(Strip {
                mode,
                a: sa,
                b: sb,
                half_width,
                parking,
            });
            let graph = match mode {
                Mode::Car => &mut net.car,
                Mode::Bike => &mut net.bike,
                Mode::Foot => &mut net.foot,
            };
            let barred = mode == Mode::Car && (ctx.car_barrier(from) || ctx.car_barrier(to));
            if barred {
                continue;
            }
            if forward {
                graph.add(Edge {
                    way: id,
                    from,
                    to,
                    a,
                    b,
                    lanes: lanes_forward.clone(),
                    length,
                });
            }
            if backward {
                graph.add(Edge {
                    way: id,
                    from: to,
                    to: from,
                    a: b,
                    b: a,
                    lanes: lanes_backward.clone(),
                    length,
                });
            }
        }
        if mode == Mode::Car {
            for node in &way.refs {
                road_ways_at.entry(*node).or_default().insert(id);
            }
            road_ends.extend(way.refs.first().copied());
            road_ends.extend(way.refs.last().copied());
        }
    }
    net.junctions = road_ways_at
        .into_iter()
        .filter(|(node, ways)| ways.len() >= 2 || road_ends.contains(node))
        .map(|(node, _)| node)
        .collect();
    net
}

impl Context<'_> {
    /// Whether a node bars cars (a bollard and the like).
    pub(crate) fn car_barrier(&self, node: i64) -> bool {
        self.data
            .node_tags
            .get(&node)
            .and_then(|t| tag(t, "barrier"))
            .is_some_and(|b| CAR_BARRIERS.contains(&b))
    }
}

/// A walk through a graph: its edges in order; `looping` when the last edge ends where
/// the first starts.
#[derive(Clone, Debug)]
pub(crate) struct Walk {
    pub edges: Vec<usize>,
    pub looping: bool,
    pub length: f64,
}

fn unit(a: Vec2, b: Vec2) -> Vec2 {
    let d = [b[0] - a[0], b[1] - a[1]];
    let n = d[0].hypot(d[1]);
    if n > 0.0 {
        [d[0] / n, d[1] / n]
    } else {
        [1.0, 0.0]
    }
}

/// A random walk from `start` without U-turns, preferring to go straight on, until it is
/// `max_length` long or cannot go on. With `min_loop` set, a walk that comes back to a
/// node it passed is closed into a loop there when the loop is at least that long;
/// without it the walk never revisits a node.
pub(crate) fn walk(
    graph: &Graph,
    rng: &mut ChaCha8Rng,
    start: usize,
    max_length: f64,
    min_loop: Option<f64>,
) -> Walk {
    let Some(first) = graph.edges.get(start) else {
        return Walk {
            edges: Vec::new(),
            looping: false,
            length: 0.0,
        };
    };
    let mut edges = vec![start];
    let mut length = first.length;
    // Node -> its index in the walk's node sequence (node k starts edge k).
    let mut seen: BTreeMap<i64, usize> = BTreeMap::from([(first.from, 0), (first.to, 1)]);
    let mut cumulative = vec![0.0, first.length];
    while length < max_length {
        let Some(last) = edges.last().and_then(|&i| graph.edges.get(i)) else {
            break;
        };
        let heading = unit(last.a, last.b);
        let mut candidates: Vec<(usize, f64)> = graph
            .out
            .get(&last.to)
            .map(|out| {
                out.iter()
                    .filter_map(|&i| {
                        let e = graph.edges.get(i)?;
                        if e.to == last.from {
                            return None;
                        }
                        let d = unit(e.a, e.b);
                        let cos = heading[0] * d[0] + heading[1] * d[1];
                        if cos < -0.85 {
                            return None;
                        }
                        let same_way = if e.way == last.way { 2.0 } else { 1.0 };
                        Some((i, same_way * (0.15 + (1.0 + cos).powi(2))))
                    })
                    .collect()
            })
            .unwrap_or_default();
        let mut closed = None;
        while !candidates.is_empty() {
            let total: f64 = candidates.iter().map(|c| c.1).sum();
            let mut pick = rng.random_range(0.0..total.max(f64::MIN_POSITIVE));
            let mut chosen = candidates.len() - 1;
            for (k, c) in candidates.iter().enumerate() {
                if pick < c.1 {
                    chosen = k;
                    break;
                }
                pick -= c.1;
            }
            let (index, _) = candidates.remove(chosen);
            let Some(edge) = graph.edges.get(index) else {
                continue;
            };
            match seen.get(&edge.to) {
                None => {
                    closed = Some((index, None));
                    break;
                }
                Some(&at) => {
                    if let Some(min) = min_loop {
                        let loop_length = length + edge.length - cumulative[at];
                        if loop_length >= min {
                            closed = Some((index, Some(at)));
                            break;
                        }
                    }
                }
            }
        }
        match closed {
            None => break,
            Some((index, None)) => {
                let Some(edge) = graph.edges.get(index) else {
                    break;
                };
                length += edge.length;
                seen.insert(edge.to, edges.len() + 1);
                cumulative.push(length);
                edges.push(index);
            }
            Some((index, Some(at))) => {
                let Some(edge) = graph.edges.get(index) else {
                    break;
                };
                let mut loop_edges: Vec<usize> = edges.split_off(at);
                loop_edges.push(index);
                let loop_length = length + edge.length - cumulative[at];
                return Walk {
                    edges: loop_edges,
                    looping: true,
                    length: loop_length,
                };
            }
        }
    }
    Walk {
        edges,
        looping: false,
        length,
    }
}

/// Where a route turns from one offset line to the next: the intersection of the two
/// lines when it lies near the node, else halfway between the two lines' ends.
fn join(first: (Vec2, Vec2, f64), second: (Vec2, Vec2, f64)) -> Vec2 {
    let (a0, b0, _) = first;
    let (a1, b1, _) = second;
    let d0 = unit(a0, b0);
    let d1 = unit(a1, b1);
    let mid = [0.5 * (b0[0] + a1[0]), 0.5 * (b0[1] + a1[1])];
    let cross = d0[0] * d1[1] - d0[1] * d1[0];
    if cross.abs() < 0.05 {
        return mid;
    }
    // a0 + s d0 = a1 + t d1.
    let w = [a1[0] - a0[0], a1[1] - a0[1]];
    let s = (w[0] * d1[1] - w[1] * d1[0]) / cross;
    let t = (w[0] * d0[1] - w[1] * d0[0]) / cross;
    let len0 = (b0[0] - a0[0]).hypot(b0[1] - a0[1]);
    let len1 = (b1[0] - a1[0]).hypot(b1[1] - a1[1]);
    let p = [a0[0] + s * d0[0], a0[1] + s * d0[1]];
    let reach = 2.0 * first.2.abs().max(second.2.abs()) + 0.5;
    let near = (p[0] - mid[0]).hypot(p[1] - mid[1]) <= reach;
    if s > 0.0 && t < len1 && s < len0 + reach && t > -reach && near {
        p
    } else {
        mid
    }
}

/// The polyline an agent follows along a walk, in the lane of the given rank (0: the
/// rightmost; clamped to each way's lanes). A looping walk's polyline does not repeat
/// its first point. Coordinates rounded to the millimetre.
pub(crate) fn lane_polyline(graph: &Graph, walk: &Walk, rank: usize) -> Vec<Vec2> {
    let lines: Vec<(Vec2, Vec2, f64)> = walk
        .edges
        .iter()
        .filter_map(|&i| graph.edges.get(i))
        .map(|e| {
            let offset = e
                .lanes
                .get(rank.min(e.lanes.len().saturating_sub(1)))
                .copied()
                .unwrap_or(0.0);
            let d = unit(e.a, e.b);
            let n = [d[1], -d[0]];
            (
                [e.a[0] + offset * n[0], e.a[1] + offset * n[1]],
                [e.b[0] + offset * n[0], e.b[1] + offset * n[1]],
                offset,
            )
        })
        .collect();
    let (Some(&first), Some(&last)) = (lines.first(), lines.last()) else {
        return Vec::new();
    };
    let mut points = Vec::with_capacity(lines.len() + 1);
    if walk.looping && lines.len() >= 3 {
        points.push(join(last, first));
    } else {
        points.push(first.0);
    }
    for pair in lines.windows(2) {
        points.push(join(pair[0], pair[1]));
    }
    if !(walk.looping && lines.len() >= 3) {
        points.push(last.1);
    }
    simplify(points)
}

/// Longest leg of a backward kink that [`simplify`] removes, metres.
const KINK: f64 = 2.0;

fn round_mm(p: Vec2) -> Vec2 {
    [
        (p[0] * 1000.0).round() / 1000.0,
        (p[1] * 1000.0).round() / 1000.0,
    ]
}

/// Rounds to the millimetre and removes repeated points, points on the straight line
/// between their neighbours, and kinks where the polyline turns back on itself over less
/// than [`KINK`] (artefacts of offsetting very short segments; real hairpins stay).
pub(crate) fn simplify(points: Vec<Vec2>) -> Vec<Vec2> {
    let mut out: Vec<Vec2> = Vec::with_capacity(points.len());
    for p in points.into_iter().map(round_mm) {
        if out
            .last()
            .is_some_and(|q| (q[0] - p[0]).hypot(q[1] - p[1]) < 0.01)
        {
            continue;
        }
        out.push(p);
        while out.len() >= 3 {
            let n = out.len();
            let (p0, p1, p2) = (out[n - 3], out[n - 2], out[n - 1]);
            let a = [p1[0] - p0[0], p1[1] - p0[1]];
            let b = [p2[0] - p1[0], p2[1] - p1[1]];
            let dot = a[0] * b[0] + a[1] * b[1];
            let straight = sim::polygon::distance_to_segment(p1, p0, p2) < 0.005;
            let short = a[0].hypot(a[1]).min(b[0].hypot(b[1])) < KINK;
            if (dot < 0.0 && short) || straight {
                out.remove(n - 2);
            } else {
                break;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tags(pairs: &[(&str, &str)]) -> Tags {
        pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect()
    }

    #[test]
    fn oneway_and_lanes() {
        assert_eq!(car_directions(&tags(&[("oneway", "yes")])), (true, false));
        assert_eq!(car_directions(&tags(&[("oneway", "-1")])), (false, true));
        assert_eq!(
            car_directions(&tags(&[("junction", "roundabout")])),
            (true, false)
        );
        assert_eq!(car_directions(&tags(&[])), (true, true));
        assert_eq!(lane_counts(&tags(&[("lanes", "4")]), (true, true)), (2, 2));
        assert_eq!(lane_counts(&tags(&[("lanes", "3")]), (true, true)), (1, 2));
        assert_eq!(lane_counts(&tags(&[("lanes", "2")]), (true, false)), (2, 0));
        assert_eq!(lane_offsets(1, true), vec![1.75]);
        assert_eq!(lane_offsets(2, true), vec![5.25, 1.75]);
        assert_eq!(lane_offsets(1, false), vec![0.0]);
        assert_eq!(lane_offsets(2, false), vec![1.75, -1.75]);
    }

    #[test]
    fn lane_polyline_turns_a_right_angle_in_its_lane() {
        let mut graph = Graph::default();
        for (from, to, a, b) in [
            (1, 2, [0.0, 0.0], [10.0, 0.0]),
            (2, 3, [10.0, 0.0], [10.0, 10.0]),
        ] {
            graph.add(Edge {
                way: 1,
                from,
                to,
                a,
                b,
                lanes: vec![1.75],
                length: 10.0,
            });
        }
        let walk = Walk {
            edges: vec![0, 1],
            looping: false,
            length: 20.0,
        };
        let line = lane_polyline(&graph, &walk, 0);
        assert_eq!(line, vec![[0.0, -1.75], [11.75, -1.75], [11.75, 10.0]]);
    }
}
