/// Control rate of the benchmark (and of the app's control loop by default), Hz.
pub const CONTROL_HZ: f64 = 30.0;

/// MuJoCo physics steps per control step; the scene's timestep is `1 / (CONTROL_HZ × SUBSTEPS)`.
pub const SUBSTEPS: usize = 16;

/// The hardened pick-and-place task, as in the seed. Lengths in metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Task {
    /// Nominal cube position on the table (x, y).
    pub cube_nominal_xy_m: [f64; 2],
    /// Nominal target position on the table (x, y).
    pub target_nominal_xy_m: [f64; 2],
    /// Cube and target are each drawn uniformly within ± this of nominal, per axis.
    pub position_range_m: f64,
    /// The cube counts as placed when its centre is this close (in the table plane) to the target.
    pub place_tolerance_m: f64,
    /// Consecutive placed control steps needed for success.
    pub success_hold_steps: u32,
    /// Episode limit, control steps (10 s at 30 Hz).
    pub max_steps: u32,
}

impl Default for Task {
    fn default() -> Self {
        Self {
            cube_nominal_xy_m: [0.22, 0.09],
            target_nominal_xy_m: [0.22, -0.09],
            position_range_m: 0.05,
            place_tolerance_m: 0.045,
            success_hold_steps: 5,
            max_steps: 300,
        }
    }
}
