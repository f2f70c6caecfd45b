//! Mixed pixels at depth edges (beyond the paper): finding the returns that lie on no
//! surface, which the pipeline leaves out of clustering.
//!
//! A laser beam has a footprint, not a point. When the footprint straddles a depth edge,
//! with part of it on a near object and part on the surface behind, an LMS200 reports a
//! range between the two (Ye and Borenstein 2002, "Characterization of a 2-D laser
//! scanner for mobile robot obstacle negotiation"; Tuley, Vandapel and Hebert 2005,
//! "Analysis and removal of artifacts in 3-D LADAR data"). The return is a phantom point
//! in the free space between the object and its background. Next to a walker it widens
//! the walker's cluster and moves its mean, and on its own it forms a cluster with no
//! correspondence.
//!
//! Return `i` is a *mixed pixel* when all of the following hold:
//! - its neighbours `i − 1` and `i + 1` are returns of the adjacent beams;
//! - its range lies strictly between theirs;
//! - it is at least `min_gap` from both of them;
//! - each neighbour continues its own surface: the jump from `i − 2` to `i − 1`, and the
//!   jump from `i + 1` to `i + 2`, are at most `max_neighbour_ratio` times the smaller of
//!   the two gaps around `i`.
//!
//! The last condition keeps a surface met at a grazing angle. Its consecutive ranges grow
//! in even steps, so each step is as large as the next one. A thin object in front of
//! both neighbours (a pole) is not between them, so it is kept too.

use crate::config::MixedPixelConfig;
use crate::scan::ScanReturn;

/// Whether each of `returns` (valid returns in beam order, as from
/// [`crate::Scan::returns`]) is a mixed pixel under `config` (see the module
/// documentation). All `false` when disabled.
///
/// ```
/// use detector::config::MixedPixelConfig;
/// use detector::mixed::mixed_pixels;
/// use detector::Scan;
///
/// // A wall at 4 m, an edge, a wall at 9 m; beam 3 reads 6.5 m, between the two.
/// let scan = Scan {
///     angle_min: 0.0,
///     angle_increment: 0.01,
///     range_min: 0.1,
///     range_max: 80.0,
///     ranges: vec![4.0, 4.0, 4.0, 6.5, 9.0, 9.0, 9.0],
///     ..Scan::default()
/// };
/// let flags = mixed_pixels(&scan.returns(), &MixedPixelConfig::default());
/// assert_eq!(flags, [false, false, false, true, false, false, false]);
/// ```
pub fn mixed_pixels(returns: &[ScanReturn], config: &MixedPixelConfig) -> Vec<bool> {
    let mut flags = vec![false; returns.len()];
    if !config.enabled {
        return flags;
    }
    for (index, flag) in flags.iter_mut().enumerate() {
        *flag = is_mixed(returns, index, config).unwrap_or(false);
    }
    flags
}

/// The test of the module documentation for `returns[index]`; `None` when a neighbour it
/// needs is missing (not a return of the adjacent beam).
fn is_mixed(returns: &[ScanReturn], index: usize, config: &MixedPixelConfig) -> Option<bool> {
    let centre = returns.get(index)?;
    // The return `offset` beams away, when it is there.
    let at = |offset: i64| -> Option<f64> {
        let position = usize::try_from(i64::try_from(index).ok()? + offset).ok()?;
        let r = returns.get(position)?;
        (i64::from(r.beam) == i64::from(centre.beam) + offset).then_some(r.range)
    };
    let (before2, before, after, after2) = (at(-2)?, at(-1)?, at(1)?, at(2)?);
    let r = centre.range;
    let between = (before < r && r < after) || (before > r && r > after);
    let gap = (r - before).abs().min((after - r).abs());
    let limit = config.max_neighbour_ratio * gap;
    Some(
        between
            && gap >= config.min_gap
            && (before - before2).abs() <= limit
            && (after2 - after).abs() <= limit,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Scan;

    fn flags(ranges: Vec<f32>) -> Vec<bool> {
        let scan = Scan {
            angle_min: 0.0,
            angle_increment: 0.5f64.to_radians(),
            range_min: 0.1,
            range_max: 80.0,
            ranges,
            ..Scan::default()
        };
        mixed_pixels(&scan.returns(), &MixedPixelConfig::default())
    }

    #[test]
    fn a_return_between_an_edge_and_its_background_is_mixed() {
        assert_eq!(
            flags(vec![3.0, 3.01, 3.0, 5.2, 8.0, 8.02, 8.01]),
            [false, false, false, true, false, false, false]
        );
        // Either way round (background first).
        assert_eq!(
            flags(vec![8.0, 8.02, 8.01, 5.2, 3.0, 3.01, 3.0]),
            [false, false, false, true, false, false, false]
        );
    }

    #[test]
    fn a_pole_a_grazing_wall_and_a_plain_edge_are_kept() {
        // A pole in front of a wall: nearer than both neighbours.
        assert!(!flags(vec![8.0, 8.0, 8.0, 2.0, 8.0, 8.0, 8.0]).contains(&true));
        // A wall at a grazing angle: the ranges grow in even steps of 0.6 m.
        assert!(!flags(vec![10.0, 10.6, 11.2, 11.8, 12.4, 13.0, 13.6]).contains(&true));
        // An edge without a return between its two sides.
        assert!(!flags(vec![3.0, 3.0, 3.0, 8.0, 8.0, 8.0]).contains(&true));
        // A step of less than `min_gap` is noise, not an edge.
        assert!(!flags(vec![3.0, 3.0, 3.0, 3.05, 3.1, 3.1, 3.1]).contains(&true));
    }

    #[test]
    fn without_both_neighbours_on_adjacent_beams_nothing_is_decided() {
        // Beam 2 has no return (REP 117: +inf), so beam 3 lacks its neighbour before.
        assert!(!flags(vec![3.0, 3.0, f32::INFINITY, 5.2, 8.0, 8.0, 8.0]).contains(&true));
        // The scan's first and last returns.
        assert!(!flags(vec![5.2, 8.0, 8.0, 8.0]).contains(&true));
    }

    #[test]
    fn disabled_flags_nothing() {
        let scan = Scan {
            angle_min: 0.0,
            angle_increment: 0.01,
            range_min: 0.1,
            range_max: 80.0,
            ranges: vec![3.0, 3.0, 3.0, 5.2, 8.0, 8.0, 8.0],
            ..Scan::default()
        };
        let off = MixedPixelConfig {
            enabled: false,
            ..MixedPixelConfig::default()
        };
        assert_eq!(mixed_pixels(&scan.returns(), &off), [false; 7]);
        assert_eq!(
            mixed_pixels(&scan.returns(), &MixedPixelConfig::default()),
            [false, false, false, true, false, false, false]
        );
    }
}
