//! The episode writer thread (`pfp-writer`): commits recorded episodes (video finish, frame
//! checks, parquet, fsync) off the control thread, one at a time through a bounded queue, so
//! that the loop and its emergency stop never wait for the disk. The crash safety is the
//! recorder's own: a commit is atomic, and resume removes what an interrupted one left.

use std::sync::mpsc::{Receiver, SyncSender, TryRecvError, sync_channel};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::Duration;

use anyhow::Context as _;
use pfp_lerobot::{EpisodeSummary, EpisodeWriter, Recorder};

type Outcome = anyhow::Result<EpisodeSummary>;

pub(crate) struct Committer {
    jobs: Option<SyncSender<EpisodeWriter>>,
    done: Receiver<Outcome>,
    in_flight: bool,
    thread: Option<JoinHandle<()>>,
}

impl Committer {
    /// Starts the thread; `delay` is slept before each commit (a test and benchmark hook).
    pub fn spawn(recorder: Arc<Mutex<Recorder>>, delay: Duration) -> anyhow::Result<Self> {
        let (jobs, job_rx) = sync_channel::<EpisodeWriter>(1);
        let (done_tx, done) = sync_channel::<Outcome>(1);
        let thread = std::thread::Builder::new()
            .name("pfp-writer".into())
            .spawn(move || {
                while let Ok(episode) = job_rx.recv() {
                    if !delay.is_zero() {
                        std::thread::sleep(delay);
                    }
                    let outcome = recorder
                        .lock()
                        .unwrap_or_else(PoisonError::into_inner)
                        .finish_episode(episode)
                        .context("committing the episode");
                    if done_tx.send(outcome).is_err() {
                        break;
                    }
                }
            })
            .context("starting the episode writer thread")?;
        Ok(Self {
            jobs: Some(jobs),
            done,
            in_flight: false,
            thread: Some(thread),
        })
    }

    pub fn in_flight(&self) -> bool {
        self.in_flight
    }

    /// Hands an episode to the thread (waits only if one is still being committed).
    pub fn submit(&mut self, episode: EpisodeWriter) -> anyhow::Result<Option<Outcome>> {
        let earlier = if self.in_flight { self.wait() } else { None };
        let jobs = self
            .jobs
            .as_ref()
            .context("the episode writer has stopped")?;
        jobs.send(episode)
            .map_err(|_| anyhow::anyhow!("the episode writer thread has stopped"))?;
        self.in_flight = true;
        Ok(earlier)
    }

    /// The finished commit's outcome, if one finished.
    pub fn poll(&mut self) -> Option<Outcome> {
        if !self.in_flight {
            return None;
        }
        match self.done.try_recv() {
            Ok(outcome) => {
                self.in_flight = false;
                Some(outcome)
            }
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => {
                self.in_flight = false;
                Some(Err(anyhow::anyhow!(
                    "the episode writer thread ended during a commit"
                )))
            }
        }
    }

    /// Waits for the commit in flight, if any.
    pub fn wait(&mut self) -> Option<Outcome> {
        if !self.in_flight {
            return None;
        }
        self.in_flight = false;
        Some(self.done.recv().unwrap_or_else(|_| {
            Err(anyhow::anyhow!(
                "the episode writer thread ended during a commit"
            ))
        }))
    }
}

impl Drop for Committer {
    fn drop(&mut self) {
        self.jobs = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
