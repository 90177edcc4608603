//! The gripper's closing volume: the space between the two fingertip pads, which a cube's centre
//! must occupy for a grasp to hold it.

use mujoco_rs::prelude::*;
use nalgebra::Vector3;

use crate::ids::Ids;

/// The two pads in the world frame, described in the fixed pad's box frame: `across` points
/// from the fixed pad toward the moving one, `lateral` and `along` (along the fingers) span the
/// pad's face.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Jaws {
    fixed_centre: Vector3<f64>,
    across: Vector3<f64>,
    lateral: Vector3<f64>,
    along: Vector3<f64>,
    /// The fixed pad's half thickness (across), metres.
    fixed_half_thickness: f64,
    /// Where both pads' faces overlap, seen across: `[lo, hi]` intervals, lateral then along,
    /// in metres from the fixed pad's centre.
    overlap: [[f64; 2]; 2],
    /// Distance from the fixed pad's centre to the moving pad's inner face, across, metres.
    moving_face: f64,
}

impl Jaws {
    /// The pads of the current simulator state.
    pub(crate) fn of(data: &MjData<Box<MjModel>>, ids: &Ids) -> Self {
        let [fixed, moving] = ids.pads;
        let size = data.model().geom_size();
        let fixed_centre = Vector3::from(data.geom_xpos()[fixed]);
        let moving_centre = Vector3::from(data.geom_xpos()[moving]);
        let m = data.geom_xmat()[fixed];
        // Box axes are the columns of the row-major rotation matrix.
        let axis = |j: usize| Vector3::new(m[j], m[3 + j], m[6 + j]);
        let mut across = axis(0);
        if across.dot(&(moving_centre - fixed_centre)) < 0.0 {
            across = -across;
        }
        let (lateral, along) = (axis(1), axis(2));
        let (fh, mh) = (size[fixed], size[moving]);
        // The moving pad's face (its own lateral and along axes), projected on the fixed pad's.
        let mm = data.geom_xmat()[moving];
        let maxis = |j: usize| Vector3::new(mm[j], mm[3 + j], mm[6 + j]);
        let rel = moving_centre - fixed_centre;
        let overlap = [(lateral, fh[1]), (along, fh[2])].map(|(u, half)| {
            let reach = (1..3).map(|k| u.dot(&maxis(k)).abs() * mh[k]).sum::<f64>();
            let c = u.dot(&rel);
            [(-half).max(c - reach), half.min(c + reach)]
        });
        Self {
            fixed_centre,
            across,
            lateral,
            along,
            fixed_half_thickness: fh[0],
            overlap,
            moving_face: across.dot(&rel) - mh[0],
        }
    }

    /// Width across the pads of a cube with half edge `half` and orientation `xmat` (row-major
    /// rotation matrix), metres.
    pub(crate) fn width_across(&self, half: f64, xmat: [f64; 9]) -> f64 {
        let m = xmat;
        let n = self.across;
        (0..3)
            .map(|j| (m[j] * n.x + m[3 + j] * n.y + m[6 + j] * n.z).abs())
            .sum::<f64>()
            * 2.0
            * half
    }

    /// Gap between the pads' inner faces, metres.
    pub(crate) fn opening_m(&self) -> f64 {
        self.moving_face - self.fixed_half_thickness
    }

    /// A world point in pad coordinates `[across, lateral, along]`, across measured from the
    /// fixed pad's inner face.
    pub(crate) fn local(&self, p: [f64; 3]) -> [f64; 3] {
        let d = Vector3::from(p) - self.fixed_centre;
        [
            self.across.dot(&d) - self.fixed_half_thickness,
            self.lateral.dot(&d),
            self.along.dot(&d),
        ]
    }

    /// Whether `p` lies in the closing volume: between the pads' inner faces across, and where
    /// both pads' faces overlap laterally and along the fingers.
    pub(crate) fn contains(&self, p: [f64; 3]) -> bool {
        let [x, y, z] = self.local(p);
        let [lat, along] = self.overlap;
        (0.0..=self.opening_m()).contains(&x)
            && (lat[0]..=lat[1]).contains(&y)
            && (along[0]..=along[1]).contains(&z)
    }

    /// The pads' overlap, `[lo, hi]` lateral then along, from the fixed pad's centre, metres.
    pub(crate) fn overlap(&self) -> [[f64; 2]; 2] {
        self.overlap
    }

    /// The point `across_m` from the fixed pad's inner face, on the fixed pad's centre line,
    /// world frame (where the oracle wants the cube centre before it closes).
    pub(crate) fn point_across(&self, across_m: f64) -> [f64; 3] {
        (self.fixed_centre + self.across * (self.fixed_half_thickness + across_m)).into()
    }
}
