//! A LeRobot ACT checkpoint driving the deployment loop.
//!
//! ACT sees the source's full camera frame (resized to the checkpoint's image size when the
//! aspect ratio matches) and the six joint positions in degrees (with a state of 11 entries,
//! then the arm's five joint velocities in deg/s, as `pfp train --arch act --act-state proprio`
//! trains it), and predicts absolute joint goals in degrees, in chunks. Each goal becomes a
//! delta from the goal last sent, so the source's own limits (step and range on the arm, goal
//! lead in the simulator) still apply.
//!
//! Everything that can be wrong is checked in [`ActController::load`], on the first
//! observation, before any action is sent: the checkpoint, its features, the camera map and
//! the image size. The first chunk is also timed there: when a chunk takes more than half a
//! period, inference moves to the `pfp-act` worker thread (see [`pfp_act::ChunkTimeline`]).

use std::time::{Duration, Instant};

use anyhow::Context as _;
use pfp_act::{ActInput, ActNet, ActRunner, Checkpoint, ChunkModel, Ensembled};
use pfp_api::MODEL_RANGES_RAD;
use pfp_api::{ARM_JOINTS, Action};

use super::act_worker::{Worker, input};
use super::source::{JointState, Sample, Source};
use crate::act_options::{ActChoice, ActEngine, ActInference, GripperUnits};
use crate::joint_units::{self, ArmUnits, JointBounds};

/// The joints ACT's action (and its six-entry state) hold, in order.
const JOINTS: usize = 6;
/// A state of the six joint positions and the arm's joint velocities.
const WITH_VELOCITIES: usize = JOINTS + ARM_JOINTS;

/// A camera of the checkpoint, fed from the source's frame.
#[derive(Debug, Clone)]
struct CameraInput {
    height: u32,
    width: u32,
}

/// Where the chunks are predicted.
enum Engine {
    ControlThread(Box<ActRunner>),
    Worker(Worker),
}

/// How a source's sample becomes ACT's input.
#[derive(Debug, Clone)]
struct Binding {
    cameras: Vec<CameraInput>,
    /// Entries of the state (0: none, [`JOINTS`] or [`WITH_VELOCITIES`]).
    state_dim: usize,
    gripper: GripperUnits,
    arm: ArmJoints,
}

/// The arm joints' units in the checkpoint, and half of each joint's calibrated range as a
/// model angle (what range units are relative to).
#[derive(Debug, Clone, Copy)]
struct ArmJoints {
    units: ArmUnits,
    half_spans_rad: [f64; ARM_JOINTS],
}

impl Binding {
    /// The cameras' images and the state, as the checkpoint takes them.
    fn inputs(&self, sample: &Sample) -> (Vec<Vec<u8>>, Option<Vec<f32>>) {
        let f = &sample.frame;
        let images = self
            .cameras
            .iter()
            .map(|c| {
                if (c.width, c.height) == (f.width, f.height) {
                    f.rgb.to_vec()
                } else {
                    pfp_camera::resize_rgb(&f.rgb, f.width, f.height, c.width, c.height)
                }
            })
            .collect();
        let state = (self.state_dim > 0).then(|| {
            let mut s = state_values(&sample.joints, self.gripper, self.arm).to_vec();
            if self.state_dim == WITH_VELOCITIES {
                s.extend(
                    sample
                        .observation
                        .joint_vel_rad_s()
                        .iter()
                        .map(|v| v.to_degrees()),
                );
            }
            s
        });
        (images, state)
    }
}

/// A checkpoint loaded and bound to a source.
pub struct ActController {
    binding: Binding,
    engine: Engine,
    /// Steps that had no chunk yet (the arm held).
    held_steps: u64,
    /// Chunks predicted on the control thread, and their summed time (the worker counts its own).
    chunks: u64,
    chunk_time: Duration,
}

impl std::fmt::Debug for ActController {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ActController")
            .field("binding", &self.binding)
            .field("worker", &self.on_worker())
            .finish_non_exhaustive()
    }
}

impl ActController {
    /// Opens and checks the checkpoint against `source` (one observation) and times one chunk.
    pub fn load(
        choice: &ActChoice,
        source: &mut dyn Source,
        period: Duration,
    ) -> anyhow::Result<Self> {
        let ck = Checkpoint::open(&choice.dir)
            .with_context(|| format!("opening the ACT checkpoint {}", choice.dir.display()))?;
        let c = &ck.config;
        anyhow::ensure!(
            c.action.channels() == JOINTS,
            "{}: the action has {} entries; the SO-101 takes {JOINTS} joint goals",
            choice.dir.display(),
            c.action.channels()
        );
        if let Some(s) = &c.state {
            anyhow::ensure!(
                [JOINTS, WITH_VELOCITIES].contains(&s.channels()),
                "{}: `{}` has {} entries; the SO-101 gives {JOINTS} joint positions, or \
                 {WITH_VELOCITIES} with the arm's joint velocities",
                choice.dir.display(),
                s.key,
                s.channels()
            );
        }
        anyhow::ensure!(
            c.env_state.is_none(),
            "{}: this ACT takes an environment state, which only LeRobot's simulators give",
            choice.dir.display()
        );
        let source_camera = source.camera_name();
        let keys: Vec<String> = c.images.iter().map(|f| f.key.clone()).collect();
        bind_cameras(&keys, &choice.options.camera_map, &source_camera)?;
        let sample = source.observe().context("observing the source")?;
        let (fw, fh) = (sample.frame.width, sample.frame.height);
        let mut cameras = Vec::new();
        for f in &c.images {
            let (height, width) = (f.shape[1] as u32, f.shape[2] as u32);
            anyhow::ensure!(
                same_aspect(fw, fh, width, height),
                "ACT camera `{}` takes {width}×{height} images, but `{source_camera}` gives \
                 {fw}×{fh}: give frames of the same aspect ratio (on the arm \
                 `--camera usb:N:{width}x{height}`; the simulator's frames are square, \
                 `--frame-side`)",
                f.key
            );
            cameras.push(CameraInput { height, width });
        }
        let native = ActNet::load(&ck)?;
        let mut net: Box<dyn ChunkModel> = match choice.options.engine {
            ActEngine::Native => Box::new(native),
            ActEngine::Onnx => Box::new(super::act_ort::OrtChunks::new(native)?),
        };
        if let Some(coeff) = choice.options.temporal_ensemble {
            net = Box::new(Ensembled::new(net, coeff)?);
        }
        let what = format!("the ACT checkpoint {}", choice.dir.display());
        let units = joint_units::resolve(
            choice.options.units,
            &choice.dir,
            checkpoint_bounds(&ck).as_ref(),
            &what,
        )?;
        let half_spans_rad = match units {
            ArmUnits::Degrees => [1.0; ARM_JOINTS],
            ArmUnits::RangeM100 => source.arm_half_spans_rad().with_context(|| {
                format!("{what} is in range units, which need the arm's calibrated ranges")
            })?,
        };
        tracing::info!(units = units.name(), "ACT arm joint units");
        let binding = Binding {
            cameras,
            state_dim: c.state.as_ref().map_or(0, |s| s.channels()),
            gripper: choice.options.gripper,
            arm: ArmJoints {
                units,
                half_spans_rad,
            },
        };
        let (images, state) = binding.inputs(&sample);
        let t0 = Instant::now();
        net.predict_chunk(&input(&images, state.as_deref()))?;
        let chunk = t0.elapsed();
        let worker = match choice.options.inference {
            ActInference::ControlThread => false,
            ActInference::Worker => true,
            ActInference::Auto => chunk > period / 2,
        };
        tracing::info!(
            chunk_ms = chunk.as_secs_f64() * 1e3,
            worker,
            "ACT checkpoint loaded"
        );
        let engine = if worker {
            Engine::Worker(Worker::spawn(net, chunk, period)?)
        } else {
            Engine::ControlThread(Box::new(ActRunner::new(net)))
        };
        Ok(Self {
            binding,
            engine,
            held_steps: 0,
            chunks: 0,
            chunk_time: Duration::ZERO,
        })
    }

    /// Whether inference runs on the worker thread.
    pub fn on_worker(&self) -> bool {
        matches!(self.engine, Engine::Worker(_))
    }

    /// This step's action: toward ACT's goal, or holding where no chunk has come yet.
    pub fn act(&mut self, sample: &Sample) -> anyhow::Result<Action> {
        // Frames are resized only for the steps that predict a chunk.
        let binding = &self.binding;
        let goal = match &mut self.engine {
            Engine::ControlThread(runner) if runner.needs_chunk() => {
                let (images, state) = binding.inputs(sample);
                let t0 = Instant::now();
                let goal = runner.step(&input(&images, state.as_deref()))?;
                self.chunks += 1;
                self.chunk_time += t0.elapsed();
                Some(goal)
            }
            Engine::ControlThread(runner) => Some(runner.step(&ActInput::default())?),
            Engine::Worker(w) => w.step(|| binding.inputs(sample))?,
        };
        Ok(match goal {
            Some(g) => toward(&g, &sample.joints, self.binding.gripper, self.binding.arm),
            None => {
                self.held_steps += 1;
                hold(&sample.joints)
            }
        })
    }

    /// What inference did so far.
    pub fn stats(&self) -> super::snapshot::ActStats {
        let (chunks, chunk_time) = match &self.engine {
            Engine::Worker(w) => (w.chunks, w.chunks_time),
            Engine::ControlThread(_) => (self.chunks, self.chunk_time),
        };
        super::snapshot::ActStats {
            on_worker: self.on_worker(),
            chunks,
            chunk_ms_mean: chunk_time.as_secs_f64() * 1e3 / chunks.max(1) as f64,
            held_steps: self.held_steps,
        }
    }

    /// A new episode: queued and ensembled actions are dropped.
    pub fn reset(&mut self) {
        match &mut self.engine {
            Engine::ControlThread(r) => r.reset(),
            Engine::Worker(w) => w.reset(),
        }
    }
}

/// Checks that every camera of the checkpoint is the source's camera: by the map, or, with
/// no map and one camera, by default.
fn bind_cameras(
    keys: &[String],
    map: &[(String, String)],
    source_camera: &str,
) -> anyhow::Result<()> {
    for (key, _) in map {
        anyhow::ensure!(
            keys.contains(key),
            "--camera-map names `{key}`, which the checkpoint does not take; it takes {keys:?}"
        );
    }
    if map.is_empty() && keys.len() == 1 {
        return Ok(());
    }
    for key in keys {
        let Some((_, camera)) = map.iter().find(|(k, _)| k == key) else {
            anyhow::bail!(
                "the checkpoint's camera `{key}` is not mapped: give --camera-map \
                 {key}={source_camera}"
            );
        };
        anyhow::ensure!(
            camera == source_camera,
            "--camera-map maps `{key}` to `{camera}`, but this source's only camera is \
             `{source_camera}`"
        );
    }
    Ok(())
}

/// Whether a `w × h` frame scales to `tw × th` without distortion (to within 1 %).
fn same_aspect(w: u32, h: u32, tw: u32, th: u32) -> bool {
    let (a, b) = (f64::from(w) * f64::from(th), f64::from(h) * f64::from(tw));
    (a - b).abs() <= 0.01 * a.max(b)
}

/// The gripper's model range, radians.
fn gripper_range() -> (f64, f64) {
    (MODEL_RANGES_RAD[5][0], MODEL_RANGES_RAD[5][1])
}

/// The smallest and largest value of each arm joint over the checkpoint's action and state
/// statistics, where it has both `min` and `max`.
fn checkpoint_bounds(ck: &Checkpoint) -> Option<JointBounds> {
    let mut bounds: Option<JointBounds> = None;
    let features = [
        ck.outputs.features.get("action"),
        ck.inputs.features.get("observation.state"),
    ];
    for f in features.into_iter().flatten() {
        let (Some(lo), Some(hi)) = (f.stats.get("min"), f.stats.get("max")) else {
            continue;
        };
        if lo.len() < ARM_JOINTS || hi.len() < ARM_JOINTS {
            continue;
        }
        let b = bounds.get_or_insert([(f64::INFINITY, f64::NEG_INFINITY); ARM_JOINTS]);
        for j in 0..ARM_JOINTS {
            b[j].0 = b[j].0.min(f64::from(lo[j]));
            b[j].1 = b[j].1.max(f64::from(hi[j]));
        }
    }
    bounds
}

/// The six joint positions as ACT's state: arm joints in the checkpoint's units, the gripper
/// in `units`.
fn state_values(joints: &JointState, units: GripperUnits, arm: ArmJoints) -> [f32; JOINTS] {
    let mut s = joints.positions_deg();
    for j in 0..ARM_JOINTS {
        s[j] = arm
            .units
            .from_rad(joints.position_rad[j], arm.half_spans_rad[j]) as f32;
    }
    if units == GripperUnits::Percent {
        let (lo, hi) = gripper_range();
        s[5] = ((joints.gripper_rad - lo) / (hi - lo) * 100.0) as f32;
    }
    s
}

/// The action that moves the goals toward ACT's `goal` (six values: the arm joints in the
/// checkpoint's units, the gripper in `units`), clipped to the largest step.
fn toward(goal: &[f32], joints: &JointState, units: GripperUnits, arm: ArmJoints) -> Action {
    let arm_delta_rad: [f32; ARM_JOINTS] = std::array::from_fn(|j| {
        let g = f64::from(goal.get(j).copied().unwrap_or(f32::NAN));
        (arm.units.to_rad(g, arm.half_spans_rad[j]) - joints.goal_rad[j]) as f32
    });
    let g = f64::from(goal.get(5).copied().unwrap_or(f32::NAN));
    let gripper_rad = match units {
        GripperUnits::Degrees => g.to_radians(),
        GripperUnits::Percent => {
            let (lo, hi) = gripper_range();
            lo + g / 100.0 * (hi - lo)
        }
    };
    let close_gripper = if gripper_rad.is_nan() {
        // A NaN goal keeps the gripper as it is.
        gripper_closed(joints)
    } else {
        pfp_api::gripper_goal_closes(gripper_rad)
    };
    Action {
        arm_delta_rad,
        close_gripper,
    }
    .clipped()
}

fn gripper_closed(joints: &JointState) -> bool {
    pfp_api::gripper_goal_closes(joints.gripper_goal_rad)
}

/// No arm motion, the gripper as it is.
fn hold(joints: &JointState) -> Action {
    Action {
        arm_delta_rad: [0.0; ARM_JOINTS],
        close_gripper: gripper_closed(joints),
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    const DEG: ArmJoints = ArmJoints {
        units: ArmUnits::Degrees,
        half_spans_rad: [1.0; ARM_JOINTS],
    };

    #[test]
    fn range_unit_goals_and_state_are_relative_to_each_joints_calibrated_range() {
        let arm = ArmJoints {
            units: ArmUnits::RangeM100,
            half_spans_rad: [1.0, 2.0, 1.0, 1.0, 1.0],
        };
        let joints = JointState {
            position_rad: [0.5, -1.0, 0.0, 0.0, 0.0],
            ..JointState::default()
        };
        let s = state_values(&joints, GripperUnits::Percent, arm);
        assert!(
            (s[0] - 50.0).abs() < 1e-4 && (s[1] + 50.0).abs() < 1e-4,
            "{s:?}"
        );
        // A goal of 2 % of shoulder_lift's half range from zero: 0.04 rad.
        let a = toward(
            &[0.0, 2.0, 0.0, 0.0, 0.0, 100.0],
            &joints,
            GripperUnits::Percent,
            arm,
        );
        assert!((f64::from(a.arm_delta_rad[1]) - 0.04).abs() < 1e-6, "{a:?}");
    }

    #[test]
    fn cameras_bind_by_default_by_map_or_not_at_all() {
        let one = vec!["observation.images.front".to_string()];
        assert!(bind_cameras(&one, &[], "usb:0").is_ok());
        let map = vec![("observation.images.front".to_string(), "usb:0".to_string())];
        assert!(bind_cameras(&one, &map, "usb:0").is_ok());
        let err = bind_cameras(&one, &map, "pattern").unwrap_err().to_string();
        assert!(err.contains("only camera is `pattern`"), "{err}");
        let two = vec![
            "observation.images.front".to_string(),
            "observation.images.wrist".to_string(),
        ];
        let err = bind_cameras(&two, &map, "usb:0").unwrap_err().to_string();
        assert!(
            err.contains("`observation.images.wrist` is not mapped"),
            "{err}"
        );
        let stray = vec![("observation.images.top".to_string(), "usb:0".to_string())];
        let err = bind_cameras(&one, &stray, "usb:0").unwrap_err().to_string();
        assert!(err.contains("does not take"), "{err}");
    }

    #[test]
    fn goals_become_clipped_deltas_from_the_last_goal() {
        let joints = JointState {
            goal_rad: [0.1, 0.0, 0.0, 0.0, 0.0],
            gripper_goal_rad: pfp_api::GRIPPER_OPEN_RAD,
            ..JointState::default()
        };
        let goal = [0.1f32.to_degrees() + 0.5, 0.0, -90.0, 0.0, 0.0, 0.0];
        let a = toward(&goal, &joints, GripperUnits::Percent, DEG);
        assert!((f64::from(a.arm_delta_rad[0]) - 0.5f64.to_radians()).abs() < 1e-5);
        assert_eq!(a.arm_delta_rad[2], -pfp_api::MAX_ARM_DELTA_RAD);
        assert!(a.close_gripper, "0 % is closed");
        let open = toward(
            &[0.0, 0.0, 0.0, 0.0, 0.0, 100.0],
            &joints,
            GripperUnits::Percent,
            DEG,
        );
        assert!(!open.close_gripper);
        let deg = toward(
            &[0.0, 0.0, 0.0, 0.0, 0.0, -10.0],
            &joints,
            GripperUnits::Degrees,
            DEG,
        );
        assert!(deg.close_gripper);
        let nan = toward(&[f32::NAN; 6], &joints, GripperUnits::Percent, DEG);
        assert_eq!(nan.arm_delta_rad, [0.0; ARM_JOINTS]);
        assert!(!nan.close_gripper, "a NaN keeps the open gripper open");
    }

    #[test]
    fn the_gripper_state_is_in_percent_of_the_range() {
        let (lo, hi) = gripper_range();
        let joints = JointState {
            gripper_rad: lo + 0.25 * (hi - lo),
            ..JointState::default()
        };
        assert!((state_values(&joints, GripperUnits::Percent, DEG)[5] - 25.0).abs() < 1e-4);
        let deg = state_values(&joints, GripperUnits::Degrees, DEG)[5];
        assert!((f64::from(deg) - joints.gripper_rad.to_degrees()).abs() < 1e-4);
        assert!(same_aspect(640, 480, 96, 72));
        assert!(!same_aspect(640, 480, 96, 96));
    }
}
