//! Scenario RON text: parse, expand the template at its defaults, validate.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let _ = sim::scenario::parse_and_validate(&text, "fuzz.ron");
});
