//! Scenario files: TOML in, [`Scenario`] out, with errors that name the file, line, column
//! and key, and suggest the nearest valid key for a misspelling.

use std::path::{Path, PathBuf};

use frw_core::road::Profile;
use frw_core::scenario::Scenario;
use frw_core::travel::Speed;

use crate::csv::read_profile;
use crate::error::{Error, Result};
use crate::located::{locate, toml_error};

/// Scenario files larger than this are refused (they are hand-written text).
pub const MAX_SCENARIO_BYTES: u64 = 1 << 20;

/// A scenario with the text and path it came from.
#[derive(Debug, Clone)]
pub struct ScenarioFile {
    /// Where it was read from (`<string>` for text given directly).
    pub path: PathBuf,
    /// The TOML text as read.
    pub text: String,
    /// The parsed, validated scenario.
    pub scenario: Scenario,
}

impl ScenarioFile {
    /// Reads and validates a scenario file.
    pub fn load(path: &Path) -> Result<Self> {
        let bytes = crate::atomic::read_limited(path, MAX_SCENARIO_BYTES)?;
        let text = String::from_utf8(bytes).map_err(|e| Error::Scenario {
            path: path.to_path_buf(),
            line: 0,
            column: 0,
            message: format!(
                "not UTF-8 text (invalid byte at offset {})",
                e.utf8_error().valid_up_to()
            ),
            hint: Some("save the scenario as UTF-8".into()),
        })?;
        Self::parse(&text, path)
    }

    /// Parses and validates TOML text; `path` is used in messages and to resolve
    /// `road.profile`.
    pub fn parse(text: &str, path: &Path) -> Result<Self> {
        let mut scenario: Scenario =
            toml::from_str(text).map_err(|e| toml_error(text, path, &e))?;
        if let Speed::File(rel) = &scenario.run.speed {
            scenario.run.speed = read_speed(text, path, rel)?;
        }
        // Validation includes the model: static equilibrium and the RK4 step bound.
        let model = scenario.model().map_err(|e| core_error(text, path, e))?;
        frw_core::simulate::check_step(&model, scenario.run.dt)
            .map_err(|e| core_error(text, path, e))?;
        Ok(ScenarioFile {
            path: path.to_path_buf(),
            text: text.to_string(),
            scenario,
        })
    }

    /// The measured road profile named by `road.profile`, resolved against the scenario's
    /// directory; `None` for a synthetic road.
    pub fn road(&self) -> Result<Option<Profile>> {
        let Some(rel) = &self.scenario.road.profile else {
            return Ok(None);
        };
        let base = self.path.parent().unwrap_or(Path::new("."));
        let p = base.join(rel);
        if !p.exists() {
            let (line, column) = locate(&self.text, "road.profile");
            return Err(Error::Scenario {
                path: self.path.clone(),
                line,
                column,
                message: format!("road.profile: file {} does not exist", p.display()),
                hint: Some("the path is relative to the scenario file's directory".into()),
            });
        }
        read_profile(&p).map(Some)
    }

    /// The prepared simulation (road synthesised or read).
    pub fn simulation(&self) -> Result<frw_core::simulate::Simulation> {
        let road = self.road()?;
        frw_core::simulate::Simulation::new(&self.scenario, road)
            .map_err(|e| core_error(&self.text, &self.path, e))
    }
}

/// Reads `run.speed = { file = ... }`: a CSV with columns `t` (s) and `v` (m/s),
/// relative to the scenario's directory.
fn read_speed(text: &str, path: &Path, rel: &str) -> Result<Speed> {
    let p = path.parent().unwrap_or(Path::new(".")).join(rel);
    let (line, column) = locate(text, "run.speed");
    let err = |message: String, hint: &str| Error::Scenario {
        path: path.to_path_buf(),
        line,
        column,
        message,
        hint: Some(hint.into()),
    };
    if !p.exists() {
        return Err(err(
            format!("run.speed: file {} does not exist", p.display()),
            "the path is relative to the scenario file's directory",
        ));
    }
    let t = crate::csv::read_table(&p)?;
    let col = |n: &str| {
        t.get(n).map(<[f64]>::to_vec).ok_or_else(|| {
            err(
                format!("run.speed: {} has no `{n}` column", p.display()),
                "give columns t (s) and v (m/s)",
            )
        })
    };
    Ok(Speed::Profile {
        t: col("t")?,
        v: col("v")?,
    })
}

/// The scenario as TOML text, every key explicit.
pub fn to_toml(s: &Scenario) -> String {
    toml::to_string(s).unwrap_or_else(|e| format!("# could not serialise the scenario: {e}\n"))
}

/// Maps a core validation error to the scenario file, with the key's line.
pub fn core_error(text: &str, path: &Path, e: frw_core::Error) -> Error {
    match &e {
        frw_core::Error::InvalidParameter {
            key,
            value,
            reason,
            hint,
        } => {
            let (line, column) = crate::located::locate_entry(text, key);
            Error::Scenario {
                path: path.to_path_buf(),
                line,
                column,
                message: format!("invalid value for `{key}`: {value} ({reason})"),
                hint: Some(hint.clone()),
            }
        }
        frw_core::Error::StepTooLarge { .. } => {
            let (line, column) = locate(text, "run.dt");
            Error::Scenario {
                path: path.to_path_buf(),
                line,
                column,
                message: e.to_string(),
                hint: None,
            }
        }
        _ => Error::Core(e),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str) -> String {
        ScenarioFile::parse(text, Path::new("s.toml"))
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn misspelled_key_names_line_and_nearest_key() {
        let e = err("mode = \"paper\"\n[vehicle]\nhull_mas = 5000.0\n");
        assert!(e.starts_with("s.toml:3:"), "{e}");
        assert!(
            e.contains("hull_mas") && e.contains("did you mean `hull_mass`"),
            "{e}"
        );
    }

    #[test]
    fn non_physical_value_names_its_line() {
        let e = err("[vehicle]\n\nhull_mass = -5.0\n");
        assert!(
            e.starts_with("s.toml:3:1:") && e.contains("vehicle.hull_mass"),
            "{e}"
        );
        let e = err("[run]\nspeed = 0\n");
        assert!(e.contains("run.speed") && e.starts_with("s.toml:2"), "{e}");
    }

    #[test]
    fn wrong_type_is_explained() {
        let e = err("[run]\nspeed = \"fast\"\n");
        assert!(e.starts_with("s.toml:2") && e.contains("hint"), "{e}");
    }

    #[test]
    fn generated_toml_round_trips() {
        let s = Scenario::default();
        let text = to_toml(&s);
        let back = ScenarioFile::parse(&text, Path::new("x.toml")).unwrap();
        assert_eq!(back.scenario, s);
    }
}
