//! ACT inference on the `pfp-act` thread, for checkpoints whose chunk takes longer than the
//! control loop can wait: at most one request outstanding, and each chunk placed at the step of
//! the observation it was predicted from (see [`pfp_act::ChunkTimeline`]).

use std::sync::mpsc::{Receiver, SyncSender, TryRecvError, TrySendError, sync_channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use pfp_act::{ActInput, Blend, ChunkModel, ChunkTimeline};

/// ACT's input for one observation: the cameras' images and the state.
pub(super) fn input<'a>(images: &'a [Vec<u8>], state: Option<&'a [f32]>) -> ActInput<'a> {
    ActInput {
        images: images.iter().map(Vec::as_slice).collect(),
        state,
        env_state: None,
    }
}

/// What the control thread asks the worker: a chunk for this step's observation.
struct Request {
    episode: u64,
    step: u64,
    images: Vec<Vec<u8>>,
    state: Option<Vec<f32>>,
}

struct Reply {
    episode: u64,
    step: u64,
    chunk: Result<Vec<Vec<f32>>, String>,
    elapsed: Duration,
}

/// Inference on the `pfp-act` thread: at most one request outstanding, each chunk placed at
/// its observation's step.
pub(super) struct Worker {
    requests: Option<SyncSender<Request>>,
    replies: Receiver<Reply>,
    thread: Option<JoinHandle<()>>,
    timeline: ChunkTimeline,
    episode: u64,
    step: u64,
    pending: bool,
    period: Duration,
    /// How long a chunk takes, smoothed.
    chunk_time: Duration,
    /// Chunks that came back, and their summed time.
    pub(super) chunks: u64,
    pub(super) chunks_time: Duration,
}

impl Worker {
    pub(super) fn spawn(
        mut net: Box<dyn ChunkModel>,
        chunk_time: Duration,
        period: Duration,
    ) -> anyhow::Result<Self> {
        let blend = match net.config().temporal_ensemble_coeff {
            Some(coeff) => Blend::Ensemble { coeff },
            None => Blend::Queue {
                n_action_steps: net.config().n_action_steps,
            },
        };
        let (requests, inbox) = sync_channel::<Request>(1);
        let (outbox, replies) = sync_channel::<Reply>(2);
        let thread = std::thread::Builder::new()
            .name("pfp-act".into())
            .spawn(move || {
                for r in inbox {
                    let t0 = Instant::now();
                    let chunk = net
                        .predict_chunk(&input(&r.images, r.state.as_deref()))
                        .map_err(|e| e.to_string());
                    let reply = Reply {
                        episode: r.episode,
                        step: r.step,
                        chunk,
                        elapsed: t0.elapsed(),
                    };
                    if outbox.send(reply).is_err() {
                        break;
                    }
                }
            })
            .context("starting the ACT inference thread")?;
        Ok(Self {
            requests: Some(requests),
            replies,
            thread: Some(thread),
            timeline: ChunkTimeline::new(blend),
            episode: 0,
            step: 0,
            pending: false,
            period,
            chunk_time,
            chunks: 0,
            chunks_time: Duration::ZERO,
        })
    }

    /// Steps a chunk takes to come back, plus one.
    fn lead(&self) -> u64 {
        let p = self.period.as_secs_f64().max(1e-6);
        (self.chunk_time.as_secs_f64() / p).ceil() as u64 + 1
    }

    /// Takes the chunks that came back, asks for the next one when due, and returns this
    /// step's goal, if a chunk covers it.
    pub(super) fn step(
        &mut self,
        inputs: impl FnOnce() -> (Vec<Vec<u8>>, Option<Vec<f32>>),
    ) -> anyhow::Result<Option<Vec<f32>>> {
        loop {
            match self.replies.try_recv() {
                Ok(r) => {
                    self.pending = false;
                    self.chunk_time = (self.chunk_time * 3 + r.elapsed) / 4;
                    self.chunks += 1;
                    self.chunks_time += r.elapsed;
                    let chunk = r
                        .chunk
                        .map_err(|e| anyhow::anyhow!("ACT inference failed: {e}"))?;
                    if r.episode == self.episode {
                        self.timeline.add(r.step, chunk);
                    }
                }
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => anyhow::bail!("the ACT inference thread ended"),
            }
        }
        if !self.pending && self.timeline.wants_chunk(self.step, self.lead()) {
            let (images, state) = inputs();
            let request = Request {
                episode: self.episode,
                step: self.step,
                images,
                state,
            };
            let sender = self.requests.as_ref().context("the ACT worker is closed")?;
            match sender.try_send(request) {
                Ok(()) => self.pending = true,
                Err(TrySendError::Full(_)) => {}
                Err(TrySendError::Disconnected(_)) => {
                    anyhow::bail!("the ACT inference thread ended")
                }
            }
        }
        let goal = self.timeline.action(self.step);
        self.step += 1;
        Ok(goal)
    }

    pub(super) fn reset(&mut self) {
        self.episode += 1;
        self.step = 0;
        self.timeline.reset();
    }
}

impl Drop for Worker {
    /// Closes both channels, so that the thread ends after its current chunk, and joins it.
    fn drop(&mut self) {
        self.requests = None;
        self.replies = sync_channel(1).1;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
