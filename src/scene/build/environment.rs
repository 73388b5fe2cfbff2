//! The environment: a constant radiance, or an equirectangular map read from a file (relative
//! to the scene file, inside the root when one confines reads, recorded as an asset). It is
//! read with the lights; an emitting map becomes the last light of the list once the
//! top-level BVH is built, whose bounds give the light's power.
use super::{Builder, rgb};
use crate::geometry::Accel;
use crate::light::envmap::load::load;
use crate::light::{EnvLight, EnvMap, Environment, Light};
use crate::scene::error::SceneError;
use crate::scene::render_scene::SceneInfo;
use std::sync::Arc;

impl Builder<'_> {
    /// The environment of rays that leave the scene, if it has one (a map not yet a light:
    /// see [`Builder::environment_light`]).
    pub(super) fn environment(
        &mut self,
        info: &mut SceneInfo,
    ) -> Result<Option<Environment>, SceneError> {
        let Some(e) = &self.parsed.desc.environment else {
            return Ok(None);
        };
        let d = e.get_ref();
        let file = match (&d.radiance, &d.file) {
            (Some(r), None) => {
                for (key, given) in [
                    ("rotation", d.rotation.is_some()),
                    ("scale", d.scale.is_some()),
                    ("samples", d.samples.is_some()),
                ] {
                    if given {
                        return Err(self.err(
                            e,
                            format!("`{key}` applies to an environment `file`, not `radiance`"),
                        ));
                    }
                }
                let r = rgb(*r);
                if !r.is_finite() || r.min_element() < 0.0 {
                    return Err(self.err(e, "environment radiance must be finite and non-negative"));
                }
                info.environment = Some(format!("constant {r}"));
                return Ok(Some(Environment::Constant(r)));
            }
            (None, Some(f)) => f,
            _ => {
                return Err(self.err(
                    e,
                    "the environment needs exactly one of `radiance` (a constant) or `file` (a map)",
                ));
            }
        };
        let scale = d.scale.unwrap_or(1.0);
        if !(scale.is_finite() && scale >= 0.0) {
            return Err(self.err(
                e,
                format!("environment `scale` must be finite and non-negative, not {scale}"),
            ));
        }
        let rotation = d.rotation.unwrap_or(0.0);
        if !rotation.is_finite() {
            return Err(self.err(e, "environment `rotation` must be finite (degrees)"));
        }
        let samples = d.samples.unwrap_or(1);
        if samples == 0 {
            return Err(self.err(e, "environment `samples` must be at least 1"));
        }
        let path = self.parsed.dir().join(file);
        if let Some(root) = self.root {
            root.check(&path)
                .map_err(|m| self.err(e, format!("environment `file`: {m}")))?;
        }
        let loaded = load(&path).map_err(|m| self.err(e, format!("environment `file`: {m}")))?;
        if loaded.clamped > 0 {
            self.warnings.push(format!(
                "{}: {} texels with a NaN, infinite or negative channel; those channels were set to 0",
                path.display(),
                loaded.clamped
            ));
        }
        let (width, height) = (loaded.image.width, loaded.image.height);
        let map = EnvMap::new(loaded.image, scale, rotation)
            .map_err(|m| self.err(e, format!("environment `file` {}: {m}", path.display())))?;
        let map = Arc::new(map);
        self.assets.push(path.clone());
        info.environment = Some(format!(
            "map {} ({width}×{height}, rotation {rotation}°, scale {scale})",
            path.display()
        ));
        Ok(Some(Environment::Map { map, light: None }))
    }

    /// Appends an emitting map of `environment` to `lights` as a light, its power from the
    /// bounds of `accel`, and records its index in the environment.
    pub(super) fn environment_light(
        &self,
        environment: &mut Option<Environment>,
        accel: &Accel,
        lights: &mut Vec<Light>,
    ) {
        let Some(Environment::Map { map, light }) = environment else {
            return;
        };
        if !map.emits() {
            return;
        }
        let samples = self
            .parsed
            .desc
            .environment
            .as_ref()
            .and_then(|e| e.get_ref().samples)
            .unwrap_or(1);
        let bounds = accel.bounds();
        let radius = 0.5 * (bounds.max - bounds.min).length();
        // A scene of planes only has no finite bounds: render space's unit length, the
        // camera's distance to its `look_at`, stands in.
        let radius = if radius.is_finite() && radius > 0.0 {
            radius
        } else {
            1.0
        };
        lights.push(Light::Environment(EnvLight::new(
            map.clone(),
            samples,
            radius,
        )));
        *light = Some((lights.len() - 1) as u32);
    }
}

#[cfg(test)]
mod tests {
    use crate::image::{RgbImage, write_image};
    use crate::light::{Environment, Light};
    use crate::os::Root;
    use crate::scene::build::{LoadedScene, load_scene_in, load_scene_str};
    use crate::scene::error::SceneError;
    use glam::Vec3;
    use std::path::Path;

    const OBJECTS: &str = "[materials.m]\ntype = \"diffuse\"\nalbedo = [0.5, 0.5, 0.5]\n\n\
        [[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"m\"\n";
    const CAMERA: &str = "position = [0, 0, 4]\nlook_at = [0, 0, 0]\nup = [0, 1, 0]\nfov = 40\n";

    /// The scene whose line 3 opens `[environment]` with `lines`.
    fn scene(dir: &Path, lines: &str) -> Result<LoadedScene, SceneError> {
        let text = format!("[render]\nspp = 1\n[environment]\n{lines}\n\n{OBJECTS}");
        load_scene_str(
            &dir.join("scene.toml"),
            &text,
            &dir.join("camera.toml"),
            CAMERA,
        )
    }

    /// The error of `lines`, which names the scene file's `[environment]` line and `what`.
    fn refused(dir: &Path, lines: &str, what: &str) {
        let Err(e) = scene(dir, lines) else {
            panic!("{lines:?} was accepted");
        };
        let msg = e.to_string();
        let at = format!("{}:3: ", dir.join("scene.toml").display());
        assert!(msg.starts_with(&at), "{msg}");
        assert!(msg.contains(what), "{msg}");
    }

    #[test]
    fn bad_environments_are_errors_naming_the_line() {
        let dir = crate::os::temp_dir("envmap-errors");
        refused(&dir, "file = \"nope.exr\"", "nope.exr");
        std::fs::write(dir.join("notes.exr"), "this is not an image\n").unwrap();
        refused(&dir, "file = \"notes.exr\"", "notes.exr: cannot decode EXR");
        std::fs::write(dir.join("notes.hdr"), "this is not an image\n").unwrap();
        refused(
            &dir,
            "file = \"notes.hdr\"",
            "notes.hdr: cannot decode Radiance HDR",
        );
        std::fs::write(dir.join("sky.png"), "?").unwrap();
        refused(&dir, "file = \"sky.png\"", "an .exr or .hdr file");
        // A truncated EXR, and an HDR whose header gives no pixels.
        let good = dir.join("good.exr");
        write_image(&good, &RgbImage::from_fn(16, 8, |x, _| [x as f32; 3])).unwrap();
        let bytes = std::fs::read(&good).unwrap();
        std::fs::write(dir.join("cut.exr"), &bytes[..bytes.len() / 2]).unwrap();
        refused(&dir, "file = \"cut.exr\"", "cut.exr");
        std::fs::write(
            dir.join("zero.hdr"),
            "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 0 +X 4\n",
        )
        .unwrap();
        refused(&dir, "file = \"zero.hdr\"", "zero.hdr");
        // Exactly one of `radiance` and `file`; map keys only with a map.
        let one = "exactly one of `radiance`";
        refused(&dir, "radiance = [1, 1, 1]\nfile = \"good.exr\"", one);
        refused(&dir, "scale = 2", one);
        refused(
            &dir,
            "radiance = [1, 1, 1]\nrotation = 90",
            "`rotation` applies",
        );
        refused(&dir, "file = \"good.exr\"\nscale = -1", "`scale`");
        refused(&dir, "file = \"good.exr\"\nsamples = 0", "`samples`");
        refused(&dir, "radiance = [1, -1, 1]", "non-negative");
        assert!(
            scene(
                &dir,
                "file = \"good.exr\"\nscale = 2\nrotation = 30\nsamples = 4"
            )
            .is_ok()
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_map_is_an_asset_a_light_and_clamped_where_not_finite() {
        let dir = crate::os::temp_dir("envmap-asset");
        let sky = RgbImage::from_fn(8, 4, |x, y| match (x, y) {
            (0, 0) => [f32::NAN, 1.0, 1.0],
            (1, 0) => [-2.0, f32::INFINITY, 1.0],
            _ => [0.5, 0.25, 1.0],
        });
        write_image(&dir.join("sky.exr"), &sky).unwrap();
        let loaded = scene(&dir, "file = \"sky.exr\"\nscale = 2").unwrap();
        assert!(loaded.files.contains(&dir.join("sky.exr")));
        assert_eq!(loaded.warnings.len(), 1);
        assert!(
            loaded.warnings[0].contains("sky.exr: 2 texels"),
            "{:?}",
            loaded.warnings
        );
        let info = loaded.scene.info.environment.as_deref().unwrap();
        assert!(info.starts_with("map ") && info.contains("8×4"), "{info}");
        let Some(Environment::Map {
            map,
            light: Some(li),
        }) = &loaded.scene.environment
        else {
            panic!("a map that emits is a light");
        };
        assert!(matches!(
            loaded.scene.lights[*li as usize],
            Light::Environment(_)
        ));
        assert!(loaded.scene.light_pick.is_some());
        // Scaled; the bad channels are 0 and the good ones kept. (0, 0) is the top-left
        // pixel, around the zenith and −z; a direction a little off +y towards −z finds it.
        let top_left = Vec3::new(0.01, 1.0, -0.05).normalize();
        assert_eq!(map.radiance(top_left), Vec3::new(0.0, 2.0, 2.0));
        assert_eq!(map.radiance(-Vec3::Y), Vec3::new(1.0, 0.5, 2.0));
        // A black map is looked up but is no light.
        write_image(&dir.join("black.exr"), &RgbImage::new(4, 2)).unwrap();
        let loaded = scene(&dir, "file = \"black.exr\"").unwrap();
        assert!(loaded.scene.lights.is_empty());
        assert!(matches!(
            loaded.scene.environment,
            Some(Environment::Map { light: None, .. })
        ));
        // A constant stays a constant.
        let loaded = scene(&dir, "radiance = [0.5, 0.5, 0.5]").unwrap();
        assert!(
            matches!(loaded.scene.environment, Some(Environment::Constant(c)) if c == Vec3::splat(0.5))
        );
        assert!(loaded.scene.lights.is_empty());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn radiance_hdr_files_load() {
        use ::image::codecs::hdr::HdrEncoder;
        let dir = crate::os::temp_dir("envmap-hdr");
        let texels: Vec<::image::Rgb<f32>> = (0..8 * 4)
            .map(|i| ::image::Rgb([0.5, 0.25 * (i % 8) as f32, 2.0]))
            .collect();
        let file = std::fs::File::create(dir.join("sky.hdr")).unwrap();
        HdrEncoder::new(std::io::BufWriter::new(file))
            .encode(&texels, 8, 4)
            .unwrap();
        let loaded = scene(&dir, "file = \"sky.hdr\"").unwrap();
        let Some(Environment::Map { map, .. }) = &loaded.scene.environment else {
            panic!("a map");
        };
        assert_eq!((map.width(), map.height()), (8, 4));
        // +x is a quarter across: column 2. RGBE keeps these values exactly.
        assert_eq!(
            map.radiance(Vec3::new(1.0, 0.1, 0.01)),
            Vec3::new(0.5, 0.5, 2.0)
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_map_outside_the_root_is_not_read() {
        let dir = crate::os::temp_dir("envmap-root");
        let inner = dir.join("served");
        std::fs::create_dir_all(&inner).unwrap();
        write_image(&dir.join("sky.exr"), &RgbImage::new(4, 2)).unwrap();
        let text = format!("[environment]\nfile = \"../sky.exr\"\n\n{OBJECTS}");
        std::fs::write(inner.join("scene.toml"), text).unwrap();
        std::fs::write(inner.join("camera.toml"), CAMERA).unwrap();
        let root = Root::new(&inner).unwrap();
        let scene_path = inner.join("scene.toml");
        let camera_path = inner.join("camera.toml");
        let e = load_scene_in(&scene_path, Some(&camera_path), Some(&root))
            .err()
            .expect("outside the root");
        let msg = e.to_string();
        assert!(
            msg.contains("scene.toml:1: ") && msg.contains("outside the served folder"),
            "{msg}"
        );
        assert!(load_scene_in(&scene_path, Some(&camera_path), None).is_ok());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
