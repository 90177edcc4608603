//! The review's player: the shown camera frame (streamed, so it may still be on its way) and
//! each vector feature plotted against frames.

use eframe::egui::{self, Color32};
use egui_plot::{Line, Plot, PlotPoints, VLine};

use pfp_lab::review::FrameStream;

/// Shown where the frame is not decoded yet.
pub const DECODING_LABEL: &str = "decoding…";

const COLOURS: [Color32; 6] = [
    Color32::from_rgb(230, 80, 80),
    Color32::from_rgb(80, 200, 80),
    Color32::from_rgb(90, 140, 255),
    Color32::from_rgb(230, 200, 60),
    Color32::from_rgb(200, 90, 230),
    Color32::from_rgb(120, 220, 220),
];

/// Frame `key.1` of episode `key.0` from `frames`, through `texture` (set again only when the
/// frame changes); a line saying so while the decoder is on its way to it.
pub(crate) fn frame_ui(
    ui: &mut egui::Ui,
    texture: &mut Option<(egui::TextureHandle, (u64, usize))>,
    frames: &FrameStream,
    key: (u64, usize),
) {
    let Some(rgb) = frames.get(key.1 as u64) else {
        match frames.error() {
            Some(e) => ui.label(format!("The frames cannot be decoded: {e}")),
            None => ui.label(DECODING_LABEL),
        };
        ui.ctx()
            .request_repaint_after(std::time::Duration::from_millis(10));
        return;
    };
    let src = &frames.source;
    let size = [src.width as usize, src.height as usize];
    let image = egui::ColorImage::from_rgb(size, &rgb);
    match texture {
        Some((tex, shown)) if *shown != key => {
            tex.set(image, egui::TextureOptions::LINEAR);
            *shown = key;
        }
        Some(_) => {}
        None => {
            let tex = ui
                .ctx()
                .load_texture("review", image, egui::TextureOptions::LINEAR);
            *texture = Some((tex, key));
        }
    }
    if let Some((tex, _)) = texture {
        let width = ui.available_width().min(480.0);
        let height = width * src.height as f32 / src.width.max(1) as f32;
        let sized = egui::load::SizedTexture::new(tex.id(), egui::vec2(width, height));
        ui.add(egui::Image::from_texture(sized));
    }
}

/// One vector feature of the episode against frames, the shown frame marked.
pub(crate) fn vector_plot(
    ui: &mut egui::Ui,
    episode: u64,
    v: &pfp_lerobot::EpisodeVector,
    frame: usize,
) {
    ui.label(&v.key);
    Plot::new(format!("review {} {episode}", v.key))
        .height(110.0)
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .allow_boxed_zoom(false)
        .x_axis_label("frame")
        .show(ui, |plot| {
            let joints = v.frames.first().map_or(0, Vec::len);
            for j in 0..joints {
                let points: PlotPoints = v
                    .frames
                    .iter()
                    .enumerate()
                    .map(|(t, row)| [t as f64, f64::from(row[j])])
                    .collect();
                let name = v.names.get(j).cloned().unwrap_or_else(|| j.to_string());
                plot.line(Line::new(name, points).color(COLOURS[j % COLOURS.len()]));
            }
            plot.vline(VLine::new("frame", frame as f64).color(Color32::WHITE));
        });
}
