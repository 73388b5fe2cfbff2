//! The plain scene and camera descriptions: exactly what the TOML files say, nothing loaded.
//!
//! Every struct denies unknown keys, so a misspelled key is an error at its line. Tables keep
//! their spans ([`Spanned`]) so that later semantic errors can name their line too. The format
//! is documented in `docs/scene-format.md`.
use serde::Deserialize;
use std::collections::BTreeMap;
use toml::Spanned;

/// A whole scene file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneDesc {
    /// The default camera file, relative to the scene file.
    pub camera: Option<Spanned<String>>,
    /// Default render settings; command-line flags override them.
    #[serde(default)]
    pub render: RenderDesc,
    /// An optional environment seen by rays that leave the scene: a constant radiance or a map.
    pub environment: Option<Spanned<EnvironmentDesc>>,
    /// Named materials, referred to by objects.
    #[serde(default)]
    pub materials: BTreeMap<String, Spanned<MaterialDesc>>,
    /// Named textures, referred to by material colours.
    #[serde(default)]
    pub textures: BTreeMap<String, Spanned<TextureDesc>>,
    /// Named mesh files, loaded once and shared by every object that names them.
    #[serde(default)]
    pub meshes: BTreeMap<String, Spanned<MeshDesc>>,
    /// The shapes of the scene.
    #[serde(default)]
    pub objects: Vec<Spanned<ObjectDesc>>,
    /// Point, spot and directional lights (area lights are emissive objects).
    #[serde(default)]
    pub lights: Vec<Spanned<LightDesc>>,
    /// Marks a scene with a closed-form image (`distray converge --analytic`); rendering
    /// ignores it.
    pub analytic: Option<Spanned<AnalyticDesc>>,
}

/// `[analytic]`: which closed form the scene's image has (see `study::analytic`).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnalyticDesc {
    pub case: AnalyticCase,
}

/// The analytic cases.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AnalyticCase {
    /// Convex diffuse objects under a constant environment: ρ·L (path tracing, depth ≥ 2).
    Furnace,
    /// A diffuse surface under point lights, nothing in between: ρ/π · I cos θ / r².
    PointOverPlane,
    /// A diffuse receiver under spherical area lights wholly above its horizon:
    /// ρ L R² cos θ / d².
    SphereLight,
    /// Inside a diffuse sphere with a point light at its centre: ρE/π · Σ ρᵏ.
    InteriorSphere,
}

/// `[render]`: the scene's default settings.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RenderDesc {
    pub width: Option<u32>,
    pub height: Option<u32>,
    pub spp: Option<u32>,
    pub integrator: Option<IntegratorKind>,
    pub max_depth: Option<u32>,
    pub seed: Option<u64>,
}

/// The integrators.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, serde::Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum IntegratorKind {
    /// The original system's kind: direct light plus perfect specular chains.
    Whitted,
    /// An unbiased path tracer with next-event estimation and MIS.
    Path,
    /// A benchmark of distribution itself: every sample is 1 and no ray is traced, so a
    /// render measures what the server can hand out and collect.
    #[value(hide = true)]
    Constant,
}

impl IntegratorKind {
    /// The name used in files, flags and statistics.
    pub fn name(self) -> &'static str {
        match self {
            IntegratorKind::Whitted => "whitted",
            IntegratorKind::Path => "path",
            IntegratorKind::Constant => "constant",
        }
    }
}

/// `[environment]`: exactly one of a constant `radiance` or an equirectangular map `file`
/// (see `light::envmap`), the map with an optional `rotation` (degrees about world +y),
/// `scale` (a radiance multiplier, default 1) and Whitted `samples` (default 1).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentDesc {
    pub radiance: Option<[f32; 3]>,
    /// An `.exr` or `.hdr` file, relative to the scene file.
    pub file: Option<String>,
    pub rotation: Option<f64>,
    pub scale: Option<f32>,
    pub samples: Option<u32>,
}

/// The material types.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MaterialKind {
    Diffuse,
    Mirror,
    Metal,
    Dielectric,
    /// The glTF 2.0 metallic-roughness material (`material::Pbr`).
    Pbr,
}

/// `[materials.NAME]`: one flat table whose `type` says which keys apply.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialDesc {
    #[serde(rename = "type")]
    pub kind: MaterialKind,
    pub albedo: Option<ColorDesc>,
    pub reflectance: Option<ColorDesc>,
    pub roughness: Option<f32>,
    pub ior: Option<f32>,
    pub tint: Option<ColorDesc>,
    /// Opaque materials reflect on both faces unless this is `false`; then back faces are
    /// black, as Mitsuba 3's BSDFs are without a `twosided` wrapper.
    pub two_sided: Option<bool>,
    /// A tangent-space normal map: the name of an image texture, read as linear data.
    pub normal_map: Option<String>,
    /// The normal map's strength (glTF's `normalTexture.scale`): the map's tangent-space x and
    /// y are multiplied by it before normalising; default 1.
    pub normal_scale: Option<f32>,
    /// A bump map: the name of any texture, whose luminance is the height.
    pub bump: Option<String>,
    /// Height per unit of UV (image and checker) or of world space (noise); default 1.
    pub bump_strength: Option<f32>,
    /// `pbr`: the base colour (diffuse albedo, metal F0, transmission tint).
    pub base_color: Option<ColorDesc>,
    /// `pbr`: 0 dielectric to 1 metal.
    pub metallic: Option<f32>,
    /// `pbr`: the `KHR_materials_specular` factor and colour.
    pub specular: Option<f32>,
    pub specular_color: Option<[f32; 3]>,
    /// `pbr`: the `KHR_materials_transmission` factor.
    pub transmission: Option<f32>,
    /// `pbr`: an image texture (linear data) whose G channel multiplies `roughness` and B
    /// channel `metallic`, as glTF's `metallicRoughnessTexture`.
    pub metallic_roughness: Option<String>,
    /// Coverage (glTF's alpha): `"mask"` (a ray goes through where coverage is under
    /// `alpha_cutoff`) or `"blend"` (through with probability 1 − coverage). Any type.
    pub alpha_mode: Option<String>,
    /// Coverage factor in [0, 1] (default 1), times `alpha_map`'s alpha channel if given.
    pub alpha: Option<f32>,
    /// The name of an image texture whose alpha channel is the coverage.
    pub alpha_map: Option<String>,
    /// `"mask"`'s cutoff (default 0.5).
    pub alpha_cutoff: Option<f32>,
}

/// A material colour: an RGB constant, or the name of a texture.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum ColorDesc {
    Rgb([f32; 3]),
    Texture(String),
}

/// The texture types.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TextureKind {
    /// A PNG or JPEG file, sRGB-decoded, on the surface's UVs.
    Image,
    /// Two colours in a checkerboard on the surface's UVs.
    Checker,
    /// Perlin turbulence in world space, between two colours.
    Turbulence,
    /// Marble veins from turbulence in world space, between two colours.
    Marble,
}

/// `[textures.NAME]`: one flat table; which keys apply depends on `type`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TextureDesc {
    #[serde(rename = "type")]
    pub kind: TextureKind,
    /// Image: the file, relative to the scene file (spaces allowed).
    pub file: Option<String>,
    /// Image: `"repeat"` (default) or `"clamp"`.
    pub wrap: Option<String>,
    /// UV repeats (image, checker) or world frequency (turbulence, marble).
    pub scale: Option<f32>,
    /// Image: a colour in [0, 1] that multiplies every texel (default white), as a glTF
    /// material's factor multiplies its texture.
    pub tint: Option<[f32; 3]>,
    /// Checker: the colours of even and odd squares.
    pub even: Option<[f32; 3]>,
    pub odd: Option<[f32; 3]>,
    /// Turbulence and marble: the colours at 0 and 1.
    pub low: Option<[f32; 3]>,
    pub high: Option<[f32; 3]>,
    /// Turbulence and marble: noise octaves (default 6).
    pub octaves: Option<u32>,
    /// Marble: stripes per world unit along x (default 1) and turbulence amplitude (default 5).
    pub frequency: Option<f32>,
    pub amplitude: Option<f32>,
    /// Turbulence and marble: the seed of the noise permutation [default: the scene's
    /// `[render] seed`, else 0]. The same seed gives the same noise on every machine.
    pub seed: Option<u64>,
}

/// `[meshes.NAME]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshDesc {
    /// OBJ or PLY file, relative to the scene file.
    pub file: String,
}

/// The shape types.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ShapeKind {
    Sphere,
    Quad,
    Plane,
    Mesh,
    /// A whole glTF scene (`file`), placed by `transform`: its meshes, materials and lights.
    Gltf,
}

impl ShapeKind {
    pub fn name(self) -> &'static str {
        match self {
            ShapeKind::Sphere => "sphere",
            ShapeKind::Quad => "quad",
            ShapeKind::Plane => "plane",
            ShapeKind::Mesh => "mesh",
            ShapeKind::Gltf => "gltf",
        }
    }
}

/// `[[objects]]`: a shape with a material, an optional emission and an optional transform.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectDesc {
    #[serde(rename = "type")]
    pub kind: ShapeKind,
    /// An optional name, shown by `distray info`.
    pub name: Option<String>,
    /// A `[materials]` name. An OBJ mesh object may leave it out to take the materials of
    /// its `.mtl` library.
    pub material: Option<String>,
    /// Emitted radiance: makes the object an area light.
    pub emission: Option<[f32; 3]>,
    /// A `[textures]` name (sRGB) multiplying `emission` at the surface's UV.
    pub emission_map: Option<String>,
    /// Emit from both faces (default: the front face only).
    pub two_sided: Option<bool>,
    /// Light samples per shading point for the Whitted integrator (default 1).
    pub samples: Option<u32>,
    /// Applied in the listed order: the first operation acts first.
    pub transform: Option<Vec<TransformOp>>,
    // sphere
    /// Points (`center`, `corner`, `point`) are read as f64 (see [`TransformOp`]).
    pub center: Option<[f64; 3]>,
    pub radius: Option<f32>,
    // quad
    pub corner: Option<[f64; 3]>,
    pub edge_u: Option<[f32; 3]>,
    pub edge_v: Option<[f32; 3]>,
    // plane
    pub point: Option<[f64; 3]>,
    pub normal: Option<[f32; 3]>,
    // mesh
    /// A name from `[meshes]` (shared, instanced) ...
    pub mesh: Option<String>,
    /// ... or a file of its own, relative to the scene file.
    pub file: Option<String>,
}

/// A number of a file as f64, for points: a decimal that is the shortest form of an f32 (as
/// `3.9` or `1e-4`, which an f32 prints as) is read as that f32, exactly as the files were read
/// in f32 before; any other (`20000003.9`, whose f32 is 20000004) as the nearest f64. So a
/// scene near the origin loads the same numbers as before, a file written from f32 values
/// scaled by a power of two stays exactly scaled, and a point far from the origin keeps the
/// fraction f32 would lose.
pub fn read_f64(v: f64) -> f64 {
    let f = v as f32;
    if f.is_finite() && format!("{f}").parse::<f64>() == Ok(v) {
        f as f64
    } else {
        v
    }
}

/// [`read_f64`] for each coordinate.
pub fn read_point(p: [f64; 3]) -> glam::DVec3 {
    glam::DVec3::from(p.map(read_f64))
}

/// One transform operation. Read as f64 and composed in f64 with the map into render space,
/// then rounded to f32 once: a translation of 2e7 keeps its fraction (f32's spacing there is
/// 2).
#[derive(Clone, Debug, Deserialize)]
#[serde(rename_all = "lowercase", deny_unknown_fields)]
pub enum TransformOp {
    Translate([f64; 3]),
    Rotate {
        axis: [f64; 3],
        degrees: f64,
    },
    Scale(ScaleArg),
    /// A row-major 4×4 affine matrix (the last row must be 0 0 0 1).
    Matrix([[f64; 4]; 4]),
}

/// A uniform or per-axis scale.
#[derive(Clone, Debug, Deserialize)]
#[serde(untagged)]
pub enum ScaleArg {
    Uniform(f64),
    PerAxis([f64; 3]),
}

/// The light types that are not shapes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LightKind {
    Point,
    /// A point whose light falls off between two cones (glTF's spot light).
    Spot,
    /// Light from infinitely far along one direction (glTF's directional light).
    Directional,
}

impl LightKind {
    /// The name used in files and messages.
    pub fn name(self) -> &'static str {
        match self {
            LightKind::Point => "point",
            LightKind::Spot => "spot",
            LightKind::Directional => "directional",
        }
    }
}

/// `[[lights]]`: one flat table whose `type` says which keys apply.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightDesc {
    #[serde(rename = "type")]
    pub kind: LightKind,
    /// Point and spot: read as f64, rounded once in render space.
    pub position: Option<[f64; 3]>,
    /// Point and spot: radiant intensity in W/sr per channel (a spot's, on its axis).
    pub intensity: Option<[f32; 3]>,
    /// Spot: the axis the light shines along; directional: the direction the light travels.
    pub direction: Option<[f32; 3]>,
    /// Spot: a point the axis passes through, instead of `direction` (read as f64).
    pub look_at: Option<[f64; 3]>,
    /// Spot: the angle from the axis where the falloff begins, degrees (default 0).
    pub inner_cone: Option<f32>,
    /// Spot: the angle from the axis where the falloff ends, degrees (default 45).
    pub outer_cone: Option<f32>,
    /// Directional: irradiance on a surface facing the light, W/m² per channel.
    pub irradiance: Option<[f32; 3]>,
}

/// Which image axis the field of view spans.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FovAxis {
    X,
    Y,
    #[default]
    Smaller,
    Larger,
}

/// The camera types.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CameraKind {
    /// A pinhole, or a thin lens when `aperture_radius` > 0.
    #[default]
    Perspective,
    /// Parallel rays along the viewing direction (glTF's orthographic camera).
    Orthographic,
}

impl CameraKind {
    /// The name used in files and messages.
    pub fn name(self) -> &'static str {
        match self {
            CameraKind::Perspective => "perspective",
            CameraKind::Orthographic => "orthographic",
        }
    }
}

/// A camera file, its points read as f64 (render space's origin is its `position`, so a
/// camera at 2e7 keeps its fraction). The keys of one type only keep their spans, so a key
/// that does not apply is an error at its line.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraFile {
    #[serde(rename = "type", default)]
    pub kind: CameraKind,
    pub position: [f64; 3],
    pub look_at: [f64; 3],
    pub up: [f32; 3],
    /// Perspective (required): full field of view in degrees.
    pub fov: Option<Spanned<f32>>,
    /// Perspective: the image axis `fov` spans (default `smaller`).
    pub fov_axis: Option<Spanned<FovAxis>>,
    /// Perspective: the thin lens's radius in world units (default 0, a pinhole).
    pub aperture_radius: Option<Spanned<f32>>,
    /// Perspective: the distance in focus, along the viewing direction, in world units
    /// (default: the distance from `position` to `look_at`).
    pub focus_distance: Option<Spanned<f32>>,
    /// Orthographic: half the view's width in world units (glTF's `xmag`).
    pub xmag: Option<Spanned<f32>>,
    /// Orthographic: half the view's height in world units (glTF's `ymag`).
    pub ymag: Option<Spanned<f32>>,
}

impl CameraFile {
    /// The camera with its points rounded to f32 where they are (world space).
    pub fn to_desc(&self) -> CameraDesc {
        self.with_points(
            self.position.map(|v| v as f32),
            self.look_at.map(|v| v as f32),
            1.0,
        )
    }

    /// The camera with `position` and `look_at` replaced and its lengths (aperture radius,
    /// focus distance, `xmag`, `ymag`) multiplied by `scale` (render space's, a power of two,
    /// so exactly).
    pub fn with_points(&self, position: [f32; 3], look_at: [f32; 3], scale: f64) -> CameraDesc {
        let len =
            |v: &Option<Spanned<f32>>| v.as_ref().map(|v| (*v.get_ref() as f64 * scale) as f32);
        CameraDesc {
            kind: self.kind,
            position,
            look_at,
            up: self.up,
            fov: self.fov.as_ref().map_or(0.0, |f| *f.get_ref()),
            fov_axis: self
                .fov_axis
                .as_ref()
                .map_or_else(FovAxis::default, |a| *a.get_ref()),
            aperture_radius: len(&self.aperture_radius).unwrap_or(0.0),
            focus_distance: len(&self.focus_distance),
            xmag: len(&self.xmag),
            ymag: len(&self.ymag),
        }
    }
}

/// A camera as [`crate::scene::Camera`] takes it: in f32, in render space once loaded.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraDesc {
    #[serde(rename = "type", default)]
    pub kind: CameraKind,
    pub position: [f32; 3],
    pub look_at: [f32; 3],
    pub up: [f32; 3],
    /// Perspective: full field of view in degrees.
    #[serde(default)]
    pub fov: f32,
    #[serde(default)]
    pub fov_axis: FovAxis,
    /// Perspective: the thin lens's radius; 0 is a pinhole.
    #[serde(default)]
    pub aperture_radius: f32,
    /// Perspective: the distance in focus (default: the distance to `look_at`).
    #[serde(default)]
    pub focus_distance: Option<f32>,
    /// Orthographic: half the view's width and height; one of them may be left out, and is
    /// then the other times the image's aspect (square pixels).
    #[serde(default)]
    pub xmag: Option<f32>,
    #[serde(default)]
    pub ymag: Option<f32>,
}
