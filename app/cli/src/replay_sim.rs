//! `pfp replay --sim`: a recorded episode's goals stepped in the simulator from the scene the
//! episode was recorded in (its domain and seed, kept in the data set by `pfp run --sim
//! --record`), reporting whether it succeeds there and how closely the goals were followed.

use pfp_lerobot::SimOrigin;
use pfp_sim::SimPaths;

use pfp_lab::sim_replay::replay_in_sim_each;

/// Which recorded episode to replay, and the scene to replay it from where it is not the
/// recorded one.
#[derive(Debug)]
pub struct SimReplay<'a> {
    pub dataset: &'a std::path::Path,
    pub episode: u64,
    pub domain: Option<&'a str>,
    pub seed: Option<u64>,
    /// Where the live view goes, if anywhere: the recorded goals, the simulator's goals and
    /// its joints, per step (degrees).
    pub display: Option<&'a pfp_rerun::Target>,
}

pub fn run(args: &SimReplay, goals: &[[f64; 6]]) -> anyhow::Result<()> {
    let summary = pfp_lerobot::summarize(args.dataset)?;
    let row = summary
        .episodes
        .iter()
        .find(|e| e.episode == args.episode)
        .ok_or_else(|| anyhow::anyhow!("the data set has no episode {}", args.episode))?;
    let recorded = row.sim.clone();
    let origin = SimOrigin {
        domain: args
            .domain
            .map(str::to_owned)
            .or_else(|| recorded.as_ref().map(|o| o.domain.clone()))
            .unwrap_or_else(|| "train".into()),
        seed: args
            .seed
            .or_else(|| recorded.as_ref().map(|o| o.seed))
            .unwrap_or(0),
    };
    let paths = SimPaths::under(&pfp_deploy::paths::repo_root());
    paths.check()?;
    pfp_sim::DomainSet::load(&paths.domains)?.resolve(&origin.domain)?;
    let mut view = args
        .display
        .map(|t| pfp_rerun::CycleView::spawn(t, "replay"))
        .transpose()?;
    let deg = |v: [f64; 6]| Some(v.map(f64::to_degrees));
    let r = replay_in_sim_each(&mut pfp_sim::Env::new(&paths)?, &origin, goals, |s| {
        if let Some(v) = view.as_mut() {
            v.cycle(pfp_rerun::Cycle {
                series: [
                    ("recorded", deg(s.recorded)),
                    ("goal", deg(s.goal)),
                    ("joints", deg(s.joints)),
                ],
            });
        }
    })?;
    if let Some(v) = view {
        let s = v.finish();
        println!(
            "Rerun view: {} frames logged, {} dropped, {} failed",
            s.logged, s.skipped, s.failed
        );
    }
    let from = match &recorded {
        Some(o) if *o == origin => "as recorded",
        Some(_) => "given instead of the recorded one",
        None => "given; the episode was not recorded in the simulator",
    };
    println!(
        "replayed {} of {} frames of episode {} in the simulator (domain {}, seed {}, {from}): \
         {} after {} steps; the goals were followed within {:.2}°",
        r.frames,
        goals.len(),
        args.episode,
        origin.domain,
        origin.seed,
        if r.success { "success" } else { "no success" },
        r.steps,
        r.max_goal_error_deg,
    );
    Ok(())
}
