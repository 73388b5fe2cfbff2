//! The render kernel: [`settings`], the [`film`] of per-pixel sums with its statistics (each
//! pixel's mean and variance, the estimated relMSE) and [`Rect`], the [`tile`] kernel, and
//! the instruction-set level it runs at ([`isa`]). It knows nothing of distribution, studies
//! or reports.
//!
//! [`tile::render_tile`] is the unit of work that every transport distributes: a rectangle of
//! pixels and a range of sample indices. Each pixel's value is a pure function of (scene,
//! camera, settings, seed, x, y), so tile order and thread count change no bit of the output.
pub mod film;
pub mod isa;
pub mod settings;
pub mod tile;

#[cfg(test)]
mod environment_tests;

pub use film::{Film, Rect};
pub use isa::Isa;
pub use settings::Settings;
pub use tile::{TileResult, render_tile};
