//! `Trajectory::state_at_hinted` gives `state_at`, bit for bit, whatever the hint: on the
//! reference city's every agent and ego, at scan-like runs of times, and on routes with
//! stops, zero-length segments, late starts, ends and loops.

use scenegen::reference::reference_city;
use sim::agents::{BodyState, Trajectory};
use sim::scenario::{Motion, SpeedProfile, Stop};

fn bits(state: BodyState) -> [u64; 6] {
    [
        state.pose.x.to_bits(),
        state.pose.y.to_bits(),
        state.pose.yaw.to_bits(),
        state.velocity[0].to_bits(),
        state.velocity[1].to_bits(),
        state.yaw_rate.to_bits(),
    ]
}

#[track_caller]
fn check(trajectory: &Trajectory, times: impl Iterator<Item = f64>) {
    let mut hint = usize::MAX;
    for (k, t) in times.enumerate() {
        let want = bits(trajectory.state_at(t));
        assert_eq!(
            bits(trajectory.state_at_hinted(t, &mut hint)),
            want,
            "t = {t}"
        );
        // A stale or nonsensical hint changes nothing either.
        let mut wrong = k.wrapping_mul(7919) % 13;
        assert_eq!(
            bits(trajectory.state_at_hinted(t, &mut wrong)),
            want,
            "t = {t}"
        );
    }
}

#[test]
fn hinted_states_are_the_states_on_the_reference_city() {
    let scenario = reference_city(1);
    let mut trajectories: Vec<Trajectory> = scenario
        .agents
        .iter()
        .map(|agent| Trajectory::new(&agent.motion()))
        .collect();
    trajectories.push(Trajectory::new(&scenario.ego.motion()));
    for trajectory in &trajectories {
        // Scan-like runs (beams 1/27000 s apart), and jumps between them, forwards and back.
        check(
            trajectory,
            (0..4000).map(|k| (k / 40) as f64 * 3.7 + (k % 40) as f64 / 27_000.0),
        );
        check(trajectory, (0..500).map(|k| 900.0 - k as f64 * 1.9));
    }
}

#[test]
fn hinted_states_are_the_states_on_awkward_routes() {
    let route = vec![
        [0.0, 0.0],
        [10.0, 0.0],
        [10.0, 0.0],
        [10.0, 5.0],
        [3.0, 8.0],
    ];
    let stops = vec![
        Stop {
            waypoint: 0,
            duration: 2.0,
        },
        Stop {
            waypoint: 2,
            duration: 1.5,
        },
        Stop {
            waypoint: 4,
            duration: 3.0,
        },
    ];
    for looping in [false, true] {
        for start_time in [0.0, 4.25] {
            let motion = Motion {
                route: route.clone(),
                speed: SpeedProfile::PerSegment(vec![2.0, 1.0, 3.0, 0.5, 1.5]),
                stops: stops.clone(),
                start_time,
                looping,
            };
            let trajectory = Trajectory::new(&motion);
            check(&trajectory, (0..6000).map(|k| -1.0 + k as f64 * 0.0173));
            check(&trajectory, (0..200).map(|k| 100.0 - k as f64 * 0.61));
            check(
                &trajectory,
                [f64::NAN, f64::INFINITY, -f64::INFINITY].into_iter(),
            );
        }
    }
}
