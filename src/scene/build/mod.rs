//! From description to render-time scene: resolves names and paths, loads each mesh once,
//! builds the BVHs and the lights. Errors name the file and the line of the offending table.
//!
//! The build runs in stages, in order, each in its own file: [`meshes`] (which objects use
//! which file, each loaded once), [`palette`] (the materials and textures objects use),
//! [`objects`] (one function per shape kind), [`merged`] (single-use meshes baked into one
//! BVH), [`lights`] (point, spot and directional lights), [`environment`] (a constant or a
//! map) and [`accel`] (the top-level BVH), after which an emitting map joins the lights (its
//! power needs the bounds), as the directional lights' powers do. [`camera`] checks the camera
//! file and puts it in render space.
use super::desc::{CameraDesc, CameraFile, RenderDesc, SceneDesc, read_point};
use super::error::SceneError;
use super::parse::{Parsed, parse_camera, parse_scene, parse_str};
use super::render_scene::{Scene, SceneInfo};
use crate::light::Distribution1D;
use crate::math::Rgb;
use crate::os::Root;
use glam::{DAffine3, DVec3, Vec3};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use textures::TextureBuilder;
use toml::Spanned;

mod accel;
mod alpha;
mod camera;
mod environment;
mod gltf_file;
mod gltf_objects;
mod keys;
mod lights;
mod materials;
mod merged;
mod meshes;
mod objects;
mod palette;
mod textures;

/// A scene ready to render, with its camera description and default settings.
pub struct LoadedScene {
    /// In render space: world space translated so that the camera sits at the origin.
    pub scene: Scene,
    /// The camera, in render space (its position is the origin).
    pub camera: CameraDesc,
    /// Where render space's origin is in world space: the camera's world position (rounded to
    /// f32; [`LoadedScene::origin_f64`] is exact). Subtract it from a world point, then
    /// multiply by [`LoadedScene::scale`], to get the render-space point.
    pub origin: Vec3,
    /// The camera's world position as read (f64), which the scene's points are measured from.
    pub origin_f64: DVec3,
    /// Render-space lengths per world length: the power of two that puts the camera between
    /// 1 and 2 from its `look_at` point (see [`render_scale`]).
    pub scale: f64,
    pub scene_path: PathBuf,
    pub camera_path: PathBuf,
    pub defaults: RenderDesc,
    /// Every file the render depends on: scene, camera and assets.
    pub files: Vec<PathBuf>,
    /// The scene's `[analytic]` case, if it has a closed-form image.
    pub analytic: Option<super::desc::AnalyticCase>,
    /// What loading repaired or skipped, one counted line each (see
    /// [`crate::mesh::MeshRepairs`]). The scene still renders.
    pub warnings: Vec<String>,
}

impl LoadedScene {
    /// The render-space point of world point `p` (rounded once, from f64).
    pub fn to_render(&self, p: Vec3) -> Vec3 {
        to_render_space(p.as_dvec3(), self.origin_f64, self.scale)
    }

    /// The world point of render-space point `p`.
    pub fn to_world(&self, p: Vec3) -> Vec3 {
        (p.as_dvec3() / self.scale + self.origin_f64).as_vec3()
    }

    /// A world length in render space (exact: the scale is a power of two).
    pub fn render_length(&self, world: f32) -> f32 {
        world * self.scale as f32
    }

    /// Prints the load warnings to stderr, one `distray: warning:` line each.
    pub fn print_warnings(&self) {
        for w in &self.warnings {
            eprintln!("distray: warning: {w}");
        }
    }
}

/// Loads a scene file and its camera (`camera` overrides the scene's default camera; a
/// relative override is taken from the working directory, the scene's own from the scene's
/// folder).
pub fn load_scene(path: &Path, camera: Option<&Path>) -> Result<LoadedScene, SceneError> {
    load_scene_in(path, camera, None)
}

/// As [`load_scene`], reading only files inside `root` when one is given: each path is
/// checked before it is opened (see [`super::root`]).
pub fn load_scene_in(
    path: &Path,
    camera: Option<&Path>,
    root: Option<&Root>,
) -> Result<LoadedScene, SceneError> {
    load_scene_with(path, camera, None, root)
}

/// As [`load_scene_in`], for a glTF scene (`.gltf`, `.glb`) too: then `camera` is a camera
/// file, or the glTF file itself (or `None`) for its own camera, `camera_node` picks that
/// camera by its node's name (see [`gltf_file`]). A TOML scene refuses `camera_node`.
pub fn load_scene_with(
    path: &Path,
    camera: Option<&Path>,
    camera_node: Option<&str>,
    root: Option<&Root>,
) -> Result<LoadedScene, SceneError> {
    if gltf_file::is_gltf(path) {
        return gltf_file::load(path, camera, camera_node, root);
    }
    if camera_node.is_some() {
        return Err(SceneError::File {
            path: path.to_path_buf(),
            message:
                "--camera-node picks a camera of a glTF scene; this scene is TOML (use --camera)"
                    .into(),
        });
    }
    let confine = |p: &Path| match root {
        Some(r) => r.check(p).map(|_| ()).map_err(|message| SceneError::File {
            path: p.to_path_buf(),
            message,
        }),
        None => Ok(()),
    };
    confine(path)?;
    let parsed = parse_scene(path)?;
    let camera_path = match (camera, &parsed.desc.camera) {
        (Some(c), _) => c.to_path_buf(),
        (None, Some(c)) => parsed.dir().join(c.get_ref()),
        (None, None) => {
            return Err(SceneError::File {
                path: path.to_path_buf(),
                message: "the scene names no camera: add `camera = \"../cameras/NAME.toml\"` or pass --camera".into(),
            });
        }
    };
    confine(&camera_path)?;
    let cam = parse_camera(&camera_path)?;
    finish_load(path, parsed, camera_path, cam, root, BTreeMap::new())
}

/// [`load_scene`] from texts already in memory, as if read from `path` and `camera_path`
/// (which name errors and resolve the scene's relative paths; the scene's own `camera` key is
/// ignored). Meshes and image textures that the scene names are still read from disk. For
/// tests and fuzzing.
pub fn load_scene_str(
    path: &Path,
    text: &str,
    camera_path: &Path,
    camera_text: &str,
) -> Result<LoadedScene, SceneError> {
    let parsed = parse_str(path, text.to_string())?;
    let cam = parse_str(camera_path, camera_text.to_string())?;
    finish_load(
        path,
        parsed,
        camera_path.to_path_buf(),
        cam,
        None,
        BTreeMap::new(),
    )
}

/// The rest of [`load_scene_in`], once both files are parsed.
/// `gltfs` holds glTF files already read, by path (a glTF scene's own file).
fn finish_load(
    path: &Path,
    mut parsed: Parsed<SceneDesc>,
    camera_path: PathBuf,
    cam: Parsed<CameraFile>,
    root: Option<&Root>,
    gltfs: BTreeMap<PathBuf, crate::gltf::GltfScene>,
) -> Result<LoadedScene, SceneError> {
    let expanded = gltf_objects::expand(&mut parsed, gltfs, root)?;
    // Render space, as pbrt-v4's camera-world space: the world translated so that the camera
    // is at the origin. Floats are densest near the origin, so a scene far from the world's
    // origin (a Cornell box at 1e5) renders as it would at home; only the input coordinates
    // carry their own rounding. Points are read as f64 and each object's transform is
    // composed with the map into render space in f64, so they are rounded to f32 once, here,
    // where f32 is dense.
    let origin = read_point(cam.desc.position);
    let look_at = read_point(cam.desc.look_at);
    let scale = render_scale(look_at.distance(origin));
    let camera: CameraDesc =
        camera::render_camera(&cam, to_render_space(look_at, origin, scale).into(), scale)?;
    let mut builder = Builder::new(&parsed, origin, scale, root);
    builder.assets.extend(expanded.assets);
    builder.warnings.extend(expanded.warnings);
    builder.textures.virtual_images = expanded.files.images.clone();
    builder.virtual_files = expanded.files;
    let scene = builder.build()?;
    let mut files = vec![path.to_path_buf(), camera_path.clone()];
    files.extend(builder.assets.iter().cloned());
    Ok(LoadedScene {
        scene,
        camera,
        origin: origin.as_vec3(),
        origin_f64: origin,
        scale,
        scene_path: path.to_path_buf(),
        camera_path,
        defaults: builder.render_defaults(),
        files,
        warnings: builder.warnings,
        analytic: parsed.desc.analytic.as_ref().map(|a| a.get_ref().case),
    })
}

/// Render space's scale for a camera `distance` from its `look_at` point: the power of two
/// that brings the distance into [1, 2). A scene scaled by any power of two (camera and
/// lights alike) thus has the same render space, exactly, as at unit scale, so the same image
/// bit for bit, and every scene renders with its numbers near 1, where the few absolute
/// constants (the ray offset near the origin, the bump step) are sized. The exponent is read
/// from the bits, so the choice is exact at every power of two; a distance of zero, or one
/// too small to be normal, keeps scale 1.
pub fn render_scale(distance: f64) -> f64 {
    if !distance.is_normal() {
        return 1.0;
    }
    let exponent = ((distance.to_bits() >> 52) & 0x7ff) as i32 - 1023;
    2f64.powi(-exponent)
}

/// `(p - origin) · scale`, rounded once (computed in f64).
fn to_render_space(p: DVec3, origin: DVec3, scale: f64) -> Vec3 {
    ((p - origin) * scale).as_vec3()
}

/// `xf` followed by the map into render space, in f64 (the scale is a power of two, so the
/// linear part is scaled exactly). Round it, or the points it maps, to f32 once.
fn into_render_space(xf: DAffine3, origin: DVec3, scale: f64) -> DAffine3 {
    DAffine3 {
        matrix3: xf.matrix3 * scale,
        translation: (xf.translation - origin) * scale,
    }
}

struct Builder<'a> {
    parsed: &'a Parsed<SceneDesc>,
    /// Files outside it are not read.
    root: Option<&'a Root>,
    /// Render space's origin in world space.
    origin: DVec3,
    /// Render-space lengths per world length (a power of two).
    scale: f64,
    assets: Vec<PathBuf>,
    warnings: Vec<String>,
    textures: TextureBuilder,
    /// Meshes and images from inside glTF files.
    virtual_files: gltf_objects::Virtual,
}

fn rgb(a: [f32; 3]) -> Rgb {
    Rgb::from(a)
}

impl<'a> Builder<'a> {
    fn new(
        parsed: &'a Parsed<SceneDesc>,
        origin: DVec3,
        scale: f64,
        root: Option<&'a Root>,
    ) -> Self {
        let mut textures = TextureBuilder::new(origin.as_vec3(), scale as f32);
        textures.root = root.cloned();
        Builder {
            parsed,
            root,
            origin,
            scale,
            assets: Vec::new(),
            warnings: Vec::new(),
            textures,
            virtual_files: Default::default(),
        }
    }

    fn render_defaults(&self) -> RenderDesc {
        let r = &self.parsed.desc.render;
        RenderDesc {
            width: r.width,
            height: r.height,
            spp: r.spp,
            integrator: r.integrator,
            max_depth: r.max_depth,
            seed: r.seed,
        }
    }

    fn err<T>(&self, spanned: &Spanned<T>, msg: impl Into<String>) -> SceneError {
        self.parsed.error_at(spanned.span(), msg)
    }

    /// An error about the scene file as a whole.
    fn file_err(&self, message: String) -> SceneError {
        SceneError::File {
            path: self.parsed.path.clone(),
            message,
        }
    }

    /// The stages, in order.
    fn build(&mut self) -> Result<Scene, SceneError> {
        let mut info = SceneInfo::default();
        let mut meshes = self.load_meshes()?;
        // Materials, only those some object uses, and textures, only those they use.
        let (palette, materials) = self.palette(&meshes.of_objects(), &mut info)?;
        self.report_repairs(&meshes, &mut info);
        self.assets.extend(self.textures.files.iter().cloned());
        let mut top = self.objects(&mut meshes, &palette, &materials, &mut info)?;
        top.add_merged(&mut info)
            .map_err(|e| self.file_err(format!("the scene's single-use meshes: {e}")))?;
        self.punctual_lights(&mut top.lights, &mut info)?;
        let mut environment = self.environment(&mut info)?;
        let accel = self.accel(top.prims, top.planes, &mut info)?;
        lights::fit_directional_lights(&mut top.lights, &accel);
        self.environment_light(&mut environment, &accel, &mut top.lights);
        self.summarise(&mut info);
        let light_pick = Distribution1D::new(top.lights.iter().map(|l| l.power()));
        Ok(Scene {
            accel,
            objects: top.objects,
            materials: palette.materials,
            two_sided_materials: palette.two_sided,
            material_textures: palette.textures_of,
            material_normals: palette.normals,
            material_metallic_roughness: palette.metallic_roughness_of,
            has_alpha: palette.alpha.iter().any(Option::is_some),
            material_alpha: palette.alpha,
            textures: palette.textures,
            lights: top.lights,
            light_pick,
            environment,
            info,
        })
    }

    /// The counts the stages do not keep: objects, assets, and what the scene leaves out.
    fn summarise(&self, info: &mut SceneInfo) {
        info.objects = self.parsed.desc.objects.len();
        info.assets = self
            .assets
            .iter()
            .map(|p| p.display().to_string())
            .collect();
        for (unused, what) in [
            (info.distinct_meshes == 0, "triangle BVH"),
            (info.instances == 0, "mesh instancing"),
            (info.area_lights == 0, "area-light sampling tables"),
            (info.textures.is_empty(), "textures"),
            (info.normal_maps == 0, "normal and bump maps"),
        ] {
            if unused {
                info.left_out.push(what.to_string());
            }
        }
    }
}
