//! A one-entry feature (the deployment loop's `intervention`) is stored as LeRobot stores shape
//! [1]: a plain float32 column, which LeRobot's loader casts to a scalar (it refuses a list of
//! one). It reads back as one-entry rows and survives the data-set tools.
#![allow(clippy::unwrap_used)]

use std::sync::Arc;

use pfp_lerobot::{CameraFeature, DatasetSpec, FrameData, Recorder, VectorFeature};

fn record(root: &std::path::Path, episodes: usize) {
    let mut spec = DatasetSpec::so101(30, vec![CameraFeature::new("front", 32, 24)]);
    spec.vectors
        .push(VectorFeature::new("intervention", &["intervention"]));
    let mut rec = Recorder::open(root, spec, false).unwrap();
    for e in 0..episodes {
        let mut ep = rec.start_episode("pick").unwrap();
        for t in 0..10 {
            let flag = [if (t + e) % 3 == 0 { 1.0f32 } else { 0.0 }];
            let images = [Arc::new(vec![100u8; 32 * 24 * 3])];
            ep.push(FrameData {
                vectors: &[&[0.5; 6], &[t as f32; 6], &flag],
                images: &images,
                capture_time_s: t as f64 / 30.0,
            })
            .unwrap();
        }
        rec.finish_episode(ep).unwrap();
    }
}

fn flags(root: &std::path::Path) -> Vec<Vec<f32>> {
    pfp_lerobot::read_all_episode_vectors(root, &["intervention"])
        .unwrap()
        .into_iter()
        .map(|(_, v)| v[0].frames.iter().map(|f| f[0]).collect())
        .collect()
}

#[test]
fn a_one_entry_feature_is_a_plain_column_that_reads_back_and_survives_the_tools() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("ds");
    record(&root, 3);
    let data = root.join("data/chunk-000/file-000.parquet");
    let file = std::fs::File::open(&data).unwrap();
    let reader =
        parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file).unwrap();
    let field = reader
        .schema()
        .field_with_name("intervention")
        .unwrap()
        .clone();
    assert_eq!(field.data_type(), &arrow_schema::DataType::Float32);
    let recorded = flags(&root);
    assert_eq!(recorded.len(), 3);
    assert_eq!(recorded[0][..4], [1.0, 0.0, 0.0, 1.0]);
    // Split, merge back and recompute: the column and its values stay.
    let (a, b, merged) = (
        dir.path().join("a"),
        dir.path().join("b"),
        dir.path().join("m"),
    );
    pfp_lerobot::split_episodes(&root, &[0], &a, &b).unwrap();
    pfp_lerobot::merge_sets(&[a, b], &merged).unwrap();
    pfp_lerobot::recompute_stats(&merged).unwrap();
    assert_eq!(flags(&merged), recorded);
    let stats: serde_json::Value =
        serde_json::from_slice(&std::fs::read(merged.join("meta/stats.json")).unwrap()).unwrap();
    let mean = stats["intervention"]["mean"][0].as_f64().unwrap();
    assert!((mean - 10.0 / 30.0).abs() < 1e-6, "{mean}");
}
