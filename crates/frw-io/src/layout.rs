//! frw's Foxglove layout (`configs/foxglove_layout.json`, made by
//! `scripts/foxglove_layout.py`), written beside every log so that it opens ready: the
//! 3-D view, the hull and wheel plots, the comfort panel and the diagnosis tab.

use std::path::{Path, PathBuf};

use crate::error::Result;

/// The layout's JSON text.
pub const LAYOUT: &str = include_str!("foxglove_layout.json");

/// Writes [`LAYOUT`] as `foxglove_layout.json` in the directory of `log` (atomically)
/// and returns its path.
pub fn write_beside(log: &Path) -> Result<PathBuf> {
    let dir = log.parent().filter(|d| !d.as_os_str().is_empty());
    let path = dir.map_or_else(
        || PathBuf::from("foxglove_layout.json"),
        |d| d.join("foxglove_layout.json"),
    );
    crate::atomic::write_atomic(&path, |w| w.write_all(LAYOUT.as_bytes()))?;
    Ok(path)
}
