//! The settings panel, generated from the settings tree itself: every key appears,
//! with the widget its type calls for and the unit and range from the range table, so
//! the panel can never fall out of step with [`Settings`].

use crate::settings::{choices, range_of, Settings};
use egui::Ui;

/// One edit made in the panel: a dotted key and its new value, in `--set` syntax.
pub type Edit = (String, String);

/// The groups in display order, with their titles. Groups not listed (a new
/// technique's) follow, titled by their key.
const GROUPS: &[(&str, &str)] = &[
    ("sun", "Sun"),
    ("atmosphere", "Atmosphere"),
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
                if let Some(v) = leaf_ui(ui, &key, name, value) {
                    edits.push((key, v));
                }
            }
        });
    }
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
    let range = range_of(key)?;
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
