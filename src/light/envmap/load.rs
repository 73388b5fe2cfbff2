//! Reading an environment map file: OpenEXR (`.exr`, the first layer with R, G and B, any
//! sample type) with the `exr` crate, or Radiance HDR (`.hdr`, RGBE) with the `image` crate.
//!
//! The size is checked from the header before any pixel is allocated (a zero side, or one
//! over [`MAX_SIDE`], is refused), and the texels are allocated fallibly: a map too large for
//! memory is an error saying how much it needed, not an abort.
//!
//! Texels that are NaN, infinite or negative are **clamped to 0**, channel by channel, and
//! counted ([`Loaded::clamped`]): the scene builder reports the count as one warning. EXR
//! files from filters and denoisers often carry a few tiny negatives, which should not stop
//! a render; a NaN or infinity would otherwise poison every pixel that sees it.
use crate::image::{ColorSpace, ReadError, RgbImage, read_file};
use crate::os::alloc::{self, OutOfMemory};
use std::path::{Path, PathBuf};

/// The largest width or height accepted, as for image textures.
pub const MAX_SIDE: u32 = crate::texture::image_texture::MAX_SIDE;

/// A decoded map: its linear RGB texels and how many of them were clamped.
#[derive(Debug)]
pub struct Loaded {
    pub image: RgbImage,
    /// Texels with a NaN, infinite or negative channel, now 0 in that channel.
    pub clamped: u64,
}

/// Why an environment map could not be read. The `Display` form starts with the file path.
#[derive(Debug, thiserror::Error)]
pub enum EnvMapError {
    /// The extension is neither `.exr` nor `.hdr`.
    #[error("{}: an environment map is an .exr or .hdr file", path.display())]
    Extension { path: PathBuf },
    /// The file could not be found, opened or read.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The EXR is corrupt, truncated or not an EXR.
    #[error("{}: cannot decode EXR: {source}", path.display())]
    Exr {
        path: PathBuf,
        source: ::exr::error::Error,
    },
    /// The EXR has no layer with channels R, G and B.
    #[error("{}: EXR file has no layer with channels R, G and B", path.display())]
    Channels { path: PathBuf },
    /// The HDR is corrupt, truncated or not a Radiance HDR.
    #[error("{}: cannot decode Radiance HDR: {source}", path.display())]
    Hdr {
        path: PathBuf,
        source: ::image::ImageError,
    },
    /// A side is zero or over [`MAX_SIDE`].
    #[error(
        "{}: image is {width}×{height}; an environment map needs 1 to {MAX_SIDE} pixels a side",
        path.display()
    )]
    Size {
        path: PathBuf,
        width: u64,
        height: u64,
    },
    /// The texels do not fit in memory.
    #[error("{}: {source}", path.display())]
    OutOfMemory { path: PathBuf, source: OutOfMemory },
}

/// Reads the map at `path`, chosen by extension (case-insensitive).
pub fn load(path: &Path) -> Result<Loaded, EnvMapError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let mut image = match ext.as_deref() {
        Some("exr") => read_exr(path)?,
        Some("hdr") => read_hdr(path)?,
        _ => {
            return Err(EnvMapError::Extension {
                path: path.to_path_buf(),
            });
        }
    };
    let mut clamped = 0;
    for t in &mut image.pixels {
        if t.iter().any(|c| !(c.is_finite() && *c >= 0.0)) {
            clamped += 1;
            *t = t.map(|c| if c.is_finite() && c >= 0.0 { c } else { 0.0 });
        }
    }
    Ok(Loaded { image, clamped })
}

/// A Radiance HDR file through the `image` crate's decoder (32-bit float RGB, taken as is).
fn read_hdr(path: &Path) -> Result<RgbImage, EnvMapError> {
    let path_buf = || path.to_path_buf();
    read_file(path, ColorSpace::Linear, MAX_SIDE).map_err(|e| match e {
        ReadError::Io(source) => EnvMapError::Io {
            path: path_buf(),
            source,
        },
        ReadError::Decode(source) => EnvMapError::Hdr {
            path: path_buf(),
            source,
        },
        ReadError::Empty { width, height } | ReadError::TooLarge { width, height } => {
            EnvMapError::Size {
                path: path_buf(),
                width: width.into(),
                height: height.into(),
            }
        }
        ReadError::OutOfMemory(source) => EnvMapError::OutOfMemory {
            path: path_buf(),
            source,
        },
    })
}

/// The first layer of an EXR file with channels R, G and B, as `f32`.
fn read_exr(path: &Path) -> Result<RgbImage, EnvMapError> {
    use ::exr::prelude::{ReadChannels, ReadLayers, Vec2};
    let exr_err = |source| EnvMapError::Exr {
        path: path.to_path_buf(),
        source,
    };
    let open = || {
        crate::os::files::open(path)
            .map(|(r, _)| r)
            .map_err(|source| EnvMapError::Io {
                path: path.to_path_buf(),
                source,
            })
    };
    // The header first: the size is checked before anything is allocated for pixels.
    let meta = ::exr::meta::MetaData::read_from_buffered(open()?, false).map_err(exr_err)?;
    let has = |h: &::exr::meta::header::Header, name: &str| {
        h.channels.list.iter().any(|c| c.name.to_string() == name)
    };
    let Some(header) = meta
        .headers
        .iter()
        .find(|h| ["R", "G", "B"].iter().all(|n| has(h, n)))
    else {
        return Err(EnvMapError::Channels {
            path: path.to_path_buf(),
        });
    };
    let size = header.layer_size;
    let side = |s: usize| s > 0 && s <= MAX_SIDE as usize;
    if !(side(size.width()) && side(size.height())) {
        return Err(EnvMapError::Size {
            path: path.to_path_buf(),
            width: size.width() as u64,
            height: size.height() as u64,
        });
    }
    type Pixels = Result<(usize, Vec<[f32; 3]>), OutOfMemory>;
    let image = ::exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .rgb_channels(
            |res: Vec2<usize>, _: &_| -> Pixels {
                let n = res.width().saturating_mul(res.height());
                let what = || format!("the texels of a {}×{} map", res.width(), res.height());
                Ok((res.width(), alloc::try_filled(n, [0.0f32; 3], what)?))
            },
            |pixels: &mut Pixels, Vec2(x, y): Vec2<usize>, (r, g, b): (f32, f32, f32)| {
                if let Ok((w, px)) = pixels
                    && let Some(p) = px.get_mut(y * *w + x)
                {
                    *p = [r, g, b];
                }
            },
        )
        .first_valid_layer()
        .all_attributes()
        .non_parallel()
        .from_buffered(open()?)
        .map_err(exr_err)?;
    let layer = image.layer_data;
    let (width, height) = (layer.size.width(), layer.size.height());
    let (_, pixels) = layer
        .channel_data
        .pixels
        .map_err(|source| EnvMapError::OutOfMemory {
            path: path.to_path_buf(),
            source,
        })?;
    if !(side(width) && side(height)) || pixels.len() != width * height {
        return Err(EnvMapError::Size {
            path: path.to_path_buf(),
            width: width as u64,
            height: height as u64,
        });
    }
    Ok(RgbImage {
        width: width as u32,
        height: height as u32,
        pixels,
    })
}
