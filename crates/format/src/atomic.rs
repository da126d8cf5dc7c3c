//! Safe file access: the one way every file of a run (and of a sweep, a
//! figure or an export) reaches the disk, the one way a file that is
//! appended to or locked in place is opened, the one way a folder that is
//! written into is made, and the one way an input is read. A file appears
//! whole or not at all, a failed write (a full disk, say) leaves neither a
//! half-written file nor its temporary, and no symbolic link is ever
//! followed on the way out: a link planted where a file or its temporary
//! will go makes the write fail, it never redirects it. Inputs are read
//! only from ordinary files, without blocking, up to a bound.

use std::fs::{self, File, OpenOptions};
use std::hash::{BuildHasher, RandomState};
use std::io::{ErrorKind, Write};
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};

use crate::error::FormatError;

/// The most bytes a configuration, a sweep file, a status or a study
/// table may have: text a person writes or a run reports, far below this.
pub const MAX_TEXT: u64 = 16 << 20;

/// The most bytes a sweep's manifest may have (about a kilobyte a point).
pub const MAX_MANIFEST: u64 = 1 << 30;

/// Open `path` for reading, only where it is an ordinary file (a link to
/// one is followed: an input is the user's to name). A FIFO, a device or a
/// folder is refused at once: the open does not block (`O_NONBLOCK`), and
/// nothing is read from it.
pub fn open_input(path: &Path) -> Result<File, FormatError> {
    let file = OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(path)
        .map_err(|e| FormatError::io(path, e))?;
    let meta = file.metadata().map_err(|e| FormatError::io(path, e))?;
    if !meta.is_file() {
        return Err(FormatError::Output {
            path: path.to_path_buf(),
            message: "is not an ordinary file (a folder, a pipe or a device): give a file".into(),
        });
    }
    Ok(file)
}

/// Read the ordinary file `path` whole ([`open_input`]), refusing one of
/// more than `max` bytes before reading any.
pub fn read_input(path: &Path, max: u64) -> Result<Vec<u8>, FormatError> {
    use std::io::Read;
    let file = open_input(path)?;
    let len = file.metadata().map_err(|e| FormatError::io(path, e))?.len();
    if len > max {
        return Err(FormatError::Output {
            path: path.to_path_buf(),
            message: format!(
                "is {len} bytes, more than the {max} such a file may have: give the right file"
            ),
        });
    }
    let mut buf = Vec::with_capacity(len as usize);
    // a file that grows while read is cut at the bound all the same
    file.take(max.saturating_add(1))
        .read_to_end(&mut buf)
        .map_err(|e| FormatError::io(path, e))?;
    if buf.len() as u64 > max {
        return Err(FormatError::Output {
            path: path.to_path_buf(),
            message: format!("grew past {max} bytes while it was read"),
        });
    }
    Ok(buf)
}

/// [`read_input`] as UTF-8 text: the outer error where the file cannot be
/// read, the inner one where its bytes are not text (the caller says what
/// text was expected).
pub fn read_text(
    path: &Path,
    max: u64,
) -> Result<Result<String, std::string::FromUtf8Error>, FormatError> {
    read_input(path, max).map(String::from_utf8)
}

/// Create the folder `dir` (and its parents) where it is absent, and
/// refuse it where it is a link or not a folder: a run's table folders, a
/// sweep's `figures/` and `slurm/` are written into, and a planted link
/// would take those writes elsewhere.
pub fn create_dir(dir: &Path) -> Result<(), FormatError> {
    if fs::symlink_metadata(dir).is_ok_and(|m| m.is_file()) {
        return Err(FormatError::Output {
            path: dir.to_path_buf(),
            message: "is a file, where a folder is written into: give a folder (new or existing)"
                .into(),
        });
    }
    fs::create_dir_all(dir).map_err(|e| FormatError::io(dir, e))?;
    match fs::symlink_metadata(dir) {
        Ok(m) if m.is_dir() => Ok(()),
        _ => Err(FormatError::Output {
            path: dir.to_path_buf(),
            message:
                "is a symbolic link or not a folder, where a folder is written into: remove it"
                    .into(),
        }),
    }
}

/// Whether `name` is the name of a temporary that [`write_with`] makes (a
/// process killed mid-write leaves one behind).
pub fn is_temporary(name: &str) -> bool {
    name.starts_with('.') && name.ends_with(".tmp")
}

/// Remove the temporaries that killed writers left in `dir` (not in its
/// sub-folders): only ordinary files, never a link's target.
pub fn remove_temporaries(dir: &Path) -> Result<(), FormatError> {
    for entry in fs::read_dir(dir)
        .map_err(|e| FormatError::io(dir, e))?
        .flatten()
    {
        let name = entry.file_name().to_string_lossy().into_owned();
        if is_temporary(&name)
            && entry
                .file_type()
                .is_ok_and(|t| t.is_file() || t.is_symlink())
        {
            fs::remove_file(entry.path()).map_err(|e| FormatError::io(entry.path(), e))?;
        }
    }
    Ok(())
}

/// A fresh temporary name beside `path`: hidden, with 64 random bits, so
/// that nobody can plant a file or a link there in advance.
fn temporary(path: &Path) -> PathBuf {
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("file");
    // std's RandomState is seeded from the operating system's randomness
    let bits = RandomState::new().hash_one((std::process::id(), std::time::SystemTime::now()));
    path.with_file_name(format!(".{name}.{bits:016x}.tmp"))
}

/// Options that open an existing file in place without following a
/// symbolic link at its last component (the open fails instead): for the
/// files that are locked, appended to or touched where they are (a run's
/// lock, a sweep task's log and marker).
pub fn no_follow() -> OpenOptions {
    let mut o = OpenOptions::new();
    o.custom_flags(libc::O_NOFOLLOW);
    o
}

/// Open (creating it where absent) a file that is locked, appended to or
/// truncated where it is: never through a symbolic link ([`no_follow`]),
/// and only an ordinary file with one name, since a hard link would carry
/// what is written there into another file. The file is opened for
/// writing (and reading with `read`) and not changed.
pub fn open_in_place(path: &Path, read: bool) -> Result<File, FormatError> {
    use std::os::unix::fs::MetadataExt;
    let file = no_follow()
        .read(read)
        .write(true)
        .create(true)
        .truncate(false)
        // a FIFO planted there must not block the open
        .custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK)
        .open(path)
        .map_err(|e| open_error(path, e))?;
    let meta = file.metadata().map_err(|e| FormatError::io(path, e))?;
    if !meta.is_file() || meta.nlink() > 1 {
        return Err(FormatError::Output {
            path: path.to_path_buf(),
            message: "is not an ordinary file of its own (a pipe, a device, or a hard link to another file), which \
                      a write in place would reach through: remove it"
                .into(),
        });
    }
    Ok(file)
}

/// The error for a file that [`no_follow`] refused to open, or another
/// error as it is.
pub fn open_error(path: &Path, e: std::io::Error) -> FormatError {
    if e.raw_os_error() == Some(libc::ELOOP) {
        FormatError::Output {
            path: path.to_path_buf(),
            message:
                "is a symbolic link, which a write would follow to another file: remove the link"
                    .into(),
        }
    } else {
        FormatError::io(path, e)
    }
}

/// Refuse `path` unless it is absent or an ordinary file: a rename over a
/// folder, a link, a device or a pipe (an output sent to `/dev/null`, say)
/// would put a file in its place.
fn refuse_unless_ordinary(path: &Path) -> Result<(), FormatError> {
    match fs::symlink_metadata(path) {
        Ok(m) if !m.file_type().is_file() => Err(FormatError::Output {
            path: path.to_path_buf(),
            message: "is not an ordinary file (a folder, a link, a device or a pipe), which a write would \
                      replace: give the name of a new or ordinary file"
                .into(),
        }),
        _ => Ok(()),
    }
}

/// Refuse what [`write_with`] would refuse before it writes: `path` not
/// absent or an ordinary file, or its folder missing. A writer of several
/// files checks them all first, so that a refusal leaves none written.
pub fn check_target(path: &Path) -> Result<(), FormatError> {
    refuse_unless_ordinary(path)?;
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty())
        && !parent.is_dir()
    {
        return Err(FormatError::Output {
            path: parent.to_path_buf(),
            message: "does not exist or is not a folder: make the folder first, or write elsewhere"
                .into(),
        });
    }
    Ok(())
}

/// Create a new temporary beside `path` (never an existing file or link).
fn create_temporary(path: &Path) -> Result<(File, PathBuf), FormatError> {
    let mut last = None;
    for _ in 0..8 {
        let tmp = temporary(path);
        match OpenOptions::new()
            .write(true)
            .create_new(true)
            .custom_flags(libc::O_NOFOLLOW)
            .open(&tmp)
        {
            Ok(f) => return Ok((f, tmp)),
            Err(e) if e.kind() == ErrorKind::AlreadyExists => last = Some((tmp, e)),
            Err(e) => return Err(FormatError::io(&tmp, e)),
        }
    }
    let (tmp, e) = last.expect("tried");
    Err(FormatError::io(&tmp, e))
}

/// Write `path` through `fill`, which writes the contents into the file it
/// is handed and gives it back: under a new hidden temporary (created
/// exclusively, so never through a link), synced to disk, then renamed over
/// `path`. On any failure the temporary is removed and `path` is left as it
/// was. Only a new or ordinary file is replaced.
pub fn write_with(
    path: &Path,
    fill: impl FnOnce(File, &Path) -> Result<File, FormatError>,
) -> Result<(), FormatError> {
    check_target(path)?;
    let (file, tmp) = create_temporary(path)?;
    let result = (|| {
        let file = fill(file, &tmp)?;
        crate::fault::point("write", || tmp.display().to_string());
        file.sync_all().map_err(|e| FormatError::io(&tmp, e))?;
        drop(file);
        // a link planted at `path` since the first look is replaced by the
        // rename, not followed
        refuse_unless_ordinary(path)?;
        fs::rename(&tmp, path).map_err(|e| FormatError::io(path, e))
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// Write `bytes` to `path` atomically (see [`write_with`]).
pub fn write(path: &Path, bytes: &[u8]) -> Result<(), FormatError> {
    write_with(path, |mut f, tmp| {
        f.write_all(bytes).map_err(|e| FormatError::io(tmp, e))?;
        Ok(f)
    })
}

/// A small text file of a run (run.toml, status.json): an ordinary file of
/// at most [`MAX_TEXT`] bytes, UTF-8.
pub fn text_of(path: &Path) -> Result<String, FormatError> {
    read_text(path, MAX_TEXT)?.map_err(|_| FormatError::format(path, "is not text (UTF-8)"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_new_or_ordinary_files_are_replaced() {
        use std::os::unix::fs::FileTypeExt;
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("d");
        fs::create_dir(&dir).unwrap();
        let link = tmp.path().join("l");
        std::os::unix::fs::symlink(&dir, &link).unwrap();
        for p in [dir.as_path(), link.as_path(), Path::new("/dev/null")] {
            let e = write(p, b"x").unwrap_err().to_string();
            assert!(e.contains("not an ordinary file"), "{e}");
        }
        assert!(
            fs::symlink_metadata("/dev/null")
                .unwrap()
                .file_type()
                .is_char_device()
        );
        assert!(
            fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        let f = tmp.path().join("f");
        write(&f, b"a").unwrap();
        write(&f, b"b").unwrap();
        assert_eq!(fs::read(&f).unwrap(), b"b");
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn temporaries_are_fresh_hidden_and_recognised() {
        let p = Path::new("/x/run.toml");
        let (a, b) = (temporary(p), temporary(p));
        assert_ne!(a, b, "two temporaries of one file share a name");
        for t in [&a, &b] {
            let name = t.file_name().unwrap().to_str().unwrap();
            assert!(
                is_temporary(name) && name.starts_with(".run.toml."),
                "{name}"
            );
        }
        assert!(!is_temporary("run.toml") && !is_temporary(".hidden"));
    }

    #[test]
    fn links_are_never_followed() {
        let tmp = tempfile::tempdir().unwrap();
        let target = tmp.path().join("precious");
        fs::write(&target, b"keep").unwrap();
        let link = tmp.path().join("run.lock");
        std::os::unix::fs::symlink(&target, &link).unwrap();
        // in place: the open fails with a message naming the link
        let e = no_follow()
            .write(true)
            .create(true)
            .truncate(false)
            .open(&link)
            .map_err(|e| open_error(&link, e))
            .unwrap_err()
            .to_string();
        assert!(e.contains("symbolic link"), "{e}");
        // replaced whole: refused, the link stays a link
        assert!(write(&link, b"x").is_err());
        assert_eq!(fs::read(&target).unwrap(), b"keep");
        assert!(
            fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        // the old fixed temporary name, planted as a link, is ignored
        let out = tmp.path().join("out.txt");
        std::os::unix::fs::symlink(&target, tmp.path().join(".out.txt.tmp")).unwrap();
        write(&out, b"new").unwrap();
        assert_eq!(fs::read(&out).unwrap(), b"new");
        assert_eq!(fs::read(&target).unwrap(), b"keep");
        assert!(fs::symlink_metadata(&out).unwrap().file_type().is_file());
    }

    #[test]
    fn a_failed_write_leaves_the_old_file_and_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.txt");
        write(&path, b"first").unwrap();
        let e = write_with(&path, |_, tmp| {
            Err(FormatError::io(tmp, std::io::Error::other("disk full")))
        })
        .unwrap_err();
        assert!(e.to_string().contains("disk full"), "{e}");
        assert_eq!(fs::read(&path).unwrap(), b"first");
        assert_eq!(names(dir.path()), ["a.txt"], "a temporary was left");
        write(&path, b"second").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"second");
    }
}
