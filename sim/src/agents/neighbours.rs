//! A uniform grid over the moving bodies of one behaviour step, for the planners'
//! neighbour queries: which bodies may lie within a distance of a point.
//!
//! Each driver looks for leaders within its IDM lookahead (60 m by default) or for
//! neighbours within the social-force cutoff (5 m). Testing every body made a step
//! O(n²) in the moving bodies: 45 % of the simulator's time on a generated 9×9 city with
//! 284 agents (BENCHMARKS.md). The grid is built once per step in O(n log n), and a query
//! visits the cells its disc overlaps.
//!
//! A query returns a *superset* of the bodies within the distance, in ascending index
//! order, and the planners keep their exact per-body tests. So the bodies a planner uses,
//! and the order in which it sums their forces, are those of the scan over every body:
//! the simulation stays the same bit for bit.

/// Body indices bucketed by grid cell.
#[derive(Clone, Debug, Default)]
pub(crate) struct NeighbourGrid {
    /// Cell side, metres (positive and finite, or the grid is not used).
    cell: f64,
    /// `(column, row, index)` of every body with a finite position, sorted.
    entries: Vec<(i64, i64, usize)>,
    /// Bodies whose position is not finite: every query returns them (the planners'
    /// distance tests never skip them either).
    unplaced: Vec<usize>,
    /// Number of bodies.
    len: usize,
}

impl NeighbourGrid {
    /// A grid of cells of side `cell` metres over `positions` (indexed as given). A cell
    /// that is not positive and finite makes a grid whose every query returns every body.
    pub(crate) fn new(positions: impl ExactSizeIterator<Item = [f64; 2]>, cell: f64) -> Self {
        let len = positions.len();
        let mut grid = NeighbourGrid {
            cell: if cell.is_finite() && cell > 0.0 {
                cell
            } else {
                0.0
            },
            entries: Vec::with_capacity(len),
            unplaced: Vec::new(),
            len,
        };
        for (index, p) in positions.enumerate() {
            match grid.cell_of(p) {
                Some((column, row)) => grid.entries.push((column, row, index)),
                None => grid.unplaced.push(index),
            }
        }
        grid.entries.sort_unstable();
        grid
    }

    fn cell_of(&self, p: [f64; 2]) -> Option<(i64, i64)> {
        if self.cell <= 0.0 || !(p[0].is_finite() && p[1].is_finite()) {
            return None;
        }
        // `as` saturates: positions beyond ±9e18 cells share the edge cells, which only
        // makes queries there return more.
        Some((
            (p[0] / self.cell).floor() as i64,
            (p[1] / self.cell).floor() as i64,
        ))
    }

    /// Every body that may lie within `distance` of `point` (all of them within it, maybe
    /// others), in ascending index order, into `out` (cleared first).
    pub(crate) fn near(&self, point: [f64; 2], distance: f64, out: &mut Vec<usize>) {
        out.clear();
        let everything = |out: &mut Vec<usize>| out.extend(0..self.len);
        // A distance that is not a number bounds nothing (the planners' tests keep every
        // body then).
        if distance.is_nan() {
            return everything(out);
        }
        // Padded far above rounding, so that a body the planners' own tests (with their
        // margins, `surely_beyond`) would keep is never in a cell the query skips.
        let reach = distance.max(0.0) * (1.0 + 1e-6) + 1e-3;
        let (Some(low), Some(high)) = (
            self.cell_of([point[0] - reach, point[1] - reach]),
            self.cell_of([point[0] + reach, point[1] + reach]),
        ) else {
            return everything(out);
        };
        let columns = high.0.saturating_sub(low.0).saturating_add(1);
        let rows = high.1.saturating_sub(low.1).saturating_add(1);
        // A disc wider than the bodies are many: testing them all is cheaper.
        if columns.saturating_mul(rows) > self.len as i64 {
            return everything(out);
        }
        for column in low.0..=high.0 {
            let start = self
                .entries
                .partition_point(|&(c, r, _)| (c, r) < (column, low.1));
            let end = self
                .entries
                .partition_point(|&(c, r, _)| (c, r) <= (column, high.1));
            if let Some(found) = self.entries.get(start..end) {
                out.extend(found.iter().map(|&(_, _, index)| index));
            }
        }
        out.extend(self.unplaced.iter().copied());
        out.sort_unstable();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Every body within `distance` of `point` by brute force, ascending.
    fn within(positions: &[[f64; 2]], point: [f64; 2], distance: f64) -> Vec<usize> {
        (0..positions.len())
            .filter(|&i| {
                let p = positions[i];
                !(p[0].is_finite() && p[1].is_finite())
                    || (p[0] - point[0]).hypot(p[1] - point[1]) <= distance
            })
            .collect()
    }

    #[test]
    fn a_query_returns_every_body_within_its_distance_in_index_order() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut positions: Vec<[f64; 2]> = (0..400)
            .map(|_| {
                [
                    rng.random_range(-500.0..500.0),
                    rng.random_range(-500.0..500.0),
                ]
            })
            .collect();
        // Bodies on cell borders, far away, and without a position.
        positions.extend([[0.0, 0.0], [-65.0, 65.0], [1e12, -1e12], [f64::NAN, 0.0]]);
        let grid = NeighbourGrid::new(positions.iter().copied(), 65.0);
        let mut out = Vec::new();
        for _ in 0..500 {
            let point = [
                rng.random_range(-600.0..600.0),
                rng.random_range(-600.0..600.0),
            ];
            let distance = rng.random_range(0.0..130.0);
            grid.near(point, distance, &mut out);
            let expected = within(&positions, point, distance);
            assert!(out.windows(2).all(|w| w[0] < w[1]), "not ascending");
            assert!(
                expected.iter().all(|i| out.binary_search(i).is_ok()),
                "missed {:?} near {point:?} within {distance}",
                expected
                    .iter()
                    .filter(|i| out.binary_search(i).is_err())
                    .collect::<Vec<_>>()
            );
            // And it prunes: a query of 5 m in a 1 km square visits a few cells only.
            if distance < 5.0 {
                assert!(out.len() < 40, "{} bodies for {distance} m", out.len());
            }
        }
        // A body without a position is in every answer, as the brute-force tests keep it.
        grid.near([0.0, 0.0], 1.0, &mut out);
        assert!(out.contains(&(positions.len() - 1)));
    }

    #[test]
    fn degenerate_queries_and_grids_fall_back_to_every_body() {
        let positions = [[0.0, 0.0], [10.0, 0.0], [1000.0, 0.0]];
        let mut out = Vec::new();
        // A query point without a position, an unbounded distance, a grid without cells.
        let grid = NeighbourGrid::new(positions.iter().copied(), 5.0);
        grid.near([f64::NAN, 0.0], 1.0, &mut out);
        assert_eq!(out, vec![0, 1, 2]);
        grid.near([0.0, 0.0], f64::INFINITY, &mut out);
        assert_eq!(out, vec![0, 1, 2]);
        grid.near([0.0, 0.0], 1e9, &mut out);
        assert_eq!(out, vec![0, 1, 2]);
        for cell in [0.0, -1.0, f64::NAN] {
            let grid = NeighbourGrid::new(positions.iter().copied(), cell);
            grid.near([0.0, 0.0], 1.0, &mut out);
            assert_eq!(out, vec![0, 1, 2], "cell {cell}");
        }
        // A small query near one end skips the far bodies.
        let mut positions = vec![[0.0, 0.0], [10.0, 0.0]];
        positions.extend((0..80).map(|i| [1000.0 + f64::from(i), 0.0]));
        let grid = NeighbourGrid::new(positions.iter().copied(), 20.0);
        grid.near([0.0, 0.0], 11.0, &mut out);
        assert_eq!(out, vec![0, 1]);
        // A distance that is not a number bounds nothing.
        grid.near([0.0, 0.0], f64::NAN, &mut out);
        assert_eq!(out, (0..positions.len()).collect::<Vec<_>>());
    }
}
