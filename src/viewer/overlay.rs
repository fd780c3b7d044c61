//! The timings overlay: GPU milliseconds per pass as numbers and bars, plus FPS.

use egui::{Color32, Ui};

/// Per-pass times of the last frame and a smoothed frame rate.
#[derive(Default)]
pub struct Timings {
    pub passes: Vec<(&'static str, f64)>,
    /// CPU milliseconds for the whole frame, the fallback without timestamps.
    pub cpu_frame_ms: f64,
    pub gpu: bool,
    /// The shown frame reused the shadow map: its row reads "cached".
    pub shadow_cached: bool,
    fps: f64,
}

impl Timings {
    /// A frame's figures; `passes` is `None` where no newer frame's timestamps came back,
    /// and the last ones stay. Those passes may be a frame or two older than this one, so
    /// whether their frame kept its shadow map is read from them (no shadow pass), not
    /// from the current frame.
    pub fn update(&mut self, passes: Option<Vec<(&'static str, f64)>>, cpu_frame_ms: f64, gpu: bool) {
        if let Some(passes) = passes {
            self.shadow_cached = !passes.iter().any(|(name, _)| *name == "shadow");
            self.passes = passes;
        }
        self.cpu_frame_ms = cpu_frame_ms;
        self.gpu = gpu;
        let fps = 1000.0 / cpu_frame_ms.max(1e-3);
        self.fps = if self.fps == 0.0 { fps } else { self.fps * 0.9 + fps * 0.1 };
    }

    pub fn ui(&self, ui: &mut Ui) {
        ui.label(format!("{:.1} FPS ({:.1} ms CPU frame)", self.fps, self.cpu_frame_ms));
        if !self.gpu {
            ui.label("CPU wall time (no GPU timestamps on this device)");
            return;
        }
        let total: f64 = self.passes.iter().map(|(_, ms)| ms).sum();
        ui.label(format!("GPU {total:.2} ms (timestamp queries)"));
        let widest = self.passes.iter().map(|(_, ms)| *ms).fold(1e-6, f64::max);
        if self.shadow_cached {
            ui.horizontal(|ui| {
                ui.add_sized([90.0, 14.0], egui::Label::new("shadow"));
                ui.add_sized([60.0, 14.0], egui::Label::new("cached"));
            });
        }
        for (name, ms) in &self.passes {
            ui.horizontal(|ui| {
                ui.add_sized([90.0, 14.0], egui::Label::new(*name));
                ui.add_sized([60.0, 14.0], egui::Label::new(format!("{ms:7.2} ms")));
                let (rect, _) = ui.allocate_exact_size(egui::vec2(120.0, 10.0), egui::Sense::hover());
                let w = (ms / widest) as f32 * rect.width();
                let bar = egui::Rect::from_min_size(rect.min, egui::vec2(w, rect.height()));
                ui.painter().rect_filled(bar, 2.0, Color32::from_rgb(230, 180, 60));
            });
        }
    }
}
