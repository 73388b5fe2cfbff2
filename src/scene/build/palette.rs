//! The materials objects use, built once each: the scene's own, named by an object's
//! `material`, and for an OBJ mesh object that names none, the `.mtl` materials its faces
//! name with `usemtl`. A scene material with the same name as an `.mtl` material overrides
//! it; an object's own `material` overrides them all (and then the library is never read).
use super::Builder;
use super::alpha::build_alpha;
use super::materials::{NormalDesc, build_material};
use crate::material::{Diffuse, Material};
use crate::math::Rgb;
use crate::mesh::mtl::MtlMaterial;
use crate::mesh::{MeshData, load_materials};
use crate::scene::alpha::AlphaCut;
use crate::scene::desc::{ObjectDesc, ShapeKind};
use crate::scene::error::SceneError;
use crate::scene::render_scene::SceneInfo;
use crate::scene::shading_normal::NormalMod;
use crate::texture::Texture;
use crate::texture::image_texture::{ColorSpace, Wrap};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// The built materials, indexed by material id, with what each needs per hit.
#[derive(Default)]
pub(super) struct Palette {
    pub materials: Vec<Material>,
    pub two_sided: Vec<bool>,
    pub textures_of: Vec<Option<u32>>,
    pub normals: Vec<NormalMod>,
    /// Per material: the texture whose G and B multiply a `pbr` roughness and metallic.
    pub metallic_roughness_of: Vec<Option<u32>>,
    /// Per material: its coverage (alpha-cut surfaces).
    pub alpha: Vec<Option<AlphaCut>>,
    /// Per scene object: the texture its `emission_map` names (sRGB), if any.
    pub emission_maps: Vec<Option<u32>>,
    pub textures: Vec<Texture>,
    scene_ids: BTreeMap<String, u32>,
    library_ids: BTreeMap<(PathBuf, String), u32>,
    texture_ids: BTreeMap<(String, ColorSpace), u32>,
}

impl Palette {
    fn push(&mut self, bsdf: Material, two_sided: bool, texture: Option<u32>, n: NormalMod) -> u32 {
        self.materials.push(bsdf);
        self.two_sided.push(two_sided);
        self.textures_of.push(texture);
        self.normals.push(n);
        self.metallic_roughness_of.push(None);
        self.alpha.push(None);
        self.materials.len() as u32 - 1
    }
}

impl Builder<'_> {
    /// The material ids of every object: one for most, one per `usemtl` name for an OBJ
    /// object that takes its materials from its library. `meshes` maps each mesh object to
    /// its loaded data and file.
    pub(super) fn palette(
        &mut self,
        meshes: &[Option<(&Path, &MeshData)>],
        info: &mut SceneInfo,
    ) -> Result<(Palette, Vec<Vec<u32>>), SceneError> {
        let mut pal = Palette::default();
        let mut per_object = Vec::with_capacity(meshes.len());
        let mut libraries: BTreeMap<PathBuf, Vec<u32>> = BTreeMap::new();
        for (o, mesh) in self.parsed.desc.objects.iter().zip(meshes) {
            let od = o.get_ref();
            let ids = match (&od.material, mesh) {
                (Some(name), _) => vec![self.scene_material(name, o, &mut pal, info)?],
                (None, Some((path, data)))
                    if data.parts.is_some() && self.virtual_files.mesh_paths.contains(*path) =>
                {
                    // A glTF mesh: its parts name scene materials (the glTF's own, or the
                    // scene's that override them).
                    let parts = data.parts.as_deref().expect("checked");
                    let mut ids = Vec::with_capacity(parts.names.len());
                    for (name, _) in &parts.names {
                        ids.push(self.scene_material(name, o, &mut pal, info)?);
                    }
                    ids
                }
                (None, Some((path, data))) if data.parts.is_some() => {
                    if let Some(ids) = libraries.get(*path) {
                        ids.clone()
                    } else {
                        let parts = data.parts.as_deref().expect("checked");
                        let (lib_path, lib) =
                            load_materials(path, parts, self.root).map_err(|source| {
                                SceneError::Mesh {
                                    path: self.parsed.path.clone(),
                                    line: crate::scene::error::line_of(
                                        &self.parsed.text,
                                        o.span().start,
                                    ),
                                    source,
                                }
                            })?;
                        self.assets.push(lib_path);
                        let mut ids = Vec::with_capacity(lib.len());
                        for m in &lib {
                            ids.push(if self.parsed.desc.materials.contains_key(&m.name) {
                                self.scene_material(&m.name, o, &mut pal, info)?
                            } else {
                                self.library_material(path, m, o, &mut pal, info)?
                            });
                        }
                        libraries.insert(path.to_path_buf(), ids.clone());
                        ids
                    }
                }
                (None, _) => {
                    let what = if od.kind == ShapeKind::Mesh {
                        "this mesh names no OBJ materials (`usemtl`), so the object needs `material`"
                    } else {
                        "the object needs `material`"
                    };
                    return Err(self.err(o, what));
                }
            };
            per_object.push(ids);
            // Without `emission` the key is refused when the object is placed.
            let emission_map = match (&od.emission_map, od.emission) {
                (None, _) | (_, None) => None,
                (Some(t), Some(_)) => Some(self.texture(
                    t,
                    ColorSpace::Srgb,
                    o,
                    &mut pal.texture_ids,
                    &mut pal.textures,
                    info,
                )?),
            };
            pal.emission_maps.push(emission_map);
        }
        Ok((pal, per_object))
    }

    /// The id of scene material `name`, building it (and its textures) on first use.
    fn scene_material(
        &mut self,
        name: &str,
        user: &Spanned<ObjectDesc>,
        pal: &mut Palette,
        info: &mut SceneInfo,
    ) -> Result<u32, SceneError> {
        if let Some(&id) = pal.scene_ids.get(name) {
            return Ok(id);
        }
        let desc = &self.parsed.desc;
        let m = desc.materials.get(name).ok_or_else(|| {
            let known: Vec<&str> = desc.materials.keys().map(|k| k.as_str()).collect();
            self.err(
                user,
                format!(
                    "unknown material `{name}` (the scene defines: {})",
                    known.join(", ")
                ),
            )
        })?;
        let built = build_material(self.parsed, name, m)?;
        // Textures, only those some used material names, each built once.
        let mut tex = |t: &str, space| {
            self.texture(t, space, m, &mut pal.texture_ids, &mut pal.textures, info)
        };
        let texture = match &built.texture {
            None => None,
            Some(t) => Some(tex(t, ColorSpace::Srgb)?),
        };
        let normals = match &built.normals {
            NormalDesc::None => NormalMod::None,
            NormalDesc::Map(t, scale) => {
                let i = tex(t, ColorSpace::Linear)?;
                if !matches!(pal.textures[i as usize], Texture::Image { .. }) {
                    return Err(self.err(
                        m,
                        format!("material `{name}`: `normal_map` must name an image texture"),
                    ));
                }
                NormalMod::Map(i, *scale)
            }
            NormalDesc::Bump(t, s) => {
                let i = tex(t, ColorSpace::Linear)?;
                // A noise texture's height is per world length, and the bend differentiates
                // it in render space: its strength scales as a length. UV heights do not.
                let world = matches!(
                    pal.textures[i as usize],
                    Texture::Turbulence { .. } | Texture::Marble { .. }
                );
                let strength = if world { *s * self.scale as f32 } else { *s };
                NormalMod::Bump(i, strength)
            }
        };
        let metallic_roughness = match &built.metallic_roughness {
            None => None,
            Some(t) => {
                let i = self.texture(
                    t,
                    ColorSpace::Linear,
                    m,
                    &mut pal.texture_ids,
                    &mut pal.textures,
                    info,
                )?;
                if !matches!(pal.textures[i as usize], Texture::Image { .. }) {
                    return Err(self.err(
                        m,
                        format!(
                            "material `{name}`: `metallic_roughness` must name an image texture"
                        ),
                    ));
                }
                Some(i)
            }
        };
        if normals != NormalMod::None {
            info.normal_maps += 1;
        }
        let alpha = match build_alpha(self.parsed, name, m)? {
            None => None,
            Some(spec) => {
                let texture = match &spec.map {
                    None => None,
                    Some(t) => {
                        let i = self.texture(
                            t,
                            ColorSpace::Alpha,
                            m,
                            &mut pal.texture_ids,
                            &mut pal.textures,
                            info,
                        )?;
                        if !matches!(pal.textures[i as usize], Texture::Image { .. }) {
                            return Err(self.err(
                                m,
                                format!(
                                    "material `{name}`: `alpha_map` must name an image texture"
                                ),
                            ));
                        }
                        Some(i)
                    }
                };
                Some(AlphaCut {
                    texture,
                    factor: spec.factor,
                    mode: spec.mode,
                })
            }
        };
        info.materials.push(name.to_string());
        let id = pal.push(built.bsdf, built.two_sided, texture, normals);
        pal.metallic_roughness_of[id as usize] = metallic_roughness;
        pal.alpha[id as usize] = alpha;
        pal.scene_ids.insert(name.to_string(), id);
        Ok(id)
    }

    /// A diffuse material from an `.mtl` entry of the OBJ at `obj`: `Kd`, times the
    /// sRGB `map_Kd` image if it has one.
    fn library_material(
        &mut self,
        obj: &Path,
        m: &MtlMaterial,
        user: &Spanned<ObjectDesc>,
        pal: &mut Palette,
        info: &mut SceneInfo,
    ) -> Result<u32, SceneError> {
        let key = (obj.to_path_buf(), m.name.clone());
        if let Some(&id) = pal.library_ids.get(&key) {
            return Ok(id);
        }
        let file = obj.file_name().map_or_else(
            || obj.display().to_string(),
            |f| f.to_string_lossy().into_owned(),
        );
        let kd = Rgb::from(m.diffuse);
        let texture = match &m.diffuse_map {
            None => None,
            Some(map) => {
                let wrap = if map.clamp { Wrap::Clamp } else { Wrap::Repeat };
                let t = self
                    .textures
                    .image_file(&map.path, ColorSpace::Srgb, wrap, map.scale, kd)
                    .map_err(|e| {
                        self.err(
                            user,
                            format!(
                                "{}:{}: material `{}`: map_Kd: {e}",
                                map.library.display(),
                                map.line,
                                m.name
                            ),
                        )
                    })?;
                let shown = map.path.file_name().map_or_else(
                    || map.path.display().to_string(),
                    |f| f.to_string_lossy().into_owned(),
                );
                info.textures
                    .push(format!("{shown} (image, map_Kd of {file}:{})", m.name));
                pal.textures.push(t);
                Some(pal.textures.len() as u32 - 1)
            }
        };
        info.materials
            .push(format!("{file}:{} (from its .mtl)", m.name));
        let id = pal.push(
            Material::Diffuse(Diffuse { albedo: kd }),
            true,
            texture,
            NormalMod::None,
        );
        pal.library_ids.insert(key, id);
        Ok(id)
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
}
