//! The tile kernel: camera samples for a rectangle of pixels and a range of sample indices.
use super::film::{PixelSum, Rect, task_spread};
use super::settings::Settings;
use crate::integrator::{Counters, Integrator, IntegratorKind, Scratch};
use crate::math::rng::{SampleRng, stratified};
use crate::scene::{Camera, Scene};
use glam::Vec2;

/// The sums of a tile, and what it cost.
#[derive(Clone, Debug)]
pub struct TileResult {
    /// Row-major within the rectangle.
    pub pixels: Vec<PixelSum>,
    pub rays: u64,
    /// Samples whose radiance was NaN or infinite; they were replaced by zero.
    pub nan_samples: u64,
}

/// Renders samples `samples.start..samples.end` of every pixel of `rect`.
///
/// The film position of sample `s` is stratified on a ⌊√n⌋² grid of the range's n samples for
/// the Whitted integrator (the original system's N×N primary samples, n = spp in a plain
/// render; samples beyond the grid are uniform) and uniform
/// in the pixel square for the path tracer: a box filter either way. Samples are summed in index
/// order.
///
/// The tile runs at the process's instruction-set level ([`super::isa::current`]), which gives
/// the same bytes as every other level.
pub fn render_tile(
    scene: &Scene,
    camera: &Camera,
    settings: &Settings,
    rect: Rect,
    samples: std::ops::Range<u32>,
    scratch: &mut Scratch,
) -> TileResult {
    super::isa::current().run(Tile {
        scene,
        camera,
        settings,
        rect,
        samples,
        scratch,
    })
}

/// [`render_tile`]'s arguments, as the level's entry takes them.
struct Tile<'a> {
    scene: &'a Scene,
    camera: &'a Camera,
    settings: &'a Settings,
    rect: Rect,
    samples: std::ops::Range<u32>,
    scratch: &'a mut Scratch,
}

impl super::isa::Kernel for Tile<'_> {
    type Output = TileResult;
    #[inline(always)]
    fn run(self) -> TileResult {
        let Tile {
            scene,
            camera,
            settings,
            rect,
            samples,
            scratch,
        } = self;
        render_tile_at(scene, camera, settings, rect, samples, scratch)
    }
}

/// [`render_tile`], inlined into each level's entry.
#[inline(always)]
fn render_tile_at(
    scene: &Scene,
    camera: &Camera,
    settings: &Settings,
    rect: Rect,
    samples: std::ops::Range<u32>,
    scratch: &mut Scratch,
) -> TileResult {
    // Whitted stratifies the task's samples on their own grid: for a plain render that is
    // all `spp` of a pixel, and each pass of a progressive render is stratified by itself, so
    // a render stopped after any pass is an unbiased, stratified estimate.
    let max_depth = settings.max_depth;
    let (integrator, grid) = match settings.integrator {
        IntegratorKind::Whitted => (
            Integrator::Whitted { max_depth },
            (samples.len() as f32).sqrt() as u32,
        ),
        IntegratorKind::Path => (Integrator::Path { max_depth }, 0),
        IntegratorKind::Constant => return constant_tile(rect, samples),
    };
    let mut counters = Counters::default();
    let mut nan_samples = 0;
    let mut pixels = Vec::with_capacity(rect.pixel_count() as usize);
    let order = pairing_order(samples.len() as u32, grid);
    let mut values = vec![[0.0f64; 3]; samples.len()];
    for y in rect.y..rect.y + rect.h {
        for x in rect.x..rect.x + rect.w {
            let mut px = PixelSum::default();
            for s in samples.clone() {
                let mut rng = SampleRng::new(settings.seed, x, y, s);
                let j = rng.uniform2();
                let k = s - samples.start;
                let offset = if k < grid * grid {
                    stratified(k, grid, j)
                } else {
                    j
                };
                let film = Vec2::new(x as f32, y as f32) + offset;
                // A thin lens draws its lens point next; a pinhole draws nothing more, so
                // its samples keep their random numbers.
                let lens = if camera.needs_lens_sample() {
                    rng.uniform2()
                } else {
                    Vec2::ZERO
                };
                let ray = camera.ray(film, lens);
                let mut l = integrator.radiance(scene, ray, &mut rng, scratch, &mut counters);
                if !l.is_finite() {
                    nan_samples += 1;
                    l = glam::Vec3::ZERO;
                }
                let v = [l.x as f64, l.y as f64, l.z as f64];
                for (sum, v) in px.sum.iter_mut().zip(v) {
                    *sum += v;
                }
                values[order[k as usize] as usize] = v;
            }
            px.sum_sq = task_spread(&values);
            pixels.push(px);
        }
    }
    TileResult {
        pixels,
        rays: counters.rays,
        nan_samples,
    }
}

/// The position of each of a task's `n` samples in the order in which their differences make
/// the variance estimate ([`super::film`]). The first `grid²` samples (one per stratum of the
/// `grid`×`grid` grid, row by row) come first in boustrophedon order, so consecutive samples
/// lie in neighbouring strata; the independent samples past the grid follow in index order.
pub fn pairing_order(n: u32, grid: u32) -> Vec<u32> {
    (0..n)
        .map(|k| {
            if k < grid * grid {
                let (row, col) = (k / grid, k % grid);
                row * grid + if row % 2 == 0 { col } else { grid - 1 - col }
            } else {
                k
            }
        })
        .collect()
}

/// The benchmark integrator's tile: every sample is 1, with no camera ray.
fn constant_tile(rect: Rect, samples: std::ops::Range<u32>) -> TileResult {
    let n = samples.len() as f64;
    TileResult {
        pixels: vec![
            PixelSum {
                sum: [n; 3],
                sum_sq: [0.0; 3],
            };
            rect.pixel_count() as usize
        ],
        rays: 0,
        nan_samples: 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairs_are_neighbouring_strata_and_every_sample_has_a_place() {
        for (n, grid) in [(36, 6), (9, 3), (10, 3), (64, 8), (7, 0), (25, 5)] {
            let order = pairing_order(n, grid);
            let mut seen = order.clone();
            seen.sort_unstable();
            assert_eq!(seen, (0..n).collect::<Vec<_>>(), "a permutation of 0..{n}");
            // Invert: which sample sits at each position.
            let mut at = vec![0u32; n as usize];
            for (k, &p) in order.iter().enumerate() {
                at[p as usize] = k as u32;
            }
            for pair in at.chunks_exact(2) {
                let (a, b) = (pair[0], pair[1]);
                if a < grid * grid && b < grid * grid {
                    let (ra, ca) = ((a / grid) as i64, (a % grid) as i64);
                    let (rb, cb) = ((b / grid) as i64, (b % grid) as i64);
                    assert_eq!((ra - rb).abs() + (ca - cb).abs(), 1, "{n} {grid}: {a} {b}");
                }
            }
        }
    }
}
