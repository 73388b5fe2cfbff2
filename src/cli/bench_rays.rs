//! `distray bench-rays` (hidden): BVH build time and single-threaded rays/s on a mesh, for the
//! side-by-side with Embree in `scripts/bench.sh`. The rays file is raw little-endian f32,
//! six per ray: origin then direction.
use crate::geometry::Mesh;
use crate::mesh::load_mesh;
use anyhow::{Context, Result, bail};
use glam::Vec3A;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct BenchRaysArgs {
    /// Mesh file (OBJ or PLY).
    pub mesh: PathBuf,
    /// Ray files.
    pub rays: Vec<PathBuf>,
}

pub fn run(a: BenchRaysArgs) -> Result<()> {
    let data = load_mesh(&a.mesh)?;
    let tris = data.triangles.len();
    let mesh = Mesh::new(data)?;
    println!(
        "{{\"renderer\":\"distray\",\"kind\":\"build\",\"triangles\":{tris},\"build_seconds\":{:.6}}}",
        mesh.build_seconds
    );
    for path in &a.rays {
        let bytes =
            std::fs::read(path).with_context(|| format!("{}: cannot read", path.display()))?;
        if bytes.len() % 24 != 0 {
            bail!(
                "{}: {} bytes is not a whole number of 24-byte rays",
                path.display(),
                bytes.len()
            );
        }
        let f: Vec<f32> = bytes
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        let rays: Vec<(Vec3A, Vec3A)> = f
            .chunks_exact(6)
            .map(|r| (Vec3A::new(r[0], r[1], r[2]), Vec3A::new(r[3], r[4], r[5])))
            .collect();
        let isa = crate::render::isa::current();
        let start = std::time::Instant::now();
        let hits = isa.run(Trace {
            mesh: &mesh,
            rays: &rays,
        });
        let s = start.elapsed().as_secs_f64();
        let kind = path.file_stem().and_then(|s| s.to_str()).unwrap_or("rays");
        println!(
            "{{\"renderer\":\"distray\",\"kind\":\"{kind}\",\"rays\":{},\"seconds\":{s:.6},\"rays_per_second\":{:.1},\"hits\":{hits},\"isa\":\"{isa}\"}}",
            rays.len(),
            rays.len() as f64 / s
        );
    }
    Ok(())
}

/// The timed loop, as the level's entry takes it: the rays that hit something.
struct Trace<'a> {
    mesh: &'a crate::geometry::Mesh,
    rays: &'a [(Vec3A, Vec3A)],
}

impl crate::render::isa::Kernel for Trace<'_> {
    type Output = u64;
    #[inline(always)]
    fn run(self) -> u64 {
        let mut hits = 0u64;
        for (o, d) in self.rays {
            hits += self.mesh.intersect(*o, *d, f32::INFINITY).is_some() as u64;
        }
        hits
    }
}
