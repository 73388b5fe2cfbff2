//! Object transforms: translate, rotate, scale and full matrices, composed in listed order.
use super::desc::{ScaleArg, TransformOp};
use glam::{Affine3A, Mat4, Vec3, Vec4};

/// Composes `ops` so that the first listed operation is applied to the object first.
/// Returns a message on a singular or non-affine result.
pub fn compose(ops: &[TransformOp]) -> Result<Affine3A, String> {
    let mut m = Affine3A::IDENTITY;
    for op in ops {
        let step = match op {
            TransformOp::Translate(t) => Affine3A::from_translation(Vec3::from(*t)),
            TransformOp::Rotate { axis, degrees } => {
                let a = Vec3::from(*axis);
                if a.length_squared() == 0.0 || !a.is_finite() {
                    return Err("rotate: the axis must be a non-zero vector".into());
                }
                Affine3A::from_axis_angle(a.normalize(), degrees.to_radians())
            }
            TransformOp::Scale(ScaleArg::Uniform(s)) => Affine3A::from_scale(Vec3::splat(*s)),
            TransformOp::Scale(ScaleArg::PerAxis(s)) => Affine3A::from_scale(Vec3::from(*s)),
            TransformOp::Matrix(rows) => {
                let r = |i: usize| Vec4::from(rows[i]);
                if r(3) != Vec4::new(0.0, 0.0, 0.0, 1.0) {
                    return Err("matrix: the last row must be [0, 0, 0, 1]".into());
                }
                Affine3A::from_mat4(Mat4::from_cols(r(0), r(1), r(2), r(3)).transpose())
            }
        };
        m = step * m;
    }
    let det = m.matrix3.determinant();
    if !m.is_finite() || !det.is_normal() {
        return Err(format!(
            "the transform is singular or not finite (determinant {det})"
        ));
    }
    Ok(m)
}

/// True when `m` is a rotation, a uniform scale and a translation: it maps spheres to spheres.
pub fn is_similarity(m: &Affine3A) -> bool {
    let c = [m.matrix3.x_axis, m.matrix3.y_axis, m.matrix3.z_axis];
    let l = c.map(|v| v.length());
    let tol = 1e-5 * l[0];
    (l[1] - l[0]).abs() <= tol
        && (l[2] - l[0]).abs() <= tol
        && c[0].dot(c[1]).abs() <= tol * l[0]
        && c[0].dot(c[2]).abs() <= tol * l[0]
        && c[1].dot(c[2]).abs() <= tol * l[0]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn operations_apply_in_listed_order() {
        let m = compose(&[
            TransformOp::Scale(ScaleArg::Uniform(2.0)),
            TransformOp::Translate([1.0, 0.0, 0.0]),
        ])
        .unwrap();
        assert_eq!(m.transform_point3(Vec3::X), Vec3::new(3.0, 0.0, 0.0));
        let r = compose(&[TransformOp::Rotate {
            axis: [0.0, 0.0, 1.0],
            degrees: 90.0,
        }])
        .unwrap();
        assert!((r.transform_point3(Vec3::X) - Vec3::Y).length() < 1e-6);
    }

    #[test]
    fn matrices_are_row_major() {
        let m = compose(&[TransformOp::Matrix([
            [1.0, 0.0, 0.0, 5.0],
            [0.0, 1.0, 0.0, 6.0],
            [0.0, 0.0, 1.0, 7.0],
            [0.0, 0.0, 0.0, 1.0],
        ])])
        .unwrap();
        assert_eq!(m.transform_point3(Vec3::ZERO), Vec3::new(5.0, 6.0, 7.0));
        assert!(compose(&[TransformOp::Matrix([[0.0; 4]; 4])]).is_err());
    }

    #[test]
    fn singular_and_similar_transforms_are_recognised() {
        assert!(compose(&[TransformOp::Scale(ScaleArg::PerAxis([1.0, 0.0, 1.0]))]).is_err());
        let s = compose(&[
            TransformOp::Rotate {
                axis: [1.0, 1.0, 0.0],
                degrees: 33.0,
            },
            TransformOp::Scale(ScaleArg::Uniform(3.0)),
        ])
        .unwrap();
        assert!(is_similarity(&s));
        let e = compose(&[TransformOp::Scale(ScaleArg::PerAxis([1.0, 2.0, 1.0]))]).unwrap();
        assert!(!is_similarity(&e));
    }
}
