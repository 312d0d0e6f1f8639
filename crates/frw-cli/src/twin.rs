//! `frw twin`: measured-like runs from a hidden truth, written as files with the answers
//! kept apart, to check `frw diagnose` blind.

use std::path::PathBuf;

use anyhow::Result;
use frw_core::road::RoadClass;
use frw_diagnosis::twin::TwinOptions;
use frw_ops::diagnose::{TwinFiles, TwinRequest, twin};

/// The arguments of `frw twin`.
#[derive(Debug, clap::Args)]
pub struct TwinArgs {
    /// The nominal model (scenario TOML).
    #[arg(long)]
    pub model: PathBuf,
    /// Output directory (runs/ and answers/ are created in it).
    #[arg(long)]
    pub out: PathBuf,
    /// Hidden effects to make (comma-separated: none, hull_bending,
    /// quadratic_wheel_damper, sensor_delay, sensor_polarity, candidate names, or two
    /// joined by +) [default: none, every candidate that applies, hull_bending].
    #[arg(long, value_delimiter = ',')]
    pub effects: Vec<String>,
    /// Cases per hidden effect.
    #[arg(long, default_value_t = TwinRequest::default().per_effect)]
    pub per_effect: usize,
    /// Seed of the first case.
    #[arg(long, default_value_t = TwinRequest::default().seed)]
    pub seed: u64,
    /// Duration of each run (s).
    #[arg(long, default_value_t = TwinOptions::default().duration)]
    pub duration: f64,
    /// Road class of the runs.
    #[arg(long, default_value_t = format!("{:?}", TwinOptions::default().class))]
    pub class: String,
    /// Sample rate of the run files (Hz).
    #[arg(long, default_value_t = TwinOptions::default().rate)]
    pub rate: f64,
    /// Sensor noise, as a fraction of each channel's RMS (coloured: white noise through
    /// a first-order low-pass).
    #[arg(long, default_value_t = TwinOptions::default().noise)]
    pub noise: f64,
    /// Channels to record (comma-separated) [default: body_acc, pitch_rate, defl_1..5,
    /// wheel_acc_1..5]; load_1..5 may be added.
    #[arg(long, value_delimiter = ',')]
    pub channels: Vec<String>,
    /// `ideal` (dictionary names, SI, road in time) or `logger`: logger names and units,
    /// a seat accelerometer with gravity, speed varying ±20 %, one course as z(x), 1 kHz,
    /// a 2 s dropout, and the measurement description (the ideal copy goes to ideal/,
    /// at --rate).
    #[arg(long, default_value = "ideal", value_parser = ["ideal", "logger"])]
    pub layout: String,
}

/// Runs `frw twin`: the request from the arguments, then the report printed.
pub fn run(a: TwinArgs, json_out: bool) -> Result<()> {
    let mut options = TwinOptions {
        duration: a.duration,
        class: RoadClass::parse(&a.class)?,
        rate: a.rate,
        noise: a.noise,
        ..TwinOptions::default()
    };
    if !a.channels.is_empty() {
        options.channels = a.channels;
    }
    let report = twin(TwinRequest {
        model: a.model,
        out: a.out,
        effects: a.effects,
        per_effect: a.per_effect,
        seed: a.seed,
        logger: a.layout == "logger",
        options,
    })?;
    if json_out {
        println!("{}", serde_json::to_value(&report)?);
        return Ok(());
    }
    let n = report.cases.len();
    let out = report.out.display();
    if report.layout.is_some() {
        println!(
            "{n} logger-style cases in {out} (runs/ with their measurement descriptions, the same runs in the ideal layout in ideal/, answers apart in answers/)"
        );
    } else {
        println!("{n} cases in {out} (runs in runs/, answers kept apart in answers/)");
    }
    for c in &report.cases {
        match c {
            TwinFiles::Logger { id, measurement } => println!("  {id}: {}", measurement.display()),
            TwinFiles::Ideal {
                id, fit, holdout, ..
            } => println!("  {id}: {} {}", fit.display(), holdout.display()),
        }
    }
    Ok(())
}
