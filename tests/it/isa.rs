//! The same bytes on every instruction-set level: every integrator renders scenes that cover
//! every shape, material and light kind at each level this CPU has (`DISTRAY_ISA`), and the
//! images equal the scalar level's byte for byte. Unknown and missing levels are refused.
use crate::common;
use common::cli::{ROOT, read};
use common::*;

/// The levels this machine can run, from the library (scalar first).
fn levels() -> Vec<&'static str> {
    distray::render::Isa::available()
        .into_iter()
        .map(|i| i.name())
        .collect()
}

fn render_at(isa: &str, scene: &str, integrator: &str, out: &std::path::Path) -> String {
    let stats = out.with_extension("json");
    assert_succeeds(
        distray_cmd(300)
            .current_dir(ROOT)
            .env("DISTRAY_ISA", isa)
            .args(["render", scene, "--quiet", "--size", "48x36", "--spp", "4"])
            .args(["--integrator", integrator, "--threads", "2", "-o"])
            .arg(out)
            .arg("--stats")
            .arg(&stats),
        &format!("{isa} {scene} {integrator}"),
    );
    String::from_utf8(read(&stats)).unwrap()
}

#[test]
fn every_level_renders_the_same_bytes() {
    let levels = levels();
    assert!(levels.contains(&"scalar"));
    let d = temp_dir("isa");
    // Meshes and an area light; instances, textures, point lights and metal; spheres, glass,
    // bump maps and mirrors; large instanced PLY meshes.
    for scene in [
        "scenes/cornell.toml",
        "scenes/dist_texture_test.toml",
        "scenes/plexi_bump.toml",
        "scenes/ply.toml",
    ] {
        for integrator in ["path", "whitted"] {
            let name = |isa: &str| {
                let stem = std::path::Path::new(scene).file_stem().unwrap();
                d.join(format!("{}-{integrator}-{isa}.exr", stem.to_string_lossy()))
            };
            let mut images = Vec::new();
            for isa in &levels {
                let stats = render_at(isa, scene, integrator, &name(isa));
                assert!(
                    stats.contains(&format!("\"isa\": \"{isa}\"")),
                    "--stats names the level: {stats}"
                );
                images.push(read(&name(isa)));
            }
            for (isa, img) in levels.iter().zip(&images) {
                assert!(
                    *img == images[0],
                    "{scene} {integrator}: {isa} differs from scalar"
                );
            }
        }
    }
    // The comparison can fail: another seed changes the bytes.
    let other = d.join("seed.exr");
    let flags = [
        "--size",
        "48x36",
        "--spp",
        "4",
        "--integrator",
        "whitted",
        "--seed",
        "9",
    ];
    cli_render("scenes/cornell.toml", &other, &flags);
    assert!(read(&other) != read(&d.join("cornell-whitted-scalar.exr")));
}

#[test]
fn unknown_and_missing_levels_are_errors() {
    // `distray info` at `level`, which must fail; returns its stderr.
    let refused = |level: &str| {
        let o = distray_cmd(60)
            .current_dir(ROOT)
            .env("DISTRAY_ISA", level)
            .args(["info", "scenes/cornell.toml"])
            .output()
            .unwrap();
        assert!(!o.status.success());
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let err = refused("neon");
    assert!(
        err.contains("DISTRAY_ISA=\"neon\" is not a level: use scalar, sse2, avx2 or avx512"),
        "{err}"
    );
    // A level this CPU lacks is refused, naming what it has.
    if let Some(missing) = ["avx2", "avx512"]
        .into_iter()
        .find(|l| !levels().contains(l))
    {
        let err = refused(missing);
        assert!(
            err.contains(&format!("this CPU does not have {missing}")),
            "{err}"
        );
    }
}
