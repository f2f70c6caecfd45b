//! Behaviours: IDM car following (never a negative gap, the standing gap s0), red lights,
//! braking for the ego, social-force pedestrians passing each other, triggers, and the
//! validation of the behaviour fields.

use sim::scenario::parse_and_validate;
use sim::world::Scene;
use sim::{Scenario, SimOptions, Simulator};

fn scenario(body: &str) -> Scenario {
    let text = format!("(name: \"behaviours\", duration: 60.0, {body})");
    match parse_and_validate(&text, "test.ron") {
        Ok(scenario) => scenario,
        Err(error) => panic!("{error}\n{text}"),
    }
}

/// Samples the scene every `dt` seconds up to `until`: time and the agents' states.
fn samples(scenario: &Scenario, dt: f64, until: f64) -> Vec<(f64, Vec<sim::agents::BodyState>)> {
    let mut scene = Scene::new(scenario).unwrap();
    let agents = scenario.agents.len();
    let steps = (until / dt).round() as usize;
    (0..=steps)
        .map(|k| {
            let t = k as f64 * dt;
            scene.advance_behaviours(t);
            let states = scene.objects[..agents]
                .iter()
                .map(|o| o.state_at(t))
                .collect();
            (t, states)
        })
        .collect()
}

const STILL_EGO: &str = "ego: (route: [(0.0, -50.0), (1.0, -50.0)], speed: Constant(0.0)),";

#[test]
fn a_follower_never_closes_the_gap_and_stands_s0_behind_a_stopped_leader() {
    // Leader: 8 m/s, stops 15 s at x = 100. Follower: wants 14 m/s, starts 30 m behind.
    let s = scenario(&format!(
        "{STILL_EGO}
         agents: [
           (class: \"car\", behaviour: Idm, route: [(30.0, 0.0), (100.0, 0.0), (400.0, 0.0)],
            speed: Constant(8.0), stops: [(waypoint: 1, duration: 15.0)]),
           (class: \"car\", behaviour: Idm, route: [(0.0, 0.0), (400.0, 0.0)], speed: Constant(14.0)),
         ]"
    ));
    let mut min_gap = f64::INFINITY;
    let mut standing_gaps = Vec::new();
    for (t, states) in samples(&s, 0.01, 45.0) {
        let (lead, follow) = (states[0], states[1]);
        let gap = lead.pose.x - follow.pose.x - 4.5;
        min_gap = min_gap.min(gap);
        if (20.0..25.0).contains(&t) {
            // The leader stands at its stop by then; so must the follower, behind it.
            assert!(
                lead.speed() < 1e-9,
                "leader moving at {t}: {}",
                lead.speed()
            );
            standing_gaps.push((gap, follow.speed()));
        }
        assert!(follow.pose.y.abs() < 1e-12);
    }
    assert!(
        min_gap > 0.0,
        "the follower drove into the leader: gap {min_gap}"
    );
    for (gap, speed) in standing_gaps {
        assert!(speed < 0.05, "follower still moving at {speed} m/s");
        // IDM's standing gap is s0 = 2 m.
        assert!((gap - 2.0).abs() < 0.2, "standing gap {gap}");
    }
}

#[test]
fn a_red_light_stops_a_driver_at_its_line_until_green() {
    // Red for the first 20 s (cycle 10 green, 0 amber, 20 red, 10 s into it at t = 0).
    let s = scenario(&format!(
        "{STILL_EGO}
         world: (traffic_lights: [(position: (60.0, 1.0), reach: 1.5, green: 10.0, amber: 0.0,
                                   red: 20.0, offset: 10.0)]),
         agents: [(class: \"car\", behaviour: Idm, route: [(0.0, 0.0), (300.0, 0.0)],
                   speed: Constant(10.0))]"
    ));
    let trace = samples(&s, 0.05, 30.0);
    for (t, states) in &trace {
        let front = states[0].pose.x + 2.25;
        if *t < 20.0 {
            // IDM creeps to its standing gap: within a few centimetres of the line.
            assert!(front <= 60.1, "front {front} past the line at {t} s");
        }
        if (15.0..20.0).contains(t) {
            assert!(front > 59.5, "stopped short: front at {front}");
            assert!(states[0].speed() < 0.05);
        }
    }
    let (_, last) = trace.last().unwrap();
    assert!(
        last[0].pose.x > 70.0 && last[0].speed() > 5.0,
        "did not go on green"
    );
}

#[test]
fn drivers_brake_for_the_ego_standing_in_their_lane() {
    // The ego (4.5 m box centred on its pose) stands at x = 80 on the driver's line.
    let s = scenario(
        "ego: (route: [(80.0, 0.0), (81.0, 0.0)], speed: Constant(0.0)),
         agents: [(class: \"car\", behaviour: Idm, route: [(0.0, 0.0), (300.0, 0.0)],
                   speed: Constant(12.0))]",
    );
    let trace = samples(&s, 0.02, 40.0);
    let min_gap = trace
        .iter()
        .map(|(_, states)| 80.0 - states[0].pose.x - 4.5)
        .fold(f64::INFINITY, f64::min);
    assert!(min_gap > 1.0, "gap to the ego fell to {min_gap}");
    let (_, last) = trace.last().unwrap();
    assert!(last[0].speed() < 0.05 && 80.0 - last[0].pose.x - 4.5 < 2.5);
}

#[test]
fn pedestrians_walking_head_on_sidestep_and_both_arrive() {
    let s = scenario(&format!(
        "{STILL_EGO}
         agents: [
           (class: \"pedestrian\", behaviour: Social, route: [(0.0, 0.0), (20.0, 0.0)], speed: Constant(1.3)),
           (class: \"pedestrian\", behaviour: Social, route: [(20.0, 0.1), (0.0, 0.1)], speed: Constant(1.3)),
         ]"
    ));
    let trace = samples(&s, 0.05, 40.0);
    let mut closest = f64::INFINITY;
    let mut sidestep: f64 = 0.0;
    for (_, states) in &trace {
        let (a, b) = (states[0].pose, states[1].pose);
        closest = closest.min((a.x - b.x).hypot(a.y - b.y));
        sidestep = sidestep.max(a.y.abs());
    }
    // Two discs of 0.25 m: the social force is soft, they may brush (by at most 5 cm
    // here) but never walk through each other; and they did step aside to pass.
    assert!(closest > 0.45, "they collided: centres {closest} m apart");
    assert!(sidestep > 0.1, "no sidestep: {sidestep}");
    let (_, last) = trace.last().unwrap();
    assert!(
        (last[0].pose.x - 20.0).abs() < 0.5 && last[0].pose.y.abs() < 0.5,
        "{:?}",
        last[0].pose
    );
    assert!(last[1].pose.x.abs() < 0.5, "{:?}", last[1].pose);
}

#[test]
fn a_trigger_starts_an_agent_when_the_ego_comes_near() {
    // The ego drives along y = 0 at 10 m/s; the pedestrian waits at (50, 5) until the
    // ego is within 10 m: at x = 50 − √75, t = 4.1340 s, the first step 4.15 s.
    for behaviour in ["Scripted", "Social"] {
        let s = scenario(&format!(
            "ego: (route: [(0.0, 0.0), (200.0, 0.0)], speed: Constant(10.0)),
             agents: [(class: \"pedestrian\", behaviour: {behaviour}, trigger: EgoWithin(10.0),
                       route: [(50.0, 5.0), (50.0, 20.0)], speed: Constant(1.5))]"
        ));
        let trace = samples(&s, 0.01, 6.0);
        let moved = trace
            .iter()
            .find(|(_, states)| states[0].pose.y > 5.0 + 1e-9)
            .map(|(t, _)| *t)
            .unwrap();
        assert!(
            (4.15..4.2).contains(&moved),
            "{behaviour} started at {moved}"
        );
    }
}

#[test]
fn behaviours_are_deterministic_frame_for_frame() {
    let s = scenario(
        "ego: (route: [(0.0, -3.0), (200.0, -3.0)], speed: Constant(6.0)),
         world: (traffic_lights: [(position: (40.0, 1.0), reach: 1.5, green: 3.0, red: 4.0)]),
         agents: [
           (class: \"car\", behaviour: Idm, route: [(0.0, 0.0), (100.0, 0.0), (100.0, 30.0), (0.0, 30.0)],
            looping: true, speed: Constant(9.0), route_offset: 20.0),
           (class: \"car\", behaviour: Idm, route: [(0.0, 0.0), (100.0, 0.0), (100.0, 30.0), (0.0, 30.0)],
            looping: true, speed: Constant(11.0)),
           (class: \"pedestrian\", behaviour: Social, route: [(30.0, 5.0), (30.0, -8.0)], speed: Constant(1.4)),
         ]",
    );
    let run = || -> Vec<sim::Frame> {
        Simulator::new(&s, &SimOptions::default())
            .unwrap()
            .take(150)
            .collect()
    };
    let (a, b) = (run(), run());
    assert_eq!(a.len(), 150);
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.scan.ranges.len(), y.scan.ranges.len());
        for (r, q) in x.scan.ranges.iter().zip(&y.scan.ranges) {
            assert_eq!(r.to_bits(), q.to_bits());
        }
        assert_eq!(x.truth.objects, y.truth.objects);
    }
    // And rapier never saw the two cars on the lap touch (ids 1 and 2).
    let contacts: Vec<_> = a
        .iter()
        .flat_map(|f| f.truth.collisions.iter())
        .filter(|c| (c.a, c.b) == (1, 2))
        .collect();
    assert!(contacts.is_empty(), "{contacts:?}");
}

#[test]
fn behaviour_fields_are_validated() {
    let text = "(name: \"bad\", duration: 10.0,
      ego: (route: [(0.0, -50.0), (1.0, -50.0)], speed: Constant(1.0)),
      agents: [
        (name: \"p\", class: \"pedestrian\", behaviour: Idm, route: [(0.0, 0.0), (1.0, 0.0)], speed: Constant(1.0)),
        (class: \"car\", route: [(0.0, 10.0), (100.0, 10.0)], speed: Constant(1.0), route_offset: 5.0),
        (class: \"car\", behaviour: Idm, route: [(0.0, 20.0), (100.0, 20.0)], speed: Constant(1.0), route_offset: 150.0),
        (class: \"bike\", behaviour: Idm, trigger: EgoWithin(-1.0), route: [(0.0, 30.0), (10.0, 30.0)], speed: Constant(1.0)),
      ],
      world: (traffic_lights: [(position: (0.0, 0.0), green: 0.0, red: 5.0)]),
      expect: [Detected(agent: \"nobody\", within: 1.0), TprAtLeast(scheme: Probabilistic, value: 1.5)],
    )";
    let error = parse_and_validate(text, "bad.ron").unwrap_err().to_string();
    for expected in [
        "bad.ron:4: agents[0].behaviour: Idm is a driver model",
        "bad.ron:5: agents[1].route_offset: 5 m: a route offset needs behaviour Idm or Social",
        "bad.ron:6: agents[2].route_offset: 150 m is beyond the end of the route (100 m long)",
        "bad.ron:7: agents[3].trigger: EgoWithin needs a positive finite distance",
        "bad.ron:9: world.traffic_lights[0].green: must be finite and > 0, got 0",
        "bad.ron:10: expect[0].agent: no agent is named \"nobody\"",
        "bad.ron:10: expect[1].value: must be a rate in [0, 1], got 1.5",
    ] {
        assert!(error.contains(expected), "missing {expected:?} in\n{error}");
    }
}
