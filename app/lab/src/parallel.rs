//! Episodes spread over named worker threads. Episode `i`'s result lands in slot `i`, so
//! results do not depend on the number of workers.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use pfp_sim::{Env, SimPaths};

/// Runs `job(worker_state, env, i)` for `i in 0..n` on `workers` threads, each with its own
/// simulator and a state made by `init` (a policy session, say). `progress` is called after
/// each episode. When `stop` becomes true, workers finish their current episode and the
/// unfinished slots are returned as `None`.
pub fn for_each_episode<W, T: Send>(
    paths: &SimPaths,
    n: usize,
    workers: usize,
    stop: &AtomicBool,
    init: &(dyn Fn() -> anyhow::Result<W> + Sync),
    job: &(dyn Fn(&mut W, &mut Env, usize) -> anyhow::Result<T> + Sync),
    progress: &(dyn Fn(&T) + Sync),
) -> anyhow::Result<Vec<Option<T>>> {
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<T>>> = Mutex::new((0..n).map(|_| None).collect());
    on_workers(workers.clamp(1, n.max(1)), &|_| -> anyhow::Result<()> {
        let mut env = Env::new(paths)?;
        let mut state = init()?;
        loop {
            let i = next.fetch_add(1, Ordering::Relaxed);
            if i >= n || stop.load(Ordering::Relaxed) {
                return Ok(());
            }
            let r = job(&mut state, &mut env, i)?;
            progress(&r);
            results
                .lock()
                .map_err(|_| anyhow::anyhow!("a worker panicked"))?[i] = Some(r);
        }
    })?;
    results
        .into_inner()
        .map_err(|_| anyhow::anyhow!("a worker panicked"))
}

/// Runs `body(w)` for `w in 0..workers` on named threads (`episodes-w`) and waits for all;
/// the first error (or panic) is returned.
pub fn on_workers(
    workers: usize,
    body: &(dyn Fn(usize) -> anyhow::Result<()> + Sync),
) -> anyhow::Result<()> {
    std::thread::scope(|scope| -> anyhow::Result<()> {
        let handles: Vec<_> = (0..workers)
            .map(|w| {
                std::thread::Builder::new()
                    .name(format!("episodes-{w}"))
                    .spawn_scoped(scope, move || body(w))
            })
            .collect::<Result<_, _>>()?;
        for h in handles {
            h.join()
                .map_err(|_| anyhow::anyhow!("an episode worker panicked"))??;
        }
        Ok(())
    })
}
