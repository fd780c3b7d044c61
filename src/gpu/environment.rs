//! The process environment Mesa's drivers expect, set once before any device exists.

/// Points an unset or missing `XDG_RUNTIME_DIR` at a private (mode 0700) directory under
/// the system's temporary directory.
///
/// Mesa's Vulkan and EGL drivers print "error: XDG_RUNTIME_DIR is invalid or not set in
/// the environment." at every device creation without one: harmless, but a newcomer reads
/// a run full of "error:" as a failure. The binary calls this first thing in `main`, and
/// the test suites before their first test (`tests/common`), so both use the same
/// directory, `komorebi-xdg-$USER`.
///
/// Call it while the process has one thread: it sets an environment variable, which other
/// threads (and C code such as Mesa) may be reading.
pub fn ensure_runtime_dir() {
    let usable = std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| std::path::Path::new(&d).is_dir());
    if usable {
        return;
    }
    let user = std::env::var("USER").unwrap_or_else(|_| "user".into());
    let dir = std::env::temp_dir().join(format!("komorebi-xdg-{user}"));
    if std::fs::create_dir_all(&dir).is_ok() {
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700));
        }
        std::env::set_var("XDG_RUNTIME_DIR", &dir);
    }
}
