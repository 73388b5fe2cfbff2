//! A glTF of one unit quad in z = 0, written from its attributes, for tests of what the
//! attributes and materials do: positions (0,0), (1,0), (1,1), (0,1), two triangles facing +z.
use base64::Engine;

/// One vertex attribute: its glTF name, accessor type and the floats of its four vertices.
pub struct Attr {
    pub name: &'static str,
    pub ty: &'static str,
    pub values: Vec<f32>,
}

impl Attr {
    pub fn new(name: &'static str, ty: &'static str, values: &[f32]) -> Attr {
        Attr {
            name,
            ty,
            values: values.to_vec(),
        }
    }
}

/// glTF TEXCOORD_0 of the quad with distray's (u, v) = (x, y): glTF's v runs down, so
/// it stores 1 − y.
pub fn plain_uvs() -> Attr {
    Attr::new("TEXCOORD_0", "VEC2", &[0., 1., 1., 1., 1., 0., 0., 0.])
}

/// A PNG of `w`×`h` RGB bytes as a `data:` URI.
pub fn png_uri(w: u32, h: u32, rgb: &[u8]) -> String {
    let img = image::RgbImage::from_raw(w, h, rgb.to_vec()).expect("w·h·3 bytes");
    let mut bytes = std::io::Cursor::new(Vec::new());
    img.write_to(&mut bytes, image::ImageFormat::Png).unwrap();
    format!(
        "data:image/png;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(bytes.into_inner())
    )
}

/// The quad's glTF with POSITION, NORMAL (+z) and `attrs`, material 0 = `material`, image 0
/// = `image` (a URI) if given, and `nodes` placing mesh 0 (all in scene 0).
pub fn quad_gltf(
    attrs: &[Attr],
    material: serde_json::Value,
    image: Option<&str>,
    nodes: serde_json::Value,
) -> String {
    let mut all = vec![
        Attr::new(
            "POSITION",
            "VEC3",
            &[0., 0., 0., 1., 0., 0., 1., 1., 0., 0., 1., 0.],
        ),
        Attr::new(
            "NORMAL",
            "VEC3",
            &[0., 0., 1., 0., 0., 1., 0., 0., 1., 0., 0., 1.],
        ),
    ];
    all.extend(attrs.iter().map(|a| Attr::new(a.name, a.ty, &a.values)));
    let mut bytes = Vec::new();
    let (mut views, mut accessors, mut attributes) = (vec![], vec![], serde_json::Map::new());
    for (i, a) in all.iter().enumerate() {
        let at = bytes.len();
        for v in &a.values {
            bytes.extend(v.to_le_bytes());
        }
        views.push(
            serde_json::json!({"buffer": 0, "byteOffset": at, "byteLength": bytes.len() - at}),
        );
        let mut acc =
            serde_json::json!({"bufferView": i, "componentType": 5126, "count": 4, "type": a.ty});
        if a.name == "POSITION" {
            acc["min"] = serde_json::json!([0, 0, 0]);
            acc["max"] = serde_json::json!([1, 1, 0]);
        }
        accessors.push(acc);
        attributes.insert(a.name.into(), i.into());
    }
    let at = bytes.len();
    for i in [0u16, 1, 2, 0, 2, 3] {
        bytes.extend(i.to_le_bytes());
    }
    views.push(serde_json::json!({"buffer": 0, "byteOffset": at, "byteLength": bytes.len() - at}));
    accessors.push(serde_json::json!({"bufferView": views.len() - 1, "componentType": 5123, "count": 6, "type": "SCALAR"}));
    let uri = format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(&bytes)
    );
    let count = nodes.as_array().map_or(0, Vec::len);
    let mut doc = serde_json::json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": (0..count).collect::<Vec<_>>()}],
        "nodes": nodes,
        "meshes": [{"primitives": [{"attributes": attributes, "indices": accessors.len() - 1, "material": 0}]}],
        "materials": [material],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"uri": uri, "byteLength": bytes.len()}]
    });
    if let Some(image) = image {
        doc["images"] = serde_json::json!([{"uri": image}]);
        doc["textures"] = serde_json::json!([{"source": 0}]);
    }
    doc.to_string()
}
