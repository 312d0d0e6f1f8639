//! `frw twin`: measured-like runs from a hidden truth, written as files with the answers
//! kept apart, to check `frw diagnose` blind.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use frw_core::diagnose::candidates::Effect;
use frw_core::road::RoadClass;
use frw_core::twin::logger::make_logger_case;
use frw_core::twin::{Hidden, TwinOptions, make_case};
use frw_io::measured::{write_logger_case, write_twin_case};
use frw_io::ops::diagnose::{TwinFiles, TwinReport};
use frw_io::scenario_file::ScenarioFile;
use rayon::prelude::*;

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
    #[arg(long, default_value_t = 1)]
    pub per_effect: usize,
    /// Seed of the first case.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Duration of each run (s).
    #[arg(long, default_value_t = 60.0)]
    pub duration: f64,
    /// Road class of the runs.
    #[arg(long, default_value = "E")]
    pub class: String,
    /// Sample rate of the run files (Hz).
    #[arg(long, default_value_t = 200.0)]
    pub rate: f64,
    /// Sensor noise, as a fraction of each channel's RMS (coloured: white noise through
    /// a first-order low-pass).
    #[arg(long, default_value_t = 0.02)]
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

/// Runs `frw twin`.
pub fn run(a: TwinArgs, json_out: bool) -> Result<()> {
    let sf = ScenarioFile::load(&a.model)?;
    let nominal = &sf.scenario;
    let hidden: Vec<Hidden> = if a.effects.is_empty() {
        std::iter::once(Hidden::None)
            .chain(
                Effect::ALL
                    .into_iter()
                    .filter(|e| e.applies(nominal, &[]))
                    .map(Hidden::Effect),
            )
            .chain(std::iter::once(Hidden::HullBending))
            .collect()
    } else {
        a.effects
            .iter()
            .map(|n| Hidden::parse(n).with_context(|| format!("unknown hidden effect `{n}`: give none, hull_bending, quadratic_wheel_damper, sensor_delay, sensor_polarity, a candidate name or two joined by +")))
            .collect::<Result<_>>()?
    };
    if !(a.duration >= 20.0) {
        bail!(
            "--duration {} s is too short: the diagnosis needs at least 20 s after a 3 s warm-up",
            a.duration
        );
    }
    if !(a.rate >= 50.0 && a.rate <= 5000.0) {
        bail!(
            "--rate {} Hz: give a logger rate from 50 to 5000 Hz",
            a.rate
        );
    }
    if !(a.noise >= 0.0 && a.noise <= 0.5) {
        bail!(
            "--noise {}: give the sensor noise as a fraction of each channel's RMS, 0 to 0.5",
            a.noise
        );
    }
    let mut opt = TwinOptions {
        duration: a.duration,
        class: RoadClass::parse(&a.class)?,
        rate: a.rate,
        noise: a.noise,
        ..TwinOptions::default()
    };
    if !a.channels.is_empty() {
        opt.channels = a.channels.clone();
    }
    let jobs: Vec<(String, Hidden, u64)> = hidden
        .iter()
        .flat_map(|h| (0..a.per_effect).map(move |k| (*h, k)))
        .enumerate()
        .map(|(i, (h, _))| {
            (
                format!("case_{i:03}"),
                h,
                a.seed.wrapping_mul(1_000_003).wrapping_add(i as u64),
            )
        })
        .collect();
    if a.layout == "logger" {
        let written: Vec<(String, PathBuf)> = jobs
            .par_iter()
            .map(|(id, h, seed)| -> Result<(String, PathBuf)> {
                let (answer, case) = make_logger_case(nominal, *h, *seed, &opt, id)
                    .with_context(|| format!("making {id} ({})", h.name()))?;
                Ok((id.clone(), write_logger_case(&a.out, id, &answer, &case)?))
            })
            .collect::<Result<_>>()?;
        if json_out {
            let cases = written
                .iter()
                .map(|(id, p)| TwinFiles::Logger {
                    id: id.clone(),
                    measurement: p.clone(),
                })
                .collect();
            println!("{}", twin_json(&a, Some("logger"), cases, &opt)?);
        } else {
            println!(
                "{} logger-style cases in {} (runs/ with their measurement descriptions, the same runs in the ideal layout in ideal/, answers apart in answers/)",
                written.len(),
                a.out.display()
            );
            for (id, p) in &written {
                println!("  {id}: {}", p.display());
            }
        }
        return Ok(());
    }
    let written: Vec<(String, [PathBuf; 3])> = jobs
        .par_iter()
        .map(|(id, h, seed)| -> Result<(String, [PathBuf; 3])> {
            let (answer, runs) = make_case(nominal, *h, *seed, &opt)
                .with_context(|| format!("making {id} ({})", h.name()))?;
            Ok((id.clone(), write_twin_case(&a.out, id, &answer, &runs)?))
        })
        .collect::<Result<_>>()?;
    if json_out {
        let cases = written
            .iter()
            .map(|(id, [fit, holdout, answer])| TwinFiles::Ideal {
                id: id.clone(),
                fit: fit.clone(),
                holdout: holdout.clone(),
                answer: answer.clone(),
            })
            .collect();
        println!("{}", twin_json(&a, None, cases, &opt)?);
    } else {
        println!(
            "{} cases in {} (runs in runs/, answers kept apart in answers/)",
            written.len(),
            a.out.display()
        );
        for (id, p) in &written {
            println!("  {id}: {} {}", p[0].display(), p[1].display());
        }
    }
    Ok(())
}

/// `frw twin --json`: one line, keys sorted.
fn twin_json(
    a: &TwinArgs,
    layout: Option<&'static str>,
    cases: Vec<TwinFiles>,
    options: &TwinOptions,
) -> Result<serde_json::Value> {
    Ok(serde_json::to_value(TwinReport {
        model: a.model.clone(),
        out: a.out.clone(),
        layout,
        cases,
        options,
    })?)
}
