//! The normalisation statistics LeRobot 0.4 keeps in the processor files.

use std::collections::BTreeMap;
use std::path::Path;

use crate::config::ActConfig;
use crate::error::{ActError, invalid, json, read};

/// A feature's statistics, each a flat list (per entry for vectors, per channel for images).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FeatureStats {
    pub stats: BTreeMap<String, Vec<f32>>,
}

/// The statistics of one processor step, by feature key.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Normalizer {
    pub features: BTreeMap<String, FeatureStats>,
    /// Added to the denominator (LeRobot's `eps`).
    pub eps: f64,
}

impl Normalizer {
    /// Reads the step `registry_name` of the processor `file` (in `dir`) and its state file.
    pub fn load(dir: &Path, file: &str, registry_name: &str) -> Result<Self, ActError> {
        let path = dir.join(file);
        let processor = json(&path)?;
        let step = processor["steps"]
            .as_array()
            .and_then(|steps| steps.iter().find(|s| s["registry_name"] == registry_name))
            .ok_or_else(|| invalid(&path, format!("no `{registry_name}` step")))?;
        let eps = step["config"]["eps"].as_f64().unwrap_or(1e-8);
        let state = step["state_file"].as_str().ok_or_else(|| {
            invalid(
                &path,
                format!("the `{registry_name}` step has no state file"),
            )
        })?;
        let state_path = dir.join(state);
        let bytes = read(&state_path)?;
        let tensors =
            safetensors::SafeTensors::deserialize(&bytes).map_err(|e| ActError::Safetensors {
                path: state_path.clone(),
                message: e.to_string(),
            })?;
        let mut features: BTreeMap<String, FeatureStats> = BTreeMap::new();
        for (name, view) in tensors.tensors() {
            // `<feature>.<stat>`; feature keys hold dots themselves.
            let Some((feature, stat)) = name.rsplit_once('.') else {
                return Err(invalid(
                    &state_path,
                    format!("tensor `{name}` is not `<feature>.<stat>`"),
                ));
            };
            if view.dtype() != safetensors::Dtype::F32 {
                return Err(invalid(&state_path, format!("`{name}` is not float32")));
            }
            let values = view
                .data()
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect();
            features
                .entry(feature.to_string())
                .or_default()
                .stats
                .insert(stat.to_string(), values);
        }
        Ok(Self { features, eps })
    }

    /// Checks that every feature of `config` this step normalises (the inputs before the
    /// model, or the action after it) has the statistics its mode needs, one value per entry
    /// or channel.
    pub fn check(
        &self,
        path: &Path,
        config: &ActConfig,
        action_only: bool,
    ) -> Result<(), ActError> {
        for f in config.features() {
            if action_only != (f.kind == crate::config::FeatureKind::Action) {
                continue;
            }
            let mode = config.norm(f.kind);
            for stat in mode.stats() {
                let values = self.features.get(&f.key).and_then(|s| s.stats.get(*stat));
                let Some(values) = values else {
                    return Err(ActError::MissingStats {
                        path: path.to_path_buf(),
                        feature: f.key.clone(),
                        stat: (*stat).to_string(),
                        mode: mode.to_string(),
                    });
                };
                if values.len() != f.channels() {
                    return Err(invalid(
                        path,
                        format!(
                            "`{}.{stat}` has {} values, the feature {}",
                            f.key,
                            values.len(),
                            f.channels()
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}
