//! The status line and the camera view with its overlay.

use eframe::egui::{self, Color32, RichText};

use super::{PfpApp, overlay};

pub fn status_ui(ui: &mut egui::Ui, app: &PfpApp) {
    let s = app.snapshot();
    ui.horizontal_wrapped(|ui| {
        let state = RichText::new(s.state.label()).strong();
        let state = if s.state == pfp_deploy::RunState::EmergencyStopped {
            state.color(Color32::RED)
        } else {
            state
        };
        ui.label(state);
        let source = if s.source.is_empty() {
            "no source open: press Start"
        } else {
            &s.source
        };
        ui.label(format!("Source: {source}"));
        let f = |v: Option<f64>, unit: &str| v.map_or("-".into(), |v| format!("{v:.1} {unit}"));
        ui.label(format!("Rate: {}", f(s.achieved_hz, "Hz")));
        ui.label(format!(
            "Inference: {} (p99 {})",
            f(s.inference_ms, "ms"),
            f(s.inference_window_ms.map(|p| p.p99), "ms")
        ));
        ui.label(format!(
            "Missed deadlines: {} ({} ticks skipped, {} cycles held on a failed read)",
            s.missed_deadlines, s.skipped_ticks, s.missed_cycles
        ));
        ui.label(format!(
            "Episodes: {} ({} succeeded), step {}",
            s.episodes_done, s.successes, s.episode_steps
        ));
        ui.label(format!("Actions: {}", s.actions_applied));
        super::takeover_ui::status_ui(ui, app);
        if let Some(c) = &s.connection {
            let leader = c
                .leader_port
                .as_deref()
                .map_or(String::new(), |p| format!(", leader {p}"));
            ui.label(format!(
                "Arm: follower {} ({} motors){leader}, {} bus retries, {} failures",
                c.follower_port, c.motors, c.follower_bus.retries, c.bus_failures
            ));
            ui.label(format!(
                "Camera: {} at {}, {} errors",
                c.camera,
                f(c.camera_fps, "fps"),
                c.camera_errors
            ));
        }
        if let Some(r) = &s.recording {
            let phase = if s.resetting {
                "resetting the scene"
            } else {
                "recording"
            };
            ui.label(format!(
                "Recording ({phase}): {} episodes saved in {}, {} frames in this one, {} dropped, \
                 {} re-recorded",
                r.episodes, r.root, r.frames, r.dropped, r.discarded
            ));
        }
    });
    if let Some(e) = app.error() {
        ui.colored_label(Color32::from_rgb(255, 110, 110), format!("Error: {e}"));
    }
}

/// Accessibility label of the camera image (the calibration tool's click target).
pub const CAMERA_IMAGE_LABEL: &str = "Camera image";

pub fn camera_ui(ui: &mut egui::Ui, app: &mut PfpApp) {
    let snap = app.snapshot().clone();
    let Some(frame) = &snap.frame else {
        ui.centered_and_justified(|ui| {
            ui.label("Choose a source and a policy, then press Start.");
        });
        return;
    };
    if app
        .texture
        .as_ref()
        .is_none_or(|(_, tick)| *tick != snap.tick)
    {
        let size = [frame.width as usize, frame.height as usize];
        let image = egui::ColorImage::from_rgb(size, &frame.rgb);
        match &mut app.texture {
            Some((tex, tick)) => {
                tex.set(image, egui::TextureOptions::LINEAR);
                *tick = snap.tick;
            }
            None => {
                let tex = ui
                    .ctx()
                    .load_texture("camera", image, egui::TextureOptions::LINEAR);
                app.texture = Some((tex, snap.tick));
            }
        }
    }
    let Some((tex, _)) = &app.texture else {
        return;
    };
    let grasp = snap.predicted.map(|p| p.grasp().clamp(0.0, 1.0));
    // The camera and, beside it, the belief map (which needs no camera pose).
    let side = ((ui.available_width() - 8.0) / 2.0)
        .min(ui.available_height() - 40.0)
        .max(64.0);
    let sized = egui::load::SizedTexture::new(tex.id(), egui::vec2(side, side));
    let response = ui
        .horizontal(|ui| {
            let r = ui.add(egui::Image::from_texture(sized).sense(egui::Sense::click()));
            r.widget_info(|| {
                egui::WidgetInfo::labeled(egui::Role::Image, true, CAMERA_IMAGE_LABEL)
            });
            crate::belief::belief_ui(ui, side, snap.predicted, snap.truth, &app.overlay);
            r
        })
        .inner;
    if let (Some(tool), Some(pos)) = (app.calibration.as_mut(), response.interact_pointer_pos())
        && response.clicked()
    {
        let r = response.rect;
        let px = [
            f64::from((pos.x - r.min.x) / r.width()) * f64::from(frame.width),
            f64::from((pos.y - r.min.y) / r.height()) * f64::from(frame.height),
        ];
        tool.click(px, (frame.width, frame.height));
    }
    let marks = overlay::marks(&snap, &app.overlay);
    overlay::paint(
        ui.painter(),
        response.rect,
        [frame.width, frame.height],
        &marks,
    );
    if let Some(tool) = &app.calibration {
        tool.paint(ui.painter(), response.rect, [frame.width, frame.height]);
    }
    super::takeover_ui::paint_banner(ui.painter(), response.rect, app);
    ui.horizontal(|ui| {
        ui.label("Grasp probability");
        let bar = egui::ProgressBar::new(grasp.unwrap_or(0.0)).desired_width(side * 0.6);
        let text = grasp.map_or("-".to_string(), |g| format!("{g:.2}"));
        ui.add(bar.text(text));
        if let Some((cube, target)) = snap.perception_error_mm() {
            ui.label(format!("error: cube {cube:.0} mm, target {target:.0} mm"));
        }
    });
}
