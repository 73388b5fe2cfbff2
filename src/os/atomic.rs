//! Atomic file writes: a file is either its old self or wholly the new bytes, even across a
//! crash or a power loss.
use std::ffi::OsString;
use std::fs::{self, File, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Counter that keeps temporary names unique between threads of one process.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Writes `bytes` to `path` via a temporary file in the same folder and a rename.
///
/// The temporary file, `.<file name>.<pid>.<counter>.tmp` beside `path`, is created
/// exclusively (never clobbering anything), written and fsynced, then renamed over `path`,
/// and the folder is fsynced (best effort) so that the rename itself survives a power loss.
/// The temporary file is removed again if any step fails; only a crash mid-write can leave
/// one behind. Callers name `path` in their errors.
///
/// # Errors
/// `path` has no file name, or creating, writing, syncing or renaming fails.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> io::Result<()> {
    write_atomically_with(path, |f| f.write_all(bytes))
}

/// As [`write_atomically`], the contents written by `write` to the (empty) temporary file,
/// which it may seek in; the file is fsynced and renamed once `write` returns `Ok`.
pub fn write_atomically_with(
    path: &Path,
    write: impl FnOnce(&mut File) -> io::Result<()>,
) -> io::Result<()> {
    let file_name = path
        .file_name()
        .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "the path has no file name"))?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let (tmp_path, mut file) = create_temp(dir, file_name)?;
    let result = write(&mut file)
        .and_then(|()| file.sync_all())
        .and_then(|()| {
            drop(file);
            fs::rename(&tmp_path, path)
        });
    if let Err(e) = result {
        // Best effort: the temporary file must not outlive a failed write.
        let _ = fs::remove_file(&tmp_path);
        return Err(e);
    }
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

/// A new temporary file beside `file_name` in `dir`; retries on the (unlikely) collision
/// with a leftover.
fn create_temp(dir: &Path, file_name: &std::ffi::OsStr) -> io::Result<(PathBuf, File)> {
    let mut attempt = 0;
    loop {
        let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
        let mut name = OsString::from(".");
        name.push(file_name);
        name.push(format!(".{}.{}.tmp", std::process::id(), n));
        let candidate = dir.join(name);
        match OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&candidate)
        {
            Ok(f) => return Ok((candidate, f)),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists && attempt < 16 => attempt += 1,
            Err(e) => return Err(e),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::os::temp_dir;

    fn names(dir: &Path) -> Vec<OsString> {
        let mut names: Vec<_> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn atomic_write_replaces_and_leaves_no_temp_files() {
        let dir = temp_dir("atomic");
        let path = dir.join("f.bin");
        write_atomically(&path, b"first").unwrap();
        write_atomically(&path, b"second").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"second");
        assert_eq!(names(&dir), vec![OsString::from("f.bin")]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn failed_rename_cleans_up_the_temp_file() {
        // The destination is a non-empty directory: the rename fails after the temporary
        // file was written, and the temporary file must be gone afterwards.
        let dir = temp_dir("rename-fail");
        let target = dir.join("taken.png");
        fs::create_dir(&target).unwrap();
        fs::write(target.join("keep"), b"x").unwrap();
        assert!(write_atomically(&target, b"data").is_err());
        assert_eq!(names(&dir), vec![OsString::from("taken.png")]);
        assert!(write_atomically(Path::new("/"), b"data").is_err());
        fs::remove_dir_all(&dir).unwrap();
    }
}
