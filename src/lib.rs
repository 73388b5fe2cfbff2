//! distray: a distributed, physically based ray tracer.
//!
//! The library is organised by domain, one concept per file:
//! - [`math`] holds frames, sampling warps, deterministic random numbers, robust ray offsets;
//! - [`scene`] holds the plain scene description parsed from TOML (with file:line) and the
//!   render-time [`scene::Scene`] built from it;
//! - [`geometry`] holds shapes, the watertight triangle test and the two-level BVH;
//! - [`mesh`] holds OBJ and PLY loaders;
//! - [`material`] holds BSDFs;
//! - [`texture`] holds image, checker and noise textures;
//! - [`light`] holds point, area and environment lights;
//! - [`integrator`] holds the Whitted and path integrators, which know nothing of distribution;
//! - [`render`] holds the film, the tile kernel and statistics;
//! - [`dist`] holds the protocol, its transports (in-process, TCP, MPI) and the server and
//!   worker loops that every render goes through;
//! - [`image`] holds PNG/EXR output and image comparison;
//! - [`cli`] holds the command-line front end that the thin binary calls.
#![forbid(unsafe_code)]

pub mod cli;
pub mod dist;
#[doc(hidden)]
pub mod fuzzing;
pub mod geometry;
pub mod image;
pub mod integrator;
pub mod light;
pub mod material;
pub mod math;
pub mod mesh;
pub mod render;
pub mod scene;
pub mod texture;
