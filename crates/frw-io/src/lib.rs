//! # frw-io
//!
//! frw's file formats, shared by the operations layer (`frw-ops`) and the Python package:
//! TOML scenarios ([`scenario_file`], edited by [`edit`]) and measurement descriptions
//! ([`measurement`]) with located errors; CSV runs, profiles and load–deflection data
//! ([`csv`]); measured runs in the ideal layout and the twin's files ([`measured`]); MCAP
//! logs for Foxglove ([`mcap_log`], with Foxglove's schemas, frw's protobuf [`proto`], the
//! 3-D view [`view`] and the diagnosis log [`diagnosis_log`]) and the layout that opens
//! them ([`layout`]). Every writer is atomic (temporary file, then rename): a run that
//! fails leaves no half-written file.
//!
//! ```
//! use std::path::Path;
//! use frw_io::scenario_file::ScenarioFile;
//!
//! let sf = ScenarioFile::parse("mode = \"paper\"\n[run]\nduration = 2.0\n", Path::new("s.toml")).unwrap();
//! assert_eq!(sf.scenario.run.duration, 2.0);
//! // an unknown key is refused with its file, line and the nearest valid key
//! let e = ScenarioFile::parse("[run]\ndurashun = 2.0\n", Path::new("s.toml")).unwrap_err();
//! assert!(e.to_string().starts_with("s.toml:2"), "{e}");
//! ```

#![warn(missing_docs)]

pub mod atomic;
pub mod csv;
pub mod decimal;
pub mod design_file;
pub mod diagnosis_log;
pub mod edit;
pub mod error;
pub mod layout;
mod located;
pub mod mcap_fields;
pub mod mcap_log;
pub mod measured;
pub mod measurement;
pub mod plan_file;
pub mod proto;
pub mod scenario_file;
pub mod view;

pub use error::{Error, Result};
