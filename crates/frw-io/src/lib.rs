//! # frw-io
//!
//! frw's file formats, shared by the `frw` command line and the Python package: TOML
//! scenarios with located errors, CSV runs, profiles and load–deflection data, and MCAP
//! logs for Foxglove. Every writer is atomic (temporary file, then rename).

#![warn(missing_docs)]

pub mod atomic;
pub mod csv;
pub mod decimal;
pub mod diagnosis_log;
pub mod edit;
pub mod error;
mod located;
pub mod mcap_fields;
pub mod mcap_log;
pub mod measured;
pub mod measurement;
pub mod ops;
pub mod proto;
pub mod scenario_file;
pub mod sweep;
pub mod view;

pub use error::{Error, Result};
