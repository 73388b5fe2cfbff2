//! `distray render model.glb`: a glTF file as the whole scene. It is the scene of one glTF
//! object, with the file's camera (the first one in the scene, or the one whose node
//! `--camera-node` names) unless a camera file is given, and a camera that frames the
//! bounding box when the file has none. A file without any light gets a constant white sky;
//! the load warnings say so.
use super::{BTreeMap, LoadedScene, finish_load};
use crate::gltf::{GltfScene, Projection};
use crate::os::Root;
use crate::scene::desc::CameraFile;
use crate::scene::error::SceneError;
use crate::scene::parse::{Parsed, parse_camera, parse_str};
use glam::DVec3;
use std::path::Path;

/// The vertical field of view of the camera that frames a file without one, in degrees.
pub const FRAMING_FOV: f64 = 40.0;

/// Where the framing camera looks from, seen from the bounding box's centre: in front (+z, where
/// glTF's front is), a little to the right and above, so that a flat model lying in a plane of
/// the axes is not seen edge-on.
pub const FRAMING_DIRECTION: [f64; 3] = [0.5, 0.4, 1.0];

/// The image height of a glTF camera with an aspect ratio (the width follows from it).
pub const ASPECT_HEIGHT: u32 = 512;

/// Whether `path` names a glTF file (by its extension).
pub fn is_gltf(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb"))
}

/// Loads the glTF file at `path` as a scene (see the module doc). `camera` is a camera file,
/// or `path` itself (as a worker is told) for the file's own camera.
pub fn load(
    path: &Path,
    camera: Option<&Path>,
    camera_node: Option<&str>,
    root: Option<&Root>,
) -> Result<LoadedScene, SceneError> {
    let file_err = |p: &Path, message: String| SceneError::File {
        path: p.to_path_buf(),
        message,
    };
    if let Some(r) = root {
        r.check(path).map_err(|m| file_err(path, m))?;
    }
    let g = crate::gltf::load(path, root).map_err(|e| SceneError::File {
        path: path.to_path_buf(),
        message: strip(&e.to_string(), path),
    })?;
    let own_camera = camera.is_none_or(|c| c == path);
    if !own_camera && camera_node.is_some() {
        return Err(file_err(
            path,
            "--camera-node and --camera both choose the camera: give one".into(),
        ));
    }
    let mut warnings = Vec::new();
    let (cam, aspect) = if own_camera {
        own(&g, camera_node, &mut warnings).map_err(|m| file_err(path, m))?
    } else {
        let c = camera.expect("not the file's own");
        if let Some(r) = root {
            r.check(c).map_err(|m| file_err(c, m))?;
        }
        (parse_camera(c)?, None)
    };
    let lit = !g.lights.is_empty()
        || g.meshes
            .iter()
            .flatten()
            .flatten()
            .any(|grp| grp.emission.is_some());
    let file = path.file_name().map_or_else(
        || path.display().to_string(),
        |f| f.to_string_lossy().into_owned(),
    );
    let mut text = format!(
        "[[objects]]\ntype = \"gltf\"\nfile = {}\n",
        toml::Value::String(file)
    );
    if let Some(a) = aspect {
        let width = ((ASPECT_HEIGHT as f32 * a).round() as u32).clamp(1, 16384);
        text += &format!("\n[render]\nwidth = {width}\nheight = {ASPECT_HEIGHT}\n");
    }
    if !lit {
        text += "\n[environment]\nradiance = [1, 1, 1]\n";
        warnings.push(format!(
            "{}: the file has no light (no punctual light, no emissive material): it is lit by a constant white sky",
            path.display()
        ));
    }
    let parsed = parse_str(path, text)?;
    let camera_path = if own_camera {
        path.to_path_buf()
    } else {
        camera.expect("given").to_path_buf()
    };
    let gltfs = BTreeMap::from([(path.to_path_buf(), g)]);
    let mut loaded = finish_load(path, parsed, camera_path, cam, root, gltfs)?;
    loaded.warnings.extend(warnings);
    Ok(loaded)
}

/// The file's own camera (by node name, else the first), or one that frames the scene; with
/// the aspect ratio the file gives.
fn own(
    g: &GltfScene,
    node: Option<&str>,
    warnings: &mut Vec<String>,
) -> Result<(Parsed<CameraFile>, Option<f32>), String> {
    let chosen = match node {
        Some(n) => Some(g.cameras.iter().find(|c| c.node == n).ok_or_else(|| {
            let with: Vec<&str> = g.cameras.iter().map(|c| c.node.as_str()).collect();
            if g.node_names.iter().any(|x| x == n) {
                format!(
                    "node `{n}` carries no camera (the nodes with cameras: {})",
                    list(&with)
                )
            } else {
                format!(
                    "no node is named `{n}` (the nodes with cameras: {})",
                    list(&with)
                )
            }
        })?),
        None => g.cameras.first(),
    };
    let (position, forward, up, lens, aspect) = match chosen {
        Some(c) => {
            let (lens, aspect) = match c.projection {
                Projection::Perspective { yfov, aspect } => {
                    (Lens::Fov((yfov as f64).to_degrees()), aspect)
                }
                Projection::Orthographic { xmag, ymag } => {
                    (Lens::Ortho(xmag as f64, ymag as f64), Some(xmag / ymag))
                }
            };
            let forward = c.world.transform_vector3(DVec3::NEG_Z).normalize_or_zero();
            let up = c.world.transform_vector3(DVec3::Y).normalize_or_zero();
            if forward == DVec3::ZERO || up == DVec3::ZERO {
                return Err(format!(
                    "node `{}`: the camera's transform is degenerate",
                    c.node
                ));
            }
            (c.world.translation, forward, up, lens, aspect)
        }
        None => {
            let (lo, hi) = g
                .bounds
                .ok_or("the file places no mesh: there is nothing to render")?;
            let centre = (lo + hi) * 0.5;
            let radius = ((hi - lo).length() * 0.5).max(1e-6);
            let distance = radius / libm::sin(FRAMING_FOV.to_radians() * 0.5) * 1.05;
            warnings.push(format!(
                "{}: the file has no camera: a camera from the front, right and above (+z, +x, +y) frames its bounding box",
                g.path.display()
            ));
            let from = DVec3::from(FRAMING_DIRECTION).normalize();
            (
                centre + from * distance,
                -from,
                DVec3::Y,
                Lens::Fov(FRAMING_FOV),
                None,
            )
        }
    };
    // The look-at point at the scene's distance, so that render space is scaled to it.
    let distance = match g.bounds {
        Some((lo, hi)) => ((lo + hi) * 0.5 - position)
            .dot(forward)
            .max((hi - lo).length() * 1e-3),
        None => 1.0,
    };
    let distance = if distance.is_normal() { distance } else { 1.0 };
    let look_at = position + forward * distance;
    // Written as a camera file and parsed as one, so that it is checked as any camera is.
    let mut t = toml::Table::new();
    let arr = |v: DVec3| toml::Value::Array(v.to_array().map(toml::Value::Float).to_vec());
    t.insert("position".into(), arr(position));
    t.insert("look_at".into(), arr(look_at));
    t.insert("up".into(), arr(up));
    match lens {
        Lens::Fov(fov) => {
            t.insert("fov".into(), toml::Value::Float(fov));
            t.insert("fov_axis".into(), "y".into());
        }
        Lens::Ortho(xmag, ymag) => {
            t.insert("type".into(), "orthographic".into());
            t.insert("xmag".into(), toml::Value::Float(xmag));
            t.insert("ymag".into(), toml::Value::Float(ymag));
        }
    }
    let text = toml::to_string(&t).map_err(|e| format!("the glTF camera: {e}"))?;
    let parsed: Parsed<CameraFile> =
        parse_str(&g.path, text).map_err(|e| format!("the glTF camera: {e}"))?;
    Ok((parsed, aspect))
}

/// A glTF camera's projection as a camera file gives it.
enum Lens {
    /// The vertical field of view, degrees.
    Fov(f64),
    /// Half the view's width and height.
    Ortho(f64, f64),
}

/// `a, b, c`, or `none`.
fn list(names: &[&str]) -> String {
    if names.is_empty() {
        "none".into()
    } else {
        names.join(", ")
    }
}

/// A glTF error's text without its leading `PATH: ` (the scene error adds it).
fn strip(message: &str, path: &Path) -> String {
    let prefix = format!("{}: ", path.display());
    message.strip_prefix(&prefix).unwrap_or(message).to_string()
}
