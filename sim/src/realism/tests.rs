//! Tests of the realism knobs: their defaults, their checks and the distractors' draws.

#![allow(clippy::unwrap_used)]

use super::*;

fn standin() -> Realism {
    Realism {
        noise_std: [2.0, 4.0],
        blur_px: [0.3, 0.6],
        exposure: [0.85, 1.15],
        gamma: [0.85, 1.2],
        white_balance: [0.9, 1.1],
        distortion_k1: [-0.12, -0.04],
        table_texture: true,
        distractors: [2, 4],
        distractor_kinds: Vec::new(),
        arm_tint_rgb: [0.9, 0.6, 0.9],
    }
}

#[test]
fn a_knob_left_out_is_neutral() {
    let r: Realism = toml::from_str("distractors = [2, 4]").unwrap();
    assert_eq!(r.distractors, [2, 4]);
    assert_eq!(
        Realism {
            distractors: [0, 0],
            ..r
        },
        Realism::default()
    );
    assert!(Realism::default().validate().is_ok());
    assert!(toml::from_str::<Realism>("distractor = [2, 4]").is_err());
}

#[test]
fn a_domain_can_leave_distractors_out_without_changing_the_draws() {
    let task = Task::default();
    let some = Realism {
        distractor_kinds: vec![2, 0],
        ..standin()
    };
    for seed in 0..100 {
        let all = sample(&standin(), &task, 0.05, &mut EpisodeRng::new(seed));
        let kinds: Vec<usize> = all.distractors.iter().map(|d| d.kind).collect();
        assert_eq!(kinds, (0..kinds.len()).collect::<Vec<_>>(), "seed {seed}");
        let two = sample(&some, &task, 0.05, &mut EpisodeRng::new(seed));
        assert_eq!(two.distractors.len(), 2, "seed {seed}");
        assert_eq!([two.distractors[0].kind, two.distractors[1].kind], [2, 0]);
        for k in 0..2 {
            assert_eq!(two.distractors[k].xy, all.distractors[k].xy, "seed {seed}");
            assert_eq!(
                two.distractors[k].rgb, all.distractors[k].rgb,
                "seed {seed}"
            );
        }
    }
    for bad in [vec![4], vec![1, 1]] {
        let r = Realism {
            distractor_kinds: bad,
            ..standin()
        };
        assert!(r.validate().unwrap_err().contains("distractor_kinds"));
    }
}

#[test]
fn distractors_keep_clear_of_the_cube_target_and_base() {
    let task = Task::default();
    let half = task.position_range_m + CLEARANCE_M;
    for seed in 0..200 {
        let s = sample(&standin(), &task, 0.05, &mut EpisodeRng::new(seed));
        assert!((2..=4).contains(&s.distractors.len()), "seed {seed}");
        for d in &s.distractors {
            assert!(clear_of(d.xy, task.cube_nominal_xy_m, half), "seed {seed}");
            assert!(
                clear_of(d.xy, task.target_nominal_xy_m, half),
                "seed {seed}"
            );
            assert!(d.xy[0].hypot(d.xy[1]) > BASE_CLEARANCE_M);
        }
        assert!(s.effects.k1 < 0.0 && s.effects.noise_std >= 2.0);
    }
}

#[test]
fn bad_knobs_are_named() {
    let mut r = standin();
    r.distractors = [3, 5];
    assert!(r.validate().unwrap_err().contains("distractors"));
    let mut r = standin();
    r.gamma = [0.0, 1.0];
    assert!(r.validate().unwrap_err().contains("gamma"));
    assert!(standin().validate().is_ok());
}
