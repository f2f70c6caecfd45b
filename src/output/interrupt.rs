//! Interruption (SIGINT, SIGTERM): the temporaries being written (the hidden staging
//! directories of [`super::StagingDir`], the `.partial` files of [`super::shared`] and of
//! [`crate::output::write_atomically`]) are registered here while they exist, so that
//! the binary's signal handler can remove them all before it exits. Finished files stay:
//! an interrupted dataset or sweep resumes from its cache.
//!
//! Renames that put a temporary in place run under the same lock as the removal, so an
//! interruption never comes between removing an old output and renaming the new one.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, MutexGuard, PoisonError};

/// The temporaries that exist now.
struct Registry(Mutex<BTreeSet<PathBuf>>);

impl Registry {
    const fn new() -> Registry {
        Registry(Mutex::new(BTreeSet::new()))
    }

    fn lock(&self) -> MutexGuard<'_, BTreeSet<PathBuf>> {
        self.0.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn settle<T>(&self, temporary: &Path, put_in_place: impl FnOnce() -> T) -> T {
        let mut temporaries = self.lock();
        let result = put_in_place();
        temporaries.remove(temporary);
        result
    }
}

static REGISTRY: Registry = Registry::new();
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Notes a temporary (file or directory) before it is created.
pub(crate) fn register(temporary: &Path) {
    REGISTRY.lock().insert(temporary.to_path_buf());
}

/// Forgets a temporary that is gone (renamed into place or removed).
pub(crate) fn unregister(temporary: &Path) {
    REGISTRY.lock().remove(temporary);
}

/// Runs `put_in_place` (the renames that turn `temporary` into an output) with no
/// interruption in between, then forgets the temporary.
pub(crate) fn settle<T>(temporary: &Path, put_in_place: impl FnOnce() -> T) -> T {
    REGISTRY.settle(temporary, put_in_place)
}

/// For the signal handler: removes every registered temporary and returns the lock, to
/// be held until the process exits, so that no temporary is created or renamed after.
pub fn remove_temporaries() -> MutexGuard<'static, BTreeSet<PathBuf>> {
    let held = REGISTRY.lock();
    // Set with the lock held: whoever sees it waits in [`wait_if_interrupted`] until exit.
    INTERRUPTED.store(true, Ordering::SeqCst);
    for path in held.iter() {
        remove(path);
    }
    held
}

/// Whether the process is being interrupted (its errors are then the interruption's
/// consequence, not to be reported).
pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::SeqCst)
}

/// Blocks for good when the process is being interrupted (the handler exits it), so that
/// the main thread neither reports an error the removal caused nor exits with its own
/// status; returns at once otherwise.
pub fn wait_if_interrupted() {
    if interrupted() {
        let _held = REGISTRY.lock();
    }
}

/// Removes a file or a directory tree, again while writers still add files to it.
fn remove(path: &Path) {
    for _ in 0..20 {
        let result = match std::fs::symlink_metadata(path) {
            Err(_) => return,
            Ok(m) if m.is_dir() => std::fs::remove_dir_all(path),
            Ok(_) => std::fs::remove_file(path),
        };
        if result.is_ok() {
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn registered_temporaries_are_removed_and_settled_ones_kept() {
        let registry = Registry::new();
        let d = std::env::temp_dir().join(format!("urbanscan-interrupt-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let staging = d.join(".out.partial-1");
        registry.lock().insert(staging.clone());
        std::fs::create_dir_all(staging.join("sub")).unwrap();
        std::fs::write(staging.join("sub/file"), "x").unwrap();
        let file = d.join("a.json.partial");
        registry.lock().insert(file.clone());
        std::fs::write(&file, "x").unwrap();
        let done = d.join("b.json.partial");
        registry.lock().insert(done.clone());
        std::fs::write(&done, "x").unwrap();
        registry
            .settle(&done, || std::fs::rename(&done, d.join("b.json")))
            .unwrap();
        let held = registry.lock();
        for path in held.iter() {
            remove(path);
        }
        assert!(!staging.exists() && !file.exists());
        assert!(d.join("b.json").exists());
        assert_eq!(held.len(), 2);
        drop(held);
        std::fs::remove_dir_all(&d).unwrap();
    }
}
