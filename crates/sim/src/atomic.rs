//! Atomic file writes: the one way every file of a run (and of a sweep)
//! reaches the disk. A file appears whole or not at all, and a failed write
//! (a full disk, say) leaves neither a half-written file nor its temporary.

use std::fs::{self, File};
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::SimError;

/// The hidden temporary a write to `path` goes through first.
pub fn temporary(path: &Path) -> PathBuf {
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("file");
    path.with_file_name(format!(".{name}.tmp"))
}

/// Write `path` through `fill`, which writes the contents into the file it
/// is handed and gives it back: under a hidden temporary name, synced to
/// disk, then renamed over `path`. On any failure the temporary is
/// removed and `path` is left as it was. Only a new or ordinary file is
/// replaced: a rename over a folder, a link, a device or a pipe (an output
/// sent to `/dev/null`, say) would put a file in its place, so that is
/// refused.
pub fn write_with(
    path: &Path,
    fill: impl FnOnce(File, &Path) -> Result<File, SimError>,
) -> Result<(), SimError> {
    if let Ok(m) = fs::symlink_metadata(path)
        && !m.file_type().is_file()
    {
        return Err(SimError::Output {
            path: path.to_path_buf(),
            message: "is not an ordinary file (a folder, a link, a device or a pipe), which a write would \
                      replace: give the name of a new or ordinary file"
                .into(),
        });
    }
    let tmp = temporary(path);
    let result = (|| {
        let file = File::create(&tmp).map_err(|e| SimError::io(&tmp, e))?;
        let file = fill(file, &tmp)?;
        crate::fault::point("write", || tmp.display().to_string());
        file.sync_all().map_err(|e| SimError::io(&tmp, e))?;
        drop(file);
        fs::rename(&tmp, path).map_err(|e| SimError::io(path, e))
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// Write `bytes` to `path` atomically (see [`write_with`]).
pub fn write(path: &Path, bytes: &[u8]) -> Result<(), SimError> {
    write_with(path, |mut f, tmp| {
        f.write_all(bytes).map_err(|e| SimError::io(tmp, e))?;
        Ok(f)
    })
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

    #[test]
    fn a_failed_write_leaves_the_old_file_and_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.txt");
        write(&path, b"first").unwrap();
        let e = write_with(&path, |_, tmp| {
            Err(SimError::io(tmp, std::io::Error::other("disk full")))
        })
        .unwrap_err();
        assert!(e.to_string().contains("disk full"), "{e}");
        assert_eq!(fs::read(&path).unwrap(), b"first");
        assert!(!temporary(&path).exists());
        write(&path, b"second").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"second");
    }
}
