//! Fitting the PFP's perception to the camera in an operator's recordings (`pfp adapt
//! --demos`): the controller h, learned in simulation from the privileged teacher, stays as
//! it is; only the perception g learns, through the frozen controller, from the recorded
//! actions, and from the scene-state labels that the recordings' grasps and releases give in
//! hindsight (`--hindsight-labels`, on unless `--no-hindsight-labels`; see
//! [`crate::import::hindsight`]).
//!
//! Recipes:
//! - `bc`: behaviour cloning through the frozen controller on the recordings alone;
//! - `cotrain`: the same, with oracle episodes of a simulator domain beside them, whose state
//!   labels keep the predicted state meaning what it meant (the overlay stays truthful). With
//!   `--domain` a file made by `pfp domain from-camera` from one frame of the recordings, the
//!   simulator samples look like the desk. `train_episodes` oracle episodes of `train` may
//!   join them, so that the model keeps more of what it did in the simulator.
//!
//! Then export and 8-bit quantization, as every model the app ships. Each step is a `pfp`
//! subcommand skipped once its output exists, so an interrupted run resumes.

use std::path::PathBuf;

use crate::steps::{STRONG_AUG, Step, arg as s, collect, step};

/// The `train` episodes' seeds start this far above the plan's seed, apart from the
/// co-training domain's.
pub const TRAIN_SEED_OFFSET: u64 = 100_000;

/// How the perception learns from the recordings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Recipe {
    /// The recordings alone, through the frozen controller.
    Bc,
    /// The recordings and oracle episodes of `--domain`, which keep their state loss.
    Cotrain,
}

impl Recipe {
    pub fn name(self) -> &'static str {
        match self {
            Self::Bc => "bc",
            Self::Cotrain => "cotrain",
        }
    }
}

/// What `pfp adapt --demos` does.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoPlan {
    /// The recorded LeRobot sets.
    pub demos: Vec<PathBuf>,
    pub recipe: Recipe,
    /// The simulator domain of the co-training episodes.
    pub domain: String,
    /// The model to start from (its controller is kept).
    pub model: PathBuf,
    pub out: PathBuf,
    /// Oracle episodes to collect for co-training.
    pub sim_episodes: u64,
    /// Oracle episodes of `train` to collect beside them (0: none), against forgetting.
    pub train_episodes: u64,
    pub epochs: usize,
    pub lr: f32,
    /// Seed of the collection (keep it apart from the evaluation's seeds).
    pub seed: u64,
    /// Extra `pfp train` flags for reading the recordings (`--units`, `--calibration`,
    /// `--camera`).
    pub read_flags: Vec<String>,
}

impl DemoPlan {
    /// The adapted model, int8 (the last step's output).
    pub fn int8(&self) -> PathBuf {
        self.out.join("model_int8.onnx")
    }

    /// The steps, in order.
    pub fn steps(&self) -> Vec<Step> {
        let sim = self.out.join("sim");
        let tuned = self.out.join("finetune");
        let (epochs, lr) = (self.epochs.to_string(), self.lr.to_string());
        let kept = self.out.join("train_sim");
        let keep = self.recipe == Recipe::Cotrain && self.train_episodes > 0;
        let mut steps = Vec::new();
        if self.recipe == Recipe::Cotrain {
            steps.push(collect(&self.domain, self.sim_episodes, self.seed, &sim));
        }
        if keep {
            let seed = self.seed + TRAIN_SEED_OFFSET;
            steps.push(collect("train", self.train_episodes, seed, &kept));
        }
        let mut train = vec!["train"];
        for d in &self.demos {
            train.extend(["--data", s(d)]);
        }
        if self.recipe == Recipe::Cotrain {
            train.extend(["--data", s(&sim)]);
        }
        if keep {
            train.extend(["--data", s(&kept)]);
        }
        train.extend([
            "--out",
            s(&tuned),
            "--epochs",
            &epochs,
            "--lr",
            &lr,
            "--warmup-steps",
            "50",
            "--seed",
            "0",
            "--init",
            s(&self.model),
            "--train-only",
            "perception",
        ]);
        train.extend(self.read_flags.iter().map(String::as_str));
        train.extend(STRONG_AUG);
        steps.push(step(tuned.join("model.safetensors"), &train));
        steps.extend(crate::steps::ship(
            &tuned.join("model.safetensors"),
            &self.out.join("model_fp32.onnx"),
            &self.int8(),
        ));
        steps
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(recipe: Recipe) -> DemoPlan {
        DemoPlan {
            demos: vec!["data/teleop".into(), "data/teleop-2".into()],
            recipe,
            domain: "train".into(),
            model: "assets/models/pfp_int8.onnx".into(),
            out: "runs/desk".into(),
            sim_episodes: 50,
            train_episodes: 0,
            epochs: 10,
            lr: 1e-4,
            seed: 9_000_000,
            read_flags: vec!["--units".into(), "degrees".into()],
        }
    }

    #[test]
    fn the_plans_train_only_the_perception_from_the_recordings_and_ship_int8() {
        let bc = plan(Recipe::Bc).steps();
        let names: Vec<&str> = bc.iter().map(|s| s.args[0].as_str()).collect();
        assert_eq!(names, ["train", "export", "quantize"]);
        let has = |st: &Step, flag: &str, value: &str| {
            st.args.windows(2).any(|w| w[0] == flag && w[1] == value)
        };
        assert!(has(&bc[0], "--data", "data/teleop") && has(&bc[0], "--data", "data/teleop-2"));
        assert!(has(&bc[0], "--train-only", "perception"));
        assert!(has(&bc[0], "--init", "assets/models/pfp_int8.onnx"));
        assert!(has(&bc[0], "--units", "degrees"));
        assert_eq!(bc[2].done_when, PathBuf::from("runs/desk/model_int8.onnx"));

        let co = plan(Recipe::Cotrain).steps();
        let names: Vec<&str> = co.iter().map(|s| s.args[0].as_str()).collect();
        assert_eq!(names, ["collect", "train", "export", "quantize"]);
        assert!(has(&co[0], "--domain", "train") && has(&co[0], "--episodes", "50"));
        assert!(has(&co[1], "--data", "runs/desk/sim"));
        assert!(!co[1].args.iter().any(|a| a.contains("train_sim")));

        // `train` episodes beside the domain's: collected at their own seeds, trained on.
        let kept = DemoPlan {
            domain: "runs/desk.toml".into(),
            train_episodes: 25,
            ..plan(Recipe::Cotrain)
        }
        .steps();
        let names: Vec<&str> = kept.iter().map(|s| s.args[0].as_str()).collect();
        assert_eq!(names, ["collect", "collect", "train", "export", "quantize"]);
        assert!(has(&kept[0], "--domain", "runs/desk.toml"));
        assert!(has(&kept[1], "--domain", "train") && has(&kept[1], "--episodes", "25"));
        assert!(has(&kept[1], "--seed", "9100000"));
        assert!(has(&kept[2], "--data", "runs/desk/sim"));
        assert!(has(&kept[2], "--data", "runs/desk/train_sim"));
    }
}
