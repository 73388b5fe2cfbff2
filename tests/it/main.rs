// The tests may use std's transcendental functions (clippy.toml forbids them in the crate).
#![allow(clippy::disallowed_methods)]
//! The integration tests, built as one target: each file of this folder is a module, so the
//! suite links once instead of once per file. Run one file's tests with a filter, e.g.
//! `cargo test --profile ci --test it distributed::`.

mod common;

mod alpha;
mod analytic_scenes;
mod cameras;
mod checkpoint;
mod cli;
mod confinement;
mod converge;
mod cornell_golden;
mod distributed;
mod emission_maps;
mod error_tracking;
mod faults;
mod fetch;
#[cfg(feature = "fuzzing")]
mod fuzz_corpus;
mod geometry;
mod gltf;
mod gltf_normal_maps;
mod hostile_peer;
mod image_io;
mod integrators;
mod isa;
mod load;
mod mesh_loading;
mod normal_maps;
mod obj_materials;
mod pbr;
mod punctual_lights;
mod scaling_model;
mod scene_errors;
mod seed_golden;
mod seed_scenes;
mod stability;
mod textures;
