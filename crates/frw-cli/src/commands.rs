//! The subcommands.

use std::path::{Path, PathBuf};

use anyhow::Result;
use frw_core::comfort::Comfort;
use frw_core::metrics::Summary;
use frw_core::road::{Method, RoadClass};
use frw_core::simulate::Simulation;
use frw_core::vehicle::{Mode, STATIONS};
use frw_io::scenario_file::ScenarioFile;
use frw_ops::analysis::{FitWheelRequest, ModesRequest, RoadRequest, SpectraRequest};
use frw_ops::run::{CheckRequest, CompareRequest, Compared, Executed, RunRequest};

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
            let req = RunRequest {
                scenario,
                log: output,
                no_log,
                encoding: encoding.encoding(),
                csv,
                keep: false,
            };
            run(req, report, json_out)
        }
        Command::Compare { a, b, report } => {
            compare_cmd(CompareRequest { a, b, keep: false }, report, json_out)
        }
        Command::Modes {
            scenario,
            wheel_stiffness,
        } => modes(
            &ModesRequest {
                scenario,
                wheel_stiffness,
            },
            json_out,
        ),
        Command::Road {
            class,
            length,
            method,
            seed,
            dx,
            output,
        } => {
            let req = RoadRequest {
                class: RoadClass::parse(&class)?,
                length,
                method: match method {
                    MethodArg::Fwn => Method::Fwn,
                    MethodArg::Harmonic => Method::Harmonic,
                },
                seed,
                dx,
                output,
            };
            road(&req, json_out)
        }
        Command::FitWheel { data } => fit_wheel(&FitWheelRequest { data }, json_out),
        Command::Spectra {
            log,
            channel,
            nperseg,
            output,
        } => spectra(
            &SpectraRequest {
                log,
                channel,
                nperseg,
                output,
            },
            json_out,
        ),
        Command::Check { scenario } => check(&CheckRequest { scenario }, json_out),
        Command::Diagnose(a) => crate::diagnose::run(a, json_out),
        Command::Twin(a) => crate::twin::run(a, json_out),
        Command::Design(a) => crate::design::run(a, json_out),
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
            let req = frw_ops::sweep::SweepRequest {
                sweep,
                output,
                threads,
                ..Default::default()
            };
            crate::sweep::run(req, report, form)
        }
    }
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

/// `frw run`: the library runs the request; the layout and the HTML report are written
/// beside its files, then the report is printed.
fn run(req: RunRequest, report_dir: Option<PathBuf>, json_out: bool) -> Result<()> {
    let req = RunRequest {
        keep: report_dir.is_some(),
        ..req
    };
    let (sf, out, mut r) = frw_ops::run::run(&req, Progress::of)?;
    let comfort = comfort_rows(&out.summary);
    r.outputs.report = match (&report_dir, &out.channels) {
        (Some(dir), Some(ch)) => Some(report::write(
            dir,
            &[(stem(&req.scenario).as_str(), ch)],
            &out.sim,
            gd(&sf),
            &report::Tables::Run(&out.summary.stats),
            &comfort,
        )?),
        _ => None,
    };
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

fn compare_cmd(req: CompareRequest, report_dir: Option<PathBuf>, json_out: bool) -> Result<()> {
    let req = CompareRequest {
        keep: report_dir.is_some(),
        ..req
    };
    let Compared {
        a: (sa, ra),
        b: (sb, rb),
        report: mut r,
    } = frw_ops::run::compare(&req, Progress::of)?;
    let (a, b) = (&req.a, &req.b);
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

fn modes(req: &ModesRequest, json_out: bool) -> Result<()> {
    let (sf, r) = frw_ops::analysis::modes(req)?;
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

fn road(req: &RoadRequest, json_out: bool) -> Result<()> {
    let (_, r) = frw_ops::analysis::road(req)?;
    if json_out {
        return tables::print_json(&r);
    }
    let c = &r.check;
    println!(
        "road class {:?} (Gd(n0) = {:.3e} m^3), {:?}, seed {}, {} m at dx = {} m, RMS {:.4} m",
        c.class, c.gd_n0, r.method, r.seed, r.length, r.dx, r.rms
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

fn fit_wheel(req: &FitWheelRequest, json_out: bool) -> Result<()> {
    let r = frw_ops::analysis::fit_wheel(req)?;
    let data = &req.data;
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

fn spectra(req: &SpectraRequest, json_out: bool) -> Result<()> {
    let r = frw_ops::analysis::spectra(req)?;
    let (log, channel) = (&req.log, req.channel.as_str());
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

fn check(req: &CheckRequest, json_out: bool) -> Result<()> {
    let (sf, sim, r) = frw_ops::run::check(req)?;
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
