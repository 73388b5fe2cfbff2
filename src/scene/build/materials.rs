//! Material descriptions to materials: each type accepts only its own keys, and every value
//! is range-checked, with errors at the material's line.
use super::keys::foreign_key;
use crate::material::{Dielectric, Diffuse, Material, Metal, Mirror, Pbr};
use crate::math::Rgb;
use crate::scene::desc::{ColorDesc, MaterialDesc, MaterialKind, SceneDesc};
use crate::scene::error::SceneError;
use crate::scene::parse::Parsed;
use toml::Spanned;

/// A material built from its description.
pub struct BuiltMaterial {
    pub bsdf: Material,
    /// Whether it reflects on both faces.
    pub two_sided: bool,
    /// The texture its colour comes from (albedo, reflectance or tint), if any; the BSDF then
    /// holds a placeholder colour that the texture replaces at every hit.
    pub texture: Option<String>,
    /// What bends its shading normal, if anything.
    pub normals: NormalDesc,
    /// `pbr`: the image texture whose G and B channels multiply roughness and metallic.
    pub metallic_roughness: Option<String>,
}

/// A material's normal modifier, by texture name.
#[derive(Clone, Debug, PartialEq)]
pub enum NormalDesc {
    None,
    /// A normal map and its scale.
    Map(String, f32),
    Bump(String, f32),
}

/// Builds material `name` from its description.
pub fn build_material(
    parsed: &Parsed<SceneDesc>,
    name: &str,
    m: &Spanned<MaterialDesc>,
) -> Result<BuiltMaterial, SceneError> {
    let err = |msg: String| parsed.error_at(m.span(), msg);
    let d = m.get_ref();
    let kind = match d.kind {
        MaterialKind::Diffuse => "diffuse",
        MaterialKind::Mirror => "mirror",
        MaterialKind::Metal => "metal",
        MaterialKind::Dielectric => "dielectric",
        MaterialKind::Pbr => "pbr",
    };
    let allowed: &[&str] = match d.kind {
        MaterialKind::Diffuse => &["albedo", "two_sided"],
        MaterialKind::Mirror => &["reflectance", "two_sided"],
        MaterialKind::Metal => &["reflectance", "roughness", "two_sided"],
        MaterialKind::Dielectric => &["ior", "tint"],
        MaterialKind::Pbr => &[
            "base_color",
            "metallic",
            "roughness",
            "specular",
            "specular_color",
            "ior",
            "transmission",
            "metallic_roughness",
            "two_sided",
        ],
    };
    let present = [
        ("albedo", d.albedo.is_some()),
        ("reflectance", d.reflectance.is_some()),
        ("roughness", d.roughness.is_some()),
        ("ior", d.ior.is_some()),
        ("tint", d.tint.is_some()),
        ("two_sided", d.two_sided.is_some()),
        ("base_color", d.base_color.is_some()),
        ("metallic", d.metallic.is_some()),
        ("specular", d.specular.is_some()),
        ("specular_color", d.specular_color.is_some()),
        ("transmission", d.transmission.is_some()),
        ("metallic_roughness", d.metallic_roughness.is_some()),
    ];
    if let Some(key) = foreign_key(&present, allowed) {
        return Err(err(format!(
            "material `{name}`: key `{key}` does not apply to a {kind} material"
        )));
    }
    let mut texture = None;
    let mut unit = |key: &str, v: &Option<ColorDesc>, default: f32| -> Result<Rgb, SceneError> {
        let c = match v {
            None => Rgb::splat(default),
            Some(ColorDesc::Rgb(c)) => Rgb::from(*c),
            Some(ColorDesc::Texture(t)) => {
                texture = Some(t.clone());
                return Ok(Rgb::splat(default));
            }
        };
        if !c.is_finite() || c.min_element() < 0.0 || c.max_element() > 1.0 {
            return Err(err(format!(
                "material `{name}`: `{key}` must be in [0, 1], not {c}"
            )));
        }
        Ok(c)
    };
    let two_sided = d.two_sided.unwrap_or(true);
    if d.normal_scale.is_some() && d.normal_map.is_none() {
        return Err(err(format!(
            "material `{name}`: `normal_scale` needs `normal_map`"
        )));
    }
    let normal_scale = d.normal_scale.unwrap_or(1.0);
    if !normal_scale.is_finite() {
        return Err(err(format!(
            "material `{name}`: `normal_scale` must be finite, not {normal_scale}"
        )));
    }
    let normals = match (&d.normal_map, &d.bump, d.bump_strength) {
        (Some(_), Some(_), _) => {
            return Err(err(format!(
                "material `{name}`: give `normal_map` or `bump`, not both"
            )));
        }
        (Some(_), None, Some(_)) | (None, None, Some(_)) => {
            return Err(err(format!(
                "material `{name}`: `bump_strength` needs `bump`"
            )));
        }
        (Some(m), None, None) => NormalDesc::Map(m.clone(), normal_scale),
        (None, Some(b), strength) => {
            let s = strength.unwrap_or(1.0);
            if !s.is_finite() {
                return Err(err(format!(
                    "material `{name}`: `bump_strength` must be finite, not {s}"
                )));
            }
            NormalDesc::Bump(b.clone(), s)
        }
        (None, None, None) => NormalDesc::None,
    };
    let bsdf = match d.kind {
        MaterialKind::Diffuse => Material::Diffuse(Diffuse {
            albedo: unit("albedo", &d.albedo, 0.5)?,
        }),
        MaterialKind::Mirror => Material::Mirror(Mirror {
            reflectance: unit("reflectance", &d.reflectance, 1.0)?,
        }),
        MaterialKind::Metal => {
            let roughness = d.roughness.unwrap_or(0.0);
            if !(0.0..=1.0).contains(&roughness) {
                return Err(err(format!(
                    "material `{name}`: `roughness` must be in [0, 1], not {roughness}"
                )));
            }
            Material::Metal(Metal {
                reflectance: unit("reflectance", &d.reflectance, 1.0)?,
                roughness,
            })
        }
        MaterialKind::Dielectric => {
            let ior = d.ior.unwrap_or(1.5);
            if !(ior > 0.0 && ior.is_finite()) {
                return Err(err(format!(
                    "material `{name}`: `ior` must be positive, not {ior}"
                )));
            }
            Material::Dielectric(Dielectric {
                ior,
                tint: unit("tint", &d.tint, 1.0)?,
            })
        }
        MaterialKind::Pbr => {
            // glTF's defaults: a white, fully rough metal.
            let factor = |key: &str, v: Option<f32>, default: f32| {
                let x = v.unwrap_or(default);
                if (0.0..=1.0).contains(&x) {
                    Ok(x)
                } else {
                    Err(err(format!(
                        "material `{name}`: `{key}` must be in [0, 1], not {x}"
                    )))
                }
            };
            let ior = d.ior.unwrap_or(1.5);
            if !(ior > 0.0 && ior.is_finite()) {
                return Err(err(format!(
                    "material `{name}`: `ior` must be positive, not {ior}"
                )));
            }
            let specular_color = Rgb::from(d.specular_color.unwrap_or([1.0; 3]));
            if !specular_color.is_finite() || specular_color.min_element() < 0.0 {
                return Err(err(format!(
                    "material `{name}`: `specular_color` must be finite and at least 0, not \
                     {specular_color}"
                )));
            }
            let transmission = factor("transmission", d.transmission, 0.0)?;
            if transmission > 0.0 && !two_sided {
                return Err(err(format!(
                    "material `{name}`: a transmissive material must be two-sided \
                     (light leaves through its back)"
                )));
            }
            Material::Pbr(Pbr {
                base_color: unit("base_color", &d.base_color, 1.0)?,
                metallic: factor("metallic", d.metallic, 1.0)?,
                roughness: factor("roughness", d.roughness, 1.0)?,
                specular: factor("specular", d.specular, 1.0)?,
                specular_color,
                ior,
                transmission,
            })
        }
    };
    Ok(BuiltMaterial {
        bsdf,
        two_sided,
        texture,
        normals,
        metallic_roughness: d.metallic_roughness.clone(),
    })
}
