//! Render settings: the scene's `[render]` defaults, overridden by flags.
use crate::scene::desc::{IntegratorKind, RenderDesc};

/// Everything that, with the scene and camera, determines the image.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Settings {
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub integrator: IntegratorKind,
    pub max_depth: u32,
    pub seed: u64,
}

impl Settings {
    pub const DEFAULT_WIDTH: u32 = 512;
    pub const DEFAULT_HEIGHT: u32 = 512;
    pub const DEFAULT_SPP: u32 = 16;
    pub const DEFAULT_MAX_DEPTH: u32 = 8;
    /// The largest image: 16384² pixels, a 12 GiB film of f64 sums and sums of squares.
    pub const MAX_PIXELS: u64 = 1 << 28;

    /// The scene's defaults, falling back to distray's.
    pub fn from_scene(r: &RenderDesc) -> Self {
        Settings {
            width: r.width.unwrap_or(Self::DEFAULT_WIDTH),
            height: r.height.unwrap_or(Self::DEFAULT_HEIGHT),
            spp: r.spp.unwrap_or(Self::DEFAULT_SPP),
            integrator: r.integrator.unwrap_or(IntegratorKind::Path),
            max_depth: r.max_depth.unwrap_or(Self::DEFAULT_MAX_DEPTH),
            seed: r.seed.unwrap_or(0),
        }
    }

    /// Checks the ranges; the message names the setting.
    pub fn validate(&self) -> Result<(), String> {
        if self.width == 0 || self.height == 0 || self.width > 1 << 16 || self.height > 1 << 16 {
            return Err(format!(
                "size {}x{}: each side must be in 1..=65536",
                self.width, self.height
            ));
        }
        let pixels = self.width as u64 * self.height as u64;
        if pixels > Self::MAX_PIXELS {
            return Err(format!(
                "size {}x{} has {pixels} pixels; at most {} (16384x16384) fit the film's 48 bytes per pixel",
                self.width,
                self.height,
                Self::MAX_PIXELS
            ));
        }
        if self.spp == 0 {
            return Err("spp must be at least 1".into());
        }
        if self.max_depth == 0 {
            return Err("max_depth must be at least 1 (1 = emitters seen directly)".into());
        }
        Ok(())
    }
}
