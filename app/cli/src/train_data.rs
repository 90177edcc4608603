//! `pfp train --data`: folders of episode files as they are, and recorded LeRobot sets
//! imported once into `OUT/imported/` (resumed where an import was interrupted).

use std::path::PathBuf;

use anyhow::Context as _;
use pfp_lab::import::{ImportOptions, import_set, is_lerobot_set};

use super::train_args::TrainArgs;

/// The folders of episode files to train on: each `--data` folder, or its import. `per_step`:
/// the policy learns one action per control step (the PFP family), so a recorded set must be
/// at the control rate.
pub fn episode_dirs(args: &TrainArgs, per_step: bool) -> anyhow::Result<Vec<PathBuf>> {
    let r = &args.recorded;
    let half_spans_rad = match &r.calibration {
        Some(path) => pfp_deploy::joint_units::calibrated_half_spans_rad(
            &pfp_feetech::Calibration::load(path)
                .with_context(|| format!("reading the calibration {}", path.display()))?,
        )?,
        None => pfp_deploy::joint_units::model_half_spans_rad(),
    };
    let opts = ImportOptions {
        units: r.units,
        half_spans_rad,
        camera: r.camera.clone(),
        hindsight: r.hindsight_labels,
    };
    let mut dirs = Vec::with_capacity(args.data.len());
    for dir in &args.data {
        if !is_lerobot_set(dir) {
            dirs.push(dir.clone());
            continue;
        }
        let bar = pfp_lab::progress::bar(0, "episodes");
        bar.set_prefix("importing");
        let report = import_set(dir, &args.out.join("imported"), &opts, |done, total| {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        })
        .with_context(|| format!("reading the recorded set {}", dir.display()))?;
        bar.finish_and_clear();
        anyhow::ensure!(
            !per_step || (report.fps - pfp_sim::CONTROL_HZ).abs() < 1e-6,
            "{} was recorded at {} fps, and the PFP family acts at {} Hz: its frames' steps are \
             not the policy's; record at {} fps (`--record-fps`), or train ACT on it",
            dir.display(),
            report.fps,
            pfp_sim::CONTROL_HZ,
            pfp_sim::CONTROL_HZ
        );
        println!(
            "recorded set {}: {} episodes, {} frames ({} converted now), arm in {}, gripper in {}, \
             camera {}; {} frames step further than the policy's largest step (clipped in the \
             PFP's actions; largest {:.1}°); {}",
            dir.display(),
            report.episodes,
            report.frames,
            report.converted,
            report.arm_units,
            if report.gripper_percent {
                "percent"
            } else {
                "degrees"
            },
            report.camera,
            report.clipped_steps,
            report.largest_step_rad.to_degrees(),
            match &report.labelled {
                None => "no scene-state labels".to_string(),
                Some(l) => format!(
                    "hindsight labels on {} episodes (none on {} without a grasp, {} without a \
                     release, {} with empty jaws)",
                    l.episodes, l.no_grasp, l.no_release, l.empty_jaws
                ),
            },
        );
        if let Some(recorded) = report.recorded_frames {
            println!(
                "  it has takeovers: only the operator's segments are trained on, {} segments of \
                 {} frames out of {} recorded",
                report.episodes, report.frames, recorded
            );
        }
        dirs.push(report.dir);
    }
    Ok(dirs)
}
