//! The error catalogue cannot drift (#16 §6): every entry of `docs/errors.md` is run as
//! written, in a private directory holding the files the entries name, and must give its
//! message and exit status, and leave no partial file behind.
//!
//! An entry is a `## N. Title` heading, then a ```sh block with the command (environment
//! assignments first, if any), a line `Exit status: N`, and a ```text block with the
//! lines stderr must contain. In the message, `{…}` stands for text that varies by
//! machine (an adapter's name, a device limit, the OS's own words).

use std::path::{Path, PathBuf};
use std::process::Command;

struct Entry {
    title: String,
    env: Vec<(String, String)>,
    args: Vec<String>,
    status: i32,
    message: Vec<String>,
}

/// The entries of the catalogue, in order.
fn entries(doc: &str) -> Vec<Entry> {
    let mut out = Vec::new();
    for section in doc.split("\n## ").skip(1) {
        let title = section.lines().next().unwrap_or_default().to_string();
        let block = |lang: &str| -> Vec<String> {
            let start = format!("```{lang}\n");
            let Some(at) = section.find(&start) else { panic!("`{title}` has no ```{lang} block") };
            let body = &section[at + start.len()..];
            body[..body.find("```").expect("a closed block")].lines().map(str::to_string).collect()
        };
        let command = block("sh").join(" ");
        let mut words = command.split_whitespace().peekable();
        let mut env = Vec::new();
        while let Some((k, v)) =
            words.peek().and_then(|w| w.split_once('=')).filter(|(k, _)| k.starts_with(char::is_uppercase))
        {
            env.push((k.to_string(), v.to_string()));
            words.next();
        }
        assert_eq!(words.next(), Some("komorebi"), "`{title}`: the command starts with komorebi");
        let status = section
            .lines()
            .find_map(|l| l.strip_prefix("Exit status: "))
            .and_then(|s| s.trim().parse().ok())
            .unwrap_or_else(|| panic!("`{title}` has no `Exit status: N` line"));
        // A word in single quotes (no spaces inside) loses them, as a shell would.
        let unquote = |w: &str| w.strip_prefix('\'').and_then(|w| w.strip_suffix('\'')).unwrap_or(w).to_string();
        let (args, message) = (words.map(unquote).collect(), block("text"));
        out.push(Entry { title, env, args, status, message });
    }
    out
}

/// Whether `text` contains `pattern`, where each `{…}` in the pattern matches any text.
fn matches(text: &str, pattern: &str) -> bool {
    let mut pieces = Vec::new();
    let mut rest = pattern;
    while let Some(open) = rest.find('{') {
        let close = rest[open..].find('}').map_or(rest.len(), |c| open + c + 1);
        pieces.push(&rest[..open]);
        rest = &rest[close..];
    }
    pieces.push(rest);
    // The first piece must start a line's match exactly where the pattern starts.
    text.lines().any(|line| {
        let mut at = match line.find(pieces[0]) {
            Some(i) => i + pieces[0].len(),
            None => return false,
        };
        for piece in &pieces[1..] {
            match line[at..].find(piece) {
                Some(i) => at += i + piece.len(),
                None => return false,
            }
        }
        pieces.len() > 1 || line.contains(pattern)
    })
}

/// Mounts a tmpfs for the life of the guard; unmounts it on drop.
struct Mount(PathBuf);

impl Mount {
    fn tmpfs(dir: &Path, options: &str) -> Mount {
        std::fs::create_dir_all(dir).unwrap();
        let o = Command::new("mount").args(["-t", "tmpfs", "-o", options, "tmpfs"]).arg(dir).output();
        let ok = o.as_ref().is_ok_and(|o| o.status.success());
        assert!(ok, "cannot mount a tmpfs at {} ({o:?}): this test needs root (CI runs as root)", dir.display());
        Mount(dir.to_path_buf())
    }
}

impl Drop for Mount {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

/// A glTF whose only primitive is a point: it has no triangles to draw.
const POINTS_GLTF: &str = r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],
"meshes":[{"primitives":[{"attributes":{"POSITION":0},"mode":0}]}],
"accessors":[{"bufferView":0,"componentType":5126,"count":1,"type":"VEC3","min":[0,0,0],"max":[0,0,0]}],
"bufferViews":[{"buffer":0,"byteLength":12}],
"buffers":[{"byteLength":12,"uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAAAA"}]}"#;

/// The files and directories the catalogue's commands name, in `dir`.
fn fixtures(dir: &Path) -> Vec<Mount> {
    let write = |name: &str, bytes: &[u8]| std::fs::write(dir.join(name), bytes).unwrap();
    write("not-toml.toml", b"sun = [1,\n");
    write("unknown-key.toml", b"[sun]\nelevation = 12\n");
    write("wide-edge.toml", b"[[atmosphere.volumes]]\nsize = [4, 1, 4]\nedge_m = 0.6\n");
    write("nine-volumes.toml", "[[atmosphere.volumes]]\n".repeat(9).as_bytes());
    write("not-gltf.glb", b"hello, not a glTF file");
    // A GLB header that promises 4096 bytes and delivers 12.
    write("truncated.glb", &[b"glTF".as_slice(), &2u32.to_le_bytes(), &4096u32.to_le_bytes()].concat());
    write("points.gltf", POINTS_GLTF.as_bytes());
    write("file.txt", b"a file, not a directory");
    std::fs::create_dir(dir.join("folder.png")).unwrap();
    std::fs::create_dir(dir.join("scene.glb")).unwrap();
    let node = dir.join("full.png");
    let made = Command::new("mknod").arg(&node).args(["c", "1", "7"]).status();
    assert!(made.is_ok_and(|s| s.success()), "mknod {}: this test needs root (CI runs as root)", node.display());
    let read_only = Mount::tmpfs(&dir.join("read-only"), "ro,size=16k");
    let tiny = Mount::tmpfs(&dir.join("full-disk"), "size=32k");
    // Fill the small disk to the last byte.
    let mut filler = std::fs::File::create(tiny.0.join("filler")).unwrap();
    while std::io::Write::write_all(&mut filler, &[0u8; 4096]).is_ok() {}
    drop(filler);
    vec![read_only, tiny]
}

/// Every file under `dir` whose name marks an unfinished write.
fn partial_files(dir: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let path = entry.path();
        if entry.file_type().is_ok_and(|t| t.is_dir()) {
            found.extend(partial_files(&path));
        } else if path.to_string_lossy().contains(".partial.") {
            found.push(path);
        }
    }
    found
}

#[test]
fn every_catalogued_error_gives_its_message_and_exit_status() {
    let doc = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/errors.md")).unwrap();
    let entries = entries(&doc);
    assert!(entries.len() >= 20, "the catalogue lists {} classes; the issue asks for 20 or more", entries.len());
    let dir = std::env::temp_dir().join(format!("komorebi-errors-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mounts = fixtures(&dir);
    let mut failures = Vec::new();
    for e in &entries {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_komorebi"));
        cmd.current_dir(&dir).args(&e.args).env_remove("WGPU_BACKEND");
        cmd.envs(e.env.iter().map(|(k, v)| (k, v)));
        let o = cmd.output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        let missing: Vec<&String> = e.message.iter().filter(|m| !matches(&err, m)).collect();
        if o.status.code() != Some(e.status) || !missing.is_empty() || err.contains("panicked") {
            failures.push(format!(
                "## {}: exit {:?}, lines not found {missing:?}; stderr:\n{err}",
                e.title,
                o.status.code()
            ));
        }
        let partial = partial_files(&dir);
        assert!(partial.is_empty(), "## {}: left partial files {partial:?}", e.title);
    }
    drop(mounts);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_pattern_matcher_is_exact_outside_its_wildcards() {
    assert!(matches("error: a {b} c", "error: a {b} c"), "braces in the text match a wildcard too");
    assert!(matches("x\nerror: limit of 16384 (adapter `llvmpipe`)", "error: limit of {N} (adapter `{A}`)"));
    assert!(!matches("error: limit of 16384", "error: limit of {N} (adapter"));
    assert!(!matches("error: other", "error: unknown"));
}
