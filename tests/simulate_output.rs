//! `urbanscan simulate`: the Parquet files read back by an independent reader (pyarrow),
//! compared with the simulator's own frames; byte-identical reruns; bad input leaves nothing.

mod common;

use common::*;

fn simulate(out: &std::path::Path) {
    let scenario = data("small-street.ron");
    let o = run(&[
        "simulate",
        scenario.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn parquet_read_back_by_pyarrow_matches_the_simulator() {
    let d = scratch("parquet_read_back");
    let out = d.join("out");
    simulate(&out);
    let summary: serde_json::Value =
        serde_json::from_str(&python_script("read_simulation.py", &[&out])).unwrap();

    // The same scenario simulated in-process.
    let text = std::fs::read_to_string(data("small-street.ron")).unwrap();
    let scenario = sim::scenario::parse(&text, "small-street.ron").unwrap();
    let frames: Vec<sim::Frame> = sim::Simulator::new(&scenario, &Default::default())
        .unwrap()
        .collect();
    let read = summary["frames"].as_array().unwrap();
    assert_eq!(read.len(), frames.len());
    assert!(frames.len() > 100, "3 s at 37.5 Hz");
    for (r, f) in read.iter().zip(&frames) {
        assert_eq!(r["frame"].as_u64().unwrap(), f.scan.frame);
        assert_eq!(r["stamp"].as_f64().unwrap(), f.scan.stamp);
        let finite: Vec<f32> = f
            .scan
            .ranges
            .iter()
            .copied()
            .filter(|r| r.is_finite())
            .collect();
        assert_eq!(r["finite_returns"].as_u64().unwrap() as usize, finite.len());
        let sum: f64 = finite.iter().map(|&x| f64::from(x)).sum();
        assert!((r["range_sum"].as_f64().unwrap() - sum).abs() < 1e-6 * sum.max(1.0));
        let moving = f.truth.beams.moving.iter().filter(|m| **m).count();
        assert_eq!(r["moving_beams"].as_u64().unwrap() as usize, moving);
        let p = f.truth.world_from_sensor_first;
        assert_eq!(r["sensor"][0].as_f64().unwrap(), p.x);
        assert_eq!(r["sensor"][1].as_f64().unwrap(), p.y);
        assert_eq!(r["sensor"][2].as_f64().unwrap(), p.yaw);
    }
    // Some beams see the moving car and pedestrian.
    assert!(read.iter().any(|r| r["moving_beams"].as_u64().unwrap() > 0));
    let objects: u64 = summary["objects_per_frame"]
        .as_object()
        .unwrap()
        .values()
        .map(|v| v.as_u64().unwrap())
        .sum();
    let expected: usize = frames.iter().map(|f| f.truth.objects.len()).sum();
    assert_eq!(objects as usize, expected);
    assert_eq!(summary["classes"]["6"], "car");
    // The spurious returns of the default (Lms) sensor: a range, no surface.
    let spurious: usize = frames
        .iter()
        .map(|f| {
            f.scan
                .ranges
                .iter()
                .zip(&f.truth.beams.class_id)
                .filter(|(r, c)| r.is_finite() && **c == 0)
                .count()
        })
        .sum();
    assert!(spurious > 0, "the street's open sky gives spurious returns");
    assert_eq!(summary["spurious"].as_u64().unwrap() as usize, spurious);
}

#[test]
fn same_scenario_and_seed_give_byte_identical_files() {
    let d = scratch("byte_identical");
    simulate(&d.join("a"));
    simulate(&d.join("b"));
    for f in [
        "scans.parquet",
        "objects.parquet",
        "collisions.jsonl",
        "manifest.json",
    ] {
        let a = std::fs::read(d.join("a").join(f)).unwrap();
        let b = std::fs::read(d.join("b").join(f)).unwrap();
        assert!(a == b, "{f} differs between two runs");
    }
}

#[test]
fn invalid_scenario_exits_2_and_leaves_no_output() {
    let d = scratch("invalid_simulate");
    let bad = d.join("bad.ron");
    let text = std::fs::read_to_string(data("small-street.ron"))
        .unwrap()
        .replace("Constant(10.0)", "Constant(-3.0)")
        .replace("\"pedestrian\"", "\"unicorn\"");
    std::fs::write(&bad, text).unwrap();
    let out = d.join("out");
    let o = run(&[
        "simulate",
        bad.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("agents[0].speed"), "{err}");
    assert!(err.contains("agents[1].class"), "{err}");
    assert!(err.contains("unicorn"), "{err}");
    assert!(!out.exists());
    assert_eq!(
        std::fs::read_dir(&d).unwrap().count(),
        1,
        "only bad.ron is left"
    );
}

#[test]
fn syntax_error_names_file_line_and_column() {
    let d = scratch("syntax_error");
    let bad = d.join("bad.ron");
    std::fs::write(&bad, "Scenario(\n  name: \"x\",\n  duration: ,\n)").unwrap();
    let o = run(&["check", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("bad.ron:3:"), "{err}");
}

/// Regression: `duration: 1e12` passed `check`, and `simulate` (also with `--duration
/// 1e12`) ran forever. At most 24 h of simulated time: refused naming the file, line and
/// field, or the option, before anything is written.
#[test]
fn durations_beyond_24_hours_are_refused() {
    let d = scratch("huge_duration");
    let huge = d.join("huge.ron");
    let text = std::fs::read_to_string(data("small-street.ron")).unwrap();
    assert!(text.contains("    duration: 3.0,"));
    std::fs::write(&huge, text.replace("duration: 3.0,", "duration: 1e12,")).unwrap();
    let o = run(&["check", huge.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("huge.ron:5: duration: must be at most 86400 s"),
        "{err}"
    );
    let out = d.join("out");
    let o = run(&[
        "simulate",
        huge.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!out.exists());
    for duration in ["1e12", "86400.5"] {
        let o = run(&[
            "simulate",
            data("small-street.ron").to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--duration",
            duration,
        ]);
        assert_eq!(o.status.code(), Some(2));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("--duration must be at most 86400 s")
                && err.contains(&duration.parse::<f64>().unwrap().to_string()),
            "{err}"
        );
        assert!(!out.exists());
    }
}

/// Regression: `--duration -5` and `--seed -1` were taken for options ("unexpected
/// argument '-5' found"); they reach the checks that name the option, as `--duration=-5`
/// does.
#[test]
fn negative_numbers_reach_the_option_checks() {
    let d = scratch("negative_numbers");
    let out = d.join("out");
    let street = data("small-street.ron");
    for args in [["--duration", "-5"], ["--duration=-5", ""]] {
        let mut all = vec!["simulate", street.to_str().unwrap(), "--out"];
        all.push(out.to_str().unwrap());
        all.extend(args.iter().filter(|a| !a.is_empty()));
        let o = run(&all);
        assert_eq!(o.status.code(), Some(2));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("--duration must be a positive number of seconds, got -5"),
            "{err}"
        );
        assert!(!out.exists());
    }
    for command in ["simulate", "run"] {
        let o = run(&[
            command,
            street.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--seed",
            "-1",
        ]);
        assert_eq!(o.status.code(), Some(2));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("'-1'") && err.contains("--seed") && !err.contains("unexpected argument"),
            "{err}"
        );
        assert!(!out.exists());
    }
}

/// Regression: an `--out` that cannot be created (under `/proc`, or under a regular file)
/// gave the internal temporary (`.NAME.partial-PID`) and a misleading "No such file or
/// directory" or "File exists". Every command that writes names the user's path and the
/// real cause, exits 2 and leaves nothing behind.
#[test]
fn unwritable_outputs_name_the_users_path_and_the_real_cause() {
    let d = scratch("unwritable_out");
    let file = d.join("a-file");
    std::fs::write(&file, "not a directory").unwrap();
    let street = data("small-street.ron");
    let street = street.to_str().unwrap();
    let scan = d.join("scan.jsonl");
    std::fs::write(
        &scan,
        r#"{"stamp": 1.0, "angle_min": 0.0, "angle_increment": 0.1, "range_min": 0.0, "range_max": 80.0, "ranges": [5.0, 5.0, 5.0]}"#,
    )
    .unwrap();
    // (--out, the cause for a directory, the cause for a file): the directories above an
    // output directory are created, those above an output file must exist.
    let not_a_directory = format!("{} is not a directory", file.display());
    let mut cases = vec![(file.join("out"), not_a_directory.clone(), not_a_directory)];
    if std::path::Path::new("/proc/self").is_dir() {
        let refused = "/proc does not accept new files or directories".to_string();
        cases.push((
            "/proc/urbanscan-out".into(),
            refused.clone(),
            refused.clone(),
        ));
        cases.push((
            "/proc/urbanscan/deeper/out".into(),
            refused,
            "/proc/urbanscan/deeper does not exist".into(),
        ));
    }
    for (out, dir_cause, file_cause) in &cases {
        let o = out.to_str().unwrap();
        let scan = scan.to_str().unwrap();
        let commands: [Vec<&str>; 8] = [
            vec!["simulate", street, "--duration", "0.2", "--out", o],
            vec!["run", street, "--duration", "0.2", "--no-rerun", "--out", o],
            vec!["detect", "--input", scan, "--out", o],
            vec!["eval", street, "--duration", "0.2", "--out", o],
            vec!["sweep", street, "--ego-speed", "10", "--target-speed", "10"],
            vec![
                "dataset",
                "--scenarios",
                street,
                "--duration",
                "0.2",
                "--out",
                o,
            ],
            vec!["generate", "--blocks", "1x1", "--out", o],
            vec!["test", street, "--duration", "0.2", "--junit", o],
        ];
        for mut args in commands {
            if args[0] == "sweep" {
                args.extend(["--duration", "0.2", "--out", o]);
            }
            let cause = match args[0] {
                "generate" | "test" => file_cause,
                _ => dir_cause,
            };
            let output = run(&args);
            let err = String::from_utf8_lossy(&output.stderr);
            assert_eq!(output.status.code(), Some(2), "{args:?}: {err}");
            assert!(
                err.contains(&format!("cannot create {o}: {cause}")),
                "{args:?}: {err}"
            );
            assert!(
                !err.contains("partial")
                    && !err.contains("No such file")
                    && !err.contains("File exists"),
                "{args:?}: {err}"
            );
        }
    }
    let mut left: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    left.sort();
    assert_eq!(left, ["a-file", "scan.jsonl"]);
}

/// Regression: a detector configuration with a value out of range gave the field without
/// the file or line (an unknown field gave both). Exit 2, the file and line named, for
/// every command that takes `--config`, before anything is written.
#[test]
fn config_value_errors_name_the_file_and_line() {
    let d = scratch("config_value_error");
    let config = d.join("bad-config.ron");
    std::fs::write(&config, "(\n  gating: (\n    certainty: 2.0,\n  ),\n)\n").unwrap();
    let config = config.to_str().unwrap();
    let street = data("small-street.ron");
    let street = street.to_str().unwrap();
    let out = d.join("out");
    let o = out.to_str().unwrap();
    for args in [
        vec![
            "run",
            street,
            "--duration",
            "0.2",
            "--config",
            config,
            "--out",
            o,
        ],
        vec!["test", street, "--duration", "0.2", "--config", config],
        vec![
            "eval",
            street,
            "--duration",
            "0.2",
            "--config",
            config,
            "--out",
            o,
        ],
    ] {
        let output = run(&args);
        let err = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(&format!(
                "{config}:3: config field `gating.certainty` = 2: must be strictly between 0 and 1"
            )),
            "{args:?}: {err}"
        );
        assert!(!out.exists(), "{args:?}");
    }
}

/// The documented limits: a scenario file over 64 MiB, more than 20,000 agents and a
/// detector configuration over 1 MiB are refused by `check` and by the commands that run,
/// naming the limit, before anything is written.
#[test]
fn scenarios_and_configs_beyond_the_limits_are_refused() {
    let d = scratch("beyond_the_limits");
    let text = std::fs::read_to_string(data("small-street.ron")).unwrap();
    let one = "        (class: \"pedestrian\", route: [(500.0, 500.0), (501.0, 500.0)], speed: Constant(1.0)),\n";
    assert!(text.contains("    agents: [\n"));
    let many = d.join("many.ron");
    std::fs::write(
        &many,
        text.replace(
            "    agents: [\n",
            &format!("    agents: [\n{}", one.repeat(20_000)),
        ),
    )
    .unwrap();
    // Sparse: the size is refused before anything is read.
    let huge = d.join("huge.ron");
    std::fs::File::create(&huge)
        .unwrap()
        .set_len((64 << 20) + 1)
        .unwrap();
    let out = d.join("out");
    let o = out.to_str().unwrap();
    for (file, message) in [
        (
            &many,
            "many.ron:24: agents: 20002 agents, more than the limit of 20000".to_string(),
        ),
        (
            &huge,
            format!(
                "{}: 67108865 bytes, more than the limit of 67108864 bytes (64 MiB) for a scenario file",
                huge.display()
            ),
        ),
    ] {
        let f = file.to_str().unwrap();
        for args in [
            vec!["check", f],
            vec!["simulate", f, "--out", o],
            vec!["test", f],
        ] {
            let output = run(&args);
            let err = String::from_utf8_lossy(&output.stderr);
            assert_eq!(output.status.code(), Some(2), "{args:?}: {err}");
            assert!(err.contains(&message), "{args:?}: {err}");
            assert!(!out.exists());
        }
    }
    let config = d.join("config.ron");
    std::fs::File::create(&config)
        .unwrap()
        .set_len((1 << 20) + 1)
        .unwrap();
    let street = data("small-street.ron");
    let output = run(&[
        "run",
        street.to_str().unwrap(),
        "--config",
        config.to_str().unwrap(),
        "--out",
        o,
    ]);
    let err = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "{err}");
    assert!(
        err.contains(&format!(
            "{}: 1048577 bytes, more than the limit of 1048576 bytes (1 MiB) for a detector configuration",
            config.display()
        )),
        "{err}"
    );
    assert!(!out.exists());
}
