//! The subcommands.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use frw_core::channels::{Channels, NAMES};
use frw_core::comfort::Comfort;
use frw_core::metrics::{ChannelStats, variations};
use frw_core::modal::{LinearModel, ModesReport};
use frw_core::road::{Method, RoadClass, RoadSpec, psd_check};
use frw_core::simulate::{Simulation, Sink, Tee};
use frw_core::spectra::{band_levels, find_peaks, welch};
use frw_core::vehicle::{Mode, STATIONS};
use frw_io::csv::{CsvSink, read_load_deflection, write_table};
use frw_io::mcap_log::{Encoding, McapSink, read_log, standard_metadata};
use frw_io::scenario_file::ScenarioFile;
use serde_json::{Value, json};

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
        Command::Twin(a) => crate::diagnose::twin(a, json_out),
        Command::Sweep {
            sweep,
            output,
            report,
            threads,
        } => crate::sweep::run(&sweep, output, report, threads, json_out),
    }
}

/// Everything one simulated run yields.
pub struct RunOutput {
    pub sim: Simulation,
    pub stats: Vec<ChannelStats>,
    pub comfort: Vec<(String, Comfort)>,
    /// The shock criterion per obstacle (empty without obstacles).
    pub shock: Vec<frw_core::metrics::ShockRow>,
    pub channels: Option<Channels>,
    pub messages: u64,
    pub seconds: f64,
}

/// A sink that may be absent.
struct Maybe<S>(Option<S>);
impl<S: Sink> Sink for Maybe<S> {
    fn record(&mut self, s: &frw_core::channels::Sample) -> std::ops::ControlFlow<()> {
        self.0
            .as_mut()
            .map_or(std::ops::ControlFlow::Continue(()), |x| x.record(s))
    }
}

/// Runs a prepared simulation, streaming to the optional MCAP and CSV outputs; keeps the
/// whole run in memory only when `keep` (reports).
pub fn execute(
    sf: &ScenarioFile,
    sim: Simulation,
    mcap: Option<(&Path, Encoding)>,
    csv: Option<&Path>,
    keep: bool,
) -> Result<RunOutput> {
    let start = Instant::now();
    let mut log = Maybe(
        mcap.map(|(p, encoding)| McapSink::create(p, &sim, encoding))
            .transpose()?,
    );
    let mut table = Maybe(csv.map(|p| CsvSink::create(p, &sim.sensors)).transpose()?);
    let mut all = Maybe(keep.then(Channels::default));
    let total = sim.steps / sim.decimation + 1;
    let summary = {
        let mut files = Tee(&mut log, &mut table);
        let mut outputs = Tee(&mut files, &mut all);
        let mut bar = Progress::new(&mut outputs, total, &sf.path.display().to_string());
        let s = sim
            .summarize(sf.scenario.comfort.seat_x, &mut bar)
            .with_context(|| format!("simulating {}", sf.path.display()))?;
        bar.finish();
        s
    };
    let comfort = vec![
        ("centre of mass".to_string(), summary.cg),
        (format!("seat (x = {} m)", summary.seat_x), summary.seat),
    ];
    let stats = summary.stats;
    let shock = summary.shock;
    let mut messages = 0;
    // A sink that stopped the run early keeps its error; `finish` reports it.
    if let (Some(sink), Some((path, _))) = (log.0.take(), mcap) {
        let mut md = standard_metadata(&sf.text, &sim);
        md.insert("metrics".into(), metrics_metadata(&stats, &comfort));
        messages = sink
            .finish(&md)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    if let (Some(sink), Some(path)) = (table.0.take(), csv) {
        sink.finish(path)?;
    }
    Ok(RunOutput {
        sim,
        stats,
        comfort,
        shock,
        channels: all.0,
        messages,
        seconds: start.elapsed().as_secs_f64(),
    })
}

fn metrics_metadata(
    stats: &[ChannelStats],
    comfort: &[(String, Comfort)],
) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    for s in stats {
        m.insert(format!("{}.max", s.name), s.max_abs.to_string());
        m.insert(format!("{}.rms", s.name), s.rms.to_string());
    }
    for (k, (_, c)) in comfort.iter().enumerate() {
        let pos = if k == 0 { "cg" } else { "seat" };
        m.insert(format!("comfort.{pos}.a_w"), c.a_w.to_string());
        m.insert(format!("comfort.{pos}.vdv"), c.vdv.to_string());
        m.insert(format!("comfort.{pos}.mtvv"), c.mtvv.to_string());
    }
    m
}

fn stats_json(stats: &[ChannelStats]) -> Value {
    json!(frw_core::metrics::by_name(stats))
}

fn comfort_json(c: &[(String, Comfort)], seat_x: f64) -> Value {
    json!({"cg": c[0].1, "seat": c[1].1, "seat_x": seat_x})
}

fn static_json(sim: &Simulation) -> Value {
    json!({"W": sim.model.op.static_load, "delta0": sim.model.op.delta0, "total": sim.model.op.static_load.iter().sum::<f64>()})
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
        log.as_ref().map(|(p, e)| (p.as_path(), *e)),
        csv.as_deref(),
        report_dir.is_some(),
    )?;
    let layout = log
        .as_ref()
        .map(|(p, _)| crate::write_layout(p))
        .transpose()?;
    let stem = scenario
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("run")
        .to_string();
    let index = match (&report_dir, &out.channels) {
        (Some(dir), Some(ch)) => Some(report::write(
            dir,
            &[(stem.as_str(), ch)],
            &out.sim,
            gd(&sf),
            &report::Tables::Run(&out.stats),
            &out.comfort,
        )?),
        _ => None,
    };
    if json_out {
        let v = json!({
            "scenario": scenario,
            "mode": sf.scenario.mode,
            "contact": sf.scenario.contact(),
            "static_loads": static_json(&out.sim),
            "metrics": stats_json(&out.stats),
            "comfort": comfort_json(&out.comfort, sf.scenario.comfort.seat_x),
            "shock": out.shock,
            "outputs": {
                "mcap": log.as_ref().map(|(p, _)| p),
                "layout": layout,
                "encoding": log.as_ref().map(|(_, e)| e.name()),
                "csv": csv,
                "report": index,
                "messages": out.messages,
            },
            "samples": out.sim.steps / out.sim.decimation + 1,
            "elapsed_s": out.seconds,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!("{}\n", describe(&sf));
        println!("{}", static_text(&out.sim));
        print!("{}", tables::run_tables(&out.stats));
        println!("{}", tables::comfort_table(&out.comfort));
        if !out.shock.is_empty() {
            println!("{}", tables::shock_table(&out.shock));
        }
        if let (Some((p, e)), Some(l)) = (&log, &layout) {
            println!(
                "log: {} ({} messages, {})",
                p.display(),
                out.messages,
                e.name()
            );
            println!(
                "layout: {} (in Foxglove: open the log, then Layouts → Import from file)",
                l.display()
            );
        }
        if let Some(p) = &csv {
            println!("csv: {}", p.display());
        }
        if let Some(p) = &index {
            println!("report: {}", p.display());
        }
        println!(
            "simulated {} s in {:.3} s",
            sf.scenario.run.duration, out.seconds
        );
    }
    Ok(())
}

fn compare_cmd(a: &Path, b: &Path, report_dir: Option<PathBuf>, json_out: bool) -> Result<()> {
    let sa = ScenarioFile::load(a)?;
    let sb = ScenarioFile::load(b)?;
    let sim_a = sa.simulation()?;
    let sim_b = Simulation::on_road(&sb.scenario, std::sync::Arc::clone(&sim_a.road))
        .map_err(|e| frw_io::scenario_file::core_error(&sb.text, &sb.path, e))?;
    let keep = report_dir.is_some();
    let ra = execute(&sa, sim_a, None, None, keep)?;
    let rb = execute(&sb, sim_b, None, None, keep)?;
    let rows = variations(&ra.stats, &rb.stats);
    let name = |p: &Path| {
        p.file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("run")
            .to_string()
    };
    let (na, nb) = (name(a), name(b));
    let index = match (&report_dir, &ra.channels, &rb.channels) {
        (Some(dir), Some(ca), Some(cb)) => {
            let comfort: Vec<(String, Comfort)> = ra
                .comfort
                .iter()
                .map(|(p, c)| (format!("{na}: {p}"), c.clone()))
                .chain(
                    rb.comfort
                        .iter()
                        .map(|(p, c)| (format!("{nb}: {p}"), c.clone())),
                )
                .collect();
            Some(report::write(
                dir,
                &[(na.as_str(), ca), (nb.as_str(), cb)],
                &ra.sim,
                gd(&sa),
                &report::Tables::Compare(&rows, &na, &nb),
                &comfort,
            )?)
        }
        _ => None,
    };
    if json_out {
        let v = json!({
            "a": {"scenario": a, "mode": sa.scenario.mode, "metrics": stats_json(&ra.stats), "comfort": comfort_json(&ra.comfort, sa.scenario.comfort.seat_x), "static_loads": static_json(&ra.sim)},
            "b": {"scenario": b, "mode": sb.scenario.mode, "metrics": stats_json(&rb.stats), "comfort": comfort_json(&rb.comfort, sb.scenario.comfort.seat_x), "static_loads": static_json(&rb.sim)},
            "comparison": rows,
            "same_road": true,
            "report": index,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!(
            "A = {}\nB = {}\n(same road: B runs on A's profile)\n",
            describe(&sa),
            describe(&sb)
        );
        print!("{}", tables::compare_tables(&rows, &na, &nb));
        println!(
            "{}",
            tables::comfort_table(&[ra.comfort, rb.comfort].concat())
        );
        if let Some(p) = &index {
            println!("report: {}", p.display());
        }
    }
    Ok(())
}

fn modes(scenario: &Path, k: Option<f64>, json_out: bool) -> Result<()> {
    let sf = ScenarioFile::load(scenario)?;
    let model = sf.scenario.model()?;
    let report = ModesReport::of(&LinearModel::at(&model, k)?);
    if json_out {
        let mut v = serde_json::to_value(&report)?;
        v["scenario"] = json!(scenario);
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!(
            "{}\nwheel stiffness used: {:.4e} N/m (tangent at the operating point unless overridden)\n",
            describe(&sf),
            report.wheel_stiffness[0]
        );
        print!("{}", tables::modes_table(&report.undamped, &report.damped));
    }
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
    if !(length.is_finite() && length >= 400.0) {
        bail!("--length {length}: the PSD check needs at least 400 m (two 200 m Welch segments)");
    }
    let spec = RoadSpec::class(class, method, seed, dx);
    let profile = spec.synthesize(length)?;
    let check = psd_check(&profile, class.gd_n0())?;
    if let Some(p) = &output {
        let x: Vec<f64> = (0..profile.z().len())
            .map(|k| profile.x_start() + k as f64 * profile.dx())
            .collect();
        write_table(p, &["x", "z"], &[&x, profile.z()])?;
    }
    let pass = check.max_band_deviation_db <= 1.5;
    if json_out {
        println!(
            "{}",
            serde_json::to_string_pretty(&json!({
                "class": class, "gd_n0": class.gd_n0(), "method": method, "seed": seed, "dx": dx, "length": length,
                "samples": profile.z().len(), "rms": frw_core::spectra::rms(profile.z()),
                "band": check.band, "bands": check.bands, "max_band_deviation_db": check.max_band_deviation_db, "within_1_5_db": pass,
                "output": output,
            }))?
        );
    } else {
        println!(
            "road class {class:?} (Gd(n0) = {:.3e} m^3), {method:?}, seed {seed}, {length} m at dx = {dx} m, RMS {:.4} m",
            class.gd_n0(),
            frw_core::spectra::rms(profile.z())
        );
        println!(
            "Welch PSD vs Gd(n) in 1/3-octave bands, {}–{} cycles/m:",
            check.band.0, check.band.1
        );
        println!(
            "  {:>10} {:>13} {:>13} {:>8}",
            "n (c/m)", "measured m^2", "Gd m^2", "dB"
        );
        for b in &check.bands {
            println!(
                "  {:>10.4} {:>13.4e} {:>13.4e} {:>+8.2}",
                b.n, b.measured, b.target, b.deviation_db
            );
        }
        println!(
            "largest deviation {:.2} dB ({})",
            check.max_band_deviation_db,
            if pass {
                "within ±1.5 dB"
            } else {
                "outside ±1.5 dB for this one seed"
            }
        );
        if let Some(p) = &output {
            println!("profile: {}", p.display());
        }
    }
    Ok(())
}

fn fit_wheel(data: &Path, json_out: bool) -> Result<()> {
    let (x, y) = read_load_deflection(data)?;
    let fit =
        frw_core::wheel::fit(&x, &y).with_context(|| format!("fitting {}", data.display()))?;
    if json_out {
        println!(
            "{}",
            serde_json::to_string_pretty(
                &json!({"data": data, "n": x.len(), "linear": fit.linear, "quadratic": fit.quadratic})
            )?
        );
    } else {
        println!(
            "{}: {} load-deflection samples, deflection up to {:.1} mm\n",
            data.display(),
            x.len(),
            1e3 * x.iter().fold(0.0f64, |m, v| m.max(*v))
        );
        println!(
            "Table 1 layout      {:>22} {:>34}",
            "linear (no intercept)", "polynomial (no intercept)"
        );
        println!(
            "stiffness           {:>22} {:>34}",
            format!("K = {:.3e} N/m", fit.linear.coefficients[0]),
            format!(
                "k1 = {:.3e} N/m, k2 = {:.3e} N/m^2",
                fit.quadratic.coefficients[0], fit.quadratic.coefficients[1]
            )
        );
        println!(
            "Reduced Chi-Sqr     {:>22.5e} {:>34.5e}",
            fit.linear.reduced_chi_sqr, fit.quadratic.reduced_chi_sqr
        );
        println!(
            "Adj. R-square       {:>22.5} {:>34.5}",
            fit.linear.adj_r_squared, fit.quadratic.adj_r_squared
        );
    }
    Ok(())
}

fn spectra(
    log: &Path,
    channel: &str,
    nperseg: Option<usize>,
    output: Option<PathBuf>,
    json_out: bool,
) -> Result<()> {
    let lg = read_log(log)?;
    let Some(x) = lg.get(channel) else {
        let near = frw_core::channels::nearest(channel, lg.names.iter().map(String::as_str))
            .unwrap_or("body_acc");
        bail!(
            "{}: no channel `{channel}` (did you mean `{near}`?); channels: {}",
            log.display(),
            lg.names.join(", ")
        );
    };
    let t = lg.get("t").context("the log has no t column")?;
    if t.len() < 16 {
        bail!(
            "{}: only {} samples; spectra need at least 16",
            log.display(),
            t.len()
        );
    }
    let dt = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
    if let Some(k) = t
        .windows(2)
        .position(|w| ((w[1] - w[0]) - dt).abs() > 1e-6 * dt)
    {
        bail!(
            "{}: time is not uniformly sampled at sample {} (t = {} s)",
            log.display(),
            k + 1,
            t[k]
        );
    }
    let fs = 1.0 / dt;
    let n = nperseg.unwrap_or_else(|| {
        ((10.0 * fs) as usize)
            .next_power_of_two()
            .min(x.len())
            .max(16)
    });
    let w = welch(x, fs, n)?;
    let bands = band_levels(&w.f, &w.p, 0.5, (fs / 2.0).min(50.0));
    let peaks = find_peaks(&w.f, &w.p, 6.0);
    if let Some(p) = &output {
        write_table(p, &["f", "psd"], &[&w.f, &w.p])?;
    }
    let unit = frw_core::channels::unit(channel);
    if json_out {
        println!(
            "{}",
            serde_json::to_string_pretty(&json!({
                "log": log, "channel": channel, "unit": format!("{unit}^2/Hz"), "fs": fs, "nperseg": n,
                "f": w.f, "psd": w.p, "bands": bands, "peaks": peaks, "output": output,
            }))?
        );
    } else {
        println!(
            "{} {channel}: Welch PSD, fs = {fs} Hz, nperseg = {n} ({:.3} Hz resolution)",
            log.display(),
            fs / n as f64
        );
        println!(
            "1/3-octave bands ({unit}):\n  {:>8} {:>12} {:>10}",
            "fc (Hz)", "RMS", "dB re 1"
        );
        for b in &bands {
            println!(
                "  {:>8.2} {:>12.4e} {:>10.2}",
                b.center,
                b.power.sqrt(),
                b.level_db
            );
        }
        println!(
            "peaks (prominence >= 6 dB): {}",
            peaks
                .iter()
                .map(|p| format!("{:.2} Hz", p.f))
                .collect::<Vec<_>>()
                .join(", ")
        );
        if let Some(p) = &output {
            println!("psd: {}", p.display());
        }
    }
    Ok(())
}

fn check(scenario: &Path, json_out: bool) -> Result<()> {
    let sf = ScenarioFile::load(scenario)?;
    let sim = sf.simulation()?;
    let samples = sim.steps / sim.decimation + 1;
    if json_out {
        println!(
            "{}",
            serde_json::to_string_pretty(&json!({
                "scenario": scenario, "valid": true, "mode": sf.scenario.mode, "contact": sf.scenario.contact(),
                "steps": sim.steps, "samples": samples, "dt": sim.dt, "max_stable_dt": sim.max_stable_dt,
                "static_loads": static_json(&sim), "road_length": sim.road.x_end() - sim.road.x_start(),
                "channels": NAMES.to_vec(),
            }))?
        );
    } else {
        println!(
            "{}\nvalid: {} steps, {samples} samples; dt = {} s (RK4 stable up to {:.3e} s)",
            describe(&sf),
            sim.steps,
            sim.dt,
            sim.max_stable_dt
        );
        print!("{}", static_text(&sim));
    }
    Ok(())
}
