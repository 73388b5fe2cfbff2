//! In-process renders: the server loop on the calling thread, workers on threads.
use super::local::{LocalServer, LocalWorker};
use super::protocol::Load;
use super::report::DistReport;
use super::server::{ServeError, ServeOptions, serve};
use super::worker::{Preloaded, run_worker};
use crate::render::{Film, RenderStats, Settings};
use crate::scene::{Camera, Scene};

/// Renders with one in-process worker of `threads` render threads: `distray render`'s path.
pub fn render_local(
    scene: &Scene,
    camera: &Camera,
    settings: &Settings,
    threads: usize,
    progress: &dyn Fn(u64),
) -> Result<(Film, RenderStats), ServeError> {
    let samples = |n: u64, _: f64| progress(n);
    let opts = ServeOptions::plain(&samples);
    let (film, report) = render_local_workers(scene, camera, settings, &[threads], &opts)?;
    Ok((film, RenderStats::new(settings, &report)))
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
        settings: *settings,
        files: Vec::new(),
    };
    let source = Preloaded { scene, camera };
    std::thread::scope(|s| {
        for (w, t) in workers {
            let source = &source;
            s.spawn(move || {
                let LocalWorker {
                    mut link,
                    inbox_tx,
                    inbox,
                } = w;
                if let Err(e) = run_worker(&mut link, &inbox_tx, &inbox, source, t) {
                    eprintln!("distray: local worker: {e}");
                }
            });
        }
        serve(&mut server, &load, opts)
    })
}
