//! `Detector::process` on arbitrary scans: every field from raw bits (NaN, ±inf, huge,
//! denormal values), 0..=2000 beams, up to 4 scans through one detector with the default
//! configuration. It must never panic.
//!
//! Layout: byte 0 the scan count (1..=4); then per scan 6 × f64 (stamp, angle_min,
//! angle_increment, time_increment, range_min, range_max, little-endian raw bits), a flag
//! byte (odometry follows as 3 × f64 when odd), a u16 beam count (mod 2001), then the
//! ranges as f32 raw bits. Missing bytes read as zeros.
#![no_main]

use detector::{Detector, DetectorConfig, Pose2, Scan};
use libfuzzer_sys::fuzz_target;

struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn take<const N: usize>(&mut self) -> [u8; N] {
        let mut out = [0u8; N];
        let n = N.min(self.0.len());
        out[..n].copy_from_slice(&self.0[..n]);
        self.0 = &self.0[n..];
        out
    }

    fn f64(&mut self) -> f64 {
        f64::from_le_bytes(self.take())
    }
}

fuzz_target!(|data: &[u8]| {
    let mut bytes = Bytes(data);
    let [count] = bytes.take();
    let mut detector = Detector::new(DetectorConfig::default());
    for _ in 0..(count % 4 + 1) {
        let stamp = bytes.f64();
        let angle_min = bytes.f64();
        let angle_increment = bytes.f64();
        let time_increment = bytes.f64();
        let range_min = bytes.f64();
        let range_max = bytes.f64();
        let [flags] = bytes.take();
        let odometry = (flags & 1 == 1).then(|| Pose2::new(bytes.f64(), bytes.f64(), bytes.f64()));
        let beams = usize::from(u16::from_le_bytes(bytes.take())) % 2001;
        let ranges = (0..beams)
            .map(|_| f32::from_le_bytes(bytes.take()))
            .collect();
        let scan = Scan {
            stamp,
            angle_min,
            angle_increment,
            time_increment,
            range_min,
            range_max,
            ranges,
            odometry,
        };
        let _ = detector.process(&scan);
    }
});
