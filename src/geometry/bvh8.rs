//! An 8-wide BVH with full `f32` child boxes, traversed nearest-first as Embree's `BVH8` is.
//!
//! A mesh's tree is collapsed directly from obvhs's BVH2 ([`super::collapse`]), with leaves of
//! up to four triangles and the BVH2's own `f32` boxes. The top level's is obvhs's CWBVH (its
//! topology and leaves unchanged), each node's quantised child boxes decoded once and widened by
//! one ulp so they stay conservative. Either way the boxes are stored plane by plane in eight
//! lanes, one per child. The traversal:
//! - tests all eight children of a node in one pass, two groups of four SIMD lanes, with the
//!   near and far planes chosen once per ray from the signs of its direction;
//! - visits the children it hits nearest first, pushing the others with their entry distance;
//! - drops a popped entry whose distance is already beyond the closest hit (cull on pop).
//!
//! Every lane performs the same IEEE operations in the same order whatever the instruction set,
//! and the visiting order depends only on those results, so the hits are the same bytes on
//! every CPU.
//!
//! The slab test is the robust one of pbrt-v4: the true reciprocal direction (infinities
//! allowed), NaNs (a ray in a slab's plane) ignored by the operand order of `min`/`max`, and
//! the far distance enlarged by `1 + 2γ₃` so rounding never loses a box the ray touches.
use super::lanes::{max4, min4};
use glam::{Vec3A, Vec4};
use obvhs::cwbvh::CwBvh;
use obvhs::cwbvh::node::CwBvhNode;

/// `1 + 2γ₃` (pbrt-v4's `gamma(3)`), the conservative enlargement of the far slab distance.
const FAR_SCALE: f32 = 1.0 + 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5);

/// A child reference with this bit set is a leaf (its low bits index `Bvh8::leaves`).
pub(super) const LEAF: u32 = 1 << 31;
/// The reference of an empty child slot.
pub(super) const EMPTY: u32 = u32::MAX;

/// One node: eight child boxes, plane by plane.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(32))]
pub(super) struct Node8 {
    /// `planes[2·axis + side][child]`: side 0 = min, 1 = max. Empty slots hold `(+∞, −∞)`.
    pub(super) planes: [[f32; 8]; 6],
    /// Per child: a node index, `LEAF | leaf index`, or `EMPTY`.
    pub(super) child: [u32; 8],
}

impl Node8 {
    /// A node with eight empty slots.
    pub(super) const EMPTY: Node8 = Node8 {
        planes: [
            [f32::INFINITY; 8],
            [f32::NEG_INFINITY; 8],
            [f32::INFINITY; 8],
            [f32::NEG_INFINITY; 8],
            [f32::INFINITY; 8],
            [f32::NEG_INFINITY; 8],
        ],
        child: [EMPTY; 8],
    };
}

/// A leaf: a run of primitives, in the CWBVH's `primitive_indices` order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Leaf {
    pub first: u32,
    pub count: u32,
}

/// An eight-wide BVH prepared for traversal.
#[derive(Clone, Debug, Default)]
pub struct Bvh8 {
    nodes: Vec<Node8>,
    /// Leaves in the order of first appearance in the node array.
    pub leaves: Vec<Leaf>,
    /// Bound on the traversal stack: 7 entries per level of the tree.
    stack_size: usize,
}

/// A ray prepared for box tests.
#[derive(Clone, Copy, Debug)]
pub struct BoxRay {
    o: [f32; 3],
    inv: [f32; 3],
    /// Per axis, the plane row `2·axis + side` of the near plane (`side` 1 for negative
    /// directions).
    near: [usize; 3],
}

impl BoxRay {
    #[inline(always)]
    pub fn new(o: Vec3A, d: Vec3A) -> Self {
        let inv = Vec3A::ONE / d;
        let near = |a: usize, i: f32| 2 * a + i.is_sign_negative() as usize;
        BoxRay {
            o: o.to_array(),
            inv: inv.to_array(),
            near: [near(0, inv.x), near(1, inv.y), near(2, inv.z)],
        }
    }
}

/// What a leaf callback tells the traversal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Visit {
    /// No hit closer than the current `tmax`.
    Continue,
    /// A hit at this distance: only closer ones matter now.
    Closer(f32),
    /// End the traversal (any-hit queries).
    Stop,
}

impl Bvh8 {
    /// Decodes the nodes of `bvh`. Leaves index `bvh.primitive_indices`.
    pub fn new(bvh: &CwBvh) -> Self {
        if bvh.nodes.is_empty() {
            return Bvh8::default();
        }
        let mut leaves = Vec::new();
        let nodes: Vec<Node8> = bvh.nodes.iter().map(|n| decode(n, &mut leaves)).collect();
        let depth = depth_of(&bvh.nodes, 0);
        Bvh8 {
            nodes,
            leaves,
            stack_size: 7 * depth + 1,
        }
    }

    /// A tree of `nodes` (the root first) of `depth` levels, with `leaves` (empty when the
    /// leaves are indexed otherwise).
    pub(super) fn from_nodes(nodes: Vec<Node8>, leaves: Vec<Leaf>, depth: usize) -> Self {
        Bvh8 {
            nodes,
            leaves,
            stack_size: 7 * depth + 1,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Visits the leaves whose boxes the ray `(0, tmax)` enters, nearest box first.
    /// `leaf(index, tmax)` tests the primitives of `self.leaves[index]`; see [`Visit`].
    #[inline(always)]
    pub fn traverse<F: FnMut(u32, f32) -> Visit>(&self, ray: &BoxRay, tmax: f32, leaf: F) {
        self.traverse_sized::<F, true>(ray, tmax, leaf)
    }

    /// As [`Bvh8::traverse`], for queries that stop at any hit: children are visited in slot
    /// order, without sorting.
    #[inline(always)]
    pub fn traverse_any<F: FnMut(u32, f32) -> Visit>(&self, ray: &BoxRay, tmax: f32, leaf: F) {
        self.traverse_sized::<F, false>(ray, tmax, leaf)
    }

    /// [`Bvh8::traverse_in`] on a stack of the tree's size: small trees get a small stack, so
    /// that its initialisation costs next to nothing.
    #[inline(always)]
    fn traverse_sized<F: FnMut(u32, f32) -> Visit, const SORT: bool>(
        &self,
        ray: &BoxRay,
        tmax: f32,
        leaf: F,
    ) {
        if self.nodes.is_empty() {
            return;
        }
        // Eight entries of room above the bound: a node's children are copied as a whole.
        let need = self.stack_size + 8;
        if need <= 16 {
            self.traverse_in::<F, SORT>(&mut [(0, 0.0); 16], ray, tmax, leaf)
        } else if need <= 32 {
            self.traverse_in::<F, SORT>(&mut [(0, 0.0); 32], ray, tmax, leaf)
        } else if need <= 64 {
            self.traverse_in::<F, SORT>(&mut [(0, 0.0); 64], ray, tmax, leaf)
        } else if need <= 256 {
            self.traverse_in::<F, SORT>(&mut [(0, 0.0); 256], ray, tmax, leaf)
        } else {
            let mut stack = vec![(0, 0.0); need];
            self.traverse_in::<F, SORT>(&mut stack, ray, tmax, leaf)
        }
    }

    #[inline(always)]
    fn traverse_in<F: FnMut(u32, f32) -> Visit, const SORT: bool>(
        &self,
        stack: &mut [(u32, f32)],
        ray: &BoxRay,
        mut tmax: f32,
        mut leaf: F,
    ) {
        let mut sp = 0usize;
        let mut current = 0u32;
        loop {
            if current & LEAF != 0 {
                match leaf(current & !LEAF, tmax) {
                    Visit::Continue => {}
                    Visit::Closer(t) => tmax = t,
                    Visit::Stop => return,
                }
            } else {
                let node = &self.nodes[current as usize];
                let (mut mask, tnear) = node.intersect(ray, tmax);
                if mask != 0 {
                    // The nearest child goes on at once; the others onto the stack, farthest
                    // first. Equal distances keep slot order, so the order is a pure function
                    // of the distances.
                    let first = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    if mask == 0 {
                        current = node.child[first];
                        continue;
                    }
                    if SORT {
                        let mut order = [(0u32, 0.0f32); 8];
                        order[0] = (node.child[first], tnear[first]);
                        let mut n = 1;
                        while mask != 0 {
                            let i = mask.trailing_zeros() as usize;
                            mask &= mask - 1;
                            let item = (node.child[i], tnear[i]);
                            // Insertion in decreasing distance: order[n-1] is the nearest.
                            let mut j = n;
                            while j > 0 && order[j - 1].1 < item.1 {
                                order[j] = order[j - 1];
                                j -= 1;
                            }
                            // Ties: the later slot is visited first.
                            order[j] = item;
                            n += 1;
                        }
                        // All eight copied, a fixed-size move rather than a call of
                        // `memcpy`; only the first `n - 1` count (the stack has room for 8).
                        stack[sp..sp + 8].copy_from_slice(&order);
                        sp += n - 1;
                        current = order[n - 1].0;
                        continue;
                    }
                    current = node.child[first];
                    while mask != 0 {
                        let i = mask.trailing_zeros() as usize;
                        mask &= mask - 1;
                        stack[sp] = (node.child[i], tnear[i]);
                        sp += 1;
                    }
                    continue;
                }
            }
            // Pop the nearest entry that can still hold a closer hit.
            loop {
                if sp == 0 {
                    return;
                }
                sp -= 1;
                let (r, d) = stack[sp];
                if d <= tmax {
                    current = r;
                    break;
                }
            }
        }
    }
}

impl Node8 {
    /// The mask of children whose boxes the ray enters before `tmax`, and their entry
    /// distances. The eight lanes are two groups of four, each one SIMD operation per step.
    #[inline(always)]
    fn intersect(&self, ray: &BoxRay, tmax: f32) -> (u32, [f32; 8]) {
        let tmax4 = Vec4::splat(tmax);
        let mut mask = 0u32;
        let mut tnear = [0.0f32; 8];
        for h in 0..2 {
            let mut tn = Vec4::ZERO;
            let mut tf = Vec4::INFINITY;
            for a in 0..3 {
                // `% 6` keeps the indices in range without bounds checks.
                let near = &self.planes[ray.near[a] % 6];
                let far = &self.planes[(ray.near[a] ^ 1) % 6];
                let (o, inv) = (Vec4::splat(ray.o[a]), Vec4::splat(ray.inv[a]));
                let n = Vec4::from_slice(&near[4 * h..4 * h + 4]);
                let f = Vec4::from_slice(&far[4 * h..4 * h + 4]);
                // `max4`/`min4` return their second operand when the first is NaN.
                tn = max4((n - o) * inv, tn);
                tf = min4((f - o) * inv, tf);
            }
            // The far distances are enlarged once, after their minimum: scaling by a positive
            // constant is monotonic under rounding, so this equals scaling each one.
            let tf = min4(tf * FAR_SCALE, tmax4);
            mask |= tn.cmple(tf).bitmask() << (4 * h);
            tnear[4 * h..4 * h + 4].copy_from_slice(&tn.to_array());
        }
        (mask, tnear)
    }
}

fn decode(n: &CwBvhNode, leaves: &mut Vec<Leaf>) -> Node8 {
    let e = n.compute_extent();
    let p = Vec3A::from(n.p);
    let q: [[&[u8; 8]; 2]; 3] = [
        [&n.child_min_x, &n.child_max_x],
        [&n.child_min_y, &n.child_max_y],
        [&n.child_min_z, &n.child_max_z],
    ];
    let mut node = Node8 {
        planes: [[0.0; 8]; 6],
        child: [EMPTY; 8],
    };
    for slot in 0..8 {
        let empty = n.is_child_empty(slot);
        for (a, sides) in q.iter().enumerate() {
            for (side, bytes) in sides.iter().enumerate() {
                node.planes[2 * a + side][slot] = if empty {
                    if side == 0 {
                        f32::INFINITY
                    } else {
                        f32::NEG_INFINITY
                    }
                } else {
                    let v = p[a] + e[a] * bytes[slot] as f32;
                    if side == 0 {
                        v.next_down()
                    } else {
                        v.next_up()
                    }
                };
            }
        }
        if empty {
            continue;
        }
        node.child[slot] = if n.is_leaf(slot) {
            let (first, count) = n.child_primitives(slot);
            leaves.push(Leaf { first, count });
            LEAF | (leaves.len() as u32 - 1)
        } else {
            n.child_node_index(slot)
        };
    }
    node
}

/// Number of nodes on the longest path from `i` down.
fn depth_of(nodes: &[CwBvhNode], i: usize) -> usize {
    let n = &nodes[i];
    let mut deepest = 0;
    for slot in 0..8 {
        if !n.is_child_empty(slot) && !n.is_leaf(slot) {
            deepest = deepest.max(depth_of(nodes, n.child_node_index(slot) as usize));
        }
    }
    1 + deepest
}
