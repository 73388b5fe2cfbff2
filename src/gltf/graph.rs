//! The scene graph: the default scene's nodes (else the first scene's, else every root node),
//! each node's transform (TRS or matrix) composed down the hierarchy in f64, and what the nodes
//! carry: meshes, cameras and lights. A cycle of children is an error naming a node on it.
use super::error::GltfError;
use glam::{DAffine3, DMat4, DQuat, DVec3};
use std::path::Path;

/// What a node carries, with its world transform (object to world).
#[derive(Clone, Debug)]
pub struct Placed {
    pub node: usize,
    /// The node's name, else `node<index>`.
    pub name: String,
    pub world: DAffine3,
}

/// The graph walked: placements of meshes, cameras and lights, in depth-first order.
#[derive(Default, Debug)]
pub struct Graph {
    /// `(mesh index, placement)`.
    pub meshes: Vec<(usize, Placed)>,
    /// `(camera index, placement)`.
    pub cameras: Vec<(usize, Placed)>,
    /// `(light index, placement)`.
    pub lights: Vec<(usize, Placed)>,
    /// Every node's name, for `--camera-node` errors.
    pub node_names: Vec<String>,
}

/// A node's name, else `node<index>`.
pub fn node_name(n: &::gltf::Node) -> String {
    n.name()
        .map_or_else(|| format!("node{}", n.index()), str::to_string)
}

/// Walks the scene that a render shows.
pub fn walk(path: &Path, doc: &::gltf::Document) -> Result<Graph, GltfError> {
    let roots: Vec<::gltf::Node> = match doc.default_scene().or_else(|| doc.scenes().next()) {
        Some(s) => s.nodes().collect(),
        None => {
            // No scene: every node that is nobody's child.
            let mut child = vec![false; doc.nodes().len()];
            for n in doc.nodes() {
                for c in n.children() {
                    child[c.index()] = true;
                }
            }
            doc.nodes().filter(|n| !child[n.index()]).collect()
        }
    };
    let mut g = Graph {
        node_names: doc.nodes().map(|n| node_name(&n)).collect(),
        ..Graph::default()
    };
    let mut on_path = vec![false; doc.nodes().len()];
    let mut stack: Vec<(::gltf::Node, DAffine3, bool)> = roots
        .into_iter()
        .rev()
        .map(|n| (n, DAffine3::IDENTITY, false))
        .collect();
    // Depth first; an entry seen a second time (`true`) leaves the path.
    while let Some((n, parent, leaving)) = stack.pop() {
        let i = n.index();
        if leaving {
            on_path[i] = false;
            continue;
        }
        if on_path[i] {
            return Err(GltfError::at(
                path,
                format!("/nodes/{i}"),
                "the node is its own ancestor (a cycle of children)",
            ));
        }
        on_path[i] = true;
        let world = parent * local(path, &n)?;
        let placed = Placed {
            node: i,
            name: node_name(&n),
            world,
        };
        if let Some(m) = n.mesh() {
            g.meshes.push((m.index(), placed.clone()));
        }
        if let Some(c) = n.camera() {
            g.cameras.push((c.index(), placed.clone()));
        }
        if let Some(l) = n.light() {
            g.lights.push((l.index(), placed));
        }
        stack.push((n.clone(), world, true));
        let children: Vec<_> = n.children().collect();
        for c in children.into_iter().rev() {
            stack.push((c, world, false));
        }
        if stack.len() > 1 << 24 {
            return Err(GltfError::at(
                path,
                format!("/nodes/{i}"),
                "the node hierarchy is too large (over 16M entries)",
            ));
        }
    }
    Ok(g)
}

/// A node's own transform, in f64, checked finite and affine.
fn local(path: &Path, n: &::gltf::Node) -> Result<DAffine3, GltfError> {
    let at = format!("/nodes/{}", n.index());
    let xf = match n.transform() {
        ::gltf::scene::Transform::Matrix { matrix } => {
            let m = DMat4::from_cols_array_2d(&matrix.map(|c| c.map(f64::from)));
            if m.row(3) != glam::DVec4::new(0.0, 0.0, 0.0, 1.0) {
                return Err(GltfError::at(
                    path,
                    format!("{at}/matrix"),
                    "the matrix is not affine (its last row must be 0 0 0 1)",
                ));
            }
            DAffine3::from_mat4(m)
        }
        ::gltf::scene::Transform::Decomposed {
            translation,
            rotation,
            scale,
        } => {
            let q = DQuat::from_array(rotation.map(f64::from));
            let len = q.length();
            if !(len.is_finite() && len > 0.0) {
                return Err(GltfError::at(
                    path,
                    format!("{at}/rotation"),
                    "the rotation quaternion must be finite and non-zero",
                ));
            }
            DAffine3::from_scale_rotation_translation(
                DVec3::from(scale.map(f64::from)),
                q / len,
                DVec3::from(translation.map(f64::from)),
            )
        }
    };
    if !xf.is_finite() {
        return Err(GltfError::at(
            path,
            at,
            "the transform has a NaN or infinite value",
        ));
    }
    Ok(xf)
}
