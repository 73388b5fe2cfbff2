//! A chi-square test of environment-map sampling against [`EnvMap::pdf`]. The sphere is cut
//! into cells of the map's own `(u, v)` parametrisation, four per pixel (so each holds one
//! value of the piecewise-constant density and the quadrature is exact), and the sampled
//! directions are binned by an inverse mapping written here from the documented convention,
//! independently of the map's. Expected counts are `n ∫_cell pdf dω` with
//! `dω = 2π² sin θ du dv`, so the test checks the density's solid-angle Jacobian and the
//! orientation as well as the choice of pixels.
use super::EnvMap;
use super::tests::uneven;
use crate::math::chi2::{MIN_EXPECTED, Pcg32, chi2_cdf, chi2_quantile};
use glam::Vec3;
use std::f64::consts::PI;

/// Four-point Gauss–Legendre nodes and weights on `[-1, 1]`.
const GL4: [(f64, f64); 4] = [
    (-0.861_136_311_594_052_6, 0.347_854_845_137_453_8),
    (-0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.861_136_311_594_052_6, 0.347_854_845_137_453_8),
];

/// The map point `(u, v)` of world direction `d` for a map turned by `rotation` degrees.
fn map_point(d: Vec3, rotation: f64) -> (f64, f64) {
    let (s, c) = rotation.to_radians().sin_cos();
    let (x, y, z) = (d.x as f64, d.y as f64, d.z as f64);
    let (mx, mz) = (c * x - s * z, s * x + c * z);
    let u = mx.atan2(-mz).rem_euclid(2.0 * PI) / (2.0 * PI);
    let v = (y / (x * x + y * y + z * z).sqrt()).clamp(-1.0, 1.0).acos() / PI;
    (u, v)
}

/// The world direction of map point `(u, v)`, as [`map_point`]'s inverse.
fn world(u: f64, v: f64, rotation: f64) -> Vec3 {
    let (st, ct) = (PI * v).sin_cos();
    let (sp, cp) = (2.0 * PI * u).sin_cos();
    let (mx, my, mz) = (st * sp, ct, -st * cp);
    let (s, c) = rotation.to_radians().sin_cos();
    Vec3::new(
        (c * mx + s * mz) as f32,
        my as f32,
        (-s * mx + c * mz) as f32,
    )
}

/// `∫ pdf dω` over the cell `[u0, u1] × [v0, v1]`.
fn cell_integral(map: &EnvMap, (u0, u1): (f64, f64), (v0, v1): (f64, f64), rot: f64) -> f64 {
    let mut sum = 0.0;
    for &(a, wa) in &GL4 {
        let u = u0 + (u1 - u0) * 0.5 * (a + 1.0);
        for &(b, wb) in &GL4 {
            let v = v0 + (v1 - v0) * 0.5 * (b + 1.0);
            let jacobian = 2.0 * PI * PI * (PI * v).sin();
            sum += wa * wb * map.pdf(world(u, v, rot)) as f64 * jacobian;
        }
    }
    sum * 0.25 * (u1 - u0) * (v1 - v0)
}

#[test]
fn sampling_matches_the_density_chi_square() {
    let rotation = 37.0;
    let map = uneven(rotation);
    let (nu, nv) = (2 * map.width() as usize, 2 * map.height() as usize);
    let n = 400_000;
    let mut rng = Pcg32::new(0x5eed, 9);
    let mut observed = vec![0u64; nu * nv];
    for _ in 0..n {
        let Some(s) = map.sample(rng.next_vec2()) else {
            continue;
        };
        let (u, v) = map_point(s.wi, rotation);
        let i = ((u * nu as f64) as usize).min(nu - 1);
        let j = ((v * nv as f64) as usize).min(nv - 1);
        observed[j * nu + i] += 1;
    }
    let mut expected = vec![0.0f64; nu * nv];
    for j in 0..nv {
        for i in 0..nu {
            let cu = (i as f64 / nu as f64, (i + 1) as f64 / nu as f64);
            let cv = (j as f64 / nv as f64, (j + 1) as f64 / nv as f64);
            expected[j * nu + i] = n as f64 * cell_integral(&map, cu, cv, rotation);
        }
    }
    let total: f64 = expected.iter().sum();
    assert!(
        (total / n as f64 - 1.0).abs() < 1e-4,
        "∫ pdf dω = {}",
        total / n as f64
    );
    // Pearson's statistic, cells expected below MIN_EXPECTED pooled; a sample in a cell of
    // zero density is impossible.
    let (mut stat, mut cells, mut impossible) = (0.0, 0usize, 0u64);
    let (mut pooled_e, mut pooled_o) = (0.0, 0.0);
    for (&e, &o) in expected.iter().zip(&observed) {
        if e <= 0.0 {
            impossible += o;
        } else if e < MIN_EXPECTED {
            pooled_e += e;
            pooled_o += o as f64;
        } else {
            stat += (o as f64 - e).powi(2) / e;
            cells += 1;
        }
    }
    if pooled_e > 0.0 {
        stat += (pooled_o - pooled_e).powi(2) / pooled_e;
        cells += 1;
    }
    let dof = cells - 1;
    let p = 1.0 - chi2_cdf(stat, dof);
    println!(
        "envmap: stat {stat:.1} dof {dof} p {p:.3} (reject above {:.1}), impossible {impossible}",
        chi2_quantile(0.99, dof)
    );
    assert_eq!(impossible, 0);
    assert!(p >= 0.01, "chi-square rejects: stat {stat} dof {dof} p {p}");
}
