//! A TCP worker's cache of the scene files its servers sent: one file per content, named by
//! the lowercase hex of its SHA-256, so a later render of the same scene (or of another that
//! shares a mesh) fetches nothing.
//!
//! Entries are only ever named by their hash, never by a path from the wire, so a server
//! cannot make a worker write anywhere but in this folder. Each is written atomically (a
//! temporary file, fsynced and renamed: [`crate::os::atomic`]) after its hash was checked, so
//! a crash leaves no half-written entry, and workers on one machine may share the folder.
//! Entries are checked again when used: a damaged one is removed and fetched again.
//!
//! The folder holds at most its limit (`distray work --cache-limit`): storing a file removes
//! the least recently used entries that the current render does not need, and a file that
//! cannot fit even so is refused. A hostile server can thus fill the folder to its limit and
//! no further.
use super::hash::hash_file;
use std::fs::{self, File};
use std::path::{Path, PathBuf};
use std::time::SystemTime;

/// The default limit of a cache folder (`--cache-limit`): 16 GiB.
pub const DEFAULT_LIMIT: u64 = 16 << 30;

/// A cache folder and its limit in bytes. Nothing is created before the first entry.
#[derive(Clone, Debug)]
pub struct Cache {
    dir: PathBuf,
    limit: u64,
}

/// What the cache holds for a hash.
#[derive(Debug, PartialEq, Eq)]
pub enum Lookup {
    /// An entry with exactly those bytes.
    Hit(PathBuf),
    Miss,
    /// An entry whose bytes have another hash (damaged on disk): removed.
    Damaged(PathBuf),
}

impl Cache {
    pub fn new(dir: PathBuf, limit: u64) -> Cache {
        Cache { dir, limit }
    }

    /// The default folder: `$XDG_CACHE_HOME/distray`, else `$HOME/.cache/distray`, else
    /// (neither set, or not absolute) `.distray-cache` in the working directory.
    pub fn default_dir() -> PathBuf {
        default_dir_from(std::env::var_os("XDG_CACHE_HOME"), std::env::var_os("HOME"))
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    pub fn limit(&self) -> u64 {
        self.limit
    }

    /// Where the entry of a content with this hash lives.
    pub fn entry(&self, sha256: &[u8; 32]) -> PathBuf {
        self.dir.join(hex(sha256))
    }

    /// The entry for `sha256`, checked by hashing it; a damaged entry is removed. A hit is
    /// marked as just used.
    pub fn lookup(&self, sha256: &[u8; 32]) -> Result<Lookup, String> {
        let entry = self.entry(sha256);
        match fs::symlink_metadata(&entry) {
            Ok(m) if m.is_file() => {}
            Ok(_) => return Err(format!("{}: not a file", entry.display())),
            Err(_) => return Ok(Lookup::Miss),
        }
        let here = hash_file(&entry).map_err(|e| format!("{}: {e}", entry.display()))?;
        if here != *sha256 {
            fs::remove_file(&entry)
                .map_err(|e| format!("{}: cannot remove a damaged entry: {e}", entry.display()))?;
            return Ok(Lookup::Damaged(entry));
        }
        touch(&entry);
        Ok(Lookup::Hit(entry))
    }

    /// Makes room for a file of `bytes` (named `what` in errors): removes least recently used
    /// entries whose hashes are not in `keep` until the folder and the file fit in the limit.
    pub fn make_room(&self, bytes: u64, what: &str, keep: &[[u8; 32]]) -> Result<(), String> {
        let over = |used: u64| used.saturating_add(bytes) > self.limit;
        let too_big = |used: u64| {
            format!(
                "{what}: {bytes} bytes would take the cache folder {} over its limit of {} bytes \
                 (--cache-limit); {used} bytes of it are files this render uses",
                self.dir.display(),
                self.limit
            )
        };
        let mut entries = self.entries();
        let mut used: u64 = entries.iter().map(|e| e.bytes).sum();
        if !over(used) {
            return Ok(());
        }
        let keep: std::collections::HashSet<String> = keep.iter().map(hex).collect();
        entries.retain(|e| !keep.contains(&e.name));
        entries.sort_by_key(|e| e.used);
        for e in entries {
            if !over(used) {
                break;
            }
            let path = self.dir.join(&e.name);
            if fs::remove_file(&path).is_ok() {
                used = used.saturating_sub(e.bytes);
            }
        }
        if over(used) {
            return Err(too_big(used));
        }
        Ok(())
    }

    /// Stores the entry for `sha256`: `write` fills a temporary file in the folder (created
    /// if need be, private to the user), which then replaces the entry atomically. On any
    /// error nothing is left behind, and the error is `write`'s own when it failed.
    pub fn store(
        &self,
        sha256: &[u8; 32],
        write: impl FnOnce(&mut File) -> Result<(), String>,
    ) -> Result<PathBuf, String> {
        create_private_dir(&self.dir).map_err(|e| {
            format!(
                "{}: cannot create the cache folder: {e}",
                self.dir.display()
            )
        })?;
        let entry = self.entry(sha256);
        let mut failed = None;
        crate::os::atomic::write_atomically_with(&entry, |f| {
            write(f).map_err(|e| {
                failed = Some(e);
                std::io::Error::other("the file's writer failed")
            })
        })
        .map_err(|e| match failed.take() {
            Some(why) => why,
            None => format!("{}: {e}", entry.display()),
        })?;
        Ok(entry)
    }

    /// The folder's entries (files named by a hash), with their sizes and last use.
    fn entries(&self) -> Vec<Entry> {
        let Ok(dir) = fs::read_dir(&self.dir) else {
            return Vec::new();
        };
        dir.filter_map(|e| {
            let e = e.ok()?;
            let name = e.file_name().into_string().ok()?;
            let m = e.metadata().ok()?;
            let hashed = name.len() == 64 && name.bytes().all(|b| b.is_ascii_hexdigit());
            (hashed && m.is_file()).then(|| Entry {
                name,
                bytes: m.len(),
                used: m.modified().unwrap_or(SystemTime::UNIX_EPOCH),
            })
        })
        .collect()
    }
}

/// [`Cache::default_dir`] from the values of `XDG_CACHE_HOME` and `HOME`.
fn default_dir_from(xdg: Option<std::ffi::OsString>, home: Option<std::ffi::OsString>) -> PathBuf {
    let absolute = |v: Option<std::ffi::OsString>| v.map(PathBuf::from).filter(|p| p.is_absolute());
    if let Some(x) = absolute(xdg) {
        return x.join("distray");
    }
    if let Some(h) = absolute(home) {
        return h.join(".cache").join("distray");
    }
    PathBuf::from(".distray-cache")
}

struct Entry {
    name: String,
    bytes: u64,
    used: SystemTime,
}

/// The lowercase hex of a digest: an entry's name.
pub fn hex(d: &[u8; 32]) -> String {
    d.iter().map(|b| format!("{b:02x}")).collect()
}

/// Marks an entry as just used (its modification time), for the least-recently-used order;
/// best effort.
fn touch(path: &Path) {
    if let Ok(f) = File::options().append(true).open(path) {
        let _ = f.set_modified(SystemTime::now());
    }
}

/// Creates `dir` and its missing parents, readable by the user only (on Unix).
fn create_private_dir(dir: &Path) -> std::io::Result<()> {
    let mut b = fs::DirBuilder::new();
    b.recursive(true);
    #[cfg(unix)]
    std::os::unix::fs::DirBuilderExt::mode(&mut b, 0o700);
    b.create(dir)
}

#[cfg(test)]
mod tests {
    use super::*;
    use sha2::{Digest, Sha256};
    use std::io::Write;

    fn sha(b: &[u8]) -> [u8; 32] {
        Sha256::digest(b).into()
    }

    fn put(c: &Cache, bytes: &[u8]) -> PathBuf {
        c.store(&sha(bytes), |f| {
            f.write_all(bytes).map_err(|e| e.to_string())
        })
        .unwrap()
    }

    #[test]
    fn entries_are_found_by_hash_and_damaged_ones_removed() {
        let dir = crate::os::temp_dir("cache").join("sub/cache");
        let c = Cache::new(dir.clone(), 1 << 20);
        assert_eq!(c.lookup(&sha(b"mesh")).unwrap(), Lookup::Miss);
        assert!(!dir.exists(), "looking up created the folder");
        let p = put(&c, b"mesh");
        assert_eq!(p, dir.join(hex(&sha(b"mesh"))));
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = fs::metadata(&dir).unwrap().permissions().mode();
            assert_eq!(mode & 0o777, 0o700, "{mode:o}");
        }
        assert_eq!(c.lookup(&sha(b"mesh")).unwrap(), Lookup::Hit(p.clone()));
        fs::write(&p, b"mesh, damaged").unwrap();
        assert_eq!(c.lookup(&sha(b"mesh")).unwrap(), Lookup::Damaged(p.clone()));
        assert!(!p.exists());
        // A writer's error is the store's, and nothing is left in the folder.
        let e = c
            .store(&sha(b"x"), |f| {
                f.write_all(b"half").unwrap();
                Err("the server went away".into())
            })
            .unwrap_err();
        assert_eq!(e, "the server went away");
        assert_eq!(fs::read_dir(&dir).unwrap().count(), 0);
    }

    #[test]
    fn room_is_made_from_the_least_recently_used_entries_not_needed() {
        let dir = crate::os::temp_dir("cache-room");
        let c = Cache::new(dir.clone(), 30);
        let old = put(&c, b"0123456789");
        let t = SystemTime::now() - std::time::Duration::from_secs(3600);
        File::options()
            .append(true)
            .open(&old)
            .unwrap()
            .set_modified(t)
            .unwrap();
        let kept = put(&c, b"abcdefghij");
        File::options()
            .append(true)
            .open(&kept)
            .unwrap()
            .set_modified(t - std::time::Duration::from_secs(60))
            .unwrap();
        let recent = put(&c, b"ABCDEFGHIJ");
        // 30 of 30 bytes used: 10 more evict the oldest entry not kept.
        c.make_room(10, "`new.obj`", &[sha(b"abcdefghij")]).unwrap();
        assert!(!old.exists() && kept.exists() && recent.exists());
        // A file that fits only by evicting what this render needs is refused.
        let e = c
            .make_room(25, "`big.ply`", &[sha(b"abcdefghij"), sha(b"ABCDEFGHIJ")])
            .unwrap_err();
        assert!(
            e.contains("`big.ply`: 25 bytes") && e.contains("limit of 30 bytes"),
            "{e}"
        );
        assert!(kept.exists() && recent.exists());
        // Files that are not entries are neither counted nor removed.
        fs::write(dir.join("notes.txt"), [0u8; 100]).unwrap();
        c.make_room(10, "`x`", &[]).unwrap();
        assert!(dir.join("notes.txt").exists());
    }

    #[test]
    fn the_default_folder_follows_xdg_then_home() {
        let v = |s: &str| Some(std::ffi::OsString::from(s));
        let d = default_dir_from;
        assert_eq!(
            d(v("/x/cache"), v("/home/u")),
            Path::new("/x/cache/distray")
        );
        assert_eq!(d(None, v("/home/u")), Path::new("/home/u/.cache/distray"));
        // A relative or empty XDG_CACHE_HOME is ignored, as the XDG specification says.
        assert_eq!(
            d(v("rel"), v("/home/u")),
            Path::new("/home/u/.cache/distray")
        );
        assert_eq!(d(v(""), None), Path::new(".distray-cache"));
        assert_eq!(d(None, None), Path::new(".distray-cache"));
    }
}
