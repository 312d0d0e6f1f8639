//! A design file (TOML): `[design]` (the base vehicle's scenario, the objectives, the
//! search's budget and seed), `[variables]` with their bounds, the `[[mission]]`
//! conditions, an optional `[shock]` course and `[constraints]`
//! ([`frw_design::problem`]; unknown keys refused with their line, scenarios resolved
//! against the design file's directory).

use std::path::{Path, PathBuf};

use frw_design::problem::{Condition, Constraints, Problem, Search, ShockTest, Variables};
use serde::Deserialize;

use crate::error::{Error, Result};
use crate::located::toml_error;
use crate::scenario_file::ScenarioFile;

/// Largest design file read (bytes).
const MAX_DESIGN_BYTES: u64 = 1 << 20;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Raw {
    #[serde(default)]
    design: Search,
    variables: Variables,
    mission: Vec<Condition>,
    #[serde(default)]
    shock: Option<ShockTest>,
    #[serde(default)]
    constraints: Constraints,
}

/// A design file, read and checked.
#[derive(Debug, Clone)]
pub struct DesignFile {
    /// The problem it describes.
    pub problem: Problem,
    /// The base vehicle's scenario file, as read.
    pub base: ScenarioFile,
}

/// Reads the design file `path` and the scenarios it names.
pub fn load(path: &Path) -> Result<DesignFile> {
    let text = crate::atomic::read_text_limited(path, MAX_DESIGN_BYTES, "design")?;
    let f: Raw = toml::from_str(&text).map_err(|e| toml_error(&text, path, &e))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let resolve = |p: &PathBuf| {
        if p.is_absolute() {
            p.clone()
        } else {
            dir.join(p)
        }
    };
    let base = ScenarioFile::load(&resolve(&f.design.scenario))?;
    let shock = match &f.shock {
        Some(s) => {
            let mut course = ScenarioFile::load(&resolve(&s.scenario))?.scenario;
            if let Some(v) = s.speed {
                course.run.speed = v.into();
            }
            Some(course)
        }
        None => None,
    };
    let problem = Problem::new(
        base.scenario.clone(),
        &f.variables,
        f.mission,
        shock,
        f.constraints,
        f.design,
    )
    .map_err(|e| Error::Input(format!("{}: {e}", path.display())))?;
    Ok(DesignFile { problem, base })
}
