//! Geometry: the closed set of shapes, the watertight triangle test and the two-level BVH.
//!
//! The top level ([`accel::Accel`]) is an 8-wide BVH ([`bvh8::Bvh8`]) over spheres, quads and
//! mesh instances. Each distinct mesh has its own, with four-triangle SIMD leaves
//! ([`mesh::Mesh`], [`tri_packet::TriPacket`]); rays enter an instance by being transformed
//! into its space. Infinite planes cannot be bounded and are tested beside it.
pub mod accel;
pub mod bvh8;
pub mod collapse;
pub mod lanes;
pub mod mesh;
pub mod plane;
pub mod quad;
pub mod ray;
pub mod sphere;
pub mod tri_packet;
pub mod triangle;

pub use accel::{Accel, Instance, PrimRef, RawHit, Shape};
pub use mesh::Mesh;
pub use plane::Plane;
pub use quad::Quad;
pub use ray::Ray;
pub use sphere::Sphere;
