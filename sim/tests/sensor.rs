//! The virtual LMS200 against known geometry: exact ranges, noise statistics, range
//! modes, per-beam timing against moving bodies, labels, dropouts, mixed pixels, dark
//! targets and the beam-count / scan-rate table.

use std::f64::consts::PI;

use sim::scenario::{Agent, Building, Ego, Footprint, Scenario, Shape, SpeedProfile, World};
use sim::sensor::pattern::{MIRROR_SPEED, ScanPattern};
use sim::sensor::{LmsNoise, NoiseModel, RangeMode, SensorConfig};
use sim::{Frame, Pose2, SimOptions, Simulator};

/// The default sensor with the `Gaussian` noise model (the model before issue 21, which
/// most of these tests check against closed forms).
fn gaussian_default() -> SensorConfig {
    SensorConfig {
        noise_model: NoiseModel::Gaussian,
        ..SensorConfig::default()
    }
}

/// A sensor with every random and edge effect off.
fn ideal_sensor() -> SensorConfig {
    SensorConfig {
        sigma_range: 0.0,
        sigma_bearing: 0.0,
        range_bias: 0.0,
        dropout_probability: 0.0,
        mixed_pixels: false,
        range_at_10pct: 1000.0,
        ..gaussian_default()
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
            ..gaussian_default()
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
            ..gaussian_default()
        })
    };
    assert_eq!(override_of(25.0, 0.5, 180.0).unwrap().scan_rate_hz, 25.0);
    assert!(override_of(30.0, 0.5, 180.0).is_err());
    assert!(override_of(37.5, 0.25, 100.0).is_err());
    assert!(
        ScanPattern::new(&SensorConfig {
            fov_deg: 90.0,
            ..gaussian_default()
        })
        .is_err()
    );
    assert!(
        ScanPattern::new(&SensorConfig {
            resolution_deg: 0.25,
            ..gaussian_default()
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
        ..gaussian_default()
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
        ..gaussian_default()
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

/// FNV-1a over the bits of every range and every per-beam label of `frames`.
fn fingerprint(frames: &[Frame]) -> u64 {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |word: u64| {
        for byte in word.to_le_bytes() {
            hash ^= u64::from(byte);
            hash = hash.wrapping_mul(0x0100_0000_01b3);
        }
    };
    for frame in frames {
        let beams = &frame.truth.beams;
        for i in 0..frame.scan.ranges.len() {
            eat(u64::from(frame.scan.ranges[i].to_bits()));
            eat(u64::from(beams.true_range[i].to_bits()));
            eat(u64::from(beams.class_id[i]));
            eat(u64::from(beams.instance_id[i]));
            eat(u64::from(beams.moving[i]) | u64::from(beams.mixed[i]) << 1);
        }
    }
    hash
}

/// The default (noisy) sensor on a street: a wall, a car crossing in front of it, and a
/// parked box making depth edges; 1 s of scans.
fn gaussian_street(sensor: SensorConfig) -> Scenario {
    let crossing = box_agent([8.0, -12.0], [8.0, 12.0], 12.0, 4.5, 1.8);
    let parked = box_agent([5.5, 3.0], [6.0, 3.0], 0.0, 1.0, 2.0);
    let mut s = scenario(sensor, vec![wall(20.0, None)], vec![crossing, parked]);
    s.duration = 1.0;
    s
}

#[test]
fn the_gaussian_model_is_unchanged() {
    // Fingerprints of the default sensor and of a 1 mm sensor with more noise, computed on
    // main before the second noise model existed (commit d284b62).
    let default = fingerprint(&frames(&gaussian_street(gaussian_default())));
    let fine = SensorConfig {
        range_mode: RangeMode::Mm8,
        sigma_range: 0.02,
        dropout_probability: 0.05,
        beam_divergence: 0.01,
        ..gaussian_default()
    };
    let fine_print = fingerprint(&frames(&gaussian_street(fine.clone())));
    assert_eq!(default, 0x5aae_7f25_7730_2301);
    assert_eq!(fine_print, 0x7920_488e_c127_b8cc);
    // The `Lms` parameters, however wild, do not matter to the `Gaussian` model.
    let wild = LmsNoise {
        sigma: 0.5,
        footprint_scale: 40.0,
        max_incidence: 1.5,
        correlation: 0.99,
        tail_probability: 1.0,
        tail_sigma: 3.0,
        dropout_rate_at_10m: 1.0,
        dropout_range_exponent: 7.0,
        dropout_persistence: 0.99,
        edge_dropout_factor: 1e6,
        spurious_probability: 1.0,
        spurious_max_range: 80.0,
        smoothing: 1.0,
        mixed_pixel_probability: 0.0,
        incidence_sigma: 2.0,
    };
    let wild = SensorConfig {
        noise_model: NoiseModel::Gaussian,
        noise: wild,
        ..fine
    };
    assert_eq!(
        fingerprint(&frames(&gaussian_street(wild))),
        0x7920_488e_c127_b8cc
    );
}

// ---------------------------------------------------------------------------------------
// The `Lms` noise model.

/// `Lms` parameters with every effect off.
fn quiet_lms() -> LmsNoise {
    LmsNoise {
        sigma: 0.0,
        footprint_scale: 0.0,
        correlation: 0.0,
        tail_probability: 0.0,
        tail_sigma: 0.0,
        dropout_rate_at_10m: 0.0,
        dropout_persistence: 0.0,
        edge_dropout_factor: 1.0,
        spurious_probability: 0.0,
        incidence_sigma: 0.0,
        smoothing: 0.0,
        mixed_pixel_probability: 1.0,
        ..LmsNoise::default()
    }
}

/// The ideal sensor with the `Lms` model of `noise`.
fn lms_sensor(noise: LmsNoise) -> SensorConfig {
    SensorConfig {
        noise_model: NoiseModel::Lms,
        noise,
        ..ideal_sensor()
    }
}

/// `seconds` of scans (37.5 per second) of `buildings` seen by `sensor`.
fn run(sensor: SensorConfig, buildings: Vec<Building>, seconds: f64) -> Vec<Frame> {
    let mut s = scenario(sensor, buildings, vec![]);
    s.duration = seconds;
    frames(&s)
}

/// Per scan, each beam's error `range - true_range` when its bearing is within
/// `[lo, hi]` degrees of the sensor axis (either side) and it returned.
fn errors_by_beam(frames: &[Frame], lo: f64, hi: f64) -> Vec<Vec<Option<f64>>> {
    frames
        .iter()
        .map(|frame| {
            (0..frame.scan.ranges.len())
                .map(|i| {
                    let bearing = beam_angle(frame, i).abs().to_degrees();
                    let (range, truth) = (
                        frame.scan.ranges[i] as f64,
                        frame.truth.beams.true_range[i] as f64,
                    );
                    (bearing >= lo && bearing <= hi && range.is_finite() && truth.is_finite())
                        .then_some(range - truth)
                })
                .collect()
        })
        .collect()
}

/// The default sensor's street scene ([`gaussian_street`]) with the `Lms` model.
fn lms_street(noise: LmsNoise) -> Scenario {
    gaussian_street(SensorConfig {
        noise_model: NoiseModel::Lms,
        noise,
        ..gaussian_default()
    })
}

#[test]
fn the_noise_model_defaults_to_lms_and_parses_from_ron() {
    assert_eq!(SensorConfig::default().noise_model, NoiseModel::Lms);
    let config: SensorConfig =
        ron::from_str("(noise_model: Lms, noise: (correlation: 0.7))").unwrap();
    assert_eq!(config.noise_model, NoiseModel::Lms);
    assert_eq!(
        config.noise,
        LmsNoise {
            correlation: 0.7,
            ..LmsNoise::default()
        }
    );
    assert_eq!(LmsNoise::default().max_incidence, 85.0_f64.to_radians());
    assert!(ron::from_str::<SensorConfig>("(noise: (corelation: 0.5))").is_err());
    assert!(ron::from_str::<SensorConfig>("(noise_model: Gauss)").is_err());
}

#[test]
fn the_lms_model_with_gaussian_settings_is_the_gaussian_model() {
    // Constant σ, no correlation, no tails, dropouts of one probability in either state
    // of the chain at every distance: exactly the Gaussian model's arithmetic on the same
    // draws, on a street with bearing noise, mixed pixels, moving and dark bodies.
    let gaussian = SensorConfig {
        sigma_range: 0.02,
        dropout_probability: 0.05,
        ..gaussian_default()
    };
    let lms = LmsNoise {
        sigma: 0.02,
        dropout_rate_at_10m: 0.05,
        dropout_range_exponent: 0.0,
        dropout_persistence: 0.05,
        ..quiet_lms()
    };
    let expected = fingerprint(&frames(&gaussian_street(gaussian.clone())));
    let got = fingerprint(&frames(&gaussian_street(SensorConfig {
        noise_model: NoiseModel::Lms,
        noise: lms,
        ..gaussian
    })));
    assert_eq!(got, expected);
}

#[test]
fn the_lms_model_is_reproducible_and_differs_from_the_gaussian_model() {
    let first = fingerprint(&frames(&lms_street(LmsNoise::default())));
    assert_eq!(
        first,
        fingerprint(&frames(&lms_street(LmsNoise::default())))
    );
    let mut other_seed = lms_street(LmsNoise::default());
    other_seed.seed = 8;
    assert_ne!(first, fingerprint(&frames(&other_seed)));
    assert_ne!(
        first,
        fingerprint(&frames(&gaussian_street(gaussian_default())))
    );
}

#[test]
fn lms_noise_is_correlated_from_beam_to_beam() {
    // A wall 4 m ahead, beams within 30° (at most 4.62 m, normal-ish incidence: no
    // footprint term anyway), 1 mm quantisation: the errors are 0.008 · e_i, e an AR(1)
    // series of coefficient ρ.
    for rho in [0.0, 0.5, 0.8] {
        let sensor = SensorConfig {
            range_mode: RangeMode::Mm8,
            ..lms_sensor(LmsNoise {
                sigma: 0.008,
                correlation: rho,
                ..quiet_lms()
            })
        };
        let scans = errors_by_beam(&run(sensor, vec![wall(4.0, None)], 8.0), 0.0, 30.0);
        let all: Vec<f64> = scans.iter().flatten().flatten().copied().collect();
        let n = all.len() as f64;
        let mean = all.iter().sum::<f64>() / n;
        let variance = all.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
        let (mut lagged, mut pairs) = (0.0, 0.0);
        for scan in &scans {
            for pair in scan.windows(2) {
                if let [Some(a), Some(b)] = pair {
                    lagged += (a - mean) * (b - mean);
                    pairs += 1.0;
                }
            }
        }
        let r = lagged / pairs / variance;
        assert!(pairs > 30_000.0, "{pairs} pairs");
        // Bartlett: the lag-1 sample autocorrelation of an AR(1) series has a standard
        // error of sqrt((1 - ρ²) / n): at most 0.0053 here (ρ = 0, n ≈ 36,000). The 1 mm
        // quantisation (variance 1/12 mm² against 64 mm²) lowers r by 0.1 %.
        let se_r = ((1.0 - rho * rho) / pairs).sqrt();
        assert!((r - rho).abs() < 4.0 * se_r + 0.002, "ρ {rho}: r {r}");
        // The standard deviation's relative standard error for correlated samples:
        // sqrt((1 + ρ²) / (2 n (1 - ρ²))), at most 0.0085 (ρ = 0.8).
        let sd = variance.sqrt();
        let se_sd = ((1.0 + rho * rho) / (2.0 * n * (1.0 - rho * rho))).sqrt();
        assert!(
            (sd / 0.008 - 1.0).abs() < 4.0 * se_sd + 0.002,
            "ρ {rho}: sd {sd}"
        );
    }
}

#[test]
fn lms_noise_grows_at_oblique_incidence() {
    // A wall 1.6 m ahead: beam θ meets it at incidence α = |θ|, d = 1.6 / cos θ, and the
    // noise's 1σ along the beam is sqrt(σ² + (s tan α)² + (d δ tan α)² / 12) (s the
    // incidence sigma, δ the divergence), plus the 1 mm quantisation's 1/12 mm².
    // Normalised by it, the errors are unit normals.
    let sigma = 0.008;
    let divergence = SensorConfig::default().beam_divergence;
    let cases = [
        // (band of bearings, degrees; max_incidence, degrees)
        ((58.0, 62.0), 85.0),
        ((73.0, 77.0), 85.0),
        // Clamped: the footprint term of 65° whatever the incidence beyond it.
        ((73.0, 77.0), 65.0),
    ];
    for ((lo, hi), max_incidence) in cases {
        let sensor = SensorConfig {
            range_mode: RangeMode::Mm8,
            ..lms_sensor(LmsNoise {
                sigma,
                footprint_scale: 1.0,
                incidence_sigma: 0.002,
                max_incidence: f64::to_radians(max_incidence),
                ..quiet_lms()
            })
        };
        let frames = run(sensor, vec![wall(1.6, None)], 16.0);
        let (mut sum, mut sum_sq, mut n) = (0.0, 0.0, 0.0);
        let (mut sum_expected, mut sum_core) = (0.0, 0.0);
        for frame in &frames {
            for i in 0..frame.scan.ranges.len() {
                let theta = beam_angle(frame, i).abs();
                let range = frame.scan.ranges[i] as f64;
                if theta.to_degrees() < lo || theta.to_degrees() > hi || !range.is_finite() {
                    continue;
                }
                let d = 1.6 / theta.cos();
                let tan = theta.min(f64::to_radians(max_incidence)).tan();
                let expected = (sigma * sigma
                    + (0.002 * tan).powi(2)
                    + (d * divergence * tan).powi(2) / 12.0
                    + 1e-6 / 12.0)
                    .sqrt();
                let u = (range - d) / expected;
                sum += u;
                sum_sq += u * u;
                n += 1.0;
                sum_expected += expected;
                sum_core += sigma;
            }
        }
        assert!(n > 8_000.0, "{n} beams in {lo}..{hi}°");
        let sd = (sum_sq / n - (sum / n).powi(2)).sqrt();
        // Relative standard error of a standard deviation: 1 / sqrt(2n) < 0.0071.
        assert!(
            (sd - 1.0).abs() < 4.0 / (2.0 * n).sqrt(),
            "{lo}..{hi}° (max {max_incidence}°): normalised sd {sd}"
        );
        assert!((sum / n).abs() < 4.0 / n.sqrt(), "mean {}", sum / n);
        // Without the incidence terms the normalised sd would be at most 1 / 1.2, far
        // outside the tolerance: the test tells the two apart.
        assert!(sum_expected > 1.2 * sum_core);
    }
}

#[test]
fn lms_dropouts_are_a_markov_chain_rising_with_range() {
    // A wall 10 m ahead, beams within 60° (10 to 20 m), no edge factor: after a return a
    // beam drops with q(d) = 0.03 (d / 10)², after a dropout with 0.4.
    let (rate, persistence) = (0.03, 0.4);
    let sensor = lms_sensor(LmsNoise {
        dropout_rate_at_10m: rate,
        dropout_range_exponent: 2.0,
        dropout_persistence: persistence,
        ..quiet_lms()
    });
    let frames = run(sensor, vec![wall(10.0, None)], 8.0);
    let q = |d: f64| rate * (d / 10.0).powi(2);
    // Entries near (within 25°, 10 to 11 m) and far (45° to 60°, 14 to 20 m): trials,
    // dropouts, expected dropouts, variance.
    let mut entries = [[0.0; 4]; 2];
    let (mut after_drop, mut persisted) = (0.0, 0.0);
    let (mut runs_of_one, mut runs_of_two) = (0.0_f64, 0.0_f64);
    for frame in &frames {
        let in_band = |i: usize| beam_angle(frame, i).abs() < 60.0_f64.to_radians();
        let dropped = |i: usize| frame.scan.ranges[i].is_infinite();
        for i in 1..frame.scan.ranges.len() {
            if !(in_band(i - 1) && in_band(i)) {
                continue;
            }
            if dropped(i - 1) {
                after_drop += 1.0;
                persisted += f64::from(u8::from(dropped(i)));
                continue;
            }
            let bearing = beam_angle(frame, i).abs().to_degrees();
            let d = frame.truth.beams.true_range[i] as f64;
            let bin = if bearing < 25.0 {
                entries.get_mut(0)
            } else if bearing >= 45.0 {
                entries.get_mut(1)
            } else {
                None
            };
            if let Some(bin) = bin {
                bin[0] += 1.0;
                bin[1] += f64::from(u8::from(dropped(i)));
                bin[2] += q(d);
                bin[3] += q(d) * (1.0 - q(d));
            }
            // A run entered at i: its length, when it ends before the band does.
            if dropped(i) && i + 2 < frame.scan.ranges.len() && in_band(i + 2) {
                if !dropped(i + 1) {
                    runs_of_one += 1.0;
                } else if !dropped(i + 2) {
                    runs_of_two += 1.0;
                }
            }
        }
    }
    // Given the previous beam, each beam drops independently of the past: the counts
    // are sums of Bernoulli trials (a martingale), of variance Σ q (1 - q).
    for [trials, drops, expected, variance] in entries {
        assert!(trials > 15_000.0, "{trials}");
        assert!(
            (drops - expected).abs() < 4.0 * variance.sqrt(),
            "{drops} dropouts of {trials}, expected {expected}"
        );
    }
    let sd = (after_drop * persistence * (1.0 - persistence)).sqrt();
    assert!(
        (persisted - persistence * after_drop).abs() < 4.0 * sd,
        "{persisted} of {after_drop} after a dropout"
    );
    // From its entry a run goes on with probability π at each beam: P(length 1) = 1 - π,
    // P(length 2) = π (1 - π), whatever q: 2-runs per 1-run = π exactly (independent
    // dropouts of probability q would give q, here 0.03 to 0.12). By the delta method its
    // standard error is π sqrt(1 / N1 + 1 / N2) ≈ 0.015.
    let ratio = runs_of_two / runs_of_one;
    let se = persistence * (1.0 / runs_of_one + 1.0 / runs_of_two).sqrt();
    assert!(runs_of_one > 1_000.0, "{runs_of_one} runs of one");
    assert!(
        (ratio - persistence).abs() < 4.0 * se,
        "{runs_of_two} runs of two per {runs_of_one} runs of one"
    );
}

/// A comb: 0.6 m teeth every 1.2 m, 8 m ahead of the sensor.
fn comb() -> Vec<Building> {
    (-6..=6)
        .map(|k| Building {
            name: format!("tooth {k}"),
            footprint: Footprint::Rect {
                center: [8.5, 1.2 * f64::from(k)],
                size: [1.0, 0.6],
                yaw: 0.0,
            },
            reflectivity: None,
        })
        .collect()
}

#[test]
fn lms_dropouts_are_likelier_next_to_depth_edges() {
    // A comb: 0.6 m teeth every 1.2 m, 8 m ahead, nothing behind. The beams at a tooth's
    // ends are next to a beam without a surface.
    let teeth = comb();
    let (rate, factor) = (0.05, 3.0);
    let sensor = lms_sensor(LmsNoise {
        dropout_rate_at_10m: rate,
        dropout_range_exponent: 0.0,
        edge_dropout_factor: factor,
        ..quiet_lms()
    });
    let min_depth = sensor.mixed_pixel_min_depth;
    let frames = run(sensor, teeth, 8.0);
    // [trials, dropouts] next to an edge and not.
    let mut counts = [[0.0; 2]; 2];
    for frame in &frames {
        let truth = &frame.truth.beams.true_range;
        let n = truth.len();
        for i in 1..n - 1 {
            let d = truth[i] as f64;
            // Beams on a surface after a beam that was not a dropout (no surface, or a
            // return: nothing else loses a return here).
            let previous_dropped =
                truth[i - 1].is_finite() && frame.scan.ranges[i - 1].is_infinite();
            if !d.is_finite() || previous_dropped {
                continue;
            }
            let gaps = [truth[i - 1] as f64, truth[i + 1] as f64].map(|n| (n - d).abs());
            if gaps.iter().any(|g| (g - min_depth).abs() < 1e-3) {
                continue; // too close to call in f32
            }
            // NaN (no surface on either side) and +inf are jumps.
            let edge = gaps.iter().any(|g| g.is_nan() || *g > min_depth);
            let bin = &mut counts[usize::from(edge)];
            bin[0] += 1.0;
            bin[1] += f64::from(u8::from(frame.scan.ranges[i].is_infinite()));
        }
    }
    for ([trials, drops], p) in counts.into_iter().zip([rate, rate * factor]) {
        assert!(trials > 5_000.0, "{trials} trials at {p}");
        let sd = (trials * p * (1.0 - p)).sqrt();
        assert!(
            (drops - trials * p).abs() < 4.0 * sd,
            "{drops} dropouts of {trials}, expected {}",
            trials * p
        );
    }
}

#[test]
fn lms_reports_spurious_returns_where_nothing_returns() {
    let p = 0.05;
    let sensor = lms_sensor(LmsNoise {
        spurious_probability: p,
        spurious_max_range: 10.0,
        ..quiet_lms()
    });
    // Open space: every beam may be spurious.
    let frames = run(sensor.clone(), vec![], 8.0);
    let (mut beams, mut spurious, mut sum) = (0.0, 0.0, 0.0);
    for frame in &frames {
        let truth = &frame.truth.beams;
        for (i, &range) in frame.scan.ranges.iter().enumerate() {
            beams += 1.0;
            assert!(truth.true_range[i].is_infinite());
            assert_eq!(truth.class_id[i], sim::Class::None.id());
            assert_eq!(truth.instance_id[i], 0);
            assert!(!truth.moving[i] && !truth.mixed[i]);
            assert_eq!(truth.velocity[i], [0.0, 0.0]);
            if range.is_finite() {
                let range = range as f64;
                assert!((0.1..=10.0).contains(&range), "{range}");
                let steps = range / 0.01;
                assert!(
                    (steps - steps.round()).abs() < 1e-3,
                    "{range} is not quantised"
                );
                spurious += 1.0;
                sum += range;
            }
        }
    }
    let sd = (beams * p * (1.0 - p)).sqrt(); // ≈ 72 of ≈ 5,400
    assert!(
        (spurious - beams * p).abs() < 4.0 * sd,
        "{spurious} of {beams}"
    );
    // Uniform on [0.1, 10]: mean 5.05, standard error 9.9 / sqrt(12 N) ≈ 0.04.
    let mean = sum / spurious;
    assert!(
        (mean - 5.05).abs() < 4.0 * 9.9 / (12.0 * spurious).sqrt(),
        "mean {mean}"
    );

    // A dark wall (2 %, seen up to 13.42 m): the beams lost beyond it may be spurious,
    // labelled as no return though their true range is finite; the others are exact.
    let sensor = SensorConfig {
        range_at_10pct: 30.0,
        ..sensor
    };
    let limit = 30.0 * 0.2_f64.sqrt();
    let frames = run(sensor, vec![wall(10.0, Some(0.02))], 8.0);
    let (mut lost, mut spurious) = (0.0, 0.0);
    for frame in &frames {
        let truth = &frame.truth.beams;
        for (i, &range) in frame.scan.ranges.iter().enumerate() {
            let d = truth.true_range[i] as f64;
            if d < limit - 0.01 {
                assert!(
                    (range as f64 - d).abs() < 0.0051,
                    "beam {i}: {range} at {d}"
                );
                assert_eq!(truth.class_id[i], sim::Class::Building.id());
            } else if d > limit + 0.01 && d.is_finite() {
                lost += 1.0;
                if range.is_finite() {
                    spurious += 1.0;
                    assert_eq!(truth.class_id[i], sim::Class::None.id());
                    assert_eq!(truth.instance_id[i], 0);
                    assert!(!truth.mixed[i]);
                }
            }
        }
    }
    let sd = (lost * p * (1.0 - p)).sqrt();
    assert!(lost > 10_000.0, "{lost}");
    assert!(
        (spurious - lost * p).abs() < 4.0 * sd,
        "{spurious} of {lost}"
    );
}

/// `erfc(x)` for x ≥ 0 (Abramowitz & Stegun 7.1.26, absolute error below 1.5e-7).
fn erfc(x: f64) -> f64 {
    let t = 1.0 / (1.0 + 0.327_591_1 * x);
    let poly = t
        * (0.254_829_592
            + t * (-0.284_496_736
                + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    poly * (-x * x).exp()
}

#[test]
fn lms_noise_has_heavy_tails() {
    // A wall 4 m ahead, beams within 30°, σ = 8 mm, no correlation. With probability 0.05
    // a beam also gets N(0, 80 mm): |error| > 5σ = 40 mm for a fraction
    // 0.05 · P(|N(0, sqrt(σ² + τ²))| > 5σ) + 0.95 · P(|N(0, σ)| > 5σ).
    let (sigma, p, tau) = (0.008, 0.05, 0.08);
    let outside = |s: f64| erfc(5.0 * sigma / s / std::f64::consts::SQRT_2);
    let expected = p * outside((sigma * sigma + tau * tau).sqrt()) + (1.0 - p) * 5.733e-7;
    assert!((expected - 0.0309).abs() < 0.0005, "{expected}");
    for (p, expected) in [(p, expected), (0.0, 5.733e-7)] {
        let sensor = SensorConfig {
            range_mode: RangeMode::Mm8,
            ..lms_sensor(LmsNoise {
                sigma,
                tail_probability: p,
                tail_sigma: tau,
                ..quiet_lms()
            })
        };
        let scans = errors_by_beam(&run(sensor, vec![wall(4.0, None)], 8.0), 0.0, 30.0);
        let all: Vec<f64> = scans.iter().flatten().flatten().copied().collect();
        let n = all.len() as f64;
        let far = all.iter().filter(|e| e.abs() > 5.0 * sigma).count() as f64;
        // Binomial: standard error sqrt(n f (1 - f)) ≈ 33 of ≈ 1,100 (n ≈ 36,000).
        let sd = (n * expected * (1.0 - expected)).sqrt();
        assert!(
            (far - n * expected).abs() < 4.0 * sd + 2.0,
            "tail {p}: {far} of {n} beyond 5σ, expected {}",
            n * expected
        );
    }
}

#[test]
fn lms_mixed_pixels_are_kept_with_their_probability() {
    // A comb 8 m ahead before a wall at 15 m: every tooth's ends are depth edges.
    let mut buildings = comb();
    buildings.push(wall(15.0, None));
    let mixed_count = |probability: f64| -> usize {
        let sensor = SensorConfig {
            mixed_pixels: true,
            ..lms_sensor(LmsNoise {
                mixed_pixel_probability: probability,
                ..quiet_lms()
            })
        };
        run(sensor, buildings.clone(), 8.0)
            .iter()
            .map(|f| f.truth.beams.mixed.iter().filter(|m| **m).count())
            .sum()
    };
    let all = mixed_count(1.0);
    assert!(all > 1000, "{all} mixed pixels with probability 1");
    assert_eq!(mixed_count(0.0), 0);
    // Each straddling footprint is kept on its own uniform draw: a binomial share of
    // those kept at probability 1 (the same beams, the same draws otherwise).
    let p = 0.3;
    let kept = mixed_count(p) as f64;
    let standard_error = (p * (1.0 - p) / all as f64).sqrt();
    let share = kept / all as f64;
    assert!(
        (share - p).abs() < 4.0 * standard_error,
        "{share} vs {p} ± {standard_error}"
    );
}
