//! A training domain made from one calibrated view of a desk (`pfp domain from-camera`).
//!
//! * The camera: the calibrated position, the point where the optical axis meets the table
//!   (the domain's `lookat_m`), the calibrated field of view; jitter around them sized from
//!   the calibration's reprojection error (three times the error, as metres at the table's
//!   distance and as degrees of field of view).
//! * Colours: for the table, the cube (its top face) and the target marker, the median pixel
//!   over the snapshot pixels the calibrated camera says are that surface, with the cube and
//!   the target at the task's nominal places. A pixel is material colour times light (MuJoCo's
//!   lighting: the ambient terms plus each directional light's diffuse term times the cosine
//!   to the surface's normal), and from one view the two cannot be told apart; so the light
//!   knobs stay the base domain's and the colours are those that give the snapshot's pixels
//!   under the base domain's mean light. A channel at 255 is saturated: its colour is only a
//!   lower bound.
//! * The cube's size and mass: as measured, if the operator gives them ([`MeasuredCube`]).
//! * Every other knob comes from the base domain.

use anyhow::Context as _;
use nalgebra::{Point3, Vector3};
use pfp_sim::{Domain, Env};

pub use crate::desk_cube::MeasuredCube;
use pfp_deploy::{CameraPoseFile, PinholeCamera};

/// The surfaces whose colours are estimated.
pub const SURFACES: [&str; 3] = ["table", "cube", "target"];

/// The scene's fixed lights (from the loaded model): the headlight's ambient and diffuse
/// grey levels and the key light's direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneLight {
    pub head_ambient: f64,
    pub head_diffuse: f64,
    /// Unit direction the key light shines along, world frame.
    pub key_dir: [f64; 3],
}

impl SceneLight {
    pub fn of(env: &Env) -> anyhow::Result<Self> {
        let m = env.data().model();
        let key = m.light("key").context("the scene has no `key` light")?.id;
        let head = &m.vis().headlight;
        let d = Vector3::from(m.light_dir()[key].map(f64::from)).normalize();
        Ok(Self {
            head_ambient: f64::from(head.ambient[0]),
            head_diffuse: f64::from(head.diffuse[0]),
            key_dir: d.into(),
        })
    }

    /// The light a horizontal surface seen along `view` gets under `domain`'s mean light
    /// knobs: pixel = colour × this (clamped to 1).
    pub fn horizontal(&self, domain: &Domain, view: [f64; 3]) -> f64 {
        let mid = |r: [f64; 2]| 0.5 * (r[0] + r[1]);
        let up = Vector3::z();
        let key = (-Vector3::from(self.key_dir)).dot(&up).max(0.0);
        let head = (-Vector3::from(view).normalize()).dot(&up).max(0.0);
        self.head_ambient
            + mid(domain.light_ambient)
            + mid(domain.light_diffuse) * key
            + self.head_diffuse * head
    }
}

/// What `from-camera` estimated for one surface.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SurfaceEstimate {
    pub surface: String,
    /// Pixels in its mask.
    pub pixels: usize,
    /// The median pixel, RGB in [0, 1].
    pub median_rgb: [f64; 3],
    /// The material colour that gives that pixel under the base domain's light.
    pub rgb: [f64; 3],
    /// Channels at 255 (their colour is a lower bound).
    pub saturated: [bool; 3],
}

impl std::fmt::Display for SurfaceEstimate {
    /// `table: 1246 px, colour [0.373, 0.439, 0.395]`, and whether a channel saturated.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let [r, g, b] = self.rgb;
        write!(
            f,
            "{}: {} px, colour [{r:.3}, {g:.3}, {b:.3}]",
            self.surface, self.pixels
        )?;
        if self.saturated.iter().any(|&s| s) {
            f.write_str(" (saturated: a lower bound)")?;
        }
        Ok(())
    }
}

/// The new domain and how it was made.
#[derive(Debug, Clone, PartialEq)]
pub struct DeskDomain {
    pub domain: Domain,
    pub surfaces: Vec<SurfaceEstimate>,
    /// Every mask's pixels `(surface index, x, y)`, for drawing them.
    pub masks: Vec<(usize, u32, u32)>,
}

/// An RGB snapshot, top row first.
#[derive(Debug, Clone)]
pub struct Snapshot {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
}

impl Snapshot {
    pub fn load_png(path: &std::path::Path) -> anyhow::Result<Self> {
        let (rgb, width, height) = crate::image::read_png_rgb(path)?;
        Ok(Self { width, height, rgb })
    }
}

/// The camera knobs from a calibration: position, where the optical axis meets the table,
/// field of view, jitter from the reprojection error.
pub fn camera_knobs(pose: &CameraPoseFile) -> anyhow::Result<pfp_sim::CameraKnobs> {
    let camera = pose.camera();
    let iso = camera.world_from_camera;
    let pos = iso.translation.vector;
    let axis = iso.rotation * -Vector3::z();
    anyhow::ensure!(
        axis.z < -0.05 && pos.z > 0.0,
        "the calibrated camera does not look down at the table (position {pos:?}, axis {axis:?})"
    );
    let t = -pos.z / axis.z;
    let lookat = pos + axis * t;
    let f_px = camera.focal_px(pose.height);
    let err = 3.0 * pose.rms_px.max(0.0);
    let pos_jitter_m = (err * t / f_px).clamp(0.002, 0.05);
    let fovy_half = (pose.fovy_deg * err / f64::from(pose.height)).clamp(0.25, 5.0);
    Ok(pfp_sim::CameraKnobs {
        pos_m: pos.into(),
        lookat_m: lookat.into(),
        pos_jitter_m,
        fovy_deg: [pose.fovy_deg - fovy_half, pose.fovy_deg + fovy_half],
    })
}

/// World points sampled on each surface, at the task's nominal cube and target places.
fn surface_points(base: &Domain, task: &pfp_sim::Task) -> [Vec<[f64; 3]>; 3] {
    let [cx, cy] = task.cube_nominal_xy_m;
    let [tx, ty] = task.target_nominal_xy_m;
    let half = 0.5 * (base.cube_half_size_m[0] + base.cube_half_size_m[1]);
    let grid = |lo: f64, hi: f64, n: usize| {
        (0..n).map(move |i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
    };
    let mut table = Vec::new();
    for x in grid(0.12, 0.40, 29) {
        for y in grid(-0.25, 0.25, 51) {
            let near = |px: f64, py: f64, r: f64| (x - px).hypot(y - py) < r;
            if !near(cx, cy, 0.06) && !near(tx, ty, 0.06) {
                table.push([x, y, 0.0]);
            }
        }
    }
    // The cube's top face, inset from its edges.
    let mut cube = Vec::new();
    for dx in grid(-0.6 * half, 0.6 * half, 9) {
        for dy in grid(-0.6 * half, 0.6 * half, 9) {
            cube.push([cx + dx, cy + dy, 2.0 * half]);
        }
    }
    // The target disc (radius 3 cm), inside 2 cm.
    let mut target = Vec::new();
    for dx in grid(-0.02, 0.02, 11) {
        for dy in grid(-0.02, 0.02, 11) {
            if dx.hypot(dy) <= 0.02 {
                target.push([tx + dx, ty + dy, 0.001]);
            }
        }
    }
    [table, cube, target]
}

fn median(mut v: Vec<u8>) -> f64 {
    v.sort_unstable();
    f64::from(v[v.len() / 2]) / 255.0
}

/// Builds the domain from `base`, a calibration and a snapshot taken with the cube and the
/// target at their nominal places (see the module docs).
pub fn from_camera(
    pose: &CameraPoseFile,
    snapshot: &Snapshot,
    base: &Domain,
    task: &pfp_sim::Task,
    light: &SceneLight,
) -> anyhow::Result<DeskDomain> {
    anyhow::ensure!(
        snapshot.rgb.len() == (snapshot.width * snapshot.height * 3) as usize,
        "the snapshot is not {}×{} RGB",
        snapshot.width,
        snapshot.height
    );
    let (pw, ph) = (f64::from(pose.width), f64::from(pose.height));
    let (sw, sh) = (f64::from(snapshot.width), f64::from(snapshot.height));
    anyhow::ensure!(
        ((pw / ph) - (sw / sh)).abs() < 0.01,
        "the snapshot is {}×{}, the calibration {}×{}: not the same aspect ratio",
        snapshot.width,
        snapshot.height,
        pose.width,
        pose.height
    );
    let camera: PinholeCamera = pose.camera();
    let mut domain = base.clone();
    domain.camera = camera_knobs(pose)?;
    let mut surfaces = Vec::new();
    let mut masks = Vec::new();
    let mut colours = [[0.0; 3]; 3];
    for (s, points) in surface_points(base, task).into_iter().enumerate() {
        let mut pixels: Vec<(u32, u32)> = points
            .iter()
            .filter_map(|p| camera.project(*p, snapshot.width, snapshot.height))
            .filter(|[u, v]| *u >= 0.0 && *v >= 0.0 && *u < sw && *v < sh)
            .map(|[u, v]| (u as u32, v as u32))
            .collect();
        pixels.sort_unstable();
        pixels.dedup();
        anyhow::ensure!(
            !pixels.is_empty(),
            "the calibrated camera does not see the {}",
            SURFACES[s]
        );
        let channel = |c: usize| -> Vec<u8> {
            pixels
                .iter()
                .map(|&(x, y)| snapshot.rgb[((y * snapshot.width + x) * 3) as usize + c])
                .collect()
        };
        let median_rgb: [f64; 3] = std::array::from_fn(|c| median(channel(c)));
        let centre = points[points.len() / 2];
        let view = (Point3::from(centre) - Point3::from(iso_pos(&camera))).into();
        let l = light.horizontal(base, view);
        let rgb = median_rgb.map(|m| (m / l).clamp(0.0, 1.0));
        colours[s] = rgb;
        masks.extend(pixels.iter().map(|&(x, y)| (s, x, y)));
        surfaces.push(SurfaceEstimate {
            surface: SURFACES[s].into(),
            pixels: pixels.len(),
            median_rgb,
            rgb,
            saturated: median_rgb.map(|m| m >= 1.0),
        });
    }
    [domain.table_rgb, domain.cube_rgb, domain.target_rgb] = colours;
    domain
        .validate()
        .map_err(|m| anyhow::anyhow!("the estimated domain is out of range: {m}"))?;
    Ok(DeskDomain {
        domain,
        surfaces,
        masks,
    })
}

fn iso_pos(camera: &PinholeCamera) -> [f64; 3] {
    camera.world_from_camera.translation.vector.into()
}

/// Mask colours over a snapshot: table, cube, target.
pub const MASK_RGB: [[u8; 3]; 3] = [[255, 255, 0], [255, 0, 255], [0, 255, 255]];

/// The snapshot with the masks the colours were read from drawn over it.
pub fn draw_masks(snapshot: &Snapshot, desk: &DeskDomain) -> Vec<u8> {
    let mut rgb = snapshot.rgb.clone();
    for &(s, x, y) in &desk.masks {
        let i = ((y * snapshot.width + x) * 3) as usize;
        rgb[i..i + 3].copy_from_slice(&MASK_RGB[s]);
    }
    rgb
}

/// What `from-camera` takes besides the pose and the snapshot. The two `keep_*` flags keep
/// parts of the base domain instead of estimating them (to measure what each estimate
/// contributes).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Options {
    /// The base's camera knobs, not the calibration's.
    pub keep_camera: bool,
    /// The base's table, cube and target colours, not the snapshot's.
    pub keep_colours: bool,
    /// The cube's size and mass as the operator measured them.
    pub cube: MeasuredCube,
    /// `[min, max]` of the simulator's distractor objects on the table (a desk with other
    /// things on it): the domain's `realism.distractors`, the other realism knobs neutral.
    pub distractors: Option<[u32; 2]>,
}

/// `from-camera` end to end: the pose file, the scene's lights and the base domain (a name
/// from assets/domains.toml or a domain file) loaded, the measured cube applied to it, the
/// domain estimated and written to `out`, and read back once to be sure it loads.
pub fn make_domain(
    pose_path: &std::path::Path,
    snapshot: &Snapshot,
    base: &str,
    out: &std::path::Path,
    options: Options,
) -> anyhow::Result<DeskDomain> {
    anyhow::ensure!(
        pfp_sim::is_domain_file(&out.display().to_string()),
        "the domain file must end in `.toml`, not {}",
        out.display()
    );
    let pose = CameraPoseFile::load(pose_path)?;
    let paths = pfp_sim::SimPaths::under(&pfp_deploy::paths::repo_root());
    paths.check()?;
    let env = Env::new(&paths)?;
    let mut base_domain = pfp_sim::DomainSet::load(&paths.domains)?
        .resolve(base)?
        .clone();
    // Before the estimates: the cube's mask is drawn at the measured cube's height.
    options.cube.apply(&mut base_domain)?;
    let mut desk = from_camera(
        &pose,
        snapshot,
        &base_domain,
        env.task(),
        &SceneLight::of(&env)?,
    )?;
    let camera = if options.keep_camera {
        desk.domain.camera = base_domain.camera.clone();
        format!("Camera kept from `{base}`")
    } else {
        format!(
            "Camera from {} (reprojection error {:.2} px)",
            pose_path.display(),
            pose.rms_px
        )
    };
    let colours = if options.keep_colours {
        let b = &base_domain;
        let d = &mut desk.domain;
        (d.table_rgb, d.cube_rgb, d.target_rgb) = (b.table_rgb, b.cube_rgb, b.target_rgb);
        format!("colours kept from `{base}` (the estimates below are not used)")
    } else {
        format!(
            "colours from a {}×{} snapshot",
            snapshot.width, snapshot.height
        )
    };
    let cube = options.cube.note(base);
    let clutter = match options.distractors {
        Some(distractors) => {
            let realism = desk.domain.realism.take().unwrap_or_default();
            desk.domain.realism = Some(pfp_sim::Realism {
                distractors,
                ..realism
            });
            format!(
                "; {}–{} distractors on the table",
                distractors[0], distractors[1]
            )
        }
        None => String::new(),
    };
    let note = format!("{camera}; {colours}; {cube}{clutter}; other knobs from `{base}`.");
    let text = domain_toml(&desk, &note)?;
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    std::fs::write(out, text).with_context(|| format!("writing {}", out.display()))?;
    Domain::load_file(out)?;
    Ok(desk)
}

/// The domain as a commented TOML file that [`Domain::load_file`] reads back.
pub fn domain_toml(desk: &DeskDomain, note: &str) -> anyhow::Result<String> {
    let mut text = String::from(
        "# A PFP Studio domain made by `pfp domain from-camera` (keys as in assets/domains.toml).\n",
    );
    for line in note.lines() {
        text.push_str(&format!("# {line}\n"));
    }
    for s in &desk.surfaces {
        text.push_str(&format!(
            "# {}: {} pixels, median pixel [{:.3}, {:.3}, {:.3}]{}\n",
            s.surface,
            s.pixels,
            s.median_rgb[0],
            s.median_rgb[1],
            s.median_rgb[2],
            if s.saturated.iter().any(|&b| b) {
                " (saturated: a lower bound)"
            } else {
                ""
            }
        ));
    }
    text.push_str(&toml::to_string(&desk.domain)?);
    Ok(text)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use pfp_deploy::{PointPair, load_known_points, solve_camera};

    const SIDE: u32 = 480;

    /// The target domain as the stand-in desk: a snapshot with the cube and the target at
    /// their nominal places, and the calibration from the known points' true pixels (as
    /// clicked by a perfect hand).
    fn desk(seed: u64) -> (Env, CameraPoseFile, Snapshot, PinholeCamera) {
        desk_clicked(seed, 0.0, None)
    }

    /// [`desk`] with each click `noise_px` off, in a fixed pattern of directions, and the
    /// field of view given to the solver or not.
    fn desk_clicked(
        seed: u64,
        noise_px: f64,
        fovy_deg: Option<f64>,
    ) -> (Env, CameraPoseFile, Snapshot, PinholeCamera) {
        let root = pfp_deploy::paths::repo_root();
        let mut env = Env::new(&pfp_sim::SimPaths::under(&root)).unwrap();
        env.reset(seed, "target").unwrap();
        env.place_nominal();
        let rgb = env.render_overview(SIDE).unwrap();
        let (pos, xmat, fovy) = env.overview_camera_pose();
        let truth = PinholeCamera::from_mujoco(pos, xmat, fovy);
        let known = load_known_points(&root.join("assets/calibration_points.toml")).unwrap();
        let pairs: Vec<PointPair> = known
            .iter()
            .enumerate()
            .map(|(i, k)| {
                let [u, v] = truth.project(k.world, SIDE, SIDE).unwrap();
                let a = i as f64 * 2.4;
                PointPair {
                    world: k.world,
                    pixel: [u + noise_px * a.cos(), v + noise_px * a.sin()],
                }
            })
            .collect();
        let fit = solve_camera(&pairs, SIDE, SIDE, fovy_deg.map(f64::to_radians)).unwrap();
        let pose = CameraPoseFile::from_fit(&fit, SIDE, SIDE, &pairs);
        let snapshot = Snapshot {
            width: SIDE,
            height: SIDE,
            rgb,
        };
        (env, pose, snapshot, truth)
    }

    #[test]
    fn the_camera_comes_back_where_it_was() {
        let (_, pose, _, truth) = desk(3);
        let knobs = camera_knobs(&pose).unwrap();
        let true_pos = truth.world_from_camera.translation.vector;
        let err_mm = (Vector3::from(knobs.pos_m) - true_pos).norm() * 1e3;
        assert!(err_mm < 5.0, "position off by {err_mm:.2} mm");
        let mid = 0.5 * (knobs.fovy_deg[0] + knobs.fovy_deg[1]);
        assert!(
            (mid - truth.fovy_rad.to_degrees()).abs() < 0.3,
            "fovy {mid}"
        );
        // The true camera looks at a point on the table: the axis meets it there.
        let axis = truth.world_from_camera.rotation * -Vector3::z();
        let hit = true_pos + axis * (-true_pos.z / axis.z);
        let err = (Vector3::from(knobs.lookat_m) - hit).norm() * 1e3;
        assert!(err < 10.0, "look-at point off by {err:.1} mm");
        // Clicks 1 px off (at 480 px): the pose stays within a centimetre or so.
        let (_, pose, _, truth) = desk_clicked(3, 1.0, None);
        let knobs = camera_knobs(&pose).unwrap();
        let true_pos = truth.world_from_camera.translation.vector;
        let noisy_mm = (Vector3::from(knobs.pos_m) - true_pos).norm() * 1e3;
        let fovy = 0.5 * (knobs.fovy_deg[0] + knobs.fovy_deg[1]) - truth.fovy_rad.to_degrees();
        eprintln!(
            "clicks 1 px off: position off by {noisy_mm:.1} mm, fovy by {fovy:.2}°, jitter {:.1} mm",
            knobs.pos_jitter_m * 1e3
        );
        assert!(noisy_mm < 20.0, "position off by {noisy_mm:.1} mm");
    }

    #[test]
    fn colours_give_the_snapshot_under_the_base_light_and_the_file_round_trips() {
        let (env, pose, snapshot, truth) = desk(5);
        let root = pfp_deploy::paths::repo_root();
        let domains = pfp_sim::DomainSet::load(&root.join("assets/domains.toml")).unwrap();
        let base = domains.get("train").unwrap().clone();
        let light = SceneLight::of(&env).unwrap();
        let desk = from_camera(&pose, &snapshot, &base, env.task(), &light).unwrap();
        // This episode's true colours and light, from the model.
        let m = env.data().model();
        let key = m.light("key").unwrap().id;
        let mut episode = base.clone();
        episode.light_ambient = [f64::from(m.light_ambient()[key][0]); 2];
        episode.light_diffuse = [f64::from(m.light_diffuse()[key][0]); 2];
        let cam: [f64; 3] = truth.world_from_camera.translation.vector.into();
        for (s, name) in SURFACES.iter().enumerate() {
            let mat = m.material(name).unwrap().id;
            let true_rgb = m.mat_rgba()[mat];
            let e = &desk.surfaces[s];
            assert!(e.pixels > 20, "{name}: {} pixels", e.pixels);
            let centre = [0.22, if s == 2 { -0.09 } else { 0.09 }, 0.0];
            let view = (Vector3::from(centre) - Vector3::from(cam)).into();
            let (l_true, l_base) = (
                light.horizontal(&episode, view),
                light.horizontal(&base, view),
            );
            for c in 0..3 {
                let apparent = (f64::from(true_rgb[c]) * l_true).min(1.0);
                if apparent >= 0.99 {
                    assert!(e.saturated[c] || e.median_rgb[c] > 0.95, "{name} {c}");
                    continue;
                }
                let want = apparent / l_base;
                assert!(
                    (e.rgb[c] - want).abs() < 0.05,
                    "{name} channel {c}: estimated {:.3}, the lighting model gives {want:.3} \
                     (true colour {:.3})",
                    e.rgb[c],
                    true_rgb[c]
                );
            }
        }
        let text = domain_toml(&desk, "test").unwrap();
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("desk.toml");
        std::fs::write(&file, text).unwrap();
        assert_eq!(Domain::load_file(&file).unwrap(), desk.domain);
    }

    /// The target domain as the stand-in desk, over 8 episodes: the calibrated pose against
    /// the true camera, with clicks 0, 0.5 and 1 px off (at 480 px) and with the field of view
    /// solved or given (the domain's nominal 56°, as a datasheet would give it); then the
    /// estimated colours against the true ones. Run with `--nocapture` for the table.
    #[test]
    fn measured_on_the_target_domain() {
        let seeds = 0..8u64;
        eprintln!("click noise | fovy  | position mm mean / max | rotation ° mean | fovy ° mean");
        for noise in [0.0, 0.5, 1.0] {
            for fovy in [None, Some(56.0)] {
                let (mut pos, mut rot, mut fov, mut worst) = (0.0, 0.0, 0.0, 0.0f64);
                for seed in seeds.clone() {
                    let (_, pose, _, truth) = desk_clicked(seed, noise, fovy);
                    let cam = pose.camera();
                    let d = (cam.world_from_camera.translation.vector
                        - truth.world_from_camera.translation.vector)
                        .norm()
                        * 1e3;
                    pos += d;
                    worst = worst.max(d);
                    rot += cam
                        .world_from_camera
                        .rotation
                        .angle_to(&truth.world_from_camera.rotation)
                        .to_degrees();
                    fov += (cam.fovy_rad - truth.fovy_rad).abs().to_degrees();
                }
                let n = seeds.clone().count() as f64;
                let given = if fovy.is_some() { "given" } else { "solved" };
                eprintln!(
                    "{noise:>5.1} px    | {given:<6}| {:>8.2} / {worst:>6.2}          | {:>8.3}        | {:>6.3}",
                    pos / n,
                    rot / n,
                    fov / n
                );
                if noise == 0.0 && fovy.is_none() {
                    assert!(pos / n < 1.0, "exact clicks: {:.2} mm", pos / n);
                }
                assert!(pos / n < 30.0, "{noise} px, {given}: {:.1} mm", pos / n);
            }
        }
        let root = pfp_deploy::paths::repo_root();
        let domains = pfp_sim::DomainSet::load(&root.join("assets/domains.toml")).unwrap();
        let (base, target) = (
            domains.get("train").unwrap().clone(),
            domains.get("target").unwrap().clone(),
        );
        let truth = [target.table_rgb, target.cube_rgb, target.target_rgb];
        eprintln!(
            "light: estimate keeps train's ambient {:?} / diffuse {:?}; target's are {:?} / {:?}",
            base.light_ambient, base.light_diffuse, target.light_ambient, target.light_diffuse
        );
        for seed in 0..4u64 {
            let (env, pose, snapshot, _) = desk(seed);
            let light = SceneLight::of(&env).unwrap();
            let desk = from_camera(&pose, &snapshot, &base, env.task(), &light).unwrap();
            for (s, e) in desk.surfaces.iter().enumerate() {
                let err = (0..3)
                    .map(|c| (e.rgb[c] - truth[s][c]).abs())
                    .fold(0.0f64, f64::max);
                eprintln!(
                    "seed {seed} {:<6}: estimated {:.3?}, true {:.3?}, largest channel error {err:.3}",
                    e.surface, e.rgb, truth[s]
                );
            }
        }
    }
}
