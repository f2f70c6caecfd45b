//! Object consensus on a registration (beyond the paper): the static world is the motion
//! most *objects* agree on, not the motion most *points* agree on.
//!
//! ICP weighs every return alike, so an object close to the sensor, with many returns,
//! outweighs distant poles and building ends. A car driving beside or ahead of the ego at
//! nearly its speed is such an object: along a street whose facades leave the forward
//! direction weakly constrained, its returns pull the estimate towards its own motion,
//! and through the constant-velocity prior the bias feeds itself scan after scan
//! (`fast-boulevard`: the estimated forward motion falls from 0.445 to 0.06 m per scan
//! over 12 s).
//!
//! After ICP, the current scan is cut into segments (consecutive returns closer than
//! `max(segment_distance, segment_range_factor × range)`). Each segment with enough pairs
//! gets its own translation correction `δ_c` from the last iteration's nearest-neighbour
//! pairs (before the outlier gate, within the maximum correspondence distance): the
//! point-to-line least squares `H_c δ = −g_c`, `H_c = Σ n nᵀ`, `g_c = Σ n nᵀ (q − a)`
//! (a pair without a reference normal adds the identity and `q − a`), solved along the
//! eigenvectors of `H_c` whose eigenvalue is at least `min_information` (its *informative*
//! directions: a facade only speaks along its normal). A segment is *consistent* with a
//! correction `δ` when `|uᵀ(δ − δ_c)| ≤ tolerance` along each of its informative
//! directions `u`.
//!
//! Each segment's own correction is a hypothesis, beside no correction. A hypothesis's
//! support is the number of segments consistent with it: one vote per object, however many
//! returns it has. A segment that says nothing about the direction in which two
//! hypotheses differ (a facade, for two hypotheses along it) supports both, so only the
//! objects that can tell them apart decide. When the best hypothesis has at least
//! `min_advantage` more supporters than no correction, the correction becomes the least
//! squares over its supporters and ICP is run again from the corrected estimate with a
//! tight outlier gate, on the returns of the consistent segments only.
//!
//! Along a direction fewer than `min_objects` of the chosen correction's supporters
//! constrain (`Ballot::object_information`: the eigenvalues of `Σ u uᵀ` over their
//! informative directions count the objects), [`crate::register`] keeps the trusted prior's
//! translation: one car ahead is not evidence enough to change the ego's speed. The prior
//! is trusted while its expected error is at most `hold_max_spread`; after a failure the
//! pipeline passes the last motion registered from a trusted prior instead, and a
//! re-acquisition keeps it only when the two agree in rotation within 5°.
//!
//! **The fine vote.** The vote cannot tell apart hypotheses closer than `tolerance`: at
//! walking pace (0.037 m per scan at 37.5 Hz) the static world and walkers pacing the ego
//! are that close, and ICP settles between them, nearer whichever has more returns. When
//! the vote keeps the estimate, the fine vote looks for the mode of the segments'
//! corrections under Tukey's biweight kernel of width `fine_scale`: the density at `δ` is
//! `Σ (1 − (uᵀδ − δ_c,u)²/s²)²` over the informative directions of all segments (terms
//! with `|uᵀδ − δ_c,u| ≥ s` add nothing). Mean shift (iteratively reweighted least squares
//! with those weights) runs from the three densest of: no correction, the prior's
//! correction and each segment's own correction; the densest end point wins if it beats no
//! correction by `fine_margin`, and moves the estimate along the directions its weights
//! constrain by at least `min_objects`. It is a robust M-estimate with one vote per object
//! (Tukey's biweight), run from several starts because the density has several modes.
//!
//! A trusted prior (the constant-velocity guess or odometry) votes too, with weight
//! `fine_prior_weight` at its own correction, so that a scene split evenly between the
//! static world and a group moving with the ego keeps the motion of the scans before. Its
//! vote is withdrawn ([`crate::pipeline`]) while the fine vote without it has disagreed
//! with the vote with it by more than `fine_prior_max_disagreement`, averaged over about
//! ten scans: data that keep contradicting the prior in one direction mean the ego
//! changed speed. While it votes there, it also votes in the vote above, as
//! `coarse_prior_weight` supporters of the hypotheses within `tolerance` of its correction:
//! two slower cars ahead that outvote the static world by the bare `min_advantage` in one
//! scan no longer carry the estimate (and through the prior, the scans after) with them.
//!
//! The cost is linear in the pairs plus quadratic in the (few) segments: the pairs are
//! ICP's own, so no nearest-neighbour search is repeated.

use crate::config::ConsensusConfig;

/// One nearest-neighbour pair as the consensus sees it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Row {
    /// Index of the current point's segment ([`segment_ids`]).
    pub segment: usize,
    /// Current point (mapped into the reference frame by the estimate) minus its reference
    /// point, metres.
    pub residual: [f64; 2],
    /// The reference point's unit normal, when it has one.
    pub normal: Option<[f64; 2]>,
}

/// The outcome of a vote that changes the estimate.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Verdict {
    /// Translation to apply, in the reference frame, to the current points mapped by the
    /// estimate, metres.
    pub correction: [f64; 2],
    /// Per segment: whether it supports the correction (segments without a vote count as
    /// supporting).
    pub consistent: Vec<bool>,
    /// Supporters of the correction and of no correction.
    pub support: (usize, usize),
}

/// Segment index of each point of `points_in_order` (one scan's returns in beam order):
/// a new segment starts where consecutive points are farther apart than
/// `max(segment_distance, segment_range_factor × range)`.
pub(crate) fn segment_ids(points_in_order: &[[f64; 2]], config: &ConsensusConfig) -> Vec<usize> {
    let mut ids = Vec::with_capacity(points_in_order.len());
    let mut segment = 0usize;
    let mut previous: Option<[f64; 2]> = None;
    for point in points_in_order {
        if let Some(p) = previous {
            let range = (point[0] * point[0] + point[1] * point[1]).sqrt();
            let limit = config
                .segment_distance
                .max(config.segment_range_factor * range);
            if (point[0] - p[0]).hypot(point[1] - p[1]) > limit {
                segment += 1;
            }
        }
        ids.push(segment);
        previous = Some(*point);
    }
    ids
}

/// One segment's normal equations and its own correction.
#[derive(Clone, Copy, Default)]
struct Segment {
    /// `H = Σ n nᵀ` as (xx, xy, yy), over the rows used (see [`Segment::solve`]).
    h: [f64; 3],
    /// `g = Σ n nᵀ r`, over the rows used.
    g: [f64; 2],
    rows: usize,
    /// The same sums over the pairs without a reference normal (`n nᵀ` = identity).
    point_h: [f64; 3],
    point_g: [f64; 2],
    point_rows: usize,
    /// Informative unit directions and the correction's component along each.
    directions: [Option<([f64; 2], f64)>; 2],
}

impl Segment {
    fn add(&mut self, row: &Row) {
        let r = row.residual;
        match row.normal {
            Some(n) => {
                let along = n[0] * r[0] + n[1] * r[1];
                self.h[0] += n[0] * n[0];
                self.h[1] += n[0] * n[1];
                self.h[2] += n[1] * n[1];
                self.g[0] += n[0] * along;
                self.g[1] += n[1] * along;
                self.rows += 1;
            }
            None => {
                self.point_h[0] += 1.0;
                self.point_h[2] += 1.0;
                self.point_g[0] += r[0];
                self.point_g[1] += r[1];
                self.point_rows += 1;
            }
        }
    }

    /// Fills `directions`: the eigenvectors of `H` with an eigenvalue of at least
    /// `min_information`, and the correction `−(uᵀ g)/λ` along each. A segment with
    /// normals votes with them only: its pairs without a normal are the returns a line
    /// fit could not take, far down a facade at grazing angles, where point-to-point
    /// distances favour no motion along it. A segment without any (a pole, a trunk) votes
    /// with its point-to-point pairs.
    fn solve(&mut self, min_pairs: usize, min_information: f64) {
        if self.rows == 0 {
            self.h = self.point_h;
            self.g = self.point_g;
            self.rows = self.point_rows;
        }
        if self.rows < min_pairs {
            return;
        }
        for (index, (lambda, u)) in eigen(self.h).into_iter().enumerate() {
            if let Some(slot) = self.directions.get_mut(index) {
                *slot = (lambda >= min_information && lambda > 0.0)
                    .then(|| (u, -(u[0] * self.g[0] + u[1] * self.g[1]) / lambda));
            }
        }
    }

    fn votes(&self) -> bool {
        self.directions.iter().any(Option::is_some)
    }

    fn consistent(&self, correction: [f64; 2], tolerance: f64) -> bool {
        self.directions.iter().flatten().all(|(u, along)| {
            (u[0] * correction[0] + u[1] * correction[1] - along).abs() <= tolerance
        })
    }

    /// The segment's own correction (the minimum-norm one along uninformative directions).
    fn correction(&self) -> [f64; 2] {
        self.directions
            .iter()
            .flatten()
            .fold([0.0, 0.0], |c, (u, along)| {
                [c[0] + u[0] * along, c[1] + u[1] * along]
            })
    }
}

/// Eigenpairs of the symmetric 2×2 matrix (xx, xy, yy), largest first.
pub(crate) fn eigen(h: [f64; 3]) -> [(f64, [f64; 2]); 2] {
    let [a, b, c] = h;
    let half_trace = 0.5 * (a + c);
    let radius = (0.25 * (a - c) * (a - c) + b * b).sqrt();
    // The major axis's angle; the minor one is perpendicular.
    let angle = 0.5 * (2.0 * b).atan2(a - c);
    let (s, co) = angle.sin_cos();
    [
        (half_trace + radius, [co, s]),
        ((half_trace - radius).max(0.0), [-s, co]),
    ]
}

/// The segments of one registration, ready to vote ([`Ballot::vote`]) and to say how many
/// objects constrain each direction ([`Ballot::object_information`]).
pub(crate) struct Ballot<'a> {
    table: Vec<Segment>,
    voters: Vec<usize>,
    config: &'a ConsensusConfig,
}

impl<'a> Ballot<'a> {
    /// Collects `rows` (each segment index below `segments`).
    pub(crate) fn new(rows: &[Row], segments: usize, config: &'a ConsensusConfig) -> Ballot<'a> {
        let mut table = vec![Segment::default(); segments];
        for row in rows {
            if let Some(segment) = table.get_mut(row.segment) {
                segment.add(row);
            }
        }
        let voters: Vec<usize> = (0..segments)
            .filter(|&index| {
                table.get_mut(index).is_some_and(|segment| {
                    segment.solve(config.min_pairs, config.min_information);
                    segment.votes()
                })
            })
            .collect();
        Ballot {
            table,
            voters,
            config,
        }
    }

    fn support(&self, correction: [f64; 2]) -> usize {
        self.voters
            .iter()
            .filter(|&&index| {
                self.table
                    .get(index)
                    .is_some_and(|s| s.consistent(correction, self.config.tolerance))
            })
            .count()
    }

    /// `Σ u uᵀ` over the informative directions of the voters that agree with
    /// `correction`, as (xx, xy, yy): its eigenvalue along a direction is about the number
    /// of objects that support the corrected estimate along it.
    pub(crate) fn object_information(&self, correction: [f64; 2]) -> [f64; 3] {
        let mut m = [0.0; 3];
        for segment in self
            .voters
            .iter()
            .filter_map(|&index| self.table.get(index))
            .filter(|segment| segment.consistent(correction, self.config.tolerance))
        {
            for (u, _) in segment.directions.iter().flatten() {
                m[0] += u[0] * u[0];
                m[1] += u[0] * u[1];
                m[2] += u[1] * u[1];
            }
        }
        m
    }

    /// The fine vote, for corrections smaller than the vote's tolerance: the mode of the
    /// voters' corrections under a kernel of width `fine_scale` (mean shift from the
    /// [`FINE_STARTS`] densest of no correction, the prior and each voter's own
    /// correction), when it is denser than no correction by `fine_margin`. `prior`: the
    /// prior's correction and its weight as a voter. Returns the correction along the
    /// directions at least `min_objects` of the mode's weight constrains.
    pub(crate) fn fine(&self, prior: Option<([f64; 2], f64)>) -> Option<[f64; 2]> {
        let config = self.config;
        let scale = config.fine_scale;
        if scale <= 0.0 {
            return None;
        }
        let directions: Vec<([f64; 2], f64)> = self
            .voters
            .iter()
            .filter_map(|&index| self.table.get(index))
            .flat_map(|segment| segment.directions.iter().flatten().copied())
            .collect();
        let density = |c: [f64; 2]| fine_density(&directions, prior, c, scale);
        let baseline = density([0.0, 0.0]);
        let mut best = ([0.0, 0.0], baseline);
        let mut starts: Vec<([f64; 2], f64)> = std::iter::once([0.0, 0.0])
            .chain(prior.map(|(p, _)| p))
            .chain(
                self.voters
                    .iter()
                    .filter_map(|&index| self.table.get(index))
                    .map(Segment::correction),
            )
            .map(|c| (c, density(c)))
            .collect();
        // Densest first; the sort is stable, so ties keep the order above (deterministic).
        starts.sort_by(|a, b| b.1.total_cmp(&a.1));
        starts.truncate(FINE_STARTS);
        for (start, _) in starts {
            let mut c = start;
            let mut information = [0.0; 3];
            for _ in 0..FINE_ITERATIONS {
                let (h, g) = fine_normal_equations(&directions, prior, c, scale);
                information = h;
                // Solve along the directions enough weight constrains; keep the others.
                let mut next = [0.0, 0.0];
                for (lambda, u) in eigen(h) {
                    let component = if lambda >= config.min_objects {
                        (u[0] * g[0] + u[1] * g[1]) / lambda
                    } else {
                        u[0] * c[0] + u[1] * c[1]
                    };
                    next = [next[0] + u[0] * component, next[1] + u[1] * component];
                }
                if !(next[0].is_finite() && next[1].is_finite()) {
                    break;
                }
                let step = (next[0] - c[0]).hypot(next[1] - c[1]);
                c = next;
                if step < 1e-5 {
                    break;
                }
            }
            // Only the directions the mode's weight constrains move.
            let mut kept = [0.0, 0.0];
            for (lambda, u) in eigen(information) {
                if lambda >= config.min_objects {
                    let along = u[0] * c[0] + u[1] * c[1];
                    kept = [kept[0] + u[0] * along, kept[1] + u[1] * along];
                }
            }
            let value = density(kept);
            if value > best.1 {
                best = (kept, value);
            }
        }
        (best.1 >= baseline + config.fine_margin && best.0 != [0.0, 0.0]).then_some(best.0)
    }

    /// The vote. `None` when no correction wins by `min_advantage` supporters. `prior`:
    /// the trusted prior's correction and its weight as a voter (it supports every
    /// hypothesis within `tolerance` of its correction).
    pub(crate) fn vote(&self, prior: Option<([f64; 2], usize)>) -> Option<Verdict> {
        let config = self.config;
        let prior_support = |hypothesis: [f64; 2]| {
            prior.map_or(0, |(p, weight)| {
                if (hypothesis[0] - p[0]).hypot(hypothesis[1] - p[1]) <= config.tolerance {
                    weight
                } else {
                    0
                }
            })
        };
        let baseline = self.support([0.0, 0.0]) + prior_support([0.0, 0.0]);
        // The best hypothesis; ties go to the earliest segment (beam order), deterministic.
        let mut best: Option<([f64; 2], usize)> = None;
        for segment in self
            .voters
            .iter()
            .filter_map(|&index| self.table.get(index))
        {
            let hypothesis = segment.correction();
            if hypothesis[0].hypot(hypothesis[1]) <= config.tolerance {
                continue;
            }
            let count = self.support(hypothesis) + prior_support(hypothesis);
            if best.is_none_or(|(_, most)| count > most) {
                best = Some((hypothesis, count));
            }
        }
        let (hypothesis, count) = best?;
        if count < baseline.saturating_add(config.min_advantage) {
            return None;
        }
        // Least squares over the supporters.
        let (mut h, mut g) = ([0.0; 3], [0.0; 2]);
        for segment in self
            .voters
            .iter()
            .filter_map(|&index| self.table.get(index))
        {
            if segment.consistent(hypothesis, config.tolerance) {
                for (sum, value) in h.iter_mut().zip(segment.h) {
                    *sum += value;
                }
                g[0] += segment.g[0];
                g[1] += segment.g[1];
            }
        }
        let mut correction = hypothesis;
        let pairs = eigen(h);
        if pairs
            .iter()
            .all(|(lambda, _)| *lambda >= config.min_information)
        {
            correction = pairs.iter().fold([0.0, 0.0], |c, (lambda, u)| {
                let along = -(u[0] * g[0] + u[1] * g[1]) / lambda;
                [c[0] + u[0] * along, c[1] + u[1] * along]
            });
        }
        if !(correction[0].is_finite() && correction[1].is_finite()) {
            return None;
        }
        let consistent = self
            .table
            .iter()
            .map(|segment| !segment.votes() || segment.consistent(hypothesis, config.tolerance))
            .collect();
        Some(Verdict {
            correction,
            consistent,
            support: (count, baseline),
        })
    }
}

/// Starting points the fine vote's mean shift runs from (the densest ones).
const FINE_STARTS: usize = 3;

/// Mean-shift iterations of the fine vote, at most.
const FINE_ITERATIONS: usize = 10;

/// Tukey's biweight of `x` (0 from `|x| ≥ 1`).
fn biweight(x: f64) -> f64 {
    if x.abs() < 1.0 {
        (1.0 - x * x) * (1.0 - x * x)
    } else {
        0.0
    }
}

/// Kernel density of the fine vote at `correction`: Tukey's biweight of each informative
/// direction's disagreement (`uᵀδ − δ_u`) over `scale`, plus the prior's weight times the
/// biweight of the distance to its correction.
fn fine_density(
    directions: &[([f64; 2], f64)],
    prior: Option<([f64; 2], f64)>,
    correction: [f64; 2],
    scale: f64,
) -> f64 {
    let prior = prior.map_or(0.0, |(p, weight)| {
        weight * biweight((correction[0] - p[0]).hypot(correction[1] - p[1]) / scale)
    });
    directions.iter().fold(prior, |total, (u, along)| {
        total + biweight((u[0] * correction[0] + u[1] * correction[1] - along) / scale)
    })
}

/// The weighted normal equations of one mean-shift step at `c`: `H = Σ w u uᵀ` as (xx, xy,
/// yy) and `g = Σ w u δ_u`, the prior adding `w I` and `w p`.
fn fine_normal_equations(
    directions: &[([f64; 2], f64)],
    prior: Option<([f64; 2], f64)>,
    c: [f64; 2],
    scale: f64,
) -> ([f64; 3], [f64; 2]) {
    let (mut h, mut g) = ([0.0; 3], [0.0; 2]);
    if let Some((p, weight)) = prior {
        let w = weight * biweight((c[0] - p[0]).hypot(c[1] - p[1]) / scale);
        h[0] += w;
        h[2] += w;
        g[0] += w * p[0];
        g[1] += w * p[1];
    }
    for (u, along) in directions {
        let w = biweight((u[0] * c[0] + u[1] * c[1] - along) / scale);
        if w > 0.0 {
            h[0] += w * u[0] * u[0];
            h[1] += w * u[0] * u[1];
            h[2] += w * u[1] * u[1];
            g[0] += w * u[0] * along;
            g[1] += w * u[1] * along;
        }
    }
    (h, g)
}

/// [`Ballot::vote`] over `rows`.
#[cfg(test)]
fn vote(rows: &[Row], segments: usize, config: &ConsensusConfig) -> Option<Verdict> {
    Ballot::new(rows, segments, config).vote(None)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config() -> ConsensusConfig {
        ConsensusConfig {
            enabled: true,
            ..ConsensusConfig::default()
        }
    }

    /// `count` point-to-point rows of one segment whose points sit `offset` from their
    /// reference points.
    fn pole(segment: usize, offset: [f64; 2], count: usize) -> Vec<Row> {
        (0..count)
            .map(|_| Row {
                segment,
                residual: offset,
                normal: None,
            })
            .collect()
    }

    /// Rows of a facade along x (normal along y), `offset` from the reference along y.
    fn facade(segment: usize, offset_y: f64, count: usize) -> Vec<Row> {
        (0..count)
            .map(|_| Row {
                segment,
                residual: [0.37, offset_y],
                normal: Some([0.0, 1.0]),
            })
            .collect()
    }

    #[test]
    fn many_small_objects_outvote_one_large_one() {
        // The estimate follows a car (60 rows, no residual); four poles say the current
        // points must move 0.4 m forward; a facade says nothing along x.
        let mut rows = pole(0, [0.0, 0.0], 60);
        for segment in 1..5 {
            rows.extend(pole(segment, [-0.4, 0.0], 3));
        }
        rows.extend(facade(5, 0.0, 100));
        let verdict = vote(&rows, 6, &config()).unwrap();
        assert!((verdict.correction[0] - 0.4).abs() < 1e-9, "{verdict:?}");
        assert!(verdict.correction[1].abs() < 1e-9);
        assert_eq!(verdict.support, (5, 2));
        assert_eq!(
            verdict.consistent,
            vec![false, true, true, true, true, true]
        );
    }

    #[test]
    fn no_correction_keeps_ties_and_small_majorities() {
        let mut rows = pole(0, [0.0, 0.0], 60);
        rows.extend(pole(1, [-0.4, 0.0], 3));
        rows.extend(pole(2, [-0.4, 0.0], 3));
        rows.extend(facade(3, 0.0, 100));
        // Two against one plus the facade (which agrees with both): 3 against 2, under
        // the default advantage of 2.
        assert_eq!(vote(&rows, 4, &config()), None);
    }

    #[test]
    fn the_fine_vote_finds_a_majority_closer_than_the_tolerance() {
        // ICP followed three walkers pacing the ego (one near, with many returns); five
        // static poles say the points must move 0.03 m forward, under the vote's 0.05 m
        // tolerance, so the vote keeps the estimate and the fine vote corrects it.
        let mut rows = pole(0, [0.0, 0.0], 60);
        rows.extend(pole(1, [0.0, 0.0], 3));
        rows.extend(pole(2, [0.0, 0.0], 3));
        for segment in 3..8 {
            rows.extend(pole(segment, [-0.03, 0.0], 3));
        }
        rows.extend(facade(8, 0.0, 100));
        let config = config();
        assert_eq!(vote(&rows, 9, &config), None);
        let ballot = Ballot::new(&rows, 9, &config);
        let fine = ballot.fine(None).unwrap();
        assert!((fine[0] - 0.03).abs() < 1e-9, "{fine:?}");
        assert!(fine[1].abs() < 1e-9, "{fine:?}");
    }

    #[test]
    fn an_even_split_follows_the_prior_and_a_contradicted_prior_does_not_move_it() {
        let mut rows = Vec::new();
        for segment in 0..3 {
            rows.extend(pole(segment, [0.0, 0.0], 3));
        }
        for segment in 3..6 {
            rows.extend(pole(segment, [-0.03, 0.0], 3));
        }
        rows.extend(facade(6, 0.0, 100));
        let config = config();
        let ballot = Ballot::new(&rows, 7, &config);
        // Three objects against three: no mode is denser than no correction.
        assert_eq!(ballot.fine(None), None);
        // The prior (the last scans' motion) breaks the tie, towards either side.
        let fine = ballot.fine(Some(([0.03, 0.0], 5.0))).unwrap();
        assert!((fine[0] - 0.03).abs() < 1e-9, "{fine:?}");
        assert_eq!(ballot.fine(Some(([0.0, 0.0], 5.0))), None);
        // Four objects agreeing on no correction outweigh the prior (weight 5 against
        // their eight informative directions, with the margin of 2).
        let mut rows = Vec::new();
        for segment in 0..4 {
            rows.extend(pole(segment, [0.0, 0.0], 3));
        }
        let ballot = Ballot::new(&rows, 4, &config);
        assert_eq!(ballot.fine(Some(([0.03, 0.0], 5.0))), None);
        // Off, it never corrects.
        let off = ConsensusConfig {
            fine_scale: 0.0,
            ..config
        };
        let mut rows = pole(0, [0.0, 0.0], 60);
        for segment in 1..6 {
            rows.extend(pole(segment, [-0.03, 0.0], 3));
        }
        assert_eq!(Ballot::new(&rows, 6, &off).fine(None), None);
    }

    #[test]
    fn a_trusted_prior_keeps_a_narrow_majority_of_moving_objects_from_moving_the_estimate() {
        // The estimate follows the prior and two static poles; four segments of two slower
        // cars say the points must move 0.094 m back: five supporters against three (the
        // facade supports both), the default advantage of two.
        let mut rows = Vec::new();
        for segment in 0..2 {
            rows.extend(pole(segment, [0.0, 0.0], 3));
        }
        for segment in 2..6 {
            rows.extend(pole(segment, [0.094, 0.0], 3));
        }
        rows.extend(facade(6, 0.0, 100));
        let config = config();
        let ballot = Ballot::new(&rows, 7, &config);
        let moved = ballot.vote(None).unwrap();
        assert!((moved.correction[0] + 0.094).abs() < 1e-9, "{moved:?}");
        assert_eq!(moved.support, (5, 3));
        // The prior at no correction, as one more supporter: five against four, under the
        // advantage.
        assert_eq!(ballot.vote(Some(([0.0, 0.0], 1))), None);
        // A prior that sides with the cars adds to them instead.
        let with_cars = ballot.vote(Some(([-0.094, 0.0], 1))).unwrap();
        assert_eq!(with_cars.support, (6, 3));
        // A prior farther than the tolerance from both supports neither.
        assert_eq!(ballot.vote(Some(([0.2, 0.0], 1))).unwrap().support, (5, 3));
    }

    #[test]
    fn facades_alone_never_move_the_estimate_along_themselves() {
        let mut rows = facade(0, 0.0, 100);
        rows.extend(facade(1, 0.0, 50));
        rows.extend(facade(2, 0.0, 50));
        assert_eq!(vote(&rows, 3, &config()), None);
    }

    #[test]
    fn segments_split_at_gaps_that_grow_with_range() {
        let points = [
            [1.0, 0.0],
            [1.0, 0.1],
            [1.0, 0.6], // 0.5 m gap at 1 m: new segment
            [20.0, 0.0],
            [20.0, 0.5], // 0.5 m at 20 m is under 0.03 × 20 = 0.6 m: same segment
        ];
        assert_eq!(segment_ids(&points, &config()), vec![0, 0, 1, 2, 2]);
    }

    #[test]
    fn eigen_decomposes_a_rotated_matrix() {
        // diag(4, 1) rotated by 30°.
        let (s, c) = 30f64.to_radians().sin_cos();
        let h = [4.0 * c * c + s * s, 3.0 * c * s, 4.0 * s * s + c * c];
        let [(l0, u0), (l1, u1)] = eigen(h);
        assert!((l0 - 4.0).abs() < 1e-12 && (l1 - 1.0).abs() < 1e-12);
        assert!((u0[0] - c).abs() < 1e-12 && (u0[1] - s).abs() < 1e-12);
        assert!((u1[0] + s).abs() < 1e-12 && (u1[1] - c).abs() < 1e-12);
    }
}
