//! A triangle mesh with its own BVH8: the bottom level of the two-level BVH.
//!
//! obvhs builds a BVH2, which [`collapse`] turns into an eight-wide tree whose leaves hold up
//! to four triangles. Triangle vertices are stored a second time, one leaf to a four-lane
//! packet, so a leaf is one SIMD test and a packet is one cache line and a half; `order` maps
//! a packet lane back to the file's triangle index for attributes.
use super::bvh8::{BoxRay, Bvh8, Visit};
use super::collapse;
use super::tri_packet::{PACKET, TriPacket};
use super::triangle::{TriHit, WatertightRay};
use crate::mesh::MeshData;
use crate::os::alloc::{self, OutOfMemory};
use glam::{Vec2, Vec3, Vec3A};
use obvhs::aabb::Aabb;

/// Meshes with fewer triangles than this get obvhs's slowest, best build.
const SLOW_BUILD_BELOW: usize = 100_000;
/// An upper bound on the build's peak memory per triangle: obvhs's triangles, boxes, Morton
/// codes and BVH2, the collapse's cost table, the nodes and the packets. Loading and building the 1M-triangle sphere
/// peaks at 310 MiB resident in all (docs/performance.md), about 310 bytes a triangle.
const BUILD_BYTES_PER_TRIANGLE: usize = 512;

/// A mesh ready for tracing, shared by all its instances.
pub struct Mesh {
    pub data: MeshData,
    /// The triangles' vertices, four to a packet.
    packets: Vec<TriPacket>,
    /// Packet lane (`PACKET·leaf + lane`) -> triangle index in `data.triangles`.
    order: Vec<u32>,
    /// Triangles in the BVH (pre-split triangles count once per leaf they are in).
    triangles: usize,
    /// The eight-wide tree; leaf `i` is packet `i`.
    bvh: Bvh8,
    pub bounds: Aabb,
    /// Seconds spent building the BVH.
    pub build_seconds: f64,
}

/// Where a ray hit a mesh: triangle index (in file order) and barycentrics of vertices 1, 2.
#[derive(Clone, Copy, Debug)]
pub struct MeshHit {
    pub tri: u32,
    /// The triangle's packet lane, `PACKET·leaf + lane`.
    pub slot: u32,
    pub t: f32,
    pub b1: f32,
    pub b2: f32,
}

impl Mesh {
    /// The OBJ material part of triangle `tri` (0 without parts).
    #[inline]
    pub fn part_of(&self, tri: u32) -> usize {
        self.data
            .parts
            .as_ref()
            .map_or(0, |p| p.of_triangle[tri as usize] as usize)
    }

    /// Builds the BVH of `data`. Triangles with zero area are kept out of it.
    ///
    /// # Errors
    /// [`OutOfMemory`] if the build's arrays cannot be allocated. obvhs allocates its own
    /// arrays infallibly, so the room for them ([`BUILD_BYTES_PER_TRIANGLE`] a triangle) is
    /// reserved and released first: under an address-space limit (`ulimit -v`) a mesh too
    /// large for it is an error, not an abort.
    pub fn new(data: MeshData) -> Result<Self, OutOfMemory> {
        let start = std::time::Instant::now();
        let n = data.triangles.len();
        let what = || format!("the BVH of a mesh of {n} triangles");
        drop(alloc::try_with_capacity::<u8>(
            n.saturating_mul(BUILD_BYTES_PER_TRIANGLE),
            what,
        )?);
        let mut prims = alloc::try_with_capacity(n, what)?;
        let mut ids = alloc::try_with_capacity(n, what)?;
        for (i, t) in data.triangles.iter().enumerate() {
            let v = t.map(|k| Vec3A::from(data.positions[k as usize]));
            if (v[1] - v[0]).cross(v[2] - v[0]).length_squared() > 0.0 {
                prims.push(obvhs::triangle::Triangle {
                    v0: v[0],
                    v1: v[1],
                    v2: v[2],
                });
                ids.push(i as u32);
            }
        }
        let (bvh, packets, order, bounds) = if prims.is_empty() {
            (Bvh8::default(), Vec::new(), Vec::new(), Aabb::empty())
        } else {
            // Small meshes get the best tree; large ones obvhs's fast build. On the 1M-triangle
            // sphere its very fast build is 20% quicker and traces as fast, but on the `ply`
            // scene's 204,800-triangle knots it renders 15% slower; the slow build takes 2.4×
            // as long and traces the sphere 10% slower.
            let params = if prims.len() < SLOW_BUILD_BELOW {
                obvhs::BvhBuildParams::slow_build()
            } else {
                obvhs::BvhBuildParams::fast_build()
            };
            let (bvh2, margin) = build_bvh2(&prims, &params);
            let bounds = *bvh2.nodes[0].aabb();
            // One packet per leaf, in leaf order.
            let mut packets = Vec::with_capacity(prims.len() / 2);
            let mut order = Vec::with_capacity(prims.len() / 2 * PACKET);
            let mut tris: Vec<[Vec3A; 3]> = Vec::with_capacity(PACKET);
            let bvh = collapse::collapse(&bvh2, margin, |members| {
                tris.clear();
                for &p in members {
                    let t = &prims[p as usize];
                    tris.push([t.v0, t.v1, t.v2]);
                    order.push(ids[p as usize]);
                }
                order.extend(std::iter::repeat_n(u32::MAX, PACKET - members.len()));
                packets.push(TriPacket::new(&tris));
            });
            packets.shrink_to_fit();
            order.shrink_to_fit();
            drop(bvh2);
            (bvh, packets, order, bounds)
        };
        let triangles = order.iter().filter(|&&i| i != u32::MAX).count();
        Ok(Mesh {
            data,
            packets,
            order,
            triangles,
            bvh,
            bounds,
            build_seconds: start.elapsed().as_secs_f64(),
        })
    }

    /// Number of triangles in the BVH.
    pub fn triangle_count(&self) -> usize {
        self.triangles
    }

    /// Closest hit with `0 < t < tmax`, in the mesh's own space.
    #[inline(always)]
    pub fn intersect(&self, o: Vec3A, d: Vec3A, tmax: f32) -> Option<MeshHit> {
        if self.packets.is_empty() {
            return None;
        }
        let wr = WatertightRay::new(o, d);
        match wr.kz {
            0 => self.intersect_k::<0>(&wr, d, tmax),
            1 => self.intersect_k::<1>(&wr, d, tmax),
            _ => self.intersect_k::<2>(&wr, d, tmax),
        }
    }

    #[inline(always)]
    fn intersect_k<const KZ: usize>(
        &self,
        wr: &WatertightRay,
        d: Vec3A,
        tmax: f32,
    ) -> Option<MeshHit> {
        let simd = crate::render::isa::current().simd();
        let test = |index: u32, tmax: f32| {
            let packet = &self.packets[index as usize];
            if simd {
                wr.intersect_packet::<KZ>(packet, tmax)
            } else {
                wr.intersect_lanes::<KZ>(packet, tmax)
            }
            .map(|(lane, h)| (index * PACKET as u32 + lane as u32, h))
        };
        let mut best: Option<(u32, TriHit)> = None;
        let ray = BoxRay::new(wr.origin(), d);
        self.bvh
            .traverse(&ray, tmax, |index, tmax| match test(index, tmax) {
                Some(h) => {
                    best = Some(h);
                    Visit::Closer(h.1.t)
                }
                None => Visit::Continue,
            });
        best.map(|(slot, h)| MeshHit {
            tri: self.order[slot as usize],
            slot,
            t: h.t,
            b1: h.b1,
            b2: h.b2,
        })
    }

    /// True when anything lies in `(0, tmax)`.
    #[inline(always)]
    pub fn occluded(&self, o: Vec3A, d: Vec3A, tmax: f32) -> bool {
        if self.packets.is_empty() {
            return false;
        }
        let wr = WatertightRay::new(o, d);
        match wr.kz {
            0 => self.occluded_k::<0>(&wr, d, tmax),
            1 => self.occluded_k::<1>(&wr, d, tmax),
            _ => self.occluded_k::<2>(&wr, d, tmax),
        }
    }

    #[inline(always)]
    fn occluded_k<const KZ: usize>(&self, wr: &WatertightRay, d: Vec3A, tmax: f32) -> bool {
        let simd = crate::render::isa::current().simd();
        let test = |index: u32, tmax: f32| {
            let packet = &self.packets[index as usize];
            if simd {
                wr.intersect_packet::<KZ>(packet, tmax).is_some()
            } else {
                wr.intersect_lanes::<KZ>(packet, tmax).is_some()
            }
        };
        let ray = BoxRay::new(wr.origin(), d);
        let mut hit = false;
        self.bvh.traverse_any(&ray, tmax, |index, tmax| {
            if test(index, tmax) {
                hit = true;
                Visit::Stop
            } else {
                Visit::Continue
            }
        });
        hit
    }

    /// The vertices of the triangle in packet lane `slot`.
    #[inline]
    fn vertices(&self, slot: u32) -> [Vec3A; 3] {
        self.packets[slot as usize / PACKET].vertices(slot as usize % PACKET)
    }

    /// The mesh-space tangent ∂p/∂u of the hit triangle from its vertex UVs; zero when the
    /// mesh has no UVs or the triangle's UVs are degenerate.
    pub fn tangent(&self, h: &MeshHit) -> Vec3A {
        let Some(uvs) = &self.data.uvs else {
            return Vec3A::ZERO;
        };
        let [p0, p1, p2] = self.vertices(h.slot);
        let idx = self.data.triangles[h.tri as usize];
        let [t0, t1, t2] = idx.map(|k| uvs[k as usize]);
        let (d1, d2) = (t1 - t0, t2 - t0);
        let det = d1.x * d2.y - d1.y * d2.x;
        if det.is_nan() || det.abs() <= 1e-12 {
            return Vec3A::ZERO;
        }
        let t = ((p1 - p0) * d2.y - (p2 - p0) * d1.y) / det;
        if t.is_finite() { t } else { Vec3A::ZERO }
    }

    /// The mesh-space tangent of a hit from the TANGENT attribute (interpolated) and its
    /// handedness (the sign of the interpolated `w`); `None` when the mesh has no tangents or
    /// they cancel there, and the UVs' ∂p/∂u frames the normal map.
    #[inline]
    pub fn tangent_attribute(&self, h: &MeshHit) -> Option<(Vec3A, f32)> {
        let tangents = self.data.tangents.as_ref()?;
        let idx = self.data.triangles[h.tri as usize];
        let b0 = 1.0 - h.b1 - h.b2;
        let v = idx.map(|k| glam::Vec4::from(tangents[k as usize]));
        let t = v[0] * b0 + v[1] * h.b1 + v[2] * h.b2;
        let xyz = Vec3A::new(t.x, t.y, t.z);
        (xyz.length_squared() > 0.0 && xyz.is_finite())
            .then_some((xyz, if t.w < 0.0 { -1.0 } else { 1.0 }))
    }

    /// The interpolated vertex colour of a hit, if the mesh has vertex colours.
    #[inline]
    pub fn color(&self, h: &MeshHit) -> Option<Vec3> {
        let colors = self.data.colors.as_ref()?;
        let idx = self.data.triangles[h.tri as usize];
        let b0 = 1.0 - h.b1 - h.b2;
        let v = idx.map(|k| Vec3::from(colors[k as usize]));
        Some(v[0] * b0 + v[1] * h.b1 + v[2] * h.b2)
    }

    /// Object-space position, unit geometric normal (from the winding), shading normal
    /// (interpolated, unnormalised; if the file has normals) and UV of a hit.
    #[inline]
    pub fn surface(&self, h: &MeshHit) -> (Vec3A, Vec3A, Option<Vec3A>, Vec2) {
        let [p0, p1, p2] = self.vertices(h.slot);
        let ng = (p1 - p0).cross(p2 - p0).normalize_or(Vec3A::Z);
        let b0 = 1.0 - h.b1 - h.b2;
        let pos = p0 * b0 + p1 * h.b1 + p2 * h.b2;
        let (ns, uv) = if self.data.normals.is_none() && self.data.uvs.is_none() {
            (None, Vec2::new(h.b1, h.b2))
        } else {
            let idx = self.data.triangles[h.tri as usize];
            let ns = self.data.normals.as_ref().map(|n| {
                let v = idx.map(|k| Vec3A::from(n[k as usize]));
                v[0] * b0 + v[1] * h.b1 + v[2] * h.b2
            });
            let uv = match &self.data.uvs {
                Some(uv) => {
                    let v = idx.map(|k| uv[k as usize]);
                    v[0] * b0 + v[1] * h.b1 + v[2] * h.b2
                }
                None => Vec2::new(h.b1, h.b2),
            };
            (ns, uv)
        };
        (pos, ng, ns, uv)
    }
}

/// obvhs's BVH2 of `prims` as its CWBVH builder makes it (PLOC, with pre-split boxes if
/// `params` asks, then reinsertion), with one primitive per leaf; and the margin that the
/// collapse must add to its boxes (nonzero with pre-split boxes, whose clipped corners are
/// rounded: 2⁻¹⁸ of the largest coordinate, about 32 ulps there).
fn build_bvh2(
    prims: &[obvhs::triangle::Triangle],
    params: &obvhs::BvhBuildParams,
) -> (obvhs::bvh2::Bvh2, f32) {
    use obvhs::ploc::PlocBuilder;
    let indices: Vec<u32> = (0..prims.len() as u32).collect();
    let mut margin = 0.0;
    let mut bvh2 = if params.pre_split {
        let mut largest = 0.0f32;
        let mut avg = 0.0f32;
        let mut aabbs: Vec<Aabb> = prims
            .iter()
            .map(|t| {
                let b = t.aabb();
                let h = b.half_area();
                largest = largest.max(h);
                avg += h;
                b
            })
            .collect();
        avg /= prims.len() as f32;
        let mut indices = indices;
        obvhs::splits::split_aabbs_preset(&mut aabbs, &mut indices, prims, avg, largest);
        let bvh2 = PlocBuilder::with_capacity(aabbs.len()).build(
            params.ploc_search_distance,
            &aabbs,
            indices,
            params.sort_precision,
            params.search_depth_threshold,
        );
        let b = bvh2.nodes[0].aabb();
        margin = b.min.abs().max(b.max.abs()).max_element() * (1.0 / 262_144.0);
        bvh2
    } else {
        PlocBuilder::with_capacity(prims.len()).build(
            params.ploc_search_distance,
            prims,
            indices,
            params.sort_precision,
            params.search_depth_threshold,
        )
    };
    bvh2.uses_spatial_splits = params.pre_split;
    obvhs::bvh2::reinsertion::ReinsertionOptimizer::default().run(
        &mut bvh2,
        params.reinsertion_batch_ratio,
        None,
    );
    (bvh2, margin)
}
