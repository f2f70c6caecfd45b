//! Building footprints from `building=*` ways and `type=multipolygon` relations.
//!
//! Each closed way, and each outer ring of a relation (its outer ways joined end to end),
//! becomes one [`Footprint::Polygon`]: the closing node dropped, consecutive duplicate
//! points and collinear points or spikes removed. Inner rings (courtyards) are not kept:
//! a scenario polygon has no holes. Rings with too few points, no area, or edges that
//! cross are skipped with a warning naming the OSM element; a way left open by less
//! than [`CLOSE_GAP`] is closed.

use super::Context;
use super::read::MemberKind;
use sim::geometry::Vec2;
use sim::polygon;
use sim::scenario::{Building, Footprint};

/// Largest gap between the ends of an open ring that is closed as a repair, metres.
pub const CLOSE_GAP: f64 = 1.0;
/// Points closer than this are one point, metres.
const SAME_POINT: f64 = 1e-3;
/// Smallest footprint area kept, square metres.
const MIN_AREA: f64 = 0.5;

/// Why an OSM building was not imported.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Skip {
    /// Some of its nodes or member ways are not in the file (cut by the extract's edge).
    Incomplete,
    /// Not wholly inside the requested bounding box.
    OutsideBbox,
    /// Something else, said in the text.
    Other(String),
}

/// The result of the building pass.
#[derive(Default)]
pub(crate) struct Buildings {
    /// The footprints, in OSM id order (ways, then relations).
    pub buildings: Vec<Building>,
    /// OSM elements imported (a relation with several outer rings counts once).
    pub imported: usize,
    /// OSM elements skipped, each with its label (`way/123`) and the reason.
    pub skipped: Vec<(String, Skip)>,
    /// Repairs made (closing an open ring), one line each.
    pub repairs: Vec<String>,
}

/// Collects the buildings of the data.
pub(crate) fn buildings(ctx: &Context<'_>) -> Buildings {
    let mut out = Buildings::default();
    for (&id, way) in &ctx.data.ways {
        if !way.tags.contains_key("building") {
            continue;
        }
        let label = format!("way/{id}");
        let name = way
            .tags
            .get("name")
            .cloned()
            .unwrap_or_else(|| label.clone());
        match ring_polygon(ctx, &way.refs, &label) {
            Ok((vertices, repair)) => {
                out.repairs.extend(repair);
                out.buildings.push(building(name, vertices));
                out.imported += 1;
            }
            Err(skip) => out.skipped.push((label, skip)),
        }
    }
    for (&id, relation) in &ctx.data.relations {
        if !relation.tags.contains_key("building") {
            continue;
        }
        let label = format!("relation/{id}");
        if relation.tags.get("type").map(String::as_str) != Some("multipolygon") {
            out.skipped.push((
                label,
                Skip::Other(format!(
                    "a building relation of type {:?}, not a multipolygon",
                    relation.tags.get("type").map(String::as_str).unwrap_or("")
                )),
            ));
            continue;
        }
        let name = relation
            .tags
            .get("name")
            .cloned()
            .unwrap_or_else(|| label.clone());
        let outers: Vec<i64> = relation
            .members
            .iter()
            .filter(|m| m.kind == MemberKind::Way && (m.role == "outer" || m.role.is_empty()))
            .map(|m| m.id)
            .collect();
        let mut refs = Vec::new();
        let mut incomplete = false;
        for way_id in &outers {
            match ctx.data.ways.get(way_id) {
                Some(way) => refs.push((*way_id, way.refs.clone())),
                None => incomplete = true,
            }
        }
        if incomplete {
            out.skipped.push((label, Skip::Incomplete));
            continue;
        }
        if refs.is_empty() {
            out.skipped.push((
                label,
                Skip::Other("a multipolygon without outer ways".into()),
            ));
            continue;
        }
        let rings = assemble(refs);
        let mut polygons = Vec::new();
        let mut failure = None;
        for (ways, ring) in &rings {
            // A ring that is one way already imported as a building of its own.
            if let [only] = ways.as_slice()
                && ctx
                    .data
                    .ways
                    .get(only)
                    .is_some_and(|w| w.tags.contains_key("building"))
            {
                continue;
            }
            match ring_polygon(ctx, ring, &label) {
                Ok((vertices, repair)) => {
                    out.repairs.extend(repair);
                    polygons.push(vertices);
                }
                Err(skip) => failure = Some(skip),
            }
        }
        if let Some(skip) = failure {
            // One bad ring: skip the whole relation, so that a building is never half
            // imported.
            out.skipped.push((label, skip));
            continue;
        }
        if polygons.is_empty() {
            out.skipped.push((
                label,
                Skip::Other("its outer ring is a building way imported on its own".into()),
            ));
            continue;
        }
        let several = polygons.len() > 1;
        for (index, vertices) in polygons.into_iter().enumerate() {
            let name = if several {
                format!("{name} #{}", index + 1)
            } else {
                name.clone()
            };
            out.buildings.push(building(name, vertices));
        }
        out.imported += 1;
    }
    out
}

fn building(name: String, vertices: Vec<Vec2>) -> Building {
    Building {
        name,
        footprint: Footprint::Polygon(vertices),
        reflectivity: None,
    }
}

/// Outer ways joined into rings: each ring with the ways it is made of and its node ids
/// (closed: the last repeats the first, unless the ring could not be closed, which is
/// left to [`ring_polygon`] to repair or reject).
type Rings = Vec<(Vec<i64>, Vec<i64>)>;

fn assemble(mut ways: Vec<(i64, Vec<i64>)>) -> Rings {
    ways.retain(|(_, refs)| !refs.is_empty());
    let mut rings = Vec::new();
    while !ways.is_empty() {
        let (first_id, mut ring) = ways.remove(0);
        let mut ids = vec![first_id];
        while let (Some(&start), Some(&end)) = (ring.first(), ring.last()) {
            if start == end && ring.len() > 1 {
                break;
            }
            let next = ways
                .iter()
                .position(|(_, refs)| refs.first() == Some(&end) || refs.last() == Some(&end));
            let Some(index) = next else {
                // Open: leave it to the repair of open rings.
                break;
            };
            let (id, mut refs) = ways.remove(index);
            if refs.first() != Some(&end) {
                refs.reverse();
            }
            ring.extend(refs.into_iter().skip(1));
            ids.push(id);
        }
        rings.push((ids, ring));
    }
    rings
}

/// The cleaned polygon of a ring of node ids, and the repair made, if any.
fn ring_polygon(
    ctx: &Context<'_>,
    refs: &[i64],
    label: &str,
) -> Result<(Vec<Vec2>, Option<String>), Skip> {
    let mut points = Vec::with_capacity(refs.len());
    let mut outside = false;
    for id in refs {
        let Some(point) = ctx.local(*id) else {
            return Err(Skip::Incomplete);
        };
        outside |= !ctx.node_in_bbox(*id);
        points.push(point);
    }
    if outside {
        return Err(Skip::OutsideBbox);
    }
    let mut repair = None;
    let closed = refs.len() > 1 && refs.first() == refs.last();
    if closed {
        points.pop();
    } else {
        let gap = match (points.first(), points.last()) {
            (Some(a), Some(b)) => distance(*a, *b),
            _ => 0.0,
        };
        if gap > CLOSE_GAP {
            return Err(Skip::Other(format!(
                "its ring is not closed: its ends are {gap:.2} m apart (more than {CLOSE_GAP} m)"
            )));
        }
        repair = Some(format!(
            "{label}: closed its open ring (ends {gap:.2} m apart)"
        ));
    }
    let vertices = clean_ring(points);
    if vertices.len() < 3 {
        return Err(Skip::Other(format!(
            "degenerate: fewer than 3 distinct points ({} left after removing duplicate and collinear ones)",
            vertices.len()
        )));
    }
    let area = polygon::signed_area(&vertices).abs();
    if area.is_nan() || area < MIN_AREA {
        return Err(Skip::Other(format!(
            "degenerate: area {area:.3} m² (less than {MIN_AREA} m²)"
        )));
    }
    if let Some((a, b)) = polygon::self_intersection(&vertices) {
        return Err(Skip::Other(format!(
            "its outline intersects itself (edges {a} and {b} of {} touch)",
            vertices.len()
        )));
    }
    Ok((vertices, repair))
}

fn distance(a: Vec2, b: Vec2) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// A ring (not closed: the first point is not repeated) without consecutive duplicate
/// points, points on the straight line between their neighbours, or spikes (a point
/// where the outline turns back on itself).
pub(crate) fn clean_ring(mut points: Vec<Vec2>) -> Vec<Vec2> {
    while points.len() > 1
        && let (Some(a), Some(b)) = (points.first(), points.last())
        && distance(*a, *b) < SAME_POINT
    {
        points.pop();
    }
    loop {
        let n = points.len();
        if n < 3 {
            return points;
        }
        let mut removed = None;
        for i in 0..n {
            let prev = points[(i + n - 1) % n];
            let here = points[i];
            let next = points[(i + 1) % n];
            if distance(prev, here) < SAME_POINT
                || polygon::distance_to_segment(here, prev, next) < SAME_POINT
            {
                removed = Some(i);
                break;
            }
            let a = [here[0] - prev[0], here[1] - prev[1]];
            let b = [next[0] - here[0], next[1] - here[1]];
            let cross = a[0] * b[1] - a[1] * b[0];
            let dot = a[0] * b[0] + a[1] * b[1];
            let scale = a[0].hypot(a[1]) * b[0].hypot(b[1]);
            if dot < 0.0 && cross.abs() <= 1e-3 * scale {
                removed = Some(i);
                break;
            }
        }
        match removed {
            Some(i) => {
                points.remove(i);
            }
            None => return points,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cleaning_removes_duplicates_collinear_points_and_spikes() {
        let ring = vec![
            [0.0, 0.0],
            [1.0, 0.0],
            [1.0, 0.0],
            [2.0, 0.0],
            [2.0, 2.0],
            // A spike out to x = 5 and back.
            [5.0, 2.0],
            [2.0, 2.0001],
            [0.0, 2.0],
            [0.0, 0.0],
        ];
        let cleaned = clean_ring(ring);
        assert_eq!(cleaned.len(), 4, "{cleaned:?}");
        assert!((polygon::signed_area(&cleaned) - 4.0).abs() < 1e-3);
        assert!(polygon::is_simple(&cleaned));
    }

    #[test]
    fn assembling_joins_ways_end_to_end() {
        let rings = assemble(vec![
            (1, vec![10, 11, 12]),
            (2, vec![14, 13, 12]),
            (3, vec![14, 10]),
        ]);
        assert_eq!(rings.len(), 1);
        assert_eq!(rings[0].0, vec![1, 2, 3]);
        assert_eq!(rings[0].1, vec![10, 11, 12, 13, 14, 10]);
    }
}
