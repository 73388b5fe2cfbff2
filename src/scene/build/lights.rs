//! Lights: the triangles of an emissive mesh and the point lights (after the area lights, in
//! listed order). The environment is built in `environment.rs`.
use super::{Builder, rgb, to_render_space};
use crate::light::{Distribution1D, EmitterShape, Light, PointLight};
use crate::mesh::MeshData;
use crate::scene::desc::{ObjectDesc, read_point};
use crate::scene::error::SceneError;
use crate::scene::render_scene::SceneInfo;
use glam::{Affine3A, DAffine3, DVec3, Vec3, Vec3A};
use toml::Spanned;

impl Builder<'_> {
    /// The render-space triangles of emissive mesh `data` placed by `xf` (`xf64` unrounded,
    /// which places the vertices), each facing the side that the hit's front face is (so the
    /// light's sampled side matches).
    pub(super) fn triangle_emitter(
        &self,
        o: &Spanned<ObjectDesc>,
        data: &MeshData,
        xf: &Affine3A,
        xf64: &DAffine3,
    ) -> Result<EmitterShape, SceneError> {
        let nt = xf.inverse().matrix3.transpose();
        let tris: Vec<[Vec3; 3]> = data
            .triangles
            .iter()
            .map(|t| {
                let mut v = t.map(|k| {
                    xf64.transform_point3(data.positions[k as usize].as_dvec3())
                        .as_vec3()
                });
                if xf.matrix3.determinant() < 0.0 {
                    v.swap(1, 2);
                }
                // With vertex normals the front face follows them (as in Scene::intersect),
                // so the light's sampled side must too.
                if let Some(n) = &data.normals {
                    let avg: Vec3 = t.iter().map(|&k| n[k as usize]).sum();
                    let avg = Vec3::from(nt * Vec3A::from(avg));
                    if (v[1] - v[0]).cross(v[2] - v[0]).dot(avg) < 0.0 {
                        v.swap(1, 2);
                    }
                }
                v
            })
            .collect();
        let pick = Distribution1D::new(
            tris.iter()
                .map(|t| (t[1] - t[0]).cross(t[2] - t[0]).length()),
        )
        .ok_or_else(|| self.err(o, "an emissive mesh needs triangles with area"))?;
        Ok(EmitterShape::Triangles { tris, pick })
    }

    /// Appends the scene's point lights to `lights`.
    pub(super) fn point_lights(
        &self,
        lights: &mut Vec<Light>,
        info: &mut SceneInfo,
    ) -> Result<(), SceneError> {
        for l in &self.parsed.desc.lights {
            let ld = l.get_ref();
            let intensity = rgb(ld.intensity);
            if !intensity.is_finite()
                || intensity.min_element() < 0.0
                || !DVec3::from(ld.position).is_finite()
            {
                return Err(self.err(
                    l,
                    "a point light needs a finite position and a finite, non-negative intensity",
                ));
            }
            // Irradiance falls as 1/r², so the intensity scales as a length squared.
            let s2 = self.scale * self.scale;
            lights.push(Light::Point(PointLight {
                position: to_render_space(read_point(ld.position), self.origin, self.scale),
                intensity: rgb(ld.intensity.map(|i| (i as f64 * s2) as f32)),
            }));
            info.point_lights += 1;
        }
        Ok(())
    }
}
