//! The object loop: each object's transform into render space and its checks, then one
//! function per shape kind, which adds the top-level primitive (or the plane, or the triangles
//! baked into a merged mesh) and says what the object emits from, if it glows.
use super::keys::foreign_key;
use super::merged::MergedMesh;
use super::meshes::{MeshSlot, Meshes};
use super::palette::Palette;
use super::{Builder, into_render_space, rgb};
use crate::geometry::{Instance, Mesh, Plane, Quad, Shape, Sphere, accel::TopPrim};
use crate::light::{AreaLight, EmitterShape, Light};
use crate::scene::desc::{ObjectDesc, ShapeKind, read_point};
use crate::scene::error::SceneError;
use crate::scene::render_scene::{Object, SceneInfo};
use crate::scene::shading_normal::NormalMod;
use crate::scene::transform::{compose, is_similarity, to_f32};
use glam::{Affine3A, DAffine3, DVec3, Vec3, Vec3A};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use toml::Spanned;

/// What the object loop builds.
#[derive(Default)]
pub(super) struct TopLevel {
    /// One per object and per extra `.mtl` part.
    pub objects: Vec<Object>,
    pub prims: Vec<TopPrim>,
    pub planes: Vec<(Plane, u32)>,
    /// The area lights so far; point lights follow.
    pub lights: Vec<Light>,
    /// Single-use meshes, by which attributes they have (bit 0 normals, bit 1 uvs, bit 2
    /// colours, bit 3 tangents): a mesh without one pays nothing for it.
    pub merged: [MergedMesh; 16],
    /// Meshes with several users, built once.
    shared: BTreeMap<PathBuf, Arc<Mesh>>,
}

/// The object being placed.
struct Item<'o> {
    o: &'o Spanned<ObjectDesc>,
    id: u32,
    /// Object space to render space, rounded to f32: for directions, normals and instances.
    xf: Affine3A,
    /// The same in f64, unrounded: points go through it and are rounded once.
    xf64: DAffine3,
    /// Whether its emission is positive somewhere.
    emits: bool,
    /// Its emission map, a texture index.
    emission_map: Option<u32>,
}

impl Builder<'_> {
    /// Places every object, in order; `materials` holds each object's material ids.
    pub(super) fn objects(
        &self,
        meshes: &mut Meshes,
        palette: &Palette,
        materials: &[Vec<u32>],
        info: &mut SceneInfo,
    ) -> Result<TopLevel, SceneError> {
        let mut top = TopLevel::default();
        let objects = self.parsed.desc.objects.iter().zip(&meshes.of_object);
        for (k, ((o, path), mats)) in objects.zip(materials).enumerate() {
            self.object(
                o,
                path.as_deref(),
                mats,
                palette.emission_maps[k],
                palette,
                &mut meshes.slots,
                &mut top,
                info,
            )?;
        }
        Ok(top)
    }

    #[allow(clippy::too_many_arguments)]
    fn object(
        &self,
        o: &Spanned<ObjectDesc>,
        mesh: Option<&Path>,
        mats: &[u32],
        emission_map: Option<u32>,
        palette: &Palette,
        slots: &mut BTreeMap<PathBuf, MeshSlot>,
        top: &mut TopLevel,
        info: &mut SceneInfo,
    ) -> Result<(), SceneError> {
        let od = o.get_ref();
        let id = top.objects.len() as u32;
        let xf = match &od.transform {
            Some(ops) => compose(ops).map_err(|m| self.err(o, m))?,
            None => DAffine3::IDENTITY,
        };
        let xf64 = into_render_space(xf, self.origin, self.scale);
        let xf = to_f32(&xf64).map_err(|m| self.err(o, m))?;
        self.check_keys(o)?;
        let emission = od.emission.map(rgb);
        if let Some(e) = emission
            && (!e.is_finite() || e.min_element() < 0.0)
        {
            return Err(self.err(o, "emission must be finite and non-negative"));
        }
        let item = Item {
            o,
            id,
            xf,
            xf64,
            emits: emission.is_some_and(|e| e.max_element() > 0.0),
            emission_map,
        };
        let emitter = match od.kind {
            ShapeKind::Sphere => {
                // A rotation matters only to a sphere whose surface is mapped.
                let m0 = mats[0] as usize;
                let mapped =
                    palette.textures_of[m0].is_some() || palette.normals[m0] != NormalMod::None;
                self.sphere(&item, mapped, top, info)?
            }
            ShapeKind::Quad => self.quad(&item, top, info)?,
            ShapeKind::Plane => self.plane(&item, top, info)?,
            ShapeKind::Mesh => {
                let path = mesh.expect("mesh objects have a path");
                self.mesh(&item, path, mats.len(), slots, top, info)?
            }
            ShapeKind::Gltf => {
                return Err(self.err(o, "a gltf object is expanded before it is placed"));
            }
        };
        let light = match emitter {
            Some(shape) => {
                let two_sided = od.two_sided.unwrap_or(false);
                let samples = od.samples.unwrap_or(1);
                let mut l = AreaLight::new(shape, emission.expect("emits"), two_sided, samples)
                    .ok_or_else(|| self.err(o, "an emitter needs a surface with area"))?;
                if let Some(t) = item.emission_map {
                    l = l.with_map(palette.textures[t as usize].clone());
                }
                top.lights.push(Light::Area(l));
                info.area_lights += 1;
                Some(top.lights.len() as u32 - 1)
            }
            None => None,
        };
        let name = od
            .name
            .clone()
            .unwrap_or_else(|| format!("{}#{}", od.kind.name(), id));
        for (k, &material) in mats.iter().enumerate() {
            top.objects.push(Object {
                name: if k == 0 {
                    name.clone()
                } else {
                    format!("{name} part {k}")
                },
                material,
                light,
            });
        }
        Ok(())
    }

    /// A sphere: its centre and radius moved into render space when the transform is a
    /// similarity (and, for a `mapped` sphere that does not emit, no rotation), else kept in
    /// object space with the transform.
    fn sphere(
        &self,
        item: &Item,
        mapped: bool,
        top: &mut TopLevel,
        info: &mut SceneInfo,
    ) -> Result<Option<EmitterShape>, SceneError> {
        let (o, od, xf) = (item.o, item.o.get_ref(), item.xf);
        info.spheres += 1;
        let r = od
            .radius
            .ok_or_else(|| self.err(o, "a sphere needs `radius`"))?;
        if !(r > 0.0 && r.is_finite()) {
            return Err(self.err(o, format!("radius must be positive and finite, not {r}")));
        }
        let c = read_point(od.center.unwrap_or([0.0; 3]));
        let scale = xf.matrix3.x_axis.length();
        let rotated = !xf
            .matrix3
            .abs_diff_eq(glam::Mat3A::from_diagonal(Vec3::splat(scale)), 1e-6 * scale);
        let sphere = if is_similarity(&xf) && !(mapped && rotated && !item.emits) {
            Sphere {
                center: item.xf64.transform_point3(c).as_vec3a(),
                radius: r * scale,
                transform: None,
            }
        } else {
            // The centre joins the transform (in f64), which is rounded once.
            let xf = if c == DVec3::ZERO {
                xf
            } else {
                to_f32(&(item.xf64 * DAffine3::from_translation(c))).map_err(|m| self.err(o, m))?
            };
            Sphere {
                center: Vec3A::ZERO,
                radius: r,
                transform: Some(Box::new((xf, xf.inverse()))),
            }
        };
        let mut emitter = None;
        if item.emits {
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
        top.prims.push(TopPrim {
            shape: Shape::Sphere(sphere),
            object: item.id,
        });
        Ok(emitter)
    }

    /// A parallelogram, given by a corner and two edges (by default the square [-1,1]² in
    /// z = 0).
    fn quad(
        &self,
        item: &Item,
        top: &mut TopLevel,
        info: &mut SceneInfo,
    ) -> Result<Option<EmitterShape>, SceneError> {
        let (o, od, xf) = (item.o, item.o.get_ref(), item.xf);
        info.quads += 1;
        let (c, u, v) = match (od.corner, od.edge_u, od.edge_v) {
            (Some(c), Some(u), Some(v)) => (read_point(c), Vec3::from(u), Vec3::from(v)),
            (None, None, None) => (DVec3::new(-1.0, -1.0, 0.0), Vec3::new(2.0, 0.0, 0.0), Vec3::new(0.0, 2.0, 0.0)),
            _ => return Err(self.err(o, "a quad needs all of `corner`, `edge_u`, `edge_v`, or none (the square [-1,1]² in z = 0, placed by `transform`)")),
        };
        let q = Quad::new(
            item.xf64.transform_point3(c).as_vec3a(),
            xf.transform_vector3a(u.into()),
            xf.transform_vector3a(v.into()),
        )
        .ok_or_else(|| self.err(o, "the quad is degenerate: its edges are parallel or zero"))?;
        let emitter = item.emits.then(|| EmitterShape::Quad {
            corner: q.corner.into(),
            edge_u: q.edge_u.into(),
            edge_v: q.edge_v.into(),
            n: q.n.into(),
        });
        top.prims.push(TopPrim {
            shape: Shape::Quad(q),
            object: item.id,
        });
        Ok(emitter)
    }

    /// An infinite plane, through `point` (by default the origin) with normal `normal`. It
    /// cannot emit.
    fn plane(
        &self,
        item: &Item,
        top: &mut TopLevel,
        info: &mut SceneInfo,
    ) -> Result<Option<EmitterShape>, SceneError> {
        let (o, od, xf) = (item.o, item.o.get_ref(), item.xf);
        info.planes += 1;
        if item.emits {
            return Err(self.err(o, "an infinite plane cannot emit: use a quad"));
        }
        let n = od
            .normal
            .ok_or_else(|| self.err(o, "a plane needs `normal`"))?;
        let p = item
            .xf64
            .transform_point3(read_point(od.point.unwrap_or([0.0; 3])))
            .as_vec3a();
        let n = xf.inverse().matrix3.transpose() * Vec3A::from(n);
        let plane = Plane::new(p, n)
            .ok_or_else(|| self.err(o, "the plane's normal must be non-zero and finite"))?;
        top.planes.push((plane, item.id));
        Ok(None)
    }

    /// A mesh object of `parts` materials: an instance of a shared mesh when several objects
    /// use the file, else its triangles baked into render space and merged.
    fn mesh(
        &self,
        item: &Item,
        path: &Path,
        parts: usize,
        slots: &mut BTreeMap<PathBuf, MeshSlot>,
        top: &mut TopLevel,
        info: &mut SceneInfo,
    ) -> Result<Option<EmitterShape>, SceneError> {
        let (id, xf) = (item.id, item.xf);
        info.mesh_objects += 1;
        // The object ids of its parts: itself, then one more per extra `.mtl` material.
        let part_objects: Vec<u32> = (id..id + parts as u32).collect();
        let slot = slots.get_mut(path).expect("loaded");
        let mut emitter = None;
        if item.emits {
            let data = slot
                .data
                .as_ref()
                .or_else(|| top.shared.get(path).map(|m| &m.data))
                .expect("loaded");
            let mapped = item.emission_map.is_some();
            emitter = Some(self.triangle_emitter(item.o, data, &xf, &item.xf64, mapped)?);
        }
        if slot.users > 1 {
            let mesh = match top.shared.get(path) {
                Some(m) => m.clone(),
                None => {
                    let data = slot.data.take().expect("loaded once");
                    let m = Arc::new(Mesh::new(data).map_err(|e| self.mesh_oom(item.o, path, e))?);
                    info.distinct_meshes += 1;
                    info.instanced_meshes += 1;
                    info.unique_triangles += m.triangle_count();
                    info.bvh_build_seconds += m.build_seconds;
                    top.shared.insert(path.to_path_buf(), m.clone());
                    m
                }
            };
            info.instances += 1;
            info.instanced_triangles += mesh.triangle_count();
            let identity = xf == Affine3A::IDENTITY;
            top.prims.push(TopPrim {
                shape: Shape::Instance(Instance {
                    mesh,
                    transform: (!identity).then(|| Box::new((xf, xf.inverse()))),
                    tri_objects: None,
                    part_objects: (part_objects.len() > 1).then(|| part_objects.into_boxed_slice()),
                }),
                object: id,
            });
        } else {
            let data = slot.data.take().expect("single users take their data");
            let k = data.normals.is_some() as usize
                + 2 * data.uvs.is_some() as usize
                + 4 * data.colors.is_some() as usize
                + 8 * data.tangents.is_some() as usize;
            top.merged[k]
                .append(&data, &xf, &item.xf64, &part_objects)
                .map_err(|e| self.mesh_oom(item.o, path, e))?;
        }
        Ok(emitter)
    }

    /// The error of mesh object `o` (of the file `path`) that ran out of memory.
    fn mesh_oom(
        &self,
        o: &Spanned<ObjectDesc>,
        path: &Path,
        source: crate::os::OutOfMemory,
    ) -> SceneError {
        SceneError::Mesh {
            path: self.parsed.path.clone(),
            line: crate::scene::error::line_of(&self.parsed.text, o.span().start),
            source: crate::mesh::MeshError::OutOfMemory {
                path: path.to_path_buf(),
                source,
            },
        }
    }

    /// Rejects keys that do not apply to the object's type.
    fn check_keys(&self, o: &Spanned<ObjectDesc>) -> Result<(), SceneError> {
        let d = o.get_ref();
        let allowed: &[&str] = match d.kind {
            ShapeKind::Sphere => &["center", "radius"],
            ShapeKind::Quad => &["corner", "edge_u", "edge_v"],
            ShapeKind::Plane => &["point", "normal"],
            ShapeKind::Mesh | ShapeKind::Gltf => &["mesh", "file"],
        };
        let present = [
            ("center", d.center.is_some()),
            ("radius", d.radius.is_some()),
            ("corner", d.corner.is_some()),
            ("edge_u", d.edge_u.is_some()),
            ("edge_v", d.edge_v.is_some()),
            ("point", d.point.is_some()),
            ("normal", d.normal.is_some()),
            ("mesh", d.mesh.is_some()),
            ("file", d.file.is_some()),
        ];
        if let Some(key) = foreign_key(&present, allowed) {
            return Err(self.err(
                o,
                format!("key `{key}` does not apply to a {}", d.kind.name()),
            ));
        }
        if d.emission.is_none()
            && (d.two_sided.is_some() || d.samples.is_some() || d.emission_map.is_some())
        {
            return Err(self.err(
                o,
                "`two_sided`, `samples` and `emission_map` apply only to emitters (objects with `emission`)",
            ));
        }
        Ok(())
    }
}
