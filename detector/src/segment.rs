//! Euclidean clustering of an unordered point set (Section II-A).
//!
//! The paper clusters in Euclidean space rather than along the sweep so that merged scans
//! taken at different times (Section III-C), whose points are in no angular order, cluster
//! too. Two points closer than the distance threshold are in the same cluster, and
//! clusters are the connected components of that relation (single linkage): an exact
//! radius search per point, joined with union–find. The radius search uses a uniform grid
//! of cells as wide as the threshold (a point's neighbours lie in its own and the eight
//! adjacent cells): it returns exactly the k-d tree's neighbour sets at a fraction of the
//! cost for this fixed radius (measured: 1.0 ms with kiddo's radius query vs ~0.1 ms for a
//! merged window of 1,300 points).
//!
//! **Range-adaptive threshold** (beyond the paper). A fixed threshold splits far objects:
//! beams Δφ apart hit a surface at range r about r·Δφ apart, and at 0.5° that reaches
//! 0.3 m at 34 m. [`adaptive_clusters`] links two points when their distance is at most
//! the larger of their thresholds
//!
//! `D(r) = max(d₀, r · sin Δφ / sin(λ − Δφ) + 3σ_r)`
//!
//! the adaptive breakpoint rule of Borges and Aldon (*Line extraction in 2D range images
//! for mobile robotics*, J. Intell. Robot. Syst. 40, 2004): the largest gap two
//! consecutive returns of one surface can show when the surface is seen at an incidence
//! no shallower than λ from the beam, plus the range noise. Because it is a property of
//! each point (its range from the sensor) and not of the beam order, it applies to merged,
//! unordered windows as it does to single scans.
//!
//! The result does not depend on the order of the input: each point carries a key (its
//! [`PointRef`]), the points of a cluster are sorted by key and clusters are sorted by
//! their smallest key, so a shuffled merged scan clusters identically.

use crate::result::PointRef;
use crate::spatial::CellGrid;

/// Clusters `points` (any order) with the single-linkage distance `threshold` (metres).
///
/// `keys[i]` identifies `points[i]`; keys should be unique. Returns the clusters as lists
/// of indices into `points`, each sorted by key, the clusters sorted by their first key.
/// Points whose key is missing (`keys` shorter than `points`) are ignored.
pub fn euclidean_clusters(
    points: &[[f64; 2]],
    keys: &[PointRef],
    threshold: f64,
) -> Vec<Vec<usize>> {
    let count = points.len().min(keys.len());
    let points = &points[..count];
    if count == 0 {
        return Vec::new();
    }
    let mut components = UnionFind::new(count);
    if threshold.is_finite() && threshold > 0.0 {
        connect_within(points, threshold, &mut components);
    }
    canonical_clusters(count, keys, &mut components)
}

/// The adaptive breakpoint rule's parameters ([`adaptive_clusters`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Breakpoint {
    /// Floor d₀ of the threshold, metres.
    pub floor: f64,
    /// Angular spacing Δφ of the beams, radians.
    pub angle_increment: f64,
    /// Shallowest incidence λ between beam and surface still linked, radians (> Δφ).
    pub incidence: f64,
    /// Range noise σ_r, metres (3σ_r is added).
    pub range_sigma: f64,
}

impl Breakpoint {
    /// The range up to which `D(r)` is the floor, metres: `(d₀ − 3σ_r) sin(λ − Δφ) /
    /// sin Δφ` (0 when the rule is degenerate or not finite).
    pub fn floor_range(&self) -> f64 {
        let spacing = self.angle_increment.abs();
        let range = (self.floor - 3.0 * self.range_sigma) * (self.incidence - spacing).sin()
            / spacing.sin();
        if range.is_finite() && range > 0.0 {
            range
        } else {
            0.0
        }
    }

    /// `D(r)` of the module documentation, metres, for a point at range `range` (m).
    /// Never below the floor; the floor alone when λ ≤ Δφ or a value is not finite.
    pub fn threshold(&self, range: f64) -> f64 {
        let spacing = self.angle_increment.abs();
        let denominator = (self.incidence - spacing).sin();
        let adaptive = range * spacing.sin() / denominator + 3.0 * self.range_sigma;
        if denominator > 0.0 && adaptive.is_finite() {
            adaptive.max(self.floor)
        } else {
            self.floor
        }
    }
}

/// Clusters `points` (any order, in the frame of the sensor they are ranged from) with the
/// range-adaptive rule: two points are linked when they are at most
/// `max(D(rᵢ), D(rⱼ))` apart, `rᵢ` a point's distance from the sensor origin. Same
/// conventions and canonical order as [`euclidean_clusters`]; with `incidence` ≤
/// `angle_increment` it gives exactly `euclidean_clusters(points, keys, floor)`.
pub fn adaptive_clusters(
    points: &[[f64; 2]],
    keys: &[PointRef],
    breakpoint: &Breakpoint,
) -> Vec<Vec<usize>> {
    let count = points.len().min(keys.len());
    let points = &points[..count];
    if count == 0 {
        return Vec::new();
    }
    let mut components = UnionFind::new(count);
    if breakpoint.floor.is_finite() && breakpoint.floor > 0.0 {
        // Within the range where D(r) is the floor (with a 1 % margin on r², far above
        // rounding) the threshold is known without the range itself.
        let floor_range_sq = 0.99 * breakpoint.floor_range().powi(2);
        let thresholds: Vec<f64> = points
            .iter()
            .map(|p| {
                if p[0] * p[0] + p[1] * p[1] < floor_range_sq {
                    breakpoint.floor
                } else {
                    breakpoint.threshold((p[0] * p[0] + p[1] * p[1]).sqrt())
                }
            })
            .collect();
        connect_adaptive(points, &thresholds, breakpoint.floor, &mut components);
    }
    canonical_clusters(count, keys, &mut components)
}

/// Joins every pair `(a, b)` with `|a − b| ≤ max(t_a, t_b)`, all thresholds at least
/// `floor`. Cells are `floor / √2` wide. Pairs within the floor are those of the fixed
/// threshold ([`connect_within`]'s search); a pair farther apart is linked only by a point
/// whose threshold exceeds the floor, so only cells holding one search the cells within
/// their largest threshold (a binary search per column of the sorted cell list), testing
/// each pair against the threshold of the point on the searching side: every linked pair
/// is found from the side of its larger threshold.
fn connect_adaptive(
    points: &[[f64; 2]],
    thresholds: &[f64],
    floor: f64,
    components: &mut UnionFind,
) {
    let cell_size = floor / std::f64::consts::SQRT_2;
    let grid = CellGrid::new(points, cell_size);
    // Every pair within the floor: the fixed-threshold search (forward neighbours only).
    connect_within_grid(points, &grid, floor, components);
    let cells = grid.cells();
    // The occupied columns: `(column, first cell, one past the last cell)` of the sorted
    // cells, so that a search visits each column's run without searching for its end.
    let mut columns: Vec<(i64, usize, usize)> = Vec::new();
    for (position, cell) in cells.iter().enumerate() {
        match columns.last_mut() {
            Some(column) if column.0 == cell.key.0 => column.2 = position + 1,
            _ => columns.push((cell.key.0, position, position + 1)),
        }
    }
    // Pairs farther apart than the floor are linked only by a point whose threshold
    // exceeds it: only cells holding such a point search around themselves.
    for cell in cells {
        let members = grid.members(cell);
        if members.is_empty() {
            continue;
        }
        let largest = members
            .iter()
            .filter_map(|&(_, i)| thresholds.get(i).copied())
            .fold(floor, f64::max);
        if largest <= floor {
            continue;
        }
        // Cells whose nearest points can be within `largest`: |Δcell| ≤ ⌈largest/size⌉ + 1
        // along each axis (the points sit anywhere inside their cells).
        let reach = ((largest / cell_size).ceil() as i64).saturating_add(1);
        let (cx, cy) = cell.key;
        let (first_column, last_column) = (cx.saturating_sub(reach), cx.saturating_add(reach));
        let (low, high) = (cy.saturating_sub(reach), cy.saturating_add(reach));
        let first = columns.partition_point(|column| column.0 < first_column);
        for &(_, start, end) in columns.get(first..).unwrap_or_default() {
            let Some(run) = cells.get(start..end) else {
                continue;
            };
            if run.first().is_some_and(|other| other.key.0 > last_column) {
                break;
            }
            let from = run.partition_point(|other| other.key.1 < low);
            for other in run.get(from..).unwrap_or_default() {
                if other.key.1 > high {
                    break;
                }
                if other.key == cell.key {
                    continue;
                }
                link_cells(points, members, grid.members(other), components, |a| {
                    thresholds.get(a).map(|t| t * t)
                });
            }
        }
    }
}

/// Groups the points by component, points by key, clusters by their first key.
fn canonical_clusters(
    count: usize,
    keys: &[PointRef],
    components: &mut UnionFind,
) -> Vec<Vec<usize>> {
    let mut by_root: Vec<Vec<usize>> = vec![Vec::new(); count];
    for index in 0..count {
        let root = components.find(index);
        if let Some(members) = by_root.get_mut(root) {
            members.push(index);
        }
    }
    let mut clusters: Vec<Vec<usize>> = by_root
        .into_iter()
        .filter(|members| !members.is_empty())
        .collect();
    let key_of = |index: &usize| keys.get(*index).copied();
    for members in &mut clusters {
        members.sort_by_key(key_of);
    }
    clusters.sort_by_key(|members| members.first().and_then(key_of));
    clusters
}

/// Joins every pair of points at most `threshold` apart, without testing every such pair:
/// points are bucketed into square cells of side `threshold / √2`, so all points of one
/// cell are within the threshold of each other and are joined directly; two cells at most
/// two cells apart along each axis are joined as soon as one pair of their points is close enough (and
/// skipped when already in one component). The components equal those of the full
/// pairwise test.
fn connect_within(points: &[[f64; 2]], threshold: f64, components: &mut UnionFind) {
    let grid = CellGrid::new(points, threshold / std::f64::consts::SQRT_2);
    connect_within_grid(points, &grid, threshold, components);
}

/// [`connect_within`] on a grid already built with cells `threshold / √2` wide.
fn connect_within_grid(
    points: &[[f64; 2]],
    grid: &CellGrid,
    threshold: f64,
    components: &mut UnionFind,
) {
    let threshold_sq = threshold * threshold;
    let cells = grid.cells();
    // Points of one cell are mutually within the threshold.
    for cell in cells {
        let members = grid.members(cell);
        if let Some((&(_, first), rest)) = members.split_first() {
            for &(_, other) in rest {
                components.union(first, other);
            }
        }
    }
    // Neighbouring cells later in the sorted order: same column with dy in 1..=2, and the
    // next two columns with dy in −2..=2 (cells two apart diagonally can still hold points
    // exactly `threshold` apart). Cells are sorted by (x, y), so
    // each column's candidates are one contiguous run, found with a cursor per column
    // offset that only moves forward.
    let mut cursors = [0usize; 3];
    for cell in cells {
        let members = grid.members(cell);
        if members.is_empty() {
            continue;
        }
        for (dx, cursor) in (0i64..=2).zip(cursors.iter_mut()) {
            let column = cell.key.0.saturating_add(dx);
            let (low, high) = if dx == 0 {
                (cell.key.1.saturating_add(1), cell.key.1.saturating_add(2))
            } else {
                (cell.key.1.saturating_sub(2), cell.key.1.saturating_add(2))
            };
            while cells
                .get(*cursor)
                .is_some_and(|other| other.key < (column, low))
            {
                *cursor += 1;
            }
            for other in cells.get(*cursor..).unwrap_or_default() {
                if other.key > (column, high) {
                    break;
                }
                link_cells(points, members, grid.members(other), components, |_| {
                    Some(threshold_sq)
                });
            }
        }
    }
}

/// Joins the components of two cells through their first pair `a ∈ members`,
/// `b ∈ others` with `|a − b|² ≤ threshold_sq(a)`; nothing when they are already one.
fn link_cells(
    points: &[[f64; 2]],
    members: &[((i64, i64), usize)],
    others: &[((i64, i64), usize)],
    components: &mut UnionFind,
    threshold_sq: impl Fn(usize) -> Option<f64>,
) {
    let (Some(&(_, representative)), Some(&(_, other_representative))) =
        (members.first(), others.first())
    else {
        return;
    };
    if components.find(representative) == components.find(other_representative) {
        return;
    }
    for &(_, a) in members {
        let (Some(pa), Some(limit)) = (points.get(a), threshold_sq(a)) else {
            continue;
        };
        for &(_, b) in others {
            let Some(pb) = points.get(b) else { continue };
            let (ex, ey) = (pa[0] - pb[0], pa[1] - pb[1]);
            if ex * ex + ey * ey <= limit {
                components.union(a, b);
                return;
            }
        }
    }
}

/// Disjoint sets with path halving and union by size.
struct UnionFind {
    parent: Vec<usize>,
    size: Vec<usize>,
}

impl UnionFind {
    fn new(count: usize) -> UnionFind {
        UnionFind {
            parent: (0..count).collect(),
            size: vec![1; count],
        }
    }

    fn find(&mut self, mut index: usize) -> usize {
        while let Some(&parent) = self.parent.get(index) {
            if parent == index {
                break;
            }
            let grandparent = self.parent.get(parent).copied().unwrap_or(parent);
            if let Some(slot) = self.parent.get_mut(index) {
                *slot = grandparent;
            }
            index = grandparent;
        }
        index
    }

    fn union(&mut self, a: usize, b: usize) {
        let (root_a, root_b) = (self.find(a), self.find(b));
        if root_a == root_b {
            return;
        }
        let size_a = self.size.get(root_a).copied().unwrap_or(1);
        let size_b = self.size.get(root_b).copied().unwrap_or(1);
        let (big, small) = if size_a >= size_b {
            (root_a, root_b)
        } else {
            (root_b, root_a)
        };
        if let Some(slot) = self.parent.get_mut(small) {
            *slot = big;
        }
        if let Some(slot) = self.size.get_mut(big) {
            *slot = size_a + size_b;
        }
    }
}
