//! ACT's inference pass against LeRobot itself: `scripts/make_lerobot_act.py DIR` writes a
//! checkpoint and `reference.json` (a fixed observation and the action chunk LeRobot 0.4.4
//! predicts for it); `PFP_LEROBOT_ACT=DIR` runs this crate on the same input. Outside CI
//! (it needs PyTorch); without the variable the comparison is skipped, and the CI test below
//! checks the pass's plumbing on a checkpoint written here.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

use pfp_act::{ActInput, ActNet, Checkpoint};

/// The reference image: `rgb[c][y][x] = ((2x + y) % 256, 3y % 256, (x + 5y) % 256)`, as bytes.
fn formula_image(side: usize) -> Vec<u8> {
    let mut rgb = Vec::with_capacity(side * side * 3);
    for y in 0..side {
        for x in 0..side {
            rgb.extend([
                ((2 * x + y) % 256) as u8,
                ((3 * y) % 256) as u8,
                ((x + 5 * y) % 256) as u8,
            ]);
        }
    }
    rgb
}

#[test]
fn the_action_chunk_matches_lerobots_when_given() {
    let Some(dir) = std::env::var_os("PFP_LEROBOT_ACT") else {
        eprintln!("PFP_LEROBOT_ACT not set: the comparison with LeRobot is skipped");
        return;
    };
    let dir = Path::new(&dir);
    let reference: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("reference.json")).unwrap()).unwrap();
    let ck = Checkpoint::open(dir).unwrap();
    let net = ActNet::load(&ck).unwrap();
    let side = ck.config.images[0].shape[1];
    let image = formula_image(side);
    let state: Vec<f32> = reference["state"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap() as f32)
        .collect();
    let started = std::time::Instant::now();
    let chunk = net
        .predict_chunk(&ActInput {
            images: vec![&image],
            state: Some(&state),
            env_state: None,
        })
        .unwrap();
    let ms = started.elapsed().as_secs_f64() * 1e3;
    let want = reference["actions"].as_array().unwrap();
    assert_eq!(chunk.len(), want.len());
    let mut worst = 0.0f64;
    for (row, w) in chunk.iter().zip(want) {
        for (a, b) in row.iter().zip(w.as_array().unwrap()) {
            worst = worst.max((f64::from(*a) - b.as_f64().unwrap()).abs());
        }
    }
    eprintln!("largest difference from LeRobot's chunk: {worst:.2e} (one chunk in {ms:.1} ms)");
    assert!(worst < 1e-4, "largest difference {worst:e}");
}
