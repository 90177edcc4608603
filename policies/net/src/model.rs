//! A trained network with its normalisation, stored as a safetensors file.
//!
//! Tensors: `<layer>.weight` (convolutions `[out, ky, kx, in]`, linear layers `[out, in]`,
//! the `fc` input ordered `(h, w, c)`) and `<layer>.bias`, all F32, for the layers the
//! architecture has. Metadata: `format` (`pfp-net/1`), `arch` (`pfp`, `bypass` or `concat`; a
//! file without it is `pfp`), `normalizer` (JSON of [`Normalizer`]) and `info` (free JSON text
//! about how the model was made).

use std::collections::HashMap;
use std::path::Path;

use safetensors::{Dtype, SafeTensors, tensor::TensorView};

use crate::error::NetError;
use crate::norm::Normalizer;
use crate::params::Params;
use crate::spec::Arch;

pub const FORMAT: &str = "pfp-net/1";

/// Parameters plus normalisation: everything inference needs.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    pub params: Params,
    pub norm: Normalizer,
    /// Free-form provenance (JSON text), carried into exported files.
    pub info: String,
}

fn f32_bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

impl Model {
    /// Serialises to safetensors bytes.
    pub fn arch(&self) -> Arch {
        self.params.arch
    }

    pub fn to_bytes(&self) -> Vec<u8> {
        let arch = self.params.arch;
        let mut buffers = Vec::with_capacity(24);
        for (l, spec) in arch.layers().iter().enumerate() {
            if !arch.has_layer(l) {
                continue;
            }
            buffers.push((
                format!("{}.weight", spec.name),
                arch.weight_shape(l),
                f32_bytes(self.params.weight(l)),
            ));
            buffers.push((
                format!("{}.bias", spec.name),
                vec![spec.out],
                f32_bytes(self.params.bias(l)),
            ));
        }
        let views = buffers.iter().filter_map(|(name, shape, bytes)| {
            TensorView::new(Dtype::F32, shape.clone(), bytes)
                .ok()
                .map(|v| (name.clone(), v))
        });
        let mut meta = HashMap::new();
        meta.insert("format".to_string(), FORMAT.to_string());
        meta.insert("arch".to_string(), arch.name().to_string());
        meta.insert(
            "normalizer".to_string(),
            serde_json::to_string(&self.norm).unwrap_or_default(),
        );
        meta.insert("info".to_string(), self.info.clone());
        // Serialisation of well-formed F32 views into memory cannot fail.
        safetensors::serialize(views, Some(meta)).unwrap_or_default()
    }

    /// Writes the file atomically (a temporary file renamed into place).
    pub fn save(&self, path: &Path) -> Result<(), NetError> {
        let write_err = |source| NetError::Write {
            path: path.to_path_buf(),
            source,
        };
        let tmp = path.with_extension("safetensors.tmp");
        std::fs::write(&tmp, self.to_bytes()).map_err(write_err)?;
        std::fs::rename(&tmp, path).map_err(write_err)
    }

    pub fn load(path: &Path) -> Result<Self, NetError> {
        let bytes = std::fs::read(path).map_err(|source| NetError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_bytes(&bytes, path)
    }

    /// Parses safetensors bytes; `path` only names the file in errors.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Self, NetError> {
        let format = |reason: String| NetError::Format {
            path: path.to_path_buf(),
            reason,
        };
        let (_, meta) = SafeTensors::read_metadata(bytes).map_err(|e| format(e.to_string()))?;
        let meta = meta.metadata().clone().unwrap_or_default();
        if meta.get("format").map(String::as_str) != Some(FORMAT) {
            return Err(format(format!("metadata `format` is not `{FORMAT}`")));
        }
        let norm: Normalizer = serde_json::from_str(
            meta.get("normalizer")
                .ok_or_else(|| format("no `normalizer` metadata".into()))?,
        )
        .map_err(|e| format(format!("bad `normalizer` metadata: {e}")))?;
        let arch = match meta.get("arch") {
            None => Arch::Pfp,
            Some(name) => Arch::parse(name).ok_or_else(|| {
                format(format!(
                    "unknown architecture `{name}` (known: pfp, bypass, concat)"
                ))
            })?,
        };
        let tensors = SafeTensors::deserialize(bytes).map_err(|e| format(e.to_string()))?;
        let mut params = Params::zeros(arch);
        for (l, spec) in arch.layers().iter().enumerate() {
            if !arch.has_layer(l) {
                let name = format!("{}.weight", spec.name);
                if tensors.tensor(&name).is_ok() {
                    return Err(format(format!(
                        "tensor `{name}` does not belong to a `{arch}` network"
                    )));
                }
                continue;
            }
            let off = arch.layer_offset(l);
            for (suffix, shape, start, len) in [
                ("weight", arch.weight_shape(l), off, spec.weights()),
                ("bias", vec![spec.out], off + spec.weights(), spec.out),
            ] {
                let name = format!("{}.{suffix}", spec.name);
                let t = tensors
                    .tensor(&name)
                    .map_err(|_| format(format!("tensor `{name}` is missing")))?;
                if t.dtype() != Dtype::F32 {
                    return Err(format(format!("tensor `{name}` is not F32")));
                }
                if t.shape() != shape.as_slice() {
                    return Err(NetError::Shape {
                        path: path.to_path_buf(),
                        name,
                        found: t.shape().to_vec(),
                        expected: shape,
                    });
                }
                let dst = &mut params.data[start..start + len];
                for (d, c) in dst.iter_mut().zip(t.data().chunks_exact(4)) {
                    *d = f32::from_le_bytes([c[0], c[1], c[2], c[3]]);
                }
                if !dst.iter().all(|v| v.is_finite()) {
                    return Err(NetError::NonFinite {
                        path: path.to_path_buf(),
                        name,
                    });
                }
            }
        }
        Ok(Self {
            params,
            norm,
            info: meta.get("info").cloned().unwrap_or_default(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_through_bytes_and_rejects_damage() {
        let m = Model {
            params: Params::init(Arch::Pfp, 3),
            norm: Normalizer::identity(),
            info: "{\"note\":\"test\"}".into(),
        };
        let bytes = m.to_bytes();
        let back = Model::from_bytes(&bytes, Path::new("m.safetensors")).expect("loads");
        assert_eq!(back, m);
        for arch in [Arch::Bypass, Arch::Concat] {
            let other = Model {
                params: Params::init(arch, 4),
                ..m.clone()
            };
            let back = Model::from_bytes(&other.to_bytes(), Path::new("m.safetensors"));
            assert_eq!(back.expect("loads").arch(), arch);
        }
        let err = Model::from_bytes(&bytes[..bytes.len() / 2], Path::new("m.safetensors"));
        assert!(matches!(err, Err(NetError::Format { .. })), "{err:?}");
        let err = Model::from_bytes(b"not a model", Path::new("m.safetensors"));
        assert!(matches!(err, Err(NetError::Format { .. })), "{err:?}");
    }
}
