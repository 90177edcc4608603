//! A reset leaves nothing of the episode before it: the same seed gives the same episode in a
//! fresh environment and in one that has just held a cube.
#![allow(clippy::unwrap_used)]

use crate::common;

use pfp_api::Action;
use pfp_sim::{Oracle, OraclePhase};

fn trajectory(env: &mut pfp_sim::Env, seed: u64) -> Vec<[f64; 3]> {
    env.reset(seed, "target").unwrap();
    let mut cube = Vec::new();
    for k in 0..30 {
        let a = Action {
            arm_delta_rad: [0.01 * (k % 3) as f32, -0.02, 0.01, 0.0, 0.0],
            close_gripper: k > 20,
        };
        env.step(a);
        cube.push(env.cube_pos());
    }
    cube
}

#[test]
fn a_reset_after_a_held_cube_gives_the_fresh_episode() {
    let mut fresh = common::env();
    let want = trajectory(&mut fresh, 44);
    let mut used = common::env();
    used.reset(43, "target").unwrap();
    // Run the oracle until it holds the cube, and stop there (the episode ends holding it).
    for _ in 0..300 {
        let (a, _, phase) = Oracle.act(&used);
        let status = used.step(a);
        if status.held && phase == OraclePhase::Transport {
            break;
        }
    }
    assert!(used.status().held, "the oracle should hold the cube");
    let got = trajectory(&mut used, 44);
    for (k, (g, w)) in got.iter().zip(&want).enumerate() {
        assert_eq!(g, w, "step {k}: cube {g:?}, fresh {w:?}");
    }
}
