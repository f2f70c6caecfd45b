//! The MCAP reader (summary, chunks, CRCs, CDR LaserScan and TF) on arbitrary bytes. It
//! reads files only, so the input goes through a file (in /dev/shm when there is one).
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use urbanscan_io::{MAX_BEAMS, open_recording};

#[path = "common/mod.rs"]
mod common;

fn path() -> &'static PathBuf {
    static PATH: OnceLock<PathBuf> = OnceLock::new();
    PATH.get_or_init(|| common::input_path("mcap"))
}

fuzz_target!(|data: &[u8]| {
    let path = path();
    if std::fs::write(path, data).is_err() {
        return;
    }
    if let Ok(recording) = open_recording(path, None) {
        for scan in recording.take(10_000).flatten() {
            let s = &scan.scan;
            assert!(s.stamp.is_finite());
            assert!(s.angle_increment.is_finite() && s.angle_increment != 0.0);
            assert!(s.ranges.len() <= MAX_BEAMS);
        }
    }
});
