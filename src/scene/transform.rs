//! Object transforms: translate, rotate, scale and full matrices, composed in listed order,
//! in f64 (the caller composes the result with the map into render space, still in f64, and
//! rounds once).
use super::desc::{ScaleArg, TransformOp, read_f64, read_point};
use glam::{Affine3A, DAffine3, DMat4, DVec3, DVec4};

/// Composes `ops` so that the first listed operation is applied to the object first.
/// Returns a message on a singular or non-affine result.
pub fn compose(ops: &[TransformOp]) -> Result<DAffine3, String> {
    let mut m = DAffine3::IDENTITY;
    for op in ops {
        let step = match op {
            TransformOp::Translate(t) => DAffine3::from_translation(read_point(*t)),
            TransformOp::Rotate { axis, degrees } => {
                let a = read_point(*axis);
                if a.length_squared() == 0.0 || !a.is_finite() {
                    return Err("rotate: the axis must be a non-zero vector".into());
                }
                rotation(a.normalize(), read_f64(*degrees).to_radians())
            }
            TransformOp::Scale(ScaleArg::Uniform(s)) => {
                DAffine3::from_scale(DVec3::splat(read_f64(*s)))
            }
            TransformOp::Scale(ScaleArg::PerAxis(s)) => DAffine3::from_scale(read_point(*s)),
            TransformOp::Matrix(rows) => {
                let r = |i: usize| DVec4::from(rows[i].map(read_f64));
                if r(3) != DVec4::new(0.0, 0.0, 0.0, 1.0) {
                    return Err("matrix: the last row must be [0, 0, 0, 1]".into());
                }
                DAffine3::from_mat4(DMat4::from_cols(r(0), r(1), r(2), r(3)).transpose())
            }
        };
        m = step * m;
    }
    check(m.is_finite(), m.matrix3.determinant())?;
    Ok(m)
}

/// The message for a transform that is not finite or whose determinant is not normal.
pub fn check(finite: bool, det: f64) -> Result<(), String> {
    if !finite || !det.is_normal() {
        return Err(format!(
            "the transform is singular or not finite (determinant {det})"
        ));
    }
    Ok(())
}

/// `m` rounded to f32, checked as [`compose`] checks (a transform finite in f64 may overflow
/// f32, or its determinant underflow).
pub fn to_f32(m: &DAffine3) -> Result<Affine3A, String> {
    let f = Affine3A {
        matrix3: m.matrix3.as_mat3().into(),
        translation: m.translation.as_vec3().into(),
    };
    check(f.is_finite(), f.matrix3.determinant() as f64)?;
    Ok(f)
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

/// The rotation by `angle` radians about the unit vector `axis`: glam's
/// `DAffine3::from_axis_angle`, term for term, with its sine and cosine from `libm` rather than
/// the platform's (which differs between CPUs), so that every rank builds the same matrix.
fn rotation(axis: DVec3, angle: f64) -> DAffine3 {
    let (sin, cos) = libm::sincos(angle);
    let (xsin, ysin, zsin) = (axis * sin).into();
    let (x, y, z) = axis.into();
    let (x2, y2, z2) = (axis * axis).into();
    let omc = 1.0 - cos;
    let xyomc = x * y * omc;
    let xzomc = x * z * omc;
    let yzomc = y * z * omc;
    DAffine3::from_mat3(glam::DMat3::from_cols(
        DVec3::new(x2 * omc + cos, xyomc + zsin, xzomc - ysin),
        DVec3::new(xyomc - zsin, y2 * omc + cos, yzomc + xsin),
        DVec3::new(xzomc + ysin, yzomc - xsin, z2 * omc + cos),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rotation_is_glams_with_libms_sine_and_cosine() {
        for (axis, degrees) in [
            (DVec3::Y, 30.0f64),
            (DVec3::new(1.0, 2.0, -0.5).normalize(), -117.25),
            (DVec3::X, 90.0),
            (DVec3::Z, 1e-9),
        ] {
            let a = rotation(axis, degrees.to_radians());
            let b = DAffine3::from_axis_angle(axis, degrees.to_radians());
            assert!(a.abs_diff_eq(b, 1e-15), "{axis} {degrees}: {a} vs {b}");
        }
    }
    use glam::DVec3 as Vec3;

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
        let far = compose(&[TransformOp::Translate([2e7 + 0.25, 0.0, 0.0])]).unwrap();
        assert_eq!(far.translation.x, 2e7 + 0.25);
        let near = compose(&[TransformOp::Translate([0.3, 3.9, 1e-4])]).unwrap();
        assert_eq!(
            near.translation,
            Vec3::new(0.3f32 as f64, 3.9f32 as f64, 1e-4f32 as f64)
        );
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
        assert!(is_similarity(&to_f32(&s).unwrap()));
        let e = compose(&[TransformOp::Scale(ScaleArg::PerAxis([1.0, 2.0, 1.0]))]).unwrap();
        assert!(!is_similarity(&to_f32(&e).unwrap()));
    }
}
