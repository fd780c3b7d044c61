//! The settings panel, generated from the settings tree itself: every key appears,
//! with the widget its type calls for and the unit and range from the range table, so
//! the panel can never fall out of step with [`Settings`].

use crate::settings::{
    choices, range_of, FogVolume, KeyRange, LightKind, LightSettings, Settings, VolumeShape, LIGHTS_KEY, LIGHT_RANGES,
    VOLUMES_KEY, VOLUME_RANGES,
};
use egui::Ui;

/// One edit made in the panel: a dotted key and its new value, in `--set` syntax.
pub type Edit = (String, String);

/// The groups in display order, with their titles. Groups not listed (a new
/// technique's) follow, titled by their key.
const GROUPS: &[(&str, &str)] = &[
    ("sun", "Sun"),
    ("atmosphere", "Atmosphere"),
    ("sky", "Sky"),
    ("shadow", "Shadow"),
    ("radial", "Radial blur"),
    ("volumetric", "Volumetric"),
    ("camera", "Camera"),
    ("scene", "Scene"),
    ("shading", "Shading"),
];

/// Draws every group; returns the edits the user made this frame.
pub fn settings_ui(ui: &mut Ui, settings: &Settings) -> Vec<Edit> {
    let tree = settings.to_tree();
    let mut edits = Vec::new();
    let Some(all) = tree.as_table() else { return edits };
    let others = all.keys().filter(|k| all[*k].is_table() && !GROUPS.iter().any(|(g, _)| g == k));
    let groups =
        GROUPS.iter().map(|(g, t)| (*g, t.to_string())).chain(others.map(|k| (k.as_str(), k.replace('_', " "))));
    for (group, title) in groups {
        let Some(toml::Value::Table(table)) = tree.get(group) else { continue };
        egui::CollapsingHeader::new(title).default_open(matches!(group, "sun" | "volumetric")).show(ui, |ui| {
            for (name, value) in table {
                let key = format!("{group}.{name}");
                let edit = if key == VOLUMES_KEY { volumes_ui(ui, settings) } else { leaf_ui(ui, &key, name, value) };
                if let Some(v) = edit {
                    edits.push((key, v));
                }
            }
        });
    }
    egui::CollapsingHeader::new("Lights").default_open(!settings.lights.is_empty()).show(ui, |ui| {
        if let Some(v) = lights_ui(ui, settings) {
            edits.push((LIGHTS_KEY.to_string(), v));
        }
    });
    edits
}

/// A menu for a key that holds a name; returns the new name if changed.
pub fn choice_ui(ui: &mut Ui, key: &str, label: &str, current: &str) -> Option<String> {
    let names = choices(key);
    let mut picked = None;
    egui::ComboBox::from_label(label).selected_text(current).show_ui(ui, |ui| {
        for name in &names {
            if ui.selectable_label(*name == current, *name).clicked() && *name != current {
                picked = Some(name.to_string());
            }
        }
    });
    picked
}

fn leaf_ui(ui: &mut Ui, key: &str, name: &str, value: &toml::Value) -> Option<String> {
    match value {
        toml::Value::Boolean(b) => {
            let mut v = *b;
            ui.checkbox(&mut v, name).changed().then(|| v.to_string())
        }
        toml::Value::String(s) => choice_ui(ui, key, name, s),
        toml::Value::Float(f) => number_ui(ui, key, name, *f, false),
        toml::Value::Integer(i) => number_ui(ui, key, name, *i as f64, true),
        toml::Value::Array(items) => vector_ui(ui, key, name, items),
        _ => None,
    }
}

fn number_ui(ui: &mut Ui, key: &str, name: &str, value: f64, integer: bool) -> Option<String> {
    slider_ui(ui, range_of(key)?, name, value, integer)
}

fn slider_ui(ui: &mut Ui, range: &KeyRange, name: &str, value: f64, integer: bool) -> Option<String> {
    let key = range.key;
    let mut v = value;
    let wide = range.min >= 0.0 && range.max > 50.0 * range.min.max(1e-9);
    let slider = egui::Slider::new(&mut v, range.min..=range.max)
        .text(name)
        .suffix(if range.unit.is_empty() { String::new() } else { format!(" {}", range.unit) })
        .logarithmic(wide)
        .clamping(egui::SliderClamping::Always);
    let slider = if integer { slider.integer() } else { slider };
    let changed =
        ui.add(slider).on_hover_text(format!("{key}: {} to {} {}", range.min, range.max, range.unit)).changed();
    changed.then(|| if integer { format!("{}", v.round() as i64) } else { format!("{v}") })
}

fn vector_ui(ui: &mut Ui, key: &str, name: &str, items: &[toml::Value]) -> Option<String> {
    let range = range_of(key)?;
    let mut v: Vec<f64> = items.iter().map(|x| x.as_float().unwrap_or(0.0)).collect();
    let mut changed = false;
    ui.horizontal(|ui| {
        for c in v.iter_mut() {
            changed |= ui.add(egui::DragValue::new(c).speed(0.05).range(range.min..=range.max)).changed();
        }
        ui.label(format!("{name} ({})", range.unit));
    });
    let list: Vec<String> = v.iter().map(|c| format!("{c}")).collect();
    changed.then(|| format!("[{}]", list.join(", ")))
}

/// The fog volumes (`atmosphere.volumes`): each one's shape, centre, size, density and
/// soft edge, a button that removes it, and one that adds a volume on the ground where
/// the camera looks. Any change is one edit of the whole list.
fn volumes_ui(ui: &mut Ui, settings: &Settings) -> Option<String> {
    ui.label("Fog volumes");
    let [x, _, z] = settings.camera.target;
    let added = FogVolume { center: [x, 0.0, z], ..Default::default() };
    let list = list_ui(ui, &settings.atmosphere.volumes, "volume", "Add fog volume", added, volume_ui)?;
    Some(crate::settings::volumes_override(&list))
}

/// A list editor: one row per item (`row` draws it and says whether it changed, and may
/// ask for its removal), then an Add button while the list is under its cap. Returns
/// the edited list when anything changed, to be applied whole.
fn list_ui<T: crate::settings::ListItem + Clone>(
    ui: &mut Ui,
    items: &[T],
    id: &str,
    add_label: &str,
    added: T,
    mut row: impl FnMut(&mut Ui, usize, &mut T, &mut Option<usize>) -> bool,
) -> Option<Vec<T>> {
    let mut list = items.to_vec();
    let (mut changed, mut remove) = (false, None);
    for (i, item) in list.iter_mut().enumerate() {
        ui.push_id((id, i), |ui| changed |= row(ui, i, item, &mut remove));
    }
    if let Some(i) = remove {
        list.remove(i);
        changed = true;
    }
    if list.len() < T::MAX && ui.button(add_label).clicked() {
        list.push(added);
        changed = true;
    }
    changed.then_some(list)
}

fn volume_ui(ui: &mut Ui, i: usize, v: &mut FogVolume, remove: &mut Option<usize>) -> bool {
    let mut changed = false;
    ui.horizontal(|ui| {
        ui.label(format!("{i}:"));
        for (shape, name) in [(VolumeShape::Ellipsoid, "ellipsoid"), (VolumeShape::Box, "box")] {
            changed |= ui.selectable_value(&mut v.shape, shape, name).changed();
        }
        if ui.button("Remove").clicked() {
            *remove = Some(i);
        }
    });
    let [centre, size, density, edge] = [0, 1, 2, 3].map(|k| &VOLUME_RANGES[k]);
    changed |= drag3_ui(ui, centre, "centre", &mut v.center);
    changed |= drag3_ui(ui, size, "size", &mut v.size);
    if let Some(d) = slider_ui(ui, density, "density", v.density as f64, false) {
        v.density = d.parse().unwrap_or(v.density);
        changed = true;
    }
    // The edge's slider stops at half the smallest size, where the rule is.
    let most = v.size.iter().copied().fold(f32::INFINITY, f32::min) as f64 * 0.5;
    let edge = KeyRange { max: most.min(edge.max), ..*edge };
    if let Some(e) = slider_ui(ui, &edge, "soft edge", v.edge_m.min(most as f32) as f64, false) {
        v.edge_m = e.parse().unwrap_or(v.edge_m);
        changed = true;
    }
    changed
}

fn drag3_ui(ui: &mut Ui, range: &KeyRange, name: &str, v: &mut [f32; 3]) -> bool {
    let mut changed = false;
    ui.horizontal(|ui| {
        for c in v.iter_mut() {
            changed |= ui.add(egui::DragValue::new(c).speed(0.05).range(range.min..=range.max)).changed();
        }
        ui.label(format!("{name} ({})", range.unit));
    });
    changed
}

/// The local lights (`lights`): each one's kind, position, direction, intensity, colour,
/// cone and range, a button that removes it, and one that adds a lantern where the
/// camera looks. Any change is one edit of the whole list.
fn lights_ui(ui: &mut Ui, settings: &Settings) -> Option<String> {
    let [x, _, z] = settings.camera.target;
    let added = LightSettings { position: [x, 3.0, z], ..Default::default() };
    let list = list_ui(ui, &settings.lights, "light", "Add light", added, light_ui)?;
    Some(crate::settings::lights_override(&list))
}

fn light_ui(ui: &mut Ui, i: usize, l: &mut LightSettings, remove: &mut Option<usize>) -> bool {
    let mut changed = false;
    ui.horizontal(|ui| {
        ui.label(format!("{i}:"));
        for (kind, name) in [(LightKind::Point, "point"), (LightKind::Spot, "spot")] {
            changed |= ui.selectable_value(&mut l.kind, kind, name).changed();
        }
        if ui.button("Remove").clicked() {
            *remove = Some(i);
        }
    });
    let [position, direction, intensity, color, inner, outer, range] = [0, 1, 2, 3, 4, 5, 6].map(|k| &LIGHT_RANGES[k]);
    changed |= drag3_ui(ui, position, "position", &mut l.position);
    let mut slider = |range: &KeyRange, name: &str, v: &mut f32| {
        if let Some(x) = slider_ui(ui, range, name, *v as f64, false) {
            *v = x.parse().unwrap_or(*v);
            changed = true;
        }
    };
    slider(intensity, "intensity", &mut l.intensity_cd);
    slider(range, "range", &mut l.range_m);
    if l.kind == LightKind::Spot {
        // The inner cone's slider stops short of the outer one, where the rule is.
        let inner_range = KeyRange { max: (l.outer_deg - 0.1).max(0.0) as f64, ..*inner };
        slider(&inner_range, "inner", &mut l.inner_deg);
        // A shadowed spot's cone stops where its perspective map would, as the rule says.
        let widest = if l.shadows { crate::settings::MAX_SHADOWED_OUTER_DEG as f64 } else { outer.max };
        slider(&KeyRange { max: widest, ..*outer }, "outer", &mut l.outer_deg);
        let shadows = ui
            .checkbox(&mut l.shadows, "shadows")
            .on_hover_text("a perspective shadow map for this spot (cone at most 80°); point lights have none");
        if shadows.changed() {
            l.outer_deg = l.outer_deg.min(crate::settings::MAX_SHADOWED_OUTER_DEG);
            l.inner_deg = l.inner_deg.min(l.outer_deg - 0.1);
            changed = true;
        }
    } else if l.shadows {
        // Point lights have no shadow map: turning a shadowed spot into one drops it.
        l.shadows = false;
        changed = true;
    }
    changed |= drag3_ui(ui, direction, "direction", &mut l.direction);
    changed |= drag3_ui(ui, color, "colour", &mut l.color);
    changed
}
