//! A material's coverage keys (`alpha_mode`, `alpha`, `alpha_map`, `alpha_cutoff`), checked,
//! with errors at the material's line; the texture is built by the palette.
use crate::scene::alpha::AlphaMode;
use crate::scene::desc::{MaterialDesc, SceneDesc};
use crate::scene::error::SceneError;
use crate::scene::parse::Parsed;
use toml::Spanned;

/// Coverage as described: the mode, the factor and the alpha texture's name.
pub struct AlphaSpec {
    pub mode: AlphaMode,
    pub factor: f32,
    pub map: Option<String>,
}

/// The coverage of material `name`, if it has any.
pub fn build_alpha(
    parsed: &Parsed<SceneDesc>,
    name: &str,
    m: &Spanned<MaterialDesc>,
) -> Result<Option<AlphaSpec>, SceneError> {
    let err = |msg: &str| parsed.error_at(m.span(), format!("material `{name}`: {msg}"));
    let d = m.get_ref();
    let Some(mode) = &d.alpha_mode else {
        if d.alpha.is_some() || d.alpha_map.is_some() || d.alpha_cutoff.is_some() {
            return Err(err(
                "`alpha`, `alpha_map` and `alpha_cutoff` need `alpha_mode` (\"mask\" or \"blend\")",
            ));
        }
        return Ok(None);
    };
    let factor = d.alpha.unwrap_or(1.0);
    if !(0.0..=1.0).contains(&factor) {
        return Err(err("`alpha` must be in [0, 1]"));
    }
    let mode = match mode.as_str() {
        "mask" => {
            let c = d.alpha_cutoff.unwrap_or(0.5);
            if !(c.is_finite() && c >= 0.0) {
                return Err(err("`alpha_cutoff` must be finite and non-negative"));
            }
            AlphaMode::Mask(c)
        }
        "blend" => {
            if d.alpha_cutoff.is_some() {
                return Err(err(
                    "`alpha_cutoff` applies to `alpha_mode = \"mask\"` only",
                ));
            }
            AlphaMode::Blend
        }
        other => {
            return Err(err(&format!(
                "`alpha_mode` is \"mask\" or \"blend\", not {other:?}"
            )));
        }
    };
    Ok(Some(AlphaSpec {
        mode,
        factor,
        map: d.alpha_map.clone(),
    }))
}
