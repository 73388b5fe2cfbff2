//! Bit-identical output whatever the number of threads, across runs, PNG and EXR alike.
mod common;
use common::*;
use std::process::Command;

fn distray() -> Command {
    Command::new(env!("CARGO_BIN_EXE_distray"))
}

fn render_cli(scene: &str, out: &std::path::Path, extra: &[&str]) {
    let st = distray()
        .args([
            "render", scene, "--quiet", "--size", "64x48", "--spp", "9", "-o",
        ])
        .arg(out)
        .args(extra)
        .status()
        .unwrap();
    assert!(st.success());
}

#[test]
fn threads_and_reruns_change_no_byte() {
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cornell.toml");
    let d = temp_dir("determinism");
    for integrator in ["path", "whitted"] {
        for ext in ["exr", "png"] {
            let a = d.join(format!("{integrator}-t1.{ext}"));
            let b = d.join(format!("{integrator}-t2.{ext}"));
            let c = d.join(format!("{integrator}-t2-again.{ext}"));
            render_cli(scene, &a, &["--threads", "1", "--integrator", integrator]);
            render_cli(scene, &b, &["--threads", "2", "--integrator", integrator]);
            render_cli(scene, &c, &["--threads", "2", "--integrator", integrator]);
            let (ba, bb, bc) = (
                std::fs::read(&a).unwrap(),
                std::fs::read(&b).unwrap(),
                std::fs::read(&c).unwrap(),
            );
            assert!(ba == bb, "{integrator} {ext}: --threads 1 and 2 differ");
            assert!(bb == bc, "{integrator} {ext}: two runs differ");
        }
    }
    // A different seed does change the image: the test above can fail.
    let e = d.join("seed1.exr");
    render_cli(scene, &e, &["--threads", "2", "--seed", "1"]);
    assert_ne!(
        std::fs::read(&e).unwrap(),
        std::fs::read(d.join("path-t2.exr")).unwrap()
    );
}

#[test]
fn the_film_is_identical_for_any_thread_count() {
    let scene = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cornell.toml"));
    let (_, _, f1, _) = render(scene, 1, |s| {
        s.width = 40;
        s.height = 40;
        s.spp = 4;
    });
    let (_, _, f3, _) = render(scene, 3, |s| {
        s.width = 40;
        s.height = 40;
        s.spp = 4;
    });
    assert!(
        f1.pixels == f3.pixels,
        "sums and sums of squares must match bit for bit"
    );
}
