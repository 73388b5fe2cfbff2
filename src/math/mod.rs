//! Domain-neutral maths: colours, frames, sampling warps, random numbers and ray offsets, and
//! (for tests) chi-square sampling tests.
#[cfg(test)]
pub(crate) mod chi2;
pub mod frame;
pub mod offset;
pub mod rng;
pub mod sampling;

/// Linear RGB radiance, reflectance or weight.
pub type Rgb = glam::Vec3;
