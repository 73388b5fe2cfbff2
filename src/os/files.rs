//! Reading the files a scene is made of, from disk or from copies held in memory.
//!
//! Under MPI, rank 0 reads the scene's files once and broadcasts them; the other ranks install
//! the copies here ([`Overlay::install`]) before they load the scene, so 4096 ranks do not
//! read a parallel filesystem 4096 times. Every reader of scene files (the scene and camera
//! parser, OBJ, MTL, PLY, glTF and its buffers, images, environment maps, and the hashes that
//! check them) goes through [`read`], [`open`], [`read_to_string`] or [`canonical`], which
//! take a path's in-memory copy when one is installed and the disk otherwise.
//!
//! Paths are compared as given: a worker resolves a scene's relative paths exactly as rank 0
//! did (the same code on the same strings), so the keys match without touching the disk.
//!
//! A TCP worker that fetched files from its server keeps them in its cache folder, named by
//! their hashes, and serves them under the paths the scene names with a [`Redirect`]: a path
//! read from another file on disk, so a large mesh is never held twice in memory. Those paths
//! are compared once made lexically normal ([`normal`]), since a worker without the scene's
//! folders cannot resolve a scene's `../cameras/x.toml` on disk.
use std::collections::HashMap;
use std::io::{self, BufRead, Cursor, Read, Seek};
use std::path::{Path, PathBuf};
use std::sync::{Arc, LazyLock, Mutex, PoisonError};

type Copies = HashMap<PathBuf, Arc<[u8]>>;

static COPIES: LazyLock<Mutex<Copies>> = LazyLock::new(|| Mutex::new(HashMap::new()));

static REDIRECTS: LazyLock<Mutex<HashMap<PathBuf, PathBuf>>> =
    LazyLock::new(|| Mutex::new(HashMap::new()));

fn copy_of(path: &Path) -> Option<Arc<[u8]>> {
    let copies = COPIES.lock().unwrap_or_else(PoisonError::into_inner);
    copies.get(path).cloned()
}

/// The file that serves `path`, when a [`Redirect`] covers it.
fn target_of(path: &Path) -> Option<PathBuf> {
    let redirects = REDIRECTS.lock().unwrap_or_else(PoisonError::into_inner);
    if redirects.is_empty() {
        return None;
    }
    redirects.get(&normal(path)).cloned()
}

/// `path` made lexically normal: `.` components dropped, and each `..` removing the component
/// before it (at the root, or at the start of a relative path, it is kept). No disk access.
pub fn normal(path: &Path) -> PathBuf {
    use std::path::Component;
    let mut out = PathBuf::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                let last = out.components().next_back();
                match last {
                    Some(Component::Normal(_)) => {
                        out.pop();
                    }
                    Some(Component::RootDir | Component::Prefix(_)) => {}
                    _ => out.push(".."),
                }
            }
            c => out.push(c),
        }
    }
    out
}

/// The normal form of `path` when a [`Redirect`] serves it: how the file is named (for
/// [`crate::os::Root::check`], which then needs no disk access).
pub fn redirected(path: &Path) -> Option<PathBuf> {
    target_of(path).map(|_| normal(path))
}

/// Files served from other files on disk, installed for as long as the value lives.
pub struct Redirect {
    paths: Vec<PathBuf>,
}

impl Redirect {
    /// Serves each `(path, file)`: reading `path` (in its normal form, see [`normal`]) reads
    /// `file`, until the returned value is dropped.
    pub fn install(files: Vec<(PathBuf, PathBuf)>) -> Redirect {
        let mut redirects = REDIRECTS.lock().unwrap_or_else(PoisonError::into_inner);
        let mut paths = Vec::with_capacity(files.len());
        for (path, file) in files {
            let path = normal(&path);
            redirects.insert(path.clone(), file);
            paths.push(path);
        }
        Redirect { paths }
    }
}

impl Drop for Redirect {
    fn drop(&mut self) {
        let mut redirects = REDIRECTS.lock().unwrap_or_else(PoisonError::into_inner);
        for p in &self.paths {
            redirects.remove(p);
        }
    }
}

/// Where `path` is read from on disk: the file a [`Redirect`] names, or `path` itself.
fn on_disk(path: &Path) -> std::borrow::Cow<'_, Path> {
    match target_of(path) {
        Some(t) => t.into(),
        None => path.into(),
    }
}

/// In-memory copies of files, installed for as long as the value lives.
pub struct Overlay {
    paths: Vec<PathBuf>,
}

impl Overlay {
    /// Serves `files` (path, contents) from memory until the returned value is dropped.
    pub fn install(files: Vec<(PathBuf, Vec<u8>)>) -> Overlay {
        let mut copies = COPIES.lock().unwrap_or_else(PoisonError::into_inner);
        let mut paths = Vec::with_capacity(files.len());
        for (path, bytes) in files {
            copies.insert(path.clone(), bytes.into());
            paths.push(path);
        }
        Overlay { paths }
    }
}

impl Drop for Overlay {
    fn drop(&mut self) {
        let mut copies = COPIES.lock().unwrap_or_else(PoisonError::into_inner);
        for p in &self.paths {
            copies.remove(p);
        }
    }
}

/// A file's contents.
pub enum Data {
    Disk(Vec<u8>),
    Memory(Arc<[u8]>),
}

impl std::ops::Deref for Data {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        match self {
            Data::Disk(v) => v,
            Data::Memory(a) => a,
        }
    }
}

impl Data {
    /// The contents as an owned vector (a copy only for an in-memory file).
    pub fn into_vec(self) -> Vec<u8> {
        match self {
            Data::Disk(v) => v,
            Data::Memory(a) => a.to_vec(),
        }
    }
}

/// The whole file.
pub fn read(path: &Path) -> io::Result<Data> {
    match copy_of(path) {
        Some(a) => Ok(Data::Memory(a)),
        None => std::fs::read(on_disk(path)).map(Data::Disk),
    }
}

/// The whole file as UTF-8 text.
pub fn read_to_string(path: &Path) -> io::Result<String> {
    match copy_of(path) {
        Some(a) => {
            String::from_utf8(a.to_vec()).map_err(|e| io::Error::new(io::ErrorKind::InvalidData, e))
        }
        None => std::fs::read_to_string(on_disk(path)),
    }
}

/// A buffered, seekable reader of the file, and its length in bytes.
pub fn open(path: &Path) -> io::Result<(Reader, u64)> {
    match copy_of(path) {
        Some(a) => {
            let len = a.len() as u64;
            Ok((Reader::Memory(Cursor::new(a)), len))
        }
        None => {
            let f = std::fs::File::open(on_disk(path))?;
            let len = f.metadata()?.len();
            Ok((Reader::Disk(io::BufReader::new(f)), len))
        }
    }
}

/// The path that names the file uniquely (to share one decoded copy between uses): the path
/// itself for an in-memory copy, its normal form for a redirected one, else the canonical
/// path on disk.
pub fn canonical(path: &Path) -> io::Result<PathBuf> {
    if copy_of(path).is_some() {
        return Ok(path.to_path_buf());
    }
    match redirected(path) {
        Some(p) => Ok(p),
        None => path.canonicalize(),
    }
}

/// What [`open`] gives: a file on disk or a copy in memory.
pub enum Reader {
    Disk(io::BufReader<std::fs::File>),
    Memory(Cursor<Arc<[u8]>>),
}

impl Read for Reader {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        match self {
            Reader::Disk(r) => r.read(buf),
            Reader::Memory(r) => r.read(buf),
        }
    }
}

impl BufRead for Reader {
    fn fill_buf(&mut self) -> io::Result<&[u8]> {
        match self {
            Reader::Disk(r) => r.fill_buf(),
            Reader::Memory(r) => r.fill_buf(),
        }
    }
    fn consume(&mut self, n: usize) {
        match self {
            Reader::Disk(r) => r.consume(n),
            Reader::Memory(r) => r.consume(n),
        }
    }
}

impl Seek for Reader {
    fn seek(&mut self, pos: io::SeekFrom) -> io::Result<u64> {
        match self {
            Reader::Disk(r) => r.seek(pos),
            Reader::Memory(r) => r.seek(pos),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_installed_copy_is_read_in_place_of_the_disk_until_dropped() {
        let dir = super::super::temp_dir("overlay");
        let on_disk = dir.join("a.txt");
        std::fs::write(&on_disk, b"disk").unwrap();
        let nowhere = dir.join("missing/b.txt");
        {
            let _o = Overlay::install(vec![
                (on_disk.clone(), b"memory".to_vec()),
                (nowhere.clone(), b"only here".to_vec()),
            ]);
            assert_eq!(&*read(&on_disk).unwrap(), b"memory");
            assert_eq!(read_to_string(&nowhere).unwrap(), "only here");
            let (mut r, len) = open(&nowhere).unwrap();
            let mut s = String::new();
            r.read_to_string(&mut s).unwrap();
            assert_eq!((s.as_str(), len), ("only here", 9));
            assert_eq!(canonical(&nowhere).unwrap(), nowhere);
        }
        assert_eq!(&*read(&on_disk).unwrap(), b"disk");
        assert!(read(&nowhere).is_err());
        assert!(canonical(&nowhere).is_err());
    }

    #[test]
    fn normal_forms_are_lexical() {
        for (p, want) in [
            ("/a/b/../c/./d", "/a/c/d"),
            ("/a/../../b", "/b"),
            ("a/./b/..", "a"),
            ("../a/../../b", "../../b"),
            ("./", ""),
        ] {
            assert_eq!(normal(Path::new(p)), Path::new(want), "{p}");
        }
    }

    #[test]
    fn a_redirected_path_reads_its_file_under_any_spelling_until_dropped() {
        let dir = super::super::temp_dir("redirect");
        let cached = dir.join("0123abcd");
        std::fs::write(&cached, b"cached bytes").unwrap();
        let served = dir.join("root/scenes/x.obj");
        let spelled = dir.join("root/cameras/../scenes/./x.obj");
        {
            let _r = Redirect::install(vec![(served.clone(), cached.clone())]);
            assert_eq!(&*read(&spelled).unwrap(), b"cached bytes");
            assert_eq!(read_to_string(&served).unwrap(), "cached bytes");
            let (mut r, len) = open(&spelled).unwrap();
            let mut s = String::new();
            r.read_to_string(&mut s).unwrap();
            assert_eq!((s.as_str(), len), ("cached bytes", 12));
            assert_eq!(canonical(&spelled).unwrap(), served);
            assert_eq!(redirected(&spelled), Some(served.clone()));
            assert!(read(&dir.join("root/scenes/y.obj")).is_err());
        }
        assert!(read(&served).is_err());
        assert_eq!(redirected(&served), None);
    }
}
