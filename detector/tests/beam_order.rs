//! Property: clustering a merged window does not depend on the order of its beams. Any
//! window (up to four scans of up to 60 points, clumped so that clusters form), any
//! permutation of its points: the same clusters, as sets of beams (`PointRef`), in the
//! same canonical order, with the fixed and the range-adaptive threshold.

use detector::PointRef;
use detector::segment::{Breakpoint, adaptive_clusters, euclidean_clusters};
use proptest::prelude::*;

/// A merged window: per point its position and key (scan age, beam), keys unique.
fn window() -> impl Strategy<Value = Vec<([f64; 2], PointRef)>> {
    proptest::collection::vec(
        (
            0u16..4,
            // Clumps: a few centres, points scattered around them.
            (0usize..5, -0.4f64..0.4, -0.4f64..0.4),
        ),
        0..240,
    )
    .prop_map(|raw| {
        let centres = [
            [2.0, 0.5],
            [2.5, 0.9],
            [10.0, -3.0],
            [30.0, 4.0],
            [-5.0, 8.0],
        ];
        let mut next_beam = [0u32; 4];
        raw.into_iter()
            .map(|(age, (c, dx, dy))| {
                let beam = next_beam[usize::from(age)];
                next_beam[usize::from(age)] += 1;
                let [x, y] = centres[c];
                ([x + dx, y + dy], PointRef { age, beam })
            })
            .collect()
    })
}

fn keyed(clusters: Vec<Vec<usize>>, keys: &[PointRef]) -> Vec<Vec<PointRef>> {
    clusters
        .into_iter()
        .map(|c| c.into_iter().map(|i| keys[i]).collect())
        .collect()
}

/// Both rules' clusters of the window, as keys.
fn clusters(window: &[([f64; 2], PointRef)]) -> [Vec<Vec<PointRef>>; 2] {
    let points: Vec<[f64; 2]> = window.iter().map(|(p, _)| *p).collect();
    let keys: Vec<PointRef> = window.iter().map(|(_, k)| *k).collect();
    let breakpoint = Breakpoint {
        floor: 0.3,
        angle_increment: 0.5f64.to_radians(),
        incidence: 10f64.to_radians(),
        range_sigma: 0.01,
    };
    [
        keyed(euclidean_clusters(&points, &keys, 0.3), &keys),
        keyed(adaptive_clusters(&points, &keys, &breakpoint), &keys),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 256,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(16),
        ..ProptestConfig::default()
    })]

    #[test]
    fn clusters_do_not_depend_on_the_order_of_the_beams(
        (window, shuffled) in window().prop_flat_map(|w| (Just(w.clone()), Just(w).prop_shuffle())),
    ) {
        let ordered = clusters(&window);
        prop_assert_eq!(&ordered, &clusters(&shuffled));
        // Every point is in exactly one cluster.
        for rule in &ordered {
            prop_assert_eq!(rule.iter().map(Vec::len).sum::<usize>(), window.len());
        }
    }
}
