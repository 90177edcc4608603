//! The camera overlay: the predicted and true cube and target, the predicted end-effector-to-
//! cube displacement, projected into the frame with the source's camera model, then drawn.

use eframe::egui::{self, Color32, Pos2, Rect, Stroke};

use pfp_deploy::Snapshot;

/// Which overlay items are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OverlayToggles {
    pub predicted_cube: bool,
    pub predicted_target: bool,
    pub true_cube: bool,
    pub true_target: bool,
    pub ee_to_cube: bool,
}

impl Default for OverlayToggles {
    fn default() -> Self {
        Self {
            predicted_cube: true,
            predicted_target: true,
            true_cube: true,
            true_target: true,
            ee_to_cube: true,
        }
    }
}

/// What a mark shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MarkKind {
    PredictedCube,
    PredictedTarget,
    TrueCube,
    TrueTarget,
    /// From the predicted cube to the predicted end effector.
    EeToCube,
}

/// One overlay item in frame pixels (origin top-left); arrows also have an end point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mark {
    pub kind: MarkKind,
    pub at_px: [f64; 2],
    pub to_px: Option<[f64; 2]>,
}

/// The marks of a snapshot (none without a frame or a camera model).
pub fn marks(snap: &Snapshot, toggles: &OverlayToggles) -> Vec<Mark> {
    let (Some(frame), Some(camera)) = (&snap.frame, &snap.camera) else {
        return Vec::new();
    };
    let project = |p: [f32; 3]| camera.project_f32(p, frame.width, frame.height);
    let mut out = Vec::new();
    let mut point = |on: bool, kind, p: Option<[f32; 3]>| {
        if let Some(at_px) = p.filter(|_| on).and_then(project) {
            out.push(Mark {
                kind,
                at_px,
                to_px: None,
            });
        }
    };
    let (pred, truth) = (snap.predicted, snap.truth);
    point(
        toggles.true_target,
        MarkKind::TrueTarget,
        truth.map(|s| s.target_pos()),
    );
    point(
        toggles.true_cube,
        MarkKind::TrueCube,
        truth.map(|s| s.cube_pos()),
    );
    point(
        toggles.predicted_target,
        MarkKind::PredictedTarget,
        pred.map(|s| s.target_pos()),
    );
    point(
        toggles.predicted_cube,
        MarkKind::PredictedCube,
        pred.map(|s| s.cube_pos()),
    );
    if let Some(p) = pred.filter(|_| toggles.ee_to_cube) {
        let cube = p.cube_pos();
        let d = p.ee_minus_cube();
        let ee = [cube[0] + d[0], cube[1] + d[1], cube[2] + d[2]];
        if let (Some(at_px), Some(to)) = (project(cube), project(ee)) {
            out.push(Mark {
                kind: MarkKind::EeToCube,
                at_px,
                to_px: Some(to),
            });
        }
    }
    out
}

pub(crate) const PREDICTED: Color32 = Color32::from_rgb(255, 220, 0);
pub(crate) const TRUE: Color32 = Color32::from_rgb(0, 230, 255);
pub(crate) const ARROW: Color32 = Color32::from_rgb(255, 120, 255);

/// Draws `marks` of a `frame_side`-pixel frame shown in `rect`.
pub fn paint(painter: &egui::Painter, rect: Rect, frame_px: [u32; 2], marks: &[Mark]) {
    let sx = rect.width() / frame_px[0].max(1) as f32;
    let sy = rect.height() / frame_px[1].max(1) as f32;
    let to_screen =
        |p: [f64; 2]| Pos2::new(rect.min.x + p[0] as f32 * sx, rect.min.y + p[1] as f32 * sy);
    let r = 0.02 * rect.width().max(40.0);
    for m in marks {
        let at = to_screen(m.at_px);
        match m.kind {
            MarkKind::PredictedCube => {
                painter.circle_stroke(at, r, Stroke::new(2.0, PREDICTED));
            }
            MarkKind::PredictedTarget => {
                painter.rect_stroke(
                    Rect::from_center_size(at, egui::vec2(2.0 * r, 2.0 * r)),
                    0.0,
                    Stroke::new(2.0, PREDICTED),
                    egui::StrokeKind::Middle,
                );
            }
            MarkKind::TrueCube | MarkKind::TrueTarget => {
                let s = Stroke::new(2.0, TRUE);
                let d = if m.kind == MarkKind::TrueCube {
                    r
                } else {
                    1.4 * r
                };
                painter.line_segment([at - egui::vec2(d, d), at + egui::vec2(d, d)], s);
                painter.line_segment([at - egui::vec2(d, -d), at + egui::vec2(d, -d)], s);
            }
            MarkKind::EeToCube => {
                if let Some(to) = m.to_px {
                    painter.arrow(at, to_screen(to) - at, Stroke::new(2.0, ARROW));
                }
            }
        }
    }
}

/// The overlay toggles and legend.
pub fn toggles_ui(ui: &mut egui::Ui, t: &mut OverlayToggles) {
    ui.heading("Overlay");
    ui.checkbox(&mut t.predicted_cube, "predicted cube (yellow circle)");
    ui.checkbox(&mut t.predicted_target, "predicted target (yellow square)");
    ui.checkbox(&mut t.true_cube, "true cube (small cyan cross)");
    ui.checkbox(&mut t.true_target, "true target (large cyan cross)");
    ui.checkbox(
        &mut t.ee_to_cube,
        "predicted gripper from cube (magenta arrow)",
    );
}
