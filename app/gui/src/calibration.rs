//! The camera calibration tool: click the target's known points on the live image, solve the
//! camera's pose, check it by drawing every point back, and save the camera pose file that the
//! hardware source then uses for the overlay.

use std::path::{Path, PathBuf};

use eframe::egui::{self, Color32, Pos2, Rect, Stroke};

use pfp_deploy::Frame;
use pfp_lab::desk::{DeskDomain, Snapshot};

use pfp_deploy::{
    CameraFit, CameraPoseFile, KnownPoint, PointPair, load_known_points, solve_camera,
};

/// Label of the button that opens the tool.
pub const CALIBRATE_LABEL: &str = "Calibrate camera";
/// Label of the button, shown once a pose is saved, that makes a domain from the view.
pub const MAKE_DOMAIN_LABEL: &str = "Make a training domain from this view";

/// Label of the check box that gives the made domain a measured cube edge.
pub const CUBE_EDGE_LABEL: &str = "Cube edge measured (mm)";
/// Label of the check box that gives the made domain a measured cube mass.
pub const CUBE_MASS_LABEL: &str = "Cube mass weighed (g)";
/// The values the two check boxes start from: a 30 mm, 50 g cube.
const CUBE_START: (f64, f64) = (30.0, 50.0);
/// Label of the check box that puts the simulator's distractor objects on the made domain's
/// table, for a desk with other things on it.
pub const CLUTTER_LABEL: &str = "Other things on the table";
/// How many distractors the clutter check box asks for, `[min, max]` per episode: the
/// recipe measured in `app/README.md` ("Training on recorded sets", row (e)).
pub const CLUTTER_RANGE: [u32; 2] = [2, 4];

/// The domain made from the calibrated view: where it was written, what it estimated, the
/// frame with the masks drawn over it.
#[derive(Debug, Clone)]
pub struct MadeDomain {
    pub file: PathBuf,
    pub desk: DeskDomain,
    pub width: u32,
    pub height: u32,
    pub masks_rgb: Vec<u8>,
}

/// The domain file written beside a camera pose file `camera.toml`: `camera_domain.toml`.
pub fn domain_file_for(pose: &Path) -> PathBuf {
    let stem = pose
        .file_stem()
        .map_or("camera".into(), |s| s.to_string_lossy().into_owned());
    pose.with_file_name(format!("{stem}_domain.toml"))
}

#[derive(Debug, Clone)]
pub struct CalibrationTool {
    pub points: Vec<KnownPoint>,
    /// Where each point was clicked, frame pixels.
    pub clicks: Vec<Option<[f64; 2]>>,
    /// The point the next click places.
    pub next: usize,
    /// Frame size of the clicks.
    pub frame: Option<(u32, u32)>,
    pub fit: Option<CameraFit>,
    pub message: Option<String>,
    /// The pose file last saved.
    pub saved: Option<PathBuf>,
    /// The domain made from the view, once asked for.
    pub made: Option<MadeDomain>,
    /// The cube as measured, for the made domain (none: the base domain's cube).
    pub cube: pfp_lab::desk::MeasuredCube,
    /// Whether the made domain puts distractors on its table (`CLUTTER_RANGE`).
    pub clutter: bool,
    masks_texture: MasksTexture,
}

/// The masks image's texture, once uploaded.
#[derive(Clone, Default)]
struct MasksTexture(Option<egui::TextureHandle>);

impl std::fmt::Debug for MasksTexture {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.is_some() { "uploaded" } else { "none" })
    }
}

impl CalibrationTool {
    pub fn new(points: Vec<KnownPoint>) -> Self {
        Self {
            clicks: vec![None; points.len()],
            points,
            next: 0,
            frame: None,
            fit: None,
            message: None,
            saved: None,
            made: None,
            cube: Default::default(),
            clutter: false,
            masks_texture: MasksTexture::default(),
        }
    }

    /// The tool with the shipped target (`assets/calibration_points.toml`).
    pub fn with_shipped_target() -> anyhow::Result<Self> {
        let path = pfp_deploy::paths::repo_root().join("assets/calibration_points.toml");
        Ok(Self::new(load_known_points(&path)?))
    }

    /// Places the current point at `pixel` of a `size` frame and moves to the next one.
    pub fn click(&mut self, pixel: [f64; 2], size: (u32, u32)) {
        if self.frame.is_some_and(|f| f != size) {
            self.clicks.iter_mut().for_each(|c| *c = None);
            self.next = 0;
        }
        self.frame = Some(size);
        if let Some(c) = self.clicks.get_mut(self.next) {
            *c = Some(pixel);
            self.next += 1;
        }
        self.fit = None;
    }

    /// Skips the current point (not visible in the image).
    pub fn skip(&mut self) {
        self.next = (self.next + 1).min(self.points.len());
    }

    pub fn pairs(&self) -> Vec<PointPair> {
        self.points
            .iter()
            .zip(&self.clicks)
            .filter_map(|(p, c)| {
                c.map(|pixel| PointPair {
                    world: p.world,
                    pixel,
                })
            })
            .collect()
    }

    pub fn solve(&mut self) {
        let Some((w, h)) = self.frame else {
            self.message = Some("click the points on the image first".into());
            return;
        };
        match solve_camera(&self.pairs(), w, h, None) {
            Ok(fit) => {
                self.message = Some(format!(
                    "solved: {:.2} px rms, field of view {:.1}°",
                    fit.rms_px,
                    fit.camera.fovy_rad.to_degrees()
                ));
                self.fit = Some(fit);
            }
            Err(e) => {
                self.message = Some(format!("{e}"));
                self.fit = None;
            }
        }
    }

    pub fn save(&mut self, path: &Path) -> anyhow::Result<()> {
        let (Some(fit), Some((w, h))) = (&self.fit, self.frame) else {
            anyhow::bail!("solve first");
        };
        CameraPoseFile::from_fit(fit, w, h, &self.pairs()).save(path)?;
        self.message = Some(format!(
            "saved {}; it is used at the next Start",
            path.display()
        ));
        self.saved = Some(path.to_path_buf());
        Ok(())
    }

    /// Makes a training domain from `frame` (the current camera image) and the saved pose,
    /// every other knob from `base`; writes it beside the pose file.
    pub fn make_domain(&mut self, frame: &Snapshot, base: &str) -> anyhow::Result<()> {
        let pose = self
            .saved
            .clone()
            .ok_or_else(|| anyhow::anyhow!("save the pose first"))?;
        let file = domain_file_for(&pose);
        let options = pfp_lab::desk::Options {
            cube: self.cube,
            distractors: self.clutter.then_some(CLUTTER_RANGE),
            ..Default::default()
        };
        let desk = pfp_lab::desk::make_domain(&pose, frame, base, &file, options)?;
        self.message = Some(format!("wrote {}", file.display()));
        self.masks_texture = MasksTexture::default();
        self.made = Some(MadeDomain {
            masks_rgb: pfp_lab::desk::draw_masks(frame, &desk),
            file,
            desk,
            width: frame.width,
            height: frame.height,
        });
        Ok(())
    }

    /// Draws the clicks (rings) and, once solved, every known point projected back (crosses).
    pub fn paint(&self, painter: &egui::Painter, rect: Rect, frame: [u32; 2]) {
        let to_screen = |p: [f64; 2]| {
            Pos2::new(
                rect.min.x + (p[0] / f64::from(frame[0])) as f32 * rect.width(),
                rect.min.y + (p[1] / f64::from(frame[1])) as f32 * rect.height(),
            )
        };
        for c in self.clicks.iter().flatten() {
            painter.circle_stroke(to_screen(*c), 6.0, Stroke::new(2.0, Color32::YELLOW));
        }
        if let Some(fit) = &self.fit {
            for p in &self.points {
                if let Some(px) = fit.camera.project(p.world, frame[0], frame[1]) {
                    let q = to_screen(px);
                    let s = Stroke::new(2.0, Color32::LIGHT_GREEN);
                    painter.line_segment([q - egui::vec2(5.0, 5.0), q + egui::vec2(5.0, 5.0)], s);
                    painter.line_segment([q + egui::vec2(-5.0, 5.0), q + egui::vec2(5.0, -5.0)], s);
                }
            }
        }
    }

    /// The tool's panel section; `pose_path` is the camera pose file to write, `frame` the
    /// camera's current image and `base` the domain a made domain takes its other knobs from.
    pub fn ui(&mut self, ui: &mut egui::Ui, pose_path: &str, frame: Option<&Frame>, base: &str) {
        match self.points.get(self.next) {
            Some(p) => ui.label(format!(
                "Click on the image: {} ({:.3}, {:.3}, {:.3}) m",
                p.name, p.world[0], p.world[1], p.world[2]
            )),
            None => ui.label("All points placed: Solve."),
        };
        ui.horizontal(|ui| {
            if ui.button("Skip point").clicked() {
                self.skip();
            }
            if ui.button("Solve").clicked() {
                self.solve();
            }
            if ui.button("Save").clicked() {
                let path = pose_path.trim();
                if path.is_empty() {
                    self.message = Some("give a camera pose file under Source".into());
                } else if let Err(e) = self.save(Path::new(path)) {
                    self.message = Some(format!("{e:#}"));
                }
            }
        });
        if self.saved.is_some() {
            ui.horizontal(|ui| {
                measured(
                    ui,
                    CUBE_EDGE_LABEL,
                    &mut self.cube.edge_mm,
                    CUBE_START.0,
                    0.5,
                );
                measured(
                    ui,
                    CUBE_MASS_LABEL,
                    &mut self.cube.mass_g,
                    CUBE_START.1,
                    1.0,
                );
            });
            ui.checkbox(&mut self.clutter, CLUTTER_LABEL)
                .on_hover_text(format!(
                    "The simulator's training scenes get {}–{} other objects on the table",
                    CLUTTER_RANGE[0], CLUTTER_RANGE[1]
                ));
        }
        if self.saved.is_some() && ui.button(MAKE_DOMAIN_LABEL).clicked() {
            let made = match frame {
                Some(f) => self.make_domain(
                    &Snapshot {
                        width: f.width,
                        height: f.height,
                        rgb: f.rgb.to_vec(),
                    },
                    base,
                ),
                None => Err(anyhow::anyhow!("no camera image yet: Start first")),
            };
            if let Err(e) = made {
                self.message = Some(format!("{e:#}"));
            }
        }
        if let Some(m) = &self.message {
            ui.label(m);
        }
        self.made_ui(ui);
    }

    /// What the made domain estimated, and the frame with its masks.
    fn made_ui(&mut self, ui: &mut egui::Ui) {
        let Some(made) = &self.made else {
            return;
        };
        for s in &made.desk.surfaces {
            ui.label(s.to_string());
        }
        ui.label(pfp_lab::desk_cube::summary(&made.desk.domain));
        let texture = self.masks_texture.0.get_or_insert_with(|| {
            let size = [made.width as usize, made.height as usize];
            let image = egui::ColorImage::from_rgb(size, &made.masks_rgb);
            ui.ctx()
                .load_texture("domain masks", image, egui::TextureOptions::LINEAR)
        });
        let width = ui.available_width().min(240.0);
        let height = width * made.height as f32 / made.width.max(1) as f32;
        let sized = egui::load::SizedTexture::new(texture.id(), egui::vec2(width, height));
        ui.add(egui::Image::from_texture(sized))
            .on_hover_text("Table (yellow), cube (magenta) and target (cyan) masks");
    }
}

/// A check box that turns a measured value on (starting from `start`) with its drag field.
fn measured(ui: &mut egui::Ui, label: &str, value: &mut Option<f64>, start: f64, speed: f64) {
    let mut on = value.is_some();
    let check = ui.checkbox(&mut on, label);
    if check.changed() {
        *value = on.then_some(start);
    }
    if let Some(v) = value {
        ui.add(egui::DragValue::new(v).speed(speed).range(1.0..=1000.0))
            .labelled_by(check.id);
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use pfp_deploy::PinholeCamera;

    #[test]
    fn clicks_on_the_shipped_target_solve_and_save_a_pose() {
        let truth = PinholeCamera::from_mujoco(
            [0.62, 0.0, 0.55],
            [0.0, -0.72, 0.69, 1.0, 0.0, 0.0, 0.0, 0.69, 0.72],
            55.0,
        );
        let mut tool = CalibrationTool::with_shipped_target().unwrap();
        let points = tool.points.clone();
        tool.skip(); // the first point is hidden
        for p in &points[1..] {
            let px = truth.project(p.world, 640, 480).unwrap();
            tool.click(px, (640, 480));
        }
        tool.solve();
        let fit = tool.fit.clone().unwrap();
        assert!(fit.rms_px < 1e-3, "{:?}", tool.message);
        // The skipped point is drawn back where the true camera sees it.
        let a = fit.camera.project(points[0].world, 640, 480).unwrap();
        let b = truth.project(points[0].world, 640, 480).unwrap();
        assert!((a[0] - b[0]).hypot(a[1] - b[1]) < 0.01);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("camera.toml");
        tool.save(&path).unwrap();
        assert_eq!(
            CameraPoseFile::load(&path).unwrap().points.len(),
            points.len() - 1
        );
    }
}
