//! Shape-aware displacement of a tracked object (beyond the paper).
//!
//! The paper judges motion by the centroid of a cluster's visible points (eq. 2–3). The
//! centroid slides whenever the visible part of an object changes: a long wall passed by
//! the ego, a bus whose far end comes into view, a car turning its other side. Here a
//! track's displacement between two observations is measured instead by aligning the new
//! observation's points `pᵢ` to the track's previous points `q` (the *template*): a
//! translation-only point-to-line least squares,
//!
//! `d* = argmin_d Σᵢ (nⱼ₍ᵢ₎ · (pᵢ − d − qⱼ₍ᵢ₎))²`,
//!
//! with `qⱼ₍ᵢ₎` the template point nearest to `pᵢ − d` and `nⱼ` its normal, fitted to the
//! template's neighbouring points (principal axes of the neighbourhood; a point whose
//! neighbourhood is not a line is matched point-to-point, `nnᵀ` replaced by `I`). For fixed
//! correspondences the problem is linear: `H d = b` with `H = Σ nnᵀ` (the Gauss–Newton
//! Hessian) and `b = Σ n nᵀ(p − q)`; a few iterations re-pair the points.
//!
//! **Covariance.** `Cov(d) = σ̂² H⁻¹`, σ̂² the residual variance. `H`'s eigenvectors are
//! the directions the shape constrains: along a straight wall, every normal is
//! perpendicular to the wall, `H` is rank one, and the displacement along the wall is
//! unobservable. An eigenvalue below `degeneracy_ratio` times the largest marks such a
//! direction: the displacement there keeps its initial value (the track's prediction)
//! and the result carries **no** variance for it ([`Alignment::variances`] is `None`), so
//! the tracker measures only the constrained components (scalar updates along the
//! constrained axes). A large-but-finite variance would not do: the wall's estimated
//! direction is tilted by the noise of its normals, and a huge variance along a slightly
//! tilted axis turns millimetres of noise across the wall into metres along it. The
//! velocity along the wall stays uncertain and the track is never called moving for a
//! slide of its centroid. An L-shaped car, or a pedestrian's legs, constrain both
//! directions.
//!
//! Displacement convention: the observation is the template moved by `d`
//! (`pᵢ ≈ qⱼ + d`), both in the world frame.

use nalgebra::{Matrix2, Vector2};

use crate::config::ShapeConfig;

/// The previous points of a track, subsampled, with their normals.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ShapeTemplate {
    points: Vec<Vector2<f64>>,
    /// Unit normal of each point's tangent line, `None` for a point matched point-to-point.
    normals: Vec<Option<Vector2<f64>>>,
}

/// The result of [`align_translation`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Alignment {
    /// Displacement from the template to the observation (`p ≈ q + d`), metres, world frame.
    pub displacement: Vector2<f64>,
    /// The eigenvectors of the Gauss–Newton Hessian `H` (unit vectors, larger eigenvalue
    /// first)...
    pub axes: [Vector2<f64>; 2],
    /// ...and the variance of the displacement along each, m² (`σ̂² / λᵢ`); `None` along
    /// an unconstrained direction (no information: the displacement there is the initial
    /// one).
    pub variances: [Option<f64>; 2],
    /// Correspondences used in the last iteration.
    pub correspondences: usize,
    /// Fraction of the observation's (subsampled) points with a correspondence.
    pub overlap: f64,
    /// Root-mean-square residual at the solution, metres.
    pub rms: f64,
    /// Number of directions the shape constrains (0, 1 or 2; 1 for a straight wall).
    pub constrained_directions: usize,
}

/// The major axis of a point set's scatter (x for fewer than two points).
fn principal_axis(points: &[[f64; 2]]) -> Vector2<f64> {
    let n = points.len() as f64;
    if points.len() < 2 {
        return Vector2::new(1.0, 0.0);
    }
    let (sx, sy) = points
        .iter()
        .fold((0.0, 0.0), |(x, y), p| (x + p[0], y + p[1]));
    let (mx, my) = (sx / n, sy / n);
    let (mut xx, mut xy, mut yy) = (0.0, 0.0, 0.0);
    for p in points {
        let (dx, dy) = (p[0] - mx, p[1] - my);
        xx += dx * dx;
        xy += dx * dy;
        yy += dy * dy;
    }
    let ([_, _], [major, _]) = symmetric_eigen2(&Matrix2::new(xx, xy, xy, yy));
    if major.iter().all(|v| v.is_finite()) {
        major
    } else {
        Vector2::new(1.0, 0.0)
    }
}

/// A rectangle fitted to the visible points of a vehicle ([`fit_box`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxFit {
    /// Centre of the rectangle, metres, world frame.
    pub center: [f64; 2],
    /// Direction of its first side, radians in [0, π/2) (a rectangle is symmetric under
    /// quarter turns; `length` is along this direction).
    pub heading: f64,
    /// Extent along `heading`, metres.
    pub length: f64,
    /// Extent across `heading`, metres.
    pub width: f64,
}

/// L-shape fitting (Zhang, Xu, Dolan, Mertz 2017, *Efficient L-shape fitting for vehicle
/// detection using laser scanners*): the rectangle orientation θ in [0, π/2), searched in
/// `steps` steps, that maximises the closeness criterion Σᵢ 1 / max(dᵢ, d₀), with dᵢ the
/// distance of point i to the nearer of the rectangle's two nearest edges and d₀ = 1 cm;
/// the rectangle is the points' bounding box in that orientation. For a visible L (two
/// sides of a car) its centre is the car's centre, a stable reference point that does not
/// slide with the visible side. `None` for fewer than three finite points.
pub fn fit_box(points_in_world: &[[f64; 2]], steps: usize) -> Option<BoxFit> {
    let points: Vec<[f64; 2]> = points_in_world
        .iter()
        .copied()
        .filter(|p| p[0].is_finite() && p[1].is_finite())
        .collect();
    if points.len() < 3 || steps == 0 {
        return None;
    }
    let min_distance = 0.01;
    let mut best: Option<(f64, f64)> = None; // (score, angle)
    for step in 0..steps {
        let angle = std::f64::consts::FRAC_PI_2 * step as f64 / steps as f64;
        let (s, c) = angle.sin_cos();
        let bounds = rotated_bounds(&points, s, c);
        let score: f64 = points
            .iter()
            .map(|p| {
                let (u, v) = (c * p[0] + s * p[1], -s * p[0] + c * p[1]);
                let du = (u - bounds[0]).min(bounds[1] - u);
                let dv = (v - bounds[2]).min(bounds[3] - v);
                1.0 / du.min(dv).max(min_distance)
            })
            .sum();
        if best.is_none_or(|(top, _)| score > top) {
            best = Some((score, angle));
        }
    }
    let (_, heading) = best?;
    let (s, c) = heading.sin_cos();
    let bounds = rotated_bounds(&points, s, c);
    let (u, v) = (0.5 * (bounds[0] + bounds[1]), 0.5 * (bounds[2] + bounds[3]));
    Some(BoxFit {
        center: [c * u - s * v, s * u + c * v],
        heading,
        length: bounds[1] - bounds[0],
        width: bounds[3] - bounds[2],
    })
}

/// What the neighbourhood of a template point looks like.
enum Neighbourhood {
    /// Fewer than three points (the point included).
    Sparse,
    /// A line, with its unit normal.
    Line(Vector2<f64>),
    /// Not a line (a corner, a blob).
    Blob,
}

/// The scatter of the `support` points within `radius` of `point` (the point itself
/// included), classified.
fn neighbourhood_normal(
    point: [f64; 2],
    support: &[[f64; 2]],
    radius: f64,
    config: &ShapeConfig,
) -> Neighbourhood {
    let radius_sq = radius * radius;
    let (mut count, mut sx, mut sy, mut sxx, mut sxy, mut syy) = (1usize, 0.0, 0.0, 0.0, 0.0, 0.0);
    // Branch-free accumulation (the test is unpredictable; this loop is the template's
    // cost).
    let mut weight_sum = 0.0;
    for other in support {
        let dx = other[0] - point[0];
        let dy = other[1] - point[1];
        let distance_sq = dx * dx + dy * dy;
        // Too far, or the point itself (already counted): weight 0.
        let w = f64::from(u8::from(distance_sq <= radius_sq && distance_sq > 0.0));
        weight_sum += w;
        sx += w * dx;
        sy += w * dy;
        sxx += w * dx * dx;
        sxy += w * dx * dy;
        syy += w * dy * dy;
    }
    count += weight_sum as usize;
    if count < 3 {
        return Neighbourhood::Sparse;
    }
    let n = count as f64;
    let (mx, my) = (sx / n, sy / n);
    let scatter = Matrix2::new(
        sxx / n - mx * mx,
        sxy / n - mx * my,
        sxy / n - mx * my,
        syy / n - my * my,
    );
    let (a, b, c) = (scatter[(0, 0)], scatter[(0, 1)], scatter[(1, 1)]);
    let mean = 0.5 * (a + c);
    let radius = (0.25 * (a - c) * (a - c) + b * b).sqrt();
    let (large, small) = (mean + radius, mean - radius);
    if !(large > 0.0 && small <= config.line_ratio * large) {
        return Neighbourhood::Blob;
    }
    // Eigenvector of the small eigenvalue: (b, small − a) or (small − c, b), whichever is
    // longer (both are, unless zero).
    let first = Vector2::new(b, small - a);
    let second = Vector2::new(small - c, b);
    let normal = if first.norm_squared() >= second.norm_squared() {
        first
    } else {
        second
    };
    let length = normal.norm();
    if length > 0.0 && length.is_finite() {
        Neighbourhood::Line(normal / length)
    } else {
        Neighbourhood::Blob
    }
}

impl Alignment {
    /// The information matrix of the displacement, `Σᵢ uᵢuᵢᵀ / σᵢ²` over the constrained
    /// axes, m⁻² (singular along a wall).
    pub fn information(&self) -> Matrix2<f64> {
        self.axes
            .iter()
            .zip(self.variances.iter())
            .filter_map(|(axis, variance)| variance.map(|v| axis * axis.transpose() / v))
            .fold(Matrix2::zeros(), |sum, term| sum + term)
    }
}

/// The extent of an elongated point set along its principal axis: the *ends* whose
/// displacement measures motion along a straight object.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ends {
    /// Unit principal axis (the major axis of the points' scatter), world frame.
    pub axis: Vector2<f64>,
    /// Smallest projection of a point on `axis`, metres.
    pub low: f64,
    /// Largest projection of a point on `axis`, metres.
    pub high: f64,
    /// Mean spacing of the points along `axis`, metres.
    pub spacing: f64,
}

impl Ends {
    /// The extent of `points_in_world` along `axis`; `None` for fewer than two finite
    /// points.
    pub fn along(points_in_world: &[[f64; 2]], axis: Vector2<f64>) -> Option<Ends> {
        let mut low = f64::INFINITY;
        let mut high = f64::NEG_INFINITY;
        let mut count = 0usize;
        for p in points_in_world {
            let projection = axis.x * p[0] + axis.y * p[1];
            if projection.is_finite() {
                low = low.min(projection);
                high = high.max(projection);
                count += 1;
            }
        }
        (count >= 2).then(|| Ends {
            axis,
            low,
            high,
            spacing: (high - low) / (count - 1) as f64,
        })
    }

    /// The extent along the major axis of `cov` (the points' eq. 2 covariance) when the
    /// points are elongated (eigenvalue ratio below `line_ratio`²).
    pub fn of_elongated(
        points_in_world: &[[f64; 2]],
        cov: &Matrix2<f64>,
        line_ratio: f64,
    ) -> Option<Ends> {
        let ([large, small], [major, _]) = symmetric_eigen2(cov);
        if !(large > 0.0 && small < line_ratio * line_ratio * large) {
            return None;
        }
        Ends::along(points_in_world, major)
    }

    /// The point of the axis line through `through` (a point of the object) at
    /// projection `value`.
    pub fn point_at(&self, value: f64, through: Vector2<f64>) -> Vector2<f64> {
        through + self.axis * (value - self.axis.dot(&through))
    }
}

/// Indices of at most `count` elements of `0..len`, evenly spread, in increasing order.
fn even_subsample(len: usize, count: usize) -> impl Iterator<Item = usize> {
    let take = len.min(count);
    (0..take).map(move |k| (k * len).checked_div(take).unwrap_or(0))
}

/// Eigen-decomposition of a symmetric 2×2 matrix: eigenvalues (larger first) and unit
/// eigenvectors.
pub(crate) fn symmetric_eigen2(matrix: &Matrix2<f64>) -> ([f64; 2], [Vector2<f64>; 2]) {
    let (a, b, c) = (
        matrix[(0, 0)],
        0.5 * (matrix[(0, 1)] + matrix[(1, 0)]),
        matrix[(1, 1)],
    );
    let mean = 0.5 * (a + c);
    let radius = (0.25 * (a - c) * (a - c) + b * b).sqrt();
    let angle = 0.5 * (2.0 * b).atan2(a - c);
    let (s, co) = angle.sin_cos();
    (
        [mean + radius, mean - radius],
        [Vector2::new(co, s), Vector2::new(-s, co)],
    )
}

impl ShapeTemplate {
    /// A template from an observation's points (world frame): at most
    /// `config.max_points` of them, evenly subsampled, each with the normal of the line
    /// through its neighbours within `config.normal_radius` among (at most
    /// `config.normal_points` of) all the points (searched three times wider when it has
    /// fewer than two neighbours). A point whose neighbourhood is not a line is matched
    /// point-to-point; an isolated point is too on a compact object (within
    /// `2 · normal_radius`), and is left out of an extended one. Non-finite points are
    /// skipped.
    pub fn new(points_in_world: &[[f64; 2]], config: &ShapeConfig) -> ShapeTemplate {
        let finite = |p: &[f64; 2]| p[0].is_finite() && p[1].is_finite();
        let len = points_in_world.len();
        let mut support: Vec<[f64; 2]> = even_subsample(len, config.normal_points)
            .filter_map(|i| points_in_world.get(i).copied())
            .filter(finite)
            .collect();
        // Sorted by their projection on the principal axis, so that a neighbourhood is a
        // window of the sorted list (points farther along the axis than the radius cannot
        // be within it): the search is short along elongated objects.
        let axis = principal_axis(&support);
        let project = |p: &[f64; 2]| axis.x * p[0] + axis.y * p[1];
        support.sort_by(|a, b| project(a).total_cmp(&project(b)));
        let projections: Vec<f64> = support.iter().map(project).collect();
        let window = |point: &[f64; 2], radius: f64| -> &[[f64; 2]] {
            let centre = project(point);
            let start = projections.partition_point(|&v| v < centre - radius);
            let end = projections.partition_point(|&v| v <= centre + radius);
            support.get(start..end.max(start)).unwrap_or_default()
        };
        // A compact object (a pedestrian, a pole) may match isolated points
        // point-to-point; on an extended one an isolated point is an artefact of the
        // subsampling or of sparse far returns, and is left out.
        let (mut low, mut high) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in &support {
            for axis in 0..2 {
                if let (Some(l), Some(h), Some(v)) =
                    (low.get_mut(axis), high.get_mut(axis), p.get(axis))
                {
                    *l = l.min(*v);
                    *h = h.max(*v);
                }
            }
        }
        let compact = (high[0] - low[0]).max(high[1] - low[1]) <= 2.0 * config.normal_radius;
        let take = len.min(config.max_points);
        let mut points = Vec::with_capacity(take);
        let mut normals = Vec::with_capacity(take);
        for index in even_subsample(len, config.max_points) {
            let Some(&point) = points_in_world.get(index).filter(|p| finite(p)) else {
                continue;
            };
            // A sparse neighbourhood (far returns) is searched again three times wider:
            // a point of a line must not fall back to point-to-point (its nearest
            // neighbour changes with the sampling, and would fake a slide as motion).
            let near = window(&point, config.normal_radius);
            let normal = match neighbourhood_normal(point, near, config.normal_radius, config) {
                Neighbourhood::Sparse => {
                    let wide = window(&point, 3.0 * config.normal_radius);
                    match neighbourhood_normal(point, wide, 3.0 * config.normal_radius, config) {
                        Neighbourhood::Line(normal) => Some(normal),
                        Neighbourhood::Blob => None,
                        Neighbourhood::Sparse if compact => None,
                        Neighbourhood::Sparse => continue,
                    }
                }
                Neighbourhood::Line(normal) => Some(normal),
                Neighbourhood::Blob => None,
            };
            points.push(Vector2::new(point[0], point[1]));
            normals.push(normal);
        }
        ShapeTemplate { points, normals }
    }

    /// The template's points, world frame, metres.
    pub fn points(&self) -> &[Vector2<f64>] {
        &self.points
    }

    /// The unit normal of each point (`None`: matched point-to-point).
    pub fn normals(&self) -> &[Option<Vector2<f64>>] {
        &self.normals
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether the template has no point.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}

/// Aligns an observation's points (world frame) to `template` by a translation, starting
/// from `initial_displacement` (the track's predicted displacement since the template).
///
/// `None` when the alignment is not possible: fewer than `config.min_points` points on
/// either side, fewer than `config.min_correspondences` correspondences or less overlap
/// than `config.min_overlap`, or no constrained direction at all.
pub fn align_translation(
    template: &ShapeTemplate,
    points_in_world: &[[f64; 2]],
    initial_displacement: Vector2<f64>,
    config: &ShapeConfig,
) -> Option<Alignment> {
    if !initial_displacement.iter().all(|v| v.is_finite()) {
        return None;
    }
    let source: Vec<Vector2<f64>> = even_subsample(points_in_world.len(), config.max_points)
        .filter_map(|i| points_in_world.get(i))
        .filter(|p| p[0].is_finite() && p[1].is_finite())
        .map(|p| Vector2::new(p[0], p[1]))
        .collect();
    let min_points = config.min_points.max(1);
    if source.len() < min_points || template.len() < min_points {
        return None;
    }
    let max_distance_sq = config.max_correspondence_distance * config.max_correspondence_distance;
    let mut displacement = initial_displacement;
    let mut solution = None;
    let mut pairs = Vec::with_capacity(source.len());
    for _ in 0..config.iterations.max(1) {
        let Some(step) = solve(
            template,
            &source,
            displacement,
            max_distance_sq,
            config,
            &mut pairs,
        ) else {
            break;
        };
        let change = (step.displacement - displacement).norm();
        displacement = step.displacement;
        solution = Some(step);
        if change < 1e-4 {
            break;
        }
    }
    let step = solution?;
    // The residuals at the solution (correspondences of the final displacement).
    let overlap = step.correspondences as f64 / source.len() as f64;
    if step.correspondences < config.min_correspondences || overlap < config.min_overlap {
        return None;
    }
    Some(Alignment {
        displacement: step.displacement,
        axes: step.axes,
        variances: step.variances,
        correspondences: step.correspondences,
        overlap,
        rms: step.rms,
        constrained_directions: step.constrained_directions,
    })
}

/// One linear least-squares step with the correspondences of `displacement`.
struct Step {
    displacement: Vector2<f64>,
    axes: [Vector2<f64>; 2],
    variances: [Option<f64>; 2],
    correspondences: usize,
    rms: f64,
    constrained_directions: usize,
}

fn solve(
    template: &ShapeTemplate,
    source: &[Vector2<f64>],
    displacement: Vector2<f64>,
    max_distance_sq: f64,
    config: &ShapeConfig,
    pairs: &mut Vec<(Vector2<f64>, Option<Vector2<f64>>)>,
) -> Option<Step> {
    let mut hessian = Matrix2::zeros();
    let mut rhs = Vector2::zeros();
    pairs.clear();
    for point in source {
        let moved_back = point - displacement;
        let mut best: Option<(f64, usize)> = None;
        for (index, candidate) in template.points.iter().enumerate() {
            let distance_sq = (candidate - moved_back).norm_squared();
            if distance_sq <= max_distance_sq && best.is_none_or(|(d, _)| distance_sq < d) {
                best = Some((distance_sq, index));
            }
        }
        let Some((_, index)) = best else { continue };
        let (Some(target), Some(normal)) =
            (template.points.get(index), template.normals.get(index))
        else {
            continue;
        };
        let offset = point - target; // p − q: the displacement this pair sees
        match normal {
            Some(n) => {
                hessian += n * n.transpose();
                rhs += n * n.dot(&offset);
            }
            None => {
                hessian += Matrix2::identity();
                rhs += offset;
            }
        }
        pairs.push((offset, *normal));
    }
    if pairs.is_empty() {
        return None;
    }
    let ([large, small], axes) = symmetric_eigen2(&hessian);
    if large.is_nan() || large <= 0.0 {
        return None;
    }
    let mut solved = Vector2::zeros();
    let mut constrained = [false; 2];
    for ((value, axis), flag) in [large, small]
        .iter()
        .zip(axes.iter())
        .zip(constrained.iter_mut())
    {
        if *value > config.degeneracy_ratio * large && *value > 0.0 {
            solved += axis * (axis.dot(&rhs) / value);
            *flag = true;
        } else {
            // Unobservable: keep the prediction.
            solved += axis * axis.dot(&displacement);
        }
    }
    // Residual variance at the solution.
    let mut sum_sq = 0.0;
    let mut dimensions = 0usize;
    for (offset, normal) in pairs.iter() {
        let residual = offset - solved;
        match normal {
            Some(n) => {
                sum_sq += n.dot(&residual).powi(2);
                dimensions += 1;
            }
            None => {
                sum_sq += residual.norm_squared();
                dimensions += 2;
            }
        }
    }
    let constrained_directions = constrained.iter().filter(|c| **c).count();
    let rms = (sum_sq / dimensions.max(1) as f64).sqrt();
    let variance = sum_sq / dimensions.saturating_sub(constrained_directions).max(1) as f64;
    let mut variances = [None; 2];
    for ((value, flag), slot) in [large, small]
        .iter()
        .zip(constrained.iter())
        .zip(variances.iter_mut())
    {
        if *flag {
            // A numerical floor (1 µm²): noiseless input has zero residuals.
            *slot = Some((variance / value).max(1e-12));
        }
    }
    Some(Step {
        displacement: solved,
        axes,
        variances,
        correspondences: pairs.len(),
        rms,
        constrained_directions,
    })
}

/// `[min u, max u, min v, max v]` of the points in axes rotated by the angle whose sine
/// and cosine are `s` and `c` (`u = c x + s y`, `v = −s x + c y`).
fn rotated_bounds(points: &[[f64; 2]], s: f64, c: f64) -> [f64; 4] {
    let mut bounds = [
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    for p in points {
        let (u, v) = (c * p[0] + s * p[1], -s * p[0] + c * p[1]);
        bounds = [
            bounds[0].min(u),
            bounds[1].max(u),
            bounds[2].min(v),
            bounds[3].max(v),
        ];
    }
    bounds
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config() -> ShapeConfig {
        ShapeConfig::default()
    }

    fn wall(from: f64, to: f64, step: f64) -> Vec<[f64; 2]> {
        let count = ((to - from) / step).round() as usize;
        (0..=count).map(|i| [from + i as f64 * step, 5.0]).collect()
    }

    fn l_shape(offset: [f64; 2]) -> Vec<[f64; 2]> {
        let mut points: Vec<[f64; 2]> = (0..=20)
            .map(|i| [offset[0] + i as f64 * 0.2, offset[1]])
            .collect();
        points.extend((1..=8).map(|i| [offset[0], offset[1] + i as f64 * 0.2]));
        points
    }

    #[test]
    fn eigen2_of_a_known_matrix() {
        let ([large, small], [major, minor]) = symmetric_eigen2(&Matrix2::new(2.0, 1.0, 1.0, 2.0));
        assert!((large - 3.0).abs() < 1e-12 && (small - 1.0).abs() < 1e-12);
        assert!((major.x.abs() - major.y.abs()).abs() < 1e-12);
        assert!(major.dot(&minor).abs() < 1e-12);
    }

    #[test]
    fn wall_normals_are_perpendicular_and_slide_is_unconstrained() {
        let template = ShapeTemplate::new(&wall(0.0, 10.0, 0.1), &config());
        assert_eq!(template.len(), 12);
        for normal in template.normals() {
            let n = normal.expect("a wall point has a line normal");
            assert!(n.x.abs() < 1e-9 && (n.y.abs() - 1.0).abs() < 1e-9);
        }
        // The visible part slid by 0.7 m along the wall; the wall did not move.
        let observation = wall(0.7, 10.7, 0.1);
        let alignment = align_translation(&template, &observation, Vector2::zeros(), &config())
            .expect("aligns");
        assert_eq!(alignment.constrained_directions, 1);
        assert!(
            alignment.displacement.norm() < 1e-9,
            "{:?}",
            alignment.displacement
        );
        let along = alignment.variances.iter().zip(alignment.axes.iter());
        for (variance, axis) in along {
            match variance {
                None => assert!(axis.x.abs() > 0.999, "unconstrained along the wall"),
                Some(v) => assert!(axis.y.abs() > 0.999 && *v < 1e-3),
            }
        }
        let information = alignment.information();
        assert!(information[(0, 0)].abs() < 1e-6 * information[(1, 1)]);
    }

    #[test]
    fn l_shape_constrains_both_directions() {
        let template = ShapeTemplate::new(&l_shape([0.0, 0.0]), &config());
        let moved = l_shape([0.25, -0.1]);
        let alignment = align_translation(&template, &moved, Vector2::new(0.2, 0.0), &config())
            .expect("aligns");
        assert_eq!(alignment.constrained_directions, 2);
        assert!((alignment.displacement - Vector2::new(0.25, -0.1)).norm() < 1e-6);
        assert!(
            alignment
                .variances
                .iter()
                .all(|v| v.is_some_and(|v| v < 1e-3))
        );
    }

    #[test]
    fn box_fit_recovers_a_rotated_l() {
        // A 4.5 m × 1.8 m car at 25°, centre (10, 5): its two near sides, points every 0.1 m.
        let (heading, centre) = (25f64.to_radians(), [10.0, 5.0]);
        let (s, c) = heading.sin_cos();
        let corner = |u: f64, v: f64| [centre[0] + c * u - s * v, centre[1] + s * u + c * v];
        let mut points: Vec<[f64; 2]> = (0..=45)
            .map(|i| corner(-2.25 + 0.1 * i as f64, -0.9))
            .collect();
        points.extend((1..=18).map(|i| corner(-2.25, -0.9 + 0.1 * i as f64)));
        let fit = fit_box(&points, 90).expect("fits");
        assert!(
            (fit.heading - heading).abs() < 1.5f64.to_radians(),
            "{fit:?}"
        );
        assert!(
            (fit.center[0] - 10.0).abs() < 0.1 && (fit.center[1] - 5.0).abs() < 0.1,
            "{fit:?}"
        );
        assert!(
            (fit.length - 4.5).abs() < 0.15 && (fit.width - 1.8).abs() < 0.15,
            "{fit:?}"
        );
        assert!(fit_box(&points[..2], 90).is_none());
    }

    #[test]
    fn no_overlap_fails() {
        let template = ShapeTemplate::new(&l_shape([0.0, 0.0]), &config());
        let far = l_shape([5.0, 5.0]);
        assert!(align_translation(&template, &far, Vector2::zeros(), &config()).is_none());
        assert!(align_translation(&template, &[[0.0, 0.0]], Vector2::zeros(), &config()).is_none());
    }
}
