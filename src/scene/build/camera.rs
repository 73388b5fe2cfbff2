//! The camera in render space: its file's keys checked against its type (each error at the
//! key's line), its points moved so that the camera sits at the origin and its lengths
//! (aperture radius, focus distance, `xmag`, `ymag`) scaled by render space's scale.
use super::keys::foreign_key;
use crate::scene::desc::{CameraDesc, CameraFile, CameraKind};
use crate::scene::error::SceneError;
use crate::scene::parse::Parsed;
use toml::Spanned;

/// The render-space camera of `cam`, whose `look_at` is `look_at` in render space.
pub(super) fn render_camera(
    cam: &Parsed<CameraFile>,
    look_at: [f32; 3],
    scale: f64,
) -> Result<CameraDesc, SceneError> {
    let c = &cam.desc;
    let span = |v: &Option<Spanned<f32>>| v.as_ref().map(|v| v.span());
    let keys = [
        ("fov", span(&c.fov)),
        ("fov_axis", c.fov_axis.as_ref().map(|v| v.span())),
        ("aperture_radius", span(&c.aperture_radius)),
        ("focus_distance", span(&c.focus_distance)),
        ("xmag", span(&c.xmag)),
        ("ymag", span(&c.ymag)),
    ];
    let present = keys.clone().map(|(k, s)| (k, s.is_some()));
    let allowed: &[&str] = match c.kind {
        CameraKind::Perspective => &["fov", "fov_axis", "aperture_radius", "focus_distance"],
        CameraKind::Orthographic => &["xmag", "ymag"],
    };
    let kind = c.kind.name();
    if let Some(key) = foreign_key(&present, allowed) {
        let at = keys
            .iter()
            .find(|(k, _)| *k == key)
            .and_then(|(_, s)| s.clone());
        return Err(cam.error_at(
            at.unwrap_or(0..0),
            format!("a {kind} camera takes no `{key}`"),
        ));
    }
    let whole = |message: String| SceneError::File {
        path: cam.path.clone(),
        message,
    };
    match c.kind {
        CameraKind::Perspective if c.fov.is_none() => {
            return Err(whole("a perspective camera needs `fov` (degrees)".into()));
        }
        CameraKind::Orthographic if c.xmag.is_none() && c.ymag.is_none() => {
            return Err(whole(
                "an orthographic camera needs `xmag` or `ymag` (or both)".into(),
            ));
        }
        _ => {}
    }
    for (key, value, zero_ok) in [
        ("aperture_radius", &c.aperture_radius, true),
        ("focus_distance", &c.focus_distance, false),
        ("xmag", &c.xmag, false),
        ("ymag", &c.ymag, false),
    ] {
        if let Some(v) = value {
            let x = *v.get_ref();
            if !(x.is_finite() && (x > 0.0 || zero_ok && x == 0.0)) {
                let what = if zero_ok { "non-negative" } else { "positive" };
                return Err(cam.error_at(
                    v.span(),
                    format!("`{key}` must be a finite, {what} length, not {x}"),
                ));
            }
        }
    }
    Ok(c.with_points([0.0; 3], look_at, scale))
}
