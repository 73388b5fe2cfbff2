//! The map's conventions (which pixel a direction sees, with and without rotation), the
//! agreement of `sample` with `pdf`, and the estimator's mean.
use super::*;
use crate::math::chi2::Pcg32;

/// A `w × h` map whose texel `(x, y)` is `[x, y, 1]`, so a lookup says which pixel it hit.
fn coordinates(w: u32, h: u32, rotation: f64) -> EnvMap {
    let image = RgbImage::from_fn(w, h, |x, y| [x as f32, y as f32, 1.0]);
    EnvMap::new(image, 1.0, rotation).unwrap()
}

/// The pixel a lookup hit, read back from its value.
fn hit(map: &EnvMap, d: Vec3) -> (u32, u32) {
    let c = map.radiance(d.normalize());
    (c.x as u32, c.y as u32)
}

/// The direction of map point `(u, v)` by the documented formula.
fn direction(u: f64, v: f64) -> Vec3 {
    let (theta, phi) = (std::f64::consts::PI * v, 2.0 * std::f64::consts::PI * u);
    Vec3::new(
        (theta.sin() * phi.sin()) as f32,
        theta.cos() as f32,
        (-theta.sin() * phi.cos()) as f32,
    )
}

#[test]
fn directions_hit_the_documented_pixels() {
    let map = coordinates(8, 4, 0.0);
    // Every pixel centre, by the documented formula, looks up its own pixel.
    for y in 0..4 {
        for x in 0..8 {
            let d = direction((x as f64 + 0.5) / 8.0, (y as f64 + 0.5) / 4.0);
            assert_eq!(hit(&map, d), (x, y));
        }
    }
    // Mitsuba 3's convention, by name: +y is the top row, −y the bottom; just above the
    // horizon, −z is the left edge, +x a quarter across, +z the centre, −x three quarters.
    assert_eq!(hit(&map, Vec3::Y).1, 0);
    assert_eq!(hit(&map, -Vec3::Y).1, 3);
    assert_eq!(hit(&map, Vec3::new(0.01, 0.2, -1.0)), (0, 1));
    assert_eq!(hit(&map, Vec3::new(-0.01, 0.2, -1.0)), (7, 1));
    assert_eq!(hit(&map, Vec3::new(1.0, 0.2, 0.01)), (2, 1));
    assert_eq!(hit(&map, Vec3::new(-0.01, 0.2, 1.0)), (4, 1));
    assert_eq!(hit(&map, Vec3::new(0.01, 0.2, 1.0)), (3, 1));
    assert_eq!(hit(&map, Vec3::new(-1.0, 0.2, -0.01)), (6, 1));
    assert_eq!(hit(&map, Vec3::new(-1.0, -0.2, -0.01)), (6, 2));
    // A NaN direction is a lookup, not a panic.
    let _ = map.radiance(Vec3::NAN);
}

#[test]
fn rotation_turns_the_map_about_y_by_the_right_hand_rule() {
    // Turned by 90°, the image centre (map +z) lies along world +x, map +x along world −z,
    // and the poles stay.
    let map = coordinates(8, 4, 90.0);
    assert_eq!(hit(&map, Vec3::new(1.0, 0.2, 0.01)), (4, 1));
    assert_eq!(hit(&map, Vec3::new(0.01, 0.2, -1.0)), (2, 1));
    assert_eq!(hit(&map, Vec3::new(-0.01, 0.2, 1.0)), (6, 1));
    assert_eq!(hit(&map, Vec3::Y).1, 0);
    // −90° is the other way: the centre along world −x.
    let map = coordinates(8, 4, -90.0);
    assert_eq!(hit(&map, Vec3::new(-1.0, 0.2, -0.01)), (4, 1));
    // A sampled direction carries the radiance a lookup along it finds.
    let map = coordinates(8, 4, 37.0);
    let mut rng = Pcg32::new(3, 1);
    for _ in 0..1000 {
        let s = map.sample(rng.next_vec2()).unwrap();
        let back = map.radiance(s.wi);
        // Off by one pixel only where rounding puts the direction on a pixel edge.
        assert!(
            (back - s.li).abs().max_element() <= 1.0,
            "{back} {:?}",
            s.li
        );
    }
}

/// A non-uniform map: a ramp, a black band and one bright pixel.
pub(super) fn uneven(rotation: f64) -> EnvMap {
    let image = RgbImage::from_fn(16, 8, |x, y| {
        if (x, y) == (11, 2) {
            [40.0, 30.0, 20.0]
        } else if y == 5 {
            [0.0; 3]
        } else {
            [0.1 + x as f32 * 0.05, 0.2, 0.05 * y as f32]
        }
    });
    EnvMap::new(image, 2.0, rotation).unwrap()
}

#[test]
fn pdf_of_a_sample_is_the_samples_pdf() {
    let map = uneven(23.0);
    let mut rng = Pcg32::new(11, 2);
    let (n, mut edge) = (100_000, 0);
    for _ in 0..n {
        let s = map.sample(rng.next_vec2()).unwrap();
        assert!((s.wi.length() - 1.0).abs() < 1e-5);
        let p = map.pdf(s.wi);
        if (p - s.pdf).abs() > 1e-4 * s.pdf {
            // Only a direction that rounds onto the next pixel's side may differ.
            edge += 1;
            assert!(p > 0.0, "{p} vs {}", s.pdf);
        }
        // The black band is never sampled.
        assert!(s.li != Rgb::ZERO);
    }
    assert!(edge * 1000 < n, "{edge} samples of {n} disagree");
    // Black pixels have density 0; so has a map that is black everywhere, which cannot be
    // sampled.
    let band = direction(0.3, 5.5 / 8.0);
    let turned = Vec3::new(
        band.x * 23f32.to_radians().cos() + band.z * 23f32.to_radians().sin(),
        band.y,
        -band.x * 23f32.to_radians().sin() + band.z * 23f32.to_radians().cos(),
    );
    assert_eq!(map.pdf(turned), 0.0);
    let black = EnvMap::new(RgbImage::new(4, 2), 1.0, 0.0).unwrap();
    assert!(!black.emits() && black.sample(Vec2::splat(0.5)).is_none());
    assert_eq!(black.pdf(Vec3::X), 0.0);
}

#[test]
fn importance_samples_integrate_the_map() {
    // E[L / pdf] = ∫ L dω = 4π · mean, from stratified samples.
    let map = uneven(0.0);
    let n = 512;
    let mut sum = [0.0f64; 3];
    for i in 0..n * n {
        let u = Vec2::new(
            ((i % n) as f32 + 0.5) / n as f32,
            ((i / n) as f32 + 0.5) / n as f32,
        );
        let s = map.sample(u).unwrap();
        for (c, total) in sum.iter_mut().enumerate() {
            *total += (s.li[c] / s.pdf) as f64;
        }
    }
    for (c, total) in sum.iter().enumerate() {
        let got = total / (n * n) as f64;
        let want = 4.0 * std::f64::consts::PI * map.mean()[c] as f64;
        assert!(
            (got / want - 1.0).abs() < 2e-3,
            "channel {c}: {got} vs {want}"
        );
    }
    // A constant map's mean is its value.
    let flat = EnvMap::new(RgbImage::from_fn(6, 3, |_, _| [0.5; 3]), 1.0, 0.0).unwrap();
    assert!((flat.mean() - Rgb::splat(0.5)).abs().max_element() < 1e-6);
}
