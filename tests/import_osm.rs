//! `urbanscan import-osm` and `urbanscan generate`: the files they write are scenarios that
//! `urbanscan check` accepts; bad options exit 2 and write nothing.

mod common;

use common::{run, scratch};

const HELSINKI: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/helsinki.osm.pbf");

#[test]
fn import_osm_writes_a_valid_scenario_and_refuses_bad_options() {
    let dir = scratch("import-osm");
    let out = dir.join("helsinki.ron");
    let o = run(&[
        "import-osm",
        HELSINKI,
        "--traffic",
        "light",
        "--seed",
        "3",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(
        text.contains("© OpenStreetMap contributors"),
        "no attribution in the header"
    );
    let check = run(&["check", out.to_str().unwrap()]);
    assert_eq!(
        check.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&check.stderr)
    );
    // The same options give the same file.
    let again = dir.join("again.ron");
    run(&[
        "import-osm",
        HELSINKI,
        "--traffic",
        "light",
        "--seed",
        "3",
        "--out",
        again.to_str().unwrap(),
    ]);
    assert_eq!(std::fs::read_to_string(&again).unwrap(), text);

    let bad = dir.join("bad.ron");
    let o = run(&[
        "import-osm",
        HELSINKI,
        "--bbox",
        "24.9,60.1,24.95",
        "--out",
        bad.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--bbox: expected 4 numbers"));
    let o = run(&[
        "import-osm",
        HELSINKI,
        "--traffic",
        "busy",
        "--out",
        bad.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("busy"));
    let o = run(&[
        "import-osm",
        "no-such.osm.pbf",
        "--out",
        bad.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no-such.osm.pbf"));
    assert!(!bad.exists());
}

#[cfg(unix)]
#[test]
fn a_reader_that_closes_the_pipe_early_ends_generate_quietly() {
    use std::io::Read;
    use std::os::unix::process::ExitStatusExt;
    use std::process::Stdio;
    // A 6×6 city is far more than a pipe's buffer (64 KiB), so the writer is still
    // writing when the reader goes.
    let mut child = common::urbanscan()
        .args(["generate", "--seed", "1", "--blocks", "6x6"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Read the first bytes, as `head -c 64` does, then close the pipe.
    let mut stdout = child.stdout.take().unwrap();
    let mut first = [0u8; 64];
    stdout.read_exact(&mut first).unwrap();
    drop(stdout);
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    // Ended by SIGPIPE (13 on Linux and the BSDs), as `cat` is; a panic would exit with
    // status 101.
    assert_eq!(
        output.status.signal(),
        Some(13),
        "{:?}: {stderr}",
        output.status
    );
}

#[test]
fn generate_writes_the_same_valid_city_for_the_same_seed() {
    let dir = scratch("generate");
    let (a, b) = (dir.join("a.ron"), dir.join("b.ron"));
    for file in [&a, &b] {
        let o = run(&[
            "generate",
            "--seed",
            "5",
            "--blocks",
            "2x3",
            "--traffic",
            "heavy",
            "--out",
            file.to_str().unwrap(),
        ]);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    let check = run(&["check", a.to_str().unwrap()]);
    assert_eq!(
        check.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&check.stderr)
    );
    // Standard output when no file is named; the same text.
    let o = run(&[
        "generate",
        "--seed",
        "5",
        "--blocks",
        "2x3",
        "--traffic",
        "heavy",
    ]);
    assert_eq!(o.stdout, std::fs::read(&a).unwrap());
    // An OSM base map.
    let osm = dir.join("osm.ron");
    let o = run(&[
        "generate",
        "--osm",
        HELSINKI,
        "--seed",
        "2",
        "--traffic",
        "light",
        "--out",
        osm.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(
        run(&["check", osm.to_str().unwrap()]).status.code(),
        Some(0)
    );
    let o = run(&["generate", "--blocks", "0x3"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("0x3"));
}
