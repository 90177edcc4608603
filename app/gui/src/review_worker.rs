//! The review window's workers: opening a set (its list and flags, then each simulator
//! episode's replayed success) and loading an episode for playing run on their own threads,
//! and the window takes in what they report once per frame, so that it never stalls.

use std::sync::mpsc::{Receiver, TryRecvError};

use pfp_lab::review::{LoadedEpisode, Replayer, ReviewSet};

/// What a worker reports.
pub(crate) enum Event {
    /// The set listed (with a message, such as what a deletion did), or why not.
    Listed(anyhow::Result<Box<(ReviewSet, Option<String>)>>),
    /// Episode `k`'s replayed success.
    Replayed(usize, Option<bool>),
    /// Episode `k` loaded for playing, or why not.
    Loaded(usize, anyhow::Result<LoadedEpisode>),
}

/// The workers running, if any.
#[derive(Default)]
pub(crate) struct Workers {
    opening: Option<Receiver<Event>>,
    loading: Option<(usize, Receiver<anyhow::Result<LoadedEpisode>>)>,
    /// Simulator episodes replayed so far, and how many there are.
    pub(crate) replayed: (usize, usize),
}

impl Workers {
    /// Runs `open` (which lists a set, with a message) on a worker thread, then replays the
    /// set's simulator episodes there. Forgets any episode being loaded.
    pub(crate) fn open(
        &mut self,
        open: impl FnOnce() -> anyhow::Result<(ReviewSet, Option<String>)> + Send + 'static,
    ) {
        self.loading = None;
        self.replayed = (0, 0);
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let listed = open().map(Box::new);
            let set = listed.as_ref().ok().map(|b| b.0.clone());
            if tx.send(Event::Listed(listed)).is_err() {
                return;
            }
            let Some(set) = set else { return };
            let mut replayer = Replayer::default();
            for k in 0..set.success.len() {
                if set.summary.episodes[k].sim.is_some() {
                    let success = replayer.success(&set, k);
                    if tx.send(Event::Replayed(k, success)).is_err() {
                        return;
                    }
                }
            }
        });
        self.opening = Some(rx);
    }

    /// Loads episode `k` of `set` on a worker thread.
    pub(crate) fn load(&mut self, set: &ReviewSet, k: usize) {
        let (tx, rx) = std::sync::mpsc::channel();
        let set = set.clone();
        std::thread::spawn(move || {
            tx.send(LoadedEpisode::load(&set, k)).ok();
        });
        self.loading = Some((k, rx));
    }

    pub(crate) fn is_busy(&self) -> bool {
        self.opening.is_some() || self.loading.is_some()
    }

    pub(crate) fn is_opening(&self) -> bool {
        self.opening.is_some()
    }

    /// The episode being loaded (its position in the list), if any.
    pub(crate) fn loading(&self) -> Option<usize> {
        self.loading.as_ref().map(|(k, _)| *k)
    }

    /// What the workers reported since the last call; a worker that has finished is dropped.
    pub(crate) fn poll(&mut self) -> Vec<Event> {
        let mut out = Vec::new();
        while let Some(rx) = &self.opening {
            match rx.try_recv() {
                Ok(event) => {
                    match &event {
                        Event::Listed(Ok(b)) => {
                            let sims = b.0.summary.episodes.iter().filter(|e| e.sim.is_some());
                            self.replayed = (0, sims.count());
                        }
                        Event::Replayed(..) => self.replayed.0 += 1,
                        _ => {}
                    }
                    out.push(event);
                }
                Err(TryRecvError::Disconnected) => self.opening = None,
                Err(TryRecvError::Empty) => break,
            }
        }
        if let Some((k, rx)) = &self.loading {
            match rx.try_recv() {
                Ok(result) => {
                    out.push(Event::Loaded(*k, result));
                    self.loading = None;
                }
                Err(TryRecvError::Disconnected) => self.loading = None,
                Err(TryRecvError::Empty) => {}
            }
        }
        out
    }
}
