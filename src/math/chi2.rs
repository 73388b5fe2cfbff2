//! Chi-square sampling tests, shared by the material and light tests (compiled under
//! `cfg(test)` only): a deterministic test stream, quadrature over the sphere, and Pearson's
//! chi-square goodness-of-fit test of a sampler against the density it claims, in the spirit
//! of pbrt-v4's `bsdfs_test.cpp` and Mitsuba 3's `chi2.py`.
use crate::math::frame::Frame;
use glam::{Vec2, Vec3};
use rand::Rng;
use std::f64::consts::PI;

/// A deterministic test stream: rand_pcg's PCG32 (O'Neill 2014, XSH-RR) with the draws the
/// tests take.
pub struct Pcg32(rand_pcg::Pcg32);

impl Pcg32 {
    /// The stream of `seed` on PCG stream `stream`, as O'Neill's `pcg32_srandom(seed, stream)`.
    pub fn new(seed: u64, stream: u64) -> Self {
        Pcg32(rand_pcg::Pcg32::new(seed, stream))
    }

    /// Uniform in `[0, 1)` with 24 bits.
    pub fn next_f32(&mut self) -> f32 {
        (self.0.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
    }

    /// Two uniforms in `[0, 1)`.
    pub fn next_vec2(&mut self) -> Vec2 {
        Vec2::new(self.next_f32(), self.next_f32())
    }

    /// Uniform unit vector.
    pub fn next_dir(&mut self) -> Vec3 {
        crate::math::sampling::uniform_sphere(self.next_vec2()).normalize()
    }
}

/// Four-point Gauss–Legendre nodes and weights on `[-1, 1]`.
const GL4: [(f64, f64); 4] = [
    (-0.861_136_311_594_052_6, 0.347_854_845_137_453_8),
    (-0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.861_136_311_594_052_6, 0.347_854_845_137_453_8),
];

/// Composite four-point Gauss–Legendre rule over `[a, b]` with `sub` panels.
fn gauss(a: f64, b: f64, sub: usize, mut f: impl FnMut(f64) -> f64) -> f64 {
    let h = (b - a) / sub as f64;
    let mut sum = 0.0;
    for k in 0..sub {
        let mid = a + (k as f64 + 0.5) * h;
        for &(x, w) in &GL4 {
            sum += w * f(mid + 0.5 * h * x);
        }
    }
    0.5 * h * sum
}

fn spherical(theta: f64, phi: f64) -> Vec3 {
    let (st, ct) = theta.sin_cos();
    Vec3::new((st * phi.cos()) as f32, (st * phi.sin()) as f32, ct as f32)
}

/// How the sphere is cut into `n_a × n_b` equal cells of a parametrisation `(a, b) ∈ [0,1)²`.
#[derive(Clone, Copy, Debug)]
pub enum Binning {
    /// `a = (cos θ + 1)/2`, `b = (φ + π)/2π` in the shading frame: equal-area cells.
    CosTheta,
    /// Around `frame.n` (e.g. the mirror direction of a glossy lobe): `a = sqrt(θ'/π)`,
    /// `b = φ'/2π`, so cells shrink towards the lobe's centre.
    Lobe(Frame),
}

impl Binning {
    /// The cell coordinates of a direction, in `[0, 1]²`.
    pub fn coords(&self, w: Vec3) -> (f64, f64) {
        match self {
            Binning::CosTheta => {
                let a = (w.z as f64).clamp(-1.0, 1.0) * 0.5 + 0.5;
                let b = ((w.y as f64).atan2(w.x as f64) + PI) / (2.0 * PI);
                (a, b)
            }
            Binning::Lobe(frame) => {
                let l = frame.to_local(w);
                let theta = (l.z as f64).clamp(-1.0, 1.0).acos();
                let phi = (l.y as f64).atan2(l.x as f64).rem_euclid(2.0 * PI);
                ((theta / PI).sqrt(), phi / (2.0 * PI))
            }
        }
    }

    /// `∫ f dω` over the cell `[a0, a1] × [b0, b1]`, by composite Gauss–Legendre with
    /// `sub` panels per axis. Cosine cells are integrated in `θ` (with `sin θ`), which
    /// resolves peaks at the pole far better than a rule in `cos θ`.
    pub fn cell_integral(
        &self,
        (a0, a1): (f64, f64),
        (b0, b1): (f64, f64),
        sub: usize,
        f: &mut dyn FnMut(Vec3) -> f64,
    ) -> f64 {
        match self {
            Binning::CosTheta => {
                let (t0, t1) = ((2.0 * a1 - 1.0).acos(), (2.0 * a0 - 1.0).acos());
                let (p0, p1) = (2.0 * PI * b0 - PI, 2.0 * PI * b1 - PI);
                gauss(t0, t1, sub, |t| {
                    let s = t.sin();
                    s * gauss(p0, p1, sub, |p| f(spherical(t, p)))
                })
            }
            Binning::Lobe(frame) => {
                let (p0, p1) = (2.0 * PI * b0, 2.0 * PI * b1);
                gauss(a0, a1, sub, |a| {
                    let theta = PI * a * a;
                    let jac = theta.sin() * 2.0 * PI * a;
                    jac * gauss(p0, p1, sub, |p| {
                        f(frame.to_world(spherical(theta, p)).normalize())
                    })
                })
            }
        }
    }
}

/// `∫ f dω` over the sphere as the sum of the integrals over `n_a × n_b` cells of
/// `binning` (the same quadrature that gives the chi-square expected counts). With
/// [`Binning::CosTheta`] the horizon is a cell edge, so functions that vanish below it
/// are integrated without a discontinuity inside any cell.
pub fn integrate_cells(
    binning: Binning,
    (n_a, n_b): (usize, usize),
    sub: usize,
    f: &mut dyn FnMut(Vec3) -> f64,
) -> f64 {
    let mut total = 0.0;
    for i in 0..n_a {
        for j in 0..n_b {
            let a = (i as f64 / n_a as f64, (i + 1) as f64 / n_a as f64);
            let b = (j as f64 / n_b as f64, (j + 1) as f64 / n_b as f64);
            total += binning.cell_integral(a, b, sub, f);
        }
    }
    total
}

/// `∫ f dω` over the upper hemisphere with `θ = (π/2) t²` (dense at the pole, where
/// microfacet distributions peak) and `(4 sub)²` Gauss–Legendre nodes.
pub fn integrate_hemisphere(sub: usize, mut f: impl FnMut(Vec3) -> f64) -> f64 {
    let h = 0.5 * PI;
    gauss(0.0, 1.0, sub, |t| {
        let theta = h * t * t;
        let jac = theta.sin() * 2.0 * h * t;
        jac * gauss(0.0, 2.0 * PI, sub, |p| f(spherical(theta, p)))
    })
}

/// `ln Γ(x)` for `x > 0` (Lanczos, g = 7, n = 9; relative error ~1e-15).
pub fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection formula.
        return (PI / (PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let t = x + 7.5;
    let mut s = C[0];
    for (i, &c) in C.iter().enumerate().skip(1) {
        s += c / (x + i as f64);
    }
    0.5 * (2.0 * PI).ln() + (x + 0.5) * t.ln() - t + s.ln()
}

/// Regularised lower incomplete gamma `P(a, x)` (series for `x < a + 1`, Lentz's
/// continued fraction otherwise; Numerical Recipes §6.2).
pub fn gamma_p(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let gln = ln_gamma(a);
    if x < a + 1.0 {
        let (mut ap, mut sum) = (a, 1.0 / a);
        let mut del = sum;
        for _ in 0..10_000 {
            ap += 1.0;
            del *= x / ap;
            sum += del;
            if del.abs() < sum.abs() * 1e-15 {
                break;
            }
        }
        (sum.ln() - x + a * x.ln() - gln).exp().min(1.0)
    } else {
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..10_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-15 {
                break;
            }
        }
        1.0 - (-x + a * x.ln() - gln).exp() * h
    }
}

/// CDF of the chi-square distribution with `dof` degrees of freedom.
pub fn chi2_cdf(x: f64, dof: usize) -> f64 {
    gamma_p(0.5 * dof as f64, 0.5 * x)
}

/// The `q`-quantile of chi-square with `dof` degrees of freedom (bisection on the CDF).
pub fn chi2_quantile(q: f64, dof: usize) -> f64 {
    let (mut lo, mut hi) = (0.0, 10.0 * dof as f64 + 100.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if chi2_cdf(mid, dof) < q {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The outcome of [`chi2_test`].
#[derive(Clone, Debug)]
pub struct Chi2 {
    /// Pearson's statistic over the (merged) cells.
    pub stat: f64,
    /// Degrees of freedom: cells kept after merging, minus one.
    pub dof: usize,
    /// `P(X >= stat)` for `X ~ χ²(dof)`.
    pub p_value: f64,
    /// Samples that fell in a cell whose expected count is exactly zero (counted for
    /// [`Binning::CosTheta`] only, whose cells never straddle the horizon). With
    /// [`Binning::Lobe`] a sliver of a cell cut by the horizon can hold samples while all
    /// of its quadrature nodes lie below it; such zero cells are pooled instead (real
    /// below-horizon samples are caught by the cosine binning of the same samples).
    pub impossible: u64,
    /// Sum of expected counts (`n_total ∫ pdf`), to compare with the observed total.
    pub expected_total: f64,
    pub observed_total: u64,
}

impl Chi2 {
    /// Passes when no sample is impossible and the p-value is not below `alpha`.
    pub fn passes(&self, alpha: f64) -> bool {
        self.impossible == 0 && self.p_value >= alpha
    }

    /// Prints the outcome under `name`, with the statistic above which `alpha` rejects, and
    /// asserts that it [passes](Chi2::passes) at `alpha`.
    #[track_caller]
    pub fn assert_passes(&self, name: &str, alpha: f64) {
        println!(
            "{name}: stat {:.1} dof {} p {:.3} (reject above {:.1}); expected {:.0} observed {}",
            self.stat,
            self.dof,
            self.p_value,
            chi2_quantile(1.0 - alpha, self.dof),
            self.expected_total,
            self.observed_total
        );
        assert!(self.passes(alpha), "{name}: {self:?}");
    }
}

/// Minimum expected count of a cell; smaller cells are merged (pbrt-v4's `minExpFrequency`).
pub const MIN_EXPECTED: f64 = 5.0;

/// Pearson's chi-square test of `samples` (directions returned by a sampler that was
/// called `n_total` times; failed calls are simply absent) against `pdf`. Expected
/// counts are `n_total ∫_cell pdf dω`; cells with expected counts below
/// [`MIN_EXPECTED`] are pooled, smallest first, as in pbrt-v4's `Chi2Test`.
pub fn chi2_test(
    binning: Binning,
    (n_a, n_b): (usize, usize),
    samples: &[Vec3],
    n_total: usize,
    pdf: &mut dyn FnMut(Vec3) -> f64,
    sub: usize,
) -> Chi2 {
    let mut observed = vec![0u64; n_a * n_b];
    for &w in samples {
        let (a, b) = binning.coords(w);
        let i = ((a * n_a as f64) as usize).min(n_a - 1);
        let j = ((b * n_b as f64) as usize).min(n_b - 1);
        observed[i * n_b + j] += 1;
    }
    let mut expected = vec![0.0f64; n_a * n_b];
    // Cell (i, j) covers a ∈ [i, i+1]/n_a, b ∈ [j, j+1]/n_b.
    for i in 0..n_a {
        for j in 0..n_b {
            let a = (i as f64 / n_a as f64, (i + 1) as f64 / n_a as f64);
            let b = (j as f64 / n_b as f64, (j + 1) as f64 / n_b as f64);
            expected[i * n_b + j] = n_total as f64 * binning.cell_integral(a, b, sub, pdf);
        }
    }
    let mut order: Vec<usize> = (0..expected.len()).collect();
    order.sort_by(|&x, &y| expected[x].total_cmp(&expected[y]));
    let (mut stat, mut cells, mut impossible) = (0.0, 0usize, 0u64);
    let (mut pooled_exp, mut pooled_obs) = (0.0f64, 0.0f64);
    for &k in &order {
        let (e, o) = (expected[k], observed[k] as f64);
        if e <= 0.0 && matches!(binning, Binning::CosTheta) {
            impossible += observed[k];
        } else if e < MIN_EXPECTED || (pooled_exp > 0.0 && pooled_exp < MIN_EXPECTED) {
            pooled_exp += e;
            pooled_obs += o;
        } else {
            stat += (o - e) * (o - e) / e;
            cells += 1;
        }
    }
    if pooled_exp > 0.0 {
        stat += (pooled_obs - pooled_exp) * (pooled_obs - pooled_exp) / pooled_exp;
        cells += 1;
    }
    let dof = cells.saturating_sub(1).max(1);
    Chi2 {
        stat,
        dof,
        p_value: 1.0 - chi2_cdf(stat, dof),
        impossible,
        expected_total: expected.iter().sum(),
        observed_total: samples.len() as u64,
    }
}

/// Šidák-corrected per-test significance so that `tests` tests together have level `alpha`.
pub fn sidak(alpha: f64, tests: usize) -> f64 {
    1.0 - (1.0 - alpha).powf(1.0 / tests as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chi2_distribution_matches_tables() {
        // dof = 2 is exponential: CDF = 1 − exp(−x/2).
        for x in [0.1, 1.0, 5.0, 20.0] {
            assert!((chi2_cdf(x, 2) - (1.0 - (-x / 2.0f64).exp())).abs() < 1e-12);
        }
        // 0.99 quantiles from standard tables (Abramowitz & Stegun 26.8).
        for (dof, q99) in [(1, 6.634_897), (10, 23.209_251), (100, 135.806_723)] {
            let q = chi2_quantile(0.99, dof);
            assert!((q - q99).abs() < 1e-4, "dof {dof}: {q}");
        }
        assert!((ln_gamma(5.0) - 24.0f64.ln()).abs() < 1e-12);
        assert!((ln_gamma(0.5) - PI.sqrt().ln()).abs() < 1e-12);
    }

    #[test]
    fn sphere_quadrature_is_accurate() {
        let f = Frame::from_normal(Vec3::new(0.3, -0.2, 0.9).normalize());
        let area = integrate_cells(Binning::Lobe(f), (1, 1), 16, &mut |_| 1.0);
        assert!((area - 4.0 * PI).abs() < 1e-6, "{area}");
        let proj = integrate_cells(Binning::Lobe(f), (4, 4), 16, &mut |w| w.z.max(0.0) as f64);
        assert!((proj - PI).abs() < 1e-3, "{proj}");
        let proj = integrate_cells(Binning::CosTheta, (4, 4), 4, &mut |w| w.z.max(0.0) as f64);
        assert!((proj - PI).abs() < 1e-7, "{proj}");
        let half = integrate_hemisphere(8, |w| (w.z * w.z) as f64);
        assert!((half - 2.0 * PI / 3.0).abs() < 1e-6, "{half}");
        let mut total = 0.0;
        for i in 0..4 {
            for j in 0..8 {
                let a = (i as f64 / 4.0, (i + 1) as f64 / 4.0);
                let b = (j as f64 / 8.0, (j + 1) as f64 / 8.0);
                total += Binning::CosTheta.cell_integral(a, b, 4, &mut |_| 1.0);
            }
        }
        assert!((total - 4.0 * PI).abs() < 1e-6, "{total}");
    }

    #[test]
    fn pcg_is_deterministic_and_uniform() {
        // The first words of O'Neill's pcg32-demo (`pcg32_srandom(42, 54)`).
        let mut r = Pcg32::new(42, 54);
        let words: Vec<u32> = (0..3).map(|_| r.0.next_u32()).collect();
        assert_eq!(words, [0xa15c_02b7, 0x7b47_f409, 0xba1d_3330]);
        let (mut a, mut b) = (Pcg32::new(42, 54), Pcg32::new(42, 54));
        let mut mean = 0.0f64;
        for _ in 0..100_000 {
            let x = a.next_f32();
            assert_eq!(x, b.next_f32());
            assert!((0.0..1.0).contains(&x));
            mean += x as f64;
        }
        assert!((mean / 1e5 - 0.5).abs() < 5e-3);
    }
}
