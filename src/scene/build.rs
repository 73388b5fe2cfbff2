//! From description to render-time scene: resolves names and paths, loads each mesh once,
//! builds the BVHs and the lights. Errors name the file and the line of the offending table.
use super::desc::{CameraDesc, ObjectDesc, RenderDesc, SceneDesc, ShapeKind};
use super::error::SceneError;
use super::parse::{Parsed, parse_camera, parse_scene, parse_str};
use super::render_scene::{Object, Scene, SceneInfo};
use super::root::Root;
use super::textures::TextureBuilder;
use super::transform::{compose, is_similarity};
use crate::geometry::{Accel, Instance, Mesh, Plane, Quad, Shape, Sphere, accel::TopPrim};
use crate::light::{AreaLight, Distribution1D, EmitterShape, Light, PointLight};
use crate::math::Rgb;
use crate::mesh::{MeshData, load_mesh};
use crate::texture::Texture;
use crate::texture::image_texture::ColorSpace;
use glam::{Affine3A, Vec3, Vec3A};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use toml::Spanned;

mod palette;

/// A scene ready to render, with its camera description and default settings.
pub struct LoadedScene {
    /// In render space: world space translated so that the camera sits at the origin.
    pub scene: Scene,
    /// The camera, in render space (its position is the origin).
    pub camera: CameraDesc,
    /// Where render space's origin is in world space: the camera's world position. Subtract
    /// it from a world point to get the render-space point.
    pub origin: Vec3,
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
    finish_load(path, parsed, camera_path, cam, root)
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
    finish_load(path, parsed, camera_path.to_path_buf(), cam, None)
}

/// The rest of [`load_scene_in`], once both files are parsed.
fn finish_load(
    path: &Path,
    parsed: Parsed<SceneDesc>,
    camera_path: PathBuf,
    mut cam: Parsed<CameraDesc>,
    root: Option<&Root>,
) -> Result<LoadedScene, SceneError> {
    // Render space, as pbrt-v4's camera-world space: the world translated so that the camera
    // is at the origin. Floats are densest near the origin, so a scene far from the world's
    // origin (a Cornell box at 1e5) renders as it would at home; only the input coordinates
    // carry their own rounding.
    let origin = Vec3::from(cam.desc.position);
    cam.desc.position = [0.0; 3];
    cam.desc.look_at = to_render_space(Vec3::from(cam.desc.look_at), origin).into();
    let mut builder = Builder::new(&parsed, origin, root);
    let scene = builder.build()?;
    let mut files = vec![path.to_path_buf(), camera_path.clone()];
    files.extend(builder.assets.iter().cloned());
    Ok(LoadedScene {
        scene,
        camera: cam.desc,
        origin,
        scene_path: path.to_path_buf(),
        camera_path,
        defaults: builder.render_defaults(),
        files,
        warnings: builder.warnings,
        analytic: parsed.desc.analytic.as_ref().map(|a| a.get_ref().case),
    })
}

/// `p - origin`, rounded once (computed in f64).
fn to_render_space(p: Vec3, origin: Vec3) -> Vec3 {
    (p.as_dvec3() - origin.as_dvec3()).as_vec3()
}

/// `xf` followed by the translation into render space, its translation rounded once.
fn into_render_space(xf: Affine3A, origin: Vec3) -> Affine3A {
    Affine3A {
        matrix3: xf.matrix3,
        translation: to_render_space(xf.translation.into(), origin).into(),
    }
}

/// The render-space box of a top-level shape (an empty box for a mesh without triangles).
fn top_bounds(shape: &Shape) -> obvhs::aabb::Aabb {
    match shape {
        Shape::Sphere(s) => s.bounds(),
        Shape::Quad(q) => q.bounds(),
        Shape::Instance(i) => match &i.transform {
            Some(m) => crate::geometry::sphere::transform_aabb(&m.0, &i.mesh.bounds),
            None => i.mesh.bounds,
        },
    }
}

/// Whether `b` is empty or lies within ±[`crate::mesh::MAX_COORDINATE`] (NaN is not).
fn within_range(b: &obvhs::aabb::Aabb) -> bool {
    let max = crate::mesh::MAX_COORDINATE;
    b.min.cmpgt(b.max).any() || (b.min.abs().max(b.max.abs())).max_element() <= max
}

/// A loaded mesh file and the objects that use it.
struct MeshSlot {
    data: Option<MeshData>,
    users: usize,
}

struct Builder<'a> {
    parsed: &'a Parsed<SceneDesc>,
    /// Files outside it are not read.
    root: Option<&'a Root>,
    /// Render space's origin in world space.
    origin: Vec3,
    assets: Vec<PathBuf>,
    warnings: Vec<String>,
    textures: TextureBuilder,
}

fn rgb(a: [f32; 3]) -> Rgb {
    Rgb::from(a)
}

impl<'a> Builder<'a> {
    fn new(parsed: &'a Parsed<SceneDesc>, origin: Vec3, root: Option<&'a Root>) -> Self {
        let mut textures = TextureBuilder::new(origin);
        textures.root = root.cloned();
        Builder {
            parsed,
            root,
            origin,
            assets: Vec::new(),
            warnings: Vec::new(),
            textures,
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

    /// The index of texture `name` (named by material `user`), building it on first use.
    fn texture<T>(
        &mut self,
        name: &str,
        space: ColorSpace,
        user: &Spanned<T>,
        ids: &mut BTreeMap<(String, ColorSpace), u32>,
        textures: &mut Vec<Texture>,
        info: &mut SceneInfo,
    ) -> Result<u32, SceneError> {
        if let Some(&i) = ids.get(&(name.to_string(), space)) {
            return Ok(i);
        }
        let desc = &self.parsed.desc;
        let t = desc.textures.get(name).ok_or_else(|| {
            let known: Vec<&str> = desc.textures.keys().map(|k| k.as_str()).collect();
            self.err(
                user,
                format!(
                    "unknown texture `{name}` (the scene defines: {})",
                    if known.is_empty() {
                        "none".to_string()
                    } else {
                        known.join(", ")
                    }
                ),
            )
        })?;
        let seed = desc.render.seed.unwrap_or(0);
        let built = self.textures.build(self.parsed, name, t, seed, space)?;
        info.textures.push(format!("{name} ({})", built.kind()));
        textures.push(built);
        ids.insert((name.to_string(), space), textures.len() as u32 - 1);
        Ok(textures.len() as u32 - 1)
    }

    fn err<T>(&self, spanned: &Spanned<T>, msg: impl Into<String>) -> SceneError {
        self.parsed.error_at(spanned.span(), msg)
    }

    fn build(&mut self) -> Result<Scene, SceneError> {
        let desc = &self.parsed.desc;
        let mut info = SceneInfo::default();

        // Count the users of each mesh file, to know which are instanced.
        let mut slots: BTreeMap<PathBuf, MeshSlot> = BTreeMap::new();
        let mut object_mesh: Vec<Option<PathBuf>> = Vec::with_capacity(desc.objects.len());
        for o in &desc.objects {
            let od = o.get_ref();
            let path = if od.kind == ShapeKind::Mesh {
                let rel =
                    match (&od.mesh, &od.file) {
                        (Some(name), None) => {
                            &desc
                                .meshes
                                .get(name)
                                .ok_or_else(|| {
                                    self.err(
                                        o,
                                        format!(
                                            "unknown mesh `{name}`: define it under [meshes.{name}]"
                                        ),
                                    )
                                })?
                                .get_ref()
                                .file
                        }
                        (None, Some(f)) => f,
                        _ => return Err(self.err(
                            o,
                            "a mesh object needs exactly one of `mesh` (a [meshes] name) or `file`",
                        )),
                    };
                let p = self.parsed.dir().join(rel);
                if let Some(r) = self.root {
                    r.check(&p).map_err(|m| self.err(o, m))?;
                }
                slots
                    .entry(p.clone())
                    .or_insert(MeshSlot {
                        data: None,
                        users: 0,
                    })
                    .users += 1;
                Some(p)
            } else {
                None
            };
            object_mesh.push(path);
        }
        // Load each file once, in a fixed order.
        for (path, slot) in slots.iter_mut() {
            let line_obj = desc
                .objects
                .iter()
                .zip(&object_mesh)
                .find(|(_, p)| p.as_ref() == Some(path))
                .map(|(o, _)| o)
                .expect("a slot has a user");
            let data = load_mesh(path).map_err(|source| SceneError::Mesh {
                path: self.parsed.path.clone(),
                line: super::error::line_of(&self.parsed.text, line_obj.span().start),
                source,
            })?;
            self.assets.push(path.clone());
            slot.data = Some(data);
        }
        // Materials, only those some object uses, and textures, only those they use.
        let object_meshes: Vec<Option<(&Path, &MeshData)>> = object_mesh
            .iter()
            .map(|p| {
                p.as_ref().map(|p| {
                    let data = slots[p].data.as_ref().expect("loaded");
                    (p.as_path(), data)
                })
            })
            .collect();
        let (palette, object_materials) = self.palette(&object_meshes, &mut info)?;
        drop(object_meshes);
        for (path, slot) in &slots {
            let m = slot.data.as_ref().expect("loaded");
            let r = &m.repairs;
            info.skipped_triangles += r.dropped_triangles + r.degenerate_triangles;
            self.warnings
                .extend(r.warnings(path, m.triangles.len(), info.normal_maps > 0));
        }
        self.assets.extend(self.textures.files.iter().cloned());
        let mut shared: BTreeMap<PathBuf, Arc<Mesh>> = BTreeMap::new();

        let mut objects = Vec::new();
        let mut prims = Vec::new();
        let mut planes = Vec::new();
        let mut lights = Vec::new();
        let mut merged = [
            MergedMesh::default(),
            MergedMesh::default(),
            MergedMesh::default(),
            MergedMesh::default(),
        ];

        for ((o, mesh_path), mats) in desc.objects.iter().zip(&object_mesh).zip(&object_materials) {
            let od = o.get_ref();
            let id = objects.len() as u32;
            // The object ids of its parts: itself, then one more per extra `.mtl` material.
            let part_objects: Vec<u32> = (id..id + mats.len() as u32).collect();
            let xf = match &od.transform {
                Some(ops) => compose(ops).map_err(|m| self.err(o, m))?,
                None => Affine3A::IDENTITY,
            };
            let xf = into_render_space(xf, self.origin);
            self.check_keys(o)?;
            let emission = od.emission.map(rgb);
            if let Some(e) = emission
                && (!e.is_finite() || e.min_element() < 0.0)
            {
                return Err(self.err(o, "emission must be finite and non-negative"));
            }
            let emits = emission.is_some_and(|e| e.max_element() > 0.0);
            let two_sided = od.two_sided.unwrap_or(false);
            let samples = od.samples.unwrap_or(1);
            let mut emitter: Option<EmitterShape> = None;
            match od.kind {
                ShapeKind::Sphere => {
                    info.spheres += 1;
                    let r = od
                        .radius
                        .ok_or_else(|| self.err(o, "a sphere needs `radius`"))?;
                    if !(r > 0.0 && r.is_finite()) {
                        return Err(
                            self.err(o, format!("radius must be positive and finite, not {r}"))
                        );
                    }
                    let c = Vec3::from(od.center.unwrap_or([0.0; 3]));
                    // A rotation matters only to a sphere whose surface is mapped: keep it
                    // (and the transformed intersection) only then.
                    let m0 = mats[0] as usize;
                    let mapped = palette.textures_of[m0].is_some()
                        || palette.normals[m0] != super::shading_normal::NormalMod::None;
                    let scale = xf.matrix3.x_axis.length();
                    let rotated = !xf
                        .matrix3
                        .abs_diff_eq(glam::Mat3A::from_diagonal(Vec3::splat(scale)), 1e-6 * scale);
                    let sphere = if is_similarity(&xf) && !(mapped && rotated && !emits) {
                        Sphere {
                            center: xf.transform_point3a(c.into()),
                            radius: r * scale,
                            transform: None,
                        }
                    } else {
                        Sphere {
                            center: c.into(),
                            radius: r,
                            transform: Some(Box::new((xf, xf.inverse()))),
                        }
                    };
                    if emits {
                        if sphere.transform.is_some() {
                            return Err(self.err(
                                o,
                                "an emissive sphere cannot have a non-uniform scale or shear",
                            ));
                        }
                        emitter = Some(EmitterShape::Sphere {
                            center: sphere.center.into(),
                            radius: sphere.radius,
                        });
                    }
                    prims.push(TopPrim {
                        shape: Shape::Sphere(sphere),
                        object: id,
                    });
                }
                ShapeKind::Quad => {
                    info.quads += 1;
                    let (c, u, v) = match (od.corner, od.edge_u, od.edge_v) {
                        (Some(c), Some(u), Some(v)) => (Vec3::from(c), Vec3::from(u), Vec3::from(v)),
                        (None, None, None) => (Vec3::new(-1.0, -1.0, 0.0), Vec3::new(2.0, 0.0, 0.0), Vec3::new(0.0, 2.0, 0.0)),
                        _ => return Err(self.err(o, "a quad needs all of `corner`, `edge_u`, `edge_v`, or none (the square [-1,1]² in z = 0, placed by `transform`)")),
                    };
                    let q = Quad::new(
                        xf.transform_point3a(c.into()),
                        xf.transform_vector3a(u.into()),
                        xf.transform_vector3a(v.into()),
                    )
                    .ok_or_else(|| {
                        self.err(o, "the quad is degenerate: its edges are parallel or zero")
                    })?;
                    if emits {
                        emitter = Some(EmitterShape::Quad {
                            corner: q.corner.into(),
                            edge_u: q.edge_u.into(),
                            edge_v: q.edge_v.into(),
                            n: q.n.into(),
                        });
                    }
                    prims.push(TopPrim {
                        shape: Shape::Quad(q),
                        object: id,
                    });
                }
                ShapeKind::Plane => {
                    info.planes += 1;
                    if emits {
                        return Err(self.err(o, "an infinite plane cannot emit: use a quad"));
                    }
                    let n = od
                        .normal
                        .ok_or_else(|| self.err(o, "a plane needs `normal`"))?;
                    let p = xf.transform_point3a(Vec3A::from(od.point.unwrap_or([0.0; 3])));
                    let n = xf.inverse().matrix3.transpose() * Vec3A::from(n);
                    let plane = Plane::new(p, n).ok_or_else(|| {
                        self.err(o, "the plane's normal must be non-zero and finite")
                    })?;
                    planes.push((plane, id));
                }
                ShapeKind::Mesh => {
                    info.mesh_objects += 1;
                    let path = mesh_path.as_ref().expect("mesh objects have a path");
                    let slot = slots.get_mut(path).expect("loaded");
                    let identity = xf == Affine3A::IDENTITY;
                    if emits {
                        let data = slot
                            .data
                            .as_ref()
                            .or_else(|| shared.get(path).map(|m| &m.data))
                            .expect("loaded");
                        let nt = xf.inverse().matrix3.transpose();
                        let tris: Vec<[Vec3; 3]> = data
                            .triangles
                            .iter()
                            .map(|t| {
                                let mut v =
                                    t.map(|k| xf.transform_point3(data.positions[k as usize]));
                                if xf.matrix3.determinant() < 0.0 {
                                    v.swap(1, 2);
                                }
                                // With vertex normals the front face follows them (as in
                                // Scene::intersect), so the light's sampled side must too.
                                if let Some(n) = &data.normals {
                                    let avg: Vec3 = t.iter().map(|&k| n[k as usize]).sum();
                                    let avg = Vec3::from(nt * Vec3A::from(avg));
                                    if (v[1] - v[0]).cross(v[2] - v[0]).dot(avg) < 0.0 {
                                        v.swap(1, 2);
                                    }
                                }
                                v
                            })
                            .collect();
                        let pick = Distribution1D::new(
                            tris.iter()
                                .map(|t| (t[1] - t[0]).cross(t[2] - t[0]).length()),
                        )
                        .ok_or_else(|| self.err(o, "an emissive mesh needs triangles with area"))?;
                        emitter = Some(EmitterShape::Triangles { tris, pick });
                    }
                    if slot.users > 1 {
                        let mesh = match shared.get(path) {
                            Some(m) => m.clone(),
                            None => {
                                let m = Arc::new(Mesh::new(slot.data.take().expect("loaded once")));
                                info.distinct_meshes += 1;
                                info.instanced_meshes += 1;
                                info.unique_triangles += m.triangle_count();
                                info.bvh_build_seconds += m.build_seconds;
                                shared.insert(path.clone(), m.clone());
                                m
                            }
                        };
                        info.instances += 1;
                        info.instanced_triangles += mesh.triangle_count();
                        prims.push(TopPrim {
                            shape: Shape::Instance(Instance {
                                mesh,
                                transform: (!identity).then(|| Box::new((xf, xf.inverse()))),
                                tri_objects: None,
                                part_objects: (part_objects.len() > 1)
                                    .then(|| part_objects.clone().into_boxed_slice()),
                            }),
                            object: id,
                        });
                    } else {
                        let data = slot.data.take().expect("single users take their data");
                        let k = data.normals.is_some() as usize + 2 * data.uvs.is_some() as usize;
                        merged[k].append(&data, &xf, &part_objects);
                    }
                }
            }
            let light = match emitter {
                Some(shape) => {
                    let l = AreaLight::new(shape, emission.expect("emits"), two_sided, samples)
                        .ok_or_else(|| self.err(o, "an emitter needs a surface with area"))?;
                    lights.push(Light::Area(l));
                    info.area_lights += 1;
                    Some(lights.len() as u32 - 1)
                }
                None => None,
            };
            let name = od
                .name
                .clone()
                .unwrap_or_else(|| format!("{}#{}", od.kind.name(), id));
            for (k, &material) in mats.iter().enumerate() {
                objects.push(Object {
                    name: if k == 0 {
                        name.clone()
                    } else {
                        format!("{name} part {k}")
                    },
                    material,
                    light,
                });
            }
        }
        for m in merged {
            if m.data.triangles.is_empty() {
                continue;
            }
            let mesh = Mesh::new(m.data);
            info.distinct_meshes += 1;
            info.unique_triangles += mesh.triangle_count();
            info.instanced_triangles += mesh.triangle_count();
            info.bvh_build_seconds += mesh.build_seconds;
            let object = m.objects[0];
            prims.push(TopPrim {
                shape: Shape::Instance(Instance {
                    mesh: Arc::new(mesh),
                    transform: None,
                    tri_objects: Some(m.objects),
                    part_objects: None,
                }),
                object,
            });
        }
        for l in &desc.lights {
            let ld = l.get_ref();
            let intensity = rgb(ld.intensity);
            if !intensity.is_finite()
                || intensity.min_element() < 0.0
                || !Vec3::from(ld.position).is_finite()
            {
                return Err(self.err(
                    l,
                    "a point light needs a finite position and a finite, non-negative intensity",
                ));
            }
            lights.push(Light::Point(PointLight {
                position: to_render_space(Vec3::from(ld.position), self.origin),
                intensity,
            }));
            info.point_lights += 1;
        }
        let environment = match &desc.environment {
            Some(e) => {
                let r = rgb(e.get_ref().radiance);
                if !r.is_finite() || r.min_element() < 0.0 {
                    return Err(self.err(e, "environment radiance must be finite and non-negative"));
                }
                info.environment = true;
                Some(r)
            }
            None => None,
        };
        if desc.objects.is_empty() {
            return Err(SceneError::File {
                path: self.parsed.path.clone(),
                message: "the scene has no objects: nothing to render".into(),
            });
        }
        // obvhs's top-level build multiplies box extents into f32 costs: boxes far beyond any
        // real scene overflow them and make it index out of bounds (found by fuzzing).
        if prims.iter().any(|p| !within_range(&top_bounds(&p.shape))) {
            return Err(SceneError::File {
                path: self.parsed.path.clone(),
                message: format!(
                    "an object reaches beyond ±{:e} of the camera: too far for f32 ray tracing",
                    crate::mesh::MAX_COORDINATE
                ),
            });
        }
        let accel = Accel::new(prims, planes);
        info.bvh_build_seconds += accel.build_seconds;
        info.objects = desc.objects.len();
        info.assets = self
            .assets
            .iter()
            .map(|p| p.display().to_string())
            .collect();
        let light_pick = Distribution1D::new(lights.iter().map(|l| l.power()));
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
        Ok(Scene {
            accel,
            objects,
            materials: palette.materials,
            two_sided_materials: palette.two_sided,
            material_textures: palette.textures_of,
            material_normals: palette.normals,
            textures: palette.textures,
            lights,
            light_pick,
            environment,
            info,
        })
    }

    /// Rejects keys that do not apply to the object's type.
    fn check_keys(&self, o: &Spanned<ObjectDesc>) -> Result<(), SceneError> {
        let d = o.get_ref();
        let present = [
            ("center", d.center.is_some(), ShapeKind::Sphere),
            ("radius", d.radius.is_some(), ShapeKind::Sphere),
            ("corner", d.corner.is_some(), ShapeKind::Quad),
            ("edge_u", d.edge_u.is_some(), ShapeKind::Quad),
            ("edge_v", d.edge_v.is_some(), ShapeKind::Quad),
            ("point", d.point.is_some(), ShapeKind::Plane),
            ("normal", d.normal.is_some(), ShapeKind::Plane),
            ("mesh", d.mesh.is_some(), ShapeKind::Mesh),
            ("file", d.file.is_some(), ShapeKind::Mesh),
        ];
        for (key, set, kind) in present {
            if set && kind != d.kind {
                return Err(self.err(
                    o,
                    format!("key `{key}` does not apply to a {}", d.kind.name()),
                ));
            }
        }
        if d.emission.is_none() && (d.two_sided.is_some() || d.samples.is_some()) {
            return Err(self.err(
                o,
                "`two_sided` and `samples` apply only to emitters (objects with `emission`)",
            ));
        }
        Ok(())
    }
}

/// Single-use meshes baked into world space and merged into one BVH.
#[derive(Default)]
struct MergedMesh {
    data: MeshData,
    objects: Vec<u32>,
}

impl MergedMesh {
    /// Appends `m`, whose triangles belong to `objects[0]`, or with several objects to
    /// `objects[part of the triangle]`.
    fn append(&mut self, m: &MeshData, xf: &Affine3A, objects: &[u32]) {
        let base = self.data.positions.len() as u32;
        self.data
            .positions
            .extend(m.positions.iter().map(|&p| xf.transform_point3(p)));
        if let Some(n) = &m.normals {
            let nt = xf.inverse().matrix3.transpose();
            let out = self.data.normals.get_or_insert_with(Vec::new);
            out.extend(
                n.iter()
                    .map(|&v| Vec3::from(nt * Vec3A::from(v)).normalize_or_zero()),
            );
        }
        if let Some(uv) = &m.uvs {
            self.data
                .uvs
                .get_or_insert_with(Vec::new)
                .extend_from_slice(uv);
        }
        // A mirroring transform reverses the winding; swap two corners so that the front
        // face stays the one the normal transform (inverse transpose) maps, as for instances.
        let mirrored = xf.matrix3.determinant() < 0.0;
        self.data.triangles.extend(m.triangles.iter().map(|t| {
            let t = t.map(|k| k + base);
            if mirrored { [t[0], t[2], t[1]] } else { t }
        }));
        match (&m.parts, objects) {
            (Some(parts), [_, _, ..]) => self
                .objects
                .extend(parts.of_triangle.iter().map(|&k| objects[k as usize])),
            _ => self
                .objects
                .extend(std::iter::repeat_n(objects[0], m.triangles.len())),
        }
    }
}
