//! `run`, `eval` and `test` give the same files whatever the number of worker threads
//! (`RAYON_NUM_THREADS` 1, 2 and 8), apart from what is measured: the `timing` entries,
//! summary.md's throughput line, JUnit's `time` attributes and eval's `timing.json`.
//! (`sweep` and `dataset` have their own such tests.)

mod common;

use std::collections::BTreeMap;
use std::path::Path;

use common::*;

const THREADS: [&str; 3] = ["1", "2", "8"];

/// Runs the binary with `RAYON_NUM_THREADS=threads`: (exit status, stdout).
fn run_with(threads: &str, args: &[&str]) -> (Option<i32>, String) {
    let o = urbanscan()
        .args(args)
        .env("RAYON_NUM_THREADS", threads)
        .output()
        .unwrap();
    assert!(
        matches!(o.status.code(), Some(0 | 1)),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    (o.status.code(), String::from_utf8(o.stdout).unwrap())
}

/// JSON without its `timing` objects, at any depth.
fn without_timing(mut v: serde_json::Value) -> serde_json::Value {
    match &mut v {
        serde_json::Value::Object(map) => {
            map.remove("timing");
            for x in map.values_mut() {
                *x = without_timing(x.take());
            }
        }
        serde_json::Value::Array(items) => {
            for x in items {
                *x = without_timing(x.take());
            }
        }
        _ => {}
    }
    v
}

/// A file's comparable content: JSON without `timing`, summary.md without its
/// throughput line, JUnit without `time="…"`, anything else as it is.
fn comparable(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let name = path.file_name().unwrap().to_string_lossy();
    if name.ends_with(".json") {
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        return without_timing(v).to_string();
    }
    if name == "summary.md" {
        return text
            .lines()
            .filter(|l| !l.starts_with("Throughput:"))
            .collect::<Vec<_>>()
            .join("\n");
    }
    if name.ends_with(".xml") {
        let mut out = String::new();
        let mut rest = text.as_str();
        while let Some(at) = rest.find(" time=\"") {
            out.push_str(&rest[..at]);
            let after = &rest[at + 7..];
            rest = &after[after.find('"').unwrap() + 1..];
        }
        out.push_str(rest);
        return out;
    }
    text
}

/// Every file under `dir` but `skip`, by relative path, comparable.
fn files(dir: &Path, skip: &[&str]) -> BTreeMap<String, String> {
    let mut found = BTreeMap::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            let relative = path.strip_prefix(dir).unwrap().display().to_string();
            if path.is_dir() {
                todo.push(path);
            } else if !skip.contains(&relative.as_str()) {
                found.insert(relative, comparable(&path));
            }
        }
    }
    found
}

fn assert_same(runs: &[BTreeMap<String, String>], what: &str) {
    assert!(!runs[0].is_empty(), "{what}: no files");
    for (i, other) in runs.iter().enumerate().skip(1) {
        assert_eq!(
            runs[0].keys().collect::<Vec<_>>(),
            other.keys().collect::<Vec<_>>(),
            "{what}: other files with {} threads",
            THREADS[i]
        );
        for (name, content) in &runs[0] {
            assert!(
                content == &other[name],
                "{what}: {name} differs between 1 and {} threads",
                THREADS[i]
            );
        }
    }
}

#[test]
fn run_gives_the_same_files_whatever_the_thread_count() {
    let d = scratch("threads_run");
    let street = data("small-street.ron");
    let mut runs = Vec::new();
    for t in THREADS {
        let out = d.join(format!("run-{t}"));
        // run.rrd is left out: rerun's `log_time` timeline is the wall clock.
        let (status, _) = run_with(
            t,
            &[
                "run",
                street.to_str().unwrap(),
                "--no-rerun",
                "--out",
                out.to_str().unwrap(),
            ],
        );
        assert_eq!(status, Some(0));
        runs.push(files(&out, &[]));
    }
    assert_eq!(
        runs[0].keys().collect::<Vec<_>>(),
        ["report.json", "roc.svg", "summary.md"]
    );
    assert_same(&runs, "run");
}

#[test]
fn eval_gives_the_same_files_whatever_the_thread_count() {
    let d = scratch("threads_eval");
    let street = data("small-street.ron");
    let default = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/default-street.ron");
    let mut runs = Vec::new();
    for t in THREADS {
        let out = d.join(format!("eval-{t}"));
        let (status, _) = run_with(
            t,
            &[
                "eval",
                street.to_str().unwrap(),
                default,
                "--seeds",
                "0..2",
                "--duration",
                "2",
                "--out",
                out.to_str().unwrap(),
            ],
        );
        assert_eq!(status, Some(0));
        // timing.json: this job's wall times and thread count.
        runs.push(files(&out, &["timing.json"]));
    }
    assert!(runs[0].keys().filter(|k| k.starts_with("cache")).count() == 4);
    assert_same(&runs, "eval");
}

#[test]
fn test_gives_the_same_table_and_junit_whatever_the_thread_count() {
    let d = scratch("threads_test");
    let street = data("small-street.ron");
    let default = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/default-street.ron");
    let mut runs = Vec::new();
    let mut statuses = Vec::new();
    for t in THREADS {
        let out = d.join(format!("test-{t}"));
        std::fs::create_dir_all(&out).unwrap();
        let (status, stdout) = run_with(
            t,
            &[
                "test",
                street.to_str().unwrap(),
                default,
                "--duration",
                "2",
                "--junit",
                out.join("junit.xml").to_str().unwrap(),
            ],
        );
        std::fs::write(out.join("stdout.txt"), stdout).unwrap();
        statuses.push(status);
        runs.push(files(&out, &[]));
    }
    assert!(statuses.iter().all(|s| *s == statuses[0]), "{statuses:?}");
    assert!(runs[0]["stdout.txt"].contains("default-street"));
    assert_same(&runs, "test");
}
