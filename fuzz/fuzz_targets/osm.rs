//! OSM PBF import on arbitrary bytes (through a file: the importer reads files). A panic
//! inside `osmpbf` must come back as an error, never abort.
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use scenegen::Traffic;
use scenegen::osm::{ImportOptions, import};

#[path = "common/mod.rs"]
mod common;

fn path() -> &'static PathBuf {
    static PATH: OnceLock<PathBuf> = OnceLock::new();
    PATH.get_or_init(|| common::input_path("osm.pbf"))
}

fuzz_target!(|data: &[u8]| {
    let path = path();
    if std::fs::write(path, data).is_err() {
        return;
    }
    let options = ImportOptions {
        traffic: Traffic::Light,
        ..ImportOptions::default()
    };
    let _ = import(path, &options);
});
