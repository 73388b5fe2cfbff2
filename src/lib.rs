//! distray: a distributed, physically based ray tracer.
//!
//! The library is organised by domain, one concept per file. Each module imports only modules
//! on its own rung of this ladder or below it:
//! math, image, os → geometry, material, texture, mesh → light → scene → integrator → render
//! → dist → study → cli.
//! - [`math`] holds frames, sampling warps, deterministic random numbers, robust ray offsets;
//! - [`image`] holds PNG/EXR output and image comparison (RMSE and relMSE);
//! - [`os`] holds OS plumbing: path confinement, host facts, launcher detection and the
//!   atomic file write;
//! - [`geometry`] holds shapes, the watertight triangle test and the two-level BVH;
//! - [`material`] holds BSDFs;
//! - [`texture`] holds image, checker and noise textures;
//! - [`mesh`] holds OBJ and PLY loaders;
//! - [`light`] holds point, area and environment lights;
//! - [`scene`] holds the plain scene description parsed from TOML (with file:line) and the
//!   render-time [`scene::Scene`] built from it;
//! - [`integrator`] holds the Whitted and path integrators, which know nothing of distribution;
//! - [`render`] is the kernel: settings, the film and its statistics, the tile kernel and its
//!   instruction-set dispatch;
//! - [`dist`] holds the protocol, its transports (in-process, TCP, MPI) and the server and
//!   worker loops that every render goes through;
//! - [`study`] holds convergence studies, closed-form images and their plots;
//! - [`cli`] holds the command-line front end that the thin binary calls, and the `--stats`
//!   report.
#![forbid(unsafe_code)]
// Unit tests may use std's transcendental functions as a reference (clippy.toml).
#![cfg_attr(test, allow(clippy::disallowed_methods))]

pub mod cli;
pub mod dist;
#[cfg(feature = "fuzzing")]
#[doc(hidden)]
pub mod fuzzing;
pub mod geometry;
pub mod gltf;
pub mod image;
pub mod integrator;
pub mod light;
pub mod material;
pub mod math;
pub mod mesh;
pub mod os;
pub mod render;
pub mod scene;
pub mod study;
pub mod texture;
