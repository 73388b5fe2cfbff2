//! The watertight ray–triangle test of Woop, Benthin & Wald (JCGT 2013), in the form pbrt-v4
//! uses: the ray is made the +z axis by a permutation and a shear computed once per ray, and
//! the three edge functions are evaluated in 2D. Edges shared by two triangles are never
//! missed by both; when an edge function is exactly zero it is recomputed in f64.
use glam::{Vec3A, Vec3Swizzles};

/// Per-ray precomputation: the permutation and shear. The permutation makes the ray's
/// dominant axis `z`; it is applied with fixed swizzles chosen by [`WatertightRay::kz`], so
/// the hot loop never indexes vectors dynamically.
#[derive(Clone, Copy, Debug)]
pub struct WatertightRay {
    pub(super) o: Vec3A,
    /// The dominant axis of the direction: 0, 1 or 2.
    pub kz: usize,
    /// The shear `(sx, sy, sz)`.
    pub(super) s: [f32; 3],
}

/// A triangle hit: the parameter and the barycentric weights of vertices 1 and 2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriHit {
    pub t: f32,
    pub b1: f32,
    pub b2: f32,
}

/// Rotates the axes so that `KZ` becomes `z`: `(kx, ky, kz) = (KZ+1, KZ+2, KZ) mod 3`.
#[inline(always)]
fn permute<const KZ: usize>(v: Vec3A) -> Vec3A {
    match KZ {
        0 => v.yzx(),
        1 => v.zxy(),
        _ => v,
    }
}

/// Whether the three edge functions have mixed signs: the ray passes outside the triangle.
#[inline(always)]
pub(super) fn mixed_signs(e0: f32, e1: f32, e2: f32) -> bool {
    (e0 < 0.0 || e1 < 0.0 || e2 < 0.0) && (e0 > 0.0 || e1 > 0.0 || e2 > 0.0)
}

/// The edge function `a·b − c·d` in f64, rounded once, for edges that are exactly zero in f32.
#[inline(always)]
pub(super) fn edge_f64(a: f32, b: f32, c: f32, d: f32) -> f32 {
    (a as f64 * b as f64 - c as f64 * d as f64) as f32
}

impl WatertightRay {
    pub fn new(o: Vec3A, d: Vec3A) -> Self {
        let a = d.abs();
        let kz = if a.x > a.y {
            if a.x > a.z { 0 } else { 2 }
        } else if a.y > a.z {
            1
        } else {
            2
        };
        let kx = (kz + 1) % 3;
        let ky = (kx + 1) % 3;
        let sz = 1.0 / d[kz];
        WatertightRay {
            o,
            kz,
            s: [-d[kx] * sz, -d[ky] * sz, sz],
        }
    }

    /// The ray origin.
    #[inline(always)]
    pub fn origin(&self) -> Vec3A {
        self.o
    }

    /// Intersects the triangle `v`, accepting hits with `0 < t < tmax`.
    #[inline]
    pub fn intersect(&self, v: &[Vec3A; 3], tmax: f32) -> Option<TriHit> {
        match self.kz {
            0 => self.intersect_k::<0>(v, tmax),
            1 => self.intersect_k::<1>(v, tmax),
            _ => self.intersect_k::<2>(v, tmax),
        }
    }

    /// [`WatertightRay::intersect`] for a ray whose dominant axis is `KZ` (must equal `kz`).
    #[inline(always)]
    pub fn intersect_k<const KZ: usize>(&self, v: &[Vec3A; 3], tmax: f32) -> Option<TriHit> {
        let [sx, sy, sz] = self.s;
        let p0 = permute::<KZ>(v[0] - self.o);
        let p1 = permute::<KZ>(v[1] - self.o);
        let p2 = permute::<KZ>(v[2] - self.o);
        let (p0x, p0y) = (p0.x + sx * p0.z, p0.y + sy * p0.z);
        let (p1x, p1y) = (p1.x + sx * p1.z, p1.y + sy * p1.z);
        let (p2x, p2y) = (p2.x + sx * p2.z, p2.y + sy * p2.z);
        let mut e0 = p1x * p2y - p1y * p2x;
        let mut e1 = p2x * p0y - p2y * p0x;
        let mut e2 = p0x * p1y - p0y * p1x;
        if mixed_signs(e0, e1, e2) {
            return None;
        }
        if e0 == 0.0 || e1 == 0.0 || e2 == 0.0 {
            e0 = edge_f64(p1x, p2y, p1y, p2x);
            e1 = edge_f64(p2x, p0y, p2y, p0x);
            e2 = edge_f64(p0x, p1y, p0y, p1x);
            if mixed_signs(e0, e1, e2) {
                return None;
            }
        }
        let det = e0 + e1 + e2;
        if det == 0.0 {
            return None;
        }
        let t_scaled = (e0 * p0.z + e1 * p1.z + e2 * p2.z) * sz;
        if det < 0.0 && (t_scaled >= 0.0 || t_scaled < tmax * det) {
            return None;
        }
        if det > 0.0 && (t_scaled <= 0.0 || t_scaled > tmax * det) {
            return None;
        }
        let inv = 1.0 / det;
        let t = t_scaled * inv;
        if !(t > 0.0 && t < tmax) {
            return None;
        }
        Some(TriHit {
            t,
            b1: e1 * inv,
            b2: e2 * inv,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::vec3a;

    /// A triangle of three corners.
    fn tri(a: [f32; 3], b: [f32; 3], c: [f32; 3]) -> [Vec3A; 3] {
        [a, b, c].map(Vec3A::from)
    }

    #[test]
    fn hits_the_interior_with_correct_barycentrics() {
        let tri = tri([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
        let r = WatertightRay::new(vec3a(0.25, 0.5, 2.0), vec3a(0.0, 0.0, -1.0));
        let h = r.intersect(&tri, f32::INFINITY).unwrap();
        assert!((h.t - 2.0).abs() < 1e-6);
        assert!((h.b1 - 0.25).abs() < 1e-6 && (h.b2 - 0.5).abs() < 1e-6);
        assert!(r.intersect(&tri, 1.5).is_none(), "tmax is respected");
        let behind = WatertightRay::new(vec3a(0.25, 0.5, -2.0), vec3a(0.0, 0.0, -1.0));
        assert!(behind.intersect(&tri, f32::INFINITY).is_none());
        let outside = WatertightRay::new(vec3a(0.75, 0.75, 2.0), vec3a(0.0, 0.0, -1.0));
        assert!(outside.intersect(&tri, f32::INFINITY).is_none());
    }

    #[test]
    fn rays_through_a_shared_edge_hit_exactly_one_or_both_never_neither() {
        // Two triangles sharing the diagonal of a unit square, hit by rays aimed exactly at
        // points along the diagonal from many directions.
        let a = tri([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]);
        let b = tri([0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]);
        let mut s = 12345u32;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            s as f32 / u32::MAX as f32
        };
        for _ in 0..20_000 {
            let t = next();
            let target = vec3a(t, t, 0.0);
            let o = vec3a(next() * 4.0 - 2.0, next() * 4.0 - 2.0, 1.0 + next() * 3.0);
            let r = WatertightRay::new(o, target - o);
            let hit = r.intersect(&a, f32::INFINITY).is_some()
                || r.intersect(&b, f32::INFINITY).is_some();
            assert!(
                hit,
                "a ray through the shared edge at {target} from {o} leaked"
            );
        }
    }

    #[test]
    fn degenerate_triangles_are_missed_not_nan() {
        let tri = tri([0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [2.0, 2.0, 0.0]);
        let r = WatertightRay::new(vec3a(0.5, 0.5, 1.0), vec3a(0.0, 0.0, -1.0));
        assert!(r.intersect(&tri, f32::INFINITY).is_none());
    }
}
