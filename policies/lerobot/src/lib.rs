//! LeRobotDataset v3.0 writer, crash-safe episode by episode; reading episodes back, a data
//! set's summary, and crash-safe deletion of episodes.
//!
//! Layout (what LeRobot's own loader opens):
//!
//! ```text
//! meta/info.json                      format, features, totals (written last: the commit point)
//! meta/stats.json                     per-feature statistics over all episodes
//! meta/tasks.parquet                  task text (the pandas index) → task_index
//! meta/episodes/chunk-000/file-000.parquet   one row per episode: length, files, statistics
//! data/chunk-CCC/file-FFF.parquet     the frames of many episodes (snappy)
//! videos/<camera key>/chunk-CCC/file-FFF.mp4   one camera's frames of those episodes
//! .recording/                         the episode in progress (the loader ignores it)
//! ```
//!
//! As LeRobot does, episodes are packed many to a file up to its size limits (100 MB of
//! frames, 200 MB of video; [`FileLimits`]), each episode row naming its files and, for the
//! videos, its time span in them. A file grows by a whole new file renamed over it (see
//! `pack`), so a crash can only lose the episode in progress; sets written one file per
//! episode open, resume and grow the same way.
//!
//! Per frame: every vector feature (`action`, `observation.state`, extras such as a simulator's
//! privileged `observation.environment_state`), LeRobot's `timestamp` (nominal,
//! `frame_index / fps`, the time of the frame in the video), the measured `capture_time_s`, and
//! the indices. Videos go through the `ffmpeg` command line (H.264 by default, AV1 on request),
//! `yuv420p`, a key frame every 2 frames, as LeRobot encodes them.

mod delete;
mod episode;
mod error;
mod merge;
mod meta;
mod pack;
mod read;
mod rebuild;
mod recorder;
mod remove;
mod restats;
mod resume;
mod retask;
mod spec;
mod split;
mod stats;
mod summary;
mod tables;
mod trim;
mod video;

pub use delete::{DeleteReport, delete_episodes};
pub use episode::{EpisodeTiming, EpisodeWriter, FrameData, Pushed};
pub use error::LeRobotError;
pub use merge::{MergeReport, merge_sets};
pub use read::{
    EpisodeActions, EpisodeVector, episode_table_files, read_all_episode_vectors,
    read_episode_actions, read_episode_vectors,
};
pub use recorder::{EpisodeSummary, PARTIAL_DIR, Recorder};
pub use remove::remove_feature;
pub use restats::recompute_stats;
pub use retask::{RetaskReport, TaskChange, modify_tasks};
pub use spec::{
    CAPTURE_TIME, CHUNKS_SIZE, CODEBASE_VERSION, CameraFeature, DatasetSpec, FileLimits,
    SO101_POSITION_NAMES, SimOrigin, VectorFeature, VideoCodec,
};
pub use split::{SplitReport, first_fraction, split_episodes};
pub use stats::Stats;
pub use summary::{DatasetSummary, EpisodeSummaryRow, EpisodeVideo, FeatureSummary, summarize};
pub use trim::{EpisodeTrim, TrimRule, plan_episode, plan_trim, trim_episodes};
pub use video::{count_video_frames, decode_frames, decode_frames_while};
