//! Degenerate input that is repaired or skipped rather than refused: a mesh from the wild
//! often has a few bad vertices among millions of good ones, and the rest should render.
//!
//! What [`repair`] does, in this order, each counted in [`MeshRepairs`]:
//! - a triangle that uses a vertex with a NaN, infinite or huge position (a coordinate beyond
//!   ±[`super::MAX_COORDINATE`]) is dropped (the vertex is
//!   then set to the origin, unused, so every stored position is finite);
//! - a NaN or infinite normal is treated like a zero-length one: replaced by the
//!   area-weighted geometric normal of its triangles;
//! - a NaN or infinite UV becomes (0, 0);
//! - zero-area triangles (collinear or repeated vertices) are counted; they stay in the mesh
//!   but the BVH leaves them out, so they are never hit;
//! - triangles whose UVs span no area give no tangent; a normal or bump map falls back there
//!   to a frame built from the normal. They are counted.
//!
//! The loader reports the counts as warnings naming the file ([`MeshRepairs::warnings`]).
use super::{Location, MeshData};
use glam::{Vec2, Vec3};
use std::path::Path;

/// What a load repaired or skipped.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshRepairs {
    /// Vertices (used by some face) with a NaN, infinite or huge position.
    pub non_finite_positions: usize,
    /// Where the first of them is in the file, and its vertex number (0-based, in file
    /// order), set by the loader.
    pub first_non_finite: Option<(Location, usize)>,
    /// Triangles dropped because they use such a vertex.
    pub dropped_triangles: usize,
    /// Zero-area triangles, kept but never hit.
    pub degenerate_triangles: usize,
    /// Normals that were NaN, infinite or of zero length, replaced by the geometric normal.
    pub replaced_normals: usize,
    /// UVs that were NaN or infinite, set to (0, 0).
    pub replaced_uvs: usize,
    /// Proper triangles whose UVs span no area (no tangent for a normal map).
    pub zero_tangent_triangles: usize,
}

impl MeshRepairs {
    /// One line per kind of repair, starting with the file's path.
    /// `with_maps` includes the zero-tangent count, which only matters under a normal or bump
    /// map.
    pub fn warnings(&self, path: &Path, triangles: usize, with_maps: bool) -> Vec<String> {
        let p = path.display();
        let mut out = Vec::new();
        if self.dropped_triangles > 0 {
            let at = self
                .first_non_finite
                .as_ref()
                .map(|(l, v)| format!(", the first is vertex {v}{}", at_suffix(l)))
                .unwrap_or_default();
            out.push(format!(
                "{p}: skipped {} of {} triangles: they use {} vertices with a NaN, infinite or huge (beyond ±1e12) position{at}",
                self.dropped_triangles,
                triangles + self.dropped_triangles,
                self.non_finite_positions
            ));
        }
        if self.degenerate_triangles > 0 {
            out.push(format!(
                "{p}: skipped {} zero-area (degenerate or collinear) triangles",
                self.degenerate_triangles
            ));
        }
        if self.replaced_normals > 0 {
            out.push(format!(
                "{p}: replaced {} zero-length, NaN or infinite vertex normals by the geometric normal",
                self.replaced_normals
            ));
        }
        if self.replaced_uvs > 0 {
            out.push(format!(
                "{p}: set {} NaN or infinite texture coordinates to (0, 0)",
                self.replaced_uvs
            ));
        }
        if with_maps && self.zero_tangent_triangles > 0 {
            out.push(format!(
                "{p}: {} triangles have texture coordinates of zero area (no tangent): their normal map is applied in a frame built from the normal",
                self.zero_tangent_triangles
            ));
        }
        out
    }
}

/// ` (line 12)`, ` (byte 345)` or nothing.
fn at_suffix(l: &Location) -> String {
    match (l.line, l.byte) {
        (Some(line), _) => format!(" (line {line})"),
        (None, Some(byte)) => format!(" (byte {byte})"),
        _ => String::new(),
    }
}

/// Repairs `mesh` in place (see the module doc). Indices must already be in range. Returns
/// false if no triangle is left.
pub(super) fn repair(mesh: &mut MeshData) -> bool {
    let bad: Vec<bool> = mesh
        .positions
        .iter()
        .map(|&p| !super::position_in_range(p))
        .collect();
    let r = &mut mesh.repairs;
    if bad.iter().any(|&b| b) {
        let mut used_bad = vec![false; bad.len()];
        let before = mesh.triangles.len();
        let mut keep = Vec::with_capacity(before);
        for t in &mesh.triangles {
            let drop = t.iter().any(|&i| bad[i as usize]);
            if drop {
                for &i in t {
                    used_bad[i as usize] |= bad[i as usize];
                }
            }
            keep.push(!drop);
        }
        let mut k = keep.iter();
        mesh.triangles
            .retain(|_| *k.next().expect("one flag per triangle"));
        if let Some(parts) = mesh.parts.as_mut() {
            let mut k = keep.iter();
            parts
                .of_triangle
                .retain(|_| *k.next().expect("one flag per triangle"));
        }
        r.dropped_triangles = before - mesh.triangles.len();
        r.non_finite_positions = used_bad.iter().filter(|&&b| b).count();
        for (p, &b) in mesh.positions.iter_mut().zip(&bad) {
            if b {
                *p = Vec3::ZERO;
            }
        }
    }
    if let Some(normals) = mesh.normals.as_mut() {
        for n in normals.iter_mut() {
            if !n.is_finite() {
                *n = Vec3::ZERO;
            }
            if n.length_squared() == 0.0 {
                r.replaced_normals += 1;
            }
        }
    }
    if let Some(uvs) = mesh.uvs.as_mut() {
        for uv in uvs.iter_mut().filter(|uv| !uv.is_finite()) {
            *uv = Vec2::ZERO;
            r.replaced_uvs += 1;
        }
    }
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| mesh.positions[i as usize].as_dvec3());
        if (b - a).cross(c - a).length_squared() == 0.0 {
            r.degenerate_triangles += 1;
        } else if let Some(uvs) = &mesh.uvs {
            let [a, b, c] = t.map(|i| uvs[i as usize].as_dvec2());
            if (b - a).perp_dot(c - a) == 0.0 {
                r.zero_tangent_triangles += 1;
            }
        }
    }
    !mesh.triangles.is_empty()
}
