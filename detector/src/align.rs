//! Global initial alignment without a prior: multi-resolution correlative scan matching
//! (Olson, "Real-Time Correlative Scan Matching", ICRA 2009), beyond the paper.
//!
//! The reference scan (scan k − 1) is rasterised once into a *fine* likelihood grid: each
//! cell holds a small integer score, 3 in a return's own cell falling to 0 two cells away
//! (a discretised, truncated kernel of the range noise). A *coarse* grid of the same
//! extent holds, in each cell `(i, j)`, the maximum of the fine grid over the block
//! `[i, i + w) × [j, j + w)` (Olson's max-pooled low-resolution table), so that the sum
//! of coarse values under the current points, shifted by a block's first translation,
//! bounds from above the fine score of every translation of that block.
//!
//! The search (current scan k, evenly subsampled, against the grid) runs over rotations
//! `centre.θ ± rotation_range` in `rotation_step`s and translations `centre ± translation_range`
//! in fine cells. Branch and bound: every (rotation, block) candidate is scored on the
//! coarse grid; candidates are expanded best bound first, each evaluating its `w × w`
//! translations on the fine grid; the search stops when no remaining bound exceeds the
//! best fine score. The result is the exhaustive search's optimum on that lattice at a
//! fraction of its cost. Ties are broken towards the centre (the prior): along an
//! unobservable direction (a bare corridor) the search keeps the prior.
//!
//! The result is accurate to about a cell and a rotation step; [`crate::register`] refines
//! it by ICP.

use crate::config::GlobalAlignmentConfig;
use crate::scan::{Pose2, wrap_angle};

/// The largest number of cells of one grid (two bytes each, both grids).
const MAX_CELLS: usize = 4_000_000;
/// Kernel radius, fine cells.
const KERNEL_RADIUS: i64 = 2;

/// Score of a fine cell at squared distance `d2` (cells²) from a return's cell.
fn kernel(d2: i64) -> u8 {
    match d2 {
        0 => 3,
        1..=2 => 2,
        3..=8 => 1,
        _ => 0,
    }
}

/// The reference scan rasterised for correlative matching: the fine likelihood grid and
/// its max-pooled coarser levels.
#[derive(Clone, Debug)]
pub struct LikelihoodGrid {
    origin: [f64; 2],
    resolution: f64,
    width: i64,
    height: i64,
    /// Level `l` bounds blocks of `blocks[l]` fine cells squared (`blocks[0] = 1`: the
    /// fine grid), each cell `(i, j)` the maximum of the fine grid over
    /// `[i, i + b) × [j, j + b)`.
    blocks: Vec<i64>,
    levels: Vec<Vec<u8>>,
}

impl LikelihoodGrid {
    /// Rasterises the reference points within `config.max_range` of the sensor (the
    /// origin of their frame), in beam order; `linked[i]` says that points `i` and
    /// `i + 1` lie on one surface, which is then drawn as a line between them (drawing
    /// returns alone would favour zero motion along a facade, whose returns lie metres
    /// apart at grazing angles: the current scan's returns would score best on the
    /// reference's own sampling pattern). `None` without such points, or when the grid
    /// would exceed a few million cells.
    pub fn new(
        points: &[[f64; 2]],
        linked: &[bool],
        config: &GlobalAlignmentConfig,
    ) -> Option<LikelihoodGrid> {
        let resolution = config.resolution;
        if !(resolution.is_finite() && resolution > 0.0) {
            return None;
        }
        let max_range_sq = config.max_range * config.max_range;
        let is_near = |p: &[f64; 2]| {
            p[0].is_finite() && p[1].is_finite() && p[0] * p[0] + p[1] * p[1] <= max_range_sq
        };
        let (mut min_x, mut min_y) = (f64::INFINITY, f64::INFINITY);
        let (mut max_x, mut max_y) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
        for p in points.iter().filter(|p| is_near(p)) {
            min_x = min_x.min(p[0]);
            min_y = min_y.min(p[1]);
            max_x = max_x.max(p[0]);
            max_y = max_y.max(p[1]);
        }
        if !(min_x.is_finite() && max_x.is_finite()) {
            return None;
        }
        let factor = config.block_cells.clamp(1, 16) as i64;
        let mut blocks = vec![1i64];
        for _ in 1..config.levels.clamp(1, 4) {
            let next = blocks.last().copied().unwrap_or(1) * factor;
            if next > 256 {
                break;
            }
            blocks.push(next);
        }
        let largest = blocks.last().copied().unwrap_or(1);
        // Margin: the kernel on both sides, and a largest block below the points (coarse
        // cells there bound fine cells inside).
        let margin = (KERNEL_RADIUS + largest + 1) as f64 * resolution;
        let origin = [min_x - margin, min_y - margin];
        let width_f = ((max_x - min_x + 2.0 * margin) / resolution).ceil() + 1.0;
        let height_f = ((max_y - min_y + 2.0 * margin) / resolution).ceil() + 1.0;
        let cells_f = width_f * height_f;
        if cells_f.is_nan() || cells_f > MAX_CELLS as f64 {
            return None;
        }
        let (width, height) = (width_f as i64, height_f as i64);
        let cells = (width * height) as usize;
        let mut fine = vec![0u8; cells];
        let mut splat = |p: [f64; 2]| {
            let cx = ((p[0] - origin[0]) / resolution).floor() as i64;
            let cy = ((p[1] - origin[1]) / resolution).floor() as i64;
            for dy in -KERNEL_RADIUS..=KERNEL_RADIUS {
                let y = cy + dy;
                if !(0..height).contains(&y) {
                    continue;
                }
                for dx in -KERNEL_RADIUS..=KERNEL_RADIUS {
                    let x = cx + dx;
                    let value = kernel(dx * dx + dy * dy);
                    if (0..width).contains(&x)
                        && let Some(cell) = fine.get_mut((y * width + x) as usize)
                    {
                        *cell = (*cell).max(value);
                    }
                }
            }
        };
        for (index, p) in points.iter().enumerate() {
            if !is_near(p) {
                continue;
            }
            splat(*p);
            let next = points.get(index + 1).filter(|q| is_near(q));
            if let (Some(q), Some(true)) = (next, linked.get(index).copied()) {
                let length = ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt();
                let steps = (length / resolution).ceil().min(10_000.0) as usize;
                for step in 1..steps {
                    let t = step as f64 / steps as f64;
                    splat([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]);
                }
            }
        }
        // The pyramid: level l's cell (i, j) is the maximum of level l − 1 over the
        // `factor × factor` cells (i + a·b, j + c·b), b the block of level l − 1 (rows,
        // then columns).
        let mut levels = vec![fine];
        for pair in blocks.windows(2) {
            let (Some(&below_block), Some(below)) = (pair.first(), levels.last()) else {
                break;
            };
            let mut rows = below.clone();
            let shift = below_block as usize;
            for row in 0..height as usize {
                let start = row * width as usize;
                let (Some(source), Some(target)) = (
                    below.get(start..start + width as usize),
                    rows.get_mut(start..start + width as usize),
                ) else {
                    continue;
                };
                for a in 1..factor as usize {
                    let Some(shifted) = source.get(a * shift..) else {
                        break;
                    };
                    for (t, &v) in target.iter_mut().zip(shifted) {
                        *t = (*t).max(v);
                    }
                }
            }
            let mut columns = rows.clone();
            let row_len = width as usize;
            for a in 1..factor as usize {
                let Some(shifted) = rows.get(a * shift * row_len..) else {
                    break;
                };
                for (t, &v) in columns.iter_mut().zip(shifted) {
                    *t = (*t).max(v);
                }
            }
            levels.push(columns);
        }
        Some(LikelihoodGrid {
            origin,
            resolution,
            width,
            height,
            blocks,
            levels,
        })
    }

    /// The cell of a point of the grid's frame.
    fn cell_of(&self, point: [f64; 2]) -> (i64, i64) {
        (
            ((point[0] - self.origin[0]) / self.resolution).floor() as i64,
            ((point[1] - self.origin[1]) / self.resolution).floor() as i64,
        )
    }

    /// Value of level `level` at cell `(x, y)` (0 outside).
    fn value(&self, level: usize, x: i64, y: i64) -> u32 {
        if (0..self.width).contains(&x) && (0..self.height).contains(&y) {
            self.levels
                .get(level)
                .and_then(|grid| grid.get((y * self.width + x) as usize))
                .map_or(0, |&value| u32::from(value))
        } else {
            0
        }
    }

    /// Fine score of `points` (current sensor frame) under `previous_from_current`.
    pub fn score(&self, points: &[[f64; 2]], previous_from_current: &Pose2) -> u32 {
        points
            .iter()
            .map(|p| {
                let (x, y) = self.cell_of(previous_from_current.transform_point(*p));
                self.value(0, x, y)
            })
            .sum()
    }
}

/// The best pose of the search and its fine score.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Alignment {
    /// The estimate of `previous_from_current`.
    pub previous_from_current: Pose2,
    /// Fine score (sum of cell values under the scored points).
    pub score: u32,
    /// Number of current points scored (the score is at most 3 per point).
    pub points: usize,
}

/// The current points used for matching: within `max_range`, evenly subsampled to at
/// most `max_points`.
pub fn sample_points(current: &[[f64; 2]], config: &GlobalAlignmentConfig) -> Vec<[f64; 2]> {
    let max_range_sq = config.max_range * config.max_range;
    let near: Vec<[f64; 2]> = current
        .iter()
        .copied()
        .filter(|p| {
            p[0].is_finite() && p[1].is_finite() && p[0] * p[0] + p[1] * p[1] <= max_range_sq
        })
        .collect();
    let stride = near.len().div_ceil(config.max_points.max(1)).max(1);
    near.into_iter().step_by(stride).collect()
}

/// Normal-space sampling (Rusinkiewicz and Levoy 2001): the current points within
/// `max_range`, bucketed by the direction of their normal (`None`: an isolated return, a
/// pole or a tree) into eight sectors of [0, π) plus one bucket, then taken evenly from
/// each bucket in turn up to `max_points`. The few returns that constrain motion along a
/// street (building ends, poles, the backs of parked cars) are kept, where even
/// subsampling would mostly keep the facades.
pub fn sample_points_by_normal(
    current: &[[f64; 2]],
    normals: &[Option<[f64; 2]>],
    config: &GlobalAlignmentConfig,
) -> Vec<[f64; 2]> {
    const SECTORS: usize = 8;
    let max_range_sq = config.max_range * config.max_range;
    let mut buckets: Vec<Vec<[f64; 2]>> = vec![Vec::new(); SECTORS + 1];
    for (index, p) in current.iter().enumerate() {
        if !(p[0].is_finite() && p[1].is_finite() && p[0] * p[0] + p[1] * p[1] <= max_range_sq) {
            continue;
        }
        let bucket = match normals.get(index).copied().flatten() {
            Some(n) => {
                let angle = n[1].atan2(n[0]).rem_euclid(std::f64::consts::PI);
                ((angle / std::f64::consts::PI * SECTORS as f64) as usize).min(SECTORS - 1)
            }
            None => SECTORS,
        };
        if let Some(b) = buckets.get_mut(bucket) {
            b.push(*p);
        }
    }
    let budget = config.max_points.max(1);
    let total: usize = buckets.iter().map(Vec::len).sum();
    if total <= budget {
        return buckets.concat();
    }
    // Water filling: each bucket gets an equal share, small buckets give their rest away.
    let mut quota = vec![0usize; buckets.len()];
    let mut remaining = budget;
    let mut open: Vec<usize> = (0..buckets.len())
        .filter(|&b| buckets.get(b).is_some_and(|v| !v.is_empty()))
        .collect();
    while remaining > 0 && !open.is_empty() {
        let share = (remaining / open.len()).max(1);
        let mut next = Vec::new();
        for &b in &open {
            let size = buckets.get(b).map_or(0, Vec::len);
            let Some(q) = quota.get_mut(b) else { continue };
            let take = share.min(size - *q).min(remaining);
            *q += take;
            remaining -= take;
            if *q < size {
                next.push(b);
            }
            if remaining == 0 {
                break;
            }
        }
        open = next;
    }
    let mut samples = Vec::with_capacity(budget);
    for (bucket, &q) in buckets.iter().zip(&quota) {
        if q == 0 {
            continue;
        }
        let stride = bucket.len() as f64 / q as f64;
        samples.extend((0..q).filter_map(|i| bucket.get((i as f64 * stride) as usize).copied()));
    }
    samples
}

/// A node of the branch and bound: a rotation and a block of translations
/// `[ox, ox + b) × [oy, oy + b)` (fine cells) at a pyramid level.
#[derive(Clone, Copy, PartialEq, Eq)]
struct Node {
    bound: u32,
    /// The smallest distance rank from the search centre of the block's poses.
    rank: i64,
    level: usize,
    rotation: usize,
    ox: i64,
    oy: i64,
}

impl Ord for Node {
    /// Best first: the highest bound, then the rank nearest the centre (a leaf pops
    /// before an equal-bound block only when no pose of the block is nearer the centre),
    /// then a fixed order.
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.bound
            .cmp(&other.bound)
            .then(other.rank.cmp(&self.rank))
            .then(other.level.cmp(&self.level))
            .then(other.rotation.cmp(&self.rotation))
            .then(other.oy.cmp(&self.oy))
            .then(other.ox.cmp(&self.ox))
    }
}

impl PartialOrd for Node {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

/// Smallest |o| over `[start, start + len)`.
fn min_abs(start: i64, len: i64) -> i64 {
    if start > 0 {
        start
    } else if start + len - 1 < 0 {
        -(start + len - 1)
    } else {
        0
    }
}

/// Searches the pose of `samples` (current sensor frame, from [`sample_points`]) in the
/// reference grid around `centre`. `None` without samples.
pub fn align(
    grid: &LikelihoodGrid,
    samples: &[[f64; 2]],
    centre: Pose2,
    config: &GlobalAlignmentConfig,
) -> Option<Alignment> {
    align_candidates(grid, samples, centre, config, &Candidates::BEST)
        .into_iter()
        .next()
}

/// Which optima of the search [`align_candidates`] returns besides the best.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Candidates {
    /// At most this many (at least 1: the best).
    pub count: usize,
    /// Each at least this far from every better one, in translation (metres) or in
    /// rotation (radians): a distinct optimum, not a neighbour of the same peak.
    pub separation: f64,
    /// Rotation separation, radians.
    pub rotation_separation: f64,
    /// Each with a fine score of at least this fraction of the best's.
    pub min_score: f64,
}

impl Candidates {
    /// The best alone ([`align`]).
    pub const BEST: Candidates = Candidates {
        count: 1,
        separation: f64::INFINITY,
        rotation_separation: f64::INFINITY,
        min_score: 1.0,
    };
}

/// The most nodes the search pops after its first leaf while looking for further
/// candidates (bounds the cost of a flat score landscape).
const MAX_EXTRA_POPS: usize = 20_000;

/// [`align`], continued past the optimum: the best pose and then, best first, up to
/// `candidates.count − 1` further leaves of the branch and bound that lie at least the
/// separation from every candidate before them and score at least `min_score` of the
/// best. The search keeps expanding nodes best bound first, so each candidate is the
/// optimum of the lattice outside the neighbourhoods of those before it (to the
/// separation; exact). Empty without samples.
pub fn align_candidates(
    grid: &LikelihoodGrid,
    samples: &[[f64; 2]],
    centre: Pose2,
    config: &GlobalAlignmentConfig,
    candidates: &Candidates,
) -> Vec<Alignment> {
    if samples.is_empty() || !centre.is_finite() {
        return Vec::new();
    }
    let step = config.rotation_step;
    let rotation_steps = if step.is_finite() && step > 0.0 {
        (config.rotation_range / step).floor().clamp(0.0, 1000.0) as i64
    } else {
        0
    };
    let offsets = (config.translation_range / grid.resolution)
        .floor()
        .clamp(0.0, 1000.0) as i64;
    let top = grid.blocks.len().saturating_sub(1);
    let top_block = grid.blocks.get(top).copied().unwrap_or(1);

    // Cells of the samples under each rotation (translation = centre's).
    let rotations: Vec<f64> = (-rotation_steps..=rotation_steps)
        .map(|index| index as f64 * step)
        .collect();
    let cells: Vec<Vec<(i64, i64)>> = rotations
        .iter()
        .map(|delta| {
            let pose = Pose2::new(centre.x, centre.y, centre.theta + delta);
            samples
                .iter()
                .map(|p| grid.cell_of(pose.transform_point(*p)))
                .collect()
        })
        .collect();
    let node = |level: usize, rotation: usize, ox: i64, oy: i64| -> Option<Node> {
        let block = *grid.blocks.get(level)?;
        let rotated = cells.get(rotation)?;
        let len_x = block.min(offsets + 1 - ox);
        let len_y = block.min(offsets + 1 - oy);
        if len_x <= 0 || len_y <= 0 {
            return None;
        }
        let values = grid.levels.get(level)?;
        let (width, height) = (grid.width, grid.height);
        let bound = rotated
            .iter()
            .map(|&(x, y)| {
                let (x, y) = (x + ox, y + oy);
                if x >= 0 && x < width && y >= 0 && y < height {
                    values
                        .get((y * width + x) as usize)
                        .map_or(0, |&value| u32::from(value))
                } else {
                    0
                }
            })
            .sum();
        let rotation_rank = (rotation as i64 - rotation_steps).abs();
        Some(Node {
            bound,
            rank: min_abs(ox, len_x) + min_abs(oy, len_y) + rotation_rank,
            level,
            rotation,
            ox,
            oy,
        })
    };

    let mut heap = std::collections::BinaryHeap::new();
    for rotation in 0..cells.len() {
        let mut oy = -offsets;
        while oy <= offsets {
            let mut ox = -offsets;
            while ox <= offsets {
                heap.extend(node(top, rotation, ox, oy));
                ox += top_block;
            }
            oy += top_block;
        }
    }
    // Best first: the first leaf popped is the optimum; later leaves come in the order of
    // their scores.
    let wanted = candidates.count.max(1);
    let separation = candidates.separation / grid.resolution;
    let rotation_separation = if step.is_finite() && step > 0.0 {
        candidates.rotation_separation / step
    } else {
        f64::INFINITY
    };
    let mut found: Vec<Node> = Vec::new();
    let mut extra_pops = 0usize;
    while let Some(current) = heap.pop() {
        if let Some(best) = found.first() {
            extra_pops += 1;
            if f64::from(current.bound) < candidates.min_score * f64::from(best.bound)
                || extra_pops > MAX_EXTRA_POPS
            {
                break;
            }
        }
        if current.level == 0 {
            let distinct = found.iter().all(|other| {
                let (dx, dy) = (
                    (current.ox - other.ox) as f64,
                    (current.oy - other.oy) as f64,
                );
                dx.hypot(dy) >= separation
                    || (current.rotation as f64 - other.rotation as f64).abs()
                        >= rotation_separation
            });
            if distinct {
                found.push(current);
                if found.len() >= wanted {
                    break;
                }
            }
            continue;
        }
        let child_level = current.level - 1;
        let (Some(&block), Some(&child)) =
            (grid.blocks.get(current.level), grid.blocks.get(child_level))
        else {
            continue;
        };
        let mut oy = current.oy;
        while oy < current.oy + block && oy <= offsets {
            let mut ox = current.ox;
            while ox < current.ox + block && ox <= offsets {
                heap.extend(node(child_level, current.rotation, ox, oy));
                ox += child;
            }
            oy += child;
        }
    }
    found
        .iter()
        .map(|node| {
            let delta = rotations.get(node.rotation).copied().unwrap_or(0.0);
            Alignment {
                previous_from_current: Pose2::new(
                    centre.x + node.ox as f64 * grid.resolution,
                    centre.y + node.oy as f64 * grid.resolution,
                    wrap_angle(centre.theta + delta),
                ),
                score: node.bound,
                points: samples.len(),
            }
        })
        .collect()
}
