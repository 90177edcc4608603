//! The stand-in for a real camera and desk: what a domain's optional `realism` table adds to
//! the scene and its images, which the training domains' randomization never produces. The
//! camera's effects ([`CameraEffects`]), a textured table, distractor objects on it and a
//! tinted arm. None of it touches the physics: the distractors are mocap bodies that collide
//! with nothing, parked under the table in every domain without `realism`.

use mujoco_rs::prelude::*;
use serde::{Deserialize, Serialize};

use crate::SimError;
use crate::camera_effects::CameraEffects;
use crate::rng::EpisodeRng;
use crate::task::Task;

/// `[lo, hi]`, sampled uniformly per episode (as the domain's ranges).
type Range = [f64; 2];

/// Distractor bodies in the scene (`distractor_0` … `distractor_3`).
pub const DISTRACTORS: usize = 4;
/// How far a distractor stays from the cube's and the target's ranges, metres.
const CLEARANCE_M: f64 = 0.06;
/// How far a distractor stays from the arm's base, metres.
const BASE_CLEARANCE_M: f64 = 0.14;
/// Where distractors are placed: the part of the table the overview camera sees, metres.
const AREA_X_M: Range = [0.02, 0.42];
const AREA_Y_M: Range = [-0.27, 0.27];

/// A domain's `realism` knobs (each range sampled per episode). A knob left out of a domain
/// file is neutral (no noise, blur or distortion, gains of 1, a plain table, no distractor,
/// no tint), so that a file may set one effect alone, e.g. `realism = { distractors = [2, 4] }`.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Realism {
    /// Standard deviation of per-pixel sensor noise, grey levels of 255.
    pub noise_std: Range,
    /// Gaussian blur, pixels of the 96-pixel image.
    pub blur_px: Range,
    /// Exposure gain.
    pub exposure: Range,
    /// Gamma of the tone curve.
    pub gamma: Range,
    /// Red and blue gains (green is 1), each sampled.
    pub white_balance: Range,
    /// Radial distortion coefficient k1 (negative: barrel).
    pub distortion_k1: Range,
    /// The table has a cloth texture (MuJoCo's built-in checker with random marks) under
    /// its colour.
    pub table_texture: bool,
    /// How many distractor objects stand on the table, `[min, max]`, at most 4.
    pub distractors: [u32; 2],
    /// Which distractors may stand there, in this order: 0 the box, 1 the mug, 2 the ball, 3
    /// the pen (empty: all four). A training domain can leave some out, to measure clutter
    /// that training never showed.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub distractor_kinds: Vec<u32>,
    /// The arm's printed parts' colour is multiplied by this tint (per channel, plus the
    /// domain's colour jitter).
    pub arm_tint_rgb: [f64; 3],
}

impl Default for Realism {
    fn default() -> Self {
        Self {
            noise_std: [0.0, 0.0],
            blur_px: [0.0, 0.0],
            exposure: [1.0, 1.0],
            gamma: [1.0, 1.0],
            white_balance: [1.0, 1.0],
            distortion_k1: [0.0, 0.0],
            table_texture: false,
            distractors: [0, 0],
            distractor_kinds: Vec::new(),
            arm_tint_rgb: [1.0, 1.0, 1.0],
        }
    }
}

impl Realism {
    pub(crate) fn validate(&self) -> Result<(), String> {
        for (name, [lo, hi]) in [
            ("noise_std", self.noise_std),
            ("blur_px", self.blur_px),
            ("exposure", self.exposure),
            ("gamma", self.gamma),
            ("white_balance", self.white_balance),
            ("distortion_k1", self.distortion_k1),
        ] {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return Err(format!("realism.{name} must be [lo, hi] with lo ≤ hi"));
            }
        }
        if self.noise_std[0] < 0.0 || self.blur_px[0] < 0.0 {
            return Err("realism.noise_std and blur_px must be ≥ 0".into());
        }
        if self.exposure[0] <= 0.0 || self.gamma[0] <= 0.0 || self.white_balance[0] <= 0.0 {
            return Err("realism.exposure, gamma and white_balance must be > 0".into());
        }
        if self.distortion_k1[0] < -0.4 || self.distortion_k1[1] > 0.4 {
            return Err("realism.distortion_k1 must be within ±0.4".into());
        }
        let [lo, hi] = self.distractors;
        if lo > hi || hi as usize > DISTRACTORS {
            return Err(format!(
                "realism.distractors must be [min, max] with min ≤ max ≤ {DISTRACTORS}"
            ));
        }
        let kinds = &self.distractor_kinds;
        if kinds
            .iter()
            .enumerate()
            .any(|(i, &k)| k as usize >= DISTRACTORS || kinds[..i].contains(&k))
        {
            return Err(format!(
                "realism.distractor_kinds must list distinct distractors below {DISTRACTORS}"
            ));
        }
        if self.arm_tint_rgb.iter().any(|c| !(0.0..=1.5).contains(c)) {
            return Err("realism.arm_tint_rgb must be within [0, 1.5]".into());
        }
        Ok(())
    }
}

/// One distractor's place on the table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Placed {
    /// Which distractor body (`distractor_K`).
    pub kind: usize,
    pub xy: [f64; 2],
    pub yaw_rad: f64,
    pub rgb: [f64; 3],
}

/// One episode's draw of the realism knobs.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct RealismSample {
    pub effects: CameraEffects,
    pub table_texture: bool,
    pub distractors: Vec<Placed>,
    pub arm_tint: [f64; 3],
}

fn clear_of(xy: [f64; 2], centre: [f64; 2], half: f64) -> bool {
    (xy[0] - centre[0]).abs() > half || (xy[1] - centre[1]).abs() > half
}

/// Draws one episode's realism (after every other knob, so that a domain without it draws
/// exactly as before).
pub(crate) fn sample(
    r: &Realism,
    task: &Task,
    colour_jitter: f64,
    rng: &mut EpisodeRng,
) -> RealismSample {
    let effects = CameraEffects {
        noise_std: rng.uniform(r.noise_std),
        blur_px: rng.uniform(r.blur_px),
        exposure: rng.uniform(r.exposure),
        gamma: rng.uniform(r.gamma),
        white_balance: [
            rng.uniform(r.white_balance),
            1.0,
            rng.uniform(r.white_balance),
        ],
        k1: rng.uniform(r.distortion_k1),
        noise_seed: (rng.uniform([0.0, 1.0]) * u32::MAX as f64) as u64,
    };
    let count = rng
        .uniform([
            f64::from(r.distractors[0]),
            f64::from(r.distractors[1]) + 0.999,
        ])
        .floor() as usize;
    let half = task.position_range_m + CLEARANCE_M;
    let kinds: Vec<usize> = if r.distractor_kinds.is_empty() {
        (0..DISTRACTORS).collect()
    } else {
        r.distractor_kinds.iter().map(|&k| k as usize).collect()
    };
    let mut distractors: Vec<Placed> = Vec::new();
    for _ in 0..200 {
        if distractors.len() >= count.min(kinds.len()) {
            break;
        }
        let xy = [rng.uniform(AREA_X_M), rng.uniform(AREA_Y_M)];
        let yaw_rad = rng.uniform([0.0, std::f64::consts::TAU]);
        let rgb = [
            rng.uniform([0.1, 0.95]),
            rng.uniform([0.1, 0.95]),
            rng.uniform([0.1, 0.95]),
        ];
        let ok = clear_of(xy, task.cube_nominal_xy_m, half)
            && clear_of(xy, task.target_nominal_xy_m, half)
            && xy[0].hypot(xy[1]) > BASE_CLEARANCE_M
            && distractors
                .iter()
                .all(|d| (d.xy[0] - xy[0]).hypot(d.xy[1] - xy[1]) > 0.08);
        if ok {
            let kind = kinds[distractors.len()];
            distractors.push(Placed {
                kind,
                xy,
                yaw_rad,
                rgb,
            });
        }
    }
    let arm_tint = r
        .arm_tint_rgb
        .map(|c| (c + rng.jitter(colour_jitter)).clamp(0.0, 1.5));
    RealismSample {
        effects,
        table_texture: r.table_texture,
        distractors,
        arm_tint,
    }
}

/// The parts of the scene realism changes, and how they look without it.
#[derive(Debug, Clone)]
pub(crate) struct SceneParts {
    table_geom: usize,
    table_mat: usize,
    textured_mat: usize,
    distractor_geoms: [usize; DISTRACTORS],
    distractor_mocaps: [usize; DISTRACTORS],
    /// Where a distractor waits, unseen, in a domain without realism.
    parked: [[f64; 3]; DISTRACTORS],
    heights: [f64; DISTRACTORS],
    /// The arm's materials and their colours as the model has them.
    arm_mats: Vec<(usize, [f32; 4])>,
}

impl SceneParts {
    pub(crate) fn find(m: &MjModel) -> Result<Self, SimError> {
        let missing = |kind: &'static str, name: String| SimError::Model {
            path: "assets/scene.xml".into(),
            message: format!("no {kind} `{name}`"),
        };
        let mat = |n: &str| {
            m.material(n)
                .map(|x| x.id)
                .ok_or_else(|| missing("material", n.into()))
        };
        let mut distractor_geoms = [0; DISTRACTORS];
        let mut distractor_mocaps = [0; DISTRACTORS];
        let mut parked = [[0.0; 3]; DISTRACTORS];
        let mut heights = [0.0; DISTRACTORS];
        for k in 0..DISTRACTORS {
            let name = format!("distractor_{k}");
            let geom = m
                .geom(&name)
                .ok_or_else(|| missing("geom", name.clone()))?
                .id;
            let body = m
                .body(&name)
                .ok_or_else(|| missing("body", name.clone()))?
                .id;
            distractor_mocaps[k] = usize::try_from(m.body_mocapid()[body])
                .map_err(|_| missing("mocap body", name.clone()))?;
            distractor_geoms[k] = geom;
            parked[k] = m.body_pos()[body];
            // Resting on the table: the geom's half height (its bounding box's z).
            heights[k] = m.geom_aabb()[geom][5];
        }
        let scene_mats = ["table", "table_textured", "cube", "target"];
        let arm_mats = (0..m.mat_rgba().len())
            .filter(|&i| {
                m.id_to_name(MjtObjBase::mjOBJ_MATERIAL, i)
                    .is_some_and(|n| !scene_mats.contains(&n))
            })
            .map(|i| (i, m.mat_rgba()[i]))
            .collect();
        Ok(Self {
            table_geom: m
                .geom("table")
                .ok_or_else(|| missing("geom", "table".into()))?
                .id,
            table_mat: mat("table")?,
            textured_mat: mat("table_textured")?,
            distractor_geoms,
            distractor_mocaps,
            parked,
            heights,
            arm_mats,
        })
    }

    /// Sets the scene for an episode: with `sample`, its texture, distractors and tint; without,
    /// the scene as it is without realism. `table_rgb` is the episode's table colour. Call after
    /// the data's reset, before `forward`.
    pub(crate) fn apply(
        &self,
        data: &mut MjData<Box<MjModel>>,
        sample: Option<&RealismSample>,
        table_rgb: [f32; 4],
    ) {
        {
            // SAFETY: only values inside existing, fixed-size arrays change (one geom's
            // material index, to another existing material; material and geom colours); no
            // size, count or address table of the model changes.
            let model = unsafe { data.model_mut() };
            let textured = sample.is_some_and(|s| s.table_texture);
            let matid = if textured {
                self.textured_mat
            } else {
                self.table_mat
            };
            unsafe { model.geom_matid_mut()[self.table_geom] = matid as i32 };
            model.mat_rgba_mut()[self.textured_mat] = table_rgb;
            for &(i, rgba) in &self.arm_mats {
                let tint = sample.map_or([1.0; 3], |s| s.arm_tint);
                model.mat_rgba_mut()[i] = [
                    rgba[0] * tint[0] as f32,
                    rgba[1] * tint[1] as f32,
                    rgba[2] * tint[2] as f32,
                    rgba[3],
                ];
            }
            if let Some(s) = sample {
                for d in &s.distractors {
                    let g = self.distractor_geoms[d.kind];
                    model.geom_rgba_mut()[g] =
                        [d.rgb[0] as f32, d.rgb[1] as f32, d.rgb[2] as f32, 1.0];
                }
            }
        }
        for k in 0..DISTRACTORS {
            let placed = sample.and_then(|s| s.distractors.iter().find(|d| d.kind == k));
            let (pos, yaw) = match placed {
                Some(d) => ([d.xy[0], d.xy[1], self.heights[k]], d.yaw_rad),
                None => (self.parked[k], 0.0),
            };
            let m = self.distractor_mocaps[k];
            data.mocap_pos_mut()[m] = pos;
            data.mocap_quat_mut()[m] = [(yaw / 2.0).cos(), 0.0, 0.0, (yaw / 2.0).sin()];
        }
    }
}

#[cfg(test)]
mod tests;
