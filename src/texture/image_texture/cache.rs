//! [`TextureCache`]: each texture file decoded once per colour space, shared by every
//! material that uses it.
use super::load::{load_bytes, load_named};
use super::{ColorSpace, ImageTexture, TextureError};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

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
        let canonical = crate::os::files::canonical(path).map_err(|source| TextureError::Io {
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

    /// The texture decoded from `bytes` (an image inside a glTF file), which `name` names
    /// (`model.glb#/images/2`), decoded on the first request only.
    pub fn get_bytes(
        &mut self,
        name: &Path,
        bytes: &[u8],
        space: ColorSpace,
    ) -> Result<Arc<ImageTexture>, TextureError> {
        let key = (name.to_path_buf(), space);
        if let Some(texture) = self.textures.get(&key) {
            return Ok(Arc::clone(texture));
        }
        let texture = Arc::new(load_bytes(name, bytes, space)?);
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

#[cfg(test)]
mod tests {
    use super::super::test_files::{TempDir, write_quad};
    use super::*;
    use ::image::Rgb;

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
}
