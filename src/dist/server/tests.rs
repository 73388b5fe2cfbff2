//! [`serve`] over the in-process transport, with an honest worker and a scripted peer that
//! breaks one rule each: the peer is dropped for that reason, and the frame still comes out
//! as a clean render's, from the honest worker. `tests/it/hostile_peer.rs` does the same over
//! TCP against the binary; here it takes no process and no socket.
use super::*;
use crate::dist::local::{LocalLink, LocalServer, LocalWorker};
use crate::dist::protocol::{Loaded, Task};
use crate::dist::transport::{WorkerEvent, WorkerLink};
use crate::dist::worker::{Preloaded, run_worker, trace};
use crate::render::Settings;
use crate::scene::build::load_scene_str;
use crate::scene::{Camera, Scene};
use std::path::Path;
use std::sync::mpsc::{Receiver, Sender};

const SCENE: &str = "[materials.m]\ntype = \"diffuse\"\nalbedo = [0.5, 0.5, 0.5]\n\n\
    [[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"m\"\n\n\
    [[lights]]\ntype = \"point\"\nposition = [0, 4, 0]\nintensity = [10, 10, 10]\n";
const CAMERA: &str = "position = [0, 1, 5]\nlook_at = [0, 0, 0]\nup = [0, 1, 0]\nfov = 40\n";

/// A frame whose first tasks are whole 8-row bands of 256 pixels, 16 samples: the scripted
/// peer, ready first with one thread, holds the first two.
const SETTINGS: Settings = Settings {
    width: 32,
    height: 32,
    spp: 16,
    integrator: IntegratorKind::Path,
    max_depth: 3,
    seed: 7,
};

struct Frame {
    scene: Scene,
    camera: Camera,
    load: Load,
}

fn frame() -> Frame {
    let dir = Path::new("/nonexistent/distray-serve-test");
    let loaded = load_scene_str(
        &dir.join("scene.toml"),
        SCENE,
        &dir.join("camera.toml"),
        CAMERA,
    )
    .unwrap();
    Frame {
        camera: Camera::new(&loaded.camera, SETTINGS.width, SETTINGS.height).unwrap(),
        scene: loaded.scene,
        load: Load {
            scene: String::new(),
            camera: String::new(),
            camera_node: String::new(),
            settings: SETTINGS,
            files: Vec::new(),
        },
    }
}

/// What the scripted peer does once it is connected.
type Script = dyn Fn(&mut Scripted, &Frame) + Sync;

/// The peer's end of the in-process transport, driven by hand.
struct Scripted {
    link: LocalLink,
    inbox: Receiver<WorkerEvent>,
    /// Told once the peer is ready, so that it is ready before the honest worker.
    ready: Option<Sender<()>>,
}

impl Scripted {
    /// The server's next message; `None` once the server dropped this peer.
    fn recv(&mut self) -> Option<Message> {
        match self.link.next_event(&self.inbox) {
            Ok(WorkerEvent::Server(m)) => Some(m),
            _ => None,
        }
    }

    fn send(&mut self, m: Message) {
        self.link.send(&m).unwrap();
    }

    /// Takes `Load` and answers `Loaded` with `threads`.
    fn loaded(&mut self, threads: u32) {
        assert!(matches!(self.recv(), Some(Message::Load(_))));
        self.send(Message::Loaded(Loaded {
            threads,
            host: "hostile".into(),
        }));
        if let Some(ready) = self.ready.take() {
            ready.send(()).unwrap();
        }
    }

    /// Ready with one thread; returns its first task.
    fn join(&mut self) -> Task {
        self.loaded(1);
        match self.recv() {
            Some(Message::Trace(t)) => t,
            m => panic!("expected a task, got {m:?}"),
        }
    }
}

/// Renders the frame with one honest worker and, if `script` is given, a peer that joins and
/// is ready first and then follows `script`; returns the film and the report.
fn render(f: &Frame, script: Option<&Script>) -> (Film, DistReport) {
    let mut server = LocalServer::new();
    let peer = script.map(|s| (server.add_worker(), s));
    let honest = server.add_worker();
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let source = Preloaded {
        scene: &f.scene,
        camera: &f.camera,
    };
    std::thread::scope(|s| {
        if let Some((w, script)) = peer {
            s.spawn(move || {
                let LocalWorker {
                    link,
                    inbox_tx,
                    inbox,
                } = w;
                // Only the server holds its inbox's sender: dropped, the peer sees it.
                drop(inbox_tx);
                let mut p = Scripted {
                    link,
                    inbox,
                    ready: Some(ready_tx),
                };
                script(&mut p, f);
                // Kept connected until dropped or told to quit, so that it leaves only then.
                while !matches!(p.recv(), None | Some(Message::Quit)) {}
            });
        } else {
            drop(ready_tx);
        }
        let source = &source;
        s.spawn(move || {
            let _ = ready_rx.recv();
            let LocalWorker {
                mut link,
                inbox_tx,
                inbox,
            } = honest;
            run_worker(&mut link, &inbox_tx, &inbox, source, 1).unwrap();
        });
        serve(&mut server, &f.load, &ServeOptions::quiet()).unwrap()
    })
}

/// Checks that the scripted peer was the one worker dropped, for `why`, and that the frame is
/// a clean render's.
fn assert_dropped_for(script: &Script, why: &str) {
    let f = frame();
    let (clean, _) = render(&f, None);
    let (film, report) = render(&f, Some(script));
    assert_eq!(
        report.dropped_workers.len(),
        1,
        "{:?}",
        report.dropped_workers
    );
    let dropped = &report.dropped_workers[0];
    assert!(dropped.contains(why), "`{why}` is not in `{dropped}`");
    assert_eq!(report.spp, SETTINGS.spp);
    assert!(
        film == clean,
        "the attacked render differs from a clean one"
    );
}

/// A well-formed result of the task's shape, all zeros.
fn zeros(t: &Task) -> Traced {
    let n = t.rect.pixel_count() as usize;
    Traced {
        task: t.clone(),
        sum: vec![[0.0; 3]; n],
        sum_sq: vec![[0.0; 3]; n],
        stats: Default::default(),
    }
}

fn lie(p: &mut Scripted, t: Traced) {
    p.send(Message::Traced(Box::new(t)));
}

/// [`assert_dropped_for`] a peer that answers its first task with [`zeros`] changed by
/// `tamper`.
fn assert_dropped_for_a_lie(tamper: fn(&mut Traced), why: &str) {
    assert_dropped_for(
        &move |p, _| {
            let mut t = zeros(&p.join());
            tamper(&mut t);
            lie(p, t);
        },
        why,
    );
}

#[test]
fn a_clean_render_drops_no_one() {
    let f = frame();
    let (_, report) = render(&f, None);
    assert!(report.dropped_workers.is_empty());
    assert_eq!(report.workers.len(), 1);
    assert_eq!(report.spp, SETTINGS.spp);
}

#[test]
fn a_result_for_a_task_never_given_drops_the_peer() {
    assert_dropped_for_a_lie(
        |t| t.task.id += 1_000_000,
        "a result for task 1000001, which it was not given",
    );
}

#[test]
fn a_second_result_for_a_task_drops_the_peer() {
    assert_dropped_for(
        &|p, f| {
            let t = p.join();
            let good = trace(&f.scene, &f.camera, &SETTINGS, t, &mut Default::default());
            lie(p, good.clone());
            lie(p, good);
        },
        "worker hostile (thread 1): a second result for task 1",
    );
}

#[test]
fn a_result_for_other_pixels_drops_the_peer() {
    assert_dropped_for_a_lie(
        |t| t.task.rect.x += 1,
        "a result for task 1 covers 32x8 pixels at (1, 0), the task 32x8 at (0, 0)",
    );
}

#[test]
fn a_result_for_other_samples_drops_the_peer() {
    assert_dropped_for_a_lie(
        |t| t.task.samples.end += 1,
        "a result for task 1 has samples 0..17, the task 0..16",
    );
}

#[test]
fn a_result_with_too_few_pixels_drops_the_peer() {
    assert_dropped_for_a_lie(
        |t| t.sum.truncate(t.sum.len() - 1),
        "a result for task 1 has 255 sums and 256 spreads, its 32x8 rectangle needs 256",
    );
}

#[test]
fn a_nan_colour_drops_the_peer_naming_the_pixel() {
    assert_dropped_for_a_lie(
        |t| t.sum[32 * 3 + 5] = [0.5, f32::NAN, 0.5],
        "a result for task 1 has the colour [0.5, NaN, 0.5] at pixel (5, 3)",
    );
}

#[test]
fn an_infinite_spread_drops_the_peer_naming_the_pixel() {
    assert_dropped_for_a_lie(
        |t| t.sum_sq[0] = [f32::INFINITY, 0.0, 0.0],
        "a result for task 1 has the colour [inf, 0.0, 0.0] at pixel (0, 0)",
    );
}

#[test]
fn a_negative_colour_drops_the_peer_naming_the_pixel() {
    assert_dropped_for_a_lie(
        |t| t.sum[255] = [0.0, 0.0, -1.0],
        "a result for task 1 has the colour [0.0, 0.0, -1.0] at pixel (31, 7)",
    );
}

#[test]
fn too_many_threads_drop_the_peer_before_it_gets_work() {
    assert_dropped_for(
        &|p, _| p.loaded(MAX_WORKER_THREADS + 1),
        "worker thread 1: it claims 65537 render threads (at most 65536)",
    );
}

#[test]
fn a_message_only_the_server_sends_drops_the_peer() {
    assert_dropped_for(
        &|p, _| {
            let t = p.join();
            p.send(Message::Trace(t));
        },
        "unexpected Trace message",
    );
}

#[test]
fn a_second_loaded_drops_the_peer() {
    assert_dropped_for(
        &|p, _| {
            p.join();
            p.send(Message::Loaded(Loaded {
                threads: 1,
                host: "again".into(),
            }));
        },
        "unexpected Loaded message",
    );
}

#[test]
fn a_failed_peer_is_dropped_with_its_reason() {
    assert_dropped_for(
        &|p, _| {
            p.join();
            p.send(Message::Failed {
                reason: "out of memory".into(),
            });
        },
        "worker hostile (thread 1): out of memory",
    );
}
