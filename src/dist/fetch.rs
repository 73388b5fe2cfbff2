//! A TCP worker that needs nothing but the binary and the token: each file of `Load` is taken
//! from the worker's own folder when it is there with the right hash, else from its cache
//! folder ([`Cache`]), else fetched from the server (`Fetch`, then `FileChunk`s, each
//! acknowledged once written), checked ([`Receiving`]) and stored in the cache for later
//! renders. The scene is then loaded with every file served from where it was found, under
//! the paths the scene names ([`Redirect`]), so nothing is copied into the worker's folder.
//!
//! Paths from the server stay confined: every one must be relative and free of `..`
//! ([`Root::place_wire`]), a local file that resolves outside the root is refused as before,
//! and cache entries are named by hash only. What a server can make the worker store is
//! bounded by the cache's limit, and a file whose bytes do not hash to what `Load` announced
//! is never stored.
use super::cache::{Cache, Lookup};
use super::hash::hash_file;
use super::protocol::{Fetch, FileChunk, Load, Message};
use super::receive::{Receiving, Wanted};
use super::transport::{WorkerEvent, WorkerLink};
use super::worker::{SceneSource, Scenery};
use crate::os::Root;
use crate::os::files::Redirect;
use crate::scene::{Camera, load_scene_with};
use std::io::Write;
use std::path::PathBuf;
use std::sync::mpsc::Receiver;
use std::time::Instant;

/// The server as the loading worker sees it.
pub trait Remote {
    fn send(&mut self, msg: &Message) -> Result<(), String>;
    /// The server's next message; `Quit` is an error, noted by [`Link::quit`].
    fn recv(&mut self) -> Result<Message, String>;
}

/// A worker's link and inbox as a [`Remote`], while it loads.
pub struct Link<'a, L: WorkerLink> {
    link: &'a mut L,
    inbox: &'a Receiver<WorkerEvent>,
    /// The server said `Quit` (the render is over).
    pub quit: bool,
    /// The link broke (the server closed it, or sent a bad frame): nothing more will come.
    pub gone: bool,
}

impl<'a, L: WorkerLink> Link<'a, L> {
    pub fn new(link: &'a mut L, inbox: &'a Receiver<WorkerEvent>) -> Self {
        Link {
            link,
            inbox,
            quit: false,
            gone: false,
        }
    }
}

impl<L: WorkerLink> Remote for Link<'_, L> {
    fn send(&mut self, msg: &Message) -> Result<(), String> {
        self.link.send(msg).map_err(|e| e.to_string())
    }

    fn recv(&mut self) -> Result<Message, String> {
        match self.link.next_event(self.inbox) {
            Ok(WorkerEvent::Server(Message::Quit)) => {
                self.quit = true;
                Err("the server ended the render".into())
            }
            Ok(WorkerEvent::Server(m)) => Ok(m),
            Ok(WorkerEvent::ServerGone(why)) => {
                self.gone = true;
                Err(why)
            }
            Ok(WorkerEvent::Done(_) | WorkerEvent::Panicked(_)) => {
                Err("a render thread spoke before rendering began".into())
            }
            Err(e) => Err(e.to_string()),
        }
    }
}

/// The scene's files from the worker's folder, its cache, or the server.
pub struct Fetching {
    pub root: Root,
    pub cache: Cache,
    /// The server's address, for messages.
    pub server: String,
    /// The largest frame this worker reads (`--max-frame`): chunks must fit in it.
    pub max_frame: usize,
}

/// Where one file of `Load` is read from.
struct Found {
    /// Its path under the root, as the scene names it.
    placed: PathBuf,
    sha256: [u8; 32],
    /// The file on disk that holds its bytes, once known.
    file: Option<PathBuf>,
}

/// How many files came from where, for the summary line.
#[derive(Default)]
struct Tally {
    local: usize,
    cached: usize,
    damaged: usize,
    differing: usize,
}

impl SceneSource for Fetching {
    fn load(&self, _: &Load) -> Result<Scenery<'_>, String> {
        Err("a fetching worker loads with its server at hand".into())
    }

    fn load_from(&self, load: &Load, server: &mut dyn Remote) -> Result<Scenery<'_>, String> {
        let start = Instant::now();
        // Refuse a hostile path before a byte is read or fetched.
        let scene = self.root.place_wire(&load.scene)?;
        let camera = self.root.place_wire(&load.camera)?;
        let (mut found, tally) = self.find(load)?;
        // Two paths with the same bytes need them once.
        for i in 0..found.len() {
            if found[i].file.is_none() {
                let sha = found[i].sha256;
                let twin = found.iter().find(|t| t.sha256 == sha && t.file.is_some());
                found[i].file = twin.and_then(|t| t.file.clone());
            }
        }
        let mut wanted: Vec<Wanted> = Vec::new();
        for (i, f) in found.iter().enumerate() {
            if f.file.is_none() && !wanted.iter().any(|w| w.sha256 == f.sha256) {
                wanted.push(Wanted {
                    index: i as u32,
                    path: load.files[i].path.clone(),
                    sha256: f.sha256,
                });
            }
        }
        let fetching = wanted.len();
        let (bytes, chunks) = if wanted.is_empty() {
            (0, 0)
        } else {
            let keep: Vec<[u8; 32]> = found.iter().map(|f| f.sha256).collect();
            let (stored, received) = self.fetch(server, wanted, &keep)?;
            for f in found.iter_mut().filter(|f| f.file.is_none()) {
                let entry = stored.iter().find(|(sha, _)| *sha == f.sha256);
                f.file = entry.map(|(_, path)| path.clone());
            }
            received
        };
        eprintln!(
            "distray: the scene's {} files: {fetching} fetched from {} ({bytes} bytes in {chunks} chunks, {:.2} s), {} from the cache {}{}, {} local{}",
            found.len(),
            self.server,
            start.elapsed().as_secs_f64(),
            tally.cached,
            self.cache.dir().display(),
            match tally.damaged {
                0 => String::new(),
                n => format!(" ({n} damaged there, fetched again)"),
            },
            tally.local,
            match tally.differing {
                0 => String::new(),
                n => format!(" ({n} here differ from the server's)"),
            },
        );
        let redirect = Redirect::install(
            found
                .into_iter()
                .filter_map(|f| Some((f.placed, f.file?)))
                .collect(),
        );
        let node = (!load.camera_node.is_empty()).then_some(load.camera_node.as_str());
        let loaded = load_scene_with(&scene, Some(&camera), node, Some(&self.root))
            .map_err(|e| e.to_string())?;
        // The scene holds what it needs now.
        drop(redirect);
        let s = &load.settings;
        let camera = Camera::new(&loaded.camera, s.width, s.height)
            .map_err(|m| format!("{}: {m}", load.camera))?;
        Ok(Scenery::Owned(Box::new((loaded.scene, camera))))
    }
}

impl Fetching {
    /// Each file of `load` in the worker's folder (with the right hash) or in the cache.
    fn find(&self, load: &Load) -> Result<(Vec<Found>, Tally), String> {
        let mut tally = Tally::default();
        let mut found = Vec::with_capacity(load.files.len());
        for f in &load.files {
            let (placed, real) = self.root.find_wire(&f.path)?;
            let mut file = None;
            if let Some(real) = real {
                if hash_file(&real).is_ok_and(|h| h == f.sha256) {
                    tally.local += 1;
                    file = Some(real);
                } else {
                    tally.differing += 1;
                }
            }
            if file.is_none() {
                match self.cache.lookup(&f.sha256)? {
                    Lookup::Hit(entry) => {
                        tally.cached += 1;
                        file = Some(entry);
                    }
                    Lookup::Damaged(entry) => {
                        eprintln!(
                            "distray: warning: the cache entry {} of `{}` is damaged (its bytes have another hash): removed, fetching it again",
                            entry.display(),
                            f.path
                        );
                        tally.damaged += 1;
                    }
                    Lookup::Miss => {}
                }
            }
            found.push(Found {
                placed,
                sha256: f.sha256,
                file,
            });
        }
        Ok((found, tally))
    }

    /// Fetches `wanted` from the server into the cache, never evicting an entry of `keep`.
    /// Returns each file's entry by hash, and the bytes and chunks received.
    #[allow(clippy::type_complexity)]
    fn fetch(
        &self,
        server: &mut dyn Remote,
        wanted: Vec<Wanted>,
        keep: &[[u8; 32]],
    ) -> Result<(Vec<([u8; 32], PathBuf)>, (u64, u64)), String> {
        let max_chunk = FileChunk::max_bytes_within(self.max_frame);
        if max_chunk < Fetch::MIN_CHUNK {
            return Err(format!(
                "--max-frame {} leaves room for chunks of {max_chunk} bytes; fetching the scene's files needs at least {}",
                self.max_frame,
                Fetch::MIN_CHUNK as usize + FileChunk::OVERHEAD
            ));
        }
        let files = wanted.iter().map(|w| w.index).collect();
        server
            .send(&Message::Fetch(Fetch { max_chunk, files }))
            .map_err(|e| format!("asking {} for the scene's files: {e}", self.server))?;
        let mut rx = Receiving::new(wanted, max_chunk, self.cache.limit());
        let mut stored = Vec::new();
        while let Some(w) = rx.next_file().cloned() {
            let ctx = |e: String| format!("fetching `{}` from {}: {e}", w.path, self.server);
            let first = next_chunk(server).map_err(ctx)?;
            let taken = rx.on_chunk(&first).map_err(ctx)?;
            self.cache
                .make_room(taken.total, &format!("`{}`", w.path), keep)
                .map_err(ctx)?;
            let entry = self.cache.entry(&w.sha256);
            let write = |f: &mut std::fs::File| {
                let (mut c, mut t) = (first, taken);
                loop {
                    f.write_all(&c.bytes)
                        .map_err(|e| format!("{}: cannot write: {e}", entry.display()))?;
                    server.send(&Message::ChunkAck {
                        index: c.index,
                        offset: c.offset,
                    })?;
                    if t.last {
                        return Ok(());
                    }
                    c = next_chunk(server)?;
                    t = rx.on_chunk(&c)?;
                }
            };
            let entry = self.cache.store(&w.sha256, write).map_err(ctx)?;
            stored.push((w.sha256, entry));
        }
        Ok((stored, rx.received()))
    }
}

/// The server's next chunk.
fn next_chunk(server: &mut dyn Remote) -> Result<FileChunk, String> {
    match server.recv()? {
        Message::FileChunk(c) => Ok(c),
        Message::Failed { reason } => Err(format!("the server cannot send it: {reason}")),
        m => Err(format!(
            "a {:?} message while the file was coming",
            m.kind()
        )),
    }
}
