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
/// its max-pooled coarse bound.
#[derive(Clone, Debug)]
pub struct LikelihoodGrid {
    origin: [f64; 2],
    resolution: f64,
    width: i64,
    height: i64,
    block: i64,
    fine: Vec<u8>,
    coarse: Vec<u8>,
}

impl LikelihoodGrid {
    /// Rasterises the reference points within `config.max_range` of the sensor (the
    /// origin of their frame). `None` without such points, or when the grid would exceed
    /// a few million cells.
    pub fn new(points: &[[f64; 2]], config: &GlobalAlignmentConfig) -> Option<LikelihoodGrid> {
        let resolution = config.resolution;
        if !(resolution.is_finite() && resolution > 0.0) {
            return None;
        }
        let max_range_sq = config.max_range * config.max_range;
        let near = || {
            points.iter().filter(move |p| {
                p[0].is_finite() && p[1].is_finite() && p[0] * p[0] + p[1] * p[1] <= max_range_sq
            })
        };
        let (mut min_x, mut min_y) = (f64::INFINITY, f64::INFINITY);
        let (mut max_x, mut max_y) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
        for p in near() {
            min_x = min_x.min(p[0]);
            min_y = min_y.min(p[1]);
            max_x = max_x.max(p[0]);
            max_y = max_y.max(p[1]);
        }
        if !(min_x.is_finite() && max_x.is_finite()) {
            return None;
        }
        let block = config.block_cells.clamp(1, 64) as i64;
        // Margin: the kernel on both sides, and a block below the points (coarse cells
        // there bound fine cells inside).
        let margin = (KERNEL_RADIUS + block + 1) as f64 * resolution;
        let origin = [min_x - margin, min_y - margin];
        let width_f = ((max_x - min_x + 2.0 * margin) / resolution).ceil() + 1.0;
        let height_f = ((max_y - min_y + 2.0 * margin) / resolution).ceil() + 1.0;
        if !(width_f * height_f <= MAX_CELLS as f64) {
            return None;
        }
        let (width, height) = (width_f as i64, height_f as i64);
        let cells = (width * height) as usize;
        let mut fine = vec![0u8; cells];
        let mut coarse = vec![0u8; cells];
        for p in near() {
            let cx = ((p[0] - origin[0]) / resolution).floor() as i64;
            let cy = ((p[1] - origin[1]) / resolution).floor() as i64;
            for dy in -KERNEL_RADIUS..=KERNEL_RADIUS {
                for dx in -KERNEL_RADIUS..=KERNEL_RADIUS {
                    let value = kernel(dx * dx + dy * dy);
                    let (x, y) = (cx + dx, cy + dy);
                    if value > 0
                        && (0..width).contains(&x)
                        && (0..height).contains(&y)
                        && let Some(cell) = fine.get_mut((y * width + x) as usize)
                    {
                        *cell = (*cell).max(value);
                    }
                }
            }
            // Coarse cell (i, j) bounds the fine block [i, i + w) × [j, j + w): its value
            // from this return is the kernel at the block's offset nearest to the return.
            for j in (cy - KERNEL_RADIUS - block + 1)..=(cy + KERNEL_RADIUS) {
                let dy = nearest_offset(cy, j, block);
                for i in (cx - KERNEL_RADIUS - block + 1)..=(cx + KERNEL_RADIUS) {
                    let dx = nearest_offset(cx, i, block);
                    let value = kernel(dx * dx + dy * dy);
                    if value > 0
                        && (0..width).contains(&i)
                        && (0..height).contains(&j)
                        && let Some(cell) = coarse.get_mut((j * width + i) as usize)
                    {
                        *cell = (*cell).max(value);
                    }
                }
            }
        }
        Some(LikelihoodGrid {
            origin,
            resolution,
            width,
            height,
            block,
            fine,
            coarse,
        })
    }

    /// The cell of a point of the grid's frame.
    fn cell_of(&self, point: [f64; 2]) -> (i64, i64) {
        (
            ((point[0] - self.origin[0]) / self.resolution).floor() as i64,
            ((point[1] - self.origin[1]) / self.resolution).floor() as i64,
        )
    }

    fn value(grid: &[u8], width: i64, height: i64, x: i64, y: i64) -> u32 {
        if (0..width).contains(&x) && (0..height).contains(&y) {
            grid.get((y * width + x) as usize)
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
                Self::value(&self.fine, self.width, self.height, x, y)
            })
            .sum()
    }
}

/// The offset from `centre` to the cell of `[start, start + block)` nearest to it.
fn nearest_offset(centre: i64, start: i64, block: i64) -> i64 {
    centre.clamp(start, start + block - 1) - centre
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

/// One (rotation, translation block) candidate of the branch and bound.
#[derive(Clone, Copy)]
struct Candidate {
    bound: u32,
    /// Distance rank of the block's centre from the search centre (tie-break).
    rank: i64,
    rotation: usize,
    block_x: i64,
    block_y: i64,
}

/// Searches the pose of `samples` (current sensor frame, from [`sample_points`]) in the
/// reference grid around `centre`. `None` without samples.
pub fn align(
    grid: &LikelihoodGrid,
    samples: &[[f64; 2]],
    centre: Pose2,
    config: &GlobalAlignmentConfig,
) -> Option<Alignment> {
    if samples.is_empty() || !centre.is_finite() {
        return None;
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
    let side = 2 * offsets + 1;
    let block = grid.block;
    let blocks = (side + block - 1) / block;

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

    // Bounds of every (rotation, block).
    let mut candidates = Vec::with_capacity(cells.len() * (blocks * blocks) as usize);
    for (rotation, rotated) in cells.iter().enumerate() {
        let rotation_rank = (rotation as i64 - rotation_steps).abs();
        for block_y in 0..blocks {
            let oy = -offsets + block_y * block;
            for block_x in 0..blocks {
                let ox = -offsets + block_x * block;
                let bound = rotated
                    .iter()
                    .map(|&(x, y)| {
                        LikelihoodGrid::value(&grid.coarse, grid.width, grid.height, x + ox, y + oy)
                    })
                    .sum();
                let (mx, my) = (ox + block / 2, oy + block / 2);
                candidates.push(Candidate {
                    bound,
                    rank: mx.abs() + my.abs() + rotation_rank,
                    rotation,
                    block_x,
                    block_y,
                });
            }
        }
    }
    candidates.sort_unstable_by(|a, b| {
        b.bound
            .cmp(&a.bound)
            .then(a.rank.cmp(&b.rank))
            .then(a.rotation.cmp(&b.rotation))
            .then(a.block_y.cmp(&b.block_y))
            .then(a.block_x.cmp(&b.block_x))
    });

    // Best (score, distance rank from the centre, rotation, ox, oy).
    let mut best: Option<(u32, i64, usize, i64, i64)> = None;
    let width = block as usize;
    let mut scores = vec![0u32; width * width];
    for candidate in &candidates {
        if best.is_some_and(|(score, ..)| candidate.bound <= score) {
            break;
        }
        let Some(rotated) = cells.get(candidate.rotation) else {
            continue;
        };
        let ox0 = -offsets + candidate.block_x * block;
        let oy0 = -offsets + candidate.block_y * block;
        let nx = block.min(offsets + 1 - ox0).max(0);
        let ny = block.min(offsets + 1 - oy0).max(0);
        scores.iter_mut().for_each(|score| *score = 0);
        for &(x, y) in rotated {
            for dy in 0..ny {
                let cy = y + oy0 + dy;
                if !(0..grid.height).contains(&cy) {
                    continue;
                }
                let x0 = x + ox0;
                let row_start = cy * grid.width;
                // Fast path: the block's row lies inside the grid.
                if x0 >= 0 && x0 + nx <= grid.width {
                    let start = (row_start + x0) as usize;
                    if let (Some(row), Some(acc)) = (
                        grid.fine.get(start..start + nx as usize),
                        scores.get_mut((dy as usize) * width..(dy as usize) * width + nx as usize),
                    ) {
                        for (a, &v) in acc.iter_mut().zip(row) {
                            *a += u32::from(v);
                        }
                    }
                } else {
                    for dx in 0..nx {
                        let value =
                            LikelihoodGrid::value(&grid.fine, grid.width, grid.height, x0 + dx, cy);
                        if let Some(a) = scores.get_mut((dy as usize) * width + dx as usize) {
                            *a += value;
                        }
                    }
                }
            }
        }
        let rotation_rank = (candidate.rotation as i64 - rotation_steps).abs();
        for dy in 0..ny {
            for dx in 0..nx {
                let Some(&score) = scores.get((dy as usize) * width + dx as usize) else {
                    continue;
                };
                let (ox, oy) = (ox0 + dx, oy0 + dy);
                let rank = ox.abs() + oy.abs() + rotation_rank;
                let better = match best {
                    None => true,
                    Some((best_score, best_rank, ..)) => {
                        score > best_score || (score == best_score && rank < best_rank)
                    }
                };
                if better {
                    best = Some((score, rank, candidate.rotation, ox, oy));
                }
            }
        }
    }
    let (score, _, rotation, ox, oy) = best?;
    let delta = rotations.get(rotation).copied().unwrap_or(0.0);
    Some(Alignment {
        previous_from_current: Pose2::new(
            centre.x + ox as f64 * grid.resolution,
            centre.y + oy as f64 * grid.resolution,
            wrap_angle(centre.theta + delta),
        ),
        score,
        points: samples.len(),
    })
}
