//! One mesh primitive to triangles: its mode (TRIANGLES, TRIANGLE_STRIP or TRIANGLE_FAN; points
//! and lines are skipped by the caller), its indices (or none) and its POSITION, NORMAL,
//! TEXCOORD_0, COLOR_0 and TANGENT attributes.
//!
//! glTF's texture coordinates have `v` running down the image, distray's (as OBJ's) up, so `v`
//! becomes `1 − v`. Without NORMAL the primitive is flat-shaded, as the spec requires: distray
//! then shades with the geometric normal. TANGENT (VEC4: xyz the tangent, w the handedness)
//! frames the material's normal map; a non-finite tangent becomes zero (that vertex falls back
//! to the UVs' frame) and `w` becomes its sign, 1 unless negative.
use super::accessor::{read, read_indices};
use super::error::GltfError;
use super::source::Source;
use ::gltf::mesh::{Mode, Semantic};
use glam::{Vec2, Vec3};
use std::path::Path;

/// A primitive's triangles and vertices.
pub struct Piece {
    pub positions: Vec<Vec3>,
    pub normals: Option<Vec<Vec3>>,
    pub uvs: Option<Vec<Vec2>>,
    /// COLOR_0 (RGB or RGBA, alpha dropped), each channel clamped to [0, 1] (NaN to 1).
    pub colors: Option<Vec<[f32; 3]>>,
    /// TANGENT: xyz (zero if not finite) and the handedness ±1.
    pub tangents: Option<Vec<[f32; 4]>>,
    pub triangles: Vec<[u32; 3]>,
}

/// Whether a mode has area (the others are points and lines).
pub fn has_area(mode: Mode) -> bool {
    matches!(
        mode,
        Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
    )
}

/// Reads primitive `prim`, at JSON pointer `at`.
pub fn read_piece(
    src: &Source,
    path: &Path,
    prim: &::gltf::Primitive,
    at: &str,
) -> Result<Piece, GltfError> {
    let attr = |name: &str| format!("{at}/attributes/{name}");
    let pos = prim.get(&Semantic::Positions).ok_or_else(|| {
        GltfError::at(
            path,
            format!("{at}/attributes"),
            "a primitive without POSITION",
        )
    })?;
    let p = read(src, path, &pos, &attr("POSITION"), &[3])?;
    let n = p.count();
    let positions: Vec<Vec3> = (0..n).map(|i| Vec3::from(p.get::<3>(i))).collect();
    let same_count = |a: &::gltf::Accessor, name: &str| {
        if a.count() == n {
            Ok(())
        } else {
            Err(GltfError::at(
                path,
                attr(name),
                format!("{} elements, but POSITION has {n}", a.count()),
            ))
        }
    };
    let normals = match prim.get(&Semantic::Normals) {
        Some(a) => {
            same_count(&a, "NORMAL")?;
            let v = read(src, path, &a, &attr("NORMAL"), &[3])?;
            Some((0..n).map(|i| Vec3::from(v.get::<3>(i))).collect())
        }
        None => None,
    };
    let uvs = match prim.get(&Semantic::TexCoords(0)) {
        Some(a) => {
            same_count(&a, "TEXCOORD_0")?;
            let v = read(src, path, &a, &attr("TEXCOORD_0"), &[2])?;
            Some(
                (0..n)
                    .map(|i| {
                        let [u, w] = v.get::<2>(i);
                        Vec2::new(u, 1.0 - w)
                    })
                    .collect(),
            )
        }
        None => None,
    };
    let colors = match prim.get(&Semantic::Colors(0)) {
        Some(a) => {
            same_count(&a, "COLOR_0")?;
            let v = read(src, path, &a, &attr("COLOR_0"), &[3, 4])?;
            let unit = |c: f32| if c.is_nan() { 1.0 } else { c.clamp(0.0, 1.0) };
            Some((0..n).map(|i| v.get::<3>(i).map(unit)).collect())
        }
        None => None,
    };
    let tangents = match prim.get(&Semantic::Tangents) {
        Some(a) => {
            same_count(&a, "TANGENT")?;
            let v = read(src, path, &a, &attr("TANGENT"), &[4])?;
            Some((0..n).map(|i| tangent(v.get::<4>(i))).collect())
        }
        None => None,
    };
    let indices = match prim.indices() {
        Some(a) => read_indices(src, path, &a, &format!("{at}/indices"), n)?,
        None => (0..n as u32).collect(),
    };
    let triangles = assemble(prim.mode(), &indices);
    Ok(Piece {
        positions,
        normals,
        uvs,
        colors,
        tangents,
        triangles,
    })
}

/// A TANGENT element as distray keeps it: a finite xyz (else zero) and `w` exactly ±1.
fn tangent([x, y, z, w]: [f32; 4]) -> [f32; 4] {
    let t = Vec3::new(x, y, z);
    let t = if t.is_finite() { t } else { Vec3::ZERO };
    [t.x, t.y, t.z, if w < 0.0 { -1.0 } else { 1.0 }]
}

/// The triangles of `mode` over `idx`, counter-clockwise as the spec orders them.
pub fn assemble(mode: Mode, idx: &[u32]) -> Vec<[u32; 3]> {
    match mode {
        Mode::Triangles => idx.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect(),
        // The spec: triangle i is (v_i, v_{i+1+i%2}, v_{i+2-i%2}).
        Mode::TriangleStrip => (0..idx.len().saturating_sub(2))
            .map(|i| [idx[i], idx[i + 1 + i % 2], idx[i + 2 - i % 2]])
            .collect(),
        // The spec: triangle i is (v_{i+1}, v_{i+2}, v_0).
        Mode::TriangleFan => (0..idx.len().saturating_sub(2))
            .map(|i| [idx[i + 1], idx[i + 2], idx[0]])
            .collect(),
        _ => Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strips_and_fans_assemble_as_the_spec_orders_them() {
        let idx = [0, 1, 2, 3, 4];
        assert_eq!(assemble(Mode::Triangles, &idx), [[0, 1, 2]]);
        assert_eq!(
            assemble(Mode::TriangleStrip, &idx),
            [[0, 1, 2], [1, 3, 2], [2, 3, 4]]
        );
        assert_eq!(
            assemble(Mode::TriangleFan, &idx),
            [[1, 2, 0], [2, 3, 0], [3, 4, 0]]
        );
        assert!(assemble(Mode::TriangleStrip, &[0, 1]).is_empty());
        assert!(assemble(Mode::Lines, &idx).is_empty());
    }
}
