//! Scenes in two stages, as pbrt-v4 and Mitsuba 3 do it:
//! 1. [`desc`]: a plain description parsed from TOML ([`parse`]), which keeps file:line for
//!    every error and loads no heavy data;
//! 2. [`build`]: the render-time [`Scene`], with loaded meshes, acceleration structures and
//!    lights, containing only what the description uses.
pub mod alpha;
pub mod build;
pub mod camera;
pub mod desc;
pub mod error;
pub mod parse;
pub mod render_scene;
pub mod shading_normal;
pub mod transform;

pub use build::{LoadedScene, load_scene, load_scene_in, load_scene_with};
pub use camera::Camera;
pub use error::SceneError;
pub use render_scene::{Scene, SurfaceHit};
