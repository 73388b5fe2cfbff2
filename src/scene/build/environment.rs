//! The environment: a constant radiance, or an equirectangular map read from a file (relative
//! to the scene file, inside the root when one confines reads, recorded as an asset). An
//! emitting map also becomes the last light of the list, so it is built after the top-level
//! BVH, whose bounds give the light's power.
use super::{Builder, rgb};
use crate::geometry::Accel;
use crate::light::envmap::load::load;
use crate::light::{EnvLight, EnvMap, Environment, Light};
use crate::scene::error::SceneError;
use crate::scene::render_scene::SceneInfo;
use std::sync::Arc;

impl Builder<'_> {
    /// The environment of rays that leave the scene, if it has one; an emitting map is
    /// appended to `lights`.
    pub(super) fn environment(
        &mut self,
        accel: &Accel,
        lights: &mut Vec<Light>,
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
        let light = if map.emits() {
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
            Some((lights.len() - 1) as u32)
        } else {
            None
        };
        info.environment = Some(format!(
            "map {} ({width}×{height}, rotation {rotation}°, scale {scale})",
            path.display()
        ));
        Ok(Some(Environment::Map { map, light }))
    }
}
