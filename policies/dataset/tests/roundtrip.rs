#![allow(clippy::unwrap_used)]

use pfp_dataset::{Dataset, DatasetError, Episode, Step, next_episode_index};

fn step(k: u8) -> Step {
    Step {
        image: vec![k; 96 * 96 * 3],
        proprio: [f32::from(k); 11],
        action: [f32::from(k) * 0.01; 6],
        state: [f32::from(k) * 0.1; 15],
    }
}

#[test]
fn episodes_round_trip_and_append() {
    let dir = tempfile::tempdir().unwrap();
    let mut a = Episode::default();
    for k in 0..3 {
        a.push(step(k)).unwrap();
    }
    a.write(dir.path(), 0, true, false, 42, "train").unwrap();
    let mut b = Episode::default();
    b.push(step(9)).unwrap();
    b.write(dir.path(), 1, false, true, 43, "target").unwrap();
    // An unfinished episode (its temporary file) is not part of the data set.
    std::fs::write(dir.path().join("episode_000002.pfpep.tmp"), b"partial").unwrap();
    assert_eq!(next_episode_index(dir.path()).unwrap(), 2);

    let ds = Dataset::open(&[dir.path().to_path_buf()]).unwrap();
    assert_eq!(ds.len(), 4);
    assert_eq!(ds.episodes().len(), 2);
    let h = &ds.episodes()[1].header;
    assert_eq!(
        (h.steps, h.success, h.dagger, h.seed, h.domain.as_str()),
        (1, false, true, 43, "target")
    );
    assert_eq!(ds.proprio(2), &[2.0; 11]);
    assert_eq!(ds.action(3), &[9.0f32 * 0.01; 6]);
    assert!((ds.state(1)[14] - 0.1).abs() < 1e-7);
    let mut img = vec![0; 96 * 96 * 3];
    ds.read_image(3, &mut img).unwrap();
    assert!(img.iter().all(|&v| v == 9));
    ds.read_image(1, &mut img).unwrap();
    assert!(img.iter().all(|&v| v == 1));
}

#[test]
fn damaged_files_and_empty_folders_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let err = Dataset::open(&[dir.path().to_path_buf()]).unwrap_err();
    assert!(matches!(err, DatasetError::Empty { .. }), "{err}");
    let mut a = Episode::default();
    a.push(step(1)).unwrap();
    let path = a.write(dir.path(), 0, true, false, 1, "train").unwrap();
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() - 10]).unwrap();
    let err = Dataset::open(&[dir.path().to_path_buf()]).unwrap_err();
    assert!(err.to_string().contains("truncated"), "{err}");
    assert!(
        Episode::default()
            .push(Step {
                image: vec![0; 5],
                ..step(0)
            })
            .is_err()
    );
}

#[test]
fn goals_round_trip_beside_episodes_without_them() {
    let dir = tempfile::tempdir().unwrap();
    let mut with = Episode::default();
    for k in 0..3 {
        with.push(step(k)).unwrap();
        with.goals.push([f32::from(k) * 0.2; 5]);
    }
    with.write(dir.path(), 0, true, false, 1, "train").unwrap();
    let mut without = Episode::default();
    without.push(step(5)).unwrap();
    without
        .write(dir.path(), 1, true, false, 2, "train")
        .unwrap();
    let ds = Dataset::open(&[dir.path().to_path_buf()]).unwrap();
    assert!(ds.episodes()[0].header.goals && !ds.episodes()[1].header.goals);
    assert_eq!(ds.goal(2), Some(&[0.4f32; 5][..]));
    assert_eq!(ds.goal(3), None);
    // The rest of the file reads as before.
    assert_eq!(ds.proprio(2), &[2.0; 11]);
    assert!((ds.state(2)[0] - 0.2).abs() < 1e-7);

    let mut short = Episode::default();
    short.push(step(1)).unwrap();
    short.push(step(2)).unwrap();
    short.goals.push([0.0; 5]);
    let err = short
        .write(dir.path(), 2, true, false, 3, "train")
        .unwrap_err();
    assert!(
        matches!(err, DatasetError::GoalCount { steps: 2, goals: 1 }),
        "{err}"
    );
}

#[test]
fn recorded_episodes_keep_targets_and_read_without_labels() {
    let dir = tempfile::tempdir().unwrap();
    let mut rec = Episode {
        unlabelled: true,
        ..Episode::default()
    };
    for k in 0..2 {
        rec.push(step(k)).unwrap();
        rec.goals.push([0.1; 5]);
        rec.targets.push([f32::from(k) * 0.3; 6]);
    }
    rec.write(dir.path(), 0, false, false, 0, "desk").unwrap();
    let mut sim = Episode::default();
    sim.push(step(4)).unwrap();
    sim.write(dir.path(), 1, true, false, 5, "train").unwrap();
    let ds = Dataset::open(&[dir.path().to_path_buf()]).unwrap();
    let h = &ds.episodes()[0].header;
    assert!(h.unlabelled && h.targets && h.goals);
    assert!(!ds.labelled(0) && !ds.labelled(1) && ds.labelled(2));
    assert!(
        ds.state(1).iter().all(|v| v.is_nan()),
        "no label is made up"
    );
    assert_eq!(ds.target(1), Some(&[0.3f32; 6][..]));
    assert_eq!(ds.target(2), None);
    assert_eq!(ds.goal(1), Some(&[0.1f32; 5][..]));
    assert_eq!(ds.proprio(1), &[1.0; 11]);
    assert!((ds.state(2)[0] - 0.4).abs() < 1e-7);
    let mut img = vec![0; 96 * 96 * 3];
    ds.read_image(2, &mut img).unwrap();
    assert!(img.iter().all(|&v| v == 4));
}
