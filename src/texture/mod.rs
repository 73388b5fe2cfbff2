//! Textures: the closed set [`Texture`], evaluated at a surface point.
//!
//! A material colour is a constant or one of these. Materials whose colours are all constant
//! never reach this module: the scene resolves a textured material per hit and hands the
//! others out untouched, so an untextured scene pays nothing per sample.
//!
//! - [`image_texture`]: PNG/JPEG files, decoded once per file, bilinear, repeat or clamp;
//! - a checkerboard on the surface's UVs;
//! - [`noise`]: Perlin's improved noise, with turbulence and marble in world space, its
//!   permutation shuffled from a seed so every rank computes the same field.
pub mod image_texture;
pub mod noise;

use crate::math::Rgb;
use glam::{Vec2, Vec3};
use image_texture::{ImageTexture, Wrap};
use noise::Perlin;
use std::sync::Arc;

/// The closed set of textures.
#[derive(Clone, Debug)]
pub enum Texture {
    /// An image on the surface's UVs, repeated `scale` times, times `tint` (an OBJ
    /// material's `Kd`; 1 otherwise).
    Image {
        image: Arc<ImageTexture>,
        wrap: Wrap,
        scale: f32,
        tint: Rgb,
    },
    /// `even` and `odd` squares, `scale` per unit of UV.
    Checker { even: Rgb, odd: Rgb, scale: f32 },
    /// `low + (high - low) · turbulence(scale · p)`, clamped to [0, 1].
    Turbulence {
        perlin: Arc<Perlin>,
        /// The world position of render space's origin: noise is a function of world space.
        origin: Vec3,
        scale: f32,
        octaves: u32,
        low: Rgb,
        high: Rgb,
    },
    /// `low + (high - low) · marble(scale · p)`.
    Marble {
        perlin: Arc<Perlin>,
        origin: Vec3,
        scale: f32,
        frequency: f32,
        amplitude: f32,
        octaves: u32,
        low: Rgb,
        high: Rgb,
    },
}

impl Texture {
    /// The colour at surface coordinates `uv` and render-space point `p`; always finite, in
    /// [0, 1].
    pub fn eval(&self, uv: Vec2, p: Vec3) -> Rgb {
        let c = match self {
            Texture::Image {
                image,
                wrap,
                scale,
                tint,
            } => image.sample(uv * *scale, *wrap) * *tint,
            Texture::Checker { even, odd, scale } => {
                let q = (uv * *scale).floor();
                let parity = (q.x as i64).wrapping_add(q.y as i64) & 1;
                if parity == 0 { *even } else { *odd }
            }
            Texture::Turbulence {
                perlin,
                origin,
                scale,
                octaves,
                low,
                high,
            } => low.lerp(
                *high,
                perlin
                    .turbulence((p + *origin) * *scale, *octaves)
                    .clamp(0.0, 1.0),
            ),
            Texture::Marble {
                perlin,
                origin,
                scale,
                frequency,
                amplitude,
                octaves,
                low,
                high,
            } => low.lerp(
                *high,
                perlin.marble((p + *origin) * *scale, *frequency, *octaves, *amplitude),
            ),
        };
        if c.is_finite() {
            c.clamp(Rgb::ZERO, Rgb::ONE)
        } else {
            Rgb::ZERO
        }
    }

    /// The texture's kind, for `distray info`.
    pub fn kind(&self) -> &'static str {
        match self {
            Texture::Image { .. } => "image",
            Texture::Checker { .. } => "checker",
            Texture::Turbulence { .. } => "turbulence",
            Texture::Marble { .. } => "marble",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checker_alternates_and_handles_negative_coordinates() {
        let t = Texture::Checker {
            even: Rgb::ONE,
            odd: Rgb::ZERO,
            scale: 2.0,
        };
        let at = |u: f32, v: f32| t.eval(Vec2::new(u, v), Vec3::ZERO).x;
        assert_eq!(at(0.1, 0.1), 1.0);
        assert_eq!(at(0.6, 0.1), 0.0);
        assert_eq!(at(0.6, 0.6), 1.0);
        assert_eq!(at(-0.1, 0.1), 0.0);
        // NaN UVs still give one of the two colours.
        assert!([0.0, 1.0].contains(&at(f32::NAN, 0.0)));
    }

    #[test]
    fn procedural_colours_stay_between_their_ends() {
        let perlin = Arc::new(Perlin::new(7));
        let low = Rgb::new(0.1, 0.2, 0.3);
        let high = Rgb::new(0.9, 0.8, 0.7);
        let turb = Texture::Turbulence {
            perlin: perlin.clone(),
            origin: Vec3::new(1e5, 0.0, -3.0),
            scale: 3.0,
            octaves: 6,
            low,
            high,
        };
        let marble = Texture::Marble {
            perlin,
            origin: Vec3::ZERO,
            scale: 1.0,
            frequency: 4.0,
            amplitude: 5.0,
            octaves: 6,
            low,
            high,
        };
        for i in 0..500 {
            let p = Vec3::new(
                i as f32 * 0.37,
                (i as f32 * 0.11).sin() * 9.0,
                i as f32 * -0.05,
            );
            for t in [&turb, &marble] {
                let c = t.eval(Vec2::ZERO, p);
                assert!(
                    c.cmpge(low - 1e-6).all() && c.cmple(high + 1e-6).all(),
                    "{c}"
                );
            }
        }
    }
}
