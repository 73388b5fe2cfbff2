//! The last stage: the top-level acceleration structure over every primitive and plane, once
//! the scene is known to have objects and all of them are within f32 ray tracing's reach.
use super::Builder;
use crate::geometry::{Accel, Plane, Shape, accel::TopPrim};
use crate::scene::error::SceneError;
use crate::scene::render_scene::SceneInfo;

impl Builder<'_> {
    /// The acceleration structure over `prims` and `planes`.
    pub(super) fn accel(
        &self,
        prims: Vec<TopPrim>,
        planes: Vec<(Plane, u32)>,
        info: &mut SceneInfo,
    ) -> Result<Accel, SceneError> {
        if self.parsed.desc.objects.is_empty() {
            return Err(self.file_err("the scene has no objects: nothing to render".into()));
        }
        // obvhs's top-level build multiplies box extents into f32 costs: boxes far beyond any
        // real scene overflow them and make it index out of bounds (found by fuzzing).
        if prims.iter().any(|p| !within_range(&top_bounds(&p.shape))) {
            return Err(self.file_err(format!(
                "an object reaches beyond ±{:e} of the camera: too far for f32 ray tracing",
                crate::mesh::MAX_COORDINATE
            )));
        }
        let accel = Accel::new(prims, planes);
        info.bvh_build_seconds += accel.build_seconds;
        Ok(accel)
    }
}

/// The render-space box of a top-level shape (an empty box for a mesh without triangles).
fn top_bounds(shape: &Shape) -> obvhs::aabb::Aabb {
    match shape {
        Shape::Sphere(s) => s.bounds(),
        Shape::Quad(q) => q.bounds(),
        Shape::Instance(i) => match &i.transform {
            Some(m) => crate::geometry::sphere::transform_aabb(&m.0, &i.mesh.bounds),
            None => i.mesh.bounds,
        },
    }
}

/// Whether `b` is empty or lies within ±[`crate::mesh::MAX_COORDINATE`] (NaN is not).
fn within_range(b: &obvhs::aabb::Aabb) -> bool {
    let max = crate::mesh::MAX_COORDINATE;
    b.min.cmpgt(b.max).any() || (b.min.abs().max(b.max.abs())).max_element() <= max
}
