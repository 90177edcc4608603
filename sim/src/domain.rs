use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::SimError;

/// A closed range `[lo, hi]` sampled uniformly per episode; `lo == hi` fixes the value.
pub type Range = [f64; 2];

/// One simulator domain: every knob that differs between `train` and `target`.
/// All lengths in metres, angles in degrees, colours as linear RGB in `[0, 1]`.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Domain {
    /// Overview camera.
    pub camera: CameraKnobs,
    /// Key light diffuse intensity (grey level), sampled per episode.
    pub light_diffuse: Range,
    /// Key light ambient intensity (grey level), sampled per episode.
    pub light_ambient: Range,
    /// Cube colour.
    pub cube_rgb: [f64; 3],
    /// Table colour.
    pub table_rgb: [f64; 3],
    /// Target marker colour.
    pub target_rgb: [f64; 3],
    /// Per-channel uniform colour jitter added to the three colours above.
    pub color_jitter: f64,
    /// Cube half edge length.
    pub cube_half_size_m: Range,
    /// Cube mass.
    pub cube_mass_kg: Range,
    /// Cube sliding friction coefficient (the cube's friction wins in its contacts).
    pub cube_friction: Range,
    /// The stand-in for a real camera and desk (camera effects, a textured table,
    /// distractors, a tinted arm); absent in the training domains.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub realism: Option<crate::realism::Realism>,
}

/// The overview camera of a domain: where it is, what it looks at, its field of view.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CameraKnobs {
    /// Camera position, world frame.
    pub pos_m: [f64; 3],
    /// Point the optical axis goes through, world frame.
    pub lookat_m: [f64; 3],
    /// Per-axis uniform jitter of the position, per episode.
    pub pos_jitter_m: f64,
    /// Vertical field of view, sampled per episode.
    pub fovy_deg: Range,
}

/// The named domains of a domain file.
#[derive(Debug, Clone)]
pub struct DomainSet {
    domains: BTreeMap<String, Domain>,
}

impl DomainSet {
    /// Reads and validates a domain file.
    pub fn load(path: &Path) -> Result<Self, SimError> {
        let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::parse(&text).map_err(|message| SimError::DomainFile {
            path: path.to_owned(),
            message,
        })
    }

    /// Parses and validates domain TOML text.
    pub fn parse(text: &str) -> Result<Self, String> {
        let domains: BTreeMap<String, Domain> = toml::from_str(text).map_err(|e| e.to_string())?;
        if domains.is_empty() {
            return Err("no domain defined".into());
        }
        for (name, d) in &domains {
            d.validate().map_err(|m| format!("domain `{name}`: {m}"))?;
        }
        Ok(Self { domains })
    }

    /// The domain `name`, or, where `name` is a domain file's path (it ends in `.toml`), the
    /// domain in that file (read once, then kept under its path).
    pub fn resolve(&mut self, name: &str) -> Result<&Domain, SimError> {
        if is_domain_file(name) && !self.domains.contains_key(name) {
            let domain = Domain::load_file(Path::new(name))?;
            self.domains.insert(name.to_owned(), domain);
        }
        self.get(name)
    }

    /// The domain of that name.
    pub fn get(&self, name: &str) -> Result<&Domain, SimError> {
        self.domains
            .get(name)
            .ok_or_else(|| SimError::UnknownDomain {
                name: name.to_owned(),
                known: self.names().join(", "),
            })
    }

    /// Domain names, sorted.
    pub fn names(&self) -> Vec<&str> {
        self.domains.keys().map(String::as_str).collect()
    }
}

/// Whether a domain argument is the path of a domain file (it ends in `.toml`) rather than
/// the name of a domain in `assets/domains.toml`.
pub fn is_domain_file(name: &str) -> bool {
    name.ends_with(".toml")
}

impl Domain {
    /// Reads a file that holds one domain: the keys of one table of `assets/domains.toml`,
    /// at the top level.
    pub fn load_file(path: &Path) -> Result<Self, SimError> {
        let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
            path: path.to_owned(),
            source,
        })?;
        let fail = |message: String| SimError::DomainFile {
            path: path.to_owned(),
            message,
        };
        let domain: Domain = toml::from_str(&text).map_err(|e| fail(e.to_string()))?;
        domain.validate().map_err(fail)?;
        Ok(domain)
    }

    /// Checks every knob's range (what loading a domain checks).
    pub fn validate(&self) -> Result<(), String> {
        let ranges = [
            ("light_diffuse", self.light_diffuse, 0.0, 2.0),
            ("light_ambient", self.light_ambient, 0.0, 2.0),
            ("cube_half_size_m", self.cube_half_size_m, 0.008, 0.03),
            ("cube_mass_kg", self.cube_mass_kg, 0.005, 0.5),
            ("cube_friction", self.cube_friction, 0.05, 3.0),
            ("camera.fovy_deg", self.camera.fovy_deg, 10.0, 120.0),
        ];
        for (name, [lo, hi], min, max) in ranges {
            if !(lo <= hi && lo >= min && hi <= max) {
                return Err(format!(
                    "{name} = [{lo}, {hi}] must be ordered and within [{min}, {max}]"
                ));
            }
        }
        let colours = [
            ("cube_rgb", self.cube_rgb),
            ("table_rgb", self.table_rgb),
            ("target_rgb", self.target_rgb),
        ];
        for (name, rgb) in colours {
            if rgb.iter().any(|c| !(0.0..=1.0).contains(c)) {
                return Err(format!("{name} components must be within [0, 1]"));
            }
        }
        if !(0.0..=0.5).contains(&self.color_jitter) {
            return Err("color_jitter must be within [0, 0.5]".into());
        }
        if !(0.0..=0.1).contains(&self.camera.pos_jitter_m) {
            return Err("camera.pos_jitter_m must be within [0, 0.1]".into());
        }
        let c = &self.camera;
        let axis: f64 = (0..3).map(|i| (c.pos_m[i] - c.lookat_m[i]).powi(2)).sum();
        if axis < 1e-6 {
            return Err("camera.pos_m and camera.lookat_m must differ".into());
        }
        if let Some(r) = &self.realism {
            r.validate()?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ONE: &str = r#"
        [train]
        camera = { pos_m = [0.6, 0.0, 0.5], lookat_m = [0.2, 0.0, 0.0], pos_jitter_m = 0.0, fovy_deg = [50, 50] }
        light_diffuse = [0.7, 0.7]
        light_ambient = [0.2, 0.2]
        cube_rgb = [0.8, 0.1, 0.1]
        table_rgb = [0.5, 0.4, 0.3]
        target_rgb = [0.1, 0.6, 0.2]
        color_jitter = 0.0
        cube_half_size_m = [0.015, 0.015]
        cube_mass_kg = [0.05, 0.05]
        cube_friction = [1.0, 1.0]
    "#;

    #[test]
    fn parses_and_names_domains() {
        let set = DomainSet::parse(ONE).expect("valid");
        assert_eq!(set.names(), vec!["train"]);
        let err = set.get("nowhere").expect_err("unknown");
        assert!(err.to_string().contains("known: train"), "{err}");
    }

    #[test]
    fn rejects_unknown_keys_and_bad_ranges() {
        let typo = ONE.replace("color_jitter", "colour_jitter");
        assert!(
            DomainSet::parse(&typo)
                .expect_err("typo")
                .contains("unknown field")
        );
        let reversed = ONE.replace("cube_mass_kg = [0.05, 0.05]", "cube_mass_kg = [0.1, 0.05]");
        assert!(
            DomainSet::parse(&reversed)
                .expect_err("reversed")
                .contains("cube_mass_kg")
        );
        assert!(DomainSet::parse("[train]\nlight_diffuse = 1").is_err());
    }
}
