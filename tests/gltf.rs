//! glTF 2.0 scenes (#15): files built in code, rendered on the software device, checked
//! against CPU geometry; the built-in avenue's round trip through export and import; and
//! hostile files, each an error that names the file and the problem, never a panic.

mod common;

use common::*;
use glam::{Mat4, Quat, Vec2, Vec3};
use komorebi::scene::gltf_file::{load, FileLimits, SceneFileError};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("komorebi-gltf-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A binary glTF: `doc` (buffers[0] gets the BIN chunk's length) and `bin`, in the
/// exporter's container.
fn glb(mut doc: Value, bin: &[u8]) -> Vec<u8> {
    doc["asset"] = json!({ "version": "2.0" });
    if doc.get("buffers").is_none() {
        doc["buffers"] = json!([{ "byteLength": bin.len().div_ceil(4) * 4 }]);
    }
    komorebi::scene::gltf_export::glb(&doc, bin)
}

/// Geometry and images packed into one binary chunk, with its views and accessors.
#[derive(Default)]
struct Builder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Builder {
    fn view(&mut self, bytes: &[u8]) -> usize {
        while self.bin.len() % 4 != 0 {
            self.bin.push(0);
        }
        self.views.push(json!({ "buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len() }));
        self.bin.extend_from_slice(bytes);
        self.views.len() - 1
    }

    fn accessor(&mut self, bytes: &[u8], count: usize, kind: &str, component: u32) -> usize {
        let view = self.view(bytes);
        self.accessors.push(json!({ "bufferView": view, "componentType": component, "count": count, "type": kind }));
        self.accessors.len() - 1
    }

    /// A horizontal quad facing up over [x0, x1] × [z0, z1] at height y, uv 0..1.
    fn quad(&mut self, (x0, x1): (f32, f32), (z0, z1): (f32, f32), y: f32, material: Option<usize>) -> Value {
        let p = [[x0, y, z0], [x0, y, z1], [x1, y, z1], [x1, y, z0]];
        let n = [[0.0f32, 1.0, 0.0]; 4];
        let uv = [[0.0f32, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]];
        let idx: [u32; 6] = [0, 1, 2, 0, 2, 3];
        let pos = self.accessor(bytemuck::cast_slice(&p), 4, "VEC3", 5126);
        let (lo, hi) = ([x0.min(x1), y, z0.min(z1)], [x0.max(x1), y, z0.max(z1)]);
        self.accessors[pos]["min"] = json!(lo);
        self.accessors[pos]["max"] = json!(hi);
        let normal = self.accessor(bytemuck::cast_slice(&n), 4, "VEC3", 5126);
        let uv = self.accessor(bytemuck::cast_slice(&uv), 4, "VEC2", 5126);
        let indices = self.accessor(bytemuck::cast_slice(&idx), 6, "SCALAR", 5125);
        let mut prim =
            json!({ "attributes": { "POSITION": pos, "NORMAL": normal, "TEXCOORD_0": uv }, "indices": indices });
        if let Some(m) = material {
            prim["material"] = json!(m);
        }
        prim
    }

    fn finish(self, mut doc: Value) -> Vec<u8> {
        doc["bufferViews"] = Value::Array(self.views);
        doc["accessors"] = Value::Array(self.accessors);
        glb(doc, &self.bin)
    }
}

/// An 8×8 checker PNG: alpha 255 where (x + y) is even, 0 elsewhere.
fn checker_png() -> Vec<u8> {
    let img =
        image::RgbaImage::from_fn(8, 8, |x, y| image::Rgba([200, 200, 200, if (x + y) % 2 == 0 { 255 } else { 0 }]));
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png).unwrap();
    png
}

/// A ground, an opaque quad and a checker-masked quad 3 m up.
fn two_quads() -> Vec<u8> {
    let mut b = Builder::default();
    let ground = b.quad((-10.0, 10.0), (-10.0, 10.0), 0.0, None);
    let solid = b.quad((-3.0, -1.0), (-1.0, 1.0), 3.0, None);
    let masked = b.quad((1.0, 3.0), (-1.0, 1.0), 3.0, Some(0));
    let png = checker_png();
    let image_view = b.view(&png);
    let doc = json!({
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "mesh": 0 }],
        "meshes": [{ "primitives": [ground, solid, masked] }],
        "materials": [{
            "pbrMetallicRoughness": { "baseColorTexture": { "index": 0 } },
            "alphaMode": "MASK",
            "alphaCutoff": 0.5,
            "doubleSided": true,
        }],
        "textures": [{ "source": 0 }],
        "images": [{ "bufferView": image_view, "mimeType": "image/png" }],
    });
    b.finish(doc)
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

fn scene_settings(path: &Path, extra: &[&str]) -> komorebi::Settings {
    let scene = format!("scene.path={}", path.display());
    let mut o = vec!["scene.kind=gltf", scene.as_str()];
    o.extend_from_slice(extra);
    settings(&o)
}

#[test]
fn masked_texels_cast_no_shadow_and_opaque_ones_do() {
    let dir = temp_dir("checker");
    let path = write(&dir, "quads.glb", &two_quads());
    let s = scene_settings(
        &path,
        &[
            "technique=none",
            "shadow.softness=hard",
            "shadow.resolution=4096",
            "shadow.max_distance=8",
            "sun.elevation_deg=90",
            "camera.position=[0, 2.5, 0.01]",
            "camera.target=[0, 0, 0]",
            "camera.fov_deg=110",
        ],
    );
    let mut h = common::open(&s, 192, 192);
    h.render().unwrap();
    let (vis, depth) = (h.read_sun_visibility(), h.read_linear_depth());
    let cam = h.renderer.frame_info().camera;
    // The CPU shadow ray straight up: blocked by the solid quad, or by the masked quad
    // where its checker cell is opaque (alpha on the even cells).
    let expected = |p: Vec3| -> Option<bool> {
        let inside = |x0: f32, x1: f32| p.x > x0 && p.x < x1 && p.z > -1.0 && p.z < 1.0;
        if inside(-3.0, -1.0) {
            return Some(false);
        }
        if inside(1.0, 3.0) {
            let (u, v) = ((p.x - 1.0) / 2.0 * 8.0, (p.z + 1.0) / 2.0 * 8.0);
            let near_edge = |t: f32| (t - t.round()).abs() < 0.2;
            if near_edge(u) || near_edge(v) {
                return None;
            }
            return Some((u.floor() as i32 + v.floor() as i32) % 2 != 0);
        }
        let near_quad = p.x > -3.2 && p.x < 3.2 && p.z > -1.2 && p.z < 1.2;
        (!near_quad).then_some(true)
    };
    let (mut agree, mut checked, mut lit_holes, mut dark_cells) = (0, 0, 0, 0);
    for y in 0..vis.height {
        for x in 0..vis.width {
            let uv = Vec2::new((x as f32 + 0.5) / vis.width as f32, (y as f32 + 0.5) / vis.height as f32);
            let p = cam.position + cam.ray_dir(uv) * depth.at(x, y)[0];
            if p.y.abs() > 0.01 || p.x.abs() > 4.0 || p.z.abs() > 2.0 {
                continue;
            }
            let Some(lit) = expected(p) else { continue };
            let v = vis.at(x, y)[0];
            checked += 1;
            if (v > 0.5) == lit {
                agree += 1;
            }
            if lit && p.x > 1.0 {
                lit_holes += 1;
            }
            if !lit && p.x > 1.0 {
                dark_cells += 1;
            }
        }
    }
    let share = agree as f64 / checked as f64;
    println!(
        "{checked} ground pixels checked, {:.1}% agree; {lit_holes} under holes, {dark_cells} under cells",
        share * 100.0
    );
    assert!(checked > 2000 && lit_holes > 300 && dark_cells > 300, "{checked} {lit_holes} {dark_cells}");
    assert!(share > 0.97, "only {:.1}% of ground pixels agree with the CPU shadow ray", share * 100.0);
}

#[test]
fn node_transforms_place_geometry_where_the_cpu_transform_says() {
    let dir = temp_dir("nodes");
    let mut b = Builder::default();
    let quad = b.quad((-0.5, 0.5), (-0.5, 0.5), 0.0, None);
    // Parent: translate (4, 1, -2), scale 2; child: rotate 90° about X (the quad stands
    // up, facing −z... after the rotation), translate (0, 1, 0).
    let rotation = Quat::from_rotation_x(std::f32::consts::FRAC_PI_2);
    let doc = json!({
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [
            { "translation": [4.0, 1.0, -2.0], "scale": [2.0, 2.0, 2.0], "children": [1] },
            { "translation": [0.0, 1.0, 0.0], "rotation": rotation.to_array(), "mesh": 0 },
        ],
        "meshes": [{ "primitives": [quad] }],
    });
    let path = write(&dir, "nodes.glb", &b.finish(doc));
    let parent = Mat4::from_scale_rotation_translation(Vec3::splat(2.0), Quat::IDENTITY, Vec3::new(4.0, 1.0, -2.0));
    let child = Mat4::from_rotation_translation(rotation, Vec3::Y);
    let world = parent * child;
    let corners =
        [(-0.5, -0.5), (-0.5, 0.5), (0.5, 0.5), (0.5, -0.5)].map(|(x, z)| world.transform_point3(Vec3::new(x, 0.0, z)));
    let (lo, hi) = corners.iter().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(a, b), &c| (a.min(c), b.max(c)));
    let s = scene_settings(&path, &["technique=none", "camera.position=[4, 3, 6]", "camera.target=[4, 3, -2]"]);
    let mut h = common::open(&s, 160, 120);
    h.render().unwrap();
    let bounds = h.renderer.scene.bounds;
    assert!(
        (bounds.min - lo).abs().max_element() < 1e-4 && (bounds.max - hi).abs().max_element() < 1e-4,
        "{bounds:?} vs {lo} {hi}"
    );
    // The quad's centre: at the CPU-transformed point, at its distance along the view.
    let centre = world.transform_point3(Vec3::ZERO);
    let cam = h.renderer.frame_info().camera;
    let (uv, _) = cam.project(centre).unwrap();
    let depth = h.read_linear_depth();
    let (x, y) = ((uv.x * 160.0) as u32, (uv.y * 120.0) as u32);
    let expect = (centre - cam.position).dot(cam.forward());
    let got = depth.at(x, y)[0];
    assert!((got - expect).abs() < 0.01 * expect, "depth {got} at the quad's centre, expected {expect}");
    // Outside its 2 m square there is only sky.
    let (ox, oy) = ((uv.x * 160.0) as u32 + 40, (uv.y * 120.0) as u32);
    assert!(depth.at(ox, oy)[0] >= cam.far * 0.99, "something drawn beside the quad");
}

#[test]
fn the_exported_avenue_imported_renders_like_the_built_in_one() {
    let dir = temp_dir("roundtrip");
    let base = settings(&["scene.leaves_per_tree=600", "shadow.resolution=1024"]);
    let scene = komorebi::scene::Scene::build(&base.scene).unwrap();
    let camera = komorebi::scene::Camera::from_settings(&base.camera, 320, 180);
    let path = write(&dir, "avenue.glb", &komorebi::scene::gltf_export::to_glb(&scene, &camera));
    let mut built_in = common::open(&base, 320, 180);
    built_in.render().unwrap();
    let mut imported_settings = base.clone();
    imported_settings.scene.kind = komorebi::settings::SceneKind::Gltf;
    imported_settings.scene.path = path.display().to_string();
    let mut imported = common::open(&imported_settings, 320, 180);
    imported.render().unwrap();
    let file = imported.renderer.scene_file.as_ref().unwrap();
    assert_eq!(file.triangles as usize, (scene.opaque.indices.len() + scene.foliage.indices.len()) / 3);
    let flip = komorebi::bench::metrics::flip_mean(&built_in.read_ldr(), &imported.read_ldr());
    println!("FLIP(built-in avenue, exported and imported) = {flip:.4}");
    assert!(flip < 0.02, "FLIP {flip}");
}

/// Each hostile file is an error naming the file (and no panic); `check` sees the error.
fn hostile(name: &str, bytes: &[u8], check: impl Fn(&SceneFileError) -> bool) {
    let dir = temp_dir(&format!("hostile-{name}"));
    let path = write(&dir, &format!("{name}.glb"), bytes);
    match load(&path, &FileLimits::default()) {
        Ok(_) => panic!("{name}: a hostile file loaded"),
        Err(e) => {
            let text = e.to_string();
            println!("{name}: {text}");
            assert!(
                text.contains(&path.display().to_string()) || text.contains(&dir.display().to_string()),
                "{name}: `{text}` does not name the file"
            );
            assert!(check(&e), "{name}: unexpected error {e:?}");
        }
    }
}

fn one_quad(edit: impl FnOnce(&mut Value)) -> Vec<u8> {
    let mut b = Builder::default();
    let quad = b.quad((0.0, 1.0), (0.0, 1.0), 0.0, None);
    let mut doc = json!({ "scene": 0, "scenes": [{ "nodes": [0] }], "nodes": [{ "mesh": 0 }], "meshes": [{ "primitives": [quad] }] });
    doc["bufferViews"] = Value::Array(b.views.clone());
    doc["accessors"] = Value::Array(b.accessors.clone());
    edit(&mut doc);
    glb(doc, &b.bin)
}

#[test]
fn hostile_files_are_errors_that_name_the_file_and_the_problem() {
    use SceneFileError as E;
    let dir = temp_dir("hostile-missing");
    let missing = dir.join("nowhere.glb");
    let Err(e) = load(&missing, &FileLimits::default()) else { panic!("a missing file loaded") };
    assert!(matches!(e, E::Read { .. }) && e.to_string().contains("nowhere.glb"), "{e}");
    hostile("not-gltf", b"this is not a glTF file at all", |e| matches!(e, E::Invalid { .. }));
    let whole = one_quad(|_| {});
    hostile("truncated", &whole[..whole.len() / 2], |e| matches!(e, E::Invalid { .. }));
    hostile(
        "not-a-document",
        br#"{"asset":{"version":"2.0"},"meshes":[{"primitives":[{"attributes":{"POSITION":7}}]}]}"#,
        |e| matches!(e, E::Invalid { .. }),
    );
    hostile("view-out-of-range", &one_quad(|d| d["bufferViews"][0]["byteLength"] = json!(100_000)), |e| {
        matches!(e, E::Invalid { .. })
    });
    hostile("accessor-out-of-range", &one_quad(|d| d["accessors"][0]["count"] = json!(4000)), |e| {
        matches!(e, E::Invalid { .. })
    });
    hostile("accessor-offset", &one_quad(|d| d["accessors"][0]["byteOffset"] = json!(40)), |e| {
        matches!(e, E::Invalid { .. })
    });
    // Index 9 in a four-vertex primitive: rewrite the index buffer's last u32.
    let mut bad_index = one_quad(|_| {});
    let n = bad_index.len();
    bad_index[n - 4..].copy_from_slice(&9u32.to_le_bytes());
    hostile("index-past-vertices", &bad_index, |e| e.to_string().contains("past"));
    hostile(
        "missing-buffer",
        &one_quad(|d| d["buffers"] = json!([{ "byteLength": 200, "uri": "missing.bin" }])),
        |e| matches!(e, E::Read { .. }) && e.to_string().contains("missing.bin"),
    );
    hostile(
        "required-extension",
        &one_quad(|d| d["extensionsRequired"] = json!(["KHR_draco_mesh_compression"])),
        |e| matches!(e, E::Unsupported { .. }) && e.to_string().contains("KHR_draco_mesh_compression"),
    );
    hostile("no-triangles", &one_quad(|d| d["meshes"][0]["primitives"][0]["mode"] = json!(0)), |e| {
        matches!(e, E::NoTriangles { .. })
    });
    hostile("wrong-type", &one_quad(|d| d["accessors"][0]["type"] = json!("VEC2")), |e| matches!(e, E::Invalid { .. }));
    // Counts beyond the device's limits: a 1 KiB device against a 20,000-vertex file.
    let dir = temp_dir("hostile-limits");
    let mut b = Builder::default();
    let points: Vec<[f32; 3]> = (0..20_000).map(|i| [i as f32, 0.0, (i % 7) as f32]).collect();
    let pos = b.accessor(bytemuck::cast_slice(&points), points.len(), "VEC3", 5126);
    b.accessors[pos]["min"] = json!([0.0, 0.0, 0.0]);
    b.accessors[pos]["max"] = json!([19999.0, 0.0, 6.0]);
    let doc = json!({ "scene": 0, "scenes": [{ "nodes": [0] }], "nodes": [{ "mesh": 0 }], "meshes": [{ "primitives": [{ "attributes": { "POSITION": pos } }] }] });
    let path = write(&dir, "big.glb", &b.finish(doc));
    let tiny = FileLimits { max_buffer_bytes: 1024, max_layers: 256 };
    let Err(e) = load(&path, &tiny) else { panic!("beyond the limits, it loaded") };
    assert!(matches!(e, E::TooLarge { .. }) && e.to_string().contains("big.glb"), "{e}");
    assert!(load(&path, &FileLimits::default()).is_ok(), "the same file within the limits loads");
}

#[test]
fn a_missing_texture_is_a_warning_and_the_material_keeps_its_factor() {
    let dir = temp_dir("missing-texture");
    let bytes = one_quad(|d| {
        d["meshes"][0]["primitives"][0]["material"] = json!(0);
        d["materials"] = json!([{ "pbrMetallicRoughness": { "baseColorFactor": [1.0, 0.0, 0.0, 1.0], "baseColorTexture": { "index": 0 } } }]);
        d["textures"] = json!([{ "source": 0 }]);
        d["images"] = json!([{ "uri": "missing.png" }]);
    });
    let path = write(&dir, "tex.glb", &bytes);
    let (scene, info) = load(&path, &FileLimits::default()).unwrap();
    assert!(info.warnings.iter().any(|w| w.contains("texture 0")), "{:?}", info.warnings);
    let layer = &scene.material_layers[0];
    assert!(layer.iter().all(|t| t[0] == 255 && t[1] == 0 && t[2] == 0), "the factor (red) is the colour");
}

#[test]
fn the_cli_refuses_a_hostile_scene_with_exit_1_and_writes_nothing() {
    let dir = temp_dir("cli");
    let path = write(&dir, "broken.glb", b"glTF\x02\x00\x00\x00garbage");
    let out = dir.join("frame.png");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_komorebi"))
        .args([
            "render",
            "--scene",
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--width",
            "32",
            "--height",
            "18",
        ])
        .env("XDG_RUNTIME_DIR", &dir)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&status.stderr);
    assert_eq!(status.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("broken.glb") && !stderr.contains("panicked"), "{stderr}");
    assert!(!out.exists(), "an output file was written");
}

/// The Khronos glTF validator on every built-in scene's export. It is part of the test
/// setup (README: `npm install --prefix .ci/node gltf-validator@2.0.0-dev.3.10`; `.ci/run`
/// does it), and a missing validator fails the test with that command: a test never skips
/// silently, and a pass that did not run would read as one that did.
#[test]
fn exported_scenes_pass_the_khronos_validator() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join(".ci");
    let installed = root.join("node/node_modules/gltf-validator").exists();
    let node = std::process::Command::new("node").arg("--version").output().is_ok_and(|o| o.status.success());
    assert!(
        installed && node,
        "the Khronos glTF validator is missing (node {}, validator {}): install Node.js and run \
         npm install --prefix .ci/node gltf-validator@2.0.0-dev.3.10",
        if node { "found" } else { "not found" },
        if installed { "installed" } else { "not installed" }
    );
    let dir = temp_dir("validator");
    for kind in ["avenue", "window", "open", "pinhole"] {
        let s = settings(&[&format!("scene.kind={kind}"), "scene.leaves_per_tree=200"]);
        let scene = komorebi::scene::Scene::build(&s.scene).unwrap();
        let camera = komorebi::scene::Camera::from_settings(&s.camera, 16, 9);
        let path = write(&dir, &format!("{kind}.glb"), &komorebi::scene::gltf_export::to_glb(&scene, &camera));
        let out = std::process::Command::new("node").arg(root.join("gltf-validate.js")).arg(&path).output().unwrap();
        let report = String::from_utf8_lossy(&out.stdout);
        println!("{kind}: {report}");
        assert!(
            out.status.success(),
            "{kind}: the validator reports errors: {report} {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

/// A 2×1 PNG: red on the left, blue on the right.
fn red_blue_png() -> Vec<u8> {
    let img = image::RgbaImage::from_fn(2, 1, |x, _| {
        if x == 0 {
            image::Rgba([255, 0, 0, 255])
        } else {
            image::Rgba([0, 0, 255, 255])
        }
    });
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png).unwrap();
    png
}

/// A quad 2 m × 1 m facing up at the origin, u running 0..2 along x, with a red|blue
/// texture sampled with `wrap` (10497 repeat, 33071 clamp, 33648 mirror) and an
/// `emissive` factor; seen from straight above, returns the HDR colour at x = 1.25 and
/// x = 1.75 m (u = 1.25 and 1.75).
fn textured_quad(wrap: u32, emissive: [f32; 3], base: [f32; 4], sun: f32) -> ([f32; 3], [f32; 3]) {
    let mut b = Builder::default();
    let p: [[f32; 3]; 4] = [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [2.0, 0.0, 1.0], [2.0, 0.0, 0.0]];
    let uv: [[f32; 2]; 4] = [[0.0, 0.5], [0.0, 0.5], [2.0, 0.5], [2.0, 0.5]];
    let n = [[0.0f32, 1.0, 0.0]; 4];
    let idx: [u32; 6] = [0, 1, 2, 0, 2, 3];
    let pos = b.accessor(bytemuck::cast_slice(&p), 4, "VEC3", 5126);
    b.accessors[pos]["min"] = json!([0.0, 0.0, 0.0]);
    b.accessors[pos]["max"] = json!([2.0, 0.0, 1.0]);
    let normal = b.accessor(bytemuck::cast_slice(&n), 4, "VEC3", 5126);
    let tex = b.accessor(bytemuck::cast_slice(&uv), 4, "VEC2", 5126);
    let indices = b.accessor(bytemuck::cast_slice(&idx), 6, "SCALAR", 5125);
    let image = b.view(&red_blue_png());
    let doc = json!({
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "mesh": 0 }],
        "meshes": [{ "primitives": [{ "attributes": { "POSITION": pos, "NORMAL": normal, "TEXCOORD_0": tex }, "indices": indices, "material": 0 }] }],
        "materials": [{ "pbrMetallicRoughness": { "baseColorFactor": base, "baseColorTexture": { "index": 0 } }, "emissiveFactor": emissive }],
        "textures": [{ "source": 0, "sampler": 0 }],
        "samplers": [{ "wrapS": wrap, "wrapT": wrap, "magFilter": 9729, "minFilter": 9729 }],
        "images": [{ "bufferView": image, "mimeType": "image/png" }],
    });
    let dir = temp_dir(&format!("wrap-{wrap}-{}", emissive[1]));
    let path = write(&dir, "quad.glb", &b.finish(doc));
    let el = format!("sun.elevation_deg={sun}");
    let s = scene_settings(
        &path,
        &["technique=none", &el, "camera.position=[1, 1.5, 0.5]", "camera.target=[1, 0, 0.499]", "camera.fov_deg=90"],
    );
    let mut h = common::open(&s, 120, 120);
    h.render().unwrap();
    let hdr = h.read_hdr();
    let cam = h.renderer.frame_info().camera;
    let at = |x: f32| {
        let (uv, _) = cam.project(glam::Vec3::new(x, 0.0, 0.5)).unwrap();
        let t = hdr.at((uv.x * 120.0) as u32, (uv.y * 120.0) as u32);
        [t[0], t[1], t[2]]
    };
    (at(1.25), at(1.75))
}

#[test]
fn sampler_wrap_modes_repeat_clamp_and_mirror_the_texture() {
    let red = |c: [f32; 3]| c[0] > 3.0 * c[2];
    let blue = |c: [f32; 3]| c[2] > 3.0 * c[0];
    let (a, b) = textured_quad(10497, [0.0; 3], [1.0; 4], 60.0);
    assert!(red(a) && blue(b), "repeat: {a:?} {b:?}");
    let (a, b) = textured_quad(33071, [0.0; 3], [1.0; 4], 60.0);
    assert!(blue(a) && blue(b), "clamp: {a:?} {b:?}");
    let (a, b) = textured_quad(33648, [0.0; 3], [1.0; 4], 60.0);
    assert!(blue(a) && red(b), "mirror: {a:?} {b:?}");
}

#[test]
fn emissive_factor_adds_its_radiance() {
    // At night, on a black surface, only the emission is left: (0.25, 1, 0.5) HDR units.
    let (a, _) = textured_quad(10497, [0.25, 1.0, 0.5], [0.0, 0.0, 0.0, 1.0], -20.0);
    for (got, want) in a.iter().zip([0.25, 1.0, 0.5]) {
        assert!((got - want).abs() < 0.02 * want + 0.01, "emission {a:?}, expected [0.25, 1, 0.5]");
    }
}
