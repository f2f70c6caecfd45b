//! The OpenStreetMap importer on the central-Helsinki extract (`assets/helsinki.osm.pbf`,
//! © OpenStreetMap contributors, ODbL 1.0), checked against independent readings of the
//! file: pyosmium's counts and geodesic areas (`tests/python/count_osm.py`), a Vincenty
//! geodesic, and the file's one-way streets read here with `osmpbf`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use scenegen::Traffic;
use scenegen::osm::{Import, ImportOptions, OsmError, Projection, import};
use sim::Vec2;
use sim::scenario::{Footprint, parse_and_validate, validate};

/// Buildings in the file as pyosmium counts them (433 ways + 67 multipolygon relations),
/// recorded so that a change in either count shows.
const EXPECTED_BUILDING_ELEMENTS: usize = 500;
/// Of which the importer imports (the others are cut by the extract's edge, or a
/// relation whose outer ring is a building way of its own).
const EXPECTED_IMPORTED: usize = 444;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn data() -> PathBuf {
    root().join("assets/helsinki.osm.pbf")
}

fn options(seed: u64) -> ImportOptions {
    ImportOptions {
        traffic: Traffic::Medium,
        seed,
        ..ImportOptions::default()
    }
}

/// The medium-traffic import with seed 1, made once.
fn helsinki() -> &'static Import {
    static IMPORT: OnceLock<Import> = OnceLock::new();
    IMPORT.get_or_init(|| import(&data(), &options(1)).unwrap_or_else(|e| panic!("{e}")))
}

/// The Python interpreter with pyosmium: `URBANSCAN_PYTHON`, else `target/pyenv` under
/// the workspace root (made by `scripts/test.sh`).
fn python() -> PathBuf {
    if let Ok(p) = std::env::var("URBANSCAN_PYTHON") {
        return PathBuf::from(p);
    }
    let venv = root().join("target/pyenv/bin/python");
    assert!(
        venv.exists(),
        "this test needs Python with osmium (tests/python/requirements.txt): run `bash scripts/test.sh` \
         (it installs it into target/pyenv), or set URBANSCAN_PYTHON to an interpreter that has it"
    );
    venv
}

/// `count_osm.py` on the extract, asking for the areas of `ways`.
fn count_osm(ways: &[i64]) -> serde_json::Value {
    let out = Command::new(python())
        .arg(root().join("tests/python/count_osm.py"))
        .arg(data())
        .args(ways.iter().map(|w| w.to_string()))
        .output()
        .expect("python runs");
    assert!(
        out.status.success(),
        "count_osm.py failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("count_osm.py prints JSON")
}

#[test]
fn buildings_imported_plus_skipped_match_an_independent_count() {
    let counted = count_osm(&[]);
    let number = |key: &str| {
        counted[key]
            .as_u64()
            .unwrap_or_else(|| panic!("no {key}: {counted}"))
    };
    let independent = (number("building_ways") + number("building_relations")) as usize;
    assert_eq!(
        independent, EXPECTED_BUILDING_ELEMENTS,
        "pyosmium's count of building ways and relations changed"
    );
    let stats = &helsinki().stats;
    assert_eq!(
        stats.buildings_imported + stats.buildings_skipped,
        independent,
        "imported {} + skipped {} != {independent} building elements in the file",
        stats.buildings_imported,
        stats.buildings_skipped
    );
    assert_eq!(stats.buildings_imported, EXPECTED_IMPORTED);
    // Without a bbox every skipped building is named in a warning.
    let mut named = std::collections::BTreeSet::new();
    for warning in helsinki()
        .warnings
        .iter()
        .filter(|w| w.contains("building"))
    {
        for word in warning.split([' ', ',', ':']) {
            if word.starts_with("way/") || word.starts_with("relation/") {
                named.insert(word.to_string());
            }
        }
    }
    assert_eq!(named.len(), stats.buildings_skipped, "{named:?}");
    assert!(stats.footprints >= stats.buildings_imported);
    assert_eq!(helsinki().scenario.world.buildings.len(), stats.footprints);
}

fn polygon_area(vertices: &[Vec2]) -> f64 {
    let n = vertices.len();
    let twice: f64 = (0..n)
        .map(|i| {
            let (a, b) = (vertices[i], vertices[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum();
    0.5 * twice.abs()
}

#[test]
fn footprint_areas_match_geodesic_areas() {
    // Helsinki Cathedral and the central railway station (concave, 104 nodes).
    let known = [
        (419479428_i64, "Helsingin tuomiokirkko"),
        (122595198, "Helsingin päärautatieasema"),
    ];
    let counted = count_osm(&known.map(|(id, _)| id));
    for (id, name) in known {
        let geodesic = counted["areas"][format!("way/{id}")]
            .as_f64()
            .unwrap_or_else(|| panic!("no area of way/{id}: {counted}"));
        let building = helsinki()
            .scenario
            .world
            .buildings
            .iter()
            .find(|b| b.name == name)
            .unwrap_or_else(|| panic!("no building named {name}"));
        let Footprint::Polygon(vertices) = &building.footprint else {
            panic!("{name} is not a polygon");
        };
        let area = polygon_area(vertices);
        let error = (area - geodesic).abs() / geodesic;
        eprintln!("{name}: footprint {area:.2} m², geodesic {geodesic:.2} m², error {error:.2e}");
        assert!(error < 0.01, "{name}: {area} m² vs geodesic {geodesic} m²");
        // In fact far better: the projection's scale error is ~1e-8 here.
        assert!(error < 1e-4, "{name}: relative error {error}");
    }
}

/// Inverse Vincenty on WGS84: the geodesic distance, metres, between two points (degrees).
fn vincenty(lat1: f64, lon1: f64, lat2: f64, lon2: f64) -> f64 {
    let a = 6_378_137.0_f64;
    let f = 1.0 / 298.257_223_563;
    let b = a * (1.0 - f);
    let l = (lon2 - lon1).to_radians();
    let u1 = ((1.0 - f) * lat1.to_radians().tan()).atan();
    let u2 = ((1.0 - f) * lat2.to_radians().tan()).atan();
    let (su1, cu1) = u1.sin_cos();
    let (su2, cu2) = u2.sin_cos();
    let mut lambda = l;
    for _ in 0..200 {
        let (sl, cl) = lambda.sin_cos();
        let sin_sigma = ((cu2 * sl).powi(2) + (cu1 * su2 - su1 * cu2 * cl).powi(2)).sqrt();
        if sin_sigma == 0.0 {
            return 0.0;
        }
        let cos_sigma = su1 * su2 + cu1 * cu2 * cl;
        let sigma = sin_sigma.atan2(cos_sigma);
        let sin_alpha = cu1 * cu2 * sl / sin_sigma;
        let cos2_alpha = 1.0 - sin_alpha * sin_alpha;
        let cos_2sm = if cos2_alpha != 0.0 {
            cos_sigma - 2.0 * su1 * su2 / cos2_alpha
        } else {
            0.0
        };
        let c = f / 16.0 * cos2_alpha * (4.0 + f * (4.0 - 3.0 * cos2_alpha));
        let previous = lambda;
        lambda = l
            + (1.0 - c)
                * f
                * sin_alpha
                * (sigma
                    + c * sin_sigma * (cos_2sm + c * cos_sigma * (-1.0 + 2.0 * cos_2sm * cos_2sm)));
        if (lambda - previous).abs() < 1e-13 {
            let u_sq = cos2_alpha * (a * a - b * b) / (b * b);
            let big_a =
                1.0 + u_sq / 16384.0 * (4096.0 + u_sq * (-768.0 + u_sq * (320.0 - 175.0 * u_sq)));
            let big_b = u_sq / 1024.0 * (256.0 + u_sq * (-128.0 + u_sq * (74.0 - 47.0 * u_sq)));
            let delta_sigma = big_b
                * sin_sigma
                * (cos_2sm
                    + big_b / 4.0
                        * (cos_sigma * (-1.0 + 2.0 * cos_2sm * cos_2sm)
                            - big_b / 6.0
                                * cos_2sm
                                * (-3.0 + 4.0 * sin_sigma * sin_sigma)
                                * (-3.0 + 4.0 * cos_2sm * cos_2sm)));
            return b * big_a * (sigma - delta_sigma);
        }
    }
    panic!("Vincenty did not converge");
}

#[test]
fn vincenty_matches_a_known_distance() {
    // Flinders Peak to Buninyong (Vincenty 1975; Geoscience Australia): 54 972.271 m.
    let d = vincenty(
        -(37.0 + 57.0 / 60.0 + 3.72030 / 3600.0),
        144.0 + 25.0 / 60.0 + 29.52440 / 3600.0,
        -(37.0 + 39.0 / 60.0 + 10.15610 / 3600.0),
        143.0 + 55.0 / 60.0 + 35.38390 / 3600.0,
    );
    assert!((d - 54_972.271).abs() < 1e-3, "{d}");
}

#[test]
fn projection_round_trips_and_keeps_distances_to_a_centimetre_per_hundred_metres() {
    let projection = helsinki().projection;
    let (lat0, lon0) = projection.origin();
    // The extract's corners and points across it (about 1.0 x 1.7 km).
    let (min_lat, max_lat, min_lon, max_lon) = (60.1641550, 60.1791130, 24.9351762, 24.9534145);
    assert!(lat0 > min_lat && lat0 < max_lat && lon0 > min_lon && lon0 < max_lon);
    let mut points = Vec::new();
    for i in 0..=6 {
        for j in 0..=6 {
            points.push((
                min_lat + (max_lat - min_lat) * i as f64 / 6.0,
                min_lon + (max_lon - min_lon) * j as f64 / 6.0,
            ));
        }
    }
    let mut worst_round_trip: f64 = 0.0;
    for &(lat, lon) in &points {
        let p = projection.to_local(lat, lon);
        let (lat2, lon2) = projection.to_geodetic(p[0], p[1]);
        worst_round_trip = worst_round_trip.max(vincenty(lat, lon, lat2, lon2));
    }
    assert!(
        worst_round_trip < 1e-6,
        "round trip off by {worst_round_trip} m"
    );
    let mut worst_per_100m: f64 = 0.0;
    for (k, &(lat1, lon1)) in points.iter().enumerate() {
        for &(lat2, lon2) in &points[k + 1..] {
            let geodesic = vincenty(lat1, lon1, lat2, lon2);
            let a = projection.to_local(lat1, lon1);
            let b = projection.to_local(lat2, lon2);
            let plane = (a[0] - b[0]).hypot(a[1] - b[1]);
            worst_per_100m = worst_per_100m.max((plane - geodesic).abs() / geodesic * 100.0);
        }
    }
    eprintln!("worst distance error: {worst_per_100m:.3e} m per 100 m");
    assert!(worst_per_100m < 0.01, "{worst_per_100m} m per 100 m");
    // The documented bound: ~(d/R)^2/2 at d ~ 1 km, about 1e-6 m per 100 m.
    assert!(worst_per_100m < 1e-4, "{worst_per_100m} m per 100 m");
    // A far-away frame still works (Quito, near the equator, 2 km east).
    let quito = Projection::new(-0.18, -78.47);
    let (lat, lon) = quito.to_geodetic(2000.0, 0.0);
    assert!((vincenty(-0.18, -78.47, lat, lon) - 2000.0).abs() < 1e-3);
}

fn orientation(a: Vec2, b: Vec2, c: Vec2) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// Whether segments `p q` and `r s` cross or touch.
fn crosses(p: Vec2, q: Vec2, r: Vec2, s: Vec2) -> bool {
    let (d1, d2) = (orientation(r, s, p), orientation(r, s, q));
    let (d3, d4) = (orientation(p, q, r), orientation(p, q, s));
    let straddles = |x: f64, y: f64| (x <= 0.0 && y >= 0.0) || (x >= 0.0 && y <= 0.0);
    let boxes_meet = p[0].min(q[0]) <= r[0].max(s[0])
        && r[0].min(s[0]) <= p[0].max(q[0])
        && p[1].min(q[1]) <= r[1].max(s[1])
        && r[1].min(s[1]) <= p[1].max(q[1]);
    boxes_meet && straddles(d1, d2) && straddles(d3, d4)
}

/// Ray casting, independent of `sim::polygon`.
fn inside(point: Vec2, polygon: &[Vec2]) -> bool {
    let mut inside = false;
    let n = polygon.len();
    let mut j = n - 1;
    for i in 0..n {
        let (a, b) = (polygon[i], polygon[j]);
        if (a[1] > point[1]) != (b[1] > point[1])
            && point[0] < (b[0] - a[0]) * (point[1] - a[1]) / (b[1] - a[1]) + a[0]
        {
            inside = !inside;
        }
        j = i;
    }
    inside
}

fn segment_enters(p: Vec2, q: Vec2, polygon: &[Vec2]) -> bool {
    let n = polygon.len();
    inside(p, polygon)
        || inside(q, polygon)
        || (0..n).any(|i| crosses(p, q, polygon[i], polygon[(i + 1) % n]))
}

#[test]
fn the_scenario_validates_and_no_route_passes_through_a_building() {
    let scenario = &helsinki().scenario;
    validate(scenario, "helsinki").unwrap_or_else(|e| panic!("{e}"));
    let polygons: Vec<(Vec<Vec2>, [f64; 4])> = scenario
        .world
        .buildings
        .iter()
        .map(|b| {
            let Footprint::Polygon(v) = &b.footprint else {
                panic!("not a polygon");
            };
            let bbox = v.iter().fold(
                [
                    f64::INFINITY,
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                    f64::NEG_INFINITY,
                ],
                |m, p| {
                    [
                        m[0].min(p[0]),
                        m[1].min(p[1]),
                        m[2].max(p[0]),
                        m[3].max(p[1]),
                    ]
                },
            );
            (v.clone(), bbox)
        })
        .collect();
    let mut routes: Vec<(String, &Vec<Vec2>, bool)> = scenario
        .agents
        .iter()
        .map(|a| (a.name.clone(), &a.route, a.looping))
        .collect();
    routes.push(("ego".to_string(), &scenario.ego.route, false));
    let mut segments = 0;
    for (name, route, looping) in routes {
        let mut pairs: Vec<(Vec2, Vec2)> = route.windows(2).map(|w| (w[0], w[1])).collect();
        if looping {
            pairs.push((route[route.len() - 1], route[0]));
        }
        for (p, q) in pairs {
            segments += 1;
            for (index, (polygon, bbox)) in polygons.iter().enumerate() {
                let outside = p[0].max(q[0]) < bbox[0]
                    || p[0].min(q[0]) > bbox[2]
                    || p[1].max(q[1]) < bbox[1]
                    || p[1].min(q[1]) > bbox[3];
                assert!(
                    outside || !segment_enters(p, q, polygon),
                    "{name}: segment {p:?} -> {q:?} enters building {index} ({})",
                    scenario.world.buildings[index].name
                );
            }
        }
    }
    assert!(segments > 1000, "only {segments} route segments");
    // Medium traffic as asked, and every class present.
    let stats = &helsinki().stats;
    assert_eq!((stats.cars, stats.bikes, stats.pedestrians), (30, 10, 40));
    assert!(stats.ego_route_length >= 1000.0 && stats.ego_route_length <= 3000.0);
    assert!(scenario.duration > 100.0 && scenario.duration <= 600.0);
    assert!(!scenario.world.furniture.is_empty() && !scenario.world.parked.is_empty());
}

/// One-way road segments in the file, by their local coordinates, pointing the way they
/// are driven, with the number of lanes.
fn oneway_segments(projection: &Projection) -> Vec<(Vec2, Vec2, usize)> {
    let mut nodes: BTreeMap<i64, (f64, f64)> = BTreeMap::new();
    let mut ways: Vec<(Vec<i64>, bool, usize)> = Vec::new();
    osmpbf::ElementReader::from_path(data())
        .expect("the extract opens")
        .for_each(|element| match element {
            osmpbf::Element::Node(n) => {
                nodes.insert(n.id(), (n.lat(), n.lon()));
            }
            osmpbf::Element::DenseNode(n) => {
                nodes.insert(n.id(), (n.lat(), n.lon()));
            }
            osmpbf::Element::Way(w) => {
                let tags: BTreeMap<&str, &str> = w.tags().collect();
                let drivable = tags
                    .get("highway")
                    .is_some_and(|h| scenegen::osm::DRIVABLE_HIGHWAYS.contains(h));
                let reverse = match tags.get("oneway") {
                    Some(&"yes" | &"1" | &"true") => Some(false),
                    Some(&"-1" | &"reverse") => Some(true),
                    _ => None,
                };
                if drivable && let Some(reverse) = reverse {
                    let lanes = tags
                        .get("lanes")
                        .and_then(|l| l.parse().ok())
                        .unwrap_or(1_usize)
                        .max(1);
                    ways.push((w.refs().collect(), reverse, lanes));
                }
            }
            osmpbf::Element::Relation(_) => {}
        })
        .expect("the extract reads");
    let mut out = Vec::new();
    for (refs, reverse, lanes) in ways {
        for pair in refs.windows(2) {
            let (Some(a), Some(b)) = (nodes.get(&pair[0]), nodes.get(&pair[1])) else {
                continue;
            };
            let (a, b) = (projection.to_local(a.0, a.1), projection.to_local(b.0, b.1));
            out.push(if reverse {
                (b, a, lanes)
            } else {
                (a, b, lanes)
            });
        }
    }
    out
}

#[test]
fn cars_drive_one_way_streets_one_way() {
    let import = helsinki();
    let oneway = oneway_segments(&import.projection);
    assert!(oneway.len() > 100, "{} one-way segments", oneway.len());
    let mut checked = 0;
    let mut wrong = Vec::new();
    for agent in import.scenario.agents.iter().filter(|a| a.class == "car") {
        for w in agent.route.windows(2) {
            let (p, q) = (w[0], w[1]);
            let d = [q[0] - p[0], q[1] - p[1]];
            let length = d[0].hypot(d[1]);
            if length < 1.0 {
                continue;
            }
            let mid = [0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1])];
            for (a, b, lanes) in &oneway {
                let e = [b[0] - a[0], b[1] - a[1]];
                let e_length = e[0].hypot(e[1]);
                if e_length < 1.0 {
                    continue;
                }
                let t = ((mid[0] - a[0]) * e[0] + (mid[1] - a[1]) * e[1]) / (e_length * e_length);
                let across = ((mid[0] - a[0]) * e[1] - (mid[1] - a[1]) * e[0]).abs() / e_length;
                let cos = (d[0] * e[0] + d[1] * e[1]) / (length * e_length);
                // On the way (its lanes' width), along it.
                let tolerance = 0.5 + 1.75 * (*lanes as f64 - 1.0);
                if (0.05..=0.95).contains(&t) && across <= tolerance && cos.abs() > 0.95 {
                    checked += 1;
                    if cos < 0.0 {
                        wrong.push((agent.name.clone(), p, q));
                    }
                }
            }
        }
    }
    eprintln!("{checked} car route segments on one-way streets checked");
    assert!(
        checked > 20,
        "only {checked} car segments on one-way streets"
    );
    assert!(wrong.is_empty(), "against the one-way direction: {wrong:?}");
}

#[test]
fn same_file_and_seed_give_the_same_text_which_parses_back() {
    let first = helsinki().to_ron();
    let again = import(&data(), &options(1)).expect("imports").to_ron();
    assert!(first == again, "two imports with seed 1 differ");
    let other = import(&data(), &options(2)).expect("imports").to_ron();
    assert_ne!(first, other, "seed 2 gives the same scenario as seed 1");
    let parsed = parse_and_validate(&first, "helsinki.ron").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(parsed, helsinki().scenario);
    // The header records source, attribution and projection; the description the origin.
    let (lat, lon) = helsinki().projection.origin();
    let header: String = first.lines().take_while(|l| l.starts_with("//")).collect();
    assert!(header.contains("helsinki.osm.pbf"), "{header}");
    assert!(
        header.contains("© OpenStreetMap contributors, ODbL 1.0"),
        "{header}"
    );
    assert!(
        header.contains(&format!("origin lat {lat:.9}, lon {lon:.9}")),
        "{header}"
    );
    assert!(header.contains(Projection::METHOD), "{header}");
    assert!(
        helsinki()
            .scenario
            .description
            .contains(&format!("{lat:.9}"))
    );
}

#[test]
fn the_shipped_helsinki_scenario_is_current() {
    let shipped = std::fs::read_to_string(root().join("scenarios/helsinki.ron"))
        .expect("scenarios/helsinki.ron exists");
    assert!(
        shipped == helsinki().to_ron(),
        "scenarios/helsinki.ron is stale: run `cargo run --release -p urbanscan-scenegen --example import_osm`"
    );
}

#[test]
fn a_bbox_keeps_what_is_inside_and_counts_the_rest() {
    // The south-west quarter of the extract.
    let bbox = [24.9352, 60.1642, 24.9443, 60.1716];
    let options = ImportOptions {
        bbox: Some(bbox),
        traffic: Traffic::Light,
        seed: 3,
        ..ImportOptions::default()
    };
    let import = import(&data(), &options).unwrap_or_else(|e| panic!("{e}"));
    validate(&import.scenario, "bbox").unwrap_or_else(|e| panic!("{e}"));
    let stats = &import.stats;
    assert_eq!(
        stats.buildings_imported + stats.buildings_skipped,
        EXPECTED_BUILDING_ELEMENTS
    );
    assert!(stats.buildings_imported > 20 && stats.buildings_imported < EXPECTED_IMPORTED);
    assert!(
        import
            .warnings
            .iter()
            .any(|w| w.ends_with("buildings not wholly inside the bounding box skipped")),
        "{:?}",
        import.warnings
    );
    // The origin defaults to the bbox's centre; everything lies inside the bbox.
    let (lat, lon) = import.projection.origin();
    assert!((lat - 0.5 * (bbox[1] + bbox[3])).abs() < 1e-12);
    assert!((lon - 0.5 * (bbox[0] + bbox[2])).abs() < 1e-12);
    for building in &import.scenario.world.buildings {
        let Footprint::Polygon(vertices) = &building.footprint else {
            panic!()
        };
        for v in vertices {
            let (lat, lon) = import.projection.to_geodetic(v[0], v[1]);
            assert!(lon >= bbox[0] - 1e-9 && lon <= bbox[2] + 1e-9, "{lon}");
            assert!(lat >= bbox[1] - 1e-9 && lat <= bbox[3] + 1e-9, "{lat}");
        }
    }
}

#[test]
fn options_and_errors_are_clear() {
    assert_eq!("heavy".parse::<Traffic>(), Ok(Traffic::Heavy));
    assert_eq!(" None ".parse::<Traffic>(), Ok(Traffic::None));
    let error = "busy".parse::<Traffic>().unwrap_err().to_string();
    assert_eq!(
        error,
        "unknown traffic level \"busy\": expected one of none, light, medium, heavy"
    );
    let missing = root().join("assets/no-such-file.osm.pbf");
    let error = import(&missing, &ImportOptions::default())
        .unwrap_err()
        .to_string();
    assert!(error.contains("no-such-file.osm.pbf"), "{error}");
    let not_pbf = root().join("assets/README.md");
    let error = import(&not_pbf, &ImportOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("README.md") && error.contains("OSM PBF"),
        "{error}"
    );
    let bad_bbox = ImportOptions {
        bbox: Some([25.0, 60.0, 24.0, 61.0]),
        ..ImportOptions::default()
    };
    let error = import(&data(), &bad_bbox).unwrap_err().to_string();
    assert!(
        error.contains("bbox") && error.contains("helsinki.osm.pbf"),
        "{error}"
    );
    // A bbox with no road in it.
    let empty = ImportOptions {
        bbox: Some([10.0, 50.0, 10.001, 50.001]),
        ..ImportOptions::default()
    };
    let error = import(&data(), &empty).unwrap_err().to_string();
    assert!(error.contains("no drivable road"), "{error}");
    // No traffic: only the ego moves.
    let quiet = import(
        &data(),
        &ImportOptions {
            traffic: Traffic::None,
            parked_cars: false,
            ..ImportOptions::default()
        },
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert!(quiet.scenario.agents.is_empty() && quiet.scenario.world.parked.is_empty());
}

#[test]
fn the_imported_city_simulates() {
    // The whole drive (about 4 minutes of simulated time, 2 s of computing).
    let options = sim::SimOptions::default();
    let simulator =
        sim::Simulator::new(&helsinki().scenario, &options).unwrap_or_else(|e| panic!("{e}"));
    let scans = simulator.scan_count();
    let mut frames = 0;
    let mut returns = 0_usize;
    let mut moving_seen = 0_usize;
    let mut collisions = Vec::new();
    let started = std::time::Instant::now();
    for frame in simulator {
        frames += 1;
        returns += frame
            .scan
            .ranges
            .iter()
            .filter(|r| r.is_finite() && **r < frame.scan.range_max)
            .count();
        moving_seen += frame.truth.objects.iter().filter(|o| o.moving).count();
        collisions.extend(frame.truth.collisions.iter().map(|c| (c.time, c.a, c.b)));
    }
    eprintln!(
        "{frames} scans in {:.2} s: {returns} returns, {moving_seen} moving-object sightings, {} contacts",
        started.elapsed().as_secs_f64(),
        collisions.len()
    );
    assert_eq!(frames as u64, scans);
    assert!(returns > frames * 50, "{returns} returns in {frames} scans");
    assert!(
        moving_seen > 1000,
        "only {moving_seen} moving-object sightings"
    );
}

/// Protocol-buffer field `field` holding `bytes` (wire type 2).
fn pb_bytes(field: u32, bytes: &[u8]) -> Vec<u8> {
    let mut out = pb_varint(u64::from(field << 3 | 2));
    out.extend(pb_varint(bytes.len() as u64));
    out.extend(bytes);
    out
}

fn pb_varint(mut v: u64) -> Vec<u8> {
    let mut out = Vec::new();
    loop {
        let byte = (v & 0x7f) as u8;
        v >>= 7;
        if v == 0 {
            out.push(byte);
            return out;
        }
        out.push(byte | 0x80);
    }
}

/// A PBF file of one OSMData blob holding one relation whose only member has the type
/// number `member_type` (0 node, 1 way, 2 relation; anything else is malformed).
fn pbf_with_relation_member_type(member_type: u64) -> Vec<u8> {
    let mut relation = vec![0x08, 0x01]; // id 1
    relation.extend(pb_bytes(8, &[0])); // roles_sid [0]
    relation.extend(pb_bytes(9, &[0x0a])); // memids [5] (zigzag)
    relation.extend(pb_bytes(10, &pb_varint(member_type))); // types
    let group = pb_bytes(4, &relation);
    let mut block = pb_bytes(1, &pb_bytes(1, b"")); // string table [""]
    block.extend(pb_bytes(2, &group));
    let blob = pb_bytes(1, &block); // raw
    let mut header = pb_bytes(1, b"OSMData");
    header.push(3 << 3); // datasize
    header.extend(pb_varint(blob.len() as u64));
    let mut file = (header.len() as u32).to_be_bytes().to_vec();
    file.extend(header);
    file.extend(blob);
    file
}

/// Regression: osmpbf unwraps a relation member's type, so a file with an unknown type
/// (7) crashed the import with a panic. Contained: an error naming the file and blob.
#[test]
fn a_relation_member_of_an_unknown_type_is_an_error_not_a_panic() {
    let dir = std::env::temp_dir().join(format!("sim-osm-malformed-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // The hand-made file is read: with a valid type, the import gets as far as finding
    // nothing to build.
    let valid = dir.join("valid.osm.pbf");
    std::fs::write(&valid, pbf_with_relation_member_type(1)).unwrap();
    let error = import(&valid, &ImportOptions::default()).unwrap_err();
    assert!(
        !matches!(
            error,
            scenegen::osm::OsmError::Read { .. } | scenegen::osm::OsmError::Malformed { .. }
        ),
        "{error}"
    );
    let bad = dir.join("bad.osm.pbf");
    std::fs::write(&bad, pbf_with_relation_member_type(7)).unwrap();
    let error = import(&bad, &ImportOptions::default()).unwrap_err();
    assert!(
        matches!(error, scenegen::osm::OsmError::Malformed { blob: 0, .. }),
        "{error}"
    );
    let text = error.to_string();
    assert!(
        text.contains("bad.osm.pbf") && text.contains("malformed OSM data in blob 0"),
        "{text}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Fuzz findings 3 and 4: one node moved thousands of kilometres from the others (447-byte
/// files). The first made the spatial grid file a street segment under every 25 m cell of
/// its bounding box (over 2 GB); the second laid 1.9 million parked cars along the street
/// (a 214 MB scenario, 31 s). Both are now refused before anything is laid out, with the
/// extent in the message.
#[test]
fn an_extract_spanning_more_than_a_city_is_refused_with_its_extent() {
    for (file, expected) in [
        ("oom-far-node.osm.pbf", "1728 km × 1650 km"),
        ("far-street-many-parked-cars.osm.pbf", "0 km × 11020 km"),
    ] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data")
            .join(file);
        let result = import(
            &path,
            &ImportOptions {
                traffic: Traffic::Light,
                seed: 1,
                ..ImportOptions::default()
            },
        );
        let Err(error @ OsmError::TooLarge { .. }) = result else {
            panic!("{file}: expected TooLarge, got {result:?}");
        };
        let message = error.to_string();
        assert!(message.contains(expected), "{message}");
        assert!(message.contains("--bbox"), "{message}");
    }
}
