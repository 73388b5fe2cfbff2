//! `distray converge`: a convergence study of a scene, error against run time, as CSV and
//! optionally an SVG plot.
use super::args::{SettingsArgs, ThreadsArg};
use crate::render::Settings;
use crate::scene::{Camera, load_scene};
use crate::study::convergence::{ConvergenceRow, Study, log_log_slope, means, study};
use crate::study::plot::write_convergence_svg;
use anyhow::{Context, Result, bail};
use std::path::PathBuf;

/// The seed offset of a `--reference-spp` render: far from the study's own seeds.
pub const REFERENCE_SEED_OFFSET: u64 = 1_000_003;

#[derive(clap::Args, Debug)]
pub struct ConvergeArgs {
    /// Scene file (TOML).
    pub scene: PathBuf,
    /// Camera file, relative to the working directory.
    #[arg(long)]
    pub camera: Option<PathBuf>,
    /// The reference image (same size as the renders).
    #[arg(
        long,
        conflicts_with_all = ["reference_spp", "analytic"],
        required_unless_present_any = ["reference_spp", "analytic"]
    )]
    pub reference: Option<PathBuf>,
    /// Render the reference first, at this many samples per pixel, with seed + 1000003.
    #[arg(long, conflicts_with = "analytic")]
    pub reference_spp: Option<u32>,
    /// The reference is the scene's closed form (scenes with an `[analytic]` table, as in
    /// scenes/analytic/).
    #[arg(long)]
    pub analytic: bool,
    /// Sample counts, comma-separated: 1,2,4,8.
    #[arg(long, value_delimiter = ',', required = true)]
    pub spp: Vec<u32>,
    /// Renders per sample count, with seeds seed, seed + 1, ...
    #[arg(long, default_value_t = 1)]
    pub repeats: u32,
    /// Render each image in progressive passes (4, 8, 16, ... samples), as `--target-error`
    /// and `--time-limit` renders are, so that the estimate is the one they stop on.
    #[arg(long)]
    pub progressive: bool,
    #[command(flatten)]
    pub settings: SettingsArgs,
    #[command(flatten)]
    pub threads: ThreadsArg,
    /// The CSV, one row per render: spp,seconds,rmse,rel_mse,est_rel_mse,integrator,seed and,
    /// for the second of each pair of repeats, pair_rel_mse (half the relMSE between the two).
    #[arg(short, long)]
    pub output: PathBuf,
    /// An SVG plot of relMSE against seconds on log-log axes.
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

pub fn run(a: ConvergeArgs) -> Result<()> {
    if a.spp.is_empty() || a.spp.contains(&0) {
        bail!("--spp needs sample counts of at least 1, e.g. 1,2,4,8");
    }
    if a.repeats == 0 {
        bail!("--repeats must be at least 1");
    }
    let threads = a.threads.or_all_cores()?;
    let loaded = load_scene(&a.scene, a.camera.as_deref())?;
    loaded.print_warnings();
    let mut s = Settings::from_scene(&loaded.defaults);
    a.settings.apply(&mut s);
    s.validate().map_err(anyhow::Error::msg)?;
    let camera = Camera::new(&loaded.camera, s.width, s.height)
        .map_err(|m| anyhow::anyhow!("{}: {m}", loaded.camera_path.display()))?;
    let reference = match (&a.reference, a.reference_spp) {
        _ if a.analytic => {
            let case = loaded.analytic.ok_or_else(|| {
                anyhow::anyhow!(
                    "{}: --analytic needs a scene with an [analytic] table (see scenes/analytic/)",
                    a.scene.display()
                )
            })?;
            crate::study::analytic::exact_image(&loaded.scene, case, &camera, &s)
                .map_err(|m| anyhow::anyhow!("{}: {m}", a.scene.display()))?
        }
        (Some(path), _) => super::job::read_reference(path, &s, "the renders are")?,
        (None, Some(spp)) => {
            let mut rs = s;
            rs.spp = spp;
            rs.seed = s.seed.wrapping_add(REFERENCE_SEED_OFFSET);
            rs.validate().map_err(anyhow::Error::msg)?;
            eprintln!("distray: rendering the reference at {spp} spp");
            let (film, _) = crate::dist::render_local_workers(
                &loaded.scene,
                &camera,
                &rs,
                &[threads],
                &crate::dist::ServeOptions::quiet(),
            )?;
            film.image(spp)?
        }
        (None, None) => bail!("give --reference, --reference-spp or --analytic"),
    };
    let mut csv = String::from(ConvergenceRow::CSV_HEADER);
    csv.push('\n');
    let rows = study(
        &loaded.scene,
        &camera,
        &s,
        &Study {
            spps: a.spp.clone(),
            repeats: a.repeats,
            threads,
            progressive: a.progressive,
        },
        &reference,
        &mut |r| {
            eprintln!(
                "distray: {} spp (seed {}): {:.3} s, relMSE {:.3e}, est. {:.3e}",
                r.spp, r.seed, r.seconds, r.rel_mse, r.est_rel_mse
            );
        },
    )
    .map_err(anyhow::Error::msg)?;
    for r in &rows {
        csv += &r.csv();
        csv.push('\n');
    }
    std::fs::write(&a.output, csv)
        .with_context(|| format!("{}: cannot write the CSV", a.output.display()))?;
    let m = means(&rows);
    let slope = log_log_slope(&m.iter().map(|x| (x.seconds, x.rel_mse)).collect::<Vec<_>>());
    if let Some(k) = slope {
        eprintln!("distray: fitted slope of log relMSE against log seconds: {k:.3} (ideal -1)");
    }
    if let Some(p) = &a.plot {
        let title = format!(
            "{} ({}, {}x{}){}",
            a.scene
                .file_stem()
                .map_or_else(String::new, |f| f.to_string_lossy().into_owned()),
            s.integrator.name(),
            s.width,
            s.height,
            slope.map_or_else(String::new, |k| format!(": slope {k:.2}"))
        );
        write_convergence_svg(p, &title, &m).map_err(anyhow::Error::msg)?;
    }
    Ok(())
}
