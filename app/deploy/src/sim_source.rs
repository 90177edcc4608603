//! The simulator as a deployment [`Source`]: the benchmark environment of one domain, episode
//! `i` with seed `seed + i` (as `pfp eval` does), reset automatically by the loop.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use pfp_api::{Action, IMAGE_SIDE, SceneState};
use pfp_sim::{Env, Oracle, SimPaths};

use super::PinholeCamera;
use super::source::{Frame, JointState, Sample, Source, SourceStatus};

/// The simulator camera the observations come from.
pub const OVERVIEW_CAMERA: &str = "overview";

/// Which simulator episodes to run.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    /// Repository root (assets and set-up files).
    pub root: PathBuf,
    /// Domain name from `assets/domains.toml` (`train` or `target`).
    pub domain: String,
    /// Seed of the first episode; episode `i` uses `seed + i`.
    pub seed: u64,
    /// Side of the square display frame in pixels (96: the policy's own image, no extra
    /// render).
    pub frame_side: u32,
}

impl SimConfig {
    /// Domain `train`, seed 0, a 96-pixel frame, under the repository root.
    pub fn new(domain: &str, seed: u64) -> Self {
        Self {
            root: crate::paths::repo_root(),
            domain: domain.to_string(),
            seed,
            frame_side: IMAGE_SIDE as u32,
        }
    }
}

/// The benchmark environment behind the [`Source`] trait.
pub struct SimSource {
    env: Env,
    config: SimConfig,
    episode: u64,
    actions_applied: u64,
}

impl SimSource {
    /// Loads the scene and starts the first episode.
    pub fn new(config: SimConfig) -> anyhow::Result<Self> {
        let mut env = Env::new(&SimPaths::under(&config.root))?;
        env.reset(config.seed, &config.domain)?;
        // Build the renderers now, so that the first control tick is not slowed by it.
        env.observation()?;
        Ok(Self {
            env,
            config,
            episode: 0,
            actions_applied: 0,
        })
    }

    /// The environment, for recording what the oracle would do at the states the loop's
    /// policy visits (DAgger).
    pub fn env_mut(&mut self) -> &mut Env {
        &mut self.env
    }

    /// Resets to a new episode with this seed (evaluation workers take episodes out of order).
    pub fn start_episode(&mut self, seed: u64) -> anyhow::Result<()> {
        self.config.seed = seed;
        self.episode = 0;
        self.env.reset(seed, &self.config.domain)?;
        Ok(())
    }

    /// The environment (read-only), for tests and tools.
    pub fn env(&self) -> &Env {
        &self.env
    }

    /// The seed of the current episode.
    pub fn episode_seed(&self) -> u64 {
        self.config.seed.wrapping_add(self.episode)
    }

    /// The overview camera of the current episode (its pose and field of view are sampled per
    /// episode by the domain).
    pub fn camera(&self) -> PinholeCamera {
        overview_camera(&self.env)
    }
}

/// The pinhole model of the overview camera in the current episode.
pub fn overview_camera(env: &Env) -> PinholeCamera {
    let (pos, xmat, fovy_deg) = env.overview_camera_pose();
    PinholeCamera::from_mujoco(pos, xmat, fovy_deg)
}

impl Source for SimSource {
    /// The simulator has no calibration: half of each joint's range in the model stands for
    /// it (LeRobot's range units over the model's joint range).
    fn arm_half_spans_rad(&self) -> Option<[f64; pfp_api::ARM_JOINTS]> {
        Some(crate::joint_units::model_half_spans_rad())
    }

    fn describe(&self) -> String {
        format!(
            "simulator, domain {}, episode seed {}",
            self.config.domain,
            self.episode_seed()
        )
    }

    fn camera_name(&self) -> String {
        OVERVIEW_CAMERA.into()
    }

    fn observe(&mut self) -> anyhow::Result<Sample> {
        let observation = self.env.observation()?;
        let side = self.config.frame_side;
        let rgb = if side as usize == IMAGE_SIDE {
            observation.image.clone()
        } else {
            self.env.render_overview(side)?
        };
        // The simulated scene does not move while it renders: the frame is of this instant.
        let captured_at = Instant::now();
        Ok(Sample {
            observation,
            frame: Frame {
                rgb: Arc::new(rgb),
                width: side,
                height: side,
                captured_at,
            },
            joints: self.joints(),
            truth: Some(self.env.scene_state()),
            camera: Some(self.camera()),
            joints_read_at: captured_at,
            held: false,
            telemetry: None,
            sim_episode: Some(pfp_lerobot::SimOrigin {
                domain: self.config.domain.clone(),
                seed: self.episode_seed(),
            }),
        })
    }

    fn apply(&mut self, action: Action) -> anyhow::Result<SourceStatus> {
        self.env.step(action);
        self.actions_applied += 1;
        Ok(self.status())
    }

    fn status(&self) -> SourceStatus {
        let s = self.env.status();
        SourceStatus {
            episode_steps: s.steps,
            episode_done: s.done,
            success: Some(s.success),
            actions_applied: self.actions_applied,
        }
    }

    fn joints(&self) -> JointState {
        JointState {
            position_rad: self.env.arm_qpos(),
            goal_rad: self.env.arm_goal(),
            gripper_rad: self.env.gripper_qpos(),
            // What the arm's servo would be sent (a held cube's jaw angle is the simulator's
            // grasp assist), so that a simulator recording reads like an arm's.
            gripper_goal_rad: self.env.gripper_command_rad(),
        }
    }

    fn new_episode(&mut self) -> anyhow::Result<()> {
        self.episode += 1;
        self.env.reset(self.episode_seed(), &self.config.domain)?;
        Ok(())
    }

    fn halt(&mut self) -> anyhow::Result<()> {
        // The simulator only moves when stepped; the loop steps no more.
        Ok(())
    }

    fn privileged_action(&self) -> Option<(Action, SceneState)> {
        let (action, state, _) = Oracle.act(&self.env);
        Some((action, state))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Centroid and pixel count of the strongly red pixels of an RGB image.
    fn red_blob(rgb: &[u8], side: usize) -> Option<([f64; 2], usize)> {
        let (mut su, mut sv, mut n) = (0.0, 0.0, 0usize);
        for (i, p) in rgb.chunks_exact(3).enumerate() {
            let (r, g, b) = (f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
            if r > 90.0 && g < 0.45 * r && b < 0.45 * r {
                su += (i % side) as f64 + 0.5;
                sv += (i / side) as f64 + 0.5;
                n += 1;
            }
        }
        (n > 0).then(|| ([su / n as f64, sv / n as f64], n))
    }

    #[test]
    fn the_true_cube_projects_onto_the_red_cube() -> anyhow::Result<()> {
        let side = 256;
        for seed in 0..3 {
            let mut source = SimSource::new(SimConfig {
                frame_side: side,
                ..SimConfig::new("train", seed)
            })?;
            let sample = source.observe()?;
            let truth = sample
                .truth
                .map(|s| s.cube_pos())
                .expect("the sim knows the cube");
            let camera = sample.camera.expect("the sim has a camera");
            let [u, v] = camera.project_f32(truth, side, side).expect("in front");
            let (centroid, n) = red_blob(&sample.frame.rgb, side as usize).expect("a red cube");
            assert!(n > 20, "seed {seed}: only {n} red pixels");
            let off = (u - centroid[0]).hypot(v - centroid[1]);
            let radius = (n as f64 / std::f64::consts::PI).sqrt();
            assert!(
                off < 0.25 * radius,
                "seed {seed}: projected ({u:.1}, {v:.1}), red centroid ({:.1}, {:.1}), blob radius {radius:.1} px",
                centroid[0],
                centroid[1]
            );
        }
        Ok(())
    }
}
