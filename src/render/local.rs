//! Local rendering on a pool of threads pulling tiles from a shared counter.
use super::film::Film;
use super::settings::Settings;
use super::stats::RenderStats;
use super::tile::{Rect, render_tile};
use crate::integrator::Scratch;
use crate::scene::{Camera, Scene};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Tile side in pixels.
pub const TILE: u32 = 16;

/// Renders the whole image with `threads` threads; `progress` is told of each finished tile's
/// camera samples.
pub fn render_local(
    scene: &Scene,
    camera: &Camera,
    settings: &Settings,
    threads: usize,
    progress: &(dyn Fn(u64) + Sync),
) -> (Film, RenderStats) {
    let start = std::time::Instant::now();
    let tiles = Rect::tiles(settings.width, settings.height, TILE);
    let next = AtomicUsize::new(0);
    let film = Mutex::new(Film::new(settings.width, settings.height));
    let totals = Mutex::new((0u64, 0u64));
    std::thread::scope(|s| {
        for _ in 0..threads.max(1) {
            s.spawn(|| {
                let mut scratch = Scratch::default();
                let (mut rays, mut nans) = (0u64, 0u64);
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&rect) = tiles.get(i) else { break };
                    let r =
                        render_tile(scene, camera, settings, rect, 0..settings.spp, &mut scratch);
                    rays += r.rays;
                    nans += r.nan_samples;
                    film.lock()
                        .expect("no thread panics holding the film")
                        .add(&r);
                    progress(rect.pixel_count() * settings.spp as u64);
                }
                let mut t = totals.lock().expect("totals");
                t.0 += rays;
                t.1 += nans;
            });
        }
    });
    let (rays, nans) = totals.into_inner().expect("totals");
    let stats = RenderStats::new(
        settings,
        start.elapsed().as_secs_f64(),
        rays,
        nans,
        threads.max(1),
    );
    (film.into_inner().expect("film"), stats)
}
