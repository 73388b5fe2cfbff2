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
use std::collections::HashMap;
use std::io::{self, BufRead, Cursor, Read, Seek};
use std::path::{Path, PathBuf};
use std::sync::{Arc, LazyLock, Mutex, PoisonError};

type Copies = HashMap<PathBuf, Arc<[u8]>>;

static COPIES: LazyLock<Mutex<Copies>> = LazyLock::new(|| Mutex::new(HashMap::new()));

fn copy_of(path: &Path) -> Option<Arc<[u8]>> {
    let copies = COPIES.lock().unwrap_or_else(PoisonError::into_inner);
    copies.get(path).cloned()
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
        None => std::fs::read(path).map(Data::Disk),
    }
}

/// The whole file as UTF-8 text.
pub fn read_to_string(path: &Path) -> io::Result<String> {
    match copy_of(path) {
        Some(a) => {
            String::from_utf8(a.to_vec()).map_err(|e| io::Error::new(io::ErrorKind::InvalidData, e))
        }
        None => std::fs::read_to_string(path),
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
            let f = std::fs::File::open(path)?;
            let len = f.metadata()?.len();
            Ok((Reader::Disk(io::BufReader::new(f)), len))
        }
    }
}

/// The path that names the file uniquely (to share one decoded copy between uses): the path
/// itself for an in-memory copy, else the canonical path on disk.
pub fn canonical(path: &Path) -> io::Result<PathBuf> {
    match copy_of(path) {
        Some(_) => Ok(path.to_path_buf()),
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
}
