//! Lights: the triangles of an emissive mesh and the point, spot and directional lights
//! (after the area lights, in listed order). The environment is built in `environment.rs`.
use super::keys::foreign_key;
use super::{Builder, rgb, to_render_space};
use crate::geometry::Accel;
use crate::light::{DirectionalLight, Distribution1D, EmitterShape, Light, PointLight, SpotLight};
use crate::math::Rgb;
use crate::mesh::MeshData;
use crate::scene::desc::{LightDesc, LightKind, ObjectDesc, read_point};
use crate::scene::error::SceneError;
use crate::scene::render_scene::SceneInfo;
use glam::{Affine3A, DAffine3, DVec3, Vec3, Vec3A};
use toml::Spanned;

impl Builder<'_> {
    /// The render-space triangles of emissive mesh `data` placed by `xf` (`xf64` unrounded,
    /// which places the vertices), each facing the side that the hit's front face is (so the
    /// light's sampled side matches); with `mapped` (an emission map) also their corners' UVs,
    /// swapped with the corners, which the mesh must have.
    pub(super) fn triangle_emitter(
        &self,
        o: &Spanned<ObjectDesc>,
        data: &MeshData,
        xf: &Affine3A,
        xf64: &DAffine3,
        mapped: bool,
    ) -> Result<EmitterShape, SceneError> {
        let nt = xf.inverse().matrix3.transpose();
        let mesh_uvs = match (&data.uvs, mapped) {
            (_, false) => None,
            (Some(uvs), true) => Some(uvs),
            (None, true) => {
                return Err(self.err(
                    o,
                    "`emission_map` needs texture coordinates, and this mesh has none",
                ));
            }
        };
        let mut uvs = Vec::new();
        let tris: Vec<[Vec3; 3]> = data
            .triangles
            .iter()
            .map(|t| {
                let mut c = mesh_uvs.map(|m| t.map(|k| m[k as usize]));
                let mut v = t.map(|k| {
                    xf64.transform_point3(data.positions[k as usize].as_dvec3())
                        .as_vec3()
                });
                if xf.matrix3.determinant() < 0.0 {
                    v.swap(1, 2);
                    if let Some(c) = &mut c {
                        c.swap(1, 2);
                    }
                }
                // With vertex normals the front face follows them (as in Scene::intersect),
                // so the light's sampled side must too.
                if let Some(n) = &data.normals {
                    let avg: Vec3 = t.iter().map(|&k| n[k as usize]).sum();
                    let avg = Vec3::from(nt * Vec3A::from(avg));
                    if (v[1] - v[0]).cross(v[2] - v[0]).dot(avg) < 0.0 {
                        v.swap(1, 2);
                        if let Some(c) = &mut c {
                            c.swap(1, 2);
                        }
                    }
                }
                uvs.extend(c);
                v
            })
            .collect();
        let pick = Distribution1D::new(
            tris.iter()
                .map(|t| (t[1] - t[0]).cross(t[2] - t[0]).length()),
        )
        .ok_or_else(|| self.err(o, "an emissive mesh needs triangles with area"))?;
        Ok(EmitterShape::Triangles { tris, pick, uvs })
    }

    /// Appends the scene's `[[lights]]` (point, spot and directional) to `lights`, in listed
    /// order. A key of another light type is an error at the table's line.
    pub(super) fn punctual_lights(
        &self,
        lights: &mut Vec<Light>,
        info: &mut SceneInfo,
    ) -> Result<(), SceneError> {
        for l in &self.parsed.desc.lights {
            let ld = l.get_ref();
            let present = [
                ("position", ld.position.is_some()),
                ("intensity", ld.intensity.is_some()),
                ("direction", ld.direction.is_some()),
                ("look_at", ld.look_at.is_some()),
                ("inner_cone", ld.inner_cone.is_some()),
                ("outer_cone", ld.outer_cone.is_some()),
                ("irradiance", ld.irradiance.is_some()),
            ];
            let allowed: &[&str] = match ld.kind {
                LightKind::Point => &["position", "intensity"],
                LightKind::Spot => &[
                    "position",
                    "intensity",
                    "direction",
                    "look_at",
                    "inner_cone",
                    "outer_cone",
                ],
                LightKind::Directional => &["direction", "irradiance"],
            };
            if let Some(key) = foreign_key(&present, allowed) {
                let kind = ld.kind.name();
                return Err(self.err(l, format!("a {kind} light takes no `{key}`")));
            }
            let light = match ld.kind {
                LightKind::Point => Light::Point(self.point_light(l)?),
                LightKind::Spot => Light::Spot(self.spot_light(l)?),
                LightKind::Directional => Light::Directional(self.directional_light(l)?),
            };
            match light {
                Light::Spot(_) => info.spot_lights += 1,
                Light::Directional(_) => info.directional_lights += 1,
                _ => info.point_lights += 1,
            }
            lights.push(light);
        }
        Ok(())
    }

    /// The render-space position and intensity of a point or spot light. Irradiance falls
    /// as 1/r², so the intensity scales as a length squared.
    fn position_and_intensity(&self, l: &Spanned<LightDesc>) -> Result<(Vec3, Rgb), SceneError> {
        let ld = l.get_ref();
        let kind = ld.kind.name();
        let (Some(position), Some(intensity)) = (ld.position, ld.intensity) else {
            return Err(self.err(
                l,
                format!("a {kind} light needs `position` and `intensity`"),
            ));
        };
        let i = rgb(intensity);
        if !i.is_finite() || i.min_element() < 0.0 || !DVec3::from(position).is_finite() {
            return Err(self.err(
                l,
                format!(
                    "a {kind} light needs a finite position and a finite, non-negative intensity"
                ),
            ));
        }
        let s2 = self.scale * self.scale;
        Ok((
            to_render_space(read_point(position), self.origin, self.scale),
            rgb(intensity.map(|i| (i as f64 * s2) as f32)),
        ))
    }

    fn point_light(&self, l: &Spanned<LightDesc>) -> Result<PointLight, SceneError> {
        let (position, intensity) = self.position_and_intensity(l)?;
        Ok(PointLight {
            position,
            intensity,
        })
    }

    /// A spot light; its axis from `direction` or from `look_at` (in f64, before rounding:
    /// render space only translates and scales, so directions are unchanged).
    fn spot_light(&self, l: &Spanned<LightDesc>) -> Result<SpotLight, SceneError> {
        let ld = l.get_ref();
        let (position, intensity) = self.position_and_intensity(l)?;
        let direction = match (ld.direction, ld.look_at) {
            (Some(d), None) => Vec3::from(d),
            (None, Some(t)) => (read_point(t) - read_point(ld.position.unwrap_or_default()))
                .normalize_or_zero()
                .as_vec3(),
            _ => {
                return Err(self.err(l, "a spot light needs `direction` or `look_at`, not both"));
            }
        };
        let inner = ld.inner_cone.unwrap_or(0.0).to_radians();
        let outer = ld.outer_cone.unwrap_or(45.0).to_radians();
        SpotLight::new(position, direction, intensity, inner, outer).map_err(|m| self.err(l, m))
    }

    /// A directional light. Its irradiance does not scale into render space: it has no
    /// distance falloff.
    fn directional_light(&self, l: &Spanned<LightDesc>) -> Result<DirectionalLight, SceneError> {
        let ld = l.get_ref();
        let (Some(direction), Some(irradiance)) = (ld.direction, ld.irradiance) else {
            return Err(self.err(l, "a directional light needs `direction` and `irradiance`"));
        };
        DirectionalLight::new(Vec3::from(direction), rgb(irradiance)).map_err(|m| self.err(l, m))
    }
}

/// Gives each directional light the radius of a sphere about the scene, for its power (see
/// [`DirectionalLight::power`]): the sphere about the bounds of the bounded shapes and the
/// camera (render space's origin), at least 1 (about the camera's distance to its `look_at`
/// in render space), so an unbounded scene still picks its directional lights.
pub(super) fn fit_directional_lights(lights: &mut [Light], accel: &Accel) {
    let b = accel.bounds();
    let (lo, hi) = (
        Vec3::from(b.min).min(Vec3::ZERO),
        Vec3::from(b.max).max(Vec3::ZERO),
    );
    let radius = 0.5 * (hi - lo).length();
    let radius = if radius.is_finite() {
        radius.max(1.0)
    } else {
        1.0
    };
    for l in lights {
        if let Light::Directional(d) = l {
            d.scene_radius = radius;
        }
    }
}
