//! The left panel: source, policy, run controls and the emergency stop.

use eframe::egui::{self, Color32, RichText};

use super::PfpApp;
use super::overlay;
use crate::deploy::Command;

/// Label of the emergency-stop button (Space does the same).
pub const ESTOP_LABEL: &str = "EMERGENCY STOP";
/// Label of the policy field.
pub const POLICY_LABEL: &str = "Policy file or oracle";

pub fn controls_ui(ui: &mut egui::Ui, app: &mut PfpApp) {
    let estop = egui::Button::new(
        RichText::new(ESTOP_LABEL)
            .size(22.0)
            .strong()
            .color(Color32::WHITE),
    )
    .fill(Color32::from_rgb(200, 20, 20))
    .min_size(egui::vec2(ui.available_width(), 64.0));
    if ui
        .add(estop)
        .on_hover_text("Stops sending actions at once (key: Space). Reset clears it.")
        .clicked()
    {
        app.emergency_stop();
    }
    ui.add_space(8.0);

    ui.heading("Source");
    egui::ComboBox::from_label("Source")
        .selected_text("Simulator")
        .show_ui(ui, |ui| {
            // Camera and arm sources come in a later version.
            _ = ui.selectable_label(true, "Simulator");
        });
    let s = &mut app.settings;
    egui::ComboBox::from_label("Domain")
        .selected_text(s.domain.clone())
        .show_ui(ui, |ui| {
            for d in ["train", "target"] {
                ui.selectable_value(&mut s.domain, d.to_string(), d);
            }
        });
    ui.horizontal(|ui| {
        let label = ui.label("Seed");
        ui.add(egui::DragValue::new(&mut s.seed))
            .labelled_by(label.id);
    });
    ui.horizontal(|ui| {
        let label = ui.label("Rate (Hz)");
        ui.add(egui::DragValue::new(&mut s.hz).range(1.0..=120.0))
            .labelled_by(label.id);
    });

    ui.add_space(8.0);
    ui.heading("Policy");
    let label = ui.label(POLICY_LABEL);
    ui.add(egui::TextEdit::singleline(&mut s.policy).desired_width(f32::INFINITY))
        .labelled_by(label.id)
        .on_hover_text("A model file (.onnx, .safetensors) or `oracle` (simulator only)");

    ui.add_space(8.0);
    ui.horizontal(|ui| {
        if ui.button("Start").clicked() {
            app.start();
        }
        if ui.button("Pause").clicked() {
            app.send(Command::Pause);
        }
        if ui.button("Stop").clicked() {
            app.send(Command::Stop);
        }
        if ui.button("Reset").clicked() {
            app.send(Command::Reset);
        }
    });
    ui.label("Changed settings take effect at the next Start.");

    ui.add_space(8.0);
    ui.separator();
    overlay::toggles_ui(ui, &mut app.overlay);
}
