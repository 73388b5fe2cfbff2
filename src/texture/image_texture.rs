//! Image textures: PNG and JPEG files decoded once into linear RGB and sampled with bilinear
//! filtering.
//!
//! [`ImageTexture::load`] decodes any 8- or 16-bit grayscale, grayscale-alpha, RGB, RGBA or
//! palette image the `image` crate reads (PNG and JPEG here), drops alpha, and stores linear
//! RGB `f32` texels. A colour texture ([`ColorSpace::Srgb`]) goes through the exact piecewise
//! sRGB decoding curve; a data texture ([`ColorSpace::Linear`]: normal and height maps) is read
//! as linear, each sample divided by 255 (or 65535). EXIF orientation is ignored: texels are
//! used in the order they are stored, as modelling tools do.
//!
//! [`ImageTexture::sample`] follows the OBJ/PLY convention that v points up: `v = 0` is the
//! bottom of the image, `v = 1` its top. Texel centres sit at `(i + 0.5) / width`, so a
//! lookup at a texel centre returns that texel exactly, and [`Wrap`] chooses what lies beyond
//! the edges: repetition or the edge texels.
//!
//! [`TextureCache`] decodes each file once per colour space, however many materials use it,
//! and hands out shared [`Arc`]s. Paths are used exactly as given (they may contain spaces, as
//! in an OBJ's `map_Kd fuze uv.jpg`) and canonicalised for the cache key.
//!
//! Every [`TextureError`] names the file, e.g. `textures/wood.png: image is 0×16, it has no
//! texels`. Bad files (missing, not an image, truncated, zero-sized, larger than
//! [`MAX_SIDE`]×[`MAX_SIDE`]) give an error, never a panic.
use glam::{Vec2, Vec3};
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The largest width or height, in pixels, that [`ImageTexture::load`] accepts.
pub const MAX_SIDE: u32 = 16384;

/// How the numbers stored in an image file map to linear values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum ColorSpace {
    /// Colour textures (albedo, emission): samples are sRGB-encoded and decoded with the exact
    /// piecewise sRGB curve.
    Srgb,
    /// Data textures (normal and height maps): samples are linear and only normalised to
    /// `[0, 1]` (divided by 255, or 65535 for 16-bit images).
    Linear,
}

impl fmt::Display for ColorSpace {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            ColorSpace::Srgb => "sRGB",
            ColorSpace::Linear => "linear",
        })
    }
}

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
    /// Decodes the image at `path` (PNG or JPEG, recognised by content, else by extension).
    ///
    /// Alpha is dropped and grayscale is replicated to the three channels. With
    /// [`ColorSpace::Srgb`] each sample is decoded with the exact sRGB curve; with
    /// [`ColorSpace::Linear`] it is divided by 255 (8-bit) or 65535 (16-bit).
    ///
    /// # Errors
    /// A [`TextureError`] naming `path` if the file cannot be read ([`TextureError::Io`]), is
    /// not a supported or valid image, or is truncated ([`TextureError::Decode`]), has a zero
    /// side ([`TextureError::Empty`]) or a side over [`MAX_SIDE`] ([`TextureError::TooLarge`]).
    pub fn load(path: &Path, space: ColorSpace) -> Result<ImageTexture, TextureError> {
        load_named(path, path, space)
    }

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

    /// Bilinearly filtered linear RGB at `uv`.
    ///
    /// `u = 0` is the left edge and `v = 0` the *bottom* edge of the image (v points up, as in
    /// OBJ and PLY), so the row coordinate is `(1 - v) · height`; texel centres are at
    /// `(i + 0.5) / width` and `(j + 0.5) / height`. `wrap` decides what lies beyond the
    /// edges; [`Wrap::Repeat`] handles negative and huge coordinates too.
    ///
    /// If u or v is NaN or infinite the result is the first texel (top-left corner of the
    /// image): a value the texture really holds, so a normal map still yields a valid
    /// normal. The call never panics.
    pub fn sample(&self, uv: Vec2, wrap: Wrap) -> Vec3 {
        let mut sum = Vec3::ZERO;
        for (index, weight) in self.footprint(uv, wrap) {
            sum += weight * Vec3::from_array(self.texels[index]);
        }
        sum
    }

    /// Bilinearly filtered first channel (red) at `uv`, for height maps; it is the gray level
    /// for a grayscale file. Coordinates, wrapping and non-finite `uv` are as for
    /// [`ImageTexture::sample`].
    pub fn sample_scalar(&self, uv: Vec2, wrap: Wrap) -> f32 {
        self.footprint(uv, wrap)
            .iter()
            .map(|&(index, weight)| weight * self.texels[index][0])
            .sum()
    }

    /// The four texel indices and bilinear weights (summing to 1) for a lookup at `uv`.
    fn footprint(&self, uv: Vec2, wrap: Wrap) -> [(usize, f32); 4] {
        if !uv.is_finite() {
            return [(0, 1.0), (0, 0.0), (0, 0.0), (0, 0.0)];
        }
        let (x0, x1, fx) = axis(uv.x, self.width, wrap);
        let (y0, y1, fy) = axis(1.0 - uv.y, self.height, wrap);
        let w = self.width as usize;
        [
            (y0 * w + x0, (1.0 - fx) * (1.0 - fy)),
            (y0 * w + x1, fx * (1.0 - fy)),
            (y1 * w + x0, (1.0 - fx) * fy),
            (y1 * w + x1, fx * fy),
        ]
    }
}

/// Along one axis of `size` texels, for the finite coordinate `t` (0 and 1 the edges): the
/// two neighbouring texel indices and the weight of the second.
fn axis(t: f32, size: u32, wrap: Wrap) -> (usize, usize, f32) {
    let n = f64::from(size);
    let last = i64::from(size) - 1;
    match wrap {
        Wrap::Repeat => {
            // The fraction first, so huge coordinates keep their precision. In f64, `fract`
            // of a tiny negative t stays below 1.
            let t = f64::from(t);
            let x = (t - t.floor()) * n - 0.5; // in [-0.5, n - 0.5]
            let x0 = x.floor();
            let f = (x - x0) as f32;
            let i0 = (x0 as i64).rem_euclid(i64::from(size));
            let i1 = (i0 + 1).rem_euclid(i64::from(size));
            (i0 as usize, i1 as usize, f)
        }
        Wrap::Clamp => {
            let x = (f64::from(t) * n - 0.5).clamp(0.0, last as f64);
            let x0 = x.floor();
            let i0 = x0 as i64;
            let i1 = (i0 + 1).min(last);
            (i0 as usize, i1 as usize, (x - x0) as f32)
        }
    }
}

/// Loads `open` (the file actually read), naming `name` (the path as the user wrote it) in
/// errors.
fn load_named(open: &Path, name: &Path, space: ColorSpace) -> Result<ImageTexture, TextureError> {
    let io = |source| TextureError::Io {
        path: name.to_path_buf(),
        source,
    };
    let decode = |source| TextureError::Decode {
        path: name.to_path_buf(),
        source,
    };
    let mut reader = ::image::ImageReader::open(open)
        .map_err(io)?
        .with_guessed_format()
        .map_err(io)?;
    // The size is checked below, from the header, before anything is allocated; the crate's
    // default allocation limit (512 MiB) would refuse images we accept.
    reader.no_limits();
    let decoder = reader.into_decoder().map_err(decode)?;
    let (width, height) = ::image::ImageDecoder::dimensions(&decoder);
    if width == 0 || height == 0 {
        return Err(TextureError::Empty {
            path: name.to_path_buf(),
            width,
            height,
        });
    }
    if width > MAX_SIDE || height > MAX_SIDE {
        return Err(TextureError::TooLarge {
            path: name.to_path_buf(),
            width,
            height,
        });
    }
    let image = ::image::DynamicImage::from_decoder(decoder).map_err(decode)?;
    let texels = to_linear_rgb(image, space);
    debug_assert_eq!(texels.len(), width as usize * height as usize);
    Ok(ImageTexture {
        width,
        height,
        texels,
    })
}

/// Converts a decoded image to linear RGB texels, dropping alpha.
fn to_linear_rgb(image: ::image::DynamicImage, space: ColorSpace) -> Vec<[f32; 3]> {
    use ::image::DynamicImage as D;
    match image {
        D::ImageLuma8(b) => expand(b.as_raw(), 1, &table(255, space)),
        D::ImageLumaA8(b) => expand(b.as_raw(), 2, &table(255, space)),
        D::ImageRgb8(b) => expand(b.as_raw(), 3, &table(255, space)),
        D::ImageRgba8(b) => expand(b.as_raw(), 4, &table(255, space)),
        D::ImageLuma16(b) => expand(b.as_raw(), 1, &table(65535, space)),
        D::ImageLumaA16(b) => expand(b.as_raw(), 2, &table(65535, space)),
        D::ImageRgb16(b) => expand(b.as_raw(), 3, &table(65535, space)),
        D::ImageRgba16(b) => expand(b.as_raw(), 4, &table(65535, space)),
        // Float images (not produced by the PNG and JPEG decoders) are taken as normalised.
        other => {
            let curve = |c: f32| match space {
                ColorSpace::Srgb => srgb_to_linear(f64::from(c.max(0.0))) as f32,
                ColorSpace::Linear => c,
            };
            other
                .to_rgb32f()
                .pixels()
                .map(|p| [curve(p.0[0]), curve(p.0[1]), curve(p.0[2])])
                .collect()
        }
    }
}

/// Linear value of every sample value `0..=max`.
fn table(max: u16, space: ColorSpace) -> Vec<f32> {
    (0..=max)
        .map(|c| {
            let c = f64::from(c) / f64::from(max);
            match space {
                ColorSpace::Srgb => srgb_to_linear(c) as f32,
                ColorSpace::Linear => c as f32,
            }
        })
        .collect()
}

/// Turns interleaved samples with `channels` per pixel (1 or 2: gray and alpha; 3 or 4: RGB
/// and alpha) into linear RGB through `table`.
fn expand<T: Copy + Into<usize>>(samples: &[T], channels: usize, table: &[f32]) -> Vec<[f32; 3]> {
    let value = |c: T| table[c.into()];
    samples
        .chunks_exact(channels)
        .map(|p| {
            if channels < 3 {
                [value(p[0]); 3]
            } else {
                [value(p[0]), value(p[1]), value(p[2])]
            }
        })
        .collect()
}

/// The exact piecewise sRGB decoding curve (IEC 61966-2-1), for `c` in `[0, 1]`.
fn srgb_to_linear(c: f64) -> f64 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Decoded textures, one per (file, colour space), shared by every material that uses them.
#[derive(Debug, Default)]
pub struct TextureCache {
    textures: BTreeMap<(PathBuf, ColorSpace), Arc<ImageTexture>>,
}

impl TextureCache {
    /// An empty cache.
    pub fn new() -> TextureCache {
        TextureCache::default()
    }

    /// The texture at `path` in colour space `space`, decoded on the first request only.
    ///
    /// The key is the canonicalised path, so `a/../tex.png` and `tex.png` share one decode;
    /// the same file in the other colour space is a separate texture.
    ///
    /// # Errors
    /// A [`TextureError`] naming `path` as given if it cannot be resolved or loaded (see
    /// [`ImageTexture::load`]). Nothing is cached on failure.
    pub fn get(
        &mut self,
        path: &Path,
        space: ColorSpace,
    ) -> Result<Arc<ImageTexture>, TextureError> {
        let canonical = path.canonicalize().map_err(|source| TextureError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let key = (canonical, space);
        if let Some(texture) = self.textures.get(&key) {
            return Ok(Arc::clone(texture));
        }
        let texture = Arc::new(load_named(&key.0, path, space)?);
        self.textures.insert(key, Arc::clone(&texture));
        Ok(texture)
    }

    /// Number of decoded textures (a file used in both colour spaces counts twice).
    pub fn len(&self) -> usize {
        self.textures.len()
    }

    /// Whether nothing has been loaded yet.
    pub fn is_empty(&self) -> bool {
        self.textures.is_empty()
    }

    /// Every loaded texture with its canonical path and colour space, sorted by path then
    /// colour space (for `distray info`).
    pub fn entries(&self) -> impl Iterator<Item = (&Path, ColorSpace, &Arc<ImageTexture>)> {
        self.textures
            .iter()
            .map(|((path, space), texture)| (path.as_path(), *space, texture))
    }
}

/// Why a texture could not be loaded. The `Display` form always starts with the file path.
#[derive(Debug, thiserror::Error)]
pub enum TextureError {
    /// The file could not be found, opened or read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file, as given.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file is not an image in a supported format (PNG, JPEG), or it is corrupt or
    /// truncated.
    #[error("{}: cannot decode image: {source}", path.display())]
    Decode {
        /// The file, as given.
        path: PathBuf,
        /// The decoder's error.
        source: ::image::ImageError,
    },
    /// A side of the image is larger than [`MAX_SIDE`].
    #[error(
        "{}: image is {width}×{height}, larger than the {MAX_SIDE}×{MAX_SIDE} limit",
        path.display()
    )]
    TooLarge {
        /// The file, as given.
        path: PathBuf,
        /// Width in the file's header.
        width: u32,
        /// Height in the file's header.
        height: u32,
    },
    /// The image has a zero width or height.
    #[error("{}: image is {width}×{height}, it has no texels", path.display())]
    Empty {
        /// The file, as given.
        path: PathBuf,
        /// Width in the file's header.
        width: u32,
        /// Height in the file's header.
        height: u32,
    },
}

impl TextureError {
    /// The file the error is about, as given by the caller.
    pub fn path(&self) -> &Path {
        match self {
            TextureError::Io { path, .. }
            | TextureError::Decode { path, .. }
            | TextureError::TooLarge { path, .. }
            | TextureError::Empty { path, .. } => path,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ::image::{ImageBuffer, Luma, LumaA, Rgb, Rgba};

    /// A folder under the system temp dir, unique to one test, removed on drop.
    struct TempDir(PathBuf);

    impl TempDir {
        fn new(name: &str) -> TempDir {
            let dir = std::env::temp_dir().join(format!(
                "distray-image-texture-{}-{name}",
                std::process::id()
            ));
            let _ = std::fs::remove_dir_all(&dir);
            std::fs::create_dir_all(&dir).unwrap();
            TempDir(dir)
        }

        fn join(&self, file: impl AsRef<Path>) -> PathBuf {
            self.0.join(file)
        }
    }

    impl Drop for TempDir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    const A: [u8; 3] = [255, 0, 0];
    const B: [u8; 3] = [0, 255, 0];
    const C: [u8; 3] = [0, 0, 255];
    const D: [u8; 3] = [255, 255, 255];

    /// A 2×2 PNG: top row A B, bottom row C D.
    fn write_quad(path: &Path) {
        let mut img = ::image::RgbImage::new(2, 2);
        img.put_pixel(0, 0, Rgb(A));
        img.put_pixel(1, 0, Rgb(B));
        img.put_pixel(0, 1, Rgb(C));
        img.put_pixel(1, 1, Rgb(D));
        img.save(path).unwrap();
    }

    fn lin(c: [u8; 3]) -> Vec3 {
        Vec3::from_array(c.map(|c| f32::from(c) / 255.0))
    }

    fn assert_close(got: Vec3, want: Vec3) {
        assert!(
            (got - want).abs().max_element() < 1e-6,
            "got {got}, want {want}"
        );
    }

    fn quad_texture(dir: &TempDir) -> ImageTexture {
        let path = dir.join("quad.png");
        write_quad(&path);
        ImageTexture::load(&path, ColorSpace::Linear).unwrap()
    }

    #[test]
    fn texel_centres_are_exact_and_v_points_up() {
        let dir = TempDir::new("centres");
        let t = quad_texture(&dir);
        assert_eq!((t.width(), t.height()), (2, 2));
        // Row 0 of the file is the top: v = 0.75 (upper half) is A B, v = 0.25 is C D.
        for wrap in [Wrap::Repeat, Wrap::Clamp] {
            assert_close(t.sample(Vec2::new(0.25, 0.75), wrap), lin(A));
            assert_close(t.sample(Vec2::new(0.75, 0.75), wrap), lin(B));
            assert_close(t.sample(Vec2::new(0.25, 0.25), wrap), lin(C));
            assert_close(t.sample(Vec2::new(0.75, 0.25), wrap), lin(D));
        }
        // v = 0 is the bottom row (with clamp, exactly C D).
        assert_close(t.sample(Vec2::new(0.25, 0.0), Wrap::Clamp), lin(C));
        assert_close(t.sample(Vec2::new(0.75, 0.0), Wrap::Clamp), lin(D));
        assert_close(t.sample(Vec2::new(0.25, 1.0), Wrap::Clamp), lin(A));
        assert_eq!(t.texel(0, 1), Some(lin(C)));
        assert_eq!(t.texel(2, 0), None);
    }

    #[test]
    fn bilinear_mix_between_centres() {
        let dir = TempDir::new("bilinear");
        let t = quad_texture(&dir);
        let (a, b, c, d) = (lin(A), lin(B), lin(C), lin(D));
        for wrap in [Wrap::Repeat, Wrap::Clamp] {
            assert_close(t.sample(Vec2::new(0.5, 0.5), wrap), (a + b + c + d) / 4.0);
            assert_close(t.sample(Vec2::new(0.5, 0.25), wrap), (c + d) / 2.0);
            assert_close(t.sample(Vec2::new(0.25, 0.5), wrap), (a + c) / 2.0);
            // A quarter of the way from C's centre to D's.
            assert_close(t.sample(Vec2::new(0.375, 0.25), wrap), 0.75 * c + 0.25 * d);
        }
        // sample_scalar is the first channel.
        let s = t.sample_scalar(Vec2::new(0.5, 0.5), Wrap::Clamp);
        assert!((s - (a.x + b.x + c.x + d.x) / 4.0).abs() < 1e-6);
        assert!((t.sample_scalar(Vec2::new(0.25, 0.25), Wrap::Clamp)).abs() < 1e-6);
    }

    #[test]
    fn repeat_and_clamp_outside_the_unit_square() {
        let dir = TempDir::new("wrap");
        let t = quad_texture(&dir);
        let (c, d) = (lin(C), lin(D));
        // u = -0.25 repeats to 0.75 (D's column); clamped it is the left edge (C).
        assert_close(t.sample(Vec2::new(-0.25, 0.25), Wrap::Repeat), d);
        assert_close(t.sample(Vec2::new(-0.25, 0.25), Wrap::Clamp), c);
        // u = 1.25 repeats to 0.25 (C); clamped it is the right edge (D).
        assert_close(t.sample(Vec2::new(1.25, 0.25), Wrap::Repeat), c);
        assert_close(t.sample(Vec2::new(1.25, 0.25), Wrap::Clamp), d);
        // At u = 0 repeat blends across the seam; clamp does not.
        assert_close(t.sample(Vec2::new(0.0, 0.25), Wrap::Repeat), (c + d) / 2.0);
        assert_close(t.sample(Vec2::new(0.0, 0.25), Wrap::Clamp), c);
        // v wraps too: v = -0.75 is v = 0.25.
        assert_close(t.sample(Vec2::new(0.25, -0.75), Wrap::Repeat), c);
        assert_close(t.sample(Vec2::new(0.25, 5.25), Wrap::Repeat), c);
        // Huge and tiny coordinates stay in range.
        for u in [1e30, -1e30, 1e7 + 0.25, -1e-9, 1e-9, f32::MAX, f32::MIN] {
            for wrap in [Wrap::Repeat, Wrap::Clamp] {
                let s = t.sample(Vec2::new(u, u), wrap);
                assert!(s.is_finite() && s.min_element() >= 0.0 && s.max_element() <= 1.0);
            }
        }
    }

    #[test]
    fn non_finite_uv_returns_the_first_texel() {
        let dir = TempDir::new("nonfinite");
        let t = quad_texture(&dir);
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            for uv in [Vec2::new(bad, 0.5), Vec2::new(0.5, bad), Vec2::splat(bad)] {
                for wrap in [Wrap::Repeat, Wrap::Clamp] {
                    assert_eq!(t.sample(uv, wrap), lin(A));
                    assert_eq!(t.sample_scalar(uv, wrap), lin(A).x);
                }
            }
        }
    }

    #[test]
    fn srgb_and_linear_decoding() {
        let dir = TempDir::new("srgb");
        let path = dir.join("gray128.png");
        ::image::RgbImage::from_pixel(1, 1, Rgb([128, 0, 255]))
            .save(&path)
            .unwrap();
        let srgb = ImageTexture::load(&path, ColorSpace::Srgb).unwrap();
        let [r, g, b] = srgb.texels()[0];
        assert!((r - 0.215_861).abs() < 1e-5, "{r}");
        assert_eq!((g, b), (0.0, 1.0));
        let linear = ImageTexture::load(&path, ColorSpace::Linear).unwrap();
        assert_eq!(linear.texels()[0], [128.0 / 255.0, 0.0, 1.0]);
        // The linear segment of the curve: 10/255 = 0.0392 < 0.04045.
        assert!((srgb_to_linear(10.0 / 255.0) - 10.0 / 255.0 / 12.92).abs() < 1e-12);
        // The two pieces meet.
        let below = srgb_to_linear(0.04045);
        let above = srgb_to_linear(0.040_450_001);
        assert!((below - above).abs() < 1e-6);
    }

    #[test]
    fn jpeg_loads() {
        let dir = TempDir::new("jpeg");
        let path = dir.join("flat.jpg");
        ::image::RgbImage::from_pixel(16, 8, Rgb([128, 128, 128]))
            .save(&path)
            .unwrap();
        let t = ImageTexture::load(&path, ColorSpace::Srgb).unwrap();
        assert_eq!((t.width(), t.height()), (16, 8));
        for texel in t.texels() {
            for c in texel {
                assert!((c - 0.2158).abs() < 0.01, "{c}");
            }
        }
        // Content, not the extension, picks the decoder: a PNG named .jpg loads.
        let disguised = dir.join("really png.jpg");
        write_quad(&disguised);
        assert_eq!(
            ImageTexture::load(&disguised, ColorSpace::Linear)
                .unwrap()
                .width(),
            2
        );
    }

    #[test]
    fn sixteen_bit_gray_and_alpha_files_load() {
        let dir = TempDir::new("formats");
        let rgb16 = dir.join("rgb16.png");
        ImageBuffer::<Rgb<u16>, _>::from_pixel(3, 2, Rgb([65535, 32768, 0]))
            .save(&rgb16)
            .unwrap();
        let t = ImageTexture::load(&rgb16, ColorSpace::Linear).unwrap();
        assert_eq!((t.width(), t.height()), (3, 2));
        assert_eq!(t.texels()[5], [1.0, 32768.0 / 65535.0, 0.0]);
        let t = ImageTexture::load(&rgb16, ColorSpace::Srgb).unwrap();
        assert!((t.texels()[0][1] - srgb_to_linear(32768.0 / 65535.0) as f32).abs() < 1e-7);

        let rgba16 = dir.join("rgba16.png");
        ImageBuffer::<Rgba<u16>, _>::from_pixel(1, 1, Rgba([0, 65535, 0, 1]))
            .save(&rgba16)
            .unwrap();
        let t = ImageTexture::load(&rgba16, ColorSpace::Linear).unwrap();
        assert_eq!(t.texels(), &[[0.0, 1.0, 0.0]]);

        let gray = dir.join("gray.png");
        ::image::GrayImage::from_pixel(2, 1, Luma([51]))
            .save(&gray)
            .unwrap();
        let t = ImageTexture::load(&gray, ColorSpace::Linear).unwrap();
        assert_eq!(t.texels(), &[[0.2; 3], [0.2; 3]]);
        assert!((t.sample_scalar(Vec2::new(0.3, 0.3), Wrap::Repeat) - 0.2).abs() < 1e-6);

        let gray16 = dir.join("gray16.png");
        ImageBuffer::<Luma<u16>, _>::from_pixel(1, 1, Luma([65535]))
            .save(&gray16)
            .unwrap();
        let t = ImageTexture::load(&gray16, ColorSpace::Srgb).unwrap();
        assert_eq!(t.texels(), &[[1.0; 3]]);

        let gray_alpha = dir.join("gray_alpha.png");
        ImageBuffer::<LumaA<u8>, _>::from_pixel(1, 1, LumaA([255, 0]))
            .save(&gray_alpha)
            .unwrap();
        let t = ImageTexture::load(&gray_alpha, ColorSpace::Linear).unwrap();
        assert_eq!(t.texels(), &[[1.0; 3]]);

        let rgba = dir.join("rgba.png");
        ::image::RgbaImage::from_pixel(1, 2, Rgba([255, 0, 51, 0]))
            .save(&rgba)
            .unwrap();
        let t = ImageTexture::load(&rgba, ColorSpace::Linear).unwrap();
        assert_eq!(t.texels(), &[[1.0, 0.0, 0.2], [1.0, 0.0, 0.2]]);
    }

    // Hand-built PNGs, for what the image crate's encoder does not write (palettes, bad
    // headers).

    fn crc32(bytes: &[u8]) -> u32 {
        let mut crc = 0xffff_ffff_u32;
        for &b in bytes {
            crc ^= u32::from(b);
            for _ in 0..8 {
                crc = if crc & 1 != 0 {
                    (crc >> 1) ^ 0xedb8_8320
                } else {
                    crc >> 1
                };
            }
        }
        !crc
    }

    fn chunk(out: &mut Vec<u8>, kind: &[u8; 4], data: &[u8]) {
        out.extend_from_slice(&(data.len() as u32).to_be_bytes());
        let start = out.len();
        out.extend_from_slice(kind);
        out.extend_from_slice(data);
        let crc = crc32(&out[start..]);
        out.extend_from_slice(&crc.to_be_bytes());
    }

    /// A zlib stream of one stored (uncompressed) deflate block.
    fn zlib_stored(data: &[u8]) -> Vec<u8> {
        let len = data.len() as u16;
        let mut out = vec![0x78, 0x01, 0x01];
        out.extend_from_slice(&len.to_le_bytes());
        out.extend_from_slice(&(!len).to_le_bytes());
        out.extend_from_slice(data);
        let (mut a, mut b) = (1u32, 0u32);
        for &byte in data {
            a = (a + u32::from(byte)) % 65521;
            b = (b + a) % 65521;
        }
        out.extend_from_slice(&((b << 16) | a).to_be_bytes());
        out
    }

    /// A PNG with the given header fields, optional palette and raw (filtered) scanlines.
    fn png(width: u32, height: u32, depth: u8, color: u8, plte: &[u8], raw: &[u8]) -> Vec<u8> {
        let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
        let mut ihdr = Vec::new();
        ihdr.extend_from_slice(&width.to_be_bytes());
        ihdr.extend_from_slice(&height.to_be_bytes());
        ihdr.extend_from_slice(&[depth, color, 0, 0, 0]);
        chunk(&mut out, b"IHDR", &ihdr);
        if !plte.is_empty() {
            chunk(&mut out, b"PLTE", plte);
        }
        chunk(&mut out, b"IDAT", &zlib_stored(raw));
        chunk(&mut out, b"IEND", &[]);
        out
    }

    #[test]
    fn palette_pngs_load() {
        let dir = TempDir::new("palette");
        let palette = [255, 0, 0, 0, 0, 255];
        // 8-bit indices: one row, filter byte 0, pixels 1 0.
        let path = dir.join("palette8.png");
        std::fs::write(&path, png(2, 1, 8, 3, &palette, &[0, 1, 0])).unwrap();
        let t = ImageTexture::load(&path, ColorSpace::Srgb).unwrap();
        assert_eq!(t.texels(), &[[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]);
        // 1-bit indices: 0b0100_0000 is pixels 0 1.
        let path = dir.join("palette1.png");
        std::fs::write(&path, png(2, 1, 1, 3, &palette, &[0, 0b0100_0000])).unwrap();
        let t = ImageTexture::load(&path, ColorSpace::Linear).unwrap();
        assert_eq!(t.texels(), &[[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]);
        // 2-bit grayscale is expanded to 8 bits: 0b11 is white.
        let path = dir.join("gray2.png");
        std::fs::write(&path, png(1, 1, 2, 0, &[], &[0, 0b1100_0000])).unwrap();
        let t = ImageTexture::load(&path, ColorSpace::Linear).unwrap();
        assert_eq!(t.texels(), &[[1.0; 3]]);
    }

    #[test]
    fn a_path_with_a_space_loads() {
        let dir = TempDir::new("space");
        let path = dir.join("fuze uv.png");
        write_quad(&path);
        let t = ImageTexture::load(&path, ColorSpace::Srgb).unwrap();
        assert_eq!((t.width(), t.height()), (2, 2));
        let mut cache = TextureCache::new();
        assert_eq!(cache.get(&path, ColorSpace::Srgb).unwrap().width(), 2);
    }

    #[test]
    fn cache_decodes_each_file_once() {
        let dir = TempDir::new("cache");
        let path = dir.join("quad.png");
        write_quad(&path);
        let mut cache = TextureCache::new();
        assert!(cache.is_empty());
        let first = cache.get(&path, ColorSpace::Srgb).unwrap();
        // The same file by another spelling of its path.
        std::fs::create_dir(dir.join("sub")).unwrap();
        let other_spelling = dir.join("sub").join("..").join("quad.png");
        // Overwrite the file: a second decode would see the new contents.
        ::image::RgbImage::from_pixel(1, 1, Rgb([0, 0, 0]))
            .save(&path)
            .unwrap();
        let second = cache.get(&path, ColorSpace::Srgb).unwrap();
        let third = cache.get(&other_spelling, ColorSpace::Srgb).unwrap();
        assert!(Arc::ptr_eq(&first, &second));
        assert!(Arc::ptr_eq(&first, &third));
        assert_eq!(second.width(), 2, "the file was decoded again");
        assert_eq!(cache.len(), 1);
        // The other colour space is a texture of its own (decoded now: the new 1×1 file).
        let linear = cache.get(&path, ColorSpace::Linear).unwrap();
        assert!(!Arc::ptr_eq(&first, &linear));
        assert_eq!(linear.width(), 1);
        assert_eq!(cache.len(), 2);
        let entries: Vec<_> = cache
            .entries()
            .map(|(p, s, t)| (p.to_path_buf(), s, t.width()))
            .collect();
        let canonical = path.canonicalize().unwrap();
        assert_eq!(
            entries,
            [
                (canonical.clone(), ColorSpace::Srgb, 2),
                (canonical, ColorSpace::Linear, 1)
            ]
        );
        // A failure is not cached and does not disturb the rest.
        assert!(
            cache
                .get(&dir.join("missing.png"), ColorSpace::Srgb)
                .is_err()
        );
        assert_eq!(cache.len(), 2);
    }

    /// `load` and `TextureCache::get` fail on `path` with an error whose message starts
    /// with the path; returns the error.
    fn expect_error(path: &Path) -> TextureError {
        let err = ImageTexture::load(path, ColorSpace::Srgb).unwrap_err();
        let message = err.to_string();
        assert!(
            message.starts_with(&format!("{}: ", path.display())),
            "{message}"
        );
        assert_eq!(err.path(), path);
        let cached = TextureCache::new()
            .get(path, ColorSpace::Linear)
            .unwrap_err();
        assert_eq!(cached.path(), path);
        assert_eq!(
            std::mem::discriminant(&cached),
            std::mem::discriminant(&err)
        );
        err
    }

    #[test]
    fn bad_files_give_errors_naming_the_file() {
        let dir = TempDir::new("bad");
        let missing = dir.join("no such file.png");
        assert!(matches!(expect_error(&missing), TextureError::Io { .. }));

        let text = dir.join("notes.png");
        std::fs::write(&text, "this is not an image\n").unwrap();
        assert!(matches!(expect_error(&text), TextureError::Decode { .. }));

        let empty_file = dir.join("empty.jpg");
        std::fs::write(&empty_file, b"").unwrap();
        assert!(matches!(
            expect_error(&empty_file),
            TextureError::Decode { .. }
        ));

        let unknown = dir.join("texture.xyz");
        std::fs::write(&unknown, "?").unwrap();
        assert!(matches!(
            expect_error(&unknown),
            TextureError::Decode { .. }
        ));

        let folder = dir.join("folder.png");
        std::fs::create_dir(&folder).unwrap();
        expect_error(&folder);

        let good = dir.join("good.png");
        ::image::RgbImage::from_fn(64, 64, |x, y| Rgb([x as u8, y as u8, 7]))
            .save(&good)
            .unwrap();
        let bytes = std::fs::read(&good).unwrap();
        for cut in [8, 20, 33, bytes.len() / 2, bytes.len() - 13] {
            let truncated = dir.join(format!("truncated {cut}.png"));
            std::fs::write(&truncated, &bytes[..cut]).unwrap();
            assert!(matches!(
                expect_error(&truncated),
                TextureError::Decode { .. }
            ));
        }

        let jpeg = dir.join("good.jpg");
        ::image::RgbImage::from_fn(64, 64, |x, y| Rgb([x as u8, y as u8, 7]))
            .save(&jpeg)
            .unwrap();
        let bytes = std::fs::read(&jpeg).unwrap();
        for cut in [2, 100] {
            let truncated = dir.join(format!("truncated {cut}.jpg"));
            std::fs::write(&truncated, &bytes[..cut]).unwrap();
            expect_error(&truncated);
        }

        // Zero-sized headers: the PNG decoder itself refuses them.
        for (w, h) in [(0, 1), (1, 0), (0, 0)] {
            let zero = dir.join(format!("zero {w}x{h}.png"));
            std::fs::write(&zero, png(w, h, 8, 2, &[], &[0])).unwrap();
            expect_error(&zero);
        }

        // Huge headers are refused before any pixel is allocated.
        for (w, h) in [(MAX_SIDE + 1, 1), (1, MAX_SIDE + 1), (1 << 30, 1 << 30)] {
            let huge = dir.join(format!("huge {w}x{h}.png"));
            std::fs::write(&huge, png(w, h, 8, 2, &[], &[0, 1, 2, 3])).unwrap();
            let err = expect_error(&huge);
            assert!(
                matches!(err, TextureError::TooLarge { width, height, .. } if (width, height) == (w, h)),
                "{err}"
            );
        }
        // The limit itself is accepted (the header is read; decoding the short data fails).
        let edge = dir.join("edge.png");
        std::fs::write(&edge, png(MAX_SIDE, 1, 8, 0, &[], &[0, 1])).unwrap();
        assert!(matches!(expect_error(&edge), TextureError::Decode { .. }));
    }

    #[test]
    fn error_messages_read_well() {
        let path = Path::new("textures/wood grain.png");
        let err = TextureError::Empty {
            path: path.to_path_buf(),
            width: 0,
            height: 16,
        };
        assert_eq!(
            err.to_string(),
            "textures/wood grain.png: image is 0×16, it has no texels"
        );
        let err = TextureError::TooLarge {
            path: path.to_path_buf(),
            width: 20000,
            height: 10,
        };
        assert_eq!(
            err.to_string(),
            "textures/wood grain.png: image is 20000×10, larger than the 16384×16384 limit"
        );
    }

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
