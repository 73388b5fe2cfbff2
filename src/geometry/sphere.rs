//! Spheres, optionally under a general affine transform (which makes them ellipsoids).
//!
//! The quadratic is solved in the numerically careful form of Haines et al., "Precision
//! Improvements for Ray/Sphere Intersection" (Ray Tracing Gems ch. 7): the discriminant is
//! computed from the distance between the centre and the ray's closest point, and the second
//! root from the product of roots, so neither cancels catastrophically for small or far spheres.
use super::ray::Ray;
use glam::{Affine3A, Vec3A};
use obvhs::aabb::Aabb;

/// A sphere `|p - center| = radius` in its own space, placed by an optional transform.
#[derive(Clone, Debug)]
pub struct Sphere {
    pub center: Vec3A,
    pub radius: f32,
    /// `(world_from_local, local_from_world)` for non-similarity transforms.
    pub transform: Option<Box<(Affine3A, Affine3A)>>,
}

impl Sphere {
    /// Intersects in the sphere's own space; returns `t` in `(0, tmax)`.
    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<f32> {
        let (o, d) = match &self.transform {
            Some(m) => (m.1.transform_point3a(ray.o), m.1.transform_vector3a(ray.d)),
            None => (ray.o, ray.d),
        };
        let f = o - self.center;
        let a = d.length_squared();
        let b = -f.dot(d);
        // Closest point of the ray to the centre, and its squared distance.
        let l = f + d * (b / a);
        let disc = a * (self.radius * self.radius - l.length_squared());
        if disc < 0.0 {
            return None;
        }
        let q = b + b.signum() * disc.sqrt();
        let c = f.length_squared() - self.radius * self.radius;
        let (mut t0, mut t1) = if q == 0.0 { (0.0, 0.0) } else { (c / q, q / a) };
        if t0 > t1 {
            std::mem::swap(&mut t0, &mut t1);
        }
        if t0 > 0.0 && t0 < ray.tmax {
            Some(t0)
        } else if t1 > 0.0 && t1 < ray.tmax {
            Some(t1)
        } else {
            None
        }
    }

    /// World-space point (re-projected onto the surface), outward unit normal and spherical
    /// UV `(φ/2π, 1 − θ/π)` at parameter `t`, θ measured from the local +z pole: an image's
    /// top row lands on the +z pole and it reads unmirrored from outside, so ∂p/∂u, n and
    /// n × ∂p/∂u (towards +z, increasing v) are a right-handed tangent frame.
    pub fn surface(&self, ray: &Ray, t: f32) -> (Vec3A, Vec3A, glam::Vec2) {
        let (o, d) = match &self.transform {
            Some(m) => (m.1.transform_point3a(ray.o), m.1.transform_vector3a(ray.d)),
            None => (ray.o, ray.d),
        };
        let local = o + d * t - self.center;
        let n_local = local.normalize_or(Vec3A::Z);
        let p_local = self.center + n_local * self.radius;
        let uv = uv_of(n_local);
        match &self.transform {
            Some(m) => {
                let n = m.1.matrix3.transpose() * n_local;
                (m.0.transform_point3a(p_local), n.normalize_or(Vec3A::Z), uv)
            }
            None => (p_local, n_local, uv),
        }
    }

    /// World-space tangent along u (increasing φ) at outward unit normal `n`: the polar axis
    /// crossed with the normal. Zero at the poles.
    pub fn tangent(&self, n: Vec3A) -> Vec3A {
        match &self.transform {
            // M(z × n) = det(M) (Mz × Mn) for a similarity: a mirror reverses the cross product.
            Some(m) => {
                let t = (m.0.matrix3 * Vec3A::Z).cross(n);
                if m.0.matrix3.determinant() < 0.0 {
                    -t
                } else {
                    t
                }
            }
            None => Vec3A::Z.cross(n),
        }
    }

    /// World-space bounds.
    pub fn bounds(&self) -> Aabb {
        let r = Vec3A::splat(self.radius);
        let local = Aabb::new(self.center - r, self.center + r);
        match &self.transform {
            Some(m) => transform_aabb(&m.0, &local),
            None => local,
        }
    }
}

/// Bounds of a transformed box (its eight corners).
pub fn transform_aabb(m: &Affine3A, b: &Aabb) -> Aabb {
    let mut out = Aabb::empty();
    for i in 0..8 {
        let c = Vec3A::new(
            if i & 1 == 0 { b.min.x } else { b.max.x },
            if i & 2 == 0 { b.min.y } else { b.max.y },
            if i & 4 == 0 { b.min.z } else { b.max.z },
        );
        out.extend(m.transform_point3a(c));
    }
    out
}

/// The UV of the point of a sphere with unit normal `n_local` (in the sphere's own frame):
/// u = φ/2π counter-clockwise seen from +z, v = 1 at the +z pole and 0 at the −z pole.
#[inline]
pub fn uv_of(n_local: Vec3A) -> glam::Vec2 {
    let phi = libm::atan2f(n_local.y, n_local.x);
    let phi = if phi < 0.0 {
        phi + std::f32::consts::TAU
    } else {
        phi
    };
    let theta = libm::acosf(n_local.z.clamp(-1.0, 1.0));
    glam::Vec2::new(
        phi / std::f32::consts::TAU,
        1.0 - theta / std::f32::consts::PI,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::vec3a;

    fn unit() -> Sphere {
        Sphere {
            center: Vec3A::ZERO,
            radius: 1.0,
            transform: None,
        }
    }

    #[test]
    fn hits_front_then_back() {
        let s = unit();
        let r = Ray::new(vec3a(0.0, 0.0, -5.0), vec3a(0.0, 0.0, 2.0), f32::INFINITY);
        assert!((s.intersect(&r).unwrap() - 2.0).abs() < 1e-6);
        let inside = Ray::new(Vec3A::ZERO, vec3a(1.0, 0.0, 0.0), f32::INFINITY);
        assert!((s.intersect(&inside).unwrap() - 1.0).abs() < 1e-6);
        let miss = Ray::new(vec3a(0.0, 1.01, -5.0), vec3a(0.0, 0.0, 1.0), f32::INFINITY);
        assert!(s.intersect(&miss).is_none());
    }

    #[test]
    fn a_tiny_far_sphere_is_hit_precisely() {
        // The naive quadratic loses every digit here; the careful form keeps the hit.
        let s = Sphere {
            center: vec3a(0.0, 0.0, 1.0e4),
            radius: 1.0e-2,
            transform: None,
        };
        let r = Ray::new(Vec3A::ZERO, vec3a(0.0, 0.0, 1.0), f32::INFINITY);
        let t = s.intersect(&r).expect("hit");
        assert!((t - (1.0e4 - 1.0e-2)).abs() < 2e-3, "{t}");
        let (p, n, _) = s.surface(&r, t);
        // The point is exact to the float spacing of its coordinates (about 1e-3 at 1e4).
        assert!(((p - s.center).length() - s.radius).abs() < 2e-3);
        assert!((n - vec3a(0.0, 0.0, -1.0)).length() < 1e-3);
    }

    #[test]
    fn an_ellipsoid_has_transformed_normals() {
        let m = Affine3A::from_scale(glam::Vec3::new(2.0, 1.0, 1.0));
        let s = Sphere {
            center: Vec3A::ZERO,
            radius: 1.0,
            transform: Some(Box::new((m, m.inverse()))),
        };
        let r = Ray::new(vec3a(-5.0, 0.0, 0.0), vec3a(1.0, 0.0, 0.0), f32::INFINITY);
        assert!((s.intersect(&r).unwrap() - 3.0).abs() < 1e-5);
        let b = s.bounds();
        assert!((b.max.x - 2.0).abs() < 1e-6 && (b.max.y - 1.0).abs() < 1e-6);
        // Point (√2, √2/2, 0) lies on the ellipse; its normal is ∝ (x/4, y, 0).
        let p = vec3a(2f32.sqrt(), 0.5f32.sqrt(), 0.0);
        let r2 = Ray::new(p * 3.0, -p * 2.0, f32::INFINITY);
        let t = s.intersect(&r2).unwrap();
        let (_, n, _) = s.surface(&r2, t);
        let expect = vec3a(p.x / 4.0, p.y, 0.0).normalize();
        assert!((n - expect).length() < 1e-4, "{n} vs {expect}");
    }
}
