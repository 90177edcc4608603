//! Benchmark (not a test): the review window on a large recorded set, headless (egui_kittest).
//! Times opening (the list on screen), replaying every simulator episode for its success (on
//! the worker, while the window draws), the first frame of an episode, and playing it to its
//! end (its frames streamed); the longest GUI frame throughout; and the process's peak memory. Then, for reference, the same opening done
//! in one call, as the window did it on its own thread before.
//!
//! Run: `cargo bench -p pfp-cli --bench review --profile dev -- DATASET_DIR` (for example a set
//! recorded by `pfp run --sim --policy oracle --episodes 200 --record DIR`).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::{Duration, Instant};

use eframe::egui;
use egui_kittest::Harness;
use pfp_gui::review::ReviewWindow;
use pfp_gui::{PfpApp, Settings};

fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn main() {
    let Some(dir) = std::env::args().skip(1).find(|a| !a.starts_with('-')) else {
        eprintln!("give a data set folder: cargo bench -p pfp-cli --bench review -- DIR");
        std::process::exit(2);
    };
    let mut h = Harness::builder()
        .with_size(egui::vec2(1400.0, 900.0))
        .build_eframe(|_cc| PfpApp::new(Settings::default()));
    h.state_mut().review = Some(ReviewWindow::new(&dir));
    h.run_steps(2);
    let review = |h: &Harness<'_, PfpApp>| {
        h.state()
            .review
            .as_ref()
            .map(|r| (r.set.is_some(), r.is_busy(), r.loaded.is_some()))
    };
    let longest = std::cell::Cell::new(Duration::ZERO);
    let step = |h: &mut Harness<'_, PfpApp>| {
        let t = Instant::now();
        h.step();
        longest.set(longest.get().max(t.elapsed()));
        std::thread::sleep(Duration::from_millis(5));
    };
    let t0 = Instant::now();
    h.state_mut().review.as_mut().unwrap().open_set();
    let mut listed = None;
    loop {
        step(&mut h);
        let (set, busy, _) = review(&h).unwrap();
        if set && listed.is_none() {
            listed = Some(t0.elapsed());
        }
        if set && !busy {
            break;
        }
        if t0.elapsed() > Duration::from_secs(600) {
            panic!("the set did not open in 10 minutes");
        }
    }
    let replayed = t0.elapsed();
    let episodes = h
        .state()
        .review
        .as_ref()
        .unwrap()
        .set
        .as_ref()
        .unwrap()
        .summary
        .total_episodes;
    let t1 = Instant::now();
    h.state_mut().review.as_mut().unwrap().select(0);
    // The first frame is on screen once the episode is loaded and its frame 0 decoded.
    let frame_shown = |h: &Harness<'_, PfpApp>| {
        let r = h.state().review.as_ref()?;
        let (_, e) = r.loaded.as_ref()?;
        e.frames.as_ref()?.get(r.frame as u64)
    };
    loop {
        step(&mut h);
        if review(&h).unwrap().2 && frame_shown(&h).is_some() {
            break;
        }
    }
    let first_frame = t1.elapsed();
    // Played to its end: the longest GUI frame while the frames stream.
    let before_play = longest.replace(Duration::ZERO);
    h.state_mut().review.as_mut().unwrap().play();
    let t2 = Instant::now();
    while h.state().review.as_ref().unwrap().is_playing() {
        step(&mut h);
    }
    let played = t2.elapsed();
    let (peak_held, len) = {
        let r = h.state().review.as_ref().unwrap();
        let (_, e) = r.loaded.as_ref().unwrap();
        (e.frames.as_ref().map_or(0, |f| f.peak_held()), e.len())
    };
    let playing_longest = longest.get();
    let longest = longest.get().max(before_play);
    println!("review of {dir}: {episodes} episodes");
    println!(
        "  listed (on screen) after      {:>8.0} ms",
        listed.unwrap_or_default().as_secs_f64() * 1e3
    );
    println!(
        "  every success replayed after  {:>8.0} ms",
        replayed.as_secs_f64() * 1e3
    );
    println!(
        "  first frame of episode 0 after {:>7.0} ms",
        first_frame.as_secs_f64() * 1e3
    );
    println!(
        "  episode 0 played: {len} frames in {:.1} s, longest GUI frame {:.1} ms, \
         at most {peak_held} frames held",
        played.as_secs_f64(),
        playing_longest.as_secs_f64() * 1e3
    );
    println!(
        "  longest GUI frame throughout  {:>8.1} ms",
        longest.as_secs_f64() * 1e3
    );
    println!("  peak memory                   {:>8.0} MB", peak_rss_mb());
    // Before the worker thread: the same opening all in one call, as the window made it on
    // its own thread (its one frame lasted this long).
    let t = Instant::now();
    let set = pfp_lab::review::ReviewSet::open(std::path::Path::new(&dir)).expect("open");
    println!(
        "  for reference, opening and replaying in one call: {:.0} ms ({} episodes)",
        t.elapsed().as_secs_f64() * 1e3,
        set.summary.total_episodes
    );
}
