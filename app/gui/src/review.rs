//! Episode review: a recorded data set's episodes in a window (length, task, still/jerky
//! flags), one of them played with its camera frames beside its joint states and actions
//! under a scrub bar, and the episodes marked for it deleted.

use std::collections::BTreeSet;
use std::time::Instant;

use eframe::egui::{self, Color32};

use pfp_lab::review::{LoadedEpisode, ReviewSet};

use crate::review_worker::{Event, Workers};

/// Label of the button that opens the review window.
pub const REVIEW_LABEL: &str = "Review data set";
/// Label of the data set folder field.
pub const FOLDER_LABEL: &str = "Folder to review";
/// Label of the button that opens the folder.
pub const OPEN_SET_LABEL: &str = "Open data set";
pub const PLAY_LABEL: &str = "Play";
pub const PAUSE_LABEL: &str = "Pause";
/// Label of the scrub bar.
pub const FRAME_LABEL: &str = "Frame";
/// Label of the button that deletes the marked episodes.
pub const DELETE_MARKED_LABEL: &str = "Delete marked episodes";

/// The list entry that plays episode `episode`.
pub fn episode_label(episode: u64) -> String {
    format!("Episode {episode}")
}

/// The check box that marks episode `episode` for deletion.
pub fn mark_label(episode: u64) -> String {
    format!("Delete episode {episode}")
}

/// The review window's state.
#[derive(Default)]
pub struct ReviewWindow {
    pub folder: String,
    pub set: Option<ReviewSet>,
    /// The episode being played (its position in the list) and its data.
    pub loaded: Option<(usize, LoadedEpisode)>,
    /// The frame shown.
    pub frame: usize,
    /// While playing: when and from which frame it started.
    playing: Option<(Instant, usize)>,
    pub marked: BTreeSet<u64>,
    pub message: Option<String>,
    texture: Option<(egui::TextureHandle, (u64, usize))>,
    /// Opening the set and loading an episode, on their own threads.
    work: Workers,
    /// A model's predicted state over the episode played.
    pub beliefs: super::review_beliefs::Beliefs,
}

impl std::fmt::Debug for ReviewWindow {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ReviewWindow")
            .field("folder", &self.folder)
            .field("frame", &self.frame)
            .field("marked", &self.marked)
            .finish_non_exhaustive()
    }
}

impl ReviewWindow {
    pub fn new(folder: &str) -> Self {
        Self {
            folder: folder.to_string(),
            ..Self::default()
        }
    }

    /// Opens the folder's data set (and forgets the one before) on a worker thread: the list
    /// and flags first, then each simulator episode's replayed success as it comes.
    pub fn open_set(&mut self) {
        let root = std::path::PathBuf::from(self.folder.trim());
        self.start_opening(move || ReviewSet::open_listed(&root).map(|set| (set, None)));
    }

    /// Runs `open` on a worker (see [`Workers::open`]); what was shown before is forgotten.
    fn start_opening(
        &mut self,
        open: impl FnOnce() -> anyhow::Result<(ReviewSet, Option<String>)> + Send + 'static,
    ) {
        self.loaded = None;
        self.playing = None;
        self.marked.clear();
        self.set = None;
        self.message = None;
        self.work.open(open);
    }

    /// Whether a worker is still opening the set or loading an episode.
    pub fn is_busy(&self) -> bool {
        self.work.is_busy()
    }

    /// Takes in what the workers have reported since the last frame.
    fn poll(&mut self) {
        for event in self.work.poll() {
            match event {
                Event::Listed(Ok(listed)) => {
                    let (set, message) = *listed;
                    self.set = Some(set);
                    self.message = message;
                }
                Event::Listed(Err(e)) => self.message = Some(format!("{e:#}")),
                Event::Replayed(k, success) => {
                    if let Some(set) = &mut self.set {
                        set.success[k] = success;
                    }
                }
                Event::Loaded(k, Ok(episode)) => {
                    self.loaded = Some((k, episode));
                    self.message = None;
                }
                Event::Loaded(_, Err(e)) => {
                    self.loaded = None;
                    self.message = Some(format!("{e:#}"));
                }
            }
        }
    }

    /// Loads episode `k` of the list for playing, from its first frame, on a worker thread.
    pub fn select(&mut self, k: usize) {
        let Some(set) = &self.set else {
            return;
        };
        self.playing = None;
        self.frame = 0;
        self.loaded = None;
        self.work.load(set, k);
    }

    pub fn is_playing(&self) -> bool {
        self.playing.is_some()
    }

    pub fn play(&mut self) {
        if let Some((_, e)) = &self.loaded {
            if self.frame + 1 >= e.len() {
                self.frame = 0;
            }
            self.playing = Some((Instant::now(), self.frame));
        }
    }

    pub fn pause(&mut self) {
        self.playing = None;
    }

    /// Moves the shown frame on at the data set's rate while playing; stops at the end.
    pub fn advance(&mut self, now: Instant) {
        let (Some((start, from)), Some((_, e))) = (self.playing, &self.loaded) else {
            return;
        };
        // A frame not decoded yet holds the playing until it is (it waits, it does not skip).
        if let Some(f) = &e.frames
            && f.get(self.frame as u64).is_none()
            && f.error().is_none()
        {
            self.playing = Some((now, self.frame));
            return;
        }
        let at = from + (now.duration_since(start).as_secs_f64() * e.fps) as usize;
        let last = e.len().saturating_sub(1);
        self.frame = at.min(last);
        if at >= last {
            self.playing = None;
        }
    }

    /// Deletes the marked episodes (crash-safe) and shows the set that remains.
    pub fn delete_marked(&mut self) {
        let Some(set) = &self.set else {
            return;
        };
        let episodes: Vec<u64> = self.marked.iter().copied().collect();
        let root = set.root.clone();
        self.start_opening(move || {
            pfp_lerobot::delete_episodes(&root, &episodes)
                .map(|r| {
                    format!(
                        "deleted {} episodes; {} remain ({} frames)",
                        r.deleted, r.kept, r.frames
                    )
                })
                .map_err(anyhow::Error::from)
                .and_then(|m| ReviewSet::open_listed(&root).map(|set| (set, Some(m))))
        });
    }

    pub fn ui(&mut self, ui: &mut egui::Ui) {
        self.poll();
        self.advance(Instant::now());
        ui.horizontal(|ui| {
            let label = ui.label(FOLDER_LABEL);
            ui.text_edit_singleline(&mut self.folder)
                .labelled_by(label.id);
            if ui.button(OPEN_SET_LABEL).clicked() {
                self.open_set();
            }
        });
        if let Some(m) = &self.message {
            ui.colored_label(Color32::LIGHT_RED, m);
        }
        if self.is_busy() {
            ui.ctx().request_repaint();
            if self.set.is_none() {
                ui.label("opening the data set…");
            } else if self.work.is_opening() && self.work.replayed.1 > 0 {
                ui.label(format!(
                    "replaying the simulator episodes for their success: {} of {}",
                    self.work.replayed.0, self.work.replayed.1
                ));
            }
            if let Some(k) = self.work.loading() {
                ui.label(format!("decoding episode {k}…"));
            }
        }
        if self.set.is_none() {
            return;
        }
        ui.columns(2, |cols| {
            self.list_ui(&mut cols[0]);
            self.player_ui(&mut cols[1]);
        });
        if self.playing.is_some() {
            ui.ctx().request_repaint();
        }
    }

    fn list_ui(&mut self, ui: &mut egui::Ui) {
        let Some(set) = &self.set else {
            return;
        };
        let s = &set.summary;
        ui.label(format!(
            "{} episodes, {} frames at {} fps",
            s.total_episodes, s.total_frames, s.fps
        ));
        let mut select = None;
        egui::ScrollArea::vertical()
            .max_height(420.0)
            .show(ui, |ui| {
                egui::Grid::new("episodes").striped(true).show(ui, |ui| {
                    for h in ["episode", "frames", "s", "task", "success", "flags", ""] {
                        ui.strong(h);
                    }
                    ui.end_row();
                    let rows = s.episodes.iter().zip(&set.flags).zip(&set.success);
                    for (k, ((e, flags), success)) in rows.enumerate() {
                        let chosen = self.loaded.as_ref().is_some_and(|(i, _)| *i == k);
                        if ui
                            .selectable_label(chosen, episode_label(e.episode))
                            .clicked()
                        {
                            select = Some(k);
                        }
                        ui.label(e.frames.to_string());
                        ui.label(format!("{:.1}", e.frames as f64 / s.fps.max(1.0)));
                        ui.label(e.tasks.join("; "));
                        ui.label(match success {
                            Some(true) => "yes",
                            Some(false) => "no",
                            None => "-",
                        })
                        .on_hover_text("Replayed in the simulator from the recorded scene");
                        ui.label(flags.label());
                        let mut marked = self.marked.contains(&e.episode);
                        if ui.checkbox(&mut marked, mark_label(e.episode)).changed() {
                            if marked {
                                self.marked.insert(e.episode);
                            } else {
                                self.marked.remove(&e.episode);
                            }
                        }
                        ui.end_row();
                    }
                });
            });
        if let Some(k) = select {
            self.select(k);
        }
        let button = egui::Button::new(DELETE_MARKED_LABEL);
        if ui.add_enabled(!self.marked.is_empty(), button).clicked() {
            self.delete_marked();
        }
    }

    fn player_ui(&mut self, ui: &mut egui::Ui) {
        let Some((_, episode)) = &self.loaded else {
            ui.label("Pick an episode to play it.");
            return;
        };
        let len = episode.len();
        let (id, fps) = (episode.episode, episode.fps);
        if let Some(frames) = &episode.frames {
            crate::review_frame::frame_ui(ui, &mut self.texture, frames, (id, self.frame));
        }
        ui.horizontal(|ui| {
            if self.playing.is_some() {
                if ui.button(PAUSE_LABEL).clicked() {
                    self.pause();
                }
            } else if ui.button(PLAY_LABEL).clicked() {
                self.play();
            }
            let mut frame = self.frame;
            let slider = egui::Slider::new(&mut frame, 0..=len.saturating_sub(1)).text(FRAME_LABEL);
            if ui.add(slider).changed() {
                self.frame = frame;
                self.playing = None;
            }
            ui.label(format!("{:.2} s", self.frame as f64 / fps.max(1.0)));
        });
        if let (Some(set), Some((k, _))) = (&self.set, &self.loaded) {
            let (root, k) = (set.root.clone(), *k);
            self.beliefs.ui(ui, &root, k, self.frame);
        }
        if let Some((_, episode)) = &self.loaded {
            for v in &episode.vectors {
                crate::review_frame::vector_plot(ui, id, v, self.frame);
            }
        }
    }
}
