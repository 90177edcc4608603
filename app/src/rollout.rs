//! Headless evaluation rollouts of the oracle or a learned policy. Episode `i` always uses
//! seed `seed + i`, so results do not depend on the number of workers.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use anyhow::Context as _;

use pfp_api::{Action, Observation, Policy, SceneState};
use pfp_sim::{Env, NominalProbe, Oracle, SimPaths};

use crate::parallel::for_each_episode;

/// Outcome of one episode.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpisodeResult {
    pub seed: u64,
    pub success: bool,
    pub steps: u32,
    /// Mean distance between the predicted and true cube position over the episode (learned
    /// policies only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cube_error_mm: Option<f64>,
    /// The same for the target position.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub target_error_mm: Option<f64>,
}

/// Which policy drives the rollouts.
#[derive(Debug, Clone, PartialEq)]
pub enum PolicyChoice {
    /// The privileged scripted oracle.
    Oracle,
    /// The blind probe: the oracle's script on the nominal cube and target positions
    /// (simulator evaluation only).
    Nominal,
    /// An ONNX model run by ONNX Runtime.
    Onnx(PathBuf),
    /// A `pfp-net` safetensors model run by the training-time forward pass.
    Net(PathBuf),
    /// A quantized ONNX model run by pfp-net's native int8 engine (`native:FILE.onnx`).
    Native(PathBuf),
    /// The leader arm (teleoperation; hardware deployment only).
    Leader,
    /// A LeRobot ACT checkpoint folder (deployment loop only).
    Act(crate::act_options::ActChoice),
}

impl PolicyChoice {
    /// The same choice with these ACT options, where it is an ACT checkpoint.
    pub fn with_act_options(mut self, options: crate::act_options::ActOptions) -> Self {
        if let Self::Act(a) = &mut self {
            a.options = options;
        }
        self
    }

    /// The model file of a learned policy.
    pub fn model_file(&self) -> Option<&std::path::Path> {
        match self {
            Self::Onnx(p) | Self::Net(p) | Self::Native(p) => Some(p),
            Self::Oracle | Self::Nominal | Self::Leader | Self::Act(_) => None,
        }
    }

    /// `oracle`, `leader`, a `.onnx` file, `native:` and a quantized `.onnx` file, a
    /// `.safetensors` file, or a LeRobot ACT checkpoint folder.
    pub fn parse(text: &str) -> anyhow::Result<Self> {
        if let Some(file) = text.strip_prefix("native:") {
            let path = PathBuf::from(file);
            anyhow::ensure!(
                path.extension().and_then(|e| e.to_str()) == Some("onnx"),
                "`native:` takes a quantized ONNX model file (`native:assets/models/pfp_int8.onnx`), \
                 not `{file}`"
            );
            return Ok(Self::Native(path));
        }
        match text {
            "oracle" => return Ok(Self::Oracle),
            "nominal" => return Ok(Self::Nominal),
            "leader" => return Ok(Self::Leader),
            _ => {}
        }
        let path = PathBuf::from(text);
        if path.is_dir() {
            return Ok(Self::Act(crate::act_options::ActChoice::new(path)));
        }
        match path.extension().and_then(|e| e.to_str()) {
            Some("onnx") => Ok(Self::Onnx(path)),
            Some("safetensors") => Ok(Self::Net(path)),
            _ => anyhow::bail!(
                "unknown policy `{text}`: give `oracle`, `nominal` (the blind probe), `leader` \
                 (teleoperation), a model file ending in .onnx (`native:FILE.onnx` runs a \
                 quantized one on the native int8 engine), a training checkpoint ending in \
                 .safetensors, or a LeRobot ACT checkpoint folder"
            ),
        }
    }
}

/// One step's outputs: the action and the predicted scene state (if any).
pub type Output = (Action, Option<SceneState>);

/// A policy with its error type erased, so workers can hold any of them.
pub trait AnyPolicy {
    fn act(&mut self, observation: &Observation) -> anyhow::Result<Output>;
    fn reset(&mut self);
    /// See [`Policy::is_stateless`].
    fn is_stateless(&self) -> bool;
    /// See [`Policy::act_batch`].
    fn act_batch(&mut self, observations: &[Observation]) -> anyhow::Result<Vec<Output>>;
}

impl<P: Policy> AnyPolicy for P {
    fn act(&mut self, observation: &Observation) -> anyhow::Result<Output> {
        Ok(Policy::act(self, observation)?)
    }
    fn reset(&mut self) {
        Policy::reset(self);
    }
    fn is_stateless(&self) -> bool {
        Policy::is_stateless(self)
    }
    fn act_batch(&mut self, observations: &[Observation]) -> anyhow::Result<Vec<Output>> {
        Ok(Policy::act_batch(self, observations)?)
    }
}

/// A network to train from: a `pfp train` model (`.safetensors`) or an exported model
/// (`.onnx`, fp32 or quantized: its weights are dequantized), such as a shipped one.
pub fn load_model(path: &std::path::Path) -> anyhow::Result<pfp_net::Model> {
    if path.extension().and_then(|e| e.to_str()) == Some("onnx") {
        let bytes = std::fs::read(path)
            .with_context(|| format!("reading model file {}", path.display()))?;
        return pfp_onnx::import(&bytes)
            .with_context(|| format!("reading the network in {}", path.display()));
    }
    Ok(pfp_net::Model::load(path)?)
}

/// Loads a learned policy (`None` for the scripted oracle and probe).
pub fn load_policy(choice: &PolicyChoice) -> anyhow::Result<Option<Box<dyn AnyPolicy>>> {
    Ok(match choice {
        PolicyChoice::Oracle | PolicyChoice::Nominal => None,
        PolicyChoice::Leader => anyhow::bail!(
            "the leader arm drives only the hardware loop (`pfp run --follower … --leader …`)"
        ),
        PolicyChoice::Act(a) => anyhow::bail!(
            "{} is an ACT checkpoint folder: `pfp run`, `pfp gui` and `pfp eval` take one; \
             this command takes PFP-family models",
            a.dir.display()
        ),
        PolicyChoice::Onnx(path) => {
            let config = pfp_runtime::RuntimeConfig::under(&crate::paths::repo_root());
            Some(Box::new(pfp_runtime::OrtPolicy::load(path, &config)?))
        }
        PolicyChoice::Net(path) => Some(Box::new(pfp_net::NetPolicy::new(pfp_net::Model::load(
            path,
        )?))),
        PolicyChoice::Native(path) => {
            let bytes = std::fs::read(path)
                .with_context(|| format!("reading model file {}", path.display()))?;
            let net = pfp_onnx::quant_net(&bytes)
                .with_context(|| format!("loading {} on the native int8 engine", path.display()))?;
            Some(Box::new(net))
        }
    })
}

/// An episode's perception error so far (the steps where the policy predicted the state).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Tally {
    cube_mm: f64,
    target_mm: f64,
    predicted_steps: u32,
}

impl Tally {
    /// A step's prediction against the scene before the step.
    pub(crate) fn add(&mut self, env: &Env, predicted: Option<SceneState>) {
        if let Some(s) = predicted {
            let truth = env.scene_state();
            self.cube_mm += distance_mm(s.cube_pos(), truth.cube_pos());
            self.target_mm += distance_mm(s.target_pos(), truth.target_pos());
            self.predicted_steps += 1;
        }
    }

    /// The episode's result; only a policy that predicts the state has a perception error.
    pub(crate) fn result(&self, seed: u64, status: &pfp_sim::EpisodeStatus) -> EpisodeResult {
        let n = f64::from(self.predicted_steps);
        let predicted = self.predicted_steps > 0;
        EpisodeResult {
            seed,
            success: status.success,
            steps: status.steps,
            cube_error_mm: predicted.then_some(self.cube_mm / n),
            target_error_mm: predicted.then_some(self.target_mm / n),
        }
    }
}

fn distance_mm(a: [f32; 3], b: [f32; 3]) -> f64 {
    let d2: f32 = (0..3).map(|i| (a[i] - b[i]).powi(2)).sum();
    f64::from(d2.sqrt()) * 1000.0
}

/// Where an evaluation's time goes, summed over every worker's steps: rendering the
/// observation, the policy (inference, or the scripted driver) and the simulator's step.
#[derive(Debug, Default)]
pub struct StepTimes {
    render_ns: AtomicU64,
    policy_ns: AtomicU64,
    physics_ns: AtomicU64,
    steps: AtomicU64,
}

/// [`StepTimes`] per step, in milliseconds of one worker's time.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct StepTimesMs {
    pub render: f64,
    pub policy: f64,
    pub physics: f64,
}

impl StepTimes {
    /// Adds `steps` steps that spent these times.
    pub(crate) fn add(&self, render: Duration, policy: Duration, physics: Duration, steps: u64) {
        let ns = |d: Duration| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX);
        self.render_ns.fetch_add(ns(render), Ordering::Relaxed);
        self.policy_ns.fetch_add(ns(policy), Ordering::Relaxed);
        self.physics_ns.fetch_add(ns(physics), Ordering::Relaxed);
        self.steps.fetch_add(steps, Ordering::Relaxed);
    }

    /// The mean times per step.
    pub fn per_step_ms(&self) -> StepTimesMs {
        let steps = self.steps.load(Ordering::Relaxed).max(1) as f64;
        let ms = |a: &AtomicU64| a.load(Ordering::Relaxed) as f64 / 1e6 / steps;
        StepTimesMs {
            render: ms(&self.render_ns),
            policy: ms(&self.policy_ns),
            physics: ms(&self.physics_ns),
        }
    }
}

/// An evaluation's results in episode order, its wall time and where the time went.
#[derive(Debug)]
pub struct Evaluation {
    pub results: Vec<EpisodeResult>,
    pub wall_s: f64,
    pub per_step_ms: StepTimesMs,
}

/// Runs `episodes` episodes of `domain` from `seed` on `workers` threads; `progress` is called
/// once per finished episode. A stateless learned policy steps `batch` episodes per worker in
/// lockstep with one batched inference per step ([`crate::batched`]); `batch` 1, the scripted
/// drivers and policies with memory run one episode at a time.
#[allow(clippy::too_many_arguments)]
pub fn run_episodes(
    paths: &SimPaths,
    policy: &PolicyChoice,
    domain: &str,
    seeds: &[u64],
    workers: usize,
    batch: usize,
    progress: &(dyn Fn(&EpisodeResult) -> anyhow::Result<()> + Sync),
) -> anyhow::Result<Evaluation> {
    let start = Instant::now();
    let times = StepTimes::default();
    let learned = policy.model_file().is_some();
    let stateless = learned && batch > 1 && load_policy(policy)?.is_some_and(|p| p.is_stateless());
    if stateless {
        let load = || -> anyhow::Result<Box<dyn AnyPolicy>> {
            load_policy(policy)?.ok_or_else(|| anyhow::anyhow!("not a learned policy"))
        };
        let results = crate::batched::Batch {
            paths,
            domain,
            seeds,
            batch,
            progress,
            times: &times,
        }
        .run(workers, &load)?;
        let results = results
            .into_iter()
            .collect::<Option<Vec<_>>>()
            .ok_or_else(|| anyhow::anyhow!("an episode did not finish"))?;
        return Ok(Evaluation {
            results,
            wall_s: start.elapsed().as_secs_f64(),
            per_step_ms: times.per_step_ms(),
        });
    }
    let never = AtomicBool::new(false);
    let results = for_each_episode(
        paths,
        seeds.len(),
        workers,
        &never,
        &|| load_policy(policy),
        &|p, env, i| {
            let driver = match (policy, p.as_deref_mut()) {
                (_, Some(learned)) => Driver::Learned(learned),
                (PolicyChoice::Nominal, None) => Driver::Nominal,
                (_, None) => Driver::Oracle,
            };
            let r = run_one(env, driver, domain, seeds[i], &times)?;
            progress(&r)?;
            Ok(r)
        },
        &|_| (),
    )?;
    let wall_s = start.elapsed().as_secs_f64();
    let results = results
        .into_iter()
        .collect::<Option<Vec<_>>>()
        .ok_or_else(|| anyhow::anyhow!("an episode did not finish"))?;
    Ok(Evaluation {
        results,
        wall_s,
        per_step_ms: times.per_step_ms(),
    })
}

/// What drives an evaluation episode.
pub enum Driver<'a> {
    /// The privileged oracle.
    Oracle,
    /// The blind probe on the nominal scene.
    Nominal,
    /// A learned policy.
    Learned(&'a mut (dyn AnyPolicy + 'static)),
}

/// One episode driven by `driver`; its step times are added to `times`.
pub fn run_one(
    env: &mut Env,
    mut driver: Driver<'_>,
    domain: &str,
    seed: u64,
    times: &StepTimes,
) -> anyhow::Result<EpisodeResult> {
    let mut status = env.reset(seed, domain)?;
    let mut tally = Tally::default();
    if let Driver::Learned(p) = &mut driver {
        p.reset();
    }
    let (mut render, mut policy, mut physics) = (Duration::ZERO, Duration::ZERO, Duration::ZERO);
    while !status.done {
        let t = Instant::now();
        let action = match &mut driver {
            Driver::Oracle => Oracle.act(env).0,
            Driver::Nominal => NominalProbe.act(env).0,
            Driver::Learned(p) => {
                let obs = env.observation()?;
                let rendered = Instant::now();
                render += rendered - t;
                let (action, predicted) = p.act(&obs)?;
                tally.add(env, predicted);
                policy += rendered.elapsed();
                action
            }
        };
        if !matches!(driver, Driver::Learned(_)) {
            policy += t.elapsed();
        }
        let t = Instant::now();
        status = env.step(action);
        physics += t.elapsed();
    }
    times.add(render, policy, physics, u64::from(status.steps));
    Ok(tally.result(seed, &status))
}
