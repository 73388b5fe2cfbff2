//! glTF 2.0 scenes (`.gltf` and `.glb`), read into what distray renders: meshes placed by the
//! node hierarchy, metallic-roughness materials, cameras and punctual lights.
//!
//! This module knows nothing of distray's scene description; `scene::build::gltf` turns a
//! [`GltfScene`] into objects, materials, textures and lights. Every error names the file and
//! the JSON location ([`GltfError`]); what is skipped (points and lines, occlusion textures,
//! unsupported extensions) is a counted warning.
//!
//! - **Geometry** ([`primitive`]): TRIANGLES, TRIANGLE_STRIP and TRIANGLE_FAN, indexed or not,
//!   with u8/u16/u32 indices, sparse accessors and normalised integer attributes
//!   ([`accessor`]); POSITION, NORMAL (flat shading without it) and TEXCOORD_0. A mesh's
//!   primitives are grouped by the attributes they have, and each emissive primitive is a group
//!   of its own (an area light).
//! - **Graph** ([`graph`]): TRS or matrix transforms composed in f64.
//! - **Materials** ([`material`]).
pub mod accessor;
pub mod error;
pub mod graph;
pub mod material;
pub mod primitive;
pub mod source;

pub use error::GltfError;
pub use material::{Alpha, GltfMaterial, TexRef};
pub use source::ImageSource;

use crate::mesh::{MeshData, MeshParts};
use crate::os::Root;
use glam::{DAffine3, DVec3};
use graph::Placed;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A glTF file, read.
pub struct GltfScene {
    pub path: PathBuf,
    /// Per glTF mesh index, its groups (`None` for meshes no node places).
    pub meshes: Vec<Option<Vec<Group>>>,
    /// The placed meshes: `(mesh index, placement)`.
    pub placements: Vec<(usize, Placed)>,
    /// The file's materials by index, then the spec's default material last.
    pub materials: Vec<GltfMaterial>,
    /// The images the materials use, by image index.
    pub images: BTreeMap<usize, ImageSource>,
    pub cameras: Vec<GltfCamera>,
    pub lights: Vec<GltfLight>,
    /// Every node's name (for `--camera-node` errors).
    pub node_names: Vec<String>,
    /// The files read besides the glTF file: external buffers (images are read later, as
    /// textures).
    pub files: Vec<PathBuf>,
    /// What was skipped or ignored, one line each.
    pub warnings: Vec<String>,
    /// The world-space bounding box of every placed mesh.
    pub bounds: Option<(DVec3, DVec3)>,
}

/// Primitives of one mesh that share their attributes (and, if emissive, their material).
pub struct Group {
    /// `/meshes/<m>/primitives/<p>` of its first primitive.
    pub pointer: String,
    /// Its triangles, with [`MeshParts`] naming each triangle's material.
    pub data: MeshData,
    /// The material index of each part.
    pub materials: Vec<usize>,
    /// A group of one emissive primitive: its emitted radiance and whether both faces emit.
    pub emission: Option<([f32; 3], bool)>,
}

/// A camera placed by a node.
#[derive(Clone, Debug)]
pub struct GltfCamera {
    pub node: String,
    /// Camera to world: the camera looks down its −z with +y up.
    pub world: DAffine3,
    pub projection: Projection,
}

/// A glTF camera's projection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// The vertical field of view (radians) and the aspect ratio, if the file gives one.
    Perspective { yfov: f32, aspect: Option<f32> },
    /// Half the view's width and height.
    Orthographic { xmag: f32, ymag: f32 },
}

/// A punctual light placed by a node.
#[derive(Clone, Debug)]
pub struct GltfLight {
    pub node: String,
    /// Light to world: it shines down its −z.
    pub world: DAffine3,
    /// `color × intensity`: candela for point and spot lights, lux for directional ones.
    pub value: [f32; 3],
    pub kind: LightKind,
}

/// The punctual light types.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightKind {
    Point,
    /// Cone angles in radians.
    Spot {
        inner: f32,
        outer: f32,
    },
    Directional,
}

/// The glTF extensions distray reads; any other in `extensionsUsed` gets one warning.
pub const SUPPORTED_EXTENSIONS: &[&str] = &[
    "KHR_lights_punctual",
    "KHR_materials_emissive_strength",
    "KHR_materials_specular",
    "KHR_materials_ior",
    "KHR_materials_transmission",
];

/// Reads the glTF file at `path`, confined to `root` when one is given.
pub fn load(path: &Path, root: Option<&Root>) -> Result<GltfScene, GltfError> {
    let bytes = crate::os::files::read(path).map_err(|e| GltfError::at(path, "", e.to_string()))?;
    load_bytes(path, &bytes, root)
}

/// [`load`] from bytes already read (for tests and fuzzing); buffers and images that the file
/// names are still read from beside `path`.
pub fn load_bytes(path: &Path, bytes: &[u8], root: Option<&Root>) -> Result<GltfScene, GltfError> {
    let src = source::read(path, bytes, root)?;
    let doc = &src.doc;
    let mut warnings = Vec::new();
    for e in doc.extensions_used() {
        if !SUPPORTED_EXTENSIONS.contains(&e) {
            warnings.push(format!(
                "{}: the extension {e} is not supported and is ignored",
                path.display()
            ));
        }
    }
    let g = graph::walk(path, doc)?;
    let materials = read_materials(path, doc, &mut warnings)?;
    let mut meshes: Vec<Option<Vec<Group>>> = (0..doc.meshes().len()).map(|_| None).collect();
    let mut skipped = 0usize;
    for &(m, _) in &g.meshes {
        if meshes[m].is_none() {
            let mesh = doc.meshes().nth(m).expect("validated index");
            meshes[m] = Some(read_mesh(&src, path, &mesh, &materials, &mut skipped)?);
        }
    }
    if skipped > 0 {
        warnings.push(format!(
            "{}: skipped {skipped} primitives of points or lines (they have no area)",
            path.display()
        ));
    }
    let mut images = BTreeMap::new();
    for m in &materials {
        let texs = [
            &m.base_color_texture,
            &m.metallic_roughness_texture,
            &m.emissive_texture,
        ]
        .into_iter()
        .flatten()
        .chain(m.normal_texture.as_ref().map(|(t, _)| t));
        for t in texs {
            if let std::collections::btree_map::Entry::Vacant(v) = images.entry(t.image) {
                let image = doc.images().nth(t.image).expect("validated index");
                v.insert(src.image(path, &image, root)?);
            }
        }
    }
    let cameras = g
        .cameras
        .iter()
        .map(|(c, p)| camera(path, &doc.cameras().nth(*c).expect("validated index"), p))
        .collect::<Result<Vec<_>, _>>()?;
    let lights = match doc.lights() {
        Some(all) => {
            let all: Vec<_> = all.collect();
            g.lights
                .iter()
                .map(|(l, p)| light(path, &all[*l], p, &mut warnings))
                .collect::<Result<Vec<_>, _>>()?
        }
        None => Vec::new(),
    };
    let bounds = bounds(&meshes, &g.meshes);
    Ok(GltfScene {
        path: path.to_path_buf(),
        meshes,
        placements: g.meshes,
        materials,
        images,
        cameras,
        lights,
        node_names: g.node_names,
        files: src.files,
        warnings,
        bounds,
    })
}

/// Every material, with unique names, then the default material.
fn read_materials(
    path: &Path,
    doc: &::gltf::Document,
    warnings: &mut Vec<String>,
) -> Result<Vec<GltfMaterial>, GltfError> {
    let mut seen = std::collections::BTreeSet::new();
    let mut out = Vec::new();
    for m in doc.materials() {
        let i = m.index().expect("a document's material has an index");
        let mut name = m
            .name()
            .map_or_else(|| format!("material{i}"), str::to_string);
        if !seen.insert(name.clone()) {
            name = format!("{name}#{i}");
            seen.insert(name.clone());
        }
        out.push(material::read_material(path, &m, name, warnings)?);
    }
    out.push(GltfMaterial::default_material());
    Ok(out)
}

/// A mesh's primitives, grouped by the attributes they have (normals, uvs, colours, tangents)
/// and emissive ones alone.
fn read_mesh(
    src: &source::Source,
    path: &Path,
    mesh: &::gltf::Mesh,
    materials: &[GltfMaterial],
    skipped: &mut usize,
) -> Result<Vec<Group>, GltfError> {
    let default = materials.len() - 1;
    // Key: (emissive primitive index or MAX, has normals, has uvs, has colours, has tangents).
    let mut groups: BTreeMap<(usize, bool, bool, bool, bool), Group> = BTreeMap::new();
    for prim in mesh.primitives() {
        let at = format!("/meshes/{}/primitives/{}", mesh.index(), prim.index());
        if !primitive::has_area(prim.mode()) {
            *skipped += 1;
            continue;
        }
        let piece = primitive::read_piece(src, path, &prim, &at)?;
        let mat = prim.material().index().unwrap_or(default);
        let m = &materials[mat];
        let emissive = m.emits();
        let key = (
            if emissive { prim.index() } else { usize::MAX },
            piece.normals.is_some(),
            piece.uvs.is_some(),
            piece.colors.is_some(),
            piece.tangents.is_some(),
        );
        let g = groups.entry(key).or_insert_with(|| Group {
            pointer: at.clone(),
            data: MeshData {
                normals: piece.normals.as_ref().map(|_| Vec::new()),
                uvs: piece.uvs.as_ref().map(|_| Vec::new()),
                colors: piece.colors.as_ref().map(|_| Vec::new()),
                tangents: piece.tangents.as_ref().map(|_| Vec::new()),
                parts: Some(Box::default()),
                ..MeshData::default()
            },
            materials: Vec::new(),
            emission: emissive.then_some((m.emissive, m.double_sided)),
        });
        let base = g.data.positions.len() as u64;
        if base + piece.positions.len() as u64 > u32::MAX as u64 {
            return Err(GltfError::at(
                path,
                at,
                "the mesh has more than 2^32 vertices",
            ));
        }
        let parts = g.data.parts.as_mut().expect("set above");
        let part = match g.materials.iter().position(|&x| x == mat) {
            Some(p) => p,
            None => {
                g.materials.push(mat);
                parts.names.push((m.name.clone(), 0));
                g.materials.len() - 1
            }
        } as u32;
        g.data.positions.extend(&piece.positions);
        if let (Some(n), Some(pn)) = (g.data.normals.as_mut(), piece.normals) {
            n.extend(pn);
        }
        if let (Some(u), Some(pu)) = (g.data.uvs.as_mut(), piece.uvs) {
            u.extend(pu);
        }
        if let (Some(c), Some(pc)) = (g.data.colors.as_mut(), piece.colors) {
            c.extend(pc);
        }
        if let (Some(t), Some(pt)) = (g.data.tangents.as_mut(), piece.tangents) {
            t.extend(pt);
        }
        for t in &piece.triangles {
            g.data.triangles.push(t.map(|k| k + base as u32));
            parts.of_triangle.push(part);
        }
    }
    let mut out = Vec::new();
    for (_, mut g) in groups {
        if g.data.triangles.is_empty() {
            continue;
        }
        let name = PathBuf::from(format!("{}#{}", path.display(), g.pointer));
        g.data = crate::mesh::finish(&name, g.data).map_err(|e| {
            GltfError::at(path, g.pointer.clone(), strip_path(&e.to_string(), &name))
        })?;
        out.push(g);
    }
    let _ = MeshParts::UNTAGGED;
    Ok(out)
}

/// `message` without the leading `NAME: ` a mesh error starts with.
fn strip_path(message: &str, name: &Path) -> String {
    let prefix = format!("{}: ", name.display());
    message.strip_prefix(&prefix).unwrap_or(message).to_string()
}

/// A camera and where it is.
fn camera(path: &Path, c: &::gltf::Camera, p: &Placed) -> Result<GltfCamera, GltfError> {
    let at = format!("/cameras/{}", c.index());
    let projection = match c.projection() {
        ::gltf::camera::Projection::Perspective(q) => {
            let yfov = q.yfov();
            if !(yfov.is_finite() && yfov > 0.0 && yfov < std::f32::consts::PI) {
                return Err(GltfError::at(
                    path,
                    format!("{at}/perspective/yfov"),
                    "must be in (0, π)",
                ));
            }
            let aspect = q.aspect_ratio().filter(|a| a.is_finite() && *a > 0.0);
            Projection::Perspective { yfov, aspect }
        }
        ::gltf::camera::Projection::Orthographic(o) => {
            let (xmag, ymag) = (o.xmag(), o.ymag());
            if !(xmag.is_finite() && ymag.is_finite() && xmag != 0.0 && ymag != 0.0) {
                return Err(GltfError::at(
                    path,
                    format!("{at}/orthographic"),
                    "xmag and ymag must be finite and non-zero",
                ));
            }
            Projection::Orthographic {
                xmag: xmag.abs(),
                ymag: ymag.abs(),
            }
        }
    };
    Ok(GltfCamera {
        node: p.name.clone(),
        world: p.world,
        projection,
    })
}

/// A punctual light and where it is.
fn light(
    path: &Path,
    l: &::gltf::khr_lights_punctual::Light,
    p: &Placed,
    warnings: &mut Vec<String>,
) -> Result<GltfLight, GltfError> {
    let at = format!("/extensions/KHR_lights_punctual/lights/{}", l.index());
    let value = l.color().map(|c| c * l.intensity());
    if !value.iter().all(|v| v.is_finite() && *v >= 0.0) {
        return Err(GltfError::at(
            path,
            at,
            "color × intensity must be finite and non-negative",
        ));
    }
    if l.range().is_some() {
        warnings.push(format!(
            "{}: {at}: `range` is ignored (light falls off as 1/r² to infinity)",
            path.display()
        ));
    }
    let kind = match l.kind() {
        ::gltf::khr_lights_punctual::Kind::Point => LightKind::Point,
        ::gltf::khr_lights_punctual::Kind::Directional => LightKind::Directional,
        ::gltf::khr_lights_punctual::Kind::Spot {
            inner_cone_angle,
            outer_cone_angle,
        } => {
            if !(inner_cone_angle >= 0.0
                && inner_cone_angle < outer_cone_angle
                && outer_cone_angle <= std::f32::consts::FRAC_PI_2)
            {
                return Err(GltfError::at(
                    path,
                    format!("{at}/spot"),
                    "the cone angles must satisfy 0 ≤ inner < outer ≤ π/2",
                ));
            }
            LightKind::Spot {
                inner: inner_cone_angle,
                outer: outer_cone_angle,
            }
        }
    };
    Ok(GltfLight {
        node: p.name.clone(),
        world: p.world,
        value,
        kind,
    })
}

/// The world bounding box of the placed meshes.
fn bounds(meshes: &[Option<Vec<Group>>], placed: &[(usize, Placed)]) -> Option<(DVec3, DVec3)> {
    let mut lo = DVec3::splat(f64::INFINITY);
    let mut hi = DVec3::splat(f64::NEG_INFINITY);
    for (m, p) in placed {
        for g in meshes[*m].iter().flatten() {
            for &v in &g.data.positions {
                let w = p.world.transform_point3(v.as_dvec3());
                lo = lo.min(w);
                hi = hi.max(w);
            }
        }
    }
    (lo.x <= hi.x).then_some((lo, hi))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sparse_strip_under_a_rotated_parent_reads_as_the_spec_says() {
        let path = Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/fuzz/corpus/gltf/sparse_strip.gltf"
        ));
        let g = load(path, None).unwrap();
        let groups = g.meshes[0].as_ref().unwrap();
        assert_eq!(groups.len(), 1);
        let data = &groups[0].data;
        // Sparse: vertex 1 is replaced by (2, 0, 0).
        assert_eq!(data.positions[1], glam::Vec3::new(2.0, 0.0, 0.0));
        assert_eq!(data.positions[3], glam::Vec3::new(1.0, 1.0, 0.0));
        // A strip of four indices: two triangles, the second with its order flipped.
        assert_eq!(data.triangles, [[0, 1, 2], [1, 3, 2]]);
        // The child is scaled by 2 under a parent rotated 90° about z: x becomes 2y.
        let (_, placed) = &g.placements[0];
        let p = placed.world.transform_point3(glam::DVec3::X);
        assert!((p - glam::DVec3::new(0.0, 2.0, 0.0)).length() < 1e-6, "{p}");
        assert!(g.cameras.is_empty() && g.lights.is_empty());
        assert_eq!(g.materials.last().unwrap().name, "gltf-default");
    }
}
