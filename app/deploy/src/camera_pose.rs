//! Solving a camera's pose and field of view from known world points and where they appear in
//! the image (the camera calibration tool). Square pixels and the principal point at the image
//! centre, as [`PinholeCamera`] models them.
//!
//! 1. Initial guess from the points on the table plane (z = 0, at least 4): the plane-to-image
//!    homography (normalised DLT), the focal length from the orthogonality of its first two
//!    columns, then the pose from the homography (as in Zhang's method, one view).
//! 2. Levenberg–Marquardt on all points (any height): rotation, translation and log focal
//!    length, minimising the reprojection error in pixels.

use nalgebra::{
    DMatrix, Isometry3, Matrix3, Rotation3, SMatrix, SVector, Translation3, UnitQuaternion, Vector3,
};

use super::PinholeCamera;

/// A known world point (metres) and where it was seen (pixels, origin top-left).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PointPair {
    pub world: [f64; 3],
    pub pixel: [f64; 2],
}

/// The solved camera with how well it fits.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraFit {
    pub camera: PinholeCamera,
    /// Root-mean-square reprojection error, pixels.
    pub rms_px: f64,
    /// Reprojection error of each point, pixels.
    pub errors_px: Vec<f64>,
}

/// Why a pose could not be solved.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PoseError {
    #[error("{0} points on the table plane (z = 0) are needed for the initial guess, {1} given")]
    TooFewPlanePoints(usize, usize),
    #[error("the table points are (nearly) on one line: spread them over the table")]
    Degenerate,
    #[error("the solution puts the points behind the camera: check the point order")]
    BehindCamera,
}

/// Camera-frame change between OpenGL (y up, looking −z) and computer vision (y down, +z).
fn gl_from_cv() -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0))
}

/// Pose parameters: world → camera (vision convention) rotation and translation, log focal.
#[derive(Debug, Clone, Copy)]
struct Params {
    cam_from_world: Rotation3<f64>,
    t: Vector3<f64>,
    log_f: f64,
}

impl Params {
    fn project(&self, world: &[f64; 3], cx: f64, cy: f64) -> Option<[f64; 2]> {
        let p = self.cam_from_world * Vector3::from(*world) + self.t;
        if p.z <= 1e-9 {
            return None;
        }
        let f = self.log_f.exp();
        Some([cx + f * p.x / p.z, cy + f * p.y / p.z])
    }

    fn residuals(&self, pairs: &[PointPair], cx: f64, cy: f64) -> Option<Vec<f64>> {
        let mut r = Vec::with_capacity(2 * pairs.len());
        for p in pairs {
            let [u, v] = self.project(&p.world, cx, cy)?;
            r.push(u - p.pixel[0]);
            r.push(v - p.pixel[1]);
        }
        Some(r)
    }

    fn perturbed(&self, d: &SVector<f64, 7>) -> Self {
        let w = Vector3::new(d[0], d[1], d[2]);
        Self {
            cam_from_world: Rotation3::new(w) * self.cam_from_world,
            t: self.t + Vector3::new(d[3], d[4], d[5]),
            log_f: self.log_f + d[6],
        }
    }

    fn camera(&self, height: u32) -> PinholeCamera {
        let f = self.log_f.exp();
        let world_from_cv = self.cam_from_world.inverse();
        let position = -(world_from_cv * self.t);
        let rot = world_from_cv.matrix() * gl_from_cv();
        let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix(&rot));
        PinholeCamera {
            world_from_camera: Isometry3::from_parts(Translation3::from(position), rotation),
            fovy_rad: 2.0 * (0.5 * f64::from(height) / f).atan(),
        }
    }
}

/// Solves the camera of a `width × height` image from at least 4 table points (z = 0) and
/// any number of other known points. With `fovy_rad` (from the camera's data sheet) the field
/// of view is held fixed: one view of a flat target determines the pose along the optical axis
/// and the field of view only together, so a known field of view makes the pose much firmer.
pub fn solve_camera(
    pairs: &[PointPair],
    width: u32,
    height: u32,
    fovy_rad: Option<f64>,
) -> Result<CameraFit, PoseError> {
    let (cx, cy) = (0.5 * f64::from(width), 0.5 * f64::from(height));
    let plane: Vec<&PointPair> = pairs.iter().filter(|p| p.world[2].abs() < 1e-9).collect();
    if plane.len() < 4 {
        return Err(PoseError::TooFewPlanePoints(4, plane.len()));
    }
    let mut params = initial_guess(&plane, cx, cy, f64::from(height))?;
    let fixed_f = fovy_rad.map(|fov| (0.5 * f64::from(height) / (0.5 * fov).tan()).ln());
    if let Some(log_f) = fixed_f {
        params = refit_with_focal(&plane, cx, cy, log_f)?;
    }
    let mut cost = sum_sq(
        &params
            .residuals(pairs, cx, cy)
            .ok_or(PoseError::BehindCamera)?,
    );
    let mut lambda = 1e-3;
    for _ in 0..200 {
        let r = params
            .residuals(pairs, cx, cy)
            .ok_or(PoseError::BehindCamera)?;
        let n = r.len();
        let mut jac = DMatrix::<f64>::zeros(n, 7);
        for k in 0..7 {
            let mut d = SVector::<f64, 7>::zeros();
            let h = 1e-6;
            d[k] = h;
            let Some(rp) = params.perturbed(&d).residuals(pairs, cx, cy) else {
                continue;
            };
            for i in 0..n {
                jac[(i, k)] = (rp[i] - r[i]) / h;
            }
        }
        if fixed_f.is_some() {
            jac.column_mut(6).fill(0.0);
        }
        let jt = jac.transpose();
        let mut jtj: SMatrix<f64, 7, 7> = (&jt * &jac).fixed_view::<7, 7>(0, 0).into_owned();
        if fixed_f.is_some() {
            jtj[(6, 6)] = 1.0;
        }
        let g: SVector<f64, 7> = (&jt * nalgebra::DVector::from_vec(r))
            .fixed_rows::<7>(0)
            .into_owned();
        let mut improved = false;
        for _ in 0..10 {
            let mut a = jtj;
            for k in 0..7 {
                a[(k, k)] *= 1.0 + lambda;
                a[(k, k)] += 1e-12;
            }
            let Some(step) = a.lu().solve(&(-g)) else {
                lambda *= 10.0;
                continue;
            };
            let candidate = params.perturbed(&step);
            if let Some(rc) = candidate.residuals(pairs, cx, cy) {
                let c = sum_sq(&rc);
                if c < cost {
                    let converged = cost - c < 1e-12 * cost.max(1e-12) || step.norm() < 1e-12;
                    params = candidate;
                    cost = c;
                    lambda = (lambda / 10.0).max(1e-12);
                    improved = !converged;
                    break;
                }
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    let r = params
        .residuals(pairs, cx, cy)
        .ok_or(PoseError::BehindCamera)?;
    let errors_px: Vec<f64> = r.chunks_exact(2).map(|e| e[0].hypot(e[1])).collect();
    let rms_px = (sum_sq(&r) / pairs.len() as f64).sqrt();
    Ok(CameraFit {
        camera: params.camera(height),
        rms_px,
        errors_px,
    })
}

/// Smallest over largest eigenvalue of the points' 2×2 covariance (0 for points on a line).
fn spread_ratio(pts: &[[f64; 2]]) -> f64 {
    let n = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p[0]).sum::<f64>() / n,
        pts.iter().map(|p| p[1]).sum::<f64>() / n,
    );
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in pts {
        let (dx, dy) = (p[0] - mx, p[1] - my);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    let tr = sxx + syy;
    let det = sxx * syy - sxy * sxy;
    let disc = (0.25 * tr * tr - det).max(0.0).sqrt();
    let (hi, lo) = (0.5 * tr + disc, 0.5 * tr - disc);
    if hi <= 0.0 { 0.0 } else { lo / hi }
}

fn sum_sq(r: &[f64]) -> f64 {
    r.iter().map(|v| v * v).sum()
}

/// The homography pose again, with a given focal length.
fn refit_with_focal(
    plane: &[&PointPair],
    cx: f64,
    cy: f64,
    log_f: f64,
) -> Result<Params, PoseError> {
    let h = homography(plane, cx, cy)?;
    pose_from_homography(&h, log_f.exp())
}

/// Homography-based pose and focal length from table points.
fn initial_guess(plane: &[&PointPair], cx: f64, cy: f64, height: f64) -> Result<Params, PoseError> {
    let hm = homography(plane, cx, cy)?;
    // Focal length: K⁻¹h1 ⟂ K⁻¹h2 and |K⁻¹h1| = |K⁻¹h2| with K = diag(f, f, 1).
    let (h1, h2) = (hm.column(0), hm.column(1));
    let mut f2 = Vec::new();
    let den = h1[2] * h2[2];
    if den.abs() > 1e-12 {
        f2.push(-(h1[0] * h2[0] + h1[1] * h2[1]) / den);
    }
    let den = h2[2] * h2[2] - h1[2] * h1[2];
    if den.abs() > 1e-12 {
        f2.push((h1[0] * h1[0] + h1[1] * h1[1] - h2[0] * h2[0] - h2[1] * h2[1]) / den);
    }
    let f = f2
        .into_iter()
        .filter(|v| v.is_finite() && *v > 0.0)
        .map(f64::sqrt)
        .find(|f| *f > 0.05 * height && *f < 50.0 * height)
        // A camera looking straight at the table: no focal length from one view; assume 60°.
        .unwrap_or(0.5 * height / 30f64.to_radians().tan());
    pose_from_homography(&hm, f)
}

/// The plane-to-centred-pixel homography (normalised DLT).
fn homography(plane: &[&PointPair], cx: f64, cy: f64) -> Result<Matrix3<f64>, PoseError> {
    // Normalise both point sets (centroid at 0, mean distance √2) for a stable DLT.
    let norm = |pts: &[[f64; 2]]| -> Matrix3<f64> {
        let n = pts.len() as f64;
        let (mx, my) = (
            pts.iter().map(|p| p[0]).sum::<f64>() / n,
            pts.iter().map(|p| p[1]).sum::<f64>() / n,
        );
        let d = pts
            .iter()
            .map(|p| (p[0] - mx).hypot(p[1] - my))
            .sum::<f64>()
            / n;
        let s = if d > 1e-12 {
            std::f64::consts::SQRT_2 / d
        } else {
            1.0
        };
        Matrix3::new(s, 0.0, -s * mx, 0.0, s, -s * my, 0.0, 0.0, 1.0)
    };
    let world: Vec<[f64; 2]> = plane.iter().map(|p| [p.world[0], p.world[1]]).collect();
    if spread_ratio(&world) < 1e-6 {
        return Err(PoseError::Degenerate);
    }
    let image: Vec<[f64; 2]> = plane
        .iter()
        .map(|p| [p.pixel[0] - cx, p.pixel[1] - cy])
        .collect();
    let (tw, ti) = (norm(&world), norm(&image));
    let mut a = DMatrix::<f64>::zeros(2 * plane.len(), 9);
    for (i, (w, m)) in world.iter().zip(&image).enumerate() {
        let w = tw * Vector3::new(w[0], w[1], 1.0);
        let m = ti * Vector3::new(m[0], m[1], 1.0);
        let (x, y, u, v) = (w.x, w.y, m.x, m.y);
        let rows = [
            [-x, -y, -1.0, 0.0, 0.0, 0.0, u * x, u * y, u],
            [0.0, 0.0, 0.0, -x, -y, -1.0, v * x, v * y, v],
        ];
        for (k, row) in rows.iter().enumerate() {
            for (j, val) in row.iter().enumerate() {
                a[(2 * i + k, j)] = *val;
            }
        }
    }
    let svd = (a.transpose() * &a).symmetric_eigen();
    let (imin, _) = svd
        .eigenvalues
        .iter()
        .enumerate()
        .min_by(|x, y| x.1.total_cmp(y.1))
        .ok_or(PoseError::Degenerate)?;
    let h = svd.eigenvectors.column(imin);
    let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    let ti_inv = ti.try_inverse().ok_or(PoseError::Degenerate)?;
    Ok(ti_inv * hn * tw)
}

/// Pose from a homography and a focal length.
fn pose_from_homography(hm: &Matrix3<f64>, f: f64) -> Result<Params, PoseError> {
    let k_inv = Matrix3::new(1.0 / f, 0.0, 0.0, 0.0, 1.0 / f, 0.0, 0.0, 0.0, 1.0);
    let m = k_inv * hm;
    let scale = 1.0 / m.column(0).norm();
    let mut r1 = m.column(0) * scale;
    let mut r2 = m.column(1) * scale;
    let mut t = m.column(2) * scale;
    if t.z < 0.0 {
        r1 = -r1;
        r2 = -r2;
        t = -t;
    }
    if r1.cross(&r2).norm() < 1e-6 {
        return Err(PoseError::Degenerate);
    }
    let r3 = r1.cross(&r2);
    let rough = Matrix3::from_columns(&[r1.into_owned(), r2.into_owned(), r3]);
    // Nearest rotation (SVD).
    let svd = rough.svd(true, true);
    let (Some(u), Some(vt)) = (svd.u, svd.v_t) else {
        return Err(PoseError::Degenerate);
    };
    let mut rot = u * vt;
    if rot.determinant() < 0.0 {
        rot = -rot;
    }
    Ok(Params {
        cam_from_world: Rotation3::from_matrix_unchecked(rot),
        t: t.into_owned(),
        log_f: f.ln(),
    })
}

/// Projects points with a camera (for drawing the check overlay).
pub fn reproject(
    camera: &PinholeCamera,
    world: &[[f64; 3]],
    width: u32,
    height: u32,
) -> Vec<Option<[f64; 2]>> {
    world
        .iter()
        .map(|w| camera.project(*w, width, height))
        .collect()
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    /// The simulator's overview camera (assets/scene.xml): pos 0.62 0 0.55, xyaxes
    /// 0 1 0 -0.72 0 0.69, fovy 55.
    fn scene_camera() -> PinholeCamera {
        let x = Vector3::new(0.0, 1.0, 0.0);
        let y = Vector3::new(-0.72, 0.0, 0.69).normalize();
        let z = x.cross(&y);
        let m = Matrix3::from_columns(&[x, y, z]);
        let xmat: Vec<f64> = m.transpose().iter().copied().collect();
        PinholeCamera::from_mujoco([0.62, 0.0, 0.55], xmat.try_into().unwrap(), 55.0)
    }

    fn points() -> Vec<[f64; 3]> {
        vec![
            [0.115, -0.1485, 0.0],
            [0.325, -0.1485, 0.0],
            [0.325, 0.1485, 0.0],
            [0.115, 0.1485, 0.0],
            [0.22, -0.1485, 0.0],
            [0.22, 0.1485, 0.0],
            [0.22, 0.09, 0.03],
        ]
    }

    fn pairs(cam: &PinholeCamera, noise_px: f64) -> Vec<PointPair> {
        points()
            .iter()
            .enumerate()
            .map(|(i, w)| {
                let [u, v] = cam.project(*w, 640, 480).unwrap();
                // Deterministic ± noise.
                let s = if i % 2 == 0 { 1.0 } else { -1.0 };
                PointPair {
                    world: *w,
                    pixel: [u + s * noise_px, v - s * noise_px],
                }
            })
            .collect()
    }

    /// Position (m) and rotation (rad) differences of two cameras.
    fn pose_error(a: &PinholeCamera, b: &PinholeCamera) -> (f64, f64) {
        let (a, b) = (a.world_from_camera, b.world_from_camera);
        (
            (a.translation.vector - b.translation.vector).norm(),
            a.rotation.angle_to(&b.rotation),
        )
    }

    #[test]
    fn exact_clicks_recover_the_scene_camera() {
        let truth = scene_camera();
        let fit = solve_camera(&pairs(&truth, 0.0), 640, 480, None).unwrap();
        let (dp, angle) = pose_error(&fit.camera, &truth);
        assert!(dp < 1e-6, "position off by {dp} m");
        assert!(angle < 1e-6, "rotation off by {angle} rad");
        assert!((fit.camera.fovy_rad - truth.fovy_rad).abs() < 1e-6);
        assert!(fit.rms_px < 1e-6);
    }

    #[test]
    fn half_pixel_clicks_draw_points_back_within_two_pixels() {
        let truth = scene_camera();
        let fit = solve_camera(&pairs(&truth, 0.5), 640, 480, None).unwrap();
        assert!(fit.rms_px < 1.0, "{}", fit.rms_px);
        // A point not used in the fit (the nominal target, on the table) lands where the true
        // camera sees it: the overlay is right even where distance and field of view trade off.
        let held_out = [[0.22, -0.09, 0.0], [0.25, 0.05, 0.02]];
        for w in held_out {
            let [u, v] = fit.camera.project(w, 640, 480).unwrap();
            let [tu, tv] = truth.project(w, 640, 480).unwrap();
            assert!(
                (u - tu).hypot(v - tv) < 2.0,
                "{w:?}: ({u}, {v}) vs ({tu}, {tv})"
            );
        }
        let back = reproject(&fit.camera, &points(), 640, 480);
        for (b, p) in back.iter().zip(pairs(&truth, 0.5)) {
            let [u, v] = b.unwrap();
            assert!((u - p.pixel[0]).hypot(v - p.pixel[1]) < 1.5);
        }
    }

    #[test]
    fn a_known_field_of_view_keeps_the_pose_within_centimetres() {
        // One view of an A4-sized target 0.6 m away: a small rotation and a sideways shift
        // look alike, so half-pixel clicks leave centimetres of slack in the position (the
        // overlay, checked above, stays within pixels).
        let truth = scene_camera();
        let fit = solve_camera(&pairs(&truth, 0.5), 640, 480, Some(truth.fovy_rad)).unwrap();
        let (dp, angle) = pose_error(&fit.camera, &truth);
        assert!(dp < 0.04, "position off by {dp} m");
        assert!(angle.to_degrees() < 1.0, "rotation off by {angle} rad");
        assert!(
            (fit.camera.fovy_rad - truth.fovy_rad).abs() < 1e-9,
            "{} {}",
            fit.camera.fovy_rad,
            truth.fovy_rad
        );
    }

    #[test]
    fn too_few_or_collinear_points_are_refused() {
        let truth = scene_camera();
        let p = pairs(&truth, 0.0);
        assert_eq!(
            solve_camera(&p[..3], 640, 480, None).unwrap_err(),
            PoseError::TooFewPlanePoints(4, 3)
        );
        let line: Vec<PointPair> = (0..5)
            .map(|i| {
                let w = [0.1 + 0.05 * f64::from(i), 0.0, 0.0];
                let [u, v] = truth.project(w, 640, 480).unwrap();
                PointPair {
                    world: w,
                    pixel: [u, v],
                }
            })
            .collect();
        assert!(solve_camera(&line, 640, 480, None).is_err());
    }
}
