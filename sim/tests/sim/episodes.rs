//! Determinism, success detection and the grasp assist.

use crate::common;

use pfp_api::Action;
use pfp_sim::{Env, EpisodeStatus, Oracle, OraclePhase};

fn run_oracle(env: &mut Env, seed: u64, domain: &str) -> (Vec<EpisodeStatus>, Vec<Vec<u8>>) {
    let mut status = env.reset(seed, domain).expect("reset");
    let mut statuses = vec![status];
    let mut frames = vec![env.observation().expect("render").image];
    while !status.done {
        let (a, _, _) = Oracle.act(env);
        status = env.step(a);
        statuses.push(status);
        if status.steps.is_multiple_of(20) {
            frames.push(env.observation().expect("render").image);
        }
    }
    (statuses, frames)
}

#[test]
fn same_seed_and_domain_give_identical_bytes_and_outcomes() {
    let (mut a, mut b) = (common::env(), common::env());
    let run_a = run_oracle(&mut a, 5, "target");
    let run_b = run_oracle(&mut b, 5, "target");
    assert!(
        run_a == run_b,
        "two environments, same seed: same statuses and frames"
    );
    // Reusing an environment after another episode changes nothing either.
    run_oracle(&mut a, 6, "train");
    assert!(run_oracle(&mut a, 5, "target") == run_a);
    // A different seed is a different episode.
    assert!(run_oracle(&mut b, 7, "target").1[0] != run_a.1[0]);
}

#[test]
fn the_oracle_succeeds_and_success_needs_a_held_placement() {
    let mut env = common::env();
    let (statuses, _) = run_oracle(&mut env, 1, "train");
    let last = statuses.last().expect("steps");
    assert!(last.success && last.done);
    // Success is declared only after the cube has been placed for five consecutive steps.
    let first = statuses.iter().position(|s| s.success).expect("success");
    assert!(
        statuses[first - 4..=first]
            .iter()
            .all(|s| s.placed_steps >= 1 && !s.held)
    );
    assert!(statuses[..first].iter().all(|s| !s.success));
}

#[test]
fn doing_nothing_fails_at_the_step_limit() {
    let mut env = common::env();
    let mut status = env.reset(2, "train").expect("reset");
    while !status.done {
        status = env.step(Action::default());
    }
    assert!(!status.success);
    assert_eq!(status.steps, env.task().max_steps);
}

#[test]
fn dropping_the_cube_off_target_fails() {
    let mut env = common::env();
    let mut status = env.reset(4, "train").expect("reset");
    // Follow the oracle until the cube is lifted, then open the gripper mid-air, far from the target.
    loop {
        let (a, _, phase) = Oracle.act(&env);
        if phase == OraclePhase::Transport {
            break;
        }
        status = env.step(a);
        assert!(!status.done, "the oracle reaches transport");
    }
    assert!(status.held);
    status = env.step(Action {
        close_gripper: false,
        ..Action::default()
    });
    assert!(!status.held, "opening releases the grasp");
    for _ in 0..60 {
        status = env.step(Action::default());
    }
    let c = env.cube_pos();
    let t = env.target_pos();
    assert!(((c[0] - t[0]).powi(2) + (c[1] - t[1]).powi(2)).sqrt() > env.task().place_tolerance_m);
    assert!(!status.success && status.placed_steps == 0);
}

#[test]
fn closing_away_from_the_cube_does_not_grasp() {
    let mut env = common::env();
    env.reset(8, "train").expect("reset");
    // At the home pose the cube is far from the jaws.
    let status = env.step(Action {
        close_gripper: true,
        ..Action::default()
    });
    assert!(!status.held);
    assert!(!env.cube_between_jaws());
}
