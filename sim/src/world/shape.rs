//! Body outlines as the sensor and the physics see them, and exact ray intersections
//! with them in the body's own frame.

use crate::geometry::Vec2;
use crate::scenario::Shape;

/// A body outline in its own frame (centred, x forward), with half extents precomputed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BodyShape {
    /// A box of `2·half_length` along x by `2·half_width` along y, metres.
    Box {
        /// Half the length, metres.
        half_length: f64,
        /// Half the width, metres.
        half_width: f64,
    },
    /// A disc, metres.
    Disc {
        /// Radius, metres.
        radius: f64,
    },
}

impl BodyShape {
    /// The shape of a scenario outline.
    pub fn from_shape(shape: &Shape) -> BodyShape {
        match *shape {
            Shape::Box { length, width } => BodyShape::Box {
                half_length: 0.5 * length,
                half_width: 0.5 * width,
            },
            Shape::Circle { radius } => BodyShape::Disc { radius },
        }
    }

    /// Radius of the smallest disc centred on the body that contains it, metres.
    pub fn bounding_radius(&self) -> f64 {
        match *self {
            BodyShape::Box {
                half_length,
                half_width,
            } => half_length.hypot(half_width),
            BodyShape::Disc { radius } => radius,
        }
    }

    /// A bound of [`BodyShape::bounding_radius`] from above, cheaper to compute (twice the
    /// larger half extent of a box), metres.
    pub fn radius_bound(&self) -> f64 {
        match *self {
            BodyShape::Box {
                half_length,
                half_width,
            } => 2.0 * half_length.max(half_width),
            BodyShape::Disc { radius } => radius,
        }
    }

    /// (length, width) of the outline, metres; a disc gives its diameter twice.
    pub fn extents(&self) -> (f64, f64) {
        match *self {
            BodyShape::Box {
                half_length,
                half_width,
            } => (2.0 * half_length, 2.0 * half_width),
            BodyShape::Disc { radius } => (2.0 * radius, 2.0 * radius),
        }
    }

    /// Distance along a ray, given in the body frame (`origin_in_body`, unit
    /// `direction_in_body`), to where it enters the solid body; 0 when the origin is
    /// inside; `None` when it misses.
    pub fn ray_entry(&self, origin_in_body: Vec2, direction_in_body: Vec2) -> Option<f64> {
        match *self {
            BodyShape::Box {
                half_length,
                half_width,
            } => ray_box_entry(origin_in_body, direction_in_body, [half_length, half_width]),
            BodyShape::Disc { radius } => ray_disc_entry(origin_in_body, direction_in_body, radius),
        }
    }
}

/// Slab test of a ray against the solid box `[-h, h]` (per axis): entry distance, 0 when
/// the origin is inside, `None` on a miss.
pub fn ray_box_entry(origin: Vec2, direction: Vec2, half: Vec2) -> Option<f64> {
    let mut t_enter: f64 = 0.0;
    let mut t_exit = f64::INFINITY;
    for axis in 0..2 {
        let (o, d, h) = (origin[axis], direction[axis], half[axis]);
        if d == 0.0 {
            if o < -h || o > h {
                return None;
            }
        } else {
            let inv = 1.0 / d;
            let (t0, t1) = ((-h - o) * inv, (h - o) * inv);
            let (near, far) = if t0 <= t1 { (t0, t1) } else { (t1, t0) };
            t_enter = t_enter.max(near);
            t_exit = t_exit.min(far);
            if t_enter > t_exit {
                return None;
            }
        }
    }
    Some(t_enter)
}

/// A ray against the solid disc of `radius` centred on the origin of the frame: entry
/// distance, 0 when the origin is inside, `None` on a miss. `direction` is a unit vector.
pub fn ray_disc_entry(origin: Vec2, direction: Vec2, radius: f64) -> Option<f64> {
    let b = origin[0] * direction[0] + origin[1] * direction[1];
    let c = origin[0] * origin[0] + origin[1] * origin[1] - radius * radius;
    if c <= 0.0 {
        return Some(0.0);
    }
    if b >= 0.0 {
        return None;
    }
    let discriminant = b * b - c;
    if discriminant < 0.0 {
        return None;
    }
    Some(-b - discriminant.sqrt())
}

/// A ray against the segment `a`–`b` (all in one frame, `direction` a unit vector):
/// distance to the crossing, `None` when it misses or runs parallel.
pub fn ray_segment(origin: Vec2, direction: Vec2, a: Vec2, b: Vec2) -> Option<f64> {
    let edge = [b[0] - a[0], b[1] - a[1]];
    let denominator = direction[0] * edge[1] - direction[1] * edge[0];
    if denominator == 0.0 {
        return None;
    }
    let to_a = [a[0] - origin[0], a[1] - origin[1]];
    let t = (to_a[0] * edge[1] - to_a[1] * edge[0]) / denominator;
    let u = (to_a[0] * direction[1] - to_a[1] * direction[0]) / denominator;
    (t >= 0.0 && (0.0..=1.0).contains(&u)).then_some(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_entry_from_outside_inside_and_miss() {
        let half = [2.0, 1.0];
        assert_eq!(ray_box_entry([-5.0, 0.0], [1.0, 0.0], half), Some(3.0));
        assert_eq!(ray_box_entry([0.0, 0.0], [1.0, 0.0], half), Some(0.0));
        assert_eq!(ray_box_entry([-5.0, 1.5], [1.0, 0.0], half), None);
        assert_eq!(ray_box_entry([5.0, 0.0], [1.0, 0.0], half), None);
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let t = ray_box_entry([-3.0, -2.0], [s, s], half).unwrap();
        assert!((t - 2.0_f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn the_radius_bound_is_never_below_the_bounding_radius() {
        for (l, w) in [
            (4.5, 1.8),
            (1.0, 1.0),
            (1.0, 0.0),
            (1e-9, 3.0),
            (0.7, 0.7000001),
        ] {
            let shape = BodyShape::Box {
                half_length: l,
                half_width: w,
            };
            assert!(shape.radius_bound() >= shape.bounding_radius());
        }
        let disc = BodyShape::Disc { radius: 0.3 };
        assert_eq!(disc.radius_bound(), disc.bounding_radius());
    }

    #[test]
    fn disc_entry_matches_closed_form() {
        assert_eq!(ray_disc_entry([-5.0, 0.0], [1.0, 0.0], 1.0), Some(4.0));
        let t = ray_disc_entry([-5.0, 0.6], [1.0, 0.0], 1.0).unwrap();
        assert!((t - (5.0 - 0.8)).abs() < 1e-12);
        assert_eq!(ray_disc_entry([-5.0, 1.1], [1.0, 0.0], 1.0), None);
        assert_eq!(ray_disc_entry([5.0, 0.0], [1.0, 0.0], 1.0), None);
        assert_eq!(ray_disc_entry([0.5, 0.0], [1.0, 0.0], 1.0), Some(0.0));
    }

    #[test]
    fn segment_crossing() {
        assert_eq!(
            ray_segment([0.0, 0.0], [1.0, 0.0], [3.0, -1.0], [3.0, 1.0]),
            Some(3.0)
        );
        assert_eq!(
            ray_segment([0.0, 0.0], [1.0, 0.0], [3.0, 0.5], [3.0, 1.0]),
            None
        );
        assert_eq!(
            ray_segment([0.0, 0.0], [-1.0, 0.0], [3.0, -1.0], [3.0, 1.0]),
            None
        );
    }
}
