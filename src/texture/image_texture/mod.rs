//! Image textures: PNG and JPEG files decoded once into linear RGB and sampled with bilinear
//! filtering.
//!
//! [`ImageTexture::load`] decodes a file with the image module's PNG/JPEG decoder
//! (`crate::image`, which also reads images back): any 8- or 16-bit grayscale,
//! grayscale-alpha, RGB, RGBA or palette image, alpha dropped, stored as linear RGB `f32`
//! texels. A colour texture ([`ColorSpace::Srgb`]) goes through the exact piecewise sRGB
//! decoding curve; a data texture ([`ColorSpace::Linear`]: normal and height maps) is read as
//! linear, each sample divided by 255 (or 65535). EXIF orientation is ignored: texels are used
//! in the order they are stored, as modelling tools do.
//!
//! [`ImageTexture::sample`] (in `filter.rs`) follows the OBJ/PLY convention that v points up:
//! `v = 0` is the bottom of the image, `v = 1` its top. Texel centres sit at
//! `(i + 0.5) / width`, so a lookup at a texel centre returns that texel exactly, and [`Wrap`]
//! chooses what lies beyond the edges: repetition or the edge texels.
//!
//! [`TextureCache`] (in `cache.rs`) decodes each file once per colour space, however many
//! materials use it, and hands out shared [`Arc`](std::sync::Arc)s. Paths are used exactly as
//! given (they may contain spaces, as in an OBJ's `map_Kd fuze uv.jpg`) and canonicalised for
//! the cache key.
//!
//! Every [`TextureError`] (in `load.rs`) names the file, e.g. `textures/wood.png: image is
//! 0×16, it has no texels`. Bad files (missing, not an image, truncated, zero-sized, larger
//! than [`MAX_SIDE`]×[`MAX_SIDE`]) give an error, never a panic.
mod cache;
mod filter;
mod load;
#[cfg(test)]
mod test_files;

pub use crate::image::ColorSpace;
pub use cache::TextureCache;
pub use load::TextureError;

use glam::Vec3;

/// The largest width or height, in pixels, that [`ImageTexture::load`] accepts.
pub const MAX_SIDE: u32 = 16384;

/// What a lookup outside `[0, 1]` returns.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Wrap {
    /// The texture tiles the plane: only the fractional part of u and v counts, and filtering
    /// across an edge blends with the texels of the opposite edge.
    #[default]
    Repeat,
    /// Coordinates are clamped to the edge texels: beyond an edge the edge texel extends.
    Clamp,
}

/// A decoded image: linear RGB texels, row-major, row 0 at the top of the image.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageTexture {
    width: u32,
    height: u32,
    texels: Vec<[f32; 3]>,
}

impl ImageTexture {
    /// Builds a texture from linear RGB texels, row-major with row 0 at the top (for tests and
    /// generated textures).
    ///
    /// # Panics
    /// If `width` or `height` is zero, or `texels.len() != width * height`: these are
    /// programming errors, not bad input files.
    pub fn from_texels(width: u32, height: u32, texels: Vec<[f32; 3]>) -> ImageTexture {
        assert!(
            width > 0 && height > 0,
            "ImageTexture::from_texels: zero-sized texture ({width}×{height})"
        );
        assert_eq!(
            Some(texels.len()),
            (width as usize).checked_mul(height as usize),
            "ImageTexture::from_texels: {} texels for a {width}×{height} texture",
            texels.len()
        );
        ImageTexture {
            width,
            height,
            texels,
        }
    }

    /// Width in texels (at least 1).
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in texels (at least 1).
    pub fn height(&self) -> u32 {
        self.height
    }

    /// All texels, linear RGB, row-major with row 0 at the top of the image.
    pub fn texels(&self) -> &[[f32; 3]] {
        &self.texels
    }

    /// The texel in column `x`, row `y` (row 0 at the top), or `None` outside the image.
    pub fn texel(&self, x: u32, y: u32) -> Option<Vec3> {
        (x < self.width && y < self.height)
            .then(|| Vec3::from_array(self.texels[y as usize * self.width as usize + x as usize]))
    }

    /// Bytes held by the texels (for `distray info`).
    pub fn memory_bytes(&self) -> usize {
        std::mem::size_of_val(self.texels.as_slice())
    }
}

#[cfg(test)]
mod tests {
    use super::test_files::assert_close;
    use super::*;
    use glam::Vec2;

    #[test]
    fn from_texels_builds_a_texture() {
        let t = ImageTexture::from_texels(1, 2, vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
        assert_eq!(t.memory_bytes(), 24);
        assert_close(
            t.sample(Vec2::new(0.5, 0.75), Wrap::Clamp),
            Vec3::new(1.0, 2.0, 3.0),
        );
        assert_close(
            t.sample(Vec2::new(0.5, 0.5), Wrap::Clamp),
            Vec3::new(2.5, 3.5, 4.5),
        );
        // A 1×1 texture is constant under both wraps.
        let one = ImageTexture::from_texels(1, 1, vec![[0.5; 3]]);
        for wrap in [Wrap::Repeat, Wrap::Clamp] {
            assert_close(one.sample(Vec2::new(-3.7, 12.2), wrap), Vec3::splat(0.5));
        }
    }

    #[test]
    #[should_panic(expected = "texels for a")]
    fn from_texels_rejects_a_wrong_count() {
        let _ = ImageTexture::from_texels(2, 2, vec![[0.0; 3]; 3]);
    }
}
