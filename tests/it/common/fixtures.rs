//! Scene-file fixtures: the tables the tests' scenes are made of, each written once. Vectors
//! and numbers are passed as TOML text, so a scene reads as its file would.

/// A scene file's text, table by table (each followed by a blank line).
#[derive(Default)]
pub struct SceneText(String);

/// A scene whose `[render]` table has a size, samples per pixel and `extra` lines
/// (`integrator = "whitted"`, `max_depth = 8`).
pub fn scene_file(width: u32, height: u32, spp: u32, extra: &[&str]) -> SceneText {
    let size = [
        format!("width = {width}"),
        format!("height = {height}"),
        format!("spp = {spp}"),
    ];
    let size: Vec<&str> = size.iter().map(String::as_str).collect();
    SceneText(String::new()).table("[render]", &[&size[..], extra].concat())
}

impl SceneText {
    /// A table `header` of `lines`.
    pub fn table(mut self, header: &str, lines: &[&str]) -> SceneText {
        self.0 += header;
        self.0.push('\n');
        for l in lines {
            self.0 += l;
            self.0.push('\n');
        }
        self.0.push('\n');
        self
    }

    /// Text as it stands: tables written out elsewhere.
    pub fn raw(mut self, text: &str) -> SceneText {
        self.0 += text;
        self.0.push('\n');
        self
    }

    /// A constant environment of `radiance`.
    pub fn environment(self, radiance: &str) -> SceneText {
        self.table("[environment]", &[&format!("radiance = {radiance}")])
    }

    /// A material `name` of type `kind`, with `lines`.
    pub fn material(self, name: &str, kind: &str, lines: &[&str]) -> SceneText {
        let kind = format!("type = \"{kind}\"");
        self.table(
            &format!("[materials.{name}]"),
            &[&[&kind[..]], lines].concat(),
        )
    }

    /// A diffuse material `name` of `albedo`.
    pub fn diffuse(self, name: &str, albedo: &str) -> SceneText {
        self.material(name, "diffuse", &[&format!("albedo = {albedo}")])
    }

    /// A dielectric material `name` of index `ior`.
    pub fn dielectric(self, name: &str, ior: &str) -> SceneText {
        self.material(name, "dielectric", &[&format!("ior = {ior}")])
    }

    /// An object of type `kind`, with `lines`.
    pub fn object(self, kind: &str, lines: &[&str]) -> SceneText {
        let kind = format!("type = \"{kind}\"");
        self.table("[[objects]]", &[&[&kind[..]], lines].concat())
    }

    /// An infinite plane through the origin, facing `normal`.
    pub fn plane(self, normal: &str, material: &str) -> SceneText {
        let (n, m) = (
            format!("normal = {normal}"),
            format!("material = \"{material}\""),
        );
        self.object("plane", &[&n, &m])
    }

    /// A floor: the plane y = 0 facing up, of a diffuse material `name` of `albedo`.
    pub fn floor(self, name: &str, albedo: &str) -> SceneText {
        self.diffuse(name, albedo).plane("[0, 1, 0]", name)
    }

    /// A quad at `corner` spanned by `edge_u` and `edge_v`, with `extra` lines (emission).
    pub fn quad(
        self,
        corner: &str,
        edge_u: &str,
        edge_v: &str,
        material: &str,
        extra: &[&str],
    ) -> SceneText {
        let lines = [
            format!("corner = {corner}"),
            format!("edge_u = {edge_u}"),
            format!("edge_v = {edge_v}"),
            format!("material = \"{material}\""),
        ];
        let lines: Vec<&str> = lines.iter().map(String::as_str).collect();
        self.object("quad", &[&lines[..], extra].concat())
    }

    /// A sphere of `radius` at `center`.
    pub fn sphere(self, center: &str, radius: &str, material: &str) -> SceneText {
        let (c, r, m) = (
            format!("center = {center}"),
            format!("radius = {radius}"),
            format!("material = \"{material}\""),
        );
        self.object("sphere", &[&c, &r, &m])
    }

    /// A point light at `position` of `intensity`.
    pub fn point_light(self, position: &str, intensity: &str) -> SceneText {
        let (p, i) = (
            format!("position = {position}"),
            format!("intensity = {intensity}"),
        );
        self.table("[[lights]]", &["type = \"point\"", &p, &i])
    }

    /// The scene file's text.
    pub fn text(self) -> String {
        self.0
    }
}

/// A square [-1,1]² at z = 0 of the diffuse material `m` of `albedo`, under a constant white
/// environment, path traced at max_depth 2 (32×32, 4 spp), with `textures`. Seen head-on
/// from z = 1 with a 90° field of view it fills the image, and each sample of a pixel is
/// exactly the albedo there (cosine sampling of a constant sky): no noise.
pub fn sky_square(albedo: &str, textures: &str) -> String {
    scene_file(32, 32, 4, &["integrator = \"path\"", "max_depth = 2"])
        .environment("[1, 1, 1]")
        .raw(textures)
        .diffuse("m", albedo)
        .quad("[-1, -1, 0]", "[2, 0, 0]", "[0, 2, 0]", "m", &[])
        .text()
}

/// `objects` in a constant environment of radiance 0.5 (16×16, 64 spp, max_depth `depth`).
pub fn furnace(depth: u32) -> SceneText {
    scene_file(16, 16, 64, &[&format!("max_depth = {depth}")]).environment("[0.5, 0.5, 0.5]")
}
