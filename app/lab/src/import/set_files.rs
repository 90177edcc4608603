//! Which camera of a recorded set to read, and where its import is cached.

use std::hash::{Hash as _, Hasher as _};
use std::path::{Path, PathBuf};

use anyhow::Context as _;
use pfp_lerobot::DatasetSummary;

use super::IMPORT_VERSION;

/// The camera to read: the one asked for, else the set's only one.
pub(super) fn pick_camera(
    summary: &DatasetSummary,
    asked: Option<&str>,
) -> anyhow::Result<(String, u32, u32)> {
    let cameras: Vec<_> = summary
        .features
        .iter()
        .filter(|f| f.dtype == "video")
        .collect();
    let names: Vec<&str> = cameras.iter().map(|f| f.key.as_str()).collect();
    let chosen = match asked {
        Some(a) => cameras
            .iter()
            .find(|f| f.key == a || f.key.strip_prefix("observation.images.") == Some(a))
            .with_context(|| format!("the data set has no camera `{a}` (it has {names:?})"))?,
        None => match cameras[..] {
            [only] => only,
            [] => anyhow::bail!("the data set has no camera video: a policy needs images"),
            _ => anyhow::bail!(
                "the data set has several cameras {names:?}: choose one with --camera"
            ),
        },
    };
    let [h, w, 3] = chosen.shape[..] else {
        anyhow::bail!(
            "`{}` is not [height, width, 3] (shape {:?})",
            chosen.key,
            chosen.shape
        );
    };
    Ok((chosen.key.clone(), w as u32, h as u32))
}

/// The cache folder for `set` under `cache_root`, named after the set and a fingerprint of its
/// metadata (info, episode table) and of the options.
pub(super) fn cache_dir(set: &Path, cache_root: &Path, key: &str) -> anyhow::Result<PathBuf> {
    let mut h = std::hash::DefaultHasher::new();
    IMPORT_VERSION.hash(&mut h);
    key.hash(&mut h);
    let meta = set.join("meta");
    let mut files = vec![meta.join("info.json")];
    files.extend(pfp_lerobot::episode_table_files(set));
    for f in files {
        std::fs::read(&f)
            .with_context(|| format!("reading {}", f.display()))?
            .hash(&mut h);
    }
    let name: String = set
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or("set")
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    Ok(cache_root.join(format!("{name}-{:016x}", h.finish())))
}
