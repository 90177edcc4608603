//! The steps that make each row of the study: the shared demonstrations, a three-stage
//! training recipe per trained network, filtered DAgger where a row asks for it, the export
//! to the 8-bit file that is deployed, ACT's stages, and the evaluations.

use std::path::{Path, PathBuf};

use super::plan::{
    ACT_DAGGER_STEPS, ACT_DECAY_LR, ACT_ENGINE, ACT_ENSEMBLE, ACT_STAGES, ACT_STATE, COLLECT_SEED,
    DAGGER_ROUNDS, DAGGER_SEED, DEMO_EPISODES, EVAL_SEED, Recipe, Row, Source,
};
pub use crate::steps::Step;
use crate::steps::{STRONG_AUG, arg as s, step};

/// The folder a recipe trains into (shared by the rows that share it: a DAgger row starts
/// from its plain row's network).
fn run_dir(work: &Path, r: &Recipe) -> PathBuf {
    let lambda = if r.lambda == 1.0 {
        String::new()
    } else {
        format!("_lambda{}", r.lambda)
    };
    let blind = if r.blind { "_blind" } else { "" };
    work.join("runs")
        .join(format!("{}_s{}{lambda}{blind}", r.arch, r.seed))
}

const STAGE2_AUG: [&str; 8] = [
    "--shift-px",
    "3",
    "--zoom",
    "0.08",
    "--color-jitter",
    "0.25",
    "--hue-mix",
    "0.2",
];

/// A `pfp train` step into `out`; `common` is `[epochs, lr, seed, arch, lambda]`.
fn train_step(data: &Path, out: &Path, common: [&str; 5], extra: &[&str]) -> Step {
    let [epochs, lr, seed, arch, lambda] = common;
    let mut args = vec![
        "train",
        "--data",
        s(data),
        "--out",
        s(out),
        "--epochs",
        epochs,
        "--lr",
        lr,
        "--seed",
        seed,
        "--arch",
        arch,
        "--lambda-priv",
        lambda,
    ];
    args.extend_from_slice(extra);
    step(out.join("model.safetensors"), &args)
}

/// The steps that make `row`'s evaluated model file, and that file.
pub fn model_steps(row: &Row, work: &Path, repo: &Path) -> (Vec<Step>, PathBuf) {
    let shipped = repo.join("assets/models/pfp_fp32.onnx");
    let recipe = match row.source {
        Source::Shipped { bits: 32 } => return (Vec::new(), shipped),
        Source::Shipped { bits } => {
            let out = work.join(format!("quant/pfp_int{bits}.onnx"));
            let b = bits.to_string();
            let q = step(
                out.clone(),
                &[
                    "quantize",
                    "--model",
                    s(&shipped),
                    "--bits",
                    &b,
                    "--out",
                    s(&out),
                ],
            );
            return (vec![q], out);
        }
        Source::Act { dagger } => return act_steps(work, dagger),
        Source::Trained(r) => r,
    };
    let data = work.join("data/demo");
    let mut steps = vec![collect_step(&data)];
    let dir = run_dir(work, &recipe);
    let (arch, lambda) = (recipe.arch.name().to_string(), recipe.lambda.to_string());
    let stages: &[(&str, &str, &str, &[&str])] = if recipe.blind {
        &[("stage1", "3", "3e-4", &[])]
    } else {
        &[
            ("stage1", "3", "3e-4", &[]),
            ("stage2", "3", "2e-4", &STAGE2_AUG),
            ("stage3", "2", "1.5e-4", &STRONG_AUG),
        ]
    };
    let mut previous: Option<PathBuf> = None;
    for (k, (name, epochs, lr, aug)) in stages.iter().enumerate() {
        let out = dir.join(name);
        let seed = (10 * recipe.seed + k as u64).to_string();
        let init = previous.as_ref().map(|p| p.join("model.safetensors"));
        let mut extra: Vec<&str> = Vec::new();
        if let Some(init) = &init {
            extra.extend(["--init", s(init)]);
        }
        if recipe.blind {
            extra.push("--blind");
        }
        extra.extend(aug.iter().copied());
        let common = [*epochs, *lr, seed.as_str(), arch.as_str(), lambda.as_str()];
        steps.push(train_step(&data, &out, common, &extra));
        previous = Some(out);
    }
    let mut model = previous
        .unwrap_or_else(|| dir.clone())
        .join("model.safetensors");
    let mut name = "model".to_string();
    if recipe.dagger {
        let out = dir.join("dagger");
        let mut args = vec![
            "dagger".to_string(),
            "--data".into(),
            s(&data).into(),
            "--model".into(),
            s(&model).into(),
            "--out".into(),
            s(&out).into(),
            "--rounds".into(),
            DAGGER_ROUNDS.to_string(),
            "--episodes".into(),
            "200".into(),
            "--epochs".into(),
            "1".into(),
            "--seed".into(),
            DAGGER_SEED.to_string(),
        ];
        args.extend(STRONG_AUG.iter().map(|a| a.to_string()));
        steps.push(Step {
            args,
            done_when: out.join("model.safetensors"),
        });
        model = out.join("model.safetensors");
        name = "dagger".into();
    }
    if recipe.control {
        for round in 1..=DAGGER_ROUNDS {
            let out = dir.join(format!("control_round_{round}"));
            let seed = (DAGGER_SEED + u64::from(round)).to_string();
            let mut extra = vec!["--warmup-steps", "100", "--init", s(&model)];
            extra.extend(STRONG_AUG);
            let common = ["1", "1e-4", seed.as_str(), arch.as_str(), lambda.as_str()];
            steps.push(train_step(&data, &out, common, &extra));
            model = out.join("model.safetensors");
        }
        name = "control".into();
    }
    let (fp32, int8) = (
        dir.join(format!("{name}_fp32.onnx")),
        dir.join(format!("{name}_int8.onnx")),
    );
    steps.extend(crate::steps::ship(&model, &fp32, &int8));
    (steps, int8)
}

/// The demonstrations: the oracle with noise injected, in the train domain.
fn collect_step(data: &Path) -> Step {
    crate::steps::collect("train", DEMO_EPISODES, COLLECT_SEED, data)
}

/// ACT's steps and its checkpoint folder: the stages of [`ACT_STAGES`], in
/// `runs/act_s0/stage<k>`. Its demonstrations are the same episodes collected again with the
/// goals the arm held, which ACT's absolute targets need (the first set was recorded before
/// episodes kept them).
fn act_steps(work: &Path, dagger: bool) -> (Vec<Step>, PathBuf) {
    let data = work.join("data/demo_act");
    let mut steps = vec![collect_step(&data)];
    let mut previous: Option<PathBuf> = None;
    for (k, (n, lr)) in ACT_STAGES.iter().enumerate() {
        let out = work.join(format!("runs/act_s0/stage{}", k + 1));
        let (n, seed) = (n.to_string(), k.to_string());
        let mut args = vec![
            "train",
            "--arch",
            "act",
            "--data",
            s(&data),
            "--out",
            s(&out),
        ];
        if let Some(from) = &previous {
            args.extend_from_slice(&["--init", s(from)]);
        }
        args.extend_from_slice(&["--lr", lr, "--act-state", ACT_STATE, "--steps", &n]);
        args.extend_from_slice(&["--seed", &seed]);
        args.extend_from_slice(&STAGE2_AUG);
        steps.push(step(out.join("train_report.json"), &args));
        previous = Some(out);
    }
    let dir = previous.unwrap_or_default();
    if !dagger {
        return (steps, dir);
    }
    let out = work.join("runs/act_s0_dagger");
    let (rounds, tune, seed) = (
        DAGGER_ROUNDS.to_string(),
        ACT_DAGGER_STEPS.to_string(),
        DAGGER_SEED.to_string(),
    );
    steps.push(step(
        out.join("dagger.json"),
        &[
            "dagger",
            "--data",
            s(&data),
            "--model",
            s(&dir),
            "--out",
            s(&out),
            "--rounds",
            &rounds,
            "--episodes",
            "200",
            "--act-steps",
            &tune,
            "--lr",
            ACT_DECAY_LR,
            "--act-temporal-ensemble",
            ACT_ENSEMBLE,
            "--act-engine",
            ACT_ENGINE,
            "--seed",
            &seed,
        ],
    ));
    (steps, out.join(format!("round_{DAGGER_ROUNDS}/train")))
}

/// The evaluation step of `model` on `domain` for `row`, writing `json`.
pub fn eval_step(row: &Row, model: &Path, domain: &str, json: &Path) -> Step {
    let episodes = row.episodes.to_string();
    let seed = EVAL_SEED.to_string();
    let mut args = vec![
        "eval",
        "--policy",
        s(model),
        "--domain",
        domain,
        "--episodes",
        &episodes,
        "--seed",
        &seed,
        "--json",
        s(json),
    ];
    if matches!(row.source, Source::Act { .. }) {
        args.extend_from_slice(&[
            "--act-temporal-ensemble",
            ACT_ENSEMBLE,
            "--act-engine",
            ACT_ENGINE,
        ]);
    } else {
        // The study's figures are ONNX Runtime's: keep every row on it, whichever engine is
        // fastest on the machine that runs the row (the native one gives other episodes).
        args.extend_from_slice(&["--engine", "ort"]);
    }
    step(json.to_path_buf(), &args)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::plan::rows;

    #[test]
    fn the_plan_has_every_row_and_dagger_rows_reuse_their_plain_network() {
        let rows = rows();
        let count = |t: u8| rows.iter().filter(|r| r.table == t).count();
        assert_eq!((count(1), count(2), count(3)), (14, 5, 4));
        let ids: std::collections::HashSet<_> = rows.iter().map(|r| r.id.clone()).collect();
        assert_eq!(ids.len(), rows.len(), "ids are unique");
        let work = Path::new("w");
        let row = |id: &str| {
            rows.iter()
                .find(|r| r.id == id)
                .cloned()
                .unwrap_or_else(|| panic!("{id}"))
        };
        let (plain, _) = model_steps(&row("pfp_s0"), work, Path::new("."));
        let (dagger, file) = model_steps(&row("pfp_s0_dagger"), work, Path::new("."));
        assert_eq!(&dagger[..plain.len() - 2], &plain[..plain.len() - 2]);
        assert!(file.ends_with("runs/pfp_s0/dagger_int8.onnx"), "{file:?}");
        let (control, file) = model_steps(&row("pfp_s0_control"), work, Path::new("."));
        assert_eq!(&control[..plain.len() - 2], &plain[..plain.len() - 2]);
        assert!(file.ends_with("runs/pfp_s0/control_int8.onnx"), "{file:?}");
        let tune = &control[plain.len() - 2];
        assert!(tune.args.windows(2).any(|w| w == ["--warmup-steps", "100"]));
        assert!(
            tune.args
                .windows(2)
                .any(|w| w[0] == "--init" && w[1].ends_with("stage3/model.safetensors"))
        );
        assert!(!tune.args.iter().any(|a| a.contains("dagger")));
        let (concat, _) = model_steps(&row("concat_s1"), work, Path::new("."));
        assert!(concat[1].args.windows(2).any(|w| w == ["--arch", "concat"]));
        assert!(concat[1].args.windows(2).any(|w| w == ["--seed", "10"]));
        let (act, folder) = model_steps(&row("act_s0"), work, Path::new("."));
        assert!(act[0].args.iter().any(|a| a.ends_with("data/demo_act")));
        assert!(act[1].args.windows(2).any(|w| w == ["--arch", "act"]));
        assert_eq!(act.len(), 1 + ACT_STAGES.len());
        // Each stage goes on from the last one's folder, with a seed of its own.
        assert!(act[1].args.iter().all(|a| a != "--init"));
        for (k, (n, lr)) in ACT_STAGES.iter().enumerate() {
            let args = &act[k + 1].args;
            let has = |flag: &str, value: &str| args.windows(2).any(|w| w == [flag, value]);
            assert!(
                has("--steps", &n.to_string()) && has("--lr", lr),
                "{args:?}"
            );
            assert!(has("--seed", &k.to_string()) && has("--act-state", ACT_STATE));
            assert!(
                args.iter()
                    .any(|a| a.ends_with(&format!("runs/act_s0/stage{}", k + 1)))
            );
            if k > 0 {
                assert!(has(
                    "--init",
                    s(&work.join(format!("runs/act_s0/stage{k}")))
                ));
            }
        }
        assert_eq!(ACT_STAGES[ACT_STAGES.len() - 1].1, ACT_DECAY_LR);
        assert!(folder.ends_with("runs/act_s0/stage4"));
        let (act_dagger, folder) = model_steps(&row("act_s0_dagger"), work, Path::new("."));
        assert_eq!(act_dagger[..act.len()], act[..]);
        let dagger = &act_dagger[act.len()];
        assert!(
            dagger
                .args
                .windows(2)
                .any(|w| w[0] == "--model" && w[1].ends_with("runs/act_s0/stage4"))
        );
        assert!(folder.ends_with("runs/act_s0_dagger/round_2/train"));
        // ACT rolls out and is evaluated with temporal ensembling; the PFP family without.
        let ensembled = |args: &[String]| {
            args.windows(2)
                .any(|w| w == ["--act-temporal-ensemble", ACT_ENSEMBLE])
        };
        assert!(ensembled(&dagger.args));
        assert!(dagger.args.windows(2).any(|w| w == ["--lr", ACT_DECAY_LR]));
        let eval = |id: &str| eval_step(&row(id), Path::new("m"), "train", Path::new("e.json"));
        assert!(ensembled(&eval("act_s0").args) && ensembled(&eval("act_s0_dagger").args));
        assert!(!ensembled(&eval("pfp_s0").args) && !ensembled(&eval("concat_s1").args));
        // ... and its chunks come from ONNX Runtime there.
        let onnx = |args: &[String]| args.windows(2).any(|w| w == ["--act-engine", ACT_ENGINE]);
        assert!(onnx(&dagger.args) && onnx(&eval("act_s0").args));
        assert!(!onnx(&eval("pfp_s0").args));
        // The PFP family's rows stay on ONNX Runtime, the engine their figures came from.
        let ort = |args: &[String]| args.windows(2).any(|w| w == ["--engine", "ort"]);
        assert!(ort(&eval("pfp_s0").args) && ort(&eval("quant_8").args));
        assert!(!ort(&eval("act_s0").args));
        let (shipped, file) = model_steps(&row("quant_32"), work, Path::new("."));
        assert!(shipped.is_empty() && file.ends_with("assets/models/pfp_fp32.onnx"));
    }
}
