//! Several samples of one light towards one shading point at once: the Whitted integrator's
//! stratified area-light samples (16 to 1,024 a point in the seed scenes), taken [`LANES`] at
//! a time.
//!
//! One sample is a serial chain of a square root and two divisions, which a core runs at
//! the latency of each; eight independent chains run at its throughput. The arithmetic is
//! laid out by coordinate so the compiler can put the lanes into SIMD registers, and every
//! lane performs the IEEE operations of [`AreaLight::sample`] in its order: lane `k` of
//! [`Light::sample_lanes`] is `Light::sample(p_ref, u[k])`, bit for bit (a test checks it),
//! so batching changes no image.
use super::{AreaLight, EmitterShape, Light, LightSample};
use glam::{Vec2, Vec3};

/// Samples taken together.
pub const LANES: usize = 8;

impl Light {
    /// `out[k] = sample(p_ref, u[k])` for up to [`LANES`] points `u`, `None` past
    /// `u.len()`.
    #[inline]
    pub fn sample_lanes(&self, p_ref: Vec3, u: &[Vec2], out: &mut [Option<LightSample>; LANES]) {
        debug_assert!(u.len() <= LANES);
        match self {
            Light::Area(l) => l.sample_lanes(p_ref, u, out),
            _ => {
                for (k, o) in out.iter_mut().enumerate() {
                    *o = u.get(k).and_then(|&u| self.sample(p_ref, u));
                }
            }
        }
    }
}

impl AreaLight {
    /// [`AreaLight::sample`] for up to [`LANES`] points at once, by coordinate.
    #[inline]
    fn sample_lanes(&self, p_ref: Vec3, u: &[Vec2], out: &mut [Option<LightSample>; LANES]) {
        let mut us = [Vec2::ZERO; LANES];
        us[..u.len()].copy_from_slice(u);
        let want_uv = self.has_map();
        let mut p = [[0.0f32; LANES]; 3];
        let mut n = [[0.0f32; LANES]; 3];
        let mut uv = [Vec2::ZERO; LANES];
        match &self.shape {
            EmitterShape::Quad {
                corner,
                edge_u,
                edge_v,
                n: normal,
            } => {
                // `corner + edge_u·u + edge_v·v`, as `sample_point` adds it.
                for a in 0..3 {
                    for k in 0..LANES {
                        p[a][k] = corner[a] + edge_u[a] * us[k].x + edge_v[a] * us[k].y;
                        n[a][k] = normal[a];
                    }
                }
                uv = us;
            }
            _ => {
                for k in 0..u.len() {
                    let (pk, nk, uvk) = self.sample_point(us[k], want_uv);
                    for a in 0..3 {
                        p[a][k] = pk[a];
                        n[a][k] = nk[a];
                    }
                    uv[k] = uvk;
                }
            }
        }
        // The geometry of every lane; a lane that `sample` rejects early computes values
        // here that are never used.
        let mut d = [[0.0f32; LANES]; 3];
        let mut wi = [[0.0f32; LANES]; 3];
        let mut d2 = [0.0f32; LANES];
        let mut dist = [0.0f32; LANES];
        let mut cos_l = [0.0f32; LANES];
        let mut pdf = [0.0f32; LANES];
        for a in 0..3 {
            for k in 0..LANES {
                d[a][k] = p[a][k] - p_ref[a];
            }
        }
        for k in 0..LANES {
            d2[k] = d[0][k] * d[0][k] + d[1][k] * d[1][k] + d[2][k] * d[2][k];
            dist[k] = d2[k].sqrt();
        }
        for a in 0..3 {
            for k in 0..LANES {
                wi[a][k] = d[a][k] / dist[k];
            }
        }
        for k in 0..LANES {
            cos_l[k] = n[0][k] * -wi[0][k] + n[1][k] * -wi[1][k] + n[2][k] * -wi[2][k];
            pdf[k] = d2[k] / (cos_l[k].abs() * self.area);
        }
        for (k, out) in out.iter_mut().enumerate() {
            *out = None;
            if k >= u.len() || d2[k] <= 0.0 || d2[k].is_nan() {
                continue;
            }
            let p = Vec3::new(p[0][k], p[1][k], p[2][k]);
            let n = Vec3::new(n[0][k], n[1][k], n[2][k]);
            let wi = Vec3::new(wi[0][k], wi[1][k], wi[2][k]);
            let li = self.emitted(n, -wi, uv[k], p);
            if li == crate::math::Rgb::ZERO || cos_l[k] == 0.0 || !pdf[k].is_finite() {
                continue;
            }
            *out = Some(LightSample {
                p,
                n,
                wi,
                dist: dist[k],
                li,
                pdf: pdf[k],
                delta: false,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::light::{Distribution1D, PointLight};
    use crate::math::Rgb;
    use crate::math::rng::SampleRng;

    fn same(a: Option<LightSample>, b: Option<LightSample>) -> bool {
        match (a, b) {
            (None, None) => true,
            (Some(a), Some(b)) => {
                let bits = |s: &LightSample| {
                    [s.p, s.n, s.wi, s.li]
                        .iter()
                        .flat_map(|v| v.to_array())
                        .chain([s.dist, s.pdf])
                        .map(f32::to_bits)
                        .collect::<Vec<_>>()
                };
                bits(&a) == bits(&b) && a.delta == b.delta
            }
            _ => false,
        }
    }

    fn lights() -> Vec<Light> {
        let tri = |o: Vec3| {
            [
                o,
                o + Vec3::new(1.0, 0.0, 0.3),
                o + Vec3::new(0.2, 0.9, -0.4),
            ]
        };
        let tris = vec![
            tri(Vec3::new(0.5, 2.0, 0.0)),
            tri(Vec3::new(-1.0, 1.5, 0.5)),
        ];
        let areas: Vec<f32> = tris
            .iter()
            .map(|t| 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length())
            .collect();
        let shapes = vec![
            EmitterShape::Quad {
                corner: Vec3::new(-0.5, 1.99, -0.5),
                edge_u: Vec3::new(1.0, 0.0, 0.0),
                edge_v: Vec3::new(0.0, 0.0, 1.0),
                n: Vec3::new(0.0, -1.0, 0.0),
            },
            EmitterShape::Sphere {
                center: Vec3::new(0.3, 1.0, -2.0),
                radius: 0.4,
            },
            EmitterShape::Triangles {
                tris,
                pick: Distribution1D::new(areas).unwrap(),
                uvs: Vec::new(),
            },
        ];
        let mut out: Vec<Light> = shapes
            .into_iter()
            .flat_map(|s| {
                let two = matches!(s, EmitterShape::Sphere { .. });
                AreaLight::new(s, Rgb::new(3.0, 2.0, 1.0), two, 36)
            })
            .map(Light::Area)
            .collect();
        out.push(Light::Point(PointLight {
            position: Vec3::new(0.0, 3.0, 0.0),
            intensity: Rgb::splat(5.0),
        }));
        out
    }

    #[test]
    fn every_lane_is_the_single_sample_bit_for_bit() {
        let mut rng = SampleRng::new(1, 2, 3, 4);
        let refs = [
            Vec3::ZERO,
            Vec3::new(0.2, 1.99, 0.1),   // in the quad's plane: no sample
            Vec3::new(0.0, 1.98, 0.0),   // just below it
            Vec3::new(0.3, 1.0, -2.0),   // the sphere's centre
            Vec3::new(-3.0, 5.0, 100.0), // behind the quad: its back face
        ];
        for light in &lights() {
            for &p in &refs {
                for len in [1usize, 3, LANES] {
                    let mut u = [Vec2::ZERO; LANES];
                    for v in &mut u[..len] {
                        *v = rng.uniform2();
                    }
                    // The square's edges too.
                    u[0] = Vec2::new(0.0, 1.0 - f32::EPSILON / 2.0);
                    let mut got = [None; LANES];
                    light.sample_lanes(p, &u[..len], &mut got);
                    for (k, &got) in got.iter().enumerate() {
                        let want = u[..len].get(k).and_then(|&u| light.sample(p, u));
                        assert!(same(got, want), "lane {k} of {len} at {p}");
                    }
                }
            }
        }
    }
}
