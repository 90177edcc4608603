//! The data-set writer and its editing verbs against the real ffmpeg/ffprobe and, where the
//! set-up installed it, pyarrow as an independent reader: one test binary for the crate.

mod recorder;
mod scalar_feature;
mod trim;
