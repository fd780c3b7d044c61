//! The `komorebi` binary: outputs, and bad input that must fail cleanly.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn komorebi(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_komorebi"));
    cmd.args(args);
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd.output().expect("run komorebi")
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("komorebi-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn no_files_in(dir: &Path) -> bool {
    std::fs::read_dir(dir).unwrap().next().is_none()
}

#[test]
fn render_writes_png_buffers_and_frame_json() {
    let dir = temp_dir("render");
    let out = dir.join("frame.png");
    // A missing directory, two levels deep: `--dump-buffers` creates it with its parents.
    let dump = dir.join("missing").join("dump");
    let o = komorebi(
        &[
            "render",
            "--out",
            out.to_str().unwrap(),
            "--width",
            "160",
            "--height",
            "90",
            "--scene",
            "open",
            "--dump-buffers",
            dump.to_str().unwrap(),
            "--set",
            "shadow.resolution=512",
            "--set",
            "atmosphere.haze_height_m=3",
            "--set",
            r#"atmosphere.volumes=[{shape="box", center=[0, 1, 0], size=[8, 2, 20], density=0.04}]"#,
        ],
        &[],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let png = image::open(&out).unwrap();
    assert_eq!((png.width(), png.height()), (160, 90));
    for f in ["color.exr", "depth.exr", "shadow_map.exr", "color.png", "depth.png", "shadow_map.png", "frame.json"] {
        assert!(dump.join(f).is_file(), "missing {f}");
    }
    let depth = exr::prelude::read_first_rgba_layer_from_file(
        dump.join("depth.exr"),
        |res, _| vec![0f32; res.width() * res.height()],
        |px: &mut Vec<f32>, pos, (r, _g, _b, _a): (f32, f32, f32, f32)| px[pos.y() * 160 + pos.x()] = r,
    )
    .unwrap();
    let d = &depth.layer_data.channel_data.pixels;
    assert_eq!(d[0], 1000.0, "top-left is sky: the far plane");
    assert!(d[160 * 89 + 80] < 20.0, "bottom row is nearby ground");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dump.join("frame.json")).unwrap()).unwrap();
    assert_eq!(json["width"], 160);
    assert_eq!(json["camera"]["far"], 1000.0);
    let sun: Vec<f64> = serde_json::from_value(json["sun_direction"].clone()).unwrap();
    assert!((sun.iter().map(|v| v * v).sum::<f64>() - 1.0).abs() < 1e-5);
    assert!(json["sun_uv"].as_array().unwrap().len() == 2);
    assert_eq!(json["settings"]["scene"]["kind"], "open");
    assert_eq!(json["sky"]["turbidity"], 2.5);
    assert_eq!(json["sky"]["zenith_Yxy"].as_array().unwrap().len(), 3);
    assert_eq!(json["sky"]["sun_color"].as_array().unwrap().len(), 3);
    for key in ["beta_rayleigh", "beta_mie"] {
        assert_eq!(json["volumetric"][key].as_array().unwrap().len(), 3, "{key}");
    }
    assert_eq!(json["volumetric"]["mie_g"], 0.7599999904632568);
    // #17: the medium, with its height profile and its volumes.
    let medium = &json["medium"];
    assert_eq!(
        (medium["haze_height_m"].as_f64(), medium["profile"].as_str()),
        (Some(3.0), Some("exponential above the base"))
    );
    assert_eq!(medium["volumes"][0]["shape"], "box");
    assert_eq!(medium["volumes"][0]["size"], serde_json::json!([8.0, 2.0, 20.0]));
    assert_eq!(medium["volumes"][0]["edge_m"], 1.0, "the default edge, filled in");
    for key in ["haze_per_m", "haze_base_m", "noise", "noise_scale_m"] {
        assert!(medium[key].is_number(), "medium.{key}");
    }
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .filter(|n| n.to_string_lossy().contains("partial"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn bad_input_fails_cleanly_naming_the_problem() {
    let dir = temp_dir("bad");
    let out = dir.join("never.png");
    let bad_preset = dir.join("bad.toml");
    std::fs::write(&bad_preset, "[sun]\nelevation_deg = 10\nglow = 2\n").unwrap();
    let missing = dir.join("missing.toml");
    let o = out.to_str().unwrap();
    type Case<'a> = (Vec<&'a str>, Vec<(&'a str, &'a str)>, &'a str);
    let cases: Vec<Case> = vec![
        (vec!["--set", "sun.elevation_deg=nan"], vec![], "sun.elevation_deg"),
        (vec!["--set", "sun.elevation_deg=120"], vec![], "-90 to 90"),
        (vec!["--set", "camera.fov_deg=wide"], vec![], "camera.fov_deg"),
        (vec!["--set", "shadow.resolutoin=1024"], vec![], "shadow.resolutoin"),
        (vec!["--set", "shadow.resolution=100"], vec![], "shadow.resolution"),
        (vec!["--preset", bad_preset.to_str().unwrap()], vec![], "sun.glow"),
        (vec!["--preset", missing.to_str().unwrap()], vec![], "missing.toml"),
        (vec!["--preset", "noon"], vec![], "unknown preset"),
        (vec!["--width", "20000"], vec![], "--width"),
        (vec![], vec![("WGPU_BACKEND", "metal")], "mesa-vulkan-drivers"),
    ];
    for (extra, env, needle) in cases {
        let mut args = vec!["render", "--out", o, "--width", "64", "--height", "36"];
        args.extend(extra.iter());
        let r = komorebi(&args, &env);
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(!r.status.success(), "{extra:?} should fail");
        assert!(err.contains(needle), "{extra:?}: stderr lacks `{needle}`:\n{err}");
        assert!(!err.contains("panicked"), "{extra:?} panicked:\n{err}");
        assert!(!out.exists(), "{extra:?} left an output file");
    }
    std::fs::remove_file(&bad_preset).unwrap();
    assert!(no_files_in(&dir), "a failed run left files behind");
}

#[test]
fn help_and_version_explain_the_cli() {
    let v = komorebi(&["--version"], &[]);
    assert!(String::from_utf8_lossy(&v.stdout).contains(env!("CARGO_PKG_VERSION")));
    let h = komorebi(&["render", "--help"], &[]);
    let text = String::from_utf8_lossy(&h.stdout);
    for opt in ["--out", "--width", "--height", "--preset", "--scene", "--set", "--dump-buffers"] {
        assert!(text.contains(opt), "render --help lacks {opt}");
    }
}

#[test]
fn no_display_falls_back_to_a_still() {
    let dir = temp_dir("nodisplay");
    let o = Command::new(env!("CARGO_BIN_EXE_komorebi"))
        .current_dir(&dir)
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .args(["--set", "shadow.resolution=512", "--set", "scene.leaves_per_tree=100"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no display"));
    assert!(dir.join("komorebi.png").is_file());
}

fn magic(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))[..4].to_vec()
}

const PNG: &[u8] = &[0x89, b'P', b'N', b'G'];
const JPEG: &[u8] = &[0xFF, 0xD8, 0xFF];
const EXR: &[u8] = &[0x76, 0x2f, 0x31, 0x01];

#[test]
fn outputs_are_written_in_the_format_their_extension_names() {
    let dir = temp_dir("formats");
    let small = ["--width", "48", "--height", "27", "--scene", "open", "--set", "shadow.resolution=256"];
    for (name, expect) in [("a.png", PNG), ("b.jpg", JPEG), ("c.jpeg", JPEG), ("d.exr", EXR)] {
        let out = dir.join(name);
        let mut args = vec!["render", "--out", out.to_str().unwrap()];
        args.extend(small);
        let o = komorebi(&args, &[]);
        assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stderr));
        assert!(magic(&out).starts_with(expect), "{name} holds {:02x?}", magic(&out));
    }
    let exr = dir.join("d.exr");
    let image = exr::prelude::read_first_rgba_layer_from_file(
        &exr,
        |res, _| (res.width(), res.height()),
        |_: &mut (usize, usize), _, (_r, _g, _b, _a): (f32, f32, f32, f32)| {},
    )
    .unwrap();
    assert_eq!(image.layer_data.channel_data.pixels, (48, 27));
    // The reference writes what its extension names, with a PNG preview beside an EXR.
    let reference = |name: &str| {
        let out = dir.join(name);
        let mut args = vec!["reference", "--out", out.to_str().unwrap()];
        args.extend(small);
        let o = komorebi(&args, &[]);
        assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stderr));
    };
    reference("ref.png");
    assert!(magic(&dir.join("ref.png")).starts_with(PNG));
    assert!(!dir.join("ref.exr").exists(), "a .png reference writes no EXR");
    reference("full.exr");
    assert!(magic(&dir.join("full.exr")).starts_with(EXR), "the EXR keeps its path");
    assert!(magic(&dir.join("full.png")).starts_with(PNG), "the preview sits beside it");
}

#[test]
fn unknown_extensions_are_refused_before_anything_is_rendered() {
    let dir = temp_dir("badext");
    for (command, name) in [("render", "x.bmp"), ("render", "noextension"), ("reference", "x.tiff")] {
        let out = dir.join(name);
        let o = komorebi(&[command, "--out", out.to_str().unwrap(), "--width", "32", "--height", "18"], &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{command} {name}: {err}");
        assert!(err.contains(name) && err.contains(".png") && err.contains(".exr"), "{err}");
    }
    let shot = dir.join("shot.exr");
    let o = komorebi(&["view", "--frames", "1", "--screenshot", shot.to_str().unwrap()], &[]);
    assert_eq!(o.status.code(), Some(1), "an EXR screenshot is refused");
    assert!(no_files_in(&dir), "a refused run left files behind");
}

#[test]
fn each_cause_of_an_error_is_printed_once() {
    let dir = temp_dir("causes");
    let missing = dir.join("nonexistent.toml");
    let out = dir.join("x.png");
    let o = komorebi(&["render", "--preset", missing.to_str().unwrap(), "--out", out.to_str().unwrap()], &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1));
    assert!(err.contains("nonexistent.toml"), "{err}");
    let cause = std::io::Error::from(std::io::ErrorKind::NotFound).to_string();
    let os_cause = "No such file or directory";
    assert_eq!(err.matches(os_cause).count(), 1, "the cause is repeated ({cause}):\n{err}");
}

/// An output path that exists and is not a regular file is refused, never replaced: a
/// device node the test makes in its own directory (`mknod DIR/full c 1 7`, the
/// kernel's always-full device; mknod needs root, as CI has, and the test fails without
/// it rather than drop the case), a FIFO and a directory.
#[test]
fn an_output_that_is_not_a_regular_file_is_refused_and_left_alone() {
    use std::os::unix::fs::FileTypeExt;
    let dir = temp_dir("special-outputs");
    let node = dir.join("full.png");
    let made_node =
        std::process::Command::new("mknod").arg(&node).args(["c", "1", "7"]).status().is_ok_and(|s| s.success());
    assert!(made_node, "mknod {}: this test needs root (CI runs as root)", node.display());
    let fifo = dir.join("fifo.png");
    assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success(), "mkfifo failed");
    let folder = dir.join("folder.png");
    std::fs::create_dir(&folder).unwrap();
    let cases =
        [(fifo.clone(), "not a regular file"), (folder.clone(), "a directory"), (node.clone(), "not a regular file")];
    for (path, says) in cases {
        let o = komorebi(&["render", "--out", path.to_str().unwrap(), "--width", "32", "--height", "18"], &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{}: {err}", path.display());
        assert!(err.contains(says) && err.contains(path.to_str().unwrap()), "{}: {err}", path.display());
        let t = std::fs::symlink_metadata(&path).unwrap().file_type();
        assert!(!t.is_file(), "{} was replaced by a file", path.display());
    }
    assert!(std::fs::symlink_metadata(&node).unwrap().file_type().is_char_device(), "the device node was replaced");
    assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
    // No temporary sibling is left either.
    let partial = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(Result::ok)
        .any(|e| e.file_name().to_string_lossy().contains("partial"));
    assert!(!partial, "a partial file was left behind");
}

/// Without XDG_RUNTIME_DIR, Mesa's "XDG_RUNTIME_DIR is invalid or not set" is not printed:
/// the binary points it at a private directory first.
#[test]
fn a_run_without_xdg_runtime_dir_prints_no_mesa_complaint() {
    let dir = temp_dir("no-xdg");
    let out = dir.join("frame.png");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_komorebi"))
        .args(["render", "--out", out.to_str().unwrap(), "--width", "32", "--height", "18", "--technique", "none"])
        .env_remove("XDG_RUNTIME_DIR")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(!err.contains("XDG_RUNTIME_DIR"), "{err}");
}
