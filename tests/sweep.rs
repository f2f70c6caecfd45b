//! `urbanscan sweep`: the grid's rows, results independent of the thread count, the
//! cache, an undefined TPR where nothing moves, and templates that do not fit.

mod common;

use common::{run, scratch};

const TEMPLATE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/speed-sweep.ron");

fn sweep(out: &std::path::Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "sweep",
        TEMPLATE,
        "--ego-speed",
        "0,30",
        "--target-speed",
        "0:20:20",
        "--duration",
        "2",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    run(&args)
}

fn read(path: std::path::PathBuf) -> String {
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn a_2x2_sweep_gives_4_rows_whatever_the_thread_count() {
    let (one, two) = (scratch("sweep-1-thread"), scratch("sweep-2-threads"));
    let a = sweep(&one, &["--threads", "1"]);
    assert_eq!(
        a.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&a.stderr)
    );
    let b = sweep(&two, &["--threads", "2"]);
    assert_eq!(
        b.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&b.stderr)
    );
    let csv = read(one.join("results.csv"));
    assert_eq!(csv.lines().count(), 1 + 4, "{csv}");
    assert_eq!(csv, read(two.join("results.csv")));
    assert_eq!(
        read(one.join("results.json")),
        read(two.join("results.json"))
    );
    assert_eq!(read(one.join("tpr.svg")), read(two.join("tpr.svg")));
    // Rows in grid order: ego speed, then target speed.
    let keys: Vec<String> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').take(3).collect::<Vec<_>>().join(","))
        .collect();
    assert_eq!(keys, ["0,0,37.5", "0,20,37.5", "30,0,37.5", "30,20,37.5"]);
    // The limits are printed and written.
    let stdout = String::from_utf8_lossy(&a.stdout);
    assert!(stdout.contains("at 37.5 Hz registration"), "{stdout}");
    assert_eq!(
        read(one.join("limits.txt")).trim(),
        stdout.lines().next().unwrap().trim()
    );
    // Timings stay out of the results.
    assert!(!csv.contains("wall") && read(one.join("timing.json")).contains("cells_per_minute"));

    // A rerun takes every cell from the cache and writes the same results.
    let c = sweep(&one, &[]);
    assert!(String::from_utf8_lossy(&c.stdout).contains("4 cells (4 from the cache)"));
    assert_eq!(read(one.join("results.csv")), csv);
}

#[test]
fn a_cell_with_no_moving_target_has_an_undefined_tpr() {
    let out = scratch("sweep-still");
    let o = sweep(&out, &[]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let csv = read(out.join("results.csv"));
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let tpr = header
        .iter()
        .position(|h| *h == "tpr_probabilistic")
        .unwrap();
    let moving = header.iter().position(|h| *h == "moving_objects").unwrap();
    for line in csv.lines().skip(1) {
        let fields: Vec<&str> = line.split(',').collect();
        if fields[1] == "0" {
            assert_eq!(fields[moving], "0", "{line}");
            assert_eq!(fields[tpr], "", "TPR must be undefined, not 0 or 1: {line}");
        } else {
            assert_ne!(fields[moving], "0", "{line}");
            let value: f64 = fields[tpr].parse().unwrap();
            assert!((0.0..=1.0).contains(&value));
        }
    }
    let json: serde_json::Value = serde_json::from_str(&read(out.join("results.json"))).unwrap();
    assert!(json["rows"][0]["probabilistic"]["tpr"].is_null());
    assert!(json["rows"][1]["probabilistic"]["tpr"].is_number());
    assert_eq!(json["complete"], true);
}

#[test]
fn a_template_that_does_not_use_a_swept_parameter_is_refused() {
    let dir = scratch("sweep-bad-template");
    let file = dir.join("t.ron");
    let text = std::fs::read_to_string(TEMPLATE)
        .unwrap()
        .replace("speed: Constant($target.speed)", "speed: Constant(5.0)");
    std::fs::write(&file, text).unwrap();
    let out = dir.join("out");
    let o = run(&[
        "sweep",
        file.to_str().unwrap(),
        "--ego-speed",
        "0",
        "--target-speed",
        "0,10",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr
            .contains("--target-speed needs the template to declare the parameter `target.speed`"),
        "{stderr}"
    );
    assert!(!out.join("results.csv").exists());
    let o = run(&[
        "sweep",
        TEMPLATE,
        "--ego-speed",
        "0:10",
        "--target-speed",
        "0",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("expected start:stop:step"));
}
