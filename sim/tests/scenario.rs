//! Scenario files: parsing, validation (every class of problem, with its path and line),
//! the shipped scenarios, and the generated reference city.

use std::path::{Path, PathBuf};

use scenegen::reference::reference_city;
use sim::agents::Trajectory;
use sim::geometry::Pose2;
use sim::polygon::{self, Outline};
use sim::scenario::{
    self, Footprint, Furniture, FurnitureKind, LoadError, Parked, Scenario, ScenarioError, Shape,
    SpeedProfile, Stop, ValidationErrors,
};

/// A small valid scenario: a 20 × 10 m building north of a street the ego drives along.
const MINIMAL: &str = r#"(
    name: "minimal",
    duration: 10.0,
    ego: (
        route: [(0.0, 0.0), (50.0, 0.0)],
        speed: Constant(8.0),
    ),
    world: (
        buildings: [
            (name: "north", footprint: Rect(center: (20.0, 15.0), size: (20.0, 10.0))),
        ],
    ),
    agents: [
        (class: "pedestrian", route: [(5.0, 5.0), (30.0, 5.0)], speed: Constant(1.4)),
    ],
)"#;

fn minimal() -> Scenario {
    scenario::parse(MINIMAL, "minimal.ron").unwrap()
}

fn errors(scenario: &Scenario) -> ValidationErrors {
    scenario::validate(scenario, "test").expect_err("the scenario should not validate")
}

/// The single issue at exactly `path`, failing with every issue listed otherwise.
#[track_caller]
fn only_issue_at(errors: &ValidationErrors, path: &str) -> String {
    let at: Vec<_> = errors.issues.iter().filter(|i| i.path == path).collect();
    assert_eq!(at.len(), 1, "expected one issue at {path}, got:\n{errors}");
    at[0].message.clone()
}

// ---------------------------------------------------------------- parsing

#[test]
fn minimal_scenario_parses_with_defaults_and_validates() {
    let s = minimal();
    assert_eq!(s.name, "minimal");
    assert_eq!(s.seed, 0);
    assert_eq!(s.sensor, sim::SensorConfig::default());
    assert_eq!(s.ego.mount, Pose2::new(1.5, 0.0, 0.0));
    assert_eq!(s.truth.moving_speed_threshold, 0.5);
    assert_eq!(s.physics.rate_hz, 10.0);
    assert_eq!(s.agents[0].start_time, 0.0);
    assert!(!s.agents[0].looping);
    assert_eq!(
        s.world.buildings[0].footprint,
        Footprint::Rect {
            center: [20.0, 15.0],
            size: [20.0, 10.0],
            yaw: 0.0
        }
    );
    scenario::validate(&s, "minimal.ron").unwrap();
}

#[test]
fn optional_values_may_omit_some() {
    let text = MINIMAL.replace(
        "size: (20.0, 10.0))",
        "size: (20.0, 10.0)), reflectivity: 0.25",
    );
    let s = scenario::parse(&text, "x.ron").unwrap();
    assert_eq!(s.world.buildings[0].reflectivity, Some(0.25));
}

#[test]
fn syntax_error_names_file_line_and_column() {
    // Line 5 lacks the comma after the route.
    let text = MINIMAL.replace("(50.0, 0.0)],", "(50.0, 0.0)]");
    let error = scenario::parse(&text, "scenarios/broken.ron").unwrap_err();
    let LoadError::Syntax {
        path, line, column, ..
    } = &error
    else {
        panic!("expected a syntax error, got {error:?}");
    };
    assert_eq!(path, "scenarios/broken.ron");
    assert_eq!(*line, 6, "{error}");
    assert_eq!(*column, 9, "{error}");
    let shown = error.to_string();
    assert!(shown.starts_with("scenarios/broken.ron:6:9: "), "{shown}");
    assert!(shown.contains("comma"), "{shown}");
}

#[test]
fn unknown_field_is_a_syntax_error_naming_it() {
    let text = MINIMAL.replace("speed: Constant(1.4)", "speed: Constant(1.4), sped: 3.0");
    let error = scenario::parse(&text, "x.ron").unwrap_err().to_string();
    assert!(error.starts_with("x.ron:14:"), "{error}");
    assert!(error.contains("sped"), "{error}");
}

#[test]
fn missing_file_is_an_io_error_naming_it() {
    let error = scenario::load(Path::new("no/such/file.ron")).unwrap_err();
    assert!(matches!(error, LoadError::Io { .. }));
    assert!(
        error.to_string().starts_with("no/such/file.ron: "),
        "{error}"
    );
}

// ---------------------------------------------------------------- validation

#[test]
fn non_positive_or_nan_duration() {
    for duration in [0.0, -1.0, f64::NAN] {
        let mut s = minimal();
        s.duration = duration;
        let message = only_issue_at(&errors(&s), "duration");
        assert!(message.contains(&duration.to_string()), "{message}");
    }
}

/// Regression: `duration: 1e12` passed, and the simulation then ran forever.
#[test]
fn duration_beyond_the_maximum() {
    let mut s = minimal();
    s.duration = scenario::MAX_DURATION;
    assert!(scenario::validate(&s, "x").is_ok());
    for duration in [scenario::MAX_DURATION + 1.0, 1e12, f64::INFINITY] {
        s.duration = duration;
        let message = only_issue_at(&errors(&s), "duration");
        assert!(message.contains(&duration.to_string()), "{message}");
        if duration.is_finite() {
            assert!(message.contains("at most 86400 s"), "{message}");
        }
    }
}

#[test]
fn route_problems() {
    let mut s = minimal();
    s.agents[0].route = vec![[1.0, 1.0]];
    let message = only_issue_at(&errors(&s), "agents[0].route");
    assert!(
        message.contains("at least two") && message.contains('1'),
        "{message}"
    );

    let mut s = minimal();
    s.agents[0].route[1] = [f64::NAN, 5.0];
    let message = only_issue_at(&errors(&s), "agents[0].route[1]");
    assert!(message.contains("NaN"), "{message}");

    let mut s = minimal();
    s.agents[0].route = vec![[5.0, 5.0], [5.0, 5.0]];
    let message = only_issue_at(&errors(&s), "agents[0].route");
    assert!(
        message.contains("length 0") && message.contains("1.4"),
        "{message}"
    );
    // Standing still on a zero-length route is fine.
    s.agents[0].speed = SpeedProfile::Constant(0.0);
    scenario::validate(&s, "test").unwrap();
}

#[test]
fn speed_problems() {
    let mut s = minimal();
    s.agents[0].speed = SpeedProfile::Constant(-2.0);
    assert!(only_issue_at(&errors(&s), "agents[0].speed").contains("-2"));

    let mut s = minimal();
    s.ego.speed = SpeedProfile::Constant(f64::NAN);
    assert!(only_issue_at(&errors(&s), "ego.speed").contains("NaN"));

    // Two segments need two speeds, a looping open route three.
    let mut s = minimal();
    s.agents[0].route = vec![[5.0, 5.0], [30.0, 5.0], [30.0, 6.0]];
    s.agents[0].speed = SpeedProfile::PerSegment(vec![1.0, 1.0]);
    scenario::validate(&s, "test").unwrap();
    s.agents[0].looping = true;
    let message = only_issue_at(&errors(&s), "agents[0].speed");
    assert!(
        message.contains("2 speed(s)") && message.contains("3 segment(s)"),
        "{message}"
    );
    s.agents[0].speed = SpeedProfile::PerSegment(vec![1.0, -1.0, 1.0]);
    assert!(only_issue_at(&errors(&s), "agents[0].speed[1]").contains("-1"));
}

#[test]
fn stop_and_start_time_problems() {
    let mut s = minimal();
    s.agents[0].stops = vec![
        Stop {
            waypoint: 2,
            duration: 1.0,
        },
        Stop {
            waypoint: 1,
            duration: -3.0,
        },
    ];
    s.agents[0].start_time = -1.0;
    let e = errors(&s);
    let message = only_issue_at(&e, "agents[0].stops[0].waypoint");
    assert!(
        message.contains("no waypoint 2") && message.contains("has 2"),
        "{message}"
    );
    assert!(only_issue_at(&e, "agents[0].stops[1].duration").contains("-3"));
    assert!(only_issue_at(&e, "agents[0].start_time").contains("-1"));
    assert_eq!(e.issues.len(), 3, "{e}");
}

#[test]
fn unknown_class_lists_the_valid_ones() {
    let mut s = minimal();
    s.agents[0].class = "tram".to_string();
    let message = only_issue_at(&errors(&s), "agents[0].class");
    for word in ["\"tram\"", "\"car\"", "\"bike\"", "\"pedestrian\""] {
        assert!(message.contains(word), "{message}");
    }
}

#[test]
fn non_positive_shape_sizes() {
    let mut s = minimal();
    s.agents[0].shape = Some(Shape::Circle { radius: 0.0 });
    s.ego.shape = Some(Shape::Box {
        length: 4.0,
        width: -1.0,
    });
    s.world.buildings[0].footprint = Footprint::Rect {
        center: [20.0, 15.0],
        size: [0.0, 3.0],
        yaw: 0.0,
    };
    s.world.furniture.push(Furniture {
        kind: FurnitureKind::Pole,
        position: [40.0, 8.0],
        yaw: 0.0,
        shape: Some(Shape::Circle { radius: f64::NAN }),
    });
    let e = errors(&s);
    assert!(only_issue_at(&e, "agents[0].shape").contains("radius"));
    assert!(only_issue_at(&e, "ego.shape").contains("-1"));
    assert!(only_issue_at(&e, "world.buildings[0].footprint.size").contains("[0, 3]"));
    assert!(only_issue_at(&e, "world.furniture[0].shape").contains("NaN"));
    assert_eq!(e.issues.len(), 4, "{e}");
}

#[test]
fn reflectivity_outside_zero_one() {
    for (value, valid) in [
        (0.0, false),
        (1.0, true),
        (1.5, false),
        (0.01, true),
        (f64::NAN, false),
    ] {
        let mut s = minimal();
        s.world.buildings[0].reflectivity = Some(value);
        s.agents[0].reflectivity = Some(value);
        match scenario::validate(&s, "test") {
            Ok(()) => assert!(valid, "{value} accepted"),
            Err(e) => {
                assert!(!valid, "{value} rejected: {e}");
                only_issue_at(&e, "world.buildings[0].reflectivity");
                only_issue_at(&e, "agents[0].reflectivity");
            }
        }
    }
}

#[test]
fn bodies_starting_inside_obstacles() {
    let mut s = minimal();
    // The pedestrian starts inside the building (which spans x 10..30, y 10..20).
    s.agents[0].route[0] = [15.0, 12.0];
    // A car starting 0.5 m beside a pole: its 1.8 m wide box overlaps the pole.
    s.world.furniture.push(Furniture {
        kind: FurnitureKind::Pole,
        position: [40.0, -4.5],
        yaw: 0.0,
        shape: None,
    });
    s.agents.push(scenario::Agent {
        name: String::new(),
        class: "car".to_string(),
        shape: None,
        route: vec![[40.0, -4.0], [45.0, -4.0]],
        speed: SpeedProfile::Constant(5.0),
        stops: Vec::new(),
        start_time: 0.0,
        looping: false,
        reflectivity: None,
        behaviour: Default::default(),
        trigger: None,
        route_offset: 0.0,
    });
    // The ego starts in a parked car.
    s.world.parked.push(Parked {
        position: [1.0, 0.5],
        yaw: 0.0,
        shape: None,
        reflectivity: None,
    });
    let e = errors(&s);
    let message = only_issue_at(&e, "agents[0].route[0]");
    assert!(
        message.contains("world.buildings[0]") && message.contains("\"north\""),
        "{message}"
    );
    assert!(only_issue_at(&e, "agents[1].route[0]").contains("world.furniture[0]"));
    assert!(only_issue_at(&e, "ego.route[0]").contains("world.parked[0]"));
    assert_eq!(e.issues.len(), 3, "{e}");

    // 1 m clear of the pole, the car is fine.
    let mut s2 = s.clone();
    s2.agents[0].route[0] = [5.0, 5.0];
    s2.agents[1].route = vec![[40.0, -2.5], [45.0, -2.5]];
    s2.world.parked[0].position = [1.0, 5.0];
    scenario::validate(&s2, "test").unwrap();
}

#[test]
fn building_polygon_problems() {
    let mut s = minimal();
    let square = vec![[0.0, 30.0], [10.0, 30.0], [10.0, 40.0], [0.0, 40.0]];
    let bowtie = vec![[0.0, 30.0], [10.0, 40.0], [10.0, 30.0], [0.0, 40.0]];
    let collinear = vec![[0.0, 30.0], [5.0, 30.0], [10.0, 30.0]];
    let closed = vec![[0.0, 30.0], [10.0, 30.0], [10.0, 40.0], [0.0, 30.0]];
    let concave_u = vec![
        [0.0, 30.0],
        [9.0, 30.0],
        [9.0, 39.0],
        [6.0, 39.0],
        [6.0, 33.0],
        [3.0, 33.0],
        [3.0, 39.0],
        [0.0, 39.0],
    ];
    let polygons = [
        vec![[0.0, 30.0], [1.0, 31.0]],
        bowtie,
        collinear,
        closed,
        square,
        concave_u,
    ];
    s.world.buildings = polygons
        .into_iter()
        .map(|p| scenario::Building {
            name: String::new(),
            footprint: Footprint::Polygon(p),
            reflectivity: None,
        })
        .collect();
    let e = errors(&s);
    assert!(only_issue_at(&e, "world.buildings[0].footprint").contains("at least 3"));
    let message = only_issue_at(&e, "world.buildings[1].footprint");
    assert!(
        message.contains("intersects itself") && message.contains("edge 0"),
        "{message}"
    );
    assert!(only_issue_at(&e, "world.buildings[2].footprint").contains("zero area"));
    assert!(only_issue_at(&e, "world.buildings[3].footprint[0]").contains("repeats the first"));
    assert_eq!(e.issues.len(), 4, "{e}");
}

#[test]
fn sensor_settings() {
    type Change = Box<dyn Fn(&mut sim::SensorConfig)>;
    let cases: Vec<(&str, Change, &str)> = vec![
        ("sensor.fov_deg", Box::new(|c| c.fov_deg = 90.0), "90"),
        (
            "sensor.resolution_deg",
            Box::new(|c| c.resolution_deg = 0.3),
            "0.3",
        ),
        (
            "sensor.resolution_deg",
            Box::new(|c| c.resolution_deg = 0.25),
            "100",
        ),
        ("sensor.baud", Box::new(|c| c.baud = 115_200), "115200"),
        (
            "sensor.scan_rate_hz",
            Box::new(|c| c.scan_rate_hz = Some(0.0)),
            "0",
        ),
        (
            "sensor.scan_rate_hz",
            Box::new(|c| c.scan_rate_hz = Some(30.0)),
            "75/k",
        ),
        (
            "sensor.scan_rate_hz",
            Box::new(|c| {
                c.interlaced = true;
                c.scan_rate_hz = Some(75.0);
            }),
            "2 partial",
        ),
        (
            "sensor.sigma_range",
            Box::new(|c| c.sigma_range = -0.01),
            "-0.01",
        ),
        (
            "sensor.sigma_bearing",
            Box::new(|c| c.sigma_bearing = f64::INFINITY),
            "inf",
        ),
        (
            "sensor.dropout_probability",
            Box::new(|c| c.dropout_probability = 1.5),
            "1.5",
        ),
        ("sensor.range_min", Box::new(|c| c.range_min = -0.1), "-0.1"),
        (
            "sensor.range_min",
            Box::new(|c| {
                c.range_mode = sim::sensor::RangeMode::Mm8;
                c.range_min = 9.0;
            }),
            "8.191",
        ),
        (
            "sensor.beam_divergence",
            Box::new(|c| c.beam_divergence = -1.0),
            "-1",
        ),
        (
            "sensor.noise.sigma",
            Box::new(|c| c.noise.sigma = -0.001),
            "-0.001",
        ),
        (
            "sensor.noise.footprint_scale",
            Box::new(|c| c.noise.footprint_scale = f64::NAN),
            "NaN",
        ),
        (
            "sensor.noise.max_incidence",
            Box::new(|c| c.noise.max_incidence = std::f64::consts::FRAC_PI_2),
            "pi/2",
        ),
        (
            "sensor.noise.max_incidence",
            Box::new(|c| c.noise.max_incidence = -0.1),
            "-0.1",
        ),
        (
            "sensor.noise.correlation",
            Box::new(|c| c.noise.correlation = 1.0),
            "[0, 1)",
        ),
        (
            "sensor.noise.correlation",
            Box::new(|c| c.noise.correlation = -0.2),
            "-0.2",
        ),
        (
            "sensor.noise.tail_probability",
            Box::new(|c| c.noise.tail_probability = 1.1),
            "1.1",
        ),
        (
            "sensor.noise.tail_sigma",
            Box::new(|c| c.noise.tail_sigma = f64::INFINITY),
            "inf",
        ),
        (
            "sensor.noise.dropout_rate_at_10m",
            Box::new(|c| c.noise.dropout_rate_at_10m = -0.5),
            "-0.5",
        ),
        (
            "sensor.noise.dropout_range_exponent",
            Box::new(|c| c.noise.dropout_range_exponent = -1.0),
            "-1",
        ),
        (
            "sensor.noise.dropout_persistence",
            Box::new(|c| c.noise.dropout_persistence = 1.0),
            "[0, 1)",
        ),
        (
            "sensor.noise.edge_dropout_factor",
            Box::new(|c| c.noise.edge_dropout_factor = 0.5),
            "0.5",
        ),
        (
            "sensor.noise.edge_dropout_factor",
            Box::new(|c| c.noise.edge_dropout_factor = f64::INFINITY),
            "inf",
        ),
        (
            "sensor.noise.spurious_probability",
            Box::new(|c| c.noise.spurious_probability = f64::NAN),
            "NaN",
        ),
        (
            "sensor.noise.smoothing",
            Box::new(|c| c.noise.smoothing = 1.5),
            "1.5",
        ),
        (
            "sensor.noise.incidence_sigma",
            Box::new(|c| c.noise.incidence_sigma = -0.01),
            "-0.01",
        ),
        (
            "sensor.noise.smoothing",
            Box::new(|c| c.noise.smoothing = f64::NAN),
            "NaN",
        ),
        (
            "sensor.noise.mixed_pixel_probability",
            Box::new(|c| c.noise.mixed_pixel_probability = -0.1),
            "-0.1",
        ),
        (
            "sensor.noise.spurious_max_range",
            Box::new(|c| {
                c.range_min = 2.0;
                c.noise.spurious_max_range = 2.0;
            }),
            "range_min",
        ),
    ];
    for (path, change, needle) in cases {
        let mut s = minimal();
        change(&mut s.sensor);
        let message = only_issue_at(&errors(&s), path);
        assert!(message.contains(needle), "{path}: {message}");
    }
    // Valid non-default settings.
    let mut s = minimal();
    s.sensor.fov_deg = 100.0;
    s.sensor.resolution_deg = 0.25;
    s.sensor.scan_rate_hz = Some(18.75);
    s.sensor.baud = 38_400;
    scenario::validate(&s, "test").unwrap();
    s.sensor.scan_rate_hz = Some(25.0);
    only_issue_at(&errors(&s), "sensor.scan_rate_hz");
}

#[test]
fn physics_and_truth_settings() {
    let mut s = minimal();
    s.physics.rate_hz = 0.0;
    s.truth.moving_speed_threshold = f64::NAN;
    let e = errors(&s);
    only_issue_at(&e, "physics.rate_hz");
    only_issue_at(&e, "truth.moving_speed_threshold");
}

#[test]
fn every_problem_is_reported_at_once_in_file_order() {
    let mut s = minimal();
    s.duration = -5.0;
    s.sensor.baud = 1;
    s.ego.route.clear();
    s.world.buildings[0].reflectivity = Some(2.0);
    s.agents[0].class = "horse".to_string();
    s.physics.rate_hz = -1.0;
    let e = errors(&s);
    let paths: Vec<&str> = e.issues.iter().map(|i| i.path.as_str()).collect();
    assert_eq!(
        paths,
        [
            "duration",
            "sensor.baud",
            "ego.route",
            "world.buildings[0].reflectivity",
            "agents[0].class",
            "physics.rate_hz"
        ]
    );
    let shown = e.to_string();
    assert_eq!(shown.lines().count(), 6, "{shown}");
    assert!(shown.lines().all(|l| l.starts_with("test: ")), "{shown}");
    assert_eq!(e.at("agents[0]").count(), 1);
}

#[test]
fn problems_in_source_carry_their_line() {
    let text = MINIMAL
        .replace("duration: 10.0", "duration: 0.0")
        .replace("class: \"pedestrian\"", "class: \"ghost\"")
        .replace(
            "(5.0, 5.0), (30.0, 5.0)",
            "(5.0, 5.0), (30.0, 5.0), (31.0, 5.0), (32.0, 5.0)",
        )
        .replace("Constant(1.4)", "PerSegment([1.0, -1.0, 1.0])");
    let error = scenario::parse_and_validate(&text, "scenarios/bad.ron").unwrap_err();
    let ScenarioError::Invalid(e) = error else {
        panic!("expected validation errors, got {error}");
    };
    let lines: Vec<String> = e.to_string().lines().map(str::to_string).collect();
    assert_eq!(lines.len(), 3, "{e}");
    assert!(
        lines[0].starts_with("scenarios/bad.ron:3: duration: "),
        "{}",
        lines[0]
    );
    assert!(
        lines[1].starts_with("scenarios/bad.ron:14: agents[0].class: "),
        "{}",
        lines[1]
    );
    assert!(
        lines[2].starts_with("scenarios/bad.ron:14: agents[0].speed[1]: "),
        "{}",
        lines[2]
    );
}

#[test]
fn source_lines_follow_nesting_lists_and_comments() {
    let text = r#"(
    name: "lines", // a comment with route: [ inside
    duration: 5.0,
    /* block comment: agents: [ */
    ego: (route: [(0.0, 0.0), (10.0, 0.0)], speed: Constant(1.0)),
    world: (
        buildings: [
            (footprint: Polygon([
                (0.0, 20.0),
                (10.0, 30.0),
                (10.0, 20.0),
                (0.0, 30.0),
            ])),
        ],
    ),
    agents: [
        (class: "car", route: [(0.0, -5.0), (5.0, -5.0)], speed: Constant(1.0)),
        (class: "car",
         route: [(0.0, -10.0),
                 (f, -10.0)],
         speed: Constant(1.0)),
    ],
)"#;
    // `f` is not a number: the text does not parse, so check the scanner through a
    // variant that does, and the line map through validation of the parsed one.
    let valid_text = text.replace("(f, -10.0)", "(5.0, -10.0)");
    let mut s = scenario::parse(&valid_text, "lines.ron").unwrap();
    s.agents[1].route[1] = [f64::NAN, -10.0];
    s.agents[1].speed = SpeedProfile::Constant(-1.0);
    let e = scenario::validate_source(&s, &valid_text, "lines.ron").unwrap_err();
    let found: Vec<(String, Option<usize>)> =
        e.issues.iter().map(|i| (i.path.clone(), i.line)).collect();
    assert_eq!(
        found,
        [
            ("world.buildings[0].footprint".to_string(), Some(8)),
            ("agents[1].route[1]".to_string(), Some(20)),
            ("agents[1].speed".to_string(), Some(21)),
        ]
    );
}

// ---------------------------------------------------------------- shipped scenarios

fn scenarios_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios")
}

#[test]
fn every_shipped_scenario_parses_and_validates() {
    let mut found = Vec::new();
    for entry in std::fs::read_dir(scenarios_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "ron") {
            if let Err(e) = scenario::load_and_validate(&path) {
                panic!("{e}");
            }
            found.push(path.file_name().unwrap().to_string_lossy().into_owned());
        }
    }
    found.sort();
    for expected in ["default-street.ron", "static-ego-crossing.ron"] {
        assert!(
            found.iter().any(|f| f == expected),
            "{expected} missing from {found:?}"
        );
    }
}

#[test]
fn default_street_is_what_it_says() {
    let s = scenario::load_and_validate(&scenarios_dir().join("default-street.ron")).unwrap();
    assert_eq!(s.duration, 60.0);
    assert_eq!(s.sensor, sim::SensorConfig::default());
    assert_eq!(s.ego.speed, SpeedProfile::Constant(8.3));
    assert!(s.world.parked.len() >= 10);
    let concave = s
        .world
        .buildings
        .iter()
        .filter(|b| is_concave(&polygon::footprint_vertices(&b.footprint)))
        .count();
    assert!(concave >= 2, "{concave} concave buildings");
    for class in ["car", "bike", "pedestrian"] {
        assert!(s.agents.iter().any(|a| a.class == class), "no {class}");
    }
    // Moving cars at 20-40 km/h in both directions.
    let car_headings: Vec<f64> = s
        .agents
        .iter()
        .filter(|a| a.class == "car")
        .map(|a| Trajectory::new(&a.motion()).state_at(1.0))
        .filter(|state| (20.0 / 3.6..=40.0 / 3.6).contains(&state.speed()))
        .map(|state| state.velocity[0])
        .collect();
    assert!(car_headings.iter().any(|&vx| vx > 0.0) && car_headings.iter().any(|&vx| vx < 0.0));
    assert_bodies_clear_of_static_obstacles(&s);
}

#[test]
fn static_ego_crossing_keeps_the_ego_still() {
    let s = scenario::load_and_validate(&scenarios_dir().join("static-ego-crossing.ron")).unwrap();
    assert_eq!(s.ego.speed, SpeedProfile::Constant(0.0));
    assert!(s.agents.iter().all(|a| a.class == "pedestrian"));
    assert_bodies_clear_of_static_obstacles(&s);
}

#[test]
fn readme_example_parses_validates_and_lists_the_sensor_defaults() {
    let readme = std::fs::read_to_string(scenarios_dir().join("README.md")).unwrap();
    let start = readme.find("```ron\n").expect("a ```ron block") + "```ron\n".len();
    let end = start + readme[start..].find("```").unwrap();
    let s = match scenario::parse_and_validate(&readme[start..end], "README.md") {
        Ok(s) => s,
        Err(e) => panic!("{e}"),
    };
    // The example writes every sensor field out with its default value.
    assert_eq!(s.sensor, sim::SensorConfig::default());
    assert_eq!(s.truth, scenario::TruthConfig::default());
    assert_eq!(s.physics, scenario::PhysicsConfig::default());
    assert_eq!(s.agents.len(), 2);
}

// ---------------------------------------------------------------- reference city

fn is_concave(vertices: &[[f64; 2]]) -> bool {
    let n = vertices.len();
    let sign = polygon::signed_area(vertices).signum();
    (0..n).any(|i| {
        polygon::orientation(vertices[i], vertices[(i + 1) % n], vertices[(i + 2) % n]) * sign < 0.0
    })
}

#[test]
fn reference_city_is_large_varied_and_valid() {
    let s = reference_city(7);
    assert_eq!(s.name, "reference-city");
    assert_eq!(s.duration, 600.0);
    assert_eq!(s.seed, 7);
    assert_eq!(s.sensor, sim::SensorConfig::default());
    scenario::validate(&s, "reference").unwrap();

    let buildings = &s.world.buildings;
    assert!(buildings.len() >= 400, "{} buildings", buildings.len());
    let rectangles = buildings
        .iter()
        .filter(|b| matches!(b.footprint, Footprint::Rect { .. }))
        .count();
    let concave = buildings
        .iter()
        .filter(|b| is_concave(&polygon::footprint_vertices(&b.footprint)))
        .count();
    assert!(
        rectangles >= 100 && concave >= 100,
        "{rectangles} rectangles, {concave} concave"
    );
    assert!(!s.world.furniture.is_empty() && !s.world.parked.is_empty());
    for kind in [
        FurnitureKind::Pole,
        FurnitureKind::Tree,
        FurnitureKind::Bin,
        FurnitureKind::BusShelter,
    ] {
        assert!(
            s.world.furniture.iter().any(|f| f.kind == kind),
            "no {kind:?}"
        );
    }

    assert!(s.agents.len() >= 200, "{} agents", s.agents.len());
    for class in ["car", "bike", "pedestrian"] {
        assert!(
            s.agents.iter().filter(|a| a.class == class).count() >= 20,
            "few {class}s"
        );
    }
    // Every agent keeps moving: looping, and moving at the end of the run.
    for agent in &s.agents {
        let trajectory = Trajectory::new(&agent.motion());
        assert_eq!(trajectory.end_time(), None, "{} stops for good", agent.name);
    }
    let ego = Trajectory::new(&s.ego.motion());
    assert!((ego.state_at(1.0).speed() - 30.0 / 3.6).abs() < 1e-9);
    // The ego's route is about as long as the run: most of it is driven.
    assert!(
        ego.length() > 0.9 * 600.0 * 30.0 / 3.6,
        "ego route {} m",
        ego.length()
    );
}

#[test]
fn reference_city_is_deterministic() {
    assert_eq!(reference_city(3), reference_city(3));
    assert_ne!(reference_city(3), reference_city(4));
}

#[test]
fn reference_city_bodies_stay_clear_of_static_obstacles() {
    assert_bodies_clear_of_static_obstacles(&reference_city(11));
}

/// Every moving body (agents and the ego), placed every 0.5 m along its whole route,
/// overlaps no building, furniture or parked car.
fn assert_bodies_clear_of_static_obstacles(s: &Scenario) {
    let grid = ObstacleGrid::new(s);
    let mut bodies: Vec<(String, Shape, scenario::Motion)> = s
        .agents
        .iter()
        .enumerate()
        .map(|(i, a)| {
            (
                format!("agents[{i}] {}", a.name),
                a.outline_shape().unwrap(),
                a.motion(),
            )
        })
        .collect();
    bodies.push(("ego".to_string(), s.ego.outline_shape(), s.ego.motion()));
    for (name, shape, motion) in bodies {
        let mut route = motion.route.clone();
        if motion.looping && route.first() != route.last() {
            route.push(route[0]);
        }
        for w in route.windows(2) {
            let (a, b) = (w[0], w[1]);
            let length = (b[0] - a[0]).hypot(b[1] - a[1]);
            if length == 0.0 {
                continue;
            }
            let yaw = (b[1] - a[1]).atan2(b[0] - a[0]);
            let steps = (length / 0.5).ceil() as usize;
            for k in 0..=steps {
                let f = k as f64 / steps as f64;
                let pose = Pose2::new(a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f, yaw);
                let body = Outline::of_shape(&shape, &pose);
                if let Some(hit) = grid.first_overlap(&body, [pose.x, pose.y]) {
                    panic!("{name} at ({:.2}, {:.2}) overlaps {hit}", pose.x, pose.y);
                }
            }
        }
    }
}

/// Static outlines bucketed in 10 m cells.
struct ObstacleGrid {
    cells: std::collections::BTreeMap<(i64, i64), Vec<usize>>,
    outlines: Vec<(String, Outline)>,
}

const CELL: f64 = 10.0;

impl ObstacleGrid {
    fn new(s: &Scenario) -> ObstacleGrid {
        let mut outlines = Vec::new();
        for (i, b) in s.world.buildings.iter().enumerate() {
            outlines.push((
                format!("world.buildings[{i}]"),
                Outline::of_footprint(&b.footprint),
            ));
        }
        for (i, f) in s.world.furniture.iter().enumerate() {
            let pose = Pose2::new(f.position[0], f.position[1], f.yaw);
            outlines.push((
                format!("world.furniture[{i}]"),
                Outline::of_shape(&f.outline_shape(), &pose),
            ));
        }
        for (i, p) in s.world.parked.iter().enumerate() {
            let pose = Pose2::new(p.position[0], p.position[1], p.yaw);
            outlines.push((
                format!("world.parked[{i}]"),
                Outline::of_shape(&p.outline_shape(), &pose),
            ));
        }
        let mut cells: std::collections::BTreeMap<(i64, i64), Vec<usize>> = Default::default();
        for (index, (_, outline)) in outlines.iter().enumerate() {
            let (min, max) = bounds(outline);
            for cx in cell(min[0])..=cell(max[0]) {
                for cy in cell(min[1])..=cell(max[1]) {
                    cells.entry((cx, cy)).or_default().push(index);
                }
            }
        }
        ObstacleGrid { cells, outlines }
    }

    /// Bodies are smaller than a cell: the 3 × 3 cells around the centre hold every candidate.
    fn first_overlap(&self, body: &Outline, center: [f64; 2]) -> Option<&str> {
        let (cx, cy) = (cell(center[0]), cell(center[1]));
        for x in cx - 1..=cx + 1 {
            for y in cy - 1..=cy + 1 {
                for &index in self.cells.get(&(x, y)).into_iter().flatten() {
                    let (name, outline) = &self.outlines[index];
                    if outline.overlaps(body) {
                        return Some(name);
                    }
                }
            }
        }
        None
    }
}

fn cell(v: f64) -> i64 {
    (v / CELL).floor() as i64
}

fn bounds(outline: &Outline) -> ([f64; 2], [f64; 2]) {
    match outline {
        Outline::Circle { center, radius } => (
            [center[0] - radius, center[1] - radius],
            [center[0] + radius, center[1] + radius],
        ),
        Outline::Polygon(v) => {
            let xs = v.iter().map(|p| p[0]);
            let ys = v.iter().map(|p| p[1]);
            (
                [
                    xs.clone().fold(f64::INFINITY, f64::min),
                    ys.clone().fold(f64::INFINITY, f64::min),
                ],
                [
                    xs.fold(f64::NEG_INFINITY, f64::max),
                    ys.fold(f64::NEG_INFINITY, f64::max),
                ],
            )
        }
    }
}
