//! The cameras against closed forms: a thin lens images a small flat emitter off its plane of
//! focus as the emitter convolved with a disc of radius A·|d − f|/(d·f) (image-plane units at
//! unit distance), and an orthographic camera images an object at the same size at every
//! distance, its size / (2·xmag) × width pixels across. And the camera keys are checked per
//! type, each error at its line.
use crate::common;
use common::*;
use distray::image::RgbImage;
use distray::render::Settings;

/// An emissive square (radiance 1, facing +z) of half-side `h` centred at (`x`, 0, −`d`),
/// nothing else; the renders see the emitter only (max_depth 1).
fn emitter_scene(size: (u32, u32), spp: u32, h: f64, x: f64, d: f64) -> String {
    scene_file(
        size.0,
        size.1,
        spp,
        &["integrator = \"path\"", "max_depth = 1"],
    )
    .diffuse("black", "[0, 0, 0]")
    .quad(
        &format!("[{:?}, {:?}, {:?}]", x - h, -h, -d),
        &format!("[{:?}, 0, 0]", 2.0 * h),
        &format!("[0, {:?}, 0]", 2.0 * h),
        "black",
        &["emission = [1, 1, 1]"],
    )
    .text()
}

fn image(tag: &str, scene: &str, camera: &str) -> (RgbImage, Settings) {
    let path = write_scene(tag, scene, camera);
    let (_, s, film, stats) = render(&path, 2, |_| {});
    assert_eq!(stats.dist.nan_samples, 0);
    (film.image(s.spp).unwrap(), s)
}

/// The weighted mean squared distance of the lit pixels (their centres) from their centroid,
/// in pixels², and the weights' sum (green channel).
fn second_moment(img: &RgbImage) -> (f64, f64) {
    let (mut w, mut cx, mut cy) = (0.0, 0.0, 0.0);
    let at = |i: usize| {
        (
            (i as u32 % img.width) as f64 + 0.5,
            (i as u32 / img.width) as f64 + 0.5,
        )
    };
    for (i, p) in img.pixels.iter().enumerate() {
        let (x, y) = at(i);
        let v = p[1] as f64;
        w += v;
        cx += v * x;
        cy += v * y;
    }
    let (cx, cy) = (cx / w, cy / w);
    let mut m = 0.0;
    for (i, p) in img.pixels.iter().enumerate() {
        let (x, y) = at(i);
        m += p[1] as f64 * ((x - cx).powi(2) + (y - cy).powi(2));
    }
    (m / w, w)
}

#[test]
fn a_thin_lens_blurs_a_point_off_the_plane_of_focus_into_a_disc_of_the_thin_lens_radius() {
    // A square of side 0.2 at d = 4, a lens of radius A = 0.4, a 64-pixel-wide 40° view.
    let (width, fov, a, d, h) = (64u32, 40.0f64, 0.4, 4.0, 0.1);
    let px_per_unit = width as f64 / 2.0 / (fov.to_radians() / 2.0).tan();
    // The square's perspective image (side 2h/d) has a second moment of side²/12 per axis,
    // the box filter adds 1/12 per axis, and the blur disc of radius R adds R²/2: second
    // moments add under convolution.
    let side = 2.0 * h / d * px_per_unit;
    let fixed = 2.0 * side * side / 12.0 + 2.0 / 12.0;
    let scene = emitter_scene((width, width), 1024, h, 0.0, d);
    for focus in [None, Some(2.0), Some(8.0)] {
        let f = focus.unwrap_or(d);
        let cam = format!(
            "position = [0, 0, 0]\nlook_at = [0, 0, {:?}]\nup = [0, 1, 0]\nfov = {fov}\naperture_radius = {a}\n{}",
            -d,
            focus.map_or(String::new(), |f| format!("focus_distance = {f}\n"))
        );
        let (img, _) = image("thinlens", &scene, &cam);
        let (m, total) = second_moment(&img);
        // The lit area is the square's, whatever the blur.
        assert!(
            (total - side * side).abs() < 0.02 * side * side,
            "focus {f}: total {total}, square {}",
            side * side
        );
        let blur = a * (d - f).abs() / (d * f) * px_per_unit;
        let measured = (2.0 * (m - fixed)).max(0.0).sqrt();
        // Within a tenth of a pixel of the blur radius (8.8 px at f = 2, 4.4 at f = 8, 0 in
        // focus): the second moment to a fifth of a pixel².
        assert!(
            (m - fixed - blur * blur / 2.0).abs() < 0.2_f64.max(0.1 * blur),
            "focus {f}: blur radius {measured:.3} px, want {blur:.3} (moment {m:.3})"
        );
        if blur > 0.0 {
            assert!(
                (measured - blur).abs() < 0.1,
                "focus {f}: {measured:.3} px, want {blur:.3}"
            );
        }
    }
}

#[test]
fn an_orthographic_camera_images_an_object_at_one_size_at_every_distance() {
    // A square of side 1 (offset off the pixel grid) seen with xmag 2 on a 64-pixel-wide
    // image: 1 / 4 × 64 = 16 pixels across at any distance; ymag follows the square image.
    let (width, xmag, h) = (64u32, 2.0, 0.5);
    let want = 2.0 * h / (2.0 * xmag) * width as f64;
    let cam = format!(
        "type = \"orthographic\"\nposition = [0, 0, 0]\nlook_at = [0, 0, -1]\nup = [0, 1, 0]\nxmag = {xmag}\n"
    );
    for d in [2.0, 20.0, 300.0] {
        let scene = emitter_scene((width, width), 64, h, 0.0371, d);
        let (img, _) = image("ortho", &scene, &cam);
        let total: f64 = img.pixels.iter().map(|p| p[1] as f64).sum();
        assert!(
            (total - want * want).abs() < 1.0,
            "at {d}: area {total} px², want {}",
            want * want
        );
        // The middle row: the width in pixels.
        let row = width as usize / 2;
        let across: f64 = img.pixels[row * width as usize..(row + 1) * width as usize]
            .iter()
            .map(|p| p[1] as f64)
            .sum();
        assert!(
            (across - want).abs() < 0.1,
            "at {d}: {across} px across, want {want}"
        );
    }
}

#[test]
fn camera_keys_that_do_not_apply_are_errors_at_their_line() {
    let scene = emitter_scene((8, 8), 1, 0.5, 0.0, 2.0);
    for (camera, needles) in [
        (
            "type = \"orthographic\"\nposition = [0, 0, 0]\nlook_at = [0, 0, -1]\nup = [0, 1, 0]\nxmag = 1\nfov = 40\n",
            &["camera.toml:6:", "orthographic", "`fov`"][..],
        ),
        (
            "position = [0, 0, 0]\nlook_at = [0, 0, -1]\nup = [0, 1, 0]\nfov = 40\nymag = 1\n",
            &["camera.toml:5:", "perspective", "`ymag`"],
        ),
        (
            "position = [0, 0, 0]\nlook_at = [0, 0, -1]\nup = [0, 1, 0]\n",
            &["camera.toml", "needs `fov`"],
        ),
        (
            "type = \"orthographic\"\nposition = [0, 0, 0]\nlook_at = [0, 0, -1]\nup = [0, 1, 0]\n",
            &["camera.toml", "`xmag` or `ymag`"],
        ),
        (
            "position = [0, 0, 0]\nlook_at = [0, 0, -1]\nup = [0, 1, 0]\nfov = 40\naperture_radius = -1\n",
            &["camera.toml:5:", "aperture_radius"],
        ),
        (
            "position = [0, 0, 0]\nlook_at = [0, 0, -1]\nup = [0, 1, 0]\nfov = 40\nfocus_distance = 0\n",
            &["camera.toml:5:", "focus_distance"],
        ),
        (
            "type = \"orthographic\"\nposition = [0, 0, 0]\nlook_at = [0, 0, -1]\nup = [0, 1, 0]\nxmag = -2\n",
            &["camera.toml:5:", "xmag"],
        ),
    ] {
        let msg = load_error("camkeys", &scene, camera);
        assert!(
            needles.iter().all(|n| msg.contains(n)),
            "{needles:?}: {msg}"
        );
    }
}
