//! The RON configuration.

use detector::config::{ConfigError, IcpMethod};
use detector::{DetectorConfig, gate};

#[test]
fn defaults_are_the_papers() {
    let config = DetectorConfig::default();
    assert_eq!(config.segmentation.distance_threshold, 0.3);
    assert_eq!(config.integration.buffer_size, 4);
    assert_eq!(config.deterministic.threshold, 0.3);
    // "Md = 0.75" read literally as the NIS threshold of eq. 3.
    assert_eq!(config.gating.nis_threshold, None);
    assert!((config.gating.certainty - 0.3127).abs() < 1e-4);
    assert!((config.gating.threshold() - 0.75).abs() < 1e-12);
    // The certainty-level reading stays available.
    let certainty = DetectorConfig::from_ron_str("(gating: (certainty: 0.75))", "c.ron").unwrap();
    assert!((certainty.gating.threshold() - 2.7726).abs() < 1e-3);
    assert_eq!(config.noise.range_sigma, 0.01);
    assert_eq!(config.noise.bearing_sigma, 0.0005);
    config.validate().unwrap();
}

#[test]
fn a_subset_overrides_and_the_raw_nis_reading_is_available() {
    let config = DetectorConfig::from_ron_str(
        "(gating: (nis_threshold: Some(0.75)), registration: (method: PointToPoint), occlusion: (enabled: false))",
        "test.ron",
    )
    .unwrap();
    assert_eq!(config.gating.threshold(), 0.75);
    assert!((gate::certainty_of_nis_threshold(config.gating.threshold()) - 0.3127).abs() < 1e-4);
    assert_eq!(config.registration.method, IcpMethod::PointToPoint);
    assert!(!config.occlusion.enabled);
    assert_eq!(config.integration.buffer_size, 4);
    // Round trip.
    let text = ron::to_string(&config).unwrap();
    assert_eq!(
        DetectorConfig::from_ron_str(&text, "again.ron").unwrap(),
        config
    );
}

#[test]
fn unknown_fields_and_bad_values_are_errors_with_position() {
    let error = DetectorConfig::from_ron_str(
        "(\n  gating: (certainty: 0.9),\n  segmentaton: (),\n)",
        "bad.ron",
    )
    .unwrap_err();
    match &error {
        ConfigError::Parse {
            name,
            line,
            message,
            ..
        } => {
            assert_eq!(name, "bad.ron");
            assert_eq!(*line, 3);
            assert!(message.contains("segmentaton"), "{message}");
        }
        other => panic!("{other:?}"),
    }
    assert!(error.to_string().starts_with("bad.ron:3:"));
    let error = DetectorConfig::from_ron_str("(gating: (certainty: 1.5))", "bad.ron").unwrap_err();
    match &error {
        ConfigError::InSource { location, error } => {
            assert_eq!(location, "bad.ron:1");
            assert!(
                matches!(
                    **error,
                    ConfigError::Invalid {
                        field: "gating.certainty",
                        ..
                    }
                ),
                "{error}"
            );
        }
        other => panic!("{other:?}"),
    }
}

/// Regression: a value out of range (`certainty: 2.0`) gave "config field
/// `gating.certainty` = 2: must be strictly between 0 and 1" without the file or line,
/// while an unknown field gave both. Now every value error names the file and the line
/// of its field (or of the nearest enclosing field written in the file).
#[test]
fn value_errors_name_the_file_and_the_line_of_the_field() {
    let cases = [
        (
            "(\n  gating: (\n    certainty: 2.0,\n  ),\n)\n",
            "my.ron:3: config field `gating.certainty` = 2: must be strictly between 0 and 1",
        ),
        (
            // Comments, strings and a Some(...) do not throw the lines off.
            "// a comment: (x: 1)\n(\n  /* tracking: (\n gate_certainty: 5) */\n  gating: (nis_threshold: Some(0.5)),\n  tracking: (\n    acceleration_sigma: 1.0,\n    gate_certainty: 1.0,\n  ),\n)",
            "my.ron:8: config field `tracking.gate_certainty` = 1: must be strictly between 0 and 1",
        ),
        (
            "(tracking: (shape: (min_points: 0)))",
            "my.ron:1: config field `tracking.shape.min_points` = 0",
        ),
        (
            // A field left to its default: the line of the enclosing one.
            "(\n  tracking: (\n    confirmation_window: 2,\n  ),\n)",
            "my.ron:2: config field `tracking.confirmation_hits` = 3 of 2",
        ),
        (
            "(\n free_space: (baselines: [1,\n 65]),\n)",
            "my.ron:2: config field `free_space.baselines` = [1, 65]",
        ),
        (
            "(\n  mixed_pixels: (\n    max_neighbour_ratio: 1.5,\n  ),\n)",
            "my.ron:3: config field `mixed_pixels.max_neighbour_ratio` = 1.5: must be between 0 and 1",
        ),
        (
            "(mixed_pixels: (min_gap: -0.1))",
            "my.ron:1: config field `mixed_pixels.min_gap` = -0.1: must be finite and not negative",
        ),
    ];
    for (text, expected) in cases {
        let error = DetectorConfig::from_ron_str(text, "my.ron").unwrap_err();
        assert!(error.to_string().starts_with(expected), "{error}\n{text}");
    }
}
