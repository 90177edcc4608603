//! The benchmark environment: reset, step, grasp assist and success detection.

use mujoco_rs::prelude::*;
use mujoco_rs::renderer::MjRenderer;

use pfp_api::{ARM_JOINTS, Action, SceneState};

use crate::jaws::Jaws;
use crate::knobs;
use crate::rng::EpisodeRng;
use crate::{DomainSet, SUBSTEPS, SimError, SimPaths, Task};

mod kinematics;
mod observe;

pub use kinematics::GraspPose;

use crate::ids::Ids;

pub(crate) use pfp_api::{GRIPPER_CLOSED_RAD, GRIPPER_OPEN_RAD, MAX_GOAL_LEAD_RAD};
/// Contact bits: a free cube collides with the arm and the table; a held cube only with the
/// table (the grasp assist holds it, so jaw penetration must not fight the weld).
const CUBE_FREE_CONTACT: i32 = 1;
const CUBE_HELD_CONTACT: i32 = 4;
/// The jaws count as closed on the cube once the pads' gap is within this of the cube's width.
const CLOSED_ON_MARGIN_M: f64 = 0.003;

/// Where an episode stands after a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct EpisodeStatus {
    /// Control steps taken in this episode.
    pub steps: u32,
    /// The cube has been placed (released, resting, within tolerance) for enough steps.
    pub success: bool,
    /// The episode is over: success, step limit, or the cube fell off the table.
    pub done: bool,
    /// The grasp assist currently holds the cube.
    pub held: bool,
    /// Consecutive control steps the cube has been placed.
    pub placed_steps: u32,
}

/// One benchmark instance: a MuJoCo model and data, and (once an image is asked for) an
/// offscreen renderer. Not `Send`: create one per thread.
pub struct Env {
    pub(crate) data: MjData<Box<MjModel>>,
    pub(crate) ids: Ids,
    pub(crate) task: Task,
    domains: DomainSet,
    renderer: Option<MjRenderer>,
    /// The renderer of the last size other than the policy's (a display), with its side.
    display_renderer: Option<(u32, MjRenderer)>,
    goal_rad: [f64; ARM_JOINTS],
    /// While the cube is held: the jaw angle at which the gripper closed on it, radians.
    held_jaw_rad: Option<f64>,
    pub(crate) home_rad: [f64; ARM_JOINTS],
    status: EpisodeStatus,
    /// What the realism of a domain changes in the scene.
    scene_parts: crate::realism::SceneParts,
    /// This episode's camera effects (a domain with realism), and the frames rendered so far.
    effects: Option<crate::camera_effects::CameraEffects>,
    frames_rendered: u64,
}

impl std::fmt::Debug for Env {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Env")
            .field("status", &self.status)
            .finish_non_exhaustive()
    }
}

impl Env {
    /// Loads the scene and domain file; fails clearly if the set-up has not been run.
    pub fn new(paths: &SimPaths) -> Result<Self, SimError> {
        paths.check()?;
        let domains = DomainSet::load(&paths.domains)?;
        let model = MjModel::from_xml(&paths.scene).map_err(|e| SimError::Model {
            path: paths.scene.clone(),
            message: e.to_string(),
        })?;
        let mut data = MjData::new(Box::new(model));
        let ids = Ids::find(&mut data)?;
        let scene_parts = crate::realism::SceneParts::find(data.model())?;
        let mut env = Self {
            data,
            ids,
            task: Task::default(),
            domains,
            renderer: None,
            display_renderer: None,
            goal_rad: [0.0; ARM_JOINTS],
            held_jaw_rad: None,
            home_rad: [0.0; ARM_JOINTS],
            status: EpisodeStatus::default(),
            scene_parts,
            effects: None,
            frames_rendered: 0,
        };
        env.home_rad = crate::ik::home_pose(&mut env.data, &env.ids);
        Ok(env)
    }

    /// The task parameters.
    pub fn task(&self) -> &Task {
        &self.task
    }

    /// The domains this environment knows.
    pub fn domains(&self) -> &DomainSet {
        &self.domains
    }

    /// Starts an episode: samples and applies the domain's knobs, places cube, target and arm.
    /// The same seed and domain give the same episode, bit for bit.
    pub fn reset(&mut self, seed: u64, domain: &str) -> Result<EpisodeStatus, SimError> {
        let domain = self.domains.resolve(domain)?.clone();
        let mut rng = EpisodeRng::new(seed);
        let s = knobs::sample(&domain, &self.task, &mut rng);
        self.data.reset();
        // Before `knobs::apply`, whose `set_const` recomputes the bodies' contact bits from
        // their geoms': a cube still marked held from the last episode would otherwise leave its
        // body unable to touch the table.
        self.set_cube_contact(CUBE_FREE_CONTACT);
        knobs::apply(&mut self.data, &self.ids, &s);
        let ids = self.ids.clone();
        let arm: [f64; ARM_JOINTS] =
            std::array::from_fn(|i| self.home_rad[i] + s.arm_jitter_rad[i]);
        {
            let qpos = self.data.qpos_mut();
            for (i, q) in arm.iter().enumerate() {
                qpos[ids.arm_qpos[i]] = *q;
            }
            qpos[ids.gripper_qpos] = GRIPPER_OPEN_RAD;
            let c = ids.cube_qpos;
            qpos[c..c + 7].copy_from_slice(&[
                s.cube_xy[0],
                s.cube_xy[1],
                s.cube_half,
                1.0,
                0.0,
                0.0,
                0.0,
            ]);
        }
        {
            let ctrl = self.data.ctrl_mut();
            ctrl[..ARM_JOINTS].copy_from_slice(&arm);
            ctrl[ARM_JOINTS] = GRIPPER_OPEN_RAD;
        }
        self.data.mocap_pos_mut()[ids.target_mocap] = [s.target_xy[0], s.target_xy[1], 0.0005];
        let table_rgba = [
            s.table_rgb[0] as f32,
            s.table_rgb[1] as f32,
            s.table_rgb[2] as f32,
            1.0,
        ];
        self.scene_parts
            .apply(&mut self.data, s.realism.as_ref(), table_rgba);
        self.effects = s.realism.as_ref().map(|r| r.effects);
        self.frames_rendered = 0;
        self.data.eq_active_mut()[ids.grasp_weld] = false;
        self.data.forward();
        self.goal_rad = arm;
        self.held_jaw_rad = None;
        self.status = EpisodeStatus::default();
        Ok(self.status)
    }

    /// Moves the cube and the target marker to the task's nominal positions (keeping the
    /// episode's cube size and everything else): the scene a desk snapshot is taken of.
    pub fn place_nominal(&mut self) {
        let (cube, target) = (self.task.cube_nominal_xy_m, self.task.target_nominal_xy_m);
        let c = self.ids.cube_qpos;
        let qpos = self.data.qpos_mut();
        qpos[c] = cube[0];
        qpos[c + 1] = cube[1];
        let t = self.ids.target_mocap;
        let z = self.data.mocap_pos()[t][2];
        self.data.mocap_pos_mut()[t] = [target[0], target[1], z];
        self.data.forward();
    }

    /// Applies one action for one control step (`SUBSTEPS` physics steps) and updates the
    /// episode status. Arm deltas are clipped; targets stay within the joint ranges.
    pub fn step(&mut self, action: Action) -> EpisodeStatus {
        let a = action.clipped();
        let q = self.arm_qpos();
        for i in 0..ARM_JOINTS {
            let [lo, hi] = self.ids.arm_ctrl_range[i];
            let goal = self.goal_rad[i] + f64::from(a.arm_delta_rad[i]);
            let goal = goal.clamp(q[i] - MAX_GOAL_LEAD_RAD, q[i] + MAX_GOAL_LEAD_RAD);
            self.goal_rad[i] = goal.clamp(lo, hi);
        }
        self.update_grasp(a.close_gripper);
        // A held cube keeps the jaw at the angle it closed to on the cube.
        let gripper = match (a.close_gripper, self.held_jaw_rad) {
            (true, Some(on_cube)) => on_cube,
            (true, None) => GRIPPER_CLOSED_RAD,
            (false, _) => GRIPPER_OPEN_RAD,
        };
        {
            let ctrl = self.data.ctrl_mut();
            ctrl[..ARM_JOINTS].copy_from_slice(&self.goal_rad);
            ctrl[ARM_JOINTS] = gripper;
        }
        for _ in 0..SUBSTEPS {
            self.data.step();
        }
        // mj_step leaves positions one integration step behind qpos; bring them up to date so
        // that the state, the image and the oracle all see the same configuration.
        self.data.forward();
        self.update_status();
        self.status
    }

    /// The arm's joint goals the controller is holding (rad): what the next action's deltas
    /// add to.
    pub fn goal_rad(&self) -> [f64; ARM_JOINTS] {
        self.goal_rad
    }

    /// The status of the current episode.
    pub fn status(&self) -> EpisodeStatus {
        self.status
    }

    /// Privileged 15-D scene state of the current simulator state (the seed's definition,
    /// with `p_ee` the grasp point between the jaws).
    pub fn scene_state(&self) -> SceneState {
        let f = |p: [f64; 3]| p.map(|v| v as f32);
        SceneState::from_positions(
            f(self.cube_pos()),
            f(self.target_pos()),
            f(self.grasp_point()),
            self.status.held,
        )
    }

    /// Grasp assist, a physical grasp: while the gripper is commanded closed, once the jaws
    /// have closed onto the cube (the pads' gap no wider than the cube across them plus
    /// `CLOSED_ON_MARGIN_M`) with the cube's centre inside the closing volume (between the
    /// pads, where both pads' faces overlap laterally and along the fingers), a weld holds the
    /// cube in the pose it has relative to the gripper at that moment: never moved or
    /// re-centred. The jaw then holds its angle on the cube. Opening releases it. Closing beside
    /// the cube, or on its edge, picks nothing up.
    fn update_grasp(&mut self, close: bool) {
        let held = self.status.held;
        if !close {
            if held {
                self.data.eq_active_mut()[self.ids.grasp_weld] = false;
                self.set_cube_contact(CUBE_FREE_CONTACT);
                self.status.held = false;
                self.held_jaw_rad = None;
            }
            return;
        }
        if held {
            return;
        }
        let jaws = Jaws::of(&self.data, &self.ids);
        let cube = self.cube_pos();
        let width = jaws.width_across(self.cube_half(), self.data.xmat()[self.ids.cube_body]);
        let closed_on = jaws.opening_m() <= width + CLOSED_ON_MARGIN_M;
        if closed_on && jaws.contains(cube) {
            self.activate_weld();
            self.set_cube_contact(CUBE_HELD_CONTACT);
            self.status.held = true;
            self.held_jaw_rad = Some(self.gripper_qpos());
        }
    }

    fn update_status(&mut self) {
        let cube = self.cube_pos();
        let target = self.target_pos();
        let half = self.cube_half();
        let s = &mut self.status;
        s.steps += 1;
        let xy = ((cube[0] - target[0]).powi(2) + (cube[1] - target[1]).powi(2)).sqrt();
        let placed = !s.held && xy <= self.task.place_tolerance_m && cube[2] <= half + 0.01;
        s.placed_steps = if placed { s.placed_steps + 1 } else { 0 };
        s.success = s.success || s.placed_steps >= self.task.success_hold_steps;
        let fell = cube[2] < -0.05;
        s.done = s.success || fell || s.steps >= self.task.max_steps;
    }

    /// Sets the cube's contact bits, on its geom and on its body (MuJoCo keeps a body's bits,
    /// the OR over its geoms', for its broadphase; the cube body has only the cube geom).
    fn set_cube_contact(&mut self, bits: i32) {
        // SAFETY: changes four values of one existing geom and its body; the cube's contact
        // bits are never 0, so it stays in the broadphase and no model size or address table
        // changes.
        let model = unsafe { self.data.model_mut() };
        model.geom_contype_mut()[self.ids.cube_geom] = bits;
        model.geom_conaffinity_mut()[self.ids.cube_geom] = bits;
        model.body_contype_mut()[self.ids.cube_body] = bits;
        model.body_conaffinity_mut()[self.ids.cube_body] = bits;
    }

    /// Sets the weld's relative pose to the cube's current pose in the gripper frame, then
    /// enables it.
    fn activate_weld(&mut self) {
        let rel = observe::weld_relpose(self);
        let eq = self.ids.grasp_weld;
        // SAFETY: writes the 11 numbers of one existing weld constraint (anchor, relative pose,
        // torque scale) in place; no size or address table changes.
        unsafe {
            let model = self.data.model_mut();
            let d = &mut model.eq_data_mut()[eq];
            d[0..3].copy_from_slice(&[0.0; 3]);
            d[3..10].copy_from_slice(&rel);
            d[10] = 1.0;
        }
        self.data.eq_active_mut()[eq] = true;
    }
}
