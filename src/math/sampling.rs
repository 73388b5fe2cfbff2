//! Sampling warps from the unit square, and MIS weights.
use glam::{Vec2, Vec3};
use std::f32::consts::{FRAC_1_PI, FRAC_PI_4, PI};

/// Concentric map of the square onto the unit disk (Shirley & Chiu 1997).
pub fn concentric_disk(u: Vec2) -> Vec2 {
    let o = 2.0 * u - Vec2::ONE;
    if o.x == 0.0 && o.y == 0.0 {
        return Vec2::ZERO;
    }
    // θ = φ in the first case and π/2 − φ in the second, with |φ| ≤ π/4; the second case
    // swaps cos and sin instead of evaluating them at π/2 − φ.
    if o.x.abs() > o.y.abs() {
        let (s, c) = sin_cos_quarter(FRAC_PI_4 * (o.y / o.x));
        o.x * Vec2::new(c, s)
    } else {
        let (s, c) = sin_cos_quarter(FRAC_PI_4 * (o.x / o.y));
        o.y * Vec2::new(s, c)
    }
}

/// `(sin φ, cos φ)` for `|φ| ≤ π/4` by their Taylor series through `φ⁹` and `φ¹⁰`, whose
/// remainders there (< 2·10⁻⁹) are far below an f32 ulp of the result.
#[inline]
fn sin_cos_quarter(phi: f32) -> (f32, f32) {
    let x2 = phi * phi;
    let s = phi
        * (1.0
            + x2 * (-1.0 / 6.0
                + x2 * (1.0 / 120.0 + x2 * (-1.0 / 5040.0 + x2 * (1.0 / 362_880.0)))));
    let c = 1.0
        + x2 * (-0.5
            + x2 * (1.0 / 24.0
                + x2 * (-1.0 / 720.0 + x2 * (1.0 / 40_320.0 + x2 * (-1.0 / 3_628_800.0)))));
    (s, c)
}

/// Cosine-weighted direction on the `z > 0` hemisphere; its density is `cos_hemisphere_pdf`.
pub fn cos_hemisphere(u: Vec2) -> Vec3 {
    let d = concentric_disk(u);
    let z = (1.0 - d.length_squared()).max(0.0).sqrt();
    Vec3::new(d.x, d.y, z)
}

/// Solid-angle density of [`cos_hemisphere`].
#[inline]
pub fn cos_hemisphere_pdf(cos_theta: f32) -> f32 {
    cos_theta.max(0.0) * FRAC_1_PI
}

/// Uniform direction on the unit sphere; density `1 / 4π`.
pub fn uniform_sphere(u: Vec2) -> Vec3 {
    let z = 1.0 - 2.0 * u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    let (s, c) = libm::sincosf(phi);
    Vec3::new(r * c, r * s, z)
}

/// Uniform point on a triangle as barycentrics `(b1, b2)` (Heitz 2019, low distortion).
pub fn uniform_triangle(u: Vec2) -> Vec2 {
    let (b0, b1);
    if u.x < u.y {
        b0 = u.x / 2.0;
        b1 = u.y - b0;
    } else {
        b1 = u.y / 2.0;
        b0 = u.x - b1;
    }
    Vec2::new(b0, b1)
}

/// The power heuristic with β = 2 (Veach 1997), for one sample from each strategy.
#[inline]
pub fn power_heuristic(pdf_a: f32, pdf_b: f32) -> f32 {
    let a = pdf_a * pdf_a;
    let b = pdf_b * pdf_b;
    if a.is_infinite() {
        return 1.0;
    }
    if a + b == 0.0 { 0.0 } else { a / (a + b) }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize) -> impl Iterator<Item = Vec2> {
        (0..n * n).map(move |i| {
            Vec2::new(
                ((i % n) as f32 + 0.5) / n as f32,
                ((i / n) as f32 + 0.5) / n as f32,
            )
        })
    }

    #[test]
    fn cosine_hemisphere_has_the_right_mean_cosine() {
        // E[cos θ] under p = cos θ / π is 2/3.
        let n = 200;
        let mean: f64 = grid(n).map(|u| cos_hemisphere(u).z as f64).sum::<f64>() / (n * n) as f64;
        assert!((mean - 2.0 / 3.0).abs() < 1e-3, "{mean}");
        assert!(grid(50).all(|u| (cos_hemisphere(u).length() - 1.0).abs() < 1e-5));
    }

    #[test]
    fn quarter_sin_cos_matches_libm() {
        for i in 0..=1000 {
            let phi = FRAC_PI_4 * (i as f32 / 500.0 - 1.0);
            let (s, c) = sin_cos_quarter(phi);
            assert!(
                (s - phi.sin()).abs() < 2e-7 && (c - phi.cos()).abs() < 2e-7,
                "{phi}"
            );
        }
    }

    #[test]
    fn uniform_sphere_is_centred_and_unit() {
        let n = 200;
        let sum: Vec3 = grid(n).map(uniform_sphere).sum();
        assert!(sum.length() / ((n * n) as f32) < 1e-3);
        assert!(grid(50).all(|u| (uniform_sphere(u).length() - 1.0).abs() < 1e-5));
    }

    #[test]
    fn triangle_samples_stay_inside() {
        for u in grid(64) {
            let b = uniform_triangle(u);
            assert!(b.x >= 0.0 && b.y >= 0.0 && b.x + b.y <= 1.0 + 1e-6);
        }
    }

    #[test]
    fn power_heuristic_limits() {
        assert_eq!(power_heuristic(1.0, 0.0), 1.0);
        assert_eq!(power_heuristic(0.0, 0.0), 0.0);
        assert!((power_heuristic(1.0, 1.0) - 0.5).abs() < 1e-6);
        assert_eq!(power_heuristic(f32::INFINITY, 1.0), 1.0);
    }
}
