//! The cameras: the perspective camera (a pinhole, or a thin lens with depth of field) and
//! the orthographic camera.
//!
//! ```toml
//! # cameras/cornell.toml
//! type = "perspective"
//! position = [0, 0, 3.9]
//! look_at = [0, 0, 0]
//! up = [0, 1, 0]
//! fov = 39.3077          # degrees, full angle
//! fov_axis = "smaller"   # x | y | smaller | larger
//! aperture_radius = 0    # world units; > 0 is a thin lens (depth of field)
//! focus_distance = 3.9   # world units along the view; default: the distance to look_at
//! ```
//! ```toml
//! type = "orthographic"
//! position = [0, 0, 10]
//! look_at = [0, 0, 0]
//! up = [0, 1, 0]
//! xmag = 2               # half the view's width, world units (glTF's xmag)
//! ymag = 1.5             # half its height; either may be left out (square pixels)
//! ```
//! Image `x` runs to the camera's right, `(look_at - position) × up`, and image `y` runs down.
//!
//! The thin lens (pbrt-v4's): a ray leaves a uniform point of the lens disc of radius
//! `aperture_radius` about `position`, in the plane facing the view, towards the point that
//! the pinhole ray through the same film position meets on the plane of focus, at
//! `focus_distance` along the view. A point at depth d is then imaged as a disc of radius
//! A·|d − f|/(d·f) in units of the image plane at unit distance. The orthographic camera's
//! rays are all parallel to the view, leaving the plane through `position` that faces it.
use super::desc::{CameraDesc, CameraKind, FovAxis};
use crate::geometry::Ray;
use crate::math::sampling::concentric_disk;
use glam::{Vec2, Vec3};

/// How a camera maps film positions to rays.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Projection {
    /// All rays from `position`.
    Pinhole,
    /// Rays from a lens disc of `radius`, focused at `focus` along the view.
    ThinLens { radius: f32, focus: f32 },
    /// Rays along the view from the plane through `position`.
    Orthographic,
}

/// A camera ready to generate rays for one image size.
#[derive(Clone, Debug)]
pub struct Camera {
    pub position: Vec3,
    forward: Vec3,
    right: Vec3,
    up: Vec3,
    /// Perspective: tan(fov/2) along x and y; orthographic: `xmag` and `ymag`.
    half: Vec2,
    size: Vec2,
    projection: Projection,
}

impl Camera {
    /// `Err` with a message on a degenerate frame, field of view, lens or view size.
    pub fn new(desc: &CameraDesc, width: u32, height: u32) -> Result<Self, String> {
        let position = Vec3::from(desc.position);
        let forward = (Vec3::from(desc.look_at) - position)
            .try_normalize()
            .ok_or("look_at must differ from position")?;
        let right = forward
            .cross(Vec3::from(desc.up))
            .try_normalize()
            .ok_or("up must not be parallel to the viewing direction")?;
        let up = right.cross(forward);
        let (w, h) = (width as f32, height as f32);
        let (half, projection) = match desc.kind {
            CameraKind::Perspective => perspective(desc, w, h)?,
            CameraKind::Orthographic => (orthographic(desc, w, h)?, Projection::Orthographic),
        };
        Ok(Camera {
            position,
            forward,
            right,
            up,
            half,
            size: Vec2::new(w, h),
            projection,
        })
    }

    /// The film position `film` (pixels, from the top-left corner) in [-1, 1]², y up.
    #[inline]
    fn ndc(&self, film: Vec2) -> Vec2 {
        Vec2::new(
            2.0 * film.x / self.size.x - 1.0,
            1.0 - 2.0 * film.y / self.size.y,
        )
    }

    /// The pinhole ray's direction through `film` (unnormalised: its component along the
    /// view is 1).
    #[inline]
    fn pinhole(&self, film: Vec2) -> Vec3 {
        let ndc = self.ndc(film);
        self.forward + self.right * (ndc.x * self.half.x) + self.up * (ndc.y * self.half.y)
    }

    /// The unit direction of the ray through film position `film` (pixels, from the top-left
    /// corner): the pinhole's (a thin lens's centre ray), or the view for an orthographic
    /// camera.
    #[inline]
    pub fn direction(&self, film: Vec2) -> Vec3 {
        match self.projection {
            Projection::Orthographic => self.forward,
            _ => self.pinhole(film).normalize(),
        }
    }

    /// True when [`Camera::ray`] uses its lens sample (a thin lens): only then does the
    /// caller draw one, so pinhole and orthographic renders draw no more random numbers.
    #[inline]
    pub fn needs_lens_sample(&self) -> bool {
        matches!(self.projection, Projection::ThinLens { .. })
    }

    /// The camera ray through film position `film`, with lens sample `lens` (a uniform point
    /// of the unit square; ignored unless [`Camera::needs_lens_sample`]).
    #[inline]
    pub fn ray(&self, film: Vec2, lens: Vec2) -> Ray {
        match self.projection {
            Projection::Pinhole => Ray::new(self.position, self.direction(film), f32::INFINITY),
            Projection::ThinLens { radius, focus } => {
                let focus_point = self.position + self.pinhole(film) * focus;
                let disk = concentric_disk(lens) * radius;
                let o = self.position + self.right * disk.x + self.up * disk.y;
                Ray::new(o, (focus_point - o).normalize(), f32::INFINITY)
            }
            Projection::Orthographic => {
                let ndc = self.ndc(film);
                let o = self.position
                    + self.right * (ndc.x * self.half.x)
                    + self.up * (ndc.y * self.half.y);
                Ray::new(o, self.forward, f32::INFINITY)
            }
        }
    }
}

/// tan(fov/2) along x and y, and the pinhole or thin lens.
fn perspective(desc: &CameraDesc, w: f32, h: f32) -> Result<(Vec2, Projection), String> {
    if !(desc.fov > 0.0 && desc.fov < 180.0) {
        return Err(format!("fov must be in (0, 180) degrees, not {}", desc.fov));
    }
    let t = libm::tanf(desc.fov.to_radians() * 0.5);
    let along_x = match desc.fov_axis {
        FovAxis::X => true,
        FovAxis::Y => false,
        FovAxis::Smaller => w <= h,
        FovAxis::Larger => w > h,
    };
    let tan_half = if along_x {
        Vec2::new(t, t * h / w)
    } else {
        Vec2::new(t * w / h, t)
    };
    let radius = desc.aperture_radius;
    if !(radius.is_finite() && radius >= 0.0) {
        return Err(format!(
            "aperture_radius must be finite and non-negative, not {radius}"
        ));
    }
    if radius == 0.0 {
        return Ok((tan_half, Projection::Pinhole));
    }
    let focus = desc
        .focus_distance
        .unwrap_or_else(|| (Vec3::from(desc.look_at) - Vec3::from(desc.position)).length());
    if !(focus.is_finite() && focus > 0.0) {
        return Err(format!(
            "focus_distance must be finite and positive, not {focus}"
        ));
    }
    Ok((tan_half, Projection::ThinLens { radius, focus }))
}

/// `xmag` and `ymag`, one of them from the other and the image's aspect when left out.
fn orthographic(desc: &CameraDesc, w: f32, h: f32) -> Result<Vec2, String> {
    let half = match (desc.xmag, desc.ymag) {
        (Some(x), Some(y)) => Vec2::new(x, y),
        (Some(x), None) => Vec2::new(x, x * h / w),
        (None, Some(y)) => Vec2::new(y * w / h, y),
        (None, None) => return Err("an orthographic camera needs xmag or ymag".into()),
    };
    if !(half.is_finite() && half.min_element() > 0.0) {
        return Err(format!(
            "xmag and ymag must be finite and positive, not {half}"
        ));
    }
    Ok(half)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn desc() -> CameraDesc {
        CameraDesc {
            kind: Default::default(),
            position: [0.0, 0.0, 5.0],
            look_at: [0.0, 0.0, 0.0],
            up: [0.0, 1.0, 0.0],
            fov: 90.0,
            fov_axis: FovAxis::Smaller,
            aperture_radius: 0.0,
            focus_distance: None,
            xmag: None,
            ymag: None,
        }
    }

    #[test]
    fn the_frame_and_field_of_view_are_right() {
        let c = Camera::new(&desc(), 200, 100).unwrap();
        assert!((c.direction(Vec2::new(100.0, 50.0)) - Vec3::new(0.0, 0.0, -1.0)).length() < 1e-6);
        // The smaller axis (y) spans 90°: the top edge is 45° up.
        let top = c.direction(Vec2::new(100.0, 0.0));
        assert!((top - Vec3::new(0.0, 1.0, -1.0).normalize()).length() < 1e-6);
        // Image x runs to the right, +x in world here.
        assert!(c.direction(Vec2::new(200.0, 50.0)).x > 0.0);
        let mut bad = desc();
        bad.up = [0.0, 0.0, 1.0];
        assert!(Camera::new(&bad, 10, 10).is_err());
    }

    #[test]
    fn every_thin_lens_ray_meets_the_pinhole_ray_on_the_plane_of_focus() {
        let mut d = desc();
        d.aperture_radius = 0.25;
        d.focus_distance = Some(3.0);
        let c = Camera::new(&d, 40, 30).unwrap();
        assert!(c.needs_lens_sample());
        let pin = Camera::new(&desc(), 40, 30).unwrap();
        assert!(!pin.needs_lens_sample());
        for film in [
            Vec2::new(3.5, 7.25),
            Vec2::new(20.0, 15.0),
            Vec2::new(39.0, 0.5),
        ] {
            let want =
                pin.position + pin.direction(film) / pin.direction(film).dot(pin.forward) * 3.0;
            for lens in [
                Vec2::new(0.1, 0.9),
                Vec2::new(0.5, 0.5),
                Vec2::new(0.99, 0.02),
            ] {
                let r = c.ray(film, lens);
                let (o, dir) = (Vec3::from(r.o), Vec3::from(r.d));
                // The origin lies on the lens disc, in the plane facing the view.
                assert!((o - c.position).dot(c.forward).abs() < 1e-6);
                assert!((o - c.position).length() <= 0.25 + 1e-6);
                let t = (3.0 - (o - c.position).dot(c.forward)) / dir.dot(c.forward);
                assert!((o + dir * t - want).length() < 1e-5, "{film} {lens}");
            }
        }
        // The lens's centre ray is the pinhole's.
        let r = c.ray(Vec2::new(3.5, 7.25), Vec2::splat(0.5));
        assert!((Vec3::from(r.d) - pin.direction(Vec2::new(3.5, 7.25))).length() < 1e-6);
        d.focus_distance = Some(0.0);
        assert!(Camera::new(&d, 4, 4).is_err());
        d.focus_distance = None;
        d.aperture_radius = -1.0;
        assert!(Camera::new(&d, 4, 4).is_err());
    }

    #[test]
    fn a_pinhole_ray_is_from_the_position_along_the_direction() {
        let c = Camera::new(&desc(), 200, 100).unwrap();
        let film = Vec2::new(13.25, 71.5);
        let r = c.ray(film, Vec2::new(0.3, 0.7));
        assert_eq!(Vec3::from(r.o), c.position);
        assert_eq!(Vec3::from(r.d), c.direction(film));
        assert_eq!(r.tmax, f32::INFINITY);
    }

    #[test]
    fn orthographic_rays_are_parallel_from_a_plane_of_half_size_xmag_by_ymag() {
        let mut d = desc();
        d.kind = CameraKind::Orthographic;
        d.xmag = Some(2.0);
        let c = Camera::new(&d, 200, 100).unwrap();
        assert!(!c.needs_lens_sample());
        // ymag follows the aspect: 2 · 100/200.
        let corner = c.ray(Vec2::new(0.0, 0.0), Vec2::ZERO);
        assert!((Vec3::from(corner.o) - Vec3::new(-2.0, 1.0, 5.0)).length() < 1e-6);
        let other = c.ray(Vec2::new(200.0, 100.0), Vec2::ZERO);
        assert!((Vec3::from(other.o) - Vec3::new(2.0, -1.0, 5.0)).length() < 1e-6);
        assert_eq!(Vec3::from(corner.d), Vec3::new(0.0, 0.0, -1.0));
        assert_eq!(Vec3::from(other.d), Vec3::new(0.0, 0.0, -1.0));
        d.ymag = Some(3.0);
        let c = Camera::new(&d, 200, 100).unwrap();
        let corner = c.ray(Vec2::new(0.0, 0.0), Vec2::ZERO);
        assert!((Vec3::from(corner.o) - Vec3::new(-2.0, 3.0, 5.0)).length() < 1e-6);
        d.xmag = Some(0.0);
        assert!(Camera::new(&d, 4, 4).is_err());
        d.xmag = None;
        d.ymag = None;
        assert!(Camera::new(&d, 4, 4).is_err());
    }
}
