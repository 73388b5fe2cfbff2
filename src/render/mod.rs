//! Rendering: settings, the film of per-pixel sums, the tile kernel and statistics.
//!
//! [`tile::render_tile`] is the unit of work that every transport distributes: a rectangle of
//! pixels and a range of sample indices. Each pixel's value is a pure function of (scene,
//! camera, settings, seed, x, y), so tile order and thread count change no bit of the output.
pub mod analytic;
pub mod convergence;
pub mod error;
pub mod film;
pub mod isa;
pub mod plot;
pub mod settings;
pub mod stats;
pub mod tile;

pub use film::Film;
pub use isa::Isa;
pub use settings::Settings;
pub use stats::RenderStats;
pub use tile::{Rect, TileResult, render_tile};
