//! Rays.
use glam::Vec3A;

/// A ray `o + t·d` for `t` in `(0, tmax)`. `d` need not be unit length.
#[derive(Clone, Copy, Debug)]
pub struct Ray {
    pub o: Vec3A,
    pub d: Vec3A,
    pub tmax: f32,
}

impl Ray {
    pub fn new(o: impl Into<Vec3A>, d: impl Into<Vec3A>, tmax: f32) -> Self {
        Ray {
            o: o.into(),
            d: d.into(),
            tmax,
        }
    }

    /// The point at parameter `t`.
    #[inline]
    pub fn at(&self, t: f32) -> Vec3A {
        self.o + self.d * t
    }
}
