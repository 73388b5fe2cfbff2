//! Domain-neutral maths: colours, frames, sampling warps, random numbers and ray offsets.
pub mod frame;
pub mod offset;
pub mod rng;
pub mod sampling;

/// Linear RGB radiance, reflectance or weight.
pub type Rgb = glam::Vec3;
