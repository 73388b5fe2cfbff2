//! In-process renders: the server loop on the calling thread, workers on threads.
use super::local::{LocalServer, LocalWorker};
use super::protocol::Load;
use super::report::DistReport;
use super::server::{ServeError, ServeOptions, serve};
use super::transport::WorkerEvent;
use super::worker::{Preloaded, WorkerError, run_worker};
use crate::render::{Film, Settings};
use crate::scene::{Camera, Scene};

/// Renders with one in-process worker of `threads` render threads, reporting progress in
/// samples.
pub fn render_local(
    scene: &Scene,
    camera: &Camera,
    settings: &Settings,
    threads: usize,
    progress: &dyn Fn(u64),
) -> Result<(Film, DistReport), ServeError> {
    let samples = |n: u64, _: f64| progress(n);
    let opts = ServeOptions::plain(&samples);
    render_local_workers(scene, camera, settings, &[threads], &opts)
}

/// Renders with one in-process worker per entry of `threads`, each with that many threads,
/// served as `opts` says.
pub fn render_local_workers(
    scene: &Scene,
    camera: &Camera,
    settings: &Settings,
    threads: &[usize],
    opts: &ServeOptions<'_>,
) -> Result<(Film, DistReport), ServeError> {
    let mut server = LocalServer::new();
    let workers: Vec<(LocalWorker, usize)> =
        threads.iter().map(|&t| (server.add_worker(), t)).collect();
    let load = Load {
        scene: String::new(),
        camera: String::new(),
        camera_node: String::new(),
        settings: *settings,
        files: Vec::new(),
    };
    let source = Preloaded { scene, camera };
    // Each worker waits for messages until told to stop: kept to release them if the server
    // stops before its first event (the film did not fit in memory), when it knows of none.
    let inboxes: Vec<_> = workers.iter().map(|(w, _)| w.inbox_tx.clone()).collect();
    std::thread::scope(|s| {
        for (w, t) in workers {
            let source = &source;
            s.spawn(move || {
                let LocalWorker {
                    mut link,
                    inbox_tx,
                    inbox,
                } = w;
                match run_worker(&mut link, &inbox_tx, &inbox, source, t) {
                    // The server stopped early and says why itself.
                    Ok(()) | Err(WorkerError::ServerGone(_)) => {}
                    Err(e) => eprintln!("distray: local worker: {e}"),
                }
            });
        }
        let result = serve(&mut server, &load, opts);
        if result.is_err() {
            for inbox in &inboxes {
                let _ = inbox.send(WorkerEvent::ServerGone("the server has stopped".into()));
            }
        }
        result
    })
}
