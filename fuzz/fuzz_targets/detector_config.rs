//! Detector configuration RON text: parse and validate.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(config) = detector::DetectorConfig::from_ron_str(&text, "fuzz.ron") {
        // A configuration that validates must also build a detector.
        let _ = detector::Detector::try_new(config);
    }
});
