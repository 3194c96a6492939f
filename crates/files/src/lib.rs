#![doc = include_str!("../README.md")]

mod lock;

pub use lock::Lock;

use std::ffi::OsString;
use std::fs::File;
use std::io;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// What every temporary's name holds after the target's name (or stem): `.partial-<pid>-<n>`.
const MARK: &str = ".partial-";

/// Writes `bytes` to `path` whole or not at all (through `<name>.partial-<pid>-<n>`).
pub fn write(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let name = file_name(path)?;
    let partial = path.with_file_name(temporary(&name, None));
    let written = std::fs::write(&partial, bytes);
    finish(written, &partial, path)
}

/// Has `make` write the file at a temporary path beside `path` that keeps its extension last
/// (`<stem>.partial-<pid>-<n>.<ext>`, for writers that take the format from it), then moves
/// it into place as [`write`] does. An error of `make` leaves `path` as it was.
pub fn write_with<E: From<io::Error>>(
    path: &Path,
    make: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), E> {
    let stem = path.file_stem().map(OsString::from).ok_or_else(no_name)?;
    let partial = path.with_file_name(temporary(&stem, path.extension()));
    match make(&partial) {
        Ok(()) => Ok(finish(Ok(()), &partial, path)?),
        Err(err) => {
            let _ = std::fs::remove_file(&partial);
            Err(err)
        }
    }
}

/// Whether `name` is a temporary of this crate's (a reader listing a folder skips it).
pub fn is_temporary(name: &str) -> bool {
    name.contains(MARK)
}

/// A name for this writer's temporary: `<base>.partial-<pid>-<n>[.<extension>]`, `n` counting
/// this process's writes, so that writers racing on one path never share one.
fn temporary(base: &OsString, extension: Option<&std::ffi::OsStr>) -> OsString {
    static WRITES: AtomicU64 = AtomicU64::new(0);
    let n = WRITES.fetch_add(1, Ordering::Relaxed);
    let mut name = base.clone();
    name.push(format!("{MARK}{}-{n}", std::process::id()));
    if let Some(extension) = extension {
        name.push(".");
        name.push(extension);
    }
    name
}

/// Commits `partial` to `path` if it was written, else removes it (a full disk keeps no
/// half-written temporary); then removes temporaries of `path` that killed writers left.
fn finish(written: io::Result<()>, partial: &Path, path: &Path) -> io::Result<()> {
    let result = written.and_then(|()| rename(partial, path));
    if result.is_err() {
        let _ = std::fs::remove_file(partial);
    }
    remove_orphans(path);
    result
}

/// Moves the file `from` (written whole) over `to` in the same folder, both flushed to the
/// disk first and after: what a writer of several files uses to put one in place last.
pub fn rename(from: &Path, to: &Path) -> io::Result<()> {
    File::open(from)?.sync_all()?;
    std::fs::rename(from, to)?;
    sync_folder(to)
}

/// The folder holding `path`.
fn folder(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Flushes the folder holding `path` (its entries), where the system can.
#[cfg(unix)]
fn sync_folder(path: &Path) -> io::Result<()> {
    File::open(folder(path))?.sync_all()
}

/// Folders cannot be opened as files here: the rename is all there is.
#[cfg(not(unix))]
fn sync_folder(_path: &Path) -> io::Result<()> {
    Ok(())
}

/// Removes the temporaries of `path` whose writer no longer runs (killed mid-write), best
/// effort: a failure leaves them for a later write.
fn remove_orphans(path: &Path) {
    let (Some(name), Some(stem)) = (path.file_name(), path.file_stem()) else {
        return;
    };
    let prefixes = [name, stem].map(|base| format!("{}{MARK}", base.to_string_lossy()));
    let Ok(entries) = std::fs::read_dir(folder(path)) else {
        return;
    };
    for entry in entries.flatten() {
        let entry_name = entry.file_name().to_string_lossy().into_owned();
        let writer = prefixes
            .iter()
            .find_map(|prefix| entry_name.strip_prefix(prefix.as_str()))
            .and_then(|rest| rest.split('-').next())
            .and_then(|pid| pid.parse::<u32>().ok());
        if writer.is_some_and(|pid| !runs(pid)) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// Whether process `pid` runs (this one does).
#[cfg(target_os = "linux")]
fn runs(pid: u32) -> bool {
    pid == std::process::id() || Path::new("/proc").join(pid.to_string()).exists()
}

/// Without `/proc`, every writer is taken to run: orphans stay (readers skip them).
#[cfg(not(target_os = "linux"))]
fn runs(_pid: u32) -> bool {
    true
}

fn file_name(path: &Path) -> io::Result<OsString> {
    path.file_name().map(OsString::from).ok_or_else(no_name)
}

fn no_name() -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, "the path names no file")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The names in `dir`, sorted.
    fn names(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn a_write_replaces_the_file_whole_and_removes_what_killed_writers_left() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("seed0.csv");
        write(&path, b"old").unwrap();
        // A process that has ended (as a killed writer has) and one that runs: this one.
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let ended = child.id();
        child.wait().unwrap();
        let orphan = format!("seed0.csv.partial-{ended}-0");
        let live = format!("seed0.csv.partial-{}-999", std::process::id());
        for name in [&orphan, &live] {
            std::fs::write(dir.path().join(name), b"torn").unwrap();
        }
        write(&path, b"new").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
        let expected = if cfg!(target_os = "linux") {
            vec!["seed0.csv".to_string(), live.clone()]
        } else {
            vec![orphan, "seed0.csv".to_string(), live.clone()]
        };
        assert_eq!(names(dir.path()), expected);
        assert!(is_temporary(&live) && !is_temporary("seed0.csv"));
    }

    #[test]
    fn writers_racing_on_one_path_each_leave_it_whole() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("table.md");
        let texts: Vec<Vec<u8>> = (0..8u8).map(|i| vec![b'a' + i; 1 << 16]).collect();
        std::thread::scope(|scope| {
            for text in &texts {
                let path = &path;
                scope.spawn(move || {
                    for _ in 0..20 {
                        write(path, text).unwrap();
                    }
                });
            }
        });
        assert!(texts.contains(&std::fs::read(&path).unwrap()));
        assert_eq!(names(dir.path()), ["table.md"]);
    }

    #[test]
    fn write_with_keeps_the_extension_last_and_a_failure_keeps_the_old_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("curve.png");
        write(&path, b"old").unwrap();
        let mut seen = PathBuf::new();
        write_with(&path, |partial| {
            seen = partial.to_path_buf();
            std::fs::write(partial, b"new")
        })
        .unwrap();
        let seen = seen.file_name().unwrap().to_string_lossy().into_owned();
        assert!(
            seen.starts_with("curve.partial-") && seen.ends_with(".png"),
            "{seen}"
        );
        assert_eq!(std::fs::read(&path).unwrap(), b"new");

        let failed = write_with(&path, |partial| {
            std::fs::write(partial, b"half")?;
            Err(io::Error::other("the encoder failed"))
        });
        assert!(failed.is_err());
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
        assert_eq!(names(dir.path()), ["curve.png"]);
    }

    #[test]
    fn a_path_without_a_file_name_is_refused() {
        let err = write(Path::new("/"), b"x").unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidInput);
    }
}
