//! The advisory lock of the process writing a run (`run.lock`), and the
//! machine name its holder line and a sweep's task markers carry.

use std::fs;
use std::path::Path;

use crate::error::FormatError;
use crate::files;
/// An advisory lock on a run folder (`run.lock`), held by the process that
/// writes it for as long as it runs: a second writer is refused, and the
/// operating system lets go of it when the holder dies, `kill -9` included.
#[derive(Debug)]
pub struct RunLock {
    _file: fs::File,
}
impl RunLock {
    /// Take the lock of `dir` (which must exist), or say who holds it.
    pub fn acquire(dir: &Path) -> Result<Self, FormatError> {
        use std::io::{Read, Seek, Write};
        let path = dir.join(files::LOCK);
        let mut file = crate::atomic::open_in_place(&path, true)?;
        match file.try_lock() {
            Ok(()) => {
                let me = format!("pid {} on {}", std::process::id(), hostname());
                file.set_len(0)
                    .and_then(|_| file.rewind())
                    .and_then(|_| file.write_all(me.as_bytes()))
                    .map_err(|e| FormatError::io(&path, e))?;
                Ok(Self { _file: file })
            }
            Err(fs::TryLockError::WouldBlock) => {
                let mut holder = String::new();
                let _ = file.read_to_string(&mut holder);
                Err(FormatError::Output {
                    path: dir.to_path_buf(),
                    message: format!(
                        "is being written by another process ({}): wait for it to end, or stop it first",
                        if holder.is_empty() {
                            "unknown"
                        } else {
                            holder.trim()
                        }
                    ),
                })
            }
            Err(fs::TryLockError::Error(e)) => Err(FormatError::io(&path, e)),
        }
    }

    /// Who holds the lock of `dir` now (`pid N on HOST`), if anyone does.
    pub fn holder(dir: &Path) -> Option<String> {
        let path = dir.join(files::LOCK);
        let file = crate::atomic::no_follow().read(true).open(&path).ok()?;
        match file.try_lock_shared() {
            Ok(()) => None,
            Err(_) => fs::read_to_string(&path).ok().map(|s| s.trim().to_string()),
        }
    }
}
/// This machine's name (one word; "localhost" where the system does not
/// say), for the lock's holder line and the sweep's task markers.
pub fn hostname() -> String {
    fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .ok()
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "localhost".into())
}
