//! The static scene as the sensor sees it: building walls, street furniture, in one
//! parry [`Bvh`] built once, cast against with exact `f64` leaf tests.
//!
//! Leaves are wall segments (every edge of a building outline or of a box-shaped piece
//! of furniture) and discs (round furniture). A concave building is simply its edges. The
//! tree's boxes are `f32`, slightly inflated, so that rounding never rejects a true hit;
//! distances come from the `f64` leaf tests.

use std::cell::Cell;

use parry2d::bounding_volume::Aabb;
use parry2d::math::Vector;
use parry2d::partitioning::{Bvh, BvhBuildStrategy, BvhNode};

use crate::geometry::Vec2;
use crate::truth::Class;
use crate::world::shape::{ray_disc_entry, ray_segment};

/// Inflation of every leaf box, metres: covers `f32` rounding of world coordinates.
const LEAF_MARGIN: f64 = 1e-3;

/// One static body: a building or a piece of furniture.
#[derive(Clone, Debug, PartialEq)]
pub struct StaticBody {
    /// Instance id, as in the labels.
    pub instance_id: u32,
    /// Its class.
    pub class: Class,
    /// Diffuse reflectivity in (0, 1].
    pub reflectivity: f64,
    /// Its outline in the world, for display: polygon vertices, or a disc.
    pub outline: StaticOutline,
}

/// The outline of a static body in world coordinates.
#[derive(Clone, Debug, PartialEq)]
pub enum StaticOutline {
    /// A closed polygon (last vertex not repeating the first).
    Polygon(Vec<Vec2>),
    /// A disc.
    Disc {
        /// Centre, metres.
        center: Vec2,
        /// Radius, metres.
        radius: f64,
    },
}

/// One leaf of the tree.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Primitive {
    Segment { a: Vec2, b: Vec2 },
    Disc { center: Vec2, radius: f64 },
}

impl Primitive {
    fn cast(&self, origin: Vec2, direction: Vec2) -> Option<f64> {
        match *self {
            Primitive::Segment { a, b } => ray_segment(origin, direction, a, b),
            Primitive::Disc { center, radius } => ray_disc_entry(
                [origin[0] - center[0], origin[1] - center[1]],
                direction,
                radius,
            ),
        }
    }

    fn aabb(&self) -> Aabb {
        let (mins, maxs) = match *self {
            Primitive::Segment { a, b } => (
                [a[0].min(b[0]), a[1].min(b[1])],
                [a[0].max(b[0]), a[1].max(b[1])],
            ),
            Primitive::Disc { center, radius } => (
                [center[0] - radius, center[1] - radius],
                [center[0] + radius, center[1] + radius],
            ),
        };
        Aabb::new(
            Vector::new(
                (mins[0] - LEAF_MARGIN) as f32,
                (mins[1] - LEAF_MARGIN) as f32,
            ),
            Vector::new(
                (maxs[0] + LEAF_MARGIN) as f32,
                (maxs[1] + LEAF_MARGIN) as f32,
            ),
        )
    }
}

/// Where a ray met the static scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StaticHit {
    /// Distance from the ray's origin, metres.
    pub distance: f64,
    /// Index of the body hit in [`StaticScene::bodies`].
    pub body: usize,
    /// Index of the primitive hit (a wall segment or a disc), for
    /// [`StaticScene::cast_primitive`].
    pub primitive: usize,
}

/// Static bodies and the tree over their primitives.
#[derive(Clone, Debug)]
pub struct StaticScene {
    bodies: Vec<StaticBody>,
    primitives: Vec<Primitive>,
    /// Body index of each primitive.
    owners: Vec<usize>,
    bvh: Bvh,
}

/// A ray prepared for box tests in the tree's `f32` coordinates.
#[derive(Clone, Copy)]
struct TreeRay {
    origin: [f32; 2],
    inverse_direction: [f32; 2],
}

impl TreeRay {
    fn new(origin: Vec2, direction: Vec2) -> TreeRay {
        let inverse = |d: f64| {
            let d = d as f32;
            if d.abs() < f32::EPSILON {
                f32::EPSILON.copysign(d).recip()
            } else {
                d.recip()
            }
        };
        TreeRay {
            origin: [origin[0] as f32, origin[1] as f32],
            inverse_direction: [inverse(direction[0]), inverse(direction[1])],
        }
    }

    /// Entry distance into the node's box, `f32::MAX` on a miss.
    #[inline]
    fn enter(&self, node: &BvhNode) -> f32 {
        let (mins, maxs) = (node.mins(), node.maxs());
        let tx0 = (mins.x - self.origin[0]) * self.inverse_direction[0];
        let tx1 = (maxs.x - self.origin[0]) * self.inverse_direction[0];
        let ty0 = (mins.y - self.origin[1]) * self.inverse_direction[1];
        let ty1 = (maxs.y - self.origin[1]) * self.inverse_direction[1];
        let t_enter = tx0.min(tx1).max(ty0.min(ty1)).max(0.0);
        let t_exit = tx0.max(tx1).min(ty0.max(ty1));
        if t_exit >= t_enter { t_enter } else { f32::MAX }
    }

    /// Entry distance into the node's box grown by `grow` on every side, `f32::MAX` on a
    /// miss.
    #[inline]
    fn enter_grown(&self, node: &BvhNode, grow: f32) -> f32 {
        let (mins, maxs) = (node.mins(), node.maxs());
        let tx0 = (mins.x - grow - self.origin[0]) * self.inverse_direction[0];
        let tx1 = (maxs.x + grow - self.origin[0]) * self.inverse_direction[0];
        let ty0 = (mins.y - grow - self.origin[1]) * self.inverse_direction[1];
        let ty1 = (maxs.y + grow - self.origin[1]) * self.inverse_direction[1];
        let t_enter = tx0.min(tx1).max(ty0.min(ty1)).max(0.0);
        let t_exit = tx0.max(tx1).min(ty0.max(ty1));
        if t_exit >= t_enter { t_enter } else { f32::MAX }
    }
}

/// Margin on the pruning bound, metres: a box entered up to this much beyond the best
/// hit so far is still visited (`f32` rounding).
const PRUNE_MARGIN: f32 = 1e-2;

/// Extra growth of the boxes of a paired cast, metres: covers `f32` rounding of the grown
/// box (world coordinates of a few kilometres have a rounding step below 0.5 mm).
const SPREAD_MARGIN: f32 = 1e-3;

impl StaticScene {
    /// An empty scene.
    pub fn new() -> StaticScene {
        StaticScene {
            bodies: Vec::new(),
            primitives: Vec::new(),
            owners: Vec::new(),
            bvh: Bvh::new(),
        }
    }

    /// Adds a body whose surface is the closed polygon `vertices` (walls along every
    /// edge). Call [`StaticScene::build`] once every body is in.
    pub fn add_polygon(
        &mut self,
        instance_id: u32,
        class: Class,
        reflectivity: f64,
        vertices: Vec<Vec2>,
    ) {
        let body = self.bodies.len();
        let n = vertices.len();
        for (i, &a) in vertices.iter().enumerate() {
            let b = vertices[(i + 1) % n];
            if a != b {
                self.primitives.push(Primitive::Segment { a, b });
                self.owners.push(body);
            }
        }
        self.bodies.push(StaticBody {
            instance_id,
            class,
            reflectivity,
            outline: StaticOutline::Polygon(vertices),
        });
    }

    /// Adds a disc-shaped body. Call [`StaticScene::build`] once every body is in.
    pub fn add_disc(
        &mut self,
        instance_id: u32,
        class: Class,
        reflectivity: f64,
        center: Vec2,
        radius: f64,
    ) {
        self.primitives.push(Primitive::Disc { center, radius });
        self.owners.push(self.bodies.len());
        self.bodies.push(StaticBody {
            instance_id,
            class,
            reflectivity,
            outline: StaticOutline::Disc { center, radius },
        });
    }

    /// Builds the tree over every primitive added so far.
    pub fn build(&mut self) {
        let leaves: Vec<Aabb> = self.primitives.iter().map(Primitive::aabb).collect();
        self.bvh = Bvh::from_leaves(BvhBuildStrategy::Binned, &leaves);
    }

    /// The static bodies, in the order they were added.
    pub fn bodies(&self) -> &[StaticBody] {
        &self.bodies
    }

    /// Number of leaves (wall segments and discs) in the tree.
    pub fn primitive_count(&self) -> usize {
        self.primitives.len()
    }

    /// Distance along a ray to one primitive (any distance), metres.
    pub fn cast_primitive(&self, primitive: usize, origin: Vec2, direction: Vec2) -> Option<f64> {
        self.primitives.get(primitive)?.cast(origin, direction)
    }

    /// One primitive prepared for many rays from `origin` (the sub-rays of a footprint):
    /// [`PrimitiveProbe::cast`] gives what [`StaticScene::cast_primitive`] gives from that
    /// origin, bit for bit, for less work per ray.
    pub fn probe_primitive(&self, primitive: usize, origin: Vec2) -> Option<PrimitiveProbe> {
        Some(match *self.primitives.get(primitive)? {
            Primitive::Segment { a, b } => {
                let edge = [b[0] - a[0], b[1] - a[1]];
                let to_a = [a[0] - origin[0], a[1] - origin[1]];
                PrimitiveProbe::Segment {
                    edge,
                    to_a,
                    along: to_a[0] * edge[1] - to_a[1] * edge[0],
                }
            }
            Primitive::Disc { center, radius } => {
                let offset = [origin[0] - center[0], origin[1] - center[1]];
                PrimitiveProbe::Disc {
                    offset,
                    c: offset[0] * offset[0] + offset[1] * offset[1] - radius * radius,
                }
            }
        })
    }

    fn hit(&self, (distance, primitive): (f64, usize)) -> Option<StaticHit> {
        let body = *self.owners.get(primitive)?;
        Some(StaticHit {
            distance,
            body,
            primitive,
        })
    }

    /// The nearest static surface along the ray from `origin` along the unit vector
    /// `direction` (world frame) no farther than `max_distance`.
    pub fn cast(&self, origin: Vec2, direction: Vec2, max_distance: f64) -> Option<StaticHit> {
        let ray = TreeRay::new(origin, direction);
        let best = Cell::new((max_distance, usize::MAX));
        self.bvh.find_best::<f32>(
            f32::MAX,
            |node, _| {
                let t = ray.enter(node);
                if t <= best.get().0 as f32 + PRUNE_MARGIN {
                    t
                } else {
                    f32::MAX
                }
            },
            |leaf, _| {
                let leaf = leaf as usize;
                if let Some(distance) = self.cast_primitive(leaf, origin, direction)
                    && distance <= best.get().0
                {
                    best.set((distance, leaf));
                }
                None
            },
        );
        self.hit(best.get())
    }

    /// Two nearly parallel rays from one origin in one traversal: the nearest static
    /// surface along `direction_a` (within `max_a`) and along `direction_b` (within
    /// `max_b`). The sensor casts its nominal and its noisy beam this way, for little
    /// more than the price of one.
    ///
    /// The tree is walked with ray `a` alone against boxes grown by the rays' separation
    /// at the larger bound (`max(max_a, max_b) · |a − b|`, bounded from above): a point of ray `b` in a box
    /// has the point of ray `a` at the same distance within that separation, so ray `a`
    /// enters the grown box no later than ray `b` enters the box. Every leaf either ray
    /// could hit within its bound is visited; each visited leaf is tested exactly with both.
    pub fn cast_pair(
        &self,
        origin: Vec2,
        direction_a: Vec2,
        max_a: f64,
        direction_b: Vec2,
        max_b: f64,
    ) -> (Option<StaticHit>, Option<StaticHit>) {
        let spread = (max_a.max(max_b) * chord_bound(direction_a, direction_b)) as f32
            * (1.0 + 1e-5)
            + SPREAD_MARGIN;
        let ray = TreeRay::new(origin, direction_a);
        let best_a = Cell::new((max_a, usize::MAX));
        let best_b = Cell::new((max_b, usize::MAX));
        // The pruning bound, kept up to date as the bests change (a box entered beyond it
        // is cut).
        let bound = |a: f64, b: f64| a.max(b) as f32 + PRUNE_MARGIN;
        let limit = Cell::new(bound(max_a, max_b));
        self.bvh.find_best::<f32>(
            f32::MAX,
            |node, _| {
                let t = ray.enter_grown(node, spread);
                if t <= limit.get() { t } else { f32::MAX }
            },
            |leaf, _| {
                let index = leaf as usize;
                let primitive = self.primitives.get(index)?;
                let mut changed = false;
                if let Some(distance) = primitive.cast(origin, direction_a)
                    && distance <= best_a.get().0
                {
                    best_a.set((distance, index));
                    changed = true;
                }
                if let Some(distance) = primitive.cast(origin, direction_b)
                    && distance <= best_b.get().0
                {
                    best_b.set((distance, index));
                    changed = true;
                }
                if changed {
                    limit.set(bound(best_a.get().0, best_b.get().0));
                }
                None
            },
        );
        (self.hit(best_a.get()), self.hit(best_b.get()))
    }
}

/// A static primitive prepared for rays from one origin ([`StaticScene::probe_primitive`]):
/// the parts of [`ray_segment`] and [`ray_disc_entry`] that do not depend on the direction,
/// computed once, by the same operations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PrimitiveProbe {
    /// A wall segment `a`–`b`.
    Segment {
        /// `b − a`.
        edge: Vec2,
        /// `a − origin`.
        to_a: Vec2,
        /// The numerator of the ray parameter, `to_a × edge`.
        along: f64,
    },
    /// A disc.
    Disc {
        /// `origin − center`.
        offset: Vec2,
        /// `|offset|² − radius²`.
        c: f64,
    },
}

impl PrimitiveProbe {
    /// Distance along the ray from the probe's origin along the unit vector `direction` to
    /// the primitive (any distance), exactly as [`StaticScene::cast_primitive`] gives it.
    #[inline]
    pub fn cast(&self, direction: Vec2) -> Option<f64> {
        match *self {
            PrimitiveProbe::Segment { edge, to_a, along } => {
                let denominator = direction[0] * edge[1] - direction[1] * edge[0];
                if denominator == 0.0 {
                    return None;
                }
                let t = along / denominator;
                let u = (to_a[0] * direction[1] - to_a[1] * direction[0]) / denominator;
                (t >= 0.0 && (0.0..=1.0).contains(&u)).then_some(t)
            }
            PrimitiveProbe::Disc { offset, c } => {
                if c <= 0.0 {
                    return Some(0.0);
                }
                let b = offset[0] * direction[0] + offset[1] * direction[1];
                if b >= 0.0 {
                    return None;
                }
                let discriminant = b * b - c;
                if discriminant < 0.0 {
                    return None;
                }
                Some(-b - discriminant.sqrt())
            }
        }
    }
}

/// An upper bound of `|a − b|` for unit vectors `a`, `b`, cheaper than its square root:
/// the larger component difference times √2.
fn chord_bound(a: Vec2, b: Vec2) -> f64 {
    (a[0] - b[0]).abs().max((a[1] - b[1]).abs()) * std::f64::consts::SQRT_2
}

impl Default for StaticScene {
    fn default() -> Self {
        StaticScene::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene() -> StaticScene {
        let mut scene = StaticScene::new();
        // A concave U-shaped building opening towards -x, around x in [10, 20].
        scene.add_polygon(
            1,
            Class::Building,
            0.8,
            vec![
                [10.0, -5.0],
                [20.0, -5.0],
                [20.0, 5.0],
                [10.0, 5.0],
                [10.0, 3.0],
                [15.0, 3.0],
                [15.0, -3.0],
                [10.0, -3.0],
            ],
        );
        scene.add_disc(2, Class::Pole, 0.5, [5.0, 4.0], 0.5);
        scene.build();
        scene
    }

    #[test]
    fn concave_building_is_hit_inside_its_notch() {
        let scene = scene();
        let hit = scene.cast([0.0, 0.0], [1.0, 0.0], 100.0).unwrap();
        assert_eq!(hit.distance, 15.0);
        assert_eq!(scene.bodies()[hit.body].instance_id, 1);
        let hit = scene.cast([0.0, 4.0], [1.0, 0.0], 100.0).unwrap();
        assert_eq!(hit.distance, 4.5);
        assert_eq!(scene.bodies()[hit.body].class, Class::Pole);
        assert!(scene.cast([0.0, 0.0], [-1.0, 0.0], 100.0).is_none());
        assert!(scene.cast([0.0, 0.0], [1.0, 0.0], 14.0).is_none());
    }

    #[test]
    fn a_probe_casts_exactly_as_the_primitive() {
        let scene = scene();
        for origin in [
            [1.0, 0.5],
            [0.0, 4.0],
            [5.2, 4.1],
            [12.0, 4.0],
            [-3.0, -7.0],
        ] {
            for primitive in 0..scene.primitive_count() {
                let probe = scene.probe_primitive(primitive, origin).unwrap();
                for k in 0..720 {
                    let angle = std::f64::consts::TAU * k as f64 / 720.0 + 1e-3;
                    let direction = [angle.cos(), angle.sin()];
                    let want = scene.cast_primitive(primitive, origin, direction);
                    assert_eq!(
                        probe.cast(direction).map(f64::to_bits),
                        want.map(f64::to_bits)
                    );
                }
                for direction in [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]] {
                    let want = scene.cast_primitive(primitive, origin, direction);
                    assert_eq!(probe.cast(direction), want);
                }
            }
        }
        assert!(
            scene
                .probe_primitive(scene.primitive_count(), [0.0, 0.0])
                .is_none()
        );
    }

    #[test]
    fn pair_cast_equals_two_single_casts() {
        let scene = scene();
        for k in 0..200 {
            let angle = -1.5 + 3.0 * k as f64 / 200.0;
            let a = [angle.cos(), angle.sin()];
            let b = [(angle + 0.003).cos(), (angle + 0.003).sin()];
            let (ha, hb) = scene.cast_pair([1.0, 0.5], a, 60.0, b, 60.0);
            assert_eq!(ha, scene.cast([1.0, 0.5], a, 60.0));
            assert_eq!(hb, scene.cast([1.0, 0.5], b, 60.0));
        }
    }
}
