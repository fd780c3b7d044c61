//! Binary glTF 2.0 of a built-in scene (`komorebi export-scene`), for Blender, three.js
//! or any viewer: one primitive per material layer, the material textures as embedded
//! PNGs (the leaf's alpha as a `MASK` material, double-sided), and the settings' camera
//! as the file's camera. Wind sway and the window room's ambient occlusion (`sky_view`)
//! have no glTF equivalent and are left out.

use super::{layer, textures, Camera, Mesh, Scene};
use serde_json::{json, Value};

/// The scene as a `.glb` file's bytes, with `camera` as its first camera.
pub fn to_glb(scene: &Scene, camera: &Camera) -> Vec<u8> {
    let mut doc = Doc::default();
    let set = textures::generate_with(&scene.material_layers);
    let mut primitives = Vec::new();
    for (mesh, masked) in [(&scene.opaque, false), (&scene.foliage, true)] {
        for layer_id in layers_of(mesh) {
            let material = doc.material(layer_id, masked || layer_id == layer::LEAF, &set);
            primitives.push(doc.primitive(mesh, layer_id, material));
        }
    }
    doc.json["meshes"] = json!([{ "name": format!("{:?}", scene.kind), "primitives": primitives }]);
    let forward = camera.forward();
    let rotation = glam::Quat::from_mat3(&look_rotation(forward));
    doc.json["cameras"] = json!([{
        "type": "perspective",
        "perspective": { "yfov": camera.fov_y_rad, "znear": camera.near, "zfar": camera.far, "aspectRatio": camera.aspect },
    }]);
    doc.json["nodes"] = json!([
        { "name": "scene", "mesh": 0 },
        { "name": "camera", "camera": 0, "translation": camera.position.to_array(), "rotation": rotation.to_array() },
    ]);
    doc.json["scenes"] = json!([{ "nodes": [0, 1] }]);
    doc.json["scene"] = json!(0);
    doc.finish()
}

/// The rotation taking glTF's camera axes (looking down −Z, +Y up) to `forward`.
fn look_rotation(forward: glam::Vec3) -> glam::Mat3 {
    let z = -forward.normalize();
    let up = if z.y.abs() > 0.999 { glam::Vec3::Z } else { glam::Vec3::Y };
    let x = up.cross(z).normalize();
    glam::Mat3::from_cols(x, z.cross(x), z)
}

/// Appends to a JSON array, making it where there is none yet.
fn push(array: &mut Value, item: Value) {
    match array.as_array_mut() {
        Some(a) => a.push(item),
        None => *array = json!([item]),
    }
}

/// A vertex's texture layer without its wrap modes (an imported scene's; written as repeat).
fn layer_of(v: &super::Vertex) -> u32 {
    v.layer & 0xff_ffff
}

/// The texture layers a mesh's triangles use, in order.
fn layers_of(mesh: &Mesh) -> Vec<u32> {
    let mut layers: Vec<u32> = mesh.indices.chunks_exact(3).map(|t| layer_of(&mesh.vertices[t[0] as usize])).collect();
    layers.sort_unstable();
    layers.dedup();
    layers
}

#[derive(Default)]
struct Doc {
    json: Value,
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
    materials: Vec<(u32, bool)>,
}

impl Doc {
    /// A buffer view over `bytes`, appended 4-byte aligned.
    fn view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        while self.bin.len() % 4 != 0 {
            self.bin.push(0);
        }
        let mut v = json!({ "buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len() });
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        self.bin.extend_from_slice(bytes);
        self.views.push(v);
        self.views.len() - 1
    }

    fn accessor(&mut self, bytes: &[u8], count: usize, kind: &str, component: u32, target: u32) -> usize {
        let view = self.view(bytes, Some(target));
        self.accessors.push(json!({ "bufferView": view, "componentType": component, "count": count, "type": kind }));
        self.accessors.len() - 1
    }

    /// The material of a texture layer (made once): its texture as an embedded PNG.
    fn material(&mut self, layer_id: u32, masked: bool, set: &textures::TextureSet) -> usize {
        if let Some(i) = self.materials.iter().position(|&(l, m)| l == layer_id && m == masked) {
            return i;
        }
        let texels: Vec<u8> = set.layers[layer_id as usize][0].iter().flatten().copied().collect();
        let mut png = Vec::new();
        let img = image::RgbaImage::from_raw(set.size, set.size, texels).expect("a full layer");
        img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png).expect("PNG into memory");
        let view = self.view(&png, None);
        let index = self.materials.len();
        push(&mut self.json["images"], json!({ "bufferView": view, "mimeType": "image/png" }));
        let textures = self.json["textures"].as_array().map_or(0, Vec::len);
        push(&mut self.json["textures"], json!({ "source": textures, "sampler": 0 }));
        let mut m = json!({
            "name": format!("layer {layer_id}"),
            "pbrMetallicRoughness": { "baseColorTexture": { "index": textures }, "metallicFactor": 0.0, "roughnessFactor": 1.0 },
        });
        if masked {
            m["alphaMode"] = json!("MASK");
            m["alphaCutoff"] = json!(0.5);
            m["doubleSided"] = json!(true);
        }
        push(&mut self.json["materials"], m);
        self.materials.push((layer_id, masked));
        index
    }

    /// The triangles of `mesh` on `layer_id` as one indexed primitive.
    fn primitive(&mut self, mesh: &Mesh, layer_id: u32, material: usize) -> Value {
        let (mut positions, mut normals, mut uvs, mut indices) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut remap = std::collections::HashMap::new();
        let (mut lo, mut hi) = (glam::Vec3::splat(f32::INFINITY), glam::Vec3::splat(f32::NEG_INFINITY));
        for t in mesh.indices.chunks_exact(3).filter(|t| layer_of(&mesh.vertices[t[0] as usize]) == layer_id) {
            for &i in t {
                let next = remap.len() as u32;
                let k = *remap.entry(i).or_insert_with(|| {
                    let v = &mesh.vertices[i as usize];
                    positions.extend_from_slice(&v.position);
                    normals.extend_from_slice(&v.normal);
                    uvs.extend_from_slice(&v.uv);
                    lo = lo.min(v.position.into());
                    hi = hi.max(v.position.into());
                    next
                });
                indices.push(k);
            }
        }
        let n = remap.len();
        let position = self.accessor(bytemuck::cast_slice(&positions), n, "VEC3", 5126, 34962);
        self.accessors[position]["min"] = json!(lo.to_array());
        self.accessors[position]["max"] = json!(hi.to_array());
        let normal = self.accessor(bytemuck::cast_slice(&normals), n, "VEC3", 5126, 34962);
        let uv = self.accessor(bytemuck::cast_slice(&uvs), n, "VEC2", 5126, 34962);
        let index = self.accessor(bytemuck::cast_slice(&indices), indices.len(), "SCALAR", 5125, 34963);
        json!({
            "attributes": { "POSITION": position, "NORMAL": normal, "TEXCOORD_0": uv },
            "indices": index,
            "material": material,
            "mode": 4,
        })
    }

    /// The document with its buffer, samplers and asset, as a GLB file.
    fn finish(mut self) -> Vec<u8> {
        while self.bin.len() % 4 != 0 {
            self.bin.push(0);
        }
        self.json["asset"] = json!({ "version": "2.0", "generator": "Komorebi export-scene" });
        self.json["buffers"] = json!([{ "byteLength": self.bin.len() }]);
        self.json["bufferViews"] = Value::Array(std::mem::take(&mut self.views));
        self.json["accessors"] = Value::Array(std::mem::take(&mut self.accessors));
        // Repeat in both directions, trilinear: the materials tile in metres.
        self.json["samplers"] = json!([{ "magFilter": 9729, "minFilter": 9987, "wrapS": 10497, "wrapT": 10497 }]);
        glb(&self.json, &self.bin)
    }
}

/// The GLB container of a glTF document and its binary chunk: header, JSON chunk
/// (space-padded), BIN chunk (zero-padded). `json`'s buffer 0 should declare `bin`'s length.
pub fn glb(json: &Value, bin: &[u8]) -> Vec<u8> {
    let mut text = serde_json::to_vec(json).expect("JSON of plain values");
    while text.len() % 4 != 0 {
        text.push(b' ');
    }
    let padded = bin.len().div_ceil(4) * 4;
    let total = 12 + 8 + text.len() + 8 + padded;
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&text);
    out.extend_from_slice(&(padded as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(bin);
    out.resize(total, 0);
    out
}
