//! Differential inverse kinematics from MuJoCo's Jacobian: move the grasp point to a position
//! with the gripper pointing straight down, wrist roll held near a reference.

use mujoco_rs::prelude::*;
use nalgebra::{SMatrix, SVector, Vector3};

use pfp_api::ARM_JOINTS;

use crate::ids::Ids;

/// The simulator data the solver reads.
type Data = MjData<Box<MjModel>>;

/// Largest grasp-point displacement asked of one IK step, metres.
const MAX_STEP_M: f64 = 0.02;
/// Weight of the pointing-down rows relative to position rows (metres per radian).
const ORIENT_WEIGHT: f64 = 0.08;
/// Weight of the wrist-roll row.
const ROLL_WEIGHT: f64 = 0.02;
/// Damping of the least-squares solve.
const DAMPING: f64 = 0.01;

/// Joint-space step (radians) that moves the grasp point toward `desired` and the approach
/// axis toward world −z, from the current simulator state; `goal` are the current joint targets.
pub(crate) fn ik_delta(
    data: &Data,
    ids: &Ids,
    goal: [f64; ARM_JOINTS],
    desired: [f64; 3],
    roll_ref_rad: f64,
) -> [f64; ARM_JOINTS] {
    let (jm, e) = task_rows(data, ids, desired, roll_ref_rad);
    // Joints at a limit that the solution would push further are locked and the solve repeated,
    // so the other joints do the work (the joint targets are clamped to the ranges anyway).
    let q = ids.arm_qpos.map(|i| data.qpos()[i]);
    let mut locked = [false; ARM_JOINTS];
    let mut dq = solve(&jm, &e, &locked);
    for _ in 0..2 {
        let mut changed = false;
        for j in 0..ARM_JOINTS {
            let [lo, hi] = ids.arm_ctrl_range[j];
            let at_hi = q[j].max(goal[j]) >= hi - LIMIT_MARGIN_RAD && dq[j] > 0.0;
            let at_lo = q[j].min(goal[j]) <= lo + LIMIT_MARGIN_RAD && dq[j] < 0.0;
            if !locked[j] && (at_hi || at_lo) {
                locked[j] = true;
                changed = true;
            }
        }
        if !changed {
            break;
        }
        dq = solve(&jm, &e, &locked);
    }
    dq
}

/// Margin inside a joint range within which a joint counts as at its limit.
const LIMIT_MARGIN_RAD: f64 = 0.02;

type Rows = (SMatrix<f64, 6, ARM_JOINTS>, SVector<f64, 6>);

fn solve(
    jm: &SMatrix<f64, 6, ARM_JOINTS>,
    e: &SVector<f64, 6>,
    locked: &[bool; ARM_JOINTS],
) -> [f64; ARM_JOINTS] {
    let mut jm = *jm;
    for (j, l) in locked.iter().enumerate() {
        if *l {
            jm.column_mut(j).fill(0.0);
        }
    }
    let jt = jm.transpose();
    let lhs = jt * jm + SMatrix::<f64, ARM_JOINTS, ARM_JOINTS>::identity() * DAMPING * DAMPING;
    match lhs.cholesky() {
        Some(ch) => {
            let dq = ch.solve(&(jt * e));
            std::array::from_fn(|i| dq[i])
        }
        // The damped normal matrix is positive definite; keep still if numerics say otherwise.
        None => [0.0; ARM_JOINTS],
    }
}

/// Position, pointing-down and wrist-roll rows with their errors, for the current state.
fn task_rows(d: &Data, ids: &Ids, desired: [f64; 3], roll_ref_rad: f64) -> Rows {
    let g = ids.grasp_point(d);
    let (jacp, jacr) = d.jac(true, true, &g, ids.gripper_body);
    let nv = d.model().ffi().nv as usize;
    let col = |jac: &[f64], row: usize, j: usize| jac[row * nv + ids.arm_dof[j]];

    let mut e_pos = Vector3::from(desired) - Vector3::from(g);
    if e_pos.norm() > MAX_STEP_M {
        e_pos *= MAX_STEP_M / e_pos.norm();
    }
    let a = Vector3::from(ids.approach_axis(d));
    let down = -Vector3::z();
    let e_rot = a.cross(&down);
    // Two directions perpendicular to the approach axis: rotation about the axis is the roll.
    let u1 = if a.x.abs() < 0.9 {
        a.cross(&Vector3::x())
    } else {
        a.cross(&Vector3::y())
    }
    .normalize();
    let u2 = a.cross(&u1);

    let mut jm = SMatrix::<f64, 6, ARM_JOINTS>::zeros();
    let mut e = SVector::<f64, 6>::zeros();
    for j in 0..ARM_JOINTS {
        for r in 0..3 {
            jm[(r, j)] = col(&jacp, r, j);
        }
        let w = Vector3::new(col(&jacr, 0, j), col(&jacr, 1, j), col(&jacr, 2, j));
        jm[(3, j)] = ORIENT_WEIGHT * u1.dot(&w);
        jm[(4, j)] = ORIENT_WEIGHT * u2.dot(&w);
    }
    jm[(5, 4)] = ROLL_WEIGHT;
    e.fixed_rows_mut::<3>(0).copy_from(&e_pos);
    e[3] = ORIENT_WEIGHT * u1.dot(&e_rot);
    e[4] = ORIENT_WEIGHT * u2.dot(&e_rot);
    let roll = d.qpos()[ids.arm_qpos[4]];
    e[5] = ROLL_WEIGHT * (roll_ref_rad - roll);
    (jm, e)
}

/// Grasp-point position of the home pose, metres.
const HOME_M: [f64; 3] = [0.22, 0.0, 0.11];

/// Home pose: the gripper pointing down above the middle of the workspace, found by
/// iterating the IK kinematically from the model's zero pose (deterministic).
pub(crate) fn home_pose(data: &mut Data, ids: &Ids) -> [f64; ARM_JOINTS] {
    let mut q = [0.0; ARM_JOINTS];
    for _ in 0..300 {
        {
            let qpos = data.qpos_mut();
            for i in 0..ARM_JOINTS {
                qpos[ids.arm_qpos[i]] = q[i];
            }
        }
        data.forward();
        // The joint targets are all zero while the home pose is searched.
        let dq = ik_delta(data, ids, [0.0; ARM_JOINTS], HOME_M, 0.0);
        for i in 0..ARM_JOINTS {
            let [lo, hi] = ids.arm_ctrl_range[i];
            q[i] = (q[i] + dq[i]).clamp(lo, hi);
        }
    }
    q
}
