//! glTF materials as distray reads them: the metallic-roughness model with its textures and
//! the extensions KHR_materials_emissive_strength, KHR_materials_specular, KHR_materials_ior
//! and KHR_materials_transmission. What distray does not read (occlusion textures, a second
//! UV set, texture transforms) is reported once per material and kind.
use super::error::GltfError;
use std::path::Path;

/// A texture a material uses: the image it shows and how it wraps.
#[derive(Clone, Debug, PartialEq)]
pub struct TexRef {
    /// Index into the document's images.
    pub image: usize,
    /// Clamp to the edge (glTF CLAMP_TO_EDGE on both axes); else repeat. Mirrored repeat is
    /// read as repeat, with a warning.
    pub clamp: bool,
}

/// How a material's alpha is used (`alphaMode`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Alpha {
    Opaque,
    /// Texels with alpha under the cutoff let the ray through.
    Mask(f32),
    /// Stochastic pass-through with probability 1 − alpha.
    Blend,
}

/// One glTF material, its factors and textures.
#[derive(Clone, Debug, PartialEq)]
pub struct GltfMaterial {
    /// Unique within the file: the material's name, else `material<index>` (a repeated name
    /// gets `#<index>` appended).
    pub name: String,
    /// `/materials/<index>`, or empty for the spec's default material.
    pub pointer: String,
    /// Linear RGBA.
    pub base_color: [f32; 4],
    pub base_color_texture: Option<TexRef>,
    pub metallic: f32,
    pub roughness: f32,
    /// B is metallic, G roughness (linear data).
    pub metallic_roughness_texture: Option<TexRef>,
    /// A tangent-space normal map and its scale.
    pub normal_texture: Option<(TexRef, f32)>,
    /// Emitted radiance: `emissiveFactor` × `emissive_strength`.
    pub emissive: [f32; 3],
    /// Multiplies `emissive` (sRGB).
    pub emissive_texture: Option<TexRef>,
    pub specular: f32,
    pub specular_color: [f32; 3],
    pub ior: f32,
    pub transmission: f32,
    pub double_sided: bool,
    pub alpha: Alpha,
}

impl GltfMaterial {
    /// The spec's default material (for primitives without one): white, metallic 1,
    /// roughness 1, one-sided.
    pub fn default_material() -> Self {
        GltfMaterial {
            name: "gltf-default".into(),
            pointer: String::new(),
            base_color: [1.0; 4],
            base_color_texture: None,
            metallic: 1.0,
            roughness: 1.0,
            metallic_roughness_texture: None,
            normal_texture: None,
            emissive: [0.0; 3],
            emissive_texture: None,
            specular: 1.0,
            specular_color: [1.0; 3],
            ior: 1.5,
            transmission: 0.0,
            double_sided: false,
            alpha: Alpha::Opaque,
        }
    }

    /// Whether it emits light anywhere.
    pub fn emits(&self) -> bool {
        self.emissive.iter().any(|&e| e > 0.0)
    }
}

/// Reads material `m`; `name` is its unique name. Warnings for what is not read go to
/// `warnings`.
pub fn read_material(
    path: &Path,
    m: &::gltf::Material,
    name: String,
    warnings: &mut Vec<String>,
) -> Result<GltfMaterial, GltfError> {
    let at = format!("/materials/{}", m.index().unwrap_or(0));
    let mut warn = |what: &str| warnings.push(format!("{}: {at}: {what}", path.display()));
    let tex = |info: Option<::gltf::texture::Info>, slot: &str, warn: &mut dyn FnMut(&str)| {
        let info = info?;
        if info.tex_coord() != 0 {
            warn(&format!(
                "{slot} uses TEXCOORD_{}; distray reads TEXCOORD_0 only, so it is applied on TEXCOORD_0",
                info.tex_coord()
            ));
        }
        if info
            .extensions()
            .is_some_and(|e| e.contains_key("KHR_texture_transform"))
        {
            warn(&format!(
                "{slot} has KHR_texture_transform, which distray ignores"
            ));
        }
        texref(&info.texture(), slot, warn)
    };
    let pbr = m.pbr_metallic_roughness();
    let base_color_texture = tex(pbr.base_color_texture(), "baseColorTexture", &mut warn);
    let metallic_roughness_texture = tex(
        pbr.metallic_roughness_texture(),
        "metallicRoughnessTexture",
        &mut warn,
    );
    let emissive_texture = tex(m.emissive_texture(), "emissiveTexture", &mut warn);
    let normal_texture = m.normal_texture().and_then(|n| {
        if n.tex_coord() != 0 {
            warn("normalTexture uses a second UV set; distray applies it on TEXCOORD_0");
        }
        texref(&n.texture(), "normalTexture", &mut warn).map(|t| (t, n.scale()))
    });
    if m.occlusion_texture().is_some() {
        warn("occlusionTexture is ignored (a path tracer computes occlusion)");
    }
    let strength = m.emissive_strength().unwrap_or(1.0);
    let (specular, specular_color) = match m.specular() {
        Some(s) => {
            if s.specular_texture().is_some() || s.specular_color_texture().is_some() {
                warn("KHR_materials_specular textures are ignored (the factors are used)");
            }
            (s.specular_factor(), s.specular_color_factor())
        }
        None => (1.0, [1.0; 3]),
    };
    let transmission = match m.transmission() {
        Some(t) => {
            if t.transmission_texture().is_some() {
                warn("transmissionTexture is ignored (the factor is used)");
            }
            t.transmission_factor()
        }
        None => 0.0,
    };
    let alpha = match m.alpha_mode() {
        ::gltf::material::AlphaMode::Opaque => Alpha::Opaque,
        ::gltf::material::AlphaMode::Mask => Alpha::Mask(m.alpha_cutoff().unwrap_or(0.5)),
        ::gltf::material::AlphaMode::Blend => Alpha::Blend,
    };
    let out = GltfMaterial {
        name,
        pointer: at.clone(),
        base_color: pbr.base_color_factor(),
        base_color_texture,
        metallic: pbr.metallic_factor(),
        roughness: pbr.roughness_factor(),
        metallic_roughness_texture,
        normal_texture,
        emissive: m.emissive_factor().map(|e| e * strength),
        emissive_texture,
        specular,
        specular_color,
        ior: m.ior().unwrap_or(1.5),
        transmission,
        double_sided: m.double_sided(),
        alpha,
    };
    check(path, &out)?;
    Ok(out)
}

/// The image a texture shows, or `None` (with a warning) for a texture without one.
fn texref(t: &::gltf::Texture, slot: &str, warn: &mut dyn FnMut(&str)) -> Option<TexRef> {
    use ::gltf::texture::WrappingMode as W;
    let s = t.sampler();
    if s.wrap_s() == W::MirroredRepeat || s.wrap_t() == W::MirroredRepeat {
        warn(&format!("{slot}: MIRRORED_REPEAT is read as REPEAT"));
    }
    let clamp = s.wrap_s() == W::ClampToEdge && s.wrap_t() == W::ClampToEdge;
    Some(TexRef {
        image: t.source().index(),
        clamp,
    })
}

/// Every factor finite and in the spec's range.
fn check(path: &Path, m: &GltfMaterial) -> Result<(), GltfError> {
    let bad = |field: &str, what: &str| {
        Err(GltfError::at(
            path,
            format!("{}/{field}", m.pointer),
            what.to_string(),
        ))
    };
    let unit = |v: f32| v.is_finite() && (0.0..=1.0).contains(&v);
    if !m.base_color.iter().all(|&c| unit(c)) {
        return bad(
            "pbrMetallicRoughness/baseColorFactor",
            "each component must be in [0, 1]",
        );
    }
    if !unit(m.metallic) || !unit(m.roughness) {
        return bad(
            "pbrMetallicRoughness",
            "metallicFactor and roughnessFactor must be in [0, 1]",
        );
    }
    if !m.emissive.iter().all(|&e| e.is_finite() && e >= 0.0) {
        return bad(
            "emissiveFactor",
            "must be finite and non-negative (times emissive_strength)",
        );
    }
    let non_negative = |v: f32| v.is_finite() && v >= 0.0;
    if !(non_negative(m.specular) && m.specular_color.iter().all(|&c| non_negative(c))) {
        return bad(
            "extensions/KHR_materials_specular",
            "the factors must be finite and non-negative",
        );
    }
    if !(m.ior.is_finite() && (m.ior == 0.0 || m.ior >= 1.0)) {
        return bad(
            "extensions/KHR_materials_ior/ior",
            "must be 0 or at least 1",
        );
    }
    if !unit(m.transmission) {
        return bad(
            "extensions/KHR_materials_transmission/transmissionFactor",
            "must be in [0, 1]",
        );
    }
    if let Alpha::Mask(c) = m.alpha
        && !(c.is_finite() && c >= 0.0)
    {
        return bad("alphaCutoff", "must be finite and non-negative");
    }
    if let Some((_, s)) = &m.normal_texture
        && !s.is_finite()
    {
        return bad("normalTexture/scale", "must be finite");
    }
    Ok(())
}
