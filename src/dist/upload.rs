//! The server's side of fetching: a worker that lacks some of the scene's files (or holds
//! other versions) asks for them by index (`Fetch`), and the server sends them in chunks
//! (`FileChunk`).
//!
//! **Chunk by chunk, interleaved with the server's other work, on the server loop's thread**
//! (no helper thread): the server keeps at most [`WINDOW`] chunks ahead of the worker's
//! acknowledgements (`ChunkAck`, sent once a chunk is in the worker's cache) and sends one
//! more per acknowledgement. An event thus costs the loop one read of at most [`CHUNK`] bytes,
//! its hash and one write (about 1 ms on 10 GbE, 9 ms on 1 GbE), and results from other
//! workers are handled between two chunks however large the file. Two chunks in flight keep
//! a LAN busy while the worker writes the previous one.
//!
//! Each file is resolved again under the server's `--root` (symlinks followed, as when the
//! render started), read through [`crate::os::files`] and hashed as it goes; its last chunk is
//! sent only if the whole file still has the hash that `Load` announced. A file changed since
//! the render started is refused rather than passed off as the announced one: the worker is
//! told why (`Failed`) and dropped, and the worker checks every file's hash itself in any case.
use super::protocol::{Fetch, FileChunk, Load, Message};
use crate::os::Root;
use crate::os::files;
use sha2::{Digest, Sha256};
use std::collections::VecDeque;
use std::io::Read;

/// The largest chunk the server sends (smaller if the worker's frame limit asks).
pub const CHUNK: u32 = 1 << 20;

/// Chunks sent ahead of the worker's acknowledgements.
pub const WINDOW: usize = 2;

/// One worker's transfer.
pub struct Upload {
    /// Files still to open, as indices into `Load::files`.
    queue: VecDeque<u32>,
    current: Option<Sending>,
    chunk: u32,
    /// Chunks sent and not yet acknowledged: (file index, offset).
    unacked: VecDeque<(u32, u64)>,
    total: Sent,
}

/// The file being sent.
struct Sending {
    index: u32,
    reader: files::Reader,
    size: u64,
    sent: u64,
    hasher: Sha256,
}

/// Files finished and bytes sent.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Sent {
    pub files: u64,
    pub bytes: u64,
}

/// Answers one worker's `Fetch` or `ChunkAck`. `upload` is that worker's transfer (`None`
/// before its `Fetch`), `root` the folder `Load`'s paths are relative to (`None`: this server
/// sends no files), `name` the worker for the log, and `send` its link. Returns what was sent
/// now; an error is why the worker must be dropped.
pub fn on_message(
    upload: &mut Option<Upload>,
    root: Option<&Root>,
    load: &Load,
    name: &str,
    msg: Message,
    send: &mut dyn FnMut(&Message) -> Result<(), String>,
) -> Result<Sent, String> {
    let Some(root) = root else {
        return Err(format!(
            "it asked for files ({:?}), but this server sends none: give it the scene's files",
            msg.kind()
        ));
    };
    let up = match msg {
        Message::Fetch(f) => {
            if upload.is_some() {
                return Err("a second Fetch".into());
            }
            let up = upload.insert(Upload::new(load, &f)?);
            eprintln!(
                "distray: worker {name}: sending {} of the scene's {} files it lacks",
                f.files.len(),
                load.files.len()
            );
            up
        }
        Message::ChunkAck { index, offset } => {
            let Some(up) = upload.as_mut() else {
                return Err("a ChunkAck before any Fetch".into());
            };
            if up.unacked.pop_front() != Some((index, offset)) {
                return Err(format!(
                    "a ChunkAck for byte {offset} of file #{index}, which is not the next chunk it was sent"
                ));
            }
            up
        }
        other => return Err(format!("unexpected {:?} message", other.kind())),
    };
    let sent = up.pump(root, load, send)?;
    up.total.files += sent.files;
    up.total.bytes += sent.bytes;
    if up.is_done() && sent == Sent::default() {
        eprintln!(
            "distray: worker {name}: sent {} files ({} bytes)",
            up.total.files, up.total.bytes
        );
    }
    Ok(sent)
}

impl Upload {
    /// A transfer of the files `f` asks for, checked against `load`.
    fn new(load: &Load, f: &Fetch) -> Result<Upload, String> {
        if f.max_chunk < Fetch::MIN_CHUNK {
            return Err(format!(
                "it asks for chunks of {} bytes; at least {} are needed",
                f.max_chunk,
                Fetch::MIN_CHUNK
            ));
        }
        if f.files.is_empty() {
            return Err("a Fetch of no file".into());
        }
        if let Some(&i) = f.files.iter().find(|&&i| i as usize >= load.files.len()) {
            return Err(format!(
                "it asks for file #{i}, but the scene has {} files",
                load.files.len()
            ));
        }
        Ok(Upload {
            queue: f.files.iter().copied().collect(),
            current: None,
            chunk: f.max_chunk.min(CHUNK),
            unacked: VecDeque::new(),
            total: Sent::default(),
        })
    }

    /// Every file was sent and every chunk acknowledged.
    pub fn is_done(&self) -> bool {
        self.queue.is_empty() && self.current.is_none() && self.unacked.is_empty()
    }

    /// Sends chunks until [`WINDOW`] are unacknowledged or every file is sent.
    fn pump(
        &mut self,
        root: &Root,
        load: &Load,
        send: &mut dyn FnMut(&Message) -> Result<(), String>,
    ) -> Result<Sent, String> {
        let mut sent = Sent::default();
        while self.unacked.len() < WINDOW {
            let cur = match &mut self.current {
                Some(c) => c,
                None => {
                    let Some(i) = self.queue.pop_front() else {
                        break;
                    };
                    self.current.insert(Sending::open(root, load, i)?)
                }
            };
            let chunk = cur.next_chunk(self.chunk, load)?;
            let (index, offset, len) = (chunk.index, chunk.offset, chunk.bytes.len() as u64);
            let last = offset + len == chunk.total;
            send(&Message::FileChunk(chunk))?;
            self.unacked.push_back((index, offset));
            sent.bytes += len;
            if last {
                self.current = None;
                sent.files += 1;
            }
        }
        Ok(sent)
    }
}

impl Sending {
    fn open(root: &Root, load: &Load, index: u32) -> Result<Sending, String> {
        let f = &load.files[index as usize];
        let real = root
            .resolve_wire(&f.path)
            .map_err(|e| format!("cannot send `{}`: {e}", f.path))?;
        let (reader, size) =
            files::open(&real).map_err(|e| format!("cannot send `{}`: {e}", f.path))?;
        Ok(Sending {
            index,
            reader,
            size,
            sent: 0,
            hasher: Sha256::new(),
        })
    }

    /// The next chunk of at most `max` bytes; the last only if the file has its hash.
    fn next_chunk(&mut self, max: u32, load: &Load) -> Result<FileChunk, String> {
        let f = &load.files[self.index as usize];
        let n = (self.size - self.sent).min(max as u64) as usize;
        let mut bytes = vec![0; n];
        self.reader.read_exact(&mut bytes).map_err(|e| {
            format!(
                "cannot send `{}`: it shrank on the server since the render started ({e})",
                f.path
            )
        })?;
        self.hasher.update(&bytes);
        let offset = self.sent;
        self.sent += n as u64;
        if self.sent == self.size {
            let now: [u8; 32] = std::mem::take(&mut self.hasher).finalize().into();
            if now != f.sha256 {
                return Err(format!(
                    "cannot send `{}`: it changed on the server since the render started (sha256 {}… now, {}… announced)",
                    f.path,
                    super::hash::short_hex(&now),
                    super::hash::short_hex(&f.sha256)
                ));
            }
        }
        Ok(FileChunk {
            index: self.index,
            offset,
            total: self.size,
            bytes,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dist::protocol::FileHash;
    use crate::render::Settings;

    struct Fixture {
        root: Root,
        load: Load,
    }

    fn fixture(files: &[(&str, &[u8])]) -> Fixture {
        let dir = crate::os::temp_dir("upload");
        let mut hashes = Vec::new();
        for (path, bytes) in files {
            std::fs::write(dir.join(path), bytes).unwrap();
            hashes.push(FileHash {
                path: path.to_string(),
                sha256: Sha256::digest(bytes).into(),
            });
        }
        Fixture {
            root: Root::new(&dir).unwrap(),
            load: Load {
                scene: files[0].0.into(),
                camera: files[0].0.into(),
                camera_node: String::new(),
                settings: Settings {
                    width: 4,
                    height: 4,
                    spp: 1,
                    integrator: crate::integrator::IntegratorKind::Path,
                    max_depth: 2,
                    seed: 0,
                },
                files: hashes,
            },
        }
    }

    /// Feeds `msg` to the upload, collecting what it sends.
    fn answer(
        fx: &Fixture,
        up: &mut Option<Upload>,
        msg: Message,
        out: &mut Vec<Message>,
    ) -> Result<Sent, String> {
        let mut send = |m: &Message| {
            out.push(m.clone());
            Ok(())
        };
        on_message(up, Some(&fx.root), &fx.load, "w", msg, &mut send)
    }

    fn fetch(files: Vec<u32>, max_chunk: u32) -> Message {
        Message::Fetch(Fetch { max_chunk, files })
    }

    #[test]
    fn files_go_in_chunks_two_ahead_of_the_acknowledgements() {
        let big: Vec<u8> = (0..10_000u32).map(|i| (i * 7) as u8).collect();
        let fx = fixture(&[("a.toml", b"scene"), ("big.ply", &big), ("empty.mtl", b"")]);
        let (mut up, mut out) = (None, Vec::new());
        let sent = answer(&fx, &mut up, fetch(vec![1, 2], 4096), &mut out).unwrap();
        assert_eq!(
            sent,
            Sent {
                files: 0,
                bytes: 8192
            }
        );
        assert_eq!(out.len(), WINDOW);
        let mut received = Vec::new();
        let mut i = 0;
        while i < out.len() {
            let Message::FileChunk(c) = out[i].clone() else {
                panic!("{:?}", out[i]);
            };
            if c.index == 1 {
                received.extend_from_slice(&c.bytes);
            }
            let ack = Message::ChunkAck {
                index: c.index,
                offset: c.offset,
            };
            answer(&fx, &mut up, ack, &mut out).unwrap();
            i += 1;
            assert!(out.len() - i <= WINDOW);
        }
        assert_eq!(received, big);
        // 4096 + 4096 + 1808 bytes, then the empty file's one empty chunk.
        assert_eq!(out.len(), 4);
        assert!(matches!(&out[3], Message::FileChunk(c) if c.index == 2 && c.total == 0));
        assert!(up.as_ref().unwrap().is_done());
        assert_eq!(
            up.as_ref().unwrap().total,
            Sent {
                files: 2,
                bytes: 10_000
            }
        );
    }

    #[test]
    fn hostile_requests_drop_the_worker_with_the_reason() {
        let fx = fixture(&[("a.toml", b"scene")]);
        let refused = |msgs: Vec<Message>| {
            let (mut up, mut out) = (None, Vec::new());
            let mut last = Ok(Sent::default());
            for m in msgs {
                last = answer(&fx, &mut up, m, &mut out);
                if last.is_err() {
                    break;
                }
            }
            last.unwrap_err()
        };
        let ack = |index, offset| Message::ChunkAck { index, offset };
        for (msgs, want) in [
            (vec![fetch(vec![1], 4096)], "file #1, but the scene has 1"),
            (vec![fetch(vec![0], 100)], "chunks of 100 bytes"),
            (vec![fetch(vec![], 4096)], "no file"),
            (vec![ack(0, 0)], "before any Fetch"),
            (
                vec![fetch(vec![0], 4096), fetch(vec![0], 4096)],
                "a second Fetch",
            ),
            (vec![fetch(vec![0], 4096), ack(0, 5)], "not the next chunk"),
            (
                vec![fetch(vec![0], 4096), ack(0, 0), ack(0, 0)],
                "not the next chunk",
            ),
            (vec![Message::Quit], "unexpected Quit"),
        ] {
            let e = refused(msgs);
            assert!(e.contains(want), "{want}: {e}");
        }
        // A server that sends no files refuses any Fetch.
        let mut send = |_: &Message| Ok(());
        let e = on_message(
            &mut None,
            None,
            &fx.load,
            "w",
            fetch(vec![0], 4096),
            &mut send,
        )
        .unwrap_err();
        assert!(e.contains("sends none"), "{e}");
    }

    #[test]
    fn a_file_changed_since_the_render_started_is_not_sent() {
        let fx = fixture(&[("a.toml", b"scene"), ("m.obj", &[b'v'; 5000])]);
        std::fs::write(fx.root.dir().join("m.obj"), [b'w'; 5000]).unwrap();
        let (mut up, mut out) = (None, Vec::new());
        let e = answer(&fx, &mut up, fetch(vec![1], 4096), &mut out).unwrap_err();
        assert!(
            e.contains("`m.obj`") && e.contains("changed on the server"),
            "{e}"
        );
        // The first chunk went, not the last: the changed file never arrives whole.
        assert_eq!(out.len(), 1);
        std::fs::write(fx.root.dir().join("m.obj"), b"v").unwrap();
        let (mut up, mut out) = (None, Vec::new());
        let e = answer(&fx, &mut up, fetch(vec![1], 4096), &mut out).unwrap_err();
        assert!(e.contains("changed on the server"), "{e}");
        std::fs::remove_file(fx.root.dir().join("m.obj")).unwrap();
        let e = answer(&fx, &mut None, fetch(vec![1], 4096), &mut out).unwrap_err();
        assert!(e.contains("cannot send `m.obj`"), "{e}");
    }
}
