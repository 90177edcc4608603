//! Opening data sets (one or several folders) and reading samples.

use std::fs::File;
use std::os::unix::fs::FileExt as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use pfp_api::{PROPRIO_DIM, SCENE_STATE_DIM};

use crate::episode::{ACTION_DIM, EpisodeHeader, GOAL_DIM, HEADER_BYTES, IMAGE_BYTES, TARGET_DIM};
use crate::error::DatasetError;

/// One episode file of an open data set.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeInfo {
    pub path: PathBuf,
    pub header: EpisodeHeader,
    /// Index of its first step among all samples of the data set.
    pub first_sample: usize,
}

/// Where a sample lives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sample {
    pub episode: u32,
    pub step: u32,
}

/// The episodes of one or more folders, with all proprioception, actions and states in
/// memory and images read on demand. The episode files stay open (as many as the process's
/// file limit comfortably allows; the rest are opened per read).
#[derive(Debug, Clone)]
pub struct Dataset {
    episodes: Vec<EpisodeInfo>,
    files: Vec<Option<Arc<File>>>,
    samples: Vec<Sample>,
    proprio: Vec<f32>,
    action: Vec<f32>,
    state: Vec<f32>,
    /// [`GOAL_DIM`] per sample, NaN for episodes recorded without goals.
    goal: Vec<f32>,
    /// [`TARGET_DIM`] per sample, NaN for episodes recorded without targets.
    target: Vec<f32>,
}

/// The episode files in `dir`, sorted by name (temporary files of unfinished episodes are
/// skipped).
pub fn episode_files(dir: &Path) -> Result<Vec<PathBuf>, DatasetError> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(DatasetError::io(dir))? {
        let path = entry.map_err(DatasetError::io(dir))?.path();
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if name.starts_with("episode_") && name.ends_with(".pfpep") {
            files.push(path);
        }
    }
    files.sort();
    Ok(files)
}

/// The index after the highest `episode_NNNNNN.pfpep` in `dir` (0 if none), for appending.
pub fn next_episode_index(dir: &Path) -> Result<usize, DatasetError> {
    Ok(episode_files(dir)?
        .iter()
        .filter_map(|p| {
            let name = p.file_stem()?.to_str()?;
            name.strip_prefix("episode_")?.parse::<usize>().ok()
        })
        .max()
        .map_or(0, |m| m + 1))
}

fn read_f32s(bytes: &[u8]) -> impl Iterator<Item = f32> + '_ {
    bytes
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
}

impl Dataset {
    /// Opens every episode in `dirs`. Fails on a damaged episode file (naming it) or when
    /// there are no episodes at all.
    pub fn open(dirs: &[PathBuf]) -> Result<Self, DatasetError> {
        let keep_open = files_to_keep_open();
        let mut ds = Self {
            episodes: Vec::new(),
            files: Vec::new(),
            samples: Vec::new(),
            proprio: Vec::new(),
            action: Vec::new(),
            state: Vec::new(),
            goal: Vec::new(),
            target: Vec::new(),
        };
        for dir in dirs {
            for path in episode_files(dir)? {
                ds.add_episode(path, keep_open)?;
            }
        }
        if ds.episodes.is_empty() {
            return Err(DatasetError::Empty {
                path: dirs.first().cloned().unwrap_or_default(),
            });
        }
        tracing::debug!(
            episodes = ds.episodes.len(),
            samples = ds.len(),
            "data set opened"
        );
        Ok(ds)
    }

    fn add_episode(&mut self, path: PathBuf, keep_open: usize) -> Result<(), DatasetError> {
        let file = File::open(&path).map_err(DatasetError::io(&path))?;
        let len = file.metadata().map_err(DatasetError::io(&path))?.len();
        let mut head = [0u8; HEADER_BYTES];
        file.read_exact_at(&mut head, 0)
            .map_err(|_| DatasetError::Format {
                path: path.clone(),
                reason: "shorter than its header".into(),
            })?;
        let header = EpisodeHeader::parse(&head, len, &path)?;
        let t = header.steps;
        let mut tail = vec![0u8; t * header.floats_per_step() * 4];
        file.read_exact_at(&mut tail, (HEADER_BYTES + t * IMAGE_BYTES) as u64)
            .map_err(DatasetError::io(&path))?;
        let (p, rest) = tail.split_at(t * PROPRIO_DIM * 4);
        let (a, rest) = rest.split_at(t * ACTION_DIM * 4);
        let (s, rest) = rest.split_at(t * SCENE_STATE_DIM * 4);
        self.proprio.extend(read_f32s(p));
        self.action.extend(read_f32s(a));
        if header.unlabelled {
            self.state
                .extend(std::iter::repeat_n(f32::NAN, t * SCENE_STATE_DIM));
        } else {
            self.state.extend(read_f32s(s));
        }
        let (g, targets) = rest.split_at(if header.goals { t * GOAL_DIM * 4 } else { 0 });
        if header.goals {
            self.goal.extend(read_f32s(g));
        } else {
            self.goal
                .extend(std::iter::repeat_n(f32::NAN, t * GOAL_DIM));
        }
        if header.targets {
            self.target.extend(read_f32s(targets));
        } else {
            self.target
                .extend(std::iter::repeat_n(f32::NAN, t * TARGET_DIM));
        }
        let episode = self.episodes.len() as u32;
        self.files
            .push((self.episodes.len() < keep_open).then(|| Arc::new(file)));
        self.samples
            .extend((0..t as u32).map(|step| Sample { episode, step }));
        self.episodes.push(EpisodeInfo {
            path,
            header,
            first_sample: self.samples.len() - t,
        });
        Ok(())
    }

    /// Number of samples (steps) in all episodes.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    pub fn episodes(&self) -> &[EpisodeInfo] {
        &self.episodes
    }

    pub fn sample(&self, i: usize) -> Sample {
        self.samples[i]
    }

    pub fn proprio(&self, i: usize) -> &[f32] {
        &self.proprio[i * PROPRIO_DIM..(i + 1) * PROPRIO_DIM]
    }

    pub fn action(&self, i: usize) -> &[f32] {
        &self.action[i * ACTION_DIM..(i + 1) * ACTION_DIM]
    }

    /// The arm's joint goals (rad) when sample `i` began, where its episode recorded them.
    pub fn goal(&self, i: usize) -> Option<&[f32]> {
        let g = &self.goal[i * GOAL_DIM..(i + 1) * GOAL_DIM];
        (!g[0].is_nan()).then_some(g)
    }

    /// The six joint targets (rad) commanded after sample `i`, where its episode recorded
    /// them (a LeRobot recording imported for training).
    pub fn target(&self, i: usize) -> Option<&[f32]> {
        let g = &self.target[i * TARGET_DIM..(i + 1) * TARGET_DIM];
        (!g[0].is_nan()).then_some(g)
    }

    /// Sample `i`'s scene-state labels (all NaN where its episode has none: see
    /// [`Dataset::labelled`]).
    pub fn state(&self, i: usize) -> &[f32] {
        &self.state[i * SCENE_STATE_DIM..(i + 1) * SCENE_STATE_DIM]
    }

    /// Sample `i` has scene-state labels (it was made in the simulator).
    pub fn labelled(&self, i: usize) -> bool {
        !self.state[i * SCENE_STATE_DIM].is_nan()
    }

    fn image_offset(s: Sample) -> u64 {
        (HEADER_BYTES + s.step as usize * IMAGE_BYTES) as u64
    }

    /// Reads sample `i`'s image into `out` (27 648 bytes).
    pub fn read_image(&self, i: usize, out: &mut [u8]) -> Result<(), DatasetError> {
        let s = self.samples[i];
        let path = &self.episodes[s.episode as usize].path;
        let out = &mut out[..IMAGE_BYTES];
        let read = match &self.files[s.episode as usize] {
            Some(file) => file.read_exact_at(out, Self::image_offset(s)),
            None => File::open(path).and_then(|f| f.read_exact_at(out, Self::image_offset(s))),
        };
        read.map_err(DatasetError::io(path))
    }

    /// Tells the kernel that sample `i`'s image will be read soon, so that reads from a cold
    /// page cache run ahead of the trainer, many at once. Only a hint: it never fails.
    pub fn will_read(&self, i: usize) {
        let s = self.samples[i];
        if let Some(file) = &self.files[s.episode as usize] {
            let _ = nix::fcntl::posix_fadvise(
                file.as_ref(),
                Self::image_offset(s) as i64,
                IMAGE_BYTES as i64,
                nix::fcntl::PosixFadviseAdvice::POSIX_FADV_WILLNEED,
            );
        }
    }
}

/// How many episode files a data set keeps open: half the soft limit on open files, so
/// that checkpoints, logs and the rest of the process keep theirs.
fn files_to_keep_open() -> usize {
    match nix::sys::resource::getrlimit(nix::sys::resource::Resource::RLIMIT_NOFILE) {
        Ok((soft, _)) => usize::try_from(soft / 2).unwrap_or(usize::MAX),
        Err(_) => 256,
    }
}
