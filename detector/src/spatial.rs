//! Spatial indices over 2-D points: a thin wrapper around kiddo's k-d tree for the
//! nearest-neighbour queries of ICP (Section II-B), and a uniform cell grid for the
//! fixed-radius queries of Euclidean clustering (Section II-A).
//!
//! Only finite points may be inserted; callers filter (the scan's REP 117 filtering and
//! finite transforms guarantee it).

use kiddo::{ImmutableKdTree, SquaredEuclidean};

/// A static k-d tree over a set of 2-D points; query answers are indices into that set.
pub struct PointTree {
    tree: Option<ImmutableKdTree<f64, 2>>,
    len: usize,
}

impl PointTree {
    /// Builds the tree. An empty set (or one kiddo cannot index) gives a tree that answers
    /// no query.
    pub fn new(points: &[[f64; 2]]) -> PointTree {
        let tree = if points.is_empty() {
            None
        } else {
            ImmutableKdTree::new_from_slice(points).ok()
        };
        PointTree {
            len: if tree.is_some() { points.len() } else { 0 },
            tree,
        }
    }

    /// The nearest indexed point: `(index, squared distance)`.
    pub fn nearest(&self, query: &[f64; 2]) -> Option<(usize, f64)> {
        let tree = self.tree.as_ref()?;
        let nearest = tree
            .query(query)
            .nearest_one::<SquaredEuclidean<f64>>()
            .execute();
        let index = usize::try_from(nearest.item).ok()?;
        (index < self.len).then_some((index, nearest.distance))
    }
}

/// Points bucketed into square cells of a fixed size.
pub struct CellGrid {
    /// `(cell, point index)`, sorted by cell then index.
    entries: Vec<((i64, i64), usize)>,
    /// The occupied cells in sorted order.
    cells: Vec<Cell>,
}

/// An occupied cell of a [`CellGrid`]: its integer coordinates and its entries.
pub struct Cell {
    /// Integer cell coordinates.
    pub key: (i64, i64),
    start: usize,
    end: usize,
}

impl CellGrid {
    /// Buckets the finite points into cells of `cell_size` (metres, positive and finite).
    pub fn new(points: &[[f64; 2]], cell_size: f64) -> CellGrid {
        let mut entries: Vec<((i64, i64), usize)> = points
            .iter()
            .enumerate()
            .filter(|(_, p)| p[0].is_finite() && p[1].is_finite())
            .map(|(index, p)| (cell_of(p, cell_size), index))
            .collect();
        sort_entries(&mut entries);
        let mut cells: Vec<Cell> = Vec::new();
        for (position, (key, _)) in entries.iter().enumerate() {
            match cells.last_mut() {
                Some(cell) if cell.key == *key => cell.end = position + 1,
                _ => cells.push(Cell {
                    key: *key,
                    start: position,
                    end: position + 1,
                }),
            }
        }
        CellGrid { entries, cells }
    }

    /// The occupied cells, sorted by key.
    pub fn cells(&self) -> &[Cell] {
        &self.cells
    }

    /// The entries `(cell, point index)` of a cell.
    pub fn members(&self, cell: &Cell) -> &[((i64, i64), usize)] {
        self.entries.get(cell.start..cell.end).unwrap_or_default()
    }
}

/// Sorts `(cell, index)` entries by cell, then index. When the cells' offsets from the
/// lowest fit 21 bits per axis and the indices 22 bits (a scan window spans a few hundred
/// cells), each entry is packed into one `u64` with the same order and sorted as such
/// (`CellGrid::new` went from 7.6 to 3.3 % of the detector's profile). Otherwise the
/// tuples are sorted.
fn sort_entries(entries: &mut [((i64, i64), usize)]) {
    const CELL_BITS: u32 = 21;
    const INDEX_BITS: u32 = 22;
    let Some(&((x0, y0), _)) = entries.first() else {
        return;
    };
    let (mut low, mut high) = ((x0, y0), (x0, y0));
    let mut largest_index = 0;
    for &((x, y), index) in entries.iter() {
        low = (low.0.min(x), low.1.min(y));
        high = (high.0.max(x), high.1.max(y));
        largest_index = largest_index.max(index);
    }
    let fits = |low: i64, high: i64| {
        high.checked_sub(low)
            .is_some_and(|span| span < 1 << CELL_BITS)
    };
    if !(fits(low.0, high.0) && fits(low.1, high.1) && largest_index < 1 << INDEX_BITS) {
        entries.sort_unstable();
        return;
    }
    // Offsets are in [0, 2²¹) and indices in [0, 2²²): the casts are exact.
    let mut packed: Vec<u64> = entries
        .iter()
        .map(|&((x, y), index)| {
            (((x - low.0) as u64) << (CELL_BITS + INDEX_BITS))
                | (((y - low.1) as u64) << INDEX_BITS)
                | index as u64
        })
        .collect();
    packed.sort_unstable();
    let cell_mask = (1u64 << CELL_BITS) - 1;
    let index_mask = (1u64 << INDEX_BITS) - 1;
    for (entry, key) in entries.iter_mut().zip(&packed) {
        let x = (key >> (CELL_BITS + INDEX_BITS)) as i64 + low.0;
        let y = ((key >> INDEX_BITS) & cell_mask) as i64 + low.1;
        *entry = ((x, y), (key & index_mask) as usize);
    }
}

fn cell_of(point: &[f64; 2], cell_size: f64) -> (i64, i64) {
    // `as` saturates for out-of-range floats; points are finite here.
    (
        (point[0] / cell_size).floor() as i64,
        (point[1] / cell_size).floor() as i64,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The packed sort gives the tuples' own order, and wide spans fall back to it.
    #[test]
    fn packed_sort_orders_entries_as_the_tuples_do() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for span in [1i64, 3, 50, 1 << 20, (1 << 21) - 1, 1 << 21, i64::MAX] {
            let mut entries: Vec<((i64, i64), usize)> = (0..500)
                .map(|index| {
                    let x = rng.random_range(-span / 2..=span / 2);
                    let y = rng.random_range(-span / 2..=span / 2);
                    ((x, y), 499 - index)
                })
                .collect();
            let mut expected = entries.clone();
            expected.sort_unstable();
            sort_entries(&mut entries);
            assert_eq!(entries, expected, "span {span}");
        }
        let mut extremes = vec![((i64::MAX, 0), 1), ((i64::MIN, 0), 0), ((0, -1), 2)];
        sort_entries(&mut extremes);
        assert_eq!(
            extremes,
            vec![((i64::MIN, 0), 0), ((0, -1), 2), ((i64::MAX, 0), 1)]
        );
    }
}
