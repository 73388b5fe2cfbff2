//! Content hashes of the files a render depends on: the server sends them in `Load`, and a
//! worker whose copy of any file differs refuses to render, naming the file.
use super::protocol::FileHash;
use sha2::{Digest, Sha256};
use std::io::Read;
use std::path::Path;

/// SHA-256 of a file's contents.
pub fn hash_file(path: &Path) -> std::io::Result<[u8; 32]> {
    let (mut f, _) = crate::os::files::open(path)?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = f.read(&mut buf)?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Ok(h.finalize().into())
}

/// A path as `Load` carries it: relative to the working directory when it lies inside it.
pub fn wire_path(path: &Path) -> String {
    let rel = std::env::current_dir()
        .ok()
        .and_then(|cwd| path.strip_prefix(&cwd).ok().map(Path::to_path_buf))
        .unwrap_or_else(|| path.to_path_buf());
    rel.to_string_lossy().into_owned()
}

/// Hashes every file, each listed once, in order.
pub fn hash_files<'a>(paths: impl IntoIterator<Item = &'a Path>) -> Result<Vec<FileHash>, String> {
    hash_files_named(paths, |p| Ok(wire_path(p)))
}

/// As [`hash_files`], each named on the wire by `name`.
pub fn hash_files_named<'a>(
    paths: impl IntoIterator<Item = &'a Path>,
    name: impl Fn(&Path) -> Result<String, String>,
) -> Result<Vec<FileHash>, String> {
    let mut out: Vec<FileHash> = Vec::new();
    for p in paths {
        let path = name(p)?;
        if out.iter().any(|f| f.path == path) {
            continue;
        }
        let sha256 = hash_file(p).map_err(|e| format!("{}: cannot read: {e}", p.display()))?;
        out.push(FileHash { path, sha256 });
    }
    Ok(out)
}

/// The first 8 bytes of a digest in hex, for messages.
pub fn short_hex(d: &[u8; 32]) -> String {
    d[..8].iter().map(|b| format!("{b:02x}")).collect()
}

/// Checks this machine's copies against the server's hashes; the error names the first file
/// that is missing or differs.
pub fn verify(files: &[FileHash]) -> Result<(), String> {
    for f in files {
        let here = hash_file(Path::new(&f.path))
            .map_err(|e| format!("`{}`: cannot read this worker's copy: {e}", f.path))?;
        if here != f.sha256 {
            return Err(format!(
                "`{}` differs from the server's copy (sha256 {}… on the worker, {}… on the server)",
                f.path,
                short_hex(&here),
                short_hex(&f.sha256)
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_changed_file_is_named() {
        let dir = std::env::temp_dir().join(format!("distray-hash-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("a.toml");
        std::fs::write(&p, "x = 1\n").unwrap();
        let files = hash_files([p.as_path(), p.as_path()]).unwrap();
        assert_eq!(files.len(), 1);
        verify(&files).unwrap();
        std::fs::write(&p, "x = 2\n").unwrap();
        let e = verify(&files).unwrap_err();
        assert!(e.contains("a.toml") && e.contains("differs"), "{e}");
        std::fs::remove_file(&p).unwrap();
        let e = verify(&files).unwrap_err();
        assert!(e.contains("cannot read"), "{e}");
        // The well-known digest of the empty string.
        std::fs::write(&p, "").unwrap();
        assert_eq!(short_hex(&hash_file(&p).unwrap()), "e3b0c44298fc1c14");
    }
}
