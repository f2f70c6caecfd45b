//! Global assignment of observations to tracks: the Hungarian (Kuhn–Munkres) method.
//!
//! The tracker ([`crate::track`]) associates globally rather than greedily: among the
//! pairs that pass the statistical gate it picks the assignment with the **largest number
//! of pairs** and, among those, the **smallest total cost** (the sum of the pairs'
//! Mahalanobis distances): global nearest neighbour (GNN).
//!
//! [`min_cost_assignment`] solves a dense rectangular problem with forbidden entries by the
//! shortest-augmenting-path form of the Hungarian method with row and column potentials
//! (Kuhn 1955, Munkres 1957; the O(n²m) formulation of Jonker–Volgenant), after replacing
//! each forbidden entry by a cost larger than any assignment of allowed entries could sum
//! to, so that the optimum uses as few of them as possible (they are dropped afterwards).
//!
//! [`gated_assignment`] takes the sparse list of gated pairs, splits it into the connected
//! components of the bipartite gate graph (union–find) and solves each component
//! separately: in a street scene most components are one track and one observation, so
//! the cost is nearly linear in the number of pairs instead of cubic in the number of
//! tracks.
//!
//! Deterministic: no hashing, no randomness; ties are broken towards the lower column
//! index within the augmenting-path search, and components are solved in the order of
//! their lowest row.

/// Minimum-cost assignment of rows to columns of a dense `rows × cols` matrix stored
/// row-major in `costs` (`costs[r * cols + c]`); `None` or a non-finite value forbids a
/// pair. Returns, for each row, its column or `None`.
///
/// The result has as many pairs as possible and, among such assignments, the smallest
/// sum of costs. A `costs` slice shorter than `rows * cols` treats the missing entries as
/// forbidden.
pub fn min_cost_assignment(costs: &[Option<f64>], rows: usize, cols: usize) -> Vec<Option<usize>> {
    let mut result = vec![None; rows];
    if rows == 0 || cols == 0 {
        return result;
    }
    let entry = |r: usize, c: usize| -> Option<f64> {
        costs
            .get(r.checked_mul(cols)?.checked_add(c)?)
            .copied()
            .flatten()
            .filter(|cost| cost.is_finite())
    };
    // Shift costs to be non-negative and choose the penalty of a forbidden entry: larger
    // than the largest possible sum of allowed entries of any assignment.
    let mut lowest = f64::INFINITY;
    let mut highest = f64::NEG_INFINITY;
    for r in 0..rows {
        for c in 0..cols {
            if let Some(cost) = entry(r, c) {
                lowest = lowest.min(cost);
                highest = highest.max(cost);
            }
        }
    }
    if !lowest.is_finite() {
        return result; // nothing allowed
    }
    let span = (highest - lowest).max(0.0);
    let pairs = rows.min(cols) as f64;
    let forbidden = (span + 1.0) * (pairs + 1.0);
    // The algorithm wants rows ≤ columns: transpose otherwise.
    let transposed = rows > cols;
    let (n, m) = if transposed {
        (cols, rows)
    } else {
        (rows, cols)
    };
    let matrix: Vec<f64> = (0..n)
        .flat_map(|i| (0..m).map(move |j| (i, j)))
        .map(|(i, j)| {
            let value = if transposed { entry(j, i) } else { entry(i, j) };
            value.map_or(forbidden, |cost| cost - lowest)
        })
        .collect();
    let Some(row_to_col) = hungarian(&matrix, n, m) else {
        return result;
    };
    for (i, column) in row_to_col.into_iter().enumerate() {
        let Some(j) = column else { continue };
        let (r, c) = if transposed { (j, i) } else { (i, j) };
        if entry(r, c).is_some()
            && let Some(slot) = result.get_mut(r)
        {
            *slot = Some(c);
        }
    }
    result
}

/// The shortest-augmenting-path Hungarian method on a dense `n × m` matrix (`n ≤ m`,
/// row-major, all entries finite and non-negative): the column of each row in a
/// minimum-cost assignment of all rows. `None` only on inconsistent input sizes.
fn hungarian(matrix: &[f64], n: usize, m: usize) -> Option<Vec<Option<usize>>> {
    if n > m || matrix.len() < n.checked_mul(m)? {
        return None;
    }
    // 1-based as in the classical statement: index 0 is the virtual source column/row.
    let mut u = vec![0.0f64; n + 1];
    let mut v = vec![0.0f64; m + 1];
    let mut owner = vec![0usize; m + 1]; // owner[j]: row (1-based) matched to column j, 0 = none
    let mut way = vec![0usize; m + 1];
    let mut min_slack = vec![f64::INFINITY; m + 1];
    let mut used = vec![false; m + 1];
    for row in 1..=n {
        *owner.get_mut(0)? = row;
        let mut j0 = 0usize;
        min_slack
            .iter_mut()
            .for_each(|slack| *slack = f64::INFINITY);
        used.iter_mut().for_each(|flag| *flag = false);
        loop {
            *used.get_mut(j0)? = true;
            let i0 = *owner.get(j0)?;
            let u_i0 = *u.get(i0)?;
            let mut delta = f64::INFINITY;
            let mut j1 = 0usize;
            for j in 1..=m {
                if *used.get(j)? {
                    continue;
                }
                let cost = *matrix.get((i0 - 1) * m + (j - 1))?;
                let reduced = cost - u_i0 - *v.get(j)?;
                let slack = min_slack.get_mut(j)?;
                if reduced < *slack {
                    *slack = reduced;
                    *way.get_mut(j)? = j0;
                }
                if *slack < delta {
                    delta = *slack;
                    j1 = j;
                }
            }
            if j1 == 0 || !delta.is_finite() {
                return None; // cannot happen with finite entries
            }
            for j in 0..=m {
                if *used.get(j)? {
                    let i = *owner.get(j)?;
                    *u.get_mut(i)? += delta;
                    *v.get_mut(j)? -= delta;
                } else {
                    *min_slack.get_mut(j)? -= delta;
                }
            }
            j0 = j1;
            if *owner.get(j0)? == 0 {
                break;
            }
        }
        // Augment along the alternating path back to the virtual column 0.
        loop {
            let j1 = *way.get(j0)?;
            *owner.get_mut(j0)? = *owner.get(j1)?;
            j0 = j1;
            if j0 == 0 {
                break;
            }
        }
    }
    let mut row_to_col = vec![None; n];
    for j in 1..=m {
        let i = *owner.get(j)?;
        if i > 0 {
            *row_to_col.get_mut(i - 1)? = Some(j - 1);
        }
    }
    Some(row_to_col)
}

/// Assignment over a sparse set of allowed pairs `(row, col, cost)` (the gated pairs):
/// the same optimum as [`min_cost_assignment`] on the dense matrix with every other pair
/// forbidden, solved per connected component of the pair graph. Returns the chosen pairs
/// `(row, col)` sorted by row. Pairs with an index outside `rows`/`cols` or a non-finite
/// cost are ignored; of duplicate pairs the cheapest counts.
pub fn gated_assignment(
    rows: usize,
    cols: usize,
    pairs: &[(usize, usize, f64)],
) -> Vec<(usize, usize)> {
    let valid: Vec<(usize, usize, f64)> = pairs
        .iter()
        .copied()
        .filter(|&(r, c, cost)| r < rows && c < cols && cost.is_finite())
        .collect();
    if valid.is_empty() {
        return Vec::new();
    }
    // Union–find over rows (0..rows) and columns (rows..rows + cols).
    let mut parent: Vec<usize> = (0..rows + cols).collect();
    fn find(parent: &mut [usize], mut x: usize) -> usize {
        while let Some(&p) = parent.get(x) {
            if p == x {
                break;
            }
            let grand = parent.get(p).copied().unwrap_or(p);
            if let Some(slot) = parent.get_mut(x) {
                *slot = grand;
            }
            x = grand;
        }
        x
    }
    for &(r, c, _) in &valid {
        let a = find(&mut parent, r);
        let b = find(&mut parent, rows + c);
        if a != b {
            // The smaller index becomes the root: deterministic.
            let (low, high) = if a < b { (a, b) } else { (b, a) };
            if let Some(slot) = parent.get_mut(high) {
                *slot = low;
            }
        }
    }
    // Group the pairs by component root (a row index: every component has a row).
    let mut by_root: Vec<(usize, usize, usize, f64)> = valid
        .iter()
        .map(|&(r, c, cost)| (find(&mut parent, r), r, c, cost))
        .collect();
    by_root.sort_by(|a, b| {
        a.0.cmp(&b.0)
            .then(a.1.cmp(&b.1))
            .then(a.2.cmp(&b.2))
            .then(a.3.total_cmp(&b.3))
    });
    let mut chosen = Vec::new();
    let mut start = 0;
    while start < by_root.len() {
        let root = by_root.get(start).map_or(0, |p| p.0);
        let end = by_root.get(start..).map_or(start, |rest| {
            start + rest.iter().take_while(|p| p.0 == root).count()
        });
        let component = by_root.get(start..end).unwrap_or_default();
        start = end.max(start + 1);
        if let [(_, r, c, _)] = component {
            chosen.push((*r, *c));
            continue;
        }
        // Local indices, in increasing global order.
        let mut local_rows: Vec<usize> = component.iter().map(|p| p.1).collect();
        local_rows.dedup();
        let mut local_cols: Vec<usize> = component.iter().map(|p| p.2).collect();
        local_cols.sort_unstable();
        local_cols.dedup();
        let (n, m) = (local_rows.len(), local_cols.len());
        let mut dense = vec![None; n * m];
        for &(_, r, c, cost) in component {
            let (Ok(i), Ok(j)) = (local_rows.binary_search(&r), local_cols.binary_search(&c))
            else {
                continue;
            };
            if let Some(slot) = dense.get_mut(i * m + j) {
                *slot = Some(slot.map_or(cost, |old: f64| old.min(cost)));
            }
        }
        for (i, column) in min_cost_assignment(&dense, n, m).into_iter().enumerate() {
            if let (Some(j), Some(&r)) = (column, local_rows.get(i))
                && let Some(&c) = local_cols.get(j)
            {
                chosen.push((r, c));
            }
        }
    }
    chosen.sort_unstable();
    chosen
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_classic() {
        // The classical 3×3 example: optimum 5 (rows → 1, 0, 2).
        let costs: Vec<Option<f64>> = [4.0, 1.0, 3.0, 2.0, 0.0, 5.0, 3.0, 2.0, 2.0]
            .into_iter()
            .map(Some)
            .collect();
        assert_eq!(
            min_cost_assignment(&costs, 3, 3),
            vec![Some(1), Some(0), Some(2)]
        );
    }

    #[test]
    fn forbidden_entries_maximise_cardinality_first() {
        // Row 0 could take column 0 cheaply, but then row 1 (only column 0 allowed) would
        // be unassigned: two pairs beat one cheaper pair.
        let costs = vec![Some(0.0), Some(10.0), Some(1.0), None];
        assert_eq!(min_cost_assignment(&costs, 2, 2), vec![Some(1), Some(0)]);
    }

    #[test]
    fn rectangular_both_ways() {
        let wide = vec![Some(5.0), Some(1.0), Some(3.0)];
        assert_eq!(min_cost_assignment(&wide, 1, 3), vec![Some(1)]);
        let tall = vec![Some(5.0), Some(1.0), Some(3.0)];
        assert_eq!(min_cost_assignment(&tall, 3, 1), vec![None, Some(0), None]);
        assert!(min_cost_assignment(&[], 0, 4).is_empty());
        assert_eq!(min_cost_assignment(&[None, None], 2, 1), vec![None, None]);
    }
}
