//! The behaviour engine: agents that react to one another (IDM drivers, social-force
//! pedestrians), traffic lights and triggers, integrated at a fixed step.
//!
//! Every step of length `dt` (the scenario's `behaviours.step`), starting at `t_k = k·dt`,
//! the engine looks at every body where it is at `t_k` — the driven agents where the
//! engine has them, scripted agents and the ego where their trajectories put them — then
//! gives each driven agent an acceleration that holds over `[t_k, t_k+1)` and integrates
//! exactly for constant acceleration. Accelerations are computed from the states at `t_k`
//! only, then applied together, so the order of agents does not matter; everything runs
//! on one thread in a fixed order: the same scenario gives the same motion, bit for bit.
//!
//! Each driven agent's steps go into its [`Timeline`], from which the sensor reads the
//! body at any beam's own time (a constant-acceleration arc between steps: IDM drivers
//! stay exactly on their route). The simulator advances the engine scan by scan and the
//! timelines keep a few seconds of steps, so memory does not grow with the duration.
//!
//! IDM drivers brake, taking the strongest braking of all, for: the nearest body on their
//! path ahead (any agent or the ego whose outline comes within the driver's half width of
//! the path, with its speed along the path), the next of their stops (standing there for
//! its duration), the end of an open route, and the stop line of a light that governs
//! them while it is red, or amber when they can still stop at the comfortable
//! deceleration. Social pedestrians walk to their waypoints (standing at stops), pushed
//! away from every other road user and the ego within the cutoff; they do not see
//! buildings or parked cars (give them routes on the sidewalk).

use std::collections::VecDeque;

use super::models::{Leader, Neighbour, idm_acceleration, social_force, unit};
use super::neighbours::NeighbourGrid;
use super::path::Path;
use super::{BodyState, Trajectory};
use crate::geometry::{Pose2, Vec2};
use crate::scenario::{
    Agent, Behaviour, BehaviourConfig, IdmConfig, LightPhase, SocialConfig, SpeedProfile,
    TrafficLight, Trigger,
};
use crate::world::objects::SceneObject;
use crate::world::shape::BodyShape;

/// Seconds of steps a timeline keeps behind the latest time the engine was advanced to.
const KEEP: f64 = 2.0;
/// A driver or walker is at a waypoint or stop when this close, metres.
const ARRIVED: f64 = 0.3;
/// How far past a stop line a driver's front may be and still stop for the light, m.
const LINE_TOLERANCE: f64 = 1.0;
/// Lateral margin added to a driver's half width when looking for bodies on its path, m.
const LATERAL_MARGIN: f64 = 0.05;

/// What `plan` returns for an index that names no driver (never for the engine's own
/// indices): standing at the start of a path.
const NO_DRIVER: Sample = Sample::Path {
    s: 0.0,
    v: 0.0,
    a: 0.0,
};

/// One step of a driven body: its state at the step's start and the constant
/// acceleration over the step.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Sample {
    /// Along a path: arc length (unwrapped), speed, acceleration.
    Path { s: f64, v: f64, a: f64 },
    /// Free in the plane.
    Free {
        p: Vec2,
        v: Vec2,
        a: Vec2,
        heading: f64,
    },
}

/// The recent motion of a driven agent, step by step.
#[derive(Clone, Debug)]
pub struct Timeline {
    step: f64,
    /// Step index of `samples[0]`.
    first: u64,
    samples: VecDeque<Sample>,
    /// The route of a path-driven body.
    path: Option<Path>,
    /// Where the body stands before its first step.
    initial: BodyState,
    max_speed: f64,
}

impl Timeline {
    /// The body's state at time `t`: within the steps computed so far, exact for
    /// constant acceleration; before them its start, after them the end of the last.
    pub fn state_at(&self, t: f64) -> BodyState {
        if self.samples.is_empty() {
            return self.initial;
        }
        let index = (t / self.step).floor();
        let last = self.samples.len() - 1;
        let k = if index.is_finite() {
            ((index - self.first as f64).max(0.0) as usize).min(last)
        } else if index > 0.0 {
            last
        } else {
            0
        };
        let start = (self.first + k as u64) as f64 * self.step;
        let tau = (t - start).clamp(0.0, self.step);
        match self.samples.get(k) {
            Some(&Sample::Path { s, v, a }) => {
                let tau = if a < 0.0 && v + a * tau < 0.0 {
                    v / -a
                } else {
                    tau
                };
                let s = s + v * tau + 0.5 * a * tau * tau;
                let speed = (v + a * tau).max(0.0);
                let (position, direction) = match &self.path {
                    Some(path) => path.at(s),
                    None => ([0.0, 0.0], [1.0, 0.0]),
                };
                BodyState {
                    pose: Pose2::new(position[0], position[1], direction[1].atan2(direction[0])),
                    velocity: [speed * direction[0], speed * direction[1]],
                    yaw_rate: 0.0,
                }
            }
            Some(&Sample::Free { p, v, a, heading }) => BodyState {
                pose: Pose2::new(
                    p[0] + v[0] * tau + 0.5 * a[0] * tau * tau,
                    p[1] + v[1] * tau + 0.5 * a[1] * tau * tau,
                    heading,
                ),
                velocity: [v[0] + a[0] * tau, v[1] + a[1] * tau],
                yaw_rate: 0.0,
            },
            None => self.initial,
        }
    }

    /// An upper bound of its speed, m/s.
    pub fn max_speed(&self) -> f64 {
        self.max_speed
    }

    fn push(&mut self, index: u64, sample: Sample) {
        if self.samples.is_empty() {
            self.first = index;
        }
        self.samples.push_back(sample);
    }

    /// Drops the steps that end before `t`.
    fn prune(&mut self, t: f64) {
        while self.samples.len() > 1 && ((self.first + 1) as f64) * self.step < t {
            self.samples.pop_front();
            self.first += 1;
        }
    }
}

/// How a driven agent moves, with its running state.
#[derive(Clone, Debug)]
enum Mode {
    Idm {
        path: Path,
        /// Arc length, unwrapped on a lap.
        s: f64,
        v: f64,
        /// Stops as (arc length within the lap, duration), by arc length.
        stops: Vec<(f64, f64)>,
        /// Stops at or before this unwrapped arc length have been served.
        served: f64,
        /// Standing at a stop until then.
        wait_until: Option<f64>,
        /// Lights governing the path: (arc length within the lap, light index).
        lights: Vec<(f64, usize)>,
    },
    Social {
        route: Vec<Vec2>,
        looping: bool,
        /// Stop duration at each waypoint.
        stop_at: Vec<f64>,
        /// Index of the waypoint walked to.
        target: usize,
        p: Vec2,
        v: Vec2,
        heading: f64,
        wait_until: Option<f64>,
        /// An open route walked to its end.
        done: bool,
    },
}

/// One agent the engine moves.
#[derive(Clone, Debug)]
struct Driver {
    /// Index into the scene's objects.
    object: usize,
    /// When it may start moving (infinite while a trigger has not fired).
    start_time: f64,
    /// An `EgoWithin` trigger not yet fired, metres.
    trigger_within: Option<f64>,
    /// Where it starts.
    start_point: Vec2,
    /// Desired speed per segment, m/s.
    speeds: Vec<f64>,
    half_length: f64,
    half_width: f64,
    radius: f64,
    mode: Mode,
}

/// A body as the engine sees it at the start of a step.
#[derive(Clone, Copy, Debug)]
struct Body {
    /// Index into the scene's objects (`usize::MAX` for the ego).
    object: usize,
    state: BodyState,
    shape: BodyShape,
}

/// The moving bodies of one step and the grid that finds those near a point.
struct Neighbours<'a> {
    bodies: &'a [Body],
    grid: NeighbourGrid,
    /// The largest `radius_bound` of the bodies, metres: a query reaches this much
    /// farther than the planner's own distance, since its tests add each body's bound.
    largest_radius_bound: f64,
}

impl<'a> Neighbours<'a> {
    fn new(bodies: &'a [Body], idm: &IdmConfig, social: &SocialConfig) -> Self {
        let largest_radius_bound = bodies
            .iter()
            .map(|b| b.shape.radius_bound())
            .fold(0.0, f64::max);
        // One cell per IDM lookahead: a driver's query then spans at most 3 × 3 cells.
        let cell = idm.lookahead.max(social.cutoff) + largest_radius_bound;
        Neighbours {
            bodies,
            grid: NeighbourGrid::new(bodies.iter().map(|b| b.state.pose.translation()), cell),
            largest_radius_bound,
        }
    }
}

/// The behaviour engine of a scene.
#[derive(Clone, Debug)]
pub struct Traffic {
    step: f64,
    idm: IdmConfig,
    social: SocialConfig,
    lights: Vec<TrafficLight>,
    drivers: Vec<Driver>,
    /// Index of the next step to compute.
    next: u64,
}

/// The desired speed of each segment of a profile (missing entries 0).
fn segment_speeds(profile: &SpeedProfile, segments: usize) -> Vec<f64> {
    let clean = |v: f64| if v.is_finite() && v > 0.0 { v } else { 0.0 };
    match profile {
        SpeedProfile::Constant(v) => vec![clean(*v); segments.max(1)],
        SpeedProfile::PerSegment(list) => (0..segments.max(1))
            .map(|i| list.get(i).copied().map_or(0.0, clean))
            .collect(),
    }
}

/// Half length and half width of an outline (a disc's radius for both).
fn half_extents(shape: &BodyShape) -> (f64, f64) {
    match *shape {
        BodyShape::Box {
            half_length,
            half_width,
        } => (half_length, half_width),
        BodyShape::Disc { radius } => (radius, radius),
    }
}

/// The first time, in steps of `step` up to `until`, at which the ego's reference point
/// is within `distance` of `point`.
pub fn ego_arrival(
    ego: &Trajectory,
    point: Vec2,
    distance: f64,
    step: f64,
    until: f64,
) -> Option<f64> {
    let steps = (until / step).ceil().max(0.0) as u64;
    (0..=steps).map(|k| k as f64 * step).find(|&t| {
        let p = ego.state_at(t).pose;
        (p.x - point[0]).hypot(p.y - point[1]) <= distance
    })
}

/// The start of an agent's route after `route_offset` metres, and its heading there.
pub fn start_pose(agent: &Agent) -> Pose2 {
    let path = Path::new(&agent.route, agent.looping);
    let (p, d) = path.at(agent.route_offset);
    Pose2::new(p[0], p[1], d[1].atan2(d[0]))
}

impl Traffic {
    /// An engine with no driven agent.
    pub fn new(config: &BehaviourConfig, lights: &[TrafficLight]) -> Traffic {
        Traffic {
            step: config.step(),
            idm: config.idm.clone(),
            social: config.social.clone(),
            lights: lights.to_vec(),
            drivers: Vec::new(),
            next: 0,
        }
    }

    /// True when no agent is driven by the engine.
    pub fn is_empty(&self) -> bool {
        self.drivers.is_empty()
    }

    /// Takes over the motion of `agent` (behaviour `Idm` or `Social`), the scene object
    /// at `object` with outline `shape`; returns its timeline, or `None` for a scripted
    /// agent.
    pub fn add(&mut self, agent: &Agent, object: usize, shape: &BodyShape) -> Option<Timeline> {
        let path = Path::new(&agent.route, agent.looping);
        let speeds = segment_speeds(&agent.speed, path.segment_count());
        let max_desired = speeds.iter().copied().fold(0.0, f64::max);
        let (half_length, half_width) = half_extents(shape);
        let start = start_pose(agent);
        let initial = BodyState {
            pose: start,
            velocity: [0.0, 0.0],
            yaw_rate: 0.0,
        };
        let (start_time, trigger_within) = match agent.trigger {
            Some(Trigger::EgoWithin(d)) => (f64::INFINITY, Some(d)),
            Some(Trigger::At(t)) => (agent.start_time.max(t), None),
            None => (agent.start_time, None),
        };
        let mut stop_at = vec![0.0; agent.route.len()];
        for stop in &agent.stops {
            if let Some(total) = stop_at.get_mut(stop.waypoint)
                && stop.duration.is_finite()
                && stop.duration > 0.0
            {
                *total += stop.duration;
            }
        }
        let (mode, max_speed) = match agent.behaviour {
            Behaviour::Scripted => return None,
            Behaviour::Idm => {
                let mut stops: Vec<(f64, f64)> = stop_at
                    .iter()
                    .enumerate()
                    .filter(|&(_, &d)| d > 0.0)
                    .map(|(i, &d)| (path.wrap(path.waypoint_s(i)), d))
                    .collect();
                stops.sort_by(|a, b| a.0.total_cmp(&b.0));
                let mut lights = Vec::new();
                for (index, light) in self.lights.iter().enumerate() {
                    for s in path.passes(light.position, light.reach) {
                        lights.push((s, index));
                    }
                }
                lights.sort_by(|a, b| a.0.total_cmp(&b.0));
                let s = if path.is_looping() {
                    agent.route_offset
                } else {
                    path.wrap(agent.route_offset)
                };
                (
                    Mode::Idm {
                        served: s - 1e-9,
                        s,
                        v: 0.0,
                        stops,
                        wait_until: None,
                        lights,
                        path: path.clone(),
                    },
                    max_desired,
                )
            }
            Behaviour::Social => {
                let count = agent.route.len().max(1);
                let segment = path.segment_at(agent.route_offset);
                let target = if path.is_looping() {
                    (segment + 1) % count
                } else {
                    (segment + 1).min(count - 1)
                };
                (
                    Mode::Social {
                        route: agent.route.clone(),
                        looping: agent.looping,
                        stop_at,
                        target,
                        p: start.translation(),
                        v: [0.0, 0.0],
                        heading: start.yaw,
                        wait_until: None,
                        done: false,
                    },
                    max_desired * self.social.max_speed_factor.max(1.0),
                )
            }
        };
        let timeline = Timeline {
            step: self.step,
            first: 0,
            samples: VecDeque::new(),
            path: matches!(mode, Mode::Idm { .. }).then_some(path),
            initial,
            max_speed,
        };
        self.drivers.push(Driver {
            object,
            start_time,
            trigger_within,
            start_point: start.translation(),
            speeds,
            half_length,
            half_width,
            radius: shape.bounding_radius(),
            mode,
        });
        Some(timeline)
    }

    /// Computes every step that starts at or before `until`, writing them into the
    /// driven objects' timelines, and forgets steps older than a couple of seconds.
    pub fn advance_to(
        &mut self,
        until: f64,
        objects: &mut [SceneObject],
        ego: &Trajectory,
        ego_shape: &BodyShape,
    ) {
        if self.drivers.is_empty() {
            return;
        }
        while (self.next as f64) * self.step <= until {
            let time = self.next as f64 * self.step;
            let bodies = self.bodies(time, objects, ego, ego_shape);
            let scene = Neighbours::new(&bodies, &self.idm, &self.social);
            let mut near = Vec::new();
            let samples: Vec<Sample> = (0..self.drivers.len())
                .map(|i| self.plan(i, time, &scene, &mut near))
                .collect();
            for (driver, sample) in self.drivers.iter_mut().zip(samples) {
                driver.integrate(sample, self.step);
                if let Some(object) = objects.get_mut(driver.object)
                    && let Some(timeline) = object.timeline_mut()
                {
                    timeline.push(self.next, sample);
                }
            }
            self.next += 1;
        }
        for driver in &self.drivers {
            if let Some(timeline) = objects
                .get_mut(driver.object)
                .and_then(SceneObject::timeline_mut)
            {
                timeline.prune(until - KEEP);
            }
        }
    }

    /// Every moving body at `time`: the driven ones from the engine's state, the others
    /// from their motions, and the ego.
    fn bodies(
        &self,
        time: f64,
        objects: &[SceneObject],
        ego: &Trajectory,
        ego_shape: &BodyShape,
    ) -> Vec<Body> {
        let mut bodies: Vec<Body> = objects
            .iter()
            .enumerate()
            .filter(|(_, object)| !object.is_parked())
            .map(|(index, object)| Body {
                object: index,
                state: object.state_at(time),
                shape: object.shape,
            })
            .collect();
        // Object index → body index (bodies are in object order, parked ones left out).
        let mut body_of = vec![usize::MAX; objects.len()];
        for (index, body) in bodies.iter().enumerate() {
            if let Some(slot) = body_of.get_mut(body.object) {
                *slot = index;
            }
        }
        for driver in &self.drivers {
            if let Some(body) = body_of
                .get(driver.object)
                .and_then(|&index| bodies.get_mut(index))
            {
                body.state = driver.state();
            }
        }
        bodies.push(Body {
            object: usize::MAX,
            state: ego.state_at(time),
            shape: *ego_shape,
        });
        bodies
    }

    /// The step of driver `index` starting at `time`.
    fn plan(
        &mut self,
        index: usize,
        time: f64,
        scene: &Neighbours<'_>,
        near: &mut Vec<usize>,
    ) -> Sample {
        let ego = scene.bodies.last().map(|b| b.state.pose.translation());
        let step = self.step;
        let Some(driver) = self.drivers.get_mut(index) else {
            return NO_DRIVER;
        };
        if let (Some(distance), Some(ego)) = (driver.trigger_within, ego)
            && (ego[0] - driver.start_point[0]).hypot(ego[1] - driver.start_point[1]) <= distance
        {
            driver.trigger_within = None;
            driver.start_time = time;
        }
        let started = time >= driver.start_time;
        let idm = matches!(driver.mode, Mode::Idm { .. });
        if !started {
            return match &driver.mode {
                Mode::Idm { s, .. } => Sample::Path {
                    s: *s,
                    v: 0.0,
                    a: 0.0,
                },
                Mode::Social { p, heading, .. } => Sample::Free {
                    p: *p,
                    v: [0.0, 0.0],
                    a: [0.0, 0.0],
                    heading: *heading,
                },
            };
        }
        if idm {
            self.plan_idm(index, time, scene, near, step)
        } else {
            self.plan_social(index, time, scene, near)
        }
    }

    fn plan_idm(
        &mut self,
        index: usize,
        time: f64,
        scene: &Neighbours<'_>,
        near: &mut Vec<usize>,
        step: f64,
    ) -> Sample {
        let config = self.idm.clone();
        let lights = &self.lights;
        let Some(driver) = self.drivers.get_mut(index) else {
            return NO_DRIVER;
        };
        let (half_length, half_width) = (driver.half_length, driver.half_width);
        let object = driver.object;
        let desired = driver.speeds.get(match &driver.mode {
            Mode::Idm { path, s, .. } => path.segment_at(*s),
            Mode::Social { .. } => 0,
        });
        let desired = desired.copied().unwrap_or(0.0);
        let max_speed = driver.speeds.iter().copied().fold(0.0, f64::max);
        let Mode::Idm {
            path,
            s,
            v,
            stops,
            served,
            wait_until,
            lights: crossings,
        } = &mut driver.mode
        else {
            return NO_DRIVER;
        };
        // Standing at a stop.
        if let Some(until) = *wait_until {
            if time < until {
                return Sample::Path {
                    s: *s,
                    v: 0.0,
                    a: 0.0,
                };
            }
            *wait_until = None;
        }
        let length = path.length();
        let lap_start = |x: f64| {
            if path.is_looping() && length > 0.0 {
                (x / length).floor() * length
            } else {
                0.0
            }
        };
        // The next stop not yet served, unwrapped.
        let next_stop = {
            let base = lap_start(*served);
            let laps: &[f64] = if path.is_looping() {
                &[0.0, 1.0]
            } else {
                &[0.0]
            };
            laps.iter()
                .flat_map(|&lap| {
                    stops
                        .iter()
                        .map(move |&(at, d)| (base + lap * length + at, d))
                })
                .find(|&(at, _)| at > *served)
        };
        if let Some((at, duration)) = next_stop
            && at - *s < ARRIVED
            && *v < 0.1
        {
            *served = at;
            *wait_until = Some(time + duration);
            return Sample::Path {
                s: *s,
                v: 0.0,
                a: 0.0,
            };
        }
        let mut obstacles: Vec<Leader> = Vec::new();
        if let Some((at, _)) = next_stop
            && at - *s <= config.lookahead
        {
            obstacles.push(Leader {
                gap: at - *s + config.min_gap,
                speed: 0.0,
            });
        }
        if !path.is_looping() && length - *s <= config.lookahead {
            obstacles.push(Leader {
                gap: length - *s + config.min_gap,
                speed: 0.0,
            });
        }
        for &(at, light) in crossings.iter() {
            let Some(light) = lights.get(light) else {
                continue;
            };
            let phase = light.phase_at(time);
            if phase == LightPhase::Green {
                continue;
            }
            let base = lap_start(*s);
            let laps: &[f64] = if path.is_looping() {
                &[0.0, 1.0]
            } else {
                &[0.0]
            };
            for &lap in laps {
                let line = base + lap * length + at;
                let line_gap = line - (*s + half_length);
                // A driver that crept a little over the line while braking still holds.
                if line_gap < -LINE_TOLERANCE || line_gap > config.lookahead {
                    continue;
                }
                let can_stop = line_gap > *v * *v / (2.0 * config.comfortable_deceleration);
                if phase == LightPhase::Red || can_stop {
                    obstacles.push(Leader {
                        gap: line_gap + config.min_gap,
                        speed: 0.0,
                    });
                }
            }
        }
        let position = path.at(*s);
        scene.grid.near(
            position.0,
            config.lookahead + scene.largest_radius_bound + half_length,
            near,
        );
        for body in near.iter().filter_map(|&i| scene.bodies.get(i)) {
            if body.object == object {
                continue;
            }
            let p = body.state.pose.translation();
            // Most bodies are far: a cheap bound first, then the exact test as before.
            let reach_bound = config.lookahead + body.shape.radius_bound() + half_length;
            if surely_beyond(p, position.0, reach_bound) {
                continue;
            }
            let reach = config.lookahead + body.shape.bounding_radius() + half_length;
            if (p[0] - position.0[0]).hypot(p[1] - position.0[1]) > reach {
                continue;
            }
            // The body's half extents across and along the path, at its heading.
            let (bl, bw) = half_extents(&body.shape);
            let relative = body.state.pose.yaw - position.1[1].atan2(position.1[0]);
            let (sin, cos) = relative.sin_cos();
            let across = (bl * sin).abs() + (bw * cos).abs();
            let along = (bl * cos).abs() + (bw * sin).abs();
            if let Some(ahead) = path.ahead(
                *s,
                config.lookahead + half_length + along,
                p,
                half_width + across + LATERAL_MARGIN,
            ) {
                let velocity = body.state.velocity;
                let speed =
                    (velocity[0] * ahead.direction[0] + velocity[1] * ahead.direction[1]).max(0.0);
                obstacles.push(Leader {
                    gap: ahead.distance - half_length - along,
                    speed,
                });
            }
        }
        let mut a = idm_acceleration(&config, *v, desired, None);
        for leader in obstacles {
            a = a.min(idm_acceleration(&config, *v, desired, Some(leader)));
        }
        // Never beyond the profile's largest speed.
        a = a.min((max_speed - *v) / step);
        Sample::Path { s: *s, v: *v, a }
    }

    fn plan_social(
        &mut self,
        index: usize,
        time: f64,
        scene: &Neighbours<'_>,
        near: &mut Vec<usize>,
    ) -> Sample {
        let config = self.social.clone();
        let Some(driver) = self.drivers.get_mut(index) else {
            return NO_DRIVER;
        };
        let object = driver.object;
        let radius = driver.radius;
        let speeds = driver.speeds.clone();
        let Mode::Social {
            route,
            looping,
            stop_at,
            target,
            p,
            v,
            heading,
            wait_until,
            done,
        } = &mut driver.mode
        else {
            return NO_DRIVER;
        };
        let hold = |p: Vec2, heading: f64| Sample::Free {
            p,
            v: [0.0, 0.0],
            a: [0.0, 0.0],
            heading,
        };
        if let Some(until) = *wait_until {
            if time < until {
                return hold(*p, *heading);
            }
            *wait_until = None;
            advance_target(target, *looping, route.len(), done);
        }
        let count = route.len();
        if !*done
            && let Some(goal) = route.get(*target).copied()
            && (goal[0] - p[0]).hypot(goal[1] - p[1]) < ARRIVED
        {
            let stop = stop_at.get(*target).copied().unwrap_or(0.0);
            if stop > 0.0 {
                *wait_until = Some(time + stop);
                *v = [0.0, 0.0];
                return hold(*p, *heading);
            }
            advance_target(target, *looping, count, done);
        }
        let desired_velocity = match route.get(*target) {
            Some(goal) if !*done => {
                let segment = if *target == 0 {
                    count.saturating_sub(1)
                } else {
                    *target - 1
                };
                let speed = speeds.get(segment).copied().unwrap_or(0.0);
                unit([goal[0] - p[0], goal[1] - p[1]])
                    .map_or([0.0, 0.0], |e| [speed * e[0], speed * e[1]])
            }
            _ => [0.0, 0.0],
        };
        let mut neighbours = Vec::new();
        scene
            .grid
            .near(*p, config.cutoff + scene.largest_radius_bound, near);
        for body in near.iter().filter_map(|&i| scene.bodies.get(i)) {
            if body.object == object {
                continue;
            }
            // The outline is within `radius_bound` of the centre: far bodies skip the exact
            // nearest point.
            let centre = body.state.pose.translation();
            if surely_beyond(centre, *p, config.cutoff + body.shape.radius_bound()) {
                continue;
            }
            let nearest = nearest_point(&body.shape, &body.state.pose, *p);
            let distance = (p[0] - nearest[0]).hypot(p[1] - nearest[1]);
            if distance <= config.cutoff {
                neighbours.push(Neighbour { nearest, distance });
            }
        }
        let force = social_force(&config, *p, *v, radius, desired_velocity, &neighbours);
        let max_speed =
            speeds.iter().copied().fold(0.0, f64::max) * config.max_speed_factor.max(1.0);
        Sample::Free {
            p: *p,
            v: *v,
            a: limit_acceleration(*v, force, max_speed, self.step),
            heading: *heading,
        }
    }
}

/// Caps the acceleration so that the speed after a step stays within `max_speed`.
fn limit_acceleration(v: Vec2, a: Vec2, max_speed: f64, step: f64) -> Vec2 {
    let next = [v[0] + a[0] * step, v[1] + a[1] * step];
    let speed = next[0].hypot(next[1]);
    if speed <= max_speed || speed <= 0.0 {
        return a;
    }
    let k = max_speed / speed;
    [(next[0] * k - v[0]) / step, (next[1] * k - v[1]) / step]
}

fn advance_target(target: &mut usize, looping: bool, count: usize, done: &mut bool) {
    if *target + 1 < count {
        *target += 1;
    } else if looping {
        *target = 0;
    } else {
        *done = true;
    }
}

/// Whether `a` and `b` are certainly more than `distance` apart: squared lengths, no
/// square root, and a margin (1 µm, plus 1e-9 relative) far above the rounding of the exact
/// tests it precedes, so that a body it skips is one those tests would have skipped too
/// (results stay bit for bit the same).
fn surely_beyond(a: Vec2, b: Vec2, distance: f64) -> bool {
    let dx = a[0] - b[0];
    let dy = a[1] - b[1];
    let d = distance * (1.0 + 1e-9) + 1e-6;
    d > 0.0 && dx * dx + dy * dy > d * d
}

/// The point of a body's outline nearest `point` (`point` itself when inside).
fn nearest_point(shape: &BodyShape, world_from_body: &Pose2, point: Vec2) -> Vec2 {
    let (s, c) = world_from_body.yaw.sin_cos();
    let d = [point[0] - world_from_body.x, point[1] - world_from_body.y];
    let local = [c * d[0] + s * d[1], -s * d[0] + c * d[1]];
    let nearest_local = match *shape {
        BodyShape::Disc { radius } => {
            let r = local[0].hypot(local[1]);
            if r <= radius || r <= 0.0 {
                local
            } else {
                [local[0] * radius / r, local[1] * radius / r]
            }
        }
        BodyShape::Box {
            half_length,
            half_width,
        } => [
            local[0].clamp(-half_length, half_length),
            local[1].clamp(-half_width, half_width),
        ],
    };
    [
        world_from_body.x + c * nearest_local[0] - s * nearest_local[1],
        world_from_body.y + s * nearest_local[0] + c * nearest_local[1],
    ]
}

impl Driver {
    /// Its state at the start of the step being planned.
    fn state(&self) -> BodyState {
        match &self.mode {
            Mode::Idm { path, s, v, .. } => {
                let (p, d) = path.at(*s);
                BodyState {
                    pose: Pose2::new(p[0], p[1], d[1].atan2(d[0])),
                    velocity: [v * d[0], v * d[1]],
                    yaw_rate: 0.0,
                }
            }
            Mode::Social { p, v, heading, .. } => BodyState {
                pose: Pose2::new(p[0], p[1], *heading),
                velocity: *v,
                yaw_rate: 0.0,
            },
        }
    }

    /// Moves the state to the end of a step planned as `sample`.
    fn integrate(&mut self, sample: Sample, step: f64) {
        match (&mut self.mode, sample) {
            (Mode::Idm { s, v, .. }, Sample::Path { s: s0, v: v0, a }) => {
                if a < 0.0 && v0 + a * step < 0.0 {
                    *s = s0 + v0 * v0 / (2.0 * -a);
                    *v = 0.0;
                } else {
                    *s = s0 + v0 * step + 0.5 * a * step * step;
                    *v = (v0 + a * step).max(0.0);
                }
            }
            (
                Mode::Social { p, v, heading, .. },
                Sample::Free {
                    p: p0, v: v0, a, ..
                },
            ) => {
                *p = [
                    p0[0] + v0[0] * step + 0.5 * a[0] * step * step,
                    p0[1] + v0[1] * step + 0.5 * a[1] * step * step,
                ];
                *v = [v0[0] + a[0] * step, v0[1] + a[1] * step];
                if v[0].hypot(v[1]) > 0.1 {
                    *heading = v[1].atan2(v[0]);
                }
            }
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// The cull as the social planner uses it never skips a body the exact test keeps:
    /// whenever it says "beyond", the nearest point of the outline is beyond the cutoff,
    /// for discs (where the bound is tight) and boxes, far from the origin (large
    /// coordinates, larger rounding) and within rounding of the boundary.
    #[test]
    fn the_cull_only_skips_what_the_exact_test_skips() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let cutoff = 5.0;
        let (mut skipped, mut kept) = (0, 0);
        for k in 0..400_000 {
            let shape = if k % 2 == 0 {
                BodyShape::Disc {
                    radius: rng.random_range(0.1..1.0),
                }
            } else {
                BodyShape::Box {
                    half_length: rng.random_range(0.2..2.5),
                    half_width: rng.random_range(0.2..1.0),
                }
            };
            let pose = Pose2 {
                x: rng.random_range(-3e3..3e3),
                y: rng.random_range(-3e3..3e3),
                yaw: rng.random_range(-3.2..3.2),
            };
            let bound = cutoff + shape.radius_bound();
            let angle: f64 = rng.random_range(0.0..std::f64::consts::TAU);
            // Points at the bound, within rounding of it, or a little beyond.
            let r = bound * (1.0 + rng.random_range(-1e-9..1e-9)) + rng.random_range(0.0..2e-6);
            let p = [pose.x + r * angle.cos(), pose.y + r * angle.sin()];
            if surely_beyond(pose.translation(), p, bound) {
                skipped += 1;
                let nearest = nearest_point(&shape, &pose, p);
                let distance = (p[0] - nearest[0]).hypot(p[1] - nearest[1]);
                assert!(distance > cutoff, "{shape:?} {pose:?} {p:?}: {distance}");
            } else {
                kept += 1;
            }
        }
        assert!(
            skipped > 10_000 && kept > 10_000,
            "{skipped} skipped, {kept} kept"
        );
        assert!(surely_beyond([0.0, 0.0], [10.0, 0.0], 9.9));
        assert!(!surely_beyond([0.0, 0.0], [10.0, 0.0], 10.0));
        assert!(!surely_beyond([0.0, 0.0], [0.0, 0.0], 0.0));
    }
}
