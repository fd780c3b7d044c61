//! glTF 2.0 scenes (`--scene FILE.gltf|FILE.glb`, `scene.path`): every triangle primitive
//! of the default scene, through the node hierarchy, with base colour (factor and
//! texture, with its sampler's wrap modes), `MASK` alpha (foliage: alpha-tested in the
//! forward and shadow passes), double-sidedness, `emissiveFactor`, and the file's first
//! camera.
//!
//! Files are untrusted. The `gltf` crate parses and checks the document's references;
//! this module then checks every accessor it reads against its buffer view and buffer,
//! every index against its vertex count, and every count against the device's limits,
//! before any data is touched, so a hostile file is an error naming it, never a panic.
//! A texture that cannot be read or decoded is a warning: the material keeps its factor.

use super::mesh::wrap;
use super::{layer, textures, Aabb, Mesh, Scene, Vertex};
use crate::settings::SceneKind;
use glam::{Mat3, Mat4, Vec2, Vec3, Vec4};
use gltf::accessor::{DataType, Dimensions};
use std::path::{Path, PathBuf};

/// What a scene file can do wrong. Each names the file.
#[allow(missing_docs)] // The fields are the message's parts.
#[derive(Debug, thiserror::Error)]
pub enum SceneFileError {
    /// The file (or a buffer it names) cannot be read.
    #[error("cannot read `{path}`: {source}")]
    Read { path: String, source: std::io::Error },
    /// Not glTF 2.0, or an invalid document.
    #[error("`{path}` is not a valid glTF 2.0 file: {message}")]
    Invalid { path: String, message: String },
    /// Valid glTF that Komorebi cannot draw as asked.
    #[error("`{path}`: {message}")]
    Unsupported { path: String, message: String },
    /// Nothing to draw.
    #[error("`{path}` has no triangles in its default scene; Komorebi draws triangle primitives only")]
    NoTriangles { path: String },
    /// More than the device can hold.
    #[error("`{path}`: {what} ({value}) exceeds this device's limit of {limit}")]
    TooLarge { path: String, what: &'static str, value: u64, limit: u64 },
}

/// What the device can hold, checked before anything is uploaded.
#[derive(Clone, Copy, Debug)]
pub struct FileLimits {
    /// Largest buffer, bytes (`wgpu::Limits::max_buffer_size`).
    pub max_buffer_bytes: u64,
    /// Most texture-array layers (`wgpu::Limits::max_texture_array_layers`).
    pub max_layers: u32,
}

impl Default for FileLimits {
    /// WebGPU's defaults: 256 MiB buffers, 256 array layers.
    fn default() -> Self {
        FileLimits { max_buffer_bytes: 256 << 20, max_layers: 256 }
    }
}

/// A camera a file defines: where it is, a point it looks at, and its field of view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FileCamera {
    /// Eye position, metres.
    pub position: Vec3,
    /// A point on its view axis, metres.
    pub target: Vec3,
    /// Vertical field of view, degrees.
    pub fov_deg: f32,
}

/// What was read from a file, for `frame.json` and the log.
#[derive(Clone, Debug, Default)]
pub struct FileInfo {
    /// The file as given.
    pub path: String,
    /// Triangles drawn.
    pub triangles: u64,
    /// Materials used (each one texture layer).
    pub materials: usize,
    /// The file's first camera, if it has one.
    pub camera: Option<FileCamera>,
    /// Things read differently from the file, said once each.
    pub warnings: Vec<String>,
}

/// One material as Komorebi draws it: a baked texture layer (factor × texture, alpha
/// thresholded at the cutoff for `MASK`), alpha-tested or not, culled or not.
struct Material {
    /// The texture layer with its wrap modes packed above it ([`super::mesh::wrap`]).
    layer: u32,
    masked: bool,
    double_sided: bool,
    /// `emissiveFactor`, taken as HDR units (1 = 1 kcd/m²).
    emissive: Vec3,
}

/// Reads a glTF 2.0 file into a [`Scene`] and its [`FileInfo`].
pub fn load(path: &Path, limits: &FileLimits) -> Result<(Scene, FileInfo), SceneFileError> {
    let bytes =
        std::fs::read(path).map_err(|e| SceneFileError::Read { path: path.display().to_string(), source: e })?;
    load_bytes(&bytes, &path.display().to_string(), path.parent().unwrap_or(Path::new(".")), limits)
}

/// [`load`] on a file's bytes, named `name` in messages, with relative URIs resolved
/// against `base`: the entry point of the glTF fuzz target.
pub fn load_bytes(
    bytes: &[u8],
    name: &str,
    base: &Path,
    limits: &FileLimits,
) -> Result<(Scene, FileInfo), SceneFileError> {
    let name = name.to_string();
    let invalid = |message: String| SceneFileError::Invalid { path: name.clone(), message };
    // The `gltf` crate's own validation indexes arrays by the document's references
    // unchecked (a mesh naming accessor 7 of none panics there), so every reference is
    // checked first.
    let json = document_json(bytes).map_err(&invalid)?;
    if let Some(ext) = json.as_ref().and_then(|d| d.get("extensionsRequired")?.as_array()?.first().cloned()) {
        return Err(SceneFileError::Unsupported {
            path: name,
            message: format!("it requires the extension {ext}, which Komorebi does not support"),
        });
    }
    if let Some(doc) = &json {
        check_references(doc).map_err(invalid)?;
    }
    let gltf = gltf::Gltf::from_slice(bytes).map_err(|e| invalid(e.to_string()))?;
    let buffers = load_buffers(&gltf, base, &name)?;
    let mut info = FileInfo { path: name.clone(), ..Default::default() };
    let mut file =
        Reader { name: name.clone(), buffers, base: base.to_path_buf(), limits: *limits, layers: Vec::new() };
    let materials = file.materials(&gltf.document, &mut info)?;
    let scene = gltf.document.default_scene().or_else(|| gltf.document.scenes().next());
    let scene = scene.ok_or(SceneFileError::NoTriangles { path: name.clone() })?;
    let (mut opaque, mut foliage) = (Mesh::default(), Mesh::default());
    let mut stack: Vec<(gltf::Node, Mat4)> = scene.nodes().map(|n| (n, Mat4::IDENTITY)).collect();
    let mut visited = 0usize;
    while let Some((node, parent)) = stack.pop() {
        visited += 1;
        if visited > 1_000_000 {
            return Err(invalid("its node hierarchy has a cycle or over a million nodes".into()));
        }
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        if !world.is_finite() {
            return Err(invalid(format!("node {} has a non-finite transform", node.index())));
        }
        if info.camera.is_none() {
            info.camera = node.camera().and_then(|c| file_camera(&c, world));
        }
        if let Some(mesh) = node.mesh() {
            for primitive in mesh.primitives() {
                file.primitive(&primitive, world, &materials, &mut opaque, &mut foliage, &mut info)?;
            }
        }
        stack.extend(node.children().map(|c| (c, world)));
    }
    info.triangles = ((opaque.indices.len() + foliage.indices.len()) / 3) as u64;
    if info.triangles == 0 {
        return Err(SceneFileError::NoTriangles { path: name });
    }
    let vertex_bytes = (opaque.vertices.len().max(foliage.vertices.len()) * std::mem::size_of::<Vertex>()) as u64;
    file.check("vertex buffer bytes", vertex_bytes, limits.max_buffer_bytes)?;
    info.materials = materials.len();
    let scene = Scene {
        kind: SceneKind::Gltf,
        opaque,
        foliage,
        capsules: Vec::new(),
        bounds: Aabb::EMPTY,
        casters: Aabb::EMPTY,
        material_layers: std::mem::take(&mut file.layers),
    };
    Ok((scene, info))
}

/// Every index one top-level array's entries give into another must be in range:
/// `(array, field, target)`; `*` walks a nested array, `#` takes every value of an object.
const REFERENCES: &[(&str, &str, &str)] = &[
    ("scenes", "nodes.*", "nodes"),
    ("nodes", "children.*", "nodes"),
    ("nodes", "mesh", "meshes"),
    ("nodes", "camera", "cameras"),
    ("nodes", "skin", "skins"),
    ("meshes", "primitives.*.attributes.#", "accessors"),
    ("meshes", "primitives.*.indices", "accessors"),
    ("meshes", "primitives.*.material", "materials"),
    ("meshes", "primitives.*.targets.*.#", "accessors"),
    ("accessors", "bufferView", "bufferViews"),
    ("accessors", "sparse.indices.bufferView", "bufferViews"),
    ("accessors", "sparse.values.bufferView", "bufferViews"),
    ("bufferViews", "buffer", "buffers"),
    ("images", "bufferView", "bufferViews"),
    ("textures", "source", "images"),
    ("textures", "sampler", "samplers"),
    ("materials", "pbrMetallicRoughness.baseColorTexture.index", "textures"),
    ("materials", "pbrMetallicRoughness.metallicRoughnessTexture.index", "textures"),
    ("materials", "normalTexture.index", "textures"),
    ("materials", "occlusionTexture.index", "textures"),
    ("materials", "emissiveTexture.index", "textures"),
    ("skins", "joints.*", "nodes"),
    ("skins", "inverseBindMatrices", "accessors"),
    ("animations", "channels.*.target.node", "nodes"),
];

/// The document's JSON (a `.gltf`, or a `.glb`'s JSON chunk); `None` where it is not
/// JSON, which the parser then reports.
/// A JSON document that does not parse is refused here, before the `gltf` crate sees it:
/// that crate skips unknown keys without checking their UTF-8, so a mangled key would
/// hide an array (`"accessor\xb7s"`) from the reference checks and panic its validation
/// (found by the `gltf` fuzz target). A broken GLB container is left to the crate's error.
fn document_json(bytes: &[u8]) -> Result<Option<serde_json::Value>, String> {
    let json = match gltf::Glb::from_slice(bytes) {
        Ok(glb) => glb.json.into_owned(),
        Err(_) if bytes.starts_with(b"glTF") => return Ok(None),
        Err(_) => bytes.to_vec(),
    };
    serde_json::from_slice(&json).map(Some).map_err(|e| e.to_string())
}

/// Checks every reference in [`REFERENCES`] (and the default scene) against the arrays
/// they index, on the document's JSON (a `.gltf`, or a `.glb`'s JSON chunk).
fn check_references(doc: &serde_json::Value) -> Result<(), String> {
    let len = |name: &str| doc.get(name).and_then(|a| a.as_array()).map_or(0, Vec::len);
    for &(array, field, target) in REFERENCES {
        let Some(items) = doc.get(array).and_then(|a| a.as_array()) else { continue };
        for (i, item) in items.iter().enumerate() {
            let mut values = vec![item];
            for part in field.split('.') {
                values = values
                    .into_iter()
                    .flat_map(|v| -> Vec<&serde_json::Value> {
                        match part {
                            "*" => v.as_array().map(|a| a.iter().collect()).unwrap_or_default(),
                            "#" => v.as_object().map(|o| o.values().collect()).unwrap_or_default(),
                            key => v.get(key).into_iter().collect(),
                        }
                    })
                    .collect();
            }
            for v in values {
                let ok = v.as_u64().is_some_and(|k| (k as usize) < len(target));
                if !ok {
                    return Err(format!(
                        "{array}[{i}].{field} = {v} names no entry of `{target}` ({} entries)",
                        len(target)
                    ));
                }
            }
        }
    }
    // The `gltf` crate unwraps an image's source: a buffer view needs its MIME type, and
    // an image needs a buffer view or a URI (found by the `gltf` fuzz target).
    for (i, image) in doc.get("images").and_then(|a| a.as_array()).into_iter().flatten().enumerate() {
        let text = |key: &str| image.get(key).is_some_and(|v| v.is_string());
        match image.get("bufferView") {
            Some(_) if !text("mimeType") => {
                return Err(format!("images[{i}] has a bufferView but no mimeType, which glTF requires"));
            }
            None if !text("uri") => return Err(format!("images[{i}] has neither a uri nor a bufferView")),
            _ => {}
        }
    }
    if let Some(s) = doc.get("scene") {
        if s.as_u64().is_none_or(|k| (k as usize) >= len("scenes")) {
            return Err(format!("scene = {s} names no entry of `scenes` ({} entries)", len("scenes")));
        }
    }
    Ok(())
}

/// The file's buffers: the GLB's binary chunk, data URIs, or files beside it; each at
/// least as long as the document says.
fn load_buffers(gltf: &gltf::Gltf, base: &Path, name: &str) -> Result<Vec<Vec<u8>>, SceneFileError> {
    let mut out = Vec::new();
    for buffer in gltf.document.buffers() {
        let data = match buffer.source() {
            gltf::buffer::Source::Bin => gltf.blob.clone().ok_or_else(|| SceneFileError::Invalid {
                path: name.into(),
                message: format!("buffer {} refers to a binary chunk the file does not have", buffer.index()),
            })?,
            gltf::buffer::Source::Uri(uri) => read_uri(uri, base, name)?,
        };
        if (data.len() as u64) < buffer.length() as u64 {
            return Err(SceneFileError::Invalid {
                path: name.into(),
                message: format!(
                    "buffer {} holds {} bytes but declares {}",
                    buffer.index(),
                    data.len(),
                    buffer.length()
                ),
            });
        }
        out.push(data);
    }
    Ok(out)
}

/// A URI's bytes: a base64 `data:` URI, or a file relative to the glTF file.
fn read_uri(uri: &str, base: &Path, name: &str) -> Result<Vec<u8>, SceneFileError> {
    use base64::Engine;
    if let Some(rest) = uri.strip_prefix("data:") {
        let (_, data) = rest.split_once(";base64,").ok_or_else(|| SceneFileError::Unsupported {
            path: name.into(),
            message: "a data URI that is not base64".into(),
        })?;
        return base64::engine::general_purpose::STANDARD.decode(data).map_err(|e| SceneFileError::Invalid {
            path: name.into(),
            message: format!("a data URI is not valid base64: {e}"),
        });
    }
    // A relative URI is percent-encoded (`%20` and the like).
    let decoded = urlencoding::decode(uri).map_or_else(|_| uri.into(), |d| d.into_owned());
    let p = base.join(decoded);
    std::fs::read(&p).map_err(|e| SceneFileError::Read { path: p.display().to_string(), source: e })
}

/// The file's camera at its node's transform: glTF cameras look down their local −Z.
fn file_camera(camera: &gltf::Camera, world: Mat4) -> Option<FileCamera> {
    let gltf::camera::Projection::Perspective(p) = camera.projection() else { return None };
    let position = world.transform_point3(Vec3::ZERO);
    let forward = world.transform_vector3(-Vec3::Z).normalize_or_zero();
    let fov_deg = p.yfov().to_degrees();
    (forward != Vec3::ZERO && position.is_finite() && fov_deg.is_finite()).then(|| FileCamera {
        position,
        target: position + forward * 10.0,
        fov_deg: fov_deg.clamp(5.0, 150.0),
    })
}

struct Reader {
    name: String,
    buffers: Vec<Vec<u8>>,
    base: PathBuf,
    limits: FileLimits,
    layers: Vec<Vec<[u8; 4]>>,
}

impl Reader {
    fn invalid(&self, message: String) -> SceneFileError {
        SceneFileError::Invalid { path: self.name.clone(), message }
    }

    fn check(&self, what: &'static str, value: u64, limit: u64) -> Result<(), SceneFileError> {
        if value > limit {
            return Err(SceneFileError::TooLarge { path: self.name.clone(), what, value, limit });
        }
        Ok(())
    }

    /// Every material baked into a texture layer after the built-in ones, plus one for
    /// primitives without a material (glTF's default: white, opaque).
    fn materials(&mut self, doc: &gltf::Document, info: &mut FileInfo) -> Result<Vec<Material>, SceneFileError> {
        let count = doc.materials().len() as u64 + 1;
        let room = self.limits.max_layers.saturating_sub(layer::COUNT) as u64;
        self.check("materials", count, room)?;
        let mut out = Vec::new();
        let mut blend_said = false;
        for m in doc.materials() {
            let pbr = m.pbr_metallic_roughness();
            let factor = Vec4::from(pbr.base_color_factor());
            let texture = pbr.base_color_texture().and_then(|t| self.texture(&t.texture(), info));
            let cutoff = match m.alpha_mode() {
                gltf::material::AlphaMode::Opaque => None,
                gltf::material::AlphaMode::Mask => Some(m.alpha_cutoff().unwrap_or(0.5)),
                gltf::material::AlphaMode::Blend => {
                    if !blend_said {
                        info.warnings.push("BLEND materials are drawn as MASK with a cutoff of 0.5".into());
                        blend_said = true;
                    }
                    Some(0.5)
                }
            };
            // Metallic-roughness to Blinn-Phong: the base colour is the diffuse albedo.
            // Metallic and roughness are not mapped (glTF's metallic defaults to 1, and a
            // file that leaves it out would turn black); every surface gets the frame's
            // `shading.shininess` and a 4% specular, as the built-in scenes do.
            self.layers.push(bake(texture.as_ref(), factor, 1.0, cutoff));
            let (wrap_u, wrap_v) = pbr.base_color_texture().map_or((wrap::REPEAT, wrap::REPEAT), |t| {
                let s = t.texture().sampler();
                (wrap_mode(s.wrap_s()), wrap_mode(s.wrap_t()))
            });
            out.push(Material {
                layer: wrap::pack(layer::COUNT + out.len() as u32, wrap_u, wrap_v),
                masked: cutoff.is_some(),
                double_sided: m.double_sided(),
                emissive: Vec3::from(m.emissive_factor()),
            });
        }
        // glTF's default material, for primitives without one: white, opaque, one-sided.
        self.layers.push(bake(None, Vec4::ONE, 1.0, None));
        out.push(Material {
            layer: layer::COUNT + out.len() as u32,
            masked: false,
            double_sided: false,
            emissive: Vec3::ZERO,
        });
        Ok(out)
    }

    /// A texture's image at the layer size, or a warning and `None`.
    fn texture(&self, texture: &gltf::Texture, info: &mut FileInfo) -> Option<image::RgbaImage> {
        let bytes = match texture.source().source() {
            gltf::image::Source::View { view, .. } => {
                let data = self.buffers.get(view.buffer().index())?;
                data.get(view.offset()..view.offset().checked_add(view.length())?).map(<[u8]>::to_vec)
            }
            gltf::image::Source::Uri { uri, .. } => read_uri(uri, &self.base, &self.name).ok(),
        };
        let decoded = bytes.and_then(|b| image::load_from_memory(&b).ok());
        if decoded.is_none() {
            info.warnings.push(format!(
                "texture {} could not be read or decoded; its material uses its colour factor",
                texture.index()
            ));
        }
        let size = textures::SIZE;
        decoded.map(|i| image::imageops::resize(&i.to_rgba8(), size, size, image::imageops::FilterType::Triangle))
    }

    /// Appends one primitive's triangles, transformed to world space, to the opaque or
    /// the foliage mesh.
    fn primitive(
        &self,
        p: &gltf::Primitive,
        world: Mat4,
        materials: &[Material],
        opaque: &mut Mesh,
        foliage: &mut Mesh,
        info: &mut FileInfo,
    ) -> Result<(), SceneFileError> {
        if p.mode() != gltf::mesh::Mode::Triangles {
            let said = format!("primitives of mode {:?} are skipped: Komorebi draws triangles only", p.mode());
            if !info.warnings.contains(&said) {
                info.warnings.push(said);
            }
            return Ok(());
        }
        let positions =
            p.get(&gltf::Semantic::Positions).ok_or_else(|| self.invalid("a primitive has no POSITION".into()))?;
        self.accessor(&positions, &[Dimensions::Vec3], &[DataType::F32])?;
        let n = positions.count();
        if let Some(a) = p.get(&gltf::Semantic::Normals) {
            self.accessor(&a, &[Dimensions::Vec3], &[DataType::F32])?;
            self.same_count(&a, n)?;
        }
        if let Some(a) = p.get(&gltf::Semantic::TexCoords(0)) {
            self.accessor(&a, &[Dimensions::Vec2], &[DataType::F32, DataType::U8, DataType::U16])?;
            self.same_count(&a, n)?;
        }
        if let Some(a) = p.indices() {
            self.accessor(&a, &[Dimensions::Scalar], &[DataType::U8, DataType::U16, DataType::U32])?;
        }
        let reader = p.reader(|b| self.buffers.get(b.index()).map(Vec::as_slice));
        let points: Vec<Vec3> =
            reader.read_positions().into_iter().flatten().map(|q| world.transform_point3(q.into())).collect();
        let normal_matrix = Mat3::from_mat4(world).inverse().transpose();
        let normals: Option<Vec<Vec3>> =
            reader.read_normals().map(|it| it.map(|q| (normal_matrix * Vec3::from(q)).normalize_or(Vec3::Y)).collect());
        let uvs: Option<Vec<Vec2>> = reader.read_tex_coords(0).map(|t| t.into_f32().map(Vec2::from).collect());
        let indices: Vec<u32> = match reader.read_indices() {
            Some(i) => i.into_u32().collect(),
            None => (0..n as u32).collect(),
        };
        if let Some(&bad) = indices.iter().find(|&&i| i as usize >= n) {
            return Err(self.invalid(format!("an index ({bad}) is past its primitive's {n} vertices")));
        }
        if points.iter().any(|q| !q.is_finite()) {
            return Err(self.invalid("a vertex position is not finite".into()));
        }
        let material = &materials[p.material().index().unwrap_or(materials.len() - 1).min(materials.len() - 1)];
        let mesh = if material.masked { foliage } else { opaque };
        let total = (mesh.indices.len() + indices.len()) as u64 * 4;
        self.check("index buffer bytes", total, self.limits.max_buffer_bytes)?;
        // Double-sided opaque surfaces get their back faces as a second, flipped copy;
        // the foliage mesh is drawn without culling anyway.
        let sides: &[f32] = if material.double_sided && !material.masked { &[1.0, -1.0] } else { &[1.0] };
        let vertex = |position: Vec3, normal: Vec3, uv: Vec2| Vertex {
            position: position.to_array(),
            normal: normal.to_array(),
            uv: uv.to_array(),
            layer: material.layer,
            sway: 0.0,
            sky_view: 1.0,
            emissive: material.emissive.to_array(),
        };
        let uv = |k: usize| uvs.as_ref().map_or(Vec2::ZERO, |v| v[k]);
        for &side in sides {
            let flip = |t: &[u32]| if side > 0.0 { [t[0], t[1], t[2]] } else { [t[0], t[2], t[1]] };
            match &normals {
                // Shared vertices, as the file indexes them.
                Some(normals) => {
                    let base = mesh.vertices.len() as u32;
                    mesh.vertices.extend((0..n).map(|k| vertex(points[k], normals[k] * side, uv(k))));
                    mesh.indices.extend(indices.chunks_exact(3).flat_map(|t| flip(t).map(|i| base + i)));
                }
                // No normals: each triangle's own (flat) normal, so its own corners.
                None => {
                    for t in indices.chunks_exact(3) {
                        let [a, b, c] = [t[0], t[1], t[2]].map(|i| points[i as usize]);
                        let flat = (b - a).cross(c - a).normalize_or(Vec3::Y) * side;
                        for k in flip(t) {
                            mesh.vertices.push(vertex(points[k as usize], flat, uv(k as usize)));
                            mesh.indices.push(mesh.vertices.len() as u32 - 1);
                        }
                    }
                }
            }
        }
        Ok(())
    }

    fn same_count(&self, a: &gltf::Accessor, n: usize) -> Result<(), SceneFileError> {
        if a.count() != n {
            return Err(self.invalid(format!("accessor {} has {} elements, its POSITION {n}", a.index(), a.count())));
        }
        Ok(())
    }

    /// Checks an accessor before the reader touches it: its type, no sparse storage, and
    /// every element inside its buffer view and the view inside its buffer.
    fn accessor(&self, a: &gltf::Accessor, dims: &[Dimensions], types: &[DataType]) -> Result<(), SceneFileError> {
        let bad = |what: &str| self.invalid(format!("accessor {} {what}", a.index()));
        if !dims.contains(&a.dimensions()) || !types.contains(&a.data_type()) {
            return Err(bad(&format!(
                "has type {:?} {:?}, not one this attribute takes",
                a.dimensions(),
                a.data_type()
            )));
        }
        if a.sparse().is_some() {
            return Err(SceneFileError::Unsupported {
                path: self.name.clone(),
                message: format!("accessor {} is sparse, which Komorebi does not read", a.index()),
            });
        }
        let view = a.view().ok_or_else(|| bad("has no buffer view"))?;
        let buffer = self.buffers.get(view.buffer().index()).ok_or_else(|| bad("names a missing buffer"))?;
        let view_end = view.offset().checked_add(view.length()).ok_or_else(|| bad("overflows"))?;
        if view_end > buffer.len() {
            return Err(bad(&format!("reads buffer view {} past the end of its buffer", view.index())));
        }
        let size = a.size();
        let stride = view.stride().unwrap_or(size).max(size);
        self.check("accessor bytes", (a.count() as u64).saturating_mul(stride as u64), self.limits.max_buffer_bytes)?;
        if a.count() > 0 {
            let last = (a.count() - 1).checked_mul(stride).and_then(|x| x.checked_add(a.offset() + size));
            if last.is_none_or(|end| end > view.length()) {
                return Err(bad(&format!("runs past the end of buffer view {}", view.index())));
            }
        }
        Ok(())
    }
}

/// A glTF sampler wrap mode as the shaders' ([`wrap`]).
fn wrap_mode(mode: gltf::texture::WrappingMode) -> u32 {
    match mode {
        gltf::texture::WrappingMode::Repeat => wrap::REPEAT,
        gltf::texture::WrappingMode::ClampToEdge => wrap::CLAMP,
        gltf::texture::WrappingMode::MirroredRepeat => wrap::MIRROR,
    }
}

/// A material's texture layer in the texture array's format (sRGB): texture × factor,
/// times the diffuse scale; alpha thresholded at `cutoff` (1 or 0) for `MASK`.
fn bake(texture: Option<&image::RgbaImage>, factor: Vec4, diffuse: f32, cutoff: Option<f32>) -> Vec<[u8; 4]> {
    let size = textures::SIZE;
    let to_linear = |c: u8| (c as f32 / 255.0).powf(2.2);
    let to_srgb = |v: f32| (v.clamp(0.0, 1.0).powf(1.0 / 2.2) * 255.0).round() as u8;
    let mut out = Vec::with_capacity((size * size) as usize);
    for y in 0..size {
        for x in 0..size {
            let t = texture.map_or([255u8; 4], |i| i.get_pixel(x, y).0);
            let plain = factor == Vec4::ONE && diffuse == 1.0;
            let rgb = |k: usize| if plain { t[k] } else { to_srgb(to_linear(t[k]) * factor[k] * diffuse) };
            let a = t[3] as f32 / 255.0 * factor.w;
            let alpha = match cutoff {
                Some(c) => {
                    if a >= c {
                        255
                    } else {
                        0
                    }
                }
                None => 255,
            };
            out.push([rgb(0), rgb(1), rgb(2), alpha]);
        }
    }
    out
}
