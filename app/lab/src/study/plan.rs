//! The study's rows (the seed's Tables 1–3): what each measures, with its training recipe and
//! the numbers every row shares. The steps that make a row are in [`super::row_steps`].

use pfp_net::Arch;

/// Evaluation episodes per domain for the main protocol and the learned-blind control.
pub const EPISODES: u64 = 600;
pub const BLIND_EPISODES: u64 = 100;
/// DAgger rounds of every "with DAgger" row (the same for all architectures).
pub const DAGGER_ROUNDS: u32 = 2;
/// Seeds: evaluation 0.., collection 1 000 000.., DAgger 5 000 000.. (disjoint).
pub const EVAL_SEED: u64 = 0;
pub const COLLECT_SEED: u64 = 1_000_000;
pub const DAGGER_SEED: u64 = 5_000_000;
pub const DEMO_EPISODES: u64 = 1000;
/// ACT's training (batch 8): stages of `(steps, learning rate)`, each from the last one's
/// folder (`--init`: its weights, fresh AdamW moments, its own seed). 50 000 steps at 1e-4
/// are 400 000 samples, about 2.8 passes over the demonstrations (the PFP's stages make 8);
/// at 19 000 steps, a little over one pass, the model still stopped short of every grasp
/// (0/20). They run as three stages of at most 20 000 steps, under two hours each on two
/// cores at the 2.8–3.7 steps/s seen, so that each stage ends, and is kept
/// ([`super::carry`]), within one sitting; then 4 000 steps at LeRobot's learning rate, a
/// tenth (the PFP's stages also lower it).
pub const ACT_STAGES: [(usize, &str); 4] = [
    (18_000, "1e-4"),
    (12_000, "1e-4"),
    (20_000, "1e-4"),
    (4_000, ACT_DECAY_LR),
];
/// ACT's fine-tuning steps per DAgger round, at the last stage's learning rate.
pub const ACT_DAGGER_STEPS: usize = 4_000;
pub const ACT_DECAY_LR: &str = "1e-5";
/// ACT's inference in its rollouts and evaluations: temporal ensembling at the ACT paper's
/// coefficient, a chunk every step.
pub const ACT_ENSEMBLE: &str = "0.01";
/// What computes ACT's chunks in its rollouts and evaluations: ONNX Runtime, whose policy
/// time per step at the study's size was 18.5–19.5 ms against the native pass's 29–30 ms in
/// one run (`pfp eval --act-engine`, each engine twice in turn, beside the PFP trainer).
pub const ACT_ENGINE: &str = "onnx";
/// ACT's state: the 11-D proprioception every other student sees (the six joint positions
/// and the arm's joint velocities), not LeRobot's six positions. Least-squares fits without
/// the image put the next goal 2.02° off from the six positions and 1.34° off with the
/// velocities (`state_probe` example, on the study's demonstrations).
pub const ACT_STATE: &str = "proprio";

/// How a trained row's network is made.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Recipe {
    pub arch: Arch,
    /// Training seed (stage `k` uses `10 × seed + k`).
    pub seed: u64,
    pub lambda: f32,
    pub blind: bool,
    pub dagger: bool,
    /// DAgger's control: the fine-tuning of DAgger's rounds (one epoch each, its learning rate,
    /// warm-up and augmentation) on the demonstrations alone, without relabelled data.
    pub control: bool,
}

/// Where a row's model comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Source {
    /// Trained here.
    Trained(Recipe),
    /// The shipped PFP (`assets/models/pfp_fp32.onnx`), quantized to `bits` (32: fp32).
    Shipped { bits: u8 },
    /// ACT (`pfp train --arch act`, its small size, its state the 11-D proprioception, the
    /// four stages of [`ACT_STAGES`]), evaluated as the fp32 LeRobot checkpoint folder it is
    /// deployed as, with temporal ensembling; with filtered DAgger (fine-tuning at the last
    /// stage's learning rate) where asked.
    Act { dagger: bool },
}

/// One row of a table.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub id: String,
    pub table: u8,
    pub label: String,
    pub source: Source,
    pub episodes: u64,
}

fn trained(table: u8, id: &str, label: &str, recipe: Recipe, episodes: u64) -> Row {
    Row {
        id: id.into(),
        table,
        label: label.into(),
        source: Source::Trained(recipe),
        episodes,
    }
}

fn recipe(arch: Arch, seed: u64) -> Recipe {
    Recipe {
        arch,
        seed,
        lambda: 1.0,
        blind: false,
        dagger: false,
        control: false,
    }
}

/// Every row, in the order the study runs them (cheap and shared work first).
pub fn rows() -> Vec<Row> {
    let mut rows = Vec::new();
    for bits in [32u8, 8, 6, 4] {
        let label = if bits == 32 {
            "shipped PFP, fp32".to_string()
        } else {
            format!("shipped PFP, {bits}-bit weights")
        };
        rows.push(Row {
            id: format!("quant_{bits}"),
            table: 3,
            label,
            source: Source::Shipped { bits },
            episodes: EPISODES,
        });
    }
    let archs = [
        (Arch::Pfp, "PFP"),
        (Arch::Concat, "Concat image-to-action"),
        (Arch::Bypass, "Visual bypass (DextrAH-G-inspired)"),
    ];
    // One network of each architecture first, then DAgger, then the other seeds.
    for (arch, name) in archs {
        rows.push(trained(
            1,
            &format!("{arch}_s0"),
            &format!("{name}, w/o DAgger, seed 0"),
            recipe(arch, 0),
            EPISODES,
        ));
    }
    for (arch, name) in archs {
        rows.push(trained(
            1,
            &format!("{arch}_s0_dagger"),
            &format!("{name}, w/ DAgger"),
            Recipe {
                dagger: true,
                ..recipe(arch, 0)
            },
            EPISODES,
        ));
    }
    rows.push(trained(
        1,
        "pfp_s0_control",
        "PFP, w/o DAgger, seed 0, + DAgger's fine-tuning epochs on the demonstrations alone \
         (DAgger's control)",
        Recipe {
            control: true,
            ..recipe(Arch::Pfp, 0)
        },
        EPISODES,
    ));
    for (arch, name) in archs.iter().filter(|(a, _)| *a != Arch::Bypass) {
        for seed in [1, 2] {
            rows.push(trained(
                1,
                &format!("{arch}_s{seed}"),
                &format!("{name}, w/o DAgger, seed {seed}"),
                recipe(*arch, seed),
                EPISODES,
            ));
        }
    }
    rows.push(trained(
        1,
        "concat_blind",
        "Learned blind Concat (RGB zeroed)",
        Recipe {
            blind: true,
            ..recipe(Arch::Concat, 0)
        },
        BLIND_EPISODES,
    ));
    for lambda in [0.0f32, 0.1, 0.5, 2.0, 5.0] {
        rows.push(trained(
            2,
            &format!("pfp_lambda_{lambda}"),
            &format!("PFP, λ_priv = {lambda}"),
            Recipe {
                lambda,
                ..recipe(Arch::Pfp, 0)
            },
            EPISODES,
        ));
    }
    // ACT last: its training is the study's longest, and it may run in a study of its own
    // (`--only act_s0,act_s0_dagger`) beside this one.
    for (dagger, id, label) in [
        (false, "act_s0", "ACT, w/o DAgger, seed 0"),
        (true, "act_s0_dagger", "ACT, w/ DAgger"),
    ] {
        rows.push(Row {
            id: id.into(),
            table: 1,
            label: label.into(),
            source: Source::Act { dagger },
            episodes: EPISODES,
        });
    }
    rows
}
