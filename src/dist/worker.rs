//! The worker loop, written once for every transport.
//!
//! The main thread talks to the server and cuts each task into pieces ([`super::pieces`]);
//! render threads pull pieces from a local queue, and the thread that finishes a task's last
//! piece posts the task's result to the main thread's inbox. The main thread blocks on that inbox (or, for
//! MPI, on the transport's wait), so it costs nothing while the render threads work.
use super::assembly::Assembly;
use super::fetch::{Link, Remote};
use super::hash;
use super::pieces;
use super::protocol::{FileHash, Load, Loaded, Message, Task, Traced};
use super::transport::{TransportError, WorkerEvent, WorkerLink};
use crate::integrator::Scratch;
use crate::os::{Root, host};
use crate::render::{Rect, Settings, TileResult, render_tile};
use crate::scene::{Camera, Scene, load_scene_with};
use std::panic::AssertUnwindSafe;
use std::path::PathBuf;
use std::sync::mpsc::{Receiver, Sender};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// Why a worker stopped before `Quit`.
#[derive(Debug, thiserror::Error)]
pub enum WorkerError {
    /// The worker could not load the scene; the server was told why.
    #[error("cannot render: {0}")]
    Refused(String),
    #[error("the server is gone: {0}")]
    ServerGone(String),
    #[error("protocol error: {0}")]
    Protocol(String),
    #[error("a render thread panicked: {0}")]
    Panicked(String),
    #[error("transport: {0}")]
    Transport(#[from] TransportError),
}

/// A scene and camera ready to render, owned or lent.
pub enum Scenery<'a> {
    Lent(&'a Scene, &'a Camera),
    Owned(Box<(Scene, Camera)>),
}

impl Scenery<'_> {
    fn parts(&self) -> (&Scene, &Camera) {
        match self {
            Scenery::Lent(s, c) => (s, c),
            Scenery::Owned(b) => (&b.0, &b.1),
        }
    }
}

/// Where a worker gets the scene that `Load` names.
pub trait SceneSource {
    fn load(&self, load: &Load) -> Result<Scenery<'_>, String>;
    /// As [`load`](Self::load), with the server at hand, for a source that fetches the files
    /// it lacks ([`Fetching`](super::fetch::Fetching)); the others just load.
    fn load_from(&self, load: &Load, _server: &mut dyn Remote) -> Result<Scenery<'_>, String> {
        self.load(load)
    }
}

/// A scene already in memory (the in-process transport).
pub struct Preloaded<'a> {
    pub scene: &'a Scene,
    pub camera: &'a Camera,
}

impl SceneSource for Preloaded<'_> {
    fn load(&self, _: &Load) -> Result<Scenery<'_>, String> {
        Ok(Scenery::Lent(self.scene, self.camera))
    }
}

/// The worker's own copy of the files: each is checked against the server's hash first.
/// With a root (`distray work --root`), every path is confined to it: `Load`'s paths must be
/// relative, without `..`, and resolve inside it, and so must every file the scene names.
pub struct FromDisk {
    pub root: Option<Root>,
}

impl SceneSource for FromDisk {
    fn load(&self, load: &Load) -> Result<Scenery<'_>, String> {
        let path = |p: &str| match &self.root {
            Some(r) => r.resolve_wire(p),
            None => Ok(PathBuf::from(p)),
        };
        let files = load
            .files
            .iter()
            .map(|f| {
                Ok(FileHash {
                    path: path(&f.path)?.to_string_lossy().into_owned(),
                    sha256: f.sha256,
                })
            })
            .collect::<Result<Vec<_>, String>>()?;
        let (scene, camera) = (path(&load.scene)?, path(&load.camera)?);
        hash::verify(&files)?;
        let node = (!load.camera_node.is_empty()).then_some(load.camera_node.as_str());
        let loaded = load_scene_with(&scene, Some(&camera), node, self.root.as_ref())
            .map_err(|e| e.to_string())?;
        let s = &load.settings;
        let camera = Camera::new(&loaded.camera, s.width, s.height)
            .map_err(|m| format!("{}: {m}", load.camera))?;
        Ok(Scenery::Owned(Box::new((loaded.scene, camera))))
    }
}

/// Copies of the files received in memory (an MPI broadcast from rank 0), served in place of
/// the disk for the first `Load` and released after it; checked as [`FromDisk`] checks files.
/// A file the copies lack is read from disk.
pub struct FromCopies {
    copies: std::sync::Mutex<Option<crate::os::files::Overlay>>,
}

impl FromCopies {
    pub fn new(files: Vec<(PathBuf, Vec<u8>)>) -> Self {
        FromCopies {
            copies: std::sync::Mutex::new(Some(crate::os::files::Overlay::install(files))),
        }
    }
}

impl SceneSource for FromCopies {
    fn load(&self, load: &Load) -> Result<Scenery<'_>, String> {
        let loaded = FromDisk { root: None }.load(load);
        // The scene holds what it needs now: free the copies.
        drop(
            self.copies
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner)
                .take(),
        );
        loaded
    }
}

/// Serves one server until `Quit`: waits for `Load`, loads, answers `Loaded`, then renders
/// every `Trace` on `threads` render threads. `inbox` is the main thread's event queue and
/// `inbox_tx` its sender, cloned for the render threads.
pub fn run_worker<L: WorkerLink>(
    link: &mut L,
    inbox_tx: &Sender<WorkerEvent>,
    inbox: &Receiver<WorkerEvent>,
    source: &dyn SceneSource,
    threads: usize,
) -> Result<(), WorkerError> {
    let load = match link.next_event(inbox)? {
        WorkerEvent::Server(Message::Load(l)) => l,
        WorkerEvent::Server(Message::Quit) => return Ok(()),
        other => return Err(unexpected(other)),
    };
    let mut server = Link::new(link, inbox);
    let loaded = source.load_from(&load, &mut server);
    let (quit, gone) = (server.quit, server.gone);
    if quit {
        // The render ended while this worker was still fetching its files.
        return Ok(());
    }
    let scenery = match loaded {
        Ok(s) => s,
        Err(reason) if gone => {
            // Nothing more will come from the server: tell it why if it still listens.
            let _ = link.send(&Message::Failed {
                reason: reason.clone(),
            });
            return Err(WorkerError::Refused(reason));
        }
        Err(reason) => {
            link.send(&Message::Failed {
                reason: reason.clone(),
            })?;
            // The server answers with Quit; wait for it so it can tell the user first.
            while let Ok(ev) = link.next_event(inbox) {
                if matches!(
                    ev,
                    WorkerEvent::Server(Message::Quit) | WorkerEvent::ServerGone(_)
                ) {
                    break;
                }
            }
            return Err(WorkerError::Refused(reason));
        }
    };
    let (scene, camera) = scenery.parts();
    let settings = load.settings;
    let threads = threads.max(1);
    let (jobs_tx, jobs_rx) = std::sync::mpsc::channel::<Piece>();
    let jobs_rx = Mutex::new(jobs_rx);
    std::thread::scope(|s| {
        for _ in 0..threads {
            let tx = inbox_tx.clone();
            let jobs = &jobs_rx;
            s.spawn(move || render_thread(scene, camera, &settings, jobs, &tx));
        }
        // On return the queue is dropped, and render threads stop after their current task.
        serve_tasks(link, inbox, jobs_tx, threads)
    })
}

fn serve_tasks<L: WorkerLink>(
    link: &mut L,
    inbox: &Receiver<WorkerEvent>,
    jobs: Sender<Piece>,
    threads: usize,
) -> Result<(), WorkerError> {
    link.send(&Message::Loaded(Loaded {
        threads: threads as u32,
        host: host::host_name(),
    }))?;
    loop {
        match link.next_event(inbox)? {
            WorkerEvent::Server(Message::Trace(t)) => {
                let rects = pieces::split(t.rect, pieces::count(t.rect, threads));
                let task = Arc::new(Mutex::new(Assembly::new(t, rects.len())));
                for rect in rects {
                    jobs.send((task.clone(), rect))
                        .map_err(|_| WorkerError::Panicked("render threads are gone".into()))?;
                }
            }
            WorkerEvent::Server(Message::Quit) => return Ok(()),
            WorkerEvent::Done(t) => {
                let msg = Message::Traced(t);
                let sent = link.send(&msg);
                if let Message::Traced(t) = msg {
                    super::recycle::give_traced(*t);
                }
                if let Err(e) = sent {
                    // The server may have finished and quit while this result was in flight.
                    return if quit_pending(inbox) {
                        Ok(())
                    } else {
                        Err(e.into())
                    };
                }
            }
            other => return Err(unexpected(other)),
        }
    }
}

/// Whether a `Quit` is waiting in the inbox.
fn quit_pending(inbox: &Receiver<WorkerEvent>) -> bool {
    inbox
        .try_iter()
        .any(|ev| matches!(ev, WorkerEvent::Server(Message::Quit)))
}

fn unexpected(ev: WorkerEvent) -> WorkerError {
    match ev {
        WorkerEvent::ServerGone(r) => WorkerError::ServerGone(r),
        WorkerEvent::Panicked(m) => WorkerError::Panicked(m),
        WorkerEvent::Server(m) => {
            WorkerError::Protocol(format!("unexpected {:?} message", m.kind()))
        }
        WorkerEvent::Done(_) => WorkerError::Protocol("a result before any task".into()),
    }
}

/// A piece of a task for a render thread: the task's assembly and the rectangle to render.
type Piece = (Arc<Mutex<Assembly>>, Rect);

/// Renders `rect` of `task`, and how long that took.
fn render_piece(
    scene: &Scene,
    camera: &Camera,
    settings: &Settings,
    task: &Task,
    rect: Rect,
    scratch: &mut Scratch,
) -> (TileResult, f64) {
    let start = Instant::now();
    let r = render_tile(scene, camera, settings, rect, task.samples.clone(), scratch);
    (r, start.elapsed().as_secs_f64())
}

/// Renders one task, in one piece, into the result a worker sends.
pub fn trace(
    scene: &Scene,
    camera: &Camera,
    settings: &Settings,
    task: Task,
    scratch: &mut Scratch,
) -> Traced {
    let rect = task.rect;
    let (r, seconds) = render_piece(scene, camera, settings, &task, rect, scratch);
    Assembly::new(task, 1)
        .put_tile(rect, &r, seconds)
        .expect("one piece")
}

fn render_thread(
    scene: &Scene,
    camera: &Camera,
    settings: &Settings,
    jobs: &Mutex<Receiver<Piece>>,
    inbox: &Sender<WorkerEvent>,
) {
    let mut scratch = Scratch::default();
    let panic_at = fault_panic_task();
    loop {
        let piece = match jobs.lock() {
            Ok(rx) => rx.recv(),
            Err(_) => return,
        };
        let Ok((assembly, rect)) = piece else { return };
        let task = lock(&assembly).task().clone();
        let result = std::panic::catch_unwind(AssertUnwindSafe(|| {
            if panic_at == Some(task.id) {
                panic!("DISTRAY_TEST_PANIC_TASK: task {} panics", task.id);
            }
            render_piece(scene, camera, settings, &task, rect, &mut scratch)
        }));
        let done = match result {
            Ok((r, seconds)) => lock(&assembly).put_tile(rect, &r, seconds),
            Err(panic) => {
                let msg = panic
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| panic.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "unknown panic".into());
                let _ = inbox.send(WorkerEvent::Panicked(msg));
                return;
            }
        };
        if let Some(t) = done
            && inbox.send(WorkerEvent::Done(Box::new(t))).is_err()
        {
            return;
        }
    }
}

/// The assembly's lock; a thread that panicked holding it left whole pieces only.
fn lock(a: &Mutex<Assembly>) -> std::sync::MutexGuard<'_, Assembly> {
    a.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// A fault for tests, with the cargo feature `test-hooks` only: `DISTRAY_TEST_PANIC_TASK=N`
/// makes the render thread that takes task N panic, to check that a panicking rank ends the
/// whole job instead of hanging it.
fn fault_panic_task() -> Option<u64> {
    if !cfg!(feature = "test-hooks") {
        return None;
    }
    std::env::var("DISTRAY_TEST_PANIC_TASK")
        .ok()
        .and_then(|v| v.parse().ok())
}
