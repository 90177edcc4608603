//! Time plots (egui_plot): joint positions and goals, perception error.

use std::collections::VecDeque;

use eframe::egui::{self, Color32};
use egui_plot::{Line, Plot, PlotPoints};
use pfp_api::ARM_JOINTS;

use pfp_deploy::Snapshot;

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
        let names = [
            "shoulder_pan",
            "shoulder_lift",
            "elbow_flex",
            "wrist_flex",
            "wrist_roll",
        ];
        let series: Vec<Series> = (0..ARM_JOINTS)
            .flat_map(|j| {
                [
                    Series {
                        name: names[j].to_string(),
                        values: self.position.iter().map(|p| p[j]).collect(),
                        colour: JOINT_COLOURS[j],
                        width: 2.0,
                    },
                    Series {
                        name: format!("{} goal", names[j]),
                        values: self.goal.iter().map(|g| g[j]).collect(),
                        colour: JOINT_COLOURS[j],
                        width: 1.0,
                    },
                ]
            })
            .collect();
        plot_ui(ui, "joints", &series);
    }

    pub fn error_ui(&self, ui: &mut egui::Ui) {
        let last = self.cube_error_mm.iter().rev().find(|v| v.is_finite());
        ui.label(match last {
            Some(v) => format!("Predicted cube error: {v:.1} mm"),
            None => "Predicted cube error: -".to_string(),
        });
        let series = [Series {
            name: "cube error, mm".into(),
            values: self.cube_error_mm.iter().copied().collect(),
            colour: Color32::LIGHT_YELLOW,
            width: 2.0,
        }];
        plot_ui(ui, "perception error", &series);
    }
}

/// One line of a plot; NaN values are gaps.
struct Series {
    name: String,
    values: Vec<f64>,
    colour: Color32,
    width: f32,
}

/// An `egui_plot` of the series against control ticks (0 = the latest); fixed in place so the
/// panel does not pan or zoom by accident.
fn plot_ui(ui: &mut egui::Ui, id: &str, series: &[Series]) {
    Plot::new(id)
        .height(100.0)
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .allow_boxed_zoom(false)
        .x_axis_label("control ticks")
        .show(ui, |plot| {
            for s in series {
                let n = s.values.len() as f64;
                let mut run: Vec<[f64; 2]> = Vec::new();
                let flush = |run: &mut Vec<[f64; 2]>, plot: &mut egui_plot::PlotUi<'_>| {
                    if !run.is_empty() {
                        let points = PlotPoints::from(std::mem::take(run));
                        plot.line(
                            Line::new(s.name.clone(), points)
                                .color(s.colour)
                                .width(s.width),
                        );
                    }
                };
                for (i, v) in s.values.iter().enumerate() {
                    if v.is_finite() {
                        run.push([i as f64 + 1.0 - n, *v]);
                    } else {
                        flush(&mut run, plot);
                    }
                }
                flush(&mut run, plot);
            }
        });
}
