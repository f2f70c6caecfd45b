//! A route as a path parameterised by arc length, for the behaviour models: where a body
//! is after `s` metres, which way it faces, and what lies on the path ahead of it.
//!
//! A looping route is closed back to its first waypoint when the last one differs (as in
//! [`crate::agents::Trajectory`]), and arc lengths wrap round its lap; on an open route
//! they are clamped to `[0, length]`. Segment `i` leaves waypoint `i`, so segment indices
//! are those of `SpeedProfile::PerSegment`.

use crate::geometry::Vec2;

/// A polyline parameterised by arc length.
#[derive(Clone, Debug, PartialEq)]
pub struct Path {
    /// Vertices, the closing vertex of a looping route appended.
    points: Vec<Vec2>,
    /// Arc length at each vertex (same length as `points`).
    cumulative: Vec<f64>,
    /// True for a closed lap.
    looping: bool,
}

/// What [`Path::ahead`] found on the path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ahead {
    /// Path distance from the query position to the point's projection, metres (> 0).
    pub distance: f64,
    /// Unit direction of the path there.
    pub direction: Vec2,
}

impl Path {
    /// The path of `route` (at least one point expected; an empty route is a point at the
    /// origin).
    pub fn new(route: &[Vec2], looping: bool) -> Path {
        let mut points: Vec<Vec2> = route.to_vec();
        if points.is_empty() {
            points.push([0.0, 0.0]);
        }
        if looping
            && let (Some(&first), Some(&last)) = (points.first(), points.last())
            && first != last
            && points.len() > 1
        {
            points.push(first);
        }
        let mut cumulative = Vec::with_capacity(points.len());
        let mut total = 0.0;
        cumulative.push(0.0);
        for pair in points.windows(2) {
            if let [a, b] = pair {
                total += (b[0] - a[0]).hypot(b[1] - a[1]);
            }
            cumulative.push(total);
        }
        Path {
            points,
            cumulative,
            looping,
        }
    }

    /// Length of the path (one lap of a looping route), metres.
    pub fn length(&self) -> f64 {
        self.cumulative.last().copied().unwrap_or(0.0)
    }

    /// True for a closed lap.
    pub fn is_looping(&self) -> bool {
        self.looping
    }

    /// `s` brought onto the path: modulo the lap when looping, else clamped.
    pub fn wrap(&self, s: f64) -> f64 {
        let length = self.length();
        if !(length.is_finite() && length > 0.0 && s.is_finite()) {
            return 0.0;
        }
        if self.looping {
            s.rem_euclid(length)
        } else {
            s.clamp(0.0, length)
        }
    }

    /// Number of segments (one fewer than the vertices).
    pub fn segment_count(&self) -> usize {
        self.points.len().saturating_sub(1)
    }

    /// Arc length of waypoint `index` (0 for an index past the end).
    pub fn waypoint_s(&self, index: usize) -> f64 {
        self.cumulative.get(index).copied().unwrap_or(0.0)
    }

    /// Index of the segment with a length that contains the wrapped `s` (the last such
    /// segment at the end of the path).
    pub fn segment_at(&self, s: f64) -> usize {
        let s = self.wrap(s);
        let count = self.segment_count();
        if count == 0 {
            return 0;
        }
        // First vertex whose arc length is beyond s, then the segment before it.
        let above = self.cumulative.partition_point(|&c| c <= s);
        let mut index = above.saturating_sub(1).min(count - 1);
        // At the very end, fall back to the last segment with a length.
        while index > 0 && self.segment_length(index) <= 0.0 {
            index -= 1;
        }
        index
    }

    fn segment_length(&self, index: usize) -> f64 {
        match (self.cumulative.get(index), self.cumulative.get(index + 1)) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        }
    }

    /// Unit direction of segment `index`, or of the nearest following (else preceding)
    /// segment with a length; `[1, 0]` for a path without length.
    pub fn direction(&self, index: usize) -> Vec2 {
        let count = self.segment_count();
        let candidates = (index..count).chain((0..index.min(count)).rev());
        for i in candidates {
            let length = self.segment_length(i);
            if length > 0.0
                && let (Some(a), Some(b)) = (self.points.get(i), self.points.get(i + 1))
            {
                return [(b[0] - a[0]) / length, (b[1] - a[1]) / length];
            }
        }
        [1.0, 0.0]
    }

    /// Position and unit direction at arc length `s` (wrapped).
    pub fn at(&self, s: f64) -> (Vec2, Vec2) {
        let s = self.wrap(s);
        let index = self.segment_at(s);
        let direction = self.direction(index);
        let start = self.points.get(index).copied().unwrap_or([0.0, 0.0]);
        let along = s - self.waypoint_s(index);
        (
            [
                start[0] + along * direction[0],
                start[1] + along * direction[1],
            ],
            direction,
        )
    }

    /// The first point of the path within `range` metres ahead of `s` that passes within
    /// `band` metres of `point`: the path distance to the projection of `point` and the
    /// path's direction there. Only projections strictly ahead of `s` count.
    pub fn ahead(&self, s: f64, range: f64, point: Vec2, band: f64) -> Option<Ahead> {
        let length = self.length();
        if !(length.is_finite() && length > 0.0) {
            return None;
        }
        let s = self.wrap(s);
        let count = self.segment_count();
        let mut index = self.segment_at(s);
        // Path distance from s to the start of segment `index` (negative: s is inside it).
        let mut offset = self.waypoint_s(index) - s;
        let mut visited = 0;
        while offset < range && visited <= count {
            let seg_length = self.segment_length(index);
            if seg_length > 0.0
                && let Some(a) = self.points.get(index).copied()
            {
                let u = self.direction(index);
                let rel = [point[0] - a[0], point[1] - a[1]];
                let along = (rel[0] * u[0] + rel[1] * u[1]).clamp(0.0, seg_length);
                let nearest = [a[0] + along * u[0], a[1] + along * u[1]];
                let lateral = (point[0] - nearest[0]).hypot(point[1] - nearest[1]);
                let distance = offset + along;
                if lateral <= band && distance > 0.0 && distance <= range {
                    return Some(Ahead {
                        distance,
                        direction: u,
                    });
                }
            }
            offset += seg_length;
            index += 1;
            visited += 1;
            if index >= count {
                if !self.looping {
                    break;
                }
                index = 0;
            }
        }
        None
    }

    /// Arc lengths (within one lap) where the path passes within `reach` of `point`, one
    /// per segment that does (the nearest point of that segment), in path order.
    pub fn passes(&self, point: Vec2, reach: f64) -> Vec<f64> {
        let mut found: Vec<f64> = Vec::new();
        for index in 0..self.segment_count() {
            let seg_length = self.segment_length(index);
            let Some(a) = self.points.get(index).copied() else {
                continue;
            };
            if seg_length <= 0.0 {
                continue;
            }
            let u = self.direction(index);
            let rel = [point[0] - a[0], point[1] - a[1]];
            let along = (rel[0] * u[0] + rel[1] * u[1]).clamp(0.0, seg_length);
            let nearest = [a[0] + along * u[0], a[1] + along * u[1]];
            let lateral = (point[0] - nearest[0]).hypot(point[1] - nearest[1]);
            let s = self.waypoint_s(index) + along;
            // A point near a vertex is the end of one segment and the start of the next:
            // count it once.
            if lateral <= reach && found.last().is_none_or(|&last| (s - last).abs() > 1e-6) {
                found.push(s);
            }
        }
        found
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positions_and_wrapping_on_a_square_lap() {
        let path = Path::new(&[[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]], true);
        assert_eq!(path.length(), 40.0);
        assert_eq!(path.segment_count(), 4);
        assert_eq!(path.at(5.0), ([5.0, 0.0], [1.0, 0.0]));
        assert_eq!(path.at(15.0), ([10.0, 5.0], [0.0, 1.0]));
        assert_eq!(path.at(45.0), ([5.0, 0.0], [1.0, 0.0]));
        assert_eq!(path.at(35.0).0, [0.0, 5.0]);
        assert_eq!(path.segment_at(10.0), 1);
    }

    #[test]
    fn open_paths_clamp() {
        let path = Path::new(&[[0.0, 0.0], [3.0, 4.0]], false);
        assert_eq!(path.length(), 5.0);
        assert_eq!(path.at(9.0).0, [3.0, 4.0]);
        assert_eq!(path.at(-1.0).0, [0.0, 0.0]);
    }

    #[test]
    fn ahead_finds_a_point_beside_the_path_round_a_corner() {
        let path = Path::new(&[[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]], true);
        // 0.5 m beside the second segment, 4 m up it: 8 + 4 = 12 m ahead of s = 2.
        let found = path.ahead(2.0, 30.0, [10.5, 4.0], 1.0).unwrap();
        assert!((found.distance - 12.0).abs() < 1e-12);
        assert_eq!(found.direction, [0.0, 1.0]);
        // Too far beside it, out of range, or behind: nothing.
        assert_eq!(path.ahead(2.0, 30.0, [12.0, 4.0], 1.0), None);
        assert_eq!(path.ahead(2.0, 10.0, [10.5, 4.0], 1.0), None);
        assert_eq!(path.ahead(5.0, 10.0, [1.0, 0.2], 1.0), None);
        // Behind on an open path is never ahead; on the lap it is, after wrapping.
        let found = path.ahead(38.0, 10.0, [1.0, 0.5], 0.6).unwrap();
        assert!((found.distance - 3.0).abs() < 1e-12);
    }

    #[test]
    fn passes_lists_each_crossing_once() {
        let path = Path::new(&[[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]], true);
        assert_eq!(path.passes([5.0, 1.0], 1.5), vec![5.0]);
        // The corner is the end of one segment and the start of the next.
        assert_eq!(path.passes([10.5, -0.5], 1.0), vec![10.0]);
        assert!(path.passes([5.0, 5.0], 1.0).is_empty());
    }
}
