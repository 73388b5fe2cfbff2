//! Single-use meshes, baked into render space and merged into one BVH per vertex layout.
use super::objects::TopLevel;
use crate::geometry::{Instance, Mesh, Shape, accel::TopPrim};
use crate::mesh::MeshData;
use crate::os::alloc::{self, OutOfMemory};
use crate::scene::render_scene::SceneInfo;
use glam::{Affine3A, DAffine3, Vec3, Vec3A};
use std::sync::Arc;

/// Single-use meshes baked into world space and merged into one BVH.
#[derive(Default)]
pub(super) struct MergedMesh {
    data: MeshData,
    objects: Vec<u32>,
}

impl MergedMesh {
    /// Appends `m`, whose triangles belong to `objects[0]`, or with several objects to
    /// `objects[part of the triangle]`. Its vertices are placed by `xf64` (object to render
    /// space, unrounded) and rounded once; `xf` (the same, rounded) maps its normals (by the
    /// inverse transpose) and its tangents (as directions, their handedness flipped by a
    /// mirroring transform, as [`crate::scene::Scene`] does for instances).
    ///
    /// # Errors
    /// [`OutOfMemory`] if the merged arrays cannot grow by `m`'s.
    pub fn append(
        &mut self,
        m: &MeshData,
        xf: &Affine3A,
        xf64: &DAffine3,
        objects: &[u32],
    ) -> Result<(), OutOfMemory> {
        let (v, t) = (m.positions.len(), m.triangles.len());
        let what = || format!("merging a mesh of {v} vertices and {t} triangles");
        let d = &mut self.data;
        alloc::try_reserve(&mut d.positions, v, what)?;
        if m.normals.is_some() {
            alloc::try_reserve(d.normals.get_or_insert_with(Vec::new), v, what)?;
        }
        if m.uvs.is_some() {
            alloc::try_reserve(d.uvs.get_or_insert_with(Vec::new), v, what)?;
        }
        if m.colors.is_some() {
            alloc::try_reserve(d.colors.get_or_insert_with(Vec::new), v, what)?;
        }
        if m.tangents.is_some() {
            alloc::try_reserve(d.tangents.get_or_insert_with(Vec::new), v, what)?;
        }
        alloc::try_reserve(&mut d.triangles, t, what)?;
        alloc::try_reserve(&mut self.objects, t, what)?;
        let base = self.data.positions.len() as u32;
        self.data.positions.extend(
            m.positions
                .iter()
                .map(|&p| xf64.transform_point3(p.as_dvec3()).as_vec3()),
        );
        if let Some(n) = &m.normals {
            let nt = xf.inverse().matrix3.transpose();
            let out = self.data.normals.get_or_insert_with(Vec::new);
            out.extend(
                n.iter()
                    .map(|&v| Vec3::from(nt * Vec3A::from(v)).normalize_or_zero()),
            );
        }
        if let Some(uv) = &m.uvs {
            self.data
                .uvs
                .get_or_insert_with(Vec::new)
                .extend_from_slice(uv);
        }
        if let Some(c) = &m.colors {
            self.data
                .colors
                .get_or_insert_with(Vec::new)
                .extend_from_slice(c);
        }
        // A mirroring transform reverses the winding; swap two corners so that the front
        // face stays the one the normal transform (inverse transpose) maps, as for instances.
        let mirrored = xf.matrix3.determinant() < 0.0;
        if let Some(t) = &m.tangents {
            let w_sign = if mirrored { -1.0 } else { 1.0 };
            self.data
                .tangents
                .get_or_insert_with(Vec::new)
                .extend(t.iter().map(|&[x, y, z, w]| {
                    let t = Vec3::from(xf.matrix3 * Vec3A::new(x, y, z)).normalize_or_zero();
                    [t.x, t.y, t.z, w * w_sign]
                }));
        }
        self.data.triangles.extend(m.triangles.iter().map(|t| {
            let t = t.map(|k| k + base);
            if mirrored { [t[0], t[2], t[1]] } else { t }
        }));
        match (&m.parts, objects) {
            (Some(parts), [_, _, ..]) => self
                .objects
                .extend(parts.of_triangle.iter().map(|&k| objects[k as usize])),
            _ => self
                .objects
                .extend(std::iter::repeat_n(objects[0], m.triangles.len())),
        }
        Ok(())
    }
}

impl TopLevel {
    /// Builds each non-empty merged mesh and adds it as a top-level primitive.
    ///
    /// # Errors
    /// [`OutOfMemory`] if a merged mesh's BVH cannot be built.
    pub(super) fn add_merged(&mut self, info: &mut SceneInfo) -> Result<(), OutOfMemory> {
        for m in std::mem::take(&mut self.merged) {
            if m.data.triangles.is_empty() {
                continue;
            }
            let mesh = Mesh::new(m.data)?;
            info.distinct_meshes += 1;
            info.unique_triangles += mesh.triangle_count();
            info.instanced_triangles += mesh.triangle_count();
            info.bvh_build_seconds += mesh.build_seconds;
            let object = m.objects[0];
            self.prims.push(TopPrim {
                shape: Shape::Instance(Instance {
                    mesh: Arc::new(mesh),
                    transform: None,
                    tri_objects: Some(m.objects),
                    part_objects: None,
                }),
                object,
            });
        }
        Ok(())
    }
}
