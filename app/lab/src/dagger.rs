//! Filtered DAgger: the student drives, the oracle labels every visited state, and rollout
//! data that is unstable or off the task's distribution is cut before aggregation.
//!
//! The filter, applied to each relabelled episode in order:
//! 1. **Off-distribution**: the episode is cut at the first step where the cube is below the
//!    table top (fallen) or outside the task area (the boxes in which cubes and targets are
//!    placed, grown by `area_margin_m`): the oracle's labels there teach nothing the task
//!    needs.
//! 2. **Unstable**: it is cut at the first step where any arm joint moves faster than
//!    `max_joint_speed_rad_s` (a collision or a physics blow-up).
//! 3. **Stalled**: of a failed episode at most the first `max_failed_steps` steps are kept, so
//!    a student stuck in one place does not flood the data set with near-copies.
//! 4. Episodes left with fewer than `min_steps` steps are dropped.

use pfp_dataset::Episode;
use pfp_sim::Task;

/// Thresholds of the DAgger filter (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct DaggerFilter {
    pub area_margin_m: f32,
    pub max_joint_speed_rad_s: f32,
    pub max_failed_steps: usize,
    pub min_steps: usize,
    /// Lowest cube height kept (the table top is at 0).
    pub min_cube_z_m: f32,
}

impl Default for DaggerFilter {
    fn default() -> Self {
        Self {
            area_margin_m: 0.06,
            max_joint_speed_rad_s: 6.0,
            max_failed_steps: 150,
            min_steps: 5,
            min_cube_z_m: -0.005,
        }
    }
}

/// Why steps were removed, counted over a round.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct FilterCounts {
    pub kept_steps: usize,
    pub off_distribution_steps: usize,
    pub unstable_steps: usize,
    pub stalled_steps: usize,
    pub dropped_episodes: usize,
}

impl FilterCounts {
    pub fn add(&mut self, o: &FilterCounts) {
        self.kept_steps += o.kept_steps;
        self.off_distribution_steps += o.off_distribution_steps;
        self.unstable_steps += o.unstable_steps;
        self.stalled_steps += o.stalled_steps;
        self.dropped_episodes += o.dropped_episodes;
    }
}

impl DaggerFilter {
    /// Filters `episode` in place; returns what was removed. The episode is empty when it was
    /// dropped.
    pub fn apply(&self, task: &Task, episode: &mut Episode, success: bool) -> FilterCounts {
        let mut c = FilterCounts::default();
        let n = episode.steps.len();
        let (lo, hi) = self.area(task);
        let off = episode.steps.iter().position(|s| {
            let (x, y, z) = (s.state[0], s.state[1], s.state[2]);
            z < self.min_cube_z_m || x < lo[0] || x > hi[0] || y < lo[1] || y > hi[1]
        });
        if let Some(i) = off {
            c.off_distribution_steps = n - i;
            episode.truncate(i);
        }
        let n = episode.steps.len();
        let unstable = episode.steps.iter().position(|s| {
            s.proprio[5..10]
                .iter()
                .any(|v| !v.is_finite() || v.abs() > self.max_joint_speed_rad_s)
        });
        if let Some(i) = unstable {
            c.unstable_steps = n - i;
            episode.truncate(i);
        }
        if !success && episode.steps.len() > self.max_failed_steps {
            c.stalled_steps = episode.steps.len() - self.max_failed_steps;
            episode.truncate(self.max_failed_steps);
        }
        if episode.steps.len() < self.min_steps {
            c.dropped_episodes = 1;
            episode.truncate(0);
        }
        c.kept_steps = episode.steps.len();
        c
    }

    /// The task area: the union of the cube and target placement boxes, grown by the margin.
    fn area(&self, task: &Task) -> ([f32; 2], [f32; 2]) {
        let r = task.position_range_m as f32 + self.area_margin_m;
        let (c, t) = (task.cube_nominal_xy_m, task.target_nominal_xy_m);
        let lo = [c[0].min(t[0]) as f32 - r, c[1].min(t[1]) as f32 - r];
        let hi = [c[0].max(t[0]) as f32 + r, c[1].max(t[1]) as f32 + r];
        (lo, hi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pfp_dataset::Step;

    fn task() -> Task {
        Task {
            cube_nominal_xy_m: [0.22, 0.09],
            target_nominal_xy_m: [0.22, -0.09],
            position_range_m: 0.05,
            ..Task::default()
        }
    }

    fn step(x: f32, y: f32, z: f32, speed: f32) -> Step {
        let mut s = Step {
            image: vec![0; 96 * 96 * 3],
            proprio: [0.0; 11],
            action: [0.0; 6],
            state: [0.0; 15],
        };
        s.state[..3].copy_from_slice(&[x, y, z]);
        s.proprio[5] = speed;
        s
    }

    #[test]
    fn cuts_off_distribution_unstable_and_stalled_data() {
        let f = DaggerFilter::default();
        let mut ep = Episode {
            steps: (0..10).map(|_| step(0.22, 0.0, 0.015, 0.5)).collect(),
            goals: vec![[0.0; 5]; 10],
            ..Episode::default()
        };
        ep.steps[6] = step(0.45, 0.0, 0.015, 0.5); // knocked out of the area
        let c = f.apply(&task(), &mut ep, false);
        assert_eq!((c.kept_steps, c.off_distribution_steps), (6, 4));
        assert_eq!(ep.goals.len(), 6, "goals are cut with their steps");

        let mut ep = Episode {
            steps: (0..10).map(|_| step(0.22, 0.0, 0.015, 0.5)).collect(),
            goals: vec![[0.0; 5]; 10],
            ..Episode::default()
        };
        ep.steps[8].proprio[7] = 40.0;
        let c = f.apply(&task(), &mut ep, true);
        assert_eq!((c.kept_steps, c.unstable_steps), (8, 2));

        let mut ep = Episode {
            steps: (0..300).map(|_| step(0.22, 0.0, 0.015, 0.5)).collect(),
            ..Episode::default()
        };
        let c = f.apply(&task(), &mut ep, false);
        assert_eq!((c.kept_steps, c.stalled_steps), (150, 150));

        let mut ep = Episode {
            steps: (0..10).map(|_| step(0.22, 0.0, -0.03, 0.5)).collect(),
            ..Episode::default()
        };
        let c = f.apply(&task(), &mut ep, false);
        assert_eq!((c.kept_steps, c.dropped_episodes), (0, 1));
        assert!(ep.steps.is_empty());
    }
}
