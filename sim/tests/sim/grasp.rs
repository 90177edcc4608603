//! The physical grasp rule: only a cube between the jaws is held, it keeps the pose it had
//! when the jaws closed, and the blind probe fails where the oracle succeeds.

use crate::common;

use pfp_sim::{Env, EpisodeStatus, NominalProbe, Oracle, OraclePhase, reach};

/// Steps `env` toward `desired` with the gripper command `close` for `steps` control steps.
fn hold_course(env: &mut Env, desired: [f64; 3], close: bool, steps: usize) -> EpisodeStatus {
    let mut status = env.status();
    for _ in 0..steps {
        status = env.step(reach(env, desired, close));
    }
    status
}

/// Follows the oracle until it is about to close on the cube.
fn oracle_until_grasp(env: &mut Env) {
    for _ in 0..env.task().max_steps {
        let (a, _, phase) = Oracle.act(env);
        if phase == OraclePhase::Grasp {
            return;
        }
        env.step(a);
    }
    panic!("the oracle never reached its grasp");
}

#[test]
fn a_grasp_closed_beside_the_cube_picks_nothing_up() {
    let mut env = common::env();
    env.reset(11, "train").expect("reset");
    oracle_until_grasp(&mut env);
    // The same height, 25 mm beside the cube: shift the jaws sideways, then close and lift.
    let g = env.grasp_point();
    let beside = [g[0], g[1] + 0.025, g[2]];
    hold_course(&mut env, [beside[0], beside[1], g[2] + 0.04], false, 15);
    hold_course(&mut env, beside, false, 20);
    assert!(
        !env.cube_between_jaws(),
        "the cube is outside the closing volume: {:?}",
        env.cube_in_jaws()
    );
    let status = hold_course(&mut env, beside, true, 15);
    assert!(!status.held, "a grasp beside the cube holds nothing");
    let lifted = hold_course(&mut env, [beside[0], beside[1], beside[2] + 0.08], true, 30);
    assert!(!lifted.held);
    let rest = env.cube_half() + 0.005;
    assert!(
        env.cube_pos()[2] < rest,
        "the cube stays on the table: {:?}",
        env.cube_pos()
    );
}

#[test]
fn a_cube_between_the_jaws_is_held_through_lift_and_transport_at_its_offset() {
    let mut env = common::env();
    env.reset(12, "train").expect("reset");
    let start = env.cube_pos();
    let mut status = env.status();
    // Close, until the grasp holds: the cube's pose in the jaws just before it does.
    let mut before = None;
    for _ in 0..env.task().max_steps {
        let in_jaws = env.cube_in_jaws();
        status = env.step(Oracle.act(&env).0);
        if status.held {
            before = Some(in_jaws);
            break;
        }
    }
    let before = before.expect("the oracle's grasp holds");
    // The grasp keeps the cube where it was between the jaws: no re-centring.
    let after = env.cube_in_jaws();
    let moved: f64 = (0..3)
        .map(|i| (after[i] - before[i]).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(moved < 0.003, "{before:?} -> {after:?}");
    let (mut top, mut travelled) = (0.0f64, 0.0f64);
    while !status.done {
        let (a, _, phase) = Oracle.act(&env);
        if phase == OraclePhase::Release {
            break;
        }
        status = env.step(a);
        assert!(status.held, "held from the grasp to the release");
        let c = env.cube_pos();
        top = top.max(c[2] - start[2]);
        travelled = travelled.max(((c[0] - start[0]).powi(2) + (c[1] - start[1]).powi(2)).sqrt());
        let now = env.cube_in_jaws();
        let drift: f64 = (0..3)
            .map(|i| (now[i] - after[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(
            drift < 0.003,
            "the held cube keeps its offset: {after:?} -> {now:?}"
        );
    }
    assert!(top > 0.05, "lifted {top}");
    assert!(travelled > 0.1, "carried {travelled}");
    // Opening releases it, and the oracle finishes the placement.
    while !status.done {
        status = env.step(Oracle.act(&env).0);
    }
    assert!(status.success && !status.held);
}

#[test]
fn the_blind_probe_fails_off_nominal_where_the_oracle_succeeds() {
    let mut env = common::env();
    let nominal = env.task().cube_nominal_xy_m;
    let seeds: Vec<u64> = (0..200)
        .filter(|&seed| {
            env.reset(seed, "train").expect("reset");
            let c = env.cube_pos();
            ((c[0] - nominal[0]).powi(2) + (c[1] - nominal[1]).powi(2)).sqrt() > 0.03
        })
        .take(4)
        .collect();
    assert_eq!(seeds.len(), 4);
    for &seed in &seeds {
        let mut status = env.reset(seed, "train").expect("reset");
        while !status.done {
            status = env.step(NominalProbe.act(&env).0);
        }
        assert!(!status.success, "seed {seed}: the blind probe fails");
        let mut status = env.reset(seed, "train").expect("reset");
        while !status.done {
            status = env.step(Oracle.act(&env).0);
        }
        assert!(status.success, "seed {seed}: the oracle succeeds");
    }
}

#[test]
fn the_open_jaws_clear_the_widest_cube_and_close_past_it() {
    let mut env = common::env();
    for domain in ["train", "target"] {
        env.reset(0, domain).expect("reset");
        let open = env.jaw_opening_m();
        eprintln!("{domain}: open gap {:.1} mm", open * 1e3);
        // The widest cube (36 mm) turned by 45° is 51 mm across.
        assert!(open > 0.036 * std::f64::consts::SQRT_2, "{open}");
        let [lateral, along] = env.jaw_overlap_m();
        assert!(lateral[1] - lateral[0] > 0.01, "{lateral:?}");
        assert!(along[1] > along[0], "{along:?}");
    }
    // Closed on nothing, the pads meet: the gap closes below any cube's width.
    for _ in 0..20 {
        env.step(pfp_api::Action {
            close_gripper: true,
            ..Default::default()
        });
    }
    eprintln!(
        "closed gap {:.1} mm, overlap {:?}",
        env.jaw_opening_m() * 1e3,
        env.jaw_overlap_m()
    );
    assert!(env.jaw_opening_m() < 0.02);
}
