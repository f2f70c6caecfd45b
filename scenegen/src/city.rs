//! The street-grid layout shared by the benchmark's reference city
//! ([`crate::reference`]) and the procedural city generator ([`crate::generate`]):
//! streets, building lots and their footprints, sidewalk furniture, parking, and the
//! polyline helpers that put routes into lanes.
//!
//! It holds the street cross-section both use (x east, y north, right-hand traffic):
//! street centre lines at multiples of [`PITCH`], blocks between them, lanes, cycling,
//! parking, furniture and walking lines at fixed offsets from a centre line, building
//! faces at least [`STREET_HALF_WIDTH`] from it. The reference city re-exports these
//! constants ([`crate::reference`]). The reference city and the generator import from this
//! module, and it from neither.
//!
//! Every function draws from the caller's generator in a fixed order; the reference
//! city's output depends on that order, so a change here that adds, removes or reorders
//! a draw on the reference city's paths changes the benchmark city (a test guards it).

use std::f64::consts::{FRAC_PI_2, PI};

use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use sim::geometry::{Vec2, wrap_angle};
use sim::scenario::{Building, Footprint, Furniture, FurnitureKind, Parked};

// The street cross-section of every generated grid (the reference city re-exports these).

/// Distance between neighbouring street centre lines, metres.
pub const PITCH: f64 = 90.0;
/// Distance from a street's centre line to the nearest building face, metres.
pub const STREET_HALF_WIDTH: f64 = 10.0;
/// Offset of a traffic lane's centre from the street's centre line, metres.
pub const LANE_OFFSET: f64 = 1.75;
/// Offset of the line bicycles ride along, metres.
pub const BIKE_OFFSET: f64 = 3.1;
/// Offset of the parking lane's centre, metres.
pub const PARKING_OFFSET: f64 = 4.75;
/// Offset of the line of poles, trees and bins, metres.
pub const FURNITURE_OFFSET: f64 = 6.6;
/// Offset of the bus shelters' centres, metres.
pub const SHELTER_OFFSET: f64 = 7.0;
/// Offset of the line pedestrians walk along, metres.
pub const WALK_OFFSET: f64 = 8.2;
/// Speed of the ego, m/s (30 km/h).
pub const EGO_SPEED: f64 = 30.0 / 3.6;

/// Half the length of the stretch around an intersection kept free of furniture and
/// parked cars, metres.
pub(crate) const INTERSECTION_CLEARANCE: f64 = 12.0;
/// Half the width of the gap kept free of furniture and parked cars where pedestrians
/// cross mid-block, metres.
pub(crate) const CROSSING_CLEARANCE: f64 = 1.2;
/// Length of one parking space, metres.
pub(crate) const PARKING_SPACE: f64 = 6.0;
/// Spacing of the furniture slots along a sidewalk, metres.
pub(crate) const FURNITURE_SLOT: f64 = 5.5;
/// Half the length of the no-parking zone of a bus stop, metres.
pub(crate) const BUS_STOP_HALF_LENGTH: f64 = 10.0;

/// A grid of `blocks_x` × `blocks_y` blocks; the city spans
/// `[0, blocks_x · PITCH] × [0, blocks_y · PITCH]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Grid {
    /// Blocks along x (east).
    pub blocks_x: usize,
    /// Blocks along y (north).
    pub blocks_y: usize,
}

impl Grid {
    /// Every street of the grid, in a fixed order: the east–west ones south to north,
    /// then the north–south ones west to east.
    pub fn streets(self) -> impl Iterator<Item = Street> {
        let east_west = (0..=self.blocks_y).map(|index| Street {
            axis: Axis::EastWest,
            index,
        });
        let north_south = (0..=self.blocks_x).map(|index| Street {
            axis: Axis::NorthSouth,
            index,
        });
        east_west.chain(north_south)
    }

    /// How many blocks a street runs along.
    pub fn segments(self, street: Street) -> usize {
        match street.axis {
            Axis::EastWest => self.blocks_x,
            Axis::NorthSouth => self.blocks_y,
        }
    }

    /// The stretches between intersections of every street: `(street, from, to)` in
    /// metres along the street, clear of the intersections.
    pub fn stretches(self) -> Vec<(Street, f64, f64)> {
        self.streets()
            .flat_map(|street| {
                (0..self.segments(street)).map(move |segment| {
                    let start = segment as f64 * PITCH;
                    (
                        street,
                        start + INTERSECTION_CLEARANCE,
                        start + PITCH - INTERSECTION_CLEARANCE,
                    )
                })
            })
            .collect()
    }
}

/// Axis of a street.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Axis {
    /// Runs east–west, at `y = index · PITCH`.
    EastWest,
    /// Runs north–south, at `x = index · PITCH`.
    NorthSouth,
}

/// A street: its axis and the index of its centre line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Street {
    /// Which way it runs.
    pub axis: Axis,
    /// Its centre line is at `index · PITCH`.
    pub index: usize,
}

impl Street {
    /// The point `along` metres along the street (in the direction of increasing x or y)
    /// and `offset` metres to the left of that direction from its centre line.
    pub fn point(self, along: f64, offset: f64) -> Vec2 {
        let line = self.index as f64 * PITCH;
        match self.axis {
            Axis::EastWest => [along, line + offset],
            Axis::NorthSouth => [line - offset, along],
        }
    }

    /// Direction of increasing `along`, radians.
    pub fn yaw(self) -> f64 {
        match self.axis {
            Axis::EastWest => 0.0,
            Axis::NorthSouth => FRAC_PI_2,
        }
    }
}

/// A stretch of one side of a street where no car may park.
#[derive(Clone, Copy, Debug)]
pub(crate) struct NoParking {
    /// The street.
    pub street: Street,
    /// +1 for the left side of the street (as in [`Street::point`]), -1 for the right.
    pub side: f64,
    /// Start, metres along the street.
    pub from: f64,
    /// End, metres along the street.
    pub to: f64,
}

/// The mix of building outlines, as cumulative probabilities: a rectangle below `rect`,
/// an L below `l`, a U below `u`, a T above.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ShapeMix {
    /// Probability of a rectangle.
    pub rect: f64,
    /// Probability of a rectangle or an L.
    pub l: f64,
    /// Probability of a rectangle, an L or a U.
    pub u: f64,
}

/// The outline kinds of [`lot_footprint`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum LotShape {
    /// A rectangle.
    Rect,
    /// One corner cut away.
    L,
    /// A notch in the middle of one side.
    U,
    /// Both corners of one side cut away.
    T,
}

/// The buildings of one block, cut into `lots[0]` × `lots[1]` lots: every lot along a
/// street holds a building (set back a little from the street), an inner lot holds one
/// with probability `1 - empty_inner` (the draw is made for inner lots only).
pub(crate) fn block_buildings(
    rng: &mut ChaCha8Rng,
    block: [usize; 2],
    lots: [usize; 2],
    empty_inner: f64,
    mix: ShapeMix,
) -> Vec<(Building, LotShape)> {
    let inner = PITCH - 2.0 * STREET_HALF_WIDTH;
    let lot = [inner / lots[0] as f64, inner / lots[1] as f64];
    let x0 = block[0] as f64 * PITCH + STREET_HALF_WIDTH;
    let y0 = block[1] as f64 * PITCH + STREET_HALF_WIDTH;
    let mut buildings = Vec::new();
    for lot_x in 0..lots[0] {
        for lot_y in 0..lots[1] {
            let (west_edge, east_edge) = (lot_x == 0, lot_x + 1 == lots[0]);
            let (south_edge, north_edge) = (lot_y == 0, lot_y + 1 == lots[1]);
            let inner_lot = !(west_edge || east_edge || south_edge || north_edge);
            if inner_lot && rng.random_bool(empty_inner) {
                continue;
            }
            // Street-facing sides are set back 0-1.5 m, the others leave a gap.
            let mut margin = |faces_street: bool| {
                if faces_street {
                    rng.random_range(0.0..1.5)
                } else {
                    rng.random_range(0.5..2.0)
                }
            };
            let west = x0 + lot_x as f64 * lot[0] + margin(west_edge);
            let east = x0 + (lot_x + 1) as f64 * lot[0] - margin(east_edge);
            let south = y0 + lot_y as f64 * lot[1] + margin(south_edge);
            let north = y0 + (lot_y + 1) as f64 * lot[1] - margin(north_edge);
            let (footprint, shape) = lot_footprint(rng, [west, south], [east, north], mix);
            let building = Building {
                name: format!("block-{}-{}-lot-{lot_x}-{lot_y}", block[0], block[1]),
                footprint,
                reflectivity: Some(rng.random_range(0.3..0.9)),
            };
            buildings.push((building, shape));
        }
    }
    buildings
}

/// A building filling the box `min`–`max`: a rectangle, an L (one corner cut away), a U
/// (a notch in the middle of one side) or a T (both corners of one side cut away), in
/// the proportions of `mix`.
pub(crate) fn lot_footprint(
    rng: &mut ChaCha8Rng,
    min: Vec2,
    max: Vec2,
    mix: ShapeMix,
) -> (Footprint, LotShape) {
    let center = [0.5 * (min[0] + max[0]), 0.5 * (min[1] + max[1])];
    let half = [0.5 * (max[0] - min[0]), 0.5 * (max[1] - min[1])];
    let choice: f64 = rng.random_range(0.0..1.0);
    // Which side or corner the concavity is on: 0..4.
    let side = rng.random_range(0..4_u8);
    if choice < mix.rect {
        let footprint = Footprint::Rect {
            center,
            size: [max[0] - min[0], max[1] - min[1]],
            yaw: 0.0,
        };
        return (footprint, LotShape::Rect);
    }
    if choice < mix.l {
        // L: cut the (+, +) corner of a local frame, then mirror it onto the chosen corner.
        let (a, b) = (half[0], half[1]);
        let cut = [
            rng.random_range(0.35..0.6) * 2.0 * a,
            rng.random_range(0.35..0.6) * 2.0 * b,
        ];
        let local = [
            [-a, -b],
            [a, -b],
            [a, b - cut[1]],
            [a - cut[0], b - cut[1]],
            [a - cut[0], b],
            [-a, b],
        ];
        let (sx, sy) = match side {
            0 => (1.0, 1.0),
            1 => (-1.0, 1.0),
            2 => (-1.0, -1.0),
            _ => (1.0, -1.0),
        };
        let footprint = Footprint::Polygon(
            local
                .iter()
                .map(|p| [center[0] + sx * p[0], center[1] + sy * p[1]])
                .collect(),
        );
        return (footprint, LotShape::L);
    }
    // U and T: drawn in a local (u, v) frame, then turned onto the chosen side.
    let (a, b) = if side < 2 {
        (half[0], half[1])
    } else {
        (half[1], half[0])
    };
    let place = |p: &Vec2| -> Vec2 {
        match side {
            0 => [center[0] + p[0], center[1] + p[1]],
            1 => [center[0] + p[0], center[1] - p[1]],
            2 => [center[0] + p[1], center[1] + p[0]],
            _ => [center[0] - p[1], center[1] + p[0]],
        }
    };
    if choice < mix.u {
        // U: a notch in the middle of the +v side.
        let notch_half_width = rng.random_range(0.15..0.25) * 2.0 * a;
        let notch_depth = rng.random_range(0.3..0.6) * 2.0 * b;
        let local = [
            [-a, -b],
            [a, -b],
            [a, b],
            [notch_half_width, b],
            [notch_half_width, b - notch_depth],
            [-notch_half_width, b - notch_depth],
            [-notch_half_width, b],
            [-a, b],
        ];
        return (
            Footprint::Polygon(local.iter().map(place).collect()),
            LotShape::U,
        );
    }
    // T: a full-width bar along the +v side on a narrower stem.
    let stem_half_width = rng.random_range(0.2..0.35) * 2.0 * a;
    let bar_depth = rng.random_range(0.35..0.6) * 2.0 * b;
    let local = [
        [-stem_half_width, -b],
        [stem_half_width, -b],
        [stem_half_width, b - bar_depth],
        [a, b - bar_depth],
        [a, b],
        [-a, b],
        [-a, b - bar_depth],
        [-stem_half_width, b - bar_depth],
    ];
    (
        Footprint::Polygon(local.iter().map(place).collect()),
        LotShape::T,
    )
}

/// Poles, trees, bins and bus shelters along every sidewalk of `grid`, clear of the
/// intersections and of the mid-block `crossings` (street, metres along it); a bus stop
/// adds its no-parking zone.
pub(crate) fn furniture(
    rng: &mut ChaCha8Rng,
    grid: Grid,
    crossings: &[(Street, f64)],
    no_parking: &mut Vec<NoParking>,
) -> Vec<Furniture> {
    let near_crossing = |street: Street, along: f64, clearance: f64| {
        crossings
            .iter()
            .any(|&(s, a)| s == street && (a - along).abs() < clearance)
    };
    let mut furniture = Vec::new();
    for (street, from, to) in grid.stretches() {
        for side in [1.0, -1.0] {
            let slots = ((to - from) / FURNITURE_SLOT).floor() as usize;
            let shelter_slot = rng.random_bool(0.12).then_some(slots / 2).filter(|&slot| {
                !near_crossing(
                    street,
                    from + slot as f64 * FURNITURE_SLOT,
                    1.5 + CROSSING_CLEARANCE,
                )
            });
            for slot in 0..=slots {
                let along = from + slot as f64 * FURNITURE_SLOT;
                if near_crossing(street, along, CROSSING_CLEARANCE) {
                    continue;
                }
                if let Some(shelter) = shelter_slot {
                    if slot == shelter {
                        furniture.push(Furniture {
                            kind: FurnitureKind::BusShelter,
                            position: street.point(along, side * SHELTER_OFFSET),
                            yaw: street.yaw(),
                            shape: None,
                        });
                        no_parking.push(NoParking {
                            street,
                            side,
                            from: along - BUS_STOP_HALF_LENGTH,
                            to: along + BUS_STOP_HALF_LENGTH,
                        });
                        continue;
                    }
                    if slot.abs_diff(shelter) == 1 {
                        continue;
                    }
                }
                let kind = if slot % 4 == 0 {
                    Some(FurnitureKind::Pole)
                } else {
                    let draw: f64 = rng.random_range(0.0..1.0);
                    if draw < 0.35 {
                        Some(FurnitureKind::Tree)
                    } else if draw < 0.45 {
                        Some(FurnitureKind::Bin)
                    } else {
                        None
                    }
                };
                if let Some(kind) = kind {
                    furniture.push(Furniture {
                        kind,
                        position: street.point(along, side * FURNITURE_OFFSET),
                        yaw: 0.0,
                        shape: None,
                    });
                }
            }
        }
    }
    furniture
}

/// Cars parked in the parking spaces of `grid` outside the no-parking zones, facing the
/// direction of traffic on their side; a space at `along` metres on `side` of `street`
/// is taken with probability `occupancy(street, side, along)` (one draw per free space).
pub(crate) fn parked_cars(
    rng: &mut ChaCha8Rng,
    grid: Grid,
    no_parking: &[NoParking],
    occupancy: impl Fn(Street, f64, f64) -> f64,
) -> Vec<Parked> {
    let half_length = 0.5 * 4.5;
    let mut parked = Vec::new();
    for (street, from, to) in grid.stretches() {
        for side in [1.0, -1.0] {
            let spaces = ((to - from) / PARKING_SPACE).floor() as usize;
            for space in 0..spaces {
                let along = from + (space as f64 + 0.5) * PARKING_SPACE;
                let blocked = no_parking.iter().any(|zone| {
                    zone.street == street
                        && zone.side == side
                        && along + half_length > zone.from
                        && along - half_length < zone.to
                });
                if blocked || !rng.random_bool(occupancy(street, side, along).clamp(0.0, 1.0)) {
                    continue;
                }
                let jitter = rng.random_range(-0.6..0.6);
                parked.push(Parked {
                    position: street.point(along + jitter, side * PARKING_OFFSET),
                    yaw: wrap_angle(street.yaw() + if side > 0.0 { PI } else { 0.0 }),
                    shape: None,
                    reflectivity: Some(rng.random_range(0.15..0.8)),
                });
            }
        }
    }
    parked
}

/// Unit normal to the right of the direction `from → to` (zero for a zero-length step).
fn right_normal(from: Vec2, to: Vec2) -> Vec2 {
    let (dx, dy) = (to[0] - from[0], to[1] - from[1]);
    let length = dx.hypot(dy);
    if length == 0.0 {
        return [0.0, 0.0];
    }
    [dy / length, -dx / length]
}

/// The corner `here` between the directions of travel `r_in` and `r_out` (right
/// normals), offset by `distance` to the right with a mitre.
fn mitre(here: Vec2, r_in: Vec2, r_out: Vec2, distance: f64) -> Vec2 {
    let denominator = 1.0 + r_in[0] * r_out[0] + r_in[1] * r_out[1];
    let scale = distance / denominator;
    [
        here[0] + (r_in[0] + r_out[0]) * scale,
        here[1] + (r_in[1] + r_out[1]) * scale,
    ]
}

/// A closed polyline offset by `distance` to the right of its direction of travel, with
/// mitred corners.
pub(crate) fn offset_right(closed: &[Vec2], distance: f64) -> Vec<Vec2> {
    let n = closed.len();
    closed
        .iter()
        .enumerate()
        .map(|(i, &here)| {
            let previous = closed[(i + n - 1) % n];
            let next = closed[(i + 1) % n];
            mitre(
                here,
                right_normal(previous, here),
                right_normal(here, next),
                distance,
            )
        })
        .collect()
}

/// An open polyline offset by `distance` to the right of its direction of travel, with
/// mitred corners; its ends move square to their segments. Assumes no U-turns (no
/// corner of 180°) and no repeated points.
pub(crate) fn offset_right_open(open: &[Vec2], distance: f64) -> Vec<Vec2> {
    let n = open.len();
    open.iter()
        .enumerate()
        .map(|(i, &here)| {
            let r_in = if i > 0 {
                right_normal(open[i - 1], here)
            } else {
                open.get(1)
                    .map_or([0.0, 0.0], |&next| right_normal(here, next))
            };
            let r_out = if i + 1 < n {
                right_normal(here, open[i + 1])
            } else {
                r_in
            };
            mitre(here, r_in, r_out, distance)
        })
        .collect()
}

/// A route around a closed loop starting part-way along a random edge: the start point,
/// then every corner, closing back to the start. `corners` must not be empty.
pub(crate) fn loop_route(rng: &mut ChaCha8Rng, corners: &[Vec2]) -> Vec<Vec2> {
    let n = corners.len();
    let edge = rng.random_range(0..n);
    let fraction = rng.random_range(0.1..0.9);
    let (a, b) = (corners[edge], corners[(edge + 1) % n]);
    let start = [
        a[0] + (b[0] - a[0]) * fraction,
        a[1] + (b[1] - a[1]) * fraction,
    ];
    std::iter::once(start)
        .chain((1..=n).map(|k| corners[(edge + k) % n]))
        .collect()
}

/// The corners of a rectangle of street centre lines, one to `max_blocks` blocks along
/// each axis inside `grid`, counter-clockwise, reversed when `clockwise`.
pub(crate) fn street_rectangle(
    rng: &mut ChaCha8Rng,
    grid: Grid,
    max_blocks: usize,
    clockwise: bool,
) -> Vec<Vec2> {
    let mut corner = |blocks: usize| {
        let low = rng.random_range(0..blocks);
        let span = rng.random_range(1..=max_blocks).min(blocks - low);
        (low as f64 * PITCH, (low + span) as f64 * PITCH)
    };
    let (x0, x1) = corner(grid.blocks_x);
    let (y0, y1) = corner(grid.blocks_y);
    let mut corners = vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]];
    if clockwise {
        corners.reverse();
    }
    corners
}
