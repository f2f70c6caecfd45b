//! A uniform grid over axis-aligned boxes, and distances between segments and outlines,
//! for the importer's clearance checks.

use std::collections::{BTreeMap, BTreeSet};

use sim::geometry::Vec2;
use sim::polygon::{self, Outline};

/// Side of a grid cell, metres.
const CELL: f64 = 25.0;

/// Items (by index) filed under every grid cell their box touches.
///
/// A box of more than [`MAX_CELLS`] cells (two nodes thousands of kilometres apart in a
/// malformed extract) is kept in a list every query returns instead, and a query box of
/// more than that many cells returns every item: callers measure the exact distances of
/// what a query returns, so a superset changes no result, and memory and time stay linear
/// in the items. (Filing such a box cell by cell took over 2 GB for a 447-byte file.)
#[derive(Clone, Debug, Default)]
pub(crate) struct Grid {
    cells: BTreeMap<(i64, i64), Vec<usize>>,
    /// Items whose box covers more than [`MAX_CELLS`] cells.
    oversized: Vec<usize>,
    /// Every item filed.
    all: Vec<usize>,
}

/// The most cells a box is filed under, or a query visits (a square of 1.6 km).
const MAX_CELLS: i128 = 4096;

fn cell(v: f64) -> i64 {
    // Saturating float-to-int conversion: non-finite values land in an edge cell.
    (v / CELL).floor() as i64
}

/// Number of cells of the box `min`–`max` (0 when it is empty).
fn cell_count(min: Vec2, max: Vec2) -> i128 {
    let columns = i128::from(cell(max[0])) - i128::from(cell(min[0])) + 1;
    let rows = i128::from(cell(max[1])) - i128::from(cell(min[1])) + 1;
    if columns <= 0 || rows <= 0 {
        0
    } else {
        columns.saturating_mul(rows)
    }
}

impl Grid {
    /// Files item `index` with bounding box `min`–`max`.
    pub fn insert(&mut self, index: usize, min: Vec2, max: Vec2) {
        self.all.push(index);
        if cell_count(min, max) > MAX_CELLS {
            self.oversized.push(index);
            return;
        }
        for i in cell(min[0])..=cell(max[0]) {
            for j in cell(min[1])..=cell(max[1]) {
                self.cells.entry((i, j)).or_default().push(index);
            }
        }
    }

    /// The items whose boxes may meet the box `min`–`max`, each once, in index order.
    pub fn query(&self, min: Vec2, max: Vec2) -> Vec<usize> {
        if cell_count(min, max) > MAX_CELLS {
            let found: BTreeSet<usize> = self.all.iter().copied().collect();
            return found.into_iter().collect();
        }
        let mut found: BTreeSet<usize> = self.oversized.iter().copied().collect();
        for i in cell(min[0])..=cell(max[0]) {
            for j in cell(min[1])..=cell(max[1]) {
                if let Some(items) = self.cells.get(&(i, j)) {
                    found.extend(items.iter().copied());
                }
            }
        }
        found.into_iter().collect()
    }
}

/// Bounding box of points, `(min, max)`.
pub(crate) fn bounds(points: &[Vec2]) -> (Vec2, Vec2) {
    let mut min = [f64::INFINITY; 2];
    let mut max = [f64::NEG_INFINITY; 2];
    for p in points {
        min = [min[0].min(p[0]), min[1].min(p[1])];
        max = [max[0].max(p[0]), max[1].max(p[1])];
    }
    (min, max)
}

/// Bounding box of an outline.
pub(crate) fn outline_bounds(outline: &Outline) -> (Vec2, Vec2) {
    match outline {
        Outline::Polygon(vertices) => bounds(vertices),
        Outline::Circle { center, radius } => (
            [center[0] - radius, center[1] - radius],
            [center[0] + radius, center[1] + radius],
        ),
    }
}

/// Distance between the closed segments `a b` and `c d` (0 when they meet).
pub(crate) fn segment_distance(a: Vec2, b: Vec2, c: Vec2, d: Vec2) -> f64 {
    if polygon::segments_intersect(a, b, c, d) {
        return 0.0;
    }
    polygon::distance_to_segment(a, c, d)
        .min(polygon::distance_to_segment(b, c, d))
        .min(polygon::distance_to_segment(c, a, b))
        .min(polygon::distance_to_segment(d, a, b))
}

/// Distance from the segment `a b` to an outline (0 when it enters it).
pub(crate) fn segment_outline_distance(a: Vec2, b: Vec2, outline: &Outline) -> f64 {
    match outline {
        Outline::Circle { center, radius } => {
            (polygon::distance_to_segment(*center, a, b) - radius).max(0.0)
        }
        Outline::Polygon(vertices) => {
            if polygon::point_in_polygon(a, vertices) {
                return 0.0;
            }
            let n = vertices.len();
            (0..n)
                .map(|i| segment_distance(a, b, vertices[i], vertices[(i + 1) % n]))
                .fold(f64::INFINITY, f64::min)
        }
    }
}

/// Outlines with a grid over their boxes.
#[derive(Clone, Debug, Default)]
pub(crate) struct Outlines {
    pub items: Vec<Outline>,
    grid: Grid,
}

impl Outlines {
    /// Adds an outline; returns its index.
    pub fn push(&mut self, outline: Outline) -> usize {
        let index = self.items.len();
        let (min, max) = outline_bounds(&outline);
        self.grid.insert(index, min, max);
        self.items.push(outline);
        index
    }

    /// Indices of the outlines within `clearance` of the segment `a b`.
    pub fn near_segment(&self, a: Vec2, b: Vec2, clearance: f64) -> Vec<usize> {
        let (min, max) = bounds(&[a, b]);
        let min = [min[0] - clearance, min[1] - clearance];
        let max = [max[0] + clearance, max[1] + clearance];
        self.grid
            .query(min, max)
            .into_iter()
            .filter(|&i| {
                self.items
                    .get(i)
                    .is_some_and(|o| segment_outline_distance(a, b, o) < clearance)
            })
            .collect()
    }

    /// Whether some outline is within `clearance` of the segment `a b`.
    pub fn segment_blocked(&self, a: Vec2, b: Vec2, clearance: f64) -> bool {
        !self.near_segment(a, b, clearance).is_empty()
    }

    /// Indices of the outlines that overlap `outline`.
    pub fn overlapping(&self, outline: &Outline) -> Vec<usize> {
        let (min, max) = outline_bounds(outline);
        self.grid
            .query(min, max)
            .into_iter()
            .filter(|&i| self.items.get(i).is_some_and(|o| o.overlaps(outline)))
            .collect()
    }

    /// Whether some outline overlaps `outline`.
    pub fn overlaps(&self, outline: &Outline) -> bool {
        !self.overlapping(outline).is_empty()
    }
}

#[cfg(test)]
mod grid_tests {
    use super::*;

    #[test]
    fn oversized_boxes_are_returned_by_every_query_and_huge_queries_return_everything() {
        let mut grid = Grid::default();
        grid.insert(0, [0.0, 0.0], [10.0, 10.0]);
        grid.insert(1, [100.0, 100.0], [110.0, 110.0]);
        // Two nodes 5,000 km apart: filed once, not under 4e10 cells.
        grid.insert(2, [0.0, 0.0], [5.0e6, 5.0e6]);
        assert_eq!(grid.query([1.0, 1.0], [2.0, 2.0]), vec![0, 2]);
        assert_eq!(grid.query([105.0, 105.0], [106.0, 106.0]), vec![1, 2]);
        assert_eq!(grid.query([-1.0e7, -1.0e7], [1.0e7, 1.0e7]), vec![0, 1, 2]);
        assert_eq!(grid.cells.values().map(Vec::len).sum::<usize>(), 2);
    }
}
