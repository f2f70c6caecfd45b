//! SIGINT and SIGTERM: an interrupted command removes its temporaries (the hidden
//! staging directory, `.partial` files) and exits with 128 + the signal; finished files
//! and caches stay, so a sweep or a dataset resumes.

mod common;

use std::path::Path;
use std::process::{Output, Stdio};
use std::time::{Duration, Instant};

use common::*;

/// Starts the binary with `args`, waits until `started()` (it has begun writing), sends
/// `signal` (`TERM` or `INT`) and waits for the process to end.
fn interrupt(args: &[&str], signal: &str, started: impl Fn() -> bool) -> Output {
    let child = urbanscan()
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut child = child;
    let give_up = Instant::now() + Duration::from_secs(300);
    while !started() {
        if let Some(status) = child.try_wait().unwrap() {
            let out = child.wait_with_output().unwrap();
            panic!(
                "{args:?} ended ({status}) before it was interrupted: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        assert!(Instant::now() < give_up, "{args:?} never started writing");
        std::thread::sleep(Duration::from_millis(5));
    }
    // The shell's own `kill`: no kill binary needed.
    let kill = std::process::Command::new("sh")
        .arg("-c")
        .arg(format!("kill -{signal} {}", child.id()))
        .status()
        .unwrap();
    assert!(kill.success());
    child.wait_with_output().unwrap()
}

/// Every path under `dir` (relative), recursively, sorted.
fn tree(dir: &Path) -> Vec<String> {
    let mut found = Vec::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            found.push(path.strip_prefix(dir).unwrap().display().to_string());
            if path.is_dir() {
                todo.push(path);
            }
        }
    }
    found.sort();
    found
}

fn temporaries(dir: &Path) -> Vec<String> {
    tree(dir)
        .into_iter()
        .filter(|p| p.contains("partial"))
        .collect()
}

/// The hidden staging directory of `out`'s parent, if it exists and holds a file.
fn staging_written(parent: &Path) -> bool {
    std::fs::read_dir(parent).unwrap().any(|e| {
        let e = e.unwrap();
        e.file_name().to_string_lossy().starts_with(".out.partial-")
            && std::fs::read_dir(e.path()).is_ok_and(|mut d| d.next().is_some())
    })
}

fn assert_interrupted(output: &Output, code: i32, what: &str) {
    let err = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(code), "{what}: {err}");
    assert!(err.contains("interrupted"), "{what}: {err}");
    assert!(!err.contains("error"), "{what}: {err}");
}

#[test]
fn simulate_run_and_detect_leave_no_staging_directory() {
    let d = scratch("interrupt_one_shot");
    let street = data("small-street.ron");
    let street = street.to_str().unwrap();
    let out = d.join("out");
    let o = out.to_str().unwrap();
    let output = interrupt(
        &["simulate", street, "--duration", "3600", "--out", o],
        "TERM",
        || staging_written(&d),
    );
    assert_interrupted(&output, 143, "simulate");
    assert_eq!(tree(&d), Vec::<String>::new());

    let output = interrupt(
        &["run", street, "--duration", "3600", "--out", o],
        "INT",
        || staging_written(&d),
    );
    assert_interrupted(&output, 130, "run");
    assert_eq!(tree(&d), Vec::<String>::new());

    let scans = d.join("scans.jsonl");
    let ranges = vec!["5.0"; 40].join(", ");
    let text: String = (0..50_000)
        .map(|i| {
            format!(
                "{{\"stamp\": {}, \"angle_min\": 0.0, \"angle_increment\": 0.05, \"range_min\": 0.0, \"range_max\": 80.0, \"ranges\": [{ranges}]}}\n",
                i as f64 * 0.01
            )
        })
        .collect();
    std::fs::write(&scans, text).unwrap();
    let output = interrupt(
        &["detect", "--input", scans.to_str().unwrap(), "--out", o],
        "TERM",
        || staging_written(&d),
    );
    assert_interrupted(&output, 143, "detect");
    assert_eq!(tree(&d), ["scans.jsonl"]);
}

#[test]
fn an_interrupted_sweep_keeps_its_cache_and_resumes() {
    let d = scratch("interrupt_sweep");
    let out = d.join("sweep");
    let template = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/speed-sweep.ron");
    let args = [
        "sweep",
        template,
        "--ego-speed",
        "10,20,30,40,50,60",
        "--target-speed",
        "10",
        "--duration",
        "2",
        "--threads",
        "1",
        "--out",
        out.to_str().unwrap(),
    ];
    let cached = || -> Vec<String> {
        match std::fs::read_dir(out.join("cache")) {
            Err(_) => Vec::new(),
            Ok(entries) => entries
                .map(|e| e.unwrap().file_name().into_string().unwrap())
                .filter(|n| !n.contains("partial"))
                .collect(),
        }
    };
    let output = interrupt(&args, "TERM", || !cached().is_empty());
    assert_interrupted(&output, 143, "sweep");
    assert_eq!(temporaries(&d), Vec::<String>::new());
    let kept = cached();
    assert!(!kept.is_empty() && kept.len() < 6, "{kept:?}");
    let o = run(&args);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        stdout.contains(&format!("6 cells ({} from the cache)", kept.len())),
        "{stdout}"
    );
}

#[test]
fn an_interrupted_dataset_leaves_no_partial_file() {
    let d = scratch("interrupt_dataset");
    let out = d.join("dataset");
    let street = data("small-street.ron");
    let output = interrupt(
        &[
            "dataset",
            "--scenarios",
            street.to_str().unwrap(),
            "--duration",
            "3600",
            "--out",
            out.to_str().unwrap(),
        ],
        "TERM",
        || out.is_dir() && !temporaries(&out).is_empty(),
    );
    assert_interrupted(&output, 143, "dataset");
    assert!(out.is_dir());
    assert_eq!(temporaries(&d), Vec::<String>::new());
}
