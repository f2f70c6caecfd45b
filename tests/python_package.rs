//! The Python package (`python/`, `import urbanscan`): its pytest suite,
//! `tests/python/test_package.py`, run with the venv's Python against this binary (the
//! suite's independent reference: Parquet, detections.jsonl, report.json, `check`).
//! `scripts/test.sh` builds the package into target/pyenv with `maturin develop` first.

mod common;

use std::path::Path;
use std::process::Command;

#[test]
fn the_python_package_passes_its_pytest_suite() {
    let python = common::python();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let installed = Command::new(&python)
        .args(["-c", "import urbanscan"])
        .output()
        .expect("python runs");
    assert!(
        installed.status.success(),
        "the package is not installed in {}: run `bash scripts/test.sh` (it builds it with maturin)\n{}",
        python.display(),
        String::from_utf8_lossy(&installed.stderr)
    );
    let out = Command::new(&python)
        .args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
        .arg(root.join("tests/python/test_package.py"))
        .arg("--basetemp")
        .arg(common::scratch("pytest"))
        .env("URBANSCAN_BIN", env!("CARGO_BIN_EXE_urbanscan"))
        .current_dir(root)
        .output()
        .expect("pytest runs");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "pytest failed:\n{text}");
    // pytest's own closing line, e.g. "16 passed in 40.1s", for the log.
    if let Some(line) = text.lines().rev().find(|l| l.contains(" passed")) {
        println!("pytest: {line}");
    }
}
