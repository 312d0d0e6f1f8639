//! The subcommands.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use frw_core::comfort::Comfort;
use frw_core::metrics::Summary;
use frw_core::road::{Method, RoadClass};
use frw_core::simulate::Simulation;
use frw_core::vehicle::{Mode, STATIONS};
use frw_io::csv::write_table;
use frw_io::mcap_log::Encoding;
use frw_io::ops;
use frw_io::ops::run::{CompareReport, Executed, Outputs, RunFiles, RunReport};
use frw_io::scenario_file::ScenarioFile;

use crate::progress::Progress;
use crate::{Command, MethodArg, report, tables};

pub fn dispatch(cmd: Command, json_out: bool) -> Result<()> {
    match cmd {
        Command::Run {
            scenario,
            output,
            no_log,
            encoding,
            csv,
            report,
        } => {
            let log = (!no_log).then_some((output, encoding.encoding()));
            run(&scenario, log, csv, report, json_out)
        }
        Command::Compare { a, b, report } => compare_cmd(&a, &b, report, json_out),
        Command::Modes {
            scenario,
            wheel_stiffness,
        } => modes(&scenario, wheel_stiffness, json_out),
        Command::Road {
            class,
            length,
            method,
            seed,
            dx,
            output,
        } => road(&class, length, method, seed, dx, output, json_out),
        Command::FitWheel { data } => fit_wheel(&data, json_out),
        Command::Spectra {
            log,
            channel,
            nperseg,
            output,
        } => spectra(&log, &channel, nperseg, output, json_out),
        Command::Check { scenario } => check(&scenario, json_out),
        Command::Diagnose(a) => crate::diagnose::run(a, json_out),
        Command::Twin(a) => crate::twin::run(a, json_out),
        Command::Sweep {
            sweep,
            output,
            report,
            threads,
            json_lines,
        } => {
            let form = match (json_out, json_lines) {
                (true, true) => anyhow::bail!("give --json or --json-lines, not both"),
                (true, false) => crate::sweep::Form::Json,
                (_, true) => crate::sweep::Form::JsonLines,
                _ => crate::sweep::Form::Text,
            };
            crate::sweep::run(&sweep, output, report, threads, form)
        }
    }
}

/// Runs a prepared simulation, streaming to `out`, with a progress bar on long runs.
fn execute(sf: &ScenarioFile, sim: Simulation, out: Outputs<'_>) -> Result<Executed> {
    let total = sim.steps / sim.decimation + 1;
    let mut bar = Progress::new(total, &sf.path.display().to_string());
    let run = ops::run::execute(sf, sim, out, &mut bar)
        .with_context(|| format!("simulating {}", sf.path.display()))?;
    bar.finish();
    Ok(run)
}

/// The comfort table's rows: centre of mass, then the seat.
fn comfort_rows(s: &Summary) -> Vec<(String, Comfort)> {
    vec![
        ("centre of mass".to_string(), s.cg.clone()),
        (format!("seat (x = {} m)", s.seat_x), s.seat.clone()),
    ]
}

fn describe(sf: &ScenarioFile) -> String {
    let s = &sf.scenario;
    let law = match s.wheel.law() {
        Ok(frw_core::wheel::WheelLaw::Linear { k }) => format!("linear K = {k:.3e} N/m"),
        Ok(frw_core::wheel::WheelLaw::Quadratic { k1, k2 }) => {
            format!("quadratic k1 = {k1:.3e} N/m, k2 = {k2:.3e} N/m^2")
        }
        Err(_) => "?".into(),
    };
    let road = match &s.road.profile {
        Some(p) => format!("measured profile {p}"),
        None if s.road.flat => "flat".to_string(),
        None => format!(
            "class {:?}, {}, seed {}",
            s.road.class,
            format!("{:?}", s.road.method).to_lowercase(),
            s.road.seed
        ),
    };
    format!(
        "{}: {} mode, {} contact, wheel {law}, road {road}, v = {} m/s, {} s, dt = {} s, output {} Hz",
        sf.path.display(),
        format!("{:?}", s.mode).to_lowercase(),
        format!("{:?}", s.contact()).to_lowercase(),
        s.run.speed,
        s.run.duration,
        s.run.dt,
        s.run.output_rate
    )
}

fn static_text(sim: &Simulation) -> String {
    if sim.model.mode != Mode::Physical {
        return "static loads: none (paper mode: no gravity, deviations about zero deflection)\n"
            .into();
    }
    let mut s = String::from("static loads (physical mode)\n  station      W (N)   delta0 (mm)\n");
    for i in 0..STATIONS {
        s.push_str(&format!(
            "  {:<7} {:>10.1} {:>13.3}\n",
            i + 1,
            sim.model.op.static_load[i],
            1e3 * sim.model.op.delta0[i]
        ));
    }
    s.push_str(&format!(
        "  total   {:>10.1} N\n",
        sim.model.op.static_load.iter().sum::<f64>()
    ));
    s
}

fn gd(sf: &ScenarioFile) -> Option<f64> {
    sf.scenario
        .road
        .profile
        .is_none()
        .then(|| sf.scenario.road.class.gd_n0())
}

fn default_log(scenario: &Path) -> Result<PathBuf> {
    let stem = scenario
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("run");
    std::fs::create_dir_all("out").context("creating the default output directory out/")?;
    Ok(PathBuf::from("out").join(format!("{stem}.mcap")))
}

/// `frw run`; `log` is the MCAP output (its path, or the default one) and encoding, if any.
fn run(
    scenario: &Path,
    log: Option<(Option<PathBuf>, Encoding)>,
    csv: Option<PathBuf>,
    report_dir: Option<PathBuf>,
    json_out: bool,
) -> Result<()> {
    let sf = ScenarioFile::load(scenario)?;
    let sim = sf.simulation()?;
    let log = match log {
        Some((path, encoding)) => Some((path.map_or_else(|| default_log(scenario), Ok)?, encoding)),
        None => None,
    };
    let out = execute(
        &sf,
        sim,
        Outputs {
            mcap: log.as_ref().map(|(p, e)| (p.as_path(), *e)),
            csv: csv.as_deref(),
            keep: report_dir.is_some(),
        },
    )?;
    let layout = log
        .as_ref()
        .map(|(p, _)| crate::write_layout(p))
        .transpose()?;
    let comfort = comfort_rows(&out.summary);
    let index = match (&report_dir, &out.channels) {
        (Some(dir), Some(ch)) => Some(report::write(
            dir,
            &[(stem(scenario).as_str(), ch)],
            &out.sim,
            gd(&sf),
            &report::Tables::Run(&out.summary.stats),
            &comfort,
        )?),
        _ => None,
    };
    let r = RunReport::new(
        &sf,
        &out,
        RunFiles {
            mcap: log.as_ref().map(|(p, _)| p.clone()),
            layout,
            encoding: log.as_ref().map(|(_, e)| e.name()),
            csv,
            report: index,
            messages: out.messages,
        },
    );
    if json_out {
        return tables::print_json(&r);
    }
    println!("{}\n", describe(&sf));
    println!("{}", static_text(&out.sim));
    print!("{}", tables::run_tables(&out.summary.stats));
    println!("{}", tables::comfort_table(&comfort));
    if !r.figures.shock.is_empty() {
        println!("{}", tables::shock_table(&r.figures.shock));
    }
    let o = &r.outputs;
    if let (Some(p), Some(e), Some(l)) = (&o.mcap, o.encoding, &o.layout) {
        println!("log: {} ({} messages, {e})", p.display(), o.messages);
        println!(
            "layout: {} (in Foxglove: open the log, then Layouts → Import from file)",
            l.display()
        );
    }
    if let Some(p) = &o.csv {
        println!("csv: {}", p.display());
    }
    if let Some(p) = &o.report {
        println!("report: {}", p.display());
    }
    println!(
        "simulated {} s in {:.3} s",
        sf.scenario.run.duration, out.seconds
    );
    Ok(())
}

/// A scenario's file name without its extension ("run" if it has none).
fn stem(p: &Path) -> String {
    p.file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("run")
        .to_string()
}

fn compare_cmd(a: &Path, b: &Path, report_dir: Option<PathBuf>, json_out: bool) -> Result<()> {
    let sa = ScenarioFile::load(a)?;
    let sb = ScenarioFile::load(b)?;
    let sim_a = sa.simulation()?;
    let sim_b = ops::run::on_same_road(&sim_a, &sb)?;
    let keep = Outputs {
        keep: report_dir.is_some(),
        ..Outputs::default()
    };
    let ra = execute(&sa, sim_a, keep)?;
    let rb = execute(&sb, sim_b, keep)?;
    // the comparison lives once, in the report type; the HTML report renders it too
    let mut r = CompareReport::new((&sa, &ra), (&sb, &rb), None);
    let (na, nb) = (stem(a), stem(b));
    let labelled = |n: &str, r: &Executed| {
        comfort_rows(&r.summary)
            .into_iter()
            .map(|(p, c)| (format!("{n}: {p}"), c))
            .collect::<Vec<_>>()
    };
    r.report = match (&report_dir, &ra.channels, &rb.channels) {
        (Some(dir), Some(ca), Some(cb)) => Some(report::write(
            dir,
            &[(na.as_str(), ca), (nb.as_str(), cb)],
            &ra.sim,
            gd(&sa),
            &report::Tables::Compare(&r.comparison, &na, &nb),
            &[labelled(&na, &ra), labelled(&nb, &rb)].concat(),
        )?),
        _ => None,
    };
    if json_out {
        return tables::print_json(&r);
    }
    println!(
        "A = {}\nB = {}\n(same road: B runs on A's profile)\n",
        describe(&sa),
        describe(&sb)
    );
    print!("{}", tables::compare_tables(&r.comparison, &na, &nb));
    println!(
        "{}",
        tables::comfort_table(&[comfort_rows(&ra.summary), comfort_rows(&rb.summary)].concat())
    );
    if let Some(p) = &r.report {
        println!("report: {}", p.display());
    }
    Ok(())
}

fn modes(scenario: &Path, k: Option<f64>, json_out: bool) -> Result<()> {
    let sf = ScenarioFile::load(scenario)?;
    let r = ops::analysis::modes(&sf, k)?;
    if json_out {
        return tables::print_json(&r);
    }
    println!(
        "{}\nwheel stiffness used: {:.4e} N/m (tangent at the operating point unless overridden)\n",
        describe(&sf),
        r.modes.wheel_stiffness[0]
    );
    print!(
        "{}",
        tables::modes_table(&r.modes.undamped, &r.modes.damped)
    );
    Ok(())
}

fn road(
    class: &str,
    length: f64,
    method: MethodArg,
    seed: u64,
    dx: f64,
    output: Option<PathBuf>,
    json_out: bool,
) -> Result<()> {
    let class = RoadClass::parse(class)?;
    let method = match method {
        MethodArg::Fwn => Method::Fwn,
        MethodArg::Harmonic => Method::Harmonic,
    };
    let (profile, mut r) = ops::analysis::road(class, method, seed, dx, length)?;
    if let Some(p) = &output {
        let x: Vec<f64> = (0..profile.z().len())
            .map(|k| profile.x_start() + k as f64 * profile.dx())
            .collect();
        write_table(p, &["x", "z"], &[&x, profile.z()])?;
    }
    r.output = output;
    if json_out {
        return tables::print_json(&r);
    }
    let c = &r.check;
    println!(
        "road class {class:?} (Gd(n0) = {:.3e} m^3), {method:?}, seed {seed}, {length} m at dx = {dx} m, RMS {:.4} m",
        c.gd_n0, r.rms
    );
    println!(
        "Welch PSD vs Gd(n) in 1/3-octave bands, {}–{} cycles/m:",
        c.band.0, c.band.1
    );
    println!(
        "  {:>10} {:>13} {:>13} {:>8}",
        "n (c/m)", "measured m^2", "Gd m^2", "dB"
    );
    for b in &c.bands {
        println!(
            "  {:>10.4} {:>13.4e} {:>13.4e} {:>+8.2}",
            b.n, b.measured, b.target, b.deviation_db
        );
    }
    println!(
        "largest deviation {:.2} dB ({})",
        c.max_band_deviation_db,
        if c.within_1_5_db {
            "within ±1.5 dB"
        } else {
            "outside ±1.5 dB for this one seed"
        }
    );
    if let Some(p) = &r.output {
        println!("profile: {}", p.display());
    }
    Ok(())
}

fn fit_wheel(data: &Path, json_out: bool) -> Result<()> {
    let r = ops::analysis::fit_wheel(data)?;
    if json_out {
        return tables::print_json(&r);
    }
    println!(
        "{}: {} load-deflection samples, deflection up to {:.1} mm\n",
        data.display(),
        r.n,
        1e3 * r.max_deflection
    );
    println!(
        "Table 1 layout      {:>22} {:>34}",
        "linear (no intercept)", "polynomial (no intercept)"
    );
    println!(
        "stiffness           {:>22} {:>34}",
        format!("K = {:.3e} N/m", r.linear.coefficients[0]),
        format!(
            "k1 = {:.3e} N/m, k2 = {:.3e} N/m^2",
            r.quadratic.coefficients[0], r.quadratic.coefficients[1]
        )
    );
    println!(
        "Reduced Chi-Sqr     {:>22.5e} {:>34.5e}",
        r.linear.reduced_chi_sqr, r.quadratic.reduced_chi_sqr
    );
    println!(
        "Adj. R-square       {:>22.5} {:>34.5}",
        r.linear.adj_r_squared, r.quadratic.adj_r_squared
    );
    Ok(())
}

fn spectra(
    log: &Path,
    channel: &str,
    nperseg: Option<usize>,
    output: Option<PathBuf>,
    json_out: bool,
) -> Result<()> {
    let mut r = ops::analysis::spectra(log, channel, nperseg)?;
    if let Some(p) = &output {
        write_table(p, &["f", "psd"], &[&r.f, &r.psd])?;
    }
    r.output = output;
    if json_out {
        return tables::print_json(&r);
    }
    let unit = frw_core::channels::unit(channel);
    println!(
        "{} {channel}: Welch PSD, fs = {} Hz, nperseg = {} ({:.3} Hz resolution)",
        log.display(),
        r.fs,
        r.nperseg,
        r.fs / r.nperseg as f64
    );
    println!(
        "1/3-octave bands ({unit}):\n  {:>8} {:>12} {:>10}",
        "fc (Hz)", "RMS", "dB re 1"
    );
    for b in &r.bands {
        println!(
            "  {:>8.2} {:>12.4e} {:>10.2}",
            b.center,
            b.power.sqrt(),
            b.level_db
        );
    }
    println!(
        "peaks (prominence >= 6 dB): {}",
        r.peaks
            .iter()
            .map(|p| format!("{:.2} Hz", p.f))
            .collect::<Vec<_>>()
            .join(", ")
    );
    if let Some(p) = &r.output {
        println!("psd: {}", p.display());
    }
    Ok(())
}

fn check(scenario: &Path, json_out: bool) -> Result<()> {
    let sf = ScenarioFile::load(scenario)?;
    let (sim, r) = ops::run::check(&sf)?;
    if json_out {
        return tables::print_json(&r);
    }
    println!(
        "{}\nvalid: {} steps, {} samples; dt = {} s (RK4 stable up to {:.3e} s)",
        describe(&sf),
        r.steps,
        r.samples,
        r.dt,
        r.max_stable_dt
    );
    print!("{}", static_text(&sim));
    Ok(())
}
