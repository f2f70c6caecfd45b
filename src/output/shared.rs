//! Output directories that several jobs fill at once, with no coordinator: the
//! `--shard I/N` jobs of `urbanscan dataset`, `sweep` and `eval` (docs/cluster.md).
//!
//! The unit of work (a scenario, a sweep cell, a scenario and seed) is assigned to exactly
//! one job by its index modulo `N` ([`owns`]); each unit's files are written under a
//! temporary name, flushed to the disk and renamed into place ([`SharedDir::write_file`]),
//! so a job killed at any moment leaves complete files and temporaries only. The
//! top-level files are derived from the units present, whoever wrote them: every job
//! rewrites them when it finishes, under a temporary named by host, process and start time
//! ([`process_tag`]), again until no unit appeared meanwhile ([`until_stable`]), so the
//! last job to finish writes the complete ones.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use super::OutputError;

/// The suffix of every temporary.
pub const PARTIAL: &str = ".partial";

/// Whether the job of `shard` (`None`: the only job) does unit `index`.
pub fn owns(shard: Option<(usize, usize)>, index: usize) -> bool {
    shard.is_none_or(|(i, n)| n > 0 && index % n == i)
}

/// `I/N`, for messages and `timing.json`.
pub fn shard_text(shard: Option<(usize, usize)>) -> Option<String> {
    shard.map(|(i, n)| format!("{i}/{n}"))
}

/// A name for this process's temporaries that concurrent jobs do not share: the process
/// id alone is not enough (every container of a Kubernetes job may be process 1), so the
/// host name and the start time in nanoseconds go with it.
pub fn process_tag() -> String {
    static TAG: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    TAG.get_or_init(|| {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos());
        let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
            .ok()
            .or_else(|| std::env::var("HOSTNAME").ok())
            .unwrap_or_default();
        let host: String = host
            .trim()
            .chars()
            .filter(char::is_ascii_alphanumeric)
            .take(32)
            .collect();
        format!("{}-{host}-{nanos}", std::process::id())
    })
    .clone()
}

/// Whether `name` is a temporary of one of `files` written by some process:
/// `FILE.<tag>.partial`.
pub fn is_tagged_partial(name: &str, files: &[&str]) -> bool {
    name.strip_suffix(PARTIAL).is_some_and(|stem| {
        files.iter().any(|t| {
            stem.strip_prefix(t)
                .is_some_and(|rest| rest.starts_with('.'))
        })
    })
}

/// The names in a directory, sorted (names that are not UTF-8 left out).
pub fn list_dir(dir: &Path) -> Result<Vec<String>, OutputError> {
    let mut names = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| OutputError::io(dir, e))? {
        let entry = entry.map_err(|e| OutputError::io(dir, e))?;
        if let Ok(name) = entry.file_name().into_string() {
            names.push(name);
        }
    }
    names.sort();
    Ok(names)
}

/// Creates `dir`, or checks that an existing one is a directory that is empty or holds a
/// name for which `ours` is true; `Ok(false)` when it is something else.
pub fn prepare_dir(dir: &Path, ours: &dyn Fn(&str) -> bool) -> Result<bool, OutputError> {
    if dir.exists() {
        if !dir.is_dir() {
            return Ok(false);
        }
        let names = list_dir(dir)?;
        Ok(names.is_empty() || names.iter().any(|n| ours(n)))
    } else {
        super::create_dir_all(dir)?;
        Ok(true)
    }
}

/// A directory written by rename only, and the files this process renamed into it.
#[derive(Debug)]
pub struct SharedDir {
    path: PathBuf,
    abort_after: Option<usize>,
    renamed: AtomicUsize,
}

impl SharedDir {
    /// The directory at `path` (which must exist before anything is written).
    /// `abort_after`: a test hook; the process aborts (`std::process::abort`, as a kill
    /// would stop it) right after the `N`-th file has been renamed into place.
    pub fn new(path: impl Into<PathBuf>, abort_after: Option<usize>) -> SharedDir {
        SharedDir {
            path: path.into(),
            abort_after,
            renamed: AtomicUsize::new(0),
        }
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// A file in the directory.
    pub fn file(&self, name: &str) -> PathBuf {
        self.path.join(name)
    }

    /// `NAME.partial`: the temporary of a file that only one job ever writes; registered
    /// for removal on SIGINT and SIGTERM ([`super::interrupt`]) until it is committed.
    pub fn partial(&self, name: &str) -> PathBuf {
        let temporary = self.path.join(format!("{name}{PARTIAL}"));
        super::interrupt::register(&temporary);
        temporary
    }

    /// `NAME.<tag>.partial`: this process's temporary of a file that several jobs may
    /// write; registered as [`SharedDir::partial`]'s.
    pub fn own_partial(&self, name: &str) -> PathBuf {
        let temporary = self.path.join(format!("{name}.{}{PARTIAL}", process_tag()));
        super::interrupt::register(&temporary);
        temporary
    }

    /// The names in the directory, sorted.
    pub fn list(&self) -> Result<Vec<String>, OutputError> {
        list_dir(&self.path)
    }

    /// Makes renames and removals in the directory durable (`fsync` of the directory; a
    /// no-op where directories cannot be synced).
    pub fn sync_dir(&self) -> Result<(), OutputError> {
        #[cfg(unix)]
        {
            let d = std::fs::File::open(&self.path).map_err(|e| OutputError::io(&self.path, e))?;
            d.sync_all().map_err(|e| OutputError::io(&self.path, e))?;
        }
        Ok(())
    }

    /// Renames a complete, synced temporary into place; the abort hook counts here.
    pub fn commit(&self, temporary: &Path, name: &str) -> Result<(), OutputError> {
        let target = self.file(name);
        super::interrupt::settle(temporary, || std::fs::rename(temporary, &target))
            .map_err(|e| OutputError::io(&target, e))?;
        self.sync_dir()?;
        let n = self.renamed.fetch_add(1, Ordering::SeqCst) + 1;
        if self.abort_after.is_some_and(|limit| n >= limit) {
            std::process::abort();
        }
        Ok(())
    }

    /// Writes `bytes` to `temporary`, syncs it and renames it to `name`.
    pub fn write_file(
        &self,
        temporary: &Path,
        name: &str,
        bytes: &[u8],
    ) -> Result<(), OutputError> {
        use std::io::Write as _;
        let mut f = std::fs::File::create(temporary).map_err(|e| OutputError::io(temporary, e))?;
        f.write_all(bytes)
            .and_then(|()| f.sync_all())
            .map_err(|e| OutputError::io(temporary, e))?;
        drop(f);
        self.commit(temporary, name)
    }

    /// Writes `name` through this process's own temporary ([`SharedDir::own_partial`]),
    /// again when a concurrent job removed that temporary as a leftover
    /// ([`SharedDir::remove_leftovers`]) before it was renamed.
    pub fn write_shared(&self, name: &str, bytes: &[u8]) -> Result<(), OutputError> {
        let temporary = self.own_partial(name);
        let mut tries = 0;
        loop {
            tries += 1;
            match self.write_file(&temporary, name, bytes) {
                Err(OutputError::Io { source, .. })
                    if source.kind() == std::io::ErrorKind::NotFound && tries < 5 => {}
                other => return other,
            }
        }
    }

    /// Removes a file; one that is not there is no error.
    pub fn remove(&self, name: &str) -> Result<(), OutputError> {
        let path = self.file(name);
        match std::fs::remove_file(&path) {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
            Err(e) => Err(OutputError::io(&path, e)),
        }
    }

    /// Removes the temporaries of `files` among `names` left by other processes (killed
    /// runs; a concurrent job whose temporary goes writes it again).
    pub fn remove_leftovers(&self, names: &[String], files: &[&str]) -> Result<(), OutputError> {
        let own = format!(".{}{PARTIAL}", process_tag());
        for name in names.iter().filter(|n| is_tagged_partial(n, files)) {
            if !name.ends_with(&own) {
                self.remove(name)?;
            }
        }
        Ok(())
    }
}

/// Derives files from the units present until no unit appeared meanwhile: `units()` lists
/// them (sorted), `write(&units)` writes what they give. At most ten rounds; on file
/// systems whose listings lag behind renames, a final run without `--shard` completes
/// the files.
pub fn until_stable<T, E>(
    mut units: impl FnMut() -> Result<Vec<String>, E>,
    mut write: impl FnMut(&[String]) -> Result<T, E>,
) -> Result<T, E> {
    let mut rounds = 0;
    loop {
        rounds += 1;
        let before = units()?;
        let written = write(&before)?;
        if units()? == before || rounds >= 10 {
            return Ok(written);
        }
    }
}

/// Rewrites the top-level files of `top` (named in `top_level`) from the units in `units`
/// (the names for which `is_unit` is true), again until no unit appeared meanwhile
/// ([`until_stable`]): each round first removes other processes' leftover temporaries of
/// the top-level files, then calls `write(&units present)`.
pub fn rewrite_top_level<T, E: From<OutputError>>(
    top: &SharedDir,
    top_level: &[&str],
    units: &SharedDir,
    is_unit: &dyn Fn(&str) -> bool,
    mut write: impl FnMut(&[String]) -> Result<T, E>,
) -> Result<T, E> {
    until_stable(
        || -> Result<Vec<String>, E> {
            Ok(units.list()?.into_iter().filter(|n| is_unit(n)).collect())
        },
        |present| {
            top.remove_leftovers(&top.list()?, top_level)?;
            write(present)
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition() {
        let n = 3;
        for index in 0..10 {
            let owners = (0..n).filter(|&i| owns(Some((i, n)), index)).count();
            assert_eq!(owners, 1);
            assert!(owns(None, index));
        }
    }

    #[test]
    fn tagged_partials_are_told_from_others() {
        let own = format!("results.csv.{}{PARTIAL}", process_tag());
        assert!(is_tagged_partial(&own, &["results.csv"]));
        assert!(is_tagged_partial(
            "manifest.json.1-h-2.partial",
            &["manifest.json"]
        ));
        assert!(!is_tagged_partial(
            "manifest.json.partial",
            &["manifest.json"]
        ));
        assert!(!is_tagged_partial(
            "manifest.jsonx.1.partial",
            &["manifest.json"]
        ));
        assert!(!is_tagged_partial("results.csv", &["results.csv"]));
    }

    #[test]
    fn until_stable_repeats_while_units_appear() {
        // Round 1 lists ["a"] before writing and ["a", "b"] after; round 2 ["a", "b"] twice.
        let mut listings = vec![vec!["a"], vec!["a", "b"], vec!["a", "b"], vec!["a", "b"]];
        listings.reverse();
        let mut writes = 0;
        let result: Result<usize, ()> = until_stable(
            || {
                Ok(listings
                    .pop()
                    .unwrap_or_default()
                    .into_iter()
                    .map(String::from)
                    .collect())
            },
            |units| {
                writes += 1;
                Ok(units.len())
            },
        );
        assert_eq!(result, Ok(2));
        assert_eq!(writes, 2);
    }
}
