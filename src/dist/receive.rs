//! A worker's check of the chunks a server sends for the files it fetched, before a byte of
//! them is stored.
//!
//! The worker asked for some files of `Load` by index; each must come whole, in the order
//! asked, its chunks in order and no larger than asked, never past the size announced in its
//! first chunk nor past what the worker may store in all (its cache limit), and the bytes must
//! have the hash that `Load` announced. Anything else is an error naming the file, and the
//! fetch stops there. Pure bookkeeping and hashing: no I/O, so hostile input is tested (and
//! fuzzed) without a server.
use super::hash::short_hex;
use super::protocol::FileChunk;
use sha2::{Digest, Sha256};

/// A file the worker asked for.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Wanted {
    /// Its index in `Load::files`.
    pub index: u32,
    /// Its path on the wire, for messages.
    pub path: String,
    pub sha256: [u8; 32],
}

/// The chunks received so far.
pub struct Receiving {
    wanted: Vec<Wanted>,
    /// The file whose chunks come now, as an index into `wanted`.
    next: usize,
    current: Option<Current>,
    max_chunk: u32,
    /// Bytes the server may still send, over every file.
    budget: u64,
    received: u64,
    chunks: u64,
}

struct Current {
    total: u64,
    got: u64,
    hasher: Sha256,
}

/// What a chunk was, once accepted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Taken {
    /// The file's size, as its first chunk announced it.
    pub total: u64,
    /// It is the file's first chunk.
    pub first: bool,
    /// It is the file's last chunk, and the file's bytes have the hash `Load` announced.
    pub last: bool,
}

impl Receiving {
    /// Expecting the files `wanted` in that order, in chunks of at most `max_chunk` bytes,
    /// `budget` bytes in all.
    pub fn new(wanted: Vec<Wanted>, max_chunk: u32, budget: u64) -> Self {
        Receiving {
            wanted,
            next: 0,
            current: None,
            max_chunk,
            budget,
            received: 0,
            chunks: 0,
        }
    }

    /// The file whose chunks come now; `None` once every file was received.
    pub fn next_file(&self) -> Option<&Wanted> {
        self.wanted.get(self.next)
    }

    /// Bytes and chunks accepted so far.
    pub fn received(&self) -> (u64, u64) {
        (self.received, self.chunks)
    }

    /// Checks one chunk against what was asked and what came before.
    pub fn on_chunk(&mut self, c: &FileChunk) -> Result<Taken, String> {
        let Some(w) = self.wanted.get(self.next) else {
            return Err(format!(
                "a chunk of file #{} after every file asked for had come",
                c.index
            ));
        };
        let name = format!("`{}`", w.path);
        if c.index != w.index {
            return Err(match self.wanted.iter().find(|x| x.index == c.index) {
                Some(x) => format!(
                    "a chunk of `{}` (file #{}) while {name} (file #{}) was still coming",
                    x.path, x.index, w.index
                ),
                None => format!(
                    "a chunk of file #{}, which this worker did not ask for (it waits for {name}, file #{})",
                    c.index, w.index
                ),
            });
        }
        let len = c.bytes.len() as u64;
        if len > self.max_chunk as u64 {
            return Err(format!(
                "{name}: a chunk of {len} bytes, more than the {} asked for",
                self.max_chunk
            ));
        }
        let first = self.current.is_none();
        let cur = match &mut self.current {
            Some(cur) => {
                if c.total != cur.total {
                    return Err(format!(
                        "{name}: its size changed from {} to {} bytes between chunks",
                        cur.total, c.total
                    ));
                }
                if c.offset != cur.got {
                    return Err(format!(
                        "{name}: a chunk at byte {}, where byte {} was next",
                        c.offset, cur.got
                    ));
                }
                cur
            }
            None => {
                if c.offset != 0 {
                    return Err(format!(
                        "{name}: its first chunk starts at byte {}, not 0",
                        c.offset
                    ));
                }
                if c.total > self.budget {
                    return Err(format!(
                        "{name}: {} bytes, more than the {} this worker may still store (--cache-limit)",
                        c.total, self.budget
                    ));
                }
                self.current.insert(Current {
                    total: c.total,
                    got: 0,
                    hasher: Sha256::new(),
                })
            }
        };
        let end = c.offset.saturating_add(len);
        if end > cur.total {
            return Err(format!(
                "{name}: a chunk of {len} bytes at byte {} runs past the file's {} bytes",
                c.offset, cur.total
            ));
        }
        if len == 0 && cur.total != 0 {
            return Err(format!("{name}: an empty chunk at byte {}", c.offset));
        }
        cur.hasher.update(&c.bytes);
        cur.got = end;
        self.budget -= len;
        self.received += len;
        self.chunks += 1;
        let total = cur.total;
        if end < total {
            return Ok(Taken {
                total,
                first,
                last: false,
            });
        }
        let cur = self.current.take().expect("a file in progress");
        let got: [u8; 32] = cur.hasher.finalize().into();
        if got != w.sha256 {
            return Err(format!(
                "{name}: the bytes received have sha256 {}…, not the {}… that the server announced",
                short_hex(&got),
                short_hex(&w.sha256)
            ));
        }
        self.next += 1;
        Ok(Taken {
            total,
            first,
            last: true,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sha(b: &[u8]) -> [u8; 32] {
        Sha256::digest(b).into()
    }

    fn wanted() -> Vec<Wanted> {
        vec![
            Wanted {
                index: 2,
                path: "scenes/a.obj".into(),
                sha256: sha(b"0123456789"),
            },
            Wanted {
                index: 5,
                path: "scenes/empty.mtl".into(),
                sha256: sha(b""),
            },
        ]
    }

    fn chunk(index: u32, offset: u64, total: u64, bytes: &[u8]) -> FileChunk {
        FileChunk {
            index,
            offset,
            total,
            bytes: bytes.to_vec(),
        }
    }

    #[test]
    fn files_in_chunks_are_taken_and_checked() {
        let mut r = Receiving::new(wanted(), 4, 100);
        let t = |first, last| Taken {
            total: 10,
            first,
            last,
        };
        assert_eq!(r.on_chunk(&chunk(2, 0, 10, b"0123")), Ok(t(true, false)));
        assert_eq!(r.on_chunk(&chunk(2, 4, 10, b"4567")), Ok(t(false, false)));
        assert_eq!(r.on_chunk(&chunk(2, 8, 10, b"89")), Ok(t(false, true)));
        assert_eq!(r.next_file().unwrap().index, 5);
        let empty = r.on_chunk(&chunk(5, 0, 0, b"")).unwrap();
        assert!(empty.first && empty.last && empty.total == 0);
        assert!(r.next_file().is_none());
        assert_eq!(r.received(), (10, 4));
        let e = r.on_chunk(&chunk(5, 0, 0, b"")).unwrap_err();
        assert!(e.contains("after every file"), "{e}");
    }

    /// Every hostile chunk is an error naming the file, never a panic.
    #[test]
    fn hostile_chunks_are_refused_with_the_file_named() {
        let cases: &[(&[FileChunk], &str)] = &[
            (
                &[chunk(9, 0, 10, b"0123")],
                "file #9, which this worker did not ask for",
            ),
            (
                &[chunk(5, 0, 0, b"")],
                "`scenes/empty.mtl` (file #5) while `scenes/a.obj`",
            ),
            (
                &[chunk(2, 0, 10, b"01234")],
                "`scenes/a.obj`: a chunk of 5 bytes, more than the 4",
            ),
            (&[chunk(2, 4, 10, b"0123")], "first chunk starts at byte 4"),
            (
                &[chunk(2, 0, 10, b"0123"), chunk(2, 8, 10, b"89")],
                "at byte 8, where byte 4",
            ),
            (
                &[chunk(2, 0, 10, b"0123"), chunk(2, 4, 12, b"4567")],
                "changed from 10 to 12",
            ),
            // Past the size announced (a chunk built in memory: the decoder refuses it too).
            (&[chunk(2, 0, 3, b"0123")], "runs past the file's 3 bytes"),
            (
                &[
                    chunk(2, 0, 10, b"0123"),
                    chunk(2, 4, 10, b"4567"),
                    chunk(2, 8, 10, b"8"),
                ],
                "",
            ),
            (&[chunk(2, 0, 10, b"")], "an empty chunk at byte 0"),
            (
                &[chunk(2, 0, 101, b"0123")],
                "101 bytes, more than the 100 this worker may",
            ),
            (
                &[
                    chunk(2, 0, 10, b"0123"),
                    chunk(2, 4, 10, b"4567"),
                    chunk(2, 8, 10, b"8X"),
                ],
                "`scenes/a.obj`: the bytes received have sha256 ",
            ),
        ];
        for (chunks, want) in cases {
            let mut r = Receiving::new(wanted(), 4, 100);
            let mut result = Ok(());
            for c in *chunks {
                if let Err(e) = r.on_chunk(c) {
                    result = Err(e);
                    break;
                }
            }
            match result {
                Err(e) => assert!(!want.is_empty() && e.contains(want), "{chunks:?}: {e}"),
                // A file cut short is no error yet: its chunks are simply still coming.
                Ok(()) => {
                    assert!(want.is_empty(), "{chunks:?} accepted");
                    assert_eq!(r.next_file().unwrap().index, 2);
                }
            }
        }
    }

    #[test]
    fn the_budget_covers_every_file() {
        let mut w = wanted();
        w[1].sha256 = sha(b"abcdefg");
        let mut r = Receiving::new(w, 16, 15);
        assert!(r.on_chunk(&chunk(2, 0, 10, b"0123456789")).unwrap().last);
        let e = r.on_chunk(&chunk(5, 0, 7, b"abcdefg")).unwrap_err();
        assert!(e.contains("7 bytes, more than the 5"), "{e}");
    }
}
