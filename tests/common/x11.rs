//! An X display for the viewer's tests: the session's, or a private Xvfb.

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};

/// A display to open windows on; a private server is killed when this is dropped.
pub struct Display {
    /// The `DISPLAY` value.
    pub name: String,
    server: Option<Child>,
}

impl Drop for Display {
    fn drop(&mut self) {
        if let Some(s) = &mut self.server {
            let _ = s.kill();
            let _ = s.wait();
        }
    }
}

/// The session's display if there is one, else a private Xvfb; a missing Xvfb fails the
/// test with the package to install, never skips it.
pub fn display() -> Display {
    if let Ok(name) = std::env::var("DISPLAY") {
        return Display { name, server: None };
    }
    let mut server = Command::new("Xvfb")
        .args(["-displayfd", "1", "-screen", "0", "1280x720x24", "-nolisten", "tcp"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap_or_else(|e| panic!("no DISPLAY and cannot start Xvfb ({e}): sudo apt-get install xvfb"));
    let mut line = String::new();
    BufReader::new(server.stdout.take().unwrap()).read_line(&mut line).unwrap();
    Display { name: format!(":{}", line.trim()), server: Some(server) }
}
