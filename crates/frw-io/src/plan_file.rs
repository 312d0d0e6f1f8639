//! A next-test plan file (TOML): a `[plan]` table saying which test conditions may be
//! varied ([`frw_diagnosis::diagnose::plan::Plan`], every key optional over its
//! defaults, unknown keys refused with their line).

use std::path::Path;

use frw_diagnosis::diagnose::plan::Plan;
use serde::Deserialize;

use crate::error::{Error, Result};
use crate::located::toml_error;

/// Largest plan file read (bytes): a plan is a few lines.
const MAX_PLAN_BYTES: u64 = 1 << 20;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PlanFile {
    plan: Plan,
}

/// The `[plan]` of TOML file `path`, checked.
pub fn load(path: &Path) -> Result<Plan> {
    let bytes = crate::atomic::read_limited(path, MAX_PLAN_BYTES)?;
    let text = String::from_utf8(bytes).map_err(|_| Error::Scenario {
        path: path.to_path_buf(),
        line: 0,
        column: 0,
        message: "not UTF-8 text".into(),
        hint: Some("save the plan as UTF-8".into()),
    })?;
    let f: PlanFile = toml::from_str(&text).map_err(|e| toml_error(&text, path, &e))?;
    f.plan.validate()?;
    Ok(f.plan)
}
