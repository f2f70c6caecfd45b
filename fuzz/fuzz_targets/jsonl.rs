//! The jsonl reader on arbitrary bytes (the format forced, not guessed). Every scan it yields
//! passes the checks every reader applies.
#![no_main]

use std::io::{BufRead, BufReader, Cursor};

use libfuzzer_sys::fuzz_target;
use urbanscan_io::{Format, MAX_BEAMS, ScanReader};

fuzz_target!(|data: &[u8]| {
    let source: Box<dyn BufRead> = Box::new(BufReader::new(Cursor::new(data.to_vec())));
    for scan in ScanReader::new(source, "fuzz", Some(Format::JsonLines)).flatten() {
        let s = &scan.scan;
        assert!(s.stamp.is_finite());
        assert!(s.angle_increment.is_finite() && s.angle_increment != 0.0);
        assert!(s.ranges.len() <= MAX_BEAMS);
    }
});
