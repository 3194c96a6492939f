#![doc = include_str!("../README.md")]

use std::ffi::OsString;
use std::fs::File;
use std::io;
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` whole or not at all (through `<name>.partial`).
pub fn write(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let mut name = file_name(path)?;
    name.push(".partial");
    let partial = path.with_file_name(name);
    std::fs::write(&partial, bytes)?;
    commit(&partial, path)
}

/// Has `make` write the file at a temporary path beside `path` that keeps its extension last
/// (`<stem>.partial.<ext>`, for writers that take the format from it), then moves it into
/// place as [`write`] does. An error of `make` leaves `path` as it was.
pub fn write_with<E: From<io::Error>>(
    path: &Path,
    make: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), E> {
    let mut name = path.file_stem().map(OsString::from).ok_or_else(no_name)?;
    name.push(".partial");
    if let Some(extension) = path.extension() {
        name.push(".");
        name.push(extension);
    }
    let partial = path.with_file_name(name);
    make(&partial)?;
    Ok(commit(&partial, path)?)
}

/// Flushes `partial`, renames it to `path` and flushes the folder's entry.
fn commit(partial: &Path, path: &Path) -> io::Result<()> {
    File::open(partial)?.sync_all()?;
    std::fs::rename(partial, path)?;
    sync_folder(path)
}

/// Flushes the folder holding `path` (its entries), where the system can.
#[cfg(unix)]
fn sync_folder(path: &Path) -> io::Result<()> {
    let folder = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    File::open(folder)?.sync_all()
}

/// Folders cannot be opened as files here: the rename is all there is.
#[cfg(not(unix))]
fn sync_folder(_path: &Path) -> io::Result<()> {
    Ok(())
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

    #[test]
    fn a_write_replaces_the_file_whole_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("seed0.csv");
        write(&path, b"old").unwrap();
        // A temporary left by a write that was killed is overwritten, not read.
        std::fs::write(dir.path().join("seed0.csv.partial"), b"torn").unwrap();
        write(&path, b"new").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, [OsString::from("seed0.csv")]);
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
        assert_eq!(seen, dir.path().join("curve.partial.png"));
        assert_eq!(std::fs::read(&path).unwrap(), b"new");

        let failed = write_with(&path, |partial| {
            std::fs::write(partial, b"half")?;
            Err(io::Error::other("the encoder failed"))
        });
        assert!(failed.is_err());
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
    }

    #[test]
    fn a_path_without_a_file_name_is_refused() {
        let err = write(Path::new("/"), b"x").unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidInput);
    }
}
