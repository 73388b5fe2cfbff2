//! Convergence studies: the same frame at growing sample counts, each render's true and
//! estimated error against its wall time. The integrators and transports know nothing of
//! it: it only runs plain renders and compares their images.
use super::reference::{against_reference, pair_rel_mse};
use crate::dist::passes::StopRule;
use crate::dist::{ServeOptions, render_local_workers};
use crate::image::RgbImage;
use crate::render::Settings;
use crate::scene::{Camera, Scene};

/// One render of a study.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ConvergenceRow {
    pub spp: u32,
    /// Render seconds (loading excluded).
    pub seconds: f64,
    pub rmse: f64,
    pub rel_mse: f64,
    pub est_rel_mse: f64,
    pub integrator: String,
    pub seed: u64,
    /// For the second render of each pair of repeats: [`pair_rel_mse`] of the two, the true
    /// noise without the reference's own.
    pub pair_rel_mse: Option<f64>,
}

impl ConvergenceRow {
    pub const CSV_HEADER: &'static str =
        "spp,seconds,rmse,rel_mse,est_rel_mse,integrator,seed,pair_rel_mse";

    pub fn csv(&self) -> String {
        format!(
            "{},{:.6},{:.9e},{:.9e},{:.9e},{},{},{}",
            self.spp,
            self.seconds,
            self.rmse,
            self.rel_mse,
            self.est_rel_mse,
            self.integrator,
            self.seed,
            self.pair_rel_mse
                .map(|e| format!("{e:.9e}"))
                .unwrap_or_default()
        )
    }
}

/// What a study renders: every sample count of `spps`, `repeats` times each with seeds
/// `settings.seed`, `settings.seed + 1`, ..., on `threads` threads, in one pass or in
/// progressive passes.
#[derive(Clone, Debug)]
pub struct Study {
    pub spps: Vec<u32>,
    pub repeats: u32,
    pub threads: usize,
    /// Each image in progressive passes, run to its last sample.
    pub progressive: bool,
}

/// One sample count's averages over its repeats.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SppMean {
    pub spp: u32,
    pub seconds: f64,
    pub rel_mse: f64,
    pub est_rel_mse: f64,
}

/// Runs `study` on `scene` and measures each image against `reference`. `each` sees every
/// row as it is made.
///
/// # Errors
/// A render that fails, or a reference of another size.
pub fn study(
    scene: &Scene,
    camera: &Camera,
    settings: &Settings,
    study: &Study,
    reference: &RgbImage,
    each: &mut dyn FnMut(&ConvergenceRow),
) -> Result<Vec<ConvergenceRow>, String> {
    let threads = study.threads;
    let mut rows = Vec::with_capacity(study.spps.len() * study.repeats as usize);
    for &spp in &study.spps {
        let mut previous: Option<RgbImage> = None;
        for r in 0..study.repeats.max(1) {
            let mut s = *settings;
            s.spp = spp;
            s.seed = settings.seed.wrapping_add(r as u64);
            let mut opts = ServeOptions::quiet();
            if study.progressive {
                // Passes to the last sample: a time limit that never comes.
                opts.stop = StopRule {
                    target_error: None,
                    time_limit: Some(f64::INFINITY),
                };
            }
            let (film, report) = render_local_workers(scene, camera, &s, &[threads], &opts)
                .map_err(|e| e.to_string())?;
            let image = film.image(spp).map_err(|e| e.to_string())?;
            let error = against_reference(&image, reference)?;
            let pair_rel_mse = match previous.take() {
                Some(first) => Some(pair_rel_mse(&first, &image, reference)?),
                None => {
                    previous = Some(image);
                    None
                }
            };
            let row = ConvergenceRow {
                spp,
                seconds: report.seconds,
                rmse: error.rmse,
                rel_mse: error.rel_mse,
                est_rel_mse: report.est_rel_mse,
                integrator: s.integrator.name().to_string(),
                seed: s.seed,
                pair_rel_mse,
            };
            each(&row);
            rows.push(row);
        }
    }
    Ok(rows)
}

/// Per sample count, the mean seconds, relMSE and estimated relMSE over the repeats, in the
/// order of first appearance.
pub fn means(rows: &[ConvergenceRow]) -> Vec<SppMean> {
    let mut out: Vec<(u32, f64, f64, f64, u32)> = Vec::new();
    for r in rows {
        match out.iter_mut().find(|m| m.0 == r.spp) {
            Some(m) => {
                m.1 += r.seconds;
                m.2 += r.rel_mse;
                m.3 += r.est_rel_mse;
                m.4 += 1;
            }
            None => out.push((r.spp, r.seconds, r.rel_mse, r.est_rel_mse, 1)),
        }
    }
    out.into_iter()
        .map(|(spp, t, e, est, n)| {
            let n = n as f64;
            SppMean {
                spp,
                seconds: t / n,
                rel_mse: e / n,
                est_rel_mse: est / n,
            }
        })
        .collect()
}

/// The least-squares slope of log y against log x (points with a non-positive coordinate
/// left out); `None` with fewer than two points.
pub fn log_log_slope(points: &[(f64, f64)]) -> Option<f64> {
    let p: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0)
        .map(|&(x, y)| (libm::log(x), libm::log(y)))
        .collect();
    if p.len() < 2 {
        return None;
    }
    let n = p.len() as f64;
    let (mx, my) = (
        p.iter().map(|q| q.0).sum::<f64>() / n,
        p.iter().map(|q| q.1).sum::<f64>() / n,
    );
    let sxx: f64 = p.iter().map(|q| (q.0 - mx) * (q.0 - mx)).sum();
    let sxy: f64 = p.iter().map(|q| (q.0 - mx) * (q.1 - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slope_of_a_power_law() {
        let pts: Vec<(f64, f64)> = [1.0, 2.0, 4.0, 8.0]
            .iter()
            .map(|&x: &f64| (x, 3.0 * x.powf(-1.0)))
            .collect();
        assert!((log_log_slope(&pts).unwrap() + 1.0).abs() < 1e-12);
        assert_eq!(log_log_slope(&pts[..1]), None);
        assert_eq!(log_log_slope(&[(1.0, 1.0), (1.0, 2.0)]), None);
    }

    #[test]
    fn means_average_the_repeats_in_order() {
        let row = |spp, seconds, rel_mse| ConvergenceRow {
            spp,
            seconds,
            rmse: 0.0,
            rel_mse,
            est_rel_mse: rel_mse,
            integrator: "path".into(),
            seed: 0,
            pair_rel_mse: None,
        };
        let m = means(&[row(4, 1.0, 0.2), row(4, 3.0, 0.4), row(2, 1.0, 1.0)]);
        assert_eq!(m.len(), 2);
        assert_eq!(m[0].spp, 4);
        assert!((m[0].seconds - 2.0).abs() < 1e-12 && (m[0].rel_mse - 0.3).abs() < 1e-12);
        assert_eq!(m[1].spp, 2);
    }
}
