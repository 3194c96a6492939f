//! A lock one process holds at a time: the system's advisory lock (`flock`) on a file that
//! stays beside what it guards. The system releases it when the process ends, however it
//! ends (a `kill -9` included), so a killed holder never leaves a stale lock behind.

use std::fs::{File, OpenOptions, TryLockError};
use std::io;
use std::path::Path;

/// A held lock, released when dropped.
#[derive(Debug)]
pub struct Lock {
    _file: File,
}

impl Lock {
    /// Takes the lock at `path` (creating the file), or `None` if another holder has it.
    pub fn try_take(path: &Path) -> io::Result<Option<Lock>> {
        let file = open(path)?;
        match file.try_lock() {
            Ok(()) => Ok(Some(Lock { _file: file })),
            Err(TryLockError::WouldBlock) => Ok(None),
            Err(TryLockError::Error(err)) => Err(err),
        }
    }

    /// Takes the lock at `path` (creating the file), waiting while another holder has it.
    pub fn take(path: &Path) -> io::Result<Lock> {
        let file = open(path)?;
        file.lock()?;
        Ok(Lock { _file: file })
    }
}

fn open(path: &Path) -> io::Result<File> {
    OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_holder_at_a_time_and_free_again_once_dropped() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("seed0.lock");
        let held = Lock::try_take(&path).unwrap().expect("free at first");
        // A second open file description is a second holder, as another process would be.
        assert!(Lock::try_take(&path).unwrap().is_none());
        drop(held);
        let again = Lock::try_take(&path).unwrap();
        assert!(again.is_some());
    }

    #[test]
    fn take_waits_for_the_holder() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("report.lock");
        let held = Lock::take(&path).unwrap();
        let released = std::sync::atomic::AtomicBool::new(false);
        std::thread::scope(|scope| {
            let waiter = scope.spawn(|| {
                let _lock = Lock::take(&path).unwrap();
                released.load(std::sync::atomic::Ordering::SeqCst)
            });
            std::thread::sleep(std::time::Duration::from_millis(100));
            released.store(true, std::sync::atomic::Ordering::SeqCst);
            drop(held);
            assert!(
                waiter.join().unwrap(),
                "took the lock before its holder let go"
            );
        });
    }
}
