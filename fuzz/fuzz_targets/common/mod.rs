//! What the fuzz targets that read files share: the file each input goes through.

use std::path::PathBuf;

/// This process's input file, with extension `extension`: in /dev/shm when there is one.
pub fn input_path(extension: &str) -> PathBuf {
    let shm = std::path::Path::new("/dev/shm");
    let dir = if shm.is_dir() {
        shm.to_path_buf()
    } else {
        std::env::temp_dir()
    };
    dir.join(format!("urbanscan-fuzz-{}.{extension}", std::process::id()))
}
