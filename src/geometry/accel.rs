//! The top level of the two-level BVH: a CWBVH over spheres, quads and mesh instances, plus a
//! list of unbounded planes.
use super::bvh8::{BoxRay, Bvh8, Visit};
use super::mesh::{Mesh, MeshHit};
use super::plane::Plane;
use super::quad::Quad;
use super::ray::Ray;
use super::sphere::Sphere;
use glam::{Affine3A, Vec2, Vec3A};
use obvhs::aabb::Aabb;
use std::sync::Arc;

/// A placed mesh. Instances of one mesh share its memory through the `Arc`.
pub struct Instance {
    pub mesh: Arc<Mesh>,
    /// `(world_from_local, local_from_world)`; `None` for meshes already in world space.
    pub transform: Option<Box<(Affine3A, Affine3A)>>,
    /// Per-triangle object ids, for the mesh that merges all single-use meshes.
    pub tri_objects: Option<Vec<u32>>,
    /// Per mesh part (OBJ `usemtl`), the object id, for an instance of a mesh with several
    /// materials: a few ids per instance, while the mesh keeps the per-triangle parts.
    pub part_objects: Option<Box<[u32]>>,
}

impl Instance {
    #[inline]
    fn to_local(&self, ray: &Ray) -> (Vec3A, Vec3A) {
        match &self.transform {
            Some(m) => (m.1.transform_point3a(ray.o), m.1.transform_vector3a(ray.d)),
            None => (ray.o, ray.d),
        }
    }

    fn bounds(&self) -> Aabb {
        match &self.transform {
            Some(m) => super::sphere::transform_aabb(&m.0, &self.mesh.bounds),
            None => self.mesh.bounds,
        }
    }
}

/// The closed set of bounded shapes in the top level.
pub enum Shape {
    Sphere(Sphere),
    Quad(Quad),
    Instance(Instance),
}

/// A top-level primitive: a shape and the object (material, emission) it belongs to.
pub struct TopPrim {
    pub shape: Shape,
    pub object: u32,
}

/// What a ray hit, before any shading data is computed.
#[derive(Clone, Copy, Debug)]
pub enum PrimRef {
    /// A sphere or a quad, by top-level index.
    Top(u32),
    /// A plane, by index.
    Plane(u32),
    /// A triangle of the instance at top-level index `top`.
    Triangle { top: u32, hit: MeshHit },
}

/// The closest hit: its parameter, what was hit and a shape-specific 2D coordinate
/// (the quad's `uv`; unused otherwise).
#[derive(Clone, Copy, Debug)]
pub struct RawHit {
    pub t: f32,
    pub prim: PrimRef,
    pub uv: Vec2,
}

/// Top levels this small are scanned linearly: for a scene of one merged mesh (the common
/// case) a BVH over a single box only adds a traversal.
const LINEAR_TOP_LEVEL: usize = 2;

/// The scene's acceleration structure.
pub struct Accel {
    /// In BVH leaf order.
    pub prims: Vec<TopPrim>,
    pub planes: Vec<(Plane, u32)>,
    /// obvhs's CWBVH over `prims`, decoded for traversal; empty for linear scans.
    bvh: Bvh8,
    pub build_seconds: f64,
}

impl Accel {
    pub fn new(prims: Vec<TopPrim>, planes: Vec<(Plane, u32)>) -> Self {
        let start = std::time::Instant::now();
        if prims.is_empty() {
            return Accel {
                prims,
                planes,
                bvh: Bvh8::default(),
                build_seconds: 0.0,
            };
        }
        if prims.len() <= LINEAR_TOP_LEVEL {
            return Accel {
                prims,
                planes,
                bvh: Bvh8::default(),
                build_seconds: 0.0,
            };
        }
        let aabbs: Vec<Aabb> = prims.iter().map(|p| prim_bounds(&p.shape)).collect();
        let bvh = obvhs::cwbvh::builder::build_cwbvh(
            &aabbs,
            obvhs::BvhBuildParams::medium_build(),
            &mut std::time::Duration::default(),
        );
        // Reorder the primitives into leaf order so a leaf slot indexes them directly.
        let mut slots: Vec<Option<TopPrim>> = prims.into_iter().map(Some).collect();
        let prims = bvh
            .primitive_indices
            .iter()
            .map(|&i| {
                slots[i as usize]
                    .take()
                    .expect("each primitive is in one leaf")
            })
            .collect();
        Accel {
            prims,
            planes,
            bvh: Bvh8::new(&bvh),
            build_seconds: start.elapsed().as_secs_f64(),
        }
    }

    /// The closest hit along `ray` in `(0, ray.tmax)`.
    #[inline(always)]
    pub fn intersect(&self, ray: &Ray) -> Option<RawHit> {
        let mut best: Option<RawHit> = None;
        let mut tmax = ray.tmax;
        for (i, (plane, _)) in self.planes.iter().enumerate() {
            if let Some(t) = plane.intersect(&Ray { tmax, ..*ray }) {
                tmax = t;
                best = Some(RawHit {
                    t,
                    prim: PrimRef::Plane(i as u32),
                    uv: Vec2::ZERO,
                });
            }
        }
        if self.prims.is_empty() {
            return best;
        }
        if self.bvh.is_empty() {
            for id in 0..self.prims.len() {
                let cur = Ray { tmax, ..*ray };
                if let Some(h) = self.intersect_prim(id, &cur) {
                    tmax = h.t;
                    best = Some(h);
                }
            }
            return best;
        }
        let bray = BoxRay::new(ray.o, ray.d);
        self.bvh.traverse(&bray, tmax, |leaf, mut tmax| {
            let leaf = self.bvh.leaves[leaf as usize];
            let mut closer = false;
            for id in leaf.first..leaf.first + leaf.count {
                if let Some(h) = self.intersect_prim(id as usize, &Ray { tmax, ..*ray }) {
                    best = Some(h);
                    tmax = h.t;
                    closer = true;
                }
            }
            if closer {
                Visit::Closer(tmax)
            } else {
                Visit::Continue
            }
        });
        best
    }

    /// The hit of top-level primitive `id` in `(0, ray.tmax)`.
    #[inline(always)]
    fn intersect_prim(&self, id: usize, ray: &Ray) -> Option<RawHit> {
        match &self.prims[id].shape {
            Shape::Sphere(s) => s.intersect(ray).map(|t| RawHit {
                t,
                prim: PrimRef::Top(id as u32),
                uv: Vec2::ZERO,
            }),
            Shape::Quad(q) => q.intersect(ray).map(|(t, uv)| RawHit {
                t,
                prim: PrimRef::Top(id as u32),
                uv,
            }),
            Shape::Instance(inst) => {
                let (o, d) = inst.to_local(ray);
                inst.mesh.intersect(o, d, ray.tmax).map(|h| RawHit {
                    t: h.t,
                    prim: PrimRef::Triangle {
                        top: id as u32,
                        hit: h,
                    },
                    uv: Vec2::ZERO,
                })
            }
        }
    }

    /// True when top-level primitive `id` blocks `ray`.
    #[inline(always)]
    fn occludes(&self, id: usize, ray: &Ray) -> bool {
        match &self.prims[id].shape {
            Shape::Sphere(s) => s.intersect(ray).is_some(),
            Shape::Quad(q) => q.intersect(ray).is_some(),
            Shape::Instance(inst) => {
                let (o, d) = inst.to_local(ray);
                inst.mesh.occluded(o, d, ray.tmax)
            }
        }
    }

    /// True when anything lies along `ray` in `(0, ray.tmax)`.
    #[inline(always)]
    pub fn occluded(&self, ray: &Ray) -> bool {
        if self.planes.iter().any(|(p, _)| p.intersect(ray).is_some()) {
            return true;
        }
        if self.prims.is_empty() {
            return false;
        }
        if self.bvh.is_empty() {
            return (0..self.prims.len()).any(|id| self.occludes(id, ray));
        }
        let mut hit = false;
        self.bvh
            .traverse_any(&BoxRay::new(ray.o, ray.d), ray.tmax, |leaf, tmax| {
                let leaf = self.bvh.leaves[leaf as usize];
                if (leaf.first..leaf.first + leaf.count)
                    .any(|id| self.occludes(id as usize, &Ray { tmax, ..*ray }))
                {
                    hit = true;
                    Visit::Stop
                } else {
                    Visit::Continue
                }
            });
        hit
    }

    /// The object id of a hit.
    pub fn object_of(&self, prim: &PrimRef) -> u32 {
        match *prim {
            PrimRef::Top(i) => self.prims[i as usize].object,
            PrimRef::Plane(i) => self.planes[i as usize].1,
            PrimRef::Triangle { top, hit } => {
                let p = &self.prims[top as usize];
                match &p.shape {
                    Shape::Instance(Instance {
                        tri_objects: Some(ids),
                        ..
                    }) => ids[hit.tri as usize],
                    Shape::Instance(Instance {
                        part_objects: Some(ids),
                        mesh,
                        ..
                    }) => ids[mesh.part_of(hit.tri)],
                    _ => p.object,
                }
            }
        }
    }

    /// Bounds of everything bounded.
    pub fn bounds(&self) -> Aabb {
        self.prims
            .iter()
            .fold(Aabb::empty(), |b, p| b.union(&prim_bounds(&p.shape)))
    }
}

fn prim_bounds(s: &Shape) -> Aabb {
    match s {
        Shape::Sphere(s) => s.bounds(),
        Shape::Quad(q) => q.bounds(),
        Shape::Instance(i) => i.bounds(),
    }
}
