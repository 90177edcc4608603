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
