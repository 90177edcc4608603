//! The joints of the simulator's SO-101 model (`so101_new_calib.xml`): what the model is,
//! not what any arm's hardware holds. The drivers map a calibrated arm onto these ranges;
//! a test of the app checks them against the MJCF that the simulator loads.

/// Joint ranges of the simulator's SO-101 model, radians, motor order (shoulder_pan,
/// shoulder_lift, elbow_flex, wrist_flex, wrist_roll, gripper).
pub const MODEL_RANGES_RAD: [[f64; 2]; 6] = [
    [-1.919_862_177_193_761_6, 1.919_862_177_193_763_4],
    [-1.745_329_251_994_322_4, 1.745_329_251_994_336_6],
    [-1.69, 1.69],
    [-1.658_062_849_455_692_8, 1.658_062_729_333_533_5],
    [-2.743_847_296_999_249_3, 2.841_206_309_382_605],
    [-0.174_532_977_627_785_86, 1.745_329_199_565_976_5],
];
