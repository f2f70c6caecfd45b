//! Semantic checks of a parsed scenario.
//!
//! [`validate`] walks the whole scenario and reports every problem at once, each at the
//! path of the offending field (`agents[3].speed`, `world.buildings[2].footprint`,
//! `sensor.resolution_deg`) and naming the offending value. [`validate_source`] does the
//! same and also gives each problem the line of its field in the scenario's text.
//!
//! What is checked:
//! - `duration` positive and at most [`MAX_DURATION`] (24 h); `physics.rate_hz` positive; `truth.moving_speed_threshold`
//!   finite and not negative;
//! - at most [`MAX_AGENTS`] agents (20,000);
//! - every route (agents and ego): at least two finite waypoints; speeds finite and not
//!   negative, one per segment for `PerSegment` (the closing segment of a looping route
//!   included); a positive speed needs a route with a length; stops at existing
//!   waypoints, with finite non-negative durations; `start_time` finite, not negative;
//! - agent classes (`car`, `bike`, `pedestrian`); shapes with positive finite sizes;
//!   reflectivities in (0, 1]; poses and positions finite;
//! - building footprints: rectangles of positive size, polygons of at least 3 finite
//!   vertices with non-zero area, no repeated consecutive vertex, and no two
//!   non-neighbouring edges touching (a simple polygon);
//! - no agent, and not the ego, starts overlapping a building, a piece of furniture or a
//!   parked car (its outline at its first waypoint, facing its first segment);
//! - the sensor's LMS200 settings: field of view 180° or 100°; resolution 1°, 0.5° or
//!   0.25° (0.25° only with 100°); a baud rate of the device; a scan-rate override of the
//!   form 75/k Hz within what the interlacing allows; noise figures finite and not
//!   negative; probabilities in [0, 1]; `range_min` below the range mode's maximum.

use std::fmt;

use super::source_lines::SourceLines;
use super::{
    AGENT_CLASSES, Agent, Behaviour, BehaviourConfig, Building, Expectation, Footprint, Furniture,
    MAX_AGENTS, Motion, Parked, Scenario, Shape, SpeedProfile, TrafficLight, Trigger,
    duration_problem,
};
use crate::agents::traffic::start_pose;
use crate::agents::{Path, Trajectory};
use crate::geometry::{Pose2, Vec2};
use crate::polygon::{self, Outline};
use crate::sensor::SensorConfig;

/// One semantic problem, at the path of the field that has it.
#[derive(Clone, Debug, PartialEq)]
pub struct Issue {
    /// Field path, such as `agents[3].speed`.
    pub path: String,
    /// What is wrong, naming the value.
    pub message: String,
    /// 1-based line of the field in the scenario's text, when known.
    pub line: Option<usize>,
}

/// Every problem found in one scenario. Displays as one line per problem:
/// `name:LINE: path: message` (or `name: path: message` when the line is unknown).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub struct ValidationErrors {
    /// The scenario's file or name.
    pub name: String,
    /// The problems, in the order of the file.
    pub issues: Vec<Issue>,
}

impl fmt::Display for ValidationErrors {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (index, issue) in self.issues.iter().enumerate() {
            if index > 0 {
                writeln!(f)?;
            }
            match issue.line {
                Some(line) => write!(f, "{}:{line}: {}: {}", self.name, issue.path, issue.message)?,
                None => write!(f, "{}: {}: {}", self.name, issue.path, issue.message)?,
            }
        }
        Ok(())
    }
}

impl ValidationErrors {
    /// The problems whose path is `path` or lies under it (`agents[3]` matches
    /// `agents[3].speed`).
    pub fn at<'a>(&'a self, path: &'a str) -> impl Iterator<Item = &'a Issue> + 'a {
        self.issues.iter().filter(move |issue| {
            issue.path == path
                || issue
                    .path
                    .strip_prefix(path)
                    .is_some_and(|rest| rest.starts_with('.') || rest.starts_with('['))
        })
    }
}

/// Checks a scenario, reporting every problem at once.
pub fn validate(scenario: &Scenario, name: &str) -> Result<(), ValidationErrors> {
    let issues = check(scenario);
    if issues.is_empty() {
        Ok(())
    } else {
        Err(ValidationErrors {
            name: name.to_string(),
            issues,
        })
    }
}

/// Checks a scenario parsed from `text`, giving every problem the line of its field in
/// `text` (or of the nearest enclosing field written there), sorted by line.
pub fn validate_source(
    scenario: &Scenario,
    text: &str,
    name: &str,
) -> Result<(), ValidationErrors> {
    let mut issues = check(scenario);
    if issues.is_empty() {
        return Ok(());
    }
    let lines = SourceLines::scan(text);
    for issue in &mut issues {
        issue.line = lines.line_of(&issue.path);
    }
    // Stable: issues of one line keep their order; unknown lines (fields left to their
    // defaults) come first.
    issues.sort_by_key(|issue| issue.line.unwrap_or(0));
    Err(ValidationErrors {
        name: name.to_string(),
        issues,
    })
}

/// Collects the problems of a scenario, in the order of its fields.
fn check(scenario: &Scenario) -> Vec<Issue> {
    let mut issues = Issues::default();
    if let Some(problem) = duration_problem(scenario.duration) {
        issues.push("duration", format!("{problem}, got {}", scenario.duration));
    }
    check_sensor(&scenario.sensor, &mut issues);

    // The world is checked first (the start checks need its obstacles) but reported
    // after the ego, in the order of the file.
    let mut world_issues = Issues::default();
    let mut obstacles = Obstacles::of(scenario, &mut world_issues);

    let ego = &scenario.ego;
    let ego_motion_ok = check_motion(&ego.motion(), "ego", &mut issues);
    if let Some(shape) = &ego.shape {
        check_shape(shape, "ego.shape", &mut issues);
    }
    check_pose(&ego.mount, "ego.mount", &mut issues);
    if ego_motion_ok && shape_ok(&ego.outline_shape()) {
        obstacles.check_start(&ego.motion(), &ego.outline_shape(), "ego", &mut issues);
        // No agent may start overlapping the ego either.
        let start = Trajectory::new(&ego.motion())
            .state_at(f64::NEG_INFINITY)
            .pose;
        let outline = Outline::of_shape(&ego.outline_shape(), &start);
        obstacles.items.push(Obstacle {
            path: "ego".to_string(),
            label: "the ego vehicle".to_string(),
            bounds: Bounds::of(&outline),
            outline,
        });
    }

    issues.0.append(&mut world_issues.0);
    check_lights(&scenario.world.traffic_lights, &mut issues);
    if scenario.agents.len() > MAX_AGENTS {
        // Not checked one by one: that alone would take seconds.
        issues.push(
            "agents",
            format!(
                "{} agents, more than the limit of {MAX_AGENTS}",
                scenario.agents.len()
            ),
        );
    } else {
        for (index, agent) in scenario.agents.iter().enumerate() {
            check_agent(agent, &format!("agents[{index}]"), &obstacles, &mut issues);
        }
    }

    let threshold = scenario.truth.moving_speed_threshold;
    if !(threshold.is_finite() && threshold >= 0.0) {
        issues.push(
            "truth.moving_speed_threshold",
            format!("must be a finite speed >= 0 m/s, got {threshold}"),
        );
    }
    let rate = scenario.physics.rate_hz;
    if !(rate.is_finite() && rate > 0.0) {
        issues.push(
            "physics.rate_hz",
            format!("must be a positive rate in Hz, got {rate}"),
        );
    }
    check_behaviour_config(&scenario.behaviours, &mut issues);
    check_params_and_expectations(scenario, &mut issues);
    issues.0
}

/// The problems found so far.
#[derive(Default)]
struct Issues(Vec<Issue>);

impl Issues {
    fn push(&mut self, path: impl Into<String>, message: impl Into<String>) {
        self.0.push(Issue {
            path: path.into(),
            message: message.into(),
            line: None,
        });
    }
}

/// `[x, y]` for messages.
fn show(point: Vec2) -> String {
    format!("[{}, {}]", point[0], point[1])
}

fn finite_point(point: Vec2) -> bool {
    point[0].is_finite() && point[1].is_finite()
}

fn check_pose(pose: &Pose2, path: &str, issues: &mut Issues) {
    if !(pose.x.is_finite() && pose.y.is_finite() && pose.yaw.is_finite()) {
        issues.push(
            path,
            format!(
                "x, y and yaw must be finite, got (x: {}, y: {}, yaw: {})",
                pose.x, pose.y, pose.yaw
            ),
        );
    }
}

fn shape_ok(shape: &Shape) -> bool {
    match *shape {
        Shape::Box { length, width } => {
            length.is_finite() && length > 0.0 && width.is_finite() && width > 0.0
        }
        Shape::Circle { radius } => radius.is_finite() && radius > 0.0,
    }
}

fn check_shape(shape: &Shape, path: &str, issues: &mut Issues) {
    if shape_ok(shape) {
        return;
    }
    let message = match *shape {
        Shape::Box { length, width } => {
            format!("a box needs a positive length and width in metres, got {length} x {width}")
        }
        Shape::Circle { radius } => {
            format!("a circle needs a positive radius in metres, got {radius}")
        }
    };
    issues.push(path, message);
}

fn check_reflectivity(reflectivity: Option<f64>, path: &str, issues: &mut Issues) {
    if let Some(value) = reflectivity
        && !(value > 0.0 && value <= 1.0)
    {
        issues.push(path, format!("must be in (0, 1], got {value}"));
    }
}

/// Checks a route and its speed profile, stops and start time; true when the route is
/// usable (at least two finite waypoints), so that its start can be placed.
fn check_motion(motion: &Motion, path: &str, issues: &mut Issues) -> bool {
    let route = &motion.route;
    let mut route_ok = true;
    if route.len() < 2 {
        issues.push(
            format!("{path}.route"),
            format!("needs at least two waypoints, got {}", route.len()),
        );
        route_ok = false;
    }
    for (index, point) in route.iter().enumerate() {
        if !finite_point(*point) {
            issues.push(
                format!("{path}.route[{index}]"),
                format!("coordinates must be finite, got {}", show(*point)),
            );
            route_ok = false;
        }
    }
    let closes = motion.looping && route.len() >= 2 && route.first() != route.last();
    let segments = route.len().saturating_sub(1) + usize::from(closes);
    let mut largest_speed: f64 = 0.0;
    match &motion.speed {
        SpeedProfile::Constant(speed) => {
            if !(speed.is_finite() && *speed >= 0.0) {
                issues.push(
                    format!("{path}.speed"),
                    format!("must be a finite speed >= 0 m/s, got {speed}"),
                );
            } else {
                largest_speed = *speed;
            }
        }
        SpeedProfile::PerSegment(speeds) => {
            if speeds.len() != segments {
                let closing = if closes {
                    " (its closing segment, last waypoint back to the first, included)"
                } else {
                    ""
                };
                issues.push(
                    format!("{path}.speed"),
                    format!(
                        "PerSegment gives {} speed(s) but the route has {segments} segment(s){closing}",
                        speeds.len()
                    ),
                );
            }
            for (index, speed) in speeds.iter().enumerate() {
                if !(speed.is_finite() && *speed >= 0.0) {
                    issues.push(
                        format!("{path}.speed[{index}]"),
                        format!("must be a finite speed >= 0 m/s, got {speed}"),
                    );
                } else {
                    largest_speed = largest_speed.max(*speed);
                }
            }
        }
    }
    if route_ok && largest_speed > 0.0 {
        let length: f64 = route
            .windows(2)
            .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
            .sum();
        if length == 0.0 {
            issues.push(
                format!("{path}.route"),
                format!(
                    "every waypoint is at {}: a route of length 0 cannot be driven at {largest_speed} m/s \
                     (use Constant(0.0) for a body that stands still)",
                    route.first().map_or_else(String::new, |p| show(*p))
                ),
            );
        }
    }
    for (index, stop) in motion.stops.iter().enumerate() {
        if stop.waypoint >= route.len() {
            issues.push(
                format!("{path}.stops[{index}].waypoint"),
                format!(
                    "there is no waypoint {}: the route has {} (indices from 0)",
                    stop.waypoint,
                    route.len()
                ),
            );
        }
        if !(stop.duration.is_finite() && stop.duration >= 0.0) {
            issues.push(
                format!("{path}.stops[{index}].duration"),
                format!("must be a finite duration >= 0 s, got {}", stop.duration),
            );
        }
    }
    if !(motion.start_time.is_finite() && motion.start_time >= 0.0) {
        issues.push(
            format!("{path}.start_time"),
            format!("must be a finite time >= 0 s, got {}", motion.start_time),
        );
    }
    route_ok
}

fn check_agent(agent: &Agent, path: &str, obstacles: &Obstacles, issues: &mut Issues) {
    if !AGENT_CLASSES.contains(&agent.class.as_str()) {
        issues.push(
            format!("{path}.class"),
            format!(
                "unknown class {:?}; valid classes are {}",
                agent.class,
                AGENT_CLASSES.map(|c| format!("\"{c}\"")).join(", ")
            ),
        );
    }
    if let Some(shape) = &agent.shape {
        check_shape(shape, &format!("{path}.shape"), issues);
    }
    let motion = agent.motion();
    let motion_ok = check_motion(&motion, path, issues);
    check_reflectivity(agent.reflectivity, &format!("{path}.reflectivity"), issues);
    let behaviour_ok = check_behaviour(agent, path, issues);
    if let Some(shape) = agent.outline_shape()
        && motion_ok
        && behaviour_ok
        && shape_ok(&shape)
    {
        let start = if agent.behaviour == Behaviour::Scripted {
            Trajectory::new(&motion).state_at(f64::NEG_INFINITY).pose
        } else {
            start_pose(agent)
        };
        obstacles.check_start_at(start, &shape, path, issues);
    }
}

/// Behaviour, trigger and route offset of an agent; false when its start cannot be placed.
fn check_behaviour(agent: &Agent, path: &str, issues: &mut Issues) -> bool {
    let mut ok = true;
    match (agent.behaviour, agent.class.as_str()) {
        (Behaviour::Idm, "pedestrian") => issues.push(
            format!("{path}.behaviour"),
            "Idm is a driver model, for class \"car\" or \"bike\"; pedestrians take Social",
        ),
        (Behaviour::Social, "car" | "bike") => issues.push(
            format!("{path}.behaviour"),
            format!("Social is a pedestrian model; a {} takes Idm", agent.class),
        ),
        _ => {}
    }
    let offset = agent.route_offset;
    if !(offset.is_finite() && offset >= 0.0) {
        issues.push(
            format!("{path}.route_offset"),
            format!("must be a finite distance >= 0 m, got {offset}"),
        );
        ok = false;
    } else if offset > 0.0 {
        if agent.behaviour == Behaviour::Scripted {
            issues.push(
                format!("{path}.route_offset"),
                format!(
                    "{offset} m: a route offset needs behaviour Idm or Social (a scripted agent \
                     starts at its first waypoint)"
                ),
            );
        } else if !agent.looping {
            let length = Path::new(&agent.route, false).length();
            if offset >= length {
                issues.push(
                    format!("{path}.route_offset"),
                    format!("{offset} m is beyond the end of the route ({length} m long)"),
                );
                ok = false;
            }
        }
    }
    match agent.trigger {
        Some(Trigger::EgoWithin(distance)) if !(distance.is_finite() && distance > 0.0) => {
            issues.push(
                format!("{path}.trigger"),
                format!("EgoWithin needs a positive finite distance in metres, got {distance}"),
            );
        }
        Some(Trigger::At(time)) if !(time.is_finite() && time >= 0.0) => issues.push(
            format!("{path}.trigger"),
            format!("At needs a finite time >= 0 s, got {time}"),
        ),
        _ => {}
    }
    ok
}

/// Traffic lights.
fn check_lights(lights: &[TrafficLight], issues: &mut Issues) {
    for (index, light) in lights.iter().enumerate() {
        let path = format!("world.traffic_lights[{index}]");
        if !finite_point(light.position) {
            issues.push(
                format!("{path}.position"),
                format!("must be finite, got {}", show(light.position)),
            );
        }
        for (field, value, zero_ok) in [
            ("green", light.green, false),
            ("red", light.red, false),
            ("amber", light.amber, true),
            ("reach", light.reach, false),
        ] {
            let ok = value.is_finite() && (value > 0.0 || (zero_ok && value == 0.0));
            if !ok {
                let bound = if zero_ok { ">= 0" } else { "> 0" };
                issues.push(
                    format!("{path}.{field}"),
                    format!("must be finite and {bound}, got {value}"),
                );
            }
        }
        if !light.offset.is_finite() {
            issues.push(
                format!("{path}.offset"),
                format!("must be finite, got {}", light.offset),
            );
        }
    }
}

/// Behaviour model parameters.
fn check_behaviour_config(config: &BehaviourConfig, issues: &mut Issues) {
    let step = config.step();
    if !(step.is_finite() && step > 0.0 && step <= 1.0) {
        issues.push(
            "behaviours.step",
            format!("must be a step in (0, 1] s, got {step}"),
        );
    }
    let idm = &config.idm;
    for (field, value) in [
        ("max_acceleration", idm.max_acceleration),
        ("comfortable_deceleration", idm.comfortable_deceleration),
        ("max_deceleration", idm.max_deceleration),
        ("time_headway", idm.time_headway),
        ("min_gap", idm.min_gap),
        ("exponent", idm.exponent),
        ("lookahead", idm.lookahead),
    ] {
        if !(value.is_finite() && value > 0.0) {
            issues.push(
                format!("behaviours.idm.{field}"),
                format!("must be positive and finite, got {value}"),
            );
        }
    }
    let social = &config.social;
    for (field, value) in [
        ("relaxation_time", social.relaxation_time),
        ("strength", social.strength),
        ("range", social.range),
        ("max_speed_factor", social.max_speed_factor),
        ("cutoff", social.cutoff),
    ] {
        if !(value.is_finite() && value > 0.0) {
            issues.push(
                format!("behaviours.social.{field}"),
                format!("must be positive and finite, got {value}"),
            );
        }
    }
    if !(0.0..=1.0).contains(&social.anisotropy) {
        issues.push(
            "behaviours.social.anisotropy",
            format!("must be in [0, 1], got {}", social.anisotropy),
        );
    }
}

/// Parameters and expectations.
fn check_params_and_expectations(scenario: &Scenario, issues: &mut Issues) {
    for (name, value) in &scenario.params {
        let mut chars = name.chars();
        let name_ok = chars
            .next()
            .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
            && chars.all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '.');
        if !name_ok {
            issues.push(
                format!("params.{name}"),
                format!(
                    "{name:?} is not a parameter name (a letter or `_`, then letters, digits, `_` or `.`)"
                ),
            );
        }
        if !value.is_finite() {
            issues.push(
                format!("params.{name}"),
                format!("must be finite, got {value}"),
            );
        }
    }
    for (index, expectation) in scenario.expect.iter().enumerate() {
        let path = format!("expect[{index}]");
        let fraction = |value: f64, issues: &mut Issues| {
            if !(0.0..=1.0).contains(&value) {
                issues.push(
                    format!("{path}.value"),
                    format!("must be a rate in [0, 1], got {value}"),
                );
            }
        };
        match expectation {
            Expectation::Detected { agent, within, .. } => {
                let count = scenario.agents.iter().filter(|a| &a.name == agent).count();
                if agent.is_empty() || count == 0 {
                    issues.push(
                        format!("{path}.agent"),
                        format!("no agent is named {agent:?}"),
                    );
                } else if count > 1 {
                    issues.push(
                        format!("{path}.agent"),
                        format!("{count} agents are named {agent:?}; the name must be unique"),
                    );
                }
                if !(within.is_finite() && *within > 0.0) {
                    issues.push(
                        format!("{path}.within"),
                        format!("must be a positive finite time in s, got {within}"),
                    );
                }
            }
            Expectation::TprAtLeast { value, .. }
            | Expectation::FprAtMost { value, .. }
            | Expectation::AucAtLeast { value, .. } => fraction(*value, issues),
            Expectation::FalsePositivesPerScanAtMost { .. } | Expectation::NoCollision => {}
            Expectation::RegistrationErrorAtMost {
                translation,
                rotation,
                percentile,
            } => {
                for (field, value) in [("translation", translation), ("rotation", rotation)] {
                    if !(value.is_finite() && *value >= 0.0) {
                        issues.push(
                            format!("{path}.{field}"),
                            format!("must be finite and >= 0, got {value}"),
                        );
                    }
                }
                if !(*percentile > 0.0 && *percentile <= 100.0) {
                    issues.push(
                        format!("{path}.percentile"),
                        format!("must be in (0, 100], got {percentile}"),
                    );
                }
            }
        }
    }
}

fn check_building(building: &Building, path: &str, issues: &mut Issues) -> bool {
    let footprint_path = format!("{path}.footprint");
    let before = issues.0.len();
    match &building.footprint {
        Footprint::Rect { center, size, yaw } => {
            if !finite_point(*center) {
                issues.push(
                    format!("{footprint_path}.center"),
                    format!("must be finite, got {}", show(*center)),
                );
            }
            if !(size[0].is_finite() && size[0] > 0.0 && size[1].is_finite() && size[1] > 0.0) {
                issues.push(
                    format!("{footprint_path}.size"),
                    format!(
                        "length and width must be positive metres, got {}",
                        show(*size)
                    ),
                );
            }
            if !yaw.is_finite() {
                issues.push(
                    format!("{footprint_path}.yaw"),
                    format!("must be finite, got {yaw}"),
                );
            }
        }
        Footprint::Polygon(vertices) => check_polygon(vertices, &footprint_path, issues),
    }
    check_reflectivity(
        building.reflectivity,
        &format!("{path}.reflectivity"),
        issues,
    );
    issues.0.len() == before
}

fn check_polygon(vertices: &[Vec2], path: &str, issues: &mut Issues) {
    if vertices.len() < 3 {
        issues.push(
            path,
            format!(
                "a polygon needs at least 3 vertices, got {}",
                vertices.len()
            ),
        );
        return;
    }
    let mut finite = true;
    for (index, vertex) in vertices.iter().enumerate() {
        if !finite_point(*vertex) {
            issues.push(
                format!("{path}[{index}]"),
                format!("coordinates must be finite, got {}", show(*vertex)),
            );
            finite = false;
        }
    }
    if !finite {
        return;
    }
    let n = vertices.len();
    let mut repeated = false;
    for index in 0..n {
        let next = (index + 1) % n;
        if vertices[index] == vertices[next] {
            let what = if next == 0 {
                "the last vertex repeats the first (do not close the polygon: it is closed implicitly)"
                    .to_string()
            } else {
                format!("vertex {next} repeats vertex {index}")
            };
            issues.push(
                format!("{path}[{next}]"),
                format!("{what}: {}", show(vertices[next])),
            );
            repeated = true;
        }
    }
    if repeated {
        return;
    }
    if let Some((a, b)) = polygon::self_intersection(vertices) {
        let edge = |i: usize| format!("{} -> {}", show(vertices[i]), show(vertices[(i + 1) % n]));
        issues.push(
            path,
            format!(
                "the polygon intersects itself: edge {a} ({}) touches edge {b} ({})",
                edge(a),
                edge(b)
            ),
        );
        return;
    }
    let area = polygon::signed_area(vertices);
    if area == 0.0 || !area.is_finite() {
        issues.push(
            path,
            format!("the polygon has zero area (its {n} vertices are collinear)"),
        );
    }
}

fn check_furniture(furniture: &Furniture, path: &str, issues: &mut Issues) -> bool {
    let before = issues.0.len();
    if !finite_point(furniture.position) {
        issues.push(
            format!("{path}.position"),
            format!("must be finite, got {}", show(furniture.position)),
        );
    }
    if !furniture.yaw.is_finite() {
        issues.push(
            format!("{path}.yaw"),
            format!("must be finite, got {}", furniture.yaw),
        );
    }
    if let Some(shape) = &furniture.shape {
        check_shape(shape, &format!("{path}.shape"), issues);
    }
    issues.0.len() == before
}

fn check_parked(parked: &Parked, path: &str, issues: &mut Issues) -> bool {
    let before = issues.0.len();
    if !finite_point(parked.position) {
        issues.push(
            format!("{path}.position"),
            format!("must be finite, got {}", show(parked.position)),
        );
    }
    if !parked.yaw.is_finite() {
        issues.push(
            format!("{path}.yaw"),
            format!("must be finite, got {}", parked.yaw),
        );
    }
    if let Some(shape) = &parked.shape {
        check_shape(shape, &format!("{path}.shape"), issues);
    }
    check_reflectivity(parked.reflectivity, &format!("{path}.reflectivity"), issues);
    issues.0.len() == before
}

/// The static outlines bodies must not start in, each with its path and an axis-aligned
/// bounding box for a quick rejection.
struct Obstacles {
    items: Vec<Obstacle>,
}

struct Obstacle {
    path: String,
    label: String,
    outline: Outline,
    bounds: Bounds,
}

/// An axis-aligned bounding box, metres.
#[derive(Clone, Copy)]
struct Bounds {
    min: Vec2,
    max: Vec2,
}

impl Bounds {
    fn of(outline: &Outline) -> Bounds {
        match outline {
            Outline::Circle { center, radius } => Bounds {
                min: [center[0] - radius, center[1] - radius],
                max: [center[0] + radius, center[1] + radius],
            },
            Outline::Polygon(vertices) => {
                let mut bounds = Bounds {
                    min: [f64::INFINITY; 2],
                    max: [f64::NEG_INFINITY; 2],
                };
                for v in vertices {
                    bounds.min = [bounds.min[0].min(v[0]), bounds.min[1].min(v[1])];
                    bounds.max = [bounds.max[0].max(v[0]), bounds.max[1].max(v[1])];
                }
                bounds
            }
        }
    }

    fn meets(&self, other: &Bounds) -> bool {
        self.min[0] <= other.max[0]
            && other.min[0] <= self.max[0]
            && self.min[1] <= other.max[1]
            && other.min[1] <= self.max[1]
    }
}

impl Obstacles {
    /// Checks the world's buildings, furniture and parked cars, and gathers the valid ones.
    fn of(scenario: &Scenario, issues: &mut Issues) -> Obstacles {
        let mut items = Vec::new();
        let mut add = |path: String, label: String, outline: Outline| {
            let bounds = Bounds::of(&outline);
            items.push(Obstacle {
                path,
                label,
                outline,
                bounds,
            });
        };
        let world = &scenario.world;
        for (index, building) in world.buildings.iter().enumerate() {
            let path = format!("world.buildings[{index}]");
            if check_building(building, &path, issues) {
                let label = if building.name.is_empty() {
                    "building".to_string()
                } else {
                    format!("building {:?}", building.name)
                };
                add(path, label, Outline::of_footprint(&building.footprint));
            }
        }
        for (index, furniture) in world.furniture.iter().enumerate() {
            let path = format!("world.furniture[{index}]");
            if check_furniture(furniture, &path, issues) {
                let pose = Pose2::new(furniture.position[0], furniture.position[1], furniture.yaw);
                let label = format!("{:?}", furniture.kind);
                add(
                    path,
                    label,
                    Outline::of_shape(&furniture.outline_shape(), &pose),
                );
            }
        }
        for (index, parked) in world.parked.iter().enumerate() {
            let path = format!("world.parked[{index}]");
            if check_parked(parked, &path, issues) {
                let pose = Pose2::new(parked.position[0], parked.position[1], parked.yaw);
                add(
                    path,
                    "parked car".to_string(),
                    Outline::of_shape(&parked.outline_shape(), &pose),
                );
            }
        }
        Obstacles { items }
    }

    /// Reports every obstacle the body overlaps at its start: at its first waypoint,
    /// facing its first segment.
    fn check_start(&self, motion: &Motion, shape: &Shape, path: &str, issues: &mut Issues) {
        let start = Trajectory::new(motion).state_at(f64::NEG_INFINITY).pose;
        self.check_start_at(start, shape, path, issues);
    }

    /// Reports every obstacle the body overlaps when it stands at `start`.
    fn check_start_at(&self, start: Pose2, shape: &Shape, path: &str, issues: &mut Issues) {
        let body = Outline::of_shape(shape, &start);
        let bounds = Bounds::of(&body);
        for obstacle in &self.items {
            if obstacle.bounds.meets(&bounds) && obstacle.outline.overlaps(&body) {
                issues.push(
                    format!("{path}.route[0]"),
                    format!(
                        "starts at {} overlapping {} {}",
                        show(start.translation()),
                        obstacle.label,
                        obstacle.path
                    ),
                );
            }
        }
    }
}

fn check_sensor(sensor: &SensorConfig, issues: &mut Issues) {
    let fov_ok = sensor.fov_deg == 180.0 || sensor.fov_deg == 100.0;
    if !fov_ok {
        issues.push(
            "sensor.fov_deg",
            format!(
                "the LMS200 scans 180 or 100 degrees, got {}",
                sensor.fov_deg
            ),
        );
    }
    let resolution = sensor.resolution_deg;
    if !(resolution == 1.0 || resolution == 0.5 || resolution == 0.25) {
        issues.push(
            "sensor.resolution_deg",
            format!("the LMS200 resolves 1, 0.5 or 0.25 degrees, got {resolution}"),
        );
    } else if resolution == 0.25 && fov_ok && sensor.fov_deg != 100.0 {
        issues.push(
            "sensor.resolution_deg",
            format!(
                "0.25 degrees needs the 100 degree field of view, but fov_deg is {}",
                sensor.fov_deg
            ),
        );
    }
    const BAUDS: [u32; 4] = [9_600, 19_200, 38_400, 500_000];
    if !BAUDS.contains(&sensor.baud) {
        issues.push(
            "sensor.baud",
            format!(
                "the LMS200 talks at 9600, 19200, 38400 or 500000 baud, got {}",
                sensor.baud
            ),
        );
    }
    if let Some(rate) = sensor.scan_rate_hz {
        check_scan_rate(sensor, rate, issues);
    }
    check_non_negative(
        &[
            ("sensor.sigma_range", sensor.sigma_range, " m"),
            ("sensor.sigma_bearing", sensor.sigma_bearing, " rad"),
            ("sensor.beam_divergence", sensor.beam_divergence, " rad"),
            (
                "sensor.mixed_pixel_min_depth",
                sensor.mixed_pixel_min_depth,
                " m",
            ),
        ],
        issues,
    );
    if !sensor.range_bias.is_finite() {
        issues.push(
            "sensor.range_bias",
            format!("must be finite, got {}", sensor.range_bias),
        );
    }
    let p = sensor.dropout_probability;
    if !(0.0..=1.0).contains(&p) {
        issues.push(
            "sensor.dropout_probability",
            format!("must be a probability in [0, 1], got {p}"),
        );
    }
    if !(sensor.range_at_10pct.is_finite() && sensor.range_at_10pct > 0.0) {
        issues.push(
            "sensor.range_at_10pct",
            format!(
                "must be a positive range in metres, got {}",
                sensor.range_at_10pct
            ),
        );
    }
    let max_range = sensor.range_mode.max_range();
    if !(sensor.range_min >= 0.0 && sensor.range_min < max_range) {
        issues.push(
            "sensor.range_min",
            format!(
                "must be >= 0 m and below the {:?} mode's maximum of {max_range} m, got {}",
                sensor.range_mode, sensor.range_min
            ),
        );
    }
    check_lms_noise(sensor, issues);
}

/// Each `(path, value, unit)` finite and not negative (`unit` with its leading space, or
/// empty for a pure number).
fn check_non_negative(values: &[(&str, f64, &str)], issues: &mut Issues) {
    for &(path, value, unit) in values {
        if !(value.is_finite() && value >= 0.0) {
            issues.push(path, format!("must be finite and >= 0{unit}, got {value}"));
        }
    }
}

/// The `Lms` noise model's parameters (checked whichever model is in use, so that a file
/// stays valid when its model is switched).
fn check_lms_noise(sensor: &SensorConfig, issues: &mut Issues) {
    let noise = &sensor.noise;
    check_non_negative(
        &[
            ("sensor.noise.sigma", noise.sigma, " m"),
            ("sensor.noise.footprint_scale", noise.footprint_scale, ""),
            ("sensor.noise.incidence_sigma", noise.incidence_sigma, " m"),
            ("sensor.noise.tail_sigma", noise.tail_sigma, " m"),
            (
                "sensor.noise.dropout_range_exponent",
                noise.dropout_range_exponent,
                "",
            ),
        ],
        issues,
    );
    let probabilities = [
        ("sensor.noise.tail_probability", noise.tail_probability),
        (
            "sensor.noise.dropout_rate_at_10m",
            noise.dropout_rate_at_10m,
        ),
        (
            "sensor.noise.spurious_probability",
            noise.spurious_probability,
        ),
        (
            "sensor.noise.mixed_pixel_probability",
            noise.mixed_pixel_probability,
        ),
    ];
    for (path, p) in probabilities {
        if !(0.0..=1.0).contains(&p) {
            issues.push(path, format!("must be a probability in [0, 1], got {p}"));
        }
    }
    let below_one = [
        ("sensor.noise.correlation", noise.correlation),
        (
            "sensor.noise.dropout_persistence",
            noise.dropout_persistence,
        ),
    ];
    for (path, p) in below_one {
        if !(0.0..1.0).contains(&p) {
            issues.push(path, format!("must be in [0, 1), got {p}"));
        }
    }
    if !(0.0..=1.0).contains(&noise.smoothing) {
        issues.push(
            "sensor.noise.smoothing",
            format!("must be in [0, 1], got {}", noise.smoothing),
        );
    }
    if !(0.0..std::f64::consts::FRAC_PI_2).contains(&noise.max_incidence) {
        issues.push(
            "sensor.noise.max_incidence",
            format!(
                "must be an angle in [0, pi/2) radians, got {}",
                noise.max_incidence
            ),
        );
    }
    if !(noise.edge_dropout_factor.is_finite() && noise.edge_dropout_factor >= 1.0) {
        issues.push(
            "sensor.noise.edge_dropout_factor",
            format!("must be finite and >= 1, got {}", noise.edge_dropout_factor),
        );
    }
    if !(noise.spurious_max_range.is_finite() && noise.spurious_max_range > sensor.range_min) {
        issues.push(
            "sensor.noise.spurious_max_range",
            format!(
                "must be finite and above range_min ({} m), got {}",
                sensor.range_min, noise.spurious_max_range
            ),
        );
    }
}

/// The mirror turns 75 times a second; a scan takes one turn per partial scan.
const MIRROR_RATE_HZ: f64 = 75.0;

fn check_scan_rate(sensor: &SensorConfig, rate: f64, issues: &mut Issues) {
    if !(rate.is_finite() && rate > 0.0) {
        issues.push(
            "sensor.scan_rate_hz",
            format!("must be a positive rate in Hz, got {rate}"),
        );
        return;
    }
    let k = MIRROR_RATE_HZ / rate;
    let whole = k.round();
    if whole < 1.0 || (k - whole).abs() > 1e-9 * k {
        issues.push(
            "sensor.scan_rate_hz",
            format!(
                "must be 75/k Hz for a whole k (75, 37.5, 25, 18.75, 15, ...), got {rate} (75/{k})"
            ),
        );
        return;
    }
    let partial_scans: u32 = if sensor.resolution_deg == 0.25 {
        4
    } else if sensor.resolution_deg == 0.5 && sensor.interlaced {
        2
    } else {
        1
    };
    let limit = MIRROR_RATE_HZ / f64::from(partial_scans);
    if rate > limit * (1.0 + 1e-12) {
        issues.push(
            "sensor.scan_rate_hz",
            format!(
                "{rate} Hz is faster than the {limit} Hz of a scan assembled from {partial_scans} \
                 partial scans (one per mirror turn at 75 Hz)"
            ),
        );
    }
}
