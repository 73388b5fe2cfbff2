//! Traversal of obvhs's CWBVH with its child boxes decompressed to `f32`.
//!
//! obvhs stores each node's eight child boxes quantised to bytes and converts them back to
//! floats on every visit, which is most of the cost of a node test on the CPU. Here the tree
//! (its topology, child order and leaf layout) is obvhs's CWBVH unchanged, but each node's child
//! boxes are decoded once, widened by one ulp so they stay conservative, and stored as two
//! groups of four `f32` lanes per plane. The traversal order is the one of obvhs's `traverse!`
//! macro (Ylitie et al., "Efficient Incoherent Ray Traversal on GPUs Through Compressed Wide
//! BVHs", HPG 2017), with a stack sized by the tree's depth rather than zeroed to 32 entries.
//!
//! The slab test is the robust one of pbrt-v4: the true reciprocal direction (infinities
//! allowed), NaNs (a ray in a slab's plane) ignored by the operand order of `min`/`max`, and
//! the far distance enlarged by `1 + 2γ₃` so rounding never loses a box the ray touches.
use glam::{Vec3A, Vec4};
use obvhs::cwbvh::CwBvh;
use obvhs::cwbvh::node::CwBvhNode;

/// `1 + 2γ₃` (pbrt-v4's `gamma(3)`), the conservative enlargement of the far slab distance.
const FAR_SCALE: f32 = 1.0 + 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5);

/// One CWBVH node with decoded child boxes.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(16))]
struct WideNode {
    /// `planes[axis][side][half]`: side 0 = min, 1 = max; lane `j` of `half` is child slot
    /// `4·half + j`. Empty slots are the empty box `(+∞, −∞)`.
    planes: [[[Vec4; 2]; 2]; 3],
    /// obvhs's `child_meta` as one little-endian word.
    meta: u64,
    child_base_idx: u32,
    primitive_base_idx: u32,
    imask: u32,
    /// Bit `h` set when half `h` has a non-empty child slot.
    halves: u32,
}

/// A CWBVH prepared for CPU traversal.
#[derive(Clone, Debug, Default)]
pub struct WideBvh {
    nodes: Vec<WideNode>,
    /// Longest root-to-node path, in nodes; bounds the traversal stack.
    depth: usize,
}

/// Stack entries are `(base, mask)` groups, as in the `traverse!` macro.
type Group = (u32, u32);

/// A ray prepared for box tests.
#[derive(Clone, Copy, Debug)]
pub struct BoxRay {
    o: [Vec4; 3],
    inv: [Vec4; 3],
    /// The side of the near plane per axis: 0 (min) or 1 (max, for negative directions).
    near: [usize; 3],
    /// obvhs's child-order octant code.
    oct_inv4: u32,
}

impl BoxRay {
    #[inline(always)]
    pub fn new(o: Vec3A, d: Vec3A) -> Self {
        let inv = Vec3A::ONE / d;
        let near = |i: f32| i.is_sign_negative() as usize;
        BoxRay {
            o: [Vec4::splat(o.x), Vec4::splat(o.y), Vec4::splat(o.z)],
            inv: [Vec4::splat(inv.x), Vec4::splat(inv.y), Vec4::splat(inv.z)],
            near: [near(inv.x), near(inv.y), near(inv.z)],
            // As obvhs's `ray_get_octant_inv4`.
            oct_inv4: (if d.x < 0.0 { 0 } else { 0x0404_0404 })
                | (if d.y < 0.0 { 0 } else { 0x0202_0202 })
                | (if d.z < 0.0 { 0 } else { 0x0101_0101 }),
        }
    }
}

impl WideBvh {
    /// Decodes the nodes of `bvh`. Primitive ids seen by the traversal callbacks are indices
    /// into `bvh.primitive_indices`, as with obvhs's own traversal.
    pub fn new(bvh: &CwBvh) -> Self {
        let nodes: Vec<WideNode> = bvh.nodes.iter().map(decode).collect();
        let depth = if nodes.is_empty() {
            0
        } else {
            depth_of(&bvh.nodes, 0)
        };
        WideBvh { nodes, depth }
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Visits the primitives whose leaf boxes the ray `(0, tmax)` enters, in obvhs's order.
    /// `prim(id, tmax)` says whether primitive `id` (an index into the CWBVH's
    /// `primitive_indices`) has a hit before `tmax`; see [`Visit`].
    #[inline(always)]
    pub fn traverse<F: FnMut(u32, f32) -> Visit>(&self, ray: &BoxRay, tmax: f32, prim: F) {
        if self.nodes.is_empty() {
            return;
        }
        // The stack holds at most one group per tree level; small trees get a small stack so
        // that its initialisation costs next to nothing.
        if self.depth <= 8 {
            self.traverse_in(&mut [(0, 0); 8], ray, tmax, prim)
        } else if self.depth <= 64 {
            self.traverse_in(&mut [(0, 0); 64], ray, tmax, prim)
        } else {
            self.traverse_in(&mut vec![(0, 0); self.depth], ray, tmax, prim)
        }
    }

    #[inline(always)]
    fn traverse_in<F: FnMut(u32, f32) -> Visit>(
        &self,
        stack: &mut [Group],
        ray: &BoxRay,
        mut tmax: f32,
        mut prim: F,
    ) {
        let mut sp = 0usize;
        let oct = ray.oct_inv4;
        let mut current: Group = (0, 0x8000_0000);
        let mut prims: Group = (0, 0);
        loop {
            while prims.1 != 0 {
                let i = 31 - prims.1.leading_zeros();
                prims.1 &= !(1u32 << i);
                match prim(prims.0 + i, tmax) {
                    Visit::Continue => {}
                    Visit::Closer(t) => tmax = t,
                    Visit::Stop => return,
                }
            }
            if current.1 & 0xff00_0000 != 0 {
                let hits_imask = current.1;
                let offset = 31 - hits_imask.leading_zeros();
                current.1 &= !(1u32 << offset);
                if current.1 & 0xff00_0000 != 0 {
                    stack[sp] = current;
                    sp += 1;
                }
                let slot = (offset - 24) ^ (oct & 0xff);
                let relative = (hits_imask & !(u32::MAX << slot)).count_ones();
                let node = &self.nodes[(current.0 + relative) as usize];
                let hitmask = node.intersect(ray, tmax, oct);
                current = (node.child_base_idx, (hitmask & 0xff00_0000) | node.imask);
                prims = (node.primitive_base_idx, hitmask & 0x00ff_ffff);
            } else {
                current = (0, 0);
            }
            if prims.1 == 0 && current.1 & 0xff00_0000 == 0 {
                if sp == 0 {
                    return;
                }
                sp -= 1;
                current = stack[sp];
            }
        }
    }
}

/// What a primitive callback tells the traversal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Visit {
    /// No hit closer than the current `tmax`.
    Continue,
    /// A hit at this distance: only closer ones matter now.
    Closer(f32),
    /// End the traversal (any-hit queries).
    Stop,
}

impl WideNode {
    /// obvhs's hit mask: traversal-ordered bits for internal children in the top byte, leaf
    /// primitives in the low 24 bits.
    #[inline(always)]
    fn intersect(&self, ray: &BoxRay, tmax: f32, oct_inv4: u32) -> u32 {
        let tmax4 = Vec4::splat(tmax);
        let mut mask = 0u32;
        for h in 0..2 {
            if self.halves & (1 << h) == 0 {
                continue;
            }
            let mut tmin = Vec4::ZERO;
            // The far distances are enlarged once, after their minimum: scaling by a positive
            // constant is monotonic under rounding, so this equals scaling each one.
            let mut tfar = Vec4::INFINITY;
            for a in 0..3 {
                // `& 1` lets the compiler drop the bounds checks.
                let side = ray.near[a] & 1;
                let near = self.planes[a][side][h];
                let far = self.planes[a][side ^ 1][h];
                let tn = (near - ray.o[a]) * ray.inv[a];
                let tf = (far - ray.o[a]) * ray.inv[a];
                // `max`/`min` return their second operand when the first is NaN.
                tmin = tn.max(tmin);
                tfar = tf.min(tfar);
            }
            let tfar = (tfar * FAR_SCALE).min(tmax4);
            mask |= (tmin.cmple(tfar).bitmask()) << (4 * h);
        }
        if mask == 0 {
            return 0;
        }
        // As obvhs's `get_child_and_index_bits`.
        let mut oct_inv8 = oct_inv4 as u64;
        oct_inv8 |= oct_inv8 << 32;
        let meta8 = self.meta;
        let inner_mask = 0x1010_1010_1010_1010u64;
        let is_inner8 = (meta8 & (meta8 << 1)) & inner_mask;
        let inner_mask8 = (is_inner8 >> 4) * 0xff;
        let bit_index8 = (meta8 ^ (oct_inv8 & inner_mask8)) & 0x1f1f_1f1f_1f1f_1f1f;
        let child_bits8 = (meta8 >> 5) & 0x0707_0707_0707_0707;
        let mut hit = 0u32;
        while mask != 0 {
            let i = mask.trailing_zeros();
            mask &= mask - 1;
            let bits = ((child_bits8 >> (8 * i)) & 0xff) as u32;
            let index = ((bit_index8 >> (8 * i)) & 0xff) as u32;
            hit |= bits << index;
        }
        hit
    }
}

fn decode(n: &CwBvhNode) -> WideNode {
    let e = n.compute_extent();
    let p = Vec3A::from(n.p);
    let q: [[&[u8; 8]; 2]; 3] = [
        [&n.child_min_x, &n.child_max_x],
        [&n.child_min_y, &n.child_max_y],
        [&n.child_min_z, &n.child_max_z],
    ];
    let mut planes = [[[Vec4::ZERO; 2]; 2]; 3];
    let mut halves = 0;
    for (a, axis) in planes.iter_mut().enumerate() {
        for (side, sides) in axis.iter_mut().enumerate() {
            for (h, half) in sides.iter_mut().enumerate() {
                let mut lanes = [0.0f32; 4];
                for (j, lane) in lanes.iter_mut().enumerate() {
                    let slot = 4 * h + j;
                    *lane = if n.child_meta[slot] == 0 {
                        if side == 0 {
                            f32::INFINITY
                        } else {
                            f32::NEG_INFINITY
                        }
                    } else {
                        halves |= 1 << h;
                        let v = p[a] + e[a] * q[a][side][slot] as f32;
                        if side == 0 {
                            v.next_down()
                        } else {
                            v.next_up()
                        }
                    };
                }
                *half = Vec4::from_array(lanes);
            }
        }
    }
    WideNode {
        planes,
        meta: u64::from_le_bytes(n.child_meta),
        child_base_idx: n.child_base_idx,
        primitive_base_idx: n.primitive_base_idx,
        imask: n.imask as u32,
        halves,
    }
}

/// Number of nodes on the longest path from `i` down.
fn depth_of(nodes: &[CwBvhNode], i: usize) -> usize {
    let n = &nodes[i];
    let mut k = 0;
    let mut deepest = 0;
    for slot in 0..8 {
        if n.imask & (1 << slot) != 0 {
            deepest = deepest.max(depth_of(nodes, n.child_base_idx as usize + k));
            k += 1;
        }
    }
    1 + deepest
}
