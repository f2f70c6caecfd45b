//! `urbanscan test`: expectations measured on real runs, exit statuses 0/1/2, the JUnit
//! report read back by an independent parser (Python's `xml.etree`), and `--set`.

mod common;

use common::{python_script, run, scratch};

/// A short street whose one car drives into a building (a collision), with expectations
/// that hold (`holds`) or not. The north side is two buildings with a gap between them: a
/// corridor of two bare walls gives registration nothing along the street (the subject of
/// `scenarios/featureless-road.ron`), and these tests are about `urbanscan test`.
fn scenario(name: &str, expect: &str) -> String {
    format!(
        r#"(
    name: "{name}",
    duration: 4.0,
    seed: 5,
    params: {{"car.speed": 6.0}},
    ego: (route: [(0.0, -1.75), (100.0, -1.75)], speed: Constant(5.0)),
    world: (buildings: [
        (footprint: Rect(center: (20.0, 15.0), size: (36.0, 10.0))),
        (footprint: Rect(center: (75.0, 15.0), size: (50.0, 10.0))),
        (footprint: Rect(center: (50.0, -15.0), size: (100.0, 10.0))),
    ]),
    agents: [
        (name: "oncoming", class: "car", route: [(40.0, 1.75), (0.0, 1.75)], speed: Constant($car.speed)),
        (name: "into the wall", class: "pedestrian", route: [(20.0, 7.0), (20.0, 12.0)], speed: Constant(1.5)),
    ],
    expect: [{expect}],
)"#
    )
}

#[test]
fn expectations_pass_fail_and_the_junit_report_reads_back() {
    let dir = scratch("expectations");
    std::fs::write(
        dir.join("a-holds.ron"),
        scenario("holds", "TprAtLeast(scheme: Probabilistic, value: 0.0), Detected(agent: \"oncoming\", within: 4.0)"),
    )
    .unwrap();
    // The pedestrian walks into the building: NoCollision must fail.
    std::fs::write(
        dir.join("b-fails.ron"),
        scenario(
            "fails",
            "NoCollision, FprAtMost(scheme: Deterministic, value: 1.0)",
        ),
    )
    .unwrap();
    std::fs::write(dir.join("c-none.ron"), scenario("none", "")).unwrap();
    let junit = dir.join("junit.xml");
    let out = run(&[
        "test",
        dir.to_str().unwrap(),
        "--junit",
        junit.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(1),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let row = |needle: &str| {
        stdout
            .lines()
            .find(|l| l.contains(needle))
            .unwrap_or_else(|| panic!("no row {needle:?} in\n{stdout}"))
            .to_string()
    };
    assert!(row("collisions").ends_with("FAIL"), "{stdout}");
    assert!(
        row("FAIL fails: collisions <= 0: measured").contains("expected <= 0"),
        "{stdout}"
    );
    assert!(row("oncoming detected").ends_with("pass"), "{stdout}");
    assert!(row("(no expectations)").ends_with("skipped"), "{stdout}");
    // The measured collision count is shown beside its bound.
    let collisions = row("collisions");
    let measured: f64 = collisions
        .split_whitespace()
        .rev()
        .nth(3)
        .unwrap()
        .parse()
        .unwrap();
    assert!(measured >= 1.0, "{collisions}");

    let parsed = python_script("read_junit.py", &[&junit]);
    let json: serde_json::Value = serde_json::from_str(parsed.trim()).unwrap();
    assert_eq!(json["suites"], 3);
    assert_eq!(json["cases"], 5);
    assert_eq!(json["failures"], 1);
    assert_eq!(json["skipped"], 1);
    assert_eq!(json["declared"]["tests"], "5");
    assert_eq!(json["declared"]["failures"], "1");
    assert_eq!(json["failed_names"][0], "fails: collisions <= 0");

    // Only the passing one: exit 0.
    let out = run(&["test", dir.join("a-holds.ron").to_str().unwrap()]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
}

#[test]
fn invalid_input_exits_2_and_runs_nothing() {
    let dir = scratch("expectations-invalid");
    let good = dir.join("good.ron");
    std::fs::write(&good, scenario("good", "NoCollision")).unwrap();
    let junit = dir.join("junit.xml");
    // A parameter no scenario declares.
    let out = run(&[
        "test",
        good.to_str().unwrap(),
        "--set",
        "ego.speed=3",
        "--junit",
        junit.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("--set ego.speed: no scenario declares a parameter `ego.speed`"),
        "{stderr}"
    );
    assert!(
        !junit.exists(),
        "a JUnit file was written for a run that did not happen"
    );
    // An undeclared reference, at its line and column.
    let bad = dir.join("bad.ron");
    std::fs::write(
        &bad,
        scenario("bad", "").replace("Constant($car.speed)", "Constant($car.sped)"),
    )
    .unwrap();
    let out = run(&["test", bad.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("bad.ron:13:")
            && stderr.contains("`$car.sped` is not a declared parameter"),
        "{stderr}"
    );
    // A value that is not a number.
    let out = run(&["check", good.to_str().unwrap(), "--set", "car.speed=fast"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("`fast` is not a number"));
}

#[test]
fn set_changes_the_scenario_that_runs() {
    // At 0 m/s the oncoming car is not a moving object: it can never be detected.
    let dir = scratch("expectations-set");
    let file = dir.join("s.ron");
    std::fs::write(
        &file,
        scenario("set", "Detected(agent: \"oncoming\", within: 4.0)"),
    )
    .unwrap();
    let out = run(&["test", file.to_str().unwrap()]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    let out = run(&["test", file.to_str().unwrap(), "--set", "car.speed=0"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stdout).contains("never a visible moving object"));
}

#[test]
fn every_shipped_scenario_is_valid_and_meets_its_expectations() {
    let scenarios = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios");
    let out = run(&["test", scenarios]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let files = std::fs::read_dir(scenarios)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "ron")
        })
        .count();
    assert!(files >= 10, "{files} scenarios");
    // Every one states expectations but the imported Helsinki (its file is exactly the
    // importer's output, checked by the sim crate's tests): skipped, never run.
    let skipped: Vec<&str> = stdout
        .lines()
        .filter(|l| l.contains("(no expectations)"))
        .filter_map(|l| l.split_whitespace().next())
        .collect();
    assert_eq!(skipped, ["helsinki"], "{stdout}");
    assert!(stdout.contains(&format!("{files} scenario(s)")), "{stdout}");
}
