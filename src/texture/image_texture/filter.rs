//! Bilinear filtering of an [`ImageTexture`]: the four texels around a lookup, with
//! [`Wrap`] deciding what lies beyond the edges.
use super::{ImageTexture, Wrap};
use glam::{Vec2, Vec3};

impl ImageTexture {
    /// Bilinearly filtered linear RGB at `uv`.
    ///
    /// `u = 0` is the left edge and `v = 0` the *bottom* edge of the image (v points up, as in
    /// OBJ and PLY), so the row coordinate is `(1 - v) · height`; texel centres are at
    /// `(i + 0.5) / width` and `(j + 0.5) / height`. `wrap` decides what lies beyond the
    /// edges; [`Wrap::Repeat`] handles negative and huge coordinates too.
    ///
    /// If u or v is NaN or infinite the result is the first texel (top-left corner of the
    /// image): a value the texture really holds, so a normal map still yields a valid
    /// normal. The call never panics.
    pub fn sample(&self, uv: Vec2, wrap: Wrap) -> Vec3 {
        let mut sum = Vec3::ZERO;
        for (index, weight) in self.footprint(uv, wrap) {
            sum += weight * Vec3::from_array(self.texels[index]);
        }
        sum
    }

    /// Bilinearly filtered first channel (red) at `uv`, for height maps; it is the gray level
    /// for a grayscale file. Coordinates, wrapping and non-finite `uv` are as for
    /// [`ImageTexture::sample`].
    pub fn sample_scalar(&self, uv: Vec2, wrap: Wrap) -> f32 {
        self.footprint(uv, wrap)
            .iter()
            .map(|&(index, weight)| weight * self.texels[index][0])
            .sum()
    }

    /// The four texel indices and bilinear weights (summing to 1) for a lookup at `uv`.
    fn footprint(&self, uv: Vec2, wrap: Wrap) -> [(usize, f32); 4] {
        if !uv.is_finite() {
            return [(0, 1.0), (0, 0.0), (0, 0.0), (0, 0.0)];
        }
        let (x0, x1, fx) = axis(uv.x, self.width, wrap);
        let (y0, y1, fy) = axis(1.0 - uv.y, self.height, wrap);
        let w = self.width as usize;
        [
            (y0 * w + x0, (1.0 - fx) * (1.0 - fy)),
            (y0 * w + x1, fx * (1.0 - fy)),
            (y1 * w + x0, (1.0 - fx) * fy),
            (y1 * w + x1, fx * fy),
        ]
    }
}

/// Along one axis of `size` texels, for the finite coordinate `t` (0 and 1 the edges): the
/// two neighbouring texel indices and the weight of the second.
fn axis(t: f32, size: u32, wrap: Wrap) -> (usize, usize, f32) {
    let n = f64::from(size);
    let last = i64::from(size) - 1;
    match wrap {
        Wrap::Repeat => {
            // The fraction first, so huge coordinates keep their precision. In f64, `fract`
            // of a tiny negative t stays below 1.
            let t = f64::from(t);
            let x = (t - t.floor()) * n - 0.5; // in [-0.5, n - 0.5]
            let x0 = x.floor();
            let f = (x - x0) as f32;
            let i0 = (x0 as i64).rem_euclid(i64::from(size));
            let i1 = (i0 + 1).rem_euclid(i64::from(size));
            (i0 as usize, i1 as usize, f)
        }
        Wrap::Clamp => {
            let x = (f64::from(t) * n - 0.5).clamp(0.0, last as f64);
            let x0 = x.floor();
            let i0 = x0 as i64;
            let i1 = (i0 + 1).min(last);
            (i0 as usize, i1 as usize, (x - x0) as f32)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_files::{A, B, C, D, TempDir, assert_close, lin, quad_texture};
    use super::*;

    #[test]
    fn texel_centres_are_exact_and_v_points_up() {
        let dir = TempDir::new("centres");
        let t = quad_texture(&dir);
        assert_eq!((t.width(), t.height()), (2, 2));
        // Row 0 of the file is the top: v = 0.75 (upper half) is A B, v = 0.25 is C D.
        for wrap in [Wrap::Repeat, Wrap::Clamp] {
            assert_close(t.sample(Vec2::new(0.25, 0.75), wrap), lin(A));
            assert_close(t.sample(Vec2::new(0.75, 0.75), wrap), lin(B));
            assert_close(t.sample(Vec2::new(0.25, 0.25), wrap), lin(C));
            assert_close(t.sample(Vec2::new(0.75, 0.25), wrap), lin(D));
        }
        // v = 0 is the bottom row (with clamp, exactly C D).
        assert_close(t.sample(Vec2::new(0.25, 0.0), Wrap::Clamp), lin(C));
        assert_close(t.sample(Vec2::new(0.75, 0.0), Wrap::Clamp), lin(D));
        assert_close(t.sample(Vec2::new(0.25, 1.0), Wrap::Clamp), lin(A));
        assert_eq!(t.texel(0, 1), Some(lin(C)));
        assert_eq!(t.texel(2, 0), None);
    }

    #[test]
    fn bilinear_mix_between_centres() {
        let dir = TempDir::new("bilinear");
        let t = quad_texture(&dir);
        let (a, b, c, d) = (lin(A), lin(B), lin(C), lin(D));
        for wrap in [Wrap::Repeat, Wrap::Clamp] {
            assert_close(t.sample(Vec2::new(0.5, 0.5), wrap), (a + b + c + d) / 4.0);
            assert_close(t.sample(Vec2::new(0.5, 0.25), wrap), (c + d) / 2.0);
            assert_close(t.sample(Vec2::new(0.25, 0.5), wrap), (a + c) / 2.0);
            // A quarter of the way from C's centre to D's.
            assert_close(t.sample(Vec2::new(0.375, 0.25), wrap), 0.75 * c + 0.25 * d);
        }
        // sample_scalar is the first channel.
        let s = t.sample_scalar(Vec2::new(0.5, 0.5), Wrap::Clamp);
        assert!((s - (a.x + b.x + c.x + d.x) / 4.0).abs() < 1e-6);
        assert!((t.sample_scalar(Vec2::new(0.25, 0.25), Wrap::Clamp)).abs() < 1e-6);
    }

    #[test]
    fn repeat_and_clamp_outside_the_unit_square() {
        let dir = TempDir::new("wrap");
        let t = quad_texture(&dir);
        let (c, d) = (lin(C), lin(D));
        // u = -0.25 repeats to 0.75 (D's column); clamped it is the left edge (C).
        assert_close(t.sample(Vec2::new(-0.25, 0.25), Wrap::Repeat), d);
        assert_close(t.sample(Vec2::new(-0.25, 0.25), Wrap::Clamp), c);
        // u = 1.25 repeats to 0.25 (C); clamped it is the right edge (D).
        assert_close(t.sample(Vec2::new(1.25, 0.25), Wrap::Repeat), c);
        assert_close(t.sample(Vec2::new(1.25, 0.25), Wrap::Clamp), d);
        // At u = 0 repeat blends across the seam; clamp does not.
        assert_close(t.sample(Vec2::new(0.0, 0.25), Wrap::Repeat), (c + d) / 2.0);
        assert_close(t.sample(Vec2::new(0.0, 0.25), Wrap::Clamp), c);
        // v wraps too: v = -0.75 is v = 0.25.
        assert_close(t.sample(Vec2::new(0.25, -0.75), Wrap::Repeat), c);
        assert_close(t.sample(Vec2::new(0.25, 5.25), Wrap::Repeat), c);
        // Huge and tiny coordinates stay in range.
        for u in [1e30, -1e30, 1e7 + 0.25, -1e-9, 1e-9, f32::MAX, f32::MIN] {
            for wrap in [Wrap::Repeat, Wrap::Clamp] {
                let s = t.sample(Vec2::new(u, u), wrap);
                assert!(s.is_finite() && s.min_element() >= 0.0 && s.max_element() <= 1.0);
            }
        }
    }

    #[test]
    fn non_finite_uv_returns_the_first_texel() {
        let dir = TempDir::new("nonfinite");
        let t = quad_texture(&dir);
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            for uv in [Vec2::new(bad, 0.5), Vec2::new(0.5, bad), Vec2::splat(bad)] {
                for wrap in [Wrap::Repeat, Wrap::Clamp] {
                    assert_eq!(t.sample(uv, wrap), lin(A));
                    assert_eq!(t.sample_scalar(uv, wrap), lin(A).x);
                }
            }
        }
    }
}
