//! The cube as the operator measured it, for a desk domain (`pfp domain from-camera
//! --cube-edge-mm --cube-mass-g`).
//!
//! A snapshot says little about the cube's size and nothing about its mass, but a ruler and a
//! kitchen scale do. The size matters: a policy fitted to a 30 mm cube misses grasps of a
//! 35 mm one even when it sees the scene well. A measured value is randomised by the
//! tolerance of the measurement (±1 mm of edge, ±10 % of mass); a knob not given stays the
//! base domain's. Friction, which neither tool measures, always stays the base's.

use pfp_sim::Domain;

/// Half-width of the randomisation around a measured edge length: a ruler's millimetre.
pub const EDGE_TOLERANCE_MM: f64 = 1.0;
/// Relative half-width of the randomisation around a measured mass.
pub const MASS_TOLERANCE: f64 = 0.1;

/// What the operator measured of the cube; `None` keeps the base domain's knob.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MeasuredCube {
    /// Edge length in millimetres.
    pub edge_mm: Option<f64>,
    /// Mass in grams.
    pub mass_g: Option<f64>,
}

impl MeasuredCube {
    /// Sets the domain's cube size and mass from the measurements, each randomised by its
    /// tolerance. A value that is not a positive number, or that the simulator's domain
    /// cannot hold, is an error naming it.
    pub fn apply(&self, domain: &mut Domain) -> anyhow::Result<()> {
        if let Some(edge) = self.edge_mm {
            anyhow::ensure!(
                edge.is_finite() && edge > 2.0 * EDGE_TOLERANCE_MM,
                "a cube edge of {edge} mm (--cube-edge-mm): it must be more than {} mm",
                2.0 * EDGE_TOLERANCE_MM
            );
            let half = |mm: f64| mm / 2.0 * 1e-3;
            domain.cube_half_size_m = [
                half(edge - EDGE_TOLERANCE_MM),
                half(edge + EDGE_TOLERANCE_MM),
            ];
        }
        if let Some(mass) = self.mass_g {
            anyhow::ensure!(
                mass.is_finite() && mass > 0.0,
                "a cube mass of {mass} g (--cube-mass-g): it must be a positive number of grams"
            );
            let kg = mass * 1e-3;
            domain.cube_mass_kg = [kg * (1.0 - MASS_TOLERANCE), kg * (1.0 + MASS_TOLERANCE)];
        }
        domain
            .validate()
            .map_err(|m| anyhow::anyhow!("the measured cube is outside the simulator's range: {m}"))
    }

    /// One line for the domain file's header: what was measured and what the base kept.
    pub fn note(&self, base: &str) -> String {
        let edge = match self.edge_mm {
            Some(e) => format!("cube edge measured {e} mm (±{EDGE_TOLERANCE_MM} mm)"),
            None => format!("cube size from `{base}`"),
        };
        let mass = match self.mass_g {
            Some(m) => format!("mass measured {m} g (±{:.0} %)", MASS_TOLERANCE * 100.0),
            None => format!("mass from `{base}`"),
        };
        format!("{edge}, {mass}, friction from `{base}`")
    }
}

/// The domain's cube knobs in the operator's units: `cube edge 34.0–36.0 mm, mass 81–99 g`.
pub fn summary(domain: &Domain) -> String {
    format!(
        "cube edge {:.1}–{:.1} mm, mass {:.0}–{:.0} g",
        domain.cube_half_size_m[0] * 2e3,
        domain.cube_half_size_m[1] * 2e3,
        domain.cube_mass_kg[0] * 1e3,
        domain.cube_mass_kg[1] * 1e3
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn train() -> Domain {
        let paths = pfp_sim::SimPaths::under(&pfp_deploy::paths::repo_root());
        pfp_sim::DomainSet::load(&paths.domains)
            .expect("domains")
            .get("train")
            .expect("train")
            .clone()
    }

    #[test]
    fn measurements_set_the_cube_and_nothing_else() {
        let base = train();
        let mut d = base.clone();
        MeasuredCube {
            edge_mm: Some(35.0),
            mass_g: Some(90.0),
        }
        .apply(&mut d)
        .expect("apply");
        let close = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).abs() + (a[1] - b[1]).abs() < 1e-12;
        assert!(
            close(d.cube_half_size_m, [0.017, 0.018]),
            "{:?}",
            d.cube_half_size_m
        );
        assert!(
            close(d.cube_mass_kg, [0.081, 0.099]),
            "{:?}",
            d.cube_mass_kg
        );
        assert_eq!(d.cube_friction, base.cube_friction);
        let restored = Domain {
            cube_half_size_m: base.cube_half_size_m,
            cube_mass_kg: base.cube_mass_kg,
            ..d.clone()
        };
        assert_eq!(restored, base);
        assert_eq!(summary(&d), "cube edge 34.0–36.0 mm, mass 81–99 g");
        // Nothing measured: the base unchanged.
        let mut same = base.clone();
        MeasuredCube::default().apply(&mut same).expect("apply");
        assert_eq!(same, base);
    }

    #[test]
    fn bad_measurements_are_clear_errors() {
        for (cube, says) in [
            (
                MeasuredCube {
                    edge_mm: Some(-3.0),
                    mass_g: None,
                },
                "--cube-edge-mm",
            ),
            (
                MeasuredCube {
                    edge_mm: Some(f64::NAN),
                    mass_g: None,
                },
                "--cube-edge-mm",
            ),
            (
                MeasuredCube {
                    edge_mm: None,
                    mass_g: Some(0.0),
                },
                "--cube-mass-g",
            ),
            (
                MeasuredCube {
                    edge_mm: Some(500.0),
                    mass_g: None,
                },
                "simulator's range",
            ),
        ] {
            let mut d = train();
            let e = cube.apply(&mut d).expect_err("bad cube").to_string();
            assert!(e.contains(says), "{e}");
        }
    }
}
