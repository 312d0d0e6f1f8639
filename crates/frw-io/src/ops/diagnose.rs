//! The reports of `frw diagnose` and `frw twin`: the diagnosis with the files it wrote,
//! and the twin cases written, with the function that writes them ([`twin`]).

use std::path::PathBuf;

use frw_core::diagnose::Diagnosis;
use frw_core::measurement::RunPrep;
use frw_core::twin::logger::make_logger_case;
use frw_core::twin::{Hidden, TwinOptions, make_case};
use rayon::prelude::*;
use serde::Serialize;

use crate::error::Result;
use crate::measured::{write_logger_case, write_twin_case};
use crate::scenario_file::ScenarioFile;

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
pub struct TwinReport {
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
    pub options: TwinOptions,
}

/// What `frw twin` is asked for.
#[derive(Debug, Clone)]
pub struct TwinRequest {
    /// The nominal model (scenario TOML).
    pub model: PathBuf,
    /// Output directory (`runs/` and `answers/` are made in it).
    pub out: PathBuf,
    /// Hidden effects by name ([`Hidden::parse`]); empty: [`Hidden::defaults`].
    pub effects: Vec<String>,
    /// Cases per hidden effect.
    pub per_effect: usize,
    /// Seed of the first case.
    pub seed: u64,
    /// Logger-style cases (with their measurement descriptions) instead of the ideal
    /// layout.
    pub logger: bool,
    /// How the runs are made.
    pub options: TwinOptions,
}

/// Makes and writes the cases of `req`, in parallel; every option is checked before
/// the first case is made.
pub fn twin(req: TwinRequest) -> Result<TwinReport> {
    let sf = ScenarioFile::load(&req.model)?;
    let nominal = &sf.scenario;
    let hidden: Vec<Hidden> = if req.effects.is_empty() {
        Hidden::defaults(nominal)
    } else {
        req.effects
            .iter()
            .map(|n| Hidden::parse(n))
            .collect::<frw_core::Result<_>>()?
    };
    req.options.validate()?;
    let jobs: Vec<(String, Hidden, u64)> = hidden
        .iter()
        .flat_map(|h| (0..req.per_effect).map(move |_| *h))
        .enumerate()
        .map(|(i, h)| {
            (
                format!("case_{i:03}"),
                h,
                req.seed.wrapping_mul(1_000_003).wrapping_add(i as u64),
            )
        })
        .collect();
    let opt = &req.options;
    fn making(id: &str, h: Hidden) -> impl FnOnce(frw_core::Error) -> crate::Error + '_ {
        move |e| {
            crate::Error::Core(frw_core::Error::InvalidInput(format!(
                "making {id} ({}): {e}",
                h.name()
            )))
        }
    }
    let cases: Vec<TwinFiles> = jobs
        .par_iter()
        .map(|(id, h, seed)| -> Result<TwinFiles> {
            if req.logger {
                let (answer, case) =
                    make_logger_case(nominal, *h, *seed, opt, id).map_err(making(id, *h))?;
                Ok(TwinFiles::Logger {
                    id: id.clone(),
                    measurement: write_logger_case(&req.out, id, &answer, &case)?,
                })
            } else {
                let (answer, runs) = make_case(nominal, *h, *seed, opt).map_err(making(id, *h))?;
                let [fit, holdout, answer] = write_twin_case(&req.out, id, &answer, &runs)?;
                Ok(TwinFiles::Ideal {
                    id: id.clone(),
                    fit,
                    holdout,
                    answer,
                })
            }
        })
        .collect::<Result<_>>()?;
    Ok(TwinReport {
        model: req.model,
        out: req.out,
        layout: req.logger.then_some("logger"),
        cases,
        options: req.options,
    })
}
