//! The belief map: the table seen from above, in the table frame (x forward from the arm's
//! base, up the map; y to the base's left, left on the map), with the policy's predicted cube,
//! target and gripper, the grasp probability, and the areas where the task places the cube and
//! the target. It needs no camera pose: the prediction is already in the table frame. In the
//! simulator the truth is drawn too, as on the camera view.

use eframe::egui;
use egui::{Color32, Pos2, Rect, Stroke, StrokeKind, pos2, vec2};

use pfp_api::SceneState;

use crate::overlay::{ARROW, OverlayToggles, PREDICTED, TRUE};

/// The map's accessible label (kittest cases find it by this).
pub const BELIEF_MAP_LABEL: &str = "Belief map (table from above)";

/// The part of the table shown: x (forward) and y (left), metres.
const X_RANGE_M: [f32; 2] = [0.0, 0.40];
const Y_RANGE_M: [f32; 2] = [-0.20, 0.20];
/// Drawn edge of the cube, metres (the nominal cube).
const CUBE_EDGE_M: f32 = 0.03;

/// Where table point `(x, y)` (metres) lands in `rect`, the map's square.
pub fn to_screen(rect: Rect, x: f32, y: f32) -> Pos2 {
    let span = (X_RANGE_M[1] - X_RANGE_M[0]).max(Y_RANGE_M[1] - Y_RANGE_M[0]);
    let s = rect.width().min(rect.height()) / span;
    pos2(
        rect.center().x - (y - (Y_RANGE_M[0] + Y_RANGE_M[1]) / 2.0) * s,
        rect.max.y - (x - X_RANGE_M[0]) * s,
    )
}

/// The gripper's position the policy believes: the predicted cube plus its gripper-to-cube
/// offset.
fn gripper(s: &SceneState) -> [f32; 3] {
    let (c, d) = (s.cube_pos(), s.ee_minus_cube());
    [c[0] + d[0], c[1] + d[1], c[2] + d[2]]
}

/// Draws the map of `predicted` (and `truth`, where known) into a `side`-point square.
pub fn belief_ui(
    ui: &mut egui::Ui,
    side: f32,
    predicted: Option<SceneState>,
    truth: Option<SceneState>,
    toggles: &OverlayToggles,
) {
    let (response, painter) = ui.allocate_painter(vec2(side, side), egui::Sense::hover());
    response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Image, true, BELIEF_MAP_LABEL));
    let rect = response.rect;
    let at = |x: f32, y: f32| to_screen(rect, x, y);
    let scale = at(0.0, 0.0).y - at(1.0, 0.0).y;
    painter.rect_filled(rect, 4.0, Color32::from_gray(28));
    // A grid every 5 cm, and the arm's base at the origin.
    let grid = Stroke::new(1.0, Color32::from_gray(48));
    for i in 0..=8 {
        let x = X_RANGE_M[0] + 0.05 * i as f32;
        painter.line_segment([at(x, Y_RANGE_M[0]), at(x, Y_RANGE_M[1])], grid);
        let y = Y_RANGE_M[0] + 0.05 * i as f32;
        painter.line_segment([at(X_RANGE_M[0], y), at(X_RANGE_M[1], y)], grid);
    }
    painter.circle_filled(at(0.0, 0.0), 0.03 * scale, Color32::from_gray(90));
    // Where the task places the cube and the target.
    let task = pfp_sim::Task::default();
    let r = task.position_range_m as f32;
    for (xy, color) in [
        (
            task.cube_nominal_xy_m,
            Color32::from_rgba_unmultiplied(220, 60, 60, 40),
        ),
        (
            task.target_nominal_xy_m,
            Color32::from_rgba_unmultiplied(60, 200, 90, 40),
        ),
    ] {
        let (x, y) = (xy[0] as f32, xy[1] as f32);
        painter.rect_filled(
            Rect::from_two_pos(at(x - r, y - r), at(x + r, y + r)),
            0.0,
            color,
        );
    }
    // As on the camera view: the cube a circle (its edge across), the target a square (the
    // placing tolerance across).
    let cube = |p: [f32; 3], color: Color32| {
        painter.circle_stroke(
            at(p[0], p[1]),
            CUBE_EDGE_M / 2.0 * scale,
            Stroke::new(2.0, color),
        );
    };
    let target = |p: [f32; 3], color: Color32| {
        let h = task.place_tolerance_m as f32;
        let square = Rect::from_two_pos(at(p[0] - h, p[1] - h), at(p[0] + h, p[1] + h));
        painter.rect_stroke(square, 1.0, Stroke::new(2.0, color), StrokeKind::Middle);
    };
    if let Some(t) = truth {
        if toggles.true_target {
            target(t.target_pos(), TRUE);
        }
        if toggles.true_cube {
            cube(t.cube_pos(), TRUE);
        }
    }
    let text = |pos: Pos2, s: String, color: Color32| {
        painter.text(
            pos,
            egui::Align2::LEFT_TOP,
            s,
            egui::FontId::proportional(12.0),
            color,
        );
    };
    match predicted {
        Some(p) => {
            if toggles.predicted_target {
                target(p.target_pos(), PREDICTED);
            }
            if toggles.predicted_cube {
                cube(p.cube_pos(), PREDICTED);
            }
            let g = gripper(&p);
            if toggles.ee_to_cube {
                let c = p.cube_pos();
                painter.arrow(
                    at(g[0], g[1]),
                    at(c[0], c[1]) - at(g[0], g[1]),
                    Stroke::new(1.5, ARROW),
                );
            }
            painter.circle_filled(at(g[0], g[1]), 4.0, ARROW);
            let grasp = p.grasp().clamp(0.0, 1.0);
            text(
                rect.min + vec2(6.0, 4.0),
                format!("grasp {grasp:.2}   gripper height {:.0} mm", g[2] * 1e3),
                PREDICTED,
            );
        }
        None => text(
            rect.min + vec2(6.0, 4.0),
            "no prediction (the policy predicts no scene state)".into(),
            Color32::GRAY,
        ),
    }
    text(
        pos2(rect.min.x + 6.0, rect.max.y - 18.0),
        "top view · yellow: belief (cube circle, target square, magenta: gripper) · cyan: truth · 5 cm grid".into(),
        Color32::from_gray(150),
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_map_puts_forward_up_and_left_left() {
        let rect = Rect::from_min_size(pos2(10.0, 20.0), vec2(400.0, 400.0));
        let base = to_screen(rect, 0.0, 0.0);
        assert_eq!(base, pos2(210.0, 420.0), "the base at the bottom centre");
        let ahead = to_screen(rect, 0.2, 0.0);
        assert!((ahead.y - 220.0).abs() < 1e-3 && ahead.x == base.x);
        let left = to_screen(rect, 0.0, 0.1);
        assert!(left.x < base.x && (base.x - left.x - 100.0).abs() < 1e-3);
    }
}
