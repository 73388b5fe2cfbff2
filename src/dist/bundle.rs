//! The scene's files in one buffer, as rank 0 broadcasts them to every MPI rank.
//!
//! Layout (little-endian): the file count (u32), then per file its path's length (u32), the
//! path (UTF-8), its length (u64) and its bytes. A worker checks every file's SHA-256 against
//! `Load` as for files on disk, so a damaged bundle is refused like a differing file.
use std::path::PathBuf;

/// The files `load` lists, read from disk under the paths it gives them.
pub fn read_files(load: &super::Load) -> Result<Vec<u8>, String> {
    let files = load
        .files
        .iter()
        .map(|f| {
            std::fs::read(&f.path)
                .map(|b| (f.path.clone(), b))
                .map_err(|e| format!("{}: {e}", f.path))
        })
        .collect::<Result<Vec<_>, String>>()?;
    Ok(encode(&files))
}

/// Encodes `(path, contents)` pairs.
pub fn encode(files: &[(String, Vec<u8>)]) -> Vec<u8> {
    let size: usize = files.iter().map(|(p, b)| 12 + p.len() + b.len()).sum();
    let mut out = Vec::with_capacity(4 + size);
    out.extend((files.len() as u32).to_le_bytes());
    for (path, bytes) in files {
        out.extend((path.len() as u32).to_le_bytes());
        out.extend(path.as_bytes());
        out.extend((bytes.len() as u64).to_le_bytes());
        out.extend(bytes);
    }
    out
}

/// Decodes what [`encode`] made; an error names what is wrong.
pub fn decode(mut buf: &[u8]) -> Result<Vec<(PathBuf, Vec<u8>)>, String> {
    fn take<'a>(buf: &mut &'a [u8], n: usize, what: &str) -> Result<&'a [u8], String> {
        if buf.len() < n {
            return Err(format!("the file bundle ends inside {what}"));
        }
        let (head, rest) = buf.split_at(n);
        *buf = rest;
        Ok(head)
    }
    let word = |buf: &mut &[u8], what: &str| -> Result<u64, String> {
        let b = take(buf, 4, what)?;
        Ok(u32::from_le_bytes(b.try_into().expect("4 bytes")) as u64)
    };
    let count = word(&mut buf, "its file count")?;
    let mut files = Vec::new();
    for i in 0..count {
        let n = word(&mut buf, "a path's length")? as usize;
        let path = std::str::from_utf8(take(&mut buf, n, "a path")?)
            .map_err(|_| format!("the file bundle's path {i} is not UTF-8"))?;
        let len = take(&mut buf, 8, "a file's length")?;
        let len = u64::from_le_bytes(len.try_into().expect("8 bytes"));
        let len = usize::try_from(len).map_err(|_| format!("{path}: too long"))?;
        let bytes = take(&mut buf, len, path)?;
        files.push((PathBuf::from(path), bytes.to_vec()));
    }
    if !buf.is_empty() {
        return Err(format!(
            "the file bundle has {} bytes after its files",
            buf.len()
        ));
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn files_survive_the_round_trip_and_damage_is_an_error() {
        let files = vec![
            ("scenes/a.toml".to_string(), b"x = 1".to_vec()),
            ("scenes/empty.obj".to_string(), vec![]),
        ];
        let buf = encode(&files);
        let back = decode(&buf).unwrap();
        assert_eq!(back.len(), 2);
        assert_eq!(back[0], (PathBuf::from("scenes/a.toml"), b"x = 1".to_vec()));
        assert_eq!(back[1], (PathBuf::from("scenes/empty.obj"), vec![]));
        assert!(decode(&encode(&[])).unwrap().is_empty());
        for cut in 0..buf.len() {
            assert!(decode(&buf[..cut]).is_err(), "cut at {cut}");
        }
        let mut extra = buf.clone();
        extra.push(0);
        assert!(decode(&extra).unwrap_err().contains("after its files"));
    }
}
