//! How far a checkpoint folder's chunks are from the oracle's goals on recorded episodes,
//! per position in the chunk, against two policies that ignore the image: holding the
//! current joint positions, and holding the goal the arm held. The last column gives the
//! model another recorded frame's image with the right state: if it is no worse than the
//! model's own column, the model does not use the image.
//!
//! `cargo run -p pfp-act-train --example chunk_error --profile dev -- CHECKPOINT DATA [SAMPLES]`

use std::path::PathBuf;

use pfp_act::{ActInput, ActNet, Checkpoint};
use pfp_act_train::ActData;
use pfp_act_train::data::JOINTS;
use rand::{Rng, SeedableRng};

/// The simulator model's joint ranges.
const RANGES: [[f64; 2]; 6] = pfp_api::MODEL_RANGES_RAD;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (Some(ck), Some(data)) = (args.first(), args.get(1)) else {
        return Err("usage: chunk_error CHECKPOINT DATA [SAMPLES]".into());
    };
    let samples: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(200);
    let ck = Checkpoint::open(std::path::Path::new(ck))?;
    let net = ActNet::load(&ck)?;
    let k = ck.config.chunk_size;
    let state_dim = ck.config.state.as_ref().map_or(JOINTS, |s| s.channels());
    let layout = pfp_act_train::StateLayout::from_dim(state_dim)
        .ok_or_else(|| format!("a state of {state_dim} entries is neither layout"))?;
    let d = ActData::new(
        pfp_dataset::Dataset::open(&[PathBuf::from(data)])?,
        &RANGES,
        layout,
    );
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    // Mean |error| in degrees (arm joints) per chunk position: model, hold state, hold goal.
    let mut err = vec![[0.0f64; 4]; k];
    let mut counts = vec![0usize; k];
    let mut image = vec![0u8; 96 * 96 * 3];
    let mut other = vec![0u8; 96 * 96 * 3];
    for _ in 0..samples {
        let i = rng.random_range(0..d.ds.len());
        d.ds.read_image(i, &mut image)?;
        d.ds.read_image(rng.random_range(0..d.ds.len()), &mut other)?;
        let state = &d.state[i * d.state_dim..(i + 1) * d.state_dim];
        let chunk = net.predict_chunk(&ActInput {
            images: vec![&image],
            state: Some(state),
            env_state: None,
        })?;
        let blind = net.predict_chunk(&ActInput {
            images: vec![&other],
            state: Some(state),
            env_state: None,
        })?;
        let held: Vec<f32> = d.ds.goal(i).map_or_else(
            || state[..5].to_vec(),
            |g| g.iter().map(|v| v.to_degrees()).collect(),
        );
        let (goals, pad) = d.chunk(i, k);
        for t in 0..k {
            if pad[t] {
                continue;
            }
            counts[t] += 1;
            for j in 0..5 {
                let want = f64::from(goals[t * JOINTS + j]);
                err[t][0] += (f64::from(chunk[t][j]) - want).abs() / 5.0;
                err[t][1] += (f64::from(state[j]) - want).abs() / 5.0;
                err[t][2] += (f64::from(held[j]) - want).abs() / 5.0;
                err[t][3] += (f64::from(blind[t][j]) - want).abs() / 5.0;
            }
        }
    }
    println!("chunk step | model (deg) | hold position | hold goal | model, other image");
    for t in 0..k {
        let n = counts[t].max(1) as f64;
        println!(
            "{t:>10} | {:>11.2} | {:>13.2} | {:>9.2} | {:>18.2}",
            err[t][0] / n,
            err[t][1] / n,
            err[t][2] / n,
            err[t][3] / n
        );
    }
    Ok(())
}
