//! Property: the readers never panic, whatever the bytes. CARMEN and JSON-lines text
//! (arbitrary bytes, arbitrary text, and valid lines with tokens replaced by hostile
//! ones), and MCAP files (arbitrary bytes after the magic, and a valid bag with bytes
//! overwritten, inserted or cut off). Every scan a reader yields passes the checks
//! every reader applies (finite stamp, non-zero increment, at most MAX_BEAMS beams).

use std::collections::BTreeMap;
use std::io::{BufReader, Cursor};

use proptest::prelude::*;
use urbanscan_io::ros2::{LASER_SCAN_TYPE, LaserScanMsg, Time, laser_scan_schema};
use urbanscan_io::{Format, MAX_BEAMS, RecordedScan, ScanReader, open_recording};

const FLASER: &str = "FLASER 3 1.0 2.0 3.0 0.5 0.5 0.1 0.5 0.5 0.1 12.5 host 12.5";
const JSON: &str = r#"{"stamp": 1.0, "angle_min": -1.5, "angle_increment": 0.01, "range_min": 0.0, "range_max": 80.0, "ranges": [5.0, 5.5, null]}"#;

/// Tokens that have broken parsers: huge counts, non-finite and extreme numbers, signs.
const HOSTILE: [&str; 16] = [
    "",
    "-1",
    "0",
    "4294967296",
    "18446744073709551616",
    "1e308",
    "1e999",
    "-1e999",
    "nan",
    "inf",
    "-inf",
    "1e-320",
    "0x10",
    "{",
    "[",
    "\"",
];

fn consumed(reader: impl Iterator<Item = Result<RecordedScan, urbanscan_io::ReadError>>) {
    for rec in reader.take(10_000).flatten() {
        let s = &rec.scan;
        assert!(s.stamp.is_finite(), "{s:?}");
        assert!(s.angle_increment.is_finite() && s.angle_increment != 0.0);
        assert!(s.ranges.len() <= MAX_BEAMS);
    }
}

fn read_text(bytes: &[u8], format: Option<Format>) {
    let source: Box<dyn std::io::BufRead> = Box::new(BufReader::new(Cursor::new(bytes.to_vec())));
    consumed(ScanReader::new(source, "fuzz", format));
}

/// `line` with its `index`-th space-separated token (or JSON value) replaced.
fn with_token(line: &str, index: usize, token: &str) -> String {
    let mut tokens: Vec<&str> = line.split(' ').collect();
    let i = index % tokens.len();
    let kept_comma = tokens[i].ends_with(',');
    let replaced = if kept_comma {
        format!("{token},")
    } else {
        token.to_string()
    };
    tokens[i] = &replaced;
    tokens.join(" ")
}

fn bag() -> Vec<u8> {
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .compression(None)
        .create(Cursor::new(Vec::new()))
        .unwrap();
    let s = w
        .add_schema(LASER_SCAN_TYPE, "ros2msg", laser_scan_schema().as_bytes())
        .unwrap();
    let scan = w.add_channel(s, "/scan", "cdr", &BTreeMap::new()).unwrap();
    for i in 0u32..3 {
        let msg = LaserScanMsg {
            stamp: Time {
                sec: 10,
                nanosec: i * 1000,
            },
            frame_id: "laser".into(),
            angle_min: -1.0,
            angle_max: 1.0,
            angle_increment: 1.0,
            time_increment: 1e-3,
            scan_time: 0.1,
            range_min: 0.1,
            range_max: 30.0,
            ranges: vec![1.0, f32::INFINITY, 2.0],
            intensities: vec![],
        };
        let header = mcap::records::MessageHeader {
            channel_id: scan,
            sequence: i,
            log_time: u64::from(i),
            publish_time: u64::from(i),
        };
        w.write_to_known_channel(&header, &msg.encode()).unwrap();
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}

fn read_mcap(bytes: &[u8], case: &str) {
    let dir = std::env::temp_dir().join(format!("detector-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{case}.mcap"));
    std::fs::write(&path, bytes).unwrap();
    if let Ok(recording) = open_recording(&path, None) {
        consumed(recording);
    }
    let _ = std::fs::remove_file(&path);
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 512,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(16),
        ..ProptestConfig::default()
    })]

    #[test]
    fn text_readers_never_panic_on_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
        for format in [None, Some(Format::Carmen), Some(Format::JsonLines)] {
            read_text(&bytes, format);
        }
    }

    #[test]
    fn text_readers_never_panic_on_text(text in "(FLASER|ROBOTLASER1|ODOM|[{}\\[\\]\":,. 0-9a-z_+-]|\n){0,80}") {
        for format in [None, Some(Format::Carmen), Some(Format::JsonLines)] {
            read_text(text.as_bytes(), format);
        }
    }

    #[test]
    fn text_readers_never_panic_on_altered_lines(
        edits in proptest::collection::vec((any::<usize>(), 0..HOSTILE.len()), 1..4),
    ) {
        for (line, format) in [(FLASER, Format::Carmen), (JSON, Format::JsonLines)] {
            let mut altered = line.to_string();
            for (index, token) in &edits {
                altered = with_token(&altered, *index, HOSTILE[*token]);
            }
            read_text(altered.as_bytes(), Some(format));
            read_text(format!("{line}\n{altered}\n").as_bytes(), None);
        }
    }

    #[test]
    fn the_mcap_reader_never_panics_on_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        let mut file = urbanscan_io::mcap::MAGIC.to_vec();
        file.extend(&bytes);
        read_mcap(&file, "bytes");
    }

    #[test]
    fn the_mcap_reader_never_panics_on_an_altered_bag(
        writes in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..6),
        insert in proptest::option::of((any::<usize>(), proptest::collection::vec(any::<u8>(), 1..16))),
        cut in proptest::option::of(any::<usize>()),
    ) {
        let mut file = bag();
        for (at, value) in &writes {
            let i = at % file.len();
            file[i] = *value;
        }
        if let Some((at, bytes)) = &insert {
            let i = at % file.len();
            file.splice(i..i, bytes.iter().copied());
        }
        if let Some(at) = cut {
            file.truncate(at % file.len());
        }
        read_mcap(&file, "altered");
    }
}

#[test]
fn the_valid_inputs_read() {
    let scans: Vec<_> = ScanReader::new(
        Box::new(BufReader::new(Cursor::new(
            format!("{FLASER}\n{JSON}\n").into_bytes(),
        ))),
        "valid",
        Some(Format::Carmen),
    )
    .take(1)
    .collect();
    assert!(matches!(scans.as_slice(), [Ok(_)]));
    let json = urbanscan_io::read_str(JSON, "valid.jsonl", None).unwrap();
    assert_eq!(json.len(), 1);
    let dir = std::env::temp_dir().join(format!("detector-fuzz-valid-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bag.mcap");
    std::fs::write(&path, bag()).unwrap();
    let n = open_recording(&path, None)
        .unwrap()
        .filter(Result::is_ok)
        .count();
    assert_eq!(n, 3);
}

/// Regression (found by the property above): a record length field of exabytes made the
/// MCAP reader allocate what it said and abort the process ("memory allocation of
/// 1528997389266463415 bytes failed"). Now an error, past
/// `urbanscan_io::mcap::MAX_RECORD_BYTES`.
#[test]
fn an_mcap_record_longer_than_the_limit_is_an_error() {
    let mut file = urbanscan_io::mcap::MAGIC.to_vec();
    file.push(0x01); // a Header record
    file.extend(0x1538_0000_0000_0000u64.to_le_bytes());
    file.extend([0u8; 32]);
    let dir = std::env::temp_dir().join(format!("detector-fuzz-long-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("long.mcap");
    std::fs::write(&path, &file).unwrap();
    let results: Vec<_> = match open_recording(&path, None) {
        Ok(recording) => recording.collect(),
        Err(e) => vec![Err(e)],
    };
    match results.as_slice() {
        [Err(e)] => {
            let message = e.to_string();
            assert!(message.contains("long.mcap"), "{message}");
        }
        other => panic!("{other:?}"),
    }
}

/// The inputs the fuzz campaign (`fuzz/`, `scripts/fuzz.sh`) found crashing, kept in
/// `tests/data/fuzz/`: each must give an error, not a panic.
#[test]
fn fuzz_findings_are_errors() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/fuzz");
    for name in [
        // An uncompressed chunk whose record runs past the chunk's end: the mcap crate's
        // reader subtracted with overflow (a panic in debug builds).
        "mcap-record-longer-than-chunk.mcap",
        // An attachment record shorter than its header: the mcap crate's record parser
        // sliced out of bounds.
        "mcap-short-attachment.mcap",
    ] {
        let path = dir.join(name);
        let failed = match open_recording(&path, None) {
            Err(_) => true,
            Ok(recording) => recording.take(10_000).any(|scan| scan.is_err()),
        };
        assert!(failed, "{} was read without an error", path.display());
    }
}
