//! Fitting a trained policy to a new domain (a desk made with `pfp domain from-camera`):
//! oracle demonstrations collected in that domain, the model fine-tuned on them from its own
//! weights (a shipped `.onnx` is read back, its 8-bit weights dequantized), optionally filtered
//! DAgger in the same domain, then export and 8-bit quantization. Each step is a `pfp`
//! subcommand skipped once its output exists, so `pfp adapt` resumes where it stopped.

use std::path::PathBuf;

use crate::steps::{Step, arg as s, collect, step};

/// What `pfp adapt` does.
#[derive(Debug, Clone, PartialEq)]
pub struct AdaptPlan {
    /// A domain name or a domain file.
    pub domain: String,
    /// The model to start from (`.onnx` or `.safetensors`).
    pub model: PathBuf,
    /// The architecture of `model`.
    pub arch: String,
    pub out: PathBuf,
    pub episodes: u64,
    pub epochs: usize,
    pub lr: f32,
    pub dagger_rounds: u32,
    pub dagger_episodes: u64,
    /// Seed of the collection; DAgger's rollouts use `seed + 1 000 000`.
    pub seed: u64,
}

use crate::steps::STRONG_AUG as AUG;

impl AdaptPlan {
    /// The fine-tuned model, int8 (the last step's output).
    pub fn int8(&self) -> PathBuf {
        self.out.join("model_int8.onnx")
    }

    /// The steps, in order.
    pub fn steps(&self) -> Vec<Step> {
        let data = self.out.join("data");
        let tuned = self.out.join("finetune");
        let (epochs, lr) = (self.epochs.to_string(), self.lr.to_string());
        let mut steps = vec![collect(&self.domain, self.episodes, self.seed, &data)];
        let mut train = vec![
            "train",
            "--data",
            s(&data),
            "--out",
            s(&tuned),
            "--epochs",
            &epochs,
            "--lr",
            &lr,
            "--seed",
            "0",
            "--arch",
            &self.arch,
            "--init",
            s(&self.model),
        ];
        train.extend(AUG);
        steps.push(step(tuned.join("model.safetensors"), &train));
        let mut model = tuned.join("model.safetensors");
        if self.dagger_rounds > 0 {
            let dagger = self.out.join("dagger");
            let (rounds, rollouts, dseed) = (
                self.dagger_rounds.to_string(),
                self.dagger_episodes.to_string(),
                (self.seed + 1_000_000).to_string(),
            );
            let mut args = vec![
                "dagger",
                "--data",
                s(&data),
                "--model",
                s(&model),
                "--out",
                s(&dagger),
                "--rounds",
                &rounds,
                "--episodes",
                &rollouts,
                "--epochs",
                "1",
                "--domain",
                &self.domain,
                "--seed",
                &dseed,
            ];
            args.extend(AUG);
            steps.push(step(dagger.join("model.safetensors"), &args));
            model = dagger.join("model.safetensors");
        }
        steps.extend(crate::steps::ship(
            &model,
            &self.out.join("model_fp32.onnx"),
            &self.int8(),
        ));
        steps
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(rounds: u32) -> AdaptPlan {
        AdaptPlan {
            domain: "desk.toml".into(),
            model: "assets/models/pfp_int8.onnx".into(),
            arch: "pfp".into(),
            out: "runs/desk".into(),
            episodes: 300,
            epochs: 2,
            lr: 1e-4,
            dagger_rounds: rounds,
            dagger_episodes: 100,
            seed: 8_000_000,
        }
    }

    #[test]
    fn the_plan_collects_in_the_domain_fine_tunes_from_the_model_and_ships_int8() {
        let steps = plan(1).steps();
        let names: Vec<&str> = steps.iter().map(|s| s.args[0].as_str()).collect();
        assert_eq!(names, ["collect", "train", "dagger", "export", "quantize"]);
        let has = |i: usize, flag: &str, value: &str| {
            let a = &steps[i].args;
            a.windows(2).any(|w| w[0] == flag && w[1] == value)
        };
        assert!(has(0, "--domain", "desk.toml"));
        assert!(has(1, "--init", "assets/models/pfp_int8.onnx"));
        assert!(has(2, "--domain", "desk.toml"));
        assert!(has(2, "--model", "runs/desk/finetune/model.safetensors"));
        assert!(has(3, "--model", "runs/desk/dagger/model.safetensors"));
        assert_eq!(
            steps[4].done_when,
            PathBuf::from("runs/desk/model_int8.onnx")
        );
        let plain = plan(0).steps();
        assert!(plain.iter().all(|s| s.args[0] != "dagger"));
        assert!(
            plain[2]
                .args
                .windows(2)
                .any(|w| w[1] == "runs/desk/finetune/model.safetensors")
        );
    }
}
