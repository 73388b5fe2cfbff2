//! A BVH2 collapsed into an 8-wide BVH with leaves of up to four primitives, by SAH.
//!
//! The collapse is the dynamic programme of Ylitie, Karras and Laine ("Efficient incoherent ray
//! traversal on GPUs through compressed wide BVHs", 2017), as obvhs runs it for its CWBVH, with
//! two changes: a leaf holds up to [`MAX_LEAF`] primitives (one four-lane triangle packet), and
//! it costs the same whatever its count, since its primitives are tested in one SIMD pass. For
//! every BVH2 node and every budget of 1 to 7 extra slots in its parent, the programme finds
//! the cheapest of making the subtree a leaf, a new eight-wide node, or spreading it over
//! several of the parent's slots. The child boxes are the BVH2's own `f32` boxes, widened by one
//! ulp (and, where primitives' boxes were split and so are rounded, by a margin), so nothing is
//! quantised and decoded.
use super::bvh8::{Bvh8, EMPTY, LEAF, Node8};
use obvhs::bvh2::Bvh2;

/// The most primitives a leaf holds.
pub const MAX_LEAF: usize = 4;

/// Cost of a node test, per unit of the node's half area.
const NODE_COST: f32 = 1.0;
/// Cost of a leaf test (one packet, whatever its count), per unit of its half area.
const LEAF_COST: f32 = 1.0;
/// Cost per primitive in a leaf: a small term, so that of two equal trees the one with fewer
/// primitives per leaf is taken.
const PRIM_COST: f32 = 0.02;

/// What a subtree becomes for a given number of slots.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
enum Kind {
    #[default]
    Leaf,
    /// A new eight-wide node.
    Node,
    /// Spread over several slots of the parent node.
    Spread,
}

/// One decision of the programme: its kind, and how many extra slots (0..=6) the left and the
/// right child get when the subtree is spread (or, for the budget of one slot, when it becomes
/// a node of eight).
#[derive(Clone, Copy, Debug, Default)]
struct Decision {
    kind: Kind,
    left: u8,
    right: u8,
}

/// Collapses `bvh2` (whose leaves hold one primitive each). `margin` is added to every plane
/// (before the one-ulp widening): zero when the leaf boxes are exact, positive when they come
/// from split primitive boxes, whose clipped corners are rounded. `leaf(primitives)` is called
/// once per leaf, in leaf-index order, with its primitives (the BVH2's `primitive_indices`
/// values; a split primitive appears once per leaf it is in).
pub fn collapse<F: FnMut(&[u32])>(bvh2: &Bvh2, margin: f32, leaf: F) -> Bvh8 {
    let nodes2 = &bvh2.nodes;
    if nodes2.is_empty() {
        return Bvh8::default();
    }
    // The output's room first, so that the tables freed below do not sit under it.
    let nodes = Vec::with_capacity(nodes2.len() / 16 + 1);
    let mut dp = Programme {
        nodes2,
        // Per node: the costs for 1..=7 slots.
        cost: vec![[0.0f32; 7]; nodes2.len()],
        dec: vec![[Decision::default(); 7]; nodes2.len()],
    };
    dp.solve(0);
    let Programme { cost, dec, .. } = dp;
    drop(cost);
    let mut e = Emit {
        bvh2,
        dec: &dec,
        margin,
        nodes,
        leaves: 0,
        leaf,
        members: Vec::with_capacity(MAX_LEAF + 1),
        unique: Vec::with_capacity(MAX_LEAF),
    };
    let depth = e.run();
    Bvh8::from_nodes(e.nodes, Vec::new(), depth)
}

/// The first pass: the cost table, bottom up.
struct Programme<'a> {
    nodes2: &'a [obvhs::bvh2::node::Bvh2Node],
    cost: Vec<[f32; 7]>,
    dec: Vec<[Decision; 7]>,
}

/// The cost of a leaf of `n` primitives and half area `area` (infinite above [`MAX_LEAF`]).
fn leaf_cost(area: f32, n: usize) -> f32 {
    if n <= MAX_LEAF {
        area * (LEAF_COST + PRIM_COST * n as f32)
    } else {
        f32::INFINITY
    }
}

impl Programme<'_> {
    /// Fills the rows of subtree `n`; returns its primitive count.
    fn solve(&mut self, n: usize) -> usize {
        let node = &self.nodes2[n];
        let area = node.aabb().half_area();
        if node.prim_count != 0 {
            let c = node.prim_count as usize;
            self.cost[n] = [leaf_cost(area, c); 7];
            return c;
        }
        let (l, r) = (node.first_index as usize, node.first_index as usize + 1);
        let c = self.solve(l) + self.solve(r);
        let (cl, cr) = (self.cost[l], self.cost[r]);
        // One slot: a leaf, or a node whose eight slots the children share.
        let mut spread = f32::INFINITY;
        let (mut sl, mut sr) = (0u8, 6u8);
        for k in 0..7 {
            let s = cl[k] + cr[6 - k];
            if s < spread {
                spread = s;
                (sl, sr) = (k as u8, 6 - k as u8);
            }
        }
        let as_node = area * NODE_COST + spread;
        let as_leaf = leaf_cost(area, c);
        let mut row_cost = [0.0f32; 7];
        let mut row = [Decision::default(); 7];
        row[0] = Decision {
            kind: if as_leaf <= as_node {
                Kind::Leaf
            } else {
                Kind::Node
            },
            left: sl,
            right: sr,
        };
        row_cost[0] = as_leaf.min(as_node);
        // More slots: the best with one slot fewer, or the children spread over them.
        for i in 1..7 {
            row_cost[i] = row_cost[i - 1];
            row[i] = row[i - 1];
            for k in 0..i {
                let s = cl[k] + cr[i - k - 1];
                if s < row_cost[i] {
                    row_cost[i] = s;
                    row[i] = Decision {
                        kind: Kind::Spread,
                        left: k as u8,
                        right: (i - k - 1) as u8,
                    };
                }
            }
        }
        self.cost[n] = row_cost;
        self.dec[n] = row;
        c
    }
}

/// The second pass: nodes and leaves from the decisions, top down.
struct Emit<'a, F> {
    bvh2: &'a Bvh2,
    dec: &'a [[Decision; 7]],
    margin: f32,
    nodes: Vec<Node8>,
    /// Leaves made so far.
    leaves: u32,
    leaf: F,
    members: Vec<u32>,
    unique: Vec<u32>,
}

impl<F: FnMut(&[u32])> Emit<'_, F> {
    /// Builds the tree; returns its depth in nodes.
    fn run(&mut self) -> usize {
        let root = &self.bvh2.nodes[0];
        self.nodes.push(Node8::EMPTY);
        if root.prim_count != 0 || self.dec[0][0].kind == Kind::Leaf {
            // A few primitives: a root node with one leaf.
            self.fill(0, &[0]);
            return 1;
        }
        // (BVH2 node, its node index, its depth)
        let mut stack = vec![(0usize, 0usize, 1usize)];
        let mut depth = 1;
        while let Some((n2, n8, d)) = stack.pop() {
            depth = depth.max(d);
            let mut slots = [0u32; 8];
            let mut len = 0;
            let node = &self.bvh2.nodes[n2];
            let d0 = self.dec[n2][0];
            self.gather(
                node.first_index as usize,
                d0.left as usize,
                &mut slots,
                &mut len,
            );
            self.gather(
                node.first_index as usize + 1,
                d0.right as usize,
                &mut slots,
                &mut len,
            );
            let children = self.fill(n8, &slots[..len]);
            for (c, i) in children.into_iter().flatten() {
                stack.push((c, i, d + 1));
            }
        }
        depth
    }

    /// The slots that BVH2 node `n` takes with `budget` extra slots.
    fn gather(&self, n: usize, budget: usize, slots: &mut [u32; 8], len: &mut usize) {
        let node = &self.bvh2.nodes[n];
        let d = self.dec[n][budget];
        if node.prim_count == 0 && d.kind == Kind::Spread {
            self.gather(node.first_index as usize, d.left as usize, slots, len);
            self.gather(node.first_index as usize + 1, d.right as usize, slots, len);
        } else {
            slots[*len] = n as u32;
            *len += 1;
        }
    }

    /// Fills node `n8` with the subtrees `slots` (leaves are made at once); returns the BVH2
    /// nodes that became new nodes, with their node indices.
    fn fill(&mut self, n8: usize, slots: &[u32]) -> [Option<(usize, usize)>; 8] {
        let mut node = Node8::EMPTY;
        let mut inner = [None; 8];
        for (s, &c) in slots.iter().enumerate() {
            let c = c as usize;
            let b = self.bvh2.nodes[c].aabb();
            let (lo, hi) = (b.min.to_array(), b.max.to_array());
            for a in 0..3 {
                node.planes[2 * a][s] = (lo[a] - self.margin).next_down();
                node.planes[2 * a + 1][s] = (hi[a] + self.margin).next_up();
            }
            let c2 = &self.bvh2.nodes[c];
            let is_leaf = c2.prim_count != 0 || self.dec[c][0].kind == Kind::Leaf;
            if is_leaf {
                self.members.clear();
                self.collect(c);
                self.unique.clear();
                for &p in &self.members {
                    // A split primitive can fall into one leaf twice: keep it once.
                    if !self.unique.contains(&p) {
                        self.unique.push(p);
                    }
                }
                (self.leaf)(&self.unique);
                node.child[s] = LEAF | self.leaves;
                self.leaves += 1;
            } else {
                let i = self.nodes.len();
                self.nodes.push(Node8::EMPTY);
                node.child[s] = i as u32;
                inner[s] = Some((c, i));
            }
        }
        debug_assert!(node.child.iter().any(|&c| c != EMPTY));
        self.nodes[n8] = node;
        inner
    }

    /// The primitives of BVH2 subtree `n`, into `members`.
    fn collect(&mut self, n: usize) {
        let node = &self.bvh2.nodes[n];
        if node.prim_count != 0 {
            let f = node.first_index as usize;
            self.members
                .extend_from_slice(&self.bvh2.primitive_indices[f..f + node.prim_count as usize]);
        } else {
            self.collect(node.first_index as usize);
            self.collect(node.first_index as usize + 1);
        }
    }
}
