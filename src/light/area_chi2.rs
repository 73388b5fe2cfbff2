//! Chi-square tests of area-light sampling, as pbrt-v4 and Mitsuba 3 test their samplers:
//! directions sampled towards a quad, a sphere and a (non-convex) triangle mesh from a
//! shading point, binned on the sphere of directions, against the solid-angle density each
//! emitter claims, `Σ dist² / (|cos_l| · area)` over every front-facing point of the emitter
//! along the direction (a mesh point hidden behind another triangle is still sampled: the
//! shadow ray, not the sampler, handles visibility). Samples the emitter does not return
//! (its back faces) are the lost mass the test accounts for.
use super::LightSample;
use super::area::{AreaLight, EmitterShape};
use super::distribution::Distribution1D;
use crate::math::Rgb;
use crate::math::chi2::{Binning, Pcg32, chi2_test, sidak};
use crate::math::frame::Frame;
use glam::Vec3;

/// Every front-facing intersection of the ray `o + t·d`, `t > 0`, with the emitter, as
/// (t, |cos_l|).
fn hits(light: &AreaLight, o: Vec3, d: Vec3) -> Vec<(f32, f32)> {
    let mut out = Vec::new();
    let mut push = |t: f32, n: Vec3| {
        let cos_l = n.dot(-d);
        if t > 0.0 && (light.two_sided || cos_l > 0.0) {
            out.push((t, cos_l.abs()));
        }
    };
    match &light.shape {
        EmitterShape::Quad {
            corner,
            edge_u,
            edge_v,
            n,
        } => {
            let denom = d.dot(*n);
            if denom != 0.0 {
                let t = (*corner - o).dot(*n) / denom;
                let q = o + d * t - *corner;
                // The dual basis of (edge_u, edge_v) in their plane.
                let (uu, uv, vv) = (
                    edge_u.dot(*edge_u),
                    edge_u.dot(*edge_v),
                    edge_v.dot(*edge_v),
                );
                let det = uu * vv - uv * uv;
                let a = (q.dot(*edge_u) * vv - q.dot(*edge_v) * uv) / det;
                let b = (q.dot(*edge_v) * uu - q.dot(*edge_u) * uv) / det;
                if (0.0..=1.0).contains(&a) && (0.0..=1.0).contains(&b) {
                    push(t, *n);
                }
            }
        }
        EmitterShape::Sphere { center, radius } => {
            let oc = o - *center;
            let b = oc.dot(d);
            let c = oc.dot(oc) - radius * radius;
            let disc = b * b - c;
            if disc >= 0.0 {
                for t in [-b - disc.sqrt(), -b + disc.sqrt()] {
                    push(t, (o + d * t - *center) / *radius);
                }
            }
        }
        EmitterShape::Triangles { tris, .. } => {
            for t in tris {
                let (e1, e2) = (t[1] - t[0], t[2] - t[0]);
                let p = d.cross(e2);
                let det = e1.dot(p);
                if det.abs() < 1e-12 {
                    continue;
                }
                let s = o - t[0];
                let u = s.dot(p) / det;
                let q = s.cross(e1);
                let v = d.dot(q) / det;
                if u >= 0.0 && v >= 0.0 && u + v <= 1.0 {
                    push(e2.dot(q) / det, e1.cross(e2).normalize());
                }
            }
        }
    }
    out
}

/// The samples that `light` returns of `n` taken from `p` with the stream `rng`.
fn draw(
    light: &AreaLight,
    p: Vec3,
    n: usize,
    mut rng: Pcg32,
) -> impl Iterator<Item = LightSample> + '_ {
    (0..n).filter_map(move |_| light.sample(p, rng.next_vec2()))
}

fn check(name: &str, light: &AreaLight, p_ref: Vec3, towards: Vec3, alpha: f64) {
    let n = 400_000;
    let samples: Vec<Vec3> = draw(light, p_ref, n, Pcg32::new(0x5eed, 7))
        .map(|s| s.wi)
        .collect();
    let frame = Frame::from_normal((towards - p_ref).normalize());
    let mut pdf = |w: Vec3| {
        hits(light, p_ref, w)
            .iter()
            .map(|&(t, cos_l)| (t * t / (cos_l * light.area)) as f64)
            .sum::<f64>()
    };
    let t = chi2_test(Binning::Lobe(frame), (24, 24), &samples, n, &mut pdf, 8);
    t.assert_passes(name, alpha);
}

fn quad() -> AreaLight {
    AreaLight::new(
        EmitterShape::Quad {
            corner: Vec3::new(-1.0, 1.0, -0.5),
            edge_u: Vec3::new(2.0, 0.3, 0.0),
            edge_v: Vec3::new(0.2, 0.0, 1.5),
            // edge_u × edge_v points down, towards the origin.
            n: Vec3::new(2.0, 0.3, 0.0)
                .cross(Vec3::new(0.2, 0.0, 1.5))
                .normalize(),
        },
        Rgb::ONE,
        false,
        1,
    )
    .unwrap()
}

/// Seen from the origin at distance 2r, so its visible cap ends at cos θ = 1/2 about the
/// axis towards the origin: a cell edge of the 20-row equal-area binning below.
fn sphere() -> AreaLight {
    AreaLight::new(
        EmitterShape::Sphere {
            center: Vec3::new(0.0, 1.6, 0.0),
            radius: 0.8,
        },
        Rgb::ONE,
        false,
        1,
    )
    .unwrap()
}

/// Two facing triangles at different distances that overlap as seen from the origin, and a
/// third turned away (its samples are lost).
fn mesh() -> AreaLight {
    let tris = vec![
        [
            Vec3::new(-1.0, 1.0, -1.0),
            Vec3::new(1.0, 1.0, -1.0),
            Vec3::new(-1.0, 1.0, 1.0),
        ],
        [
            Vec3::new(-0.5, 2.0, -0.5),
            Vec3::new(1.5, 2.0, -0.5),
            Vec3::new(-0.5, 2.0, 1.5),
        ],
        [
            Vec3::new(-1.0, 1.5, 1.0),
            Vec3::new(-1.0, 1.5, 2.0),
            Vec3::new(1.0, 1.5, 1.0),
        ],
    ];
    let pick = Distribution1D::new(
        tris.iter()
            .map(|t: &[Vec3; 3]| (t[1] - t[0]).cross(t[2] - t[0]).length()),
    )
    .unwrap();
    AreaLight::new(
        EmitterShape::Triangles {
            tris,
            pick,
            uvs: Vec::new(),
        },
        Rgb::ONE,
        false,
        1,
    )
    .unwrap()
}

#[test]
fn area_light_sampling_matches_its_density() {
    let alpha = sidak(0.01, 3);
    let m = mesh();
    // Which way do the mesh's triangles face? The test needs two facing the origin.
    let facing = |l: &AreaLight, d: Vec3| !hits(l, Vec3::ZERO, d.normalize()).is_empty();
    assert!(
        facing(&m, Vec3::new(-0.2, 1.0, -0.2)),
        "the near triangle faces the origin"
    );
    assert_eq!(
        hits(&m, Vec3::ZERO, Vec3::new(0.0, 1.0, 0.0)).len(),
        2,
        "straight up, both facing triangles lie on the ray"
    );
    assert!(
        !facing(&m, Vec3::new(0.0, 1.5, 1.5)),
        "the third faces away"
    );
    check("quad", &quad(), Vec3::ZERO, Vec3::new(0.1, 1.0, 0.3), alpha);
    check_sphere_points(&sphere(), alpha);
    check("mesh", &m, Vec3::ZERO, Vec3::new(0.0, 1.5, 0.2), alpha);
}

/// A sphere's density in solid angle is infinite at its silhouette (uniform area sampling),
/// which no cell quadrature integrates well; so its sampled points are tested in area
/// measure instead: uniform over the sphere (1/4π per unit of the normals' sphere), of which
/// only the cap facing the origin is returned. The solid-angle conversion itself is the
/// same code as the quad's and the mesh's.
fn check_sphere_points(light: &AreaLight, alpha: f64) {
    let EmitterShape::Sphere { center, radius } = light.shape else {
        unreachable!()
    };
    let n = 400_000;
    let normals: Vec<Vec3> = draw(light, Vec3::ZERO, n, Pcg32::new(0x5eed, 8))
        .map(|s| s.n)
        .collect();
    let axis = (Vec3::ZERO - center).normalize();
    let frame = Frame::from_normal(axis);
    let local: Vec<Vec3> = normals.iter().map(|&w| frame.to_local(w)).collect();
    let mut pdf = |w: Vec3| {
        let world = frame.to_world(w);
        let p = center + world * radius;
        if world.dot(Vec3::ZERO - p) > 0.0 {
            1.0 / (4.0 * std::f64::consts::PI)
        } else {
            0.0
        }
    };
    let t = chi2_test(Binning::CosTheta, (20, 24), &local, n, &mut pdf, 8);
    t.assert_passes("sphere points", alpha);
}

/// Negative control: quad samples against the density of a slightly larger quad fail.
#[test]
fn a_wrong_density_is_rejected() {
    let light = quad();
    let EmitterShape::Quad {
        corner,
        edge_u,
        edge_v,
        n: normal,
    } = light.shape
    else {
        unreachable!()
    };
    let other = AreaLight::new(
        EmitterShape::Quad {
            corner,
            edge_u: edge_u * 1.05,
            edge_v,
            n: normal,
        },
        Rgb::ONE,
        false,
        1,
    )
    .unwrap();
    let n = 400_000;
    let samples: Vec<Vec3> = draw(&light, Vec3::ZERO, n, Pcg32::new(3, 9))
        .map(|s| s.wi)
        .collect();
    let frame = Frame::from_normal(Vec3::new(0.1, 1.0, 0.3).normalize());
    let mut pdf = |w: Vec3| {
        hits(&other, Vec3::ZERO, w)
            .iter()
            .map(|&(t, c)| (t * t / (c * other.area)) as f64)
            .sum::<f64>()
    };
    let t = chi2_test(Binning::Lobe(frame), (24, 24), &samples, n, &mut pdf, 8);
    assert!(!t.passes(0.01), "{t:?}");
}
