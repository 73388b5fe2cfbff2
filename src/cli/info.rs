//! `distray info`.
use crate::scene::load_scene;
use anyhow::Result;
use std::path::Path;

pub fn run(scene: &Path, camera: Option<&Path>, json: bool) -> Result<()> {
    let loaded = load_scene(scene, camera)?;
    let i = &loaded.scene.info;
    if json {
        println!("{}", serde_json::to_string_pretty(i)?);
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
        "triangles:  {} stored, {} rendered (with instances)",
        i.unique_triangles, i.instanced_triangles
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
        "lights:     {} point, {} area{}",
        i.point_lights,
        i.area_lights,
        if i.environment {
            ", constant environment"
        } else {
            ""
        }
    );
    println!("BVH build:  {:.3} s", i.bvh_build_seconds);
    for a in &i.assets {
        println!("asset:      {a}");
    }
    Ok(())
}
