//! The pinhole perspective camera.
//!
//! ```toml
//! # cameras/cornell.toml
//! type = "perspective"
//! position = [0, 0, 3.9]
//! look_at = [0, 0, 0]
//! up = [0, 1, 0]
//! fov = 39.3077          # degrees, full angle
//! fov_axis = "smaller"   # x | y | smaller | larger
//! ```
//! Image `x` runs to the camera's right, `(look_at - position) × up`, and image `y` runs down.
use super::desc::{CameraDesc, FovAxis};
use glam::{Vec2, Vec3};

/// A camera ready to generate rays for one image size.
#[derive(Clone, Debug)]
pub struct Camera {
    pub position: Vec3,
    forward: Vec3,
    right: Vec3,
    up: Vec3,
    /// tan(fov/2) along x and y.
    tan_half: Vec2,
    size: Vec2,
}

impl Camera {
    /// `Err` with a message on a degenerate frame or field of view.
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
        if !(desc.fov > 0.0 && desc.fov < 180.0) {
            return Err(format!("fov must be in (0, 180) degrees, not {}", desc.fov));
        }
        let t = (desc.fov.to_radians() * 0.5).tan();
        let (w, h) = (width as f32, height as f32);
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
        Ok(Camera {
            position,
            forward,
            right,
            up,
            tan_half,
            size: Vec2::new(w, h),
        })
    }

    /// The unit direction through film position `film` (pixels, from the top-left corner).
    #[inline]
    pub fn direction(&self, film: Vec2) -> Vec3 {
        let ndc = Vec2::new(
            2.0 * film.x / self.size.x - 1.0,
            1.0 - 2.0 * film.y / self.size.y,
        );
        let d = self.forward
            + self.right * (ndc.x * self.tan_half.x)
            + self.up * (ndc.y * self.tan_half.y);
        d.normalize()
    }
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
}
