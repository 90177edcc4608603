//! How much of ACT's goals the robot state alone tells, without the image: least-squares
//! fits of the goal at chunk steps 0, 10 and 19 (arm joints, degrees) on two states, fitted on
//! four episodes of five and scored on the fifth. `six joints` is the state ACT sees (the six
//! joint positions, LeRobot's layout); `proprio` is the PFP family's 11-D proprioception (the
//! same with the arm's joint velocities). Both get the sines and cosines of the arm's angles
//! too, for gravity's pull. Beside them: holding the joint positions, holding the goal the
//! arm held, and a fit on the six joints plus that held goal (which no camera shows).
//!
//! `cargo run -p pfp-act-train --example state_probe --profile dev -- DATA`

use std::path::PathBuf;

use pfp_act_train::ActData;
use pfp_act_train::data::JOINTS;

/// The simulator model's joint ranges.
const RANGES: [[f64; 2]; 6] = pfp_api::MODEL_RANGES_RAD;
const ARM: usize = 5;
const STEPS: [usize; 3] = [0, 10, 19];

/// Which features a fit sees.
#[derive(Clone, Copy)]
enum State {
    SixJoints,
    Proprio,
    SixJointsAndHeldGoal,
}

fn features(d: &ActData, i: usize, state: State) -> Vec<f64> {
    let p = d.ds.proprio(i);
    let mut f = vec![1.0];
    for &q in &p[..ARM] {
        let q = f64::from(q);
        f.extend([q.to_degrees(), q.sin(), q.cos()]);
    }
    f.push(f64::from(d.state[i * JOINTS + 5]));
    match state {
        State::SixJoints => {}
        State::Proprio => f.extend(p[ARM..2 * ARM].iter().map(|&v| f64::from(v))),
        State::SixJointsAndHeldGoal => f.extend(held(d, i).iter().copied()),
    }
    f
}

/// The goal the arm held at sample `i` (degrees); the joint positions where not recorded.
fn held(d: &ActData, i: usize) -> Vec<f64> {
    d.ds.goal(i).map_or_else(
        || {
            (0..ARM)
                .map(|j| f64::from(d.state[i * JOINTS + j]))
                .collect()
        },
        |g| {
            g[..ARM]
                .iter()
                .map(|v| f64::from(*v).to_degrees())
                .collect()
        },
    )
}

/// Solves `a x = b` (`a` n×n, row-major) by Gaussian elimination with partial pivoting.
fn solve(mut a: Vec<f64>, mut b: Vec<f64>, n: usize) -> Vec<f64> {
    for c in 0..n {
        let p = (c..n)
            .max_by(|&x, &y| a[x * n + c].abs().total_cmp(&a[y * n + c].abs()))
            .unwrap_or(c);
        for k in 0..n {
            a.swap(c * n + k, p * n + k);
        }
        b.swap(c, p);
        let d = a[c * n + c];
        for r in c + 1..n {
            let m = a[r * n + c] / d;
            for k in c..n {
                a[r * n + k] -= m * a[c * n + k];
            }
            b[r] -= m * b[c];
        }
    }
    let mut x = vec![0.0; n];
    for c in (0..n).rev() {
        let s: f64 = (c + 1..n).map(|k| a[c * n + k] * x[k]).sum();
        x[c] = (b[c] - s) / a[c * n + c];
    }
    x
}

/// The samples whose chunk reaches step `t` inside the episode, split into fit and score.
fn split(d: &ActData, t: usize) -> (Vec<usize>, Vec<usize>) {
    let (mut fit, mut score) = (Vec::new(), Vec::new());
    for (e, ep) in d.ds.episodes().iter().enumerate() {
        for i in ep.first_sample..ep.first_sample + ep.header.steps {
            if i + t < d.episode_end[i] {
                if e % 5 == 4 { &mut score } else { &mut fit }.push(i);
            }
        }
    }
    (fit, score)
}

/// Mean |error| (degrees, over the arm joints) on the scored samples of a fit of the goal at
/// chunk step `t` on `state`.
fn fitted_error(d: &ActData, t: usize, state: State) -> f64 {
    let (fit, score) = split(d, t);
    let n = features(d, 0, state).len();
    let mut xtx = vec![0.0; n * n];
    let mut xty = vec![vec![0.0; n]; ARM];
    for &i in &fit {
        let f = features(d, i, state);
        for r in 0..n {
            for c in 0..n {
                xtx[r * n + c] += f[r] * f[c];
            }
            for j in 0..ARM {
                xty[j][r] += f[r] * f64::from(d.goal[(i + t) * JOINTS + j]);
            }
        }
    }
    // A little ridge keeps the solve well posed where a feature barely varies.
    for r in 0..n {
        xtx[r * n + r] += 1e-6 * fit.len() as f64;
    }
    let w: Vec<Vec<f64>> = (0..ARM)
        .map(|j| solve(xtx.clone(), xty[j].clone(), n))
        .collect();
    let mut sum = 0.0;
    for &i in &score {
        let f = features(d, i, state);
        for (j, wj) in w.iter().enumerate() {
            let y: f64 = f.iter().zip(wj).map(|(a, b)| a * b).sum();
            sum += (y - f64::from(d.goal[(i + t) * JOINTS + j])).abs() / ARM as f64;
        }
    }
    sum / score.len().max(1) as f64
}

/// Mean |error| on the scored samples of holding the joint positions and the held goal.
fn hold_errors(d: &ActData, t: usize) -> (f64, f64) {
    let (_, score) = split(d, t);
    let (mut position, mut goal) = (0.0, 0.0);
    for &i in &score {
        let h = held(d, i);
        for j in 0..ARM {
            let want = f64::from(d.goal[(i + t) * JOINTS + j]);
            position += (f64::from(d.state[i * JOINTS + j]) - want).abs() / ARM as f64;
            goal += (h[j] - want).abs() / ARM as f64;
        }
    }
    let n = score.len().max(1) as f64;
    (position / n, goal / n)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let Some(data) = std::env::args().nth(1) else {
        return Err("usage: state_probe DATA".into());
    };
    let d = ActData::new(
        pfp_dataset::Dataset::open(&[PathBuf::from(data)])?,
        &RANGES,
        pfp_act_train::StateLayout::Joints,
    );
    println!(
        "chunk step | hold position | hold goal | fit: six joints | fit: proprio | fit: six joints + held goal"
    );
    for t in STEPS {
        let (position, goal) = hold_errors(&d, t);
        println!(
            "{t:>10} | {position:>13.2} | {goal:>9.2} | {:>15.2} | {:>12.2} | {:>27.2}",
            fitted_error(&d, t, State::SixJoints),
            fitted_error(&d, t, State::Proprio),
            fitted_error(&d, t, State::SixJointsAndHeldGoal),
        );
    }
    Ok(())
}
