//! Small time plots painted directly: joint positions and goals, perception error.

use std::collections::VecDeque;

use eframe::egui::{self, Color32, Pos2, Stroke};
use pfp_api::ARM_JOINTS;

use crate::deploy::Snapshot;

/// Samples kept (10 s at 30 Hz).
const KEEP: usize = 300;

const JOINT_COLOURS: [Color32; ARM_JOINTS] = [
    Color32::from_rgb(230, 80, 80),
    Color32::from_rgb(80, 200, 80),
    Color32::from_rgb(90, 140, 255),
    Color32::from_rgb(230, 200, 60),
    Color32::from_rgb(200, 90, 230),
];

/// Recent joint positions and goals (radians) and perception errors (mm), one entry per
/// control tick seen by the GUI.
#[derive(Debug, Default)]
pub struct History {
    last_tick: Option<u64>,
    position: VecDeque<[f64; ARM_JOINTS]>,
    goal: VecDeque<[f64; ARM_JOINTS]>,
    cube_error_mm: VecDeque<f64>,
}

impl History {
    pub fn push(&mut self, snap: &Snapshot) {
        if self.last_tick == Some(snap.tick) || snap.frame.is_none() {
            return;
        }
        self.last_tick = Some(snap.tick);
        if self.position.len() == KEEP {
            self.position.pop_front();
            self.goal.pop_front();
            self.cube_error_mm.pop_front();
        }
        self.position.push_back(snap.joints.position_rad);
        self.goal.push_back(snap.joints.goal_rad);
        let err = snap
            .perception_error_mm()
            .map_or(f64::NAN, |(cube, _)| cube);
        self.cube_error_mm.push_back(err);
    }

    pub fn clear(&mut self) {
        *self = Self::default();
    }

    pub fn joints_ui(&self, ui: &mut egui::Ui) {
        ui.label("Joint positions (solid) and goals (thin), rad");
        let series: Vec<(Vec<f64>, Color32, f32)> = (0..ARM_JOINTS)
            .flat_map(|j| {
                [
                    (
                        self.position.iter().map(|p| p[j]).collect(),
                        JOINT_COLOURS[j],
                        2.0,
                    ),
                    (
                        self.goal.iter().map(|g| g[j]).collect(),
                        JOINT_COLOURS[j],
                        1.0,
                    ),
                ]
            })
            .collect();
        plot_ui(ui, &series);
    }

    pub fn error_ui(&self, ui: &mut egui::Ui) {
        let last = self.cube_error_mm.iter().rev().find(|v| v.is_finite());
        ui.label(match last {
            Some(v) => format!("Predicted cube error: {v:.1} mm"),
            None => "Predicted cube error: -".to_string(),
        });
        let series = [(
            self.cube_error_mm.iter().copied().collect(),
            Color32::LIGHT_YELLOW,
            2.0,
        )];
        plot_ui(ui, &series);
    }
}

/// Lines over a shared, automatically fitted y range; NaN values are gaps.
fn plot_ui(ui: &mut egui::Ui, series: &[(Vec<f64>, Color32, f32)]) {
    let size = egui::vec2(ui.available_width(), 90.0);
    let (rect, _) = ui.allocate_exact_size(size, egui::Sense::hover());
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 2.0, ui.visuals().extreme_bg_color);
    let finite = series
        .iter()
        .flat_map(|s| s.0.iter())
        .filter(|v| v.is_finite());
    let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
        (lo.min(v), hi.max(v))
    });
    if !lo.is_finite() {
        return;
    }
    let span = (hi - lo).max(1e-6);
    for (values, colour, width) in series {
        let n = values.len().max(2) - 1;
        let mut run = Vec::new();
        for (i, v) in values.iter().enumerate() {
            if !v.is_finite() {
                if run.len() > 1 {
                    painter.line(std::mem::take(&mut run), Stroke::new(*width, *colour));
                }
                run.clear();
                continue;
            }
            let x = rect.left() + rect.width() * (i as f32 / n as f32);
            let y = rect.bottom() - rect.height() * ((v - lo) / span) as f32;
            run.push(Pos2::new(x, y));
        }
        if run.len() > 1 {
            painter.line(run, Stroke::new(*width, *colour));
        }
    }
}
