//! Camera bookmarks: named views as settings overrides, on F1–F4.

use winit::keyboard::KeyCode;

pub struct Bookmark {
    pub key: KeyCode,
    pub name: &'static str,
    pub overrides: &'static [(&'static str, &'static str)],
}

pub const BOOKMARKS: &[Bookmark] = &[
    Bookmark {
        key: KeyCode::F1,
        name: "along the avenue toward the sun",
        overrides: &[
            ("scene.kind", "avenue"),
            ("camera.position", "[0.4, 1.7, 18]"),
            ("camera.target", "[0, 4.5, -20]"),
        ],
    },
    Bookmark {
        key: KeyCode::F2,
        name: "up into the canopy",
        overrides: &[("scene.kind", "avenue"), ("camera.position", "[0, 1.6, 2]"), ("camera.target", "[0.5, 9, -4]")],
    },
    Bookmark {
        key: KeyCode::F3,
        name: "the window room",
        overrides: &[("scene.kind", "window"), ("camera.position", "[0.4, 1.7, 18]"), ("camera.target", "[0, 2.2, 4]")],
    },
    Bookmark {
        key: KeyCode::F4,
        name: "across the avenue from the field",
        overrides: &[("scene.kind", "avenue"), ("camera.position", "[-22, 2.5, 6]"), ("camera.target", "[0, 4, -4]")],
    },
];
