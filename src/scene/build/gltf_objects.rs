//! glTF objects (`[[objects]] type = "gltf"`) expanded into the plain description before the
//! other stages run: each placed mesh group becomes a mesh object whose triangles name their
//! materials, each glTF material a scene material (unless the scene defines one of that name,
//! which then overrides it, as for `.mtl` materials), each texture a scene texture and each
//! punctual light a scene light. An emissive primitive is an emitting mesh object of its own:
//! `emission` is the material's `emissiveFactor` × `KHR_materials_emissive_strength`, and its
//! `emissiveTexture` (sRGB) is the object's `emission_map`. The expanded items keep the glTF object's line, so that a later
//! error names it.
//!
//! The meshes and the images inside the glTF (a `.glb`'s buffer views, `data:` URIs) are
//! [`Virtual`] files, named `FILE#/meshes/3/primitives/0` and `FILE#/images/2`: the later stages
//! read them from memory instead of from disk. Images in files beside the glTF are ordinary
//! texture files.
use crate::gltf::{Alpha, GltfMaterial, GltfScene, ImageSource, LightKind, TexRef};
use crate::mesh::MeshData;
use crate::os::Root;
use crate::scene::desc::{
    LightDesc, MaterialDesc, ObjectDesc, SceneDesc, ShapeKind, TextureDesc, TransformOp,
};
use crate::scene::error::{SceneError, line_of};
use crate::scene::parse::Parsed;
use crate::scene::transform::compose;
use glam::{DAffine3, DMat4};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use toml::Spanned;

/// glTF candela (lm/sr) and lux (lm/m²) to distray's W/sr and W/m²: the 683 lm/W of Blender's
/// glTF importer in its default ("standard") lighting mode, so a file lights as in Blender.
pub const LUMENS_PER_WATT: f64 = 683.0;

/// Files that live in memory: meshes and images from inside glTF files, by full path.
#[derive(Default)]
pub struct Virtual {
    /// Taken by the mesh stage as it loads them.
    pub meshes: BTreeMap<PathBuf, MeshData>,
    /// Every virtual mesh's path (kept after the meshes are taken).
    pub mesh_paths: std::collections::BTreeSet<PathBuf>,
    pub images: BTreeMap<PathBuf, Arc<[u8]>>,
}

/// What expanding a scene's glTF objects gives besides the description.
#[derive(Default)]
pub struct Expanded {
    pub files: Virtual,
    /// The glTF files and their buffers: assets of the scene.
    pub assets: Vec<PathBuf>,
    pub warnings: Vec<String>,
    /// Whether some glTF object brought a light (an emissive primitive or a punctual light).
    pub lights: bool,
}

/// Replaces every glTF object of `parsed` by what its file holds. `loaded` holds glTF files
/// already read (by full path); the others are read here, inside `root` when one is given.
pub fn expand(
    parsed: &mut Parsed<SceneDesc>,
    mut loaded: BTreeMap<PathBuf, GltfScene>,
    root: Option<&Root>,
) -> Result<Expanded, SceneError> {
    let mut out = Expanded::default();
    if !parsed
        .desc
        .objects
        .iter()
        .any(|o| o.get_ref().kind == ShapeKind::Gltf)
    {
        return Ok(out);
    }
    let objects = std::mem::take(&mut parsed.desc.objects);
    let mut expanded = Vec::with_capacity(objects.len());
    for o in objects {
        if o.get_ref().kind != ShapeKind::Gltf {
            expanded.push(o);
            continue;
        }
        let span = o.span();
        let od = o.into_inner();
        let (scene, line) = (parsed.path.clone(), line_of(&parsed.text, span.start));
        let err = |message: String| SceneError::At {
            path: scene.clone(),
            line,
            message,
        };
        check_keys(&od).map_err(err)?;
        let rel = od
            .file
            .clone()
            .ok_or_else(|| err("a gltf object needs `file`".into()))?;
        let full = parsed.dir().join(&rel);
        if let Some(r) = root {
            r.check(&full).map_err(err)?;
        }
        let g = match loaded.remove(&full) {
            Some(g) => g,
            None => crate::gltf::load(&full, root).map_err(|e| err(e.to_string()))?,
        };
        let xf = match &od.transform {
            Some(ops) => compose(ops).map_err(err)?,
            None => DAffine3::IDENTITY,
        };
        let mut ctx = Ctx {
            emission_maps: BTreeMap::new(),
            dir: parsed.dir().to_path_buf(),
            span: span.clone(),
            g: &g,
            xf,
            out: &mut out,
        };
        ctx.materials(&mut parsed.desc).map_err(err)?;
        ctx.objects(od.name.as_deref(), &mut expanded)
            .map_err(err)?;
        ctx.lights(&mut parsed.desc.lights).map_err(err)?;
        if full != parsed.path && !out.assets.contains(&full) {
            out.assets.push(full.clone());
        }
        out.assets.extend(g.files.iter().cloned());
        out.warnings.extend(g.warnings.iter().cloned());
    }
    parsed.desc.objects = expanded;
    Ok(out)
}

/// Only `file`, `name` and `transform` apply to a glTF object.
fn check_keys(od: &ObjectDesc) -> Result<(), String> {
    let present = [
        ("material", od.material.is_some()),
        ("emission", od.emission.is_some()),
        ("emission_map", od.emission_map.is_some()),
        ("two_sided", od.two_sided.is_some()),
        ("samples", od.samples.is_some()),
        ("center", od.center.is_some()),
        ("radius", od.radius.is_some()),
        ("corner", od.corner.is_some()),
        ("edge_u", od.edge_u.is_some()),
        ("edge_v", od.edge_v.is_some()),
        ("point", od.point.is_some()),
        ("normal", od.normal.is_some()),
        ("mesh", od.mesh.is_some()),
    ];
    match super::keys::foreign_key(&present, &[]) {
        Some("material") => Err("key `material` does not apply to a gltf object: define a scene material with the glTF material's name to override it".into()),
        Some(key) => Err(format!("key `{key}` does not apply to a gltf")),
        None => Ok(()),
    }
}

/// One glTF object being expanded.
struct Ctx<'a> {
    /// The scene file's folder: scene paths are relative to it.
    dir: PathBuf,
    span: std::ops::Range<usize>,
    g: &'a GltfScene,
    /// The object's own transform, after the node's.
    xf: DAffine3,
    out: &'a mut Expanded,
    /// The scene texture of each emissive material's `emissiveTexture`, by material index.
    emission_maps: BTreeMap<usize, String>,
}

impl Ctx<'_> {
    /// A full path as the scene names it (relative to the scene's folder when inside it).
    fn rel(&self, full: &Path) -> String {
        full.strip_prefix(&self.dir)
            .unwrap_or(full)
            .display()
            .to_string()
    }

    /// The glTF's materials as scene materials, each with its textures, unless the scene
    /// already has one of that name.
    fn materials(&mut self, desc: &mut SceneDesc) -> Result<(), String> {
        let used: std::collections::BTreeSet<usize> = self
            .g
            .meshes
            .iter()
            .flatten()
            .flatten()
            .flat_map(|grp| grp.materials.iter().copied())
            .collect();
        for &i in &used {
            let m = &self.g.materials[i];
            if let (true, Some(tex)) = (m.emits(), &m.emissive_texture) {
                let name = self.texture(tex, &[1.0; 3], desc)?;
                self.emission_maps.insert(i, name);
            }
            if desc.materials.contains_key(&m.name) {
                continue;
            }
            let table = self.material_table(m, desc)?;
            let md = MaterialDesc::deserialize(toml::Value::Table(table))
                .map_err(|e| format!("glTF material `{}`: {e}", m.name))?;
            desc.materials
                .insert(m.name.clone(), Spanned::new(self.span.clone(), md));
        }
        Ok(())
    }

    /// The scene-format keys of material `m`; its textures are added to `desc`.
    fn material_table(
        &mut self,
        m: &GltfMaterial,
        desc: &mut SceneDesc,
    ) -> Result<toml::Table, String> {
        let mut t = toml::Table::new();
        let rgb = |c: &[f32]| {
            toml::Value::Array(
                c[..3]
                    .iter()
                    .map(|&v| toml::Value::Float(v as f64))
                    .collect(),
            )
        };
        let num = |v: f32| toml::Value::Float(v as f64);
        t.insert("type".into(), "pbr".into());
        let base = match &m.base_color_texture {
            Some(tex) => toml::Value::String(self.texture(tex, &m.base_color[..3], desc)?),
            None => rgb(&m.base_color),
        };
        t.insert("base_color".into(), base);
        t.insert("metallic".into(), num(m.metallic));
        t.insert("roughness".into(), num(m.roughness));
        t.insert("specular".into(), num(m.specular));
        t.insert("specular_color".into(), rgb(&m.specular_color));
        // glTF's ior 0 means "no refraction index"; distray keeps the core spec's 1.5 then.
        t.insert("ior".into(), num(if m.ior >= 1.0 { m.ior } else { 1.5 }));
        if m.transmission > 0.0 {
            t.insert("transmission".into(), num(m.transmission));
        }
        if let Some(tex) = &m.metallic_roughness_texture {
            let name = self.texture(tex, &[1.0; 3], desc)?;
            t.insert("metallic_roughness".into(), name.into());
        }
        // A transmissive surface is seen from both sides whatever `doubleSided` says (light
        // must leave the glass it entered).
        t.insert(
            "two_sided".into(),
            (m.double_sided || m.transmission > 0.0).into(),
        );
        match m.alpha {
            Alpha::Opaque => {}
            Alpha::Mask(_) | Alpha::Blend => {
                let mode = if matches!(m.alpha, Alpha::Blend) {
                    "blend"
                } else {
                    "mask"
                };
                t.insert("alpha_mode".into(), mode.into());
                t.insert("alpha".into(), toml::Value::Float(m.base_color[3] as f64));
                if let Alpha::Mask(c) = m.alpha {
                    t.insert("alpha_cutoff".into(), toml::Value::Float(c as f64));
                }
                if let Some(tex) = &m.base_color_texture {
                    // The base colour texture's alpha channel, untinted.
                    let name = self.texture(tex, &[1.0; 3], desc)?;
                    t.insert("alpha_map".into(), name.into());
                }
            }
        }
        if let Some((tex, scale)) = &m.normal_texture {
            let name = self.texture(tex, &[1.0; 3], desc)?;
            t.insert("normal_map".into(), name.into());
            if *scale != 1.0 {
                t.insert("normal_scale".into(), num(*scale));
            }
        }
        Ok(t)
    }

    /// A scene texture for `tex` tinted by `tint` (the factor it multiplies); its name.
    fn texture(
        &mut self,
        tex: &TexRef,
        tint: &[f32],
        desc: &mut SceneDesc,
    ) -> Result<String, String> {
        let file = match &self.g.images[&tex.image] {
            ImageSource::File(p) => self.rel(p),
            ImageSource::Bytes { name, bytes } => {
                self.out.files.images.insert(name.clone(), bytes.clone());
                self.rel(name)
            }
        };
        let tint_key: Vec<String> = tint.iter().map(|v| format!("{v}")).collect();
        let name = format!(
            "{file}{}{}",
            if tex.clamp { " clamp" } else { "" },
            if tint.iter().all(|&v| v == 1.0) {
                String::new()
            } else {
                format!(" × [{}]", tint_key.join(", "))
            }
        );
        if !desc.textures.contains_key(&name) {
            let mut t = toml::Table::new();
            t.insert("type".into(), "image".into());
            t.insert("file".into(), file.into());
            if tex.clamp {
                t.insert("wrap".into(), "clamp".into());
            }
            if tint.iter().any(|&v| v != 1.0) {
                t.insert(
                    "tint".into(),
                    toml::Value::Array(
                        tint[..3]
                            .iter()
                            .map(|&v| toml::Value::Float(v as f64))
                            .collect(),
                    ),
                );
            }
            let td = TextureDesc::deserialize(toml::Value::Table(t))
                .map_err(|e| format!("glTF texture `{name}`: {e}"))?;
            desc.textures
                .insert(name.clone(), Spanned::new(self.span.clone(), td));
        }
        Ok(name)
    }

    /// One mesh object per placed group, after the objects before it.
    fn objects(
        &mut self,
        name: Option<&str>,
        objects: &mut Vec<Spanned<ObjectDesc>>,
    ) -> Result<(), String> {
        for (m, placed) in &self.g.placements {
            let Some(groups) = &self.g.meshes[*m] else {
                continue;
            };
            let world = self.xf * placed.world;
            for (k, grp) in groups.iter().enumerate() {
                let vpath = PathBuf::from(format!("{}#{}", self.g.path.display(), grp.pointer));
                if self.out.files.mesh_paths.insert(vpath.clone()) {
                    self.out
                        .files
                        .meshes
                        .insert(vpath.clone(), grp.data.clone());
                }
                let mut t = toml::Table::new();
                t.insert("type".into(), "mesh".into());
                t.insert("file".into(), self.rel(&vpath).into());
                let shown = match name {
                    Some(n) => format!("{n}/{}", placed.name),
                    None => placed.name.clone(),
                };
                let shown = if groups.len() > 1 {
                    format!("{shown}#{k}")
                } else {
                    shown
                };
                t.insert("name".into(), shown.into());
                if let Some((e, two)) = grp.emission {
                    t.insert(
                        "emission".into(),
                        toml::Value::Array(
                            e.iter().map(|&v| toml::Value::Float(v as f64)).collect(),
                        ),
                    );
                    t.insert("two_sided".into(), two.into());
                    self.out.lights = true;
                    let material = grp.materials.first();
                    if let Some(map) = material.and_then(|m| self.emission_maps.get(m)) {
                        if grp.data.uvs.is_some() {
                            t.insert("emission_map".into(), map.clone().into());
                        } else {
                            self.out.warnings.push(format!(
                                "{}: {}: emissiveTexture needs TEXCOORD_0, which the primitive lacks: it emits emissiveFactor uniformly",
                                self.g.path.display(),
                                grp.pointer
                            ));
                        }
                    }
                }
                let mut od = ObjectDesc::deserialize(toml::Value::Table(t))
                    .map_err(|e| format!("glTF mesh {}: {e}", grp.pointer))?;
                od.transform = Some(vec![TransformOp::Matrix(rows(&world))]);
                objects.push(Spanned::new(self.span.clone(), od));
            }
        }
        Ok(())
    }

    /// The punctual lights as scene lights.
    fn lights(&mut self, lights: &mut Vec<Spanned<LightDesc>>) -> Result<(), String> {
        for l in &self.g.lights {
            let world = self.xf * l.world;
            let mut t = toml::Table::new();
            match l.kind {
                LightKind::Point => {
                    t.insert("type".into(), "point".into());
                    let p = world.translation;
                    t.insert(
                        "position".into(),
                        toml::Value::Array([p.x, p.y, p.z].map(toml::Value::Float).to_vec()),
                    );
                    let i = l
                        .value
                        .map(|v| toml::Value::Float(v as f64 / LUMENS_PER_WATT));
                    t.insert("intensity".into(), toml::Value::Array(i.to_vec()));
                }
                LightKind::Spot { inner, outer } => {
                    t.insert("type".into(), "spot".into());
                    let p = world.translation;
                    t.insert(
                        "position".into(),
                        toml::Value::Array([p.x, p.y, p.z].map(toml::Value::Float).to_vec()),
                    );
                    t.insert("direction".into(), axis(&world)?);
                    let i = l
                        .value
                        .map(|v| toml::Value::Float(v as f64 / LUMENS_PER_WATT));
                    t.insert("intensity".into(), toml::Value::Array(i.to_vec()));
                    t.insert(
                        "inner_cone".into(),
                        toml::Value::Float((inner as f64).to_degrees()),
                    );
                    t.insert(
                        "outer_cone".into(),
                        toml::Value::Float((outer as f64).to_degrees()),
                    );
                }
                LightKind::Directional => {
                    t.insert("type".into(), "directional".into());
                    t.insert("direction".into(), axis(&world)?);
                    let e = l
                        .value
                        .map(|v| toml::Value::Float(v as f64 / LUMENS_PER_WATT));
                    t.insert("irradiance".into(), toml::Value::Array(e.to_vec()));
                }
            }
            let ld = LightDesc::deserialize(toml::Value::Table(t))
                .map_err(|e| format!("glTF light at node `{}`: {e}", l.node))?;
            lights.push(Spanned::new(self.span.clone(), ld));
            self.out.lights = true;
        }
        Ok(())
    }
}

/// The direction a light node shines along (its −z), as a scene-file array.
fn axis(world: &DAffine3) -> Result<toml::Value, String> {
    let d = world
        .transform_vector3(glam::DVec3::NEG_Z)
        .normalize_or_zero();
    if d == glam::DVec3::ZERO {
        return Err("a light node's transform is degenerate (it has no direction)".into());
    }
    Ok(toml::Value::Array(
        d.to_array().map(toml::Value::Float).to_vec(),
    ))
}

/// A transform as the row-major 4×4 of `TransformOp::Matrix`.
fn rows(xf: &DAffine3) -> [[f64; 4]; 4] {
    let m = DMat4::from(*xf).transpose();
    m.to_cols_array_2d()
}
