//! Motion of agents and the ego over time: routes (waypoint polylines) driven with a
//! speed profile, stops and looping.
//!
//! A [`Trajectory`] turns a [`Motion`] into a piecewise timeline, computed once:
//!
//! - before `start_time` the body waits at the first waypoint, facing along the first
//!   segment, with zero velocity;
//! - one *lap* is then, for every waypoint in order: its stop (if any), then the segment
//!   that leaves it, driven at the segment's speed. A looping route whose last waypoint
//!   differs from its first gets a closing segment, last → first, as its last segment;
//! - a looping route drives its lap again and again (its stops included, so a stop at
//!   waypoint 0 happens at the start of every lap);
//! - a non-looping route ends at its last waypoint, where the body stays for good with
//!   zero velocity;
//! - a segment of speed 0 (or negative, or NaN: only validated motions are expected, but
//!   nothing panics) stops the body for good at the start of that segment.
//!
//! Positions stay exactly on the polyline. Heading is the direction of the current
//! segment; the body turns instantly at a waypoint *on arrival*, so while it stands at a
//! stop it already faces the segment it will leave along, and at the end of a non-looping
//! route it keeps the heading of the last segment. The yaw rate is therefore always zero.
//! Zero-length segments take no time and borrow the heading of the next segment that has
//! a length (or the previous one at the end of the route).
//!
//! [`Trajectory::state_at`] is a binary search over the precomputed phase start times:
//! cheap enough to be called for every beam and every agent.
//! [`Trajectory::state_at_hinted`] skips the search when the phase is the previous call's.

use crate::geometry::{Pose2, Vec2};
use crate::scenario::{Motion, SpeedProfile};

/// The state of a moving body at one instant.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BodyState {
    /// `world_from_body`.
    pub pose: Pose2,
    /// World-frame velocity, m/s.
    pub velocity: Vec2,
    /// Yaw rate, rad/s.
    pub yaw_rate: f64,
}

impl BodyState {
    /// Speed over ground, m/s.
    pub fn speed(&self) -> f64 {
        self.velocity[0].hypot(self.velocity[1])
    }
}

/// One piece of the lap timeline.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    /// Standing still at `at`, facing `heading`.
    Hold {
        /// Where, metres.
        at: Vec2,
        /// Facing, radians.
        heading: f64,
    },
    /// Driving from `from` to `to` (a segment with a length) at `speed` m/s.
    Drive {
        /// Segment start, metres.
        from: Vec2,
        /// Segment end, metres.
        to: Vec2,
        /// Unit direction `from → to`.
        direction: Vec2,
        /// Speed, m/s (> 0).
        speed: f64,
        /// Time to drive the segment, s (> 0).
        duration: f64,
        /// Direction of the segment, radians.
        heading: f64,
    },
}

/// A body's motion as a function of time, precomputed from its [`Motion`].
#[derive(Clone, Debug)]
pub struct Trajectory {
    /// Time at which the lap timeline starts, s.
    start_time: f64,
    /// Phases of one lap, in order.
    phases: Vec<Phase>,
    /// Start of each phase, seconds after `start_time` (non-decreasing; same length as `phases`).
    phase_starts: Vec<f64>,
    /// Duration of the lap, seconds (the time at which `rest` begins, after `start_time`).
    lap_duration: f64,
    /// True when the lap repeats for ever (looping route, every speed positive, lap of
    /// positive duration).
    repeats: bool,
    /// Where the body waits before `start_time`, facing the first segment.
    initial: Hold,
    /// Where the body stands for good once the lap is over (non-repeating only).
    rest: Hold,
    /// Length of one lap's path, metres (up to where the body comes to rest, if it does).
    length: f64,
    /// Largest speed reached, m/s.
    max_speed: f64,
}

/// A standing pose.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Hold {
    at: Vec2,
    heading: f64,
}

impl Hold {
    fn state(self) -> BodyState {
        BodyState {
            pose: Pose2::new(self.at[0], self.at[1], self.heading),
            velocity: [0.0, 0.0],
            yaw_rate: 0.0,
        }
    }
}

/// A route segment as the lap builder sees it.
struct Segment {
    from: Vec2,
    to: Vec2,
    length: f64,
    /// Heading of the segment, or of the nearest following (else preceding) segment with a
    /// length when this one has none.
    heading: f64,
    speed: f64,
}

impl Trajectory {
    /// Precomputes the trajectory of a motion. Meant for validated motions; anything else
    /// still gives a trajectory (a route with no point stands at the origin, a missing
    /// per-segment speed counts as 0, a non-finite or negative speed as 0).
    pub fn new(motion: &Motion) -> Trajectory {
        let segments = segments_of(motion);
        let first_point = motion.route.first().copied().unwrap_or([0.0, 0.0]);
        let first_heading = segments.first().map_or(0.0, |s| s.heading);
        let initial = Hold {
            at: first_point,
            heading: first_heading,
        };

        // Total stop duration at each waypoint (several stops at one waypoint add up).
        let mut stop_at = vec![0.0; motion.route.len()];
        for stop in &motion.stops {
            if let Some(total) = stop_at.get_mut(stop.waypoint)
                && stop.duration.is_finite()
                && stop.duration > 0.0
            {
                *total += stop.duration;
            }
        }

        let mut phases = Vec::with_capacity(2 * segments.len() + 1);
        let mut phase_starts = Vec::with_capacity(2 * segments.len() + 1);
        let mut clock = 0.0;
        let mut length = 0.0;
        let mut max_speed: f64 = 0.0;
        let mut rest = None;
        for (index, segment) in segments.iter().enumerate() {
            let stop = stop_at.get(index).copied().unwrap_or(0.0);
            if stop > 0.0 {
                phases.push(Phase::Hold {
                    at: segment.from,
                    heading: segment.heading,
                });
                phase_starts.push(clock);
                clock += stop;
            }
            if segment.length <= 0.0 {
                continue;
            }
            if segment.speed <= 0.0 {
                rest = Some(Hold {
                    at: segment.from,
                    heading: segment.heading,
                });
                break;
            }
            let duration = segment.length / segment.speed;
            phases.push(Phase::Drive {
                from: segment.from,
                to: segment.to,
                direction: [
                    (segment.to[0] - segment.from[0]) / segment.length,
                    (segment.to[1] - segment.from[1]) / segment.length,
                ],
                speed: segment.speed,
                duration,
                heading: segment.heading,
            });
            phase_starts.push(clock);
            clock += duration;
            length += segment.length;
            max_speed = max_speed.max(segment.speed);
        }

        let last_point = motion.route.last().copied().unwrap_or(first_point);
        let last_heading = segments.last().map_or(first_heading, |s| s.heading);
        let closes = motion.looping && motion.route.len() >= 2 && last_point != first_point;
        if rest.is_none() && !motion.looping {
            // The stop at the last waypoint of a non-looping route is part of its final
            // rest: it stands there for good anyway.
            rest = Some(Hold {
                at: last_point,
                heading: last_heading,
            });
        } else if rest.is_none() && !closes {
            // Looping with last == first: the stop at the last waypoint comes before the
            // stop at waypoint 0 of the next lap.
            let stop = stop_at.last().copied().unwrap_or(0.0);
            if stop > 0.0 && motion.route.len() >= 2 {
                phases.push(Phase::Hold {
                    at: last_point,
                    heading: first_heading,
                });
                phase_starts.push(clock);
                clock += stop;
            }
        }
        let repeats = rest.is_none() && clock > 0.0 && clock.is_finite();
        let rest = rest.unwrap_or(initial);
        Trajectory {
            start_time: motion.start_time,
            phases,
            phase_starts,
            lap_duration: clock,
            repeats,
            initial,
            rest,
            length,
            max_speed,
        }
    }

    /// Where the body is at simulated time `t` (seconds).
    pub fn state_at(&self, t: f64) -> BodyState {
        let mut hint = usize::MAX;
        self.state_at_hinted(t, &mut hint)
    }

    /// [`Trajectory::state_at`], the same bit for bit, for callers that ask about many
    /// nearby times (every beam of a scan): `hint` holds the phase the previous call found
    /// (any value at first), which is tried before searching, and is updated.
    pub fn state_at_hinted(&self, t: f64, hint: &mut usize) -> BodyState {
        let since_start = t - self.start_time;
        if since_start.is_nan() || since_start < 0.0 {
            return self.initial.state();
        }
        let lap_time = if self.repeats {
            since_start.rem_euclid(self.lap_duration)
        } else if since_start >= self.lap_duration {
            return self.rest.state();
        } else {
            since_start
        };
        // The phase is the last one starting at or before `lap_time`.
        let hinted = self
            .phase_starts
            .get(*hint)
            .is_some_and(|&start| start <= lap_time)
            && self
                .phase_starts
                .get(hint.wrapping_add(1))
                .is_none_or(|&next| next > lap_time);
        let index = if hinted {
            *hint
        } else {
            self.phase_starts
                .partition_point(|&start| start <= lap_time)
                .saturating_sub(1)
        };
        *hint = index;
        let (Some(phase), Some(&phase_start)) =
            (self.phases.get(index), self.phase_starts.get(index))
        else {
            return self.rest.state();
        };
        match *phase {
            Phase::Hold { at, heading } => Hold { at, heading }.state(),
            Phase::Drive {
                from,
                to,
                direction,
                speed,
                duration,
                heading,
            } => {
                let fraction = ((lap_time - phase_start) / duration).clamp(0.0, 1.0);
                BodyState {
                    pose: Pose2::new(
                        from[0] + (to[0] - from[0]) * fraction,
                        from[1] + (to[1] - from[1]) * fraction,
                        heading,
                    ),
                    velocity: [direction[0] * speed, direction[1] * speed],
                    yaw_rate: 0.0,
                }
            }
        }
    }

    /// Time after which the body stands still for good, seconds; `None` when it keeps
    /// moving for ever (a looping route with every speed positive).
    pub fn end_time(&self) -> Option<f64> {
        (!self.repeats).then_some(self.start_time + self.lap_duration.max(0.0))
    }

    /// Duration of one lap of a looping route, seconds; `None` when the route does not
    /// repeat.
    pub fn period(&self) -> Option<f64> {
        self.repeats.then_some(self.lap_duration)
    }

    /// Time at which the body starts moving, seconds.
    pub fn start_time(&self) -> f64 {
        self.start_time
    }

    /// Length of the path of one lap, metres (up to where the body comes to rest, if it does).
    pub fn length(&self) -> f64 {
        self.length
    }

    /// Largest speed the body reaches, m/s (bounds how far it can move in a given time).
    pub fn max_speed(&self) -> f64 {
        self.max_speed
    }
}

/// The segments of a route, the closing one of a looping route included, with their
/// speeds and headings.
fn segments_of(motion: &Motion) -> Vec<Segment> {
    let route = &motion.route;
    let mut pairs: Vec<(Vec2, Vec2)> = route.windows(2).map(|w| (w[0], w[1])).collect();
    if motion.looping
        && let (Some(&first), Some(&last)) = (route.first(), route.last())
        && route.len() >= 2
        && first != last
    {
        pairs.push((last, first));
    }
    let mut segments: Vec<Segment> = pairs
        .into_iter()
        .enumerate()
        .map(|(index, (from, to))| {
            let dx = to[0] - from[0];
            let dy = to[1] - from[1];
            let length = dx.hypot(dy);
            let length = if length.is_finite() { length } else { 0.0 };
            let speed = match &motion.speed {
                SpeedProfile::Constant(speed) => *speed,
                SpeedProfile::PerSegment(speeds) => speeds.get(index).copied().unwrap_or(0.0),
            };
            Segment {
                from,
                to,
                length,
                heading: if length > 0.0 { dy.atan2(dx) } else { f64::NAN },
                speed: if speed.is_finite() && speed > 0.0 {
                    speed
                } else {
                    0.0
                },
            }
        })
        .collect();
    // Zero-length segments face like the next segment with a length, else the previous one.
    let mut next_heading = f64::NAN;
    for segment in segments.iter_mut().rev() {
        if segment.heading.is_nan() {
            segment.heading = next_heading;
        } else {
            next_heading = segment.heading;
        }
    }
    let mut previous_heading = 0.0;
    for segment in &mut segments {
        if segment.heading.is_nan() {
            segment.heading = previous_heading;
        } else {
            previous_heading = segment.heading;
        }
    }
    segments
}
