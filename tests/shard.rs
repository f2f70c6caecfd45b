//! `--shard I/N` for `urbanscan sweep` and `eval`: shards run at the same time into one
//! directory give the files of one unsharded run, byte for byte; a shard killed midway
//! resumes from its cache; leftovers of killed runs do not stop anyone; missing cells and
//! runs are listed, never shown as values; bad shards are refused.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

use common::{run, scratch, urbanscan};

const TEMPLATE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/speed-sweep.ron");
const SWEEP_FILES: [&str; 5] = [
    "results.csv",
    "results.json",
    "tpr.svg",
    "registration.svg",
    "limits.txt",
];
const EVAL_FILES: [&str; 4] = ["eval.json", "report.json", "roc.svg", "summary.md"];

fn scenario(name: &str) -> String {
    format!("{}/scenarios/{name}", env!("CARGO_MANIFEST_DIR"))
}

/// A 6-cell sweep (ego 0, 10, 20 km/h × target 0, 20 km/h) of 2 s runs.
fn sweep_args(out: &Path, extra: &[&str]) -> Vec<String> {
    let mut args: Vec<String> = [
        "sweep",
        TEMPLATE,
        "--ego-speed",
        "0:20:10",
        "--target-speed",
        "0:20:20",
        "--scan-rate",
        "37.5",
        "--duration",
        "2",
        "--out",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    args.push(out.display().to_string());
    args.extend(extra.iter().map(|s| s.to_string()));
    args
}

/// 6 runs: two scenarios × seeds 0, 1, 2, of 2 s.
fn eval_args(out: &Path, extra: &[&str]) -> Vec<String> {
    let mut args: Vec<String> = vec![
        "eval".into(),
        scenario("default-street.ron"),
        scenario("crossing-traffic.ron"),
        "--seeds".into(),
        "0..3".into(),
        "--duration".into(),
        "2".into(),
        "--out".into(),
        out.display().to_string(),
    ];
    args.extend(extra.iter().map(|s| s.to_string()));
    args
}

fn ok(args: &[String]) -> String {
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = run(&refs);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{args:?}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn spawn(args: &[String]) -> Child {
    urbanscan()
        .args(args)
        .env("RAYON_NUM_THREADS", "1")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary starts")
}

fn read(path: PathBuf) -> String {
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// `wall_s` values and summary.md's wall time masked: the one thing of an evaluation's
/// files that is measured, not computed (docs/outputs.md: `timing` entries excepted).
fn without_timing(text: &str) -> String {
    let mut out = String::new();
    for line in text.lines() {
        if let Some(at) = line.find("\"wall_s\": ") {
            out.push_str(&line[..at]);
            out.push_str("\"wall_s\": X");
            if line.trim_end().ends_with(',') {
                out.push(',');
            }
        } else if let Some(at) = line.find(", wall ") {
            out.push_str(&line[..at]);
        } else {
            out.push_str(line);
        }
        out.push('\n');
    }
    out
}

fn assert_same_files(a: &Path, b: &Path, files: &[&str], mask: bool) {
    for f in files {
        let (x, y) = (read(a.join(f)), read(b.join(f)));
        if mask {
            assert_eq!(without_timing(&x), without_timing(&y), "{f} differs");
        } else {
            assert!(
                x == y,
                "{f} differs between {} and {}",
                a.display(),
                b.display()
            );
        }
    }
}

/// Runs the shards 0/n … n−1/n as n processes at the same time; all must succeed.
fn shards_at_once(args: impl Fn(&str) -> Vec<String>, n: usize) {
    let children: Vec<Child> = (0..n).map(|i| spawn(&args(&format!("{i}/{n}")))).collect();
    for child in children {
        let o = child.wait_with_output().expect("the shard ends");
        assert!(
            o.status.success(),
            "a shard failed: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
}

#[test]
fn three_sweep_shards_at_once_give_the_unsharded_files() {
    let (whole, sharded) = (scratch("shard-sweep-whole"), scratch("shard-sweep-3"));
    ok(&sweep_args(&whole, &[]));
    shards_at_once(
        |s| sweep_args(&sharded, &["--threads", "1", "--shard", s]),
        3,
    );
    assert_same_files(&whole, &sharded, &SWEEP_FILES, false);
    let json: serde_json::Value =
        serde_json::from_str(&read(sharded.join("results.json"))).unwrap();
    assert_eq!(json["complete"], true);
    assert_eq!(json["missing"], serde_json::json!([]));
    assert_eq!(json["rows"].as_array().map(Vec::len), Some(6));
    // No temporary is left, and the final run without --shard verifies and keeps them.
    let leftovers: Vec<String> = std::fs::read_dir(&sharded)
        .unwrap()
        .chain(std::fs::read_dir(sharded.join("cache")).unwrap())
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".partial"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    let stdout = ok(&sweep_args(&sharded, &[]));
    assert!(stdout.contains("6 cells (6 from the cache)"), "{stdout}");
    assert_same_files(&whole, &sharded, &SWEEP_FILES, false);
}

#[test]
fn three_eval_shards_at_once_give_the_unsharded_files() {
    let (whole, sharded) = (scratch("shard-eval-whole"), scratch("shard-eval-3"));
    ok(&eval_args(&whole, &[]));
    shards_at_once(|s| eval_args(&sharded, &["--shard", s]), 3);
    // Byte for byte but the measured wall times; roc.svg holds none.
    assert_same_files(&whole, &sharded, &EVAL_FILES, true);
    assert_same_files(&whole, &sharded, &["roc.svg"], false);
    let json: serde_json::Value = serde_json::from_str(&read(sharded.join("eval.json"))).unwrap();
    assert_eq!(json["complete"], true);
    assert_eq!(json["rows"][1]["seeds"], serde_json::json!([0, 1, 2]));
    // The aggregate is the sum of the stored runs: the final run reruns nothing.
    let stdout = ok(&eval_args(&sharded, &[]));
    assert!(
        stdout.contains("6 of 6 runs done by this job (6 from the cache)"),
        "{stdout}"
    );
    assert_same_files(&whole, &sharded, &EVAL_FILES, true);
}

/// Waits until `dir/cache` holds a finished entry, then kills the process (SIGKILL).
fn kill_after_first_cached(child: &mut Child, dir: &Path) -> usize {
    let cache = dir.join("cache");
    let start = Instant::now();
    let finished = |cache: &Path| -> usize {
        std::fs::read_dir(cache)
            .map(|d| {
                d.filter_map(Result::ok)
                    .filter(|e| e.file_name().to_string_lossy().ends_with(".json"))
                    .count()
            })
            .unwrap_or(0)
    };
    while finished(&cache) == 0 {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no cell was cached within a minute"
        );
        if let Ok(Some(status)) = child.try_wait() {
            panic!("the job ended ({status}) before it could be killed");
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().expect("SIGKILL");
    let status = child.wait().expect("the killed job is reaped");
    assert!(!status.success(), "the job finished before the kill");
    finished(&cache)
}

#[test]
fn a_sweep_shard_killed_midway_resumes_from_its_cache() {
    let (whole, dir) = (scratch("shard-kill-whole"), scratch("shard-kill"));
    // 8 cells of 3 s; shard 0/2 holds 4 of them, run on one thread so that the kill
    // lands between cells (or while one is written).
    let args = |out: &Path, extra: &[&str]| {
        let mut a = sweep_args(out, extra);
        let at = a.iter().position(|x| x == "0:20:10").unwrap();
        a[at] = "0:30:10".into();
        let at = a.iter().position(|x| x == "2").unwrap();
        a[at] = "3".into();
        a
    };
    ok(&args(&whole, &[]));
    let mut job = spawn(&args(&dir, &["--threads", "1", "--shard", "0/2"]));
    let cached = kill_after_first_cached(&mut job, &dir);
    assert!(
        (1..4).contains(&cached),
        "{cached} cells cached before the kill"
    );
    // The rerun of the killed shard takes what it had finished from the cache.
    let stdout = ok(&args(&dir, &["--threads", "1", "--shard", "0/2"]));
    assert!(
        stdout.contains(&format!("4 cells ({cached} from the cache)")),
        "{stdout}"
    );
    assert!(
        stdout.contains("(incomplete: 4 of 8 cells missing)"),
        "{stdout}"
    );
    ok(&args(&dir, &["--threads", "1", "--shard", "1/2"]));
    assert_same_files(&whole, &dir, &SWEEP_FILES, false);
}

#[test]
fn an_eval_shard_killed_midway_resumes_from_its_cache() {
    let (whole, dir) = (scratch("shard-eval-kill-whole"), scratch("shard-eval-kill"));
    let args = |out: &Path, extra: &[&str]| {
        let mut a = vec![
            "eval".to_string(),
            scenario("crossing-traffic.ron"),
            "--seeds".into(),
            "0..8".into(),
            "--duration".into(),
            "3".into(),
            "--out".into(),
            out.display().to_string(),
        ];
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    ok(&args(&whole, &[]));
    let mut job = spawn(&args(&dir, &["--shard", "1/2"]));
    let cached = kill_after_first_cached(&mut job, &dir);
    assert!(
        (1..4).contains(&cached),
        "{cached} runs stored before the kill"
    );
    let stdout = ok(&args(&dir, &["--shard", "1/2"]));
    assert!(
        stdout.contains(&format!(
            "4 of 8 runs done by this job ({cached} from the cache)"
        )),
        "{stdout}"
    );
    // The final run without --shard completes the rest.
    let stdout = ok(&args(&dir, &[]));
    assert!(
        stdout.contains("8 of 8 runs done by this job (4 from the cache)"),
        "{stdout}"
    );
    assert_same_files(&whole, &dir, &EVAL_FILES, true);
}

#[test]
fn leftovers_of_killed_jobs_and_damaged_cells_do_not_get_in_the_way() {
    let (whole, dir) = (scratch("shard-leftovers-whole"), scratch("shard-leftovers"));
    ok(&sweep_args(&whole, &[]));
    ok(&sweep_args(&dir, &["--shard", "0/2"]));
    // A job killed while writing: half-written temporaries of a cell and of top-level
    // files, by another host and process; and a cached cell damaged on the disk.
    let cache = dir.join("cache");
    let mut cells: Vec<PathBuf> = std::fs::read_dir(&cache)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    cells.sort();
    assert_eq!(cells.len(), 3);
    let damaged = &cells[0];
    let text = read(damaged.clone());
    std::fs::write(damaged, &text[..text.len() / 2]).unwrap();
    std::fs::write(
        cache.join(format!(
            "{}.7-otherhost-1.partial",
            cells[1].file_name().unwrap().to_string_lossy()
        )),
        "{\"ego_sp",
    )
    .unwrap();
    std::fs::write(dir.join("results.csv.7-otherhost-1.partial"), "ego,").unwrap();
    let stdout = ok(&sweep_args(&dir, &[]));
    // The damaged cell is run again, the other two come from the cache.
    assert!(stdout.contains("6 cells (2 from the cache)"), "{stdout}");
    assert_same_files(&whole, &dir, &SWEEP_FILES, false);
    assert!(!dir.join("results.csv.7-otherhost-1.partial").exists());
}

#[test]
fn missing_cells_and_runs_are_listed_and_marked() {
    let dir = scratch("shard-missing");
    let stdout = ok(&sweep_args(&dir, &["--shard", "1/2"]));
    assert!(
        stdout.contains("(incomplete: 3 of 6 cells missing)"),
        "{stdout}"
    );
    let json: serde_json::Value = serde_json::from_str(&read(dir.join("results.json"))).unwrap();
    assert_eq!(json["complete"], false);
    // Cells 0, 2, 4 of the grid: (ego, target) = (0, 0), (10, 0), (20, 0).
    let missing: Vec<(f64, f64, f64)> = json["missing"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            (
                c["ego_speed_kmh"].as_f64().unwrap(),
                c["target_speed_kmh"].as_f64().unwrap(),
                c["scan_rate_hz"].as_f64().unwrap(),
            )
        })
        .collect();
    assert_eq!(
        missing,
        [(0.0, 0.0, 37.5), (10.0, 0.0, 37.5), (20.0, 0.0, 37.5)]
    );
    assert_eq!(json["rows"].as_array().map(Vec::len), Some(3));
    // The CSV holds the cells present only: no row of zeros or empty fields.
    let csv = read(dir.join("results.csv"));
    assert_eq!(csv.lines().count(), 1 + 3, "{csv}");
    assert!(
        csv.lines()
            .skip(1)
            .all(|l| l.split(',').nth(1) == Some("20")),
        "{csv}"
    );
    for svg in ["tpr.svg", "registration.svg"] {
        let text = read(dir.join(svg));
        assert_eq!(text.matches(">missing</text>").count(), 3, "{svg}");
        assert!(text.contains("hatched: cells missing"), "{svg}");
    }
    assert!(read(dir.join("limits.txt")).contains("(3 of 6 cells missing"));

    let dir = scratch("shard-missing-eval");
    let stdout = ok(&eval_args(&dir, &["--shard", "0/4"]));
    assert!(
        stdout.contains("(incomplete: 4 of 6 runs missing)"),
        "{stdout}"
    );
    let json: serde_json::Value = serde_json::from_str(&read(dir.join("eval.json"))).unwrap();
    assert_eq!(json["complete"], false);
    // Pairs 0 and 4 are this shard's: default street seed 0, crossing traffic seed 1.
    let seeds: Vec<(u64, u64)> = json["missing"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| (p["index"].as_u64().unwrap(), p["seed"].as_u64().unwrap()))
        .collect();
    assert_eq!(seeds, [(0, 1), (0, 2), (1, 0), (1, 2)]);
    assert_eq!(json["rows"][0]["seeds"], serde_json::json!([0]));
    assert_eq!(json["rows"][1]["seeds"], serde_json::json!([1]));
}

#[test]
fn bad_shards_are_refused_naming_the_flag_and_the_value() {
    let dir = scratch("shard-bad");
    for bad in ["3/2", "2/2", "x", "1/0", "-1/2", "1/2/3"] {
        let out = dir.join("out");
        // `--shard=VALUE`: `--shard -1/2` is an unknown flag `-1` to clap.
        let flag = format!("--shard={bad}");
        for args in [sweep_args(&out, &[&flag]), eval_args(&out, &[&flag])] {
            let refs: Vec<&str> = args.iter().map(String::as_str).collect();
            let o = run(&refs);
            assert_eq!(o.status.code(), Some(2), "{bad}");
            let stderr = String::from_utf8_lossy(&o.stderr);
            assert!(
                stderr.contains("--shard") && stderr.contains(bad),
                "{bad}: {stderr}"
            );
            assert!(!out.exists(), "{bad}: an output directory was made");
        }
    }
    // An evaluation does not write into a directory that holds something else.
    let other = dir.join("other");
    std::fs::create_dir_all(&other).unwrap();
    std::fs::write(other.join("notes.txt"), "mine").unwrap();
    let args = eval_args(&other, &[]);
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = run(&refs);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("refusing to write into it"));
    assert!(!other.join("cache").exists());
}
