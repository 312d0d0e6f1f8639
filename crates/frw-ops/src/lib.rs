//! # frw-ops
//!
//! The operations layer of frw: one function per command, which takes a typed request
//! (its defaults are the request's `Default`), validates it once and returns a report type
//! that derives `Serialize`; and the streaming sweep engine ([`sweep`]) that runs a grid
//! of scenarios on any executor.
//!
//! | command | request | function | report |
//! |---|---|---|---|
//! | `frw run` | [`run::RunRequest`] | [`run::run`] | [`run::RunReport`] |
//! | `frw check` | [`run::CheckRequest`] | [`run::check`] | [`run::CheckReport`] |
//! | `frw compare` | [`run::CompareRequest`] | [`run::compare`] | [`run::CompareReport`] |
//! | `frw modes` | [`analysis::ModesRequest`] | [`analysis::modes`] | [`analysis::ModesFile`] |
//! | `frw road` | [`analysis::RoadRequest`] | [`analysis::road`] | [`analysis::RoadReport`] |
//! | `frw fit-wheel` | [`analysis::FitWheelRequest`] | [`analysis::fit_wheel`] | [`analysis::WheelFitReport`] |
//! | `frw spectra` | [`analysis::SpectraRequest`] | [`analysis::spectra`] | [`analysis::SpectraReport`] |
//! | `frw sweep` | [`sweep::SweepRequest`] | [`sweep::sweep`] | [`sweep::SweepReport`] |
//! | `frw twin` | [`diagnose::TwinRequest`] | [`diagnose::twin`] | [`diagnose::TwinReport`] |
//! | `frw diagnose` | [`diagnose::DiagnoseRequest`] | [`diagnose::diagnose`] | [`diagnose::DiagnoseReport`] |
//! | `frw design` | [`design::DesignRequest`] | [`design::design`] | [`design::DesignReport`] |
//!
//! Every request derives `Deserialize` with its defaults (`Default`) and refuses unknown
//! keys, so the command line fills it from its options and Python (`frw.command`) from
//! keyword arguments, and both get the same report. A run's progress is a sink the caller
//! passes ([`frw_core::channels::Sink`]); the HTML reports are the command line's.
//!
//! ```
//! use frw_core::road::RoadClass;
//! use frw_ops::analysis::{RoadRequest, road};
//! let req = RoadRequest { class: RoadClass::C, length: 400.0, ..RoadRequest::default() };
//! let (profile, report) = road(&req).unwrap();
//! assert_eq!(report.samples, profile.z().len());
//! assert!(report.rms > 0.0);
//! ```
//!
//! The front ends only render. The `frw` command line prints a report as text, or
//! serialises it for `--json`. The Python bindings hand the same report to Python as
//! objects (through `pythonize`, with no JSON text between them). A report's keys are the
//! `--json` keys documented in `docs/cli.md`.

pub mod analysis;
pub mod design;
pub mod diagnose;
pub mod error;
pub mod run;
pub mod sweep;

pub use error::{Error, Result};

use std::collections::BTreeMap;

use frw_core::comfort::Comfort;
use frw_core::metrics::{ChannelStats, MaxRms, ShockRow, Summary};
use frw_core::simulate::Simulation;
use serde::{Deserialize, Serialize};

/// The static wheel loads of the operating point, all zero in paper mode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StaticLoads {
    /// Static load W_i at each station (N).
    #[serde(rename = "W")]
    pub load: [f64; 5],
    /// Static wheel compression δ_i0 at each station (m).
    pub delta0: [f64; 5],
    /// Their sum (N), the vehicle's weight in physical mode.
    pub total: f64,
}

impl StaticLoads {
    /// The static loads of a prepared simulation.
    pub fn of(sim: &Simulation) -> Self {
        StaticLoads {
            load: sim.model.op.static_load,
            delta0: sim.model.op.delta0,
            total: sim.model.op.static_load.iter().sum(),
        }
    }
}

/// ISO 2631-1 comfort at the centre of mass and at the seat.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ComfortAt {
    /// At the hull's centre of mass.
    pub cg: Comfort,
    /// At the seat.
    pub seat: Comfort,
    /// The seat's position (m ahead of the centre of mass), where the report gives it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seat_x: Option<f64>,
}

/// Tables 5–7 statistics keyed by channel name: `{channel: {"max", "rms"}}`.
pub type Metrics = BTreeMap<String, MaxRms>;

/// The figures of one run without its arrays: what a sweep point and
/// `frw.Run.metrics()` report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunFigures {
    /// max |x| and RMS of every channel.
    pub metrics: Metrics,
    /// ISO 2631-1 at the centre of mass and the seat.
    pub comfort: ComfortAt,
    /// The shock criterion per obstacle crossed (empty without obstacles).
    #[serde(default)]
    pub shock: Vec<ShockRow>,
}

impl RunFigures {
    /// The figures of a streamed summary; `seat_x` is kept when the report shows it.
    pub fn of(summary: Summary, seat_x: Option<f64>) -> Self {
        RunFigures {
            metrics: frw_core::metrics::by_name(&summary.stats),
            comfort: ComfortAt {
                cg: summary.cg,
                seat: summary.seat,
                seat_x,
            },
            shock: summary.shock,
        }
    }
}

/// Statistics in channel order, as the tables print them.
pub fn stats_in_order(metrics: &Metrics) -> Vec<ChannelStats> {
    frw_core::channels::NAMES
        .iter()
        .filter_map(|&n| {
            metrics.get(n).map(|m| ChannelStats {
                name: n.to_string(),
                max_abs: m.max,
                rms: m.rms,
            })
        })
        .collect()
}
