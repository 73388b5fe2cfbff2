//! The first stage: which mesh file each object names, how many objects use each file (a file
//! with several users is instanced), and loading each file once, in a fixed order.
use super::Builder;
use crate::mesh::{MeshData, load_mesh};
use crate::scene::desc::{ObjectDesc, ShapeKind};
use crate::scene::error::{SceneError, line_of};
use crate::scene::render_scene::SceneInfo;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// A loaded mesh file and the objects that use it.
pub(super) struct MeshSlot {
    /// Taken by the object that bakes or instances it.
    pub data: Option<MeshData>,
    pub users: usize,
}

/// The scene's mesh files, loaded.
pub(super) struct Meshes {
    /// By path.
    pub slots: BTreeMap<PathBuf, MeshSlot>,
    /// Per object, the file it names (`None` for other shapes).
    pub of_object: Vec<Option<PathBuf>>,
}

impl Meshes {
    /// Per object, its mesh file and the loaded data.
    pub fn of_objects(&self) -> Vec<Option<(&Path, &MeshData)>> {
        self.of_object
            .iter()
            .map(|p| {
                p.as_ref().map(|p| {
                    let data = self.slots[p].data.as_ref().expect("loaded");
                    (p.as_path(), data)
                })
            })
            .collect()
    }
}

impl Builder<'_> {
    /// Counts the users of each mesh file, then loads each file once.
    pub(super) fn load_meshes(&mut self) -> Result<Meshes, SceneError> {
        let desc = &self.parsed.desc;
        let mut slots: BTreeMap<PathBuf, MeshSlot> = BTreeMap::new();
        let mut of_object = Vec::with_capacity(desc.objects.len());
        for o in &desc.objects {
            let path = self.mesh_path(o)?;
            if let Some(p) = &path {
                slots
                    .entry(p.clone())
                    .or_insert(MeshSlot {
                        data: None,
                        users: 0,
                    })
                    .users += 1;
            }
            of_object.push(path);
        }
        for (path, slot) in slots.iter_mut() {
            let first_user = desc
                .objects
                .iter()
                .zip(&of_object)
                .find(|(_, p)| p.as_ref() == Some(path))
                .map(|(o, _)| o)
                .expect("a slot has a user");
            if let Some(data) = self.virtual_files.meshes.remove(path) {
                // A glTF mesh, read with its file (which is the asset).
                slot.data = Some(data);
                continue;
            }
            let data = load_mesh(path).map_err(|source| SceneError::Mesh {
                path: self.parsed.path.clone(),
                line: line_of(&self.parsed.text, first_user.span().start),
                source,
            })?;
            self.assets.push(path.clone());
            slot.data = Some(data);
        }
        Ok(Meshes { slots, of_object })
    }

    /// The file a mesh object names, directly or through `[meshes]`, checked against the
    /// root; `None` for other shapes.
    fn mesh_path(&self, o: &Spanned<ObjectDesc>) -> Result<Option<PathBuf>, SceneError> {
        let od = o.get_ref();
        if od.kind != ShapeKind::Mesh {
            return Ok(None);
        }
        let rel = match (&od.mesh, &od.file) {
            (Some(name), None) => {
                let m = self.parsed.desc.meshes.get(name).ok_or_else(|| {
                    self.err(
                        o,
                        format!("unknown mesh `{name}`: define it under [meshes.{name}]"),
                    )
                })?;
                &m.get_ref().file
            }
            (None, Some(f)) => f,
            _ => {
                return Err(self.err(
                    o,
                    "a mesh object needs exactly one of `mesh` (a [meshes] name) or `file`",
                ));
            }
        };
        let p = self.parsed.dir().join(rel);
        if self.virtual_files.mesh_paths.contains(&p) {
            return Ok(Some(p));
        }
        if let Some(r) = self.root {
            r.check(&p).map_err(|m| self.err(o, m))?;
        }
        Ok(Some(p))
    }

    /// What loading repaired or skipped in each file: counted in `info`, one warning each.
    pub(super) fn report_repairs(&mut self, meshes: &Meshes, info: &mut SceneInfo) {
        for (path, slot) in &meshes.slots {
            let m = slot.data.as_ref().expect("loaded");
            let r = &m.repairs;
            info.skipped_triangles += r.dropped_triangles + r.degenerate_triangles;
            self.warnings
                .extend(r.warnings(path, m.triangles.len(), info.normal_maps > 0));
        }
    }
}
