//! Area lights: emissive quads, spheres and meshes, sampled uniformly by area.
//!
//! Any object becomes an area light by giving it an `emission`:
//! ```toml
//! [[objects]]
//! type = "quad"
//! corner = [-0.5, 1.99, -0.5]
//! edge_u = [1, 0, 0]
//! edge_v = [0, 0, 1]
//! material = "white"
//! emission = [17, 12, 4]   # radiance
//! two_sided = false        # emit from the front face only (default)
//! samples = 16             # Whitted light samples per shading point
//! emission_map = "glow"    # optional: a texture (sRGB) that multiplies the emission
//! ```
//!
//! With an `emission_map` the radiance at a point is `emission × map(uv)`, the map looked up
//! at the surface's UV: where a ray hits the light and where next-event estimation samples it
//! (the sample's UV comes with its point), so both estimators see the same radiance and MIS
//! stays unbiased. The sampling density stays uniform by area; only the light's power, which
//! picks lights, uses the map's mean over the surface (estimated from a fixed 8×8 grid of
//! surface points: any positive estimate keeps the pick unbiased, since the same probability
//! weighs both estimators). An emitter without a map evaluates no texture.
use super::{Distribution1D, LightSample};
use crate::math::Rgb;
use crate::math::sampling::{uniform_sphere, uniform_triangle};
use crate::texture::Texture;
use glam::{Vec2, Vec3};

/// The emitting surface, in world space.
pub enum EmitterShape {
    Quad {
        corner: Vec3,
        edge_u: Vec3,
        edge_v: Vec3,
        n: Vec3,
    },
    Sphere {
        center: Vec3,
        radius: f32,
    },
    /// World-space triangles, chosen by area.
    Triangles {
        tris: Vec<[Vec3; 3]>,
        pick: Distribution1D,
        /// The UVs of each triangle's corners, in the order of `tris` (empty unless the light
        /// has an emission map).
        uvs: Vec<[Vec2; 3]>,
    },
}

/// A diffuse emitter of constant radiance, or of radiance times a texture.
pub struct AreaLight {
    pub shape: EmitterShape,
    pub radiance: Rgb,
    /// The emission map, if any, and its mean over the surface (for the power).
    map: Option<Box<(Texture, Rgb)>>,
    pub two_sided: bool,
    pub samples: u32,
    pub area: f32,
    /// Unit normals of `EmitterShape::Triangles`, precomputed (empty for other shapes).
    tri_normals: Vec<Vec3>,
}

impl AreaLight {
    /// `None` when the shape has no area.
    pub fn new(shape: EmitterShape, radiance: Rgb, two_sided: bool, samples: u32) -> Option<Self> {
        let area = match &shape {
            EmitterShape::Quad { edge_u, edge_v, .. } => edge_u.cross(*edge_v).length(),
            EmitterShape::Sphere { radius, .. } => 4.0 * std::f32::consts::PI * radius * radius,
            EmitterShape::Triangles { tris, .. } => tris
                .iter()
                .map(|t| 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length())
                .sum(),
        };
        let tri_normals = match &shape {
            EmitterShape::Triangles { tris, .. } => tris
                .iter()
                .map(|t| (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero())
                .collect(),
            _ => Vec::new(),
        };
        (area.is_normal()).then_some(AreaLight {
            shape,
            radiance,
            map: None,
            two_sided,
            samples: samples.max(1),
            area,
            tri_normals,
        })
    }

    /// The light with emission map `map`: its radiance at a point is `radiance ×
    /// map(uv, p)`. A mesh's shape must carry its triangles' UVs.
    pub fn with_map(mut self, map: Texture) -> Self {
        // The mean over the surface, from the points of an 8×8 grid of sample squares.
        const GRID: u32 = 8;
        let mut sum = Rgb::ZERO;
        for k in 0..GRID * GRID {
            let u = Vec2::new(
                ((k % GRID) as f32 + 0.5) / GRID as f32,
                ((k / GRID) as f32 + 0.5) / GRID as f32,
            );
            let (p, _, uv) = self.sample_point(u, true);
            sum += map.eval(uv, p);
        }
        let mean = sum / (GRID * GRID) as f32;
        self.map = Some(Box::new((map, mean)));
        self
    }

    /// Whether the light has an emission map.
    pub fn has_map(&self) -> bool {
        self.map.is_some()
    }

    /// Radiance leaving the light at a point `p` with normal `n` and surface coordinates `uv`
    /// towards `w` (unit).
    #[inline]
    pub fn emitted(&self, n: Vec3, w: Vec3, uv: Vec2, p: Vec3) -> Rgb {
        if self.two_sided || n.dot(w) > 0.0 {
            match &self.map {
                None => self.radiance,
                Some(m) => self.radiance * m.0.eval(uv, p),
            }
        } else {
            Rgb::ZERO
        }
    }

    pub fn power(&self) -> f32 {
        let sides = if self.two_sided { 2.0 } else { 1.0 };
        let radiance = match &self.map {
            None => self.radiance,
            Some(m) => self.radiance * m.1,
        };
        sides * std::f32::consts::PI * self.area * radiance.element_sum() / 3.0
    }

    /// A uniform point on the surface, its normal and (with `want_uv`, else zero) its UV as a
    /// ray hitting it there sees it.
    #[inline(always)]
    pub(super) fn sample_point(&self, u: Vec2, want_uv: bool) -> (Vec3, Vec3, Vec2) {
        match &self.shape {
            EmitterShape::Quad {
                corner,
                edge_u,
                edge_v,
                n,
            } => (*corner + *edge_u * u.x + *edge_v * u.y, *n, u),
            EmitterShape::Sphere { center, radius } => {
                let n = uniform_sphere(u);
                let uv = if want_uv {
                    crate::geometry::sphere::uv_of(n.into())
                } else {
                    Vec2::ZERO
                };
                (*center + n * *radius, n, uv)
            }
            EmitterShape::Triangles { tris, pick, uvs } => {
                let (i, _, ux) = pick.sample(u.x);
                let t = &tris[i];
                let b = uniform_triangle(Vec2::new(ux, u.y));
                let b0 = 1.0 - b.x - b.y;
                let p = t[0] * b0 + t[1] * b.x + t[2] * b.y;
                let uv = match uvs.get(i) {
                    Some(c) if want_uv => c[0] * b0 + c[1] * b.x + c[2] * b.y,
                    _ => Vec2::ZERO,
                };
                (p, self.tri_normals[i], uv)
            }
        }
    }

    /// Samples a point uniformly by area and converts its density to solid angle at `p_ref`.
    #[inline]
    pub fn sample(&self, p_ref: Vec3, u: Vec2) -> Option<LightSample> {
        let (p, n, uv) = self.sample_point(u, self.map.is_some());
        let d = p - p_ref;
        let d2 = d.length_squared();
        if d2 <= 0.0 || d2.is_nan() {
            return None;
        }
        let dist = d2.sqrt();
        let wi = d / dist;
        let cos_l = n.dot(-wi);
        let li = self.emitted(n, -wi, uv, p);
        if li == Rgb::ZERO || cos_l == 0.0 {
            return None;
        }
        let pdf = d2 / (cos_l.abs() * self.area);
        if !pdf.is_finite() {
            return None;
        }
        Some(LightSample {
            p,
            n,
            wi,
            dist,
            li,
            pdf,
            delta: false,
        })
    }

    /// Solid-angle density of [`AreaLight::sample`] for a point at distance `dist` whose
    /// normal makes cosine `cos_l` with the direction back to the reference point.
    #[inline]
    pub fn pdf(&self, dist: f32, cos_l: f32) -> f32 {
        if cos_l == 0.0 {
            0.0
        } else {
            dist * dist / (cos_l.abs() * self.area)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quad_samples_integrate_to_the_analytic_irradiance() {
        // A unit-radiance square of side 2 centred 1 above a point, facing it: the
        // irradiance at the point is ∫ L cos dω, known in closed form for a rectangle:
        // E = 4 · atan(1 / sqrt(3)) · ... ; instead compare with a fine quadrature.
        let light = AreaLight::new(
            EmitterShape::Quad {
                corner: Vec3::new(-1.0, 1.0, -1.0),
                edge_u: Vec3::new(2.0, 0.0, 0.0),
                edge_v: Vec3::new(0.0, 0.0, 2.0),
                n: Vec3::new(0.0, -1.0, 0.0),
            },
            Rgb::ONE,
            false,
            1,
        )
        .unwrap();
        let n = 400;
        let mut e = 0.0f64;
        for i in 0..n * n {
            let u = Vec2::new(
                ((i % n) as f32 + 0.5) / n as f32,
                ((i / n) as f32 + 0.5) / n as f32,
            );
            let s = light.sample(Vec3::ZERO, u).unwrap();
            e += (s.li.x * s.wi.y / s.pdf) as f64;
        }
        e /= (n * n) as f64;
        // Closed form for a square of half-side a at height h over its centre:
        // E = 4·L·(a/√(a²+h²))·atan(a/√(a²+h²)) with a = h = 1.
        let k = 1.0 / 2f64.sqrt();
        let exact = 4.0 * k * k.atan();
        assert!((e - exact).abs() < 1e-3, "{e} vs {exact}");
        // The back face emits nothing.
        assert!(
            light
                .sample(Vec3::new(0.0, 2.0, 0.0), Vec2::splat(0.5))
                .is_none()
        );
    }
}
