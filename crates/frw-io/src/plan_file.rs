//! A next-test plan file (TOML): a `[plan]` table saying which test conditions may be
//! varied ([`frw_diagnosis::plan::Plan`], every key optional over its
//! defaults, unknown keys refused with their line).

use std::path::Path;

use frw_diagnosis::plan::Plan;
use serde::Deserialize;

use crate::error::Result;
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
    let text = crate::atomic::read_text_limited(path, MAX_PLAN_BYTES, "plan")?;
    let f: PlanFile = toml::from_str(&text).map_err(|e| toml_error(&text, path, &e))?;
    f.plan.validate()?;
    Ok(f.plan)
}
