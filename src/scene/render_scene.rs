//! The render-time scene: what the integrators see. It holds only what the description uses.
use super::alpha::{AlphaCut, MAX_PASSES};
use super::shading_normal::{self, NormalMod};
use crate::geometry::{Accel, PrimRef, Ray, Shape};
use crate::light::{Distribution1D, Environment, Light};
use crate::material::Material;
use crate::math::offset::spawn_origin;
use crate::texture::Texture;
use glam::{Vec2, Vec3, Vec3A};

/// One object of the scene: its material and, if it emits, its light.
#[derive(Clone, Debug)]
pub struct Object {
    pub name: String,
    pub material: u32,
    pub light: Option<u32>,
}

/// What `distray info` reports about a scene.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct SceneInfo {
    pub objects: usize,
    pub spheres: usize,
    pub quads: usize,
    pub planes: usize,
    pub mesh_objects: usize,
    /// Distinct meshes (each has its own BVH).
    pub distinct_meshes: usize,
    /// Meshes placed more than once, sharing memory.
    pub instanced_meshes: usize,
    pub instances: usize,
    /// Triangles stored, once per distinct mesh.
    pub unique_triangles: usize,
    /// Triangles as rendered, counting every instance.
    pub instanced_triangles: usize,
    /// Mesh triangles left out: on a NaN or infinite vertex, or of zero area.
    pub skipped_triangles: usize,
    pub materials: Vec<String>,
    /// Textures some material uses, as `name (kind)`.
    pub textures: Vec<String>,
    /// Materials with a normal or bump map.
    pub normal_maps: usize,
    /// What this scene does not need and was not built.
    pub left_out: Vec<String>,
    pub point_lights: usize,
    pub spot_lights: usize,
    pub directional_lights: usize,
    pub area_lights: usize,
    /// The environment, if any: `constant [r, g, b]` or `map FILE (W×H, rotation, scale)`.
    pub environment: Option<String>,
    pub bvh_build_seconds: f64,
    pub assets: Vec<String>,
}

/// The render-time scene.
pub struct Scene {
    pub accel: Accel,
    pub objects: Vec<Object>,
    pub materials: Vec<Material>,
    /// Per material: whether an opaque material reflects on both faces.
    pub two_sided_materials: Vec<bool>,
    /// Per material: the texture its colour comes from, if any.
    pub material_textures: Vec<Option<u32>>,
    /// Per material: what bends its shading normal.
    pub material_normals: Vec<NormalMod>,
    /// Per material: the texture whose G and B channels multiply a `pbr` material's
    /// roughness and metallic (glTF's `metallicRoughnessTexture`), if any.
    pub material_metallic_roughness: Vec<Option<u32>>,
    /// Per material: its coverage, for alpha-cut surfaces (glTF MASK and BLEND).
    pub material_alpha: Vec<Option<AlphaCut>>,
    /// Whether any material has coverage: only then do rays test it.
    pub has_alpha: bool,
    pub textures: Vec<Texture>,
    pub lights: Vec<Light>,
    /// Chooses a light in proportion to its power (path integrator).
    pub light_pick: Option<Distribution1D>,
    /// What rays that leave the scene see (an emitting map is also in `lights`).
    pub environment: Option<Environment>,
    pub info: SceneInfo,
}

/// A ray's closest hit, with everything shading needs, in world space.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceHit {
    pub t: f32,
    pub p: Vec3,
    /// Unit geometric normal. It marks the front face (emission, winding).
    pub ng: Vec3,
    /// Unit shading normal, on the same side as `ng`.
    pub ns: Vec3,
    pub uv: Vec2,
    pub object: u32,
    /// The vertex colour there (meshes with vertex colours only), which multiplies the
    /// material's colour.
    pub color: Option<Vec3>,
}

impl Scene {
    /// The closest hit along the ray.
    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<SurfaceHit> {
        if !self.has_alpha {
            return self.intersect_surface(ray);
        }
        self.intersect_through(ray)
    }

    /// [`Scene::intersect`] past alpha-cut surfaces (see [`crate::scene::alpha`]): each one the
    /// ray goes through restarts it just beyond, with what is left of its extent.
    fn intersect_through(&self, ray: &Ray) -> Option<SurfaceHit> {
        let mut ray = *ray;
        for _ in 0..MAX_PASSES {
            let hit = self.intersect_surface(&ray)?;
            let m = self.objects[hit.object as usize].material as usize;
            match &self.material_alpha[m] {
                Some(cut) if cut.passes(&self.textures, hit.uv, hit.p, &ray, hit.t) => {
                    let o = spawn_origin(hit.p, hit.ng, ray.d.into());
                    ray = Ray::new(o, ray.d, ray.tmax - hit.t);
                }
                _ => return Some(hit),
            }
        }
        self.intersect_surface(&ray)
    }

    /// The closest surface along `ray`, cut-out or not.
    #[inline]
    fn intersect_surface(&self, ray: &Ray) -> Option<SurfaceHit> {
        let h = self.accel.intersect(ray)?;
        let object = self.accel.object_of(&h.prim);
        // Every arm yields a unit geometric normal.
        let mut color = None;
        let (p, mut ng, ns, uv): (Vec3A, Vec3A, Option<Vec3A>, Vec2) = match h.prim {
            PrimRef::Plane(i) => {
                let plane = &self.accel.planes[i as usize].0;
                let p = ray.at(h.t);
                let p = p - plane.n * plane.n.dot(p - plane.point);
                (p, plane.n, None, plane.uv(p))
            }
            PrimRef::Top(i) => match &self.accel.prims[i as usize].shape {
                Shape::Sphere(s) => {
                    let (p, n, uv) = s.surface(ray, h.t);
                    (p, n, None, uv)
                }
                Shape::Quad(q) => (q.point(h.uv), q.n, None, h.uv),
                Shape::Instance(_) => unreachable!("instances are hit as triangles"),
            },
            PrimRef::Triangle { top, hit } => {
                let Shape::Instance(inst) = &self.accel.prims[top as usize].shape else {
                    unreachable!("triangles belong to instances")
                };
                let (p, ng, ns, uv) = inst.mesh.surface(&hit);
                color = inst.mesh.color(&hit);
                match &inst.transform {
                    Some(m) => {
                        let nt = m.1.matrix3.transpose();
                        (
                            m.0.transform_point3a(p),
                            (nt * ng).normalize_or(Vec3A::Z),
                            ns.map(|n| nt * n),
                            uv,
                        )
                    }
                    None => (p, ng, ns, uv),
                }
            }
        };
        let ns = match ns.and_then(|n| n.try_normalize()) {
            Some(ns) => {
                // As pbrt-v4: with vertex normals, the front face follows them.
                if ns.dot(ng) < 0.0 {
                    ng = -ng;
                }
                ns
            }
            None => ng,
        };
        let mut ns: Vec3 = ns.into();
        let bend = self.material_normals[self.objects[object as usize].material as usize];
        if bend != NormalMod::None {
            let (dpdu, sign) = self.tangent(&h.prim, ns.into());
            ns = shading_normal::bend(
                bend,
                &self.textures,
                ns,
                ng.into(),
                dpdu,
                sign,
                uv,
                p.into(),
                -Vec3::from(ray.d),
            );
        }
        Some(SurfaceHit {
            t: h.t,
            p: p.into(),
            ng: ng.into(),
            ns,
            uv,
            object,
            color,
        })
    }

    /// The world tangent at a hit and the frame's handedness, for normal maps: a mesh's
    /// TANGENT attribute where it has one (a direction, mapped by the object-to-world matrix;
    /// a mirroring transform flips the handedness), else ∂p/∂u (zero where the surface has
    /// none) with handedness 1.
    fn tangent(&self, prim: &PrimRef, n: Vec3A) -> (Vec3, f32) {
        let t = match prim {
            PrimRef::Plane(i) => self.accel.planes[*i as usize].0.s,
            PrimRef::Top(i) => match &self.accel.prims[*i as usize].shape {
                Shape::Sphere(s) => s.tangent(n),
                Shape::Quad(q) => q.edge_u,
                Shape::Instance(_) => Vec3A::ZERO,
            },
            PrimRef::Triangle { top, hit } => {
                let Shape::Instance(inst) = &self.accel.prims[*top as usize].shape else {
                    return (Vec3::ZERO, 1.0);
                };
                if let Some((t, w)) = inst.mesh.tangent_attribute(hit) {
                    return match &inst.transform {
                        Some(m) => {
                            let det = m.0.matrix3.determinant();
                            ((m.0.matrix3 * t).into(), if det < 0.0 { -w } else { w })
                        }
                        None => (t.into(), w),
                    };
                }
                let t = inst.mesh.tangent(hit);
                match &inst.transform {
                    Some(m) => m.0.matrix3 * t,
                    None => t,
                }
            }
        };
        (t.into(), 1.0)
    }

    /// True when the ray is blocked before `ray.tmax`.
    #[inline(always)]
    pub fn occluded(&self, ray: &Ray) -> bool {
        if self.has_alpha {
            // A cut-out surface must be looked at before it blocks: closest hits, passed
            // through as camera rays pass (only scenes with alpha pay for it).
            return self.intersect_through(ray).is_some();
        }
        self.accel.occluded(ray)
    }

    /// The material of an object.
    #[inline]
    pub fn material(&self, object: u32) -> &Material {
        &self.materials[self.objects[object as usize].material as usize]
    }

    /// The material at a hit (a small `Copy` value), its textured colour (and a `pbr`
    /// material's textured roughness and metallic) filled in. Untextured materials are
    /// returned as they are: a scene without textures evaluates none.
    #[inline]
    pub fn material_at(&self, hit: &SurfaceHit) -> Material {
        let m = self.objects[hit.object as usize].material as usize;
        let mat = match (self.material_textures[m], hit.color) {
            (None, None) => self.materials[m],
            (Some(t), None) => {
                let c = self.textures[t as usize].eval(hit.uv, hit.p);
                self.materials[m].with_color(c)
            }
            (t, Some(v)) => {
                let base = match t {
                    Some(t) => self.textures[t as usize].eval(hit.uv, hit.p),
                    None => self.materials[m].color(),
                };
                self.materials[m].with_color(base * v)
            }
        };
        match self.material_metallic_roughness[m] {
            None => mat,
            Some(t) => {
                let v = self.textures[t as usize].eval(hit.uv, hit.p);
                mat.with_metallic_roughness(v.y, v.z)
            }
        }
    }

    /// True when light arriving from the shading side `wo_z` (local z of the outgoing
    /// direction) scatters: always, unless the material is one-sided and this is its back.
    #[inline]
    pub fn scatters_from(&self, object: u32, wo_z: f32) -> bool {
        wo_z > 0.0 || self.two_sided_materials[self.objects[object as usize].material as usize]
    }
}
