//! The simulation loop: frame count and stamps, collisions, object truth, determinism,
//! options, errors, and the static ray-casting baseline.

use sim::scenario::{
    Agent, Building, Ego, Footprint, Furniture, FurnitureKind, Parked, Scenario, Shape,
    SpeedProfile, World,
};
use sim::sensor::SensorConfig;
use sim::truth::EGO_INSTANCE;
use sim::{Class, Frame, Pose2, SimError, SimOptions, Simulator};

fn ego_driving(speed: f64) -> Ego {
    Ego {
        route: vec![[0.0, 0.0], [500.0, 0.0]],
        speed: SpeedProfile::Constant(speed),
        stops: vec![],
        start_time: 0.0,
        looping: false,
        shape: None,
        mount: Pose2::new(1.5, 0.0, 0.0),
    }
}

fn agent(class: &str, route: Vec<[f64; 2]>, speed: f64, start_time: f64) -> Agent {
    Agent {
        name: String::new(),
        class: class.into(),
        shape: None,
        route,
        speed: SpeedProfile::Constant(speed),
        stops: vec![],
        start_time,
        looping: false,
        reflectivity: None,
        behaviour: Default::default(),
        trigger: None,
        route_offset: 0.0,
    }
}

fn rect(center: [f64; 2], size: [f64; 2]) -> Building {
    Building {
        name: String::new(),
        footprint: Footprint::Rect {
            center,
            size,
            yaw: 0.0,
        },
        reflectivity: None,
    }
}

fn scenario(ego: Ego, world: World, agents: Vec<Agent>, duration: f64) -> Scenario {
    Scenario {
        name: "test".into(),
        description: String::new(),
        duration,
        seed: 11,
        sensor: SensorConfig::default(),
        ego,
        world,
        agents,
        truth: Default::default(),
        physics: Default::default(),
        behaviours: Default::default(),
        params: Default::default(),
        expect: Vec::new(),
    }
}

/// A street: buildings on both sides, a few agents, furniture and a parked car.
fn street() -> Scenario {
    let world = World {
        buildings: vec![
            rect([50.0, 15.0], [80.0, 10.0]),
            Building {
                name: "L-shaped".into(),
                footprint: Footprint::Polygon(vec![
                    [10.0, -10.0],
                    [90.0, -10.0],
                    [90.0, -30.0],
                    [70.0, -30.0],
                    [70.0, -20.0],
                    [10.0, -20.0],
                ]),
                reflectivity: None,
            },
        ],
        furniture: vec![Furniture {
            kind: FurnitureKind::Pole,
            position: [20.0, 8.0],
            yaw: 0.0,
            shape: None,
        }],
        parked: vec![Parked {
            position: [30.0, -7.0],
            yaw: 0.0,
            shape: None,
            reflectivity: None,
        }],
        traffic_lights: Vec::new(),
    };
    let agents = vec![
        agent("car", vec![[60.0, 3.0], [-20.0, 3.0]], 8.0, 0.0),
        agent("pedestrian", vec![[25.0, 7.0], [25.0, -6.0]], 1.4, 0.0),
        agent("bike", vec![[5.0, -4.0], [80.0, -4.0]], 5.0, 0.0),
    ];
    scenario(ego_driving(6.0), world, agents, 3.0)
}

#[test]
fn frames_come_at_the_scan_rate_until_the_duration_ends() {
    let mut simulator = Simulator::new(&street(), &SimOptions::default()).unwrap();
    assert_eq!(simulator.scan_rate_hz(), 37.5);
    assert_eq!(simulator.beam_count(), 361);
    assert_eq!(simulator.scan_count(), 113); // ceil(3 s · 37.5 Hz)
    let mut count = 0;
    while let Some(frame) = simulator.next_frame() {
        assert_eq!(frame.scan.frame, count);
        assert!((frame.scan.stamp - count as f64 / 37.5).abs() < 1e-12);
        assert_eq!(frame.scan.ranges.len(), 361);
        assert_eq!(frame.truth.beams.true_range.len(), 361);
        count += 1;
    }
    assert_eq!(count, 113);
    assert!(simulator.next_frame().is_none());
}

#[test]
fn the_sensor_pose_and_ego_motion_are_in_the_truth() {
    let frames: Vec<Frame> = Simulator::new(&street(), &SimOptions::default())
        .unwrap()
        .collect();
    let frame = &frames[10];
    let t = frame.scan.stamp;
    let first = frame.truth.world_from_sensor_first;
    assert!((first.x - (6.0 * t + 1.5)).abs() < 1e-9 && first.y.abs() < 1e-12);
    let last = frame.truth.world_from_sensor_last;
    assert!(
        (last.x - first.x - 6.0 / 150.0).abs() < 1e-9,
        "the 180° sweep takes 1/150 s"
    );
    assert_eq!(frame.truth.ego_velocity, [6.0, 0.0]);
    assert_eq!(frame.truth.ego_yaw_rate, 0.0);
}

#[test]
fn object_truth_places_agents_in_the_sensor_frame() {
    let frames: Vec<Frame> = Simulator::new(&street(), &SimOptions::default())
        .unwrap()
        .collect();
    let frame = &frames[0];
    // Agents 1..=3, then the parked car (4).
    let ids: Vec<u32> = frame.truth.objects.iter().map(|o| o.instance_id).collect();
    assert_eq!(ids, vec![1, 2, 3, 4]);
    let car = &frame.truth.objects[0];
    assert_eq!(car.class, Class::Car);
    // The car at (60, 3) heading −x; the sensor at (1.5, 0) heading +x.
    assert!((car.pose_in_sensor.x - 58.5).abs() < 1e-9);
    assert!((car.pose_in_sensor.y - 3.0).abs() < 1e-9);
    assert!((car.pose_in_sensor.yaw.abs() - std::f64::consts::PI).abs() < 1e-9);
    assert_eq!(car.velocity_in_world, [-8.0, 0.0]);
    assert!((car.velocity_in_sensor[0] + 8.0).abs() < 1e-12);
    assert!(car.moving && (car.speed - 8.0).abs() < 1e-12);
    let parked = &frame.truth.objects[3];
    assert!(!parked.moving && parked.speed == 0.0);
    assert_eq!((parked.length, parked.width), (4.5, 1.8));
    let pedestrian = &frame.truth.objects[1];
    assert_eq!((pedestrian.length, pedestrian.width), (0.5, 0.5));
    for object in &frame.truth.objects {
        assert!((0.0..=1.0).contains(&object.visible_fraction));
        let labelled = frame
            .truth
            .beams
            .instance_id
            .iter()
            .filter(|&&id| id == object.instance_id)
            .count();
        assert_eq!(object.beams as usize, labelled);
    }
    // Moving labels only on moving agents.
    for i in 0..361 {
        let id = frame.truth.beams.instance_id[i];
        assert_eq!(
            frame.truth.beams.moving[i],
            (1..=3).contains(&id),
            "beam {i} on {id}"
        );
    }
}

#[test]
fn a_partly_hidden_object_has_a_partial_visible_fraction() {
    // A 10 m wide wall-like box at 20 m, half hidden behind a parked car at 8 m.
    let world = World {
        parked: vec![Parked {
            position: [8.0, 2.0],
            yaw: std::f64::consts::FRAC_PI_2,
            shape: Some(Shape::Box {
                length: 3.0,
                width: 1.0,
            }),
            reflectivity: None,
        }],
        ..World::default()
    };
    // Standing, facing +x along its (zero-speed) route: 1 m deep, 10 m wide.
    let mut target = agent("car", vec![[20.0, 0.0], [21.0, 0.0]], 0.0, 0.0);
    target.shape = Some(Shape::Box {
        length: 1.0,
        width: 10.0,
    });
    let mut ego = ego_driving(0.0);
    ego.mount = Pose2::IDENTITY;
    ego.shape = Some(Shape::Box {
        length: 1.0,
        width: 1.0,
    });
    let s = scenario(ego, world, vec![target], 0.1);
    let frame = Simulator::new(&s, &SimOptions::default())
        .unwrap()
        .next()
        .unwrap();
    let box_truth = frame
        .truth
        .objects
        .iter()
        .find(|o| o.instance_id == 1)
        .unwrap();
    // Target spans atan(±5/19.5) → ~28.7°, the car hides atan((0.5..3.5)/7.5) of it.
    assert!(
        box_truth.visible_fraction > 0.3 && box_truth.visible_fraction < 0.9,
        "{}",
        box_truth.visible_fraction
    );
}

#[test]
fn crossing_routes_at_the_same_time_collide() {
    let world = World::default();
    let mut ego = ego_driving(0.0);
    ego.route = vec![[-100.0, -100.0], [-99.0, -100.0]];
    // Two cars reaching (50, 0) at t = 2 s from the west and from the south.
    let east = agent("car", vec![[30.0, 0.0], [90.0, 0.0]], 10.0, 0.0);
    let north = agent("car", vec![[50.0, -20.0], [50.0, 40.0]], 10.0, 0.0);
    let s = scenario(
        ego.clone(),
        world.clone(),
        vec![east.clone(), north.clone()],
        4.0,
    );
    let collisions: Vec<_> = Simulator::new(&s, &SimOptions::default())
        .unwrap()
        .flat_map(|f| f.truth.collisions)
        .collect();
    assert_eq!(collisions.len(), 1, "{collisions:?}");
    let c = collisions[0];
    assert_eq!((c.a, c.b), (1, 2));
    // Boxes 4.5 × 1.8 first touch when their centres are ~3.15 m from the crossing:
    // around t = 2 − 3.15/10 s, at a step of the default 10 Hz (a multiple of 0.05 s).
    assert!(c.time > 1.5 && c.time < 2.0, "{}", c.time);
    assert!(((c.time * 20.0) - (c.time * 20.0).round()).abs() < 1e-9);

    // The same routes, the second car 3 s late: no collision.
    let mut late = north;
    late.start_time = 3.0;
    let s = scenario(ego, world, vec![east, late], 4.0);
    assert!(
        Simulator::new(&s, &SimOptions::default())
            .unwrap()
            .all(|f| f.truth.collisions.is_empty())
    );
}

#[test]
fn collisions_with_buildings_and_the_ego_are_reported() {
    let world = World {
        buildings: vec![rect([0.0, 60.0], [20.0, 10.0])],
        ..World::default()
    };
    let mut ego = ego_driving(0.0);
    ego.route = vec![[0.0, -30.0], [1.0, -30.0]];
    let into_building = agent("pedestrian", vec![[0.0, 40.0], [0.0, 70.0]], 2.0, 0.0);
    let into_ego = agent("car", vec![[-30.2, -30.0], [30.0, -30.0]], 10.0, 0.0);
    let s = scenario(ego, world, vec![into_building, into_ego], 9.0);
    let collisions: Vec<_> = Simulator::new(&s, &SimOptions::default())
        .unwrap()
        .flat_map(|f| f.truth.collisions)
        .collect();
    // Building id: after the 2 agents (no parked, no furniture) → 3.
    assert!(
        collisions.iter().any(|c| (c.a, c.b) == (1, 3)),
        "{collisions:?}"
    );
    assert!(
        collisions.iter().any(|c| (c.a, c.b) == (2, EGO_INSTANCE)),
        "{collisions:?}"
    );
    // The pedestrian (radius 0.25) reaches the wall at y = 55 at (55 − 0.25 − 40) / 2 =
    // 7.375 s: the first 10 Hz step in contact is at 7.4 s.
    let hit = collisions.iter().find(|c| c.b == 3).unwrap();
    assert!((hit.time - 7.4).abs() < 1e-9, "{}", hit.time);
    // The car (front at x + 2.25) meets the ego's rear (x = −2.25) at t = 2.57 s → 2.6 s.
    let hit = collisions.iter().find(|c| c.b == EGO_INSTANCE).unwrap();
    assert!((hit.time - 2.6).abs() < 1e-9, "{}", hit.time);
}

#[test]
fn the_same_seed_gives_the_same_frames_and_another_seed_differs() {
    let s = street();
    let run = |seed: Option<u64>| -> Vec<Frame> {
        Simulator::new(
            &s,
            &SimOptions {
                seed,
                duration: Some(0.5),
            },
        )
        .unwrap()
        .collect()
    };
    let a = run(None);
    let b = run(None);
    assert_eq!(a.len(), 19);
    assert_eq!(a, b);
    let c = run(Some(12));
    assert_eq!(a.len(), c.len());
    assert_ne!(a, c);
    // Only the noise differs: the noiseless truth is the same.
    assert_eq!(a[5].truth.beams.true_range, c[5].truth.beams.true_range);
    assert_eq!(
        Simulator::new(
            &s,
            &SimOptions {
                seed: Some(12),
                duration: None
            }
        )
        .unwrap()
        .seed(),
        12
    );
}

#[test]
fn an_invalid_scenario_is_refused_with_the_field() {
    let mut s = street();
    s.sensor.fov_deg = 90.0;
    let error = Simulator::new(&s, &SimOptions::default()).err().unwrap();
    let SimError::Invalid(errors) = error;
    assert!(
        errors.issues.iter().any(|i| i.path.contains("fov_deg")),
        "{errors:?}"
    );

    let mut s = street();
    s.agents[0].class = "tram".into();
    assert!(Simulator::new(&s, &SimOptions::default()).is_err());
}

#[test]
fn static_ray_casting_matches_the_noiseless_truth_without_agents() {
    let mut s = street();
    s.agents.clear();
    s.world.parked.clear();
    s.ego.speed = SpeedProfile::Constant(0.0);
    let mut simulator = Simulator::new(&s, &SimOptions::default()).unwrap();
    let frame = simulator.next_frame().unwrap();
    let mut out = Vec::new();
    simulator.raycast_static(frame.truth.world_from_sensor_first, &mut out);
    assert_eq!(out, frame.truth.beams.true_range);
    assert!(out.iter().filter(|r| r.is_finite()).count() > 200);

    let outlines = simulator.static_outlines();
    let classes: Vec<(Class, u32)> = outlines.iter().map(|(c, id, _)| (*c, *id)).collect();
    assert_eq!(
        classes,
        vec![(Class::Pole, 1), (Class::Building, 2), (Class::Building, 3)]
    );
    assert_eq!(outlines[2].2.len(), 6);
}
