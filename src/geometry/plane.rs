//! Infinite planes. They cannot be bounded, so the accelerator tests them beside its BVH.
use super::ray::Ray;
use glam::{Vec2, Vec3A};

/// The plane through `point` with unit normal `n` (its front face).
#[derive(Clone, Debug)]
pub struct Plane {
    pub point: Vec3A,
    pub n: Vec3A,
    /// In-plane axes for planar UVs.
    pub s: Vec3A,
    pub t: Vec3A,
}

impl Plane {
    pub fn new(point: Vec3A, normal: Vec3A) -> Option<Self> {
        let n = normal.try_normalize()?;
        if !point.is_finite() {
            return None;
        }
        let f = crate::math::frame::Frame::from_normal(n.into());
        Some(Plane {
            point,
            n,
            s: f.s.into(),
            t: f.t.into(),
        })
    }

    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<f32> {
        let denom = self.n.dot(ray.d);
        if denom == 0.0 {
            return None;
        }
        let t = self.n.dot(self.point - ray.o) / denom;
        (t > 0.0 && t < ray.tmax).then_some(t)
    }

    /// Planar UV of a point on the plane.
    pub fn uv(&self, p: Vec3A) -> Vec2 {
        let l = p - self.point;
        Vec2::new(l.dot(self.s), l.dot(self.t))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::vec3a;

    #[test]
    fn hits_from_both_sides_and_ignores_parallel_rays() {
        let p = Plane::new(Vec3A::ZERO, vec3a(0.0, 2.0, 0.0)).unwrap();
        let down = Ray::new(vec3a(3.0, 2.0, 1.0), vec3a(0.0, -1.0, 0.0), f32::INFINITY);
        assert_eq!(p.intersect(&down), Some(2.0));
        let up = Ray::new(vec3a(3.0, -2.0, 1.0), vec3a(0.0, 4.0, 0.0), f32::INFINITY);
        assert_eq!(p.intersect(&up), Some(0.5));
        let flat = Ray::new(vec3a(0.0, 1.0, 0.0), vec3a(1.0, 0.0, 0.0), f32::INFINITY);
        assert_eq!(p.intersect(&flat), None);
        assert!(Plane::new(Vec3A::ZERO, Vec3A::ZERO).is_none());
    }
}
