//! Property: a scenario written as RON (`scenegen::to_ron`, as `generate` and
//! `import-osm` write it) and read back is the same scenario, and writes the same text
//! again. Scenarios built from the small street with arbitrary names and descriptions
//! (any Unicode, quotes and escapes included), finite numbers of any magnitude (zero of
//! either sign, subnormals, the extremes), agents, buildings, stops and parameters.

use std::collections::BTreeMap;

use proptest::prelude::*;
use sim::scenario::{
    Agent, Behaviour, Building, Footprint, Scenario, SpeedProfile, Stop, Trigger, parse,
};

fn base() -> Scenario {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../tests/data/small-street.ron"
    );
    parse(&std::fs::read_to_string(path).unwrap(), "small-street.ron").unwrap()
}

/// Any finite number, the awkward ones often.
fn number() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -1e3f64..1e3,
        2 => any::<f64>().prop_filter("finite", |v| v.is_finite()),
        1 => prop_oneof![
            Just(0.0),
            Just(-0.0),
            Just(f64::MIN_POSITIVE),
            Just(5e-324),
            Just(f64::MAX),
            Just(f64::MIN),
            Just(0.1 + 0.2),
        ],
    ]
}

fn point() -> impl Strategy<Value = [f64; 2]> {
    [number(), number()]
}

fn agent() -> impl Strategy<Value = Agent> {
    (
        (
            any::<String>(),
            any::<String>(),
            proptest::collection::vec(point(), 0..5),
            prop_oneof![
                number().prop_map(SpeedProfile::Constant),
                proptest::collection::vec(number(), 0..4).prop_map(SpeedProfile::PerSegment),
            ],
            proptest::collection::vec(
                (any::<usize>(), number())
                    .prop_map(|(waypoint, duration)| Stop { waypoint, duration }),
                0..3,
            ),
        ),
        (
            number(),
            any::<bool>(),
            proptest::option::of(number()),
            prop_oneof![
                Just(Behaviour::Scripted),
                Just(Behaviour::Idm),
                Just(Behaviour::Social)
            ],
            proptest::option::of(prop_oneof![
                number().prop_map(Trigger::EgoWithin),
                number().prop_map(Trigger::At),
            ]),
            number(),
        ),
    )
        .prop_map(
            |(
                (name, class, route, speed, stops),
                (start_time, looping, reflectivity, behaviour, trigger, route_offset),
            )| Agent {
                name,
                class,
                shape: None,
                route,
                speed,
                stops,
                start_time,
                looping,
                reflectivity,
                behaviour,
                trigger,
                route_offset,
            },
        )
}

fn building() -> impl Strategy<Value = Building> {
    (
        any::<String>(),
        prop_oneof![
            (point(), point(), number()).prop_map(|(center, size, yaw)| Footprint::Rect {
                center,
                size,
                yaw
            }),
            proptest::collection::vec(point(), 0..6).prop_map(Footprint::Polygon),
        ],
        proptest::option::of(number()),
    )
        .prop_map(|(name, footprint, reflectivity)| Building {
            name,
            footprint,
            reflectivity,
        })
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 256,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(16),
        ..ProptestConfig::default()
    })]

    #[test]
    fn a_scenario_written_and_read_back_is_the_same(
        name in any::<String>(),
        description in any::<String>(),
        duration in number(),
        seed in any::<u64>(),
        agents in proptest::collection::vec(agent(), 0..4),
        buildings in proptest::collection::vec(building(), 0..3),
        params in proptest::collection::btree_map("[a-z][a-z_.]{0,8}", number(), 0..3),
    ) {
        let mut scenario = base();
        scenario.name = name;
        scenario.description = description;
        scenario.duration = duration;
        scenario.seed = seed;
        scenario.agents = agents;
        scenario.world.buildings = buildings;
        scenario.params = params.into_iter().collect::<BTreeMap<_, _>>();
        let text = scenegen::to_ron(&scenario);
        let back = parse(&text, "written.ron");
        prop_assert!(back.is_ok(), "{:?}\n{text}", back.err());
        let back = back.unwrap();
        prop_assert_eq!(&back, &scenario);
        prop_assert_eq!(scenegen::to_ron(&back), text);
    }
}
