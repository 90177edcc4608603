//! `meta/info.json` and `meta/stats.json`, and the file layout they describe.

use std::path::{Path, PathBuf};

use serde_json::{Value, json};

use crate::error::{IoContext as _, LeRobotError, Result};
use crate::spec::{
    CAPTURE_TIME, CHUNKS_SIZE, CODEBASE_VERSION, CameraFeature, DatasetSpec, FileLimits,
    RESERVED_KEYS, VectorFeature, VideoCodec,
};
use crate::stats::Stats;
use crate::tables::FeatureStats;
use crate::video::{GOP, PIX_FMT};

pub(crate) const DATA_PATH: &str = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet";
pub(crate) const VIDEO_PATH: &str =
    "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4";

/// Chunk and file index of the `n`-th file of a kind.
pub(crate) fn chunk_file(n: u64) -> (u64, u64) {
    (n / CHUNKS_SIZE, n % CHUNKS_SIZE)
}

pub(crate) fn data_path(root: &Path, n: u64) -> PathBuf {
    let (c, f) = chunk_file(n);
    data_file_path(root, c, f)
}

/// The data file of chunk `c`, file `f` (as an episode row names it).
pub(crate) fn data_file_path(root: &Path, c: u64, f: u64) -> PathBuf {
    root.join(format!("data/chunk-{c:03}/file-{f:03}.parquet"))
}

pub(crate) fn video_path(root: &Path, key: &str, n: u64) -> PathBuf {
    let (c, f) = chunk_file(n);
    video_file_path(root, key, c, f)
}

/// Camera `key`'s video file of chunk `c`, file `f`.
pub(crate) fn video_file_path(root: &Path, key: &str, c: u64, f: u64) -> PathBuf {
    root.join(format!("videos/{key}/chunk-{c:03}/file-{f:03}.mp4"))
}

pub(crate) fn episodes_path(root: &Path, n: u64) -> PathBuf {
    let (c, f) = chunk_file(n);
    root.join(format!("meta/episodes/chunk-{c:03}/file-{f:03}.parquet"))
}

/// The per-frame keys every LeRobot data set has, with their dtype.
pub(crate) const INDEX_FEATURES: [(&str, &str); 5] = [
    ("timestamp", "float32"),
    ("frame_index", "int64"),
    ("episode_index", "int64"),
    ("index", "int64"),
    ("task_index", "int64"),
];

/// The `features` object of `info.json` for a spec.
pub(crate) fn features_json(spec: &DatasetSpec) -> Value {
    let mut features = serde_json::Map::new();
    for v in &spec.vectors {
        features.insert(
            v.key.clone(),
            json!({"dtype": "float32", "shape": [v.dim()], "names": v.names}),
        );
    }
    for c in &spec.cameras {
        features.insert(
            c.key.clone(),
            json!({
                "dtype": "video",
                "shape": [c.height, c.width, 3],
                "names": ["height", "width", "channels"],
                "info": {
                    "video.height": c.height,
                    "video.width": c.width,
                    "video.codec": spec.codec.name(),
                    "video.pix_fmt": PIX_FMT,
                    "video.fps": spec.fps,
                    "video.channels": 3,
                    "has_audio": false,
                    "video.g": GOP,
                    "is_depth_map": false
                }
            }),
        );
    }
    features.insert(
        CAPTURE_TIME.into(),
        json!({"dtype": "float32", "shape": [1], "names": null}),
    );
    for (key, dtype) in INDEX_FEATURES {
        features.insert(
            key.into(),
            json!({"dtype": dtype, "shape": [1], "names": null}),
        );
    }
    Value::Object(features)
}

/// A size limit in LeRobot's MB (2^20 bytes): a whole number where it is one.
fn megabytes(bytes: u64) -> Value {
    if bytes.is_multiple_of(1 << 20) {
        json!(bytes >> 20)
    } else {
        json!(bytes as f64 / f64::from(1u32 << 20))
    }
}

/// The size limits an `info.json` records (LeRobot's defaults where it has none).
pub(crate) fn limits_from_info(info: &Value) -> FileLimits {
    let bytes = |key: &str, default: u64| {
        info[key]
            .as_f64()
            .filter(|mb| *mb >= 0.0)
            .map_or(default, |mb| (mb * f64::from(1u32 << 20)).round() as u64)
    };
    let d = FileLimits::default();
    FileLimits {
        data_bytes: bytes("data_files_size_in_mb", d.data_bytes),
        video_bytes: bytes("video_files_size_in_mb", d.video_bytes),
    }
}

/// The whole `info.json`.
pub(crate) fn info_json(spec: &DatasetSpec, episodes: u64, frames: u64, tasks: u64) -> Value {
    json!({
        "codebase_version": CODEBASE_VERSION,
        "robot_type": spec.robot_type,
        "fps": spec.fps,
        "features": features_json(spec),
        "total_episodes": episodes,
        "total_frames": frames,
        "total_tasks": tasks,
        "chunks_size": CHUNKS_SIZE,
        "data_files_size_in_mb": megabytes(spec.limits.data_bytes),
        "video_files_size_in_mb": megabytes(spec.limits.video_bytes),
        "data_path": DATA_PATH,
        "video_path": if spec.cameras.is_empty() { Value::Null } else { VIDEO_PATH.into() },
        "splits": {"train": format!("0:{episodes}")}
    })
}

/// What of an existing `info.json` must match the spec to append to it; `Err` names the
/// first difference.
pub(crate) fn check_compatible(path: &Path, info: &Value, spec: &DatasetSpec) -> Result<()> {
    let mismatch = |what: String| LeRobotError::Mismatch {
        path: path.to_path_buf(),
        what,
    };
    if info["codebase_version"] != CODEBASE_VERSION {
        return Err(LeRobotError::NotADataset {
            path: path.to_path_buf(),
            why: format!("codebase_version is {}", info["codebase_version"]),
        });
    }
    if info["fps"] != spec.fps {
        return Err(mismatch(format!(
            "fps {} instead of {}",
            info["fps"], spec.fps
        )));
    }
    if info["robot_type"] != spec.robot_type.as_str() {
        return Err(mismatch(format!("robot_type {}", info["robot_type"])));
    }
    let want = features_json(spec);
    let (Some(have), Some(want)) = (info["features"].as_object(), want.as_object()) else {
        return Err(mismatch("no features".into()));
    };
    for (key, w) in want {
        let Some(h) = have.get(key) else {
            return Err(mismatch(format!("feature `{key}` missing")));
        };
        for field in ["dtype", "shape"] {
            if h[field] != w[field] {
                return Err(mismatch(format!(
                    "feature `{key}` has {field} {}",
                    h[field]
                )));
            }
        }
        if w["dtype"] == "video" && h["info"]["video.codec"] != w["info"]["video.codec"] {
            return Err(mismatch(format!(
                "feature `{key}` is {} video",
                h["info"]["video.codec"]
            )));
        }
    }
    if let Some(extra) = have.keys().find(|k| !want.contains_key(*k)) {
        return Err(mismatch(format!("extra feature `{extra}`")));
    }
    Ok(())
}

/// The JSON form of one feature's statistics (`[C][1][1]` nesting for images).
pub(crate) fn stats_json(fs: &FeatureStats) -> Value {
    let mut out = serde_json::Map::new();
    for (name, values) in fs.stats.named() {
        let v = if name == "count" {
            json!([fs.stats.count])
        } else if fs.image {
            Value::Array(values.iter().map(|x| json!([[x]])).collect())
        } else {
            json!(values)
        };
        out.insert(name.into(), v);
    }
    Value::Object(out)
}

/// `stats.json` over all episodes (aggregated feature by feature).
pub(crate) fn dataset_stats_json(per_episode: &[&[FeatureStats]]) -> Value {
    let mut out = serde_json::Map::new();
    let Some(first) = per_episode.first() else {
        return Value::Object(out);
    };
    for (i, fs) in first.iter().enumerate() {
        let parts: Vec<Stats> = per_episode
            .iter()
            .filter_map(|e| e.get(i).map(|f| f.stats.clone()))
            .collect();
        if let Some(stats) = Stats::aggregate(&parts) {
            let agg = FeatureStats {
                key: fs.key.clone(),
                image: fs.image,
                stats,
            };
            out.insert(fs.key.clone(), stats_json(&agg));
        }
    }
    Value::Object(out)
}

/// Reads a JSON file.
/// A data set's `meta/info.json`: its path and contents, or a clear error where it has none.
pub(crate) fn read_info(root: &Path) -> Result<(PathBuf, Value)> {
    let path = root.join("meta/info.json");
    if !path.is_file() {
        return Err(LeRobotError::not_a_dataset(
            root,
            "meta/info.json is missing",
        ));
    }
    let info = read_json(&path)?;
    Ok((path, info))
}

pub(crate) fn read_json(path: &Path) -> Result<Value> {
    let text = std::fs::read_to_string(path).at(path)?;
    serde_json::from_str(&text).map_err(|e| LeRobotError::Json {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// The spec a data set was recorded with, from its `info.json`.
pub(crate) fn spec_from_info(path: &Path, info: &serde_json::Value) -> Result<DatasetSpec> {
    let fps = info["fps"]
        .as_u64()
        .and_then(|f| u32::try_from(f).ok())
        .ok_or_else(|| LeRobotError::not_a_dataset(path, "no integer `fps`"))?;
    let features = info["features"]
        .as_object()
        .ok_or_else(|| LeRobotError::not_a_dataset(path, "no `features`"))?;
    let (mut vectors, mut cameras, mut codec) = (Vec::new(), Vec::new(), VideoCodec::default());
    for (key, f) in features {
        if RESERVED_KEYS.contains(&key.as_str()) {
            continue;
        }
        match f["dtype"].as_str() {
            Some("float32") => {
                let names: Vec<&str> = f["names"]
                    .as_array()
                    .map(|n| n.iter().filter_map(|v| v.as_str()).collect())
                    .unwrap_or_default();
                vectors.push(VectorFeature::new(key, &names));
            }
            Some("video") => {
                let shape: Vec<u64> = f["shape"]
                    .as_array()
                    .map(|s| s.iter().filter_map(serde_json::Value::as_u64).collect())
                    .unwrap_or_default();
                let [h, w, _] = shape[..] else {
                    return Err(LeRobotError::not_a_dataset(
                        path,
                        format!("`{key}` has no [h, w, 3] shape"),
                    ));
                };
                cameras.push(CameraFeature {
                    key: key.clone(),
                    width: w as u32,
                    height: h as u32,
                });
                if let Some(c) = f["info"]["video.codec"].as_str() {
                    codec = VideoCodec::parse(c)?;
                }
            }
            _ => {
                return Err(LeRobotError::not_a_dataset(
                    path,
                    format!("feature `{key}` is neither float32 nor video"),
                ));
            }
        }
    }
    Ok(DatasetSpec {
        fps,
        robot_type: info["robot_type"].as_str().unwrap_or("").to_string(),
        vectors,
        cameras,
        codec,
        limits: crate::meta::limits_from_info(info),
    })
}
