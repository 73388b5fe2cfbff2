//! `distray info`.
use crate::scene::load_scene;
use anyhow::Result;
use std::path::Path;

/// What `info --json` prints: the scene's contents and what loading it cost.
#[derive(serde::Serialize)]
struct Report<'a> {
    #[serde(flatten)]
    info: &'a crate::scene::render_scene::SceneInfo,
    /// Parsing, loading assets and building every structure.
    load_seconds: f64,
    /// This process's resident memory once the scene is built (Linux; 0 elsewhere).
    resident_bytes: u64,
}

/// `VmRSS` of /proc/self/status, in bytes.
fn resident_bytes() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("VmRSS:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
        })
        .map_or(0, |kb| kb * 1024)
}

pub fn run(scene: &Path, camera: Option<&Path>, json: bool) -> Result<()> {
    let start = std::time::Instant::now();
    let loaded = load_scene(scene, camera)?;
    loaded.print_warnings();
    let load_seconds = start.elapsed().as_secs_f64();
    let resident = resident_bytes();
    let i = &loaded.scene.info;
    if json {
        let r = Report {
            info: i,
            load_seconds,
            resident_bytes: resident,
        };
        println!("{}", serde_json::to_string_pretty(&r)?);
        return Ok(());
    }
    println!("scene:      {}", loaded.scene_path.display());
    println!("camera:     {}", loaded.camera_path.display());
    println!(
        "objects:    {} ({} spheres, {} quads, {} planes, {} meshes)",
        i.objects, i.spheres, i.quads, i.planes, i.mesh_objects
    );
    println!(
        "meshes:     {} distinct BVHs, {} instanced across {} instances",
        i.distinct_meshes, i.instanced_meshes, i.instances
    );
    println!(
        "triangles:  {} stored, {} rendered (with instances), {} skipped (NaN or zero area)",
        i.unique_triangles, i.instanced_triangles, i.skipped_triangles
    );
    println!("materials:  {}", i.materials.join(", "));
    println!(
        "textures:   {}",
        if i.textures.is_empty() {
            "none".to_string()
        } else {
            i.textures.join(", ")
        }
    );
    println!(
        "lights:     {} point, {} spot, {} directional, {} area{}",
        i.point_lights,
        i.spot_lights,
        i.directional_lights,
        i.area_lights,
        match &i.environment {
            Some(e) => format!(", environment {e}"),
            None => String::new(),
        }
    );
    println!("BVH build:  {:.3} s", i.bvh_build_seconds);
    if !i.left_out.is_empty() {
        println!("left out:   {}", i.left_out.join(", "));
    }
    println!(
        "load:       {:.3} s, {:.1} MiB resident",
        load_seconds,
        resident as f64 / (1 << 20) as f64
    );
    for a in &i.assets {
        println!("asset:      {a}");
    }
    Ok(())
}
