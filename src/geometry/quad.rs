//! Quads: parallelograms given by a corner and two edges.
use super::ray::Ray;
use glam::{Vec2, Vec3A};
use obvhs::aabb::Aabb;

/// The parallelogram `corner + a·edge_u + b·edge_v`, `a, b ∈ [0, 1]`. Its front face is the
/// side of `edge_u × edge_v`.
#[derive(Clone, Debug)]
pub struct Quad {
    pub corner: Vec3A,
    pub edge_u: Vec3A,
    pub edge_v: Vec3A,
    /// Unit normal.
    pub n: Vec3A,
    /// `(edge_u × edge_v) / |edge_u × edge_v|²`, for the in-plane coordinates.
    w: Vec3A,
    pub area: f32,
}

impl Quad {
    /// `None` when the edges are parallel or degenerate.
    pub fn new(corner: Vec3A, edge_u: Vec3A, edge_v: Vec3A) -> Option<Self> {
        let c = edge_u.cross(edge_v);
        let l2 = c.length_squared();
        if !(l2.is_normal()) || !corner.is_finite() {
            return None;
        }
        Some(Quad {
            corner,
            edge_u,
            edge_v,
            n: c / l2.sqrt(),
            w: c / l2,
            area: l2.sqrt(),
        })
    }

    /// Returns `(t, uv)` with `t` in `(0, tmax)`.
    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<(f32, Vec2)> {
        let denom = self.n.dot(ray.d);
        if denom == 0.0 {
            return None;
        }
        let t = self.n.dot(self.corner - ray.o) / denom;
        if !(t > 0.0 && t < ray.tmax) {
            return None;
        }
        let local = ray.at(t) - self.corner;
        let a = self.w.dot(local.cross(self.edge_v));
        let b = self.w.dot(self.edge_u.cross(local));
        if !(0.0..=1.0).contains(&a) || !(0.0..=1.0).contains(&b) {
            return None;
        }
        Some((t, Vec2::new(a, b)))
    }

    /// The point at in-plane coordinates `uv`.
    #[inline]
    pub fn point(&self, uv: Vec2) -> Vec3A {
        self.corner + self.edge_u * uv.x + self.edge_v * uv.y
    }

    pub fn bounds(&self) -> Aabb {
        let mut b = Aabb::from_point(self.corner);
        b.extend(self.corner + self.edge_u);
        b.extend(self.corner + self.edge_v);
        b.extend(self.corner + self.edge_u + self.edge_v);
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::vec3a;

    #[test]
    fn hits_inside_and_misses_outside() {
        let q = Quad::new(Vec3A::ZERO, vec3a(2.0, 0.0, 0.0), vec3a(0.0, 1.0, 0.0)).unwrap();
        assert_eq!(q.n, vec3a(0.0, 0.0, 1.0));
        assert!((q.area - 2.0).abs() < 1e-6);
        let r = Ray::new(vec3a(1.5, 0.25, 3.0), vec3a(0.0, 0.0, -1.0), f32::INFINITY);
        let (t, uv) = q.intersect(&r).unwrap();
        assert!((t - 3.0).abs() < 1e-6 && (uv - Vec2::new(0.75, 0.25)).length() < 1e-6);
        let r = Ray::new(vec3a(2.5, 0.25, 3.0), vec3a(0.0, 0.0, -1.0), f32::INFINITY);
        assert!(q.intersect(&r).is_none());
        assert!(Quad::new(Vec3A::ZERO, Vec3A::X, Vec3A::X * 2.0).is_none());
    }
}
