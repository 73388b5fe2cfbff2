//! Equirectangular (latitude-longitude) environment maps, importance-sampled by a
//! piecewise-constant distribution over their pixels.
//!
//! ```toml
//! [environment]
//! file = "sky.exr"   # or .hdr (Radiance RGBE), relative to the scene file
//! rotation = 90      # degrees about world +y (default 0)
//! scale = 1          # radiance multiplier (default 1)
//! samples = 4        # Whitted light samples per shading point (default 1)
//! ```
//!
//! **Directions** follow Mitsuba 3's `envmap` plugin: world +y is up whatever the camera's
//! `up`. The top row of the image is the zenith (+y), the bottom row the nadir (−y), and
//! `v` runs down the image as `θ = π v` from +y. Along a row, `u` runs from 0 at the left edge
//! to 1 at the right edge as `φ = 2π u`, with the map direction
//! `(sin θ sin φ, cos θ, −sin θ cos φ)`: the left edge looks along −z, a quarter of the way
//! across along +x, the centre of the image along +z and three quarters along −x. A world
//! direction `d` is looked up as `u = atan2(d.x, −d.z) / 2π`, `v = acos(d.y) / π`.
//!
//! **Rotation** turns the map by `rotation` degrees about +y by the right-hand rule, as
//! Mitsuba's `to_world = rotate([0, 1, 0], rotation)`: with 90, the image centre (map +z) lies
//! along world +x. The environment is in world orientation; render space only translates and
//! scales the world, so directions are the same in both.
//!
//! **Lookups** are nearest-pixel (no filtering), so the radiance is constant on each pixel,
//! exactly as the sampling density is: a pixel's samples carry that pixel's radiance.
//!
//! **Sampling** picks pixel `(x, y)` with probability proportional to its luminance times its
//! solid angle (`2π/W · (cos θ₀ − cos θ₁)`, the exact integral of `sin θ` over the row), then a
//! point uniform in the pixel's `(u, v)` square. The solid-angle density of a direction is
//! `p(u, v) / (2π² sin θ)` with `p` the density in the unit square; [`EnvMap::pdf`] returns
//! exactly that for any direction, so it matches [`EnvMap::sample`]. A pixel of zero luminance
//! is black (luminance weights are positive for any positive channel), so nothing that emits
//! is left unsampled.
pub mod load;

use super::distribution2d::Distribution2D;
use crate::image::RgbImage;
use crate::math::Rgb;
use crate::os::alloc::OutOfMemory;
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// An equirectangular environment map of radiance, with its sampling distribution.
#[derive(Clone, Debug)]
pub struct EnvMap {
    width: u32,
    height: u32,
    /// Radiance per pixel (the file's values times `scale`), row-major from the top-left.
    texels: Vec<[f32; 3]>,
    /// `(sin, cos)` of the rotation about +y.
    rotation: (f32, f32),
    /// `None` when the map is black everywhere.
    dist: Option<Distribution2D>,
    /// The radiance averaged over the sphere of directions.
    mean: Rgb,
}

/// A direction sampled towards the environment.
#[derive(Clone, Copy, Debug)]
pub struct EnvSample {
    /// Unit world direction towards the environment.
    pub wi: Vec3,
    /// The radiance arriving from `wi`.
    pub li: Rgb,
    /// Solid-angle density of `wi`.
    pub pdf: f32,
}

/// Rec. 709 luminance, the sampling weight of a texel.
fn luminance(c: [f32; 3]) -> f32 {
    0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
}

impl EnvMap {
    /// The map of `image` (finite, non-negative texels; see [`load`]) times `scale`, turned
    /// by `rotation_degrees` about +y. Fails only when the sampling table does not fit in
    /// memory.
    pub fn new(
        mut image: RgbImage,
        scale: f32,
        rotation_degrees: f64,
    ) -> Result<EnvMap, OutOfMemory> {
        for t in &mut image.pixels {
            *t = t.map(|c| c * scale);
        }
        let (w, h) = (image.width as usize, image.height as usize);
        // The solid angle of a pixel of each row.
        let omega: Vec<f64> = (0..h)
            .map(|y| {
                let t0 = std::f64::consts::PI * y as f64 / h as f64;
                let t1 = std::f64::consts::PI * (y + 1) as f64 / h as f64;
                2.0 * std::f64::consts::PI / w as f64 * (libm::cos(t0) - libm::cos(t1))
            })
            .collect();
        let texels = &image.pixels;
        let dist =
            Distribution2D::new(w, h, |x, y| luminance(texels[y * w + x]) * omega[y] as f32)?;
        let mut sum = [0.0f64; 3];
        for (y, &omega) in omega.iter().enumerate() {
            for t in &texels[y * w..(y + 1) * w] {
                for c in 0..3 {
                    sum[c] += t[c] as f64 * omega;
                }
            }
        }
        let mean = Rgb::from(sum.map(|s| (s / (4.0 * std::f64::consts::PI)) as f32));
        let r = rotation_degrees.to_radians();
        Ok(EnvMap {
            width: image.width,
            height: image.height,
            texels: image.pixels,
            rotation: (libm::sin(r) as f32, libm::cos(r) as f32),
            dist,
            mean,
        })
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The radiance averaged over all directions (by solid angle).
    pub fn mean(&self) -> Rgb {
        self.mean
    }

    /// True when some pixel emits, so the map can be sampled.
    pub fn emits(&self) -> bool {
        self.dist.is_some()
    }

    /// The radiance arriving from world direction `d` (nearest pixel).
    #[inline]
    pub fn radiance(&self, d: Vec3) -> Rgb {
        let (x, y) = self.pixel(self.to_map(d));
        Rgb::from(self.texels[y * self.width as usize + x])
    }

    /// A direction chosen by the map's distribution from `u ∈ [0,1)²`, with its radiance and
    /// solid-angle density. `None` when the map is black or the point falls on a pole.
    #[inline]
    pub fn sample(&self, u: Vec2) -> Option<EnvSample> {
        let dist = self.dist.as_ref()?;
        let ((x, y), p) = dist.sample(u);
        let (sin_theta, cos_theta) = libm::sincosf(PI * p.y);
        let (sin_phi, cos_phi) = libm::sincosf(2.0 * PI * p.x);
        if sin_theta <= 0.0 {
            return None;
        }
        let m = Vec3::new(sin_theta * sin_phi, cos_theta, -sin_theta * cos_phi);
        let pdf = dist.pdf(x, y) / (2.0 * PI * PI * sin_theta);
        if !(pdf.is_finite() && pdf > 0.0) {
            return None;
        }
        Some(EnvSample {
            wi: self.to_world(m),
            li: Rgb::from(self.texels[y * self.width as usize + x]),
            pdf,
        })
    }

    /// Solid-angle density with which [`EnvMap::sample`] returns world direction `d`.
    #[inline]
    pub fn pdf(&self, d: Vec3) -> f32 {
        let Some(dist) = &self.dist else {
            return 0.0;
        };
        let m = self.to_map(d).normalize_or_zero();
        let sin_theta = (m.x * m.x + m.z * m.z).sqrt();
        if sin_theta <= 0.0 {
            return 0.0;
        }
        let (x, y) = self.pixel(m);
        dist.pdf(x, y) / (2.0 * PI * PI * sin_theta)
    }

    /// The map direction of world direction `d` (the inverse rotation).
    #[inline]
    fn to_map(&self, d: Vec3) -> Vec3 {
        let (s, c) = self.rotation;
        Vec3::new(c * d.x - s * d.z, d.y, s * d.x + c * d.z)
    }

    /// The world direction of map direction `m`.
    #[inline]
    fn to_world(&self, m: Vec3) -> Vec3 {
        let (s, c) = self.rotation;
        Vec3::new(c * m.x + s * m.z, m.y, -s * m.x + c * m.z)
    }

    /// The pixel that map direction `m` falls in (any length; NaN gives pixel (0, 0)).
    #[inline]
    fn pixel(&self, m: Vec3) -> (usize, usize) {
        let u = libm::atan2f(m.x, -m.z) * (0.5 / PI);
        let u = if u < 0.0 { u + 1.0 } else { u };
        let len = m.length();
        let v = libm::acosf((m.y / len).clamp(-1.0, 1.0)) / PI;
        let x = ((u * self.width as f32) as usize).min(self.width as usize - 1);
        let y = ((v * self.height as f32) as usize).min(self.height as usize - 1);
        (x, y)
    }
}

#[cfg(test)]
mod chi2;
#[cfg(test)]
mod tests;
