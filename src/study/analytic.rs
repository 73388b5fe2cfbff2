//! Closed-form images of the analytic scenes (`scenes/analytic/`, `[analytic] case = ...`),
//! the exact references of `distray converge --analytic` and of `tests/it/analytic_scenes.rs`.
//!
//! Each pixel is the box-filtered radiance: the closed form is evaluated where the camera ray
//! through each of 32×32 stratified points of the pixel meets the scene, and averaged. The
//! cases, each checked against the scene before anything is computed:
//! - `furnace`: convex diffuse objects under a constant environment L and no other light.
//!   Every ray leaving a convex object escapes, so its radiance is ρ·L (path tracing at
//!   max_depth ≥ 2; Whitted does not light diffuse surfaces from the environment).
//! - `point_over_plane`: diffuse surfaces under point lights with nothing in between:
//!   L = ρ/π · Σ I cos θ / r².
//! - `sphere_light`: diffuse receivers under spherical emitters, each wholly above the
//!   receiver's horizon, where a uniform sphere gives the irradiance of a point of intensity
//!   πR²L at its centre: E = πL R² cos θ / d², so L = ρ L R² cos θ / d². Emitters must be
//!   black (albedo 0), so light does not bounce back off them.
//! - `interior_sphere` (pbrt-v4's test): inside a diffuse sphere of reflectance ρ and radius
//!   R, a point light of intensity I at the centre gives E = I / R² everywhere, and every
//!   bounce spreads uniformly again, so L = ρE/π · (1 + ρ + ρ² + …). With ρ = 0.5, I = π and
//!   R = 1 that is 1. The path tracer's max_depth D keeps the first D − 1 terms; Whitted keeps
//!   one (direct light only).
use crate::image::RgbImage;
use crate::light::{EmitterShape, Light};
use crate::material::Material;
use crate::math::Rgb;
use crate::render::Settings;
use crate::scene::desc::{AnalyticCase, IntegratorKind};
use crate::scene::{Camera, Scene, SurfaceHit};
use glam::{DVec3, Vec2, Vec3};
use std::f64::consts::PI;

/// Stratified points per pixel axis.
pub const SUBPIXELS: u32 = 32;

fn dv(c: Rgb) -> DVec3 {
    DVec3::new(c.x as f64, c.y as f64, c.z as f64)
}

/// The case's closed form, checked against the scene and the settings.
struct ClosedForm<'a> {
    scene: &'a Scene,
    case: AnalyticCase,
    /// For `interior_sphere`: the number of bounce terms kept.
    terms: u32,
}

impl ClosedForm<'_> {
    fn new<'a>(
        scene: &'a Scene,
        case: AnalyticCase,
        s: &Settings,
    ) -> Result<ClosedForm<'a>, String> {
        let points = scene
            .lights
            .iter()
            .filter(|l| matches!(l, Light::Point(_)))
            .count();
        let spheres = scene
            .lights
            .iter()
            .filter(|l| {
                matches!(
                    l,
                    Light::Area(a) if matches!(a.shape, EmitterShape::Sphere { .. })
                )
            })
            .count();
        let others = scene.lights.len() - points - spheres;
        let whitted = s.integrator == IntegratorKind::Whitted;
        let need = |ok: bool, what: &str| {
            if ok {
                Ok(())
            } else {
                Err(format!("the `{case:?}` closed form needs {what}"))
            }
        };
        need(s.max_depth >= 2, "max_depth 2 or more (direct light)")?;
        let mut terms = 1;
        match case {
            AnalyticCase::Furnace => {
                need(
                    scene
                        .environment
                        .as_ref()
                        .is_some_and(|e| e.constant().is_some()),
                    "a constant [environment]",
                )?;
                need(scene.lights.is_empty(), "no lights besides the environment")?;
                need(
                    !whitted,
                    "the path tracer (Whitted does not light diffuse surfaces from the environment)",
                )?;
            }
            AnalyticCase::PointOverPlane => {
                need(scene.environment.is_none(), "no [environment]")?;
                need(points > 0 && others + spheres == 0, "point lights only")?;
            }
            AnalyticCase::SphereLight => {
                need(scene.environment.is_none(), "no [environment]")?;
                need(
                    spheres > 0 && others + points == 0,
                    "spherical emitters only",
                )?;
                for (o, obj) in scene.objects.iter().enumerate() {
                    if obj.light.is_some() {
                        match scene.material(o as u32) {
                            Material::Diffuse(d) if d.albedo == Rgb::ZERO => {}
                            _ => need(false, "black emitters (a diffuse material of albedo 0)")?,
                        }
                    }
                }
            }
            AnalyticCase::InteriorSphere => {
                need(scene.environment.is_none(), "no [environment]")?;
                need(
                    points == 1 && scene.lights.len() == 1,
                    "exactly one point light",
                )?;
                terms = if whitted { 1 } else { s.max_depth - 1 };
            }
        }
        Ok(ClosedForm { scene, case, terms })
    }

    /// The radiance towards `-d` at `hit` (or of the sky along `d`).
    fn radiance(&self, hit: Option<&SurfaceHit>, d: Vec3) -> Result<DVec3, String> {
        let Some(hit) = hit else {
            return Ok(self
                .scene
                .environment
                .as_ref()
                .map_or(DVec3::ZERO, |e| dv(e.radiance(d))));
        };
        let object = &self.scene.objects[hit.object as usize];
        if let Some(li) = object.light
            && let Light::Area(a) = &self.scene.lights[li as usize]
        {
            return Ok(dv(a.emitted(hit.ng, -d, hit.uv, hit.p)));
        }
        let rho = match self.scene.material_at(hit) {
            Material::Diffuse(m) => dv(m.albedo),
            _ => return Err(format!("object `{}` is not diffuse", object.name)),
        };
        // The side the camera sees.
        let n = if hit.ng.dot(d) > 0.0 { -hit.ng } else { hit.ng }.as_dvec3();
        let p = hit.p.as_dvec3();
        let cos_over_r2 = |c: DVec3| {
            let l = c - p;
            let r2 = l.length_squared();
            (n.dot(l) / r2.sqrt()).max(0.0) / r2
        };
        Ok(match self.case {
            AnalyticCase::Furnace => {
                let env = self.scene.environment.as_ref().and_then(|e| e.constant());
                rho * dv(env.unwrap_or(Rgb::ZERO))
            }
            AnalyticCase::PointOverPlane => {
                let mut e = DVec3::ZERO;
                for l in &self.scene.lights {
                    if let Light::Point(pl) = l {
                        e += dv(pl.intensity) * cos_over_r2(pl.position.as_dvec3());
                    }
                }
                rho / PI * e
            }
            AnalyticCase::SphereLight => {
                let mut out = DVec3::ZERO;
                for l in &self.scene.lights {
                    if let Light::Area(a) = l
                        && let EmitterShape::Sphere { center, radius } = a.shape
                    {
                        let c = center.as_dvec3();
                        let r = radius as f64;
                        if n.dot(c - p) < r {
                            return Err(format!(
                                "a spherical emitter (centre {center}) crosses the horizon of {p:?} on `{}`",
                                object.name
                            ));
                        }
                        out += rho * dv(a.radiance) * (r * r) * cos_over_r2(c);
                    }
                }
                out
            }
            AnalyticCase::InteriorSphere => {
                let Some(Light::Point(pl)) = self.scene.lights.first() else {
                    unreachable!("checked in new")
                };
                let direct = rho / PI * dv(pl.intensity) * cos_over_r2(pl.position.as_dvec3());
                // Σ_{k < terms} ρᵏ, per channel.
                let series = rho.to_array().map(|r| {
                    if r == 1.0 {
                        self.terms as f64
                    } else {
                        (1.0 - r.powi(self.terms as i32)) / (1.0 - r)
                    }
                });
                direct * DVec3::from_array(series)
            }
        })
    }
}

/// The exact image of an analytic scene at `settings`' size, integrator and depth.
///
/// # Errors
/// When the scene does not fit the case (say which requirement fails), or a pixel's
/// surface is one the closed form does not cover.
pub fn exact_image(
    scene: &Scene,
    case: AnalyticCase,
    camera: &Camera,
    settings: &Settings,
) -> Result<RgbImage, String> {
    let form = ClosedForm::new(scene, case, settings)?;
    if camera.needs_lens_sample() {
        return Err(
            "the closed forms need a pinhole or orthographic camera, not a thin lens".into(),
        );
    }
    let n = SUBPIXELS;
    let mut img = RgbImage::new(settings.width, settings.height);
    for y in 0..settings.height {
        for x in 0..settings.width {
            let mut sum = DVec3::ZERO;
            for k in 0..n * n {
                let f = Vec2::new(
                    x as f32 + ((k % n) as f32 + 0.5) / n as f32,
                    y as f32 + ((k / n) as f32 + 0.5) / n as f32,
                );
                let ray = camera.ray(f, Vec2::splat(0.5));
                let d = Vec3::from(ray.d);
                let hit = scene.intersect(&ray);
                sum += form.radiance(hit.as_ref(), d)?;
            }
            let m = sum / (n * n) as f64;
            img.pixels[(y * settings.width + x) as usize] = [m.x as f32, m.y as f32, m.z as f32];
        }
    }
    Ok(img)
}
