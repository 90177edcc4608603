use mujoco_rs::prelude::*;

use pfp_api::ARM_JOINTS;

use crate::SimError;

/// Names of the five arm joints (their actuators carry the same names), base to wrist.
pub const ARM_JOINT_NAMES: [&str; ARM_JOINTS] = [
    "shoulder_pan",
    "shoulder_lift",
    "elbow_flex",
    "wrist_flex",
    "wrist_roll",
];

/// Indices into the model that the benchmark uses, looked up once by name.
#[derive(Debug, Clone)]
pub(crate) struct Ids {
    pub arm_qpos: [usize; ARM_JOINTS],
    pub arm_dof: [usize; ARM_JOINTS],
    pub arm_ctrl_range: [[f64; 2]; ARM_JOINTS],
    pub gripper_qpos: usize,
    pub cube_qpos: usize,
    pub cube_body: usize,
    pub cube_geom: usize,
    pub gripper_body: usize,
    pub site: usize,
    pub camera: usize,
    pub light: usize,
    pub cube_mat: usize,
    pub table_mat: usize,
    pub target_mat: usize,
    pub target_mocap: usize,
    pub grasp_weld: usize,
    /// The fingertip contact pads: the fixed jaw's, then the moving jaw's (box geoms).
    pub pads: [usize; 2],
    /// The grasp point (between the fingertip pads at a 40 mm opening) in the site frame.
    pub grasp_offset: [f64; 3],
}

fn missing(kind: &'static str, name: &str) -> SimError {
    SimError::MissingName {
        kind,
        name: name.to_owned(),
    }
}

impl Ids {
    pub(crate) fn find(data: &mut MjData<Box<MjModel>>) -> Result<Self, SimError> {
        let mut ids = Self::by_name(data.model())?;
        ids.grasp_offset = grasp_offset(&ids, data);
        Ok(ids)
    }

    /// The grasp point between the fingertips, world frame (the benchmark's `p_ee`).
    pub(crate) fn grasp_point(&self, data: &MjData<Box<MjModel>>) -> [f64; 3] {
        let p = data.site_xpos()[self.site];
        let r = data.site_xmat()[self.site];
        let o = self.grasp_offset;
        std::array::from_fn(|i| p[i] + r[3 * i] * o[0] + r[3 * i + 1] * o[1] + r[3 * i + 2] * o[2])
    }

    /// The gripper's approach axis (the site's x axis), world frame.
    pub(crate) fn approach_axis(&self, data: &MjData<Box<MjModel>>) -> [f64; 3] {
        let r = data.site_xmat()[self.site];
        [r[0], r[3], r[6]]
    }

    fn by_name(m: &MjModel) -> Result<Self, SimError> {
        let joint = |n: &str| m.joint(n).map(|j| j.id).ok_or_else(|| missing("joint", n));
        let qposadr = |n: &str| joint(n).map(|id| m.jnt_qposadr()[id] as usize);
        let dofadr = |n: &str| joint(n).map(|id| m.jnt_dofadr()[id] as usize);
        let body = |n: &str| m.body(n).map(|b| b.id).ok_or_else(|| missing("body", n));
        let geom = |n: &str| m.geom(n).map(|g| g.id).ok_or_else(|| missing("geom", n));
        let mat = |n: &str| {
            m.material(n)
                .map(|g| g.id)
                .ok_or_else(|| missing("material", n))
        };
        let mut arm_qpos = [0; ARM_JOINTS];
        let mut arm_dof = [0; ARM_JOINTS];
        let mut arm_ctrl_range = [[0.0; 2]; ARM_JOINTS];
        for (i, name) in ARM_JOINT_NAMES.iter().enumerate() {
            arm_qpos[i] = qposadr(name)?;
            arm_dof[i] = dofadr(name)?;
            let act = m.actuator(name).ok_or_else(|| missing("actuator", name))?;
            if act.id != i {
                return Err(missing("actuator in arm order", name));
            }
            arm_ctrl_range[i] = m.actuator_ctrlrange()[i];
        }
        let target_body = body("target")?;
        let target_mocap = usize::try_from(m.body_mocapid()[target_body])
            .map_err(|_| missing("mocap body", "target"))?;
        let ids = Self {
            arm_qpos,
            arm_dof,
            arm_ctrl_range,
            gripper_qpos: qposadr("gripper")?,
            cube_qpos: qposadr("cube")?,
            cube_body: body("cube")?,
            cube_geom: geom("cube")?,
            gripper_body: body("gripper")?,
            site: m
                .site("gripperframe")
                .map(|s| s.id)
                .ok_or_else(|| missing("site", "gripperframe"))?,
            camera: m
                .camera("overview")
                .map(|c| c.id)
                .ok_or_else(|| missing("camera", "overview"))?,
            light: m
                .light("key")
                .map(|l| l.id)
                .ok_or_else(|| missing("light", "key"))?,
            cube_mat: mat("cube")?,
            table_mat: mat("table")?,
            target_mat: mat("target")?,
            target_mocap,
            grasp_weld: m
                .equality("grasp")
                .map(|e| e.id)
                .ok_or_else(|| missing("equality", "grasp"))?,
            pads: [geom("fixed_jaw_pad")?, geom("moving_jaw_pad")?],
            grasp_offset: [0.0; 3],
        };
        Ok(ids)
    }
}

/// Midpoint of the two fingertip pads with the jaws 40 mm apart, in the gripperframe site frame.
fn grasp_offset(ids: &Ids, data: &mut MjData<Box<MjModel>>) -> [f64; 3] {
    let [pad_a, pad_b] = ids.pads;
    data.qpos_mut()[ids.gripper_qpos] = 0.46;
    data.forward();
    let (a, b) = (data.geom_xpos()[pad_a], data.geom_xpos()[pad_b]);
    let mid: [f64; 3] = std::array::from_fn(|i| 0.5 * (a[i] + b[i]));
    let p = data.site_xpos()[ids.site];
    let r = data.site_xmat()[ids.site];
    let d = [mid[0] - p[0], mid[1] - p[1], mid[2] - p[2]];
    // Site frame coordinates: R^T d, with R row-major.
    std::array::from_fn(|j| r[j] * d[0] + r[3 + j] * d[1] + r[6 + j] * d[2])
}
