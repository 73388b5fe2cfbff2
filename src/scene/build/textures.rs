//! Texture descriptions to textures: each type accepts only its own keys, every value is
//! checked, and errors name the texture's line. Image files are decoded once, through the
//! cache, however many textures name them.
use super::keys::foreign_key;
use crate::math::Rgb;
use crate::scene::desc::{SceneDesc, TextureDesc, TextureKind};
use crate::scene::error::SceneError;
use crate::scene::parse::Parsed;
use crate::texture::Texture;
use crate::texture::image_texture::{ColorSpace, TextureCache, TextureError, Wrap};
use crate::texture::noise::Perlin;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use toml::Spanned;

/// What building textures needs to share: decoded images and noise fields by seed.
#[derive(Default)]
pub struct TextureBuilder {
    pub cache: TextureCache,
    perlins: BTreeMap<u64, Arc<Perlin>>,
    /// Image files loaded, in order: assets of the scene.
    pub files: Vec<PathBuf>,
    /// Render space's origin in world space, for the noise textures.
    pub origin: glam::Vec3,
    /// Render-space lengths per world length (a power of two): noise sees world space.
    pub scale: f32,
    /// Image files outside it are not read.
    pub root: Option<crate::os::Root>,
    /// Images inside glTF files, by name (`model.glb#/images/2`).
    pub virtual_images: BTreeMap<PathBuf, Arc<[u8]>>,
}

impl TextureBuilder {
    /// A builder for a scene whose render space starts at world point `origin`, with
    /// `scale` render-space lengths per world length.
    pub fn new(origin: glam::Vec3, scale: f32) -> Self {
        TextureBuilder {
            origin,
            scale,
            ..Self::default()
        }
    }

    /// An image texture of the file at `path`, decoded once whoever asks for it.
    pub fn image_file(
        &mut self,
        path: &Path,
        space: ColorSpace,
        wrap: Wrap,
        scale: f32,
        tint: Rgb,
    ) -> Result<Texture, TextureError> {
        if let Some(bytes) = self.virtual_images.get(path) {
            // An image inside a glTF file (the glTF is the asset).
            let image = self.cache.get_bytes(path, bytes, space)?;
            return Ok(Texture::Image {
                image,
                wrap,
                scale,
                tint,
            });
        }
        if let Some(r) = &self.root {
            r.check(path).map_err(|m| TextureError::Io {
                path: path.to_path_buf(),
                source: std::io::Error::new(std::io::ErrorKind::PermissionDenied, m),
            })?;
        }
        let image = self.cache.get(path, space)?;
        if !self.files.iter().any(|f| f == path) {
            self.files.push(path.to_path_buf());
        }
        Ok(Texture::Image {
            image,
            wrap,
            scale,
            tint,
        })
    }

    /// Builds texture `name`; `default_seed` is the scene's `[render] seed`, and `space`
    /// says how an image file is decoded (sRGB colours, or linear data for normal and bump
    /// maps).
    pub fn build(
        &mut self,
        parsed: &Parsed<SceneDesc>,
        name: &str,
        t: &Spanned<TextureDesc>,
        default_seed: u64,
        space: ColorSpace,
    ) -> Result<Texture, SceneError> {
        let err = |msg: String| parsed.error_at(t.span(), format!("texture `{name}`: {msg}"));
        let d = t.get_ref();
        let allowed: &[&str] = match d.kind {
            TextureKind::Image => &["file", "wrap", "scale", "tint"],
            TextureKind::Checker => &["even", "odd", "scale"],
            TextureKind::Turbulence => &["low", "high", "scale", "octaves", "seed"],
            TextureKind::Marble => &[
                "low",
                "high",
                "scale",
                "octaves",
                "seed",
                "frequency",
                "amplitude",
            ],
        };
        let present = [
            ("file", d.file.is_some()),
            ("wrap", d.wrap.is_some()),
            ("scale", d.scale.is_some()),
            ("tint", d.tint.is_some()),
            ("even", d.even.is_some()),
            ("odd", d.odd.is_some()),
            ("low", d.low.is_some()),
            ("high", d.high.is_some()),
            ("octaves", d.octaves.is_some()),
            ("frequency", d.frequency.is_some()),
            ("amplitude", d.amplitude.is_some()),
            ("seed", d.seed.is_some()),
        ];
        if let Some(key) = foreign_key(&present, allowed) {
            return Err(err(format!(
                "key `{key}` does not apply to a {:?} texture",
                d.kind
            )));
        }
        let colour = |key: &str, v: Option<[f32; 3]>, default: f32| -> Result<Rgb, SceneError> {
            let c = v.map_or(Rgb::splat(default), Rgb::from);
            if !c.is_finite() || c.min_element() < 0.0 || c.max_element() > 1.0 {
                return Err(err(format!("`{key}` must be in [0, 1], not {c}")));
            }
            Ok(c)
        };
        let positive = |key: &str, v: Option<f32>, default: f32| -> Result<f32, SceneError> {
            let x = v.unwrap_or(default);
            if !(x.is_finite() && x > 0.0) {
                return Err(err(format!("`{key}` must be positive, not {x}")));
            }
            Ok(x)
        };
        let octaves = d.octaves.unwrap_or(6);
        if !(1..=16).contains(&octaves) {
            return Err(err(format!("`octaves` must be in 1..=16, not {octaves}")));
        }
        let mut perlin = |seed: Option<u64>| {
            let seed = seed.unwrap_or(default_seed);
            self.perlins
                .entry(seed)
                .or_insert_with(|| Arc::new(Perlin::new(seed)))
                .clone()
        };
        Ok(match d.kind {
            TextureKind::Image => {
                let file = d
                    .file
                    .as_deref()
                    .ok_or_else(|| err("an image texture needs `file`".into()))?;
                let wrap = match d.wrap.as_deref().unwrap_or("repeat") {
                    "repeat" => Wrap::Repeat,
                    "clamp" => Wrap::Clamp,
                    w => return Err(err(format!("`wrap` is \"repeat\" or \"clamp\", not {w:?}"))),
                };
                let scale = positive("scale", d.scale, 1.0)?;
                let tint = colour("tint", d.tint, 1.0)?;
                self.image_file(&parsed.dir().join(file), space, wrap, scale, tint)
                    .map_err(|e| err(e.to_string()))?
            }
            TextureKind::Checker => Texture::Checker {
                even: colour("even", d.even, 0.8)?,
                odd: colour("odd", d.odd, 0.2)?,
                scale: positive("scale", d.scale, 8.0)?,
            },
            TextureKind::Turbulence => Texture::Turbulence {
                perlin: perlin(d.seed),
                origin: self.origin * self.scale,
                scale: positive("scale", d.scale, 1.0)? / self.scale,
                octaves,
                low: colour("low", d.low, 0.0)?,
                high: colour("high", d.high, 1.0)?,
            },
            TextureKind::Marble => Texture::Marble {
                perlin: perlin(d.seed),
                origin: self.origin * self.scale,
                scale: positive("scale", d.scale, 1.0)? / self.scale,
                frequency: positive("frequency", d.frequency, 1.0)?,
                amplitude: positive("amplitude", d.amplitude, 5.0)?,
                octaves,
                low: colour("low", d.low, 0.1)?,
                high: colour("high", d.high, 0.9)?,
            },
        })
    }
}
