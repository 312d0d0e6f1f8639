//! The reports of `frw diagnose` and `frw twin`: the diagnosis with the files it wrote,
//! and the twin cases written.

use std::path::PathBuf;

use frw_core::diagnose::Diagnosis;
use frw_core::measurement::RunPrep;
use frw_core::twin::TwinOptions;
use serde::Serialize;

/// What `frw diagnose` reports: the diagnosis, and where its outputs went.
#[derive(Debug, Clone, Serialize)]
pub struct DiagnoseReport<'a> {
    /// The diagnosis.
    #[serde(flatten)]
    pub diagnosis: &'a Diagnosis,
    /// The corrected scenario's TOML file.
    pub corrected_path: PathBuf,
    /// The MCAP log of the held-out run, if written.
    pub log: Option<PathBuf>,
    /// The Foxglove layout beside it.
    pub layout: Option<PathBuf>,
    /// The report's index page, if written.
    pub report: Option<PathBuf>,
    /// Wall time (s).
    pub seconds: f64,
    /// For a measurement description: how each run was aligned and cut.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub measurement: Option<&'a [RunPrep]>,
}

/// The files of one twin case.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum TwinFiles {
    /// A logger-style case: its measurement description.
    Logger {
        /// The case's name.
        id: String,
        /// Its measurement description.
        measurement: PathBuf,
    },
    /// An ideal-layout case: the fit and held-out runs, and the answer.
    Ideal {
        /// The case's name.
        id: String,
        /// The fit run.
        fit: PathBuf,
        /// The held-out run.
        holdout: PathBuf,
        /// The hidden truth, kept apart.
        answer: PathBuf,
    },
}

/// What `frw twin` reports.
#[derive(Debug, Clone, Serialize)]
pub struct TwinReport<'a> {
    /// The nominal model.
    pub model: PathBuf,
    /// The output directory.
    pub out: PathBuf,
    /// `logger` for logger-style cases (absent for the ideal layout).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub layout: Option<&'static str>,
    /// The cases written.
    pub cases: Vec<TwinFiles>,
    /// How they were made.
    pub options: &'a TwinOptions,
}
