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
