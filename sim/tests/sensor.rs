//! The virtual LMS200 against known geometry: exact ranges, noise statistics, range
//! modes, per-beam timing against moving bodies, labels, dropouts, mixed pixels, dark
//! targets and the beam-count / scan-rate table.

use std::f64::consts::PI;

use sim::scenario::{Agent, Building, Ego, Footprint, Scenario, Shape, SpeedProfile, World};
use sim::sensor::pattern::{MIRROR_SPEED, ScanPattern};
use sim::sensor::{RangeMode, SensorConfig};
use sim::{Frame, Pose2, SimOptions, Simulator};

/// A sensor with every random and edge effect off.
fn ideal_sensor() -> SensorConfig {
    SensorConfig {
        sigma_range: 0.0,
        sigma_bearing: 0.0,
        range_bias: 0.0,
        dropout_probability: 0.0,
        mixed_pixels: false,
        range_at_10pct: 1000.0,
        ..SensorConfig::default()
    }
}

/// A parked ego at the origin facing +x, the sensor on its origin.
fn still_ego() -> Ego {
    Ego {
        route: vec![[0.0, 0.0], [1.0, 0.0]],
        speed: SpeedProfile::Constant(0.0),
        stops: vec![],
        start_time: 0.0,
        looping: false,
        shape: Some(Shape::Box {
            length: 1.0,
            width: 1.0,
        }),
        mount: Pose2::IDENTITY,
    }
}

/// A wall (1 m thick, 200 m long) whose near face is the line x = `distance`.
fn wall(distance: f64, reflectivity: Option<f64>) -> Building {
    Building {
        name: "wall".into(),
        footprint: Footprint::Rect {
            center: [distance + 0.5, 0.0],
            size: [1.0, 200.0],
            yaw: 0.0,
        },
        reflectivity,
    }
}

fn scenario(sensor: SensorConfig, buildings: Vec<Building>, agents: Vec<Agent>) -> Scenario {
    Scenario {
        name: "test".into(),
        description: String::new(),
        duration: 0.2,
        seed: 7,
        sensor,
        ego: still_ego(),
        world: World {
            buildings,
            ..World::default()
        },
        agents,
        truth: Default::default(),
        physics: Default::default(),
        behaviours: Default::default(),
        params: Default::default(),
        expect: Vec::new(),
    }
}

fn frames(scenario: &Scenario) -> Vec<Frame> {
    Simulator::new(scenario, &SimOptions::default())
        .unwrap()
        .collect()
}

fn beam_angle(frame: &Frame, i: usize) -> f64 {
    frame.scan.angle_min as f64 + i as f64 * frame.scan.angle_increment as f64
}

#[test]
fn a_wall_gives_the_exact_range_at_every_bearing() {
    let frames = frames(&scenario(ideal_sensor(), vec![wall(10.0, None)], vec![]));
    let frame = &frames[0];
    assert_eq!(frame.scan.ranges.len(), 361);
    let mut checked = 0;
    for (i, &range) in frame.scan.ranges.iter().enumerate() {
        let theta = beam_angle(frame, i);
        let expected = 10.0 / theta.cos();
        let truth = frame.truth.beams.true_range[i] as f64;
        if expected <= 81.91
            && theta.abs() < PI / 2.0 - 1e-9
            && (expected * theta.sin()).abs() < 100.0
        {
            assert!(
                (truth - expected).abs() < 1e-4 * expected,
                "beam {i}: {truth} vs {expected}"
            );
            let quantised = (expected / 0.01).round() * 0.01;
            assert!(
                (range as f64 - quantised).abs() < 1e-5 * expected,
                "beam {i}: {range} vs {quantised}"
            );
            assert_eq!(frame.truth.beams.class_id[i], sim::Class::Building.id());
            checked += 1;
        } else if expected > 81.91 + 0.01 {
            assert!(
                range.is_infinite(),
                "beam {i} at {expected} m should be out of range"
            );
        }
    }
    assert!(checked > 300, "{checked} beams checked");
    // Straight ahead is exactly 10 m.
    assert_eq!(frame.scan.ranges[180], 10.0);
}

#[test]
fn range_noise_has_the_configured_sigma_and_bias() {
    let sensor = SensorConfig {
        sigma_range: 0.02,
        range_bias: 0.015,
        range_mode: RangeMode::Mm8,
        ..ideal_sensor()
    };
    let mut s = scenario(sensor, vec![wall(4.0, None)], vec![]);
    s.duration = 4.0;
    let mut errors = Vec::new();
    for frame in frames(&s) {
        for (range, truth) in frame.scan.ranges.iter().zip(&frame.truth.beams.true_range) {
            if range.is_finite() && *truth < 6.0 {
                errors.push(*range as f64 - *truth as f64);
            }
        }
    }
    let n = errors.len() as f64;
    assert!(n > 20_000.0, "{n} samples");
    let mean = errors.iter().sum::<f64>() / n;
    let sd = (errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    // Quantisation to 1 mm adds 1/12 mm² of variance: negligible against 20 mm.
    assert!(
        (mean - 0.015).abs() < 4.0 * 0.02 / n.sqrt() + 1e-4,
        "mean {mean}"
    );
    assert!((sd / 0.02 - 1.0).abs() < 0.03, "sd {sd}");
}

#[test]
fn ranges_are_whole_multiples_of_the_mode_quantum() {
    for (mode, quantum) in [(RangeMode::Mm8, 0.001), (RangeMode::Cm80, 0.01)] {
        let sensor = SensorConfig {
            range_mode: mode,
            sigma_range: 0.003,
            ..ideal_sensor()
        };
        let frames = frames(&scenario(sensor, vec![wall(5.0, None)], vec![]));
        let mut finite = 0;
        for range in frames.iter().flat_map(|f| &f.scan.ranges) {
            if range.is_finite() {
                let steps = *range as f64 / quantum;
                assert!(
                    (steps - steps.round()).abs() < 1e-3,
                    "{range} is not a multiple of {quantum}"
                );
                finite += 1;
            }
        }
        assert!(finite > 100);
    }
}

#[test]
fn the_8_m_mode_reports_nothing_beyond_8191_mm() {
    let sensor = SensorConfig {
        range_mode: RangeMode::Mm8,
        ..ideal_sensor()
    };
    let frames = frames(&scenario(sensor.clone(), vec![wall(9.0, None)], vec![]));
    assert!(frames[0].scan.ranges.iter().all(|r| r.is_infinite()));
    assert!((frames[0].scan.range_max - 8.191).abs() < 1e-6);

    // A wall at 8 m: near-frontal beams see it, oblique ones (beyond 8.191 m) do not.
    let frames = frames_of(scenario(sensor, vec![wall(8.0, None)], vec![]));
    let frame = &frames[0];
    for (i, range) in frame.scan.ranges.iter().enumerate() {
        let distance = 8.0 / beam_angle(frame, i).cos();
        if distance.is_finite() && distance > 0.0 && distance < 8.19 {
            assert!(range.is_finite(), "beam {i} at {distance}");
        } else if distance <= 0.0 || distance > 8.1915 {
            assert!(range.is_infinite(), "beam {i} at {distance}");
        }
    }
}

fn frames_of(s: Scenario) -> Vec<Frame> {
    frames(&s)
}

/// An agent: a box of `length` × `width` driving from `from` to `to` at `speed`.
fn box_agent(from: [f64; 2], to: [f64; 2], speed: f64, length: f64, width: f64) -> Agent {
    Agent {
        name: "box".into(),
        class: "car".into(),
        shape: Some(Shape::Box { length, width }),
        route: vec![from, to],
        speed: SpeedProfile::Constant(speed),
        stops: vec![],
        start_time: 0.0,
        looping: false,
        reflectivity: None,
        behaviour: Default::default(),
        trigger: None,
        route_offset: 0.0,
    }
}

#[test]
fn each_beam_sees_a_moving_body_where_it_is_at_that_beam_s_time() {
    // A 40 m wide, 1 m deep box receding along +x at 20 m/s; its front face is at
    // x = 9.5 + 20 t. Every beam must measure the face where it was at the beam's time.
    let agent = box_agent([10.0, 0.0], [400.0, 0.0], 20.0, 1.0, 40.0);
    let frames = frames(&scenario(ideal_sensor(), vec![], vec![agent.clone()]));
    let mut checked = 0;
    for frame in &frames {
        for i in 0..frame.scan.ranges.len() {
            let truth = frame.truth.beams.true_range[i] as f64;
            if !truth.is_finite() {
                continue;
            }
            let t = frame.scan.stamp + frame.truth.beams.time_offset[i] as f64;
            let theta = beam_angle(frame, i);
            let face = 9.5 + 20.0 * t;
            let y = truth * theta.sin();
            if y.abs() < 19.9 {
                assert!(
                    (truth * theta.cos() - face).abs() < 1e-4,
                    "beam {i} of scan {}",
                    frame.scan.frame
                );
                assert_eq!(frame.truth.beams.instance_id[i], 1);
                assert!(frame.truth.beams.moving[i]);
                assert!((frame.truth.beams.velocity[i][0] - 20.0).abs() < 1e-4);
                checked += 1;
            }
        }
    }
    assert!(checked > 1000);
    // The sweep is visible: the last beam of a scan sees the face farther than the first.
    let frame = &frames[1];
    let first = frame.truth.beams.true_range[60] as f64 * beam_angle(frame, 60).cos();
    let last = frame.truth.beams.true_range[300] as f64 * beam_angle(frame, 300).cos();
    let dt = (frame.truth.beams.time_offset[300] - frame.truth.beams.time_offset[60]) as f64;
    assert!(((last - first) - 20.0 * dt).abs() < 1e-4, "{first} {last}");

    // With simultaneous beams, every beam sees the face at the scan's stamp.
    let sensor = SensorConfig {
        simultaneous_beams: true,
        ..ideal_sensor()
    };
    let frames = frames_of(scenario(sensor, vec![], vec![agent]));
    let frame = &frames[2];
    let face = 9.5 + 20.0 * frame.scan.stamp;
    for i in [60, 180, 300] {
        let x = frame.truth.beams.true_range[i] as f64 * beam_angle(frame, i).cos();
        assert!((x - face).abs() < 1e-4);
        assert_eq!(frame.truth.beams.time_offset[i], 0.0);
    }
}

/// Independent slab test: does the ray from the origin at `angle` meet the axis-aligned box
/// centred at `center` with half sizes `half`?
fn ray_meets_box(angle: f64, center: [f64; 2], half: [f64; 2]) -> bool {
    let d = [angle.cos(), angle.sin()];
    let mut t_min: f64 = 0.0;
    let mut t_max = f64::INFINITY;
    for k in 0..2 {
        let lo = center[k] - half[k];
        let hi = center[k] + half[k];
        if d[k].abs() < 1e-15 {
            if 0.0 < lo || 0.0 > hi {
                return false;
            }
        } else {
            let (a, b) = (lo / d[k], hi / d[k]);
            t_min = t_min.max(a.min(b));
            t_max = t_max.min(a.max(b));
        }
    }
    t_min <= t_max
}

#[test]
fn labels_are_exactly_the_beams_whose_rays_meet_the_object() {
    // A car (4.5 × 1.8 m) crossing 8 m ahead, right to left at 12 m/s, in front of a wall.
    let agent = box_agent([8.0, -12.0], [8.0, 12.0], 12.0, 4.5, 1.8);
    let mut s = scenario(ideal_sensor(), vec![wall(20.0, None)], vec![agent]);
    s.duration = 1.5;
    let mut labelled = 0;
    for frame in frames(&s) {
        for i in 0..frame.scan.ranges.len() {
            let t = frame.scan.stamp + frame.truth.beams.time_offset[i] as f64;
            let y = (-12.0 + 12.0 * t).min(12.0);
            // Heading +y: the car's length lies along the world y axis.
            let hit = ray_meets_box(beam_angle(&frame, i), [8.0, y], [0.9, 2.25]);
            let on_car = frame.truth.beams.instance_id[i] == 1;
            assert_eq!(hit, on_car, "scan {} beam {i}", frame.scan.frame);
            if on_car {
                assert_eq!(frame.truth.beams.class_id[i], sim::Class::Car.id());
                labelled += 1;
            }
        }
        // The object truth counts the same beams; nothing occludes it.
        if let Some(object) = frame.truth.objects.iter().find(|o| o.instance_id == 1) {
            let count = frame
                .truth
                .beams
                .instance_id
                .iter()
                .filter(|&&id| id == 1)
                .count();
            assert_eq!(object.beams as usize, count);
            if count > 0 {
                assert_eq!(object.visible_fraction, 1.0);
            }
            assert_eq!((object.length, object.width), (4.5, 1.8));
        }
    }
    assert!(labelled > 500, "{labelled}");
}

#[test]
fn dropouts_happen_at_the_configured_rate() {
    let p = 0.1;
    let sensor = SensorConfig {
        dropout_probability: p,
        ..ideal_sensor()
    };
    let mut s = scenario(sensor, vec![wall(10.0, None)], vec![]);
    s.duration = 2.0;
    let (mut trials, mut lost) = (0.0, 0.0);
    for frame in frames(&s) {
        for (range, truth) in frame.scan.ranges.iter().zip(&frame.truth.beams.true_range) {
            if truth.is_finite() && *truth < 80.0 {
                trials += 1.0;
                if range.is_infinite() {
                    lost += 1.0;
                }
            }
        }
    }
    let sd = (trials * p * (1.0 - p)).sqrt();
    assert!((lost - trials * p).abs() < 4.0 * sd, "{lost} of {trials}");
}

#[test]
fn mixed_pixels_appear_only_at_depth_edges_and_lie_between_the_surfaces() {
    // A 2 m wide box 5 m ahead in front of a wall at 15 m: two depth edges.
    let sensor = SensorConfig {
        mixed_pixels: true,
        beam_divergence: 0.02,
        mixed_pixel_min_depth: 0.1,
        ..ideal_sensor()
    };
    let parked = box_agent([5.5, 0.0], [6.0, 0.0], 0.0, 1.0, 2.0);
    let frames = frames(&scenario(
        sensor.clone(),
        vec![wall(15.0, None)],
        vec![parked],
    ));
    let mut mixed = 0;
    for frame in &frames {
        let truth = &frame.truth.beams;
        for i in 0..frame.scan.ranges.len() {
            if !truth.mixed[i] {
                continue;
            }
            mixed += 1;
            let theta = beam_angle(frame, i);
            let near = 5.0 / theta.cos();
            let far = 15.0 / theta.cos();
            let range = frame.scan.ranges[i] as f64;
            assert!(
                range > near + 0.05 && range < far - 0.05,
                "beam {i}: {range}"
            );
            // Its edge: the footprint (±0.01 rad) holds the box's silhouette edge.
            let edge = [(1.0_f64).atan2(5.0), (-1.0_f64).atan2(5.0)];
            assert!(
                edge.iter().any(|e| (e - theta).abs() <= 0.0101),
                "beam {i} at {theta}"
            );
        }
    }
    assert!(mixed >= 2, "{mixed} mixed pixels");

    // A lone wall has no mixed pixel.
    let frames = frames_of(scenario(sensor, vec![wall(15.0, None)], vec![]));
    assert!(
        frames
            .iter()
            .all(|f| f.truth.beams.mixed.iter().all(|m| !m))
    );
}

#[test]
fn dark_targets_vanish_beyond_their_range() {
    // Reflectivity 0.02 with 30 m at 10 %: seen up to 30 · sqrt(0.2) ≈ 13.42 m.
    let sensor = SensorConfig {
        range_at_10pct: 30.0,
        ..ideal_sensor()
    };
    let limit = 30.0 * (0.2_f64).sqrt();
    let frames = frames(&scenario(sensor, vec![wall(10.0, Some(0.02))], vec![]));
    let frame = &frames[0];
    let (mut seen, mut lost) = (0, 0);
    for (i, range) in frame.scan.ranges.iter().enumerate() {
        let distance = frame.truth.beams.true_range[i] as f64;
        if distance < limit - 0.01 {
            assert!(range.is_finite());
            seen += 1;
        } else if distance > limit + 0.01 {
            assert!(range.is_infinite());
            assert_eq!(frame.truth.beams.class_id[i], 0);
            lost += 1;
        }
    }
    assert!(seen > 50 && lost > 50, "{seen} seen, {lost} lost");
}

#[test]
fn beam_counts_and_scan_rates_follow_the_link() {
    let cases = [
        (180.0, 1.0, 500_000, false, 181, 75.0),
        (180.0, 0.5, 500_000, false, 361, 37.5),
        (100.0, 0.25, 500_000, false, 401, 18.75),
        (180.0, 0.5, 38_400, false, 361, 5.0),
        // 38400 / (10 · 372) = 10.3 telegrams/s: 75/8.
        (180.0, 1.0, 38_400, false, 181, 9.375),
        (100.0, 1.0, 500_000, false, 101, 75.0),
        (180.0, 0.5, 500_000, true, 361, 37.5),
    ];
    for (fov, resolution, baud, interlaced, beams, rate) in cases {
        let pattern = ScanPattern::new(&SensorConfig {
            fov_deg: fov,
            resolution_deg: resolution,
            baud,
            interlaced,
            ..SensorConfig::default()
        })
        .unwrap();
        assert_eq!(pattern.beam_count(), beams, "{fov}° at {resolution}°");
        assert_eq!(
            pattern.scan_rate_hz, rate,
            "{fov}° at {resolution}°, {baud} Bd"
        );
        assert!((pattern.angle_min() + fov.to_radians() / 2.0).abs() < 1e-12);
        assert!((pattern.angle_max() - fov.to_radians() / 2.0).abs() < 1e-12);
    }
    // The override must be 75/k with k at least the partial-scan count.
    let override_of = |rate, resolution: f64, fov: f64| {
        ScanPattern::new(&SensorConfig {
            scan_rate_hz: Some(rate),
            resolution_deg: resolution,
            fov_deg: fov,
            ..SensorConfig::default()
        })
    };
    assert_eq!(override_of(25.0, 0.5, 180.0).unwrap().scan_rate_hz, 25.0);
    assert!(override_of(30.0, 0.5, 180.0).is_err());
    assert!(override_of(37.5, 0.25, 100.0).is_err());
    assert!(
        ScanPattern::new(&SensorConfig {
            fov_deg: 90.0,
            ..SensorConfig::default()
        })
        .is_err()
    );
    assert!(
        ScanPattern::new(&SensorConfig {
            resolution_deg: 0.25,
            ..SensorConfig::default()
        })
        .is_err()
    );
}

#[test]
fn beam_times_follow_the_mirror() {
    let pattern = ScanPattern::new(&SensorConfig::default()).unwrap();
    let step = 0.5_f64.to_radians() / MIRROR_SPEED;
    assert!((pattern.time_increment - step).abs() < 1e-15);
    assert!((pattern.time_offsets[360] - PI / MIRROR_SPEED).abs() < 1e-12);
    assert!((pattern.sweep_duration() - 1.0 / 150.0).abs() < 1e-12);

    // 0.25°: four 1° partial scans, one per mirror turn.
    let pattern = ScanPattern::new(&SensorConfig {
        fov_deg: 100.0,
        resolution_deg: 0.25,
        ..SensorConfig::default()
    })
    .unwrap();
    assert_eq!(pattern.partial_scans, 4);
    let per_degree = 1.0_f64.to_radians() / MIRROR_SPEED;
    assert!((pattern.time_increment - per_degree).abs() < 1e-15);
    for (i, expected) in [
        (0, 0.0),
        (1, 1.0 / 75.0 + 0.25 * per_degree),
        (2, 2.0 / 75.0 + 0.5 * per_degree),
        (4, per_degree),
        (7, 3.0 / 75.0 + 1.75 * per_degree),
    ] {
        assert!(
            (pattern.time_offsets[i] - expected).abs() < 1e-12,
            "beam {i}"
        );
    }
    // 0.5° interlaced: two partial scans.
    let pattern = ScanPattern::new(&SensorConfig {
        interlaced: true,
        ..SensorConfig::default()
    })
    .unwrap();
    assert!((pattern.time_offsets[1] - (1.0 / 75.0 + 0.5 * per_degree)).abs() < 1e-12);
}

#[test]
fn the_scan_reports_ros_fields() {
    let frames = frames(&scenario(ideal_sensor(), vec![wall(10.0, None)], vec![]));
    let scan = &frames[3].scan;
    assert_eq!(scan.frame, 3);
    assert!((scan.stamp - 3.0 / 37.5).abs() < 1e-12);
    assert!((scan.scan_time - 1.0 / 37.5).abs() < 1e-7);
    assert!((scan.angle_increment as f64 - 0.5_f64.to_radians()).abs() < 1e-7);
    assert!((scan.time_increment as f64 - 0.5_f64.to_radians() / MIRROR_SPEED).abs() < 1e-9);
    assert_eq!(scan.range_min, 0.1);
}
